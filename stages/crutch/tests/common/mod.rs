//! Synthetic crutch captures with known truth (calibration and walking trials).
//!
//! Sign convention (as the crate): plate wrenches are the reaction on the subject (upward +z
//! when loaded, z-up lab); the crutch tip force is the ground reaction on the tip. The raw
//! channels are `s = A_true⁻¹ (F_crutch_frame − b_true) + noise`, on an 80 Hz logger clock with
//! `t_marker = t_logger + offset_true`. Markers at 100 Hz with 0.5 mm Gaussian noise.
#![allow(dead_code)]

use gaitlab_crutch::*;
use gaitlab_mocap::{ForcePlate, MarkerData, PlateData, PlateWrench};
use gaitlab_table::Table;
use nalgebra::{Matrix3, Rotation3, Vector3};

pub struct Rng(u64);
impl Rng {
    pub fn new(seed: u64) -> Self {
        Rng(seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) ^ 0xD1B5_4A32_D192_ED03)
    }
    pub fn u(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^= z >> 31;
        (z >> 11) as f64 / (1u64 << 53) as f64
    }
    pub fn range(&mut self, a: f64, b: f64) -> f64 {
        a + (b - a) * self.u()
    }
    pub fn n(&mut self) -> f64 {
        let (u1, u2) = (self.u().max(1e-300), self.u());
        (-2.0 * u1.ln()).sqrt() * (2.0 * std::f64::consts::PI * u2).cos()
    }
}

pub const RATE: f64 = 100.0;
pub const LOGGER_RATE: f64 = 80.0;
pub const MARKER_NOISE: f64 = 0.0005;

pub const LOCAL_MARKERS: [[f64; 3]; 4] = [[0.0, 0.0, 0.0], [0.0, 0.0, 0.6], [0.08, 0.0, 0.35], [-0.04, 0.07, 0.8]];
pub const TIP_LOCAL: [f64; 3] = [0.0, 0.0, -0.2];

pub fn plate(x0: f64, y0: f64) -> ForcePlate {
    ForcePlate {
        plate_type: 2,
        corners_m: [
            [x0 + 0.6, y0 + 0.4, 0.0],
            [x0, y0 + 0.4, 0.0],
            [x0, y0, 0.0],
            [x0 + 0.6, y0, 0.0],
        ],
        origin_m: [0.0, 0.0, -0.04],
        channels: (0..6).collect(),
        cal_matrix: vec![],
    }
}

pub struct Truth {
    pub a: Matrix3<f64>,
    pub b: Vector3<f64>,
    pub offset_s: f64,
}

pub fn truth(rng: &mut Rng) -> Truth {
    let mut a = Matrix3::from_diagonal(&Vector3::new(900.0, 850.0, 2500.0));
    for i in 0..3 {
        for j in 0..3 {
            if i != j {
                a[(i, j)] += rng.range(-60.0, 60.0);
            }
        }
    }
    Truth {
        a,
        b: Vector3::new(rng.range(-15.0, 15.0), rng.range(-15.0, 15.0), rng.range(-15.0, 15.0)),
        offset_s: rng.range(-1.5, -0.3),
    }
}

pub fn def(name: &str, side: &str) -> CrutchDef {
    CrutchDef {
        name: name.into(),
        side: side.into(),
        markers: (1..=4).map(|k| format!("{name}_m{k}")).collect(),
        tip: Tip::Offset(TIP_LOCAL),
        channels: (1..=3).map(|k| format!("{name}.ch{k}")).collect(),
    }
}

pub fn rot(az: f64, tilt: f64, spin: f64) -> Matrix3<f64> {
    (Rotation3::from_axis_angle(&Vector3::z_axis(), az)
        * Rotation3::from_axis_angle(&Vector3::y_axis(), tilt)
        * Rotation3::from_axis_angle(&Vector3::z_axis(), spin))
    .into_inner()
}

/// State of one crutch at a time: rotation, tip position, tip force in the crutch frame.
#[derive(Clone, Copy)]
pub struct State {
    pub r: Matrix3<f64>,
    pub tip: Vector3<f64>,
    pub f_c: Vector3<f64>,
}

/// How the calibration loads are chosen.
#[derive(Clone, Copy, PartialEq)]
pub enum LoadKind {
    Full,
    AxialOnly,
    NoCrutchY,
}

pub struct Hold {
    t0: f64,
    tip: Vector3<f64>,
    az: f64,
    tilt: f64,
    spin: f64,
    ax: f64,
    lx: f64,
    ly: f64,
    ph: f64,
}

