//! Bridge between `gaitlab-ocp`'s scalar types and `gaitlab-body`'s.
//!
//! `gaitlab-ocp` evaluates user functions with `f64`, `JacDual = DualSVec64<8>` and
//! `HessDual = HyperDualSVec64<4, 4>`; `gaitlab-body` supports `f64`, `Dual64` and
//! `DualSVec64<N>`. Implementing `gaitlab_body::Scalar` for `HyperDualSVec64` is impossible here
//! (orphan rule: foreign trait, foreign type) and a newtype would need all of nalgebra's
//! `RealField`. Instead a body function is written once over `gaitlab_body::Scalar` and
//! dispatched on the concrete ocp type (`TypeId`):
//! * `f64` and `DualSVec64<8>` go straight to the body function;
//! * `HessDual` is answered from first-order duals: value and both gradient parts with
//!   `DualSVec64<4>` seeded with the hyper-dual's `eps1` / `eps2` directions, the second-order
//!   block `eps1eps2[a][b]` by central differences of the `eps1` directional derivative along
//!   each `eps2` direction (`h = 1e-5` in NLP-scaled units: error ~1e-10 relative).

use std::any::TypeId;
use std::sync::Mutex;

use gaitlab_body::{Model, Scalar as BodyScalar, Workspace};
use gaitlab_ocp::scalar::{HessDual, JacDual, HESS_CHUNK};
use gaitlab_ocp::{PointInfo, Scalar as OcpScalar};
use nalgebra::{SMatrix, SVector};
use num_dual::{Derivative, DualSVec64};

type D4 = DualSVec64<HESS_CHUNK>;

/// A function of one collocation point written over body's scalar types.
pub trait BodyEval: Send + Sync + 'static {
    /// Number of outputs.
    fn n_out(&self) -> usize;
    /// Evaluate `out = f(z)` (`out` zero-initialised).
    fn eval<T: BodyScalar>(&self, model: &Model, ws: &mut Workspace<T>, pt: &PointInfo, z: &[T], out: &mut [T]);
}

/// Scratch values shared by the threads evaluating one function: a caller takes one (or makes
/// a new one when all are in use) and puts it back, so concurrent evaluations never wait.
pub(crate) struct Pool<T> {
    items: Mutex<Vec<T>>,
}

impl<T> Pool<T> {
    pub fn new(first: T) -> Self {
        Pool {
            items: Mutex::new(vec![first]),
        }
    }
    pub fn with<R>(&self, make: impl FnOnce() -> T, f: impl FnOnce(&mut T) -> R) -> R {
        let taken = self.items.lock().unwrap_or_else(|e| e.into_inner()).pop();
        let mut item = taken.unwrap_or_else(make);
        let r = f(&mut item);
        self.items.lock().unwrap_or_else(|e| e.into_inner()).push(item);
        r
    }
}

/// A [`BodyEval`] with preallocated workspaces, callable with ocp's scalar types.
pub struct Bridged<F> {
    pub f: F,
    pub model: std::sync::Arc<Model>,
    ws_f: Pool<Workspace<f64>>,
    ws_j: Pool<Workspace<JacDual>>,
    ws_4: Pool<Workspace<D4>>,
    /// `false`: report zero second derivatives (the transcription then finds no Hessian
    /// entries for this function: a Gauss–Newton-type Hessian that ignores its curvature).
    pub second_order: bool,
}

#[inline]
pub(crate) fn cast<A: 'static, B: 'static>(s: &[A]) -> &[B] {
    assert_eq!(TypeId::of::<A>(), TypeId::of::<B>());
    // SAFETY: A and B are the same type (checked above).
    unsafe { std::slice::from_raw_parts(s.as_ptr() as *const B, s.len()) }
}

#[inline]
pub(crate) fn cast_mut<A: 'static, B: 'static>(s: &mut [A]) -> &mut [B] {
    assert_eq!(TypeId::of::<A>(), TypeId::of::<B>());
    // SAFETY: A and B are the same type (checked above).
    unsafe { std::slice::from_raw_parts_mut(s.as_mut_ptr() as *mut B, s.len()) }
}

/// Central-difference step (in the units of the hyper-dual's direction vectors, which the
/// transcription seeds with the variable scales).
const FD_H: f64 = 1e-5;

impl<F: BodyEval> Bridged<F> {
    pub fn new(f: F, model: std::sync::Arc<Model>) -> Self {
        let ws_f = Pool::new(Workspace::new(&model));
        let ws_j = Pool::new(Workspace::new(&model));
        let ws_4 = Pool::new(Workspace::new(&model));
        Bridged {
            f,
            model,
            ws_f,
            ws_j,
            ws_4,
            second_order: true,
        }
    }

    /// Evaluate with any scalar type `gaitlab-ocp` uses.
    pub fn call<D: OcpScalar>(&self, pt: &PointInfo, z: &[D], out: &mut [D]) {
        let id = TypeId::of::<D>();
        if id == TypeId::of::<f64>() {
            self.ws_f.with(
                || Workspace::new(&self.model),
                |ws| {
                    self.f
                        .eval(&self.model, ws, pt, cast::<D, f64>(z), cast_mut::<D, f64>(out))
                },
            );
        } else if id == TypeId::of::<JacDual>() {
            self.ws_j.with(
                || Workspace::new(&self.model),
                |ws| {
                    self.f
                        .eval(&self.model, ws, pt, cast::<D, JacDual>(z), cast_mut::<D, JacDual>(out))
                },
            );
        } else if id == TypeId::of::<HessDual>() {
            self.hess(pt, cast::<D, HessDual>(z), cast_mut::<D, HessDual>(out));
        } else {
            panic!(
                "gaitlab-gait bridge: unsupported scalar type {}",
                std::any::type_name::<D>()
            );
        }
    }

