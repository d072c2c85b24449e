//! Full-cycle dynamically consistent tracking with calibrated contact models (METHODS P4.3,
//! issue 15): the D2 problem ([`crate::track`]) whose ground-reaction controls must equal the
//! contact model's wrench (`|GRF_u − GRF_CM(q, q̇, s)| ≤ ε`, [`crate::calibrate::consistency`])
//! at EVERY node, with the parameters `s` fixed at their calibrated values. The controls are
//! free everywhere (no stance mask: the contact model decides where a foot loads), and tracked
//! only where a plate measures the foot (Eq. 4.18: the GRF term applies where experimental
//! GRFs exist; unmeasured contact is predicted).
//!
//! Residual-reduction continuation: one solve per entry of
//! [`DcCycleConfig::reductions_percent`] (the thesis: 70 % then 95 %), each warm-started from
//! the last. Variants ([`DcTracked`]): q + GRF, q only (ground reactions predicted), GRF only
//! (coordinates predicted within their bounds). A solve that does not converge is
//! [`GaitError::NotConverged`]. The last solution is the initial guess of predictions.

use std::sync::Arc;

use gaitlab_body::Model;
use gaitlab_contact::spring_damper::UnitParams;
use gaitlab_ocp::Phase;

use crate::calibrate::consistency::Slot;
use crate::calibrate::{add_consistency, contact_wrenches, ContactSetup};
use crate::reference::TrackingReference;
use crate::track::{track_with, ExtCtx, Extension, Reduction, TrackConfig, TrackResult};
use crate::{Formulation, GaitError};

/// What the DC cycle tracks (P4.3 variants).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DcTracked {
    /// Coordinates and the measured ground reactions (the default).
    CoordinatesAndGrf,
    /// Coordinates only: every ground reaction is the contact model's.
    Coordinates,
    /// Measured ground reactions only: the coordinates are free within their bounds.
    Grf,
}

impl DcTracked {
    /// `q+grf`, `q` or `grf`.
    pub fn parse(s: &str) -> Result<DcTracked, GaitError> {
        match s.trim().to_ascii_lowercase().as_str() {
            "q+grf" => Ok(DcTracked::CoordinatesAndGrf),
            "q" => Ok(DcTracked::Coordinates),
            "grf" => Ok(DcTracked::Grf),
            o => Err(GaitError::Input(format!("tracked '{o}': q+grf, q or grf"))),
        }
    }
    pub fn name(self) -> &'static str {
        match self {
            DcTracked::CoordinatesAndGrf => "q+grf",
            DcTracked::Coordinates => "q",
            DcTracked::Grf => "grf",
        }
    }
}

/// Configuration of [`dc_cycle`].
#[derive(Debug, Clone)]
pub struct DcCycleConfig {
    /// The D2 solver settings (the formulation is forced to D2, the reduction is set per
    /// solve; `warm_start` seeds the first solve).
    pub track: TrackConfig,
    /// Residual reduction of each solve, in percent of the experimental RMS (70 then 95).
    pub reductions_percent: Vec<f64>,
    /// GRF-consistency tolerances: forces (N), moments (N m).
    pub force_tol_n: f64,
    pub moment_tol_nm: f64,
    pub tracked: DcTracked,
}

impl Default for DcCycleConfig {
    /// The thesis' continuation (70 % then 95 % reduction), 30 N / 30 N m consistency, q + GRF.
    fn default() -> Self {
        DcCycleConfig {
            track: TrackConfig::default(),
            reductions_percent: vec![70.0, 95.0],
            force_tol_n: 30.0,
            moment_tol_nm: 30.0,
            tracked: DcTracked::CoordinatesAndGrf,
        }
    }
}

impl DcCycleConfig {
    fn validate(&self) -> Result<(), GaitError> {
        if self.reductions_percent.is_empty() {
            return Err(GaitError::Input("dc cycle: no residual reduction to solve for".into()));
        }
        // below 0: residuals allowed beyond their experimental RMS (a loose first solve)
        if let Some(r) = self.reductions_percent.iter().find(|r| !(r.is_finite() && **r < 100.0)) {
            return Err(GaitError::Input(format!(
                "dc cycle: residual reduction {r} % is not below 100 %"
            )));
        }
        for (k, v) in [("force_tol_n", self.force_tol_n), ("moment_tol_nm", self.moment_tol_nm)] {
            if !(v > 0.0 && v.is_finite()) {
                return Err(GaitError::Input(format!(
                    "dc cycle: {k} = {v} is not a positive tolerance"
                )));
            }
        }
        Ok(())
    }
}