pub const HOLD_S: f64 = 2.6;
pub const LIFT_S: f64 = 0.4;

pub fn cal_holds(rng: &mut Rng, n: usize, kind: LoadKind) -> Vec<Hold> {
    (0..n)
        .map(|i| Hold {
            t0: 0.5 + i as f64 * HOLD_S,
            tip: Vector3::new(rng.range(0.1, 0.5), rng.range(0.08, 0.32), 0.0),
            az: rng.range(-3.14, 3.14),
            tilt: rng.range(0.05, 0.4),
            spin: rng.range(-3.14, 3.14),
            ax: rng.range(150.0, 350.0),
            lx: if kind == LoadKind::AxialOnly {
                0.0
            } else {
                rng.range(-90.0, 90.0)
            },
            ly: if kind == LoadKind::Full {
                rng.range(-90.0, 90.0)
            } else {
                0.0
            },
            ph: rng.range(0.0, 6.28),
        })
        .collect()
}

pub fn cal_state(holds: &[Hold], t: f64, kind: LoadKind) -> State {
    let i = (((t - 0.5) / HOLD_S).floor().max(0.0) as usize).min(holds.len() - 1);
    let h = &holds[i];
    let tau = t - h.t0 - LIFT_S;
    let dur = HOLD_S - LIFT_S;
    let loaded = tau > 0.0 && tau < dur && t >= 0.5;
    let e = if loaded {
        (std::f64::consts::PI * tau / dur).sin().powi(2)
    } else {
        0.0
    };
    let sway = 0.06 * (2.0 * std::f64::consts::PI * tau / dur + h.ph).sin();
    let r = rot(h.az + sway, h.tilt + sway, h.spin);
    let mut tip = h.tip;
    if !loaded {
        tip.z = 0.15;
    }
    let w = 2.0 * std::f64::consts::PI * tau / dur;
    let (lx, ly) = if kind == LoadKind::Full {
        (
            h.lx * w.cos() - h.ly * w.sin() * 0.5,
            h.ly * w.cos() + h.lx * 0.5 * w.sin(),
        )
    } else {
        (h.lx, h.ly)
    };
    State {
        r,
        tip,
        f_c: Vector3::new(lx, ly, h.ax) * e,
    }
}

pub fn markers_from(
    names: &[String],
    states: &[Vec<State>],
    rng: &mut Rng,
    extra: &[(String, Vec<[f64; 3]>)],
) -> MarkerData {
    // names: 4 per crutch in order of states
    let n = states[0].len();
    let nl = names.len() + extra.len();
    let mut labels: Vec<String> = names.to_vec();
    labels.extend(extra.iter().map(|e| e.0.clone()));
    let mut xyz = vec![[f64::NAN; 3]; n * nl];
    for f in 0..n {
        for (c, st) in states.iter().enumerate() {
            let s = st[f];
            let origin = s.tip - s.r * Vector3::from(TIP_LOCAL);
            for (m, lm) in LOCAL_MARKERS.iter().enumerate() {
                let p = origin + s.r * Vector3::from(*lm);
                xyz[f * nl + c * 4 + m] = [
                    p.x + MARKER_NOISE * rng.n(),
                    p.y + MARKER_NOISE * rng.n(),
                    p.z + MARKER_NOISE * rng.n(),
                ];
            }
        }
        for (k, e) in extra.iter().enumerate() {
            let p = e.1[f];
            xyz[f * nl + names.len() + k] = [
                p[0] + MARKER_NOISE * rng.n(),
                p[1] + MARKER_NOISE * rng.n(),
                p[2] + MARKER_NOISE * rng.n(),
            ];
        }
    }
    MarkerData {
        rate_hz: RATE,
        start_time_s: 0.0,
        labels,
        n_frames: n,
        xyz_m: xyz,
    }
}

/// Add a point load (force `f` at `p`) to a plate wrench sample (moment about the centre).
pub fn add_load(w: &mut PlateWrench, k: usize, pl: &ForcePlate, p: Vector3<f64>, f: Vector3<f64>, tz: f64) {
    let c = Vector3::from(pl.centre_m());
    let m = (p - c).cross(&f) + Vector3::z() * tz;
    for j in 0..3 {
        w.force_n[k][j] += f[j];
        w.moment_nm[k][j] += m[j];
    }
}

