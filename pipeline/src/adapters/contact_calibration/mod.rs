//! `contact_calibration` (METHODS P4.2, issue 15): the foot-ground contact model's parameters
//! (K, c, µ per unit group, left and right shared) calibrated on one walking trial's measured
//! cycle, the one `track` tracks (same IK coordinates, plate wrenches and window: every load
//! measured). The problem is D2 plus the parameters as static NLP parameters and the
//! GRF-consistency path constraint in stance, in the staged schedule K → +c → +µ (each step
//! warm-started from the last, then re-solved at the `retighten_n` tolerances):
//! `gaitlab_gait::calibrate`. A step that does not converge fails the node; nothing is cached.
//!
//! Outputs: `parameters.json` (every parameter with its bounds and whether it sits on one, and
//! per group), `steps.md` / `steps.json` (per step: iterations, time, residual RMS, RMSE of q,
//! of the GRF controls and of the contact model against the plates), `solution.parquet` (the
//! last step's motion) and `contact_grf.parquet` (contact-model against measured wrenches).

use std::collections::BTreeMap;

use gaitlab_contact::spring_damper::Application;
use gaitlab_gait as gait;
use gaitlab_gait::calibrate::{self as cal, CalibrationResult};
use gaitlab_table::Table;
use serde::{Deserialize, Serialize};

use super::{node, section};
use crate::engine::{Inputs, NodePlan, Outputs, Settings, StageDef, StageError, Validate};
use crate::session::{Session, TrialKind};

pub struct ContactCalibration;

/// Bounds of a free resting length (m): 8 cm above the floor to 3 cm below it.
const RESTING_LENGTH_RANGE_M: (f64, f64) = (-0.08, 0.03);

/// The `[contact]` table.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ContactSpec {
    /// Calibrate the foot contact model (needs `[ik]` and `[id]`: the tracked cycle's data).
    pub enabled: bool,
    /// The walking trial to calibrate on (empty: the first walking trial without crutches).
    pub trial: String,
    /// Unit layout: `foot16_6groups` (the thesis' baseline) or `foot10_4groups`.
    pub layout: String,
    /// Where the foot wrench goes: `hindfoot` (the thesis: every unit on the calcaneus) or
    /// `per_body` (forefoot units on the toes).
    pub application: String,
    /// Mesh intervals over the window.
    pub intervals: usize,
    /// GRF-consistency tolerance of the schedule's steps: forces (N), moments (N m).
    pub force_tol_n: f64,
    pub moment_tol_nm: f64,
    /// Re-solves of the last step at these force tolerances (N; moments a tenth, N m).
    pub retighten_n: Vec<f64>,
    /// Residuals kept within this fraction of their experimental RMS (P4.2: 1 = ±100 %).
    pub residual_fraction: f64,
    /// Interior-point iterations per step.
    pub max_iterations: usize,
    /// Start every group's stiffness at the load-matched value (mean measured vertical force
    /// over mean summed penetration at the reference poses, clamped to the bounds) instead of
    /// the layout's initial guess.
    pub stiffness_from_load: bool,
    /// Prepend a feasibility step (K free, the first step's tolerances × this factor); 0: none.
    pub feasibility_factor: f64,
    /// ripopt's print level (0: quiet; 5: one line per iteration on stderr).
    pub solver_print_level: u8,
    /// The walk is on a treadmill: the ground under the feet moves at the belt's velocity,
    /// estimated from the reference (median horizontal velocity of a loaded foot's lowest unit
    /// where the foot carries at least half its mean stance load); friction and the penetration
    /// rate act on the units' velocity relative to it.
    pub treadmill: bool,
    /// Free the resting length y0 of every group in every step (bounds −8 … +3 cm), started at
    /// the one value that best matches the measured vertical loads at the reference poses: it
    /// absorbs the offset between the model's sole and the floor of the data.
    pub free_resting_length: bool,
    /// The consistency constraint holds only where the foot's measured vertical force is at
    /// least this (N); 0: the whole stance (`[ik]`/`[track]` stance threshold).
    pub consistency_load_n: f64,
    /// Every group's starting stiffness (N/m); 0: the layout's initial guess (or the
    /// load-matched value with `stiffness_from_load`). With a free y0 a soft start (1e4 N/m)
    /// keeps the consistency constraint from turning a millimetre of foot height into
    /// hundreds of newtons.
    pub start_stiffness_n_per_m: f64,
    /// Friction latching velocity (m/s): the slip at which friction reaches tanh(1) ≈ 76 % of
    /// µN.
    pub friction_latching_velocity_m_per_s: f64,
    /// Softplus width of a unit's force onset (m; `UnitSmoothing::onset_width_m`): 1e-5 is
    /// nearly a kink; 5e-4 (at most K · 0.35 mm of force at the onset) is what let subject01's
    /// steps converge.
    pub onset_width_m: f64,
    /// Track the plate moments too in the steps that free c (K+c onwards), not only the forces
    /// (the thesis' HAT/Full choice): with forces only the GRF controls' moments follow the
    /// contact model (subject01: 12.2 instead of 6.4 N m RMSE at 10 N).
    pub track_moments: bool,
}

