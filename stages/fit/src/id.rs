//! Inverse dynamics with OpenSim `InverseDynamicsTool` semantics.
//!
//! Coordinates: `Storage::pad(n/2)`, `Storage::lowpassIIR(fc)` (resampled to the smallest time
//! step with quintic GCV splines when the sampling is uneven; 3rd-order Butterworth forward and
//! backward), degrees to radians for rotational coordinates, then interpolating quintic GCV
//! splines give q, q̇, q̈ at the (resampled) sample times inside the time range
//! (`Storage::findIndex`: the last sample at or before each end). External loads
//! (`ExternalLoads`/`ExternalForce`): cubic GCV splines of the force, point and torque columns,
//! re-expressed in ground when given in a body frame. The generalised forces are the residuals
//! of the equations of motion ignoring constraints (`calcResidualForceIgnoringConstraints`):
//! every coordinate, dependent ones included, takes its value from the file and gets its own
//! column, in multibody-tree order, named `<coord>_moment` (rotational) or `<coord>_force`.

use crate::error::{FitError, Result};
use crate::filter::{self, Series};
use crate::gcv::GcvSpline;
use crate::modelinfo::{motion_types, tree_order, OsimMotion};
use gaitlab_body::{coordinate_forces, forward_kinematics, inverse_dynamics, ExternalLoad, Model, ModelDef, Workspace};
use gaitlab_opensim::setup::ExternalForceDef;
use nalgebra::Vector3;
use std::path::{Path, PathBuf};

/// Loads ready to evaluate: the force definitions and splines of their data columns.
#[derive(Debug, Clone)]
pub struct ExternalLoadsData {
    pub forces: Vec<ExternalForceDef>,
    /// Per force: force, point, torque splines (x, y, z), None when the identifier is empty.
    splines: Vec<[Option<[GcvSpline; 3]>; 3]>,
    pub source: PathBuf,
}

impl ExternalLoadsData {
    /// Fit the loads' columns of `data` (cubic interpolating GCV splines, as `ExternalForce`).
    pub fn new(forces: Vec<ExternalForceDef>, data: &Series, source: &Path) -> Result<Self> {
        let mut splines = vec![];
        for f in &forces {
            let mut three: [Option<[GcvSpline; 3]>; 3] = [None, None, None];
            for (slot, id) in [&f.force_identifier, &f.point_identifier, &f.torque_identifier]
                .into_iter()
                .enumerate()
            {
                let id = id.trim();
                if id.is_empty() || id == "Unassigned" {
                    continue;
                }
                // Storage::getColumnIndicesForIdentifier: columns whose label starts with
                // the identifier, in file order; the first three are x, y, z.
                let cols: Vec<usize> = data
                    .names
                    .iter()
                    .enumerate()
                    .filter(|(_, n)| n.starts_with(id))
                    .map(|(k, _)| k)
                    .collect();
                if cols.len() < 3 {
                    return Err(FitError::data(
                        source,
                        id,
                        format!(
                            "ExternalForce '{}': {} column(s) start with this identifier, 3 needed",
                            f.name,
                            cols.len()
                        ),
                    ));
                }
                let mut axes = vec![];
                for &k in &cols[..3] {
                    let col = &data.names[k];
                    let v = &data.cols[k];
                    let (t, y): (Vec<f64>, Vec<f64>) = data
                        .time
                        .iter()
                        .zip(v)
                        .filter(|(_, y)| y.is_finite())
                        .map(|(t, y)| (*t, *y))
                        .unzip();
                    axes.push(GcvSpline::new(3, &t, &y).map_err(|e| FitError::data(source, col, e))?);
                }
                let [a, b, c]: [GcvSpline; 3] = axes.try_into().unwrap();
                three[slot] = Some([a, b, c]);
            }
            splines.push(three);
        }
        Ok(ExternalLoadsData {
            forces,
            splines,
            source: source.to_path_buf(),
        })
    }

