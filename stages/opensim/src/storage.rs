//! OpenSim storage files (`.mot`, `.sto`), read and write: header lines up to `endheader`
//! (`key=value`, an optional name line first as in the classic `.mot`/`.sto`, free text
//! allowed), then the column-label row (first label `time`) and the rows. Both the classic
//! layout (`name`, `version=1`, `nRows`, `nColumns`, `inDegrees`) and the OpenSim 4.x
//! `TimeSeriesTable` layout (`DataType=double`, `version=3`, `OpenSimVersion=…`) are read.
//! The time column is renamed `time_s` in the [`Storage::table`] and back to `time` on write.
//!
//! Every error is an [`IoError`] naming the file and, for content errors, the 1-based line.

use std::path::Path;

use gaitlab_mocap::text::{cells, check_label, format_f64, lines_of, parse_cell, read_lines, write_text, IoError};
use gaitlab_table::Table;

/// An OpenSim storage file (`.mot` / `.sto`).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Storage {
    /// The name line of the classic layout (empty when the file has none).
    pub name: String,
    /// Header lines before `endheader`, in file order, as `(key, value)`; free-text and blank
    /// lines are kept with an empty key and the line as value. `nRows`, `nColumns` and
    /// `inDegrees` are kept here too but [`write_storage`] rewrites them from the data and
    /// from [`Storage::in_degrees`].
    pub header: Vec<(String, String)>,
    /// `inDegrees=yes|no`, `None` when the header has no such key.
    pub in_degrees: Option<bool>,
    /// Columns; the first is `time_s` (the file's `time`).
    pub table: Table,
}

impl Storage {
    /// A storage with the classic header (`version=1`, `nRows`, `nColumns`, `inDegrees`).
    pub fn new(name: impl Into<String>, in_degrees: Option<bool>, table: Table) -> Self {
        Storage {
            name: name.into(),
            header: vec![("version".into(), "1".into())],
            in_degrees,
            table,
        }
    }
    /// Value of a header key (case-sensitive, as OpenSim).
    pub fn header_value(&self, key: &str) -> Option<&str> {
        self.header.iter().find(|(k, _)| k == key).map(|(_, v)| v.as_str())
    }
    /// Whether the rotational values of the file `path` are in degrees, by OpenSim `Storage`'s
    /// rule: `inDegrees` when the header has it; otherwise (default no) degrees only for a
    /// `.mot` file without a `version` line (< 1, the SIMM convention).
    pub fn in_degrees_or_legacy(&self, path: &Path) -> bool {
        let legacy_mot =
            self.header_value("version").is_none() && path.extension().is_some_and(|e| e.eq_ignore_ascii_case("mot"));
        self.in_degrees.unwrap_or(legacy_mot)
    }
}

/// Read a `.mot` or `.sto` file. The time column (`time`) becomes `time_s`.
pub fn read_storage(path: impl AsRef<Path>) -> Result<Storage, IoError> {
    let path = path.as_ref();
    parse_storage_lines(path, read_lines(path)?)
}

/// [`read_storage`] on the content `bytes` of the file `path` (named in errors, never opened).
pub fn parse_storage(path: &Path, bytes: &[u8]) -> Result<Storage, IoError> {
    parse_storage_lines(path, lines_of(bytes))
}

