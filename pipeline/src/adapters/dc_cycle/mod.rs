//! `dc_cycle` (METHODS P4.3, issue 15): one dynamically consistent gait cycle per walking
//! trial with the CALIBRATED foot contact model (`contact_calibration`'s parameters, fixed):
//! D2 whose ground-reaction controls equal the contact model's wrench at every node, tracking
//! the IK coordinates and the plates' wrenches where plates measure the feet (unmeasured
//! contact is the contact model's prediction), in the residual-reduction continuation 70 %
//! then 95 % (each solve warm-started from the last): `gaitlab_gait::dc_cycle`. The cycle is
//! `track`'s (same window and inputs). This motion is the initial guess of predictions. A
//! solve that does not converge fails the node; nothing is cached.
//!
//! Outputs: `solution.parquet` (q, q̇, q̈, τ, the GRF controls), `summary.json` (`track`'s keys,
//! plus the contact model's GRF/GRM RMSE against the plates, the solves and the steps),
//! `steps.md` and `contact_grf.parquet` (contact-model against measured wrenches per node).
//! Walks with crutches are not in its default set (no crutch contact model yet).

use std::collections::BTreeMap;

use gaitlab_contact::spring_damper::UnitParams;
use gaitlab_gait as gait;
use serde::{Deserialize, Serialize};

use super::{node, section};
use crate::engine::{Inputs, NodePlan, Outputs, Settings, StageDef, StageError, Validate};
use crate::session::{Session, TrialKind};

pub struct DcCycle;

/// The `[dc_cycle]` table.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DcCycleSpec {
    /// Solve the DC cycle (needs `[contact] enabled`: the calibrated parameters).
    pub enabled: bool,
    /// Walking trials (empty: every walking trial without devices).
    pub trials: Vec<String>,
    /// Mesh intervals over the cycle.
    pub intervals: usize,
    /// Residual reduction of each solve of the continuation (% of the experimental RMS).
    pub reductions_percent: Vec<f64>,
    /// GRF-consistency tolerances: forces (N), moments (N m).
    pub force_tol_n: f64,
    pub moment_tol_nm: f64,
    /// What is tracked: `q+grf` (default), `q` (every ground reaction predicted) or `grf`.
    pub tracked: String,
    /// Interior-point iterations per solve.
    pub max_iterations: usize,
    /// ripopt's print level (0: quiet; 5: one line per iteration on stderr).
    pub solver_print_level: u8,
}

impl Default for DcCycleSpec {
    fn default() -> Self {
        DcCycleSpec {
            enabled: false,
            trials: vec![],
            intervals: 30,
            reductions_percent: vec![70.0, 95.0],
            force_tol_n: 30.0,
            moment_tol_nm: 30.0,
            tracked: "q+grf".into(),
            max_iterations: 1000,
            solver_print_level: 0,
        }
    }
}

impl Validate for DcCycleSpec {
    fn validate(&self) -> Result<(), String> {
        gait::DcTracked::parse(&self.tracked).map_err(|_| format!("tracked: '{}' is not q+grf, q or grf", self.tracked))?;
        for (k, v) in [("force_tol_n", self.force_tol_n), ("moment_tol_nm", self.moment_tol_nm)] {
            if !(v > 0.0 && v.is_finite()) {
                return Err(format!("{k}: {v} is not a positive number"));
            }
        }
        if self.reductions_percent.is_empty() {
            return Err("reductions_percent: empty (the thesis: [70.0, 95.0])".into());
        }
        if let Some(r) = self.reductions_percent.iter().find(|r| !(r.is_finite() && **r < 100.0)) {
            return Err(format!("reductions_percent: {r} is not below 100"));
        }
        if self.intervals < 4 {
            return Err(format!("intervals: {} (need at least 4)", self.intervals));
        }
        if self.max_iterations == 0 {
            return Err("max_iterations: 0".into());
        }
        Ok(())
    }
}

/// What a `dc_cycle` node reads: its table, the calibration it takes the parameters from and
/// the plan `track` has for the trial (the cycle's inputs).
#[derive(Serialize, Deserialize)]
struct Config {
    dc_cycle: DcCycleSpec,
    /// The trial `contact_calibration` calibrated on (its node's unit).
    calibrated_on: String,
    track: super::track::Config,
}

