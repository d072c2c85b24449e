//! Calibrated contact parameters (METHODS §3.3, §4.4): the parameter vector per group, its
//! bounds, its NLP scaling and the contact setup (layout, scaling, foot model).
//!
//! Left and right feet share one parameter set per group (§3.3 symmetry). Each group carries a
//! stiffness `K` (N/m), a damping coefficient `c` (s/m) and a friction coefficient `µ`; the
//! resting length `y0` stays fixed at the layout's value (0 for `foot16_6groups`, Ch.3/4) unless
//! a step frees it ([`ParamKind::RestingLength`], issue 15: it absorbs the offset between a
//! model's sole and the floor in real IK poses). In the NLP the stiffness is the parameter
//! `K · 1e-4` (the thesis' scaling), `y0` is `y0 · 100` (cm), `c` and `µ` are unscaled.

use gaitlab_contact::layout::{FootGeometry, FootLayout, FootScales, ParamRange};
use gaitlab_contact::spring_damper::{FootModel, UnitParams};

use crate::GaitError;

/// Scale of the stiffness in the NLP: the decision variable is `K · STIFFNESS_SCALE`.
pub const STIFFNESS_SCALE: f64 = 1e-4;
/// Scale of the resting length in the NLP: the decision variable is `y0 · RESTING_LENGTH_SCALE`.
pub const RESTING_LENGTH_SCALE: f64 = 1e2;

/// A calibrated parameter type.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum ParamKind {
    /// `K` (N/m).
    Stiffness,
    /// `c` (s/m).
    Damping,
    /// `µ` (dimensionless).
    Friction,
    /// `y0` (m): the penetration at which a unit's force starts (negative: above the floor).
    RestingLength,
}

impl ParamKind {
    /// All kinds, in the thesis' order of release (K → c → µ).
    pub const ALL: [ParamKind; 3] = [ParamKind::Stiffness, ParamKind::Damping, ParamKind::Friction];
    /// The thesis' three and the resting length (the order of a group's parameter slots).
    pub const EVERY: [ParamKind; 4] = [
        ParamKind::Stiffness,
        ParamKind::Damping,
        ParamKind::Friction,
        ParamKind::RestingLength,
    ];

    /// Field name with units, as in the layout files.
    pub fn name(self) -> &'static str {
        match self {
            ParamKind::Stiffness => "stiffness_n_per_m",
            ParamKind::Damping => "damping_s_per_m",
            ParamKind::Friction => "friction_coefficient",
            ParamKind::RestingLength => "resting_length_m",
        }
    }

    /// Short symbol (`K`, `c`, `mu`).
    pub fn symbol(self) -> &'static str {
        match self {
            ParamKind::Stiffness => "K",
            ParamKind::Damping => "c",
            ParamKind::Friction => "mu",
            ParamKind::RestingLength => "y0",
        }
    }

    /// NLP value = physical value × this.
    pub fn nlp_scale(self) -> f64 {
        match self {
            ParamKind::Stiffness => STIFFNESS_SCALE,
            ParamKind::RestingLength => RESTING_LENGTH_SCALE,
            _ => 1.0,
        }
    }

    /// The value of this kind in `p`.
    pub fn get(self, p: &UnitParams<f64>) -> f64 {
        match self {
            ParamKind::Stiffness => p.stiffness_n_per_m,
            ParamKind::Damping => p.damping_s_per_m,
            ParamKind::Friction => p.friction_coefficient,
            ParamKind::RestingLength => p.resting_length_m,
        }
    }

    /// Set this kind in `p`.
    pub fn set(self, p: &mut UnitParams<f64>, v: f64) {
        match self {
            ParamKind::Stiffness => p.stiffness_n_per_m = v,
            ParamKind::Damping => p.damping_s_per_m = v,
            ParamKind::Friction => p.friction_coefficient = v,
            ParamKind::RestingLength => p.resting_length_m = v,
        }
    }

    /// The layout group's range of this kind.
    pub fn range(self, g: &gaitlab_contact::layout::Group) -> ParamRange {
        match self {
            ParamKind::Stiffness => g.stiffness_n_per_m,
            ParamKind::Damping => g.damping_s_per_m,
            ParamKind::Friction => g.friction_coefficient,
            ParamKind::RestingLength => g.resting_length_m,
        }
    }
}

