//! Thin adapters: each registers one science function as an engine stage (plan + run) and
//! converts between artifacts and the science crates' plain types.

pub mod c3d_cmd;
pub mod crutch;
pub mod demo;
pub mod events;
pub mod id;
pub mod ik;
pub mod ingest;
pub mod model_cmd;
pub mod opensim_cmd;
pub mod parameters;
pub mod report;
pub mod scale;
pub mod sync;
pub mod track;
pub mod weld;

use crate::engine::{NodeId, StageError};
use crate::session::{Session, Trial};

/// Config section of the session as JSON (for hashing and for the stage to read back).
pub fn section<T: serde::Serialize>(v: &T) -> serde_json::Value {
    serde_json::to_value(v).expect("config serialises")
}

pub fn trial_of<'a>(s: &'a Session, unit: &str) -> Result<&'a Trial, StageError> {
    s.trial(unit)
        .ok_or_else(|| StageError::Internal(format!("no trial {unit}")))
}

pub fn node(stage: &str, unit: &str) -> NodeId {
    NodeId::new(stage, unit)
}