impl StageDef<Session> for DcCycle {
    fn name(&self) -> &'static str {
        "dc_cycle"
    }
    fn about(&self) -> &'static str {
        "one dynamically consistent cycle with the calibrated contact model (P4.3; the predictions' guess)"
    }
    fn code(&self) -> BTreeMap<String, String> {
        super::code!()
    }
    fn settings(&self) -> Option<Settings> {
        Some(Settings::of::<DcCycleSpec>("dc_cycle"))
    }
    fn plan(&self, s: &Session) -> Result<Vec<NodePlan>, String> {
        let spec: DcCycleSpec = s.table("dc_cycle")?;
        if !spec.enabled {
            return Ok(vec![]);
        }
        let contact: super::contact_calibration::ContactSpec = s.table("contact")?;
        if !(contact.enabled && s.file.ik.enabled && s.file.id.enabled) {
            return Err(format!(
                "{}: dc_cycle.enabled: the DC cycle needs the calibrated contact model ([contact] enabled = true, with [ik] and [id])",
                s.path.display()
            ));
        }
        let calibrated_on = super::contact_calibration::chosen_trial(s, &contact)?.name.clone();
        let mut trials = vec![];
        for t in s.file.trials.iter().filter(|t| t.kind == TrialKind::Walk) {
            if spec.trials.is_empty() {
                if t.devices().is_empty() {
                    trials.push(t);
                }
            } else if spec.trials.contains(&t.name) {
                if !t.devices().is_empty() {
                    return Err(format!(
                        "{}: dc_cycle.trials: '{}' uses walking devices (crutches): no crutch contact model yet",
                        s.path.display(),
                        t.name
                    ));
                }
                trials.push(t);
            }
        }
        if let Some(n) = spec.trials.iter().find(|n| !trials.iter().any(|t| &t.name == *n)) {
            return Err(format!("{}: dc_cycle.trials: '{n}' is not a walking trial of the session", s.path.display()));
        }
        let mut out = vec![];
        for t in trials {
            let (mut p, track) = super::contact_calibration::contact_trial_plan(s, t)?;
            p.deps.push(node("contact_calibration", &calibrated_on));
            p.config = section(&Config {
                dc_cycle: spec.clone(),
                calibrated_on: calibrated_on.clone(),
                track,
            });
            out.push(p);
        }
        Ok(out)
    }

    fn run(&self, inp: &Inputs) -> Result<Outputs, StageError> {
        let c: Config = inp.config_as()?;
        let trial = inp.unit();
        let (model, cycle, reference) = super::track::load_reference(&c.track, inp)?;
        let (setup, params) = calibrated_setup(inp, &c)?;
        // the calibrated trial starts from the calibration's motion (same window, consistent
        // with the calibrated model at ±100 % residuals); others from their data
        let warm_start = if trial == c.calibrated_on {
            let t = inp.table(&node("contact_calibration", &c.calibrated_on), "solution")?;
            let dofs: Vec<String> = model.dof_names().iter().map(|s| s.to_string()).collect();
            let bodies: Vec<String> = reference.grf.iter().map(|g| g.body.clone()).collect();
            Some(std::sync::Arc::new(
                gait::solution_from_table(&t, &dofs, &bodies)
                    .map_err(|e| StageError::Internal(format!("contact_calibration/{trial}: {e}")))?,
            ))
        } else {
            None
        };
        let cfg = gait::DcCycleConfig {
            track: gait::TrackConfig {
                intervals: c.dc_cycle.intervals,
                max_iter: c.dc_cycle.max_iterations,
                print_level: c.dc_cycle.solver_print_level,
                warm_start,
                ..gait::TrackConfig::default()
            },
            reductions_percent: c.dc_cycle.reductions_percent.clone(),
            force_tol_n: c.dc_cycle.force_tol_n,
            moment_tol_nm: c.dc_cycle.moment_tol_nm,
            tracked: gait::DcTracked::parse(&c.dc_cycle.tracked).map_err(|e| StageError::input(e.to_string()))?,
        };
        let r = gait::dc_cycle(&model, &reference, &setup, &params, &cfg).map_err(|e| match e {
            gait::GaitError::NotConverged(m) => {
                StageError::Failed(format!("trial {trial}: not converged: {m}; nothing cached"))
            }
            e => StageError::input(format!("trial {trial}: {e}")),
        })?;
        let internal = |e: String| StageError::Internal(e);
        let last = r.steps.last().expect("at least one solve");
        let mut summary = gait::summary_json(&r.solution);
        summary["cycle"] = serde_json::json!({ "side": cycle.side, "start_s": cycle.start_s, "end_s": cycle.end_s });
        summary["grf_bodies"] = serde_json::json!(r.solution.grf_bodies);
        summary["n_dof"] = serde_json::json!(model.ndof());
        summary["tracked"] = serde_json::json!(cfg.tracked.name());
        summary["calibrated_on"] = serde_json::json!(c.calibrated_on);
        summary["contact_rmse_grf_n_mean"] = serde_json::json!(last.cm_rmse_grf_n_mean);
        summary["contact_rmse_grm_nm_mean"] = serde_json::json!(last.cm_rmse_grm_nm_mean);
        summary["solves"] = serde_json::json!(r.steps.len());
        summary["iterations_total"] = serde_json::json!(r.steps.iter().map(|s| s.iterations).sum::<usize>());
        summary["steps"] = steps_json(&r);
        let unmeasured = |u: &[gait::UnmeasuredContact]| {
            serde_json::json!(u
                .iter()
                .map(|c| serde_json::json!({ "body": c.body, "max_force_n": c.max_force_n, "at_s": c.at_s }))
                .collect::<Vec<_>>())
        };
        summary["warm_start"] = serde_json::json!(if trial == c.calibrated_on { "contact_calibration" } else { "data" });
        summary["unmeasured_contact_at_guess"] = unmeasured(&r.unmeasured_at_guess);
        summary["unmeasured_contact_at_solution"] = unmeasured(&r.unmeasured_at_solution);
        let mut out = Outputs::new();
        out.table("solution", gait::solution_table(&r.solution).map_err(|e| internal(e.to_string()))?);
        let sol = &r.solution;
        out.table(
            "contact_grf",
            super::contact_calibration::contact_grf_table(&sol.time, &sol.grf_bodies, &r.cm_grf, &sol.grf_exp),
        );
        out.file("steps.md", steps_md(trial, &cycle, &c, &r).into_bytes());
        out.json("summary", summary);
        out.note(format!(
            "trial {trial}: {} solves ({}), {} iterations, {:.1} s; q RMSE {:.2} deg / {:.2} cm; contact-model GRF RMSE vs plates {:.1} N, {:.1} N m",
            r.steps.len(),
            c.dc_cycle.reductions_percent.iter().map(|v| format!("{v} %")).collect::<Vec<_>>().join(" → "),
            r.steps.iter().map(|s| s.iterations).sum::<usize>(),
            r.steps.iter().map(|s| s.total_s).sum::<f64>(),
            r.solution.rmse_deg_mean,
            r.solution.rmse_cm_mean,
            last.cm_rmse_grf_n_mean,
            last.cm_rmse_grm_nm_mean
        ));
        Ok(out)
    }
}

