//! L-BFGS-B (Byrd, Lu, Nocedal & Zhu 1995; Zhu, Byrd, Lu & Nocedal 1997,
//! ACM TOMS Algorithm 778), **version 2.1 semantics**, written to reproduce the
//! iterates of the L-BFGS-B inside Simbody (`SimTKmath/Optimizers/src/lbfgsb.cpp`,
//! an f2c translation of v2.1 obtained via ITK, driven by
//! `LBFGSBOptimizer::optimize`), which is what OpenSim's Assembler-based
//! marker placement / IK uses when the problem has parameter limits.
//!
//! Std only; the reference-BLAS helpers are shared with `lbfgs` (`refblas`).
//!
//! # What is reproduced
//! * `mainlb` control flow: projection of x0 onto the box (`active`), the
//!   projected-gradient test before the first and after every iteration, the
//!   generalized Cauchy point (`cauchy`, breakpoint heap `hpsolb`, `bmv`),
//!   `freev`, `formk` (2m x 2m middle matrix, Cholesky + triangular solves),
//!   `cmprlb`, the **v2.1 `subsm`** (subspace Newton step truncated by the
//!   largest feasible step `alpha`), `lnsrlb` + Moré–Thuente `dcsrch`/`dcstep`
//!   (ftol 1e-3, gtol 0.9, xtol 0.1, stpmin 0, stpmax from the bounds; first
//!   iteration `stp = min(1/||d||, stpmx)` unless the problem is boxed, else
//!   1), abnormal line-search handling (`info != 0 || iback >= 20`: restore the
//!   saved point, and if the memory is not empty refresh it and retry, else
//!   stop), the relative reduction test
//!   `fold - f <= factr*epsmch*max(|fold|,|f|,1)`, `matupd`/`formt` with the
//!   curvature skip `dr <= epsmch*ddum`, the "refresh memory and restart"
//!   paths when `cauchy`/`formk`/`cmprlb`/`subsm`/`formt` fail, and the
//!   iteration (`iter`) / evaluation (`nfgv`) counters.
//! * Floating-point operation order follows the reference (sequential dot
//!   products as in reference BLAS `ddot`, same formulas and association).
//! * `epsmch`: the reference calls `dpmeps()`; on IEEE-754 double with
//!   round-to-nearest that evaluates to 2^-52 = 2.220446049250313e-16
//!   (= `f64::EPSILON`). We port `dpmeps` and use its value (a unit test checks
//!   it equals `f64::EPSILON`). scipy uses the same value.
//! * Cholesky: Simbody replaced LINPACK `dpofa` by LAPACK `DPOTRF('U')`. We
//!   implement the netlib reference LAPACK (>= 3.6) algorithm that `DPOTRF`
//!   uses for n < 64 (the recursive `DPOTRF2`, with reference `DTRSM`/`DSYRK`
//!   loops). Which LAPACK a given Simbody build links (netlib, OpenBLAS, MKL)
//!   only changes the last bits. As in Simbody, a failure of the *first*
//!   factorization in `formk` is not reported (its `info` is overwritten by
//!   `dtrsl` and then by the second `DPOTRF`); only the second one is.
//! * **Simbody-specific projected-gradient norm**: Simbody modified `projgr`
//!   to return `max_i |proj g_i| * max(1,|x_i|) / max(0.1,|f|)` instead of
//!   the plain `max_i |proj g_i|` of v2.1/v3.0. [`minimize`] uses the Simbody
//!   norm ([`PgNorm::SimbodyScaled`]); [`minimize_with_norm`] with
//!   [`PgNorm::Classic`] gives the textbook norm (used to compare with scipy).
//!
//! # Version 2.1 vs 3.0
//! v3.0 (Morales & Nocedal 2011, used by scipy) changed `subsm`: the subspace
//! Newton point is first *projected* onto the box, and only if that projected
//! point gives an ascent direction does it fall back to the v2.1 backtracking
//! (`alpha`) step. When the unconstrained subspace step stays strictly inside
//! the box, both versions produce bit-identical points. v3.0 also replaced
//! `dpmeps` by the Fortran intrinsic `epsilon` (same value on IEEE doubles),
//! and scales the subspace direction with `dscal(1/theta)` where v2.1
//! divides by theta (a last-bit difference even for interior steps).
//! The rest (cauchy, formk, line search, tests) is unchanged.
//!
//! # Driver semantics
//! Simbody's driver never checks an iteration limit for L-BFGS-B (its
//! `maxIterations` is ignored). Here `max_iterations` is checked like scipy
//! does: after an iteration is completed (at `NEW_X`), *before* the
//! convergence tests of that iterate; a value of 0 behaves like 1 (as in
//! scipy). Bounds: `-inf`/`+inf` mean "no bound" on that side (mapped to
//! `nbd` exactly like `LBFGSBOptimizer::optimize`).

/// Options of [`minimize`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Options {
    /// Number of limited-memory corrections (Simbody default 5; the Assembler
    /// uses 50).
    pub m: usize,
    /// Relative reduction tolerance factor (reference/Simbody default 1e7):
    /// stop when `(fold - f)/max(|fold|,|f|,1) <= factr * epsmch`.
    pub factr: f64,
    /// Projected-gradient tolerance (`pgtol`, Simbody's "convergence
    /// tolerance"; reference default 1e-5).
    pub pgtol: f64,
    /// Maximum number of iterations (scipy default 15000; not enforced by
    /// Simbody's driver at all).
    pub max_iterations: usize,
}

impl Default for Options {
    /// m = 5, factr = 1e7, pgtol = 1e-5, max_iterations = 15000
    /// (Simbody's `LBFGSBOptimizer` defaults for m/factr, the reference
    /// driver's pgtol, scipy's maxiter).
    fn default() -> Self {
        Options {
            m: 5,
            factr: 1e7,
            pgtol: 1e-5,
            max_iterations: 15000,
        }
    }
}

/// Why [`minimize`] stopped.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Status {
    /// "CONVERGENCE: NORM OF PROJECTED GRADIENT <= PGTOL"
    ProjectedGradient,
    /// "CONVERGENCE: REL_REDUCTION_OF_F <= FACTR*EPSMCH"
    RelativeReduction,
    /// The iteration limit was reached.
    MaxIterations,
    /// "ABNORMAL_TERMINATION_IN_LNSRCH" (line search failed with an empty
    /// memory); x is the last accepted point. Simbody throws here.
    AbnormalLineSearch,
    /// Bad input (n = 0, length mismatch, lower > upper, NaN, m = 0,
    /// factr < 0, non-finite f/g at x0).
    Error,
}

/// Result of [`minimize`]. `x` is updated in place.
#[derive(Debug, Clone, PartialEq)]
pub struct Report {
    /// f at the returned x.
    pub f: f64,
    /// mainlb's `iter` (completed iterations; on `AbnormalLineSearch` it is
    /// incremented once more, like the reference, whereas scipy's `nit` is not).
    pub iterations: usize,
    /// mainlb's `nfgv`: number of f/g evaluations (including the one at x0).
    pub evaluations: usize,
    pub status: Status,
    /// f at the (projected) start and after every completed iteration.
    pub history: Vec<f64>,
}

/// Which projected-gradient norm the `pgtol` test uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PgNorm {
    /// Simbody's modified `projgr`: `max_i |pg_i| * max(1,|x_i|) / max(0.1,|f|)`.
    SimbodyScaled,
    /// The textbook v2.1/v3.0 (and scipy) norm `max_i |pg_i|`.
    Classic,
}

/// Minimize `fg` subject to `lower <= x <= upper` with Simbody's L-BFGS-B
/// (v2.1 + Simbody's scaled projected-gradient norm).
///
/// `fg(x, g)` returns f(x) and writes the gradient into `g`.
/// lower/upper: `f64::NEG_INFINITY` / `f64::INFINITY` mean no bound on that side.
pub fn minimize<F: FnMut(&[f64], &mut [f64]) -> f64>(
    x: &mut [f64],
    lower: &[f64],
    upper: &[f64],
    opts: &Options,
    fg: F,
) -> Report {
    minimize_with_norm(x, lower, upper, opts, PgNorm::SimbodyScaled, fg)
}

/// As [`minimize`], choosing the projected-gradient norm.
pub fn minimize_with_norm<F: FnMut(&[f64], &mut [f64]) -> f64>(
    x: &mut [f64],
    lower: &[f64],
    upper: &[f64],
    opts: &Options,
    norm: PgNorm,
    fg: F,
) -> Report {
    let n = x.len();
    let error = Report {
        f: f64::NAN,
        iterations: 0,
        evaluations: 0,
        status: Status::Error,
        history: Vec::new(),
    };
    if n == 0 || lower.len() != n || upper.len() != n || opts.m == 0 || !(opts.factr >= 0.0) || opts.pgtol.is_nan() {
        return error;
    }
    let mut nbd = vec![0u8; n];
    for i in 0..n {
        let (l, u) = (lower[i], upper[i]);
        if l.is_nan() || u.is_nan() || x[i].is_nan() || l > u || l == f64::INFINITY || u == f64::NEG_INFINITY {
            return error;
        }
        // exactly LBFGSBOptimizer::optimize's mapping
        nbd[i] = if l == f64::NEG_INFINITY {
            if u == f64::INFINITY {
                0
            } else {
                3
            }
        } else if u == f64::INFINITY {
            1
        } else {
            2
        };
    }
    let mut s = Solver::new(n, opts.m, lower, upper, nbd, norm);
    s.run(x, opts, fg)
}

/// Test-only: the same solver with scipy's (v3.0) `subsm`, to validate the
/// rest of the implementation against scipy bit for bit where BLAS allows.
#[cfg(test)]
fn minimize_v3_subsm<F: FnMut(&[f64], &mut [f64]) -> f64>(
    x: &mut [f64],
    lower: &[f64],
    upper: &[f64],
    opts: &Options,
    fg: F,
) -> Report {
    let n = x.len();
    let nbd = (0..n)
        .map(|i| match (lower[i] == f64::NEG_INFINITY, upper[i] == f64::INFINITY) {
            (true, true) => 0,
            (false, true) => 1,
            (false, false) => 2,
            (true, false) => 3,
        })
        .collect();
    let mut s = Solver::new(n, opts.m, lower, upper, nbd, PgNorm::Classic);
    s.v3_subsm = true;
    s.run(x, opts, fg)
}

// ---------------------------------------------------------------------------
use crate::refblas::{cmax, cmin, daxpy, ddot};

/// The reference `dpmeps` (machine precision estimate, Malcolm/Cody).
fn dpmeps() -> f64 {
    let (zero, one, two) = (0.0f64, 1.0f64, 2.0f64);
    let mut a = one;
    let mut b = one;
    loop {
        a += a;
        let temp = a + one;
        let temp1 = temp - a;
        if temp1 - one != zero {
            break;
        }
    }
    let ibeta;
    loop {
        b += b;
        let temp = a + b;
        let itemp = (temp - a) as i64;
        if itemp != 0 {
            ibeta = itemp;
            break;
        }
    }
    let beta = ibeta as f64;
    let mut it = 0;
    b = one;
    loop {
        it += 1;
        b *= beta;
        let temp = b + one;
        let temp1 = temp - b;
        if temp1 - one != zero {
            break;
        }
    }
    let mut irnd = 0;
    let betah = beta / two;
    let temp = a + betah;
    if temp - a != zero {
        irnd = 1;
    }
    let tempa = a + beta;
    let temp = tempa + betah;
    if irnd == 0 && temp - tempa != zero {
        irnd = 2;
    }
    let negep = it + 3;
    let betain = one / beta;
    a = one;
    for _ in 0..negep {
        a *= betain;
    }
    loop {
        let temp = one + a;
        if temp - one != zero {
            break;
        }
        a *= beta;
    }
    let mut ret = a;
    if ibeta == 2 || irnd == 0 {
        return ret;
    }
    a = a * (one + a) / two;
    let temp = one + a;
    if temp - one != zero {
        ret = a;
    }
    ret
}

