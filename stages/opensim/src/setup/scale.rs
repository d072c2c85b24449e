//! `ScaleTool` setups and the object files the tool reads and writes: `MeasurementSet`,
//! `ScaleSet` (manual scales; the scale set written), `MarkerSet`; `MarkerPlacer` settings.

use super::tasks::{parse_ik_task_set, IkTaskSet};
use super::tool::{optional_file, time_range};
use crate::xml::{self, boolean, child, num, nums, objects, resolve, text, Result, XmlError};
use gaitlab_body::MarkerDef;
use roxmltree::Node;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// One OpenSim `Measurement`.
#[derive(Debug, Clone, PartialEq)]
pub struct Measurement {
    pub name: String,
    pub apply: bool,
    pub marker_pairs: Vec<(String, String)>,
    /// Bodies and the axes (0 = X, 1 = Y, 2 = Z) the factor applies to.
    pub bodies: Vec<(String, Vec<usize>)>,
}

/// One manual `Scale` (segment and three factors).
#[derive(Debug, Clone, PartialEq)]
pub struct ManualScale {
    pub segment: String,
    pub factors: [f64; 3],
    pub apply: bool,
}

/// A step of `scaling_order`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ScalingStep {
    Measurements,
    ManualScale,
}

/// Everything `ModelScaler` needs: a setup's applied `ModelScaler` (with the tool's `<mass>`)
/// or the same settings from elsewhere.
#[derive(Debug, Clone, PartialEq)]
pub struct ScaleSettings {
    pub order: Vec<ScalingStep>,
    pub measurements: Vec<Measurement>,
    pub manual: Vec<ManualScale>,
    /// Static-trial window for the measurements.
    pub time_range: [f64; 2],
    pub preserve_mass_distribution: bool,
    /// Subject mass (kg); <= 0 keeps the (scaled) model mass.
    pub subject_mass: f64,
    /// Average `_r`/`_l` body factors after each measurement step (thesis); OpenSim does not,
    /// and no setup says so (false when read).
    pub symmetric: bool,
}

/// Scale factors per body (bodies not listed keep 1 1 1).
pub type ScaleFactors = BTreeMap<String, [f64; 3]>;

/// Parse a set element that may be given inline or as `file="..."`.
fn with_file_set<T>(file: &Path, n: Node, tag: &str, f: impl Fn(&Path, Node) -> Result<T>) -> Result<T> {
    if let Some(a) = n.attribute("file") {
        let p = resolve(file, a);
        let txt = xml::read_text(&p)?;
        let doc = xml::parse(&p, &txt)?;
        let top = xml::top(&doc);
        let set = if top.tag_name().name() == tag {
            top
        } else {
            child(top, tag).unwrap_or(top)
        };
        return f(&p, set);
    }
    f(file, n)
}

/// Parse a `MeasurementSet`.
pub(crate) fn parse_measurement_set(file: &Path, n: Node) -> Result<Vec<Measurement>> {
    with_file_set(file, n, "MeasurementSet", |file, n| {
        let mut out = vec![];
        for m in objects(n).into_iter().filter(|m| m.tag_name().name() == "Measurement") {
            let name = m.attribute("name").unwrap_or("").to_string();
            let mut pairs = vec![];
            if let Some(ps) = child(m, "MarkerPairSet") {
                for p in objects(ps) {
                    let mk: Vec<String> = text(p, "markers")
                        .unwrap_or("")
                        .split_whitespace()
                        .map(String::from)
                        .collect();
                    if mk.len() != 2 {
                        return Err(XmlError::setup(
                            file,
                            "markers",
                            format!("measurement '{name}': a marker pair needs 2 names"),
                        ));
                    }
                    pairs.push((mk[0].clone(), mk[1].clone()));
                }
            }
            let mut bodies = vec![];
            if let Some(bs) = child(m, "BodyScaleSet") {
                for b in objects(bs) {
                    let axes: Vec<usize> = text(b, "axes")
                        .unwrap_or("")
                        .split_whitespace()
                        .filter_map(|a| match a {
                            "X" | "x" => Some(0),
                            "Y" | "y" => Some(1),
                            "Z" | "z" => Some(2),
                            _ => None,
                        })
                        .collect();
                    bodies.push((b.attribute("name").unwrap_or("").to_string(), axes));
                }
            }
            out.push(Measurement {
                name,
                apply: boolean(m, "apply", true),
                marker_pairs: pairs,
                bodies,
            });
        }
        Ok(out)
    })
}

/// Parse a `ScaleSet` of manual scales.
pub(crate) fn parse_manual_scales(file: &Path, n: Node) -> Result<Vec<ManualScale>> {
    with_file_set(file, n, "ScaleSet", |file, n| {
        let mut out = vec![];
        for s in objects(n) {
            let seg = text(s, "segment").unwrap_or("").to_string();
            let v = nums(file, s, "scales")?.unwrap_or_default();
            if v.len() != 3 {
                return Err(XmlError::setup(
                    file,
                    "scales",
                    format!("segment '{seg}' needs 3 factors"),
                ));
            }
            out.push(ManualScale {
                segment: seg,
                factors: [v[0], v[1], v[2]],
                apply: boolean(s, "apply", true),
            });
        }
        Ok(out)
    })
}

