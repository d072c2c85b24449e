//! Measurement (RESULTS.md): exact vs limited-memory Hessian on the pendulum swing-up.
//! Run with `cargo test --release -p gaitlab-ocp --test hessian_modes -- --ignored --nocapture`.

mod common;
use gaitlab_ocp::*;

#[test]
#[ignore]
fn exact_vs_limited_memory_on_pendulum() {
    println!("| transcription | N | n vars | Hessian | status | iterations | objective | solve time (s) |");
    println!("|---|---|---|---|---|---|---|---|");
    for (method, name, ns) in [
        (Transcription::Trapezoidal, "trapezoidal", [50usize, 100, 200, 400]),
        (Transcription::hermite_simpson(), "Hermite–Simpson", [25, 50, 100, 200]),
    ] {
        for n in ns {
            let ocp = transcribe(&common::pendulum(), &Mesh::uniform(n).unwrap(), method).unwrap();
            for hess in [HessianMode::Exact, HessianMode::LimitedMemory] {
                // best of 3 for the time
                let mut best = f64::INFINITY;
                let mut last = None;
                for _ in 0..3 {
                    let s = ocp.solve(
                        &RipoptSolver::default(),
                        &NlpOptions {
                            hessian: hess,
                            ..Default::default()
                        },
                    );
                    best = best.min(s.solve_time_s);
                    last = Some(s);
                }
                let s = last.unwrap();
                let st = match &s.status {
                    NlpStatus::Converged => "converged".to_string(),
                    NlpStatus::Acceptable => "acceptable".to_string(),
                    NlpStatus::Failed(r) => r.clone(),
                };
                println!(
                    "| {name} | {n} | {} | {hess:?} | {st} | {} | {:.9} | {best:.4} |",
                    ocp.n_vars(),
                    s.iterations,
                    s.objective
                );
            }
        }
    }
}