/// LINPACK `dtrsl` for an upper triangular `t` (column-major, leading
/// dimension `ldt`, order `n`): `trans == false` solves T x = b (job 01),
/// `trans == true` solves T' x = b (job 11). Returns info (index+1 of a zero
/// diagonal element, b untouched) or 0.
fn dtrsl(t: &[f64], ldt: usize, n: usize, b: &mut [f64], trans: bool) -> i32 {
    for j in 0..n {
        if t[j + j * ldt] == 0.0 {
            return (j + 1) as i32;
        }
    }
    if n == 0 {
        return 0;
    }
    if !trans {
        // case 2: T*x = b, T upper triangular
        b[n - 1] /= t[(n - 1) + (n - 1) * ldt];
        for jj in 2..=n {
            let j = n - jj; // 0-based row being solved; column j+1 eliminated
            let temp = -b[j + 1];
            daxpy(temp, &t[(j + 1) * ldt..(j + 1) * ldt + j + 1], &mut b[..j + 1]);
            b[j] /= t[j + j * ldt];
        }
    } else {
        // case 4: T'*x = b, T upper triangular
        b[0] /= t[0];
        for j in 1..n {
            b[j] -= ddot(&t[j * ldt..j * ldt + j], &b[..j]);
            b[j] /= t[j + j * ldt];
        }
    }
    0
}

/// LAPACK `DPOTRF('U', n, A(off), lda)` as the netlib reference (>= 3.6)
/// computes it for n < 64: recursive `DPOTRF2` with reference `DTRSM`
/// (L,U,T,N) and `DSYRK` (U,T). Element (i,j) is `a[off + i + lda*j]`.
/// Returns info (0 = success, k > 0: leading minor k not positive definite).
fn dpotrf_upper(a: &mut [f64], off: usize, lda: usize, n: usize) -> i32 {
    if n == 0 {
        return 0;
    }
    if n == 1 {
        let v = a[off];
        if v <= 0.0 || v.is_nan() {
            return 1;
        }
        a[off] = v.sqrt();
        return 0;
    }
    let n1 = n / 2;
    let n2 = n - n1;
    let iinfo = dpotrf_upper(a, off, lda, n1);
    if iinfo != 0 {
        return iinfo;
    }
    // DTRSM('L','U','T','N', n1, n2, 1, A11, A12): A12 := inv(U11') * A12
    let at = |i: usize, j: usize| off + i + lda * j;
    for j in 0..n2 {
        for i in 0..n1 {
            let mut temp = a[at(i, n1 + j)];
            for k in 0..i {
                temp -= a[at(k, i)] * a[at(k, n1 + j)];
            }
            temp /= a[at(i, i)];
            a[at(i, n1 + j)] = temp;
        }
    }
    // DSYRK('U','T', n2, n1, -1, A12, 1, A22): A22 := A22 - A12' A12
    for j in 0..n2 {
        for i in 0..=j {
            let mut temp = 0.0;
            for l in 0..n1 {
                temp += a[at(l, n1 + i)] * a[at(l, n1 + j)];
            }
            let c = a[at(n1 + i, n1 + j)];
            a[at(n1 + i, n1 + j)] = -temp + c;
        }
    }
    let iinfo = dpotrf_upper(a, at(n1, n1), lda, n2);
    if iinfo != 0 {
        return iinfo + n1 as i32;
    }
    0
}

/// `hpsolb` on the first `n` entries (heap of breakpoints; 1-based heap
/// arithmetic internally). If `iheap == 0` the heap is built first. On exit
/// the least element is moved to position n-1 (0-based).
fn hpsolb(n: usize, t: &mut [f64], iorder: &mut [usize], iheap: usize) {
    // 1-based accessors
    macro_rules! t1 {
        ($i:expr) => {
            t[$i - 1]
        };
    }
    macro_rules! o1 {
        ($i:expr) => {
            iorder[$i - 1]
        };
    }
    if iheap == 0 {
        for k in 2..=n {
            let ddum = t1!(k);
            let indxin = o1!(k);
            let mut i = k;
            while i > 1 {
                let j = i / 2;
                if ddum < t1!(j) {
                    t1!(i) = t1!(j);
                    o1!(i) = o1!(j);
                    i = j;
                } else {
                    break;
                }
            }
            t1!(i) = ddum;
            o1!(i) = indxin;
        }
    }
    if n > 1 {
        let mut i = 1;
        let out = t1!(1);
        let indxou = o1!(1);
        let ddum = t1!(n);
        let indxin = o1!(n);
        loop {
            let mut j = i + i;
            if j <= n - 1 {
                if t1!(j + 1) < t1!(j) {
                    j += 1;
                }
                if t1!(j) < ddum {
                    t1!(i) = t1!(j);
                    o1!(i) = o1!(j);
                    i = j;
                    continue;
                }
            }
            break;
        }
        t1!(i) = ddum;
        o1!(i) = indxin;
        t1!(n) = out;
        o1!(n) = indxou;
    }
}

// ---------------------------------------------------------------------------
// Moré–Thuente line search (MINPACK-2 dcsrch / dcstep)

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum LsTask {
    Start,
    Fg,
    Convergence,
    Warning,
    Error,
}

/// The state dcsrch keeps in isave/dsave between calls.
#[derive(Debug, Clone, Copy, Default)]
struct Dcsrch {
    brackt: bool,
    stage: i32,
    ginit: f64,
    gtest: f64,
    gx: f64,
    gy: f64,
    finit: f64,
    fx: f64,
    fy: f64,
    stx: f64,
    sty: f64,
    stmin: f64,
    stmax: f64,
    width: f64,
    width1: f64,
}

const FTOL: f64 = 0.001;
const GTOL: f64 = 0.9;
const XTOL: f64 = 0.1;
const STPMIN: f64 = 0.0;

#[allow(clippy::too_many_arguments)]
fn dcsrch(f: f64, g: f64, stp: &mut f64, stpmax: f64, task: &mut LsTask, s: &mut Dcsrch) {
    let (ftol, gtol, xtol, stpmin) = (FTOL, GTOL, XTOL, STPMIN);
    if *task == LsTask::Start {
        let mut err = false;
        if *stp < stpmin || *stp > stpmax || g >= 0.0 || stpmax < stpmin {
            err = true;
        }
        if err {
            // the reference returns without touching its saved state
            *task = LsTask::Error;
            return;
        }
        s.brackt = false;
        s.stage = 1;
        s.finit = f;
        s.ginit = g;
        s.gtest = ftol * s.ginit;
        s.width = stpmax - stpmin;
        s.width1 = 2.0 * s.width;
        s.stx = 0.0;
        s.fx = s.finit;
        s.gx = s.ginit;
        s.sty = 0.0;
        s.fy = s.finit;
        s.gy = s.ginit;
        s.stmin = 0.0;
        s.stmax = *stp + *stp * 4.0;
        *task = LsTask::Fg;
        return;
    }
    // continuation (any task other than START, including a stale ERROR)
    let ftest = s.finit + *stp * s.gtest;
    if s.stage == 1 && f <= ftest && g >= 0.0 {
        s.stage = 2;
    }
    let mut t: Option<LsTask> = None;
    if s.brackt && (*stp <= s.stmin || *stp >= s.stmax) {
        t = Some(LsTask::Warning); // rounding errors prevent progress
    }
    if s.brackt && s.stmax - s.stmin <= xtol * s.stmax {
        t = Some(LsTask::Warning); // xtol test satisfied
    }
    if *stp == stpmax && f <= ftest && g <= s.gtest {
        t = Some(LsTask::Warning); // stp = stpmax
    }
    if *stp == stpmin && (f > ftest || g >= s.gtest) {
        t = Some(LsTask::Warning); // stp = stpmin
    }
    if f <= ftest && g.abs() <= gtol * (-s.ginit) {
        t = Some(LsTask::Convergence);
    }
    if let Some(tk) = t {
        *task = tk;
        return;
    }
    if s.stage == 1 && f <= s.fx && f > ftest {
        let fm = f - *stp * s.gtest;
        let mut fxm = s.fx - s.stx * s.gtest;
        let mut fym = s.fy - s.sty * s.gtest;
        let gm = g - s.gtest;
        let mut gxm = s.gx - s.gtest;
        let mut gym = s.gy - s.gtest;
        dcstep(
            &mut s.stx,
            &mut fxm,
            &mut gxm,
            &mut s.sty,
            &mut fym,
            &mut gym,
            stp,
            fm,
            gm,
            &mut s.brackt,
            s.stmin,
            s.stmax,
        );
        s.fx = fxm + s.stx * s.gtest;
        s.fy = fym + s.sty * s.gtest;
        s.gx = gxm + s.gtest;
        s.gy = gym + s.gtest;
    } else {
        dcstep(
            &mut s.stx,
            &mut s.fx,
            &mut s.gx,
            &mut s.sty,
            &mut s.fy,
            &mut s.gy,
            stp,
            f,
            g,
            &mut s.brackt,
            s.stmin,
            s.stmax,
        );
    }
    if s.brackt {
        if (s.sty - s.stx).abs() >= s.width1 * 0.66 {
            *stp = s.stx + (s.sty - s.stx) / 2.0;
        }
        s.width1 = s.width;
        s.width = (s.sty - s.stx).abs();
    }
    if s.brackt {
        s.stmin = cmin(s.stx, s.sty);
        s.stmax = cmax(s.stx, s.sty);
    } else {
        s.stmin = *stp + (*stp - s.stx) * 1.1;
        s.stmax = *stp + (*stp - s.stx) * 4.0;
    }
    *stp = cmax(*stp, stpmin);
    *stp = cmin(*stp, stpmax);
    if (s.brackt && (*stp <= s.stmin || *stp >= s.stmax)) || (s.brackt && (s.stmax - s.stmin <= xtol * s.stmax)) {
        *stp = s.stx;
    }
    *task = LsTask::Fg;
}

