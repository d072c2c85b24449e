//! `osim::contact` on Moco's models in `shared/data`, checked against what OpenSim 4.6 itself
//! read (the parameters and geometry recorded by
//! `stages/contact/reference/smooth_sphere_opensim.py`), then fed to
//! `gaitlab_contact::smooth_sphere` and compared to OpenSim's forces; and, for `2D_gait.osim`,
//! end to end: gaitlab's own model loader and forward kinematics from OpenSim's q, u.
//!
//! Force error measure, per body and vector: `max_i |a_i − b_i| / max(|b|, 1 N or N·m)`.

use std::path::{Path, PathBuf};

use gaitlab_body::{forward_kinematics_vel, Model, Workspace};
use gaitlab_contact::smooth_sphere::*;
use gaitlab_opensim::osim::contact::*;
use nalgebra::{Matrix3, Vector3};
use serde_json::Value;

const TOL: f64 = 1e-9;
const MOCO: &str = "opensim-core/OpenSim/Examples/Moco";

/// `shared/data`, or `None` (with a notice) when absent; with `CI` set, absence fails.
fn data_dir() -> Option<PathBuf> {
    let d = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data");
    if d.is_dir() {
        return Some(d);
    }
    if std::env::var_os("CI").is_some() {
        panic!("test data missing: {} (CI is set, so this is a failure)", d.display());
    }
    eprintln!("NOTICE: {} not found; skipping this data test", d.display());
    None
}

fn reference(name: &str) -> Value {
    let p = format!(
        "{}/../contact/reference/smooth_sphere_{name}.json",
        env!("CARGO_MANIFEST_DIR")
    );
    serde_json::from_str(&std::fs::read_to_string(&p).unwrap()).unwrap()
}

fn v3(v: &Value) -> Vector3<f64> {
    Vector3::from_fn(|i, _| v[i].as_f64().unwrap())
}

fn m3(v: &Value) -> Matrix3<f64> {
    Matrix3::from_fn(|i, j| v[i][j].as_f64().unwrap())
}

fn motion(b: &Value) -> BodyMotion<f64> {
    BodyMotion {
        rotation: m3(&b["R"]),
        origin_m: v3(&b["p"]),
        angular_velocity_rad_per_s: v3(&b["w"]),
        origin_velocity_mps: v3(&b["v"]),
    }
}

/// The conversion a caller makes: imported plain data to the contact crate's inputs (socket
/// frames of these models are bodies or ground, so "in the socket frame" is "in the body").
fn to_contact(set: &ContactSet, f: &SmoothSphereForceDef) -> (SmoothSphereParams, SmoothSphereGeometry) {
    let s = set.sphere(&f.socket_sphere).unwrap();
    let h = set.half_space(&f.socket_half_space).unwrap();
    let params = SmoothSphereParams {
        stiffness_n_per_m2: f.stiffness,
        dissipation_s_per_m: f.dissipation,
        static_friction: f.static_friction,
        dynamic_friction: f.dynamic_friction,
        viscous_friction_s_per_m: f.viscous_friction,
        transition_velocity_mps: f.transition_velocity,
        constant_contact_force: f.constant_contact_force,
        hertz_smoothing_per_m: f.hertz_smoothing,
        hunt_crossley_smoothing_s_per_m: f.hunt_crossley_smoothing,
    };
    let geometry = SmoothSphereGeometry {
        sphere_radius_m: s.radius_m,
        sphere_location_in_body_m: s.location_m,
        half_space_rotation_in_body: rotation_from_orientation_rad(&h.orientation_rad),
        half_space_location_in_body_m: h.location_m,
    };
    (params, geometry)
}

