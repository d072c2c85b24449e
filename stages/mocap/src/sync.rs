//! Synchronisation: every stream of a trial on one time base, zero-phase filtered.
//!
//! * Time base: the marker frame times (or `rate_hz` from the start of the marker record).
//! * Markers: short gaps filled by cubic interpolation, long gaps left NaN and reported; optional
//!   zero-phase low-pass.
//! * Plates: force and moment (about the plate centre, lab frame) are low-pass filtered at the
//!   analog rate, resampled (not-a-knot cubic) onto the time base, then the centre of pressure
//!   and free moment are recomputed from the filtered wrench ([`cop_from_wrench`]) and masked
//!   where the plate-normal force is below the threshold.
//! * Load cells: logger time + clock offset = marker time; resampled onto the time base, then
//!   filtered.

use gaitlab_table::Table;

use crate::signal::{self, Butterworth};
use crate::types::{ForcePlate, MarkerData, PlateData, PlateWrench};

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Lowpass {
    pub order: usize,
    pub cutoff_hz: f64,
}

#[derive(Clone, Debug)]
pub struct SyncOptions {
    pub rate_hz: Option<f64>,
    pub force_filter: Option<Lowpass>,
    pub marker_filter: Option<Lowpass>,
    pub loadcell_filter: Option<Lowpass>,
    pub gap_max_frames: usize,
    pub cop_threshold_n: f64,
    pub loadcell_clock_offset_s: f64,
}

pub struct SyncInput<'a> {
    pub markers: &'a MarkerData,
    pub plates: &'a PlateData,
    pub geometry: &'a [ForcePlate],
    /// Raw load-cell table: `time_s` on the logger's clock, then channels.
    pub loadcell: Option<&'a Table>,
}

#[derive(Clone, Debug)]
pub struct SyncOutput {
    pub markers: MarkerData,
    pub plates: PlateData,
    pub loadcell: Option<Table>,
    /// Gap and filter report (JSON for the artifact store).
    pub report: serde_json::Value,
    pub warnings: Vec<String>,
}

/// Upward unit normal of a plate surface (from its corners, pointing to the side where its
/// largest lab component is positive) and its centre.
pub fn plate_frame(p: &ForcePlate) -> ([f64; 3], [f64; 3]) {
    let mut n = crate::forceplate::plate_normal(p).unwrap_or([0.0, 0.0, 1.0]);
    let k = crate::forceplate::vertical_axis(p);
    if n[k] < 0.0 {
        n = [-n[0], -n[1], -n[2]];
    }
    (n, p.centre_m())
}

fn sub(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}
fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}
fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

/// Centre of pressure on the plate surface and free moment from a wrench (`force`, `moment`
/// about the surface centre `c`, lab frame), for a surface with unit normal `n`:
/// with `M = r × F + T n` and `r · n = 0`, `r = (n × M) / (F · n)` and `T = (M − r × F) · n`.
/// Returns NaN for both when `|F · n| < threshold`.
pub fn cop_from_wrench(
    force: [f64; 3],
    moment: [f64; 3],
    n: [f64; 3],
    c: [f64; 3],
    threshold_n: f64,
) -> ([f64; 3], f64) {
    let fn_ = dot(force, n);
    if !(fn_.abs() >= threshold_n) || fn_ == 0.0 {
        return ([f64::NAN; 3], f64::NAN);
    }
    let nm = cross(n, moment);
    let r = [nm[0] / fn_, nm[1] / fn_, nm[2] / fn_];
    let t = dot(sub(moment, cross(r, force)), n);
    ([c[0] + r[0], c[1] + r[1], c[2] + r[2]], t)
}

fn design(lp: Lowpass, rate: f64, what: &str) -> Result<Butterworth, String> {
    Butterworth::lowpass(lp.order, lp.cutoff_hz, rate).map_err(|e| format!("{what}: {e} (data rate {rate} Hz)"))
}

