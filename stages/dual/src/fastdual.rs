//! Branch-free, fixed-size forward-mode dual numbers: [`FDual<N>`] (value + N first
//! derivatives) and [`FHyperDual<M, N>`] (value, M + N first derivatives and the M × N block of
//! second derivatives).
//!
//! They implement [`nalgebra::RealField`] and [`Scalar`], so every routine written over
//! [`Scalar`] (gaitlab-body's kinematics and dynamics, gaitlab-ocp's problem functions) runs on
//! them unchanged; gaitlab-ocp differentiates with them. Unlike `num_dual::DualSVec64` /
//! `num_dual::HyperDualSVec64`, whose derivative parts are `Option<SMatrix>`, the derivative
//! parts here are plain arrays that are always present: no branches, no temporaries, and loops
//! of fixed length the compiler unrolls and vectorises. Semantics are those of num-dual:
//!
//! * `FDual<N>`: for `x` seeded with directions `d_k` (`eps[k] = d_k`), `f(x).eps[k] = ∇f · d_k`.
//! * `FHyperDual<M, N>`: with `eps1[a] = d1_a`, `eps2[b] = d2_b`, the result holds
//!   `eps1[a] = ∇f · d1_a`, `eps2[b] = ∇f · d2_b` and `eps1eps2[a][b] = d1_aᵀ ∇²f d2_b`.
//!
//! Every elementary function goes through one chain-rule helper (`chain`: `g(x)` from
//! `g(x.re), g'(x.re), g''(x.re)`; `chain2` for functions of two arguments: `atan2`, `powf`).
//! Comparisons (`PartialEq`, `PartialOrd`, `max`, `min`, `clamp`, approx traits) use the real
//! part only, so dual code takes the same branches as `f64` code. The real part of every result
//! is computed with the same `f64` operation as plain `f64` code would use, so the value part of
//! an algorithm evaluated with these types is bit-identical to the `f64` evaluation (provided the
//! algorithm itself uses only the operators and functions implemented here).
//!
//! Conversions to and from num-dual: `From` both ways and the methods
//! [`FDual::from_num_dual`] / [`FDual::to_num_dual`],
//! [`FHyperDual::from_num_dual`] / [`FHyperDual::to_num_dual`]. A `None` derivative in
//! num-dual converts to all zeros; the conversion back always produces `Some` parts.
//!
//! Non-smooth functions: `floor`, `ceil`, `round`, `trunc` and `signum` return a constant with
//! zero derivative parts (the derivative is zero almost everywhere); `fract` and `%` keep the
//! derivative of the continuous branch (`x - k`, `x - k·y` with the integer `k` held constant);
//! `abs`, `copysign`, `max`, `min`, `clamp` select a branch by the real part (at a kink the
//! one-sided derivative of the chosen branch). num-dual panics on `floor` … `fract` and `%`.
//! `powf` with a non-constant exponent differentiates the exponent only where `x > 0`.
//!
//! ```
//! use gaitlab_dual::{FDual, FHyperDual, Scalar};
//! // A function written once over `Scalar` ...
//! fn f<T: Scalar>(x: &[T]) -> T {
//!     x[0] * x[1].sin() + x[2] * 2.0
//! }
//! // ... its gradient along x_0, x_1, x_2 in one pass
//! let x: Vec<FDual<3>> = [0.5, 0.3, 1.0].iter().enumerate().map(|(k, &v)| FDual::variable(v, k)).collect();
//! let y = f(&x);
//! assert_eq!(y.re, f(&[0.5, 0.3, 1.0]));
//! assert!((y.eps[1] - 0.5 * 0.3f64.cos()).abs() < 1e-15);
//! // num-dual interop
//! let nd: num_dual::DualSVec64<3> = y.into();
//! assert_eq!(nd.eps.0.unwrap()[2], 2.0);
//! // second order: d²/dx² sin(x²) at x = 0.3 (eps1 = eps2 = 1)
//! let x = FHyperDual::<1, 1>::from_re(0.3).derivative1(0).derivative2(0);
//! let y = nalgebra::ComplexField::sin(x * x);
//! assert!((y.eps1eps2[0][0] - (2.0 * (0.09f64).cos() - 4.0 * 0.09 * (0.09f64).sin())).abs() < 1e-14);
//! ```

// Index loops over several fixed-size arrays at once are intended (and unrolled).
#![allow(clippy::needless_range_loop)]

use crate::scalar::Scalar;
use nalgebra::{SMatrix, SVector};
use num_dual::{Derivative, DualSVec64, HyperDualSVec64};
use num_traits::{FromPrimitive, Inv, Num, One, Signed, Zero};
use std::fmt;
use std::iter::{Product, Sum};
use std::ops::{Add, AddAssign, Div, DivAssign, Mul, MulAssign, Neg, Rem, RemAssign, Sub, SubAssign};

/// First-order forward-mode dual number with `N` derivative directions, stored inline.
///
/// `re` is the value, `eps[k]` the derivative along the k-th seeded direction. `Copy`, no heap,
/// no `Option`: every operation is a fixed loop over `N` lanes.
#[derive(Clone, Copy, Debug)]
pub struct FDual<const N: usize> {
    /// Value (real part).
    pub re: f64,
    /// First derivatives along the `N` seeded directions.
    pub eps: [f64; N],
}

/// Second-order forward-mode (hyper-dual) number with `M` + `N` first-derivative directions and
/// the `M × N` block of mixed second derivatives, stored inline (same semantics as
/// `num_dual::HyperDualSVec64<M, N>`).
#[derive(Clone, Copy, Debug)]
pub struct FHyperDual<const M: usize, const N: usize> {
    /// Value (real part).
    pub re: f64,
    /// First derivatives along the `M` directions `d1_a`.
    pub eps1: [f64; M],
    /// First derivatives along the `N` directions `d2_b`.
    pub eps2: [f64; N],
    /// Second derivatives `eps1eps2[a][b] = d1_aᵀ ∇²f d2_b`.
    pub eps1eps2: [[f64; N]; M],
}

// ---------------------------------------------------------------------------------------------
// FDual: core arithmetic
// ---------------------------------------------------------------------------------------------

impl<const N: usize> FDual<N> {
    /// Constant (all derivative parts zero).
    #[inline(always)]
    pub const fn from_re(re: f64) -> Self {
        FDual { re, eps: [0.0; N] }
    }

