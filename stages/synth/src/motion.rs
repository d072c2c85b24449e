//! Parametric, periodic gait motions of the built-in model, solved per frame by a constrained
//! inverse kinematics so that contacts do not slip.
//!
//! Everything here is in the **model (OpenSim) frame**: x forward, y up, z right. The session
//! maps it to the lab (z up) with [`LAB_FROM_MODEL`].
//!
//! A motion is a set of *limbs* (left/right foot, left/right crutch), each with one swing per
//! cycle (start phase, duration). A limb's support `k` lies at `x = v·t_mid(k) + a_limb`; in
//! swing it travels between supports along a quintic (zero velocity and acceleration at both
//! ends) with a `64 τ³(1−τ)³` lift. Contacts are *hard* constraints of the per-frame problem
//!
//! ```text
//!   min_q ½ Σ_g w_g (q_g − q_ref,g(t))²   s.t.   c(q, t) = 0
//! ```
//!
//! with smooth (Fourier) references for the pelvis, trunk and arms:
//! * free feet (normal leg): the calcaneus pose (origin + orientation, 6 equations) follows the
//!   support/swing target, so a stance foot is fixed (no slip by construction): flat until heel
//!   off, then (normal walking) rolling about the MTP axis with the toes flat on the floor (heel
//!   rise to `heel_rise_rad` at toe-off, shed over the first half of swing); the swing foot
//!   pitches toes-down through initial swing and lands flat;
//! * orthosis legs (ankle/subtalar/MTP locked, knee locked in stance or on the KAFO swing
//!   trajectory, METHODS Eq. 3.8): the foot rolls without slip on a rocker sole of radius
//!   `rocker_radius_m` (arc centre C fixed in the calcaneus): `C_x − ρ φ`, `C_y`, `C_z` (φ = foot
//!   pitch, toe down positive) are constant in stance and follow the swing target in swing;
//! * crutch tips (crutch body origin, 1 tip radius above the floor in contact) follow their
//!   support/swing target.
//!
//! Every constraint function is the same in stance and swing, and its target is C² across the
//! switches, so q(t) is C² (except the KAFO knee, whose Eq. 3.8 has an acceleration step at the
//! ends of swing). q̇, q̈ are central differences of converged solutions at t ± 1 ms.

use std::f64::consts::PI;

use gaitlab_body::jacobian::add_point_jacobian;
use gaitlab_body::{forward_kinematics, Model, Workspace};
use nalgebra::{DMatrix, DVector, Matrix3, Vector3};

use crate::balance::PelvisCorrection;
use crate::SynthError;

/// Lab (z up, x forward, y left) from model (y up, x forward, z right): `p_lab = M p_model`.
pub const LAB_FROM_MODEL: [[f64; 3]; 3] = [[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]];

pub fn to_lab(v: &Vector3<f64>) -> [f64; 3] {
    [v.x, -v.z, v.y]
}
pub fn from_lab(v: [f64; 3]) -> Vector3<f64> {
    Vector3::new(v[0], v[2], -v[1])
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum GaitPattern {
    /// Normal walking, no crutches.
    Normal,
    /// Crutch gait, one limb at a time: right crutch, left foot, left crutch, right foot.
    FourPointAlternating,
    /// Right crutch, right foot, left crutch, left foot (session 1 of the thesis).
    FourPointNonAlternating,
    /// Right crutch with left foot, then left crutch with right foot.
    TwoPoint,
    /// Both crutches, then both feet swing through.
    SwingThrough,
}

impl GaitPattern {
    pub fn uses_crutches(self) -> bool {
        self != GaitPattern::Normal
    }
    pub fn name(self) -> &'static str {
        match self {
            GaitPattern::Normal => "normal",
            GaitPattern::FourPointAlternating => "four_point_alternating",
            GaitPattern::FourPointNonAlternating => "four_point_non_alternating",
            GaitPattern::TwoPoint => "two_point",
            GaitPattern::SwingThrough => "swing_through",
        }
    }
}

/// Knee of the orthosis model (None: no orthoses, normal legs).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Orthosis {
    /// Knee locked at 0 throughout (PASS).
    Locked,
    /// Knee locked in stance, Eq. 3.8 in swing with maximum flexion `k_a` (ACT40: 40°).
    Kafo { max_flexion_rad: f64 },
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Limb {
    LeftFoot,
    RightFoot,
    LeftCrutch,
    RightCrutch,
}

