//! OpenSim `.osim` import (4.x layout; 3.x layout with joints nested in bodies).
//!
//! Kept: bodies (mass, COM, inertia), joints (`CustomJoint` + `SpatialTransform`, `PinJoint`,
//! `WeldJoint`, `BallJoint`, `UniversalJoint`, `FreeJoint`, `PlanarJoint`, `SliderJoint`) with
//! their `PhysicalOffsetFrame`s, coordinates, `CoordinateCouplerConstraint`s, markers and
//! contact spheres/half-spaces. Dropped (reported in ONE warning line): forces (muscles,
//! actuators, ...), geometry/meshes, wrap objects, controllers, probes, other constraints.
//!
//! Simbody joint semantics used (read from `CustomJoint.cpp` and Simbody's
//! `FunctionBasedImpl`): `R_FM = R(a1,f1) R(a2,f2) R(a3,f3)` with the axes normalised but *not*
//! orthogonalised (OpenSim only fills unspecified axes of pre-4.0 files with
//! `constructIndependentAxes`, which this importer mirrors for 3.x files), `p_FM = Σ f_k b_k`
//! in F. BallJoint/FreeJoint rotations are body-fixed X-Y-Z Euler angles; UniversalJoint is
//! X then Y; PinJoint is about Z; PlanarJoint is Rz, Tx, Ty; SliderJoint is Tx.

use gaitlab_body::model::*;
use gaitlab_body::spatial::{euler_xyz, euler_xyz_from_matrix, inertia_from6};
use gaitlab_body::{BodyError, Function, Result, SimmSpline};
use nalgebra::Vector3;
use roxmltree::{Document, Node};
use std::collections::{BTreeMap, HashMap};

fn err<T>(m: impl Into<String>) -> Result<T> {
    Err(BodyError::Osim(m.into()))
}

fn child<'a, 'i>(n: Node<'a, 'i>, tag: &str) -> Option<Node<'a, 'i>> {
    n.children().find(|c| c.is_element() && c.tag_name().name() == tag)
}

fn text<'a>(n: Node<'a, '_>, tag: &str) -> Option<&'a str> {
    child(n, tag).map(|c| c.text().unwrap_or("").trim())
}

fn nums(s: &str) -> Result<Vec<f64>> {
    s.split_whitespace()
        .map(|t| {
            t.parse::<f64>()
                .map_err(|_| BodyError::Osim(format!("bad number '{t}'")))
        })
        .collect()
}

fn num(n: Node, tag: &str, default: f64) -> Result<f64> {
    match text(n, tag) {
        None | Some("") => Ok(default),
        Some(s) => s
            .parse::<f64>()
            .map_err(|_| BodyError::Osim(format!("<{tag}>: bad number '{s}'"))),
    }
}

fn vec3(n: Node, tag: &str) -> Result<Vector3<f64>> {
    match text(n, tag) {
        None | Some("") => Ok(Vector3::zeros()),
        Some(s) => {
            let v = nums(s)?;
            if v.len() != 3 {
                return err(format!("<{tag}> needs 3 numbers, got '{s}'"));
            }
            Ok(Vector3::new(v[0], v[1], v[2]))
        }
    }
}

fn boolean(n: Node, tag: &str, default: bool) -> bool {
    match text(n, tag) {
        Some(s) => matches!(s, "true" | "1" | "True" | "TRUE"),
        None => default,
    }
}

fn name_of(n: Node) -> String {
    n.attribute("name").unwrap_or("").to_string()
}

fn objects<'a, 'i>(set: Node<'a, 'i>) -> impl Iterator<Item = Node<'a, 'i>> {
    let objs = child(set, "objects");
    objs.into_iter().flat_map(|o| o.children().filter(|c| c.is_element()))
}

/// Last component of a socket path (`/bodyset/pelvis`, `../pelvis_offset`, `pelvis`).
fn last(path: &str) -> &str {
    path.trim().trim_end_matches('/').rsplit('/').next().unwrap_or("")
}

