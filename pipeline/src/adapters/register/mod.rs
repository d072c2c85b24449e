//! `register`: automatic marker registration (issue 21), between `scale` and `ik`. The scaled
//! model's markers that correspond to a landmark of the trials' mapping (`markers` stage) are
//! renamed to the capture's labels; every other capture label is attached to the body it moves
//! with and its offset fitted from the static trial (`gaitlab_fit::register`, over the static
//! and walking trials). `ik`, `id` and `track` then use this model, so IK runs on the capture's
//! own marker names. Markers flagged "moved on their body" are left out of the model unless
//! `keep_flagged`. Outputs: `model.osim`, `registration.json` (every marker: body, offset,
//! residual, flags, why), `registration.md` (the same as a table) and `aliases.json` (capture
//! label -> model marker, so `[ik] weights` keyed by model marker names still apply).

use std::collections::BTreeMap;
use std::path::PathBuf;

use gaitlab_fit as fit;
use gaitlab_mocap::markerset::{self, MarkerSpec};
use gaitlab_mocap::MarkerData;
use serde::{Deserialize, Serialize};

use super::ik::IkConfig;
use super::spec::ModelSpec;
use super::{node, section};
use crate::engine::{Inputs, NodePlan, Outputs, Settings, StageDef, StageError, Validate};
use crate::session::{Session, TrialKind};

pub struct Register;

pub const UNIT: &str = "session";
/// Name of the registered model artifact.
pub const MODEL_FILE: &str = "model.osim";

/// The `[register]` table.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RegisterSpec {
    /// Register the capture's markers on the scaled model (needs `[scale] enabled`); `ik`, `id`
    /// and `track` then use the registered model.
    pub enabled: bool,
    /// Refit every marker from an IK with the registered markers, leaving it out (see
    /// `gaitlab_fit::register`); about one IK per marker.
    pub second_pass: bool,
    /// Frames per trial the registration IK uses (evenly spaced).
    pub max_frames_per_trial: usize,
    /// A label whose positions spread more than this on every body is not registered (m).
    pub max_spread_m: f64,
    /// A registered marker moving more than this on its body is flagged (RMS, m).
    pub moved_residual_m: f64,
    /// Keep flagged markers in the model (they are left out by default).
    pub keep_flagged: bool,
}

impl Default for RegisterSpec {
    fn default() -> Self {
        let o = fit::register::RegisterOptions::default();
        RegisterSpec {
            enabled: false,
            second_pass: o.second_pass,
            max_frames_per_trial: o.max_frames_per_trial,
            max_spread_m: o.max_spread_m,
            moved_residual_m: o.moved_residual_m,
            keep_flagged: false,
        }
    }
}

impl Validate for RegisterSpec {
    fn validate(&self) -> Result<(), String> {
        for (k, v) in [("max_spread_m", self.max_spread_m), ("moved_residual_m", self.moved_residual_m)] {
            if !(v > 0.0 && v.is_finite()) {
                return Err(format!("{k}: {v} is not a positive length"));
            }
        }
        if self.max_frames_per_trial < 2 {
            return Err(format!("max_frames_per_trial: {} (need at least 2)", self.max_frames_per_trial));
        }
        Ok(())
    }
}

/// Whether the session registers markers: `[register] enabled` with `[scale] enabled`.
pub fn enabled(s: &Session) -> bool {
    s.file.scale.enabled && s.table::<RegisterSpec>("register").is_ok_and(|r| r.enabled)
}

/// The model's own landmarks (landmark -> model marker): the built-in model's profile, else
/// the profile recognised from the model's marker names.
pub fn model_landmarks(model_source: &str, marker_names: &[String]) -> BTreeMap<String, String> {
    let spec = MarkerSpec {
        profile: if model_source.starts_with("builtin:fullbody") {
            "builtin_fullbody".into()
        } else {
            "auto".into()
        },
        ..MarkerSpec::default()
    };
    let mut lm = markerset::resolve(&spec, marker_names).map(|m| m.landmarks).unwrap_or_default();
    if !lm.contains_key("sacrum") && marker_names.iter().any(|n| n == SACRUM) {
        lm.insert("sacrum".into(), SACRUM.into());
    }
    lm
}

