//! Load-cell calibration: raw channels → tip force in the crutch frame, `F_c = A s + b`.

use gaitlab_mocap::{ForcePlate, MarkerData, PlateData};
use gaitlab_table::Table;
use nalgebra::{DMatrix, Matrix3, SymmetricEigen, Vector3};
use serde::{Deserialize, Serialize};

use crate::clock::{estimate_clock_offset, interp_bridged, resample_channels, ClockConfig};
use crate::geom::*;
use crate::CrutchError;

/// One calibration capture of one crutch. The plate data must be on the marker time base
/// (same rate and number of samples, e.g. the `sync` stage output); the load-cell table has
/// `time_s` on the logger's own clock and the raw channels named in `crutch.channels`.
#[derive(Clone, Debug)]
pub struct CalibrationTrial<'a> {
    pub crutch: CrutchDef,
    pub markers: &'a MarkerData,
    pub plates: &'a [ForcePlate],
    pub plate_data: &'a PlateData,
    pub loadcell: &'a Table,
}

/// All calibration trials; several trials of one crutch (same `crutch.name`) are pooled into
/// one fit (each trial gets its own clock offset).
#[derive(Clone, Debug, Default)]
pub struct CalibrationInput<'a> {
    pub trials: Vec<CalibrationTrial<'a>>,
}

/// Settings of [`calibrate`]; defaults in `Default`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CalibrationConfig {
    /// A sample is used only while the plate under the tip carries at least this normal
    /// force (N). Default 30.
    pub min_plate_force_n: f64,
    /// The tip counts as on a plate when inside its outline (+ this margin, m) … Default 0.0.
    pub plate_margin_m: f64,
    /// … and within this distance of its surface (m). Default 0.05.
    pub max_tip_height_m: f64,
    /// Also require the plate CoP within this distance of the tip (rejects samples where
    /// something else loads the plate). Default Some(0.05).
    pub max_cop_tip_distance_m: Option<f64>,
    /// Known clock offset (s, `t_marker = t_logger + offset`); `None`: estimate it. Default None.
    pub clock_offset_s: Option<f64>,
    pub clock: ClockConfig,
    /// After a first fit, re-estimate the offset from the calibrated tip-force magnitude vs the
    /// plate force magnitude, then refit. Default true.
    pub refine_clock: bool,
    /// Refuse when a singular value of the centred crutch-frame reference loads is below this
    /// fraction of the largest (an axis that the loads do not excite). Default 0.02.
    pub min_excitation_ratio: f64,
    /// Refuse when the condition number of the (centred, column-scaled) raw-channel design
    /// matrix exceeds this, unless `ridge` is set. Default 1e4.
    pub max_condition: f64,
    /// Tikhonov regularisation, only on request: λ as a fraction of the largest eigenvalue of
    /// the scaled normal matrix. Default None (ordinary least squares via SVD).
    pub ridge: Option<f64>,
    /// Minimum number of usable samples per crutch. Default 50.
    pub min_samples: usize,
    /// Blank-cell gaps up to this many logger samples are filled before resampling. Default 4.
    pub max_gap_fill_samples: usize,
}

impl Default for CalibrationConfig {
    fn default() -> Self {
        CalibrationConfig {
            min_plate_force_n: 30.0,
            plate_margin_m: 0.0,
            max_tip_height_m: 0.05,
            max_cop_tip_distance_m: Some(0.05),
            clock_offset_s: None,
            clock: ClockConfig::default(),
            refine_clock: true,
            min_excitation_ratio: 0.02,
            max_condition: 1e4,
            ridge: None,
            min_samples: 50,
            max_gap_fill_samples: 4,
        }
    }
}

/// Calibration of one crutch (serialised as JSON by the pipeline).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CrutchCal {
    pub crutch: CrutchDef,
    /// `A`, rows = crutch x, y, z force (N per raw unit), columns = `crutch.channels`.
    pub matrix: [[f64; 3]; 3],
    /// `b` (N, crutch frame).
    pub offset: [f64; 3],
    /// Clock offset of the (first) calibration trial: `t_marker = t_logger + clock_offset_s`.
    pub clock_offset_s: f64,
    /// Offsets of every pooled trial, in input order.
    pub trial_clock_offsets_s: Vec<f64>,
    /// Correlation at the clock-offset peak per trial (None when the offset was given).
    pub clock_correlation: Vec<Option<f64>>,
    /// Marker template: each crutch marker's crutch-frame position (m).
    pub template_m: Vec<[f64; 3]>,
    /// Tip position in the crutch frame (m).
    pub tip_local_m: [f64; 3],
    /// RMS of the residual vector ‖A s + b − Rᵀ F_plate‖ (N).
    pub fit_rms_n: f64,
    /// Residual RMS per crutch axis x, y, z (N).
    pub residual_rms_n: [f64; 3],
    /// Condition number of the centred, column-scaled raw-channel design matrix.
    pub condition_number: f64,
    /// Singular values of the centred reference loads, descending-sorted ratios to the largest,
    /// with the crutch axis each mostly excites ("x", "y", "z").
    pub excitation: Vec<(String, f64)>,
    pub n_samples: usize,
    pub ridge: Option<f64>,
}

