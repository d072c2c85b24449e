//! Central finite-difference check of an [`Nlp`]'s gradient, Jacobian and Hessian (including
//! their sparsity structures: an FD entry outside the structure counts as an error).

use super::Nlp;

/// Largest errors found, each `max |exact − fd| / max(1, |fd|)` over all entries.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DerivativeReport {
    /// Objective gradient vs FD of the objective.
    pub gradient: f64,
    /// Constraint Jacobian vs FD of the constraints.
    pub jacobian: f64,
    /// Hessian of `σ f + λᵀ g` vs FD of its exact gradient `σ ∇f + Jᵀ λ`.
    pub hessian: f64,
    /// Largest absolute Jacobian entry (to see the check is not vacuous).
    pub jacobian_max: f64,
    /// Largest absolute Hessian entry.
    pub hessian_max: f64,
}

impl DerivativeReport {
    /// Largest of the three errors.
    pub fn max_error(&self) -> f64 {
        self.gradient.max(self.jacobian).max(self.hessian)
    }
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs().max(1.0)
}

/// Check at `x` with multipliers `lambda` and objective factor `sigma`, FD step `h`
/// (relative: `h · max(1, |x_i|)`). Dense: meant for small test problems.
pub fn check_derivatives(nlp: &dyn Nlp, x: &[f64], sigma: f64, lambda: &[f64], h: f64) -> DerivativeReport {
    let n = nlp.n_vars();
    let m = nlp.n_cons();
    let step = |i: usize| h * x[i].abs().max(1.0);
    // gradient
    let mut grad = vec![0.0; n];
    nlp.gradient(x, &mut grad);
    let mut xp = x.to_vec();
    let mut e_grad: f64 = 0.0;
    for i in 0..n {
        let hi = step(i);
        xp[i] = x[i] + hi;
        let fp = nlp.objective(&xp).unwrap_or(f64::NAN);
        xp[i] = x[i] - hi;
        let fm = nlp.objective(&xp).unwrap_or(f64::NAN);
        xp[i] = x[i];
        let fd = (fp - fm) / (2.0 * hi);
        let r = rel(grad[i], fd);
        e_grad = if r.is_nan() { f64::INFINITY } else { e_grad.max(r) };
    }
    // Jacobian
    let (jr, jc) = nlp.jacobian_structure();
    let mut jv = vec![0.0; jr.len()];
    nlp.jacobian_values(x, &mut jv);
    let mut jd = vec![0.0; m * n];
    for k in 0..jr.len() {
        jd[jr[k] * n + jc[k]] += jv[k];
    }
    let jac_max = jv.iter().fold(0.0f64, |a, v| a.max(v.abs()));
    let mut gp = vec![0.0; m];
    let mut gm = vec![0.0; m];
    let mut e_jac: f64 = 0.0;
    for i in 0..n {
        let hi = step(i);
        xp[i] = x[i] + hi;
        nlp.constraints(&xp, &mut gp);
        xp[i] = x[i] - hi;
        nlp.constraints(&xp, &mut gm);
        xp[i] = x[i];
        for r in 0..m {
            let fd = (gp[r] - gm[r]) / (2.0 * hi);
            let e = rel(jd[r * n + i], fd);
            e_jac = if e.is_nan() { f64::INFINITY } else { e_jac.max(e) };
        }
    }
    // Hessian: FD of the exact Lagrangian gradient.
    let lag_grad = |z: &[f64], out: &mut [f64]| {
        let mut g = vec![0.0; n];
        nlp.gradient(z, &mut g);
        let mut v = vec![0.0; jr.len()];
        nlp.jacobian_values(z, &mut v);
        for i in 0..n {
            out[i] = sigma * g[i];
        }
        for k in 0..jr.len() {
            out[jc[k]] += lambda[jr[k]] * v[k];
        }
    };
    let (hr, hc) = nlp.hessian_structure();
    let mut hv = vec![0.0; hr.len()];
    nlp.hessian_values(x, sigma, lambda, &mut hv);
    let mut hdense = vec![0.0; n * n];
    for k in 0..hr.len() {
        hdense[hr[k] * n + hc[k]] += hv[k];
    }
    let hess_max = hv.iter().fold(0.0f64, |a, v| a.max(v.abs()));
    let mut lp = vec![0.0; n];
    let mut lm = vec![0.0; n];
    let mut fdh = vec![0.0; n * n];
    for j in 0..n {
        let hj = step(j);
        xp[j] = x[j] + hj;
        lag_grad(&xp, &mut lp);
        xp[j] = x[j] - hj;
        lag_grad(&xp, &mut lm);
        xp[j] = x[j];
        for i in 0..n {
            fdh[i * n + j] = (lp[i] - lm[i]) / (2.0 * hj);
        }
    }
    let mut e_hess: f64 = 0.0;
    for i in 0..n {
        for j in 0..=i {
            let fd = 0.5 * (fdh[i * n + j] + fdh[j * n + i]);
            let e = rel(hdense[i * n + j], fd);
            e_hess = if e.is_nan() { f64::INFINITY } else { e_hess.max(e) };
        }
    }
    DerivativeReport {
        gradient: e_grad,
        jacobian: e_jac,
        hessian: e_hess,
        jacobian_max: jac_max,
        hessian_max: hess_max,
    }
}