/// The marker [`with_sacrum`] adds.
pub const SACRUM: &str = "SACR";

/// A model without a sacral marker but with both PSIS markers on one body gets `SACR` at their
/// midpoint (the usual sacral-marker convention), when the capture has a sacral marker and not
/// both PSIS: the pelvis then has its three landmarks. Returns whether it was added.
pub fn with_sacrum(def: &mut gaitlab_body::ModelDef, model_source: &str, trial_lm: &BTreeMap<String, String>) -> bool {
    let names: Vec<String> = def.markers.iter().map(|m| m.name.clone()).collect();
    let model_lm = model_landmarks(model_source, &names);
    let needed = trial_lm.contains_key("sacrum") && !(trial_lm.contains_key("psis_l") && trial_lm.contains_key("psis_r"));
    if !needed || model_lm.contains_key("sacrum") {
        return false;
    }
    let psis = |k: &str| model_lm.get(k).and_then(|n| def.markers.iter().find(|m| &m.name == n)).cloned();
    let (Some(l), Some(r)) = (psis("psis_l"), psis("psis_r")) else { return false };
    if l.body != r.body {
        return false;
    }
    def.markers.push(gaitlab_body::MarkerDef {
        name: SACRUM.into(),
        body: l.body.clone(),
        offset: 0.5 * (l.offset + r.offset),
        fixed: false,
    });
    true
}

/// (model marker, capture label) pairs: a capture label that is a model marker's name is that
/// marker; a landmark both the model and the trial have pairs their markers, unless the model
/// marker's name is itself a label of the trial (then that label is it) or either side is taken.
pub fn correspondence(
    model_lm: &BTreeMap<String, String>,
    model_names: &[String],
    trial_lm: &BTreeMap<String, String>,
    labels: &[String],
) -> Vec<(String, String)> {
    let mut pairs: Vec<(String, String)> = labels
        .iter()
        .filter(|l| model_names.contains(l))
        .map(|l| (l.clone(), l.clone()))
        .collect();
    for (lm, label) in trial_lm {
        let Some(mm) = model_lm.get(lm) else { continue };
        let taken = pairs.iter().any(|(m, l)| m == mm || l == label) || labels.contains(mm);
        if !taken && labels.contains(label) {
            pairs.push((mm.clone(), label.clone()));
        }
    }
    pairs
}

/// `data` with the labels of `pairs` renamed to their model markers (scaling and placement look
/// markers up by model name).
pub fn with_model_names(mut data: fit::MarkerFrames, pairs: &[(String, String)]) -> fit::MarkerFrames {
    for n in data.names.iter_mut() {
        if let Some((m, _)) = pairs.iter().find(|(_, l)| l == n) {
            *n = m.clone();
        }
    }
    data
}

/// What `register` reads: its table, the scaled model, the `[ik]` weights and coordinate tasks
/// (the registration IK holds what the final IK holds), the static and walking trials.
#[derive(Serialize, Deserialize)]
struct Config {
    register: RegisterSpec,
    model: ModelSpec,
    ik: IkConfig,
    static_trial: String,
    walks: Vec<String>,
    files: BTreeMap<String, PathBuf>,
}

