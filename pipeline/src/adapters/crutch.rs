//! Instrumented crutches (`gaitlab-crutch`): `crutch_calibration` fits each crutch's load-cell
//! transform from the session's crutch-calibration trials; `crutch_forces` applies it to every
//! walking trial with load cells: tip forces in the lab frame, crutch events, and the plates
//! with the crutch loads removed (the feet's wrenches).

use gaitlab_crutch as crutch;
use gaitlab_mocap::{MarkerData, PlateData};

use serde::{Deserialize, Serialize};

use super::{node, section};
use crate::engine::{Inputs, NodePlan, Outputs, StageDef, StageError};
use crate::session::{Session, TrialKind, WeldConfig};

/// What `crutch_calibration` reads: the crutches, the calibration settings and the
/// calibration trials with their known logger clock offsets.
#[derive(Serialize, Deserialize)]
struct CalibrationStage {
    crutch: Vec<crutch::CrutchDef>,
    calibration: Option<crutch::CalibrationConfig>,
    trials: Vec<(String, Option<f64>)>,
}

/// What `crutch_forces` reads: the crutches and the force settings.
#[derive(Serialize, Deserialize)]
struct ForcesStage {
    crutch: Vec<crutch::CrutchDef>,
    forces: Option<crutch::ForcesConfig>,
}

pub struct CrutchCalibration;
pub struct CrutchForces;

pub const UNIT: &str = "session";

fn internal(e: impl std::fmt::Display) -> StageError {
    StageError::Internal(e.to_string())
}

fn cal_trials(s: &Session) -> Vec<&crate::session::Trial> {
    s.file
        .trials
        .iter()
        .filter(|t| t.kind == TrialKind::CrutchCalibration && t.loadcell.is_some())
        .collect()
}

impl StageDef<Session> for CrutchCalibration {
    fn name(&self) -> &'static str {
        "crutch_calibration"
    }
    fn version(&self) -> u32 {
        1
    }
    fn about(&self) -> &'static str {
        "fit each crutch's load-cell transform (clock offset, 3x3 + offset) against the plates"
    }
    fn code(&self) -> std::collections::BTreeMap<String, String> {
        super::code!()
    }
    fn plan(&self, s: &Session) -> Result<Vec<NodePlan>, String> {
        if !has_calibration(s) {
            return Ok(vec![]);
        }
        let trials = cal_trials(s);
        let deps = trials
            .iter()
            .flat_map(|t| [node("ingest", &t.name), node("sync", &t.name)])
            .collect();
        Ok(vec![NodePlan {
            unit: UNIT.into(),
            files: vec![],
            deps,
            config: section(&CalibrationStage {
                crutch: s.file.crutches.crutch.clone(),
                calibration: s.file.crutches.calibration.clone(),
                trials: trials
                    .iter()
                    .map(|t| (t.name.clone(), t.loadcell.as_ref().and_then(|l| l.clock_offset_s)))
                    .collect(),
            }),
        }])
    }
    fn run(&self, inp: &Inputs) -> Result<Outputs, StageError> {
        let c: CalibrationStage = inp.config_as()?;
        let mut data = Vec::new();
        for (t, _) in &c.trials {
            let (ing, syn) = (node("ingest", t), node("sync", t));
            let markers = MarkerData::from_table(&inp.table(&syn, "markers")?).map_err(internal)?;
            let plates = PlateData::from_table(&inp.table(&syn, "forceplates")?).map_err(internal)?;
            let geometry = super::ingest::plates_from_json(&inp.json(&ing, "plates")?).map_err(StageError::Internal)?;
            let loadcell = inp.table(&ing, "loadcell")?;
            data.push((markers, plates, geometry, loadcell));
        }
        let mut trials = Vec::new();
        for def in &c.crutch {
            for (m, p, g, l) in &data {
                trials.push(crutch::CalibrationTrial {
                    crutch: def.clone(),
                    markers: m,
                    plates: g,
                    plate_data: p,
                    loadcell: l,
                });
            }
        }
        let mut cfg = c.calibration.clone().unwrap_or_default();
        // a known logger clock offset (one calibration trial) is used as given
        let offsets: Vec<f64> = c.trials.iter().filter_map(|(_, o)| *o).collect();
        if cfg.clock_offset_s.is_none() && offsets.len() == 1 && c.trials.len() == 1 {
            cfg.clock_offset_s = Some(offsets[0]);
        }
        let cal = crutch::calibrate(&crutch::CalibrationInput { trials }, &cfg).map_err(StageError::input)?;
        let mut out = Outputs::new();
        out.json("calibration", cal.to_json());
        Ok(out)
    }
}

