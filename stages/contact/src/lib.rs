//! Ground-contact models (METHODS §3), generic over [`gaitlab_dual::Scalar`] like the body
//! engine, so dual numbers give exact derivatives. Nothing here knows about the OCP or caching.
//!
//! - [`smooth_sphere`]: OpenSim's `SmoothSphereHalfSpaceForce` (the contact Moco and PredSim use),
//!   OpenSim's formula exactly.
//! - [`friction`], [`spring_damper`], [`hunt_crossley`], [`layout`]: the thesis' foot units
//!   (Eqs. 3.1–3.5), crutch-tip sphere (Eq. 3.6) and the unit layouts under `data/contact/`.

pub mod friction;
pub mod hunt_crossley;
pub mod layout;
pub mod smooth_sphere;
pub mod spring_damper;
