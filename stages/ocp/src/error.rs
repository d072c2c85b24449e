//! Error type of the crate. Every bad input (inconsistent bounds, mismatched sizes, unknown
//! variable indices, empty meshes) is reported as an [`OcpError`]; nothing panics on user input.

use std::fmt;

/// Errors raised while building, transcribing or solving an optimal-control problem.
#[derive(Debug, Clone, PartialEq)]
pub enum OcpError {
    /// A bound pair is invalid (lower > upper, or NaN).
    InvalidBounds { what: String, lower: f64, upper: f64 },
    /// Two sizes that must agree do not.
    SizeMismatch { what: String, expected: usize, got: usize },
    /// A variable/state/control/parameter index is out of range.
    IndexOutOfRange { what: String, index: usize, len: usize },
    /// A value that must be finite/positive is not.
    InvalidValue { what: String, value: f64 },
    /// A problem-level inconsistency (missing dynamics, bad mesh, …).
    Invalid(String),
}

impl fmt::Display for OcpError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            OcpError::InvalidBounds { what, lower, upper } => {
                write!(f, "invalid bounds for {what}: lower {lower} > upper {upper} (or NaN)")
            }
            OcpError::SizeMismatch { what, expected, got } => {
                write!(f, "size mismatch for {what}: expected {expected}, got {got}")
            }
            OcpError::IndexOutOfRange { what, index, len } => {
                write!(f, "index {index} out of range for {what} (length {len})")
            }
            OcpError::InvalidValue { what, value } => write!(f, "invalid value for {what}: {value}"),
            OcpError::Invalid(s) => write!(f, "{s}"),
        }
    }
}

impl std::error::Error for OcpError {}

/// Result alias of the crate.
pub type Result<T> = std::result::Result<T, OcpError>;

pub(crate) fn check_len(what: &str, expected: usize, got: usize) -> Result<()> {
    if expected != got {
        return Err(OcpError::SizeMismatch {
            what: what.to_string(),
            expected,
            got,
        });
    }
    Ok(())
}

pub(crate) fn check_index(what: &str, index: usize, len: usize) -> Result<()> {
    if index >= len {
        return Err(OcpError::IndexOutOfRange {
            what: what.to_string(),
            index,
            len,
        });
    }
    Ok(())
}

pub(crate) fn check_finite(what: &str, value: f64) -> Result<()> {
    if !value.is_finite() {
        return Err(OcpError::InvalidValue {
            what: what.to_string(),
            value,
        });
    }
    Ok(())
}
