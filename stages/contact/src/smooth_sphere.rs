//! OpenSim's `SmoothSphereHalfSpaceForce` (Simbody `SmoothSphereHalfSpaceForceImpl::calcForce`,
//! the contact of Moco's and PredSim's walking examples), written generically over
//! [`Scalar`] so that dual numbers give exact derivatives.
//!
//! # Conventions (Simbody's, reproduced exactly)
//!
//! * The half-space frame `H` is fixed on a body; the solid occupies `x > 0` of `H` and its
//!   boundary is the `y-z` plane of `H`. The contact normal `n` is `H`'s x-axis in ground: it
//!   points *into* the solid, i.e. in the direction the sphere pushes.
//! * Indentation `δ = (c − o_H)·x_H + r` with `c` the sphere centre, evaluated (as Simbody does)
//!   in the half-space body's frame. `δ > 0` is penetration.
//! * Contact point `P = c + r n − δ/2 n` (midway between the two deformed surfaces).
//! * The slip velocity is that of the sphere body's material point at `P` relative to the
//!   half-space body's material point at `P`: `v = v₁(P) − v₂(P)`, `v_n = v·n`,
//!   `v_t = v − v_n n`.
//! * Hertz: `k = ½ E^(2/3)`, `f_h = (4/3) k √(r k) (√(δ² + cf))^(3/2) · (½ + ½ tanh(b_d δ))`.
//! * Hunt–Crossley: `f = f_h (1 + (3/2) c v_n) · (½ + ½ tanh(b_v (v_n + 2/(3c))))`.
//! * Friction: `v_s = √(|v_t|² + cf)`, `v_r = v_s / v_trans`,
//!   `f_f = f (min(v_r, 1)(μ_d + 2(μ_s − μ_d)/(1 + v_r²)) + μ_v v_s)`.
//! * `F = f n + f_f v_t / v_s` is the force **on the half-space body**; the sphere body gets
//!   `−F`. Both act at `P`; each body's torque is about its own origin, expressed in ground
//!   (what OpenSim's `getRecordValues` reports: sphere force, sphere torque, half-space force,
//!   half-space torque).
//!
//! `cf` (OpenSim's `constant_contact_force`) is added both to `δ²` (m²) and to `|v_t|²`
//! (m²/s²), exactly as Simbody does; it keeps the force and its derivatives finite and smooth
//! at zero indentation and zero slip.

use gaitlab_dual::Scalar;
use nalgebra::{Matrix3, Vector3};

/// Parameters of one force, OpenSim's properties (SI). Defaults are OpenSim's.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SmoothSphereParams {
    /// `stiffness`: plane-strain modulus `E` (N/m²).
    pub stiffness_n_per_m2: f64,
    /// `dissipation`: Hunt–Crossley `c` (s/m).
    pub dissipation_s_per_m: f64,
    /// `static_friction` `μ_s` (–).
    pub static_friction: f64,
    /// `dynamic_friction` `μ_d` (–).
    pub dynamic_friction: f64,
    /// `viscous_friction` `μ_v` (s/m).
    pub viscous_friction_s_per_m: f64,
    /// `transition_velocity` `v_trans` (m/s).
    pub transition_velocity_mps: f64,
    /// `constant_contact_force` `cf`, added to `δ²` and `|v_t|²` (see the module doc).
    pub constant_contact_force: f64,
    /// `hertz_smoothing` `b_d` (1/m).
    pub hertz_smoothing_per_m: f64,
    /// `hunt_crossley_smoothing` `b_v` (s/m).
    pub hunt_crossley_smoothing_s_per_m: f64,
}

impl Default for SmoothSphereParams {
    fn default() -> Self {
        SmoothSphereParams {
            stiffness_n_per_m2: 1.0,
            dissipation_s_per_m: 0.0,
            static_friction: 0.0,
            dynamic_friction: 0.0,
            viscous_friction_s_per_m: 0.0,
            transition_velocity_mps: 0.01,
            constant_contact_force: 1e-5,
            hertz_smoothing_per_m: 300.0,
            hunt_crossley_smoothing_s_per_m: 50.0,
        }
    }
}

