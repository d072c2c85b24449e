//! The generic engine: stages, a content-addressed artifact cache, a scheduler and progress.
//! Nothing here knows about biomechanics; the engine is generic over the session context `C`
//! that stage definitions read their plans from.

pub mod hash;
pub mod lock;
pub mod parquet_io;
pub mod progress;
pub mod run;
pub mod stage;
pub mod store;

pub use run::{Engine, NodeState, NodeStatus, RunOptions, RunSummary};
pub use stage::{Artifact, Inputs, NodeId, NodePlan, Outputs, Settings, StageDef, StageError, Validate};