/// The imported forces are OpenSim's, in OpenSim's order, with OpenSim's values.
fn same_as_opensim(set: &ContactSet, r: &Value) -> Vec<(SmoothSphereParams, SmoothSphereGeometry)> {
    let forces = r["forces"].as_array().unwrap();
    assert_eq!(set.forces.len(), forces.len());
    let mut out = vec![];
    for (f, o) in set.forces.iter().zip(forces) {
        assert_eq!(f.name, o["name"].as_str().unwrap());
        let (p, g) = to_contact(set, f);
        let num = |k: &str| o[k].as_f64().unwrap();
        let pairs = [
            (p.stiffness_n_per_m2, num("stiffness")),
            (p.dissipation_s_per_m, num("dissipation")),
            (p.static_friction, num("static_friction")),
            (p.dynamic_friction, num("dynamic_friction")),
            (p.viscous_friction_s_per_m, num("viscous_friction")),
            (p.transition_velocity_mps, num("transition_velocity")),
            (p.constant_contact_force, num("constant_contact_force")),
            (p.hertz_smoothing_per_m, num("hertz_smoothing")),
            (p.hunt_crossley_smoothing_s_per_m, num("hunt_crossley_smoothing")),
            (g.sphere_radius_m, num("radius_m")),
        ];
        for (k, (a, b)) in pairs.into_iter().enumerate() {
            assert!(same_number(a, b), "{}: value {k}: {a} vs OpenSim {b}", f.name);
        }
        let loc = (g.sphere_location_in_body_m, v3(&o["sphere_location_in_body_m"]));
        let hloc = (g.half_space_location_in_body_m, v3(&o["half_space_location_in_body_m"]));
        for (a, b) in [loc, hloc] {
            assert!(
                (0..3).all(|i| same_number(a[i], b[i])),
                "{}: {a:?} vs OpenSim {b:?}",
                f.name
            );
        }
        let dr = (g.half_space_rotation_in_body - m3(&o["half_space_rotation_in_body"])).amax();
        assert!(dr < 1e-15, "{}: half-space rotation off by {dr:e}", f.name);
        out.push((p, g));
    }
    out
}

/// Equal to OpenSim's number up to its XML parsing, which is not always correctly rounded
/// (`0.010435842527310599` in `2D_gait.osim` reads 1 ulp off in OpenSim 4.6).
fn same_number(a: f64, b: f64) -> bool {
    (a - b).abs() <= 4.0 * f64::EPSILON * b.abs()
}

fn rel_err(a: &Vector3<f64>, rec: &Value, k: usize) -> f64 {
    let b = Vector3::from_fn(|i, _| rec[k + i].as_f64().unwrap());
    (a - b).amax() / b.norm().max(1.0)
}

fn record_err(c: &SmoothSphereContact<f64>, rec: &Value) -> f64 {
    let e = [
        rel_err(&c.sphere.force_n, rec, 0),
        rel_err(&c.sphere.torque_nm, rec, 3),
        rel_err(&c.half_space.force_n, rec, 6),
        rel_err(&c.half_space.torque_nm, rec, 9),
    ];
    e.into_iter().fold(0.0, f64::max)
}

/// Imported parameters on OpenSim's recorded body motions give OpenSim's forces; returns the
/// worst error and the number of records.
fn imported_forces_match(set: &ContactSet, r: &Value, name: &str) -> (f64, usize) {
    let inputs = same_as_opensim(set, r);
    let (mut worst, mut n) = (0.0f64, 0);
    for s in r["states"].as_array().unwrap() {
        for c in s["contacts"].as_array().unwrap() {
            let k = c["force"].as_u64().unwrap() as usize;
            let fo = &r["forces"][k];
            let sb = motion(&s["bodies"][fo["sphere_body"].as_str().unwrap()]);
            let hb = motion(&s["bodies"][fo["half_space_body"].as_str().unwrap()]);
            let out = smooth_sphere_half_space(&inputs[k].0, &inputs[k].1, &sb, &hb);
            let e = record_err(&out, &c["record"]);
            assert!(e <= TOL, "{name}: {} error {e:e}", set.forces[k].name);
            worst = worst.max(e);
            n += 1;
        }
    }
    eprintln!("{name}: imported parameters, {n} records, worst error {worst:e}");
    (worst, n)
}

#[test]
fn import_2d_gait_osim_equals_opensim() {
    let Some(d) = data_dir() else { return };
    let set = read_osim_contact(&d.join(MOCO).join("example2DWalking/2D_gait.osim")).unwrap();
    assert_eq!((set.spheres.len(), set.half_spaces.len(), set.forces.len()), (4, 1, 4));
    let (_, n) = imported_forces_match(&set, &reference("2d_gait"), "2D_gait");
    assert!(n >= 250);
}

