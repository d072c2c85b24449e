//! External loads that make a motion dynamically consistent.
//!
//! At each frame the six pelvis residuals of inverse dynamics without external loads, `τ₀`, are
//! distributed over the contact elements in contact (feet, crutch tips). Each element carries
//! a wrench `p_e = (F, M)` (force at a prior contact point `r_e` on the floor plus a moment about
//! it); the pelvis residuals are affine in the wrenches, `τ(p) = τ₀ + A p`, with `A` built
//! column by column from inverse dynamics with unit loads.
//!
//! **Constrained split (QP, Clarabel).** Each element pushes at a few floor points: the four
//! corners of its sole patch ([`sole_patch`]: heel to toe × ±4.5 cm for a flat sole; ±3 cm ×
//! ±4.5 cm about the rolling contact line of an orthosis rocker sole) or its crutch tip. Every
//! point force lies in its friction cone `‖(f_x, f_z)‖ ≤ μ f_y` (exact second-order cone,
//! μ = [`FRICTION_QP`] = 0.78, a margin below the checked [`FRICTION`] = 0.8), which also makes
//! `f_y ≥ 0`; so the element's normal force is ≥ 0, its horizontal force ≤ μ·normal and its
//! centre of pressure inside the patch. The point-force wrenches must cancel `τ₀` exactly
//! (equality constraint, then a tiny least-norm polish to round-off); the cost is
//! `Σ_e Σ_i ‖f_i‖² / s_e` with `s_e(t) ∈ (0, 1]` a smooth share that ramps up after contact and
//! down before release (loads start and end near zero). Crutch tips carry no moment.
//!
//! **Fallback.** Where the QP is infeasible — the motion's kinematics need a pull, a centre of
//! pressure outside the soles, more friction or more free moment than the soles' friction
//! couples give (the motions are balanced first, [`crate::balance`], so this is rare: none in
//! the crutch-orthosis walks, a few frames after toe-off in normal walking) — the frame falls
//! back to the weighted least-norm
//! split `p = D Aᵀ (A D Aᵀ)⁻¹ (−τ₀)`, `D = diag(s_e I₃, s_e L_e² I₃)` (L_e: 25 cm for a foot,
//! 0.1 mm for a crutch tip), which keeps the equality exact but not the physics; such frames are
//! counted in [`LoadStats::fallback_frames`], and the min normal force / friction excess of the
//! trial are in [`LoadStats`]. A foot's wrench is written as a force at its centre of pressure
//! on the floor plus a vertical free moment. Either way inverse dynamics with these loads leaves
//! pelvis residuals at round-off (tested < 1e-6).

use gaitlab_body::{forward_kinematics, inverse_dynamics, ExternalLoad, Model, Workspace};
use nalgebra::{DMatrix, DVector, Matrix3, Vector3};

use crate::motion::{pitch_of, quintic, Limb, ModelInfo, MotionFrames, MotionParams};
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
        ExternalLoad {
            body: self.body,
            force: self.force,
            point: self.point,
            torque: self.moment,
        }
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
    /// Largest `|F_horizontal| − μ F_vertical` over all elements in contact (N; ≤ 0 when the
    /// friction cones hold), μ = [`FRICTION`].
    pub max_friction_excess_n: f64,
    /// Frames where the constrained split (QP) failed and the least-norm split was used.
    pub fallback_frames: usize,
}

/// Friction coefficient the loads respect (the QP uses [`FRICTION_QP`], a small margin below).
pub const FRICTION: f64 = 0.8;
pub const FRICTION_QP: f64 = 0.78;

