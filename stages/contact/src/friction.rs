//! Smooth Coulomb friction (METHODS §3.1, Eq. 3.2), shared by the foot units and the crutch
//! tips.
//!
//! The thesis' law is `T = µ · tanh(v_s / v_l) · N`, pointing against the sliding velocity
//! `v_slide = (v_x, v_z)` (the AP–ML components; y is up), with the latching velocity
//! `v_l = 0.05 m/s`. Written as a vector, `T_vec = −µ N tanh(‖v‖ / v_l) v / ‖v‖`, which is
//! `0 / 0` at rest and not differentiable there (the derivative of `‖v‖` is infinite at 0, so
//! dual numbers would give NaN). Here the norm is regularised,
//!
//! ```text
//! s = sqrt(v_x² + v_z² + ε²),   T_vec = −µ N tanh(s / v_l) · v / s,
//! ```
//!
//! with `ε` = [`FrictionParams::norm_regularisation_m_per_s`] (default `1e-4 m/s`). The
//! result is smooth everywhere; at rest `T_vec = 0` and its slope is `−µ N / v_l` (up to a
//! relative `(ε / v_l)² / 3`), i.e. the slope of the exact law.
//!
//! **Error.** With `h(x) = tanh(x / v_l) / x`, the magnitude error is `|v| · |h(s) − h(|v|)|`
//! `≤ sup|h'| · |v| (s − |v|) ≤ (M / v_l²) · ε² / 2`, where
//! `M = max_u (tanh u − u sech² u) / u² ≈ 0.3434`. So for every sliding speed
//! `‖T_reg − T_exact‖ ≤ 0.172 (ε / v_l)² µ N`: `6.9e-7 µ N` for the defaults (below
//! `1e-3 N` for any `µ N` up to 1400 N). The direction is exact (`v / s` is parallel to `v`).

use gaitlab_dual::Scalar;

/// Latching velocity `v_l` of the thesis (METHODS §3.1, fixed): 0.05 m/s.
pub const LATCHING_VELOCITY_M_PER_S: f64 = 0.05;

/// Default regularisation `ε` of the sliding-speed norm: 1e-4 m/s.
pub const NORM_REGULARISATION_M_PER_S: f64 = 1e-4;

/// `M = max_u (tanh u − u sech² u) / u²` (at `u ≈ 1.1`), the constant of the error bound.
const ERROR_CONSTANT: f64 = 0.3435;

/// Fixed (not calibrated) constants of the friction law.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FrictionParams {
    /// Latching velocity `v_l` (m/s): `tanh(v_s / v_l)` reaches 0.76 at `v_s = v_l`.
    pub latching_velocity_m_per_s: f64,
    /// `ε` of the regularised norm `sqrt(v² + ε²)` (m/s).
    pub norm_regularisation_m_per_s: f64,
}

impl Default for FrictionParams {
    fn default() -> Self {
        FrictionParams {
            latching_velocity_m_per_s: LATCHING_VELOCITY_M_PER_S,
            norm_regularisation_m_per_s: NORM_REGULARISATION_M_PER_S,
        }
    }
}

impl FrictionParams {
    /// Upper bound of `‖T_reg − T_exact‖ / (µ N)` over all sliding speeds (see the module doc):
    /// `M ε² / (2 v_l²)`.
    pub fn max_relative_error(&self) -> f64 {
        let r = self.norm_regularisation_m_per_s / self.latching_velocity_m_per_s;
        0.5 * ERROR_CONSTANT * r * r
    }
}

/// Tangential force `[T_x, T_z]` (N) of a contact with normal force `normal_n` (N) and friction
/// coefficient `mu`, sliding with ground-plane velocity `(v_x, v_z)` (m/s).
pub fn friction_force<T: Scalar>(mu: T, normal_n: T, v_x_m_per_s: T, v_z_m_per_s: T, p: &FrictionParams) -> [T; 2] {
    let eps = p.norm_regularisation_m_per_s;
    let s = (v_x_m_per_s * v_x_m_per_s + v_z_m_per_s * v_z_m_per_s + eps * eps).sqrt();
    let tanh = (s / p.latching_velocity_m_per_s).tanh();
    let gain = -(mu * normal_n * tanh / s);
    [gain * v_x_m_per_s, gain * v_z_m_per_s]
}
