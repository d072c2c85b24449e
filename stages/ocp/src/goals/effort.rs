//! Effort goal: `Σ_i w_i v_i²`, the (weighted) sum of squared controls — joint accelerations
//! (case 1), jerks (case 2), torque changes — or of any variables.

use crate::error::{check_len, OcpError, Result};
use crate::problem::{Dims, PointFunction, PointInfo, Var};
use crate::scalar::Scalar;

/// Sum of weighted squares of variables.
#[derive(Debug, Clone)]
pub struct Effort {
    vars: Vec<Var>,
    weights: Vec<f64>,
}

impl Effort {
    /// Squared controls `controls`.
    pub fn controls(controls: &[usize]) -> Self {
        Self::vars(controls.iter().map(|&i| Var::Control(i)).collect())
    }
    /// Squared variables.
    pub fn vars(vars: Vec<Var>) -> Self {
        let n = vars.len();
        Effort {
            vars,
            weights: vec![1.0; n],
        }
    }
    /// Weight per variable.
    pub fn with_weights(mut self, w: Vec<f64>) -> Result<Self> {
        check_len("effort weights", self.vars.len(), w.len())?;
        if let Some(bad) = w.iter().find(|v| !v.is_finite()) {
            return Err(OcpError::InvalidValue {
                what: "effort weight".into(),
                value: *bad,
            });
        }
        self.weights = w;
        Ok(self)
    }
}

impl PointFunction for Effort {
    fn n_out(&self) -> usize {
        1
    }
    fn eval<D: Scalar>(&self, _pt: &PointInfo, x: &[D], u: &[D], p: &[D], out: &mut [D]) {
        let mut acc = D::from(0.0);
        for (v, w) in self.vars.iter().zip(&self.weights) {
            let a = v.get(x, u, p);
            acc += a * a * *w;
        }
        out[0] = acc;
    }
    fn validate(&self, dims: &Dims) -> Result<()> {
        self.vars.iter().try_for_each(|v| v.validate(dims))
    }
}
