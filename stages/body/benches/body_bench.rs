//! Benchmark (harness = false): `cargo bench -p gaitlab-body` prints a Markdown table
//! (copied into benches/RESULTS.md). OpenSim's per-call ID cost is read from the reference
//! JSON written by data/opensim_refs/make_refs.py (run it just before for same-machine numbers).

use gaitlab_body::*;
use nalgebra::{DMatrix, Vector3};
use std::hint::black_box;
use std::time::Instant;

fn time_us(mut f: impl FnMut(), min_iters: usize) -> f64 {
    for _ in 0..min_iters / 10 + 1 {
        f();
    }
    let mut best = f64::INFINITY;
    for _ in 0..5 {
        let t = Instant::now();
        for _ in 0..min_iters {
            f();
        }
        best = best.min(t.elapsed().as_secs_f64() * 1e6 / min_iters as f64);
    }
    best
}

struct Row {
    model: String,
    ndof: usize,
    id: f64,
    mjac: f64,
    idjac: f64,
    osim: Option<(f64, f64)>,
}

fn bench_model(tag: &str, m: &Model, osim: Option<(f64, f64)>) -> Row {
    let n = m.ndof();
    let mut s = 12345u64;
    let mut rnd = || {
        s ^= s << 13;
        s ^= s >> 7;
        s ^= s << 17;
        (s >> 11) as f64 / (1u64 << 53) as f64 - 0.5
    };
    let q: Vec<f64> = m
        .dof_ranges()
        .iter()
        .map(|r| (r[0].max(-1.0) + r[1].min(1.0)) * 0.5 + 0.2 * rnd())
        .collect();
    let qd: Vec<f64> = (0..n).map(|_| 2.0 * rnd()).collect();
    let qdd: Vec<f64> = (0..n).map(|_| 10.0 * rnd()).collect();
    let loads: Vec<ExternalLoad<f64>> = ["calcn_r", "calcn_l"]
        .iter()
        .filter_map(|b| m.body_index(b))
        .map(|b| ExternalLoad {
            body: b,
            force: Vector3::new(50., 700., 10.),
            point: Vector3::new(0.1, 0.0, 0.1),
            torque: Vector3::new(0., 2., 0.),
        })
        .collect();
    let mut ws = Workspace::<f64>::new(m);
    let mut tau = vec![0.0; n];
    let id = time_us(
        || {
            inverse_dynamics(m, &mut ws, black_box(&q), &qd, &qdd, &loads, &mut tau);
            black_box(&tau);
        },
        20000,
    );
    let mut jm = DMatrix::zeros(3 * m.n_markers().max(1), n);
    let mjac = if m.n_markers() > 0 {
        time_us(
            || {
                forward_kinematics(m, &mut ws, black_box(&q));
                marker_jacobian(m, &ws, &mut jm);
                black_box(&jm);
            },
            5000,
        )
    } else {
        f64::NAN
    };
    let mut dj = IdJacobian::<8>::new(m, 2);
    let mut jq = DMatrix::zeros(n, n);
    let mut jqd = DMatrix::zeros(n, n);
    let idjac = time_us(
        || {
            dj.id_jacobian(
                m,
                black_box(&q),
                &qd,
                &qdd,
                &loads,
                &[IdWrt::Q, IdWrt::Qd],
                &mut tau,
                &mut [&mut jq, &mut jqd],
            );
            black_box(&jq);
        },
        500,
    );
    Row {
        model: tag.into(),
        ndof: n,
        id,
        mjac,
        idjac,
        osim,
    }
}

fn osim_timing(tag: &str) -> Option<(f64, f64)> {
    let p = std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR")).join(format!("../../data/opensim_refs/{tag}.json"));
    let v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(p).ok()?).ok()?;
    Some((
        v["timing"]["id_solver_call_only_s"].as_f64()? * 1e6,
        v["timing"]["id_per_state_s_incl_python_force_assembly"].as_f64()? * 1e6,
    ))
}

fn main() {
    let mut rows = vec![bench_model("builtin:fullbody", &builtin::fullbody(), None)];
    let shared = std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data");
    for (tag, rel) in [
        ("rajagopal2016", "opensim-models/Models/Rajagopal/Rajagopal2016.osim"),
        (
            "gait2354",
            "opensim-models/Models/Gait2354_Simbody/gait2354_simbody.osim",
        ),
    ] {
        let p = shared.join(rel);
        if let Ok((d, _)) = osim::read_osim(&p) {
            let m = Model::new(d).unwrap().unlocked().unwrap();
            rows.push(bench_model(tag, &m, osim_timing(tag)));
        }
    }
    println!("| model | DOF | ID (RNEA, f64) µs | marker Jacobian (FK + all markers) µs | ID Jacobian wrt (q, q̇), DualSVec64<8> µs | OpenSim ID solve µs (Python call) | ratio OpenSim/ours |");
    println!("|---|---|---|---|---|---|---|");
    for r in rows {
        let (os, ratio) = match r.osim {
            Some((s, _)) => (format!("{s:.2}"), format!("{:.1}×", s / r.id)),
            None => ("–".into(), "–".into()),
        };
        println!(
            "| {} | {} | {:.2} | {:.2} | {:.1} | {} | {} |",
            r.model, r.ndof, r.id, r.mjac, r.idjac, os, ratio
        );
    }
}
