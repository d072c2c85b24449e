//! Bounding boxes of the foot bodies: a layout's unit must lie inside the box of its body.
//!
//! [`FootGeometry::builtin`] is derived from gaitlab's built-in model
//! (`stages/body/src/builtin.rs`), right foot, body frames, unscaled (x anterior, y up,
//! z lateral):
//!
//! * calcaneus (`calcn_*`): the heel (HEE marker) is at x = −0.01 and the MTP joint centre at
//!   x = 0.18; the heel sphere (centre (0.02, 0, 0), radius 0.02) puts the sole at y = −0.02;
//!   the fifth metatarsal head (MT5 marker) is at z = +0.04. Box: x −0.02…0.19, y −0.03…0,
//!   z −0.06…0.06 (1 cm beyond heel and MTP, 1 cm below the sole, up to the body origin; a
//!   12 cm wide band, wider than the ~9 cm forefoot).
//! * toes (`toes_*`, origin at the MTP joint): the toe tip is at heel + foot length (0.252 m,
//!   de Leva scaled) = x ≈ 0.062 (TOE marker at 0.06); the toe sphere (centre (0.04, −0.008, 0),
//!   radius 0.012) puts the sole at y = −0.02. Box: x −0.01…0.07, y −0.03…0, z −0.06…0.06.
//!
//! Other models pass their own [`FootGeometry`].

use crate::spring_damper::Segment;
use nalgebra::Vector3;

/// Axis-aligned box in a body frame (m).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FootBox {
    pub min_m: [f64; 3],
    pub max_m: [f64; 3],
}

impl FootBox {
    /// Whether `p` lies inside (boundary included).
    pub fn contains(&self, p: &Vector3<f64>) -> bool {
        (0..3).all(|k| self.min_m[k] <= p[k] && p[k] <= self.max_m[k])
    }
}

/// Bounding boxes of the hindfoot and forefoot bodies (right foot, unscaled).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FootGeometry {
    pub hindfoot: FootBox,
    pub forefoot: FootBox,
}

impl FootGeometry {
    /// The built-in model's feet (see the module doc).
    pub fn builtin() -> Self {
        FootGeometry {
            hindfoot: FootBox {
                min_m: [-0.02, -0.03, -0.06],
                max_m: [0.19, 0.0, 0.06],
            },
            forefoot: FootBox {
                min_m: [-0.01, -0.03, -0.06],
                max_m: [0.07, 0.0, 0.06],
            },
        }
    }

    /// The box of `segment`'s body.
    pub fn of(&self, segment: Segment) -> &FootBox {
        match segment {
            Segment::Hindfoot => &self.hindfoot,
            Segment::Forefoot => &self.forefoot,
        }
    }
}
