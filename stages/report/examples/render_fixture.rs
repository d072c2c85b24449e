//! Render the report outputs of fixed synthetic sessions into a folder, so that a change to the
//! crate can be checked byte for byte against the outputs of the code before it:
//!
//! ```text
//! cargo run --release -p gaitlab-report --example render_fixture -- /tmp/report_before
//! # change the code
//! cargo run --release -p gaitlab-report --example render_fixture -- /tmp/report_after
//! for f in /tmp/report_before/*; do cmp "$f" /tmp/report_after/$(basename "$f"); done
//! ```
//!
//! Written per fixture: `<name>.html`, `<name>.parameters.csv`, `<name>.changes.csv`, and per
//! trial `<name>.<trial>.json` (the parameters), `.params_table.txt` and `.curves_table.txt`.

use std::f64::consts::PI;
use std::path::{Path, PathBuf};

use gaitlab_report::*;
use gaitlab_synth::demo_session;
use gaitlab_table::Table;

fn foot_forces(grf: &Table) -> Table {
    forces_from_columns(
        grf,
        &[
            ("left_foot", ["left.fx", "left.fy", "left.fz"]),
            ("right_foot", ["right.fx", "right.fy", "right.fz"]),
        ],
    )
    .expect("foot force columns")
}

/// Joint angles (rad) as smooth functions of each side's cycle phase, scaled by `gain`.
fn angles(t: &[f64], cycle: f64, gain: f64, offset_deg: f64) -> Table {
    let mut a = Table::new();
    a.push("time_s", t.to_vec()).unwrap();
    let whole =
        |f: &dyn Fn(f64) -> f64| -> Vec<f64> { t.iter().map(|&x| f(2.0 * PI * x / cycle).to_radians()).collect() };
    a.push("pelvis_tilt", whole(&|w| 9.0 + offset_deg + 1.5 * (2.0 * w).cos()))
        .unwrap();
    a.push("pelvis_list", whole(&|w| 3.5 * gain * w.sin())).unwrap();
    a.push("pelvis_rotation", whole(&|w| 4.0 * (w + 0.3).sin())).unwrap();
    a.push("lumbar_extension", whole(&|w| -4.0 + (2.0 * w).sin())).unwrap();
    for (s, off) in [("r", 0.0), ("l", 0.5)] {
        let side = |f: &dyn Fn(f64) -> f64| -> Vec<f64> {
            t.iter()
                .map(|&x| f(2.0 * PI * (x / cycle - off).rem_euclid(1.0)).to_radians())
                .collect()
        };
        a.push(format!("hip_flexion_{s}"), side(&|w| 12.0 + 20.0 * gain * w.cos()))
            .unwrap();
        a.push(format!("hip_adduction_{s}"), side(&|w| 4.0 * w.sin() - 0.5))
            .unwrap();
        a.push(
            format!("knee_angle_{s}"),
            side(&|w| 30.0 + 28.0 * gain * (w - 4.5).cos()),
        )
        .unwrap();
        a.push(format!("ankle_angle_{s}"), side(&|w| 3.0 + 10.0 * (w + 1.0).sin()))
            .unwrap();
        a.push(format!("elbow_flex_{s}"), side(&|w| 22.0 + 8.0 * w.cos()))
            .unwrap();
    }
    a
}

/// Joint moments (N·m) of the sagittal joints, scaled by mass and `gain`.
fn torques(t: &[f64], cycle: f64, mass: f64, gain: f64) -> Table {
    let mut a = Table::new();
    a.push("time_s", t.to_vec()).unwrap();
    for (s, off) in [("r", 0.0), ("l", 0.5)] {
        let side = |k: f64, ph: f64| -> Vec<f64> {
            t.iter()
                .map(|&x| mass * k * (2.0 * PI * (x / cycle - off).rem_euclid(1.0) + ph).sin())
                .collect()
        };
        a.push(format!("hip_flexion_{s}_moment"), side(0.6 * gain, 0.2))
            .unwrap();
        a.push(format!("knee_angle_{s}_moment"), side(0.4, 1.1)).unwrap();
        a.push(format!("ankle_angle_{s}_moment"), side(-1.2 * gain, 2.0))
            .unwrap();
    }
    a
}

