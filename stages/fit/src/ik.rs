//! Inverse kinematics with OpenSim `InverseKinematicsSolver` semantics.
//!
//! Per frame, minimise (Simbody `Assembler` goals, summed):
//!
//! ```text
//! f(q) = Σ_i w_i |p_i(q) − e_i|² / (2 Σ_i w_i)   (markers present in the frame; NaN dropped)
//!      + Σ_c w_c (q_c − r_c)² / 2                (coordinate tasks; Simbody `QValue`)
//! ```
//!
//! with the marker weights used as given (not squared; Simbody `Markers::calcGoal`), subject to
//! the ranges of clamped coordinates (`Assembler::restrictQ`), locked coordinates held at their
//! defaults and coupled coordinates following their couplers (body's dependent coordinates).
//! The solver is a projected Levenberg–Marquardt on the stacked weighted residuals with body's
//! analytic marker Jacobian (compact per marker: only the coordinates of its chain; `JᵀJ` and
//! `Jᵀr` accumulated marker by marker): variables at a bound whose gradient pushes outward are
//! frozen, the rest take a damped Gauss–Newton step, and the result is projected onto the box.
//! A trial is solved in fixed blocks of frames ([`IkOptions::block_frames`]): a block's first
//! frame starts from the model's default pose (OpenSim `assemble`), later frames from the
//! previous solutions (`track`, extrapolated). Blocks run on [`IkOptions::threads`] threads with
//! results independent of the thread count.

use crate::error::{FitError, Result};
use gaitlab_body::{forward_kinematics, marker_jacobian, marker_positions, ChainJacobian, CoordKind, Model, Workspace};
use nalgebra::{DMatrix, DVector, Vector3};
use std::path::Path;

/// Marker trajectories: `xyz[frame][marker]` in metres (NaN = missing), with the file's times.
#[derive(Debug, Clone, PartialEq)]
pub struct MarkerFrames {
    pub times: Vec<f64>,
    pub names: Vec<String>,
    pub xyz: Vec<Vec<Vector3<f64>>>,
    /// Where the data came from (for error messages).
    pub source: std::path::PathBuf,
}

impl MarkerFrames {
    /// Read a `.trc` file (any length unit; converted to metres; the file's own times kept).
    pub fn read_trc(path: &Path) -> Result<Self> {
        let trc = gaitlab_opensim::trc::read_trc_file(path).map_err(|e| FitError::io(path, e))?;
        let md = &trc.markers;
        let nm = md.labels.len();
        let xyz = (0..md.n_frames)
            .map(|f| (0..nm).map(|k| Vector3::from(md.get(f, k))).collect())
            .collect();
        Ok(MarkerFrames {
            times: trc.times_s.clone(),
            names: md.labels.clone(),
            xyz,
            source: path.to_path_buf(),
        })
    }
    /// Index of a marker by name.
    pub fn index_of(&self, name: &str) -> Option<usize> {
        self.names.iter().position(|n| n == name)
    }
    /// Nearest frame to `t`.
    pub fn nearest_frame(&self, t: f64) -> usize {
        let mut best = 0;
        for (i, &ti) in self.times.iter().enumerate() {
            if (ti - t).abs() < (self.times[best] - t).abs() {
                best = i;
            }
        }
        best
    }
    /// Frames `[first, last]` (inclusive) nearest to the ends of `range`; an error naming the
    /// file when the range does not overlap the data. Ends beyond the data are clamped (as
    /// OpenSim does).
    pub fn frame_range(&self, range: [f64; 2]) -> Result<(usize, usize)> {
        let (t0, t1) = (self.times[0], *self.times.last().unwrap());
        let half = if self.times.len() > 1 {
            0.5 * (t1 - t0) / (self.times.len() - 1) as f64
        } else {
            0.0
        };
        if !(range[0] <= range[1]) || range[0] > t1 + half || range[1] < t0 - half {
            return Err(FitError::TimeRange {
                file: self.source.clone(),
                requested: range,
                available: [t0, t1],
            });
        }
        Ok((
            self.nearest_frame(range[0].max(t0)),
            self.nearest_frame(range[1].min(t1)),
        ))
    }
}

/// A marker task: model marker name and weight.
#[derive(Debug, Clone, PartialEq)]
pub struct MarkerTask {
    pub name: String,
    pub weight: f64,
}

/// Target of a coordinate task (model units: rad or m).
#[derive(Debug, Clone, PartialEq)]
pub enum CoordinateTarget {
    /// The coordinate's default value.
    Default,
    /// A fixed value.
    Value(f64),
    /// One value per solved frame.
    Trajectory(Vec<f64>),
}

/// A coordinate task.
#[derive(Debug, Clone, PartialEq)]
pub struct CoordinateTask {
    pub name: String,
    pub weight: f64,
    pub target: CoordinateTarget,
}

