//! The parametric walker and the session it produces.

use std::f64::consts::PI;

use gaitlab_mocap::{AnalogData, Capture, Event, ForcePlate, MarkerData, PlateData};
use gaitlab_table::Table;

use crate::rng::Rng;

pub const GRAVITY: f64 = 9.80665;

/// Gait parameters of the walker (SI units).
#[derive(Clone, Debug)]
pub struct WalkParams {
    pub speed_m_s: f64,
    pub cycle_s: f64,
    /// Stance fraction of the cycle.
    pub stance: f64,
    pub step_width_m: f64,
    pub swing_lift_m: f64,
    pub mass_kg: f64,
}

impl WalkParams {
    pub fn stride_m(&self) -> f64 {
        self.speed_m_s * self.cycle_s
    }
}

/// Noise and artefacts added to the measured streams.
#[derive(Clone, Debug)]
pub struct NoiseParams {
    pub marker_sd_m: f64,
    pub plate_force_sd_n: f64,
    pub loadcell_sd: f64,
}

#[derive(Clone, Debug)]
pub struct SynthTrial {
    pub name: String,
    /// `static` or `walk`.
    pub kind: &'static str,
    pub condition: String,
    pub devices: Vec<&'static str>,
    pub capture: Capture,
    /// Raw crutch channels on the logger's clock (`time_s`, `r_crutch.ch1..3`, `l_crutch.ch1..3`).
    pub loadcell: Option<Table>,
    pub loadcell_rate_hz: f64,
    pub truth: Truth,
}

#[derive(Clone, Debug, Default)]
pub struct Truth {
    /// True foot strike / foot off times (s, marker clock).
    pub events: Vec<Event>,
    /// Ground reaction on each foot, lab frame: `time_s`, `left.fx..fz`, `left.copx..copz`,
    /// `right.*`, at the marker rate.
    pub foot_grf: Table,
    /// Logger time + offset = marker time.
    pub loadcell_clock_offset_s: f64,
    /// Raw channel = `loadcell_matrix` · tip force in the crutch frame + `loadcell_offset`.
    pub loadcell_matrix: [[f64; 3]; 3],
    pub loadcell_offset: [f64; 3],
    pub params: Option<WalkParams>,
    // ---- model-driven generator ([`crate::model_session`]); empty for the kinematic walker
    /// Built-in model the truth kinematics belong to (`builtin:fullbody?variant=...`).
    pub model: String,
    /// `p_lab = lab_from_model · p_model` (model: OpenSim y up; lab: z up).
    pub lab_from_model: [[f64; 3]; 3],
    /// Generalised coordinates, speeds, accelerations at the marker frames (`time_s` + the
    /// model's DOF names; rad, m).
    pub q: Table,
    pub qd: Table,
    pub qdd: Table,
    /// Loads per contact element (`left_foot`, `right_foot`, `left_crutch`, `right_crutch`) at
    /// the marker frames, lab frame: `<e>.fx|fy|fz` ground reaction on the subject (N),
    /// `<e>.px|py|pz` centre of pressure / tip contact point (m, NaN off contact),
    /// `<e>.mx|my|mz` free moment (N·m), `<e>.plate` plate number carrying it (0: none).
    pub loads: Table,
    pub motion: Option<crate::motion::MotionParams>,
    pub load_stats: Option<crate::loads::LoadStats>,
    /// Per-crutch load-cell transforms (right first); `loadcell_matrix/offset` repeat the right one.
    pub crutch_cells: Vec<crate::session::CrutchCell>,
    /// Calibration trial: crutch pose per frame (`<c>.rIJ` crutch-to-lab rotation, `<c>.ox|oy|oz` tip origin).
    pub crutch_pose: Table,
    pub crutch_height_m: f64,
}

#[derive(Clone, Debug)]
pub struct SynthSession {
    pub subject_id: String,
    pub mass_kg: f64,
    pub height_m: f64,
    pub trials: Vec<SynthTrial>,
}

pub const MARKER_RATE_HZ: f64 = 100.0;
pub const ANALOG_RATE_HZ: f64 = 1000.0;
pub const LOADCELL_RATE_HZ: f64 = 80.0;

