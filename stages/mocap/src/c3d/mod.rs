//! Self-contained C3D reader and writer (no third-party C3D crate), written from the C3D
//! specification (c3d.org, "The C3D File Format User Guide") and checked against ezc3d 1.7.2.
//!
//! # Reading
//! * Processor types Intel (84), DEC (85, VAX floats) and SGI/MIPS (86, big-endian), taken from the
//!   parameter-section header; the parameter section may sit at any block (header byte 1).
//! * Integer storage (POINT:SCALE > 0: coordinates are `i16 × scale`) and float storage
//!   (SCALE < 0: coordinates stored as `f32`, already scaled). When the sign of POINT:SCALE
//!   contradicts the header's and only one layout fits the file, the fitting one is used.
//! * Frame count: header `last − first + 1` (a first frame of 0 is read as "0-based", like ezc3d);
//!   when the header says 0xFFFF, POINT:FRAMES or TRIAL:ACTUAL_START_FIELD/END_FIELD (two 16-bit
//!   words) are used, else what the file size holds. When the data section is shorter than
//!   declared, the complete frames present are read with a warning (as ezc3d does: Optotrak.c3d
//!   declares 1149 frames and holds 29); no complete frame at all → error. ANALOG:RATE that
//!   contradicts the layout (header samples per frame × point rate) is replaced by the layout's
//!   rate with a warning (evart.c3d: 1000 Hz declared, 17 × 60 Hz stored).
//! * Points: labels from POINT:LABELS, LABELS2, … (trimmed; `Pt<i>` when missing). Coordinates are
//!   NaN exactly where ezc3d marks a point invalid: the residual word is negative (its sign bit set).
//!   (0,0,0) with residual ≥ 0 is kept as a real value, as ezc3d does.
//!   [`Capture`] converts with POINT:UNITS (mm → ×0.001, cm → ×0.01, m → ×1; missing → mm).
//! * Analogs: `(raw − |OFFSET[i]|) × SCALE[i] × GEN_SCALE` (SCALE/SCALE2…, OFFSET/OFFSET2…;
//!   |OFFSET| as ezc3d does, because 16-bit offsets of 32768 are often stored as −32768).
//!   Integer samples are `i16`, or `u16` when ANALOG:FORMAT is "UNSIGNED". Channels beyond the
//!   SCALE/OFFSET lists get scale 1 / offset 0. Channel count = header word 3 / word 10 (ANALOG:USED
//!   may be missing or a byte). Rate = ANALOG:RATE, else samples-per-frame × point rate.
//! * Events: EVENT:LABELS / CONTEXTS / TIMES (minutes, seconds pairs → seconds); when there is no
//!   EVENT group, the header's event block (4-character labels, context "General").
//! * Errors name the file and what is wrong (`FILE: byte 1234: …`, `FILE: parameter POINT:SCALE: …`);
//!   bad input never panics.
//!
//! # Writing
//! [`write`] produces an Intel, float-storage file: points in mm (or m), analogs as float with
//! SCALE 1 / OFFSET 0 / GEN_SCALE 1, FORCE_PLATFORM (USED, TYPE, CORNERS, ORIGIN, CHANNEL,
//! CAL_MATRIX) and EVENT groups. Plate moment channels must be in N·(point unit) — the reader
//! (like ezc3d) interprets them that way.

mod parse;
mod write;

pub use write::{write, write_bytes, LengthUnit, WriteOptions};

use crate::forceplate;
use crate::types::{AnalogData, Capture, Event, ForcePlate, MarkerData, PlateData, PlateWrench};
use parse::Bytes;
use std::fmt;
use std::path::Path;

/// What kind of failure a [`C3dError`] is.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ErrorKind {
    Io,
    /// The file ends before something it declares.
    Truncated,
    /// Byte 2 is not 0x50 or the processor byte is unknown: not a C3D file.
    NotC3d,
    /// The parameter section's item chain is broken.
    CorruptParameters,
    /// A parameter has a value the reader cannot use.
    BadParameter,
    /// Something inconsistent in the header or data layout.
    Invalid,
    /// Writer input that cannot be written.
    Write,
}

/// Error of the C3D reader/writer. Displays as `FILE: AT: MESSAGE`.
#[derive(Clone, Debug, PartialEq)]
pub struct C3dError {
    pub file: String,
    pub kind: ErrorKind,
    /// Where: `byte 1234`, `parameter POINT:SCALE`, `frame 12`, `header` …
    pub at: String,
    pub message: String,
}

impl fmt::Display for C3dError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}: {}: {}", self.file, self.at, self.message)
    }
}
impl std::error::Error for C3dError {}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Processor {
    Intel,
    Dec,
    Mips,
}

impl Processor {
    pub fn name(self) -> &'static str {
        match self {
            Processor::Intel => "Intel",
            Processor::Dec => "DEC",
            Processor::Mips => "SGI/MIPS",
        }
    }
}

