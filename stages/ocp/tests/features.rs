//! Functional tests: free final time, stance masks, implicit dynamics (case 1 and 2) against
//! explicit dynamics, path/endpoint constraints active in solutions, guesses, and error handling.

mod common;
use gaitlab_ocp::constraints::{Periodicity, Residual, ResidualConstraint};
use gaitlab_ocp::goals::{Effort, FinalTime, Tracking};
use gaitlab_ocp::*;

fn opts() -> NlpOptions {
    NlpOptions::default()
}

#[test]
fn minimum_time_double_integrator() {
    // |u| ≤ 1, x: 0 → 1 at rest: bang-bang, T* = 2.
    let mut ph = Phase::free_final_time(0.0, Bounds::new(0.5, 5.0).unwrap(), 3.0).unwrap();
    let x = ph.add_state("x", Bounds::new(-5.0, 5.0).unwrap()).unwrap();
    let v = ph.add_state("v", Bounds::new(-5.0, 5.0).unwrap()).unwrap();
    ph.add_control("u", Bounds::symmetric(1.0).unwrap()).unwrap();
    for (s, a, b) in [(x, 0.0, 1.0), (v, 0.0, 0.0)] {
        ph.set_initial_bounds(Var::State(s), Bounds::fixed(a)).unwrap();
        ph.set_final_bounds(Var::State(s), Bounds::fixed(b)).unwrap();
    }
    ph.set_dynamics(common::DoubleIntegrator);
    ph.add_goal(Goal::endpoint("time", FinalTime)).unwrap();
    // tiny regularisation keeps the singular arc well posed
    ph.add_goal(Goal::integral("reg", Effort::controls(&[0])).weight(1e-6))
        .unwrap();
    for method in [Transcription::Trapezoidal, Transcription::hermite_simpson()] {
        let s = solve(
            &ph,
            &Mesh::uniform(40).unwrap(),
            method,
            &RipoptSolver::default(),
            &opts(),
        )
        .unwrap();
        println!("{method:?}: tf = {:.6}, iters {}", s.final_time, s.iterations);
        assert!(s.status.is_success(), "{:?}", s.status);
        assert!((s.final_time - 2.0).abs() < 1e-2, "tf = {}", s.final_time);
        assert!((s.time.last().unwrap() - s.final_time).abs() < 1e-12);
    }
}

#[test]
fn stance_mask_fixes_controls_to_zero() {
    let mut ph = common::double_integrator();
    let f = ph.add_control("grf", Bounds::new(-100.0, 100.0).unwrap()).unwrap();
    let n = 10;
    let mask: Vec<f64> = (0..=n).map(|k| if (3..=6).contains(&k) { 0.0 } else { 1.0 }).collect();
    ph.add_stance_mask(StanceMask::per_node(vec![f], &mask).unwrap())
        .unwrap();
    // track grf to 5 everywhere: only possible in stance
    let r = Trajectory::new(vec![0.0, 1.0], vec![vec![5.0, 5.0]]).unwrap();
    ph.add_goal(Goal::integral("grf", Tracking::new(vec![Var::Control(f)], r).unwrap()))
        .unwrap();
    let s = solve(
        &ph,
        &Mesh::uniform(n).unwrap(),
        Transcription::hermite_simpson(),
        &RipoptSolver::default(),
        &opts(),
    )
    .unwrap();
    assert!(s.status.is_success());
    let node_vals = s.at_nodes(Var::Control(f));
    for (k, v) in node_vals.iter().enumerate() {
        if mask[k] == 0.0 {
            assert_eq!(*v, 0.0, "node {k}");
        } else {
            assert!(*v > 1.0, "node {k}: {v}");
        }
    }
    // wrong length is an error, not a panic
    let mut ph2 = common::double_integrator();
    let f2 = ph2.add_control("grf", Bounds::free()).unwrap();
    ph2.add_stance_mask(StanceMask::per_node(vec![f2], &[1.0, 0.0]).unwrap())
        .unwrap();
    assert!(matches!(
        transcribe(&ph2, &Mesh::uniform(5).unwrap(), Transcription::Trapezoidal),
        Err(OcpError::SizeMismatch { .. })
    ));
}

/// Pendulum equation of motion as an inverse-dynamics residual: q̈ + g sin q − τ.
struct PendulumId;
impl Residual for PendulumId {
    fn n_out(&self) -> usize {
        1
    }
    fn eval<D: Scalar>(&self, _: &PointInfo, q: &[D], _qd: &[D], qdd: &[D], extra: &[D], out: &mut [D]) {
        out[0] = qdd[0] + q[0].sin() * common::G - extra[0];
    }
}

