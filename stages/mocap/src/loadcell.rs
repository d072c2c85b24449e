//! Instrumented-crutch load-cell logs (CSV).
//!
//! # Layout written by gaitlab (and read by default)
//!
//! ```text
//! # rate_hz=80
//! # units=V
//! # any_key=any value
//! time_s,r_crutch.ch1,r_crutch.ch2,r_crutch.ch3,l_crutch.ch1,l_crutch.ch2,l_crutch.ch3
//! 0.0000,0.0123,0.0456,-0.0011,0.0101,0.0399,0.0007
//! 0.0125,0.0124,,-0.0012,0.0102,0.0401,0.0008
//! ```
//!
//! * Optional `#` comment lines (anywhere; typically at the top). `# key=value` lines are kept
//!   in [`LoadCellData::meta`]; `rate_hz` is the nominal logger rate and `units` the unit of the
//!   raw channels.
//! * One header row of comma-separated labels, then one row per sample. `time_s` (seconds on
//!   the crutch logger's own clock) is the time column; every other column is a channel,
//!   conventionally `<crutch>.ch<k>`. Channels keep their labels as written.
//! * Blank cells are missing samples (NaN, counted in [`LoadCellData::blank_cells`]); any other
//!   non-numeric cell is an error naming its line and column.
//!
//! # Other CSV logs
//!
//! Foreign logs are read through [`LoadCellOptions`]: `time_column` names another time column
//! (seconds), `ignore_columns` skips text columns, `rate_hz` supplies the rate when there is no
//! time column, `scale` converts raw values. E.g. the Smart_Crutches per-crutch logs
//! (`Timestamp(ms),AlignedTime(s),Force,Qw,Qx,Qy,Qz,Command`) read with
//! `time_column = "AlignedTime(s)"`, `ignore_columns = ["Command"]`. A time column must
//! increase strictly; otherwise the error names the first line where it does not.
//!
//! HDF5 files are recognised (by signature or `.h5`/`.hdf5`) and refused as
//! [`IoError::Unsupported`]: export them to this CSV layout first.

use std::path::Path;

use gaitlab_table::Table;

use crate::signal::{resample_cubic, resample_linear, shift_times, SignalError};
pub use crate::text::IoError;
use crate::text::{format_f64, lines_of, parse_cell, read_lines, write_text};

/// How to read a load-cell CSV.
#[derive(Clone, Debug, PartialEq)]
pub struct LoadCellOptions {
    /// Every channel value is multiplied by this (e.g. volts → newtons); times are not. Default 1.
    pub scale: f64,
    /// Name of the time column (seconds). `None`: `time_s` if the header has it, else none.
    pub time_column: Option<String>,
    /// Sampling rate (Hz). Required when there is no time column and no `# rate_hz=` line;
    /// overrides the file's `rate_hz` when given. Without a time column, sample `i` is at
    /// `i / rate_hz`.
    pub rate_hz: Option<f64>,
    /// Columns to skip (e.g. text columns).
    pub ignore_columns: Vec<String>,
}

impl Default for LoadCellOptions {
    fn default() -> Self {
        LoadCellOptions {
            scale: 1.0,
            time_column: None,
            rate_hz: None,
            ignore_columns: Vec::new(),
        }
    }
}

/// Load-cell channels on the crutch logger's clock.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct LoadCellData {
    /// Nominal rate: the option, else `# rate_hz=`, else 1 / median time step.
    pub rate_hz: f64,
    /// Sample times (s, logger clock).
    pub time_s: Vec<f64>,
    pub labels: Vec<String>,
    /// `channels[c][sample]`, scaled, NaN where the cell was blank.
    pub channels: Vec<Vec<f64>>,
    /// The `units` key of the comments, if any.
    pub units: Option<String>,
    /// All `# key=value` comment entries, in file order.
    pub meta: Vec<(String, String)>,
    /// Number of blank (missing) channel cells.
    pub blank_cells: usize,
}

