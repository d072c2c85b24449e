//! Automatic marker registration: markers the model does not have are attached to the body
//! they move with and their offsets fitted, so that IK runs on any marker set (as
//! AddBiomechanics does).
//!
//! Input: a (scaled) model whose *landmark* markers are already placed for the subject (for
//! instance by [`crate::scale::place_markers`] on the static trial), the static trial, zero or
//! more walking (or any moving) trials, and the landmark correspondence: pairs (model marker,
//! capture label) for the markers the model has. Every other capture label is a candidate.
//!
//! Method:
//!
//! 1. **Body poses.** Per trial, IK ([`IkSolver`], Levenberg–Marquardt, warm-started frame to
//!    frame from the model's default pose) with the landmarks only (their own weights, plus
//!    [`RegisterOptions::coordinate_tasks`]), on at most
//!    [`RegisterOptions::max_frames_per_trial`] evenly spaced frames; a frame is used when every
//!    landmark the trial has is present in it. A trial needs at least 3 landmarks.
//! 2. **Which body.** The candidate bodies are the *tracked* ones: a body that carries a
//!    landmark or has a descendant that does (the others, e.g. arms without landmarks, keep
//!    their default joint angles in the IK, so they would tie with their parent). For each
//!    candidate label and tracked body, the label's lab positions are expressed in the body
//!    frame over every used frame where the label is present (static and walking); its
//!    *spread* on that body is the RMS distance from their mean. The label goes to the body of
//!    smallest spread. When the runner-up is within [`RegisterOptions::ambiguity_margin_m`]
//!    (a marker near a joint, or a joint the trials hardly move), the choice is the body of
//!    smallest spread over the walking frames alone (the static frames, one pose, do not tell
//!    bodies apart). When several are within [`RegisterOptions::tie_m`] of that too, the
//!    trials cannot tell them apart — the IK does not move them relative to each other where
//!    the marker is (a joint held by a coordinate task, or a marker on a joint's centre) — and
//!    the marker goes, by convention, to the heaviest: the main segment of the group (with
//!    subtalar and MTP held, the calcaneus for every foot marker, as in OpenSim's gait
//!    models). The choice does not change an IK that holds those joints too; register with
//!    them free if the final IK frees them. The report says which rule decided, with figures.
//! 3. **Offset.** The mean of the label's body-frame positions over the static frames.
//! 4. **Second pass** (optional, [`RegisterOptions::second_pass`]): IK again on the same
//!    frames with the landmarks and the registered markers (weight
//!    [`RegisterOptions::registered_weight`]) at their offsets. Each marker's offset, residual
//!    and flags are then re-fitted from an IK *without* it (leave one out, warm-started from
//!    the full IK), so that a marker cannot hide how it moves by dragging its body. Markers
//!    that come out flagged are left out of the next round's IK until the flagged set stops
//!    changing (at most 3 rounds); the report lists them. The bodies stay those of step 2 (in
//!    an IK with the marker, it pulls its own body towards it). The second pass helps where
//!    the landmarks leave a joint undetermined in the walking trials (with pelvis, heel and
//!    toe landmarks only, the rotation of the leg about the hip–foot line): the other markers
//!    of the cluster fix it, and the residual then measures how the marker moves on its body
//!    rather than the error of the landmark-only poses. It costs one IK per registered marker
//!    and round (subject01, 23 markers, 111 frames: about 2.5 s against 0.1 s for one pass).
//! 5. **Residual and flags.** Residual = RMS distance of the body-frame positions from the
//!    offset over all used frames. A marker is flagged "moved on its body" when its residual
//!    exceeds [`RegisterOptions::moved_residual_m`] or its mean body-frame position in the
//!    walking trials is more than [`RegisterOptions::moved_shift_m`] from its static offset.
//!
//! Unregistered (reported with why): labels missing in the static trial, labels in fewer than
//! [`RegisterOptions::min_walking_frames`] walking frames (the static trial alone does not move,
//! so it cannot tell bodies apart: with no walking trial nothing is registered), and labels
//! whose smallest spread exceeds [`RegisterOptions::max_spread_m`].
//!
//! Output: the model with the landmarks renamed to their capture labels and the registered
//! markers added (name = capture label, `fixed = false`), so IK runs on the capture's own
//! names; other model markers are kept. A capture label that equals the name of a model
//! marker which is not a landmark is an error.

use crate::error::{FitError, Result};
use crate::ik::{CoordinateTarget, CoordinateTask, IkOptions, IkSolver, MarkerFrames, MarkerTask};
use gaitlab_body::{forward_kinematics, MarkerDef, Model, ModelDef, Workspace};
use nalgebra::{Matrix3, Vector3};
use serde::Serialize;
use std::collections::BTreeSet;

/// A marker the model has (`model_marker`), the label that names it in the trials, and its
/// IK weight.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Landmark {
    pub model_marker: String,
    pub label: String,
    pub weight: f64,
}

impl Landmark {
    /// Weight 1.
    pub fn new(model_marker: &str, label: &str) -> Self {
        Landmark {
            model_marker: model_marker.into(),
            label: label.into(),
            weight: 1.0,
        }
    }
    pub fn with_weight(mut self, weight: f64) -> Self {
        self.weight = weight;
        self
    }
}

