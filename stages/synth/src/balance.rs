//! Balance of a parametric motion: a zero-moment-point (ZMP) dynamics filter on the pelvis path.
//!
//! The kinematics of [`crate::motion`] fix where the feet and crutch tips are; they do not by
//! themselves make the motion *physically* supportable: the total ground wrench that inverse
//! dynamics demands must have its ZMP (the floor point about which its horizontal moment
//! vanishes) inside the support polygon of the contacts, or no split over the contacts with
//! unilateral normal forces and centres of pressure inside the soles exists
//! ([`crate::loads`] then falls back to a non-physical split).
//!
//! The filter moves the pelvis (and with it the body) horizontally so that the ZMP follows a
//! target inside the support: the share-weighted mean of the contacts' prior points
//! (heel → toe along a flat foot, the rocker's contact line, the crutch tips; shares ramp
//! smoothly in and out, so the target is continuous). Cart-table model (Kajita): a horizontal
//! shift Δ(t) of the centre of mass at height h moves the ZMP by `Δ − (h/g) Δ̈`; for the
//! harmonic k of the cycle (ω_k = 2πk/T) that is a gain `1 + h ω_k²/g`. The ZMP error of one
//! cycle, sampled on the model's own inverse dynamics, is expanded in harmonics and the pelvis
//! path corrected by `−e_k / (1 + h ω_k²/g)`; the real body is not a cart, so this is iterated
//! (each pass re-solves the constrained kinematics and re-measures) until the ZMP stays within
//! [`ZMP_TOL_M`] of its target. The correction is a periodic function of time added to the
//! `pelvis_tx`/`pelvis_tz` references; it is part of the truth's motion parameters.

use gaitlab_body::{forward_kinematics, inverse_dynamics, momentum::com, Model, Workspace};
use nalgebra::{Vector3, Vector6};

use crate::loads::{prior_point, root_response, share};
use crate::motion::{solve_motion, ModelInfo, MotionFrames, MotionParams};
use crate::SynthError;

/// Harmonics of the pelvis correction (cycle frequency multiples), at most.
pub const HARMONICS: usize = 30;
/// Sampling interval of the filter's measurements (s): the marker rate, so no feature of the
/// trial's frames falls between samples.
pub const SAMPLE_DT_S: f64 = 0.01;
/// Largest horizontal ZMP deviation from its target accepted (m).
pub const ZMP_TOL_M: f64 = 0.005;
/// Filter passes at most.
pub const MAX_PASSES: usize = 12;

/// Periodic horizontal pelvis correction in the model frame (x forward, z right), metres:
/// `d(t) = c0 + Σ_k a_k cos(k ω t) + b_k sin(k ω t)`, ω = 2π / period.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct PelvisCorrection {
    pub period_s: f64,
    /// `[c0, a_1, b_1, a_2, b_2, …]` for x and z.
    pub x: Vec<f64>,
    pub z: Vec<f64>,
}

impl PelvisCorrection {
    pub fn zero(period_s: f64, harmonics: usize) -> Self {
        PelvisCorrection {
            period_s,
            x: vec![0.0; 1 + 2 * harmonics],
            z: vec![0.0; 1 + 2 * harmonics],
        }
    }
    /// (dx, dz) at time t.
    pub fn at(&self, t: f64) -> (f64, f64) {
        let ev = |c: &[f64]| {
            if c.is_empty() || self.period_s <= 0.0 {
                return 0.0;
            }
            let w = 2.0 * std::f64::consts::PI / self.period_s;
            let mut v = c[0];
            for k in 1..=(c.len() - 1) / 2 {
                let a = k as f64 * w * t;
                v += c[2 * k - 1] * a.cos() + c[2 * k] * a.sin();
            }
            v
        };
        (ev(&self.x), ev(&self.z))
    }
}

/// ZMP of the total ground wrench demanded at each frame and its target (model frame, floor
/// plane: (x, z)).
pub struct ZmpTrace {
    pub zmp: Vec<[f64; 2]>,
    pub target: Vec<[f64; 2]>,
}

impl ZmpTrace {
    /// Largest distance of the ZMP from its target over the frames (m).
    pub fn max_error(&self) -> f64 {
        (0..self.zmp.len()).map(|i| self.error(i)).fold(0.0, f64::max)
    }
    pub fn error(&self, i: usize) -> f64 {
        let (a, b) = (self.zmp[i], self.target[i]);
        (a[0] - b[0]).hypot(a[1] - b[1])
    }
}

