//! Block-sparse derivative engine.
//!
//! The NLP objective and constraints are sums/stacks of small *blocks*: functions of a few NLP
//! variables (one point's `(x, u, p)` for path terms, two or three points for defects, the two
//! endpoints for events). Each block is evaluated
//! * with `f64` for values,
//! * with [`JacDual`] (forward mode, [`JAC_CHUNK`] directions per pass over the block's active
//!   inputs) for exact Jacobian/gradient entries,
//! * with [`HessDual`] (hyper-duals, one `HESS_CHUNK × HESS_CHUNK` block of second derivatives
//!   per pass over the block's *nonlinear* inputs) for the exact Hessian of the Lagrangian.
//!
//! # Sparsity
//!
//! The pattern is detected once per block *kind* (blocks with equal keys) and reused by all
//! blocks of that kind. Detection evaluates the first block of a kind at five points: the
//! initial guess, a perturbed guess and random points of three magnitudes (scaled variables are
//! O(1)), all with the points' `probe` flag set (`PointInfo::probe`: the function must behave
//! as at a *generic* node, the pattern being the union over nodes; `tau`/`time` are those of a
//! generic interior point).
//!
//! * **Jacobian / gradient: structural.** At each of the five points the block is evaluated
//!   with [`JacDual`]s whose seed derivatives are NaN instead of 1 (values are those of the
//!   point). IEEE NaN survives every arithmetic operation (`NaN · 0 = NaN`, `NaN + x = NaN`, a
//!   chain-rule factor `g'(x) = 0` times NaN is NaN), and the dual types compute values from
//!   values only, so a derivative part is NaN exactly when the output's computation touched
//!   that input: a dependency tracer. Every non-finite derivative part (and every input of an
//!   output whose value is non-finite) is in the pattern. The pattern therefore no longer
//!   depends on sample values: a term `k · x` whose factor `k` is zero at every sample point
//!   (or a derivative that vanishes there) is kept. Like any operator-overloading tracer it
//!   follows branches (comparisons, `max`/`min`/`abs`, `if` on values) at the evaluated
//!   point's values; evaluating at five points takes the union over the branches taken there.
//!   Entries that are structurally present but zero for a given model (a product with a model
//!   constant that is exactly 0) are kept as explicit zeros.
//! * **Hessian: structural, traced.** A NaN-seeded hyper-dual pass cannot tell linear from
//!   nonlinear dependence (in `(c·x)'' = c''x + c'_a x'_b + c'_b x'_a + c x''` the zero first
//!   derivatives of a constant meet the NaN ones of a variable, so every product with a
//!   constant would mark all pairs of its inputs). The block is therefore evaluated with
//!   [`HessTracer`]s, a sparsity tracer (value, the inputs a value depends on, and the input
//!   pairs its second derivative may be nonzero for, propagated by the operations' rules:
//!   sums and products with `f64` constants are linear, `a · b` adds `Da × Db`, `a / b` adds
//!   `Da × Db` and `Db × Db`, a nonlinear function adds all pairs of its argument's
//!   dependence, whatever its second derivative's value). The active inputs (those in the
//!   structural Jacobian) are split into windows of [`HessTracer::WIDTH`]; one pass per pair
//!   of windows, at each of the five probe points and at the first block's own point with
//!   `probe` off (the point the guess is at; a real node's structure is a subset of the union
//!   over nodes, so this only adds genuine entries). A pair is kept if some output's trace has
//!   it; where some output's value is non-finite at a point, every pair of inputs that an
//!   output depends on structurally is kept. The pattern does not depend on derivative values: a second
//!   derivative that vanishes at all six points (a factor that is zero there, `sin''(0)`) is
//!   kept. The tracer follows branches like the Jacobian's (at the points' values, union over
//!   the six evaluations) and over-approximates: values that cancel (`x·y − y·x`), products
//!   with model constants that are exactly 0, and `atan2`/`powf`'s mixed terms give explicit
//!   zeros; a function that goes through `f64` values and back (`re()`) hides its structure
//!   (its dual derivatives are zero there too). Every entry the hyper-duals compute as
//!   nonzero at a traced point is in the pattern, so the pattern contains the former numeric
//!   one; an entry's value does not depend on which other entries are computed (each
//!   hyper-dual lane holds one pair). Functions that report a Gauss–Newton-type Hessian for
//!   `HessDual` must report no pairs for `HessTracer` either (gaitlab-gait's bridge does).
//!
//! Only detected entries are ever computed; blocks without second derivatives (linear
//! defects, linear constraints) cost nothing in the Hessian. The Jacobian passes seed one
//! direction per class of *structurally orthogonal* inputs (greedy column colouring: no output
//! depends on two inputs of a class), so a block with many outputs that each depend on few
//! inputs (a defect) needs fewer passes; since the pattern is structural, an output's
//! derivative part along a class's direction is exactly (bit for bit) its derivative with
//! respect to the one input of the class it depends on. A single-output block (objective term)
//! gets one direction per active input, as before.
//!
//! # Evaluation buffers
//!
//! The per-call evaluations (values, gradient, Jacobian, Hessian) allocate nothing in the
//! engine: each thread keeps its block inputs and dual work vectors in a thread-local
//! [`Scratch`], and the per-block results go into one flat thread-local buffer at offsets fixed
//! at assembly, combined afterwards in block order (so the floating-point operations, and the
//! results, do not depend on the thread count).

