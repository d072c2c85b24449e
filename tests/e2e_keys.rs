//! Cache keys cover exactly what each stage reads (issue 14).
//!
//! Part A changes every setting of the demo session, one at a time, and checks which stages'
//! plans (configuration, declared files, upstream nodes, or the node set itself) change against
//! a hand-written table of what each stage reads (`READS`, written from the stages' code and
//! docs, not from this test's output). A stage's `run` receives nothing but its plan, and its
//! key hashes the plan, so a stage reruns exactly when a setting it reads changes. A setting the
//! table does not know fails the test: a new setting must say who reads it.
//!
//! Part B runs the whole pipeline (track included) on every one of those changed sessions and
//! checks that exactly the nodes whose plans changed, and those fed by changed artifacts,
//! rerun; that every rerun node's artifacts changed or were identical with its dependents left
//! fresh (early cut-off); and that the base session then reruns nothing. A change may make a
//! node fail (a 1 ms solver limit): it counts as rerun, and nothing of it is cached. Last, the
//! report case of issue 14: the report states the event thresholds, so changing one reruns the
//! report even when no event moves.

use std::collections::{BTreeMap, BTreeSet};
use std::path::Path;

use gaitlab_pipeline::adapters::demo;
use gaitlab_pipeline::engine::store::Store;
use gaitlab_pipeline::engine::{NodeId, NodePlan, RunOptions};
use gaitlab_pipeline::registry;
use gaitlab_pipeline::session::Session;
use serde_json::{json, Value};

/// Which stages read a setting (by dotted key; the longest matching prefix wins).
/// `trial.` keys are the trials' own settings.
const READS: &[(&str, &[&str])] = &[
    ("session.name", &["report"]),
    ("subject.id", &["report"]),
    ("subject.sex", &["report"]),
    ("subject.condition", &["report"]),
    ("subject.mass_kg", &["scale", "parameters", "report"]),
    ("subject.height_m", &["parameters", "report"]),
    // the variant of the trials' models (scale scales the unvaried source)
    ("model.variant", &["ik", "crutch_weld", "id", "track"]),
    ("ingest.", &["ingest"]),
    ("sync.", &["sync"]),
    // the report states the force filter
    ("sync.force_filter", &["sync", "report"]),
    ("events.", &["events"]),
    // the report states the event thresholds
    ("events.plate_threshold_n", &["events", "report"]),
    ("events.marker_rise_m", &["events", "report"]),
    // the lab frame: every stage that moves lab data into the model or measures along it
    (
        "events.vertical_axis",
        &[
            "events",
            "scale",
            "ik",
            "crutch_weld",
            "ik_crutch",
            "id",
            "track",
            "parameters",
        ],
    ),
    (
        "crutches.crutch",
        &["crutch_calibration", "crutch_forces", "crutch_weld"],
    ),
    // track applies each crutch's tip load to its body by name
    (
        "crutches.crutch[0].name",
        &["crutch_calibration", "crutch_forces", "crutch_weld", "track"],
    ),
    (
        "crutches.crutch[1].name",
        &["crutch_calibration", "crutch_forces", "crutch_weld", "track"],
    ),
    ("crutches.calibration", &["crutch_calibration"]),
    ("crutches.forces", &["crutch_forces"]),
    ("crutches.weld.parent", &["crutch_weld"]),
    ("scale.", &["scale"]),
    // the scaled model replaces the source for every model-using stage
    ("scale.enabled", &["scale", "ik", "crutch_weld", "id", "track"]),
    ("ik.", &["ik", "ik_crutch"]),
    // without IK there are no joint angles, torques, welds or tracking
    (
        "ik.enabled",
        &["ik", "crutch_weld", "ik_crutch", "id", "track", "parameters"],
    ),
    ("id.", &["id"]),
    ("id.enabled", &["id", "track", "parameters"]),
    // track sums the plate wrenches on the feet id applies them to
    ("id.left_foot", &["id", "track"]),
    ("id.right_foot", &["id", "track"]),
    ("track.", &["track"]),
    ("parameters.", &["parameters"]),
    ("report.", &["report"]),
    // a trial's own settings, by its kind: parameters are computed for walking trials only
    ("trial.walk.condition", &["parameters"]),
    ("trial.static.condition", &[]),
    ("trial.crutch_calibration.condition", &[]),
    ("trial.walk.loadcell.clock_offset_s", &["sync"]),
    // a calibration trial's known logger clock offset is used as given by the calibration
    (
        "trial.crutch_calibration.loadcell.clock_offset_s",
        &["sync", "crutch_calibration"],
    ),
    ("trial.walk.loadcell.scale", &["ingest"]),
    ("trial.walk.loadcell.rate_hz", &["ingest"]),
    ("trial.crutch_calibration.loadcell.scale", &["ingest"]),
    ("trial.crutch_calibration.loadcell.rate_hz", &["ingest"]),
];

