//! Plain data types of one capture, in SI units and the lab frame.
//!
//! Readers (C3D, TRC, MOT, crutch CSV) produce them; `sync` and `events` consume them;
//! `to_table` / `from_table` convert to the column layout of the artifacts:
//! `time_s`; markers `<label>.x|.y|.z` (m); analogs by channel label;
//! plates `fp<i>.fx|fy|fz|mx|my|mz|copx|copy|copz|tz` (i from 1).

use gaitlab_table::{Table, TableError};

/// Marker trajectories. `xyz_m[frame * labels.len() + marker]`, metres, NaN when missing.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct MarkerData {
    pub rate_hz: f64,
    /// Time of frame 0 in seconds (C3D: (first_frame - 1) / rate, so the first frame is at 0 unless
    /// the capture was trimmed).
    pub start_time_s: f64,
    pub labels: Vec<String>,
    pub n_frames: usize,
    pub xyz_m: Vec<[f64; 3]>,
}

impl MarkerData {
    pub fn get(&self, frame: usize, marker: usize) -> [f64; 3] {
        self.xyz_m[frame * self.labels.len() + marker]
    }
    pub fn index_of(&self, label: &str) -> Option<usize> {
        self.labels.iter().position(|l| l == label)
    }
    pub fn time_s(&self, frame: usize) -> f64 {
        self.start_time_s + frame as f64 / self.rate_hz
    }
    pub fn times_s(&self) -> Vec<f64> {
        (0..self.n_frames).map(|i| self.time_s(i)).collect()
    }
    /// One marker's trajectory as three columns.
    pub fn trajectory(&self, marker: usize) -> [Vec<f64>; 3] {
        let mut out = [Vec::new(), Vec::new(), Vec::new()];
        for f in 0..self.n_frames {
            let p = self.get(f, marker);
            for k in 0..3 {
                out[k].push(p[k]);
            }
        }
        out
    }

    pub fn to_table(&self) -> Table {
        let mut t = Table::new();
        t.push("time_s", self.times_s()).expect("fresh table");
        for (m, label) in self.labels.iter().enumerate() {
            let [x, y, z] = self.trajectory(m);
            for (axis, col) in [("x", x), ("y", y), ("z", z)] {
                // duplicate labels get a numeric suffix so the table stays valid
                let mut name = format!("{label}.{axis}");
                let mut k = 2;
                while t.index_of(&name).is_some() {
                    name = format!("{label}_{k}.{axis}");
                    k += 1;
                }
                t.push(name, col).expect("same length");
            }
        }
        t
    }

    pub fn from_table(t: &Table) -> Result<Self, TableError> {
        let time = t.require("time_s")?;
        let mut labels = Vec::new();
        for name in t.names() {
            if let Some(l) = name.strip_suffix(".x") {
                labels.push(l.to_string());
            }
        }
        let n = time.len();
        let mut xyz_m = vec![[f64::NAN; 3]; n * labels.len()];
        for (m, l) in labels.iter().enumerate() {
            for (k, axis) in ["x", "y", "z"].iter().enumerate() {
                let col = t.require(&format!("{l}.{axis}"))?;
                for f in 0..n {
                    xyz_m[f * labels.len() + m][k] = col[f];
                }
            }
        }
        let rate_hz = if n > 1 {
            (n - 1) as f64 / (time[n - 1] - time[0])
        } else {
            0.0
        };
        Ok(MarkerData {
            rate_hz,
            start_time_s: time.first().copied().unwrap_or(0.0),
            labels,
            n_frames: n,
            xyz_m,
        })
    }
}

/// Analog channels in physical units (scale, offset and general scale applied).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct AnalogData {
    pub rate_hz: f64,
    pub start_time_s: f64,
    pub labels: Vec<String>,
    pub units: Vec<String>,
    /// `samples[channel][sample]`
    pub samples: Vec<Vec<f64>>,
}

impl AnalogData {
    pub fn n_samples(&self) -> usize {
        self.samples.first().map_or(0, |c| c.len())
    }
    pub fn to_table(&self) -> Table {
        let mut t = Table::new();
        let n = self.n_samples();
        t.push(
            "time_s",
            (0..n).map(|i| self.start_time_s + i as f64 / self.rate_hz).collect(),
        )
        .expect("fresh table");
        for (label, col) in self.labels.iter().zip(&self.samples) {
            let mut name = label.clone();
            let mut k = 2;
            while t.index_of(&name).is_some() || name == "time_s" {
                name = format!("{label}_{k}");
                k += 1;
            }
            t.push(name, col.clone()).expect("same length");
        }
        t
    }
}