use std::collections::{BTreeSet, HashMap};

use crate::problem::functions::AdScalar;
use crate::scalar::{HessDual, HessTracer, JacDual, HESS_CHUNK, JAC_CHUNK};

/// A block function of its local inputs (NLP-scaled variables).
pub(crate) trait BlockFn: Send + Sync {
    fn n_out(&self) -> usize;
    fn eval<S: AdScalar>(&self, z: &[S], out: &mut [S], probe: bool);
}

pub(crate) trait ErasedBlock: Send + Sync {
    fn n_out(&self) -> usize;
    fn ev_f(&self, z: &[f64], out: &mut [f64], probe: bool);
    fn ev_j(&self, z: &[JacDual], out: &mut [JacDual], probe: bool);
    fn ev_h(&self, z: &[HessDual], out: &mut [HessDual], probe: bool);
    fn ev_t(&self, z: &[HessTracer], out: &mut [HessTracer], probe: bool);
}

impl<T: BlockFn> ErasedBlock for T {
    fn n_out(&self) -> usize {
        BlockFn::n_out(self)
    }
    fn ev_f(&self, z: &[f64], out: &mut [f64], probe: bool) {
        self.eval(z, out, probe)
    }
    fn ev_j(&self, z: &[JacDual], out: &mut [JacDual], probe: bool) {
        self.eval(z, out, probe)
    }
    fn ev_h(&self, z: &[HessDual], out: &mut [HessDual], probe: bool) {
        self.eval(z, out, probe)
    }
    fn ev_t(&self, z: &[HessTracer], out: &mut [HessTracer], probe: bool) {
        self.eval(z, out, probe)
    }
}

/// A block before assembly.
pub(crate) struct BlockSpec {
    pub f: Box<dyn ErasedBlock>,
    /// NLP variable of each local input (distinct).
    pub vars: Vec<usize>,
    /// First constraint row, or `None` for an objective term (then `n_out == 1`).
    pub row0: Option<usize>,
    /// Blocks with equal keys share their sparsity pattern.
    pub key: Option<u64>,
}

#[derive(Clone, Debug, Default)]
struct LocalPattern {
    /// (output, local input)
    jac: Vec<(usize, usize)>,
    /// (local i, local j), i >= j
    hess: Vec<(usize, usize)>,
    /// The active inputs in classes of structurally orthogonal columns (no output depends on
    /// two inputs of a class): one forward-mode direction per class.
    colors: Vec<Vec<usize>>,
}