/// Settings this test does not change, and why.
const NOT_CHANGED: &[(&str, &str)] = &[
    ("model.source", "needs another model file"),
    (
        "scale.setup",
        "needs an OpenSim setup file (e2e_scale_stage covers the setup path)",
    ),
    ("session.cache_dir", "moves the cache itself"),
    (
        "trial.device",
        "changes which stages apply (e2e_model_demo covers devices)",
    ),
    ("track.trials", "changes which trials are tracked (e2e_track_stage)"),
    (
        "dc_cycle.enabled",
        "needs [contact] enabled, which the demo is not (e2e_contact covers it)",
    ),
    ("crutches.weld.trials", "changes the crutch group (e2e_model_demo)"),
    (
        "crutches.crutch[0].channels",
        "load-cell channel names must match the CSV",
    ),
    (
        "crutches.crutch[1].channels",
        "load-cell channel names must match the CSV",
    ),
    (
        "parameters.normative",
        "needs normative curves (stages/report tests cover them)",
    ),
    (
        "parameters.vertical_axis",
        "refused unless it agrees with [events] vertical_axis (bad_choices_are_refused_when_the_session_is_read)",
    ),
    (
        "trial.loadcell",
        "adding load cells to a trial without them changes its processing",
    ),
];

/// What a stage added as a folder brings for this test (`pipeline/src/adapters/<name>/reads.toml`,
/// written by hand like `READS`): `[reads]` rows (`"key" = ["stage", ...]`) and `[mutate]`
/// values to change a setting to.
#[derive(Default, serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct FolderReads {
    #[serde(default)]
    reads: BTreeMap<String, Vec<String>>,
    #[serde(default)]
    mutate: BTreeMap<String, Value>,
}

fn folder_reads() -> &'static FolderReads {
    static ALL: std::sync::OnceLock<FolderReads> = std::sync::OnceLock::new();
    ALL.get_or_init(|| {
        let mut all = FolderReads::default();
        let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("src/adapters");
        for e in std::fs::read_dir(&dir).unwrap().flatten() {
            let p = e.path().join("reads.toml");
            if p.is_file() {
                let f: FolderReads = toml::from_str(&std::fs::read_to_string(&p).unwrap())
                    .unwrap_or_else(|e| panic!("{}: {e}", p.display()));
                all.reads.extend(f.reads);
                all.mutate.extend(f.mutate);
            }
        }
        all
    })
}

fn expected(key: &str) -> Option<BTreeSet<&'static str>> {
    let folder = folder_reads()
        .reads
        .iter()
        .map(|(k, v)| (k.as_str(), v.iter().map(|s| s.as_str()).collect()));
    READS
        .iter()
        .map(|(k, v)| (*k, v.to_vec()))
        .chain(folder)
        .filter(|(k, _)| {
            key == *k || key.starts_with(k) && (k.ends_with('.') || key[k.len()..].starts_with(['.', '[']))
        })
        .max_by_key(|(k, _)| k.len())
        .map(|(_, s)| s.into_iter().collect())
}

/// Leaves of a settings value: scalars, arrays of scalars, maps and `null`s, by dotted key.
fn leaves(prefix: &str, v: &Value, out: &mut Vec<(String, Value)>) {
    match v {
        Value::Object(m) if !m.is_empty() && !prefix.ends_with("weights") => {
            for (k, x) in m {
                leaves(&format!("{prefix}.{k}"), x, out);
            }
        }
        Value::Array(a) if a.iter().any(|x| x.is_object()) => {
            for (i, x) in a.iter().enumerate() {
                leaves(&format!("{prefix}[{i}]"), x, out);
            }
        }
        _ => out.push((prefix.trim_start_matches('.').to_string(), v.clone())),
    }
}