impl StageDef<Session> for Register {
    fn name(&self) -> &'static str {
        "register"
    }
    fn about(&self) -> &'static str {
        "attach the capture's markers to the scaled model's bodies (automatic registration)"
    }
    fn code(&self) -> BTreeMap<String, String> {
        super::code!()
    }
    fn settings(&self) -> Option<Settings> {
        Some(Settings::of::<RegisterSpec>("register"))
    }
    fn plan(&self, s: &Session) -> Result<Vec<NodePlan>, String> {
        if !enabled(s) {
            return Ok(vec![]);
        }
        let st = s.static_trial()?;
        let walks: Vec<String> = s
            .file
            .trials
            .iter()
            .filter(|t| t.kind == TrialKind::Walk)
            .map(|t| t.name.clone())
            .collect();
        let model = ModelSpec {
            variant: String::new(),
            registered: false,
            ..ModelSpec::of(s, None)
        };
        let mut deps = model.deps();
        let mut files = BTreeMap::new();
        for t in std::iter::once(&st.name).chain(&walks) {
            deps.push(node("sync", t));
            deps.push(node("markers", t));
            let trial = s.file.trials.iter().find(|x| &x.name == t).expect("a session trial");
            files.insert(t.clone(), trial.files[0].clone());
        }
        Ok(vec![NodePlan {
            unit: UNIT.into(),
            files: model.files(s),
            deps,
            config: section(&Config {
                register: s.table("register")?,
                model,
                ik: s.file.ik.clone(),
                static_trial: st.name.clone(),
                walks,
                files,
            }),
        }])
    }

    fn run(&self, inp: &Inputs) -> Result<Outputs, StageError> {
        let c: Config = inp.config_as()?;
        let model = c.model.load(inp)?;
        let def = model.def();
        let names: Vec<String> = model.marker_names().iter().map(|n| n.to_string()).collect();
        let model_lm = model_landmarks(&c.model.source, &names);
        let frames = |t: &str| -> Result<fit::MarkerFrames, StageError> {
            let md = MarkerData::from_table(&inp.table(&node("sync", t), "markers")?)
                .map_err(|e| StageError::Internal(e.to_string()))?;
            Ok(super::ik::marker_frames(c.model.vertical_axis, &md, &c.files[t]))
        };
        let stat = frames(&c.static_trial)?;
        let walks = c.walks.iter().map(|w| frames(w)).collect::<Result<Vec<_>, _>>()?;
        let pairs = correspondence(&model_lm, &names, &super::markers::landmarks(inp, &c.static_trial)?, &stat.names);
        // the landmarks at their [ik] weights (by model marker or label); those the IK leaves
        // out (excluded, weight 0) are left out here too
        let landmarks: Vec<fit::register::Landmark> = pairs
            .iter()
            .filter(|(m, l)| !c.ik.exclude.iter().any(|e| e == m || e == l))
            .map(|(m, l)| {
                let w = c.ik.weights.get(m).or_else(|| c.ik.weights.get(l));
                fit::register::Landmark::new(m, l).with_weight(w.copied().unwrap_or(c.ik.default_weight))
            })
            .filter(|l| l.weight > 0.0)
            .collect();
        let opts = fit::register::RegisterOptions {
            second_pass: c.register.second_pass,
            max_frames_per_trial: c.register.max_frames_per_trial,
            max_spread_m: c.register.max_spread_m,
            moved_residual_m: c.register.moved_residual_m,
            coordinate_tasks: super::ik::default_value_tasks(&c.ik.coordinate_weights),
            ..Default::default()
        };
        let (mut registered, rep) = fit::register::register(def, &stat, &walks, &landmarks, &opts)
            .map_err(|e| StageError::input(format!("register: {e}")))?;
        if !c.register.keep_flagged {
            registered
                .markers
                .retain(|m| !rep.marker(&m.name).is_some_and(|r| r.flagged));
        }
        let model = gaitlab_body::Model::new(registered).map_err(|e| StageError::Internal(e.to_string()))?;
        let mut out = Outputs::new();
        out.file(MODEL_FILE, gaitlab_opensim::osim::to_osim_string(&model).into_bytes());
        let aliases: BTreeMap<&str, &str> =
            pairs.iter().filter(|(m, l)| m != l).map(|(m, l)| (l.as_str(), m.as_str())).collect();
        out.json("aliases", serde_json::json!(aliases));
        out.json("registration", serde_json::to_value(&rep).map_err(|e| StageError::Internal(e.to_string()))?);
        out.file("registration.md", table_md(&rep, &pairs).into_bytes());
        let flagged = rep.markers.iter().filter(|m| m.flagged).count();
        if flagged > 0 || !rep.unregistered.is_empty() {
            out.note(format!(
                "{} markers registered, {flagged} flagged (moved on their body{}), {} not registered: see registration.md",
                rep.markers.len(),
                if c.register.keep_flagged { ", kept" } else { ", left out" },
                rep.unregistered.len()
            ));
        }
        Ok(out)
    }
}

