//! Gait cycles and parameters of one trial (METHODS §6.2–6.3).

use std::collections::BTreeMap;

use gaitlab_mocap::{Event, ForcePlate, MarkerData, PlateData};
use gaitlab_table::Table;
use serde::{Deserialize, Serialize};

use crate::config::{Element, EventKind, MotionType, ParamConfig, Side, FOOT_STRIKE};
use crate::events::{self, contact_intervals, element_name, intersect, measure, times};
use crate::geom::{self, dot, finite, marker_at, present, sub, Frame, V3};
use crate::si::Formula;
use crate::{nanser, ReportError};

pub const GRAVITY: f64 = 9.80665;
/// Points of a time-normalised curve (0, 1, …, 100 % cycle).
pub const N_POINTS: usize = 101;

/// Everything one trial offers to the parameters. Only `markers` and `events` are required;
/// each optional input adds the parameters and curves that need it.
#[derive(Clone, Debug, Default)]
pub struct TrialData {
    pub name: String,
    /// Condition label (e.g. `PASS`, `ACT40`, `shoes`); changes are computed between conditions.
    pub condition: String,
    pub motion: MotionType,
    /// `experiment` or `prediction` (predictions are overlaid dashed in the report).
    pub source: String,
    pub mass_kg: f64,
    pub height_m: f64,
    /// Lab frame, metres.
    pub markers: MarkerData,
    /// `Foot Strike` / `Foot Off` (and `Crutch Strike` / `Crutch Off`), context `Left`/`Right`.
    pub events: Vec<Event>,
    /// Contact forces (see [`crate::events`]): `time_s`, `<element>.fx|fy|fz` in N.
    pub forces: Option<Table>,
    /// Used for `forces` when that is absent: plates attributed to the nearest heel / tip.
    pub plates: Option<PlateData>,
    pub plate_geometry: Vec<ForcePlate>,
    /// `time_s` + OpenSim coordinates in radians (translations `*_tx|_ty|_tz` in metres).
    pub joint_angles: Option<Table>,
    /// `time_s` + `<coordinate>_moment` in N·m.
    pub joint_torques: Option<Table>,
    /// Model centre of mass, `time_s`, `com.x|y|z` (m); replaces the marker estimate.
    pub com: Option<Table>,
}

impl Default for MotionType {
    fn default() -> Self {
        MotionType::Normal
    }
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Cycle {
    pub start_s: f64,
    pub end_s: f64,
    /// Abbreviation of the event that starts and ends it (`LHS`, `RCO`…).
    pub event: String,
}

impl Cycle {
    pub fn duration(&self) -> f64 {
        self.end_s - self.start_s
    }
}

/// Mean, SD (n − 1) and the per-cycle values (NaN where a cycle lacked the data).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Stat {
    #[serde(with = "nanser::f")]
    pub mean: f64,
    #[serde(with = "nanser::f")]
    pub sd: f64,
    pub n: usize,
    #[serde(with = "nanser::vec")]
    pub per_cycle: Vec<f64>,
}

impl Stat {
    pub fn empty() -> Self {
        Stat {
            mean: f64::NAN,
            sd: f64::NAN,
            n: 0,
            per_cycle: Vec::new(),
        }
    }
    pub fn of(v: Vec<f64>) -> Self {
        let f: Vec<f64> = v.iter().copied().filter(|x| x.is_finite()).collect();
        let n = f.len();
        let mean = if n > 0 {
            f.iter().sum::<f64>() / n as f64
        } else {
            f64::NAN
        };
        let sd = if n > 1 {
            (f.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1) as f64).sqrt()
        } else if n == 1 {
            0.0
        } else {
            f64::NAN
        };
        Stat {
            mean,
            sd,
            n,
            per_cycle: v,
        }
    }
}

/// One reported parameter. Bilateral ones fill `left`, `right`, `value` (= mean of the two
/// sides' means, SD pooled over both sides' cycles) and `si`; the others fill `value` only.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Parameter {
    pub key: String,
    pub name: String,
    pub unit: String,
    /// `temporal`, `spatial`, `kinematic`, `kinetic`.
    pub group: String,
    pub definition: String,
    pub bilateral: bool,
    pub left: Stat,
    pub right: Stat,
    pub value: Stat,
    /// Symmetry index (%) of the side means.
    #[serde(with = "nanser::f")]
    pub si: f64,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum CurveKind {
    Angle,
    Torque,
    Force,
}

/// A time-normalised quantity (101 points, 0–100 % cycle): every usable cycle, mean and SD.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Curve {
    /// `hip_flexion_r`, `hip_flexion_r_moment`, `right_foot.vertical`…
    pub key: String,
    pub label: String,
    pub kind: CurveKind,
    pub side: Side,
    pub unit: String,
    #[serde(with = "nanser::vecvec")]
    pub cycles: Vec<Vec<f64>>,
    #[serde(with = "nanser::vec")]
    pub mean: Vec<f64>,
    #[serde(with = "nanser::vec")]
    pub sd: Vec<f64>,
    /// Normative mean and SD at the same points as the configured band (51 or 101), empty
    /// without a band for this coordinate.
    #[serde(with = "nanser::vec", default)]
    pub normative_mean: Vec<f64>,
    #[serde(with = "nanser::vec", default)]
    pub normative_sd: Vec<f64>,
}

/// Where a foot (heel–toe line, mid-stance) or crutch tip (mid-contact) stood, in the walking
/// frame: forward and lateral (m, lateral positive to the left).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Placement {
    pub element: Element,
    pub side: Side,
    pub time_s: f64,
    pub point: [f64; 2],
    pub toe: Option<[f64; 2]>,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Gvs {
    pub coordinate: String,
    pub side: Side,
    /// Gait variable score (deg): RMS over 51 points of (cycle − normative mean), averaged over cycles.
    #[serde(with = "nanser::f")]
    pub value: f64,
    pub n_cycles: usize,
}

/// Gait Profile Score and Movement Analysis Profile (Baker et al. 2009).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Gps {
    pub normative: String,
    /// The MAP: one GVS per gait variable and side.
    pub map: Vec<Gvs>,
    #[serde(with = "nanser::f")]
    pub left: f64,
    #[serde(with = "nanser::f")]
    pub right: f64,
    #[serde(with = "nanser::f")]
    pub overall: f64,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TrialParameters {
    pub trial: String,
    pub condition: String,
    pub motion: MotionType,
    pub source: String,
    #[serde(with = "nanser::f")]
    pub mass_kg: f64,
    #[serde(with = "nanser::f")]
    pub height_m: f64,
    pub frame: Frame,
    pub treadmill: bool,
    /// Cycles from the start event (METHODS §1.9).
    pub cycles: Vec<Cycle>,
    /// Each side's own foot-strike cycles.
    pub left_cycles: Vec<Cycle>,
    pub right_cycles: Vec<Cycle>,
    /// Whether side-specific values use `left_cycles`/`right_cycles` (else `cycles`).
    pub per_side_cycles: bool,
    pub si_formula: String,
    pub parameters: Vec<Parameter>,
    pub curves: Vec<Curve>,
    pub placements: Vec<Placement>,
    pub gps: Option<Gps>,
    /// What was inferred, substituted or left out, in words.
    pub notes: Vec<String>,
}