/// Settings of [`register`].
#[derive(Debug, Clone, PartialEq)]
pub struct RegisterOptions {
    /// Frames per trial used (evenly spaced); the whole trial when it has fewer.
    pub max_frames_per_trial: usize,
    /// Walking frames a label needs to be registered.
    pub min_walking_frames: usize,
    /// Runner-up spread closer than this to the best: resolved by the walking spread.
    pub ambiguity_margin_m: f64,
    /// Walking spreads closer than this: the trials cannot tell the bodies apart (the heaviest
    /// is taken).
    pub tie_m: f64,
    /// Smallest spread above this: unregistered.
    pub max_spread_m: f64,
    /// Residual above this: flagged as moving on its body.
    pub moved_residual_m: f64,
    /// Static offset vs walking mean further apart than this: flagged.
    pub moved_shift_m: f64,
    /// Re-fit offsets and residuals after IK with the registered markers.
    pub second_pass: bool,
    /// IK weight of the registered markers in the second pass (landmarks: their own).
    pub registered_weight: f64,
    /// Coordinate tasks of every IK (fixed targets: [`CoordinateTarget::Default`] or
    /// [`CoordinateTarget::Value`]), e.g. joints the final IK holds.
    pub coordinate_tasks: Vec<CoordinateTask>,
    pub ik: IkOptions,
}

impl Default for RegisterOptions {
    fn default() -> Self {
        RegisterOptions {
            max_frames_per_trial: 60,
            min_walking_frames: 10,
            ambiguity_margin_m: 0.003,
            tie_m: 0.0005,
            max_spread_m: 0.04,
            moved_residual_m: 0.015,
            moved_shift_m: 0.015,
            second_pass: true,
            registered_weight: 1.0,
            coordinate_tasks: vec![],
            ik: IkOptions::default(),
        }
    }
}

/// A registered marker.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RegisteredMarker {
    pub label: String,
    pub body: String,
    /// Position in the body frame (m).
    pub offset_m: [f64; 3],
    /// RMS distance of its body-frame positions from the offset over all used frames (m);
    /// with the second pass, on the poses of an IK without the marker.
    pub residual_m: f64,
    /// The same over the walking frames only.
    pub walking_residual_m: f64,
    /// Distance of the walking mean from the static offset (m).
    pub static_walking_shift_m: f64,
    /// Spread on its body in the assignment step (landmark-only poses, m).
    pub spread_m: f64,
    /// Frames in which the label is present, among the used ones.
    pub frames_static: usize,
    pub frames_walking: usize,
    /// The other body of smallest spread in the assignment step, and that spread (m).
    pub runner_up: Option<String>,
    pub runner_up_spread_m: Option<f64>,
    /// How an ambiguous assignment was resolved.
    pub ambiguity: Option<String>,
    /// Moves on its body (see `why`).
    pub flagged: bool,
    pub why: Vec<String>,
}

/// A candidate label that was not registered.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct UnregisteredMarker {
    pub label: String,
    pub why: String,
    pub best_body: Option<String>,
    pub best_spread_m: Option<f64>,
}

/// IK fit of a landmark in the final pass.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct LandmarkFit {
    pub model_marker: String,
    pub label: String,
    pub body: String,
    /// RMS IK marker error over the used static and walking frames (None: no such frame),
    /// and the largest (m).
    pub static_rms_m: Option<f64>,
    pub walking_rms_m: Option<f64>,
    pub max_m: f64,
    pub frames_static: usize,
    pub frames_walking: usize,
}

/// The registration report.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Registration {
    pub markers: Vec<RegisteredMarker>,
    pub unregistered: Vec<UnregisteredMarker>,
    pub landmarks: Vec<LandmarkFit>,
    /// Bodies without landmarks on them or below them (not candidates).
    pub untracked_bodies: Vec<String>,
    /// Frames used (static, walking summed over the trials).
    pub frames_static: usize,
    pub frames_walking: usize,
    pub second_pass: bool,
    /// Registered markers left out of the final IK of the second pass (flagged ones).
    pub left_out_of_second_pass: Vec<String>,
    pub wall_s: f64,
}

impl Registration {
    /// The registered marker of `label`.
    pub fn marker(&self, label: &str) -> Option<&RegisteredMarker> {
        self.markers.iter().find(|m| m.label == label)
    }
}

/// `data` with the landmark labels renamed to their model markers (for scaling and marker
/// placement, which look markers up by model name).
pub fn with_model_names(data: &MarkerFrames, landmarks: &[Landmark]) -> MarkerFrames {
    let mut d = data.clone();
    for n in d.names.iter_mut() {
        if let Some(l) = landmarks.iter().find(|l| &l.label == n) {
            *n = l.model_marker.clone();
        }
    }
    d
}

/// An IK task: the model marker and the capture label it follows.
#[derive(Debug, Clone)]
struct Task {
    marker: String,
    label: String,
    weight: f64,
    /// Landmarks come first in a task list and decide which frames are used.
    landmark: bool,
}

/// Body poses of the used frames of one trial.
struct Poses {
    /// Index into the trial list (0 = static).
    trial: usize,
    frames: Vec<usize>,
    /// `[used frame][body]`: body-to-ground rotation and origin.
    rot: Vec<Vec<Matrix3<f64>>>,
    pos: Vec<Vec<Vector3<f64>>>,
    /// Task labels present in the trial and their IK errors `[used frame][task]` (m).
    labels: Vec<String>,
    errors: Vec<Vec<f64>>,
    /// Generalised coordinates per used frame.
    q: Vec<Vec<f64>>,
}

/// Count, sum and sum of squared norms of body-frame positions.
#[derive(Debug, Clone, Copy)]
struct Acc {
    n: usize,
    sum: Vector3<f64>,
    sq: f64,
}

