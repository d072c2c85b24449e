//! Model description (immutable once built). All evaluation scratch lives in
//! [`crate::Workspace`] (model/data split as in Pinocchio).
//!
//! A model is a tree of rigid bodies. Body `i` is attached to its parent (another body or
//! ground) by joint `i`. Every joint is an OpenSim-style spatial transform: three rotations about
//! axes `a1, a2, a3` applied in sequence (body-fixed: `R_FM = R(a1,f1) R(a2,f2) R(a3,f3)`),
//! then a translation `p_FM = f4 b1 + f5 b2 + f6 b3` expressed in the parent offset frame `F`,
//! each `f_k` a [`Function`] of at most one coordinate. Pin, weld, universal, ball, free,
//! planar and slider joints are special cases. This is exactly Simbody's
//! `MobilizedBody::FunctionBased` used by OpenSim's `CustomJoint`.
//!
//! Generalised coordinates are the coordinates that are neither locked nor dependent (coupled);
//! locked ones stay at their default value, coupled ones follow `q_d = s f(q_i)`.

use crate::error::{BodyError, Result};
use crate::function::Function;
use crate::spatial::euler_xyz;
use nalgebra::{Matrix3, Vector3};
use std::collections::HashMap;

/// Name used for the ground frame.
pub const GROUND: &str = "ground";

/// A rigid body: mass, centre of mass (body frame) and inertia about the COM (body frame).
#[derive(Debug, Clone, PartialEq)]
pub struct BodyDef {
    pub name: String,
    pub mass: f64,
    pub com: Vector3<f64>,
    pub inertia: Matrix3<f64>,
}

/// A frame fixed on a body (OpenSim `PhysicalOffsetFrame`): translation and body-fixed X-Y-Z
/// Euler orientation relative to the body frame.
#[derive(Debug, Clone, PartialEq)]
pub struct OffsetFrame {
    pub name: String,
    pub translation: Vector3<f64>,
    pub orientation: Vector3<f64>,
}

impl OffsetFrame {
    /// Identity offset.
    pub fn identity(name: &str) -> Self {
        OffsetFrame {
            name: name.into(),
            translation: Vector3::zeros(),
            orientation: Vector3::zeros(),
        }
    }
    /// Offset with translation only.
    pub fn at(name: &str, t: [f64; 3]) -> Self {
        OffsetFrame {
            name: name.into(),
            translation: Vector3::from(t),
            orientation: Vector3::zeros(),
        }
    }
}

/// Joint flavour (kept for writing `.osim` back in the original form).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum JointType {
    Custom,
    Pin,
    Weld,
    Ball,
    Universal,
    Free,
    Planar,
    Slider,
}

impl JointType {
    /// OpenSim XML element name.
    pub fn osim_name(&self) -> &'static str {
        match self {
            JointType::Custom => "CustomJoint",
            JointType::Pin => "PinJoint",
            JointType::Weld => "WeldJoint",
            JointType::Ball => "BallJoint",
            JointType::Universal => "UniversalJoint",
            JointType::Free => "FreeJoint",
            JointType::Planar => "PlanarJoint",
            JointType::Slider => "SliderJoint",
        }
    }
}

/// One of the six transform axes of a joint.
#[derive(Debug, Clone, PartialEq)]
pub struct AxisDef {
    /// Unit axis in the parent offset frame F (rotation axes: in the successively rotated frame).
    pub axis: Vector3<f64>,
    pub function: Function,
    /// Name of the coordinate the function takes (None: constant axis).
    pub coordinate: Option<String>,
}

impl AxisDef {
    /// Constant (unused) axis.
    pub fn fixed(axis: [f64; 3], value: f64) -> Self {
        AxisDef {
            axis: Vector3::from(axis),
            function: Function::Constant(value),
            coordinate: None,
        }
    }
    /// Axis driven by the identity function of `coord`.
    pub fn coord(axis: [f64; 3], coord: &str) -> Self {
        AxisDef {
            axis: Vector3::from(axis),
            function: Function::identity(),
            coordinate: Some(coord.into()),
        }
    }
}

/// Kind of motion a coordinate produces.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MotionType {
    Rotational,
    Translational,
    /// Drives a mixture (OpenSim `Coupled`).
    Coupled,
}

/// A joint coordinate.
#[derive(Debug, Clone, PartialEq)]
pub struct CoordinateDef {
    pub name: String,
    pub motion: MotionType,
    /// [min, max] in rad or m.
    pub range: [f64; 2],
    pub default_value: f64,
    pub default_speed: f64,
    /// Locked coordinates are removed from the generalised coordinates (held at default).
    pub locked: bool,
    pub clamped: bool,
}