    /// Loads at time `t` in the ground frame, for the pose already in `ws` (positions needed
    /// when a force or point is expressed in a body frame). Unknown bodies are an error.
    pub fn loads_at(&self, model: &Model, ws: &Workspace<f64>, t: f64) -> Result<Vec<ExternalLoad<f64>>> {
        let mut out = vec![];
        let ev = |s: &Option<[GcvSpline; 3]>| {
            s.as_ref()
                .map(|s| Vector3::new(s[0].eval(0, t), s[1].eval(0, t), s[2].eval(0, t)))
        };
        for (f, sp) in self.forces.iter().zip(&self.splines) {
            let body = model.body_index(&f.applied_to_body).ok_or_else(|| {
                FitError::data(
                    &self.source,
                    &f.applied_to_body,
                    format!("ExternalForce '{}': body not in the model", f.name),
                )
            })?;
            let frame_rot = |name: &str| -> Result<Option<usize>> {
                if name.is_empty() || name == "ground" {
                    Ok(None)
                } else {
                    model.body_index(name).map(Some).ok_or_else(|| {
                        FitError::data(
                            &self.source,
                            name,
                            format!("ExternalForce '{}': frame not in the model", f.name),
                        )
                    })
                }
            };
            let fb = frame_rot(&f.force_expressed_in_body)?;
            let pb = frame_rot(&f.point_expressed_in_body)?;
            let mut force = ev(&sp[0]).unwrap_or_else(Vector3::zeros);
            let mut torque = ev(&sp[2]).unwrap_or_else(Vector3::zeros);
            if let Some(b) = fb {
                force = ws.body_rotation(b) * force;
                torque = ws.body_rotation(b) * torque;
            }
            let point = match ev(&sp[1]) {
                None => ws.body_position(body),
                Some(p) => match pb {
                    None => p,
                    Some(b) => ws.body_position(b) + ws.body_rotation(b) * p,
                },
            };
            out.push(ExternalLoad {
                body,
                force,
                point,
                torque,
            });
        }
        Ok(out)
    }
}

/// ID settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IdOptions {
    /// Low-pass cut-off for the coordinates (Hz); negative: no filtering (OpenSim default -1).
    pub lowpass_hz: f64,
    pub time_range: [f64; 2],
    /// Reproduce Simbody's `FunctionBased` H-dot (OpenSim's numbers); false = exact physics.
    pub simbody_hdot: bool,
}

impl Default for IdOptions {
    fn default() -> Self {
        IdOptions {
            lowpass_hz: -1.0,
            time_range: [f64::NEG_INFINITY, f64::INFINITY],
            simbody_hdot: true,
        }
    }
}

/// Generalised forces per frame.
#[derive(Debug, Clone, PartialEq)]
pub struct IdResult {
    pub times: Vec<f64>,
    /// Column labels (`pelvis_tilt_moment`, ..., `pelvis_tx_force`, ...), tree order.
    pub labels: Vec<String>,
    /// Model coordinate of each column.
    pub coordinates: Vec<usize>,
    /// `forces[frame][column]`.
    pub forces: Vec<Vec<f64>>,
    /// Indices (into `labels`) of the six floating-base residuals, if the model has one.
    pub residual_columns: Vec<usize>,
}

impl IdResult {
    /// RMS over frames of every column.
    pub fn rms(&self) -> Vec<f64> {
        let n = self.forces.len().max(1) as f64;
        (0..self.labels.len())
            .map(|k| (self.forces.iter().map(|r| r[k] * r[k]).sum::<f64>() / n).sqrt())
            .collect()
    }
    /// (label, RMS) of the floating-base residuals.
    pub fn residual_rms(&self) -> Vec<(String, f64)> {
        let r = self.rms();
        self.residual_columns
            .iter()
            .map(|&k| (self.labels[k].clone(), r[k]))
            .collect()
    }
}

/// The model ID runs on: every coordinate unlocked and independent (couplers removed), so each
/// takes its value from the coordinates file, as OpenSim's ID ignores constraints.
pub fn id_model(model: &Model) -> Result<Model> {
    let mut def: ModelDef = model.def().clone();
    def.couplers.clear();
    for j in &mut def.joints {
        for c in &mut j.coordinates {
            c.locked = false;
        }
    }
    Model::new(def).map_err(|e| FitError::Numeric(format!("cannot build the ID model: {e}")))
}

