//! Model scaling and marker placement with OpenSim Scale Tool semantics
//! (`ModelScaler`, `Measurement`, `Model::scale`, `Body::scaleInertialProperties`,
//! `MarkerPlacer`), on body's `ModelDef`.
//!
//! * Measurement scale factor = mean over its marker pairs of (experimental distance averaged
//!   over the static frames in the time range) / (model distance in the default pose), applied
//!   to the listed axes of the listed bodies; manual scales overwrite whole segments; steps run
//!   in the given order. Optional (thesis §2.4) left/right symmetry: `_r`/`_l` body pairs get
//!   the mean of their factors.
//! * Scaling: COM, joint frame translations (by the factors of the body the frame is on),
//!   translation functions of custom joints that are not pure degrees of freedom (wrapped in a
//!   `MultiplierFunction` with `|axis| · s_parent`), markers, contact locations; inertia as
//!   OpenSim (uniform: `I s²`; otherwise the cylinder-equivalent rule about the axis of least
//!   inertia); masses by `sx sy sz` unless the mass distribution is preserved; finally every
//!   body's mass and inertia are multiplied so the total equals the subject mass.
//! * Marker placement: IK of the time-averaged static pose from the default pose (marker and
//!   coordinate tasks, couplers exact), model markers absent from the static file deleted,
//!   non-fixed markers moved onto the experimental positions (expressed in their body frame).

use crate::error::{FitError, Result};
use crate::ik::{CoordinateTarget, CoordinateTask, IkMethod, IkOptions, IkSolver, MarkerFrames, MarkerTask};
use gaitlab_body::{forward_kinematics, marker_positions, Function, Model, ModelDef, Workspace, GROUND};
use gaitlab_opensim::osim::axis_factor;
use gaitlab_opensim::setup::{Measurement, ScaleFactors, ScaleSettings, ScalingStep};
use nalgebra::{Matrix3, Vector3};

/// Result of one measurement.
#[derive(Debug, Clone, PartialEq)]
pub struct MeasurementReport {
    pub name: String,
    /// (pair, model distance, experimental distance) in metres.
    pub pairs: Vec<(String, String, f64, f64)>,
    /// NaN when a marker is missing (the measurement is then not used, as OpenSim).
    pub factor: f64,
}

/// Every marker of an applied measurement must be in the model (`model_src` names it in the
/// error) and in the static marker data.
pub fn check_measurement_markers(
    model: &Model,
    model_src: &std::path::Path,
    data: &MarkerFrames,
    measurements: &[Measurement],
) -> Result<()> {
    for m in measurements.iter().filter(|m| m.apply) {
        for (a, b) in &m.marker_pairs {
            for mk in [a, b] {
                if model.marker_index(mk).is_none() {
                    return Err(FitError::data(
                        model_src,
                        mk,
                        format!("marker of measurement '{}' is not in the model", m.name),
                    ));
                }
                if data.index_of(mk).is_none() {
                    return Err(FitError::data(
                        &data.source,
                        mk,
                        format!("marker of measurement '{}' is not in the marker file", m.name),
                    ));
                }
            }
        }
    }
    Ok(())
}

/// `MarkerData::findFrameRange`: start = last frame with time <= t0, end = first frame at
/// or after start with time >= t1 (whole file when none).
pub fn find_frame_range(times: &[f64], t0: f64, t1: f64) -> (usize, usize) {
    let (t0, t1) = if t0 > t1 { (t1, t0) } else { (t0, t1) };
    let n = times.len();
    let mut s = 0;
    for i in (0..n).rev() {
        if times[i] <= t0 {
            s = i;
            break;
        }
    }
    let mut e = n - 1;
    for (i, &t) in times.iter().enumerate().skip(s) {
        if t >= t1 {
            e = i;
            break;
        }
    }
    (s, e)
}

/// Distances between model markers in the default pose.
fn model_distance(model: &Model, ws: &mut Workspace<f64>, pos: &mut [Vector3<f64>], a: &str, b: &str) -> Option<f64> {
    let (ia, ib) = (model.marker_index(a)?, model.marker_index(b)?);
    forward_kinematics(model, ws, &model.default_q());
    marker_positions(model, ws, pos);
    Some((pos[ia] - pos[ib]).norm())
}

/// Mean experimental distance over frames [s, e] (frames where either marker is missing are
/// skipped; NaN when none remain or a marker is absent from the file).
fn experimental_distance(data: &MarkerFrames, a: &str, b: &str, s: usize, e: usize) -> f64 {
    let (Some(ia), Some(ib)) = (data.index_of(a), data.index_of(b)) else {
        return f64::NAN;
    };
    let mut sum = 0.0;
    let mut n = 0usize;
    for f in s..=e {
        let d = (data.xyz[f][ib] - data.xyz[f][ia]).norm();
        if d.is_finite() {
            sum += d;
            n += 1;
        }
    }
    if n == 0 {
        f64::NAN
    } else {
        sum / n as f64
    }
}