#[allow(clippy::too_many_arguments)]
fn dcstep(
    stx: &mut f64,
    fx: &mut f64,
    dx: &mut f64,
    sty: &mut f64,
    fy: &mut f64,
    dy: &mut f64,
    stp: &mut f64,
    fp: f64,
    dp: f64,
    brackt: &mut bool,
    stpmin: f64,
    stpmax: f64,
) {
    let sgnd = dp * (*dx / dx.abs());
    let stpf;
    if fp > *fx {
        let theta = (*fx - fp) * 3.0 / (*stp - *stx) + *dx + dp;
        let s = cmax(cmax(theta.abs(), dx.abs()), dp.abs());
        let d1 = theta / s;
        let mut gamma = s * (d1 * d1 - *dx / s * (dp / s)).sqrt();
        if *stp < *stx {
            gamma = -gamma;
        }
        let p = gamma - *dx + theta;
        let q = gamma - *dx + gamma + dp;
        let r = p / q;
        let stpc = *stx + r * (*stp - *stx);
        let stpq = *stx + *dx / ((*fx - fp) / (*stp - *stx) + *dx) / 2.0 * (*stp - *stx);
        if (stpc - *stx).abs() < (stpq - *stx).abs() {
            stpf = stpc;
        } else {
            stpf = stpc + (stpq - stpc) / 2.0;
        }
        *brackt = true;
    } else if sgnd < 0.0 {
        let theta = (*fx - fp) * 3.0 / (*stp - *stx) + *dx + dp;
        let s = cmax(cmax(theta.abs(), dx.abs()), dp.abs());
        let d1 = theta / s;
        let mut gamma = s * (d1 * d1 - *dx / s * (dp / s)).sqrt();
        if *stp > *stx {
            gamma = -gamma;
        }
        let p = gamma - dp + theta;
        let q = gamma - dp + gamma + *dx;
        let r = p / q;
        let stpc = *stp + r * (*stx - *stp);
        let stpq = *stp + dp / (dp - *dx) * (*stx - *stp);
        if (stpc - *stp).abs() > (stpq - *stp).abs() {
            stpf = stpc;
        } else {
            stpf = stpq;
        }
        *brackt = true;
    } else if dp.abs() < dx.abs() {
        let theta = (*fx - fp) * 3.0 / (*stp - *stx) + *dx + dp;
        let s = cmax(cmax(theta.abs(), dx.abs()), dp.abs());
        let d3 = theta / s;
        let mut gamma = s * cmax(0.0, d3 * d3 - *dx / s * (dp / s)).sqrt();
        if *stp > *stx {
            gamma = -gamma;
        }
        let p = gamma - dp + theta;
        let q = gamma + (*dx - dp) + gamma;
        let r = p / q;
        let stpc = if r < 0.0 && gamma != 0.0 {
            *stp + r * (*stx - *stp)
        } else if *stp > *stx {
            stpmax
        } else {
            stpmin
        };
        let stpq = *stp + dp / (dp - *dx) * (*stx - *stp);
        if *brackt {
            let mut sf = if (stpc - *stp).abs() < (stpq - *stp).abs() {
                stpc
            } else {
                stpq
            };
            let d1 = *stp + (*sty - *stp) * 0.66;
            if *stp > *stx {
                sf = cmin(d1, sf);
            } else {
                sf = cmax(d1, sf);
            }
            stpf = sf;
        } else {
            let mut sf = if (stpc - *stp).abs() > (stpq - *stp).abs() {
                stpc
            } else {
                stpq
            };
            sf = cmin(stpmax, sf);
            sf = cmax(stpmin, sf);
            stpf = sf;
        }
    } else if *brackt {
        let theta = (fp - *fy) * 3.0 / (*sty - *stp) + *dy + dp;
        let s = cmax(cmax(theta.abs(), dy.abs()), dp.abs());
        let d1 = theta / s;
        let mut gamma = s * (d1 * d1 - *dy / s * (dp / s)).sqrt();
        if *stp > *sty {
            gamma = -gamma;
        }
        let p = gamma - dp + theta;
        let q = gamma - dp + gamma + *dy;
        let r = p / q;
        let stpc = *stp + r * (*sty - *stp);
        stpf = stpc;
    } else if *stp > *stx {
        stpf = stpmax;
    } else {
        stpf = stpmin;
    }
    if fp > *fx {
        *sty = *stp;
        *fy = fp;
        *dy = dp;
    } else {
        if sgnd < 0.0 {
            *sty = *stx;
            *fy = *fx;
            *dy = *dx;
        }
        *stx = *stp;
        *fx = fp;
        *dx = dp;
    }
    *stp = stpf;
}

// ---------------------------------------------------------------------------
// the solver state (mainlb's locals and work arrays)

struct Solver<'a> {
    n: usize,
    m: usize,
    l: &'a [f64],
    u: &'a [f64],
    nbd: Vec<u8>,
    norm: PgNorm,
    // limited memory: ws, wy are n x m column-major; sy, ss, wt m x m;
    // wn, snd (= wn1) 2m x 2m.
    ws: Vec<f64>,
    wy: Vec<f64>,
    sy: Vec<f64>,
    ss: Vec<f64>,
    wt: Vec<f64>,
    wn: Vec<f64>,
    snd: Vec<f64>,
    z: Vec<f64>,
    r: Vec<f64>,
    d: Vec<f64>,
    t: Vec<f64>,
    /// 8m: p = wa[0..2m], c = wa[2m..4m], wbp = wa[4m..6m], v = wa[6m..8m]
    wa: Vec<f64>,
    index: Vec<usize>,
    iwhere: Vec<i8>,
    indx2: Vec<usize>,
    theta: f64,
    col: usize,
    head: usize,
    itail: usize,
    iupdat: usize,
    updatd: bool,
    cnstnd: bool,
    boxed: bool,
    nfree: usize,
    nenter: usize,
    ileave: usize,
    epsmch: f64,
    /// test-only: emulate the v3.0 `subsm` (scipy) instead of v2.1
    v3_subsm: bool,
}

impl<'a> Solver<'a> {
    fn new(n: usize, m: usize, l: &'a [f64], u: &'a [f64], nbd: Vec<u8>, norm: PgNorm) -> Self {
        Solver {
            n,
            m,
            l,
            u,
            nbd,
            norm,
            ws: vec![0.0; n * m],
            wy: vec![0.0; n * m],
            sy: vec![0.0; m * m],
            ss: vec![0.0; m * m],
            wt: vec![0.0; m * m],
            wn: vec![0.0; 4 * m * m],
            snd: vec![0.0; 4 * m * m],
            z: vec![0.0; n],
            r: vec![0.0; n],
            d: vec![0.0; n],
            t: vec![0.0; n],
            wa: vec![0.0; 8 * m],
            index: vec![0; n],
            iwhere: vec![0; n],
            indx2: vec![0; n],
            theta: 1.0,
            col: 0,
            head: 0,
            itail: 0,
            iupdat: 0,
            updatd: false,
            cnstnd: false,
            boxed: true,
            nfree: n,
            nenter: 0,
            ileave: n,
            epsmch: dpmeps(),
            v3_subsm: false,
        }
    }

    fn reset_memory(&mut self) {
        self.col = 0;
        self.head = 0;
        self.theta = 1.0;
        self.iupdat = 0;
        self.updatd = false;
    }

    /// `active`: project x onto the box, set iwhere, cnstnd, boxed.
    fn active(&mut self, x: &mut [f64]) {
        let (l, u) = (self.l, self.u);
        self.cnstnd = false;
        self.boxed = true;
        for i in 0..self.n {
            let nb = self.nbd[i];
            if nb > 0 {
                if nb <= 2 && x[i] <= l[i] {
                    if x[i] < l[i] {
                        x[i] = l[i];
                    }
                } else if nb >= 2 && x[i] >= u[i] && x[i] > u[i] {
                    x[i] = u[i];
                }
            }
        }
        for i in 0..self.n {
            let nb = self.nbd[i];
            if nb != 2 {
                self.boxed = false;
            }
            if nb == 0 {
                self.iwhere[i] = -1;
            } else {
                self.cnstnd = true;
                self.iwhere[i] = if nb == 2 && u[i] - l[i] <= 0.0 { 3 } else { 0 };
            }
        }
    }

    /// `projgr` (Simbody's scaled version or the classic one).
    fn projgr(&self, x: &[f64], f: f64, g: &[f64]) -> f64 {
        let (l, u) = (self.l, self.u);
        let fscale = 1.0 / cmax(0.1, f.abs());
        let mut sbgnrm = 0.0;
        for i in 0..self.n {
            let mut gi = g[i];
            let nb = self.nbd[i];
            if nb != 0 {
                if gi < 0.0 {
                    if nb >= 2 {
                        gi = cmax(x[i] - u[i], gi);
                    }
                } else if nb <= 2 {
                    gi = cmin(x[i] - l[i], gi);
                }
            }
            match self.norm {
                PgNorm::SimbodyScaled => {
                    let xscale = cmax(1.0, x[i].abs());
                    sbgnrm = cmax(sbgnrm, gi.abs() * fscale * xscale);
                }
                PgNorm::Classic => {
                    sbgnrm = cmax(sbgnrm, gi.abs());
                }
            }
        }
        sbgnrm
    }

    /// `bmv`: p = M v for the 2col vectors (M the 2m x 2m middle matrix).
    fn bmv(m: usize, sy: &[f64], wt: &[f64], col: usize, v: &[f64], p: &mut [f64]) -> i32 {
        if col == 0 {
            return 0;
        }
        let sy_ = |i: usize, j: usize| sy[i + m * j];
        p[col] = v[col];
        for i in 1..col {
            let i2 = col + i;
            let mut sum = 0.0;
            for k in 0..i {
                sum += sy_(i, k) * v[k] / sy_(k, k);
            }
            p[i2] = v[i2] + sum;
        }
        let info = dtrsl(wt, m, col, &mut p[col..2 * col], true);
        if info != 0 {
            return info;
        }
        for i in 0..col {
            p[i] = v[i] / sy_(i, i).sqrt();
        }
        let info = dtrsl(wt, m, col, &mut p[col..2 * col], false);
        if info != 0 {
            return info;
        }
        for i in 0..col {
            p[i] = -p[i] / sy_(i, i).sqrt();
        }
        for i in 0..col {
            let mut sum = 0.0;
            for k in i + 1..col {
                sum += sy_(k, i) * p[col + k] / sy_(i, i);
            }
            p[i] += sum;
        }
        0
    }

