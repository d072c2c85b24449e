//! Natural interpolating B-splines of odd degree `2m-1`, as OpenSim's `GCVSpline` with zero
//! error variance (what `GCVSplineSet(degree, storage)` builds in the ID tool and
//! `Storage::resample`, and what `ExternalForce` builds with degree 3).
//!
//! With `VAR = 0` Woltring's GCVSPL solves `(B + p W⁻¹E) c = y` with the smallest smoothing
//! parameter it admits (`p·‖E‖ = 1e-15`): an interpolating natural spline. This module builds
//! the same B-spline tableau (`BASIS`), solves `B c = y` by the same band LU without pivoting
//! (`BANDET`/`BANSOL`; the `p`-term is 1e-15 relative and dropped) and evaluates values and
//! derivatives with `SPLDER`/`SEARCH`. The algorithms follow the published Fortran
//! (Woltring 1985; Lyche, Schumaker & Sepehrnoori 1983); the code here is our own.
//!
//! Outside the knot range the spline is continued by the same end formulas (`SPLDER` with
//! `L = 0` or `L = n`), i.e. by the natural polynomial of degree `m-1`.

/// A natural interpolating spline of half order `m` (degree `2m-1`).
#[derive(Debug, Clone)]
pub struct GcvSpline {
    m: usize,
    x: Vec<f64>,
    c: Vec<f64>,
}

impl GcvSpline {
    /// Interpolating spline of degree `degree` (odd: 1, 3, 5, 7) through `(x, y)`.
    /// `x` must be strictly increasing with at least `degree + 1` points.
    pub fn new(degree: usize, x: &[f64], y: &[f64]) -> Result<Self, String> {
        if degree % 2 == 0 || degree == 0 {
            return Err(format!("GCV spline degree must be odd, got {degree}"));
        }
        let m = degree.div_ceil(2);
        let n = x.len();
        if y.len() != n {
            return Err(format!("{} knots but {} values", n, y.len()));
        }
        if n < 2 * m {
            return Err(format!(
                "a degree-{degree} spline needs at least {} points, got {n}",
                2 * m
            ));
        }
        for i in 1..n {
            if !(x[i] > x[i - 1]) {
                return Err(format!(
                    "knots not strictly increasing at index {i} ({} after {})",
                    x[i],
                    x[i - 1]
                ));
            }
        }
        if let Some(k) = y.iter().position(|v| !v.is_finite()) {
            return Err(format!("value {k} is not finite"));
        }
        let mut b = vec![0.0; n * (2 * m - 1)];
        basis(m, n, x, &mut b);
        let mut c = vec![0.0; n];
        if m == 1 {
            c.copy_from_slice(y);
        } else {
            bandet(&mut b, m - 1, n);
            bansol(&b, y, &mut c, m - 1, n);
        }
        Ok(GcvSpline { m, x: x.to_vec(), c })
    }

    /// Value (`deriv = 0`) or `deriv`-th derivative at `t`.
    pub fn eval(&self, deriv: usize, t: f64) -> f64 {
        let mut l = 1usize;
        splder(deriv, self.m, self.x.len(), t, &self.x, &self.c, &mut l)
    }

    /// Value, first and second derivative at `t`.
    pub fn eval012(&self, t: f64) -> (f64, f64, f64) {
        (self.eval(0, t), self.eval(1, t), self.eval(2, t))
    }

    /// Knots.
    pub fn knots(&self) -> &[f64] {
        &self.x
    }
}

/// B-spline tableau `b[(l-1)(2m-1) + j + m-1] = B(l, l+j)`, `j = -(m-1)..=(m-1)`.
fn basis(m: usize, n: usize, x: &[f64], b: &mut [f64]) {
    let m2m1 = 2 * m - 1;
    if m == 1 {
        for v in b.iter_mut() {
            *v = 1.0;
        }
        return;
    }
    let (mi, ni) = (m as isize, n as isize);
    let mm1 = mi - 1;
    let mp1 = mi + 1;
    let m2 = 2 * mi;
    // q indexed j = -(m-1)..=m  ->  q[j + m - 1]
    let mut q = vec![0.0f64; 2 * m];
    let qi = |j: isize| (j + mi - 1) as usize;
    let xx = |i: isize| x[(i - 1) as usize]; // 1-based
    for l in 1..=ni {
        for j in -mm1..=mi {
            q[qi(j)] = 0.0;
        }
        q[qi(mm1)] = 1.0;
        if l != 1 && l != ni {
            q[qi(mm1)] = 1.0 / (xx(l + 1) - xx(l - 1));
        }
        let arg = xx(l);
        for i in 3..=m2 {
            let mut ir = mp1 - i;
            let mut v = q[qi(ir)];
            if l < i {
                for j in (l + 1)..=i {
                    let u = v;
                    v = q[qi(ir + 1)];
                    q[qi(ir)] = u + (xx(j) - arg) * v;
                    ir += 1;
                }
            }
            let j1 = (l - i + 1).max(1);
            let j2 = (l - 1).min(ni - i);
            if j1 <= j2 {
                if i < m2 {
                    for j in j1..=j2 {
                        let y = xx(i + j);
                        let u = v;
                        v = q[qi(ir + 1)];
                        q[qi(ir)] = u + (v - u) * (y - arg) / (y - xx(j));
                        ir += 1;
                    }
                } else {
                    for j in j1..=j2 {
                        let u = v;
                        v = q[qi(ir + 1)];
                        q[qi(ir)] = (arg - xx(j)) * u + (xx(i + j) - arg) * v;
                        ir += 1;
                    }
                }
            }
            let nmip1 = ni - i + 1;
            if nmip1 < l {
                for j in nmip1..=(l - 1) {
                    let u = v;
                    v = q[qi(ir + 1)];
                    q[qi(ir)] = (arg - xx(j)) * u + v;
                    ir += 1;
                }
            }
        }
        for j in -mm1..=mm1 {
            b[((l - 1) * m2m1 as isize + j + mi - 1) as usize] = q[qi(j)];
        }
    }
    for i in 1..=mm1 {
        for k in i..=mm1 {
            b[((i - 1) * m2m1 as isize - k + mi - 1) as usize] = 0.0;
            b[((ni - i) * m2m1 as isize + k + mi - 1) as usize] = 0.0;
        }
    }
}

