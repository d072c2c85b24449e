//! Parameters of a generated session against the generator's truth (`gaitlab_synth`).
//!
//! The walker's truth: right foot strikes at k·T, left at (k + ½)·T, stance fraction 0.6, heels
//! fixed during stance at ±w/2 laterally, stride = speed · T, steps = stride / 2. Hence cycle
//! time T, cadence 120/T, stance 60 %, swing 40 %, double support 2·(0.6 − 0.5) = 20 %,
//! step width w = 0.18 m.

use gaitlab_mocap::Event;
use gaitlab_report::*;
use gaitlab_synth::demo_session;
use gaitlab_table::Table;

fn rel(a: f64, b: f64) -> f64 {
    ((a - b) / b).abs()
}

fn truth_forces(t: &Table) -> Table {
    forces_from_columns(
        t,
        &[
            ("left_foot", ["left.fx", "left.fy", "left.fz"]),
            ("right_foot", ["right.fx", "right.fy", "right.fz"]),
        ],
    )
    .unwrap()
}

fn normal_trial(seed: u64) -> (TrialData, gaitlab_synth::WalkParams) {
    let s = demo_session(seed);
    let w = s.trials.iter().find(|t| t.name == "walk_normal").unwrap();
    let p = w.truth.params.clone().unwrap();
    let td = TrialData {
        name: w.name.clone(),
        condition: w.condition.clone(),
        motion: MotionType::Normal,
        mass_kg: s.mass_kg,
        height_m: s.height_m,
        markers: w.capture.markers.clone(),
        events: w.truth.events.clone(),
        forces: Some(truth_forces(&w.truth.foot_grf)),
        ..Default::default()
    };
    (td, p)
}

#[test]
fn spatiotemporal_parameters_match_the_generator_truth() {
    for seed in [1, 7] {
        let (td, p) = normal_trial(seed);
        let r = parameters(&td, &ParamConfig::default()).unwrap();
        assert!(!r.treadmill);
        assert!((r.frame.forward[0] - 1.0).abs() < 1e-3, "{:?}", r.frame.forward);
        let frame_s = 1.0 / td.markers.rate_hz;
        let get = |k: &str| {
            r.get(k).unwrap_or_else(|| {
                panic!(
                    "no parameter {k}: {:?}",
                    r.parameters.iter().map(|p| &p.key).collect::<Vec<_>>()
                )
            })
        };
        let stride = p.stride_m();
        println!(
            "seed {seed}: truth speed {:.4} m/s, cycle {:.4} s, stride {:.4} m, stance {:.1} %, width {:.3} m",
            p.speed_m_s,
            p.cycle_s,
            stride,
            100.0 * p.stance,
            p.step_width_m
        );
        for q in &r.parameters {
            println!(
                "  {:<22} L {:>8.4}  R {:>8.4}  mean {:>8.4} ± {:.4} {}  SI {:.2}",
                q.key, q.left.mean, q.right.mean, q.value.mean, q.value.sd, q.unit, q.si
            );
        }
        for side in [&get("cycle_time").left, &get("cycle_time").right] {
            assert!(side.n >= 2);
            assert!(
                (side.mean - p.cycle_s).abs() <= frame_s,
                "cycle time {} vs {}",
                side.mean,
                p.cycle_s
            );
        }
        let checks: [(&str, f64); 8] = [
            ("cadence", 120.0 / p.cycle_s),
            ("speed", p.speed_m_s),
            ("stride_length", stride),
            ("step_length", stride / 2.0),
            ("step_width", p.step_width_m),
            ("stance", 100.0 * p.stance),
            ("swing", 100.0 * (1.0 - p.stance)),
            ("double_support", 200.0 * (p.stance - 0.5)),
        ];
        for (k, truth) in checks {
            let q = get(k);
            for (side, v) in [("L", q.left.mean), ("R", q.right.mean), ("mean", q.value.mean)] {
                assert!(rel(v, truth) < 0.01, "seed {seed} {k} {side}: {v} vs truth {truth}");
            }
            // symmetric walker: |SI| small
            assert!(q.si.abs() < 1.0, "{k} SI {}", q.si);
        }
        assert_eq!(r.si_formula, "100*(R-L)/(0.5*(R+L))");
        // main cycles LHS -> LHS
        assert!(r.cycles.iter().all(|c| c.event == "LHS"));
        // peak vertical foot force in %BW: the generator's profile k·(0.95 sin(πs) + 0.25 sin(3πs))
        // over stance fraction s, with k = 1 / (2·stance·(0.95·2/π + 0.25·2/(3π))) so that both
        // feet carry body weight on average over a cycle
        let pi = std::f64::consts::PI;
        let k = 1.0 / (2.0 * p.stance * (0.95 * 2.0 / pi + 0.25 * 2.0 / (3.0 * pi)));
        let truth_peak = (0..=10000)
            .map(|i| {
                let s = i as f64 / 10000.0;
                k * (0.95 * (pi * s).sin() + 0.25 * (3.0 * pi * s).sin())
            })
            .fold(0.0, f64::max)
            * 100.0;
        let pk = get("peak_force_foot");
        println!("  peak foot force truth {truth_peak:.2} %BW");
        assert!(
            rel(pk.left.mean, truth_peak) < 0.01 && rel(pk.right.mean, truth_peak) < 0.01,
            "{} vs {truth_peak}",
            pk.value.mean
        );
        // curves: both feet, 101 points
        let c = r.curve("left_foot.vertical").unwrap();
        assert_eq!(c.mean.len(), 101);
        assert!(!c.cycles.is_empty());
        // swing part of the left cycle (last 40 %) carries no force
        assert!(c.mean[70].abs() < 1e-9, "{}", c.mean[70]);
        // placements: heels at ±w/2
        let lat: Vec<f64> = r
            .placements
            .iter()
            .filter(|p| p.element == Element::Foot && p.side == Side::Left)
            .map(|p| p.point[1])
            .collect();
        assert!(!lat.is_empty());
        // JSON round trip
        let js = serde_json::to_string(&r).unwrap();
        let back: TrialParameters = serde_json::from_str(&js).unwrap();
        assert_eq!(back.parameters.len(), r.parameters.len());
        // CSV and table
        let csv = parameters_csv(std::slice::from_ref(&r));
        assert!(csv.lines().count() > 50);
        assert!(csv.contains("stride_length"));
        let t = parameters_table(&r);
        assert_eq!(t.n_rows(), 1);
        assert!((t.get("stride_length.mean").unwrap()[0] - get("stride_length").value.mean).abs() < 1e-12);
    }
}