    /// `cauchy`: generalized Cauchy point into `self.z`. Returns info.
    /// `sbgnrm` only matters through the `sbgnrm <= 0` early exit.
    fn cauchy(&mut self, x: &[f64], g: &[f64], sbgnrm: f64) -> i32 {
        let (n, m) = (self.n, self.m);
        let (l, u) = (self.l, self.u);
        let col = self.col;
        let theta = self.theta;
        if sbgnrm <= 0.0 {
            self.z.copy_from_slice(x);
            return 0;
        }
        let mut bnded = true;
        let mut nfree = n; // 0-based: iorder[nfree..n] are the free variables
        let mut nbreak = 0usize;
        let mut ibkmin = 0usize;
        let mut bkmin = 0.0;
        let col2 = 2 * col;
        let mut f1 = 0.0;
        let (p, rest) = self.wa.split_at_mut(2 * m);
        let (c, rest) = rest.split_at_mut(2 * m);
        let (wbp, v) = rest.split_at_mut(2 * m);
        for pi in p.iter_mut().take(col2) {
            *pi = 0.0;
        }
        let t = &mut self.t;
        let d = &mut self.d;
        let iorder = &mut self.indx2;
        let iwhere = &mut self.iwhere;
        let (ws, wy) = (&self.ws, &self.wy);
        let mut tl = 0.0;
        let mut tu = 0.0;
        for i in 0..n {
            let neggi = -g[i];
            let nb = self.nbd[i];
            if iwhere[i] != 3 && iwhere[i] != -1 {
                if nb <= 2 {
                    tl = x[i] - l[i];
                }
                if nb >= 2 {
                    tu = u[i] - x[i];
                }
                let xlower = nb <= 2 && tl <= 0.0;
                let xupper = nb >= 2 && tu <= 0.0;
                iwhere[i] = 0;
                if xlower {
                    if neggi <= 0.0 {
                        iwhere[i] = 1;
                    }
                } else if xupper {
                    if neggi >= 0.0 {
                        iwhere[i] = 2;
                    }
                } else if neggi.abs() <= 0.0 {
                    iwhere[i] = -3;
                }
            }
            let mut pointr = self.head;
            if iwhere[i] != 0 && iwhere[i] != -1 {
                d[i] = 0.0;
            } else {
                d[i] = neggi;
                f1 -= neggi * neggi;
                for j in 0..col {
                    p[j] += wy[i + n * pointr] * neggi;
                    p[col + j] += ws[i + n * pointr] * neggi;
                    pointr = (pointr + 1) % m;
                }
                if nb <= 2 && nb != 0 && neggi < 0.0 {
                    iorder[nbreak] = i;
                    t[nbreak] = tl / (-neggi);
                    nbreak += 1;
                    if nbreak == 1 || t[nbreak - 1] < bkmin {
                        bkmin = t[nbreak - 1];
                        ibkmin = nbreak - 1;
                    }
                } else if nb >= 2 && neggi > 0.0 {
                    iorder[nbreak] = i;
                    t[nbreak] = tu / neggi;
                    nbreak += 1;
                    if nbreak == 1 || t[nbreak - 1] < bkmin {
                        bkmin = t[nbreak - 1];
                        ibkmin = nbreak - 1;
                    }
                } else {
                    nfree -= 1;
                    iorder[nfree] = i;
                    if neggi.abs() > 0.0 {
                        bnded = false;
                    }
                }
            }
        }
        if theta != 1.0 {
            for pj in p[col..col2].iter_mut() {
                *pj *= theta;
            }
        }
        let xcp = &mut self.z;
        xcp.copy_from_slice(x);
        if nbreak == 0 && nfree == n {
            return 0;
        }
        for cj in c.iter_mut().take(col2) {
            *cj = 0.0;
        }
        let mut f2 = -theta * f1;
        let f2_org = f2;
        if col > 0 {
            let info = Self::bmv(m, &self.sy, &self.wt, col, p, v);
            if info != 0 {
                return info;
            }
            f2 -= ddot(&v[..col2], &p[..col2]);
        }
        let mut dtm = -f1 / f2;
        let mut tsum = 0.0;
        // (nint is only statistics)
        let mut skip_xcp_update = false;
        if nbreak > 0 {
            let mut nleft = nbreak;
            let mut iter = 1usize;
            let mut tj = 0.0;
            loop {
                // L777
                let tj0 = tj;
                let ibp;
                if iter == 1 {
                    tj = bkmin;
                    ibp = iorder[ibkmin];
                } else {
                    if iter == 2 && ibkmin != nbreak - 1 {
                        t[ibkmin] = t[nbreak - 1];
                        iorder[ibkmin] = iorder[nbreak - 1];
                    }
                    hpsolb(nleft, t, iorder, iter - 2);
                    tj = t[nleft - 1];
                    ibp = iorder[nleft - 1];
                }
                let dt = tj - tj0;
                if dtm < dt {
                    break; // L888
                }
                tsum += dt;
                nleft -= 1;
                iter += 1;
                let dibp = d[ibp];
                d[ibp] = 0.0;
                let zibp;
                if dibp > 0.0 {
                    zibp = u[ibp] - x[ibp];
                    xcp[ibp] = u[ibp];
                    iwhere[ibp] = 2;
                } else {
                    zibp = l[ibp] - x[ibp];
                    xcp[ibp] = l[ibp];
                    iwhere[ibp] = 1;
                }
                if nleft == 0 && nbreak == n {
                    dtm = dt;
                    skip_xcp_update = true; // goto L999
                    break;
                }
                let dibp2 = dibp * dibp;
                f1 = f1 + dt * f2 + dibp2 - theta * dibp * zibp;
                f2 -= theta * dibp2;
                if col > 0 {
                    daxpy(dt, &p[..col2], &mut c[..col2]);
                    let mut pointr = self.head;
                    for j in 0..col {
                        wbp[j] = wy[ibp + n * pointr];
                        wbp[col + j] = theta * ws[ibp + n * pointr];
                        pointr = (pointr + 1) % m;
                    }
                    let info = Self::bmv(m, &self.sy, &self.wt, col, wbp, v);
                    if info != 0 {
                        return info;
                    }
                    let wmc = ddot(&c[..col2], &v[..col2]);
                    let wmp = ddot(&p[..col2], &v[..col2]);
                    let wmw = ddot(&wbp[..col2], &v[..col2]);
                    daxpy(-dibp, &wbp[..col2], &mut p[..col2]);
                    f1 += dibp * wmc;
                    f2 = f2 + dibp * 2.0 * wmp - dibp2 * wmw;
                }
                f2 = cmax(self.epsmch * f2_org, f2);
                if nleft > 0 {
                    dtm = -f1 / f2;
                    continue;
                } else if bnded {
                    // (the reference also zeroes f1 and f2 here; unused after)
                    dtm = 0.0;
                } else {
                    dtm = -f1 / f2;
                }
                break;
            }
        }
        if !skip_xcp_update {
            // L888
            if dtm <= 0.0 {
                dtm = 0.0;
            }
            tsum += dtm;
            daxpy(tsum, &d[..], &mut xcp[..]);
        }
        // L999
        if col > 0 {
            daxpy(dtm, &p[..col2], &mut c[..col2]);
        }
        0
    }

    /// `freev`. Returns wrk.
    fn freev(&mut self, iter: usize) -> bool {
        let n = self.n;
        self.nenter = 0;
        self.ileave = n;
        if iter > 0 && self.cnstnd {
            for i in 0..self.nfree {
                let k = self.index[i];
                if self.iwhere[k] > 0 {
                    self.ileave -= 1;
                    self.indx2[self.ileave] = k;
                }
            }
            for i in self.nfree..n {
                let k = self.index[i];
                if self.iwhere[k] <= 0 {
                    self.indx2[self.nenter] = k;
                    self.nenter += 1;
                }
            }
        }
        let wrk = self.ileave < n || self.nenter > 0 || self.updatd;
        self.nfree = 0;
        let mut iact = n;
        for i in 0..n {
            if self.iwhere[i] <= 0 {
                self.index[self.nfree] = i;
                self.nfree += 1;
            } else {
                iact -= 1;
                self.index[iact] = i;
            }
        }
        wrk
    }

    /// `formk`: form and factorize the 2col x 2col matrix in wn. Returns the
    /// info of the second DPOTRF (as the reference does).
    fn formk(&mut self) -> i32 {
        let (n, m) = (self.n, self.m);
        let nsub = self.nfree;
        let col = self.col;
        let head = self.head;
        let theta = self.theta;
        let m2 = 2 * m;
        let ind = &self.index;
        let indx2 = &self.indx2;
        let (ws, wy, sy) = (&self.ws, &self.wy, &self.sy);
        let wn1 = &mut self.snd;
        let wsv = |i: usize, j: usize| ws[i + n * j];
        let wyv = |i: usize, j: usize| wy[i + n * j];
        let w1 = |i: usize, j: usize| i + m2 * j;
        let upcl;
        if self.updatd {
            if self.iupdat > m {
                // shift old part of WN1
                for jy in 0..m - 1 {
                    let js = m + jy;
                    for k in 0..(m - 1 - jy) {
                        wn1[w1(jy + k, jy)] = wn1[w1(jy + 1 + k, jy + 1)];
                    }
                    for k in 0..(m - 1 - jy) {
                        wn1[w1(js + k, js)] = wn1[w1(js + 1 + k, js + 1)];
                    }
                    for k in 0..(m - 1) {
                        wn1[w1(m + k, jy)] = wn1[w1(m + 1 + k, jy + 1)];
                    }
                }
            }
            // put new rows in blocks (1,1), (2,1) and (2,2)
            let iy = col - 1;
            let is = m + col - 1;
            let mut ipntr = head + col - 1;
            if ipntr >= m {
                ipntr -= m;
            }
            let mut jpntr = head;
            for jy in 0..col {
                let js = m + jy;
                let mut temp1 = 0.0;
                let mut temp2 = 0.0;
                let mut temp3 = 0.0;
                for &k1 in &ind[0..nsub] {
                    temp1 += wyv(k1, ipntr) * wyv(k1, jpntr);
                }
                for &k1 in &ind[nsub..n] {
                    temp2 += wsv(k1, ipntr) * wsv(k1, jpntr);
                    temp3 += wsv(k1, ipntr) * wyv(k1, jpntr);
                }
                wn1[w1(iy, jy)] = temp1;
                wn1[w1(is, js)] = temp2;
                wn1[w1(is, jy)] = temp3;
                jpntr = (jpntr + 1) % m;
            }
            // put new column in block (2,1)
            let jy = col - 1;
            let mut jpntr = head + col - 1;
            if jpntr >= m {
                jpntr -= m;
            }
            let mut ipntr = head;
            for i in 0..col {
                let is = m + i;
                let mut temp3 = 0.0;
                for &k1 in &ind[0..nsub] {
                    temp3 += wsv(k1, ipntr) * wyv(k1, jpntr);
                }
                ipntr = (ipntr + 1) % m;
                wn1[w1(is, jy)] = temp3;
            }
            upcl = col - 1;
        } else {
            upcl = col;
        }
        // modify the old parts in blocks (1,1) and (2,2) due to changes in
        // the set of free variables
        let enter = &indx2[0..self.nenter];
        let leave = &indx2[self.ileave..n];
        let mut ipntr = head;
        for iy in 0..upcl {
            let is = m + iy;
            let mut jpntr = head;
            for jy in 0..=iy {
                let js = m + jy;
                let mut temp1 = 0.0;
                let mut temp2 = 0.0;
                let mut temp3 = 0.0;
                let mut temp4 = 0.0;
                for &k1 in enter {
                    temp1 += wyv(k1, ipntr) * wyv(k1, jpntr);
                    temp2 += wsv(k1, ipntr) * wsv(k1, jpntr);
                }
                for &k1 in leave {
                    temp3 += wyv(k1, ipntr) * wyv(k1, jpntr);
                    temp4 += wsv(k1, ipntr) * wsv(k1, jpntr);
                }
                wn1[w1(iy, jy)] = wn1[w1(iy, jy)] + temp1 - temp3;
                wn1[w1(is, js)] = wn1[w1(is, js)] - temp2 + temp4;
                jpntr = (jpntr + 1) % m;
            }
            ipntr = (ipntr + 1) % m;
        }
        // modify the old parts in block (2,1)
        let mut ipntr = head;
        for is in m..m + upcl {
            let mut jpntr = head;
            for jy in 0..upcl {
                let mut temp1 = 0.0;
                let mut temp3 = 0.0;
                for &k1 in enter {
                    temp1 += wsv(k1, ipntr) * wyv(k1, jpntr);
                }
                for &k1 in leave {
                    temp3 += wsv(k1, ipntr) * wyv(k1, jpntr);
                }
                if is <= jy + m {
                    wn1[w1(is, jy)] = wn1[w1(is, jy)] + temp1 - temp3;
                } else {
                    wn1[w1(is, jy)] = wn1[w1(is, jy)] - temp1 + temp3;
                }
                jpntr = (jpntr + 1) % m;
            }
            ipntr = (ipntr + 1) % m;
        }
        // form the upper triangle of WN = [D+Y'ZZ'Y/theta  -L_a'+R_z']
        //                                  [-L_a+R_z        S'AA'S*theta]
        let wn = &mut self.wn;
        let w = |i: usize, j: usize| i + m2 * j;
        for iy in 0..col {
            let is = col + iy;
            let is1 = m + iy;
            for jy in 0..=iy {
                let js = col + jy;
                let js1 = m + jy;
                wn[w(jy, iy)] = wn1[w1(iy, jy)] / theta;
                wn[w(js, is)] = wn1[w1(is1, js1)] * theta;
            }
            for jy in 0..iy {
                wn[w(jy, is)] = -wn1[w1(is1, jy)];
            }
            for jy in iy..col {
                wn[w(jy, is)] = wn1[w1(is1, jy)];
            }
            wn[w(iy, iy)] += sy[iy + m * iy];
        }
        // first Cholesky factor (info is lost in the reference, see header)
        let _ = dpotrf_upper(wn, 0, m2, col);
        let col2 = 2 * col;
        let mut colbuf = vec![0.0; col];
        for js in col..col2 {
            colbuf.copy_from_slice(&wn[w(0, js)..w(0, js) + col]);
            let _ = dtrsl(wn, m2, col, &mut colbuf, true);
            wn[w(0, js)..w(0, js) + col].copy_from_slice(&colbuf);
        }
        for is in col..col2 {
            for js in is..col2 {
                let dd = ddot(&wn[w(0, is)..w(0, is) + col], &wn[w(0, js)..w(0, js) + col]);
                wn[w(is, js)] += dd;
            }
        }
        dpotrf_upper(wn, w(col, col), m2, col)
    }

    /// `formt`: T = theta*S'S + L D^-1 L' (upper half), Cholesky into wt.
    fn formt(&mut self) -> i32 {
        let m = self.m;
        let col = self.col;
        let theta = self.theta;
        let (sy, ss, wt) = (&self.sy, &self.ss, &mut self.wt);
        let ix = |i: usize, j: usize| i + m * j;
        for j in 0..col {
            wt[ix(0, j)] = theta * ss[ix(0, j)];
        }
        for i in 1..col {
            for j in i..col {
                let k1 = i.min(j);
                let mut ddum = 0.0;
                for k in 0..k1 {
                    ddum += sy[ix(i, k)] * sy[ix(j, k)] / sy[ix(k, k)];
                }
                wt[ix(i, j)] = ddum + theta * ss[ix(i, j)];
            }
        }
        dpotrf_upper(wt, 0, m, col)
    }

