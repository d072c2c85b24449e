//! `events`: foot strike / foot off per trial (C3D events when the file has them, otherwise
//! plate thresholds where a foot is on a plate and marker heights elsewhere).

use gaitlab_mocap::events::{detect, marker_events, EventOptions};
use gaitlab_mocap::{Event, MarkerData, PlateData};

use super::{node, section};
use serde::{Deserialize, Serialize};

use crate::engine::{Inputs, NodePlan, Outputs, StageDef, StageError};
use crate::session::{Axis, Session};

pub struct Events;

impl StageDef<Session> for Events {
    fn name(&self) -> &'static str {
        "events"
    }
    fn version(&self) -> u32 {
        // 4: plate contacts debounced, sign-aware, attributed at strike; swing-based marker
        // rule with heel check for toe off and heel-speed check for strikes; alternation
        // 7: crutch walks: plate contacts on the feet's share of plates a crutch tip stood on;
        //    attribution by the heel-toe segment, forefoot-only contacts give no strike
        7
    }
    fn about(&self) -> &'static str {
        "gait events from plates, marker kinematics or the C3D file"
    }
    fn code(&self) -> std::collections::BTreeMap<String, String> {
        super::code!()
    }
    fn plan(&self, s: &Session) -> Result<Vec<NodePlan>, String> {
        Ok(s.file
            .trials
            .iter()
            .map(|t| {
                let mut deps = vec![node("ingest", &t.name), node("sync", &t.name), node("markers", &t.name)];
                if super::crutch::has_crutch_forces(s, t) {
                    deps.push(node("crutch_forces", &t.name));
                }
                NodePlan {
                    unit: t.name.clone(),
                    files: vec![],
                    deps,
                    config: section(&s.file.events),
                }
            })
            .collect())
    }

    fn run(&self, inp: &Inputs) -> Result<Outputs, StageError> {
        let cfg: EventsConfig = inp.config_as()?;
        let ing = node("ingest", inp.unit());
        let syn = node("sync", inp.unit());
        let c3d_events: Vec<Event> =
            serde_json::from_value(inp.json(&ing, "events")?).map_err(|e| StageError::Internal(e.to_string()))?;
        // `LHS`/`General` and the like as `Foot Strike`/`Left`; only foot events count as the
        // file's own gait events
        let c3d_events = gaitlab_mocap::events::normalise_c3d_events(&c3d_events);
        let use_c3d = cfg.use_c3d_events
            && c3d_events
                .iter()
                .any(|e| e.label == gaitlab_mocap::events::FOOT_STRIKE || e.label == gaitlab_mocap::events::FOOT_OFF);
        let markers =
            MarkerData::from_table(&inp.table(&syn, "markers")?).map_err(|e| StageError::Internal(e.to_string()))?;
        // Plate events come from the unfiltered plates at the analog rate: a low-pass smears the
        // loading onset and would move the threshold crossing earlier.
        let mut plates =
            PlateData::from_table(&inp.table(&ing, "forceplates")?).map_err(|e| StageError::Internal(e.to_string()))?;
        let geometry = super::ingest::plates_from_json(&inp.json(&ing, "plates")?).map_err(StageError::Internal)?;
        // Crutch walks: a plate a crutch tip stood on carries foot + crutch, so its contact
        // would outlast the foot's; such a plate is taken as crutch_forces left it (the foot's
        // share, filtered, onto the analog times) so that contacts are the feet's.
        let cf = node("crutch_forces", inp.unit());
        if inp.has(&cf, "foot_plates.parquet") {
            let internal = |e: String| StageError::Internal(e);
            let with = PlateData::from_table(&inp.table(&syn, "forceplates")?).map_err(|e| internal(e.to_string()))?;
            let without =
                PlateData::from_table(&inp.table(&cf, "foot_plates")?).map_err(|e| internal(e.to_string()))?;
            plates = gaitlab_crutch::feet_only_plates(&plates, &with, &without, &geometry, cfg.plate_threshold_n)
                .map_err(|e| internal(e.to_string()))?;
        }
        // heel and toe markers: as [events] names them, else the trial's [markers] mapping
        let lm = super::markers::landmarks(inp, inp.unit())?;
        use gaitlab_mocap::markerset::{given_or_landmark, FOREFOOT};
        let pick = |given: &str, bases: &[&str], side: &str, fallback: &str| {
            given_or_landmark(given, &lm, bases, side, fallback)
        };
        let cfg = EventsConfig {
            left_heel: pick(&cfg.left_heel, &["heel"], "l", "LHEE"),
            left_toe: pick(&cfg.left_toe, &FOREFOOT, "l", "LTOE"),
            right_heel: pick(&cfg.right_heel, &["heel"], "r", "RHEE"),
            right_toe: pick(&cfg.right_toe, &FOREFOOT, "r", "RTOE"),
            ..cfg
        };
        let opts = EventOptions {
            plate_threshold_n: cfg.plate_threshold_n,
            vertical_axis: cfg.vertical_axis.index(),
            left_heel: cfg.left_heel.clone(),
            left_toe: cfg.left_toe.clone(),
            right_heel: cfg.right_heel.clone(),
            right_toe: cfg.right_toe.clone(),
            marker_rise_m: cfg.marker_rise_m,
            plate_min_contact_s: cfg.plate_min_contact_s,
            strike_speed_fraction: cfg.strike_speed_fraction,
        };
        let mut out = Outputs::new();
        let has_feet = [&cfg.left_heel, &cfg.left_toe, &cfg.right_heel, &cfg.right_toe]
            .iter()
            .all(|m| markers.index_of(m).is_some());
        let kinematic = if has_feet {
            marker_events(&markers, &opts).unwrap_or_default()
        } else {
            Vec::new()
        };
        let detected = if has_feet {
            detect(&markers, &plates, &geometry, &opts)
                .map_err(|e| StageError::input(format!("trial {}: {e}", inp.unit())))?
        } else {
            out.note(format!(
                "trial {}: foot markers {}/{}/{}/{} not all present; no events detected",
                inp.unit(),
                cfg.left_heel,
                cfg.left_toe,
                cfg.right_heel,
                cfg.right_toe
            ));
            Vec::new()
        };
        let chosen = if use_c3d { c3d_events.clone() } else { detected.clone() };
        out.json(
            "events",
            serde_json::json!({
                "events": chosen,
                "detected": detected,
                "kinematic": kinematic,
                "c3d": c3d_events,
                "source": if use_c3d { "c3d" } else { "detected" },
            }),
        );
        Ok(out)
    }
}

