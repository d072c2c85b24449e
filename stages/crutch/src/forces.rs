//! Crutch tip forces in walking trials, contact events, and subtraction from shared plates.

use gaitlab_mocap::signal::{filtfilt, Butterworth};
use gaitlab_mocap::sync::cop_from_wrench;
use gaitlab_mocap::{Event, ForcePlate, MarkerData, PlateData};
use gaitlab_table::Table;
use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

use crate::calib::{CrutchCal, CrutchCalibration};
use crate::clock::resample_channels;
use crate::geom::*;
use crate::CrutchError;

/// The load-cell stream of one crutch in a walking trial.
#[derive(Clone, Debug)]
pub struct CrutchStream<'a> {
    /// Crutch name as in the calibration.
    pub crutch: &'a str,
    /// `time_s` (logger clock) + the calibrated raw channels.
    pub loadcell: &'a Table,
    /// `t_marker = t_logger + clock_offset_s` for this trial (shared trigger, sync stage, or
    /// [`crate::estimate_clock_offset`] where the tip lands on a plate).
    pub clock_offset_s: f64,
}

/// One walking trial. `plate_data`, when given, must be on the marker time base.
#[derive(Clone, Debug)]
pub struct WalkingInput<'a> {
    pub markers: &'a MarkerData,
    pub streams: Vec<CrutchStream<'a>>,
    pub plates: &'a [ForcePlate],
    pub plate_data: Option<&'a PlateData>,
}

/// Low-pass filter (zero lag, forward–backward) of the resampled raw channels.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct ForceLowpass {
    pub order: usize,
    pub cutoff_hz: f64,
}

/// Settings of [`crutch_forces`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ForcesConfig {
    /// Contact starts when ‖F_tip‖ rises above this (N). Default 20.
    pub contact_on_n: f64,
    /// … and ends when it falls below this (hysteresis, N). Default 10.
    pub contact_off_n: f64,
    /// Contacts shorter than this are dropped (s). Default 0.05.
    pub min_contact_s: f64,
    /// Gaps between contacts shorter than this are closed (s). Default 0.05.
    pub min_gap_s: f64,
    /// Optional zero-lag Butterworth on the raw channels (METHODS §1.5: same as the plates,
    /// 3rd order 6 Hz). Default None.
    pub lowpass: Option<ForceLowpass>,
    /// Tip "on a plate": inside the outline (+ margin, m) … Default 0.0.
    pub plate_margin_m: f64,
    /// … and within this height of the surface (m). Default 0.05.
    pub max_tip_height_m: f64,
    /// Normal force below which a CoP is not computed (N). Default 20.
    pub cop_threshold_n: f64,
    /// Flag shared plates where the foot normal force is below −this (N). Default 20.
    pub negative_tolerance_n: f64,
    /// Flag shared plates where the foot CoP lies more than this outside the outline (m).
    /// Default 0.01.
    pub cop_margin_m: f64,
    /// Blank-cell gaps up to this many logger samples are filled before resampling. Default 4.
    pub max_gap_fill_samples: usize,
}

impl Default for ForcesConfig {
    fn default() -> Self {
        ForcesConfig {
            contact_on_n: 20.0,
            contact_off_n: 10.0,
            min_contact_s: 0.05,
            min_gap_s: 0.05,
            lowpass: None,
            plate_margin_m: 0.0,
            max_tip_height_m: 0.05,
            cop_threshold_n: 20.0,
            negative_tolerance_n: 20.0,
            cop_margin_m: 0.01,
            max_gap_fill_samples: 4,
        }
    }
}

/// One crutch over a walking trial, at the marker rate (NaN where pose or channels are missing).
#[derive(Clone, Debug, PartialEq)]
pub struct CrutchTrack {
    pub name: String,
    pub side: String,
    /// Ground reaction on the tip, lab frame (N).
    pub force_n: Vec<[f64; 3]>,
    /// Tip position, lab frame (m).
    pub tip_m: Vec<[f64; 3]>,
    /// Debounced contact state.
    pub contact: Vec<bool>,
    /// Plate (0-based) the tip stands on (inside the outline, within `max_tip_height_m`), per
    /// frame where the tip force is known; its load is removed from that plate in every such
    /// frame (also below the contact threshold, so no residue is left at contact edges).
    pub plate: Vec<Option<usize>>,
    /// `Crutch Strike` / `Crutch Off` with context `side`, source `crutch`.
    pub events: Vec<Event>,
}

/// A frame where a foot and a crutch share a plate and cannot be separated.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SeparationFlag {
    pub frame: usize,
    pub time_s: f64,
    /// 0-based plate index.
    pub plate: usize,
    pub crutch: String,
    pub reason: String,
}

