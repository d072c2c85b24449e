//! Configuration of the parameters (`[parameters]`) and of the report (`[report]`).
//!
//! Every struct deserialises with defaults for missing keys and rejects unknown keys, so the
//! pipeline can expose them as TOML tables as they are.

use serde::{Deserialize, Serialize};

use crate::ReportError;

/// How the subject walked in a trial; it picks the parameter set and the cycle start event
/// (METHODS §1.9).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum MotionType {
    /// Normal walking, barefoot or with shoes.
    Normal,
    /// Crutch walking (healthy subject, four-point non-alternating).
    Crutch,
    /// Crutches and orthoses, healthy subject.
    CrutchOrthosis,
    /// Crutches (or a walker) and orthoses, subject with spinal cord injury.
    CrutchOrthosisSci,
}

impl MotionType {
    pub fn uses_crutches(self) -> bool {
        !matches!(self, MotionType::Normal)
    }
    pub fn as_str(self) -> &'static str {
        match self {
            MotionType::Normal => "normal",
            MotionType::Crutch => "crutch",
            MotionType::CrutchOrthosis => "crutch_orthosis",
            MotionType::CrutchOrthosisSci => "crutch_orthosis_sci",
        }
    }
}

/// The element an event belongs to.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Element {
    Foot,
    Crutch,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Side {
    Left,
    Right,
    /// Not sided (pelvis, trunk, whole body).
    None,
}

impl Side {
    pub fn context(self) -> &'static str {
        match self {
            Side::Left => "Left",
            Side::Right => "Right",
            Side::None => "General",
        }
    }
    pub fn letter(self) -> &'static str {
        match self {
            Side::Left => "L",
            Side::Right => "R",
            Side::None => "",
        }
    }
    pub fn other(self) -> Side {
        match self {
            Side::Left => Side::Right,
            Side::Right => Side::Left,
            Side::None => Side::None,
        }
    }
    /// Side of an OpenSim coordinate or force column name (`_r`/`_l` suffix, `right_`/`left_`
    /// prefix, or `_r_`/`_l_` inside as in `hip_flexion_r_moment`).
    pub fn of_name(name: &str) -> Side {
        let n = name.strip_suffix("_moment").unwrap_or(name);
        if n.ends_with("_r") || n.starts_with("right_") || n.contains("_r_") {
            Side::Right
        } else if n.ends_with("_l") || n.starts_with("left_") || n.contains("_l_") {
            Side::Left
        } else {
            Side::None
        }
    }
}

/// A gait event kind, written as the thesis abbreviations: `LHS`/`RHS` (foot strike), `LTO`/`RTO`
/// (foot off), `LCS`/`RCS` (crutch strike), `LCO`/`RCO` (crutch off).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct EventKind {
    pub side: Side,
    pub element: Element,
    /// true = strike, false = off.
    pub strike: bool,
}

pub use gaitlab_mocap::events::{CRUTCH_OFF, CRUTCH_STRIKE, FOOT_OFF, FOOT_STRIKE};

impl EventKind {
    pub fn parse(s: &str) -> Result<Self, ReportError> {
        let u = s.trim().to_ascii_uppercase();
        let (side, rest) = match u.split_at_checked(1) {
            Some(("L", r)) => (Side::Left, r),
            Some(("R", r)) => (Side::Right, r),
            _ => {
                return Err(ReportError::Config(format!(
                    "event '{s}': expected LHS, RHS, LTO, RTO, LCS, RCS, LCO or RCO"
                )))
            }
        };
        let (element, strike) = match rest {
            "HS" | "FS" => (Element::Foot, true),
            "TO" | "FO" => (Element::Foot, false),
            "CS" => (Element::Crutch, true),
            "CO" => (Element::Crutch, false),
            _ => {
                return Err(ReportError::Config(format!(
                    "event '{s}': expected LHS, RHS, LTO, RTO, LCS, RCS, LCO or RCO"
                )))
            }
        };
        Ok(EventKind { side, element, strike })
    }
    pub fn label(&self) -> &'static str {
        match (self.element, self.strike) {
            (Element::Foot, true) => FOOT_STRIKE,
            (Element::Foot, false) => FOOT_OFF,
            (Element::Crutch, true) => CRUTCH_STRIKE,
            (Element::Crutch, false) => CRUTCH_OFF,
        }
    }
    pub fn abbreviation(&self) -> String {
        let e = match (self.element, self.strike) {
            (Element::Foot, true) => "HS",
            (Element::Foot, false) => "TO",
            (Element::Crutch, true) => "CS",
            (Element::Crutch, false) => "CO",
        };
        format!("{}{}", self.side.letter(), e)
    }
}

