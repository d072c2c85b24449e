//! OpenSim text formats: marker trajectories (`.trc`) and storage files (`.mot`, `.sto`),
//! read and write.
//!
//! * **TRC** ([`read_trc`], [`read_trc_file`], [`read_trc_table`], [`write_trc`],
//!   [`write_trc_file`]): the `PathFileType 4 (X/Y/Z)` layout — a name line, a key row
//!   (`DataRate CameraRate NumFrames NumMarkers Units OrigDataRate OrigDataStartFrame
//!   OrigNumFrames`), its value row, the marker-name row (one name per X/Y/Z triplet), the
//!   `X1 Y1 Z1 …` row, then `Frame# Time x y z …` rows. Coordinates are converted from the
//!   file's `Units` (`mm`, `cm`, `m`) to metres. Blank cells (missing markers) become NaN.
//!   Tab- or space-separated (tabs win when a line has any), LF or CRLF.
//!   The file's own time column is kept ([`TrcFile::times_s`], [`read_trc_table`]): OpenSim
//!   example files store 60 Hz times rounded to the millisecond, which `rate_hz` cannot express.
//! * **MOT/STO** ([`read_storage`], [`write_storage`]): header lines up to `endheader`
//!   (`key=value`, an optional name line first as in the classic `.mot`/`.sto`, free text
//!   allowed), then the column-label row (first label `time`) and the rows. Both the classic
//!   layout (`name`, `version=1`, `nRows`, `nColumns`, `inDegrees`) and the OpenSim 4.x
//!   `TimeSeriesTable` layout (`DataType=double`, `version=3`, `OpenSimVersion=…`) are read.
//!   The time column is renamed `time_s` in the [`Storage::table`] and back to `time` on write.
//!
//! Every error is an [`IoError`] naming the file and, for content errors, the 1-based line.

use std::fmt;
use std::path::{Path, PathBuf};

use gaitlab_table::Table;

use crate::types::MarkerData;

/// Error of every reader and writer of this crate's text formats.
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
    pub(crate) fn parse(path: &Path, line: usize, msg: impl Into<String>) -> Self {
        IoError::Parse {
            path: path.to_path_buf(),
            line,
            msg: msg.into(),
        }
    }
    pub(crate) fn invalid(path: &Path, msg: impl Into<String>) -> Self {
        IoError::InvalidData {
            path: path.to_path_buf(),
            msg: msg.into(),
        }
    }
    pub(crate) fn io(path: &Path, source: std::io::Error) -> Self {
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

// ---------------------------------------------------------------- shared text helpers

/// Read a text file (invalid UTF-8 is replaced, not fatal) into lines without `\r`/`\n`.
pub(crate) fn read_lines(path: &Path) -> Result<Vec<String>, IoError> {
    let bytes = std::fs::read(path).map_err(|e| IoError::io(path, e))?;
    let text = String::from_utf8_lossy(&bytes);
    Ok(text
        .split('\n')
        .map(|l| l.strip_suffix('\r').unwrap_or(l).to_string())
        .collect())
}

pub(crate) fn write_text(path: &Path, text: &str) -> Result<(), IoError> {
    std::fs::write(path, text).map_err(|e| IoError::io(path, e))
}

/// Cells of a line: split on tabs when the line has any (cells trimmed, blanks kept),
/// otherwise on runs of whitespace.
fn cells(line: &str) -> Vec<&str> {
    if line.contains('\t') {
        line.split('\t').map(str::trim).collect()
    } else {
        line.split_whitespace().collect()
    }
}

/// Parse one numeric cell; blank → NaN. Accepts `NaN`, `nan`, `inf`, `-inf`.
pub(crate) fn parse_cell(cell: &str) -> Result<f64, String> {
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

fn check_label(path: &Path, what: &str, label: &str) -> Result<(), IoError> {
    if label.is_empty() || label.chars().any(|c| c == '\t' || c == '\n' || c == '\r') {
        return Err(IoError::invalid(
            path,
            format!("{what} {label:?} is empty or contains a tab/newline"),
        ));
    }
    Ok(())
}

// ---------------------------------------------------------------- TRC

/// Length unit of a TRC file's coordinates.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LengthUnit {
    Mm,
    Cm,
    M,
}

impl LengthUnit {
    /// Parse `mm`, `cm`, `m` (also `millimeters`, `meters`, …; case-insensitive).
    pub fn parse(s: &str) -> Option<Self> {
        match s.trim().to_ascii_lowercase().as_str() {
            "mm" | "millimeter" | "millimeters" | "millimetre" | "millimetres" => Some(LengthUnit::Mm),
            "cm" | "centimeter" | "centimeters" | "centimetre" | "centimetres" => Some(LengthUnit::Cm),
            "m" | "meter" | "meters" | "metre" | "metres" => Some(LengthUnit::M),
            _ => None,
        }
    }
    /// Number of file units in one metre (1000 for mm).
    pub fn per_metre(self) -> f64 {
        match self {
            LengthUnit::Mm => 1000.0,
            LengthUnit::Cm => 100.0,
            LengthUnit::M => 1.0,
        }
    }
    pub fn as_str(self) -> &'static str {
        match self {
            LengthUnit::Mm => "mm",
            LengthUnit::Cm => "cm",
            LengthUnit::M => "m",
        }
    }
    /// Decimals written by [`write_trc`]: 1 nm resolution.
    fn decimals(self) -> usize {
        match self {
            LengthUnit::Mm => 6,
            LengthUnit::Cm => 7,
            LengthUnit::M => 9,
        }
    }
}

