//! The scalar type user functions are written over, and the concrete dual types the crate
//! differentiates them with.
//!
//! User functions (dynamics, integrands, path and endpoint functions) are written **once**,
//! generically over `D: Scalar` ([`gaitlab_dual::Scalar`], the trait `gaitlab-body`'s
//! kinematics and dynamics are written over too), and are evaluated with
//! * `f64` for values,
//! * [`JacDual`] = [`FDual<JAC_CHUNK>`] (forward mode, `JAC_CHUNK` directions at a time) for
//!   exact Jacobians,
//! * [`HessDual`] = [`FHyperDual<HESS_CHUNK, HESS_CHUNK>`] (second-order forward mode, a
//!   `HESS_CHUNK × HESS_CHUNK` block of second derivatives at a time) for exact Hessians,
//! * [`HessTracer`] (a sparsity tracer: which inputs and which input pairs a value may depend
//!   on, [`HessTracer::WIDTH`] × [`HessTracer::WIDTH`] pairs at a time) once per block kind, for
//!   the Hessian's sparsity pattern.
//!
//! Because the scalar trait and the dual types are shared, a user function may call a body
//! routine directly with the scalar it is given.

pub use gaitlab_dual::{FDual, FHyperDual, HessTracer, Scalar};

/// Number of forward directions per Jacobian evaluation.
pub const JAC_CHUNK: usize = 8;
/// Size of the second-derivative block per Hessian evaluation.
pub const HESS_CHUNK: usize = 4;

/// Dual type used for Jacobians.
pub type JacDual = FDual<JAC_CHUNK>;
/// Hyper-dual type used for Hessians.
pub type HessDual = FHyperDual<HESS_CHUNK, HESS_CHUNK>;