#[derive(Clone, Debug, PartialEq)]
pub struct CrutchForces {
    pub time_s: Vec<f64>,
    pub crutches: Vec<CrutchTrack>,
    /// Plate wrenches with the crutch loads removed (foot wrench; CoP and free moment
    /// recomputed), `None` without plate data.
    pub foot_plates: Option<PlateData>,
    pub flags: Vec<SeparationFlag>,
    pub warnings: Vec<String>,
}

impl CrutchForces {
    /// `time_s`, then per crutch `<name>.fx|fy|fz` (N), `<name>.tipx|tipy|tipz` (m),
    /// `<name>.contact` (0/1), `<name>.plate` (1-based, 0 = none).
    pub fn to_table(&self) -> Table {
        let mut t = Table::new();
        let _ = t.push("time_s", self.time_s.clone());
        for c in &self.crutches {
            for (k, a) in ["x", "y", "z"].iter().enumerate() {
                let _ = t.push(format!("{}.f{a}", c.name), c.force_n.iter().map(|f| f[k]).collect());
            }
            for (k, a) in ["x", "y", "z"].iter().enumerate() {
                let _ = t.push(format!("{}.tip{a}", c.name), c.tip_m.iter().map(|f| f[k]).collect());
            }
            let _ = t.push(
                format!("{}.contact", c.name),
                c.contact.iter().map(|&b| b as u8 as f64).collect(),
            );
            let _ = t.push(
                format!("{}.plate", c.name),
                c.plate.iter().map(|p| p.map_or(0.0, |i| (i + 1) as f64)).collect(),
            );
        }
        t
    }
}

/// Hysteresis threshold + debouncing of a tip force magnitude (the one contact detector,
/// [`gaitlab_mocap::events::contact_flags`], with the `[crutches.forces]` thresholds).
pub fn detect_contact(mag: &[f64], rate_hz: f64, cfg: &ForcesConfig) -> Vec<bool> {
    gaitlab_mocap::events::contact_flags(
        mag,
        rate_hz,
        cfg.contact_on_n,
        cfg.contact_off_n,
        cfg.min_contact_s,
        cfg.min_gap_s,
    )
}

fn track(
    input: &WalkingInput,
    cal: &CrutchCal,
    stream: &CrutchStream,
    cfg: &ForcesConfig,
    warnings: &mut Vec<String>,
) -> Result<CrutchTrack, CrutchError> {
    let md = input.markers;
    let name = &cal.crutch.name;
    let t = md.times_s();
    let mut raw = resample_channels(
        stream.loadcell,
        &cal.crutch.channels,
        stream.clock_offset_s,
        &t,
        cfg.max_gap_fill_samples,
    )
    .map_err(|e| CrutchError::Input(format!("crutch {name}: {e}")))?;
    if let Some(lp) = cfg.lowpass {
        let bw = Butterworth::lowpass(lp.order, lp.cutoff_hz, md.rate_hz)
            .map_err(|e| CrutchError::Input(format!("crutch {name}: low-pass {lp:?}: {e}")))?;
        for ch in raw.iter_mut() {
            filter_runs(ch, &bw);
        }
    }
    let idx = marker_indices(md, &cal.crutch)?;
    let ps = poses(md, &idx, &cal.template_m);
    let a = cal.a();
    let b = v(cal.offset);
    let mut force = vec![[f64::NAN; 3]; md.n_frames];
    let mut tip = vec![[f64::NAN; 3]; md.n_frames];
    let mut n_missing = 0;
    for f in 0..md.n_frames {
        let Some(p) = ps[f] else {
            n_missing += 1;
            continue;
        };
        tip[f] = p.apply(cal.tip_local_m);
        let s = Vector3::new(raw[0][f], raw[1][f], raw[2][f]);
        force[f] = a3(&(p.rot * (a * s + b)));
    }
    if n_missing > 0 {
        warnings.push(format!(
            "crutch {name}: no pose (fewer than 3 crutch markers) in {n_missing} of {} frames",
            md.n_frames
        ));
    }
    let n_nan = force.iter().filter(|x| !finite3(**x)).count() - n_missing;
    if n_nan > 0 {
        warnings.push(format!(
            "crutch {name}: no load-cell data (outside the logger recording or blank cells) in {n_nan} frames"
        ));
    }
    let mag: Vec<f64> = force.iter().map(|x| v(*x).norm()).collect();
    let contact = detect_contact(&mag, md.rate_hz, cfg);
    use gaitlab_mocap::events::{flag_events, CRUTCH_OFF, CRUTCH_STRIKE};
    let events = flag_events(&t, &contact, CRUTCH_STRIKE, CRUTCH_OFF, &cal.crutch.side, "crutch");
    let plate = (0..md.n_frames)
        .map(|f| {
            if !finite3(force[f]) {
                return None;
            }
            (0..input.plates.len())
                .find(|&p| on_plate(&input.plates[p], tip[f], cfg.plate_margin_m, cfg.max_tip_height_m))
        })
        .collect();
    Ok(CrutchTrack {
        name: name.clone(),
        side: cal.crutch.side.clone(),
        force_n: force,
        tip_m: tip,
        contact,
        plate,
        events,
    })
}