impl Acc {
    fn new() -> Self {
        Acc {
            n: 0,
            sum: Vector3::zeros(),
            sq: 0.0,
        }
    }
    fn add(&mut self, x: &Vector3<f64>) {
        self.n += 1;
        self.sum += x;
        self.sq += x.norm_squared();
    }
    fn merged(&self, o: &Acc) -> Acc {
        Acc {
            n: self.n + o.n,
            sum: self.sum + o.sum,
            sq: self.sq + o.sq,
        }
    }
    fn mean(&self) -> Vector3<f64> {
        self.sum / self.n.max(1) as f64
    }
    /// RMS distance from `o`.
    fn rms_from(&self, o: &Vector3<f64>) -> f64 {
        if self.n == 0 {
            return f64::NAN;
        }
        let n = self.n as f64;
        (self.sq / n - 2.0 * o.dot(&self.sum) / n + o.norm_squared())
            .max(0.0)
            .sqrt()
    }
    /// RMS distance from the mean.
    fn spread(&self) -> f64 {
        self.rms_from(&self.mean())
    }
}

/// (static, walking) statistics of one label, per body.
type Stats = Vec<(Acc, Acc)>;

fn finite(p: &Vector3<f64>) -> bool {
    p.iter().all(|v| v.is_finite())
}

/// Register every non-landmark label of the trials on `def` (see the module docs). Returns
/// the model with the landmarks renamed to their labels and the registered markers added, and
/// the report. Errors (one line) name the marker, label or file at fault.
pub fn register(
    def: &ModelDef,
    static_trial: &MarkerFrames,
    walking: &[MarkerFrames],
    landmarks: &[Landmark],
    opts: &RegisterOptions,
) -> Result<(ModelDef, Registration)> {
    let t0 = std::time::Instant::now();
    let model = Model::new(def.clone()).map_err(|e| FitError::model(&static_trial.source, e))?;
    check_landmarks(&model, static_trial, landmarks)?;
    if !(opts.registered_weight > 0.0 && opts.registered_weight.is_finite()) {
        return Err(FitError::data(
            &static_trial.source,
            "registered_weight",
            format!("{} is not a positive number", opts.registered_weight),
        ));
    }
    let trials: Vec<&MarkerFrames> = std::iter::once(static_trial).chain(walking).collect();
    let tasks: Vec<Task> = landmarks
        .iter()
        .map(|l| Task {
            marker: l.model_marker.clone(),
            label: l.label.clone(),
            weight: l.weight,
            landmark: true,
        })
        .collect();
    let poses = solve_trials(&model, &trials, &tasks, opts, None)?;
    let tracked = tracked_bodies(&model, landmarks);
    let mut markers = vec![];
    let mut unregistered = vec![];
    for label in candidate_labels(&trials, landmarks) {
        let st = body_frame_stats(&model, &poses, &trials, &label);
        match assign(&model, &label, &st, &tracked, opts) {
            Ok(mut m) => {
                refit(&model, &mut m, &st, opts);
                markers.push(m);
            }
            Err(u) => unregistered.push(u),
        }
    }
    let mut out = output_def(def, landmarks, &markers, &static_trial.source)?;
    let (mut final_model, mut final_tasks, mut final_poses) = (model, tasks, poses);
    let mut left_out = vec![];
    if opts.second_pass && !markers.is_empty() {
        let sp = second_pass(def, landmarks, &mut markers, &trials, opts, &static_trial.source)?;
        (out, final_model, final_tasks, final_poses, left_out) = sp;
    }
    let landmark_fits = landmark_fits(&final_model, &final_tasks, landmarks, &final_poses);
    let count = |walk: bool| -> usize {
        final_poses
            .iter()
            .filter(|p| (p.trial > 0) == walk)
            .map(|p| p.frames.len())
            .sum()
    };
    let report = Registration {
        markers,
        unregistered,
        landmarks: landmark_fits,
        untracked_bodies: (0..final_model.n_bodies())
            .filter(|&b| !tracked[b])
            .map(|b| final_model.body(b).name.clone())
            .collect(),
        frames_static: count(false),
        frames_walking: count(true),
        second_pass: opts.second_pass,
        left_out_of_second_pass: left_out,
        wall_s: t0.elapsed().as_secs_f64(),
    };
    Ok((out, report))
}

/// The outcome of the second pass: the output model, the model, tasks and poses of its last
/// IK, and the markers left out of that IK.
type SecondPass = (ModelDef, Model, Vec<Task>, Vec<Poses>, Vec<String>);

/// Step 4: IK with the landmarks and the registered markers; each marker's offset, residual
/// and flags come from an IK without it (leave one out, warm-started from the full IK), so that
/// a marker cannot hide its motion by dragging its body. Markers that come out flagged are
/// left out of the next round, until the flagged set no longer changes (at most 3 rounds).
fn second_pass(
    def: &ModelDef,
    landmarks: &[Landmark],
    markers: &mut [RegisteredMarker],
    trials: &[&MarkerFrames],
    opts: &RegisterOptions,
    src: &std::path::Path,
) -> Result<SecondPass> {
    let mut left_out: Vec<String> = vec![];
    for round in 0..3 {
        let out = output_def(def, landmarks, markers, src)?;
        let model = Model::new(out).map_err(|e| FitError::model(src, e))?;
        let tasks = second_pass_tasks(landmarks, markers, &left_out, opts);
        let poses = solve_trials(&model, trials, &tasks, opts, None)?;
        for m in markers.iter_mut() {
            let st = if left_out.contains(&m.label) {
                body_frame_stats(&model, &poses, trials, &m.label)
            } else {
                let without: Vec<Task> = tasks.iter().filter(|t| t.label != m.label).cloned().collect();
                let loo = solve_trials(&model, trials, &without, opts, Some(&poses))?;
                body_frame_stats(&model, &loo, trials, &m.label)
            };
            refit(&model, m, &st, opts);
        }
        let flagged: Vec<String> = markers.iter().filter(|m| m.flagged).map(|m| m.label.clone()).collect();
        if flagged == left_out || round == 2 {
            let out = output_def(def, landmarks, markers, src)?;
            return Ok((out, model, tasks, poses, left_out));
        }
        left_out = flagged;
    }
    unreachable!("the last round returns")
}

