//! Meshes in normalised time `τ ∈ [0, 1]` (`t = t0 + τ (tf − t0)`).

use crate::error::{check_finite, OcpError, Result};

/// Mesh nodes in normalised time: strictly increasing, first 0, last 1, at least one interval.
#[derive(Debug, Clone, PartialEq)]
pub struct Mesh {
    nodes: Vec<f64>,
}

impl Mesh {
    /// `n_intervals` equal intervals.
    pub fn uniform(n_intervals: usize) -> Result<Self> {
        if n_intervals == 0 {
            return Err(OcpError::Invalid("mesh needs at least one interval".into()));
        }
        Ok(Mesh {
            nodes: (0..=n_intervals).map(|k| k as f64 / n_intervals as f64).collect(),
        })
    }
    /// Uniform mesh whose interval length is at most `h` over `duration`.
    pub fn with_interval(duration: f64, h: f64) -> Result<Self> {
        check_finite("mesh duration", duration)?;
        check_finite("mesh interval", h)?;
        if !(duration > 0.0 && h > 0.0) {
            return Err(OcpError::Invalid(format!(
                "mesh duration {duration} and interval {h} must be positive"
            )));
        }
        let n = ((duration / h) * (1.0 - 1e-12)).ceil().max(1.0) as usize;
        Self::uniform(n)
    }
    /// Explicit normalised nodes.
    pub fn from_nodes(nodes: Vec<f64>) -> Result<Self> {
        if nodes.len() < 2 || nodes[0] != 0.0 || nodes[nodes.len() - 1] != 1.0 {
            return Err(OcpError::Invalid(
                "mesh nodes must start at 0, end at 1 and have at least 2 entries".into(),
            ));
        }
        for w in nodes.windows(2) {
            if !(w[1] > w[0]) {
                return Err(OcpError::Invalid("mesh nodes must increase strictly".into()));
            }
        }
        Ok(Mesh { nodes })
    }
    /// Normalised nodes.
    pub fn nodes(&self) -> &[f64] {
        &self.nodes
    }
    /// Number of intervals.
    pub fn n_intervals(&self) -> usize {
        self.nodes.len() - 1
    }
}