impl TrialParameters {
    pub fn get(&self, key: &str) -> Option<&Parameter> {
        self.parameters.iter().find(|p| p.key == key)
    }
    pub fn curve(&self, key: &str) -> Option<&Curve> {
        self.curves.iter().find(|c| c.key == key)
    }
}

fn nan() -> f64 {
    f64::NAN
}

/// Linear interpolation of `(t, y)` at `x` (t ascending); NaN outside or next to a NaN.
pub fn interp(t: &[f64], y: &[f64], x: f64) -> f64 {
    let n = t.len();
    if n == 0 || !x.is_finite() || x < t[0] - 1e-9 || x > t[n - 1] + 1e-9 {
        return f64::NAN;
    }
    if n == 1 {
        return y[0];
    }
    let i = t.partition_point(|&v| v <= x).clamp(1, n - 1);
    let (t0, t1) = (t[i - 1], t[i]);
    let w = if t1 > t0 {
        ((x - t0) / (t1 - t0)).clamp(0.0, 1.0)
    } else {
        0.0
    };
    if w == 0.0 {
        return y[i - 1];
    }
    if w == 1.0 {
        return y[i];
    }
    y[i - 1] + w * (y[i] - y[i - 1])
}

/// Time-normalise `(t, y)` over a cycle to [`N_POINTS`] points; None when any point is missing.
pub fn normalise(t: &[f64], y: &[f64], c: &Cycle) -> Option<Vec<f64>> {
    let v: Vec<f64> = (0..N_POINTS)
        .map(|p| interp(t, y, c.start_s + c.duration() * p as f64 / (N_POINTS - 1) as f64))
        .collect();
    v.iter().all(|x| x.is_finite()).then_some(v)
}

fn cycles_of(ts: &[f64], event: &str) -> Vec<Cycle> {
    ts.windows(2)
        .filter(|w| w[1] > w[0])
        .map(|w| Cycle {
            start_s: w[0],
            end_s: w[1],
            event: event.to_string(),
        })
        .collect()
}

/// Contact intervals (start, end in s) per (element, side) as [`key`].
type Contacts = BTreeMap<(u8, u8), Vec<(f64, f64)>>;

struct Ctx<'a> {
    trial: &'a TrialData,
    cfg: &'a ParamConfig,
    frame: Frame,
    events: Vec<Event>,
    treadmill: bool,
    per_side: bool,
    cycles: Vec<Cycle>,
    side_cycles: [Vec<Cycle>; 2],
    /// contact intervals per (element, side)
    contacts: Contacts,
    forces: Option<Table>,
    notes: Vec<String>,
}

fn key(e: Element, s: Side) -> (u8, u8) {
    (e as u8, s as u8)
}

fn sidx(s: Side) -> usize {
    if s == Side::Left {
        0
    } else {
        1
    }
}

impl Ctx<'_> {
    fn contact(&self, e: Element, s: Side) -> Option<&Vec<(f64, f64)>> {
        self.contacts.get(&key(e, s))
    }
    fn ref_cycles(&self, s: Side) -> &[Cycle] {
        if self.per_side && s != Side::None {
            &self.side_cycles[sidx(s)]
        } else {
            &self.cycles
        }
    }
    fn marker(&self, name: &str, t: f64) -> Option<V3> {
        let i = self.trial.markers.index_of(name)?;
        marker_at(&self.trial.markers, i, t)
    }
    fn heel(&self, s: Side, t: f64) -> Option<V3> {
        self.marker(self.cfg.markers.heel(s), t)
    }
    fn tip(&self, s: Side, t: f64) -> Option<V3> {
        self.marker(self.cfg.markers.crutch_tip(s), t)
    }
    fn first_in(&self, label: &str, s: Side, c: &Cycle) -> Option<f64> {
        let eps = 1e-6;
        times(&self.events, label, s)
            .into_iter()
            .find(|&t| t >= c.start_s - eps && t < c.end_s - eps)
    }
    fn next_after(&self, label: &str, s: Side, t0: f64) -> Option<f64> {
        times(&self.events, label, s).into_iter().find(|&t| t > t0 + 1e-6)
    }
    /// Forward distance heel_S − heel_C at time t.
    fn step(&self, s: Side, t: f64) -> f64 {
        match (self.heel(s, t), self.heel(s.other(), t)) {
            (Some(a), Some(b)) => dot(sub(a, b), self.frame.forward),
            _ => nan(),
        }
    }
    fn contact_pct(&self, e: Element, s: Side, c: &Cycle) -> f64 {
        match self.contact(e, s) {
            Some(iv) => 100.0 * measure(iv, c.start_s, c.end_s) / c.duration(),
            None => nan(),
        }
    }
    fn all_contact_pct(&self, elems: &[(Element, Side)], c: &Cycle) -> f64 {
        let mut iv = vec![(f64::NEG_INFINITY, f64::INFINITY)];
        for &(e, s) in elems {
            let Some(x) = self.contact(e, s) else { return nan() };
            iv = intersect(&iv, x);
        }
        100.0 * measure(&iv, c.start_s, c.end_s) / c.duration()
    }
    /// Frames of the markers inside [a, b].
    fn frames(&self, a: f64, b: f64) -> impl Iterator<Item = usize> + '_ {
        let m = &self.trial.markers;
        (0..m.n_frames).filter(move |&f| {
            let t = m.time_s(f);
            t >= a - 1e-9 && t <= b + 1e-9
        })
    }
    /// Swing intervals of a foot inside the cycle.
    fn swing_windows(&self, s: Side, c: &Cycle) -> Vec<(f64, f64)> {
        let Some(iv) = self.contact(Element::Foot, s) else {
            return Vec::new();
        };
        let mut out = Vec::new();
        let mut t = c.start_s;
        let mut sorted = iv.clone();
        sorted.sort_by(|a, b| a.0.partial_cmp(&b.0).unwrap());
        for &(a, b) in &sorted {
            if b < c.start_s || a > c.end_s {
                continue;
            }
            if a > t {
                out.push((t, a.min(c.end_s)));
            }
            t = t.max(b);
        }
        if t < c.end_s {
            out.push((t, c.end_s));
        }
        out.into_iter().filter(|(a, b)| b > a).collect()
    }
    fn com_series(&self) -> Option<(Vec<f64>, Vec<V3>)> {
        if let Some(t) = &self.trial.com {
            let (tt, x, y, z) = (t.get("time_s")?, t.get("com.x")?, t.get("com.y")?, t.get("com.z")?);
            return Some((tt.to_vec(), (0..tt.len()).map(|i| [x[i], y[i], z[i]]).collect()));
        }
        let idx = present(&self.trial.markers, &self.cfg.markers.com);
        if idx.is_empty() {
            return None;
        }
        let m = &self.trial.markers;
        let mut tt = Vec::new();
        let mut p = Vec::new();
        for f in 0..m.n_frames {
            if let Some(c) = geom::centroid_frame(m, &idx, f) {
                tt.push(m.time_s(f));
                p.push(c);
            }
        }
        Some((tt, p))
    }
}