pub const MARKERS: [&str; 14] = [
    "LASI", "RASI", "LPSI", "RPSI", "LKNE", "RKNE", "LANK", "RANK", "LHEE", "RHEE", "LTOE", "RTOE", "C7", "CLAV",
];

/// State of one foot at time t: heel position, and whether it is in stance.
struct FootState {
    heel: [f64; 3],
    toe: [f64; 3],
    stance: bool,
    /// Fraction of stance elapsed (0..1) when in stance.
    tau: f64,
}

/// Phase offset of each foot's heel strike in the cycle: right at 0, left at 0.5.
fn foot(p: &WalkParams, side_left: bool, t: f64, x0: f64) -> FootState {
    let off = if side_left { 0.5 } else { 0.0 };
    let u = t / p.cycle_s - off;
    let k = u.floor();
    let phi = u - k;
    let stride = p.stride_m();
    // heel position at the strike of cycle k
    let base_x = x0 + k * stride + off * stride;
    let y = if side_left {
        p.step_width_m / 2.0
    } else {
        -p.step_width_m / 2.0
    };
    let (x, lift, stance, tau) = if phi < p.stance {
        (base_x, 0.0, true, phi / p.stance)
    } else {
        let s = (phi - p.stance) / (1.0 - p.stance);
        let x = base_x + stride * (s - (2.0 * PI * s).sin() / (2.0 * PI));
        (x, p.swing_lift_m * (PI * s).sin(), false, 0.0)
    };
    FootState {
        heel: [x, y, 0.03 + lift],
        toe: [x + 0.20, y, 0.02 + 0.8 * lift],
        stance,
        tau,
    }
}

/// Ground reaction on a stance foot (lab frame) and its centre of pressure.
fn stance_grf(p: &WalkParams, f: &FootState) -> ([f64; 3], [f64; 3]) {
    if !f.stance {
        return ([0.0; 3], [f64::NAN; 3]);
    }
    let bw = p.mass_kg * GRAVITY;
    let s = f.tau;
    // double hump, scaled so that both feet together carry the body weight on average over a
    // cycle (vertical impulse balance): mean of the shape over stance is 0.95·2/π + 0.25·2/(3π)
    let shape_mean = 0.95 * 2.0 / PI + 0.25 * 2.0 / (3.0 * PI);
    let k = 1.0 / (2.0 * p.stance * shape_mean);
    let fz = k * bw * (0.95 * (PI * s).sin() + 0.25 * (3.0 * PI * s).sin()).max(0.0);
    let fx = -0.18 * bw * (2.0 * PI * s).sin() * (PI * s).sin();
    let fy = if f.heel[1] > 0.0 { -0.04 } else { 0.04 } * bw * (PI * s).sin();
    let cop = [f.heel[0] - 0.02 + 0.24 * s, f.heel[1], 0.0];
    ([fx, fy, fz], cop)
}

/// A rectangular plate, 0.6 m (x) by 0.4 m (y), surface at z = 0, centred at `(cx, cy)`.
/// Plate axes: x_p = +x, y_p = −y, z_p = −z (into the floor), transducer origin at the surface
/// centre (ORIGIN = 0). Channels: type 2 (Fx Fy Fz Mx My Mz in the plate frame: the ground
/// reaction on the subject and its moment about the transducer origin, as real plates read).
pub fn plate(cx: f64, cy: f64, first_channel: usize) -> ForcePlate {
    plate_sized(cx, cy, 0.3, first_channel)
}

/// A type-2 plate 2·`hx` long (x) and 0.4 m wide centred at (cx, cy) on the floor.
pub fn plate_sized(cx: f64, cy: f64, hx: f64, first_channel: usize) -> ForcePlate {
    let hy = 0.2;
    // C3D corner order: (+x_p,+y_p), (−x_p,+y_p), (−x_p,−y_p), (+x_p,−y_p)
    let c = |sx: f64, sy: f64| [cx + sx * hx, cy - sy * hy, 0.0];
    ForcePlate {
        plate_type: 2,
        corners_m: [c(1.0, 1.0), c(-1.0, 1.0), c(-1.0, -1.0), c(1.0, -1.0)],
        origin_m: [0.0, 0.0, 0.0],
        channels: (first_channel..first_channel + 6).collect(),
        cal_matrix: vec![],
    }
}