impl CoordinateDef {
    /// Rotational coordinate with range in radians, default 0, free.
    pub fn rot(name: &str, lo: f64, hi: f64) -> Self {
        CoordinateDef {
            name: name.into(),
            motion: MotionType::Rotational,
            range: [lo, hi],
            default_value: 0.0,
            default_speed: 0.0,
            locked: false,
            clamped: true,
        }
    }
    /// Translational coordinate.
    pub fn trans(name: &str, lo: f64, hi: f64) -> Self {
        CoordinateDef {
            motion: MotionType::Translational,
            clamped: false,
            ..Self::rot(name, lo, hi)
        }
    }
}

/// A joint between a parent (body name or `ground`) and a child body.
#[derive(Debug, Clone, PartialEq)]
pub struct JointDef {
    pub name: String,
    pub joint_type: JointType,
    pub parent: String,
    pub child: String,
    /// Joint frame F on the parent.
    pub parent_frame: OffsetFrame,
    /// Joint frame M on the child.
    pub child_frame: OffsetFrame,
    /// rotation1..3, translation1..3.
    pub axes: [AxisDef; 6],
    /// Coordinates owned by the joint, in OpenSim order.
    pub coordinates: Vec<CoordinateDef>,
}

impl JointDef {
    /// Standard OpenSim translation axes (x, y, z) set to constants 0.
    fn zero_trans() -> [AxisDef; 3] {
        [
            AxisDef::fixed([1., 0., 0.], 0.),
            AxisDef::fixed([0., 1., 0.], 0.),
            AxisDef::fixed([0., 0., 1.], 0.),
        ]
    }

    /// Weld joint.
    pub fn weld(name: &str, parent: &str, child: &str, pf: OffsetFrame, cf: OffsetFrame) -> Self {
        let t = Self::zero_trans();
        let [t1, t2, t3] = t;
        JointDef {
            name: name.into(),
            joint_type: JointType::Weld,
            parent: parent.into(),
            child: child.into(),
            parent_frame: pf,
            child_frame: cf,
            axes: [
                AxisDef::fixed([1., 0., 0.], 0.),
                AxisDef::fixed([0., 1., 0.], 0.),
                AxisDef::fixed([0., 0., 1.], 0.),
                t1,
                t2,
                t3,
            ],
            coordinates: vec![],
        }
    }

    /// Pin joint about the common z axis of the joint frames.
    pub fn pin(name: &str, parent: &str, child: &str, pf: OffsetFrame, cf: OffsetFrame, c: CoordinateDef) -> Self {
        let mut j = Self::weld(name, parent, child, pf, cf);
        j.joint_type = JointType::Pin;
        j.axes[0] = AxisDef::coord([0., 0., 1.], &c.name);
        j.axes[1] = AxisDef::fixed([1., 0., 0.], 0.);
        j.axes[2] = AxisDef::fixed([0., 1., 0.], 0.);
        j.coordinates = vec![c];
        j
    }

    /// Custom joint with rotation axes driven by `rot` coordinates (identity functions), in
    /// order, and translations by `trans` (None = fixed 0).
    pub fn custom(
        name: &str,
        parent: &str,
        child: &str,
        pf: OffsetFrame,
        cf: OffsetFrame,
        rot: [([f64; 3], Option<CoordinateDef>); 3],
        trans: [([f64; 3], Option<CoordinateDef>); 3],
    ) -> Self {
        let mut coords = vec![];
        let mk = |(ax, c): &([f64; 3], Option<CoordinateDef>), coords: &mut Vec<CoordinateDef>| match c {
            Some(c) => {
                coords.push(c.clone());
                AxisDef::coord(*ax, &c.name)
            }
            None => AxisDef::fixed(*ax, 0.0),
        };
        let a0 = mk(&rot[0], &mut coords);
        let a1 = mk(&rot[1], &mut coords);
        let a2 = mk(&rot[2], &mut coords);
        let a3 = mk(&trans[0], &mut coords);
        let a4 = mk(&trans[1], &mut coords);
        let a5 = mk(&trans[2], &mut coords);
        JointDef {
            name: name.into(),
            joint_type: JointType::Custom,
            parent: parent.into(),
            child: child.into(),
            parent_frame: pf,
            child_frame: cf,
            axes: [a0, a1, a2, a3, a4, a5],
            coordinates: coords,
        }
    }
}