/// Compute the cycles, parameters, curves and (with a normative band) GPS/MAP of one trial.
pub fn parameters(trial: &TrialData, cfg: &ParamConfig) -> Result<TrialParameters, ReportError> {
    cfg.validate()?;
    // names left empty (a configuration read from a file without them): the defaults
    let markers = cfg.markers.resolved(&Default::default());
    let resolved;
    let cfg = if cfg.markers == markers {
        cfg
    } else {
        resolved = ParamConfig { markers, ..cfg.clone() };
        &resolved
    };
    let m = &trial.markers;
    let mut notes = Vec::new();
    let si = match &cfg.si_formula {
        Some(f) => Formula::parse(f)?,
        None => Formula::default_si(),
    };
    let evs = trial_events(trial, cfg, &mut notes);
    let contacts = contacts_of(trial, &evs)?;
    let (cycles, side_cycles) = gait_cycles(trial, cfg, &evs, &mut notes)?;
    let (frame, treadmill) = walking_frame(trial, cfg, &contacts, &mut notes)?;
    let forces = contact_forces(trial, cfg, &mut notes);

    let per_side = cfg.per_side(trial.motion);
    let mut cx = Ctx {
        trial,
        cfg,
        frame,
        events: evs,
        treadmill,
        per_side,
        cycles,
        side_cycles,
        contacts,
        forces,
        notes,
    };
    let mut out = ParamList {
        list: Vec::new(),
        si: si.clone(),
    };

    for (s, label) in [(Side::Left, "left"), (Side::Right, "right")] {
        if m.index_of(cfg.markers.heel(s)).is_none() {
            cx.notes.push(format!(
                "{label} heel marker '{}' missing: spatial parameters left out",
                cfg.markers.heel(s)
            ));
        }
    }

    spatiotemporal(&cx, &mut out);
    if trial.motion.uses_crutches() {
        crutch_parameters(&cx, &mut out);
    }
    com_parameters(&mut cx, &mut out);
    kinematic_markers(&mut cx, &mut out);
    let mut curves = Vec::new();
    joint_parameters(&cx, &mut out, &mut curves);
    force_parameters(&cx, &mut out, &mut curves);
    let gps = cfg.normative.as_ref().and_then(|n| gps(&cx, n));
    let placements = placements(&cx);

    Ok(TrialParameters {
        trial: trial.name.clone(),
        condition: trial.condition.clone(),
        motion: trial.motion,
        source: if trial.source.is_empty() {
            "experiment".into()
        } else {
            trial.source.clone()
        },
        mass_kg: trial.mass_kg,
        height_m: trial.height_m,
        frame: cx.frame.clone(),
        treadmill,
        cycles: cx.cycles.clone(),
        left_cycles: cx.side_cycles[0].clone(),
        right_cycles: cx.side_cycles[1].clone(),
        per_side_cycles: per_side,
        si_formula: si.text.clone(),
        parameters: out.list,
        curves,
        placements,
        gps,
        notes: cx.notes,
    })
}

/// The trial's events with a finite time, plus crutch events detected from the tip markers
/// when a crutch gait has none; sorted by time.
fn trial_events(trial: &TrialData, cfg: &ParamConfig, notes: &mut Vec<String>) -> Vec<Event> {
    let mut evs: Vec<Event> = trial.events.iter().filter(|e| e.time_s.is_finite()).cloned().collect();
    let has_crutch_events = evs
        .iter()
        .any(|e| e.label == crate::config::CRUTCH_STRIKE || e.label == crate::config::CRUTCH_OFF);
    if trial.motion.uses_crutches() && !has_crutch_events {
        let det =
            events::crutch_events_from_markers(&trial.markers, &cfg.markers, cfg.vertical_axis, cfg.crutch_rise_m);
        if det.is_empty() {
            notes.push(format!(
                "no crutch events and no crutch-tip markers ({}, {}): crutch parameters left out",
                cfg.markers.left_crutch_tip, cfg.markers.right_crutch_tip
            ));
        } else {
            notes.push(format!(
                "crutch events detected from tip-marker heights (rise {} m above the standing level)",
                cfg.crutch_rise_m
            ));
            evs.extend(det);
        }
    }
    evs.sort_by(|a, b| a.time_s.partial_cmp(&b.time_s).unwrap());
    evs
}

/// Contact intervals per (element, side) from the events; both feet must have some.
fn contacts_of(trial: &TrialData, evs: &[Event]) -> Result<Contacts, ReportError> {
    let mut contacts = BTreeMap::new();
    for (_, e, s) in events::ELEMENTS {
        if let Some(iv) = contact_intervals(evs, e, s) {
            contacts.insert(key(e, s), iv);
        }
    }
    if !contacts.contains_key(&key(Element::Foot, Side::Left))
        || !contacts.contains_key(&key(Element::Foot, Side::Right))
    {
        return Err(ReportError::Data(format!(
            "trial '{}': foot events of both sides are needed",
            trial.name
        )));
    }
    Ok(contacts)
}

/// The gait cycles between successive start events of the motion (the start side's foot
/// strikes when there are fewer than two of those), and each side's foot-strike cycles.
fn gait_cycles(
    trial: &TrialData,
    cfg: &ParamConfig,
    evs: &[Event],
    notes: &mut Vec<String>,
) -> Result<(Vec<Cycle>, [Vec<Cycle>; 2]), ReportError> {
    let mut start = EventKind::parse(cfg.start_events.for_motion(trial.motion))?;
    if times(evs, start.label(), start.side).len() < 2 {
        let fallback = EventKind {
            side: start.side,
            element: Element::Foot,
            strike: true,
        };
        notes.push(format!(
            "fewer than two {} events: cycles run from {} instead",
            start.abbreviation(),
            fallback.abbreviation()
        ));
        start = fallback;
    }
    let start_times = times(evs, start.label(), start.side);
    let cycles = cycles_of(&start_times, &start.abbreviation());
    if cycles.is_empty() {
        return Err(ReportError::Data(format!(
            "trial '{}': fewer than two {} events, no complete gait cycle",
            trial.name,
            start.abbreviation()
        )));
    }
    let side_cycles = [Side::Left, Side::Right].map(|s| {
        cycles_of(
            &times(evs, FOOT_STRIKE, s),
            &EventKind {
                side: s,
                element: Element::Foot,
                strike: true,
            }
            .abbreviation(),
        )
    });
    Ok((cycles, side_cycles))
}

