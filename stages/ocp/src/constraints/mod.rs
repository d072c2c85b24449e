//! Constraints: path constraints `lower ≤ c(x, u, p; t) ≤ upper` at collocation points, and
//! endpoint (event) constraints `lower ≤ b(x(t0), u(t0), x(tf), u(tf), p, tf) ≤ upper`.
//!
//! The containers [`PathConstraint`] and [`EndpointConstraint`] take any user
//! [`PointFunction`] / [`EndpointFunction`] (written generically over the scalar type) with its
//! bounds and scales. Ready-made constraint types, one per file:
//!
//! * [`linear`]: linear combinations of a point's variables (path);
//! * [`residual`]: the implicit-dynamics hook, `(q, q̇, q̈, extra) → residual` (path);
//! * [`periodicity`]: `v(tf) − v(t0)` for states/controls (endpoint);
//! * [`boundary`]: values of variables at `t0`/`tf` and the final time (endpoint).

pub mod boundary;
pub mod linear;
pub mod periodicity;
pub mod residual;

pub use boundary::{At, BoundaryValue};
pub use linear::LinearPath;
pub use periodicity::Periodicity;
pub use residual::{Residual, ResidualConstraint};

use std::sync::Arc;

use crate::error::{check_len, OcpError, Result};
use crate::problem::functions::{ErasedEnd, ErasedPoint};
use crate::problem::{Bounds, Dims, EndpointFunction, PointFunction};

/// Which collocation points a path constraint is enforced at.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum ConstraintPoints {
    /// Every collocation point (mesh nodes and Hermite–Simpson midpoints).
    #[default]
    All,
    /// Mesh nodes only.
    MeshNodes,
}

fn check_bounds_vec(what: &str, n: usize, lower: &[f64], upper: &[f64], scales: &[f64]) -> Result<()> {
    check_len(&format!("lower bounds of {what}"), n, lower.len())?;
    check_len(&format!("upper bounds of {what}"), n, upper.len())?;
    check_len(&format!("scales of {what}"), n, scales.len())?;
    for i in 0..n {
        Bounds {
            lower: lower[i],
            upper: upper[i],
        }
        .check(&format!("{what}[{i}]"))?;
        if !(scales[i].is_finite() && scales[i] > 0.0) {
            return Err(OcpError::InvalidValue {
                what: format!("scale of {what}[{i}]"),
                value: scales[i],
            });
        }
    }
    Ok(())
}

/// A path constraint: a user vector function with bounds per output.
pub struct PathConstraint {
    pub(crate) name: String,
    pub(crate) f: Arc<dyn ErasedPoint>,
    pub(crate) lower: Vec<f64>,
    pub(crate) upper: Vec<f64>,
    pub(crate) scales: Vec<f64>,
    pub(crate) at: ConstraintPoints,
}

impl PathConstraint {
    /// `lower ≤ f ≤ upper` (per output; equal bounds = equality).
    pub fn new<F: PointFunction + 'static>(name: &str, f: F, lower: Vec<f64>, upper: Vec<f64>) -> Self {
        let n = PointFunction::n_out(&f);
        PathConstraint {
            name: name.into(),
            f: Arc::new(f),
            lower,
            upper,
            scales: vec![1.0; n],
            at: ConstraintPoints::All,
        }
    }
    /// `f = 0`.
    pub fn equality<F: PointFunction + 'static>(name: &str, f: F) -> Self {
        let n = PointFunction::n_out(&f);
        Self::new(name, f, vec![0.0; n], vec![0.0; n])
    }
    /// `−tol ≤ f ≤ tol` per output.
    pub fn symmetric<F: PointFunction + 'static>(name: &str, f: F, tol: Vec<f64>) -> Self {
        let lower = tol.iter().map(|t| -t).collect();
        Self::new(name, f, lower, tol)
    }
    /// Output scales: each output (and its bounds) is divided by its scale in the NLP.
    pub fn with_scales(mut self, scales: Vec<f64>) -> Self {
        self.scales = scales;
        self
    }
    /// Where the constraint is enforced (default: all collocation points).
    pub fn at(mut self, at: ConstraintPoints) -> Self {
        self.at = at;
        self
    }
    /// Replace the bounds (continuation on tolerances).
    pub fn with_bounds(mut self, lower: Vec<f64>, upper: Vec<f64>) -> Self {
        self.lower = lower;
        self.upper = upper;
        self
    }
    /// Name.
    pub fn name(&self) -> &str {
        &self.name
    }
    pub(crate) fn validate(&self, dims: &Dims) -> Result<()> {
        self.f.validate(dims)?;
        check_bounds_vec(
            &format!("path constraint '{}'", self.name),
            self.f.n_out(),
            &self.lower,
            &self.upper,
            &self.scales,
        )
    }
}

/// An endpoint (event) constraint: a user vector function of the endpoints with bounds.
pub struct EndpointConstraint {
    pub(crate) name: String,
    pub(crate) f: Arc<dyn ErasedEnd>,
    pub(crate) lower: Vec<f64>,
    pub(crate) upper: Vec<f64>,
    pub(crate) scales: Vec<f64>,
}

impl EndpointConstraint {
    /// `lower ≤ f ≤ upper`.
    pub fn new<F: EndpointFunction + 'static>(name: &str, f: F, lower: Vec<f64>, upper: Vec<f64>) -> Self {
        let n = EndpointFunction::n_out(&f);
        EndpointConstraint {
            name: name.into(),
            f: Arc::new(f),
            lower,
            upper,
            scales: vec![1.0; n],
        }
    }
    /// `f = 0`.
    pub fn equality<F: EndpointFunction + 'static>(name: &str, f: F) -> Self {
        let n = EndpointFunction::n_out(&f);
        Self::new(name, f, vec![0.0; n], vec![0.0; n])
    }
    /// `−tol ≤ f ≤ tol`.
    pub fn symmetric<F: EndpointFunction + 'static>(name: &str, f: F, tol: Vec<f64>) -> Self {
        let lower = tol.iter().map(|t| -t).collect();
        Self::new(name, f, lower, tol)
    }
    /// Output scales.
    pub fn with_scales(mut self, scales: Vec<f64>) -> Self {
        self.scales = scales;
        self
    }
    /// Name.
    pub fn name(&self) -> &str {
        &self.name
    }
    pub(crate) fn validate(&self, dims: &Dims) -> Result<()> {
        self.f.validate(dims)?;
        check_bounds_vec(
            &format!("endpoint constraint '{}'", self.name),
            self.f.n_out(),
            &self.lower,
            &self.upper,
            &self.scales,
        )
    }
}
