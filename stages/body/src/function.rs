//! One-argument functions of a coordinate, as used by OpenSim `TransformAxis` and
//! `CoordinateCouplerConstraint`: `Constant`, `LinearFunction`, `SimmSpline`
//! (also read from `NaturalCubicSpline`, which OpenSim 4 maps onto `SimmSpline`),
//! `PolynomialFunction` and `MultiplierFunction`.
//!
//! The spline coefficients and evaluation follow OpenSim's `Common/SimmSpline.cpp` exactly
//! (same tridiagonal solve, same end conditions from divided differences, linear extrapolation
//! with the end slopes outside the knots), so values agree to rounding.

use crate::scalar::Scalar;

/// Scalar function of one coordinate with exact first and second derivatives.
#[derive(Debug, Clone, PartialEq)]
pub enum Function {
    /// `f(x) = value`.
    Constant(f64),
    /// `f(x) = slope * x + intercept`.
    Linear { slope: f64, intercept: f64 },
    /// OpenSim `SimmSpline` (cubic, SIMM end conditions).
    Spline(SimmSpline),
    /// `f(x) = c[0] x^(n-1) + ... + c[n-1]` (decreasing powers, as OpenSim).
    Polynomial(Vec<f64>),
    /// `f(x) = scale * inner(x)`.
    Multiplier { scale: f64, inner: Box<Function> },
}

/// Cubic spline with SIMM's end conditions. `y(x) = y_k + dx (b_k + dx (c_k + dx d_k))`.
#[derive(Debug, Clone, PartialEq)]
pub struct SimmSpline {
    pub x: Vec<f64>,
    pub y: Vec<f64>,
    b: Vec<f64>,
    c: Vec<f64>,
    d: Vec<f64>,
    /// XML element name it was read from (`SimmSpline` or `NaturalCubicSpline`).
    pub xml_name: String,
}

const TINY_NUMBER: f64 = 0.0000001;

impl SimmSpline {
    /// Build from knots (x strictly increasing, at least 2 points).
    pub fn new(x: Vec<f64>, y: Vec<f64>) -> Result<Self, String> {
        if x.len() != y.len() {
            return Err(format!("spline x has {} values, y has {}", x.len(), y.len()));
        }
        if x.len() < 2 {
            return Err("spline needs at least 2 points".into());
        }
        let (b, c, d) = simm_coefficients(&x, &y);
        Ok(SimmSpline {
            x,
            y,
            b,
            c,
            d,
            xml_name: "SimmSpline".into(),
        })
    }

    #[inline]
    fn eval<T: Scalar>(&self, xv: T) -> (T, T, T) {
        let n = self.x.len();
        let ax = xv.re();
        let x = &self.x;
        if ax < x[0] {
            let dx = xv - T::cst(x[0]);
            return (T::cst(self.y[0]) + dx * T::cst(self.b[0]), T::cst(self.b[0]), T::zero());
        }
        if ax > x[n - 1] {
            let dx = xv - T::cst(x[n - 1]);
            return (
                T::cst(self.y[n - 1]) + dx * T::cst(self.b[n - 1]),
                T::cst(self.b[n - 1]),
                T::zero(),
            );
        }
        // OpenSim returns the knot value exactly within 2e-13 of an end point; the cubic
        // below gives the same value to rounding and keeps derivatives consistent.
        let k = if n < 3 {
            0
        } else if (ax - x[n - 1]).abs() <= 2e-13 {
            n - 1
        } else {
            let (mut i, mut j) = (0usize, n);
            loop {
                let k = (i + j) / 2;
                if ax < x[k] {
                    j = k;
                } else if ax > x[k + 1] {
                    i = k;
                } else {
                    break k;
                }
            }
        };
        let dx = xv - T::cst(x[k]);
        let (b, c, d) = (T::cst(self.b[k]), T::cst(self.c[k]), T::cst(self.d[k]));
        let two = T::cst(2.0);
        let three = T::cst(3.0);
        let v = T::cst(self.y[k]) + dx * (b + dx * (c + dx * d));
        let d1 = b + dx * (two * c + three * dx * d);
        let d2 = two * c + T::cst(6.0) * dx * d;
        (v, d1, d2)
    }
}