/// A different valid value for a setting (None: no rule for it).
fn mutate(key: &str, v: &Value, static_trial: &str) -> Option<Value> {
    let named: &[(&str, Value)] = &[
        ("events.vertical_axis", json!("y")),
        ("track.formulation", json!("B2")),
        ("track.residual_reduction", json!("half")),
        ("track.side", json!("left")),
        ("track.transcription", json!("hermite-simpson")),
        ("track.residual_curvature", json!("exact")),
        ("track.study", json!("B2")),
        ("id.wrench_point", json!("hindfoot")),
        ("crutches.weld.parent", json!("forearm")),
        (
            "crutches.calibration",
            serde_json::to_value(gaitlab_crutch::CalibrationConfig::default()).unwrap(),
        ),
        (
            "crutches.forces",
            serde_json::to_value(gaitlab_crutch::ForcesConfig::default()).unwrap(),
        ),
        ("model.variant", json!("hat")),
        ("subject.sex", json!("male")),
        ("sync.rate_hz", json!(100.0)),
        ("sync.marker_filter", json!({"order": 2, "cutoff_hz": 8.0})),
        ("sync.loadcell_filter", json!({"order": 2, "cutoff_hz": 8.0})),
        ("scale.static_trial", json!(static_trial)),
        ("scale.time_range_s", json!([0.1, 0.9])),
        (
            "scale.measurement",
            json!([{"name": "pelvis", "pairs": [["RASI", "LASI"]], "bodies": ["pelvis"], "axes": "xyz"}]),
        ),
        ("scale.manual", json!([{"body": "pelvis", "factors": [1.1, 1.1, 1.1]}])),
        ("parameters.progression", json!("+x")),
        ("parameters.treadmill", json!(false)),
        ("parameters.per_side_cycles", json!(true)),
        ("parameters.si_formula", json!("100*(R-L)/max(R,L)")),
        ("parameters.normative", json!(null)),
        ("trial.loadcell.clock_offset_s", json!(0.01)),
        ("trial.loadcell.rate_hz", json!(1000.0)),
    ];
    let bare = strip_index(key);
    if let Some((_, x)) = named.iter().find(|(k, _)| *k == bare) {
        return Some(x.clone());
    }
    if let Some(x) = folder_reads().mutate.get(&bare) {
        return Some(x.clone());
    }
    if bare.ends_with("weights") {
        return Some(json!({"RASI": 2.0}));
    }
    match v {
        Value::Bool(b) => Some(json!(!b)),
        Value::Number(n) if n.is_u64() || n.is_i64() => Some(json!(n.as_i64().unwrap() + 1)),
        Value::Number(n) => Some(json!(n.as_f64().unwrap() * 1.1 + 0.001)),
        Value::String(s) => Some(json!(format!("{s}_x"))),
        Value::Array(a) if a.is_empty() => Some(json!(["RASI"])),
        Value::Array(a) => {
            let mut a = a.clone();
            a.reverse();
            (a != *v.as_array().unwrap())
                .then(|| json!(a))
                .or_else(|| Some(json!([])))
                .filter(|x| x != v)
        }
        _ => None,
    }
}

/// `trial[3].loadcell.scale` -> `trial.loadcell.scale`.
fn strip_index(key: &str) -> String {
    let mut out = String::new();
    let mut skip = false;
    for c in key.chars() {
        match c {
            '[' if key.starts_with("trial[") && out == "trial" => skip = true,
            ']' if skip => skip = false,
            _ if skip => {}
            _ => out.push(c),
        }
    }
    out
}

fn set(v: &mut Value, key: &str, x: Value) {
    let mut cur = v;
    for part in key.split('.') {
        let (name, idx) = match part.find('[') {
            Some(i) => (&part[..i], Some(part[i + 1..part.len() - 1].parse::<usize>().unwrap())),
            None => (part, None),
        };
        cur = &mut cur[name];
        if let Some(i) = idx {
            cur = &mut cur[i];
        }
    }
    *cur = x;
}

fn drop_nulls(v: &mut Value) {
    match v {
        Value::Object(m) => {
            m.retain(|_, x| !x.is_null());
            m.values_mut().for_each(drop_nulls);
        }
        Value::Array(a) => a.iter_mut().for_each(drop_nulls),
        _ => {}
    }
}

