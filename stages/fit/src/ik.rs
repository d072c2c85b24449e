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
//! analytic marker Jacobian: variables at a bound whose gradient pushes outward are frozen, the
//! rest take a damped Gauss–Newton step, and the result is projected onto the box. The first
//! frame starts from the model's default pose (OpenSim `assemble`), later frames from the
//! previous solution (`track`).

use crate::error::{FitError, Result};
use gaitlab_body::{forward_kinematics, marker_jacobian, marker_positions, CoordKind, Model, Workspace};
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
        Ok(IkSolver {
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
        let n = q.len();
        self.clamp(q);
        if let IkMethod::OpensimAssembler { accuracy } = self.opts.method {
            let (f, it) = self.solve_like_simbody(s, q, targets, coord_targets, accuracy);
            return self.frame_fit(s, q, targets, coord_targets, f, it);
        }
        let mut lambda = 1e-8;
        let mut f = self.eval(s, q, targets, coord_targets, true);
        let mut it = 0;
        let mut free = vec![true; n];
        while it < self.opts.max_iterations {
            it += 1;
            // gradient and Gauss-Newton matrix of 0.5 |r|^2 (f = |r|^2)
            let g = s.jr.tr_mul(&s.r);
            let h = s.jr.tr_mul(&s.jr);
            for k in 0..n {
                let at_lo = q[k] <= self.lo[k] && g[k] > 0.0;
                let at_hi = q[k] >= self.hi[k] && g[k] < 0.0;
                free[k] = !(at_lo || at_hi);
            }
            let idx: Vec<usize> = (0..n).filter(|&k| free[k]).collect();
            let nf = idx.len();
            let hmax = (0..n).map(|k| h[(k, k)]).fold(0.0f64, f64::max).max(1e-30);
            let mut accepted = false;
            let mut step_inf = 0.0;
            for _ in 0..30 {
                let mut a = DMatrix::zeros(nf, nf);
                let mut b = DVector::zeros(nf);
                for (i, &ki) in idx.iter().enumerate() {
                    b[i] = -g[ki];
                    for (j, &kj) in idx.iter().enumerate() {
                        a[(i, j)] = h[(ki, kj)];
                    }
                    a[(i, i)] += lambda * h[(ki, ki)] + 1e-12 * hmax;
                }
                let dx = match a.clone().cholesky() {
                    Some(ch) => ch.solve(&b),
                    None => {
                        lambda = (lambda * 10.0).max(1e-6);
                        continue;
                    }
                };
                s.q_try.copy_from_slice(q);
                for (i, &k) in idx.iter().enumerate() {
                    s.q_try[k] = (q[k] + dx[i]).clamp(self.lo[k], self.hi[k]);
                }
                step_inf = (0..n).map(|k| (s.q_try[k] - q[k]).abs()).fold(0.0, f64::max);
                let qt = std::mem::take(&mut s.q_try);
                let ft = self.eval(s, &qt, targets, coord_targets, false);
                s.q_try = qt;
                if ft.is_finite() && ft <= f {
                    let dec = f - ft;
                    q.copy_from_slice(&s.q_try);
                    f = self.eval(s, q, targets, coord_targets, true);
                    lambda = (lambda * 0.2).max(1e-12);
                    accepted = true;
                    if dec <= self.opts.objective_tolerance * f.max(1e-300) && step_inf < 1e-6 {
                        step_inf = 0.0;
                    }
                    break;
                }
                lambda *= 10.0;
                if step_inf < self.opts.step_tolerance {
                    break;
                }
            }
            if !accepted || step_inf < self.opts.step_tolerance {
                break;
            }
        }
        self.frame_fit(s, q, targets, coord_targets, f, it)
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
/// those frames only. `q0`: start of the first frame (None: the model's default pose).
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
    let mut s = solver.scratch();
    let mut q = match q0 {
        Some(q) => q.to_vec(),
        None => model.default_q(),
    };
    let mut res = IkResult {
        times: vec![],
        coordinate_names: (0..model.n_coordinates())
            .map(|c| model.coordinate(c).def.name.clone())
            .collect(),
        coordinates: vec![],
        q: vec![],
        marker_names: solver.marker_names().to_vec(),
        frames: vec![],
    };
    for (k, fr) in (frames.0..=frames.1).enumerate() {
        let targets = solver.frame_targets(data, &cols, fr);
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
        let fit = solver.solve(&mut s, &mut q, &targets, &ct);
        if q.iter().any(|v| !v.is_finite()) {
            return Err(FitError::Numeric(format!("IK diverged at t = {}", data.times[fr])));
        }
        res.times.push(data.times[fr]);
        res.coordinates.push(solver.all_coordinates(&mut s, &q));
        res.q.push(q.clone());
        res.frames.push(fit);
    }
    Ok(res)
}
