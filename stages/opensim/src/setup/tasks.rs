//! `IKTaskSet`: the marker and coordinate tasks of the IK tool and the marker placer.

use crate::xml::{self, boolean, child, num, objects, resolve, text, Result, XmlError};
use roxmltree::Node;
use std::path::Path;

/// How an IK coordinate task gets its target (OpenSim `IKCoordinateTask::value_type`).
#[derive(Debug, Clone, PartialEq)]
pub enum ValueType {
    DefaultValue,
    ManualValue(f64),
    FromFile,
}

/// A parsed `IKCoordinateTask`.
#[derive(Debug, Clone, PartialEq)]
pub struct CoordinateTaskSpec {
    pub name: String,
    pub weight: f64,
    pub value: ValueType,
}

/// A parsed `IKMarkerTask`: model marker name and weight.
#[derive(Debug, Clone, PartialEq)]
pub struct MarkerTaskSpec {
    pub name: String,
    pub weight: f64,
}

/// A parsed `IKTaskSet` (only tasks with `apply` true).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct IkTaskSet {
    pub markers: Vec<MarkerTaskSpec>,
    pub coordinates: Vec<CoordinateTaskSpec>,
}

/// Parse an `IKTaskSet` element (inline objects, or `file="..."` relative to `file`'s folder).
pub fn parse_ik_task_set(file: &Path, n: Node) -> Result<IkTaskSet> {
    if let Some(f) = n.attribute("file") {
        return task_set_file(file, &resolve(file, f));
    }
    inline_task_set(file, n)
}

/// The `IKTaskSet` of the task-set file `p` that the setup `file` names. Its set must be
/// inline: a set that names a file again is refused (a file naming itself recursed forever).
fn task_set_file(file: &Path, p: &Path) -> Result<IkTaskSet> {
    let txt = std::fs::read_to_string(p).map_err(|e| {
        XmlError::setup(
            file,
            "IKTaskSet",
            format!("cannot read its file '{}': {e}", p.display()),
        )
    })?;
    let doc = xml::parse(p, &txt)?;
    let root = xml::top(&doc);
    let set = if root.tag_name().name() == "IKTaskSet" {
        root
    } else {
        child(root, "IKTaskSet").unwrap_or(root)
    };
    if let Some(f) = set.attribute("file") {
        return Err(XmlError::setup(
            p,
            "IKTaskSet",
            format!("names another file '{f}'; a task-set file must hold its tasks"),
        ));
    }
    inline_task_set(p, set)
}

fn inline_task_set(file: &Path, n: Node) -> Result<IkTaskSet> {
    let mut out = IkTaskSet::default();
    for t in objects(n) {
        let name = t.attribute("name").unwrap_or("").to_string();
        let apply = boolean(t, "apply", true);
        let weight = num(file, t, "weight", 1.0)?;
        if !apply {
            continue;
        }
        match t.tag_name().name() {
            "IKMarkerTask" => out.markers.push(MarkerTaskSpec { name, weight }),
            "IKCoordinateTask" => {
                let v = match text(t, "value_type").unwrap_or("default_value") {
                    "default_value" => ValueType::DefaultValue,
                    "manual_value" => ValueType::ManualValue(num(file, t, "value", 0.0)?),
                    "from_file" => ValueType::FromFile,
                    other => {
                        return Err(XmlError::setup(
                            file,
                            "value_type",
                            format!("task '{name}': unknown value_type '{other}'"),
                        ))
                    }
                };
                out.coordinates.push(CoordinateTaskSpec { name, weight, value: v });
            }
            other => {
                return Err(XmlError::setup(
                    file,
                    other,
                    format!("unknown IK task type for '{name}'"),
                ))
            }
        }
    }
    Ok(out)
}