/// The 512-byte header block, as stored.
#[derive(Clone, Debug, PartialEq)]
pub struct Header {
    pub param_block: u8,
    pub n_points: u16,
    /// Analog samples per frame × channels (word 3).
    pub n_analog_total: u16,
    pub first_frame: u16,
    pub last_frame: u16,
    pub max_gap: u16,
    pub scale: f32,
    pub data_start: u16,
    pub analog_per_frame: u16,
    pub frame_rate: f32,
    /// First block of the label/range section, 0 when absent.
    pub label_range_block: u16,
    pub events: Vec<HeaderEvent>,
}

#[derive(Clone, Debug, PartialEq)]
pub struct HeaderEvent {
    pub label: String,
    pub time_s: f64,
    pub display: bool,
}

/// A parameter's values in file order (first dimension fastest, as the spec stores them).
#[derive(Clone, Debug, PartialEq)]
pub enum ParamData {
    Char(Vec<u8>),
    Byte(Vec<i8>),
    Int(Vec<i16>),
    Float(Vec<f32>),
}

#[derive(Clone, Debug, PartialEq)]
pub struct Parameter {
    pub name: String,
    pub description: String,
    pub locked: bool,
    pub dims: Vec<usize>,
    pub data: ParamData,
}

impl Parameter {
    /// C3D type code: -1 char, 1 byte, 2 int16, 4 float.
    pub fn type_code(&self) -> i8 {
        match self.data {
            ParamData::Char(_) => -1,
            ParamData::Byte(_) => 1,
            ParamData::Int(_) => 2,
            ParamData::Float(_) => 4,
        }
    }
    /// Numeric values as f64 (empty for char data).
    pub fn f64s(&self) -> Vec<f64> {
        match &self.data {
            ParamData::Char(_) => Vec::new(),
            ParamData::Byte(v) => v.iter().map(|&x| f64::from(x)).collect(),
            ParamData::Int(v) => v.iter().map(|&x| f64::from(x)).collect(),
            ParamData::Float(v) => v.iter().map(|&x| f64::from(x)).collect(),
        }
    }
    /// First numeric value.
    pub fn first(&self) -> Option<f64> {
        self.f64s().first().copied()
    }
    /// A count or index stored as int16 that may exceed 32767 (read as unsigned), or as byte/float.
    pub fn first_count(&self) -> Option<usize> {
        match &self.data {
            ParamData::Int(v) => v.first().map(|&x| x as u16 as usize),
            ParamData::Byte(v) => v.first().map(|&x| x as u8 as usize),
            ParamData::Float(v) => v
                .first()
                .filter(|x| x.is_finite() && **x >= 0.0)
                .map(|&x| x.round() as usize),
            ParamData::Char(_) => None,
        }
    }
    /// Char data as strings: one per column of length `dims[0]` (trailing blanks/NULs trimmed);
    /// a 1-D char parameter is one string.
    pub fn strings(&self) -> Vec<String> {
        let ParamData::Char(raw) = &self.data else {
            return Vec::new();
        };
        match self.dims.len() {
            0 => vec![parse::trim_bytes(raw)],
            1 => {
                if self.dims[0] == 0 {
                    Vec::new()
                } else {
                    vec![parse::trim_bytes(raw)]
                }
            }
            _ => {
                let w = self.dims[0];
                let n: usize = self.dims[1..].iter().product();
                if w == 0 {
                    return vec![String::new(); n];
                }
                raw.chunks(w).take(n).map(parse::trim_bytes).collect()
            }
        }
    }
    pub fn to_json(&self) -> serde_json::Value {
        let value = match &self.data {
            ParamData::Char(_) => serde_json::json!(self.strings()),
            _ => serde_json::json!(self.f64s()),
        };
        serde_json::json!({"type": self.type_code(), "dims": self.dims, "value": value, "description": self.description})
    }
}

#[derive(Clone, Debug, PartialEq)]
pub struct Group {
    /// Negative group id as stored.
    pub id: i8,
    pub name: String,
    pub description: String,
    pub locked: bool,
    pub params: Vec<Parameter>,
}

/// Everything in a C3D file, in file units (points in POINT:UNITS, analogs scaled).
#[derive(Clone, Debug, PartialEq)]
pub struct C3dFile {
    pub name: String,
    pub processor: Processor,
    pub header: Header,
    pub groups: Vec<Group>,
    /// true: float storage; false: 16-bit integer storage.
    pub float_storage: bool,
    /// POINT:SCALE (or header scale when absent).
    pub point_scale: f64,
    /// 1-based number of the first frame (header word 4, or TRIAL:ACTUAL_START_FIELD).
    pub first_frame: usize,
    pub n_frames: usize,
    pub point_rate: f64,
    pub analog_rate: f64,
    pub analog_per_frame: usize,
    pub point_labels: Vec<String>,
    pub point_descriptions: Vec<String>,
    /// POINT:UNITS as stored ("mm" when missing).
    pub point_units: String,
    /// `points[frame * n_points + point]` in POINT:UNITS; NaN where invalid.
    pub points: Vec<[f64; 3]>,
    /// Residuals (spec decoding: low byte × |scale|); −1 where invalid.
    pub residuals: Vec<f64>,
    pub analog_labels: Vec<String>,
    pub analog_descriptions: Vec<String>,
    pub analog_units: Vec<String>,
    /// `analogs[channel][sample]`, physical units.
    pub analogs: Vec<Vec<f64>>,
    pub events: Vec<Event>,
    /// Non-fatal problems found while reading.
    pub warnings: Vec<String>,
}