/// Cycle start (and end) event per motion type (METHODS §1.9; the crutch-walking start is a
/// source inconsistency, RCO here, RCS in §4.3.2, hence configurable).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct StartEvents {
    pub normal: String,
    pub crutch: String,
    pub crutch_orthosis: String,
    pub crutch_orthosis_sci: String,
}

impl Default for StartEvents {
    fn default() -> Self {
        StartEvents {
            normal: "LHS".into(),
            crutch: "RCO".into(),
            crutch_orthosis: "LCO".into(),
            crutch_orthosis_sci: "LTO".into(),
        }
    }
}

impl StartEvents {
    pub fn for_motion(&self, m: MotionType) -> &str {
        match m {
            MotionType::Normal => &self.normal,
            MotionType::Crutch => &self.crutch,
            MotionType::CrutchOrthosis => &self.crutch_orthosis,
            MotionType::CrutchOrthosisSci => &self.crutch_orthosis_sci,
        }
    }
}

/// Marker names the parameters use. A marker that a trial lacks only removes the parameters
/// that need it (listed in the trial's notes). As read from a file, an absent or empty name
/// means "from the trial's landmark mapping" ([`MarkerNames::resolved`]); `Default` holds the
/// Plug-in Gait names that stand in where there is none.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default = "MarkerNames::unset", deny_unknown_fields)]
pub struct MarkerNames {
    pub left_heel: String,
    pub right_heel: String,
    pub left_toe: String,
    pub right_toe: String,
    /// ASIS markers: hip hiking.
    pub left_asis: String,
    pub right_asis: String,
    /// Proximal and distal thigh points for circumduction (frontal-plane thigh angle).
    pub left_thigh_proximal: String,
    pub right_thigh_proximal: String,
    pub left_knee: String,
    pub right_knee: String,
    pub left_crutch_tip: String,
    pub right_crutch_tip: String,
    /// Pelvis markers whose centroid gives the walking direction (those present are used).
    pub pelvis: Vec<String>,
    /// Markers whose centroid stands in for the centre of mass until a model COM is given
    /// (those present are used).
    pub com: Vec<String>,
}

impl Default for MarkerNames {
    fn default() -> Self {
        let pelvis: Vec<String> = ["LASI", "RASI", "LPSI", "RPSI", "SACR"]
            .iter()
            .map(|s| s.to_string())
            .collect();
        MarkerNames {
            left_heel: "LHEE".into(),
            right_heel: "RHEE".into(),
            left_toe: "LTOE".into(),
            right_toe: "RTOE".into(),
            left_asis: "LASI".into(),
            right_asis: "RASI".into(),
            left_thigh_proximal: "LASI".into(),
            right_thigh_proximal: "RASI".into(),
            left_knee: "LKNE".into(),
            right_knee: "RKNE".into(),
            left_crutch_tip: "LCRU_TIP".into(),
            right_crutch_tip: "RCRU_TIP".into(),
            com: pelvis.clone(),
            pelvis,
        }
    }
}

impl MarkerNames {
    /// Every name empty: all from the landmark mapping (what a session file without names
    /// gives).
    pub fn unset() -> Self {
        MarkerNames {
            left_heel: String::new(),
            right_heel: String::new(),
            left_toe: String::new(),
            right_toe: String::new(),
            left_asis: String::new(),
            right_asis: String::new(),
            left_thigh_proximal: String::new(),
            right_thigh_proximal: String::new(),
            left_knee: String::new(),
            right_knee: String::new(),
            left_crutch_tip: String::new(),
            right_crutch_tip: String::new(),
            pelvis: Vec::new(),
            com: Vec::new(),
        }
    }