/// Everything a TRC file holds. `markers` is in metres with `rate_hz = DataRate` and
/// `start_time_s` = the first row's time; `times_s` are the file's own (possibly rounded) times.
#[derive(Clone, Debug, PartialEq)]
pub struct TrcFile {
    /// The file name given on the `PathFileType` line (may be empty).
    pub name: String,
    pub data_rate_hz: f64,
    pub camera_rate_hz: f64,
    /// Units of the coordinates in the file (the data here is always metres).
    pub units: LengthUnit,
    pub orig_data_rate_hz: f64,
    pub orig_data_start_frame: i64,
    pub orig_num_frames: usize,
    /// `Frame#` column.
    pub frame_numbers: Vec<i64>,
    /// `Time` column, as written in the file (s).
    pub times_s: Vec<f64>,
    pub markers: MarkerData,
}

impl TrcFile {
    /// The markers as a table whose `time_s` column holds the file's own times.
    pub fn to_table(&self) -> Table {
        let mut t = self.markers.to_table();
        if let Some(col) = t.get_mut("time_s") {
            col.clone_from(&self.times_s);
        }
        t
    }
}

/// Read a TRC file into [`MarkerData`] (metres). See [`read_trc_file`] for the file's own times.
pub fn read_trc(path: impl AsRef<Path>) -> Result<MarkerData, IoError> {
    read_trc_file(path).map(|t| t.markers)
}

/// Read a TRC file as a table (`time_s` = the file's Time column, `<label>.x|y|z` in metres).
pub fn read_trc_table(path: impl AsRef<Path>) -> Result<Table, IoError> {
    read_trc_file(path).map(|t| t.to_table())
}

