//! The implicit-dynamics hook (METHODS §4.3): a residual path constraint
//! `lower ≤ r(q, q̇, q̈, extra) ≤ upper`, where a later crate plugs inverse dynamics
//! (`r = [τ_ID(q, q̇, q̈, loads) − τ ; R_pelvis]`, GRF consistency, …). This crate knows nothing
//! about bodies: it only gathers `q`, `q̇`, `q̈` from the [`KinematicLayout`] (accelerations as
//! controls in case 1, as states in case 2) and `extra` from the listed variables.

use crate::error::Result;
use crate::problem::{Dims, KinematicLayout, PointFunction, PointInfo, Var};
use crate::scalar::Scalar;

/// A residual function of `(q, q̇, q̈, extra)`, generic over the scalar type.
pub trait Residual: Send + Sync {
    /// Number of residual components.
    fn n_out(&self) -> usize;
    /// Evaluate into `out` (zero-initialised).
    fn eval<D: Scalar>(&self, pt: &PointInfo, q: &[D], qd: &[D], qdd: &[D], extra: &[D], out: &mut [D]);
}

/// [`Residual`] turned into a [`PointFunction`] through a kinematic layout; wrap it in a
/// [`crate::PathConstraint`] with the tolerances.
pub struct ResidualConstraint<R> {
    layout: KinematicLayout,
    extra: Vec<Var>,
    residual: R,
}

impl<R: Residual> ResidualConstraint<R> {
    /// `extra` lists further variables handed to the residual (torques, GRF controls,
    /// parameters) in order.
    pub fn new(layout: KinematicLayout, extra: Vec<Var>, residual: R) -> Self {
        ResidualConstraint {
            layout,
            extra,
            residual,
        }
    }
}

impl<R: Residual> PointFunction for ResidualConstraint<R> {
    fn n_out(&self) -> usize {
        self.residual.n_out()
    }
    fn eval<D: Scalar>(&self, pt: &PointInfo, x: &[D], u: &[D], p: &[D], out: &mut [D]) {
        let l = &self.layout;
        let q: Vec<D> = l.q.iter().map(|&i| x[i]).collect();
        let qd: Vec<D> = l.qd.iter().map(|&i| x[i]).collect();
        let qdd: Vec<D> = l.qdd.iter().map(|v| v.get(x, u, p)).collect();
        let extra: Vec<D> = self.extra.iter().map(|v| v.get(x, u, p)).collect();
        self.residual.eval(pt, &q, &qd, &qdd, &extra, out);
    }
    fn validate(&self, dims: &Dims) -> Result<()> {
        self.layout.validate(dims)?;
        self.extra.iter().try_for_each(|v| v.validate(dims))
    }
}
