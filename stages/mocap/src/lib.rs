//! Motion-capture data: readers and writers (C3D, OpenSim TRC/MOT/STO, crutch load-cell CSV),
//! marker-set profiles (landmark ↔ label, `data/markersets`), force-plate wrenches, signal
//! processing (Butterworth, resampling, gaps) and gait events.
//! Knows nothing of caching; every function works on plain data.

pub mod c3d;
pub mod events;
pub mod forceplate;
pub mod grf;
pub mod loadcell;
pub mod markerset;
pub mod opensim_io;
pub mod signal;
pub mod sync;
pub mod types;

pub use types::*;