/// The registration as a Markdown table: landmarks, registered and unregistered markers.
fn table_md(rep: &fit::register::Registration, pairs: &[(String, String)]) -> String {
    let mut s = String::from("# Marker registration\n\n| marker | body | offset (mm) | residual (mm) | flagged | why |\n|---|---|---|---|---|---|\n");
    for l in &rep.landmarks {
        let rms = l.walking_rms_m.or(l.static_rms_m).unwrap_or(f64::NAN);
        s += &format!("| {} | {} | landmark `{}` | {:.1} (IK) | | |\n", l.label, l.body, l.model_marker, 1e3 * rms);
    }
    for m in &rep.markers {
        let o = m.offset_m;
        s += &format!(
            "| {} | {} | {:.1} {:.1} {:.1} | {:.1} | {} | {} |\n",
            m.label,
            m.body,
            1e3 * o[0],
            1e3 * o[1],
            1e3 * o[2],
            1e3 * m.residual_m,
            if m.flagged { "yes" } else { "" },
            m.why.join("; ")
        );
    }
    for u in &rep.unregistered {
        s += &format!("| {} | (not registered) | | | | {} |\n", u.label, u.why);
    }
    s += &format!(
        "\n{} landmarks by name or mapping, {} registered, {} not registered; {} static + {} walking frames.\n",
        pairs.len(),
        rep.markers.len(),
        rep.unregistered.len(),
        rep.frames_static,
        rep.frames_walking
    );
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    fn map(kv: &[(&str, &str)]) -> BTreeMap<String, String> {
        kv.iter().map(|(k, v)| (k.to_string(), v.to_string())).collect()
    }
    fn names(v: &[&str]) -> Vec<String> {
        v.iter().map(|s| s.to_string()).collect()
    }

    #[test]
    fn a_label_that_is_a_model_marker_is_it_and_landmarks_pair_the_rest() {
        let model_lm = map(&[("asis_l", "LASI"), ("asis_r", "RASI"), ("heel_l", "LHEE")]);
        let model = names(&["LASI", "RASI", "LHEE"]);
        // the trial names its left ASIS as the model does, its right one and heel its own way
        let trial_lm = map(&[("asis_l", "LASI"), ("asis_r", "R.ASIS"), ("heel_l", "L.Heel")]);
        let labels = names(&["LASI", "R.ASIS", "L.Heel", "R.Thigh"]);
        let p = correspondence(&model_lm, &model, &trial_lm, &labels);
        assert_eq!(
            p,
            vec![
                ("LASI".to_string(), "LASI".to_string()),
                ("RASI".to_string(), "R.ASIS".to_string()),
                ("LHEE".to_string(), "L.Heel".to_string()),
            ]
        );
        // a landmark whose model name is itself a label of the trial is that label, not another
        let labels2 = names(&["LASI", "R.ASIS", "RASI"]);
        let p2 = correspondence(&model_lm, &model, &trial_lm, &labels2);
        assert!(p2.contains(&("RASI".to_string(), "RASI".to_string())));
        assert!(!p2.iter().any(|(_, l)| l == "R.ASIS"), "{p2:?}");
    }

    #[test]
    fn the_builtin_model_gets_a_sacral_marker_at_its_psis_midpoint_when_the_capture_has_one() {
        let mut def = gaitlab_body::builtin::fullbody_def();
        let trial_lm = map(&[("sacrum", "V.Sacral"), ("asis_l", "L.ASIS")]);
        assert!(with_sacrum(&mut def, "builtin:fullbody", &trial_lm));
        let off = |n: &str| def.markers.iter().find(|m| m.name == n).unwrap().offset;
        assert!((off(SACRUM) - 0.5 * (off("LPSI") + off("RPSI"))).norm() < 1e-12);
        let names: Vec<String> = def.markers.iter().map(|m| m.name.clone()).collect();
        assert_eq!(model_landmarks("builtin:fullbody", &names)["sacrum"], SACRUM);
        // a capture with both PSIS markers needs none; nor does a model that has one already
        let mut d2 = gaitlab_body::builtin::fullbody_def();
        assert!(!with_sacrum(&mut d2, "builtin:fullbody", &map(&[("sacrum", "S"), ("psis_l", "a"), ("psis_r", "b")])));
        assert!(!with_sacrum(&mut def, "builtin:fullbody", &trial_lm));
    }
}
