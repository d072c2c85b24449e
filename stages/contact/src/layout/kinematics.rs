//! Unit kinematics from `gaitlab_body`'s forward kinematics, and the whole-foot evaluation.
//!
//! The caller runs `gaitlab_body::forward_kinematics_vel` (positions and velocities) on its
//! [`Workspace`] first; these functions only read the bodies' poses and twists. Unit positions
//! are body-frame points of the scalar type, so calibrated positions (METHODS §3.4) can carry
//! derivatives too; fixed ones come from [`FootLayout::unit_positions_m`] lifted with
//! [`lift_points`].

use super::{FootLayout, LayoutError, Side};
use crate::spring_damper::{foot_loads, FootLoads, FootModel, Segment, UnitKinematics, UnitParams};
use gaitlab_body::{Model, Workspace};
use gaitlab_dual::Scalar;
use nalgebra::Vector3;

/// Body indices of one foot's hindfoot (`calcn_<side>`) and forefoot (`toes_<side>`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct FootBodies {
    pub hindfoot: usize,
    pub forefoot: usize,
}

impl FootBodies {
    /// Find `calcn_r`/`toes_r` (or `_l`) in `model`.
    pub fn find(model: &Model, side: Side) -> Result<Self, LayoutError> {
        let find = |stem: &str| {
            let name = format!("{stem}_{}", side.suffix());
            model
                .body_index(&name)
                .ok_or_else(|| LayoutError(format!("model {}: no foot body {name}", model.name())))
        };
        Ok(FootBodies {
            hindfoot: find("calcn")?,
            forefoot: find("toes")?,
        })
    }

    /// Body index of `segment`.
    pub fn of(&self, segment: Segment) -> usize {
        match segment {
            Segment::Hindfoot => self.hindfoot,
            Segment::Forefoot => self.forefoot,
        }
    }
}

/// Lift `f64` body-frame points to the scalar type.
pub fn lift_points<T: Scalar>(points_m: &[Vector3<f64>]) -> Vec<Vector3<T>> {
    points_m.iter().map(|p| p.map(T::cst)).collect()
}

/// Ground position (m) and velocity (m/s) of a point `p_m` fixed on body `b` (needs velocity
/// kinematics in `ws`).
fn point_state<T: Scalar>(ws: &Workspace<T>, b: usize, p_m: &Vector3<T>) -> (Vector3<T>, Vector3<T>) {
    let r = ws.rot[b] * p_m;
    (ws.pos[b] + r, ws.vel[b] + ws.omega[b].cross(&r))
}

/// Ground kinematics of every unit of `layout` at body-frame positions `points_m` (one per unit).
pub fn unit_kinematics<T: Scalar>(
    ws: &Workspace<T>,
    bodies: &FootBodies,
    layout: &FootLayout,
    points_m: &[Vector3<T>],
) -> Vec<UnitKinematics<T>> {
    assert_eq!(points_m.len(), layout.n_units(), "one position per unit");
    layout
        .units
        .iter()
        .zip(points_m)
        .map(|(u, p)| {
            let (pos_m, vel_m_per_s) = point_state(ws, bodies.of(u.segment), p);
            UnitKinematics {
                segment: u.segment,
                pos_m,
                vel_m_per_s,
            }
        })
        .collect()
}

/// The foot's loads (Eq. 3.5) at the current kinematics in `ws`: units at body-frame positions
/// `points_m` with per-unit `params`; moments about the hindfoot and forefoot body origins.
pub fn evaluate_foot<T: Scalar>(
    ws: &Workspace<T>,
    bodies: &FootBodies,
    layout: &FootLayout,
    points_m: &[Vector3<T>],
    params: &[UnitParams<T>],
    model: &FootModel,
) -> FootLoads<T> {
    let units = unit_kinematics(ws, bodies, layout, points_m);
    let (hind, fore) = (ws.pos[bodies.hindfoot], ws.pos[bodies.forefoot]);
    foot_loads(&units, params, &hind, &fore, model)
}
