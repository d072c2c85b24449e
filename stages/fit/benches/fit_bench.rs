//! IK and ID timings beside OpenSim 4.6 (PyPI `opensim`) on the same setups, in one run.
//!
//! `cargo bench -p gaitlab-fit` (needs `/work/shared/data`; OpenSim is timed when
//! `$OSIM_PYTHON` or `/root/.venvs/osim/bin/python` can `import opensim`). Ours is the whole tool
//! run (setup and file reading, the solve, writing the outputs) on one thread; IK also on 2
//! threads (the same results: fixed blocks of frames). `FIT_BENCH_JSON=file.json` also writes
//! the figures as JSON; `FIT_BENCH_REPS` sets our repetitions (best of, default 10; OpenSim best
//! of 3). `GAITLAB_BIN=path/to/gaitlab` also times the whole `gaitlab ik --setup … --threads 1`
//! process (start-up included; OpenSim's figure stays its `tool.run()` alone).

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
    let load_before = std::fs::read_to_string("/proc/loadavg").unwrap_or_default();
    let reps: usize = std::env::var("FIT_BENCH_REPS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(10);
    let ik = |setup: &Path, threads: usize| {
        let opts = gaitlab_fit::IkOptions {
            threads,
            ..gaitlab_fit::IkOptions::default()
        };
        let mut solve = f64::INFINITY;
        let (w, mut s) = best_of(reps, || {
            let s = gaitlab_fit::run_ik_setup_with(setup, opts).unwrap();
            solve = solve.min(s.wall_s);
            s
        });
        s.wall_s = solve;
        (w, s)
    };
    let bin = std::env::var("GAITLAB_BIN").ok();
    // the whole CLI process, best of `reps` (seconds)
    let cli = |setup: &Path| -> Option<f64> {
        let bin = bin.as_ref()?;
        let (t, ok) = best_of(reps, || {
            Command::new(bin)
                .args(["ik", "--setup"])
                .arg(setup)
                .args(["--threads", "1"])
                .output()
                .map(|o| o.status.success())
                .unwrap_or(false)
        });
        ok.then_some(t)
    };
    println!("| model | tool | frames | gaitlab-fit ms/frame, 1 thread (solve only) | 2 threads | `gaitlab ik` process, 1 thread | OpenSim 4.6 ms/frame | speed-up 1 thread | 2 threads | process |");
    println!("|---|---|---|---|---|---|---|---|---|---|");
    let mut rows = vec![];
    for (model, kind, setup) in &cases {
        // our tool run (file reading and writing included), best of `reps`; the solve alone is
        // timed by the tool summary (its best over the same runs)
        let (wall, frames, solve, wall2, proc) = if *kind == "ik" {
            let (w, s) = ik(setup, 1);
            let (w2, s2) = ik(setup, 2);
            assert_eq!(s.result.q, s2.result.q, "1 and 2 threads differ");
            (w, s.result.times.len(), s.wall_s, Some(w2), cli(setup))
        } else {
            let mut solve = f64::INFINITY;
            let (w, s) = best_of(reps, || {
                let s = gaitlab_fit::run_id_setup(setup).unwrap();
                solve = solve.min(s.wall_s);
                s
            });
            (w, s.result.times.len(), solve, None, None)
        };
        let per = |t: f64| 1e3 * t / frames as f64;
        let ours = per(wall);
        let ours2 = wall2.map(per);
        let oursp = proc.map(per);
        let theirs = if have_osim {
            opensim_time(&py, &script, kind, setup).map(per)
        } else {
            None
        };
        let f3 = |v: Option<f64>| v.map_or("n/a".to_string(), |v| format!("{v:.3}"));
        let ratio = |v: Option<f64>| match (theirs, v) {
            (Some(t), Some(o)) => format!("{:.1}x", t / o),
            _ => "n/a".into(),
        };
        println!(
            "| {model} | {kind} | {frames} | {ours:.3} ({:.3}) | {} | {} | {} | {} | {} | {} |",
            per(solve),
            f3(ours2),
            f3(oursp),
            f3(theirs),
            ratio(Some(ours)),
            ratio(ours2),
            ratio(oursp)
        );
        rows.push(serde_json::json!({
            "model": model,
            "tool": kind,
            "frames": frames,
            "gaitlab_ms_per_frame_1_thread": ours,
            "gaitlab_solve_ms_per_frame_1_thread": per(solve),
            "gaitlab_ms_per_frame_2_threads": ours2,
            "gaitlab_cli_process_ms_per_frame_1_thread": oursp,
            "opensim_ms_per_frame": theirs,
            "speedup_1_thread": theirs.map(|t| t / ours),
            "speedup_2_threads": theirs.zip(ours2).map(|(t, o)| t / o),
            "speedup_cli_process_1_thread": theirs.zip(oursp).map(|(t, o)| t / o),
        }));
    }
    if let Ok(path) = std::env::var("FIT_BENCH_JSON") {
        let load = std::fs::read_to_string("/proc/loadavg").unwrap_or_default();
        let json = serde_json::json!({
            "command": "cargo bench -p gaitlab-fit",
            "best_of": {"gaitlab": reps, "opensim": 3},
            "cores": std::thread::available_parallelism().map_or(1, |n| n.get()),
            "loadavg_before": load_before.trim(),
            "loadavg_after": load.trim(),
            "rows": rows,
        });
        std::fs::write(&path, serde_json::to_string_pretty(&json).unwrap() + "\n").unwrap();
        eprintln!("wrote {path}");
    }
    let _ = std::fs::remove_dir_all(&tmp);
}
