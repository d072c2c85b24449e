//! Physics consistency and derivative checks (duals vs central finite differences).

mod common;
use common::*;
use gaitlab_body::momentum::*;
use gaitlab_body::*;
use gaitlab_opensim::osim;
use nalgebra::{DMatrix, Vector3};

fn models() -> Vec<(String, Model)> {
    let mut out = vec![];
    for (tag, rel) in [
        (
            "gait2354",
            "opensim-models/Models/Gait2354_Simbody/gait2354_simbody.osim",
        ),
        ("rajagopal2016", "opensim-models/Models/Rajagopal/Rajagopal2016.osim"),
        (
            "subject01",
            "opensim-reference/gait2354_subject01/subject01_simbody.osim",
        ),
    ] {
        if let Some(p) = shared(rel) {
            let (d, _) = osim::read_osim(&p).unwrap();
            out.push((tag.to_string(), Model::new(d).unwrap().unlocked().unwrap()));
        }
    }
    out
}

fn random_state(model: &Model, rng: &mut Rng) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
    let n = model.ndof();
    let r = model.dof_ranges();
    let mut q = vec![0.0; n];
    let mut qd = vec![0.0; n];
    let mut qdd = vec![0.0; n];
    for g in 0..n {
        let c = model.coordinate(model.gen_coordinate(g));
        let rot = c.def.motion != MotionType::Translational;
        let (lo, hi) = if rot {
            (r[g][0].max(-3.0), r[g][1].min(3.0))
        } else {
            (r[g][0].max(-1.0), r[g][1].min(1.0))
        };
        q[g] = rng.uniform(lo, hi);
        qd[g] = rng.uniform(-3.0, 3.0);
        qdd[g] = rng.uniform(-20.0, 20.0);
    }
    (q, qd, qdd)
}

fn loads(model: &Model, ws: &Workspace<f64>, rng: &mut Rng) -> Vec<ExternalLoad<f64>> {
    ["calcn_r", "calcn_l"]
        .iter()
        .filter_map(|b| model.body_index(b))
        .map(|b| ExternalLoad {
            body: b,
            force: Vector3::new(
                rng.uniform(-200., 200.),
                rng.uniform(100., 900.),
                rng.uniform(-100., 100.),
            ),
            point: ws.body_position(b)
                + Vector3::new(rng.uniform(-0.1, 0.1), rng.uniform(-0.1, 0.1), rng.uniform(-0.1, 0.1)),
            torque: Vector3::new(rng.uniform(-10., 10.), rng.uniform(-10., 10.), rng.uniform(-10., 10.)),
        })
        .collect()
}

#[test]
fn zero_residuals_without_gravity_loads_or_acceleration() {
    for (tag, m) in models() {
        let m0 = m.with_gravity([0.0; 3]).unwrap();
        let mut ws = Workspace::new(&m0);
        let mut rng = Rng(7);
        let n = m0.ndof();
        let mut tau = vec![0.0; n];
        let mut worst = 0.0f64;
        for _ in 0..20 {
            let (q, _, _) = random_state(&m0, &mut rng);
            // at rest, and in uniform translation of the whole body (pelvis tx/ty/tz speeds)
            let mut qd = vec![0.0; n];
            inverse_dynamics(&m0, &mut ws, &q, &qd, &vec![0.0; n], &[], &mut tau);
            worst = worst.max(tau.iter().fold(0.0f64, |a, t| a.max(t.abs())));
            for k in 3..6 {
                qd[k] = rng.uniform(-2.0, 2.0);
            }
            inverse_dynamics(&m0, &mut ws, &q, &qd, &vec![0.0; n], &[], &mut tau);
            worst = worst.max(tau.iter().fold(0.0f64, |a, t| a.max(t.abs())));
        }
        println!("{tag}: max |tau| at zero acceleration, no gravity/loads: {worst:.3e}");
        assert!(worst < 1e-11);
    }
}