/// Contact patch of a foot in its own (horizontal) axes about the prior point: forward
/// extent and lateral half width. Flat sole: heel to toe; rocker sole (orthosis): a short patch
/// about the rolling contact line.
pub fn sole_patch(p: &MotionParams) -> ([f64; 2], f64) {
    match p.orthosis {
        None => ([-0.03, 0.22], 0.045),
        Some(_) => ([-0.03, 0.03], 0.045),
    }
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
pub fn prior_point(info: &ModelInfo, p: &MotionParams, l: Limb, ws: &Workspace<f64>, t: f64) -> (usize, Vector3<f64>) {
    let side = if l.is_left() { 0 } else { 1 };
    if l.is_foot() {
        let b = info.calcn[side];
        let r = ws.rot[b];
        match p.orthosis {
            None => {
                let s = p.limb_state(l, t);
                // heel → forefoot (6 cm inside either end of the flat sole patch) over stance,
                // or, with a heel rise, by heel off, then 2 cm behind the MTP line it turns about
                let (o, ex) = flat_sole_frame(info, side, ws);
                let flat = if p.heel_rise_rad > 0.0 {
                    (s.frac / p.heel_off_frac.max(1e-9)).min(1.0)
                } else {
                    s.frac
                };
                let x = 0.03 + 0.13 * flat;
                (b, o + ex * x)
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
    let mut out = FrameLoads {
        loads: vec![],
        stats: LoadStats {
            min_normal_n: f64::INFINITY,
            max_friction_excess_n: f64::NEG_INFINITY,
            ..Default::default()
        },
    };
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
            return Err(SynthError::Dynamics(format!(
                "no contact at t = {t:.3} s (flight phase)"
            )));
        }
        let np = 6 * elems.len();
        let mut a = DMatrix::zeros(6, np);
        let mut dvec = DVector::zeros(np);
        for (e, &(_, l, s, b, pt)) in elems.iter().enumerate() {
            let lm: f64 = if l.is_foot() { 0.25 } else { 1e-4 };
            let resp = root_response(model, &mut ws, (q, qd, qdd), &tau0, b, pt);
            for k in 0..6 {
                for r in 0..6 {
                    a[(r, 6 * e + k)] = resp[(r, k)];
                }
                dvec[6 * e + k] = if k < 3 { s } else { s * lm * lm };
            }
        }
        let rhs = DVector::from_iterator(6, tau0.iter().map(|v| -v));
        // constrained split (QP); the least-norm split if the QP fails
        let pts: Vec<Vec<Vector3<f64>>> = elems
            .iter()
            .map(|&(_, l, _, _, _)| contact_points(&info, p, l, &ws_fk(model, &mut ws, q)))
            .collect();
        let shares: Vec<f64> = elems.iter().map(|e| e.2).collect();
        let pv = match qp_split(
            &a,
            &rhs,
            &elems.iter().map(|e| e.4).collect::<Vec<_>>(),
            &pts,
            &shares,
            model.total_mass() * 9.80665,
        ) {
            Some(v) => v,
            None => {
                out.stats.fallback_frames += 1;
                let ad = DMatrix::from_fn(6, np, |r, c| a[(r, c)] * dvec[c]);
                let mmat = &ad * a.transpose();
                let y = mmat.lu().solve(&rhs).ok_or_else(|| {
                    SynthError::Dynamics(format!("contacts cannot balance the residuals at t = {t:.3} s"))
                })?;
                ad.transpose() * y
            }
        };
        for (e, &(li, l, _s, b, pt)) in elems.iter().enumerate() {
            let force = Vector3::new(pv[6 * e], pv[6 * e + 1], pv[6 * e + 2]);
            let mom = Vector3::new(pv[6 * e + 3], pv[6 * e + 4], pv[6 * e + 5]);
            let el = if l.is_foot() && force.y > 1e-3 {
                let d = Vector3::new(mom.z / force.y, 0.0, -mom.x / force.y);
                let tz = mom.y - (d.z * force.x - d.x * force.z);
                ElementLoad {
                    body: b,
                    force,
                    point: pt + d,
                    moment: Vector3::new(0.0, tz, 0.0),
                }
            } else {
                ElementLoad {
                    body: b,
                    force,
                    point: pt,
                    moment: mom,
                }
            };
            if !l.is_foot() {
                out.stats.max_tip_moment_nm = out.stats.max_tip_moment_nm.max(el.moment.norm());
            }
            out.stats.min_normal_n = out.stats.min_normal_n.min(force.y);
            let h = (force.x * force.x + force.z * force.z).sqrt();
            if force.y > 20.0 {
                out.stats.max_friction_ratio = out.stats.max_friction_ratio.max(h / force.y);
            }
            out.stats.max_friction_excess_n = out.stats.max_friction_excess_n.max(h - FRICTION * force.y);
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

/// How the six root (pelvis) residuals respond to a unit force along each axis (columns 0–2)
/// and a unit torque about each axis (columns 3–5) applied to `body` at the lab-frame `point`:
/// column k = τ_root(with load k) − `tau0` (the residuals are affine in the loads).
pub fn root_response(
    model: &Model,
    ws: &mut Workspace<f64>,
    (q, qd, qdd): (&[f64], &[f64], &[f64]),
    tau0: &[f64],
    body: usize,
    point: Vector3<f64>,
) -> nalgebra::Matrix6<f64> {
    let mut tau = vec![0.0; model.ndof()];
    let mut out = nalgebra::Matrix6::zeros();
    for k in 0..6 {
        let (mut force, mut torque) = (Vector3::zeros(), Vector3::zeros());
        if k < 3 {
            force[k] = 1.0;
        } else {
            torque[k - 3] = 1.0;
        }
        inverse_dynamics(
            model,
            ws,
            q,
            qd,
            qdd,
            &[ExternalLoad {
                body,
                force,
                point,
                torque,
            }],
            &mut tau,
        );
        for r in 0..6 {
            out[(r, k)] = tau[r] - tau0[r];
        }
    }
    out
}

/// Forward kinematics into `ws` (returns it for chaining).
fn ws_fk<'w>(model: &Model, ws: &'w mut Workspace<f64>, q: &[f64]) -> &'w Workspace<f64> {
    forward_kinematics(model, ws, q);
    ws
}

/// Horizontal unit vector along a body's x axis.
fn horizontal_x(r: &Matrix3<f64>) -> Vector3<f64> {
    let mut ex = r * Vector3::x();
    ex.y = 0.0;
    ex.normalize()
}

/// Floor frame of a free foot's sole as if it were flat: origin under the calcaneus origin of
/// the flat foot (the MTP line, which a heel rise turns about, projected and moved back by its
/// x in the calcaneus), and the horizontal forward axis.
fn flat_sole_frame(info: &ModelInfo, side: usize, ws: &Workspace<f64>) -> (Vector3<f64>, Vector3<f64>) {
    let b = info.calcn[side];
    let r = ws.rot[b];
    let ex = horizontal_x(&r);
    let m = info.mtp[side];
    let mut o = ws.pos[b] + r * m - ex * m.x;
    o.y = 0.0;
    (o, ex)
}

/// Floor points a contact element can push at: the four corners of the sole patch
/// ([`sole_patch`], in the foot's horizontal axes) or the crutch tip.
pub fn contact_points(info: &ModelInfo, p: &MotionParams, l: Limb, ws: &Workspace<f64>) -> Vec<Vector3<f64>> {
    let side = if l.is_left() { 0 } else { 1 };
    if !l.is_foot() {
        let b = info.crutch.expect("crutch model")[side];
        let mut pt = ws.pos[b];
        pt.y -= info.tip_radius;
        return vec![pt];
    }
    let b = info.calcn[side];
    let r = ws.rot[b];
    let (o, ex) = match p.orthosis {
        None => flat_sole_frame(info, side, ws),
        Some(_) => {
            let mut o = ws.pos[b] + r * info.rocker_centre;
            o.y = 0.0;
            (o, horizontal_x(&r))
        }
    };
    let ez = ex.cross(&Vector3::y()).normalize() * -1.0;
    let ez = if ez.dot(&(r * Vector3::z())) < 0.0 { -ez } else { ez };
    let (mut ax, hw) = sole_patch(p);
    if p.orthosis.is_none() {
        // a rising heel leaves the forefoot: the patch's heel edge moves to 3 cm behind the MTP
        // line over the first 3° of rise (continuous, so the split stays continuous)
        let rise = pitch_of(&r).max(0.0);
        let back = info.mtp[side].x - 0.03;
        ax[0] += (back - ax[0]) * quintic(rise / 3f64.to_radians()).0;
    }
    let mut v = vec![];
    for a in ax {
        for w in [-hw, hw] {
            v.push(o + ex * a + ez * w);
        }
    }
    v
}

/// The constrained split: point forces `f_i` at the contact points, each in its friction cone
/// (`‖(f_x, f_z)‖ ≤ μ f_y`, which also makes `f_y ≥ 0`), whose wrenches (about the prior
/// points, through `a`) cancel the residuals exactly; cost `Σ_e Σ_i ‖f_i‖² / s_e` (shares
/// ramp the loads in and out). Returns the element wrenches (force, moment about the prior
/// point) stacked like the columns of `a`, or None if the QP fails.
fn qp_split(
    a: &DMatrix<f64>,
    rhs: &DVector<f64>,
    prior: &[Vector3<f64>],
    pts: &[Vec<Vector3<f64>>],
    shares: &[f64],
    bw: f64,
) -> Option<DVector<f64>> {
    use clarabel::algebra::CscMatrix;
    use clarabel::solver::{DefaultSettings, DefaultSolver, IPSolver, SolverStatus, SupportedConeT};
    let ne = prior.len();
    // wrench map per variable (unit force along axis k at point i of element e)
    let mut cols: Vec<(usize, DVector<f64>)> = vec![]; // (element, 6-wrench)
    let mut g_cols: Vec<DVector<f64>> = vec![];
    for e in 0..ne {
        for r in &pts[e] {
            for k in 0..3 {
                let mut f = Vector3::zeros();
                f[k] = 1.0;
                let m = (r - prior[e]).cross(&f);
                let w = DVector::from_vec(vec![f.x, f.y, f.z, m.x, m.y, m.z]);
                let ae = a.columns(6 * e, 6);
                g_cols.push(&ae * &w);
                cols.push((e, w));
            }
        }
    }
    let nv = cols.len();
    let scale = bw; // unknowns in body weights
    let g = DMatrix::from_fn(6, nv, |r, c| g_cols[c][r]);
    // P (upper triangular, diagonal)
    let pdiag: Vec<f64> = cols.iter().map(|(e, _)| 1.0 / shares[*e].max(1e-6)).collect();
    let pm = CscMatrix::new(nv, nv, (0..=nv).collect(), (0..nv).collect(), pdiag.clone());
    let qv = vec![0.0; nv];
    // constraints: 6 equalities, then one SOC(3) per point
    let npts = nv / 3;
    let m = 6 + 3 * npts;
    let mut trip: Vec<Vec<(usize, f64)>> = vec![vec![]; nv];
    for c in 0..nv {
        for r in 0..6 {
            if g[(r, c)] != 0.0 {
                trip[c].push((r, g[(r, c)]));
            }
        }
    }
    for i in 0..npts {
        let row = 6 + 3 * i;
        trip[3 * i + 1].push((row, -FRICTION_QP));
        trip[3 * i].push((row + 1, -1.0));
        trip[3 * i + 2].push((row + 2, -1.0));
    }
    let mut colptr = vec![0];
    let (mut rowval, mut nzval) = (vec![], vec![]);
    for c in 0..nv {
        trip[c].sort_by_key(|x| x.0);
        for &(r, v) in &trip[c] {
            rowval.push(r);
            nzval.push(v);
        }
        colptr.push(rowval.len());
    }
    let am = CscMatrix::new(m, nv, colptr, rowval, nzval);
    let mut b = vec![0.0; m];
    for r in 0..6 {
        b[r] = rhs[r] / scale;
    }
    let mut cones = vec![SupportedConeT::ZeroConeT(6)];
    cones.extend((0..npts).map(|_| SupportedConeT::SecondOrderConeT(3)));
    let settings = DefaultSettings {
        verbose: false,
        tol_feas: 1e-11,
        tol_gap_abs: 1e-11,
        tol_gap_rel: 1e-11,
        max_iter: 200,
        ..DefaultSettings::default()
    };
    let mut solver = DefaultSolver::new(&pm, &qv, &am, &b, &cones, settings).ok()?;
    solver.solve();
    if !matches!(
        solver.solution.status,
        SolverStatus::Solved | SolverStatus::AlmostSolved
    ) {
        return None;
    }
    let mut x = DVector::from_vec(solver.solution.x.iter().map(|v| v * scale).collect());
    // polish the equality to round-off (weighted least-norm correction, tiny)
    for _ in 0..2 {
        let r = rhs - &g * &x;
        let d: Vec<f64> = pdiag.iter().map(|v| 1.0 / v).collect();
        let gd = DMatrix::from_fn(6, nv, |rr, c| g[(rr, c)] * d[c]);
        let y = (&gd * g.transpose()).lu().solve(&r)?;
        x += gd.transpose() * y;
    }
    let mut out = DVector::zeros(6 * ne);
    for (c, (e, w)) in cols.iter().enumerate() {
        for k in 0..6 {
            out[6 * e + k] += w[k] * x[c];
        }
    }
    Some(out)
}
