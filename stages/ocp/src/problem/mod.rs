//! Problem layer: a single phase (METHODS §4.1) with states, controls, static parameters,
//! bounds (path, initial, final), dynamics, goals, path and endpoint constraints, stance masks,
//! scaling and an initial guess. It knows nothing about bodies or about the transcription.

pub mod bounds;
pub mod functions;
pub mod guess;
pub mod implicit;
pub mod scaling;
pub mod stance;

use std::sync::Arc;

pub use bounds::{Bounds, Var};
pub use functions::{Dims, EndpointFunction, Endpoints, PointFunction, PointInfo};
pub use guess::{Guess, Trajectory};
pub use implicit::{ChainBounds, ChainDynamics, ImplicitCase, KinematicLayout};
pub use scaling::ScalingMode;
pub use stance::StanceMask;

use crate::constraints::{EndpointConstraint, PathConstraint};
use crate::error::{check_finite, check_index, OcpError, Result};
use crate::goals::Goal;
use functions::ErasedPoint;

/// One state, control or parameter.
#[derive(Debug, Clone, PartialEq)]
pub struct VarInfo {
    /// Name.
    pub name: String,
    /// Bounds over the whole phase.
    pub bounds: Bounds,
    /// Extra bounds at `t0` (intersected with `bounds`).
    pub initial: Bounds,
    /// Extra bounds at `tf` (intersected with `bounds`).
    pub final_: Bounds,
    /// Explicit scale (characteristic magnitude), if any.
    pub scale: Option<f64>,
    /// Guess for parameters.
    pub guess: f64,
    /// Controls only: tie the Hermite–Simpson midpoint value to the mean of its neighbours
    /// (when the transcription interpolates midpoint controls). Default true.
    pub interpolate_midpoint: bool,
}

impl VarInfo {
    fn new(name: &str, bounds: Bounds) -> Self {
        VarInfo {
            name: name.into(),
            bounds,
            initial: Bounds::free(),
            final_: Bounds::free(),
            scale: None,
            guess: bounds.default_guess(),
            interpolate_midpoint: true,
        }
    }
}

/// The final time: fixed, or a decision variable.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum FinalTimeSpec {
    /// Fixed `tf`.
    Fixed(f64),
    /// Free `tf` within bounds, with a guess (and a scale).
    Free {
        /// Bounds of `tf`.
        bounds: Bounds,
        /// Guess.
        guess: f64,
    },
}

/// A single-phase optimal-control problem.
pub struct Phase {
    pub(crate) t0: f64,
    pub(crate) tf: FinalTimeSpec,
    pub(crate) states: Vec<VarInfo>,
    pub(crate) controls: Vec<VarInfo>,
    pub(crate) params: Vec<VarInfo>,
    pub(crate) dynamics: Option<Arc<dyn ErasedPoint>>,
    pub(crate) goals: Vec<Goal>,
    pub(crate) path: Vec<PathConstraint>,
    pub(crate) endpoint: Vec<EndpointConstraint>,
    pub(crate) masks: Vec<StanceMask>,
    pub(crate) guess: Guess,
    pub(crate) scaling: ScalingMode,
}

impl Phase {
    /// A phase over `[t0, tf]` with fixed times.
    pub fn fixed_time(t0: f64, tf: f64) -> Result<Self> {
        check_finite("t0", t0)?;
        check_finite("tf", tf)?;
        if tf <= t0 {
            return Err(OcpError::InvalidBounds {
                what: "phase time (t0 < tf)".into(),
                lower: t0,
                upper: tf,
            });
        }
        Ok(Self::with_time(t0, FinalTimeSpec::Fixed(tf)))
    }

    /// A phase starting at fixed `t0` with a free final time in `tf_bounds` (`> t0`).
    pub fn free_final_time(t0: f64, tf_bounds: Bounds, tf_guess: f64) -> Result<Self> {
        check_finite("t0", t0)?;
        tf_bounds.check("final-time bounds")?;
        check_finite("final-time guess", tf_guess)?;
        if tf_bounds.lower <= t0 || !tf_bounds.upper.is_finite() {
            return Err(OcpError::InvalidBounds {
                what: "final-time bounds (need t0 < lower, finite upper)".into(),
                lower: tf_bounds.lower,
                upper: tf_bounds.upper,
            });
        }
        Ok(Self::with_time(
            t0,
            FinalTimeSpec::Free {
                bounds: tf_bounds,
                guess: tf_bounds.clamp(tf_guess),
            },
        ))
    }

