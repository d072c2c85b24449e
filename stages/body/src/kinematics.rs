//! Forward kinematics: body poses, velocities and accelerations, joint partial velocities.

use crate::coords::expand;
use crate::model::Model;
use crate::scalar::Scalar;
use crate::spatial::{axis_angle, lift_m, lift_v};
use crate::workspace::Workspace;
use nalgebra::{Matrix3, Vector3};

/// Positions only (level 1).
pub fn forward_kinematics<T: Scalar>(model: &Model, ws: &mut Workspace<T>, q: &[T]) {
    expand(model, ws, q, None, None);
    run(model, ws, 1);
}

/// Positions and velocities (level 2).
pub fn forward_kinematics_vel<T: Scalar>(model: &Model, ws: &mut Workspace<T>, q: &[T], qd: &[T]) {
    expand(model, ws, q, Some(qd), None);
    run(model, ws, 2);
}

/// Positions, velocities and accelerations (level 3).
pub fn forward_kinematics_acc<T: Scalar>(model: &Model, ws: &mut Workspace<T>, q: &[T], qd: &[T], qdd: &[T]) {
    expand(model, ws, q, Some(qd), Some(qdd));
    run(model, ws, 3);
}

/// Core pass over bodies in topological order, using the already expanded coordinates.
pub(crate) fn run<T: Scalar>(model: &Model, ws: &mut Workspace<T>, level: u8) {
    let two = T::cst(2.0);
    for (i, j) in model.joints.iter().enumerate() {
        // --- axis functions
        let mut val = [T::zero(); 6];
        let mut d1 = [T::zero(); 6];
        let mut vd = [T::zero(); 6];
        let mut vdd = [T::zero(); 6];
        for k in 0..6 {
            let ax = &j.axes[k];
            match ax.coord {
                None => val[k] = ax.function.eval(T::zero()).0,
                Some(c) => {
                    let (v, f1, f2) = ax.function.eval(ws.cq[c]);
                    val[k] = v;
                    d1[k] = f1;
                    if level >= 2 {
                        let u = ws.cqd[c];
                        vd[k] = f1 * u;
                        if level >= 3 {
                            vdd[k] = f1 * ws.cqdd[c] + f2 * u * u;
                        }
                    }
                }
            }
        }
        let a0: Vector3<T> = lift_v(&j.axes[0].axis);
        let a1: Vector3<T> = lift_v(&j.axes[1].axis);
        let a2: Vector3<T> = lift_v(&j.axes[2].axis);
        let r1 = axis_angle(&j.axes[0].axis, val[0]);
        let r2 = axis_angle(&j.axes[1].axis, val[1]);
        let r3 = axis_angle(&j.axes[2].axis, val[2]);
        let r12 = r1 * r2;
        let w = [a0, r1 * a1, r12 * a2];
        let r_fm = r12 * r3;
        let b = [
            lift_v::<T>(&j.axes[3].axis),
            lift_v::<T>(&j.axes[4].axis),
            lift_v::<T>(&j.axes[5].axis),
        ];
        let p = b[0] * val[3] + b[1] * val[4] + b[2] * val[5];

        // --- parent frame F
        let (rp, op) = match j.parent {
            Some(pb) => (ws.rot[pb], ws.pos[pb]),
            None => (Matrix3::identity(), Vector3::zeros()),
        };
        let r_f = rp * lift_m::<T>(&j.r_pf);
        let o_f = op + rp * lift_v::<T>(&j.p_pf);
        let r_m = r_f * r_fm;
        let d = r_f * p;
        let o_m = o_f + d;
        let r_b = r_m * lift_m::<T>(&j.r_bm).transpose();
        let o_b = o_m - r_b * lift_v::<T>(&j.p_bm);
        ws.rot[i] = r_b;
        ws.pos[i] = o_b;
        ws.m_pos[i] = o_m;

        // --- partial velocities of the joint's coordinates (ground, at M origin)
        for &c in &j.coords {
            ws.part_w[c] = Vector3::zeros();
            ws.part_v[c] = Vector3::zeros();
        }
        for k in 0..3 {
            if let Some(c) = j.axes[k].coord {
                ws.part_w[c] += r_f * (w[k] * d1[k]);
            }
            if let Some(c) = j.axes[k + 3].coord {
                ws.part_v[c] += r_f * (b[k] * d1[k + 3]);
            }
        }
        if level < 2 {
            continue;
        }
        // --- velocities
        let (wp, vp) = match j.parent {
            Some(pb) => (ws.omega[pb], ws.vel[pb]),
            None => (Vector3::zeros(), Vector3::zeros()),
        };
        let w_rel = w[0] * vd[0] + w[1] * vd[1] + w[2] * vd[2];
        let pd = b[0] * vd[3] + b[1] * vd[4] + b[2] * vd[5];
        let r = o_f - op;
        let v_f = vp + wp.cross(&r);
        let w_rel_g = r_f * w_rel;
        let pd_g = r_f * pd;
        let w_m = wp + w_rel_g;
        let v_m = v_f + wp.cross(&d) + pd_g;
        let e = o_b - o_m;
        ws.omega[i] = w_m;
        ws.vel[i] = v_m + w_m.cross(&e);
        if level < 3 {
            continue;
        }
        // --- accelerations
        let (x1, x2) = if ws.simbody_hdot {
            // Simbody FunctionBased::buildHdot: angular velocity of mobility 0 only, and of
            // all mobilities but #2 (when the joint has more than 2).
            let n = j.coords.len();
            let mut x1 = Vector3::zeros();
            let mut x2 = w_rel;
            for k in 0..3 {
                match j.axes[k].local {
                    Some(0) => x1 += w[k] * vd[k],
                    Some(2) if n > 2 => x2 -= w[k] * vd[k],
                    _ => {}
                }
            }
            (x1, x2)
        } else {
            (w[0] * vd[0], w[0] * vd[0] + w[1] * vd[1])
        };
        let al_rel = w[0] * vdd[0] + w[1] * vdd[1] + w[2] * vdd[2] + x1.cross(&w[1]) * vd[1] + x2.cross(&w[2]) * vd[2];
        let pdd = b[0] * vdd[3] + b[1] * vdd[4] + b[2] * vdd[5];
        let (alp, ap) = match j.parent {
            Some(pb) => (ws.alpha[pb], ws.acc[pb]),
            None => (Vector3::zeros(), Vector3::zeros()),
        };
        let a_f = ap + alp.cross(&r) + wp.cross(&wp.cross(&r));
        let al_m = alp + r_f * al_rel + wp.cross(&w_rel_g);
        let a_m = a_f + alp.cross(&d) + wp.cross(&wp.cross(&d)) + wp.cross(&pd_g) * two + r_f * pdd;
        ws.alpha[i] = al_m;
        ws.acc[i] = a_m + al_m.cross(&e) + w_m.cross(&w_m.cross(&e));
    }
    ws.level = level;
}

/// Ground positions of all markers (after any kinematics call), written to `out`.
pub fn marker_positions<T: Scalar>(model: &Model, ws: &Workspace<T>, out: &mut [Vector3<T>]) {
    assert!(out.len() >= model.n_markers());
    for (k, m) in model.markers.iter().enumerate() {
        out[k] = ws.point_in_ground(m.body, &m.offset);
    }
}

/// Ground velocity of a point fixed on body `b` (given in the body frame); needs level >= 2.
pub fn point_velocity<T: Scalar>(ws: &Workspace<T>, b: usize, p: &Vector3<f64>) -> Vector3<T> {
    let r = ws.rot[b] * lift_v::<T>(p);
    ws.vel[b] + ws.omega[b].cross(&r)
}

/// Ground acceleration of a point fixed on body `b`; needs level 3.
pub fn point_acceleration<T: Scalar>(ws: &Workspace<T>, b: usize, p: &Vector3<f64>) -> Vector3<T> {
    let r = ws.rot[b] * lift_v::<T>(p);
    ws.acc[b] + ws.alpha[b].cross(&r) + ws.omega[b].cross(&ws.omega[b].cross(&r))
}
