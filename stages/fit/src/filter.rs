//! OpenSim `Storage` signal operations used by the ID tool, reproduced step by step:
//! `Storage::pad` (reflect-and-negate about the end points, `Signal::Pad`),
//! `Storage::lowpassIIR` (resample to the smallest time step with quintic GCV splines when
//! the sampling is not uniform, then `Signal::LowpassIIR`: a 3rd-order Butterworth by the
//! bilinear transform, run forward and backward).

use crate::gcv::GcvSpline;

/// Columns on a common time base (what an OpenSim `Storage` holds).
#[derive(Debug, Clone, PartialEq)]
pub struct Series {
    pub time: Vec<f64>,
    pub names: Vec<String>,
    /// `cols[k][i]` = column `k` at `time[i]`.
    pub cols: Vec<Vec<f64>>,
}

impl Series {
    /// Number of rows.
    pub fn len(&self) -> usize {
        self.time.len()
    }
    /// True when there are no rows.
    pub fn is_empty(&self) -> bool {
        self.time.is_empty()
    }
    /// Column by name.
    pub fn col(&self, name: &str) -> Option<&[f64]> {
        self.names
            .iter()
            .position(|n| n == name)
            .map(|k| self.cols[k].as_slice())
    }
}

/// `Signal::Pad`: prepend and append `pad` points reflected and negated about the end points
/// (keeps value and slope continuous). Pads larger than the signal are applied repeatedly, as
/// OpenSim does.
pub fn pad_signal(pad: usize, s: &[f64]) -> Vec<f64> {
    if pad == 0 || s.is_empty() {
        return s.to_vec();
    }
    let size = s.len();
    if pad >= size {
        let new_size = size + 2 * pad;
        let mut cur = s.to_vec();
        let mut p = size - 1;
        while cur.len() < new_size {
            if p == 0 {
                break;
            }
            cur = pad_signal(p, &cur);
            p = (new_size - cur.len()) / 2;
            if p >= cur.len() {
                p = cur.len() - 1;
            }
        }
        return cur;
    }
    let mut out = Vec::with_capacity(size + 2 * pad);
    for i in 0..pad {
        out.push(2.0 * s[0] - s[pad - i]);
    }
    out.extend_from_slice(s);
    for i in 0..pad {
        out.push(2.0 * s[size - 1] - s[size - 2 - i]);
    }
    out
}

/// `Storage::pad(n)`: pad the time column and every data column.
pub fn pad(st: &Series, n: usize) -> Series {
    Series {
        time: pad_signal(n, &st.time),
        names: st.names.clone(),
        cols: st.cols.iter().map(|c| pad_signal(n, c)).collect(),
    }
}

/// Smallest time step (`Storage::getMinTimeStep`).
pub fn min_time_step(t: &[f64]) -> f64 {
    t.windows(2).map(|w| w[1] - w[0]).fold(f64::INFINITY, f64::min)
}

/// `Storage::resample(dt, degree)`: interpolating GCV splines of `degree` through every column,
/// sampled at `x = t0, t0 + dt, ...` while `x <= t_last` (x accumulated by repeated addition,
/// as OpenSim's loop does).
pub fn resample(st: &Series, dt: f64, degree: usize) -> Result<Series, String> {
    let t0 = st.time[0];
    let t1 = *st.time.last().unwrap();
    let mut grid = vec![];
    let mut x = t0;
    while x <= t1 {
        grid.push(x);
        x += dt;
    }
    let mut cols = Vec::with_capacity(st.cols.len());
    for (k, c) in st.cols.iter().enumerate() {
        let s = GcvSpline::new(degree, &st.time, c).map_err(|e| format!("column '{}': {e}", st.names[k]))?;
        cols.push(grid.iter().map(|&t| s.eval(0, t)).collect());
    }
    Ok(Series {
        time: grid,
        names: st.names.clone(),
        cols,
    })
}

/// `Signal::LowpassIIR`: 3rd-order Butterworth (bilinear transform with pre-warping), applied
/// forward then backward (zero phase). The first four outputs of each pass copy the input.
pub fn lowpass_iir_signal(dt: f64, fc: f64, sig: &[f64]) -> Vec<f64> {
    let n = sig.len();
    if n < 4 {
        return sig.to_vec();
    }
    let fs = 1.0 / dt;
    let fc = if fc >= 0.5 * fs { 0.49 * fs } else { fc };
    let wc = 2.0 * std::f64::consts::PI * fc;
    let wa = (wc * dt / 2.0).tan();
    let wa2 = wa * wa;
    let wa3 = wa2 * wa;
    let denom = (wa + 1.0) * (wa * wa + wa + 1.0);
    let a = [wa3 / denom, 3.0 * wa3 / denom, 3.0 * wa3 / denom, wa3 / denom];
    let b = [
        1.0,
        (3.0 * wa3 + 2.0 * wa2 - 2.0 * wa - 3.0) / denom,
        (3.0 * wa3 - 2.0 * wa2 - 2.0 * wa + 3.0) / denom,
        (wa - 1.0) * (wa2 - wa + 1.0) / denom,
    ];
    let pass = |s: &[f64]| -> Vec<f64> {
        let mut f = vec![0.0; n];
        f[..4].copy_from_slice(&s[..4]);
        for i in 3..n {
            f[i] = a[0] * s[i] + a[1] * s[i - 1] + a[2] * s[i - 2] + a[3] * s[i - 3]
                - b[1] * f[i - 1]
                - b[2] * f[i - 2]
                - b[3] * f[i - 3];
        }
        f
    };
    let mut f = pass(sig);
    f.reverse();
    let mut g = pass(&f);
    g.reverse();
    g
}

/// `Storage::lowpassIIR(fc)`: resample at the smallest step (quintic) when the sampling is
/// not uniform to within machine epsilon, then filter every column.
pub fn lowpass_iir(st: &Series, fc: f64) -> Result<Series, String> {
    let size = st.len();
    if size < 2 {
        return Ok(st.clone());
    }
    let mut dtmin = min_time_step(&st.time);
    if dtmin < f64::EPSILON {
        return Err("time column is not strictly increasing: cannot resample for filtering".into());
    }
    let avg = (st.time[size - 1] - st.time[0]) / (size - 1) as f64;
    let mut out = if avg - dtmin > f64::EPSILON {
        resample(st, dtmin, 5)?
    } else {
        st.clone()
    };
    if out.len() < 4 {
        return Ok(out);
    }
    // (OpenSim's resample never changes dt unless the grid is huge.)
    dtmin = if out.len() >= 2 { dtmin } else { dtmin };
    for c in out.cols.iter_mut() {
        *c = lowpass_iir_signal(dtmin, fc, c);
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pad_reflects_and_negates() {
        let s = [1.0, 2.0, 4.0, 7.0];
        let p = pad_signal(2, &s);
        assert_eq!(p, vec![-2.0, 0.0, 1.0, 2.0, 4.0, 7.0, 10.0, 12.0]);
    }

    #[test]
    fn lowpass_passes_dc() {
        let s = vec![3.0; 50];
        let f = lowpass_iir_signal(0.01, 6.0, &s);
        assert!(f.iter().all(|v| (v - 3.0).abs() < 1e-9));
    }
}