/// The foot-contact model being calibrated: unit layout (groups with bounds and initial
/// guesses), the subject's foot scale factors and the unit force model (smoothing, friction
/// latching velocity, where the wrench is applied).
#[derive(Debug, Clone)]
pub struct ContactSetup {
    pub layout: FootLayout,
    pub scales: FootScales,
    pub foot_model: FootModel,
}

impl ContactSetup {
    /// A shipped layout (`foot16_6groups`, `foot10_4groups`) with unit scales and the default
    /// force model (wrench on the hindfoot, the thesis' choice).
    pub fn builtin(layout: &str) -> Result<Self, GaitError> {
        let layout = FootLayout::builtin(layout).map_err(|e| GaitError::Input(e.to_string()))?;
        Ok(Self::new(layout))
    }

    /// Parse layout TOML (`file` names it in errors), checked against the built-in model's feet.
    pub fn from_toml_str(text: &str, file: &str) -> Result<Self, GaitError> {
        let layout = FootLayout::from_toml_str(text, file, &FootGeometry::builtin())
            .map_err(|e| GaitError::Input(e.to_string()))?;
        Ok(Self::new(layout))
    }

    /// A layout with unit scales and the default force model.
    pub fn new(layout: FootLayout) -> Self {
        ContactSetup {
            layout,
            scales: FootScales::default(),
            foot_model: FootModel::default(),
        }
    }

    /// Check every group's ranges (finite, `lower ≤ initial ≤ upper`, `K ≥ 0`): one-line
    /// errors naming the layout, the group and the parameter.
    pub fn validate(&self) -> Result<(), GaitError> {
        for g in &self.layout.groups {
            for (name, r) in ParamKind::EVERY.iter().map(|k| (k.name(), k.range(g))) {
                let item = format!("contact layout '{}' group {} {name}", self.layout.name, g.id);
                if !(r.lower.is_finite() && r.upper.is_finite() && r.initial.is_finite()) {
                    return Err(GaitError::Input(format!(
                        "{item}: bounds and initial value must be finite"
                    )));
                }
                if r.lower > r.upper {
                    return Err(GaitError::Input(format!(
                        "{item}: lower bound {} > upper bound {}",
                        r.lower, r.upper
                    )));
                }
                if r.initial < r.lower || r.initial > r.upper {
                    return Err(GaitError::Input(format!(
                        "{item}: initial value {} outside [{}, {}]",
                        r.initial, r.lower, r.upper
                    )));
                }
            }
            if g.stiffness_n_per_m.lower < 0.0 {
                return Err(GaitError::Input(format!(
                    "contact layout '{}' group {} stiffness_n_per_m: lower bound {} < 0",
                    self.layout.name, g.id, g.stiffness_n_per_m.lower
                )));
            }
        }
        Ok(())
    }

    /// The layout's initial guesses, one set per group.
    pub fn initial_group_params(&self) -> Vec<UnitParams<f64>> {
        self.layout.groups.iter().map(|g| g.initial_params()).collect()
    }
}

/// A calibrated parameter of the result.
#[derive(Debug, Clone, PartialEq)]
pub struct CalibratedParam {
    /// `K_g1`, `c_g3`, `mu_g6`, `y0_g2`, …
    pub name: String,
    /// Group id of the layout file.
    pub group: u32,
    pub kind: ParamKind,
    /// Physical value (N/m, s/m, dimensionless, m).
    pub value: f64,
    pub lower: f64,
    pub upper: f64,
    /// Within 1e-6 × (upper − lower) of a bound.
    pub at_bound: bool,
}

/// The parameter list of a result: every group's K, c and µ with bounds, and its y0 where the
/// layout gives it a range (lower < upper).
pub fn calibrated_params(setup: &ContactSetup, values: &[UnitParams<f64>]) -> Vec<CalibratedParam> {
    let mut out = vec![];
    for (g, v) in setup.layout.groups.iter().zip(values) {
        for k in ParamKind::EVERY {
            let r = k.range(g);
            if k == ParamKind::RestingLength && r.lower >= r.upper {
                continue;
            }
            let value = k.get(v);
            let tol = 1e-6 * (r.upper - r.lower).abs().max(1e-12);
            out.push(CalibratedParam {
                name: format!("{}_g{}", k.symbol(), g.id),
                group: g.id,
                kind: k,
                value,
                lower: r.lower,
                upper: r.upper,
                at_bound: (value - r.lower).abs() <= tol || (r.upper - value).abs() <= tol,
            });
        }
    }
    out
}