/// The calibration of every crutch.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CrutchCalibration {
    pub crutches: Vec<CrutchCal>,
}

impl CrutchCalibration {
    pub fn get(&self, name: &str) -> Option<&CrutchCal> {
        self.crutches.iter().find(|c| c.crutch.name == name)
    }
    pub fn to_json(&self) -> serde_json::Value {
        serde_json::to_value(self).expect("plain data")
    }
}

impl CrutchCal {
    pub fn a(&self) -> Matrix3<f64> {
        from_rows(&self.matrix)
    }
    /// Tip force in the crutch frame from raw channels.
    pub fn apply(&self, s: [f64; 3]) -> [f64; 3] {
        a3(&(self.a() * v(s) + v(self.offset)))
    }
}

const AXES: [&str; 3] = ["x", "y", "z"];

struct Prepared {
    idx_ok: Vec<Option<Pose>>,
    plate_of: Vec<Option<usize>>,
}

fn prepare(
    t: &CalibrationTrial,
    template: &[V3],
    tip_local: V3,
    cfg: &CalibrationConfig,
) -> Result<Prepared, CrutchError> {
    let name = &t.crutch.name;
    let md = t.markers;
    if t.plate_data.plates.len() != t.plates.len() {
        return Err(CrutchError::Input(format!(
            "crutch {name}: {} plate geometries but {} plate wrench series",
            t.plates.len(),
            t.plate_data.plates.len()
        )));
    }
    if t.plates.is_empty() {
        return Err(CrutchError::Input(format!(
            "crutch {name}: calibration trial without force plates"
        )));
    }
    if t.plate_data.n_samples() != md.n_frames || (t.plate_data.rate_hz - md.rate_hz).abs() > 1e-6 * md.rate_hz {
        return Err(CrutchError::Input(format!(
            "crutch {name}: plate data ({} samples at {} Hz) are not on the marker time base ({} frames at {} Hz); resample them first (sync stage)",
            t.plate_data.n_samples(),
            t.plate_data.rate_hz,
            md.n_frames,
            md.rate_hz
        )));
    }
    let idx = marker_indices(md, &t.crutch)?;
    let ps = poses(md, &idx, template);
    let normals: Vec<(V3, V3)> = t.plates.iter().map(plate_normal_centre).collect();
    let plate_of = (0..md.n_frames)
        .map(|f| {
            let pose = ps[f]?;
            let tip = pose.apply(tip_local);
            (0..t.plates.len()).find(|&p| {
                let w = &t.plate_data.plates[p];
                let fz = v(w.force_n[f]).dot(&v(normals[p].0));
                if !(fz >= cfg.min_plate_force_n)
                    || !on_plate(&t.plates[p], tip, cfg.plate_margin_m, cfg.max_tip_height_m)
                {
                    return false;
                }
                match cfg.max_cop_tip_distance_m {
                    None => true,
                    Some(dmax) => {
                        let (cop, _) = gaitlab_mocap::sync::cop_from_wrench(
                            w.force_n[f],
                            w.moment_nm[f],
                            normals[p].0,
                            normals[p].1,
                            1.0,
                        );
                        // compare in the plate plane
                        let d = v(cop) - v(tip);
                        let n = v(normals[p].0);
                        (d - n * d.dot(&n)).norm() <= dmax
                    }
                }
            })
        })
        .collect();
    Ok(Prepared { idx_ok: ps, plate_of })
}

struct Fit {
    a: Matrix3<f64>,
    b: Vector3<f64>,
    rms: f64,
    axis_rms: [f64; 3],
    cond: f64,
    excitation: Vec<(String, f64)>,
}

