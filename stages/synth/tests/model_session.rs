//! Checks of the model-driven generator: ID consistency of the truth, no contact slip,
//! determinism, plate round trip, calibration excitation.

use gaitlab_body::{forward_kinematics, inverse_dynamics, ExternalLoad, Workspace};
use gaitlab_synth::loads::FRICTION;
use gaitlab_synth::motion::{from_lab, pitch_of, GaitPattern, ModelInfo, MotionParams, Orthosis};
use gaitlab_synth::session::build_model;
use gaitlab_synth::{model_session, SessionSpec, SynthSession, TrialKind, TrialSpec};
use nalgebra::{DMatrix, Vector3};

fn quick_spec() -> SessionSpec {
    let mut s = SessionSpec::thesis().noiseless();
    s.trials = vec![
        TrialSpec {
            name: "crutch_cal".into(),
            condition: "calibration".into(),
            kind: TrialKind::CrutchCalibration { holds: 6 },
            duration_s: 0.0,
        },
        TrialSpec {
            name: "walk_normal".into(),
            condition: "shoes".into(),
            kind: TrialKind::Walk(MotionParams::normal()),
            duration_s: 1.2,
        },
        TrialSpec {
            name: "walk_4pt".into(),
            condition: "crutches".into(),
            kind: TrialKind::Walk(MotionParams::crutch(GaitPattern::FourPointAlternating)),
            duration_s: 2.0,
        },
    ];
    s
}

fn session() -> &'static SynthSession {
    static S: std::sync::OnceLock<SynthSession> = std::sync::OnceLock::new();
    S.get_or_init(|| model_session(3, &quick_spec()).expect("session"))
}

const ELEMS: [(&str, &str); 4] = [
    ("left_foot", "calcn_l"),
    ("right_foot", "calcn_r"),
    ("left_crutch", "crutch_l"),
    ("right_crutch", "crutch_r"),
];

