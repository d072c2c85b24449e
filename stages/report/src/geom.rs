//! Lab geometry: marker sampling at event times, the progression frame.

use gaitlab_mocap::MarkerData;
use serde::{Deserialize, Serialize};

use crate::ReportError;

pub type V3 = [f64; 3];

pub fn sub(a: V3, b: V3) -> V3 {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}
pub fn dot(a: V3, b: V3) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}
pub fn cross(a: V3, b: V3) -> V3 {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}
pub fn norm(a: V3) -> f64 {
    dot(a, a).sqrt()
}
pub fn finite(a: V3) -> bool {
    a.iter().all(|v| v.is_finite())
}

/// `+x` → (0, +1.0) etc.
pub fn parse_axis(s: &str) -> Result<(usize, f64), ReportError> {
    let s = s.trim();
    let (sign, name) = match s.as_bytes().first() {
        Some(b'-') => (-1.0, &s[1..]),
        Some(b'+') => (1.0, &s[1..]),
        _ => (1.0, s),
    };
    let k = match name {
        "x" | "X" => 0,
        "y" | "Y" => 1,
        "z" | "Z" => 2,
        _ => {
            return Err(ReportError::Config(format!(
                "axis '{s}': expected +x, -x, +y, -y, +z or -z"
            )))
        }
    };
    Ok((k, sign))
}

/// Position of marker `idx` at time `t`, linear between frames; None outside the record or
/// where a neighbouring frame is missing.
pub fn marker_at(m: &MarkerData, idx: usize, t: f64) -> Option<V3> {
    if m.n_frames == 0 || m.rate_hz <= 0.0 {
        return None;
    }
    let f = (t - m.start_time_s) * m.rate_hz;
    if f < -1e-9 || f > (m.n_frames - 1) as f64 + 1e-9 {
        return None;
    }
    let f = f.clamp(0.0, (m.n_frames - 1) as f64);
    let i = (f.floor() as usize).min(m.n_frames.saturating_sub(2));
    let w = f - i as f64;
    let a = m.get(i, idx);
    if m.n_frames == 1 {
        return finite(a).then_some(a);
    }
    let b = m.get(i + 1, idx);
    let p = [
        a[0] + w * (b[0] - a[0]),
        a[1] + w * (b[1] - a[1]),
        a[2] + w * (b[2] - a[2]),
    ];
    // a missing neighbour with zero weight does not matter
    if finite(p) {
        Some(p)
    } else if w < 1e-9 && finite(a) {
        Some(a)
    } else if w > 1.0 - 1e-9 && finite(b) {
        Some(b)
    } else {
        None
    }
}

/// Centroid of the markers in `idx` at frame `f` (those present at that frame; None if none).
pub fn centroid_frame(m: &MarkerData, idx: &[usize], f: usize) -> Option<V3> {
    let mut c = [0.0; 3];
    let mut k = 0.0;
    for &i in idx {
        let p = m.get(f, i);
        if finite(p) {
            for j in 0..3 {
                c[j] += p[j];
            }
            k += 1.0;
        }
    }
    // use a frame only when all markers are there, so the centroid does not jump
    (k == idx.len() as f64 && k > 0.0).then(|| [c[0] / k, c[1] / k, c[2] / k])
}

/// Indices of the labels present in the trial.
pub fn present(m: &MarkerData, labels: &[String]) -> Vec<usize> {
    labels.iter().filter_map(|l| m.index_of(l)).collect()
}

/// Orthonormal walking frame: `forward` (horizontal), `lateral` = vertical × forward (points
/// to the subject's left), `vertical`; `origin` on the walking line.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Frame {
    pub origin: V3,
    pub forward: V3,
    pub lateral: V3,
    pub vertical: V3,
    pub vertical_axis: usize,
    /// How `forward` was found.
    pub method: String,
    /// Pelvis-centroid mean horizontal speed (m/s), NaN without pelvis markers.
    pub pelvis_speed_m_s: f64,
}

impl Frame {
    pub fn fwd(&self, p: V3) -> f64 {
        dot(sub(p, self.origin), self.forward)
    }
    pub fn lat(&self, p: V3) -> f64 {
        dot(sub(p, self.origin), self.lateral)
    }
    pub fn up(&self, p: V3) -> f64 {
        dot(sub(p, self.origin), self.vertical)
    }
    pub fn from_forward(
        mut fwd: V3,
        vertical_axis: usize,
        origin: V3,
        method: String,
        pelvis_speed: f64,
    ) -> Result<Frame, ReportError> {
        let mut vert = [0.0; 3];
        vert[vertical_axis] = 1.0;
        fwd[vertical_axis] = 0.0;
        let n = norm(fwd);
        if !(n > 0.0 && n.is_finite()) {
            return Err(ReportError::Data(
                "walking direction is undefined (no horizontal motion)".into(),
            ));
        }
        let forward = [fwd[0] / n, fwd[1] / n, fwd[2] / n];
        let lateral = cross(vert, forward);
        let mut o = origin;
        o[vertical_axis] = 0.0;
        Ok(Frame {
            origin: o,
            forward,
            lateral,
            vertical: vert,
            vertical_axis,
            method,
            pelvis_speed_m_s: pelvis_speed,
        })
    }
}

/// Mean horizontal velocity of the centroid of `idx` (m/s): displacement between the first and
/// last frames where all are present, over the time between them.
pub fn mean_velocity(m: &MarkerData, idx: &[usize], vertical_axis: usize) -> Option<(V3, V3)> {
    if idx.is_empty() {
        return None;
    }
    let first = (0..m.n_frames).find_map(|f| centroid_frame(m, idx, f).map(|c| (f, c)))?;
    let last = (0..m.n_frames)
        .rev()
        .find_map(|f| centroid_frame(m, idx, f).map(|c| (f, c)))?;
    if last.0 <= first.0 {
        return None;
    }
    let dt = (last.0 - first.0) as f64 / m.rate_hz;
    let mut v = sub(last.1, first.1);
    v[vertical_axis] = 0.0;
    Some(([v[0] / dt, v[1] / dt, v[2] / dt], first.1))
}
