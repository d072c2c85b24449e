//! Force-plate wrenches in the lab frame from analog channels and FORCE_PLATFORM geometry,
//! for plate types 1–4, reproducing ezc3d 1.7.2 (`ezc3d::Modules::ForcePlatform`).
//!
//! # Conventions
//! * **Plate frame from the corners** (lab coordinates, C3D order c1…c4):
//!   `x = c1 − c2`, `y = c1 − c4`, `z = x × y`, then `y = z × x`, all normalised; `R = [x y z]`
//!   maps plate → lab. With the usual corner order `z` points *into* the floor (AMTI/Kistler
//!   plate convention). The plate **centre** is the mean of the four corners.
//! * **ORIGIN** is as stored (plate frame, from the transducer origin to the surface centre per
//!   the spec). As ezc3d does for types 1–4: when its z component is positive the whole vector
//!   is negated (manufacturers disagree on the sign); for type 1 only its z is kept.
//! * **Force** is `R · F_plate` with the channel signs as recorded: no sign flip. For the usual
//!   AMTI/Kistler set-ups this gives the force of the plate on the subject (lab vertical component
//!   positive during stance); whatever the channels mean, the result equals ezc3d's.
//! * **Moment** is about the plate centre (surface): `M_c = M_transducer + F × ORIGIN`
//!   (plate frame), then `R · M_c`. N·m.
//! * **CoP** (plate frame, relative to the centre): `(−My/Fz, Mx/Fz, 0)`, then `R · cop + centre`.
//!   Where it is not finite (Fz = 0) it is NaN. No force threshold is applied ([`mask_cop`] does).
//! * **Free moment**: the vector `R · (M_c + F × cop)` (the moment about the CoP); `tz_nm` is its
//!   component along the lab axis closest to the plate normal ("vertical"), with that lab axis'
//!   sign (e.g. `+z` in a z-up lab). NaN where the CoP is.
//! * **Type 2**: channels Fx Fy Fz Mx My Mz (transducer frame). **Type 4**: the same six channels
//!   first multiplied by CAL_MATRIX (rows = outputs). **Type 3** (Kistler, 8 channels
//!   fx12 fx34 fy14 fy23 fz1 fz2 fz3 fz4, with `a, b = ORIGIN x, y` the sensor offsets and
//!   `az0 = ORIGIN z`): `F = (fx12+fx34, fy14+fy23, fz1+fz2+fz3+fz4)`,
//!   `Mx = b (fz1+fz2−fz3−fz4)`, `My = a (−fz1+fz2+fz3−fz4)`, `Mz = b (fx34−fx12) + a (fy14−fy23)`,
//!   then `M += F × (0, 0, az0)`. The FORCE_PLATFORM:FPCOPPOLY CoP correction (Kistler's
//!   polynomial, in POINT units) is applied by the C3D reader through [`plate_wrench_with`].
//!   **Type 1**: channels Fx Fy Fz CoPx CoPy Tz (plate frame, CoP relative to the centre):
//!   `F = R F`, `CoP = R cop + centre`, free moment `R (0,0,Tz)`, and the moment about the centre
//!   `M = (CoP − centre) × F + R (0,0,Tz)` — the same physical convention as types 2–4. (ezc3d
//!   returns the opposite sign, `F × cop − Tz`, for type 1 only; we do not copy that.)
//! * **Units**: forces in N as recorded. Moment (and type-1 CoP/Tz) channels are in
//!   N·L (L) where L is a length unit given in metres: the C3D reader uses POINT:UNITS (as ezc3d
//!   does); [`plate_wrenches`] infers it from the moment channel's ANALOG:UNITS (`…mm` → 0.001,
//!   `…cm` → 0.01, `…m` → 1, anything else → 0.001).

use crate::types::{AnalogData, ForcePlate, PlateData, PlateWrench};
use std::fmt;

