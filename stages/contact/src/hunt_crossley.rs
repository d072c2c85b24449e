//! Crutch-tip sphere against the ground plane (METHODS §3.2, Eq. 3.6; Hunt–Crossley).
//!
//! A sphere of radius `R_s` centred at the crutch tip point `c` (ground `y = 0`, y up)
//! penetrates by `δ = R_s − c_y` at the rate `δ̇ = −ċ_y`. Eq. 3.6,
//! `N = K_n δ^{3/2} + χ δ^{3/2} δ̇`, is written `N = K_n δ^{3/2} (1 + (χ / K_n) δ̇)` and both
//! cut-offs are smoothed with the softplus of [`smooth_positive_part`] (as the foot units):
//!
//! ```text
//! N = K_n · q^{3/2} · sp_{b_f}(1 + (χ / K_n) δ̇),   q = sp_{b_δ}(δ)
//! ```
//!
//! * `q > 0` replaces `|δ|` of Eq. 3.6, so `δ^{3/2}` is never taken of a negative number;
//!   `q^{3/2}` is `q · sqrt(q)`, and where `q` underflows to exactly 0 (`δ < −0.0075 m` with
//!   the default width) the power is the constant 0: value and derivatives 0, no `0 · ∞`.
//! * Onset error (default `b_δ` = **1e-5 m**): `K_n (q^{3/2} − max(δ, 0)^{3/2})` is at most
//!   `0.6258 K_n b_δ^{3/2}` (reached at `δ ≈ 0.27 b_δ`; at `δ = 0` it is
//!   `K_n (b_δ ln 2)^{3/2} = 0.577 K_n b_δ^{3/2}`): **2.0e-2 N for K_n = 1e6 N/m^{3/2},
//!   0.20 N for 1e7**; from `δ = 0.2 mm` on, the relative error
//!   `(3/2) (b_δ/δ) e^{−δ/b_δ}` is below `2e-10`.
//! * Swing residual: a tip `h` above the ground gives at most `K_n (b_δ e^{−h/b_δ})^{3/2}` times
//!   the damping factor; below `1e-6 N` for `h ≥ 0.15 mm` (K_n ≤ 1e8, factor ≤ 10), exactly 0
//!   from 7.5 mm.
//! * Clamp `b_f` (default **1e-3**, on the damping factor): error at most `b_f ln 2` = 0.07 %
//!   of the elastic force `K_n q^{3/2}`, where the factor crosses 0.
//!
//! `K_n` must be positive (the damping enters as `χ / K_n`); the crutch file's bounds ensure it.
//! The tangential force is the foot's law ([`crate::friction`]) with `µ_crutch`, from the
//! centre's ground-plane velocity (the spin of the tip is not modelled). A crutch tip gives a
//! force only, applied at the centre (METHODS §3.2).

use crate::friction::{friction_force, FrictionParams};
use crate::spring_damper::smooth_positive_part;
use gaitlab_dual::Scalar;
use nalgebra::Vector3;

/// Parameters of one crutch tip; a scalar type so they can be calibrated.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CrutchTipParams<T> {
    /// Sphere radius `R_s` (m).
    pub radius_m: T,
    /// Generalised normal stiffness `K_n` (N/m^{3/2}), `> 0`.
    pub stiffness_n_per_m1p5: T,
    /// Hysteresis damping factor `χ` (N s/m^{5/2}).
    pub damping_n_s_per_m2p5: T,
    /// Friction coefficient `µ_crutch`.
    pub friction_coefficient: T,
}

impl CrutchTipParams<f64> {
    /// Lift to another scalar (constant derivative parts).
    pub fn lift<T: Scalar>(&self) -> CrutchTipParams<T> {
        CrutchTipParams {
            radius_m: T::cst(self.radius_m),
            stiffness_n_per_m1p5: T::cst(self.stiffness_n_per_m1p5),
            damping_n_s_per_m2p5: T::cst(self.damping_n_s_per_m2p5),
            friction_coefficient: T::cst(self.friction_coefficient),
        }
    }
}

/// Smoothing widths of the crutch-tip normal force (see the module doc).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TipSmoothing {
    /// Softplus width `b_δ` of the onset at `δ = 0` (m).
    pub onset_width_m: f64,
    /// Softplus width `b_f` of the clamp of the damping factor (dimensionless).
    pub clamp_width: f64,
}

impl Default for TipSmoothing {
    fn default() -> Self {
        TipSmoothing {
            onset_width_m: 1e-5,
            clamp_width: 1e-3,
        }
    }
}

impl TipSmoothing {
    /// Largest onset error `0.6258 K_n b_δ^{3/2}` (N) for a stiffness `K_n` (N/m^{3/2}) and
    /// damping factor 1 (`max_u sp(u)^{3/2} − max(u, 0)^{3/2} = 0.62578` at `u ≈ 0.27`).
    pub fn max_onset_error_n(&self, stiffness_n_per_m1p5: f64) -> f64 {
        0.62578 * stiffness_n_per_m1p5 * self.onset_width_m.powf(1.5)
    }
}

/// `q^{3/2}` for `q ≥ 0`, with value and derivatives 0 at exactly `q = 0`.
fn pow_three_halves<T: Scalar>(q: T) -> T {
    if q.re() > 0.0 {
        q * q.sqrt()
    } else {
        T::zero()
    }
}

/// Smoothed Hunt–Crossley normal force `N` (N) at penetration `δ` (m) and rate `δ̇` (m/s).
pub fn normal_force<T: Scalar>(
    penetration_m: T,
    penetration_rate_m_per_s: T,
    p: &CrutchTipParams<T>,
    s: &TipSmoothing,
) -> T {
    let q = smooth_positive_part(penetration_m, s.onset_width_m);
    let damping_s_per_m = p.damping_n_s_per_m2p5 / p.stiffness_n_per_m1p5;
    let factor = smooth_positive_part(damping_s_per_m * penetration_rate_m_per_s + 1.0, s.clamp_width);
    p.stiffness_n_per_m1p5 * pow_three_halves(q) * factor
}

/// Force `[T_x, N, T_z]` (N, ground) on a crutch tip whose sphere centre is at ground position
/// `centre_m` moving with `vel_m_per_s`.
pub fn crutch_tip_force<T: Scalar>(
    centre_m: &Vector3<T>,
    vel_m_per_s: &Vector3<T>,
    p: &CrutchTipParams<T>,
    smoothing: &TipSmoothing,
    friction: &FrictionParams,
) -> Vector3<T> {
    let n = normal_force(p.radius_m - centre_m.y, -vel_m_per_s.y, p, smoothing);
    let [tx, tz] = friction_force(p.friction_coefficient, n, vel_m_per_s.x, vel_m_per_s.z, friction);
    Vector3::new(tx, n, tz)
}
