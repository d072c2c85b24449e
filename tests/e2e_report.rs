//! End-to-end: `gaitlab report` builds the clinical report through the cached pipeline, and
//! its numbers match the generator's truth.

mod common;
use common::*;

fn csv_value(csv: &str, trial: &str, key: &str, side: &str) -> f64 {
    for line in csv.lines().skip(1) {
        let f: Vec<&str> = line.split(',').collect();
        if f[0] == trial && f[5] == key && f[8] == side && f[9] == "mean" {
            return f[10].parse().unwrap();
        }
    }
    panic!("no {trial} {key} {side} in the CSV");
}

#[test]
fn report_is_built_cached_and_matches_the_truth() {
    let (dir, s) = demo(31);
    let sp = s.to_str().unwrap();
    let out = run_ok(&["report", sp]);
    let html = std::path::PathBuf::from(stdout(&out).trim());
    // at a stable place beside the session, not inside the cache (issue 19)
    let stem = html.file_stem().unwrap().to_str().unwrap().to_string();
    assert_eq!(
        html.parent().unwrap(),
        s.parent().unwrap().join("reports"),
        "{}",
        html.display()
    );
    let cached = show(&s, "report/session", "report.html");
    assert_eq!(std::fs::read(&html).unwrap(), std::fs::read(&cached).unwrap());
    let text = std::fs::read_to_string(&html).unwrap();
    for needle in [
        "Clinical gait report",
        "Stride length",
        "Cadence",
        "Step width",
        "<svg",
        "@page",
    ] {
        assert!(text.contains(needle), "report lacks {needle}");
    }
    // no network resources (SVG namespaces are names, not loads)
    for bad in [
        "src=\"http",
        "href=\"http",
        "url(http",
        "@import",
        "<script src",
        "<link ",
    ] {
        assert!(
            !text.contains(bad),
            "the report must not load network resources ({bad})"
        );
    }
    let csv = std::fs::read_to_string(html.with_file_name(format!("{stem}_parameters.csv"))).unwrap();
    let truth: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("truth/walk_normal.json")).unwrap()).unwrap();
    let w = &truth["walk"];
    let stride = csv_value(&csv, "walk_normal", "stride_length", "both");
    assert!(
        (stride / w["stride_m"].as_f64().unwrap() - 1.0).abs() < 0.01,
        "stride {stride} vs {}",
        w["stride_m"]
    );
    let width = csv_value(&csv, "walk_normal", "step_width", "both");
    assert!(
        (width / w["step_width_m"].as_f64().unwrap() - 1.0).abs() < 0.01,
        "step width {width}"
    );
    let cycle = csv_value(&csv, "walk_normal", "cycle_time", "both");
    assert!(
        (cycle - w["cycle_s"].as_f64().unwrap()).abs() <= 0.01,
        "cycle {cycle} vs {}",
        w["cycle_s"]
    );
    let speed = csv_value(&csv, "walk_normal", "speed", "both");
    assert!(
        (speed / w["speed_m_s"].as_f64().unwrap() - 1.0).abs() < 0.01,
        "speed {speed}"
    );
    // a second call reuses every artifact
    let again = gaitlab().args(["run", sp]).output().unwrap();
    assert!(ran_nodes(&again).is_empty(), "{}", stderr(&again));
}
