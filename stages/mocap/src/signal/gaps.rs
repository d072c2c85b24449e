//! Marker gaps: runs of NaN in a uniformly sampled column.

/// A run of NaN samples `start..start + len`. `at_start`/`at_end` mark gaps touching the first
/// or last sample (edge gaps: nothing to interpolate from on one side).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Gap {
    pub start: usize,
    pub len: usize,
    pub at_start: bool,
    pub at_end: bool,
}

impl Gap {
    /// Neither at the start nor at the end of the column.
    pub fn is_interior(&self) -> bool {
        !self.at_start && !self.at_end
    }
}

/// What [`fill_gaps_cubic`] did.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct GapReport {
    /// Interior gaps of at most `max_len` samples, now interpolated.
    pub filled: Vec<Gap>,
    /// Gaps left NaN: edge gaps and interior gaps longer than `max_len`.
    pub unfilled: Vec<Gap>,
}

impl GapReport {
    /// Samples that were interpolated.
    pub fn n_filled(&self) -> usize {
        self.filled.iter().map(|g| g.len).sum()
    }
    /// Samples still NaN.
    pub fn n_unfilled(&self) -> usize {
        self.unfilled.iter().map(|g| g.len).sum()
    }
}

/// All runs of NaN in `col`, in order, edge gaps included (and flagged).
pub fn find_gaps(col: &[f64]) -> Vec<Gap> {
    let n = col.len();
    let mut gaps = Vec::new();
    let mut i = 0;
    while i < n {
        if !col[i].is_nan() {
            i += 1;
            continue;
        }
        let start = i;
        while i < n && col[i].is_nan() {
            i += 1;
        }
        gaps.push(Gap {
            start,
            len: i - start,
            at_start: start == 0,
            at_end: i == n,
        });
    }
    gaps
}

/// Fill interior gaps of at most `max_len` samples in place, by the cubic through the two
/// valid samples on each side of the gap (Lagrange interpolation on the sample index: exact
/// for cubic polynomials and local: a gap sees only its 4 neighbours). Where one
/// side has only one valid sample before the next gap or the edge, the polynomial through the
/// 3 available samples is used (2 samples: linear). Neighbours are always original samples,
/// never values filled just before. Edge gaps and longer gaps stay NaN and are listed.
pub fn fill_gaps_cubic(col: &mut [f64], max_len: usize) -> GapReport {
    let n = col.len();
    let valid = |i: usize, c: &[f64]| i < n && !c[i].is_nan();
    let orig = col.to_vec();
    let mut report = GapReport::default();
    for g in find_gaps(&orig) {
        if !g.is_interior() || g.len > max_len {
            report.unfilled.push(g);
            continue;
        }
        let (before, after) = (g.start - 1, g.start + g.len);
        let mut xs = Vec::with_capacity(4);
        if before >= 1 && valid(before - 1, &orig) {
            xs.push(before - 1);
        }
        xs.push(before);
        xs.push(after);
        if valid(after + 1, &orig) {
            xs.push(after + 1);
        }
        for (k, v) in col[g.start..after].iter_mut().enumerate() {
            let x = (g.start + k) as f64;
            *v = xs
                .iter()
                .map(|&i| {
                    let w: f64 = xs
                        .iter()
                        .filter(|&&j| j != i)
                        .map(|&j| (x - j as f64) / (i as f64 - j as f64))
                        .product();
                    w * orig[i]
                })
                .sum();
        }
        report.filled.push(g);
    }
    report
}