/// The contact model the calibration solved with and its group parameters (`parameters.json`:
/// layout, application, ground (belt) velocity, friction latching velocity, onset width, one
/// entry per group), with the scaled model's foot factors.
fn calibrated_setup(inp: &Inputs, c: &Config) -> Result<(gait::calibrate::ContactSetup, Vec<UnitParams<f64>>), StageError> {
    let p = inp.json(&node("contact_calibration", &c.calibrated_on), "parameters")?;
    let bad = |what: &str| StageError::Internal(format!("contact_calibration/{}: parameters.json: {what}", c.calibrated_on));
    let layout = p["layout"].as_str().ok_or_else(|| bad("no layout"))?;
    let mut setup = gait::calibrate::ContactSetup::builtin(layout).map_err(|e| StageError::input(e.to_string()))?;
    setup.foot_model.application =
        super::contact_calibration::parse_application(p["application"].as_str().unwrap_or_default()).map_err(|e| bad(&e))?;
    let num3 = |k: &str| -> Result<[f64; 3], StageError> {
        serde_json::from_value(p[k].clone()).map_err(|e| bad(&format!("{k}: {e}")))
    };
    setup.foot_model.ground_velocity_m_per_s = num3("ground_velocity_m_per_s")?;
    let num = |k: &str| p[k].as_f64().ok_or_else(|| bad(k));
    setup.foot_model.friction.latching_velocity_m_per_s = num("friction_latching_velocity_m_per_s")?;
    setup.foot_model.smoothing.onset_width_m = num("onset_width_m")?;
    if c.track.model.scaled {
        setup.scales = super::contact_calibration::foot_scales(inp)?;
    }
    let groups = p["groups"].as_array().ok_or_else(|| bad("no groups"))?;
    let num = |g: &serde_json::Value, k: &str| g[k].as_f64().ok_or_else(|| bad(k));
    let params = groups
        .iter()
        .map(|g| {
            Ok(UnitParams {
                stiffness_n_per_m: num(g, "stiffness_n_per_m")?,
                damping_s_per_m: num(g, "damping_s_per_m")?,
                friction_coefficient: num(g, "friction")?,
                resting_length_m: num(g, "resting_length_m")?,
            })
        })
        .collect::<Result<Vec<_>, StageError>>()?;
    Ok((setup, params))
}