/// Where the sphere and the half-space sit on their bodies (Simbody's mobilized bodies, i.e.
/// OpenSim's base frames of the geometries' socket frames).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SmoothSphereGeometry {
    /// Sphere radius `r` (m).
    pub sphere_radius_m: f64,
    /// Sphere centre in the sphere body's frame (m). (OpenSim ignores the sphere's orientation.)
    pub sphere_location_in_body_m: Vector3<f64>,
    /// Rotation half-space frame → half-space body frame (columns: `H`'s axes in the body).
    pub half_space_rotation_in_body: Matrix3<f64>,
    /// Origin of the half-space frame in the half-space body's frame (m).
    pub half_space_location_in_body_m: Vector3<f64>,
}

/// Pose and velocity of a body in ground.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BodyMotion<T: Scalar> {
    /// Rotation body → ground.
    pub rotation: Matrix3<T>,
    /// Body origin in ground (m).
    pub origin_m: Vector3<T>,
    /// Angular velocity in ground (rad/s).
    pub angular_velocity_rad_per_s: Vector3<T>,
    /// Velocity of the body origin in ground (m/s).
    pub origin_velocity_mps: Vector3<T>,
}

impl<T: Scalar> BodyMotion<T> {
    /// A body at rest at the ground origin (ground itself).
    pub fn ground() -> Self {
        BodyMotion {
            rotation: Matrix3::identity(),
            origin_m: Vector3::zeros(),
            angular_velocity_rad_per_s: Vector3::zeros(),
            origin_velocity_mps: Vector3::zeros(),
        }
    }

    /// Ground position of a point given in the body frame.
    pub fn point_m(&self, p_in_body_m: &Vector3<f64>) -> Vector3<T> {
        self.origin_m + self.rotation * p_in_body_m.map(T::cst)
    }

    /// Ground velocity of the body's material point now at ground position `p_m`.
    pub fn velocity_at_mps(&self, p_m: &Vector3<T>) -> Vector3<T> {
        self.origin_velocity_mps + self.angular_velocity_rad_per_s.cross(&(p_m - self.origin_m))
    }
}

/// Force and torque on one body: the force, and the torque about the body origin, both in
/// ground.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Wrench<T: Scalar> {
    pub force_n: Vector3<T>,
    pub torque_nm: Vector3<T>,
}

/// Result of one evaluation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SmoothSphereContact<T: Scalar> {
    /// Indentation `δ` (m), positive when penetrating.
    pub indentation_m: T,
    /// Contact normal in ground (into the half-space solid).
    pub normal: Vector3<T>,
    /// Contact point `P` in ground (m).
    pub contact_point_m: Vector3<T>,
    /// Wrench on the sphere body (force `−F` at `P`).
    pub sphere: Wrench<T>,
    /// Wrench on the half-space body (force `F` at `P`).
    pub half_space: Wrench<T>,
}

/// OpenSim's `SmoothSphereHalfSpaceForce` for the given body motions.
pub fn smooth_sphere_half_space<T: Scalar>(
    params: &SmoothSphereParams,
    geometry: &SmoothSphereGeometry,
    sphere_body: &BodyMotion<T>,
    half_space_body: &BodyMotion<T>,
) -> SmoothSphereContact<T> {
    let centre_m = sphere_body.point_m(&geometry.sphere_location_in_body_m);
    let indentation_m = indentation(geometry, half_space_body, &centre_m);
    let x_h = geometry.half_space_rotation_in_body.column(0).into_owned();
    let normal = half_space_body.rotation * x_h.map(T::cst);
    let radius = T::cst(geometry.sphere_radius_m);
    let contact_point_m = centre_m + normal * radius - normal * (indentation_m * 0.5);
    let slip = sphere_body.velocity_at_mps(&contact_point_m) - half_space_body.velocity_at_mps(&contact_point_m);
    let force_n = contact_force(params, geometry.sphere_radius_m, indentation_m, &normal, &slip);
    SmoothSphereContact {
        indentation_m,
        normal,
        contact_point_m,
        sphere: wrench_at(sphere_body, &contact_point_m, -force_n),
        half_space: wrench_at(half_space_body, &contact_point_m, force_n),
    }
}