/// The walking frame and whether the trial is treadmill walking. Forward is the configured
/// axis, else the pelvis centroid's mean horizontal velocity, or on a treadmill the opposite of
/// the stance heels' mean velocity. The origin is the pelvis centroid's first position, else the
/// left heel's first finite position, else the lab origin.
fn walking_frame(
    trial: &TrialData,
    cfg: &ParamConfig,
    contacts: &Contacts,
    notes: &mut Vec<String>,
) -> Result<(Frame, bool), ReportError> {
    let m = &trial.markers;
    let va = cfg.vertical_axis;
    let pelvis = present(m, &cfg.markers.pelvis);
    let pv = geom::mean_velocity(m, &pelvis, va);
    let pelvis_speed = pv.map_or(nan(), |(v, _)| geom::norm(v));
    let origin = pv
        .map(|(_, o)| o)
        .or_else(|| {
            m.index_of(cfg.markers.heel(Side::Left))
                .and_then(|i| (0..m.n_frames).map(|f| m.get(f, i)).find(|p| finite(*p)))
        })
        .unwrap_or([0.0; 3]);
    let treadmill = cfg.treadmill.unwrap_or(!(pelvis_speed >= cfg.treadmill_speed_m_s));
    let frame = if cfg.progression != "auto" {
        let (k, sign) = geom::parse_axis(&cfg.progression)?;
        let mut f = [0.0; 3];
        f[k] = sign;
        Frame::from_forward(
            f,
            va,
            origin,
            format!("configured axis {}", cfg.progression),
            pelvis_speed,
        )?
    } else if !treadmill {
        Frame::from_forward(
            pv.expect("speed finite").0,
            va,
            origin,
            "pelvis-centroid mean horizontal velocity".into(),
            pelvis_speed,
        )?
    } else {
        let Some(v) = stance_heel_velocity(trial, cfg, contacts) else {
            return Err(ReportError::Data(format!(
                "trial '{}': the pelvis does not travel ({:.2} m/s) and no stance heel velocity is available to find the walking direction; set progression",
                trial.name, pelvis_speed
            )));
        };
        // stance heels move with the belt: forward is opposite to their mean velocity
        Frame::from_forward(
            [-v[0], -v[1], -v[2]],
            va,
            origin,
            "opposite of the stance heels' mean velocity (treadmill)".into(),
            pelvis_speed,
        )?
    };
    if treadmill {
        notes.push(format!(
            "pelvis mean horizontal speed {:.3} m/s: treadmill walking; stride length = sum of the two step lengths, speed = stride length / stride time",
            pelvis_speed
        ));
    }
    Ok((frame, treadmill))
}

/// Mean velocity of both heels over the frame pairs in which their foot is in contact; `None`
/// without such a pair.
fn stance_heel_velocity(trial: &TrialData, cfg: &ParamConfig, contacts: &Contacts) -> Option<V3> {
    let m = &trial.markers;
    let mut v = [0.0; 3];
    let mut k = 0.0;
    for s in [Side::Left, Side::Right] {
        let Some(hi) = m.index_of(cfg.markers.heel(s)) else {
            continue;
        };
        let iv = &contacts[&key(Element::Foot, s)];
        for f in 1..m.n_frames {
            let (t0, t1) = (m.time_s(f - 1), m.time_s(f));
            if events::in_contact(iv, t0) && events::in_contact(iv, t1) {
                let (a, b) = (m.get(f - 1, hi), m.get(f, hi));
                if finite(a) && finite(b) {
                    for q in 0..3 {
                        v[q] += (b[q] - a[q]) * m.rate_hz;
                    }
                    k += 1.0;
                }
            }
        }
    }
    if k == 0.0 {
        None
    } else {
        Some([v[0] / k, v[1] / k, v[2] / k])
    }
}

/// The contact forces: the trial's, else from its force plates (each contact attributed to
/// the nearest heel or crutch tip), else none.
fn contact_forces(trial: &TrialData, cfg: &ParamConfig, notes: &mut Vec<String>) -> Option<Table> {
    match (&trial.forces, &trial.plates) {
        (Some(f), _) => Some(f.clone()),
        (None, Some(p)) => {
            notes.push(
                "contact forces from force plates, each contact attributed to the nearest heel or crutch-tip marker"
                    .into(),
            );
            Some(events::forces_from_plates(
                &trial.markers,
                p,
                &trial.plate_geometry,
                &cfg.markers,
                cfg.vertical_axis,
                cfg.contact_threshold_n,
            ))
        }
        _ => None,
    }
}

struct ParamList {
    list: Vec<Parameter>,
    si: Formula,
}

impl ParamList {
    #[allow(clippy::too_many_arguments)]
    fn bilateral(
        &mut self,
        key: &str,
        name: &str,
        unit: &str,
        group: &str,
        def: &str,
        left: Vec<f64>,
        right: Vec<f64>,
    ) {
        let (l, r) = (Stat::of(left), Stat::of(right));
        if l.n == 0 && r.n == 0 {
            return;
        }
        let mean = match (l.mean.is_finite(), r.mean.is_finite()) {
            (true, true) => 0.5 * (l.mean + r.mean),
            (true, false) => l.mean,
            (false, true) => r.mean,
            _ => nan(),
        };
        let pooled = Stat::of(l.per_cycle.iter().chain(&r.per_cycle).copied().collect());
        let value = Stat {
            mean,
            sd: pooled.sd,
            n: pooled.n,
            per_cycle: Vec::new(),
        };
        let si = self.si.eval(r.mean, l.mean);
        self.list.push(Parameter {
            key: key.into(),
            name: name.into(),
            unit: unit.into(),
            group: group.into(),
            definition: def.into(),
            bilateral: true,
            left: l,
            right: r,
            value,
            si,
        });
    }
    fn single(&mut self, key: &str, name: &str, unit: &str, group: &str, def: &str, v: Vec<f64>) {
        let value = Stat::of(v);
        if value.n == 0 {
            return;
        }
        self.list.push(Parameter {
            key: key.into(),
            name: name.into(),
            unit: unit.into(),
            group: group.into(),
            definition: def.into(),
            bilateral: false,
            left: Stat::empty(),
            right: Stat::empty(),
            value,
            si: nan(),
        });
    }
}

/// Per side and reference cycle: (cycle time, stride time, stride length, step length, step
/// width, stance %, double support %).
struct FootCycle {
    cycle_time: f64,
    stride_time: f64,
    stride: f64,
    step: f64,
    width: f64,
    stance: f64,
    ds: f64,
}

fn foot_cycle(cx: &Ctx, s: Side, c: &Cycle) -> FootCycle {
    let strike = cx.first_in(FOOT_STRIKE, s, c);
    let next = strike.and_then(|t| cx.next_after(FOOT_STRIKE, s, t));
    let stride_time = match (strike, next) {
        (Some(a), Some(b)) => b - a,
        _ => nan(),
    };
    let (step, width) = match strike {
        Some(t) => match (cx.heel(s, t), cx.heel(s.other(), t)) {
            (Some(a), Some(b)) => (dot(sub(a, b), cx.frame.forward), dot(sub(a, b), cx.frame.lateral).abs()),
            _ => (nan(), nan()),
        },
        None => (nan(), nan()),
    };
    let stride = match (strike, next) {
        (Some(a), Some(b)) if cx.treadmill => {
            // belt frame: the contralateral step inside the stride plus the closing step
            let mid = times(&cx.events, FOOT_STRIKE, s.other())
                .into_iter()
                .find(|&t| t > a && t < b);
            match mid {
                Some(tm) => cx.step(s.other(), tm) + cx.step(s, b),
                None => nan(),
            }
        }
        (Some(a), Some(b)) => match (cx.heel(s, a), cx.heel(s, b)) {
            (Some(p), Some(q)) => dot(sub(q, p), cx.frame.forward),
            _ => nan(),
        },
        _ => nan(),
    };
    FootCycle {
        cycle_time: c.duration(),
        stride_time,
        stride,
        step,
        width,
        stance: cx.contact_pct(Element::Foot, s, c),
        ds: cx.all_contact_pct(&[(Element::Foot, Side::Left), (Element::Foot, Side::Right)], c),
    }
}

