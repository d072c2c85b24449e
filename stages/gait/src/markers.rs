//! Marker-tracking integrand `w Σ_j w_j ‖m_j(q) − m_j,exp(t)‖²` (`w_j`: relative marker
//! weights, e.g. IK's) with analytic derivatives.
//!
//! All three of ocp's scalar types are answered from one `f64` forward-kinematics pass plus the
//! analytic marker Jacobian `J = ∂m/∂q` (`gaitlab_body::marker_jacobian`):
//! * value `w Σ r²`;
//! * gradient `2 w rᵀ J` (exact), pushed through the inputs' dual parts;
//! * second order (`HessDual`), with `exact = true` (the tracking default): the exact Hessian
//!   through [`crate::bridge::Bridged`] (one hyper-dual FK pass per 4×4 block). With
//!   `exact = false`: Gauss–Newton `2 w (J D₁)ᵀ (J D₂)` (the marker curvature `Σ r ∂²m/∂q²`
//!   dropped), cheaper, but on real markers that the model cannot fit (residuals of cm) the
//!   interior-point iteration cycles with it.

use std::any::{Any, TypeId};

use gaitlab_body::{forward_kinematics, marker_jacobian, marker_positions, Model, Workspace};
use gaitlab_ocp::scalar::{HessDual, JacDual, HESS_CHUNK, JAC_CHUNK};
use gaitlab_ocp::{Dims, PointFunction, PointInfo, Scalar, Var};
use nalgebra::{DMatrix, Vector3};

use crate::bridge::{BodyEval, Bridged, Pool};
use crate::reference::interp;

/// Marker reference on a fine grid and the weight.
#[derive(Clone)]
pub(crate) struct MarkerData {
    /// model marker index per tracked marker
    pub markers: Vec<usize>,
    pub time: Vec<f64>,
    /// per tracked marker, per axis, per sample
    pub data: Vec<[Vec<f64>; 3]>,
    /// weight of the whole goal (1/σ²)
    pub weight: f64,
    /// square roots of the relative marker weights, per tracked marker
    pub sqrt_w: Vec<f64>,
}

impl MarkerData {
    fn target(&self, j: usize, a: usize, t: f64) -> f64 {
        interp(&self.time, &self.data[j][a], t)
    }
}

/// The same integrand over body scalars (exact-Hessian path through the bridge).
impl BodyEval for MarkerData {
    fn n_out(&self) -> usize {
        1
    }
    fn eval<T: Scalar>(&self, model: &Model, ws: &mut Workspace<T>, pt: &PointInfo, z: &[T], out: &mut [T]) {
        forward_kinematics(model, ws, z);
        let mut mk = vec![Vector3::from_element(T::cst(0.0)); model.n_markers()];
        marker_positions(model, ws, &mut mk);
        let mut acc = T::cst(0.0);
        for (j, &m) in self.markers.iter().enumerate() {
            for a in 0..3 {
                let d = (mk[m][a] - T::cst(self.target(j, a, pt.time))) * T::cst(self.sqrt_w[j]);
                acc += d * d;
            }
        }
        out[0] = acc * T::cst(self.weight);
    }
}

struct Scratch {
    ws: Workspace<f64>,
    mk: Vec<Vector3<f64>>,
    jac: DMatrix<f64>,
}

/// Marker-tracking goal over the gathered `q` variables.
pub(crate) struct MarkerGoal {
    md: MarkerData,
    vars: Vec<Var>,
    model: std::sync::Arc<Model>,
    scratch: Pool<Scratch>,
    /// `Some`: exact second derivatives through the bridge.
    exact: Option<Bridged<MarkerData>>,
}

impl MarkerGoal {
    pub fn new(md: MarkerData, vars: Vec<Var>, model: std::sync::Arc<Model>, exact_hessian: bool) -> Self {
        let scratch = Scratch {
            ws: Workspace::new(&model),
            mk: vec![Vector3::zeros(); model.n_markers()],
            jac: DMatrix::zeros(3 * model.n_markers(), model.ndof()),
        };
        let exact = exact_hessian.then(|| Bridged::new(md.clone(), model.clone()));
        MarkerGoal {
            md,
            vars,
            model,
            scratch: Pool::new(scratch),
            exact,
        }
    }

    /// Value, weighted residuals `r` (tracked markers × 3) and `J` rows of the tracked markers
    /// (`jr[k]` = row of residual k, ndof long); returns f.
    fn eval_f64(&self, t: f64, q: &[f64], want_jac: bool, r: &mut Vec<f64>, jr: &mut Vec<f64>) -> f64 {
        let model = &*self.model;
        let make = || Scratch {
            ws: Workspace::new(model),
            mk: vec![Vector3::zeros(); model.n_markers()],
            jac: DMatrix::zeros(3 * model.n_markers(), model.ndof()),
        };
        self.scratch.with(make, |s| self.eval_with(s, t, q, want_jac, r, jr))
    }

