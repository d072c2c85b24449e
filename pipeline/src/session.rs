//! The session configuration (TOML): subject, model, trials and one table per stage.
//! See `configs/example_session.toml` for a commented example. Every struct rejects unknown
//! keys; values are checked after parsing, and every error names the file, the key and why.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct SessionFile {
    #[serde(default)]
    pub session: SessionMeta,
    pub subject: Subject,
    #[serde(default)]
    pub model: ModelRef,
    #[serde(rename = "trial", default)]
    pub trials: Vec<Trial>,
    #[serde(default)]
    pub ingest: IngestConfig,
    #[serde(default)]
    pub sync: SyncConfig,
    #[serde(default)]
    pub events: EventsConfig,
    /// Gait parameters (see `gaitlab_report::ParamConfig`); the vertical axis comes from
    /// `[events]`.
    #[serde(default)]
    pub crutches: CrutchesConfig,
    #[serde(default)]
    pub scale: ScaleConfig,
    #[serde(default)]
    pub ik: IkConfig,
    #[serde(default)]
    pub id: IdConfig,
    #[serde(default)]
    pub track: TrackStageConfig,
    #[serde(default)]
    pub parameters: gaitlab_report::ParamConfig,
    #[serde(default)]
    pub report: gaitlab_report::ReportConfig,
}

#[derive(Clone, Debug, Default, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct SessionMeta {
    #[serde(default)]
    pub name: String,
    /// Cache folder, relative to the session file (default `.gaitlab`).
    pub cache_dir: Option<PathBuf>,
}

#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Subject {
    pub id: String,
    pub mass_kg: f64,
    pub height_m: f64,
    #[serde(default)]
    pub sex: Sex,
    /// Free text: `healthy`, `SCI T10 AIS B`, ...
    #[serde(default)]
    pub condition: String,
}

#[derive(Clone, Copy, Debug, Default, Deserialize, Serialize, PartialEq)]
#[serde(rename_all = "lowercase")]
pub enum Sex {
    Female,
    Male,
    #[default]
    Unspecified,
}

#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct ModelRef {
    /// `builtin:fullbody` or a path to an OpenSim `.osim` file (relative to the session file).
    #[serde(default = "default_model")]
    pub source: String,
    /// Model variant: `full`, `hat`, `crutches:forearm`, `crutches:hand`, `orthoses`.
    #[serde(default = "default_variant")]
    pub variant: String,
}

fn default_model() -> String {
    "builtin:fullbody".into()
}
fn default_variant() -> String {
    "full".into()
}

impl Default for ModelRef {
    fn default() -> Self {
        ModelRef {
            source: default_model(),
            variant: default_variant(),
        }
    }
}

#[derive(Clone, Copy, Debug, Deserialize, Serialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum TrialKind {
    Static,
    Walk,
    CrutchCalibration,
    ContactCalibration,
}

#[derive(Clone, Copy, Debug, Deserialize, Serialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum Device {
    None,
    Crutches,
    Walker,
    Orthoses,
}

#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(untagged)]
pub enum OneOrMany<T> {
    One(T),
    Many(Vec<T>),
}

impl<T: Clone> OneOrMany<T> {
    pub fn to_vec(&self) -> Vec<T> {
        match self {
            OneOrMany::One(t) => vec![t.clone()],
            OneOrMany::Many(v) => v.clone(),
        }
    }
}

#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Trial {
    /// Unique name, used in artifact paths and on the CLI: letters, digits, `_`, `-`.
    pub name: String,
    pub kind: TrialKind,
    /// Capture file(s): one `.c3d`, or a `.trc` with an optional `.mot` of plate data.
    pub files: Vec<PathBuf>,
    /// Condition label, e.g. `PASS`, `ACT40`, `barefoot`.
    #[serde(default)]
    pub condition: String,
    /// Assistive device(s): `none`, `crutches`, `walker`, `orthoses`, or a list.
    #[serde(default = "no_device")]
    pub device: OneOrMany<Device>,
    /// Instrumented-crutch load cells recorded on their own clock.
    pub loadcell: Option<LoadCellInput>,
    /// OpenSim ExternalLoads XML for this trial (for `.trc`/`.mot` trials); without it `id`
    /// applies the plates to the feet found on them.
    pub external_loads: Option<PathBuf>,
}

