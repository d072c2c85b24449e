//! Signal processing for motion-capture channels.
//!
//! * [`butterworth`]: Butterworth low-pass design as second-order sections (bilinear transform
//!   with pre-warping) and zero-phase forward–backward filtering ([`filtfilt`]) with odd
//!   reflection padding and steady-state initial conditions (as scipy's `sosfiltfilt`).
//! * [`resample`]: linear and not-a-knot cubic-spline resampling onto another time base, NaN
//!   outside the source range (e.g. 80 Hz crutch data onto 100 Hz marker times).
//! * [`gaps`]: finding NaN runs in a column and filling short interior gaps by cubic
//!   interpolation through the two valid samples on each side.
//!
//! Functions never panic on bad input; parameter errors are [`SignalError`]s.

use std::fmt;

use crate::types::MarkerData;

pub mod butterworth;
pub mod gaps;
pub mod resample;

pub use butterworth::{filtfilt, filtfilt_report, Butterworth, FiltFiltReport, Run};
pub use gaps::{fill_gaps_cubic, find_gaps, Gap, GapReport};
pub use resample::{resample_cubic, resample_linear, shift_times};

/// Error of the signal functions: names the offending parameter.
#[derive(Clone, Debug, PartialEq)]
pub enum SignalError {
    /// A parameter is out of range, e.g. `cutoff_hz = 60 must be below the Nyquist frequency 50`.
    InvalidParameter {
        name: &'static str,
        value: f64,
        reason: String,
    },
    /// Two inputs that must have equal lengths do not.
    LengthMismatch {
        what: &'static str,
        expected: usize,
        got: usize,
    },
    /// A time base is not finite and strictly increasing at `index`.
    NotIncreasing { what: &'static str, index: usize },
}

impl fmt::Display for SignalError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            SignalError::InvalidParameter { name, value, reason } => write!(f, "{name} = {value}: {reason}"),
            SignalError::LengthMismatch { what, expected, got } => {
                write!(f, "{what} has {got} samples, expected {expected}")
            }
            SignalError::NotIncreasing { what, index } => {
                write!(f, "{what} is not finite and strictly increasing at index {index}")
            }
        }
    }
}

impl std::error::Error for SignalError {}

/// Zero-phase low-pass every marker coordinate ([`filtfilt`] per NaN-free run).
/// Returns the number of runs left unfiltered because they were too short.
/// Markers whose `xyz_m` does not hold `n_frames × labels` points are left untouched.
pub fn filter_markers(md: &mut MarkerData, design: &Butterworth) -> usize {
    if md.xyz_m.len() != md.n_frames * md.labels.len() {
        return 0;
    }
    let mut short = 0;
    for m in 0..md.labels.len() {
        for (k, col) in md.trajectory(m).iter().enumerate() {
            let (y, rep) = filtfilt_report(col, design);
            short += rep.unfiltered.len();
            for (f, v) in y.into_iter().enumerate() {
                md.xyz_m[f * md.labels.len() + m][k] = v;
            }
        }
    }
    short
}

/// Fill marker gaps of at most `max_len` frames ([`fill_gaps_cubic`]). A frame counts as
/// missing when any of its three coordinates is NaN (all three are then treated as missing).
/// Returns one report per marker label, in label order (none when `xyz_m` does not hold
/// `n_frames × labels` points; the data is then left untouched).
pub fn fill_marker_gaps(md: &mut MarkerData, max_len: usize) -> Vec<(String, GapReport)> {
    let nm = md.labels.len();
    if md.xyz_m.len() != md.n_frames * nm {
        return Vec::new();
    }
    let mut out = Vec::with_capacity(nm);
    for m in 0..nm {
        for f in 0..md.n_frames {
            let p = &mut md.xyz_m[f * nm + m];
            if p.iter().any(|v| v.is_nan()) {
                *p = [f64::NAN; 3];
            }
        }
        let mut report = GapReport::default();
        for (k, mut col) in md.trajectory(m).into_iter().enumerate() {
            let rep = fill_gaps_cubic(&mut col, max_len);
            if k == 0 {
                report = rep;
            }
            for (f, v) in col.into_iter().enumerate() {
                md.xyz_m[f * nm + m][k] = v;
            }
        }
        out.push((md.labels[m].clone(), report));
    }
    out
}