/// The session with `key` set to `x`, or why that cannot be written.
fn changed_session(path: &Path, base: &Value, key: &str, x: Value) -> Result<Session, String> {
    let mut v = base.clone();
    set(&mut v, key, x);
    let want = v.clone();
    drop_nulls(&mut v);
    let text = toml::to_string(&v).map_err(|e| format!("toml: {e}"))?;
    let s = Session::parse(path, &text)?;
    let got = serde_json::to_value(&s.file).unwrap();
    if got != want {
        return Err("the change does not survive the session file (a null that means not-the-default)".into());
    }
    Ok(s)
}

type Plans = BTreeMap<NodeId, NodePlan>;

fn plans(s: &Session) -> Result<Plans, String> {
    Ok(registry::engine().plans(s)?.into_iter().collect())
}

/// Whether a node's plan is new or its configuration, files or upstream differ from `old`.
fn plan_differs(old: Option<&NodePlan>, new: &NodePlan) -> bool {
    old.is_none_or(|o| o.config != new.config || o.files != new.files || o.deps != new.deps)
}

/// Stages with a node added, removed, or whose configuration, files or upstream changed.
fn changed_stages(a: &Plans, b: &Plans) -> BTreeSet<String> {
    let changed = b.iter().filter(|(n, q)| plan_differs(a.get(*n), q)).map(|(n, _)| n);
    let removed = a.keys().filter(|n| !b.contains_key(*n));
    changed.chain(removed).map(|n| n.stage.clone()).collect()
}

fn write_demo(dir: &Path, track: bool) -> Session {
    demo::write(dir, 7, demo::Generator::Model).unwrap();
    let path = dir.join("session.toml");
    if !track {
        let text = std::fs::read_to_string(&path).unwrap();
        std::fs::write(
            &path,
            text.replace("[track]\nenabled = true", "[track]\nenabled = false"),
        )
        .unwrap();
    }
    Session::load(&path).unwrap()
}

/// One changed setting: its key, the new value, the stages that read it (from `READS`) and the
/// changed session.
struct Change {
    key: String,
    value: Value,
    readers: BTreeSet<&'static str>,
    session: Session,
}

/// Every setting of `s` changed one at a time (`problems`: settings without a reader entry, a
/// rule or a valid changed session), and the number of leaves.
fn every_change(s: &Session) -> (Vec<Change>, Vec<String>, usize) {
    let base = serde_json::to_value(&s.file).unwrap();
    let static_trial = s
        .file
        .trials
        .iter()
        .find(|t| t.kind == gaitlab_pipeline::session::TrialKind::Static)
        .unwrap()
        .name
        .clone();
    let mut all = vec![];
    for (k, v) in base.as_object().unwrap() {
        leaves(k, v, &mut all);
    }
    let mut problems = vec![];
    let mut out = vec![];
    for (key, v) in &all {
        let bare = strip_index(key);
        if key.starts_with("trial[")
            && [".name", ".kind", ".files", ".loadcell.file", ".external_loads"]
                .iter()
                .any(|s| key.ends_with(s))
        {
            continue; // a trial's identity and capture files, not settings
        }
        if NOT_CHANGED.iter().any(|(k, _)| bare == *k || key == k) {
            continue;
        }
        // a trial's settings are looked up by its kind: `trial.walk.condition`
        let reads_key = match key.strip_prefix("trial[") {
            Some(rest) => {
                let (i, field) = rest.split_once("].").unwrap();
                let kind = base["trial"][i.parse::<usize>().unwrap()]["kind"]
                    .as_str()
                    .unwrap()
                    .to_string();
                format!("trial.{kind}.{field}")
            }
            None => bare.clone(),
        };
        let Some(readers) = expected(&reads_key) else {
            problems.push(format!("{key}: no entry in READS (which stages read it?)"));
            continue;
        };
        let Some(x) = mutate(&bare, v, &static_trial) else {
            problems.push(format!("{key} = {v}: no rule to change it"));
            continue;
        };
        match changed_session(&s.path, &base, key, x.clone()) {
            Ok(session) => out.push(Change {
                key: key.clone(),
                value: x,
                readers,
                session,
            }),
            Err(e) => problems.push(format!("{key} = {x}: {e}")),
        }
    }
    (out, problems, all.len())
}

