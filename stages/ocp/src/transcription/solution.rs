//! Solutions as trajectories.

use std::ops::Range;

use crate::error::Result;
use crate::nlp::NlpStatus;
use crate::problem::{Guess, Var};

/// Solution of a transcribed phase, with trajectories over all collocation points.
#[derive(Debug, Clone, PartialEq)]
pub struct OcpSolution {
    /// Solver status (with the solver's reason on failure).
    pub status: NlpStatus,
    /// Iterations.
    pub iterations: usize,
    /// Objective (sum of weighted, scaled goals).
    pub objective: f64,
    /// Wall time of the NLP solve.
    pub solve_time_s: f64,
    /// Time of each collocation point.
    pub time: Vec<f64>,
    /// Whether each point is a mesh node (else a Hermite–Simpson midpoint).
    pub is_node: Vec<bool>,
    /// `states[i][k]`: state `i` at point `k`.
    pub states: Vec<Vec<f64>>,
    /// `controls[i][k]`.
    pub controls: Vec<Vec<f64>>,
    /// Static parameters.
    pub params: Vec<f64>,
    /// Final time.
    pub final_time: f64,
    /// Names.
    pub state_names: Vec<String>,
    /// Names.
    pub control_names: Vec<String>,
    /// Names.
    pub param_names: Vec<String>,
    /// Constraint multipliers of the NLP rows (in the NLP's scaling), if available.
    pub multipliers: Option<Vec<f64>>,
    /// Which NLP rows belong to which constraint group.
    pub constraint_rows: Vec<(String, Range<usize>)>,
}

impl OcpSolution {
    /// A state or control trajectory by name.
    pub fn series(&self, name: &str) -> Option<&[f64]> {
        if let Some(i) = self.state_names.iter().position(|n| n == name) {
            return Some(&self.states[i]);
        }
        self.control_names
            .iter()
            .position(|n| n == name)
            .map(|i| self.controls[i].as_slice())
    }
    /// Values of a variable at the mesh nodes only.
    pub fn at_nodes(&self, var: Var) -> Vec<f64> {
        let col: &[f64] = match var {
            Var::State(i) => &self.states[i],
            Var::Control(i) => &self.controls[i],
            Var::Param(i) => return vec![self.params[i]; self.is_node.iter().filter(|b| **b).count()],
        };
        col.iter()
            .zip(&self.is_node)
            .filter(|(_, b)| **b)
            .map(|(v, _)| *v)
            .collect()
    }
    /// Mesh-node times.
    pub fn node_times(&self) -> Vec<f64> {
        self.time
            .iter()
            .zip(&self.is_node)
            .filter(|(_, b)| **b)
            .map(|(v, _)| *v)
            .collect()
    }
    /// Multipliers of a named constraint group (`"defects"`, `"path:<name>"`, `"endpoint:<name>"`).
    pub fn multipliers_of(&self, group: &str) -> Option<&[f64]> {
        let (_, r) = self.constraint_rows.iter().find(|(n, _)| n == group)?;
        self.multipliers.as_ref().map(|m| &m[r.clone()])
    }
    /// This solution as an initial guess (continuation, mesh changes).
    pub fn to_guess(&self) -> Result<Guess> {
        let mut g = Guess::new();
        for (i, s) in self.states.iter().enumerate() {
            g = g.with_series(Var::State(i), self.time.clone(), s.clone())?;
        }
        for (i, s) in self.controls.iter().enumerate() {
            g = g.with_series(Var::Control(i), self.time.clone(), s.clone())?;
        }
        for (i, p) in self.params.iter().enumerate() {
            g = g.with_param(i, *p)?;
        }
        g.with_final_time(self.final_time)
    }
}