fn no_device() -> OneOrMany<Device> {
    OneOrMany::One(Device::None)
}

impl Trial {
    pub fn devices(&self) -> Vec<Device> {
        self.device
            .to_vec()
            .into_iter()
            .filter(|d| *d != Device::None)
            .collect()
    }
}

#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct LoadCellInput {
    pub file: PathBuf,
    /// Added to the logger's time to get marker time (s). When absent, `crutch_calibration`
    /// estimates it (cross-correlation with the plates) and `sync` assumes 0.
    pub clock_offset_s: Option<f64>,
    /// Multiplies every raw value (for files in unknown units).
    #[serde(default = "one")]
    pub scale: f64,
    /// Sample rate when the file has no time column.
    pub rate_hz: Option<f64>,
}

fn one() -> f64 {
    1.0
}

#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct IngestConfig {
    /// Vertical-force threshold (N) below which centre of pressure and free moment are NaN.
    #[serde(default = "cop_threshold")]
    pub cop_threshold_n: f64,
    /// Accept a C3D whose data section ends early (read up to its last complete frame).
    #[serde(default)]
    pub allow_truncated: bool,
}

fn cop_threshold() -> f64 {
    20.0
}

impl Default for IngestConfig {
    fn default() -> Self {
        toml::from_str("").expect("defaults")
    }
}

#[derive(Clone, Copy, Debug, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct FilterConfig {
    #[serde(default = "three")]
    pub order: u32,
    pub cutoff_hz: f64,
}

fn three() -> u32 {
    3
}

#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct SyncConfig {
    /// Common rate (Hz); default: the markers' rate.
    pub rate_hz: Option<f64>,
    /// Zero-phase low-pass of plate forces/moments (thesis: 3rd order, 6 Hz).
    #[serde(default = "force_filter")]
    pub force_filter: Option<FilterConfig>,
    /// Optional low-pass of marker trajectories.
    #[serde(default)]
    pub marker_filter: Option<FilterConfig>,
    /// Low-pass of crutch load-cell channels (default: the force filter).
    #[serde(default)]
    pub loadcell_filter: Option<FilterConfig>,
    /// Marker gaps up to this many frames are filled by cubic interpolation.
    #[serde(default = "gap_max")]
    pub gap_max_frames: usize,
    /// Vertical-force threshold (N) below which the resampled CoP is NaN.
    #[serde(default = "cop_threshold")]
    pub cop_threshold_n: f64,
}

fn force_filter() -> Option<FilterConfig> {
    Some(FilterConfig {
        order: 3,
        cutoff_hz: 6.0,
    })
}
fn gap_max() -> usize {
    10
}

impl Default for SyncConfig {
    fn default() -> Self {
        toml::from_str("").expect("defaults")
    }
}

#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct EventsConfig {
    /// Vertical plate force (N) above which a foot is in contact.
    #[serde(default = "plate_threshold")]
    pub plate_threshold_n: f64,
    /// Lab vertical axis of the marker data: `x`, `y` or `z`.
    #[serde(default = "vertical")]
    pub vertical_axis: Axis,
    #[serde(default = "lhee")]
    pub left_heel: String,
    #[serde(default = "ltoe")]
    pub left_toe: String,
    #[serde(default = "rhee")]
    pub right_heel: String,
    #[serde(default = "rtoe")]
    pub right_toe: String,
    /// Height above its standing level (m) that a heel/toe marker must exceed to be in swing.
    #[serde(default = "rise")]
    pub marker_rise_m: f64,
    /// Plate contacts shorter than this (s) are noise, not steps.
    #[serde(default = "min_contact")]
    pub plate_min_contact_s: f64,
    /// Heel strike confirmed when the heel's horizontal speed is below this fraction of its
    /// mean (walking) speed.
    #[serde(default = "strike_speed")]
    pub strike_speed_fraction: f64,
    /// Use EVENT-group events from the C3D when present.
    #[serde(default = "yes")]
    pub use_c3d_events: bool,
}

fn plate_threshold() -> f64 {
    20.0
}
fn vertical() -> Axis {
    Axis::Z
}

/// A lab axis: `x`, `y` or `z`.
#[derive(Clone, Copy, Debug, Deserialize, Serialize, PartialEq, Eq)]
#[serde(rename_all = "lowercase")]
pub enum Axis {
    X,
    Y,
    Z,
}

