//! Centre of mass, linear/angular momentum and kinetic energy (after velocity kinematics).

use crate::model::Model;
use crate::scalar::Scalar;
use crate::spatial::{cmat_vec, cross, mat_cvec, mat_tr_vec, mat_vec};
use crate::workspace::Workspace;
use nalgebra::Vector3;

/// Ground position of body `b`'s COM.
pub fn body_com<T: Scalar>(model: &Model, ws: &Workspace<T>, b: usize) -> Vector3<T> {
    ws.pos[b] + mat_cvec(&ws.rot[b], &model.def.bodies[b].com)
}

/// Ground velocity of body `b`'s COM (needs velocity level).
pub fn body_com_velocity<T: Scalar>(model: &Model, ws: &Workspace<T>, b: usize) -> Vector3<T> {
    let r = mat_cvec(&ws.rot[b], &model.def.bodies[b].com);
    ws.vel[b] + cross(&ws.omega[b], &r)
}

/// Ground acceleration of body `b`'s COM (needs acceleration level).
pub fn body_com_acceleration<T: Scalar>(model: &Model, ws: &Workspace<T>, b: usize) -> Vector3<T> {
    let r = mat_cvec(&ws.rot[b], &model.def.bodies[b].com);
    let w = &ws.omega[b];
    ws.acc[b] + cross(&ws.alpha[b], &r) + cross(w, &cross(w, &r))
}

/// Whole-body COM.
pub fn com<T: Scalar>(model: &Model, ws: &Workspace<T>) -> Vector3<T> {
    let mut s = Vector3::zeros();
    for b in 0..model.n_bodies() {
        s += body_com(model, ws, b) * T::cst(model.def.bodies[b].mass);
    }
    s / T::cst(model.total_mass())
}

/// Whole-body COM velocity.
pub fn com_velocity<T: Scalar>(model: &Model, ws: &Workspace<T>) -> Vector3<T> {
    linear_momentum(model, ws) / T::cst(model.total_mass())
}

/// Linear momentum of body `b`.
pub fn body_linear_momentum<T: Scalar>(model: &Model, ws: &Workspace<T>, b: usize) -> Vector3<T> {
    body_com_velocity(model, ws, b) * T::cst(model.def.bodies[b].mass)
}

/// Angular momentum of body `b` about its own COM (ground frame).
pub fn body_angular_momentum<T: Scalar>(model: &Model, ws: &Workspace<T>, b: usize) -> Vector3<T> {
    let r = &ws.rot[b];
    mat_vec(r, &cmat_vec(&model.def.bodies[b].inertia, &mat_tr_vec(r, &ws.omega[b])))
}

/// Whole-body linear momentum.
pub fn linear_momentum<T: Scalar>(model: &Model, ws: &Workspace<T>) -> Vector3<T> {
    let mut p = Vector3::zeros();
    for b in 0..model.n_bodies() {
        p += body_linear_momentum(model, ws, b);
    }
    p
}

/// Whole-body angular momentum about a ground point.
pub fn angular_momentum_about<T: Scalar>(model: &Model, ws: &Workspace<T>, point: &Vector3<T>) -> Vector3<T> {
    let mut h = Vector3::zeros();
    for b in 0..model.n_bodies() {
        let c = body_com(model, ws, b);
        h += body_angular_momentum(model, ws, b) + (c - point).cross(&body_linear_momentum(model, ws, b));
    }
    h
}

/// Whole-body angular momentum about the whole-body COM.
pub fn angular_momentum<T: Scalar>(model: &Model, ws: &Workspace<T>) -> Vector3<T> {
    let c = com(model, ws);
    angular_momentum_about(model, ws, &c)
}

/// Kinetic energy.
pub fn kinetic_energy<T: Scalar>(model: &Model, ws: &Workspace<T>) -> T {
    let half = T::cst(0.5);
    let mut e = T::zero();
    for b in 0..model.n_bodies() {
        let v = body_com_velocity(model, ws, b);
        let m = T::cst(model.def.bodies[b].mass);
        let w = ws.omega[b];
        e += half * (m * v.dot(&v) + w.dot(&body_angular_momentum(model, ws, b)));
    }
    e
}