impl LoadCellData {
    pub fn n_samples(&self) -> usize {
        self.time_s.len()
    }

    pub fn channel(&self, label: &str) -> Option<&[f64]> {
        self.labels
            .iter()
            .position(|l| l == label)
            .map(|i| self.channels[i].as_slice())
    }

    /// `time_s` plus one column per channel (a duplicate label gets a `_2`, `_3`… suffix;
    /// channels of another length than `time_s` are left out — the reader never makes either).
    pub fn to_table(&self) -> Table {
        let mut t = Table::new();
        let _ = t.push("time_s", self.time_s.clone());
        for (l, c) in self.labels.iter().zip(&self.channels) {
            let mut name = l.clone();
            let mut k = 2;
            while t.index_of(&name).is_some() {
                name = format!("{l}_{k}");
                k += 1;
            }
            let _ = t.push(name, c.clone());
        }
        t
    }

    /// The channels resampled onto `t_dst` (e.g. marker `time_s`) after moving the logger clock
    /// onto that clock: `t = time_s + offset_s`. Linear or not-a-knot cubic
    /// ([`resample_cubic`]); NaN outside the crutch recording. The table's `time_s` is `t_dst`.
    pub fn resample_onto(&self, t_dst: &[f64], offset_s: f64, cubic: bool) -> Result<Table, SignalError> {
        let t_src = shift_times(&self.time_s, offset_s);
        let mut t = Table::new();
        let _ = t.push("time_s", t_dst.to_vec());
        for (l, c) in self.labels.iter().zip(&self.channels) {
            let y = if cubic {
                resample_cubic(&t_src, c, t_dst)?
            } else {
                resample_linear(&t_src, c, t_dst)?
            };
            let _ = t.push(l.clone(), y);
        }
        Ok(t)
    }
}

fn split_csv(line: &str) -> Vec<&str> {
    line.split(',').map(|c| c.trim().trim_matches('"')).collect()
}

const HDF5_SIGNATURE: &[u8; 8] = b"\x89HDF\r\n\x1a\n";

fn hdf5_unsupported(path: &Path) -> IoError {
    IoError::Unsupported {
        path: path.to_path_buf(),
        msg: "HDF5 load-cell files are not read; export the channels to the gaitlab CSV layout \
              (time_s,<crutch>.ch1,...)"
            .into(),
    }
}

fn is_hdf5(path: &Path) -> bool {
    let ext = path.extension().map(|e| e.to_string_lossy().to_ascii_lowercase());
    if matches!(ext.as_deref(), Some("h5" | "hdf5" | "he5")) {
        return true;
    }
    let mut sig = [0u8; 8];
    std::fs::File::open(path)
        .and_then(|mut f| std::io::Read::read_exact(&mut f, &mut sig))
        .is_ok_and(|_| sig == *HDF5_SIGNATURE)
}

/// Read a load-cell CSV (layout in the [module docs](self)).
pub fn read_loadcell_csv(path: impl AsRef<Path>, opts: &LoadCellOptions) -> Result<LoadCellData, IoError> {
    let path = path.as_ref();
    if is_hdf5(path) {
        return Err(hdf5_unsupported(path));
    }
    if !(opts.scale.is_finite()) {
        return Err(IoError::parse(
            path,
            0,
            format!("LoadCellOptions::scale = {} must be finite", opts.scale),
        ));
    }
    parse_loadcell_lines(path, read_lines(path)?, opts)
}

/// [`read_loadcell_csv`] on the content `bytes` of the file `path` (named in errors, never
/// opened; HDF5 is recognised by its signature only).
pub fn parse_loadcell_csv(path: &Path, bytes: &[u8], opts: &LoadCellOptions) -> Result<LoadCellData, IoError> {
    if bytes.starts_with(HDF5_SIGNATURE) {
        return Err(hdf5_unsupported(path));
    }
    if !(opts.scale.is_finite()) {
        return Err(IoError::parse(
            path,
            0,
            format!("LoadCellOptions::scale = {} must be finite", opts.scale),
        ));
    }
    parse_loadcell_lines(path, lines_of(bytes), opts)
}