impl Axis {
    /// 0, 1, 2 for x, y, z.
    pub fn index(self) -> usize {
        match self {
            Axis::X => 0,
            Axis::Y => 1,
            Axis::Z => 2,
        }
    }
}
fn lhee() -> String {
    "LHEE".into()
}
fn ltoe() -> String {
    "LTOE".into()
}
fn rhee() -> String {
    "RHEE".into()
}
fn rtoe() -> String {
    "RTOE".into()
}
fn strike_speed() -> f64 {
    0.3
}
fn min_contact() -> f64 {
    0.1
}
fn rise() -> f64 {
    0.02
}
fn yes() -> bool {
    true
}

impl Default for EventsConfig {
    fn default() -> Self {
        toml::from_str("").expect("defaults")
    }
}

#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct IkConfig {
    /// Run inverse kinematics on the session model (needs the model's markers in the captures).
    #[serde(default)]
    pub enabled: bool,
    /// Weight of every model marker present in the capture, unless listed in `weights`.
    #[serde(default = "one")]
    pub default_weight: f64,
    #[serde(default)]
    pub weights: std::collections::BTreeMap<String, f64>,
    /// Model markers left out of the fit.
    #[serde(default)]
    pub exclude: Vec<String>,
    /// Coordinate tasks: weight of keeping a coordinate at its model default value (as
    /// OpenSim's `IKCoordinateTask` with `default_value`), e.g. `subtalar_angle_r = 1000`.
    #[serde(default)]
    pub coordinate_weights: std::collections::BTreeMap<String, f64>,
}

/// Model scaling from the static trial (OpenSim Scale Tool semantics) and marker placement.
/// When enabled, `ik` and `id` use the scaled model (the `[model]` variant is applied on top).
#[derive(Clone, Debug, Default, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct ScaleConfig {
    #[serde(default)]
    pub enabled: bool,
    /// Static trial (default: the session's only `kind = "static"` trial).
    pub static_trial: Option<String>,
    /// OpenSim `Setup_Scale.xml` (relative to the session file): its measurement set, manual
    /// scales, scaling order, time ranges, `preserve_mass_distribution` and marker-placer task
    /// set are used; its model and marker files are not (the session's `[model]` and static
    /// trial are), and the subject mass is `[subject] mass_kg`. Without a setup, the
    /// measurements below are used (none given + `builtin:fullbody`: its default set).
    pub setup: Option<PathBuf>,
    /// Window of the static trial (s) for the measurements and the placement (default: all).
    pub time_range_s: Option<[f64; 2]>,
    /// Average `_r`/`_l` factors (thesis §2.4); OpenSim does not (default false).
    #[serde(default)]
    pub symmetric: bool,
    /// Keep the generic model's mass distribution (default true; ignored with a setup,
    /// which says it itself).
    #[serde(default = "yes")]
    pub preserve_mass_distribution: bool,
    /// Move the non-fixed model markers onto the static pose (default true).
    #[serde(default = "yes")]
    pub place_markers: bool,
    /// Solve the static pose as OpenSim's MarkerPlacer does (Simbody's L-BFGS(-B) and its
    /// early stop, accuracy 1e-4) to reproduce OpenSim's placed markers; false (default):
    /// to the optimum (a lower marker error).
    #[serde(default)]
    pub opensim_compatible: bool,
    #[serde(default)]
    pub measurement: Vec<MeasurementConfig>,
    /// Manual scale factors per body, applied after the measurements.
    #[serde(default)]
    pub manual: Vec<ManualScaleConfig>,
    /// Marker-placement weights (as `[ik]`).
    #[serde(default = "one")]
    pub default_weight: f64,
    #[serde(default)]
    pub weights: std::collections::BTreeMap<String, f64>,
    /// Coordinate tasks of the placement: weight of keeping a coordinate at its default.
    #[serde(default)]
    pub coordinate_weights: std::collections::BTreeMap<String, f64>,
}

/// One measurement: the mean of experimental / model distance over the marker pairs scales
/// `axes` of `bodies`.
#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct MeasurementConfig {
    pub name: String,
    pub pairs: Vec<[String; 2]>,
    pub bodies: Vec<String>,
    /// Any of `x`, `y`, `z` (default `xyz`).
    #[serde(default = "xyz")]
    pub axes: String,
}