/// Coordinates as read from a `.mot`/`.sto`: the processing OpenSim applies before ID
/// (pad, low-pass, degrees to radians). Returns the processed series (radians).
pub fn prepare_coordinates(model: &Model, coords: &Series, in_degrees: bool, lowpass_hz: f64) -> Result<Series> {
    let mut st = coords.clone();
    if lowpass_hz >= 0.0 {
        st = filter::pad(&st, st.len() / 2);
        st = filter::lowpass_iir(&st, lowpass_hz).map_err(FitError::Numeric)?;
    }
    if in_degrees {
        let mt = motion_types(model);
        for (k, name) in st.names.clone().iter().enumerate() {
            if let Some(c) = model.coordinate_index(name) {
                if mt[c] == OsimMotion::Rotational {
                    for v in st.cols[k].iter_mut() {
                        *v = v.to_radians();
                    }
                }
            }
        }
    }
    Ok(st)
}

/// `Storage::findIndex`: last index with time <= t (0 if none).
fn find_index(t: &[f64], x: f64) -> usize {
    let mut i = 0;
    while i < t.len() && !(x < t[i]) {
        i += 1;
    }
    i.saturating_sub(1)
}

/// Inverse dynamics of a trial. `coords`: coordinate columns named like the model's
/// coordinates (missing ones held at their default), `in_degrees` as the file says.
pub fn inverse_dynamics_trial(
    model: &Model,
    coords: &Series,
    in_degrees: bool,
    loads: Option<&ExternalLoadsData>,
    opts: &IdOptions,
) -> Result<IdResult> {
    let idm = id_model(model)?;
    let st = prepare_coordinates(&idm, coords, in_degrees, opts.lowpass_hz)?;
    if st.len() < 6 {
        return Err(FitError::Numeric(format!(
            "only {} coordinate samples: quintic splines need 6",
            st.len()
        )));
    }
    // splines per model coordinate
    let nc = idm.n_coordinates();
    let mut spl: Vec<Option<GcvSpline>> = vec![None; nc];
    for c in 0..nc {
        let name = &idm.coordinate(c).def.name;
        if let Some(col) = st.col(name) {
            spl[c] = Some(
                GcvSpline::new(5, &st.time, col).map_err(|e| FitError::Numeric(format!("coordinate '{name}': {e}")))?,
            );
        }
    }
    let first = st.time[0];
    let last = *st.time.last().unwrap();
    let t0 = if first > opts.time_range[0] {
        first
    } else {
        opts.time_range[0]
    };
    let t1 = if last < opts.time_range[1] {
        last
    } else {
        opts.time_range[1]
    };
    if t0 > t1 {
        return Err(FitError::Numeric(format!(
            "time range [{}, {}] does not overlap the coordinates [{first}, {last}]",
            opts.time_range[0], opts.time_range[1]
        )));
    }
    let (i0, i1) = (find_index(&st.time, t0), find_index(&st.time, t1));
    let order = tree_order(&idm);
    let mt = motion_types(&idm);
    let labels: Vec<String> = order
        .iter()
        .map(|&c| {
            format!(
                "{}_{}",
                idm.coordinate(c).def.name,
                if mt[c] == OsimMotion::Rotational {
                    "moment"
                } else {
                    "force"
                }
            )
        })
        .collect();
    let residual_columns = match idm.floating_base() {
        Some(j) => order
            .iter()
            .enumerate()
            .filter(|(_, &c)| idm.coordinate(c).joint == j)
            .map(|(k, _)| k)
            .collect(),
        None => vec![],
    };
    // every coordinate is free in the ID model: gen index g = model coordinate index order
    let n = idm.ndof();
    let mut ws = Workspace::<f64>::new(&idm);
    ws.set_simbody_hdot(opts.simbody_hdot);
    let (mut q, mut qd, mut qdd, mut tau) = (vec![0.0; n], vec![0.0; n], vec![0.0; n], vec![0.0; n]);
    let mut out = IdResult {
        times: vec![],
        labels,
        coordinates: order.clone(),
        forces: vec![],
        residual_columns,
    };
    for i in i0..=i1 {
        let t = st.time[i];
        for g in 0..n {
            let c = idm.gen_coordinate(g);
            match &spl[c] {
                Some(s) => {
                    q[g] = s.eval(0, t);
                    qd[g] = s.eval(1, t);
                    qdd[g] = s.eval(2, t);
                }
                None => {
                    q[g] = idm.coordinate(c).def.default_value;
                    qd[g] = 0.0;
                    qdd[g] = 0.0;
                }
            }
        }
        let ext = match loads {
            Some(l) => {
                forward_kinematics(&idm, &mut ws, &q);
                l.loads_at(&idm, &ws, t)?
            }
            None => vec![],
        };
        inverse_dynamics(&idm, &mut ws, &q, &qd, &qdd, &ext, &mut tau);
        let cf = coordinate_forces(&ws);
        out.times.push(t);
        out.forces.push(order.iter().map(|&c| cf[c]).collect());
    }
    Ok(out)
}

