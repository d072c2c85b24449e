//! `id`: inverse dynamics per walking trial from the `ik` coordinates and the external loads:
//! an OpenSim ExternalLoads XML given with the trial (`external_loads`), or the synchronised
//! plates, each assigned to the foot the `events` stage found on it (plate events) and applied
//! to that foot's body at the centre of pressure, with the free moment about the plate normal.
//! Coordinates are low-pass filtered (`[id] lowpass_hz`) and differentiated with quintic GCV
//! splines as OpenSim's ID tool does (`gaitlab-fit`).

use gaitlab_fit as fit;
use gaitlab_mocap::{Event, PlateData};

use std::path::PathBuf;

use serde::{Deserialize, Serialize};

use super::spec::{lab_to_model, ModelSpec};
use super::{node, section};
use crate::engine::{Inputs, NodePlan, Outputs, StageDef, StageError};
use crate::session::{Axis, Session, TrialKind};

pub struct Id;

/// What an `id` node reads: the `[id]` settings, its model, the trial's ExternalLoads file
/// (if any) and its marker file's name (for messages).
#[derive(Serialize, Deserialize)]
struct Config {
    id: IdConfig,
    model: ModelSpec,
    external_loads: Option<PathBuf>,
    marker_file: PathBuf,
}

/// The bodies the left and right foot's plate wrenches are applied to (`[id]`).
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct FootBodies {
    pub left: String,
    pub right: String,
}

impl FootBodies {
    pub fn of(id: &IdConfig) -> Self {
        FootBodies {
            left: id.left_foot.clone(),
            right: id.right_foot.clone(),
        }
    }
}

/// Plate wrenches as an OpenSim-style load series (model frame) with one ExternalForce per
/// plate, applied to the foot body of the side whose plate events cover it; zero outside the
/// contacts. Plates with no foot contact are left out (returned in the notes).
/// Foot-body origins (model frame) over the IK frames, per side, for the hindfoot point.
pub(crate) struct Hindfoot {
    time: Vec<f64>,
    left: Vec<[f64; 3]>,
    right: Vec<[f64; 3]>,
}

impl Hindfoot {
    fn new(feet: &FootBodies, model: &gaitlab_body::Model, coords: &fit::filter::Series) -> Result<Self, StageError> {
        let body_of = |name: &str| {
            model
                .body_index(name)
                .ok_or_else(|| StageError::input(format!("id: foot body '{name}' is not in the model")))
        };
        let (bl, br) = (body_of(&feet.left)?, body_of(&feet.right)?);
        let mut ws = gaitlab_body::Workspace::<f64>::new(model);
        let n = coords.time.len();
        let idx: Vec<Option<usize>> = (0..model.ndof())
            .map(|g| {
                let name = &model.dof_names()[g];
                coords.names.iter().position(|c| c == name)
            })
            .collect();
        let mut out = Hindfoot {
            time: coords.time.clone(),
            left: Vec::with_capacity(n),
            right: Vec::with_capacity(n),
        };
        let q0 = model.default_q();
        for i in 0..n {
            let q: Vec<f64> = (0..model.ndof())
                .map(|g| idx[g].map_or(q0[g], |c| coords.cols[c][i]))
                .collect();
            gaitlab_body::forward_kinematics(model, &mut ws, &q);
            let p = |b: usize| {
                let v = ws.body_position(b);
                [v.x, v.y, v.z]
            };
            out.left.push(p(bl));
            out.right.push(p(br));
        }
        Ok(out)
    }

    /// Linear interpolation at `t` (clamped to the IK frames).
    fn at(&self, left: bool, t: f64) -> [f64; 3] {
        let v = if left { &self.left } else { &self.right };
        let n = self.time.len();
        if n == 1 || t <= self.time[0] {
            return v[0];
        }
        if t >= self.time[n - 1] {
            return v[n - 1];
        }
        let j = self.time.partition_point(|&x| x <= t).min(n - 1);
        let (t0, t1) = (self.time[j - 1], self.time[j]);
        let w = (t - t0) / (t1 - t0);
        std::array::from_fn(|k| v[j - 1][k] * (1.0 - w) + v[j][k] * w)
    }
}

