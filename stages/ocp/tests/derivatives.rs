//! Exact derivatives (gradient, Jacobian, Hessian of the Lagrangian, and their sparsity
//! structures) against central finite differences, for EVERY goal and constraint type, on both
//! transcriptions, with fixed and free final time. One generic test iterates over all cases.

use gaitlab_ocp::constraints::{At, BoundaryValue, LinearPath, Periodicity, Residual, ResidualConstraint};
use gaitlab_ocp::goals::{Effort, FinalTime, ParameterGoal, ParameterTerm, SumOfSquares, Tracking};
use gaitlab_ocp::*;

/// Nonlinear dynamics using every kind of input: θ' = ω, ω' = u cos θ − p0 ω² + f θ.
struct Dyn;
impl PointFunction for Dyn {
    fn n_out(&self) -> usize {
        2
    }
    fn eval<D: Scalar>(&self, _: &PointInfo, x: &[D], u: &[D], p: &[D], out: &mut [D]) {
        out[0] = x[1];
        out[1] = u[0] * x[0].cos() - p[0] * x[1] * x[1] + u[1] * x[0];
    }
}

/// A custom nonlinear integrand exp(θ/3) u² + ω f p1.
struct Custom;
impl PointFunction for Custom {
    fn n_out(&self) -> usize {
        1
    }
    fn eval<D: Scalar>(&self, _: &PointInfo, x: &[D], u: &[D], p: &[D], out: &mut [D]) {
        out[0] = (x[0] * (1.0 / 3.0)).exp() * u[0] * u[0] + x[1] * u[1] * p[1];
    }
}

/// Two nonlinear outputs for SumOfSquares and custom path constraints.
struct Vec2;
impl PointFunction for Vec2 {
    fn n_out(&self) -> usize {
        2
    }
    fn eval<D: Scalar>(&self, pt: &PointInfo, x: &[D], u: &[D], p: &[D], out: &mut [D]) {
        out[0] = x[0].sin() * u[0] + p[0] * pt.tau;
        out[1] = x[1] * x[0] * u[1] - (u[0] * u[1]).tanh();
    }
}

/// Custom endpoint function: θ(tf)² θ(0) + ω(tf) tf, and sin(p0 f(0)).
struct End2;
impl EndpointFunction for End2 {
    fn n_out(&self) -> usize {
        2
    }
    fn eval<D: Scalar>(&self, e: &Endpoints<'_, D>, out: &mut [D]) {
        out[0] = e.xf[0] * e.xf[0] * e.x0[0] + e.xf[1] * e.tf;
        out[1] = (e.p[0] * e.u0[1]).sin();
    }
}
struct End1;
impl EndpointFunction for End1 {
    fn n_out(&self) -> usize {
        1
    }
    fn eval<D: Scalar>(&self, e: &Endpoints<'_, D>, out: &mut [D]) {
        out[0] = (e.xf[0] - e.x0[1]).powi(2) * e.tf + e.p[1] * e.uf[0];
    }
}

fn base(free_tf: bool) -> Phase {
    let mut ph = if free_tf {
        Phase::free_final_time(0.0, Bounds::new(0.5, 3.0).unwrap(), 1.5).unwrap()
    } else {
        Phase::fixed_time(0.0, 1.5).unwrap()
    };
    ph.add_state("theta", Bounds::new(-4.0, 4.0).unwrap()).unwrap();
    ph.add_state("omega", Bounds::new(-20.0, 20.0).unwrap()).unwrap();
    ph.add_control("u", Bounds::new(-10.0, 10.0).unwrap()).unwrap();
    ph.add_control("f", Bounds::new(-3.0, 3.0).unwrap()).unwrap();
    ph.add_parameter("p0", Bounds::new(0.1, 2.0).unwrap(), 0.5).unwrap();
    ph.add_parameter("p1", Bounds::new(0.5, 4.0).unwrap(), 1.0).unwrap();
    ph.set_dynamics(Dyn);
    ph
}

/// Residual with nonlinear dependence on q, q̇, q̈ and the extra variables.
struct Res;
impl Residual for Res {
    fn n_out(&self) -> usize {
        2
    }
    fn eval<D: Scalar>(&self, _: &PointInfo, q: &[D], qd: &[D], qdd: &[D], extra: &[D], out: &mut [D]) {
        out[0] = qdd[0] + q[0].sin() * qd[1] * qd[1] - extra[0];
        out[1] = qdd[1] * q[1].cos() + q[0] * qd[0] - extra[1] * extra[2];
    }
}