/// Read a C3D file into a [`Capture`] (SI units, plate wrenches computed).
pub fn read(path: impl AsRef<Path>) -> Result<Capture, C3dError> {
    Ok(C3dFile::open(path)?.to_capture())
}

/// Same as [`read`] from bytes; `name` is used in error messages.
pub fn read_bytes(bytes: &[u8], name: &str) -> Result<Capture, C3dError> {
    Ok(C3dFile::from_bytes(bytes, name)?.to_capture())
}

fn length_factor(units: &str) -> Option<f64> {
    match units.trim().to_ascii_lowercase().as_str() {
        "mm" | "" => Some(0.001),
        "cm" => Some(0.01),
        "dm" => Some(0.1),
        "m" => Some(1.0),
        "in" | "inch" | "inches" => Some(0.0254),
        _ => None,
    }
}

impl C3dFile {
    pub fn open(path: impl AsRef<Path>) -> Result<Self, C3dError> {
        let path = path.as_ref();
        let name = path.display().to_string();
        let bytes = std::fs::read(path).map_err(|e| C3dError {
            file: name.clone(),
            kind: ErrorKind::Io,
            at: "open".into(),
            message: e.to_string(),
        })?;
        Self::from_bytes(&bytes, &name)
    }

    /// Group by name (case-insensitive).
    pub fn group(&self, name: &str) -> Option<&Group> {
        self.groups.iter().find(|g| g.name.eq_ignore_ascii_case(name))
    }
    /// Parameter `GROUP:NAME` (case-insensitive).
    pub fn param(&self, group: &str, name: &str) -> Option<&Parameter> {
        self.group(group)?
            .params
            .iter()
            .find(|p| p.name.eq_ignore_ascii_case(name))
    }
    pub fn n_points(&self) -> usize {
        self.header.n_points as usize
    }
    pub fn n_analog_channels(&self) -> usize {
        self.analogs.len()
    }
    /// Strings of `GROUP:BASE`, `BASE2`, `BASE3`, … concatenated.
    pub fn strings_multi(&self, group: &str, base: &str) -> Vec<String> {
        self.multi(group, base).into_iter().flat_map(|p| p.strings()).collect()
    }
    fn f64s_multi(&self, group: &str, base: &str) -> Vec<f64> {
        self.multi(group, base).into_iter().flat_map(|p| p.f64s()).collect()
    }
    /// `GROUP:BASE`, `BASE2`, `BASE3`, … while they exist (one pass over the group, so a
    /// file with thousands of `LABELS<k>` costs linear time).
    fn multi(&self, group: &str, base: &str) -> Vec<&Parameter> {
        let Some(g) = self.group(group) else {
            return Vec::new();
        };
        let by_name: std::collections::HashMap<String, &Parameter> = g
            .params
            .iter()
            .rev() // the first of two names differing only in case wins, as in `param`
            .map(|p| (p.name.to_ascii_uppercase(), p))
            .collect();
        let base = base.to_ascii_uppercase();
        let mut out: Vec<&Parameter> = by_name.get(&base).copied().into_iter().collect();
        for k in 2.. {
            match by_name.get(&format!("{base}{k}")) {
                Some(p) => out.push(p),
                None => break,
            }
        }
        out
    }

    pub fn from_bytes(bytes: &[u8], name: &str) -> Result<Self, C3dError> {
        let b = Bytes { b: bytes, name };
        if bytes.len() < 512 {
            return Err(b.err(
                ErrorKind::Truncated,
                "header",
                format!("file has {} bytes, a C3D header needs 512", bytes.len()),
            ));
        }
        if bytes[1] != 0x50 {
            return Err(b.err(
                ErrorKind::NotC3d,
                "byte 2",
                format!("is {:#04x}, a C3D file has 0x50 there", bytes[1]),
            ));
        }
        let pblock = bytes[0] as usize;
        if pblock == 0 {
            return Err(b.err(ErrorKind::NotC3d, "byte 1", "parameter block number is 0"));
        }
        let pstart = (pblock - 1) * 512;
        let pbyte = b.u8(pstart + 3, "parameter section header (processor type)")?;
        let processor = parse::processor_from_byte(pbyte).ok_or_else(|| {
            b.err(
                ErrorKind::NotC3d,
                format!("byte {}", pstart + 4),
                format!("processor type {pbyte} (expected 84 Intel, 85 DEC or 86 SGI/MIPS)"),
            )
        })?;
        let header = parse::read_header(&b, processor)?;
        let groups = parse::read_parameters(&b, pstart, processor)?;
        let mut f = C3dFile {
            name: name.to_string(),
            processor,
            header,
            groups,
            float_storage: true,
            point_scale: 1.0,
            first_frame: 1,
            n_frames: 0,
            point_rate: 0.0,
            analog_rate: 0.0,
            analog_per_frame: 0,
            point_labels: Vec::new(),
            point_descriptions: Vec::new(),
            point_units: String::new(),
            points: Vec::new(),
            residuals: Vec::new(),
            analog_labels: Vec::new(),
            analog_descriptions: Vec::new(),
            analog_units: Vec::new(),
            analogs: Vec::new(),
            events: Vec::new(),
            warnings: Vec::new(),
        };
        f.read_data(&b)?;
        f.read_events();
        Ok(f)
    }