pub(crate) fn plate_loads(
    vertical: Axis,
    feet: &FootBodies,
    plates: &PlateData,
    events: &[Event],
    hindfoot: Option<&Hindfoot>,
) -> (
    Vec<gaitlab_opensim::setup::ExternalForceDef>,
    fit::filter::Series,
    Vec<String>,
) {
    let n = plates.n_samples();
    let time: Vec<f64> = (0..n)
        .map(|i| plates.start_time_s + i as f64 / plates.rate_hz)
        .collect();
    let mut defs = Vec::new();
    let mut names = Vec::new();
    let mut cols = Vec::new();
    let mut notes = Vec::new();
    let lab_to_model = |p: [f64; 3]| lab_to_model(vertical, p);
    for (pi, p) in plates.plates.iter().enumerate() {
        let src = format!("plate{}", pi + 1);
        let mine: Vec<&Event> = events.iter().filter(|e| e.source == src).collect();
        let Some(side) = mine.first().map(|e| e.context.clone()) else {
            notes.push(format!(
                "{src}: no foot contact attributed to it; its load is not applied"
            ));
            continue;
        };
        // contact intervals of this plate from its strike/off events
        let mut intervals = Vec::new();
        let mut start: Option<f64> = None;
        for e in &mine {
            if e.label == gaitlab_mocap::events::FOOT_STRIKE {
                start = Some(e.time_s);
            } else if e.label == gaitlab_mocap::events::FOOT_OFF {
                intervals.push((start.unwrap_or(f64::NEG_INFINITY), e.time_s));
                start = None;
            }
        }
        if let Some(t0) = start {
            intervals.push((t0, f64::INFINITY));
        }
        let body = if side == "Left" {
            feet.left.clone()
        } else {
            feet.right.clone()
        };
        let prefix = format!("fp{}_", pi + 1);
        let mut fc = vec![vec![0.0; n]; 9];
        for i in 0..n {
            let on = intervals.iter().any(|(a, b)| time[i] >= *a && time[i] <= *b);
            let cop = p.cop_m[i];
            if !on || cop.iter().any(|v| !v.is_finite()) {
                continue;
            }
            let f = lab_to_model(p.force_n[i]);
            let c = lab_to_model(cop);
            let mut up = [0.0; 3];
            up[vertical.index()] = p.tz_nm[i];
            let tq = lab_to_model(up);
            let tq: [f64; 3] = std::array::from_fn(|k| if tq[k].is_finite() { tq[k] } else { 0.0 });
            let (point, torque) = match hindfoot {
                None => ([c.x, c.y, c.z], tq),
                Some(h) => {
                    // M_hind = T_free + (CoP - r_hind) x F
                    let r = h.at(side == "Left", time[i]);
                    let d = nalgebra::Vector3::new(c.x - r[0], c.y - r[1], c.z - r[2]);
                    let m = d.cross(&f);
                    (r, [tq[0] + m.x, tq[1] + m.y, tq[2] + m.z])
                }
            };
            for k in 0..3 {
                fc[k][i] = f[k];
                fc[3 + k][i] = point[k];
                fc[6 + k][i] = torque[k];
            }
        }
        for (k, suffix) in [
            "force_vx", "force_vy", "force_vz", "point_px", "point_py", "point_pz", "torque_x", "torque_y", "torque_z",
        ]
        .iter()
        .enumerate()
        {
            names.push(format!("{prefix}{suffix}"));
            cols.push(fc[k].clone());
        }
        defs.push(gaitlab_opensim::setup::ExternalForceDef {
            name: format!("{src}_{}", side.to_lowercase()),
            applied_to_body: body,
            force_expressed_in_body: "ground".into(),
            point_expressed_in_body: "ground".into(),
            force_identifier: format!("{prefix}force_v"),
            point_identifier: format!("{prefix}point_p"),
            torque_identifier: format!("{prefix}torque_"),
        });
    }
    (defs, fit::filter::Series { time, names, cols }, notes)
}

