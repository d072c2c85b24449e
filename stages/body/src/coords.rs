//! Expansion of generalised coordinates/speeds/accelerations to all model coordinates
//! (locked and coupled ones included).

use crate::model::{CoordKind, Model};
use crate::scalar::Scalar;
use crate::workspace::Workspace;

/// Fill `ws.cq` (and `cqd`, `cqdd` when given) and the coupler Jacobian `ws.cdq`.
///
/// Coupled coordinate `d = s f(i)`: `q̇_d = s f'(q_i) q̇_i`,
/// `q̈_d = s (f'(q_i) q̈_i + f''(q_i) q̇_i²)`.
pub fn expand<T: Scalar>(model: &Model, ws: &mut Workspace<T>, q: &[T], qd: Option<&[T]>, qdd: Option<&[T]>) {
    assert_eq!(q.len(), model.ndof(), "q has wrong length");
    for (ci, c) in model.coords.iter().enumerate() {
        match c.kind {
            CoordKind::Free(g) => {
                ws.cq[ci] = q[g];
                ws.cqd[ci] = qd.map_or(T::zero(), |v| v[g]);
                ws.cqdd[ci] = qdd.map_or(T::zero(), |v| v[g]);
                ws.cdq[ci] = T::one();
                ws.cgen[ci] = Some(g);
            }
            CoordKind::Locked(v) => {
                ws.cq[ci] = T::cst(v);
                ws.cqd[ci] = T::zero();
                ws.cqdd[ci] = T::zero();
                ws.cdq[ci] = T::zero();
                ws.cgen[ci] = None;
            }
            CoordKind::Coupled { .. } => {}
        }
    }
    for (ci, c) in model.coords.iter().enumerate() {
        if let CoordKind::Coupled {
            independent,
            ref function,
            scale,
        } = c.kind
        {
            let s = T::cst(scale);
            let (v, d1, d2) = function.eval(ws.cq[independent]);
            let (qi, qdi, qddi) = (ws.cq[independent], ws.cqd[independent], ws.cqdd[independent]);
            let _ = qi;
            ws.cq[ci] = s * v;
            ws.cqd[ci] = s * d1 * qdi;
            ws.cqdd[ci] = s * (d1 * qddi + d2 * qdi * qdi);
            ws.cdq[ci] = s * d1 * ws.cdq[independent];
            ws.cgen[ci] = ws.cgen[independent];
        }
    }
    if qd.is_none() {
        for ci in 0..model.coords.len() {
            ws.cqd[ci] = T::zero();
        }
    }
}
