//! Crutch frames from markers, plate outlines, small vector helpers.

use gaitlab_mocap::{ForcePlate, MarkerData};
use nalgebra::{Matrix3, Rotation3, Vector3};
use serde::{Deserialize, Serialize};

use crate::CrutchError;

pub type V3 = [f64; 3];

/// Where the crutch tip is.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum Tip {
    /// A marker on (or at) the tip; its mean crutch-frame position in the calibration trial is
    /// used afterwards (so a hidden tip marker does not lose the tip).
    Marker(String),
    /// Known offset of the tip in the crutch frame (m).
    Offset(V3),
}

/// One instrumented crutch: its name, side, markers, tip and load-cell channels.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CrutchDef {
    /// e.g. `r_crutch`; used in messages and output column names.
    pub name: String,
    /// Event context: `Right` / `Left`.
    pub side: String,
    /// ≥ 3 marker labels; the first three define the crutch frame (crate docs).
    pub markers: Vec<String>,
    pub tip: Tip,
    /// Exactly 3 raw load-cell channel labels (columns of the load-cell table).
    pub channels: Vec<String>,
}

pub(crate) fn v(a: V3) -> Vector3<f64> {
    Vector3::new(a[0], a[1], a[2])
}
pub(crate) fn a3(v: &Vector3<f64>) -> V3 {
    [v.x, v.y, v.z]
}
pub(crate) fn finite3(a: V3) -> bool {
    a.iter().all(|x| x.is_finite())
}

/// Crutch pose in the lab: `x_lab = rot * x_crutch + pos`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Pose {
    pub rot: Matrix3<f64>,
    pub pos: Vector3<f64>,
}

impl Pose {
    pub fn apply(&self, p: V3) -> V3 {
        a3(&(self.rot * v(p) + self.pos))
    }
}

pub(crate) fn marker_indices(md: &MarkerData, def: &CrutchDef) -> Result<Vec<usize>, CrutchError> {
    if def.markers.len() < 3 {
        return Err(CrutchError::Input(format!(
            "crutch {}: {} markers given, at least 3 are needed to define the crutch frame",
            def.name,
            def.markers.len()
        )));
    }
    def.markers
        .iter()
        .map(|m| {
            md.index_of(m).ok_or_else(|| {
                CrutchError::Input(format!("crutch {}: marker '{}' not in the marker data", def.name, m))
            })
        })
        .collect()
}

/// Frame from the first three markers (crate docs); `None` when missing or degenerate.
pub(crate) fn frame3(p0: V3, p1: V3, p2: V3) -> Option<Pose> {
    if !(finite3(p0) && finite3(p1) && finite3(p2)) {
        return None;
    }
    let (o, a, b) = (v(p0), v(p1), v(p2));
    let z = (a - o).try_normalize(1e-9)?;
    let w = b - o;
    let x = (w - z * w.dot(&z)).try_normalize(1e-9)?;
    let y = z.cross(&x);
    Some(Pose {
        rot: Matrix3::from_columns(&[x, y, z]),
        pos: o,
    })
}

/// Least-squares rigid fit (Kabsch) of `local` points onto `lab` points (finite pairs only;
/// at least 3 needed).
pub(crate) fn kabsch(local: &[V3], lab: &[V3]) -> Option<Pose> {
    let pairs: Vec<(Vector3<f64>, Vector3<f64>)> = local
        .iter()
        .zip(lab)
        .filter(|(l, g)| finite3(**l) && finite3(**g))
        .map(|(l, g)| (v(*l), v(*g)))
        .collect();
    if pairs.len() < 3 {
        return None;
    }
    let n = pairs.len() as f64;
    let cl = pairs.iter().fold(Vector3::zeros(), |s, p| s + p.0) / n;
    let cg = pairs.iter().fold(Vector3::zeros(), |s, p| s + p.1) / n;
    let mut h = Matrix3::zeros();
    for (l, g) in &pairs {
        h += (g - cg) * (l - cl).transpose();
    }
    let svd = h.svd(true, true);
    let (u, vt) = (svd.u?, svd.v_t?);
    // degenerate (collinear) marker sets: second singular value ~ 0
    let mut s = svd.singular_values.as_slice().to_vec();
    s.sort_by(|a, b| b.total_cmp(a));
    if s[1] <= 1e-10 * s[0].max(1e-300) {
        return None;
    }
    let d = (u * vt).determinant().signum();
    let rot = u * Matrix3::from_diagonal(&Vector3::new(1.0, 1.0, d)) * vt;
    Some(Pose {
        rot,
        pos: cg - rot * cl,
    })
}

