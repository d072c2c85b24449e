//! Forward kinematics: body poses, velocities and accelerations, joint partial velocities.

use crate::coords::expand;
use crate::model::Model;
use crate::scalar::Scalar;
use crate::spatial::{cross, lift_m, lift_v, mat_cmat, mat_cmat_tr, mat_cvec, mul_axis_angle, scale, scale_cst};
use crate::workspace::Workspace;
use nalgebra::Vector3;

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
///
/// Everything is expressed in ground as soon as possible: the joint's rotation axes `wg[k]`
/// (`R_F R_0 … R_{k-1} a_k`) and translation axes `bg[k]` (`R_F b_k`) are formed once and the
/// partial velocities, relative velocities and accelerations are their linear combinations.
/// Axes without a coordinate whose constant value is zero (identity rotations, zero
/// translations) are skipped; so are identity / zero joint-frame constants.
pub(crate) fn run<T: Scalar>(model: &Model, ws: &mut Workspace<T>, level: u8) {
    let zero = Vector3::<T>::zeros();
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
        // moving: driven by a coordinate; active: moving or a nonzero constant
        let moving = |k: usize| j.axes[k].coord.is_some();
        let active = |k: usize| moving(k) || val[k].re() != 0.0;

        // --- parent frame F (rotation, and offset of its origin from the parent origin)
        let (r_f, o_pf, op) = match j.parent {
            Some(pb) => (
                mat_cmat(&ws.rot[pb], &j.r_pf),
                mat_cvec(&ws.rot[pb], &j.p_pf),
                ws.pos[pb],
            ),
            None => (lift_m::<T>(&j.r_pf), lift_v::<T>(&j.p_pf), zero),
        };

        // --- joint rotation R_M = R_F R_0 R_1 R_2, ground rotation axes wg
        let mut wg = [zero; 3];
        let mut r_m = r_f;
        for k in 0..3 {
            if moving(k) {
                wg[k] = mat_cvec(&r_m, &j.axes[k].axis);
            }
            if active(k) {
                mul_axis_angle(&mut r_m, &j.axes[k].axis, val[k]);
            }
        }
        // --- joint translation d = R_F p, ground translation axes bg
        let mut bg = [zero; 3];
        let mut d = zero;
        for k in 0..3 {
            if active(k + 3) {
                bg[k] = mat_cvec(&r_f, &j.axes[k + 3].axis);
                d += scale(&bg[k], val[k + 3]);
            }
        }
        let o_m = op + o_pf + d;
        let r_b = mat_cmat_tr(&r_m, &j.r_bm);
        let has_e = j.p_bm != Vector3::zeros();
        let e = -mat_cvec(&r_b, &j.p_bm); // M origin to body origin
        let o_b = o_m + e;
        ws.rot[i] = r_b;
        ws.pos[i] = o_b;
        ws.m_pos[i] = o_m;

        // --- partial velocities of the joint's coordinates (ground, at M origin)
        for &c in &j.coords {
            ws.part_w[c] = zero;
            ws.part_v[c] = zero;
        }
        for k in 0..3 {
            if let Some(c) = j.axes[k].coord {
                ws.part_w[c] += scale(&wg[k], d1[k]);
            }
            if let Some(c) = j.axes[k + 3].coord {
                ws.part_v[c] += scale(&bg[k], d1[k + 3]);
            }
        }
        if level < 2 {
            continue;
        }
        // --- velocities
        let (wp, vp) = match j.parent {
            Some(pb) => (&ws.omega[pb], &ws.vel[pb]),
            None => (&zero, &zero),
        };
        let mut wv = [zero; 3]; // wg[k] vd[k]
        let mut w_rel = zero;
        let mut pd = zero;
        for k in 0..3 {
            if moving(k) {
                wv[k] = scale(&wg[k], vd[k]);
                w_rel += wv[k];
            }
            if moving(k + 3) {
                pd += scale(&bg[k], vd[k + 3]);
            }
        }
        let rd = o_pf + d; // parent origin to M origin
        let w_m = wp + w_rel;
        let v_m = vp + cross(wp, &rd) + pd;
        let v_b = if has_e { v_m + cross(&w_m, &e) } else { v_m };
        if level >= 3 {
            // --- accelerations
            let (x1, x2) = if ws.simbody_hdot {
                // Simbody FunctionBased::buildHdot: angular velocity of mobility 0 only, and of
                // all mobilities but #2 (when the joint has more than 2).
                let n = j.coords.len();
                let mut x1 = zero;
                let mut x2 = w_rel;
                for (ax, wvk) in j.axes[..3].iter().zip(&wv) {
                    match ax.local {
                        Some(0) => x1 += wvk,
                        Some(2) if n > 2 => x2 -= wvk,
                        _ => {}
                    }
                }
                (x1, x2)
            } else {
                (wv[0], wv[0] + wv[1])
            };
            let mut al_rel = zero;
            let mut pdd = zero;
            for k in 0..3 {
                if moving(k) {
                    al_rel += scale(&wg[k], vdd[k]);
                }
                if moving(k + 3) {
                    pdd += scale(&bg[k], vdd[k + 3]);
                }
            }
            if moving(1) {
                al_rel += scale(&cross(&x1, &wg[1]), vd[1]);
            }
            if moving(2) {
                al_rel += scale(&cross(&x2, &wg[2]), vd[2]);
            }
            let (alp, ap) = match j.parent {
                Some(pb) => (&ws.alpha[pb], &ws.acc[pb]),
                None => (&zero, &zero),
            };
            let al_m = alp + al_rel + cross(wp, &w_rel);
            let a_m = ap + cross(alp, &rd) + cross(wp, &cross(wp, &rd)) + scale_cst(&cross(wp, &pd), 2.0) + pdd;
            let a_b = if has_e {
                a_m + cross(&al_m, &e) + cross(&w_m, &cross(&w_m, &e))
            } else {
                a_m
            };
            ws.alpha[i] = al_m;
            ws.acc[i] = a_b;
        }
        ws.omega[i] = w_m;
        ws.vel[i] = v_b;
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
    let r = mat_cvec(&ws.rot[b], p);
    ws.vel[b] + cross(&ws.omega[b], &r)
}

/// Ground acceleration of a point fixed on body `b`; needs level 3.
pub fn point_acceleration<T: Scalar>(ws: &Workspace<T>, b: usize, p: &Vector3<f64>) -> Vector3<T> {
    let r = mat_cvec(&ws.rot[b], p);
    ws.acc[b] + cross(&ws.alpha[b], &r) + cross(&ws.omega[b], &cross(&ws.omega[b], &r))
}