/// Port of `SimmSpline::calcCoefficients` (OpenSim 4.x).
fn simm_coefficients(x: &[f64], y: &[f64]) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
    let n = x.len();
    let mut b = vec![0.0; n];
    let mut c = vec![0.0; n];
    let mut d = vec![0.0; n];
    if n == 2 {
        let t = TINY_NUMBER.max(x[1] - x[0]);
        b[0] = (y[1] - y[0]) / t;
        b[1] = b[0];
        return (b, c, d);
    }
    let nm1 = n - 1;
    let nm2 = n - 2;
    d[0] = TINY_NUMBER.max(x[1] - x[0]);
    c[1] = (y[1] - y[0]) / d[0];
    for i in 1..nm1 {
        d[i] = TINY_NUMBER.max(x[i + 1] - x[i]);
        b[i] = 2.0 * (d[i - 1] + d[i]);
        c[i + 1] = (y[i + 1] - y[i]) / d[i];
        c[i] = c[i + 1] - c[i];
    }
    b[0] = -d[0];
    b[nm1] = -d[nm2];
    c[0] = 0.0;
    c[nm1] = 0.0;
    if n > 3 {
        let d31 = TINY_NUMBER.max(x[3] - x[1]);
        let d20 = TINY_NUMBER.max(x[2] - x[0]);
        let d1 = TINY_NUMBER.max(x[nm1] - x[n - 3]);
        let d2 = TINY_NUMBER.max(x[nm2] - x[n - 4]);
        let d30 = TINY_NUMBER.max(x[3] - x[0]);
        let d3 = TINY_NUMBER.max(x[nm1] - x[n - 4]);
        c[0] = c[2] / d31 - c[1] / d20;
        c[nm1] = c[nm2] / d1 - c[n - 3] / d2;
        c[0] = c[0] * d[0] * d[0] / d30;
        c[nm1] = -c[nm1] * d[nm2] * d[nm2] / d3;
    }
    for i in 1..n {
        let t = d[i - 1] / b[i - 1];
        b[i] -= t * d[i - 1];
        c[i] -= t * c[i - 1];
    }
    c[nm1] /= b[nm1];
    for j in 0..nm1 {
        let i = nm2 - j;
        c[i] = (c[i] - d[i] * c[i + 1]) / b[i];
    }
    b[nm1] = (y[nm1] - y[nm2]) / d[nm2] + d[nm2] * (c[nm2] + 2.0 * c[nm1]);
    for i in 0..nm1 {
        b[i] = (y[i + 1] - y[i]) / d[i] - d[i] * (c[i + 1] + 2.0 * c[i]);
        d[i] = (c[i + 1] - c[i]) / d[i];
        c[i] *= 3.0;
    }
    c[nm1] *= 3.0;
    d[nm1] = d[nm2];
    (b, c, d)
}

impl Function {
    /// Identity `f(x) = x`.
    pub fn identity() -> Self {
        Function::Linear {
            slope: 1.0,
            intercept: 0.0,
        }
    }

    /// True when the function does not depend on its argument.
    pub fn is_constant(&self) -> bool {
        match self {
            Function::Constant(_) => true,
            Function::Multiplier { inner, .. } => inner.is_constant(),
            Function::Polynomial(c) => c.len() <= 1,
            _ => false,
        }
    }

    /// Value at `x` (f64).
    pub fn value(&self, x: f64) -> f64 {
        self.eval(x).0
    }

    /// `(f(x), f'(x), f''(x))`.
    #[inline]
    pub fn eval<T: Scalar>(&self, x: T) -> (T, T, T) {
        match self {
            Function::Constant(v) => (T::cst(*v), T::zero(), T::zero()),
            Function::Linear { slope, intercept } => {
                (T::cst(*slope) * x + T::cst(*intercept), T::cst(*slope), T::zero())
            }
            Function::Spline(s) => s.eval(x),
            Function::Polynomial(c) => {
                // Horner for value, first and second derivative.
                let mut p = T::zero();
                let mut dp = T::zero();
                let mut ddp = T::zero();
                for &ci in c {
                    ddp = ddp * x + dp * T::cst(2.0);
                    dp = dp * x + p;
                    p = p * x + T::cst(ci);
                }
                (p, dp, ddp)
            }
            Function::Multiplier { scale, inner } => {
                let (v, d1, d2) = inner.eval(x);
                let s = T::cst(*scale);
                (s * v, s * d1, s * d2)
            }
        }
    }

    /// Multiply the function by `s` (keeps linear/constant forms simple).
    pub fn scaled(&self, s: f64) -> Function {
        match self {
            Function::Constant(v) => Function::Constant(v * s),
            Function::Linear { slope, intercept } => Function::Linear {
                slope: slope * s,
                intercept: intercept * s,
            },
            Function::Multiplier { scale, inner } => Function::Multiplier {
                scale: scale * s,
                inner: inner.clone(),
            },
            f => Function::Multiplier {
                scale: s,
                inner: Box::new(f.clone()),
            },
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use num_dual::Dual64;

    #[test]
    fn spline_derivatives_match_duals_and_fd() {
        let s = SimmSpline::new(
            vec![
                -2.0944, -1.74533, -1.39626, -1.0472, -0.698132, -0.349066, -0.174533, 0.197344,
            ],
            vec![-0.0032, 0.00179, 0.00411, 0.0041, 0.00212, -0.001, -0.0031, -0.005227],
        )
        .unwrap();
        let f = Function::Spline(s);
        for &x in &[-2.5, -2.0944, -1.5, -0.2, 0.0, 0.197344, 0.4] {
            let (v, d1, d2) = f.eval(x);
            let h = 1e-6;
            let fd1 = (f.value(x + h) - f.value(x - h)) / (2.0 * h);
            assert!((fd1 - d1).abs() < 1e-7, "x={x} {fd1} {d1}");
            let (vd, dd, _) = f.eval(Dual64::new(x, 1.0));
            assert!((vd.re - v).abs() < 1e-15 && (vd.eps - d1).abs() < 1e-14);
            assert!((dd.eps - d2).abs() < 1e-12);
        }
    }

    #[test]
    fn polynomial_horner() {
        let f = Function::Polynomial(vec![2.0, -3.0, 0.5, 1.0]); // 2x^3-3x^2+0.5x+1
        let (v, d1, d2) = f.eval(1.5f64);
        assert!((v - (2.0 * 3.375 - 3.0 * 2.25 + 0.75 + 1.0)).abs() < 1e-14);
        assert!((d1 - (6.0 * 2.25 - 6.0 * 1.5 + 0.5)).abs() < 1e-14);
        assert!((d2 - (12.0 * 1.5 - 6.0)).abs() < 1e-14);
    }
}
