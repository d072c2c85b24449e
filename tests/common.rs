//! Helpers shared by the end-to-end tests: run the real `gaitlab` binary.

#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

pub fn gaitlab() -> Command {
    Command::new(env!("CARGO_BIN_EXE_gaitlab"))
}

pub fn run_ok(args: &[&str]) -> Output {
    let out = gaitlab().args(args).output().expect("spawn gaitlab");
    assert!(
        out.status.success(),
        "gaitlab {args:?} failed:\nstdout: {}\nstderr: {}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

pub fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).to_string()
}

pub fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).to_string()
}

/// Path of the current artifact of `node` (e.g. `ik/walk1`) whose file name ends with `file`,
/// as `gaitlab show` lists it.
pub fn show(session: &Path, node: &str, file: &str) -> PathBuf {
    let out = stdout(&run_ok(&["show", session.to_str().unwrap(), node]));
    out.lines()
        .find(|l| l.ends_with(file))
        .unwrap_or_else(|| panic!("{node} has no {file}"))
        .into()
}

/// A JSON file, parsed.
pub fn read_json(path: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display())))
        .unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

/// A fresh demo session in a temp folder (`--generator kinematic`).
pub fn demo(seed: u64) -> (tempfile::TempDir, PathBuf) {
    write_demo(seed, "kinematic")
}

fn write_demo(seed: u64, generator: &str) -> (tempfile::TempDir, PathBuf) {
    let dir = tempfile::tempdir().expect("tempdir");
    run_ok(&[
        "demo",
        dir.path().to_str().unwrap(),
        "--seed",
        &seed.to_string(),
        "--generator",
        generator,
    ]);
    let s = dir.path().join("session.toml");
    (dir, s)
}

/// Nodes that ran, from the plain log lines of `gaitlab run` (stderr is not a terminal here).
pub fn ran_nodes(o: &Output) -> Vec<String> {
    let mut v: Vec<String> = stderr(o)
        .lines()
        .filter(|l| l.ends_with(" s") && l.contains("] done in "))
        .map(|l| l[1..l.find(']').unwrap()].to_string())
        .collect();
    v.sort();
    v
}

pub fn shared_data() -> Option<PathBuf> {
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../shared/data");
    if p.is_dir() {
        Some(p)
    } else if std::env::var_os("CI").is_some() {
        panic!("../shared/data is missing in CI ({})", p.display());
    } else {
        eprintln!("notice: {} not found; test skipped outside CI", p.display());
        None
    }
}

/// Every artifact folder in the cache holds a parseable manifest, and no temp folder is left.
pub fn assert_cache_consistent(cache: &Path) {
    let objects = cache.join("objects");
    if !objects.exists() {
        return;
    }
    for stage in std::fs::read_dir(&objects).unwrap().flatten() {
        for unit in std::fs::read_dir(stage.path()).unwrap().flatten() {
            for key in std::fs::read_dir(unit.path()).unwrap().flatten() {
                let name = key.file_name().to_string_lossy().to_string();
                assert!(
                    !name.starts_with(".tmp-"),
                    "temp folder left behind: {}",
                    key.path().display()
                );
                let m = key.path().join("manifest.json");
                let text =
                    std::fs::read_to_string(&m).unwrap_or_else(|_| panic!("{} has no manifest", key.path().display()));
                let v: serde_json::Value = serde_json::from_str(&text).expect("manifest parses");
                for o in v["outputs"].as_array().unwrap() {
                    let f = key.path().join(o["file"].as_str().unwrap());
                    assert_eq!(
                        std::fs::metadata(&f).unwrap().len(),
                        o["bytes"].as_u64().unwrap(),
                        "{}",
                        f.display()
                    );
                }
            }
        }
    }
}

/// The README's demo session (`gaitlab demo --generator model`, every stage, track included).
pub fn readme_demo(seed: u64) -> (tempfile::TempDir, PathBuf) {
    write_demo(seed, "model")
}

/// A fresh model-driven demo session (`gaitlab demo --generator model`, the thesis session) in
/// a temp folder, with the `track` stage switched off ([`no_track`]).
pub fn model_demo(seed: u64) -> (tempfile::TempDir, PathBuf) {
    let (dir, s) = write_demo(seed, "model");
    no_track(&s);
    (dir, s)
}

/// Switch off the `track` stage of a generated session (tests of other stages: tracking the
/// demo's four walks costs about a minute of CPU; `e2e_track_stage` covers it).
pub fn no_track(session: &Path) {
    let text = std::fs::read_to_string(session).unwrap();
    assert!(text.contains("[track]\nenabled = true\n"), "the demo tracks its walks");
    std::fs::write(
        session,
        text.replace("[track]\nenabled = true\n", "[track]\nenabled = false\n"),
    )
    .unwrap();
}

/// The plate-sourced events of an `events` artifact, each with its distance (s) to the nearest
/// event of the same label and side in the generator's truth JSON (`truth/<trial>.json`).
pub fn plate_events_vs_truth(ev: &serde_json::Value, truth: &serde_json::Value) -> Vec<(serde_json::Value, f64)> {
    ev["events"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|e| e["source"].as_str().unwrap().starts_with("plate"))
        .map(|e| {
            let t = e["time_s"].as_f64().unwrap();
            let d = truth["events"]
                .as_array()
                .unwrap()
                .iter()
                .filter(|x| x["label"] == e["label"] && x["context"] == e["context"])
                .map(|x| (x["time_s"].as_f64().unwrap() - t).abs())
                .fold(f64::INFINITY, f64::min);
            (e.clone(), d)
        })
        .collect()
}

/// Copy a folder tree (a pipeline folder of `../shared`, so that tools may write beside it).
pub fn copy_dir(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).unwrap();
    for e in std::fs::read_dir(from).unwrap().flatten() {
        let p = e.path();
        if p.is_dir() {
            copy_dir(&p, &to.join(e.file_name()));
        } else {
            std::fs::copy(&p, to.join(e.file_name())).unwrap();
        }
    }
}

/// The `IKMarkerTask`s of an OpenSim IK or scale setup's text: (marker, apply, weight).
pub fn opensim_ik_marker_tasks(setup: &str) -> Vec<(String, bool, f64)> {
    setup
        .split("<IKMarkerTask")
        .skip(1)
        .map(|block| {
            let name = block.split('"').nth(1).unwrap().to_string();
            let apply = block
                .split("<apply>")
                .nth(1)
                .is_none_or(|s| s.trim_start().starts_with("true"));
            let w: f64 = block
                .split("<weight>")
                .nth(1)
                .and_then(|s| s.split('<').next())
                .and_then(|s| s.trim().parse().ok())
                .unwrap_or(1.0);
            (name, apply, w)
        })
        .collect()
}
