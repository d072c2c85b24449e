//! The DC tracking problem (METHODS P4.1): building, solving, post-processing.

use std::sync::Arc;
use std::time::Instant;

use gaitlab_body::{
    forward_kinematics, inverse_dynamics, marker_positions, ExternalLoad, Model, MotionType, Workspace,
};
use gaitlab_ocp::goals::{Effort, Tracking};
use gaitlab_ocp::{
    transcribe, Bounds, ChainBounds, ConstraintPoints, Dims, Goal, HessianMode, ImplicitCase, KinematicLayout, Mesh,
    NlpOptions, NlpStatus, PathConstraint, Phase, PointFunction, PointInfo, RipoptSolver, Scalar, StanceMask,
    Trajectory, Transcription, Var,
};
use nalgebra::Vector3;

use crate::bridge::{BodyEval, Bridged};
use crate::markers::{MarkerData, MarkerGoal};
use crate::reference::{interp, Spline, TrackingReference};
use crate::GaitError;

/// What is tracked.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Tracked {
    /// A, C: marker positions.
    Markers,
    /// B, D: joint coordinates.
    Coordinates,
}

/// One of the eight formulations A1 … D2.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Formulation {
    pub tracked: Tracked,
    /// C, D: ground reactions are controls tracking the experimental ones.
    pub adjust_grf: bool,
    /// 1: accelerations as controls (min Σq̈²); 2: jerks as controls (min Σjerk²).
    pub case: ImplicitCase,
}

impl Formulation {
    /// D2, the thesis' base formulation.
    pub const D2: Formulation = Formulation {
        tracked: Tracked::Coordinates,
        adjust_grf: true,
        case: ImplicitCase::JerkControls,
    };

    /// Parse `A1`, …, `D2` (case-insensitive).
    pub fn parse(s: &str) -> Result<Formulation, GaitError> {
        let s = s.trim().to_ascii_uppercase();
        let b = s.as_bytes();
        if b.len() != 2 {
            return Err(GaitError::Input(format!(
                "formulation '{s}': expected A1, A2, B1, B2, C1, C2, D1 or D2"
            )));
        }
        let (tracked, adjust_grf) = match b[0] {
            b'A' => (Tracked::Markers, false),
            b'B' => (Tracked::Coordinates, false),
            b'C' => (Tracked::Markers, true),
            b'D' => (Tracked::Coordinates, true),
            _ => return Err(GaitError::Input(format!("formulation '{s}': letter must be A-D"))),
        };
        let case = match b[1] {
            b'1' => ImplicitCase::AccelerationControls,
            b'2' => ImplicitCase::JerkControls,
            _ => return Err(GaitError::Input(format!("formulation '{s}': case must be 1 or 2"))),
        };
        Ok(Formulation {
            tracked,
            adjust_grf,
            case,
        })
    }

    /// `"D2"` etc.
    pub fn name(&self) -> String {
        let l = match (self.tracked, self.adjust_grf) {
            (Tracked::Markers, false) => 'A',
            (Tracked::Coordinates, false) => 'B',
            (Tracked::Markers, true) => 'C',
            (Tracked::Coordinates, true) => 'D',
        };
        let c = if self.case == ImplicitCase::AccelerationControls {
            '1'
        } else {
            '2'
        };
        format!("{l}{c}")
    }
}

/// Residual tolerance as a fraction of the experimental residual RMS of each component.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Reduction {
    /// ±5 % (95 % reduction).
    Full,
    /// ±50 %.
    Half,
    /// ±fraction.
    Fraction(f64),
}

impl Reduction {
    pub fn parse(s: &str) -> Result<Reduction, GaitError> {
        match s.trim().to_ascii_lowercase().as_str() {
            "full" => Ok(Reduction::Full),
            "half" => Ok(Reduction::Half),
            o => o
                .parse::<f64>()
                .ok()
                .filter(|v| *v > 0.0)
                .map(Reduction::Fraction)
                .ok_or_else(|| {
                    GaitError::Input(format!("residual reduction '{s}': full, half or a positive fraction"))
                }),
        }
    }
    pub fn fraction(&self) -> f64 {
        match self {
            Reduction::Full => 0.05,
            Reduction::Half => 0.5,
            Reduction::Fraction(f) => *f,
        }
    }
}

/// How the residual path constraint's curvature enters the Hessian of the Lagrangian.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ResidualCurvature {
    /// Dropped for B2 and D2 (coordinates tracked, jerk controls), exact for the others.
    /// Measured on subject01's whole cycle (50 intervals): with the curvature dropped B1 and
    /// D1 creep (> 999 iterations) and A2 stalls, and with it they converge in 14–28
    /// iterations; B2 and D2 converge with it dropped in 20–33 iterations at a fifth of the
    /// cost per iteration.
    Auto,
    /// Exact second derivatives (hyper-dual passes through the multibody model).
    Exact,
    /// Dropped (Gauss–Newton-type Hessian).
    Dropped,
}

impl ResidualCurvature {
    pub fn parse(s: &str) -> Result<ResidualCurvature, GaitError> {
        match s.trim().to_ascii_lowercase().replace(['_', ' '], "-").as_str() {
            "auto" => Ok(ResidualCurvature::Auto),
            "exact" => Ok(ResidualCurvature::Exact),
            "dropped" | "gauss-newton" | "gn" => Ok(ResidualCurvature::Dropped),
            _ => Err(GaitError::Input(format!(
                "residual curvature '{s}': auto, exact or dropped"
            ))),
        }
    }
    /// Whether the curvature is exact for formulation `f`.
    pub fn exact_for(&self, f: Formulation) -> bool {
        match self {
            ResidualCurvature::Auto => !(f.case == ImplicitCase::JerkControls && f.tracked == Tracked::Coordinates),
            ResidualCurvature::Exact => true,
            ResidualCurvature::Dropped => false,
        }
    }
}

