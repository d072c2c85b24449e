//! Crutch-tip parameter file (`data/contact/crutch_tip.toml`): bounds and initial guesses of
//! R_s, K_n, χ and µ_crutch, shared by both crutches.

use super::parse::{check_range, check_sign, toml_error};
use super::{LayoutError, ParamRange};
use crate::hunt_crossley::CrutchTipParams;

/// Validated crutch-tip parameters.
#[derive(Debug, Clone, PartialEq, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CrutchTipSpec {
    pub name: String,
    pub description: String,
    pub radius_m: ParamRange,
    pub stiffness_n_per_m1p5: ParamRange,
    pub damping_n_s_per_m2p5: ParamRange,
    pub friction_coefficient: ParamRange,
}

impl CrutchTipSpec {
    /// Parse and validate; `file` names it in error messages.
    pub fn from_toml_str(text: &str, file: &str) -> Result<Self, LayoutError> {
        let spec: CrutchTipSpec = toml::from_str(text).map_err(|e| toml_error(file, text, &e))?;
        // (name, range, whether the lower bound must be strictly positive)
        let ranges = [
            ("radius_m", &spec.radius_m, true),
            ("stiffness_n_per_m1p5", &spec.stiffness_n_per_m1p5, true),
            ("damping_n_s_per_m2p5", &spec.damping_n_s_per_m2p5, false),
            ("friction_coefficient", &spec.friction_coefficient, false),
        ];
        for (name, r, strict) in ranges {
            check_range(file, "crutch tip", name, r)?;
            check_sign(file, "crutch tip", name, r, strict)?;
        }
        Ok(spec)
    }

    /// The initial guesses as model parameters.
    pub fn initial_params(&self) -> CrutchTipParams<f64> {
        CrutchTipParams {
            radius_m: self.radius_m.initial,
            stiffness_n_per_m1p5: self.stiffness_n_per_m1p5.initial,
            damping_n_s_per_m2p5: self.damping_n_s_per_m2p5.initial,
            friction_coefficient: self.friction_coefficient.initial,
        }
    }
}
