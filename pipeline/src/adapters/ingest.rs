//! `ingest`: capture files (C3D, or TRC + optional MOT) and crutch load-cell CSV to tables in SI
//! units and the lab frame. Outputs `markers`, `analog`, `forceplates` (Parquet), `plates`
//! (geometry), `events` (C3D events) and `info` (JSON), and `loadcell` when the trial has one.

use std::path::{Path, PathBuf};

use gaitlab_mocap as mocap;
use gaitlab_mocap::{Capture, ForcePlate};
use serde::{Deserialize, Serialize};

use crate::engine::{Inputs, NodePlan, Outputs, StageDef, StageError};
use crate::session::Session;

pub struct Ingest;

/// What `ingest` reads: its settings, the trial's capture files and its load-cell file.
#[derive(Serialize, Deserialize)]
struct Config {
    ingest: IngestConfig,
    /// Capture files as the session names them (relative to the session folder).
    files: Vec<PathBuf>,
    loadcell: Option<LoadCell>,
}

#[derive(Serialize, Deserialize)]
struct LoadCell {
    file: PathBuf,
    scale: f64,
    rate_hz: Option<f64>,
}

pub fn plates_json(plates: &[ForcePlate]) -> serde_json::Value {
    serde_json::Value::Array(
        plates
            .iter()
            .map(|p| {
                serde_json::json!({
                    "type": p.plate_type,
                    "corners_m": p.corners_m,
                    "origin_m": p.origin_m,
                    "channels": p.channels,
                    "cal_matrix": p.cal_matrix,
                })
            })
            .collect(),
    )
}

pub fn plates_from_json(v: &serde_json::Value) -> Result<Vec<ForcePlate>, String> {
    let arr = v.as_array().ok_or("plates.json is not a list")?;
    let mut out = Vec::new();
    for p in arr {
        let corners: Vec<[f64; 3]> = serde_json::from_value(p["corners_m"].clone()).map_err(|e| e.to_string())?;
        out.push(ForcePlate {
            plate_type: p["type"].as_u64().unwrap_or(0) as u32,
            corners_m: corners
                .try_into()
                .map_err(|_| "a plate needs four corners".to_string())?,
            origin_m: serde_json::from_value(p["origin_m"].clone()).map_err(|e| e.to_string())?,
            channels: serde_json::from_value(p["channels"].clone()).map_err(|e| e.to_string())?,
            cal_matrix: serde_json::from_value(p["cal_matrix"].clone()).map_err(|e| e.to_string())?,
        });
    }
    Ok(out)
}

fn read_capture(path: &Path) -> Result<Capture, StageError> {
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .unwrap_or("")
        .to_ascii_lowercase();
    match ext.as_str() {
        "c3d" => mocap::c3d::read(path).map_err(StageError::input),
        "trc" => {
            let markers = gaitlab_opensim::trc::read_trc(path).map_err(StageError::input)?;
            Ok(Capture {
                markers,
                ..Default::default()
            })
        }
        _ => Err(StageError::input(format!(
            "{}: unsupported capture file",
            path.display()
        ))),
    }
}