fn parse_loadcell_lines(path: &Path, lines: Vec<String>, opts: &LoadCellOptions) -> Result<LoadCellData, IoError> {
    let err = |line: usize, msg: String| IoError::parse(path, line, msg);
    let mut meta = Vec::new();
    let mut header: Option<(usize, Vec<String>)> = None;
    let mut rows: Vec<(usize, &str)> = Vec::new();
    for (i, line) in lines.iter().enumerate() {
        let l = line.trim();
        if l.is_empty() {
            continue;
        }
        if let Some(c) = l.strip_prefix('#') {
            if let Some((k, v)) = c.split_once('=') {
                meta.push((k.trim().to_string(), v.trim().to_string()));
            }
            continue;
        }
        if header.is_none() {
            header = Some((i + 1, split_csv(l).into_iter().map(String::from).collect()));
        } else {
            rows.push((i + 1, l));
        }
    }
    let (hdr_ln, names) = header.ok_or_else(|| err(0, "no header row".into()))?;
    if let Some(k) = names.iter().position(|n| n.is_empty()) {
        return Err(err(hdr_ln, format!("column {} has an empty label", k + 1)));
    }
    let mut seen = std::collections::HashSet::new();
    for n in &names {
        if !seen.insert(n.as_str()) {
            return Err(err(hdr_ln, format!("column label '{n}' appears twice")));
        }
    }
    for ig in &opts.ignore_columns {
        if !names.contains(ig) {
            return Err(err(
                hdr_ln,
                format!("ignored column '{ig}' is not in the header {names:?}"),
            ));
        }
    }
    let time_idx = match &opts.time_column {
        Some(tc) => Some(names.iter().position(|n| n == tc).ok_or_else(|| {
            err(
                hdr_ln,
                format!("time column '{tc}' (LoadCellOptions::time_column) not in the header {names:?}"),
            )
        })?),
        None => names.iter().position(|n| n == "time_s"),
    };
    let chan_idx: Vec<usize> = (0..names.len())
        .filter(|&k| Some(k) != time_idx && !opts.ignore_columns.contains(&names[k]))
        .collect();

    let meta_rate = match meta.iter().find(|(k, _)| k == "rate_hz") {
        None => None,
        Some((_, v)) => Some(
            v.parse::<f64>()
                .map_err(|_| err(0, format!("comment rate_hz='{v}' is not a number")))?,
        ),
    };
    let given_rate = opts.rate_hz.or(meta_rate);
    if let Some(r) = given_rate {
        if !(r.is_finite() && r > 0.0) {
            return Err(err(0, format!("rate_hz = {r} must be positive")));
        }
    } else if time_idx.is_none() {
        return Err(err(
            0,
            format!(
                "no time column ('time_s' or LoadCellOptions::time_column) and no rate \
             (LoadCellOptions::rate_hz or a '# rate_hz=' line); header is {names:?}"
            ),
        ));
    }

    let mut time_s = Vec::with_capacity(rows.len());
    let mut channels = vec![Vec::with_capacity(rows.len()); chan_idx.len()];
    let mut blank_cells = 0;
    for &(ln, line) in &rows {
        let c = split_csv(line);
        if c.len() != names.len() {
            return Err(err(
                ln,
                format!("row has {} cells, header has {}", c.len(), names.len()),
            ));
        }
        if let Some(ti) = time_idx {
            let t = parse_cell(c[ti]).map_err(|e| err(ln, format!("column {} ('{}'): {e}", ti + 1, names[ti])))?;
            if !t.is_finite() {
                return Err(err(
                    ln,
                    format!("column {} ('{}'): time is blank or not finite", ti + 1, names[ti]),
                ));
            }
            if let Some(&prev) = time_s.last() {
                if t <= prev {
                    return Err(err(
                        ln,
                        format!("time column '{}' does not increase ({t} after {prev})", names[ti]),
                    ));
                }
            }
            time_s.push(t);
        }
        for (ch, &k) in channels.iter_mut().zip(&chan_idx) {
            if c[k].is_empty() {
                blank_cells += 1;
                ch.push(f64::NAN);
                continue;
            }
            let v = parse_cell(c[k]).map_err(|e| {
                err(
                    ln,
                    format!(
                        "column {} ('{}'): {e} (skip text columns with LoadCellOptions::ignore_columns)",
                        k + 1,
                        names[k]
                    ),
                )
            })?;
            ch.push(v * opts.scale);
        }
    }

    let rate_hz = match given_rate {
        Some(r) => r,
        None => {
            // a time column is there (checked above)
            let mut d: Vec<f64> = time_s.windows(2).map(|w| w[1] - w[0]).collect();
            if d.is_empty() {
                return Err(err(
                    0,
                    "fewer than 2 samples: cannot estimate the rate; set LoadCellOptions::rate_hz".into(),
                ));
            }
            d.sort_by(f64::total_cmp);
            1.0 / d[d.len() / 2]
        }
    };
    if time_idx.is_none() {
        time_s = (0..rows.len()).map(|i| i as f64 / rate_hz).collect();
    }
    Ok(LoadCellData {
        rate_hz,
        time_s,
        labels: chan_idx.iter().map(|&k| names[k].clone()).collect(),
        channels,
        units: meta.iter().find(|(k, _)| k == "units").map(|(_, v)| v.clone()),
        meta,
        blank_cells,
    })
}

