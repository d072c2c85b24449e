//! Telling model outputs and virtual points apart from markers.

use std::collections::BTreeSet;

use serde::Serialize;

use super::Profile;
use crate::c3d::C3dFile;

/// A point label that is not a marker, and why it is taken as such.
#[derive(Clone, Debug, PartialEq, Eq, Serialize)]
pub struct NonMarker {
    /// As the file writes it.
    pub label: String,
    pub reason: String,
}

/// POINT parameters that list non-marker points when the file has no POINT:TYPE_GROUPS.
const POINT_SUBGROUPS: &[&str] = &[
    "ANGLES",
    "FORCES",
    "MOMENTS",
    "POWERS",
    "SCALARS",
    "REACTIONS",
    "MODELED_MARKERS",
];

/// The points a C3D file itself declares as model outputs: the labels listed in the POINT
/// subgroups (POINT:ANGLES, FORCES, MOMENTS, POWERS, MODELED_MARKERS, … — the parameters that
/// POINT:TYPE_GROUPS names, or those usual ones when it is absent).
pub fn non_marker_points(c3d: &C3dFile) -> Vec<NonMarker> {
    let mut groups: Vec<String> = POINT_SUBGROUPS.iter().map(|s| s.to_string()).collect();
    for g in c3d.strings_multi("POINT", "TYPE_GROUPS") {
        let g = g.trim().to_ascii_uppercase();
        if !g.is_empty() && !groups.contains(&g) && !matches!(g.as_str(), "LABELS" | "DESCRIPTIONS" | "UNITS") {
            groups.push(g);
        }
    }
    let mut out: Vec<NonMarker> = Vec::new();
    for g in &groups {
        if c3d.param("POINT", g).is_none() {
            continue;
        }
        let listed: BTreeSet<String> = c3d
            .strings_multi("POINT", g)
            .into_iter()
            .map(|s| s.trim().to_string())
            .collect();
        for l in &c3d.point_labels {
            if listed.contains(l.trim()) && !out.iter().any(|n| &n.label == l) {
                out.push(NonMarker {
                    label: l.clone(),
                    reason: format!("listed in POINT:{g}"),
                });
            }
        }
    }
    out
}

/// Why a label (prefix already stripped) is not a marker, judged by its name and the other
/// labels: pyCGM2/Plug-in Gait outputs, joint centres, segment-axis points, virtual points the
/// profiles list. `None`: a marker.
pub(crate) fn non_marker_by_name(label: &str, all_upper: &BTreeSet<String>, profiles: &[Profile]) -> Option<String> {
    let lower = label.trim().to_ascii_lowercase();
    if lower.contains("_cgm") {
        return Some("pyCGM2 model output (_CGM_)".into());
    }
    const OUTPUTS: &[&str] = &[
        "angles", "angle", "forces", "force", "moments", "moment", "powers", "power", "grf",
    ];
    if OUTPUTS.iter().any(|s| lower.ends_with(s)) {
        return Some("model output (angle, force, moment or power)".into());
    }
    let upper = lower.to_ascii_uppercase();
    if upper
        .split(|c: char| !c.is_ascii_alphanumeric())
        .any(|t| t.len() >= 3 && t.len() <= 5 && t.ends_with("JC"))
    {
        return Some("joint centre (…JC)".into());
    }
    // Vicon segment axes: XXXO, XXXA, XXXL, XXXP (origin, anterior, lateral, proximal)
    if upper.len() >= 4 && upper.is_ascii() && "OALP".contains(&upper[upper.len() - 1..]) {
        let stem = &upper[..upper.len() - 1];
        if ['O', 'A', 'L', 'P']
            .iter()
            .all(|c| all_upper.contains(&format!("{stem}{c}")))
        {
            return Some("segment axis point (origin/anterior/lateral/proximal)".into());
        }
    }
    profiles
        .iter()
        .find(|p| p.virtual_points.iter().any(|v| v.eq_ignore_ascii_case(label.trim())))
        .map(|p| format!("virtual point of {}", p.name))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn outputs_joint_centres_and_axes_are_not_markers() {
        let labels = [
            "PELO",
            "PELA",
            "PELL",
            "PELP",
            "LASI",
            "LTHAP",
            "LHJC",
            "R_HJC",
            "LHipAngles",
        ];
        let set: BTreeSet<String> = labels.iter().map(|s| s.to_ascii_uppercase()).collect();
        let p = super::super::builtin_profiles();
        let why = |l: &str| non_marker_by_name(l, &set, p);
        assert!(why("PELO").unwrap().contains("segment axis"));
        assert!(why("LHJC").unwrap().contains("joint centre"));
        assert!(why("R_HJC").unwrap().contains("joint centre"));
        assert!(why("LHJC_CGM_2.4").unwrap().contains("pyCGM2"));
        assert!(why("LHipAngles").unwrap().contains("model output"));
        assert!(why("MidASIS").unwrap().contains("opensim_rajagopal"));
        for m in ["LASI", "LTHAP", "RTOE", "L.Heel", "r asis", "LAL", "LTOP"] {
            assert_eq!(why(m), None, "{m}");
        }
    }
}
