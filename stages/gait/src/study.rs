//! P4.1 formulation study: solve A1 … D2 on one cycle and tabulate them in the layout of the
//! thesis' Tables 4.2–4.5 (iterations and time; coordinate RMSEs; GRF/GRM RMSEs; residual RMS
//! before/after and reduction).

use std::path::Path;

use gaitlab_body::Model;
use gaitlab_opensim::load_model;
use serde_json::json;

use crate::command::{summary_json, TrackArgs};
use crate::reference::{load_opensim_reference, LoadOptions, TrackingReference};
use crate::track::{track, Formulation, Reduction, TrackConfig, TrackResult};
use crate::GaitError;

/// The eight P4.1 formulations in table order.
pub const ALL_FORMULATIONS: [&str; 8] = ["A1", "A2", "B1", "B2", "C1", "C2", "D1", "D2"];

/// `all` (the eight, in table order) or a comma-separated list such as `B2,D2`.
pub fn parse_formulations(list: &str) -> Result<Vec<Formulation>, GaitError> {
    if list.trim().eq_ignore_ascii_case("all") {
        return ALL_FORMULATIONS.iter().map(|s| Formulation::parse(s)).collect();
    }
    list.split(',')
        .filter(|s| !s.trim().is_empty())
        .map(|s| Formulation::parse(s.trim()))
        .collect()
}

/// Result of [`formulation_study`]: one [`TrackResult`] per formulation (failed solves included,
/// with their last iterate).
#[derive(Debug, Clone)]
pub struct FormulationStudy {
    /// Free text describing the case (model, window, nodes).
    pub case: String,
    pub results: Vec<TrackResult>,
}

fn fmt_status(r: &TrackResult) -> String {
    if r.converged {
        "converged".into()
    } else {
        r.status.replace('|', "/")
    }
}

impl FormulationStudy {
    /// Markdown tables in the layout of Tables 4.2–4.5.
    pub fn markdown(&self) -> String {
        let mut s = String::new();
        s.push_str(&format!("Case: {}\n\n", self.case));
        s.push_str("**Table 4.2-style — convergence.**\n\n| form. | status | iterations | solve (s) | s/iter | total (s) | NLP variables |\n|---|---|---|---|---|---|---|\n");
        for r in &self.results {
            s.push_str(&format!(
                "| {} | {} | {} | {:.2} | {:.3} | {:.2} | {} |\n",
                r.formulation,
                fmt_status(r),
                r.iterations,
                r.solve_s,
                r.solve_s / r.iterations.max(1) as f64,
                r.total_s,
                r.n_variables
            ));
        }
        s.push_str("\n**Table 4.3-style — kinematic RMSE vs experiment (solution nodes).**\n\n| form. | marker RMSE (cm) | linear-coordinate RMSE (cm) | angular-coordinate RMSE (°) |\n|---|---|---|---|\n");
        for r in &self.results {
            s.push_str(&format!(
                "| {} | {:.3} | {:.3} | {:.3} |\n",
                r.formulation, r.rmse_marker_cm_mean, r.rmse_cm_mean, r.rmse_deg_mean
            ));
        }
        s.push_str("\n**Table 4.4-style — ground-reaction RMSE vs experiment (wrench about the foot-body origin).** A/B apply the measured loads; their GRM column is the change of the moment about the body origin caused by the pose change only.\n\n| form. | GRF RMSE (N) | GRM RMSE (N·m) |\n|---|---|---|\n");
        for r in &self.results {
            s.push_str(&format!(
                "| {} | {:.3} | {:.3} |\n",
                r.formulation, r.rmse_grf_n_mean, r.rmse_grm_nm_mean
            ));
        }
        s.push_str("\n**Table 4.5-style — pelvis residual RMS (first six generalised forces: N·m for rotational, N for translational coordinates): experimental → solution (reduction %).**\n\n| form. |");
        let labels: Vec<String> = match self.results.first() {
            Some(r) => r.dof_names[..6].to_vec(),
            None => (1..=6).map(|j| format!("R{j}")).collect(),
        };
        for l in labels {
            s.push_str(&format!(" {l} |"));
        }
        s.push_str(" mean reduction |\n|---|---|---|---|---|---|---|---|\n");
        for r in &self.results {
            s.push_str(&format!("| {} |", r.formulation));
            for j in 0..6 {
                let (b, a) = (r.residual_rms_before[j], r.residual_rms_after[j]);
                s.push_str(&format!(
                    " {:.2} → {:.3} ({:.1} %) |",
                    b,
                    a,
                    100.0 * (1.0 - a / b.max(1e-12))
                ));
            }
            s.push_str(&format!(" {:.2} % |\n", r.mean_reduction_percent()));
        }
        s
    }

