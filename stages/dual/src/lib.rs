//! # gaitlab-dual — exact derivatives, shared
//!
//! The scalar abstraction and the forward-mode number types that gaitlab's differentiable code
//! is written over and evaluated with, shared by `gaitlab-body` (kinematics, dynamics) and
//! `gaitlab-ocp` (optimal control):
//!
//! * [`Scalar`] — the trait every differentiable routine is generic over (`f64`, the types
//!   below, and num-dual's types as references);
//! * [`FDual<N>`] — value and `N` first derivatives (exact Jacobians, `N` directions per pass);
//! * [`FHyperDual<M, N>`] — value, `M + N` first derivatives and the `M × N` block of second
//!   derivatives (exact Hessians, one block per pass);
//! * [`HessTracer`] — value, first-order dependence and the pairs of inputs with a possibly
//!   nonzero second derivative, traced from the operations (structural Hessian sparsity).
//!
//! Since a body function and an optimal-control function are written over the same trait, the
//! optimal-control layer can evaluate body functions with its own dual numbers directly.

pub mod fastdual;
pub mod scalar;
pub mod tracer;

pub use fastdual::{FDual, FHyperDual};
pub use scalar::Scalar;
pub use tracer::HessTracer;
