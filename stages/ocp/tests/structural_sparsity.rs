//! Structural sparsity: a dependence that vanishes at every sparsity-probing evaluation must
//! still be in the Jacobian pattern, and a second derivative that vanishes there in the
//! Hessian pattern (issue #14 item 5).
//!
//! The dynamics contain a term `k · θ · ω` whose factor `k` is exactly zero whenever the point
//! is evaluated with `PointInfo::probe` set, i.e. at every point a sample-based detector looks
//! at, and 1 at the real collocation points. A detector that keeps only entries that are
//! nonzero at its sample points drops ∂ω'/∂θ and ∂ω'/∂ω from the pattern (and the (θ, ω)
//! Hessian entry); the derivatives at a normal point are then wrong. A structural (dependency
//! tracing) detector sees that the output's computation touched θ and ω through `k · θ · ω`
//! even though `k` is zero there.

use gaitlab_ocp::goals::Effort;
use gaitlab_ocp::nlp::check::DerivativeReport;
use gaitlab_ocp::*;

/// θ' = ω, ω' = u + k θ ω, with k = 0 while probing (and, with `zero_at_first`, also at the
/// first collocation point), else 1.
struct Hidden {
    zero_at_first: bool,
}
impl PointFunction for Hidden {
    fn n_out(&self) -> usize {
        2
    }
    fn eval<D: Scalar>(&self, pt: &PointInfo, x: &[D], u: &[D], _p: &[D], out: &mut [D]) {
        let k = if pt.probe || (self.zero_at_first && pt.index == 0) {
            0.0
        } else {
            1.0
        };
        out[0] = x[1];
        out[1] = u[0] + x[0] * x[1] * k;
    }
}

/// Integrand u² + k θ² (k as above, without the first-point variant): the gradient entry for θ
/// is hidden from the probes too.
struct HiddenCost;
impl PointFunction for HiddenCost {
    fn n_out(&self) -> usize {
        1
    }
    fn eval<D: Scalar>(&self, pt: &PointInfo, x: &[D], u: &[D], _p: &[D], out: &mut [D]) {
        let k = if pt.probe { 0.0 } else { 1.0 };
        out[0] = u[0] * u[0] + x[0] * x[0] * k;
    }
}

fn phase(zero_at_first: bool) -> Phase {
    let mut ph = Phase::fixed_time(0.0, 1.0).unwrap();
    ph.add_state("theta", Bounds::new(-4.0, 4.0).unwrap()).unwrap();
    ph.add_state("omega", Bounds::new(-20.0, 20.0).unwrap()).unwrap();
    ph.add_control("u", Bounds::new(-10.0, 10.0).unwrap()).unwrap();
    ph.set_dynamics(Hidden { zero_at_first });
    ph.add_goal(Goal::integral("effort", Effort::controls(&[0]))).unwrap();
    ph.add_goal(Goal::integral("hidden", HiddenCost)).unwrap();
    ph
}

fn methods() -> [Transcription; 3] {
    [
        Transcription::Trapezoidal,
        Transcription::hermite_simpson(),
        Transcription::HermiteSimpson {
            interpolate_controls: false,
        },
    ]
}

/// A normal point away from the guess (probe flag off, as in a solve) and multipliers.
fn check_point(ocp: &TranscribedOcp) -> (Vec<f64>, Vec<f64>) {
    let x: Vec<f64> = ocp
        .initial_z()
        .iter()
        .enumerate()
        .map(|(i, z)| z + 0.3 + 0.05 * ((i * 7) % 11) as f64)
        .collect();
    let lambda: Vec<f64> = (0..ocp.n_cons()).map(|r| 0.5 + 0.1 * ((r * 3) % 5) as f64).collect();
    (x, lambda)
}

fn report(zero_at_first: bool, method: Transcription) -> DerivativeReport {
    let ocp = transcribe(&phase(zero_at_first), &Mesh::uniform(5).unwrap(), method).unwrap();
    let (x, lambda) = check_point(&ocp);
    let rep = check_derivatives(&ocp, &x, 0.7, &lambda, 1e-5);
    println!(
        "zero_at_first={zero_at_first:5} {method:?}: nnz J={} H={}  errors grad {:.1e} jac {:.1e} hess {:.1e}",
        ocp.jacobian_nnz(),
        ocp.hessian_nnz(),
        rep.gradient,
        rep.jacobian,
        rep.hessian
    );
    rep
}

/// Dependence hidden from every probe: gradient, Jacobian and Hessian must all be right.
#[test]
fn entries_zero_at_every_probe_are_in_the_pattern() {
    for method in methods() {
        let rep = report(false, method);
        assert!(rep.gradient < 1e-6, "{method:?}: gradient {rep:?}");
        assert!(rep.jacobian < 1e-6, "{method:?}: Jacobian {rep:?}");
        assert!(rep.hessian < 1e-6, "{method:?}: Hessian {rep:?}");
    }
}