#[test]
fn momentum_rate_equals_external_forces_and_power_balance() {
    for (tag, m) in models() {
        let mut ws = Workspace::new(&m);
        let mut rng = Rng(11);
        let n = m.ndof();
        let mut tau = vec![0.0; n];
        let (mut e_mom, mut e_fd, mut e_pow) = (0.0f64, 0.0f64, 0.0f64);
        assert_eq!(m.floating_base(), Some(0));
        for _ in 0..20 {
            let (q, qd, qdd) = random_state(&m, &mut rng);
            forward_kinematics(&m, &mut ws, &q);
            let ld = loads(&m, &ws, &mut rng);
            inverse_dynamics(&m, &mut ws, &q, &qd, &qdd, &ld, &mut tau);
            // Σ m a_c = Σ F_ext + M g + pelvis translation residuals (axes = ground x, y, z)
            let mut pdot = Vector3::zeros();
            for b in 0..m.n_bodies() {
                pdot += body_com_acceleration(&m, &ws, b) * m.body(b).mass;
            }
            let mut fext = m.gravity() * m.total_mass() + Vector3::new(tau[3], tau[4], tau[5]);
            for l in &ld {
                fext += l.force;
            }
            e_mom = e_mom.max((pdot - fext).norm() / fext.norm());
            // finite-difference dP/dt along q(t) = q + t qd + t²/2 qdd
            let h = 1e-5;
            let p_at = |t: f64, ws: &mut Workspace<f64>| {
                let qt: Vec<f64> = (0..n).map(|i| q[i] + t * qd[i] + 0.5 * t * t * qdd[i]).collect();
                let qdt: Vec<f64> = (0..n).map(|i| qd[i] + t * qdd[i]).collect();
                forward_kinematics_vel(&m, ws, &qt, &qdt);
                (linear_momentum(&m, ws), kinetic_energy(&m, ws))
            };
            let (pp, kp) = p_at(h, &mut ws);
            let (pm, km) = p_at(-h, &mut ws);
            e_fd = e_fd.max(((pp - pm) / (2.0 * h) - pdot).norm() / pdot.norm());
            // power balance without gravity and loads: dKE/dt = qd · tau
            let m0 = m.with_gravity([0.0; 3]).unwrap();
            let mut ws0 = Workspace::new(&m0);
            inverse_dynamics(&m0, &mut ws0, &q, &qd, &qdd, &[], &mut tau);
            let power: f64 = (0..n).map(|i| qd[i] * tau[i]).sum();
            let dke = (kp - km) / (2.0 * h);
            e_pow = e_pow.max((power - dke).abs() / power.abs().max(1.0));
        }
        println!("{tag}: |dP/dt - ΣF|/|ΣF| max {e_mom:.2e}; FD dP/dt vs Σ m a_c {e_fd:.2e}; dKE/dt vs q̇·τ {e_pow:.2e}");
        assert!(e_mom < 1e-12 && e_fd < 1e-6 && e_pow < 1e-6);
    }
}

#[test]
fn mass_matrix_consistent() {
    for (tag, m) in models() {
        let m0 = m.with_gravity([0.0; 3]).unwrap();
        let mut ws = Workspace::new(&m0);
        let mut rng = Rng(5);
        let n = m0.ndof();
        let (q, qd, qdd) = random_state(&m0, &mut rng);
        let mut mm = vec![0.0; n * n];
        mass_matrix(&m0, &mut ws, &q, &mut mm);
        let mm = DMatrix::from_column_slice(n, n, &mm);
        let asym = (&mm - mm.transpose()).abs().max();
        forward_kinematics_vel(&m0, &mut ws, &q, &qd);
        let ke = kinetic_energy(&m0, &ws);
        let qdv = nalgebra::DVector::from_column_slice(&qd);
        let ke2 = 0.5 * (qdv.transpose() * &mm * &qdv)[0];
        let mut t1 = vec![0.0; n];
        let mut t0 = vec![0.0; n];
        inverse_dynamics(&m0, &mut ws, &q, &qd, &qdd, &[], &mut t1);
        inverse_dynamics(&m0, &mut ws, &q, &qd, &vec![0.0; n], &[], &mut t0);
        let lhs = &mm * nalgebra::DVector::from_column_slice(&qdd);
        let diff = (0..n).map(|i| (lhs[i] - (t1[i] - t0[i])).abs()).fold(0.0, f64::max);
        let chol = mm.clone().cholesky().is_some();
        println!("{tag}: M asym {asym:.2e}, KE {ke:.6} vs ½q̇ᵀMq̇ {ke2:.6}, |Mq̈ - (τ(q̈)-τ(0))| {diff:.2e}, SPD {chol}");
        assert!(asym < 1e-10 && (ke - ke2).abs() < 1e-9 * ke.abs().max(1.0) && diff < 1e-9 && chol);
    }
}

fn rel_err(a: &DMatrix<f64>, b: &DMatrix<f64>) -> f64 {
    // max over entries of |a-b| / max(|b|_max over matrix * 1e-3, |b_ij|, 1)
    let scale = b.abs().max().max(1.0);
    let mut w = 0.0f64;
    for (x, y) in a.iter().zip(b.iter()) {
        w = w.max((x - y).abs() / y.abs().max(1e-3 * scale));
    }
    w
}