impl Default for ContactSpec {
    fn default() -> Self {
        ContactSpec {
            enabled: false,
            trial: String::new(),
            layout: "foot16_6groups".into(),
            application: "hindfoot".into(),
            intervals: 30,
            force_tol_n: 30.0,
            moment_tol_nm: 30.0,
            retighten_n: vec![],
            residual_fraction: 1.0,
            max_iterations: 1000,
            stiffness_from_load: false,
            feasibility_factor: 0.0,
            solver_print_level: 0,
            treadmill: false,
            free_resting_length: false,
            consistency_load_n: 0.0,
            start_stiffness_n_per_m: 0.0,
            friction_latching_velocity_m_per_s: gaitlab_contact::friction::LATCHING_VELOCITY_M_PER_S,
            onset_width_m: gaitlab_contact::spring_damper::UnitSmoothing::default().onset_width_m,
            track_moments: false,
        }
    }
}

impl ContactSpec {
    fn application(&self) -> Result<Application, String> {
        parse_application(&self.application)
    }
}

impl Validate for ContactSpec {
    fn validate(&self) -> Result<(), String> {
        cal::ContactSetup::builtin(&self.layout).map_err(|e| format!("layout: {e}"))?;
        self.application()?;
        for (k, v) in [
            ("force_tol_n", self.force_tol_n),
            ("moment_tol_nm", self.moment_tol_nm),
            ("residual_fraction", self.residual_fraction),
        ] {
            if !(v > 0.0 && v.is_finite()) {
                return Err(format!("{k}: {v} is not a positive number"));
            }
        }
        if let Some(v) = self.retighten_n.iter().find(|v| !(**v > 0.0 && v.is_finite())) {
            return Err(format!("retighten_n: {v} is not a positive tolerance"));
        }
        if !(self.feasibility_factor >= 0.0 && self.feasibility_factor.is_finite()) {
            return Err(format!("feasibility_factor: {} is not a number ≥ 0", self.feasibility_factor));
        }
        for (k, v) in [
            ("consistency_load_n", self.consistency_load_n),
            ("start_stiffness_n_per_m", self.start_stiffness_n_per_m),
        ] {
            if !(v >= 0.0 && v.is_finite()) {
                return Err(format!("{k}: {v} is not a number ≥ 0"));
            }
        }
        for (k, v) in [
            ("friction_latching_velocity_m_per_s", self.friction_latching_velocity_m_per_s),
            ("onset_width_m", self.onset_width_m),
        ] {
            if !(v > 0.0 && v.is_finite()) {
                return Err(format!("{k}: {v} is not a positive number"));
            }
        }
        if self.intervals < 4 {
            return Err(format!("intervals: {} (need at least 4)", self.intervals));
        }
        Ok(())
    }
}

/// `hindfoot` or `per_body` (the `[contact] application` names, as `parameters.json` keeps them).
pub(crate) fn parse_application(name: &str) -> Result<Application, String> {
    match name {
        "hindfoot" => Ok(Application::Hindfoot),
        "per_body" => Ok(Application::PerBody),
        o => Err(format!("application: '{o}' is not hindfoot or per_body")),
    }
}