/// Type-2 channel values for a ground reaction `grf` (on the subject, lab frame) acting at
/// `cop` (lab, on the surface) with free moment `tz` about the vertical, for [`plate`].
pub fn type2_channels(pl: &ForcePlate, grf: [f64; 3], cop: [f64; 3], tz: f64) -> [f64; 6] {
    let c = pl.centre_m();
    // As real plates' channels read (and ezc3d/gaitlab interpret them): the ground reaction on
    // the subject and its moment about the transducer origin, in plate axes, so the lab-frame
    // vertical force comes out positive (upward) during stance.
    let f = grf;
    let r = if cop[0].is_finite() {
        [cop[0] - c[0], cop[1] - c[1], cop[2] - c[2]]
    } else {
        [0.0; 3]
    };
    let m = [
        r[1] * f[2] - r[2] * f[1],
        r[2] * f[0] - r[0] * f[2],
        r[0] * f[1] - r[1] * f[0] + tz,
    ];
    // lab -> plate axes (x_p = x, y_p = -y, z_p = -z)
    [f[0], -f[1], -f[2], m[0], -m[1], -m[2]]
}

fn pelvis(p: &WalkParams, t: f64, x0: f64) -> [f64; 3] {
    [
        x0 + p.speed_m_s * t + 0.1,
        0.0,
        0.95 + 0.02 * (4.0 * PI * t / p.cycle_s).cos(),
    ]
}

fn add(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}

fn mid(a: [f64; 3], b: [f64; 3], w: f64) -> [f64; 3] {
    [
        a[0] + w * (b[0] - a[0]),
        a[1] + w * (b[1] - a[1]),
        a[2] + w * (b[2] - a[2]),
    ]
}

fn marker_frame(p: &WalkParams, t: f64, x0: f64, standing: bool) -> Vec<[f64; 3]> {
    let (l, r) = if standing {
        let y = p.step_width_m / 2.0;
        let st = |y: f64| FootState {
            heel: [x0, y, 0.03],
            toe: [x0 + 0.2, y, 0.02],
            stance: true,
            tau: 0.5,
        };
        (st(y), st(-y))
    } else {
        (foot(p, true, t, x0), foot(p, false, t, x0))
    };
    let pc = if standing {
        [x0 + 0.1, 0.0, 0.95]
    } else {
        pelvis(p, t, x0)
    };
    let lhip = add(pc, [0.0, 0.09, -0.08]);
    let rhip = add(pc, [0.0, -0.09, -0.08]);
    let lank = add(l.heel, [0.05, 0.0, 0.05]);
    let rank = add(r.heel, [0.05, 0.0, 0.05]);
    let lkne = add(mid(lhip, lank, 0.5), [0.04, 0.03, 0.0]);
    let rkne = add(mid(rhip, rank, 0.5), [0.04, -0.03, 0.0]);
    vec![
        add(pc, [0.12, 0.12, 0.05]),
        add(pc, [0.12, -0.12, 0.05]),
        add(pc, [-0.08, 0.05, 0.07]),
        add(pc, [-0.08, -0.05, 0.07]),
        lkne,
        rkne,
        lank,
        rank,
        l.heel,
        r.heel,
        l.toe,
        r.toe,
        add(pc, [-0.06, 0.0, 0.55]),
        add(pc, [0.09, 0.0, 0.42]),
    ]
}

