//! Foot-unit layouts and contact parameters, read from TOML (`data/contact/`, compiled in).
//!
//! A layout ([`FootLayout`]) lists the spring-damper units of one foot: their group, the body
//! they ride on ([`Segment`]) and their position in that body's frame for the **right** foot,
//! unscaled; the left foot mirrors z (METHODS §3.3: left and right share parameters). Groups
//! carry the bounds and initial guesses of K, c, µ and y0 ([`ParamRange`]). The crutch-tip
//! parameters are [`CrutchTipSpec`] (`crutch_tip.toml`). The file format and the shipped files
//! are described in `data/contact/README.md`.
//!
//! Every error is one line naming the file and the item ([`LayoutError`]).
//!
//! - [`geometry`]: the feet's bounding boxes (units must lie inside);
//! - [`kinematics`]: unit positions and velocities from `gaitlab_body`, and the foot wrench.

mod crutch;
pub mod geometry;
pub mod kinematics;
mod parse;

pub use crutch::CrutchTipSpec;
pub use geometry::{FootBox, FootGeometry};

use crate::spring_damper::{Segment, UnitParams};
use nalgebra::Vector3;

/// Layouts shipped in `data/contact/`: (name, TOML text).
const BUILTIN: [(&str, &str); 2] = [
    (
        "foot16_6groups",
        include_str!("../../../../data/contact/foot16_6groups.toml"),
    ),
    (
        "foot10_4groups",
        include_str!("../../../../data/contact/foot10_4groups.toml"),
    ),
];

/// The shipped crutch-tip parameter file.
const CRUTCH_TIP: &str = include_str!("../../../../data/contact/crutch_tip.toml");

/// A layout or parameter file that cannot be used: one line naming the file and the item.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct LayoutError(pub String);

impl std::fmt::Display for LayoutError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for LayoutError {}

/// Initial guess and bounds of a calibrated parameter (`lower ≤ initial ≤ upper`; equal bounds
/// fix it).
#[derive(Debug, Clone, Copy, PartialEq, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ParamRange {
    pub initial: f64,
    pub lower: f64,
    pub upper: f64,
}

/// Foot side; the layouts are written for the right foot.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Side {
    Right,
    Left,
}

impl Side {
    /// Body-name suffix of the side (`"r"`, `"l"`).
    pub fn suffix(self) -> &'static str {
        match self {
            Side::Right => "r",
            Side::Left => "l",
        }
    }
}

/// Per-axis scale factors of the two foot bodies (a subject's model scaling).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FootScales {
    pub hindfoot: [f64; 3],
    pub forefoot: [f64; 3],
}

impl Default for FootScales {
    fn default() -> Self {
        FootScales {
            hindfoot: [1.0; 3],
            forefoot: [1.0; 3],
        }
    }
}

impl FootScales {
    /// The factors of `segment`'s body.
    pub fn of(&self, segment: Segment) -> [f64; 3] {
        match segment {
            Segment::Hindfoot => self.hindfoot,
            Segment::Forefoot => self.forefoot,
        }
    }
}

/// A group of units sharing parameters.
#[derive(Debug, Clone, PartialEq)]
pub struct Group {
    /// Group number in the file (1-based in the shipped files).
    pub id: u32,
    pub segment: Segment,
    pub stiffness_n_per_m: ParamRange,
    pub damping_s_per_m: ParamRange,
    pub friction_coefficient: ParamRange,
    pub resting_length_m: ParamRange,
}

impl Group {
    /// The group's initial guesses as unit parameters.
    pub fn initial_params(&self) -> UnitParams<f64> {
        UnitParams {
            stiffness_n_per_m: self.stiffness_n_per_m.initial,
            damping_s_per_m: self.damping_s_per_m.initial,
            friction_coefficient: self.friction_coefficient.initial,
            resting_length_m: self.resting_length_m.initial,
        }
    }
}

/// One unit: its group (index into [`FootLayout::groups`]), body and right-foot position (m).
#[derive(Debug, Clone, PartialEq)]
pub struct Unit {
    pub group: usize,
    pub segment: Segment,
    pub position_m: Vector3<f64>,
}

/// A validated foot layout.
#[derive(Debug, Clone, PartialEq)]
pub struct FootLayout {
    pub name: String,
    pub description: String,
    pub groups: Vec<Group>,
    pub units: Vec<Unit>,
}

impl FootLayout {
    /// Names of the shipped layouts.
    pub fn builtin_names() -> Vec<&'static str> {
        BUILTIN.iter().map(|(n, _)| *n).collect()
    }

    /// A shipped layout by name (checked against the built-in model's feet).
    pub fn builtin(name: &str) -> Result<Self, LayoutError> {
        match BUILTIN.iter().find(|(n, _)| *n == name) {
            Some((n, text)) => Self::from_toml_str(text, &format!("data/contact/{n}.toml"), &FootGeometry::builtin()),
            None => Err(LayoutError(format!(
                "unknown foot-contact layout '{name}' (known: {})",
                Self::builtin_names().join(", ")
            ))),
        }
    }

    /// Read a layout file; its `name` must be the file stem.
    pub fn from_file(path: &std::path::Path, geometry: &FootGeometry) -> Result<Self, LayoutError> {
        let file = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|e| LayoutError(format!("{file}: cannot read: {e}")))?;
        let layout = Self::from_toml_str(&text, &file, geometry)?;
        let stem = path.file_stem().and_then(|s| s.to_str()).unwrap_or_default();
        if layout.name != stem {
            return Err(LayoutError(format!(
                "{file}: name '{}' is not the file name '{stem}'",
                layout.name
            )));
        }
        Ok(layout)
    }

    /// Parse and validate layout TOML; `file` names it in error messages.
    pub fn from_toml_str(text: &str, file: &str, geometry: &FootGeometry) -> Result<Self, LayoutError> {
        parse::layout(text, file, geometry)
    }

    /// Number of units.
    pub fn n_units(&self) -> usize {
        self.units.len()
    }

    /// Body-frame position (m) of unit `i` on `side`, scaled by the body's per-axis factors.
    pub fn unit_position_m(&self, i: usize, side: Side, scales: &FootScales) -> Vector3<f64> {
        let u = &self.units[i];
        let s = scales.of(u.segment);
        let z = if side == Side::Left {
            -u.position_m.z
        } else {
            u.position_m.z
        };
        Vector3::new(u.position_m.x * s[0], u.position_m.y * s[1], z * s[2])
    }

    /// All units' body-frame positions (m) on `side`, scaled.
    pub fn unit_positions_m(&self, side: Side, scales: &FootScales) -> Vec<Vector3<f64>> {
        (0..self.units.len())
            .map(|i| self.unit_position_m(i, side, scales))
            .collect()
    }

    /// Per-unit parameters from per-group ones (`group_params[g]` for [`FootLayout::groups`]`[g]`).
    pub fn unit_params<T: Copy>(&self, group_params: &[UnitParams<T>]) -> Vec<UnitParams<T>> {
        assert_eq!(group_params.len(), self.groups.len(), "one parameter set per group");
        self.units.iter().map(|u| group_params[u.group]).collect()
    }

    /// Per-unit initial guesses.
    pub fn initial_unit_params(&self) -> Vec<UnitParams<f64>> {
        let g: Vec<_> = self.groups.iter().map(Group::initial_params).collect();
        self.unit_params(&g)
    }
}

impl CrutchTipSpec {
    /// The shipped `data/contact/crutch_tip.toml`.
    pub fn builtin() -> Result<Self, LayoutError> {
        Self::from_toml_str(CRUTCH_TIP, "data/contact/crutch_tip.toml")
    }
}
