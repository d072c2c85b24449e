//! Variable references and bounds.

use crate::error::{OcpError, Result};

/// A reference to one decision variable of a phase.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Var {
    /// State `i`.
    State(usize),
    /// Control `i`.
    Control(usize),
    /// Static parameter `i`.
    Param(usize),
}

impl Var {
    /// Read this variable from a point's `(x, u, p)`.
    #[inline]
    pub fn get<D: Copy>(&self, x: &[D], u: &[D], p: &[D]) -> D {
        match *self {
            Var::State(i) => x[i],
            Var::Control(i) => u[i],
            Var::Param(i) => p[i],
        }
    }

    /// Check the index against the phase sizes.
    pub fn validate(&self, dims: &crate::problem::Dims) -> Result<()> {
        let (what, i, n) = match *self {
            Var::State(i) => ("state", i, dims.nx),
            Var::Control(i) => ("control", i, dims.nu),
            Var::Param(i) => ("parameter", i, dims.np),
        };
        crate::error::check_index(what, i, n)
    }
}

/// A closed interval `[lower, upper]`; infinite ends are allowed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Bounds {
    /// Lower bound (may be `-inf`).
    pub lower: f64,
    /// Upper bound (may be `+inf`).
    pub upper: f64,
}

impl Bounds {
    /// `[lower, upper]`; errors if `lower > upper` or either is NaN.
    pub fn new(lower: f64, upper: f64) -> Result<Self> {
        let b = Bounds { lower, upper };
        b.check("bounds")?;
        Ok(b)
    }
    /// `(-inf, inf)`.
    pub const fn free() -> Self {
        Bounds {
            lower: f64::NEG_INFINITY,
            upper: f64::INFINITY,
        }
    }
    /// `[v, v]`.
    pub const fn fixed(v: f64) -> Self {
        Bounds { lower: v, upper: v }
    }
    /// `[-a, a]`.
    pub fn symmetric(a: f64) -> Result<Self> {
        Self::new(-a, a)
    }
    /// Validate (`lower <= upper`, no NaN, not both ends at the same infinity).
    pub fn check(&self, what: &str) -> Result<()> {
        let bad = self.lower.is_nan()
            || self.upper.is_nan()
            || self.lower > self.upper
            || self.lower == f64::INFINITY
            || self.upper == f64::NEG_INFINITY;
        if bad {
            return Err(OcpError::InvalidBounds {
                what: what.to_string(),
                lower: self.lower,
                upper: self.upper,
            });
        }
        Ok(())
    }
    /// Intersection with another interval (errors if empty).
    pub fn intersect(&self, other: &Bounds, what: &str) -> Result<Bounds> {
        let b = Bounds {
            lower: self.lower.max(other.lower),
            upper: self.upper.min(other.upper),
        };
        b.check(what)?;
        Ok(b)
    }
    /// Clamp a value into the interval.
    pub fn clamp(&self, v: f64) -> f64 {
        v.max(self.lower).min(self.upper)
    }
    /// A default guess: 0 clamped into the interval.
    pub fn default_guess(&self) -> f64 {
        self.clamp(0.0)
    }
    /// Characteristic magnitude from the bounds: `max(|lower|, |upper|)` when both are finite
    /// and not both zero.
    pub fn magnitude(&self) -> Option<f64> {
        if self.lower.is_finite() && self.upper.is_finite() {
            let m = self.lower.abs().max(self.upper.abs());
            if m > 0.0 {
                return Some(m);
            }
        }
        None
    }
}

impl Default for Bounds {
    fn default() -> Self {
        Bounds::free()
    }
}