/// Marker template in the crutch frame: mean crutch-frame coordinates (3-marker frame) over the
/// frames where every crutch marker is visible.
pub(crate) fn build_template(md: &MarkerData, idx: &[usize], name: &str) -> Result<Vec<V3>, CrutchError> {
    let mut sum = vec![Vector3::zeros(); idx.len()];
    let mut n = 0usize;
    for f in 0..md.n_frames {
        let pts: Vec<V3> = idx.iter().map(|&i| md.get(f, i)).collect();
        if !pts.iter().all(|p| finite3(*p)) {
            continue;
        }
        if let Some(pose) = frame3(pts[0], pts[1], pts[2]) {
            for (s, p) in sum.iter_mut().zip(&pts) {
                *s += pose.rot.transpose() * (v(*p) - pose.pos);
            }
            n += 1;
        }
    }
    if n == 0 {
        return Err(CrutchError::Input(format!(
            "crutch {name}: no frame with all crutch markers visible (and not collinear)"
        )));
    }
    Ok(sum.iter().map(|s| a3(&(s / n as f64))).collect())
}

/// Per-frame crutch pose from the markers and the template (Kabsch; `None` with < 3 visible).
pub(crate) fn poses(md: &MarkerData, idx: &[usize], template: &[V3]) -> Vec<Option<Pose>> {
    (0..md.n_frames)
        .map(|f| {
            let lab: Vec<V3> = idx.iter().map(|&i| md.get(f, i)).collect();
            kabsch(template, &lab)
        })
        .collect()
}

/// Unit upward normal and centre of a plate surface.
pub(crate) fn plate_normal_centre(p: &ForcePlate) -> (V3, V3) {
    gaitlab_mocap::sync::plate_frame(p)
}

/// Is `point` inside the plate outline (projected onto the plate plane, `margin_m` outward
/// allowed) and within `max_height_m` of its surface (either side)?
pub(crate) fn on_plate(p: &ForcePlate, point: V3, margin_m: f64, max_height_m: f64) -> bool {
    if !finite3(point) {
        return false;
    }
    let (n, c) = plate_normal_centre(p);
    let (n, c, x) = (v(n), v(c), v(point));
    let h = (x - c).dot(&n);
    if h.abs() > max_height_m {
        return false;
    }
    let q = x - n * h;
    // convex quad: inside when on the inner side of each edge (by at least -margin)
    let cs: Vec<Vector3<f64>> = p.corners_m.iter().map(|k| v(*k)).collect();
    for i in 0..4 {
        let (a, b) = (cs[i], cs[(i + 1) % 4]);
        let e = b - a;
        let inward = n.cross(&e).try_normalize(1e-12);
        let Some(mut inw) = inward else { return false };
        // orient towards the centre
        if inw.dot(&(c - a)) < 0.0 {
            inw = -inw;
        }
        if inw.dot(&(q - a)) < -margin_m {
            return false;
        }
    }
    true
}

/// Rotation matrix as rows.
pub(crate) fn rows(m: &Matrix3<f64>) -> [[f64; 3]; 3] {
    [
        [m[(0, 0)], m[(0, 1)], m[(0, 2)]],
        [m[(1, 0)], m[(1, 1)], m[(1, 2)]],
        [m[(2, 0)], m[(2, 1)], m[(2, 2)]],
    ]
}

pub(crate) fn from_rows(r: &[[f64; 3]; 3]) -> Matrix3<f64> {
    Matrix3::new(
        r[0][0], r[0][1], r[0][2], r[1][0], r[1][1], r[1][2], r[2][0], r[2][1], r[2][2],
    )
}

#[allow(dead_code)]
pub(crate) fn rotation(m: Matrix3<f64>) -> Rotation3<f64> {
    Rotation3::from_matrix(&m)
}

fn to_transform(p: &Pose) -> crate::weld::Transform {
    let mut t = [[0.0; 4]; 4];
    for i in 0..3 {
        for j in 0..3 {
            t[i][j] = p.rot[(i, j)];
        }
        t[i][3] = p.pos[i];
    }
    t[3][3] = 1.0;
    t
}

/// Frame from three points as the crutch frame is defined (origin `p0`, `z` towards `p1`, `x`
/// towards `p2`), as a 4×4 lab transform; `None` when missing or collinear. Useful for hand
/// or forearm frames from three markers too.
pub fn frame_from_three(p0: V3, p1: V3, p2: V3) -> Option<crate::weld::Transform> {
    frame3(p0, p1, p2).map(|p| to_transform(&p))
}

/// Least-squares rigid fit (Kabsch) of body-frame points `local` onto lab points `lab`
/// (non-finite pairs skipped, ≥ 3 needed), as a 4×4 lab transform.
pub fn rigid_fit(local: &[V3], lab: &[V3]) -> Option<crate::weld::Transform> {
    kabsch(local, lab).map(|p| to_transform(&p))
}

/// Per-frame lab transform of a calibrated crutch from markers (its template, Kabsch).
pub fn crutch_transforms(
    md: &MarkerData,
    cal: &crate::calib::CrutchCal,
) -> Result<Vec<Option<crate::weld::Transform>>, CrutchError> {
    let idx = marker_indices(md, &cal.crutch)?;
    Ok(poses(md, &idx, &cal.template_m)
        .iter()
        .map(|p| p.as_ref().map(to_transform))
        .collect())
}