fn spatiotemporal(cx: &Ctx, out: &mut ParamList) {
    let fc: [Vec<FootCycle>; 2] =
        [Side::Left, Side::Right].map(|s| cx.ref_cycles(s).iter().map(|c| foot_cycle(cx, s, c)).collect());
    let col = |f: &dyn Fn(&FootCycle) -> f64| -> (Vec<f64>, Vec<f64>) {
        (fc[0].iter().map(f).collect(), fc[1].iter().map(f).collect())
    };
    let normal = cx.trial.motion == MotionType::Normal;
    let stride_def = if cx.treadmill {
        "Treadmill: step length at the contralateral foot strike inside the stride plus step length at the closing foot strike (belt-frame distance between consecutive footprints of the same foot)."
    } else {
        "Forward displacement of the heel marker between two consecutive foot strikes of the same side."
    };
    if normal {
        let (l, r) = col(&|f| f.cycle_time);
        out.bilateral(
            "cycle_time",
            "Cycle time",
            "s",
            "temporal",
            "Time between two consecutive foot strikes of the same side.",
            l,
            r,
        );
        let (l, r) = col(&|f| 120.0 / f.stride_time);
        out.bilateral(
            "cadence",
            "Cadence",
            "steps/min",
            "temporal",
            "Steps per minute: 2 × 60 / cycle time.",
            l,
            r,
        );
        let (l, r) = col(&|f| f.stride / f.stride_time);
        out.bilateral(
            "speed",
            "Walking speed",
            "m/s",
            "temporal",
            "Stride length / cycle time.",
            l,
            r,
        );
    } else {
        out.single(
            "cycle_duration",
            "Cycle duration",
            "s",
            "temporal",
            "Time between two consecutive cycle start events (METHODS §1.9).",
            cx.cycles.iter().map(|c| c.duration()).collect(),
        );
    }
    let (l, r) = col(&|f| f.stride);
    out.bilateral(
        "stride_length",
        "Stride length",
        "m",
        "spatial",
        stride_def,
        l.clone(),
        r.clone(),
    );
    if !normal {
        // mean speed = L_s / T_c with L_s the mean stride length of the two feet in the cycle
        let v: Vec<f64> = (0..cx.cycles.len())
            .map(|i| {
                let (a, b) = (l.get(i).copied().unwrap_or(nan()), r.get(i).copied().unwrap_or(nan()));
                let ls = match (a.is_finite(), b.is_finite()) {
                    (true, true) => 0.5 * (a + b),
                    (true, false) => a,
                    (false, true) => b,
                    _ => nan(),
                };
                ls / cx.cycles[i].duration()
            })
            .collect();
        out.single(
            "speed",
            "Mean speed",
            "m/s",
            "temporal",
            "Mean stride length of the two feet / cycle duration (L_s / T_c).",
            v,
        );
    }
    let (l, r) = col(&|f| f.step);
    out.bilateral("step_length", "Step length", "m", "spatial", "At the foot strike of this side: forward distance from the contralateral heel marker to this side's heel marker.", l, r);
    let (l, r) = col(&|f| f.width);
    out.bilateral(
        "step_width",
        "Step width",
        "m",
        "spatial",
        "At the foot strike of this side: medio-lateral distance between the two heel markers.",
        l,
        r,
    );
    let (l, r) = col(&|f| f.stance);
    if normal {
        out.bilateral(
            "stance",
            "Stance",
            "% cycle",
            "temporal",
            "Time from foot strike to foot off of this side, in % of its cycle.",
            l.clone(),
            r.clone(),
        );
        out.bilateral(
            "swing",
            "Swing",
            "% cycle",
            "temporal",
            "Time from foot off to the next foot strike of this side, in % of its cycle (100 − stance).",
            l.iter().map(|x| 100.0 - x).collect(),
            r.iter().map(|x| 100.0 - x).collect(),
        );
        let (l, r) = col(&|f| f.ds);
        out.bilateral(
            "double_support",
            "Double support",
            "% cycle",
            "temporal",
            "Time with both feet on the ground (initial + terminal double support), in % of this side's cycle.",
            l,
            r,
        );
    } else {
        out.bilateral(
            "foot_swing",
            "Foot swing",
            "% cycle",
            "temporal",
            "Time this foot is off the ground within the cycle, in % of the cycle duration.",
            l.iter().map(|x| 100.0 - x).collect(),
            r.iter().map(|x| 100.0 - x).collect(),
        );
    }
}

fn crutch_parameters(cx: &Ctx, out: &mut ParamList) {
    if cx.contact(Element::Crutch, Side::Left).is_none() && cx.contact(Element::Crutch, Side::Right).is_none() {
        return;
    }
    let cs = crate::config::CRUTCH_STRIKE;
    let mut vals: BTreeMap<&str, [Vec<f64>; 2]> = BTreeMap::new();
    for s in [Side::Left, Side::Right] {
        for c in cx.ref_cycles(s) {
            let t = cx.first_in(cs, s, c);
            let (tip, other_tip, heel) = match t {
                Some(t) => (cx.tip(s, t), cx.tip(s.other(), t), cx.heel(s, t)),
                None => (None, None, None),
            };
            let f = |a: Option<V3>, b: Option<V3>, lateral: bool| match (a, b) {
                (Some(a), Some(b)) => {
                    let d = sub(a, b);
                    if lateral {
                        dot(d, cx.frame.lateral).abs()
                    } else {
                        dot(d, cx.frame.forward)
                    }
                }
                _ => nan(),
            };
            let i = sidx(s);
            vals.entry("crutch_step").or_default()[i].push(f(tip, other_tip, false));
            vals.entry("crutch_width").or_default()[i].push(f(tip, other_tip, true));
            vals.entry("fc_ap").or_default()[i].push(f(tip, heel, false));
            vals.entry("fc_ml").or_default()[i].push(f(tip, heel, true));
            vals.entry("crutch_swing").or_default()[i].push(100.0 - cx.contact_pct(Element::Crutch, s, c));
        }
    }
    let take = |k: &str, vals: &BTreeMap<&str, [Vec<f64>; 2]>| vals.get(k).cloned().unwrap_or_default();
    let [l, r] = take("crutch_step", &vals);
    out.bilateral("crutch_step_length", "Crutch step length", "m", "spatial", "At the crutch strike of this side: forward distance from the contralateral crutch tip to this side's crutch tip.", l, r);
    let [l, r] = take("fc_ap", &vals);
    out.bilateral("foot_crutch_ap", "Foot–crutch AP distance", "m", "spatial", "At the crutch strike of this side: forward distance from this side's heel marker to its crutch tip (positive = crutch ahead).", l, r);
    let [l, r] = take("crutch_width", &vals);
    let n = l.len().max(r.len());
    let w: Vec<f64> = (0..n)
        .map(|i| {
            let v: Vec<f64> = [l.get(i), r.get(i)]
                .into_iter()
                .flatten()
                .copied()
                .filter(|x| x.is_finite())
                .collect();
            if v.is_empty() {
                nan()
            } else {
                v.iter().sum::<f64>() / v.len() as f64
            }
        })
        .collect();
    out.single(
        "crutch_width",
        "Crutch width",
        "m",
        "spatial",
        "Medio-lateral distance between the two crutch tips at each crutch strike, mean of both strikes in the cycle.",
        w,
    );
    let [l, r] = take("fc_ml", &vals);
    out.bilateral(
        "foot_crutch_ml",
        "Foot–crutch ML distance",
        "m",
        "spatial",
        "At the crutch strike of this side: medio-lateral distance between this side's heel marker and its crutch tip.",
        l,
        r,
    );
    let [l, r] = take("crutch_swing", &vals);
    out.bilateral(
        "crutch_swing",
        "Crutch swing",
        "% cycle",
        "temporal",
        "Time this crutch is off the ground within the cycle, in % of the cycle duration.",
        l,
        r,
    );
    let all = [
        (Element::Foot, Side::Left),
        (Element::Foot, Side::Right),
        (Element::Crutch, Side::Left),
        (Element::Crutch, Side::Right),
    ];
    out.single(
        "multiple_support",
        "Multiple support",
        "% cycle",
        "temporal",
        "Time with both feet and both crutches on the ground, in % of the cycle duration.",
        cx.cycles.iter().map(|c| cx.all_contact_pct(&all, c)).collect(),
    );
}