/// One trial: markers at 100 Hz, two plates at 1000 Hz, truth.
pub fn walk_trial(
    name: &str,
    p: &WalkParams,
    duration_s: f64,
    noise: &NoiseParams,
    rng: &mut Rng,
    standing: bool,
) -> SynthTrial {
    let n = (duration_s * MARKER_RATE_HZ).round() as usize + 1;
    let na = (n - 1) * (ANALOG_RATE_HZ / MARKER_RATE_HZ) as usize + (ANALOG_RATE_HZ / MARKER_RATE_HZ) as usize;
    // Start so that a left heel strike happens at about 0.4 s ahead of plate 1's centre.
    let x0 = -1.5;
    let t_left = 0.5 * p.cycle_s + p.cycle_s; // a left strike at t = 1.5 cycles
    let xl = foot(p, true, t_left + 1e-9, x0).heel[0];
    let plates = if standing {
        vec![plate(x0 + 0.1, 0.0, 0), plate(x0 + 1.5, 0.0, 6)]
    } else {
        vec![plate(xl + 0.1, 0.0, 0), plate(xl + p.stride_m() / 2.0 + 0.1, 0.0, 6)]
    };

    // markers
    let mut xyz = Vec::with_capacity(n * MARKERS.len());
    for f in 0..n {
        let t = f as f64 / MARKER_RATE_HZ;
        for m in marker_frame(p, t, x0, standing) {
            xyz.push([
                m[0] + noise.marker_sd_m * rng.normal(),
                m[1] + noise.marker_sd_m * rng.normal(),
                m[2] + noise.marker_sd_m * rng.normal(),
            ]);
        }
    }
    let nm = MARKERS.len();
    if !standing && n > 200 {
        // a few gaps: two short ones (filled by sync) and one long one (left as NaN)
        for (marker, start, len) in [(4usize, 60usize, 4usize), (11, 120, 6), (13, 150, 25)] {
            for f in start..(start + len).min(n) {
                xyz[f * nm + marker] = [f64::NAN; 3];
            }
        }
    }
    let markers = MarkerData {
        rate_hz: MARKER_RATE_HZ,
        start_time_s: 0.0,
        labels: MARKERS.iter().map(|s| s.to_string()).collect(),
        n_frames: n,
        xyz_m: xyz,
    };

    // plates and foot truth
    let mut samples = vec![Vec::with_capacity(na); 12];
    let mut truth_cols: Vec<Vec<f64>> = vec![Vec::with_capacity(n); 13];
    let bw = p.mass_kg * GRAVITY;
    for i in 0..na {
        let t = i as f64 / ANALOG_RATE_HZ;
        let feet = if standing {
            let y = p.step_width_m / 2.0;
            let st = |y: f64| FootState {
                heel: [x0, y, 0.03],
                toe: [x0 + 0.2, y, 0.02],
                stance: true,
                tau: 0.5,
            };
            [st(y), st(-y)]
        } else {
            [foot(p, true, t, x0), foot(p, false, t, x0)]
        };
        let mut loads = Vec::new();
        for ft in &feet {
            let (g, c) = if standing {
                ([0.0, 0.0, bw / 2.0], [ft.heel[0] + 0.07, ft.heel[1], 0.0])
            } else {
                stance_grf(p, ft)
            };
            loads.push((g, c));
        }
        for (pi, pl) in plates.iter().enumerate() {
            let mut ch = [0.0; 6];
            for (g, c) in &loads {
                if c[0].is_finite() && inside(pl, *c) {
                    let v = type2_channels(pl, *g, *c, 0.0);
                    for k in 0..6 {
                        ch[k] += v[k];
                    }
                }
            }
            for k in 0..6 {
                let sd = if k < 3 {
                    noise.plate_force_sd_n
                } else {
                    noise.plate_force_sd_n * 0.05
                };
                samples[pi * 6 + k].push(ch[k] + sd * rng.normal());
            }
        }
        if i % 10 == 0 && truth_cols[0].len() < n {
            truth_cols[0].push(t);
            for (s, (g, c)) in loads.iter().enumerate() {
                for k in 0..3 {
                    truth_cols[1 + s * 6 + k].push(g[k]);
                    truth_cols[4 + s * 6 + k].push(c[k]);
                }
            }
        }
    }
    let mut labels = Vec::new();
    for pi in 1..=2 {
        for c in ["Fx", "Fy", "Fz", "Mx", "My", "Mz"] {
            labels.push(format!("{c}{pi}"));
        }
    }
    let units = (0..12)
        .map(|k| if k % 6 < 3 { "N".to_string() } else { "N.m".to_string() })
        .collect();
    let analogs = AnalogData {
        rate_hz: ANALOG_RATE_HZ,
        start_time_s: 0.0,
        labels,
        units,
        samples,
    };

    let mut foot_grf = Table::new();
    let names = [
        "time_s",
        "left.fx",
        "left.fy",
        "left.fz",
        "left.copx",
        "left.copy",
        "left.copz",
        "right.fx",
        "right.fy",
        "right.fz",
        "right.copx",
        "right.copy",
        "right.copz",
    ];
    for (nme, col) in names.iter().zip(truth_cols) {
        foot_grf.push(*nme, col).expect("same length");
    }

    let mut events = Vec::new();
    if !standing {
        for (side, off) in [("Left", 0.5), ("Right", 0.0)] {
            let mut k = -1.0f64;
            loop {
                let ts = (k + off) * p.cycle_s;
                if ts > duration_s {
                    break;
                }
                let to = ts + p.stance * p.cycle_s;
                if ts >= 0.0 {
                    events.push(Event {
                        label: "Foot Strike".into(),
                        context: side.into(),
                        time_s: ts,
                        source: "truth".into(),
                    });
                }
                if to >= 0.0 && to <= duration_s {
                    events.push(Event {
                        label: "Foot Off".into(),
                        context: side.into(),
                        time_s: to,
                        source: "truth".into(),
                    });
                }
                k += 1.0;
            }
        }
        events.sort_by(|a, b| a.time_s.partial_cmp(&b.time_s).unwrap());
    }

    let capture = Capture {
        markers,
        analogs,
        plates,
        plate_data: PlateData::default(),
        events: Vec::new(),
        warnings: Vec::new(),
    };
    SynthTrial {
        name: name.into(),
        kind: if standing { "static" } else { "walk" },
        condition: String::new(),
        devices: vec![],
        capture,
        loadcell: None,
        loadcell_rate_hz: LOADCELL_RATE_HZ,
        truth: Truth {
            events,
            foot_grf,
            params: Some(p.clone()),
            ..Default::default()
        },
    }
}

