//! # gaitlab-ocp — body-agnostic optimal control
//!
//! A single-phase optimal-control layer in the spirit of Moco's CasOC: it knows nothing about
//! bodies or biomechanics. Layers:
//!
//! * [`problem`]: a [`Phase`] with states, controls, static parameters, bounds (path, initial,
//!   final), dynamics, [`goals`], [`constraints`] (path and endpoint), stance masks, scaling and
//!   initial guesses; user functions are written once generically over [`Scalar`]
//!   (`gaitlab-dual`'s trait, the one `gaitlab-body` is written over too).
//! * [`transcription`]: trapezoidal and Hermite–Simpson (separated) direct collocation on a
//!   [`Mesh`] in normalised time (each scheme a type behind one internal trait), fixed or free
//!   final time, block-sparse exact derivatives from `gaitlab-dual`'s forward duals
//!   ([`scalar::JacDual`], Jacobians) and hyper-duals ([`scalar::HessDual`], Hessians), sparsity
//!   traced once per block kind (NaN-seeded duals for the Jacobian, [`scalar::HessTracer`] for
//!   the Hessian).
//! * [`nlp`]: the [`Nlp`] and [`NlpSolver`] traits, the default [`RipoptSolver`], and a
//!   finite-difference derivative checker.
//!
//! ```
//! use gaitlab_ocp::*;
//!
//! // Double integrator: x' = v, v' = u, rest to rest from 0 to 1 in T = 1, min ∫u².
//! struct DoubleIntegrator;
//! impl PointFunction for DoubleIntegrator {
//!     fn n_out(&self) -> usize { 2 }
//!     fn eval<D: Scalar>(&self, _: &PointInfo, x: &[D], u: &[D], _: &[D], out: &mut [D]) {
//!         out[0] = x[1];
//!         out[1] = u[0];
//!     }
//! }
//! let mut ph = Phase::fixed_time(0.0, 1.0).unwrap();
//! let x = ph.add_state("x", Bounds::new(-10.0, 10.0).unwrap()).unwrap();
//! let v = ph.add_state("v", Bounds::new(-10.0, 10.0).unwrap()).unwrap();
//! let u = ph.add_control("u", Bounds::new(-50.0, 50.0).unwrap()).unwrap();
//! ph.set_initial_bounds(Var::State(x), Bounds::fixed(0.0)).unwrap();
//! ph.set_final_bounds(Var::State(x), Bounds::fixed(1.0)).unwrap();
//! ph.set_initial_bounds(Var::State(v), Bounds::fixed(0.0)).unwrap();
//! ph.set_final_bounds(Var::State(v), Bounds::fixed(0.0)).unwrap();
//! ph.set_dynamics(DoubleIntegrator);
//! ph.add_goal(Goal::integral("effort", goals::Effort::controls(&[u]))).unwrap();
//! let ocp = transcribe(&ph, &Mesh::uniform(10).unwrap(), Transcription::hermite_simpson()).unwrap();
//! let sol = ocp.solve(&RipoptSolver::default(), &NlpOptions::default());
//! assert!(sol.status.is_success());
//! assert!((sol.objective - 12.0).abs() < 1e-6);
//! ```

pub mod constraints;
pub mod error;
pub mod goals;
pub mod nlp;
pub mod problem;
pub mod scalar;
pub mod transcription;

pub use constraints::{ConstraintPoints, EndpointConstraint, PathConstraint};
pub use error::{OcpError, Result};
pub use goals::Goal;
pub use nlp::{check_derivatives, HessianMode, Nlp, NlpOptions, NlpResult, NlpSolver, NlpStatus, RipoptSolver};
pub use problem::{
    Bounds, ChainBounds, ChainDynamics, Dims, EndpointFunction, Endpoints, FinalTimeSpec, Guess, ImplicitCase,
    KinematicLayout, Phase, PointFunction, PointInfo, ScalingMode, StanceMask, Trajectory, Var,
};
pub use scalar::Scalar;
pub use transcription::{solve, transcribe, Mesh, OcpSolution, TranscribedOcp, Transcription};