fn com_parameters(cx: &mut Ctx, out: &mut ParamList) {
    let Some((t, p)) = cx.com_series() else {
        cx.notes.push("no COM markers: COM displacement left out".into());
        return;
    };
    let model = cx.trial.com.is_some();
    let src = if model {
        "model centre of mass".to_string()
    } else {
        format!(
            "marker-based COM estimate (centroid of {}; a model COM replaces it when available)",
            present(&cx.trial.markers, &cx.cfg.markers.com)
                .iter()
                .map(|&i| cx.trial.markers.labels[i].as_str())
                .collect::<Vec<_>>()
                .join(", ")
        )
    };
    let range = |c: &Cycle, f: &dyn Fn(V3) -> f64| -> f64 {
        let v: Vec<f64> = t
            .iter()
            .zip(&p)
            .filter(|(ti, _)| **ti >= c.start_s - 1e-9 && **ti <= c.end_s + 1e-9)
            .map(|(_, q)| f(*q))
            .collect();
        if v.len() < 2 {
            return nan();
        }
        100.0 * (v.iter().cloned().fold(f64::NEG_INFINITY, f64::max) - v.iter().cloned().fold(f64::INFINITY, f64::min))
    };
    let fr = cx.frame.clone();
    out.single(
        "com_vertical_range",
        "COM vertical displacement",
        "cm",
        "kinematic",
        &format!("Range (max − min) of the vertical position over the cycle; {src}."),
        cx.cycles.iter().map(|c| range(c, &|q| fr.up(q))).collect(),
    );
    out.single(
        "com_ml_range",
        "COM medio-lateral displacement",
        "cm",
        "kinematic",
        &format!("Range (max − min) of the medio-lateral position over the cycle; {src}."),
        cx.cycles.iter().map(|c| range(c, &|q| fr.lat(q))).collect(),
    );
}

fn kinematic_markers(cx: &mut Ctx, out: &mut ParamList) {
    let m = &cx.trial.markers;
    let names = &cx.cfg.markers;
    // hip hiking
    if [Side::Left, Side::Right]
        .iter()
        .all(|&s| m.index_of(names.asis(s)).is_some())
    {
        let mut v: [Vec<f64>; 2] = Default::default();
        for s in [Side::Left, Side::Right] {
            let ai = m.index_of(names.asis(s)).unwrap();
            for c in cx.ref_cycles(s) {
                let h: Vec<f64> = cx
                    .frames(c.start_s, c.end_s)
                    .map(|f| m.get(f, ai))
                    .filter(|p| finite(*p))
                    .map(|p| cx.frame.up(p))
                    .collect();
                let mean = if h.len() > 1 {
                    h.iter().sum::<f64>() / h.len() as f64
                } else {
                    nan()
                };
                let mut best = f64::NEG_INFINITY;
                for (a, b) in cx.swing_windows(s, c) {
                    for f in cx.frames(a, b) {
                        let p = m.get(f, ai);
                        if finite(p) {
                            best = best.max(cx.frame.up(p));
                        }
                    }
                }
                v[sidx(s)].push(if best.is_finite() { 100.0 * (best - mean) } else { nan() });
            }
        }
        let [l, r] = v;
        out.bilateral("hip_hiking", "Hip hiking", "cm", "kinematic", &format!("Maximum height of the ASIS marker ({}/{}) during this side's swing, above its mean height over the cycle.", names.left_asis, names.right_asis), l, r);
    } else {
        cx.notes.push("ASIS markers missing: hip hiking left out".into());
    }
    // circumduction
    let ok = [Side::Left, Side::Right]
        .iter()
        .all(|&s| m.index_of(names.thigh_proximal(s)).is_some() && m.index_of(names.knee(s)).is_some());
    if ok {
        let mut v: [Vec<f64>; 2] = Default::default();
        for s in [Side::Left, Side::Right] {
            let (pi, ki) = (
                m.index_of(names.thigh_proximal(s)).unwrap(),
                m.index_of(names.knee(s)).unwrap(),
            );
            let out_sign = if s == Side::Left { 1.0 } else { -1.0 };
            for c in cx.ref_cycles(s) {
                let mut best = f64::NEG_INFINITY;
                for (a, b) in cx.swing_windows(s, c) {
                    for f in cx.frames(a, b) {
                        let (p, k) = (m.get(f, pi), m.get(f, ki));
                        if finite(p) && finite(k) {
                            let d = sub(k, p);
                            let ang = (out_sign * dot(d, cx.frame.lateral))
                                .atan2(-dot(d, cx.frame.vertical))
                                .to_degrees();
                            best = best.max(ang);
                        }
                    }
                }
                v[sidx(s)].push(if best.is_finite() { best } else { nan() });
            }
        }
        let [l, r] = v;
        out.bilateral(
            "circumduction",
            "Circumduction",
            "deg",
            "kinematic",
            &format!("Maximum during this side's swing of the absolute thigh angle in the frontal plane (line {}/{} → {}/{} against the vertical; positive = knee outward).", names.left_thigh_proximal, names.right_thigh_proximal, names.left_knee, names.right_knee),
            l,
            r,
        );
    } else {
        cx.notes
            .push("thigh or knee markers missing: circumduction left out".into());
    }
}

fn pretty(coord: &str) -> String {
    let base = coord.strip_suffix("_moment").unwrap_or(coord);
    let side = Side::of_name(base);
    let b = base
        .strip_suffix("_r")
        .or_else(|| base.strip_suffix("_l"))
        .unwrap_or(base);
    let mut s: String = b.replace('_', " ");
    if let Some(f) = s.get_mut(0..1) {
        f.make_ascii_uppercase();
    }
    match side {
        Side::None => s,
        _ => format!("{s} ({})", side.letter()),
    }
}

fn base_name(c: &str) -> &str {
    c.strip_suffix("_r").or_else(|| c.strip_suffix("_l")).unwrap_or(c)
}

fn is_translation(c: &str) -> bool {
    c.ends_with("_tx") || c.ends_with("_ty") || c.ends_with("_tz")
}