impl Limb {
    pub fn name(self) -> &'static str {
        match self {
            Limb::LeftFoot => "left_foot",
            Limb::RightFoot => "right_foot",
            Limb::LeftCrutch => "left_crutch",
            Limb::RightCrutch => "right_crutch",
        }
    }
    pub fn is_left(self) -> bool {
        matches!(self, Limb::LeftFoot | Limb::LeftCrutch)
    }
    pub fn is_foot(self) -> bool {
        matches!(self, Limb::LeftFoot | Limb::RightFoot)
    }
    /// C3D event context and labels.
    pub fn context(self) -> &'static str {
        if self.is_left() {
            "Left"
        } else {
            "Right"
        }
    }
}

/// Parameters of a parametric motion (SI, radians).
#[derive(Clone, Debug, PartialEq)]
pub struct MotionParams {
    pub pattern: GaitPattern,
    pub orthosis: Option<Orthosis>,
    pub speed_m_s: f64,
    pub cycle_s: f64,
    /// Swing duration of each foot / crutch (fraction of the cycle).
    pub foot_swing: f64,
    pub crutch_swing: f64,
    pub step_width_m: f64,
    /// Lateral distance of each crutch tip from the line of progression.
    pub crutch_width_m: f64,
    pub foot_lift_m: f64,
    pub crutch_lift_m: f64,
    /// Mean pelvis origin height.
    pub pelvis_height_m: f64,
    pub rocker_radius_m: f64,
    /// KAFO trajectory shape (Eq. 3.8): peak displacement and width parameters.
    pub kafo_ks: f64,
    pub kafo_kw: f64,
    /// Pelvis x at t = 0.
    pub x_start_m: f64,
    /// Heel rise of a free (non-orthosis) foot in terminal stance: the calcaneus rolls about
    /// the MTP axis by up to this pitch at toe-off (toes stay flat), from `heel_off_frac` of
    /// stance on; the swing sheds it over its first [`HEEL_RISE_SHED`]. 0: flat until toe-off.
    pub heel_rise_rad: f64,
    pub heel_off_frac: f64,
    /// Horizontal pelvis correction that balances the motion ([`crate::balance`]); None: the
    /// plain parametric path.
    pub balance: Option<PelvisCorrection>,
}