const FUNCTION_TAGS: &[&str] = &[
    "Constant",
    "LinearFunction",
    "SimmSpline",
    "NaturalCubicSpline",
    "PolynomialFunction",
    "MultiplierFunction",
];

/// Parse a function element (or find one among the children of `n`).
fn find_function(n: Node) -> Result<Option<Function>> {
    for c in n.children().filter(|c| c.is_element()) {
        let t = c.tag_name().name();
        if FUNCTION_TAGS.contains(&t) {
            return parse_function(c).map(Some);
        }
        if t == "function" || t == "coupled_coordinates_function" {
            if let Some(f) = find_function(c)? {
                return Ok(Some(f));
            }
        }
        if t.ends_with("Function") || t.ends_with("Spline") {
            return err(format!("unsupported function type <{t}>"));
        }
    }
    Ok(None)
}

fn parse_function(n: Node) -> Result<Function> {
    match n.tag_name().name() {
        "Constant" => Ok(Function::Constant(num(n, "value", 0.0)?)),
        "LinearFunction" => {
            let c = nums(text(n, "coefficients").unwrap_or("1 0"))?;
            if c.len() != 2 {
                return err("LinearFunction needs 2 coefficients");
            }
            Ok(Function::Linear {
                slope: c[0],
                intercept: c[1],
            })
        }
        t @ ("SimmSpline" | "NaturalCubicSpline") => {
            let x = nums(text(n, "x").unwrap_or(""))?;
            let y = nums(text(n, "y").unwrap_or(""))?;
            let mut s = SimmSpline::new(x, y).map_err(BodyError::Osim)?;
            s.xml_name = t.to_string();
            Ok(Function::Spline(s))
        }
        "PolynomialFunction" => Ok(Function::Polynomial(nums(text(n, "coefficients").unwrap_or("1"))?)),
        "MultiplierFunction" => {
            let inner = match child(n, "function") {
                Some(f) => find_function(f)?,
                None => find_function(n)?,
            }
            .ok_or_else(|| BodyError::Osim("MultiplierFunction without function".into()))?;
            Ok(Function::Multiplier {
                scale: num(n, "scale", 1.0)?,
                inner: Box::new(inner),
            })
        }
        t => err(format!("unsupported function type <{t}>")),
    }
}

/// Collects counts of dropped things for the single warning line.
#[derive(Default)]
struct Dropped(BTreeMap<String, usize>);
impl Dropped {
    fn add(&mut self, what: impl Into<String>, k: usize) {
        if k > 0 {
            *self.0.entry(what.into()).or_insert(0) += k;
        }
    }
}

fn parse_coordinate(c: Node) -> Result<CoordinateDef> {
    let r = nums(text(c, "range").unwrap_or("-1e99 1e99"))?;
    let range = if r.len() == 2 {
        [r[0], r[1]]
    } else {
        [f64::NEG_INFINITY, f64::INFINITY]
    };
    let motion = match text(c, "motion_type") {
        Some("translational") => MotionType::Translational,
        Some("coupled") => MotionType::Coupled,
        _ => MotionType::Rotational, // refined from axis usage later
    };
    Ok(CoordinateDef {
        name: name_of(c),
        motion,
        range,
        default_value: num(c, "default_value", 0.0)?,
        default_speed: num(c, "default_speed_value", 0.0)?,
        locked: boolean(c, "locked", false),
        clamped: boolean(c, "clamped", false),
    })
}

fn coordinates_of(j: Node) -> Result<Vec<CoordinateDef>> {
    // 4.x: <coordinates><Coordinate/>...; 3.x: <CoordinateSet><objects><Coordinate/>
    let mut out = vec![];
    if let Some(cs) = child(j, "coordinates") {
        for c in cs
            .children()
            .filter(|c| c.is_element() && c.tag_name().name() == "Coordinate")
        {
            out.push(parse_coordinate(c)?);
        }
    }
    if let Some(cs) = child(j, "CoordinateSet") {
        for c in objects(cs).filter(|c| c.tag_name().name() == "Coordinate") {
            out.push(parse_coordinate(c)?);
        }
    }
    Ok(out)
}