#[test]
fn import_3d_walking_xml_files_equals_opensim() {
    let Some(d) = data_dir() else { return };
    let dir = d.join(MOCO).join("example3DWalking");
    let set = read_contact_files(
        &dir.join("subject_walk_scaled_ContactGeometrySet.xml"),
        &dir.join("subject_walk_scaled_ContactForceSet.xml"),
    )
    .unwrap();
    assert_eq!(
        (set.spheres.len(), set.half_spaces.len(), set.forces.len()),
        (12, 1, 12)
    );
    let (_, n) = imported_forces_match(&set, &reference("3d_walking"), "3D walking");
    assert!(n >= 200);
}

/// Body motion from gaitlab's forward kinematics (velocity level).
fn gaitlab_motion(ws: &Workspace<f64>, b: usize) -> BodyMotion<f64> {
    BodyMotion {
        rotation: ws.rot[b],
        origin_m: ws.pos[b],
        angular_velocity_rad_per_s: ws.omega[b],
        origin_velocity_mps: ws.vel[b],
    }
}

/// gaitlab's state vectors from OpenSim's coordinate values and speeds.
fn gaitlab_state(model: &Model, r: &Value, s: &Value) -> (Vec<f64>, Vec<f64>) {
    let (mut q, mut u) = (vec![0.0; model.ndof()], vec![0.0; model.ndof()]);
    for (k, name) in r["coordinates"].as_array().unwrap().iter().enumerate() {
        let name = name.as_str().unwrap();
        let Some(g) = model.dof_index(name) else {
            // Coupled (the patella's knee_angle_*_beta): off the foot's chain, set by gaitlab.
            assert!(
                model.coordinate_index(name).is_some() && name.ends_with("_beta"),
                "{name}"
            );
            continue;
        };
        q[g] = s["q"][k].as_f64().unwrap();
        u[g] = s["u"][k].as_f64().unwrap();
    }
    (q, u)
}

fn motion_err(a: &BodyMotion<f64>, b: &BodyMotion<f64>) -> f64 {
    let e = [
        (a.rotation - b.rotation).amax(),
        (a.origin_m - b.origin_m).amax(),
        (a.angular_velocity_rad_per_s - b.angular_velocity_rad_per_s).amax(),
        (a.origin_velocity_mps - b.origin_velocity_mps).amax(),
    ];
    e.into_iter().fold(0.0, f64::max)
}

/// End to end: gaitlab's loader and forward kinematics from OpenSim's q, u, the imported
/// contact, and our force, against OpenSim's forces; returns (records, worst body-motion
/// difference, worst force error).
fn end_to_end(model_file: &Path, set: &ContactSet, r: &Value) -> (usize, f64, f64) {
    let (model, _) = gaitlab_opensim::load_model(model_file.to_str().unwrap()).unwrap();
    let mut ws = Workspace::<f64>::new(&model);
    let (mut worst_kin, mut worst, mut n) = (0.0f64, 0.0f64, 0);
    for s in r["states"].as_array().unwrap() {
        let (q, u) = gaitlab_state(&model, r, s);
        forward_kinematics_vel(&model, &mut ws, &q, &u);
        for c in s["contacts"].as_array().unwrap() {
            let f = &set.forces[c["force"].as_u64().unwrap() as usize];
            let (p, g) = to_contact(set, f);
            let body = set
                .sphere(&f.socket_sphere)
                .unwrap()
                .socket_frame
                .rsplit('/')
                .next()
                .unwrap();
            let sb = gaitlab_motion(&ws, model.body_index(body).unwrap());
            worst_kin = worst_kin.max(motion_err(&sb, &motion(&s["bodies"][body])));
            let out = smooth_sphere_half_space(&p, &g, &sb, &BodyMotion::ground());
            let e = record_err(&out, &c["record"]);
            assert!(e <= TOL, "{}: error {e:e}", f.name);
            worst = worst.max(e);
            n += 1;
        }
    }
    eprintln!(
        "{}: end to end, {n} records, body motion off by {worst_kin:e}, worst force error {worst:e}",
        model_file.display()
    );
    (n, worst_kin, worst)
}

#[test]
fn end_to_end_2d_gait_from_q_u_equals_opensim() {
    let Some(d) = data_dir() else { return };
    let file = d.join(MOCO).join("example2DWalking/2D_gait.osim");
    let set = read_osim_contact(&file).unwrap();
    let (n, worst_kin, _) = end_to_end(&file, &set, &reference("2d_gait"));
    assert!(worst_kin < 1e-12 && n >= 250);
}