/// Parse an OpenSim `MarkerSet` file into marker definitions (body-attached markers).
pub fn read_marker_set(path: &Path) -> Result<Vec<MarkerDef>> {
    marker_set_from_str(path, &xml::read_text(path)?)
}

/// [`read_marker_set`] on the content `txt` of the file `path` (named in errors, never opened).
pub fn marker_set_from_str(path: &Path, txt: &str) -> Result<Vec<MarkerDef>> {
    let doc = xml::parse(path, txt)?;
    let top = xml::top(&doc);
    let set = if top.tag_name().name() == "MarkerSet" {
        top
    } else {
        child(top, "MarkerSet").unwrap_or(top)
    };
    let mut out = vec![];
    for m in objects(set).into_iter().filter(|m| m.tag_name().name() == "Marker") {
        let name = m.attribute("name").unwrap_or("").to_string();
        let body = text(m, "socket_parent_frame")
            .or_else(|| text(m, "body"))
            .ok_or_else(|| XmlError::setup(path, "body", format!("marker '{name}' has no parent")))?;
        let body = body.trim_end_matches('/').rsplit('/').next().unwrap_or("").to_string();
        let loc = nums(path, m, "location")?.unwrap_or_else(|| vec![0.0; 3]);
        if loc.len() != 3 {
            return Err(XmlError::setup(
                path,
                "location",
                format!("marker '{name}' needs 3 numbers"),
            ));
        }
        out.push(MarkerDef {
            name,
            body,
            offset: nalgebra::Vector3::new(loc[0], loc[1], loc[2]),
            fixed: boolean(m, "fixed", false),
        });
    }
    Ok(out)
}

/// An OpenSim `MarkerSet` document of body-attached markers (the marker placer's
/// `output_marker_file`).
pub fn marker_set_xml(markers: &[MarkerDef]) -> String {
    let mut s = String::from("<?xml version=\"1.0\" encoding=\"UTF-8\" ?>\n<OpenSimDocument Version=\"40600\">\n\t<MarkerSet name=\"markerset\">\n\t\t<objects>\n");
    for m in markers {
        s.push_str(&format!(
            "\t\t\t<Marker name=\"{}\">\n\t\t\t\t<socket_parent_frame>/bodyset/{}</socket_parent_frame>\n\t\t\t\t<location>{} {} {}</location>\n\t\t\t\t<fixed>{}</fixed>\n\t\t\t</Marker>\n",
            m.name, m.body, m.offset.x, m.offset.y, m.offset.z, m.fixed
        ));
    }
    s.push_str("\t\t</objects>\n\t\t<groups />\n\t</MarkerSet>\n</OpenSimDocument>\n");
    s
}

/// gives the model and the static trial).
#[derive(Debug, Clone)]
pub struct ScaleSetupParts {
    /// `ModelScaler` (when applied).
    pub scaler: Option<ScaleSettings>,
    /// `MarkerPlacer` (when applied).
    pub placer: Option<PlacerParts>,
    /// `GenericModelMaker/marker_set_file`, resolved against the setup (must exist).
    pub marker_set_file: Option<PathBuf>,
}

/// `MarkerPlacer` settings of a setup.
#[derive(Debug, Clone)]
pub struct PlacerParts {
    pub tasks: IkTaskSet,
    pub time_range: [f64; 2],
    pub move_markers: bool,
    /// `coordinate_file` for `from_file` coordinate tasks, resolved against the setup.
    pub coordinate_file: Option<PathBuf>,
}

/// Read [`ScaleSetupParts`] from a `ScaleTool` setup file.
pub fn read_scale_setup_parts(setup: &Path) -> Result<ScaleSetupParts> {
    let txt = xml::read_text(setup)?;
    let doc = xml::parse(setup, &txt)?;
    scale_setup_parts(setup, xml::top(&doc))
}

/// [`read_scale_setup_parts`] on the setup's parsed `ScaleTool` element.
pub(crate) fn scale_setup_parts(setup: &Path, tool: Node) -> Result<ScaleSetupParts> {
    let mass = num(setup, tool, "mass", -1.0)?;
    let scaler = match child(tool, "ModelScaler").filter(|m| boolean(*m, "apply", true)) {
        Some(ms) => Some(ScaleSettings {
            order: scaling_order(setup, ms)?,
            measurements: match child(ms, "MeasurementSet") {
                Some(n) => parse_measurement_set(setup, n)?,
                None => vec![],
            },
            manual: match child(ms, "ScaleSet") {
                Some(n) => parse_manual_scales(setup, n)?,
                None => vec![],
            },
            time_range: time_range(setup, ms)?,
            preserve_mass_distribution: boolean(ms, "preserve_mass_distribution", false),
            subject_mass: mass,
            symmetric: false,
        }),
        None => None,
    };
    let placer = match child(tool, "MarkerPlacer").filter(|m| boolean(*m, "apply", true)) {
        Some(mp) => Some(PlacerParts {
            tasks: match child(mp, "IKTaskSet") {
                Some(n) => parse_ik_task_set(setup, n)?,
                None => IkTaskSet::default(),
            },
            time_range: time_range(setup, mp)?,
            move_markers: boolean(mp, "move_model_markers", true),
            coordinate_file: text(mp, "coordinate_file").map(|c| resolve(setup, c)),
        }),
        None => None,
    };
    let marker_set_file = match child(tool, "GenericModelMaker") {
        Some(g) => optional_file(setup, g, "marker_set_file")?,
        None => None,
    };
    Ok(ScaleSetupParts {
        scaler,
        placer,
        marker_set_file,
    })
}

