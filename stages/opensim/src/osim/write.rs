//! `.osim` (OpenSim 4.x layout) writer: bodies, joints (with PhysicalOffsetFrames and
//! SpatialTransforms), coordinates, coupler constraints, markers and contact spheres.
//! Muscles, geometry and everything else the importer drops are not written.

use gaitlab_body::model::*;
use gaitlab_body::spatial::inertia_to6;
use gaitlab_body::{BodyError, Function, Result};
use nalgebra::Vector3;
use std::fmt::Write;

fn esc(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

fn num(x: f64) -> String {
    if x.is_finite() {
        format!("{x}")
    } else if x > 0.0 {
        "1e10".into()
    } else {
        "-1e10".into()
    }
}

fn v3(v: &Vector3<f64>) -> String {
    format!("{} {} {}", num(v.x), num(v.y), num(v.z))
}

fn list(v: &[f64]) -> String {
    v.iter().map(|x| num(*x)).collect::<Vec<_>>().join(" ")
}

fn function(out: &mut String, f: &Function, ind: &str) {
    match f {
        Function::Constant(v) => {
            let _ = writeln!(
                out,
                "{ind}<Constant name=\"function\"><value>{}</value></Constant>",
                num(*v)
            );
        }
        Function::Linear { slope, intercept } => {
            let _ = writeln!(
                out,
                "{ind}<LinearFunction name=\"function\"><coefficients>{} {}</coefficients></LinearFunction>",
                num(*slope),
                num(*intercept)
            );
        }
        Function::Spline(s) => {
            let _ = writeln!(
                out,
                "{ind}<{t} name=\"function\"><x>{}</x><y>{}</y></{t}>",
                list(&s.x),
                list(&s.y),
                t = if s.xml_name == "NaturalCubicSpline" {
                    "SimmSpline"
                } else {
                    "SimmSpline"
                }
            );
        }
        Function::Polynomial(c) => {
            let _ = writeln!(
                out,
                "{ind}<PolynomialFunction name=\"function\"><coefficients>{}</coefficients></PolynomialFunction>",
                list(c)
            );
        }
        Function::Multiplier { scale, inner } => {
            let _ = writeln!(out, "{ind}<MultiplierFunction name=\"function\">\n{ind}  <function>");
            function(out, inner, &format!("{ind}    "));
            let _ = writeln!(
                out,
                "{ind}  </function>\n{ind}  <scale>{}</scale>\n{ind}</MultiplierFunction>",
                num(*scale)
            );
        }
    }
}

fn frame_path(body: &str) -> String {
    if body == GROUND {
        "/ground".into()
    } else {
        format!("/bodyset/{body}")
    }
}

/// Serialise a model to `.osim` XML.
pub fn to_osim_string(m: &Model) -> String {
    let d = m.def();
    let mut o = String::new();
    let _ = writeln!(
        o,
        "<?xml version=\"1.0\" encoding=\"UTF-8\" ?>\n<OpenSimDocument Version=\"40000\">"
    );
    let _ = writeln!(o, "  <Model name=\"{}\">", esc(&d.name));
    for n in &d.notes {
        let _ = writeln!(o, "    <!-- {} -->", esc(&n.replace("--", "-")));
    }
    let _ = writeln!(o, "    <credits>written by gaitlab-body</credits>");
    let _ = writeln!(o, "    <gravity>{}</gravity>", v3(&d.gravity));
    let _ = writeln!(
        o,
        "    <length_units>meters</length_units>\n    <force_units>N</force_units>"
    );
    let _ = writeln!(o, "    <BodySet name=\"bodyset\">\n      <objects>");
    for b in &d.bodies {
        let i = inertia_to6(&b.inertia);
        let _ = writeln!(
            o,
            "        <Body name=\"{}\">\n          <mass>{}</mass>\n          <mass_center>{}</mass_center>\n          <inertia>{}</inertia>\n        </Body>",
            esc(&b.name),
            num(b.mass),
            v3(&b.com),
            list(&i)
        );
    }
    let _ = writeln!(o, "      </objects>\n      <groups />\n    </BodySet>");
    let _ = writeln!(o, "    <JointSet name=\"jointset\">\n      <objects>");
    for j in &d.joints {
        let t = j.joint_type.osim_name();
        let mut pname = j.parent_frame.name.clone();
        let mut cname = j.child_frame.name.clone();
        if pname.is_empty() {
            pname = format!("{}_offset", j.parent);
        }
        if cname.is_empty() || cname == pname {
            cname = format!("{}_offset", j.child);
            if cname == pname {
                cname = format!("{}_child_offset", j.child);
            }
        }
        let _ = writeln!(o, "        <{t} name=\"{}\">", esc(&j.name));
        let _ = writeln!(
            o,
            "          <socket_parent_frame>{}</socket_parent_frame>",
            esc(&pname)
        );
        let _ = writeln!(o, "          <socket_child_frame>{}</socket_child_frame>", esc(&cname));
        if j.coordinates.is_empty() {
            let _ = writeln!(o, "          <coordinates />");
        } else {
            let _ = writeln!(o, "          <coordinates>");
            for c in &j.coordinates {
                let _ = writeln!(
                    o,
                    "            <Coordinate name=\"{}\">\n              <default_value>{}</default_value>\n              <default_speed_value>{}</default_speed_value>\n              <range>{} {}</range>\n              <clamped>{}</clamped>\n              <locked>{}</locked>\n            </Coordinate>",
                    esc(&c.name),
                    num(c.default_value),
                    num(c.default_speed),
                    num(c.range[0]),
                    num(c.range[1]),
                    c.clamped,
                    c.locked
                );
            }
            let _ = writeln!(o, "          </coordinates>");
        }
        let _ = writeln!(o, "          <frames>");
        for (name, body, f) in [(&pname, &j.parent, &j.parent_frame), (&cname, &j.child, &j.child_frame)] {
            let _ = writeln!(
                o,
                "            <PhysicalOffsetFrame name=\"{}\">\n              <socket_parent>{}</socket_parent>\n              <translation>{}</translation>\n              <orientation>{}</orientation>\n            </PhysicalOffsetFrame>",
                esc(name),
                frame_path(body),
                v3(&f.translation),
                v3(&f.orientation)
            );
        }
        let _ = writeln!(o, "          </frames>");
        if j.joint_type == JointType::Custom {
            let _ = writeln!(o, "          <SpatialTransform>");
            let names = [
                "rotation1",
                "rotation2",
                "rotation3",
                "translation1",
                "translation2",
                "translation3",
            ];
            for (k, a) in j.axes.iter().enumerate() {
                let _ = writeln!(
                    o,
                    "            <TransformAxis name=\"{}\">\n              <coordinates>{}</coordinates>\n              <axis>{}</axis>",
                    names[k],
                    esc(a.coordinate.as_deref().unwrap_or("")),
                    v3(&a.axis)
                );
                function(&mut o, &a.function, "              ");
                let _ = writeln!(o, "            </TransformAxis>");
            }
            let _ = writeln!(o, "          </SpatialTransform>");
        }
        let _ = writeln!(o, "        </{t}>");
    }
    let _ = writeln!(o, "      </objects>\n      <groups />\n    </JointSet>");
    let _ = writeln!(o, "    <ConstraintSet name=\"constraintset\">\n      <objects>");
    for c in &d.couplers {
        let _ = writeln!(o, "        <CoordinateCouplerConstraint name=\"{}\">\n          <isEnforced>true</isEnforced>\n          <coupled_coordinates_function>", esc(&c.name));
        let mut f = String::new();
        function(&mut f, &c.function, "            ");
        o.push_str(&f.replacen(" name=\"function\"", "", 1));
        let _ = writeln!(
            o,
            "          </coupled_coordinates_function>\n          <independent_coordinate_names>{}</independent_coordinate_names>\n          <dependent_coordinate_name>{}</dependent_coordinate_name>\n          <scale_factor>{}</scale_factor>\n        </CoordinateCouplerConstraint>",
            esc(&c.independent),
            esc(&c.dependent),
            num(c.scale)
        );
    }
    let _ = writeln!(o, "      </objects>\n      <groups />\n    </ConstraintSet>");
    let _ = writeln!(o, "    <MarkerSet name=\"markerset\">\n      <objects>");
    for mk in &d.markers {
        let _ = writeln!(
            o,
            "        <Marker name=\"{}\">\n          <socket_parent_frame>{}</socket_parent_frame>\n          <location>{}</location>\n          <fixed>{}</fixed>\n        </Marker>",
            esc(&mk.name),
            frame_path(&mk.body),
            v3(&mk.offset),
            mk.fixed
        );
    }
    let _ = writeln!(o, "      </objects>\n      <groups />\n    </MarkerSet>");
    let _ = writeln!(
        o,
        "    <ContactGeometrySet name=\"contactgeometryset\">\n      <objects>"
    );
    for c in &d.contacts {
        let (tag, extra) = match c.shape {
            ContactShape::Sphere { radius } | ContactShape::Point { radius } => {
                ("ContactSphere", format!("\n          <radius>{}</radius>", num(radius)))
            }
            ContactShape::HalfSpace => ("ContactHalfSpace", String::new()),
        };
        let _ = writeln!(
            o,
            "        <{tag} name=\"{}\">\n          <socket_frame>{}</socket_frame>\n          <location>{}</location>\n          <orientation>{}</orientation>{extra}\n        </{tag}>",
            esc(&c.name),
            frame_path(&c.body),
            v3(&c.location),
            v3(&c.orientation)
        );
    }
    let _ = writeln!(o, "      </objects>\n      <groups />\n    </ContactGeometrySet>");
    let _ = writeln!(o, "  </Model>\n</OpenSimDocument>");
    o
}

/// Write to a file.
pub fn write_osim(m: &Model, path: &std::path::Path) -> Result<()> {
    std::fs::write(path, to_osim_string(m)).map_err(|e| BodyError::Io(format!("{}: {e}", path.display())))
}