    fn read_data(&mut self, b: &Bytes) -> Result<(), C3dError> {
        let h = self.header.clone();
        let p = self.processor;
        let n_points = h.n_points as usize;
        let spf = h.analog_per_frame as usize;
        let n_analog = (h.n_analog_total as usize).checked_div(spf).unwrap_or(0);
        if n_analog * spf != h.n_analog_total as usize {
            self.warnings.push(format!(
                "header analog count {} is not a multiple of {} samples per frame",
                h.n_analog_total, spf
            ));
        }
        if let Some(u) = self.param("POINT", "USED").and_then(|q| q.first_count()) {
            if u != n_points {
                self.warnings.push(format!(
                    "POINT:USED is {u} but the header has {n_points} points; using the header"
                ));
            }
        }
        if let Some(u) = self.param("ANALOG", "USED").and_then(|q| q.first_count()) {
            if u != n_analog && self.group("SHADOW").is_none() {
                self.warnings.push(format!(
                    "ANALOG:USED is {u} but the header has {n_analog} channels; using the header"
                ));
            }
        }
        self.analog_per_frame = spf;

        // storage format
        let pscale = self
            .param("POINT", "SCALE")
            .and_then(|q| q.first())
            .filter(|s| s.is_finite() && *s != 0.0);
        let scale = pscale.unwrap_or(f64::from(h.scale));
        if !scale.is_finite() {
            return Err(b.err(ErrorKind::BadParameter, "parameter POINT:SCALE", format!("is {scale}")));
        }
        let mut float = scale < 0.0;
        self.point_scale = scale;

        // data start: header word 9, POINT:DATA_START as fallback
        let mut ds = h.data_start as usize;
        if ds == 0 {
            ds = self
                .param("POINT", "DATA_START")
                .and_then(|q| q.first_count())
                .unwrap_or(0);
        }
        if ds == 0 && (n_points > 0 || n_analog > 0) {
            return Err(b.err(ErrorKind::Invalid, "header word 9", "data start block is 0"));
        }
        let data_off = ds.saturating_sub(1) * 512;
        let avail = b.b.len().saturating_sub(data_off);
        let frame_bytes = |float: bool| (n_points * 4 + n_analog * spf) * if float { 4 } else { 2 };

        // frame count candidates
        let first_hdr = h.first_frame as usize;
        let last_hdr = h.last_frame as usize;
        let header_frames = if first_hdr == 0 {
            last_hdr + 1
        } else {
            (last_hdr + 1).saturating_sub(first_hdr)
        };
        let point_frames = self.param("POINT", "FRAMES").and_then(|q| q.first_count());
        let trial = |name: &str| {
            self.param("TRIAL", name)
                .map(|q| q.f64s())
                .filter(|v| v.len() >= 2)
                .map(|v| (v[0] as i64 as u16 as usize) + 65536 * (v[1] as i64 as u16 as usize))
        };
        let (t_start, t_end) = (trial("ACTUAL_START_FIELD"), trial("ACTUAL_END_FIELD"));
        let trial_frames = match (t_start, t_end) {
            (Some(s), Some(e)) if e >= s && s > 0 => Some((e - s + 1, s)),
            _ => None,
        };
        self.first_frame = first_hdr.max(1);
        let fits = |n: usize, float: bool| n.checked_mul(frame_bytes(float)).is_some_and(|need| need <= avail);
        let mut n_frames = header_frames;
        // the counts past 0xFFFF frames are for data; a file with none keeps the header's count
        if last_hdr == 0xFFFF && frame_bytes(float) > 0 {
            if let Some((n, s)) = trial_frames {
                n_frames = n;
                self.first_frame = s;
            } else if let Some(n) = point_frames.filter(|&n| n > 0xFFFF || n >= header_frames) {
                n_frames = n;
            } else {
                n_frames = avail / frame_bytes(float);
                self.warnings
                    .push(format!("frame count taken from the file size ({n_frames})"));
            }
        }
        if last_hdr < first_hdr && first_hdr != 0 {
            return Err(b.err(
                ErrorKind::Invalid,
                "header words 4-5",
                format!("last frame {last_hdr} is before first frame {first_hdr}"),
            ));
        }
        if frame_bytes(true) > 0 && !fits(n_frames, float) {
            if fits(n_frames, !float) && pscale.is_some() && (f64::from(h.scale) < 0.0) != float {
                self.warnings.push(format!(
                    "POINT:SCALE {scale} and header scale {} disagree on the storage format; using {} (the one that fits the file)",
                    h.scale,
                    if float { "integer" } else { "float" }
                ));
                float = !float;
            } else {
                // like ezc3d: read the complete frames that are there
                let fb = frame_bytes(float);
                let have = avail / fb;
                if have == 0 {
                    return Err(b.err(
                        ErrorKind::Truncated,
                        "frame 0",
                        format!("data section (from byte {data_off}) holds no complete frame of {fb} bytes, {n_frames} declared"),
                    ));
                }
                self.warnings.push(format!(
                    "file truncated: {n_frames} frames declared, {have} complete frames present; reading {have}"
                ));
                n_frames = have;
            }
        }
        self.float_storage = float;
        self.n_frames = n_frames;

        // rates
        let hrate = f64::from(h.frame_rate);
        self.point_rate = self
            .param("POINT", "RATE")
            .and_then(|q| q.first())
            .filter(|r| r.is_finite() && *r > 0.0)
            .unwrap_or(hrate);
        if !(self.point_rate.is_finite() && self.point_rate >= 0.0) {
            self.point_rate = 0.0;
        }
        let arate = self
            .param("ANALOG", "RATE")
            .and_then(|q| q.first())
            .filter(|r| r.is_finite() && *r > 0.0);
        self.analog_rate = arate.unwrap_or(spf as f64 * self.point_rate);
        if self.point_rate == 0.0 && spf > 0 && self.analog_rate > 0.0 {
            self.point_rate = self.analog_rate / spf as f64;
        }
        if let Some(ar) = arate {
            if n_analog > 0 && self.point_rate > 0.0 && (ar / self.point_rate - spf as f64).abs() > 1e-3 * spf as f64 {
                // the data layout (spf samples per frame) is what the file holds
                self.analog_rate = spf as f64 * self.point_rate;
                self.warnings.push(format!(
                    "ANALOG:RATE {ar} is not {spf} samples per frame × POINT:RATE {}; using {}",
                    self.point_rate, self.analog_rate
                ));
            }
        }

        // labels and units
        let mut labels = self.strings_multi("POINT", "LABELS");
        labels.truncate(n_points);
        while labels.len() < n_points {
            labels.push(format!("Pt{}", labels.len() + 1));
        }
        self.point_labels = labels;
        self.point_descriptions = self.strings_multi("POINT", "DESCRIPTIONS");
        self.point_descriptions.resize(n_points, String::new());
        self.point_units = self
            .param("POINT", "UNITS")
            .and_then(|q| q.strings().into_iter().next())
            .unwrap_or_default();
        if self.point_units.trim().is_empty() {
            self.point_units = "mm".into();
        }
        if length_factor(&self.point_units).is_none() {
            self.warnings.push(format!(
                "POINT:UNITS {:?} not recognised; assuming mm",
                self.point_units
            ));
        }
        let mut al = self.strings_multi("ANALOG", "LABELS");
        al.truncate(n_analog);
        while al.len() < n_analog {
            al.push(format!("Channel_{}", al.len() + 1));
        }
        self.analog_labels = al;
        self.analog_descriptions = self.strings_multi("ANALOG", "DESCRIPTIONS");
        self.analog_descriptions.resize(n_analog, String::new());
        self.analog_units = self.strings_multi("ANALOG", "UNITS");
        self.analog_units.resize(n_analog, String::new());

        let scales = self.f64s_multi("ANALOG", "SCALE");
        let offsets = self.f64s_multi("ANALOG", "OFFSET");
        let gen = self.param("ANALOG", "GEN_SCALE").and_then(|q| q.first()).unwrap_or(1.0);
        if n_analog > 0 && (scales.len() < n_analog || offsets.len() < n_analog) {
            self.warnings.push(format!(
                "ANALOG:SCALE has {} and OFFSET {} values for {n_analog} channels; the rest use scale 1, offset 0",
                scales.len(),
                offsets.len()
            ));
        }
        let unsigned = self
            .param("ANALOG", "FORMAT")
            .map(|q| q.strings().join(""))
            .is_some_and(|s| s.trim().eq_ignore_ascii_case("UNSIGNED"));
        let ch_scale: Vec<f64> = (0..n_analog)
            .map(|i| scales.get(i).copied().unwrap_or(1.0) * gen)
            .collect();
        let ch_off: Vec<f64> = (0..n_analog)
            .map(|i| offsets.get(i).copied().unwrap_or(0.0).abs())
            .collect();

        // data
        let fb = frame_bytes(float);
        let bytes = b.b;
        let pscale_abs = scale.abs();
        // frames of no data (no points, no channels) have nothing to read or reserve
        let n_read = if fb == 0 { 0 } else { n_frames };
        self.points = Vec::with_capacity(n_read * n_points);
        self.residuals = Vec::with_capacity(n_read * n_points);
        self.analogs = (0..n_analog).map(|_| Vec::with_capacity(n_read * spf)).collect();
        for fr in 0..n_read {
            let base = data_off + fr * fb;
            let frame = bytes
                .get(base..base + fb)
                .ok_or_else(|| b.err(ErrorKind::Truncated, format!("frame {fr}"), "data ends"))?;
            let mut o = 0;
            for _ in 0..n_points {
                let (xyz, invalid, resid) = if float {
                    let v = |k: usize| {
                        parse::dec_f32(
                            p,
                            [
                                frame[o + 4 * k],
                                frame[o + 4 * k + 1],
                                frame[o + 4 * k + 2],
                                frame[o + 4 * k + 3],
                            ],
                        )
                    };
                    let w4 = [frame[o + 12], frame[o + 13], frame[o + 14], frame[o + 15]];
                    let r = parse::dec_f32(p, w4);
                    let neg = parse::f32_sign_negative(p, w4);
                    let resid = if r.is_finite() {
                        f64::from((r as i64 & 0xff) as u8) * pscale_abs
                    } else {
                        0.0
                    };
                    ([f64::from(v(0)), f64::from(v(1)), f64::from(v(2))], neg, resid)
                } else {
                    let v = |k: usize| parse::dec_i16(p, [frame[o + 2 * k], frame[o + 2 * k + 1]]);
                    let w4 = v(3);
                    let resid = f64::from(w4 as u16 & 0xff) * pscale_abs;
                    (
                        [
                            f64::from(v(0)) * scale,
                            f64::from(v(1)) * scale,
                            f64::from(v(2)) * scale,
                        ],
                        w4 < 0,
                        resid,
                    )
                };
                o += if float { 16 } else { 8 };
                if invalid {
                    self.points.push([f64::NAN; 3]);
                    self.residuals.push(-1.0);
                } else {
                    self.points.push(xyz);
                    self.residuals.push(resid);
                }
            }
            for _ in 0..if n_analog == 0 { 0 } else { spf } {
                for c in 0..n_analog {
                    let raw = if float {
                        f64::from(parse::dec_f32(p, [frame[o], frame[o + 1], frame[o + 2], frame[o + 3]]))
                    } else if unsigned {
                        f64::from(parse::dec_u16(p, [frame[o], frame[o + 1]]))
                    } else {
                        f64::from(parse::dec_i16(p, [frame[o], frame[o + 1]]))
                    };
                    o += if float { 4 } else { 2 };
                    self.analogs[c].push((raw - ch_off[c]) * ch_scale[c]);
                }
            }
        }
        Ok(())
    }

