//! `.osim` writer round trip: builtin models, a variant and the OpenSim models of
//! `shared/data` written and read back give the same kinematics and inverse dynamics.

#[path = "../../body/tests/common/mod.rs"]
mod common;
use common::*;
use gaitlab_body::*;
use gaitlab_opensim::{load_model, osim};

fn random_q(m: &Model, rng: &mut Rng) -> Vec<f64> {
    m.dof_ranges()
        .iter()
        .map(|r| rng.uniform(r[0].max(-2.0), r[1].min(2.0)))
        .collect()
}

fn same_kinematics(a: &Model, b: &Model, tag: &str) {
    assert_eq!(a.ndof(), b.ndof(), "{tag}");
    assert_eq!(a.n_markers(), b.n_markers());
    assert!((a.total_mass() - b.total_mass()).abs() < 1e-12);
    let mut wa = Workspace::<f64>::new(a);
    let mut wb = Workspace::<f64>::new(b);
    let mut rng = Rng(77);
    let n = a.ndof();
    let (mut ta, mut tb) = (vec![0.0; n], vec![0.0; n]);
    let mut worst = 0.0f64;
    let mut worst_t = 0.0f64;
    for _ in 0..10 {
        let q = random_q(a, &mut rng);
        let qd: Vec<f64> = (0..n).map(|_| rng.uniform(-2., 2.)).collect();
        let qdd: Vec<f64> = (0..n).map(|_| rng.uniform(-5., 5.)).collect();
        inverse_dynamics(a, &mut wa, &q, &qd, &qdd, &[], &mut ta);
        inverse_dynamics(b, &mut wb, &q, &qd, &qdd, &[], &mut tb);
        for i in 0..a.n_bodies() {
            let j = b.body_index(&a.body(i).name).unwrap();
            worst = worst.max((wa.body_position(i) - wb.body_position(j)).norm());
        }
        for g in 0..n {
            worst_t = worst_t.max((ta[g] - tb[g]).abs());
        }
    }
    println!("{tag}: write/read round trip, max body-origin diff {worst:.2e} m, max tau diff {worst_t:.2e}");
    assert!(worst < 1e-12 && worst_t < 1e-9);
}

#[test]
fn osim_round_trip() {
    let dir = std::env::temp_dir().join("gaitlab_body_written");
    std::fs::create_dir_all(&dir).unwrap();
    let mut models = vec![
        ("builtin_fullbody".to_string(), builtin::fullbody()),
        (
            "builtin_crutches_orthoses".to_string(),
            builtin::fullbody()
                .variant(&VariantSpec::parse("crutches:hand+orthoses").unwrap())
                .unwrap(),
        ),
    ];
    for (tag, rel) in [
        (
            "gait2354",
            "opensim-models/Models/Gait2354_Simbody/gait2354_simbody.osim",
        ),
        ("rajagopal2016", "opensim-models/Models/Rajagopal/Rajagopal2016.osim"),
        (
            "moco3d",
            "opensim-core/OpenSim/Examples/Moco/example3DWalking/subject_walk_scaled.osim",
        ),
    ] {
        if let Some(p) = shared(rel) {
            models.push((tag.to_string(), load_model(&p.display().to_string()).unwrap().0));
        }
    }
    for (tag, m) in models {
        let path = dir.join(format!("{tag}.osim"));
        osim::write_osim(&m, &path).unwrap();
        let (d2, w) = osim::read_osim(&path).unwrap();
        assert!(w.is_empty(), "{tag}: {w:?}");
        let m2 = Model::new(d2).unwrap();
        same_kinematics(&m, &m2, &tag);
    }
    println!("written models in {}", dir.display());
}