fn implicit(case: ImplicitCase, free_tf: bool) -> Phase {
    let mut ph = if free_tf {
        Phase::free_final_time(0.0, Bounds::new(0.5, 3.0).unwrap(), 1.0).unwrap()
    } else {
        Phase::fixed_time(0.0, 1.0).unwrap()
    };
    let layout = KinematicLayout::add_to(&mut ph, &["a", "b"], case, &ChainBounds::free(2)).unwrap();
    let t0 = ph.add_control("tau0", Bounds::new(-5.0, 5.0).unwrap()).unwrap();
    let t1 = ph.add_control("tau1", Bounds::new(-5.0, 5.0).unwrap()).unwrap();
    let p = ph.add_parameter("gain", Bounds::new(0.5, 2.0).unwrap(), 1.0).unwrap();
    ph.set_dynamics(layout.dynamics());
    let rc = ResidualConstraint::new(layout, vec![Var::Control(t0), Var::Control(t1), Var::Param(p)], Res);
    ph.add_path_constraint(PathConstraint::symmetric("id", rc, vec![0.1, 0.1]).with_scales(vec![2.0, 0.5]))
        .unwrap();
    ph.add_goal(Goal::integral("effort", Effort::controls(&[t0, t1])))
        .unwrap();
    ph
}