    fn eval_with(
        &self,
        s: &mut Scratch,
        t: f64,
        q: &[f64],
        want_jac: bool,
        r: &mut Vec<f64>,
        jr: &mut Vec<f64>,
    ) -> f64 {
        let model = &*self.model;
        let Scratch { ws, mk, jac } = s;
        forward_kinematics(model, ws, q);
        marker_positions(model, ws, mk);
        if want_jac {
            marker_jacobian(model, ws, jac);
        }
        let n = model.ndof();
        r.clear();
        jr.clear();
        let mut acc = 0.0;
        for (j, &m) in self.md.markers.iter().enumerate() {
            let sw = self.md.sqrt_w[j];
            for a in 0..3 {
                let d = (mk[m][a] - self.md.target(j, a, t)) * sw;
                acc += d * d;
                r.push(d);
                if want_jac {
                    jr.extend((0..n).map(|c| jac[(3 * m + a, c)] * sw));
                }
            }
        }
        acc * self.md.weight
    }
}

impl MarkerGoal {
    /// `JacDual` result: value and gradient `g = 2 w Jᵀ r` pushed through the inputs' seeds.
    fn first_order(&self, t: f64, zj: &[JacDual]) -> JacDual {
        let (mut r, mut jr) = (vec![], vec![]);
        let n = zj.len();
        let w = self.md.weight;
        let q: Vec<f64> = zj.iter().map(|v| v.re).collect();
        let f = self.eval_f64(t, &q, true, &mut r, &mut jr);
        let mut g = vec![0.0; n];
        for (k, rk) in r.iter().enumerate() {
            for c in 0..n {
                g[c] += 2.0 * w * rk * jr[k * n + c];
            }
        }
        let mut e = [0.0; JAC_CHUNK];
        for c in (0..n).filter(|&c| !zj[c].is_constant()) {
            for (ek, dk) in e.iter_mut().zip(&zj[c].eps) {
                *ek += dk * g[c];
            }
        }
        JacDual::new(f, e)
    }

    /// `HessDual` result without the marker curvature: value, gradient through both seed
    /// sets, and the Gauss–Newton block `2 w (J D₁)ᵀ (J D₂)`.
    fn gauss_newton(&self, t: f64, zh: &[HessDual]) -> HessDual {
        const K: usize = HESS_CHUNK;
        let (mut r, mut jr) = (vec![], vec![]);
        let n = zh.len();
        let w = self.md.weight;
        let q: Vec<f64> = zh.iter().map(|v| v.re).collect();
        let f = self.eval_f64(t, &q, true, &mut r, &mut jr);
        let nr = r.len();
        let seeded = |e: &[f64; K]| e.iter().any(|&v| v != 0.0);
        // Directional Jacobians J D1 (nr × K) and J D2 (nr × K).
        let mut jd1 = vec![[0.0; K]; nr];
        let mut jd2 = vec![[0.0; K]; nr];
        for c in 0..n {
            let d1 = seeded(&zh[c].eps1).then_some(&zh[c].eps1);
            let d2 = seeded(&zh[c].eps2).then_some(&zh[c].eps2);
            if d1.is_none() && d2.is_none() {
                continue;
            }
            for k in 0..nr {
                let jv = jr[k * n + c];
                if jv == 0.0 {
                    continue;
                }
                if let Some(m) = d1 {
                    for a in 0..K {
                        jd1[k][a] += jv * m[a];
                    }
                }
                if let Some(m) = d2 {
                    for a in 0..K {
                        jd2[k][a] += jv * m[a];
                    }
                }
            }
        }
        let mut e1 = [0.0; K];
        let mut e2 = [0.0; K];
        let mut h = [[0.0; K]; K];
        for k in 0..nr {
            for a in 0..K {
                e1[a] += 2.0 * w * r[k] * jd1[k][a];
                e2[a] += 2.0 * w * r[k] * jd2[k][a];
                for b in 0..K {
                    h[a][b] += 2.0 * w * jd1[k][a] * jd2[k][b];
                }
            }
        }
        HessDual::new(f, e1, e2, h)
    }
}