    /// The names with every empty one taken from a trial's landmark mapping (landmark -> label,
    /// the vocabulary of `data/markersets/README.md`), and where the mapping has none, the
    /// Plug-in Gait default.
    pub fn resolved(&self, landmarks: &std::collections::BTreeMap<String, String>) -> MarkerNames {
        use gaitlab_mocap::markerset::{given_or_landmark, FOREFOOT};
        let d = MarkerNames::default();
        let one = |given: &str, bases: &[&str], side: &str, dflt: &str| {
            given_or_landmark(given, landmarks, bases, side, dflt)
        };
        let pelvis_lm: Vec<String> = ["asis_l", "asis_r", "psis_l", "psis_r", "sacrum"]
            .iter()
            .filter_map(|l| landmarks.get(*l).cloned())
            .collect();
        let list = |given: &[String], dflt: &[String]| -> Vec<String> {
            if !given.is_empty() {
                given.to_vec()
            } else if !pelvis_lm.is_empty() {
                pelvis_lm.clone()
            } else {
                dflt.to_vec()
            }
        };
        MarkerNames {
            left_heel: one(&self.left_heel, &["heel"], "l", &d.left_heel),
            right_heel: one(&self.right_heel, &["heel"], "r", &d.right_heel),
            left_toe: one(&self.left_toe, &FOREFOOT, "l", &d.left_toe),
            right_toe: one(&self.right_toe, &FOREFOOT, "r", &d.right_toe),
            left_asis: one(&self.left_asis, &["asis"], "l", &d.left_asis),
            right_asis: one(&self.right_asis, &["asis"], "r", &d.right_asis),
            left_thigh_proximal: one(&self.left_thigh_proximal, &["asis"], "l", &d.left_thigh_proximal),
            right_thigh_proximal: one(&self.right_thigh_proximal, &["asis"], "r", &d.right_thigh_proximal),
            left_knee: one(&self.left_knee, &["knee_lat"], "l", &d.left_knee),
            right_knee: one(&self.right_knee, &["knee_lat"], "r", &d.right_knee),
            left_crutch_tip: one(&self.left_crutch_tip, &["crutch_tip"], "l", &d.left_crutch_tip),
            right_crutch_tip: one(&self.right_crutch_tip, &["crutch_tip"], "r", &d.right_crutch_tip),
            pelvis: list(&self.pelvis, &d.pelvis),
            com: list(&self.com, &d.com),
        }
    }

    pub fn heel(&self, s: Side) -> &str {
        if s == Side::Left {
            &self.left_heel
        } else {
            &self.right_heel
        }
    }
    pub fn toe(&self, s: Side) -> &str {
        if s == Side::Left {
            &self.left_toe
        } else {
            &self.right_toe
        }
    }
    pub fn asis(&self, s: Side) -> &str {
        if s == Side::Left {
            &self.left_asis
        } else {
            &self.right_asis
        }
    }
    pub fn thigh_proximal(&self, s: Side) -> &str {
        if s == Side::Left {
            &self.left_thigh_proximal
        } else {
            &self.right_thigh_proximal
        }
    }
    pub fn knee(&self, s: Side) -> &str {
        if s == Side::Left {
            &self.left_knee
        } else {
            &self.right_knee
        }
    }
    pub fn crutch_tip(&self, s: Side) -> &str {
        if s == Side::Left {
            &self.left_crutch_tip
        } else {
            &self.right_crutch_tip
        }
    }
}

/// Normative band: mean and SD curves per coordinate over 0–100 % cycle (51 points, every 2 %;
/// 101 points are accepted and sampled every other point), in degrees (m for translations).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Normative {
    pub name: String,
    /// Keyed by coordinate name, with or without the `_r`/`_l` side suffix
    /// (`hip_flexion` serves `hip_flexion_r` and `hip_flexion_l`).
    pub curves: std::collections::BTreeMap<String, NormCurve>,
}

#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct NormCurve {
    pub mean: Vec<f64>,
    pub sd: Vec<f64>,
}

impl Normative {
    /// Curve for a coordinate: exact name first, then without the side suffix.
    pub fn curve(&self, coordinate: &str) -> Option<&NormCurve> {
        self.curves.get(coordinate).or_else(|| {
            let base = coordinate
                .strip_suffix("_r")
                .or_else(|| coordinate.strip_suffix("_l"))?;
            self.curves.get(base)
        })
    }

