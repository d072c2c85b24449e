//! `markers`: the one landmark mapping of a trial (issue 21). Every stage that needs landmarks
//! (heel and toe for events, ASIS/PSIS/heel/toe/knee for the parameters) takes them from this
//! stage's `mapping.json` rather than from marker names of its own: the session's `[markers]`
//! table names a marker-set profile (`auto`: recognised per trial from its labels, so two files
//! with different marker sets in one session each get theirs) and any landmark overrides.
//! Profiles are data (`data/markersets/`); the science is `gaitlab_mocap::markerset`.

use std::path::PathBuf;

use gaitlab_mocap::markerset::{self, MarkerSpec};
use serde::{Deserialize, Serialize};

use super::node;
use crate::engine::{Inputs, NodePlan, Outputs, Settings, StageDef, StageError, Validate};
use crate::session::Session;

pub struct Markers;

/// What `markers` reads: the `[markers]` table and the trial's C3D file (its POINT group says
/// which labels are model outputs rather than markers); the labels come from `ingest`.
#[derive(Serialize, Deserialize)]
struct Config {
    markers: MarkerSpec,
    c3d: Option<PathBuf>,
}

impl Validate for MarkerSpec {
    fn validate(&self) -> Result<(), String> {
        self.check().map_err(|e| e.to_string().trim_start_matches("markers.").to_string())
    }
}

impl StageDef<Session> for Markers {
    fn name(&self) -> &'static str {
        "markers"
    }
    fn about(&self) -> &'static str {
        "landmark -> label mapping per trial (marker-set profile recognised or named in [markers])"
    }
    fn code(&self) -> std::collections::BTreeMap<String, String> {
        super::code!()
    }
    fn settings(&self) -> Option<Settings> {
        Some(Settings::of::<MarkerSpec>("markers"))
    }
    fn plan(&self, s: &Session) -> Result<Vec<NodePlan>, String> {
        let spec: MarkerSpec = s.table("markers")?;
        Ok(s.file
            .trials
            .iter()
            .map(|t| {
                let c3d = t
                    .files
                    .iter()
                    .find(|f| f.extension().is_some_and(|e| e.eq_ignore_ascii_case("c3d")))
                    .cloned();
                NodePlan {
                    unit: t.name.clone(),
                    files: c3d.iter().map(|f| s.resolve(f)).collect(),
                    deps: vec![node("ingest", &t.name)],
                    config: super::section(&Config {
                        markers: spec.clone(),
                        c3d,
                    }),
                }
            })
            .collect())
    }

    fn run(&self, inp: &Inputs) -> Result<Outputs, StageError> {
        let cfg: Config = inp.config_as()?;
        let info = inp.json(&node("ingest", inp.unit()), "info")?;
        let labels: Vec<String> =
            serde_json::from_value(info["markers"].clone()).map_err(|e| StageError::Internal(format!("info.json: {e}")))?;
        let known = match &cfg.c3d {
            Some(f) => {
                let p = inp.file(f)?;
                let c3d = gaitlab_mocap::c3d::C3dFile::open(&p).map_err(StageError::input)?;
                markerset::non_marker_points(&c3d)
            }
            None => vec![],
        };
        let mapping = markerset::resolve_with(&cfg.markers, &labels, &known)
            .map_err(|e| StageError::input(format!("trial {}: {e}", inp.unit())))?;
        let mut out = Outputs::new();
        if mapping.profile.is_none() || !mapping.missing.is_empty() {
            out.note(format!("trial {}: {}", inp.unit(), mapping.explanation));
        }
        out.json(
            "mapping",
            serde_json::to_value(&mapping).map_err(|e| StageError::Internal(e.to_string()))?,
        );
        Ok(out)
    }
}

/// A trial's landmark labels from its `markers` node (landmark -> label as the file writes it).
pub fn landmarks(inp: &Inputs, trial: &str) -> Result<std::collections::BTreeMap<String, String>, StageError> {
    let m = inp.json(&node("markers", trial), "mapping")?;
    serde_json::from_value(m["landmarks"].clone()).map_err(|e| StageError::Internal(format!("mapping.json: {e}")))
}