/// Whether `crutch_forces` runs on this trial (a walk with load cells, crutches defined and a
/// calibration trial in the session).
pub fn has_crutch_forces(s: &Session, t: &crate::session::Trial) -> bool {
    has_calibration(s) && t.kind == TrialKind::Walk && t.loadcell.is_some()
}

/// Whether `crutch_calibration` runs: crutches defined and a calibration trial with load cells.
pub fn has_calibration(s: &Session) -> bool {
    !cal_trials(s).is_empty() && !s.file.crutches.crutch.is_empty()
}

impl StageDef<Session> for CrutchForces {
    fn name(&self) -> &'static str {
        "crutch_forces"
    }
    fn version(&self) -> u32 {
        2
    }
    fn about(&self) -> &'static str {
        "crutch tip forces in the lab frame, crutch events, plates with crutch loads removed"
    }
    fn code(&self) -> std::collections::BTreeMap<String, String> {
        super::code!()
    }
    fn plan(&self, s: &Session) -> Result<Vec<NodePlan>, String> {
        if !has_calibration(s) {
            return Ok(vec![]);
        }
        Ok(s.file
            .trials
            .iter()
            .filter(|t| has_crutch_forces(s, t))
            .map(|t| NodePlan {
                unit: t.name.clone(),
                files: vec![],
                deps: vec![
                    node("ingest", &t.name),
                    node("sync", &t.name),
                    node("crutch_calibration", UNIT),
                ],
                config: section(&ForcesStage {
                    crutch: s.file.crutches.crutch.clone(),
                    forces: s.file.crutches.forces.clone(),
                }),
            })
            .collect())
    }
    fn run(&self, inp: &Inputs) -> Result<Outputs, StageError> {
        let c: ForcesStage = inp.config_as()?;
        let trial = inp.unit();
        let (ing, syn) = (node("ingest", inp.unit()), node("sync", inp.unit()));
        let markers = MarkerData::from_table(&inp.table(&syn, "markers")?).map_err(internal)?;
        let plates = PlateData::from_table(&inp.table(&syn, "forceplates")?).map_err(internal)?;
        let geometry = super::ingest::plates_from_json(&inp.json(&ing, "plates")?).map_err(StageError::Internal)?;
        // the load cells as sync left them: on the marker clock (the trial's clock offset
        // applied) and low-passed like the plates, so that plate − crutch subtracts like from
        // like (raw channels against filtered plates left tens of newtons at every crutch strike)
        let loadcell = inp.table(&syn, "loadcell")?;
        let cal: crutch::CrutchCalibration =
            serde_json::from_value(inp.json(&node("crutch_calibration", UNIT), "calibration")?).map_err(internal)?;
        let streams = c
            .crutch
            .iter()
            .map(|c| crutch::CrutchStream {
                crutch: &c.name,
                loadcell: &loadcell,
                clock_offset_s: 0.0, // sync's load cells are on the marker clock already
            })
            .collect();
        let input = crutch::WalkingInput {
            markers: &markers,
            streams,
            plates: &geometry,
            plate_data: (!plates.plates.is_empty()).then_some(&plates),
        };
        let cfg = c.forces.clone().unwrap_or_default();
        let f =
            crutch::crutch_forces(&input, &cal, &cfg).map_err(|e| StageError::input(format!("trial {trial}: {e}")))?;
        let mut out = Outputs::new();
        out.table("crutch_forces", f.to_table());
        if let Some(fp) = &f.foot_plates {
            out.table("foot_plates", fp.to_table());
        }
        let events: Vec<_> = f.crutches.iter().flat_map(|c| c.events.clone()).collect();
        out.json("events", serde_json::to_value(&events).map_err(internal)?);
        out.json("flags", serde_json::to_value(&f.flags).map_err(internal)?);
        for w in f.warnings {
            out.note(w);
        }
        if !f.flags.is_empty() {
            out.note(format!(
                "trial {}: {} frame(s) where foot and crutch share a plate but cannot be separated",
                trial,
                f.flags.len()
            ));
        }
        Ok(out)
    }
}

// ---- the stage's settings (`[crutches]` of the session) ----

/// Instrumented crutches: one entry per crutch (markers defining its frame, tip, load-cell
/// channels), and optional calibration / force settings (defaults of `gaitlab-crutch`).
#[derive(Clone, Debug, Default, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct CrutchesConfig {
    #[serde(default)]
    pub crutch: Vec<gaitlab_crutch::CrutchDef>,
    pub calibration: Option<gaitlab_crutch::CalibrationConfig>,
    pub forces: Option<gaitlab_crutch::ForcesConfig>,
    /// The `crutch_weld` stage (crutch pose in the hand or forearm, METHODS §2.6).
    #[serde(default)]
    pub weld: WeldConfig,
}
