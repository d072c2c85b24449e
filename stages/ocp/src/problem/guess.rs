//! Trajectories (sampled time series) and initial guesses interpolated onto the mesh.

use std::collections::BTreeMap;

use crate::error::{check_finite, check_len, OcpError, Result};
use crate::problem::Var;

/// Sampled columns over a strictly increasing time grid. Evaluated by linear interpolation,
/// constant beyond the ends.
#[derive(Debug, Clone, PartialEq)]
pub struct Trajectory {
    times: Vec<f64>,
    columns: Vec<Vec<f64>>,
}

impl Trajectory {
    /// `columns[c][i]` is column `c` at `times[i]`.
    pub fn new(times: Vec<f64>, columns: Vec<Vec<f64>>) -> Result<Self> {
        if times.is_empty() {
            return Err(OcpError::Invalid("trajectory has no samples".into()));
        }
        for (i, t) in times.iter().enumerate() {
            check_finite("trajectory time", *t)?;
            if i > 0 && *t <= times[i - 1] {
                return Err(OcpError::Invalid(format!(
                    "trajectory times must increase strictly (sample {i}: {} after {})",
                    t,
                    times[i - 1]
                )));
            }
        }
        for (c, col) in columns.iter().enumerate() {
            check_len(&format!("trajectory column {c}"), times.len(), col.len())?;
            for v in col {
                check_finite("trajectory value", *v)?;
            }
        }
        Ok(Trajectory { times, columns })
    }

    /// A trajectory from a function sampled at `times`.
    pub fn from_fn(times: Vec<f64>, n_cols: usize, f: impl Fn(f64, usize) -> f64) -> Result<Self> {
        let columns = (0..n_cols).map(|c| times.iter().map(|&t| f(t, c)).collect()).collect();
        Self::new(times, columns)
    }

    /// Sample times.
    pub fn times(&self) -> &[f64] {
        &self.times
    }
    /// Number of columns.
    pub fn n_cols(&self) -> usize {
        self.columns.len()
    }
    /// Column `c`.
    pub fn column(&self, c: usize) -> &[f64] {
        &self.columns[c]
    }

    /// Linear interpolation of column `c` at `t` (constant extrapolation).
    pub fn value(&self, c: usize, t: f64) -> f64 {
        let ts = &self.times;
        let col = &self.columns[c];
        let n = ts.len();
        if n == 1 || t <= ts[0] {
            return col[0];
        }
        if t >= ts[n - 1] {
            return col[n - 1];
        }
        // first index with ts[i] > t
        let i = ts.partition_point(|&s| s <= t);
        let (t0, t1) = (ts[i - 1], ts[i]);
        let w = (t - t0) / (t1 - t0);
        col[i - 1] + w * (col[i] - col[i - 1])
    }
}

/// An initial guess: trajectories of some variables over time (absolute time, interpolated
/// linearly onto every collocation point), parameter values and the final time. Variables left
/// out get `0` clamped into their bounds.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Guess {
    pub(crate) times: Vec<f64>,
    pub(crate) series: BTreeMap<Var, Trajectory>,
    pub(crate) params: BTreeMap<usize, f64>,
    pub(crate) final_time: Option<f64>,
}

impl Guess {
    /// An empty guess.
    pub fn new() -> Self {
        Self::default()
    }

    /// Set the trajectory of a state or control (`times` strictly increasing).
    pub fn with_series(mut self, var: Var, times: Vec<f64>, values: Vec<f64>) -> Result<Self> {
        if let Var::Param(i) = var {
            return Err(OcpError::Invalid(format!(
                "parameter {i} given as a time series; use with_param"
            )));
        }
        let tr = Trajectory::new(times.clone(), vec![values])?;
        if self.times.is_empty() {
            self.times = times;
        }
        self.series.insert(var, tr);
        Ok(self)
    }

    /// Set the trajectories of several variables from the columns of one trajectory.
    pub fn with_trajectory(mut self, vars: &[Var], traj: &Trajectory) -> Result<Self> {
        check_len("guess trajectory columns", vars.len(), traj.n_cols())?;
        for (c, v) in vars.iter().enumerate() {
            self = self.with_series(*v, traj.times().to_vec(), traj.column(c).to_vec())?;
        }
        Ok(self)
    }

    /// Set a parameter value.
    pub fn with_param(mut self, index: usize, value: f64) -> Result<Self> {
        check_finite("parameter guess", value)?;
        self.params.insert(index, value);
        Ok(self)
    }

    /// Set the final-time guess (used when the final time is free).
    pub fn with_final_time(mut self, tf: f64) -> Result<Self> {
        check_finite("final-time guess", tf)?;
        self.final_time = Some(tf);
        Ok(self)
    }

    pub(crate) fn value(&self, var: Var, t: f64) -> Option<f64> {
        match var {
            Var::Param(i) => self.params.get(&i).copied(),
            _ => self.series.get(&var).map(|tr| tr.value(0, t)),
        }
    }
}
