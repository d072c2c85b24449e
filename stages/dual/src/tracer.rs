//! Second-order sparsity tracer: [`HessTracer`].
//!
//! A scalar that carries, besides its `f64` value, *which* inputs it depends on and *which*
//! pairs of inputs its second derivative may be nonzero for, derived from the operations
//! applied (a "local Hessian" tracer in the sense of operator-overloading sparsity detection),
//! never from derivative values. It mirrors [`crate::FHyperDual<64, 64>`]: inputs are seeded
//! into two windows of up to [`HessTracer::WIDTH`] inputs each ([`HessTracer::derivative1`],
//! [`HessTracer::derivative2`], like the hyper-dual's `eps1` / `eps2` directions), and the
//! result holds the first-order dependence on each window (`d1`, `d2`) and the block of pairs
//! `(a, b)` of the two windows with a possibly nonzero `∂²f / ∂x_a ∂x_b` (`h`, one bit row per
//! input of the first window). Rules (`D` = dependence, `H` = pairs; constants have neither):
//!
//! * `a ± b`, `-a`, `a · c` and `a / c` for an `f64` constant `c` (also `c = 0`), `mul_cst`,
//!   `fract`, `%`: `D = Da ∪ Db`, `H = Ha ∪ Hb` (linear);
//! * `a · b`: `H = Ha ∪ Hb ∪ Da × Db ∪ Db × Da`, so a constant factor adds nothing, `x · y`
//!   adds the pair `(x, y)` and `x · x` adds `(x, x)`;
//! * `a / b`: as `a · b` plus `Db × Db`;
//! * a nonlinear function of one argument (`sin`, `exp`, `sqrt`, `recip`, `powi(n ≥ 3)`, …):
//!   `H = Ha ∪ Da × Da`, whatever the value of its second derivative at the point (`sin''(0)
//!   = 0` is kept); of two arguments (`atan2`, `powf`): `H = Ha ∪ Hb ∪ (Da ∪ Db)²`;
//! * `floor`, `ceil`, `round`, `trunc`, `signum`: constants (zero derivative almost everywhere,
//!   as for the dual types);
//! * `abs`, `copysign`, `max`, `min`, `clamp` and every comparison follow the branch the value
//!   takes (`abs` is piecewise linear: `±a`).
//!
//! Values are computed with the same `f64` operations as `f64` code (the shared
//! implementation of the dual types), so a function evaluated with tracers takes the branches
//! it takes with `f64` at that point; the pattern is that of the branch taken there. It
//! over-approximates where values cancel (`x·y − y·x`, a factor that is zero for a given model)
//! and for `atan2`/`powf`'s mixed terms, and it cannot see structure a function hides by
//! going through `re()` and back (nor can the dual types: their derivatives are zero there).
//! Every entry the hyper-duals compute as nonzero at a point is in the traced pattern there.

// Index loops over fixed-size arrays are intended.
#![allow(clippy::needless_range_loop)]

use crate::fastdual::impl_forward_ad;
use crate::scalar::Scalar;
use num_traits::{FromPrimitive, Inv, Num, One, Signed, Zero};
use std::fmt;
use std::iter::{Product, Sum};
use std::ops::{Add, AddAssign, Div, DivAssign, Mul, MulAssign, Neg, Rem, RemAssign, Sub, SubAssign};

/// Value, first-order dependence on two windows of seeded inputs and the block of possibly
/// nonzero second-derivative pairs (module docs). `Copy`, no heap.
#[derive(Clone, Copy, Debug)]
pub struct HessTracer {
    /// Value (real part).
    pub re: f64,
    /// Bit `a`: depends on the `a`-th input of the first window.
    pub d1: u64,
    /// Bit `b`: depends on the `b`-th input of the second window.
    pub d2: u64,
    /// Bit `b` of `h[a]`: `∂²f / ∂x_a ∂x_b` may be nonzero (`a` of the first window, `b` of
    /// the second).
    pub h: [u64; 64],
}

/// `h[a] |= d2` for every bit `a` of `d1` (the pairs `d1 × d2`).
#[inline(always)]
fn cross(h: &mut [u64; 64], d1: u64, d2: u64) {
    if d2 == 0 {
        return;
    }
    let mut m = d1;
    while m != 0 {
        h[m.trailing_zeros() as usize] |= d2;
        m &= m - 1;
    }
}

