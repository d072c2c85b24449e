//! Butterworth low-pass design and zero-phase filtering.
//!
//! Design: the analog prototype poles `p_k = -sin θ_k + j cos θ_k`, `θ_k = (2k+1)π/(2N)`, are
//! grouped in conjugate pairs; each pair `1/(s² + 2 sin θ_k s + 1)` (and, for odd `N`, the real
//! pole `1/(s+1)`) is mapped by the bilinear transform with pre-warping,
//! `s = (1/K)(1 - z⁻¹)/(1 + z⁻¹)`, `K = tan(π fc/fs)`, into one second-order (first-order)
//! section with unit DC gain. The digital response is therefore exactly
//! `|H(e^{jω})|² = 1 / (1 + (tan(ω/2)/K)^{2N})`.
//!
//! Sections are [`biquad::Coefficients`] and run as [`biquad::DirectForm2Transposed`].

use biquad::{Biquad, Coefficients, DirectForm2Transposed};

use super::SignalError;

/// A Butterworth low-pass filter as cascaded sections (`a0 = 1`; a first-order section has
/// `b2 = a2 = 0`).
#[derive(Clone, Debug)]
pub struct Butterworth {
    pub order: usize,
    pub cutoff_hz: f64,
    pub rate_hz: f64,
    pub sections: Vec<Coefficients<f64>>,
}

impl Butterworth {
    /// Design a low-pass of `order` (1..=8) with −3 dB at `cutoff_hz` for samples at `rate_hz`.
    /// Errors when the order is out of range, the rate is not positive, or the cutoff is not in
    /// `(0, rate_hz/2)`.
    pub fn lowpass(order: usize, cutoff_hz: f64, rate_hz: f64) -> Result<Self, SignalError> {
        let bad = |name, value: f64, reason: String| Err(SignalError::InvalidParameter { name, value, reason });
        if !(1..=8).contains(&order) {
            return bad("order", order as f64, "must be between 1 and 8".into());
        }
        if !(rate_hz.is_finite() && rate_hz > 0.0) {
            return bad("rate_hz", rate_hz, "must be a positive finite sampling rate".into());
        }
        if !(cutoff_hz.is_finite() && cutoff_hz > 0.0) {
            return bad("cutoff_hz", cutoff_hz, "must be positive".into());
        }
        if cutoff_hz >= rate_hz / 2.0 {
            return bad(
                "cutoff_hz",
                cutoff_hz,
                format!("must be below the Nyquist frequency {} Hz", rate_hz / 2.0),
            );
        }
        let k = (std::f64::consts::PI * cutoff_hz / rate_hz).tan();
        let k2 = k * k;
        let mut sections = Vec::with_capacity(order.div_ceil(2));
        for i in 0..order / 2 {
            let theta = (2 * i + 1) as f64 * std::f64::consts::PI / (2 * order) as f64;
            let a = 2.0 * theta.sin();
            let a0 = 1.0 + a * k + k2;
            let (a1, a2) = (2.0 * (k2 - 1.0) / a0, (1.0 - a * k + k2) / a0);
            // b = K²/a0 · (1, 2, 1), taken as (1 + a1 + a2)/4 · (1, 2, 1): equal in exact
            // arithmetic, and the section's DC gain is then 1 to the last bit even for
            // fc << fs, where 1 + a1 + a2 cancels.
            let g = (1.0 + a1 + a2) / 4.0;
            sections.push(Coefficients {
                b0: g,
                b1: 2.0 * g,
                b2: g,
                a1,
                a2,
            });
        }
        if order % 2 == 1 {
            let a1 = (k - 1.0) / (1.0 + k);
            let g = (1.0 + a1) / 2.0; // = K/(1+K)
            sections.push(Coefficients {
                b0: g,
                b1: g,
                b2: 0.0,
                a1,
                a2: 0.0,
            });
        }
        Ok(Butterworth {
            order,
            cutoff_hz,
            rate_hz,
            sections,
        })
    }

    /// Complex frequency response `(re, im)` of the designed sections at `freq_hz`.
    pub fn response(&self, freq_hz: f64) -> (f64, f64) {
        let w = 2.0 * std::f64::consts::PI * freq_hz / self.rate_hz;
        let (c1, s1, c2, s2) = (w.cos(), -w.sin(), (2.0 * w).cos(), -(2.0 * w).sin()); // z^-1, z^-2
        let mut h = (1.0, 0.0);
        for c in &self.sections {
            let num = (c.b0 + c.b1 * c1 + c.b2 * c2, c.b1 * s1 + c.b2 * s2);
            let den = (1.0 + c.a1 * c1 + c.a2 * c2, c.a1 * s1 + c.a2 * s2);
            let d = den.0 * den.0 + den.1 * den.1;
            let q = ((num.0 * den.0 + num.1 * den.1) / d, (num.1 * den.0 - num.0 * den.1) / d);
            h = (h.0 * q.0 - h.1 * q.1, h.0 * q.1 + h.1 * q.0);
        }
        h
    }