/// Figures of one solve of the continuation.
#[derive(Debug, Clone)]
pub struct DcStep {
    pub reduction_percent: f64,
    pub iterations: usize,
    pub solve_s: f64,
    pub total_s: f64,
    pub status: String,
    /// Pelvis residual RMS per component after the solve (N, N m).
    pub residual_rms: [f64; 6],
    pub rmse_deg_mean: f64,
    pub rmse_cm_mean: f64,
    /// GRF controls vs measured (N, N m), every node.
    pub rmse_grf_n_mean: f64,
    pub rmse_grm_nm_mean: f64,
    /// Contact model (at the solution) vs measured, over the nodes a plate measures in stance.
    pub cm_rmse_grf_n_mean: f64,
    pub cm_rmse_grm_nm_mean: f64,
}

/// Result of [`dc_cycle`].
#[derive(Debug, Clone)]
pub struct DcCycleResult {
    pub steps: Vec<DcStep>,
    /// The last solve's solution.
    pub solution: TrackResult,
    /// The contact model's wrench per foot (reference order) at every node of the solution.
    pub cm_grf: Vec<Vec<[f64; 6]>>,
    /// The contact model where no plate measures, at the initial guess (the warm start) and
    /// at the solution.
    pub unmeasured_at_guess: Vec<UnmeasuredContact>,
    pub unmeasured_at_solution: Vec<UnmeasuredContact>,
}

/// The fixed-parameter contact model at every node.
struct DcExt<'a> {
    setup: &'a ContactSetup,
    params: &'a [UnitParams<f64>],
    cfg: &'a DcCycleConfig,
}

impl Extension for DcExt<'_> {
    fn grf_weight_factor(&self, _c: usize) -> f64 {
        match self.cfg.tracked {
            DcTracked::Coordinates => 0.0,
            _ => 1.0,
        }
    }
    fn q_weight_factor(&self) -> f64 {
        match self.cfg.tracked {
            DcTracked::Grf => 0.0,
            _ => 1.0,
        }
    }
    fn grf_controls_masked(&self) -> bool {
        false
    }
    fn extend(&self, ph: &mut Phase, ctx: &ExtCtx) -> Result<(), GaitError> {
        let slots: Vec<[Slot; 4]> = self
            .params
            .iter()
            .map(|p| {
                [
                    Slot::Fixed(p.stiffness_n_per_m),
                    Slot::Fixed(p.damping_s_per_m),
                    Slot::Fixed(p.friction_coefficient),
                    Slot::Fixed(p.resting_length_m),
                ]
            })
            .collect();
        let everywhere: Vec<Vec<f64>> = ctx.stance.iter().map(|s| vec![1.0; s.len()]).collect();
        add_consistency(
            ph,
            ctx,
            self.setup,
            &slots,
            &[],
            &everywhere,
            self.cfg.force_tol_n,
            Some(self.cfg.moment_tol_nm),
        )
    }
}

/// Where the contact model loads a foot that no plate measures in stance, at a motion: per
/// foot (reference order) the largest |F| (N) there and its time (s).
#[derive(Debug, Clone, PartialEq)]
pub struct UnmeasuredContact {
    pub body: String,
    pub max_force_n: f64,
    pub at_s: f64,
}

/// [`UnmeasuredContact`] of the contact model with `params` at the nodes of `motion`.
pub fn unmeasured_contact(
    model: &Model,
    reference: &TrackingReference,
    setup: &ContactSetup,
    params: &[UnitParams<f64>],
    motion: &TrackResult,
) -> Result<Vec<UnmeasuredContact>, GaitError> {
    let cw = contact_wrenches(model, reference, setup, motion, params, true)?;
    Ok(reference
        .grf
        .iter()
        .enumerate()
        .map(|(f, g)| {
            let (mut max_force_n, mut at_s) = (0.0, f64::NAN);
            for (n, w) in cw.per_node[f].iter().enumerate() {
                let m = (w[0] * w[0] + w[1] * w[1] + w[2] * w[2]).sqrt();
                if !cw.measured[f][n] && m > max_force_n {
                    (max_force_n, at_s) = (m, motion.time[n]);
                }
            }
            UnmeasuredContact {
                body: g.body.clone(),
                max_force_n,
                at_s,
            }
        })
        .collect())
}