#[test]
fn implicit_dynamics_case1_matches_explicit() {
    let n = 30;
    let explicit = solve(
        &common::pendulum(),
        &Mesh::uniform(n).unwrap(),
        Transcription::hermite_simpson(),
        &RipoptSolver::default(),
        &opts(),
    )
    .unwrap();
    assert!(explicit.status.is_success());
    // Implicit: states [q, q̇], controls [q̈, τ], residual q̈ + g sin q − τ = 0, min ∫τ².
    let mut ph = Phase::fixed_time(0.0, common::PEND_T).unwrap();
    ph.set_scaling_mode(ScalingMode::None);
    let l = KinematicLayout::add_to(
        &mut ph,
        &["theta"],
        ImplicitCase::AccelerationControls,
        &ChainBounds::free(1),
    )
    .unwrap();
    let tau = ph
        .add_control("tau", Bounds::symmetric(common::PEND_UMAX).unwrap())
        .unwrap();
    ph.set_initial_bounds(Var::State(l.q[0]), Bounds::fixed(0.0)).unwrap();
    ph.set_final_bounds(Var::State(l.q[0]), Bounds::fixed(std::f64::consts::PI))
        .unwrap();
    ph.set_initial_bounds(Var::State(l.qd[0]), Bounds::fixed(0.0)).unwrap();
    ph.set_final_bounds(Var::State(l.qd[0]), Bounds::fixed(0.0)).unwrap();
    ph.set_dynamics(l.dynamics());
    let rc = ResidualConstraint::new(l.clone(), vec![Var::Control(tau)], PendulumId);
    ph.add_path_constraint(PathConstraint::equality("id", rc)).unwrap();
    ph.add_goal(Goal::integral("effort", Effort::controls(&[tau]))).unwrap();
    ph.set_guess(explicit_guess(&explicit, &l, tau)).unwrap();
    let s = solve(
        &ph,
        &Mesh::uniform(n).unwrap(),
        Transcription::hermite_simpson(),
        &RipoptSolver::default(),
        &opts(),
    )
    .unwrap();
    println!(
        "explicit J = {:.10}, implicit J = {:.10}",
        explicit.objective, s.objective
    );
    assert!(s.status.is_success(), "{:?}", s.status);
    // Same discrete optimum: q̈ is free at midpoints and the residual holds at every point.
    assert!((s.objective - explicit.objective).abs() / explicit.objective < 1e-6);
}

fn explicit_guess(e: &OcpSolution, l: &KinematicLayout, tau: usize) -> Guess {
    Guess::new()
        .with_series(Var::State(l.q[0]), e.time.clone(), e.states[0].clone())
        .unwrap()
        .with_series(Var::State(l.qd[0]), e.time.clone(), e.states[1].clone())
        .unwrap()
        .with_series(Var::Control(tau), e.time.clone(), e.controls[0].clone())
        .unwrap()
}

#[test]
fn implicit_dynamics_case2_periodic_tracking() {
    // Case 2 (jerk controls) periodic tracking of a sine with the residual hook.
    let mut ph = Phase::fixed_time(0.0, 1.0).unwrap();
    let l = KinematicLayout::add_to(&mut ph, &["q"], ImplicitCase::JerkControls, &ChainBounds::free(1)).unwrap();
    let tau = ph.add_control("tau", Bounds::symmetric(100.0).unwrap()).unwrap();
    ph.set_dynamics(l.dynamics());
    let rc = ResidualConstraint::new(l.clone(), vec![Var::Control(tau)], PendulumId);
    ph.add_path_constraint(PathConstraint::symmetric("id", rc, vec![1e-3]))
        .unwrap();
    let times: Vec<f64> = (0..=50).map(|k| k as f64 / 50.0).collect();
    let r = Trajectory::from_fn(times, 1, |t, _| (2.0 * std::f64::consts::PI * t).sin()).unwrap();
    ph.add_goal(Goal::integral("track", Tracking::new(vec![Var::State(l.q[0])], r).unwrap()).weight(100.0))
        .unwrap();
    ph.add_goal(Goal::integral("jerk", Effort::controls(&[l.jerk[0]])).weight(1e-6))
        .unwrap();
    let per = Periodicity::new(vec![
        Var::State(l.q[0]),
        Var::State(l.qd[0]),
        Var::State(l.qdd[0].index()),
    ])
    .unwrap();
    ph.add_endpoint_constraint(EndpointConstraint::equality("periodic", per))
        .unwrap();
    let s = solve(
        &ph,
        &Mesh::uniform(40).unwrap(),
        Transcription::Trapezoidal,
        &RipoptSolver::default(),
        &opts(),
    )
    .unwrap();
    assert!(s.status.is_success(), "{:?}", s.status);
    let q = &s.states[l.q[0]];
    let err = s
        .time
        .iter()
        .zip(q)
        .map(|(t, v)| (v - (2.0 * std::f64::consts::PI * t).sin()).abs())
        .fold(0.0, f64::max);
    println!("case 2 tracking: max |q − sin| = {err:.2e}, iters {}", s.iterations);
    assert!(err < 1e-2);
    assert!((q[0] - q[q.len() - 1]).abs() < 1e-8);
}