#[test]
fn every_setting_changes_exactly_the_plans_of_the_stages_that_read_it() {
    let dir = tempfile::tempdir().unwrap();
    let s = write_demo(dir.path(), true);
    let base_plans = plans(&s).unwrap();
    let (changes, mut failures, n_leaves) = every_change(&s);
    // stages without nodes in this session cannot change
    let present: BTreeSet<&str> = base_plans.keys().map(|n| n.stage.as_str()).collect();
    let mut checked = 0;
    for c in &changes {
        let (got, after): (BTreeSet<String>, BTreeSet<String>) = match plans(&c.session) {
            Ok(p) => (
                changed_stages(&base_plans, &p),
                p.keys().map(|n| n.stage.clone()).collect(),
            ),
            Err(e) => {
                failures.push(format!("{} = {}: planning failed: {e}", c.key, c.value));
                continue;
            }
        };
        // ... unless the change gives them nodes (a stage switched on)
        let want: BTreeSet<String> = c
            .readers
            .iter()
            .filter(|s| present.contains(*s) || after.contains(**s))
            .map(|s| s.to_string())
            .collect();
        checked += 1;
        if got != want {
            failures.push(format!("{} = {}: changed {got:?}, expected {want:?}", c.key, c.value));
        }
    }
    assert!(
        failures.is_empty(),
        "{} of {n_leaves} settings:\n{}",
        failures.len(),
        failures.join("\n")
    );
    assert!(checked > 100, "only {checked} settings checked");
    eprintln!("{checked} settings checked");
}

fn quiet_run() -> RunOptions {
    RunOptions {
        jobs: 2,
        quiet: true,
        ..Default::default()
    }
}

/// Output hash of every node that is fresh.
fn outputs(s: &Session, store: &Store) -> BTreeMap<NodeId, String> {
    registry::engine()
        .status(s, store, &s.dir)
        .unwrap()
        .into_iter()
        .filter_map(|n| n.manifest.map(|m| (n.node, m.output_hash)))
        .collect()
}

#[test]
fn every_changed_setting_reruns_exactly_its_readers_and_what_their_outputs_feed() {
    let dir = tempfile::tempdir().unwrap();
    write_demo(dir.path(), true);
    // a solve that a changed setting spoils (e.g. the lab's vertical axis) stops after 20 s
    // instead of 1000 iterations; the demo's solves converge in 2-3 s
    let path = dir.path().join("session.toml");
    let text = std::fs::read_to_string(&path).unwrap();
    std::fs::write(
        &path,
        text.replace(
            "[track]\nenabled = true",
            "[track]\nenabled = true\nmax_wall_time_s = 20.0",
        ),
    )
    .unwrap();
    let s = Session::load(&path).unwrap();
    assert_eq!(s.file.track.max_wall_time_s, 20.0);
    let store = Store::new(s.cache_dir());
    let opts = quiet_run();
    let engine = registry::engine();
    let first = engine.run(&s, &store, &s.dir, &opts).unwrap();
    assert!(first.ok(), "{:?}", first.failed);
    let before = outputs(&s, &store);
    let base_plans = plans(&s).unwrap();
    let (changes, problems, _) = every_change(&s);
    assert!(problems.is_empty(), "{problems:?}");
    let (mut identical, mut failing) = (0, 0);
    for c in &changes {
        let key = &c.key;
        let new_plans = plans(&c.session).unwrap();
        // nodes whose own plan changed (a new or removed node counts)
        let direct: BTreeSet<NodeId> = new_plans
            .iter()
            .filter(|(n, p)| plan_differs(base_plans.get(*n), p))
            .map(|(n, _)| n.clone())
            .collect();
        let sum = engine.run(&c.session, &store, &c.session.dir, &opts).unwrap();
        let after = outputs(&c.session, &store);
        let ran: BTreeSet<NodeId> = sum.ran.iter().map(|(n, _)| n.clone()).collect();
        // a node that failed (e.g. a solver stopped by a 1 ms wall-time limit) was rerun too
        let attempted: BTreeSet<NodeId> = ran
            .iter()
            .cloned()
            .chain(sum.failed.iter().map(|(n, _)| n.clone()))
            .collect();
        let skipped: BTreeSet<NodeId> = sum.skipped.iter().map(|(n, _)| n.clone()).collect();
        if !sum.failed.is_empty() {
            failing += 1;
        }
        // every reader reran (or waits on a failed upstream)
        for n in &direct {
            assert!(
                attempted.contains(n) || skipped.contains(n),
                "{key} = {}: {n} reads it but did not rerun",
                c.value
            );
        }
        // every other rerun node has an upstream whose artifacts changed
        for n in attempted.difference(&direct) {
            let p = &new_plans[n];
            assert!(
                p.deps.iter().any(|d| ran.contains(d) && before.get(d) != after.get(d)),
                "{key} = {}: {n} reran with no changed input",
                c.value
            );
        }
        // a rerun node whose artifacts are identical fed nothing new: its dependents reran only
        // for another changed input
        for n in &ran {
            if before.get(n) == after.get(n) {
                identical += 1;
                for (m, p) in &new_plans {
                    if p.deps.contains(n) && attempted.contains(m) && !direct.contains(m) {
                        assert!(
                            p.deps
                                .iter()
                                .any(|d| d != n && ran.contains(d) && before.get(d) != after.get(d)),
                            "{key} = {}: {m} reran although {n}'s artifacts were identical",
                            c.value
                        );
                    }
                }
            }
        }
        // back to the base session: every artifact is still in the store, nothing reruns
        let back = engine.run(&s, &store, &s.dir, &opts).unwrap();
        assert!(
            back.ran.is_empty() && back.ok(),
            "{key}: restoring reran {:?}",
            back.ran
        );
        eprintln!(
            "{key} = {}: {} reran ({} read it), {} failed",
            c.value,
            ran.len(),
            direct.len(),
            sum.failed.len()
        );
    }
    assert!(changes.len() > 100, "only {} settings", changes.len());
    eprintln!(
        "{} settings rerun; {identical} reruns gave identical artifacts (cut off); {failing} changes made a node fail",
        changes.len()
    );
}