fn steps_json(r: &gait::DcCycleResult) -> serde_json::Value {
    serde_json::json!(r
        .steps
        .iter()
        .map(|s| serde_json::json!({
            "reduction_percent": s.reduction_percent, "iterations": s.iterations, "solve_s": s.solve_s,
            "total_s": s.total_s, "status": s.status, "residual_rms": s.residual_rms,
            "rmse_deg_mean": s.rmse_deg_mean, "rmse_cm_mean": s.rmse_cm_mean,
            "rmse_grf_n_mean": s.rmse_grf_n_mean, "rmse_grm_nm_mean": s.rmse_grm_nm_mean,
            "contact_rmse_grf_n_mean": s.cm_rmse_grf_n_mean, "contact_rmse_grm_nm_mean": s.cm_rmse_grm_nm_mean,
        }))
        .collect::<Vec<_>>())
}

fn steps_md(trial: &str, cycle: &gaitlab_mocap::events::Cycle, c: &Config, r: &gait::DcCycleResult) -> String {
    let mut s = format!(
        "# DC cycle with the calibrated contact model, trial {trial} ({} {:.3}–{:.3} s)\n\nParameters calibrated on trial {}; tracked: {}; consistency ±{} N / ±{} N m.\n\n| reduction | iterations | time (s) | residual RMS F (N) | residual RMS M (N m) | q RMSE (deg / cm) | GRF controls RMSE (N / N m) | contact model vs plates (N / N m) |\n|---|---|---|---|---|---|---|---|\n",
        cycle.side,
        cycle.start_s,
        cycle.end_s,
        c.calibrated_on,
        c.dc_cycle.tracked,
        c.dc_cycle.force_tol_n,
        c.dc_cycle.moment_tol_nm
    );
    for st in &r.steps {
        let rms3 = |v: &[f64]| (v.iter().map(|x| x * x).sum::<f64>() / 3.0).sqrt();
        s += &format!(
            "| {} % | {} | {:.1} | {:.1} | {:.1} | {:.2} / {:.2} | {:.1} / {:.1} | {:.1} / {:.1} |\n",
            st.reduction_percent,
            st.iterations,
            st.total_s,
            rms3(&st.residual_rms[..3]),
            rms3(&st.residual_rms[3..]),
            st.rmse_deg_mean,
            st.rmse_cm_mean,
            st.rmse_grf_n_mean,
            st.rmse_grm_nm_mean,
            st.cm_rmse_grf_n_mean,
            st.cm_rmse_grm_nm_mean
        );
    }
    s
}