/// Indentation from the sphere centre in ground, computed in the half-space body's frame as
/// Simbody does (`δ = (R_Bᵀ(c − o_B) − o_H)·x_H + r`).
pub fn indentation<T: Scalar>(
    geometry: &SmoothSphereGeometry,
    half_space_body: &BodyMotion<T>,
    centre_m: &Vector3<T>,
) -> T {
    let in_body = half_space_body.rotation.transpose() * (centre_m - half_space_body.origin_m);
    let d = in_body - geometry.half_space_location_in_body_m.map(T::cst);
    let x_h = geometry.half_space_rotation_in_body.column(0).map(T::cst);
    d.dot(&x_h) + geometry.sphere_radius_m
}

/// The force `F` on the half-space body (N, ground) from indentation `δ`, the normal `n` and
/// the slip velocity `v = v_sphere(P) − v_half_space(P)` (m/s).
pub fn contact_force<T: Scalar>(
    params: &SmoothSphereParams,
    sphere_radius_m: f64,
    indentation_m: T,
    normal: &Vector3<T>,
    slip_mps: &Vector3<T>,
) -> Vector3<T> {
    let v_normal = slip_mps.dot(normal);
    let v_tangent = slip_mps - normal * v_normal;
    let f_hertz = hertz_force_n(params, sphere_radius_m, indentation_m);
    let f_normal = hunt_crossley_force_n(params, f_hertz, v_normal);
    let v_slip = (v_tangent.norm_squared() + params.constant_contact_force).sqrt();
    let f_friction = f_normal * friction_coefficient(params, v_slip);
    normal * f_normal + v_tangent * (f_friction / v_slip)
}

/// Smoothed Hertz force `f_h` (N).
pub fn hertz_force_n<T: Scalar>(params: &SmoothSphereParams, sphere_radius_m: f64, indentation_m: T) -> T {
    let k = 0.5 * params.stiffness_n_per_m2.powf(2.0 / 3.0);
    let gain = (4.0 / 3.0) * k * (sphere_radius_m * k).sqrt();
    let s = (indentation_m * indentation_m + params.constant_contact_force).sqrt();
    let f_pos = s.powf(T::cst(1.5)) * gain;
    f_pos * step(indentation_m * params.hertz_smoothing_per_m)
}

/// Smoothed Hunt–Crossley normal force magnitude `f` (N) from `f_h` and the normal slip speed.
/// With zero dissipation `2/(3c)` is `+∞` and the smoothing factor is 1, as in Simbody.
pub fn hunt_crossley_force_n<T: Scalar>(params: &SmoothSphereParams, f_hertz_n: T, v_normal_mps: T) -> T {
    let c = params.dissipation_s_per_m;
    let f_pos = f_hertz_n * (v_normal_mps * (1.5 * c) + 1.0);
    let offset = 2.0 / (3.0 * c);
    f_pos * step((v_normal_mps + offset) * params.hunt_crossley_smoothing_s_per_m)
}

/// Friction coefficient `f_f / f` at slip speed `v_s` (m/s), Simbody's Stribeck-like curve.
pub fn friction_coefficient<T: Scalar>(params: &SmoothSphereParams, v_slip_mps: T) -> T {
    let (us, ud) = (params.static_friction, params.dynamic_friction);
    let v_rel = v_slip_mps / params.transition_velocity_mps;
    // std::min(v_rel, 1): v_rel unless 1 < v_rel.
    let ramp = if 1.0 < v_rel.re() { T::one() } else { v_rel };
    let stribeck = (v_rel * v_rel + 1.0).recip() * (2.0 * (us - ud)) + ud;
    ramp * stribeck + v_slip_mps * params.viscous_friction_s_per_m
}

/// `½ + ½ tanh(x)`.
fn step<T: Scalar>(x: T) -> T {
    x.tanh() * 0.5 + 0.5
}

/// Wrench of `force_n` applied at ground point `p_m` on `body`, torque about the body origin.
fn wrench_at<T: Scalar>(body: &BodyMotion<T>, p_m: &Vector3<T>, force_n: Vector3<T>) -> Wrench<T> {
    Wrench {
        torque_nm: (p_m - body.origin_m).cross(&force_n),
        force_n,
    }
}

/// Rotation of body-fixed X-Y-Z Euler angles (OpenSim's `orientation` property):
/// `Rx(a) Ry(b) Rz(c)`.
pub fn rotation_from_orientation_rad(orientation_rad: &Vector3<f64>) -> Matrix3<f64> {
    gaitlab_body::spatial::euler_xyz(orientation_rad)
}
