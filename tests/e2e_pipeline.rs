//! End-to-end: the make-like behaviour of `gaitlab run` on a generated demo session.

mod common;
use common::*;

/// Per-trial stages that apply to every trial, and the walking-only / session-level nodes.
const ALL_STAGES: [&str; 4] = ["ingest", "sync", "markers", "events"];
const TRIALS: [&str; 3] = ["static", "walk_normal", "walk_crutch"];
const WALKS: [&str; 2] = ["walk_normal", "walk_crutch"];

fn nodes(stages: &[&str], trials: &[&str]) -> Vec<String> {
    let mut v: Vec<String> = stages
        .iter()
        .flat_map(|s| trials.iter().map(move |t| format!("{s}/{t}")))
        .collect();
    v.sort();
    v
}

/// `nodes(stages, trials)` plus the downstream parameters of those walking trials and the report.
fn with_report(mut v: Vec<String>, walks: &[&str]) -> Vec<String> {
    v.extend(walks.iter().map(|t| format!("parameters/{t}")));
    v.push("report/session".into());
    v.sort();
    v
}

fn all_nodes() -> Vec<String> {
    with_report(nodes(&ALL_STAGES, &TRIALS), &WALKS)
}

#[test]
fn unchanged_session_reruns_nothing() {
    let (dir, s) = demo(3);
    let s = s.to_str().unwrap();
    let first = run_ok(&["run", s]);
    assert_eq!(ran_nodes(&first), all_nodes());
    // counted, not timed (a wall-clock bound fails on a loaded machine; issue 19)
    let second = run_ok(&["run", s]);
    assert!(ran_nodes(&second).is_empty(), "{}", stderr(&second));
    assert!(
        stderr(&second).contains(&format!("0 ran, {} fresh", all_nodes().len())),
        "{}",
        stderr(&second)
    );
    let st = stdout(&run_ok(&["status", s]));
    assert_eq!(
        st.lines().filter(|l| l.contains(" fresh")).count(),
        all_nodes().len(),
        "{st}"
    );
    // a pure timestamp change is not a change: keys hash file contents
    let f = dir.path().join("walk_normal.c3d");
    let bytes = std::fs::read(&f).unwrap();
    std::fs::write(&f, &bytes).unwrap();
    assert!(ran_nodes(&run_ok(&["run", s])).is_empty());
    assert_cache_consistent(&dir.path().join(".gaitlab"));
}

#[test]
fn changing_a_stage_setting_reruns_that_stage_and_its_dependents() {
    let (dir, s) = demo(4);
    let sp = s.to_str().unwrap();
    run_ok(&["run", sp]);
    let text = std::fs::read_to_string(&s).unwrap();

    // an events setting: events reruns, and what reads events (parameters, report)
    std::fs::write(&s, text.replace("plate_threshold_n = 20.0", "plate_threshold_n = 25.0")).unwrap();
    let st = stdout(&run_ok(&["status", sp]));
    assert!(st.contains("config changed: plate_threshold_n 20.0 -> 25.0"), "{st}");
    let o = run_ok(&["run", sp]);
    assert_eq!(ran_nodes(&o), with_report(nodes(&["events"], &TRIALS), &WALKS));

    // a sync setting: sync and, where its output changed, events
    std::fs::write(&s, text.replace("gap_max_frames = 10", "gap_max_frames = 30")).unwrap();
    let o = run_ok(&["run", sp]);
    let ran = ran_nodes(&o);
    assert!(ran.iter().all(|n| !n.starts_with("ingest/")), "{ran:?}");
    for t in TRIALS {
        assert!(ran.contains(&format!("sync/{t}")), "{ran:?}");
    }
    // walk_crutch has a 25-frame gap that 30 now fills: its markers changed, so events rerun there
    assert!(ran.contains(&"events/walk_crutch".to_string()), "{ran:?}");
    assert!(!ran.iter().any(|n| n.starts_with("ingest/")), "{ran:?}");
    assert_cache_consistent(&dir.path().join(".gaitlab"));
}