/// What a `contact_calibration` node reads: its table and the plan `track` has for the trial
/// (the cycle's inputs), plus the scale factors' source when the model is scaled.
#[derive(Serialize, Deserialize)]
struct Config {
    contact: ContactSpec,
    track: super::track::Config,
}

/// The trial `[contact]` calibrates on.
pub(crate) fn chosen_trial<'a>(s: &'a Session, spec: &ContactSpec) -> Result<&'a crate::session::Trial, String> {
    if spec.trial.is_empty() {
        return s
            .file
            .trials
            .iter()
            .find(|t| t.kind == TrialKind::Walk && t.devices().is_empty())
            .ok_or_else(|| {
                format!(
                    "{}: contact.trial: no walking trial without devices to calibrate on (name one)",
                    s.path.display()
                )
            });
    }
    match s.trial(&spec.trial) {
        Some(t) if t.kind == TrialKind::Walk => Ok(t),
        _ => Err(format!(
            "{}: contact.trial: '{}' is not a walking trial of the session",
            s.path.display(),
            spec.trial
        )),
    }
}

impl StageDef<Session> for ContactCalibration {
    fn name(&self) -> &'static str {
        "contact_calibration"
    }
    fn about(&self) -> &'static str {
        "foot contact model parameters calibrated on a measured cycle (D2 + static parameters, staged)"
    }
    fn code(&self) -> BTreeMap<String, String> {
        super::code!()
    }
    fn settings(&self) -> Option<Settings> {
        Some(Settings::of::<ContactSpec>("contact"))
    }
    fn plan(&self, s: &Session) -> Result<Vec<NodePlan>, String> {
        let spec: ContactSpec = s.table("contact")?;
        if !(spec.enabled && s.file.ik.enabled && s.file.id.enabled) {
            return Ok(vec![]);
        }
        let t = chosen_trial(s, &spec)?;
        let (mut p, track) = contact_trial_plan(s, t)?;
        p.config = section(&Config { contact: spec, track });
        Ok(vec![p])
    }

    fn run(&self, inp: &Inputs) -> Result<Outputs, StageError> {
        let c: Config = inp.config_as()?;
        let trial = inp.unit();
        let (model, cycle, reference) = super::track::load_reference(&c.track, inp)?;
        let mut setup = cal::ContactSetup::builtin(&c.contact.layout).map_err(|e| StageError::input(e.to_string()))?;
        setup.foot_model.application = c.contact.application().map_err(StageError::input)?;
        setup.foot_model.friction.latching_velocity_m_per_s = c.contact.friction_latching_velocity_m_per_s;
        setup.foot_model.smoothing.onset_width_m = c.contact.onset_width_m;
        if c.contact.start_stiffness_n_per_m > 0.0 {
            for g in &mut setup.layout.groups {
                let k = &mut g.stiffness_n_per_m;
                k.initial = c.contact.start_stiffness_n_per_m.clamp(k.lower, k.upper);
            }
        }
        if c.track.model.scaled {
            setup.scales = foot_scales(inp)?;
        }
        let in_trial = |e: gait::GaitError| StageError::input(format!("trial {trial}: {e}"));
        let mut diag =
            cal::stance_diagnostics(&model, &reference, &setup, &setup.initial_group_params()).map_err(in_trial)?;
        if c.contact.treadmill {
            let load = 0.5 * diag.iter().map(|d| d.mean_measured_fy_n).fold(f64::INFINITY, f64::min);
            setup.foot_model.ground_velocity_m_per_s =
                cal::stance_ground_velocity(&model, &reference, &setup, load).map_err(in_trial)?;
        }
        if c.contact.free_resting_length {
            let load = 0.5 * diag.iter().map(|d| d.mean_measured_fy_n).fold(f64::INFINITY, f64::min);
            let y0 = cal::resting_length_for_load(
                &model,
                &reference,
                &setup,
                &setup.initial_group_params(),
                load,
                RESTING_LENGTH_RANGE_M,
            )
            .map_err(in_trial)?;
            for g in &mut setup.layout.groups {
                g.resting_length_m = gaitlab_contact::layout::ParamRange {
                    initial: y0,
                    lower: RESTING_LENGTH_RANGE_M.0,
                    upper: RESTING_LENGTH_RANGE_M.1,
                };
            }
            // the diagnostics at the start that is solved from
            diag = cal::stance_diagnostics(&model, &reference, &setup, &setup.initial_group_params())
                .map_err(in_trial)?;
        }
        let diag_line = diagnostics_line(&diag);
        let start = c.contact.stiffness_from_load.then(|| {
            let (p, n): (f64, f64) = diag
                .iter()
                .filter(|d| d.stiffness_for_mean_load_n_per_m.is_finite())
                .fold((0.0, 0.0), |(p, n), d| (p + d.stiffness_for_mean_load_n_per_m, n + 1.0));
            let k = p / n.max(1.0);
            let mut g = setup.initial_group_params();
            for (gp, grp) in g.iter_mut().zip(&setup.layout.groups) {
                if k.is_finite() && k > 0.0 {
                    gp.stiffness_n_per_m = k.clamp(grp.stiffness_n_per_m.lower, grp.stiffness_n_per_m.upper);
                }
            }
            g
        });
        let mut steps =
            cal::thesis_schedule(c.contact.force_tol_n, Some(c.contact.moment_tol_nm), &c.contact.retighten_n);
        if c.contact.feasibility_factor > 0.0 {
            let mut f = steps[0].clone();
            f.name = format!("K@x{}", c.contact.feasibility_factor);
            f.force_tol_n *= c.contact.feasibility_factor;
            f.moment_tol_nm = f.moment_tol_nm.map(|m| m * c.contact.feasibility_factor);
            steps.insert(0, f);
        }
        for st in &mut steps {
            if c.contact.free_resting_length {
                st.free.push(cal::ParamKind::RestingLength);
            }
            if c.contact.track_moments && st.free.contains(&cal::ParamKind::Damping) {
                st.tracked = cal::GrfTracked::All;
            }
        }
        let cfg = cal::CalibrationConfig {
            track: gait::TrackConfig {
                intervals: c.contact.intervals,
                reduction: gait::Reduction::Fraction(c.contact.residual_fraction),
                max_iter: c.contact.max_iterations,
                print_level: c.contact.solver_print_level,
                ..gait::TrackConfig::default()
            },
            steps,
            start,
            consistency_load_n: c.contact.consistency_load_n,
        };
        let r = cal::calibrate(&model, &reference, &setup, &cfg).map_err(|e| match e {
            gait::GaitError::NotConverged(m) => StageError::Failed(format!(
                "trial {trial}: not converged: {m}; nothing cached; reference poses: {diag_line}"
            )),
            e => StageError::input(format!("trial {trial}: {e}")),
        })?;
        let internal = |e: String| StageError::Internal(e);
        let mut out = Outputs::new();
        out.json("parameters", parameters_json(&c.contact, &setup, &r));
        out.json("steps", steps_json(&r));
        out.json("diagnostics", diagnostics_json(&diag));
        out.file("steps.md", steps_md(trial, &cycle, &r).into_bytes());
        out.table("solution", gait::solution_table(&r.solution).map_err(|e| internal(e.to_string()))?);
        let sol = &r.solution;
        let last_cm = &r.steps.last().expect("a schedule has steps").cm_grf;
        out.table("contact_grf", contact_grf_table(&sol.time, &sol.grf_bodies, last_cm, &sol.grf_exp));
        let last = r.steps.last().expect("a schedule has steps");
        out.note(format!(
            "trial {trial}: {} steps, {} iterations, {:.1} s; contact-model GRF RMSE {:.1} N, {:.1} N m",
            r.steps.len(),
            r.steps.iter().map(|s| s.iterations).sum::<usize>(),
            r.steps.iter().map(|s| s.total_s).sum::<f64>(),
            last.cm_rmse_grf_n_mean,
            last.cm_rmse_grm_nm_mean
        ));
        Ok(out)
    }
}

