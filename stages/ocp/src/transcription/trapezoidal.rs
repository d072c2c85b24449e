//! The trapezoidal scheme: collocation at the mesh nodes only, defects
//! `x_{k+1} − x_k − h_k/2 (f_k + f_{k+1}) = 0`, trapezoidal quadrature (second order).

use std::sync::Arc;

use super::blocks::Ctx;
use super::engine::BlockFn;
use super::scheme::{CollocationScheme, Defect, Interval};
use crate::problem::functions::{AdScalar, ErasedPoint};
use crate::problem::PointInfo;

/// Trapezoidal collocation.
pub(crate) struct Trapezoidal;

impl CollocationScheme for Trapezoidal {
    fn interior_points(&self, _a: f64, _b: f64) -> Vec<f64> {
        vec![]
    }

    fn add_quadrature_weights(&self, dtau: f64, w: &mut [f64]) {
        w[0] += 0.5 * dtau;
        w[1] += 0.5 * dtau;
    }

    fn defect(&self, iv: Interval<'_>) -> Defect {
        let f = TrapDefect {
            ctx: iv.ctx.clone(),
            f: iv.f.clone(),
            pa: iv.points[0],
            pb: iv.points[1],
            dtau: iv.dtau,
            scales: iv.scales,
            xscale: iv.xscale.to_vec(),
        };
        Defect {
            block: Box::new(f),
            n_rows: iv.ctx.nx,
        }
    }
}

/// Trapezoidal defect over one interval: `(x_b − x_a − h/2 (f_a + f_b)) / s_x`.
pub(crate) struct TrapDefect {
    pub ctx: Ctx,
    pub f: Arc<dyn ErasedPoint>,
    pub pa: PointInfo,
    pub pb: PointInfo,
    pub dtau: f64,
    pub scales: Vec<f64>,
    pub xscale: Vec<f64>,
}

impl BlockFn for TrapDefect {
    fn n_out(&self) -> usize {
        self.ctx.nx
    }
    fn eval<S: AdScalar>(&self, z: &[S], out: &mut [S], probe: bool) {
        let c = &self.ctx;
        let v = c.unscale(z, &self.scales);
        let h = c.duration(&v) * self.dtau;
        let fa = c.point(self.f.as_ref(), &self.pa, probe, &v, 0, 2);
        let fb = c.point(self.f.as_ref(), &self.pb, probe, &v, 1, 2);
        let (xa, xb) = (c.x(&v, 0), c.x(&v, 1));
        for i in 0..c.nx {
            out[i] = (xb[i] - xa[i] - h * (fa[i] + fb[i]) * 0.5) * (1.0 / self.xscale[i]);
        }
    }
}