    /// From value and derivative parts.
    #[inline(always)]
    pub const fn new(re: f64, eps: [f64; N]) -> Self {
        FDual { re, eps }
    }

    /// Independent variable: value `re`, derivative 1 along direction `k` (0 elsewhere).
    #[inline]
    pub fn variable(re: f64, k: usize) -> Self {
        Self::from_re(re).derivative(k)
    }

    /// Set the derivative part to the unit vector `e_k` (like num-dual's `derivative(k)`).
    #[inline]
    pub fn derivative(mut self, k: usize) -> Self {
        self.eps = [0.0; N];
        self.eps[k] = 1.0;
        self
    }

    /// `true` when all derivative parts are exactly zero.
    #[inline]
    pub fn is_constant(&self) -> bool {
        self.eps.iter().all(|&e| e == 0.0)
    }

    /// Chain rule for `g(self)` given `g(re)`, `g'(re)` and `g''(re)` (unused at first order).
    #[inline(always)]
    fn chain(self, f0: f64, f1: f64, _f2: f64) -> Self {
        let mut eps = [0.0; N];
        for k in 0..N {
            eps[k] = f1 * self.eps[k];
        }
        FDual { re: f0, eps }
    }

    /// Chain rule for `g(self, y)` given `g` and its first partials (the second ones are unused
    /// at first order).
    #[allow(clippy::too_many_arguments)]
    #[inline(always)]
    fn chain2(self, y: Self, f0: f64, fx: f64, fy: f64, _fxx: f64, _fxy: f64, _fyy: f64) -> Self {
        let mut eps = [0.0; N];
        for k in 0..N {
            eps[k] = fx * self.eps[k] + fy * y.eps[k];
        }
        FDual { re: f0, eps }
    }

    #[inline(always)]
    fn add_(self, o: Self) -> Self {
        let mut eps = self.eps;
        for k in 0..N {
            eps[k] += o.eps[k];
        }
        FDual {
            re: self.re + o.re,
            eps,
        }
    }

    #[inline(always)]
    fn sub_(self, o: Self) -> Self {
        let mut eps = self.eps;
        for k in 0..N {
            eps[k] -= o.eps[k];
        }
        FDual {
            re: self.re - o.re,
            eps,
        }
    }

    #[inline(always)]
    fn neg_(self) -> Self {
        let mut eps = self.eps;
        for e in eps.iter_mut() {
            *e = -*e;
        }
        FDual { re: -self.re, eps }
    }

    #[inline(always)]
    fn mul_(self, o: Self) -> Self {
        let mut eps = [0.0; N];
        for k in 0..N {
            eps[k] = self.re * o.eps[k] + o.re * self.eps[k];
        }
        FDual {
            re: self.re * o.re,
            eps,
        }
    }

    #[inline(always)]
    fn div_(self, o: Self) -> Self {
        let inv = 1.0 / o.re;
        let r = self.re / o.re;
        let mut eps = [0.0; N];
        for k in 0..N {
            eps[k] = (self.eps[k] - r * o.eps[k]) * inv;
        }
        FDual { re: r, eps }
    }

    /// Multiply all parts by an `f64`.
    #[inline(always)]
    fn scale_f(self, s: f64) -> Self {
        let mut eps = self.eps;
        for e in eps.iter_mut() {
            *e *= s;
        }
        FDual { re: self.re * s, eps }
    }

    /// Divide all parts by an `f64` (value part by true division, like `f64` code).
    #[inline(always)]
    fn unscale_f(self, s: f64) -> Self {
        let inv = 1.0 / s;
        let mut eps = self.eps;
        for e in eps.iter_mut() {
            *e *= inv;
        }
        FDual { re: self.re / s, eps }
    }

    #[inline(always)]
    fn with_re(mut self, re: f64) -> Self {
        self.re = re;
        self
    }

    /// Convert from num-dual (`None` derivative = zeros).
    #[inline]
    pub fn from_num_dual(d: &DualSVec64<N>) -> Self {
        let mut eps = [0.0; N];
        if let Some(v) = d.eps.0.as_ref() {
            for k in 0..N {
                eps[k] = v[k];
            }
        }
        FDual { re: d.re, eps }
    }

    /// Convert to num-dual (the derivative part is always `Some`).
    #[inline]
    pub fn to_num_dual(&self) -> DualSVec64<N> {
        DualSVec64::<N>::new(self.re, Derivative::some(SVector::<f64, N>::from(self.eps)))
    }
}

impl<const N: usize> From<DualSVec64<N>> for FDual<N> {
    #[inline]
    fn from(d: DualSVec64<N>) -> Self {
        FDual::from_num_dual(&d)
    }
}

impl<const N: usize> From<FDual<N>> for DualSVec64<N> {
    #[inline]
    fn from(d: FDual<N>) -> Self {
        d.to_num_dual()
    }
}

impl<const N: usize> fmt::Display for FDual<N> {
    fn fmt(&self, f: &mut fmt::Formatter) -> fmt::Result {
        write!(f, "{}", self.re)?;
        if N > 0 {
            write!(f, " + {:?}ε", self.eps)?;
        }
        Ok(())
    }
}

// ---------------------------------------------------------------------------------------------
// FHyperDual: core arithmetic
// ---------------------------------------------------------------------------------------------

impl<const M: usize, const N: usize> FHyperDual<M, N> {
    /// Constant (all derivative parts zero).
    #[inline(always)]
    pub const fn from_re(re: f64) -> Self {
        FHyperDual {
            re,
            eps1: [0.0; M],
            eps2: [0.0; N],
            eps1eps2: [[0.0; N]; M],
        }
    }

    /// From all parts.
    #[inline(always)]
    pub const fn new(re: f64, eps1: [f64; M], eps2: [f64; N], eps1eps2: [[f64; N]; M]) -> Self {
        FHyperDual {
            re,
            eps1,
            eps2,
            eps1eps2,
        }
    }

    /// Set `eps1` to the unit vector `e_a` (like num-dual's `derivative1(a)`).
    #[inline]
    pub fn derivative1(mut self, a: usize) -> Self {
        self.eps1 = [0.0; M];
        self.eps1[a] = 1.0;
        self
    }

    /// Set `eps2` to the unit vector `e_b` (like num-dual's `derivative2(b)`).
    #[inline]
    pub fn derivative2(mut self, b: usize) -> Self {
        self.eps2 = [0.0; N];
        self.eps2[b] = 1.0;
        self
    }