/// Dependent coordinate `q_dep = scale * f(q_ind)` (OpenSim `CoordinateCouplerConstraint`).
#[derive(Debug, Clone, PartialEq)]
pub struct CouplerDef {
    pub name: String,
    pub dependent: String,
    pub independent: String,
    pub function: Function,
    pub scale: f64,
}

/// A marker fixed on a body (or ground).
#[derive(Debug, Clone, PartialEq)]
pub struct MarkerDef {
    pub name: String,
    pub body: String,
    pub offset: Vector3<f64>,
    /// OpenSim `fixed` flag (not moved during marker placement).
    pub fixed: bool,
}

/// Contact geometry slot (kept for the contact stage; not used by the dynamics here).
#[derive(Debug, Clone, PartialEq)]
pub enum ContactShape {
    Sphere {
        radius: f64,
    },
    HalfSpace,
    /// A crutch tip: contact point with a sphere radius.
    Point {
        radius: f64,
    },
}

/// Contact geometry attached to a body.
#[derive(Debug, Clone, PartialEq)]
pub struct ContactDef {
    pub name: String,
    pub body: String,
    pub location: Vector3<f64>,
    pub orientation: Vector3<f64>,
    pub shape: ContactShape,
}

/// Complete, serialisable model description.
#[derive(Debug, Clone, PartialEq)]
pub struct ModelDef {
    pub name: String,
    pub gravity: Vector3<f64>,
    pub bodies: Vec<BodyDef>,
    pub joints: Vec<JointDef>,
    pub couplers: Vec<CouplerDef>,
    pub markers: Vec<MarkerDef>,
    pub contacts: Vec<ContactDef>,
    /// Free-form provenance notes (source file, variant history).
    pub notes: Vec<String>,
}

impl ModelDef {
    /// Empty description with standard gravity (OpenSim's 9.80665 along -y).
    pub fn new(name: &str) -> Self {
        ModelDef {
            name: name.into(),
            gravity: Vector3::new(0.0, -9.80665, 0.0),
            bodies: vec![],
            joints: vec![],
            couplers: vec![],
            markers: vec![],
            contacts: vec![],
            notes: vec![],
        }
    }
}

/// How a coordinate gets its value.
#[derive(Debug, Clone, PartialEq)]
pub enum CoordKind {
    /// Generalised coordinate number `usize`.
    Free(usize),
    /// Held at this value.
    Locked(f64),
    /// `q = scale * f(q[independent])` (independent: model coordinate index).
    Coupled {
        independent: usize,
        function: Function,
        scale: f64,
    },
}

/// Resolved coordinate.
#[derive(Debug, Clone, PartialEq)]
pub struct Coordinate {
    pub def: CoordinateDef,
    pub joint: usize,
    pub kind: CoordKind,
}

/// Resolved joint axis: axis vector, function and the coordinate it reads (model index).
#[derive(Debug, Clone, PartialEq)]
pub struct Axis {
    pub axis: Vector3<f64>,
    pub function: Function,
    pub coord: Option<usize>,
    /// Local slot of that coordinate in the joint's coordinate list.
    pub local: Option<usize>,
}

/// Resolved joint (joint `i` moves body `i`).
#[derive(Debug, Clone, PartialEq)]
pub struct Joint {
    pub parent: Option<usize>,
    pub r_pf: Matrix3<f64>,
    pub p_pf: Vector3<f64>,
    pub r_bm: Matrix3<f64>,
    pub p_bm: Vector3<f64>,
    pub axes: [Axis; 6],
    /// Model coordinate indices of the joint's coordinates.
    pub coords: Vec<usize>,
}

/// Resolved marker.
#[derive(Debug, Clone, PartialEq)]
pub struct Marker {
    pub name: String,
    /// None = ground.
    pub body: Option<usize>,
    pub offset: Vector3<f64>,
}

/// Immutable model. Build with [`Model::new`] from a [`ModelDef`].
#[derive(Debug, Clone)]
pub struct Model {
    pub(crate) def: ModelDef,
    pub(crate) joints: Vec<Joint>,
    pub(crate) coords: Vec<Coordinate>,
    pub(crate) gen: Vec<usize>,
    pub(crate) markers: Vec<Marker>,
    pub(crate) body_index: HashMap<String, usize>,
    pub(crate) coord_index: HashMap<String, usize>,
    pub(crate) marker_index: HashMap<String, usize>,
    /// Index of the joint whose 6 coordinates are the floating base (pelvis), if any.
    pub(crate) root_free: Option<usize>,
}

