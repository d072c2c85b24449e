//! # gaitlab-gait — dynamically consistent tracking of gait cycles
//!
//! Direct-collocation tracking (METHODS §4, problem P4.1): formulations A1–D2 (track markers
//! or coordinates, with measured or adjusted ground reactions, accelerations or jerks as
//! controls), residual reduction to ±5 % / ±50 % of the experimental residual RMS, bounds from
//! the experimental ranges (App. C), fixed initial and final times. Built on `gaitlab-ocp`
//! (transcription, ripopt) and `gaitlab-body` (inverse dynamics, markers); see [`bridge`] for
//! how body functions are differentiated with ocp's dual types.
//!
//! Contact calibration (P4.2): [`calibrate::calibrate`], D2 plus the foot-contact parameters
//! as static parameters and GRF-consistency path constraints, in stages.
//!
//! Full-cycle DC tracking with the calibrated contact models (P4.3): [`dc_cycle::dc_cycle`],
//! the initial guess of predictions.
//!
//! Entry points: [`track`] (pure: model + reference + config → result) and
//! [`run_track_command`] (OpenSim files → `solution.sto` + `summary.json`).

pub mod bridge;
pub mod calibrate;
pub mod command;
pub mod dc_cycle;
mod markers;
pub mod reference;
pub mod study;
pub mod track;

pub use command::{
    run_track_command, solution_from_table, solution_table, summary_json, write_outputs, TrackArgs, TrackSummary,
};
pub use dc_cycle::{dc_cycle, unmeasured_contact, DcCycleConfig, DcCycleResult, DcStep, DcTracked, UnmeasuredContact};
pub use reference::{
    coordinates_on_grid, external_loads_grf, load_opensim_reference, stance_cycle, FootGrf, LoadOptions,
    MarkerReference, Spline, TrackingReference,
};
pub use study::{
    formulation_study, parse_formulations, run_formulation_study_command, FormulationStudy, ALL_FORMULATIONS,
};
pub use track::{
    parse_transcription, track, Formulation, Reduction, ResidualCurvature, TrackConfig, TrackResult, Tracked,
};

/// The collocation scheme a [`TrackConfig`] names (see [`parse_transcription`]).
pub use gaitlab_ocp::Transcription;

/// Errors of this crate.
#[derive(Debug)]
pub enum GaitError {
    /// Bad input (files, sizes, names, options).
    Input(String),
    /// The optimal-control layer rejected the problem.
    Ocp(gaitlab_ocp::OcpError),
    /// Model loading or evaluation.
    Body(String),
    /// Writing outputs.
    Io(String),
    /// A solve that must converge did not (e.g. a calibration step; not to be cached).
    NotConverged(String),
}

impl std::fmt::Display for GaitError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            GaitError::Input(s) => write!(f, "track input: {s}"),
            GaitError::Ocp(e) => write!(f, "track problem: {e}"),
            GaitError::Body(s) => write!(f, "track model: {s}"),
            GaitError::Io(s) => write!(f, "track output: {s}"),
            GaitError::NotConverged(s) => write!(f, "not converged: {s}"),
        }
    }
}

impl std::error::Error for GaitError {}

impl From<gaitlab_ocp::OcpError> for GaitError {
    fn from(e: gaitlab_ocp::OcpError) -> Self {
        GaitError::Ocp(e)
    }
}
