//! Clock offset between the crutch logger and the marker/plate clock, and resampling of the raw
//! channels onto marker time.

use gaitlab_mocap::signal::resample_cubic;
use gaitlab_table::Table;
use serde::{Deserialize, Serialize};

use crate::CrutchError;

/// Settings of [`estimate_clock_offset`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ClockConfig {
    /// Offsets searched: `|offset| <= max_offset_s`. Default 10 s.
    pub max_offset_s: f64,
    /// Refuse when the best correlation (RMS over channels of the normalised
    /// cross-correlation, see [`estimate_clock_offset`]) is below this. Default 0.5.
    pub min_correlation: f64,
    /// A lag is only scored when the two signals overlap on at least this fraction of the
    /// shorter one. Default 0.3.
    pub min_overlap_fraction: f64,
}

impl Default for ClockConfig {
    fn default() -> Self {
        ClockConfig {
            max_offset_s: 10.0,
            min_correlation: 0.5,
            min_overlap_fraction: 0.3,
        }
    }
}

/// Result of [`estimate_clock_offset`]; `t_marker = t_logger + offset_s`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ClockOffset {
    pub offset_s: f64,
    /// RMS over channels of the normalised cross-correlation at the integer-lag peak.
    pub correlation: f64,
    /// Grid step of the correlation (s): the reference sample interval.
    pub step_s: f64,
    /// Sub-sample correction of the parabolic peak interpolation, in steps (|δ| ≤ 0.5).
    pub subsample_shift: f64,
    /// Samples in the overlap at the peak.
    pub n_overlap: usize,
}

/// Linear interpolation over the finite samples of `(t, y)` (NaN cells are bridged), NaN
/// outside `[first finite, last finite]`.
pub(crate) fn interp_bridged(t: &[f64], y: &[f64], at: &[f64]) -> Vec<f64> {
    let (ts, ys): (Vec<f64>, Vec<f64>) = t
        .iter()
        .zip(y)
        .filter(|(a, b)| a.is_finite() && b.is_finite())
        .map(|(a, b)| (*a, *b))
        .unzip();
    at.iter()
        .map(|&x| {
            if ts.is_empty() || !(x >= ts[0] && x <= ts[ts.len() - 1]) {
                return f64::NAN;
            }
            let j = ts.partition_point(|&v| v <= x).clamp(1, ts.len().max(2) - 1);
            if ts.len() == 1 {
                return ys[0];
            }
            let (t0, t1) = (ts[j - 1], ts[j]);
            let w = if t1 > t0 { (x - t0) / (t1 - t0) } else { 0.0 };
            ys[j - 1] + w * (ys[j] - ys[j - 1])
        })
        .collect()
}

/// Mean and sum of squared deviations of the finite samples.
fn moments(x: &[f64]) -> (f64, f64) {
    let (mut n, mut sx) = (0usize, 0.0);
    for &a in x.iter().filter(|a| a.is_finite()) {
        n += 1;
        sx += a;
    }
    if n == 0 {
        return (0.0, 0.0);
    }
    let m = sx / n as f64;
    (m, x.iter().filter(|a| a.is_finite()).map(|a| (a - m).powi(2)).sum())
}

/// Normalised cross-correlation at one lag: the covariance over the overlap `x`/`y` (samples
/// finite in both) of the deviations from each *whole* signal's mean, over the whole signals'
/// spreads. Unlike Pearson's r over the overlap, a lag that overlaps only part of the signals
/// scores only that part's share, so a repetitive loading pattern (calibration holds) does
/// not correlate as well one repetition off as at the true lag.
fn xcorr(x: &[f64], (xm, xss): (f64, f64), y: &[f64], (ym, yss): (f64, f64)) -> (f64, usize) {
    let (mut n, mut sxy) = (0usize, 0.0);
    for (&a, &b) in x.iter().zip(y) {
        if a.is_finite() && b.is_finite() {
            n += 1;
            sxy += (a - xm) * (b - ym);
        }
    }
    if !(xss > 1e-300 && yss > 1e-300) {
        return (0.0, n);
    }
    (sxy / (xss * yss).sqrt(), n)
}

