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

/// The Jacobian of points fixed on one body in compact form: only the generalised coordinates
/// that move the body (its joint chain to ground, couplers folded in). Built once per body;
/// [`ChainJacobian::eval`] gives the same numbers as [`add_point_jacobian`] (same terms, same
/// order) without touching the other columns.
#[derive(Debug, Clone, PartialEq)]
pub struct ChainJacobian {
    /// Generalised coordinates that move the body, ascending.
    pub dofs: Vec<usize>,
    /// (joint, model coordinate, slot in `dofs`), from the body up to ground.
    entries: Vec<(usize, usize, usize)>,
}

/// Generalised coordinate that model coordinate `c` maps onto (None: locked).
fn gen_of(model: &Model, mut c: usize) -> Option<usize> {
    loop {
        match model.coords[c].kind {
            crate::model::CoordKind::Free(g) => return Some(g),
            crate::model::CoordKind::Locked(_) => return None,
            crate::model::CoordKind::Coupled { independent, .. } => c = independent,
        }
    }
}

impl ChainJacobian {
    /// The chain of body `b` (None = ground: no columns).
    pub fn new(model: &Model, b: Option<usize>) -> Self {
        let mut raw = vec![];
        let mut cur = b;
        while let Some(j) = cur {
            let jt = &model.joints[j];
            for &c in &jt.coords {
                if let Some(g) = gen_of(model, c) {
                    raw.push((j, c, g));
                }
            }
            cur = jt.parent;
        }
        let mut dofs: Vec<usize> = raw.iter().map(|e| e.2).collect();
        dofs.sort_unstable();
        dofs.dedup();
        let entries = raw
            .iter()
            .map(|&(j, c, g)| (j, c, dofs.binary_search(&g).expect("listed")))
            .collect();
        ChainJacobian { dofs, entries }
    }

    /// `out[k] = ∂p/∂q_{dofs[k]}` for the ground point `p` fixed on the body, from the partial
    /// velocities of the last kinematics call. `out.len() >= dofs.len()`.
    pub fn eval<T: Scalar>(&self, ws: &Workspace<T>, p: &Vector3<T>, out: &mut [Vector3<T>]) {
        for o in &mut out[..self.dofs.len()] {
            *o = Vector3::zeros();
        }
        let mut last = usize::MAX;
        let mut r = Vector3::zeros();
        for &(j, c, slot) in &self.entries {
            if j != last {
                r = p - ws.m_pos[j];
                last = j;
            }
            out[slot] += scale(&(ws.part_v[c] + cross(&ws.part_w[c], &r)), ws.cdq[c]);
        }
    }
}
