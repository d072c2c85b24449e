//! `gaitlab demo DIR --seed N`: writes a synthetic session (C3D trials, crutch load-cell CSV,
//! `session.toml`) and its ground truth under `DIR/truth/`.

use std::fmt::Write as _;
use std::path::Path;

use gaitlab_mocap as mocap;
use gaitlab_synth::{demo_session, model_session, SessionSpec, SynthSession, SynthTrial};

use crate::engine::parquet_io;
use crate::engine::store::write_atomic;

fn truth_json(t: &SynthTrial) -> serde_json::Value {
    let tr = &t.truth;
    serde_json::json!({
        "events": tr.events,
        "loadcell_clock_offset_s": tr.loadcell_clock_offset_s,
        "loadcell_matrix": tr.loadcell_matrix,
        "loadcell_offset": tr.loadcell_offset,
        "crutch_cells": tr.crutch_cells.iter().map(|c| serde_json::json!({
            "crutch": c.crutch,
            "matrix": c.matrix,
            "offset": c.offset,
            // the crutch frame A acts in: the crutch body's (origin at the tip centre, y up the
            // shaft); its frame markers there
            "frame_markers_m": crutch_frame_markers(&c.crutch),
        })).collect::<Vec<_>>(),
        "model": tr.model,
        "lab_from_model": tr.lab_from_model,
        "crutch_welds": tr.motion.as_ref().filter(|p| p.pattern.uses_crutches()).map(crutch_welds),
        "walk": tr.params.as_ref().map(|p| serde_json::json!({
            "speed_m_s": p.speed_m_s,
            "cycle_s": p.cycle_s,
            "stance_fraction": p.stance,
            "stride_m": p.stride_m(),
            "step_width_m": p.step_width_m,
        })),
    })
}

/// The frame markers of a generated crutch (`right_crutch` / `left_crutch`) in its body frame.
fn crutch_frame_markers(element: &str) -> serde_json::Value {
    let (prefix, mirror) = if element.starts_with("left") {
        ("L", -1.0)
    } else {
        ("R", 1.0)
    };
    let h = SessionSpec::demo().crutch_height_m;
    let mut m = serde_json::Map::new();
    for (name, o) in gaitlab_synth::session::crutch_marker_offsets(h) {
        m.insert(
            format!("{prefix}{name}"),
            serde_json::json!([o[0], o[1], mirror * o[2]]),
        );
    }
    serde_json::Value::Object(m)
}

/// The generator's crutch welds: each crutch body's frame in its hand's frame (model axes,
/// `x_hand = rotation · x_crutch + translation_m`), from the model it walked with.
fn crutch_welds(p: &gaitlab_synth::motion::MotionParams) -> serde_json::Value {
    let h = SessionSpec::demo().crutch_height_m;
    let Ok(model) = gaitlab_synth::session::build_model(Some(p), h) else {
        return serde_json::Value::Null;
    };
    let mut ws = gaitlab_body::Workspace::<f64>::new(&model);
    gaitlab_body::forward_kinematics(&model, &mut ws, &model.default_q());
    let mut out = vec![];
    for (element, s) in [("right_crutch", "r"), ("left_crutch", "l")] {
        let (Some(hb), Some(cb)) = (
            model.body_index(&format!("hand_{s}")),
            model.body_index(&format!("crutch_{s}")),
        ) else {
            continue;
        };
        let r = ws.rot[hb].transpose() * ws.rot[cb];
        let t = ws.rot[hb].transpose() * (ws.pos[cb] - ws.pos[hb]);
        out.push(serde_json::json!({
            "crutch": element,
            "parent_body": format!("hand_{s}"),
            "rotation": (0..3).map(|i| (0..3).map(|j| r[(i, j)]).collect::<Vec<_>>()).collect::<Vec<_>>(),
            "translation_m": [t.x, t.y, t.z],
            "frame_markers_m": crutch_frame_markers(element),
        }));
    }
    serde_json::Value::Array(out)
}

/// Which generator writes the demo.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Generator {
    /// Parametric marker walker (kinematic): small and fast, for the engine's tests.
    Kinematic,
    /// The default: the thesis session from the built-in full-body model (contact-constrained,
    /// balanced motions, dynamically consistent loads, crutch markers and load cells); the
    /// session runs every stage.
    Model,
}