/// Solver settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IkOptions {
    /// Stop when the step is below this (rad or m, infinity norm).
    pub step_tolerance: f64,
    /// Stop when the relative objective decrease is below this.
    pub objective_tolerance: f64,
    pub max_iterations: usize,
    /// The minimiser.
    pub method: IkMethod,
    /// Threads of [`inverse_kinematics`] (0: all cores). The results do not depend on it.
    pub threads: usize,
    /// [`inverse_kinematics`] solves the frames in blocks of about this many (evenly sized,
    /// from the frame count alone); each block's first frame starts from the fixed start (the
    /// default pose or `q0`), its second from the first's solution and the others from the
    /// previous solution extrapolated at the last step's velocity (`2 q₋₁ − q₋₂`). The blocks
    /// are what the threads share, so the results do not depend on the thread count. 0: one
    /// block.
    pub block_frames: usize,
}

/// How a frame is minimised.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum IkMethod {
    /// Projected Levenberg–Marquardt to the optimum (default): the lowest objective.
    LevenbergMarquardt,
    /// OpenSim's own minimiser, Simbody's `Assembler`: L-BFGS-B (v2.1, memory 50, `factr`
    /// 1e7, Simbody's scaled projected-gradient test with `pgtol` = `accuracy`) when a
    /// coordinate is clamped, else Simbody's L-BFGS (memory 50, its scaled gradient test
    /// with `eps` = `accuracy`). It stops early along directions the weights make flat: use
    /// it to reproduce OpenSim's numbers, not for the best fit. (With coupler constraints
    /// Simbody uses Ipopt instead; here the couplers are eliminated and L-BFGS(-B) used.)
    OpensimAssembler { accuracy: f64 },
}

impl Default for IkOptions {
    fn default() -> Self {
        IkOptions {
            step_tolerance: 1e-10,
            objective_tolerance: 1e-14,
            max_iterations: 200,
            method: IkMethod::LevenbergMarquardt,
            threads: 1,
            block_frames: 60,
        }
    }
}

/// A prepared IK problem for one model and task set. `Sync`: share it across threads and give
/// each thread its own [`IkScratch`].
#[derive(Debug, Clone)]
pub struct IkSolver<'m> {
    model: &'m Model,
    /// Task markers: model marker index and weight.
    markers: Vec<(usize, f64)>,
    marker_names: Vec<String>,
    /// Coordinate tasks on generalised coordinates: (dof, weight, task index).
    coords: Vec<(usize, f64, usize)>,
    lo: Vec<f64>,
    hi: Vec<f64>,
    opts: IkOptions,
    /// Per task marker: its body, offset and compact Jacobian chain.
    chains: Vec<(Option<usize>, Vector3<f64>, ChainJacobian)>,
}

/// Per-thread scratch of an [`IkSolver`].
#[derive(Debug, Clone)]
pub struct IkScratch {
    ws: Workspace<f64>,
    jac: DMatrix<f64>,
    pos: Vec<Vector3<f64>>,
    r: DVector<f64>,
    jr: DMatrix<f64>,
    q_try: Vec<f64>,
    // --- the Levenberg–Marquardt path (compact normal equations)
    /// Per task marker: weight factor `w / (2 Σw)` of this frame (0 when missing), ground
    /// position and residual `p − e` at the last evaluation.
    cw: Vec<f64>,
    tpos: Vec<Vector3<f64>>,
    d: Vec<Vector3<f64>>,
    /// One marker's compact Jacobian.
    jb: Vec<Vector3<f64>>,
    /// Gauss–Newton matrix (n × n, row-major) and gradient of `f`'s half.
    h: Vec<f64>,
    g: Vec<f64>,
    /// Free variables, the damped system (factored in place) and its solution.
    idx: Vec<usize>,
    a: Vec<f64>,
    b: Vec<f64>,
}

/// Outcome of one frame.
#[derive(Debug, Clone, PartialEq)]
pub struct FrameFit {
    /// Objective at the solution.
    pub objective: f64,
    /// Distance per task marker (m); NaN where the marker is missing.
    pub marker_error: Vec<f64>,
    /// Sum of squared marker errors (m²), RMS and max over present markers (m).
    pub total_squared: f64,
    pub rms: f64,
    pub max: f64,
    /// Index (into the task markers) of the worst marker.
    pub worst: Option<usize>,
    pub iterations: usize,
}

