//! `ExternalLoads`: the one parser of OpenSim's external-load files.

use crate::xml::{self, boolean, objects, resolve, text, Result, XmlError};
use std::path::{Path, PathBuf};

/// One OpenSim `ExternalForce`.
#[derive(Debug, Clone, PartialEq)]
pub struct ExternalForceDef {
    pub name: String,
    pub applied_to_body: String,
    pub force_expressed_in_body: String,
    pub point_expressed_in_body: String,
    /// Column prefixes (`ground_force_v` → `ground_force_vx|vy|vz`); empty = not applied.
    pub force_identifier: String,
    pub point_identifier: String,
    pub torque_identifier: String,
}

/// The one ExternalLoads parser: the enabled `ExternalForce` definitions of an OpenSim
/// `ExternalLoads` XML and its data file (`<datafile>`, resolved against the XML's folder;
/// `None` when missing or empty). gaitlab-fit's `setup::read_external_loads` also reads the
/// data.
pub fn parse_external_loads(path: &Path) -> Result<(Vec<ExternalForceDef>, Option<PathBuf>)> {
    external_loads_from_str(path, &xml::read_text(path)?)
}

/// [`parse_external_loads`] on the content `txt` of the file `path` (named in errors, never
/// opened; the data file resolves against `path`'s folder).
pub fn external_loads_from_str(path: &Path, txt: &str) -> Result<(Vec<ExternalForceDef>, Option<PathBuf>)> {
    let doc = xml::parse(path, txt)?;
    let el = xml::top(&doc);
    if el.tag_name().name() != "ExternalLoads" {
        return Err(XmlError::setup(
            path,
            el.tag_name().name(),
            "expected an <ExternalLoads> document",
        ));
    }
    let mut forces = vec![];
    for f in objects(el) {
        if f.tag_name().name() != "ExternalForce" {
            return Err(XmlError::setup(
                path,
                f.tag_name().name(),
                "only ExternalForce loads are supported",
            ));
        }
        if boolean(f, "isDisabled", false) || !boolean(f, "appliesForce", true) {
            continue;
        }
        let name = f.attribute("name").unwrap_or("").to_string();
        let g = |t: &str, d: &str| text(f, t).unwrap_or(d).to_string();
        let body = text(f, "applied_to_body")
            .ok_or_else(|| XmlError::setup(path, "applied_to_body", format!("ExternalForce '{name}' has none")))?;
        forces.push(ExternalForceDef {
            name: name.clone(),
            applied_to_body: body.to_string(),
            force_expressed_in_body: g("force_expressed_in_body", "ground"),
            point_expressed_in_body: g("point_expressed_in_body", "ground"),
            force_identifier: g("force_identifier", ""),
            point_identifier: g("point_identifier", ""),
            torque_identifier: g("torque_identifier", ""),
        });
    }
    let data_file = text(el, "datafile").map(|d| resolve(path, d));
    Ok((forces, data_file))
}
