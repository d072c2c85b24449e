//! Tracking goal: `Σ_i w_i m_i(t) (v_i(t) − r_i(t))²`, least squares of variables `v_i`
//! (states, controls or parameters) to reference trajectories `r_i(t)`, with constant weights
//! `w_i` and optional time-varying weights/masks `m_i(t)` (e.g. 0 where no experimental data
//! exist). References and masks are interpolated linearly at each collocation point's time.

use crate::error::{check_len, OcpError, Result};
use crate::problem::{Dims, PointFunction, PointInfo, Trajectory, Var};
use crate::scalar::Scalar;

/// Least-squares tracking of variables to references.
#[derive(Debug, Clone)]
pub struct Tracking {
    vars: Vec<Var>,
    reference: Trajectory,
    weights: Vec<f64>,
    time_weights: Option<Trajectory>,
}

impl Tracking {
    /// Track `vars[i]` to column `i` of `reference`.
    pub fn new(vars: Vec<Var>, reference: Trajectory) -> Result<Self> {
        check_len("tracking reference columns", vars.len(), reference.n_cols())?;
        let n = vars.len();
        Ok(Tracking {
            vars,
            reference,
            weights: vec![1.0; n],
            time_weights: None,
        })
    }
    /// Constant weight per tracked variable.
    pub fn with_weights(mut self, w: Vec<f64>) -> Result<Self> {
        check_len("tracking weights", self.vars.len(), w.len())?;
        if let Some(bad) = w.iter().find(|v| !v.is_finite() || **v < 0.0) {
            return Err(OcpError::InvalidValue {
                what: "tracking weight".into(),
                value: *bad,
            });
        }
        self.weights = w;
        Ok(self)
    }
    /// Time-varying weights/masks per tracked variable (one column per variable, values ≥ 0,
    /// interpolated linearly; sample a 0/1 mask at the mesh-node times to mask nodes).
    pub fn with_time_weights(mut self, m: Trajectory) -> Result<Self> {
        check_len("tracking time-weight columns", self.vars.len(), m.n_cols())?;
        for c in 0..m.n_cols() {
            if let Some(bad) = m.column(c).iter().find(|v| **v < 0.0) {
                return Err(OcpError::InvalidValue {
                    what: "tracking time weight".into(),
                    value: *bad,
                });
            }
        }
        self.time_weights = Some(m);
        Ok(self)
    }
}

impl PointFunction for Tracking {
    fn n_out(&self) -> usize {
        1
    }
    fn eval<D: Scalar>(&self, pt: &PointInfo, x: &[D], u: &[D], p: &[D], out: &mut [D]) {
        let mut acc = D::from(0.0);
        for (i, v) in self.vars.iter().enumerate() {
            // While probing for sparsity every term counts (weights may vanish at some nodes).
            let w = if pt.probe {
                1.0
            } else {
                let mut w = self.weights[i];
                if let Some(m) = &self.time_weights {
                    w *= m.value(i, pt.time);
                }
                w
            };
            if w == 0.0 {
                continue;
            }
            let e = v.get(x, u, p) - self.reference.value(i, pt.time);
            acc += e * e * w;
        }
        out[0] = acc;
    }
    fn validate(&self, dims: &Dims) -> Result<()> {
        self.vars.iter().try_for_each(|v| v.validate(dims))
    }
}
