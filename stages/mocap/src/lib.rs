//! Motion-capture data: readers and writers (C3D, crutch load-cell CSV; OpenSim TRC/MOT/STO are
//! in gaitlab-opensim, on this crate's types), marker-set profiles (landmark ↔ label,
//! `data/markersets`), force-plate wrenches, signal processing (Butterworth, resampling, gaps)
//! and gait events.
//! Knows nothing of caching; every function works on plain data.

pub mod c3d;
pub mod events;
pub mod forceplate;
pub mod loadcell;
pub mod markerset;
pub mod signal;
pub mod sync;
pub mod text;
pub mod types;

pub use types::*;
