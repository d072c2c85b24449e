//! Foot-ground contact calibration (METHODS P4.2, issue 15): the D2 tracking problem
//! ([`crate::track`]) plus the contact parameters as static NLP parameters and the
//! GRF-consistency path constraint ([`consistency`]) in stance, solved in stages
//! ([`schedule`]).
//!
//! Per step: x = [q, q̇, q̈], u = [jerk, GRF_u]; cost ∫ Σ(q − q_exp)² + Σ(GRF_u − GRF_exp)²
//! (the step's components, stance only) + Σ jerk² (Eq. 4.14); residuals within ±100 % of the
//! experimental RMS ([`CalibrationConfig::default`]); `|GRF_u − GRF_CM(q, q̇, s)| ≤ ε` per
//! foot in stance. Each step starts from the previous one's states, controls and parameters.
//! A step that does not converge is an error ([`GaitError::NotConverged`]): a pipeline must
//! not cache it.

pub mod consistency;
pub mod diagnose;
pub mod params;
pub mod schedule;

use std::sync::Arc;

use gaitlab_body::{forward_kinematics_vel, Model, Workspace};
use gaitlab_contact::layout::kinematics::FootBodies;
use gaitlab_contact::layout::Side;
use gaitlab_contact::spring_damper::UnitParams;
use gaitlab_ocp::{Bounds, ConstraintPoints, PathConstraint, Phase, Var};

use crate::bridge::Bridged;
use crate::reference::{interp, TrackingReference};
use crate::track::{track_with, ExtCtx, Extension, Gathered, Reduction, TrackConfig, TrackResult};
use crate::{Formulation, GaitError};
use consistency::{foot_wrench, Consistency, Slot};

pub use diagnose::{resting_length_for_load, stance_diagnostics, stance_ground_velocity, FootStanceDiagnostics};
pub use params::{calibrated_params, CalibratedParam, ContactSetup, ParamKind, STIFFNESS_SCALE};
pub use schedule::{thesis_schedule, CalibrationStep, GrfTracked};

/// Configuration of [`calibrate`].
#[derive(Debug, Clone)]
pub struct CalibrationConfig {
    /// The D2 solver settings (the formulation is forced to D2; `warm_start` seeds step 1).
    pub track: TrackConfig,
    /// The schedule, run in order.
    pub steps: Vec<CalibrationStep>,
    /// Starting parameters per layout group; `None`: the layout's initial guesses.
    pub start: Option<Vec<UnitParams<f64>>>,
    /// Where the foot's measured vertical force is below this (N) in stance, the consistency
    /// band widens from ε to ε + this on every component (forces N, moments N m scaled alike:
    /// the outputs are multiplied by ε / (ε + L)); 0: ε over the whole stance. It relaxes the
    /// heel-strike / toe-off samples, where a rigid sole cannot follow the IK foot (issue 15),
    /// while still bounding the contact model there.
    pub consistency_load_n: f64,
}

impl Default for CalibrationConfig {
    /// Residuals within ±100 % of their experimental RMS (P4.2) and the thesis schedule with
    /// 30 N / 30 N m consistency tolerances, no retightening.
    fn default() -> Self {
        CalibrationConfig {
            track: TrackConfig {
                reduction: Reduction::Fraction(1.0),
                ..TrackConfig::default()
            },
            steps: thesis_schedule(30.0, Some(30.0), &[]),
            start: None,
            consistency_load_n: 0.0,
        }
    }
}

/// Figures of one step.
#[derive(Debug, Clone)]
pub struct StepResult {
    pub name: String,
    pub free: Vec<ParamKind>,
    pub iterations: usize,
    pub solve_s: f64,
    /// Wall time of the step (setup, solve, post-processing).
    pub total_s: f64,
    pub converged: bool,
    pub status: String,
    /// Pelvis residual RMS per component after the step (N, N m).
    pub residual_rms: [f64; 6],
    /// Mean RMSE of the rotational (deg) and translational (cm) coordinates.
    pub rmse_deg_mean: f64,
    pub rmse_cm_mean: f64,
    /// Mean RMSE of the GRF controls vs measured, forces (N) and moments (N m), all nodes.
    pub rmse_grf_n_mean: f64,
    pub rmse_grm_nm_mean: f64,
    /// Mean RMSE of the contact model's wrench (at the solution's q, q̇ and parameters) vs
    /// measured, over the stance nodes: forces (N), moments (N m).
    pub cm_rmse_grf_n_mean: f64,
    pub cm_rmse_grm_nm_mean: f64,
    /// Contact-model wrench per foot (reference order) and node; zero outside stance.
    pub cm_grf: Vec<Vec<[f64; 6]>>,
    /// Parameters per group after the step.
    pub group_params: Vec<UnitParams<f64>>,
}

