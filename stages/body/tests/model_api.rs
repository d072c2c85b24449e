//! Built-in model, variants and the CLI-facing API (the `.osim` writer round trip is in
//! gaitlab-opensim's tests).

mod common;
use common::*;
use gaitlab_body::momentum::com;
use gaitlab_body::*;
use gaitlab_opensim::load_model;
use nalgebra::Vector3;

const THESIS_DOFS: [&str; 37] = [
    "pelvis_tilt",
    "pelvis_list",
    "pelvis_rotation",
    "pelvis_tx",
    "pelvis_ty",
    "pelvis_tz",
    "lumbar_extension",
    "lumbar_bending",
    "lumbar_rotation",
    "hip_flexion_r",
    "hip_adduction_r",
    "hip_rotation_r",
    "knee_angle_r",
    "ankle_angle_r",
    "subtalar_angle_r",
    "mtp_angle_r",
    "hip_flexion_l",
    "hip_adduction_l",
    "hip_rotation_l",
    "knee_angle_l",
    "ankle_angle_l",
    "subtalar_angle_l",
    "mtp_angle_l",
    "arm_flex_r",
    "arm_add_r",
    "arm_rot_r",
    "elbow_flex_r",
    "pro_sup_r",
    "wrist_flex_r",
    "wrist_dev_r",
    "arm_flex_l",
    "arm_add_l",
    "arm_rot_l",
    "elbow_flex_l",
    "pro_sup_l",
    "wrist_flex_l",
    "wrist_dev_l",
];

#[test]
fn builtin_fullbody_layout() {
    let (m, w) = load_model("builtin:fullbody").unwrap();
    assert!(w.is_empty());
    assert_eq!(m.ndof(), 37);
    assert_eq!(m.n_bodies(), 20);
    assert!((m.total_mass() - 75.0).abs() < 1e-9, "{}", m.total_mass());
    let names = m.dof_names();
    for n in THESIS_DOFS {
        assert!(names.contains(&n), "missing {n}");
    }
    assert_eq!(&names[..6], &THESIS_DOFS[..6]);
    let mut ws = Workspace::<f64>::new(&m);
    forward_kinematics(&m, &mut ws, &m.default_q());
    let mut mk = vec![Vector3::zeros(); m.n_markers()];
    marker_positions(&m, &ws, &mut mk);
    let p = |n: &str| mk[m.marker_index(n).unwrap()];
    // OpenSim axes: x anterior, y up, z right
    assert!(p("RASI").x > p("RPSI").x && p("RASI").z > 0.0 && p("LASI").z < 0.0);
    assert!(p("RTOE").x > p("RHEE").x);
    assert!(p("RHEE").y > 0.0 && p("RHEE").y < 0.06, "heel height {}", p("RHEE").y);
    assert!(p("C7").y > 1.35 && p("C7").y < 1.55, "C7 {}", p("C7").y);
    let c = com(&m, &ws);
    assert!(c.y > 0.85 && c.y < 1.05, "COM height {}", c.y);
    println!(
        "builtin:fullbody: {} markers, COM height {:.3} m, C7 {:.3} m",
        m.n_markers(),
        c.y,
        p("C7").y
    );
    // flexion signs: hip flexion moves the knee forward, knee flexion moves the ankle back
    let mut q = m.default_q();
    q[m.dof_index("hip_flexion_r").unwrap()] = 0.5;
    q[m.dof_index("knee_angle_r").unwrap()] = 0.5;
    forward_kinematics(&m, &mut ws, &q);
    marker_positions(&m, &ws, &mut mk);
    let knee = mk[m.marker_index("RKNE").unwrap()];
    assert!(knee.x > 0.1);
    assert!(!m.info_text().is_empty());
    let j = m.info_json();
    assert_eq!(j["dof"], 37);
}

