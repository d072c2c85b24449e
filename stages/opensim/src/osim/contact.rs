//! OpenSim contact as plain data: `ContactSphere` / `ContactHalfSpace` of a
//! `ContactGeometrySet` and the `SmoothSphereHalfSpaceForce`s of a model, read from a `.osim`
//! file (forces in the `ForceSet` or in the model's `<components>`, as Moco's `2D_gait.osim`
//! has them) or from separate `ContactGeometrySet` / `ForceSet` XML files (Moco's
//! `subject_walk_scaled_ContactGeometrySet.xml` / `_ContactForceSet.xml`).
//!
//! The types mirror OpenSim's properties (SI units, OpenSim's defaults where a property is
//! absent) and keep socket paths as written; they do not depend on `gaitlab-contact`, like the
//! other readers here return plain data for the crate that runs it. Conventions: `location` is
//! in the socket frame (m), `orientation` is body-fixed X-Y-Z Euler angles (rad); a half-space
//! is the `x > 0` side of its frame. The obsolete `derivative_smoothing` property (in
//! 4.0-format files) is ignored, as OpenSim 4.6 ignores it (`constant_contact_force` takes its
//! default, 1e-5).

use std::path::Path;

use nalgebra::Vector3;
use roxmltree::Node;

use crate::xml::{self, Result, XmlError};

/// A `ContactSphere`.
#[derive(Debug, Clone, PartialEq)]
pub struct ContactSphereDef {
    pub name: String,
    /// `socket_frame`, e.g. `/bodyset/calcn_r`.
    pub socket_frame: String,
    /// Centre in the socket frame (m).
    pub location_m: Vector3<f64>,
    /// Body-fixed XYZ Euler angles in the socket frame (rad); unused by the smooth force.
    pub orientation_rad: Vector3<f64>,
    pub radius_m: f64,
}

/// A `ContactHalfSpace` (the `x > 0` side of its frame).
#[derive(Debug, Clone, PartialEq)]
pub struct ContactHalfSpaceDef {
    pub name: String,
    /// `socket_frame`, e.g. `/ground`.
    pub socket_frame: String,
    /// Frame origin in the socket frame (m).
    pub location_m: Vector3<f64>,
    /// Body-fixed XYZ Euler angles of the frame in the socket frame (rad).
    pub orientation_rad: Vector3<f64>,
}

/// A `SmoothSphereHalfSpaceForce`: sockets and OpenSim's properties (same names, SI).
#[derive(Debug, Clone, PartialEq)]
pub struct SmoothSphereForceDef {
    pub name: String,
    /// `socket_sphere`, e.g. `/contactgeometryset/heel_r`.
    pub socket_sphere: String,
    /// `socket_half_space`, e.g. `/contactgeometryset/floor`.
    pub socket_half_space: String,
    /// N/m² (default 1).
    pub stiffness: f64,
    /// s/m (default 0).
    pub dissipation: f64,
    pub static_friction: f64,
    pub dynamic_friction: f64,
    /// s/m (default 0).
    pub viscous_friction: f64,
    /// m/s (default 0.01).
    pub transition_velocity: f64,
    /// Added to δ² and |v_t|² (default 1e-5).
    pub constant_contact_force: f64,
    /// 1/m (default 300).
    pub hertz_smoothing: f64,
    /// s/m (default 50).
    pub hunt_crossley_smoothing: f64,
}

/// Contact geometry and smooth-sphere forces of a model.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct ContactSet {
    pub spheres: Vec<ContactSphereDef>,
    pub half_spaces: Vec<ContactHalfSpaceDef>,
    pub forces: Vec<SmoothSphereForceDef>,
}

impl ContactSet {
    /// The sphere a socket path names (matched on its last segment, the geometry's name).
    pub fn sphere(&self, socket: &str) -> Option<&ContactSphereDef> {
        self.spheres.iter().find(|s| s.name == last(socket))
    }

