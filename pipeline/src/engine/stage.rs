//! What a stage is to the engine: a pure function from declared inputs to named artifacts.

use std::collections::BTreeMap;
use std::fmt;
use std::path::{Path, PathBuf};

use gaitlab_table::Table;

/// One node of the graph: a stage applied to one unit (a trial, or `session`).
#[derive(Clone, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct NodeId {
    pub stage: String,
    pub unit: String,
}

impl NodeId {
    pub fn new(stage: impl Into<String>, unit: impl Into<String>) -> Self {
        NodeId {
            stage: stage.into(),
            unit: unit.into(),
        }
    }
}

impl fmt::Display for NodeId {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}/{}", self.stage, self.unit)
    }
}

/// Everything a node's result depends on, declared before it runs.
#[derive(Clone, Debug)]
pub struct NodePlan {
    pub unit: String,
    /// Input files the user gave (hashed by content).
    pub files: Vec<PathBuf>,
    /// Upstream nodes whose artifacts this node reads.
    pub deps: Vec<NodeId>,
    /// The configuration that affects this node (hashed canonically).
    pub config: serde_json::Value,
}

/// A stage's output item.
#[derive(Clone, Debug)]
pub enum Artifact {
    /// Written as `<name>.parquet`.
    Table(Table, Vec<(String, String)>),
    /// Written as `<name>.json`.
    Json(serde_json::Value),
    /// Written as `<name>` verbatim (e.g. `model.osim`, `report.html`).
    File(Vec<u8>),
}

impl Artifact {
    pub fn table(t: Table) -> Self {
        Artifact::Table(t, Vec::new())
    }
    pub fn file_name(&self, name: &str) -> String {
        match self {
            Artifact::Table(..) => format!("{name}.parquet"),
            Artifact::Json(_) => format!("{name}.json"),
            Artifact::File(_) => name.to_string(),
        }
    }
}

/// Named artifacts of one node, plus human notes (warnings) kept in the manifest.
#[derive(Clone, Debug, Default)]
pub struct Outputs {
    pub items: BTreeMap<String, Artifact>,
    pub notes: Vec<String>,
}

impl Outputs {
    pub fn new() -> Self {
        Self::default()
    }
    pub fn table(&mut self, name: &str, t: Table) -> &mut Self {
        self.items.insert(name.to_string(), Artifact::table(t));
        self
    }
    pub fn json(&mut self, name: &str, v: serde_json::Value) -> &mut Self {
        self.items.insert(name.to_string(), Artifact::Json(v));
        self
    }
    pub fn file(&mut self, name: &str, bytes: Vec<u8>) -> &mut Self {
        self.items.insert(name.to_string(), Artifact::File(bytes));
        self
    }
    pub fn note(&mut self, s: impl Into<String>) -> &mut Self {
        self.notes.push(s.into());
        self
    }
}

#[derive(Debug)]
pub enum StageError {
    /// Bad input data or configuration: the message names the file/parameter and what is wrong.
    Input(String),
    /// A solver or fit did not succeed; nothing is cached.
    Failed(String),
    /// Something that should not happen.
    Internal(String),
}

impl fmt::Display for StageError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            StageError::Input(s) => write!(f, "{s}"),
            StageError::Failed(s) => write!(f, "did not succeed: {s}"),
            StageError::Internal(s) => write!(f, "internal error: {s}"),
        }
    }
}

impl std::error::Error for StageError {}

impl StageError {
    pub fn input(s: impl fmt::Display) -> Self {
        StageError::Input(s.to_string())
    }
}

/// Read access to a node's declared inputs while it runs: its typed configuration (the very
/// JSON its key hashes), its declared files and its declared upstream artifacts. A stage's
/// `run` sees nothing else, so it cannot read a setting its key does not cover.
pub struct Inputs<'a> {
    pub node: &'a NodeId,
    pub plan: &'a NodePlan,
    /// Folder that relative file names in the configuration are resolved against.
    pub(crate) base: PathBuf,
    pub(crate) upstream: BTreeMap<NodeId, PathBuf>,
}

impl<'a> Inputs<'a> {
    pub fn unit(&self) -> &str {
        &self.node.unit
    }
    pub fn config(&self) -> &serde_json::Value {
        &self.plan.config
    }
    pub fn files(&self) -> &[PathBuf] {
        &self.plan.files
    }

    /// The node's configuration as the stage's own type (deserialised from the hashed JSON).
    pub fn config_as<T: serde::de::DeserializeOwned>(&self) -> Result<T, StageError> {
        serde_json::from_value(self.plan.config.clone())
            .map_err(|e| StageError::Internal(format!("{}: configuration: {e}", self.node)))
    }