impl MotionParams {
    pub fn normal() -> Self {
        MotionParams {
            pattern: GaitPattern::Normal,
            orthosis: None,
            // a slow walk (0.8 m/s, 0.88 m strides) with a heel rise in terminal stance: at
            // 0.9-1.0 m/s the flat-foot strike cannot bridge the double support without the
            // pelvis dropping (a downward ground force) or a deep crouch; stance knee 26-38°
            speed_m_s: 0.8,
            cycle_s: 1.1,
            foot_swing: 0.4,
            crutch_swing: 0.0,
            step_width_m: 0.16,
            crutch_width_m: 0.0,
            foot_lift_m: 0.06,
            crutch_lift_m: 0.0,
            pelvis_height_m: 0.92,
            rocker_radius_m: 0.25,
            kafo_ks: 0.3,
            kafo_kw: 0.1,
            x_start_m: -2.0,
            // heel off at 45 % of stance, 23° at toe-off (normal walking: ~20° of plantar
            // flexion at toe-off, Perry's terminal stance)
            heel_rise_rad: 0.4,
            heel_off_frac: 0.45,
            balance: None,
        }
    }
    pub fn crutch(pattern: GaitPattern) -> Self {
        let (foot_swing, crutch_swing) = match pattern {
            GaitPattern::TwoPoint => (0.35, 0.35),
            GaitPattern::SwingThrough => (0.3, 0.3),
            _ => (0.22, 0.2),
        };
        MotionParams {
            pattern,
            speed_m_s: 0.3,
            cycle_s: 2.0,
            foot_swing,
            crutch_swing,
            crutch_width_m: 0.25,
            foot_lift_m: 0.05,
            crutch_lift_m: 0.06,
            pelvis_height_m: 0.90,
            x_start_m: -1.5,
            heel_rise_rad: 0.0,
            ..MotionParams::normal()
        }
    }
    /// Crutches + orthoses, four-point alternating (the thesis' healthy Ch. 6 captures).
    pub fn orthosis(o: Orthosis) -> Self {
        MotionParams {
            orthosis: Some(o),
            speed_m_s: 0.25,
            // a slow swing of the stiff (or KAFO-driven) leg: 0.6 s of the 2 s cycle; at
            // 0.44 s the ACT60 knee trajectory needs more than body weight to balance
            foot_swing: 0.3,
            foot_lift_m: 0.03,
            pelvis_height_m: 0.90,
            ..MotionParams::crutch(GaitPattern::FourPointAlternating)
        }
    }
    pub fn stride_m(&self) -> f64 {
        self.speed_m_s * self.cycle_s
    }
    pub fn limbs(&self) -> Vec<Limb> {
        if self.pattern.uses_crutches() {
            vec![Limb::LeftFoot, Limb::RightFoot, Limb::LeftCrutch, Limb::RightCrutch]
        } else {
            vec![Limb::LeftFoot, Limb::RightFoot]
        }
    }
    /// (swing start phase, swing duration) of a limb; right foot strike at phase 0 for normal
    /// walking, right crutch off at 0 for crutch gaits.
    pub fn schedule(&self, l: Limb) -> (f64, f64) {
        use GaitPattern::*;
        use Limb::*;
        let (fs, cs) = (self.foot_swing, self.crutch_swing);
        match (self.pattern, l) {
            (Normal, RightFoot) => (1.0 - fs, fs),
            (Normal, LeftFoot) => (0.5 - fs, fs),
            (FourPointAlternating, RightCrutch) => (0.0, cs),
            (FourPointAlternating, LeftFoot) => (0.25, fs),
            (FourPointAlternating, LeftCrutch) => (0.5, cs),
            (FourPointAlternating, RightFoot) => (0.75, fs),
            (FourPointNonAlternating, RightCrutch) => (0.0, cs),
            (FourPointNonAlternating, RightFoot) => (0.25, fs),
            (FourPointNonAlternating, LeftCrutch) => (0.5, cs),
            (FourPointNonAlternating, LeftFoot) => (0.75, fs),
            (TwoPoint, RightCrutch) | (TwoPoint, LeftFoot) => (0.0, if l.is_foot() { fs } else { cs }),
            (TwoPoint, LeftCrutch) | (TwoPoint, RightFoot) => (0.5, if l.is_foot() { fs } else { cs }),
            (SwingThrough, LeftCrutch) | (SwingThrough, RightCrutch) => (0.0, cs),
            (SwingThrough, LeftFoot) | (SwingThrough, RightFoot) => (0.45, fs),
            (Normal, _) => (0.0, 0.0),
        }
    }
    /// Forward offset of a limb's support from the pelvis origin at mid-support.
    fn ahead(&self, l: Limb) -> f64 {
        match (l.is_foot(), self.pattern) {
            (true, GaitPattern::SwingThrough) => -0.05,
            (true, _) => {
                if self.orthosis.is_some() {
                    -0.13
                } else {
                    -0.10
                }
            }
            (false, GaitPattern::SwingThrough) => 0.10,
            (false, _) => 0.05,
        }
    }
    fn lateral(&self, l: Limb) -> f64 {
        let w = if l.is_foot() {
            self.step_width_m / 2.0
        } else {
            self.crutch_width_m
        };
        if l.is_left() {
            -w
        } else {
            w
        }
    }
}

/// Smooth step with zero first and second derivatives at 0 and 1.
pub fn quintic(u: f64) -> (f64, f64, f64) {
    let u = u.clamp(0.0, 1.0);
    (
        u * u * u * (10.0 - 15.0 * u + 6.0 * u * u),
        30.0 * u * u * (1.0 - u) * (1.0 - u),
        60.0 * u * (1.0 - u) * (1.0 - 2.0 * u),
    )
}

/// Bump 64 τ³(1−τ)³: 0 with zero derivatives at both ends, 1 at the middle.
pub fn bump(u: f64) -> f64 {
    if !(0.0..=1.0).contains(&u) {
        return 0.0;
    }
    64.0 * (u * (1.0 - u)).powi(3)
}

/// Where a limb is at time t.
#[derive(Clone, Copy, Debug)]
pub struct LimbState {
    pub contact: bool,
    /// Support index (the one stood on, or the one swung towards).
    pub support: i64,
    /// Fraction of stance or of swing elapsed.
    pub frac: f64,
    /// Target: forward coordinate, height above the contact height, lateral coordinate.
    pub x: f64,
    pub lift: f64,
    pub z: f64,
    /// Swing foot pitch (toe down positive), without the heel rise.
    pub pitch: f64,
    /// Heel rise (rad, toe down positive): the calcaneus pitched about the MTP axis, the
    /// toes flat (terminal stance, and shed over the start of swing).
    pub rise: f64,
}

/// Half the vertical excursion of the pelvis reference in normal walking.
pub const PELVIS_BOB_M: f64 = 0.015;