#[test]
fn end_to_end_3d_walking_from_q_u_equals_opensim() {
    let Some(d) = data_dir() else { return };
    let dir = d.join(MOCO).join("example3DWalking");
    let set = read_contact_files(
        &dir.join("subject_walk_scaled_ContactGeometrySet.xml"),
        &dir.join("subject_walk_scaled_ContactForceSet.xml"),
    )
    .unwrap();
    let (n, worst_kin, _) = end_to_end(&dir.join("subject_walk_scaled.osim"), &set, &reference("3d_walking"));
    assert!(worst_kin < 1e-12 && n >= 200);
}

fn tmp_file(name: &str, text: &str) -> PathBuf {
    let d = Path::new(env!("CARGO_TARGET_TMPDIR")).join("gaitlab-opensim-smooth_sphere_contact");
    std::fs::create_dir_all(&d).unwrap();
    let p = d.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

const GEOMETRY: &str = r#"<OpenSimDocument Version="40600"><ContactGeometrySet name="g"><objects>
<ContactHalfSpace name="floor"><socket_frame>/ground</socket_frame><orientation>0 0 -1.5707963267948966</orientation></ContactHalfSpace>
<ContactSphere name="heel"><socket_frame>/bodyset/calcn_r</socket_frame><location>0.01 0 0</location><radius>RADIUS</radius></ContactSphere>
</objects></ContactGeometrySet></OpenSimDocument>"#;

const FORCES: &str = r#"<OpenSimDocument Version="40600"><ForceSet name="f"><objects>
<SmoothSphereHalfSpaceForce name="contactHeel"><socket_sphere>/contactgeometryset/SPHERE</socket_sphere>
<socket_half_space>/contactgeometryset/floor</socket_half_space><stiffness>STIFF</stiffness></SmoothSphereHalfSpaceForce>
</objects></ForceSet></OpenSimDocument>"#;

fn read_pair(tag: &str, radius: &str, sphere: &str, stiffness: &str) -> Result<ContactSet, String> {
    let g = tmp_file(&format!("{tag}_geometry.xml"), &GEOMETRY.replace("RADIUS", radius));
    let f = FORCES.replace("SPHERE", sphere).replace("STIFF", stiffness);
    let f = tmp_file(&format!("{tag}_forces.xml"), &f);
    read_contact_files(&g, &f).map_err(|e| e.to_string())
}

#[test]
fn defaults_and_one_line_errors_naming_file_and_item() {
    let ok = read_pair("ok", "0.035", "heel", "1e6").unwrap();
    let f = &ok.forces[0];
    assert_eq!((f.stiffness, f.dissipation, f.transition_velocity), (1e6, 0.0, 0.01));
    assert_eq!(
        (f.constant_contact_force, f.hertz_smoothing, f.hunt_crossley_smoothing),
        (1e-5, 300.0, 50.0)
    );
    assert_eq!(
        ok.sphere("/contactgeometryset/heel").unwrap().location_m,
        Vector3::new(0.01, 0.0, 0.0)
    );
    let cases = [
        (
            "stiff",
            "0.035",
            "heel",
            "lots",
            "stiff_forces.xml",
            "<SmoothSphereHalfSpaceForce 'contactHeel'/stiffness>: bad value 'lots'",
        ),
        (
            "radius",
            "-1",
            "heel",
            "1e6",
            "radius_geometry.xml",
            "<ContactSphere 'heel'/radius>: missing or not positive",
        ),
        (
            "socket",
            "0.035",
            "toe",
            "1e6",
            "socket_forces.xml",
            "no ContactSphere '/contactgeometryset/toe'",
        ),
    ];
    for (tag, radius, sphere, stiff, file, item) in cases {
        let e = read_pair(tag, radius, sphere, stiff).unwrap_err();
        eprintln!("{e}");
        assert!(!e.contains('\n') && e.contains(file) && e.contains(item), "{e}");
    }
    let e = read_contact_force_set(Path::new("/nonexistent/forces.xml"))
        .unwrap_err()
        .to_string();
    assert!(e.contains("/nonexistent/forces.xml"), "{e}");
}