/// Tasks of the second pass: the landmarks (by label) and the registered markers not left out.
fn second_pass_tasks(
    landmarks: &[Landmark],
    markers: &[RegisteredMarker],
    left_out: &[String],
    opts: &RegisterOptions,
) -> Vec<Task> {
    landmarks
        .iter()
        .map(|l| (l.label.clone(), l.weight, true))
        .chain(
            markers
                .iter()
                .filter(|m| !left_out.contains(&m.label))
                .map(|m| (m.label.clone(), opts.registered_weight, false)),
        )
        .map(|(label, weight, landmark)| Task {
            marker: label.clone(),
            label,
            weight,
            landmark,
        })
        .collect()
}

/// Every landmark names a model marker and a label of the static trial, each once, with a
/// positive weight.
fn check_landmarks(model: &Model, static_trial: &MarkerFrames, landmarks: &[Landmark]) -> Result<()> {
    let mut markers = BTreeSet::new();
    let mut labels = BTreeSet::new();
    for l in landmarks {
        if model.marker_index(&l.model_marker).is_none() {
            return Err(FitError::data(
                &static_trial.source,
                &l.model_marker,
                format!("landmark is not a marker of model '{}'", model.name()),
            ));
        }
        if static_trial.index_of(&l.label).is_none() {
            return Err(FitError::data(
                &static_trial.source,
                &l.label,
                format!("label of landmark '{}' is not in the static trial", l.model_marker),
            ));
        }
        if !(l.weight > 0.0 && l.weight.is_finite()) {
            return Err(FitError::data(
                &static_trial.source,
                &l.label,
                format!("landmark weight {} is not a positive number", l.weight),
            ));
        }
        if !markers.insert(l.model_marker.as_str()) {
            return Err(FitError::data(
                &static_trial.source,
                &l.model_marker,
                "model marker is given as a landmark twice",
            ));
        }
        if !labels.insert(l.label.as_str()) {
            return Err(FitError::data(
                &static_trial.source,
                &l.label,
                "label is given as a landmark twice",
            ));
        }
    }
    Ok(())
}

/// Labels of all trials that are not landmarks, in first-seen order.
fn candidate_labels(trials: &[&MarkerFrames], landmarks: &[Landmark]) -> Vec<String> {
    let mut out: Vec<String> = vec![];
    for t in trials {
        for n in &t.names {
            if !landmarks.iter().any(|l| &l.label == n) && !out.contains(n) {
                out.push(n.clone());
            }
        }
    }
    out
}

/// Bodies that carry a landmark or have a descendant that does.
fn tracked_bodies(model: &Model, landmarks: &[Landmark]) -> Vec<bool> {
    let mut tracked = vec![false; model.n_bodies()];
    for l in landmarks {
        let mut b = model.marker_index(&l.model_marker).and_then(|i| model.marker(i).body);
        while let Some(i) = b {
            tracked[i] = true;
            b = model.parent(i);
        }
    }
    tracked
}

/// Evenly spaced frames of `data` (at most `max`) in which every given column is present.
fn used_frames(data: &MarkerFrames, cols: &[usize], max: usize) -> Vec<usize> {
    let n = data.xyz.len();
    let stride = n.div_ceil(max.max(1)).max(1);
    (0..n)
        .step_by(stride)
        .filter(|&f| cols.iter().all(|&c| finite(&data.xyz[f][c])))
        .collect()
}

/// IK of every trial with `tasks` (those whose label the trial has).
/// `warm`: poses of an IK on the same frames whose solutions start each frame.
fn solve_trials(
    model: &Model,
    trials: &[&MarkerFrames],
    tasks: &[Task],
    opts: &RegisterOptions,
    warm: Option<&[Poses]>,
) -> Result<Vec<Poses>> {
    trials
        .iter()
        .enumerate()
        .map(|(k, t)| solve_trial(model, k, t, tasks, opts, warm.map(|w| &w[k])))
        .collect()
}

fn solve_trial(
    model: &Model,
    trial: usize,
    data: &MarkerFrames,
    tasks: &[Task],
    opts: &RegisterOptions,
    warm: Option<&Poses>,
) -> Result<Poses> {
    let present: Vec<&Task> = tasks.iter().filter(|t| data.index_of(&t.label).is_some()).collect();
    let landmarks = present.iter().filter(|t| t.landmark).count();
    if landmarks < 3 {
        return Err(FitError::data(
            &data.source,
            "landmarks",
            format!(
                "only {} of the {} landmarks are in the trial; the body poses need at least 3",
                landmarks,
                tasks.iter().filter(|t| t.landmark).count()
            ),
        ));
    }
    let cols: Vec<usize> = present.iter().map(|t| data.index_of(&t.label).unwrap()).collect();
    let mtasks: Vec<MarkerTask> = present
        .iter()
        .map(|t| MarkerTask {
            name: t.marker.clone(),
            weight: t.weight,
        })
        .collect();
    let solver = IkSolver::new(model, &mtasks, &opts.coordinate_tasks, opts.ik)
        .map_err(|e| FitError::data(&data.source, "model", e))?;
    let coord_targets = coordinate_targets(model, &opts.coordinate_tasks, &data.source)?;
    // the landmarks decide which frames are used; registered markers may have gaps
    let frames = used_frames(data, &cols[..landmarks], opts.max_frames_per_trial);
    if frames.is_empty() {
        return Err(FitError::data(
            &data.source,
            "landmarks",
            "no frame has every landmark of the trial",
        ));
    }
    let mut s = solver.scratch();
    let mut ws = Workspace::<f64>::new(model);
    let mut q = model.default_q();
    let mut out = Poses {
        trial,
        frames: frames.clone(),
        rot: vec![],
        pos: vec![],
        labels: present.iter().map(|t| t.label.clone()).collect(),
        errors: vec![],
        q: vec![],
    };
    debug_assert!(warm.is_none_or(|w| w.frames == frames), "warm start on other frames");
    for (k, &f) in frames.iter().enumerate() {
        if let Some(w) = warm {
            q.copy_from_slice(&w.q[k]);
        }
        let targets = solver.frame_targets(data, &cols, f);
        let fit = solver.solve(&mut s, &mut q, &targets, &coord_targets);
        if q.iter().any(|v| !v.is_finite()) {
            return Err(FitError::Numeric(format!(
                "{}: IK diverged at t = {}",
                data.source.display(),
                data.times[f]
            )));
        }
        forward_kinematics(model, &mut ws, &q);
        out.rot
            .push((0..model.n_bodies()).map(|b| ws.body_rotation(b)).collect());
        out.pos
            .push((0..model.n_bodies()).map(|b| ws.body_position(b)).collect());
        out.errors.push(fit.marker_error);
        out.q.push(q.clone());
    }
    Ok(out)
}