    /// Parse a CSV: header `pct_cycle,<coord>.mean,<coord>.sd,...`, then 51 (or 101) rows.
    pub fn from_csv(name: &str, text: &str) -> Result<Self, ReportError> {
        let mut lines = text.lines().filter(|l| !l.trim().is_empty() && !l.starts_with('#'));
        let header: Vec<&str> = lines
            .next()
            .ok_or_else(|| ReportError::Config("normative CSV is empty".into()))?
            .split(',')
            .map(|s| s.trim())
            .collect();
        let mut cols: Vec<Vec<f64>> = vec![Vec::new(); header.len()];
        for (i, l) in lines.enumerate() {
            let vals: Vec<&str> = l.split(',').collect();
            if vals.len() != header.len() {
                return Err(ReportError::Config(format!(
                    "normative CSV row {}: {} values for {} columns",
                    i + 2,
                    vals.len(),
                    header.len()
                )));
            }
            for (c, v) in vals.iter().enumerate() {
                let x: f64 = v.trim().parse().map_err(|_| {
                    ReportError::Config(format!("normative CSV row {}: '{}' is not a number", i + 2, v.trim()))
                })?;
                cols[c].push(x);
            }
        }
        let mut n = Normative {
            name: name.to_string(),
            ..Default::default()
        };
        for (c, h) in header.iter().enumerate() {
            if let Some(k) = h.strip_suffix(".mean") {
                n.curves.entry(k.to_string()).or_default().mean = cols[c].clone();
            } else if let Some(k) = h.strip_suffix(".sd") {
                n.curves.entry(k.to_string()).or_default().sd = cols[c].clone();
            }
        }
        n.validate()?;
        Ok(n)
    }

    pub fn validate(&self) -> Result<(), ReportError> {
        for (k, c) in &self.curves {
            if !(c.mean.len() == 51 || c.mean.len() == 101) {
                return Err(ReportError::Config(format!(
                    "normative curve '{k}': {} mean points, expected 51 or 101",
                    c.mean.len()
                )));
            }
            if !c.sd.is_empty() && c.sd.len() != c.mean.len() {
                return Err(ReportError::Config(format!(
                    "normative curve '{k}': {} SD points for {} mean points",
                    c.sd.len(),
                    c.mean.len()
                )));
            }
        }
        Ok(())
    }
}

/// `[parameters]`: what and how to compute.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ParamConfig {
    /// Lab vertical axis: 0 = x, 1 = y, 2 = z (positive up).
    pub vertical_axis: usize,
    /// Walking direction: `auto` (pelvis-centroid mean horizontal velocity; below
    /// `treadmill_speed_m_s`, the opposite of the stance heels' mean velocity), or a fixed
    /// horizontal lab axis `+x`, `-x`, `+y`, `-y`, `+z`, `-z`.
    pub progression: String,
    /// Below this pelvis speed the trial counts as treadmill walking (stride = sum of the two
    /// step lengths; direction from the stance heels). `treadmill` forces either way.
    pub treadmill_speed_m_s: f64,
    pub treadmill: Option<bool>,
    /// Marker names: as a file writes them, overrides of the trial's landmark mapping.
    #[serde(default = "MarkerNames::unset")]
    pub markers: MarkerNames,
    pub start_events: StartEvents,
    /// Side-specific parameters and curves over each side's own cycles (foot strike to foot
    /// strike of that side, pyCGM2 style) instead of the start-event cycles. Default: true for
    /// normal walking, false for crutch and orthosis gait (thesis Ch. 6).
    pub per_side_cycles: Option<bool>,
    /// Crutch events, when the trial has none, from tip marker heights: strike when the tip
    /// descends through (5th-percentile height + rise), off when it climbs through it.
    pub crutch_rise_m: f64,
    /// Normal-force threshold for attributing plate contacts to feet and crutch tips.
    pub contact_threshold_n: f64,
    /// Symmetry-index formula in `R` and `L` (`+ - * /`, parentheses, `abs()`, `max()`, `min()`);
    /// `None` = 100*(R-L)/(0.5*(R+L)) (METHODS §6.2 default, to confirm).
    pub si_formula: Option<String>,
    /// Coordinates whose range of motion is reported (when joint angles are given).
    pub rom_coordinates: Vec<String>,
    /// Joint torques reported as peak |moment| in %BW·H (empty = every `_moment` column).
    pub torque_coordinates: Vec<String>,
    /// Gait variables for GPS/MAP (sided names; those present in angles and normative are used).
    pub gps_coordinates: Vec<String>,
    pub normative: Option<Normative>,
}

