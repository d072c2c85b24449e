//! Final-time goal (Mayer): `tf − t0` (minimum time; with a free final time).

use crate::problem::{EndpointFunction, Endpoints};
use crate::scalar::Scalar;

/// The duration `tf − t0`.
#[derive(Debug, Clone, Copy, Default)]
pub struct FinalTime;

impl EndpointFunction for FinalTime {
    fn n_out(&self) -> usize {
        1
    }
    fn eval<D: Scalar>(&self, e: &Endpoints<'_, D>, out: &mut [D]) {
        out[0] = e.tf - e.t0;
    }
}