/// Build the six axes of a non-custom joint type.
fn standard_axes(t: JointType, coords: &[CoordinateDef], jname: &str) -> Result<[AxisDef; 6]> {
    let need = match t {
        JointType::Weld => 0,
        JointType::Pin | JointType::Slider => 1,
        JointType::Universal => 2,
        JointType::Ball | JointType::Planar => 3,
        JointType::Free => 6,
        JointType::Custom => unreachable!(),
    };
    if coords.len() != need {
        return err(format!(
            "{} '{}' needs {} coordinates, has {}",
            t.osim_name(),
            jname,
            need,
            coords.len()
        ));
    }
    let c = |i: usize| Some(coords[i].name.as_str());
    let ax = |a: [f64; 3], cn: Option<&str>| match cn {
        Some(n) => AxisDef::coord(a, n),
        None => AxisDef::fixed(a, 0.0),
    };
    let (x, y, z) = ([1., 0., 0.], [0., 1., 0.], [0., 0., 1.]);
    Ok(match t {
        JointType::Weld => [
            ax(x, None),
            ax(y, None),
            ax(z, None),
            ax(x, None),
            ax(y, None),
            ax(z, None),
        ],
        JointType::Pin => [
            ax(z, c(0)),
            ax(x, None),
            ax(y, None),
            ax(x, None),
            ax(y, None),
            ax(z, None),
        ],
        JointType::Slider => [
            ax(x, None),
            ax(y, None),
            ax(z, None),
            ax(x, c(0)),
            ax(y, None),
            ax(z, None),
        ],
        JointType::Universal => [
            ax(x, c(0)),
            ax(y, c(1)),
            ax(z, None),
            ax(x, None),
            ax(y, None),
            ax(z, None),
        ],
        JointType::Ball => [
            ax(x, c(0)),
            ax(y, c(1)),
            ax(z, c(2)),
            ax(x, None),
            ax(y, None),
            ax(z, None),
        ],
        JointType::Planar => [
            ax(z, c(0)),
            ax(x, None),
            ax(y, None),
            ax(x, c(1)),
            ax(y, c(2)),
            ax(z, None),
        ],
        JointType::Free => [
            ax(x, c(0)),
            ax(y, c(1)),
            ax(z, c(2)),
            ax(x, c(3)),
            ax(y, c(4)),
            ax(z, c(5)),
        ],
        JointType::Custom => unreachable!(),
    })
}

/// Mirror of `SpatialTransform::constructIndependentAxes` for 3.x files whose custom joints
/// list fewer than three rotation (translation) axes.
fn independent_axes(axes: &mut [AxisDef], n_given: usize) {
    if n_given == 3 || n_given == 0 {
        return;
    }
    let v1 = axes[0].axis;
    if n_given == 2 {
        axes[2].axis = v1.cross(&axes[1].axis).normalize();
    } else {
        if ((v1.dot(&axes[1].axis)).abs() - 1.0).abs() < 1e-4 {
            axes[1].axis = axes[2].axis;
        }
        axes[2].axis = axes[1].axis.cross(&v1).normalize();
    }
}