/// Greedy column colouring of a Jacobian pattern (`(output, input)`, sorted): each active input,
/// in order, joins the first class none of whose inputs shares an output with it. With the
/// structural pattern, an output's derivative part along a class's direction then holds exactly
/// its derivative with respect to the one input of the class it depends on (no other seeded
/// input reaches it), so the values are those of seeding each input alone.
fn color_columns(jac: &[(usize, usize)], n_out: usize) -> Vec<Vec<usize>> {
    let mut rows: std::collections::BTreeMap<usize, Vec<usize>> = Default::default();
    for &(r, j) in jac {
        rows.entry(j).or_default().push(r);
    }
    let mut colors: Vec<Vec<usize>> = vec![];
    let mut used: Vec<Vec<bool>> = vec![];
    for (j, rs) in rows {
        match used.iter().position(|u| rs.iter().all(|&r| !u[r])) {
            Some(c) => {
                colors[c].push(j);
                rs.iter().for_each(|&r| used[c][r] = true);
            }
            None => {
                let mut u = vec![false; n_out];
                rs.iter().for_each(|&r| u[r] = true);
                used.push(u);
                colors.push(vec![j]);
            }
        }
    }
    colors
}

struct JacGroup {
    /// (local input, direction): inputs sharing a direction have disjoint output supports.
    inputs: Vec<(usize, usize)>,
    /// (output, direction, slot)
    entries: Vec<(usize, usize, usize)>,
}

struct HessGroup {
    a: Vec<usize>,
    b: Vec<usize>,
    /// (position in a, position in b, slot)
    entries: Vec<(usize, usize, usize)>,
}

struct Entry {
    f: Box<dyn ErasedBlock>,
    vars: Vec<usize>,
    row0: Option<usize>,
    n_out: usize,
    jac: Vec<JacGroup>,
    hess: Vec<HessGroup>,
}

/// Assembled NLP functions with fixed sparsity.
pub(crate) struct Engine {
    pub n: usize,
    pub m: usize,
    blocks: Vec<Entry>,
    pub jac_rows: Vec<usize>,
    pub jac_cols: Vec<usize>,
    pub hess_rows: Vec<usize>,
    pub hess_cols: Vec<usize>,
    /// Flat result buffer offsets per [`Kind`] (`blocks.len() + 1` each).
    offsets: [Vec<usize>; 5],
}

/// Deterministic xorshift generator for the probing points.
struct Rng(u64);
impl Rng {
    fn next(&mut self) -> f64 {
        let mut x = self.0;
        x ^= x << 13;
        x ^= x >> 7;
        x ^= x << 17;
        self.0 = x;
        (x >> 11) as f64 / (1u64 << 53) as f64
    }
}

fn seed_j(re: f64, d: usize) -> JacDual {
    JacDual::variable(re, d)
}

#[inline]
fn jd(v: &JacDual, d: usize) -> f64 {
    v.eps[d]
}

#[inline]
fn hd(v: &HessDual, a: usize, b: usize) -> f64 {
    v.eps1eps2[a][b]
}

/// The sparsity probing points of a block (scaled variables are O(1)): the guess, a perturbed
/// guess, small values of random sign, values in [0.5, 1.5] and in [-1.5, 1.5]. Several points
/// take the union over the branches the function takes at different values.
fn probe_points(z_guess: &[f64], rng: &mut Rng) -> Vec<Vec<f64>> {
    let n_in = z_guess.len();
    let mut pts: Vec<Vec<f64>> = vec![z_guess.to_vec()];
    pts.push(z_guess.iter().map(|&v| v + 0.2 * (rng.next() - 0.5)).collect());
    pts.push(
        (0..n_in)
            .map(|_| (0.1 + 0.4 * rng.next()) * if rng.next() < 0.5 { -1.0 } else { 1.0 })
            .collect(),
    );
    pts.push((0..n_in).map(|_| 0.5 + rng.next()).collect());
    pts.push((0..n_in).map(|_| 3.0 * rng.next() - 1.5).collect());
    pts
}