/// Curves of every column of `t` (except time) over the reference cycles of its side.
fn curves_of(
    cx: &Ctx,
    t: &Table,
    kind: CurveKind,
    scale: &dyn Fn(&str) -> (f64, String),
    filter: &dyn Fn(&str) -> bool,
) -> Vec<Curve> {
    let Some(time) = t.get("time_s") else { return Vec::new() };
    let mut out = Vec::new();
    for (name, y) in t.columns() {
        if name == "time_s" || !filter(name) {
            continue;
        }
        let side = Side::of_name(name);
        let (k, unit) = scale(name);
        let ys: Vec<f64> = y.iter().map(|v| v * k).collect();
        let cycles: Vec<Vec<f64>> = cx
            .ref_cycles(side)
            .iter()
            .filter_map(|c| normalise(time, &ys, c))
            .collect();
        out.push(curve_from_cycles(
            name.to_string(),
            pretty(name),
            kind,
            side,
            unit,
            cycles,
        ));
    }
    out
}

/// Mean and SD (n − 1) per point of time-normalised cycles.
pub fn curve_from_cycles(
    key: String,
    label: String,
    kind: CurveKind,
    side: Side,
    unit: String,
    cycles: Vec<Vec<f64>>,
) -> Curve {
    let n = cycles.len();
    let mut mean = vec![nan(); N_POINTS];
    let mut sd = vec![nan(); N_POINTS];
    if n > 0 {
        for p in 0..N_POINTS {
            let st = Stat::of(cycles.iter().map(|c| c[p]).collect());
            mean[p] = st.mean;
            sd[p] = st.sd;
        }
    }
    Curve {
        key,
        label,
        kind,
        side,
        unit,
        cycles,
        mean,
        sd,
        normative_mean: Vec::new(),
        normative_sd: Vec::new(),
    }
}

/// ROM per cycle (max − min) of a column over the reference cycles of a side.
fn rom(cx: &Ctx, t: &Table, col: &str, side: Side, k: f64) -> Vec<f64> {
    let (Some(time), Some(y)) = (t.get("time_s"), t.get(col)) else {
        return Vec::new();
    };
    cx.ref_cycles(side)
        .iter()
        .map(|c| match normalise(time, y, c) {
            // extrema over the samples inside the cycle and the interpolated ends
            Some(v) => {
                let mut lo = v.iter().cloned().fold(f64::INFINITY, f64::min);
                let mut hi = v.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
                for (ti, yi) in time.iter().zip(y) {
                    if *ti >= c.start_s && *ti <= c.end_s && yi.is_finite() {
                        lo = lo.min(*yi);
                        hi = hi.max(*yi);
                    }
                }
                k * (hi - lo)
            }
            None => nan(),
        })
        .collect()
}

fn joint_parameters(cx: &Ctx, out: &mut ParamList, curves: &mut Vec<Curve>) {
    let bwh = cx.trial.mass_kg * GRAVITY * cx.trial.height_m;
    if let Some(a) = &cx.trial.joint_angles {
        let ang_scale = |c: &str| {
            if is_translation(c) {
                (1.0, "m".to_string())
            } else {
                (180.0 / std::f64::consts::PI, "deg".to_string())
            }
        };
        let mut ac = curves_of(cx, a, CurveKind::Angle, &ang_scale, &|_| true);
        if let Some(n) = &cx.cfg.normative {
            for c in &mut ac {
                if let Some(nc) = n.curve(&c.key) {
                    c.normative_mean = nc.mean.clone();
                    c.normative_sd = if nc.sd.is_empty() {
                        vec![0.0; nc.mean.len()]
                    } else {
                        nc.sd.clone()
                    };
                }
            }
        }
        curves.extend(ac);
        // ROM, bilateral where both sides are listed and present
        let mut done = Vec::new();
        for c in &cx.cfg.rom_coordinates {
            let base = base_name(c);
            if done.contains(&base.to_string()) {
                continue;
            }
            let (k, unit) = ang_scale(c);
            let unit = if unit == "m" { "cm".to_string() } else { unit };
            let k = if is_translation(c) { 100.0 } else { k };
            let (l, r) = (format!("{base}_l"), format!("{base}_r"));
            let listed = |n: &str| cx.cfg.rom_coordinates.iter().any(|x| x == n);
            if base != c.as_str() && listed(&l) && listed(&r) && a.get(&l).is_some() && a.get(&r).is_some() {
                out.bilateral(
                    &format!("rom_{base}"),
                    &format!("ROM {}", pretty(base).to_lowercase()),
                    &unit,
                    "kinematic",
                    &format!("Range of motion (max − min over the cycle) of coordinate {base}_l / {base}_r."),
                    rom(cx, a, &l, Side::Left, k),
                    rom(cx, a, &r, Side::Right, k),
                );
                done.push(base.to_string());
            } else if a.get(c).is_some() {
                let side = Side::of_name(c);
                out.single(
                    &format!("rom_{c}"),
                    &format!("ROM {}", pretty(c).to_lowercase()),
                    &unit,
                    "kinematic",
                    &format!("Range of motion (max − min over the cycle) of coordinate {c}."),
                    rom(cx, a, c, side, k),
                );
            }
        }
    }
    if let Some(tq) = &cx.trial.joint_torques {
        if !(bwh > 0.0) {
            return;
        }
        let k = 100.0 / bwh;
        let wanted = |c: &str| {
            c.ends_with("_moment")
                && (cx.cfg.torque_coordinates.is_empty()
                    || cx
                        .cfg
                        .torque_coordinates
                        .iter()
                        .any(|w| c.strip_suffix("_moment") == Some(w.as_str())))
        };
        curves.extend(curves_of(cx, tq, CurveKind::Torque, &|_| (k, "%BW·H".into()), &wanted));
        let time = tq.get("time_s").unwrap_or(&[]);
        let peak = |col: &str, side: Side| -> Vec<f64> {
            let y = tq.get(col).unwrap_or(&[]);
            cx.ref_cycles(side)
                .iter()
                .map(|c| {
                    let v: Vec<f64> = time
                        .iter()
                        .zip(y)
                        .filter(|(t, v)| **t >= c.start_s && **t <= c.end_s && v.is_finite())
                        .map(|(_, v)| v.abs() * k)
                        .collect();
                    if v.is_empty() {
                        nan()
                    } else {
                        v.iter().cloned().fold(0.0, f64::max)
                    }
                })
                .collect()
        };
        let mut done = Vec::new();
        for (name, _) in tq.columns() {
            if !wanted(name) {
                continue;
            }
            let coord = name.strip_suffix("_moment").unwrap();
            let base = base_name(coord);
            if done.contains(&base.to_string()) {
                continue;
            }
            let (l, r) = (format!("{base}_l_moment"), format!("{base}_r_moment"));
            if base != coord && tq.get(&l).is_some() && tq.get(&r).is_some() {
                out.bilateral(
                    &format!("peak_torque_{base}"),
                    &format!("Peak {} torque", pretty(base).to_lowercase()),
                    "%BW·H",
                    "kinetic",
                    &format!("Maximum |{base} moment| over the cycle, in % of body weight × height."),
                    peak(&l, Side::Left),
                    peak(&r, Side::Right),
                );
                done.push(base.to_string());
            } else {
                out.single(
                    &format!("peak_torque_{coord}"),
                    &format!("Peak {} torque", pretty(coord).to_lowercase()),
                    "%BW·H",
                    "kinetic",
                    &format!("Maximum |{coord} moment| over the cycle, in % of body weight × height."),
                    peak(name, Side::of_name(coord)),
                );
            }
        }
    }
}

