//! Thin adapters: each registers one science function as an engine stage (plan + run) and
//! converts between artifacts and the science crates' plain types.

pub mod c3d_cmd;
pub mod crutch;
pub mod demo;
pub mod events;
pub mod id;
pub mod ik;
pub mod ingest;
pub mod init_cmd;
pub mod model_cmd;
pub mod opensim_cmd;
pub mod parameters;
pub mod report;
pub mod scale;
pub mod spec;
pub mod sync;
pub mod track;
pub mod weld;

use crate::engine::NodeId;

/// Config section of the session as JSON (for hashing and for the stage to read back).
pub fn section<T: serde::Serialize>(v: &T) -> serde_json::Value {
    serde_json::to_value(v).expect("config serialises")
}

/// The code fingerprint of the stage defined in the calling adapter module (its module, the
/// adapter modules it uses, the crates they call): see `crate::fingerprint`.
macro_rules! code {
    () => {
        crate::fingerprint::of(module_path!())
    };
}
pub(crate) use code;

pub fn node(stage: &str, unit: &str) -> NodeId {
    NodeId::new(stage, unit)
}

// Stages added as folders (`adapters/<name>/mod.rs`) are declared here by build.rs, so adding
// one touches its folder and its `register` line in `registry.rs`.
include!(concat!(env!("OUT_DIR"), "/adapter_folders.rs"));