/// Structural Jacobian pattern `(output, input)`: NaN-seeded forward passes at every point (a
/// dependency tracer, module docs).
fn structural_jacobian(f: &dyn ErasedBlock, pts: &[Vec<f64>]) -> BTreeSet<(usize, usize)> {
    let n_in = pts[0].len();
    let mut jac = BTreeSet::new();
    let mut zl = vec![JacDual::from_re(0.0); n_in];
    let mut out = vec![JacDual::from_re(0.0); f.n_out()];
    for z in pts {
        for c0 in (0..n_in).step_by(JAC_CHUNK) {
            let c1 = (c0 + JAC_CHUNK).min(n_in);
            for (j, v) in zl.iter_mut().enumerate() {
                *v = JacDual::from_re(z[j]);
                if j >= c0 && j < c1 {
                    v.eps[j - c0] = f64::NAN;
                }
            }
            out.iter_mut().for_each(|o| *o = JacDual::from_re(0.0));
            f.ev_j(&zl, &mut out, true);
            for (r, o) in out.iter().enumerate() {
                for j in c0..c1 {
                    if !jd(o, j - c0).is_finite() || !o.re.is_finite() {
                        jac.insert((r, j));
                    }
                }
            }
        }
    }
    jac
}

/// Structural Hessian pattern `(i, j)`, `i >= j`, of the block's outputs (together): the block
/// evaluated with [`HessTracer`]s at every `(point, probe)`, one pass per pair of windows of
/// the `active` inputs (module docs). Where an output's value is non-finite at a point, every
/// pair `shared` by an output is kept.
fn traced_hessian(
    f: &dyn ErasedBlock,
    evals: &[(&[f64], bool)],
    active: &[usize],
    shared: impl Fn(usize, usize) -> bool,
) -> BTreeSet<(usize, usize)> {
    let chunks: Vec<&[usize]> = active.chunks(HessTracer::WIDTH).collect();
    let mut hess = BTreeSet::new();
    let mut zl = vec![];
    let mut out = vec![HessTracer::from_re(0.0); f.n_out()];
    for &(z, probe) in evals {
        for (ci, ca) in chunks.iter().enumerate() {
            for cb in &chunks[ci..] {
                zl.clear();
                zl.extend(z.iter().map(|&v| HessTracer::from_re(v)));
                for (pa, &j) in ca.iter().enumerate() {
                    zl[j] = zl[j].derivative1(pa);
                }
                for (pb, &j) in cb.iter().enumerate() {
                    zl[j] = zl[j].derivative2(pb);
                }
                out.iter_mut().for_each(|o| *o = HessTracer::from_re(0.0));
                f.ev_t(&zl, &mut out, probe);
                let bad = out.iter().any(|o| !o.re.is_finite());
                for (pa, &ja) in ca.iter().enumerate() {
                    let row = out.iter().fold(0u64, |acc, o| acc | o.h[pa]);
                    for (pb, &jb) in cb.iter().enumerate() {
                        if (row >> pb) & 1 == 1 || (bad && shared(ja, jb)) {
                            hess.insert((ja.max(jb), ja.min(jb)));
                        }
                    }
                }
            }
        }
    }
    hess
}

/// Detect the local sparsity of a block at `z_guess` and random points (module docs).
fn detect(f: &dyn ErasedBlock, z_guess: &[f64], rng: &mut Rng) -> LocalPattern {
    let n_out = f.n_out();
    let pts = probe_points(z_guess, rng);
    // (Drawn as the former numeric detector's output weights were, so that the probing points
    // of the blocks detected later stay what they were.)
    (0..n_out).for_each(|_| {
        rng.next();
    });
    let jac = structural_jacobian(f, &pts);
    // Structural support of each output; the non-finite fallback keeps the pairs within one.
    let mut support = vec![vec![false; z_guess.len()]; n_out];
    for &(r, j) in &jac {
        support[r][j] = true;
    }
    let shared = |i: usize, j: usize| support.iter().any(|s| s[i] && s[j]);
    let active: Vec<usize> = jac
        .iter()
        .map(|&(_, j)| j)
        .collect::<BTreeSet<_>>()
        .into_iter()
        .collect();
    // The probe points and the guess with `probe` off (the point the first block is at; a real
    // node's structure is a subset of the union over nodes, so this only adds genuine entries).
    let evals: Vec<(&[f64], bool)> = pts
        .iter()
        .map(|z| (z.as_slice(), true))
        .chain(std::iter::once((pts[0].as_slice(), false)))
        .collect();
    let hess = traced_hessian(f, &evals, &active, shared);
    let jac: Vec<(usize, usize)> = jac.into_iter().collect();
    LocalPattern {
        colors: color_columns(&jac, n_out),
        jac,
        hess: hess.into_iter().collect(),
    }
}