/// Read a TRC file with all its header fields, frame numbers and raw times.
pub fn read_trc_file(path: impl AsRef<Path>) -> Result<TrcFile, IoError> {
    let path = path.as_ref();
    let lines = read_lines(path)?;
    let err = |line: usize, msg: String| IoError::parse(path, line, msg);
    if lines.len() < 5 {
        return Err(err(
            0,
            format!("only {} lines; a TRC file has 5 header lines", lines.len()),
        ));
    }
    // line 1: PathFileType 4 (X/Y/Z) name  (spaces and tabs mixed in real files; the name may
    // contain spaces: it is the rest of the line after "(X/Y/Z)")
    let first = lines[0].trim();
    if !first
        .split_whitespace()
        .next()
        .is_some_and(|c| c.eq_ignore_ascii_case("PathFileType"))
    {
        return Err(err(
            1,
            "not a TRC file: the first line should start with 'PathFileType'".into(),
        ));
    }
    let name = match first.find(')') {
        Some(k) => first[k + 1..].trim().to_string(),
        None => first.split_whitespace().nth(3).unwrap_or("").to_string(),
    };

    // lines 2–3: keys and values (values may be separated by several tabs)
    let keys: Vec<&str> = lines[1].split_whitespace().collect();
    let vals: Vec<&str> = lines[2].split_whitespace().collect();
    if keys.len() != vals.len() {
        return Err(err(
            3,
            format!("{} header values for {} header keys on line 2", vals.len(), keys.len()),
        ));
    }
    let get = |key: &str| keys.iter().position(|k| k.eq_ignore_ascii_case(key)).map(|i| vals[i]);
    let num = |key: &str| -> Result<Option<f64>, IoError> {
        match get(key) {
            None => Ok(None),
            Some(v) => v
                .parse::<f64>()
                .map(Some)
                .map_err(|_| err(3, format!("header value {key}='{v}' is not a number"))),
        }
    };
    let required =
        |key: &str| -> Result<f64, IoError> { num(key)?.ok_or_else(|| err(2, format!("header key '{key}' missing"))) };
    let data_rate_hz = required("DataRate")?;
    if !(data_rate_hz > 0.0 && data_rate_hz.is_finite()) {
        return Err(err(3, format!("DataRate={data_rate_hz} must be positive")));
    }
    let num_frames = required("NumFrames")?;
    let num_markers = required("NumMarkers")?;
    let units_str = get("Units").ok_or_else(|| err(2, "header key 'Units' missing".into()))?;
    let units =
        LengthUnit::parse(units_str).ok_or_else(|| err(3, format!("Units='{units_str}' is not one of mm, cm, m")))?;
    let camera_rate_hz = num("CameraRate")?.unwrap_or(data_rate_hz);
    let orig_data_rate_hz = num("OrigDataRate")?.unwrap_or(data_rate_hz);
    let orig_data_start_frame = num("OrigDataStartFrame")?.unwrap_or(1.0) as i64;
    let orig_num_frames = num("OrigNumFrames")?.unwrap_or(num_frames) as usize;

    // line 4: Frame# Time name … ; line 5: X1 Y1 Z1 …
    let labels: Vec<String> = cells(&lines[3])
        .iter()
        .skip(2)
        .filter(|c| !c.is_empty())
        .map(|c| c.to_string())
        .collect();
    if labels.len() as f64 != num_markers {
        return Err(err(
            4,
            format!(
                "NumMarkers={num_markers} but the marker-name row lists {} markers",
                labels.len()
            ),
        ));
    }
    let n_coord = cells(&lines[4]).iter().filter(|c| !c.is_empty()).count();
    if n_coord < 3 * labels.len() {
        let m = n_coord / 3;
        return Err(err(
            5,
            format!(
                "marker column for '{}' missing: the X/Y/Z row has {n_coord} labels, {} markers need {}",
                labels[m],
                labels.len(),
                3 * labels.len()
            ),
        ));
    }

    let nm = labels.len();
    let scale = 1.0 / units.per_metre();
    let mut frame_numbers = Vec::new();
    let mut times_s = Vec::new();
    let mut xyz_m = Vec::new();
    for (i, line) in lines.iter().enumerate().skip(5) {
        let ln = i + 1;
        if line.trim().is_empty() {
            continue;
        }
        let c = cells(line);
        let need = 2 + 3 * nm;
        if c.len() < need {
            let what = match labels.get((c.len().max(2) - 2) / 3) {
                Some(l) if c.len() >= 2 => format!("marker column for '{l}' missing"),
                _ => "Frame# or Time missing".to_string(),
            };
            return Err(err(
                ln,
                format!(
                    "row has {} columns, expected {need} (Frame#, Time, 3 x {nm} markers): {what}",
                    c.len()
                ),
            ));
        }
        if let Some(k) = c[need..].iter().position(|s| !s.is_empty()) {
            return Err(err(
                ln,
                format!(
                    "row has a value '{}' in column {} beyond the {nm} markers",
                    c[need + k],
                    need + k + 1
                ),
            ));
        }
        let frame = parse_cell(c[0]).map_err(|e| err(ln, format!("Frame#: {e}")))?;
        if !(frame.is_finite() && frame.fract() == 0.0) {
            return Err(err(ln, format!("Frame# '{}' is not an integer", c[0])));
        }
        let t = parse_cell(c[1]).map_err(|e| err(ln, format!("Time: {e}")))?;
        if !t.is_finite() {
            return Err(err(ln, format!("Time '{}' is not a finite number", c[1])));
        }
        frame_numbers.push(frame as i64);
        times_s.push(t);
        for (m, label) in labels.iter().enumerate() {
            let mut p = [0.0; 3];
            for k in 0..3 {
                let col = 2 + 3 * m + k;
                p[k] = parse_cell(c[col])
                    .map_err(|e| err(ln, format!("column {} ({label}.{}): {e}", col + 1, ["x", "y", "z"][k])))?
                    * scale;
            }
            xyz_m.push(p);
        }
    }
    if times_s.len() as f64 != num_frames {
        return Err(err(
            0,
            format!(
                "header says NumFrames={num_frames} but the file has {} data rows",
                times_s.len()
            ),
        ));
    }
    let n_frames = times_s.len();
    Ok(TrcFile {
        name,
        data_rate_hz,
        camera_rate_hz,
        units,
        orig_data_rate_hz,
        orig_data_start_frame,
        orig_num_frames,
        frame_numbers,
        markers: MarkerData {
            rate_hz: data_rate_hz,
            start_time_s: times_s.first().copied().unwrap_or(0.0),
            labels,
            n_frames,
            xyz_m,
        },
        times_s,
    })
}

