//! Writing a scaled / marker-placed model as `.osim` by editing the generic model's XML text
//! (everything this crate does not model — muscles, geometry, wrap objects — is kept), the
//! way OpenSim's `Model::scale` + `print` changes it:
//!
//! * `Body`: `mass`, `mass_center`, `inertia` (4.x) or `inertia_xx..yz` (3.x) from the def;
//! * `PhysicalOffsetFrame` `translation` (4.x) and joint `location_in_parent` / `location`
//!   (3.x) times the factors of the body the frame is on;
//! * translation `TransformAxis` functions that are not a pure DOF wrapped in a
//!   `MultiplierFunction` (or its `scale` multiplied);
//! * `PathPoint` / `ConditionalPathPoint` locations times their body's factors (muscle
//!   fibre/tendon lengths are NOT rescaled);
//! * the `MarkerSet` rewritten from the def (placed markers, unused ones deleted);
//! * the `Model` name set to `name`.
//!
//! Also lists the model's physical frames in OpenSim component order (for the `ScaleSet`).

use crate::setup::ScaleFactors;
use crate::xml::{Result, XmlError};
use gaitlab_body::{ModelDef, GROUND};
use nalgebra::Vector3;
use roxmltree::{Document, Node};
use std::collections::HashMap;
use std::path::Path;

/// Scale factor applied to a translation function on `axis` of a body scaled by `s`
/// (`SpatialTransform::scale`).
pub fn axis_factor(axis: &Vector3<f64>, s: [f64; 3]) -> f64 {
    axis.x.abs() * s[0] + axis.y.abs() * s[1] + axis.z.abs() * s[2]
}

fn last(path: &str) -> &str {
    path.trim().trim_end_matches('/').rsplit('/').next().unwrap_or("")
}

fn child<'a, 'i>(n: Node<'a, 'i>, tag: &str) -> Option<Node<'a, 'i>> {
    n.children().find(|c| c.is_element() && c.tag_name().name() == tag)
}

fn text_range(n: Node) -> Option<std::ops::Range<usize>> {
    n.first_child().filter(|c| c.is_text()).map(|c| c.range())
}

fn fmt3(v: [f64; 3]) -> String {
    format!("{} {} {}", v[0], v[1], v[2])
}

fn nums(s: &str) -> Vec<f64> {
    s.split_whitespace().filter_map(|t| t.parse().ok()).collect()
}

/// Names of all physical frames in OpenSim component order (ground, bodies, offset frames in
/// document order) — the segments of the `ScaleSet` OpenSim writes.
pub fn physical_frames(xml: &str) -> Vec<String> {
    let Ok(doc) = Document::parse(xml) else { return vec![] };
    let mut out = vec![GROUND.to_string()];
    for n in doc.descendants().filter(|n| n.is_element()) {
        match n.tag_name().name() {
            "Body" => {
                let nm = n.attribute("name").unwrap_or("");
                if nm != GROUND {
                    out.push(nm.to_string());
                }
            }
            "PhysicalOffsetFrame" => out.push(n.attribute("name").unwrap_or("").to_string()),
            _ => {}
        }
    }
    out
}

struct Edits(Vec<(std::ops::Range<usize>, String)>);
impl Edits {
    fn set_text(&mut self, n: Node, v: String) {
        match text_range(n) {
            Some(r) => self.0.push((r, format!(" {v} "))),
            None => {
                // empty element <x/> or <x></x>: replace the whole element
                let tag = n.tag_name().name();
                self.0.push((n.range(), format!("<{tag}> {v} </{tag}>")));
            }
        }
    }
}

