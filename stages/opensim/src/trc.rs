//! OpenSim marker trajectories (`.trc`), read and write: the `PathFileType 4 (X/Y/Z)`
//! layout — a name line, a key row (`DataRate CameraRate NumFrames NumMarkers Units
//! OrigDataRate OrigDataStartFrame OrigNumFrames`), its value row, the marker-name row (one
//! name per X/Y/Z triplet), the `X1 Y1 Z1 …` row, then `Frame# Time x y z …` rows.
//! Coordinates are converted from the file's `Units` (`mm`, `cm`, `m`) to metres. Blank cells
//! (missing markers) become NaN. Tab- or space-separated (tabs win when a line has any), LF or
//! CRLF. The file's own time column is kept ([`TrcFile::times_s`], [`read_trc_table`]): OpenSim
//! example files store 60 Hz times rounded to the millisecond, which `rate_hz` cannot express.
//!
//! Every error is an [`IoError`] naming the file and, for content errors, the 1-based line.

use std::path::Path;

use gaitlab_mocap::text::{cells, check_label, format_f64, lines_of, parse_cell, read_lines, write_text, IoError};
use gaitlab_mocap::MarkerData;
use gaitlab_table::Table;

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
    parse_trc_lines(path, read_lines(path)?)
}

/// [`read_trc_file`] on the content `bytes` of the file `path` (named in errors, never opened).
pub fn parse_trc_file(path: &Path, bytes: &[u8]) -> Result<TrcFile, IoError> {
    parse_trc_lines(path, lines_of(bytes))
}

fn parse_trc_lines(path: &Path, lines: Vec<String>) -> Result<TrcFile, IoError> {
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