    fn read_events(&mut self) {
        if self.group("EVENT").is_some() {
            let labels = self.strings_multi("EVENT", "LABELS");
            let contexts = self.strings_multi("EVENT", "CONTEXTS");
            let times = self.f64s_multi("EVENT", "TIMES");
            let used = self
                .param("EVENT", "USED")
                .and_then(|q| q.first_count())
                .unwrap_or(labels.len());
            let n = used.min(labels.len()).min(times.len() / 2);
            if n < used {
                self.warnings.push(format!(
                    "EVENT:USED is {used} but only {n} events have labels and times"
                ));
            }
            for i in 0..n {
                self.events.push(Event {
                    label: labels[i].clone(),
                    context: contexts.get(i).cloned().unwrap_or_else(|| "General".into()),
                    time_s: times[2 * i] * 60.0 + times[2 * i + 1],
                    source: "c3d".into(),
                });
            }
        } else {
            for e in &self.header.events {
                if !e.label.is_empty() {
                    self.events.push(Event {
                        label: e.label.clone(),
                        context: "General".into(),
                        time_s: e.time_s,
                        source: "c3d".into(),
                    });
                }
            }
        }
        self.events.sort_by(|a, b| a.time_s.total_cmp(&b.time_s));
    }

    /// Time of the first frame: (first frame − 1) / point rate.
    pub fn start_time_s(&self) -> f64 {
        if self.point_rate > 0.0 {
            (self.first_frame.saturating_sub(1)) as f64 / self.point_rate
        } else {
            0.0
        }
    }

