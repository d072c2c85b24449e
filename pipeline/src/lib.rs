//! gaitlab's pipeline: the generic engine (`engine`), the session configuration (`session`),
//! the adapters that register the science crates' stages (`adapters`, `registry`) and the CLI.

pub mod adapters;
pub mod cli;
pub mod engine;
pub mod fingerprint;
pub mod registry;
pub mod session;