#[test]
fn changing_one_trial_file_reruns_only_that_trials_chain() {
    let (dir, s) = demo(5);
    let sp = s.to_str().unwrap();
    run_ok(&["run", sp]);
    // replace walk_normal.c3d by the same trial of another seed
    let (other, _) = demo(6);
    std::fs::copy(other.path().join("walk_normal.c3d"), dir.path().join("walk_normal.c3d")).unwrap();
    let st = stdout(&run_ok(&["status", sp]));
    assert!(st.contains("input file changed: walk_normal.c3d"), "{st}");
    let o = run_ok(&["run", sp]);
    assert_eq!(
        ran_nodes(&o),
        with_report(nodes(&ALL_STAGES, &["walk_normal"]), &["walk_normal"])
    );
}

#[test]
fn force_and_only_select_stages() {
    let (_dir, s) = demo(7);
    let sp = s.to_str().unwrap();
    run_ok(&["run", sp]);
    let o = run_ok(&["run", sp, "--force", "sync"]);
    // forced sync reproduces identical artifacts, so events stays fresh (early cut-off)
    assert_eq!(ran_nodes(&o), nodes(&["sync"], &TRIALS));
    let o = run_ok(&["run", sp, "--only", "events", "--force", "events"]);
    assert_eq!(ran_nodes(&o), nodes(&["events"], &TRIALS));
    let o = gaitlab().args(["run", sp, "--force", "nosuchstage"]).output().unwrap();
    assert!(!o.status.success());
    assert!(stderr(&o).contains("unknown stage 'nosuchstage'"), "{}", stderr(&o));
}

#[test]
fn show_prints_loadable_artifact_paths() {
    let (_dir, s) = demo(8);
    let sp = s.to_str().unwrap();
    let o = gaitlab().args(["show", sp, "sync/walk_crutch"]).output().unwrap();
    assert!(!o.status.success(), "show before run must fail");
    run_ok(&["run", sp]);
    let paths = stdout(&run_ok(&["show", sp, "sync/walk_crutch"]));
    let names: Vec<&str> = paths.lines().map(|l| l.rsplit('/').next().unwrap()).collect();
    assert_eq!(
        names,
        [
            "forceplates.parquet",
            "loadcell.parquet",
            "markers.parquet",
            "report.json"
        ]
    );
    for p in paths.lines() {
        assert!(std::path::Path::new(p).is_file(), "{p}");
    }
    let all = stdout(&run_ok(&["show", sp, "events"]));
    assert_eq!(all.lines().count(), 3);
}

#[test]
fn concurrent_runs_do_not_corrupt_the_cache() {
    let (dir, s) = demo(9);
    let sp = s.to_str().unwrap().to_string();
    let kids: Vec<_> = (0..3)
        .map(|_| gaitlab().args(["run", &sp, "-q"]).spawn().unwrap())
        .collect();
    for mut k in kids {
        assert!(k.wait().unwrap().success());
    }
    assert_cache_consistent(&dir.path().join(".gaitlab"));
    let st = stdout(&run_ok(&["status", &sp]));
    assert_eq!(
        st.lines().filter(|l| l.contains(" fresh")).count(),
        all_nodes().len(),
        "{st}"
    );
    // exactly one artifact folder per node: later runs found the first run's results
    let objects = dir.path().join(".gaitlab/objects/sync/walk_normal");
    assert_eq!(std::fs::read_dir(objects).unwrap().count(), 1);
}

/// The commented example in `configs/` stays valid: every key it documents parses and checks
/// (run against a demo session placed where its paths point).
#[test]
fn example_session_config_is_valid() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::create_dir_all(dir.path().join("configs")).unwrap();
    let example = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../configs/example_session.toml");
    std::fs::copy(&example, dir.path().join("configs/example_session.toml")).unwrap();
    run_ok(&[
        "demo",
        dir.path().join("data/demo").to_str().unwrap(),
        "--generator",
        "kinematic",
    ]);
    let st = stdout(&run_ok(&[
        "status",
        dir.path().join("configs/example_session.toml").to_str().unwrap(),
    ]));
    assert!(st.contains("ingest/pass1"), "{st}");
}