    /// The half-space a socket path names (matched on its last segment).
    pub fn half_space(&self, socket: &str) -> Option<&ContactHalfSpaceDef> {
        self.half_spaces.iter().find(|s| s.name == last(socket))
    }

    /// Every force's sockets name geometry of this set (errors name `file` and the force).
    pub fn check_sockets(&self, file: &Path) -> Result<()> {
        for f in &self.forces {
            let item = format!("SmoothSphereHalfSpaceForce '{}'", f.name);
            if self.sphere(&f.socket_sphere).is_none() {
                return Err(XmlError::setup(
                    file,
                    item,
                    format!("no ContactSphere '{}'", f.socket_sphere),
                ));
            }
            if self.half_space(&f.socket_half_space).is_none() {
                return Err(XmlError::setup(
                    file,
                    item,
                    format!("no ContactHalfSpace '{}'", f.socket_half_space),
                ));
            }
        }
        Ok(())
    }
}

fn last(path: &str) -> &str {
    path.rsplit('/').next().unwrap_or(path)
}

/// Contact of a `.osim` model: its `ContactGeometrySet` and the `SmoothSphereHalfSpaceForce`s
/// of its `ForceSet` and `<components>`; sockets are checked.
pub fn read_osim_contact(path: &Path) -> Result<ContactSet> {
    let text = xml::read_text(path)?;
    let doc = xml::parse(path, &text)?;
    let model = xml::top(&doc);
    let mut set = ContactSet::default();
    if let Some(g) = xml::child(model, "ContactGeometrySet") {
        read_geometry(path, g, &mut set)?;
    }
    if let Some(fs) = xml::child(model, "ForceSet") {
        set.forces.extend(read_forces(path, xml::objects(fs))?);
    }
    if let Some(c) = xml::child(model, "components") {
        set.forces
            .extend(read_forces(path, c.children().filter(|n| n.is_element()).collect())?);
    }
    set.check_sockets(path)?;
    Ok(set)
}

/// A separate `ContactGeometrySet` XML file (spheres and half-spaces; no forces).
pub fn read_contact_geometry_set(path: &Path) -> Result<ContactSet> {
    let text = xml::read_text(path)?;
    let doc = xml::parse(path, &text)?;
    let g = expect_top(path, &doc, "ContactGeometrySet")?;
    let mut set = ContactSet::default();
    read_geometry(path, g, &mut set)?;
    Ok(set)
}

/// The `SmoothSphereHalfSpaceForce`s of a separate `ForceSet` XML file.
pub fn read_contact_force_set(path: &Path) -> Result<Vec<SmoothSphereForceDef>> {
    let text = xml::read_text(path)?;
    let doc = xml::parse(path, &text)?;
    let fs = expect_top(path, &doc, "ForceSet")?;
    read_forces(path, xml::objects(fs))
}

/// A geometry file and a force file together, sockets checked against the geometry.
pub fn read_contact_files(geometry: &Path, forces: &Path) -> Result<ContactSet> {
    let mut set = read_contact_geometry_set(geometry)?;
    set.forces = read_contact_force_set(forces)?;
    set.check_sockets(forces)?;
    Ok(set)
}

fn expect_top<'a, 'i>(path: &Path, doc: &'a roxmltree::Document<'i>, tag: &str) -> Result<Node<'a, 'i>> {
    let t = xml::top(doc);
    if t.tag_name().name() == tag {
        Ok(t)
    } else {
        Err(XmlError::setup(
            path,
            tag,
            format!("expected a <{tag}>, found <{}>", t.tag_name().name()),
        ))
    }
}

fn read_geometry(path: &Path, set_node: Node, set: &mut ContactSet) -> Result<()> {
    for g in xml::objects(set_node) {
        match g.tag_name().name() {
            "ContactSphere" => set.spheres.push(read_sphere(path, g)?),
            "ContactHalfSpace" => set.half_spaces.push(read_half_space(path, g)?),
            _ => {}
        }
    }
    Ok(())
}