/// The ZMP the motion demands and its target, frame by frame.
pub fn zmp_trace(model: &Model, p: &MotionParams, m: &MotionFrames) -> Result<ZmpTrace, SynthError> {
    let info = ModelInfo::new(model, p)?;
    let n = model.ndof();
    let mut ws = Workspace::<f64>::new(model);
    let mut tau = vec![0.0; n];
    let root = 0usize;
    let mut out = ZmpTrace {
        zmp: vec![],
        target: vec![],
    };
    for (f, &t) in m.times.iter().enumerate() {
        let (q, qd, qdd) = (&m.q[f], &m.qd[f], &m.qdd[f]);
        inverse_dynamics(model, &mut ws, q, qd, qdd, &[], &mut tau);
        let tau0 = Vector6::from_iterator(tau[..6].iter().copied());
        // the root's six generalised forces are affine in a wrench applied at the floor origin
        let a = root_response(model, &mut ws, (q, qd, qdd), &tau[..6], root, Vector3::zeros());
        let w = a
            .lu()
            .solve(&(-tau0))
            .ok_or_else(|| SynthError::Dynamics(format!("singular root wrench map at t = {t:.3} s")))?;
        let fy = w[1];
        if fy <= 0.0 {
            return Err(SynthError::Dynamics(format!(
                "the motion needs a downward ground force at t = {t:.3} s ({fy:.1} N)"
            )));
        }
        // moment about (px, 0, pz): M − p × F; horizontal components vanish at the ZMP
        out.zmp.push([w[5] / fy, -w[3] / fy]);
        forward_kinematics(model, &mut ws, q);
        let (mut sx, mut sz, mut sw) = (0.0, 0.0, 0.0);
        for l in p.limbs() {
            let s = share(p, l, t);
            if s > 1e-9 {
                let (_, pt) = prior_point(&info, p, l, &ws, t);
                sx += s * pt.x;
                sz += s * pt.z;
                sw += s;
            }
        }
        if sw <= 0.0 {
            return Err(SynthError::Dynamics(format!(
                "no contact at t = {t:.3} s (flight phase)"
            )));
        }
        out.target.push([sx / sw, sz / sw]);
    }
    Ok(out)
}

/// What the filter did.
#[derive(Clone, Debug, PartialEq)]
pub struct BalanceReport {
    pub passes: usize,
    /// Largest ZMP deviation from its target before and after (m).
    pub zmp_error_before_m: f64,
    pub zmp_error_after_m: f64,
}

/// Find the pelvis correction that balances a periodic motion (no-op for a static pose).
pub fn balance(model: &Model, p: &MotionParams) -> Result<(PelvisCorrection, BalanceReport), SynthError> {
    let period = p.cycle_s;
    let samples = ((period / SAMPLE_DT_S).round() as usize).max(16);
    let harmonics = HARMONICS.min(samples / 2 - 1);
    let mut corr = PelvisCorrection::zero(period, harmonics);
    if p.speed_m_s == 0.0 {
        return Ok((
            corr,
            BalanceReport {
                passes: 0,
                zmp_error_before_m: 0.0,
                zmp_error_after_m: 0.0,
            },
        ));
    }
    // one cycle (the second: the motion is periodic from t = 0 on)
    let times: Vec<f64> = (0..samples)
        .map(|i| period * (1.0 + i as f64 / samples as f64))
        .collect();
    let mut h = None;
    let (mut before, mut after) = (f64::NAN, f64::NAN);
    let mut passes = 0;
    let mut best = f64::INFINITY;
    for pass in 0..=MAX_PASSES {
        let mut pp = p.clone();
        pp.balance = Some(corr.clone());
        let frames = solve_motion(model, &pp, &times)?;
        let tr = zmp_trace(model, &pp, &frames)?;
        let err = tr.max_error();
        if pass == 0 {
            before = err;
        }
        after = err;
        if std::env::var("SYNTH_BALANCE_DEBUG").is_ok() {
            let worst = (0..times.len())
                .max_by(|&a, &b| tr.error(a).total_cmp(&tr.error(b)))
                .unwrap_or(0);
            eprintln!(
                "balance pass {pass}: max {err:.4} m at t {:.3} (zmp {:?}, target {:?})",
                times[worst], tr.zmp[worst], tr.target[worst]
            );
        }
        // done when on target, or when a pass no longer helps (what is left is above the
        // harmonics or not a horizontal-shift effect)
        let stalled = pass > 2 && err > 0.97 * best;
        best = best.min(err);
        if err < ZMP_TOL_M || pass == MAX_PASSES || stalled {
            break;
        }
        passes = pass + 1;
        let h = *h.get_or_insert_with(|| {
            let mut ws = Workspace::<f64>::new(model);
            forward_kinematics(model, &mut ws, &frames.q[0]);
            com(model, &ws).y
        });
        let w0 = 2.0 * std::f64::consts::PI / period;
        let ex: Vec<f64> = tr.zmp.iter().zip(&tr.target).map(|(z, t)| z[0] - t[0]).collect();
        let ez: Vec<f64> = tr.zmp.iter().zip(&tr.target).map(|(z, t)| z[1] - t[1]).collect();
        // horizontal shifts: cart-table gain 1 + h ω²/g per harmonic
        let cart = |k: usize| -1.0 / (1.0 + h * (k as f64 * w0).powi(2) / 9.80665);
        update(&mut corr.x, &ex, &times, w0, harmonics, cart);
        update(&mut corr.z, &ez, &times, w0, harmonics, cart);
    }
    Ok((
        corr,
        BalanceReport {
            passes,
            zmp_error_before_m: before,
            zmp_error_after_m: after,
        },
    ))
}

/// Add `gain(k) ×` harmonic k of the samples `e` (at `times`) to the series `c`.
fn update(c: &mut [f64], e: &[f64], times: &[f64], w0: f64, harmonics: usize, gain: impl Fn(usize) -> f64) {
    let nn = e.len() as f64;
    c[0] += gain(0) * e.iter().sum::<f64>() / nn;
    for k in 1..=harmonics {
        let (mut ak, mut bk) = (0.0, 0.0);
        for (i, &ei) in e.iter().enumerate() {
            let a = k as f64 * w0 * times[i];
            ak += ei * a.cos();
            bk += ei * a.sin();
        }
        c[2 * k - 1] += gain(k) * 2.0 * ak / nn;
        c[2 * k] += gain(k) * 2.0 * bk / nn;
    }
}
