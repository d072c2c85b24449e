//! `report`: one self-contained HTML report per session (plus CSV of the same numbers),
//! comparing conditions against the reference condition.

use gaitlab_report as report;

use super::{node, section};
use crate::engine::{Inputs, NodePlan, Outputs, StageDef, StageError};
use crate::session::{Session, TrialKind};

pub struct Report;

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
    fn plan(&self, s: &Session) -> Result<Vec<NodePlan>, String> {
        let deps: Vec<_> = s
            .file
            .trials
            .iter()
            .filter(|t| t.kind == TrialKind::Walk)
            .map(|t| node("parameters", &t.name))
            .collect();
        if deps.is_empty() {
            return Ok(vec![]);
        }
        Ok(vec![NodePlan {
            unit: UNIT.into(),
            files: vec![],
            deps,
            config: serde_json::json!({
                "report": section(&s.file.report),
                "subject": section(&s.file.subject),
                "session": s.file.session.name,
            }),
        }])
    }

    fn run(&self, s: &Session, inp: &Inputs) -> Result<Outputs, StageError> {
        let mut params = Vec::new();
        for d in &inp.plan.deps {
            let v = inp.json(d, "parameters")?;
            let p: report::TrialParameters =
                serde_json::from_value(v).map_err(|e| StageError::Internal(format!("{d}: {e}")))?;
            params.push(p);
        }
        let sub = &s.file.subject;
        let meta = report::ReportMeta {
            subject_id: sub.id.clone(),
            session: s.file.session.name.clone(),
            date: String::new(),
            mass_kg: sub.mass_kg,
            height_m: sub.height_m,
            notes: vec![
                format!("Session file: {}", s.path.display()),
                match &s.file.sync.force_filter {
                    Some(f) => format!(
                        "Forces: zero-phase Butterworth low-pass, order {}, {} Hz",
                        f.order, f.cutoff_hz
                    ),
                    None => "Forces: unfiltered".into(),
                },
                format!(
                    "Events: [events] plate threshold {} N, marker rise {} m",
                    s.file.events.plate_threshold_n, s.file.events.marker_rise_m
                ),
            ],
        };
        let html = report::render_html(&meta, &params, &s.file.report);
        let changes = report::changes(&params, &s.file.report.reference_condition);
        let mut out = Outputs::new();
        out.file("report.html", html.into_bytes());
        out.file("parameters.csv", report::parameters_csv(&params).into_bytes());
        out.file("changes.csv", report::changes_csv(&changes).into_bytes());
        Ok(out)
    }
}
