//! The one scalar abstraction of gaitlab's differentiable code: [`Scalar`].
//!
//! Kinematics and dynamics (`gaitlab-body`) and the functions of an optimal-control problem
//! (`gaitlab-ocp`: dynamics, goals, path and endpoint functions) are written once, generically
//! over `T: Scalar`, and evaluated with `f64` for values and with dual numbers for exact
//! derivatives. Because both layers use this trait, a body function can be called directly with
//! whatever scalar the optimal-control layer evaluates with (no conversion, no copies).

use std::ops::{Add, AddAssign, Div, DivAssign, Mul, MulAssign, Sub, SubAssign};

use nalgebra::RealField;
use num_dual::{Dual64, DualSVec64, HyperDualSVec64};

/// Real-like scalar all differentiable routines are generic over.
///
/// Implemented for `f64`, the branch-free [`crate::FDual<N>`] / [`crate::FHyperDual<M, N>`]
/// (what `gaitlab-ocp` differentiates with), the sparsity tracer [`crate::HessTracer`] (what it
/// finds Hessian patterns with), and num-dual's [`Dual64`], [`DualSVec64<N>`] and
/// [`HyperDualSVec64<M, N>`] (references in tests and benchmarks).
///
/// * Elementary functions are [`nalgebra::ComplexField`] / [`RealField`] methods (`x.sin()`,
///   `x.powi(2)`, `x.sqrt()`, `x.recip()`).
/// * Constants are lifted with [`Scalar::cst`] or `T::from(c)`; arithmetic and compound
///   assignment with an `f64` on the right work directly (`x * 2.0`, `acc += 1.0`), and
///   [`Scalar::mul_cst`] is the explicit product with a constant.
/// * Branch decisions (spline segment search, clamping) use the value part [`Scalar::re`].
pub trait Scalar:
    RealField
    + Copy
    + Send
    + Sync
    + 'static
    + From<f64>
    + Add<f64, Output = Self>
    + Sub<f64, Output = Self>
    + Mul<f64, Output = Self>
    + Div<f64, Output = Self>
    + AddAssign<f64>
    + SubAssign<f64>
    + MulAssign<f64>
    + DivAssign<f64>
{
    /// Lift an `f64` constant (zero derivative part).
    fn cst(x: f64) -> Self;
    /// Real (value) part.
    fn re(&self) -> f64;
    /// `self * c` for an `f64` constant `c`: same result as `self * Self::cst(c)` (up to the
    /// sign of zero derivative parts), but dual types skip the multiplications by the
    /// constant's zero derivative parts.
    #[inline(always)]
    fn mul_cst(self, c: f64) -> Self {
        self * Self::cst(c)
    }
}

impl Scalar for f64 {
    #[inline(always)]
    fn cst(x: f64) -> Self {
        x
    }
    #[inline(always)]
    fn re(&self) -> f64 {
        *self
    }
    #[inline(always)]
    fn mul_cst(self, c: f64) -> Self {
        self * c
    }
}

/// num-dual's types: constants by `from_re`, products with constants by num-dual's own
/// scalar product.
macro_rules! num_dual_scalar {
    ($(#[$doc:meta])* [$($g:tt)*] $t:ty) => {
        $(#[$doc])*
        impl<$($g)*> Scalar for $t {
            #[inline(always)]
            fn cst(x: f64) -> Self {
                <$t>::from_re(x)
            }
            #[inline(always)]
            fn re(&self) -> f64 {
                self.re
            }
            #[inline(always)]
            fn mul_cst(self, c: f64) -> Self {
                self * c
            }
        }
    };
}

num_dual_scalar!([] Dual64);
num_dual_scalar!([const N: usize] DualSVec64<N>);
num_dual_scalar!(
    /// num-dual's second-order forward mode (`M × N` blocks of second derivatives per pass);
    /// the reference the faster [`crate::FHyperDual`] is tested against.
    [const M: usize, const N: usize] HyperDualSVec64<M, N>
);
