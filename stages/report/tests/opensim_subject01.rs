//! OpenSim's Gait2354 example walk (`subject01_walk1.trc`, 60 Hz, y up, mm;
//! `subject01_walk1_grf.mot`, 600 Hz; `ground_force_*` acts on calcn_r, `1_ground_force_*` on
//! calcn_l, see `subject01_walk1_grf.xml`).
//!
//! Hand computation (done once with a 20-line script over the two text files):
//!
//! * Events: where the vertical GRF crosses 20 N, linearly interpolated between the 600 Hz
//!   samples. Right (`ground_force_vy`): off 0.16481, strike 0.61818, off 1.40865,
//!   strike 1.85222 s. Left (`1_ground_force_vy`, already 20.5 N and rising at t = 0): off
//!   0.78823, strike 1.24519, off 2.01709, strike 2.45880 s.
//! * Cycles: right 0.61818 → 1.85222 s (T_R = 1.23405 s), left 1.24519 → 2.45880 s
//!   (T_L = 1.21361 s). Cadence = 120 / T: R 97.241, L 98.878, mean 98.060 steps/min.
//! * Stance: R (1.40865 − 0.61818) / 1.23405 = 64.06 %, L (2.01709 − 1.24519) / 1.21361 =
//!   63.60 %. Double support (both feet loaded): R cycle (0.78823 − 0.61818) + (1.40865 −
//!   1.24519) = 27.03 %, L cycle 27.05 %.
//! * The pelvis markers (R.ASIS, L.ASIS, V.Sacral) stay within ±2 cm in x over the 2.5 s: this
//!   is treadmill walking, so the heels' displacement between strikes is not a stride. Walking
//!   direction: opposite to the stance heels' mean velocity (−0.90 m/s in x, 0.8° off the x axis,
//!   so lengths are read along x). Step length at a strike = x(this heel) − x(other heel), heel
//!   positions linearly interpolated between the 60 Hz frames: RHS 0.61818: 0.80009 − 0.14985 =
//!   0.65024 m; LHS 1.24519: 0.79153 − 0.12986 = 0.66167 m; RHS 1.85222: 0.66573 m; LHS
//!   2.45880: 0.66247 m. Stride (belt frame) = the two steps inside it: R 0.66167 + 0.66573 =
//!   1.32739 m, L 0.66573 + 0.66247 = 1.32820 m, mean 1.32780 m; speed R 1.0756, L 1.0944 m/s.
//! * Step width at the strikes (|z| difference): RHS 0.61818 0.16007 m, LHS 1.24519 0.13225 m.

use gaitlab_opensim::storage::read_storage;
use gaitlab_opensim::trc::read_trc;
use gaitlab_report::*;

fn data_dir() -> Option<std::path::PathBuf> {
    let d = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../../shared/data/opensim-models/Pipelines/Gait2354_Simbody");
    if d.join("subject01_walk1.trc").is_file() {
        return Some(d);
    }
    if std::env::var_os("CI").is_some() {
        panic!(
            "shared data missing: {} (expected shared/data beside the clone; CI must provide it)",
            d.display()
        );
    }
    eprintln!(
        "NOTICE: {} not found; skipping the OpenSim subject01 check outside CI",
        d.display()
    );
    None
}

fn close(what: &str, got: f64, want: f64, tol: f64) {
    println!("{what:<28} library {got:>10.5}   hand {want:>10.5}");
    assert!(
        (got - want).abs() <= tol,
        "{what}: library {got} vs hand {want} (tolerance {tol})"
    );
}

