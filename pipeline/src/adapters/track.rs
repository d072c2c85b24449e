//! `track`: dynamically consistent tracking (METHODS P4.1, `gaitlab-gait`) of one gait cycle
//! per walking trial. The cycle is the earliest pair of consecutive foot strikes of one side
//! (`[track] side`) in which every foot contact was measured by a plate
//! ([`gaitlab_mocap::events::measured_cycle`]); the tracked data are the `ik` coordinates
//! (low-passed, resampled on a uniform grid) and the plate wrenches exactly as `id` applies
//! them (plate → foot by the plate events, at the centre of pressure), summed per foot body. A
//! trial with an OpenSim ExternalLoads file (`external_loads`) is tracked with those loads, on
//! the earliest cycle between two stance onsets of one foot ([`gait::stance_cycle`]). The
//! model is the session model (scaled when `[scale]` is on). Walks with instrumented crutches
//! are tracked on the crutch-welded model (`crutch_weld`) with its IK (`ik_crutch`): the feet
//! get the plates with the crutch loads removed (`crutch_forces`), each crutch body its measured
//! tip force at the tip (over the whole walk: the load cells see every crutch contact). A solve
//! that does not converge fails the node: nothing is cached, the solver's reason is in the
//! message.

use gaitlab_gait as gait;
use gaitlab_mocap::{Event, MarkerData, PlateData};

use std::path::PathBuf;

use serde::{Deserialize, Serialize};

use super::id::FootBodies;
use super::spec::ModelSpec;
use super::{node, section};
use crate::engine::{Inputs, NodePlan, Outputs, StageDef, StageError};
use crate::session::{IkConfig, Session, TrialKind};

pub struct Track;

/// What a `track` node reads (and what a stage that tracks the same cycle reads of it:
/// `contact_calibration`).
#[derive(Clone, Serialize, Deserialize)]
pub(crate) struct Config {
    pub track: TrackStageConfig,
    /// The bodies `id` applies the feet's plate wrenches to (`[id]`).
    pub feet: FootBodies,
    /// The session model of the trial (a crutch walk is tracked on `crutch_weld`'s model; the
    /// lab's vertical axis applies either way).
    pub model: ModelSpec,
    /// Crutch walks: the crutches whose measured tip loads are applied.
    pub crutches: Option<Vec<String>>,
    pub external_loads: Option<PathBuf>,
    /// The `[ik]` marker weights, when a tracked formulation tracks markers.
    pub ik: Option<IkConfig>,
}

/// Plate wrenches (model frame, force at `point` plus `torque`) summed per applied body into one
/// [`gait::FootGrf`] per body: force Σ F, applied at the ground origin with torque
/// Σ (T + p × F). Stance where the summed vertical force exceeds `stance_n`.
fn foot_grfs(
    defs: &[gaitlab_opensim::setup::ExternalForceDef],
    series: &gaitlab_fit::filter::Series,
    t0: f64,
    t1: f64,
    stance_n: f64,
) -> Vec<gait::FootGrf> {
    let margin = 0.05;
    let keep: Vec<usize> = (0..series.time.len())
        .filter(|&k| series.time[k] >= t0 - margin && series.time[k] <= t1 + margin)
        .collect();
    let col = |id: &str| series.names.iter().position(|n| n == id).map(|c| &series.cols[c]);
    let mut out: Vec<gait::FootGrf> = vec![];
    for d in defs {
        let get3 = |prefix: &str| -> Option<[&Vec<f64>; 3]> {
            Some([
                col(&format!("{prefix}x"))?,
                col(&format!("{prefix}y"))?,
                col(&format!("{prefix}z"))?,
            ])
        };
        let (Some(f), Some(p), Some(t)) = (
            get3(&d.force_identifier),
            get3(&d.point_identifier),
            get3(&d.torque_identifier),
        ) else {
            continue;
        };
        let i = match out.iter().position(|g| g.body == d.applied_to_body) {
            Some(i) => i,
            None => {
                out.push(gait::FootGrf {
                    body: d.applied_to_body.clone(),
                    time: keep.iter().map(|&k| series.time[k]).collect(),
                    force: vec![[0.0; 3]; keep.len()],
                    point: vec![[0.0; 3]; keep.len()],
                    torque: vec![[0.0; 3]; keep.len()],
                    stance: vec![false; keep.len()],
                });
                out.len() - 1
            }
        };
        for (j, &k) in keep.iter().enumerate() {
            let fv = nalgebra::Vector3::new(f[0][k], f[1][k], f[2][k]);
            let pv = nalgebra::Vector3::new(p[0][k], p[1][k], p[2][k]);
            let m = pv.cross(&fv);
            for a in 0..3 {
                out[i].force[j][a] += fv[a];
                out[i].torque[j][a] += t[a][k] + m[a];
            }
        }
    }
    for g in &mut out {
        for j in 0..g.time.len() {
            g.stance[j] = g.force[j][1] > stance_n;
        }
    }
    out
}