/// Failure to compute a plate's wrench. Displays as `force plate N: …`.
#[derive(Clone, Debug, PartialEq)]
pub struct PlateError {
    /// 1-based plate number.
    pub plate: usize,
    pub message: String,
}

impl fmt::Display for PlateError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "force plate {}: {}", self.plate, self.message)
    }
}
impl std::error::Error for PlateError {}

type V3 = [f64; 3];

fn sub(a: V3, b: V3) -> V3 {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}
fn add(a: V3, b: V3) -> V3 {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}
fn cross(a: V3, b: V3) -> V3 {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}
fn norm(a: V3) -> f64 {
    (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt()
}
fn unit(a: V3) -> Option<V3> {
    let n = norm(a);
    (n > 0.0 && n.is_finite()).then(|| [a[0] / n, a[1] / n, a[2] / n])
}

/// Plate → lab rotation (columns = plate axes in the lab), from the corners as ezc3d builds it.
pub fn plate_axes(plate: &ForcePlate) -> Option<[V3; 3]> {
    let c = &plate.corners_m;
    let x = sub(c[0], c[1]);
    let y0 = sub(c[0], c[3]);
    let z = cross(x, y0);
    let y = cross(z, x);
    Some([unit(x)?, unit(y)?, unit(z)?])
}

/// Unit normal of the plate (its z axis, from the corners).
pub fn plate_normal(plate: &ForcePlate) -> Option<V3> {
    plate_axes(plate).map(|a| a[2])
}

/// The lab axis (0, 1, 2) closest to the plate normal: "vertical" for this plate.
pub fn vertical_axis(plate: &ForcePlate) -> usize {
    let n = plate_normal(plate).unwrap_or([0.0, 0.0, 1.0]);
    (0..3).max_by(|&i, &j| n[i].abs().total_cmp(&n[j].abs())).unwrap_or(2)
}

fn rot(r: &[V3; 3], v: V3) -> V3 {
    let mut o = [0.0; 3];
    for (k, ok) in o.iter_mut().enumerate() {
        *ok = r[0][k] * v[0] + r[1][k] * v[1] + r[2][k] * v[2];
    }
    o
}

/// Metres per length unit implied by an analog unit such as `Nmm`, `N.m`, `ntmm`, `mm`.
pub fn length_unit_of(unit: &str) -> f64 {
    let u: String = unit
        .chars()
        .filter(|c| c.is_ascii_alphabetic())
        .collect::<String>()
        .to_ascii_lowercase();
    if u.ends_with("mm") {
        0.001
    } else if u.ends_with("cm") {
        0.01
    } else if u.ends_with('m') {
        1.0
    } else {
        0.001
    }
}

/// Wrenches of all plates, length unit of the moment channels inferred from ANALOG:UNITS.
pub fn plate_wrenches(analogs: &AnalogData, plates: &[ForcePlate]) -> Result<PlateData, PlateError> {
    let mut out = PlateData {
        rate_hz: analogs.rate_hz,
        start_time_s: analogs.start_time_s,
        plates: Vec::new(),
    };
    for (i, p) in plates.iter().enumerate() {
        let probe = if p.plate_type == 3 { None } else { p.channels.get(3) };
        let lu = probe
            .and_then(|&c| analogs.units.get(c))
            .map_or(0.001, |u| length_unit_of(u));
        out.plates
            .push(plate_wrench(analogs, p, lu).map_err(|message| PlateError { plate: i + 1, message })?);
    }
    Ok(out)
}

/// Wrenches of all plates with an explicit length unit (metres) for the moment channels.
pub fn plate_wrenches_in(
    analogs: &AnalogData,
    plates: &[ForcePlate],
    length_unit_m: f64,
) -> Result<PlateData, PlateError> {
    let mut out = PlateData {
        rate_hz: analogs.rate_hz,
        start_time_s: analogs.start_time_s,
        plates: Vec::new(),
    };
    for (i, p) in plates.iter().enumerate() {
        out.plates
            .push(plate_wrench(analogs, p, length_unit_m).map_err(|message| PlateError { plate: i + 1, message })?);
    }
    Ok(out)
}

/// One plate's wrench series (see the module doc for the conventions).
pub fn plate_wrench(analogs: &AnalogData, plate: &ForcePlate, length_unit_m: f64) -> Result<PlateWrench, String> {
    plate_wrench_with(analogs, plate, length_unit_m, None)
}

/// As [`plate_wrench`], with an optional type-3 FPCOPPOLY (12 coefficients, in the length unit).
#[allow(clippy::needless_range_loop)]
pub fn plate_wrench_with(
    analogs: &AnalogData,
    plate: &ForcePlate,
    length_unit_m: f64,
    cop_poly: Option<&[f64]>,
) -> Result<PlateWrench, String> {
    let t = plate.plate_type;
    let need = match t {
        1 | 2 | 4 => 6,
        3 => 8,
        _ => return Err(format!("type {t} is not supported (types 1-4 are)")),
    };
    if plate.channels.len() < need {
        return Err(format!(
            "type {t} needs {need} channels, FORCE_PLATFORM:CHANNEL gives {}",
            plate.channels.len()
        ));
    }
    let mut ch: Vec<&[f64]> = Vec::with_capacity(need);
    for &c in &plate.channels[..need] {
        ch.push(analogs.samples.get(c).ok_or_else(|| {
            format!(
                "channel {} does not exist ({} analog channels)",
                c + 1,
                analogs.samples.len()
            )
        })?);
    }
    let n = ch.iter().map(|c| c.len()).min().unwrap_or(0);
    if !(length_unit_m.is_finite() && length_unit_m > 0.0) {
        return Err(format!("length unit {length_unit_m} m is not positive"));
    }
    let cal: Option<[[f64; 6]; 6]> = if t == 4 {
        let m = &plate.cal_matrix;
        if m.len() < 6 || m.iter().take(6).any(|r| r.len() < 6) {
            return Err("type 4 needs a 6×6 CAL_MATRIX".into());
        }
        let mut a = [[0.0; 6]; 6];
        for r in 0..6 {
            a[r].copy_from_slice(&m[r][..6]);
        }
        Some(a)
    } else {
        None
    };
    let r = plate_axes(plate).ok_or("degenerate CORNERS: the plate axes cannot be built")?;
    let centre = plate.centre_m();
    let vert = vertical_axis(plate);
    let mut o = plate.origin_m;
    if t == 1 {
        o[0] = 0.0;
        o[1] = 0.0;
    }
    if o[2] > 0.0 {
        o = [-o[0], -o[1], -o[2]];
    }
    let poly: Option<[f64; 12]> = match cop_poly {
        Some(p) if t == 3 && p.len() >= 12 && p.iter().any(|&v| v != 0.0) => {
            let mut a = [0.0; 12];
            a.copy_from_slice(&p[..12]);
            Some(a)
        }
        _ => None,
    };
    let lu = length_unit_m;
    let mut w = PlateWrench {
        force_n: Vec::with_capacity(n),
        moment_nm: Vec::with_capacity(n),
        cop_m: Vec::with_capacity(n),
        tz_nm: Vec::with_capacity(n),
    };
    for s in 0..n {
        let v = |k: usize| ch[k][s];
        if t == 1 {
            let f = rot(&r, [v(0), v(1), v(2)]);
            let cop_rel = rot(&r, [v(3) * lu, v(4) * lu, 0.0]);
            let tz = rot(&r, [0.0, 0.0, v(5) * lu]);
            w.force_n.push(f);
            w.moment_nm.push(add(cross(cop_rel, f), tz));
            w.cop_m.push(add(cop_rel, centre));
            w.tz_nm.push(tz[vert]);
            continue;
        }
        let (f, m) = if t == 3 {
            let c: Vec<f64> = (0..8).map(v).collect();
            let f = [c[0] + c[1], c[2] + c[3], c[4] + c[5] + c[6] + c[7]];
            let m = [
                o[1] * (c[4] + c[5] - c[6] - c[7]),
                o[0] * (c[5] + c[6] - c[4] - c[7]),
                o[1] * (c[1] - c[0]) + o[0] * (c[2] - c[3]),
            ];
            (f, add(m, cross(f, [0.0, 0.0, o[2]])))
        } else {
            let mut d = [v(0), v(1), v(2), v(3), v(4), v(5)];
            if let Some(a) = &cal {
                // the matrix maps raw channels to outputs (N, N·L); rows = outputs
                let raw = d;
                for (i, di) in d.iter_mut().enumerate() {
                    *di = (0..6).map(|k| a[i][k] * raw[k]).sum();
                }
            }
            let f = [d[0], d[1], d[2]];
            (f, add([d[3] * lu, d[4] * lu, d[5] * lu], cross(f, o)))
        };
        let mut cop = [-m[1] / f[2], m[0] / f[2], 0.0];
        if let Some(p) = &poly {
            let (x, y) = (cop[0] / lu, cop[1] / lu);
            let dx = (p[0] * y.powi(4) + p[1] * y.powi(2) + p[2]) * x.powi(3)
                + (p[3] * y.powi(4) + p[4] * y.powi(2) + p[5]) * x;
            let dy = (p[6] * x.powi(4) + p[7] * x.powi(2) + p[8]) * y.powi(3)
                + (p[9] * x.powi(4) + p[10] * x.powi(2) + p[11]) * y;
            cop[0] = (x - dx) * lu;
            cop[1] = (y - dy) * lu;
        }
        let fl = rot(&r, f);
        let ml = rot(&r, m);
        w.force_n.push(fl);
        w.moment_nm.push(ml);
        if cop[0].is_finite() && cop[1].is_finite() {
            let tzv = rot(&r, add(m, cross(f, cop)));
            w.cop_m.push(add(rot(&r, cop), centre));
            w.tz_nm.push(tzv[vert]);
        } else {
            w.cop_m.push([f64::NAN; 3]);
            w.tz_nm.push(f64::NAN);
        }
    }
    Ok(w)
}

/// Set CoP and free moment to NaN where |vertical force| < `fz_threshold_n`. Without the plate
/// geometry, "vertical" is taken per plate as the lab axis with the largest RMS force (the
/// normal's axis for any loaded plate); use [`mask_cop_with`] to give the plates.
pub fn mask_cop(pd: &mut PlateData, fz_threshold_n: f64) {
    for p in &mut pd.plates {
        let mut ss = [0.0; 3];
        for f in &p.force_n {
            for k in 0..3 {
                if f[k].is_finite() {
                    ss[k] += f[k] * f[k];
                }
            }
        }
        let k = (0..3).max_by(|&i, &j| ss[i].total_cmp(&ss[j])).unwrap_or(2);
        mask_one(p, k, fz_threshold_n);
    }
}

/// [`mask_cop`] with "vertical" = the lab axis closest to each plate's normal.
pub fn mask_cop_with(pd: &mut PlateData, plates: &[ForcePlate], fz_threshold_n: f64) {
    for (p, g) in pd.plates.iter_mut().zip(plates) {
        mask_one(p, vertical_axis(g), fz_threshold_n);
    }
}

fn mask_one(p: &mut PlateWrench, k: usize, thr: f64) {
    for (i, f) in p.force_n.iter().enumerate() {
        // a NaN force is masked too
        if f[k].is_nan() || f[k].abs() < thr {
            if let Some(c) = p.cop_m.get_mut(i) {
                *c = [f64::NAN; 3];
            }
            if let Some(t) = p.tz_nm.get_mut(i) {
                *t = f64::NAN;
            }
        }
    }
}
