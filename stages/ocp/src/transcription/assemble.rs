//! The scheme-independent steps of the transcription: collocation grid, NLP variable layout,
//! bounds and initial guess, variable scaling, and the blocks of the defects (built by the
//! scheme), path and endpoint constraints and goals.

use std::ops::{Range, RangeInclusive};
use std::sync::Arc;

use super::blocks::{Ctx, EndpointTerm, IntegralTerm, PathTerm};
use super::engine::{BlockSpec, ErasedBlock};
use super::mesh::Mesh;
use super::scheme::{CollocationScheme, Interval};
use crate::constraints::ConstraintPoints;
use crate::error::Result;
use crate::goals::GoalKind;
use crate::problem::functions::ErasedPoint;
use crate::problem::{Bounds, Dims, FinalTimeSpec, Phase, PointInfo, ScalingMode, Var, VarInfo};

/// Sparsity key shared by all defect blocks (one scheme per transcription).
pub(crate) const DEFECT_KEY: u64 = 2;
/// First sparsity key free for a scheme's own constraint blocks (below the goals' keys).
pub(crate) const SCHEME_KEY: u64 = 3;
/// Sparsity key of the integral terms of goal `i` is `GOAL_KEY + i`.
const GOAL_KEY: u64 = 1000;
/// Sparsity key of the blocks of path constraint `i` is `PATH_KEY + i`.
const PATH_KEY: u64 = 100_000;

/// Initial time and final time (fixed, or free with bounds) of the phase.
pub(crate) struct TimeSpan {
    pub t0: f64,
    pub free_tf: bool,
    pub tf_bounds: Bounds,
    /// The final time of the initial guess (the fixed final time if not free).
    pub tf_guess: f64,
}

impl TimeSpan {
    pub fn of(phase: &Phase) -> TimeSpan {
        let (free_tf, tf_bounds) = match phase.tf {
            FinalTimeSpec::Fixed(t) => (false, Bounds::fixed(t)),
            FinalTimeSpec::Free { bounds, .. } => (true, bounds),
        };
        TimeSpan {
            t0: phase.t0,
            free_tf,
            tf_bounds,
            tf_guess: tf_bounds.clamp(phase.nominal_final_time()),
        }
    }

    /// Sizes and time information for the blocks.
    pub fn ctx(&self, dims: Dims) -> Ctx {
        Ctx {
            nx: dims.nx,
            nu: dims.nu,
            np: dims.np,
            t0: self.t0,
            duration: if self.free_tf {
                None
            } else {
                Some(self.tf_guess - self.t0)
            },
        }
    }
}

/// The collocation points of a mesh under a scheme: the mesh nodes and, between them, the
/// scheme's interior points.
pub(crate) struct Grid {
    pub points: Vec<PointInfo>,
    /// Mesh node of each point (`None`: interior point).
    pub node_of: Vec<Option<usize>>,
    /// Collocation-point indices of each mesh interval (both mesh nodes included).
    pub intervals: Vec<RangeInclusive<usize>>,
    /// Normalised length of each mesh interval.
    pub dtau: Vec<f64>,
}

impl Grid {
    pub fn new(scheme: &dyn CollocationScheme, mesh: &Mesh, time: &TimeSpan) -> Grid {
        let nodes = mesh.nodes();
        let n_int = mesh.n_intervals();
        let mut taus = vec![];
        let mut node_of = vec![];
        let mut intervals = vec![];
        for k in 0..=n_int {
            let start = taus.len();
            taus.push(nodes[k]);
            node_of.push(Some(k));
            if k < n_int {
                for tau in scheme.interior_points(nodes[k], nodes[k + 1]) {
                    taus.push(tau);
                    node_of.push(None);
                }
                // ends at node k + 1, the next point
                intervals.push(start..=taus.len());
            }
        }
        let points = taus
            .iter()
            .zip(&node_of)
            .enumerate()
            .map(|(index, (&tau, &node))| PointInfo {
                index,
                node,
                tau,
                time: time.t0 + tau * (time.tf_guess - time.t0),
                probe: false,
            })
            .collect();
        Grid {
            points,
            node_of,
            intervals,
            dtau: (0..n_int).map(|k| nodes[k + 1] - nodes[k]).collect(),
        }
    }