/// Experimental markers (model frame) on the reference grid, linearly interpolated between
/// frames; only markers of the model with no gap in the window and a positive `[ik]` weight,
/// weighted as IK weights them (markers IK does not fit, e.g. excluded or weight 0, are not
/// tracked either).
fn marker_reference(
    ik: &IkConfig,
    spec: &ModelSpec,
    md: &MarkerData,
    model: &gaitlab_body::Model,
    grid: &[f64],
) -> gait::MarkerReference {
    let times = md.times_s();
    let mut names = vec![];
    let mut weights = vec![];
    let mut tracks: Vec<Vec<[f64; 3]>> = vec![];
    for name in model.marker_names() {
        let Some(m) = md.index_of(name) else { continue };
        let Some(w) = super::ik::marker_weight(ik, name).filter(|w| *w > 0.0) else {
            continue;
        };
        let at = |t: f64| -> Option<[f64; 3]> {
            let j = times.partition_point(|&x| x <= t).clamp(1, times.len() - 1);
            let w = ((t - times[j - 1]) / (times[j] - times[j - 1])).clamp(0.0, 1.0);
            let (a, b) = (md.get(j - 1, m), md.get(j, m));
            let v: [f64; 3] = std::array::from_fn(|k| a[k] * (1.0 - w) + b[k] * w);
            v.iter().all(|x| x.is_finite()).then(|| {
                let p = spec.lab_to_model(v);
                [p.x, p.y, p.z]
            })
        };
        let tr: Option<Vec<[f64; 3]>> = grid.iter().map(|&t| at(t)).collect();
        if let Some(tr) = tr {
            names.push(name.to_string());
            weights.push(w);
            tracks.push(tr);
        }
    }
    let rows = (0..grid.len())
        .map(|k| tracks.iter().flat_map(|tr| tr[k]).collect())
        .collect();
    gait::MarkerReference { names, rows, weights }
}

/// Whether a trial is tracked with its crutches (crutch-welded model, `ik_crutch`, tip loads).
fn with_crutches(s: &Session, t: &crate::session::Trial) -> bool {
    super::crutch::has_crutch_forces(s, t) && super::weld::group(s).iter().any(|g| g.name == t.name)
}

fn tracked_trials<'a>(s: &'a Session) -> Result<Vec<&'a crate::session::Trial>, String> {
    let cfg = &s.file.track;
    let welds = super::weld::welds(s);
    let mut out = vec![];
    for t in s.file.trials.iter().filter(|t| t.kind == TrialKind::Walk) {
        let listed = cfg.trials.is_empty() || cfg.trials.iter().any(|n| n == &t.name);
        if !listed {
            continue;
        }
        if super::crutch::has_crutch_forces(s, t) && !(welds && with_crutches(s, t)) {
            if cfg.trials.is_empty() {
                continue; // no crutch model for it: not tracked by default
            }
            return Err(format!(
                "[track] trials: '{}' has crutch load cells but no crutch-welded model to track it on (it needs [crutches.weld] and its IK, ik_crutch)",
                t.name
            ));
        }
        out.push(t);
    }
    Ok(out)
}