/// Compute the scale factors (`ModelScaler::processModel` before `Model::scale`).
pub fn compute_scale_factors(
    model: &Model,
    data: Option<&MarkerFrames>,
    settings: &ScaleSettings,
) -> Result<(ScaleFactors, Vec<MeasurementReport>)> {
    let mut sf: ScaleFactors = model.body_names().iter().map(|b| (b.to_string(), [1.0; 3])).collect();
    let mut reports = vec![];
    let mut ws = Workspace::<f64>::new(model);
    let mut pos = vec![Vector3::zeros(); model.n_markers()];
    for step in &settings.order {
        match step {
            ScalingStep::Measurements => {
                let active: Vec<&Measurement> = settings.measurements.iter().filter(|m| m.apply).collect();
                if active.is_empty() {
                    continue;
                }
                let data = data.ok_or_else(|| {
                    FitError::Numeric("measurements are used but no static marker file is given".into())
                })?;
                let (s, e) = find_frame_range(&data.times, settings.time_range[0], settings.time_range[1]);
                for m in active {
                    let mut rep = MeasurementReport {
                        name: m.name.clone(),
                        pairs: vec![],
                        factor: f64::NAN,
                    };
                    let mut acc = 0.0;
                    let mut ok = !m.marker_pairs.is_empty();
                    for (a, b) in &m.marker_pairs {
                        let md = model_distance(model, &mut ws, &mut pos, a, b).unwrap_or(f64::NAN);
                        let ed = experimental_distance(data, a, b, s, e);
                        rep.pairs.push((a.clone(), b.clone(), md, ed));
                        if !(md.is_finite() && ed.is_finite()) {
                            ok = false;
                        }
                        acc += ed / md;
                    }
                    if ok {
                        rep.factor = acc / m.marker_pairs.len() as f64;
                        for (body, axes) in &m.bodies {
                            if let Some(f) = sf.get_mut(body) {
                                for &a in axes {
                                    f[a] = rep.factor;
                                }
                            }
                        }
                    }
                    reports.push(rep);
                }
                // symmetry concerns the measured factors; manual scales stay as given
                if settings.symmetric {
                    symmetrize(&mut sf);
                }
            }
            ScalingStep::ManualScale => {
                for ms in settings.manual.iter().filter(|m| m.apply) {
                    if let Some(f) = sf.get_mut(&ms.segment) {
                        *f = ms.factors;
                    }
                }
            }
        }
    }
    Ok((sf, reports))
}

/// Average the factors of `<x>_r` / `<x>_l` body pairs (thesis §2.4 step 3).
pub fn symmetrize(sf: &mut ScaleFactors) {
    let names: Vec<String> = sf.keys().cloned().collect();
    for r in names.iter().filter(|n| n.ends_with("_r")) {
        let l = format!("{}_l", &r[..r.len() - 2]);
        if let (Some(a), Some(b)) = (sf.get(r).copied(), sf.get(&l).copied()) {
            let m = [(a[0] + b[0]) / 2.0, (a[1] + b[1]) / 2.0, (a[2] + b[2]) / 2.0];
            sf.insert(r.clone(), m);
            sf.insert(l, m);
        }
    }
}

fn numerically_equal(a: f64, b: f64) -> bool {
    // SimTK::isNumericallyEqual with default tolerance (SignificantReal ~ 1.5e-14 relative)
    let tol = 1.4901161193847656e-08_f64.powi(2) * 64.0; // ~1.42e-14
    (a - b).abs() <= tol * a.abs().max(b.abs()).max(1.0)
}