/// Re-express external loads about a point fixed on a body (thesis §1.8: the hindfoot /
/// calcaneus origin): the same wrench with `point` = that body point and
/// `torque' = torque + (p_old − p_new) × F`. Returns (force, new point, torque) in ground.
pub fn wrench_about(load: &ExternalLoad<f64>, new_point: Vector3<f64>) -> (Vector3<f64>, Vector3<f64>, Vector3<f64>) {
    let m = load.torque + (load.point - new_point).cross(&load.force);
    (load.force, new_point, m)
}

/// Loads of every frame re-expressed about the origin (+ `offset` in body frame) of the
/// body each force is applied to, using the coordinates of the ID result's frames.
/// Columns per force: `<name>_force_v{x,y,z}`, `<name>_force_p{x,y,z}`, `<name>_torque_{x,y,z}`.
pub fn loads_about_bodies(
    model: &Model,
    coords: &Series,
    in_degrees: bool,
    loads: &ExternalLoadsData,
    opts: &IdOptions,
    offset: Vector3<f64>,
) -> Result<Series> {
    let idm = id_model(model)?;
    let st = prepare_coordinates(&idm, coords, in_degrees, opts.lowpass_hz)?;
    let nc = idm.n_coordinates();
    let mut spl: Vec<Option<GcvSpline>> = vec![None; nc];
    for c in 0..nc {
        if let Some(col) = st.col(&idm.coordinate(c).def.name) {
            spl[c] = Some(GcvSpline::new(5, &st.time, col).map_err(FitError::Numeric)?);
        }
    }
    let t0 = st.time[0].max(opts.time_range[0]);
    let t1 = st.time.last().unwrap().min(opts.time_range[1]);
    let (i0, i1) = (find_index(&st.time, t0), find_index(&st.time, t1));
    let mut names = vec![];
    for f in &loads.forces {
        for (k, ax) in ["x", "y", "z"].iter().enumerate() {
            let _ = k;
            names.push(format!("{}_force_v{ax}", f.name));
        }
        for ax in ["x", "y", "z"] {
            names.push(format!("{}_force_p{ax}", f.name));
        }
        for ax in ["x", "y", "z"] {
            names.push(format!("{}_torque_{ax}", f.name));
        }
    }
    let mut cols = vec![vec![]; names.len()];
    let mut times = vec![];
    let mut ws = Workspace::<f64>::new(&idm);
    let mut q = vec![0.0; idm.ndof()];
    for i in i0..=i1 {
        let t = st.time[i];
        for (g, qg) in q.iter_mut().enumerate() {
            let c = idm.gen_coordinate(g);
            *qg = spl[c]
                .as_ref()
                .map_or(idm.coordinate(c).def.default_value, |s| s.eval(0, t));
        }
        forward_kinematics(&idm, &mut ws, &q);
        let ls = loads.loads_at(&idm, &ws, t)?;
        for (k, l) in ls.iter().enumerate() {
            let p = ws.body_position(l.body) + ws.body_rotation(l.body) * offset;
            let (f, p, m) = wrench_about(l, p);
            for a in 0..3 {
                cols[9 * k + a].push(f[a]);
                cols[9 * k + 3 + a].push(p[a]);
                cols[9 * k + 6 + a].push(m[a]);
            }
        }
        times.push(t);
    }
    Ok(Series {
        time: times,
        names,
        cols,
    })
}