impl StageDef<Session> for Ingest {
    fn name(&self) -> &'static str {
        "ingest"
    }
    fn version(&self) -> u32 {
        1
    }
    fn about(&self) -> &'static str {
        "read C3D/TRC/MOT and crutch load-cell files into SI tables (lab frame)"
    }
    fn code(&self) -> std::collections::BTreeMap<String, String> {
        super::code!()
    }
    fn plan(&self, s: &Session) -> Result<Vec<NodePlan>, String> {
        Ok(s.file
            .trials
            .iter()
            .map(|t| {
                let mut files: Vec<_> = t.files.iter().map(|f| s.resolve(f)).collect();
                if let Some(l) = &t.loadcell {
                    files.push(s.resolve(&l.file));
                }
                let config = Config {
                    ingest: s.file.ingest.clone(),
                    files: t.files.clone(),
                    loadcell: t.loadcell.as_ref().map(|l| LoadCell {
                        file: l.file.clone(),
                        scale: l.scale,
                        rate_hz: l.rate_hz,
                    }),
                };
                NodePlan {
                    unit: t.name.clone(),
                    files,
                    deps: vec![],
                    config: super::section(&config),
                }
            })
            .collect())
    }

    fn run(&self, inp: &Inputs) -> Result<Outputs, StageError> {
        let cfg: Config = inp.config_as()?;
        let trial = inp.unit();
        let mut out = Outputs::new();
        let mut capture: Option<Capture> = None;
        let mut mot: Option<gaitlab_opensim::storage::Storage> = None;
        let mut marker_file = None;
        for f in &cfg.files {
            let p = inp.file(f)?;
            let ext = p
                .extension()
                .and_then(|e| e.to_str())
                .unwrap_or("")
                .to_ascii_lowercase();
            if ext == "mot" {
                mot = Some(gaitlab_opensim::storage::read_storage(&p).map_err(StageError::input)?);
            } else if capture.is_some() {
                return Err(StageError::input(format!("trial {trial}: more than one marker file")));
            } else {
                capture = Some(read_capture(&p)?);
                marker_file = Some(p);
            }
        }
        let mut cap = capture.ok_or_else(|| StageError::input(format!("trial {trial}: no .c3d or .trc file")))?;
        let shown = marker_file
            .as_ref()
            .map(|p| p.display().to_string())
            .unwrap_or_default();
        for w in &cap.warnings {
            if w.starts_with("file truncated") && !cfg.ingest.allow_truncated {
                return Err(StageError::input(format!(
                    "{shown}: {w} (set ingest.allow_truncated = true to accept it)"
                )));
            }
            out.note(format!("{shown}: {w}"));
        }
        if !cap.plate_data.plates.is_empty() {
            mocap::forceplate::mask_cop_with(&mut cap.plate_data, &cap.plates, cfg.ingest.cop_threshold_n);
        }
        out.table("markers", cap.markers.to_table());
        out.table("analog", cap.analogs.to_table());
        out.table("forceplates", cap.plate_data.to_table());
        out.json("plates", plates_json(&cap.plates));
        out.json("events", serde_json::to_value(&cap.events).expect("events serialise"));
        if let Some(m) = mot {
            out.table("grf_mot", m.table.clone());
        }
        if let Some(l) = &cfg.loadcell {
            let p = inp.file(&l.file)?;
            let opts = mocap::loadcell::LoadCellOptions {
                scale: l.scale,
                rate_hz: l.rate_hz,
                ..Default::default()
            };
            let lc = mocap::loadcell::read_loadcell_csv(&p, &opts).map_err(StageError::input)?;
            if lc.blank_cells > 0 {
                out.note(format!(
                    "{}: {} blank cell(s) read as NaN",
                    l.file.display(),
                    lc.blank_cells
                ));
            }
            out.table("loadcell", lc.to_table());
        }
        let missing: usize = cap.markers.xyz_m.iter().filter(|p| p[0].is_nan()).count();
        out.json(
            "info",
            serde_json::json!({
                "marker_rate_hz": cap.markers.rate_hz,
                "frames": cap.markers.n_frames,
                "markers": cap.markers.labels,
                "missing_marker_samples": missing,
                "analog_rate_hz": cap.analogs.rate_hz,
                "analog_channels": cap.analogs.labels.len(),
                "plates": cap.plates.len(),
                "events": cap.events.len(),
            }),
        );
        Ok(out)
    }
}

// ---- the stage's settings (`[ingest]` of the session) ----

#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct IngestConfig {
    /// Vertical-force threshold (N) below which centre of pressure and free moment are NaN.
    #[serde(default = "crate::session::cop_threshold")]
    pub cop_threshold_n: f64,
    /// Accept a C3D whose data section ends early (read up to its last complete frame).
    #[serde(default)]
    pub allow_truncated: bool,
}

impl Default for IngestConfig {
    fn default() -> Self {
        toml::from_str("").expect("defaults")
    }
}