    /// Metres per POINT unit.
    pub fn length_unit_m(&self) -> f64 {
        length_factor(&self.point_units).unwrap_or(0.001)
    }

    /// Force plates of FORCE_PLATFORM (geometry converted to metres with POINT:UNITS).
    /// Plates whose parameters are incomplete are left out, with an error each.
    pub fn force_plates(&self) -> (Vec<ForcePlate>, Vec<C3dError>) {
        let (p, e) = self.plates_indexed();
        (p.into_iter().map(|(_, p)| p).collect(), e)
    }

    fn plates_indexed(&self) -> (Vec<(usize, ForcePlate)>, Vec<C3dError>) {
        let mut plates = Vec::new();
        let mut errs = Vec::new();
        let Some(used) = self.param("FORCE_PLATFORM", "USED").and_then(|q| q.first_count()) else {
            return (plates, errs);
        };
        let err = |at: &str, m: String| C3dError {
            file: self.name.clone(),
            kind: ErrorKind::BadParameter,
            at: format!("parameter FORCE_PLATFORM:{at}"),
            message: m,
        };
        let u = self.length_unit_m();
        let types = self
            .param("FORCE_PLATFORM", "TYPE")
            .map(|q| q.f64s())
            .unwrap_or_default();
        let corners = self
            .param("FORCE_PLATFORM", "CORNERS")
            .map(|q| q.f64s())
            .unwrap_or_default();
        let origins = self
            .param("FORCE_PLATFORM", "ORIGIN")
            .map(|q| q.f64s())
            .unwrap_or_default();
        let chan = self.param("FORCE_PLATFORM", "CHANNEL");
        let cal = self.param("FORCE_PLATFORM", "CAL_MATRIX");
        for i in 0..used {
            let Some(&t) = types.get(i) else {
                // the plates after this one have no TYPE either: one error, not USED of them
                errs.push(err(
                    "TYPE",
                    format!("has {} values, plate {} needs one", types.len(), i + 1),
                ));
                break;
            };
            let t = t as u32;
            if corners.len() < 12 * (i + 1) {
                errs.push(err(
                    "CORNERS",
                    format!("has {} values, plate {} needs 12", corners.len(), i + 1),
                ));
                continue;
            }
            if origins.len() < 3 * (i + 1) {
                errs.push(err(
                    "ORIGIN",
                    format!("has {} values, plate {} needs 3", origins.len(), i + 1),
                ));
                continue;
            }
            let mut c = [[0.0; 3]; 4];
            for (k, ck) in c.iter_mut().enumerate() {
                for j in 0..3 {
                    ck[j] = corners[12 * i + 3 * k + j] * u;
                }
            }
            let o = [origins[3 * i] * u, origins[3 * i + 1] * u, origins[3 * i + 2] * u];
            // CHANNEL is (channels per plate × plates); tolerate odd shapes by taking the
            // declared first dimension (or an even split) as the per-plate count.
            let channels: Vec<usize> = match chan {
                None => {
                    errs.push(err("CHANNEL", "missing".into()));
                    continue;
                }
                Some(q) => {
                    let v = q.f64s();
                    let per = match q.dims.len() {
                        0 | 1 => v.len() / used.max(1),
                        _ => q.dims[0],
                    };
                    let need = match t {
                        1 | 2 | 4 => 6,
                        3 => 8,
                        _ => usize::MAX,
                    };
                    let slice = v.get(per * i..per * (i + 1)).unwrap_or(&[]);
                    // extra entries (zero padding for plates with fewer channels) are ignored
                    let slice = &slice[..slice.len().min(need)];
                    if slice.is_empty() {
                        errs.push(err(
                            "CHANNEL",
                            format!("dimensions {:?} hold no channels for plate {}", q.dims, i + 1),
                        ));
                        continue;
                    }
                    match slice
                        .iter()
                        .map(|&x| if x >= 1.0 { Some(x as usize - 1) } else { None })
                        .collect::<Option<Vec<_>>>()
                    {
                        Some(s) => s,
                        None => {
                            errs.push(err(
                                "CHANNEL",
                                format!("plate {} has a channel number below 1: {slice:?}", i + 1),
                            ));
                            continue;
                        }
                    }
                }
            };
            let n = channels.len();
            let mut m: Vec<Vec<f64>> = (0..n)
                .map(|r| (0..n).map(|k| if r == k { 1.0 } else { 0.0 }).collect())
                .collect();
            if let Some(q) = cal {
                let v = q.f64s();
                if q.dims.len() >= 2 && q.dims[0] > 0 && q.dims[1] > 0 {
                    let (d0, d1) = (q.dims[0], q.dims[1]);
                    let skip = d0 * d1;
                    if v.len() >= skip * (i + 1) {
                        // element (row r, column k) = value[r + d0 * k] (first dimension fastest):
                        // the same reading as ezc3d; rows are outputs.
                        let nn = n.min(d0).min(d1);
                        for r in 0..nn {
                            for k in 0..nn {
                                m[r][k] = v[skip * i + r + d0 * k];
                            }
                        }
                    } else if t == 4 && !v.is_empty() {
                        errs.push(err(
                            "CAL_MATRIX",
                            format!("dimensions {:?} hold no matrix for plate {}", q.dims, i + 1),
                        ));
                        continue;
                    }
                }
            }
            plates.push((
                i,
                ForcePlate {
                    plate_type: t,
                    corners_m: c,
                    origin_m: o,
                    channels,
                    cal_matrix: m,
                },
            ));
        }
        (plates, errs)
    }

