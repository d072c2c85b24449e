//! Resampling a channel onto another time base.
//!
//! Both methods return NaN for destination times outside `[t_src[0], t_src[last]]` (no
//! extrapolation) and for non-finite destination times. To bring crutch data logged on its own
//! clock onto marker times, shift its times first: `t_on_marker_clock = t_crutch + offset_s`
//! ([`shift_times`]), then resample onto the marker `time_s`.

use super::SignalError;

/// `t + offset_s` for every time (a clock offset between two loggers).
pub fn shift_times(t: &[f64], offset_s: f64) -> Vec<f64> {
    t.iter().map(|v| v + offset_s).collect()
}

fn check_source(t_src: &[f64], y_src: &[f64]) -> Result<(), SignalError> {
    if y_src.len() != t_src.len() {
        return Err(SignalError::LengthMismatch {
            what: "y_src",
            expected: t_src.len(),
            got: y_src.len(),
        });
    }
    if let Some(i) = t_src.iter().position(|t| !t.is_finite()) {
        return Err(SignalError::NotIncreasing {
            what: "t_src",
            index: i,
        });
    }
    if let Some(i) = t_src.windows(2).position(|w| w[1] <= w[0]) {
        return Err(SignalError::NotIncreasing {
            what: "t_src",
            index: i + 1,
        });
    }
    Ok(())
}

/// Index `i` with `t[i] <= x <= t[i+1]`, or `None` outside `[t[0], t[last]]`.
fn interval(t: &[f64], x: f64) -> Option<usize> {
    let n = t.len();
    if n == 0 || !(x >= t[0] && x <= t[n - 1]) {
        return None;
    }
    if n == 1 {
        return Some(0);
    }
    Some(t.partition_point(|&v| v <= x).clamp(1, n - 1) - 1)
}

/// Linear interpolation of `(t_src, y_src)` at `t_dst`. `t_src` must be finite and strictly
/// increasing. A NaN source sample makes the intervals touching it NaN (a destination time
/// that hits a finite source sample exactly returns that sample).
pub fn resample_linear(t_src: &[f64], y_src: &[f64], t_dst: &[f64]) -> Result<Vec<f64>, SignalError> {
    check_source(t_src, y_src)?;
    Ok(t_dst
        .iter()
        .map(|&x| match interval(t_src, x) {
            None => f64::NAN,
            Some(i) if x == t_src[i] => y_src[i],
            Some(i) if x == t_src[i + 1] => y_src[i + 1],
            Some(i) => {
                let w = (x - t_src[i]) / (t_src[i + 1] - t_src[i]);
                y_src[i] + w * (y_src[i + 1] - y_src[i])
            }
        })
        .collect())
}

/// Cubic-spline interpolation with **not-a-knot** end conditions (as scipy's `CubicSpline`
/// default; reproduces cubic polynomials exactly), built separately over each run of finite
/// source samples: a destination time between two runs (inside a NaN gap) gives NaN. A run of
/// 3 samples is interpolated by its parabola, of 2 linearly.
pub fn resample_cubic(t_src: &[f64], y_src: &[f64], t_dst: &[f64]) -> Result<Vec<f64>, SignalError> {
    check_source(t_src, y_src)?;
    let mut out = vec![f64::NAN; t_dst.len()];
    // runs of finite y
    let mut i = 0;
    let n = y_src.len();
    while i < n {
        if !y_src[i].is_finite() {
            i += 1;
            continue;
        }
        let s = i;
        while i < n && y_src[i].is_finite() {
            i += 1;
        }
        let (t, y) = (&t_src[s..i], &y_src[s..i]);
        let m = spline_second_derivatives(t, y);
        for (o, &x) in out.iter_mut().zip(t_dst) {
            if let Some(j) = interval(t, x) {
                *o = if t.len() == 1 { y[0] } else { eval(t, y, &m, j, x) };
            }
        }
    }
    Ok(out)
}

/// Second derivatives at the knots of the not-a-knot cubic spline through `(t, y)`.
pub(crate) fn spline_second_derivatives(t: &[f64], y: &[f64]) -> Vec<f64> {
    let n = t.len();
    if n < 3 {
        return vec![0.0; n];
    }
    let h: Vec<f64> = t.windows(2).map(|w| w[1] - w[0]).collect();
    let d: Vec<f64> = (0..n - 1).map(|i| (y[i + 1] - y[i]) / h[i]).collect();
    if n == 3 {
        return vec![2.0 * (d[1] - d[0]) / (h[0] + h[1]); 3];
    }
    // Unknowns M1..M_{n-2}; M0 and M_{n-1} eliminated with the not-a-knot conditions
    // (third derivative continuous at t1 and t_{n-2}).
    let m = n - 2;
    let (mut sub, mut diag, mut sup, mut rhs) = (vec![0.0; m], vec![0.0; m], vec![0.0; m], vec![0.0; m]);
    for r in 0..m {
        let i = r + 1;
        sub[r] = h[i - 1];
        diag[r] = 2.0 * (h[i - 1] + h[i]);
        sup[r] = h[i];
        rhs[r] = 6.0 * (d[i] - d[i - 1]);
    }
    let (h0, h1) = (h[0], h[1]);
    diag[0] += h0 * (1.0 + h0 / h1);
    sup[0] -= h0 * h0 / h1;
    let (ha, hb) = (h[n - 3], h[n - 2]);
    diag[m - 1] += hb * (1.0 + hb / ha);
    sub[m - 1] -= hb * hb / ha;
    // Thomas algorithm
    for r in 1..m {
        let w = sub[r] / diag[r - 1];
        diag[r] -= w * sup[r - 1];
        rhs[r] -= w * rhs[r - 1];
    }
    let mut mm = vec![0.0; n];
    mm[m] = rhs[m - 1] / diag[m - 1];
    for r in (0..m - 1).rev() {
        mm[r + 1] = (rhs[r] - sup[r] * mm[r + 2]) / diag[r];
    }
    mm[0] = (1.0 + h0 / h1) * mm[1] - h0 / h1 * mm[2];
    mm[n - 1] = (1.0 + hb / ha) * mm[n - 2] - hb / ha * mm[n - 3];
    mm
}

fn eval(t: &[f64], y: &[f64], m: &[f64], i: usize, x: f64) -> f64 {
    let h = t[i + 1] - t[i];
    let a = (t[i + 1] - x) / h;
    let b = (x - t[i]) / h;
    a * y[i] + b * y[i + 1] + ((a * a * a - a) * m[i] + (b * b * b - b) * m[i + 1]) * h * h / 6.0
}