impl Engine {
    /// Assemble blocks; `z0` (the initial point) is one of the probing points.
    pub fn new(n: usize, m: usize, specs: Vec<BlockSpec>, z0: &[f64]) -> Engine {
        let mut rng = Rng(0x9E37_79B9_7F4A_7C15);
        let mut cache: HashMap<u64, LocalPattern> = HashMap::new();
        let mut jac_rows = vec![];
        let mut jac_cols = vec![];
        let mut hess_rows = vec![];
        let mut hess_cols = vec![];
        let mut hess_slot: HashMap<(usize, usize), usize> = HashMap::new();
        let mut blocks = Vec::with_capacity(specs.len());
        for spec in specs {
            let zg: Vec<f64> = spec.vars.iter().map(|&g| z0[g]).collect();
            let pat = match spec.key {
                Some(k) => cache
                    .entry(k)
                    .or_insert_with(|| detect(spec.f.as_ref(), &zg, &mut rng))
                    .clone(),
                None => detect(spec.f.as_ref(), &zg, &mut rng),
            };
            // Jacobian / gradient slots, grouped by chunks of column classes (one direction per
            // class; for a single output every active input is its own class).
            let mut jac_groups = vec![];
            for chunk in pat.colors.chunks(JAC_CHUNK) {
                let mut entries = vec![];
                for &(r, j) in &pat.jac {
                    if let Some(d) = chunk.iter().position(|c| c.contains(&j)) {
                        let slot = match spec.row0 {
                            Some(r0) => {
                                jac_rows.push(r0 + r);
                                jac_cols.push(spec.vars[j]);
                                jac_rows.len() - 1
                            }
                            None => spec.vars[j],
                        };
                        entries.push((r, d, slot));
                    }
                }
                jac_groups.push(JacGroup {
                    inputs: chunk
                        .iter()
                        .enumerate()
                        .flat_map(|(d, c)| c.iter().map(move |&j| (j, d)))
                        .collect(),
                    entries,
                });
            }
            // Hessian slots, grouped by chunk pairs of nonlinear inputs.
            let nl: Vec<usize> = pat
                .hess
                .iter()
                .flat_map(|&(i, j)| [i, j])
                .collect::<BTreeSet<_>>()
                .into_iter()
                .collect();
            let chunks: Vec<&[usize]> = nl.chunks(HESS_CHUNK).collect();
            let pos = |j: usize| -> (usize, usize) {
                let k = nl.iter().position(|&v| v == j).unwrap_or(0);
                (k / HESS_CHUNK, k % HESS_CHUNK)
            };
            let mut groups: Vec<((usize, usize), Vec<(usize, usize, usize)>)> = vec![];
            for &(i, j) in &pat.hess {
                let (gi, gj) = (spec.vars[i], spec.vars[j]);
                let key = (gi.max(gj), gi.min(gj));
                let slot = *hess_slot.entry(key).or_insert_with(|| {
                    hess_rows.push(key.0);
                    hess_cols.push(key.1);
                    hess_rows.len() - 1
                });
                let (ci, pi) = pos(i);
                let (cj, pj) = pos(j);
                let (ca, pa, cb, pb) = if ci <= cj { (ci, pi, cj, pj) } else { (cj, pj, ci, pi) };
                match groups.iter_mut().find(|g| g.0 == (ca, cb)) {
                    Some(g) => g.1.push((pa, pb, slot)),
                    None => groups.push(((ca, cb), vec![(pa, pb, slot)])),
                }
            }
            let hess = groups
                .into_iter()
                .map(|((ca, cb), entries)| HessGroup {
                    a: chunks[ca].to_vec(),
                    b: chunks[cb].to_vec(),
                    entries,
                })
                .collect();
            let n_out = spec.f.n_out();
            blocks.push(Entry {
                f: spec.f,
                vars: spec.vars,
                row0: spec.row0,
                n_out,
                jac: jac_groups,
                hess,
            });
        }
        let offsets = [
            Kind::Objective,
            Kind::Constraints,
            Kind::Gradient,
            Kind::Jacobian,
            Kind::Hessian,
        ]
        .map(|kind| {
            let mut off = Vec::with_capacity(blocks.len() + 1);
            off.push(0);
            for b in &blocks {
                let n_jac: usize = b.jac.iter().map(|g| g.entries.len()).sum();
                let len = match (kind, b.row0.is_some()) {
                    (Kind::Objective, false) => 1,
                    (Kind::Constraints, true) => b.n_out,
                    (Kind::Gradient, false) | (Kind::Jacobian, true) => n_jac,
                    (Kind::Hessian, _) => b.hess.iter().map(|g| g.entries.len()).sum(),
                    _ => 0,
                };
                off.push(off[off.len() - 1] + len);
            }
            off
        });
        Engine {
            n,
            m,
            blocks,
            jac_rows,
            jac_cols,
            hess_rows,
            hess_cols,
            offsets,
        }
    }