    /// `true` when all derivative parts are exactly zero.
    #[inline]
    pub fn is_constant(&self) -> bool {
        self.eps1.iter().all(|&e| e == 0.0)
            && self.eps2.iter().all(|&e| e == 0.0)
            && self.eps1eps2.iter().all(|r| r.iter().all(|&e| e == 0.0))
    }

    /// Chain rule for `g(self)` given `g(re)`, `g'(re)`, `g''(re)`:
    /// first parts `g' ε`, second part `g' ε1ε2 + g'' ε1 ⊗ ε2`.
    #[inline(always)]
    fn chain(self, f0: f64, f1: f64, f2: f64) -> Self {
        let mut r = Self::from_re(f0);
        for a in 0..M {
            r.eps1[a] = f1 * self.eps1[a];
        }
        for b in 0..N {
            r.eps2[b] = f1 * self.eps2[b];
        }
        for a in 0..M {
            let s = f2 * self.eps1[a];
            for b in 0..N {
                r.eps1eps2[a][b] = f1 * self.eps1eps2[a][b] + s * self.eps2[b];
            }
        }
        r
    }

    /// Chain rule for `g(x = self, y)` from `g` and its first and second partial derivatives
    /// at `(x.re, y.re)`.
    #[allow(clippy::too_many_arguments)]
    #[inline(always)]
    fn chain2(self, y: Self, f0: f64, fx: f64, fy: f64, fxx: f64, fxy: f64, fyy: f64) -> Self {
        let x = self;
        let mut r = Self::from_re(f0);
        for a in 0..M {
            r.eps1[a] = fx * x.eps1[a] + fy * y.eps1[a];
        }
        for b in 0..N {
            r.eps2[b] = fx * x.eps2[b] + fy * y.eps2[b];
        }
        for a in 0..M {
            // (fxx x1 + fxy y1)[a] x2[b] + (fxy x1 + fyy y1)[a] y2[b]
            let sx = fxx * x.eps1[a] + fxy * y.eps1[a];
            let sy = fxy * x.eps1[a] + fyy * y.eps1[a];
            for b in 0..N {
                r.eps1eps2[a][b] = fx * x.eps1eps2[a][b] + fy * y.eps1eps2[a][b] + sx * x.eps2[b] + sy * y.eps2[b];
            }
        }
        r
    }

    #[inline(always)]
    fn add_(self, o: Self) -> Self {
        let mut r = self;
        r.re += o.re;
        for a in 0..M {
            r.eps1[a] += o.eps1[a];
        }
        for b in 0..N {
            r.eps2[b] += o.eps2[b];
        }
        for a in 0..M {
            for b in 0..N {
                r.eps1eps2[a][b] += o.eps1eps2[a][b];
            }
        }
        r
    }

    #[inline(always)]
    fn sub_(self, o: Self) -> Self {
        let mut r = self;
        r.re -= o.re;
        for a in 0..M {
            r.eps1[a] -= o.eps1[a];
        }
        for b in 0..N {
            r.eps2[b] -= o.eps2[b];
        }
        for a in 0..M {
            for b in 0..N {
                r.eps1eps2[a][b] -= o.eps1eps2[a][b];
            }
        }
        r
    }

    #[inline(always)]
    fn neg_(self) -> Self {
        let mut r = self;
        r.re = -r.re;
        for e in r.eps1.iter_mut() {
            *e = -*e;
        }
        for e in r.eps2.iter_mut() {
            *e = -*e;
        }
        for row in r.eps1eps2.iter_mut() {
            for e in row.iter_mut() {
                *e = -*e;
            }
        }
        r
    }

    #[inline(always)]
    fn mul_(self, o: Self) -> Self {
        let (x, y) = (self, o);
        let mut r = Self::from_re(x.re * y.re);
        for a in 0..M {
            r.eps1[a] = x.re * y.eps1[a] + y.re * x.eps1[a];
        }
        for b in 0..N {
            r.eps2[b] = x.re * y.eps2[b] + y.re * x.eps2[b];
        }
        for a in 0..M {
            for b in 0..N {
                r.eps1eps2[a][b] =
                    x.re * y.eps1eps2[a][b] + y.re * x.eps1eps2[a][b] + x.eps1[a] * y.eps2[b] + y.eps1[a] * x.eps2[b];
            }
        }
        r
    }

    /// `r = x / y` from `x = r y`: `r' = (x' - r y') / y`,
    /// `r12 = (x12 - r y12 - r1 ⊗ y2 - y1 ⊗ r2) / y`.
    #[inline(always)]
    fn div_(self, o: Self) -> Self {
        let (x, y) = (self, o);
        let inv = 1.0 / y.re;
        let mut r = Self::from_re(x.re / y.re);
        let q = r.re;
        for a in 0..M {
            r.eps1[a] = (x.eps1[a] - q * y.eps1[a]) * inv;
        }
        for b in 0..N {
            r.eps2[b] = (x.eps2[b] - q * y.eps2[b]) * inv;
        }
        for a in 0..M {
            for b in 0..N {
                r.eps1eps2[a][b] =
                    (x.eps1eps2[a][b] - q * y.eps1eps2[a][b] - r.eps1[a] * y.eps2[b] - y.eps1[a] * r.eps2[b]) * inv;
            }
        }
        r
    }

    /// Multiply all parts by an `f64`.
    #[inline(always)]
    fn scale_f(self, s: f64) -> Self {
        let mut r = self;
        r.re *= s;
        for e in r.eps1.iter_mut() {
            *e *= s;
        }
        for e in r.eps2.iter_mut() {
            *e *= s;
        }
        for row in r.eps1eps2.iter_mut() {
            for e in row.iter_mut() {
                *e *= s;
            }
        }
        r
    }

    /// Divide all parts by an `f64` (value part by true division, like `f64` code).
    #[inline(always)]
    fn unscale_f(self, s: f64) -> Self {
        let re = self.re / s;
        self.scale_f(1.0 / s).with_re(re)
    }

    #[inline(always)]
    fn with_re(mut self, re: f64) -> Self {
        self.re = re;
        self
    }

