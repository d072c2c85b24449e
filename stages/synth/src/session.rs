//! The model-driven session: static trial, crutch calibration, crutch-orthosis walks (PASS,
//! ACT40, ACT60; four-point alternating) and a normal walk, each with its ground truth.
//!
//! Lab frame: z up, x along the walk, y to the left; `p_lab = LAB_FROM_MODEL · p_model` (model
//! = OpenSim y up, z right). Plates: the two 0.6 × 0.4 m type-2 plates of [`crate::plate`], side
//! by side (y ∈ [0, 0.4] and [−0.4, 0]), so each foot lands on its own plate; in the orthosis
//! walks the crutch tips (0.30 m from the midline) land on them too.

use gaitlab_body::{
    builtin::fullbody, forward_kinematics, marker_positions, CrutchAttach, CrutchSpec, MarkerDef, Model, OrthosisSpec,
    VariantSpec, Workspace,
};
use gaitlab_mocap::{AnalogData, Capture, Event, ForcePlate, MarkerData, PlateData};
use gaitlab_table::Table;
use nalgebra::{Matrix3, Vector3};

use crate::loads::{consistent_loads, ElementLoad, LoadStats};
use crate::motion::{
    quintic, solve_motion, to_lab, GaitPattern, Limb, MotionFrames, MotionParams, Orthosis, LAB_FROM_MODEL,
};
use crate::rng::Rng;
use crate::{
    plate, plate_sized, SynthError, SynthSession, SynthTrial, Truth, ANALOG_RATE_HZ, GRAVITY, LOADCELL_RATE_HZ,
    MARKER_RATE_HZ,
};

/// One trial of a [`SessionSpec`].
#[derive(Clone, Debug, PartialEq)]
pub enum TrialKind {
    Static,
    CrutchCalibration { holds: usize },
    Walk(MotionParams),
}

#[derive(Clone, Debug, PartialEq)]
pub struct TrialSpec {
    pub name: String,
    pub condition: String,
    pub kind: TrialKind,
    pub duration_s: f64,
}

#[derive(Clone, Debug, PartialEq)]
pub struct SessionSpec {
    pub subject_id: String,
    pub trials: Vec<TrialSpec>,
    pub crutch_height_m: f64,
    pub marker_sd_m: f64,
    pub plate_force_sd_n: f64,
    pub loadcell_sd: f64,
    /// A few marker gaps in the walking trials.
    pub marker_gaps: bool,
}

impl SessionSpec {
    /// The README demo: the thesis session ([`SessionSpec::thesis`]).
    pub fn demo() -> Self {
        Self::thesis()
    }

    /// The thesis' session 2 plus a normal walk: static, crutch calibration, PASS, ACT40,
    /// ACT60 (crutches + orthoses, four-point alternating; the crutch tips land on the plates),
    /// normal walking.
    pub fn thesis() -> Self {
        let walk = |name: &str, cond: &str, p: MotionParams, d: f64| TrialSpec {
            name: name.into(),
            condition: cond.into(),
            kind: TrialKind::Walk(p),
            duration_s: d,
        };
        SessionSpec {
            subject_id: "model01".into(),
            trials: vec![
                TrialSpec {
                    name: "static".into(),
                    condition: "standing".into(),
                    kind: TrialKind::Static,
                    duration_s: 2.0,
                },
                TrialSpec {
                    name: "crutch_cal".into(),
                    condition: "calibration".into(),
                    kind: TrialKind::CrutchCalibration { holds: 6 },
                    duration_s: 0.0,
                },
                walk("walk_pass", "PASS", MotionParams::orthosis(Orthosis::Locked), 6.0),
                walk(
                    "walk_act40",
                    "ACT40",
                    MotionParams::orthosis(Orthosis::Kafo {
                        max_flexion_rad: 40f64.to_radians(),
                    }),
                    6.0,
                ),
                walk(
                    "walk_act60",
                    "ACT60",
                    MotionParams::orthosis(Orthosis::Kafo {
                        max_flexion_rad: 60f64.to_radians(),
                    }),
                    6.0,
                ),
                walk("walk_normal", "shoes", MotionParams::normal(), 3.0),
            ],
            // tip to hand: with locked orthosis legs the pelvis rides high (≈ 0.9–0.94 m) and a
            // 1.0 m crutch cannot reach the floor 0.25 m to the side (IK misses by ~4 cm)
            crutch_height_m: 1.1,
            marker_sd_m: 0.0005,
            plate_force_sd_n: 1.0,
            loadcell_sd: 0.0002,
            marker_gaps: true,
        }
    }
    /// Noise-free, no gaps (for consistency checks).
    pub fn noiseless(mut self) -> Self {
        self.marker_sd_m = 0.0;
        self.plate_force_sd_n = 0.0;
        self.loadcell_sd = 0.0;
        self.marker_gaps = false;
        self
    }
}