/// Collocation scheme by name: `trapezoidal` or `hermite-simpson` (separated form, midpoint
/// controls free).
pub fn parse_transcription(s: &str) -> Result<Transcription, GaitError> {
    match s.trim().to_ascii_lowercase().replace(['_', ' '], "-").as_str() {
        "trapezoidal" | "trapezoid" => Ok(Transcription::Trapezoidal),
        "hermite-simpson" | "hs" => Ok(Transcription::HermiteSimpson {
            interpolate_controls: false,
        }),
        _ => Err(GaitError::Input(format!(
            "transcription '{s}': trapezoidal or hermite-simpson"
        ))),
    }
}

/// Solver configuration. Tracking terms are divided by `sigma²` (so an error of one sigma costs
/// 1 per variable and second); regularisation likewise.
#[derive(Debug, Clone)]
pub struct TrackConfig {
    pub formulation: Formulation,
    pub reduction: Reduction,
    /// Number of mesh intervals (nodes = intervals + 1).
    pub intervals: usize,
    pub transcription: Transcription,
    pub tol: f64,
    pub max_iter: usize,
    pub max_wall_time_s: f64,
    pub print_level: u8,
    pub hessian: HessianMode,
    pub sigma_angle_rad: f64,
    pub sigma_length_m: f64,
    pub sigma_marker_m: f64,
    pub sigma_force_n: f64,
    pub sigma_moment_nm: f64,
    /// Regularisation scale of q̈ (case 1), rad/s² (or m/s²).
    pub sigma_acc: f64,
    /// Regularisation scale of jerk (case 2).
    pub sigma_jerk: f64,
    /// Path bounds: experimental range ± these (App. C rule).
    pub bound_angle_rad: f64,
    pub bound_length_m: f64,
    /// Initial/final bounds on q: experimental value ± these.
    pub endpoint_angle_rad: f64,
    pub endpoint_length_m: f64,
    /// Ground-reaction control bounds: experimental range ± (this fraction of the range + 50 N / 20 N·m).
    pub grf_bound_fraction: f64,
    /// Second derivatives of the residual constraint in the Hessian of the Lagrangian.
    pub residual_curvature: ResidualCurvature,
    /// Exact second derivatives of the marker-tracking goal (default; hyper-dual passes of the
    /// forward kinematics). `false`: Gauss–Newton `2w JᵀJ` from the analytic marker Jacobian,
    /// cheaper per iteration but wrong where the markers do not fit (real data): on subject01's
    /// whole cycle A1 then cycles with period 60 iterations and never converges, while the
    /// exact Hessian converges in 25 iterations.
    pub marker_hessian_exact: bool,
    /// Replace the model's cubic splines (e.g. knee translations) by their C³ smoothing
    /// ([`gaitlab_body::SimmSpline::smoothed`]; same values, slopes and curvatures at the knots,
    /// microns between them) for the solve and its outputs. Default `true`: with cubic splines
    /// the residual's gradient jumps at the knots; on subject01's whole cycle at 50 intervals
    /// D1 then parks knee_angle_r of one node on a knot with a dual infeasibility of 0.18
    /// that no step removes (not converged after 999 iterations).
    pub smooth_splines: bool,
    /// Initial guess from a previous solution on the same model and window (e.g. D2's for A/C,
    /// METHODS §4.13 continuation): its q, q̇, q̈ and ground reactions, linearly resampled;
    /// jerk from the reference. `None` (default): the experimental data.
    pub warm_start: Option<Arc<TrackResult>>,
    /// Threads evaluating the collocation blocks (1 = serial; results bit-identical for any
    /// count).
    pub threads: usize,
}

impl Default for TrackConfig {
    fn default() -> Self {
        TrackConfig {
            formulation: Formulation::D2,
            reduction: Reduction::Full,
            intervals: 50,
            transcription: Transcription::Trapezoidal,
            tol: 1e-6,
            max_iter: 1000,
            max_wall_time_s: 0.0,
            print_level: 0,
            hessian: HessianMode::Exact,
            sigma_angle_rad: 1f64.to_radians(),
            sigma_length_m: 0.01,
            sigma_marker_m: 0.01,
            sigma_force_n: 2.0,
            sigma_moment_nm: 0.5,
            sigma_acc: 100.0,
            sigma_jerk: 1000.0,
            bound_angle_rad: 10f64.to_radians(),
            bound_length_m: 0.05,
            endpoint_angle_rad: 2f64.to_radians(),
            endpoint_length_m: 0.01,
            grf_bound_fraction: 0.25,
            residual_curvature: ResidualCurvature::Auto,
            marker_hessian_exact: true,
            smooth_splines: true,
            warm_start: None,
            threads: 1,
        }
    }
}

/// Result of [`track`]. Series are at the mesh nodes.
#[derive(Debug, Clone)]
pub struct TrackResult {
    pub formulation: String,
    pub converged: bool,
    /// `converged`, `acceptable` or `failed: <reason>`.
    pub status: String,
    pub iterations: usize,
    pub solve_s: f64,
    /// Wall time of everything (setup, sparsity detection, solve, post-processing).
    pub total_s: f64,
    pub objective: f64,
    pub n_variables: usize,
    pub time: Vec<f64>,
    pub dof_names: Vec<String>,
    /// `q[i][k]` etc. per DOF and node.
    pub q: Vec<Vec<f64>>,
    pub qd: Vec<Vec<f64>>,
    pub qdd: Vec<Vec<f64>>,
    /// Generalised forces from ID with the solution's loads (first 6: pelvis residuals).
    pub tau: Vec<Vec<f64>>,
    /// Feet (bodies) of the ground reactions.
    pub grf_bodies: Vec<String>,
    /// `grf[f][k]`: force (3) and moment about the body origin (3), ground frame.
    pub grf: Vec<Vec<[f64; 6]>>,
    pub grf_exp: Vec<Vec<[f64; 6]>>,
    pub residual_rms_before: [f64; 6],
    pub residual_rms_after: [f64; 6],
    /// Per-DOF RMSE vs experiment (deg for rotational, cm for translational).
    pub rmse_dof: Vec<f64>,
    pub rmse_deg_mean: f64,
    pub rmse_cm_mean: f64,
    pub rmse_marker_cm_mean: f64,
    pub rmse_grf_n_mean: f64,
    pub rmse_grm_nm_mean: f64,
}

