//! IK and ID timings, single-threaded, beside OpenSim 4.6 (PyPI `opensim`) on the same setups.
//!
//! `cargo bench -p gaitlab-fit` (needs `/work/shared/data`; OpenSim is timed when
//! `$OSIM_PYTHON` or `/root/.venvs/osim/bin/python` can `import opensim`).

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Instant;

fn data(rel: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../../shared/data")
        .join(rel)
}

fn copy_tree(src: &Path, dst: &Path) {
    std::fs::create_dir_all(dst).unwrap();
    for e in std::fs::read_dir(src).unwrap() {
        let e = e.unwrap();
        if e.file_type().unwrap().is_dir() {
            copy_tree(&e.path(), &dst.join(e.file_name()));
        } else {
            std::fs::copy(e.path(), dst.join(e.file_name())).unwrap();
        }
    }
}

const PY: &str = r#"
import sys, time, opensim as osim
osim.Logger.setLevelString("error")
kind, setup, reps = sys.argv[1], sys.argv[2], int(sys.argv[3])
best = 1e9
for _ in range(reps):
    tool = osim.InverseKinematicsTool(setup) if kind == "ik" else osim.InverseDynamicsTool(setup)
    t = time.perf_counter(); tool.run(); best = min(best, time.perf_counter() - t)
print(best)
"#;

fn opensim_time(py: &str, script: &Path, kind: &str, setup: &Path) -> Option<f64> {
    let out = Command::new(py)
        .current_dir(setup.parent().unwrap())
        .arg(script)
        .arg(kind)
        .arg(setup.file_name().unwrap())
        .arg("3")
        .output()
        .ok()?;
    if !out.status.success() {
        eprintln!(
            "OpenSim {kind} failed: {}{}",
            String::from_utf8_lossy(&out.stdout),
            String::from_utf8_lossy(&out.stderr)
        );
        return None;
    }
    String::from_utf8_lossy(&out.stdout).lines().last()?.trim().parse().ok()
}

fn best_of<T>(n: usize, mut f: impl FnMut() -> T) -> (f64, T) {
    let mut best = f64::INFINITY;
    let mut last = None;
    for _ in 0..n {
        let t = Instant::now();
        let r = f();
        best = best.min(t.elapsed().as_secs_f64());
        last = Some(r);
    }
    (best, last.unwrap())
}

fn main() {
    if !data("opensim-models").exists() {
        eprintln!("NOTICE: /work/shared/data missing; benchmark skipped");
        return;
    }
    let tmp = std::env::temp_dir().join(format!("gaitlab-fit-bench-{}", std::process::id()));
    // gait2354
    let g = tmp.join("gait2354");
    copy_tree(&data("opensim-models/Pipelines/Gait2354_Simbody"), &g);
    std::fs::copy(
        data("opensim-reference/gait2354_subject01/subject01_simbody.osim"),
        g.join("subject01_simbody.osim"),
    )
    .unwrap();
    std::fs::copy(
        g.join("OutputReference/subject01_walk1_ik.mot"),
        g.join("subject01_walk1_ik.mot"),
    )
    .unwrap();
    // Rajagopal
    let r = tmp.join("rajagopal");
    copy_tree(&data("opensim-models/Pipelines/Rajagopal"), &r);
    std::fs::copy(
        data("opensim-reference/rajagopal_walk/subject_scaled_walk.osim"),
        r.join("Scale/subject_scaled_walk.osim"),
    )
    .unwrap();
    std::fs::copy(
        data("opensim-reference/rajagopal_walk/ik_output_walk.mot"),
        r.join("ID/ik_output_walk.mot"),
    )
    .unwrap();
    std::fs::write(
        r.join("ID/id_bench.xml"),
        "<?xml version=\"1.0\" encoding=\"UTF-8\" ?>\n<OpenSimDocument Version=\"30000\">\n<InverseDynamicsTool name=\"id_bench\">\n<results_directory>./results_bench</results_directory>\n<model_file>../Scale/subject_scaled_walk.osim</model_file>\n<time_range> 0.45 1.8</time_range>\n<forces_to_exclude> muscles actuators</forces_to_exclude>\n<external_loads_file>grf_walk.xml</external_loads_file>\n<coordinates_file>ik_output_walk.mot</coordinates_file>\n<lowpass_cutoff_frequency_for_coordinates>6</lowpass_cutoff_frequency_for_coordinates>\n<output_gen_force_file>id_bench.sto</output_gen_force_file>\n</InverseDynamicsTool>\n</OpenSimDocument>\n",
    )
    .unwrap();
    let cases = [
        ("gait2354", "ik", g.join("subject01_Setup_IK.xml")),
        ("gait2354", "id", g.join("subject01_Setup_InverseDynamics.xml")),
        ("rajagopal", "ik", r.join("IK/ik_setup_walk.xml")),
        ("rajagopal", "id", r.join("ID/id_bench.xml")),
    ];
    let py = std::env::var("OSIM_PYTHON").unwrap_or_else(|_| "/root/.venvs/osim/bin/python".into());
    let script = tmp.join("osim_time.py");
    std::fs::write(&script, PY).unwrap();
    let have_osim = Command::new(&py)
        .arg("-c")
        .arg("import opensim")
        .output()
        .map(|o| o.status.success())
        .unwrap_or(false);
    println!("| model | tool | frames | gaitlab-fit ms/frame | OpenSim 4.6 ms/frame | speed-up |");
    println!("|---|---|---|---|---|---|");
    for (model, kind, setup) in &cases {
        // our tool run (file reading and writing included), best of 5; the per-frame solve time
        // is reported separately by the tool summary
        let (wall, frames, solve) = if *kind == "ik" {
            let (w, s) = best_of(5, || gaitlab_fit::run_ik_setup(setup).unwrap());
            (w, s.result.times.len(), s.wall_s)
        } else {
            let (w, s) = best_of(5, || gaitlab_fit::run_id_setup(setup).unwrap());
            (w, s.result.times.len(), s.wall_s)
        };
        let ours = 1e3 * wall / frames as f64;
        let theirs = if have_osim {
            opensim_time(&py, &script, kind, setup).map(|t| 1e3 * t / frames as f64)
        } else {
            None
        };
        match theirs {
            Some(t) => println!(
                "| {model} | {kind} | {frames} | {ours:.3} (solve {:.3}) | {t:.3} | {:.1}x |",
                1e3 * solve / frames as f64,
                t / ours
            ),
            None => println!(
                "| {model} | {kind} | {frames} | {ours:.3} (solve {:.3}) | n/a | n/a |",
                1e3 * solve / frames as f64
            ),
        }
    }
    let _ = std::fs::remove_dir_all(&tmp);
}