fn spatial_transform(st: Node, jname: &str, legacy: bool) -> Result<[AxisDef; 6]> {
    let names = [
        "rotation1",
        "rotation2",
        "rotation3",
        "translation1",
        "translation2",
        "translation3",
    ];
    let defaults = [
        [1., 0., 0.],
        [0., 1., 0.],
        [0., 0., 1.],
        [1., 0., 0.],
        [0., 1., 0.],
        [0., 0., 1.],
    ];
    let mut axes: Vec<AxisDef> = (0..6).map(|k| AxisDef::fixed(defaults[k], 0.0)).collect();
    let mut given = [false; 6];
    for ta in st
        .children()
        .filter(|c| c.is_element() && c.tag_name().name() == "TransformAxis")
    {
        let nm = name_of(ta);
        let k = names
            .iter()
            .position(|n| *n == nm)
            .ok_or_else(|| BodyError::Osim(format!("joint '{jname}': TransformAxis '{nm}'")))?;
        let cn: Vec<&str> = text(ta, "coordinates").unwrap_or("").split_whitespace().collect();
        if cn.len() > 1 {
            return err(format!(
                "joint '{jname}' axis {nm}: multi-coordinate functions are not supported"
            ));
        }
        let axis = vec3(ta, "axis")?;
        let f = find_function(ta)?;
        let f = match (f, cn.len()) {
            (Some(f), _) => f,
            (None, 1) => Function::identity(),
            (None, _) => Function::Constant(0.0),
        };
        axes[k] = AxisDef {
            axis,
            function: f,
            coordinate: cn.first().map(|s| s.to_string()),
        };
        given[k] = true;
    }
    if legacy {
        let nr = given[..3].iter().filter(|g| **g).count();
        let nt = given[3..].iter().filter(|g| **g).count();
        independent_axes(&mut axes[..3], nr);
        independent_axes(&mut axes[3..], nt);
    }
    Ok([
        axes[0].clone(),
        axes[1].clone(),
        axes[2].clone(),
        axes[3].clone(),
        axes[4].clone(),
        axes[5].clone(),
    ])
}

fn joint_type(tag: &str) -> Option<JointType> {
    Some(match tag {
        "CustomJoint" => JointType::Custom,
        "PinJoint" => JointType::Pin,
        "WeldJoint" => JointType::Weld,
        "BallJoint" => JointType::Ball,
        "UniversalJoint" => JointType::Universal,
        "FreeJoint" => JointType::Free,
        "PlanarJoint" => JointType::Planar,
        "SliderJoint" => JointType::Slider,
        _ => return None,
    })
}

/// Frame table entry: parent (frame or body name), translation, orientation.
#[derive(Clone)]
struct RawFrame {
    parent: String,
    t: Vector3<f64>,
    o: Vector3<f64>,
}

fn collect_frames(n: Node, out: &mut HashMap<String, RawFrame>) -> Result<()> {
    for f in n
        .children()
        .filter(|c| c.is_element() && c.tag_name().name() == "PhysicalOffsetFrame")
    {
        out.insert(
            name_of(f),
            RawFrame {
                parent: last(text(f, "socket_parent").unwrap_or("")).to_string(),
                t: vec3(f, "translation")?,
                o: vec3(f, "orientation")?,
            },
        );
    }
    Ok(())
}

/// Resolve a frame reference into (body, offset frame relative to that body).
fn resolve_frame(
    name: &str,
    local: &HashMap<String, RawFrame>,
    global: &HashMap<String, RawFrame>,
    bodies: &HashMap<String, ()>,
    depth: usize,
) -> Result<(String, OffsetFrame)> {
    if depth > 16 {
        return err(format!("frame '{name}': chain too deep"));
    }
    if name == GROUND || (bodies.contains_key(name) && !local.contains_key(name)) {
        return Ok((name.to_string(), OffsetFrame::identity(name)));
    }
    let rf = local
        .get(name)
        .or_else(|| global.get(name))
        .ok_or_else(|| BodyError::Osim(format!("unknown frame '{name}'")))?;
    let (body, parent_off) = resolve_frame(&rf.parent, local, global, bodies, depth + 1)?;
    if parent_off.translation == Vector3::zeros() && parent_off.orientation == Vector3::zeros() {
        return Ok((
            body,
            OffsetFrame {
                name: name.to_string(),
                translation: rf.t,
                orientation: rf.o,
            },
        ));
    }
    // compose parent offset ∘ this offset
    let rp = euler_xyz(&parent_off.orientation);
    let r = rp * euler_xyz(&rf.o);
    Ok((
        body,
        OffsetFrame {
            name: name.to_string(),
            translation: parent_off.translation + rp * rf.t,
            orientation: euler_xyz_from_matrix(&r),
        },
    ))
}

