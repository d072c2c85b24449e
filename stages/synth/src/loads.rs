//! External loads that make a motion dynamically consistent.
//!
//! At each frame the six pelvis residuals of inverse dynamics without external loads, `τ₀`, are
//! distributed over the contact elements in contact (feet, crutch tips). Each element carries
//! a wrench `p_e = (F, M)` (force at a prior contact point `r_e` on the floor plus a moment about
//! it); the pelvis residuals are affine in the wrenches, `τ(p) = τ₀ + A p`, with `A` built
//! column by column from inverse dynamics with unit loads. The loads are the weighted least-norm
//! solution of `A p = −τ₀`:
//!
//! ```text
//!   p = D Aᵀ (A D Aᵀ)⁻¹ (−τ₀),   D = diag(s_e I₃, s_e L_e² I₃)
//! ```
//!
//! with `s_e(t) ∈ (0, 1]` a smooth share that ramps up after contact and down before release
//! (so the loads start and end at zero) and `L_e` the moment length scale (5 cm for a foot, so
//! the centre of pressure stays near the prior point that travels heel to toe; 0.1 mm for a
//! crutch tip, which is essentially a point contact). A foot's wrench is then written as a
//! force at its centre of pressure on the floor plus a vertical free moment (exact whenever the
//! vertical force is not ~0). The equality is solved exactly, so inverse dynamics with these
//! loads leaves pelvis residuals at round-off (tested < 1e-6). Unilaterality and friction are
//! not imposed but measured ([`LoadStats`]).

use gaitlab_body::{inverse_dynamics, ExternalLoad, Model, Workspace};
use nalgebra::{DMatrix, DVector, Vector3};

use crate::motion::{pitch_of, quintic, Limb, MotionFrames, MotionParams, ModelInfo};
use crate::SynthError;

/// Load on one contact element at one frame, **model frame** (y up).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ElementLoad {
    pub body: usize,
    /// Force on the subject (ground reaction), N.
    pub force: Vector3<f64>,
    /// Point of application (centre of pressure / tip contact point on the floor), m.
    pub point: Vector3<f64>,
    /// Free moment (N·m): vertical only for a foot.
    pub moment: Vector3<f64>,
}

impl ElementLoad {
    pub fn external(&self) -> ExternalLoad<f64> {
        ExternalLoad { body: self.body, force: self.force, point: self.point, torque: self.moment }
    }
}

/// Per-frame loads per limb (index = position in `MotionParams::limbs()`).
#[derive(Clone, Debug, Default)]
pub struct FrameLoads {
    pub loads: Vec<Vec<Option<ElementLoad>>>,
    pub stats: LoadStats,
}

#[derive(Clone, Debug, Default, PartialEq)]
pub struct LoadStats {
    /// Largest |pelvis residual| of ID with the loads (N or N·m), over all frames.
    pub max_residual: f64,
    /// Smallest vertical force of an element in contact past its ramps (N).
    pub min_normal_n: f64,
    /// Largest horizontal/vertical force ratio (elements with > 20 N vertical).
    pub max_friction_ratio: f64,
    /// Largest crutch-tip free moment (N·m).
    pub max_tip_moment_nm: f64,
}

/// Smooth share of an element in contact: 0 at strike and off, 1 away from both.
pub fn share(p: &MotionParams, l: Limb, t: f64) -> f64 {
    let s = p.limb_state(l, t);
    if !s.contact {
        return 0.0;
    }
    if p.speed_m_s == 0.0 {
        return 1.0;
    }
    let (p0, d) = p.schedule(l);
    let dur = (1.0 - d) * p.cycle_s;
    let ramp = (0.3 * dur).min(if l.is_foot() { 0.10 } else { 0.08 });
    let (a, b) = (s.frac * dur, (1.0 - s.frac) * dur);
    let _ = p0;
    quintic(a / ramp).0 * quintic(b / ramp).0
}

/// Prior contact point (floor, model frame) and the body of a limb at frame state `ws`.
fn prior_point(info: &ModelInfo, p: &MotionParams, l: Limb, ws: &Workspace<f64>, t: f64) -> (usize, Vector3<f64>) {
    let side = if l.is_left() { 0 } else { 1 };
    if l.is_foot() {
        let b = info.calcn[side];
        let r = ws.rot[b];
        match p.orthosis {
            None => {
                let s = p.limb_state(l, t);
                let x = 0.0 + 0.20 * s.frac;
                let mut pt = ws.pos[b] + r * Vector3::new(x, -info.sole_y, 0.0);
                pt.y = 0.0;
                (b, pt)
            }
            Some(_) => {
                let c = ws.pos[b] + r * info.rocker_centre;
                let _ = pitch_of(&r);
                (b, Vector3::new(c.x, 0.0, c.z))
            }
        }
    } else {
        let b = info.crutch.expect("crutch model")[side];
        let mut pt = ws.pos[b];
        pt.y -= info.tip_radius;
        (b, pt)
    }
}

