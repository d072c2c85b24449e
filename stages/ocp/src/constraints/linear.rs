//! Linear path constraint: row `r` is `Σ_k a_rk v_k` over variables of the point (plus a
//! constant), e.g. a bounded lateral distance between two coordinates.

use crate::error::{check_finite, Result};
use crate::problem::{Dims, PointFunction, PointInfo, Var};
use crate::scalar::Scalar;

/// Rows of linear combinations of a point's variables.
#[derive(Debug, Clone, Default)]
pub struct LinearPath {
    rows: Vec<(Vec<(Var, f64)>, f64)>,
}

impl LinearPath {
    /// No rows yet.
    pub fn new() -> Self {
        Self::default()
    }
    /// Add the row `Σ coef·var + constant`.
    pub fn row(mut self, terms: Vec<(Var, f64)>, constant: f64) -> Result<Self> {
        for (_, c) in &terms {
            check_finite("linear-constraint coefficient", *c)?;
        }
        check_finite("linear-constraint constant", constant)?;
        self.rows.push((terms, constant));
        Ok(self)
    }
}

impl PointFunction for LinearPath {
    fn n_out(&self) -> usize {
        self.rows.len()
    }
    fn eval<D: Scalar>(&self, _pt: &PointInfo, x: &[D], u: &[D], p: &[D], out: &mut [D]) {
        for (r, (terms, c)) in self.rows.iter().enumerate() {
            let mut acc = D::from(*c);
            for (v, a) in terms {
                acc += v.get(x, u, p) * *a;
            }
            out[r] = acc;
        }
    }
    fn validate(&self, dims: &Dims) -> Result<()> {
        self.rows
            .iter()
            .flat_map(|(t, _)| t.iter())
            .try_for_each(|(v, _)| v.validate(dims))
    }
}