/// Port of `Body::scaleInertialProperties(scaleFactors, scaleMass)` on (mass, inertia).
pub fn scale_inertia(mass: &mut f64, inertia: &mut Matrix3<f64>, s: [f64; 3], scale_mass: bool) {
    let unscaled = *mass;
    let msf = (s[0] * s[1] * s[2]).abs();
    if scale_mass {
        *mass *= msf;
    }
    let m = *mass;
    let mut i = *inertia;
    if m <= f64::EPSILON {
        i *= 0.0;
    } else if numerically_equal(s[0], s[1]) && numerically_equal(s[1], s[2]) {
        if scale_mass {
            i *= msf;
        }
        i *= s[0] * s[0];
    } else {
        let axis = if i[(0, 0)] <= i[(1, 1)] {
            if i[(0, 0)] <= i[(2, 2)] {
                0
            } else {
                2
            }
        } else if i[(1, 1)] <= i[(2, 2)] {
            1
        } else {
            2
        };
        let term = 2.0 * i[(axis, axis)] / unscaled;
        let radius = if term < 0.0 { 0.0 } else { term.sqrt() };
        let oa = if axis == 0 { 1 } else { 0 };
        let term = 12.0 * (i[(oa, oa)] - 0.25 * unscaled * radius * radius) / unscaled;
        let mut length = if term < 0.0 { 0.0 } else { term.sqrt() };
        length *= s[axis];
        let (a1, a2) = match axis {
            0 => (1, 2),
            1 => (0, 2),
            _ => (0, 1),
        };
        let rad_sqr = radius * s[a1] * radius * s[a2];
        for k in 0..3 {
            i[(k, k)] = if k == axis {
                0.5 * m * rad_sqr
            } else {
                m * (length * length / 12.0 + 0.25 * rad_sqr)
            };
        }
        for r in 0..3 {
            for c in 0..3 {
                if r != c {
                    i[(r, c)] *= s[r] * s[c];
                    if scale_mass {
                        i[(r, c)] *= msf;
                    }
                }
            }
        }
    }
    *inertia = i;
}

fn mul(v: &Vector3<f64>, s: [f64; 3]) -> Vector3<f64> {
    Vector3::new(v.x * s[0], v.y * s[1], v.z * s[2])
}

/// Is this translation function left unscaled (identity of a coordinate, a pure DOF)?
fn is_dof_identity(f: &Function) -> bool {
    matches!(f, Function::Linear { slope, intercept } if *slope == 1.0 && *intercept == 0.0)
}

/// `Model::scale`: a scaled copy of `def` (see the module docs).
pub fn scale_model_def(
    def: &ModelDef,
    sf: &ScaleFactors,
    preserve_mass_distribution: bool,
    subject_mass: f64,
) -> ModelDef {
    let get = |b: &str| -> [f64; 3] {
        if b == GROUND {
            [1.0; 3]
        } else {
            sf.get(b).copied().unwrap_or([1.0; 3])
        }
    };
    let mut d = def.clone();
    for j in &mut d.joints {
        let sp = get(&j.parent);
        let sc = get(&j.child);
        j.parent_frame.translation = mul(&j.parent_frame.translation, sp);
        j.child_frame.translation = mul(&j.child_frame.translation, sc);
        for ax in j.axes[3..].iter_mut() {
            if ax.coordinate.is_some() && is_dof_identity(&ax.function) {
                continue;
            }
            let k = axis_factor(&ax.axis, sp);
            ax.function = match &ax.function {
                Function::Constant(v) => Function::Constant(v * k),
                Function::Multiplier { scale, inner } => Function::Multiplier {
                    scale: scale * k,
                    inner: inner.clone(),
                },
                f => Function::Multiplier {
                    scale: k,
                    inner: Box::new(f.clone()),
                },
            };
        }
    }
    for m in &mut d.markers {
        m.offset = mul(&m.offset, get(&m.body));
    }
    for c in &mut d.contacts {
        c.location = mul(&c.location, get(&c.body));
    }
    for b in &mut d.bodies {
        let s = get(&b.name);
        b.com = mul(&b.com, s);
        scale_inertia(&mut b.mass, &mut b.inertia, s, !preserve_mass_distribution);
    }
    if subject_mass > 0.0 {
        let total: f64 = d.bodies.iter().map(|b| b.mass).sum();
        if total > 0.0 {
            let k = subject_mass / total;
            for b in &mut d.bodies {
                b.mass *= k;
                b.inertia *= k;
            }
        }
    }
    d.notes
        .push("scaled (gaitlab-fit, OpenSim ModelScaler semantics)".into());
    d
}

/// Marker placement settings (`MarkerPlacer`).
#[derive(Debug, Clone, PartialEq)]
pub struct PlacementSettings {
    pub time_range: [f64; 2],
    pub markers: Vec<MarkerTask>,
    pub coordinates: Vec<CoordinateTask>,
    /// Move the non-fixed markers (OpenSim `move_model_markers`, default true).
    pub move_markers: bool,
    /// Minimiser of the static pose ([`IkMethod::OpensimAssembler`] with accuracy 1e-4, the
    /// `AssemblySolver` default, reproduces OpenSim's `MarkerPlacer`).
    pub method: IkMethod,
}

/// Outcome of marker placement.
#[derive(Debug, Clone)]
pub struct Placement {
    /// The model with markers moved (and unused ones deleted).
    pub def: ModelDef,
    /// Static pose: generalised coordinates and all model coordinates (rad / m).
    pub q: Vec<f64>,
    pub coordinates: Vec<f64>,
    pub time: f64,
    /// Task marker names and their errors (m) in the static pose before moving.
    pub marker_names: Vec<String>,
    pub marker_errors: Vec<f64>,
    pub rms: f64,
    pub max: f64,
    /// Names of the markers moved.
    pub moved: Vec<String>,
}

