//! The Hermite–Simpson scheme, **separated** form (as Moco's default): states and controls are
//! also variables at interval midpoints; per interval an interpolation defect
//! `x_m − (x_k + x_{k+1})/2 − h/8 (f_k − f_{k+1}) = 0` and a Simpson defect
//! `x_{k+1} − x_k − h/6 (f_k + 4 f_m + f_{k+1}) = 0`; Simpson quadrature (fourth order in the
//! states); optionally midpoint controls tied to the mean of their neighbours (except controls
//! marked with [`Phase::set_midpoint_free`]).

use std::ops::RangeInclusive;
use std::sync::Arc;

use super::assemble::{Layout, NlpBlocks, SCHEME_KEY};
use super::blocks::Ctx;
use super::engine::BlockFn;
use super::scheme::{CollocationScheme, Defect, Interval};
use crate::problem::functions::{AdScalar, ErasedPoint};
use crate::problem::{Phase, PointInfo};

/// Hermite–Simpson (separated) collocation.
pub(crate) struct HermiteSimpson {
    /// Constrain midpoint controls to the mean of the neighbouring mesh-node controls.
    pub interpolate_controls: bool,
}

impl CollocationScheme for HermiteSimpson {
    fn interior_points(&self, a: f64, b: f64) -> Vec<f64> {
        vec![0.5 * (a + b)]
    }

    fn add_quadrature_weights(&self, dtau: f64, w: &mut [f64]) {
        w[0] += dtau / 6.0;
        w[1] += 4.0 * dtau / 6.0;
        w[2] += dtau / 6.0;
    }

    fn defect(&self, iv: Interval<'_>) -> Defect {
        let f = HsDefect {
            ctx: iv.ctx.clone(),
            f: iv.f.clone(),
            pa: iv.points[0],
            pm: iv.points[1],
            pb: iv.points[2],
            dtau: iv.dtau,
            scales: iv.scales,
            xscale: iv.xscale.to_vec(),
        };
        Defect {
            block: Box::new(f),
            n_rows: 2 * iv.ctx.nx,
        }
    }

    /// Midpoint control interpolation (rows "midpoint controls") when enabled, for the
    /// controls not marked midpoint-free.
    fn add_constraints(
        &self,
        phase: &Phase,
        intervals: &[RangeInclusive<usize>],
        layout: &Layout,
        nlp: &mut NlpBlocks<'_>,
    ) {
        if !self.interpolate_controls {
            return;
        }
        let ctrl: Vec<usize> = (0..layout.nu)
            .filter(|&c| phase.controls[c].interpolate_midpoint)
            .collect();
        if ctrl.is_empty() {
            return;
        }
        let start = nlp.n_rows();
        let zeros = vec![0.0; ctrl.len()];
        for iv in intervals {
            let mut vars = vec![];
            for p in iv.clone() {
                vars.extend(ctrl.iter().map(|&c| layout.var(p, layout.nx + c)));
            }
            nlp.constraint(
                Box::new(MidControl { n: ctrl.len() }),
                vars,
                &zeros,
                &zeros,
                Some(SCHEME_KEY),
            );
        }
        nlp.name_rows("midpoint controls".into(), start);
    }
}

/// Hermite–Simpson (separated) defects over one interval with midpoint `m`:
/// interpolation `x_m − (x_a + x_b)/2 − h/8 (f_a − f_b)` and Simpson
/// `x_b − x_a − h/6 (f_a + 4 f_m + f_b)`, each divided by the state scale.
pub(crate) struct HsDefect {
    pub ctx: Ctx,
    pub f: Arc<dyn ErasedPoint>,
    pub pa: PointInfo,
    pub pm: PointInfo,
    pub pb: PointInfo,
    pub dtau: f64,
    pub scales: Vec<f64>,
    pub xscale: Vec<f64>,
}

impl BlockFn for HsDefect {
    fn n_out(&self) -> usize {
        2 * self.ctx.nx
    }
    fn eval<S: AdScalar>(&self, z: &[S], out: &mut [S], probe: bool) {
        let c = &self.ctx;
        let v = c.unscale(z, &self.scales);
        let h = c.duration(&v) * self.dtau;
        let fa = c.point(self.f.as_ref(), &self.pa, probe, &v, 0, 3);
        let fm = c.point(self.f.as_ref(), &self.pm, probe, &v, 1, 3);
        let fb = c.point(self.f.as_ref(), &self.pb, probe, &v, 2, 3);
        let (xa, xm, xb) = (c.x(&v, 0), c.x(&v, 1), c.x(&v, 2));
        let nx = c.nx;
        for i in 0..nx {
            let inv = 1.0 / self.xscale[i];
            out[i] = (xm[i] - (xa[i] + xb[i]) * 0.5 - h * (fa[i] - fb[i]) * 0.125) * inv;
            out[nx + i] = (xb[i] - xa[i] - h * (fa[i] + fm[i] * 4.0 + fb[i]) * (1.0 / 6.0)) * inv;
        }
    }
}

/// Midpoint control interpolation `(u_m − (u_a + u_b)/2) / s_u` for a subset of the controls;
/// local inputs `[u_a, u_m, u_b]` (each the subset, in order).
pub(crate) struct MidControl {
    pub n: usize,
}

impl BlockFn for MidControl {
    fn n_out(&self) -> usize {
        self.n
    }
    fn eval<S: AdScalar>(&self, z: &[S], out: &mut [S], _probe: bool) {
        // All three share the control's scale, so the scaled row is the same in z.
        let n = self.n;
        for i in 0..n {
            out[i] = z[n + i] - (z[i] + z[2 * n + i]) * 0.5;
        }
    }
}