    /// Convert from num-dual (`None` derivative parts = zeros).
    #[inline]
    pub fn from_num_dual(d: &HyperDualSVec64<M, N>) -> Self {
        let mut r = Self::from_re(d.re);
        if let Some(v) = d.eps1.0.as_ref() {
            for a in 0..M {
                r.eps1[a] = v[a];
            }
        }
        if let Some(v) = d.eps2.0.as_ref() {
            for b in 0..N {
                r.eps2[b] = v[b];
            }
        }
        if let Some(v) = d.eps1eps2.0.as_ref() {
            for a in 0..M {
                for b in 0..N {
                    r.eps1eps2[a][b] = v[(a, b)];
                }
            }
        }
        r
    }

    /// Convert to num-dual (all derivative parts are `Some`).
    #[inline]
    pub fn to_num_dual(&self) -> HyperDualSVec64<M, N> {
        let e1 = SVector::<f64, M>::from(self.eps1);
        let e2 = SMatrix::<f64, 1, N>::from_fn(|_, b| self.eps2[b]);
        let e12 = SMatrix::<f64, M, N>::from_fn(|a, b| self.eps1eps2[a][b]);
        HyperDualSVec64::<M, N>::new(
            self.re,
            Derivative::some(e1),
            Derivative::some(e2),
            Derivative::some(e12),
        )
    }
}

impl<const M: usize, const N: usize> From<HyperDualSVec64<M, N>> for FHyperDual<M, N> {
    #[inline]
    fn from(d: HyperDualSVec64<M, N>) -> Self {
        FHyperDual::from_num_dual(&d)
    }
}

impl<const M: usize, const N: usize> From<FHyperDual<M, N>> for HyperDualSVec64<M, N> {
    #[inline]
    fn from(d: FHyperDual<M, N>) -> Self {
        d.to_num_dual()
    }
}

impl<const M: usize, const N: usize> fmt::Display for FHyperDual<M, N> {
    fn fmt(&self, f: &mut fmt::Formatter) -> fmt::Result {
        write!(f, "{}", self.re)?;
        if M > 0 {
            write!(f, " + {:?}ε1", self.eps1)?;
        }
        if N > 0 {
            write!(f, " + {:?}ε2", self.eps2)?;
        }
        if M > 0 && N > 0 {
            write!(f, " + {:?}ε1ε2", self.eps1eps2)?;
        }
        Ok(())
    }
}

// ---------------------------------------------------------------------------------------------
// Everything else, shared by both types (written once in terms of the core methods above;
// `crate::tracer::HessTracer` has the same core methods and uses it too)
// ---------------------------------------------------------------------------------------------