fn inside(pl: &ForcePlate, p: [f64; 3]) -> bool {
    let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
    for c in &pl.corners_m {
        for k in 0..2 {
            lo[k] = lo[k].min(c[k]);
            hi[k] = hi[k].max(c[k]);
        }
    }
    (0..2).all(|k| p[k] >= lo[k] && p[k] <= hi[k])
}

/// Add an instrumented-crutch logger: each crutch's tip load follows the opposite foot's
/// swing (a four-point pattern) with a peak of 15 % body weight, mapped to raw channels by a
/// known matrix and offset, sampled at 80 Hz on a clock `offset_s` behind the markers.
pub fn add_loadcell(trial: &mut SynthTrial, p: &WalkParams, offset_s: f64, noise: &NoiseParams, rng: &mut Rng) {
    let a = [
        [0.0021, 0.0001, -0.00005],
        [0.00008, 0.0019, 0.0001],
        [0.00002, -0.00006, 0.0008],
    ];
    let b = [0.012, -0.008, 0.02];
    let duration = (trial.capture.markers.n_frames - 1) as f64 / MARKER_RATE_HZ;
    // logger starts 0.3 s before the markers and stops 0.3 s after (on the marker clock)
    let t_start_marker = -0.3;
    let n = ((duration + 0.6) * LOADCELL_RATE_HZ).floor() as usize;
    let bw = p.mass_kg * GRAVITY;
    let mut cols: Vec<Vec<f64>> = vec![Vec::with_capacity(n); 7];
    for i in 0..n {
        let t_logger = t_start_marker - offset_s + i as f64 / LOADCELL_RATE_HZ;
        let t = t_logger + offset_s;
        cols[0].push(t_logger);
        for (ci, left) in [(0usize, false), (1usize, true)] {
            // right crutch loaded while the left foot swings, and vice versa
            let other = foot(p, !left, t, -1.5);
            let fz = if other.stance {
                0.0
            } else {
                0.15 * bw * (PI * swing_fraction(p, !left, t)).sin()
            };
            let f_local = [0.02 * fz, -0.01 * fz, fz];
            for r in 0..3 {
                let raw = a[r][0] * f_local[0] + a[r][1] * f_local[1] + a[r][2] * f_local[2] + b[r];
                cols[1 + ci * 3 + r].push(raw + noise.loadcell_sd * rng.normal());
            }
        }
    }
    let mut t = Table::new();
    let names = [
        "time_s",
        "r_crutch.ch1",
        "r_crutch.ch2",
        "r_crutch.ch3",
        "l_crutch.ch1",
        "l_crutch.ch2",
        "l_crutch.ch3",
    ];
    for (nme, c) in names.iter().zip(cols) {
        t.push(*nme, c).expect("same length");
    }
    trial.loadcell = Some(t);
    trial.truth.loadcell_clock_offset_s = offset_s;
    trial.truth.loadcell_matrix = a;
    trial.truth.loadcell_offset = b;
}

