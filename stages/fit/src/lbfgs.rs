//! Unbounded limited-memory BFGS, reproducing Simbody's `LBFGSOptimizer`
//! (SimTKmath/Optimizers/src/lbfgs.cpp + LBFGSOptimizer.cpp) operation for
//! operation, so that for the same objective/gradient it visits the same
//! points (bit-identical with reference-BLAS `ddot`/`daxpy` and no FMA
//! contraction) and stops at the same iteration.
//!
//! # What is reproduced
//! * Nocedal's 1990 LBFGS (f2c translation, awf/TargetJr variant) with the
//!   Moré–Thuente line search `mcsrch`/`mcstep`, including every Simbody edit:
//!   - **Initial convergence test (sherm 100303).** With
//!     `fscale = 1/max(0.1, |f0|)`, the run returns immediately (0 iterations,
//!     1 evaluation) if `|g_i|*fscale*max(1,|x_i|) <= eps` for every `i`
//!     (the C loop breaks at the first element that exceeds `eps`).
//!   - **Per-iteration convergence test (sherm 100303)**, the scaled
//!     infinity norm `max_i |g_i|*fscale*max(1,|x_i|) <= eps` with `fscale`
//!     recomputed from the new `f`. The original `||g|| <= eps*max(1,||x||)`
//!     test is commented out in Simbody and is *not* used.
//!   - **No reverse communication**: `mcsrch` evaluates f and g itself
//!     (`objectiveFuncWrapper` then `gradientFuncWrapper`, both at the same
//!     trial x; here one `fg(x, g)` call per trial point).
//!   - **awf initial step**: first iteration `stp = stp1 = 1/||g0||_2`
//!     (search direction `-g0`, H0 = I), later iterations `stp = stpawf = 1`.
//!   - H0 scaling `diag = ys/yy` from the most recent pair, rho = 1/ys, the
//!     standard two-loop recursion over `min(iter-1, m)` pairs stored
//!     circularly.
//!   - Line-search constants (common block `lb3_`): `gtol = 0.9`,
//!     `stpmin = 1e-20`, `stpmax = 1e20`, `stpawf = 1`; in `lbfgs_`:
//!     `ftol = 1e-4`, `maxfev = 20`; in `mcsrch`: `xtrapf = 4`,
//!     the bisection trigger `0.66*width1` (double), and in `mcstep` the
//!     bracket safeguard factor written `.66f` — a *float* literal, i.e.
//!     `0.660000026226043701171875` in double. Reproduced as `0.66f32 as f64`.
//!   - Simbody's `mcstep` reports bad input as `info = 9` (MINPACK used 0), so
//!     `mcsrch`'s `infoc == 0` tests can never fire; reproduced as is (on
//!     `info = 9` mcstep changes nothing and the search continues).
//!   - `mcsrch` input errors are `info = 7`, non-descent direction `info = 8`.
//!   - **Line-search failure** (`info != 1`: 2 = interval width <= xtol,
//!     3 = 20 evaluations in this iteration, 4 = step at stpmin, 5 = step at
//!     stpmax, 6 = rounding errors, 7/8/9 as above): Simbody *throws*
//!     `OptimizerFailed` from inside `lbfgs_`. Because `lbfgs_` works in place
//!     on the caller's `results`, the caller is left holding the **last trial
//!     point** evaluated by the line search (not necessarily the best one;
//!     for info 2/3/6 mcsrch has set `stp = stx` for that final evaluation,
//!     so it is usually the best step of the search). The Assembler catches the
//!     exception and keeps that point if its error is within tolerance. Here:
//!     `Status::LineSearchFailed(info)`, `x` = that last trial point,
//!     `Report::f` = f there.
//!   - **No iteration limit.** Simbody's `lbfgs_` never reads
//!     `maxIterations` (the Assembler sets 3000; it has no effect on LBFGS).
//!     `Options::default().max_iterations` is therefore `usize::MAX`; a
//!     smaller value is a (non-Simbody) extra stop → `Status::MaxIterations`.
//!   - `xtol` default = `SimTK::SignificantReal` = `NTraits<double>::
//!     getSignificant()` = `pow(DBL_EPSILON, 0.875)` ≈ 2.0097183471152322e-14.
//!   - `eps` is `convergenceTolerance` (Assembler passes its accuracy), `m` is
//!     `limitedMemoryHistory` (Assembler: 50).
//! * Floating-point order: dot products are sequential left-to-right sums like
//!   reference BLAS `ddot` (its unrolled loop is still left-to-right);
//!   `daxpy` is `y[i] = y[i] + a*x[i]` and, like reference BLAS, does nothing
//!   when `a == 0`; all formulas keep the C evaluation order; `std::min`/
//!   `std::max` NaN semantics are kept (`max(a,b) = if a<b {b} else {a}`).
//!   A Simbody linked against an optimized BLAS (OpenBLAS SIMD/FMA kernels)
//!   or compiled with FMA contraction (e.g. clang on arm64) can differ in the
//!   last bits, and hence eventually in the iterate sequence.
//!
//! # Differences (bookkeeping only)
//! * Simbody's driver (`LBFGSOptimizer::optimize`) calls the objective once
//!   more at the returned point after a normal return; that f equals
//!   `Report::f` for a deterministic objective, so it is not repeated here
//!   and not counted in `evaluations`.
//! * Bad input → `Status::Error` (Simbody throws for `n <= 0`/`m <= 0`; it
//!   does not check x0 — we also reject non-finite x0).
//! * `iterations` counts *completed* iterations (accepted steps); on a
//!   line-search failure the failing iteration is not counted.
//!   `history[k]` is f after iteration k (`history[0]` = f(x0)).

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Options {
    /// Number of correction pairs kept (Simbody `limitedMemoryHistory`).
    pub m: usize,
    /// Convergence tolerance (Simbody `convergenceTolerance`).
    pub eps: f64,
    /// Line-search relative interval width tolerance (Simbody advanced option "xtol").
    pub xtol: f64,
    /// Not enforced by Simbody; `usize::MAX` reproduces Simbody.
    pub max_iterations: usize,
}

/// `SimTK::SignificantReal` for double: `pow(DBL_EPSILON, 0.875)`.
pub fn significant_real() -> f64 {
    f64::EPSILON.powf(0.875)
}