type Case = (&'static str, fn(bool) -> Phase);

fn cases() -> Vec<Case> {
    vec![
        ("goal:tracking", |f| {
            let mut ph = base(f);
            let r = Trajectory::from_fn(vec![0.0, 0.4, 0.9, 1.5], 2, |t, c| (t + c as f64).sin()).unwrap();
            let m = Trajectory::new(
                vec![0.0, 0.7, 0.71, 1.5],
                vec![vec![1.0, 1.0, 0.0, 0.0], vec![0.5, 2.0, 2.0, 1.0]],
            )
            .unwrap();
            let g = Tracking::new(vec![Var::State(0), Var::Control(0)], r)
                .unwrap()
                .with_weights(vec![2.0, 0.5])
                .unwrap();
            ph.add_goal(
                Goal::integral("track", g.with_time_weights(m).unwrap())
                    .weight(3.0)
                    .scale(0.5),
            )
            .unwrap();
            ph
        }),
        ("goal:effort", |f| {
            let mut ph = base(f);
            let g = Effort::vars(vec![Var::Control(0), Var::Control(1), Var::State(1)])
                .with_weights(vec![1.0, 0.3, 2.0])
                .unwrap();
            ph.add_goal(Goal::integral("effort", g).weight(0.7)).unwrap();
            ph
        }),
        ("goal:sum_of_squares", |f| {
            let mut ph = base(f);
            ph.add_goal(Goal::integral(
                "sos",
                SumOfSquares::new(Vec2).with_weights(vec![1.0, 0.2]).unwrap(),
            ))
            .unwrap();
            ph
        }),
        ("goal:custom_integrand", |f| {
            let mut ph = base(f);
            ph.add_goal(Goal::integral("custom", Custom).scale(4.0)).unwrap();
            ph
        }),
        ("goal:final_time", |f| {
            let mut ph = base(f);
            ph.add_goal(Goal::endpoint("tf", FinalTime)).unwrap();
            ph
        }),
        ("goal:parameter", |f| {
            let mut ph = base(f);
            ph.add_goal(Goal::endpoint("lin", ParameterGoal::new(0, ParameterTerm::Linear)))
                .unwrap();
            ph.add_goal(Goal::endpoint("sq", ParameterGoal::new(1, ParameterTerm::Square)).weight(0.3))
                .unwrap();
            ph.add_goal(Goal::endpoint("rec", ParameterGoal::new(1, ParameterTerm::Reciprocal)).weight(0.01))
                .unwrap();
            ph
        }),
        ("goal:custom_endpoint", |f| {
            let mut ph = base(f);
            ph.add_goal(Goal::endpoint("end", End1).weight(2.0)).unwrap();
            ph
        }),
        ("constraint:linear", |f| {
            let mut ph = base(f);
            let c = LinearPath::new()
                .row(vec![(Var::State(0), 1.0), (Var::Control(1), -2.0)], 0.5)
                .unwrap()
                .row(vec![(Var::Param(0), 3.0), (Var::State(1), 1.0)], 0.0)
                .unwrap();
            ph.add_path_constraint(
                PathConstraint::new("lin", c, vec![-1.0, -2.0], vec![1.0, 2.0]).at(ConstraintPoints::MeshNodes),
            )
            .unwrap();
            ph
        }),
        ("constraint:custom_path", |f| {
            let mut ph = base(f);
            ph.add_path_constraint(PathConstraint::symmetric("v2", Vec2, vec![1.0, 3.0]).with_scales(vec![0.5, 3.0]))
                .unwrap();
            ph
        }),
        ("constraint:residual_case1", |f| {
            implicit(ImplicitCase::AccelerationControls, f)
        }),
        ("constraint:residual_case2", |f| implicit(ImplicitCase::JerkControls, f)),
        ("constraint:periodicity", |f| {
            let mut ph = base(f);
            let c = Periodicity::new(vec![Var::State(0), Var::State(1), Var::Control(1)]).unwrap();
            ph.add_endpoint_constraint(EndpointConstraint::equality("per", c))
                .unwrap();
            ph
        }),
        ("constraint:boundary", |f| {
            let mut ph = base(f);
            let c = BoundaryValue::new()
                .row(
                    vec![(At::End, Var::State(0), 1.0), (At::Start, Var::State(1), -0.5)],
                    0.0,
                )
                .unwrap()
                .row(
                    vec![(At::FinalTime, Var::State(0), 1.0), (At::End, Var::Param(1), -1.0)],
                    0.0,
                )
                .unwrap();
            ph.add_endpoint_constraint(EndpointConstraint::new("bv", c, vec![-1.0, 0.0], vec![1.0, 0.0]))
                .unwrap();
            ph
        }),
        ("constraint:custom_endpoint", |f| {
            let mut ph = base(f);
            ph.add_endpoint_constraint(
                EndpointConstraint::symmetric("e2", End2, vec![0.3, 0.2]).with_scales(vec![2.0, 1.0]),
            )
            .unwrap();
            ph
        }),
        ("stance_mask", |f| {
            let mut ph = base(f);
            let mask: Vec<f64> = (0..=6).map(|k| if k < 3 { 1.0 } else { 0.0 }).collect();
            ph.add_stance_mask(StanceMask::per_node(vec![1], &mask).unwrap())
                .unwrap();
            ph.add_goal(Goal::integral("effort", Effort::controls(&[0, 1])))
                .unwrap();
            ph
        }),
    ]
}

struct Lcg(u64);
impl Lcg {
    fn next(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
}

#[test]
fn every_goal_and_constraint_matches_finite_differences() {
    let methods = [
        Transcription::Trapezoidal,
        Transcription::hermite_simpson(),
        Transcription::HermiteSimpson {
            interpolate_controls: false,
        },
    ];
    let mut rng = Lcg(42);
    let mut n_checked = 0;
    for (name, build) in cases() {
        for free in [false, true] {
            for method in methods {
                let ph = build(free);
                let ocp = transcribe(&ph, &Mesh::uniform(6).unwrap(), method).unwrap();
                let n = ocp.n_vars();
                let m = ocp.n_cons();
                let x: Vec<f64> = ocp.initial_z().iter().map(|z| z + 0.6 * (rng.next() - 0.5)).collect();
                let lambda: Vec<f64> = (0..m).map(|_| 2.0 * rng.next() - 1.0).collect();
                let rep = check_derivatives(&ocp, &x, 0.7, &lambda, 1e-5);
                println!(
                    "{name:28} free_tf={free:5} {method:?}: n={n} m={m} nnz J={} H={}  errors grad {:.1e} jac {:.1e} hess {:.1e} (max |H| {:.2})",
                    ocp.jacobian_nnz(),
                    ocp.hessian_nnz(),
                    rep.gradient,
                    rep.jacobian,
                    rep.hessian,
                    rep.hessian_max
                );
                assert!(rep.max_error() < 1e-6, "{name} free={free} {method:?}: {rep:?}");
                assert!(rep.hessian_max > 0.0 && rep.jacobian_max > 0.0, "{name}: vacuous check");
                n_checked += 1;
            }
        }
    }
    assert_eq!(n_checked, cases().len() * 6);
}