/// Fraction of swing over which the toe-off heel rise is shed.
pub const HEEL_RISE_SHED: f64 = 0.5;

impl MotionParams {
    fn support_x(&self, l: Limb, k: i64) -> f64 {
        let (p0, d) = self.schedule(l);
        let mid = (k as f64 + p0 + d + k as f64 + 1.0 + p0) / 2.0 * self.cycle_s;
        self.x_start_m + self.speed_m_s * mid + self.ahead(l)
    }
    /// Strike and off times of support k.
    pub fn support_times(&self, l: Limb, k: i64) -> (f64, f64) {
        let (p0, d) = self.schedule(l);
        ((k as f64 + p0 + d) * self.cycle_s, (k as f64 + 1.0 + p0) * self.cycle_s)
    }
    pub fn limb_state(&self, l: Limb, t: f64) -> LimbState {
        let (p0, d) = self.schedule(l);
        let u = t / self.cycle_s - p0;
        let k = u.floor();
        let frac = u - k;
        let k = k as i64;
        let z = self.lateral(l);
        if frac < d {
            let tau = frac / d;
            let (s, _, _) = quintic(tau);
            let (xa, xb) = (self.support_x(l, k - 1), self.support_x(l, k));
            let h = if l.is_foot() {
                self.foot_lift_m
            } else {
                self.crutch_lift_m
            };
            let free = l.is_foot() && self.orthosis.is_none();
            // toes down through initial swing (the foot follows the shank as the knee flexes,
            // so the ankle stays near neutral), level again by strike
            // (normal walking; the slower crutch gaits keep a small toe-down-then-up profile)
            let pitch = match (free, self.pattern) {
                (false, _) => 0.0,
                (true, GaitPattern::Normal) => 0.6 * bump(tau) * (0.6 * PI * tau).cos(),
                (true, _) => 0.25 * bump(tau) * (PI * tau).cos(),
            };
            let rise = if free {
                self.heel_rise_rad * (1.0 - quintic(tau / HEEL_RISE_SHED).0)
            } else {
                0.0
            };
            LimbState {
                contact: false,
                support: k,
                frac: tau,
                x: xa + s * (xb - xa),
                lift: h * bump(tau),
                z,
                pitch,
                rise,
            }
        } else {
            let sf = (frac - d) / (1.0 - d);
            let rise = if l.is_foot() && self.orthosis.is_none() {
                self.heel_rise_rad * quintic((sf - self.heel_off_frac) / (1.0 - self.heel_off_frac)).0
            } else {
                0.0
            };
            LimbState {
                contact: true,
                support: k,
                frac: sf,
                x: self.support_x(l, k),
                lift: 0.0,
                z,
                pitch: 0.0,
                rise,
            }
        }
    }
    /// KAFO knee flexion at time t (Eq. 3.8 in swing, 0 in stance).
    pub fn kafo_knee(&self, l: Limb, t: f64) -> f64 {
        let ka = match self.orthosis {
            Some(Orthosis::Kafo { max_flexion_rad }) => max_flexion_rad,
            _ => return 0.0,
        };
        let s = self.limb_state(l, t);
        if s.contact {
            return 0.0;
        }
        let tc = self.schedule(l).1 * self.cycle_s;
        let tt = s.frac * tc;
        let arg = 2.0 * PI * tt / tc - self.kafo_ks * (PI * tt / tc).sin() - self.kafo_kw * (2.0 * PI * tt / tc).sin();
        ka / 2.0 * (1.0 - arg.cos())
    }
}

/// One hard constraint of the per-frame problem.
#[derive(Clone, Debug)]
pub enum Constraint {
    /// Body point (body frame) at a ground position.
    Point {
        body: usize,
        local: Vector3<f64>,
        target: Vector3<f64>,
    },
    /// Body orientation equal to `target` (vee of the skew part of R Rtᵀ = 0).
    Orient { body: usize, target: Matrix3<f64> },
    /// Rolling rocker: `(C_x − ρ φ, C_y, C_z) = target`, C = body point `centre`.
    Rolling {
        body: usize,
        centre: Vector3<f64>,
        radius: f64,
        target: Vector3<f64>,
    },
    /// A generalised coordinate value.
    Dof { g: usize, value: f64 },
}

impl Constraint {
    fn rows(&self) -> usize {
        match self {
            Constraint::Dof { .. } => 1,
            _ => 3,
        }
    }
}