#[test]
fn subject01_stride_cadence_stance_match_the_hand_computation() {
    let Some(d) = data_dir() else { return };
    let markers = read_trc(d.join("subject01_walk1.trc")).unwrap();
    let grf = read_storage(d.join("subject01_walk1_grf.mot")).unwrap();
    let forces = forces_from_columns(
        &grf.table,
        &[
            ("right_foot", ["ground_force_vx", "ground_force_vy", "ground_force_vz"]),
            (
                "left_foot",
                ["1_ground_force_vx", "1_ground_force_vy", "1_ground_force_vz"],
            ),
        ],
    )
    .unwrap();
    let events = events_from_forces(&forces, 20.0, 1).unwrap();
    for e in &events {
        println!("{:<12} {:<6} {:.5}", e.label, e.context, e.time_s);
    }
    assert_eq!(events.len(), 8);
    let cfg = ParamConfig {
        vertical_axis: 1,
        markers: MarkerNames {
            left_heel: "L.Heel".into(),
            right_heel: "R.Heel".into(),
            left_toe: "L.Toe.Tip".into(),
            right_toe: "R.Toe.Tip".into(),
            left_asis: "L.ASIS".into(),
            right_asis: "R.ASIS".into(),
            left_thigh_proximal: "L.ASIS".into(),
            right_thigh_proximal: "R.ASIS".into(),
            left_knee: "L.Shank.Upper".into(),
            right_knee: "R.Shank.Upper".into(),
            pelvis: vec!["R.ASIS".into(), "L.ASIS".into(), "V.Sacral".into()],
            com: vec!["R.ASIS".into(), "L.ASIS".into(), "V.Sacral".into()],
            ..Default::default()
        },
        ..Default::default()
    };
    let td = TrialData {
        name: "subject01_walk1".into(),
        condition: "treadmill".into(),
        motion: MotionType::Normal,
        mass_kg: 72.6,
        height_m: 1.80,
        markers,
        events,
        forces: Some(forces),
        ..Default::default()
    };
    let r = parameters(&td, &cfg).unwrap();
    println!(
        "frame: {} forward {:?}; pelvis speed {:.3} m/s; notes {:?}",
        r.frame.method, r.frame.forward, r.frame.pelvis_speed_m_s, r.notes
    );
    assert!(r.treadmill, "the pelvis does not travel: treadmill");
    let ang = r.frame.forward[2].atan2(r.frame.forward[0]).to_degrees();
    assert!(ang.abs() < 3.0, "forward {:?}", r.frame.forward);
    assert_eq!(r.left_cycles.len(), 1);
    assert_eq!(r.right_cycles.len(), 1);
    let p = |k: &str| r.get(k).unwrap_or_else(|| panic!("no {k}"));
    close("cycle time R (s)", p("cycle_time").right.mean, 1.23405, 1e-4);
    close("cycle time L (s)", p("cycle_time").left.mean, 1.21361, 1e-4);
    close("cadence R (steps/min)", p("cadence").right.mean, 97.241, 0.01);
    close("cadence L (steps/min)", p("cadence").left.mean, 98.878, 0.01);
    close("cadence mean (steps/min)", p("cadence").value.mean, 98.060, 0.01);
    close("stance R (%)", p("stance").right.mean, 64.06, 0.01);
    close("stance L (%)", p("stance").left.mean, 63.60, 0.01);
    close("double support R (%)", p("double_support").right.mean, 27.03, 0.01);
    close("double support L (%)", p("double_support").left.mean, 27.05, 0.01);
    // lengths: the inferred direction is 0.8° off x, so the 0.13–0.16 m lateral heel
    // separation adds up to ±2 mm to a step: within 0.5 % here, exact along +x below
    for (what, got, want) in [
        (
            "step length R at 0.618 (m)",
            p("step_length").right.per_cycle[0],
            0.65024,
        ),
        (
            "step length L at 1.245 (m)",
            p("step_length").left.per_cycle[0],
            0.66167,
        ),
        ("stride length R (m)", p("stride_length").right.mean, 1.32739),
        ("stride length L (m)", p("stride_length").left.mean, 1.32820),
        ("stride length mean (m)", p("stride_length").value.mean, 1.32780),
        ("speed R (m/s)", p("speed").right.mean, 1.0756),
        ("speed L (m/s)", p("speed").left.mean, 1.0944),
    ] {
        close(what, got, want, 0.005 * want);
    }
    let rx = parameters(
        &td,
        &ParamConfig {
            progression: "+x".into(),
            ..cfg.clone()
        },
    )
    .unwrap();
    let q = |k: &str| rx.get(k).unwrap();
    close(
        "[+x] step length R (m)",
        q("step_length").right.per_cycle[0],
        0.65024,
        1e-5,
    );
    close(
        "[+x] step length L (m)",
        q("step_length").left.per_cycle[0],
        0.66167,
        1e-5,
    );
    close("[+x] stride length R (m)", q("stride_length").right.mean, 1.32739, 2e-5);
    close("[+x] stride length L (m)", q("stride_length").left.mean, 1.32820, 2e-5);
    close("[+x] step width R (m)", q("step_width").right.mean, 0.16007, 1e-5);
    close("[+x] step width L (m)", q("step_width").left.mean, 0.13225, 1e-5);
    let pk = p("peak_force_foot");
    println!("peak foot force L {:.1} R {:.1} %BW", pk.left.mean, pk.right.mean);
    assert!(pk.left.mean > 100.0 && pk.left.mean < 130.0);
}