/// One joint element (`legacy_child`: the 3.x body it is nested in) as a [`JointDef`].
fn joint_def(
    j: Node,
    legacy_child: Option<String>,
    legacy: bool,
    global_frames: &HashMap<String, RawFrame>,
    body_names: &HashMap<String, ()>,
) -> Result<JointDef> {
    let tag = j.tag_name().name();
    let jname = name_of(j);
    let jt = joint_type(tag).ok_or_else(|| BodyError::Osim(format!("unsupported joint type <{tag}> '{jname}'")))?;
    let coords = coordinates_of(j)?;
    let (parent, child_b, pf, cf) = if let Some(cb) = legacy_child {
        let parent = last(text(j, "parent_body").unwrap_or(GROUND)).to_string();
        let pf = OffsetFrame {
            name: format!("{parent}_offset"),
            translation: vec3(j, "location_in_parent")?,
            orientation: vec3(j, "orientation_in_parent")?,
        };
        let cf = OffsetFrame {
            name: format!("{cb}_offset"),
            translation: vec3(j, "location")?,
            orientation: vec3(j, "orientation")?,
        };
        if boolean(j, "reverse", false) {
            return err(format!("joint '{jname}': reversed joints are not supported"));
        }
        (parent, cb, pf, cf)
    } else {
        let mut local = HashMap::new();
        if let Some(fr) = child(j, "frames") {
            collect_frames(fr, &mut local)?;
        }
        let pref = last(text(j, "socket_parent_frame").unwrap_or("")).to_string();
        let cref = last(text(j, "socket_child_frame").unwrap_or("")).to_string();
        let (pb, pf) = resolve_frame(&pref, &local, &global_frames, &body_names, 0)?;
        let (cb, cf) = resolve_frame(&cref, &local, &global_frames, &body_names, 0)?;
        (pb, cb, pf, cf)
    };
    let mut axes = match jt {
        JointType::Custom => {
            let st = child(j, "SpatialTransform")
                .ok_or_else(|| BodyError::Osim(format!("CustomJoint '{jname}' has no SpatialTransform")))?;
            spatial_transform(st, &jname, legacy)?
        }
        t => standard_axes(t, &coords, &jname)?,
    };
    for a in axes.iter_mut() {
        if a.coordinate.as_deref() == Some("") {
            a.coordinate = None;
        }
    }
    let mut coords = coords;
    for c in coords.iter_mut() {
        let rot = axes[..3].iter().any(|a| a.coordinate.as_deref() == Some(&c.name));
        let tr = axes[3..].iter().any(|a| a.coordinate.as_deref() == Some(&c.name));
        c.motion = match (rot, tr) {
            (true, true) => MotionType::Coupled,
            (false, true) => MotionType::Translational,
            _ => MotionType::Rotational,
        };
    }
    Ok(JointDef {
        name: jname,
        joint_type: jt,
        parent,
        child: child_b,
        parent_frame: pf,
        child_frame: cf,
        axes,
        coordinates: coords,
    })
}