/// Write markers (metres) as a tab-separated TRC in `units`; times from `rate_hz` and
/// `start_time_s`, frames numbered from 1. NaN coordinates are written as blank cells.
pub fn write_trc(path: impl AsRef<Path>, markers: &MarkerData, units: LengthUnit) -> Result<(), IoError> {
    let name = path
        .as_ref()
        .file_name()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    let n = markers.n_frames;
    write_trc_file(
        path,
        &TrcFile {
            name,
            data_rate_hz: markers.rate_hz,
            camera_rate_hz: markers.rate_hz,
            units,
            orig_data_rate_hz: markers.rate_hz,
            orig_data_start_frame: 1,
            orig_num_frames: n,
            frame_numbers: (1..=n as i64).collect(),
            times_s: markers.times_s(),
            markers: markers.clone(),
        },
    )
}

/// Write a [`TrcFile`] as it is: its own frame numbers, times, header fields and `units`.
/// Coordinates are written with 1 nm resolution (6 decimals in mm), times in full precision.
pub fn write_trc_file(path: impl AsRef<Path>, trc: &TrcFile) -> Result<(), IoError> {
    use std::fmt::Write;
    let path = path.as_ref();
    let md = &trc.markers;
    let nm = md.labels.len();
    if md.xyz_m.len() != md.n_frames * nm {
        return Err(IoError::invalid(
            path,
            format!(
                "xyz_m has {} points, n_frames x markers = {} x {nm}",
                md.xyz_m.len(),
                md.n_frames
            ),
        ));
    }
    if trc.times_s.len() != md.n_frames || trc.frame_numbers.len() != md.n_frames {
        return Err(IoError::invalid(
            path,
            format!(
                "{} times and {} frame numbers for {} frames",
                trc.times_s.len(),
                trc.frame_numbers.len(),
                md.n_frames
            ),
        ));
    }
    for l in &md.labels {
        check_label(path, "marker label", l)?;
    }
    check_label(path, "file name", if trc.name.is_empty() { "-" } else { &trc.name })?;
    let (per_m, dec) = (trc.units.per_metre(), trc.units.decimals());
    let mut s = String::with_capacity(64 + md.n_frames * (16 + nm * 36));
    let r = format_f64;
    let _ = writeln!(s, "PathFileType\t4\t(X/Y/Z)\t{}", trc.name);
    s.push_str("DataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits\tOrigDataRate\tOrigDataStartFrame\tOrigNumFrames\n");
    let _ = writeln!(
        s,
        "{}\t{}\t{}\t{nm}\t{}\t{}\t{}\t{}",
        r(trc.data_rate_hz),
        r(trc.camera_rate_hz),
        md.n_frames,
        trc.units.as_str(),
        r(trc.orig_data_rate_hz),
        trc.orig_data_start_frame,
        trc.orig_num_frames
    );
    s.push_str("Frame#\tTime");
    for l in &md.labels {
        let _ = write!(s, "\t{l}\t\t");
    }
    s.push_str("\n\t");
    for m in 1..=nm {
        let _ = write!(s, "\tX{m}\tY{m}\tZ{m}");
    }
    s.push_str("\n\n");
    for f in 0..md.n_frames {
        let _ = write!(s, "{}\t{}", trc.frame_numbers[f], r(trc.times_s[f]));
        for m in 0..nm {
            for v in md.get(f, m) {
                if v.is_nan() {
                    s.push('\t');
                } else {
                    let _ = write!(s, "\t{:.*}", dec, v * per_m);
                }
            }
        }
        s.push('\n');
    }
    write_text(path, &s)
}

// ---------------------------------------------------------------- MOT / STO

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
}

/// Read a `.mot` or `.sto` file. The time column (`time`) becomes `time_s`.
pub fn read_storage(path: impl AsRef<Path>) -> Result<Storage, IoError> {
    let path = path.as_ref();
    let lines = read_lines(path)?;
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
    for (a, l) in labels.iter().enumerate() {
        if labels[..a].contains(l) || (a > 0 && l == "time_s") {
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