fn xyz() -> String {
    "xyz".into()
}

#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct ManualScaleConfig {
    pub body: String,
    pub factors: [f64; 3],
}

impl Session {
    /// The static trial the `scale` stage uses.
    pub fn static_trial(&self) -> Result<&Trial, String> {
        let c = &self.file.scale;
        match &c.static_trial {
            Some(n) => self
                .trial(n)
                .ok_or_else(|| self.err("scale.static_trial", format!("no trial named '{n}'"))),
            None => {
                let st: Vec<&Trial> = self
                    .file
                    .trials
                    .iter()
                    .filter(|t| t.kind == TrialKind::Static)
                    .collect();
                match st.as_slice() {
                    [t] => Ok(t),
                    [] => Err(self.err("scale", "no trial of kind \"static\" (name one with static_trial)")),
                    _ => Err(self.err(
                        "scale.static_trial",
                        format!("{} static trials: name the one to scale from", st.len()),
                    )),
                }
            }
        }
    }
}

/// Instrumented crutches: one entry per crutch (markers defining its frame, tip, load-cell
/// channels), and optional calibration / force settings (defaults of `gaitlab-crutch`).
#[derive(Clone, Debug, Default, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct CrutchesConfig {
    #[serde(default)]
    pub crutch: Vec<gaitlab_crutch::CrutchDef>,
    pub calibration: Option<gaitlab_crutch::CalibrationConfig>,
    pub forces: Option<gaitlab_crutch::ForcesConfig>,
    /// The `crutch_weld` stage (crutch pose in the hand or forearm, METHODS §2.6).
    #[serde(default)]
    pub weld: WeldConfig,
}

/// `[crutches.weld]`: where the crutches are attached and which trials give the mean pose.
#[derive(Clone, Debug, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct WeldConfig {
    /// Body the crutch is welded to: "hand" (`hand_r`/`hand_l`) or "forearm" (`ulna_r`/`ulna_l`).
    #[serde(default = "hand")]
    pub parent: String,
    /// Walking trials whose frames are pooled (the capture group); empty: every walking trial
    /// with load cells (crutch markers).
    #[serde(default)]
    pub trials: Vec<String>,
}

impl Default for WeldConfig {
    fn default() -> Self {
        WeldConfig {
            parent: hand(),
            trials: vec![],
        }
    }
}

fn hand() -> String {
    "hand".into()
}

#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct IdConfig {
    /// Run inverse dynamics on walking trials (needs `[ik] enabled`).
    #[serde(default)]
    pub enabled: bool,
    /// Low-pass cut-off (Hz) of the coordinates before differentiation (OpenSim's ID tool
    /// option; none = unfiltered). Thesis: 6 Hz.
    #[serde(default = "six")]
    pub lowpass_hz: Option<f64>,
    /// Model bodies that receive the left / right foot's plate wrench.
    #[serde(default = "calcn_l")]
    pub left_foot: String,
    #[serde(default = "calcn_r")]
    pub right_foot: String,
    /// Reproduce OpenSim's numbers exactly (Simbody's velocity term for function-based joints);
    /// false = exact physics (they differ only for joints whose coordinate drives several axes).
    #[serde(default)]
    pub opensim_compatible: bool,
    /// Where each plate's foot wrench is applied (METHODS §1.8): `cop` (the centre of
    /// pressure with the free moment) or `hindfoot` (the foot body's origin from the IK pose,
    /// moment M = T_free + (CoP − r_hind) × F, lab axes). The same wrench, so the same
    /// torques; `hindfoot` is what the thesis' tracking compares against. The applied wrenches
    /// are written as the `foot_wrenches` artifact either way.
    #[serde(default = "cop")]
    pub wrench_point: WrenchPoint,
}