/// `ModelScaler/scaling_order`.
fn scaling_order(setup: &Path, ms: Node) -> Result<Vec<ScalingStep>> {
    text(ms, "scaling_order")
        .unwrap_or("")
        .split_whitespace()
        .map(|s| match s {
            "measurements" => Ok(ScalingStep::Measurements),
            "manualScale" => Ok(ScalingStep::ManualScale),
            o => Err(XmlError::setup(
                setup,
                "scaling_order",
                format!("unknown step '{o}' (expected measurements or manualScale)"),
            )),
        })
        .collect()
}

/// Format like C++ `ostream << double` with precision 6 (`%g`), as OpenSim prints scale sets.
pub fn format_g6(v: f64) -> String {
    if v == 0.0 {
        return "0".into();
    }
    let exp = v.abs().log10().floor() as i32;
    if !(-5..6).contains(&exp) {
        let s = format!("{:.5e}", v);
        // trim mantissa zeros: 1.50000e7 -> 1.5e+07
        let (m, e) = s.split_once('e').unwrap();
        let m = if m.contains('.') {
            m.trim_end_matches('0').trim_end_matches('.')
        } else {
            m
        };
        let e: i32 = e.parse().unwrap();
        return format!("{m}e{}{:02}", if e < 0 { '-' } else { '+' }, e.abs());
    }
    let mut decimals = (5 - exp).max(0) as usize;
    // rounding may carry into the next power of ten (9.999996 -> 10.0000): one decimal less
    if format!("{:.*}", decimals, v.abs()).parse::<f64>().unwrap_or(0.0) >= 10f64.powi(exp + 1) && decimals > 0 {
        decimals -= 1;
    }
    let s = format!("{:.*}", decimals, v);
    if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        s
    }
}

/// OpenSim `ScaleSet` XML for the given segments (in order) and factors.
pub fn scale_set_xml(segments: &[String], sf: &ScaleFactors) -> String {
    let mut s = String::from("<?xml version=\"1.0\" encoding=\"UTF-8\" ?>\n<OpenSimDocument Version=\"40600\">\n\t<ScaleSet name=\"ScaleSet\">\n\t\t<objects>\n");
    for seg in segments {
        let f = sf.get(seg).copied().unwrap_or([1.0; 3]);
        s.push_str(&format!(
            "\t\t\t<Scale>\n\t\t\t\t<scales> {} {} {}</scales>\n\t\t\t\t<segment>{}</segment>\n\t\t\t\t<apply>true</apply>\n\t\t\t</Scale>\n",
            format_g6(f[0]),
            format_g6(f[1]),
            format_g6(f[2]),
            seg
        ));
    }
    s.push_str("\t\t</objects>\n\t\t<groups />\n\t</ScaleSet>\n</OpenSimDocument>\n");
    s
}

/// Read an OpenSim `ScaleSet` XML file: (segment, factors) in file order.
pub fn read_scale_set(path: &Path) -> Result<Vec<(String, [f64; 3])>> {
    scale_set_from_str(path, &xml::read_text(path)?)
}

/// [`read_scale_set`] on the content `txt` of the file `path` (named in errors, never opened).
pub fn scale_set_from_str(path: &Path, txt: &str) -> Result<Vec<(String, [f64; 3])>> {
    let doc = xml::parse(path, txt)?;
    let top = xml::top(&doc);
    let set = if top.tag_name().name() == "ScaleSet" {
        top
    } else {
        xml::child(top, "ScaleSet").unwrap_or(top)
    };
    let mut out = vec![];
    for s in xml::objects(set) {
        let seg = xml::text(s, "segment").unwrap_or("").to_string();
        let v = xml::nums(path, s, "scales")?.unwrap_or_default();
        if v.len() != 3 {
            return Err(XmlError::setup(
                path,
                "scales",
                format!("segment '{seg}': needs 3 numbers"),
            ));
        }
        out.push((seg, [v[0], v[1], v[2]]));
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    #[test]
    fn g6_formatting() {
        assert_eq!(format_g6(1.0), "1");
        assert_eq!(format_g6(1.0245770378331935), "1.02458");
        assert_eq!(format_g6(0.98852300), "0.988523");
        assert_eq!(format_g6(1.14724), "1.14724");
        assert_eq!(format_g6(12.5), "12.5");
        assert_eq!(format_g6(9.9999996), "10");
        assert_eq!(format_g6(0.0012345678), "0.00123457");
    }
}
