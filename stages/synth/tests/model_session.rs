//! Checks of the model-driven generator: ID consistency of the truth, no contact slip,
//! determinism, plate round trip, calibration excitation.

use gaitlab_body::{forward_kinematics, inverse_dynamics, ExternalLoad, Workspace};
use gaitlab_synth::motion::{from_lab, GaitPattern, MotionParams};
use gaitlab_synth::session::build_model;
use gaitlab_synth::{model_session, SessionSpec, SynthSession, TrialKind, TrialSpec};
use nalgebra::{DMatrix, Vector3};

fn quick_spec() -> SessionSpec {
    let mut s = SessionSpec::thesis().noiseless();
    s.trials = vec![
        TrialSpec { name: "crutch_cal".into(), condition: "calibration".into(), kind: TrialKind::CrutchCalibration { holds: 6 }, duration_s: 0.0 },
        TrialSpec { name: "walk_normal".into(), condition: "shoes".into(), kind: TrialKind::Walk(MotionParams::normal()), duration_s: 1.2 },
        TrialSpec { name: "walk_4pt".into(), condition: "crutches".into(), kind: TrialKind::Walk(MotionParams::crutch(GaitPattern::FourPointAlternating)), duration_s: 2.0 },
    ];
    s
}

fn session() -> &'static SynthSession {
    static S: std::sync::OnceLock<SynthSession> = std::sync::OnceLock::new();
    S.get_or_init(|| model_session(3, &quick_spec()).expect("session"))
}

const ELEMS: [(&str, &str); 4] = [("left_foot", "calcn_l"), ("right_foot", "calcn_r"), ("left_crutch", "crutch_l"), ("right_crutch", "crutch_r")];

#[test]
fn inverse_dynamics_on_truth_gives_zero_pelvis_residuals() {
    let s = session();
    let mut worst = 0.0f64;
    for tr in s.trials.iter().filter(|t| t.kind == "walk") {
        let p = tr.truth.motion.clone().unwrap();
        let model = build_model(Some(&p), tr.truth.crutch_height_m).unwrap();
        let mut ws = Workspace::<f64>::new(&model);
        let names: Vec<String> = model.dof_names().iter().map(|s| s.to_string()).collect();
        let col = |t: &gaitlab_table::Table, f: usize| -> Vec<f64> { names.iter().map(|n| t.get(n).unwrap()[f]).collect() };
        let mut tau = vec![0.0; model.ndof()];
        let mut without = 0.0f64;
        for f in 0..tr.truth.q.n_rows() {
            let (q, qd, qdd) = (col(&tr.truth.q, f), col(&tr.truth.qd, f), col(&tr.truth.qdd, f));
            let mut loads = vec![];
            for (e, body) in ELEMS {
                let Some(fx) = tr.truth.loads.get(&format!("{e}.fx")) else { continue };
                let g = |k: &str| tr.truth.loads.get(&format!("{e}.{k}")).unwrap()[f];
                if !g("px").is_finite() {
                    continue;
                }
                let _ = fx;
                loads.push(ExternalLoad {
                    body: model.body_index(body).unwrap(),
                    force: from_lab([g("fx"), g("fy"), g("fz")]),
                    point: from_lab([g("px"), g("py"), g("pz")]),
                    torque: from_lab([g("mx"), g("my"), g("mz")]),
                });
            }
            inverse_dynamics(&model, &mut ws, &q, &qd, &qdd, &[], &mut tau);
            without = without.max(tau[..6].iter().fold(0.0f64, |m, v| m.max(v.abs())));
            inverse_dynamics(&model, &mut ws, &q, &qd, &qdd, &loads, &mut tau);
            worst = worst.max(tau[..6].iter().fold(0.0f64, |m, v| m.max(v.abs())));
        }
        eprintln!("{}: max pelvis residual without loads {without:.1}, with truth loads {worst:.3e}; stats {:?}", tr.name, tr.truth.load_stats);
        assert!(without > 100.0);
    }
    assert!(worst < 1e-6, "pelvis residual {worst:e}");
}

