//! Where the Rajagopal IK time goes: `cargo run --release -p gaitlab-fit --example ik_profile`.
use gaitlab_body::{forward_kinematics, marker_jacobian, marker_positions, Workspace};
use nalgebra::{DMatrix, Vector3};
use std::path::PathBuf;
use std::time::Instant;

fn data(rel: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../../shared/data")
        .join(rel)
}

fn copy_tree(src: &std::path::Path, dst: &std::path::Path) {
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

fn main() {
    let r = std::env::temp_dir().join(format!("gaitlab-ik-prof-{}", std::process::id()));
    copy_tree(&data("opensim-models/Pipelines/Rajagopal"), &r);
    std::fs::copy(
        data("opensim-reference/rajagopal_walk/subject_scaled_walk.osim"),
        r.join("Scale/subject_scaled_walk.osim"),
    )
    .unwrap();
    let setup = r.join("IK/ik_setup_walk.xml");
    let reps: usize = std::env::args().nth(1).and_then(|a| a.parse().ok()).unwrap_or(5);
    let threads: usize = std::env::args().nth(2).and_then(|a| a.parse().ok()).unwrap_or(1);
    let opts = gaitlab_fit::IkOptions {
        threads,
        ..gaitlab_fit::IkOptions::default()
    };
    let mut best = f64::INFINITY;
    let mut best_solve = f64::INFINITY;
    let mut sum = None;
    for _ in 0..reps {
        let t = Instant::now();
        let s = gaitlab_fit::run_ik_setup_with(&setup, opts).unwrap();
        best = best.min(t.elapsed().as_secs_f64());
        best_solve = best_solve.min(s.wall_s);
        sum = Some(s);
    }
    let s = sum.unwrap();
    let n = s.result.times.len();
    let its: usize = s.result.frames.iter().map(|f| f.iterations).sum();
    println!(
        "threads {threads}, frames {n}: whole {:.3} ms/frame, solve {:.3} ms/frame, iterations {:.2}/frame (max {}), rms {:.6}",
        1e3 * best / n as f64,
        1e3 * best_solve / n as f64,
        its as f64 / n as f64,
        s.result.frames.iter().map(|f| f.iterations).max().unwrap(),
        s.marker_rms
    );
    let obj: f64 = s.result.frames.iter().map(|f| f.objective).sum();
    println!("sum objective {obj:.15e}");
    if std::env::args().nth(3).as_deref() == Some("noparts") {
        let _ = std::fs::remove_dir_all(&r);
        return;
    }
    // component costs
    let (def, _) = gaitlab_opensim::osim::read_osim(&r.join("Scale/subject_scaled_walk.osim")).unwrap();
    let model = gaitlab_body::Model::new(def).unwrap();
    let mut ws = Workspace::<f64>::new(&model);
    let q = s.result.q[n / 2].clone();
    let mut pos = vec![Vector3::zeros(); model.n_markers()];
    let mut jac = DMatrix::zeros(3 * model.n_markers(), model.ndof());
    let k = 20000;
    let t = Instant::now();
    for _ in 0..k {
        forward_kinematics(&model, &mut ws, &q);
        marker_positions(&model, &ws, &mut pos);
    }
    let fk = t.elapsed().as_secs_f64() / k as f64;
    let t = Instant::now();
    for _ in 0..k {
        marker_jacobian(&model, &ws, &mut jac);
    }
    let jt = t.elapsed().as_secs_f64() / k as f64;
    let nr = 3 * s.result.marker_names.len();
    let jr = DMatrix::<f64>::from_fn(nr, model.ndof(), |i, j| ((i * 7 + j) % 5) as f64);
    let t = Instant::now();
    let mut acc = 0.0;
    for _ in 0..k {
        let h = jr.tr_mul(&jr);
        acc += h[(0, 0)];
    }
    let jtj = t.elapsed().as_secs_f64() / k as f64;
    println!(
        "ndof {}, markers {} (tasks {}), FK+markers {:.2} us, marker_jacobian {:.2} us, JtJ ({}x{}) {:.2} us {acc}",
        model.ndof(),
        model.n_markers(),
        s.result.marker_names.len(),
        1e6 * fk,
        1e6 * jt,
        nr,
        model.ndof(),
        1e6 * jtj
    );
    let _ = std::fs::remove_dir_all(&r);
}