macro_rules! impl_forward_ad {
    ([$($g:tt)*], $t:ty) => {
        impl<$($g)*> Default for $t {
            #[inline]
            fn default() -> Self {
                Self::from_re(0.0)
            }
        }

        impl<$($g)*> From<f64> for $t {
            #[inline(always)]
            fn from(x: f64) -> Self {
                Self::from_re(x)
            }
        }

        impl<$($g)*> Scalar for $t {
            #[inline(always)]
            fn cst(x: f64) -> Self {
                Self::from_re(x)
            }
            #[inline(always)]
            fn re(&self) -> f64 {
                self.re
            }
            #[inline(always)]
            fn mul_cst(self, c: f64) -> Self {
                self.scale_f(c)
            }
        }

        // ----- operators (by value; `Self op Self`, `Self op f64`, `f64 op Self`)
        impl<$($g)*> Add for $t {
            type Output = Self;
            #[inline(always)]
            fn add(self, o: Self) -> Self {
                self.add_(o)
            }
        }
        impl<$($g)*> Sub for $t {
            type Output = Self;
            #[inline(always)]
            fn sub(self, o: Self) -> Self {
                self.sub_(o)
            }
        }
        impl<$($g)*> Mul for $t {
            type Output = Self;
            #[inline(always)]
            fn mul(self, o: Self) -> Self {
                self.mul_(o)
            }
        }
        impl<$($g)*> Div for $t {
            type Output = Self;
            #[inline(always)]
            fn div(self, o: Self) -> Self {
                self.div_(o)
            }
        }
        /// `x % y = x - k y` with `k = trunc(x.re / y.re)` held constant (the value part is
        /// `x.re % y.re`).
        impl<$($g)*> Rem for $t {
            type Output = Self;
            #[inline]
            fn rem(self, o: Self) -> Self {
                let k = (self.re / o.re).trunc();
                self.sub_(o.scale_f(k)).with_re(self.re % o.re)
            }
        }
        impl<$($g)*> Neg for $t {
            type Output = Self;
            #[inline(always)]
            fn neg(self) -> Self {
                self.neg_()
            }
        }
        impl<$($g)*> Add<f64> for $t {
            type Output = Self;
            #[inline(always)]
            fn add(mut self, o: f64) -> Self {
                self.re += o;
                self
            }
        }
        impl<$($g)*> Sub<f64> for $t {
            type Output = Self;
            #[inline(always)]
            fn sub(mut self, o: f64) -> Self {
                self.re -= o;
                self
            }
        }
        impl<$($g)*> Mul<f64> for $t {
            type Output = Self;
            #[inline(always)]
            fn mul(self, o: f64) -> Self {
                self.scale_f(o)
            }
        }
        impl<$($g)*> Div<f64> for $t {
            type Output = Self;
            #[inline(always)]
            fn div(self, o: f64) -> Self {
                self.unscale_f(o)
            }
        }
        impl<$($g)*> Rem<f64> for $t {
            type Output = Self;
            #[inline]
            fn rem(self, o: f64) -> Self {
                self.with_re(self.re % o)
            }
        }
        impl<$($g)*> Add<$t> for f64 {
            type Output = $t;
            #[inline(always)]
            fn add(self, o: $t) -> $t {
                o + self
            }
        }
        impl<$($g)*> Sub<$t> for f64 {
            type Output = $t;
            #[inline(always)]
            fn sub(self, o: $t) -> $t {
                o.neg_().with_re(self - o.re)
            }
        }
        impl<$($g)*> Mul<$t> for f64 {
            type Output = $t;
            #[inline(always)]
            fn mul(self, o: $t) -> $t {
                o.scale_f(self)
            }
        }
        impl<$($g)*> Div<$t> for f64 {
            type Output = $t;
            #[inline(always)]
            fn div(self, o: $t) -> $t {
                <$t>::from_re(self).div_(o)
            }
        }
        impl<$($g)*> Rem<$t> for f64 {
            type Output = $t;
            #[inline]
            fn rem(self, o: $t) -> $t {
                <$t>::from_re(self) % o
            }
        }
        impl<$($g)*> AddAssign for $t {
            #[inline(always)]
            fn add_assign(&mut self, o: Self) {
                *self = self.add_(o);
            }
        }
        impl<$($g)*> SubAssign for $t {
            #[inline(always)]
            fn sub_assign(&mut self, o: Self) {
                *self = self.sub_(o);
            }
        }
        impl<$($g)*> MulAssign for $t {
            #[inline(always)]
            fn mul_assign(&mut self, o: Self) {
                *self = self.mul_(o);
            }
        }
        impl<$($g)*> DivAssign for $t {
            #[inline(always)]
            fn div_assign(&mut self, o: Self) {
                *self = self.div_(o);
            }
        }
        impl<$($g)*> RemAssign for $t {
            #[inline]
            fn rem_assign(&mut self, o: Self) {
                *self = *self % o;
            }
        }
        impl<$($g)*> AddAssign<f64> for $t {
            #[inline(always)]
            fn add_assign(&mut self, o: f64) {
                self.re += o;
            }
        }
        impl<$($g)*> SubAssign<f64> for $t {
            #[inline(always)]
            fn sub_assign(&mut self, o: f64) {
                self.re -= o;
            }
        }
        impl<$($g)*> MulAssign<f64> for $t {
            #[inline(always)]
            fn mul_assign(&mut self, o: f64) {
                *self = self.scale_f(o);
            }
        }
        impl<$($g)*> DivAssign<f64> for $t {
            #[inline(always)]
            fn div_assign(&mut self, o: f64) {
                *self = self.unscale_f(o);
            }
        }
        impl<$($g)*> RemAssign<f64> for $t {
            #[inline]
            fn rem_assign(&mut self, o: f64) {
                *self = *self % o;
            }
        }
        impl<$($g)*> Sum for $t {
            fn sum<I: Iterator<Item = Self>>(iter: I) -> Self {
                iter.fold(Self::from_re(0.0), |a, b| a.add_(b))
            }
        }
        impl<'a, $($g)*> Sum<&'a $t> for $t {
            fn sum<I: Iterator<Item = &'a $t>>(iter: I) -> Self {
                iter.fold(Self::from_re(0.0), |a, b| a.add_(*b))
            }
        }
        impl<$($g)*> Product for $t {
            fn product<I: Iterator<Item = Self>>(iter: I) -> Self {
                iter.fold(Self::from_re(1.0), |a, b| a.mul_(b))
            }
        }
        impl<'a, $($g)*> Product<&'a $t> for $t {
            fn product<I: Iterator<Item = &'a $t>>(iter: I) -> Self {
                iter.fold(Self::from_re(1.0), |a, b| a.mul_(*b))
            }
        }

        // ----- comparisons: real part only
        impl<$($g)*> PartialEq for $t {
            #[inline]
            fn eq(&self, o: &Self) -> bool {
                self.re == o.re
            }
        }
        impl<$($g)*> PartialEq<f64> for $t {
            #[inline]
            fn eq(&self, o: &f64) -> bool {
                self.re == *o
            }
        }
        impl<$($g)*> PartialOrd for $t {
            #[inline]
            fn partial_cmp(&self, o: &Self) -> Option<std::cmp::Ordering> {
                self.re.partial_cmp(&o.re)
            }
        }
        impl<$($g)*> PartialOrd<f64> for $t {
            #[inline]
            fn partial_cmp(&self, o: &f64) -> Option<std::cmp::Ordering> {
                self.re.partial_cmp(o)
            }
        }

        // ----- num-traits
        impl<$($g)*> Zero for $t {
            #[inline(always)]
            fn zero() -> Self {
                Self::from_re(0.0)
            }
            #[inline]
            fn is_zero(&self) -> bool {
                self.re == 0.0
            }
        }
        impl<$($g)*> One for $t {
            #[inline(always)]
            fn one() -> Self {
                Self::from_re(1.0)
            }
            #[inline]
            fn is_one(&self) -> bool {
                self.re == 1.0
            }
        }
        impl<$($g)*> Num for $t {
            type FromStrRadixErr = <f64 as Num>::FromStrRadixErr;
            /// Parses the value part (derivative parts zero).
            fn from_str_radix(s: &str, radix: u32) -> Result<Self, Self::FromStrRadixErr> {
                <f64 as Num>::from_str_radix(s, radix).map(Self::from_re)
            }
        }
        impl<$($g)*> Inv for $t {
            type Output = Self;
            #[inline]
            fn inv(self) -> Self {
                nalgebra::ComplexField::recip(self)
            }
        }
        impl<$($g)*> Signed for $t {
            /// `x` or `-x` by the sign of the real part (`+0.0` counts as positive).
            #[inline]
            fn abs(&self) -> Self {
                if self.re.is_sign_positive() {
                    *self
                } else {
                    self.neg_()
                }
            }
            #[inline]
            fn abs_sub(&self, o: &Self) -> Self {
                if self.re > o.re {
                    self.sub_(*o)
                } else {
                    Self::from_re(0.0)
                }
            }
            /// Constant `f64::signum(re)` (`±1`, zero derivative).
            #[inline]
            fn signum(&self) -> Self {
                Self::from_re(Signed::signum(&self.re))
            }
            /// As for `f64`: sign bit of the real part (`+0.0` is positive).
            #[inline]
            fn is_positive(&self) -> bool {
                Signed::is_positive(&self.re)
            }
            /// As for `f64`: sign bit of the real part (`-0.0` is negative).
            #[inline]
            fn is_negative(&self) -> bool {
                Signed::is_negative(&self.re)
            }
        }
        impl<$($g)*> FromPrimitive for $t {
            #[inline]
            fn from_i64(n: i64) -> Option<Self> {
                Some(Self::from_re(n as f64))
            }
            #[inline]
            fn from_u64(n: u64) -> Option<Self> {
                Some(Self::from_re(n as f64))
            }
            #[inline]
            fn from_i32(n: i32) -> Option<Self> {
                Some(Self::from_re(n as f64))
            }
            #[inline]
            fn from_u32(n: u32) -> Option<Self> {
                Some(Self::from_re(n as f64))
            }
            #[inline]
            fn from_f32(n: f32) -> Option<Self> {
                Some(Self::from_re(n as f64))
            }
            #[inline]
            fn from_f64(n: f64) -> Option<Self> {
                Some(Self::from_re(n))
            }
        }

        // ----- approx: real part only (like PartialEq)
        impl<$($g)*> approx::AbsDiffEq for $t {
            type Epsilon = Self;
            #[inline]
            fn default_epsilon() -> Self {
                Self::from_re(f64::EPSILON)
            }
            #[inline]
            fn abs_diff_eq(&self, o: &Self, epsilon: Self) -> bool {
                self.re.abs_diff_eq(&o.re, epsilon.re)
            }
        }
        impl<$($g)*> approx::RelativeEq for $t {
            #[inline]
            fn default_max_relative() -> Self {
                Self::from_re(f64::EPSILON)
            }
            #[inline]
            fn relative_eq(&self, o: &Self, epsilon: Self, max_relative: Self) -> bool {
                self.re.relative_eq(&o.re, epsilon.re, max_relative.re)
            }
        }
        impl<$($g)*> approx::UlpsEq for $t {
            #[inline]
            fn default_max_ulps() -> u32 {
                <f64 as approx::UlpsEq>::default_max_ulps()
            }
            #[inline]
            fn ulps_eq(&self, o: &Self, epsilon: Self, max_ulps: u32) -> bool {
                self.re.ulps_eq(&o.re, epsilon.re, max_ulps)
            }
        }

        // ----- simba: one SIMD lane; conversions with f64 / f32 (drop derivatives on the way
        // down, constants on the way up)
        impl<$($g)*> nalgebra::SimdValue for $t {
            const LANES: usize = 1;
            type Element = Self;
            type SimdBool = bool;
            #[inline(always)]
            fn splat(val: Self) -> Self {
                val
            }
            #[inline(always)]
            fn extract(&self, _: usize) -> Self {
                *self
            }
            #[inline(always)]
            unsafe fn extract_unchecked(&self, _: usize) -> Self {
                *self
            }
            #[inline(always)]
            fn replace(&mut self, _: usize, val: Self) {
                *self = val;
            }
            #[inline(always)]
            unsafe fn replace_unchecked(&mut self, _: usize, val: Self) {
                *self = val;
            }
            #[inline(always)]
            fn select(self, cond: bool, other: Self) -> Self {
                if cond {
                    self
                } else {
                    other
                }
            }
        }
        impl<$($g)*> simba::scalar::SubsetOf<$t> for $t {
            #[inline(always)]
            fn to_superset(&self) -> Self {
                *self
            }
            #[inline(always)]
            fn from_superset_unchecked(element: &Self) -> Self {
                *element
            }
            #[inline(always)]
            fn is_in_subset(_: &Self) -> bool {
                true
            }
        }
        impl<$($g)*> simba::scalar::SubsetOf<$t> for f64 {
            #[inline(always)]
            fn to_superset(&self) -> $t {
                <$t>::from_re(*self)
            }
            #[inline(always)]
            fn from_superset_unchecked(element: &$t) -> f64 {
                element.re
            }
            #[inline(always)]
            fn is_in_subset(_: &$t) -> bool {
                true
            }
        }
        impl<$($g)*> simba::scalar::SubsetOf<$t> for f32 {
            #[inline(always)]
            fn to_superset(&self) -> $t {
                <$t>::from_re(*self as f64)
            }
            #[inline(always)]
            fn from_superset_unchecked(element: &$t) -> f32 {
                element.re as f32
            }
            #[inline(always)]
            fn is_in_subset(_: &$t) -> bool {
                true
            }
        }
        impl<$($g)*> nalgebra::Field for $t {}

        impl<$($g)*> nalgebra::ComplexField for $t {
            type RealField = Self;

            #[inline(always)]
            fn from_real(re: Self) -> Self {
                re
            }
            #[inline(always)]
            fn real(self) -> Self {
                self
            }
            #[inline(always)]
            fn imaginary(self) -> Self {
                Self::from_re(0.0)
            }
            #[inline]
            fn modulus(self) -> Self {
                Signed::abs(&self)
            }
            #[inline]
            fn modulus_squared(self) -> Self {
                self.mul_(self)
            }
            #[inline]
            fn argument(self) -> Self {
                Self::from_re(if self.re < 0.0 { std::f64::consts::PI } else { 0.0 })
            }
            #[inline]
            fn norm1(self) -> Self {
                Signed::abs(&self)
            }
            #[inline(always)]
            fn scale(self, factor: Self) -> Self {
                self.mul_(factor)
            }
            #[inline(always)]
            fn unscale(self, factor: Self) -> Self {
                self.div_(factor)
            }
            /// Constant (zero derivative).
            #[inline]
            fn floor(self) -> Self {
                Self::from_re(self.re.floor())
            }
            /// Constant (zero derivative).
            #[inline]
            fn ceil(self) -> Self {
                Self::from_re(self.re.ceil())
            }
            /// Constant (zero derivative).
            #[inline]
            fn round(self) -> Self {
                Self::from_re(self.re.round())
            }
            /// Constant (zero derivative).
            #[inline]
            fn trunc(self) -> Self {
                Self::from_re(self.re.trunc())
            }
            /// `x - trunc(x)`: derivative parts of `x` (the integer part is constant).
            #[inline]
            fn fract(self) -> Self {
                self.with_re(self.re.fract())
            }
            /// `self * a + b`; value part fused like `f64::mul_add`.
            #[inline]
            fn mul_add(self, a: Self, b: Self) -> Self {
                self.mul_(a).add_(b).with_re(self.re.mul_add(a.re, b.re))
            }
            #[inline]
            fn abs(self) -> Self {
                Signed::abs(&self)
            }
            /// `sqrt(x² + y²)` (value part by `f64::hypot`).
            #[inline]
            fn hypot(self, other: Self) -> Self {
                let s = self.mul_(self).add_(other.mul_(other));
                nalgebra::ComplexField::sqrt(s).with_re(self.re.hypot(other.re))
            }
            #[inline]
            fn recip(self) -> Self {
                let f0 = 1.0 / self.re;
                let f1 = -f0 * f0;
                self.chain(f0, f1, -2.0 * f1 * f0)
            }
            #[inline(always)]
            fn conjugate(self) -> Self {
                self
            }
            /// Constant `f64::signum(re)` (`±1`, zero derivative).
            #[inline]
            fn signum(self) -> Self {
                Signed::signum(&self)
            }
            #[inline]
            fn sin(self) -> Self {
                let (s, c) = self.re.sin_cos();
                self.chain(s, c, -s)
            }
            #[inline]
            fn cos(self) -> Self {
                let (s, c) = self.re.sin_cos();
                self.chain(c, -s, -c)
            }
            #[inline]
            fn sin_cos(self) -> (Self, Self) {
                let (s, c) = self.re.sin_cos();
                (self.chain(s, c, -s), self.chain(c, -s, -c))
            }
            #[inline]
            fn sinh_cosh(self) -> (Self, Self) {
                let (s, c) = (self.re.sinh(), self.re.cosh());
                (self.chain(s, c, s), self.chain(c, s, c))
            }
            #[inline]
            fn tan(self) -> Self {
                let t = self.re.tan();
                let f1 = 1.0 + t * t;
                self.chain(t, f1, 2.0 * t * f1)
            }
            #[inline]
            fn asin(self) -> Self {
                let x = self.re;
                let r = 1.0 / (1.0 - x * x);
                let f1 = r.sqrt();
                self.chain(x.asin(), f1, x * f1 * r)
            }
            #[inline]
            fn acos(self) -> Self {
                let x = self.re;
                let r = 1.0 / (1.0 - x * x);
                let f1 = -r.sqrt();
                self.chain(x.acos(), f1, x * f1 * r)
            }
            #[inline]
            fn atan(self) -> Self {
                let x = self.re;
                let f1 = 1.0 / (1.0 + x * x);
                self.chain(x.atan(), f1, -2.0 * x * f1 * f1)
            }
            #[inline]
            fn sinh(self) -> Self {
                let (s, c) = (self.re.sinh(), self.re.cosh());
                self.chain(s, c, s)
            }
            #[inline]
            fn cosh(self) -> Self {
                let (s, c) = (self.re.sinh(), self.re.cosh());
                self.chain(c, s, c)
            }
            #[inline]
            fn tanh(self) -> Self {
                let t = self.re.tanh();
                let f1 = 1.0 - t * t;
                self.chain(t, f1, -2.0 * t * f1)
            }
            #[inline]
            fn asinh(self) -> Self {
                let x = self.re;
                let r = 1.0 / (1.0 + x * x);
                let f1 = r.sqrt();
                self.chain(x.asinh(), f1, -x * f1 * r)
            }
            #[inline]
            fn acosh(self) -> Self {
                let x = self.re;
                let r = 1.0 / (x * x - 1.0);
                let f1 = r.sqrt();
                self.chain(x.acosh(), f1, -x * f1 * r)
            }
            #[inline]
            fn atanh(self) -> Self {
                let x = self.re;
                let f1 = 1.0 / (1.0 - x * x);
                self.chain(x.atanh(), f1, 2.0 * x * f1 * f1)
            }
            /// Logarithm to a (possibly non-constant) base: `ln(x) / ln(base)`.
            #[inline]
            fn log(self, base: Self) -> Self {
                let v = self.re.log(base.re);
                nalgebra::ComplexField::ln(self)
                    .div_(nalgebra::ComplexField::ln(base))
                    .with_re(v)
            }
            #[inline]
            fn log2(self) -> Self {
                let f1 = 1.0 / (self.re * std::f64::consts::LN_2);
                self.chain(self.re.log2(), f1, -f1 / self.re)
            }
            #[inline]
            fn log10(self) -> Self {
                let f1 = 1.0 / (self.re * std::f64::consts::LN_10);
                self.chain(self.re.log10(), f1, -f1 / self.re)
            }
            #[inline]
            fn ln(self) -> Self {
                let f1 = 1.0 / self.re;
                self.chain(self.re.ln(), f1, -f1 * f1)
            }
            #[inline]
            fn ln_1p(self) -> Self {
                let f1 = 1.0 / (1.0 + self.re);
                self.chain(self.re.ln_1p(), f1, -f1 * f1)
            }
            #[inline]
            fn sqrt(self) -> Self {
                let f0 = self.re.sqrt();
                let f1 = 0.5 / f0;
                self.chain(f0, f1, -0.5 * f1 / self.re)
            }
            #[inline]
            fn exp(self) -> Self {
                let f = self.re.exp();
                self.chain(f, f, f)
            }
            #[inline]
            fn exp2(self) -> Self {
                let f0 = self.re.exp2();
                let f1 = f0 * std::f64::consts::LN_2;
                self.chain(f0, f1, f1 * std::f64::consts::LN_2)
            }
            #[inline]
            fn exp_m1(self) -> Self {
                let e = self.re.exp();
                self.chain(self.re.exp_m1(), e, e)
            }
            /// `x^n`; `n = 0, 1, 2` are exact special cases (`1`, `x`, `x·x`) so that `x = 0`
            /// never produces `0 · ∞`.
            #[inline]
            fn powi(self, n: i32) -> Self {
                match n {
                    0 => Self::from_re(1.0),
                    1 => self,
                    2 => self.mul_(self).with_re(self.re.powi(2)),
                    _ => {
                        let x = self.re;
                        let p2 = x.powi(n - 2);
                        let nf = n as f64;
                        self.chain(x.powi(n), nf * p2 * x, nf * (nf - 1.0) * p2)
                    }
                }
            }
            /// `x^n` with a possibly non-constant exponent `n`. Derivatives with respect to
            /// the exponent (`x^n ln x`, …) are only formed for `x > 0`, elsewhere they are
            /// undefined and taken as zero (so a constant exponent works for any `x`).
            #[inline]
            fn powf(self, n: Self) -> Self {
                let (x, e) = (self.re, n.re);
                let f0 = x.powf(e);
                let c1 = e;
                let c2 = e * (e - 1.0);
                let fx = if c1 == 0.0 { 0.0 } else { c1 * x.powf(e - 1.0) };
                let fxx = if c2 == 0.0 { 0.0 } else { c2 * x.powf(e - 2.0) };
                let (fy, fxy, fyy) = if x > 0.0 {
                    let l = x.ln();
                    (f0 * l, x.powf(e - 1.0) * (1.0 + e * l), f0 * l * l)
                } else {
                    (0.0, 0.0, 0.0)
                };
                self.chain2(n, f0, fx, fy, fxx, fxy, fyy)
            }
            #[inline]
            fn powc(self, n: Self) -> Self {
                nalgebra::ComplexField::powf(self, n)
            }
            #[inline]
            fn cbrt(self) -> Self {
                let f0 = self.re.cbrt();
                let f1 = f0 / (3.0 * self.re);
                self.chain(f0, f1, -2.0 * f1 / (3.0 * self.re))
            }
            #[inline]
            fn is_finite(&self) -> bool {
                self.re.is_finite()
            }
            #[inline]
            fn try_sqrt(self) -> Option<Self> {
                if self.re >= 0.0 {
                    Some(nalgebra::ComplexField::sqrt(self))
                } else {
                    None
                }
            }
        }

        impl<$($g)*> nalgebra::RealField for $t {
            #[inline]
            fn is_sign_positive(&self) -> bool {
                self.re.is_sign_positive()
            }
            #[inline]
            fn is_sign_negative(&self) -> bool {
                self.re.is_sign_negative()
            }
            #[inline]
            fn copysign(self, sign: Self) -> Self {
                let a = Signed::abs(&self);
                if sign.re.is_sign_positive() {
                    a
                } else {
                    a.neg_()
                }
            }
            /// Selects by real part (the derivatives of the other argument are dropped).
            #[inline]
            fn max(self, other: Self) -> Self {
                if other.re > self.re {
                    other
                } else {
                    self
                }
            }
            /// Selects by real part (the derivatives of the other argument are dropped).
            #[inline]
            fn min(self, other: Self) -> Self {
                if other.re < self.re {
                    other
                } else {
                    self
                }
            }
            #[inline]
            fn clamp(self, min: Self, max: Self) -> Self {
                if self.re < min.re {
                    min
                } else if self.re > max.re {
                    max
                } else {
                    self
                }
            }
            /// `atan2(self = y, other = x)`, exact first and second partials
            /// (`∂y = x/r²`, `∂x = -y/r²`, …), value by `f64::atan2`.
            #[inline]
            fn atan2(self, other: Self) -> Self {
                let (y, x) = (self.re, other.re);
                let r2 = x * x + y * y;
                let i2 = 1.0 / r2;
                let i4 = i2 * i2;
                let fy = x * i2;
                let fx = -y * i2;
                let fyy = -2.0 * x * y * i4;
                let fxx = 2.0 * x * y * i4;
                let fxy = (y * y - x * x) * i4;
                // chain2's first argument is `self` (= y)
                self.chain2(other, y.atan2(x), fy, fx, fyy, fxy, fxx)
            }
            #[inline]
            fn min_value() -> Option<Self> {
                Some(Self::from_re(f64::MIN))
            }
            #[inline]
            fn max_value() -> Option<Self> {
                Some(Self::from_re(f64::MAX))
            }
            #[inline]
            fn pi() -> Self {
                Self::from_re(std::f64::consts::PI)
            }
            #[inline]
            fn two_pi() -> Self {
                Self::from_re(std::f64::consts::TAU)
            }
            #[inline]
            fn frac_pi_2() -> Self {
                Self::from_re(std::f64::consts::FRAC_PI_2)
            }
            #[inline]
            fn frac_pi_3() -> Self {
                Self::from_re(std::f64::consts::FRAC_PI_3)
            }
            #[inline]
            fn frac_pi_4() -> Self {
                Self::from_re(std::f64::consts::FRAC_PI_4)
            }
            #[inline]
            fn frac_pi_6() -> Self {
                Self::from_re(std::f64::consts::FRAC_PI_6)
            }
            #[inline]
            fn frac_pi_8() -> Self {
                Self::from_re(std::f64::consts::FRAC_PI_8)
            }
            #[inline]
            fn frac_1_pi() -> Self {
                Self::from_re(std::f64::consts::FRAC_1_PI)
            }
            #[inline]
            fn frac_2_pi() -> Self {
                Self::from_re(std::f64::consts::FRAC_2_PI)
            }
            #[inline]
            fn frac_2_sqrt_pi() -> Self {
                Self::from_re(std::f64::consts::FRAC_2_SQRT_PI)
            }
            #[inline]
            fn e() -> Self {
                Self::from_re(std::f64::consts::E)
            }
            #[inline]
            fn log2_e() -> Self {
                Self::from_re(std::f64::consts::LOG2_E)
            }
            #[inline]
            fn log10_e() -> Self {
                Self::from_re(std::f64::consts::LOG10_E)
            }
            #[inline]
            fn ln_2() -> Self {
                Self::from_re(std::f64::consts::LN_2)
            }
            #[inline]
            fn ln_10() -> Self {
                Self::from_re(std::f64::consts::LN_10)
            }
        }
    };
}
pub(crate) use impl_forward_ad;

