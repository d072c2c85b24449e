//! Bridge between `gaitlab-ocp`'s scalar types and `gaitlab-body`'s.
//!
//! `gaitlab-ocp` evaluates user functions with `f64`, `JacDual = DualSVec64<8>` and
//! `HessDual = HyperDualSVec64<4, 4>` (num-dual). A body function is written once over
//! `gaitlab_body::Scalar` and dispatched on the concrete ocp type (`TypeId`):
//! * `f64` goes straight to the body function;
//! * `JacDual` and `HessDual` are copied into body's branch-free fixed-size forward-mode types
//!   ([`FDual<8>`], [`FHyperDual<4, 4>`]: the same derivatives, 2–6× faster than num-dual's
//!   optional-part vectors), evaluated, and copied back. Second derivatives are exact (one
//!   hyper-dual pass per Hessian block);
//! * with `second_order = false` the second-order part is reported as zero, so the
//!   transcription finds no Hessian entries for the function (a Gauss–Newton-type Hessian).

use std::any::TypeId;
use std::sync::Mutex;

use gaitlab_body::{FDual, FHyperDual, Model, Scalar as BodyScalar, Workspace};
use gaitlab_ocp::scalar::{HessDual, JacDual, HESS_CHUNK, JAC_CHUNK};
use gaitlab_ocp::{PointInfo, Scalar as OcpScalar};

type FJ = FDual<JAC_CHUNK>;
type FH = FHyperDual<HESS_CHUNK, HESS_CHUNK>;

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
    ws_j: Pool<Workspace<FJ>>,
    ws_h: Pool<Workspace<FH>>,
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

impl<F: BodyEval> Bridged<F> {
    pub fn new(f: F, model: std::sync::Arc<Model>) -> Self {
        let ws_f = Pool::new(Workspace::new(&model));
        let ws_j = Pool::new(Workspace::new(&model));
        let ws_h = Pool::new(Workspace::new(&model));
        Bridged {
            f,
            model,
            ws_f,
            ws_j,
            ws_h,
            second_order: true,
        }
    }

    /// Evaluate with any scalar type `gaitlab-ocp` uses.
    pub fn call<D: OcpScalar>(&self, pt: &PointInfo, z: &[D], out: &mut [D]) {
        let id = TypeId::of::<D>();
        if id == TypeId::of::<f64>() {
            self.eval_in(&self.ws_f, pt, cast::<D, f64>(z), cast_mut::<D, f64>(out));
        } else if id == TypeId::of::<JacDual>() {
            let zf: Vec<FJ> = cast::<D, JacDual>(z).iter().map(FJ::from_num_dual).collect();
            let mut of = vec![FJ::from_re(0.0); out.len()];
            self.eval_in(&self.ws_j, pt, &zf, &mut of);
            for (o, v) in cast_mut::<D, JacDual>(out).iter_mut().zip(&of) {
                *o = v.to_num_dual();
            }
        } else if id == TypeId::of::<HessDual>() {
            let zf: Vec<FH> = cast::<D, HessDual>(z).iter().map(FH::from_num_dual).collect();
            let mut of = vec![FH::from_re(0.0); out.len()];
            self.eval_in(&self.ws_h, pt, &zf, &mut of);
            for (o, v) in cast_mut::<D, HessDual>(out).iter_mut().zip(&mut of) {
                if !self.second_order {
                    v.eps1eps2 = [[0.0; HESS_CHUNK]; HESS_CHUNK];
                }
                *o = v.to_num_dual();
            }
        } else {
            panic!(
                "gaitlab-gait bridge: unsupported scalar type {}",
                std::any::type_name::<D>()
            );
        }
    }

    /// The body function with a workspace from `pool`.
    fn eval_in<T: BodyScalar>(&self, pool: &Pool<Workspace<T>>, pt: &PointInfo, z: &[T], out: &mut [T]) {
        pool.with(
            || Workspace::new(&self.model),
            |ws| self.f.eval(&self.model, ws, pt, z, out),
        );
    }

    /// Evaluate with f64 (convenience).
    pub fn value(&self, pt: &PointInfo, z: &[f64]) -> Vec<f64> {
        let mut out = vec![0.0; self.f.n_out()];
        self.call(pt, z, &mut out);
        out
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
