//! Entry points for the CLI: `info_json`/`info_text`, markers for a motion (loading a model
//! from a spec is `gaitlab_opensim::load_model`).

use crate::error::{BodyError, Result};
use crate::kinematics::{forward_kinematics, marker_positions};
use crate::model::*;
use crate::workspace::Workspace;
use nalgebra::Vector3;
use serde_json::json;

impl Model {
    /// Machine-readable summary.
    pub fn info_json(&self) -> serde_json::Value {
        let d = self.def();
        let coords: Vec<_> = self
            .coords
            .iter()
            .map(|c| {
                let kind = match &c.kind {
                    CoordKind::Free(g) => json!({"type": "dof", "index": g}),
                    CoordKind::Locked(v) => json!({"type": "locked", "value": v}),
                    CoordKind::Coupled { independent, scale, .. } => {
                        json!({"type": "coupled", "independent": self.coords[*independent].def.name, "scale": scale})
                    }
                };
                json!({
                    "name": c.def.name,
                    "joint": d.joints[c.joint].name,
                    "motion": format!("{:?}", c.def.motion).to_lowercase(),
                    "range": [c.def.range[0], c.def.range[1]],
                    "default": c.def.default_value,
                    "clamped": c.def.clamped,
                    "kind": kind,
                })
            })
            .collect();
        json!({
            "name": d.name,
            "total_mass": self.total_mass(),
            "dof": self.ndof(),
            "n_coordinates": self.n_coordinates(),
            "gravity": [d.gravity.x, d.gravity.y, d.gravity.z],
            "dof_names": self.dof_names(),
            "bodies": d.bodies.iter().map(|b| json!({
                "name": b.name, "mass": b.mass, "com": [b.com.x, b.com.y, b.com.z],
                "inertia": crate::spatial::inertia_to6(&b.inertia),
            })).collect::<Vec<_>>(),
            "joints": d.joints.iter().map(|j| json!({
                "name": j.name, "type": j.joint_type.osim_name(), "parent": j.parent, "child": j.child,
                "coordinates": j.coordinates.iter().map(|c| c.name.clone()).collect::<Vec<_>>(),
            })).collect::<Vec<_>>(),
            "coordinates": coords,
            "markers": d.markers.iter().map(|m| json!({
                "name": m.name, "body": m.body, "offset": [m.offset.x, m.offset.y, m.offset.z], "fixed": m.fixed,
            })).collect::<Vec<_>>(),
            "contacts": d.contacts.iter().map(|c| json!({"name": c.name, "body": c.body, "shape": format!("{:?}", c.shape)})).collect::<Vec<_>>(),
            "notes": d.notes,
        })
    }

    /// Human-readable summary.
    pub fn info_text(&self) -> String {
        let d = self.def();
        let mut s = format!(
            "model {}: {} bodies, {} joints, {} coordinates ({} DOF), {} markers, {} contact slots, mass {:.3} kg\n",
            d.name,
            d.bodies.len(),
            d.joints.len(),
            self.n_coordinates(),
            self.ndof(),
            d.markers.len(),
            d.contacts.len(),
            self.total_mass()
        );
        for (i, j) in d.joints.iter().enumerate() {
            s += &format!(
                "  {:<22} {:<14} {} -> {} ({:.3} kg)\n",
                j.name,
                j.joint_type.osim_name(),
                j.parent,
                j.child,
                d.bodies[i].mass
            );
            for c in &j.coordinates {
                let ci = self.coord_index[&c.name];
                let k = match &self.coords[ci].kind {
                    CoordKind::Free(g) => format!("dof {g}"),
                    CoordKind::Locked(v) => format!("locked at {v}"),
                    CoordKind::Coupled { independent, .. } => {
                        format!("coupled to {}", self.coords[*independent].def.name)
                    }
                };
                let (lo, hi, u) = if c.motion == MotionType::Translational {
                    (c.range[0], c.range[1], "m")
                } else {
                    (c.range[0].to_degrees(), c.range[1].to_degrees(), "deg")
                };
                s += &format!("      {:<22} [{:9.3}, {:9.3}] {u:<3} {k}\n", c.name, lo, hi);
            }
        }
        s
    }
}

/// Marker trajectories computed from a coordinate motion.
#[derive(Debug, Clone, PartialEq)]
pub struct MarkerRows {
    pub marker_names: Vec<String>,
    /// One row per input row: x, y, z of every marker (ground frame, m).
    pub rows: Vec<Vec<f64>>,
    /// Generalised coordinates not found among the columns (held at their default).
    pub missing_coordinates: Vec<String>,
    /// Columns not used (time, unknown names, locked or coupled coordinates).
    pub ignored_columns: Vec<String>,
}

/// Column name → coordinate name: accepts `hip_flexion_r` and OpenSim state paths
/// `/jointset/hip_r/hip_flexion_r/value`.
fn coordinate_of_column(c: &str) -> &str {
    let parts: Vec<&str> = c.split('/').filter(|p| !p.is_empty()).collect();
    match parts.as_slice() {
        [.., name, "value"] => name,
        [.., name] => name,
        [] => c,
    }
}

/// Marker positions for every row of a coordinate table (`names` = column names, rows in
/// degrees for rotational coordinates when `in_degrees`). Unknown columns are ignored.
pub fn model_markers_for_motion(
    model: &Model,
    names: &[String],
    in_degrees: bool,
    rows: &[Vec<f64>],
) -> Result<MarkerRows> {
    let mut map: Vec<Option<(usize, bool)>> = vec![];
    let mut seen = vec![false; model.ndof()];
    let mut ignored = vec![];
    for n in names {
        let cn = coordinate_of_column(n);
        match model.dof_index(cn) {
            Some(g) => {
                let c = model.coordinate(model.gen_coordinate(g));
                seen[g] = true;
                map.push(Some((g, in_degrees && c.def.motion != MotionType::Translational)));
            }
            None => {
                ignored.push(n.clone());
                map.push(None);
            }
        }
    }
    if !seen.iter().any(|s| *s) {
        return Err(BodyError::Input(
            "no column matches a generalised coordinate of the model".into(),
        ));
    }
    let missing = (0..model.ndof())
        .filter(|g| !seen[*g])
        .map(|g| model.dof_names()[g].to_string())
        .collect();
    let mut ws = Workspace::<f64>::new(model);
    let mut q = model.default_q();
    let mut mk = vec![Vector3::zeros(); model.n_markers()];
    let mut out = Vec::with_capacity(rows.len());
    for (r, row) in rows.iter().enumerate() {
        if row.len() != names.len() {
            return Err(BodyError::Input(format!(
                "row {r} has {} values, expected {}",
                row.len(),
                names.len()
            )));
        }
        for (k, m) in map.iter().enumerate() {
            if let Some((g, deg)) = m {
                q[*g] = if *deg { row[k].to_radians() } else { row[k] };
            }
        }
        forward_kinematics(model, &mut ws, &q);
        marker_positions(model, &ws, &mut mk);
        out.push(mk.iter().flat_map(|p| [p.x, p.y, p.z]).collect());
    }
    Ok(MarkerRows {
        marker_names: model.marker_names().iter().map(|s| s.to_string()).collect(),
        rows: out,
        missing_coordinates: missing,
        ignored_columns: ignored,
    })
}
