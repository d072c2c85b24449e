//! Parameter goal (Mayer): a simple function of one static parameter, e.g. stride maximisation
//! `0.01 / L_s` (METHODS §4.8) as `ParameterGoal::new(i, ParameterTerm::Reciprocal)` with
//! weight 0.01.

use crate::error::{check_index, Result};
use crate::problem::{Dims, EndpointFunction, Endpoints};
use crate::scalar::Scalar;

/// Function applied to the parameter.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ParameterTerm {
    /// `p`.
    Linear,
    /// `p²`.
    Square,
    /// `1 / p` (keep the parameter's bounds away from 0).
    Reciprocal,
}

/// A Mayer term of one parameter.
#[derive(Debug, Clone, Copy)]
pub struct ParameterGoal {
    index: usize,
    term: ParameterTerm,
}

impl ParameterGoal {
    /// Term of parameter `index`.
    pub fn new(index: usize, term: ParameterTerm) -> Self {
        ParameterGoal { index, term }
    }
}

impl EndpointFunction for ParameterGoal {
    fn n_out(&self) -> usize {
        1
    }
    fn eval<D: Scalar>(&self, e: &Endpoints<'_, D>, out: &mut [D]) {
        let p = e.p[self.index];
        out[0] = match self.term {
            ParameterTerm::Linear => p,
            ParameterTerm::Square => p * p,
            ParameterTerm::Reciprocal => p.recip(),
        };
    }
    fn validate(&self, dims: &Dims) -> Result<()> {
        check_index("parameter goal", self.index, dims.np)
    }
}
