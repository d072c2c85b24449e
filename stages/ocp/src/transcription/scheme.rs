//! The collocation-scheme abstraction: what distinguishes one direct-collocation method from
//! another, behind [`CollocationScheme`].
//!
//! A scheme decides
//! * where its collocation points lie inside each mesh interval ([`CollocationScheme::interior_points`]),
//! * how integrands are integrated over an interval ([`CollocationScheme::add_quadrature_weights`]),
//! * which defect constraints tie the states of an interval together ([`CollocationScheme::defect`]),
//! * and optionally which further constraint groups it needs ([`CollocationScheme::add_constraints`]).
//!
//! Everything else (variable layout, bounds, scaling, path and endpoint constraints, goals,
//! derivatives) is shared by all schemes (`assemble`). A new scheme is one new file implementing
//! this trait plus its [`super::Transcription`] variant.

use std::ops::RangeInclusive;
use std::sync::Arc;

use super::assemble::{Layout, NlpBlocks};
use super::blocks::Ctx;
use super::engine::ErasedBlock;
use crate::problem::functions::ErasedPoint;
use crate::problem::{Phase, PointInfo};

/// Everything a scheme needs to build the defect block of one mesh interval.
pub(crate) struct Interval<'a> {
    /// Sizes and time information shared by all blocks.
    pub ctx: &'a Ctx,
    /// The dynamics `x' = f(x, u, p)`.
    pub f: &'a Arc<dyn ErasedPoint>,
    /// The interval's collocation points, both mesh nodes included, in time order.
    pub points: &'a [PointInfo],
    /// Normalised length of the interval (`h = (tf − t0) · dtau`).
    pub dtau: f64,
    /// Scales of the block's local inputs (the points' `(x, u)`, then `p` and `tf`).
    pub scales: Vec<f64>,
    /// Scales of the states (defect rows are divided by them).
    pub xscale: &'a [f64],
}

/// The defect block of one interval and its number of (equality) rows.
pub(crate) struct Defect {
    pub block: Box<dyn ErasedBlock>,
    pub n_rows: usize,
}

/// A direct-collocation scheme (see the module docs).
pub(crate) trait CollocationScheme {
    /// Normalised times of the collocation points strictly inside the mesh interval `[a, b]`,
    /// increasing (none for schemes that collocate at the mesh nodes only).
    fn interior_points(&self, a: f64, b: f64) -> Vec<f64>;

    /// Add the quadrature weights of one interval of normalised length `dtau` to `w`, the
    /// weights of the interval's collocation points (both mesh nodes included).
    fn add_quadrature_weights(&self, dtau: f64, w: &mut [f64]);

    /// The defect constraints of one interval (all rows `= 0`).
    fn defect(&self, iv: Interval<'_>) -> Defect;

    /// Further constraint groups of the scheme, added after the defects (default: none).
    /// `intervals[k]` are the collocation-point indices of mesh interval `k`.
    fn add_constraints(
        &self,
        _phase: &Phase,
        _intervals: &[RangeInclusive<usize>],
        _layout: &Layout,
        _nlp: &mut NlpBlocks<'_>,
    ) {
    }
}
