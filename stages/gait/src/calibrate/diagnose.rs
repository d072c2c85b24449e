//! Pre-solve diagnostics of a calibration (issue 15): where the contact units sit relative to
//! the ground plane `y = 0` in the reference (IK) poses during stance, and how far the
//! starting parameters' contact force is from the measured one.
//!
//! A unit high above the floor in stance cannot make force unless the solver moves the foot
//! (against the coordinate tracking); units deep below make forces far above the plates'. The
//! figures here are at the reference's samples with `q̇ = 0` (elastic force only).

use gaitlab_body::{forward_kinematics_vel, Model, Workspace};
use gaitlab_contact::layout::kinematics::{lift_points, unit_kinematics, FootBodies};
use gaitlab_contact::spring_damper::UnitParams;

use super::consistency::foot_wrench;
use super::params::ContactSetup;
use super::side_of;
use crate::reference::{interp, TrackingReference};
use crate::GaitError;

/// Stance figures of one foot at the reference poses.
#[derive(Debug, Clone)]
pub struct FootStanceDiagnostics {
    /// The ground-reaction body (e.g. `calcn_r`).
    pub body: String,
    /// Reference samples in stance.
    pub stance_samples: usize,
    /// Stance samples where no unit is below the ground plane (no force possible at that pose).
    pub samples_without_contact: usize,
    /// Over the stance samples: the lowest unit's height (m; negative = below ground), min,
    /// median, max.
    pub lowest_unit_height_m: [f64; 3],
    /// Over the stance samples: the highest unit's height (m), min, median, max.
    pub highest_unit_height_m: [f64; 3],
    /// Mean over stance of the summed penetration of the units below ground (m).
    pub mean_total_penetration_m: f64,
    /// Mean measured vertical force over stance (N).
    pub mean_measured_fy_n: f64,
    /// Mean vertical force of the contact model with the given parameters (N).
    pub mean_model_fy_n: f64,
    /// RMS of model − measured vertical force over stance (N).
    pub rms_fy_error_n: f64,
    /// The one stiffness (N/m, all groups) whose elastic force matches the mean measured load
    /// at the mean penetration: `mean Fy / mean Σδ`; infinite when nothing penetrates.
    pub stiffness_for_mean_load_n_per_m: f64,
}

fn min_med_max(mut v: Vec<f64>) -> [f64; 3] {
    if v.is_empty() {
        return [f64::NAN; 3];
    }
    v.sort_by(|a, b| a.total_cmp(b));
    [v[0], v[v.len() / 2], v[v.len() - 1]]
}

/// The stance figures of every foot of `reference` at its own samples, with `params` (one set
/// per layout group).
pub fn stance_diagnostics(
    model: &Model,
    reference: &TrackingReference,
    setup: &ContactSetup,
    params: &[UnitParams<f64>],
) -> Result<Vec<FootStanceDiagnostics>, GaitError> {
    reference.validate(model)?;
    let names = model.dof_names();
    let idx: Vec<usize> = names
        .iter()
        .map(|n| reference.dof_names.iter().position(|r| r == n).unwrap())
        .collect();
    let nq = names.len();
    let mut ws = Workspace::<f64>::new(model);
    let mut out = vec![];
    for f in &reference.grf {
        let side = side_of(&f.body)?;
        let bodies = FootBodies::find(model, side).map_err(|e| GaitError::Input(e.to_string()))?;
        let pts = setup.layout.unit_positions_m(side, &setup.scales);
        let (mut lo, mut hi) = (vec![], vec![]);
        let (mut none, mut pen, mut fy_exp, mut fy_cm, mut sq) = (0usize, 0.0, 0.0, 0.0, 0.0);
        for (k, &t) in reference.time.iter().enumerate() {
            let j = f.time.partition_point(|v| *v < t).min(f.time.len() - 1);
            let j = if j > 0 && (t - f.time[j - 1]).abs() < (f.time[j] - t).abs() {
                j - 1
            } else {
                j
            };
            if !f.stance[j] {
                continue;
            }
            let q: Vec<f64> = idx.iter().map(|&i| reference.q[i][k]).collect();
            forward_kinematics_vel(model, &mut ws, &q, &vec![0.0; nq]);
            let units = unit_kinematics(&ws, &bodies, &setup.layout, &lift_points(&pts));
            let ys: Vec<f64> = units.iter().map(|u| u.pos_m.y).collect();
            lo.push(ys.iter().copied().fold(f64::INFINITY, f64::min));
            hi.push(ys.iter().copied().fold(f64::NEG_INFINITY, f64::max));
            let p: f64 = ys.iter().map(|y| (-y).max(0.0)).sum();
            if p == 0.0 {
                none += 1;
            }
            pen += p;
            let fy = interp(&f.time, &f.force.iter().map(|v| v[1]).collect::<Vec<_>>(), t);
            let w = foot_wrench(&ws, &bodies, &setup.layout, &pts, params, &setup.foot_model);
            fy_exp += fy;
            fy_cm += w[1];
            sq += (w[1] - fy).powi(2);
        }
        let n = lo.len().max(1) as f64;
        out.push(FootStanceDiagnostics {
            body: f.body.clone(),
            stance_samples: lo.len(),
            samples_without_contact: none,
            lowest_unit_height_m: min_med_max(lo),
            highest_unit_height_m: min_med_max(hi),
            mean_total_penetration_m: pen / n,
            mean_measured_fy_n: fy_exp / n,
            mean_model_fy_n: fy_cm / n,
            rms_fy_error_n: (sq / n).sqrt(),
            stiffness_for_mean_load_n_per_m: if pen > 0.0 { fy_exp / pen } else { f64::INFINITY },
        });
    }
    Ok(out)
}