/// Measured crutch tip forces (ground on crutch, model frame) applied at the tip, one
/// [`gait::FootGrf`] per crutch body; stance = the crutch_forces contact flag.
fn crutch_grfs(
    crutches: &[String],
    spec: &ModelSpec,
    cf: &gaitlab_table::Table,
    t0: f64,
    t1: f64,
) -> Result<Vec<gait::FootGrf>, StageError> {
    let time = cf.require("time_s").map_err(|e| StageError::Internal(e.to_string()))?;
    let margin = 0.05;
    let keep: Vec<usize> = (0..time.len())
        .filter(|&k| time[k] >= t0 - margin && time[k] <= t1 + margin)
        .collect();
    let mut out = vec![];
    for name in crutches {
        let col = |k: &str| {
            cf.get(&format!("{name}.{k}"))
                .ok_or_else(|| StageError::Internal(format!("crutch_forces has no {name}.{k}")))
        };
        let (f, p, on) = (
            [col("fx")?, col("fy")?, col("fz")?],
            [col("tipx")?, col("tipy")?, col("tipz")?],
            col("contact")?,
        );
        let mut g = gait::FootGrf {
            body: format!("{name}_body"),
            time: keep.iter().map(|&k| time[k]).collect(),
            force: vec![],
            point: vec![],
            torque: vec![[0.0; 3]; keep.len()],
            stance: vec![],
        };
        for &k in &keep {
            let fin = |v: f64| if v.is_finite() { v } else { 0.0 };
            let contact = on[k] > 0.5;
            let fm = spec.lab_to_model([fin(f[0][k]), fin(f[1][k]), fin(f[2][k])]);
            let pm = spec.lab_to_model([p[0][k], p[1][k], p[2][k]]);
            g.force.push(if contact { [fm.x, fm.y, fm.z] } else { [0.0; 3] });
            g.point.push(if pm.iter().all(|v| v.is_finite()) {
                [pm.x, pm.y, pm.z]
            } else {
                [0.0; 3]
            });
            g.stance.push(contact);
        }
        out.push(g);
    }
    Ok(out)
}

/// The plan of `track` on trial `t`: its inputs (the IK, the plates or ExternalLoads, the
/// events, the model) and its [`Config`].
pub(crate) fn trial_plan(s: &Session, t: &crate::session::Trial, tracks_markers: bool) -> NodePlan {
    let crutch = with_crutches(s, t);
    let model = ModelSpec::of(s, Some(t));
    let deps = if crutch {
        vec![
            node("ik_crutch", &t.name),
            node("sync", &t.name),
            node("events", &t.name),
            node("crutch_forces", &t.name),
            node("crutch_weld", super::weld::UNIT),
        ]
    } else {
        [
            vec![node("ik", &t.name), node("sync", &t.name), node("events", &t.name)],
            model.deps(),
        ]
        .concat()
    };
    let mut files = if crutch { vec![] } else { model.files(s) };
    if let Some(x) = &t.external_loads {
        let xml = s.resolve(x);
        if let Ok((_, Some(d))) = gait::reference::read_external_loads(&xml) {
            files.push(d);
        }
        files.push(xml);
    }
    NodePlan {
        unit: t.name.clone(),
        files,
        deps,
        config: section(&Config {
            track: s.file.track.clone(),
            feet: FootBodies::of(&s.file.id),
            model,
            crutches: crutch.then(|| s.file.crutches.crutch.iter().map(|c| c.name.clone()).collect()),
            external_loads: t.external_loads.clone(),
            ik: tracks_markers.then(|| s.file.ik.clone()),
        }),
    }
}