/// Foot pitch (toe down positive) from a body rotation: asin(−(R e_x)_y).
pub fn pitch_of(r: &Matrix3<f64>) -> f64 {
    (-r[(1, 0)]).clamp(-1.0, 1.0).asin()
}

fn skew_vee(m: &Matrix3<f64>) -> Vector3<f64> {
    Vector3::new(m[(2, 1)] - m[(1, 2)], m[(0, 2)] - m[(2, 0)], m[(1, 0)] - m[(0, 1)]) * 0.5
}

/// Angular-velocity Jacobian (3 × ndof) of body b from point Jacobians.
fn angular_jacobian(model: &Model, ws: &Workspace<f64>, b: usize, scratch: &mut DMatrix<f64>) -> DMatrix<f64> {
    let n = model.ndof();
    scratch.fill(0.0);
    let o = ws.pos[b];
    add_point_jacobian(model, ws, b, &o, 0, scratch);
    let jo = scratch.rows(0, 3).into_owned();
    let mut jw = DMatrix::zeros(3, n);
    for k in 0..3 {
        let mut u = Vector3::zeros();
        u[k] = 1.0;
        scratch.fill(0.0);
        add_point_jacobian(model, ws, b, &(o + u), 0, scratch);
        // d = J_w × u (column-wise); ω = ½ Σ u × (ω × u)
        for c in 0..n {
            let d = Vector3::new(
                scratch[(0, c)] - jo[(0, c)],
                scratch[(1, c)] - jo[(1, c)],
                scratch[(2, c)] - jo[(2, c)],
            );
            let w = u.cross(&d) * 0.5;
            for r in 0..3 {
                jw[(r, c)] += w[r];
            }
        }
    }
    jw
}

/// Constrained IK solver (Gauss–Newton on the KKT system).
pub struct Ik<'a> {
    pub model: &'a Model,
    ws: Workspace<f64>,
    scratch: DMatrix<f64>,
}

impl<'a> Ik<'a> {
    pub fn new(model: &'a Model) -> Self {
        Ik {
            model,
            ws: Workspace::new(model),
            scratch: DMatrix::zeros(3, model.ndof()),
        }
    }

    fn eval(&mut self, q: &[f64], cons: &[Constraint], c: &mut DVector<f64>, jac: &mut DMatrix<f64>) {
        let model = self.model;
        forward_kinematics(model, &mut self.ws, q);
        jac.fill(0.0);
        let mut row = 0;
        for k in cons {
            match k {
                Constraint::Point { body, local, target } => {
                    let p = self.ws.pos[*body] + self.ws.rot[*body] * local;
                    for i in 0..3 {
                        c[row + i] = p[i] - target[i];
                    }
                    add_point_jacobian(model, &self.ws, *body, &p, row, jac);
                }
                Constraint::Orient { body, target } => {
                    let e = skew_vee(&(self.ws.rot[*body] * target.transpose()));
                    let jw = angular_jacobian(model, &self.ws, *body, &mut self.scratch);
                    for i in 0..3 {
                        c[row + i] = e[i];
                        for g in 0..q.len() {
                            jac[(row + i, g)] = jw[(i, g)];
                        }
                    }
                }
                Constraint::Rolling {
                    body,
                    centre,
                    radius,
                    target,
                } => {
                    let r = self.ws.rot[*body];
                    let p = self.ws.pos[*body] + r * centre;
                    let phi = pitch_of(&r);
                    add_point_jacobian(model, &self.ws, *body, &p, row, jac);
                    let jw = angular_jacobian(model, &self.ws, *body, &mut self.scratch);
                    let f = r.column(0).into_owned();
                    let a = f.cross(&Vector3::y());
                    let k = -1.0 / phi.cos();
                    for g in 0..q.len() {
                        let dfy = a.x * jw[(0, g)] + a.y * jw[(1, g)] + a.z * jw[(2, g)];
                        jac[(row, g)] -= radius * k * dfy;
                    }
                    c[row] = p.x - radius * phi - target.x;
                    c[row + 1] = p.y - target.y;
                    c[row + 2] = p.z - target.z;
                }
                Constraint::Dof { g, value } => {
                    c[row] = q[*g] - value;
                    jac[(row, *g)] = 1.0;
                }
            }
            row += k.rows();
        }
    }

