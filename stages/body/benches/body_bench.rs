//! Benchmark (harness = false): `cargo bench -p gaitlab-body` prints Markdown tables
//! (copied into benches/RESULTS.md); `cargo bench -p gaitlab-body -- scalar` prints only the
//! inverse-dynamics-per-scalar-type table (f64, num-dual, `FDual` / `FHyperDual`). OpenSim's per-call ID cost is read from the reference
//! JSON written by data/opensim_refs/make_refs.py (run it just before for same-machine numbers).

use gaitlab_body::*;
use gaitlab_opensim::{load_model, osim};
use nalgebra::{DMatrix, Vector3};
use num_dual::{DualSVec64, HyperDualSVec64};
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

/// A reproducible state inside the coordinate ranges, two foot loads, and the generator
/// (xorshift, uniform in [-0.5, 0.5)) for further draws.
#[allow(clippy::type_complexity)]
fn bench_state(
    m: &Model,
    seed: u64,
) -> (
    Vec<f64>,
    Vec<f64>,
    Vec<f64>,
    Vec<ExternalLoad<f64>>,
    impl FnMut() -> f64,
) {
    let n = m.ndof();
    let mut s = seed;
    let mut rnd = move || {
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
    (q, qd, qdd, loads, rnd)
}

fn bench_model(tag: &str, m: &Model, osim: Option<(f64, f64)>) -> Row {
    let n = m.ndof();
    let (q, qd, qdd, loads, _) = bench_state(m, 12345);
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

/// Time one `inverse_dynamics` call with scalar type `T` (inputs already seeded).
fn time_id<T: Scalar>(m: &Model, q: &[T], qd: &[T], qdd: &[T], loads: &[ExternalLoad<T>], iters: usize) -> f64 {
    let mut ws = Workspace::<T>::new(m);
    let mut tau = vec![T::zero(); m.ndof()];
    time_us(
        || {
            inverse_dynamics(m, &mut ws, black_box(q), qd, qdd, loads, &mut tau);
            black_box(&tau);
        },
        iters,
    )
}

/// Inverse dynamics on one model with every scalar type: f64, num-dual and the crate's
/// branch-free `FDual` / `FHyperDual`. Two seedings: "sparse" = unit seeds on the first 8
/// coordinates only (q̇, q̈ and the loads constant: num-dual then keeps `None` parts wherever
/// it can, its best case, as in `IdJacobian`); "dense" = every q, q̇, q̈ carries derivative
/// parts (as when the inputs come from an optimiser's dual variables; num-dual's usual case).
/// The cost of `FDual` / `FHyperDual` does not depend on the seeding.
fn scalar_rows(tag: &str, m: &Model) {
    let n = m.ndof();
    let (q, qd, qdd, loads, mut rnd) = bench_state(m, 999);
    fn lift<T: Scalar>(l: &[ExternalLoad<f64>]) -> Vec<ExternalLoad<T>> {
        l.iter().map(ExternalLoad::lift).collect()
    }
    // dense seeds (reproducible pseudo-random directions)
    let mut dense_d = |x: &[f64]| -> Vec<FDual<8>> {
        x.iter()
            .map(|&v| FDual::new(v, std::array::from_fn(|_| rnd())))
            .collect()
    };
    let (dq, dqd, dqdd) = (dense_d(&q), dense_d(&qd), dense_d(&qdd));
    let mut s2 = 4242u64;
    let mut rnd2 = || {
        s2 ^= s2 << 13;
        s2 ^= s2 >> 7;
        s2 ^= s2 << 17;
        (s2 >> 11) as f64 / (1u64 << 53) as f64 - 0.5
    };
    let mut dense_h = |x: &[f64]| -> Vec<FHyperDual<4, 4>> {
        x.iter()
            .map(|&v| {
                FHyperDual::new(
                    v,
                    std::array::from_fn(|_| rnd2()),
                    std::array::from_fn(|_| rnd2()),
                    [[0.0; 4]; 4],
                )
            })
            .collect()
    };
    let (hq, hqd, hqdd) = (dense_h(&q), dense_h(&qd), dense_h(&qdd));
    let to_nd = |v: &[FDual<8>]| -> Vec<DualSVec64<8>> { v.iter().map(|d| d.to_num_dual()).collect() };
    let to_nh = |v: &[FHyperDual<4, 4>]| -> Vec<HyperDualSVec64<4, 4>> { v.iter().map(|d| d.to_num_dual()).collect() };
    let cst = |x: &[f64]| -> Vec<FDual<8>> { x.iter().map(|&v| FDual::from_re(v)).collect() };
    let csth = |x: &[f64]| -> Vec<FHyperDual<4, 4>> { x.iter().map(|&v| FHyperDual::from_re(v)).collect() };
    let ncst = |x: &[f64]| -> Vec<DualSVec64<8>> { x.iter().map(|&v| DualSVec64::from_re(v)).collect() };
    let nhcst = |x: &[f64]| -> Vec<HyperDualSVec64<4, 4>> { x.iter().map(|&v| HyperDualSVec64::from_re(v)).collect() };
    // sparse seeds
    let sq_nd: Vec<DualSVec64<8>> = (0..n)
        .map(|i| {
            if i < 8 {
                DualSVec64::from_re(q[i]).derivative(i)
            } else {
                DualSVec64::from_re(q[i])
            }
        })
        .collect();
    let sq_f: Vec<FDual<8>> = (0..n)
        .map(|i| {
            if i < 8 {
                FDual::variable(q[i], i)
            } else {
                FDual::from_re(q[i])
            }
        })
        .collect();
    let seed_h = |i: usize| -> (Option<usize>, Option<usize>) {
        match i {
            0..=3 => (Some(i), None),
            4..=7 => (None, Some(i - 4)),
            _ => (None, None),
        }
    };
    let sq_nh: Vec<HyperDualSVec64<4, 4>> = (0..n)
        .map(|i| {
            let mut d = HyperDualSVec64::from_re(q[i]);
            match seed_h(i) {
                (Some(a), _) => d = d.derivative1(a),
                (_, Some(b)) => d = d.derivative2(b),
                _ => {}
            }
            d
        })
        .collect();
    let sq_fh: Vec<FHyperDual<4, 4>> = (0..n)
        .map(|i| {
            let mut d = FHyperDual::from_re(q[i]);
            match seed_h(i) {
                (Some(a), _) => d = d.derivative1(a),
                (_, Some(b)) => d = d.derivative2(b),
                _ => {}
            }
            d
        })
        .collect();

    let t_f64 = time_id(m, &q, &qd, &qdd, &loads, 20000);
    let t_nd_s = time_id(m, &sq_nd, &ncst(&qd), &ncst(&qdd), &lift(&loads), 500);
    let t_nd_d = time_id(m, &to_nd(&dq), &to_nd(&dqd), &to_nd(&dqdd), &lift(&loads), 500);
    let t_fd_s = time_id(m, &sq_f, &cst(&qd), &cst(&qdd), &lift(&loads), 3000);
    let t_fd_d = time_id(m, &dq, &dqd, &dqdd, &lift(&loads), 3000);
    let t_nh_s = time_id(m, &sq_nh, &nhcst(&qd), &nhcst(&qdd), &lift(&loads), 100);
    let t_nh_d = time_id(m, &to_nh(&hq), &to_nh(&hqd), &to_nh(&hqdd), &lift(&loads), 100);
    let t_fh_s = time_id(m, &sq_fh, &csth(&qd), &csth(&qdd), &lift(&loads), 1000);
    let t_fh_d = time_id(m, &hq, &hqd, &hqdd, &lift(&loads), 1000);

    println!();
    println!("Inverse dynamics per scalar type, {tag} ({n} DOF), µs per call (× = ratio to f64):");
    println!();
    println!("| scalar | sparse seed µs | dense seed µs | speed-up vs num-dual (sparse / dense) |");
    println!("|---|---|---|---|");
    println!("| f64 | {t_f64:.2} (1×) | – | – |");
    let row = |name: &str, s: f64, d: f64, base: Option<(f64, f64)>| {
        let sp = match base {
            Some((bs, bd)) => format!("{:.1}× / {:.1}×", bs / s, bd / d),
            None => "–".into(),
        };
        println!(
            "| {name} | {s:.1} ({:.0}×) | {d:.1} ({:.0}×) | {sp} |",
            s / t_f64,
            d / t_f64
        );
    };
    row("num-dual `DualSVec64<8>`", t_nd_s, t_nd_d, None);
    row("`FDual<8>`", t_fd_s, t_fd_d, Some((t_nd_s, t_nd_d)));
    row("num-dual `HyperDualSVec64<4,4>`", t_nh_s, t_nh_d, None);
    row("`FHyperDual<4,4>`", t_fh_s, t_fh_d, Some((t_nh_s, t_nh_d)));
}

fn main() {
    let shared = std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data");
    let subject01 = shared.join("opensim-reference/gait2354_subject01/subject01_simbody.osim");
    let scalar_table = || match load_model(subject01.to_str().unwrap()) {
        Ok((m, _)) => scalar_rows("subject01", &m),
        Err(e) => println!("\n(subject01 model not available: {e}; scalar-type table skipped)"),
    };
    // `cargo bench -p gaitlab-body -- scalar`: only the scalar-type table
    if std::env::args().any(|a| a == "scalar") {
        scalar_table();
        return;
    }
    let mut rows = vec![bench_model("builtin:fullbody", &builtin::fullbody(), None)];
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
    scalar_table();
}
