//! Tracking references (experimental data) and the OpenSim loader.

use std::path::{Path, PathBuf};

use gaitlab_body::{Model, MotionType};
use gaitlab_mocap::signal::{filtfilt, Butterworth};
use gaitlab_opensim::storage::read_storage;

use crate::GaitError;

/// Ground reactions of one foot, everything in the ground frame: force applied at `point`
/// (e.g. the centre of pressure) plus a free `torque`.
#[derive(Debug, Clone, PartialEq)]
pub struct FootGrf {
    /// Model body the reaction acts on (the hindfoot / calcaneus, e.g. `calcn_r`).
    pub body: String,
    /// Sample times (s).
    pub time: Vec<f64>,
    pub force: Vec<[f64; 3]>,
    pub point: Vec<[f64; 3]>,
    pub torque: Vec<[f64; 3]>,
    /// Stance flag per sample.
    pub stance: Vec<bool>,
}

/// Experimental markers (ground frame, m), one row of `3 n` values per time of
/// [`TrackingReference::time`].
#[derive(Debug, Clone, PartialEq)]
pub struct MarkerReference {
    pub names: Vec<String>,
    pub rows: Vec<Vec<f64>>,
    /// Relative weight per marker (e.g. the IK task set's); empty = all equal. Normalised to
    /// a mean of 1 over the tracked markers, so `sigma_marker_m` stays the typical tolerance.
    pub weights: Vec<f64>,
}

/// What is tracked: coordinates per DOF (radians / metres; smooth — filter first), optional
/// markers and optional ground reactions per foot with stance flags.
#[derive(Debug, Clone, PartialEq)]
pub struct TrackingReference {
    /// Sample times of `q` (and markers), increasing; the solve spans `[time[0], time[last]]`.
    pub time: Vec<f64>,
    /// DOF names, in the order of `q`.
    pub dof_names: Vec<String>,
    /// `q[i][k]`: DOF `i` at sample `k`.
    pub q: Vec<Vec<f64>>,
    pub markers: Option<MarkerReference>,
    pub grf: Vec<FootGrf>,
}

/// Natural cubic spline through `(t, y)`: value, first, second and third derivative.
#[derive(Debug, Clone)]
pub struct Spline {
    t: Vec<f64>,
    y: Vec<f64>,
    m: Vec<f64>, // second derivatives at knots
}

impl Spline {
    pub fn new(t: &[f64], y: &[f64]) -> Spline {
        let n = t.len();
        let mut m = vec![0.0; n];
        if n > 2 {
            // Tridiagonal solve (natural end conditions).
            let mut a = vec![0.0; n];
            let mut b = vec![0.0; n];
            let mut c = vec![0.0; n];
            let mut d = vec![0.0; n];
            b[0] = 1.0;
            b[n - 1] = 1.0;
            for i in 1..n - 1 {
                let h0 = t[i] - t[i - 1];
                let h1 = t[i + 1] - t[i];
                a[i] = h0 / 6.0;
                b[i] = (h0 + h1) / 3.0;
                c[i] = h1 / 6.0;
                d[i] = (y[i + 1] - y[i]) / h1 - (y[i] - y[i - 1]) / h0;
            }
            for i in 1..n {
                let w = a[i] / b[i - 1];
                b[i] -= w * c[i - 1];
                d[i] -= w * d[i - 1];
            }
            m[n - 1] = d[n - 1] / b[n - 1];
            for i in (0..n - 1).rev() {
                m[i] = (d[i] - c[i] * m[i + 1]) / b[i];
            }
        }
        Spline {
            t: t.to_vec(),
            y: y.to_vec(),
            m,
        }
    }

    /// `[y, y', y'', y''']` at `x` (clamped to the knot range).
    pub fn eval(&self, x: f64) -> [f64; 4] {
        let n = self.t.len();
        if n == 1 {
            return [self.y[0], 0.0, 0.0, 0.0];
        }
        let x = x.clamp(self.t[0], self.t[n - 1]);
        let i = match self.t.partition_point(|v| *v <= x) {
            0 => 0,
            k => (k - 1).min(n - 2),
        };
        let h = self.t[i + 1] - self.t[i];
        let (a, b) = ((self.t[i + 1] - x) / h, (x - self.t[i]) / h);
        let (m0, m1, y0, y1) = (self.m[i], self.m[i + 1], self.y[i], self.y[i + 1]);
        let y = a * y0 + b * y1 + ((a * a * a - a) * m0 + (b * b * b - b) * m1) * h * h / 6.0;
        let yd = (y1 - y0) / h - (3.0 * a * a - 1.0) / 6.0 * h * m0 + (3.0 * b * b - 1.0) / 6.0 * h * m1;
        let ydd = a * m0 + b * m1;
        let yddd = (m1 - m0) / h;
        [y, yd, ydd, yddd]
    }
}