/// The model and the tracked cycle of a `track` node's plan: the IK coordinates (low-passed,
/// on the cycle's grid), the ground reactions (plates as `id` applies them, or the ExternalLoads
/// file) and, when a formulation tracks them, the markers.
pub(crate) fn load_reference(
    c: &Config,
    inp: &Inputs,
) -> Result<
    (
        gaitlab_body::Model,
        gaitlab_mocap::events::Cycle,
        gait::TrackingReference,
    ),
    StageError,
> {
    let trial = inp.unit();
    let cfg = &c.track;
    let crutch = c.crutches.is_some();
    let internal = |e: String| StageError::Internal(e);
    let model = if crutch {
        let path = inp.path(&node("crutch_weld", super::weld::UNIT), super::weld::WELDED_MODEL_FILE)?;
        gaitlab_opensim::load_model(&path.display().to_string())
            .map_err(|e| internal(format!("{}: {e}", path.display())))?
            .0
    } else {
        c.model.load(inp)?
    };
    let q = inp.table(&node(if crutch { "ik_crutch" } else { "ik" }, inp.unit()), "q")?;
    let time = q.require("time_s").map_err(|e| internal(e.to_string()))?.to_vec();
    let cols: Vec<Vec<f64>> = model
        .dof_names()
        .iter()
        .map(|d| {
            q.get(d)
                .map(|c| c.to_vec())
                .ok_or_else(|| StageError::input(format!("trial {trial}: ik has no coordinate '{d}' of the model")))
        })
        .collect::<Result<_, _>>()?;
    let (tmin, tmax) = (time[0], time[time.len() - 1]);
    let (cycle, grf) = match &c.external_loads {
        // an OpenSim ExternalLoads file covers every contact: the cycle from its stances
        Some(x) => {
            let xml = inp.file(x)?;
            let all = gait::external_loads_grf(
                &model,
                &xml,
                None,
                f64::NEG_INFINITY,
                f64::INFINITY,
                &gait::LoadOptions::default(),
            )
            .map_err(|e| StageError::input(format!("trial {trial} ({}): {e}", xml.display())))?;
            let (body, a, b) = gait::stance_cycle(&all, tmin, tmax).ok_or_else(|| {
                StageError::input(format!(
                    "trial {}: no two stance onsets of one foot in {} within the coordinates' {tmin:.3}-{tmax:.3} s",
                    trial,
                    xml.display()
                ))
            })?;
            let c = gaitlab_mocap::events::Cycle {
                side: body,
                start_s: a,
                end_s: b,
            };
            (c, all)
        }
        None => {
            let ev = inp.json(&node("events", inp.unit()), "events")?;
            let events: Vec<Event> =
                serde_json::from_value(ev["events"].clone()).map_err(|e| internal(e.to_string()))?;
            let cycle = gaitlab_mocap::events::measured_cycle(&events, &cfg.side, tmin, tmax).ok_or_else(|| {
                    StageError::input(format!(
                        "trial {}: no gait cycle (consecutive {} foot strikes in {tmin:.3}-{tmax:.3} s) with every foot contact on a force plate; {} events",
                        trial,
                        if cfg.side.eq_ignore_ascii_case("any") { "same-side".to_string() } else { cfg.side.clone() },
                        events.len()
                    ))
                })?;
            let (t0, t1) = (cycle.start_s, cycle.end_s);
            // the feet's plates (crutch walks: with the crutch loads removed) and the crutch tips
            let cf = node("crutch_forces", inp.unit());
            let plates = if crutch {
                inp.table(&cf, "foot_plates")?
            } else {
                inp.table(&node("sync", inp.unit()), "forceplates")?
            };
            let plates = PlateData::from_table(&plates).map_err(|e| internal(e.to_string()))?;
            let (defs, series, _) = super::id::plate_loads(c.model.vertical_axis, &c.feet, &plates, &events, None);
            let mut grf = foot_grfs(&defs, &series, t0, t1, gait::LoadOptions::default().stance_threshold_n);
            if let Some(names) = &c.crutches {
                grf.extend(crutch_grfs(names, &c.model, &inp.table(&cf, "crutch_forces")?, t0, t1)?);
            }
            (cycle, grf)
        }
    };
    let (t0, t1) = (cycle.start_s, cycle.end_s);
    let (grid, dof_names, qg) = gait::coordinates_on_grid(&model, &time, &cols, t0, t1, cfg.lowpass_hz)
        .map_err(|e| StageError::input(format!("trial {trial}: {e}")))?;
    let formulation = cfg.formulation.get();
    let study = cfg.study.get();
    let markers = if std::iter::once(&formulation)
        .chain(&study)
        .any(|f| f.tracked == gait::Tracked::Markers)
    {
        let md = MarkerData::from_table(&inp.table(&node("sync", inp.unit()), "markers")?)
            .map_err(|e| internal(e.to_string()))?;
        let ik =
            c.ik.as_ref()
                .ok_or_else(|| internal("markers tracked without [ik] weights".into()))?;
        Some(marker_reference(ik, &c.model, &md, &model, &grid))
    } else {
        None
    };
    let reference = gait::TrackingReference {
        time: grid,
        dof_names,
        q: qg,
        markers,
        grf,
    };
    Ok((model, cycle, reference))
}

