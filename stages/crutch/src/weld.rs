//! Mean crutch attachment (weld) pose relative to the hand or forearm (METHODS §2.6).

use nalgebra::{Matrix3, Matrix4, Quaternion, Rotation3, SymmetricEigen, UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};

use crate::CrutchError;

/// 4×4 homogeneous transform, row-major: `x_lab = T · [x_body; 1]`.
pub type Transform = [[f64; 4]; 4];

/// Mean pose of the crutch frame in the parent (hand or forearm) body frame.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct WeldPose {
    /// Location of the crutch origin in the parent frame (m): mean of the per-frame values.
    pub translation_m: [f64; 3],
    /// Rotation parent ← crutch (rows), from the quaternion mean.
    pub rotation: [[f64; 3]; 3],
    /// The quaternion mean `[w, x, y, z]` (w ≥ 0): principal eigenvector of Σ q qᵀ (Markley).
    pub quaternion_wxyz: [f64; 4],
    /// Body-fixed X-Y-Z angles of `rotation` (OpenSim weld `orientation`, rad):
    /// `R = Rx(a) Ry(b) Rz(c)`.
    pub orientation_xyz_rad: [f64; 3],
    /// The literal mean of the per-frame X-Y-Z angles (each wrapped around the quaternion
    /// mean's angles), for comparison with the thesis' "mean of the 6 coordinates".
    pub coordinate_mean_xyz_rad: [f64; 3],
    pub n_frames: usize,
    /// RMS distance of the per-frame translations from the mean (m).
    pub translation_rms_m: f64,
    /// RMS angle between the per-frame rotations and the mean (rad).
    pub rotation_rms_rad: f64,
}

fn m4(t: &Transform) -> Matrix4<f64> {
    Matrix4::from_fn(|i, j| t[i][j])
}

/// `R = Rx(a) Ry(b) Rz(c)` → (a, b, c).
pub fn xyz_angles(r: &Matrix3<f64>) -> [f64; 3] {
    let b = r[(0, 2)].clamp(-1.0, 1.0).asin();
    let a = (-r[(1, 2)]).atan2(r[(2, 2)]);
    let c = (-r[(0, 1)]).atan2(r[(0, 0)]);
    [a, b, c]
}

fn wrap(x: f64) -> f64 {
    let y = (x + std::f64::consts::PI).rem_euclid(2.0 * std::f64::consts::PI) - std::f64::consts::PI;
    y
}

/// Mean weld pose from per-frame lab transforms of the parent body (hand or forearm) and of the
/// crutch (e.g. from IK with a 6-DOF crutch joint, or from markers), concatenated over all
/// trials of a capture group. Frames with non-finite entries are skipped. Per frame
/// `T_rel = T_parent⁻¹ T_crutch`; translation: arithmetic mean; rotation: quaternion mean
/// (eigenvector method, sign-invariant).
pub fn mean_weld_pose(parent_lab: &[Transform], crutch_lab: &[Transform]) -> Result<WeldPose, CrutchError> {
    if parent_lab.len() != crutch_lab.len() {
        return Err(CrutchError::Input(format!(
            "weld: {} parent transforms but {} crutch transforms",
            parent_lab.len(),
            crutch_lab.len()
        )));
    }
    let mut ts = Vec::new();
    let mut qs: Vec<UnitQuaternion<f64>> = Vec::new();
    let mut rots = Vec::new();
    for (p, c) in parent_lab.iter().zip(crutch_lab) {
        let (p, c) = (m4(p), m4(c));
        if !(p.iter().chain(c.iter()).all(|x| x.is_finite())) {
            continue;
        }
        let rp: Matrix3<f64> = p.fixed_view::<3, 3>(0, 0).into();
        let rc: Matrix3<f64> = c.fixed_view::<3, 3>(0, 0).into();
        let tp: Vector3<f64> = p.fixed_view::<3, 1>(0, 3).into();
        let tc: Vector3<f64> = c.fixed_view::<3, 1>(0, 3).into();
        let rrel = rp.transpose() * rc;
        let trel = rp.transpose() * (tc - tp);
        // re-orthonormalise (marker-derived rotations may be slightly off)
        let rot = Rotation3::from_matrix(&rrel);
        ts.push(trel);
        qs.push(UnitQuaternion::from_rotation_matrix(&rot));
        rots.push(rot.into_inner());
    }
    let n = ts.len();
    if n == 0 {
        return Err(CrutchError::Input(
            "weld: no frame with finite parent and crutch transforms".into(),
        ));
    }
    let tm = ts.iter().fold(Vector3::zeros(), |a, b| a + b) / n as f64;
    let mut mq = Matrix4::zeros();
    for q in &qs {
        let c = q.coords; // (x, y, z, w)
        mq += c * c.transpose();
    }
    let eig = SymmetricEigen::new(mq);
    let i = (0..4)
        .max_by(|&a, &b| eig.eigenvalues[a].total_cmp(&eig.eigenvalues[b]))
        .unwrap();
    let e = eig.eigenvectors.column(i);
    let mut q = UnitQuaternion::from_quaternion(Quaternion::new(e[3], e[0], e[1], e[2]));
    if q.w < 0.0 {
        q = UnitQuaternion::from_quaternion(-q.into_inner());
    }
    let rm = q.to_rotation_matrix().into_inner();
    let ang = xyz_angles(&rm);
    let mut cm = [0.0; 3];
    for r in &rots {
        let a = xyz_angles(r);
        for k in 0..3 {
            cm[k] += (ang[k] + wrap(a[k] - ang[k])) / n as f64;
        }
    }
    let trms = (ts.iter().map(|t| (t - tm).norm_squared()).sum::<f64>() / n as f64).sqrt();
    let rrms = (qs.iter().map(|x| x.angle_to(&q).powi(2)).sum::<f64>() / n as f64).sqrt();
    Ok(WeldPose {
        translation_m: [tm.x, tm.y, tm.z],
        rotation: [
            [rm[(0, 0)], rm[(0, 1)], rm[(0, 2)]],
            [rm[(1, 0)], rm[(1, 1)], rm[(1, 2)]],
            [rm[(2, 0)], rm[(2, 1)], rm[(2, 2)]],
        ],
        quaternion_wxyz: [q.w, q.i, q.j, q.k],
        orientation_xyz_rad: ang,
        coordinate_mean_xyz_rad: cm,
        n_frames: n,
        translation_rms_m: trms,
        rotation_rms_rad: rrms,
    })
}