/// Linear interpolation of a sampled series (clamped).
pub fn interp(t: &[f64], y: &[f64], x: f64) -> f64 {
    let n = t.len();
    if x <= t[0] {
        return y[0];
    }
    if x >= t[n - 1] {
        return y[n - 1];
    }
    let k = t.partition_point(|v| *v <= x).clamp(1, n - 1);
    let w = (x - t[k - 1]) / (t[k] - t[k - 1]);
    y[k - 1] * (1.0 - w) + y[k] * w
}

impl TrackingReference {
    /// Check sizes and names against the model (every model DOF must be present).
    pub fn validate(&self, model: &Model) -> Result<(), GaitError> {
        let n = self.time.len();
        if n < 4 {
            return Err(GaitError::Input(format!("reference has {n} samples, need at least 4")));
        }
        if self.time.windows(2).any(|w| !(w[1] > w[0])) {
            return Err(GaitError::Input("reference times must increase".into()));
        }
        if self.q.len() != self.dof_names.len() {
            return Err(GaitError::Input("q and dof_names differ in length".into()));
        }
        for (i, c) in self.q.iter().enumerate() {
            if c.len() != n || c.iter().any(|v| !v.is_finite()) {
                return Err(GaitError::Input(format!(
                    "coordinate '{}' has wrong length or non-finite values",
                    self.dof_names[i]
                )));
            }
        }
        for d in model.dof_names() {
            if !self.dof_names.iter().any(|x| x == d) {
                return Err(GaitError::Input(format!(
                    "model DOF '{d}' missing from the reference coordinates"
                )));
            }
        }
        for f in &self.grf {
            if model.body_index(&f.body).is_none() {
                return Err(GaitError::Input(format!("GRF body '{}' not in the model", f.body)));
            }
            let m = f.time.len();
            if f.force.len() != m || f.point.len() != m || f.torque.len() != m || f.stance.len() != m || m < 2 {
                return Err(GaitError::Input(format!(
                    "GRF of '{}' has inconsistent lengths",
                    f.body
                )));
            }
        }
        if let Some(mk) = &self.markers {
            if mk.rows.len() != n || mk.rows.iter().any(|r| r.len() != 3 * mk.names.len()) {
                return Err(GaitError::Input("marker reference has wrong shape".into()));
            }
        }
        Ok(())
    }
}

/// The enabled forces of an `ExternalLoads` XML (parsed by `gaitlab_opensim::setup`'s ExternalLoads
/// parser, the project's one): `(body, force id, point id, torque id)` per force, and the data
/// file (resolved against the XML's folder). Tracking takes forces and points in ground only.
pub fn read_external_loads(path: &Path) -> Result<(Vec<(String, String, String, String)>, Option<PathBuf>), GaitError> {
    let (defs, datafile) =
        gaitlab_opensim::setup::parse_external_loads(path).map_err(|e| GaitError::Input(e.to_string()))?;
    let mut out = vec![];
    for d in defs {
        for (tag, v) in [
            ("force_expressed_in_body", &d.force_expressed_in_body),
            ("point_expressed_in_body", &d.point_expressed_in_body),
        ] {
            if v != "ground" {
                return Err(GaitError::Input(format!(
                    "{}: {tag} = '{v}' not supported (only ground)",
                    path.display()
                )));
            }
        }
        out.push((
            d.applied_to_body,
            d.force_identifier,
            d.point_identifier,
            d.torque_identifier,
        ));
    }
    if out.is_empty() {
        return Err(GaitError::Input(format!(
            "{}: no enabled ExternalForce",
            path.display()
        )));
    }
    Ok((out, datafile))
}

