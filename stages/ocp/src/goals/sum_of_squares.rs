//! Sum-of-squares goal: `Σ_i w_i f_i(x, u, p; t)²` for any user vector function `f` (squared
//! inverse-dynamics torques, momenta, mechanical power, …).

use crate::error::{check_len, Result};
use crate::problem::{Dims, PointFunction, PointInfo};
use crate::scalar::Scalar;

/// Weighted sum of squares of the outputs of a vector function.
pub struct SumOfSquares<F> {
    f: F,
    weights: Vec<f64>,
}

impl<F: PointFunction> SumOfSquares<F> {
    /// Unit weights.
    pub fn new(f: F) -> Self {
        let n = f.n_out();
        SumOfSquares {
            f,
            weights: vec![1.0; n],
        }
    }
    /// Weight per output.
    pub fn with_weights(mut self, w: Vec<f64>) -> Result<Self> {
        check_len("sum-of-squares weights", self.f.n_out(), w.len())?;
        self.weights = w;
        Ok(self)
    }
}

impl<F: PointFunction> PointFunction for SumOfSquares<F> {
    fn n_out(&self) -> usize {
        1
    }
    fn eval<D: Scalar>(&self, pt: &PointInfo, x: &[D], u: &[D], p: &[D], out: &mut [D]) {
        let n = self.f.n_out();
        let mut buf = vec![D::from(0.0); n];
        self.f.eval(pt, x, u, p, &mut buf);
        let mut acc = D::from(0.0);
        for (v, w) in buf.iter().zip(&self.weights) {
            acc += *v * *v * *w;
        }
        out[0] = acc;
    }
    fn validate(&self, dims: &Dims) -> Result<()> {
        self.f.validate(dims)
    }
}
