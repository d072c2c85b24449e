//! OpenSim conventions about a model that body's `Model` does not carry directly:
//! coordinate motion types as OpenSim assigns them (they decide degree conversion and the
//! `_moment`/`_force` suffix of ID columns) and the multibody-tree order of coordinates.

use gaitlab_body::{Function, JointType, Model};

/// OpenSim `Coordinate::MotionType`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum OsimMotion {
    Rotational,
    Translational,
    Coupled,
}

fn is_unit_linear(f: &Function) -> bool {
    matches!(f, Function::Linear { slope, .. } if *slope == 1.0 || *slope == -1.0)
}

/// Motion type of every model coordinate (model order), following `CustomJoint`'s rule: the
/// last transform axis on which the coordinate acts through a linear function of slope ±1
/// decides rotational (axes 1–3) or translational (axes 4–6); otherwise `Coupled`. Standard
/// joints: rotations are rotational, slider/planar translations translational.
pub fn motion_types(model: &Model) -> Vec<OsimMotion> {
    let mut out = vec![OsimMotion::Rotational; model.n_coordinates()];
    for c in 0..model.n_coordinates() {
        let coord = model.coordinate(c);
        let jd = model.joint_def(coord.joint);
        let name = &coord.def.name;
        let mut mt: Option<OsimMotion> = None;
        for (k, ax) in jd.axes.iter().enumerate() {
            if ax.coordinate.as_deref() != Some(name.as_str()) {
                continue;
            }
            let pure = jd.joint_type != JointType::Custom || is_unit_linear(&ax.function);
            if pure {
                mt = Some(if k < 3 {
                    OsimMotion::Rotational
                } else {
                    OsimMotion::Translational
                });
            } else if mt.is_none() {
                mt = Some(OsimMotion::Coupled);
            }
        }
        out[c] = mt.unwrap_or(OsimMotion::Rotational);
    }
    out
}

/// Model-coordinate indices in OpenSim's multibody-tree order: bodies by depth from ground
/// (breadth first), ties in joint order; coordinates of a joint in joint order.
pub fn tree_order(model: &Model) -> Vec<usize> {
    let nb = model.n_bodies();
    let mut depth = vec![0usize; nb];
    for b in 0..nb {
        depth[b] = match model.parent(b) {
            None => 1,
            Some(p) => depth[p] + 1,
        };
    }
    let mut bodies: Vec<usize> = (0..nb).collect();
    bodies.sort_by_key(|&b| (depth[b], b));
    let mut out = vec![];
    for b in bodies {
        for c in 0..model.n_coordinates() {
            if model.coordinate(c).joint == b {
                out.push(c);
            }
        }
    }
    out
}
