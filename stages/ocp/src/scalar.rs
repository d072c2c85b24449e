//! The scalar type user functions are written over, and the concrete dual types the crate
//! differentiates them with.
//!
//! User functions (dynamics, integrands, path and endpoint functions) are written **once**,
//! generically over `D: Scalar`, and are evaluated with
//! * `f64` for values,
//! * [`JacDual`] = `DualSVec64<JAC_CHUNK>` (forward mode, `JAC_CHUNK` directions at a time) for
//!   exact Jacobians,
//! * [`HessDual`] = `HyperDualSVec64<HESS_CHUNK, HESS_CHUNK>` (second-order forward mode, a
//!   `HESS_CHUNK × HESS_CHUNK` block of second derivatives at a time) for exact Hessians.

use num_dual::{DualNum, DualSVec64, HyperDualSVec64};

/// Scalar type of user functions: `f64` or any `Copy` num-dual number over `f64`.
///
/// Constants are lifted with `D::from(c)`; arithmetic with `f64` on the right works
/// (`x * 2.0`), elementary functions are methods (`x.sin()`, `x.powi(2)`), and the value part is
/// `x.re()` (from [`num_dual::DualStruct`]) for branch decisions.
pub trait Scalar: DualNum<Primitive = f64> + Copy + Send + Sync + 'static {}
impl<T: DualNum<Primitive = f64> + Copy + Send + Sync + 'static> Scalar for T {}

/// Number of forward directions per Jacobian evaluation.
pub const JAC_CHUNK: usize = 8;
/// Size of the second-derivative block per Hessian evaluation.
pub const HESS_CHUNK: usize = 4;

/// Dual type used for Jacobians.
pub type JacDual = DualSVec64<JAC_CHUNK>;
/// Hyper-dual type used for Hessians.
pub type HessDual = HyperDualSVec64<HESS_CHUNK, HESS_CHUNK>;