trait VarIndex {
    fn index(&self) -> usize;
}
impl VarIndex for Var {
    fn index(&self) -> usize {
        match *self {
            Var::State(i) | Var::Control(i) | Var::Param(i) => i,
        }
    }
}

#[test]
fn solution_round_trips_as_guess() {
    let ph = common::pendulum();
    let s1 = solve(
        &ph,
        &Mesh::uniform(20).unwrap(),
        Transcription::Trapezoidal,
        &RipoptSolver::default(),
        &opts(),
    )
    .unwrap();
    let mut ph2 = common::pendulum();
    ph2.set_guess(s1.to_guess().unwrap()).unwrap();
    let s2 = solve(
        &ph2,
        &Mesh::uniform(20).unwrap(),
        Transcription::Trapezoidal,
        &RipoptSolver::default(),
        &opts(),
    )
    .unwrap();
    assert!(s2.status.is_success());
    assert!(
        s2.iterations < s1.iterations,
        "warm {} vs cold {}",
        s2.iterations,
        s1.iterations
    );
    assert!((s2.objective - s1.objective).abs() < 1e-8);
    assert!(s2.multipliers_of("defects").is_some());
}

#[test]
fn bad_input_gives_errors_not_panics() {
    assert!(Bounds::new(1.0, 0.0).is_err());
    assert!(Bounds::new(f64::NAN, 0.0).is_err());
    assert!(Phase::fixed_time(1.0, 1.0).is_err());
    assert!(Phase::free_final_time(0.0, Bounds::new(-1.0, 2.0).unwrap(), 1.0).is_err());
    assert!(Mesh::uniform(0).is_err());
    assert!(Mesh::from_nodes(vec![0.0, 0.5, 0.4, 1.0]).is_err());
    assert!(Trajectory::new(vec![0.0, 1.0], vec![vec![1.0]]).is_err());
    assert!(Trajectory::new(vec![1.0, 0.0], vec![vec![1.0, 2.0]]).is_err());
    let mut ph = common::double_integrator();
    // unknown indices
    assert!(ph.add_goal(Goal::integral("e", Effort::controls(&[3]))).is_err());
    assert!(ph.set_initial_bounds(Var::State(9), Bounds::fixed(0.0)).is_err());
    assert!(ph.set_scale(Var::Control(0), -1.0).is_err());
    // mismatched constraint bounds
    let per = Periodicity::states(&[0]);
    assert!(ph
        .add_endpoint_constraint(EndpointConstraint::new("p", per, vec![0.0, 0.0], vec![0.0]))
        .is_err());
    // empty intersection of path and initial bounds
    ph.set_initial_bounds(Var::State(0), Bounds::fixed(20.0)).unwrap();
    assert!(transcribe(&ph, &Mesh::uniform(4).unwrap(), Transcription::Trapezoidal).is_err());
    // dynamics of the wrong size
    let mut ph = common::double_integrator();
    ph.add_state("extra", Bounds::free()).unwrap();
    assert!(matches!(
        transcribe(&ph, &Mesh::uniform(4).unwrap(), Transcription::Trapezoidal),
        Err(OcpError::SizeMismatch { .. })
    ));
    // no dynamics
    let mut ph = Phase::fixed_time(0.0, 1.0).unwrap();
    ph.add_state("x", Bounds::free()).unwrap();
    assert!(transcribe(&ph, &Mesh::uniform(4).unwrap(), Transcription::Trapezoidal).is_err());
}
