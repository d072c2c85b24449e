//! # gaitlab-body — musculoskeletal (rigid multibody) model engine
//!
//! * [`Model`] — immutable description (bodies, joints, coordinates, couplers, markers,
//!   contact slots); [`Workspace`] — preallocated scratch (model/data split).
//! * OpenSim `.osim` import/export (OpenSim/Simbody joint semantics) and loading a model
//!   from a spec are in `gaitlab-opensim`, which builds this crate's [`ModelDef`].
//! * Algorithms generic over [`Scalar`] (`f64`, `Dual64`, `DualSVec64<N>`,
//!   `HyperDualSVec64<M, N>`, and the fast branch-free [`FDual<N>`] / [`FHyperDual<M, N>`]):
//!   forward kinematics, marker Jacobians, inverse dynamics (RNEA), mass matrix, momenta,
//!   energy. The trait and the dual types live in `gaitlab-dual` (shared with `gaitlab-ocp`)
//!   and are re-exported here, also as the modules [`scalar`] and [`fastdual`].

pub mod api;
pub mod builtin;
pub mod coords;
pub mod derivatives;
pub mod error;
pub mod function;
pub mod jacobian;
pub mod kinematics;
pub mod model;
pub mod momentum;
pub mod rnea;
pub mod spatial;
pub mod variant;
pub mod workspace;

pub use api::{model_markers_for_motion, MarkerRows};
pub use derivatives::{IdJacobian, IdWrt};
pub use error::{BodyError, Result};
pub use function::{Function, SimmSpline};
pub use gaitlab_dual::{fastdual, scalar};
pub use gaitlab_dual::{FDual, FHyperDual};
pub use jacobian::{marker_jacobian, point_jacobian};
pub use kinematics::{forward_kinematics, forward_kinematics_acc, forward_kinematics_vel, marker_positions};
pub use model::*;
pub use rnea::{coordinate_forces, inverse_dynamics, mass_matrix, ExternalLoad};
pub use scalar::Scalar;
pub use variant::{CrutchAttach, CrutchSpec, OrthosisSegment, OrthosisSpec, VariantSpec};
pub use workspace::Workspace;
