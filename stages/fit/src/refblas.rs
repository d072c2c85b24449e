//! Helpers shared by the Simbody optimizer ports (`lbfgs`, `lbfgsb`), in the exact operation
//! order of their C++/reference-BLAS originals (the ports must reproduce iterates bit for bit).

/// C++ `std::max(a, b)`: `(a < b) ? b : a` (argument order matters for NaN).
#[inline]
pub(crate) fn cmax(a: f64, b: f64) -> f64 {
    if a < b {
        b
    } else {
        a
    }
}

/// C++ `std::min(a, b)`: `(b < a) ? b : a`.
#[inline]
pub(crate) fn cmin(a: f64, b: f64) -> f64 {
    if b < a {
        b
    } else {
        a
    }
}

/// Reference-BLAS `ddot` (incx = incy = 1): sequential left-to-right sum.
#[inline]
pub(crate) fn ddot(x: &[f64], y: &[f64]) -> f64 {
    let mut s = 0.0;
    for (a, b) in x.iter().zip(y) {
        s += a * b;
    }
    s
}

/// Reference-BLAS `daxpy`: y += a*x (no-op when a == 0).
#[inline]
pub(crate) fn daxpy(a: f64, x: &[f64], y: &mut [f64]) {
    if a == 0.0 {
        return;
    }
    for (yi, xi) in y.iter_mut().zip(x) {
        *yi += a * xi;
    }
}