#[test]
fn variants_dofs_and_mass() {
    let m = builtin::fullbody();
    let cases = [
        ("full", 37, 20),
        ("hat", 23, 12),
        ("crutches:hand", 37, 22),
        ("crutches:forearm", 31, 22),
        ("orthoses", 31, 24),
        ("full+crutches:hand+orthoses", 31, 26),
        ("hat+orthoses", 17, 16),
    ];
    let mut ws = Workspace::<f64>::new(&m);
    forward_kinematics(&m, &mut ws, &m.default_q());
    let c_full = com(&m, &ws);
    for (v, dof, nb) in cases {
        let mv = m.variant(&VariantSpec::parse(v).unwrap()).unwrap();
        assert_eq!((mv.ndof(), mv.n_bodies()), (dof, nb), "{v}");
        assert_eq!(&mv.dof_names()[..6], &THESIS_DOFS[..6]);
    }
    let hat = m.variant(&VariantSpec::parse("hat").unwrap()).unwrap();
    assert!((hat.total_mass() - 75.0).abs() < 1e-9);
    let mut wh = Workspace::<f64>::new(&hat);
    forward_kinematics(&hat, &mut wh, &hat.default_q());
    let c_hat = com(&hat, &wh);
    assert!(
        (c_hat - c_full).norm() < 1e-12,
        "HAT COM moved {:e}",
        (c_hat - c_full).norm()
    );
    assert!(VariantSpec::parse("hat+crutches:hand").is_err());
    assert!(VariantSpec::parse("wings").is_err());
    // crutch: COM at half height, tip contact slot
    let cr = m.variant(&VariantSpec::parse("crutches:hand").unwrap()).unwrap();
    let b = cr.body(cr.body_index("crutch_r").unwrap());
    assert!((b.com.y - 0.5).abs() < 1e-12 && (b.inertia[(0, 0)] - 0.6 / 12.0).abs() < 1e-12);
    assert!(cr.def().contacts.iter().any(|c| c.name == "crutch_r_tip"));
    // Rajagopal: full removes the patellae and unlocks -> 37 DOF; hat -> 23 DOF
    if let Some(p) = shared("opensim-models/Models/Rajagopal/Rajagopal2016.osim") {
        let (r, w) = load_model(&format!("{}?variant=full", p.display())).unwrap();
        assert_eq!(w.len(), 1, "exactly one warning line: {w:?}");
        println!("Rajagopal import warning: {}", w[0]);
        assert_eq!((r.ndof(), r.n_bodies()), (37, 20));
        let (r2, _) = load_model(&format!("{}?variant=full+hat", p.display())).unwrap();
        assert_eq!(r2.ndof(), 23);
        let (r3, _) = load_model(&p.display().to_string()).unwrap();
        assert_eq!(r3.ndof(), 29, "as shipped: subtalar, mtp, wrist locked; betas coupled");
    }
}

#[test]
fn markers_for_motion_rows() {
    let m = builtin::fullbody();
    let names: Vec<String> = [
        "time",
        "pelvis_ty",
        "/jointset/hip_r/hip_flexion_r/value",
        "knee_angle_r",
        "bogus",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    let rows = vec![vec![0.0, 0.95, 30.0, 45.0, 1.0], vec![0.01, 0.96, 31.0, 44.0, 1.0]];
    let out = model_markers_for_motion(&m, &names, true, &rows).unwrap();
    assert_eq!(out.rows.len(), 2);
    assert_eq!(out.rows[0].len(), 3 * m.n_markers());
    assert_eq!(out.ignored_columns, vec!["time".to_string(), "bogus".to_string()]);
    assert_eq!(out.missing_coordinates.len(), 37 - 3);
    let mut q = m.default_q();
    q[m.dof_index("pelvis_ty").unwrap()] = 0.95;
    q[m.dof_index("hip_flexion_r").unwrap()] = 30f64.to_radians();
    q[m.dof_index("knee_angle_r").unwrap()] = 45f64.to_radians();
    let mut ws = Workspace::<f64>::new(&m);
    forward_kinematics(&m, &mut ws, &q);
    let mut mk = vec![Vector3::zeros(); m.n_markers()];
    marker_positions(&m, &ws, &mut mk);
    for k in 0..m.n_markers() {
        for a in 0..3 {
            assert!((out.rows[0][3 * k + a] - mk[k][a]).abs() < 1e-15);
        }
    }
}

#[test]
fn dual_scalars_work_generically() {
    use num_dual::Dual64;
    let m = builtin::fullbody();
    let n = m.ndof();
    let mut ws = Workspace::<Dual64>::new(&m);
    let q: Vec<Dual64> = m.default_q().iter().map(|&x| Dual64::from_re(x)).collect();
    let mut qd = vec![Dual64::from_re(0.0); n];
    qd[12] = Dual64::new(1.0, 1.0);
    let qdd = vec![Dual64::from_re(0.0); n];
    let mut tau = vec![Dual64::from_re(0.0); n];
    inverse_dynamics(&m, &mut ws, &q, &qd, &qdd, &[], &mut tau);
    assert!(tau.iter().all(|t| t.re.is_finite() && t.eps.is_finite()));
}
