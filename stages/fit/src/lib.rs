//! # gaitlab-fit — scaling, marker placement, IK and ID with OpenSim semantics
//!
//! Pure functions on top of `gaitlab-body` (model, kinematics, Jacobians, RNEA) and
//! `gaitlab-opensim` (OpenSim files: models, setup XML, TRC/MOT/STO):
//!
//! * [`scale`] — OpenSim Scale Tool: measurement sets, manual scales, mass distribution,
//!   optional left/right symmetry, marker placement on the static pose.
//! * [`ik`] — per-frame weighted least squares on markers (+ coordinate tasks), bounded,
//!   warm-started; [`IkSolver`] is `Sync`.
//! * [`id`] — OpenSim ID tool: coordinate filtering and GCV-spline differentiation, external
//!   loads, generalised forces in multibody-tree order with the pelvis residuals first.
//! * [`setup`] — drop-in runners for OpenSim setup XML files ([`run_scale_setup`],
//!   [`run_ik_setup`], [`run_id_setup`]; the files are read by `gaitlab_opensim::setup`).
//! * [`gcv`], [`filter`] — the OpenSim signal pieces these need (GCVSPL natural splines,
//!   `Storage::pad`/`lowpassIIR`/`resample`).

pub mod error;
pub mod filter;
pub mod gcv;
pub mod id;
pub mod ik;
pub mod io;
pub mod lbfgs;
pub mod lbfgsb;
pub mod modelinfo;

pub use error::{FitError, Result};
pub use id::{inverse_dynamics_trial, ExternalLoadsData, IdOptions, IdResult};
pub use ik::{
    inverse_kinematics, CoordinateTarget, CoordinateTask, IkMethod, IkOptions, IkResult, IkSolver, MarkerFrames,
    MarkerTask,
};
mod refblas;
pub mod register;
pub mod scale;
pub mod setup;

pub use setup::{
    run_id_setup, run_ik_setup, run_scale_setup, run_scale_setup_with, IdSummary, IkSummary, ScaleSummary,
};
