//! The staged calibration schedule (METHODS P4.2, Table 4.6 [MISSING], order INFERRED):
//! step 1 frees one parameter type for every group, each later step frees one more and starts
//! from the previous optimum (states, controls and parameters), optionally followed by
//! re-solves of the last step with tighter consistency tolerances (§4.10: 30 → 20 → 10 N).

use super::params::ParamKind;
use crate::GaitError;

/// Which ground-reaction components the cost tracks in a step (HAT/Full: forces only).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum GrfTracked {
    /// The normal (vertical, y) force only.
    Normal,
    /// All three force components.
    Forces,
    /// Forces and moments.
    All,
}

impl GrfTracked {
    /// Weight factor (0 or 1) of component `c` (0–2 force, 3–5 moment).
    pub fn factor(self, c: usize) -> f64 {
        let on = match self {
            GrfTracked::Normal => c == 1,
            GrfTracked::Forces => c < 3,
            GrfTracked::All => true,
        };
        if on {
            1.0
        } else {
            0.0
        }
    }
}

/// One solve of the schedule.
#[derive(Debug, Clone, PartialEq)]
pub struct CalibrationStep {
    /// Label in results and errors (e.g. `"K"`, `"K+c"`).
    pub name: String,
    /// Parameter types free in this step; the others stay at their current values.
    pub free: Vec<ParamKind>,
    pub tracked: GrfTracked,
    /// Consistency tolerance ε on each force component (N).
    pub force_tol_n: f64,
    /// Consistency tolerance on each moment component (N m); `None`: moments not constrained.
    pub moment_tol_nm: Option<f64>,
}

impl CalibrationStep {
    /// Check the step (something free, positive finite tolerances).
    pub fn validate(&self) -> Result<(), GaitError> {
        let bad = |what: &str, v: f64| {
            GaitError::Input(format!(
                "calibration step '{}': {what} must be positive and finite, got {v}",
                self.name
            ))
        };
        if self.free.is_empty() {
            return Err(GaitError::Input(format!(
                "calibration step '{}': no parameter type is free",
                self.name
            )));
        }
        if !(self.force_tol_n.is_finite() && self.force_tol_n > 0.0) {
            return Err(bad("force_tol_n", self.force_tol_n));
        }
        if let Some(m) = self.moment_tol_nm {
            if !(m.is_finite() && m > 0.0) {
                return Err(bad("moment_tol_nm", m));
            }
        }
        Ok(())
    }
}

/// The thesis' HAT/Full schedule: K (normal force tracked) → K+c (forces) → K+c+µ (forces),
/// all with tolerance `force_tol_n` on the forces and `moment_tol_nm` on the moments, then one
/// re-solve of the last step per entry of `retighten_n` (force tolerance; moments scaled by the
/// same ratio).
pub fn thesis_schedule(force_tol_n: f64, moment_tol_nm: Option<f64>, retighten_n: &[f64]) -> Vec<CalibrationStep> {
    use ParamKind::*;
    let mk = |name: &str, free: Vec<ParamKind>, tracked| CalibrationStep {
        name: name.into(),
        free,
        tracked,
        force_tol_n,
        moment_tol_nm,
    };
    let mut s = vec![
        mk("K", vec![Stiffness], GrfTracked::Normal),
        mk("K+c", vec![Stiffness, Damping], GrfTracked::Forces),
        mk("K+c+mu", vec![Stiffness, Damping, Friction], GrfTracked::Forces),
    ];
    for &t in retighten_n {
        let mut last = s[2].clone();
        last.name = format!("K+c+mu@{t}N");
        last.force_tol_n = t;
        last.moment_tol_nm = moment_tol_nm.map(|m| m * t / force_tol_n);
        s.push(last);
    }
    s
}