impl StageDef<Session> for Track {
    fn name(&self) -> &'static str {
        "track"
    }
    fn version(&self) -> u32 {
        // 2: exact marker Hessian, IK-weighted markers, C³ splines, case-1 residual curvature
        2
    }
    fn about(&self) -> &'static str {
        "dynamically consistent tracking of one measured gait cycle (direct collocation, D2 default)"
    }
    fn code(&self) -> std::collections::BTreeMap<String, String> {
        super::code!()
    }
    fn plan(&self, s: &Session) -> Result<Vec<NodePlan>, String> {
        let cfg = &s.file.track;
        if !(cfg.enabled && s.file.ik.enabled && s.file.id.enabled) {
            return Ok(vec![]);
        }
        for n in &cfg.trials {
            match s.trial(n) {
                Some(t) if t.kind == TrialKind::Walk => {}
                _ => return Err(format!("[track] trials: '{n}' is not a walking trial of the session")),
            }
        }
        let tracks_markers = std::iter::once(cfg.formulation.get())
            .chain(cfg.study.get())
            .any(|f| f.tracked == gait::Tracked::Markers);
        if !["any", "left", "right"].contains(&cfg.side.to_lowercase().as_str()) {
            return Err(format!("[track] side: '{}' is not left, right or any", cfg.side));
        }
        Ok(tracked_trials(s)?
            .into_iter()
            .map(|t| trial_plan(s, t, tracks_markers))
            .collect())
    }

    fn run(&self, inp: &Inputs) -> Result<Outputs, StageError> {
        let c: Config = inp.config_as()?;
        let trial = inp.unit();
        let cfg = &c.track;
        let (model, cycle, reference) = load_reference(&c, inp)?;
        let internal = |e: String| StageError::Internal(e);
        let (t0, t1) = (cycle.start_s, cycle.end_s);
        let formulation = cfg.formulation.get();
        let study = cfg.study.get();
        let tc = gait::TrackConfig {
            formulation,
            reduction: cfg.residual_reduction.get(),
            intervals: cfg.intervals,
            max_iter: cfg.max_iterations,
            max_wall_time_s: cfg.max_wall_time_s,
            threads: cfg.threads.max(1),
            transcription: cfg.transcription.get(),
            print_level: cfg.solver_print_level,
            residual_curvature: cfg.residual_curvature.get(),
            ..gait::TrackConfig::default()
        };
        let r = gait::track(&model, &reference, &tc).map_err(|e| StageError::input(format!("trial {trial}: {e}")))?;
        if !r.converged {
            return Err(StageError::Failed(format!(
                "trial {}: {} tracking of {t0:.3}-{t1:.3} s: {} after {} iterations ({:.1} s); nothing cached",
                trial, r.formulation, r.status, r.iterations, r.solve_s
            )));
        }
        let mut out = Outputs::new();
        out.table(
            "solution",
            gait::solution_table(&r).map_err(|e| internal(e.to_string()))?,
        );
        let mut summary = gait::summary_json(&r);
        summary["cycle"] = serde_json::json!({ "side": cycle.side, "start_s": t0, "end_s": t1 });
        summary["grf_bodies"] = serde_json::json!(r.grf_bodies);
        summary["n_dof"] = serde_json::json!(model.ndof());
        summary["threads"] = serde_json::json!(tc.threads);
        out.json("summary", summary);
        if !study.is_empty() {
            let case = format!(
                "trial {}, {} {t0:.4}–{t1:.4} s, {} DOF, {} intervals, {} reduction",
                trial,
                cycle.side,
                model.ndof(),
                tc.intervals,
                cfg.residual_reduction.as_str()
            );
            // the configured formulation was solved above with the same settings: reuse it
            let others: Vec<gait::Formulation> = study.iter().copied().filter(|f| *f != formulation).collect();
            let solved = gait::formulation_study(&model, &reference, &tc, &others, &case, |_| {})
                .map_err(|e| StageError::input(format!("trial {trial}: study: {e}")))?;
            let mut rest = solved.results.into_iter();
            let st = gait::FormulationStudy {
                case,
                results: study
                    .iter()
                    .map(|f| {
                        if *f == formulation {
                            r.clone()
                        } else {
                            rest.next().expect("one result per formulation")
                        }
                    })
                    .collect(),
            };
            out.file("formulation_study.md", st.markdown().into_bytes());
            out.json("formulation_study", st.json());
        }
        out.note(format!(
            "trial {}: {} {}-{:.3}-{:.3} s converged in {} iterations, {:.1} s; residual RMS reduced {:.1} %",
            trial,
            r.formulation,
            cycle.side,
            t0,
            t1,
            r.iterations,
            r.solve_s,
            r.mean_reduction_percent()
        ));
        Ok(out)
    }
}