fn fit(
    name: &str,
    chans: &[String],
    s: &[Vector3<f64>],
    y: &[Vector3<f64>],
    cfg: &CalibrationConfig,
) -> Result<Fit, CrutchError> {
    let n = s.len();
    if n < cfg.min_samples.max(4) {
        return Err(CrutchError::Fit(format!(
            "crutch {name}: only {n} usable calibration samples (need {}); is the tip on a plate (inside its outline, within max_tip_height_m) and loaded above {} N, and do the load-cell data overlap the capture?",
            cfg.min_samples.max(4),
            cfg.min_plate_force_n
        )));
    }
    let nf = n as f64;
    let sm = s.iter().fold(Vector3::zeros(), |a, b| a + b) / nf;
    let ym = y.iter().fold(Vector3::zeros(), |a, b| a + b) / nf;
    // excitation of the crutch axes by the reference loads
    let mut cy = Matrix3::zeros();
    for yk in y {
        let d = yk - ym;
        cy += d * d.transpose();
    }
    let eig = SymmetricEigen::new(cy);
    let mut order: Vec<usize> = (0..3).collect();
    order.sort_by(|&i, &j| eig.eigenvalues[j].total_cmp(&eig.eigenvalues[i]));
    let smax = eig.eigenvalues[order[0]].max(0.0).sqrt();
    let mut excitation = Vec::new();
    let mut weak = Vec::new();
    for &i in &order {
        let sv = eig.eigenvalues[i].max(0.0).sqrt();
        let ratio = if smax > 0.0 { sv / smax } else { 0.0 };
        let vec = eig.eigenvectors.column(i);
        let ax = (0..3).max_by(|&a, &b| vec[a].abs().total_cmp(&vec[b].abs())).unwrap();
        excitation.push((AXES[ax].to_string(), ratio));
        if ratio < cfg.min_excitation_ratio {
            let dir = if vec[ax].abs() > 0.95 {
                String::new()
            } else {
                format!(
                    " (direction [{:.2}, {:.2}, {:.2}] in the crutch frame)",
                    vec[0], vec[1], vec[2]
                )
            };
            weak.push(format!(
                "the crutch {} axis{dir} (singular value ratio {ratio:.1e})",
                AXES[ax]
            ));
        }
    }
    if smax == 0.0 {
        return Err(CrutchError::Unexcited(format!(
            "crutch {name}: the calibration loads do not vary at all"
        )));
    }
    if !weak.is_empty() {
        weak.reverse();
        return Err(CrutchError::Unexcited(format!(
            "crutch {name}: calibration loads do not excite {}; load the tip sideways in several directions and at several crutch orientations",
            weak.join(" and ")
        )));
    }
    // design: centred raw channels, columns scaled to unit norm
    let mut d = DMatrix::<f64>::zeros(n, 3);
    let mut yc = DMatrix::<f64>::zeros(n, 3);
    for k in 0..n {
        for j in 0..3 {
            d[(k, j)] = s[k][j] - sm[j];
            yc[(k, j)] = y[k][j] - ym[j];
        }
    }
    let mut scale = [1.0; 3];
    for j in 0..3 {
        let nrm = d.column(j).norm();
        if !(nrm > 0.0) {
            return Err(CrutchError::Unexcited(format!(
                "crutch {name}: raw channel '{}' is constant over the loaded samples (dead or unplugged channel?)",
                chans[j]
            )));
        }
        scale[j] = nrm;
        d.column_mut(j).scale_mut(1.0 / nrm);
    }
    let svd = d.clone().svd(true, true);
    let sv = &svd.singular_values;
    let (mut imax, mut imin) = (0, 0);
    for i in 0..sv.len() {
        if sv[i] > sv[imax] {
            imax = i;
        }
        if sv[i] < sv[imin] {
            imin = i;
        }
    }
    let cond = if sv[imin] > 0.0 {
        sv[imax] / sv[imin]
    } else {
        f64::INFINITY
    };
    let x: DMatrix<f64> = match cfg.ridge {
        None => {
            if !(cond <= cfg.max_condition) {
                let vt = svd.v_t.as_ref().expect("computed");
                let w = vt.row(imin);
                let ch = (0..3).max_by(|&a, &b| w[a].abs().total_cmp(&w[b].abs())).unwrap();
                return Err(CrutchError::Unexcited(format!(
                    "crutch {name}: the raw load-cell channels are nearly dependent over the calibration samples (condition number {cond:.2e} > {:.0e}; weakest combination mostly channel '{}'): vary the load direction more, check the channel wiring, or request Tikhonov regularisation (ridge)",
                    cfg.max_condition, chans[ch]
                )));
            }
            svd.solve(&yc, 1e-14)
                .map_err(|e| CrutchError::Fit(format!("crutch {name}: least squares failed: {e}")))?
        }
        Some(lam) => {
            let mut nm = d.transpose() * &d;
            let top = sv[imax] * sv[imax];
            for j in 0..3 {
                nm[(j, j)] += lam * top;
            }
            let rhs = d.transpose() * &yc;
            nm.cholesky()
                .ok_or_else(|| {
                    CrutchError::Fit(format!(
                        "crutch {name}: regularised normal equations not positive definite"
                    ))
                })?
                .solve(&rhs)
        }
    };
    // x: 3 (channels) × 3 (axes);  y_axis = Σ_j x[j,axis] * d_scaled_j
    let mut a = Matrix3::zeros();
    for ax in 0..3 {
        for j in 0..3 {
            a[(ax, j)] = x[(j, ax)] / scale[j];
        }
    }
    let b = ym - a * sm;
    let mut se = [0.0; 3];
    for k in 0..n {
        let r = a * s[k] + b - y[k];
        for j in 0..3 {
            se[j] += r[j] * r[j];
        }
    }
    let axis_rms = [(se[0] / nf).sqrt(), (se[1] / nf).sqrt(), (se[2] / nf).sqrt()];
    let rms = ((se[0] + se[1] + se[2]) / nf).sqrt();
    Ok(Fit {
        a,
        b,
        rms,
        axis_rms,
        cond,
        excitation,
    })
}