/// Estimate the logger clock offset by cross-correlation.
///
/// `reference` (e.g. the plate force magnitude) is sampled uniformly at `ref_rate_hz` from
/// `ref_start_s` (marker clock). `channels` (raw load-cell channels, or one calibrated force
/// magnitude) are sampled at `logger_time_s` (logger clock, any rate, NaN cells bridged
/// linearly); they are interpolated onto a grid of the reference step on the logger clock.
/// For every integer lag the score is the mean over channels of r², r the normalised
/// cross-correlation of the channel and the reference (deviations from each whole signal's
/// mean, over the whole signals' spreads; so the unknown sign and scale of each raw channel do
/// not matter, and a lag that overlaps only part of the signals is not favoured). The peak is refined to sub-sample by fitting a
/// parabola through it and its two neighbours. Errors when the best correlation is below
/// `cfg.min_correlation`, when the peak lies on the edge of the search range, or when no lag
/// overlaps enough.
pub fn estimate_clock_offset(
    ref_start_s: f64,
    ref_rate_hz: f64,
    reference: &[f64],
    logger_time_s: &[f64],
    channels: &[&[f64]],
    cfg: &ClockConfig,
) -> Result<ClockOffset, CrutchError> {
    if !(ref_rate_hz > 0.0) || reference.len() < 10 {
        return Err(CrutchError::Clock(format!(
            "clock offset: reference needs a positive rate and ≥ 10 samples (rate {ref_rate_hz} Hz, {} samples)",
            reference.len()
        )));
    }
    if channels.is_empty() || channels.iter().any(|c| c.len() != logger_time_s.len()) {
        return Err(CrutchError::Clock(
            "clock offset: channels missing or not as long as the logger time column".into(),
        ));
    }
    let tl: Vec<f64> = logger_time_s.iter().copied().filter(|t| t.is_finite()).collect();
    if tl.len() < 10 {
        return Err(CrutchError::Clock(format!(
            "clock offset: only {} finite logger times",
            tl.len()
        )));
    }
    let dt = 1.0 / ref_rate_hz;
    let (l0, l1) = (tl[0], tl[tl.len() - 1]);
    let nu = ((l1 - l0) / dt).floor() as usize + 1;
    let grid: Vec<f64> = (0..nu).map(|i| l0 + i as f64 * dt).collect();
    let chans: Vec<Vec<f64>> = channels
        .iter()
        .map(|c| interp_bridged(logger_time_s, c, &grid))
        .collect();
    let nr = reference.len();
    let chan_moments: Vec<(f64, f64)> = chans.iter().map(|c| moments(c)).collect();
    let ref_moments = moments(reference);
    let base = ref_start_s - l0;
    let kmin = ((-cfg.max_offset_s - base) / dt).ceil() as i64;
    let kmax = ((cfg.max_offset_s - base) / dt).floor() as i64;
    let min_overlap = ((cfg.min_overlap_fraction * nu.min(nr) as f64) as usize).max(10);
    let mut scores: Vec<(i64, f64, f64, usize)> = Vec::new(); // lag, score, mean signed r, overlap
    for k in kmin..=kmax {
        // grid sample i pairs with reference sample j = i - k  (t_marker = u_i + base + k dt
        // maps to reference index (u_i + offset - ref_start)/dt = i + k... see below)
        // offset θ = base + k dt: logger grid time u_i = l0 + i dt sits at marker time
        // l0 + i dt + θ = ref_start + (i + k) dt, i.e. reference index i + k.
        let i0 = (-k).max(0) as usize;
        let i1 = (nu as i64).min(nr as i64 - k).max(0) as usize;
        if i1 <= i0 || i1 - i0 < min_overlap {
            continue;
        }
        let y = &reference[(i0 as i64 + k) as usize..(i1 as i64 + k) as usize];
        let mut s = 0.0;
        let mut n_ov = 0;
        for (c, cm) in chans.iter().zip(&chan_moments) {
            let (r, n) = xcorr(&c[i0..i1], *cm, y, ref_moments);
            s += r * r;
            n_ov = n_ov.max(n);
        }
        if n_ov < min_overlap {
            continue;
        }
        scores.push((k, s / chans.len() as f64, 0.0, n_ov));
    }
    if scores.is_empty() {
        return Err(CrutchError::Clock(format!(
            "clock offset: the logger ({:.2}–{:.2} s) and the reference ({:.2}–{:.2} s) never overlap by ≥ {min_overlap} samples within ±{} s",
            l0,
            l1,
            ref_start_s,
            ref_start_s + (nr - 1) as f64 * dt,
            cfg.max_offset_s
        )));
    }
    let (ib, best) = scores
        .iter()
        .enumerate()
        .max_by(|a, b| a.1 .1.total_cmp(&b.1 .1))
        .map(|(i, s)| (i, *s))
        .unwrap();
    let corr = best.1.sqrt();
    if !(corr >= cfg.min_correlation) {
        return Err(CrutchError::Clock(format!(
            "clock offset: best correlation {corr:.3} (at offset {:.3} s) is below {}; the load-cell and reference signals do not match (wrong channels, no common loading, or offset beyond ±{} s)",
            base + best.0 as f64 * dt,
            cfg.min_correlation,
            cfg.max_offset_s
        )));
    }
    let neighbour = |d: i64| scores.iter().find(|s| s.0 == best.0 + d).map(|s| s.1);
    let (Some(cm), Some(cp)) = (neighbour(-1), neighbour(1)) else {
        return Err(CrutchError::Clock(format!(
            "clock offset: correlation peak at the edge of the search range (offset {:.3} s); increase max_offset_s (now {} s)",
            base + best.0 as f64 * dt,
            cfg.max_offset_s
        )));
    };
    let _ = ib;
    let den = cm - 2.0 * best.1 + cp;
    let delta = if den < 0.0 {
        (0.5 * (cm - cp) / den).clamp(-0.5, 0.5)
    } else {
        0.0
    };
    Ok(ClockOffset {
        offset_s: base + (best.0 as f64 + delta) * dt,
        correlation: corr,
        step_s: dt,
        subsample_shift: delta,
        n_overlap: best.3,
    })
}