impl<'m> IkSolver<'m> {
    /// Build the problem. Errors name the missing marker / coordinate.
    pub fn new(
        model: &'m Model,
        markers: &[MarkerTask],
        coords: &[CoordinateTask],
        opts: IkOptions,
    ) -> std::result::Result<Self, String> {
        let mut mk = vec![];
        let mut names = vec![];
        for t in markers {
            if t.weight <= 0.0 {
                continue;
            }
            let i = model
                .marker_index(&t.name)
                .ok_or_else(|| format!("marker '{}' is not in model '{}'", t.name, model.name()))?;
            mk.push((i, t.weight));
            names.push(t.name.clone());
        }
        let mut cs = vec![];
        for (k, c) in coords.iter().enumerate() {
            let ci = model
                .coordinate_index(&c.name)
                .ok_or_else(|| format!("coordinate '{}' is not in model '{}'", c.name, model.name()))?;
            if let CoordKind::Free(g) = model.coordinate(ci).kind {
                if c.weight > 0.0 {
                    cs.push((g, c.weight, k));
                }
            }
        }
        let n = model.ndof();
        let mut lo = vec![f64::NEG_INFINITY; n];
        let mut hi = vec![f64::INFINITY; n];
        for g in 0..n {
            let c = model.coordinate(model.gen_coordinate(g));
            if c.def.clamped {
                lo[g] = c.def.range[0];
                hi[g] = c.def.range[1];
            }
        }
        let chains = mk
            .iter()
            .map(|&(i, _)| {
                let m = model.marker(i);
                (m.body, m.offset, ChainJacobian::new(model, m.body))
            })
            .collect();
        Ok(IkSolver {
            chains,
            model,
            markers: mk,
            marker_names: names,
            coords: cs,
            lo,
            hi,
            opts,
        })
    }

    /// The model.
    pub fn model(&self) -> &Model {
        self.model
    }
    /// Names of the task markers, in task order.
    pub fn marker_names(&self) -> &[String] {
        &self.marker_names
    }
    /// Fresh scratch.
    pub fn scratch(&self) -> IkScratch {
        let n = self.model.ndof();
        let nr = 3 * self.markers.len() + self.coords.len();
        IkScratch {
            ws: Workspace::new(self.model),
            jac: DMatrix::zeros(3 * self.model.n_markers(), n),
            pos: vec![Vector3::zeros(); self.model.n_markers()],
            r: DVector::zeros(nr),
            jr: DMatrix::zeros(nr, n),
            q_try: vec![0.0; n],
            cw: vec![0.0; self.markers.len()],
            tpos: vec![Vector3::zeros(); self.markers.len()],
            d: vec![Vector3::zeros(); self.markers.len()],
            jb: vec![Vector3::zeros(); self.chains.iter().map(|c| c.2.dofs.len()).max().unwrap_or(0)],
            h: vec![0.0; n * n],
            g: vec![0.0; n],
            idx: Vec::with_capacity(n),
            a: vec![0.0; n * n],
            b: vec![0.0; n],
        }
    }

    /// Project onto the bounds.
    pub fn clamp(&self, q: &mut [f64]) {
        for g in 0..q.len() {
            q[g] = q[g].clamp(self.lo[g], self.hi[g]);
        }
    }

    /// Objective and (optionally) residuals/Jacobian at q. `targets[i]` is the experimental
    /// position of task marker i (NaN = missing); `coord_targets[k]` the target of coordinate
    /// task k (indexed like the task list given to `new`).
    fn eval(&self, s: &mut IkScratch, q: &[f64], targets: &[Vector3<f64>], coord_targets: &[f64], jac: bool) -> f64 {
        forward_kinematics(self.model, &mut s.ws, q);
        marker_positions(self.model, &s.ws, &mut s.pos);
        if jac {
            marker_jacobian(self.model, &s.ws, &mut s.jac);
            s.jr.fill(0.0);
        }
        let wtot: f64 = self
            .markers
            .iter()
            .zip(targets)
            .filter(|(_, e)| e.x.is_finite() && e.y.is_finite() && e.z.is_finite())
            .map(|((_, w), _)| *w)
            .sum();
        let mut f = 0.0;
        for (t, (&(mi, w), e)) in self.markers.iter().zip(targets).enumerate() {
            let present = e.x.is_finite() && e.y.is_finite() && e.z.is_finite();
            if !present || wtot <= 0.0 {
                for k in 0..3 {
                    s.r[3 * t + k] = 0.0;
                }
                continue;
            }
            let sw = (w / (2.0 * wtot)).sqrt();
            let d = s.pos[mi] - e;
            for k in 0..3 {
                s.r[3 * t + k] = sw * d[k];
            }
            f += sw * sw * d.norm_squared();
            if jac {
                for k in 0..3 {
                    for g in 0..q.len() {
                        s.jr[(3 * t + k, g)] = sw * s.jac[(3 * mi + k, g)];
                    }
                }
            }
        }
        let base = 3 * self.markers.len();
        for (j, &(g, w, k)) in self.coords.iter().enumerate() {
            // Simbody QValue goal: (q - r)^2 / 2, times the task weight
            let sw = (0.5 * w).sqrt();
            let d = q[g] - coord_targets[k];
            s.r[base + j] = sw * d;
            f += 0.5 * w * d * d;
            if jac {
                s.jr[(base + j, g)] = sw;
            }
        }
        f
    }

    /// Solve one frame in place (q: generalised coordinates, warm start on entry).
    pub fn solve(&self, s: &mut IkScratch, q: &mut [f64], targets: &[Vector3<f64>], coord_targets: &[f64]) -> FrameFit {
        self.solve_n(s, q, targets, coord_targets, self.opts.max_iterations)
    }