fn parse_storage_lines(path: &Path, lines: Vec<String>) -> Result<Storage, IoError> {
    let err = |line: usize, msg: String| IoError::parse(path, line, msg);
    let end = lines
        .iter()
        .position(|l| l.trim().eq_ignore_ascii_case("endheader"))
        .ok_or_else(|| err(0, "no 'endheader' line: not an OpenSim storage file".into()))?;

    let mut name = String::new();
    let mut header = Vec::new();
    let mut header_ln = Vec::new(); // 1-based line of each header entry
    for (i, line) in lines[..end].iter().enumerate() {
        let l = line.trim();
        match l.split_once('=') {
            Some((k, v)) => header.push((k.trim().to_string(), v.trim().to_string())),
            None if i == 0 => {
                name = l.to_string();
                continue;
            }
            None => header.push((String::new(), l.to_string())),
        }
        header_ln.push(i + 1);
    }
    let find = |key: &str| {
        header
            .iter()
            .position(|(k, _)| k.eq_ignore_ascii_case(key))
            .map(|i| (header_ln[i], header[i].1.as_str()))
    };
    let in_degrees = match find("inDegrees") {
        None => None,
        Some((ln, v)) => match v.to_ascii_lowercase().as_str() {
            "yes" | "true" | "1" => Some(true),
            "no" | "false" | "0" => Some(false),
            _ => return Err(err(ln, format!("inDegrees='{v}' should be yes or no"))),
        },
    };
    if let Some((ln, v)) = find("DataType") {
        if !v.eq_ignore_ascii_case("double") {
            return Err(IoError::Unsupported {
                path: path.to_path_buf(),
                msg: format!("line {}: DataType={v}; only scalar (double) columns are read", ln),
            });
        }
    }
    let count = |key: &str| -> Result<Option<usize>, IoError> {
        match find(key) {
            None => Ok(None),
            Some((ln, v)) => v
                .parse::<usize>()
                .map(Some)
                .map_err(|_| err(ln, format!("{key}='{v}' is not a non-negative integer"))),
        }
    };
    let n_rows_hdr = count("nRows")?;
    let n_cols_hdr = count("nColumns")?;

    // column labels: first non-blank line after endheader
    let mut i = end + 1;
    while i < lines.len() && lines[i].trim().is_empty() {
        i += 1;
    }
    if i >= lines.len() {
        return Err(err(end + 1, "no column-label line after 'endheader'".into()));
    }
    let label_ln = i + 1;
    let labels: Vec<String> = cells(lines[i].trim_end()).iter().map(|s| s.to_string()).collect();
    if !labels[0].eq_ignore_ascii_case("time") {
        return Err(err(
            label_ln,
            format!("first column label is '{}', expected 'time'", labels[0]),
        ));
    }
    if let Some(k) = labels.iter().position(|l| l.is_empty()) {
        return Err(err(label_ln, format!("column {} has an empty label", k + 1)));
    }
    let mut seen = std::collections::HashSet::new();
    for (a, l) in labels.iter().enumerate() {
        if !seen.insert(l.as_str()) || (a > 0 && l == "time_s") {
            return Err(err(label_ln, format!("column label '{l}' appears twice")));
        }
    }
    if let Some(nc) = n_cols_hdr {
        if nc != labels.len() {
            return Err(err(
                label_ln,
                format!("header says nColumns={nc} but {} column labels follow", labels.len()),
            ));
        }
    }
    let nc = labels.len();
    let mut cols: Vec<Vec<f64>> = vec![Vec::new(); nc];
    let mut n_rows = 0;
    for (j, line) in lines.iter().enumerate().skip(i + 1) {
        let l = line.trim_end();
        if l.trim().is_empty() {
            continue;
        }
        let ln = j + 1;
        n_rows += 1;
        let c = cells(l);
        if c.len() != nc {
            return Err(err(
                ln,
                format!("row {n_rows} has {} columns, header has {nc}", c.len()),
            ));
        }
        for (k, cell) in c.iter().enumerate() {
            let v = parse_cell(cell)
                .map_err(|e| err(ln, format!("row {n_rows}, column {} ('{}'): {e}", k + 1, labels[k])))?;
            cols[k].push(v);
        }
    }
    if let Some(nr) = n_rows_hdr {
        if nr != n_rows {
            return Err(err(
                0,
                format!("header says nRows={nr} but the file has {n_rows} data rows"),
            ));
        }
    }
    let mut table = Table::new();
    for (k, (label, col)) in labels.into_iter().zip(cols).enumerate() {
        let label = if k == 0 { "time_s".to_string() } else { label };
        table.push(label, col).map_err(|e| err(label_ln, e.to_string()))?;
    }
    Ok(Storage {
        name,
        header,
        in_degrees,
        table,
    })
}

/// Write a storage file: the name line (if any), the header with `nRows`/`nColumns` updated
/// (added when missing, except in the 4.x layout, recognised by an `OpenSimVersion` key),
/// `inDegrees` from [`Storage::in_degrees`], `endheader`, the labels
/// (`time_s` → `time`, written first) and the rows, tab-separated, each number in the shortest
/// form that reads back exactly ([`format_f64`]).
pub fn write_storage(path: impl AsRef<Path>, st: &Storage) -> Result<(), IoError> {
    use std::fmt::Write;
    let path = path.as_ref();
    let t = &st.table;
    let ti = t
        .index_of("time_s")
        .ok_or_else(|| IoError::invalid(path, "the table has no 'time_s' column"))?;
    let order: Vec<usize> = std::iter::once(ti)
        .chain((0..t.n_cols()).filter(|&k| k != ti))
        .collect();
    for &k in &order[1..] {
        check_label(path, "column label", &t.names()[k])?;
    }
    if st.name.contains('=') || st.name.contains('\n') {
        return Err(IoError::invalid(
            path,
            format!("name {:?} contains '=' or a newline", st.name),
        ));
    }
    let (nr, nc) = (t.n_rows(), t.n_cols());
    let yes_no = |b: bool| if b { "yes" } else { "no" };
    let mut s = String::new();
    if !st.name.is_empty() {
        let _ = writeln!(s, "{}", st.name);
    }
    let has = |key: &str| st.header.iter().any(|(k, _)| k.eq_ignore_ascii_case(key));
    let (mut wrote_rows, mut wrote_cols, mut wrote_deg) = (false, false, false);
    for (k, v) in &st.header {
        if k.is_empty() {
            let _ = writeln!(s, "{v}");
        } else if k.eq_ignore_ascii_case("nRows") {
            let _ = writeln!(s, "{k}={nr}");
            wrote_rows = true;
        } else if k.eq_ignore_ascii_case("nColumns") {
            let _ = writeln!(s, "{k}={nc}");
            wrote_cols = true;
        } else if k.eq_ignore_ascii_case("inDegrees") {
            if let Some(d) = st.in_degrees {
                let _ = writeln!(s, "{k}={}", yes_no(d));
            }
            wrote_deg = true;
        } else {
            let _ = writeln!(s, "{k}={v}");
        }
    }
    let classic = !has("OpenSimVersion");
    if classic && !wrote_rows {
        let _ = writeln!(s, "nRows={nr}");
    }
    if classic && !wrote_cols {
        let _ = writeln!(s, "nColumns={nc}");
    }
    if let (false, Some(d)) = (wrote_deg, st.in_degrees) {
        let _ = writeln!(s, "inDegrees={}", yes_no(d));
    }
    s.push_str("endheader\ntime");
    for &k in &order[1..] {
        let _ = write!(s, "\t{}", t.names()[k]);
    }
    s.push('\n');
    for r in 0..nr {
        for (j, &k) in order.iter().enumerate() {
            if j > 0 {
                s.push('\t');
            }
            s.push_str(&format_f64(t.column(k)[r]));
        }
        s.push('\n');
    }
    write_text(path, &s)
}