    /// `cmprlb`: r = -Z'(B(xcp - x) + g) (into self.r[0..nfree]).
    fn cmprlb(&mut self, x: &[f64], g: &[f64]) -> i32 {
        let (n, m) = (self.n, self.m);
        let col = self.col;
        let theta = self.theta;
        if !self.cnstnd && col > 0 {
            for i in 0..n {
                self.r[i] = -g[i];
            }
        } else {
            for i in 0..self.nfree {
                let k = self.index[i];
                self.r[i] = -theta * (self.z[k] - x[k]) - g[k];
            }
            let (p, rest) = self.wa.split_at_mut(2 * m);
            let c = &rest[..2 * m];
            let info = Self::bmv(m, &self.sy, &self.wt, col, c, p);
            if info != 0 {
                return -8;
            }
            let mut pointr = self.head;
            for j in 0..col {
                let a1 = p[j];
                let a2 = theta * p[col + j];
                for i in 0..self.nfree {
                    let k = self.index[i];
                    self.r[i] = self.r[i] + self.wy[k + n * pointr] * a1 + self.ws[k + n * pointr] * a2;
                }
                pointr = (pointr + 1) % m;
            }
        }
        0
    }

    /// v2.1 `subsm`: subspace Newton step from z along the free variables,
    /// truncated by the largest feasible step. Modifies self.z and self.r.
    fn subsm(&mut self, xx: &[f64], gg: &[f64]) -> i32 {
        let (n, m) = (self.n, self.m);
        let nsub = self.nfree;
        if nsub == 0 {
            return 0;
        }
        let col = self.col;
        let theta = self.theta;
        let (l, u) = (self.l, self.u);
        let ind = &self.index;
        let d = &mut self.r;
        let x = &mut self.z;
        let (ws, wy) = (&self.ws, &self.wy);
        let wv = &mut self.wa[..2 * m];
        let mut pointr = self.head;
        for i in 0..col {
            let mut temp1 = 0.0;
            let mut temp2 = 0.0;
            for j in 0..nsub {
                let k = ind[j];
                temp1 += wy[k + n * pointr] * d[j];
                temp2 += ws[k + n * pointr] * d[j];
            }
            wv[i] = temp1;
            wv[col + i] = theta * temp2;
            pointr = (pointr + 1) % m;
        }
        let m2 = 2 * m;
        let col2 = 2 * col;
        let info = dtrsl(&self.wn, m2, col2, &mut wv[..col2], true);
        if info != 0 {
            return info;
        }
        for wvi in wv[..col].iter_mut() {
            *wvi = -*wvi;
        }
        let info = dtrsl(&self.wn, m2, col2, &mut wv[..col2], false);
        if info != 0 {
            return info;
        }
        let mut pointr = self.head;
        for jy in 0..col {
            let js = col + jy;
            for i in 0..nsub {
                let k = ind[i];
                d[i] = d[i] + wy[k + n * pointr] * wv[jy] / theta + ws[k + n * pointr] * wv[js];
            }
            pointr = (pointr + 1) % m;
        }
        if self.v3_subsm {
            // v3.0: dscal(nsub, 1/theta, d)
            let rt = 1.0 / theta;
            for di in d[..nsub].iter_mut() {
                *di *= rt;
            }
            // v3.0: try the projection of the Newton point first
            let xp = x.clone();
            let mut iword = false;
            for i in 0..nsub {
                let k = ind[i];
                let dk = d[i];
                let xk = x[k];
                match self.nbd[k] {
                    0 => x[k] = xk + dk,
                    1 => {
                        x[k] = cmax(l[k], xk + dk);
                        if x[k] == l[k] {
                            iword = true;
                        }
                    }
                    2 => {
                        let xk2 = cmax(l[k], xk + dk);
                        x[k] = cmin(u[k], xk2);
                        if x[k] == l[k] || x[k] == u[k] {
                            iword = true;
                        }
                    }
                    _ => {
                        x[k] = cmin(u[k], xk + dk);
                        if x[k] == u[k] {
                            iword = true;
                        }
                    }
                }
            }
            if !iword {
                return 0;
            }
            let mut dd_p = 0.0;
            for i in 0..n {
                dd_p += (x[i] - xx[i]) * gg[i];
            }
            if dd_p > 0.0 {
                x.copy_from_slice(&xp);
            } else {
                return 0;
            }
        } else {
            for di in d[..nsub].iter_mut() {
                *di /= theta;
            }
        }
        // v2.1: largest feasible step alpha <= 1 along d
        let mut alpha = 1.0;
        let mut temp1 = alpha;
        let mut ibd = 0usize;
        for i in 0..nsub {
            let k = ind[i];
            let dk = d[i];
            let nb = self.nbd[k];
            if nb != 0 {
                if dk < 0.0 && nb <= 2 {
                    let temp2 = l[k] - x[k];
                    if temp2 >= 0.0 {
                        temp1 = 0.0;
                    } else if dk * alpha < temp2 {
                        temp1 = temp2 / dk;
                    }
                } else if dk > 0.0 && nb >= 2 {
                    let temp2 = u[k] - x[k];
                    if temp2 <= 0.0 {
                        temp1 = 0.0;
                    } else if dk * alpha > temp2 {
                        temp1 = temp2 / dk;
                    }
                }
                if temp1 < alpha {
                    alpha = temp1;
                    ibd = i;
                }
            }
        }
        if alpha < 1.0 {
            let dk = d[ibd];
            let k = ind[ibd];
            if dk > 0.0 {
                x[k] = u[k];
                d[ibd] = 0.0;
            } else if dk < 0.0 {
                x[k] = l[k];
                d[ibd] = 0.0;
            }
        }
        for i in 0..nsub {
            let k = ind[i];
            x[k] += alpha * d[i];
        }
        0
    }

    /// `matupd`: add (d, r) = (s, y) to the memory and update S'Y, S'S.
    fn matupd(&mut self, rr: f64, dr: f64, stp: f64, dtd: f64) {
        let (n, m) = (self.n, self.m);
        if self.iupdat <= m {
            self.col = self.iupdat;
            self.itail = (self.head + self.iupdat - 1) % m;
        } else {
            self.itail = (self.itail + 1) % m;
            self.head = (self.head + 1) % m;
        }
        let it = self.itail;
        self.ws[n * it..n * it + n].copy_from_slice(&self.d);
        self.wy[n * it..n * it + n].copy_from_slice(&self.r);
        self.theta = rr / dr;
        let col = self.col;
        let ix = |i: usize, j: usize| i + m * j;
        if self.iupdat > m {
            // move old information
            for j in 0..col - 1 {
                // ss: column j+1 rows 1..=j+1 -> column j rows 0..=j
                for k in 0..=j {
                    self.ss[ix(k, j)] = self.ss[ix(1 + k, j + 1)];
                }
                for k in 0..(col - 1 - j) {
                    self.sy[ix(j + k, j)] = self.sy[ix(j + 1 + k, j + 1)];
                }
            }
        }
        let mut pointr = self.head;
        for j in 0..col - 1 {
            self.sy[ix(col - 1, j)] = ddot(&self.d, &self.wy[n * pointr..n * pointr + n]);
            self.ss[ix(j, col - 1)] = ddot(&self.ws[n * pointr..n * pointr + n], &self.d);
            pointr = (pointr + 1) % m;
        }
        self.ss[ix(col - 1, col - 1)] = if stp == 1.0 { dtd } else { stp * stp * dtd };
        self.sy[ix(col - 1, col - 1)] = dr;
    }

    fn run<F: FnMut(&[f64], &mut [f64]) -> f64>(&mut self, x: &mut [f64], opts: &Options, mut fg: F) -> Report {
        let n = self.n;
        let tol = opts.factr * self.epsmch;
        let (l, u) = (self.l, self.u);
        let mut g = vec![0.0; n];
        let mut history = Vec::new();
        let mut iter = 0usize;

        self.active(x);
        // FG_START
        let mut f = fg(x, &mut g);
        let mut nfgv = 1usize;
        if !f.is_finite() || g.iter().any(|v| !v.is_finite()) {
            return Report {
                f,
                iterations: 0,
                evaluations: nfgv,
                status: Status::Error,
                history,
            };
        }
        history.push(f);
        let mut sbgnrm = self.projgr(x, f, &g);
        if sbgnrm <= opts.pgtol {
            return Report {
                f,
                iterations: 0,
                evaluations: nfgv,
                status: Status::ProjectedGradient,
                history,
            };
        }
        let mut ls = Dcsrch::default();
        let mut csave;
        let mut fold;
        loop {
            // L222: compute the search direction
            let wrk;
            if !self.cnstnd && self.col > 0 {
                self.z.copy_from_slice(x);
                wrk = self.updatd;
            } else {
                let info = self.cauchy(x, &g, sbgnrm);
                if info != 0 {
                    self.reset_memory();
                    continue;
                }
                wrk = self.freev(iter);
            }
            // L333
            if self.nfree != 0 && self.col != 0 {
                let mut info = 0;
                if wrk {
                    info = self.formk();
                }
                if info != 0 {
                    self.reset_memory();
                    continue;
                }
                info = self.cmprlb(x, &g);
                if info == 0 {
                    info = self.subsm(x, &g);
                }
                if info != 0 {
                    self.reset_memory();
                    continue;
                }
            }
            // L555
            for i in 0..n {
                self.d[i] = self.z[i] - x[i];
            }
            // lnsrlb initialisation
            let dtd = ddot(&self.d, &self.d);
            let dnorm = dtd.sqrt();
            let mut stpmx = 1e10;
            if self.cnstnd {
                if iter == 0 {
                    stpmx = 1.0;
                } else {
                    for i in 0..n {
                        let a1 = self.d[i];
                        let nb = self.nbd[i];
                        if nb != 0 {
                            if a1 < 0.0 && nb <= 2 {
                                let a2 = l[i] - x[i];
                                if a2 >= 0.0 {
                                    stpmx = 0.0;
                                } else if a1 * stpmx < a2 {
                                    stpmx = a2 / a1;
                                }
                            } else if a1 > 0.0 && nb >= 2 {
                                let a2 = u[i] - x[i];
                                if a2 <= 0.0 {
                                    stpmx = 0.0;
                                } else if a1 * stpmx > a2 {
                                    stpmx = a2 / a1;
                                }
                            }
                        }
                    }
                }
            }
            let mut stp = if iter == 0 && !self.boxed {
                cmin(1.0 / dnorm, stpmx)
            } else {
                1.0
            };
            self.t.copy_from_slice(x);
            self.r.copy_from_slice(&g);
            fold = f;
            let mut ifun = 0usize;
            csave = LsTask::Start;
            let mut info = 0;
            let mut gd;
            let mut gdold = 0.0;
            // line search loop (L556 / L666)
            let new_x = loop {
                gd = ddot(&g, &self.d);
                if ifun == 0 {
                    gdold = gd;
                    if gd >= 0.0 {
                        // the directional derivative >= 0: line search impossible
                        info = -4;
                        break false;
                    }
                }
                dcsrch(f, gd, &mut stp, stpmx, &mut csave, &mut ls);
                if csave != LsTask::Convergence && csave != LsTask::Warning {
                    ifun += 1;
                    nfgv += 1;
                    let iback = ifun - 1;
                    if stp == 1.0 {
                        x.copy_from_slice(&self.z);
                    } else {
                        for i in 0..n {
                            x[i] = stp * self.d[i] + self.t[i];
                        }
                    }
                    if iback >= 20 {
                        break false;
                    }
                    f = fg(x, &mut g);
                    continue;
                }
                break true;
            };
            if !new_x {
                // abnormal line search: restore the previous iterate
                x.copy_from_slice(&self.t);
                g.copy_from_slice(&self.r);
                f = fold;
                if self.col == 0 {
                    if info == 0 {
                        // info = -9
                        nfgv -= 1;
                    }
                    iter += 1;
                    return Report {
                        f,
                        iterations: iter,
                        evaluations: nfgv,
                        status: Status::AbnormalLineSearch,
                        history,
                    };
                } else {
                    if info == 0 {
                        nfgv -= 1;
                    }
                    self.reset_memory();
                    continue;
                }
            }
            // NEW_X
            iter += 1;
            sbgnrm = self.projgr(x, f, &g);
            history.push(f);
            if iter >= opts.max_iterations {
                return Report {
                    f,
                    iterations: iter,
                    evaluations: nfgv,
                    status: Status::MaxIterations,
                    history,
                };
            }
            // L777: convergence tests
            if sbgnrm <= opts.pgtol {
                return Report {
                    f,
                    iterations: iter,
                    evaluations: nfgv,
                    status: Status::ProjectedGradient,
                    history,
                };
            }
            let ddum = cmax(cmax(fold.abs(), f.abs()), 1.0);
            if fold - f <= tol * ddum {
                return Report {
                    f,
                    iterations: iter,
                    evaluations: nfgv,
                    status: Status::RelativeReduction,
                    history,
                };
            }
            // update the L-BFGS matrix
            for i in 0..n {
                self.r[i] = g[i] - self.r[i];
            }
            let rr = ddot(&self.r, &self.r);
            let dr;
            let ddum;
            if stp == 1.0 {
                dr = gd - gdold;
                ddum = -gdold;
            } else {
                dr = (gd - gdold) * stp;
                for di in self.d.iter_mut() {
                    *di *= stp;
                }
                ddum = -gdold * stp;
            }
            if dr <= self.epsmch * ddum {
                // skip the update (nskip += 1)
                self.updatd = false;
                continue;
            }
            self.updatd = true;
            self.iupdat += 1;
            self.matupd(rr, dr, stp, dtd);
            if self.formt() != 0 {
                self.reset_memory();
            }
        }
    }
}

