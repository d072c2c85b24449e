//! End-to-end `track` stage on the model-driven demo: D2 tracking of the plate-measured gait
//! cycle of the normal walk (body model) and of the PASS, ACT40 and ACT60 crutch-orthosis walks
//! (crutch-welded model with the orthoses, crutch tip loads) converges at full residual
//! reduction, and the dynamically
//! consistent motion it returns is the generator's truth (which is dynamically consistent by
//! construction) within 1° RMS per rotational coordinate; a solve that does not converge fails
//! the node and leaves nothing cached.

mod common;
use common::*;

use gaitlab_pipeline::engine::parquet_io;

fn interp(t: &[f64], y: &[f64], x: f64) -> f64 {
    let j = t.partition_point(|&v| v <= x).clamp(1, t.len() - 1);
    let w = (x - t[j - 1]) / (t[j] - t[j - 1]);
    y[j - 1] * (1.0 - w) + y[j] * w
}

#[test]
fn track_stage_recovers_the_truth_and_refuses_to_cache_a_failed_solve() {
    let dir = tempfile::tempdir().unwrap();
    run_ok(&["demo", dir.path().to_str().unwrap(), "--seed", "7"]);
    let s = dir.path().join("session.toml");
    let sp = s.to_str().unwrap();
    let o = run_ok(&["run", sp]);
    let ran = ran_nodes(&o);
    let crutch_bodies = vec!["calcn_l", "calcn_r", "r_crutch_body", "l_crutch_body"];
    for (trial, bodies) in [
        ("walk_normal", vec!["calcn_l", "calcn_r"]),
        ("walk_pass", crutch_bodies.clone()),
        ("walk_act40", crutch_bodies.clone()),
        ("walk_act60", crutch_bodies.clone()),
    ] {
        assert!(ran.contains(&format!("track/{trial}")), "{}", stderr(&o));
        check_trial(&s, dir.path(), trial, &bodies);
    }
    let st = stdout(&run_ok(&["status", sp]));
    assert!(st.lines().all(|l| l.contains(" fresh")), "{st}");

    // an iteration limit it cannot meet: the node fails with the solver's reason, nothing cached
    let text = std::fs::read_to_string(&s).unwrap();
    assert!(text.contains("[track]\nenabled = true\n"));
    std::fs::write(
        &s,
        text.replace(
            "[track]\nenabled = true\n",
            "[track]\nenabled = true\nmax_iterations = 3\n",
        ),
    )
    .unwrap();
    let o = gaitlab().args(["run", sp]).output().unwrap();
    assert!(!o.status.success(), "a failed solve must fail the run");
    let err = stderr(&o);
    assert!(
        err.contains("track/walk_normal") && err.contains("did not succeed"),
        "{err}"
    );
    assert!(err.contains("MaxIterations"), "{err}");
    let st = stdout(&run_ok(&["status", sp]));
    let line = st
        .lines()
        .find(|l| l.contains("track/walk_normal"))
        .expect("status lists track");
    assert!(!line.contains(" fresh"), "a failed solve was cached: {line}");
}

fn check_trial(s: &std::path::Path, dir: &std::path::Path, trial: &str, bodies: &[&str]) {
    let node = format!("track/{trial}");
    let sum = read_json(&show(s, &node, "summary.json"));
    assert_eq!(sum["status"], "converged", "{trial}: {sum}");
    assert_eq!(sum["formulation"], "D2");
    assert_eq!(sum["n_nodes"], 51);
    let grf: Vec<String> = serde_json::from_value(sum["grf_bodies"].clone()).unwrap();
    assert_eq!(grf, bodies, "{trial}: ground-reaction bodies");
    // a whole cycle between two plate-measured strikes of one side
    let (t0, t1) = (sum["t0"].as_f64().unwrap(), sum["tf"].as_f64().unwrap());
    let cycle = if trial == "walk_normal" { 1.1 } else { 2.0 };
    assert!(
        (t1 - t0 - cycle).abs() < 0.1,
        "{trial}: cycle {t0}-{t1} s (the generator's is {cycle} s)"
    );
    let before: Vec<f64> = serde_json::from_value(sum["residual_rms_before"].clone()).unwrap();
    let after: Vec<f64> = serde_json::from_value(sum["residual_rms_after"].clone()).unwrap();
    for j in 0..6 {
        // full reduction: every residual within 5 % of its experimental RMS (+ solver tolerance)
        assert!(
            after[j] <= 0.05 * before[j] * 1.02,
            "{trial} residual {j}: {} -> {}",
            before[j],
            after[j]
        );
    }
    assert!(sum["residual_reduction_percent_mean"].as_f64().unwrap() >= 95.0);
    eprintln!(
        "track {trial}: {} iterations, {:.1} s, reduction {:.2} %",
        sum["iterations"], sum["solve_s"], sum["residual_reduction_percent_mean"]
    );
    // the DC motion against the generator's truth (interpolated at the mesh nodes)
    let sol = parquet_io::read(&show(s, &node, "solution.parquet")).unwrap();
    let truth = parquet_io::read(&dir.join(format!("truth/{trial}_q.parquet"))).unwrap();
    let tt = truth.get("time_s").unwrap();
    let ts = sol.get("time_s").unwrap();
    let (mut worst, mut worst_m) = ((String::new(), 0.0f64), 0.0f64);
    for c in truth.names().iter().filter(|c| **c != "time_s") {
        let Some(x) = sol.get(c) else { continue };
        let y = truth.get(c).unwrap();
        let rms = (ts
            .iter()
            .zip(x)
            .map(|(&t, v)| (v - interp(tt, y, t)).powi(2))
            .sum::<f64>()
            / ts.len() as f64)
            .sqrt();
        if ["pelvis_tx", "pelvis_ty", "pelvis_tz"].contains(&c.as_str()) {
            assert!(rms < 0.01, "{trial} {c}: {rms} m RMS from the truth");
            worst_m = worst_m.max(rms);
        } else {
            let deg = rms.to_degrees();
            eprintln!("track {trial} {c}: {deg:.3} deg RMS from the truth");
            assert!(deg < 1.0, "{trial} {c}: {deg:.3} deg RMS from the truth");
            if deg > worst.1 {
                worst = (c.to_string(), deg);
            }
        }
    }
    eprintln!(
        "track {trial}: worst coordinate {} {:.3} deg, pelvis {:.2} mm RMS from the truth",
        worst.0,
        worst.1,
        worst_m * 1e3
    );
}