impl StageDef<Session> for Id {
    fn name(&self) -> &'static str {
        "id"
    }
    fn version(&self) -> u32 {
        // 3: crutch walks load the feet with crutch_forces' foot plates (crutch loads removed)
        3
    }
    fn about(&self) -> &'static str {
        "inverse dynamics (RNEA) with plate or ExternalLoads wrenches; pelvis residuals first"
    }
    fn code(&self) -> std::collections::BTreeMap<String, String> {
        super::code!()
    }
    fn plan(&self, s: &Session) -> Result<Vec<NodePlan>, String> {
        if !(s.file.ik.enabled && s.file.id.enabled) {
            return Ok(vec![]);
        }
        Ok(s.file
            .trials
            .iter()
            .filter(|t| t.kind == TrialKind::Walk)
            .map(|t| {
                let model = ModelSpec::of(s, Some(t));
                let mut files = model.files(s);
                if let Some(x) = &t.external_loads {
                    let x = s.resolve(x);
                    // the GRF file the XML names is read too: its contents are in the key
                    // (a broken XML is reported by run, with its file and item)
                    if let Ok((_, Some(data))) = gaitlab_opensim::setup::parse_external_loads(&x) {
                        files.push(data);
                    }
                    files.push(x);
                }
                let mut deps = vec![node("ik", &t.name), node("sync", &t.name), node("events", &t.name)];
                if super::crutch::has_crutch_forces(s, t) {
                    deps.push(node("crutch_forces", &t.name));
                }
                NodePlan {
                    unit: t.name.clone(),
                    files,
                    deps: [deps, model.deps()].concat(),
                    config: section(&Config {
                        id: s.file.id.clone(),
                        model,
                        external_loads: t.external_loads.clone(),
                        marker_file: t.files[0].clone(),
                    }),
                }
            })
            .collect())
    }

    fn run(&self, inp: &Inputs) -> Result<Outputs, StageError> {
        let c: Config = inp.config_as()?;
        let trial = inp.unit();
        let model = c.model.load(inp)?;
        let q = inp.table(&node("ik", inp.unit()), "q")?;
        let names: Vec<String> = q.names()[1..].to_vec();
        let coords = fit::filter::Series {
            time: q
                .require("time_s")
                .map_err(|e| StageError::Internal(e.to_string()))?
                .to_vec(),
            cols: names.iter().map(|n| q.get(n).unwrap().to_vec()).collect(),
            names,
        };
        let mut out = Outputs::new();
        let loads = match &c.external_loads {
            Some(x) => fit::setup::read_external_loads(&inp.file(x)?).map_err(|e| StageError::input(e.to_string()))?,
            None => {
                // crutch walks: the feet get the plates with the crutch loads removed (the body
                // model has no crutches to apply the tip loads to: the pelvis residuals then
                // carry them; `track` applies them on the crutch-welded model)
                let cf = node("crutch_forces", inp.unit());
                let table = if inp.has(&cf, "foot_plates.parquet") {
                    out.note(format!(
                        "trial {}: feet loaded with the plates minus the crutch tip loads; the tip loads themselves are not applied (no crutch bodies in the model), so the pelvis residuals include them",
                        trial
                    ));
                    inp.table(&cf, "foot_plates")?
                } else {
                    inp.table(&node("sync", inp.unit()), "forceplates")?
                };
                let plates = PlateData::from_table(&table).map_err(|e| StageError::Internal(e.to_string()))?;
                let ev = inp.json(&node("events", inp.unit()), "events")?;
                let events: Vec<Event> =
                    serde_json::from_value(ev["events"].clone()).map_err(|e| StageError::Internal(e.to_string()))?;
                let feet = FootBodies::of(&c.id);
                let hind = match c.id.wrench_point {
                    WrenchPoint::Cop => None,
                    WrenchPoint::Hindfoot => Some(Hindfoot::new(&feet, &model, &coords)?),
                };
                let (defs, series, notes) = plate_loads(c.model.vertical_axis, &feet, &plates, &events, hind.as_ref());
                let mut fw = gaitlab_table::Table::new();
                fw.push("time_s", series.time.clone()).expect("fresh");
                for (n, c) in series.names.iter().zip(&series.cols) {
                    fw.push(n.clone(), c.clone()).expect("same length");
                }
                out.table("foot_wrenches", fw);
                for n in notes {
                    out.note(format!("trial {trial}: {n}"));
                }
                fit::ExternalLoadsData::new(defs, &series, &c.marker_file)
                    .map_err(|e| StageError::input(e.to_string()))?
            }
        };
        let cfg = &c.id;
        let opts = fit::IdOptions {
            lowpass_hz: cfg.lowpass_hz.unwrap_or(-1.0),
            time_range: [f64::NEG_INFINITY, f64::INFINITY],
            simbody_hdot: cfg.opensim_compatible,
        };
        let r = fit::inverse_dynamics_trial(&model, &coords, false, Some(&loads), &opts)
            .map_err(|e| StageError::input(format!("trial {trial}: {e}")))?;
        let tau = super::ik::coordinates_table(&r.times, &r.labels, &r.forces);
        out.table("tau", tau);
        let res: serde_json::Map<String, serde_json::Value> = r
            .residual_rms()
            .into_iter()
            .map(|(n, v)| (n, serde_json::json!(v)))
            .collect();
        out.json(
            "summary",
            serde_json::json!({ "residual_rms": res, "frames": r.times.len(), "loads": loads.forces.len() }),
        );
        Ok(out)
    }
}

