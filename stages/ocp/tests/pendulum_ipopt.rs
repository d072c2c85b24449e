//! Acceptance (b): pendulum swing-up against Ipopt (CasADi 3.8.2) on the identical discretised
//! NLP (tests/reference/pendulum_casadi.py → pendulum_ipopt.json, committed; no Python needed).

mod common;
use gaitlab_ocp::*;
use serde_json::Value;

fn reference() -> Value {
    let s = include_str!("reference/pendulum_ipopt.json");
    serde_json::from_str(s).unwrap()
}

fn method_of(name: &str) -> Transcription {
    match name {
        "trapezoidal" => Transcription::Trapezoidal,
        "hermite_simpson" => Transcription::hermite_simpson(),
        other => panic!("unknown method {other}"),
    }
}

fn floats(v: &Value) -> Vec<f64> {
    v.as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect()
}

#[test]
fn matches_ipopt_reference() {
    let r = reference();
    for case in r["cases"].as_array().unwrap() {
        let hess = match case["hessian"].as_str().unwrap() {
            "exact" => HessianMode::Exact,
            _ => HessianMode::LimitedMemory,
        };
        let method = method_of(case["method"].as_str().unwrap());
        let n = case["n_intervals"].as_u64().unwrap() as usize;
        let ph = common::pendulum();
        let ocp = transcribe(&ph, &Mesh::uniform(n).unwrap(), method).unwrap();
        let opts = NlpOptions {
            hessian: hess,
            ..Default::default()
        };
        let s = ocp.solve(&RipoptSolver::default(), &opts);
        let j_ref = case["objective"].as_f64().unwrap();
        let it_ref = case["iterations"].as_u64().unwrap();
        let rel = (s.objective - j_ref).abs() / j_ref.abs();
        let mut dx: f64 = 0.0;
        for (ours, key) in [(&s.states[0], "theta"), (&s.states[1], "omega"), (&s.controls[0], "u")] {
            let theirs = floats(&case[key]);
            assert_eq!(ours.len(), theirs.len());
            for (a, b) in ours.iter().zip(&theirs) {
                dx = dx.max((a - b).abs());
            }
        }
        println!(
            "{:?} N={n} {:?}: J = {:.12} (Ipopt {:.12}, rel {rel:.1e}), max traj diff {dx:.1e}, iters {} (Ipopt {it_ref}), {:.3} s",
            method, hess, s.objective, j_ref, s.iterations, s.solve_time_s
        );
        assert!(s.status.is_success(), "{:?}", s.status);
        if hess == HessianMode::Exact {
            assert!(rel < 1e-6, "objective {} vs {}", s.objective, j_ref);
            assert!(dx < 1e-5, "trajectory difference {dx}");
        } else {
            // L-BFGS paths differ between implementations; optimum must agree.
            assert!(rel < 1e-6, "objective {} vs {}", s.objective, j_ref);
            assert!(dx < 1e-3, "trajectory difference {dx}");
        }
    }
}
