//! Model variants of METHODS §2.3: `full`, `hat`, `crutches:forearm`, `crutches:hand`,
//! `orthoses`, combinable with `+` (e.g. `full+crutches:hand+orthoses`, `hat+orthoses`).
//! `hat` cannot be combined with crutches (no hands). Application order: full, hat,
//! orthoses, crutches.

use crate::error::{BodyError, Result};
use crate::kinematics::forward_kinematics;
use crate::model::*;
use crate::spatial::parallel_axis;
use crate::workspace::Workspace;
use nalgebra::{Matrix3, Vector3};

/// Where crutches are welded.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CrutchAttach {
    /// Welded to the ulna; pro_sup, wrist_flex, wrist_dev removed (locked at default) — 31 DOF.
    Forearm,
    /// Welded to the hand — DOF unchanged.
    Hand,
}

/// Crutch parameters (per crutch; the left one is the mirror image of the right one).
#[derive(Debug, Clone, PartialEq)]
pub struct CrutchSpec {
    pub attach: CrutchAttach,
    /// Mass (kg). Default 0.6 kg (METHODS Fig. B.1 values missing).
    pub mass: f64,
    /// Total length tip-to-top (m). Default 1.0 m.
    pub height: f64,
    /// Tip contact sphere radius (m). Default 0.02 m.
    pub tip_radius: f64,
    /// Weld pose of the crutch frame (origin at the tip, y along the crutch towards the top)
    /// in the right hand (or ulna) frame: translation (m) and X-Y-Z body-fixed Euler (rad).
    /// `None`: vertical crutch with its handle (0.8 h from the tip) at the hand/forearm.
    pub pose: Option<([f64; 3], [f64; 3])>,
}

impl CrutchSpec {
    /// Defaults for an attachment.
    pub fn new(attach: CrutchAttach) -> Self {
        CrutchSpec {
            attach,
            mass: 0.6,
            height: 1.0,
            tip_radius: 0.02,
            pose: None,
        }
    }
}

/// Rigid orthosis segment (right side, body frame of the limb segment it is welded to).
#[derive(Debug, Clone, PartialEq)]
pub struct OrthosisSegment {
    pub mass: f64,
    pub com: [f64; 3],
    /// Ixx Iyy Izz Ixy Ixz Iyz about the COM.
    pub inertia: [f64; 6],
}

/// KAFO parameters (right side; the left mirrors it with Ixz, Iyz sign-flipped).
#[derive(Debug, Clone, PartialEq)]
pub struct OrthosisSpec {
    pub thigh: OrthosisSegment,
    pub shank_foot: OrthosisSegment,
}

impl Default for OrthosisSpec {
    /// Placeholder values (METHODS Fig. B.2 is missing): 1.1 kg thigh and 1.5 kg shank-foot
    /// segments, lateral uprights 6 cm from the bone axis.
    fn default() -> Self {
        OrthosisSpec {
            thigh: OrthosisSegment {
                mass: 1.1,
                com: [0.0, -0.2, 0.06],
                inertia: [0.016, 0.001, 0.016, 0.0, 0.0, 0.0],
            },
            shank_foot: OrthosisSegment {
                mass: 1.5,
                com: [0.02, -0.3, 0.04],
                inertia: [0.025, 0.002, 0.025, 0.0, 0.0, 0.0],
            },
        }
    }
}

/// A combination of variants.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct VariantSpec {
    /// Unlock all coordinates and drop bodies moved only by coupled coordinates (patella).
    pub full: bool,
    /// Remove the arms and merge their mass/inertia into the torso (neutral pose).
    pub hat: bool,
    pub crutches: Option<CrutchSpec>,
    pub orthoses: Option<OrthosisSpec>,
}

impl VariantSpec {
    /// Parse `hat`, `full`, `crutches:forearm`, `crutches:hand`, `orthoses`, joined by `+`
    /// (also `,`). Empty string = no change.
    pub fn parse(s: &str) -> Result<VariantSpec> {
        let mut v = VariantSpec::default();
        for tok in s.split(['+', ',']).map(str::trim).filter(|t| !t.is_empty()) {
            match tok {
                "full" => v.full = true,
                "hat" => v.hat = true,
                "crutches:forearm" => v.crutches = Some(CrutchSpec::new(CrutchAttach::Forearm)),
                "crutches:hand" | "crutches" => v.crutches = Some(CrutchSpec::new(CrutchAttach::Hand)),
                "orthoses" => v.orthoses = Some(OrthosisSpec::default()),
                t => {
                    return Err(BodyError::Variant(format!(
                    "unknown variant '{t}' (use hat, full, crutches:forearm, crutches:hand, orthoses, joined by '+')"
                )))
                }
            }
        }
        if v.hat && v.crutches.is_some() {
            return Err(BodyError::Variant(
                "hat has no arms: cannot be combined with crutches".into(),
            ));
        }
        Ok(v)
    }
}

