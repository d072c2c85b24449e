//! Scalar type used by every algorithm: `f64`, `num_dual::Dual64` or `num_dual::DualSVec64<N>`.

use nalgebra::RealField;
use num_dual::{Dual64, DualSVec64};

/// Real-like scalar all kinematics/dynamics routines are generic over.
///
/// Implemented for `f64`, [`Dual64`] (one directional derivative) and [`DualSVec64<N>`]
/// (N directional derivatives at once). All model constants are stored as `f64` and lifted with
/// [`Scalar::cst`]; branch decisions (spline segment search) use [`Scalar::re`].
pub trait Scalar: RealField + Copy {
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
    [const M: usize, const N: usize] num_dual::HyperDualSVec64<M, N>
);