/// Dynamically consistent tracking (METHODS P4.1) of one gait cycle per walking trial: the
/// `ik` coordinates and the plate wrenches `id` applies, on the session model.
#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct TrackStageConfig {
    /// Run the `track` stage (needs `[ik]` and `[id]` enabled).
    #[serde(default)]
    pub enabled: bool,
    /// `A1` … `D2` (METHODS P4.1); D2 (coordinates + ground reactions, jerk controls) default.
    #[serde(default = "d2")]
    pub formulation: FormulationName,
    /// Residual tolerance: `full` (±5 % of the experimental residual RMS) or `half` (±50 %).
    #[serde(default = "full")]
    pub residual_reduction: ReductionName,
    /// Mesh intervals over the cycle (nodes = intervals + 1).
    #[serde(default = "fifty")]
    pub intervals: usize,
    /// Low-pass cut-off (Hz) of the IK coordinates before tracking (0 = none).
    #[serde(default = "six_hz")]
    pub lowpass_hz: f64,
    /// Side whose consecutive foot strikes bound the cycle: `right`, `left` or `any` (the
    /// earliest cycle whose every foot contact is on a plate).
    #[serde(default = "any_side")]
    pub side: String,
    /// Walking trials to track (empty: every walking trial without crutches).
    #[serde(default)]
    pub trials: Vec<String>,
    /// Interior-point iteration limit and wall-time limit (s, 0 = none).
    #[serde(default = "thousand")]
    pub max_iterations: usize,
    #[serde(default)]
    pub max_wall_time_s: f64,
    /// Threads evaluating the collocation blocks of one solve (results are bit-identical for
    /// any count; trials already run in parallel, so 1 unless few trials are tracked).
    #[serde(default = "one_thread")]
    pub threads: usize,
    /// Collocation scheme: `trapezoidal` (default) or `hermite-simpson` (separated form,
    /// midpoint controls free).
    #[serde(default = "trapezoidal")]
    pub transcription: TranscriptionName,
    /// Curvature of the residual constraint in the solver's Hessian: `auto` (dropped for B2
    /// and D2, exact for the other formulations), `exact` or `dropped`.
    #[serde(default = "auto")]
    pub residual_curvature: CurvatureName,
    /// Formulation study (METHODS P4.1) on the same cycle after the main solve: `all` or a
    /// comma-separated list (`B2,D2`); empty = none. Writes `formulation_study.md|json` (the
    /// thesis' Tables 4.2–4.5 layout); a formulation that fails is reported, not fatal.
    #[serde(default)]
    pub study: StudyList,
    /// Print the interior-point solver's iteration log to stderr (0 = quiet, 5 = per iteration).
    #[serde(default)]
    pub solver_print_level: u8,
}

