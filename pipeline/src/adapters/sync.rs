//! `sync`: one time base per trial, filtered plates and load cells, filled marker gaps.

use gaitlab_mocap::sync::{synchronise, Lowpass, SyncInput, SyncOptions};
use gaitlab_mocap::{MarkerData, PlateData};

use serde::{Deserialize, Serialize};

use super::{node, section};
use crate::engine::{Inputs, NodePlan, Outputs, StageDef, StageError};
use crate::session::Session;

pub struct Sync;

#[derive(Serialize, Deserialize)]
struct Config {
    sync: SyncConfig,
    /// The trial's known load-cell clock offset (s); none: 0.
    loadcell_clock_offset_s: Option<f64>,
}

fn lp(f: &Option<FilterConfig>) -> Option<Lowpass> {
    f.map(|f| Lowpass {
        order: f.order as usize,
        cutoff_hz: f.cutoff_hz,
    })
}

impl StageDef<Session> for Sync {
    fn name(&self) -> &'static str {
        "sync"
    }
    fn version(&self) -> u32 {
        1
    }
    fn about(&self) -> &'static str {
        "one time base, zero-phase Butterworth filtering, marker gap filling, crutch clock offset"
    }
    fn code(&self) -> std::collections::BTreeMap<String, String> {
        super::code!()
    }
    fn plan(&self, s: &Session) -> Result<Vec<NodePlan>, String> {
        Ok(s.file
            .trials
            .iter()
            .map(|t| NodePlan {
                unit: t.name.clone(),
                files: vec![],
                deps: vec![node("ingest", &t.name)],
                config: section(&Config {
                    sync: s.file.sync.clone(),
                    loadcell_clock_offset_s: t.loadcell.as_ref().and_then(|l| l.clock_offset_s),
                }),
            })
            .collect())
    }

    fn run(&self, inp: &Inputs) -> Result<Outputs, StageError> {
        let c: Config = inp.config_as()?;
        let up = node("ingest", inp.unit());
        let markers =
            MarkerData::from_table(&inp.table(&up, "markers")?).map_err(|e| StageError::Internal(e.to_string()))?;
        let plates =
            PlateData::from_table(&inp.table(&up, "forceplates")?).map_err(|e| StageError::Internal(e.to_string()))?;
        let geometry = super::ingest::plates_from_json(&inp.json(&up, "plates")?).map_err(StageError::Internal)?;
        let loadcell = if inp.has(&up, "loadcell.parquet") {
            Some(inp.table(&up, "loadcell")?)
        } else {
            None
        };
        let cfg = &c.sync;
        let opts = SyncOptions {
            rate_hz: cfg.rate_hz,
            force_filter: lp(&cfg.force_filter),
            marker_filter: lp(&cfg.marker_filter),
            loadcell_filter: lp(&cfg.loadcell_filter),
            gap_max_frames: cfg.gap_max_frames,
            cop_threshold_n: cfg.cop_threshold_n,
            loadcell_clock_offset_s: c.loadcell_clock_offset_s.unwrap_or(0.0),
        };
        let input = SyncInput {
            markers: &markers,
            plates: &plates,
            geometry: &geometry,
            loadcell: loadcell.as_ref(),
        };
        let r = synchronise(&input, &opts).map_err(|e| StageError::input(format!("trial {}: {e}", inp.unit())))?;
        let mut out = Outputs::new();
        out.table("markers", r.markers.to_table());
        out.table("forceplates", r.plates.to_table());
        if let Some(lc) = r.loadcell {
            out.table("loadcell", lc);
        }
        out.json("report", r.report);
        for w in r.warnings {
            out.note(w);
        }
        Ok(out)
    }
}

// ---- the stage's settings (`[sync]` of the session) ----

#[derive(Clone, Copy, Debug, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct FilterConfig {
    #[serde(default = "three")]
    pub order: u32,
    pub cutoff_hz: f64,
}

fn three() -> u32 {
    3
}

#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct SyncConfig {
    /// Common rate (Hz); default: the markers' rate.
    pub rate_hz: Option<f64>,
    /// Zero-phase low-pass of plate forces/moments (thesis: 3rd order, 6 Hz).
    #[serde(default = "force_filter")]
    pub force_filter: Option<FilterConfig>,
    /// Optional low-pass of marker trajectories.
    #[serde(default)]
    pub marker_filter: Option<FilterConfig>,
    /// Low-pass of crutch load-cell channels (default: the force filter).
    #[serde(default)]
    pub loadcell_filter: Option<FilterConfig>,
    /// Marker gaps up to this many frames are filled by cubic interpolation.
    #[serde(default = "gap_max")]
    pub gap_max_frames: usize,
    /// Vertical-force threshold (N) below which the resampled CoP is NaN.
    #[serde(default = "crate::session::cop_threshold")]
    pub cop_threshold_n: f64,
}

fn force_filter() -> Option<FilterConfig> {
    Some(FilterConfig {
        order: 3,
        cutoff_hz: 6.0,
    })
}

fn gap_max() -> usize {
    10
}

impl Default for SyncConfig {
    fn default() -> Self {
        toml::from_str("").expect("defaults")
    }
}