fn resample(t_src: &[f64], y: &[f64], t_dst: &[f64]) -> Result<Vec<f64>, String> {
    signal::resample_cubic(t_src, y, t_dst).map_err(|e| e.to_string())
}

pub fn synchronise(input: &SyncInput, o: &SyncOptions) -> Result<SyncOutput, String> {
    let mut warnings = Vec::new();
    let mut markers = input.markers.clone();
    let mut report = serde_json::Map::new();

    // --- time base
    let rate = o.rate_hz.unwrap_or(markers.rate_hz);
    if !(rate > 0.0) {
        return Err("no time base: the trial has no marker rate and sync.rate_hz is not set".into());
    }
    let t0 = markers.start_time_s;
    let duration = if markers.n_frames > 0 {
        (markers.n_frames - 1) as f64 / markers.rate_hz
    } else if input.plates.n_samples() > 0 {
        (input.plates.n_samples() - 1) as f64 / input.plates.rate_hz
    } else {
        0.0
    };
    let n_out = (duration * rate + 1e-9).floor() as usize + 1;
    let t_dst: Vec<f64> = (0..n_out).map(|i| t0 + i as f64 / rate).collect();

    // --- markers: gaps, optional filter, optional resampling
    let gaps = signal::fill_marker_gaps(&mut markers, o.gap_max_frames);
    let mut gap_rows = Vec::new();
    for (label, g) in &gaps {
        if g.n_filled() + g.n_unfilled() > 0 {
            let gl = |v: &[signal::Gap]| -> Vec<serde_json::Value> {
                v.iter().map(|x| serde_json::json!({"start_frame": x.start, "frames": x.len, "at_edge": x.at_start || x.at_end})).collect()
            };
            gap_rows
                .push(serde_json::json!({ "marker": label, "filled": gl(&g.filled), "left_missing": gl(&g.unfilled) }));
            if g.n_unfilled() > 0 {
                warnings.push(format!(
                    "marker {label}: {} gap(s) longer than {} frames (or at the record's edge) left as NaN",
                    g.unfilled.len(),
                    o.gap_max_frames
                ));
            }
        }
    }
    report.insert("marker_gaps".into(), serde_json::Value::Array(gap_rows));
    if let Some(lp) = o.marker_filter {
        let d = design(lp, markers.rate_hz, "sync.marker_filter")?;
        let short = signal::filter_markers(&mut markers, &d);
        if short > 0 {
            warnings.push(format!(
                "{short} marker segment(s) too short to filter were left unfiltered"
            ));
        }
    }
    if (rate - markers.rate_hz).abs() > 1e-9 * rate && markers.n_frames > 0 {
        let t_src = markers.times_s();
        let nm = markers.labels.len();
        let mut xyz = vec![[f64::NAN; 3]; n_out * nm];
        for m in 0..nm {
            for (k, col) in markers.trajectory(m).iter().enumerate() {
                for (f, v) in resample(&t_src, col, &t_dst)?.into_iter().enumerate() {
                    xyz[f * nm + m][k] = v;
                }
            }
        }
        markers = MarkerData {
            rate_hz: rate,
            start_time_s: t0,
            labels: markers.labels,
            n_frames: n_out,
            xyz_m: xyz,
        };
    }

    // --- plates
    let pd = input.plates;
    let mut plates_out = PlateData {
        rate_hz: rate,
        start_time_s: t0,
        plates: Vec::new(),
    };
    if !pd.plates.is_empty() {
        let t_src: Vec<f64> = (0..pd.n_samples())
            .map(|i| pd.start_time_s + i as f64 / pd.rate_hz)
            .collect();
        let d = match o.force_filter {
            Some(lp) => Some(design(lp, pd.rate_hz, "sync.force_filter")?),
            None => None,
        };
        for (pi, p) in pd.plates.iter().enumerate() {
            let geom = input
                .geometry
                .get(pi)
                .ok_or_else(|| format!("plate {} has no geometry", pi + 1))?;
            let (n, c) = plate_frame(geom);
            let mut comps: Vec<Vec<f64>> = Vec::with_capacity(6);
            for k in 0..6 {
                let raw: Vec<f64> = if k < 3 {
                    p.force_n.iter().map(|v| v[k]).collect()
                } else {
                    p.moment_nm.iter().map(|v| v[k - 3]).collect()
                };
                let filtered = match &d {
                    Some(d) => signal::filtfilt(&raw, d),
                    None => raw,
                };
                // a NaN in the source would poison the spline run; plates rarely have any
                comps.push(resample(&t_src, &filtered, &t_dst)?);
            }
            let mut w = PlateWrench::default();
            for i in 0..n_out {
                let f = [comps[0][i], comps[1][i], comps[2][i]];
                let m = [comps[3][i], comps[4][i], comps[5][i]];
                let (cop, tz) = cop_from_wrench(f, m, n, c, o.cop_threshold_n);
                w.force_n.push(f);
                w.moment_nm.push(m);
                w.cop_m.push(cop);
                w.tz_nm.push(tz);
            }
            plates_out.plates.push(w);
        }
    }

    // --- load cells
    let mut loadcell = None;
    if let Some(lc) = input.loadcell {
        let t_log = lc.require("time_s").map_err(|e| format!("load cells: {e}"))?;
        let t_src = signal::shift_times(t_log, o.loadcell_clock_offset_s);
        let lc_rate = if t_src.len() > 1 {
            (t_src.len() - 1) as f64 / (t_src[t_src.len() - 1] - t_src[0])
        } else {
            0.0
        };
        let mut out = Table::new();
        out.push("time_s", t_dst.clone()).expect("fresh");
        let lp = o.loadcell_filter.or(o.force_filter);
        // filter at the common rate, after resampling, so both plate and crutch forces see one filter
        let d = match lp {
            Some(lp) => Some(design(lp, rate, "sync.loadcell_filter")?),
            None => None,
        };
        let mut outside = 0usize;
        for (name, col) in lc.columns().filter(|(n, _)| *n != "time_s") {
            let mut y = resample(&t_src, col, &t_dst)?;
            outside = outside.max(y.iter().filter(|v| v.is_nan()).count());
            if let Some(d) = &d {
                y = signal::filtfilt(&y, d);
            }
            out.push(name, y).map_err(|e| e.to_string())?;
        }
        if outside > 0 {
            warnings.push(format!(
                "load cells: {outside} frame(s) of the time base are outside the logger's record (NaN)"
            ));
        }
        report.insert("loadcell_rate_hz".into(), serde_json::json!(lc_rate));
        report.insert(
            "loadcell_clock_offset_s".into(),
            serde_json::json!(o.loadcell_clock_offset_s),
        );
        loadcell = Some(out);
    }
    report.insert("rate_hz".into(), serde_json::json!(rate));
    report.insert("frames".into(), serde_json::json!(n_out));
    report.insert("warnings".into(), serde_json::json!(warnings));
    Ok(SyncOutput {
        markers,
        plates: plates_out,
        loadcell,
        report: serde_json::Value::Object(report),
        warnings,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cop_of_a_point_force_is_its_point() {
        // force F applied at r (on the surface z = 0) plus free moment T about z
        let n = [0.0, 0.0, 1.0];
        let c = [0.3, 0.2, 0.0];
        let r = [0.35, 0.12, 0.0];
        let f = [12.0, -30.0, 650.0];
        let t = 1.7;
        let rc = sub(r, c);
        let rxf = cross(rc, f);
        let m = [rxf[0], rxf[1], rxf[2] + t];
        let (cop, tz) = cop_from_wrench(f, m, n, c, 20.0);
        for k in 0..3 {
            assert!((cop[k] - r[k]).abs() < 1e-12, "{cop:?}");
        }
        assert!((tz - t).abs() < 1e-12);
        let (cop, tz) = cop_from_wrench([0.0, 0.0, 5.0], m, n, c, 20.0);
        assert!(cop[0].is_nan() && tz.is_nan());
    }
}