// ---- the stage's settings (`[track]` of the session) ----

/// Dynamically consistent tracking (METHODS P4.1) of one gait cycle per walking trial: the
/// `ik` coordinates and the plate wrenches `id` applies, on the session model.
#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct TrackStageConfig {
    /// Run the `track` stage (needs `[ik]` and `[id]` enabled).
    #[serde(default)]
    pub enabled: bool,
    /// `A1` … `D2` (METHODS P4.1); D2 (coordinates + ground reactions, jerk controls) default.
    #[serde(default = "d2")]
    pub formulation: FormulationName,
    /// Residual tolerance: `full` (±5 % of the experimental residual RMS) or `half` (±50 %).
    #[serde(default = "full")]
    pub residual_reduction: ReductionName,
    /// Mesh intervals over the cycle (nodes = intervals + 1).
    #[serde(default = "fifty")]
    pub intervals: usize,
    /// Low-pass cut-off (Hz) of the IK coordinates before tracking (0 = none).
    #[serde(default = "six_hz")]
    pub lowpass_hz: f64,
    /// Side whose consecutive foot strikes bound the cycle: `right`, `left` or `any` (the
    /// earliest cycle whose every foot contact is on a plate).
    #[serde(default = "any_side")]
    pub side: String,
    /// Walking trials to track (empty: every walking trial without crutches).
    #[serde(default)]
    pub trials: Vec<String>,
    /// Interior-point iteration limit and wall-time limit (s, 0 = none).
    #[serde(default = "thousand")]
    pub max_iterations: usize,
    #[serde(default)]
    pub max_wall_time_s: f64,
    /// Threads evaluating the collocation blocks of one solve (results are bit-identical for
    /// any count; trials already run in parallel, so 1 unless few trials are tracked).
    #[serde(default = "one_thread")]
    pub threads: usize,
    /// Collocation scheme: `trapezoidal` (default) or `hermite-simpson` (separated form,
    /// midpoint controls free).
    #[serde(default = "trapezoidal")]
    pub transcription: TranscriptionName,
    /// Curvature of the residual constraint in the solver's Hessian: `auto` (dropped for B2
    /// and D2, exact for the other formulations), `exact` or `dropped`.
    #[serde(default = "auto")]
    pub residual_curvature: CurvatureName,
    /// Formulation study (METHODS P4.1) on the same cycle after the main solve: `all` or a
    /// comma-separated list (`B2,D2`); empty = none. Writes `formulation_study.md|json` (the
    /// thesis' Tables 4.2–4.5 layout); a formulation that fails is reported, not fatal.
    #[serde(default)]
    pub study: StudyList,
    /// Print the interior-point solver's iteration log to stderr (0 = quiet, 5 = per iteration).
    #[serde(default)]
    pub solver_print_level: u8,
}