/// Options of [`load_opensim_reference`].
#[derive(Debug, Clone)]
pub struct LoadOptions {
    /// Low-pass cut-off applied to the coordinates before cropping (Hz; 0 = none). OpenSim's ID
    /// tool default: 6 Hz.
    pub coordinate_cutoff_hz: f64,
    /// Vertical-force threshold for stance (N).
    pub stance_threshold_n: f64,
    /// Vertical axis index (OpenSim: 1 = y).
    pub vertical: usize,
}

impl Default for LoadOptions {
    fn default() -> Self {
        LoadOptions {
            coordinate_cutoff_hz: 6.0,
            stance_threshold_n: 20.0,
            vertical: 1,
        }
    }
}

/// Coordinates (`cols[g]` per model DOF `g`, SI, sampled at `time`) low-pass filtered
/// (4th-order zero-phase Butterworth at `cutoff_hz`, 0 = none) over the whole record, then
/// resampled by a natural cubic spline on a uniform grid spanning exactly `[t0, t1]` at the
/// record's rate. Returns (grid, DOF names, `q[g][k]`).
pub fn coordinates_on_grid(
    model: &Model,
    time: &[f64],
    cols: &[Vec<f64>],
    t0: f64,
    t1: f64,
    cutoff_hz: f64,
) -> Result<(Vec<f64>, Vec<String>, Vec<Vec<f64>>), GaitError> {
    if time.len() < 4 {
        return Err(GaitError::Input("fewer than 4 coordinate samples".into()));
    }
    let rate = (time.len() - 1) as f64 / (time[time.len() - 1] - time[0]);
    let bw = if cutoff_hz > 0.0 {
        Some(Butterworth::lowpass(4, cutoff_hz, rate).map_err(|e| GaitError::Input(format!("{e:?}")))?)
    } else {
        None
    };
    let inside = time.iter().filter(|&&t| t >= t0 - 1e-9 && t <= t1 + 1e-9).count();
    if inside < 4 {
        return Err(GaitError::Input(format!(
            "fewer than 4 coordinate samples in [{t0}, {t1}]"
        )));
    }
    let ns = (((t1 - t0) * rate).round() as usize).max(3) + 1;
    let tq: Vec<f64> = (0..ns).map(|k| t0 + (t1 - t0) * k as f64 / (ns - 1) as f64).collect();
    let mut q = vec![];
    for col in cols {
        let v = match &bw {
            Some(b) => filtfilt(col, b),
            None => col.clone(),
        };
        let sp = Spline::new(time, &v);
        q.push(tq.iter().map(|&t| sp.eval(t)[0]).collect());
    }
    Ok((tq, model.dof_names().iter().map(|s| s.to_string()).collect(), q))
}

/// The ground reactions of an OpenSim ExternalLoads XML (its `<datafile>`, relative to the XML,
/// or `grf` given explicitly) on `[t0, t1]`, one [`FootGrf`] per ExternalForce, stance where the
/// vertical force exceeds `opts.stance_threshold_n`.
pub fn external_loads_grf(
    model: &Model,
    xml: &Path,
    grf: Option<&Path>,
    t0: f64,
    t1: f64,
    opts: &LoadOptions,
) -> Result<Vec<FootGrf>, GaitError> {
    let mut feet = vec![];
    let (forces, datafile) = read_external_loads(xml)?;
    let grf_path = match (grf, datafile) {
        (Some(p), _) => p.to_path_buf(),
        (None, Some(d)) => d,
        (None, None) => return Err(GaitError::Input("no GRF data file (give one or set <datafile>)".into())),
    };
    let gs = read_storage(&grf_path).map_err(|e| GaitError::Input(e.to_string()))?;
    let gt = gs
        .table
        .require("time_s")
        .map_err(|e| GaitError::Input(e.to_string()))?
        .to_vec();
    let gk: Vec<usize> = (0..gt.len()).filter(|&k| gt[k] >= t0 && gt[k] <= t1).collect();
    for (body, fid, pid, tid) in forces {
        if model.body_index(&body).is_none() {
            return Err(GaitError::Input(format!(
                "ExternalForce body '{body}' not in the model"
            )));
        }
        let col3 = |id: &str| -> Result<Vec<[f64; 3]>, GaitError> {
            let c: Vec<&[f64]> = ["x", "y", "z"]
                .iter()
                .map(|a| {
                    gs.table.get(&format!("{id}{a}")).ok_or_else(|| {
                        GaitError::Input(format!("GRF column '{id}{a}' missing in {}", grf_path.display()))
                    })
                })
                .collect::<Result<_, _>>()?;
            Ok(gk.iter().map(|&k| [c[0][k], c[1][k], c[2][k]]).collect())
        };
        let force = col3(&fid)?;
        let point = col3(&pid)?;
        let torque = col3(&tid)?;
        let stance = force
            .iter()
            .map(|f| f[opts.vertical] > opts.stance_threshold_n)
            .collect();
        feet.push(FootGrf {
            body,
            time: gk.iter().map(|&k| gt[k]).collect(),
            force,
            point,
            torque,
            stance,
        });
    }
    Ok(feet)
}