impl TrackResult {
    /// Mean residual-RMS reduction in percent.
    pub fn mean_reduction_percent(&self) -> f64 {
        (0..6)
            .map(|j| 100.0 * (1.0 - self.residual_rms_after[j] / self.residual_rms_before[j].max(1e-12)))
            .sum::<f64>()
            / 6.0
    }
}

// ---------------------------------------------------------------------------------------------
// Body functions.

/// Experimental ground reactions resampled on a fine grid (applied as measured: force at the
/// centre of pressure plus free torque).
#[derive(Clone)]
struct ExpLoads {
    bodies: Vec<usize>,
    time: Vec<f64>,
    /// per foot, per component (F 3, point 3, torque 3), per sample
    data: Vec<[Vec<f64>; 9]>,
}

impl ExpLoads {
    fn at(&self, t: f64) -> Vec<ExternalLoad<f64>> {
        self.bodies
            .iter()
            .enumerate()
            .map(|(f, &b)| {
                let v: Vec<f64> = (0..9).map(|c| interp(&self.time, &self.data[f][c], t)).collect();
                ExternalLoad {
                    body: b,
                    force: Vector3::new(v[0], v[1], v[2]),
                    point: Vector3::new(v[3], v[4], v[5]),
                    torque: Vector3::new(v[6], v[7], v[8]),
                }
            })
            .collect()
    }
}

/// Pelvis residuals `R(q, q̇, q̈[, GRF_u])`: the first 6 generalised forces of ID.
struct ResidualFn {
    nq: usize,
    /// Some: experimental loads (A, B); None: GRF controls on `feet` (C, D).
    exp: Option<ExpLoads>,
    feet: Vec<usize>,
}

impl BodyEval for ResidualFn {
    fn n_out(&self) -> usize {
        6
    }
    fn eval<T: Scalar>(&self, model: &Model, ws: &mut Workspace<T>, pt: &PointInfo, z: &[T], out: &mut [T]) {
        let n = self.nq;
        let (q, qd, qdd) = (&z[..n], &z[n..2 * n], &z[2 * n..3 * n]);
        let loads: Vec<ExternalLoad<T>> = match &self.exp {
            Some(e) => e.at(pt.time).iter().map(ExternalLoad::lift).collect(),
            None => {
                forward_kinematics(model, ws, q);
                self.feet
                    .iter()
                    .enumerate()
                    .map(|(f, &b)| {
                        let g = &z[3 * n + 6 * f..3 * n + 6 * f + 6];
                        ExternalLoad {
                            body: b,
                            force: Vector3::new(g[0], g[1], g[2]),
                            point: ws.body_position(b),
                            torque: Vector3::new(g[3], g[4], g[5]),
                        }
                    })
                    .collect()
            }
        };
        let mut tau = vec![T::cst(0.0); model.ndof()];
        inverse_dynamics(model, ws, q, qd, qdd, &loads, &mut tau);
        out[..6].copy_from_slice(&tau[..6]);
    }
}

/// A bridged body function as an ocp point function over gathered variables.
pub(crate) struct Gathered<F> {
    pub b: Bridged<F>,
    pub vars: Vec<Var>,
}

impl<F: BodyEval> PointFunction for Gathered<F> {
    fn n_out(&self) -> usize {
        self.b.f.n_out()
    }
    fn eval<D: Scalar>(&self, pt: &PointInfo, x: &[D], u: &[D], p: &[D], out: &mut [D]) {
        let z: Vec<D> = self.vars.iter().map(|v| v.get(x, u, p)).collect();
        self.b.call(pt, &z, out);
    }
    fn validate(&self, dims: &Dims) -> gaitlab_ocp::Result<()> {
        self.vars.iter().try_for_each(|v| v.validate(dims))
    }
}

// ---------------------------------------------------------------------------------------------

fn rms(v: &[f64]) -> f64 {
    (v.iter().map(|x| x * x).sum::<f64>() / v.len().max(1) as f64).sqrt()
}

fn range_of(v: &[f64]) -> (f64, f64) {
    v.iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &x| (a.min(x), b.max(x)))
}

fn bounds_around(v: &[f64], margin: f64) -> Bounds {
    let (lo, hi) = range_of(v);
    Bounds {
        lower: lo - margin,
        upper: hi + margin,
    }
}

/// Prepared data of a problem (also used by the tests).
struct Prepared {
    model: Arc<Model>,
    nq: usize,
    rot: Vec<bool>,
    /// Fine sample grid for references and guesses.
    tg: Vec<f64>,
    /// [dof][sample] of q, q̇, q̈, jerk on `tg`.
    qg: [Vec<Vec<f64>>; 4],
    feet: Vec<usize>,
    exp_loads: Option<ExpLoads>,
    /// [foot][sample] 6-vector about the body origin at the experimental pose, on `tg`.
    grf_hind: Vec<Vec<[f64; 6]>>,
    /// [foot][sample] stance (0/1) on `tg`.
    stance: Vec<Vec<bool>>,
}

