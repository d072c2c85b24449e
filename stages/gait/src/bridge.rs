//! Bridge between body functions and `gaitlab-ocp`'s point functions.
//!
//! `gaitlab-ocp` evaluates user functions with `f64`, `JacDual = FDual<8>` and
//! `HessDual = FHyperDual<4, 4>`, and `gaitlab-body` is written over the same
//! [`Scalar`] trait (both from `gaitlab-dual`). A body function ([`BodyEval`]) is therefore
//! evaluated directly with whatever scalar ocp passes: no conversion and no copies. The bridge
//! adds what the body function needs besides its inputs:
//! * a preallocated [`Workspace`] per scalar type (pools for `f64`, `JacDual` and `HessDual`,
//!   selected with `Any::downcast_ref`; any other scalar type gets a fresh workspace per call);
//! * with `second_order = false` the second-order part of `HessDual` results is reported as
//!   zero and `HessTracer` results carry no second-order pairs, so the transcription finds no
//!   Hessian entries for the function (a Gauss–Newton-type Hessian). Second derivatives are
//!   otherwise exact (one hyper-dual pass per Hessian block).

use std::any::Any;
use std::sync::Mutex;

use gaitlab_body::{Model, Workspace};
use gaitlab_ocp::scalar::{HessDual, HessTracer, JacDual, HESS_CHUNK};
use gaitlab_ocp::{PointInfo, Scalar};

/// A function of one collocation point written over the shared scalar trait.
pub trait BodyEval: Send + Sync + 'static {
    /// Number of outputs.
    fn n_out(&self) -> usize;
    /// Evaluate `out = f(z)` (`out` zero-initialised).
    fn eval<T: Scalar>(&self, model: &Model, ws: &mut Workspace<T>, pt: &PointInfo, z: &[T], out: &mut [T]);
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

/// A [`BodyEval`] with preallocated workspaces, callable with any scalar type.
pub struct Bridged<F> {
    pub f: F,
    pub model: std::sync::Arc<Model>,
    ws_f: Pool<Workspace<f64>>,
    ws_j: Pool<Workspace<JacDual>>,
    ws_h: Pool<Workspace<HessDual>>,
    /// `false`: report zero second derivatives and no traced second-order pairs (the
    /// transcription then finds no Hessian entries for this function: a Gauss–Newton-type
    /// Hessian that ignores its curvature).
    pub second_order: bool,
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

    /// Evaluate `out = f(z)` with any scalar type (ocp's `f64`, `JacDual`, `HessDual`).
    pub fn call<D: Scalar>(&self, pt: &PointInfo, z: &[D], out: &mut [D]) {
        match self.pool::<D>() {
            Some(pool) => pool.with(
                || Workspace::new(&self.model),
                |ws| self.f.eval(&self.model, ws, pt, z, out),
            ),
            None => self.f.eval(&self.model, &mut Workspace::new(&self.model), pt, z, out),
        }
        if !self.second_order {
            for o in out.iter_mut() {
                let o = o as &mut dyn Any;
                if let Some(h) = o.downcast_mut::<HessDual>() {
                    h.eps1eps2 = [[0.0; HESS_CHUNK]; HESS_CHUNK];
                } else if let Some(t) = o.downcast_mut::<HessTracer>() {
                    t.h = [0; HessTracer::WIDTH];
                }
            }
        }
    }

    /// The workspace pool for scalar type `D`, if the bridge keeps one.
    fn pool<D: Scalar>(&self) -> Option<&Pool<Workspace<D>>> {
        let pools: [&dyn Any; 3] = [&self.ws_f, &self.ws_j, &self.ws_h];
        pools.into_iter().find_map(|p| p.downcast_ref())
    }

    /// Evaluate with f64 (convenience).
    pub fn value(&self, pt: &PointInfo, z: &[f64]) -> Vec<f64> {
        let mut out = vec![0.0; self.f.n_out()];
        self.call(pt, z, &mut out);
        out
    }
}