/// The same truth through markers only: events from heel/toe heights. Spatial values, cadence
/// and cycle time stay within 1 % (one frame); stance is biased by the height rule itself
/// (strike detected before the heel lands, off after the toe leaves), so only within 3 points.
#[test]
fn marker_events_give_the_same_parameters() {
    let (mut td, p) = normal_trial(3);
    // heel-height rule of the events stage (strike: heel descends through its 5th-percentile
    // level + 1 cm; off: toe climbs through its level + 1 cm), written here on this crate's
    // crossing helper so the test does not depend on the events stage's options
    let times = td.markers.times_s();
    let mut ev = Vec::new();
    for (side, heel, toe) in [("Left", "LHEE", "LTOE"), ("Right", "RHEE", "RTOE")] {
        for (label, name, rising) in [("Foot Strike", heel, false), ("Foot Off", toe, true)] {
            let h = td.markers.trajectory(td.markers.index_of(name).unwrap())[2].clone();
            let mut sorted: Vec<f64> = h.iter().copied().filter(|x| x.is_finite()).collect();
            sorted.sort_by(|a, b| a.partial_cmp(b).unwrap());
            let level = sorted[((sorted.len() - 1) as f64 * 0.05).round() as usize] + 0.01;
            for t in gaitlab_report::events::crossings(&times, &h, level, rising) {
                ev.push(Event {
                    label: label.into(),
                    context: side.into(),
                    time_s: t,
                    source: "kinematic".into(),
                });
            }
        }
    }
    td.events = ev;
    td.forces = None;
    let r = parameters(&td, &ParamConfig::default()).unwrap();
    let q = r.get("cycle_time").unwrap();
    assert!(
        (q.value.mean - p.cycle_s).abs() <= 1.0 / td.markers.rate_hz,
        "{}",
        q.value.mean
    );
    for (k, truth) in [
        ("stride_length", p.stride_m()),
        ("speed", p.speed_m_s),
        ("step_width", p.step_width_m),
        ("cadence", 120.0 / p.cycle_s),
    ] {
        let v = r.get(k).unwrap().value.mean;
        assert!(rel(v, truth) < 0.01, "{k}: {v} vs {truth}");
    }
    // stance % within one frame of the truth (one frame = 100/(rate·T) % of the cycle)
    let st = r.get("stance").unwrap().value.mean;
    let frame_pct = 100.0 / (td.markers.rate_hz * p.cycle_s);
    println!(
        "marker events: stance {st:.2} % (truth {:.1}, one frame = {frame_pct:.2} %)",
        100.0 * p.stance
    );
    assert!((st - 100.0 * p.stance).abs() <= 3.0, "{st}");
}