/// Calibrate every crutch of `input` (steps in the crate docs and README of this crate):
/// clock offset by cross-correlation (per trial) → raw channels resampled onto marker time →
/// samples where the tip stands on a loaded plate → least squares
/// `min Σ ‖A s_k + b − R_kᵀ F_plate,k‖²` (equivalent to the lab-frame form
/// `Σ ‖R_k(A s_k + b) − F_plate,k‖²` because `R_k` is orthogonal; the crutch-frame form
/// separates into three per-axis problems sharing one design matrix) → optional clock
/// refinement from the calibrated force magnitude and refit.
pub fn calibrate(input: &CalibrationInput, cfg: &CalibrationConfig) -> Result<CrutchCalibration, CrutchError> {
    let mut names: Vec<String> = Vec::new();
    for t in &input.trials {
        if !names.contains(&t.crutch.name) {
            names.push(t.crutch.name.clone());
        }
    }
    if names.is_empty() {
        return Err(CrutchError::Input("calibration: no trials".into()));
    }
    let mut out = Vec::new();
    for name in names {
        let trials: Vec<&CalibrationTrial> = input.trials.iter().filter(|t| t.crutch.name == name).collect();
        out.push(calibrate_one(&trials, cfg)?);
    }
    Ok(CrutchCalibration { crutches: out })
}

