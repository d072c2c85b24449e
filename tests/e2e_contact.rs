//! Issue 15: the `contact_calibration` stage through the pipeline on the generated demo session
//! (the README's, track off): the foot contact model calibrated on the normal walk's measured
//! cycle converges in the staged schedule K → +c → +µ; every parameter lies within its bounds;
//! the contact model's wrench, evaluated by the stage at the solution, agrees with the plates
//! within the consistency tolerance plus the GRF controls' own tracking error, and is zero
//! where no plate is loaded (swing); a step that does not converge fails the node and leaves
//! nothing cached; bad settings are refused with the session file, the table and the key.

mod common;
use common::*;

use gaitlab_pipeline::engine::parquet_io;

const FORCE_TOL_N: f64 = 30.0;

fn with_contact(s: &std::path::Path, extra: &str) {
    let text = std::fs::read_to_string(s).unwrap();
    std::fs::write(
        s,
        format!("{text}\n[contact]\nenabled = true\ntrial = \"walk_normal\"\nintervals = 30\nforce_tol_n = {FORCE_TOL_N}\n{extra}"),
    )
    .unwrap();
}

#[test]
fn contact_calibration_converges_on_the_demo_walk_and_agrees_with_the_plates() {
    // seed 5: 163 + 92 + 73 iterations, about 100 s on 2 idle cores (seed 41 took over 10 min)
    let (_dir, s) = model_demo(5);
    with_contact(&s, "");
    let sp = s.to_str().unwrap();
    let o = run_ok(&["run", sp]);
    assert!(
        ran_nodes(&o).contains(&"contact_calibration/walk_normal".to_string()),
        "{}",
        stderr(&o)
    );
    let st = stdout(&run_ok(&["status", sp]));
    assert!(
        st.lines()
            .any(|l| l.starts_with("contact_calibration/walk_normal") && l.contains("fresh")),
        "{st}"
    );
    let p = read_json(&show(&s, "contact_calibration/walk_normal", "parameters.json"));
    let params = p["parameters"].as_array().unwrap();
    assert_eq!(params.len(), 18, "K, c, mu of 6 groups");
    for x in params {
        let (v, lo, hi) = (
            x["value"].as_f64().unwrap(),
            x["lower"].as_f64().unwrap(),
            x["upper"].as_f64().unwrap(),
        );
        assert!(lo <= v && v <= hi && v.is_finite(), "{x}");
    }
    let steps = read_json(&show(&s, "contact_calibration/walk_normal", "steps.json"));
    let names: Vec<&str> = steps
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x["name"].as_str().unwrap())
        .collect();
    println!("steps {names:?}: {steps}");
    assert_eq!(names.len(), 3, "{names:?}");
    let last = steps.as_array().unwrap().last().unwrap();
    let (cm, ctrl) = (
        last["contact_rmse_grf_n_mean"].as_f64().unwrap(),
        last["rmse_grf_n_mean"].as_f64().unwrap(),
    );
    assert!(
        cm <= FORCE_TOL_N + ctrl + 1.0,
        "contact model vs plates {cm} N (tolerance {FORCE_TOL_N} N + controls {ctrl} N)"
    );
    // the contact model's wrench against the measured one, node by node
    let t = parquet_io::read(&show(&s, "contact_calibration/walk_normal", "contact_grf.parquet")).unwrap();
    let mut loaded = 0;
    for foot in ["calcn_r", "calcn_l"] {
        let cm = t.get(&format!("{foot}_cm_fy")).unwrap();
        let exp = t.get(&format!("{foot}_exp_fy")).unwrap();
        for (a, b) in cm.iter().zip(exp) {
            if *b == 0.0 {
                assert_eq!(*a, 0.0, "{foot}: contact force {a} N where no plate is loaded");
            } else {
                loaded += 1;
                assert!(
                    (a - b).abs() < 2.0 * FORCE_TOL_N,
                    "{foot}: contact {a} N vs plate {b} N"
                );
            }
        }
    }
    assert!(loaded > 30, "{loaded} loaded nodes");

    // the clinical report shows the contact model against the plates (the calibration's motion)
    let html = std::fs::read_to_string(show(&s, "report/session", "report.html")).unwrap();
    let sec = &html[html.find("id=\"contact\"").expect("contact section")..];
    assert!(
        sec.contains("walk_normal – calibration"),
        "{}",
        &sec[..400.min(sec.len())]
    );
    assert!(
        sec.contains(&format!("RMSE {cm:.1} N")),
        "{}",
        &sec[..400.min(sec.len())]
    );
    assert_eq!(
        sec.matches("<figure class=\"panel\"").count(),
        6,
        "3 force components x 2 feet"
    );

    // P4.3 on this session: the DC cycle with the calibrated parameters (the calibration is
    // reused from the cache). The demo's swing foot passes through the floor (the synthetic
    // walk's toes-down swing pitch; branch synth-swing-clearance mends it), so the contact
    // model at every node cannot agree with the plates: the node fails, says where the contact
    // model loads a foot no plate measures, and caches nothing.
    let text = std::fs::read_to_string(&s).unwrap();
    std::fs::write(&s, format!("{text}\n[dc_cycle]\nenabled = true\nmax_iterations = 30\n")).unwrap();
    let o = gaitlab().args(["run", sp]).output().unwrap();
    assert!(!o.status.success());
    let e = stderr(&o);
    let line = e
        .lines()
        .find(|l| l.contains("dc_cycle/walk_normal") && l.contains("not converged"))
        .unwrap_or_else(|| panic!("{e}"));
    assert!(
        line.contains("nothing cached") && line.contains("where no plate measures, at the warm start: calcn_"),
        "{line}"
    );
    let st = stdout(&run_ok(&["status", sp]));
    assert!(
        st.lines()
            .any(|l| l.starts_with("dc_cycle/walk_normal") && !l.contains("fresh")),
        "{st}"
    );
    assert!(
        st.lines()
            .any(|l| l.starts_with("contact_calibration/walk_normal") && l.contains("fresh")),
        "{st}"
    );
    assert_cache_consistent(&s.parent().unwrap().join(".gaitlab"));
}