    /// Number of mesh nodes.
    pub fn n_nodes(&self) -> usize {
        self.intervals.len() + 1
    }

    /// Quadrature weights of all collocation points (in normalised time).
    pub fn quadrature(&self, scheme: &dyn CollocationScheme) -> Vec<f64> {
        let mut w = vec![0.0; self.points.len()];
        for (iv, &dtau) in self.intervals.iter().zip(&self.dtau) {
            scheme.add_quadrature_weights(dtau, &mut w[iv.clone()]);
        }
        w
    }
}

/// Layout of the NLP variables: `(x, u)` of every collocation point, then the static
/// parameters, then `tf` when it is free.
pub(crate) struct Layout {
    pub nx: usize,
    pub nu: usize,
    pub np: usize,
    /// Number of collocation points.
    pub npts: usize,
    /// Variables per point (`nx + nu`).
    pub stride: usize,
    /// Index of the first static parameter.
    pub p_base: usize,
    /// Index of `tf` (meaningful when `free_tf`).
    pub tf_idx: usize,
    pub free_tf: bool,
    /// Number of NLP variables.
    pub n: usize,
}

impl Layout {
    pub fn new(dims: Dims, npts: usize, free_tf: bool) -> Layout {
        let Dims { nx, nu, np } = dims;
        let stride = nx + nu;
        let p_base = npts * stride;
        Layout {
            nx,
            nu,
            np,
            npts,
            stride,
            p_base,
            tf_idx: p_base + np,
            free_tf,
            n: p_base + np + usize::from(free_tf),
        }
    }

    /// NLP index of state/control column `j` (states first) at point `k`.
    pub fn var(&self, k: usize, j: usize) -> usize {
        k * self.stride + j
    }

    /// Local inputs of a block over the points `pts`: their `(x, u)`, then `p`, then `tf`.
    pub fn gather(&self, pts: &[usize]) -> Vec<usize> {
        let mut v = vec![];
        for &k in pts {
            v.extend(k * self.stride..(k + 1) * self.stride);
        }
        v.extend(self.p_base..self.p_base + self.np);
        if self.free_tf {
            v.push(self.tf_idx);
        }
        v
    }
}

/// Physical bounds and initial guess of every NLP variable.
pub(crate) struct Variables {
    pub lb: Vec<f64>,
    pub ub: Vec<f64>,
    pub guess: Vec<f64>,
}

impl Variables {
    pub fn new(phase: &Phase, grid: &Grid, layout: &Layout, time: &TimeSpan) -> Result<Variables> {
        let n = layout.n;
        let mut v = Variables {
            lb: vec![f64::NEG_INFINITY; n],
            ub: vec![f64::INFINITY; n],
            guess: vec![0.0; n],
        };
        v.set_points(phase, grid, layout)?;
        for (i, info) in phase.params.iter().enumerate() {
            let idx = layout.p_base + i;
            v.lb[idx] = info.bounds.lower;
            v.ub[idx] = info.bounds.upper;
            v.guess[idx] = info
                .bounds
                .clamp(phase.guess.value(Var::Param(i), 0.0).unwrap_or(info.guess));
        }
        if time.free_tf {
            v.lb[layout.tf_idx] = time.tf_bounds.lower;
            v.ub[layout.tf_idx] = time.tf_bounds.upper;
            v.guess[layout.tf_idx] = time.tf_guess;
        }
        Ok(v)
    }

    /// States and controls at every point: path bounds, initial/final bounds at the first/last
    /// point, stance masks (masked controls fixed to 0 outside stance), guess.
    fn set_points(&mut self, phase: &Phase, grid: &Grid, layout: &Layout) -> Result<()> {
        let nx = layout.nx;
        let npts = layout.npts;
        let times: Vec<f64> = grid.points.iter().map(|p| p.time).collect();
        let stance: Vec<(usize, Vec<bool>)> = phase
            .masks
            .iter()
            .map(|m| {
                m.at_points(&grid.node_of, &times, grid.n_nodes())
                    .map(|s| m.controls.iter().map(|&c| (c, s.clone())).collect::<Vec<_>>())
            })
            .collect::<Result<Vec<_>>>()?
            .into_iter()
            .flatten()
            .collect();
        for (k, pt) in grid.points.iter().enumerate() {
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
                let idx = layout.var(k, j);
                self.lb[idx] = b.lower;
                self.ub[idx] = b.upper;
                self.guess[idx] = b.clamp(
                    phase
                        .guess
                        .value(var, pt.time)
                        .unwrap_or_else(|| info.bounds.default_guess()),
                );
            }
        }
        Ok(())
    }
}