impl HessTracer {
    /// Inputs per window.
    pub const WIDTH: usize = 64;

    /// Constant (no dependence).
    #[inline(always)]
    pub const fn from_re(re: f64) -> Self {
        HessTracer {
            re,
            d1: 0,
            d2: 0,
            h: [0; 64],
        }
    }

    /// Make this the `a`-th input of the first window (replacing the first-window seed, like
    /// `FHyperDual::derivative1`).
    #[inline]
    pub fn derivative1(mut self, a: usize) -> Self {
        assert!(a < Self::WIDTH, "window position {a} out of range");
        self.d1 = 1 << a;
        self
    }

    /// Make this the `b`-th input of the second window (like `FHyperDual::derivative2`).
    #[inline]
    pub fn derivative2(mut self, b: usize) -> Self {
        assert!(b < Self::WIDTH, "window position {b} out of range");
        self.d2 = 1 << b;
        self
    }

    /// Whether `∂² / ∂x_a ∂x_b` may be nonzero (`a` of the first window, `b` of the second).
    #[inline]
    pub fn hess(&self, a: usize, b: usize) -> bool {
        (self.h[a] >> b) & 1 == 1
    }

    /// `true` when the value depends on no seeded input.
    #[inline]
    pub fn is_constant(&self) -> bool {
        self.d1 == 0 && self.d2 == 0
    }

    /// A nonlinear function of `self` with value `f0`: `H ∪ D1 × D2`.
    #[inline(always)]
    fn chain(self, f0: f64, _f1: f64, _f2: f64) -> Self {
        let mut r = self.with_re(f0);
        cross(&mut r.h, self.d1, self.d2);
        r
    }

    /// A nonlinear function of `(self, y)` with value `f0`: all pairs of the union.
    #[allow(clippy::too_many_arguments)]
    #[inline(always)]
    fn chain2(self, y: Self, f0: f64, _fx: f64, _fy: f64, _fxx: f64, _fxy: f64, _fyy: f64) -> Self {
        let mut r = self.add_(y).with_re(f0);
        cross(&mut r.h, r.d1, r.d2);
        r
    }

    /// Union of the sets (the value is the caller's).
    #[inline(always)]
    fn union(self, o: Self, re: f64) -> Self {
        let mut h = self.h;
        for a in 0..64 {
            h[a] |= o.h[a];
        }
        HessTracer {
            re,
            d1: self.d1 | o.d1,
            d2: self.d2 | o.d2,
            h,
        }
    }

    #[inline(always)]
    fn add_(self, o: Self) -> Self {
        self.union(o, self.re + o.re)
    }

    #[inline(always)]
    fn sub_(self, o: Self) -> Self {
        self.union(o, self.re - o.re)
    }

    #[inline(always)]
    fn neg_(self) -> Self {
        self.with_re(-self.re)
    }

    #[inline(always)]
    fn mul_(self, o: Self) -> Self {
        let mut r = self.union(o, self.re * o.re);
        cross(&mut r.h, self.d1, o.d2);
        cross(&mut r.h, o.d1, self.d2);
        r
    }

    #[inline(always)]
    fn div_(self, o: Self) -> Self {
        let mut r = self.union(o, self.re / o.re);
        cross(&mut r.h, self.d1, o.d2);
        cross(&mut r.h, o.d1, self.d2);
        cross(&mut r.h, o.d1, o.d2);
        r
    }

    /// Times an `f64` constant: linear (also for `s = 0`: structure, not values).
    #[inline(always)]
    fn scale_f(self, s: f64) -> Self {
        self.with_re(self.re * s)
    }

    /// Divided by an `f64` constant (value by true division, like `f64` code).
    #[inline(always)]
    fn unscale_f(self, s: f64) -> Self {
        self.with_re(self.re / s)
    }

    #[inline(always)]
    fn with_re(mut self, re: f64) -> Self {
        self.re = re;
        self
    }
}

impl fmt::Display for HessTracer {
    fn fmt(&self, f: &mut fmt::Formatter) -> fmt::Result {
        write!(f, "{} (d1 {:#x}, d2 {:#x})", self.re, self.d1, self.d2)
    }
}

impl_forward_ad!([], HessTracer);