/// Dependence hidden from the probes and from the first block's own point as well: the
/// Jacobian and gradient patterns are structural and still complete (the Hessian's, traced, is
/// too: see [`hessian_pattern_is_structural`]).
#[test]
fn jacobian_pattern_is_structural() {
    for method in methods() {
        let rep = report(true, method);
        assert!(rep.gradient < 1e-6, "{method:?}: gradient {rep:?}");
        assert!(rep.jacobian < 1e-6, "{method:?}: Jacobian {rep:?}");
    }
}

/// θ' = ω, ω' = u + θ + ω (+ k θ ω with `curvature`), k as in [`Hidden`] with `zero_at_first`:
/// every first derivative is visible at every probe (the linear terms), only the curvature
/// ∂²ω'/∂θ∂ω = k is zero at all of them.
struct HiddenCurvature {
    curvature: bool,
}
impl HiddenCurvature {
    /// `k θ ω` with k = 0 while probing and at the first collocation point, else 1 (0 without
    /// `curvature`: the term is not computed at all).
    fn term<D: Scalar>(&self, pt: &PointInfo, x: &[D]) -> D {
        let k = if pt.probe || pt.index == 0 { 0.0 } else { 1.0 };
        match self.curvature {
            true => x[0] * x[1] * k,
            false => D::from(0.0),
        }
    }
}
impl PointFunction for HiddenCurvature {
    fn n_out(&self) -> usize {
        2
    }
    fn eval<D: Scalar>(&self, pt: &PointInfo, x: &[D], u: &[D], _p: &[D], out: &mut [D]) {
        out[0] = x[1];
        out[1] = u[0] + x[0] + x[1] + self.term(pt, x);
    }
}

/// Integrand u² + 0.1 (θ + ω) (+ k θ ω with `curvature`).
struct HiddenCurvatureCost {
    curvature: bool,
}
impl PointFunction for HiddenCurvatureCost {
    fn n_out(&self) -> usize {
        1
    }
    fn eval<D: Scalar>(&self, pt: &PointInfo, x: &[D], u: &[D], _p: &[D], out: &mut [D]) {
        let t = HiddenCurvature {
            curvature: self.curvature,
        }
        .term(pt, x);
        out[0] = u[0] * u[0] + (x[0] + x[1]) * 0.1 + t;
    }
}

fn curvature_ocp(curvature: bool, method: Transcription) -> TranscribedOcp {
    let mut ph = Phase::fixed_time(0.0, 1.0).unwrap();
    ph.add_state("theta", Bounds::new(-4.0, 4.0).unwrap()).unwrap();
    ph.add_state("omega", Bounds::new(-20.0, 20.0).unwrap()).unwrap();
    ph.add_control("u", Bounds::new(-10.0, 10.0).unwrap()).unwrap();
    ph.set_dynamics(HiddenCurvature { curvature });
    ph.add_goal(Goal::integral("cost", HiddenCurvatureCost { curvature }))
        .unwrap();
    transcribe(&ph, &Mesh::uniform(5).unwrap(), method).unwrap()
}

/// A second derivative that is zero at every point a sample-based detector evaluates (the five
/// probes and the first block's own point) but not at the other collocation points must be in
/// the Hessian pattern, with the right value: the Hessian matches finite differences of the
/// exact Lagrangian gradient (an FD entry outside the pattern counts as an error), and the
/// entries the `k θ ω` term adds to the pattern are nonzero at the check point.
#[test]
fn hessian_pattern_is_structural() {
    for method in methods() {
        let ocp = curvature_ocp(true, method);
        let (x, lambda) = check_point(&ocp);
        let rep = check_derivatives(&ocp, &x, 0.7, &lambda, 1e-5);
        println!("{method:?}: nnz H={} {rep:?}", ocp.hessian_nnz());
        assert!(rep.gradient < 1e-6, "{method:?}: gradient {rep:?}");
        assert!(rep.jacobian < 1e-6, "{method:?}: Jacobian {rep:?}");
        assert!(rep.hessian < 1e-6, "{method:?}: Hessian {rep:?}");
        // The entries the curvature term adds are there and nonzero at x.
        let plain = curvature_ocp(false, method);
        let (pr, pc) = plain.hessian_structure();
        let known: std::collections::HashSet<(usize, usize)> = pr.into_iter().zip(pc).collect();
        let (hr, hc) = ocp.hessian_structure();
        let mut hv = vec![0.0; hr.len()];
        assert!(ocp.hessian_values(&x, 0.7, &lambda, &mut hv));
        let added: Vec<f64> = (0..hr.len())
            .filter(|&k| !known.contains(&(hr[k], hc[k])))
            .map(|k| hv[k])
            .collect();
        assert!(!added.is_empty(), "{method:?}: no Hessian entries for k θ ω");
        let big = added.iter().filter(|v| v.abs() > 0.1).count();
        assert!(big > 0, "{method:?}: k θ ω entries {added:?}");
    }
}