    fn with_time(t0: f64, tf: FinalTimeSpec) -> Self {
        Phase {
            t0,
            tf,
            states: vec![],
            controls: vec![],
            params: vec![],
            dynamics: None,
            goals: vec![],
            path: vec![],
            endpoint: vec![],
            masks: vec![],
            guess: Guess::new(),
            scaling: ScalingMode::default(),
        }
    }

    /// Sizes.
    pub fn dims(&self) -> Dims {
        Dims {
            nx: self.states.len(),
            nu: self.controls.len(),
            np: self.params.len(),
        }
    }
    /// Initial time.
    pub fn t0(&self) -> f64 {
        self.t0
    }
    /// Final-time specification.
    pub fn final_time(&self) -> FinalTimeSpec {
        self.tf
    }
    /// Final time used for the mesh (the guess if free).
    pub fn nominal_final_time(&self) -> f64 {
        match self.tf {
            FinalTimeSpec::Fixed(t) => t,
            FinalTimeSpec::Free { guess, .. } => self.guess.final_time.map(|g| g.max(self.t0 + 1e-12)).unwrap_or(guess),
        }
    }
    /// States.
    pub fn states(&self) -> &[VarInfo] {
        &self.states
    }
    /// Controls.
    pub fn controls(&self) -> &[VarInfo] {
        &self.controls
    }
    /// Parameters.
    pub fn params(&self) -> &[VarInfo] {
        &self.params
    }

    /// Add a state; returns its index.
    pub fn add_state(&mut self, name: &str, bounds: Bounds) -> Result<usize> {
        bounds.check(&format!("state '{name}'"))?;
        self.states.push(VarInfo::new(name, bounds));
        Ok(self.states.len() - 1)
    }
    /// Add a control; returns its index.
    pub fn add_control(&mut self, name: &str, bounds: Bounds) -> Result<usize> {
        bounds.check(&format!("control '{name}'"))?;
        self.controls.push(VarInfo::new(name, bounds));
        Ok(self.controls.len() - 1)
    }
    /// Add a static parameter with a guess (clamped into the bounds); returns its index.
    pub fn add_parameter(&mut self, name: &str, bounds: Bounds, guess: f64) -> Result<usize> {
        bounds.check(&format!("parameter '{name}'"))?;
        check_finite(&format!("guess of parameter '{name}'"), guess)?;
        let mut v = VarInfo::new(name, bounds);
        v.guess = bounds.clamp(guess);
        self.params.push(v);
        Ok(self.params.len() - 1)
    }

    fn info_mut(&mut self, var: Var) -> Result<&mut VarInfo> {
        let (what, list, i) = match var {
            Var::State(i) => ("state", &mut self.states, i),
            Var::Control(i) => ("control", &mut self.controls, i),
            Var::Param(i) => ("parameter", &mut self.params, i),
        };
        check_index(what, i, list.len())?;
        Ok(&mut list[i])
    }

    /// Find a variable by name (states, then controls, then parameters).
    pub fn var(&self, name: &str) -> Option<Var> {
        if let Some(i) = self.states.iter().position(|v| v.name == name) {
            return Some(Var::State(i));
        }
        if let Some(i) = self.controls.iter().position(|v| v.name == name) {
            return Some(Var::Control(i));
        }
        self.params.iter().position(|v| v.name == name).map(Var::Param)
    }