/// Built-in model variant string of a motion (documented in the truth).
pub fn model_spec(p: Option<&MotionParams>) -> String {
    match p {
        Some(p) if p.orthosis.is_some() => "builtin:fullbody?variant=full+crutches:hand+orthoses".into(),
        Some(p) if p.pattern.uses_crutches() => "builtin:fullbody?variant=full+crutches:hand".into(),
        _ => "builtin:fullbody?variant=full".into(),
    }
}

/// Crutch markers (besides `<S>CRUTCH_TIP`): crutch-frame offsets (y along the crutch).
pub fn crutch_marker_offsets(h: f64) -> [(&'static str, [f64; 3]); 3] {
    [
        ("CR1", [0.025, 0.35 * h, 0.0]),
        ("CR2", [0.0, 0.6 * h, 0.03]),
        ("CR3", [-0.03, 0.85 * h, -0.01]),
    ]
}

/// The model of a motion: `full` (+ hand-welded crutches of height `h`) (+ orthoses), with
/// three extra crutch markers per crutch.
pub fn build_model(p: Option<&MotionParams>, crutch_height_m: f64) -> Result<Model, SynthError> {
    let crutches = p.is_some_and(|p| p.pattern.uses_crutches());
    let orth = p.is_some_and(|p| p.orthosis.is_some());
    let spec = VariantSpec {
        full: true,
        hat: false,
        crutches: crutches.then(|| CrutchSpec {
            height: crutch_height_m,
            ..CrutchSpec::new(CrutchAttach::Hand)
        }),
        orthoses: orth.then(OrthosisSpec::default),
    };
    let m = fullbody()
        .variant(&spec)
        .map_err(|e| SynthError::Model(e.to_string()))?;
    if !crutches {
        return Ok(m);
    }
    let mut d = m.def().clone();
    for (s, up) in [("r", "R"), ("l", "L")] {
        for (n, o) in crutch_marker_offsets(crutch_height_m) {
            let o = if s == "l" { [o[0], o[1], -o[2]] } else { o };
            d.markers.push(MarkerDef {
                name: format!("{up}{n}"),
                body: format!("crutch_{s}"),
                offset: Vector3::from(o),
                fixed: true,
            });
        }
    }
    Model::new(d).map_err(|e| SynthError::Model(e.to_string()))
}

/// Raw load-cell channels of one crutch: `raw = matrix · F_crutch + offset`.
#[derive(Clone, Debug, PartialEq)]
pub struct CrutchCell {
    pub crutch: String,
    pub matrix: [[f64; 3]; 3],
    pub offset: [f64; 3],
}

fn random_cell(rng: &mut Rng, name: &str) -> CrutchCell {
    let mut a = [[0.0; 3]; 3];
    let diag = [0.0021, 0.0019, 0.0008];
    for r in 0..3 {
        for c in 0..3 {
            a[r][c] = if r == c {
                diag[r] * rng.range(0.9, 1.1)
            } else {
                rng.range(-1e-4, 1e-4)
            };
        }
    }
    CrutchCell {
        crutch: name.into(),
        matrix: a,
        offset: [rng.range(-0.02, 0.02), rng.range(-0.02, 0.02), rng.range(-0.02, 0.02)],
    }
}

/// Per-plate channel values (type 2) of element loads in the lab frame.
fn channels_of(pl: &ForcePlate, f: [f64; 3], p: [f64; 3], m: [f64; 3]) -> [f64; 6] {
    let c = pl.centre_m();
    let r = [p[0] - c[0], p[1] - c[1], p[2] - c[2]];
    let mm = [
        r[1] * f[2] - r[2] * f[1] + m[0],
        r[2] * f[0] - r[0] * f[2] + m[1],
        r[0] * f[1] - r[1] * f[0] + m[2],
    ];
    [f[0], -f[1], -f[2], mm[0], -mm[1], -mm[2]]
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

/// Lab-frame load of an element: (force, point, free moment).
fn lab_load(e: &ElementLoad) -> ([f64; 3], [f64; 3], [f64; 3]) {
    (to_lab(&e.force), to_lab(&e.point), to_lab(&e.moment))
}

const LOAD_FIELDS: [&str; 10] = ["fx", "fy", "fz", "px", "py", "pz", "mx", "my", "mz", "plate"];

/// Analog data from per-frame element loads (lab frame) assigned to plates; cubic
/// (Catmull–Rom) between frames, noise added. Returns the plate index of each element-frame.
fn plate_analogs(
    plates: &[ForcePlate],
    elems: &[Vec<Option<([f64; 3], [f64; 3], [f64; 3])>>],
    n: usize,
    sd: f64,
    rng: &mut Rng,
) -> (AnalogData, Vec<Vec<f64>>) {
    let ratio = (ANALOG_RATE_HZ / MARKER_RATE_HZ) as usize;
    let na = (n - 1) * ratio + ratio;
    let mut frame_ch = vec![vec![[0.0; 6]; n]; plates.len()];
    let mut which = vec![vec![0.0; n]; elems.len()];
    for (ei, e) in elems.iter().enumerate() {
        for f in 0..n {
            if let Some((force, p, m)) = e[f] {
                for (pi, pl) in plates.iter().enumerate() {
                    if inside(pl, p) {
                        let v = channels_of(pl, force, p, m);
                        for k in 0..6 {
                            frame_ch[pi][f][k] += v[k];
                        }
                        which[ei][f] = (pi + 1) as f64;
                        break;
                    }
                }
            }
        }
    }
    let mut samples = vec![Vec::with_capacity(na); 6 * plates.len()];
    for i in 0..na {
        let f0 = i / ratio;
        let u = (i % ratio) as f64 / ratio as f64;
        for (pi, ch) in frame_ch.iter().enumerate() {
            let g = |f: isize| ch[f.clamp(0, n as isize - 1) as usize];
            let (p0, p1, p2, p3) = (
                g(f0 as isize - 1),
                g(f0 as isize),
                g(f0 as isize + 1),
                g(f0 as isize + 2),
            );
            for k in 0..6 {
                let v = if f0 + 1 >= n {
                    p1[k]
                } else {
                    0.5 * (2.0 * p1[k]
                        + (-p0[k] + p2[k]) * u
                        + (2.0 * p0[k] - 5.0 * p1[k] + 4.0 * p2[k] - p3[k]) * u * u
                        + (-p0[k] + 3.0 * p1[k] - 3.0 * p2[k] + p3[k]) * u * u * u)
                };
                let s = if k < 3 { sd } else { sd * 0.05 };
                samples[pi * 6 + k].push(v + s * rng.normal());
            }
        }
    }
    let mut labels = vec![];
    for pi in 1..=plates.len() {
        for c in ["Fx", "Fy", "Fz", "Mx", "My", "Mz"] {
            labels.push(format!("{c}{pi}"));
        }
    }
    let units = (0..labels.len())
        .map(|k| if k % 6 < 3 { "N".to_string() } else { "N.m".to_string() })
        .collect();
    (
        AnalogData {
            rate_hz: ANALOG_RATE_HZ,
            start_time_s: 0.0,
            labels,
            units,
            samples,
        },
        which,
    )
}

fn loads_table(
    times: &[f64],
    names: &[&str],
    elems: &[Vec<Option<([f64; 3], [f64; 3], [f64; 3])>>],
    which: &[Vec<f64>],
) -> Table {
    let mut t = Table::new();
    t.push("time_s", times.to_vec()).expect("len");
    for (ei, nm) in names.iter().enumerate() {
        let mut cols = vec![Vec::with_capacity(times.len()); 10];
        for f in 0..times.len() {
            match elems[ei][f] {
                Some((force, p, m)) => {
                    for k in 0..3 {
                        cols[k].push(force[k]);
                        cols[3 + k].push(p[k]);
                        cols[6 + k].push(m[k]);
                    }
                }
                None => {
                    for k in 0..3 {
                        cols[k].push(0.0);
                        cols[3 + k].push(f64::NAN);
                        cols[6 + k].push(0.0);
                    }
                }
            }
            cols[9].push(which[ei][f]);
        }
        for (fld, c) in LOAD_FIELDS.iter().zip(cols) {
            t.push(format!("{nm}.{fld}"), c).expect("len");
        }
    }
    t
}

fn q_table(times: &[f64], names: &[String], rows: &[Vec<f64>]) -> Table {
    let mut t = Table::new();
    t.push("time_s", times.to_vec()).expect("len");
    for (g, n) in names.iter().enumerate() {
        t.push(n.clone(), rows.iter().map(|r| r[g]).collect()).expect("len");
    }
    t
}

/// Markers of a solved motion (lab frame), with noise and optional gaps.
fn markers_of(
    model: &Model,
    frames: &[Vec<f64>],
    keep: &dyn Fn(&str) -> bool,
    sd: f64,
    gaps: bool,
    rng: &mut Rng,
) -> MarkerData {
    let mut ws = Workspace::<f64>::new(model);
    let all = model.marker_names();
    let idx: Vec<usize> = (0..all.len()).filter(|&i| keep(all[i])).collect();
    let mut mk = vec![Vector3::zeros(); model.n_markers()];
    let mut xyz = Vec::with_capacity(frames.len() * idx.len());
    for q in frames {
        forward_kinematics(model, &mut ws, q);
        marker_positions(model, &ws, &mut mk);
        for &i in &idx {
            let p = to_lab(&mk[i]);
            xyz.push([
                p[0] + sd * rng.normal(),
                p[1] + sd * rng.normal(),
                p[2] + sd * rng.normal(),
            ]);
        }
    }
    let n = frames.len();
    let nm = idx.len();
    if gaps && n > 200 && nm > 10 {
        for (len, _) in [(4usize, 0), (6, 1), (25, 2)] {
            let m = (rng.uniform() * nm as f64) as usize % nm;
            let start = 30 + (rng.uniform() * (n - 60 - len) as f64) as usize;
            for f in start..start + len {
                xyz[f * nm + m] = [f64::NAN; 3];
            }
        }
    }
    MarkerData {
        rate_hz: MARKER_RATE_HZ,
        start_time_s: 0.0,
        labels: idx.iter().map(|&i| all[i].to_string()).collect(),
        n_frames: n,
        xyz_m: xyz,
    }
}

/// Support indices a trial of `duration_s` can touch (with a margin either side).
fn support_indices(p: &MotionParams, duration_s: f64) -> std::ops::Range<i64> {
    -2..((duration_s / p.cycle_s) as i64 + 3)
}

/// Strike and off times of the support of `l` whose middle is nearest `t`.
fn nearest_support(p: &MotionParams, l: Limb, duration_s: f64, t: f64) -> (f64, f64) {
    support_indices(p, duration_s)
        .map(|k| p.support_times(l, k))
        .min_by(|a, b| ((a.0 + a.1) / 2.0 - t).abs().total_cmp(&((b.0 + b.1) / 2.0 - t).abs()))
        .unwrap_or((0.0, 0.0))
}

/// Centre of a plate under a support: mid-foot, 9 cm ahead of the support target.
fn support_centre(p: &MotionParams, l: Limb, (s, e): (f64, f64)) -> f64 {
    p.limb_state(l, (s + e) / 2.0).x + 0.09
}

/// Three plates under one whole right-strike-to-right-strike cycle, so that every ground
/// reaction of that cycle is measured (what dynamically consistent tracking needs): the right
/// support nearest `mid`, the left one it strikes beside and the left one that strikes during
/// its stance. Normal walking: 0.6 m plates; the crutch-orthosis walks' 0.5 m strides: 0.5 m
/// plates, touching, with the crutch tips landing on them as in the thesis.
fn measured_cycle_plates(p: &MotionParams, duration_s: f64, mid: f64) -> Vec<ForcePlate> {
    let (sr, er) = nearest_support(p, Limb::RightFoot, duration_s, mid);
    let left = |inside: &dyn Fn(f64, f64) -> bool| {
        support_indices(p, duration_s)
            .map(|k| p.support_times(Limb::LeftFoot, k))
            .find(|&(s, e)| inside(s, e))
            .map(|se| support_centre(p, Limb::LeftFoot, se))
    };
    let xr = support_centre(p, Limb::RightFoot, (sr, er));
    let la = left(&|s, e| s < sr && sr < e).unwrap_or(xr - p.stride_m() / 2.0);
    let lb = left(&|s, _| sr < s && s < er).unwrap_or(xr + p.stride_m() / 2.0);
    let hx = (p.stride_m() / 2.0).min(0.3);
    vec![
        plate_sized(la, 0.2, hx, 0),
        plate_sized(xr, -0.2, hx, 6),
        plate_sized(lb, 0.2, hx, 12),
    ]
}

fn side_by_side_plates(cx_left: f64, cx_right: f64) -> Vec<ForcePlate> {
    vec![plate(cx_left, 0.2, 0), plate(cx_right, -0.2, 6)]
}

/// Everything a model walk produces before noise (useful for checks).
pub struct WalkSolution {
    pub model: Model,
    pub params: MotionParams,
    pub frames: MotionFrames,
    pub loads: Vec<Vec<Option<ElementLoad>>>,
    pub stats: LoadStats,
}

/// Solve a walk's kinematics and consistent loads at the marker rate.
pub fn solve_walk(p: &MotionParams, duration_s: f64, crutch_height_m: f64) -> Result<WalkSolution, SynthError> {
    let model = build_model(Some(p), crutch_height_m)?;
    let n = (duration_s * MARKER_RATE_HZ).round() as usize + 1;
    let times: Vec<f64> = (0..n).map(|f| f as f64 / MARKER_RATE_HZ).collect();
    let mut p = p.clone();
    if p.balance.is_none() {
        p.balance = Some(crate::balance::balance(&model, &p)?.0);
    }
    let frames = solve_motion(&model, &p, &times)?;
    let fl = consistent_loads(&model, &p, &frames)?;
    Ok(WalkSolution {
        model,
        params: p,
        frames,
        loads: fl.loads,
        stats: fl.stats,
    })
}

fn events_of(p: &MotionParams, duration: f64) -> Vec<Event> {
    let mut ev = vec![];
    if p.speed_m_s == 0.0 {
        return ev;
    }
    for l in p.limbs() {
        let (strike, off) = if l.is_foot() {
            ("Foot Strike", "Foot Off")
        } else {
            ("Crutch Strike", "Crutch Off")
        };
        for k in -2..((duration / p.cycle_s) as i64 + 3) {
            let (ts, to) = p.support_times(l, k);
            for (lab, t) in [(strike, ts), (off, to)] {
                if (0.0..=duration).contains(&t) {
                    ev.push(Event {
                        label: lab.into(),
                        context: l.context().into(),
                        time_s: t,
                        source: "truth".into(),
                    });
                }
            }
        }
    }
    ev.sort_by(|a, b| a.time_s.partial_cmp(&b.time_s).unwrap());
    ev
}

/// A walking (or static) trial from a motion.
fn walk_trial(
    spec: &SessionSpec,
    ts: &TrialSpec,
    p: &MotionParams,
    rng: &mut Rng,
    cells: &[CrutchCell],
) -> Result<SynthTrial, SynthError> {
    let sol = solve_walk(p, ts.duration_s, spec.crutch_height_m)?;
    let n = sol.frames.times.len();
    let limbs = p.limbs();
    let is_static = p.speed_m_s == 0.0;
    let dyn_marker = |m: &str| is_static || !(m.ends_with("KNM") || m.ends_with("MED") || m.ends_with("ELM"));
    let markers = markers_of(
        &sol.model,
        &sol.frames.q,
        &dyn_marker,
        spec.marker_sd_m,
        spec.marker_gaps && !is_static,
        rng,
    );
    // plates
    let plates = if is_static {
        vec![
            plate(p.x_start_m - 0.1 + 0.09, 0.0, 0),
            plate(p.x_start_m + 1.0, 0.0, 6),
        ]
    } else {
        let mid = ts.duration_s / 2.0;
        if p.pattern == GaitPattern::Normal || p.orthosis.is_some() {
            measured_cycle_plates(p, ts.duration_s, mid)
        } else {
            // the supports of each foot nearest mid-trial
            let pick = |l: Limb| support_centre(p, l, nearest_support(p, l, ts.duration_s, mid));
            side_by_side_plates(pick(Limb::LeftFoot), pick(Limb::RightFoot))
        }
    };
    let elems: Vec<Vec<Option<_>>> = (0..limbs.len())
        .map(|li| sol.loads.iter().map(|fr| fr[li].as_ref().map(lab_load)).collect())
        .collect();
    let (analogs, which) = plate_analogs(&plates, &elems, n, spec.plate_force_sd_n, rng);
    let names: Vec<&str> = limbs.iter().map(|l| l.name()).collect();
    let loads = loads_table(&sol.frames.times, &names, &elems, &which);

    // foot_grf in the walker's layout
    let mut foot_grf = Table::new();
    foot_grf.push("time_s", sol.frames.times.clone()).expect("len");
    for (side, l) in [("left", Limb::LeftFoot), ("right", Limb::RightFoot)] {
        let li = limbs.iter().position(|x| *x == l).unwrap();
        for (k, c) in ["fx", "fy", "fz", "copx", "copy", "copz"].iter().enumerate() {
            let col = elems[li]
                .iter()
                .map(|e| {
                    e.map_or(
                        if k < 3 { 0.0 } else { f64::NAN },
                        |(f, pt, _)| if k < 3 { f[k] } else { pt[k - 3] },
                    )
                })
                .collect();
            foot_grf.push(format!("{side}.{c}"), col).expect("len");
        }
    }

    let mut truth = Truth {
        events: events_of(p, ts.duration_s),
        foot_grf,
        q: q_table(
            &sol.frames.times,
            &sol.model.dof_names().iter().map(|s| s.to_string()).collect::<Vec<_>>(),
            &sol.frames.q,
        ),
        qd: q_table(
            &sol.frames.times,
            &sol.model.dof_names().iter().map(|s| s.to_string()).collect::<Vec<_>>(),
            &sol.frames.qd,
        ),
        qdd: q_table(
            &sol.frames.times,
            &sol.model.dof_names().iter().map(|s| s.to_string()).collect::<Vec<_>>(),
            &sol.frames.qdd,
        ),
        loads,
        model: model_spec(Some(p)),
        lab_from_model: LAB_FROM_MODEL,
        motion: Some(p.clone()),
        load_stats: Some(sol.stats.clone()),
        crutch_height_m: spec.crutch_height_m,
        ..Default::default()
    };
    let mut loadcell = None;
    let mut devices = vec![];
    if p.pattern.uses_crutches() {
        devices.push("crutches");
        if p.orthosis.is_some() {
            devices.push("orthoses");
        }
        // tip force in each crutch frame, per frame
        let mut ws = Workspace::<f64>::new(&sol.model);
        let cb = [
            sol.model.body_index("crutch_r").unwrap(),
            sol.model.body_index("crutch_l").unwrap(),
        ];
        let li = [
            limbs.iter().position(|x| *x == Limb::RightCrutch).unwrap(),
            limbs.iter().position(|x| *x == Limb::LeftCrutch).unwrap(),
        ];
        let mut fc = vec![vec![[0.0; 3]; n]; 2];
        for f in 0..n {
            forward_kinematics(&sol.model, &mut ws, &sol.frames.q[f]);
            for c in 0..2 {
                if let Some(e) = &sol.loads[f][li[c]] {
                    let v = ws.rot[cb[c]].transpose() * e.force;
                    fc[c][f] = [v.x, v.y, v.z];
                }
            }
        }
        let offset = 0.1 + rng.range(0.0, 0.1);
        loadcell = Some(loadcell_table(&fc, ts.duration_s, offset, cells, spec.loadcell_sd, rng));
        truth.loadcell_clock_offset_s = offset;
        truth.loadcell_matrix = cells[0].matrix;
        truth.loadcell_offset = cells[0].offset;
        truth.crutch_cells = cells.to_vec();
    }
    let capture = Capture {
        markers,
        analogs,
        plates,
        plate_data: PlateData::default(),
        events: Vec::new(),
        warnings: Vec::new(),
    };
    Ok(SynthTrial {
        name: ts.name.clone(),
        kind: if is_static { "static" } else { "walk" },
        condition: ts.condition.clone(),
        devices,
        capture,
        loadcell,
        loadcell_rate_hz: LOADCELL_RATE_HZ,
        truth,
    })
}

/// Logger table: `fc[c][frame]` tip force (crutch frame) of crutch c (0 right, 1 left) at the
/// marker frames, linearly interpolated onto the 80 Hz logger clock (`t_marker = t_logger +
/// offset`), starting 0.3 s before the markers and ending 0.3 s after.
fn loadcell_table(
    fc: &[Vec<[f64; 3]>],
    duration: f64,
    offset: f64,
    cells: &[CrutchCell],
    sd: f64,
    rng: &mut Rng,
) -> Table {
    let n = fc[0].len();
    let m = ((duration + 0.6) * LOADCELL_RATE_HZ).floor() as usize;
    let mut cols: Vec<Vec<f64>> = vec![Vec::with_capacity(m); 7];
    // the logger samples the tip force at its own times: not-a-knot cubic through the marker-rate
    // truth (the loads are smooth; a linear interpolation's kinks at the contact ramps cost
    // ~1 % of the peak), zero outside the capture
    let t_frames: Vec<f64> = (0..n).map(|f| f as f64 / MARKER_RATE_HZ).collect();
    let t_log: Vec<f64> = (0..m).map(|i| -0.3 + i as f64 / LOADCELL_RATE_HZ).collect();
    let at_log: Vec<[Vec<f64>; 3]> = (0..2)
        .map(|c| {
            std::array::from_fn(|k| {
                let y: Vec<f64> = fc[c].iter().map(|f| f[k]).collect();
                gaitlab_mocap::signal::resample_cubic(&t_frames, &y, &t_log)
                    .expect("increasing frame times")
                    .into_iter()
                    .map(|v| if v.is_finite() { v } else { 0.0 })
                    .collect()
            })
        })
        .collect();
    for i in 0..m {
        cols[0].push(t_log[i] - offset);
        for c in 0..2 {
            let f = [at_log[c][0][i], at_log[c][1][i], at_log[c][2][i]];
            let cell = &cells[c];
            for r in 0..3 {
                let raw =
                    cell.matrix[r][0] * f[0] + cell.matrix[r][1] * f[1] + cell.matrix[r][2] * f[2] + cell.offset[r];
                cols[1 + c * 3 + r].push(raw + sd * rng.normal());
            }
        }
    }
    let mut t = Table::new();
    for (nm, c) in [
        "time_s",
        "r_crutch.ch1",
        "r_crutch.ch2",
        "r_crutch.ch3",
        "l_crutch.ch1",
        "l_crutch.ch2",
        "l_crutch.ch3",
    ]
    .iter()
    .zip(cols)
    {
        t.push(*nm, c).expect("len");
    }
    t
}

fn rot_axis(axis: Vector3<f64>, a: f64) -> Matrix3<f64> {
    *nalgebra::Rotation3::from_axis_angle(&nalgebra::Unit::new_normalize(axis), a).matrix()
}

/// Crutch calibration: each crutch's tip is placed at `holds` points of its own plate (right
/// crutch on plate 2, left on plate 1), the crutch tilted forward/back/sideways and turned
/// about its axis, and loaded along and across its axis (so all three crutch-frame axes are
/// excited). Between holds the tip is lifted and moved (no load). Markers: the crutch markers
/// only (model frame offsets of [`build_model`]).
fn calibration_trial(
    spec: &SessionSpec,
    ts: &TrialSpec,
    holds: usize,
    rng: &mut Rng,
    cells: &[CrutchCell],
) -> Result<SynthTrial, SynthError> {
    let (hold_s, move_s) = (1.6, 0.6);
    let duration = holds as f64 * (hold_s + move_s) + move_s;
    let n = (duration * MARKER_RATE_HZ).round() as usize + 1;
    let h = spec.crutch_height_m;
    let r_tip = 0.02;
    let plates = side_by_side_plates(0.0, 0.0);
    // per crutch, per hold: tip ground point (lab), tilt (about lab x, about lab y), yaw, force dir
    struct Hold {
        p: [f64; 3],
        tilt: [f64; 2],
        yaw: f64,
        shear: [f64; 2],
        mag: f64,
    }
    let mut plan: Vec<Vec<Hold>> = vec![];
    for c in 0..2 {
        let ys = if c == 0 { -0.2 } else { 0.2 };
        let mut v = vec![];
        for j in 0..holds {
            let ang = j as f64 / holds as f64 * 2.0 * std::f64::consts::PI;
            v.push(Hold {
                p: [
                    0.18 * ang.cos() + rng.range(-0.03, 0.03),
                    ys + 0.1 * ang.sin() + rng.range(-0.02, 0.02),
                    0.0,
                ],
                tilt: [0.3 * (ang + 0.5).sin(), 0.3 * (ang + 0.5).cos()],
                yaw: ang + rng.range(-0.2, 0.2),
                shear: [0.25 * (2.0 * ang).cos(), 0.25 * (2.0 * ang).sin()],
                mag: rng.range(150.0, 320.0),
            });
        }
        plan.push(v);
    }
    let names = ["right_crutch", "left_crutch"];
    let mut elems: Vec<Vec<Option<([f64; 3], [f64; 3], [f64; 3])>>> = vec![vec![None; n]; 2];
    let mut fc = vec![vec![[0.0; 3]; n]; 2];
    let mut labels = vec![];
    for (s, _) in [("R", 0), ("L", 1)] {
        labels.push(format!("{s}CRUTCH_TIP"));
        for (nm, _) in crutch_marker_offsets(h) {
            labels.push(format!("{s}{nm}"));
        }
    }
    let mut xyz = Vec::with_capacity(n * labels.len());
    let mut pose_cols: Vec<Vec<f64>> = vec![vec![]; 1 + 2 * 12];
    for f in 0..n {
        let t = f as f64 / MARKER_RATE_HZ;
        pose_cols[0].push(t);
        let k = ((t - move_s) / (hold_s + move_s)).floor();
        let u = t - move_s - k * (hold_s + move_s);
        for c in 0..2 {
            let pl = &plan[c];
            let cur = k.clamp(0.0, (holds - 1) as f64) as usize;
            let (pose_p, tilt, yaw, load) = if k >= 0.0 && (k as usize) < holds && u < hold_s {
                let hd = &pl[cur];
                let ramp = quintic(u / 0.35).0 * quintic((hold_s - u) / 0.35).0;
                (hd.p, hd.tilt, hd.yaw, ramp * hd.mag)
            } else {
                // moving from hold `cur` (or the start) to the next one, lifted
                let (a, b) = if k < 0.0 {
                    (None, &pl[0])
                } else {
                    (Some(&pl[cur]), &pl[(cur + 1).min(holds - 1)])
                };
                let uu = if k < 0.0 {
                    (t / move_s).min(1.0)
                } else {
                    ((u - hold_s) / move_s).clamp(0.0, 1.0)
                };
                let s = quintic(uu).0;
                let (pa, ta, ya) = a.map_or(([b.p[0] - 0.3, b.p[1], 0.0], [0.0, 0.0], b.yaw), |a| {
                    (a.p, a.tilt, a.yaw)
                });
                let lift = 0.08 * crate::motion::bump(uu);
                let lerp = |x: f64, y: f64| x + s * (y - x);
                (
                    [lerp(pa[0], b.p[0]), lerp(pa[1], b.p[1]), lift],
                    [lerp(ta[0], b.tilt[0]), lerp(ta[1], b.tilt[1])],
                    lerp(ya, b.yaw),
                    0.0,
                )
            };
            // crutch frame in the lab: y_crutch = axis (up), built from tilt then yaw
            let r_lab = rot_axis(Vector3::x(), tilt[0])
                * rot_axis(Vector3::y(), tilt[1])
                * rot_axis(Vector3::z(), yaw)
                * lab_from_model_m();
            // r_lab maps crutch-frame (model-style, y along the crutch) vectors to the lab
            let axis = r_lab * Vector3::y();
            let origin = Vector3::new(pose_p[0], pose_p[1], pose_p[2] + r_tip);
            for (i, lab) in [Vector3::zeros()]
                .into_iter()
                .chain(crutch_marker_offsets(h).iter().map(|(_, o)| {
                    let o = if c == 1 {
                        Vector3::new(o[0], o[1], -o[2])
                    } else {
                        Vector3::from(*o)
                    };
                    r_lab * o
                }))
                .enumerate()
            {
                let _ = i;
                let p = origin + lab;
                xyz.push([p.x, p.y, p.z]);
            }
            for r in 0..3 {
                for cc in 0..3 {
                    pose_cols[1 + c * 12 + r * 3 + cc].push(r_lab[(r, cc)]);
                }
                pose_cols[1 + c * 12 + 9 + r].push(origin[r]);
            }
            if load > 0.0 {
                let hd = &pl[cur];
                let fl = r_lab * Vector3::new(hd.shear[0], 1.0, hd.shear[1]) * load;
                let _ = axis;
                elems[c][f] = Some(([fl.x, fl.y, fl.z], pose_p, [0.0; 3]));
                let v = r_lab.transpose() * fl;
                fc[c][f] = [v.x, v.y, v.z];
            }
        }
    }
    // reorder markers: per frame, all of crutch 0 then crutch 1 (already)
    for v in xyz.iter_mut() {
        for k in 0..3 {
            v[k] += spec.marker_sd_m * rng.normal();
        }
    }
    let markers = MarkerData {
        rate_hz: MARKER_RATE_HZ,
        start_time_s: 0.0,
        labels,
        n_frames: n,
        xyz_m: xyz,
    };
    let (analogs, which) = plate_analogs(&plates, &elems, n, spec.plate_force_sd_n, rng);
    let times: Vec<f64> = (0..n).map(|f| f as f64 / MARKER_RATE_HZ).collect();
    let loads = loads_table(&times, &names, &elems, &which);
    let offset = 0.1 + rng.range(0.0, 0.1);
    let loadcell = loadcell_table(&fc, duration, offset, cells, spec.loadcell_sd, rng);
    let mut pose = Table::new();
    let mut pn = vec!["time_s".to_string()];
    for c in ["right_crutch", "left_crutch"] {
        for r in 0..3 {
            for cc in 0..3 {
                pn.push(format!("{c}.r{r}{cc}"));
            }
        }
        for k in ["x", "y", "z"] {
            pn.push(format!("{c}.o{k}"));
        }
    }
    for (nm, col) in pn.into_iter().zip(pose_cols) {
        pose.push(nm, col).expect("len");
    }
    let truth = Truth {
        loads,
        crutch_pose: pose,
        loadcell_clock_offset_s: offset,
        loadcell_matrix: cells[0].matrix,
        loadcell_offset: cells[0].offset,
        crutch_cells: cells.to_vec(),
        lab_from_model: LAB_FROM_MODEL,
        crutch_height_m: h,
        ..Default::default()
    };
    let capture = Capture {
        markers,
        analogs,
        plates,
        plate_data: PlateData::default(),
        events: vec![],
        warnings: vec![],
    };
    Ok(SynthTrial {
        name: ts.name.clone(),
        kind: "crutch_calibration",
        condition: ts.condition.clone(),
        devices: vec!["crutches"],
        capture,
        loadcell: Some(loadcell),
        loadcell_rate_hz: LOADCELL_RATE_HZ,
        truth,
    })
}

fn lab_from_model_m() -> Matrix3<f64> {
    let m = LAB_FROM_MODEL;
    Matrix3::new(
        m[0][0], m[0][1], m[0][2], m[1][0], m[1][1], m[1][2], m[2][0], m[2][1], m[2][2],
    )
}

/// The model-driven session (see the module doc). Deterministic per seed.
pub fn model_session(seed: u64, spec: &SessionSpec) -> Result<SynthSession, SynthError> {
    let mut rng = Rng::new(seed);
    let cells = vec![
        random_cell(&mut rng, "right_crutch"),
        random_cell(&mut rng, "left_crutch"),
    ];
    let mut trials = vec![];
    for ts in &spec.trials {
        let tr = match &ts.kind {
            TrialKind::Static => {
                let p = MotionParams {
                    speed_m_s: 0.0,
                    foot_swing: 0.0,
                    pelvis_height_m: 0.93,
                    heel_rise_rad: 0.0,
                    ..MotionParams::normal()
                };
                walk_trial(spec, ts, &p, &mut rng, &cells)?
            }
            TrialKind::CrutchCalibration { holds } => calibration_trial(spec, ts, *holds, &mut rng, &cells)?,
            TrialKind::Walk(p) => walk_trial(spec, ts, p, &mut rng, &cells)?,
        };
        trials.push(tr);
    }
    let m = build_model(Some(&MotionParams::orthosis(Orthosis::Locked)), spec.crutch_height_m)?;
    let _ = GaitPattern::Normal;
    let _ = GRAVITY;
    Ok(SynthSession {
        subject_id: spec.subject_id.clone(),
        mass_kg: fullbody().total_mass(),
        height_m: 1.70,
        trials: {
            let _ = m;
            trials
        },
    })
}