/// Average marker positions over `[t0, t1]` (clamped to the data); NaN frames are skipped.
pub fn average_pose(data: &MarkerFrames, range: [f64; 2]) -> (f64, Vec<Vector3<f64>>) {
    let t0 = range[0].max(data.times[0]);
    let t1 = range[1].min(*data.times.last().unwrap());
    let frames: Vec<usize> = (0..data.times.len())
        .filter(|&i| data.times[i] >= t0 - 1e-12 && data.times[i] <= t1 + 1e-12)
        .collect();
    let frames = if frames.is_empty() {
        vec![data.nearest_frame(t0)]
    } else {
        frames
    };
    let nm = data.names.len();
    let mut out = vec![Vector3::zeros(); nm];
    for k in 0..nm {
        let mut n = 0;
        for &f in &frames {
            let p = data.xyz[f][k];
            if p.iter().all(|v| v.is_finite()) {
                out[k] += p;
                n += 1;
            }
        }
        out[k] = if n == 0 {
            Vector3::repeat(f64::NAN)
        } else {
            out[k] / n as f64
        };
    }
    (t0, out)
}

/// `MarkerPlacer::processModel` on a (scaled) model description.
pub fn place_markers(def: &ModelDef, data: &MarkerFrames, settings: &PlacementSettings) -> Result<Placement> {
    let (time, pose) = average_pose(data, settings.time_range);
    // delete model markers that the static file lacks (Model::deleteUnusedMarkers)
    let mut d = def.clone();
    d.markers.retain(|m| data.index_of(&m.name).is_some());
    let model = Model::new(d.clone()).map_err(|e| FitError::model(&data.source, e))?;
    let tasks: Vec<MarkerTask> = settings
        .markers
        .iter()
        .filter(|t| model.marker_index(&t.name).is_some())
        .cloned()
        .collect();
    let mut ctasks = vec![];
    for c in &settings.coordinates {
        let target = match &c.target {
            CoordinateTarget::Trajectory(v) => CoordinateTarget::Value(v.first().copied().unwrap_or(0.0)),
            t => t.clone(),
        };
        ctasks.push(CoordinateTask {
            name: c.name.clone(),
            weight: c.weight,
            target,
        });
    }
    let opts = IkOptions {
        method: settings.method,
        ..IkOptions::default()
    };
    let solver =
        IkSolver::new(&model, &tasks, &ctasks, opts).map_err(|e| FitError::data(&data.source, "IKTaskSet", e))?;
    let targets: Vec<Vector3<f64>> = solver
        .marker_names()
        .iter()
        .map(|n| pose[data.index_of(n).unwrap()])
        .collect();
    let ct: Vec<f64> = ctasks
        .iter()
        .map(|c| match &c.target {
            CoordinateTarget::Value(v) => *v,
            _ => model
                .coordinate_index(&c.name)
                .map_or(0.0, |i| model.coordinate(i).def.default_value),
        })
        .collect();
    let mut s = solver.scratch();
    let mut q = model.default_q();
    let fit = solver.solve(&mut s, &mut q, &targets, &ct);
    let coordinates = solver.all_coordinates(&mut s, &q);
    // move markers (the workspace holds the pose after all_coordinates)
    let mut ws = Workspace::<f64>::new(&model);
    forward_kinematics(&model, &mut ws, &q);
    let mut moved = vec![];
    if settings.move_markers {
        for m in d.markers.iter_mut() {
            if m.fixed {
                continue;
            }
            let e = pose[data.index_of(&m.name).unwrap()];
            if !e.iter().all(|v| v.is_finite()) {
                continue;
            }
            m.offset = if m.body == GROUND {
                e
            } else {
                let b = model.body_index(&m.body).unwrap();
                ws.body_rotation(b).transpose() * (e - ws.body_position(b))
            };
            moved.push(m.name.clone());
        }
    }
    Ok(Placement {
        def: d,
        q,
        coordinates,
        time,
        marker_names: solver.marker_names().to_vec(),
        marker_errors: fit.marker_error,
        rms: fit.rms,
        max: fit.max,
        moved,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    #[test]
    fn uniform_inertia_scaling() {
        let mut m = 2.0;
        let mut i = Matrix3::from_diagonal(&Vector3::new(0.1, 0.2, 0.3));
        scale_inertia(&mut m, &mut i, [2.0; 3], true);
        assert!((m - 16.0).abs() < 1e-12);
        assert!((i[(0, 0)] - 0.1 * 8.0 * 4.0).abs() < 1e-12);
    }
}