/// Track `reference` (its whole time span) with the contact model of `setup` at the group
/// parameters `params` (one per layout group, e.g. [`crate::calibrate::calibrate`]'s), in the
/// residual-reduction continuation of `cfg`.
pub fn dc_cycle(
    model: &Model,
    reference: &TrackingReference,
    setup: &ContactSetup,
    params: &[UnitParams<f64>],
    cfg: &DcCycleConfig,
) -> Result<DcCycleResult, GaitError> {
    setup.validate()?;
    cfg.validate()?;
    if params.len() != setup.layout.groups.len() {
        return Err(GaitError::Input(format!(
            "dc cycle: {} parameter sets for the {} groups of layout '{}'",
            params.len(),
            setup.layout.groups.len(),
            setup.layout.name
        )));
    }
    if reference.grf.is_empty() {
        return Err(GaitError::Input(
            "dc cycle: the reference names no ground-reaction foot".into(),
        ));
    }
    let solve_model = crate::track::solve_model(model, cfg.track.smooth_splines)?;
    let eval_model: &Model = &solve_model;
    let unmeasured_at_guess = match &cfg.track.warm_start {
        Some(w) => unmeasured_contact(eval_model, reference, setup, params, w)?,
        None => vec![],
    };
    let describe = |u: &[UnmeasuredContact]| {
        u.iter()
            .map(|c| format!("{} {:.0} N at {:.3} s", c.body, c.max_force_n, c.at_s))
            .collect::<Vec<_>>()
            .join(", ")
    };
    let ext = DcExt { setup, params, cfg };
    let mut warm = cfg.track.warm_start.clone();
    let mut steps = vec![];
    let mut last: Option<Arc<TrackResult>> = None;
    for &r in &cfg.reductions_percent {
        let tc = TrackConfig {
            formulation: Formulation::D2,
            reduction: Reduction::Fraction((1.0 - r / 100.0).max(1e-6)),
            warm_start: warm.clone(),
            ..cfg.track.clone()
        };
        let (tr, _) = track_with(model, reference, &tc, Some(&ext))?;
        if !tr.converged {
            return Err(GaitError::NotConverged(format!(
                "dc cycle at {r} % residual reduction ({} iterations, {:.1} s): {}{}",
                tr.iterations,
                tr.solve_s,
                tr.status,
                if unmeasured_at_guess.is_empty() {
                    String::new()
                } else {
                    format!(
                        "; contact-model force where no plate measures, at the warm start: {}",
                        describe(&unmeasured_at_guess)
                    )
                }
            )));
        }
        let cw = contact_wrenches(eval_model, reference, setup, &tr, params, false)?;
        steps.push(DcStep {
            reduction_percent: r,
            iterations: tr.iterations,
            solve_s: tr.solve_s,
            total_s: tr.total_s,
            status: tr.status.clone(),
            residual_rms: tr.residual_rms_after,
            rmse_deg_mean: tr.rmse_deg_mean,
            rmse_cm_mean: tr.rmse_cm_mean,
            rmse_grf_n_mean: tr.rmse_grf_n_mean,
            rmse_grm_nm_mean: tr.rmse_grm_nm_mean,
            cm_rmse_grf_n_mean: cw.rmse_grf_n_mean,
            cm_rmse_grm_nm_mean: cw.rmse_grm_nm_mean,
        });
        let tr = Arc::new(tr);
        warm = Some(tr.clone());
        last = Some(tr);
    }
    let solution = Arc::try_unwrap(last.expect("at least one solve")).unwrap_or_else(|a| (*a).clone());
    let cm_grf = contact_wrenches(eval_model, reference, setup, &solution, params, true)?.per_node;
    let unmeasured_at_solution = unmeasured_contact(eval_model, reference, setup, params, &solution)?;
    Ok(DcCycleResult {
        steps,
        solution,
        cm_grf,
        unmeasured_at_guess,
        unmeasured_at_solution,
    })
}