    /// The flat result buffer offsets of `kind` (block `k` writes `off[k]..off[k + 1]`).
    fn offsets(&self, kind: Kind) -> &[usize] {
        &self.offsets[kind as usize]
    }

    /// Evaluate `eval(block, out)` for every block with a nonempty range in `kind`'s layout into
    /// its range of a flat (thread-local, reused) buffer, on the current rayon pool when the
    /// solve runs with several threads ([`parallel`]), else serially; then `consume(block, out)`
    /// in block order. Combining in block order keeps the floating-point operations (and the
    /// result) independent of the thread count.
    fn run(&self, kind: Kind, eval: impl Fn(&Entry, &mut [f64]) + Sync, mut consume: impl FnMut(&Entry, &[f64])) {
        let off = self.offsets(kind);
        let total = off[self.blocks.len()];
        let mut go = |buf: &mut Vec<f64>| {
            if buf.len() < total {
                buf.resize(total, 0.0);
            }
            let buf = &mut buf[..total];
            if parallel() {
                eval_split(&self.blocks, off, buf, &eval);
            } else {
                for (k, b) in self.blocks.iter().enumerate() {
                    if off[k + 1] > off[k] {
                        eval(b, &mut buf[off[k]..off[k + 1]]);
                    }
                }
            }
            for (k, b) in self.blocks.iter().enumerate() {
                if off[k + 1] > off[k] {
                    consume(b, &buf[off[k]..off[k + 1]]);
                }
            }
        };
        RESULTS.with(|r| match r.try_borrow_mut() {
            Ok(mut buf) => go(&mut buf),
            Err(_) => go(&mut Vec::new()),
        })
    }

    /// Objective value.
    pub fn objective(&self, z: &[f64]) -> f64 {
        let mut acc = 0.0;
        self.run(Kind::Objective, |b, out| Self::values(b, z, out), |_, v| acc += v[0]);
        acc
    }

    /// Constraint values.
    pub fn constraints(&self, z: &[f64], g: &mut [f64]) {
        self.run(
            Kind::Constraints,
            |b, out| Self::values(b, z, out),
            |b, v| {
                if let Some(r0) = b.row0 {
                    g[r0..r0 + b.n_out].copy_from_slice(v);
                }
            },
        );
    }

    /// A block's values into `out` (`n_out` entries).
    fn values(b: &Entry, z: &[f64], out: &mut [f64]) {
        with_scratch(|s| {
            s.local(b, z);
            out.iter_mut().for_each(|o| *o = 0.0);
            b.f.ev_f(&s.zl, out, false);
        })
    }