#[test]
fn an_unconverged_calibration_fails_its_node_and_caches_nothing() {
    let (_dir, s) = model_demo(42);
    with_contact(&s, "max_iterations = 3\n");
    let sp = s.to_str().unwrap();
    let o = gaitlab().args(["run", sp]).output().unwrap();
    assert!(!o.status.success());
    let e = stderr(&o);
    assert!(
        e.lines().any(|l| l.contains("contact_calibration/walk_normal")
            && l.contains("not converged")
            && l.contains("nothing cached")),
        "{e}"
    );
    let st = stdout(&run_ok(&["status", sp]));
    assert!(
        st.lines()
            .any(|l| l.starts_with("contact_calibration/walk_normal") && !l.contains("fresh")),
        "{st}"
    );
    assert_cache_consistent(&s.parent().unwrap().join(".gaitlab"));
}

#[test]
fn bad_contact_settings_are_refused_with_file_table_and_key() {
    let (_dir, s) = model_demo(43);
    let text = std::fs::read_to_string(&s).unwrap();
    let cases: Vec<(String, &str)> = [
        ("layout = \"foot99\"", "layout"),
        ("application = \"toes\"", "application"),
        ("force_tol_n = -1.0", "force_tol_n"),
        ("trial = \"static\"", "not a walking trial"),
    ]
    .iter()
    .map(|(extra, want)| (format!("[contact]\nenabled = true\n{extra}\n"), *want))
    .collect();
    assert_refused(&s, &text, &cases, "contact");
}

/// Each case (text appended to the session, words its error must contain) fails the run with
/// one line naming the session file, `table` and those words.
fn assert_refused(s: &std::path::Path, text: &str, cases: &[(String, &str)], table: &str) {
    for (extra, want) in cases {
        std::fs::write(s, format!("{text}\n{extra}")).unwrap();
        let o = gaitlab().args(["run", s.to_str().unwrap()]).output().unwrap();
        assert!(!o.status.success(), "{extra}");
        let e = stderr(&o);
        let line = e
            .lines()
            .find(|l| l.contains(want))
            .unwrap_or_else(|| panic!("{extra}: {e}"));
        assert!(line.contains("session.toml") && line.contains(table), "{extra}: {line}");
    }
}

#[test]
fn bad_dc_cycle_settings_are_refused_with_file_table_and_key() {
    let (_dir, s) = model_demo(44);
    let text = std::fs::read_to_string(&s).unwrap();
    let on = "[contact]\nenabled = true\n[dc_cycle]\nenabled = true\n";
    let cases: Vec<(String, &str)> = vec![
        // no calibrated contact model upstream
        ("[dc_cycle]\nenabled = true\n".to_string(), "dc_cycle.enabled"),
        (format!("{on}tracked = \"both\"\n"), "tracked"),
        (
            format!("{on}reductions_percent = [70.0, 120.0]\n"),
            "reductions_percent",
        ),
        (format!("{on}trials = [\"static\"]\n"), "not a walking trial"),
    ];
    assert_refused(&s, &text, &cases, "dc_cycle");
}