/// The reference poses of `model` at every reference sample (model DOF order).
fn poses(model: &Model, reference: &TrackingReference) -> Vec<Vec<f64>> {
    let idx: Vec<usize> = model
        .dof_names()
        .iter()
        .map(|n| reference.dof_names.iter().position(|r| r == n).unwrap())
        .collect();
    (0..reference.time.len())
        .map(|k| idx.iter().map(|&i| reference.q[i][k]).collect())
        .collect()
}

/// The measured vertical force of foot `f` at time `t` (N).
fn fy_at(f: &crate::reference::FootGrf, t: f64) -> f64 {
    interp(&f.time, &f.force.iter().map(|v| v[1]).collect::<Vec<_>>(), t)
}

/// The velocity of the surface the feet stand on (m/s, ground frame; y = 0), estimated from the
/// reference: the median, over the samples where a foot carries at least `min_load_n`, of the
/// horizontal velocity of that foot's lowest unit (central differences of the reference
/// poses). On an overground walk it is about zero; on a treadmill it is the belt's velocity
/// (OpenSim's subject01 walk1: the stance feet move at about −1 m/s in x).
pub fn stance_ground_velocity(
    model: &Model,
    reference: &TrackingReference,
    setup: &ContactSetup,
    min_load_n: f64,
) -> Result<[f64; 3], GaitError> {
    reference.validate(model)?;
    let q = poses(model, reference);
    let nq = model.ndof();
    let mut ws = Workspace::<f64>::new(model);
    let mut at = |k: usize, bodies: &FootBodies, pts: &[nalgebra::Vector3<f64>]| -> Vec<nalgebra::Vector3<f64>> {
        forward_kinematics_vel(model, &mut ws, &q[k], &vec![0.0; nq]);
        unit_kinematics(&ws, bodies, &setup.layout, &lift_points(pts))
            .iter()
            .map(|u| u.pos_m)
            .collect()
    };
    let (mut vx, mut vz) = (vec![], vec![]);
    let n = reference.time.len();
    for f in &reference.grf {
        let side = side_of(&f.body)?;
        let bodies = FootBodies::find(model, side).map_err(|e| GaitError::Input(e.to_string()))?;
        let pts = setup.layout.unit_positions_m(side, &setup.scales);
        for k in 1..n.saturating_sub(1) {
            if fy_at(f, reference.time[k]) < min_load_n {
                continue;
            }
            let here = at(k, &bodies, &pts);
            let low = (0..here.len())
                .min_by(|&a, &b| here[a].y.total_cmp(&here[b].y))
                .unwrap();
            let (a, b) = (at(k - 1, &bodies, &pts)[low], at(k + 1, &bodies, &pts)[low]);
            let dt = reference.time[k + 1] - reference.time[k - 1];
            vx.push((b.x - a.x) / dt);
            vz.push((b.z - a.z) / dt);
        }
    }
    if vx.is_empty() {
        return Err(GaitError::Input(format!(
            "ground velocity: no reference sample with a foot load of {min_load_n} N or more"
        )));
    }
    Ok([min_med_max(vx)[1], 0.0, min_med_max(vz)[1]])
}

/// The one resting length `y0` (m, every group) that best matches the measured vertical force
/// with the stiffness of `params` at the reference poses (elastic force, `q̇ = 0`): a search
/// over `range_m` in 0.1 mm steps minimising the RMS `Fy` error over the samples where a foot
/// carries at least `min_load_n`. It puts a model's sole onto the floor of the data (negative:
/// the units start loading above y = 0).
pub fn resting_length_for_load(
    model: &Model,
    reference: &TrackingReference,
    setup: &ContactSetup,
    params: &[UnitParams<f64>],
    min_load_n: f64,
    range_m: (f64, f64),
) -> Result<f64, GaitError> {
    reference.validate(model)?;
    let q = poses(model, reference);
    let nq = model.ndof();
    let mut ws = Workspace::<f64>::new(model);
    // per loaded sample: measured Fy, the units' heights
    let mut samples: Vec<(f64, Vec<f64>)> = vec![];
    for f in &reference.grf {
        let side = side_of(&f.body)?;
        let bodies = FootBodies::find(model, side).map_err(|e| GaitError::Input(e.to_string()))?;
        let pts = setup.layout.unit_positions_m(side, &setup.scales);
        for (k, &t) in reference.time.iter().enumerate() {
            let fy = fy_at(f, t);
            if fy < min_load_n {
                continue;
            }
            forward_kinematics_vel(model, &mut ws, &q[k], &vec![0.0; nq]);
            let ys = unit_kinematics(&ws, &bodies, &setup.layout, &lift_points(&pts))
                .iter()
                .map(|u| u.pos_m.y)
                .collect();
            samples.push((fy, ys));
        }
    }
    if samples.is_empty() {
        return Err(GaitError::Input(format!(
            "resting length: no reference sample with a foot load of {min_load_n} N or more"
        )));
    }
    let k: Vec<f64> = setup
        .layout
        .units
        .iter()
        .map(|u| params[u.group].stiffness_n_per_m)
        .collect();
    let steps = ((range_m.1 - range_m.0) / 1e-4).round().max(0.0) as usize;
    let mut best = (f64::INFINITY, range_m.0);
    for i in 0..=steps {
        let y0 = range_m.0 + 1e-4 * i as f64;
        let sq: f64 = samples
            .iter()
            .map(|(fy, ys)| {
                let m: f64 = ys.iter().zip(&k).map(|(y, k)| k * (-y - y0).max(0.0)).sum();
                (m - fy).powi(2)
            })
            .sum();
        if sq < best.0 {
            best = (sq, y0);
        }
    }
    Ok(best.1)
}