fn remove_bodies(d: &mut ModelDef, gone: &[String]) {
    d.bodies.retain(|b| !gone.contains(&b.name));
    let dead_coords: Vec<String> = d
        .joints
        .iter()
        .filter(|j| gone.contains(&j.child))
        .flat_map(|j| j.coordinates.iter().map(|c| c.name.clone()))
        .collect();
    d.joints.retain(|j| !gone.contains(&j.child));
    d.couplers
        .retain(|c| !dead_coords.contains(&c.dependent) && !dead_coords.contains(&c.independent));
    d.markers.retain(|m| !gone.contains(&m.body));
    d.contacts.retain(|c| !gone.contains(&c.body));
}

fn subtree(d: &ModelDef, root: &str) -> Vec<String> {
    let mut out = vec![root.to_string()];
    let mut k = 0;
    while k < out.len() {
        let p = out[k].clone();
        for j in &d.joints {
            if j.parent == p {
                out.push(j.child.clone());
            }
        }
        k += 1;
    }
    out
}

fn set_lock(d: &mut ModelDef, pred: impl Fn(&str) -> bool) {
    for j in &mut d.joints {
        for c in &mut j.coordinates {
            if pred(&c.name) {
                c.locked = true;
                c.default_value = 0.0;
            }
        }
    }
}