    /// Convert to the pipeline's [`Capture`] (metres, seconds), computing plate wrenches with
    /// the moment-channel length unit taken from POINT:UNITS (ezc3d's convention). A plate whose
    /// wrench cannot be computed gets NaN series (see [`C3dFile::plate_data`] for the reasons).
    pub fn to_capture(&self) -> Capture {
        let (plates, _) = self.plates_indexed();
        let (plate_data, plate_warnings) = self.plate_data_for(&plates);
        let plates = plates.into_iter().map(|(_, p)| p).collect();
        let mut warnings = self.warnings.clone();
        warnings.extend(plate_warnings);
        Capture {
            markers: self.markers(),
            analogs: self.analog_data(),
            plates,
            plate_data,
            events: self.events.clone(),
            warnings,
        }
    }

    pub fn markers(&self) -> MarkerData {
        let u = self.length_unit_m();
        MarkerData {
            rate_hz: self.point_rate,
            start_time_s: self.start_time_s(),
            labels: self.point_labels.clone(),
            n_frames: self.n_frames,
            xyz_m: self.points.iter().map(|p| [p[0] * u, p[1] * u, p[2] * u]).collect(),
        }
    }

    pub fn analog_data(&self) -> AnalogData {
        AnalogData {
            rate_hz: self.analog_rate,
            start_time_s: self.start_time_s(),
            labels: self.analog_labels.clone(),
            units: self.analog_units.clone(),
            samples: self.analogs.clone(),
        }
    }