/// The enforced `CoordinateCouplerConstraint`s of the `ConstraintSet` (other constraints are
/// counted as dropped).
fn couplers(model: Node, def: &mut ModelDef, dropped: &mut Dropped) -> Result<()> {
    if let Some(cs) = child(model, "ConstraintSet") {
        for c in objects(cs) {
            let tag = c.tag_name().name();
            if tag != "CoordinateCouplerConstraint" {
                dropped.add(format!("constraint {tag}"), 1);
                continue;
            }
            let enforced = boolean(c, "isEnforced", true) && !boolean(c, "isDisabled", false);
            if !enforced {
                dropped.add("disabled CoordinateCouplerConstraint", 1);
                continue;
            }
            let ind: Vec<&str> = text(c, "independent_coordinate_names")
                .unwrap_or("")
                .split_whitespace()
                .collect();
            if ind.len() != 1 {
                return err(format!(
                    "coupler '{}': exactly one independent coordinate supported",
                    name_of(c)
                ));
            }
            let f = find_function(c)?
                .ok_or_else(|| BodyError::Osim(format!("coupler '{}' has no function", name_of(c))))?;
            def.couplers.push(CouplerDef {
                name: name_of(c),
                dependent: text(c, "dependent_coordinate_name").unwrap_or("").to_string(),
                independent: ind[0].to_string(),
                function: f,
                scale: num(c, "scale_factor", 1.0)?,
            });
        }
    }
    Ok(())
}

