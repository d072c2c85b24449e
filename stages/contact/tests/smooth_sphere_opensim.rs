//! `smooth_sphere_half_space` against OpenSim 4.6 (PyPI `opensim`): the committed outputs of
//! `reference/smooth_sphere_opensim.py` hold, for random states of two models, the body motions
//! OpenSim computed and OpenSim's `getRecordValues` of every `SmoothSphereHalfSpaceForce` near
//! or in contact. We feed the motions to the Rust formula and compare all 12 numbers.
//!
//! Error measure, per body and per vector (force or torque): `max_i |a_i − b_i| / max(|b|, 1)`
//! with `b` OpenSim's vector, `|b|` its Euclidean norm and 1 in N or N·m; it must be ≤ 1e-9.

use gaitlab_contact::smooth_sphere::*;
use nalgebra::{Matrix3, Vector3};
use serde_json::Value;

const TOL: f64 = 1e-9;

fn reference(name: &str) -> Value {
    let p = format!("{}/reference/smooth_sphere_{name}.json", env!("CARGO_MANIFEST_DIR"));
    serde_json::from_str(&std::fs::read_to_string(&p).unwrap()).unwrap()
}

fn v3(v: &Value) -> Vector3<f64> {
    Vector3::new(v[0].as_f64().unwrap(), v[1].as_f64().unwrap(), v[2].as_f64().unwrap())
}

fn m3(v: &Value) -> Matrix3<f64> {
    Matrix3::from_fn(|i, j| v[i][j].as_f64().unwrap())
}

fn f(v: &Value, key: &str) -> f64 {
    v[key].as_f64().unwrap_or_else(|| panic!("missing {key}"))
}

fn params(fv: &Value) -> SmoothSphereParams {
    SmoothSphereParams {
        stiffness_n_per_m2: f(fv, "stiffness"),
        dissipation_s_per_m: f(fv, "dissipation"),
        static_friction: f(fv, "static_friction"),
        dynamic_friction: f(fv, "dynamic_friction"),
        viscous_friction_s_per_m: f(fv, "viscous_friction"),
        transition_velocity_mps: f(fv, "transition_velocity"),
        constant_contact_force: f(fv, "constant_contact_force"),
        hertz_smoothing_per_m: f(fv, "hertz_smoothing"),
        hunt_crossley_smoothing_s_per_m: f(fv, "hunt_crossley_smoothing"),
    }
}

fn geometry(fv: &Value) -> SmoothSphereGeometry {
    SmoothSphereGeometry {
        sphere_radius_m: f(fv, "radius_m"),
        sphere_location_in_body_m: v3(&fv["sphere_location_in_body_m"]),
        half_space_rotation_in_body: m3(&fv["half_space_rotation_in_body"]),
        half_space_location_in_body_m: v3(&fv["half_space_location_in_body_m"]),
    }
}

fn motion(b: &Value) -> BodyMotion<f64> {
    BodyMotion {
        rotation: m3(&b["R"]),
        origin_m: v3(&b["p"]),
        angular_velocity_rad_per_s: v3(&b["w"]),
        origin_velocity_mps: v3(&b["v"]),
    }
}

/// `max_i |a_i − b_i| / max(|b|, 1)`.
fn rel_err(a: &Vector3<f64>, b: &Vector3<f64>) -> f64 {
    (a - b).amax() / b.norm().max(1.0)
}

/// Worst error of the four vectors against OpenSim's 12 record values.
fn record_err(c: &SmoothSphereContact<f64>, rec: &Value) -> f64 {
    let r = |k: usize| {
        Vector3::new(
            rec[k].as_f64().unwrap(),
            rec[k + 1].as_f64().unwrap(),
            rec[k + 2].as_f64().unwrap(),
        )
    };
    [
        rel_err(&c.sphere.force_n, &r(0)),
        rel_err(&c.sphere.torque_nm, &r(3)),
        rel_err(&c.half_space.force_n, &r(6)),
        rel_err(&c.half_space.torque_nm, &r(9)),
    ]
    .into_iter()
    .fold(0.0, f64::max)
}

/// Checks one model's reference; returns (states, records, records in contact, worst error).
fn check_model(name: &str) -> (usize, usize, usize, f64) {
    let r = reference(name);
    let forces = r["forces"].as_array().unwrap();
    let states = r["states"].as_array().unwrap();
    let (mut n, mut n_contact, mut worst) = (0, 0, 0.0f64);
    for (si, s) in states.iter().enumerate() {
        for c in s["contacts"].as_array().unwrap() {
            let fv = &forces[c["force"].as_u64().unwrap() as usize];
            let sb = motion(&s["bodies"][fv["sphere_body"].as_str().unwrap()]);
            let hb = motion(&s["bodies"][fv["half_space_body"].as_str().unwrap()]);
            let g = geometry(fv);
            let out = smooth_sphere_half_space(&params(fv), &g, &sb, &hb);
            // The kinematic inputs agree with OpenSim's own sphere centre and its velocity.
            let centre = sb.point_m(&g.sphere_location_in_body_m);
            assert!((centre - v3(&c["sphere_centre_m"])).amax() < 1e-14);
            let vc = sb.velocity_at_mps(&centre) - v3(&c["sphere_centre_velocity_mps"]);
            assert!(vc.amax() < 1e-12, "state {si}: centre velocity off by {}", vc.amax());
            let hs = &s["half_spaces"][fv["half_space"].as_str().unwrap()];
            assert!((out.normal - m3(&hs["R"]).column(0)).amax() < 1e-15);
            assert!((out.indentation_m - f(c, "indentation_m")).abs() < 1e-14);
            let e = record_err(&out, &c["record"]);
            assert!(e <= TOL, "{name} state {si} force {}: error {e:e}", fv["name"]);
            worst = worst.max(e);
            n += 1;
            n_contact += usize::from(out.indentation_m > 0.0);
        }
    }
    eprintln!(
        "{name}: {} states, {n} records, {n_contact} in contact, worst error {worst:e}",
        states.len()
    );
    (states.len(), n, n_contact, worst)
}

#[test]
fn equals_opensim_on_2d_gait() {
    let (states, _, n_contact, _) = check_model("2d_gait");
    assert!(states >= 200 && n_contact >= 200);
}

#[test]
fn equals_opensim_on_3d_walking() {
    let (states, _, n_contact, _) = check_model("3d_walking");
    assert!(states >= 200 && n_contact >= 200);
}