/// Worst relative error, `|fd − ad| / (1 + |fd|)`, of the 4×4 Hessian blocks `(a0.., b0..)` of
/// a 6-output function: hyper-dual second derivatives (`call`, seeded by [`seed_hess_block`])
/// against central differences of its values (`f`), steps `1e-4 (1 + |z|)`.
#[cfg(test)]
pub(crate) fn hessian_block_error(
    z: &[f64],
    blocks: &[(usize, usize)],
    call: impl Fn(&[HessDual], &mut [HessDual]),
    f: impl Fn(&[f64]) -> Vec<f64>,
) -> f64 {
    let mut max_err: f64 = 0.0;
    for &(a0, b0) in blocks {
        let zh = seed_hess_block(z, a0, b0);
        let mut out = vec![HessDual::from_re(0.0); 6];
        call(&zh, &mut out);
        for ia in 0..4 {
            for ib in 0..4 {
                let (i, j) = (a0 + ia, b0 + ib);
                let (hi, hj) = (1e-4 * (1.0 + z[i].abs()), 1e-4 * (1.0 + z[j].abs()));
                let ev = |di: f64, dj: f64| {
                    let mut zz = z.to_vec();
                    zz[i] += di;
                    zz[j] += dj;
                    f(&zz)
                };
                let (pp, pm, mp, mm) = (ev(hi, hj), ev(hi, -hj), ev(-hi, hj), ev(-hi, -hj));
                for r in 0..6 {
                    let fd = (pp[r] - pm[r] - mp[r] + mm[r]) / (4.0 * hi * hj);
                    let ad = out[r].eps1eps2[ia][ib];
                    max_err = max_err.max((fd - ad).abs() / (1.0 + fd.abs()));
                }
            }
        }
    }
    max_err
}

/// Hyper-dual inputs for a Hessian block test: `eps1` seeds inputs `a0..a0+4`, `eps2` seeds
/// `b0..b0+4` (the blocks ocp evaluates).
#[cfg(test)]
pub(crate) fn seed_hess_block(v: &[f64], a0: usize, b0: usize) -> Vec<HessDual> {
    v.iter()
        .enumerate()
        .map(|(i, &x)| {
            let mut h = HessDual::from_re(x);
            if i >= a0 && i < a0 + 4 {
                h = h.derivative1(i - a0);
            }
            if i >= b0 && i < b0 + 4 {
                h = h.derivative2(i - b0);
            }
            h
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use gaitlab_body::{forward_kinematics, FDual};
    use std::sync::Arc;

    /// World x of the last body after forward kinematics, times z_0².
    struct Fk;
    impl BodyEval for Fk {
        fn n_out(&self) -> usize {
            1
        }
        fn eval<T: Scalar>(&self, model: &Model, ws: &mut Workspace<T>, _: &PointInfo, z: &[T], out: &mut [T]) {
            forward_kinematics(model, ws, z);
            out[0] = ws.pos[model.n_bodies() - 1][0] * z[0] * z[0];
        }
    }

    /// Pooled (`f64`, `JacDual`, `HessDual`) and unpooled (`FDual<2>`, `HessTracer`) scalars
    /// give the same values; `second_order = false` zeroes only the second-order part.
    #[test]
    fn any_scalar_type_and_first_order_only() {
        let (model, _) = gaitlab_opensim::load_model("builtin:fullbody").unwrap();
        let n = model.ndof();
        let z: Vec<f64> = (0..n).map(|i| 0.1 + 0.01 * i as f64).collect();
        let mut b = Bridged::new(Fk, Arc::new(model));
        let pt = PointInfo {
            index: 0,
            node: Some(0),
            tau: 0.0,
            time: 0.0,
            probe: false,
        };
        let v = b.value(&pt, &z)[0];
        let z2: Vec<FDual<2>> = z.iter().map(|&x| FDual::from_re(x)).collect();
        let mut o2 = [FDual::from_re(0.0)];
        b.call(&pt, &z2, &mut o2);
        assert_eq!(o2[0].re, v);
        let zh = seed_hess_block(&z, 0, 0);
        let mut oh = [HessDual::from_re(0.0)];
        b.call(&pt, &zh, &mut oh);
        assert_eq!(oh[0].re, v);
        assert!(oh[0].eps1eps2[0][0] != 0.0);
        b.second_order = false;
        let mut og = [HessDual::from_re(0.0)];
        b.call(&pt, &zh, &mut og);
        assert_eq!((og[0].re, og[0].eps1), (v, oh[0].eps1));
        assert!(og[0].eps1eps2.iter().flatten().all(|&e| e == 0.0));
        // The sparsity tracer: first-order dependence kept, no second-order pairs.
        let zt: Vec<HessTracer> = z
            .iter()
            .enumerate()
            .map(|(k, &x)| match k < HessTracer::WIDTH {
                true => HessTracer::from_re(x).derivative1(k).derivative2(k),
                false => HessTracer::from_re(x),
            })
            .collect();
        let mut ot = [HessTracer::from_re(0.0)];
        b.call(&pt, &zt, &mut ot);
        assert_eq!((ot[0].re, ot[0].d1 & 1), (v, 1));
        assert!(ot[0].h.iter().all(|&w| w == 0));
        b.second_order = true;
        b.call(&pt, &zt, &mut ot);
        assert!(ot[0].hess(0, 0));
    }
}