/// A `[track]` choice: kept as the user wrote it (so keys and messages show that), checked when
/// the session is read (a bad value is an error naming the file, line and key) and handed to
/// the stage as the science crate's type by `get`.
macro_rules! checked_name {
    ($(#[$doc:meta])* $name:ident, $ty:ty, $parse:path) => {
        $(#[$doc])*
        #[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
        #[serde(try_from = "String", into = "String")]
        pub struct $name(String);

        impl TryFrom<String> for $name {
            type Error = String;
            fn try_from(s: String) -> Result<Self, String> {
                $parse(&s).map(|_| $name(s)).map_err(|e| e.to_string())
            }
        }

        impl From<$name> for String {
            fn from(v: $name) -> String {
                v.0
            }
        }

        impl $name {
            /// The parsed value (checked when the session was read).
            pub fn get(&self) -> $ty {
                $parse(&self.0).expect("checked when the session was read")
            }
            pub fn as_str(&self) -> &str {
                &self.0
            }
        }
    };
}

checked_name!(
    /// `A1` … `D2`.
    FormulationName,
    gaitlab_gait::Formulation,
    gaitlab_gait::Formulation::parse
);
checked_name!(
    /// `full` or `half`.
    ReductionName,
    gaitlab_gait::Reduction,
    gaitlab_gait::Reduction::parse
);
checked_name!(
    /// `trapezoidal` or `hermite-simpson`.
    TranscriptionName,
    gaitlab_gait::Transcription,
    gaitlab_gait::parse_transcription
);
checked_name!(
    /// `auto`, `exact` or `dropped`.
    CurvatureName,
    gaitlab_gait::ResidualCurvature,
    gaitlab_gait::ResidualCurvature::parse
);
checked_name!(
    /// `all`, a comma-separated list of formulations, or empty.
    StudyList,
    Vec<gaitlab_gait::Formulation>,
    gaitlab_gait::parse_formulations
);

impl Default for StudyList {
    fn default() -> Self {
        StudyList(String::new())
    }
}

fn auto() -> CurvatureName {
    CurvatureName("auto".into())
}

fn trapezoidal() -> TranscriptionName {
    TranscriptionName("trapezoidal".into())
}

fn one_thread() -> usize {
    1
}

fn d2() -> FormulationName {
    FormulationName("D2".into())
}
fn full() -> ReductionName {
    ReductionName("full".into())
}
fn fifty() -> usize {
    50
}
fn six_hz() -> f64 {
    6.0
}
fn any_side() -> String {
    "any".into()
}
fn thousand() -> usize {
    1000
}

impl Default for TrackStageConfig {
    fn default() -> Self {
        toml::from_str("").expect("defaults")
    }
}

#[derive(Clone, Copy, Debug, Deserialize, Serialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum WrenchPoint {
    Cop,
    Hindfoot,
}

fn cop() -> WrenchPoint {
    WrenchPoint::Cop
}

fn six() -> Option<f64> {
    Some(6.0)
}
fn calcn_l() -> String {
    "calcn_l".into()
}
fn calcn_r() -> String {
    "calcn_r".into()
}

impl Default for IdConfig {
    fn default() -> Self {
        toml::from_str("").expect("defaults")
    }
}

impl Default for IkConfig {
    fn default() -> Self {
        toml::from_str("").expect("defaults")
    }
}

/// A parsed, checked session: absolute paths, the folder it lives in.
#[derive(Clone, Debug)]
pub struct Session {
    pub path: PathBuf,
    pub dir: PathBuf,
    pub file: SessionFile,
}

fn line_col(text: &str, offset: usize) -> (usize, usize) {
    let before = &text[..offset.min(text.len())];
    let line = before.matches('\n').count() + 1;
    let col = before.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
    (line, col)
}

/// The dotted key defined on 1-based line `line` (its table header plus the key), if any.
fn key_at_line(text: &str, line: usize) -> Option<String> {
    let lines: Vec<&str> = text.lines().collect();
    let here = lines.get(line.checked_sub(1)?)?.trim();
    let key = here.split('=').next()?.trim();
    if key.is_empty() || key.starts_with('[') || key.starts_with('#') || !here.contains('=') {
        return None;
    }
    let table = lines[..line - 1]
        .iter()
        .rev()
        .map(|l| l.trim())
        .find(|l| l.starts_with('['))
        .map(|l| l.trim_matches(|c| c == '[' || c == ']').trim().to_string());
    Some(match table {
        Some(t) if !t.is_empty() => format!("{t}.{key}"),
        _ => key.to_string(),
    })
}

impl Session {
    pub fn load(path: &Path) -> Result<Session, String> {
        let text = std::fs::read_to_string(path).map_err(|e| format!("{}: cannot read: {e}", path.display()))?;
        Self::parse(path, &text)
    }

    pub fn parse(path: &Path, text: &str) -> Result<Session, String> {
        let shown = path.display();
        let file: SessionFile = toml::from_str(text).map_err(|e| {
            let at = e.span().map(|s| line_col(text, s.start));
            let msg = e.message().trim().replace('\n', " ");
            match at {
                Some((l, c)) => match key_at_line(text, l) {
                    Some(key) => format!("{shown}:{l}:{c}: {key}: {msg}"),
                    None => format!("{shown}:{l}:{c}: {msg}"),
                },
                None => format!("{shown}: {msg}"),
            }
        })?;
        let dir = path
            .parent()
            .map(|p| if p.as_os_str().is_empty() { Path::new(".") } else { p })
            .unwrap_or(Path::new("."))
            .to_path_buf();
        let dir = std::fs::canonicalize(&dir).unwrap_or(dir);
        let mut s = Session {
            path: path.to_path_buf(),
            dir,
            file,
        };
        s.check()?;
        Ok(s)
    }

    fn err(&self, key: &str, why: impl std::fmt::Display) -> String {
        format!("{}: {key}: {why}", self.path.display())
    }

    pub fn resolve(&self, p: &Path) -> PathBuf {
        if p.is_absolute() {
            p.to_path_buf()
        } else {
            self.dir.join(p)
        }
    }

    pub fn cache_dir(&self) -> PathBuf {
        self.resolve(self.file.session.cache_dir.as_deref().unwrap_or(Path::new(".gaitlab")))
    }

    fn check(&mut self) -> Result<(), String> {
        let f = &self.file;
        let sub = &f.subject;
        if !(sub.mass_kg.is_finite() && sub.mass_kg > 0.0 && sub.mass_kg < 500.0) {
            return Err(self.err(
                "subject.mass_kg",
                format!("{} kg is impossible (must be in (0, 500))", sub.mass_kg),
            ));
        }
        if !(sub.height_m.is_finite() && sub.height_m > 0.3 && sub.height_m < 3.0) {
            return Err(self.err(
                "subject.height_m",
                format!("{} m is impossible (must be in (0.3, 3))", sub.height_m),
            ));
        }
        if sub.id.trim().is_empty() {
            return Err(self.err("subject.id", "must not be empty"));
        }
        if !f.model.source.starts_with("builtin:") && !self.resolve(Path::new(&f.model.source)).is_file() {
            return Err(self.err("model.source", format!("file {} does not exist", f.model.source)));
        }
        if f.trials.is_empty() {
            return Err(self.err("trial", "the session has no [[trial]]"));
        }
        let mut seen = std::collections::HashSet::new();
        for (i, t) in f.trials.iter().enumerate() {
            let key = format!("trial[{i}] ('{}')", t.name);
            if t.name.is_empty()
                || !t
                    .name
                    .chars()
                    .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-')
            {
                return Err(self.err(&format!("{key}.name"), "use letters, digits, '_' or '-' only"));
            }
            if t.name == "session" {
                return Err(self.err(&format!("{key}.name"), "'session' is reserved"));
            }
            if !seen.insert(t.name.clone()) {
                return Err(self.err(&format!("{key}.name"), "another trial has this name"));
            }
            if t.files.is_empty() {
                return Err(self.err(&format!("{key}.files"), "no capture file given"));
            }
            for (j, p) in t.files.iter().enumerate() {
                let full = self.resolve(p);
                if !full.is_file() {
                    return Err(self.err(
                        &format!("{key}.files[{j}]"),
                        format!("file {} does not exist", p.display()),
                    ));
                }
                let ext = p
                    .extension()
                    .and_then(|e| e.to_str())
                    .unwrap_or("")
                    .to_ascii_lowercase();
                if !matches!(ext.as_str(), "c3d" | "trc" | "mot") {
                    return Err(self.err(
                        &format!("{key}.files[{j}]"),
                        format!("{}: unsupported file type (expected .c3d, .trc or .mot)", p.display()),
                    ));
                }
            }
            if let Some(x) = &t.external_loads {
                if !self.resolve(x).is_file() {
                    return Err(self.err(
                        &format!("{key}.external_loads"),
                        format!("file {} does not exist", x.display()),
                    ));
                }
            }
            if let Some(lc) = &t.loadcell {
                if !self.resolve(&lc.file).is_file() {
                    return Err(self.err(
                        &format!("{key}.loadcell.file"),
                        format!("file {} does not exist", lc.file.display()),
                    ));
                }
                if !(lc.scale.is_finite() && lc.scale != 0.0) {
                    return Err(self.err(&format!("{key}.loadcell.scale"), "must be a finite non-zero number"));
                }
                if let Some(r) = lc.rate_hz {
                    if !(r.is_finite() && r > 0.0) {
                        return Err(self.err(&format!("{key}.loadcell.rate_hz"), format!("{r} Hz is impossible")));
                    }
                }
            }
        }
        let sy = &f.sync;
        if let Some(r) = sy.rate_hz {
            if !(r.is_finite() && r > 0.0) {
                return Err(self.err("sync.rate_hz", format!("{r} Hz is impossible")));
            }
        }
        for (name, flt) in [
            ("sync.force_filter", &sy.force_filter),
            ("sync.marker_filter", &sy.marker_filter),
            ("sync.loadcell_filter", &sy.loadcell_filter),
        ] {
            if let Some(fc) = flt {
                if !(1..=8).contains(&fc.order) {
                    return Err(self.err(&format!("{name}.order"), format!("{} is not in 1..=8", fc.order)));
                }
                if !(fc.cutoff_hz.is_finite() && fc.cutoff_hz > 0.0) {
                    return Err(self.err(
                        &format!("{name}.cutoff_hz"),
                        format!("{} Hz is impossible", fc.cutoff_hz),
                    ));
                }
                if let Some(r) = sy.rate_hz {
                    if fc.cutoff_hz >= r / 2.0 {
                        return Err(self.err(
                            &format!("{name}.cutoff_hz"),
                            format!(
                                "{} Hz is at or above the Nyquist frequency {} Hz of sync.rate_hz",
                                fc.cutoff_hz,
                                r / 2.0
                            ),
                        ));
                    }
                }
            }
        }
        if !(f.ingest.cop_threshold_n >= 0.0) {
            return Err(self.err("ingest.cop_threshold_n", "must be >= 0"));
        }
        if !(sy.cop_threshold_n >= 0.0) {
            return Err(self.err("sync.cop_threshold_n", "must be >= 0"));
        }
        if !(f.ik.default_weight >= 0.0) || f.ik.weights.values().any(|w| !(*w >= 0.0)) {
            return Err(self.err("ik.weights", "marker weights must be >= 0"));
        }
        if let Some(fc) = f.id.lowpass_hz {
            if !(fc.is_finite() && fc > 0.0) {
                return Err(self.err("id.lowpass_hz", format!("{fc} Hz is impossible")));
            }
        }
        if f.scale.enabled {
            let sc = &f.scale;
            self.static_trial()?;
            if let Some(p) = &sc.setup {
                if !self.resolve(p).is_file() {
                    return Err(self.err("scale.setup", format!("file {} does not exist", p.display())));
                }
            }
            if let Some([a, b]) = sc.time_range_s {
                if !(a.is_finite() && b.is_finite() && a <= b) {
                    return Err(self.err("scale.time_range_s", format!("[{a}, {b}] is not a time range")));
                }
            }
            for (i, m) in sc.measurement.iter().enumerate() {
                if m.axes.is_empty() || !m.axes.chars().all(|c| "xyz".contains(c)) {
                    return Err(self.err(
                        &format!("scale.measurement[{i}] ('{}').axes", m.name),
                        format!("'{}' is not a set of x, y, z", m.axes),
                    ));
                }
                if m.pairs.is_empty() || m.bodies.is_empty() {
                    return Err(self.err(
                        &format!("scale.measurement[{i}] ('{}')", m.name),
                        "needs at least one marker pair and one body",
                    ));
                }
            }
            for (i, m) in sc.manual.iter().enumerate() {
                if m.factors.iter().any(|v| !(v.is_finite() && *v > 0.0)) {
                    return Err(self.err(
                        &format!("scale.manual[{i}] ('{}').factors", m.body),
                        "factors must be finite and > 0",
                    ));
                }
            }
            if !(sc.default_weight >= 0.0) || sc.weights.values().any(|w| !(*w >= 0.0)) {
                return Err(self.err("scale.weights", "marker weights must be >= 0"));
            }
        }
        let ev = &f.events;
        if !(ev.plate_threshold_n > 0.0) {
            return Err(self.err("events.plate_threshold_n", "must be > 0"));
        }
        if !(ev.plate_min_contact_s >= 0.0 && ev.plate_min_contact_s < 2.0) {
            return Err(self.err("events.plate_min_contact_s", "must be in [0, 2) s"));
        }
        if !(ev.strike_speed_fraction > 0.0 && ev.strike_speed_fraction <= 1.0) {
            return Err(self.err("events.strike_speed_fraction", "must be in (0, 1]"));
        }
        if !(ev.marker_rise_m > 0.0 && ev.marker_rise_m < 0.5) {
            return Err(self.err("events.marker_rise_m", "must be in (0, 0.5) m"));
        }
        Ok(())
    }

    pub fn trial(&self, name: &str) -> Option<&Trial> {
        self.file.trials.iter().find(|t| t.name == name)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn absent_tables_take_the_documented_defaults() {
        let i = IngestConfig::default();
        assert_eq!(i.cop_threshold_n, 20.0);
        assert!(!i.allow_truncated);
        let s = SyncConfig::default();
        assert_eq!(
            s.force_filter,
            Some(FilterConfig {
                order: 3,
                cutoff_hz: 6.0
            })
        );
        assert_eq!(s.gap_max_frames, 10);
        let e = EventsConfig::default();
        assert_eq!((e.vertical_axis, e.plate_threshold_n), (Axis::Z, 20.0));
    }
}