impl_forward_ad!([const N: usize], FDual<N>);
impl_forward_ad!([const M: usize, const N: usize], FHyperDual<M, N>);

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{ComplexField, RealField};

    fn assert_scalar<T: Scalar + Send + Sync + Default + fmt::Display>() {}

    #[test]
    fn implements_scalar_and_marker_traits() {
        assert_scalar::<FDual<3>>();
        assert_scalar::<FHyperDual<2, 3>>();
        assert_eq!(std::mem::size_of::<FDual<8>>(), 9 * 8);
        assert_eq!(std::mem::size_of::<FHyperDual<4, 4>>(), 25 * 8);
    }

    #[test]
    fn piecewise_constant_functions_have_zero_derivative() {
        let x = FHyperDual::<1, 1>::from_re(2.7).derivative1(0).derivative2(0);
        for y in [x.floor(), x.ceil(), x.round(), x.trunc(), ComplexField::signum(x)] {
            assert!(y.is_constant());
        }
        let f = x.fract();
        assert!((f.re - 0.7).abs() < 1e-12 && f.eps1[0] == 1.0);
        let r = x % FHyperDual::from_re(1.0);
        assert!((r.re - 0.7).abs() < 1e-12 && r.eps1[0] == 1.0);
    }

    #[test]
    fn comparisons_use_the_real_part() {
        let a = FDual::<2>::new(1.0, [5.0, 0.0]);
        let b = FDual::<2>::new(1.0, [0.0, -3.0]);
        assert_eq!(a, b);
        assert!(FDual::<2>::from_re(0.5) < a);
        assert_eq!(RealField::max(a, FDual::from_re(3.0)).re, 3.0);
    }
}