    /// A block's Jacobian (or gradient) entries into `vals`, in the order of its groups'
    /// entries.
    fn jac_entries(b: &Entry, z: &[f64], vals: &mut [f64]) {
        with_scratch(|s| {
            s.local(b, z);
            let Scratch { zl, zj, oj, .. } = s;
            oj.resize(b.n_out, JacDual::from_re(0.0));
            let mut k = 0;
            for grp in &b.jac {
                zj.clear();
                zj.extend(zl.iter().map(|&v| JacDual::from_re(v)));
                for &(j, d) in &grp.inputs {
                    zj[j] = seed_j(zl[j], d);
                }
                oj.iter_mut().for_each(|o| *o = JacDual::from_re(0.0));
                b.f.ev_j(zj, oj, false);
                for &(r, d, _) in &grp.entries {
                    vals[k] = jd(&oj[r], d);
                    k += 1;
                }
            }
        })
    }

    /// Objective gradient.
    pub fn gradient(&self, z: &[f64], grad: &mut [f64]) {
        grad.iter_mut().for_each(|v| *v = 0.0);
        self.run(
            Kind::Gradient,
            |b, out| Self::jac_entries(b, z, out),
            |b, v| {
                for (&slot, &v) in b.jac.iter().flat_map(|g| g.entries.iter().map(|e| &e.2)).zip(v) {
                    grad[slot] += v;
                }
            },
        );
    }

    /// Jacobian values in the order of `jac_rows/jac_cols`.
    pub fn jacobian(&self, z: &[f64], vals: &mut [f64]) {
        vals.iter_mut().for_each(|v| *v = 0.0);
        self.run(
            Kind::Jacobian,
            |b, out| Self::jac_entries(b, z, out),
            |b, v| {
                for (&slot, &v) in b.jac.iter().flat_map(|g| g.entries.iter().map(|e| &e.2)).zip(v) {
                    vals[slot] = v;
                }
            },
        );
    }

    /// The Lagrangian weights of a block's outputs: `lambda`'s rows, or `sigma` for an
    /// objective term.
    fn weights<'a>(b: &Entry, sigma: &'a [f64; 1], lambda: &'a [f64]) -> &'a [f64] {
        match b.row0 {
            Some(r0) => &lambda[r0..r0 + b.n_out],
            None => sigma,
        }
    }

    /// Lower-triangle Hessian of `sigma f + lambdaᵀ g`.
    pub fn hessian(&self, z: &[f64], sigma: f64, lambda: &[f64], vals: &mut [f64]) {
        vals.iter_mut().for_each(|v| *v = 0.0);
        let sig = [sigma];
        // Blocks whose weights are all zero contribute nothing (and are not evaluated).
        let skip = |b: &Entry| Self::weights(b, &sig, lambda).iter().all(|v| *v == 0.0);
        self.run(
            Kind::Hessian,
            |b, out| {
                if !skip(b) {
                    Self::hess_entries(b, z, Self::weights(b, &sig, lambda), out)
                }
            },
            |b, v| {
                if !skip(b) {
                    for (&slot, &s) in b.hess.iter().flat_map(|g| g.entries.iter().map(|e| &e.2)).zip(v) {
                        vals[slot] += s;
                    }
                }
            },
        );
    }

    /// One block's contributions to the Hessian of the Lagrangian (output weights `w`), into
    /// `acc` in the order of its groups' entries.
    fn hess_entries(b: &Entry, z: &[f64], w: &[f64], acc: &mut [f64]) {
        with_scratch(|s| {
            s.local(b, z);
            let Scratch { zl, zh, oh, .. } = s;
            oh.resize(b.n_out, HessDual::from_re(0.0));
            let mut k = 0;
            for grp in &b.hess {
                zh.clear();
                zh.extend(zl.iter().map(|&v| HessDual::from_re(v)));
                for (pa, &j) in grp.a.iter().enumerate() {
                    zh[j] = zh[j].derivative1(pa);
                }
                for (pb, &j) in grp.b.iter().enumerate() {
                    zh[j] = zh[j].derivative2(pb);
                }
                oh.iter_mut().for_each(|o| *o = HessDual::from_re(0.0));
                b.f.ev_h(zh, oh, false);
                for &(pa, pb, _) in &grp.entries {
                    let mut s = 0.0;
                    for (r, o) in oh.iter().enumerate() {
                        if w[r] != 0.0 {
                            s += w[r] * hd(o, pa, pb);
                        }
                    }
                    acc[k] = s;
                    k += 1;
                }
            }
        })
    }
}