fn auto() -> CurvatureName {
    CurvatureName("auto".into())
}

fn trapezoidal() -> TranscriptionName {
    TranscriptionName("trapezoidal".into())
}

fn one_thread() -> usize {
    1
}

fn d2() -> FormulationName {
    FormulationName("D2".into())
}

fn full() -> ReductionName {
    ReductionName("full".into())
}

fn fifty() -> usize {
    50
}

fn six_hz() -> f64 {
    6.0
}

fn any_side() -> String {
    "any".into()
}

fn thousand() -> usize {
    1000
}

impl Default for TrackStageConfig {
    fn default() -> Self {
        toml::from_str("").expect("defaults")
    }
}

/// A `[track]` choice: kept as the user wrote it (so keys and messages show that), checked when
/// the session is read (a bad value is an error naming the file, line and key) and handed to
/// the stage as the science crate's type by `get`.
macro_rules! checked_name {
    ($(#[$doc:meta])* $name:ident, $ty:ty, $parse:path) => {
        $(#[$doc])*
        #[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
        #[serde(try_from = "String", into = "String")]
        pub struct $name(String);

        impl TryFrom<String> for $name {
            type Error = String;
            fn try_from(s: String) -> Result<Self, String> {
                $parse(&s).map(|_| $name(s)).map_err(|e| e.to_string())
            }
        }

        impl From<$name> for String {
            fn from(v: $name) -> String {
                v.0
            }
        }

        impl $name {
            /// The parsed value (checked when the session was read).
            pub fn get(&self) -> $ty {
                $parse(&self.0).expect("checked when the session was read")
            }
            pub fn as_str(&self) -> &str {
                &self.0
            }
        }
    };
}

checked_name!(
    /// `A1` … `D2`.
    FormulationName,
    gaitlab_gait::Formulation,
    gaitlab_gait::Formulation::parse
);
checked_name!(
    /// `full` or `half`.
    ReductionName,
    gaitlab_gait::Reduction,
    gaitlab_gait::Reduction::parse
);
checked_name!(
    /// `trapezoidal` or `hermite-simpson`.
    TranscriptionName,
    gaitlab_gait::Transcription,
    gaitlab_gait::parse_transcription
);
checked_name!(
    /// `auto`, `exact` or `dropped`.
    CurvatureName,
    gaitlab_gait::ResidualCurvature,
    gaitlab_gait::ResidualCurvature::parse
);
checked_name!(
    /// `all`, a comma-separated list of formulations, or empty.
    StudyList,
    Vec<gaitlab_gait::Formulation>,
    gaitlab_gait::parse_formulations
);

impl Default for StudyList {
    fn default() -> Self {
        StudyList(String::new())
    }
}
