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
//! The final time is fixed or free (then `tf` is one more NLP variable; the mesh lives in
//! normalised time, interval lengths are `h_k = (tf − t0) Δτ_k` and integrals carry the factor
//! `tf − t0`). Path constraints are enforced at all collocation points or at mesh nodes only.
//! Initial/final bounds are variable bounds of the first/last node; stance masks fix masked
//! controls to 0 through their bounds.

pub(crate) mod blocks;
pub(crate) mod engine;
pub mod mesh;
pub mod solution;

pub use mesh::Mesh;
pub use solution::OcpSolution;

use std::ops::Range;
use std::sync::Arc;

use crate::constraints::ConstraintPoints;
use crate::error::{OcpError, Result};
use crate::goals::GoalKind;
use crate::nlp::{Nlp, NlpOptions, NlpResult, NlpSolver};
use crate::problem::{Bounds, Dims, FinalTimeSpec, Phase, PointInfo, ScalingMode, Var};
use blocks::{Ctx, EndpointTerm, HsDefect, IntegralTerm, MidControl, PathTerm, TrapDefect};
use engine::{BlockSpec, Engine};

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

fn quadrature(method: Transcription, nodes: &[f64]) -> Vec<f64> {
    let n = nodes.len() - 1;
    match method {
        Transcription::Trapezoidal => {
            let mut w = vec![0.0; n + 1];
            for k in 0..n {
                let d = nodes[k + 1] - nodes[k];
                w[k] += 0.5 * d;
                w[k + 1] += 0.5 * d;
            }
            w
        }
        Transcription::HermiteSimpson { .. } => {
            let mut w = vec![0.0; 2 * n + 1];
            for k in 0..n {
                let d = nodes[k + 1] - nodes[k];
                w[2 * k] += d / 6.0;
                w[2 * k + 1] += 4.0 * d / 6.0;
                w[2 * k + 2] += d / 6.0;
            }
            w
        }
    }
}