/// Which per-block results a flat buffer layout holds.
#[derive(Clone, Copy)]
enum Kind {
    /// One value per objective block.
    Objective = 0,
    /// `n_out` values per constraint block.
    Constraints = 1,
    /// The gradient entries of the objective blocks.
    Gradient = 2,
    /// The Jacobian entries of the constraint blocks.
    Jacobian = 3,
    /// The Hessian entries of all blocks.
    Hessian = 4,
}

/// `eval` over `blocks` into their ranges of `buf` (offsets `off`, relative to `off[0]`), split
/// recursively over the current rayon pool.
fn eval_split(blocks: &[Entry], off: &[usize], buf: &mut [f64], eval: &(impl Fn(&Entry, &mut [f64]) + Sync)) {
    if blocks.len() <= 4 {
        for (k, b) in blocks.iter().enumerate() {
            if off[k + 1] > off[k] {
                eval(b, &mut buf[off[k] - off[0]..off[k + 1] - off[0]]);
            }
        }
        return;
    }
    let mid = blocks.len() / 2;
    let (bl, br) = blocks.split_at(mid);
    let (fl, fr) = buf.split_at_mut(off[mid] - off[0]);
    rayon::join(
        || eval_split(bl, &off[..=mid], fl, eval),
        || eval_split(br, &off[mid..], fr, eval),
    );
}

/// Per-thread work vectors of the block evaluations, reused across calls.
#[derive(Default)]
struct Scratch {
    /// The block's local inputs.
    zl: Vec<f64>,
    zj: Vec<JacDual>,
    oj: Vec<JacDual>,
    zh: Vec<HessDual>,
    oh: Vec<HessDual>,
}

impl Scratch {
    /// Gather the block's local inputs from `z` into `zl`.
    fn local(&mut self, b: &Entry, z: &[f64]) {
        self.zl.clear();
        self.zl.extend(b.vars.iter().map(|&g| z[g]));
    }
}

thread_local! {
    static SCRATCH: std::cell::RefCell<Scratch> = std::cell::RefCell::new(Scratch::default());
    static RESULTS: std::cell::RefCell<Vec<f64>> = const { std::cell::RefCell::new(Vec::new()) };
}

/// Run `f` with this thread's scratch (a fresh one if it is in use, e.g. re-entered).
fn with_scratch<R>(f: impl FnOnce(&mut Scratch) -> R) -> R {
    SCRATCH.with(|s| match s.try_borrow_mut() {
        Ok(mut s) => f(&mut s),
        Err(_) => f(&mut Scratch::default()),
    })
}

thread_local! {
    static PARALLEL: std::cell::Cell<bool> = const { std::cell::Cell::new(false) };
}

/// Whether the NLP evaluations on this thread run on the current rayon pool.
fn parallel() -> bool {
    PARALLEL.with(|p| p.get())
}

/// Run `f` with the NLP evaluations spread over `threads` threads (1: serially, here).
pub(crate) fn with_threads<R: Send>(threads: usize, f: impl FnOnce() -> R + Send) -> R {
    if threads <= 1 {
        return f();
    }
    match rayon::ThreadPoolBuilder::new().num_threads(threads).build() {
        Ok(pool) => pool.install(|| {
            PARALLEL.with(|p| p.set(true));
            let r = f();
            PARALLEL.with(|p| p.set(false));
            r
        }),
        Err(_) => f(),
    }
}