/// Fixed targets of the coordinate tasks (model units).
fn coordinate_targets(model: &Model, tasks: &[CoordinateTask], source: &std::path::Path) -> Result<Vec<f64>> {
    tasks
        .iter()
        .map(|c| match &c.target {
            CoordinateTarget::Value(v) => Ok(*v),
            CoordinateTarget::Default => model
                .coordinate_index(&c.name)
                .map(|i| model.coordinate(i).def.default_value)
                .ok_or_else(|| FitError::data(source, &c.name, "coordinate task: not a coordinate of the model")),
            CoordinateTarget::Trajectory(_) => Err(FitError::data(
                source,
                &c.name,
                "coordinate task: registration takes fixed targets only (default or value)",
            )),
        })
        .collect()
}

/// Body-frame statistics of `label` on every body over the used frames.
fn body_frame_stats(model: &Model, poses: &[Poses], trials: &[&MarkerFrames], label: &str) -> Stats {
    let mut st: Stats = vec![(Acc::new(), Acc::new()); model.n_bodies()];
    for p in poses {
        let data = trials[p.trial];
        let Some(c) = data.index_of(label) else {
            continue;
        };
        for (k, &f) in p.frames.iter().enumerate() {
            let x = data.xyz[f][c];
            if !finite(&x) {
                continue;
            }
            for (b, acc) in st.iter_mut().enumerate() {
                let local = p.rot[k][b].transpose() * (x - p.pos[k][b]);
                if p.trial == 0 {
                    acc.0.add(&local);
                } else {
                    acc.1.add(&local);
                }
            }
        }
    }
    st
}

/// Step 2 of the method: the body `label` moves with, or why there is none.
fn assign(
    model: &Model,
    label: &str,
    st: &Stats,
    tracked: &[bool],
    opts: &RegisterOptions,
) -> std::result::Result<RegisteredMarker, UnregisteredMarker> {
    let unregistered = |why: String, best: Option<(usize, f64)>| UnregisteredMarker {
        label: label.into(),
        why,
        best_body: best.map(|(b, _)| model.body(b).name.clone()),
        best_spread_m: best.map(|(_, s)| s),
    };
    let (ns, nw) = (st[0].0.n, st[0].1.n);
    if ns == 0 {
        return Err(unregistered("missing in the static trial".into(), None));
    }
    if nw < opts.min_walking_frames {
        return Err(unregistered(
            format!(
                "in {nw} walking frames (fewer than {}): no motion to tell the body it moves with",
                opts.min_walking_frames
            ),
            None,
        ));
    }
    let mut ranked: Vec<(usize, f64)> = (0..st.len())
        .filter(|&b| tracked[b])
        .map(|b| (b, st[b].0.merged(&st[b].1).spread()))
        .collect();
    ranked.sort_by(|a, b| a.1.total_cmp(&b.1));
    let Some(&(mut best, best_spread)) = ranked.first() else {
        return Err(unregistered("the model has no tracked body".into(), None));
    };
    if best_spread > opts.max_spread_m {
        return Err(unregistered(
            format!(
                "spread {:.1} mm on every body (smallest: {}) is above {:.1} mm",
                1e3 * best_spread,
                model.body(best).name,
                1e3 * opts.max_spread_m
            ),
            Some((best, best_spread)),
        ));
    }
    // every body within the margin of the best is a contender
    let group: Vec<usize> = ranked
        .iter()
        .take_while(|r| r.1 - best_spread < opts.ambiguity_margin_m)
        .map(|r| r.0)
        .collect();
    let mut ambiguity = None;
    if group.len() > 1 {
        let (chosen, why) = resolve_ambiguity(model, st, &group, opts);
        best = chosen;
        ambiguity = Some(why);
    }
    let runner = ranked.iter().find(|r| r.0 != best).copied();
    let spread = st[best].0.merged(&st[best].1).spread();
    Ok(RegisteredMarker {
        label: label.into(),
        body: model.body(best).name.clone(),
        offset_m: [0.0; 3],
        residual_m: f64::NAN,
        walking_residual_m: f64::NAN,
        static_walking_shift_m: f64::NAN,
        spread_m: spread,
        frames_static: ns,
        frames_walking: nw,
        runner_up: runner.map(|(b, _)| model.body(b).name.clone()),
        runner_up_spread_m: runner.map(|(_, s)| s),
        ambiguity,
        flagged: false,
        why: vec![],
    })
}

