//! Issue 19: artifacts are reproducible. The README's demo (the model generator: every stage,
//! track included) generated twice with one seed and run once with `-j 1` and once with `-j 2`
//! gives the same objects (same keys) with byte-identical files: the manifests aside (they
//! record when and how long), and in `track`'s summary its two wall-clock times (`solve_s`,
//! `total_s`), which are compared as present and positive.

mod common;
use common::*;

use std::collections::BTreeMap;
use std::path::Path;

/// Every file under `objects/`, by its path relative to the cache.
fn objects(session: &Path) -> BTreeMap<String, Vec<u8>> {
    let root = session.parent().unwrap().join(".gaitlab");
    let mut out = BTreeMap::new();
    let mut stack = vec![root.join("objects")];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap().flatten() {
            let p = e.path();
            if p.is_dir() {
                stack.push(p);
            } else {
                let rel = p.strip_prefix(&root).unwrap().to_string_lossy().to_string();
                out.insert(rel, std::fs::read(&p).unwrap());
            }
        }
    }
    out
}

/// A track summary without its wall-clock times (checked to be there and positive).
fn without_times(bytes: &[u8], what: &str) -> serde_json::Value {
    let mut v: serde_json::Value = serde_json::from_slice(bytes).unwrap();
    for k in ["solve_s", "total_s"] {
        let t = v[k].as_f64().unwrap_or_else(|| panic!("{what}: no {k}"));
        assert!(t > 0.0, "{what}: {k} = {t}");
        v.as_object_mut().unwrap().remove(k);
    }
    v
}

#[test]
fn the_demo_gives_byte_identical_artifacts_across_runs_and_job_counts() {
    let (_a, sa) = readme_demo(5);
    let (_b, sb) = readme_demo(5);
    // the generated session itself is reproducible
    for f in ["walk_normal.c3d", "walk_pass.c3d", "static.c3d"] {
        let (x, y) = (sa.with_file_name(f), sb.with_file_name(f));
        assert_eq!(std::fs::read(&x).unwrap(), std::fs::read(&y).unwrap(), "{f}");
    }
    run_ok(&["run", sa.to_str().unwrap(), "-j", "1"]);
    run_ok(&["run", sb.to_str().unwrap(), "-j", "2"]);
    let (oa, ob) = (objects(&sa), objects(&sb));
    assert_eq!(
        oa.keys().collect::<Vec<_>>(),
        ob.keys().collect::<Vec<_>>(),
        "the same nodes under the same keys"
    );
    let mut compared = 0;
    for (k, x) in &oa {
        let y = &ob[k];
        if k.ends_with("manifest.json") {
            continue;
        }
        if k.starts_with("objects/track/") && k.ends_with("summary.json") {
            assert_eq!(without_times(x, k), without_times(y, k), "{k}");
        } else {
            assert!(x == y, "{k}: the two runs differ");
        }
        compared += 1;
    }
    // every stage of the demo has artifacts here (track, id, ik, report ... )
    for stage in [
        "ingest",
        "sync",
        "events",
        "scale",
        "ik",
        "id",
        "track",
        "crutch_forces",
        "parameters",
        "report",
    ] {
        assert!(
            oa.keys().any(|k| k.starts_with(&format!("objects/{stage}/"))),
            "no {stage} artifacts"
        );
    }
    assert!(compared > 100, "{compared} files compared");
}
