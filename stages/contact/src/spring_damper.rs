//! Foot spring-damper units (METHODS §3.1, Eqs. 3.1–3.5): normal force, friction, per-unit
//! force and moment, and the foot wrench.
//!
//! Ground is the plane `y = 0` (y up, OpenSim). A unit at ground position `p` moving with `v`
//! penetrates by `δ = −p_y` at the rate `δ̇ = −v_y`. Eq. 3.1 is
//! `N = K (δ − y0) (1 + c δ̇)`, zero while `δ ≤ y0`, and never negative (damping must not
//! pull). Both cut-offs are smoothed with the softplus `sp_b(x) = b ln(1 + e^{x/b})`
//! ([`smooth_positive_part`]), a smooth `max(x, 0)` with `0 < sp_b(x) − max(x, 0) ≤ b ln 2`
//! (largest at `x = 0`, and `≤ b e^{−|x|/b}` away from it):
//!
//! ```text
//! N = K · sp_{b_δ}(δ − y0) · sp_{b_f}(1 + c δ̇)
//! ```
//!
//! * `b_δ` = [`UnitSmoothing::onset_width_m`], default **1e-5 m** (10 µm). Onset error: at
//!   most `K b_δ ln 2` (at `δ = y0`, factor `1 + c δ̇ = 1`): **0.069 N for K = 1e4 N/m,
//!   0.69 N for 1e5, 6.9 N for 1e6**; it decays as `K b_δ e^{−|δ − y0|/b_δ}`, so it is below
//!   `1e-40 N` from 1 mm on for K ≤ 1e6 N/m (e.g. the static unit at δ = 1 mm, K = 1e5 gives 100 N exactly
//!   to machine precision).
//! * Swing residual: a unit `h` above the onset gives `N ≤ K b_δ e^{−h/b_δ} · sp(1 + c δ̇)`.
//!   For `h ≥ 0.2 mm`, `K ≤ 1e6 N/m` and `1 + c δ̇ ≤ 10` this is below `1e-6 N`; at 5 cm
//!   `e^{−5000}` underflows and the force is exactly 0 (derivatives 0, no NaN).
//! * `b_f` = [`UnitSmoothing::clamp_width`], default **1e-3** (dimensionless, on the damping
//!   factor). Clamp error: at most `K sp_{b_δ}(δ − y0) · b_f ln 2`, i.e. **0.07 % of the
//!   elastic force** `K (δ − y0)`, largest where the damping factor crosses 0 (where the exact
//!   force is 0); it is `b_f e^{−(1 + c δ̇)/b_f}` of the elastic force above: `2e-12` at a
//!   factor of 0.02, and exactly 0 (`e^{−1000}`) at the static factor 1.
//!
//! `N ≥ 0` holds exactly for `K ≥ 0` (a product of positive factors). The stiffness must not
//! be negative; the layouts' bounds ensure that.

use crate::friction::{friction_force, FrictionParams};
use gaitlab_dual::Scalar;
use nalgebra::Vector3;

/// Smooth `max(x, 0)`: the softplus `b ln(1 + e^{x/b})` of width `b > 0`, in the overflow-free
/// form `max(x, 0) + b ln(1 + e^{−|x|/b})`. Error `(0, b ln 2]`; the derivative is the
/// logistic `1 / (1 + e^{−x/b})`, finite everywhere (exactly 0 far below 0).
pub fn smooth_positive_part<T: Scalar>(x: T, width: f64) -> T {
    if x.re() > 0.0 {
        x + ((-x / width).exp()).ln_1p() * width
    } else {
        ((x / width).exp()).ln_1p() * width
    }
}

/// Smoothing widths of the unit normal force (see the module doc for the errors).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct UnitSmoothing {
    /// Softplus width `b_δ` of the onset at `δ = y0` (m).
    pub onset_width_m: f64,
    /// Softplus width `b_f` of the clamp of the damping factor `1 + c δ̇` (dimensionless).
    pub clamp_width: f64,
}