/// Step 2, ambiguous case (`group`: the bodies within the margin, best first): the body of
/// smallest walking spread; when others are within [`RegisterOptions::tie_m`] of it too (the
/// trials do not move them relative to each other), the heaviest of those. Returns the body
/// and the reason for the report.
fn resolve_ambiguity(model: &Model, st: &Stats, group: &[usize], opts: &RegisterOptions) -> (usize, String) {
    let name = |i: usize| model.body(i).name.as_str();
    let list = |v: &[(usize, f64)]| -> String {
        v.iter()
            .map(|(b, x)| format!("{} {:.1}", name(*b), 1e3 * x))
            .collect::<Vec<_>>()
            .join(", ")
    };
    let all: Vec<(usize, f64)> = group.iter().map(|&b| (b, st[b].0.merged(&st[b].1).spread())).collect();
    let head = format!(
        "spreads within {:.1} mm (mm: {})",
        1e3 * opts.ambiguity_margin_m,
        list(&all)
    );
    let mut walking: Vec<(usize, f64)> = group.iter().map(|&b| (b, st[b].1.spread())).collect();
    walking.sort_by(|a, b| a.1.total_cmp(&b.1));
    let tied: Vec<usize> = walking
        .iter()
        .take_while(|w| w.1 - walking[0].1 < opts.tie_m)
        .map(|w| w.0)
        .collect();
    if tied.len() == 1 {
        let why = format!(
            "{head}; {} has the smallest walking spread (mm: {})",
            name(tied[0]),
            list(&walking)
        );
        return (tied[0], why);
    }
    // the trials cannot tell these apart: the main segment of the group that moves as one
    let heaviest = tied
        .iter()
        .copied()
        .max_by(|a, b| model.body(*a).mass.total_cmp(&model.body(*b).mass))
        .unwrap();
    let masses: Vec<(usize, f64)> = tied.iter().map(|&b| (b, model.body(b).mass)).collect();
    let why = format!(
        "{head}; walking spreads within {:.1} mm (the trials cannot tell {} apart: they do not move relative to each other where the marker is, as at their joint or with the joint held): the heaviest, {} (kg: {})",
        1e3 * opts.tie_m,
        tied.iter().map(|&b| name(b)).collect::<Vec<_>>().join(", "),
        name(heaviest),
        masses
            .iter()
            .map(|(b, m)| format!("{} {:.2}", name(*b), m))
            .collect::<Vec<_>>()
            .join(", ")
    );
    (heaviest, why)
}

/// Steps 3 and 5: offset from the static frames, residuals and flags on the marker's body.
fn refit(model: &Model, m: &mut RegisteredMarker, st: &Stats, opts: &RegisterOptions) {
    let b = model.body_index(&m.body).expect("registered on a model body");
    let (s, w) = (&st[b].0, &st[b].1);
    let offset = s.mean();
    m.offset_m = [offset.x, offset.y, offset.z];
    m.residual_m = s.merged(w).rms_from(&offset);
    m.walking_residual_m = w.rms_from(&offset);
    m.static_walking_shift_m = if w.n > 0 { (w.mean() - offset).norm() } else { f64::NAN };
    m.frames_static = s.n;
    m.frames_walking = w.n;
    m.why.clear();
    if m.residual_m > opts.moved_residual_m {
        m.why.push(format!(
            "residual {:.1} mm above {:.1} mm",
            1e3 * m.residual_m,
            1e3 * opts.moved_residual_m
        ));
    }
    if m.static_walking_shift_m > opts.moved_shift_m {
        m.why.push(format!(
            "walking mean {:.1} mm from the static offset (above {:.1} mm)",
            1e3 * m.static_walking_shift_m,
            1e3 * opts.moved_shift_m
        ));
    }
    m.flagged = !m.why.is_empty();
}

/// `def` with the landmarks renamed to their labels and the registered markers added.
fn output_def(
    def: &ModelDef,
    landmarks: &[Landmark],
    markers: &[RegisteredMarker],
    source: &std::path::Path,
) -> Result<ModelDef> {
    let mut d = def.clone();
    for m in d.markers.iter_mut() {
        if let Some(l) = landmarks.iter().find(|l| l.model_marker == m.name) {
            m.name = l.label.clone();
        }
    }
    for r in markers {
        d.markers.push(MarkerDef {
            name: r.label.clone(),
            body: r.body.clone(),
            offset: Vector3::from(r.offset_m),
            fixed: false,
        });
    }
    let mut seen = BTreeSet::new();
    for m in &d.markers {
        if !seen.insert(m.name.as_str()) {
            return Err(FitError::data(
                source,
                &m.name,
                "capture label is also the name of a model marker that is not a landmark",
            ));
        }
    }
    d.notes.push(format!(
        "markers registered (gaitlab-fit register): {} landmarks renamed to their labels, {} added",
        landmarks.len(),
        markers.len()
    ));
    Ok(d)
}