/// The earliest gait cycle in a set of ground reactions: consecutive stance onsets of one
/// body inside `[t_min, t_max]` (a whole cycle of that foot; the loads file covers every
/// contact). Returns (body, start, end).
pub fn stance_cycle(grf: &[FootGrf], t_min: f64, t_max: f64) -> Option<(String, f64, f64)> {
    let mut best: Option<(String, f64, f64)> = None;
    for f in grf {
        let onsets: Vec<f64> = (1..f.time.len())
            .filter(|&k| f.stance[k] && !f.stance[k - 1])
            .map(|k| f.time[k])
            .filter(|&t| t >= t_min && t <= t_max)
            .collect();
        if let Some(w) = onsets.windows(2).next() {
            if best.as_ref().is_none_or(|b| w[0] < b.1) {
                best = Some((f.body.clone(), w[0], w[1]));
            }
        }
    }
    best
}

/// Load coordinates (`.mot`/`.sto`) and ExternalLoads (`.xml` naming a GRF `.mot`, or `grf`
/// given explicitly) for `[t0, t1]`.
pub fn load_opensim_reference(
    model: &Model,
    coordinates: &Path,
    loads_xml: Option<&Path>,
    grf: Option<&Path>,
    t0: f64,
    t1: f64,
    opts: &LoadOptions,
) -> Result<TrackingReference, GaitError> {
    if !(t1 > t0) {
        return Err(GaitError::Input(format!("end time {t1} must exceed start time {t0}")));
    }
    let st = read_storage(coordinates).map_err(|e| GaitError::Input(e.to_string()))?;
    let deg = st.in_degrees.unwrap_or(false);
    let time = st
        .table
        .require("time_s")
        .map_err(|e| GaitError::Input(e.to_string()))?
        .to_vec();
    if time.len() < 4 {
        return Err(GaitError::Input("coordinate file has fewer than 4 rows".into()));
    }
    if t0 < time[0] - 1e-9 || t1 > time[time.len() - 1] + 1e-9 {
        return Err(GaitError::Input(format!(
            "requested [{t0}, {t1}] outside the coordinate file's time range [{}, {}]",
            time[0],
            time[time.len() - 1]
        )));
    }
    let mut cols = vec![];
    for name in model.dof_names() {
        let col = st
            .table
            .columns()
            .find(|(c, _)| {
                let parts: Vec<&str> = c.split('/').filter(|p| !p.is_empty()).collect();
                match parts.as_slice() {
                    [.., n, "value"] => n == &name,
                    [.., n] => n == &name,
                    [] => false,
                }
            })
            .map(|(_, v)| v.to_vec())
            .ok_or_else(|| GaitError::Input(format!("coordinate '{name}' missing from {}", coordinates.display())))?;
        let g = model.dof_index(name).unwrap();
        let rot = model.coordinate(model.gen_coordinate(g)).def.motion != MotionType::Translational;
        cols.push(
            col.iter()
                .map(|x| if deg && rot { x.to_radians() } else { *x })
                .collect::<Vec<f64>>(),
        );
    }
    let (tq, dof_names, q) = coordinates_on_grid(model, &time, &cols, t0, t1, opts.coordinate_cutoff_hz)?;

    let feet = match loads_xml {
        Some(xml) => external_loads_grf(model, xml, grf, t0 - 0.05, t1 + 0.05, opts)?,
        None => vec![],
    };
    Ok(TrackingReference {
        time: tq,
        dof_names,
        q,
        markers: None,
        grf: feet,
    })
}