    /// [`Self::solve`] with at most `max_iterations` Levenberg–Marquardt iterations.
    fn solve_n(
        &self,
        s: &mut IkScratch,
        q: &mut [f64],
        targets: &[Vector3<f64>],
        coord_targets: &[f64],
        max_iterations: usize,
    ) -> FrameFit {
        let n = q.len();
        self.clamp(q);
        if let IkMethod::OpensimAssembler { accuracy } = self.opts.method {
            let (f, it) = self.solve_like_simbody(s, q, targets, coord_targets, accuracy);
            return self.frame_fit(s, q, targets, coord_targets, f, it);
        }
        self.frame_weights(s, targets);
        let mut lambda = 1e-8;
        // the workspace holds the kinematics of q at the top of every iteration
        let mut f = self.eval_lm(s, q, targets, coord_targets);
        let mut it = 0;
        'outer: while it < max_iterations {
            it += 1;
            self.normal_equations(s, q, coord_targets);
            s.idx.clear();
            for k in 0..n {
                let at_lo = q[k] <= self.lo[k] && s.g[k] > 0.0;
                let at_hi = q[k] >= self.hi[k] && s.g[k] < 0.0;
                if !(at_lo || at_hi) {
                    s.idx.push(k);
                }
            }
            let nf = s.idx.len();
            let hmax = (0..n).map(|k| s.h[k * n + k]).fold(0.0f64, f64::max).max(1e-30);
            let mut accepted = false;
            let mut step_inf = 0.0;
            for _ in 0..30 {
                for i in 0..nf {
                    let ki = s.idx[i];
                    s.b[i] = -s.g[ki];
                    for j in 0..=i {
                        s.a[i * nf + j] = s.h[ki * n + s.idx[j]];
                    }
                    s.a[i * nf + i] += lambda * s.h[ki * n + ki] + 1e-12 * hmax;
                }
                if !cholesky_solve(&mut s.a[..nf * nf], &mut s.b[..nf], nf) {
                    lambda = (lambda * 10.0).max(1e-6);
                    continue;
                }
                s.q_try.copy_from_slice(q);
                for (i, &k) in s.idx.iter().enumerate() {
                    s.q_try[k] = (q[k] + s.b[i]).clamp(self.lo[k], self.hi[k]);
                }
                step_inf = (0..n).map(|k| (s.q_try[k] - q[k]).abs()).fold(0.0, f64::max);
                if step_inf < self.opts.step_tolerance {
                    // converged: the step is below the tolerance, take it unevaluated
                    q.copy_from_slice(&s.q_try);
                    break 'outer;
                }
                let qt = std::mem::take(&mut s.q_try);
                let ft = self.eval_lm(s, &qt, targets, coord_targets);
                s.q_try = qt;
                if ft.is_finite() && ft <= f {
                    let dec = f - ft;
                    q.copy_from_slice(&s.q_try);
                    f = ft;
                    lambda = (lambda * 0.2).max(1e-12);
                    accepted = true;
                    if dec <= self.opts.objective_tolerance * f.max(1e-300) && step_inf < 1e-6 {
                        step_inf = 0.0;
                    }
                    break;
                }
                lambda *= 10.0;
            }
            if !accepted || step_inf < self.opts.step_tolerance {
                break;
            }
        }
        let f = self.eval_lm(s, q, targets, coord_targets);
        self.frame_fit_lm(s, f, it)
    }

    /// This frame's marker weight factors `w / (2 Σw)` over the present markers (0: missing).
    fn frame_weights(&self, s: &mut IkScratch, targets: &[Vector3<f64>]) {
        let present = |e: &Vector3<f64>| e.x.is_finite() && e.y.is_finite() && e.z.is_finite();
        let wtot: f64 = self
            .markers
            .iter()
            .zip(targets)
            .filter(|(_, e)| present(e))
            .map(|((_, w), _)| *w)
            .sum();
        for (t, (&(_, w), e)) in self.markers.iter().zip(targets).enumerate() {
            s.cw[t] = if present(e) && wtot > 0.0 {
                w / (2.0 * wtot)
            } else {
                0.0
            };
        }
    }

    /// Objective at q (kinematics left in the workspace, marker residuals in `s.d`).
    fn eval_lm(&self, s: &mut IkScratch, q: &[f64], targets: &[Vector3<f64>], coord_targets: &[f64]) -> f64 {
        forward_kinematics(self.model, &mut s.ws, q);
        let mut f = 0.0;
        for (t, (b, off, _)) in self.chains.iter().enumerate() {
            let p = s.ws.point_in_ground(*b, off);
            s.tpos[t] = p;
            if s.cw[t] > 0.0 {
                let d = p - targets[t];
                s.d[t] = d;
                f += s.cw[t] * d.norm_squared();
            } else {
                s.d[t] = Vector3::zeros();
            }
        }
        for &(g, w, k) in &self.coords {
            // Simbody QValue goal: (q - r)^2 / 2, times the task weight
            let d = q[g] - coord_targets[k];
            f += 0.5 * w * d * d;
        }
        f
    }

    /// Gauss–Newton matrix `JᵀJ` and gradient `Jᵀr` of the stacked weighted residuals at the
    /// point of the last [`Self::eval_lm`] (q), from each marker's compact chain Jacobian.
    fn normal_equations(&self, s: &mut IkScratch, q: &[f64], coord_targets: &[f64]) {
        let n = q.len();
        s.h.fill(0.0);
        s.g.fill(0.0);
        for (t, (_, _, chain)) in self.chains.iter().enumerate() {
            let c = s.cw[t];
            if c <= 0.0 {
                continue;
            }
            chain.eval(&s.ws, &s.tpos[t], &mut s.jb);
            let dofs = &chain.dofs;
            let d = s.d[t];
            for (a, &da) in dofs.iter().enumerate() {
                let ja = c * s.jb[a];
                s.g[da] += ja.dot(&d);
                let row = &mut s.h[da * n..da * n + n];
                for (b, &db) in dofs.iter().enumerate().skip(a) {
                    row[db] += ja.dot(&s.jb[b]);
                }
            }
        }
        for &(g, w, k) in &self.coords {
            s.h[g * n + g] += 0.5 * w;
            s.g[g] += 0.5 * w * (q[g] - coord_targets[k]);
        }
        // dofs are ascending: the upper triangle is filled; mirror it
        for i in 0..n {
            for j in 0..i {
                s.h[i * n + j] = s.h[j * n + i];
            }
        }
    }

    /// Marker errors of the frame [`Self::eval_lm`] last evaluated.
    fn frame_fit_lm(&self, s: &IkScratch, f: f64, it: usize) -> FrameFit {
        let mut err = vec![f64::NAN; self.markers.len()];
        let (mut tot, mut mx, mut cnt, mut worst) = (0.0, 0.0, 0usize, None);
        for t in 0..self.markers.len() {
            if s.cw[t] > 0.0 {
                let d = s.d[t].norm();
                err[t] = d;
                tot += d * d;
                cnt += 1;
                if d >= mx {
                    mx = d;
                    worst = Some(t);
                }
            }
        }
        let rms = if cnt > 0 { (tot / cnt as f64).sqrt() } else { f64::NAN };
        FrameFit {
            objective: f,
            marker_error: err,
            total_squared: tot,
            rms,
            max: if cnt > 0 { mx } else { f64::NAN },
            worst,
            iterations: it,
        }
    }

    /// Simbody `Assembler::assemble` on this frame's goals (see [`IkMethod::OpensimAssembler`]):
    /// returns the objective and the iterations.
    fn solve_like_simbody(
        &self,
        s: &mut IkScratch,
        q: &mut [f64],
        targets: &[Vector3<f64>],
        coord_targets: &[f64],
        accuracy: f64,
    ) -> (f64, usize) {
        let mut fg = |x: &[f64], g: &mut [f64]| {
            let f = self.eval(s, x, targets, coord_targets, true);
            // f = |r|^2: gradient 2 J^T r
            for (k, gk) in g.iter_mut().enumerate() {
                *gk = 2.0 * s.jr.column(k).dot(&s.r);
            }
            f
        };
        let bounded = self.lo.iter().chain(&self.hi).any(|v| v.is_finite());
        if bounded {
            let opts = crate::lbfgsb::Options {
                m: 50,
                factr: 1e7,
                pgtol: accuracy,
                max_iterations: 3000,
            };
            let rep = crate::lbfgsb::minimize(q, &self.lo, &self.hi, &opts, &mut fg);
            (rep.f, rep.iterations)
        } else {
            let opts = crate::lbfgs::Options {
                m: 50,
                eps: accuracy,
                ..crate::lbfgs::Options::default()
            };
            let rep = crate::lbfgs::minimize(q, &opts, &mut fg);
            (rep.f, rep.iterations)
        }
    }

    /// Marker errors of the solved frame.
    fn frame_fit(
        &self,
        s: &mut IkScratch,
        q: &[f64],
        targets: &[Vector3<f64>],
        coord_targets: &[f64],
        f: f64,
        it: usize,
    ) -> FrameFit {
        self.eval(s, q, targets, coord_targets, false);
        let mut err = vec![f64::NAN; self.markers.len()];
        let (mut tot, mut mx, mut cnt, mut worst) = (0.0, 0.0, 0usize, None);
        for (t, (&(mi, _), e)) in self.markers.iter().zip(targets).enumerate() {
            if e.x.is_finite() && e.y.is_finite() && e.z.is_finite() {
                let d = (s.pos[mi] - e).norm();
                err[t] = d;
                tot += d * d;
                cnt += 1;
                if d >= mx {
                    mx = d;
                    worst = Some(t);
                }
            }
        }
        let rms = if cnt > 0 { (tot / cnt as f64).sqrt() } else { f64::NAN };
        FrameFit {
            objective: f,
            marker_error: err,
            total_squared: tot,
            rms,
            max: if cnt > 0 { mx } else { f64::NAN },
            worst,
            iterations: it,
        }
    }

    /// Model-coordinate values (all coordinates, locked and coupled included) for q.
    pub fn all_coordinates(&self, s: &mut IkScratch, q: &[f64]) -> Vec<f64> {
        forward_kinematics(self.model, &mut s.ws, q);
        s.ws.cq.clone()
    }

    /// Experimental positions of the task markers in one frame of `data` (NaN where the
    /// file lacks the marker's values).
    pub fn frame_targets(&self, data: &MarkerFrames, cols: &[usize], frame: usize) -> Vec<Vector3<f64>> {
        cols.iter().map(|&c| data.xyz[frame][c]).collect()
    }
}