/// IK errors of the landmarks over the final poses.
fn landmark_fits(model: &Model, tasks: &[Task], landmarks: &[Landmark], poses: &[Poses]) -> Vec<LandmarkFit> {
    landmarks
        .iter()
        .zip(tasks)
        .map(|(l, t)| {
            // [static, walking]: sum of squares, count
            let (mut sq, mut n, mut mx) = ([0.0; 2], [0usize; 2], 0.0f64);
            for p in poses {
                let Some(k) = p.labels.iter().position(|x| x == &l.label) else {
                    continue;
                };
                let w = (p.trial > 0) as usize;
                for e in p.errors.iter().map(|e| e[k]).filter(|e| e.is_finite()) {
                    sq[w] += e * e;
                    n[w] += 1;
                    mx = mx.max(e);
                }
            }
            let rms = |w: usize| (n[w] > 0).then(|| (sq[w] / n[w] as f64).sqrt());
            let body = model
                .marker_index(&t.marker)
                .and_then(|i| model.marker(i).body)
                .map_or("ground".to_string(), |b| model.body(b).name.clone());
            LandmarkFit {
                model_marker: l.model_marker.clone(),
                label: l.label.clone(),
                body,
                static_rms_m: rms(0),
                walking_rms_m: rms(1),
                max_m: mx,
                frames_static: n[0],
                frames_walking: n[1],
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use gaitlab_body::{builtin, marker_positions};
    use std::f64::consts::PI;

    /// Extra markers of the synthetic subject: (name, body, offset); `slide` slides 3 cm along
    /// its body's y axis over the walk, `elbow` rides on an arm without landmarks.
    const EXTRA: [(&str, &str, [f64; 3]); 9] = [
        ("thigh_a", "femur_r", [0.06, -0.18, 0.07]),
        ("thigh_b", "femur_r", [0.07, -0.28, 0.02]),
        ("shank_a", "tibia_l", [0.04, -0.15, -0.05]),
        ("foot_a", "calcn_r", [0.12, 0.03, -0.03]),
        ("toe_a", "toes_l", [0.05, 0.015, 0.0]),
        ("sacrum", "pelvis", [-0.17, 0.04, 0.0]),
        ("head", "torso", [0.0, 0.65, 0.0]),
        ("slide", "femur_l", [0.06, -0.2, -0.07]),
        ("elbow", "humerus_r", [0.0, -0.28, 0.04]),
    ];
    const LANDMARKS: [&str; 16] = [
        "RASI", "LASI", "RPSI", "LPSI", "RKNE", "LKNE", "RANK", "LANK", "RHEE", "LHEE", "RTOE", "LTOE", "C7", "CLAV",
        "RSHO", "LSHO",
    ];
    /// Landmarks the walking trial lacks (as subject01's walk).
    const STATIC_ONLY: [&str; 4] = ["RKNE", "LKNE", "RANK", "LANK"];

    fn label(name: &str) -> String {
        if LANDMARKS.contains(&name) {
            format!("c.{name}")
        } else {
            name.to_string()
        }
    }

    /// Generalised coordinates at walking phase `ph` (rad); None: the static pose.
    fn pose(model: &Model, ph: Option<f64>, t: f64) -> Vec<f64> {
        let mut q = model.default_q();
        let mut set = |n: &str, v: f64| q[model.dof_index(n).unwrap()] = v;
        set("pelvis_tx", 0.3);
        set("pelvis_tz", 0.1);
        set("pelvis_rotation", 0.2);
        let Some(p) = ph else {
            set("knee_angle_r", 0.05);
            set("knee_angle_l", 0.05);
            return q;
        };
        let (s, c) = (p.sin(), p.cos());
        set("pelvis_tx", 0.3 + 1.2 * t);
        set("pelvis_tilt", 0.05 * s);
        set("pelvis_list", 0.05 * c);
        set("pelvis_rotation", 0.2 + 0.1 * s);
        set("lumbar_extension", 0.08 * c);
        set("lumbar_rotation", 0.1 * s);
        for (side, sg) in [("r", 1.0), ("l", -1.0)] {
            let (s, c) = (sg * s, sg * c);
            set(&format!("hip_flexion_{side}"), 0.1 + 0.35 * s);
            set(&format!("hip_adduction_{side}"), 0.08 * c);
            set(&format!("hip_rotation_{side}"), 0.1 * s);
            set(&format!("knee_angle_{side}"), 0.4 + 0.35 * c);
            set(&format!("ankle_angle_{side}"), 0.25 * (p + 1.0).sin() * sg);
            set(&format!("subtalar_angle_{side}"), 0.15 * s);
            set(&format!("mtp_angle_{side}"), 0.3 * c);
            set(&format!("arm_flex_{side}"), -0.4 * s);
            set(&format!("elbow_flex_{side}"), 0.5 + 0.3 * s);
        }
        q
    }

    /// Marker trajectories of the synthetic subject (`n` frames at 100 Hz), with uniform
    /// noise of ±1.5 mm per coordinate (a fixed linear congruential sequence).
    fn trial(model: &Model, walking: bool, n: usize) -> MarkerFrames {
        let mut seed: u64 = if walking { 7 } else { 3 };
        let mut noise = move || {
            seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            ((seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5) * 0.003
        };
        let mut ws = Workspace::<f64>::new(model);
        let mut pos = vec![Vector3::zeros(); model.n_markers()];
        let names: Vec<String> = model.marker_names().iter().map(|n| label(n)).collect();
        let mut xyz = vec![];
        for f in 0..n {
            let t = f as f64 / 100.0;
            let ph = walking.then(|| 2.0 * PI * f as f64 / n as f64);
            forward_kinematics(model, &mut ws, &pose(model, ph, t));
            marker_positions(model, &ws, &mut pos);
            if let Some(p) = ph {
                let i = model.marker_index("slide").unwrap();
                let b = model.marker(i).body.unwrap();
                pos[i] += ws.body_rotation(b) * Vector3::new(0.0, 0.03 * p.sin(), 0.0);
            }
            xyz.push(
                pos.iter()
                    .map(|x| x + Vector3::new(noise(), noise(), noise()))
                    .collect(),
            );
        }
        let mut data = MarkerFrames {
            times: (0..n).map(|f| f as f64 / 100.0).collect(),
            names,
            xyz,
            source: if walking { "walk.synthetic" } else { "static.synthetic" }.into(),
        };
        if walking {
            for m in STATIC_ONLY {
                let c = data.index_of(&label(m)).unwrap();
                data.names.remove(c);
                data.xyz.iter_mut().for_each(|r| {
                    r.remove(c);
                });
            }
        }
        data
    }

    /// The synthetic subject: the built-in model with the extra markers (truth), the model
    /// given to `register` (landmarks only), and the static and walking trials.
    fn subject() -> (Model, ModelDef, MarkerFrames, MarkerFrames) {
        let mut truth = builtin::fullbody_def();
        truth.markers.retain(|m| LANDMARKS.contains(&m.name.as_str()));
        let input = truth.clone();
        for (n, b, o) in EXTRA {
            truth.markers.push(MarkerDef {
                name: n.into(),
                body: b.into(),
                offset: Vector3::from(o),
                fixed: false,
            });
        }
        // a marker at the right knee's centre: on femur and tibia alike
        let (femur, tibia) = (
            |m: &Model| m.body_index("femur_r").unwrap(),
            |m: &Model| m.body_index("tibia_r").unwrap(),
        );
        let m = Model::new(truth.clone()).unwrap();
        assert_eq!(m.parent(tibia(&m)), Some(femur(&m)));
        truth.markers.push(MarkerDef {
            name: "knee_c".into(),
            body: "femur_r".into(),
            offset: m.joint(tibia(&m)).p_pf,
            fixed: false,
        });
        let truth = Model::new(truth).unwrap();
        let st = trial(&truth, false, 30);
        let walk = trial(&truth, true, 120);
        (truth, input, st, walk)
    }

    fn landmarks() -> Vec<Landmark> {
        LANDMARKS.iter().map(|m| Landmark::new(m, &label(m))).collect()
    }

    /// Known bodies and offsets: exact bodies, offsets within 1 mm, the sliding marker
    /// flagged, the marker on the untracked arm not registered; with and without the second pass.
    #[test]
    fn synthetic_subject_registers_known_markers() {
        let (_, input, st, walk) = subject();
        let mut sum_err = [0.0; 2];
        for second_pass in [false, true] {
            let opts = RegisterOptions {
                second_pass,
                ..RegisterOptions::default()
            };
            let (out, rep) = register(&input, &st, std::slice::from_ref(&walk), &landmarks(), &opts).unwrap();
            eprintln!("second pass {second_pass}: {:.3} s", rep.wall_s);
            for (n, b, o) in EXTRA {
                if n == "elbow" {
                    let u = rep.unregistered.iter().find(|u| u.label == n);
                    eprintln!("  {n}: {u:?}");
                    assert!(u.is_some(), "elbow (untracked arm) registered: {:?}", rep.marker(n));
                    continue;
                }
                let m = rep
                    .marker(n)
                    .unwrap_or_else(|| panic!("{n} not registered: {:?}", rep.unregistered));
                let err = (Vector3::from(m.offset_m) - Vector3::from(o)).norm();
                eprintln!(
                    "  {n:8} {:10} offset err {:.4} mm residual {:.3} mm walking {:.3} mm runner-up {:?} {:.1} mm flagged {} {:?}",
                    m.body,
                    1e3 * err,
                    1e3 * m.residual_m,
                    1e3 * m.walking_residual_m,
                    m.runner_up,
                    1e3 * m.runner_up_spread_m.unwrap_or(f64::NAN),
                    m.flagged,
                    m.why
                );
                assert_eq!(m.body, b, "{n}");
                assert!(err < 1e-3, "{n}: offset error {err} m");
                sum_err[second_pass as usize] += err;
                // without the second pass the walk's thigh rotation is undetermined (no knee
                // landmarks), which inflates the residuals: flags are checked after it only
                if second_pass {
                    assert_eq!(m.flagged, n == "slide", "{n}: {:?}", m.why);
                }
            }
            for l in &rep.landmarks {
                for rms in [l.static_rms_m, l.walking_rms_m].into_iter().flatten() {
                    assert!(rms < 3e-3, "{}: landmark rms {}", l.label, rms);
                }
            }
            assert!(out.markers.iter().any(|m| m.name == "c.RASI" && m.body == "pelvis"));
            let json = serde_json::to_string(&rep).unwrap();
            assert!(json.contains("\"offset_m\"") && json.contains("\"left_out_of_second_pass\""));
            assert!(Model::new(out).is_ok());
        }
        eprintln!(
            "mean offset error: {:.3} mm (one pass), {:.3} mm (two passes)",
            1e3 * sum_err[0] / 7.0,
            1e3 * sum_err[1] / 7.0
        );
    }

    /// A marker at a joint centre is ambiguous, reported so, and its offset is right in the
    /// frame of the body it got.
    #[test]
    fn marker_at_a_joint_centre_is_ambiguous() {
        let (truth, input, st, walk) = subject();
        let (_, rep) = register(&input, &st, &[walk], &landmarks(), &RegisterOptions::default()).unwrap();
        let m = rep.marker("knee_c").expect("knee_c registered");
        eprintln!("knee_c: {} {:?} {:?}", m.body, m.offset_m, m.ambiguity);
        assert!(m.ambiguity.is_some(), "{m:?}");
        let tibia = truth.body_index("tibia_r").unwrap();
        let expected = match m.body.as_str() {
            "femur_r" => truth.joint(tibia).p_pf,
            "tibia_r" => truth.joint(tibia).p_bm,
            b => panic!("knee_c on {b}"),
        };
        let err = (Vector3::from(m.offset_m) - expected).norm();
        assert!(err < 1e-3, "knee_c offset error {err} m");
        assert!(!m.flagged, "{:?}", m.why);
    }

    /// One-line errors naming the item.
    #[test]
    fn errors_name_the_item() {
        let (_, input, st, walk) = subject();
        let mut lm = landmarks();
        lm.push(Landmark::new("NOPE", "c.RASI"));
        let e = register(
            &input,
            &st,
            std::slice::from_ref(&walk),
            &lm,
            &RegisterOptions::default(),
        )
        .unwrap_err();
        assert!(e.to_string().contains("'NOPE'"), "{e}");
        let lm = vec![Landmark::new("RASI", "nowhere")];
        let e = register(&input, &st, &[walk], &lm, &RegisterOptions::default()).unwrap_err();
        assert!(
            e.to_string().contains("'nowhere'") && !e.to_string().contains('\n'),
            "{e}"
        );
    }
}