/// Geometry and calibration of one force platform, as stored in FORCE_PLATFORM (lab frame, metres).
#[derive(Clone, Debug, PartialEq)]
pub struct ForcePlate {
    /// FORCE_PLATFORM:TYPE (1–4 supported)
    pub plate_type: u32,
    /// Four corners in the lab frame (m), in the C3D order.
    pub corners_m: [[f64; 3]; 4],
    /// FORCE_PLATFORM:ORIGIN as stored (m, plate frame: from the plate centre to the
    /// transducer origin, as the C3D spec defines it).
    pub origin_m: [f64; 3],
    /// Analog channel index (0-based) of each plate input, in FORCE_PLATFORM:CHANNEL order.
    pub channels: Vec<usize>,
    /// Calibration matrix (rows = outputs), identity when absent. Type 4 uses it.
    pub cal_matrix: Vec<Vec<f64>>,
}

impl ForcePlate {
    /// Centre of the plate surface in the lab frame (mean of the corners).
    pub fn centre_m(&self) -> [f64; 3] {
        let mut c = [0.0; 3];
        for p in &self.corners_m {
            for k in 0..3 {
                c[k] += p[k] / 4.0;
            }
        }
        c
    }
}

/// Wrench time series of one plate in the lab frame, at the analog rate.
/// Force (N), moment about the plate centre (N·m), centre of pressure (m; NaN where it is
/// undefined or masked), free moment about the vertical through the CoP (N·m).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct PlateWrench {
    pub force_n: Vec<[f64; 3]>,
    pub moment_nm: Vec<[f64; 3]>,
    pub cop_m: Vec<[f64; 3]>,
    pub tz_nm: Vec<f64>,
}

/// All plates of a capture on one time base.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct PlateData {
    pub rate_hz: f64,
    pub start_time_s: f64,
    pub plates: Vec<PlateWrench>,
}

pub const PLATE_FIELDS: [&str; 10] = ["fx", "fy", "fz", "mx", "my", "mz", "copx", "copy", "copz", "tz"];

impl PlateData {
    pub fn n_samples(&self) -> usize {
        self.plates.first().map_or(0, |p| p.force_n.len())
    }
    pub fn to_table(&self) -> Table {
        let mut t = Table::new();
        let n = self.n_samples();
        t.push(
            "time_s",
            (0..n).map(|i| self.start_time_s + i as f64 / self.rate_hz).collect(),
        )
        .expect("fresh table");
        for (i, p) in self.plates.iter().enumerate() {
            let cols: [Vec<f64>; 10] = [
                p.force_n.iter().map(|v| v[0]).collect(),
                p.force_n.iter().map(|v| v[1]).collect(),
                p.force_n.iter().map(|v| v[2]).collect(),
                p.moment_nm.iter().map(|v| v[0]).collect(),
                p.moment_nm.iter().map(|v| v[1]).collect(),
                p.moment_nm.iter().map(|v| v[2]).collect(),
                p.cop_m.iter().map(|v| v[0]).collect(),
                p.cop_m.iter().map(|v| v[1]).collect(),
                p.cop_m.iter().map(|v| v[2]).collect(),
                p.tz_nm.clone(),
            ];
            for (field, col) in PLATE_FIELDS.iter().zip(cols) {
                t.push(format!("fp{}.{}", i + 1, field), col).expect("same length");
            }
        }
        t
    }

    pub fn from_table(t: &Table) -> Result<Self, TableError> {
        let time = t.require("time_s")?;
        let n = time.len();
        let mut plates = Vec::new();
        let mut i = 1;
        while t.get(&format!("fp{i}.fx")).is_some() {
            let c = |f: &str| t.require(&format!("fp{i}.{f}"));
            let (fx, fy, fz) = (c("fx")?, c("fy")?, c("fz")?);
            let (mx, my, mz) = (c("mx")?, c("my")?, c("mz")?);
            let (cx, cy, cz, tz) = (c("copx")?, c("copy")?, c("copz")?, c("tz")?);
            plates.push(PlateWrench {
                force_n: (0..n).map(|k| [fx[k], fy[k], fz[k]]).collect(),
                moment_nm: (0..n).map(|k| [mx[k], my[k], mz[k]]).collect(),
                cop_m: (0..n).map(|k| [cx[k], cy[k], cz[k]]).collect(),
                tz_nm: tz.to_vec(),
            });
            i += 1;
        }
        let rate_hz = if n > 1 {
            (n - 1) as f64 / (time[n - 1] - time[0])
        } else {
            0.0
        };
        Ok(PlateData {
            rate_hz,
            start_time_s: time.first().copied().unwrap_or(0.0),
            plates,
        })
    }
}

/// A labelled instant (C3D EVENT group or detected), e.g. `Foot Strike` / `Left`.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Event {
    pub label: String,
    /// `Left`, `Right` or `General` (C3D EVENT:CONTEXTS)
    pub context: String,
    pub time_s: f64,
    /// Where it came from: `c3d`, `plate`, `kinematic`.
    pub source: String,
}

/// Everything read from one capture file.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Capture {
    pub markers: MarkerData,
    pub analogs: AnalogData,
    pub plates: Vec<ForcePlate>,
    /// Plate wrenches computed from `analogs` and `plates` (empty when there are no plates).
    pub plate_data: PlateData,
    pub events: Vec<Event>,
    /// Reader warnings (e.g. a truncated data section read up to its last complete frame).
    pub warnings: Vec<String>,
}