pub fn write(dir: &Path, seed: u64, generator: Generator) -> Result<String, String> {
    let s: SynthSession = match generator {
        Generator::Kinematic => demo_session(seed),
        Generator::Model => model_session(seed, &SessionSpec::demo()).map_err(|e| format!("demo generator: {e:?}"))?,
    };
    std::fs::create_dir_all(dir.join("truth")).map_err(|e| format!("{}: {e}", dir.display()))?;
    let mut toml = String::new();
    let _ = writeln!(
        toml,
        "# gaitlab demo session (synthetic, seed {seed}); see configs/example_session.toml"
    );
    let _ = writeln!(toml, "[session]\nname = \"demo-seed{seed}\"\n");
    let _ = writeln!(
        toml,
        "[subject]\nid = \"{}\"\nmass_kg = {:.3}\nheight_m = {:.3}\nsex = \"female\"\ncondition = \"healthy\"\n",
        s.subject_id, s.mass_kg, s.height_m
    );
    let _ = writeln!(toml, "[model]\nsource = \"builtin:fullbody\"\nvariant = \"full\"\n");
    if generator == Generator::Model {
        // the captures come from the built-in model: fit it and compute joint torques
        let _ = writeln!(
            toml,
            "[scale]\nenabled = true\nsymmetric = true\n\n[ik]\nenabled = true\n\n[id]\nenabled = true\nlowpass_hz = 6.0\n\n# dynamically consistent tracking (D2) of one plate-measured gait cycle per walk\n[track]\nenabled = true\n"
        );
        // the instrumented crutches: three frame markers up the shaft, a tip marker, 3 channels
        for (side, s, c) in [("Right", "R", "r_crutch"), ("Left", "L", "l_crutch")] {
            let _ = writeln!(
                toml,
                "[[crutches.crutch]]\nname = \"{c}\"\nside = \"{side}\"\nmarkers = [\"{s}CR1\", \"{s}CR2\", \"{s}CR3\"]\ntip = {{ Marker = \"{s}CRUTCH_TIP\" }}\nchannels = [\"{c}.ch1\", \"{c}.ch2\", \"{c}.ch3\"]\n"
            );
        }
    }
    for t in &s.trials {
        let c3d = format!("{}.c3d", t.name);
        mocap::c3d::write(
            dir.join(&c3d),
            &t.capture,
            &mocap::c3d::WriteOptions {
                units: mocap::c3d::LengthUnit::Metre,
            },
        )
        .map_err(|e| e.to_string())?;
        let kind = t.kind;
        let devices: Vec<String> = t.devices.iter().map(|d| format!("\"{d}\"")).collect();
        let _ = writeln!(
            toml,
            "[[trial]]\nname = \"{}\"\nkind = \"{kind}\"\nfiles = [\"{c3d}\"]\ncondition = \"{}\"\ndevice = [{}]",
            t.name,
            t.condition,
            if devices.is_empty() {
                "\"none\"".to_string()
            } else {
                devices.join(", ")
            }
        );
        if let Some(lc) = &t.loadcell {
            let csv = format!("{}_crutches.csv", t.name);
            let data = mocap::loadcell::LoadCellData {
                rate_hz: t.loadcell_rate_hz,
                time_s: lc.require("time_s").map_err(|e| e.to_string())?.to_vec(),
                labels: lc.names()[1..].to_vec(),
                channels: lc.names()[1..].iter().map(|n| lc.get(n).unwrap().to_vec()).collect(),
                units: Some("V".into()),
                meta: vec![
                    ("rate_hz".into(), format!("{}", t.loadcell_rate_hz)),
                    ("units".into(), "V".into()),
                ],
                blank_cells: 0,
            };
            mocap::loadcell::write_loadcell_csv(dir.join(&csv), &data).map_err(|e| e.to_string())?;
            // The walking trials' logger clock offsets are part of the lab's synchronisation
            // record (stated as the lab would); the calibration trial's is left to the
            // crutch_calibration stage, which estimates it by cross-correlation.
            if t.kind == "crutch_calibration" {
                let _ = writeln!(toml, "loadcell = {{ file = \"{csv}\" }}");
            } else {
                let _ = writeln!(
                    toml,
                    "loadcell = {{ file = \"{csv}\", clock_offset_s = {:.4} }}",
                    t.truth.loadcell_clock_offset_s
                );
            }
        }
        toml.push('\n');
        let tdir = dir.join("truth");
        parquet_io::write(
            &tdir.join(format!("{}_foot_grf.parquet", t.name)),
            &t.truth.foot_grf,
            &[],
        )
        .map_err(|e| e.to_string())?;
        for (name, table) in [("q", &t.truth.q), ("loads", &t.truth.loads)] {
            if table.n_cols() > 0 {
                parquet_io::write(&tdir.join(format!("{}_{name}.parquet", t.name)), table, &[])
                    .map_err(|e| e.to_string())?;
            }
        }
        let js = serde_json::to_vec_pretty(&truth_json(t)).expect("json");
        write_atomic(&tdir.join(format!("{}.json", t.name)), &js)?;
    }
    let _ = writeln!(
        toml,
        "[sync]\nforce_filter = {{ order = 3, cutoff_hz = 6.0 }}\ngap_max_frames = 10\n\n[events]\nvertical_axis = \"z\"\nplate_threshold_n = 20.0"
    );
    write_atomic(&dir.join("session.toml"), toml.as_bytes())?;
    let readme = "Synthetic gaitlab session. truth/<trial>.json: true event times (s), crutch logger clock offset \
(logger time + offset = marker time), raw-channel matrix and offset (raw = A * tip force in the crutch frame + b; \
loadcell_matrix/offset: the right crutch, crutch_cells: every crutch by name), crutch_welds (walks with crutches): \
each crutch body's pose in its hand (model axes) with its frame markers there, \
walking parameters, model (the built-in model variant that generated the trial), lab_from_model (p_lab = R p_model). \
truth/<trial>_foot_grf.parquet: ground reaction on each foot (N, lab frame, z up) and its centre \
of pressure (m) at 100 Hz. Model-generated trials also: truth/<trial>_q.parquet: the generating model's \
coordinates per frame (rad, m; model axes, y up); truth/<trial>_loads.parquet: per contact element \
(left_foot, right_foot, left_crutch, right_crutch) the force fx fy fz (N), its point px py pz (m) and free moment \
mx my mz (N m), lab frame, and plate (1-based plate it stood on, 0: none).\n";
    write_atomic(&dir.join("truth").join("README.txt"), readme.as_bytes())?;
    Ok(format!(
        "wrote demo session to {} (run: gaitlab run {})",
        dir.display(),
        dir.join("session.toml").display()
    ))
}
