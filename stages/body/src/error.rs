//! Error type of the crate.

use std::fmt;

/// Everything that can go wrong when building, importing, or evaluating a model.
#[derive(Debug, Clone, PartialEq)]
pub enum BodyError {
    /// File could not be read or written.
    Io(String),
    /// XML could not be parsed or lacks a required element.
    Osim(String),
    /// The model description is inconsistent (unknown body, cycle, duplicate name, ...).
    Model(String),
    /// A variant string/spec could not be parsed or applied.
    Variant(String),
    /// Input data (motion rows, state vectors) have the wrong shape or unknown names.
    Input(String),
}

impl fmt::Display for BodyError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            BodyError::Io(m) => write!(f, "I/O error: {m}"),
            BodyError::Osim(m) => write!(f, "OpenSim model error: {m}"),
            BodyError::Model(m) => write!(f, "model error: {m}"),
            BodyError::Variant(m) => write!(f, "variant error: {m}"),
            BodyError::Input(m) => write!(f, "input error: {m}"),
        }
    }
}

impl std::error::Error for BodyError {}

/// Crate result alias.
pub type Result<T> = std::result::Result<T, BodyError>;