fn normal_walk(seed: u64, condition: &str, source: &str, gain: f64) -> TrialData {
    let s = demo_session(seed);
    let w = s.trials.iter().find(|t| t.name == "walk_normal").unwrap();
    let p = w.truth.params.clone().unwrap();
    let t = w.capture.markers.times_s();
    TrialData {
        name: format!("walk_{seed}"),
        condition: condition.into(),
        motion: MotionType::Normal,
        source: source.into(),
        mass_kg: s.mass_kg,
        height_m: s.height_m,
        markers: w.capture.markers.clone(),
        events: w.truth.events.clone(),
        forces: Some(foot_forces(&w.truth.foot_grf)),
        joint_angles: Some(angles(&t, p.cycle_s, gain, seed as f64 * 0.2)),
        joint_torques: Some(torques(&t, p.cycle_s, s.mass_kg, gain)),
        ..Default::default()
    }
}

/// The normal walk seen on a treadmill: every marker moved back by the walking speed.
fn treadmill_walk(seed: u64) -> TrialData {
    let mut td = normal_walk(seed, "treadmill", "experiment", 1.0);
    let s = demo_session(seed);
    let speed = s
        .trials
        .iter()
        .find(|t| t.name == "walk_normal")
        .unwrap()
        .truth
        .params
        .as_ref()
        .unwrap()
        .speed_m_s;
    let m = &mut td.markers;
    let nl = m.labels.len();
    for f in 0..m.n_frames {
        let t = m.time_s(f);
        for p in &mut m.xyz_m[f * nl..(f + 1) * nl] {
            p[0] -= speed * t;
        }
    }
    td.name = format!("treadmill_{seed}");
    td.joint_torques = None;
    td
}

/// The generated crutch walk with crutch-tip markers added: each tip rests beside and ahead of
/// its heel and is lifted for a fifth of the cycle starting at 15 % of that foot's cycle.
fn crutch_walk(seed: u64) -> TrialData {
    let s = demo_session(seed);
    let w = s.trials.iter().find(|t| t.name == "walk_crutch").unwrap();
    let cycle = w.truth.params.as_ref().unwrap().cycle_s;
    let mut m = w.capture.markers.clone();
    let nl = m.labels.len();
    let heels = [m.index_of("LHEE").unwrap(), m.index_of("RHEE").unwrap()];
    let mut out = Vec::with_capacity(m.n_frames * (nl + 2));
    let mut rest_x = [f64::NAN; 2];
    for f in 0..m.n_frames {
        let t = m.time_s(f);
        out.extend_from_slice(&m.xyz_m[f * nl..(f + 1) * nl]);
        for (k, (off, y)) in [(0.5, 0.33), (0.0, -0.33)].into_iter().enumerate() {
            let u = (t / cycle - off).rem_euclid(1.0);
            let lifted = (0.15..0.35).contains(&u);
            if lifted || rest_x[k].is_nan() {
                rest_x[k] = m.xyz_m[f * nl + heels[k]][0] + 0.3;
            }
            let z = if lifted {
                0.012 + 0.07 * (PI * (u - 0.15) / 0.2).sin()
            } else {
                0.012
            };
            out.push([rest_x[k], y, z]);
        }
    }
    m.labels.push("LCRU_TIP".into());
    m.labels.push("RCRU_TIP".into());
    m.xyz_m = out;
    TrialData {
        name: format!("crutch_{seed}"),
        condition: "PASS".into(),
        motion: MotionType::CrutchOrthosis,
        mass_kg: s.mass_kg,
        height_m: s.height_m,
        markers: m,
        events: w.truth.events.clone(),
        ..Default::default()
    }
}

/// Normative band from the unscaled angle shapes, 51 points.
fn normative() -> Normative {
    let t: Vec<f64> = (0..51).map(|i| i as f64 / 50.0).collect();
    let a = angles(&t, 1.0, 1.0, 0.0);
    let mut n = Normative {
        name: "fixture band".into(),
        ..Default::default()
    };
    for (name, col) in a.columns() {
        if name == "time_s" || name.ends_with("_l") {
            continue;
        }
        let base = name.strip_suffix("_r").unwrap_or(name);
        n.curves.insert(
            base.into(),
            NormCurve {
                mean: col.iter().map(|v| v.to_degrees()).collect(),
                sd: vec![3.5; 51],
            },
        );
    }
    n
}

fn table_text(t: &Table) -> String {
    let mut s = String::new();
    for (name, col) in t.columns() {
        s.push_str(name);
        for v in col {
            s.push_str(&format!(" {v:?}"));
        }
        s.push('\n');
    }
    s
}

