//! Periodicity (endpoint constraint): `v(tf) − v(t0)` for states and controls (angles, normal
//! GRFs, …). Use bounds for tolerances (`±10°`) or offsets (a pelvis translation advancing by a
//! stride: bounds `[L − tol, L + tol]`).

use crate::error::{OcpError, Result};
use crate::problem::{Dims, EndpointFunction, Endpoints, Var};
use crate::scalar::Scalar;

/// `v(tf) − v(t0)` per variable.
#[derive(Debug, Clone)]
pub struct Periodicity {
    vars: Vec<Var>,
}

impl Periodicity {
    /// Periodicity of states and/or controls (parameters are not allowed).
    pub fn new(vars: Vec<Var>) -> Result<Self> {
        if let Some(Var::Param(i)) = vars.iter().find(|v| matches!(v, Var::Param(_))) {
            return Err(OcpError::Invalid(format!(
                "periodicity of parameter {i} is meaningless"
            )));
        }
        Ok(Periodicity { vars })
    }
    /// Periodicity of the given states.
    pub fn states(states: &[usize]) -> Self {
        Periodicity {
            vars: states.iter().map(|&i| Var::State(i)).collect(),
        }
    }
}

impl EndpointFunction for Periodicity {
    fn n_out(&self) -> usize {
        self.vars.len()
    }
    fn eval<D: Scalar>(&self, e: &Endpoints<'_, D>, out: &mut [D]) {
        for (r, v) in self.vars.iter().enumerate() {
            out[r] = v.get(e.xf, e.uf, e.p) - v.get(e.x0, e.u0, e.p);
        }
    }
    fn validate(&self, dims: &Dims) -> Result<()> {
        self.vars.iter().try_for_each(|v| v.validate(dims))
    }
}