// ---------------------------------------------------------------------------
#[cfg(test)]
mod tests {
    use super::*;

    // Reference numbers produced by scipy's L-BFGS-B (v3.0) with
    //   /tmp/lbref/bin/python gen_reference.py   (file saved next to Cargo.toml)
    // i.e. for each case
    //   minimize(fg, x0, jac=True, method='L-BFGS-B', bounds=..., callback=cb,
    //            options={'maxcor': m, 'ftol': factr*2.220446049250313e-16,
    //                     'gtol': pgtol, 'maxiter': 15000, 'maxfun': 10**9})
    // with cb(intermediate_result) appending intermediate_result.fun, and the
    // objectives written as scalar float loops in the same operation order as
    // the Rust functions below. NIT = res.nit, NFEV = res.nfev, F = res.fun,
    // X = res.x, HIST = [f(x0)] + callback values.
    // Machine used: x86-64 with AVX-512, scipy's bundled OpenBLAS picked its
    // SkylakeX kernels. The SCALED_NEHALEM_* numbers come from the same script
    // run with OPENBLAS_CORETYPE=Nehalem (same scipy, other BLAS kernels).
    // rosen_m5: scipy 1.17.1: nit=37 nfev=48 calls=48 f=6.718063060864245e-16 status=0 msg=CONVERGENCE: NORM OF PROJECTED GRADIENT <= PGTOL
    const ROSEN_M5_NIT: usize = 37;
    const ROSEN_M5_NFEV: usize = 48;
    const ROSEN_M5_F: f64 = 6.718063060864245e-16;
    const ROSEN_M5_X: [f64; 10] = [
        0.9999999898010495,
        0.9999999790512574,
        0.9999999898010495,
        0.9999999790512574,
        0.9999999898010495,
        0.9999999790512574,
        0.9999999898010495,
        0.9999999790512574,
        0.9999999898010495,
        0.9999999790512574,
    ];
    const ROSEN_M5_HIST: [f64; 38] = [
        121.0,
        20.64124707726016,
        20.62781719155599,
        20.469417397666646,
        20.23573055271332,
        19.64645728111743,
        18.97065080494722,
        17.510180739786197,
        13.921918020900085,
        12.883061375392868,
        11.390212162824193,
        9.015149835606657,
        8.18724278229282,
        7.356962609537268,
        6.309010362164404,
        4.7263987742350935,
        4.125737187318803,
        3.735263687755106,
        2.965161651269042,
        2.151030154671197,
        1.7932268616517133,
        1.5748279944784733,
        1.1683855246900738,
        0.7602785340073522,
        0.5734883121492269,
        0.48563869555545003,
        0.30569264755536035,
        0.1769181716355058,
        0.11712681378825167,
        0.054803194339488534,
        0.04542905033789334,
        0.0038278870141827447,
        0.001806433188173798,
        0.00011637409311305792,
        3.336219719244696e-06,
        1.9884203418377726e-08,
        3.540054501517547e-10,
        6.718063060864245e-16,
    ];

    // rosen_m50: scipy 1.17.1: nit=37 nfev=45 calls=45 f=4.820632469817979e-18 status=0 msg=CONVERGENCE: NORM OF PROJECTED GRADIENT <= PGTOL
    const ROSEN_M50_NIT: usize = 37;
    const ROSEN_M50_NFEV: usize = 45;
    const ROSEN_M50_F: f64 = 4.820632469817979e-18;
    const ROSEN_M50_X: [f64; 10] = [
        0.9999999990524188,
        0.999999998079105,
        0.9999999990524188,
        0.999999998079105,
        0.9999999990524188,
        0.999999998079105,
        0.9999999990524188,
        0.999999998079105,
        0.9999999990524188,
        0.999999998079105,
    ];
    const ROSEN_M50_HIST: [f64; 38] = [
        121.0,
        20.64124707726016,
        20.62781719155599,
        20.469417397666646,
        20.23573055271332,
        19.64645728111743,
        18.97065080494722,
        17.568455603647656,
        15.000748339085474,
        12.545493472742871,
        11.761232051197057,
        10.172265807397933,
        8.100969238618402,
        6.736974852845089,
        5.927181113763791,
        5.126699849978569,
        4.071231774558627,
        2.9808796573040013,
        2.533435522459587,
        2.1959293408151104,
        1.9560345772209136,
        1.5254054257095306,
        1.0354323296724983,
        0.6898491540719761,
        0.47341453368733566,
        0.4033557804405316,
        0.31489990337855867,
        0.14663048677278334,
        0.11531256613254326,
        0.04639564914700079,
        0.018985029382955657,
        0.008598816102263485,
        0.0017110833873363752,
        0.0003257953574380574,
        1.0097135645884062e-05,
        6.12821600057246e-08,
        3.4870260065795582e-12,
        4.820632469817979e-18,
    ];

    // driver1: scipy 1.17.1: nit=23 nfev=28 calls=28 f=1.0834900834199544e-09 status=0 msg=CONVERGENCE: RELATIVE REDUCTION OF F <= FACTR*EPSMCH
    const DRIVER1_NIT: usize = 23;
    const DRIVER1_NFEV: usize = 28;
    const DRIVER1_F: f64 = 1.0834900834199544e-09;
    const DRIVER1_X: [f64; 25] = [
        1.0000023258771837,
        1.0000030446388724,
        1.000004514392676,
        1.000005077258723,
        1.0000058193063397,
        1.0000070253663251,
        1.0000083438107843,
        1.0000120681556415,
        1.0000196904590828,
        1.0000374605368185,
        1.000077010855121,
        1.0001583814754373,
        1.000323160513171,
        1.0006492825285078,
        1.0013006127613453,
        1.0026019443788632,
        1.0052112931969246,
        1.010449820256067,
        1.0210095629751152,
        1.0424600004275,
        1.086723474398011,
        1.1809686991764257,
        1.394691851289783,
        1.9451626718243045,
        3.783662657064461,
    ];
    const DRIVER1_HIST: [f64; 24] = [
        3460.0,
        2397.6896245992125,
        143.8055658269948,
        72.81608204005451,
        16.03076263161755,
        5.1872477004538355,
        2.127159966665027,
        0.20756832546825352,
        0.05327388840287861,
        0.013045008115898054,
        0.003860310515133252,
        0.0007456532481218505,
        0.0003540162108527979,
        7.425113715363455e-05,
        3.740624500858967e-05,
        1.0983184812446335e-05,
        3.907565894541132e-06,
        1.9950168223331616e-06,
        8.257964372788863e-07,
        1.992236275157727e-07,
        5.7577155549204324e-08,
        1.4632587136275872e-08,
        2.3632938043738296e-09,
        1.0834900834199544e-09,
    ];

    // scaled: scipy 1.17.1: nit=116 nfev=130 calls=130 f=0.00014725739309093714 status=0 msg=CONVERGENCE: RELATIVE REDUCTION OF F <= FACTR*EPSMCH
    const SCALED_NIT: usize = 116;
    const SCALED_NFEV: usize = 130;
    const SCALED_F: f64 = 0.00014725739309093714;
    const SCALED_X: [f64; 12] = [
        -1.012060254506325,
        -0.7052451445108608,
        -0.4022766670005052,
        -0.1007516012318273,
        0.19983999001188935,
        0.49996532357123513,
        0.8000083637505403,
        1.1000017003865135,
        1.4000021363479875,
        1.6999996750477706,
        1.999999412680827,
        2.3000080582459703,
    ];
    const SCALED_HIST: [f64; 117] = [
        1167.8719751844492,
        616.8139139668482,
        143.93080117071878,
        53.21866959588465,
        18.138296896302265,
        9.623144930942031,
        3.6363680203825712,
        1.6111135737168458,
        1.394848896527871,
        0.7586194428994633,
        0.5946871305857288,
        0.38008322569689523,
        0.31408982948213665,
        0.2312936588822076,
        0.1693750811871493,
        0.14873749651106957,
        0.13830171883106082,
        0.1348937187928125,
        0.11678792902260078,
        0.10841415924555517,
        0.09835082424434248,
        0.09478811108534206,
        0.09404567772582219,
        0.09327920629310425,
        0.09011380806526847,
        0.08660660947261814,
        0.08447158705405171,
        0.0829985593250141,
        0.08046874426428562,
        0.07658623291598673,
        0.07274083237416241,
        0.06562572538546273,
        0.06083893688347,
        0.059205183260062084,
        0.05501125580036026,
        0.05279811415808311,
        0.04914716521723886,
        0.04278573830875902,
        0.03993698473241122,
        0.02510988392478859,
        0.01865064731907439,
        0.013237876808217563,
        0.011604470353465469,
        0.010329676720912988,
        0.009462834171408486,
        0.008869945147032134,
        0.008068636349172223,
        0.005673943623857104,
        0.0043956006230005526,
        0.0038715530953271206,
        0.003550561860302452,
        0.0028819796702725426,
        0.0020139215039328196,
        0.0012350693305915102,
        0.0011360741481149994,
        0.001104819058768961,
        0.001065244170312044,
        0.0008998191478907983,
        0.0007651914251490037,
        0.0007101955243740737,
        0.0006583370626003794,
        0.0006190878014701766,
        0.0005840210954318896,
        0.0004652782424590739,
        0.00032867729708979405,
        0.00031501138093934243,
        0.00025568286636810423,
        0.0002404931533667741,
        0.00023281829985772863,
        0.00022517492990571867,
        0.00021600473736907333,
        0.0002062762039216306,
        0.00020026420324197213,
        0.00018230524904258702,
        0.0001770064591377087,
        0.0001665230844250241,
        0.00016324753885802414,
        0.00016186586230146707,
        0.00015983293741091582,
        0.00015768964270357143,
        0.0001560302032949706,
        0.00015337565067255569,
        0.00015242199660802126,
        0.00015137660692559458,
        0.00015026914695089166,
        0.00014954072836840377,
        0.0001493890448413255,
        0.00014919236468203138,
        0.00014896581193373515,
        0.0001484274836429203,
        0.00014831166026977956,
        0.00014804511380547508,
        0.00014787941114445324,
        0.00014782852534188118,
        0.0001477536510428495,
        0.00014764152976373663,
        0.00014748059252464972,
        0.0001474351819607162,
        0.00014740326962401127,
        0.00014739023286962548,
        0.00014736869344877037,
        0.00014736119233785104,
        0.00014735092314748982,
        0.00014734287563348896,
        0.00014733893941257014,
        0.0001473316937531605,
        0.00014732767450749198,
        0.00014732238026637316,
        0.0001473165304490201,
        0.00014731223301214658,
        0.00014730549792899434,
        0.00014729737122264055,
        0.0001472882699025613,
        0.0001472740570793543,
        0.00014726929431941048,
        0.00014725921400122782,
        0.00014725739309093714,
    ];

