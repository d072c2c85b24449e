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
    /// Per group: K, c, µ, y0 slots (order of [`ParamKind::EVERY`]).
    pub slots: Vec<[Slot; 4]>,
    /// Per sample of the fine grid `grid_s`: the factor on the output, 0 outside stance (no
    /// constraint), 1 in stance, `ε / (ε + L)` in stance under the load threshold `L` (the
    /// band widens to `ε + L`).
    pub grid_s: Vec<f64>,
    pub weight: Vec<f64>,
    /// Constrain the moments too (6 outputs) or only the forces (3).
    pub with_moments: bool,
}

impl Consistency {
    fn weight_at(&self, pt: &PointInfo) -> f64 {
        if pt.probe {
            return 1.0;
        }
        let k = self.grid_s.partition_point(|t| *t < pt.time).min(self.grid_s.len() - 1);
        let k = if k > 0 && (pt.time - self.grid_s[k - 1]).abs() < (self.grid_s[k] - pt.time).abs() {
            k - 1
        } else {
            k
        };
        self.weight[k]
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
            .map(|s| UnitParams {
                stiffness_n_per_m: val(s[0], ParamKind::Stiffness),
                damping_s_per_m: val(s[1], ParamKind::Damping),
                friction_coefficient: val(s[2], ParamKind::Friction),
                resting_length_m: val(s[3], ParamKind::RestingLength),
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
        let wt = self.weight_at(pt);
        if wt == 0.0 {
            return;
        }
        let n = self.nq;
        forward_kinematics_vel(model, ws, &z[..n], &z[n..2 * n]);
        let gp = self.group_params(&z[2 * n + 6..]);
        let w = foot_wrench(ws, &self.bodies, &self.layout, &self.points_m, &gp, &self.foot_model);
        for c in 0..out.len() {
            out[c] = (z[2 * n + c] - w[c]) * wt;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bridge::Bridged;
    use gaitlab_contact::layout::{FootScales, Side};
    use gaitlab_ocp::scalar::JacDual;

    /// The consistency function on the built-in model, right foot 3 mm deep, moving and
    /// sliding, every parameter (y0 included) free: dual Jacobian and bridged hyper-dual Hessian blocks vs
    /// central finite differences of f64 evaluations; zero outside stance.
    #[test]
    fn consistency_derivatives_match_finite_differences() {
        let (model, _) = gaitlab_opensim::load_model("builtin:fullbody?variant=hat").unwrap();
        let nq = model.ndof();
        let layout = FootLayout::builtin("foot16_6groups").unwrap();
        let bodies = FootBodies::find(&model, Side::Right).unwrap();
        let points_m = layout.unit_positions_m(Side::Right, &FootScales::default());
        let ng = layout.groups.len();
        let cons = Consistency {
            nq,
            bodies,
            layout: Arc::new(layout.clone()),
            points_m: points_m.clone(),
            foot_model: FootModel::default(),
            slots: (0..ng)
                .map(|g| {
                    [
                        Slot::Free(4 * g),
                        Slot::Free(4 * g + 1),
                        Slot::Free(4 * g + 2),
                        Slot::Free(4 * g + 3),
                    ]
                })
                .collect(),
            grid_s: vec![0.0, 0.5, 1.0],
            weight: vec![1.0, 1.0, 0.0],
            with_moments: true,
        };
        // pose: default, lowered so the lowest unit is 3 mm deep
        let mut q = model.default_q();
        let qd: Vec<f64> = (0..nq).map(|i| 0.05 * ((i % 5) as f64 - 2.0)).collect();
        let mut ws = Workspace::<f64>::new(&model);
        forward_kinematics_vel(&model, &mut ws, &q, &qd);
        let units =
            gaitlab_contact::layout::kinematics::unit_kinematics(&ws, &bodies, &layout, &lift_points(&points_m));
        let lowest = units.iter().map(|u| u.pos_m.y).fold(f64::INFINITY, f64::min);
        q[model.dof_index("pelvis_ty").unwrap()] -= lowest + 0.003;
        let mut z: Vec<f64> = q.iter().chain(&qd).copied().collect();
        z.extend([10.0, 500.0, -5.0, 2.0, 1.0, -3.0]);
        for g in 0..ng {
            // y0 from 0 to −1 mm (NLP value in cm): every unit stays loaded
            z.extend([
                2.0 + 0.3 * g as f64,
                1.0 + 0.2 * g as f64,
                0.6 + 0.05 * g as f64,
                -0.02 * g as f64,
            ]);
        }
        let n = z.len();
        let b = Bridged::new(cons, Arc::new(model.clone()));
        let pt = |time: f64| PointInfo {
            index: 0,
            node: Some(0),
            tau: time,
            time,
            probe: false,
        };
        let f = |z: &[f64]| b.value(&pt(0.4), z);
        let f0 = f(&z);
        assert!((f0[1] - 500.0).abs() > 10.0, "foot loaded: {f0:?}");
        assert!(b.value(&pt(1.0), &z).iter().all(|v| *v == 0.0), "swing: no constraint");
        let mut max_err: f64 = 0.0;
        for j in 0..n {
            let zd: Vec<JacDual> = z
                .iter()
                .enumerate()
                .map(|(i, &v)| {
                    if i == j {
                        JacDual::variable(v, 0)
                    } else {
                        JacDual::from_re(v)
                    }
                })
                .collect();
            let mut out = vec![JacDual::from_re(0.0); 6];
            b.call(&pt(0.4), &zd, &mut out);
            let h = 1e-7 * (1.0 + z[j].abs());
            let (mut zp, mut zm) = (z.clone(), z.clone());
            zp[j] += h;
            zm[j] -= h;
            let (fp, fm) = (f(&zp), f(&zm));
            for r in 0..6 {
                let fd = (fp[r] - fm[r]) / (2.0 * h);
                max_err = max_err.max((fd - out[r].eps[0]).abs() / (1.0 + fd.abs()));
            }
        }
        assert!(max_err < 1e-5, "Jacobian error {max_err}");
        // Hessian blocks: (q, q), (q, q̇), (q̇, K/c), (q, µ), (K, c), (K, y0), (q, y0)
        let p0 = 2 * nq + 6;
        let blocks = [
            (0usize, 0usize),
            (3, nq + 3),
            (nq + 1, p0),
            (4, p0 + 2),
            (p0, p0 + 1),
            (p0 + 4, p0 + 7),
            (4, p0 + 7),
        ];
        let max_err = crate::bridge::hessian_block_error(&z, &blocks, |zh, out| b.call(&pt(0.4), zh, out), f);
        assert!(max_err < 1e-3, "Hessian error {max_err}");
    }
}
