//! Which curves the report plots and in which order, and the names it prints for coordinates
//! and walking modes.

use crate::config::{MotionType, ReportConfig, Side};
use crate::params::CurveKind;

/// Coordinates (without side suffix) in clinical order; the first 17 are plotted by default.
pub(super) const CLINICAL_ORDER: [&str; 20] = [
    "pelvis_tilt",
    "pelvis_list",
    "pelvis_rotation",
    "hip_flexion",
    "hip_adduction",
    "hip_rotation",
    "knee_angle",
    "ankle_angle",
    "subtalar_angle",
    "lumbar_extension",
    "lumbar_bending",
    "lumbar_rotation",
    "arm_flex",
    "arm_add",
    "arm_rot",
    "elbow_flex",
    "pro_sup",
    "foot_progression",
    "mtp_angle",
    "wrist_flex",
];

/// A curve or coordinate key without `_moment` and side suffix (`hip_flexion_r_moment` →
/// `hip_flexion`).
pub(super) fn base_key(k: &str) -> String {
    let k = k.strip_suffix("_moment").unwrap_or(k);
    k.strip_suffix("_r")
        .or_else(|| k.strip_suffix("_l"))
        .unwrap_or(k)
        .to_string()
}

/// Sort key of a curve: forces feet before crutches, each vertical, AP, ML; other curves in
/// clinical order (unlisted ones after, shorter names first); left before right.
pub(super) fn order_of(key: &str, kind: CurveKind) -> (usize, usize, u8) {
    let side = Side::of_name(key);
    let s = match side {
        Side::Left => 0,
        Side::Right => 1,
        Side::None => 0,
    };
    if kind == CurveKind::Force {
        let el = if key.contains("crutch") { 1 } else { 0 };
        let comp = if key.ends_with("vertical") {
            0
        } else if key.ends_with(".ap") {
            1
        } else {
            2
        };
        return (el * 3 + comp, 0, s);
    }
    let b = base_key(key);
    (CLINICAL_ORDER.iter().position(|c| *c == b).unwrap_or(99), b.len(), s)
}

/// Whether the report plots a curve: the configured ones, or by default the clinical angles and
/// torques (no translations or `_force` columns) and the forces except the crutches' ML component.
pub(super) fn wanted_curve(cfg: &ReportConfig, key: &str, kind: CurveKind) -> bool {
    if cfg.curves.is_empty() {
        let b = base_key(key);
        match kind {
            CurveKind::Force => !key.ends_with("crutch.ml"),
            _ => {
                !(key.ends_with("_tx") || key.ends_with("_ty") || key.ends_with("_tz") || key.ends_with("_force"))
                    && CLINICAL_ORDER[..17].contains(&b.as_str())
            }
        }
    } else {
        cfg.curves.iter().any(|c| c == key)
    }
}

/// Walking mode as printed in the patient block.
pub(super) fn motion_label(m: MotionType) -> &'static str {
    match m {
        MotionType::Normal => "normal",
        MotionType::Crutch => "crutches",
        MotionType::CrutchOrthosis => "crutches + orthoses",
        MotionType::CrutchOrthosisSci => "crutches + orthoses (SCI)",
    }
}

/// A base key as a label: underscores to spaces, first letter upper case.
pub(super) fn pretty_base(b: &str) -> String {
    let mut s = b.replace('_', " ");
    if let Some(f) = s.get_mut(0..1) {
        f.make_ascii_uppercase();
    }
    s
}