/// Transcribe `phase` on `mesh` with `method`.
pub fn transcribe(phase: &Phase, mesh: &Mesh, method: Transcription) -> Result<TranscribedOcp> {
    phase.validate()?;
    let dims = phase.dims();
    let Dims { nx, nu, np } = dims;
    let nodes = mesh.nodes();
    let n_int = mesh.n_intervals();
    let t0 = phase.t0;
    let tf_nom = phase.nominal_final_time();
    let (free_tf, tf_bounds) = match phase.tf {
        FinalTimeSpec::Fixed(t) => (false, Bounds::fixed(t)),
        FinalTimeSpec::Free { bounds, .. } => (true, bounds),
    };
    let tf_guess = tf_bounds.clamp(tf_nom);
    let hs = matches!(method, Transcription::HermiteSimpson { .. });

    // Collocation points.
    let mut points = vec![];
    let mut taus = vec![];
    let mut node_of = vec![];
    for k in 0..=n_int {
        taus.push(nodes[k]);
        node_of.push(Some(k));
        if hs && k < n_int {
            taus.push(0.5 * (nodes[k] + nodes[k + 1]));
            node_of.push(None);
        }
    }
    for (i, (&tau, &node)) in taus.iter().zip(&node_of).enumerate() {
        points.push(PointInfo {
            index: i,
            node,
            tau,
            time: t0 + tau * (tf_guess - t0),
            probe: false,
        });
    }
    let npts = points.len();
    let times: Vec<f64> = points.iter().map(|p| p.time).collect();
    let stride = nx + nu;
    let p_base = npts * stride;
    let n = p_base + np + usize::from(free_tf);
    let tf_idx = p_base + np;

    // Physical bounds and guess of every NLP variable.
    let mut lb = vec![f64::NEG_INFINITY; n];
    let mut ub = vec![f64::INFINITY; n];
    let mut guess = vec![0.0; n];
    let stance: Vec<(usize, Vec<bool>)> = phase
        .masks
        .iter()
        .map(|m| {
            m.at_points(&node_of, &times, n_int + 1)
                .map(|s| m.controls.iter().map(|&c| (c, s.clone())).collect::<Vec<_>>())
        })
        .collect::<Result<Vec<_>>>()?
        .into_iter()
        .flatten()
        .collect();
    for (k, pt) in points.iter().enumerate() {
        for (j, info) in phase.states.iter().chain(&phase.controls).enumerate() {
            let var = if j < nx { Var::State(j) } else { Var::Control(j - nx) };
            let mut b = info.bounds;
            if k == 0 {
                b = b.intersect(&info.initial, &format!("initial bounds of '{}'", info.name))?;
            }
            if k == npts - 1 {
                b = b.intersect(&info.final_, &format!("final bounds of '{}'", info.name))?;
            }
            if let Var::Control(c) = var {
                for (mc, flags) in &stance {
                    if *mc == c && !flags[k] {
                        b = b.intersect(
                            &Bounds::fixed(0.0),
                            &format!("stance mask on control '{}' (0 outside bounds)", info.name),
                        )?;
                    }
                }
            }
            let idx = k * stride + j;
            lb[idx] = b.lower;
            ub[idx] = b.upper;
            guess[idx] = b.clamp(
                phase
                    .guess
                    .value(var, pt.time)
                    .unwrap_or_else(|| info.bounds.default_guess()),
            );
        }
    }
    for (i, info) in phase.params.iter().enumerate() {
        lb[p_base + i] = info.bounds.lower;
        ub[p_base + i] = info.bounds.upper;
        guess[p_base + i] = info
            .bounds
            .clamp(phase.guess.value(Var::Param(i), 0.0).unwrap_or(info.guess));
    }
    if free_tf {
        lb[tf_idx] = tf_bounds.lower;
        ub[tf_idx] = tf_bounds.upper;
        guess[tf_idx] = tf_guess;
    }

    // Scales.
    let var_scale = |info: &crate::problem::VarInfo, cols: &mut dyn Iterator<Item = f64>| -> f64 {
        if let Some(s) = info.scale {
            return s;
        }
        match phase.scaling {
            ScalingMode::None => 1.0,
            ScalingMode::FromBounds => info.bounds.magnitude().unwrap_or(1.0),
            ScalingMode::FromGuess => {
                let m = cols.fold(0.0f64, |a, v| a.max(v.abs()));
                if m > 0.0 {
                    m
                } else {
                    info.bounds.magnitude().unwrap_or(1.0)
                }
            }
        }
    };
    let mut scales = vec![1.0; n];
    for (j, info) in phase.states.iter().chain(&phase.controls).enumerate() {
        let s = var_scale(info, &mut (0..npts).map(|k| guess[k * stride + j]));
        for k in 0..npts {
            scales[k * stride + j] = s;
        }
    }
    for (i, info) in phase.params.iter().enumerate() {
        scales[p_base + i] = var_scale(info, &mut std::iter::once(guess[p_base + i]));
    }
    if free_tf && phase.scaling != ScalingMode::None {
        scales[tf_idx] = (tf_guess - t0).abs().max(1e-12);
    }
    let xl: Vec<f64> = lb.iter().zip(&scales).map(|(v, s)| v / s).collect();
    let xu: Vec<f64> = ub.iter().zip(&scales).map(|(v, s)| v / s).collect();
    let z0: Vec<f64> = guess.iter().zip(&scales).map(|(v, s)| v / s).collect();

    // Blocks.
    let ctx = Ctx {
        nx,
        nu,
        np,
        t0,
        duration: if free_tf { None } else { Some(tf_guess - t0) },
    };
    let gather = |pts: &[usize]| -> (Vec<usize>, Vec<f64>) {
        let mut v = vec![];
        for &k in pts {
            v.extend(k * stride..(k + 1) * stride);
        }
        v.extend(p_base..p_base + np);
        if free_tf {
            v.push(tf_idx);
        }
        let s = v.iter().map(|&i| scales[i]).collect();
        (v, s)
    };
    let xscale: Vec<f64> = (0..nx).map(|j| scales[j]).collect();
    let dynf = phase
        .dynamics
        .clone()
        .ok_or_else(|| OcpError::Invalid("phase has no dynamics".into()))?;
    let mut specs: Vec<BlockSpec> = vec![];
    let mut gl = vec![];
    let mut gu = vec![];
    let mut rows: Vec<(String, Range<usize>)> = vec![];
    let mut m = 0usize;
    let push_rows = |gl: &mut Vec<f64>, gu: &mut Vec<f64>, lo: &[f64], hi: &[f64]| -> usize {
        let r0 = gl.len();
        gl.extend_from_slice(lo);
        gu.extend_from_slice(hi);
        r0
    };
    // defects
    for k in 0..n_int {
        let dtau = nodes[k + 1] - nodes[k];
        match method {
            Transcription::Trapezoidal => {
                let (vars, sc) = gather(&[k, k + 1]);
                let f = TrapDefect {
                    ctx: ctx.clone(),
                    f: dynf.clone(),
                    pa: points[k],
                    pb: points[k + 1],
                    dtau,
                    scales: sc,
                    xscale: xscale.clone(),
                };
                let r0 = push_rows(&mut gl, &mut gu, &vec![0.0; nx], &vec![0.0; nx]);
                specs.push(BlockSpec {
                    f: Box::new(f),
                    vars,
                    row0: Some(r0),
                    key: Some(1),
                });
            }
            Transcription::HermiteSimpson { .. } => {
                let (a, mid, b) = (2 * k, 2 * k + 1, 2 * k + 2);
                let (vars, sc) = gather(&[a, mid, b]);
                let f = HsDefect {
                    ctx: ctx.clone(),
                    f: dynf.clone(),
                    pa: points[a],
                    pm: points[mid],
                    pb: points[b],
                    dtau,
                    scales: sc,
                    xscale: xscale.clone(),
                };
                let r0 = push_rows(&mut gl, &mut gu, &vec![0.0; 2 * nx], &vec![0.0; 2 * nx]);
                specs.push(BlockSpec {
                    f: Box::new(f),
                    vars,
                    row0: Some(r0),
                    key: Some(2),
                });
            }
        }
    }
    rows.push(("defects".into(), 0..gl.len()));
    if let Transcription::HermiteSimpson {
        interpolate_controls: true,
    } = method
    {
        let ctrl: Vec<usize> = (0..nu).filter(|&c| phase.controls[c].interpolate_midpoint).collect();
        if !ctrl.is_empty() {
            let start = gl.len();
            let nc = ctrl.len();
            for k in 0..n_int {
                let mut vars = vec![];
                for p in [2 * k, 2 * k + 1, 2 * k + 2] {
                    vars.extend(ctrl.iter().map(|&c| p * stride + nx + c));
                }
                let r0 = push_rows(&mut gl, &mut gu, &vec![0.0; nc], &vec![0.0; nc]);
                specs.push(BlockSpec {
                    f: Box::new(MidControl { n: nc }),
                    vars,
                    row0: Some(r0),
                    key: Some(3),
                });
            }
            rows.push(("midpoint controls".into(), start..gl.len()));
        }
    }
    // path constraints
    for (ci, c) in phase.path.iter().enumerate() {
        let start = gl.len();
        let mult: Vec<f64> = c.scales.iter().map(|s| 1.0 / s).collect();
        let lo: Vec<f64> = c.lower.iter().zip(&c.scales).map(|(v, s)| v / s).collect();
        let hi: Vec<f64> = c.upper.iter().zip(&c.scales).map(|(v, s)| v / s).collect();
        for (k, pt) in points.iter().enumerate() {
            if c.at == ConstraintPoints::MeshNodes && pt.node.is_none() {
                continue;
            }
            let (vars, sc) = gather(&[k]);
            let f = PathTerm {
                ctx: ctx.clone(),
                f: c.f.clone(),
                pt: *pt,
                mult: mult.clone(),
                scales: sc,
            };
            let r0 = push_rows(&mut gl, &mut gu, &lo, &hi);
            specs.push(BlockSpec {
                f: Box::new(f),
                vars,
                row0: Some(r0),
                key: Some(100_000 + ci as u64),
            });
        }
        rows.push((format!("path:{}", c.name), start..gl.len()));
    }
    // endpoint constraints
    for c in &phase.endpoint {
        let start = gl.len();
        let mult: Vec<f64> = c.scales.iter().map(|s| 1.0 / s).collect();
        let lo: Vec<f64> = c.lower.iter().zip(&c.scales).map(|(v, s)| v / s).collect();
        let hi: Vec<f64> = c.upper.iter().zip(&c.scales).map(|(v, s)| v / s).collect();
        let (vars, sc) = gather(&[0, npts - 1]);
        let f = EndpointTerm {
            ctx: ctx.clone(),
            f: c.f.clone(),
            mult,
            scales: sc,
        };
        let r0 = push_rows(&mut gl, &mut gu, &lo, &hi);
        specs.push(BlockSpec {
            f: Box::new(f),
            vars,
            row0: Some(r0),
            key: None,
        });
        rows.push((format!("endpoint:{}", c.name), start..gl.len()));
    }
    m += gl.len();
    // goals
    let qw = quadrature(method, nodes);
    for (gi, g) in phase.goals.iter().enumerate() {
        if g.weight == 0.0 {
            continue;
        }
        let c = g.weight / g.scale;
        match &g.kind {
            GoalKind::Integral(f) => {
                for (k, pt) in points.iter().enumerate() {
                    let (vars, sc) = gather(&[k]);
                    let t = IntegralTerm {
                        ctx: ctx.clone(),
                        f: Arc::clone(f),
                        pt: *pt,
                        coef: c * qw[k],
                        scales: sc,
                    };
                    specs.push(BlockSpec {
                        f: Box::new(t),
                        vars,
                        row0: None,
                        key: Some(1000 + gi as u64),
                    });
                }
            }
            GoalKind::Endpoint(f) => {
                let (vars, sc) = gather(&[0, npts - 1]);
                let t = EndpointTerm {
                    ctx: ctx.clone(),
                    f: Arc::clone(f),
                    mult: vec![c],
                    scales: sc,
                };
                specs.push(BlockSpec {
                    f: Box::new(t),
                    vars,
                    row0: None,
                    key: None,
                });
            }
        }
    }
    let engine = Engine::new(n, m, specs, &z0);
    let names = [
        phase.states.iter().map(|v| v.name.clone()).collect(),
        phase.controls.iter().map(|v| v.name.clone()).collect(),
        phase.params.iter().map(|v| v.name.clone()).collect(),
    ];
    Ok(TranscribedOcp {
        engine,
        dims,
        points,
        t0,
        free_tf,
        tf_fixed: tf_guess,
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
