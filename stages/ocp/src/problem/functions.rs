//! User-function traits (written once, generic over the scalar type) and their type-erased
//! internal form.
//!
//! A [`PointFunction`] is a vector function of one collocation point's states, controls and the
//! static parameters, `out = f(x, u, p; point)`. It is used for dynamics (`n_out = nx`),
//! integrands of goals (`n_out = 1`) and path constraints. An [`EndpointFunction`] is a vector
//! function of the initial and final points, the parameters and the times, used for endpoint
//! (event) constraints and Mayer goals.
//!
//! Because Rust closures cannot be generic over a type, user functions are small structs that
//! implement these traits; `eval` must be generic over `D: Scalar` and use only `D` arithmetic on
//! the inputs (constants through `D::from(c)`), so that the crate can evaluate it with `f64`,
//! forward duals (exact Jacobians), hyper-duals (exact Hessians) and a sparsity tracer (the
//! Hessian's pattern).

use crate::error::Result;
use crate::scalar::{HessDual, HessTracer, JacDual, Scalar};

/// Sizes of a phase, handed to [`PointFunction::validate`] / [`EndpointFunction::validate`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Dims {
    /// Number of states.
    pub nx: usize,
    /// Number of controls.
    pub nu: usize,
    /// Number of static parameters.
    pub np: usize,
}

/// Where a function is being evaluated.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PointInfo {
    /// Index of the collocation point (mesh nodes and, for Hermite–Simpson, midpoints, in time
    /// order).
    pub index: usize,
    /// Mesh-node index if the point is a mesh node, `None` for a midpoint.
    pub node: Option<usize>,
    /// Normalised time in `[0, 1]`.
    pub tau: f64,
    /// Time `t0 + tau (tf - t0)`. With a free final time it is computed at the *guessed* final
    /// time and carries no derivative: express explicit time dependence through `tau` then.
    pub time: f64,
    /// `true` while the crate detects sparsity at random points (then `tau`/`time` are those of
    /// a generic interior point, not of the block's own point). The pattern detected for the
    /// first block of a kind is reused for all blocks of that kind, so functions whose
    /// structure depends on node data (a weight that is zero at some nodes, a mask) must then
    /// behave as at a generic node (e.g. use weight 1): the pattern must be the union over
    /// nodes.
    pub probe: bool,
}

/// A vector function of one point's `(x, u, p)` (`Send + Sync`: the transcription may
/// evaluate the collocation points on several threads, [`crate::NlpOptions::threads`]).
pub trait PointFunction: Send + Sync {
    /// Number of outputs.
    fn n_out(&self) -> usize;
    /// Evaluate. `x.len() == nx`, `u.len() == nu`, `p.len() == np`, `out.len() == n_out()`;
    /// `out` is zero-initialised.
    fn eval<D: Scalar>(&self, pt: &PointInfo, x: &[D], u: &[D], p: &[D], out: &mut [D]);
    /// Check the function against the phase sizes (indices in range, …).
    fn validate(&self, _dims: &Dims) -> Result<()> {
        Ok(())
    }
}

/// Endpoint data handed to [`EndpointFunction::eval`].
#[derive(Debug, Clone, Copy)]
pub struct Endpoints<'a, D> {
    /// States at `t0`.
    pub x0: &'a [D],
    /// Controls at `t0`.
    pub u0: &'a [D],
    /// States at `tf`.
    pub xf: &'a [D],
    /// Controls at `tf`.
    pub uf: &'a [D],
    /// Static parameters.
    pub p: &'a [D],
    /// Initial time (a constant).
    pub t0: D,
    /// Final time (a decision variable when the final time is free).
    pub tf: D,
}