fn write(dir: &Path, name: &str, text: impl AsRef<[u8]>) {
    std::fs::write(dir.join(name), text).unwrap_or_else(|e| panic!("{name}: {e}"));
}

fn emit(dir: &Path, name: &str, meta: &ReportMeta, params: &[TrialParameters], cfg: &ReportConfig) {
    write(dir, &format!("{name}.html"), render_html(meta, params, cfg));
    write(dir, &format!("{name}.parameters.csv"), parameters_csv(params));
    let ch = changes(params, &cfg.reference_condition);
    write(dir, &format!("{name}.changes.csv"), changes_csv(&ch));
    for p in params {
        write(
            dir,
            &format!("{name}.{}.json", p.trial),
            serde_json::to_string_pretty(p).unwrap(),
        );
        write(
            dir,
            &format!("{name}.{}.params_table.txt", p.trial),
            table_text(&parameters_table(p)),
        );
        write(
            dir,
            &format!("{name}.{}.curves_table.txt", p.trial),
            table_text(&curves_table(p)),
        );
    }
}

fn main() {
    let dir = PathBuf::from(std::env::args().nth(1).unwrap_or_else(|| "/tmp/report_fixture".into()));
    std::fs::create_dir_all(&dir).unwrap();
    let with_norm = ParamConfig {
        normative: Some(normative()),
        ..Default::default()
    };
    let meta = ReportMeta {
        subject_id: "fixture01".into(),
        session: "synthetic <fixture> & co".into(),
        date: "2025-01-02".into(),
        mass_kg: 61.5,
        height_m: 1.68,
        notes: vec!["Angles and torques are generated curves.".into()],
        contact: vec![],
    };

    // conditions with a reference, a pooled condition and a prediction; GPS/MAP
    let trials = [
        normal_walk(1, "PASS", "experiment", 1.0),
        normal_walk(2, "PASS", "experiment", 1.0),
        normal_walk(5, "ACT40", "experiment", 1.15),
        normal_walk(6, "ACT40", "prediction", 1.1),
    ];
    let params: Vec<TrialParameters> = trials.iter().map(|t| parameters(t, &with_norm).unwrap()).collect();
    emit(&dir, "conditions", &meta, &params, &ReportConfig::default());

    // the same with chosen curves and change parameters, every cycle drawn, another title
    let cfg = ReportConfig {
        title: "Gait report – fixture".into(),
        curves: vec![
            "knee_angle_l".into(),
            "hip_flexion_r_moment".into(),
            "right_foot.vertical".into(),
        ],
        show_cycles: true,
        change_parameters: vec!["speed".into(), "stance".into(), "rom_knee_angle".into()],
        ..Default::default()
    };
    emit(&dir, "configured", &meta, &params, &cfg);

    // crutch gait with tip markers, no reference condition in the report config
    let crutch = parameters(&crutch_walk(2), &ParamConfig::default()).unwrap();
    let cfg = ReportConfig {
        reference_condition: "none".into(),
        ..Default::default()
    };
    emit(&dir, "crutch", &ReportMeta::default(), &[crutch], &cfg);

    // crutch gait without tip markers (crutch parameters left out, a note), and a treadmill walk
    let mut bare = crutch_walk(3);
    bare.markers.labels.truncate(bare.markers.labels.len() - 2);
    let nl = bare.markers.labels.len();
    bare.markers.xyz_m = bare
        .markers
        .xyz_m
        .chunks(nl + 2)
        .flat_map(|c| c[..nl].to_vec())
        .collect();
    bare.name = "crutch_bare".into();
    let mut tm = treadmill_walk(4);
    tm.condition = "PASS".into();
    let mixed = vec![
        parameters(&bare, &ParamConfig::default()).unwrap(),
        parameters(&tm, &with_norm).unwrap(),
    ];
    emit(&dir, "mixed", &meta, &mixed, &ReportConfig::default());

    // a configured progression axis and SI formula
    let cfg = ParamConfig {
        progression: "+x".into(),
        si_formula: Some("100*(R-L)/max(R,L)".into()),
        ..Default::default()
    };
    match parameters(&normal_walk(7, "shoes", "experiment", 0.9), &cfg) {
        Ok(p) => emit(&dir, "axis", &meta, &[p], &ReportConfig::default()),
        Err(e) => write(&dir, "axis.error.txt", e.to_string()),
    }

    // the empty report
    emit(&dir, "empty", &ReportMeta::default(), &[], &ReportConfig::default());
    println!("written to {}", dir.display());
}
