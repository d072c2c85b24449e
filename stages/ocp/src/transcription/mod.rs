//! Transcription of a [`Phase`] into an [`Nlp`] by direct collocation.
//!
//! * [`Transcription::Trapezoidal`]: variables `(x_k, u_k)` at the mesh nodes, defects
//!   `x_{k+1} − x_k − h_k/2 (f_k + f_{k+1}) = 0`, trapezoidal quadrature of integrands.
//! * [`Transcription::HermiteSimpson`]: the **separated** form (as Moco's default): states and
//!   controls are also variables at interval midpoints; per interval an interpolation defect
//!   `x_m − (x_k + x_{k+1})/2 − h/8 (f_k − f_{k+1}) = 0` and a Simpson defect
//!   `x_{k+1} − x_k − h/6 (f_k + 4 f_m + f_{k+1}) = 0`; Simpson quadrature of integrands;
//!   optionally (default, as Moco) midpoint controls tied to the mean of their neighbours
//!   (except controls marked with [`Phase::set_midpoint_free`]).
//!
//! Each scheme is a type implementing the internal `CollocationScheme` trait (`scheme.rs`:
//! interior collocation points, quadrature weights, the defect block of an interval, extra
//! constraint groups), in its own file (`trapezoidal.rs`, `hermite_simpson.rs`); everything
//! else is shared (`assemble.rs`). A new scheme is one new file plus its [`Transcription`]
//! variant.
//!
//! The final time is fixed or free (then `tf` is one more NLP variable; the mesh lives in
//! normalised time, interval lengths are `h_k = (tf − t0) Δτ_k` and integrals carry the factor
//! `tf − t0`). Path constraints are enforced at all collocation points or at mesh nodes only.
//! Initial/final bounds are variable bounds of the first/last node; stance masks fix masked
//! controls to 0 through their bounds.

mod assemble;
pub(crate) mod blocks;
pub(crate) mod engine;
mod hermite_simpson;
pub mod mesh;
mod scheme;
pub mod solution;
mod trapezoidal;

pub use mesh::Mesh;
pub use solution::OcpSolution;

use std::ops::Range;

use crate::error::{OcpError, Result};
use crate::nlp::{Nlp, NlpOptions, NlpResult, NlpSolver};
use crate::problem::{Dims, Phase, PointInfo};
use assemble::{Grid, Layout, NlpBlocks, TimeSpan, Variables};
use engine::Engine;
use hermite_simpson::HermiteSimpson;
use scheme::CollocationScheme;
use trapezoidal::Trapezoidal;

/// Collocation scheme.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Transcription {
    /// Trapezoidal (second order).
    Trapezoidal,
    /// Hermite–Simpson, separated form (fourth order in the states).
    HermiteSimpson {
        /// Constrain midpoint controls to the mean of the neighbouring mesh-node controls.
        interpolate_controls: bool,
    },
}

impl Transcription {
    /// Hermite–Simpson with interpolated midpoint controls.
    pub fn hermite_simpson() -> Self {
        Transcription::HermiteSimpson {
            interpolate_controls: true,
        }
    }

    /// The scheme implementing this transcription.
    fn scheme(self) -> Box<dyn CollocationScheme> {
        match self {
            Transcription::Trapezoidal => Box::new(Trapezoidal),
            Transcription::HermiteSimpson { interpolate_controls } => Box::new(HermiteSimpson { interpolate_controls }),
        }
    }
}

/// A transcribed phase: an [`Nlp`] plus what is needed to turn NLP solutions into trajectories.
pub struct TranscribedOcp {
    engine: Engine,
    dims: Dims,
    points: Vec<PointInfo>,
    t0: f64,
    free_tf: bool,
    tf_fixed: f64,
    scales: Vec<f64>,
    xl: Vec<f64>,
    xu: Vec<f64>,
    gl: Vec<f64>,
    gu: Vec<f64>,
    z0: Vec<f64>,
    rows: Vec<(String, Range<usize>)>,
    names: [Vec<String>; 3],
}

