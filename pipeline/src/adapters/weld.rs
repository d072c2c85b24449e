//! `crutch_weld` (METHODS §2.6): the crutch's pose in the hand (or forearm) over a capture
//! group, for welding the crutches to the model.
//!
//! Per frame of every walking trial of the group: the parent body's pose from the trial's IK
//! (forward kinematics of the fitted model at the IK coordinates) and the crutch's pose from
//! its markers (the marker template of `crutch_calibration`, Kabsch), both in the model frame;
//! `T_rel = T_parent⁻¹ T_crutch`. The thesis fits a 6-DOF crutch joint by IK and averages its
//! six coordinates; with the crutch's own markers the frame-wise relative pose is that IK's
//! solution (a rigid crutch with ≥ 3 markers is determined by them), and the mean is taken on
//! the rotation group (quaternion mean) rather than per Euler angle — the Euler-angle mean is
//! reported beside it (`coordinate_mean_xyz_rad`).
//!
//! Outputs: `weld.json` (per crutch: parent body, pose, tip in the parent, spread, per trial)
//! and `model_with_crutches.osim`, the session model with each crutch welded to its parent at
//! the mean pose (crutch body frame = the marker template frame, carrying the crutch markers
//! and the tip marker), for IK with the crutch markers and for the crutch-model dynamics.

use gaitlab_body::{forward_kinematics, Workspace};
use gaitlab_crutch as crutch;
use gaitlab_mocap::MarkerData;
use nalgebra::{Matrix3, Vector3};

use serde::{Deserialize, Serialize};

use super::spec::ModelSpec;
use super::{node, section};
use crate::engine::{Inputs, NodePlan, Outputs, StageDef, StageError};
use crate::session::{Axis, IkConfig, Session, TrialKind};

pub struct CrutchWeld;

/// What `crutch_weld` reads: where to weld, the crutches, the group's model and its trials.
#[derive(Serialize, Deserialize)]
struct Config {
    weld: WeldConfig,
    crutches: Vec<crutch::CrutchDef>,
    model: ModelSpec,
    trials: Vec<String>,
}

pub const UNIT: &str = "session";
/// The session model with the crutches welded on (OpenSim format; crutch frame markers and tip).
pub const WELDED_MODEL_FILE: &str = "model_with_crutches.osim";
/// Mass of a welded crutch body (kg): a forearm crutch weighs about half a kilogram.
pub const CRUTCH_MASS_KG: f64 = 0.5;

pub(crate) fn group(s: &Session) -> Vec<&crate::session::Trial> {
    let want = &s.file.crutches.weld.trials;
    s.file
        .trials
        .iter()
        .filter(|t| {
            if want.is_empty() {
                t.kind == TrialKind::Walk && t.loadcell.is_some()
            } else {
                want.iter().any(|w| *w == t.name)
            }
        })
        .collect()
}

/// Whether the session has a `crutch_weld` node: IK on, a crutch calibration (the crutch
/// frames are its marker templates) and a group of crutch walks.
pub(crate) fn welds(s: &Session) -> bool {
    s.file.ik.enabled && super::crutch::has_calibration(s) && !group(s).is_empty()
}

fn parent_body(cfg: &WeldConfig, side: &str) -> Result<String, String> {
    let s = if side.to_ascii_lowercase().starts_with('l') {
        "l"
    } else {
        "r"
    };
    match cfg.parent.as_str() {
        "hand" => Ok(format!("hand_{s}")),
        "forearm" => Ok(format!("ulna_{s}")),
        other => Err(format!(
            "crutches.weld.parent = \"{other}\": expected \"hand\" or \"forearm\""
        )),
    }
}

fn transform(r: &Matrix3<f64>, p: &Vector3<f64>) -> crutch::Transform {
    let mut t = [[0.0; 4]; 4];
    for i in 0..3 {
        for j in 0..3 {
            t[i][j] = r[(i, j)];
        }
        t[i][3] = p[i];
    }
    t[3][3] = 1.0;
    t
}