/// `Σ x_k y_k` with four partial sums (the factorisation's inner loop; no bounds checks in the
/// loop).
#[inline]
fn dot4(x: &[f64], y: &[f64]) -> f64 {
    let n = x.len().min(y.len());
    let (x, y) = (&x[..n], &y[..n]);
    let mut acc = [0.0f64; 4];
    let mut xc = x.chunks_exact(4);
    let mut yc = y.chunks_exact(4);
    for (u, v) in (&mut xc).zip(&mut yc) {
        for k in 0..4 {
            acc[k] += u[k] * v[k];
        }
    }
    let mut tail = 0.0;
    for (u, v) in xc.remainder().iter().zip(yc.remainder()) {
        tail += u * v;
    }
    (acc[0] + acc[1]) + (acc[2] + acc[3]) + tail
}

/// Solve `a x = b` in place for symmetric positive definite `a` (n × n, row-major, lower
/// triangle read): Cholesky, `b` becomes x. False when a pivot is not positive.
fn cholesky_solve(a: &mut [f64], b: &mut [f64], n: usize) -> bool {
    assert!(a.len() >= n * n && b.len() >= n);
    for j in 0..n {
        let (done, rest) = a.split_at_mut(j * n);
        let _ = done;
        let (rowj, below) = rest.split_at_mut(n);
        let d = rowj[j] - dot4(&rowj[..j], &rowj[..j]);
        if !(d > 0.0) {
            return false;
        }
        let d = d.sqrt();
        rowj[j] = d;
        let lj = &rowj[..j];
        for rowi in below.chunks_exact_mut(n).take(n - j - 1) {
            rowi[j] = (rowi[j] - dot4(&rowi[..j], lj)) / d;
        }
    }
    for i in 0..n {
        let row = &a[i * n..i * n + i + 1];
        b[i] = (b[i] - dot4(&row[..i], &b[..i])) / row[i];
    }
    for i in (0..n).rev() {
        let mut v = b[i];
        for k in i + 1..n {
            v -= a[k * n + i] * b[k];
        }
        b[i] = v / a[i * n + i];
    }
    true
}