/// Transcribe `phase` on `mesh` with `method`.
pub fn transcribe(phase: &Phase, mesh: &Mesh, method: Transcription) -> Result<TranscribedOcp> {
    transcribe_with(phase, mesh, method.scheme().as_ref())
}

/// Transcribe `phase` on `mesh` with a collocation scheme: grid, variables (bounds, guess,
/// scales), then the blocks in a fixed order (defects, the scheme's own constraints, path
/// constraints, endpoint constraints, goals) and the derivative engine over them.
fn transcribe_with(phase: &Phase, mesh: &Mesh, scheme: &dyn CollocationScheme) -> Result<TranscribedOcp> {
    phase.validate()?;
    let dims = phase.dims();
    let time = TimeSpan::of(phase);
    let grid = Grid::new(scheme, mesh, &time);
    let layout = Layout::new(dims, grid.points.len(), time.free_tf);
    let vars = Variables::new(phase, &grid, &layout, &time)?;
    let scales = assemble::variable_scales(phase, &vars.guess, &layout, &time);
    let scaled = |v: &[f64]| -> Vec<f64> { v.iter().zip(&scales).map(|(v, s)| v / s).collect() };
    let (xl, xu, z0) = (scaled(&vars.lb), scaled(&vars.ub), scaled(&vars.guess));
    let dynamics = phase
        .dynamics
        .clone()
        .ok_or_else(|| OcpError::Invalid("phase has no dynamics".into()))?;
    let ctx = time.ctx(dims);
    let mut nlp = NlpBlocks::new(&scales);
    assemble::add_defects(&mut nlp, scheme, &grid, &layout, &ctx, &dynamics);
    scheme.add_constraints(phase, &grid.intervals, &layout, &mut nlp);
    assemble::add_path_constraints(&mut nlp, phase, &grid, &layout, &ctx);
    assemble::add_endpoint_constraints(&mut nlp, phase, &layout, &ctx);
    assemble::add_goals(&mut nlp, phase, &grid.quadrature(scheme), &grid, &layout, &ctx);
    let NlpBlocks {
        specs, gl, gu, rows, ..
    } = nlp;
    let engine = Engine::new(layout.n, gl.len(), specs, &z0);
    let names = [
        phase.states.iter().map(|v| v.name.clone()).collect(),
        phase.controls.iter().map(|v| v.name.clone()).collect(),
        phase.params.iter().map(|v| v.name.clone()).collect(),
    ];
    Ok(TranscribedOcp {
        engine,
        dims,
        points: grid.points,
        t0: time.t0,
        free_tf: time.free_tf,
        tf_fixed: time.tf_guess,
        scales,
        xl,
        xu,
        gl,
        gu,
        z0,
        rows,
        names,
    })
}

impl TranscribedOcp {
    /// Collocation points.
    pub fn points(&self) -> &[PointInfo] {
        &self.points
    }
    /// Number of Jacobian nonzeros.
    pub fn jacobian_nnz(&self) -> usize {
        self.engine.jac_rows.len()
    }
    /// Number of (lower-triangle) Hessian nonzeros.
    pub fn hessian_nnz(&self) -> usize {
        self.engine.hess_rows.len()
    }
    /// The NLP's starting point (scaled).
    pub fn initial_z(&self) -> &[f64] {
        &self.z0
    }
    /// Scale of each NLP variable (`physical = z · scale`).
    pub fn scales(&self) -> &[f64] {
        &self.scales
    }
    /// Named constraint-row groups.
    pub fn constraint_rows(&self) -> &[(String, Range<usize>)] {
        &self.rows
    }