pub fn default_rom_coordinates() -> Vec<String> {
    [
        "hip_flexion_r",
        "hip_flexion_l",
        "hip_adduction_r",
        "hip_adduction_l",
        "pelvis_tilt",
        "pelvis_list",
        "lumbar_bending",
        "lumbar_extension",
        "arm_flex_r",
        "arm_flex_l",
        "elbow_flex_r",
        "elbow_flex_l",
        "knee_angle_r",
        "knee_angle_l",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect()
}

pub fn default_gps_coordinates() -> Vec<String> {
    // Baker 2009: pelvis 3, hip 3, knee flexion, ankle dorsiflexion, foot progression per side;
    // in OpenSim coordinates (foot progression is not a coordinate of gait2354/2392: add it when
    // a model provides it).
    let mut v = Vec::new();
    for s in ["l", "r"] {
        for c in ["pelvis_tilt", "pelvis_list", "pelvis_rotation"] {
            v.push(format!("{c}_{s}"));
        }
        for c in [
            "hip_flexion",
            "hip_adduction",
            "hip_rotation",
            "knee_angle",
            "ankle_angle",
            "foot_progression",
        ] {
            v.push(format!("{c}_{s}"));
        }
    }
    v
}

impl Default for ParamConfig {
    fn default() -> Self {
        ParamConfig {
            vertical_axis: 2,
            progression: "auto".into(),
            treadmill_speed_m_s: 0.2,
            treadmill: None,
            // empty: each trial's landmark mapping, then the Plug-in Gait names, fill them in
            // (a session without a [parameters] table must not pin Plug-in Gait names)
            markers: MarkerNames::unset(),
            start_events: StartEvents::default(),
            per_side_cycles: None,
            crutch_rise_m: 0.02,
            contact_threshold_n: 20.0,
            si_formula: None,
            rom_coordinates: default_rom_coordinates(),
            torque_coordinates: Vec::new(),
            gps_coordinates: default_gps_coordinates(),
            normative: None,
        }
    }
}

impl ParamConfig {
    pub fn validate(&self) -> Result<(), ReportError> {
        if self.vertical_axis > 2 {
            return Err(ReportError::Config(format!(
                "vertical_axis = {}: must be 0, 1 or 2",
                self.vertical_axis
            )));
        }
        for m in [
            MotionType::Normal,
            MotionType::Crutch,
            MotionType::CrutchOrthosis,
            MotionType::CrutchOrthosisSci,
        ] {
            EventKind::parse(self.start_events.for_motion(m))?;
        }
        if let Some(f) = &self.si_formula {
            crate::si::Formula::parse(f)?;
        }
        if self.progression != "auto" {
            let ax = crate::geom::parse_axis(&self.progression)?;
            if ax.0 == self.vertical_axis {
                return Err(ReportError::Config(format!(
                    "progression axis '{}' is the vertical axis",
                    self.progression
                )));
            }
        }
        if let Some(n) = &self.normative {
            n.validate()?;
        }
        Ok(())
    }
    pub fn per_side(&self, m: MotionType) -> bool {
        self.per_side_cycles.unwrap_or(m == MotionType::Normal)
    }
}

/// `[report]`: presentation.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ReportConfig {
    pub title: String,
    /// Condition the changes are computed against.
    pub reference_condition: String,
    /// Curves to plot, by key (`hip_flexion_r`, `hip_flexion_r_moment`, `right_foot.vertical`…);
    /// empty = all that the parameters hold.
    pub curves: Vec<String>,
    /// Draw every cycle as a thin line under the mean ± SD band.
    pub show_cycles: bool,
    /// Parameters shown in the change bar chart (empty = the spatiotemporal ones).
    pub change_parameters: Vec<String>,
}

impl Default for ReportConfig {
    fn default() -> Self {
        ReportConfig {
            title: "Clinical gait report".into(),
            reference_condition: "PASS".into(),
            curves: Vec::new(),
            show_cycles: false,
            change_parameters: Vec::new(),
        }
    }
}