    /// Evaluate with f64 (convenience).
    pub fn value(&self, pt: &PointInfo, z: &[f64]) -> Vec<f64> {
        let mut out = vec![0.0; self.f.n_out()];
        self.call(pt, z, &mut out);
        out
    }

    fn dual4(&self, ws: &mut Workspace<D4>, pt: &PointInfo, z: &[f64], dirs: &[[f64; HESS_CHUNK]], out: &mut Vec<D4>) {
        let zd: Vec<D4> = z
            .iter()
            .zip(dirs)
            .map(|(&v, d)| {
                if d.iter().all(|x| *x == 0.0) {
                    D4::from_re(v)
                } else {
                    D4::new(v, Derivative::some(SVector::<f64, HESS_CHUNK>::from(*d)))
                }
            })
            .collect();
        out.clear();
        out.resize(self.f.n_out(), D4::from_re(0.0));
        self.f.eval(&self.model, ws, pt, &zd, out);
    }

    fn hess(&self, pt: &PointInfo, z: &[HessDual], out: &mut [HessDual]) {
        const K: usize = HESS_CHUNK;
        let n = z.len();
        let re: Vec<f64> = z.iter().map(|v| v.re).collect();
        let mut d1 = vec![[0.0; K]; n];
        let mut d2 = vec![[0.0; K]; n];
        for i in 0..n {
            if let Some(m) = z[i].eps1.0.as_ref() {
                for k in 0..K {
                    d1[i][k] = m[k];
                }
            }
            if let Some(m) = z[i].eps2.0.as_ref() {
                for k in 0..K {
                    d2[i][k] = m[k];
                }
            }
        }
        self.ws_4.with(
            || Workspace::new(&self.model),
            |ws| self.hess_with(ws, pt, &re, &d1, &d2, out),
        );
    }

    #[allow(clippy::too_many_arguments)]
    fn hess_with(
        &self,
        ws: &mut Workspace<D4>,
        pt: &PointInfo,
        re: &[f64],
        d1: &[[f64; HESS_CHUNK]],
        d2: &[[f64; HESS_CHUNK]],
        out: &mut [HessDual],
    ) {
        const K: usize = HESS_CHUNK;
        let n = re.len();
        let no = self.f.n_out();
        let mut o1 = Vec::new();
        let mut o2 = Vec::new();
        self.dual4(ws, pt, re, d1, &mut o1);
        self.dual4(ws, pt, re, d2, &mut o2);
        let mut h = vec![SMatrix::<f64, K, K>::zeros(); no];
        let mut op = Vec::new();
        let mut om = Vec::new();
        let any1 = self.second_order && d1.iter().any(|d| d.iter().any(|x| *x != 0.0));
        if any1 {
            for b in 0..K {
                if d2.iter().all(|d| d[b] == 0.0) {
                    continue;
                }
                let zp: Vec<f64> = (0..n).map(|i| re[i] + FD_H * d2[i][b]).collect();
                let zm: Vec<f64> = (0..n).map(|i| re[i] - FD_H * d2[i][b]).collect();
                self.dual4(ws, pt, &zp, d1, &mut op);
                self.dual4(ws, pt, &zm, d1, &mut om);
                for r in 0..no {
                    let (p, m) = (op[r].eps.0.as_ref(), om[r].eps.0.as_ref());
                    for a in 0..K {
                        let vp = p.map_or(0.0, |v| v[a]);
                        let vm = m.map_or(0.0, |v| v[a]);
                        h[r][(a, b)] = (vp - vm) / (2.0 * FD_H);
                    }
                }
            }
        }
        for r in 0..no {
            let e1 = SVector::<f64, K>::from_iterator((0..K).map(|a| o1[r].eps.0.as_ref().map_or(0.0, |v| v[a])));
            let e2 = SMatrix::<f64, 1, K>::from_iterator((0..K).map(|a| o2[r].eps.0.as_ref().map_or(0.0, |v| v[a])));
            out[r] = HessDual::new(
                o1[r].re,
                Derivative::some(e1),
                Derivative::some(e2),
                Derivative::some(h[r]),
            );
        }
    }
}

/// Hyper-dual inputs for a Hessian block test: `eps1` seeds inputs `a0..a0+4`, `eps2` seeds
/// `b0..b0+4` (the blocks ocp evaluates).
#[cfg(test)]
pub(crate) fn seed_hess_block(v: &[f64], a0: usize, b0: usize) -> Vec<gaitlab_ocp::scalar::HessDual> {
    use gaitlab_ocp::scalar::HessDual;
    use nalgebra::{SMatrix, SVector};
    use num_dual::Derivative;
    v.iter()
        .enumerate()
        .map(|(i, &x)| {
            let mut h = HessDual::from_re(x);
            if i >= a0 && i < a0 + 4 {
                let mut e = SVector::<f64, 4>::zeros();
                e[i - a0] = 1.0;
                h.eps1 = Derivative::some(e);
            }
            if i >= b0 && i < b0 + 4 {
                let mut e = SMatrix::<f64, 1, 4>::zeros();
                e[i - b0] = 1.0;
                h.eps2 = Derivative::some(e);
            }
            h
        })
        .collect()
}
