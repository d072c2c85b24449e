//! Marker (station) Jacobians `∂p/∂q` (= `∂v/∂q̇`), ground frame, from the joint partial
//! velocities of the last kinematics call (any level). Coupled coordinates are folded in.

use crate::model::Model;
use crate::scalar::Scalar;
use crate::spatial::{cross, mat_cvec, scale};
use crate::workspace::Workspace;
use nalgebra::{DMatrix, Vector3};

/// Add the Jacobian of the ground point `p` (rigidly fixed on body `b`) into rows
/// `row..row+3` of `out` (ndof columns). `out` is not cleared.
pub fn add_point_jacobian<T: Scalar>(
    model: &Model,
    ws: &Workspace<T>,
    b: usize,
    p: &Vector3<T>,
    row: usize,
    out: &mut DMatrix<T>,
) {
    let mut cur = Some(b);
    while let Some(j) = cur {
        let jt = &model.joints[j];
        let r = p - ws.m_pos[j];
        for &c in &jt.coords {
            if let Some(g) = ws.cgen[c] {
                let col = scale(&(ws.part_v[c] + cross(&ws.part_w[c], &r)), ws.cdq[c]);
                for k in 0..3 {
                    out[(row + k, g)] += col[k];
                }
            }
        }
        cur = jt.parent;
    }
}

/// Jacobian of a point given in body `b`'s frame.
pub fn point_jacobian<T: Scalar>(
    model: &Model,
    ws: &Workspace<T>,
    b: usize,
    local: &Vector3<f64>,
    out: &mut DMatrix<T>,
) {
    assert_eq!(out.shape(), (3, model.ndof()));
    out.fill(T::zero());
    let p = ws.pos[b] + mat_cvec(&ws.rot[b], local);
    add_point_jacobian(model, ws, b, &p, 0, out);
}

/// Stacked Jacobian of all markers: `out` is (3 n_markers) × ndof, rows `3k..3k+3` = marker k.
/// Markers on ground have zero rows.
pub fn marker_jacobian<T: Scalar>(model: &Model, ws: &Workspace<T>, out: &mut DMatrix<T>) {
    assert_eq!(out.shape(), (3 * model.n_markers(), model.ndof()));
    out.fill(T::zero());
    for (k, m) in model.markers.iter().enumerate() {
        if let Some(b) = m.body {
            let p = ws.pos[b] + mat_cvec(&ws.rot[b], &m.offset);
            add_point_jacobian(model, ws, b, &p, 3 * k, out);
        }
    }
}