impl Default for UnitSmoothing {
    fn default() -> Self {
        UnitSmoothing {
            onset_width_m: 1e-5,
            clamp_width: 1e-3,
        }
    }
}

impl UnitSmoothing {
    /// Largest onset error `K b_δ ln 2` (N) for a stiffness `K` (N/m) and damping factor 1.
    pub fn max_onset_error_n(&self, stiffness_n_per_m: f64) -> f64 {
        stiffness_n_per_m * self.onset_width_m * std::f64::consts::LN_2
    }
}

/// Parameters of one unit (Eq. 3.1, 3.2); a scalar type so they can be calibrated.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct UnitParams<T> {
    /// Stiffness `K` (N/m), `≥ 0`.
    pub stiffness_n_per_m: T,
    /// Nonlinear damping coefficient `c` (s/m).
    pub damping_s_per_m: T,
    /// Dynamic friction coefficient `µ`.
    pub friction_coefficient: T,
    /// Resting length `y0` (m): the force starts at `δ = y0`.
    pub resting_length_m: T,
}

impl UnitParams<f64> {
    /// Lift to another scalar (constant derivative parts).
    pub fn lift<T: Scalar>(&self) -> UnitParams<T> {
        UnitParams {
            stiffness_n_per_m: T::cst(self.stiffness_n_per_m),
            damping_s_per_m: T::cst(self.damping_s_per_m),
            friction_coefficient: T::cst(self.friction_coefficient),
            resting_length_m: T::cst(self.resting_length_m),
        }
    }
}

/// Smoothed normal force `N` (N) of Eq. 3.1 at penetration `δ` (m) and rate `δ̇` (m/s).
pub fn normal_force<T: Scalar>(
    penetration_m: T,
    penetration_rate_m_per_s: T,
    p: &UnitParams<T>,
    s: &UnitSmoothing,
) -> T {
    let compression = smooth_positive_part(penetration_m - p.resting_length_m, s.onset_width_m);
    let factor = smooth_positive_part(p.damping_s_per_m * penetration_rate_m_per_s + 1.0, s.clamp_width);
    p.stiffness_n_per_m * compression * factor
}

/// Per-unit force `F_i = [T_x, N, T_z]` (N, ground frame; Eq. 3.3) of a unit at ground
/// position `pos_m` moving with `vel_m_per_s`.
pub fn unit_force<T: Scalar>(
    pos_m: &Vector3<T>,
    vel_m_per_s: &Vector3<T>,
    p: &UnitParams<T>,
    smoothing: &UnitSmoothing,
    friction: &FrictionParams,
) -> Vector3<T> {
    let n = normal_force(-pos_m.y, -vel_m_per_s.y, p, smoothing);
    let [tx, tz] = friction_force(p.friction_coefficient, n, vel_m_per_s.x, vel_m_per_s.z, friction);
    Vector3::new(tx, n, tz)
}

/// Per-unit moment `M_i = d_i × F_i` (N m; Eq. 3.4), `d_i` from the reference point to the unit.
pub fn unit_moment<T: Scalar>(d_m: &Vector3<T>, force_n: &Vector3<T>) -> Vector3<T> {
    d_m.cross(force_n)
}

/// Which foot body a unit rides on (METHODS §2.3: calcaneus = hindfoot, toes = forefoot).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Deserialize, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Segment {
    /// The calcaneus (`calcn_*`) body.
    Hindfoot,
    /// The toes (`toes_*`) body, moving with the MTP joint.
    Forefoot,
}

/// Where the foot wrench is applied (METHODS §3.1, Eq. 3.5 and the `[IMPL]` note).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Application {
    /// The thesis' choice: every unit's force and moment, the forefoot units' included, is
    /// summed into one wrench on the hindfoot body, moments about the hindfoot reference.
    #[default]
    Hindfoot,
    /// Forefoot units load the toes body (moments about the forefoot reference), hindfoot
    /// units the calcaneus: more physical, but the MTP torques change.
    PerBody,
}