fn swing_fraction(p: &WalkParams, left: bool, t: f64) -> f64 {
    let off = if left { 0.5 } else { 0.0 };
    let u = t / p.cycle_s - off;
    let phi = u - u.floor();
    ((phi - p.stance) / (1.0 - p.stance)).clamp(0.0, 1.0)
}

/// The demo session: a static trial, a normal walk and a crutch walk with load cells.
pub fn demo_session(seed: u64) -> SynthSession {
    let mut rng = Rng::new(seed);
    let mass = 55.0 + rng.range(-5.0, 5.0);
    let height = 1.62 + rng.range(-0.05, 0.05);
    let normal = WalkParams {
        speed_m_s: 1.2 + rng.range(-0.1, 0.1),
        cycle_s: 1.1 + rng.range(-0.05, 0.05),
        stance: 0.6,
        step_width_m: 0.18,
        swing_lift_m: 0.10,
        mass_kg: mass,
    };
    let crutch = WalkParams {
        speed_m_s: 0.6,
        cycle_s: 1.8,
        stance: 0.7,
        ..normal.clone()
    };
    let noise = NoiseParams {
        marker_sd_m: 0.0005,
        plate_force_sd_n: 1.0,
        loadcell_sd: 0.0002,
    };
    let mut st = walk_trial("static", &normal, 2.0, &noise, &mut rng, true);
    st.condition = "standing".into();
    let mut w = walk_trial("walk_normal", &normal, 4.0, &noise, &mut rng, false);
    w.condition = "shoes".into();
    let mut c = walk_trial("walk_crutch", &crutch, 6.0, &noise, &mut rng, false);
    c.condition = "PASS".into();
    c.devices = vec!["crutches", "orthoses"];
    let offset = 0.1 + rng.range(0.0, 0.1);
    add_loadcell(&mut c, &crutch, offset, &noise, &mut rng);
    SynthSession {
        subject_id: format!("demo{seed:02}"),
        mass_kg: mass,
        height_m: height,
        trials: vec![st, w, c],
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stance_feet_do_not_slide_and_swing_feet_do() {
        let p = WalkParams {
            speed_m_s: 1.2,
            cycle_s: 1.1,
            stance: 0.6,
            step_width_m: 0.18,
            swing_lift_m: 0.1,
            mass_kg: 60.0,
        };
        let a = foot(&p, false, 0.1, 0.0);
        let b = foot(&p, false, 0.5, 0.0);
        assert!(a.stance && b.stance);
        assert_eq!(a.heel, b.heel);
        let c = foot(&p, false, 0.9, 0.0);
        assert!(!c.stance && c.heel[2] > 0.03);
        // one stride per cycle
        let d = foot(&p, false, 0.1 + 1.1, 0.0);
        assert!((d.heel[0] - a.heel[0] - p.stride_m()).abs() < 1e-12);
    }

    #[test]
    fn vertical_impulse_over_a_cycle_balances_weight() {
        // the two feet together carry the body weight on average over a cycle
        let p = WalkParams {
            speed_m_s: 1.2,
            cycle_s: 1.1,
            stance: 0.6,
            step_width_m: 0.18,
            swing_lift_m: 0.1,
            mass_kg: 60.0,
        };
        let n = 11000;
        let mut imp = 0.0;
        for i in 0..n {
            let t = i as f64 / n as f64 * p.cycle_s;
            for left in [true, false] {
                imp += stance_grf(&p, &foot(&p, left, t, 0.0)).0[2] / n as f64;
            }
        }
        let bw = p.mass_kg * GRAVITY;
        assert!((imp / bw - 1.0).abs() < 1e-3, "{}", imp / bw);
    }
}
