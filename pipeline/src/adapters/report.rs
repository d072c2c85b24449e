//! `report`: one self-contained HTML report per session (plus CSV of the same numbers),
//! comparing conditions against the reference condition.

use gaitlab_report as report;

use serde::{Deserialize, Serialize};

use super::{node, section};
use crate::engine::{Inputs, NodePlan, Outputs, StageDef, StageError};
use crate::session::{FilterConfig, Session, Subject, TrialKind};

pub struct Report;

/// What the report reads and prints: its settings, the subject, the session's name and file
/// name, and the processing settings it states (force filter, event thresholds).
#[derive(Serialize, Deserialize)]
struct Config {
    report: report::ReportConfig,
    subject: Subject,
    session: String,
    /// The session file's name (not its folder: moving a session does not change its report).
    session_file: String,
    force_filter: Option<FilterConfig>,
    plate_threshold_n: f64,
    marker_rise_m: f64,
}

pub const UNIT: &str = "session";

impl StageDef<Session> for Report {
    fn name(&self) -> &'static str {
        "report"
    }
    fn version(&self) -> u32 {
        1
    }
    fn about(&self) -> &'static str {
        "clinical HTML report (SVG plots, print stylesheet) and CSV for the session"
    }
    fn code(&self) -> std::collections::BTreeMap<String, String> {
        super::code!()
    }
    fn plan(&self, s: &Session) -> Result<Vec<NodePlan>, String> {
        let mut deps: Vec<_> = s
            .file
            .trials
            .iter()
            .filter(|t| t.kind == TrialKind::Walk)
            .map(|t| node("parameters", &t.name))
            .collect();
        if deps.is_empty() {
            return Ok(vec![]);
        }
        // the contact model against the plates: the DC cycles, else the calibration
        let dc: Vec<_> = super::dc_cycle::DcCycle
            .plan(s)?
            .into_iter()
            .map(|p| node("dc_cycle", &p.unit))
            .collect();
        if dc.is_empty() {
            deps.extend(
                super::contact_calibration::ContactCalibration
                    .plan(s)?
                    .into_iter()
                    .map(|p| node("contact_calibration", &p.unit)),
            );
        } else {
            deps.extend(dc);
        }
        Ok(vec![NodePlan {
            unit: UNIT.into(),
            files: vec![],
            deps,
            config: section(&Config {
                report: s.file.report.clone(),
                subject: s.file.subject.clone(),
                session: s.file.session.name.clone(),
                session_file: s
                    .path
                    .file_name()
                    .map(|f| f.to_string_lossy().to_string())
                    .unwrap_or_default(),
                force_filter: s.file.sync.force_filter,
                plate_threshold_n: s.file.events.plate_threshold_n,
                marker_rise_m: s.file.events.marker_rise_m,
            }),
        }])
    }

    fn run(&self, inp: &Inputs) -> Result<Outputs, StageError> {
        let c: Config = inp.config_as()?;
        let mut params = Vec::new();
        let mut contact = Vec::new();
        for d in &inp.plan.deps {
            if d.stage != "parameters" {
                contact.push(contact_comparison(inp, d)?);
                continue;
            }
            let v = inp.json(d, "parameters")?;
            let p: report::TrialParameters =
                serde_json::from_value(v).map_err(|e| StageError::Internal(format!("{d}: {e}")))?;
            params.push(p);
        }
        let sub = &c.subject;
        let meta = report::ReportMeta {
            subject_id: sub.id.clone(),
            session: c.session.clone(),
            date: String::new(),
            mass_kg: sub.mass_kg,
            height_m: sub.height_m,
            notes: vec![
                format!("Session file: {}", c.session_file),
                match &c.force_filter {
                    Some(f) => format!(
                        "Forces: zero-phase Butterworth low-pass, order {}, {} Hz",
                        f.order, f.cutoff_hz
                    ),
                    None => "Forces: unfiltered".into(),
                },
                format!(
                    "Events: [events] plate threshold {} N, marker rise {} m",
                    c.plate_threshold_n, c.marker_rise_m
                ),
            ],
            contact,
        };
        let html = report::render_html(&meta, &params, &c.report);
        let changes = report::changes(&params, &c.report.reference_condition);
        let mut out = Outputs::new();
        out.file("report.html", html.into_bytes());
        out.file("parameters.csv", report::parameters_csv(&params).into_bytes());
        out.file("changes.csv", report::changes_csv(&changes).into_bytes());
        Ok(out)
    }
}

/// The contact model against the plates from a `dc_cycle` or `contact_calibration` node: its
/// `contact_grf` table (per foot `<body>_cm_f*` and `<body>_exp_f*`) and its figures.
fn contact_comparison(inp: &Inputs, d: &crate::engine::NodeId) -> Result<report::ContactComparison, StageError> {
    let t = inp.table(d, "contact_grf")?;
    let bad = |e: String| StageError::Internal(format!("{d}: contact_grf: {e}"));
    let time = t.require("time_s").map_err(|e| bad(e.to_string()))?.to_vec();
    let (t0, t1) = (time[0], time[time.len() - 1]);
    let percent = time.iter().map(|v| 100.0 * (v - t0) / (t1 - t0).max(1e-12)).collect();
    let mut feet = vec![];
    for n in t.names() {
        let Some(body) = n.strip_suffix("_cm_fx") else { continue };
        let col = |k: &str| -> Result<Vec<f64>, StageError> {
            Ok(t.require(&format!("{body}_{k}"))
                .map_err(|e| bad(e.to_string()))?
                .to_vec())
        };
        feet.push(report::ContactFoot {
            body: body.to_string(),
            model_n: [col("cm_fx")?, col("cm_fy")?, col("cm_fz")?],
            measured_n: [col("exp_fx")?, col("exp_fy")?, col("exp_fz")?],
        });
    }
    let (source, f, m) = if d.stage == "dc_cycle" {
        let s = inp.json(d, "summary")?;
        (
            "DC cycle",
            s["contact_rmse_grf_n_mean"].as_f64(),
            s["contact_rmse_grm_nm_mean"].as_f64(),
        )
    } else {
        let s = inp.json(d, "steps")?;
        let last = s.as_array().and_then(|a| a.last()).cloned().unwrap_or_default();
        (
            "calibration",
            last["contact_rmse_grf_n_mean"].as_f64(),
            last["contact_rmse_grm_nm_mean"].as_f64(),
        )
    };
    Ok(report::ContactComparison {
        trial: d.unit.clone(),
        source: source.into(),
        percent,
        feet,
        rmse_force_n: f.unwrap_or(f64::NAN),
        rmse_moment_nm: m.unwrap_or(f64::NAN),
    })
}