    /// Plate wrenches of all plates that [`C3dFile::force_plates`] returns; each failure is
    /// returned as a message and leaves that plate's series NaN.
    pub fn plate_data(&self) -> (PlateData, Vec<String>) {
        let (plates, errs) = self.plates_indexed();
        let (pd, mut msgs) = self.plate_data_for(&plates);
        msgs.extend(errs.iter().map(|e| e.to_string()));
        (pd, msgs)
    }

    fn plate_data_for(&self, plates: &[(usize, ForcePlate)]) -> (PlateData, Vec<String>) {
        let poly = self
            .param("FORCE_PLATFORM", "FPCOPPOLY")
            .map(|q| q.f64s())
            .unwrap_or_default();
        let analogs = self.analog_data();
        let n = analogs.n_samples();
        let mut pd = PlateData {
            rate_hz: self.analog_rate,
            start_time_s: self.start_time_s(),
            plates: Vec::new(),
        };
        let mut msgs = Vec::new();
        for (idx, plate) in plates {
            let pp = poly.get(12 * idx..12 * (idx + 1));
            match forceplate::plate_wrench_with(&analogs, plate, self.length_unit_m(), pp) {
                Ok(w) => pd.plates.push(w),
                Err(e) => {
                    msgs.push(format!("{}: force plate {}: {e}", self.name, idx + 1));
                    pd.plates.push(PlateWrench {
                        force_n: vec![[f64::NAN; 3]; n],
                        moment_nm: vec![[f64::NAN; 3]; n],
                        cop_m: vec![[f64::NAN; 3]; n],
                        tz_nm: vec![f64::NAN; n],
                    });
                }
            }
        }
        (pd, msgs)
    }

    /// Summary for `gaitlab c3d info --json`: header, storage, rates, counts, labels, units,
    /// plates, events, warnings.
    pub fn info_json(&self) -> serde_json::Value {
        let h = &self.header;
        let (plates, _) = self.force_plates();
        let mut warnings = self.warnings.clone();
        warnings.extend(self.plate_data().1);
        serde_json::json!({
            "file": self.name,
            "processor": self.processor.name(),
            "storage": if self.float_storage { "float" } else { "integer" },
            "header": {
                "parameter_block": h.param_block,
                "points": h.n_points,
                "analog_values_per_frame": h.n_analog_total,
                "first_frame": h.first_frame,
                "last_frame": h.last_frame,
                "max_interpolation_gap": h.max_gap,
                "scale": h.scale,
                "data_start_block": h.data_start,
                "analog_samples_per_frame": h.analog_per_frame,
                "frame_rate": h.frame_rate,
                "events": h.events.iter().map(|e| serde_json::json!({"label": e.label, "time_s": e.time_s, "display": e.display})).collect::<Vec<_>>(),
            },
            "points": {
                "count": self.n_points(),
                "frames": self.n_frames,
                "first_frame": self.first_frame,
                "rate_hz": self.point_rate,
                "scale": self.point_scale,
                "units": self.point_units,
                "labels": self.point_labels,
                "descriptions": self.point_descriptions,
            },
            "analogs": {
                "count": self.n_analog_channels(),
                "samples_per_frame": self.analog_per_frame,
                "samples": self.analogs.first().map_or(0, |c| c.len()),
                "rate_hz": self.analog_rate,
                "labels": self.analog_labels,
                "units": self.analog_units,
                "descriptions": self.analog_descriptions,
            },
            "force_platforms": plates.iter().map(|p| serde_json::json!({
                "type": p.plate_type,
                "channels": p.channels.iter().map(|c| c + 1).collect::<Vec<_>>(),
                "corners_m": p.corners_m,
                "origin_m": p.origin_m,
            })).collect::<Vec<_>>(),
            "events": self.events.iter().map(|e| serde_json::json!({"label": e.label, "context": e.context, "time_s": e.time_s})).collect::<Vec<_>>(),
            "groups": self.groups.iter().map(|g| g.name.clone()).collect::<Vec<_>>(),
            "warnings": warnings,
        })
    }

    /// Every parameter: `{GROUP: {NAME: {type, dims, value, description}}}`.
    pub fn parameters_json(&self) -> serde_json::Value {
        let mut m = serde_json::Map::new();
        for g in &self.groups {
            let mut gm = serde_json::Map::new();
            for p in &g.params {
                gm.insert(p.name.clone(), p.to_json());
            }
            m.insert(g.name.clone(), serde_json::Value::Object(gm));
        }
        serde_json::Value::Object(m)
    }
}