impl Model {
    /// The same model with every spline function (joint axes, couplers) replaced by its C³
    /// smoothing ([`crate::SimmSpline::smoothed`]) for gradient-based optimal control: the
    /// cubic splines make inverse dynamics' gradient jump at the knots.
    pub fn with_smooth_splines(&self) -> Result<Model> {
        let mut def = self.def.clone();
        for j in &mut def.joints {
            for a in &mut j.axes {
                a.function = a.function.smoothed();
            }
        }
        for c in &mut def.couplers {
            c.function = c.function.smoothed();
        }
        Model::new(def)
    }

    /// Validate and resolve a description. Bodies and joints are put in topological order
    /// (parent before child, stable with respect to the given order) and joint `i` moves
    /// body `i`; model coordinates follow joint order.
    pub fn new(mut def: ModelDef) -> Result<Model> {
        // --- unique names
        let mut seen = HashMap::new();
        for (i, b) in def.bodies.iter().enumerate() {
            if b.name == GROUND || seen.insert(b.name.clone(), i).is_some() {
                return Err(BodyError::Model(format!(
                    "duplicate or reserved body name '{}'",
                    b.name
                )));
            }
            if !(b.mass >= 0.0) {
                return Err(BodyError::Model(format!("body '{}' has negative mass", b.name)));
            }
        }
        // --- one joint per body
        let mut joint_of: HashMap<&str, usize> = HashMap::new();
        for (j, jd) in def.joints.iter().enumerate() {
            if !seen.contains_key(&jd.child) {
                return Err(BodyError::Model(format!(
                    "joint '{}': unknown child body '{}'",
                    jd.name, jd.child
                )));
            }
            if jd.parent != GROUND && !seen.contains_key(&jd.parent) {
                return Err(BodyError::Model(format!(
                    "joint '{}': unknown parent body '{}'",
                    jd.name, jd.parent
                )));
            }
            if joint_of.insert(jd.child.as_str(), j).is_some() {
                return Err(BodyError::Model(format!(
                    "body '{}' is the child of more than one joint (closed loops are not supported)",
                    jd.child
                )));
            }
        }
        for b in &def.bodies {
            if !joint_of.contains_key(b.name.as_str()) {
                return Err(BodyError::Model(format!("body '{}' has no joint to a parent", b.name)));
            }
        }
        // --- topological order of joints
        let mut placed: HashMap<String, usize> = HashMap::new();
        let mut order: Vec<usize> = Vec::with_capacity(def.joints.len());
        let mut done = vec![false; def.joints.len()];
        while order.len() < def.joints.len() {
            let mut progressed = false;
            for (j, jd) in def.joints.iter().enumerate() {
                if !done[j] && (jd.parent == GROUND || placed.contains_key(&jd.parent)) {
                    done[j] = true;
                    placed.insert(jd.child.clone(), order.len());
                    order.push(j);
                    progressed = true;
                }
            }
            if !progressed {
                return Err(BodyError::Model(
                    "joint graph has a cycle or is disconnected from ground".into(),
                ));
            }
        }
        let joints_sorted: Vec<JointDef> = order.iter().map(|&j| def.joints[j].clone()).collect();
        let bodies_sorted: Vec<BodyDef> = joints_sorted
            .iter()
            .map(|jd| def.bodies[seen[&jd.child]].clone())
            .collect();
        def.joints = joints_sorted;
        def.bodies = bodies_sorted;
        let body_index: HashMap<String, usize> = def
            .bodies
            .iter()
            .enumerate()
            .map(|(i, b)| (b.name.clone(), i))
            .collect();

        // --- coordinates
        let mut coords: Vec<Coordinate> = vec![];
        let mut coord_index: HashMap<String, usize> = HashMap::new();
        for (j, jd) in def.joints.iter().enumerate() {
            for c in &jd.coordinates {
                if coord_index.insert(c.name.clone(), coords.len()).is_some() {
                    return Err(BodyError::Model(format!("duplicate coordinate '{}'", c.name)));
                }
                coords.push(Coordinate {
                    def: c.clone(),
                    joint: j,
                    kind: CoordKind::Locked(c.default_value),
                });
            }
        }
        // couplers
        let mut coupled: HashMap<usize, (usize, Function, f64)> = HashMap::new();
        for cp in &def.couplers {
            let d = *coord_index.get(&cp.dependent).ok_or_else(|| {
                BodyError::Model(format!("coupler '{}': unknown dependent '{}'", cp.name, cp.dependent))
            })?;
            let i = *coord_index.get(&cp.independent).ok_or_else(|| {
                BodyError::Model(format!(
                    "coupler '{}': unknown independent '{}'",
                    cp.name, cp.independent
                ))
            })?;
            if d == i || coupled.insert(d, (i, cp.function.clone(), cp.scale)).is_some() {
                return Err(BodyError::Model(format!(
                    "coupler '{}': bad or repeated dependent",
                    cp.name
                )));
            }
        }
        for (d, (i, _, _)) in &coupled {
            if coupled.contains_key(i) {
                return Err(BodyError::Model(format!(
                    "coordinate '{}' is coupled to a coupled coordinate (chains unsupported)",
                    coords[*d].def.name
                )));
            }
        }
        let mut gen = vec![];
        for ci in 0..coords.len() {
            if let Some((i, f, s)) = coupled.get(&ci) {
                coords[ci].kind = CoordKind::Coupled {
                    independent: *i,
                    function: f.clone(),
                    scale: *s,
                };
            } else if coords[ci].def.locked {
                coords[ci].kind = CoordKind::Locked(coords[ci].def.default_value);
            } else {
                coords[ci].kind = CoordKind::Free(gen.len());
                gen.push(ci);
            }
        }
        // independent coordinates are evaluated before dependents: all are computed from the
        // generalised vector first, then couplers (see coords.rs), so any order works.

        // --- resolved joints
        let mut joints = vec![];
        for jd in &def.joints {
            let parent = if jd.parent == GROUND {
                None
            } else {
                Some(body_index[&jd.parent])
            };
            let mut jcoords = vec![];
            for c in &jd.coordinates {
                jcoords.push(coord_index[&c.name]);
            }
            let mk = |a: &AxisDef| -> Result<Axis> {
                let n = a.axis.norm();
                if !(n > 1e-12) {
                    return Err(BodyError::Model(format!("joint '{}': zero axis", jd.name)));
                }
                let (coord, local) = match &a.coordinate {
                    None => (None, None),
                    Some(cn) => {
                        let l = jd.coordinates.iter().position(|c| &c.name == cn).ok_or_else(|| {
                            BodyError::Model(format!(
                                "joint '{}': axis uses coordinate '{}' it does not own",
                                jd.name, cn
                            ))
                        })?;
                        (Some(coord_index[cn]), Some(l))
                    }
                };
                Ok(Axis {
                    axis: a.axis / n,
                    function: a.function.clone(),
                    coord,
                    local,
                })
            };
            let axes = [
                mk(&jd.axes[0])?,
                mk(&jd.axes[1])?,
                mk(&jd.axes[2])?,
                mk(&jd.axes[3])?,
                mk(&jd.axes[4])?,
                mk(&jd.axes[5])?,
            ];
            joints.push(Joint {
                parent,
                r_pf: euler_xyz(&jd.parent_frame.orientation),
                p_pf: jd.parent_frame.translation,
                r_bm: euler_xyz(&jd.child_frame.orientation),
                p_bm: jd.child_frame.translation,
                axes,
                coords: jcoords,
            });
        }
        // --- markers
        let mut markers = vec![];
        let mut marker_index = HashMap::new();
        for m in &def.markers {
            let body = if m.body == GROUND {
                None
            } else {
                Some(
                    *body_index
                        .get(&m.body)
                        .ok_or_else(|| BodyError::Model(format!("marker '{}' on unknown body '{}'", m.name, m.body)))?,
                )
            };
            if marker_index.insert(m.name.clone(), markers.len()).is_some() {
                return Err(BodyError::Model(format!("duplicate marker '{}'", m.name)));
            }
            markers.push(Marker {
                name: m.name.clone(),
                body,
                offset: m.offset,
            });
        }
        for c in &def.contacts {
            if c.body != GROUND && !body_index.contains_key(&c.body) {
                return Err(BodyError::Model(format!(
                    "contact '{}' on unknown body '{}'",
                    c.name, c.body
                )));
            }
        }
        // floating base: first joint from ground with 6 free coordinates that come first
        let root_free = (0..joints.len()).find(|&j| {
            joints[j].parent.is_none()
                && joints[j].coords.len() == 6
                && joints[j]
                    .coords
                    .iter()
                    .enumerate()
                    .all(|(k, &c)| coords[c].kind == CoordKind::Free(k))
        });
        Ok(Model {
            def,
            joints,
            coords,
            gen,
            markers,
            body_index,
            coord_index,
            marker_index,
            root_free,
        })
    }