impl Model {
    /// Build a variant (see [`VariantSpec`]).
    pub fn variant(&self, spec: &VariantSpec) -> Result<Model> {
        let mut d = self.def.clone();
        if spec.full {
            for j in &mut d.joints {
                for c in &mut j.coordinates {
                    c.locked = false;
                }
            }
            // bodies moved only by dependent coordinates, with no children (patella)
            let deps: Vec<&str> = d.couplers.iter().map(|c| c.dependent.as_str()).collect();
            let gone: Vec<String> = d
                .joints
                .iter()
                .filter(|j| !j.coordinates.is_empty() && j.coordinates.iter().all(|c| deps.contains(&c.name.as_str())))
                .filter(|j| !d.joints.iter().any(|k| k.parent == j.child))
                .map(|j| j.child.clone())
                .collect();
            remove_bodies(&mut d, &gone);
            d.notes
                .push(format!("variant full: all coordinates unlocked; removed {gone:?}"));
        }
        if spec.hat {
            let m = Model::new(d.clone())?;
            let torso = m
                .body_index("torso")
                .ok_or_else(|| BodyError::Variant("hat: model has no 'torso' body".into()))?;
            let mut ws = Workspace::<f64>::new(&m);
            forward_kinematics(&m, &mut ws, &m.default_q());
            let (rt, ot) = (ws.rot[torso], ws.pos[torso]);
            let mut gone = vec![];
            for j in d.joints.iter().filter(|j| j.parent == "torso") {
                gone.extend(subtree(&d, &j.child));
            }
            if gone.is_empty() {
                return Err(BodyError::Variant("hat: torso has no arms".into()));
            }
            // combine mass properties in the torso frame
            let tb = m.body(torso).clone();
            let mut items = vec![(tb.mass, tb.com, tb.inertia)];
            for g in &gone {
                let b = m.body_index(g).unwrap();
                let bd = m.body(b);
                let c = rt.transpose() * (ws.pos[b] + ws.rot[b] * bd.com - ot);
                let r = rt.transpose() * ws.rot[b];
                items.push((bd.mass, c, r * bd.inertia * r.transpose()));
            }
            let mt: f64 = items.iter().map(|i| i.0).sum();
            let ct = items.iter().fold(Vector3::zeros(), |a, i| a + i.1 * i.0) / mt;
            let it = items
                .iter()
                .fold(Matrix3::zeros(), |a, i| a + parallel_axis(&i.2, i.0, &(i.1 - ct)));
            let tdef = d.bodies.iter_mut().find(|b| b.name == "torso").unwrap();
            tdef.mass = mt;
            tdef.com = ct;
            tdef.inertia = it;
            remove_bodies(&mut d, &gone);
            d.notes.push(format!(
                "variant hat: merged {gone:?} into torso (default pose, parallel-axis theorem)"
            ));
        }
        if let Some(o) = &spec.orthoses {
            for side in ["r", "l"] {
                for (seg, parent) in [
                    (&o.thigh, format!("femur_{side}")),
                    (&o.shank_foot, format!("tibia_{side}")),
                ] {
                    if !d.bodies.iter().any(|b| b.name == parent) {
                        return Err(BodyError::Variant(format!("orthoses: no body '{parent}'")));
                    }
                    let mut i6 = seg.inertia;
                    let mut com = seg.com;
                    if side == "l" {
                        com[2] = -com[2];
                        i6[4] = -i6[4];
                        i6[5] = -i6[5];
                    }
                    let name = format!(
                        "orthosis_{}_{side}",
                        if parent.starts_with("femur") {
                            "thigh"
                        } else {
                            "shank_foot"
                        }
                    );
                    d.bodies.push(BodyDef {
                        name: name.clone(),
                        mass: seg.mass,
                        com: Vector3::from(com),
                        inertia: crate::spatial::inertia_from6(&i6),
                    });
                    d.joints.push(JointDef::weld(
                        &format!("{name}_weld"),
                        &parent,
                        &name,
                        OffsetFrame::identity(&format!("{parent}_{name}_offset")),
                        OffsetFrame::identity(&format!("{name}_offset")),
                    ));
                }
            }
            set_lock(&mut d, |n| {
                ["ankle_angle_", "subtalar_angle_", "mtp_angle_"]
                    .iter()
                    .any(|p| n.starts_with(p))
            });
            d.notes
                .push("variant orthoses: 4 welded KAFO segments; ankle, subtalar, MTP locked at 0".into());
        }
        if let Some(c) = &spec.crutches {
            let host = match c.attach {
                CrutchAttach::Hand => "hand",
                CrutchAttach::Forearm => "ulna",
            };
            if c.attach == CrutchAttach::Forearm {
                set_lock(&mut d, |n| {
                    ["pro_sup_", "wrist_flex_", "wrist_dev_"]
                        .iter()
                        .any(|p| n.starts_with(p))
                });
                // keep the default value of the locked coordinates at 0 (neutral)
            }
            for side in ["r", "l"] {
                let parent = format!("{host}_{side}");
                if !d.bodies.iter().any(|b| b.name == parent) {
                    return Err(BodyError::Variant(format!("crutches: no body '{parent}'")));
                }
                let h = c.height;
                let (mut t, mut e) = c.pose.unwrap_or_else(|| {
                    let handle = match c.attach {
                        CrutchAttach::Hand => [0.0, -0.06, 0.0],
                        CrutchAttach::Forearm => [0.0, -0.30, 0.0],
                    };
                    ([handle[0], handle[1] - 0.8 * h, handle[2]], [0.0, 0.0, 0.0])
                });
                if side == "l" {
                    // mirror across the sagittal plane: t -> (x, y, -z); Euler XYZ (a,b,c) -> (-a,-b,c)
                    t[2] = -t[2];
                    e = [-e[0], -e[1], e[2]];
                }
                let name = format!("crutch_{side}");
                let i_t = c.mass * h * h / 12.0;
                d.bodies.push(BodyDef {
                    name: name.clone(),
                    mass: c.mass,
                    com: Vector3::new(0.0, h / 2.0, 0.0),
                    inertia: Matrix3::from_diagonal(&Vector3::new(i_t, 0.0, i_t)),
                });
                // weld: crutch frame pose in the host frame = X_PF with child frame identity
                d.joints.push(JointDef::weld(
                    &format!("{name}_weld"),
                    &parent,
                    &name,
                    OffsetFrame {
                        name: format!("{parent}_crutch_offset"),
                        translation: Vector3::from(t),
                        orientation: Vector3::from(e),
                    },
                    OffsetFrame::identity(&format!("{name}_offset")),
                ));
                d.contacts.push(ContactDef {
                    name: format!("{name}_tip"),
                    body: name.clone(),
                    location: Vector3::zeros(),
                    orientation: Vector3::zeros(),
                    shape: ContactShape::Point { radius: c.tip_radius },
                });
                d.markers.push(MarkerDef {
                    name: format!("{}CRUTCH_TIP", side.to_uppercase()),
                    body: name.clone(),
                    offset: Vector3::zeros(),
                    fixed: true,
                });
            }
            d.notes.push(format!(
                "variant crutches:{:?}: m={} kg, h={} m, tip radius {} m",
                c.attach, c.mass, c.height, c.tip_radius
            ));
        }
        Model::new(d)
    }
}