/// Scale of every NLP variable (`physical = scaled · scale`), from the phase's scaling mode
/// (explicit scales win); a free `tf` is scaled by the guessed duration.
pub(crate) fn variable_scales(phase: &Phase, guess: &[f64], layout: &Layout, time: &TimeSpan) -> Vec<f64> {
    let var_scale = |info: &VarInfo, cols: &mut dyn Iterator<Item = f64>| -> f64 {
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
    let mut scales = vec![1.0; layout.n];
    for (j, info) in phase.states.iter().chain(&phase.controls).enumerate() {
        let s = var_scale(info, &mut (0..layout.npts).map(|k| guess[layout.var(k, j)]));
        for k in 0..layout.npts {
            scales[layout.var(k, j)] = s;
        }
    }
    for (i, info) in phase.params.iter().enumerate() {
        let idx = layout.p_base + i;
        scales[idx] = var_scale(info, &mut std::iter::once(guess[idx]));
    }
    if time.free_tf && phase.scaling != ScalingMode::None {
        scales[layout.tf_idx] = (time.tf_guess - time.t0).abs().max(1e-12);
    }
    scales
}

/// The blocks of the NLP under construction, with the constraint rows' bounds and names.
pub(crate) struct NlpBlocks<'a> {
    scales: &'a [f64],
    pub specs: Vec<BlockSpec>,
    pub gl: Vec<f64>,
    pub gu: Vec<f64>,
    pub rows: Vec<(String, Range<usize>)>,
}

impl<'a> NlpBlocks<'a> {
    pub fn new(scales: &'a [f64]) -> Self {
        NlpBlocks {
            scales,
            specs: vec![],
            gl: vec![],
            gu: vec![],
            rows: vec![],
        }
    }

    /// Scales of a block's local inputs.
    pub fn scales_of(&self, vars: &[usize]) -> Vec<f64> {
        vars.iter().map(|&i| self.scales[i]).collect()
    }

    /// Number of constraint rows so far.
    pub fn n_rows(&self) -> usize {
        self.gl.len()
    }

    /// A constraint block with rows `lo ≤ f ≤ hi`.
    pub fn constraint(&mut self, f: Box<dyn ErasedBlock>, vars: Vec<usize>, lo: &[f64], hi: &[f64], key: Option<u64>) {
        let r0 = self.gl.len();
        self.gl.extend_from_slice(lo);
        self.gu.extend_from_slice(hi);
        self.specs.push(BlockSpec {
            f,
            vars,
            row0: Some(r0),
            key,
        });
    }

    /// An objective term.
    pub fn objective(&mut self, f: Box<dyn ErasedBlock>, vars: Vec<usize>, key: Option<u64>) {
        self.specs.push(BlockSpec {
            f,
            vars,
            row0: None,
            key,
        });
    }

    /// Name the constraint rows added since row `start`.
    pub fn name_rows(&mut self, name: String, start: usize) {
        self.rows.push((name, start..self.gl.len()));
    }
}

/// The scheme's defect block of every mesh interval (rows named "defects").
pub(crate) fn add_defects(
    nlp: &mut NlpBlocks<'_>,
    scheme: &dyn CollocationScheme,
    grid: &Grid,
    layout: &Layout,
    ctx: &Ctx,
    dynamics: &Arc<dyn ErasedPoint>,
) {
    let start = nlp.n_rows();
    let state_vars: Vec<usize> = (0..layout.nx).map(|j| layout.var(0, j)).collect();
    let xscale = nlp.scales_of(&state_vars);
    for (iv, &dtau) in grid.intervals.iter().zip(&grid.dtau) {
        let pts: Vec<usize> = iv.clone().collect();
        let vars = layout.gather(&pts);
        let defect = scheme.defect(Interval {
            ctx,
            f: dynamics,
            points: &grid.points[iv.clone()],
            dtau,
            scales: nlp.scales_of(&vars),
            xscale: &xscale,
        });
        let zeros = vec![0.0; defect.n_rows];
        nlp.constraint(defect.block, vars, &zeros, &zeros, Some(DEFECT_KEY));
    }
    nlp.name_rows("defects".into(), start);
}