/// Result of IK over a trial.
#[derive(Debug, Clone, PartialEq)]
pub struct IkResult {
    pub times: Vec<f64>,
    /// All model coordinates, in model order (rad / m).
    pub coordinate_names: Vec<String>,
    /// `coordinates[frame][coordinate]`.
    pub coordinates: Vec<Vec<f64>>,
    /// Generalised coordinates per frame.
    pub q: Vec<Vec<f64>>,
    pub marker_names: Vec<String>,
    pub frames: Vec<FrameFit>,
}

impl IkResult {
    /// RMS over frames of the per-frame marker RMS, and the largest marker error of the trial.
    pub fn summary(&self) -> (f64, f64) {
        let n = self.frames.len().max(1) as f64;
        let rms = (self.frames.iter().map(|f| f.rms * f.rms).sum::<f64>() / n).sqrt();
        let mx = self.frames.iter().map(|f| f.max).fold(0.0, f64::max);
        (rms, mx)
    }
    /// Markers sorted by their mean error over the trial (worst first): (name, mean, max).
    pub fn worst_markers(&self) -> Vec<(String, f64, f64)> {
        let mut out = vec![];
        for (k, name) in self.marker_names.iter().enumerate() {
            let v: Vec<f64> = self
                .frames
                .iter()
                .map(|f| f.marker_error[k])
                .filter(|e| e.is_finite())
                .collect();
            if v.is_empty() {
                continue;
            }
            let mean = v.iter().sum::<f64>() / v.len() as f64;
            let mx = v.iter().cloned().fold(0.0, f64::max);
            out.push((name.clone(), mean, mx));
        }
        out.sort_by(|a, b| b.1.partial_cmp(&a.1).unwrap_or(std::cmp::Ordering::Equal));
        out
    }
}

