//! Error type of the crate: every variant names the file and the item it is about.

use std::fmt;
use std::path::{Path, PathBuf};

/// Everything that can go wrong in scaling, IK, ID and the setup-file commands.
#[derive(Debug, Clone, PartialEq)]
pub enum FitError {
    /// A file could not be read or written.
    Io { path: PathBuf, msg: String },
    /// A setup / task / loads XML file is malformed or lacks an item.
    Setup { file: PathBuf, item: String, msg: String },
    /// Input data (TRC, MOT, model) lack something the task needs, or have bad values.
    Data { file: PathBuf, item: String, msg: String },
    /// The requested time range does not overlap the data.
    TimeRange {
        file: PathBuf,
        requested: [f64; 2],
        available: [f64; 2],
    },
    /// A model could not be built or imported.
    Model { file: PathBuf, msg: String },
    /// Numerical failure (non-finite values, singular systems).
    Numeric(String),
}

impl FitError {
    pub(crate) fn io(path: &Path, e: impl fmt::Display) -> Self {
        FitError::Io {
            path: path.to_path_buf(),
            msg: e.to_string(),
        }
    }
    pub(crate) fn setup(file: &Path, item: impl Into<String>, msg: impl Into<String>) -> Self {
        FitError::Setup {
            file: file.to_path_buf(),
            item: item.into(),
            msg: msg.into(),
        }
    }
    pub(crate) fn data(file: &Path, item: impl Into<String>, msg: impl Into<String>) -> Self {
        FitError::Data {
            file: file.to_path_buf(),
            item: item.into(),
            msg: msg.into(),
        }
    }
    pub(crate) fn model(file: &Path, msg: impl fmt::Display) -> Self {
        FitError::Model {
            file: file.to_path_buf(),
            msg: msg.to_string(),
        }
    }
}

impl fmt::Display for FitError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            FitError::Io { path, msg } => write!(f, "{}: {msg}", path.display()),
            FitError::Setup { file, item, msg } => write!(f, "{}: <{item}>: {msg}", file.display()),
            FitError::Data { file, item, msg } => write!(f, "{}: '{item}': {msg}", file.display()),
            FitError::TimeRange {
                file,
                requested,
                available,
            } => write!(
                f,
                "{}: time range [{}, {}] is outside the data, which span [{}, {}]",
                file.display(),
                requested[0],
                requested[1],
                available[0],
                available[1]
            ),
            FitError::Model { file, msg } => write!(f, "{}: model: {msg}", file.display()),
            FitError::Numeric(m) => write!(f, "numerical failure: {m}"),
        }
    }
}

impl std::error::Error for FitError {}

/// Crate result alias.
pub type Result<T> = std::result::Result<T, FitError>;

/// The setup readers' errors keep their meaning (and message).
impl From<gaitlab_opensim::xml::XmlError> for FitError {
    fn from(e: gaitlab_opensim::xml::XmlError) -> Self {
        use gaitlab_opensim::xml::XmlError;
        match e {
            XmlError::Io { path, msg } => FitError::Io { path, msg },
            XmlError::Setup { file, item, msg } => FitError::Setup { file, item, msg },
            XmlError::Model { file, msg } => FitError::Model { file, msg },
        }
    }
}