/// In-place band LU (half bandwidth `m`, no pivoting); `e[(i-1)(2m+1) + j + m] = E(i, i+j)`.
fn bandet(e: &mut [f64], m: usize, n: usize) {
    if m == 0 {
        return;
    }
    let (m, n) = (m as isize, n as isize);
    let w = 2 * m + 1;
    let at = |i: isize, j: isize| ((i - 1) * w + j + m) as usize;
    for i in 1..=n {
        let mut di = e[at(i, 0)];
        let mi = m.min(i - 1);
        if mi >= 1 {
            for k in 1..=mi {
                di -= e[at(i, -k)] * e[at(i - k, k)];
            }
            e[at(i, 0)] = di;
        }
        let lm = m.min(n - i);
        if lm >= 1 {
            for l in 1..=lm {
                let mut dl = e[at(i + l, -l)];
                let km = (m - l).min(i - 1);
                if km >= 1 {
                    let mut du = e[at(i, l)];
                    for k in 1..=km {
                        du -= e[at(i, -k)] * e[at(i - k, l + k)];
                        dl -= e[at(i + l, -l - k)] * e[at(i - k, k)];
                    }
                    e[at(i, l)] = du;
                }
                e[at(i + l, -l)] = dl / di;
            }
        }
    }
}

/// Solve with the LU from [`bandet`].
fn bansol(e: &[f64], y: &[f64], c: &mut [f64], m: usize, n: usize) {
    let (m, n) = (m as isize, n as isize);
    let w = 2 * m + 1;
    let at = |i: isize, j: isize| ((i - 1) * w + j + m) as usize;
    let ci = |i: isize| (i - 1) as usize;
    if m == 0 {
        for i in 1..=n {
            c[ci(i)] = y[ci(i)] / e[at(i, 0)];
        }
        return;
    }
    c[0] = y[0];
    for i in 2..=n {
        let mi = m.min(i - 1);
        let mut d = y[ci(i)];
        for k in 1..=mi {
            d -= e[at(i, -k)] * c[ci(i - k)];
        }
        c[ci(i)] = d;
    }
    c[ci(n)] /= e[at(n, 0)];
    for i in (1..n).rev() {
        let mi = m.min(n - i);
        let mut d = c[ci(i)];
        for k in 1..=mi {
            d -= e[at(i, k)] * c[ci(i + k)];
        }
        c[ci(i)] = d / e[at(i, 0)];
    }
}

/// `L` with `X(L) <= T < X(L+1)` (1-based; 0 left of the range, `n` right of it).
fn search(n: usize, x: &[f64], t: f64, l: &mut usize) {
    if t < x[0] {
        *l = 0;
        return;
    }
    if t >= x[n - 1] {
        *l = n;
        return;
    }
    // plain bisection (the result is unique)
    let (mut il, mut iu) = (1usize, n);
    loop {
        let mid = (il + iu) / 2;
        if iu - il <= 1 {
            *l = il;
            return;
        }
        if t < x[mid - 1] {
            iu = mid;
        } else {
            il = mid;
        }
    }
}