fn force_parameters(cx: &Ctx, out: &mut ParamList, curves: &mut Vec<Curve>) {
    let Some(f) = &cx.forces else { return };
    let Some(time) = f.get("time_s") else { return };
    let bw = cx.trial.mass_kg * GRAVITY;
    if !(bw > 0.0) {
        return;
    }
    let va = cx.cfg.vertical_axis;
    let axes = ["fx", "fy", "fz"];
    for el in [Element::Foot, Element::Crutch] {
        let mut peaks: [Vec<f64>; 2] = Default::default();
        let mut any = false;
        for s in [Side::Left, Side::Right] {
            let name = element_name(el, s);
            let cols: Option<Vec<&[f64]>> = axes.iter().map(|a| f.get(&format!("{name}.{a}"))).collect();
            let Some(cols) = cols else { continue };
            any = true;
            let contact = cx.contact(el, s);
            // in swing the force is zero by definition (plates leave it NaN there)
            let comp = |dir: V3| -> Vec<f64> {
                (0..time.len())
                    .map(|i| {
                        let v = [cols[0][i], cols[1][i], cols[2][i]];
                        if !finite(v) {
                            if contact.is_some_and(|iv| !events::in_contact(iv, time[i])) {
                                0.0
                            } else {
                                nan()
                            }
                        } else {
                            100.0 * dot(v, dir) / bw
                        }
                    })
                    .collect()
            };
            let vert = comp(cx.frame.vertical);
            for c in cx.ref_cycles(s) {
                let v: Vec<f64> = time
                    .iter()
                    .zip(&vert)
                    .filter(|(t, v)| **t >= c.start_s && **t <= c.end_s && v.is_finite())
                    .map(|(_, v)| *v)
                    .collect();
                let measured_stance = contact.is_none_or(|iv| {
                    time.iter()
                        .zip(cols[va])
                        .any(|(t, v)| *t >= c.start_s && *t <= c.end_s && v.is_finite() && events::in_contact(iv, *t))
                });
                peaks[sidx(s)].push(if v.is_empty() || !measured_stance {
                    nan()
                } else {
                    v.iter().cloned().fold(f64::NEG_INFINITY, f64::max)
                });
            }
            let el_label = if el == Element::Foot { "foot" } else { "crutch" };
            for (comp_name, dir, what) in [
                ("vertical", cx.frame.vertical, "vertical"),
                ("ap", cx.frame.forward, "anterior-posterior"),
                ("ml", cx.frame.lateral, "medio-lateral"),
            ] {
                let y = if comp_name == "vertical" {
                    vert.clone()
                } else {
                    comp(dir)
                };
                let cycles: Vec<Vec<f64>> = cx.ref_cycles(s).iter().filter_map(|c| normalise(time, &y, c)).collect();
                curves.push(curve_from_cycles(
                    format!("{name}.{comp_name}"),
                    format!(
                        "{} {el_label} {what} force ({})",
                        if s == Side::Left { "Left" } else { "Right" },
                        s.letter()
                    ),
                    CurveKind::Force,
                    s,
                    "%BW".into(),
                    cycles,
                ));
            }
        }
        if any {
            let [l, r] = peaks;
            let (k, n) = if el == Element::Foot {
                ("peak_force_foot", "Peak foot normal force")
            } else {
                ("peak_force_crutch", "Peak crutch normal force")
            };
            out.bilateral(k, n, "%BW", "kinetic", "Maximum vertical (normal) ground reaction over the cycle, in % body weight (cycles whose stance was not measured are left out).", l, r);
        }
    }
}

fn gps(cx: &Ctx, norm: &crate::config::Normative) -> Option<Gps> {
    let a = cx.trial.joint_angles.as_ref()?;
    let time = a.get("time_s")?;
    let mut map = Vec::new();
    for c in &cx.cfg.gps_coordinates {
        let side = Side::of_name(c);
        if side == Side::None {
            continue;
        }
        // pelvis (unsided in OpenSim) is scored over each side's cycles, as in Baker 2009
        let col = if a.get(c).is_some() { c.as_str() } else { base_name(c) };
        let (Some(y), Some(nc)) = (a.get(col), norm.curve(c)) else {
            continue;
        };
        let nm: Vec<f64> = if nc.mean.len() == 101 {
            nc.mean.iter().step_by(2).copied().collect()
        } else {
            nc.mean.clone()
        };
        let k = if is_translation(col) {
            1.0
        } else {
            180.0 / std::f64::consts::PI
        };
        let ys: Vec<f64> = y.iter().map(|v| v * k).collect();
        let per: Vec<f64> = cx.side_cycles[sidx(side)]
            .iter()
            .filter_map(|cy| normalise(time, &ys, cy))
            .map(|v| (v.iter().step_by(2).zip(&nm).map(|(x, m)| (x - m).powi(2)).sum::<f64>() / nm.len() as f64).sqrt())
            .collect();
        if per.is_empty() {
            continue;
        }
        map.push(Gvs {
            coordinate: c.clone(),
            side,
            value: per.iter().sum::<f64>() / per.len() as f64,
            n_cycles: per.len(),
        });
    }
    if map.is_empty() {
        return None;
    }
    let rms = |v: Vec<f64>| {
        if v.is_empty() {
            nan()
        } else {
            (v.iter().map(|x| x * x).sum::<f64>() / v.len() as f64).sqrt()
        }
    };
    Some(Gps {
        normative: norm.name.clone(),
        left: rms(map.iter().filter(|g| g.side == Side::Left).map(|g| g.value).collect()),
        right: rms(map.iter().filter(|g| g.side == Side::Right).map(|g| g.value).collect()),
        overall: rms(map.iter().map(|g| g.value).collect()),
        map,
    })
}

fn placements(cx: &Ctx) -> Vec<Placement> {
    let mut out = Vec::new();
    let fr = &cx.frame;
    let p2 = |p: V3| [fr.fwd(p), fr.lat(p)];
    for s in [Side::Left, Side::Right] {
        if let Some(iv) = cx.contact(Element::Foot, s) {
            for &(a, b) in iv {
                if !(a.is_finite() && b.is_finite()) {
                    continue;
                }
                let t = 0.5 * (a + b);
                if let Some(h) = cx.heel(s, t) {
                    let toe = cx.marker(cx.cfg.markers.toe(s), t).map(p2);
                    out.push(Placement {
                        element: Element::Foot,
                        side: s,
                        time_s: t,
                        point: p2(h),
                        toe,
                    });
                }
            }
        }
        if let Some(iv) = cx.contact(Element::Crutch, s) {
            for &(a, b) in iv {
                if !(a.is_finite() && b.is_finite()) {
                    continue;
                }
                let t = 0.5 * (a + b);
                if let Some(h) = cx.tip(s, t) {
                    out.push(Placement {
                        element: Element::Crutch,
                        side: s,
                        time_s: t,
                        point: p2(h),
                        toe: None,
                    });
                }
            }
        }
    }
    out.sort_by(|a, b| a.time_s.partial_cmp(&b.time_s).unwrap());
    out
}
