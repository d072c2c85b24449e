//! OpenSim `.osim` reading and writing.

pub mod read;
pub mod write;

pub use read::{parse_osim, read_osim};
pub use write::{to_osim_string, write_osim};
