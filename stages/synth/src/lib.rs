//! Synthetic capture sessions with known ground truth.
//!
//! Two generators:
//! * [`walker`] (the demo's, kinematic): a parametric marker walker (lab frame z up, walking
//!   along +x) with stance feet fixed on the floor, a double-hump vertical ground reaction
//!   under each stance foot, two force plates and an instrumented-crutch logger at 80 Hz on its
//!   own clock.
//! * [`model_session`] (model-driven, dynamically consistent): parametric periodic motions of
//!   the built-in 37-DOF model (+ crutch and orthosis variants) solved by a constrained IK so
//!   that stance feet and crutch tips do not slip ([`motion`]), balanced by a ZMP filter on the
//!   pelvis path so that the contacts can carry them ([`balance`]); external loads distributed over
//!   the contacts so that inverse dynamics leaves zero pelvis residuals ([`loads`]); markers by
//!   forward kinematics, plate analogs, crutch load cells, static and crutch-calibration trials
//!   ([`session`]). Truth: q/q̇/q̈, loads per contact element, transforms, clock offsets,
//!   events (incl. crutch strike/off).
//!
//! Truth (what was put in, before noise): gait event times per foot, each foot's ground
//! reaction in the lab frame, the plate geometry, the crutch channel transform and clock offset.

pub mod balance;
pub mod loads;
pub mod motion;
pub mod rng;
pub mod session;
pub mod walker;

pub use session::{model_session, SessionSpec, TrialKind, TrialSpec};
pub use walker::*;

/// Errors of the model-driven generator.
#[derive(Debug, Clone, PartialEq)]
pub enum SynthError {
    Model(String),
    Kinematics(String),
    Dynamics(String),
}

impl std::fmt::Display for SynthError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            SynthError::Model(m) => write!(f, "synth model: {m}"),
            SynthError::Kinematics(m) => write!(f, "synth kinematics: {m}"),
            SynthError::Dynamics(m) => write!(f, "synth dynamics: {m}"),
        }
    }
}

impl std::error::Error for SynthError {}
