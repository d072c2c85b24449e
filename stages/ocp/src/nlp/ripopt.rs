//! Default solver: `ripopt` (pure-Rust Ipopt-style interior point, crates.io). Exact sparse
//! Jacobians, exact Hessians or ripopt's L-BFGS.

use std::time::Instant;

use ::ripopt::{NlpProblem, SolveStatus, SolverOptions};

use super::{HessianMode, Nlp, NlpOptions, NlpResult, NlpSolver, NlpStatus};

/// ripopt behind [`NlpSolver`]. `base` holds all other ripopt options (Ipopt defaults);
/// [`NlpOptions`] overrides `tol`, `max_iter`, `print_level`, `max_wall_time` and the Hessian
/// mode.
#[derive(Debug, Clone)]
pub struct RipoptSolver {
    /// ripopt options the per-solve options are applied on top of.
    pub base: SolverOptions,
}

impl Default for RipoptSolver {
    fn default() -> Self {
        RipoptSolver {
            base: SolverOptions::default(),
        }
    }
}

struct Adapter<'a>(&'a dyn Nlp);

impl NlpProblem for Adapter<'_> {
    fn num_variables(&self) -> usize {
        self.0.n_vars()
    }
    fn num_constraints(&self) -> usize {
        self.0.n_cons()
    }
    fn bounds(&self, x_l: &mut [f64], x_u: &mut [f64]) {
        self.0.bounds(x_l, x_u)
    }
    fn constraint_bounds(&self, g_l: &mut [f64], g_u: &mut [f64]) {
        self.0.constraint_bounds(g_l, g_u)
    }
    fn initial_point(&self, x0: &mut [f64]) {
        self.0.initial_point(x0)
    }
    fn objective(&self, x: &[f64], _new_x: bool, obj: &mut f64) -> bool {
        match self.0.objective(x) {
            Some(v) => {
                *obj = v;
                true
            }
            None => false,
        }
    }
    fn gradient(&self, x: &[f64], _new_x: bool, grad: &mut [f64]) -> bool {
        self.0.gradient(x, grad)
    }
    fn constraints(&self, x: &[f64], _new_x: bool, g: &mut [f64]) -> bool {
        self.0.constraints(x, g)
    }
    fn jacobian_structure(&self) -> (Vec<usize>, Vec<usize>) {
        self.0.jacobian_structure()
    }
    fn jacobian_values(&self, x: &[f64], _new_x: bool, vals: &mut [f64]) -> bool {
        self.0.jacobian_values(x, vals)
    }
    fn hessian_structure(&self) -> (Vec<usize>, Vec<usize>) {
        self.0.hessian_structure()
    }
    fn hessian_values(&self, x: &[f64], _new_x: bool, obj_factor: f64, lambda: &[f64], vals: &mut [f64]) -> bool {
        self.0.hessian_values(x, obj_factor, lambda, vals)
    }
}

impl NlpSolver for RipoptSolver {
    fn solve(&self, nlp: &dyn Nlp, opts: &NlpOptions) -> NlpResult {
        let mut o = self.base.clone();
        o.tol = opts.tol;
        o.max_iter = opts.max_iter;
        o.print_level = opts.print_level;
        o.max_wall_time = opts.max_wall_time_s;
        o.hessian_approximation_lbfgs = opts.hessian == HessianMode::LimitedMemory;
        let start = Instant::now();
        let r = ::ripopt::solve(&Adapter(nlp), &o);
        let solve_time_s = start.elapsed().as_secs_f64();
        let status = match r.status {
            SolveStatus::Optimal => NlpStatus::Converged,
            SolveStatus::Acceptable => NlpStatus::Acceptable,
            other => NlpStatus::Failed(format!("ripopt: {other:?}")),
        };
        let some = |v: Vec<f64>| if v.is_empty() { None } else { Some(v) };
        NlpResult {
            status,
            iterations: r.iterations,
            objective: r.objective,
            solve_time_s,
            x: r.x,
            g: r.constraint_values,
            lambda: some(r.constraint_multipliers),
            z_lower: some(r.bound_multipliers_lower),
            z_upper: some(r.bound_multipliers_upper),
        }
    }
}
