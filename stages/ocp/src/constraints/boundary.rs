//! Boundary values (endpoint constraint): variables at `t0` or `tf`, parameters and the final
//! time, as endpoint-constraint rows (e.g. `tf = T_c`, a mean-speed relation through a linear
//! combination, initial positions). Plain initial/final *bounds* on states and controls are
//! better given as variable bounds ([`crate::Phase::set_initial_bounds`]).

use crate::error::{check_finite, Result};
use crate::problem::{Dims, EndpointFunction, Endpoints, Var};
use crate::scalar::Scalar;

/// Which endpoint a variable is read at.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum At {
    /// `t0`.
    Start,
    /// `tf`.
    End,
    /// The final time `tf` itself (the `Var` is ignored).
    FinalTime,
}

/// Rows `Σ a_k v_k(at_k) + c`.
#[derive(Debug, Clone, Default)]
pub struct BoundaryValue {
    rows: Vec<(Vec<(At, Var, f64)>, f64)>,
}

impl BoundaryValue {
    /// No rows yet.
    pub fn new() -> Self {
        Self::default()
    }
    /// Add a row.
    pub fn row(mut self, terms: Vec<(At, Var, f64)>, constant: f64) -> Result<Self> {
        for (_, _, c) in &terms {
            check_finite("boundary-value coefficient", *c)?;
        }
        check_finite("boundary-value constant", constant)?;
        self.rows.push((terms, constant));
        Ok(self)
    }
}

impl EndpointFunction for BoundaryValue {
    fn n_out(&self) -> usize {
        self.rows.len()
    }
    fn eval<D: Scalar>(&self, e: &Endpoints<'_, D>, out: &mut [D]) {
        for (r, (terms, c)) in self.rows.iter().enumerate() {
            let mut acc = D::from(*c);
            for (at, v, a) in terms {
                let val = match at {
                    At::Start => v.get(e.x0, e.u0, e.p),
                    At::End => v.get(e.xf, e.uf, e.p),
                    At::FinalTime => e.tf,
                };
                acc += val * *a;
            }
            out[r] = acc;
        }
    }
    fn validate(&self, dims: &Dims) -> Result<()> {
        self.rows
            .iter()
            .flat_map(|(t, _)| t.iter())
            .filter(|(at, _, _)| *at != At::FinalTime)
            .try_for_each(|(_, v, _)| v.validate(dims))
    }
}
