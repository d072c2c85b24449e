//! The scheme-independent block functions of the transcription: integral-goal quadrature
//! terms, path constraints and endpoint terms, and the [`Ctx`] helpers all blocks (the
//! schemes' defects included, see `trapezoidal` and `hermite_simpson`) use.
//!
//! Every block takes NLP-scaled local inputs `z`, laid out as `[x_1, u_1, …, x_k, u_k, p, (tf)]`
//! for its `k` points, multiplies them by their scales to get physical values, calls the user
//! functions and scales its outputs.

use std::sync::Arc;

use crate::problem::functions::{AdScalar, ErasedEnd, ErasedPoint};
use crate::problem::{Endpoints, PointInfo};
use crate::transcription::engine::BlockFn;

/// Normalised time of the generic point used while detecting sparsity.
const PROBE_TAU: f64 = 0.618_033_988_749_895;

/// Sizes and time information shared by all blocks.
#[derive(Clone, Debug)]
pub(crate) struct Ctx {
    pub nx: usize,
    pub nu: usize,
    pub np: usize,
    pub t0: f64,
    /// `Some(duration)` for a fixed final time; `None` if `tf` is the last local input.
    pub duration: Option<f64>,
}

impl Ctx {
    /// Physical local values of a block over `k` points.
    pub(crate) fn unscale<S: AdScalar>(&self, z: &[S], scales: &[f64]) -> Vec<S> {
        z.iter().zip(scales).map(|(v, s)| *v * *s).collect()
    }
    pub(crate) fn x<'a, S>(&self, v: &'a [S], k: usize) -> &'a [S] {
        let b = k * (self.nx + self.nu);
        &v[b..b + self.nx]
    }
    pub(crate) fn u<'a, S>(&self, v: &'a [S], k: usize) -> &'a [S] {
        let b = k * (self.nx + self.nu) + self.nx;
        &v[b..b + self.nu]
    }
    pub(crate) fn p<'a, S>(&self, v: &'a [S], k: usize) -> &'a [S] {
        let b = k * (self.nx + self.nu);
        &v[b..b + self.np]
    }
    pub(crate) fn tf<S: AdScalar>(&self, v: &[S]) -> S {
        match self.duration {
            Some(d) => S::from(self.t0 + d),
            None => v[v.len() - 1],
        }
    }
    pub(crate) fn duration<S: AdScalar>(&self, v: &[S]) -> S {
        match self.duration {
            Some(d) => S::from(d),
            None => v[v.len() - 1] - self.t0,
        }
    }
    pub(crate) fn point<S: AdScalar>(
        &self,
        f: &dyn ErasedPoint,
        pt: &PointInfo,
        probe: bool,
        v: &[S],
        k: usize,
        npts: usize,
    ) -> Vec<S> {
        let mut out = vec![S::from(0.0); f.n_out()];
        let mut pt = *pt;
        if probe {
            // A generic point: structure must not depend on where the first block of a kind
            // happens to lie (e.g. a term multiplied by tau vanishes at tau = 0).
            pt.probe = true;
            pt.tau = PROBE_TAU;
            pt.time = self.t0 + PROBE_TAU * self.duration.unwrap_or(1.0);
        }
        S::call_point(f, &pt, self.x(v, k), self.u(v, k), self.p(v, npts), &mut out);
        out
    }
}

/// One quadrature term of an integral goal: `coef · (tf − t0) · g(x, u, p)`.
pub(crate) struct IntegralTerm {
    pub ctx: Ctx,
    pub f: Arc<dyn ErasedPoint>,
    pub pt: PointInfo,
    pub coef: f64,
    pub scales: Vec<f64>,
}

impl BlockFn for IntegralTerm {
    fn n_out(&self) -> usize {
        1
    }
    fn eval<S: AdScalar>(&self, z: &[S], out: &mut [S], probe: bool) {
        let c = &self.ctx;
        let v = c.unscale(z, &self.scales);
        let g = c.point(self.f.as_ref(), &self.pt, probe, &v, 0, 1);
        out[0] = g[0] * c.duration(&v) * self.coef;
    }
}

/// A path constraint at one point: `f(x, u, p) · mult`.
pub(crate) struct PathTerm {
    pub ctx: Ctx,
    pub f: Arc<dyn ErasedPoint>,
    pub pt: PointInfo,
    pub mult: Vec<f64>,
    pub scales: Vec<f64>,
}

impl BlockFn for PathTerm {
    fn n_out(&self) -> usize {
        self.mult.len()
    }
    fn eval<S: AdScalar>(&self, z: &[S], out: &mut [S], probe: bool) {
        let c = &self.ctx;
        let v = c.unscale(z, &self.scales);
        let g = c.point(self.f.as_ref(), &self.pt, probe, &v, 0, 1);
        for (i, m) in self.mult.iter().enumerate() {
            out[i] = g[i] * *m;
        }
    }
}

/// An endpoint function (constraint or Mayer goal): `f(endpoints) · mult`; local inputs
/// `[x_0, u_0, x_f, u_f, p, (tf)]`.
pub(crate) struct EndpointTerm {
    pub ctx: Ctx,
    pub f: Arc<dyn ErasedEnd>,
    pub mult: Vec<f64>,
    pub scales: Vec<f64>,
}

impl BlockFn for EndpointTerm {
    fn n_out(&self) -> usize {
        self.mult.len()
    }
    fn eval<S: AdScalar>(&self, z: &[S], out: &mut [S], _probe: bool) {
        let c = &self.ctx;
        let v = c.unscale(z, &self.scales);
        let e = Endpoints {
            x0: c.x(&v, 0),
            u0: c.u(&v, 0),
            xf: c.x(&v, 1),
            uf: c.u(&v, 1),
            p: c.p(&v, 2),
            t0: S::from(c.t0),
            tf: c.tf(&v),
        };
        let mut g = vec![S::from(0.0); self.mult.len()];
        S::call_end(self.f.as_ref(), &e, &mut g);
        for (i, m) in self.mult.iter().enumerate() {
            out[i] = g[i] * *m;
        }
    }
}