/// Parse `.osim` XML text. Returns the description and warnings (at most one line about
/// dropped content, plus any oddities).
pub fn parse_osim(xml: &str) -> Result<(ModelDef, Vec<String>)> {
    let doc = Document::parse(xml).map_err(|e| BodyError::Osim(format!("XML: {e}")))?;
    let root = doc.root_element();
    let model = if root.tag_name().name() == "Model" {
        root
    } else {
        child(root, "Model").ok_or_else(|| BodyError::Osim("no <Model> element".into()))?
    };
    let mut warnings = vec![];
    let mut dropped = Dropped::default();
    let mut def = ModelDef::new(model.attribute("name").unwrap_or("model"));
    if let Some(g) = text(model, "gravity") {
        let v = nums(g)?;
        if v.len() == 3 {
            def.gravity = Vector3::new(v[0], v[1], v[2]);
        }
    }
    let bodyset = child(model, "BodySet").ok_or_else(|| BodyError::Osim("no <BodySet>".into()))?;
    let legacy = child(model, "JointSet").is_none();
    let mut body_names: HashMap<String, ()> = HashMap::new();
    let mut global_frames: HashMap<String, RawFrame> = HashMap::new();
    if let Some(comps) = child(model, "components") {
        collect_frames(comps, &mut global_frames)?;
    }
    let mut joint_nodes: Vec<(Node, Option<String>)> = vec![];
    for b in objects(bodyset).filter(|b| b.tag_name().name() == "Body") {
        let name = name_of(b);
        if name == GROUND {
            continue; // 3.x ground body
        }
        let inertia = if let Some(s) = text(b, "inertia") {
            let v = nums(s)?;
            if v.len() != 6 {
                return err(format!("body '{name}': <inertia> needs 6 numbers"));
            }
            inertia_from6(&[v[0], v[1], v[2], v[3], v[4], v[5]])
        } else {
            let g = |t: &str| num(b, t, 0.0);
            inertia_from6(&[
                g("inertia_xx")?,
                g("inertia_yy")?,
                g("inertia_zz")?,
                g("inertia_xy")?,
                g("inertia_xz")?,
                g("inertia_yz")?,
            ])
        };
        def.bodies.push(BodyDef {
            name: name.clone(),
            mass: num(b, "mass", 0.0)?,
            com: vec3(b, "mass_center")?,
            inertia,
        });
        body_names.insert(name.clone(), ());
        if let Some(comps) = child(b, "components") {
            collect_frames(comps, &mut global_frames)?;
        }
        if let Some(ws) = child(b, "WrapObjectSet") {
            dropped.add("wrap objects", objects(ws).count());
        }
        if legacy {
            if let Some(jn) = child(b, "Joint") {
                for j in jn.children().filter(|c| c.is_element()) {
                    joint_nodes.push((j, Some(name.clone())));
                }
            }
        }
        if b.descendants()
            .any(|d| d.is_element() && matches!(d.tag_name().name(), "Mesh" | "geometry_file" | "DisplayGeometry"))
        {
            dropped.add("body geometry", 1);
        }
    }
    if let Some(js) = child(model, "JointSet") {
        for j in objects(js) {
            joint_nodes.push((j, None));
        }
    }
    // --- joints
    for (j, legacy_child) in joint_nodes {
        def.joints
            .push(joint_def(j, legacy_child, legacy, &global_frames, &body_names)?);
    }
    // --- constraints
    couplers(model, &mut def, &mut dropped)?;
    // --- markers
    if let Some(ms) = child(model, "MarkerSet") {
        for m in objects(ms).filter(|m| m.tag_name().name() == "Marker") {
            let b = text(m, "socket_parent_frame")
                .or_else(|| text(m, "body"))
                .unwrap_or(GROUND);
            let mut body = last(b).to_string();
            let mut offset = vec3(m, "location")?;
            if !body_names.contains_key(&body) && body != GROUND {
                // marker on an offset frame: fold the frame into the offset
                let (bb, off) = resolve_frame(&body, &HashMap::new(), &global_frames, &body_names, 0)?;
                offset = off.translation + euler_xyz(&off.orientation) * offset;
                body = bb;
            }
            def.markers.push(MarkerDef {
                name: name_of(m),
                body,
                offset,
                fixed: boolean(m, "fixed", false),
            });
        }
    }
    // --- contact geometry
    if let Some(cg) = child(model, "ContactGeometrySet") {
        for g in objects(cg) {
            let tag = g.tag_name().name();
            let shape = match tag {
                "ContactSphere" => ContactShape::Sphere {
                    radius: num(g, "radius", 0.0)?,
                },
                "ContactHalfSpace" => ContactShape::HalfSpace,
                _ => {
                    dropped.add(format!("contact geometry {tag}"), 1);
                    continue;
                }
            };
            let b = text(g, "socket_frame")
                .or_else(|| text(g, "body_name"))
                .unwrap_or(GROUND);
            def.contacts.push(ContactDef {
                name: name_of(g),
                body: last(b).to_string(),
                location: vec3(g, "location")?,
                orientation: vec3(g, "orientation")?,
                shape,
            });
        }
    }
    // --- dropped sets
    for (set, label) in [
        ("ForceSet", "forces"),
        ("ControllerSet", "controllers"),
        ("ProbeSet", "probes"),
        ("ComponentSet", "components"),
    ] {
        if let Some(s) = child(model, set) {
            let mut by: BTreeMap<String, usize> = BTreeMap::new();
            for o in objects(s) {
                *by.entry(o.tag_name().name().to_string()).or_insert(0) += 1;
            }
            for (t, k) in by {
                dropped.add(format!("{label}: {t}"), k);
            }
        }
    }
    if let Some(g) = child(model, "Ground") {
        if let Some(ws) = child(g, "WrapObjectSet") {
            dropped.add("wrap objects", objects(ws).count());
        }
    }
    if !dropped.0.is_empty() {
        let list: Vec<String> = dropped.0.iter().map(|(k, v)| format!("{v} {k}")).collect();
        warnings.push(format!("osim import of '{}' ignored: {}", def.name, list.join(", ")));
    }
    def.notes.push(format!(
        "imported from OpenSim XML (version {})",
        root.attribute("Version").unwrap_or("?")
    ));
    Ok((def, warnings))
}

/// Read and parse a `.osim` file.
pub fn read_osim(path: &std::path::Path) -> Result<(ModelDef, Vec<String>)> {
    let xml = std::fs::read_to_string(path).map_err(|e| BodyError::Io(format!("{}: {e}", path.display())))?;
    let (mut def, w) = parse_osim(&xml)?;
    def.notes.push(format!("source: {}", path.display()));
    Ok((def, w))
}