/// The DOF order of the model, mapped into the reference.
fn prepare(model: &Model, r: &TrackingReference, cfg: &TrackConfig) -> Result<Prepared, GaitError> {
    r.validate(model)?;
    if model.floating_base().is_none() || model.ndof() < 6 {
        return Err(GaitError::Input(
            "model needs a 6-DOF floating base (pelvis residuals first)".into(),
        ));
    }
    let names = model.dof_names();
    let nq = names.len();
    let rot: Vec<bool> = (0..nq)
        .map(|g| model.coordinate(model.gen_coordinate(g)).def.motion != MotionType::Translational)
        .collect();
    let (t0, tf) = (r.time[0], r.time[r.time.len() - 1]);
    let ng = 4 * cfg.intervals + 1;
    let tg: Vec<f64> = (0..ng).map(|k| t0 + (tf - t0) * k as f64 / (ng - 1) as f64).collect();
    let mut qg: [Vec<Vec<f64>>; 4] = Default::default();
    for name in &names {
        let i = r.dof_names.iter().position(|n| n == name).unwrap();
        let s = Spline::new(&r.time, &r.q[i]);
        let v: Vec<[f64; 4]> = tg.iter().map(|&t| s.eval(t)).collect();
        for d in 0..4 {
            qg[d].push(v.iter().map(|x| x[d]).collect());
        }
    }
    let mut feet = vec![];
    for f in &r.grf {
        feet.push(model.body_index(&f.body).unwrap());
    }
    let exp_loads = (!r.grf.is_empty()).then(|| ExpLoads {
        bodies: feet.clone(),
        time: tg.clone(),
        data: r
            .grf
            .iter()
            .map(|f| {
                let mut d: [Vec<f64>; 9] = Default::default();
                for c in 0..9 {
                    d[c] = tg
                        .iter()
                        .map(|&t| {
                            let col: Vec<f64> = match c / 3 {
                                0 => f.force.iter().map(|v| v[c % 3]).collect(),
                                1 => f.point.iter().map(|v| v[c % 3]).collect(),
                                _ => f.torque.iter().map(|v| v[c % 3]).collect(),
                            };
                            interp(&f.time, &col, t)
                        })
                        .collect();
                }
                d
            })
            .collect(),
    });
    let mut ws = Workspace::<f64>::new(model);
    let mut grf_hind = vec![vec![[0.0; 6]; ng]; feet.len()];
    let mut stance = vec![vec![false; ng]; feet.len()];
    if let Some(e) = &exp_loads {
        for k in 0..ng {
            let q: Vec<f64> = (0..nq).map(|i| qg[0][i][k]).collect();
            forward_kinematics(model, &mut ws, &q);
            let loads = e.at(tg[k]);
            for (f, l) in loads.iter().enumerate() {
                let p = ws.body_position(feet[f]);
                let m = l.torque + (l.point - p).cross(&l.force);
                grf_hind[f][k] = [l.force.x, l.force.y, l.force.z, m.x, m.y, m.z];
                let fg = &r.grf[f];
                let j = fg.time.partition_point(|v| *v < tg[k]).min(fg.time.len() - 1);
                let j = if j > 0 && (tg[k] - fg.time[j - 1]).abs() < (fg.time[j] - tg[k]).abs() {
                    j - 1
                } else {
                    j
                };
                stance[f][k] = fg.stance[j];
            }
        }
    }
    Ok(Prepared {
        model: Arc::new(model.clone()),
        nq,
        rot,
        tg,
        qg,
        feet,
        exp_loads,
        grf_hind,
        stance,
    })
}

/// Inverse dynamics at the given states with either experimental loads (`grf = None`) or
/// hindfoot wrenches per foot.
fn id_at(
    p: &Prepared,
    ws: &mut Workspace<f64>,
    t: f64,
    q: &[f64],
    qd: &[f64],
    qdd: &[f64],
    grf: Option<&[[f64; 6]]>,
) -> Vec<f64> {
    let loads: Vec<ExternalLoad<f64>> = match grf {
        None => p.exp_loads.as_ref().map(|e| e.at(t)).unwrap_or_default(),
        Some(g) => {
            forward_kinematics(&p.model, ws, q);
            p.feet
                .iter()
                .zip(g)
                .map(|(&b, w)| ExternalLoad {
                    body: b,
                    force: Vector3::new(w[0], w[1], w[2]),
                    point: ws.body_position(b),
                    torque: Vector3::new(w[3], w[4], w[5]),
                })
                .collect()
        }
    };
    let mut tau = vec![0.0; p.model.ndof()];
    inverse_dynamics(&p.model, ws, q, qd, qdd, &loads, &mut tau);
    tau
}

/// Model marker positions for q (flattened xyz).
fn markers_at(model: &Model, ws: &mut Workspace<f64>, q: &[f64]) -> Vec<f64> {
    forward_kinematics(model, ws, q);
    let mut mk = vec![Vector3::zeros(); model.n_markers()];
    marker_positions(model, ws, &mut mk);
    mk.iter().flat_map(|v| [v.x, v.y, v.z]).collect()
}

/// What an [`Extension`] sees of the problem being built (the smoothed model, the variables).
pub(crate) struct ExtCtx<'a> {
    /// The model the problem is built on (splines smoothed if the config says so).
    pub model: &'a Arc<Model>,
    /// Body index per ground-reaction foot (the reference's order).
    pub feet: &'a [usize],
    /// `q`, `q̇` variables per DOF (model order).
    pub q: Vec<Var>,
    pub qd: Vec<Var>,
    /// Ground-reaction controls, 6 per foot (force 3, moment about the body origin 3).
    pub grf_ctrl: &'a [usize],
    /// Fine sample grid and the stance flags per foot on it.
    pub grid_s: &'a [f64],
    pub stance: &'a [Vec<bool>],
}

/// An optional addition to the D2-type problem (static parameters, path constraints, GRF
/// tracking weights) used by the contact calibration and the full-cycle DC tracking.
pub(crate) trait Extension {
    /// Factor on the tracking weight of ground-reaction component `c` (0–2 force, 3–5 moment).
    fn grf_weight_factor(&self, c: usize) -> f64;
    /// Factor on the coordinate (or marker) tracking weight; 0 drops the goal.
    fn q_weight_factor(&self) -> f64 {
        1.0
    }
    /// Hold the ground-reaction controls at zero where no plate measures stance (`true`), or
    /// leave them free everywhere (a contact model decides where the feet load).
    fn grf_controls_masked(&self) -> bool {
        true
    }
    /// Add parameters and constraints to the phase.
    fn extend(&self, ph: &mut Phase, ctx: &ExtCtx) -> Result<(), GaitError>;
}