/// Result of [`calibrate`].
#[derive(Debug, Clone)]
pub struct CalibrationResult {
    /// Every group's K, c and µ after the last step, with bounds.
    pub params: Vec<CalibratedParam>,
    /// The same per group.
    pub group_params: Vec<UnitParams<f64>>,
    pub steps: Vec<StepResult>,
    /// The last step's solution (q, q̇, q̈, GRF controls, figures).
    pub solution: TrackResult,
}

/// The calibration additions to one step's problem.
struct CalibExt<'a> {
    setup: &'a ContactSetup,
    step: &'a CalibrationStep,
    current: &'a [UnitParams<f64>],
    reference: &'a TrackingReference,
    consistency_load_n: f64,
}

/// The side of a ground-reaction body from its `_r` / `_l` suffix.
fn side_of(body: &str) -> Result<Side, GaitError> {
    if body.ends_with("_r") {
        Ok(Side::Right)
    } else if body.ends_with("_l") {
        Ok(Side::Left)
    } else {
        Err(GaitError::Input(format!(
            "ground-reaction body '{body}': cannot tell the foot side (expected a name ending in _r or _l)"
        )))
    }
}

impl Extension for CalibExt<'_> {
    fn grf_weight_factor(&self, c: usize) -> f64 {
        self.step.tracked.factor(c)
    }

    fn extend(&self, ph: &mut Phase, ctx: &ExtCtx) -> Result<(), GaitError> {
        let mut slots = vec![];
        let mut pvars = vec![];
        for (g, cur) in self.setup.layout.groups.iter().zip(self.current) {
            let mut s = [Slot::Fixed(0.0); 4];
            for (ki, k) in ParamKind::EVERY.into_iter().enumerate() {
                s[ki] = if self.step.free.contains(&k) {
                    let (r, sc) = (k.range(g), k.nlp_scale());
                    let b = Bounds {
                        lower: r.lower * sc,
                        upper: r.upper * sc,
                    };
                    let i = ph.add_parameter(&format!("contact/{}_g{}", k.symbol(), g.id), b, k.get(cur) * sc)?;
                    pvars.push(Var::Param(i));
                    Slot::Free(pvars.len() - 1)
                } else {
                    Slot::Fixed(k.get(cur))
                };
            }
            slots.push(s);
        }
        // per foot and fine-grid sample: 0 outside stance (no constraint), 1 in stance, and
        // ε / (ε + L) in stance under the load threshold L (the band widens to ε + L)
        let load = self.consistency_load_n;
        let relaxed = self.step.force_tol_n / (self.step.force_tol_n + load);
        let weights: Vec<Vec<f64>> = ctx
            .stance
            .iter()
            .zip(&self.reference.grf)
            .map(|(stance, f)| {
                let fy: Vec<f64> = f.force.iter().map(|v| v[1]).collect();
                stance
                    .iter()
                    .zip(ctx.grid_s)
                    .map(|(&s, &t)| match s {
                        false => 0.0,
                        true if load > 0.0 && interp(&f.time, &fy, t) < load => relaxed,
                        true => 1.0,
                    })
                    .collect()
            })
            .collect();
        add_consistency(
            ph,
            ctx,
            self.setup,
            &slots,
            &pvars,
            &weights,
            self.step.force_tol_n,
            self.step.moment_tol_nm,
        )
    }
}

/// The GRF-consistency path constraint (`|GRF_u − GRF_CM(q, q̇, s)| ≤ tol`, [`consistency`])
/// for every ground-reaction foot with a positive weight somewhere in `weights` (the factor on
/// the constraint's output per fine-grid sample, per foot in the reference's order; 0: no
/// constraint there), with the group parameters from `slots` (free ones are `pvars`, in slot
/// order). Forces only when `moment_tol_nm` is `None`.
#[allow(clippy::too_many_arguments)]
pub(crate) fn add_consistency(
    ph: &mut Phase,
    ctx: &ExtCtx,
    setup: &ContactSetup,
    slots: &[[Slot; 4]],
    pvars: &[Var],
    weights: &[Vec<f64>],
    force_tol_n: f64,
    moment_tol_nm: Option<f64>,
) -> Result<(), GaitError> {
    let layout = Arc::new(setup.layout.clone());
    let nq = ctx.q.len();
    for (fi, &body) in ctx.feet.iter().enumerate() {
        if !weights[fi].iter().any(|&w| w > 0.0) {
            continue;
        }
        let name = ctx.model.body_names()[body].to_string();
        let side = side_of(&name)?;
        let bodies = FootBodies::find(ctx.model, side).map_err(|e| GaitError::Input(e.to_string()))?;
        if bodies.hindfoot != body {
            return Err(GaitError::Input(format!(
                "ground reactions on '{name}': the contact model loads the hindfoot body calcn_{}",
                side.suffix()
            )));
        }
        let cons = Consistency {
            nq,
            bodies,
            layout: layout.clone(),
            points_m: layout.unit_positions_m(side, &setup.scales),
            foot_model: setup.foot_model,
            slots: slots.to_vec(),
            grid_s: ctx.grid_s.to_vec(),
            weight: weights[fi].clone(),
            with_moments: moment_tol_nm.is_some(),
        };
        let mut vars: Vec<Var> = ctx.q.iter().chain(&ctx.qd).copied().collect();
        vars.extend(ctx.grf_ctrl[6 * fi..6 * fi + 6].iter().map(|&c| Var::Control(c)));
        vars.extend(pvars.iter().copied());
        let mut tol = vec![force_tol_n; 3];
        if let Some(m) = moment_tol_nm {
            tol.extend([m; 3]);
        }
        let b = Bridged::new(cons, ctx.model.clone());
        ph.add_path_constraint(
            PathConstraint::symmetric(&format!("grf_consistency/{name}"), Gathered { b, vars }, tol.clone())
                .with_scales(tol)
                .at(ConstraintPoints::All),
        )?;
    }
    Ok(())
}

