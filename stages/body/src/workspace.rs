//! Preallocated scratch for all algorithms (the "data" half of the model/data split).

use crate::model::Model;
use crate::scalar::Scalar;
use crate::spatial::mat_cvec;
use nalgebra::{Matrix3, Vector3};

/// Evaluation scratch. Create once per model and scalar type, reuse for every call:
/// no algorithm allocates after [`Workspace::new`].
#[derive(Debug, Clone)]
pub struct Workspace<T: Scalar> {
    /// Model-coordinate values, speeds, accelerations (after coupler expansion).
    pub cq: Vec<T>,
    pub cqd: Vec<T>,
    pub cqdd: Vec<T>,
    /// d q_c / d q_gen for each model coordinate (1 for free, s f' for coupled, 0 locked).
    pub cdq: Vec<T>,
    /// Generalised index each coordinate maps its force onto.
    pub(crate) cgen: Vec<Option<usize>>,
    /// Body rotation (body to ground) and origin position in ground.
    pub rot: Vec<Matrix3<T>>,
    pub pos: Vec<Vector3<T>>,
    /// Body angular velocity, origin velocity, angular acceleration, origin acceleration (ground).
    pub omega: Vec<Vector3<T>>,
    pub vel: Vec<Vector3<T>>,
    pub alpha: Vec<Vector3<T>>,
    pub acc: Vec<Vector3<T>>,
    /// Joint frame M origin in ground, per body.
    pub(crate) m_pos: Vec<Vector3<T>>,
    /// Partial angular / linear (at M origin) velocity of each model coordinate (ground).
    pub(crate) part_w: Vec<Vector3<T>>,
    pub(crate) part_v: Vec<Vector3<T>>,
    /// Force/moment accumulators per body (moment about body origin).
    pub(crate) f: Vec<Vector3<T>>,
    pub(crate) n: Vec<Vector3<T>>,
    /// Generalised force per model coordinate.
    pub(crate) ctau: Vec<T>,
    /// Scratch generalised vectors.
    pub(crate) tmp_qd: Vec<T>,
    pub(crate) tmp_qdd: Vec<T>,
    pub(crate) tmp_tau: Vec<T>,
    /// Replicate Simbody's `FunctionBased` H-dot (see [`Workspace::set_simbody_hdot`]).
    pub simbody_hdot: bool,
    /// Kinematic level computed last: 0 none, 1 positions, 2 velocities, 3 accelerations.
    pub(crate) level: u8,
}

impl<T: Scalar> Workspace<T> {
    /// Allocate for `model`.
    pub fn new(model: &Model) -> Self {
        let nb = model.n_bodies();
        let nc = model.n_coordinates();
        let nq = model.ndof();
        let z3 = Vector3::zeros();
        Workspace {
            cq: vec![T::zero(); nc],
            cqd: vec![T::zero(); nc],
            cqdd: vec![T::zero(); nc],
            cdq: vec![T::zero(); nc],
            cgen: vec![None; nc],
            rot: vec![Matrix3::identity(); nb],
            pos: vec![z3; nb],
            omega: vec![z3; nb],
            vel: vec![z3; nb],
            alpha: vec![z3; nb],
            acc: vec![z3; nb],
            m_pos: vec![z3; nb],
            part_w: vec![z3; nc],
            part_v: vec![z3; nc],
            f: vec![z3; nb],
            n: vec![z3; nb],
            ctau: vec![T::zero(); nc],
            tmp_qd: vec![T::zero(); nq],
            tmp_qdd: vec![T::zero(); nq],
            tmp_tau: vec![T::zero(); nq],
            simbody_hdot: false,
            level: 0,
        }
    }

    /// Use Simbody's `MobilizedBody::FunctionBased::multiplyByHDotMatrix` for the
    /// velocity-dependent joint acceleration instead of the exact one.
    ///
    /// Simbody builds dW/dt of the rotation-axis matrix from the angular velocity of the first
    /// *mobility* (and of all but the third), which is exact only when coordinate k drives
    /// rotation k. For joints where one coordinate drives several rotations (Rajagopal's
    /// `walker_knee`) it adds `θ̇2 θ̇3 (w3 × w2)` to the relative angular acceleration.
    /// OpenSim's ID therefore differs from exact physics there; turn this on to reproduce
    /// OpenSim bit for bit. Default: off (exact).
    pub fn set_simbody_hdot(&mut self, on: bool) {
        self.simbody_hdot = on;
    }

    /// Generalised coordinate a model coordinate's force is projected onto (None: locked).
    pub fn coordinate_dof(&self, c: usize) -> Option<usize> {
        self.cgen[c]
    }

    /// Body origin in ground (after a kinematics call).
    pub fn body_position(&self, b: usize) -> Vector3<T> {
        self.pos[b]
    }
    /// Body orientation (body to ground).
    pub fn body_rotation(&self, b: usize) -> Matrix3<T> {
        self.rot[b]
    }
    /// Ground position of a point given in body `b`'s frame (None = ground).
    pub fn point_in_ground(&self, b: Option<usize>, p: &Vector3<f64>) -> Vector3<T> {
        match b {
            None => p.map(T::cst),
            Some(b) => self.pos[b] + mat_cvec(&self.rot[b], p),
        }
    }
}
