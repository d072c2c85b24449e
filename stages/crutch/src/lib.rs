//! Instrumented crutches, the science part: load-cell calibration against a force plate,
//! crutch tip forces in walking trials, subtraction of crutch loads from shared force plates,
//! and the mean crutch attachment (weld) pose. Pure functions on plain data; no caching.
//!
//! # Conventions
//! * Lab frame, metres, newtons, seconds; z-up labs are the tested case, but plate geometry
//!   comes from `ForcePlate` corners, so any plate normal works.
//! * **Force sign.** Every force here is the load *on the subject side*: `PlateData` holds the
//!   ground reaction on whatever stands on the plate (upward, +z, when loaded), and the
//!   *crutch tip force* is the ground reaction on the crutch tip (pointing up the crutch when the
//!   crutch is leaned on). With the same sign, a plate carrying a foot and a crutch tip measures
//!   `F_plate = F_foot + F_crutch`; moments are about the plate surface centre in the lab frame,
//!   as `PlateData` stores them.
//! * **Crutch frame** (from the crutch markers `markers[0..3]`, see [`CrutchDef`]): origin at
//!   `markers[0]`; `z` the unit vector from `markers[0]` to `markers[1]` (along the shaft, choose
//!   `markers[1]` above `markers[0]` so that `z` points from the tip towards the handle);
//!   `x` the part of `markers[2] − markers[0]` orthogonal to `z`; `y = z × x`. Further markers
//!   only add redundancy: the pose of every frame is the least-squares (Kabsch) fit of the
//!   marker template (the markers' mean crutch-frame coordinates in the calibration trial).
//! * **Clock offset.** `t_marker = t_logger + clock_offset_s` (as
//!   `gaitlab_mocap::loadcell::LoadCellData::resample_onto`).

pub mod calib;
pub mod clock;
pub mod forces;
pub mod geom;
pub mod weld;

pub use calib::*;
pub use clock::*;
pub use forces::*;
pub use geom::{crutch_transforms, frame_from_three, rigid_fit, CrutchDef, Tip};
pub use weld::*;

/// Errors of this crate; every message names the crutch or input it is about.
#[derive(Clone, Debug, PartialEq)]
pub enum CrutchError {
    /// Missing marker / channel / plate, or inconsistent input lengths and rates.
    Input(String),
    /// The calibration loads or poses do not determine the map (names the axis or channel).
    Unexcited(String),
    /// The clock offset could not be estimated.
    Clock(String),
    /// Anything else (too few usable samples, degenerate poses).
    Fit(String),
}

impl std::fmt::Display for CrutchError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            CrutchError::Input(m) | CrutchError::Unexcited(m) | CrutchError::Clock(m) | CrutchError::Fit(m) => {
                f.write_str(m)
            }
        }
    }
}

impl std::error::Error for CrutchError {}