/// The edits of one `CustomJoint`: 3.x joint locations, translation functions wrapped in (or
/// their `MultiplierFunction` scaled by) the parent body's factor along their axis.
fn custom_joint_edits(
    n: Node,
    generic_xml: &str,
    factors: &dyn Fn(&str) -> [f64; 3],
    base_body: &dyn Fn(&str) -> String,
    ed: &mut Edits,
) {
    // parent base body: 4.x socket_parent_frame; 3.x parent_body
    let pbody = if let Some(p) = child(n, "socket_parent_frame").and_then(|p| p.text()) {
        base_body(last(p))
    } else {
        child(n, "parent_body")
            .and_then(|p| p.text())
            .map(|p| last(p).to_string())
            .unwrap_or_else(|| GROUND.into())
    };
    let s = factors(&pbody);
    // 3.x joint locations
    if child(n, "socket_parent_frame").is_none() {
        if let Some(l) = child(n, "location_in_parent") {
            let v = nums(l.text().unwrap_or(""));
            if v.len() == 3 {
                ed.set_text(l, fmt3([v[0] * s[0], v[1] * s[1], v[2] * s[2]]));
            }
        }
        let cb = n
            .ancestors()
            .find(|a| a.tag_name().name() == "Body")
            .and_then(|b| b.attribute("name"))
            .unwrap_or("");
        let sc = factors(cb);
        if let Some(l) = child(n, "location") {
            let v = nums(l.text().unwrap_or(""));
            if v.len() == 3 {
                ed.set_text(l, fmt3([v[0] * sc[0], v[1] * sc[1], v[2] * sc[2]]));
            }
        }
    }
    let Some(st) = child(n, "SpatialTransform") else {
        return;
    };
    for ta in st
        .children()
        .filter(|c| c.is_element() && c.tag_name().name() == "TransformAxis")
    {
        let nm = ta.attribute("name").unwrap_or("");
        if !nm.starts_with("translation") {
            continue;
        }
        let axis = nums(child(ta, "axis").and_then(|a| a.text()).unwrap_or("1 0 0"));
        let axis = if axis.len() == 3 {
            Vector3::new(axis[0], axis[1], axis[2])
        } else {
            Vector3::x()
        };
        let Some(f) = ta
            .children()
            .find(|c| c.is_element() && !matches!(c.tag_name().name(), "coordinates" | "axis"))
        else {
            continue;
        };
        let fnode = if f.tag_name().name() == "function" {
            f.children().find(|c| c.is_element())
        } else {
            Some(f)
        };
        let Some(fnode) = fnode else { continue };
        let tag = fnode.tag_name().name();
        if tag == "LinearFunction" {
            let c = nums(child(fnode, "coefficients").and_then(|c| c.text()).unwrap_or("1 0"));
            if c.len() == 2 && c[0] == 1.0 && c[1] == 0.0 {
                continue;
            }
        }
        let k = axis_factor(&axis, s);
        if tag == "MultiplierFunction" {
            if let Some(sc) = child(fnode, "scale") {
                let old = sc.text().unwrap_or("1").trim().parse::<f64>().unwrap_or(1.0);
                ed.set_text(sc, format!("{}", old * k));
            }
            continue;
        }
        let inner = &generic_xml[fnode.range()];
        ed.0.push((fnode.range(), format!("<MultiplierFunction name=\"function\"><function>{inner}</function><scale>{k}</scale></MultiplierFunction>")));
    }
}

/// `generic_xml` with the edits applied.
fn apply_edits(generic_xml: &str, mut edits: Vec<(std::ops::Range<usize>, String)>) -> String {
    // nested edits: a MultiplierFunction wrap contains no other edit; Body/MarkerSet edits
    // are disjoint. Drop edits inside a replaced range (the replacement used the original).
    edits.sort_by_key(|(r, _)| (r.start, std::cmp::Reverse(r.end)));
    let mut kept: Vec<(std::ops::Range<usize>, String)> = vec![];
    for (r, s) in edits {
        if let Some((lr, _)) = kept.last() {
            if r.start < lr.end {
                continue;
            }
        }
        kept.push((r, s));
    }
    let mut out = String::with_capacity(generic_xml.len() + 4096);
    let mut pos = 0;
    for (r, s) in kept {
        out.push_str(&generic_xml[pos..r.start]);
        out.push_str(&s);
        pos = r.end;
    }
    out.push_str(&generic_xml[pos..]);
    out
}