/// Check the inputs of [`calibrate`]; returns the starting parameters.
fn check_inputs(
    setup: &ContactSetup,
    reference: &TrackingReference,
    cfg: &CalibrationConfig,
) -> Result<Vec<UnitParams<f64>>, GaitError> {
    setup.validate()?;
    if cfg.steps.is_empty() {
        return Err(GaitError::Input("calibration: the schedule has no steps".into()));
    }
    cfg.steps.iter().try_for_each(|s| s.validate())?;
    if reference.grf.is_empty() {
        return Err(GaitError::Input(
            "calibration: the reference has no ground reactions".into(),
        ));
    }
    if !reference.grf.iter().any(|f| f.stance.iter().any(|&s| s)) {
        return Err(GaitError::Input(
            "calibration: no foot is in stance anywhere in the reference".into(),
        ));
    }
    let start = cfg.start.clone().unwrap_or_else(|| setup.initial_group_params());
    if start.len() != setup.layout.groups.len() {
        return Err(GaitError::Input(format!(
            "calibration: {} starting parameter sets for the {} groups of layout '{}'",
            start.len(),
            setup.layout.groups.len(),
            setup.layout.name
        )));
    }
    for (g, p) in setup.layout.groups.iter().zip(&start) {
        for k in ParamKind::EVERY {
            let (r, v) = (k.range(g), k.get(p));
            if !(v >= r.lower && v <= r.upper) {
                return Err(GaitError::Input(format!(
                    "calibration start: group {} {} = {v} outside its bounds [{}, {}]",
                    g.id,
                    k.name(),
                    r.lower,
                    r.upper
                )));
            }
        }
    }
    Ok(start)
}

/// Calibrate the foot-contact parameters of `setup` on `reference` (its whole time span: pass
/// the window where every load is measured) with the schedule of `cfg`.
pub fn calibrate(
    model: &Model,
    reference: &TrackingReference,
    setup: &ContactSetup,
    cfg: &CalibrationConfig,
) -> Result<CalibrationResult, GaitError> {
    let mut current = check_inputs(setup, reference, cfg)?;
    let solve_model = crate::track::solve_model(model, cfg.track.smooth_splines)?;
    let eval_model: &Model = &solve_model;
    let mut warm = cfg.track.warm_start.clone();
    let mut steps = vec![];
    let mut last = None;
    for step in &cfg.steps {
        let tc = TrackConfig {
            formulation: Formulation::D2,
            warm_start: warm.clone(),
            ..cfg.track.clone()
        };
        let ext = CalibExt {
            setup,
            step,
            current: &current,
            reference,
            consistency_load_n: cfg.consistency_load_n,
        };
        let (tr, p) = track_with(model, reference, &tc, Some(&ext))?;
        if !tr.converged {
            return Err(GaitError::NotConverged(format!(
                "calibration step '{}' ({} iterations, {:.1} s): {}",
                step.name, tr.iterations, tr.solve_s, tr.status
            )));
        }
        let mut pi = 0;
        for cur in current.iter_mut() {
            for k in ParamKind::EVERY {
                if step.free.contains(&k) {
                    k.set(cur, p[pi] / k.nlp_scale());
                    pi += 1;
                }
            }
        }
        steps.push(step_result(eval_model, reference, setup, step, &tr, &current)?);
        let tr = Arc::new(tr);
        warm = Some(tr.clone());
        last = Some(tr);
    }
    let solution = Arc::try_unwrap(last.unwrap()).unwrap_or_else(|a| (*a).clone());
    Ok(CalibrationResult {
        params: calibrated_params(setup, &current),
        group_params: current,
        steps,
        solution,
    })
}