    /// Replace the path bounds of a variable.
    pub fn set_bounds(&mut self, var: Var, b: Bounds) -> Result<()> {
        b.check("variable bounds")?;
        self.info_mut(var)?.bounds = b;
        Ok(())
    }
    /// Bounds at `t0` of a state or control (intersected with its path bounds).
    pub fn set_initial_bounds(&mut self, var: Var, b: Bounds) -> Result<()> {
        b.check("initial bounds")?;
        if matches!(var, Var::Param(_)) {
            return Err(OcpError::Invalid(
                "initial bounds of a parameter: use set_bounds".into(),
            ));
        }
        self.info_mut(var)?.initial = b;
        Ok(())
    }
    /// Bounds at `tf` of a state or control (intersected with its path bounds).
    pub fn set_final_bounds(&mut self, var: Var, b: Bounds) -> Result<()> {
        b.check("final bounds")?;
        if matches!(var, Var::Param(_)) {
            return Err(OcpError::Invalid("final bounds of a parameter: use set_bounds".into()));
        }
        self.info_mut(var)?.final_ = b;
        Ok(())
    }
    /// Explicit scale (characteristic magnitude, > 0) of a variable.
    pub fn set_scale(&mut self, var: Var, scale: f64) -> Result<()> {
        if !(scale.is_finite() && scale > 0.0) {
            return Err(OcpError::InvalidValue {
                what: "variable scale".into(),
                value: scale,
            });
        }
        self.info_mut(var)?.scale = Some(scale);
        Ok(())
    }
    /// Leave a control free at Hermite–Simpson midpoints even when the transcription
    /// interpolates midpoint controls (for derivative controls such as `q̈` whose midpoint values
    /// are pinned by an implicit-dynamics residual enforced at the midpoints, as in Moco).
    pub fn set_midpoint_free(&mut self, control: usize) -> Result<()> {
        self.info_mut(Var::Control(control))?.interpolate_midpoint = false;
        Ok(())
    }
    /// How scales of variables without an explicit one are chosen (default: from bounds).
    pub fn set_scaling_mode(&mut self, mode: ScalingMode) {
        self.scaling = mode;
    }

    /// Dynamics `ẋ = f(x, u, p; t)` (`n_out` must equal the number of states at transcription).
    pub fn set_dynamics<F: PointFunction + 'static>(&mut self, f: F) {
        self.dynamics = Some(Arc::new(f));
    }
    /// Add a goal.
    pub fn add_goal(&mut self, g: Goal) -> Result<()> {
        g.validate(&self.dims())?;
        self.goals.push(g);
        Ok(())
    }
    /// Add a path constraint.
    pub fn add_path_constraint(&mut self, c: PathConstraint) -> Result<()> {
        c.validate(&self.dims())?;
        self.path.push(c);
        Ok(())
    }
    /// Add an endpoint constraint.
    pub fn add_endpoint_constraint(&mut self, c: EndpointConstraint) -> Result<()> {
        c.validate(&self.dims())?;
        self.endpoint.push(c);
        Ok(())
    }
    /// Add a stance mask.
    pub fn add_stance_mask(&mut self, m: StanceMask) -> Result<()> {
        m.validate(&self.dims())?;
        self.masks.push(m);
        Ok(())
    }
    /// Set the initial guess.
    pub fn set_guess(&mut self, g: Guess) -> Result<()> {
        let d = self.dims();
        for v in g.series.keys() {
            v.validate(&d)?;
        }
        for i in g.params.keys() {
            check_index("parameter guess", *i, d.np)?;
        }
        self.guess = g;
        Ok(())
    }
    /// The initial guess.
    pub fn guess(&self) -> &Guess {
        &self.guess
    }

    /// Validate the whole phase (done again at transcription).
    pub fn validate(&self) -> Result<()> {
        let d = self.dims();
        if d.nx == 0 {
            return Err(OcpError::Invalid("phase has no states".into()));
        }
        let f = self
            .dynamics
            .as_ref()
            .ok_or_else(|| OcpError::Invalid("phase has no dynamics".into()))?;
        f.validate(&d)?;
        crate::error::check_len("dynamics outputs (= number of states)", d.nx, f.n_out())?;
        for v in self.states.iter().chain(&self.controls) {
            v.bounds
                .intersect(&v.initial, &format!("initial bounds of '{}'", v.name))?;
            v.bounds
                .intersect(&v.final_, &format!("final bounds of '{}'", v.name))?;
        }
        for g in &self.goals {
            g.validate(&d)?;
        }
        for c in &self.path {
            c.validate(&d)?;
        }
        for c in &self.endpoint {
            c.validate(&d)?;
        }
        for m in &self.masks {
            m.validate(&d)?;
        }
        Ok(())
    }
}
