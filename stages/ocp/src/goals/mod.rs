//! Goals (cost terms). Each goal is `weight / scale · term`, with the term either an integral
//! `∫ g(x, u, p; t) dt` of a scalar [`PointFunction`] or a Mayer (endpoint) term of a scalar
//! [`EndpointFunction`]. One goal type per file:
//!
//! * [`tracking`]: weighted least squares to a reference trajectory, with per-time weights/masks;
//! * [`effort`]: sum of (weighted) squared controls (or any variables);
//! * [`sum_of_squares`]: sum of squares of any user vector function (e.g. ID torques);
//! * [`final_time`]: the final time (Mayer);
//! * [`parameter`]: a function of one static parameter (linear, square, reciprocal) (Mayer).
//!
//! Any user [`PointFunction`] with one output is also accepted directly as an integrand
//! ([`Goal::integral`]), and any one-output [`EndpointFunction`] as a Mayer term
//! ([`Goal::endpoint`]).

pub mod effort;
pub mod final_time;
pub mod parameter;
pub mod sum_of_squares;
pub mod tracking;

pub use effort::Effort;
pub use final_time::FinalTime;
pub use parameter::{ParameterGoal, ParameterTerm};
pub use sum_of_squares::SumOfSquares;
pub use tracking::Tracking;

use std::sync::Arc;

use crate::error::{check_finite, OcpError, Result};
use crate::problem::functions::{ErasedEnd, ErasedPoint};
use crate::problem::{Dims, EndpointFunction, PointFunction};

pub(crate) enum GoalKind {
    Integral(Arc<dyn ErasedPoint>),
    Endpoint(Arc<dyn ErasedEnd>),
}

/// A weighted, scaled cost term.
pub struct Goal {
    pub(crate) name: String,
    pub(crate) weight: f64,
    pub(crate) scale: f64,
    pub(crate) kind: GoalKind,
}

impl Goal {
    /// Integral goal `∫ f dt`; `f` must have exactly one output.
    pub fn integral<F: PointFunction + 'static>(name: &str, f: F) -> Self {
        Goal {
            name: name.into(),
            weight: 1.0,
            scale: 1.0,
            kind: GoalKind::Integral(Arc::new(f)),
        }
    }
    /// Mayer goal `f(endpoints)`; `f` must have exactly one output.
    pub fn endpoint<F: EndpointFunction + 'static>(name: &str, f: F) -> Self {
        Goal {
            name: name.into(),
            weight: 1.0,
            scale: 1.0,
            kind: GoalKind::Endpoint(Arc::new(f)),
        }
    }
    /// Set the weight (default 1).
    pub fn weight(mut self, w: f64) -> Self {
        self.weight = w;
        self
    }
    /// Set the scale the term is divided by before the weight is applied (default 1).
    pub fn scale(mut self, s: f64) -> Self {
        self.scale = s;
        self
    }
    /// Goal name.
    pub fn name(&self) -> &str {
        &self.name
    }

    pub(crate) fn validate(&self, dims: &Dims) -> Result<()> {
        check_finite(&format!("weight of goal '{}'", self.name), self.weight)?;
        if !(self.scale.is_finite() && self.scale > 0.0) {
            return Err(OcpError::InvalidValue {
                what: format!("scale of goal '{}'", self.name),
                value: self.scale,
            });
        }
        let n_out = match &self.kind {
            GoalKind::Integral(f) => {
                f.validate(dims)?;
                f.n_out()
            }
            GoalKind::Endpoint(f) => {
                f.validate(dims)?;
                f.n_out()
            }
        };
        crate::error::check_len(&format!("outputs of goal '{}'", self.name), 1, n_out)
    }
}