    /// Solve in place from the initial guess `q`. Returns the final constraint violation.
    pub fn solve(&mut self, q: &mut [f64], qref: &[f64], w: &[f64], cons: &[Constraint]) -> Result<f64, SynthError> {
        self.solve_it(q, qref, w, cons, 200)
    }
    pub fn solve_it(
        &mut self,
        q: &mut [f64],
        qref: &[f64],
        w: &[f64],
        cons: &[Constraint],
        max_it: usize,
    ) -> Result<f64, SynthError> {
        let n = q.len();
        let m: usize = cons.iter().map(|c| c.rows()).sum();
        let mut c = DVector::zeros(m);
        let mut jac = DMatrix::zeros(m, n);
        let mut kkt = DMatrix::zeros(n + m, n + m);
        let mut rhs = DVector::zeros(n + m);
        for it in 0..max_it {
            self.eval(q, cons, &mut c, &mut jac);
            kkt.fill(0.0);
            for g in 0..n {
                // damping changes the step, not the fixed point (rhs unchanged)
                kkt[(g, g)] = w[g] + 0.05;
                rhs[g] = -w[g] * (q[g] - qref[g]);
            }
            for r in 0..m {
                for g in 0..n {
                    kkt[(n + r, g)] = jac[(r, g)];
                    kkt[(g, n + r)] = jac[(r, g)];
                }
                rhs[n + r] = -c[r];
            }
            let sol = kkt
                .clone()
                .lu()
                .solve(&rhs)
                .ok_or_else(|| SynthError::Kinematics("singular IK system".into()))?;
            let mut step = 0.0f64;
            for g in 0..n {
                let d = sol[g].clamp(-0.3, 0.3);
                q[g] += d;
                step = step.max(d.abs());
            }
            if std::env::var("SYNTH_IK_DEBUG").is_ok() {
                eprintln!("it {it} viol {:.3e} step {step:.3e}", c.amax());
            }
            if step < 1e-12 && it > 0 {
                break;
            }
        }
        self.eval(q, cons, &mut c, &mut jac);
        let viol = c.amax();
        if !(viol < 1e-9) {
            return Err(SynthError::Kinematics(format!(
                "IK did not converge (violation {viol:.3e})"
            )));
        }
        Ok(viol)
    }
}

/// Indices and geometry the motion needs from the model.
pub struct ModelInfo {
    pub ndof: usize,
    pub names: Vec<String>,
    pub calcn: [usize; 2],
    pub crutch: Option<[usize; 2]>,
    pub tip_radius: f64,
    /// Sole height of the calcaneus origin in a flat stance.
    pub sole_y: f64,
    /// MTP joint centre in the calcaneus frame (left, right): the heel-rise pivot.
    pub mtp: [Vector3<f64>; 2],
    pub rocker_centre: Vector3<f64>,
}

impl ModelInfo {
    pub fn new(model: &Model, p: &MotionParams) -> Result<Self, SynthError> {
        let b = |n: &str| {
            model
                .body_index(n)
                .ok_or_else(|| SynthError::Model(format!("no body {n}")))
        };
        let calcn = [b("calcn_l")?, b("calcn_r")?];
        let crutch = if p.pattern.uses_crutches() {
            Some([b("crutch_l")?, b("crutch_r")?])
        } else {
            None
        };
        let tip_radius = model
            .def()
            .contacts
            .iter()
            .find(|c| c.name == "crutch_r_tip")
            .map(|c| match c.shape {
                gaitlab_body::ContactShape::Point { radius } => radius,
                _ => 0.02,
            })
            .unwrap_or(0.02);
        let sole_y = 0.02;
        let mtp_at = |j: &str| {
            model
                .def()
                .joints
                .iter()
                .find(|d| d.name == j)
                .map(|d| d.parent_frame.translation)
                .ok_or_else(|| SynthError::Model(format!("no joint {j}")))
        };
        let mtp = [mtp_at("mtp_l")?, mtp_at("mtp_r")?];
        let rocker_centre = Vector3::new(0.09, -sole_y + p.rocker_radius_m, 0.0);
        Ok(ModelInfo {
            ndof: model.ndof(),
            names: model.dof_names().iter().map(|s| s.to_string()).collect(),
            calcn,
            crutch,
            tip_radius,
            sole_y,
            mtp,
            rocker_centre,
        })
    }
    pub fn dof(&self, model: &Model, name: &str) -> Option<usize> {
        model.dof_index(name)
    }
}