    // scaled_m50: scipy 1.17.1: nit=42 nfev=43 calls=43 f=0.00014721910086022355 status=0 msg=CONVERGENCE: NORM OF PROJECTED GRADIENT <= PGTOL
    const SCALED_M50_NIT: usize = 42;
    const SCALED_M50_NFEV: usize = 43;
    const SCALED_M50_F: f64 = 0.00014721910086022355;
    const SCALED_M50_X: [f64; 12] = [
        -1.011811896871203,
        -0.7048957220894883,
        -0.40198441373213223,
        -0.10064186770831085,
        0.19986946494078292,
        0.4999876611882783,
        0.7999975212353062,
        1.100001724589343,
        1.3999989544053717,
        1.7000003894923499,
        1.9999999280959604,
        2.3000098578109838,
    ];
    const SCALED_M50_HIST: [f64; 43] = [
        1167.8719751844492,
        616.8139139668482,
        143.93080117071878,
        53.21866959588465,
        18.138296896302265,
        9.623144930942031,
        3.6363680203825712,
        1.6119187902111258,
        0.7867500024653016,
        0.47489444573047557,
        0.32212752973206726,
        0.21894087854471422,
        0.16088880512914516,
        0.1240059632265067,
        0.10925848011890371,
        0.10114778031267031,
        0.09173388720146904,
        0.08492113871726252,
        0.07976894719427405,
        0.07434689638403578,
        0.06438695459442102,
        0.05462860910489013,
        0.04500633698756288,
        0.03610592347825536,
        0.024542238080155113,
        0.013361757859770507,
        0.006189950926785309,
        0.004162651653935976,
        0.0035977764023553045,
        0.0023124255770698276,
        0.001076767825391613,
        0.0006039792446350931,
        0.0005307517171927838,
        0.0004937310221688347,
        0.0004097728211732202,
        0.00028253694772188134,
        0.00016299516244920573,
        0.00015406845174503557,
        0.00015260500771127955,
        0.000149835088778321,
        0.00014758757773348008,
        0.00014723377359360484,
        0.00014721910086022355,
    ];

    const SCALED_NEHALEM_NIT: usize = 109;
    const SCALED_NEHALEM_NFEV: usize = 121;
    const SCALED_NEHALEM_F: f64 = 0.0001473153121716724;
    const SCALED_NEHALEM_X: [f64; 12] = [
        -1.012486456879081,
        -0.7053515812630571,
        -0.4022123573127072,
        -0.1007798229763684,
        0.1999062714570809,
        0.5000063727071676,
        0.7999329466152606,
        1.0999925039097342,
        1.4000042516748796,
        1.699994802803514,
        2.000002406649429,
        2.300017459605397,
    ];

    fn rosen(x: &[f64], g: &mut [f64]) -> f64 {
        let n = x.len();
        let mut f = 0.0;
        let mut i = 0;
        while i < n {
            let t1 = 1.0 - x[i];
            let t2 = 10.0 * (x[i + 1] - x[i] * x[i]);
            f = f + t1 * t1 + t2 * t2;
            g[i + 1] = 20.0 * t2;
            g[i] = -2.0 * (x[i] * g[i + 1] + t1);
            i += 2;
        }
        f
    }

    fn driver1(x: &[f64], g: &mut [f64]) -> f64 {
        let n = x.len();
        let mut f = 0.25 * (x[0] - 1.0) * (x[0] - 1.0);
        for i in 1..n {
            let t = x[i] - x[i - 1] * x[i - 1];
            f = f + t * t;
        }
        f = 4.0 * f;
        let mut t1 = x[1] - x[0] * x[0];
        g[0] = 2.0 * (x[0] - 1.0) - 16.0 * x[0] * t1;
        for i in 1..n - 1 {
            let t2 = t1;
            t1 = x[i + 1] - x[i] * x[i];
            g[i] = 8.0 * t2 - 16.0 * x[i] * t1;
        }
        g[n - 1] = 8.0 * t1;
        f
    }

    const SC_N: usize = 12;
    const SC_S: f64 = 0.03;
    const SC_CQ: f64 = 1.0;
    fn sc_w(i: usize) -> f64 {
        10f64.powf(4.0 * i as f64 / (SC_N - 1) as f64)
    }
    fn sc_c(i: usize) -> f64 {
        0.3 * i as f64 - 1.0
    }
    fn scaled(x: &[f64], g: &mut [f64]) -> f64 {
        let n = x.len();
        let mut f = 0.0;
        for gi in g.iter_mut() {
            *gi = 0.0;
        }
        for i in 0..n {
            let e = x[i] - sc_c(i);
            let w = sc_w(i);
            f = f + 0.5 * w * e * e;
            g[i] = g[i] + w * e;
        }
        for i in 0..n - 1 {
            let dlt = x[i + 1] - x[i] - 0.31;
            f = f + 5.0 * dlt * dlt;
            g[i + 1] = g[i + 1] + 10.0 * dlt;
            g[i] = g[i] - 10.0 * dlt;
        }
        for i in 0..n - 1 {
            let q = x[i] * x[i + 1] - sc_c(i) * sc_c(i + 1);
            f = f + SC_CQ * q * q;
            g[i] = g[i] + 2.0 * SC_CQ * q * x[i + 1];
            g[i + 1] = g[i + 1] + 2.0 * SC_CQ * q * x[i];
        }
        f = SC_S * f;
        for gi in g.iter_mut() {
            *gi = SC_S * *gi;
        }
        f
    }
    fn sc_bounds() -> (Vec<f64>, Vec<f64>) {
        let lo = (0..SC_N)
            .map(|i| if i % 2 == 0 { -5.0 } else { f64::NEG_INFINITY })
            .collect();
        let hi = (0..SC_N)
            .map(|i| if i % 2 == 0 { 5.0 } else { f64::INFINITY })
            .collect();
        (lo, hi)
    }

    fn rel(a: f64, b: f64) -> f64 {
        if a == b {
            0.0
        } else {
            (a - b).abs() / a.abs().max(b.abs())
        }
    }

    struct Cmp {
        rep: Report,
        x: Vec<f64>,
        /// max relative difference of the f history over the common prefix
        hist_rel: f64,
        hist_abs: f64,
        /// first history index with relative difference > 1e-10
        first_diff: Option<usize>,
        x_abs: f64,
    }

    fn cmp_hist(ours: &[f64], theirs: &[f64]) -> (f64, f64, Option<usize>) {
        let mut hrel = 0.0f64;
        let mut habs = 0.0f64;
        let mut first = None;
        for (k, (a, b)) in ours.iter().zip(theirs).enumerate() {
            hrel = hrel.max(rel(*a, *b));
            habs = habs.max((a - b).abs());
            if first.is_none() && rel(*a, *b) > 1e-10 {
                first = Some(k);
            }
        }
        if first.is_none() && ours.len() != theirs.len() {
            first = Some(ours.len().min(theirs.len()));
        }
        (hrel, habs, first)
    }

    /// Run (classic norm, v2.1 or the v3.0-subsm emulation) and compare with
    /// a scipy reference.
    #[allow(clippy::too_many_arguments)]
    fn compare(
        name: &str,
        v3: bool,
        fg: fn(&[f64], &mut [f64]) -> f64,
        x0: &[f64],
        lo: &[f64],
        hi: &[f64],
        m: usize,
        pgtol: f64,
        nit: usize,
        nfev: usize,
        fref: f64,
        xref: &[f64],
        hist: &[f64],
    ) -> Cmp {
        let mut x = x0.to_vec();
        let opts = Options {
            m,
            factr: 1e7,
            pgtol,
            max_iterations: 15000,
        };
        let rep = if v3 {
            minimize_v3_subsm(&mut x, lo, hi, &opts, fg)
        } else {
            minimize_with_norm(&mut x, lo, hi, &opts, PgNorm::Classic, fg)
        };
        let (hist_rel, hist_abs, first_diff) = cmp_hist(&rep.history, hist);
        let x_abs = x.iter().zip(xref).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
        println!(
            "{name}{}: ours it={} ev={} f={:e} {:?} | scipy it={} ev={} f={:e} | f-history max rel {:.3e} max abs {:.3e} | x max abs {:.3e} | first history diff > 1e-10 at {:?}",
            if v3 { " [v3.0 subsm emulation]" } else { "" },
            rep.iterations, rep.evaluations, rep.f, rep.status, nit, nfev, fref, hist_rel, hist_abs, x_abs, first_diff
        );
        Cmp {
            rep,
            x,
            hist_rel,
            hist_abs,
            first_diff,
            x_abs,
        }
    }

    fn rosen_x0() -> Vec<f64> {
        (0..10).map(|i| if i % 2 == 0 { -1.2 } else { 1.0 }).collect()
    }

    #[test]
    fn dpmeps_is_ieee_epsilon() {
        assert_eq!(dpmeps(), f64::EPSILON);
        assert_eq!(dpmeps(), 2.220446049250313e-16);
    }

    #[test]
    fn rosenbrock_m5_matches_scipy() {
        let (inf, ninf) = (vec![f64::INFINITY; 10], vec![f64::NEG_INFINITY; 10]);
        let c = compare(
            "rosen m5",
            false,
            rosen,
            &rosen_x0(),
            &ninf,
            &inf,
            5,
            1e-5,
            ROSEN_M5_NIT,
            ROSEN_M5_NFEV,
            ROSEN_M5_F,
            &ROSEN_M5_X,
            &ROSEN_M5_HIST,
        );
        assert_eq!(c.rep.status, Status::ProjectedGradient);
        assert_eq!(c.rep.iterations, ROSEN_M5_NIT);
        assert_eq!(c.rep.evaluations, ROSEN_M5_NFEV);
        assert_eq!(c.rep.history.len(), ROSEN_M5_HIST.len());
        // Last-bit differences (scipy's OpenBLAS uses FMA daxpy and another
        // Cholesky; v3.0 scales by 1/theta) grow along the run: <= 1e-10
        // relative for the first 30 iterates, then the relative differences of
        // the (tiny, ~1e-2..1e-16) f values grow to ~3e-8. scipy run with other
        // OpenBLAS kernels differs from itself by the same amount (1.6e-7).
        assert!(c.first_diff.unwrap_or(usize::MAX) >= 30, "{:?}", c.first_diff);
        assert!(c.hist_abs <= 1e-10);
        assert!(c.hist_rel <= 1e-6);
        assert!(c.x_abs <= 1e-12);
    }

