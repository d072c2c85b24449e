//! Unit kinematics from the built-in model's forward kinematics, and the whole-foot evaluation
//! on the model, with exact derivatives with respect to a coordinate.

use gaitlab_body::builtin::fullbody;
use gaitlab_body::kinematics::point_velocity;
use gaitlab_body::{forward_kinematics_vel, Model, Workspace};
use gaitlab_contact::layout::kinematics::{evaluate_foot, lift_points, unit_kinematics, FootBodies};
use gaitlab_contact::layout::{FootLayout, FootScales, Side};
use gaitlab_contact::spring_damper::{normal_force, FootModel, UnitSmoothing};
use gaitlab_dual::FDual;
use nalgebra::Vector3;

/// A pose with every coordinate moving (speeds 0.3 … rad/s or m/s).
fn state(model: &Model) -> (Vec<f64>, Vec<f64>) {
    let n = model.ndof();
    let q: Vec<f64> = model
        .default_q()
        .iter()
        .enumerate()
        .map(|(i, v)| v + 0.02 * (i % 5) as f64)
        .collect();
    let qd = (0..n).map(|i| 0.3 - 0.05 * (i % 7) as f64).collect();
    (q, qd)
}

#[test]
fn layout_unit_kinematics_match_the_body_engine_and_time_derivative() {
    let model = fullbody();
    let layout = FootLayout::builtin("foot16_6groups").unwrap();
    for side in [Side::Right, Side::Left] {
        let bodies = FootBodies::find(&model, side).unwrap();
        let pts = layout.unit_positions_m(side, &FootScales::default());
        let (q, qd) = state(&model);
        let mut ws = Workspace::<f64>::new(&model);
        forward_kinematics_vel(&model, &mut ws, &q, &qd);
        let units = unit_kinematics(&ws, &bodies, &layout, &lift_points(&pts));
        for (i, u) in units.iter().enumerate() {
            let b = bodies.of(u.segment);
            assert!((u.pos_m - ws.point_in_ground(Some(b), &pts[i])).norm() < 1e-15);
            assert!((u.vel_m_per_s - point_velocity(&ws, b, &pts[i])).norm() < 1e-14);
        }
        // velocity = d position / dt along q(t) = q + t q̇ (central difference)
        let h = 1e-6;
        let at = |t: f64| {
            let qt: Vec<f64> = q.iter().zip(&qd).map(|(a, b)| a + t * b).collect();
            let mut w = Workspace::<f64>::new(&model);
            forward_kinematics_vel(&model, &mut w, &qt, &qd);
            unit_kinematics(&w, &bodies, &layout, &lift_points(&pts))
        };
        let (up, um) = (at(h), at(-h));
        for i in 0..units.len() {
            let num = (up[i].pos_m - um[i].pos_m) / (2.0 * h);
            assert!((num - units[i].vel_m_per_s).norm() < 1e-7, "{side:?} unit {i}");
        }
        // the left foot's units are on the left (z < 0 in ground at the default pose)
        let z_mean: f64 = units.iter().map(|u| u.pos_m.z).sum::<f64>() / units.len() as f64;
        assert_eq!(z_mean > 0.0, side == Side::Right, "{side:?}: mean z {z_mean}");
    }
}

/// Default pose lowered so that the lowest unit of the right foot is `depth_m` deep.
fn standing_q(model: &Model, layout: &FootLayout, depth_m: f64) -> Vec<f64> {
    let bodies = FootBodies::find(model, Side::Right).unwrap();
    let pts = lift_points(&layout.unit_positions_m(Side::Right, &FootScales::default()));
    let mut q = model.default_q();
    let zero = vec![0.0; model.ndof()];
    let mut ws = Workspace::<f64>::new(model);
    forward_kinematics_vel(model, &mut ws, &q, &zero);
    let lowest = unit_kinematics(&ws, &bodies, layout, &pts)
        .iter()
        .map(|u| u.pos_m.y)
        .fold(f64::INFINITY, f64::min);
    q[model.dof_index("pelvis_ty").unwrap()] -= lowest + depth_m;
    q
}

#[test]
fn layout_foot_on_the_model_sums_the_unit_forces_with_exact_derivatives() {
    let model = fullbody();
    let layout = FootLayout::builtin("foot16_6groups").unwrap();
    let bodies = FootBodies::find(&model, Side::Right).unwrap();
    let pts = layout.unit_positions_m(Side::Right, &FootScales::default());
    let params = layout.initial_unit_params();
    let q = standing_q(&model, &layout, 0.001);
    let zero = vec![0.0; model.ndof()];
    let mut ws = Workspace::<f64>::new(&model);
    forward_kinematics_vel(&model, &mut ws, &q, &zero);
    let loads = evaluate_foot(
        &ws,
        &bodies,
        &layout,
        &lift_points(&pts),
        &params,
        &FootModel::default(),
    );
    // static: the vertical force is Σ N_i(δ_i), moments Σ d_i × F_i about the calcn origin
    let units = unit_kinematics(&ws, &bodies, &layout, &lift_points(&pts));
    let s = UnitSmoothing::default();
    let mut f = 0.0;
    let mut m = Vector3::zeros();
    for (u, p) in units.iter().zip(&params) {
        let n = normal_force(-u.pos_m.y, 0.0, p, &s);
        f += n;
        m += (u.pos_m - ws.pos[bodies.hindfoot]).cross(&Vector3::new(0.0, n, 0.0));
    }
    assert!(f > 49.0, "lowest unit 1 mm deep at K = 5e4 gives at least 50 N: {f}");
    assert!((loads.hindfoot.force_n - Vector3::new(0.0, f, 0.0)).norm() < 1e-9 * f);
    assert!((loads.hindfoot.moment_nm - m).norm() < 1e-9 * f);
    // d F_y / d pelvis_ty by duals through the body engine equals a central difference
    let ty = model.dof_index("pelvis_ty").unwrap();
    let qd: Vec<FDual<1>> = q
        .iter()
        .enumerate()
        .map(|(i, v)| {
            if i == ty {
                FDual::variable(*v, 0)
            } else {
                FDual::from_re(*v)
            }
        })
        .collect();
    let zd = vec![FDual::<1>::from_re(0.0); model.ndof()];
    let mut wsd = Workspace::<FDual<1>>::new(&model);
    forward_kinematics_vel(&model, &mut wsd, &qd, &zd);
    let pd = params.iter().map(|p| p.lift()).collect::<Vec<_>>();
    let ld = evaluate_foot(&wsd, &bodies, &layout, &lift_points(&pts), &pd, &FootModel::default());
    let fy = |dy: f64| {
        let mut qq = q.clone();
        qq[ty] += dy;
        let mut w = Workspace::<f64>::new(&model);
        forward_kinematics_vel(&model, &mut w, &qq, &zero);
        evaluate_foot(&w, &bodies, &layout, &lift_points(&pts), &params, &FootModel::default())
            .hindfoot
            .force_n
            .y
    };
    let num = (fy(1e-8) - fy(-1e-8)) / 2e-8;
    let ad = ld.hindfoot.force_n.y.eps[0];
    assert_eq!(ld.hindfoot.force_n.y.re, loads.hindfoot.force_n.y);
    assert!(
        ad < -5e4 && (ad - num).abs() < 1e-5 * ad.abs(),
        "dual {ad}, central difference {num}"
    );
}