/// Issue 15, "Real data" through the pipeline: `gaitlab init` on OpenSim's Gait2354 subject01
/// folder (static + walk1 TRC, GRF `.mot` + ExternalLoads), the subject's mass, the built-in
/// HAT model (scaled and registered, gaitlab's own IK and ID), and `[contact]` with the
/// settings that make the real walk solvable (stages/gait/RESULTS.md, "Contact calibration on
/// real data"): a treadmill belt, a free y0, the wider band under 36 N, a soft start, smoother
/// friction and onset, moments tracked from K+c on, 20 intervals, re-solved at 20, 10, 5 N.
/// Every step converges and the contact model meets the goal against the plates
/// (≤ 10 N, ≤ 6 N m; the thesis: 11.1–16.8 N, 6.6–9.9 N m). About 5.5 min on 2 shared cores
/// (measured: 704 iterations, 245.6 s for the calibration, 6.9 N / 3.9 N m):
/// `cargo test --release -p gaitlab-pipeline --test e2e_contact -- --ignored --nocapture`.
#[test]
#[ignore = "about 5.5 min; run with --ignored"]
fn contact_calibration_converges_on_opensims_subject01_treadmill_walk() {
    let Some(data) = shared_data() else { return };
    let pipe = data.join("opensim-models/Pipelines/Gait2354_Simbody");
    let dir = tempfile::tempdir().unwrap();
    for f in [
        "subject01_static.trc",
        "subject01_walk1.trc",
        "subject01_walk1_grf.mot",
        "subject01_walk1_grf.xml",
    ] {
        std::fs::copy(pipe.join(f), dir.path().join(f)).unwrap();
    }
    run_ok(&["init", dir.path().to_str().unwrap()]);
    let s = dir.path().join("session.toml");
    let text: Vec<String> = std::fs::read_to_string(&s)
        .unwrap()
        .lines()
        .map(|l| {
            if l.starts_with("mass_kg =") {
                "mass_kg = 72.6".to_string()
            } else if l.starts_with("variant =") {
                "variant = \"hat\"".to_string()
            } else {
                l.to_string()
            }
        })
        .collect();
    std::fs::write(
        &s,
        text.join("\n")
            + "\n[id]\nenabled = true\n\n[contact]\nenabled = true\nintervals = 20\nretighten_n = [20.0, 10.0, 5.0]\n\
               max_iterations = 500\ntreadmill = true\nfree_resting_length = true\nconsistency_load_n = 36.0\n\
               start_stiffness_n_per_m = 1.0e4\nfriction_latching_velocity_m_per_s = 0.2\nonset_width_m = 5.0e-4\n\
               track_moments = true\n",
    )
    .unwrap();
    let o = run_ok(&["run", s.to_str().unwrap()]);
    assert!(
        ran_nodes(&o).contains(&"contact_calibration/subject01_walk1".to_string()),
        "{}",
        stderr(&o)
    );
    println!(
        "{}",
        std::fs::read_to_string(show(&s, "contact_calibration/subject01_walk1", "steps.md")).unwrap()
    );
    let steps = read_json(&show(&s, "contact_calibration/subject01_walk1", "steps.json"));
    let steps = steps.as_array().unwrap();
    assert_eq!(steps.len(), 6, "K, K+c, K+c+mu, then 20, 10, 5 N");
    for st in steps {
        assert_eq!(st["status"], "converged", "{st}");
    }
    let last = steps.last().unwrap();
    let (f, m) = (
        last["contact_rmse_grf_n_mean"].as_f64().unwrap(),
        last["contact_rmse_grm_nm_mean"].as_f64().unwrap(),
    );
    assert!(f <= 10.0 && m <= 6.0, "contact model vs plates {f:.2} N, {m:.2} N m");
    // the belt: the feet move at about −1.1 m/s in x in stance
    let p = read_json(&show(&s, "contact_calibration/subject01_walk1", "parameters.json"));
    let v = p["ground_velocity_m_per_s"][0].as_f64().unwrap();
    assert!(v < -1.0 && v > -1.3, "{p}");
    // 6 groups × K, c, µ, y0, each within its bounds up to the solver's bound relaxation
    let params = p["parameters"].as_array().unwrap();
    assert_eq!(params.len(), 24);
    for x in params {
        let (v, lo, hi) = (
            x["value"].as_f64().unwrap(),
            x["lower"].as_f64().unwrap(),
            x["upper"].as_f64().unwrap(),
        );
        let slack = 1e-6 * (hi - lo);
        assert!(lo - slack <= v && v <= hi + slack, "{x}");
    }
}