#[test]
fn marker_jacobians_match_fd_and_duals() {
    for (tag, m) in models() {
        if m.n_markers() == 0 {
            continue;
        }
        let mut ws = Workspace::new(&m);
        let mut rng = Rng(3);
        let n = m.ndof();
        let nm = m.n_markers();
        let mut dj = IdJacobian::<8>::new(&m, 0);
        let (mut e_fd, mut e_dual) = (0.0f64, 0.0f64);
        for _ in 0..5 {
            let (q, _, _) = random_state(&m, &mut rng);
            forward_kinematics(&m, &mut ws, &q);
            let mut ja = DMatrix::zeros(3 * nm, n);
            marker_jacobian(&m, &ws, &mut ja);
            let mut jfd = DMatrix::zeros(3 * nm, n);
            let h = 1e-6;
            let mut mp = vec![Vector3::zeros(); nm];
            let mut mmn = vec![Vector3::zeros(); nm];
            for g in 0..n {
                let mut qp = q.clone();
                qp[g] += h;
                forward_kinematics(&m, &mut ws, &qp);
                marker_positions(&m, &ws, &mut mp);
                let mut qm = q.clone();
                qm[g] -= h;
                forward_kinematics(&m, &mut ws, &qm);
                marker_positions(&m, &ws, &mut mmn);
                for k in 0..nm {
                    for a in 0..3 {
                        jfd[(3 * k + a, g)] = (mp[k][a] - mmn[k][a]) / (2.0 * h);
                    }
                }
            }
            let mut jd = DMatrix::zeros(3 * nm, n);
            dj.marker_jacobian_dual(&m, &q, &mut jd);
            e_fd = e_fd.max(rel_err(&ja, &jfd));
            e_dual = e_dual.max((&ja - &jd).abs().max());
        }
        println!("{tag}: marker Jacobian vs central FD rel {e_fd:.2e}; analytic vs dual abs {e_dual:.2e}");
        assert!(e_fd < 1e-6 && e_dual < 1e-12);
    }
}

#[test]
fn id_jacobians_match_fd() {
    for (tag, m) in models() {
        let mut ws = Workspace::new(&m);
        let mut rng = Rng(9);
        let n = m.ndof();
        let mut dj = IdJacobian::<8>::new(&m, 2);
        let mut worst = [0.0f64; 3];
        for _ in 0..3 {
            let (q, qd, qdd) = random_state(&m, &mut rng);
            forward_kinematics(&m, &mut ws, &q);
            let ld = loads(&m, &ws, &mut rng);
            let mut jq = DMatrix::zeros(n, n);
            let mut jqd = DMatrix::zeros(n, n);
            let mut jqdd = DMatrix::zeros(n, n);
            let mut tau = vec![0.0; n];
            dj.id_jacobian(
                &m,
                &q,
                &qd,
                &qdd,
                &ld,
                &[IdWrt::Q, IdWrt::Qd, IdWrt::Qdd],
                &mut tau,
                &mut [&mut jq, &mut jqd, &mut jqdd],
            );
            let mut t_ref = vec![0.0; n];
            inverse_dynamics(&m, &mut ws, &q, &qd, &qdd, &ld, &mut t_ref);
            assert!(tau.iter().zip(&t_ref).all(|(a, b)| (a - b).abs() < 1e-10));
            for (blk, jac) in [&jq, &jqd, &jqdd].iter().enumerate() {
                let mut fd = DMatrix::zeros(n, n);
                // tau is quadratic in qd and linear in qdd: central differences are exact there
                // up to round-off, so a larger step is used for those blocks.
                let h = if blk == 0 { 1e-6 } else { 1e-3 };
                let mut tp = vec![0.0; n];
                let mut tm = vec![0.0; n];
                for g in 0..n {
                    let mut x = [q.clone(), qd.clone(), qdd.clone()];
                    x[blk][g] += h;
                    inverse_dynamics(&m, &mut ws, &x[0], &x[1], &x[2], &ld, &mut tp);
                    x[blk][g] -= 2.0 * h;
                    inverse_dynamics(&m, &mut ws, &x[0], &x[1], &x[2], &ld, &mut tm);
                    for r in 0..n {
                        fd[(r, g)] = (tp[r] - tm[r]) / (2.0 * h);
                    }
                }
                worst[blk] = worst[blk].max(rel_err(jac, &fd));
            }
        }
        println!(
            "{tag}: ID Jacobian vs central FD, relative: dq {:.2e}, dqd {:.2e}, dqdd {:.2e}",
            worst[0], worst[1], worst[2]
        );
        assert!(worst.iter().all(|w| *w < 1e-6));
    }
}