    #[test]
    fn rosenbrock_m50_matches_scipy() {
        let (inf, ninf) = (vec![f64::INFINITY; 10], vec![f64::NEG_INFINITY; 10]);
        let c = compare(
            "rosen m50",
            false,
            rosen,
            &rosen_x0(),
            &ninf,
            &inf,
            50,
            1e-5,
            ROSEN_M50_NIT,
            ROSEN_M50_NFEV,
            ROSEN_M50_F,
            &ROSEN_M50_X,
            &ROSEN_M50_HIST,
        );
        assert_eq!(c.rep.status, Status::ProjectedGradient);
        assert_eq!(c.rep.iterations, ROSEN_M50_NIT);
        assert_eq!(c.rep.evaluations, ROSEN_M50_NFEV);
        assert_eq!(c.first_diff, None);
        assert!(c.hist_rel <= 1e-10);
        assert!(rel(c.rep.f, ROSEN_M50_F) <= 1e-10);
        assert!(c.x_abs <= 1e-12);
    }

    fn driver1_setup() -> (Vec<f64>, Vec<f64>, Vec<f64>) {
        let n = 25;
        let lo: Vec<f64> = (0..n).map(|i| if i % 2 == 0 { 1.0 } else { -100.0 }).collect();
        (vec![3.0; n], lo, vec![100.0; n])
    }

    #[test]
    fn driver1_v3_subsm_emulation_matches_scipy() {
        // validates everything except subsm against scipy (v3.0)
        let (x0, lo, hi) = driver1_setup();
        let c = compare(
            "driver1",
            true,
            driver1,
            &x0,
            &lo,
            &hi,
            5,
            1e-5,
            DRIVER1_NIT,
            DRIVER1_NFEV,
            DRIVER1_F,
            &DRIVER1_X,
            &DRIVER1_HIST,
        );
        assert_eq!(c.rep.status, Status::RelativeReduction);
        assert_eq!(c.rep.iterations, DRIVER1_NIT);
        assert_eq!(c.rep.evaluations, DRIVER1_NFEV);
        assert_eq!(c.first_diff, None);
        assert!(c.hist_rel <= 1e-10);
        assert!(c.x_abs <= 1e-9);
    }

    #[test]
    fn driver1_v21_differs_from_scipy_only_through_subsm() {
        // v2.1 subsm truncates the Newton step at the first bound (alpha);
        // v3.0 projects it. The iterates agree until history index 6.
        let (x0, lo, hi) = driver1_setup();
        let c = compare(
            "driver1",
            false,
            driver1,
            &x0,
            &lo,
            &hi,
            5,
            1e-5,
            DRIVER1_NIT,
            DRIVER1_NFEV,
            DRIVER1_F,
            &DRIVER1_X,
            &DRIVER1_HIST,
        );
        assert_eq!(c.first_diff, Some(6));
        assert_eq!(c.rep.status, Status::RelativeReduction);
        // v2.1 pinned values (this implementation): 23 iterations, 27 evaluations
        assert_eq!(c.rep.iterations, 23);
        assert_eq!(c.rep.evaluations, 27);
        assert!(rel(c.rep.f, 7.798667715532995e-10) <= 1e-8, "{:e}", c.rep.f);
        // both end near the same solution, on the same bounds
        assert!(c.x_abs <= 1e-3);
        for i in (0..25).step_by(2) {
            assert_eq!(c.x[i] == 1.0, DRIVER1_X[i] == 1.0, "bound activity of x[{i}]");
        }
    }

    #[test]
    fn scaled_lsq_stops_by_relative_reduction_like_scipy() {
        let (lo, hi) = sc_bounds();
        let x0 = vec![0.0; SC_N];
        let c = compare(
            "scaled m5",
            false,
            scaled,
            &x0,
            &lo,
            &hi,
            5,
            1e-4,
            SCALED_NIT,
            SCALED_NFEV,
            SCALED_F,
            &SCALED_X,
            &SCALED_HIST,
        );
        assert_eq!(c.rep.status, Status::RelativeReduction);
        // Identical iterates (<= 1e-10) for the first 38 iterations; after
        // that last-bit differences are amplified (condition ~1e4) and the
        // stopping iteration depends on them: scipy itself stops at 116 with
        // its SkylakeX/Haswell/Prescott OpenBLAS kernels and at 109 with its
        // Nehalem kernels; we stop at 109 with the same evaluation count as
        // the latter.
        assert!(c.first_diff.unwrap_or(usize::MAX) >= 38, "{:?}", c.first_diff);
        assert_eq!(c.rep.iterations, SCALED_NEHALEM_NIT);
        assert_eq!(c.rep.evaluations, SCALED_NEHALEM_NFEV);
        assert!(rel(c.rep.f, SCALED_NEHALEM_F) <= 1e-5);
        assert!(rel(c.rep.f, SCALED_F) <= 1e-3);
        let xn =
            c.x.iter()
                .zip(&SCALED_NEHALEM_X)
                .map(|(a, b)| (a - b).abs())
                .fold(0.0, f64::max);
        println!("scaled m5: x max abs diff vs scipy(Nehalem kernels) {xn:.3e}");
        assert!(xn <= 1e-3 && c.x_abs <= 1e-3);
        // the projected gradient is far from pgtol when it stops
        let mut g = vec![0.0; SC_N];
        scaled(&c.x, &mut g);
        let pg = g.iter().map(|v| v.abs()).fold(0.0, f64::max);
        assert!(pg > 3.0 * 1e-4, "{pg:e}");
    }

    #[test]
    fn scaled_lsq_m50_matches_scipy() {
        let (lo, hi) = sc_bounds();
        let x0 = vec![0.0; SC_N];
        let c = compare(
            "scaled m50",
            false,
            scaled,
            &x0,
            &lo,
            &hi,
            50,
            1e-4,
            SCALED_M50_NIT,
            SCALED_M50_NFEV,
            SCALED_M50_F,
            &SCALED_M50_X,
            &SCALED_M50_HIST,
        );
        assert_eq!(c.rep.status, Status::ProjectedGradient);
        assert_eq!(c.rep.iterations, SCALED_M50_NIT);
        assert_eq!(c.rep.evaluations, SCALED_M50_NFEV);
        assert_eq!(c.first_diff, None);
        assert!(c.hist_rel <= 1e-10);
        assert!(c.x_abs <= 1e-9);
    }

    #[test]
    fn quadratic_1d_minimum_outside_box_ends_at_bound() {
        // f = (x-3)^2 on [-1, 2]: the minimizer is the upper bound 2.
        let mut x = [0.5];
        let rep = minimize(&mut x, &[-1.0], &[2.0], &Options::default(), |x, g| {
            g[0] = 2.0 * (x[0] - 3.0);
            (x[0] - 3.0) * (x[0] - 3.0)
        });
        assert_eq!(rep.status, Status::ProjectedGradient);
        assert_eq!(x[0], 2.0); // exactly at the bound
        assert_eq!(rep.f, 1.0);
        assert!(rep.iterations >= 1);
        // same with only an upper bound and with the classic norm
        let mut x = [0.5];
        let rep = minimize_with_norm(
            &mut x,
            &[f64::NEG_INFINITY],
            &[2.0],
            &Options::default(),
            PgNorm::Classic,
            |x, g| {
                g[0] = 2.0 * (x[0] - 3.0);
                (x[0] - 3.0) * (x[0] - 3.0)
            },
        );
        assert_eq!(rep.status, Status::ProjectedGradient);
        assert_eq!(x[0], 2.0);
    }

    #[test]
    fn start_outside_box_is_projected() {
        let mut first: Option<Vec<f64>> = None;
        let mut x = [10.0, -10.0, 0.3];
        let lo = [-1.0, -1.0, f64::NEG_INFINITY];
        let hi = [1.0, 1.0, f64::INFINITY];
        let rep = minimize(&mut x, &lo, &hi, &Options::default(), |x, g| {
            if first.is_none() {
                first = Some(x.to_vec());
            }
            // minimum at (0.5, -0.5, 0.2), inside the box
            g[0] = 2.0 * (x[0] - 0.5);
            g[1] = 2.0 * (x[1] + 0.5);
            g[2] = 2.0 * (x[2] - 0.2);
            (x[0] - 0.5).powi(2) + (x[1] + 0.5).powi(2) + (x[2] - 0.2).powi(2)
        });
        assert_eq!(first.unwrap(), vec![1.0, -1.0, 0.3]);
        assert_eq!(rep.history[0], 0.25 + 0.25 + (0.3f64 - 0.2).powi(2));
        assert_eq!(rep.status, Status::ProjectedGradient);
        for (xi, ti) in x.iter().zip([0.5, -0.5, 0.2]) {
            assert!((xi - ti).abs() < 1e-6);
        }
    }

    #[test]
    fn max_iterations_is_honoured() {
        let x0 = rosen_x0();
        let inf = vec![f64::INFINITY; 10];
        let ninf = vec![f64::NEG_INFINITY; 10];
        let mut x = x0.clone();
        let opts = Options {
            m: 5,
            factr: 1e7,
            pgtol: 1e-5,
            max_iterations: 7,
        };
        let rep = minimize_with_norm(&mut x, &ninf, &inf, &opts, PgNorm::Classic, rosen);
        assert_eq!(rep.status, Status::MaxIterations);
        assert_eq!(rep.iterations, 7);
        assert_eq!(rep.history.len(), 8);
        // the iterates are the same as in the full run
        for k in 0..8 {
            assert_eq!(rep.history[k], {
                let mut x = x0.clone();
                let full = minimize_with_norm(
                    &mut x,
                    &ninf,
                    &inf,
                    &Options {
                        m: 5,
                        ..Options::default()
                    },
                    PgNorm::Classic,
                    rosen,
                );
                full.history[k]
            });
        }
        assert!(rel(rep.history[7], ROSEN_M5_HIST[7]) <= 1e-12);
    }

    #[test]
    fn bad_input_is_an_error_not_a_panic() {
        let fg = |x: &[f64], g: &mut [f64]| {
            g[0] = x[0];
            0.5 * x[0] * x[0]
        };
        let o = Options::default();
        let mut e: [f64; 0] = [];
        assert_eq!(minimize(&mut e, &[], &[], &o, fg).status, Status::Error);
        assert_eq!(minimize(&mut [1.0], &[0.0, 0.0], &[1.0], &o, fg).status, Status::Error);
        assert_eq!(minimize(&mut [1.0], &[2.0], &[1.0], &o, fg).status, Status::Error);
        assert_eq!(minimize(&mut [f64::NAN], &[0.0], &[1.0], &o, fg).status, Status::Error);
        assert_eq!(minimize(&mut [1.0], &[f64::NAN], &[1.0], &o, fg).status, Status::Error);
        assert_eq!(
            minimize(&mut [1.0], &[0.0], &[1.0], &Options { m: 0, ..o }, fg).status,
            Status::Error
        );
        assert_eq!(
            minimize(&mut [1.0], &[0.0], &[1.0], &Options { factr: -1.0, ..o }, fg).status,
            Status::Error
        );
        let r = minimize(&mut [1.0], &[0.0], &[1.0], &o, |_, g| {
            g[0] = 1.0;
            f64::NAN
        });
        assert_eq!(r.status, Status::Error);
    }

    #[test]
    fn simbody_scaled_norm_differs_from_classic() {
        // With f small the Simbody norm is 10x the classic one (1/max(0.1,|f|)),
        // so the Simbody variant runs at least as long.
        let (lo, hi) = sc_bounds();
        let o = Options {
            m: 50,
            factr: 1e7,
            pgtol: 1e-4,
            max_iterations: 15000,
        };
        let mut x1 = vec![0.0; SC_N];
        let a = minimize_with_norm(&mut x1, &lo, &hi, &o, PgNorm::Classic, scaled);
        let mut x2 = vec![0.0; SC_N];
        let b = minimize(&mut x2, &lo, &hi, &o, scaled);
        println!(
            "scaled m50: classic it={} {:?}; simbody it={} {:?}",
            a.iterations, a.status, b.iterations, b.status
        );
        assert!(b.iterations >= a.iterations);
        // identical iterates up to the shorter run
        assert_eq!(&a.history[..], &b.history[..a.history.len()]);
    }
}