fn filter_runs(x: &mut [f64], bw: &Butterworth) {
    let mut i = 0;
    while i < x.len() {
        if !x[i].is_finite() {
            i += 1;
            continue;
        }
        let s = i;
        while i < x.len() && x[i].is_finite() {
            i += 1;
        }
        if i - s > 3 * bw.padlen() + 1 {
            let y = filtfilt(&x[s..i], bw);
            x[s..i].copy_from_slice(&y);
        }
    }
}

/// Apply the calibration to a walking trial: tip force (lab, marker rate), tip position,
/// debounced contact and events; where a loaded tip stands on a plate, the crutch wrench is
/// removed from that plate: `F_foot = F_plate − F_crutch`,
/// `M_foot = M_plate − (r_tip − r_centre) × F_crutch` (moments about the plate surface centre,
/// lab frame), then the foot CoP / free moment are recomputed. Frames where foot and crutch
/// share a plate but the foot normal force is below `−negative_tolerance_n`, or the foot CoP
/// falls outside the plate, are flagged (values kept as computed).
pub fn crutch_forces(
    input: &WalkingInput,
    cal: &CrutchCalibration,
    cfg: &ForcesConfig,
) -> Result<CrutchForces, CrutchError> {
    let md = input.markers;
    let mut warnings = Vec::new();
    if let Some(pd) = input.plate_data {
        if pd.plates.len() != input.plates.len() {
            return Err(CrutchError::Input(format!(
                "walking trial: {} plate geometries but {} plate wrench series",
                input.plates.len(),
                pd.plates.len()
            )));
        }
        if pd.n_samples() != md.n_frames || (pd.rate_hz - md.rate_hz).abs() > 1e-6 * md.rate_hz {
            return Err(CrutchError::Input(format!(
                "walking trial: plate data ({} samples at {} Hz) are not on the marker time base ({} frames at {} Hz)",
                pd.n_samples(),
                pd.rate_hz,
                md.n_frames,
                md.rate_hz
            )));
        }
    }
    let mut crutches = Vec::new();
    for s in &input.streams {
        let c = cal.get(s.crutch).ok_or_else(|| {
            CrutchError::Input(format!(
                "walking trial: no calibration for crutch '{}' (calibrated: {})",
                s.crutch,
                cal.crutches
                    .iter()
                    .map(|c| c.crutch.name.as_str())
                    .collect::<Vec<_>>()
                    .join(", ")
            ))
        })?;
        crutches.push(track(input, c, s, cfg, &mut warnings)?);
    }
    let mut flags = Vec::new();
    let foot_plates = input.plate_data.map(|pd| {
        let mut out = pd.clone();
        let geo: Vec<(V3, V3)> = input.plates.iter().map(plate_normal_centre).collect();
        for f in 0..md.n_frames {
            for (p, w) in out.plates.iter_mut().enumerate() {
                let mut sharing: Vec<&str> = Vec::new();
                let mut touched = false;
                let mut unknown: Vec<&str> = Vec::new();
                for c in &crutches {
                    if c.plate[f].is_none()
                        && !finite3(c.force_n[f])
                        && on_plate(&input.plates[p], c.tip_m[f], cfg.plate_margin_m, cfg.max_tip_height_m)
                    {
                        unknown.push(&c.name);
                    }
                    if c.plate[f] == Some(p) {
                        touched = true;
                        let fc = v(c.force_n[f]);
                        let r = v(c.tip_m[f]) - v(geo[p].1);
                        w.force_n[f] = a3(&(v(w.force_n[f]) - fc));
                        w.moment_nm[f] = a3(&(v(w.moment_nm[f]) - r.cross(&fc)));
                        if c.contact[f] {
                            sharing.push(&c.name);
                        }
                    }
                }
                if !unknown.is_empty() {
                    w.force_n[f] = [f64::NAN; 3];
                    w.moment_nm[f] = [f64::NAN; 3];
                    w.cop_m[f] = [f64::NAN; 3];
                    w.tz_nm[f] = f64::NAN;
                    flags.push(SeparationFlag {
                        frame: f,
                        time_s: md.time_s(f),
                        plate: p,
                        crutch: unknown.join("+"),
                        reason: "crutch tip on the plate but its force is unknown (no load-cell data); foot wrench set to NaN".into(),
                    });
                    continue;
                }
                if !touched {
                    continue;
                }
                let (cop, tz) = cop_from_wrench(w.force_n[f], w.moment_nm[f], geo[p].0, geo[p].1, cfg.cop_threshold_n);
                w.cop_m[f] = cop;
                w.tz_nm[f] = tz;
                if sharing.is_empty() {
                    continue;
                }
                let fnorm = v(w.force_n[f]).dot(&v(geo[p].0));
                let reason = if fnorm < -cfg.negative_tolerance_n {
                    Some(format!("foot normal force {fnorm:.1} N is negative after removing the crutch load"))
                } else if finite3(cop) && !on_plate(&input.plates[p], cop, cfg.cop_margin_m, f64::INFINITY) {
                    Some(format!("foot CoP ({:.3}, {:.3}, {:.3}) m lies outside the plate", cop[0], cop[1], cop[2]))
                } else {
                    None
                };
                if let Some(reason) = reason {
                    flags.push(SeparationFlag { frame: f, time_s: md.time_s(f), plate: p, crutch: sharing.join("+"), reason });
                }
            }
        }
        out
    });
    if !flags.is_empty() {
        warnings.push(format!(
            "{} frames where a foot and a crutch share a plate could not be separated",
            flags.len()
        ));
    }
    Ok(CrutchForces {
        time_s: md.times_s(),
        crutches,
        foot_plates,
        flags,
        warnings,
    })
}