/// Run IK on frames `[first, last]` of `data`. Task markers absent from the data are an error
/// naming the marker and the data file; markers absent in single frames (NaN) are dropped from
/// those frames only. `q0`: start of each block's first frame (None: the model's default pose).
pub fn inverse_kinematics(
    model: &Model,
    data: &MarkerFrames,
    markers: &[MarkerTask],
    coords: &[CoordinateTask],
    frames: (usize, usize),
    opts: IkOptions,
    q0: Option<&[f64]>,
) -> Result<IkResult> {
    let solver = IkSolver::new(model, markers, coords, opts).map_err(|e| FitError::data(&data.source, "model", e))?;
    let mut cols = vec![];
    for name in solver.marker_names() {
        let c = data.index_of(name).ok_or_else(|| {
            FitError::data(
                &data.source,
                name,
                "marker of the IK task set is not in the marker file",
            )
        })?;
        cols.push(c);
    }
    let start = match q0 {
        Some(q) => q.to_vec(),
        None => model.default_q(),
    };
    let n = frames.1 + 1 - frames.0;
    let blocks = frame_blocks(n, opts.block_frames);
    let threads = match opts.threads {
        0 => std::thread::available_parallelism().map_or(1, |t| t.get()),
        t => t,
    }
    .min(blocks.len())
    .max(1);
    // the targets of frame k of the range
    let inputs = |k: usize| {
        let targets = solver.frame_targets(data, &cols, frames.0 + k);
        let ct: Vec<f64> = coords
            .iter()
            .map(|c| match &c.target {
                CoordinateTarget::Default => model
                    .coordinate_index(&c.name)
                    .map_or(0.0, |i| model.coordinate(i).def.default_value),
                CoordinateTarget::Value(v) => *v,
                CoordinateTarget::Trajectory(v) => v.get(k).copied().unwrap_or(f64::NAN),
            })
            .collect();
        (targets, ct)
    };
    // solve frame k from q (in place), at most `max_it` iterations
    let solve_frame = |s: &mut IkScratch, q: &mut Vec<f64>, k: usize, max_it: usize| -> Result<FrameOut> {
        let (targets, ct) = inputs(k);
        let fit = solver.solve_n(s, q, &targets, &ct, max_it);
        if q.iter().any(|v| !v.is_finite()) {
            return Err(FitError::Numeric(format!(
                "IK diverged at t = {}",
                data.times[frames.0 + k]
            )));
        }
        // the solve leaves the kinematics of q in the workspace
        Ok((q.clone(), s.ws.cq.clone(), fit))
    };
    // The first frame of every block, in order (sequential): block 0's from the fixed start,
    // block b's tracked from block b-1's first frame through every TRACK_STRIDE-th frame in
    // between (TRACK_ITERATIONS iterations each) and then solved in full. Cold starts in the
    // middle of a trial can land in another local minimum (an arm at a bound); tracking keeps
    // the block starts in the basin the frame-to-frame warm start follows.
    let full = opts.max_iterations;
    let mut firsts: Vec<FrameOut> = Vec::with_capacity(blocks.len());
    // an error while tracking: reported after the blocks before it
    let mut track_err = None;
    {
        let mut s = solver.scratch();
        let mut q = start.clone();
        let mut track = || -> Result<()> {
            firsts.push(solve_frame(&mut s, &mut q, 0, full)?);
            for b in 1..blocks.len() {
                let (a, e) = (blocks[b - 1].0, blocks[b].0);
                let (mut f1, mut p1) = (a, firsts[b - 1].0.clone());
                let mut p2: Option<(usize, Vec<f64>)> = None;
                loop {
                    let f = (f1 + TRACK_STRIDE).min(e);
                    let mut q = p1.clone();
                    if let Some((f2, p2)) = &p2 {
                        let r = (f - f1) as f64 / (f1 - f2) as f64;
                        for g in 0..q.len() {
                            q[g] = p1[g] + r * (p1[g] - p2[g]);
                        }
                    }
                    if f == e {
                        firsts.push(solve_frame(&mut s, &mut q, f, full)?);
                        break;
                    }
                    solve_frame(&mut s, &mut q, f, TRACK_ITERATIONS)?;
                    p2 = Some((f1, std::mem::replace(&mut p1, q)));
                    f1 = f;
                }
            }
            Ok(())
        };
        if let Err(e) = track() {
            track_err = Some(e);
        }
    }
    let blocks = &blocks[..firsts.len()];
    // one block: frames k in [b0, b1) of the range, its first frame solved
    let solve_block = |s: &mut IkScratch, (b0, b1): (usize, usize), first: FrameOut| -> Result<Vec<FrameOut>> {
        let mut out: Vec<FrameOut> = Vec::with_capacity(b1 - b0);
        let mut q = first.0.clone();
        out.push(first);
        for k in b0 + 1..b1 {
            // warm start: the block's last solution extrapolated at its velocity
            if k >= b0 + 2 {
                let (q1, q2) = (&out[k - b0 - 1].0, &out[k - b0 - 2].0);
                for g in 0..q.len() {
                    q[g] = 2.0 * q1[g] - q2[g];
                }
            }
            out.push(solve_frame(s, &mut q, k, full)?);
        }
        Ok(out)
    };
    let mut solved: Vec<Option<Result<Vec<FrameOut>>>> = (0..blocks.len()).map(|_| None).collect();
    if threads == 1 {
        let mut s = solver.scratch();
        for (b, (&range, first)) in blocks.iter().zip(firsts).enumerate() {
            let r = solve_block(&mut s, range, first);
            let stop = r.is_err();
            solved[b] = Some(r);
            if stop {
                break;
            }
        }
    } else {
        let next = std::sync::atomic::AtomicUsize::new(0);
        let firsts: Vec<std::sync::Mutex<Option<FrameOut>>> =
            firsts.into_iter().map(|f| std::sync::Mutex::new(Some(f))).collect();
        let parts: Vec<Vec<(usize, Result<Vec<FrameOut>>)>> = std::thread::scope(|sc| {
            let handles: Vec<_> = (0..threads)
                .map(|_| {
                    sc.spawn(|| {
                        let mut s = solver.scratch();
                        let mut mine = vec![];
                        loop {
                            let b = next.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                            if b >= blocks.len() {
                                break;
                            }
                            let first = firsts[b].lock().expect("not poisoned").take().expect("taken once");
                            mine.push((b, solve_block(&mut s, blocks[b], first)));
                        }
                        mine
                    })
                })
                .collect();
            handles
                .into_iter()
                .map(|h| h.join().expect("IK thread panicked"))
                .collect()
        });
        for (b, r) in parts.into_iter().flatten() {
            solved[b] = Some(r);
        }
    }
    let mut res = IkResult {
        times: Vec::with_capacity(n),
        coordinate_names: (0..model.n_coordinates())
            .map(|c| model.coordinate(c).def.name.clone())
            .collect(),
        coordinates: Vec::with_capacity(n),
        q: Vec::with_capacity(n),
        marker_names: solver.marker_names().to_vec(),
        frames: Vec::with_capacity(n),
    };
    // blocks in order: the first error (earliest frame) wins
    for (b, r) in solved.into_iter().enumerate() {
        let block = r.expect("every block is solved unless an earlier one failed")?;
        for (k, (q, c, fit)) in block.into_iter().enumerate() {
            res.times.push(data.times[frames.0 + blocks[b].0 + k]);
            res.coordinates.push(c);
            res.q.push(q);
            res.frames.push(fit);
        }
    }
    match track_err {
        Some(e) => Err(e),
        None => Ok(res),
    }
}