    /// `|H(e^{jω})|` of the designed sections at `freq_hz`.
    pub fn magnitude(&self, freq_hz: f64) -> f64 {
        let (re, im) = self.response(freq_hz);
        re.hypot(im)
    }

    /// The analytic magnitude of the bilinear Butterworth design,
    /// `1/sqrt(1 + (tan(πf/fs)/tan(πfc/fs))^{2N})`.
    pub fn analytic_magnitude(&self, freq_hz: f64) -> f64 {
        let pi = std::f64::consts::PI;
        let r = (pi * freq_hz / self.rate_hz).tan() / (pi * self.cutoff_hz / self.rate_hz).tan();
        1.0 / (1.0 + r.powi(2 * self.order as i32)).sqrt()
    }

    /// Samples of odd-reflection padding on each side in [`filtfilt`]: `3 (order + 1)`,
    /// scipy's `sosfiltfilt` default (`3 · ntaps`). A run must be longer than this to be filtered.
    pub fn padlen(&self) -> usize {
        3 * (self.order + 1)
    }

    /// Causal filtering of `x` starting in the steady state of `x[0]` (no start-up transient for
    /// a signal that starts flat). Non-finite samples propagate; use [`filtfilt`] for gappy data.
    pub fn filter(&self, x: &[f64]) -> Vec<f64> {
        let mut stages = self.stages(x.first().copied().unwrap_or(0.0));
        x.iter()
            .map(|&v| stages.iter_mut().fold(v, |acc, s| s.run(acc)))
            .collect()
    }

    /// The sections as filters in the steady state for a constant input `x0`
    /// (scipy's `sosfilt_zi(sos) * x0`).
    fn stages(&self, x0: f64) -> Vec<DirectForm2Transposed<f64>> {
        let mut level = x0;
        self.sections
            .iter()
            .map(|c| {
                let g = (c.b0 + c.b1 + c.b2) / (1.0 + c.a1 + c.a2);
                let mut f = DirectForm2Transposed::<f64>::new(*c);
                f.s2 = (c.b2 - c.a2 * g) * level;
                f.s1 = (c.b1 - c.a1 * g) * level + f.s2;
                level *= g;
                f
            })
            .collect()
    }

    /// Forward–backward filtering of one finite run longer than `padlen()`.
    fn filtfilt_run(&self, x: &[f64]) -> Vec<f64> {
        let (n, p) = (x.len(), self.padlen());
        let mut ext = Vec::with_capacity(n + 2 * p);
        ext.extend((1..=p).rev().map(|i| 2.0 * x[0] - x[i]));
        ext.extend_from_slice(x);
        ext.extend((1..=p).map(|i| 2.0 * x[n - 1] - x[n - 1 - i]));
        let mut y = self.filter(&ext);
        y.reverse();
        let mut y = self.filter(&y);
        y.reverse();
        y[p..p + n].to_vec()
    }
}

/// A run of samples `start..start + len`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Run {
    pub start: usize,
    pub len: usize,
}

/// What [`filtfilt_report`] did besides filtering.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct FiltFiltReport {
    /// Number of finite runs that were filtered.
    pub filtered: usize,
    /// Finite runs of at most `padlen()` samples, copied through unfiltered.
    pub unfiltered: Vec<Run>,
}

/// Zero-phase low-pass of `x` (see [`filtfilt_report`]); the report is dropped.
pub fn filtfilt(x: &[f64], design: &Butterworth) -> Vec<f64> {
    filtfilt_report(x, design).0
}

/// Zero-phase (forward–backward) filtering, like scipy's `sosfiltfilt(padtype='odd')`:
/// each run of finite samples is extended by odd reflection (`2·x₀ − x[i]`, `padlen()` samples
/// each side), filtered forward from the steady state of its first sample, then backward from
/// the steady state of the last output. The magnitude response is `|H|²`, the phase zero, and a
/// constant run comes back unchanged.
///
/// Non-finite samples (gaps) stay as they are and split the signal: each finite run is
/// filtered on its own. Runs of at most `padlen()` samples are copied unfiltered and listed in
/// the report.
pub fn filtfilt_report(x: &[f64], design: &Butterworth) -> (Vec<f64>, FiltFiltReport) {
    let mut y = x.to_vec();
    let mut report = FiltFiltReport::default();
    let mut i = 0;
    while i < x.len() {
        if !x[i].is_finite() {
            i += 1;
            continue;
        }
        let start = i;
        while i < x.len() && x[i].is_finite() {
            i += 1;
        }
        let run = &x[start..i];
        if run.len() > design.padlen() {
            y[start..i].copy_from_slice(&design.filtfilt_run(run));
            report.filtered += 1;
        } else {
            report.unfiltered.push(Run { start, len: run.len() });
        }
    }
    (y, report)
}