/// Kinematics of one unit in ground: body, position (m), velocity (m/s).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct UnitKinematics<T: Scalar> {
    pub segment: Segment,
    pub pos_m: Vector3<T>,
    pub vel_m_per_s: Vector3<T>,
}

/// A resultant force (N) and the moment (N m) about `point_m`, all in ground.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Wrench<T: Scalar> {
    pub point_m: Vector3<T>,
    pub force_n: Vector3<T>,
    pub moment_nm: Vector3<T>,
}

impl<T: Scalar> Wrench<T> {
    /// Zero wrench about `point_m`.
    pub fn zero(point_m: Vector3<T>) -> Self {
        Wrench {
            point_m,
            force_n: Vector3::zeros(),
            moment_nm: Vector3::zeros(),
        }
    }

    /// Add a force applied at ground point `at_m`.
    pub fn add_force_at(&mut self, force_n: &Vector3<T>, at_m: &Vector3<T>) {
        self.force_n += force_n;
        self.moment_nm += unit_moment(&(at_m - self.point_m), force_n);
    }

    /// As a load for `gaitlab_body`'s inverse dynamics on body index `body`.
    pub fn external_load(&self, body: usize) -> gaitlab_body::ExternalLoad<T> {
        gaitlab_body::ExternalLoad {
            body,
            force: self.force_n,
            point: self.point_m,
            torque: self.moment_nm,
        }
    }
}

/// Loads of one foot: the wrench on the hindfoot and, with [`Application::PerBody`], the one on
/// the forefoot (with [`Application::Hindfoot`] it stays zero).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FootLoads<T: Scalar> {
    pub hindfoot: Wrench<T>,
    pub forefoot: Wrench<T>,
}

impl<T: Scalar> FootLoads<T> {
    /// Total force (N) and moment (N m) about the hindfoot reference: `GRF_foot` of Eq. 3.5.
    pub fn total_about_hindfoot(&self) -> Wrench<T> {
        let mut w = self.hindfoot;
        w.force_n += self.forefoot.force_n;
        w.moment_nm +=
            self.forefoot.moment_nm + unit_moment(&(self.forefoot.point_m - w.point_m), &self.forefoot.force_n);
        w
    }
}

/// Everything a foot evaluation needs besides the unit states.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct FootModel {
    pub smoothing: UnitSmoothing,
    pub friction: FrictionParams,
    pub application: Application,
    /// Velocity of the ground surface (m/s, ground frame): a treadmill belt's; zero for an
    /// overground walk. Friction and the penetration rate act on the units' velocity relative
    /// to it (the surface stays the plane `y = 0`).
    pub ground_velocity_m_per_s: [f64; 3],
}

/// Foot wrench (Eq. 3.5) of `units` with parameters `params` (same order), moments about the
/// ground points `hindfoot_ref_m` and `forefoot_ref_m` (the bodies' origins, typically).
pub fn foot_loads<T: Scalar>(
    units: &[UnitKinematics<T>],
    params: &[UnitParams<T>],
    hindfoot_ref_m: &Vector3<T>,
    forefoot_ref_m: &Vector3<T>,
    model: &FootModel,
) -> FootLoads<T> {
    assert_eq!(units.len(), params.len(), "one parameter set per unit");
    let mut loads = FootLoads {
        hindfoot: Wrench::zero(*hindfoot_ref_m),
        forefoot: Wrench::zero(*forefoot_ref_m),
    };
    let g = model.ground_velocity_m_per_s;
    let ground = Vector3::new(T::cst(g[0]), T::cst(g[1]), T::cst(g[2]));
    for (u, p) in units.iter().zip(params) {
        let f = unit_force(
            &u.pos_m,
            &(u.vel_m_per_s - ground),
            p,
            &model.smoothing,
            &model.friction,
        );
        let target = match (model.application, u.segment) {
            (Application::PerBody, Segment::Forefoot) => &mut loads.forefoot,
            _ => &mut loads.hindfoot,
        };
        target.add_force_at(&f, &u.pos_m);
    }
    loads
}
