//! Shared test problems.
#![allow(dead_code)]

use gaitlab_ocp::*;

/// x' = v, v' = u.
pub struct DoubleIntegrator;
impl PointFunction for DoubleIntegrator {
    fn n_out(&self) -> usize {
        2
    }
    fn eval<D: Scalar>(&self, _: &PointInfo, x: &[D], u: &[D], _: &[D], out: &mut [D]) {
        out[0] = x[1];
        out[1] = u[0];
    }
}

/// Rest-to-rest double integrator, x: 0 → 1 in T = 1, min ∫u² (J* = 12, u* = 6 − 12t).
pub fn double_integrator() -> Phase {
    let mut ph = Phase::fixed_time(0.0, 1.0).unwrap();
    let x = ph.add_state("x", Bounds::new(-10.0, 10.0).unwrap()).unwrap();
    let v = ph.add_state("v", Bounds::new(-10.0, 10.0).unwrap()).unwrap();
    let u = ph.add_control("u", Bounds::new(-50.0, 50.0).unwrap()).unwrap();
    for (s, a, b) in [(x, 0.0, 1.0), (v, 0.0, 0.0)] {
        ph.set_initial_bounds(Var::State(s), Bounds::fixed(a)).unwrap();
        ph.set_final_bounds(Var::State(s), Bounds::fixed(b)).unwrap();
    }
    ph.set_dynamics(DoubleIntegrator);
    ph.add_goal(Goal::integral("effort", goals::Effort::controls(&[u])))
        .unwrap();
    ph
}

pub const G: f64 = 9.81;

/// Pendulum θ'' = u − g sin θ (m = l = 1).
pub struct Pendulum;
impl PointFunction for Pendulum {
    fn n_out(&self) -> usize {
        2
    }
    fn eval<D: Scalar>(&self, _: &PointInfo, x: &[D], u: &[D], _: &[D], out: &mut [D]) {
        out[0] = x[1];
        out[1] = u[0] - x[0].sin() * G;
    }
}

pub const PEND_T: f64 = 3.0;
pub const PEND_UMAX: f64 = 5.0;

/// Swing-up: θ 0 → π, ω 0 → 0 in T = 3, |u| ≤ 5, min ∫u²; guess θ linear, ω = π/T, u = 0.
/// No variable scaling (the CasADi reference builds the identical unscaled NLP).
pub fn pendulum() -> Phase {
    let mut ph = Phase::fixed_time(0.0, PEND_T).unwrap();
    ph.set_scaling_mode(ScalingMode::None);
    let th = ph.add_state("theta", Bounds::free()).unwrap();
    let om = ph.add_state("omega", Bounds::free()).unwrap();
    let u = ph.add_control("u", Bounds::symmetric(PEND_UMAX).unwrap()).unwrap();
    ph.set_initial_bounds(Var::State(th), Bounds::fixed(0.0)).unwrap();
    ph.set_final_bounds(Var::State(th), Bounds::fixed(std::f64::consts::PI))
        .unwrap();
    ph.set_initial_bounds(Var::State(om), Bounds::fixed(0.0)).unwrap();
    ph.set_final_bounds(Var::State(om), Bounds::fixed(0.0)).unwrap();
    ph.set_dynamics(Pendulum);
    ph.add_goal(Goal::integral("effort", goals::Effort::controls(&[u])))
        .unwrap();
    let t = vec![0.0, PEND_T];
    let g = Guess::new()
        .with_series(Var::State(th), t.clone(), vec![0.0, std::f64::consts::PI])
        .unwrap()
        .with_series(Var::State(om), t.clone(), vec![std::f64::consts::PI / PEND_T; 2])
        .unwrap()
        .with_series(Var::Control(u), t, vec![0.0, 0.0])
        .unwrap();
    ph.set_guess(g).unwrap();
    ph
}
