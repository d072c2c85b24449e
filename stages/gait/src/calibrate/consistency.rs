//! The GRF-consistency path constraint (METHODS §4.3, Eq. 3.20):
//! `−ε ≤ GRF_u − GRF_CM(q, q̇, s) ≤ ε` per foot, on the force (N) and moment (N m, about the
//! hindfoot body origin, ground frame) components, enforced where the foot is in stance
//! (where plate data exist; elsewhere the output is 0).
//!
//! `GRF_CM` is the foot wrench of the spring-damper units (Eq. 3.5) from
//! `gaitlab_contact`, at the units' ground kinematics from `forward_kinematics_vel`, with the
//! group parameters either static NLP parameters (free in the current step; the stiffness
//! scaled by [`STIFFNESS_SCALE`](super::params::STIFFNESS_SCALE)) or constants (fixed in this
//! step, carried over from the previous one).

use std::sync::Arc;

use gaitlab_body::{forward_kinematics_vel, Model, Workspace};
use gaitlab_contact::layout::kinematics::{evaluate_foot, lift_points, FootBodies};
use gaitlab_contact::layout::FootLayout;
use gaitlab_contact::spring_damper::{FootModel, UnitParams};
use gaitlab_ocp::{PointInfo, Scalar};
use nalgebra::Vector3;

use super::params::ParamKind;
use crate::bridge::BodyEval;

/// Where a group's parameter comes from in one step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) enum Slot {
    /// Input `i` of the parameter block of `z` (NLP value; physical = value / kind scale).
    Free(usize),
    /// A constant physical value.
    Fixed(f64),
}

/// `z = [q (nq), q̇ (nq), GRF_u of the foot (6), free parameters (np)]` → 6 outputs.
pub(crate) struct Consistency {
    pub nq: usize,
    pub bodies: FootBodies,
    pub layout: Arc<FootLayout>,
    /// Body-frame unit positions (m) of this foot's side, scaled.
    pub points_m: Vec<Vector3<f64>>,
    pub foot_model: FootModel,
    /// Per group: K, c, µ slots (order of [`ParamKind::ALL`]).
    pub slots: Vec<[Slot; 3]>,
    /// Per group: the fixed resting length (m).
    pub resting_length_m: Vec<f64>,
    /// Stance flags on the fine grid `grid_s`.
    pub grid_s: Vec<f64>,
    pub stance: Vec<bool>,
    /// Constrain the moments too (6 outputs) or only the forces (3).
    pub with_moments: bool,
}

impl Consistency {
    fn in_stance(&self, pt: &PointInfo) -> bool {
        if pt.probe {
            return true;
        }
        let k = self.grid_s.partition_point(|t| *t < pt.time).min(self.grid_s.len() - 1);
        let k = if k > 0 && (pt.time - self.grid_s[k - 1]).abs() < (self.grid_s[k] - pt.time).abs() {
            k - 1
        } else {
            k
        };
        self.stance[k]
    }

    /// Per-group parameters at the inputs `pz` (the free-parameter block).
    fn group_params<T: Scalar>(&self, pz: &[T]) -> Vec<UnitParams<T>> {
        let val = |s: Slot, kind: ParamKind| -> T {
            match s {
                Slot::Free(i) => pz[i] * (1.0 / kind.nlp_scale()),
                Slot::Fixed(v) => T::cst(v),
            }
        };
        self.slots
            .iter()
            .zip(&self.resting_length_m)
            .map(|(s, &y0)| UnitParams {
                stiffness_n_per_m: val(s[0], ParamKind::Stiffness),
                damping_s_per_m: val(s[1], ParamKind::Damping),
                friction_coefficient: val(s[2], ParamKind::Friction),
                resting_length_m: T::cst(y0),
            })
            .collect()
    }
}

/// The contact model's foot wrench `[F (3), M about the hindfoot origin (3)]` at the
/// velocity kinematics in `ws` (f64 or duals).
pub(crate) fn foot_wrench<T: Scalar>(
    ws: &Workspace<T>,
    bodies: &FootBodies,
    layout: &FootLayout,
    points_m: &[Vector3<f64>],
    group_params: &[UnitParams<T>],
    foot_model: &FootModel,
) -> [T; 6] {
    let unit_params = layout.unit_params(group_params);
    let loads = evaluate_foot(ws, bodies, layout, &lift_points(points_m), &unit_params, foot_model);
    let w = loads.total_about_hindfoot();
    [
        w.force_n.x,
        w.force_n.y,
        w.force_n.z,
        w.moment_nm.x,
        w.moment_nm.y,
        w.moment_nm.z,
    ]
}

impl BodyEval for Consistency {
    fn n_out(&self) -> usize {
        if self.with_moments {
            6
        } else {
            3
        }
    }
    fn eval<T: Scalar>(&self, model: &Model, ws: &mut Workspace<T>, pt: &PointInfo, z: &[T], out: &mut [T]) {
        if !self.in_stance(pt) {
            return;
        }
        let n = self.nq;
        forward_kinematics_vel(model, ws, &z[..n], &z[n..2 * n]);
        let gp = self.group_params(&z[2 * n + 6..]);
        let w = foot_wrench(ws, &self.bodies, &self.layout, &self.points_m, &gp, &self.foot_model);
        for c in 0..out.len() {
            out[c] = z[2 * n + c] - w[c];
        }
    }
}