/// Write `data` in the gaitlab layout: `# rate_hz=`, `# units=` (if any), the other `meta`
/// entries, the header `time_s,<labels>`, then rows; NaN as blank cells, numbers in full
/// precision.
pub fn write_loadcell_csv(path: impl AsRef<Path>, data: &LoadCellData) -> Result<(), IoError> {
    use std::fmt::Write;
    let path = path.as_ref();
    let n = data.time_s.len();
    if data.labels.len() != data.channels.len() {
        return Err(IoError::invalid(
            path,
            format!("{} labels for {} channels", data.labels.len(), data.channels.len()),
        ));
    }
    for (l, c) in data.labels.iter().zip(&data.channels) {
        if l.is_empty() || l == "time_s" || l.contains([',', '\n', '\r', '"']) {
            return Err(IoError::invalid(
                path,
                format!("channel label {l:?} is empty, 'time_s' or contains , \" or a newline"),
            ));
        }
        if c.len() != n {
            return Err(IoError::invalid(
                path,
                format!("channel '{l}' has {} samples, time_s has {n}", c.len()),
            ));
        }
    }
    for (k, v) in &data.meta {
        if k.contains(['=', '\n', '\r']) || v.contains(['\n', '\r']) {
            return Err(IoError::invalid(
                path,
                format!("meta entry {k:?}={v:?} contains '=' in the key or a newline"),
            ));
        }
    }
    let mut s = String::new();
    let _ = writeln!(s, "# rate_hz={}", format_f64(data.rate_hz));
    if let Some(u) = &data.units {
        let _ = writeln!(s, "# units={u}");
    }
    for (k, v) in data.meta.iter().filter(|(k, _)| k != "rate_hz" && k != "units") {
        let _ = writeln!(s, "# {k}={v}");
    }
    s.push_str("time_s");
    for l in &data.labels {
        let _ = write!(s, ",{l}");
    }
    s.push('\n');
    for i in 0..n {
        s.push_str(&format_f64(data.time_s[i]));
        for c in &data.channels {
            s.push(',');
            if !c[i].is_nan() {
                s.push_str(&format_f64(c[i]));
            }
        }
        s.push('\n');
    }
    write_text(path, &s)
}
