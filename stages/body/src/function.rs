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
    /// `Some`: the C³ smoothing of [`SimmSpline::smoothed`] (per segment, the coefficients of
    /// a degree-7 polynomial in the normalised segment coordinate) replaces the cubic.
    septic: Option<Vec<[f64; 8]>>,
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
            septic: None,
        })
    }

    /// A C³ version of the spline for gradient-based optimisation. A cubic spline's third
    /// derivative jumps at every knot, so anything that uses its second derivative (joint
    /// accelerations, hence inverse dynamics) has a kinked gradient there, and Newton-type
    /// solvers stall on a knot. Each segment becomes the degree-7 Hermite polynomial with the
    /// cubic spline's value, slope and curvature at both knots and, as third derivative, the
    /// mean of the two neighbouring segments' (the segment's own at the end knots). Values,
    /// slopes and curvatures at the knots are unchanged; between knots it differs from the
    /// cubic by O(jump of the third derivative × h³). Outside the knots it continues the end
    /// segments' polynomials (OpenSim extrapolates linearly, which is only C¹ there). Written to
    /// `.osim` as the original knots.
    pub fn smoothed(&self) -> SimmSpline {
        let n = self.x.len();
        let mut out = self.clone();
        if n < 2 {
            return out;
        }
        let seg = n - 1;
        let third = |k: usize| 6.0 * self.d[k.min(seg - 1)];
        // third derivative at knot i
        let g: Vec<f64> = (0..n)
            .map(|i| {
                if i == 0 {
                    third(0)
                } else if i == seg {
                    third(seg - 1)
                } else {
                    0.5 * (third(i - 1) + third(i))
                }
            })
            .collect();
        // at the knots: value, slope, curvature of the cubic spline, and g
        let at = |i: usize| -> [f64; 4] {
            if i < seg {
                [self.y[i], self.b[i], 2.0 * self.c[i], g[i]]
            } else {
                let h = self.x[seg] - self.x[seg - 1];
                let (b, c, d) = (self.b[seg - 1], self.c[seg - 1], self.d[seg - 1]);
                [
                    self.y[seg],
                    b + h * (2.0 * c + 3.0 * h * d),
                    2.0 * c + 6.0 * h * d,
                    g[i],
                ]
            }
        };
        // p(s) = Σ a_i s^i on s ∈ [0, 1]; rows: the m-th derivatives (m = 0..3) of s^4..s^7
        // at s = 1, for the conditions at the right knot
        let m = nalgebra::Matrix4::new(
            1.0, 1.0, 1.0, 1.0, 4.0, 5.0, 6.0, 7.0, 12.0, 20.0, 30.0, 42.0, 24.0, 60.0, 120.0, 210.0,
        );
        let minv = m.try_inverse().expect("constant Hermite matrix is invertible");
        let coefs = (0..seg)
            .map(|k| {
                let h = (self.x[k + 1] - self.x[k]).max(TINY_NUMBER);
                let scale = [1.0, h, h * h, h * h * h];
                let (l, r) = (at(k), at(k + 1));
                let a0 = l[0];
                let a1 = l[1] * scale[1];
                let a2 = l[2] * scale[2] / 2.0;
                let a3 = l[3] * scale[3] / 6.0;
                let rhs = nalgebra::Vector4::new(
                    r[0] - (a0 + a1 + a2 + a3),
                    r[1] * scale[1] - (a1 + 2.0 * a2 + 3.0 * a3),
                    r[2] * scale[2] - (2.0 * a2 + 6.0 * a3),
                    r[3] * scale[3] - 6.0 * a3,
                );
                let hi = minv * rhs;
                [a0, a1, a2, a3, hi[0], hi[1], hi[2], hi[3]]
            })
            .collect();
        out.septic = Some(coefs);
        out
    }

    /// Whether this is the C³ smoothing of [`SimmSpline::smoothed`].
    pub fn is_smoothed(&self) -> bool {
        self.septic.is_some()
    }

    /// Knot interval `k` with `x[k] <= ax <= x[k + 1]`, for `x[0] <= ax < x[n - 1]` and at
    /// least 3 knots (the search of OpenSim's `SimmSpline::calcValue`).
    fn interval(&self, ax: f64) -> usize {
        let x = &self.x;
        let (mut i, mut j) = (0usize, x.len());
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
    }

    #[inline]
    fn eval_septic<T: Scalar>(&self, a: &[[f64; 8]], xv: T) -> (T, T, T) {
        // outside the knots: the end segments' polynomials continue
        let (n, ax) = (self.x.len(), xv.re());
        let k = if n < 3 {
            0
        } else if ax >= self.x[n - 2] {
            n - 2
        } else {
            self.interval(ax.max(self.x[0]))
        };
        let h = (self.x[k + 1] - self.x[k]).max(TINY_NUMBER);
        let sv = (xv - T::cst(self.x[k])).mul_cst(1.0 / h);
        let c = &a[k];
        let (mut p, mut dp, mut ddp) = (T::cst(c[7]), T::zero(), T::zero());
        for i in (0..7).rev() {
            ddp = ddp * sv + dp.mul_cst(2.0);
            dp = dp * sv + p;
            p = p * sv + T::cst(c[i]);
        }
        (p, dp.mul_cst(1.0 / h), ddp.mul_cst(1.0 / (h * h)))
    }

    #[inline]
    fn eval<T: Scalar>(&self, xv: T) -> (T, T, T) {
        if let Some(a) = &self.septic {
            return self.eval_septic(a, xv);
        }
        let n = self.x.len();
        let ax = xv.re();
        let x = &self.x;
        if ax < x[0] {
            let dx = xv - T::cst(x[0]);
            return (T::cst(self.y[0]) + dx.mul_cst(self.b[0]), T::cst(self.b[0]), T::zero());
        }
        if ax > x[n - 1] {
            let dx = xv - T::cst(x[n - 1]);
            return (
                T::cst(self.y[n - 1]) + dx.mul_cst(self.b[n - 1]),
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
            self.interval(ax)
        };
        let dx = xv - T::cst(x[k]);
        // products with the (constant) coefficients are scalings
        let (b, c, d) = (T::cst(self.b[k]), self.c[k], self.d[k]);
        let two_c = T::cst(2.0 * c);
        let v = T::cst(self.y[k]) + dx * (b + dx * (T::cst(c) + dx.mul_cst(d)));
        let d1 = b + dx * (two_c + dx.mul_cst(3.0).mul_cst(d));
        let d2 = two_c + dx.mul_cst(6.0).mul_cst(d);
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
                (x.mul_cst(*slope) + T::cst(*intercept), T::cst(*slope), T::zero())
            }
            Function::Spline(s) => s.eval(x),
            Function::Polynomial(c) => {
                // Horner for value, first and second derivative.
                let mut p = T::zero();
                let mut dp = T::zero();
                let mut ddp = T::zero();
                for &ci in c {
                    ddp = ddp * x + dp.mul_cst(2.0);
                    dp = dp * x + p;
                    p = p * x + T::cst(ci);
                }
                (p, dp, ddp)
            }
            Function::Multiplier { scale, inner } => {
                let (v, d1, d2) = inner.eval(x);
                (v.mul_cst(*scale), d1.mul_cst(*scale), d2.mul_cst(*scale))
            }
        }
    }

    /// The same function with every spline replaced by its C³ smoothing
    /// ([`SimmSpline::smoothed`]).
    pub fn smoothed(&self) -> Function {
        match self {
            Function::Spline(s) => Function::Spline(s.smoothed()),
            Function::Multiplier { scale, inner } => Function::Multiplier {
                scale: *scale,
                inner: Box::new(inner.smoothed()),
            },
            f => f.clone(),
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

    /// The C³ smoothing keeps value, slope and curvature at every knot, has a continuous third
    /// derivative (the cubic's jumps), its f' and f'' agree with central differences of f and
    /// f', and it stays close to the cubic between knots.
    #[test]
    fn smoothed_spline_is_c3_and_keeps_the_knots() {
        let x = vec![
            -2.0944, -1.74533, -1.39626, -1.0472, -0.698132, -0.349066, -0.174533, 0.197344, 0.337395, 0.490178,
            1.52146, 2.0944,
        ];
        let y = vec![
            -0.0032, 0.00179, 0.00411, 0.0041, 0.00212, -0.001, -0.0031, -0.005227, -0.005435, -0.005574, -0.005435,
            -0.00525,
        ];
        let cubic = SimmSpline::new(x.clone(), y).unwrap();
        let smooth = Function::Spline(cubic.smoothed());
        let cubic = Function::Spline(cubic);
        let third = |f: &Function, v: f64| {
            let h = 1e-6;
            (f.eval(v + h).2 - f.eval(v - h).2) / (2.0 * h)
        };
        let mut max_dev: f64 = 0.0;
        for w in x.windows(2) {
            for k in 0..=20 {
                let v = w[0] + (w[1] - w[0]) * k as f64 / 20.0;
                max_dev = max_dev.max((smooth.value(v) - cubic.value(v)).abs());
            }
        }
        for (i, &v) in x.iter().enumerate() {
            let (a, b) = (cubic.eval(v), smooth.eval(v));
            assert!(
                (a.0 - b.0).abs() < 1e-15 && (a.1 - b.1).abs() < 1e-12 && (a.2 - b.2).abs() < 1e-10,
                "knot {i}: {a:?} vs {b:?}"
            );
            if i > 0 && i + 1 < x.len() {
                // across the knot (±10 µrad): the cubic's third derivative jumps, the smoothed
                // one changes by its (bounded) fourth derivative times the distance only
                let e = 1e-5;
                let (l, r) = (third(&smooth, v - e), third(&smooth, v + e));
                let (cl, cr) = (third(&cubic, v - e), third(&cubic, v + e));
                assert!(
                    (l - r).abs() < 0.02 * (cl - cr).abs() + 1e-6,
                    "knot {i}: third derivative {l} | {r} (cubic {cl} | {cr})"
                );
            }
        }
        for &v in &[-2.3, -1.9, -0.8, -0.2, 0.25, 1.0, 2.2] {
            let h = 1e-6;
            let (_, d1, d2) = smooth.eval(v);
            let fd1 = (smooth.value(v + h) - smooth.value(v - h)) / (2.0 * h);
            let fd2 = (smooth.eval(v + h).1 - smooth.eval(v - h).1) / (2.0 * h);
            assert!(
                (fd1 - d1).abs() < 1e-8 && (fd2 - d2).abs() < 1e-6,
                "x={v}: {d1} {fd1} {d2} {fd2}"
            );
        }
        // the knee translation of gait2354 spans ~9 mm; the smoothing moves it by microns
        assert!(max_dev < 2e-5, "deviation from the cubic {max_dev}");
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