    /// A declared input file by the name the configuration gives it (relative to the session
    /// folder, or absolute). A file the plan did not declare (and so the key does not hash) is
    /// refused.
    pub fn file(&self, name: &Path) -> Result<PathBuf, StageError> {
        let p = if name.is_absolute() {
            name.to_path_buf()
        } else {
            self.base.join(name)
        };
        if self.plan.files.iter().any(|f| *f == p) {
            Ok(p)
        } else {
            Err(StageError::Internal(format!(
                "{} read {}, which it did not declare",
                self.node,
                name.display()
            )))
        }
    }

    fn dir(&self, dep: &NodeId) -> Result<&Path, StageError> {
        self.upstream
            .get(dep)
            .map(|p| p.as_path())
            .ok_or_else(|| StageError::Internal(format!("{} read {dep}, which it did not declare", self.node)))
    }

    /// Path of an upstream artifact file (e.g. `name.parquet`), checked to exist.
    pub fn path(&self, dep: &NodeId, file_name: &str) -> Result<PathBuf, StageError> {
        let p = self.dir(dep)?.join(file_name);
        if p.exists() {
            Ok(p)
        } else {
            Err(StageError::Internal(format!("{dep} has no artifact {file_name}")))
        }
    }

    /// Whether an upstream node produced an artifact file.
    pub fn has(&self, dep: &NodeId, file_name: &str) -> bool {
        self.dir(dep).map(|d| d.join(file_name).exists()).unwrap_or(false)
    }

    pub fn table(&self, dep: &NodeId, name: &str) -> Result<Table, StageError> {
        let p = self.path(dep, &format!("{name}.parquet"))?;
        super::parquet_io::read(&p).map_err(|e| StageError::Internal(e.to_string()))
    }

    pub fn json(&self, dep: &NodeId, name: &str) -> Result<serde_json::Value, StageError> {
        let p = self.path(dep, &format!("{name}.json"))?;
        let s = std::fs::read_to_string(&p).map_err(|e| StageError::Internal(format!("{}: {e}", p.display())))?;
        serde_json::from_str(&s).map_err(|e| StageError::Internal(format!("{}: {e}", p.display())))
    }
}

/// A settings table a stage owns in the session file (`[table]`): its name and its check,
/// which takes the table as written (absent: `None`) and returns it with every default filled
/// in (the canonical form the stage plans from), or why it is wrong. The session refuses
/// tables that no registered stage owns, so a new stage brings its table with it.
#[derive(Clone, Copy)]
pub struct Settings {
    pub table: &'static str,
    pub check: fn(Option<serde_json::Value>) -> Result<serde_json::Value, String>,
}

impl Settings {
    /// The table of a settings type `T` (serde; unknown keys refused by `T`), checked by
    /// `T`'s own `validate`.
    pub fn of<T: Validate>(table: &'static str) -> Settings {
        fn check<T: Validate>(v: Option<serde_json::Value>) -> Result<serde_json::Value, String> {
            let t: T = match v {
                Some(v) => serde_json::from_value(v).map_err(|e| e.to_string())?,
                None => T::default(),
            };
            t.validate()?;
            Ok(serde_json::to_value(&t).expect("settings serialise"))
        }
        Settings {
            table,
            check: check::<T>,
        }
    }
}

/// A stage's settings type: serde both ways, a default for an absent table, and a check of
/// the values (the error names the key and why, e.g. `profile: no profile 'x'`).
pub trait Validate: serde::Serialize + serde::de::DeserializeOwned + Default {
    fn validate(&self) -> Result<(), String> {
        Ok(())
    }
}

/// A stage as the engine sees it. `C` is the session context the stage *plans* from; `run`
/// never sees it: everything it reads is in its plan (configuration, files, upstream nodes),
/// so its key covers exactly what it reads.
pub trait StageDef<C>: Send + Sync {
    /// Short snake_case name used on the CLI (`ingest`, `sync`, ...).
    fn name(&self) -> &'static str;
    /// A manual epoch (the code fingerprint already reruns a stage whose code changed).
    fn version(&self) -> u32 {
        1
    }
    /// Fingerprint of the code that computes the stage's results: component (crate or
    /// module) -> content hash. Part of every key, so a rebuilt gaitlab reruns what its
    /// changes affect (adapters: `super::code!()`).
    fn code(&self) -> BTreeMap<String, String>;
    /// One-line description for `gaitlab stages`.
    fn about(&self) -> &'static str {
        ""
    }
    /// The settings table this stage owns in the session file, if any (see [`Settings`]).
    fn settings(&self) -> Option<Settings> {
        None
    }
    /// The nodes of this stage for a session (one per applicable trial, or one `session` node).
    fn plan(&self, ctx: &C) -> Result<Vec<NodePlan>, String>;
    /// Compute the outputs from the declared inputs alone.
    fn run(&self, inputs: &Inputs) -> Result<Outputs, StageError>;
}