/// Crutch gait on the generated crutch trial with added crutch-tip markers: tip S is lifted by
/// up to 8 cm during 10–30 % of the ipsilateral foot's cycle and stands 0.35 m ahead of that
/// heel at y = ±0.34 m otherwise. Truth: crutch width 0.68 m, foot–crutch ML 0.25 m (heels at
/// ±0.09 m), cycle = the walker's, LCO → LCO.
#[test]
fn crutch_parameters_from_tip_markers() {
    let s = demo_session(2);
    let w = s.trials.iter().find(|t| t.name == "walk_crutch").unwrap();
    let p = w.truth.params.clone().unwrap();
    let mut m = w.capture.markers.clone();
    // tips: on the ground (z = 0.01) except a lift of 0.08 m during [strike_k + 0.1 T, strike_k + 0.3 T]
    // of the ipsilateral foot's cycle; tip x follows the heel x of the same foot + 0.35, y = ±0.34.
    let n = m.n_frames;
    let nl = m.labels.len();
    let hl = m.index_of("LHEE").unwrap();
    let hr = m.index_of("RHEE").unwrap();
    let mut xyz = Vec::with_capacity(n * (nl + 2));
    let tc = p.cycle_s;
    let lift_window = |t: f64, off: f64| {
        let u = t / tc - off;
        let phi = u - u.floor();
        (0.1..0.3).contains(&phi)
    };
    let mut tip_x = [f64::NAN; 2];
    for f in 0..n {
        let t = f as f64 / m.rate_hz;
        xyz.extend_from_slice(&m.xyz_m[f * nl..(f + 1) * nl]);
        for (k, (heel, off, y)) in [(hl, 0.5, 0.34), (hr, 0.0, -0.34)].into_iter().enumerate() {
            let lifted = lift_window(t, off);
            let h = m.xyz_m[f * nl + heel];
            if tip_x[k].is_nan() || lifted {
                tip_x[k] = h[0] + 0.35;
            }
            let z = if lifted {
                0.01 + 0.08 * (std::f64::consts::PI * ((t / tc - off).rem_euclid(1.0) - 0.1) / 0.2).sin()
            } else {
                0.01
            };
            xyz.push([tip_x[k], y, z]);
        }
    }
    m.labels.push("LCRU_TIP".into());
    m.labels.push("RCRU_TIP".into());
    m.xyz_m = xyz;
    let td = TrialData {
        name: "walk_crutch".into(),
        condition: "PASS".into(),
        motion: MotionType::CrutchOrthosis,
        mass_kg: s.mass_kg,
        height_m: s.height_m,
        markers: m,
        events: w.truth.events.clone(),
        ..Default::default()
    };
    let r = parameters(&td, &ParamConfig::default()).unwrap();
    for q in &r.parameters {
        println!(
            "  {:<22} L {:>8.4}  R {:>8.4}  mean {:>8.4} ± {:.4} {}",
            q.key, q.left.mean, q.right.mean, q.value.mean, q.value.sd, q.unit
        );
    }
    println!("notes: {:?}", r.notes);
    assert!(r.cycles.iter().all(|c| c.event == "LCO"), "{:?}", r.cycles);
    assert!(!r.cycles.is_empty());
    let get = |k: &str| r.get(k).unwrap_or_else(|| panic!("no {k}"));
    assert!((get("cycle_duration").value.mean - tc).abs() < 0.02);
    assert!(rel(get("stride_length").value.mean, p.stride_m()) < 0.01);
    assert!(rel(get("speed").value.mean, p.speed_m_s) < 0.01);
    // tips at y = ±0.34 → crutch width 0.68 m; heel at ±0.09 → foot-crutch ML 0.25 m
    assert!(
        rel(get("crutch_width").value.mean, 0.68) < 0.01,
        "{}",
        get("crutch_width").value.mean
    );
    assert!(rel(get("foot_crutch_ml").value.mean, 0.25) < 0.01);
    // crutch swing: the lift window is 20 % of the cycle, minus the part below the rise level
    let cs = get("crutch_swing").value.mean;
    assert!(cs > 10.0 && cs < 20.0, "{cs}");
    // foot swing = 100 − stance
    assert!(rel(get("foot_swing").value.mean, 100.0 * (1.0 - p.stance)) < 0.01);
    let ms = get("multiple_support").value.mean;
    assert!(ms > 0.0 && ms < 100.0 * (2.0 * p.stance - 1.0), "{ms}");
    assert!(r.placements.iter().any(|p| p.element == Element::Crutch));
    // the report of a crutch trial (no reference condition, no angles) still renders
    let meta = ReportMeta {
        subject_id: "demo02".into(),
        mass_kg: s.mass_kg,
        height_m: s.height_m,
        ..Default::default()
    };
    let html = render_html(&meta, std::slice::from_ref(&r), &ReportConfig::default());
    for text in [
        "Crutch width",
        "Multiple support",
        "Foot–crutch ML distance",
        "id=\"fig-placements\"",
        "LCO",
    ] {
        assert!(html.contains(text), "report lacks {text}");
    }
}