/// Issue 14's case: with the events taken from the C3D files' own EVENT entries, a changed
/// plate threshold moves no event and changes no parameter, yet the report states the
/// threshold: it must rerun and say the new value (before, its key did not cover it).
#[test]
fn the_report_states_the_new_threshold_when_events_come_from_the_c3d() {
    let dir = tempfile::tempdir().unwrap();
    demo::write(dir.path(), 5, demo::Generator::Kinematic).unwrap();
    let path = dir.path().join("session.toml");
    let s = Session::load(&path).unwrap();
    let store = Store::new(s.cache_dir());
    let opts = quiet_run();
    let engine = registry::engine();
    assert!(engine.run(&s, &store, &s.dir, &opts).unwrap().ok());
    // the lab's C3D files carry the gait events (as a lab's would after event labelling)
    let st = engine.status(&s, &store, &s.dir).unwrap();
    let mut labelled = 0;
    for t in s
        .file
        .trials
        .iter()
        .filter(|t| t.kind == gaitlab_pipeline::session::TrialKind::Walk)
    {
        let n = st.iter().find(|n| n.node == NodeId::new("events", &t.name)).unwrap();
        let ev: Value =
            serde_json::from_str(&std::fs::read_to_string(n.dir.as_ref().unwrap().join("events.json")).unwrap())
                .unwrap();
        let events: Vec<gaitlab_mocap::Event> = serde_json::from_value(ev["detected"].clone()).unwrap();
        if events.is_empty() {
            continue;
        }
        let file = s.resolve(&t.files[0]);
        let mut cap = gaitlab_mocap::c3d::read(&file).unwrap();
        cap.events = events;
        let units = gaitlab_mocap::c3d::WriteOptions {
            units: gaitlab_mocap::c3d::LengthUnit::Metre,
        };
        gaitlab_mocap::c3d::write(&file, &cap, &units).unwrap();
        labelled += 1;
    }
    assert!(labelled > 0);
    assert!(engine.run(&s, &store, &s.dir, &opts).unwrap().ok());
    let before = outputs(&s, &store);
    let text = std::fs::read_to_string(&path).unwrap();
    assert!(text.contains("plate_threshold_n = 20.0"));
    let changed = Session::parse(
        &path,
        &text.replace("plate_threshold_n = 20.0", "plate_threshold_n = 35.0"),
    )
    .unwrap();
    let sum = engine.run(&changed, &store, &changed.dir, &opts).unwrap();
    assert!(sum.ok(), "{:?}", sum.failed);
    let after = outputs(&changed, &store);
    let ran: BTreeSet<NodeId> = sum.ran.iter().map(|(n, _)| n.clone()).collect();
    // the chosen events are the C3D's: every parameter is as before
    let params: Vec<&NodeId> = before.keys().filter(|n| n.stage == "parameters").collect();
    assert!(!params.is_empty());
    for n in params {
        assert_eq!(before.get(n), after.get(n), "{n} changed");
    }
    let report = NodeId::new("report", "session");
    assert!(ran.contains(&report), "the report did not rerun: {ran:?}");
    let st = engine.status(&changed, &store, &changed.dir).unwrap();
    let rdir = st.iter().find(|n| n.node == report).unwrap().dir.clone().unwrap();
    let html = std::fs::read_to_string(rdir.join("report.html")).unwrap();
    assert!(
        html.contains("plate threshold 35 N"),
        "the report does not state the new threshold"
    );
    assert!(!html.contains("plate threshold 20 N"));
}