fn item(n: Node) -> String {
    format!("{} '{}'", n.tag_name().name(), n.attribute("name").unwrap_or(""))
}

fn name(path: &Path, n: Node) -> Result<String> {
    match n.attribute("name") {
        Some(s) if !s.is_empty() => Ok(s.to_string()),
        _ => Err(XmlError::setup(path, n.tag_name().name(), "has no name")),
    }
}

/// A required text child (a socket path).
fn required(path: &Path, n: Node, tag: &str) -> Result<String> {
    xml::text(n, tag)
        .map(str::to_string)
        .ok_or_else(|| XmlError::setup(path, format!("{}/{tag}", item(n)), "missing"))
}

/// A number child (`default` when absent); errors name the element and tag.
fn number(path: &Path, n: Node, tag: &str, default: f64) -> Result<f64> {
    xml::num(path, n, tag, default).map_err(|_| bad(path, n, tag))
}

fn bad(path: &Path, n: Node, tag: &str) -> XmlError {
    let got = xml::text(n, tag).unwrap_or("");
    XmlError::setup(path, format!("{}/{tag}", item(n)), format!("bad value '{got}'"))
}

/// A 3-vector child (zeros when absent).
fn vec3(path: &Path, n: Node, tag: &str) -> Result<Vector3<f64>> {
    match xml::nums(path, n, tag).map_err(|_| bad(path, n, tag))? {
        None => Ok(Vector3::zeros()),
        Some(v) if v.len() == 3 => Ok(Vector3::new(v[0], v[1], v[2])),
        Some(_) => Err(bad(path, n, tag)),
    }
}

fn read_sphere(path: &Path, g: Node) -> Result<ContactSphereDef> {
    let radius_m = number(path, g, "radius", f64::NAN)?;
    if !(radius_m > 0.0 && radius_m.is_finite()) {
        return Err(XmlError::setup(
            path,
            format!("{}/radius", item(g)),
            "missing or not positive",
        ));
    }
    Ok(ContactSphereDef {
        name: name(path, g)?,
        socket_frame: required(path, g, "socket_frame")?,
        location_m: vec3(path, g, "location")?,
        orientation_rad: vec3(path, g, "orientation")?,
        radius_m,
    })
}

fn read_half_space(path: &Path, g: Node) -> Result<ContactHalfSpaceDef> {
    Ok(ContactHalfSpaceDef {
        name: name(path, g)?,
        socket_frame: required(path, g, "socket_frame")?,
        location_m: vec3(path, g, "location")?,
        orientation_rad: vec3(path, g, "orientation")?,
    })
}

fn read_forces(path: &Path, nodes: Vec<Node>) -> Result<Vec<SmoothSphereForceDef>> {
    nodes
        .into_iter()
        .filter(|n| n.tag_name().name() == "SmoothSphereHalfSpaceForce")
        .map(|n| read_force(path, n))
        .collect()
}

fn read_force(path: &Path, f: Node) -> Result<SmoothSphereForceDef> {
    let p = |tag: &str, default: f64| number(path, f, tag, default);
    Ok(SmoothSphereForceDef {
        name: name(path, f)?,
        socket_sphere: required(path, f, "socket_sphere")?,
        socket_half_space: required(path, f, "socket_half_space")?,
        stiffness: p("stiffness", 1.0)?,
        dissipation: p("dissipation", 0.0)?,
        static_friction: p("static_friction", 0.0)?,
        dynamic_friction: p("dynamic_friction", 0.0)?,
        viscous_friction: p("viscous_friction", 0.0)?,
        transition_velocity: p("transition_velocity", 0.01)?,
        constant_contact_force: p("constant_contact_force", 1e-5)?,
        hertz_smoothing: p("hertz_smoothing", 300.0)?,
        hunt_crossley_smoothing: p("hunt_crossley_smoothing", 50.0)?,
    })
}
