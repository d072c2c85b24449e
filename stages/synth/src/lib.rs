//! Synthetic capture sessions with known ground truth.
//!
//! This first generator is kinematic: a parametric walker (lab frame z up, walking along +x)
//! whose feet alternate between stance (fixed on the floor) and swing (smooth forward travel and
//! lift), a pelvis moving at constant speed, a double-hump vertical ground reaction under each
//! stance foot with a braking/propulsion AP component and a heel-to-toe centre of pressure, two
//! force plates placed under one left and one right stance, and an instrumented-crutch logger
//! at 80 Hz on its own clock. The model-driven, dynamically consistent generator replaces the
//! kinematics later; the file formats and the truth layout stay.
//!
//! Truth (what was put in, before noise): gait event times per foot, each foot's ground
//! reaction in the lab frame, the plate geometry, the crutch channel transform and clock offset.

pub mod rng;
pub mod walker;

pub use walker::*;