fn calibrate_one(trials: &[&CalibrationTrial], cfg: &CalibrationConfig) -> Result<CrutchCal, CrutchError> {
    let first = trials[0];
    let def = first.crutch.clone();
    let name = def.name.clone();
    if def.channels.len() != 3 {
        return Err(CrutchError::Input(format!(
            "crutch {name}: {} load-cell channels given; the calibration maps exactly 3 raw channels to the 3 tip force components",
            def.channels.len()
        )));
    }
    let idx0 = marker_indices(first.markers, &def)?;
    let template = build_template(first.markers, &idx0, &name)?;
    let tip_local = match &def.tip {
        Tip::Offset(o) => *o,
        Tip::Marker(m) => {
            let ti = first
                .markers
                .index_of(m)
                .ok_or_else(|| CrutchError::Input(format!("crutch {name}: tip marker '{m}' not in the marker data")))?;
            let ps = poses(first.markers, &idx0, &template);
            let (mut s, mut n) = (Vector3::zeros(), 0);
            for (f, p) in ps.iter().enumerate() {
                let x = first.markers.get(f, ti);
                if let (Some(p), true) = (p, finite3(x)) {
                    s += p.rot.transpose() * (v(x) - p.pos);
                    n += 1;
                }
            }
            if n == 0 {
                return Err(CrutchError::Input(format!(
                    "crutch {name}: tip marker '{m}' never visible with the crutch pose"
                )));
            }
            a3(&(s / n as f64))
        }
    };
    let preps: Vec<Prepared> = trials
        .iter()
        .map(|t| prepare(t, &template, tip_local, cfg))
        .collect::<Result<_, _>>()?;

    // pass 1 offsets: raw channels vs plate force magnitude (sum over plates)
    let mut offsets = Vec::new();
    let mut corrs = Vec::new();
    for t in trials {
        if let Some(o) = cfg.clock_offset_s {
            offsets.push(o);
            corrs.push(None);
            continue;
        }
        let (lt, chans) = logger_channels(t)?;
        let refm = plate_magnitude(t.plate_data);
        let co = estimate_clock_offset(t.markers.start_time_s, t.markers.rate_hz, &refm, lt, &chans, &cfg.clock)
            .map_err(|e| CrutchError::Clock(format!("crutch {name}: {e}")))?;
        offsets.push(co.offset_s);
        corrs.push(Some(co.correlation));
    }
    let collect = |offsets: &[f64]| -> Result<(Vec<Vector3<f64>>, Vec<Vector3<f64>>), CrutchError> {
        let (mut s, mut y) = (Vec::new(), Vec::new());
        for ((t, p), &off) in trials.iter().zip(&preps).zip(offsets) {
            let raw = resample_channels(
                t.loadcell,
                &def.channels,
                off,
                &t.markers.times_s(),
                cfg.max_gap_fill_samples,
            )
            .map_err(|e| CrutchError::Input(format!("crutch {name}: {e}")))?;
            for f in 0..t.markers.n_frames {
                let (Some(pose), Some(pl)) = (p.idx_ok[f], p.plate_of[f]) else {
                    continue;
                };
                let sk = Vector3::new(raw[0][f], raw[1][f], raw[2][f]);
                let fp = v(t.plate_data.plates[pl].force_n[f]);
                if sk.iter().chain(fp.iter()).all(|x| x.is_finite()) {
                    s.push(sk);
                    y.push(pose.rot.transpose() * fp);
                }
            }
        }
        Ok((s, y))
    };
    let (s, y) = collect(&offsets)?;
    let mut ft = fit(&name, &def.channels, &s, &y, cfg)?;
    let mut n_samples = s.len();
    if cfg.refine_clock && cfg.clock_offset_s.is_none() {
        let mut new_offsets = Vec::new();
        for (i, t) in trials.iter().enumerate() {
            let (lt, chans) = logger_channels(t)?;
            let mag: Vec<f64> = (0..lt.len())
                .map(|k| (ft.a * Vector3::new(chans[0][k], chans[1][k], chans[2][k]) + ft.b).norm())
                .collect();
            let refm = plate_magnitude(t.plate_data);
            match estimate_clock_offset(
                t.markers.start_time_s,
                t.markers.rate_hz,
                &refm,
                lt,
                &[&mag],
                &cfg.clock,
            ) {
                Ok(co) => {
                    new_offsets.push(co.offset_s);
                    corrs[i] = Some(co.correlation);
                }
                Err(_) => new_offsets.push(offsets[i]),
            }
        }
        offsets = new_offsets;
        let (s2, y2) = collect(&offsets)?;
        ft = fit(&name, &def.channels, &s2, &y2, cfg)?;
        n_samples = s2.len();
    }
    Ok(CrutchCal {
        crutch: def,
        matrix: rows(&ft.a),
        offset: a3(&ft.b),
        clock_offset_s: offsets[0],
        trial_clock_offsets_s: offsets,
        clock_correlation: corrs,
        template_m: template,
        tip_local_m: tip_local,
        fit_rms_n: ft.rms,
        residual_rms_n: ft.axis_rms,
        condition_number: ft.cond,
        excitation: ft.excitation,
        n_samples,
        ridge: cfg.ridge,
    })
}

fn logger_channels<'t>(t: &'t CalibrationTrial) -> Result<(&'t [f64], Vec<&'t [f64]>), CrutchError> {
    let name = &t.crutch.name;
    let lt = t
        .loadcell
        .require("time_s")
        .map_err(|e| CrutchError::Input(format!("crutch {name}: load-cell table: {e}")))?;
    let chans = t
        .crutch
        .channels
        .iter()
        .map(|c| {
            t.loadcell.get(c).ok_or_else(|| {
                CrutchError::Input(format!(
                    "crutch {name}: load-cell table has no channel '{c}' (has: {})",
                    t.loadcell.names().join(", ")
                ))
            })
        })
        .collect::<Result<Vec<_>, _>>()?;
    Ok((lt, chans))
}

/// Σ over plates of ‖F‖ per sample (NaN counted as 0).
pub(crate) fn plate_magnitude(pd: &PlateData) -> Vec<f64> {
    (0..pd.n_samples())
        .map(|k| {
            pd.plates
                .iter()
                .map(|p| {
                    let m = v(p.force_n[k]).norm();
                    if m.is_finite() {
                        m
                    } else {
                        0.0
                    }
                })
                .sum()
        })
        .collect()
}

#[allow(dead_code)]
pub(crate) fn bridged(t: &[f64], y: &[f64], at: &[f64]) -> Vec<f64> {
    interp_bridged(t, y, at)
}