impl StageDef<Session> for CrutchWeld {
    fn name(&self) -> &'static str {
        "crutch_weld"
    }
    fn version(&self) -> u32 {
        1
    }
    fn about(&self) -> &'static str {
        "mean crutch pose in the hand (or forearm) over the walking trials, for a weld"
    }
    fn code(&self) -> std::collections::BTreeMap<String, String> {
        super::code!()
    }
    fn plan(&self, s: &Session) -> Result<Vec<NodePlan>, String> {
        let trials = group(s);
        if !welds(s) {
            return Ok(vec![]);
        }
        for t in &s.file.crutches.weld.trials {
            match s.trial(t) {
                None => return Err(format!("crutches.weld.trials: no trial named '{t}'")),
                Some(tr) if tr.kind != TrialKind::Walk => {
                    return Err(format!("crutches.weld.trials: '{t}' is not a walking trial"))
                }
                _ => {}
            }
        }
        for c in &s.file.crutches.crutch {
            parent_body(&s.file.crutches.weld, &c.side)?;
        }
        // one model for the group (its IK and the welded model): the trials' variants agree
        let variants: Vec<String> = trials.iter().map(|t| super::spec::model_variant(s, Some(t))).collect();
        if let Some(i) = variants.iter().position(|v| *v != variants[0]) {
            return Err(format!(
                "crutches.weld: the group's trials need different models ({} '{}', {} '{}': their devices differ); list trials of one kind in [crutches.weld] trials",
                trials[0].name, variants[0], trials[i].name, variants[i]
            ));
        }
        let mut deps = vec![node("crutch_calibration", super::crutch::UNIT)];
        for t in &trials {
            deps.push(node("sync", &t.name));
            deps.push(node("ik", &t.name));
        }
        let model = ModelSpec::of(s, trials.first().copied());
        deps.extend(model.deps());
        Ok(vec![NodePlan {
            unit: UNIT.into(),
            files: model.files(s),
            deps,
            config: section(&Config {
                weld: s.file.crutches.weld.clone(),
                crutches: s.file.crutches.crutch.clone(),
                model,
                trials: trials.iter().map(|t| t.name.clone()).collect(),
            }),
        }])
    }
    fn run(&self, inp: &Inputs) -> Result<Outputs, StageError> {
        let c: Config = inp.config_as()?;
        let model = c.model.load(inp)?;
        let cal: crutch::CrutchCalibration =
            serde_json::from_value(inp.json(&node("crutch_calibration", super::crutch::UNIT), "calibration")?)
                .map_err(|e| StageError::Internal(e.to_string()))?;
        // lab → model axes as a matrix (columns: images of the lab axes)
        let mut r_ml = Matrix3::zeros();
        for k in 0..3 {
            let mut e = [0.0; 3];
            e[k] = 1.0;
            r_ml.set_column(k, &c.model.lab_to_model(e));
        }
        let trials = &c.trials;
        let mut ws = Workspace::<f64>::new(&model);
        let mut crutches = vec![];
        // the session model with the crutches welded at the mean poses
        let mut welded = model.def().clone();
        for def in &c.crutches {
            let cc = cal
                .crutches
                .iter()
                .find(|c| c.crutch.name == def.name)
                .ok_or_else(|| StageError::Internal(format!("no calibration of crutch {}", def.name)))?;
            let parent = parent_body(&c.weld, &def.side).map_err(StageError::input)?;
            let b = model.body_index(&parent).ok_or_else(|| {
                StageError::input(format!(
                    "crutch {}: the model has no body '{parent}' to weld it to (crutches.weld.parent)",
                    def.name
                ))
            })?;
            let (mut parents, mut crutch_t) = (vec![], vec![]);
            let mut per_trial = vec![];
            for t in trials {
                let md = MarkerData::from_table(&inp.table(&node("sync", t), "markers")?)
                    .map_err(|e| StageError::Internal(e.to_string()))?;
                let q = inp.table(&node("ik", t), "q")?;
                let cols: Vec<Option<&[f64]>> = model.dof_names().iter().map(|n| q.get(n)).collect();
                let lab =
                    crutch::crutch_transforms(&md, cc).map_err(|e| StageError::input(format!("trial {t}: {e}")))?;
                if q.n_rows() != md.n_frames {
                    return Err(StageError::Internal(format!(
                        "trial {}: {} IK frames for {} marker frames",
                        t,
                        q.n_rows(),
                        md.n_frames
                    )));
                }
                let (mut tp, mut tc) = (vec![], vec![]);
                let mut qv = model.default_q();
                for (f, ct) in lab.iter().enumerate() {
                    let Some(ct) = ct else { continue };
                    for (g, c) in cols.iter().enumerate() {
                        if let Some(c) = c {
                            qv[g] = c[f];
                        }
                    }
                    if qv.iter().any(|v| !v.is_finite()) {
                        continue;
                    }
                    forward_kinematics(&model, &mut ws, &qv);
                    tp.push(transform(&ws.rot[b], &ws.pos[b]));
                    let rc = Matrix3::from_fn(|i, j| ct[i][j]);
                    let pc = Vector3::new(ct[0][3], ct[1][3], ct[2][3]);
                    tc.push(transform(&(r_ml * rc), &(r_ml * pc)));
                }
                if let Ok(w) = crutch::mean_weld_pose(&tp, &tc) {
                    per_trial.push(serde_json::json!({
                        "trial": t,
                        "n_frames": w.n_frames,
                        "translation_m": w.translation_m,
                        "orientation_xyz_rad": w.orientation_xyz_rad,
                    }));
                }
                parents.extend(tp);
                crutch_t.extend(tc);
            }
            let w = crutch::mean_weld_pose(&parents, &crutch_t)
                .map_err(|e| StageError::input(format!("crutch {}: {e} (trials {})", def.name, trials.join(", "))))?;
            // the tip in the parent frame (where the crutch touches the floor)
            let rm = Matrix3::from_fn(|i, j| w.rotation[i][j]);
            let tip = rm * Vector3::from(cc.tip_local_m) + Vector3::from(w.translation_m);
            // crutch body = the template frame: its markers where the template puts them,
            // the tip marker (if any) at the tip; a light rigid shaft for the dynamics
            let cb = format!("{}_body", def.name);
            let length = Vector3::from(cc.tip_local_m).norm().max(0.5);
            let mass = CRUTCH_MASS_KG;
            let it = mass * length * length / 12.0;
            welded.bodies.push(gaitlab_body::BodyDef {
                name: cb.clone(),
                mass,
                com: Vector3::from(cc.tip_local_m) / 2.0,
                inertia: Matrix3::from_diagonal(&Vector3::new(it, it, it)),
            });
            welded.joints.push(gaitlab_body::JointDef::weld(
                &format!("{}_weld", def.name),
                &parent,
                &cb,
                gaitlab_body::OffsetFrame {
                    name: format!("{parent}_{}_offset", def.name),
                    translation: Vector3::from(w.translation_m),
                    orientation: Vector3::from(w.orientation_xyz_rad),
                },
                gaitlab_body::OffsetFrame::identity(&format!("{cb}_offset")),
            ));
            for (m, p) in def.markers.iter().zip(&cc.template_m) {
                welded.markers.push(gaitlab_body::MarkerDef {
                    name: m.clone(),
                    body: cb.clone(),
                    offset: Vector3::from(*p),
                    fixed: true,
                });
            }
            if let crutch::Tip::Marker(m) = &def.tip {
                welded.markers.push(gaitlab_body::MarkerDef {
                    name: m.clone(),
                    body: cb.clone(),
                    offset: Vector3::from(cc.tip_local_m),
                    fixed: true,
                });
            }
            crutches.push(serde_json::json!({
                "crutch": def.name,
                "parent_body": parent,
                "translation_m": w.translation_m,
                "rotation": w.rotation,
                "quaternion_wxyz": w.quaternion_wxyz,
                "orientation_xyz_rad": w.orientation_xyz_rad,
                "coordinate_mean_xyz_rad": w.coordinate_mean_xyz_rad,
                "tip_in_parent_m": [tip.x, tip.y, tip.z],
                "n_frames": w.n_frames,
                "translation_rms_m": w.translation_rms_m,
                "rotation_rms_deg": w.rotation_rms_rad.to_degrees(),
                "per_trial": per_trial,
            }));
        }
        // the reader notes the file it read, here a cache path (it depends on the cache's
        // location and the upstream key): an artifact must not, or identical models would
        // differ byte-wise and defeat the early cut-off of what they feed
        welded.notes.retain(|n| !n.starts_with("source: "));
        welded.notes.push(format!(
            "crutch_weld: crutches welded at their mean poses over {}",
            trials.join(", ")
        ));
        let welded = gaitlab_body::Model::new(welded)
            .map_err(|e| StageError::Internal(format!("the crutch-welded model: {e}")))?;
        let mut out = Outputs::new();
        out.file(
            WELDED_MODEL_FILE,
            gaitlab_opensim::osim::to_osim_string(&welded).into_bytes(),
        );
        out.json(
            "weld",
            serde_json::json!({
                "frames": "crutch frame: the crutch_calibration marker template (origin markers[0], z towards markers[1], x towards markers[2]); parent: the model body's frame; x_parent = rotation · x_crutch + translation_m (model axes, metres)",
                "trials": trials,
                "crutches": crutches,
            }),
        );
        Ok(out)
    }
}

