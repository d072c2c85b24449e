//! Acceptance (a): minimum-effort double integrator, analytic optimum J* = 12, u* = 6 − 12t.

mod common;
use gaitlab_ocp::*;

fn solve(n: usize, method: Transcription, hess: HessianMode) -> OcpSolution {
    let ph = common::double_integrator();
    let ocp = transcribe(&ph, &Mesh::uniform(n).unwrap(), method).unwrap();
    let opts = NlpOptions {
        hessian: hess,
        ..Default::default()
    };
    ocp.solve(&RipoptSolver::default(), &opts)
}

#[test]
fn hermite_simpson_is_exact() {
    for n in [4, 10, 25] {
        let s = solve(n, Transcription::hermite_simpson(), HessianMode::Exact);
        assert!(s.status.is_success(), "{:?}", s.status);
        let rel = (s.objective - 12.0).abs() / 12.0;
        println!(
            "HS N={n}: J = {:.12}  rel err {rel:.2e}  iters {}",
            s.objective, s.iterations
        );
        assert!(rel < 1e-6, "N={n}: J = {}", s.objective);
        for (t, u) in s.time.iter().zip(&s.controls[0]) {
            assert!((u - (6.0 - 12.0 * t)).abs() < 1e-5, "u({t}) = {u}");
        }
    }
}

#[test]
fn trapezoidal_converges_second_order() {
    let mut errs = vec![];
    for n in [10, 20, 40, 80] {
        let s = solve(n, Transcription::Trapezoidal, HessianMode::Exact);
        assert!(s.status.is_success(), "{:?}", s.status);
        let e = (s.objective - 12.0).abs();
        println!("trapezoidal N={n}: J = {:.12}  |J − 12| = {e:.3e}", s.objective);
        errs.push(e);
    }
    for w in errs.windows(2) {
        let order = (w[0] / w[1]).log2();
        println!("observed order {order:.3}");
        assert!((order - 2.0).abs() < 0.1, "order {order}");
    }
}

#[test]
fn deterministic_bit_identical() {
    let a = solve(20, Transcription::hermite_simpson(), HessianMode::Exact);
    let b = solve(20, Transcription::hermite_simpson(), HessianMode::Exact);
    assert_eq!(a.iterations, b.iterations);
    assert_eq!(a.objective.to_bits(), b.objective.to_bits());
    for (x, y) in a.states.iter().flatten().zip(b.states.iter().flatten()) {
        assert_eq!(x.to_bits(), y.to_bits());
    }
    for (x, y) in a.controls.iter().flatten().zip(b.controls.iter().flatten()) {
        assert_eq!(x.to_bits(), y.to_bits());
    }
}

/// The collocation blocks evaluated on 1, 2 and 3 threads: per-block results are combined in
/// block order, so the solves are bit-identical.
#[test]
fn thread_count_does_not_change_a_bit() {
    let ph = common::double_integrator();
    let ocp = transcribe(&ph, &Mesh::uniform(30).unwrap(), Transcription::hermite_simpson()).unwrap();
    let run = |threads| {
        let opts = NlpOptions {
            threads,
            ..Default::default()
        };
        ocp.solve(&RipoptSolver::default(), &opts)
    };
    let a = run(1);
    for threads in [2, 3] {
        let b = run(threads);
        assert_eq!(a.iterations, b.iterations, "{threads} threads");
        assert_eq!(a.objective.to_bits(), b.objective.to_bits(), "{threads} threads");
        for (x, y) in a.states.iter().flatten().zip(b.states.iter().flatten()) {
            assert_eq!(x.to_bits(), y.to_bits(), "{threads} threads");
        }
        for (x, y) in a.controls.iter().flatten().zip(b.controls.iter().flatten()) {
            assert_eq!(x.to_bits(), y.to_bits(), "{threads} threads");
        }
    }
}

#[test]
fn limited_memory_also_reaches_optimum() {
    let s = solve(10, Transcription::hermite_simpson(), HessianMode::LimitedMemory);
    assert!(s.status.is_success(), "{:?}", s.status);
    assert!((s.objective - 12.0).abs() / 12.0 < 1e-5, "J = {}", s.objective);
}