// ---- the stage's settings (`[events]` of the session) ----

#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct EventsConfig {
    /// Vertical plate force (N) above which a foot is in contact.
    #[serde(default = "plate_threshold")]
    pub plate_threshold_n: f64,
    /// Lab vertical axis of the marker data: `x`, `y` or `z`.
    #[serde(default = "vertical")]
    pub vertical_axis: Axis,
    /// Heel and toe markers for marker events: overrides of the trial's `[markers]` mapping
    /// (`heel_l`, `toe_l` or else `mt1_l`/`mt5_l`, ...); empty (the default): the mapping's,
    /// and `LHEE`/`LTOE`/`RHEE`/`RTOE` where it has none.
    #[serde(default)]
    pub left_heel: String,
    #[serde(default)]
    pub left_toe: String,
    #[serde(default)]
    pub right_heel: String,
    #[serde(default)]
    pub right_toe: String,
    /// Height above its standing level (m) that a heel/toe marker must exceed to be in swing.
    #[serde(default = "rise")]
    pub marker_rise_m: f64,
    /// Plate contacts shorter than this (s) are noise, not steps.
    #[serde(default = "min_contact")]
    pub plate_min_contact_s: f64,
    /// Heel strike confirmed when the heel's horizontal speed is below this fraction of its
    /// mean (walking) speed.
    #[serde(default = "strike_speed")]
    pub strike_speed_fraction: f64,
    /// Use EVENT-group events from the C3D when present.
    #[serde(default = "crate::session::yes")]
    pub use_c3d_events: bool,
}

fn plate_threshold() -> f64 {
    20.0
}

fn vertical() -> Axis {
    Axis::Z
}

fn strike_speed() -> f64 {
    0.3
}

fn min_contact() -> f64 {
    0.1
}

fn rise() -> f64 {
    0.02
}

impl Default for EventsConfig {
    fn default() -> Self {
        toml::from_str("").expect("defaults")
    }
}