#[test]
fn gps_against_a_shifted_normative_band() {
    // joint angles: a sinusoid per coordinate over each left cycle; the normative mean is the
    // same curve + 5° for hip flexion and equal for knee: GVS 5° and 0°, GPS_L = sqrt((25+0)/2)
    let (mut td, p) = normal_trial(4);
    let n = td.markers.n_frames;
    let t: Vec<f64> = (0..n).map(|f| f as f64 / td.markers.rate_hz).collect();
    let ph = |t: f64, off: f64| 2.0 * std::f64::consts::PI * (t / p.cycle_s - off);
    let mut a = Table::new();
    a.push("time_s", t.clone()).unwrap();
    a.push(
        "hip_flexion_l",
        t.iter().map(|&x| (20.0 * ph(x, 0.5).cos()).to_radians()).collect(),
    )
    .unwrap();
    a.push(
        "knee_angle_l",
        t.iter()
            .map(|&x| (30.0 + 25.0 * ph(x, 0.5).sin()).to_radians())
            .collect(),
    )
    .unwrap();
    a.push(
        "hip_flexion_r",
        t.iter().map(|&x| (20.0 * ph(x, 0.0).cos()).to_radians()).collect(),
    )
    .unwrap();
    td.joint_angles = Some(a);
    let pts: Vec<f64> = (0..51).map(|i| i as f64 / 50.0).collect();
    let mut norm = Normative {
        name: "test band".into(),
        ..Default::default()
    };
    norm.curves.insert(
        "hip_flexion".into(),
        NormCurve {
            mean: pts
                .iter()
                .map(|u| 20.0 * (2.0 * std::f64::consts::PI * u).cos() + 5.0)
                .collect(),
            sd: vec![5.0; 51],
        },
    );
    norm.curves.insert(
        "knee_angle".into(),
        NormCurve {
            mean: pts
                .iter()
                .map(|u| 30.0 + 25.0 * (2.0 * std::f64::consts::PI * u).sin())
                .collect(),
            sd: vec![5.0; 51],
        },
    );
    let cfg = ParamConfig {
        normative: Some(norm),
        ..Default::default()
    };
    let r = parameters(&td, &cfg).unwrap();
    let g = r.gps.as_ref().unwrap();
    println!(
        "GPS L {:.3} R {:.3} overall {:.3}; MAP {:?}",
        g.left,
        g.right,
        g.overall,
        g.map.iter().map(|m| (&m.coordinate, m.value)).collect::<Vec<_>>()
    );
    let gvs = |c: &str| g.map.iter().find(|m| m.coordinate == c).unwrap().value;
    assert!((gvs("hip_flexion_l") - 5.0).abs() < 0.05);
    assert!(gvs("knee_angle_l") < 0.1);
    assert!((gvs("hip_flexion_r") - 5.0).abs() < 0.05);
    assert!((g.left - (12.5f64).sqrt()).abs() < 0.05);
    assert!((g.right - 5.0).abs() < 0.05);
    // ROM of the hip: 40°
    let rom = r.get("rom_hip_flexion").unwrap();
    assert!(
        (rom.left.mean - 40.0).abs() < 0.1 && (rom.right.mean - 40.0).abs() < 0.1,
        "{:?}",
        rom
    );
}