pub fn empty_plates(n: usize, np: usize) -> PlateData {
    PlateData {
        rate_hz: RATE,
        start_time_s: 0.0,
        plates: (0..np)
            .map(|_| PlateWrench {
                force_n: vec![[0.0; 3]; n],
                moment_nm: vec![[0.0; 3]; n],
                cop_m: vec![[f64::NAN; 3]; n],
                tz_nm: vec![f64::NAN; n],
            })
            .collect(),
    }
}

pub fn plate_noise(pd: &mut PlateData, rng: &mut Rng) {
    for p in pd.plates.iter_mut() {
        for k in 0..p.force_n.len() {
            for j in 0..3 {
                p.force_n[k][j] += 0.5 * rng.n();
                p.moment_nm[k][j] += 0.05 * rng.n();
            }
        }
    }
}

/// Logger table: channels of the crutch `state_at(t_marker)`.
pub fn logger(name: &str, tr: &Truth, duration_s: f64, rng: &mut Rng, state_at: &dyn Fn(f64) -> State) -> Table {
    let n = ((duration_s - tr.offset_s + 1.0) * LOGGER_RATE) as usize;
    let ainv = tr.a.try_inverse().unwrap();
    let mut t = Vec::new();
    let mut ch = [Vec::new(), Vec::new(), Vec::new()];
    for k in 0..n {
        let tl = k as f64 / LOGGER_RATE;
        let s = ainv * (state_at(tl + tr.offset_s).f_c - tr.b);
        t.push(tl);
        for j in 0..3 {
            let mut x = s[j] + 3e-4 * rng.n();
            if k % 97 == 13 && j == 1 {
                x = f64::NAN; // blank cell
            }
            ch[j].push(x);
        }
    }
    let mut tab = Table::new();
    tab.push("time_s", t).unwrap();
    for (j, c) in ch.into_iter().enumerate() {
        tab.push(format!("{name}.ch{}", j + 1), c).unwrap();
    }
    tab
}

pub struct CalTrial {
    pub markers: MarkerData,
    pub plates: Vec<ForcePlate>,
    pub plate_data: PlateData,
    pub loadcell: Table,
    pub def: CrutchDef,
}

pub fn cal_trial(name: &str, tr: &Truth, rng: &mut Rng, kind: LoadKind) -> CalTrial {
    let nh = 14;
    let holds = cal_holds(rng, nh, kind);
    let duration = 0.5 + nh as f64 * HOLD_S + 0.5;
    let n = (duration * RATE) as usize;
    let plates = vec![plate(0.0, 0.0), plate(0.0, 0.6)];
    let mut pd = empty_plates(n, 2);
    let states: Vec<State> = (0..n).map(|f| cal_state(&holds, f as f64 / RATE, kind)).collect();
    for (f, s) in states.iter().enumerate() {
        if s.f_c.norm() > 0.0 {
            add_load(&mut pd.plates[0], f, &plates[0], s.tip, s.r * s.f_c, 0.0);
        }
    }
    plate_noise(&mut pd, rng);
    let d = def(name, "Right");
    let md = markers_from(&d.markers, &[states], rng, &[]);
    let lc = logger(name, tr, duration, rng, &|t| cal_state(&holds, t, kind));
    CalTrial {
        markers: md,
        plates,
        plate_data: pd,
        loadcell: lc,
        def: d,
    }
}

pub struct Stance {
    pub t0: f64,
    pub t1: f64,
    pub tip: Vector3<f64>,
    pub az: f64,
    pub tilt: f64,
    pub ax: f64,
    pub lx: f64,
    pub ly: f64,
}

pub fn walk_state(st: &[Stance], t: f64) -> State {
    let pi = std::f64::consts::PI;
    for s in st {
        if t >= s.t0 && t <= s.t1 {
            let tau = (t - s.t0) / (s.t1 - s.t0);
            let e = (pi * tau).sin().powi(2);
            // the crutch rolls over its tip during stance
            let r = rot(s.az, s.tilt * (1.0 - 2.0 * tau), 0.3);
            return State {
                r,
                tip: s.tip,
                f_c: Vector3::new(s.lx, s.ly, s.ax) * e,
            };
        }
    }
    // swing: between the neighbouring stances, tip raised
    let prev = st.iter().rev().find(|s| s.t1 < t);
    let next = st.iter().find(|s| s.t0 > t);
    let (a, b) = match (prev, next) {
        (Some(a), Some(b)) => (a, b),
        (Some(a), None) => (a, a),
        (None, Some(b)) => (b, b),
        _ => unreachable!(),
    };
    let w = if b.t0 > a.t1 {
        ((t - a.t1) / (b.t0 - a.t1)).clamp(0.0, 1.0)
    } else {
        0.0
    };
    let mut tip = a.tip * (1.0 - w) + b.tip * w;
    tip.z = 0.02 + 0.15 * (pi * w).sin();
    let tilt = -a.tilt * (1.0 - w) + b.tilt * w;
    State {
        r: rot(a.az * (1.0 - w) + b.az * w, tilt, 0.3),
        tip,
        f_c: Vector3::zeros(),
    }
}

