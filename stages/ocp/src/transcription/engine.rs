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
//! Sparsity (which outputs depend on which inputs, which input pairs have nonzero second
//! derivatives) is detected once per block *kind* at five probing points (the initial guess, a
//! perturbed guess and random points of three magnitudes; an entry is kept if it is nonzero or
//! non-finite at any of them),
//! with the points' `probe` flag set, and reused by all blocks of the same kind. Only detected
//! entries are ever computed; blocks without second derivatives (linear defects, linear
//! constraints) cost nothing in the Hessian.

use std::collections::{BTreeSet, HashMap};

use crate::problem::functions::AdScalar;
use crate::scalar::{HessDual, JacDual, HESS_CHUNK, JAC_CHUNK};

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
}

struct JacGroup {
    inputs: Vec<usize>,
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

fn nonzero(v: f64) -> bool {
    v != 0.0 || !v.is_finite()
}

/// Detect the local sparsity of a block at random points and at `z_guess`.
fn detect(f: &dyn ErasedBlock, n_in: usize, z_guess: &[f64], rng: &mut Rng) -> LocalPattern {
    let n_out = f.n_out();
    // Probing points (scaled variables are O(1)): the guess, a perturbed guess, small values of
    // random sign, values in [0.5, 1.5] and in [-1.5, 1.5]. Several magnitudes guard against
    // accidental zeros (saturating functions, products with a variable that is 0 at the guess).
    let mut pts: Vec<Vec<f64>> = vec![z_guess.to_vec()];
    pts.push(z_guess.iter().map(|&v| v + 0.2 * (rng.next() - 0.5)).collect());
    pts.push(
        (0..n_in)
            .map(|_| (0.1 + 0.4 * rng.next()) * if rng.next() < 0.5 { -1.0 } else { 1.0 })
            .collect(),
    );
    pts.push((0..n_in).map(|_| 0.5 + rng.next()).collect());
    pts.push((0..n_in).map(|_| 3.0 * rng.next() - 1.5).collect());
    let mut jac = BTreeSet::new();
    for z in &pts {
        for c0 in (0..n_in).step_by(JAC_CHUNK) {
            let c1 = (c0 + JAC_CHUNK).min(n_in);
            let zl: Vec<JacDual> = (0..n_in)
                .map(|j| {
                    if j >= c0 && j < c1 {
                        seed_j(z[j], j - c0)
                    } else {
                        JacDual::from_re(z[j])
                    }
                })
                .collect();
            let mut out = vec![JacDual::from_re(0.0); n_out];
            f.ev_j(&zl, &mut out, true);
            for (r, o) in out.iter().enumerate() {
                for j in c0..c1 {
                    if nonzero(jd(o, j - c0)) || !o.re.is_finite() {
                        jac.insert((r, j));
                    }
                }
            }
        }
    }
    let active: Vec<usize> = jac
        .iter()
        .map(|&(_, j)| j)
        .collect::<BTreeSet<_>>()
        .into_iter()
        .collect();
    let w: Vec<f64> = (0..n_out).map(|_| 0.5 + rng.next()).collect();
    let mut hess = BTreeSet::new();
    let chunks: Vec<&[usize]> = active.chunks(HESS_CHUNK).collect();
    for z in &pts {
        for (ci, ca) in chunks.iter().enumerate() {
            for cb in chunks.iter().skip(ci) {
                let mut zl: Vec<HessDual> = z.iter().map(|&v| HessDual::from_re(v)).collect();
                for (pa, &j) in ca.iter().enumerate() {
                    zl[j] = zl[j].derivative1(pa);
                }
                for (pb, &j) in cb.iter().enumerate() {
                    zl[j] = zl[j].derivative2(pb);
                }
                let mut out = vec![HessDual::from_re(0.0); n_out];
                f.ev_h(&zl, &mut out, true);
                for (pa, &ja) in ca.iter().enumerate() {
                    for (pb, &jb) in cb.iter().enumerate() {
                        let mut s = 0.0;
                        let mut bad = false;
                        for (r, o) in out.iter().enumerate() {
                            s += w[r] * hd(o, pa, pb);
                            bad |= !o.re.is_finite();
                        }
                        if nonzero(s) || bad {
                            hess.insert((ja.max(jb), ja.min(jb)));
                        }
                    }
                }
            }
        }
    }
    LocalPattern {
        jac: jac.into_iter().collect(),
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
            let n_in = spec.vars.len();
            let zg: Vec<f64> = spec.vars.iter().map(|&g| z0[g]).collect();
            let pat = match spec.key {
                Some(k) => cache
                    .entry(k)
                    .or_insert_with(|| detect(spec.f.as_ref(), n_in, &zg, &mut rng))
                    .clone(),
                None => detect(spec.f.as_ref(), n_in, &zg, &mut rng),
            };
            // Jacobian / gradient slots, grouped by chunks of active inputs.
            let active: Vec<usize> = pat
                .jac
                .iter()
                .map(|&(_, j)| j)
                .collect::<BTreeSet<_>>()
                .into_iter()
                .collect();
            let mut jac_groups = vec![];
            for chunk in active.chunks(JAC_CHUNK) {
                let mut entries = vec![];
                for &(r, j) in &pat.jac {
                    if let Some(d) = chunk.iter().position(|&c| c == j) {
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
                    inputs: chunk.to_vec(),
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
        Engine {
            n,
            m,
            blocks,
            jac_rows,
            jac_cols,
            hess_rows,
            hess_cols,
        }
    }

    fn local(&self, b: &Entry, z: &[f64]) -> Vec<f64> {
        b.vars.iter().map(|&g| z[g]).collect()
    }

    /// `f` over the blocks, in block order: on the current rayon pool when the solve runs
    /// with several threads ([`parallel`]), else serially. Callers combine the per-block
    /// results in block order, so the floating-point operations (and the result) do not
    /// depend on the thread count.
    fn map_blocks<T: Send>(&self, f: impl Fn(&Entry) -> T + Sync + Send) -> Vec<T> {
        if parallel() {
            use rayon::prelude::*;
            self.blocks.par_iter().map(f).collect()
        } else {
            self.blocks.iter().map(f).collect()
        }
    }

    /// Objective value.
    pub fn objective(&self, z: &[f64]) -> f64 {
        let parts = self.map_blocks(|b| {
            let mut out = [0.0];
            if b.row0.is_none() {
                b.f.ev_f(&self.local(b, z), &mut out, false);
            }
            out[0]
        });
        let mut acc = 0.0;
        for (b, v) in self.blocks.iter().zip(parts) {
            if b.row0.is_none() {
                acc += v;
            }
        }
        acc
    }

    /// Constraint values.
    pub fn constraints(&self, z: &[f64], g: &mut [f64]) {
        let parts = self.map_blocks(|b| {
            let mut out = vec![0.0; if b.row0.is_some() { b.n_out } else { 0 }];
            if b.row0.is_some() {
                b.f.ev_f(&self.local(b, z), &mut out, false);
            }
            out
        });
        for (b, out) in self.blocks.iter().zip(parts) {
            if let Some(r0) = b.row0 {
                g[r0..r0 + b.n_out].copy_from_slice(&out);
            }
        }
    }

    /// (slot, value) pairs of a block's Jacobian (or gradient) entries, in evaluation order.
    fn jac_entries(b: &Entry, zl: &[f64]) -> Vec<(usize, f64)> {
        let mut entries = vec![];
        let mut out = vec![JacDual::from_re(0.0); b.n_out];
        for grp in &b.jac {
            let mut zd: Vec<JacDual> = zl.iter().map(|&v| JacDual::from_re(v)).collect();
            for (d, &j) in grp.inputs.iter().enumerate() {
                zd[j] = seed_j(zl[j], d);
            }
            out.iter_mut().for_each(|o| *o = JacDual::from_re(0.0));
            b.f.ev_j(&zd, &mut out, false);
            for &(r, d, slot) in &grp.entries {
                entries.push((slot, jd(&out[r], d)));
            }
        }
        entries
    }

    /// First-derivative entries of the objective blocks (`objective`) or of the constraint
    /// blocks, block by block in block order.
    fn first_derivatives(&self, z: &[f64], objective: bool) -> impl Iterator<Item = (usize, f64)> {
        self.map_blocks(|b| {
            if b.row0.is_none() == objective {
                Self::jac_entries(b, &self.local(b, z))
            } else {
                vec![]
            }
        })
        .into_iter()
        .flatten()
    }

    /// Objective gradient.
    pub fn gradient(&self, z: &[f64], grad: &mut [f64]) {
        grad.iter_mut().for_each(|v| *v = 0.0);
        for (slot, v) in self.first_derivatives(z, true) {
            grad[slot] += v;
        }
    }

    /// Jacobian values in the order of `jac_rows/jac_cols`.
    pub fn jacobian(&self, z: &[f64], vals: &mut [f64]) {
        vals.iter_mut().for_each(|v| *v = 0.0);
        for (slot, v) in self.first_derivatives(z, false) {
            vals[slot] = v;
        }
    }

    /// Lower-triangle Hessian of `sigma f + lambdaᵀ g`.
    pub fn hessian(&self, z: &[f64], sigma: f64, lambda: &[f64], vals: &mut [f64]) {
        vals.iter_mut().for_each(|v| *v = 0.0);
        let parts = self.map_blocks(|b| Self::hess_entries(b, &self.local(b, z), sigma, lambda));
        for (slot, s) in parts.into_iter().flatten() {
            vals[slot] += s;
        }
    }

    /// (slot, value) contributions of one block to the Hessian of the Lagrangian, in order.
    fn hess_entries(b: &Entry, zl: &[f64], sigma: f64, lambda: &[f64]) -> Vec<(usize, f64)> {
        let mut acc = vec![];
        if b.hess.is_empty() {
            return acc;
        }
        let w: Vec<f64> = match b.row0 {
            Some(r0) => lambda[r0..r0 + b.n_out].to_vec(),
            None => vec![sigma],
        };
        if w.iter().all(|v| *v == 0.0) {
            return acc;
        }
        let mut out = vec![HessDual::from_re(0.0); b.n_out];
        for grp in &b.hess {
            let mut zh: Vec<HessDual> = zl.iter().map(|&v| HessDual::from_re(v)).collect();
            for (pa, &j) in grp.a.iter().enumerate() {
                zh[j] = zh[j].derivative1(pa);
            }
            for (pb, &j) in grp.b.iter().enumerate() {
                zh[j] = zh[j].derivative2(pb);
            }
            out.iter_mut().for_each(|o| *o = HessDual::from_re(0.0));
            b.f.ev_h(&zh, &mut out, false);
            for &(pa, pb, slot) in &grp.entries {
                let mut s = 0.0;
                for (r, o) in out.iter().enumerate() {
                    if w[r] != 0.0 {
                        s += w[r] * hd(o, pa, pb);
                    }
                }
                acc.push((slot, s));
            }
        }
        acc
    }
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