/// Solve the DC tracking problem of `cfg.formulation` for `reference` (the whole time span of
/// `reference.time`, fixed initial and final times).
pub fn track(model: &Model, reference: &TrackingReference, cfg: &TrackConfig) -> Result<TrackResult, GaitError> {
    track_with(model, reference, cfg, None).map(|(r, _)| r)
}

/// The model a solve runs on: `model` itself, or its C³-smoothed splines
/// ([`TrackConfig::smooth_splines`]).
pub(crate) fn solve_model(model: &Model, smooth_splines: bool) -> Result<std::borrow::Cow<'_, Model>, GaitError> {
    Ok(if smooth_splines {
        std::borrow::Cow::Owned(
            model
                .with_smooth_splines()
                .map_err(|e| GaitError::Body(e.to_string()))?,
        )
    } else {
        std::borrow::Cow::Borrowed(model)
    })
}

/// [`track`] with an optional [`Extension`]; also returns the static parameters' solution.
pub(crate) fn track_with(
    model: &Model,
    reference: &TrackingReference,
    cfg: &TrackConfig,
    ext: Option<&dyn Extension>,
) -> Result<(TrackResult, Vec<f64>), GaitError> {
    let wall = Instant::now();
    let solve_model = crate::track::solve_model(model, cfg.smooth_splines)?;
    let model: &Model = &solve_model;
    let f = cfg.formulation;
    if cfg.intervals < 2 {
        return Err(GaitError::Input("need at least 2 mesh intervals".into()));
    }
    let p = prepare(model, reference, cfg)?;
    if f.adjust_grf && p.feet.is_empty() {
        return Err(GaitError::Input(format!(
            "formulation {} adjusts ground reactions but the reference has none",
            f.name()
        )));
    }
    let nq = p.nq;
    let names: Vec<String> = model.dof_names().iter().map(|s| s.to_string()).collect();
    let name_refs: Vec<&str> = names.iter().map(|s| s.as_str()).collect();
    let ng = p.tg.len();
    let (t0, tf) = (p.tg[0], p.tg[ng - 1]);
    let node_idx: Vec<usize> = (0..=cfg.intervals).map(|k| 4 * k).collect();

    // Experimental residuals at the nodes.
    let mut ws = Workspace::<f64>::new(model);
    let mut res_exp = vec![vec![]; 6];
    for &k in &node_idx {
        let col = |d: usize| -> Vec<f64> { (0..nq).map(|i| p.qg[d][i][k]).collect() };
        let tau = id_at(&p, &mut ws, p.tg[k], &col(0), &col(1), &col(2), None);
        for j in 0..6 {
            res_exp[j].push(tau[j]);
        }
    }
    let rms_before: Vec<f64> = res_exp.iter().map(|v| rms(v)).collect();

    // Phase and chain.
    let mut ph = Phase::fixed_time(t0, tf)?;
    let mut cb = ChainBounds::free(nq);
    for i in 0..nq {
        let (ba, _) = if p.rot[i] {
            (cfg.bound_angle_rad, 0)
        } else {
            (cfg.bound_length_m, 0)
        };
        cb.q[i] = bounds_around(&p.qg[0][i], ba);
        for d in 1..4 {
            let (lo, hi) = range_of(&p.qg[d][i]);
            let m = (hi - lo) * if d == 3 { 2.0 } else { 0.5 }
                + if p.rot[i] { 1.0 } else { 0.2 } * [0.0, 1.0, 10.0, 100.0][d];
            let b = Bounds {
                lower: lo - m,
                upper: hi + m,
            };
            match d {
                1 => cb.qd[i] = b,
                2 => cb.qdd[i] = b,
                _ => cb.jerk[i] = b,
            }
        }
    }
    let layout = KinematicLayout::add_to(&mut ph, &name_refs, f.case, &cb)?;
    for i in 0..nq {
        let e = if p.rot[i] {
            cfg.endpoint_angle_rad
        } else {
            cfg.endpoint_length_m
        };
        let v0 = p.qg[0][i][0];
        let vf = p.qg[0][i][ng - 1];
        ph.set_initial_bounds(
            Var::State(layout.q[i]),
            Bounds {
                lower: v0 - e,
                upper: v0 + e,
            },
        )?;
        ph.set_final_bounds(
            Var::State(layout.q[i]),
            Bounds {
                lower: vf - e,
                upper: vf + e,
            },
        )?;
    }
    let mut grf_ctrl: Vec<usize> = vec![];
    if f.adjust_grf {
        for (fi, &b) in p.feet.iter().enumerate() {
            let bn = model.body_names()[b].to_string();
            let mut ids = vec![];
            for c in 0..6 {
                let col: Vec<f64> = p.grf_hind[fi].iter().map(|w| w[c]).collect();
                let (lo, hi) = range_of(&col);
                let m = cfg.grf_bound_fraction * (hi - lo) + if c < 3 { 50.0 } else { 20.0 };
                let lbl = ["fx", "fy", "fz", "mx", "my", "mz"][c];
                ids.push(ph.add_control(
                    &format!("grf/{bn}/{lbl}"),
                    Bounds {
                        lower: lo - m,
                        upper: hi + m,
                    },
                )?);
            }
            let mask: Vec<f64> = node_idx
                .iter()
                .map(|&k| if p.stance[fi][k] { 1.0 } else { 0.0 })
                .collect();
            if ext.is_none_or(|e| e.grf_controls_masked()) {
                ph.add_stance_mask(StanceMask::per_node(ids.clone(), &mask)?)?;
            }
            grf_ctrl.extend(ids);
        }
    }
    ph.set_dynamics(layout.dynamics());

    // Goals.
    let qvars: Vec<Var> = layout.q.iter().map(|&i| Var::State(i)).collect();
    let q_factor = ext.map_or(1.0, |e| e.q_weight_factor());
    match f.tracked {
        _ if q_factor == 0.0 => {}
        Tracked::Coordinates => {
            let tr = Trajectory::new(p.tg.clone(), p.qg[0].clone())?;
            let w: Vec<f64> = (0..nq)
                .map(|i| {
                    if p.rot[i] {
                        cfg.sigma_angle_rad
                    } else {
                        cfg.sigma_length_m
                    }
                    .powi(-2)
                        * q_factor
                })
                .collect();
            ph.add_goal(Goal::integral(
                "track_q",
                Tracking::new(qvars.clone(), tr)?.with_weights(w)?,
            ))?;
        }
        Tracked::Markers => {
            let (mnames, mdata, mw) = marker_reference(&p, reference)?;
            let mean = mw.iter().sum::<f64>() / mw.len() as f64;
            let md = MarkerData {
                markers: mnames,
                time: p.tg.clone(),
                data: mdata,
                weight: q_factor * cfg.sigma_marker_m.powi(-2),
                sqrt_w: mw.iter().map(|w| (w / mean).sqrt()).collect(),
            };
            let mg = MarkerGoal::new(md, qvars.clone(), p.model.clone(), cfg.marker_hessian_exact);
            ph.add_goal(Goal::integral("track_markers", mg))?;
        }
    }
    let grf_tracked = (0..6).any(|c| ext.map_or(1.0, |e| e.grf_weight_factor(c)) > 0.0);
    if f.adjust_grf && grf_tracked {
        let mut cols = vec![];
        let mut tw = vec![];
        let mut w = vec![];
        for fi in 0..p.feet.len() {
            for c in 0..6 {
                cols.push(p.grf_hind[fi].iter().map(|v| v[c]).collect::<Vec<f64>>());
                tw.push(
                    p.stance[fi]
                        .iter()
                        .map(|&s| if s { 1.0 } else { 0.0 })
                        .collect::<Vec<f64>>(),
                );
                let factor = ext.map_or(1.0, |e| e.grf_weight_factor(c));
                w.push(factor * if c < 3 { cfg.sigma_force_n } else { cfg.sigma_moment_nm }.powi(-2));
            }
        }
        let vars: Vec<Var> = grf_ctrl.iter().map(|&c| Var::Control(c)).collect();
        let t = Tracking::new(vars, Trajectory::new(p.tg.clone(), cols)?)?
            .with_weights(w)?
            .with_time_weights(Trajectory::new(p.tg.clone(), tw)?)?;
        ph.add_goal(Goal::integral("track_grf", t))?;
    }
    let (reg_vars, sig): (Vec<Var>, f64) = match f.case {
        ImplicitCase::AccelerationControls => (layout.qdd.clone(), cfg.sigma_acc),
        ImplicitCase::JerkControls => (layout.jerk.iter().map(|&c| Var::Control(c)).collect(), cfg.sigma_jerk),
    };
    ph.add_goal(Goal::integral(
        "regularisation",
        Effort::vars(reg_vars).with_weights(vec![sig.powi(-2); nq])?,
    ))?;

    // Residual path constraint.
    let mut rvars: Vec<Var> = vec![];
    rvars.extend(layout.q.iter().map(|&i| Var::State(i)));
    rvars.extend(layout.qd.iter().map(|&i| Var::State(i)));
    rvars.extend(layout.qdd.iter().copied());
    rvars.extend(grf_ctrl.iter().map(|&c| Var::Control(c)));
    let rf = ResidualFn {
        nq,
        exp: if f.adjust_grf { None } else { p.exp_loads.clone() },
        feet: p.feet.clone(),
    };
    let frac = cfg.reduction.fraction();
    let tolv: Vec<f64> = rms_before.iter().map(|r| (frac * r).max(1e-6)).collect();
    let scales: Vec<f64> = rms_before.iter().map(|r| r.max(1e-3)).collect();
    let mut rb = Bridged::new(rf, p.model.clone());
    rb.second_order = cfg.residual_curvature.exact_for(f);
    ph.add_path_constraint(
        PathConstraint::symmetric("pelvis_residual", Gathered { b: rb, vars: rvars }, tolv)
            .with_scales(scales)
            .at(ConstraintPoints::All),
    )?;

    if let Some(e) = ext {
        let ctx = ExtCtx {
            model: &p.model,
            feet: &p.feet,
            q: layout.q.iter().map(|&i| Var::State(i)).collect(),
            qd: layout.qd.iter().map(|&i| Var::State(i)).collect(),
            grf_ctrl: &grf_ctrl,
            grid_s: &p.tg,
            stance: &p.stance,
        };
        e.extend(&mut ph, &ctx)?;
    }

    // Initial guess: experimental data.
    let mut g = gaitlab_ocp::Guess::new();
    let mut gv: Vec<Var> = vec![];
    let mut gc: Vec<Vec<f64>> = vec![];
    for i in 0..nq {
        gv.push(Var::State(layout.q[i]));
        gc.push(p.qg[0][i].clone());
        gv.push(Var::State(layout.qd[i]));
        gc.push(p.qg[1][i].clone());
        gv.push(layout.qdd[i]);
        gc.push(p.qg[2][i].clone());
        if f.case == ImplicitCase::JerkControls {
            gv.push(Var::Control(layout.jerk[i]));
            gc.push(p.qg[3][i].clone());
        }
    }
    for (k, &c) in grf_ctrl.iter().enumerate() {
        gv.push(Var::Control(c));
        gc.push(p.grf_hind[k / 6].iter().map(|w| w[k % 6]).collect());
    }
    if let Some(w) = &cfg.warm_start {
        if w.dof_names != names || w.time.len() < 2 {
            return Err(GaitError::Input(
                "warm start: different model (DOF names) or empty solution".into(),
            ));
        }
        let rs = |y: &[f64]| -> Vec<f64> { p.tg.iter().map(|&t| interp(&w.time, y, t)).collect() };
        let per = if f.case == ImplicitCase::JerkControls { 4 } else { 3 };
        for i in 0..nq {
            gc[per * i] = rs(&w.q[i]);
            gc[per * i + 1] = rs(&w.qd[i]);
            gc[per * i + 2] = rs(&w.qdd[i]);
        }
        if w.grf.len() == p.feet.len() {
            for k in 0..grf_ctrl.len() {
                let y: Vec<f64> = w.grf[k / 6].iter().map(|v| v[k % 6]).collect();
                gc[per * nq + k] = rs(&y);
            }
        }
    }
    g = g.with_trajectory(&gv, &Trajectory::new(p.tg.clone(), gc)?)?;
    ph.set_guess(g)?;

    let ocp = transcribe(&ph, &Mesh::uniform(cfg.intervals)?, cfg.transcription)?;
    let n_variables = ocp.initial_z().len();
    let opts = NlpOptions {
        tol: cfg.tol,
        max_iter: cfg.max_iter,
        hessian: cfg.hessian,
        print_level: cfg.print_level,
        max_wall_time_s: cfg.max_wall_time_s,
        threads: cfg.threads,
    };
    let sol = ocp.solve(&RipoptSolver::default(), &opts);

    // Post-processing at the nodes.
    let nodes: Vec<usize> = (0..sol.time.len()).filter(|&k| sol.is_node[k]).collect();
    let time: Vec<f64> = nodes.iter().map(|&k| sol.time[k]).collect();
    let series = |v: Var| -> Vec<f64> {
        nodes
            .iter()
            .map(|&k| match v {
                Var::State(i) => sol.states[i][k],
                Var::Control(i) => sol.controls[i][k],
                Var::Param(i) => sol.params[i],
            })
            .collect()
    };
    let q: Vec<Vec<f64>> = layout.q.iter().map(|&i| series(Var::State(i))).collect();
    let qd: Vec<Vec<f64>> = layout.qd.iter().map(|&i| series(Var::State(i))).collect();
    let qdd: Vec<Vec<f64>> = layout.qdd.iter().map(|&v| series(v)).collect();
    let nf = p.feet.len();
    let nn = nodes.len();
    let grf_exp: Vec<Vec<[f64; 6]>> = (0..nf)
        .map(|fi| node_idx.iter().map(|&k| p.grf_hind[fi][k]).collect())
        .collect();
    let mut grf = vec![vec![[0.0; 6]; nn]; nf];
    if f.adjust_grf {
        for (k, &c) in grf_ctrl.iter().enumerate() {
            let s = series(Var::Control(c));
            for n in 0..nn {
                grf[k / 6][n][k % 6] = s[n];
            }
        }
    }
    let mut tau = vec![vec![0.0; nn]; nq];
    let mut res_after = vec![vec![]; 6];
    for n in 0..nn {
        let qn: Vec<f64> = (0..nq).map(|i| q[i][n]).collect();
        let qdn: Vec<f64> = (0..nq).map(|i| qd[i][n]).collect();
        let qddn: Vec<f64> = (0..nq).map(|i| qdd[i][n]).collect();
        let w: Vec<[f64; 6]> = (0..nf).map(|fi| grf[fi][n]).collect();
        let t = if f.adjust_grf {
            id_at(&p, &mut ws, time[n], &qn, &qdn, &qddn, Some(&w))
        } else {
            // Measured loads; report them about the body origin at the solution pose.
            forward_kinematics(model, &mut ws, &qn);
            if let Some(e) = &p.exp_loads {
                for (fi, l) in e.at(time[n]).iter().enumerate() {
                    let pp = ws.body_position(p.feet[fi]);
                    let m = l.torque + (l.point - pp).cross(&l.force);
                    grf[fi][n] = [l.force.x, l.force.y, l.force.z, m.x, m.y, m.z];
                }
            }
            id_at(&p, &mut ws, time[n], &qn, &qdn, &qddn, None)
        };
        for i in 0..nq {
            tau[i][n] = t[i];
        }
        for j in 0..6 {
            res_after[j].push(t[j]);
        }
    }
    let rms_after: Vec<f64> = res_after.iter().map(|v| rms(v)).collect();
    let rmse_dof: Vec<f64> = (0..nq)
        .map(|i| {
            let e: Vec<f64> = (0..nn).map(|n| q[i][n] - p.qg[0][i][node_idx[n]]).collect();
            rms(&e) * if p.rot[i] { 180.0 / std::f64::consts::PI } else { 100.0 }
        })
        .collect();
    let mean = |v: Vec<f64>| {
        if v.is_empty() {
            0.0
        } else {
            v.iter().sum::<f64>() / v.len() as f64
        }
    };
    let rmse_deg_mean = mean((0..nq).filter(|&i| p.rot[i]).map(|i| rmse_dof[i]).collect());
    let rmse_cm_mean = mean((0..nq).filter(|&i| !p.rot[i]).map(|i| rmse_dof[i]).collect());
    // Markers.
    let (mk_idx, mk_data, _) = marker_reference(&p, reference)?;
    let mut mk_err = vec![0.0; mk_idx.len()];
    for n in 0..nn {
        let qn: Vec<f64> = (0..nq).map(|i| q[i][n]).collect();
        let m = markers_at(model, &mut ws, &qn);
        for (j, &mi) in mk_idx.iter().enumerate() {
            for a in 0..3 {
                let d = m[3 * mi + a] - mk_data[j][a][node_idx[n]];
                mk_err[j] += d * d;
            }
        }
    }
    let rmse_marker_cm_mean = mean(mk_err.iter().map(|e| (e / nn as f64).sqrt() * 100.0).collect());
    let mut ef = vec![];
    let mut em = vec![];
    for fi in 0..nf {
        for c in 0..6 {
            let e: Vec<f64> = (0..nn).map(|n| grf[fi][n][c] - grf_exp[fi][n][c]).collect();
            if c < 3 {
                ef.push(rms(&e));
            } else {
                em.push(rms(&e));
            }
        }
    }
    let status = match &sol.status {
        NlpStatus::Converged => "converged".to_string(),
        NlpStatus::Acceptable => "acceptable".to_string(),
        NlpStatus::Failed(r) => format!("failed: {r}"),
    };
    let mut rb = [0.0; 6];
    let mut ra = [0.0; 6];
    rb.copy_from_slice(&rms_before);
    ra.copy_from_slice(&rms_after);
    let result = TrackResult {
        formulation: f.name(),
        converged: matches!(sol.status, NlpStatus::Converged),
        status,
        iterations: sol.iterations,
        solve_s: sol.solve_time_s,
        total_s: wall.elapsed().as_secs_f64(),
        objective: sol.objective,
        n_variables,
        time,
        dof_names: names,
        q,
        qd,
        qdd,
        tau,
        grf_bodies: p.feet.iter().map(|&b| model.body_names()[b].to_string()).collect(),
        grf,
        grf_exp,
        residual_rms_before: rb,
        residual_rms_after: ra,
        rmse_dof,
        rmse_deg_mean,
        rmse_cm_mean,
        rmse_marker_cm_mean,
        rmse_grf_n_mean: mean(ef),
        rmse_grm_nm_mean: mean(em),
    };
    Ok((result, sol.params.clone()))
}