/// The plan `track` has for trial `t` (the cycle's inputs) and its config, plus the scale
/// node when the model is scaled (the foot scale factors of the contact layout, also when the
/// model comes from `register`). Shared with `dc_cycle`.
pub(crate) fn contact_trial_plan(
    s: &Session,
    t: &crate::session::Trial,
) -> Result<(NodePlan, super::track::Config), String> {
    let mut p = super::track::trial_plan(s, t, false);
    let track: super::track::Config =
        serde_json::from_value(p.config.clone()).map_err(|e| format!("track plan: {e}"))?;
    let scale = node("scale", super::scale::UNIT);
    if track.model.scaled && !p.deps.contains(&scale) {
        p.deps.push(scale);
    }
    Ok((p, track))
}

/// The scaled model's foot factors (`scale`'s summary): calcaneus and toes of the right foot
/// (left and right share the layout, mirrored).
pub(crate) fn foot_scales(inp: &Inputs) -> Result<gaitlab_contact::layout::FootScales, StageError> {
    let sum = inp.json(&node("scale", super::scale::UNIT), "summary")?;
    let f = |b: &str| -> Result<[f64; 3], StageError> {
        serde_json::from_value(sum["factors"][b].clone())
            .map_err(|e| StageError::Internal(format!("scale summary: factors of {b}: {e}")))
    };
    Ok(gaitlab_contact::layout::FootScales {
        hindfoot: f("calcn_r")?,
        forefoot: f("toes_r")?,
    })
}

