//! Text-file plumbing shared by the text formats (the crutch load-cell CSV here, OpenSim
//! TRC/MOT/STO in gaitlab-opensim): the error type [`IoError`] and line/cell helpers.

use std::fmt;
use std::path::{Path, PathBuf};

/// Error of every reader and writer of a text format (this crate's load-cell CSV,
/// gaitlab-opensim's TRC/MOT/STO).
#[derive(Debug)]
pub enum IoError {
    /// The file could not be opened, read or written.
    Io { path: PathBuf, source: std::io::Error },
    /// The content is malformed. `line` is 1-based; 0 means the file as a whole.
    Parse { path: PathBuf, line: usize, msg: String },
    /// The file is of a kind this crate recognises but does not read (e.g. HDF5).
    Unsupported { path: PathBuf, msg: String },
    /// The data handed to a writer cannot be written (e.g. a label containing a tab).
    InvalidData { path: PathBuf, msg: String },
}

impl IoError {
    pub fn parse(path: &Path, line: usize, msg: impl Into<String>) -> Self {
        IoError::Parse {
            path: path.to_path_buf(),
            line,
            msg: msg.into(),
        }
    }
    pub fn invalid(path: &Path, msg: impl Into<String>) -> Self {
        IoError::InvalidData {
            path: path.to_path_buf(),
            msg: msg.into(),
        }
    }
    pub fn io(path: &Path, source: std::io::Error) -> Self {
        IoError::Io {
            path: path.to_path_buf(),
            source,
        }
    }
    /// The file the error is about.
    pub fn path(&self) -> &Path {
        match self {
            IoError::Io { path, .. }
            | IoError::Parse { path, .. }
            | IoError::Unsupported { path, .. }
            | IoError::InvalidData { path, .. } => path,
        }
    }
}

impl fmt::Display for IoError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            IoError::Io { path, source } => write!(f, "{}: {source}", path.display()),
            IoError::Parse { path, line: 0, msg } => write!(f, "{}: {msg}", path.display()),
            IoError::Parse { path, line, msg } => write!(f, "{}:{line}: {msg}", path.display()),
            IoError::Unsupported { path, msg } => write!(f, "{}: unsupported: {msg}", path.display()),
            IoError::InvalidData { path, msg } => write!(f, "{}: cannot write: {msg}", path.display()),
        }
    }
}

impl std::error::Error for IoError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            IoError::Io { source, .. } => Some(source),
            _ => None,
        }
    }
}

/// Read a text file (invalid UTF-8 is replaced, not fatal) into lines without `\r`/`\n`.
pub fn read_lines(path: &Path) -> Result<Vec<String>, IoError> {
    let bytes = std::fs::read(path).map_err(|e| IoError::io(path, e))?;
    Ok(lines_of(&bytes))
}

/// The lines of a file's content, as [`read_lines`] splits them.
pub fn lines_of(bytes: &[u8]) -> Vec<String> {
    let text = String::from_utf8_lossy(bytes);
    text.split('\n')
        .map(|l| l.strip_suffix('\r').unwrap_or(l).to_string())
        .collect()
}

pub fn write_text(path: &Path, text: &str) -> Result<(), IoError> {
    std::fs::write(path, text).map_err(|e| IoError::io(path, e))
}

/// Cells of a line: split on tabs when the line has any (cells trimmed, blanks kept),
/// otherwise on runs of whitespace.
pub fn cells(line: &str) -> Vec<&str> {
    if line.contains('\t') {
        line.split('\t').map(str::trim).collect()
    } else {
        line.split_whitespace().collect()
    }
}

/// Parse one numeric cell; blank → NaN. Accepts `NaN`, `nan`, `inf`, `-inf`.
pub fn parse_cell(cell: &str) -> Result<f64, String> {
    let c = cell.trim();
    if c.is_empty() {
        return Ok(f64::NAN);
    }
    c.parse::<f64>().map_err(|_| format!("cannot parse '{c}' as a number"))
}

/// Shortest text that parses back to exactly `v` (`NaN`, `inf`, `-inf` for non-finite).
pub fn format_f64(v: f64) -> String {
    if v.is_nan() {
        "NaN".into()
    } else if v.is_infinite() {
        if v > 0.0 {
            "inf".into()
        } else {
            "-inf".into()
        }
    } else if v == 0.0 || (1e-5..1e16).contains(&v.abs()) {
        format!("{v}")
    } else {
        format!("{v:e}")
    }
}

pub fn check_label(path: &Path, what: &str, label: &str) -> Result<(), IoError> {
    if label.is_empty() || label.chars().any(|c| c == '\t' || c == '\n' || c == '\r') {
        return Err(IoError::invalid(
            path,
            format!("{what} {label:?} is empty or contains a tab/newline"),
        ));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn format_f64_round_trips() {
        for v in [
            0.0,
            -0.0,
            1.0,
            0.1,
            1.0 / 3.0,
            1e-7,
            -2.5e-300,
            6.02e23,
            123456.789,
            f64::MAX,
            f64::MIN_POSITIVE,
        ] {
            assert_eq!(format_f64(v).parse::<f64>().unwrap().to_bits(), v.to_bits(), "{v}");
        }
        assert_eq!(format_f64(f64::NAN), "NaN");
        assert_eq!(format_f64(0.25), "0.25");
    }
}
