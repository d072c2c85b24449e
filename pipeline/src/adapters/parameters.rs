//! `parameters`: spatiotemporal (and, when available, kinematic/kinetic) parameters per walking
//! trial, from the synchronised markers, the plates and the events.

use gaitlab_mocap::{Event, MarkerData, PlateData};
use gaitlab_report as report;

use serde::{Deserialize, Serialize};

use super::{node, section};
use crate::engine::{Inputs, NodePlan, Outputs, StageDef, StageError};
use crate::session::{Device, OneOrMany, Session, TrialKind};

pub struct Parameters;

#[derive(Serialize, Deserialize)]
struct Config {
    parameters: report::ParamConfig,
    mass_kg: f64,
    height_m: f64,
    condition: String,
    device: OneOrMany<Device>,
}

pub fn motion_type(devices: &[Device]) -> report::MotionType {
    let crutches = devices.contains(&Device::Crutches);
    let orthoses = devices.contains(&Device::Orthoses);
    match (crutches, orthoses) {
        (true, true) => report::MotionType::CrutchOrthosis,
        (true, false) => report::MotionType::Crutch,
        _ => report::MotionType::Normal,
    }
}

/// The parameters configuration with the lab's vertical axis taken from `[events]`, so it is
/// set in one place.
pub fn param_config(s: &Session) -> report::ParamConfig {
    let mut cfg = s.file.parameters.clone();
    cfg.vertical_axis = s.file.events.vertical_axis.index();
    cfg
}

impl StageDef<Session> for Parameters {
    fn name(&self) -> &'static str {
        "parameters"
    }
    fn version(&self) -> u32 {
        1
    }
    fn about(&self) -> &'static str {
        "spatiotemporal, kinematic and kinetic parameters per cycle and trial"
    }
    fn code(&self) -> std::collections::BTreeMap<String, String> {
        super::code!()
    }
    fn plan(&self, s: &Session) -> Result<Vec<NodePlan>, String> {
        Ok(s.file
            .trials
            .iter()
            .filter(|t| t.kind == TrialKind::Walk)
            .map(|t| NodePlan {
                unit: t.name.clone(),
                files: vec![],
                deps: {
                    let mut d = vec![
                        node("ingest", &t.name),
                        node("sync", &t.name),
                        node("events", &t.name),
                        node("markers", &t.name),
                    ];
                    // joint angles and torques, when the session computes them
                    if s.file.ik.enabled {
                        d.push(node("ik", &t.name));
                        if s.file.id.enabled {
                            d.push(node("id", &t.name));
                        }
                    }
                    d
                },
                config: section(&Config {
                    parameters: param_config(s),
                    mass_kg: s.file.subject.mass_kg,
                    height_m: s.file.subject.height_m,
                    condition: t.condition.clone(),
                    device: t.device.clone(),
                }),
            })
            .collect())
    }

    fn run(&self, inp: &Inputs) -> Result<Outputs, StageError> {
        let mut c: Config = inp.config_as()?;
        // marker names [parameters.markers] leaves empty: the trial's landmark mapping
        c.parameters.markers = c
            .parameters
            .markers
            .resolved(&super::markers::landmarks(inp, inp.unit())?);
        let devices: Vec<Device> = c.device.to_vec().into_iter().filter(|d| *d != Device::None).collect();
        let internal = |e: gaitlab_table::TableError| StageError::Internal(e.to_string());
        let syn = node("sync", inp.unit());
        let ing = node("ingest", inp.unit());
        let markers = MarkerData::from_table(&inp.table(&syn, "markers")?).map_err(internal)?;
        let plates = PlateData::from_table(&inp.table(&syn, "forceplates")?).map_err(internal)?;
        let geometry = super::ingest::plates_from_json(&inp.json(&ing, "plates")?).map_err(StageError::Internal)?;
        let ev = inp.json(&node("events", inp.unit()), "events")?;
        let events: Vec<Event> =
            serde_json::from_value(ev["events"].clone()).map_err(|e| StageError::Internal(e.to_string()))?;
        let joint_angles = match inp.plan.deps.iter().find(|d| d.stage == "ik") {
            Some(d) => Some(inp.table(d, "q")?),
            None => None,
        };
        let joint_torques = match inp.plan.deps.iter().find(|d| d.stage == "id") {
            Some(d) => Some(inp.table(d, "tau")?),
            None => None,
        };
        let data = report::TrialData {
            name: inp.unit().to_string(),
            condition: c.condition.clone(),
            motion: motion_type(&devices),
            source: "experiment".into(),
            mass_kg: c.mass_kg,
            height_m: c.height_m,
            markers,
            events,
            plates: (!plates.plates.is_empty()).then_some(plates),
            plate_geometry: geometry,
            joint_angles,
            joint_torques,
            ..Default::default()
        };
        let p = report::parameters(&data, &c.parameters)
            .map_err(|e| StageError::input(format!("trial {}: {e}", inp.unit())))?;
        let mut out = Outputs::new();
        out.table("parameters", report::parameters_table(&p));
        out.table("curves", report::curves_table(&p));
        out.json(
            "parameters",
            serde_json::to_value(&p).map_err(|e| StageError::Internal(e.to_string()))?,
        );
        Ok(out)
    }
}