/// One solved frame: generalised coordinates, all model coordinates, the fit.
type FrameOut = (Vec<f64>, Vec<f64>, FrameFit);

/// Block starts are tracked through every `TRACK_STRIDE`-th frame ...
const TRACK_STRIDE: usize = 4;
/// ... with this many iterations per tracked frame.
const TRACK_ITERATIONS: usize = 2;

/// `n` frames as blocks `[b0, b1)` of about `size` frames, evenly sized (the first `n % nb`
/// one longer); `size` 0: one block. Depends on `n` and `size` only.
pub fn frame_blocks(n: usize, size: usize) -> Vec<(usize, usize)> {
    if n == 0 {
        return vec![];
    }
    let nb = if size == 0 { 1 } else { n.div_ceil(size) };
    let (base, extra) = (n / nb, n % nb);
    let mut out = Vec::with_capacity(nb);
    let mut b0 = 0;
    for b in 0..nb {
        let len = base + usize::from(b < extra);
        out.push((b0, b0 + len));
        b0 += len;
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn blocks_depend_on_the_frame_count_only_and_cover_it() {
        assert_eq!(frame_blocks(238, 60), vec![(0, 60), (60, 120), (120, 179), (179, 238)]);
        assert_eq!(frame_blocks(5, 0), vec![(0, 5)]);
        assert_eq!(frame_blocks(5, 60), vec![(0, 5)]);
        assert_eq!(frame_blocks(0, 60), vec![]);
        for n in 1..200 {
            let b = frame_blocks(n, 17);
            assert_eq!(b[0].0, 0);
            assert_eq!(b.last().unwrap().1, n);
            assert!(b.windows(2).all(|w| w[0].1 == w[1].0));
            assert!(b.iter().all(|(a, e)| e > a && e - a <= 17));
        }
    }

    #[test]
    fn cholesky_solves_like_nalgebra() {
        for n in [1usize, 2, 5, 9, 29] {
            let m = DMatrix::from_fn(n + 3, n, |i, j| {
                ((i * 7 + j * 3) % 11) as f64 - 5.0 + if i == j { 3.0 } else { 0.0 }
            });
            let a = m.tr_mul(&m) + DMatrix::identity(n, n) * 1e-3;
            let rhs = DVector::from_fn(n, |i, _| i as f64 - 2.5);
            let want = a.clone().cholesky().unwrap().solve(&rhs);
            let mut buf: Vec<f64> = (0..n * n).map(|k| a[(k / n, k % n)]).collect();
            let mut x = rhs.as_slice().to_vec();
            assert!(cholesky_solve(&mut buf, &mut x, n));
            for i in 0..n {
                assert!((x[i] - want[i]).abs() <= 1e-9 * (1.0 + want[i].abs()), "n {n} i {i}");
            }
        }
        let mut neg = vec![1.0, 2.0, 2.0, 1.0];
        assert!(!cholesky_solve(&mut neg, &mut [1.0, 1.0], 2));
    }
}