pub struct Walk {
    pub markers: MarkerData,
    pub plates: Vec<ForcePlate>,
    pub plate_data: PlateData,
    pub foot_truth: PlateData,
    pub loadcells: Vec<Table>,
    /// per crutch, per frame: true lab tip force
    pub crutch_truth: Vec<Vec<Vector3<f64>>>,
    pub stances: Vec<Vec<Stance>>,
}

pub fn walking(names: [&str; 2], trs: [&Truth; 2], rng: &mut Rng) -> Walk {
    let duration = 8.0;
    let n = (duration * RATE) as usize;
    let plates = vec![plate(0.0, 0.0), plate(0.0, 0.45)];
    let mut mk = |t0: f64, x: f64, y: f64| Stance {
        t0,
        t1: t0 + 0.8,
        tip: Vector3::new(x, y, 0.0),
        az: rng.range(-0.5, 0.5),
        tilt: rng.range(0.1, 0.3),
        ax: rng.range(180.0, 300.0),
        lx: rng.range(-40.0, 40.0),
        ly: rng.range(-40.0, 40.0),
    };
    let st_r = vec![
        mk(0.5, 0.45, 0.3),
        mk(2.5, 1.0, 0.2),
        mk(4.5, 0.5, 0.75),
        mk(6.5, 0.1, 0.1),
    ];
    let st_l = vec![mk(1.5, 0.1, 0.55), mk(3.5, 1.2, 0.7), mk(5.5, 0.5, 0.08)];
    let stances = vec![st_r, st_l];
    let states: Vec<Vec<State>> = stances
        .iter()
        .map(|s| (0..n).map(|f| walk_state(s, f as f64 / RATE)).collect())
        .collect();
    let mut pd = empty_plates(n, 2);
    let mut foot = empty_plates(n, 2);
    // feet: (plate, t0, t1)
    let feet = [(0usize, 0.2, 1.4), (1, 2.2, 3.4), (0, 4.2, 5.4), (1, 6.2, 7.4)];
    for f in 0..n {
        let t = f as f64 / RATE;
        for &(p, t0, t1) in &feet {
            if t >= t0 && t <= t1 {
                let tau = (t - t0) / (t1 - t0);
                let pi = std::f64::consts::PI;
                let fz = 700.0 * (pi * tau).sin() * (1.0 + 0.25 * (3.0 * pi * tau).sin().abs());
                let fv = Vector3::new(
                    120.0 * (2.0 * pi * tau).sin() * (pi * tau).sin(),
                    30.0 * (pi * tau).sin(),
                    fz,
                );
                let c = Vector3::from(plates[p].centre_m());
                let cop = Vector3::new(0.12 + 0.3 * tau, c.y - 0.06 + 0.04 * tau, 0.0);
                let tz = 3.0 * (2.0 * pi * tau).sin();
                add_load(&mut pd.plates[p], f, &plates[p], cop, fv, tz);
                add_load(&mut foot.plates[p], f, &plates[p], cop, fv, tz);
            }
        }
        for st in &states {
            let s = st[f];
            if s.f_c.norm() > 0.0 {
                for (p, pl) in plates.iter().enumerate() {
                    let c = pl.centre_m();
                    if (s.tip.x - c[0]).abs() <= 0.3 && (s.tip.y - c[1]).abs() <= 0.2 {
                        add_load(&mut pd.plates[p], f, pl, s.tip, s.r * s.f_c, 0.0);
                    }
                }
            }
        }
    }
    plate_noise(&mut pd, rng);
    let mut names_all = Vec::new();
    for nm in names {
        names_all.extend(def(nm, "x").markers);
    }
    let md = markers_from(&names_all, &states, rng, &[]);
    let loadcells = (0..2)
        .map(|c| {
            let st = &stances[c];
            logger(names[c], trs[c], duration, rng, &|t| walk_state(st, t))
        })
        .collect();
    let crutch_truth = states
        .iter()
        .map(|st| st.iter().map(|s| s.r * s.f_c).collect())
        .collect();
    Walk {
        markers: md,
        plates,
        plate_data: pd,
        foot_truth: foot,
        loadcells,
        crutch_truth,
        stances,
    }
}