impl Default for Options {
    fn default() -> Self {
        Options {
            m: 50,
            eps: 1e-4,
            xtol: significant_real(),
            max_iterations: usize::MAX,
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Status {
    /// Scaled infinity-norm gradient test passed (possibly at x0).
    Converged,
    /// `mcsrch` returned `info != 1`; Simbody throws `OptimizerFailed` here.
    LineSearchFailed(i32),
    /// Non-Simbody extra stop when `max_iterations` is reached.
    MaxIterations,
    /// Bad input (n = 0, m = 0, non-finite x0).
    Error,
}

#[derive(Debug, Clone, PartialEq)]
pub struct Report {
    pub f: f64,
    pub iterations: usize,
    pub evaluations: usize,
    pub status: Status,
    pub history: Vec<f64>,
}

/// Data passed to the observer after each completed iteration.
#[derive(Debug, Clone, Copy)]
pub struct Iteration<'a> {
    pub iter: usize,
    /// Total fg evaluations so far (Simbody `nfun`).
    pub evaluations: usize,
    pub f: f64,
    /// Accepted line-search step.
    pub stp: f64,
    /// Scaled infinity norm used by the convergence test.
    pub gnorm: f64,
    pub x: &'a [f64],
    pub g: &'a [f64],
    /// Step taken this iteration, `stp * direction` (the stored `s_k`).
    pub step: &'a [f64],
}

// Line-search constants (lb3_ common block and lbfgs_ locals).
const GTOL: f64 = 0.9;
const STPMIN: f64 = 1e-20;
const STPMAX: f64 = 1e20;
const STPAWF: f64 = 1.0;
const FTOL: f64 = 1e-4;
const MAXFEV: usize = 20;
const XTRAPF: f64 = 4.0;

use crate::refblas::{cmax, cmin, daxpy, ddot};

/// Minimise `f` from `x` (overwritten with the final point).
pub fn minimize<F: FnMut(&[f64], &mut [f64]) -> f64>(x: &mut [f64], opts: &Options, fg: F) -> Report {
    minimize_observed(x, opts, fg, |_| {})
}

/// As [`minimize`], calling `observe` after every completed iteration.
pub fn minimize_observed<F, O>(x: &mut [f64], opts: &Options, mut fg: F, mut observe: O) -> Report
where
    F: FnMut(&[f64], &mut [f64]) -> f64,
    O: FnMut(&Iteration<'_>),
{
    let n = x.len();
    let m = opts.m;
    if n == 0 || m == 0 || x.iter().any(|v| !v.is_finite()) {
        return Report {
            f: f64::NAN,
            iterations: 0,
            evaluations: 0,
            status: Status::Error,
            history: Vec::new(),
        };
    }
    let eps = opts.eps;
    let xtol = opts.xtol;

    let mut g = vec![0.0; n];
    let mut f = fg(x, &mut g);
    let mut nfun: usize = 1;
    let mut history = vec![f];

    // sherm 100303 initial test (stops at the first non-converged element).
    let fscale0 = 1.0 / cmax(0.1, f.abs());
    let mut converged = true;
    for i in 0..n {
        let xscale = cmax(1.0, x[i].abs());
        if g[i].abs() * fscale0 * xscale > eps {
            converged = false;
            break;
        }
    }
    if converged {
        return Report {
            f,
            iterations: 0,
            evaluations: nfun,
            status: Status::Converged,
            history,
        };
    }

    let gnorm2 = ddot(&g, &g).sqrt();
    let stp1 = 1.0 / gnorm2;

    let mut diag = vec![1.0; n]; // H0 diagonal; also mcsrch's work array `wa`
    let mut work = vec![0.0; n]; // w[0..n]: two-loop vector / saved old gradient
    let mut rho = vec![0.0; m]; // w[n .. n+m]
    let mut alpha = vec![0.0; m]; // w[n+m .. n+2m]
    let mut s = vec![0.0; n * m]; // steps, slot k at [k*n .. (k+1)*n]
    let mut y = vec![0.0; n * m]; // gradient differences
    for i in 0..n {
        s[i] = -g[i] * diag[i];
    }

    let mut iter: usize = 0;
    let mut point: usize = 0; // next slot to write
    let mut npt: usize = 0; // offset of the most recently written slot
    let mut status = Status::Converged;

    while !converged {
        iter += 1;
        if iter != 1 {
            let bound = if iter > m { m } else { iter - 1 };
            let ys = ddot(&y[npt..npt + n], &s[npt..npt + n]);
            let yy = ddot(&y[npt..npt + n], &y[npt..npt + n]);
            for d in diag.iter_mut() {
                *d = ys / yy;
            }
            let last = if point == 0 { m - 1 } else { point - 1 };
            rho[last] = 1.0 / ys;
            for i in 0..n {
                work[i] = -g[i];
            }
            let mut cp = point;
            for _ in 0..bound {
                cp = if cp == 0 { m - 1 } else { cp - 1 };
                let sq = ddot(&s[cp * n..cp * n + n], &work);
                alpha[cp] = rho[cp] * sq;
                daxpy(-alpha[cp], &y[cp * n..cp * n + n], &mut work);
            }
            for i in 0..n {
                work[i] *= diag[i];
            }
            for _ in 0..bound {
                let yr = ddot(&y[cp * n..cp * n + n], &work);
                let mut beta = rho[cp] * yr;
                beta = alpha[cp] - beta;
                daxpy(beta, &s[cp * n..cp * n + n], &mut work);
                cp += 1;
                if cp == m {
                    cp = 0;
                }
            }
            s[point * n..point * n + n].copy_from_slice(&work);
        }

        let mut stp = if iter == 1 { stp1 } else { STPAWF };
        work.copy_from_slice(&g); // old gradient
        let off = point * n;
        let (info, nfev) = mcsrch(x, &mut f, &mut g, &s[off..off + n], &mut stp, xtol, &mut diag, &mut fg);
        nfun += nfev;
        if info != 1 {
            status = Status::LineSearchFailed(info);
            break;
        }

        npt = off;
        for i in 0..n {
            s[npt + i] *= stp;
            y[npt + i] = g[i] - work[i];
        }
        point += 1;
        if point == m {
            point = 0;
        }

        // sherm 100303: scaled infinity norm.
        let fscale = 1.0 / cmax(0.1, f.abs());
        let mut gnorm = 0.0;
        for i in 0..n {
            let xscale = cmax(1.0, x[i].abs());
            gnorm = cmax(gnorm, g[i].abs() * fscale * xscale);
        }
        converged = gnorm <= eps;
        history.push(f);
        observe(&Iteration {
            iter,
            evaluations: nfun,
            f,
            stp,
            gnorm,
            x,
            g: &g,
            step: &s[npt..npt + n],
        });
        if !converged && iter >= opts.max_iterations {
            status = Status::MaxIterations;
            break;
        }
    }

    Report {
        f,
        iterations: history.len() - 1,
        evaluations: nfun,
        status,
        history,
    }
}

/// Moré–Thuente line search as in Simbody's `mcsrch_`. On return `x`, `f`,
/// `g` hold the last evaluated trial point. Returns `(info, nfev)`.
#[allow(clippy::too_many_arguments)]
fn mcsrch<F: FnMut(&[f64], &mut [f64]) -> f64>(
    x: &mut [f64],
    f: &mut f64,
    g: &mut [f64],
    s: &[f64],
    stp: &mut f64,
    xtol: f64,
    wa: &mut [f64],
    fg: &mut F,
) -> (i32, usize) {
    let n = x.len();
    let mut infoc: i32 = 1;
    // stp <= 0 test as in C: a NaN stp passes.
    if n == 0 || *stp <= 0.0 || FTOL < 0.0 || GTOL < 0.0 || xtol < 0.0 || STPMIN < 0.0 || STPMAX < STPMIN || MAXFEV == 0
    {
        return (7, 0);
    }
    let mut dginit = 0.0;
    for j in 0..n {
        dginit += g[j] * s[j];
    }
    if dginit >= 0.0 {
        return (8, 0);
    }

    let mut brackt = false;
    let mut stage1 = true;
    let mut nfev: usize = 0;
    let finit = *f;
    let dgtest = FTOL * dginit;
    let mut width = STPMAX - STPMIN;
    let mut width1 = 2.0 * width;
    wa.copy_from_slice(x);

    let (mut stx, mut fx, mut dgx) = (0.0, finit, dginit);
    let (mut sty, mut fy, mut dgy) = (0.0, finit, dginit);
    let (mut stmin, mut stmax);

    loop {
        if brackt {
            stmin = cmin(stx, sty);
            stmax = cmax(stx, sty);
        } else {
            stmin = stx;
            stmax = *stp + XTRAPF * (*stp - stx);
        }
        *stp = cmax(*stp, STPMIN);
        *stp = cmin(*stp, STPMAX);
        if (brackt && (*stp <= stmin || *stp >= stmax))
            || nfev + 1 >= MAXFEV // nfev >= maxfev - 1
            || infoc == 0
            || (brackt && stmax - stmin <= xtol * stmax)
        {
            *stp = stx;
        }

        for j in 0..n {
            x[j] = wa[j] + *stp * s[j];
        }
        *f = fg(x, g);

        let mut info: i32 = 0;
        nfev += 1;
        let mut dg = 0.0;
        for j in 0..n {
            dg += g[j] * s[j];
        }
        let ftest1 = finit + *stp * dgtest;

        if (brackt && (*stp <= stmin || *stp >= stmax)) || infoc == 0 {
            info = 6;
        }
        if *stp == STPMAX && *f <= ftest1 && dg <= dgtest {
            info = 5;
        }
        if *stp == STPMIN && (*f > ftest1 || dg >= dgtest) {
            info = 4;
        }
        if nfev >= MAXFEV {
            info = 3;
        }
        if brackt && stmax - stmin <= xtol * stmax {
            info = 2;
        }
        if *f <= ftest1 && dg.abs() <= GTOL * (-dginit) {
            info = 1;
        }
        if info != 0 {
            return (info, nfev);
        }

        if stage1 && *f <= ftest1 && dg >= cmin(FTOL, GTOL) * dginit {
            stage1 = false;
        }

        if stage1 && *f <= fx && *f > ftest1 {
            let mut fm = *f - *stp * dgtest;
            let mut fxm = fx - stx * dgtest;
            let mut fym = fy - sty * dgtest;
            let mut dgm = dg - dgtest;
            let mut dgxm = dgx - dgtest;
            let mut dgym = dgy - dgtest;
            infoc = mcstep(
                &mut stx,
                &mut fxm,
                &mut dgxm,
                &mut sty,
                &mut fym,
                &mut dgym,
                stp,
                &mut fm,
                &mut dgm,
                &mut brackt,
                stmin,
                stmax,
            );
            fx = fxm + stx * dgtest;
            fy = fym + sty * dgtest;
            dgx = dgxm + dgtest;
            dgy = dgym + dgtest;
        } else {
            let mut fp = *f;
            let mut dp = dg;
            infoc = mcstep(
                &mut stx,
                &mut fx,
                &mut dgx,
                &mut sty,
                &mut fy,
                &mut dgy,
                stp,
                &mut fp,
                &mut dp,
                &mut brackt,
                stmin,
                stmax,
            );
            // mcstep never writes fp/dp; *f and dg are re-set next pass.
        }

        if brackt {
            if (sty - stx).abs() >= 0.66 * width1 {
                *stp = stx + (sty - stx) / 2.0;
            }
            width1 = width;
            width = (sty - stx).abs();
        }
    }
}

/// Safeguarded step of Moré–Thuente, as in Simbody's `mcstep_`.
/// Returns info (1..4 = case taken, 9 = bad input; nothing changed then).
#[allow(clippy::too_many_arguments)]
fn mcstep(
    stx: &mut f64,
    fx: &mut f64,
    dx: &mut f64,
    sty: &mut f64,
    fy: &mut f64,
    dy: &mut f64,
    stp: &mut f64,
    fp: &mut f64,
    dp: &mut f64,
    brackt: &mut bool,
    stpmin: f64,
    stpmax: f64,
) -> i32 {
    if (*brackt && (*stp <= cmin(*stx, *sty) || *stp >= cmax(*stx, *sty)))
        || *dx * (*stp - *stx) >= 0.0
        || stpmax < stpmin
    {
        return 9;
    }
    let info;
    let bound;
    let stpf;
    let sgnd = *dp * (*dx / dx.abs());

    if *fp > *fx {
        // Case 1: higher function value; minimum bracketed.
        info = 1;
        bound = true;
        let theta = (*fx - *fp) * 3.0 / (*stp - *stx) + *dx + *dp;
        let s = cmax(cmax(theta.abs(), dx.abs()), dp.abs());
        let d1 = theta / s;
        let mut gamma = s * (d1 * d1 - *dx / s * (*dp / s)).sqrt();
        if *stp < *stx {
            gamma = -gamma;
        }
        let p = gamma - *dx + theta;
        let q = gamma - *dx + gamma + *dp;
        let r = p / q;
        let stpc = *stx + r * (*stp - *stx);
        let stpq = *stx + *dx / ((*fx - *fp) / (*stp - *stx) + *dx) / 2.0 * (*stp - *stx);
        stpf = if (stpc - *stx).abs() < (stpq - *stx).abs() {
            stpc
        } else {
            stpc + (stpq - stpc) / 2.0
        };
        *brackt = true;
    } else if sgnd < 0.0 {
        // Case 2: lower value, derivatives of opposite sign.
        info = 2;
        bound = false;
        let theta = (*fx - *fp) * 3.0 / (*stp - *stx) + *dx + *dp;
        let s = cmax(cmax(theta.abs(), dx.abs()), dp.abs());
        let d1 = theta / s;
        let mut gamma = s * (d1 * d1 - *dx / s * (*dp / s)).sqrt();
        if *stp > *stx {
            gamma = -gamma;
        }
        let p = gamma - *dp + theta;
        let q = gamma - *dp + gamma + *dx;
        let r = p / q;
        let stpc = *stp + r * (*stx - *stp);
        let stpq = *stp + *dp / (*dp - *dx) * (*stx - *stp);
        stpf = if (stpc - *stp).abs() > (stpq - *stp).abs() {
            stpc
        } else {
            stpq
        };
        *brackt = true;
    } else if dp.abs() < dx.abs() {
        // Case 3: lower value, same sign, derivative magnitude decreases.
        info = 3;
        bound = true;
        let theta = (*fx - *fp) * 3.0 / (*stp - *stx) + *dx + *dp;
        let s = cmax(cmax(theta.abs(), dx.abs()), dp.abs());
        let mut d1 = theta / s;
        d1 = d1 * d1 - *dx / s * (*dp / s);
        let mut gamma = s * cmax(0.0, d1).sqrt();
        if *stp > *stx {
            gamma = -gamma;
        }
        let p = gamma - *dp + theta;
        let q = gamma + (*dx - *dp) + gamma;
        let r = p / q;
        let stpc = if r < 0.0 && gamma != 0.0 {
            *stp + r * (*stx - *stp)
        } else if *stp > *stx {
            stpmax
        } else {
            stpmin
        };
        let stpq = *stp + *dp / (*dp - *dx) * (*stx - *stp);
        stpf = if *brackt {
            if (*stp - stpc).abs() < (*stp - stpq).abs() {
                stpc
            } else {
                stpq
            }
        } else if (*stp - stpc).abs() > (*stp - stpq).abs() {
            stpc
        } else {
            stpq
        };
    } else {
        // Case 4: lower value, same sign, derivative magnitude does not decrease.
        info = 4;
        bound = false;
        stpf = if *brackt {
            let theta = (*fp - *fy) * 3.0 / (*sty - *stp) + *dy + *dp;
            let s = cmax(cmax(theta.abs(), dy.abs()), dp.abs());
            let d1 = theta / s;
            let mut gamma = s * (d1 * d1 - *dy / s * (*dp / s)).sqrt();
            if *stp > *sty {
                gamma = -gamma;
            }
            let p = gamma - *dp + theta;
            let q = gamma - *dp + gamma + *dy;
            let r = p / q;
            *stp + r * (*sty - *stp)
        } else if *stp > *stx {
            stpmax
        } else {
            stpmin
        };
    }

    // Update the interval of uncertainty.
    if *fp > *fx {
        *sty = *stp;
        *fy = *fp;
        *dy = *dp;
    } else {
        if sgnd < 0.0 {
            *sty = *stx;
            *fy = *fx;
            *dy = *dx;
        }
        *stx = *stp;
        *fx = *fp;
        *dx = *dp;
    }

    // New step, safeguarded. Simbody writes the factor as the float `.66f`.
    const P66F: f64 = 0.66f32 as f64;
    let mut st = cmin(stpmax, stpf);
    st = cmax(stpmin, st);
    *stp = st;
    if *brackt && bound {
        let d1 = *stx + (*sty - *stx) * P66F;
        *stp = if *sty > *stx { cmin(d1, *stp) } else { cmax(d1, *stp) };
    }
    info
}

#[cfg(test)]
mod tests {
    use super::*;

    // ---------------- test problems ----------------
    // Operation order is mirrored exactly in the C++ oracle harness
    // (/tmp/lbfgs-oracle/main.cpp), so results can be compared bit for bit.

    /// Extended Rosenbrock, f = sum 100(x_{2i+1}-x_{2i}^2)^2 + (1-x_{2i})^2.
    fn rosen(x: &[f64], g: &mut [f64]) -> f64 {
        let mut f = 0.0;
        let mut i = 0;
        while i < x.len() {
            let t1 = 1.0 - x[i];
            let t2 = 10.0 * (x[i + 1] - x[i] * x[i]);
            g[i + 1] = 20.0 * t2;
            g[i] = -2.0 * (x[i] * g[i + 1] + t1);
            f = f + (t1 * t1 + t2 * t2);
            i += 2;
        }
        f
    }

    const LS_N: usize = 8;
    const LS_K: usize = 13;
    fn ls_a(k: usize, j: usize) -> f64 {
        ((k * 7 + j * 3 + 1) % 11) as f64 / 10.0 - 0.5
    }
    /// weights 1 .. 1e4
    const LS_W: [f64; 13] = [
        1.0, 2.0, 5.0, 10.0, 20.0, 50.0, 100.0, 200.0, 500.0, 1000.0, 2000.0, 5000.0, 10000.0,
    ];
    fn ls_xs(j: usize) -> f64 {
        ((j * 5 + 2) % 7) as f64 / 7.0 - 0.4
    }
    fn ls_b(k: usize) -> f64 {
        let jk = k % LS_N;
        let mut r = 0.0;
        for j in 0..LS_N {
            r = r + ls_a(k, j) * ls_xs(j);
        }
        r + 0.3 * ls_xs(jk) * ls_xs(jk) + (((k * 3 + 1) % 5) as f64 - 2.0) * 2e-3
    }
    /// Badly scaled nonlinear least squares: f = 0.5 sum_k w_k r_k^2,
    /// r_k = a_k.x + 0.3 x_{k%n}^2 - b_k, w_k in 1..1e4, f_min ~ 8e-5.
    fn lsq(x: &[f64], g: &mut [f64]) -> f64 {
        let n = x.len();
        let mut f = 0.0;
        for gj in g.iter_mut() {
            *gj = 0.0;
        }
        for k in 0..LS_K {
            let jk = k % n;
            let mut r = 0.0;
            for j in 0..n {
                r = r + ls_a(k, j) * x[j];
            }
            r = r + 0.3 * x[jk] * x[jk] - ls_b(k);
            let wr = LS_W[k] * r;
            f = f + 0.5 * wr * r;
            for j in 0..n {
                g[j] = g[j] + wr * ls_a(k, j);
            }
            g[jk] = g[jk] + wr * (0.6 * x[jk]);
        }
        f
    }

    /// Convex quadratic, A = tridiag(-1, 4+i, -1), b_i = i+1.
    fn quad(x: &[f64], g: &mut [f64]) -> f64 {
        let n = x.len();
        let mut f = 0.0;
        for i in 0..n {
            let mut ax = (4.0 + i as f64) * x[i];
            if i > 0 {
                ax = ax - x[i - 1];
            }
            if i + 1 < n {
                ax = ax - x[i + 1];
            }
            let b = (i + 1) as f64;
            f = f + (0.5 * x[i] * ax - b * x[i]);
            g[i] = ax - b;
        }
        f
    }

    fn rosen_x0() -> Vec<f64> {
        let mut x = vec![0.0; 10];
        for i in (0..10).step_by(2) {
            x[i] = -1.2;
            x[i + 1] = 1.0;
        }
        x
    }

    struct Trace {
        nfun: Vec<usize>,
        f: Vec<f64>,
        stp: Vec<f64>,
        gnorm: Vec<f64>,
        x: Vec<Vec<f64>>,
        g: Vec<Vec<f64>>,
        step: Vec<Vec<f64>>,
    }

    fn run_traced(fg: fn(&[f64], &mut [f64]) -> f64, x: &mut [f64], opts: &Options) -> (Report, Trace) {
        let mut t = Trace {
            nfun: vec![],
            f: vec![],
            stp: vec![],
            gnorm: vec![],
            x: vec![],
            g: vec![],
            step: vec![],
        };
        let r = minimize_observed(x, opts, fg, |it| {
            assert_eq!(it.iter, t.f.len() + 1);
            t.nfun.push(it.evaluations);
            t.f.push(it.f);
            t.stp.push(it.stp);
            t.gnorm.push(it.gnorm);
            t.x.push(it.x.to_vec());
            t.g.push(it.g.to_vec());
            t.step.push(it.step.to_vec());
        });
        (r, t)
    }

    // ---------------- oracle comparison ----------------

    struct OracleCase {
        iterations: usize,
        evaluations: usize,
        status: Status,
        f: f64,
        x: &'static [f64],
        /// nfun after iteration k (k = 0: initial evaluation)
        nfun: &'static [usize],
        /// f after iteration k (k = 0: f(x0))
        fhist: &'static [f64],
        /// accepted step of iterations 1..
        stp: &'static [f64],
        /// scaled infinity-norm of iterations 1..
        gnorm: &'static [f64],
        /// x after iterations 1.. (only for some cases)
        xhist: &'static [&'static [f64]],
    }

    /// Numbers produced by Simbody's own lbfgs.cpp (git HEAD of simbody/simbody,
    /// SimTKmath/Optimizers/src/lbfgs.cpp), compiled unmodified except that its
    /// printing routine `lb1_` was renamed so the harness could supply a
    /// recording `lb1_` (called by lbfgs_ after every iteration when iprint[0] > 0).
    /// Harness: /tmp/lbfgs-oracle (main.cpp + stub headers: Real = double,
    /// reference-BLAS ddot/daxpy as plain loops, SimTK_THROW1 -> std::runtime_error),
    /// built with `g++ -O2 -ffp-contract=off` on x86-64 (-O0 gives identical output);
    /// xtol = pow(DBL_EPSILON, 0.875) as SimTK::SignificantReal; f, g evaluated by the
    /// same problem code as above. Printed with %.17g (exact round trip).
    /// "iterations" = last iteration reported by lb1_ (completed iterations);
    /// "evaluations" = objective calls made inside lbfgs_.
    mod oracle {
        use super::OracleCase;
        use crate::lbfgs::Status;
        // ---- BEGIN ORACLE CONSTANTS (generated by /tmp/lbfgs-oracle/gen.py from oracle.txt) ----
        pub const ROSEN10: OracleCase = OracleCase {
            iterations: 37,
            evaluations: 45,
            status: Status::Converged,
            f: 4.8206296129397219e-18,
            x: &[
                0.99999999905241876,
                0.99999999807910511,
                0.99999999905241876,
                0.99999999807910511,
                0.99999999905241876,
                0.99999999807910511,
                0.99999999905241876,
                0.99999999807910511,
                0.99999999905241876,
                0.99999999807910511,
            ],
            nfun: &[
                1, 3, 4, 5, 6, 7, 8, 9, 10, 11, 13, 14, 15, 16, 17, 19, 20, 21, 23, 25, 26, 27, 28, 29, 31, 33, 34, 35,
                36, 37, 38, 39, 40, 41, 42, 43, 44, 45,
            ],
            fhist: &[
                120.99999999999997,
                20.641247077260157,
                20.627817191555998,
                20.469417397666696,
                20.235730552713477,
                19.646457281117446,
                18.970650804947319,
                17.568455603647386,
                15.000748339085801,
                12.54549347274304,
                11.761232051197258,
                10.172265807397933,
                8.1009692386183794,
                6.7369748528451474,
                5.927181113763984,
                5.1266998499772765,
                4.0712317745583047,
                2.9808796573033054,
                2.5334355224592371,
                2.1959293408147733,
                1.9560345772205177,
                1.525405425709133,
                1.0354323296722632,
                0.68984915407167025,
                0.47341453368687442,
                0.40335578044015519,
                0.3148999033783742,
                0.14663048677266233,
                0.11531256613160817,
                0.046395649146380349,
                0.018985029382359783,
                0.0085988161017245372,
                0.0017110833871615428,
                0.0003257953573731392,
                1.0097135642918388e-05,
                6.1282159976387809e-08,
                3.487026007491001e-12,
                4.8206296129397219e-18,
            ],
            stp: &[
                0.00079032188579359469,
                1.0,
                1.0,
                1.0,
                1.0,
                1.0,
                1.0,
                1.0,
                1.0,
                0.246869693668338,
                1.0,
                1.0,
                1.0,
                1.0,
                0.37092705116398772,
                1.0,
                1.0,
                0.31215703508148118,
                0.19809843820808171,
                1.0,
                1.0,
                1.0,
                1.0,
                0.23647695342144423,
                0.36765327874126552,
                1.0,
                1.0,
                1.0,
                1.0,
                1.0,
                1.0,
                1.0,
                1.0,
                1.0,
                1.0,
                1.0,
                1.0,
            ],
            gnorm: &[
                0.098021210488394322,
                0.085524705279649366,
                0.25097511417371371,
                0.44529680836569141,
                0.82583005618501837,
                1.046710357229494,
                1.1621944876938832,
                0.92007306186706173,
                0.51085134988568848,
                0.82004132847767996,
                1.0865307890878568,
                0.32291668983432636,
                1.151468748853214,
                0.61114499430625746,
                0.87974027222226281,
                1.7686366893430658,
                0.62871032672989868,
                0.38199095555996065,
                1.5590648492240493,
                2.749134517768427,
                2.1643551733825834,
                2.8241777730391853,
                3.0012228465835373,
                2.1485863140686678,
                7.0883088443627722,
                9.2675991242439082,
                4.4178990446780091,
                36.004424751316144,
                1.3017081251074369,
                3.3682281794962492,
                15.254412516023649,
                0.47283358915387497,
                0.26451520140487472,
                0.5429149611462819,
                0.0076544688751483212,
                0.00029911560269278931,
                8.3978039979891701e-08,
            ],
            xhist: &[
                &[
                    -1.0296066014229011,
                    1.0695483259498364,
                    -1.0296066014229011,
                    1.0695483259498364,
                    -1.0296066014229011,
                    1.0695483259498364,
                    -1.0296066014229011,
                    1.0695483259498364,
                    -1.0296066014229011,
                    1.0695483259498364,
                ],
                &[
                    -1.0294685621438624,
                    1.0680643300304533,
                    -1.0294685621438624,
                    1.0680643300304533,
                    -1.0294685621438624,
                    1.0680643300304533,
                    -1.0294685621438624,
                    1.0680643300304533,
                    -1.0294685621438624,
                    1.0680643300304533,
                ],
                &[
                    -1.0231946494738242,
                    1.0445463457863566,
                    -1.0231946494738242,
                    1.0445463457863566,
                    -1.0231946494738242,
                    1.0445463457863566,
                    -1.0231946494738242,
                    1.0445463457863566,
                    -1.0231946494738242,
                    1.0445463457863566,
                ],
                &[
                    -1.0080438111320589,
                    1.0039432452958528,
                    -1.0080438111320589,
                    1.0039432452958528,
                    -1.0080438111320589,
                    1.0039432452958528,
                    -1.0080438111320589,
                    1.0039432452958528,
                    -1.0080438111320589,
                    1.0039432452958528,
                ],
                &[
                    -0.95591323311306853,
                    0.88156841972651423,
                    -0.95591323311306853,
                    0.88156841972651423,
                    -0.95591323311306853,
                    0.88156841972651423,
                    -0.95591323311306853,
                    0.88156841972651423,
                    -0.95591323311306853,
                    0.88156841972651423,
                ],
                &[
                    -0.89551366257161313,
                    0.75709406590024586,
                    -0.89551366257161313,
                    0.75709406590024586,
                    -0.89551366257161313,
                    0.75709406590024586,
                    -0.89551366257161313,
                    0.75709406590024586,
                    -0.89551366257161313,
                    0.75709406590024586,
                ],
                &[
                    -0.79911190885758843,
                    0.58595974594383571,
                    -0.79911190885758843,
                    0.58595974594383571,
                    -0.79911190885758843,
                    0.58595974594383571,
                    -0.79911190885758843,
                    0.58595974594383571,
                    -0.79911190885758843,
                    0.58595974594383571,
                ],
                &[
                    -0.69050368109941729,
                    0.43906643593294725,
                    -0.69050368109941729,
                    0.43906643593294725,
                    -0.69050368109941729,
                    0.43906643593294725,
                    -0.69050368109941729,
                    0.43906643593294725,
                    -0.69050368109941729,
                    0.43906643593294725,
                ],
                &[
                    -0.5777451523357946,
                    0.31971148930811993,
                    -0.5777451523357946,
                    0.31971148930811993,
                    -0.5777451523357946,
                    0.31971148930811993,
                    -0.5777451523357946,
                    0.31971148930811993,
                    -0.5777451523357946,
                    0.31971148930811993,
                ],
                &[
                    -0.49672491898435889,
                    0.21326014258505754,
                    -0.49672491898435889,
                    0.21326014258505754,
                    -0.49672491898435889,
                    0.21326014258505754,
                    -0.49672491898435889,
                    0.21326014258505754,
                    -0.49672491898435889,
                    0.21326014258505754,
                ],
                &[
                    -0.31493721386468909,
                    0.043923048704235412,
                    -0.31493721386468909,
                    0.043923048704235412,
                    -0.31493721386468909,
                    0.043923048704235412,
                    -0.31493721386468909,
                    0.043923048704235412,
                    -0.31493721386468909,
                    0.043923048704235412,
                ],
                &[
                    -0.27285208735922117,
                    0.073804744451807736,
                    -0.27285208735922117,
                    0.073804744451807736,
                    -0.27285208735922117,
                    0.073804744451807736,
                    -0.27285208735922117,
                    0.073804744451807736,
                    -0.27285208735922117,
                    0.073804744451807736,
                ],
                &[
                    -0.094052655445723499,
                    -0.029941178027913851,
                    -0.094052655445723499,
                    -0.029941178027913851,
                    -0.094052655445723499,
                    -0.029941178027913851,
                    -0.094052655445723499,
                    -0.029941178027913851,
                    -0.094052655445723499,
                    -0.029941178027913851,
                ],
                &[
                    -0.07360717434918651,
                    -0.012693819224445697,
                    -0.07360717434918651,
                    -0.012693819224445697,
                    -0.07360717434918651,
                    -0.012693819224445697,
                    -0.07360717434918651,
                    -0.012693819224445697,
                    -0.07360717434918651,
                    -0.012693819224445697,
                ],
                &[
                    0.012839418090753923,
                    -0.022385970951195037,
                    0.012839418090753923,
                    -0.022385970951195037,
                    0.012839418090753923,
                    -0.022385970951195037,
                    0.012839418090753923,
                    -0.022385970951195037,
                    0.012839418090753923,
                    -0.022385970951195037,
                ],
                &[
                    0.17257793220944481,
                    -0.0062195067508277503,
                    0.17257793220944481,
                    -0.0062195067508277503,
                    0.17257793220944481,
                    -0.0062195067508277503,
                    0.17257793220944481,
                    -0.0062195067508277503,
                    0.17257793220944481,
                    -0.0062195067508277503,
                ],
                &[
                    0.22872664626539535,
                    0.055939889307324811,
                    0.22872664626539535,
                    0.055939889307324811,
                    0.22872664626539535,
                    0.055939889307324811,
                    0.22872664626539535,
                    0.055939889307324811,
                    0.22872664626539535,
                    0.055939889307324811,
                ],
                &[
                    0.28982695280127696,
                    0.079160915289704856,
                    0.28982695280127696,
                    0.079160915289704856,
                    0.28982695280127696,
                    0.079160915289704856,
                    0.28982695280127696,
                    0.079160915289704856,
                    0.28982695280127696,
                    0.079160915289704856,
                ],
                &[
                    0.35977867888294562,
                    0.11232271654553744,
                    0.35977867888294562,
                    0.11232271654553744,
                    0.35977867888294562,
                    0.11232271654553744,
                    0.35977867888294562,
                    0.11232271654553744,
                    0.35977867888294562,
                    0.11232271654553744,
                ],
                &[
                    0.43527371224037548,
                    0.16257619369658971,
                    0.43527371224037548,
                    0.16257619369658971,
                    0.43527371224037548,
                    0.16257619369658971,
                    0.43527371224037548,
                    0.16257619369658971,
                    0.43527371224037548,
                    0.16257619369658971,
                ],
                &[
                    0.47290322158456805,
                    0.20712986136186595,
                    0.47290322158456805,
                    0.20712986136186595,
                    0.47290322158456805,
                    0.20712986136186595,
                    0.47290322158456805,
                    0.20712986136186595,
                    0.47290322158456805,
                    0.20712986136186595,
                ],
                &[
                    0.56906097379189868,
                    0.30920916703825108,
                    0.56906097379189868,
                    0.30920916703825108,
                    0.56906097379189868,
                    0.30920916703825108,
                    0.56906097379189868,
                    0.30920916703825108,
                    0.56906097379189868,
                    0.30920916703825108,
                ],
                &[
                    0.6323265255225391,
                    0.40511513667070809,
                    0.6323265255225391,
                    0.40511513667070809,
                    0.6323265255225391,
                    0.40511513667070809,
                    0.6323265255225391,
                    0.40511513667070809,
                    0.6323265255225391,
                    0.40511513667070809,
                ],
                &[
                    0.6965262620841064,
                    0.48006297383305319,
                    0.6965262620841064,
                    0.48006297383305319,
                    0.6965262620841064,
                    0.48006297383305319,
                    0.6965262620841064,
                    0.48006297383305319,
                    0.6965262620841064,
                    0.48006297383305319,
                ],
                &[
                    0.739931931595181,
                    0.53608183991765634,
                    0.739931931595181,
                    0.53608183991765634,
                    0.739931931595181,
                    0.53608183991765634,
                    0.739931931595181,
                    0.53608183991765634,
                    0.739931931595181,
                    0.53608183991765634,
                ],
                &[
                    0.77389320588051813,
                    0.58802230656501253,
                    0.77389320588051813,
                    0.58802230656501253,
                    0.77389320588051813,
                    0.58802230656501253,
                    0.77389320588051813,
                    0.58802230656501253,
                    0.77389320588051813,
                    0.58802230656501253,
                ],
                &[
                    0.83133330801461969,
                    0.68815256269514269,
                    0.83133330801461969,
                    0.68815256269514269,
                    0.83133330801461969,
                    0.68815256269514269,
                    0.83133330801461969,
                    0.68815256269514269,
                    0.83133330801461969,
                    0.68815256269514269,
                ],
                &[
                    0.90648935739557812,
                    0.8097570564649792,
                    0.90648935739557812,
                    0.8097570564649792,
                    0.90648935739557812,
                    0.8097570564649792,
                    0.90648935739557812,
                    0.8097570564649792,
                    0.90648935739557812,
                    0.8097570564649792,
                ],
                &[
                    0.90389189041396245,
                    0.81636969549357297,
                    0.90389189041396245,
                    0.81636969549357297,
                    0.90389189041396245,
                    0.81636969549357297,
                    0.90389189041396245,
                    0.81636969549357297,
                    0.90389189041396245,
                    0.81636969549357297,
                ],
                &[
                    0.93959517320415964,
                    0.88162145747778153,
                    0.93959517320415964,
                    0.88162145747778153,
                    0.93959517320415964,
                    0.88162145747778153,
                    0.93959517320415964,
                    0.88162145747778153,
                    0.93959517320415964,
                    0.88162145747778153,
                ],
                &[
                    0.98680433127314859,
                    0.96985132850682509,
                    0.98680433127314859,
                    0.96985132850682509,
                    0.98680433127314859,
                    0.96985132850682509,
                    0.98680433127314859,
                    0.96985132850682509,
                    0.98680433127314859,
                    0.96985132850682509,
                ],
                &[
                    0.98162511439018374,
                    0.96337384986894858,
                    0.98162511439018374,
                    0.96337384986894858,
                    0.98162511439018374,
                    0.96337384986894858,
                    0.98162511439018374,
                    0.96337384986894858,
                    0.98162511439018374,
                    0.96337384986894858,
                ],
                &[
                    0.99199910003754932,
                    0.9839552251643704,
                    0.99199910003754932,
                    0.9839552251643704,
                    0.99199910003754932,
                    0.9839552251643704,
                    0.99199910003754932,
                    0.9839552251643704,
                    0.99199910003754932,
                    0.9839552251643704,
                ],
                &[
                    0.99964343937578326,
                    0.99914944529494698,
                    0.99964343937578326,
                    0.99914944529494698,
                    0.99964343937578326,
                    0.99914944529494698,
                    0.99964343937578326,
                    0.99914944529494698,
                    0.99964343937578326,
                    0.99914944529494698,
                ],
                &[
                    0.99989013525855952,
                    0.99978164703079631,
                    0.99989013525855952,
                    0.99978164703079631,
                    0.99989013525855952,
                    0.99978164703079631,
                    0.99989013525855952,
                    0.99978164703079631,
                    0.99989013525855952,
                    0.99978164703079631,
                ],
                &[
                    1.0000004104771423,
                    1.0000007482279987,
                    1.0000004104771423,
                    1.0000007482279987,
                    1.0000004104771423,
                    1.0000007482279987,
                    1.0000004104771423,
                    1.0000007482279987,
                    1.0000004104771423,
                    1.0000007482279987,
                ],
                &[
                    0.99999999905241876,
                    0.99999999807910511,
                    0.99999999905241876,
                    0.99999999807910511,
                    0.99999999905241876,
                    0.99999999807910511,
                    0.99999999905241876,
                    0.99999999807910511,
                    0.99999999905241876,
                    0.99999999807910511,
                ],
            ],
        };
        pub const ROSEN10_M5: OracleCase = OracleCase {
            iterations: 37,
            evaluations: 48,
            status: Status::Converged,
            f: 6.7180714853701533e-16,
            x: &[
                0.99999998980104188,
                0.99999997905124194,
                0.99999998980104188,
                0.99999997905124194,
                0.99999998980104188,
                0.99999997905124194,
                0.99999998980104188,
                0.99999997905124194,
                0.99999998980104188,
                0.99999997905124194,
            ],
            nfun: &[
                1, 3, 4, 5, 6, 7, 8, 9, 10, 12, 13, 14, 16, 18, 19, 20, 22, 24, 25, 26, 28, 30, 31, 32, 34, 35, 36, 37,
                39, 40, 41, 42, 43, 44, 45, 46, 47, 48,
            ],
            fhist: &[
                120.99999999999997,
                20.641247077260157,
                20.627817191555998,
                20.469417397666696,
                20.235730552713477,
                19.646457281117446,
                18.970650804947319,
                17.510180739785955,
                13.921918020901851,
                12.883061375394396,
                11.39021216281877,
                9.0151498355968958,
                8.187242782292266,
                7.3569626095395622,
                6.3090103621859628,
                4.7263987742363094,
                4.1257371873467514,
                3.735263687728287,
                2.9651616511677323,
                2.1510301546711132,
                1.7932268616688543,
                1.5748279945055299,
                1.1683855247429171,
                0.76027853401824452,
                0.57348831210569107,
                0.48563869557651518,
                0.30569264759197851,
                0.17691817169356677,
                0.11712681384276435,
                0.054803194419047796,
                0.045429048933014735,
                0.0038278870391445785,
                0.0018064332005806962,
                0.00011637410710835548,
                3.3362202963793813e-06,
                1.9884219110194703e-08,
                3.540055261982279e-10,
                6.7180714853701533e-16,
            ],
            stp: &[
                0.00079032188579359469,
                1.0,
                1.0,
                1.0,
                1.0,
                1.0,
                1.0,
                1.0,
                0.38419692849441078,
                1.0,
                1.0,
                0.32428592026521819,
                0.37186323061206017,
                1.0,
                1.0,
                0.30916571475564081,
                0.52331959962197661,
                1.0,
                1.0,
                0.28076519404872996,
                0.50429617925237691,
                1.0,
                1.0,
                0.33821174911839347,
                1.0,
                1.0,
                1.0,
                0.50051562252582427,
                1.0,
                1.0,
                1.0,
                1.0,
                1.0,
                1.0,
                1.0,
                1.0,
                1.0,
            ],
            gnorm: &[
                0.098021210488394322,
                0.085524705279649366,
                0.25097511417371371,
                0.44529680836569141,
                0.82583005618501837,
                1.046710357229494,
                1.1567113268974427,
                0.47044405718741134,
                0.86451120673946424,
                1.0120139034409377,
                0.41547153193731512,
                0.54308318752934304,
                0.90636079402687586,
                1.0954650906223176,
                0.40741333967097704,
                0.91840687487238437,
                1.496685408238686,
                1.6075377341182422,
                0.56394711551344956,
                1.5180146447077514,
                2.5688984646114257,
                2.9632244485967041,
                1.1309430061299959,
                3.2177529863640113,
                11.435904345211179,
                4.1183423337541543,
                3.4243394925756347,
                15.574894379215641,
                21.602535766096629,
                28.825874944177613,
                7.270412495351958,
                1.7607626702259114,
                0.71796039496834885,
                0.21553259409080985,
                0.013041438265132146,
                0.0024684392424619357,
                1.9993885255853134e-06,
            ],
            xhist: &[],
        };
        pub const ROSEN10_EPS0: OracleCase = OracleCase {
            iterations: 39,
            evaluations: 47,
            status: Status::Converged,
            f: 0.0,
            x: &[1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0],
            nfun: &[
                1, 3, 4, 5, 6, 7, 8, 9, 10, 11, 13, 14, 15, 16, 17, 19, 20, 21, 23, 25, 26, 27, 28, 29, 31, 33, 34, 35,
                36, 37, 38, 39, 40, 41, 42, 43, 44, 45, 46, 47,
            ],
            fhist: &[
                120.99999999999997,
                20.641247077260157,
                20.627817191555998,
                20.469417397666696,
                20.235730552713477,
                19.646457281117446,
                18.970650804947319,
                17.568455603647386,
                15.000748339085801,
                12.54549347274304,
                11.761232051197258,
                10.172265807397933,
                8.1009692386183794,
                6.7369748528451474,
                5.927181113763984,
                5.1266998499772765,
                4.0712317745583047,
                2.9808796573033054,
                2.5334355224592371,
                2.1959293408147733,
                1.9560345772205177,
                1.525405425709133,
                1.0354323296722632,
                0.68984915407167025,
                0.47341453368687442,
                0.40335578044015519,
                0.3148999033783742,
                0.14663048677266233,
                0.11531256613160817,
                0.046395649146380349,
                0.018985029382359783,
                0.0085988161017245372,
                0.0017110833871615428,
                0.0003257953573731392,
                1.0097135642918388e-05,
                6.1282159976387809e-08,
                3.487026007491001e-12,
                4.8206296129397219e-18,
                6.8246479439542842e-24,
                0.0,
            ],
            stp: &[
                0.00079032188579359469,
                1.0,
                1.0,
                1.0,
                1.0,
                1.0,
                1.0,
                1.0,
                1.0,
                0.246869693668338,
                1.0,
                1.0,
                1.0,
                1.0,
                0.37092705116398772,
                1.0,
                1.0,
                0.31215703508148118,
                0.19809843820808171,
                1.0,
                1.0,
                1.0,
                1.0,
                0.23647695342144423,
                0.36765327874126552,
                1.0,
                1.0,
                1.0,
                1.0,
                1.0,
                1.0,
                1.0,
                1.0,
                1.0,
                1.0,
                1.0,
                1.0,
                1.0,
                1.0,
            ],
            gnorm: &[
                0.098021210488394322,
                0.085524705279649366,
                0.25097511417371371,
                0.44529680836569141,
                0.82583005618501837,
                1.046710357229494,
                1.1621944876938832,
                0.92007306186706173,
                0.51085134988568848,
                0.82004132847767996,
                1.0865307890878568,
                0.32291668983432636,
                1.151468748853214,
                0.61114499430625746,
                0.87974027222226281,
                1.7686366893430658,
                0.62871032672989868,
                0.38199095555996065,
                1.5590648492240493,
                2.749134517768427,
                2.1643551733825834,
                2.8241777730391853,
                3.0012228465835373,
                2.1485863140686678,
                7.0883088443627722,
                9.2675991242439082,
                4.4178990446780091,
                36.004424751316144,
                1.3017081251074369,
                3.3682281794962492,
                15.254412516023649,
                0.47283358915387497,
                0.26451520140487472,
                0.5429149611462819,
                0.0076544688751483212,
                0.00029911560269278931,
                8.3978039979891701e-08,
                2.0741630635233786e-10,
                0.0,
            ],
            xhist: &[],
        };
        pub const LSQ8: OracleCase = OracleCase {
            iterations: 32,
            evaluations: 34,
            status: Status::Converged,
            f: 8.0481060344050914e-05,
            x: &[
                -0.10501892735937658,
                -0.39626097316445236,
                0.31863123096280688,
                0.037553122406235921,
                -0.25552184170240977,
                0.45753139040748253,
                0.173424185952716,
                -0.11914260329952539,
            ],
            nfun: &[
                1, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16, 17, 18, 19, 20, 21, 22, 23, 24, 25, 26, 27, 28, 29,
                30, 31, 32, 33, 34,
            ],
            fhist: &[
                586.97040737276143,
                48.262618387138161,
                19.032605635735752,
                8.2400614214283951,
                7.5329102041711407,
                5.0955082283451967,
                4.3142402340680315,
                2.4918298954475837,
                1.4474551837514138,
                0.83014604224004829,
                0.59290510110447148,
                0.46123609452071229,
                0.32797108941883563,
                0.23399829901928651,
                0.14909429050086637,
                0.10389265760970802,
                0.037224548191763407,
                0.016428209555366145,
                0.014106589856942573,
                0.01334376758597162,
                0.012031984745958452,
                0.010084495221203322,
                0.005703862950973089,
                0.0016067998982847009,
                0.00032185897706158621,
                9.8789920801917346e-05,
                8.1287675304714732e-05,
                8.0630437870540315e-05,
                8.0485281285565721e-05,
                8.0481274839831778e-05,
                8.0481068266075929e-05,
                8.0481060733798135e-05,
                8.0481060344050914e-05,
            ],
            stp: &[
                0.00011498207525183103,
                1.0,
                1.0,
                1.0,
                1.0,
                1.0,
                1.0,
                1.0,
                1.0,
                1.0,
                1.0,
                1.0,
                1.0,
                1.0,
                1.0,
                1.0,
                1.0,
                1.0,
                1.0,
                1.0,
                1.0,
                1.0,
                1.0,
                1.0,
                1.0,
                1.0,
                1.0,
                1.0,
                1.0,
                1.0,
                1.0,
                1.0,
            ],
            gnorm: &[
                7.7591668803573244,
                10.413127917305864,
                5.2367828032430657,
                5.1677774211670693,
                3.4729381716250582,
                4.1501288292851664,
                6.6534392973168082,
                11.196032527691894,
                11.174818796731534,
                10.703293061804519,
                12.950761384912106,
                15.214762764031628,
                11.481550693276132,
                32.486767156632752,
                47.465575061411521,
                38.73878475704214,
                8.9177108335048683,
                4.4372211570499553,
                5.4242379771902041,
                12.092200194711282,
                16.925245221817423,
                20.189887653473676,
                14.967738416765794,
                4.941909733803687,
                0.79860071957158496,
                0.29639485366372392,
                0.10266340132714513,
                0.014557914340697919,
                0.0050472695208262502,
                0.00045885149697305616,
                0.00013706881030058418,
                8.6223461368689636e-06,
            ],
            xhist: &[
                &[
                    -0.16399061486121347,
                    0.089092064941934362,
                    0.11493287606443184,
                    0.072355184898505231,
                    -0.17162138151271752,
                    0.084271225552288637,
                    0.10835974269996973,
                    -0.15726751201860145,
                ],
                &[
                    -0.16933522844043397,
                    0.0507913423773848,
                    0.12971492258748835,
                    0.1054267425917209,
                    -0.17517395622786328,
                    0.054899704286712411,
                    0.13289721731615481,
                    -0.16971486393941687,
                ],
                &[
                    -0.17282986407448148,
                    0.0078034881169891102,
                    0.15091964286088058,
                    0.13040805881371859,
                    -0.17734446125189238,
                    0.023758288081678992,
                    0.16517101419996677,
                    -0.17905545027266395,
                ],
                &[
                    -0.1722660897324427,
                    0.0036763414747632579,
                    0.15745218101521513,
                    0.12245500701355744,
                    -0.1764487375849727,
                    0.022886981854569326,
                    0.17299247935323456,
                    -0.17782459413140334,
                ],
                &[
                    -0.16928712016648603,
                    -0.025801780693118524,
                    0.19009953921707559,
                    0.06990062108067388,
                    -0.16223236055857523,
                    0.035596604055392,
                    0.2229016760878014,
                    -0.18136451476670451,
                ],
                &[
                    -0.164426246692704,
                    -0.049069550477641624,
                    0.19374262074343973,
                    0.050381122380536394,
                    -0.14715845574535583,
                    0.060685864308696186,
                    0.24475984821629557,
                    -0.19442713180591936,
                ],
                &[
                    -0.12654225066557873,
                    -0.1268290784133001,
                    0.19768095223374593,
                    0.020107365417397997,
                    -0.10640735325899525,
                    0.17568687141780925,
                    0.31126151915037342,
                    -0.22344617740948411,
                ],
                &[
                    -0.07637795186799963,
                    -0.18812891246131438,
                    0.20089936323106727,
                    0.024562592384766508,
                    -0.10083497369031781,
                    0.29032137170254624,
                    0.36096205303628709,
                    -0.2161464276987981,
                ],
                &[
                    -0.04796689198469193,
                    -0.22940559431292973,
                    0.19138539962987539,
                    0.046504110635317002,
                    -0.12536951958202949,
                    0.36192405822559715,
                    0.37238474667567806,
                    -0.19670891912802982,
                ],
                &[
                    -0.0417408898153327,
                    -0.24483400071257652,
                    0.1843364731570952,
                    0.060297729851230192,
                    -0.15950909225663346,
                    0.38017161909102348,
                    0.36057443399044986,
                    -0.17540806633579556,
                ],
                &[
                    -0.042053970327407354,
                    -0.26636658549236802,
                    0.18203718601830651,
                    0.059524972965356242,
                    -0.19007281602446541,
                    0.393505189927571,
                    0.34926891008490807,
                    -0.16118279944227082,
                ],
                &[
                    -0.050472598315890793,
                    -0.30014115388292351,
                    0.18399829556665359,
                    0.04996700759695142,
                    -0.22947274796624828,
                    0.41060673264142339,
                    0.33013421465856208,
                    -0.14499704079723774,
                ],
                &[
                    -0.065791287382050756,
                    -0.32729755230542984,
                    0.19538604232073165,
                    0.041745758810024375,
                    -0.24538567605088432,
                    0.4273169460965488,
                    0.31081583624433012,
                    -0.13377096837022664,
                ],
                &[
                    -0.093253956700559582,
                    -0.36612029279159847,
                    0.21621803137284107,
                    0.030493098242530679,
                    -0.26133795877908095,
                    0.44962066423626385,
                    0.27772102186980346,
                    -0.11733104127279456,
                ],
                &[
                    -0.11351524233511845,
                    -0.38496794106901516,
                    0.23254165240796262,
                    0.027273315736214904,
                    -0.26482360410857803,
                    0.45864260555379416,
                    0.2532707807002233,
                    -0.10640900402681953,
                ],
                &[
                    -0.14231822387605245,
                    -0.40610408077889415,
                    0.26394436803264631,
                    0.031059855499960157,
                    -0.2632784762757715,
                    0.46984732254070016,
                    0.21472794483185098,
                    -0.086578246700733261,
                ],
                &[
                    -0.15012603197482335,
                    -0.40561190710719713,
                    0.27764379096977493,
                    0.036778844170134127,
                    -0.25787467615972293,
                    0.4661292698644649,
                    0.1974797665015702,
                    -0.082853489518295131,
                ],
                &[
                    -0.14826623340081219,
                    -0.40087595310214985,
                    0.27989894279388261,
                    0.038975258433480688,
                    -0.25251904884528265,
                    0.46350713003803395,
                    0.19841030181899819,
                    -0.084545797948888904,
                ],
                &[
                    -0.14625096556523423,
                    -0.40023019277912913,
                    0.28075016564655808,
                    0.039096012257845654,
                    -0.25203055628200055,
                    0.46328355335748478,
                    0.19891890208471763,
                    -0.085575366708769002,
                ],
                &[
                    -0.14197681898423187,
                    -0.39827271088903438,
                    0.28299100965116408,
                    0.039008667654506272,
                    -0.2511346651298938,
                    0.46178222764573157,
                    0.19925000626107109,
                    -0.088559483917636489,
                ],
                &[
                    -0.13617187236482856,
                    -0.39750985820449364,
                    0.28783328295547345,
                    0.038703990428113406,
                    -0.25112164154209388,
                    0.46101242473485182,
                    0.19715188281933066,
                    -0.092768149433982303,
                ],
                &[
                    -0.12255023671170284,
                    -0.39623749988314777,
                    0.30086136968896066,
                    0.038001040630066832,
                    -0.25197959637662865,
                    0.45902327399374732,
                    0.18908247931288213,
                    -0.10353982932383499,
                ],
                &[
                    -0.10742214023745016,
                    -0.39575188894572561,
                    0.31657394857201127,
                    0.037510418736286452,
                    -0.25369997363128699,
                    0.4573697381814405,
                    0.17720464419291401,
                    -0.11631478306979109,
                ],
                &[
                    -0.10263393694076989,
                    -0.39556802979739081,
                    0.32155175687861798,
                    0.037516269317117684,
                    -0.25495224366204594,
                    0.45668493383974534,
                    0.17223663472464287,
                    -0.1208720597042889,
                ],
                &[
                    -0.10399916344949632,
                    -0.39612444059955421,
                    0.31994584132558967,
                    0.037573711822881786,
                    -0.25553667773704763,
                    0.45728889056300426,
                    0.17262131948157847,
                    -0.1199011448255818,
                ],
                &[
                    -0.10496816640000985,
                    -0.39629682755891399,
                    0.3187646369222974,
                    0.037572337016431222,
                    -0.25559983604302755,
                    0.4575525128090065,
                    0.17330766447968413,
                    -0.11913405110780687,
                ],
                &[
                    -0.10503510065743048,
                    -0.39629261586826098,
                    0.31864725113102721,
                    0.037562583328973151,
                    -0.25556225781686309,
                    0.45756204403384831,
                    0.17339956205969179,
                    -0.11909938114930413,
                ],
                &[
                    -0.10502784861728352,
                    -0.39626155248636385,
                    0.3186165914806306,
                    0.037554720183359161,
                    -0.25552441281597543,
                    0.45753554028465482,
                    0.17343538359205146,
                    -0.11913027499131983,
                ],
                &[
                    -0.10501879290660956,
                    -0.39626112408847358,
                    0.31862883755859223,
                    0.037553482994800103,
                    -0.25552207935851734,
                    0.45753269894615073,
                    0.17342657457315064,
                    -0.11914149195777547,
                ],
                &[
                    -0.10501822260628399,
                    -0.39626044341517014,
                    0.31863114169150009,
                    0.037553203522886845,
                    -0.25552164958283119,
                    0.45753107995732839,
                    0.17342449578690455,
                    -0.1191431414737187,
                ],
                &[
                    -0.10501871811728775,
                    -0.39626089980069207,
                    0.31863132171520864,
                    0.037553142063239051,
                    -0.25552182351321379,
                    0.45753135122079819,
                    0.17342416289164492,
                    -0.11914276005806496,
                ],
                &[
                    -0.10501892735937658,
                    -0.39626097316445236,
                    0.31863123096280688,
                    0.037553122406235921,
                    -0.25552184170240977,
                    0.45753139040748253,
                    0.173424185952716,
                    -0.11914260329952539,
                ],
            ],
        };
        pub const LSQ8_EPS0: OracleCase = OracleCase {
            iterations: 34,
            evaluations: 56,
            status: Status::LineSearchFailed(3),
            f: 8.048106034297445e-05,
            x: &[
                -0.1050189358163682,
                -0.39626097367714863,
                0.31863122227909618,
                0.037553121660899406,
                -0.25552183987332594,
                0.45753139106487073,
                0.17342419248148505,
                -0.1191425972806272,
            ],
            nfun: &[
                1, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16, 17, 18, 19, 20, 21, 22, 23, 24, 25, 26, 27, 28, 29,
                30, 31, 32, 33, 34, 35, 36,
            ],
            fhist: &[
                586.97040737276143,
                48.262618387138161,
                19.032605635735752,
                8.2400614214283951,
                7.5329102041711407,
                5.0955082283451967,
                4.3142402340680315,
                2.4918298954475837,
                1.4474551837514138,
                0.83014604224004829,
                0.59290510110447148,
                0.46123609452071229,
                0.32797108941883563,
                0.23399829901928651,
                0.14909429050086637,
                0.10389265760970802,
                0.037224548191763407,
                0.016428209555366145,
                0.014106589856942573,
                0.01334376758597162,
                0.012031984745958452,
                0.010084495221203322,
                0.005703862950973089,
                0.0016067998982847009,
                0.00032185897706158621,
                9.8789920801917346e-05,
                8.1287675304714732e-05,
                8.0630437870540315e-05,
                8.0485281285565721e-05,
                8.0481274839831778e-05,
                8.0481068266075929e-05,
                8.0481060733798135e-05,
                8.0481060344050914e-05,
                8.0481060342984276e-05,
                8.0481060342976537e-05,
            ],
            stp: &[
                0.00011498207525183103,
                1.0,
                1.0,
                1.0,
                1.0,
                1.0,
                1.0,
                1.0,
                1.0,
                1.0,
                1.0,
                1.0,
                1.0,
                1.0,
                1.0,
                1.0,
                1.0,
                1.0,
                1.0,
                1.0,
                1.0,
                1.0,
                1.0,
                1.0,
                1.0,
                1.0,
                1.0,
                1.0,
                1.0,
                1.0,
                1.0,
                1.0,
                1.0,
                1.0,
            ],
            gnorm: &[
                7.7591668803573244,
                10.413127917305864,
                5.2367828032430657,
                5.1677774211670693,
                3.4729381716250582,
                4.1501288292851664,
                6.6534392973168082,
                11.196032527691894,
                11.174818796731534,
                10.703293061804519,
                12.950761384912106,
                15.214762764031628,
                11.481550693276132,
                32.486767156632752,
                47.465575061411521,
                38.73878475704214,
                8.9177108335048683,
                4.4372211570499553,
                5.4242379771902041,
                12.092200194711282,
                16.925245221817423,
                20.189887653473676,
                14.967738416765794,
                4.941909733803687,
                0.79860071957158496,
                0.29639485366372392,
                0.10266340132714513,
                0.014557914340697919,
                0.0050472695208262502,
                0.00045885149697305616,
                0.00013706881030058418,
                8.6223461368689636e-06,
                4.8361544220665298e-07,
                2.3094282736169092e-09,
            ],
            xhist: &[
                &[
                    -0.16399061486121347,
                    0.089092064941934362,
                    0.11493287606443184,
                    0.072355184898505231,
                    -0.17162138151271752,
                    0.084271225552288637,
                    0.10835974269996973,
                    -0.15726751201860145,
                ],
                &[
                    -0.16933522844043397,
                    0.0507913423773848,
                    0.12971492258748835,
                    0.1054267425917209,
                    -0.17517395622786328,
                    0.054899704286712411,
                    0.13289721731615481,
                    -0.16971486393941687,
                ],
                &[
                    -0.17282986407448148,
                    0.0078034881169891102,
                    0.15091964286088058,
                    0.13040805881371859,
                    -0.17734446125189238,
                    0.023758288081678992,
                    0.16517101419996677,
                    -0.17905545027266395,
                ],
                &[
                    -0.1722660897324427,
                    0.0036763414747632579,
                    0.15745218101521513,
                    0.12245500701355744,
                    -0.1764487375849727,
                    0.022886981854569326,
                    0.17299247935323456,
                    -0.17782459413140334,
                ],
                &[
                    -0.16928712016648603,
                    -0.025801780693118524,
                    0.19009953921707559,
                    0.06990062108067388,
                    -0.16223236055857523,
                    0.035596604055392,
                    0.2229016760878014,
                    -0.18136451476670451,
                ],
                &[
                    -0.164426246692704,
                    -0.049069550477641624,
                    0.19374262074343973,
                    0.050381122380536394,
                    -0.14715845574535583,
                    0.060685864308696186,
                    0.24475984821629557,
                    -0.19442713180591936,
                ],
                &[
                    -0.12654225066557873,
                    -0.1268290784133001,
                    0.19768095223374593,
                    0.020107365417397997,
                    -0.10640735325899525,
                    0.17568687141780925,
                    0.31126151915037342,
                    -0.22344617740948411,
                ],
                &[
                    -0.07637795186799963,
                    -0.18812891246131438,
                    0.20089936323106727,
                    0.024562592384766508,
                    -0.10083497369031781,
                    0.29032137170254624,
                    0.36096205303628709,
                    -0.2161464276987981,
                ],
                &[
                    -0.04796689198469193,
                    -0.22940559431292973,
                    0.19138539962987539,
                    0.046504110635317002,
                    -0.12536951958202949,
                    0.36192405822559715,
                    0.37238474667567806,
                    -0.19670891912802982,
                ],
                &[
                    -0.0417408898153327,
                    -0.24483400071257652,
                    0.1843364731570952,
                    0.060297729851230192,
                    -0.15950909225663346,
                    0.38017161909102348,
                    0.36057443399044986,
                    -0.17540806633579556,
                ],
                &[
                    -0.042053970327407354,
                    -0.26636658549236802,
                    0.18203718601830651,
                    0.059524972965356242,
                    -0.19007281602446541,
                    0.393505189927571,
                    0.34926891008490807,
                    -0.16118279944227082,
                ],
                &[
                    -0.050472598315890793,
                    -0.30014115388292351,
                    0.18399829556665359,
                    0.04996700759695142,
                    -0.22947274796624828,
                    0.41060673264142339,
                    0.33013421465856208,
                    -0.14499704079723774,
                ],
                &[
                    -0.065791287382050756,
                    -0.32729755230542984,
                    0.19538604232073165,
                    0.041745758810024375,
                    -0.24538567605088432,
                    0.4273169460965488,
                    0.31081583624433012,
                    -0.13377096837022664,
                ],
                &[
                    -0.093253956700559582,
                    -0.36612029279159847,
                    0.21621803137284107,
                    0.030493098242530679,
                    -0.26133795877908095,
                    0.44962066423626385,
                    0.27772102186980346,
                    -0.11733104127279456,
                ],
                &[
                    -0.11351524233511845,
                    -0.38496794106901516,
                    0.23254165240796262,
                    0.027273315736214904,
                    -0.26482360410857803,
                    0.45864260555379416,
                    0.2532707807002233,
                    -0.10640900402681953,
                ],
                &[
                    -0.14231822387605245,
                    -0.40610408077889415,
                    0.26394436803264631,
                    0.031059855499960157,
                    -0.2632784762757715,
                    0.46984732254070016,
                    0.21472794483185098,
                    -0.086578246700733261,
                ],
                &[
                    -0.15012603197482335,
                    -0.40561190710719713,
                    0.27764379096977493,
                    0.036778844170134127,
                    -0.25787467615972293,
                    0.4661292698644649,
                    0.1974797665015702,
                    -0.082853489518295131,
                ],
                &[
                    -0.14826623340081219,
                    -0.40087595310214985,
                    0.27989894279388261,
                    0.038975258433480688,
                    -0.25251904884528265,
                    0.46350713003803395,
                    0.19841030181899819,
                    -0.084545797948888904,
                ],
                &[
                    -0.14625096556523423,
                    -0.40023019277912913,
                    0.28075016564655808,
                    0.039096012257845654,
                    -0.25203055628200055,
                    0.46328355335748478,
                    0.19891890208471763,
                    -0.085575366708769002,
                ],
                &[
                    -0.14197681898423187,
                    -0.39827271088903438,
                    0.28299100965116408,
                    0.039008667654506272,
                    -0.2511346651298938,
                    0.46178222764573157,
                    0.19925000626107109,
                    -0.088559483917636489,
                ],
                &[
                    -0.13617187236482856,
                    -0.39750985820449364,
                    0.28783328295547345,
                    0.038703990428113406,
                    -0.25112164154209388,
                    0.46101242473485182,
                    0.19715188281933066,
                    -0.092768149433982303,
                ],
                &[
                    -0.12255023671170284,
                    -0.39623749988314777,
                    0.30086136968896066,
                    0.038001040630066832,
                    -0.25197959637662865,
                    0.45902327399374732,
                    0.18908247931288213,
                    -0.10353982932383499,
                ],
                &[
                    -0.10742214023745016,
                    -0.39575188894572561,
                    0.31657394857201127,
                    0.037510418736286452,
                    -0.25369997363128699,
                    0.4573697381814405,
                    0.17720464419291401,
                    -0.11631478306979109,
                ],
                &[
                    -0.10263393694076989,
                    -0.39556802979739081,
                    0.32155175687861798,
                    0.037516269317117684,
                    -0.25495224366204594,
                    0.45668493383974534,
                    0.17223663472464287,
                    -0.1208720597042889,
                ],
                &[
                    -0.10399916344949632,
                    -0.39612444059955421,
                    0.31994584132558967,
                    0.037573711822881786,
                    -0.25553667773704763,
                    0.45728889056300426,
                    0.17262131948157847,
                    -0.1199011448255818,
                ],
                &[
                    -0.10496816640000985,
                    -0.39629682755891399,
                    0.3187646369222974,
                    0.037572337016431222,
                    -0.25559983604302755,
                    0.4575525128090065,
                    0.17330766447968413,
                    -0.11913405110780687,
                ],
                &[
                    -0.10503510065743048,
                    -0.39629261586826098,
                    0.31864725113102721,
                    0.037562583328973151,
                    -0.25556225781686309,
                    0.45756204403384831,
                    0.17339956205969179,
                    -0.11909938114930413,
                ],
                &[
                    -0.10502784861728352,
                    -0.39626155248636385,
                    0.3186165914806306,
                    0.037554720183359161,
                    -0.25552441281597543,
                    0.45753554028465482,
                    0.17343538359205146,
                    -0.11913027499131983,
                ],
                &[
                    -0.10501879290660956,
                    -0.39626112408847358,
                    0.31862883755859223,
                    0.037553482994800103,
                    -0.25552207935851734,
                    0.45753269894615073,
                    0.17342657457315064,
                    -0.11914149195777547,
                ],
                &[
                    -0.10501822260628399,
                    -0.39626044341517014,
                    0.31863114169150009,
                    0.037553203522886845,
                    -0.25552164958283119,
                    0.45753107995732839,
                    0.17342449578690455,
                    -0.1191431414737187,
                ],
                &[
                    -0.10501871811728775,
                    -0.39626089980069207,
                    0.31863132171520864,
                    0.037553142063239051,
                    -0.25552182351321379,
                    0.45753135122079819,
                    0.17342416289164492,
                    -0.11914276005806496,
                ],
                &[
                    -0.10501892735937658,
                    -0.39626097316445236,
                    0.31863123096280688,
                    0.037553122406235921,
                    -0.25552184170240977,
                    0.45753139040748253,
                    0.173424185952716,
                    -0.11914260329952539,
                ],
                &[
                    -0.1050189357533633,
                    -0.39626097377351777,
                    0.31863122241891972,
                    0.037553121659426675,
                    -0.25552183998737421,
                    0.45753139114146274,
                    0.1734241923455549,
                    -0.11914259729150768,
                ],
                &[
                    -0.10501893581636862,
                    -0.39626097367714902,
                    0.31863122227909602,
                    0.037553121660899323,
                    -0.25552183987332638,
                    0.4575313910648709,
                    0.17342419248148486,
                    -0.1191425972806268,
                ],
            ],
        };
        pub const QUAD5: OracleCase = OracleCase {
            iterations: 11,
            evaluations: 12,
            status: Status::Converged,
            f: -5.2991692099016614,
            x: &[
                0.40708714818575814,
                0.62834859274331667,
                0.73465581553074333,
                0.77958630044088151,
                0.72244828755508161,
            ],
            nfun: &[1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12],
            fhist: &[
                0.0,
                -4.5980166689138446,
                -5.2518267461557562,
                -5.2927615308917106,
                -5.2990750421573551,
                -5.2991636654350307,
                -5.2991692012871292,
                -5.2991692098964629,
                -5.299169209901633,
                -5.2991692099016614,
                -5.2991692099016614,
                -5.2991692099016614,
            ],
            stp: &[0.13483997249264842, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0],
            gnorm: &[
                0.30054704660621856,
                0.077170259308900604,
                0.042850570983949142,
                0.0049741417055966337,
                0.0010660601396155294,
                3.5963130976316267e-05,
                9.1620105835015478e-07,
                7.8983489114090005e-08,
                1.0998193142175581e-09,
                7.9155808327087217e-12,
                6.519916454408903e-14,
            ],
            xhist: &[],
        };
        // ---- END ORACLE CONSTANTS ----
    }

    fn rel(a: f64, b: f64) -> f64 {
        if a == b {
            0.0
        } else {
            (a - b).abs() / a.abs().max(b.abs()).max(1e-300)
        }
    }

    /// Compare a run with the oracle; returns (max relative history diff, bit-identical?)
    fn check_oracle(
        name: &str,
        fg: fn(&[f64], &mut [f64]) -> f64,
        x0: Vec<f64>,
        m: usize,
        eps: f64,
        o: &OracleCase,
    ) -> f64 {
        let mut x = x0;
        let opts = Options {
            m,
            eps,
            ..Options::default()
        };
        let (r, t) = run_traced(fg, &mut x, &opts);
        assert_eq!(r.status, o.status, "{name}: status");
        assert_eq!(r.iterations, o.iterations, "{name}: iterations");
        assert_eq!(r.evaluations, o.evaluations, "{name}: evaluations");
        assert_eq!(r.history.len(), o.fhist.len(), "{name}: history length");
        assert_eq!(t.nfun.len() + 1, o.nfun.len());
        for k in 1..o.nfun.len() {
            assert_eq!(t.nfun[k - 1], o.nfun[k], "{name}: nfun at iteration {k}");
        }
        let mut maxd: f64 = 0.0;
        let mut bit_identical = true;
        for (a, b) in r.history.iter().zip(o.fhist) {
            maxd = maxd.max(rel(*a, *b));
            bit_identical &= a.to_bits() == b.to_bits();
        }
        for (a, b) in t.stp.iter().zip(o.stp).chain(t.gnorm.iter().zip(o.gnorm)) {
            maxd = maxd.max(rel(*a, *b));
            bit_identical &= a.to_bits() == b.to_bits();
        }
        for (xs, oxs) in t.x.iter().zip(o.xhist) {
            for (a, b) in xs.iter().zip(oxs.iter()) {
                maxd = maxd.max((a - b).abs());
                bit_identical &= a.to_bits() == b.to_bits();
            }
        }
        for (a, b) in x.iter().zip(o.x).chain(std::iter::once((&r.f, &o.f))) {
            maxd = maxd.max(rel(*a, *b));
            bit_identical &= a.to_bits() == b.to_bits();
        }
        eprintln!(
            "{name}: iterations {} evaluations {} f {:e} status {:?}; oracle: {} {} {:e}; max diff {:e}; bit-identical {}",
            r.iterations, r.evaluations, r.f, r.status, o.iterations, o.evaluations, o.f, maxd, bit_identical
        );
        assert!(maxd <= 1e-12, "{name}: max diff {maxd:e}");
        maxd
    }

    #[test]
    fn oracle_rosenbrock_m50() {
        check_oracle("rosen10", rosen, rosen_x0(), 50, 1e-5, &oracle::ROSEN10);
    }
    #[test]
    fn oracle_rosenbrock_m5_wraps_history() {
        check_oracle("rosen10_m5", rosen, rosen_x0(), 5, 1e-5, &oracle::ROSEN10_M5);
    }
    #[test]
    fn oracle_rosenbrock_eps0_exact_zero_gradient() {
        check_oracle("rosen10_eps0", rosen, rosen_x0(), 50, 0.0, &oracle::ROSEN10_EPS0);
    }
    #[test]
    fn oracle_badly_scaled_lsq() {
        check_oracle("lsq8", lsq, vec![0.0; LS_N], 50, 1e-4, &oracle::LSQ8);
    }
    /// eps = 0 cannot be met: Simbody throws "MORE THAN 20 FUNCTION EVALUATIONS"
    /// (info 3) and leaves the last trial point in x.
    #[test]
    fn oracle_line_search_failure_leaves_last_trial_point() {
        check_oracle("lsq8_eps0", lsq, vec![0.0; LS_N], 50, 0.0, &oracle::LSQ8_EPS0);
    }
    #[test]
    fn oracle_quadratic() {
        check_oracle("quad5", quad, vec![0.0; 5], 50, 1e-12, &oracle::QUAD5);
    }

    // ---------------- invariants ----------------

    /// Strictly convex quadratic, m >= n: BFGS with accurate line searches reaches
    /// the minimiser A^-1 b; f decreases strictly every iteration.
    #[test]
    fn quadratic_reaches_exact_minimiser() {
        let n = 5;
        // dense A and b matching `quad`
        let mut a = vec![vec![0.0; n + 1]; n];
        for i in 0..n {
            a[i][i] = 4.0 + i as f64;
            if i > 0 {
                a[i][i - 1] = -1.0;
            }
            if i + 1 < n {
                a[i][i + 1] = -1.0;
            }
            a[i][n] = (i + 1) as f64;
        }
        // Gaussian elimination (A is diagonally dominant: no pivoting needed)
        for c in 0..n {
            for r in c + 1..n {
                let fac = a[r][c] / a[c][c];
                for k in c..=n {
                    a[r][k] -= fac * a[c][k];
                }
            }
        }
        let mut xs = vec![0.0; n];
        for i in (0..n).rev() {
            let mut s = a[i][n];
            for k in i + 1..n {
                s -= a[i][k] * xs[k];
            }
            xs[i] = s / a[i][i];
        }
        // Same quadratic written as 0.5 (x-x*)'A(x-x*) (= 0.5x'Ax - b'x + const,
        // gradient Ax - b), so f* = 0 and the per-iteration decrease stays
        // resolvable in floating point down to the convergence test.
        let xs_c = xs.clone();
        let fq = move |x: &[f64], g: &mut [f64]| {
            let e: Vec<f64> = x.iter().zip(&xs_c).map(|(a, b)| a - b).collect();
            let mut ae = vec![0.0; n];
            quad(&e, &mut ae); // ae = A e - b
            let mut f = 0.0;
            for i in 0..n {
                f += 0.5 * e[i] * (ae[i] + (i + 1) as f64);
            }
            quad(x, g); // g = A x - b
            f
        };
        let mut x = vec![0.0; n];
        let opts = Options {
            m: 50,
            eps: 1e-12,
            ..Options::default()
        };
        let r = minimize(&mut x, &opts, fq);
        eprintln!(
            "quadratic: iterations {} evaluations {} history {:?}",
            r.iterations, r.evaluations, r.history
        );
        assert_eq!(r.status, Status::Converged);
        for i in 0..n {
            assert!((x[i] - xs[i]).abs() < 1e-8, "x[{i}] = {} vs {}", x[i], xs[i]);
        }
        for w in r.history.windows(2) {
            assert!(w[1] < w[0], "history not strictly decreasing: {:?}", r.history);
        }
        assert_eq!(r.history.len(), r.iterations + 1);
    }

    /// Regression values (generated by this code, and equal to the oracle above):
    /// extended Rosenbrock n = 10, eps = 1e-5, m = 50 -> 37 iterations, 45 evaluations.
    const ROSEN_REGRESSION_ITERATIONS: usize = 37;
    const ROSEN_REGRESSION_EVALUATIONS: usize = 45;

    #[test]
    fn rosenbrock_converges_and_line_search_is_strong_wolfe() {
        let mut x = rosen_x0();
        let x0 = x.clone();
        let mut g0 = vec![0.0; 10];
        let f0 = rosen(&x0, &mut g0);
        let opts = Options {
            eps: 1e-5,
            ..Options::default()
        };
        let (r, t) = run_traced(rosen, &mut x, &opts);
        assert_eq!(r.status, Status::Converged);
        for v in &x {
            assert!((v - 1.0).abs() < 1e-5);
        }
        assert_eq!(r.iterations, ROSEN_REGRESSION_ITERATIONS);
        assert_eq!(r.evaluations, ROSEN_REGRESSION_EVALUATIONS);

        // Hand check of iteration 1: direction -g0 (H0 = I), so x1 = x0 - stp*g0,
        // i.e. a move of length stp*|g0| along -g0/|g0|; the search started at 1/|g0|.
        let gn = g0.iter().map(|v| v * v).sum::<f64>().sqrt();
        let stp = t.stp[0];
        for i in 0..10 {
            let hand = x0[i] - (stp * gn) * g0[i] / gn;
            assert!((t.x[0][i] - hand).abs() <= 1e-14 * hand.abs().max(1.0));
            assert_eq!(t.x[0][i], x0[i] + stp * -g0[i]); // the exact formula used
        }
        // First 5 iterates against the oracle (bit level).
        for k in 0..5 {
            assert_eq!(t.x[k].as_slice(), oracle::ROSEN10.xhist[k]);
        }

        // Strong Wolfe at every accepted step: f+ <= f + ftol*stp*g'd and
        // |g+'d| <= gtol*|g'd|, d = step/stp (checked with a little slack for
        // the rounding in reconstructing d).
        let mut fprev = f0;
        let mut gprev = g0.clone();
        for k in 0..t.f.len() {
            let d: Vec<f64> = t.step[k].iter().map(|s| s / t.stp[k]).collect();
            let dg0: f64 = gprev.iter().zip(&d).map(|(a, b)| a * b).sum();
            let dg1: f64 = t.g[k].iter().zip(&d).map(|(a, b)| a * b).sum();
            assert!(dg0 < 0.0);
            let slack = 1e-12 * fprev.abs().max(1e-300);
            assert!(
                t.f[k] <= fprev + FTOL * t.stp[k] * dg0 + slack,
                "sufficient decrease, iteration {}",
                k + 1
            );
            assert!(
                dg1.abs() <= GTOL * dg0.abs() * (1.0 + 1e-10),
                "curvature, iteration {}",
                k + 1
            );
            fprev = t.f[k];
            gprev = t.g[k].clone();
        }
    }

    #[test]
    fn constants() {
        assert_eq!(significant_real(), 2.0097183471152322e-14); // value printed by the C++ oracle
        assert_eq!(Options::default().m, 50);
        assert_eq!(Options::default().max_iterations, usize::MAX);
        assert_eq!(0.66f32 as f64, 0.660000026226043701171875);
    }

    #[test]
    fn bad_input_is_error() {
        let o = Options::default();
        let mut e: Vec<f64> = vec![];
        assert_eq!(minimize(&mut e, &o, rosen).status, Status::Error);
        let mut x = rosen_x0();
        assert_eq!(minimize(&mut x, &Options { m: 0, ..o }, rosen).status, Status::Error);
        x[3] = f64::NAN;
        assert_eq!(minimize(&mut x, &o, rosen).status, Status::Error);
    }

    #[test]
    fn already_converged_at_start() {
        let mut x = vec![1.0; 10];
        let r = minimize(&mut x, &Options::default(), rosen);
        assert_eq!((r.status, r.iterations, r.evaluations), (Status::Converged, 0, 1));
        assert_eq!(r.history, vec![0.0]);
    }

    #[test]
    fn max_iterations_extension() {
        let mut x = rosen_x0();
        let r = minimize(
            &mut x,
            &Options {
                eps: 1e-5,
                max_iterations: 5,
                ..Options::default()
            },
            rosen,
        );
        assert_eq!((r.status, r.iterations), (Status::MaxIterations, 5));
        assert_eq!(x.as_slice(), oracle::ROSEN10.xhist[4]);
    }

    /// Infinite gradient: stp1 = 1/|g0| = 0, mcsrch rejects stp <= 0 with info 7
    /// (Simbody: throws "Error in input parameters to MCSRCH").
    #[test]
    fn infinite_gradient_reports_mcsrch_input_error() {
        let mut x = vec![0.5, 0.5];
        let r = minimize(&mut x, &Options::default(), |x: &[f64], g: &mut [f64]| {
            g[0] = f64::INFINITY;
            g[1] = x[1];
            x[0]
        });
        assert_eq!(r.status, Status::LineSearchFailed(7));
        assert_eq!((r.iterations, r.evaluations), (0, 1));
        assert_eq!(x, vec![0.5, 0.5]);
    }
}