/// The stance diagnostics at the reference poses, one line (for notes and errors).
fn diagnostics_line(d: &[cal::FootStanceDiagnostics]) -> String {
    d.iter()
        .map(|f| {
            format!(
                "{}: {} stance samples ({} without a unit below ground), lowest unit {:.1}/{:.1}/{:.1} mm (min/median/max), highest {:.1}/{:.1}/{:.1} mm, mean Σδ {:.2} mm, Fy measured {:.0} N vs start model {:.0} N (RMS error {:.0} N), K for the mean load {:.3e} N/m",
                f.body,
                f.stance_samples,
                f.samples_without_contact,
                1e3 * f.lowest_unit_height_m[0],
                1e3 * f.lowest_unit_height_m[1],
                1e3 * f.lowest_unit_height_m[2],
                1e3 * f.highest_unit_height_m[0],
                1e3 * f.highest_unit_height_m[1],
                1e3 * f.highest_unit_height_m[2],
                1e3 * f.mean_total_penetration_m,
                f.mean_measured_fy_n,
                f.mean_model_fy_n,
                f.rms_fy_error_n,
                f.stiffness_for_mean_load_n_per_m
            )
        })
        .collect::<Vec<_>>()
        .join("; ")
}

/// The stance diagnostics at the reference poses (m, N, N/m).
fn diagnostics_json(d: &[cal::FootStanceDiagnostics]) -> serde_json::Value {
    serde_json::json!(d
        .iter()
        .map(|f| serde_json::json!({
            "body": f.body, "stance_samples": f.stance_samples,
            "samples_without_contact": f.samples_without_contact,
            "lowest_unit_height_m": f.lowest_unit_height_m, "highest_unit_height_m": f.highest_unit_height_m,
            "mean_total_penetration_m": f.mean_total_penetration_m,
            "mean_measured_fy_n": f.mean_measured_fy_n, "mean_model_fy_n": f.mean_model_fy_n,
            "rms_fy_error_n": f.rms_fy_error_n,
            "stiffness_for_mean_load_n_per_m": f.stiffness_for_mean_load_n_per_m,
        }))
        .collect::<Vec<_>>())
}

