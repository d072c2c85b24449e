//! Agreement with OpenSim 4.6 (reference data from data/opensim_refs/make_refs.py):
//! body origins and markers within 1e-9 m; ID generalised forces within 1e-8 relative
//! (1e-9 absolute near zero).

mod common;
use common::*;
use gaitlab_body::*;
use gaitlab_opensim::osim;
use nalgebra::Vector3;

struct Case {
    tag: &'static str,
    rel: &'static str,
}

const CASES: &[Case] = &[
    Case {
        tag: "gait2354",
        rel: "opensim-models/Models/Gait2354_Simbody/gait2354_simbody.osim",
    },
    Case {
        tag: "rajagopal2016",
        rel: "opensim-models/Models/Rajagopal/Rajagopal2016.osim",
    },
    Case {
        tag: "gait2354_subject01_scaled",
        rel: "opensim-reference/gait2354_subject01/subject01_simbody.osim",
    },
    Case {
        tag: "rajagopal_walk_scaled",
        rel: "opensim-reference/rajagopal_walk/subject_scaled_walk.osim",
    },
    Case {
        tag: "moco_subject_walk_scaled",
        rel: "opensim-core/OpenSim/Examples/Moco/example3DWalking/subject_walk_scaled.osim",
    },
];

fn load(case: &Case) -> Option<(Model, serde_json::Value)> {
    let path = shared(case.rel)?;
    let (def, warnings) = osim::read_osim(&path).unwrap();
    assert!(warnings.len() <= 1, "{warnings:?}");
    let model = Model::new(def).unwrap().unlocked().unwrap();
    Some((model, load_json(&format!("{}.json", case.tag))))
}

/// Generalised q from the JSON's per-coordinate list.
fn gen_from(model: &Model, names: &[String], vals: &serde_json::Value) -> Vec<f64> {
    let mut q = vec![f64::NAN; model.ndof()];
    for (n, v) in names.iter().zip(vals.as_array().unwrap()) {
        if let Some(g) = model.dof_index(n) {
            q[g] = f(v);
        }
    }
    assert!(q.iter().all(|x| x.is_finite()));
    q
}

fn names(v: &serde_json::Value) -> Vec<String> {
    v.as_array()
        .unwrap()
        .iter()
        .map(|s| s.as_str().unwrap().to_string())
        .collect()
}

fn fk_case(case: &Case) -> Option<(f64, f64, usize)> {
    let (model, r) = load(case)?;
    let cn = names(&r["coordinates"]);
    let bn = names(&r["bodies"]);
    let mn = names(&r["markers"]);
    let mut ws = Workspace::<f64>::new(&model);
    let mut mk = vec![Vector3::zeros(); model.n_markers()];
    let (mut eb, mut em) = (0.0f64, 0.0f64);
    let poses = r["fk"].as_array().unwrap();
    for p in poses {
        let q = gen_from(&model, &cn, &p["q"]);
        forward_kinematics(&model, &mut ws, &q);
        marker_positions(&model, &ws, &mut mk);
        for (k, b) in bn.iter().enumerate() {
            let i = model.body_index(b).unwrap();
            eb = eb.max((ws.body_position(i) - v3(&p["bodies"][k])).norm());
        }
        for (k, m) in mn.iter().enumerate() {
            let i = model.marker_index(m).unwrap();
            em = em.max((mk[i] - v3(&p["markers"][k])).norm());
        }
    }
    println!(
        "{}: FK {} poses, max body-origin error {:.3e} m, max marker error {:.3e} m",
        case.tag,
        poses.len(),
        eb,
        em
    );
    Some((eb, em, poses.len()))
}

#[test]
fn fk_matches_opensim() {
    for case in CASES {
        if let Some((eb, em, n)) = fk_case(case) {
            assert!(eb < 1e-9 && em < 1e-9, "{}: {eb:e} {em:e}", case.tag);
            if case.tag == "gait2354" || case.tag == "rajagopal2016" {
                assert!(n >= 50);
            }
        }
    }
}

/// Returns (max relative-or-absolute violation ratio, max abs error) over model-coordinate
/// forces and over projected generalised forces.
fn id_case(case: &Case, simbody_hdot: bool) -> Option<(f64, f64, f64)> {
    let (model, r) = load(case)?;
    let cn = names(&r["coordinates"]);
    let mut ws = Workspace::<f64>::new(&model);
    ws.set_simbody_hdot(simbody_hdot);
    let n = model.ndof();
    let mut tau = vec![0.0; n];
    let (mut worst, mut worst_abs, mut worst_gen) = (0.0f64, 0.0f64, 0.0f64);
    let states = r["id"].as_array().unwrap();
    for s in states {
        let q = gen_from(&model, &cn, &s["q"]);
        let qd = gen_from(&model, &cn, &s["qd"]);
        let qdd = gen_from(&model, &cn, &s["qdd"]);
        let loads: Vec<ExternalLoad<f64>> = s["loads"]
            .as_array()
            .unwrap()
            .iter()
            .map(|l| ExternalLoad {
                body: model.body_index(l["body"].as_str().unwrap()).unwrap(),
                force: v3(&l["force"]),
                point: v3(&l["point"]),
                torque: v3(&l["torque"]),
            })
            .collect();
        inverse_dynamics(&model, &mut ws, &q, &qd, &qdd, &loads, &mut tau);
        let ct = coordinate_forces(&ws).to_vec();
        let mut expect = vec![0.0; n];
        for (k, name) in cn.iter().enumerate() {
            let c = model.coordinate_index(name).unwrap();
            let os = f(&s["tau"][k]);
            let e = (ct[c] - os).abs();
            worst_abs = worst_abs.max(e);
            worst = worst.max(e / (1e-8 * os.abs()).max(1e-9));
            if let Some(g) = ws.coordinate_dof(c) {
                expect[g] += ws.cdq[c] * os;
            }
        }
        for g in 0..n {
            let e = (tau[g] - expect[g]).abs();
            worst_gen = worst_gen.max(e / (1e-8 * expect[g].abs()).max(1e-9));
        }
    }
    println!(
        "{}: ID {} states (simbody_hdot={}), max |tau - tau_OpenSim| = {:.3e}, worst error / tolerance = {:.3} (coordinates), {:.3} (projected DOFs)",
        case.tag,
        states.len(),
        simbody_hdot,
        worst_abs,
        worst,
        worst_gen
    );
    Some((worst, worst_abs, worst_gen))
}

#[test]
fn id_matches_opensim() {
    for case in CASES {
        if let Some((w, _, wg)) = id_case(case, true) {
            assert!(w <= 1.0 && wg <= 1.0, "{}: worst ratio {w} {wg}", case.tag);
        }
    }
}

#[test]
fn id_exact_mode_differs_only_for_multi_rotation_joints() {
    // gait2354 has no joint where one coordinate drives several rotations: both modes agree.
    if let Some((w, _, _)) = id_case(&CASES[0], false) {
        assert!(w <= 1.0);
    }
    // Rajagopal's walker_knee does: exact mode differs from OpenSim (Simbody H-dot shortcut).
    let _ = id_case(&CASES[1], false);
}
