//! Implicit-dynamics helpers (METHODS §4.3/§4.9), body-agnostic: kinematic derivative chains as
//! (linear) dynamics, with the equations of motion left to a residual path constraint
//! ([`crate::constraints::ResidualConstraint`]).
//!
//! * **Case 1** ([`ImplicitCase::AccelerationControls`]): states `[q, q̇]`, controls `[q̈]`,
//!   `d/dt q = q̇`, `d/dt q̇ = q̈`.
//! * **Case 2** ([`ImplicitCase::JerkControls`]): states `[q, q̇, q̈]`, controls `[jerk]`,
//!   plus `d/dt q̈ = jerk`.
//!
//! Further pure integrators (`d/dt τ = τ̇`) are added with [`ChainDynamics::integrator`].

use crate::error::{check_index, check_len, OcpError, Result};
use crate::problem::{Bounds, Dims, Phase, PointFunction, PointInfo, Var};
use crate::scalar::Scalar;

/// Which variable carries the highest derivative.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ImplicitCase {
    /// Accelerations are controls.
    AccelerationControls,
    /// Jerks are controls, accelerations states.
    JerkControls,
}

/// Where the kinematic variables of a chain live in the phase.
#[derive(Debug, Clone, PartialEq)]
pub struct KinematicLayout {
    /// Which case.
    pub case: ImplicitCase,
    /// State index of each `q_i`.
    pub q: Vec<usize>,
    /// State index of each `q̇_i`.
    pub qd: Vec<usize>,
    /// `q̈_i`: controls (case 1) or states (case 2).
    pub qdd: Vec<Var>,
    /// Control index of each jerk (case 2 only).
    pub jerk: Vec<usize>,
}

/// Bounds for the variables added by [`KinematicLayout::add_to`] (one entry per coordinate;
/// `jerk` is ignored in case 1).
#[derive(Debug, Clone, PartialEq)]
pub struct ChainBounds {
    /// Bounds of `q`.
    pub q: Vec<Bounds>,
    /// Bounds of `q̇`.
    pub qd: Vec<Bounds>,
    /// Bounds of `q̈`.
    pub qdd: Vec<Bounds>,
    /// Bounds of the jerks.
    pub jerk: Vec<Bounds>,
}

impl ChainBounds {
    /// All free.
    pub fn free(nq: usize) -> Self {
        ChainBounds {
            q: vec![Bounds::free(); nq],
            qd: vec![Bounds::free(); nq],
            qdd: vec![Bounds::free(); nq],
            jerk: vec![Bounds::free(); nq],
        }
    }
}

impl KinematicLayout {
    /// Add the variables of a chain over the coordinates `names` to `phase` (states named
    /// `q/<name>`, `qd/<name>`, `qdd/<name>`, controls `qdd/<name>` or `jerk/<name>`).
    /// Case-1 acceleration controls are left free at Hermite–Simpson midpoints
    /// ([`Phase::set_midpoint_free`]): the residual enforced there determines them.
    pub fn add_to(phase: &mut Phase, names: &[&str], case: ImplicitCase, bounds: &ChainBounds) -> Result<Self> {
        let nq = names.len();
        check_len("chain q bounds", nq, bounds.q.len())?;
        check_len("chain qd bounds", nq, bounds.qd.len())?;
        check_len("chain qdd bounds", nq, bounds.qdd.len())?;
        if case == ImplicitCase::JerkControls {
            check_len("chain jerk bounds", nq, bounds.jerk.len())?;
        }
        let mut l = KinematicLayout {
            case,
            q: vec![],
            qd: vec![],
            qdd: vec![],
            jerk: vec![],
        };
        for (i, n) in names.iter().enumerate() {
            l.q.push(phase.add_state(&format!("q/{n}"), bounds.q[i])?);
        }
        for (i, n) in names.iter().enumerate() {
            l.qd.push(phase.add_state(&format!("qd/{n}"), bounds.qd[i])?);
        }
        match case {
            ImplicitCase::AccelerationControls => {
                for (i, n) in names.iter().enumerate() {
                    let c = phase.add_control(&format!("qdd/{n}"), bounds.qdd[i])?;
                    // q̈ at a Hermite–Simpson midpoint is pinned by the residual there.
                    phase.set_midpoint_free(c)?;
                    l.qdd.push(Var::Control(c));
                }
            }
            ImplicitCase::JerkControls => {
                for (i, n) in names.iter().enumerate() {
                    l.qdd
                        .push(Var::State(phase.add_state(&format!("qdd/{n}"), bounds.qdd[i])?));
                }
                for (i, n) in names.iter().enumerate() {
                    l.jerk.push(phase.add_control(&format!("jerk/{n}"), bounds.jerk[i])?);
                }
            }
        }
        Ok(l)
    }

    /// Number of coordinates.
    pub fn nq(&self) -> usize {
        self.q.len()
    }

    /// The chain's dynamics (extend it with [`ChainDynamics::integrator`] for other states,
    /// then give it to [`Phase::set_dynamics`]).
    pub fn dynamics(&self) -> ChainDynamics {
        let mut pairs = vec![];
        for i in 0..self.nq() {
            pairs.push((self.q[i], Var::State(self.qd[i])));
            pairs.push((self.qd[i], self.qdd[i]));
            if let (Var::State(a), ImplicitCase::JerkControls) = (self.qdd[i], self.case) {
                pairs.push((a, Var::Control(self.jerk[i])));
            }
        }
        ChainDynamics { pairs }
    }

    pub(crate) fn validate(&self, dims: &Dims) -> Result<()> {
        let nq = self.nq();
        check_len("layout qd", nq, self.qd.len())?;
        check_len("layout qdd", nq, self.qdd.len())?;
        for i in 0..nq {
            check_index("layout q state", self.q[i], dims.nx)?;
            check_index("layout qd state", self.qd[i], dims.nx)?;
            self.qdd[i].validate(dims)?;
        }
        for &j in &self.jerk {
            check_index("layout jerk control", j, dims.nu)?;
        }
        Ok(())
    }
}

/// Pure-integrator dynamics: `d/dt x_s = v` for a list of pairs `(s, v)`; every state must
/// appear exactly once.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ChainDynamics {
    pairs: Vec<(usize, Var)>,
}

impl ChainDynamics {
    /// Empty.
    pub fn new() -> Self {
        Self::default()
    }
    /// Add `d/dt x_state = derivative`.
    pub fn integrator(mut self, state: usize, derivative: Var) -> Self {
        self.pairs.push((state, derivative));
        self
    }
}

impl PointFunction for ChainDynamics {
    fn n_out(&self) -> usize {
        self.pairs.len()
    }
    fn eval<D: Scalar>(&self, _pt: &PointInfo, x: &[D], u: &[D], p: &[D], out: &mut [D]) {
        for (s, v) in &self.pairs {
            out[*s] = v.get(x, u, p);
        }
    }
    fn validate(&self, dims: &Dims) -> Result<()> {
        check_len("chain dynamics (one integrator per state)", dims.nx, self.pairs.len())?;
        let mut seen = vec![false; dims.nx];
        for (s, v) in &self.pairs {
            check_index("chain-dynamics state", *s, dims.nx)?;
            if seen[*s] {
                return Err(OcpError::Invalid(format!("state {s} has two integrators")));
            }
            seen[*s] = true;
            v.validate(dims)?;
        }
        Ok(())
    }
}