/// A vector function of the endpoints (`Send + Sync`, as [`PointFunction`]).
pub trait EndpointFunction: Send + Sync {
    /// Number of outputs.
    fn n_out(&self) -> usize;
    /// Evaluate; `out` is zero-initialised.
    fn eval<D: Scalar>(&self, e: &Endpoints<'_, D>, out: &mut [D]);
    /// Check the function against the phase sizes.
    fn validate(&self, _dims: &Dims) -> Result<()> {
        Ok(())
    }
}

// ---------------------------------------------------------------------------------------------
// Type erasure: the generic methods above are monomorphised for the four scalar types the
// crate uses, behind object-safe traits.

pub(crate) trait ErasedPoint: Send + Sync {
    fn n_out(&self) -> usize;
    fn validate(&self, dims: &Dims) -> Result<()>;
    fn ev_f(&self, pt: &PointInfo, x: &[f64], u: &[f64], p: &[f64], out: &mut [f64]);
    fn ev_j(&self, pt: &PointInfo, x: &[JacDual], u: &[JacDual], p: &[JacDual], out: &mut [JacDual]);
    fn ev_h(&self, pt: &PointInfo, x: &[HessDual], u: &[HessDual], p: &[HessDual], out: &mut [HessDual]);
    fn ev_t(&self, pt: &PointInfo, x: &[HessTracer], u: &[HessTracer], p: &[HessTracer], out: &mut [HessTracer]);
}

impl<T: PointFunction> ErasedPoint for T {
    fn n_out(&self) -> usize {
        PointFunction::n_out(self)
    }
    fn validate(&self, dims: &Dims) -> Result<()> {
        PointFunction::validate(self, dims)
    }
    fn ev_f(&self, pt: &PointInfo, x: &[f64], u: &[f64], p: &[f64], out: &mut [f64]) {
        self.eval(pt, x, u, p, out)
    }
    fn ev_j(&self, pt: &PointInfo, x: &[JacDual], u: &[JacDual], p: &[JacDual], out: &mut [JacDual]) {
        self.eval(pt, x, u, p, out)
    }
    fn ev_h(&self, pt: &PointInfo, x: &[HessDual], u: &[HessDual], p: &[HessDual], out: &mut [HessDual]) {
        self.eval(pt, x, u, p, out)
    }
    fn ev_t(&self, pt: &PointInfo, x: &[HessTracer], u: &[HessTracer], p: &[HessTracer], out: &mut [HessTracer]) {
        self.eval(pt, x, u, p, out)
    }
}

pub(crate) trait ErasedEnd: Send + Sync {
    fn n_out(&self) -> usize;
    fn validate(&self, dims: &Dims) -> Result<()>;
    fn ev_f(&self, e: &Endpoints<'_, f64>, out: &mut [f64]);
    fn ev_j(&self, e: &Endpoints<'_, JacDual>, out: &mut [JacDual]);
    fn ev_h(&self, e: &Endpoints<'_, HessDual>, out: &mut [HessDual]);
    fn ev_t(&self, e: &Endpoints<'_, HessTracer>, out: &mut [HessTracer]);
}

impl<T: EndpointFunction> ErasedEnd for T {
    fn n_out(&self) -> usize {
        EndpointFunction::n_out(self)
    }
    fn validate(&self, dims: &Dims) -> Result<()> {
        EndpointFunction::validate(self, dims)
    }
    fn ev_f(&self, e: &Endpoints<'_, f64>, out: &mut [f64]) {
        self.eval(e, out)
    }
    fn ev_j(&self, e: &Endpoints<'_, JacDual>, out: &mut [JacDual]) {
        self.eval(e, out)
    }
    fn ev_h(&self, e: &Endpoints<'_, HessDual>, out: &mut [HessDual]) {
        self.eval(e, out)
    }
    fn ev_t(&self, e: &Endpoints<'_, HessTracer>, out: &mut [HessTracer]) {
        self.eval(e, out)
    }
}

/// Internal: the scalar types the crate evaluates with, and how each dispatches to the erased
/// user functions.
pub(crate) trait AdScalar: Scalar {
    fn call_point(f: &dyn ErasedPoint, pt: &PointInfo, x: &[Self], u: &[Self], p: &[Self], out: &mut [Self]);
    fn call_end(f: &dyn ErasedEnd, e: &Endpoints<'_, Self>, out: &mut [Self]);
}

impl AdScalar for f64 {
    fn call_point(f: &dyn ErasedPoint, pt: &PointInfo, x: &[f64], u: &[f64], p: &[f64], out: &mut [f64]) {
        f.ev_f(pt, x, u, p, out)
    }
    fn call_end(f: &dyn ErasedEnd, e: &Endpoints<'_, f64>, out: &mut [f64]) {
        f.ev_f(e, out)
    }
}
impl AdScalar for JacDual {
    fn call_point(f: &dyn ErasedPoint, pt: &PointInfo, x: &[Self], u: &[Self], p: &[Self], out: &mut [Self]) {
        f.ev_j(pt, x, u, p, out)
    }
    fn call_end(f: &dyn ErasedEnd, e: &Endpoints<'_, Self>, out: &mut [Self]) {
        f.ev_j(e, out)
    }
}
impl AdScalar for HessDual {
    fn call_point(f: &dyn ErasedPoint, pt: &PointInfo, x: &[Self], u: &[Self], p: &[Self], out: &mut [Self]) {
        f.ev_h(pt, x, u, p, out)
    }
    fn call_end(f: &dyn ErasedEnd, e: &Endpoints<'_, Self>, out: &mut [Self]) {
        f.ev_h(e, out)
    }
}
impl AdScalar for HessTracer {
    fn call_point(f: &dyn ErasedPoint, pt: &PointInfo, x: &[Self], u: &[Self], p: &[Self], out: &mut [Self]) {
        f.ev_t(pt, x, u, p, out)
    }
    fn call_end(f: &dyn ErasedEnd, e: &Endpoints<'_, Self>, out: &mut [Self]) {
        f.ev_t(e, out)
    }
}