// ---- the stage's settings (`[id]` of the session) ----

#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct IdConfig {
    /// Run inverse dynamics on walking trials (needs `[ik] enabled`).
    #[serde(default)]
    pub enabled: bool,
    /// Low-pass cut-off (Hz) of the coordinates before differentiation (OpenSim's ID tool
    /// option; none = unfiltered). Thesis: 6 Hz.
    #[serde(default = "six")]
    pub lowpass_hz: Option<f64>,
    /// Model bodies that receive the left / right foot's plate wrench.
    #[serde(default = "calcn_l")]
    pub left_foot: String,
    #[serde(default = "calcn_r")]
    pub right_foot: String,
    /// Reproduce OpenSim's numbers exactly (Simbody's velocity term for function-based joints);
    /// false = exact physics (they differ only for joints whose coordinate drives several axes).
    #[serde(default)]
    pub opensim_compatible: bool,
    /// Where each plate's foot wrench is applied (METHODS §1.8): `cop` (the centre of
    /// pressure with the free moment) or `hindfoot` (the foot body's origin from the IK pose,
    /// moment M = T_free + (CoP − r_hind) × F, lab axes). The same wrench, so the same
    /// torques; `hindfoot` is what the thesis' tracking compares against. The applied wrenches
    /// are written as the `foot_wrenches` artifact either way.
    #[serde(default = "cop")]
    pub wrench_point: WrenchPoint,
}

#[derive(Clone, Copy, Debug, Deserialize, Serialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum WrenchPoint {
    Cop,
    Hindfoot,
}

fn cop() -> WrenchPoint {
    WrenchPoint::Cop
}

fn six() -> Option<f64> {
    Some(6.0)
}

fn calcn_l() -> String {
    "calcn_l".into()
}

fn calcn_r() -> String {
    "calcn_r".into()
}

impl Default for IdConfig {
    fn default() -> Self {
        toml::from_str("").expect("defaults")
    }
}