    /// Turn an NLP result into trajectories.
    pub fn solution(&self, r: &NlpResult) -> OcpSolution {
        let Dims { nx, nu, np } = self.dims;
        let stride = nx + nu;
        let npts = self.points.len();
        let phys: Vec<f64> = r.x.iter().zip(&self.scales).map(|(v, s)| v * s).collect();
        let p_base = npts * stride;
        let tf = if self.free_tf { phys[p_base + np] } else { self.tf_fixed };
        let states = (0..nx)
            .map(|j| (0..npts).map(|k| phys[k * stride + j]).collect())
            .collect();
        let controls = (0..nu)
            .map(|j| (0..npts).map(|k| phys[k * stride + nx + j]).collect())
            .collect();
        OcpSolution {
            status: r.status.clone(),
            iterations: r.iterations,
            objective: r.objective,
            solve_time_s: r.solve_time_s,
            time: self.points.iter().map(|p| self.t0 + p.tau * (tf - self.t0)).collect(),
            is_node: self.points.iter().map(|p| p.node.is_some()).collect(),
            states,
            controls,
            params: phys[p_base..p_base + np].to_vec(),
            final_time: tf,
            state_names: self.names[0].clone(),
            control_names: self.names[1].clone(),
            param_names: self.names[2].clone(),
            multipliers: r.lambda.clone(),
            constraint_rows: self.rows.clone(),
        }
    }

    /// Solve with `solver` from the initial guess.
    pub fn solve(&self, solver: &dyn NlpSolver, opts: &NlpOptions) -> OcpSolution {
        let r = engine::with_threads(opts.threads, || solver.solve(self, opts));
        self.solution(&r)
    }
}

fn all_finite(v: &[f64]) -> bool {
    v.iter().all(|x| x.is_finite())
}

impl Nlp for TranscribedOcp {
    fn n_vars(&self) -> usize {
        self.engine.n
    }
    fn n_cons(&self) -> usize {
        self.engine.m
    }
    fn bounds(&self, x_l: &mut [f64], x_u: &mut [f64]) {
        x_l.copy_from_slice(&self.xl);
        x_u.copy_from_slice(&self.xu);
    }
    fn constraint_bounds(&self, g_l: &mut [f64], g_u: &mut [f64]) {
        g_l.copy_from_slice(&self.gl);
        g_u.copy_from_slice(&self.gu);
    }
    fn initial_point(&self, x0: &mut [f64]) {
        x0.copy_from_slice(&self.z0);
    }
    fn objective(&self, x: &[f64]) -> Option<f64> {
        let f = self.engine.objective(x);
        f.is_finite().then_some(f)
    }
    fn gradient(&self, x: &[f64], grad: &mut [f64]) -> bool {
        self.engine.gradient(x, grad);
        all_finite(grad)
    }
    fn constraints(&self, x: &[f64], g: &mut [f64]) -> bool {
        self.engine.constraints(x, g);
        all_finite(g)
    }
    fn jacobian_structure(&self) -> (Vec<usize>, Vec<usize>) {
        (self.engine.jac_rows.clone(), self.engine.jac_cols.clone())
    }
    fn jacobian_values(&self, x: &[f64], vals: &mut [f64]) -> bool {
        self.engine.jacobian(x, vals);
        all_finite(vals)
    }
    fn hessian_structure(&self) -> (Vec<usize>, Vec<usize>) {
        (self.engine.hess_rows.clone(), self.engine.hess_cols.clone())
    }
    fn hessian_values(&self, x: &[f64], sigma: f64, lambda: &[f64], vals: &mut [f64]) -> bool {
        self.engine.hessian(x, sigma, lambda, vals);
        all_finite(vals)
    }
}

/// Transcribe and solve in one call.
pub fn solve(
    phase: &Phase,
    mesh: &Mesh,
    method: Transcription,
    solver: &dyn NlpSolver,
    opts: &NlpOptions,
) -> Result<OcpSolution> {
    Ok(transcribe(phase, mesh, method)?.solve(solver, opts))
}