    /// JSON: `{case, rows: [summary_json per formulation]}`.
    pub fn json(&self) -> serde_json::Value {
        json!({ "case": self.case, "rows": self.results.iter().map(summary_json).collect::<Vec<_>>() })
    }

    /// Write `DIR/formulation_study.md` and `DIR/formulation_study.json`.
    pub fn write(&self, dir: &Path) -> Result<(), GaitError> {
        std::fs::create_dir_all(dir).map_err(|e| GaitError::Io(format!("{}: {e}", dir.display())))?;
        std::fs::write(dir.join("formulation_study.md"), self.markdown()).map_err(|e| GaitError::Io(e.to_string()))?;
        std::fs::write(
            dir.join("formulation_study.json"),
            serde_json::to_string_pretty(&self.json()).unwrap(),
        )
        .map_err(|e| GaitError::Io(e.to_string()))?;
        Ok(())
    }
}

/// Solve each of `formulations` (e.g. [`ALL_FORMULATIONS`] parsed) with `base` (its
/// `formulation` field is overridden) on `reference`. A failed solve is kept in the table (check
/// `converged`); only input/problem-construction errors abort. `progress` is called after each
/// solve (e.g. to print a line).
pub fn formulation_study(
    model: &Model,
    reference: &TrackingReference,
    base: &TrackConfig,
    formulations: &[Formulation],
    case: &str,
    mut progress: impl FnMut(&TrackResult),
) -> Result<FormulationStudy, GaitError> {
    let mut results = vec![];
    for &f in formulations {
        let cfg = TrackConfig {
            formulation: f,
            ..base.clone()
        };
        let r = track(model, reference, &cfg)?;
        progress(&r);
        results.push(r);
    }
    Ok(FormulationStudy {
        case: case.to_string(),
        results,
    })
}

/// CLI form (OpenSim inputs as in [`crate::run_track_command`]; `args.formulation` is a
/// comma-separated list or `all`): load, run the study, write `formulation_study.{md,json}`
/// and each formulation's `solution.sto`/`summary.json` under `DIR/<formulation>/`.
pub fn run_formulation_study_command(args: &TrackArgs, max_wall_time_s: f64) -> Result<FormulationStudy, GaitError> {
    let (model, _warn) = load_model(&args.model).map_err(|e| GaitError::Body(e.to_string()))?;
    let reference = load_opensim_reference(
        &model,
        &args.coordinates,
        Some(&args.loads),
        args.grf.as_deref(),
        args.start,
        args.end,
        &LoadOptions::default(),
    )?;
    let list = if args.formulation.trim().is_empty() {
        "all"
    } else {
        &args.formulation
    };
    let forms = parse_formulations(list)?;
    let mut base = TrackConfig {
        reduction: Reduction::parse(&args.residual_reduction)?,
        max_wall_time_s,
        ..TrackConfig::default()
    };
    if let Some(n) = args.nodes {
        base.intervals = n;
    }
    let case = format!(
        "model {}, {:.4}–{:.4} s, {} intervals, {} reduction",
        args.model, args.start, args.end, base.intervals, args.residual_reduction
    );
    let out = args.out.clone();
    let study = formulation_study(&model, &reference, &base, &forms, &case, |r| {
        let _ = crate::command::write_outputs(r, &out.join(&r.formulation));
    })?;
    study.write(&args.out)?;
    Ok(study)
}
