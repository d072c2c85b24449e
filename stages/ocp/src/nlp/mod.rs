//! NLP layer: the [`Nlp`] trait (an Ipopt-TNLP-like view of a discretised problem), the
//! [`NlpSolver`] trait, options and results, the default [`RipoptSolver`] and a
//! finite-difference derivative checker ([`check_derivatives`]).

pub mod check;
pub mod ripopt;

pub use self::check::{check_derivatives, DerivativeReport};
pub use self::ripopt::RipoptSolver;

/// A nonlinear program `min f(x)  s.t.  g_l ≤ g(x) ≤ g_u,  x_l ≤ x ≤ x_u` with sparse
/// derivatives. Evaluation methods return `false` (or `None`) when the function cannot be
/// evaluated (non-finite values).
pub trait Nlp {
    /// Number of variables.
    fn n_vars(&self) -> usize;
    /// Number of constraints.
    fn n_cons(&self) -> usize;
    /// Variable bounds.
    fn bounds(&self, x_l: &mut [f64], x_u: &mut [f64]);
    /// Constraint bounds (equal = equality).
    fn constraint_bounds(&self, g_l: &mut [f64], g_u: &mut [f64]);
    /// Starting point.
    fn initial_point(&self, x0: &mut [f64]);
    /// Objective.
    fn objective(&self, x: &[f64]) -> Option<f64>;
    /// Objective gradient (dense).
    fn gradient(&self, x: &[f64], grad: &mut [f64]) -> bool;
    /// Constraint values.
    fn constraints(&self, x: &[f64], g: &mut [f64]) -> bool;
    /// Jacobian triplet structure (rows, cols), no duplicates.
    fn jacobian_structure(&self) -> (Vec<usize>, Vec<usize>);
    /// Jacobian values in structure order.
    fn jacobian_values(&self, x: &[f64], vals: &mut [f64]) -> bool;
    /// Lower-triangle (row ≥ col) structure of the Lagrangian Hessian, no duplicates.
    fn hessian_structure(&self) -> (Vec<usize>, Vec<usize>);
    /// Values of `∇²(σ f + λᵀ g)` in structure order.
    fn hessian_values(&self, x: &[f64], sigma: f64, lambda: &[f64], vals: &mut [f64]) -> bool;
}

/// How the solver gets second derivatives.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum HessianMode {
    /// Exact Hessian of the Lagrangian (second-order duals).
    #[default]
    Exact,
    /// Limited-memory quasi-Newton (L-BFGS) approximation.
    LimitedMemory,
}

/// Solver-independent options.
#[derive(Debug, Clone, PartialEq)]
pub struct NlpOptions {
    /// Convergence tolerance (Ipopt's `tol`).
    pub tol: f64,
    /// Iteration limit.
    pub max_iter: usize,
    /// Hessian mode.
    pub hessian: HessianMode,
    /// Verbosity (0 = silent, 5 = Ipopt-like iteration log).
    pub print_level: u8,
    /// Wall-time limit in seconds (0 = none).
    pub max_wall_time_s: f64,
    /// Threads evaluating the NLP functions (the collocation blocks; 1 = serial). Results are
    /// bit-identical for any thread count (per-block results are combined in block order).
    pub threads: usize,
}

impl Default for NlpOptions {
    fn default() -> Self {
        NlpOptions {
            tol: 1e-8,
            max_iter: 3000,
            hessian: HessianMode::Exact,
            print_level: 0,
            max_wall_time_s: 0.0,
            threads: 1,
        }
    }
}

/// Outcome of a solve.
#[derive(Debug, Clone, PartialEq)]
pub enum NlpStatus {
    /// Converged to the requested tolerance.
    Converged,
    /// Converged to the solver's relaxed "acceptable" tolerance.
    Acceptable,
    /// Failed; the solver's reason.
    Failed(String),
}

impl NlpStatus {
    /// Converged or acceptable.
    pub fn is_success(&self) -> bool {
        matches!(self, NlpStatus::Converged | NlpStatus::Acceptable)
    }
}

/// Result of a solve.
#[derive(Debug, Clone, PartialEq)]
pub struct NlpResult {
    /// Status.
    pub status: NlpStatus,
    /// Iterations.
    pub iterations: usize,
    /// Objective at `x`.
    pub objective: f64,
    /// Wall time of the solve (seconds).
    pub solve_time_s: f64,
    /// Primal solution.
    pub x: Vec<f64>,
    /// Constraint values at `x`.
    pub g: Vec<f64>,
    /// Constraint multipliers (`L = f + λᵀ g`), if available.
    pub lambda: Option<Vec<f64>>,
    /// Lower-bound multipliers, if available.
    pub z_lower: Option<Vec<f64>>,
    /// Upper-bound multipliers, if available.
    pub z_upper: Option<Vec<f64>>,
}

/// An NLP solver.
pub trait NlpSolver: Sync {
    /// Solve `nlp` from its initial point.
    fn solve(&self, nlp: &dyn Nlp, opts: &NlpOptions) -> NlpResult;
}