#[test]
fn stance_feet_and_crutch_tips_do_not_slip() {
    let s = session();
    for tr in s.trials.iter().filter(|t| t.kind == "walk") {
        let p = tr.truth.motion.clone().unwrap();
        let model = build_model(Some(&p), tr.truth.crutch_height_m).unwrap();
        let mut ws = Workspace::<f64>::new(&model);
        let names: Vec<String> = model.dof_names().iter().map(|s| s.to_string()).collect();
        let mut worst = 0.0f64;
        for l in p.limbs() {
            let body = model.body_index(ELEMS.iter().find(|e| e.0 == l.name()).unwrap().1).unwrap();
            // body-fixed contact points: heel and toe of the sole, or the crutch tip
            let pts: Vec<Vector3<f64>> = if l.is_foot() { vec![Vector3::new(0.0, -0.02, 0.0), Vector3::new(0.2, -0.02, 0.0)] } else { vec![Vector3::zeros()] };
            let mut anchor: Option<(i64, Vec<Vector3<f64>>)> = None;
            for f in 0..tr.truth.q.n_rows() {
                let t = tr.truth.q.get("time_s").unwrap()[f];
                let st = p.limb_state(l, t);
                if !st.contact {
                    continue;
                }
                let q: Vec<f64> = names.iter().map(|n| tr.truth.q.get(n).unwrap()[f]).collect();
                forward_kinematics(&model, &mut ws, &q);
                let now: Vec<_> = pts.iter().map(|p| ws.pos[body] + ws.rot[body] * p).collect();
                match &anchor {
                    Some((k, a)) if *k == st.support => {
                        for (x, y) in a.iter().zip(&now) {
                            worst = worst.max((x - y).norm());
                        }
                    }
                    _ => anchor = Some((st.support, now)),
                }
            }
        }
        eprintln!("{}: max contact slip {:.3e} m", tr.name, worst);
        assert!(worst < 1e-3, "{} slip {worst}", tr.name);
    }
}

#[test]
fn sessions_repeat_per_seed() {
    let mut spec = quick_spec();
    spec.marker_sd_m = 0.0005;
    spec.trials.retain(|t| t.name == "walk_normal");
    spec.trials[0].duration_s = 0.5;
    let a = model_session(9, &spec).unwrap();
    let b = model_session(9, &spec).unwrap();
    let c = model_session(10, &spec).unwrap();
    let xa = &a.trials[0].capture.markers.xyz_m;
    assert_eq!(xa.len(), b.trials[0].capture.markers.xyz_m.len());
    assert!(xa.iter().zip(&b.trials[0].capture.markers.xyz_m).all(|(p, q)| p.iter().zip(q).all(|(x, y)| x.to_bits() == y.to_bits())));
    assert!(xa.iter().zip(&c.trials[0].capture.markers.xyz_m).any(|(p, q)| p != q));
}

#[test]
fn plate_analogs_round_trip_to_truth_loads() {
    let s = session();
    for tr in &s.trials {
        let pd = gaitlab_mocap::forceplate::plate_wrenches(&tr.capture.analogs, &tr.capture.plates).unwrap();
        let lt = &tr.truth.loads;
        let mut worst = 0.0f64;
        let mut loaded = 0;
        for f in 0..lt.n_rows() {
            for (pi, pw) in pd.plates.iter().enumerate() {
                let mut sum = [0.0; 3];
                let mut cop = [0.0; 3];
                for (e, _) in ELEMS {
                    let Some(pl) = lt.get(&format!("{e}.plate")) else { continue };
                    if pl[f] as usize == pi + 1 {
                        for (k, c) in ["fx", "fy", "fz"].iter().enumerate() {
                            sum[k] += lt.get(&format!("{e}.{c}")).unwrap()[f];
                        }
                        for (k, c) in ["px", "py", "pz"].iter().enumerate() {
                            cop[k] = lt.get(&format!("{e}.{c}")).unwrap()[f];
                        }
                    }
                }
                let got = pw.force_n[10 * f];
                for k in 0..3 {
                    worst = worst.max((got[k] - sum[k]).abs());
                }
                if sum[2] > 50.0 {
                    loaded += 1;
                }
                let _ = cop;
            }
        }
        eprintln!("{}: plate force round trip max error {worst:.3e} N over {loaded} loaded plate-frames", tr.name);
        assert!(worst < 1e-6, "{}: {worst}", tr.name);
        assert!(loaded > 20, "{}: plates barely loaded", tr.name);
    }
}

#[test]
fn calibration_excites_all_three_crutch_axes() {
    let s = session();
    let tr = s.trials.iter().find(|t| t.kind == "crutch_calibration").unwrap();
    for c in ["right_crutch", "left_crutch"] {
        let lt = &tr.truth.loads;
        let pose = &tr.truth.crutch_pose;
        let mut rows = vec![];
        for f in 0..lt.n_rows() {
            let fl = [lt.get(&format!("{c}.fx")).unwrap()[f], lt.get(&format!("{c}.fy")).unwrap()[f], lt.get(&format!("{c}.fz")).unwrap()[f]];
            if fl.iter().all(|v| *v == 0.0) {
                continue;
            }
            let r = |i: usize, j: usize| pose.get(&format!("{c}.r{i}{j}")).unwrap()[f];
            // crutch frame = R^T F_lab
            rows.extend((0..3).map(|j| (0..3).map(|i| r(i, j) * fl[i]).sum::<f64>()));
        }
        let m = DMatrix::from_row_slice(rows.len() / 3, 3, &rows);
        let sv = m.svd(false, false).singular_values;
        let (mx, mn) = (sv.max(), sv.min());
        eprintln!("{c}: singular values {:?}", sv.as_slice());
        assert!(mn > 0.1 * mx, "{c}: {:?}", sv.as_slice());
    }
}