/// Reference (soft) coordinates and weights at time t.
fn reference(model: &Model, p: &MotionParams, t: f64) -> (Vec<f64>, Vec<f64>) {
    let n = model.ndof();
    let mut q = model.default_q();
    let mut w = vec![1.0; n];
    let ph = if p.speed_m_s == 0.0 {
        0.0
    } else {
        2.0 * PI * t / p.cycle_s
    };
    let crutch = p.pattern.uses_crutches();
    let orth = p.orthosis.is_some();
    let mut set = |name: &str, v: f64, wt: f64| {
        if let Some(g) = model.dof_index(name) {
            q[g] = v;
            w[g] = wt;
        }
    };
    // the balance filter's correction (keeps the zero-moment point over the support)
    let (dx, dz) = p.balance.as_ref().map_or((0.0, 0.0), |c| c.at(t));
    set(
        "pelvis_tx",
        p.x_start_m + p.speed_m_s * t + dx,
        if crutch { 1000.0 } else { 100.0 },
    );
    // normal walking: lowest in the middle of each double support (right strike at phase 0,
    // left off at 0.5 − swing), highest at mid-stance
    let ty = if p.pattern == GaitPattern::Normal {
        let ds_mid = 2.0 * PI * (0.5 - p.foot_swing) / 2.0;
        p.pelvis_height_m - PELVIS_BOB_M * (2.0 * (ph - ds_mid)).cos()
    } else {
        p.pelvis_height_m + 0.01 * (2.0 * ph).cos()
    };
    set(
        "pelvis_ty",
        ty,
        if orth {
            1.0
        } else if crutch {
            1000.0
        } else {
            10.0
        },
    );
    set("pelvis_tz", 0.015 * ph.sin() + dz, 100.0);
    set("pelvis_tilt", if crutch { -0.15 } else { -0.05 }, 10.0);
    set("pelvis_list", 0.04 * ph.sin(), if orth { 0.1 } else { 10.0 });
    set("pelvis_rotation", 0.06 * ph.cos(), 10.0);
    set(
        "lumbar_extension",
        if crutch { 0.10 } else { 0.0 } + 0.02 * (2.0 * ph).sin(),
        10.0,
    );
    set("lumbar_bending", -0.02 * ph.sin(), 10.0);
    set("lumbar_rotation", -0.05 * ph.cos(), 10.0);
    for (s, sign) in [("r", 1.0), ("l", -1.0)] {
        let leg_w = 1e-3;
        for d in [
            "hip_flexion",
            "hip_adduction",
            "hip_rotation",
            "knee_angle",
            "ankle_angle",
            "subtalar_angle",
        ] {
            let v = match d {
                "hip_flexion" => 0.2,
                "knee_angle" => 0.3,
                _ => 0.0,
            };
            // orthosis legs (knee locked or prescribed, ankle locked): the long-axis rotation of
            // the straight leg is nearly a null direction of the contact constraints, so it
            // needs a real weight or the solution drifts over the frames (feet turned out)
            let wt = match (orth, d) {
                (true, "hip_rotation") => 10.0,
                (true, "hip_adduction") => 0.1,
                _ => leg_w,
            };
            set(&format!("{d}_{s}"), v, wt);
        }
        // the toes stay flat under a heel rise (nothing else holds them: the reference is met)
        let foot = if sign > 0.0 { Limb::RightFoot } else { Limb::LeftFoot };
        set(&format!("mtp_angle_{s}"), p.limb_state(foot, t).rise, 10.0);
        if crutch {
            set(&format!("arm_flex_{s}"), 0.25, 1.0);
            set(&format!("arm_add_{s}"), -0.15, 1.0);
            set(&format!("arm_rot_{s}"), 0.0, 1.0);
            set(&format!("elbow_flex_{s}"), 0.5, 1.0);
            set(&format!("pro_sup_{s}"), 0.0, 1.0);
            set(&format!("wrist_flex_{s}"), -0.5, 1.0);
            set(&format!("wrist_dev_{s}"), 0.0, 1.0);
        } else {
            set(&format!("arm_flex_{s}"), -sign * 0.3 * ph.sin(), 10.0);
            set(&format!("arm_add_{s}"), -0.1, 10.0);
            set(&format!("arm_rot_{s}"), 0.0, 10.0);
            set(&format!("elbow_flex_{s}"), 0.35 - sign * 0.15 * ph.sin(), 10.0);
            set(&format!("pro_sup_{s}"), 0.0, 10.0);
            set(&format!("wrist_flex_{s}"), 0.0, 10.0);
            set(&format!("wrist_dev_{s}"), 0.0, 10.0);
        }
    }
    (q, w)
}