impl PointFunction for MarkerGoal {
    fn n_out(&self) -> usize {
        1
    }
    /// `f64`, `JacDual` and (Gauss–Newton) `HessDual` from one `f64` pass and the analytic
    /// marker Jacobian; exact `HessDual` and any other scalar type through the body function.
    fn eval<D: Scalar>(&self, pt: &PointInfo, x: &[D], u: &[D], p: &[D], out: &mut [D]) {
        let z: Vec<D> = self.vars.iter().map(|v| v.get(x, u, p)).collect();
        let hess = TypeId::of::<D>() == TypeId::of::<HessDual>();
        if let (Some(b), true) = (&self.exact, hess) {
            b.call(pt, &z, out);
            return;
        }
        let (zs, o): (&dyn Any, &mut dyn Any) = (&z, &mut out[0]);
        if let (Some(q), Some(o)) = (zs.downcast_ref::<Vec<f64>>(), o.downcast_mut::<f64>()) {
            *o = self.eval_f64(pt.time, q, false, &mut vec![], &mut vec![]);
        } else if let (Some(zj), Some(o)) = (zs.downcast_ref::<Vec<JacDual>>(), o.downcast_mut::<JacDual>()) {
            *o = self.first_order(pt.time, zj);
        } else if let (Some(zh), Some(o)) = (zs.downcast_ref::<Vec<HessDual>>(), o.downcast_mut::<HessDual>()) {
            *o = self.gauss_newton(pt.time, zh);
        } else {
            let mut ws = Workspace::new(&self.model);
            BodyEval::eval(&self.md, &self.model, &mut ws, pt, &z, out);
        }
    }
    fn validate(&self, dims: &Dims) -> gaitlab_ocp::Result<()> {
        self.vars.iter().try_for_each(|v| v.validate(dims))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::Arc;

    fn setup(exact: bool, offset: f64) -> (MarkerGoal, Vec<f64>, usize) {
        let (model, _) = gaitlab_opensim::load_model("builtin:fullbody").unwrap();
        let n = model.ndof();
        let q: Vec<f64> = (0..n).map(|i| 0.1 * ((i as f64) * 1.7).sin()).collect();
        let mut ws = Workspace::<f64>::new(&model);
        forward_kinematics(&model, &mut ws, &q);
        let mut mk = vec![Vector3::zeros(); model.n_markers()];
        marker_positions(&model, &ws, &mut mk);
        let nm = model.n_markers();
        let data: Vec<[Vec<f64>; 3]> = (0..nm)
            .map(|m| [0, 1, 2].map(|a| vec![mk[m][a] + offset * ((m + a) as f64).cos(); 2]))
            .collect();
        let md = MarkerData {
            markers: (0..nm).collect(),
            time: vec![0.0, 1.0],
            data,
            weight: 1e4,
            sqrt_w: (0..nm).map(|m| 0.5 + 0.5 * (m % 3) as f64).collect(),
        };
        let vars = (0..n).map(Var::State).collect();
        (MarkerGoal::new(md, vars, Arc::new(model), exact), q, n)
    }

    fn hess(g: &MarkerGoal, q: &[f64], a0: usize, b0: usize) -> HessDual {
        let pt = PointInfo {
            index: 0,
            node: Some(0),
            tau: 0.5,
            time: 0.5,
            probe: false,
        };
        let z = crate::bridge::seed_hess_block(&q, a0, b0);
        let mut out = vec![HessDual::from_re(0.0)];
        g.eval(&pt, &z, &[], &[], &mut out);
        out[0]
    }

    /// Gradient (dual and hyper-dual parts) vs central differences; the Gauss–Newton block
    /// equals the exact Hessian where the residuals vanish.
    #[test]
    fn marker_goal_derivatives() {
        let pt = PointInfo {
            index: 0,
            node: Some(0),
            tau: 0.5,
            time: 0.5,
            probe: false,
        };
        let (g, q, n) = setup(false, 0.02);
        let f = |z: &[f64]| {
            let mut o = [0.0];
            g.eval(&pt, z, &[], &[], &mut o);
            o[0]
        };
        let mut err: f64 = 0.0;
        for j in 0..n {
            let zd: Vec<JacDual> = q
                .iter()
                .enumerate()
                .map(|(i, &v)| {
                    if i == j {
                        JacDual::variable(v, 0)
                    } else {
                        JacDual::from_re(v)
                    }
                })
                .collect();
            let mut o = vec![JacDual::from_re(0.0)];
            g.eval(&pt, &zd, &[], &[], &mut o);
            let (mut zp, mut zm) = (q.clone(), q.clone());
            zp[j] += 1e-6;
            zm[j] -= 1e-6;
            let fd = (f(&zp) - f(&zm)) / 2e-6;
            let ad = o[0].eps[0];
            err = err.max((fd - ad).abs() / (1.0 + fd.abs()));
            let h = hess(&g, &q, j.min(n - 4), 0);
            let a1 = h.eps1[j - j.min(n - 4)];
            err = err.max((fd - a1).abs() / (1.0 + fd.abs()));
        }
        assert!(err < 1e-5, "gradient error {err}");
        // Zero residual: Gauss–Newton == exact.
        let (gn, q, n) = setup(false, 0.0);
        let (ex, _, _) = setup(true, 0.0);
        let mut err: f64 = 0.0;
        for (a0, b0) in [(0, 0), (3, 8), (6, n - 4), (n - 4, n - 4)] {
            let (h1, h2) = (hess(&gn, &q, a0, b0), hess(&ex, &q, a0, b0));
            let m = |h: HessDual| nalgebra::Matrix4::from_fn(|a, b| h.eps1eps2[a][b]);
            let (m1, m2) = (m(h1), m(h2));
            err = err.max((m1 - m2).abs().max() / (1.0 + m2.abs().max()));
        }
        assert!(err < 1e-4, "GN vs exact at zero residual {err}");
    }
}
