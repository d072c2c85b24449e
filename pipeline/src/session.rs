//! The session configuration (TOML): subject, model, trials and one table per stage. The
//! session composes the stages' settings: each stage's table type lives with its adapter
//! (`adapters/<stage>.rs`) and is re-exported here. See `configs/example_session.toml` for a
//! commented example. Every struct rejects unknown
//! keys; values are checked after parsing, and every error names the file, the key and why.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

// Each stage's settings live with its adapter; the session composes them.
pub use crate::adapters::crutch::CrutchesConfig;
pub use crate::adapters::events::EventsConfig;
pub use crate::adapters::id::{IdConfig, WrenchPoint};
pub use crate::adapters::ik::IkConfig;
pub use crate::adapters::ingest::IngestConfig;
pub use crate::adapters::scale::{ManualScaleConfig, MeasurementConfig, ScaleConfig};
pub use crate::adapters::sync::{FilterConfig, SyncConfig};
pub use crate::adapters::track::{
    CurvatureName, FormulationName, ReductionName, StudyList, TrackStageConfig, TranscriptionName,
};
pub use crate::adapters::weld::WeldConfig;

/// The session file. Unknown keys are refused: the fixed tables below refuse theirs, and a
/// top-level table that is neither one of them nor owned by a registered stage
/// (`StageDef::settings`) is refused when the file is read (`Session::parse`).
#[derive(Clone, Debug, Deserialize, Serialize)]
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
    /// The tables of stages that own theirs (`StageDef::settings`), by table name, each
    /// checked and completed with its defaults when the file is read. Read them with
    /// `Session::table`.
    #[serde(flatten)]
    pub tables: std::collections::BTreeMap<String, serde_json::Value>,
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

pub(crate) fn one() -> f64 {
    1.0
}

pub(crate) fn cop_threshold() -> f64 {
    20.0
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
pub(crate) fn yes() -> bool {
    true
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
        s.check_stage_tables(text)?;
        s.check()?;
        Ok(s)
    }

    /// Checks the tables the registered stages own (filling in their defaults) and refuses any
    /// other unknown top-level key.
    fn check_stage_tables(&mut self, text: &str) -> Result<(), String> {
        let mut given = std::mem::take(&mut self.file.tables);
        let owned: Vec<_> = crate::registry::engine()
            .stages()
            .filter_map(|s| s.settings())
            .collect();
        for st in &owned {
            let v = given.remove(st.table);
            let at = v.as_ref().map(|_| self.line_of(text, st.table)).unwrap_or_default();
            let v = (st.check)(v).map_err(|e| format!("{}{at}: {}: {e}", self.path.display(), st.table))?;
            self.file.tables.insert(st.table.to_string(), v);
        }
        if let Some(k) = given.keys().next() {
            let mut known = vec!["session", "subject", "model", "trial", "ingest", "sync", "events"];
            known.extend(["crutches", "scale", "ik", "id", "track", "parameters", "report"]);
            known.extend(owned.iter().map(|s| s.table));
            return Err(format!(
                "{}{}: {k}: unknown table or key (known: {})",
                self.path.display(),
                self.line_of(text, k),
                known.join(", ")
            ));
        }
        Ok(())
    }

    /// `:line` of the first line that opens table `name` (`[name]`, `[name.x]`, `[[name]]`) or
    /// sets top-level key `name` (before the first table header).
    fn line_of(&self, text: &str, name: &str) -> String {
        let mut in_root = true;
        for (i, l) in text.lines().enumerate() {
            let l = l.trim();
            if l.starts_with('[') {
                in_root = false;
                let head = l.trim_start_matches('[').trim_start();
                if head.starts_with(&format!("{name}]")) || head.starts_with(&format!("{name}.")) {
                    return format!(":{}", i + 1);
                }
            } else if in_root && l.split(['=', '.']).next().map(str::trim) == Some(name) {
                return format!(":{}", i + 1);
            }
        }
        String::new()
    }

    /// The settings table a stage owns, as its type (checked when the file was read; an
    /// absent table holds its defaults).
    pub fn table<T: serde::de::DeserializeOwned>(&self, name: &str) -> Result<T, String> {
        let v = self
            .file
            .tables
            .get(name)
            .ok_or_else(|| self.err(name, "no stage owns this table"))?;
        serde_json::from_value(v.clone()).map_err(|e| self.err(name, e))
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
        self.check_scale()?;
        let ev = &f.events;
        // the lab frame is set in one place: [parameters] must not say otherwise
        let pv = f.parameters.vertical_axis;
        if pv != ev.vertical_axis.index() && pv != gaitlab_report::ParamConfig::default().vertical_axis {
            return Err(self.err(
                "parameters.vertical_axis",
                format!(
                    "{pv} would be ignored: the lab's vertical axis is [events] vertical_axis (\"{}\")",
                    ["x", "y", "z"][ev.vertical_axis.index()]
                ),
            ));
        }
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

    /// `[scale]`, when it is enabled: its static trial, setup file, time range, measurements,
    /// manual factors and weights.
    fn check_scale(&self) -> Result<(), String> {
        let f = &self.file;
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

    #[test]
    fn a_table_no_stage_owns_is_refused_with_its_line() {
        let text = "[subject]\nid = \"s\"\nmass_kg = 70.0\nheight_m = 1.7\n\n[evnets]\nplate_threshold_n = 30.0\n";
        let e = Session::parse(Path::new("x/session.toml"), text).unwrap_err();
        assert!(
            e.starts_with("x/session.toml:6: evnets: unknown table or key (known: session,"),
            "{e}"
        );
        let e = Session::parse(
            Path::new("s.toml"),
            "typo = 1\n[subject]\nid = \"s\"\nmass_kg = 70.0\nheight_m = 1.7\n",
        )
        .unwrap_err();
        assert!(e.starts_with("s.toml:1: typo: unknown table or key"), "{e}");
    }
}