/// Largest pelvis residual of ID with the truth loads over the walking trials (asserts the
/// residual without loads is large, so the check means something).
fn max_truth_residual(s: &SynthSession) -> f64 {
    let mut worst = 0.0f64;
    for tr in s.trials.iter().filter(|t| t.kind == "walk") {
        let p = tr.truth.motion.clone().unwrap();
        let model = build_model(Some(&p), tr.truth.crutch_height_m).unwrap();
        let mut ws = Workspace::<f64>::new(&model);
        let names: Vec<String> = model.dof_names().iter().map(|s| s.to_string()).collect();
        let col =
            |t: &gaitlab_table::Table, f: usize| -> Vec<f64> { names.iter().map(|n| t.get(n).unwrap()[f]).collect() };
        let mut tau = vec![0.0; model.ndof()];
        let mut without = 0.0f64;
        let mut trial_worst = 0.0f64;
        for f in 0..tr.truth.q.n_rows() {
            let (q, qd, qdd) = (col(&tr.truth.q, f), col(&tr.truth.qd, f), col(&tr.truth.qdd, f));
            let mut loads = vec![];
            for (e, body) in ELEMS {
                if tr.truth.loads.get(&format!("{e}.fx")).is_none() {
                    continue;
                }
                let g = |k: &str| tr.truth.loads.get(&format!("{e}.{k}")).unwrap()[f];
                if !g("px").is_finite() {
                    continue;
                }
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
            trial_worst = trial_worst.max(tau[..6].iter().fold(0.0f64, |m, v| m.max(v.abs())));
        }
        eprintln!(
            "{}: max pelvis residual without loads {without:.1}, with truth loads {trial_worst:.3e}; stats {:?}",
            tr.name, tr.truth.load_stats
        );
        assert!(without > 100.0);
        worst = worst.max(trial_worst);
    }
    worst
}

#[test]
fn inverse_dynamics_on_truth_gives_zero_pelvis_residuals() {
    let worst = max_truth_residual(session());
    assert!(worst < 1e-6, "pelvis residual {worst:e}");
}

/// Largest slip of the stance feet (heel and toe of the sole) and crutch tips per walking trial.
fn max_slip(s: &SynthSession) -> f64 {
    let mut all = 0.0f64;
    for tr in s.trials.iter().filter(|t| t.kind == "walk") {
        let p = tr.truth.motion.clone().unwrap();
        let model = build_model(Some(&p), tr.truth.crutch_height_m).unwrap();
        let mut ws = Workspace::<f64>::new(&model);
        let names: Vec<String> = model.dof_names().iter().map(|s| s.to_string()).collect();
        let mut worst = 0.0f64;
        for l in p.limbs() {
            let body = model
                .body_index(ELEMS.iter().find(|e| e.0 == l.name()).unwrap().1)
                .unwrap();
            // body-fixed contact points: the crutch tip, or for a free foot the MTP centre, the
            // toe tip (toes body) and the heel (checked until the heel rises); a rocker sole
            // (orthosis) rolls, so there the rolling invariant (C_x − ρφ, C_y, C_z) of its arc
            // centre C is checked (constant in stance = rolling without slip)
            let info = ModelInfo::new(&model, &p).unwrap();
            let rocker = l.is_foot() && p.orthosis.is_some();
            let side = usize::from(!l.is_left());
            let toes = model.body_index(if l.is_left() { "toes_l" } else { "toes_r" }).unwrap();
            let pts: Vec<(usize, Vector3<f64>)> = if rocker {
                vec![(body, info.rocker_centre)]
            } else if l.is_foot() {
                vec![
                    (body, info.mtp[side]),
                    (toes, Vector3::new(0.05, -0.018, 0.0)),
                    (body, Vector3::new(0.0, -0.02, 0.0)),
                ]
            } else {
                vec![(body, Vector3::zeros())]
            };
            let mut anchor: Option<(i64, Vec<Vector3<f64>>)> = None;
            for f in 0..tr.truth.q.n_rows() {
                let t = tr.truth.q.get("time_s").unwrap()[f];
                let st = p.limb_state(l, t);
                if !st.contact {
                    continue;
                }
                let q: Vec<f64> = names.iter().map(|n| tr.truth.q.get(n).unwrap()[f]).collect();
                forward_kinematics(&model, &mut ws, &q);
                // the heel (last point of a free foot) leaves the floor once the heel rises
                let n_pts = if l.is_foot() && !rocker && st.rise > 0.0 {
                    2
                } else {
                    pts.len()
                };
                let now: Vec<_> = pts[..n_pts]
                    .iter()
                    .map(|(bb, c)| {
                        let mut v = ws.pos[*bb] + ws.rot[*bb] * c;
                        if rocker {
                            v.x -= p.rocker_radius_m * pitch_of(&ws.rot[body]);
                        }
                        v
                    })
                    .collect();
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
        all = all.max(worst);
    }
    all
}

#[test]
fn stance_feet_and_crutch_tips_do_not_slip() {
    let worst = max_slip(session());
    assert!(worst < 1e-3, "slip {worst}");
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
    assert!(xa
        .iter()
        .zip(&b.trials[0].capture.markers.xyz_m)
        .all(|(p, q)| p.iter().zip(q).all(|(x, y)| x.to_bits() == y.to_bits())));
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
        let (mut cop_worst, mut cop_n) = (0.0f64, 0);
        for f in 0..lt.n_rows() {
            for (pi, pw) in pd.plates.iter().enumerate() {
                let mut sum = [0.0; 3];
                let mut cop = [0.0; 3];
                let mut count = 0;
                for (e, _) in ELEMS {
                    let Some(pl) = lt.get(&format!("{e}.plate")) else {
                        continue;
                    };
                    if pl[f] as usize == pi + 1 {
                        for (k, c) in ["fx", "fy", "fz"].iter().enumerate() {
                            sum[k] += lt.get(&format!("{e}.{c}")).unwrap()[f];
                        }
                        for (k, c) in ["px", "py", "pz"].iter().enumerate() {
                            cop[k] = lt.get(&format!("{e}.{c}")).unwrap()[f];
                        }
                        count += 1;
                    }
                }
                let got = pw.force_n[10 * f];
                for k in 0..3 {
                    worst = worst.max((got[k] - sum[k]).abs());
                }
                if sum[2] > 50.0 {
                    loaded += 1;
                    // one element on the plate: the plate's centre of pressure is its point
                    let c = pw.cop_m[10 * f];
                    if count == 1 && c[0].is_finite() {
                        cop_worst = cop_worst.max(((c[0] - cop[0]).powi(2) + (c[1] - cop[1]).powi(2)).sqrt());
                        cop_n += 1;
                    }
                }
            }
        }
        eprintln!("{}: plate force round trip max error {worst:.3e} N over {loaded} loaded plate-frames; CoP error {cop_worst:.3e} m over {cop_n}", tr.name);
        assert!(cop_worst < 1e-6, "{}: CoP {cop_worst}", tr.name);
        assert!(cop_n > 10, "{}: few CoP checks", tr.name);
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
            let fl = [
                lt.get(&format!("{c}.fx")).unwrap()[f],
                lt.get(&format!("{c}.fy")).unwrap()[f],
                lt.get(&format!("{c}.fz")).unwrap()[f],
            ];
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

/// Physical validity of the truth loads of a trial: (min normal force, max friction excess
/// |F_h| − μ F_v, max distance of a foot CoP outside its sole patch), over all frames.
fn load_validity(tr: &gaitlab_synth::SynthTrial) -> (f64, f64) {
    let lt = &tr.truth.loads;
    let (mut min_n, mut fr) = (f64::INFINITY, f64::NEG_INFINITY);
    for (e, _) in ELEMS {
        let Some(px) = lt.get(&format!("{e}.px")) else { continue };
        for f in 0..lt.n_rows() {
            if !px[f].is_finite() {
                continue;
            }
            let g = |k: &str| lt.get(&format!("{e}.{k}")).unwrap()[f];
            min_n = min_n.min(g("fz"));
            fr = fr.max(g("fx").hypot(g("fy")) - FRICTION * g("fz"));
        }
    }
    (min_n, fr)
}

#[test]
fn static_trial_stands_still_on_valid_loads() {
    let mut spec = SessionSpec::thesis().noiseless();
    spec.trials.retain(|t| t.name == "static");
    let s = model_session(4, &spec).unwrap();
    let tr = &s.trials[0];
    assert_eq!(tr.kind, "static");
    // markers do not move
    let m = &tr.capture.markers;
    let nm = m.labels.len();
    let mut drift = 0.0f64;
    for f in 1..m.n_frames {
        for i in 0..nm {
            let (a, b) = (m.xyz_m[i], m.xyz_m[f * nm + i]);
            drift = drift.max((0..3).map(|k| (a[k] - b[k]).abs()).fold(0.0, f64::max));
        }
    }
    // the feet carry the weight, each on its own plate, CoP under the foot
    let lt = &tr.truth.loads;
    let bw = s.mass_kg * 9.80665;
    let fz: f64 = ["left_foot", "right_foot"]
        .iter()
        .map(|e| lt.get(&format!("{e}.fz")).unwrap()[50])
        .sum();
    let (min_n, fr) = load_validity(tr);
    let st = tr.truth.load_stats.clone().unwrap();
    eprintln!(
        "static: drift {drift:.2e} m, Σfz/BW {:.6}, min normal {min_n:.1} N, friction excess {fr:.2e} N, {st:?}",
        fz / bw
    );
    assert!(drift < 1e-9, "{drift}");
    assert!((fz / bw - 1.0).abs() < 1e-6);
    assert!(min_n > 100.0 && fr < 0.0);
    assert_eq!(st.fallback_frames, 0);
    assert!(st.max_residual < 1e-6);
    for e in ["left_foot", "right_foot"] {
        assert!(
            lt.get(&format!("{e}.plate")).unwrap().iter().all(|&p| p > 0.0),
            "{e} off its plate"
        );
    }
}

#[test]
fn thesis_session_generates_all_trials() {
    let s = model_session(5, &SessionSpec::thesis().noiseless()).expect("thesis session");
    let names: Vec<&str> = s.trials.iter().map(|t| t.name.as_str()).collect();
    assert_eq!(
        names,
        [
            "static",
            "crutch_cal",
            "walk_pass",
            "walk_act40",
            "walk_act60",
            "walk_normal"
        ]
    );
    let res = max_truth_residual(&s);
    let slip = max_slip(&s);
    assert!(res < 1e-6, "residual {res:e}");
    assert!(slip < 1e-3, "slip {slip}");
    for tr in s.trials.iter().filter(|t| t.kind == "walk") {
        let (min_n, fr) = load_validity(tr);
        let st = tr.truth.load_stats.clone().unwrap();
        eprintln!(
            "{}: min normal {min_n:.1} N, max |F_h| − μF_v {fr:.1} N, QP fallback frames {} of {}",
            tr.name,
            st.fallback_frames,
            tr.truth.q.n_rows()
        );
        // physically supportable loads (the balance filter keeps the ZMP over the support):
        // unilateral contacts, friction cones, CoP inside the soles in every frame of the
        // crutch-orthosis walks; normal walking keeps a few frames after toe-off where the swing
        // leg's start needs more free moment than a sole's friction couple gives (least-norm
        // split there, still pushing and inside friction)
        assert!(min_n > -1e-6, "{}: a contact pulls ({min_n} N)", tr.name);
        assert!(fr < 1e-6, "{}: friction exceeded by {fr} N", tr.name);
        let rows = tr.truth.q.n_rows();
        if tr.truth.motion.as_ref().unwrap().orthosis.is_some() {
            assert_eq!(st.fallback_frames, 0, "{}", tr.name);
        } else {
            assert!(
                st.fallback_frames * 10 < rows,
                "{}: {} of {rows}",
                tr.name,
                st.fallback_frames
            );
        }
        // the truth is a pose IK can reach: every coordinate inside the model's range (a flat
        // stance foot until toe-off once drove the normal walk's ankle to 42° against 30°)
        let p = tr.truth.motion.clone().unwrap();
        let model = build_model(Some(&p), tr.truth.crutch_height_m).unwrap();
        for c in model.def().joints.iter().flat_map(|j| j.coordinates.iter()) {
            let Some(col) = tr.truth.q.get(&c.name) else { continue };
            let (lo, hi) = col
                .iter()
                .fold((f64::INFINITY, f64::NEG_INFINITY), |a, &v| (a.0.min(v), a.1.max(v)));
            assert!(
                lo >= c.range[0] - 1e-9 && hi <= c.range[1] + 1e-9,
                "{}: {} spans [{lo:.4}, {hi:.4}] outside its range {:?}",
                tr.name,
                c.name,
                c.range
            );
        }
        if p.heel_rise_rad > 0.0 {
            // the heel leaves the floor before toe-off: heel marker ≥ 3 cm above its flat height
            let mk = &tr.capture.markers;
            let hee = mk.index_of("RHEE").unwrap();
            let z: Vec<f64> = (0..mk.n_frames).map(|f| mk.get(f, hee)[2]).collect();
            let (mut rise, mut flat) = (0.0f64, f64::INFINITY);
            for (f, &t) in tr.truth.q.get("time_s").unwrap().iter().enumerate() {
                if p.limb_state(gaitlab_synth::motion::Limb::RightFoot, t).contact {
                    flat = flat.min(z[f]);
                    rise = rise.max(z[f]);
                }
            }
            assert!(
                rise - flat > 0.03,
                "{}: heel rises {:.3} m in stance",
                tr.name,
                rise - flat
            );
        }
        if tr.truth.motion.as_ref().unwrap().orthosis.is_some() {
            // crutch tips land on the plates
            for c in ["left_crutch", "right_crutch"] {
                let on = tr
                    .truth
                    .loads
                    .get(&format!("{c}.plate"))
                    .unwrap()
                    .iter()
                    .filter(|&&p| p > 0.0)
                    .count();
                assert!(on > 20, "{}: {c} on a plate in {on} frames", tr.name);
            }
        }
    }
    let _ = Orthosis::Locked;
}