/// The hard constraints at time t.
fn constraints(model: &Model, info: &ModelInfo, p: &MotionParams, t: f64) -> Vec<Constraint> {
    let mut out = vec![];
    for l in p.limbs() {
        let s = p.limb_state(l, t);
        let side = if l.is_left() { 0 } else { 1 };
        if l.is_foot() {
            let b = info.calcn[side];
            match p.orthosis {
                None => {
                    // pitch about the lateral axis (toe down positive = rotation about −z); the
                    // heel rise turns the calcaneus about the MTP centre m: o = o_flat + m − R m
                    let pitch_z = |a: f64| {
                        let (c, sn) = (a.cos(), a.sin());
                        Matrix3::new(c, sn, 0.0, -sn, c, 0.0, 0.0, 0.0, 1.0)
                    };
                    let m = info.mtp[side];
                    let rise = m - pitch_z(s.rise) * m;
                    out.push(Constraint::Point {
                        body: b,
                        local: Vector3::zeros(),
                        target: Vector3::new(s.x, info.sole_y + s.lift, s.z) + rise,
                    });
                    out.push(Constraint::Orient {
                        body: b,
                        target: pitch_z(s.pitch + s.rise),
                    });
                }
                Some(_) => {
                    out.push(Constraint::Rolling {
                        body: b,
                        centre: info.rocker_centre,
                        radius: p.rocker_radius_m,
                        target: Vector3::new(s.x + info.rocker_centre.x, p.rocker_radius_m + s.lift, s.z),
                    });
                    let knee = if l.is_left() { "knee_angle_l" } else { "knee_angle_r" };
                    if let Some(g) = model.dof_index(knee) {
                        out.push(Constraint::Dof {
                            g,
                            value: p.kafo_knee(l, t),
                        });
                    }
                }
            }
        } else if let Some(cr) = info.crutch {
            out.push(Constraint::Point {
                body: cr[side],
                local: Vector3::zeros(),
                target: Vector3::new(s.x, info.tip_radius + s.lift, s.z),
            });
        }
    }
    out
}

/// Kinematics of one trial at the frame times.
#[derive(Clone, Debug)]
pub struct MotionFrames {
    pub times: Vec<f64>,
    pub q: Vec<Vec<f64>>,
    pub qd: Vec<Vec<f64>>,
    pub qdd: Vec<Vec<f64>>,
}

fn initial_guess(model: &Model, p: &MotionParams) -> Vec<f64> {
    let (mut q, _) = reference(model, p, 0.0);
    for s in ["r", "l"] {
        if let Some(g) = model.dof_index(&format!("knee_angle_{s}")) {
            q[g] = if p.orthosis.is_some() { 0.0 } else { 0.3 };
        }
        if let Some(g) = model.dof_index(&format!("hip_flexion_{s}")) {
            q[g] = 0.15;
        }
        if let Some(g) = model.dof_index(&format!("ankle_angle_{s}")) {
            q[g] = 0.1;
        }
    }
    q
}

/// Solve the motion at `times` (s).
pub fn solve_motion(model: &Model, p: &MotionParams, times: &[f64]) -> Result<MotionFrames, SynthError> {
    let info = ModelInfo::new(model, p)?;
    let mut ik = Ik::new(model);
    let h = 1e-3;
    let mut q = initial_guess(model, p);
    // settle the first frame gradually from the reference pose
    let mut out = MotionFrames {
        times: times.to_vec(),
        q: vec![],
        qd: vec![],
        qdd: vec![],
    };
    for (i, &t) in times.iter().enumerate() {
        let (qr, w) = reference(model, p, t);
        let cons = constraints(model, &info, p, t);
        ik.solve_it(&mut q, &qr, &w, &cons, if i == 0 { 400 } else { 200 })
            .map_err(|e| SynthError::Kinematics(format!("{e} at t = {t:.3} s (frame {i})")))?;
        let mut qs = [q.clone(), q.clone()];
        for (k, dt) in [-h, h].iter().enumerate() {
            let (qr, w) = reference(model, p, t + dt);
            let cons = constraints(model, &info, p, t + dt);
            ik.solve(&mut qs[k], &qr, &w, &cons)
                .map_err(|e| SynthError::Kinematics(format!("{e} at t = {:.3} s", t + dt)))?;
        }
        out.qd
            .push((0..q.len()).map(|g| (qs[1][g] - qs[0][g]) / (2.0 * h)).collect());
        out.qdd.push(
            (0..q.len())
                .map(|g| (qs[1][g] - 2.0 * q[g] + qs[0][g]) / (h * h))
                .collect(),
        );
        out.q.push(q.clone());
    }
    Ok(out)
}