fn parameters_json(spec: &ContactSpec, setup: &cal::ContactSetup, r: &CalibrationResult) -> serde_json::Value {
    serde_json::json!({
        "layout": spec.layout,
        "application": spec.application,
        "ground_velocity_m_per_s": setup.foot_model.ground_velocity_m_per_s,
        "friction_latching_velocity_m_per_s": setup.foot_model.friction.latching_velocity_m_per_s,
        "onset_width_m": setup.foot_model.smoothing.onset_width_m,
        "parameters": r.params.iter().map(|p| serde_json::json!({
            "name": p.name, "group": p.group, "value": p.value,
            "lower": p.lower, "upper": p.upper, "at_bound": p.at_bound,
        })).collect::<Vec<_>>(),
        "groups": r.group_params.iter().map(|g| serde_json::json!({
            "stiffness_n_per_m": g.stiffness_n_per_m,
            "damping_s_per_m": g.damping_s_per_m,
            "friction": g.friction_coefficient,
            "resting_length_m": g.resting_length_m,
        })).collect::<Vec<_>>(),
        "on_bound": r.params.iter().filter(|p| p.at_bound).map(|p| p.name.clone()).collect::<Vec<_>>(),
    })
}

fn steps_json(r: &CalibrationResult) -> serde_json::Value {
    serde_json::json!(r
        .steps
        .iter()
        .map(|s| serde_json::json!({
            "name": s.name, "iterations": s.iterations, "solve_s": s.solve_s, "total_s": s.total_s,
            "status": s.status, "residual_rms": s.residual_rms,
            "rmse_deg_mean": s.rmse_deg_mean, "rmse_cm_mean": s.rmse_cm_mean,
            "rmse_grf_n_mean": s.rmse_grf_n_mean, "rmse_grm_nm_mean": s.rmse_grm_nm_mean,
            "contact_rmse_grf_n_mean": s.cm_rmse_grf_n_mean, "contact_rmse_grm_nm_mean": s.cm_rmse_grm_nm_mean,
        }))
        .collect::<Vec<_>>())
}

fn steps_md(trial: &str, cycle: &gaitlab_mocap::events::Cycle, r: &CalibrationResult) -> String {
    let mut s = format!(
        "# Contact calibration, trial {trial} ({} {:.3}–{:.3} s)\n\n| step | iterations | time (s) | residual RMS F (N) | q RMSE (deg / cm) | GRF RMSE (N / N m) | contact model vs plates (N / N m) |\n|---|---|---|---|---|---|---|\n",
        cycle.side, cycle.start_s, cycle.end_s
    );
    for st in &r.steps {
        let f = (st.residual_rms[..3].iter().map(|v| v * v).sum::<f64>() / 3.0).sqrt();
        s += &format!(
            "| {} | {} | {:.1} | {:.1} | {:.2} / {:.2} | {:.1} / {:.1} | {:.1} / {:.1} |\n",
            st.name,
            st.iterations,
            st.total_s,
            f,
            st.rmse_deg_mean,
            st.rmse_cm_mean,
            st.rmse_grf_n_mean,
            st.rmse_grm_nm_mean,
            st.cm_rmse_grf_n_mean,
            st.cm_rmse_grm_nm_mean
        );
    }
    s += "\n| parameter | value | lower | upper | on a bound |\n|---|---|---|---|---|\n";
    for p in &r.params {
        s += &format!(
            "| {} | {:.6e} | {:.3e} | {:.3e} | {} |\n",
            p.name,
            p.value,
            p.lower,
            p.upper,
            if p.at_bound { "yes" } else { "" }
        );
    }
    s
}

/// `time_s`, then per foot the contact model's and the measured wrench (`<body>_cm_fx` …,
/// `<body>_exp_fx` …) at the mesh nodes `time_s`; the measured one is zero where no plate
/// measures. Shared with `dc_cycle`.
pub(crate) fn contact_grf_table(time_s: &[f64], bodies: &[String], cm: &[Vec<[f64; 6]>], exp: &[Vec<[f64; 6]>]) -> Table {
    let mut t = Table::new();
    t.push("time_s", time_s.to_vec()).expect("fresh");
    let comp = ["fx", "fy", "fz", "mx", "my", "mz"];
    for (f, body) in bodies.iter().enumerate() {
        for (k, c) in comp.iter().enumerate() {
            t.push(format!("{body}_cm_{c}"), cm[f].iter().map(|w| w[k]).collect())
                .expect("one value per node");
            t.push(format!("{body}_exp_{c}"), exp[f].iter().map(|w| w[k]).collect())
                .expect("one value per node");
        }
    }
    t
}