/// Distribute the pelvis residuals of every frame over the contacts.
pub fn consistent_loads(model: &Model, p: &MotionParams, m: &MotionFrames) -> Result<FrameLoads, SynthError> {
    let info = ModelInfo::new(model, p)?;
    let limbs = p.limbs();
    let n = model.ndof();
    let mut ws = Workspace::<f64>::new(model);
    let mut tau = vec![0.0; n];
    let mut out = FrameLoads { loads: vec![], stats: LoadStats { min_normal_n: f64::INFINITY, ..Default::default() } };
    for (f, &t) in m.times.iter().enumerate() {
        let (q, qd, qdd) = (&m.q[f], &m.qd[f], &m.qdd[f]);
        inverse_dynamics(model, &mut ws, q, qd, qdd, &[], &mut tau);
        let tau0: Vec<f64> = tau[..6].to_vec();
        // elements in contact
        let mut elems = vec![];
        for (li, &l) in limbs.iter().enumerate() {
            let s = share(p, l, t);
            if s > 1e-9 {
                let (b, pt) = prior_point(&info, p, l, &ws, t);
                elems.push((li, l, s, b, pt));
            }
        }
        let mut frame: Vec<Option<ElementLoad>> = vec![None; limbs.len()];
        if elems.is_empty() {
            return Err(SynthError::Dynamics(format!("no contact at t = {t:.3} s (flight phase)")));
        }
        let np = 6 * elems.len();
        let mut a = DMatrix::zeros(6, np);
        let mut dvec = DVector::zeros(np);
        for (e, &(_, l, s, b, pt)) in elems.iter().enumerate() {
            let lm: f64 = if l.is_foot() { 0.25 } else { 1e-4 };
            for k in 0..6 {
                let mut force = Vector3::zeros();
                let mut torque = Vector3::zeros();
                if k < 3 {
                    force[k] = 1.0;
                } else {
                    torque[k - 3] = 1.0;
                }
                inverse_dynamics(model, &mut ws, q, qd, qdd, &[ExternalLoad { body: b, force, point: pt, torque }], &mut tau);
                for r in 0..6 {
                    a[(r, 6 * e + k)] = tau[r] - tau0[r];
                }
                dvec[6 * e + k] = if k < 3 { s } else { s * lm * lm };
            }
        }
        let ad = DMatrix::from_fn(6, np, |r, c| a[(r, c)] * dvec[c]);
        let mmat = &ad * a.transpose();
        let rhs = DVector::from_iterator(6, tau0.iter().map(|v| -v));
        let y = mmat.lu().solve(&rhs).ok_or_else(|| SynthError::Dynamics(format!("contacts cannot balance the residuals at t = {t:.3} s")))?;
        let pv = ad.transpose() * y;
        for (e, &(li, l, _s, b, pt)) in elems.iter().enumerate() {
            let force = Vector3::new(pv[6 * e], pv[6 * e + 1], pv[6 * e + 2]);
            let mom = Vector3::new(pv[6 * e + 3], pv[6 * e + 4], pv[6 * e + 5]);
            let el = if l.is_foot() && force.y.abs() > 1.0 {
                let d = Vector3::new(mom.z / force.y, 0.0, -mom.x / force.y);
                let tz = mom.y - (d.z * force.x - d.x * force.z);
                ElementLoad { body: b, force, point: pt + d, moment: Vector3::new(0.0, tz, 0.0) }
            } else {
                ElementLoad { body: b, force, point: pt, moment: mom }
            };
            if !l.is_foot() {
                out.stats.max_tip_moment_nm = out.stats.max_tip_moment_nm.max(el.moment.norm());
            }
            if share(p, l, t) > 0.999 {
                out.stats.min_normal_n = out.stats.min_normal_n.min(force.y);
            }
            if force.y > 20.0 {
                let h = (force.x * force.x + force.z * force.z).sqrt();
                out.stats.max_friction_ratio = out.stats.max_friction_ratio.max(h / force.y);
            }
            frame[li] = Some(el);
        }
        // verify
        let ext: Vec<_> = frame.iter().flatten().map(|e| e.external()).collect();
        inverse_dynamics(model, &mut ws, q, qd, qdd, &ext, &mut tau);
        let res = tau[..6].iter().fold(0.0f64, |m, v| m.max(v.abs()));
        out.stats.max_residual = out.stats.max_residual.max(res);
        out.loads.push(frame);
    }
    Ok(out)
}
