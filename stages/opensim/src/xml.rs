//! Small helpers for reading OpenSim XML documents (setup files, task sets, loads), and the
//! error of every reader of those documents.

use roxmltree::{Document, Node};
use std::fmt;
use std::path::{Path, PathBuf};

/// What can go wrong reading an OpenSim XML document (setup, task set, loads, scale set,
/// marker set) or the model it names; every variant names the file.
#[derive(Debug, Clone, PartialEq)]
pub enum XmlError {
    /// A file could not be read or written.
    Io { path: PathBuf, msg: String },
    /// A document is malformed or lacks an item.
    Setup { file: PathBuf, item: String, msg: String },
    /// A model could not be imported or built.
    Model { file: PathBuf, msg: String },
}

/// Line breaks of a file's text quoted in a message, escaped: an error stays one line.
fn one_line(s: String) -> String {
    if s.contains(['\n', '\r']) {
        s.replace('\n', "\\n").replace('\r', "\\r")
    } else {
        s
    }
}

impl XmlError {
    pub(crate) fn io(path: &Path, e: impl fmt::Display) -> Self {
        XmlError::Io {
            path: path.to_path_buf(),
            msg: one_line(e.to_string()),
        }
    }
    pub(crate) fn setup(file: &Path, item: impl Into<String>, msg: impl Into<String>) -> Self {
        XmlError::Setup {
            file: file.to_path_buf(),
            item: one_line(item.into()),
            msg: one_line(msg.into()),
        }
    }
    pub(crate) fn model(file: &Path, msg: impl fmt::Display) -> Self {
        XmlError::Model {
            file: file.to_path_buf(),
            msg: one_line(msg.to_string()),
        }
    }
}

impl fmt::Display for XmlError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            XmlError::Io { path, msg } => write!(f, "{}: {msg}", path.display()),
            XmlError::Setup { file, item, msg } => write!(f, "{}: <{item}>: {msg}", file.display()),
            XmlError::Model { file, msg } => write!(f, "{}: model: {msg}", file.display()),
        }
    }
}

impl std::error::Error for XmlError {}

/// Result of the XML readers.
pub type Result<T> = std::result::Result<T, XmlError>;

/// Read a file to a string (error names the file).
pub fn read_text(path: &Path) -> Result<String> {
    std::fs::read_to_string(path).map_err(|e| XmlError::io(path, e))
}

/// Parse XML text (error names the file).
pub fn parse<'a>(path: &Path, text: &'a str) -> Result<Document<'a>> {
    Document::parse(text).map_err(|e| XmlError::setup(path, "xml", e.to_string()))
}

/// The tool / object element of an OpenSim document: the root's first element child when the
/// root is `OpenSimDocument`, else the root itself.
pub fn top<'a, 'i>(doc: &'a Document<'i>) -> Node<'a, 'i> {
    let r = doc.root_element();
    if r.tag_name().name() == "OpenSimDocument" {
        r.children().find(|c| c.is_element()).unwrap_or(r)
    } else {
        r
    }
}

/// First direct child element named `tag`.
pub fn child<'a, 'i>(n: Node<'a, 'i>, tag: &str) -> Option<Node<'a, 'i>> {
    n.children().find(|c| c.is_element() && c.tag_name().name() == tag)
}

/// All direct child elements named `tag`.
pub fn children<'a, 'i>(n: Node<'a, 'i>, tag: &'a str) -> impl Iterator<Item = Node<'a, 'i>> + 'a {
    n.children()
        .filter(move |c| c.is_element() && c.tag_name().name() == tag)
}

/// Trimmed text of a direct child; None when absent, empty or `Unassigned`.
pub fn text<'a>(n: Node<'a, '_>, tag: &str) -> Option<&'a str> {
    let t = child(n, tag)?.text().unwrap_or("").trim();
    if t.is_empty() || t == "Unassigned" {
        None
    } else {
        Some(t)
    }
}

/// Element text of `n` itself, trimmed.
pub fn own_text<'a>(n: Node<'a, '_>) -> &'a str {
    n.text().unwrap_or("").trim()
}

/// Parse a number (accepts `Inf`, `-Inf`, `inf`, `NaN`).
pub fn parse_f64(s: &str) -> Option<f64> {
    match s.trim() {
        "Inf" | "inf" | "Infinity" | "infinity" => Some(f64::INFINITY),
        "-Inf" | "-inf" | "-Infinity" => Some(f64::NEG_INFINITY),
        t => t.parse().ok(),
    }
}

/// A number child (default when absent); bad numbers are errors naming file and tag.
pub fn num(file: &Path, n: Node, tag: &str, default: f64) -> Result<f64> {
    match text(n, tag) {
        None => Ok(default),
        Some(s) => parse_f64(s).ok_or_else(|| XmlError::setup(file, tag, format!("'{s}' is not a number"))),
    }
}

/// A list of numbers.
pub fn nums(file: &Path, n: Node, tag: &str) -> Result<Option<Vec<f64>>> {
    match text(n, tag) {
        None => Ok(None),
        Some(s) => s
            .split_whitespace()
            .map(|t| parse_f64(t).ok_or_else(|| XmlError::setup(file, tag, format!("'{t}' is not a number"))))
            .collect::<Result<Vec<f64>>>()
            .map(Some),
    }
}

/// A boolean child.
pub fn boolean(n: Node, tag: &str, default: bool) -> bool {
    match text(n, tag) {
        Some(s) => matches!(s, "true" | "1" | "True" | "TRUE" | "yes"),
        None => default,
    }
}

/// The objects of a Set element (`<X><objects>...</objects></X>`).
pub fn objects<'a, 'i>(set: Node<'a, 'i>) -> Vec<Node<'a, 'i>> {
    match child(set, "objects") {
        Some(o) => o.children().filter(|c| c.is_element()).collect(),
        None => vec![],
    }
}

/// Resolve a path from a setup file relative to that file's folder (OpenSim changes the
/// working directory to the setup file's parent).
pub fn resolve(setup: &Path, p: &str) -> PathBuf {
    let pb = PathBuf::from(p.trim());
    if pb.is_absolute() {
        pb
    } else {
        setup.parent().unwrap_or(Path::new(".")).join(pb)
    }
}