    /// The (topologically sorted) description.
    pub fn def(&self) -> &ModelDef {
        &self.def
    }
    /// Model name.
    pub fn name(&self) -> &str {
        &self.def.name
    }
    /// Number of bodies (ground excluded).
    pub fn n_bodies(&self) -> usize {
        self.def.bodies.len()
    }
    /// Number of generalised coordinates (DOF).
    pub fn ndof(&self) -> usize {
        self.gen.len()
    }
    /// Number of model coordinates (free + locked + coupled).
    pub fn n_coordinates(&self) -> usize {
        self.coords.len()
    }
    /// Number of markers.
    pub fn n_markers(&self) -> usize {
        self.markers.len()
    }
    /// Body by index.
    pub fn body(&self, i: usize) -> &BodyDef {
        &self.def.bodies[i]
    }
    /// Joint description of body `i`.
    pub fn joint_def(&self, i: usize) -> &JointDef {
        &self.def.joints[i]
    }
    /// Resolved joint of body `i`.
    pub fn joint(&self, i: usize) -> &Joint {
        &self.joints[i]
    }
    /// Parent body of body `i` (None = ground).
    pub fn parent(&self, i: usize) -> Option<usize> {
        self.joints[i].parent
    }
    /// Resolved coordinate.
    pub fn coordinate(&self, i: usize) -> &Coordinate {
        &self.coords[i]
    }
    /// Model-coordinate index of generalised coordinate `g`.
    pub fn gen_coordinate(&self, g: usize) -> usize {
        self.gen[g]
    }
    /// Names of the generalised coordinates, in order (floating base first for OpenSim models).
    pub fn dof_names(&self) -> Vec<&str> {
        self.gen.iter().map(|&c| self.coords[c].def.name.as_str()).collect()
    }
    /// Marker by index.
    pub fn marker(&self, i: usize) -> &Marker {
        &self.markers[i]
    }
    /// Marker names in order.
    pub fn marker_names(&self) -> Vec<&str> {
        self.markers.iter().map(|m| m.name.as_str()).collect()
    }
    /// Body names in order.
    pub fn body_names(&self) -> Vec<&str> {
        self.def.bodies.iter().map(|b| b.name.as_str()).collect()
    }
    /// Body index by name.
    pub fn body_index(&self, name: &str) -> Option<usize> {
        self.body_index.get(name).copied()
    }
    /// Model-coordinate index by name.
    pub fn coordinate_index(&self, name: &str) -> Option<usize> {
        self.coord_index.get(name).copied()
    }
    /// Generalised-coordinate index by name (None if locked, coupled or unknown).
    pub fn dof_index(&self, name: &str) -> Option<usize> {
        match self.coords.get(*self.coord_index.get(name)?)?.kind {
            CoordKind::Free(g) => Some(g),
            _ => None,
        }
    }
    /// Marker index by name.
    pub fn marker_index(&self, name: &str) -> Option<usize> {
        self.marker_index.get(name).copied()
    }
    /// Joint index of the 6-DOF floating base whose coordinates are generalised coordinates 0..6.
    pub fn floating_base(&self) -> Option<usize> {
        self.root_free
    }
    /// Total mass.
    pub fn total_mass(&self) -> f64 {
        self.def.bodies.iter().map(|b| b.mass).sum()
    }
    /// Gravity vector (ground frame).
    pub fn gravity(&self) -> Vector3<f64> {
        self.def.gravity
    }
    /// Default generalised coordinates.
    pub fn default_q(&self) -> Vec<f64> {
        self.gen.iter().map(|&c| self.coords[c].def.default_value).collect()
    }
    /// Ranges of the generalised coordinates.
    pub fn dof_ranges(&self) -> Vec<[f64; 2]> {
        self.gen.iter().map(|&c| self.coords[c].def.range).collect()
    }
    /// Same model with every coordinate unlocked (thesis §2.1 change 1).
    pub fn unlocked(&self) -> Result<Model> {
        let mut d = self.def.clone();
        for j in &mut d.joints {
            for c in &mut j.coordinates {
                c.locked = false;
            }
        }
        Model::new(d)
    }
    /// Same model with another gravity vector.
    pub fn with_gravity(&self, g: [f64; 3]) -> Result<Model> {
        let mut d = self.def.clone();
        d.gravity = Vector3::from(g);
        Model::new(d)
    }
}