/// Value or `ider`-th derivative of the spline at `t` (port of SPLDER's algorithm).
fn splder(ider: usize, m: usize, n: usize, t: f64, x: &[f64], c: &[f64], lref: &mut usize) -> f64 {
    let m2 = 2 * m as isize;
    let k = m2 - ider as isize;
    if k < 1 {
        return 0.0;
    }
    search(n, x, t, lref);
    let l = *lref as isize;
    let (mi_, ni) = (m as isize, n as isize);
    let xx = |i: isize| x[(i - 1) as usize];
    let mut q = vec![0.0f64; (2 * m) as usize + 1];
    let qi = |i: isize| (i - 1) as usize; // q is 1-based in the formulas below
    let tt = t;
    let mp1 = mi_ + 1;
    let npm = ni + mi_;
    let m2m1 = m2 - 1;
    let k1 = k - 1;
    let nk = ni - k;
    let lk = l - k;
    let lk1 = lk + 1;
    let mut jl = l + 1;
    let ju = l + m2;
    let mut ii = ni - m2;
    let mut ml = -l;
    for j in jl..=ju {
        q[qi(j + ml)] = if j >= mp1 && j <= npm {
            c[(j - mi_ - 1) as usize]
        } else {
            0.0
        };
    }
    if ider > 0 {
        jl -= m2;
        ml += m2;
        for i in 1..=(ider as isize) {
            jl += 1;
            ii += 1;
            let j1 = jl.max(1);
            let j2 = l.min(ii);
            let mi = m2 - i;
            let mut j = j2 + 1;
            if j1 <= j2 {
                for _ in j1..=j2 {
                    j -= 1;
                    let jm = ml + j;
                    q[qi(jm)] = (q[qi(jm)] - q[qi(jm - 1)]) / (xx(j + mi) - xx(j));
                }
            }
            if jl < 1 {
                let i1 = i + 1;
                let mut j = ml + 1;
                if i1 <= ml {
                    for _ in i1..=ml {
                        j -= 1;
                        q[qi(j)] = -q[qi(j - 1)];
                    }
                }
            }
        }
        for j in 1..=k {
            q[qi(j)] = q[qi(j + ider as isize)];
        }
    }
    if k1 >= 1 {
        for i in 1..=k1 {
            let nki = nk + i;
            let mut ir = k;
            let mut jj = l;
            let ki = k - i;
            let nki1 = nki + 1;
            if l >= nki1 {
                for _ in nki1..=l {
                    q[qi(ir)] = q[qi(ir - 1)] + (tt - xx(jj)) * q[qi(ir)];
                    jj -= 1;
                    ir -= 1;
                }
            }
            let lk1i = lk1 + i;
            let j1 = lk1i.max(1);
            let j2 = l.min(nki);
            if j1 <= j2 {
                for _ in j1..=j2 {
                    let xjki = xx(jj + ki);
                    let z = q[qi(ir)];
                    q[qi(ir)] = z + (xjki - tt) * (q[qi(ir - 1)] - z) / (xjki - xx(jj));
                    ir -= 1;
                    jj -= 1;
                }
            }
            if lk1i <= 0 {
                let mut jj = ki;
                let lk1i1 = 1 - lk1i;
                for _ in 1..=lk1i1 {
                    q[qi(ir)] += (xx(jj) - tt) * q[qi(ir - 1)];
                    jj -= 1;
                    ir -= 1;
                }
            }
        }
    }
    let mut z = q[qi(k)];
    if ider > 0 {
        for j in k..=m2m1 {
            z *= j as f64;
        }
    }
    z
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn interpolates_and_differentiates_polynomials() {
        // A natural quintic interpolant reproduces quadratics exactly (degree m-1 = 2).
        let x: Vec<f64> = (0..20).map(|i| i as f64 * 0.1 + 0.01 * (i as f64).sin()).collect();
        let y: Vec<f64> = x.iter().map(|t| 1.0 + 2.0 * t - 3.0 * t * t).collect();
        for deg in [3usize, 5] {
            let s = GcvSpline::new(deg, &x, &y).unwrap();
            for &t in &[0.05, 0.33, 1.0, 1.77] {
                let (v, d1, d2) = s.eval012(t);
                if deg == 5 {
                    assert!((v - (1.0 + 2.0 * t - 3.0 * t * t)).abs() < 1e-10, "{deg} {t} {v}");
                    assert!((d1 - (2.0 - 6.0 * t)).abs() < 1e-8);
                    assert!((d2 + 6.0).abs() < 1e-6);
                }
            }
            for (i, &t) in x.iter().enumerate() {
                assert!(
                    (s.eval(0, t) - y[i]).abs() < 1e-10,
                    "interpolation deg {deg} at knot {i}"
                );
            }
        }
    }

    #[test]
    fn smooth_signal_derivatives() {
        let x: Vec<f64> = (0..120).map(|i| i as f64 / 60.0).collect();
        let y: Vec<f64> = x.iter().map(|t| (3.0 * t).sin()).collect();
        let s = GcvSpline::new(5, &x, &y).unwrap();
        for &t in &[0.5, 1.0, 1.5] {
            assert!((s.eval(1, t) - 3.0 * (3.0 * t).cos()).abs() < 1e-6);
            assert!((s.eval(2, t) + 9.0 * (3.0 * t).sin()).abs() < 1e-4);
        }
    }
}