/// Raw channels of a load-cell table (`time_s` on the logger clock) resampled onto marker
/// times `t_dst` with `t_marker = t_logger + offset_s`: blank-cell gaps of at most
/// `max_gap_fill` logger samples are first filled (cubic, `gaitlab_mocap::signal::fill_gaps_cubic`),
/// then not-a-knot cubic per run of finite samples (NaN in longer gaps and outside the
/// recording). Non-finite or non-increasing logger times are refused with the row number.
pub fn resample_channels(
    table: &Table,
    labels: &[String],
    offset_s: f64,
    t_dst: &[f64],
    max_gap_fill: usize,
) -> Result<Vec<Vec<f64>>, CrutchError> {
    let t = table
        .require("time_s")
        .map_err(|e| CrutchError::Input(format!("load-cell table: {e}")))?;
    let ts: Vec<f64> = t.iter().map(|x| x + offset_s).collect();
    labels
        .iter()
        .map(|l| {
            let y = table.get(l).ok_or_else(|| {
                CrutchError::Input(format!(
                    "load-cell table has no channel '{l}' (has: {})",
                    table.names().join(", ")
                ))
            })?;
            let mut y = y.to_vec();
            if max_gap_fill > 0 {
                gaitlab_mocap::signal::gaps::fill_gaps_cubic(&mut y, max_gap_fill);
            }
            resample_cubic(&ts, &y, t_dst).map_err(|e| CrutchError::Input(format!("load-cell channel '{l}': {e}")))
        })
        .collect()
}