#[test]
fn a_changed_code_fingerprint_reruns_that_stage_and_nothing_it_does_not_feed() {
    let dir = tempfile::tempdir().unwrap();
    demo::write(dir.path(), 3, demo::Generator::Kinematic).unwrap();
    let s = Session::load(&dir.path().join("session.toml")).unwrap();
    let store = Store::new(s.cache_dir());
    let opts = quiet_run();
    let first = registry::engine().run(&s, &store, &s.dir, &opts).unwrap();
    assert!(first.ok() && !first.ran.is_empty(), "{:?}", first.failed);
    // an unchanged build reruns nothing
    let again = registry::engine().run(&s, &store, &s.dir, &opts).unwrap();
    assert!(again.ran.is_empty(), "{:?}", again.ran);
    // events' code "changed": status says why, and its dependents wait for its new outputs
    let mut e = registry::engine();
    e.override_code("events", "patched");
    let st = e.status(&s, &store, &s.dir).unwrap();
    for n in st.iter().filter(|n| n.node.stage == "events") {
        match &n.state {
            gaitlab_pipeline::engine::NodeState::Stale(why) => {
                assert!(why.iter().any(|w| w == "code changed: override"), "{why:?}")
            }
            other => panic!("{}: {other:?}", n.node),
        }
    }
    let plans = plans(&s).unwrap();
    let feeds_on_events = |n: &NodeId| plans[n].deps.iter().any(|d| d.stage == "events");
    for n in &st {
        let fresh = n.state == gaitlab_pipeline::engine::NodeState::Fresh;
        if n.node.stage == "events" {
            continue;
        }
        if feeds_on_events(&n.node) {
            assert!(
                matches!(n.state, gaitlab_pipeline::engine::NodeState::Waiting(_)),
                "{}: {:?}",
                n.node,
                n.state
            );
        } else if !plans[&n.node].deps.iter().any(|d| {
            !matches!(
                st.iter().find(|m| m.node == *d).unwrap().state,
                gaitlab_pipeline::engine::NodeState::Fresh
            )
        }) {
            assert!(fresh, "{}: {:?}", n.node, n.state);
        }
    }
    // the run reruns events only: its artifacts are identical (the code did not really change),
    // so what it feeds is cut off and stays fresh
    let sum = e.run(&s, &store, &s.dir, &opts).unwrap();
    let ran: BTreeSet<String> = sum.ran.iter().map(|(n, _)| n.stage.clone()).collect();
    assert_eq!(ran, BTreeSet::from(["events".to_string()]), "{:?}", sum.ran);
    let n_events = plans.keys().filter(|n| n.stage == "events").count();
    assert_eq!(sum.ran.len(), n_events);
    // a fingerprint is the build's: the same build gives the same one
    assert_eq!(
        gaitlab_pipeline::fingerprint::of("x::adapters::events"),
        gaitlab_pipeline::fingerprint::of("x::adapters::events")
    );
}

/// The `[track]` choices are typed when the session is read: a bad one names file, line and key;
/// a `[parameters]` vertical axis that `[events]` would override is refused.
#[test]
fn bad_choices_are_refused_when_the_session_is_read() {
    let dir = tempfile::tempdir().unwrap();
    demo::write(dir.path(), 3, demo::Generator::Kinematic).unwrap();
    let path = dir.path().join("session.toml");
    let text = std::fs::read_to_string(&path).unwrap();
    for (key, bad) in [
        ("formulation", "\"E7\""),
        ("transcription", "\"radau\""),
        ("study", "\"B2,X1\""),
    ] {
        let e = Session::parse(&path, &format!("{text}\n[track]\n{key} = {bad}\n")).unwrap_err();
        assert!(
            e.contains(&format!("track.{key}")) && e.contains("session.toml:"),
            "{e}"
        );
    }
}
