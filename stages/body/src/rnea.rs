//! Inverse dynamics by recursive Newton–Euler (outward kinematics, inward wrench sums).

use crate::coords::expand;
use crate::kinematics::{forward_kinematics_acc, run};
use crate::model::Model;
use crate::scalar::Scalar;
use crate::spatial::{cmat_vec, cross, dot, lift_v, mat_cvec, mat_tr_vec, mat_vec, scale_cst};
use crate::workspace::Workspace;
use nalgebra::Vector3;

/// External wrench on a body, everything in the ground (lab) frame: a force applied at a
/// point plus a free torque.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ExternalLoad<T: Scalar> {
    pub body: usize,
    pub force: Vector3<T>,
    pub point: Vector3<T>,
    pub torque: Vector3<T>,
}

impl<T: Scalar> ExternalLoad<T> {
    /// Lift an f64 load to another scalar type.
    pub fn lift(l: &ExternalLoad<f64>) -> Self {
        ExternalLoad {
            body: l.body,
            force: lift_v(&l.force),
            point: lift_v(&l.point),
            torque: lift_v(&l.torque),
        }
    }
}

/// Generalised forces `tau = M(q) q̈ + C(q, q̇) + G(q) - J^T F_ext` on the generalised coordinates
/// (floating-base residuals first for OpenSim-ordered models). Coupled coordinates are
/// handled exactly: their force is projected onto the independent coordinate
/// (`tau_i += s f'(q_i) tau_d`). Per-model-coordinate forces (OpenSim ID tool columns,
/// dependent ones separate) are available afterwards from [`coordinate_forces`].
pub fn inverse_dynamics<T: Scalar>(
    model: &Model,
    ws: &mut Workspace<T>,
    q: &[T],
    qd: &[T],
    qdd: &[T],
    loads: &[ExternalLoad<T>],
    tau: &mut [T],
) {
    forward_kinematics_acc(model, ws, q, qd, qdd);
    backward(model, ws, loads, true, tau);
}

/// Per-model-coordinate generalised forces of the last [`inverse_dynamics`] call
/// (index = model coordinate; locked coordinates included).
pub fn coordinate_forces<T: Scalar>(ws: &Workspace<T>) -> &[T] {
    &ws.ctau
}

/// Inward pass; assumes level-3 kinematics in `ws`.
pub(crate) fn backward<T: Scalar>(
    model: &Model,
    ws: &mut Workspace<T>,
    loads: &[ExternalLoad<T>],
    gravity: bool,
    tau: &mut [T],
) {
    assert_eq!(tau.len(), model.ndof(), "tau has wrong length");
    let g: Vector3<T> = if gravity {
        lift_v(&model.def.gravity)
    } else {
        Vector3::zeros()
    };
    for (i, b) in model.def.bodies.iter().enumerate() {
        let r = &ws.rot[i];
        let rc = mat_cvec(r, &b.com);
        let w = &ws.omega[i];
        let al = &ws.alpha[i];
        let ac = ws.acc[i] + cross(al, &rc) + cross(w, &cross(w, &rc));
        let f = scale_cst(&(ac - g), b.mass);
        // rate of angular momentum about the COM, I α + ω × I ω, in the body frame
        let (wb, ab) = (mat_tr_vec(r, w), mat_tr_vec(r, al));
        let nb = cmat_vec(&b.inertia, &ab) + cross(&wb, &cmat_vec(&b.inertia, &wb));
        let nc = mat_vec(r, &nb);
        ws.n[i] = nc + cross(&rc, &f);
        ws.f[i] = f;
    }
    for l in loads {
        let i = l.body;
        ws.f[i] -= l.force;
        let arm = l.point - ws.pos[i];
        ws.n[i] -= l.torque + cross(&arm, &l.force);
    }
    for i in (0..model.joints.len()).rev() {
        let j = &model.joints[i];
        let f = ws.f[i];
        let n_m = ws.n[i] + cross(&(ws.pos[i] - ws.m_pos[i]), &f);
        for &c in &j.coords {
            ws.ctau[c] = dot(&ws.part_w[c], &n_m) + dot(&ws.part_v[c], &f);
        }
        if let Some(p) = j.parent {
            let arm = ws.pos[i] - ws.pos[p];
            let ni = ws.n[i];
            ws.f[p] += f;
            ws.n[p] += ni + cross(&arm, &f);
        }
    }
    project(model, ws, tau);
}

/// Project model-coordinate forces onto generalised coordinates.
pub(crate) fn project<T: Scalar>(model: &Model, ws: &Workspace<T>, tau: &mut [T]) {
    for t in tau.iter_mut() {
        *t = T::zero();
    }
    for c in 0..model.coords.len() {
        if let Some(g) = ws.cgen[c] {
            tau[g] += ws.cdq[c] * ws.ctau[c];
        }
    }
}

/// Joint-space mass matrix `M(q)` (ndof × ndof, column-major slice `m[col * n + row]`), by
/// unit-acceleration inverse dynamics without gravity, velocities or loads. Coupled
/// coordinates are included exactly (`M = Jc^T M_full Jc`).
pub fn mass_matrix<T: Scalar>(model: &Model, ws: &mut Workspace<T>, q: &[T], m: &mut [T]) {
    let n = model.ndof();
    assert_eq!(m.len(), n * n);
    let mut tmp_qdd = std::mem::take(&mut ws.tmp_qdd);
    let mut tmp_qd = std::mem::take(&mut ws.tmp_qd);
    let mut tmp_tau = std::mem::take(&mut ws.tmp_tau);
    for v in tmp_qd.iter_mut() {
        *v = T::zero();
    }
    expand(model, ws, q, Some(&tmp_qd), None);
    run(model, ws, 1);
    for col in 0..n {
        for v in tmp_qdd.iter_mut() {
            *v = T::zero();
        }
        tmp_qdd[col] = T::one();
        expand(model, ws, q, Some(&tmp_qd), Some(&tmp_qdd));
        run(model, ws, 3);
        backward(model, ws, &[], false, &mut tmp_tau);
        m[col * n..(col + 1) * n].copy_from_slice(&tmp_tau);
    }
    ws.tmp_qdd = tmp_qdd;
    ws.tmp_qd = tmp_qd;
    ws.tmp_tau = tmp_tau;
}