/// The contact model's wrench per foot (the reference's order) at a solution's nodes, and its
/// RMSE against the measured wrench over the nodes a plate measures in stance.
pub(crate) struct ContactWrenches {
    /// `per_node[f][n]`: force (3) and moment about the hindfoot origin (3), ground frame;
    /// zero at the nodes not evaluated.
    pub per_node: Vec<Vec<[f64; 6]>>,
    /// `measured[f][n]`: a plate measures foot `f` in stance at node `n`.
    pub measured: Vec<Vec<bool>>,
    pub rmse_grf_n_mean: f64,
    pub rmse_grm_nm_mean: f64,
}

/// [`ContactWrenches`] of `tr` with `params`: at every node (`everywhere`) or only where the
/// reference is in stance.
pub(crate) fn contact_wrenches(
    model: &Model,
    reference: &TrackingReference,
    setup: &ContactSetup,
    tr: &TrackResult,
    params: &[UnitParams<f64>],
    everywhere: bool,
) -> Result<ContactWrenches, GaitError> {
    let mut ws = Workspace::<f64>::new(model);
    let nq = tr.q.len();
    let mut per_node = vec![];
    let mut measured = vec![];
    let (mut ef, mut em) = (vec![], vec![]);
    for (fi, f) in reference.grf.iter().enumerate() {
        let side = side_of(&f.body)?;
        let bodies = FootBodies::find(model, side).map_err(|e| GaitError::Input(e.to_string()))?;
        let pts = setup.layout.unit_positions_m(side, &setup.scales);
        let mut series = vec![[0.0; 6]; tr.time.len()];
        let mut on_plate = vec![false; tr.time.len()];
        let mut sq = [0.0; 6];
        let mut count = 0usize;
        for (n, &t) in tr.time.iter().enumerate() {
            // the sample nearest the node, as the tracking problem's stance mask takes it
            let j = f.time.partition_point(|v| *v < t).min(f.time.len() - 1);
            let j = if j > 0 && (t - f.time[j - 1]).abs() < (f.time[j] - t).abs() {
                j - 1
            } else {
                j
            };
            on_plate[n] = f.stance[j];
            if !(everywhere || f.stance[j]) {
                continue;
            }
            let q: Vec<f64> = (0..nq).map(|i| tr.q[i][n]).collect();
            let qd: Vec<f64> = (0..nq).map(|i| tr.qd[i][n]).collect();
            forward_kinematics_vel(model, &mut ws, &q, &qd);
            series[n] = foot_wrench(&ws, &bodies, &setup.layout, &pts, params, &setup.foot_model);
            if f.stance[j] {
                for c in 0..6 {
                    sq[c] += (series[n][c] - tr.grf_exp[fi][n][c]).powi(2);
                }
                count += 1;
            }
        }
        if count > 0 {
            for (c, s) in sq.iter().enumerate() {
                let r = (s / count as f64).sqrt();
                if c < 3 {
                    ef.push(r)
                } else {
                    em.push(r)
                }
            }
        }
        per_node.push(series);
        measured.push(on_plate);
    }
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len().max(1) as f64;
    Ok(ContactWrenches {
        per_node,
        measured,
        rmse_grf_n_mean: mean(&ef),
        rmse_grm_nm_mean: mean(&em),
    })
}

/// The figures of a converged step, with the contact model evaluated at the solution.
fn step_result(
    model: &Model,
    reference: &TrackingReference,
    setup: &ContactSetup,
    step: &CalibrationStep,
    tr: &TrackResult,
    params: &[UnitParams<f64>],
) -> Result<StepResult, GaitError> {
    let cw = contact_wrenches(model, reference, setup, tr, params, false)?;
    Ok(StepResult {
        name: step.name.clone(),
        free: step.free.clone(),
        iterations: tr.iterations,
        solve_s: tr.solve_s,
        total_s: tr.total_s,
        converged: tr.converged,
        status: tr.status.clone(),
        residual_rms: tr.residual_rms_after,
        rmse_deg_mean: tr.rmse_deg_mean,
        rmse_cm_mean: tr.rmse_cm_mean,
        rmse_grf_n_mean: tr.rmse_grf_n_mean,
        rmse_grm_nm_mean: tr.rmse_grm_nm_mean,
        cm_rmse_grf_n_mean: cw.rmse_grf_n_mean,
        cm_rmse_grm_nm_mean: cw.rmse_grm_nm_mean,
        cm_grf: cw.per_node,
        group_params: params.to_vec(),
    })
}