/// Marker reference on the fine grid: experimental markers if given (matched by name), else
/// the model's markers at the experimental coordinates.
#[allow(clippy::type_complexity)]
fn marker_reference(
    p: &Prepared,
    r: &TrackingReference,
) -> Result<(Vec<usize>, Vec<[Vec<f64>; 3]>, Vec<f64>), GaitError> {
    let model = &p.model;
    let mut ws = Workspace::<f64>::new(model);
    match &r.markers {
        Some(mr) => {
            let mut idx = vec![];
            let mut data = vec![];
            let mut w = vec![];
            for (j, n) in mr.names.iter().enumerate() {
                let wj = mr.weights.get(j).copied().unwrap_or(1.0);
                if !(wj > 0.0) {
                    continue;
                }
                if let Some(mi) = model.marker_index(n) {
                    idx.push(mi);
                    w.push(wj);
                    let mut d: [Vec<f64>; 3] = Default::default();
                    for a in 0..3 {
                        let col: Vec<f64> = mr.rows.iter().map(|row| row[3 * j + a]).collect();
                        d[a] = p.tg.iter().map(|&t| interp(&r.time, &col, t)).collect();
                    }
                    data.push(d);
                }
            }
            if idx.is_empty() {
                return Err(GaitError::Input("no reference marker matches a model marker".into()));
            }
            Ok((idx, data, w))
        }
        None => {
            let nm = model.n_markers();
            let mut data: Vec<[Vec<f64>; 3]> = vec![Default::default(); nm];
            for k in 0..p.tg.len() {
                let q: Vec<f64> = (0..p.nq).map(|i| p.qg[0][i][k]).collect();
                let m = markers_at(model, &mut ws, &q);
                for j in 0..nm {
                    for a in 0..3 {
                        data[j][a].push(m[3 * j + a]);
                    }
                }
            }
            Ok(((0..nm).collect(), data, vec![1.0; nm]))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use gaitlab_ocp::scalar::JacDual;

    /// Derivative check of the bridged residual (C/D form: GRF controls on two bodies) on the
    /// builtin 37-DOF model: dual Jacobian and bridged hyper-dual Hessian blocks vs central
    /// finite differences of f64 evaluations.
    #[test]
    fn residual_derivatives_match_finite_differences() {
        let (model, _) = gaitlab_opensim::load_model("builtin:fullbody").unwrap();
        let nb = model.n_bodies();
        let nq = model.ndof();
        let rf = ResidualFn {
            nq,
            exp: None,
            feet: vec![nb - 1, nb / 2],
        };
        let b = Bridged::new(rf, Arc::new(model.clone()));
        let pt = PointInfo {
            index: 0,
            node: Some(0),
            tau: 0.3,
            time: 0.3,
            probe: false,
        };
        let n = 3 * nq + 12;
        let mut s = 0.12345f64;
        let mut rnd = || {
            s = (s * 9301.0 + 49297.0) % 233280.0;
            s / 233280.0 - 0.5
        };
        let z: Vec<f64> = (0..n)
            .map(|i| if i >= 3 * nq { 300.0 * rnd() } else { rnd() })
            .collect();
        let f = |z: &[f64]| b.value(&pt, z);
        // Jacobian.
        let mut max_err: f64 = 0.0;
        for j in (0..n).step_by(7) {
            let zd: Vec<JacDual> = z
                .iter()
                .enumerate()
                .map(|(i, &v)| {
                    if i == j {
                        JacDual::variable(v, 0)
                    } else {
                        JacDual::from_re(v)
                    }
                })
                .collect();
            let mut out = vec![JacDual::from_re(0.0); 6];
            b.call(&pt, &zd, &mut out);
            let h = 1e-6 * (1.0 + z[j].abs());
            let (mut zp, mut zm) = (z.clone(), z.clone());
            zp[j] += h;
            zm[j] -= h;
            let (fp, fm) = (f(&zp), f(&zm));
            for r in 0..6 {
                let fd = (fp[r] - fm[r]) / (2.0 * h);
                let ad = out[r].eps[0];
                max_err = max_err.max((fd - ad).abs() / (1.0 + fd.abs()));
            }
        }
        assert!(max_err < 1e-6, "Jacobian error {max_err}");
        // Hessian blocks: eps1 on inputs a.., eps2 on inputs b.. (as the transcription seeds).
        let blocks = [
            (0usize, 0usize),
            (2, nq + 3),
            (5, 2 * nq + 1),
            (nq + 1, 3 * nq),
            (1, 3 * nq + 6),
        ];
        let max_err = crate::bridge::hessian_block_error(&z, &blocks, |zh, out| b.call(&pt, zh, out), f);
        assert!(max_err < 1e-4, "Hessian error {max_err}");
    }
}