/// Write the scaled model. `generic_xml`: the generic model's text; `def`: the scaled and
/// placed description; `sf`: the body scale factors used.
pub fn scaled_osim_xml(generic_xml: &str, def: &ModelDef, sf: &ScaleFactors, name: &str, src: &Path) -> Result<String> {
    let doc = Document::parse(generic_xml).map_err(|e| XmlError::model(src, e))?;
    let root = doc.root_element();
    let model = if root.tag_name().name() == "Model" {
        root
    } else {
        child(root, "Model").ok_or_else(|| XmlError::model(src, "no <Model>"))?
    };
    let factors = |b: &str| -> [f64; 3] { sf.get(b).copied().unwrap_or([1.0; 3]) };
    let bodies: HashMap<&str, &gaitlab_body::BodyDef> = def.bodies.iter().map(|b| (b.name.as_str(), b)).collect();
    // frame name -> parent (frames are looked up by name; OpenSim names are local but the
    // standard models reuse names only for frames on the same body)
    let mut frame_parent: HashMap<String, String> = HashMap::new();
    for f in doc
        .descendants()
        .filter(|n| n.is_element() && n.tag_name().name() == "PhysicalOffsetFrame")
    {
        if let Some(p) = child(f, "socket_parent").and_then(|p| p.text()) {
            frame_parent
                .entry(f.attribute("name").unwrap_or("").to_string())
                .or_insert_with(|| last(p).to_string());
        }
    }
    let base_body = |frame: &str| -> String {
        let mut cur = frame.to_string();
        for _ in 0..16 {
            if cur == GROUND || bodies.contains_key(cur.as_str()) {
                return cur;
            }
            match frame_parent.get(&cur) {
                Some(p) => cur = p.clone(),
                None => return cur,
            }
        }
        cur
    };
    let mut ed = Edits(vec![]);
    // model name
    if let Some(a) = model.attributes().find(|a| a.name() == "name") {
        ed.0.push((a.range_value(), name.to_string()));
    }
    for n in model.descendants().filter(|n| n.is_element()) {
        match n.tag_name().name() {
            "Body" => {
                let Some(b) = bodies.get(n.attribute("name").unwrap_or("")) else {
                    continue;
                };
                if let Some(m) = child(n, "mass") {
                    ed.set_text(m, format!("{}", b.mass));
                }
                if let Some(m) = child(n, "mass_center") {
                    ed.set_text(m, fmt3([b.com.x, b.com.y, b.com.z]));
                }
                let i = &b.inertia;
                if let Some(m) = child(n, "inertia") {
                    ed.set_text(
                        m,
                        format!(
                            "{} {} {} {} {} {}",
                            i[(0, 0)],
                            i[(1, 1)],
                            i[(2, 2)],
                            i[(0, 1)],
                            i[(0, 2)],
                            i[(1, 2)]
                        ),
                    );
                } else {
                    for (tag, v) in [
                        ("inertia_xx", i[(0, 0)]),
                        ("inertia_yy", i[(1, 1)]),
                        ("inertia_zz", i[(2, 2)]),
                        ("inertia_xy", i[(0, 1)]),
                        ("inertia_xz", i[(0, 2)]),
                        ("inertia_yz", i[(1, 2)]),
                    ] {
                        if let Some(m) = child(n, tag) {
                            ed.set_text(m, format!("{v}"));
                        }
                    }
                }
            }
            "PhysicalOffsetFrame" => {
                let Some(t) = child(n, "translation") else { continue };
                let parent = child(n, "socket_parent")
                    .and_then(|p| p.text())
                    .map(last)
                    .unwrap_or(GROUND);
                let s = factors(&base_body(parent));
                let v = nums(t.text().unwrap_or(""));
                if v.len() == 3 {
                    ed.set_text(t, fmt3([v[0] * s[0], v[1] * s[1], v[2] * s[2]]));
                }
            }
            "PathPoint" | "ConditionalPathPoint" => {
                let Some(t) = child(n, "location") else { continue };
                let parent = child(n, "socket_parent_frame")
                    .and_then(|p| p.text())
                    .or_else(|| child(n, "body").and_then(|p| p.text()))
                    .map(last)
                    .unwrap_or(GROUND);
                let s = factors(&base_body(parent));
                let v = nums(t.text().unwrap_or(""));
                if v.len() == 3 {
                    ed.set_text(t, fmt3([v[0] * s[0], v[1] * s[1], v[2] * s[2]]));
                }
            }
            "CustomJoint" => custom_joint_edits(n, generic_xml, &factors, &base_body, &mut ed),
            "MarkerSet" => {
                if n.parent().map(|p| p.tag_name().name()) != Some(model.tag_name().name()) {
                    continue;
                }
                let mut s = String::from("<MarkerSet name=\"markerset\">\n\t\t\t<objects>\n");
                let v4 = child(model, "JointSet").is_some();
                for m in &def.markers {
                    let parent = if v4 {
                        format!(
                            "<socket_parent_frame>{}</socket_parent_frame>",
                            if m.body == GROUND {
                                "/ground".to_string()
                            } else {
                                format!("/bodyset/{}", m.body)
                            }
                        )
                    } else {
                        format!("<body>{}</body>", m.body)
                    };
                    s.push_str(&format!(
                        "\t\t\t\t<Marker name=\"{}\">\n\t\t\t\t\t{}\n\t\t\t\t\t<location>{}</location>\n\t\t\t\t\t<fixed>{}</fixed>\n\t\t\t\t</Marker>\n",
                        m.name,
                        parent,
                        fmt3([m.offset.x, m.offset.y, m.offset.z]),
                        m.fixed
                    ));
                }
                s.push_str("\t\t\t</objects>\n\t\t\t<groups />\n\t\t</MarkerSet>");
                ed.0.push((n.range(), s));
            }
            _ => {}
        }
    }
    Ok(apply_edits(generic_xml, ed.0))
}