/// `ik_crutch`: IK of the crutch walks on the crutch-welded model (`model_with_crutches.osim`
/// of `crutch_weld`): the crutch markers, far from the hand, pin the hand's orientation that the
/// two wrist markers alone leave loose (forearm rotation).
pub struct IkCrutch;

#[derive(Serialize, Deserialize)]
struct IkCrutchConfig {
    ik: IkConfig,
    vertical_axis: Axis,
    marker_file: std::path::PathBuf,
}

impl StageDef<Session> for IkCrutch {
    fn name(&self) -> &'static str {
        "ik_crutch"
    }
    fn version(&self) -> u32 {
        1
    }
    fn about(&self) -> &'static str {
        "inverse kinematics of the crutch walks on the model with the crutches welded on"
    }
    fn code(&self) -> std::collections::BTreeMap<String, String> {
        super::code!()
    }
    fn plan(&self, s: &Session) -> Result<Vec<NodePlan>, String> {
        if !welds(s) {
            return Ok(vec![]);
        }
        Ok(group(s)
            .into_iter()
            .map(|t| NodePlan {
                unit: t.name.clone(),
                files: vec![],
                deps: vec![node("sync", &t.name), node("crutch_weld", UNIT)],
                config: section(&IkCrutchConfig {
                    ik: s.file.ik.clone(),
                    vertical_axis: s.file.events.vertical_axis,
                    marker_file: t.files[0].clone(),
                }),
            })
            .collect())
    }
    fn run(&self, inp: &Inputs) -> Result<Outputs, StageError> {
        let c: IkCrutchConfig = inp.config_as()?;
        let path = inp.path(&node("crutch_weld", UNIT), WELDED_MODEL_FILE)?;
        let (model, _) = gaitlab_opensim::load_model(&path.display().to_string())
            .map_err(|e| StageError::Internal(format!("{}: {e}", path.display())))?;
        let fit = super::ik::Fit {
            ik: &c.ik,
            vertical_axis: c.vertical_axis,
            marker_file: &c.marker_file,
            aliases: Default::default(),
        };
        super::ik::fit_trial(&fit, inp, &model)
    }
}

// ---- the stage's settings (`[crutches.weld]` of the session) ----

/// `[crutches.weld]`: where the crutches are attached and which trials give the mean pose.
#[derive(Clone, Debug, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct WeldConfig {
    /// Body the crutch is welded to: "hand" (`hand_r`/`hand_l`) or "forearm" (`ulna_r`/`ulna_l`).
    #[serde(default = "hand")]
    pub parent: String,
    /// Walking trials whose frames are pooled (the capture group); empty: every walking trial
    /// with load cells (crutch markers).
    #[serde(default)]
    pub trials: Vec<String>,
}

impl Default for WeldConfig {
    fn default() -> Self {
        WeldConfig {
            parent: hand(),
            trials: vec![],
        }
    }
}

fn hand() -> String {
    "hand".into()
}