/// The feet's plates at the rate of `raw` (e.g. the unfiltered plates at the analog rate):
/// a plate no crutch tip stood on (`with_crutch` and `without_crutch` never differ by
/// `threshold_n` in force) stays as it is in `raw`; a plate a tip stood on is
/// `without_crutch` (e.g. [`CrutchForces::foot_plates`], on the marker time base, filtered like
/// the crutch forces it was separated with) interpolated linearly onto `raw`'s times, the
/// centre of pressure recomputed (plate surface from `geometry`, NaN below `threshold_n`).
/// Subtracting the filtered crutch part from the raw plate instead leaves the crutch's
/// loading transients in it, which cross a contact threshold. Used for gait events on plates
/// the crutch tips also stood on.
pub fn feet_only_plates(
    raw: &PlateData,
    with_crutch: &PlateData,
    without_crutch: &PlateData,
    geometry: &[ForcePlate],
    threshold_n: f64,
) -> Result<PlateData, CrutchError> {
    if with_crutch.plates.len() != raw.plates.len() || without_crutch.plates.len() != raw.plates.len() {
        return Err(CrutchError::Input(format!(
            "plates: {} raw, {} with and {} without the crutch loads",
            raw.plates.len(),
            with_crutch.plates.len(),
            without_crutch.plates.len()
        )));
    }
    let n_low = without_crutch.n_samples();
    let mut out = PlateData {
        rate_hz: raw.rate_hz,
        start_time_s: raw.start_time_s,
        plates: vec![],
    };
    for (pi, p) in raw.plates.iter().enumerate() {
        let (a, b) = (&with_crutch.plates[pi], &without_crutch.plates[pi]);
        let shared = a.force_n.iter().zip(&b.force_n).any(|(x, y)| {
            let d = ((x[0] - y[0]).powi(2) + (x[1] - y[1]).powi(2) + (x[2] - y[2]).powi(2)).sqrt();
            d.is_finite() && d > threshold_n
        });
        if !shared || n_low < 2 {
            out.plates.push(p.clone());
            continue;
        }
        let geom = geometry
            .get(pi)
            .ok_or_else(|| CrutchError::Input(format!("plate {} has no geometry", pi + 1)))?;
        let (nrm, c) = gaitlab_mocap::sync::plate_frame(geom);
        let at = |v: &[[f64; 3]], t: f64| -> [f64; 3] {
            let u = (t - without_crutch.start_time_s) * without_crutch.rate_hz;
            if !(u >= 0.0) || u > (n_low - 1) as f64 {
                return [f64::NAN; 3];
            }
            let i = (u.floor() as usize).min(n_low - 2);
            let w = u - i as f64;
            std::array::from_fn(|k| (1.0 - w) * v[i][k] + w * v[i + 1][k])
        };
        let mut w = gaitlab_mocap::PlateWrench::default();
        for j in 0..p.force_n.len() {
            let t = raw.start_time_s + j as f64 / raw.rate_hz;
            let (f, m) = (at(&b.force_n, t), at(&b.moment_nm, t));
            let (cop, tz) = cop_from_wrench(f, m, nrm, c, threshold_n);
            w.force_n.push(f);
            w.moment_nm.push(m);
            w.cop_m.push(cop);
            w.tz_nm.push(tz);
        }
        out.plates.push(w);
    }
    Ok(out)
}