/// Every path constraint at all collocation points or at the mesh nodes only (rows
/// "path:<name>").
pub(crate) fn add_path_constraints(nlp: &mut NlpBlocks<'_>, phase: &Phase, grid: &Grid, layout: &Layout, ctx: &Ctx) {
    for (ci, c) in phase.path.iter().enumerate() {
        let start = nlp.n_rows();
        let mult: Vec<f64> = c.scales.iter().map(|s| 1.0 / s).collect();
        let lo: Vec<f64> = c.lower.iter().zip(&c.scales).map(|(v, s)| v / s).collect();
        let hi: Vec<f64> = c.upper.iter().zip(&c.scales).map(|(v, s)| v / s).collect();
        for (k, pt) in grid.points.iter().enumerate() {
            if c.at == ConstraintPoints::MeshNodes && pt.node.is_none() {
                continue;
            }
            let vars = layout.gather(&[k]);
            let f = PathTerm {
                ctx: ctx.clone(),
                f: c.f.clone(),
                pt: *pt,
                mult: mult.clone(),
                scales: nlp.scales_of(&vars),
            };
            nlp.constraint(Box::new(f), vars, &lo, &hi, Some(PATH_KEY + ci as u64));
        }
        nlp.name_rows(format!("path:{}", c.name), start);
    }
}

/// Every endpoint constraint (rows "endpoint:<name>").
pub(crate) fn add_endpoint_constraints(nlp: &mut NlpBlocks<'_>, phase: &Phase, layout: &Layout, ctx: &Ctx) {
    for c in &phase.endpoint {
        let start = nlp.n_rows();
        let mult: Vec<f64> = c.scales.iter().map(|s| 1.0 / s).collect();
        let lo: Vec<f64> = c.lower.iter().zip(&c.scales).map(|(v, s)| v / s).collect();
        let hi: Vec<f64> = c.upper.iter().zip(&c.scales).map(|(v, s)| v / s).collect();
        let vars = layout.gather(&[0, layout.npts - 1]);
        let f = EndpointTerm {
            ctx: ctx.clone(),
            f: c.f.clone(),
            mult,
            scales: nlp.scales_of(&vars),
        };
        nlp.constraint(Box::new(f), vars, &lo, &hi, None);
        nlp.name_rows(format!("endpoint:{}", c.name), start);
    }
}

/// The objective: integral goals by the scheme's quadrature (`weights`, one per collocation
/// point), endpoint (Mayer) goals once; each multiplied by `weight / scale`.
pub(crate) fn add_goals(
    nlp: &mut NlpBlocks<'_>,
    phase: &Phase,
    weights: &[f64],
    grid: &Grid,
    layout: &Layout,
    ctx: &Ctx,
) {
    for (gi, g) in phase.goals.iter().enumerate() {
        if g.weight == 0.0 {
            continue;
        }
        let c = g.weight / g.scale;
        match &g.kind {
            GoalKind::Integral(f) => {
                for (k, pt) in grid.points.iter().enumerate() {
                    let vars = layout.gather(&[k]);
                    let t = IntegralTerm {
                        ctx: ctx.clone(),
                        f: Arc::clone(f),
                        pt: *pt,
                        coef: c * weights[k],
                        scales: nlp.scales_of(&vars),
                    };
                    nlp.objective(Box::new(t), vars, Some(GOAL_KEY + gi as u64));
                }
            }
            GoalKind::Endpoint(f) => {
                let vars = layout.gather(&[0, layout.npts - 1]);
                let t = EndpointTerm {
                    ctx: ctx.clone(),
                    f: Arc::clone(f),
                    mult: vec![c],
                    scales: nlp.scales_of(&vars),
                };
                nlp.objective(Box::new(t), vars, None);
            }
        }
    }
}