#[cfg(test)]
mod tests {
    use super::*;
    use crate::FHyperDual;
    use nalgebra::{ComplexField, RealField};

    /// `n` inputs, all in both windows.
    fn vars(v: &[f64]) -> Vec<HessTracer> {
        v.iter()
            .enumerate()
            .map(|(k, &x)| HessTracer::from_re(x).derivative1(k).derivative2(k))
            .collect()
    }

    /// The traced pairs `(a, b)`, `a ≤ b`.
    fn pairs(t: &HessTracer, n: usize) -> Vec<(usize, usize)> {
        let mut p = vec![];
        for a in 0..n {
            for b in a..n {
                assert_eq!(t.hess(a, b), t.hess(b, a), "symmetric");
                if t.hess(a, b) {
                    p.push((a, b));
                }
            }
        }
        p
    }

    #[test]
    fn product_rules() {
        let x = vars(&[0.5, 0.0, 2.0]);
        let c = HessTracer::from_re(3.0);
        assert!(pairs(&(x[0] * c), 3).is_empty());
        assert!(pairs(&(x[0] * 0.0 + x[1] * x[2].re), 3).is_empty());
        assert_eq!(pairs(&(x[0] * x[1]), 3), [(0, 1)]);
        assert_eq!(pairs(&(x[1] * x[1]), 3), [(1, 1)]);
        // x / y: (x, y) and (y, y); c / y: (y, y) only.
        assert_eq!(pairs(&(x[0] / x[2]), 3), [(0, 2), (2, 2)]);
        assert_eq!(pairs(&(1.0 / x[2]), 3), [(2, 2)]);
        // sin(x1) at x1 = 0 has sin'' = 0 there but is curved: kept.
        assert_eq!(pairs(&x[1].sin(), 3), [(1, 1)]);
        assert_eq!(pairs(&(x[1].exp() + x[0] * 2.0 - x[2]), 3), [(1, 1)]);
        // linear functions and piecewise-linear branches
        assert!(pairs(&(ComplexField::abs(x[0]) - x[2].max(x[1]) + x[0].fract()), 3).is_empty());
        assert!(x[0].floor().is_constant());
        assert_eq!(pairs(&x[0].atan2(x[2]), 3), [(0, 0), (0, 2), (2, 2)]);
        assert_eq!((x[0] * x[1]).d1, 0b011);
    }

    /// Two different windows: pairs across them only.
    #[test]
    fn two_windows() {
        let a = HessTracer::from_re(0.3).derivative1(5);
        let b = HessTracer::from_re(0.7).derivative2(2);
        let both = HessTracer::from_re(0.1).derivative1(1).derivative2(0);
        let r = a * b + both * both;
        assert!(r.hess(5, 2) && r.hess(1, 0));
        assert_eq!(r.h.iter().map(|w| w.count_ones()).sum::<u32>(), 2);
    }

    /// Values are those of `f64` code, and every nonzero hyper-dual second derivative is a
    /// traced pair.
    #[test]
    fn covers_the_hyper_dual_hessian() {
        fn f<T: crate::Scalar>(x: &[T]) -> T {
            let s = x[0].sin() * x[1] + x[2].powi(3) / (x[3] * x[3] + 1.0);
            let g = if s.re() > 0.0 { s.sqrt() } else { -s };
            g * x[4] + x[5].hypot(x[0]) - x[1] * 2.0 + x[3].atan2(x[4]).max(x[2])
        }
        let z = [0.3, -1.2, 0.8, 0.4, 1.1, -0.6];
        let t = f(&vars(&z));
        assert_eq!(t.re, f(&z));
        for a in 0..6 {
            for b in 0..6 {
                let h: Vec<FHyperDual<1, 1>> = z
                    .iter()
                    .enumerate()
                    .map(|(k, &v)| {
                        let mut d = FHyperDual::from_re(v);
                        if k == a {
                            d = d.derivative1(0);
                        }
                        if k == b {
                            d = d.derivative2(0);
                        }
                        d
                    })
                    .collect();
                let v = f(&h).eps1eps2[0][0];
                assert!(v == 0.0 || t.hess(a, b), "({a}, {b}): {v} not traced");
            }
        }
        assert!(t.hess(0, 0) && t.hess(1, 1) && !t.hess(1, 5));
    }
}
