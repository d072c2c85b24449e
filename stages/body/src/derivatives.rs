//! Derivatives through dual numbers: Jacobians of inverse dynamics w.r.t. (q, q̇, q̈) and of
//! marker positions w.r.t. q, using `DualSVec64<N>` (N directions per pass). Allocation-free
//! after [`IdJacobian::new`].

use crate::kinematics::{forward_kinematics, marker_positions};
use crate::model::Model;
use crate::rnea::{inverse_dynamics, ExternalLoad};
use crate::workspace::Workspace;
use nalgebra::{DMatrix, Vector3};
use num_dual::DualSVec64;

/// Which inputs to differentiate ID with respect to.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum IdWrt {
    Q,
    Qd,
    Qdd,
}

/// Preallocated machinery for dual-number Jacobians with `N` directions per pass.
pub struct IdJacobian<const N: usize> {
    pub ws: Workspace<DualSVec64<N>>,
    q: Vec<DualSVec64<N>>,
    qd: Vec<DualSVec64<N>>,
    qdd: Vec<DualSVec64<N>>,
    tau: Vec<DualSVec64<N>>,
    loads: Vec<ExternalLoad<DualSVec64<N>>>,
    markers: Vec<Vector3<DualSVec64<N>>>,
}

type D<const N: usize> = DualSVec64<N>;

fn seed<const N: usize>(x: f64, dir: Option<usize>) -> D<N> {
    match dir {
        Some(k) => D::<N>::from_re(x).derivative(k),
        None => D::<N>::from_re(x),
    }
}

fn eps<const N: usize>(x: &D<N>, k: usize) -> f64 {
    x.eps.0.as_ref().map_or(0.0, |m| m[k])
}

impl<const N: usize> IdJacobian<N> {
    /// Allocate for `model` and at most `max_loads` external loads.
    pub fn new(model: &Model, max_loads: usize) -> Self {
        let n = model.ndof();
        let z = D::<N>::from_re(0.0);
        IdJacobian {
            ws: Workspace::new(model),
            q: vec![z; n],
            qd: vec![z; n],
            qdd: vec![z; n],
            tau: vec![z; n],
            loads: Vec::with_capacity(max_loads),
            markers: vec![Vector3::from_element(z); model.n_markers()],
        }
    }

    /// ID value `tau` and its Jacobians. `wrt` lists the blocks wanted; `out[k]` receives
    /// ∂tau/∂(wrt[k]) (ndof × ndof, must be pre-sized). Loads are treated as constants.
    pub fn id_jacobian(
        &mut self,
        model: &Model,
        q: &[f64],
        qd: &[f64],
        qdd: &[f64],
        loads: &[ExternalLoad<f64>],
        wrt: &[IdWrt],
        tau: &mut [f64],
        out: &mut [&mut DMatrix<f64>],
    ) {
        let n = model.ndof();
        assert!(loads.len() <= self.loads.capacity());
        self.loads.clear();
        for l in loads {
            self.loads.push(ExternalLoad::lift(l));
        }
        let total = n * wrt.len();
        let mut start = 0;
        while start < total {
            for i in 0..n {
                let dir = |blk: IdWrt| -> Option<usize> {
                    let b = wrt.iter().position(|w| *w == blk)?;
                    let global = b * n + i;
                    (global >= start && global < start + N).then(|| global - start)
                };
                self.q[i] = seed(q[i], dir(IdWrt::Q));
                self.qd[i] = seed(qd[i], dir(IdWrt::Qd));
                self.qdd[i] = seed(qdd[i], dir(IdWrt::Qdd));
            }
            inverse_dynamics(
                model,
                &mut self.ws,
                &self.q,
                &self.qd,
                &self.qdd,
                &self.loads,
                &mut self.tau,
            );
            for k in 0..N.min(total - start) {
                let global = start + k;
                let (b, col) = (global / n, global % n);
                for r in 0..n {
                    out[b][(r, col)] = eps(&self.tau[r], k);
                }
            }
            start += N;
        }
        for r in 0..n {
            tau[r] = self.tau[r].re;
        }
    }

    /// Marker Jacobian (3 n_markers × ndof) through duals (cross-check of the analytic one).
    pub fn marker_jacobian_dual(&mut self, model: &Model, q: &[f64], out: &mut DMatrix<f64>) {
        let n = model.ndof();
        let mut start = 0;
        while start < n {
            for i in 0..n {
                let d = (i >= start && i < start + N).then(|| i - start);
                self.q[i] = seed(q[i], d);
            }
            forward_kinematics(model, &mut self.ws, &self.q);
            marker_positions(model, &self.ws, &mut self.markers);
            for k in 0..N.min(n - start) {
                for (m, p) in self.markers.iter().enumerate() {
                    for a in 0..3 {
                        out[(3 * m + a, start + k)] = eps(&p[a], k);
                    }
                }
            }
            start += N;
        }
    }
}
