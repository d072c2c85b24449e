//! Stance masks: 0/1 per mesh node multiplying selected controls (ground reactions are zero in
//! swing). Implemented as variable bounds fixed to 0 where the mask is 0, so the solver removes
//! those variables altogether (no extra constraints, no products).

use crate::error::{check_finite, check_index, OcpError, Result};
use crate::problem::Dims;

/// A 0/1 mask over the mesh nodes applied to some controls.
#[derive(Debug, Clone, PartialEq)]
pub struct StanceMask {
    pub(crate) controls: Vec<usize>,
    pub(crate) source: MaskSource,
}

#[derive(Debug, Clone, PartialEq)]
pub(crate) enum MaskSource {
    /// One value per mesh node (length = number of nodes at transcription).
    Nodes(Vec<bool>),
    /// Stance intervals `[start, end]` in absolute time; a point is in stance if its time lies in
    /// one of them.
    Intervals(Vec<(f64, f64)>),
}

impl StanceMask {
    /// Mask given per mesh node: values must be 0 or 1 (`mask.len()` must equal the number of
    /// mesh nodes, checked at transcription). A Hermite–Simpson midpoint is in swing only if
    /// both neighbouring nodes are.
    pub fn per_node(controls: Vec<usize>, mask: &[f64]) -> Result<Self> {
        let mut m = Vec::with_capacity(mask.len());
        for &v in mask {
            if v == 0.0 {
                m.push(false)
            } else if v == 1.0 {
                m.push(true)
            } else {
                return Err(OcpError::InvalidValue {
                    what: "stance mask (must be 0 or 1)".into(),
                    value: v,
                });
            }
        }
        Ok(StanceMask {
            controls,
            source: MaskSource::Nodes(m),
        })
    }

    /// Mask from stance intervals in absolute time (inclusive ends).
    pub fn from_intervals(controls: Vec<usize>, intervals: Vec<(f64, f64)>) -> Result<Self> {
        for &(a, b) in &intervals {
            check_finite("stance interval", a)?;
            check_finite("stance interval", b)?;
            if a > b {
                return Err(OcpError::InvalidBounds {
                    what: "stance interval".into(),
                    lower: a,
                    upper: b,
                });
            }
        }
        Ok(StanceMask {
            controls,
            source: MaskSource::Intervals(intervals),
        })
    }

    pub(crate) fn validate(&self, dims: &Dims) -> Result<()> {
        for &c in &self.controls {
            check_index("stance-mask control", c, dims.nu)?;
        }
        Ok(())
    }

    /// Stance flag at each collocation point. `node_of[i]` is the mesh node of point `i`
    /// (`None` for midpoints), `times[i]` its time.
    pub(crate) fn at_points(&self, node_of: &[Option<usize>], times: &[f64], n_nodes: usize) -> Result<Vec<bool>> {
        match &self.source {
            MaskSource::Nodes(m) => {
                crate::error::check_len("stance mask (one value per mesh node)", n_nodes, m.len())?;
                let mut out = Vec::with_capacity(node_of.len());
                for (i, nd) in node_of.iter().enumerate() {
                    out.push(match nd {
                        Some(k) => m[*k],
                        None => {
                            // midpoint between the previous and next node
                            let a = node_of[i - 1].unwrap_or(0);
                            m[a] || m[(a + 1).min(n_nodes - 1)]
                        }
                    });
                }
                Ok(out)
            }
            MaskSource::Intervals(iv) => Ok(times
                .iter()
                .map(|&t| iv.iter().any(|&(a, b)| t >= a && t <= b))
                .collect()),
        }
    }
}
