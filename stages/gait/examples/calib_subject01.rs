//! Contact calibration on OpenSim's subject01 (Gait2354 model, OpenSim IK, ExternalLoads):
//! the exploration harness of issue 15's real-data line (RESULTS.md).
//! `cargo run --release -p gaitlab-gait --example calib_subject01`
//! Environment: T0, T1 (window, s), INTERVALS, MAXIT, PRINT, TOL (ripopt), THREADS; TOL_N
//! (first tolerance, N and N m), SCHEDULE (K-only steps at these tolerances first, e.g.
//! 200,100,50), RETIGHTEN (re-solves of the last step, e.g. 20,10,5), NSTEPS (run only the
//! first n steps), TRACK_MOMENTS (1: moments tracked from step 2), FORCES_FIRST (1: forces
//! tracked in step K); BELT (1: the ground moves at the estimated belt velocity), BELT_LOAD_N;
//! Y0 (1: free resting length per group, started at the load fit), Y0_LO, Y0_HI, Y0_SKIP
//! (steps without y0 first); LOAD_N (consistency load threshold, N); KSTART (start stiffness),
//! KLOAD (1: K from the mean load); ONSET (onset width, m), LATCH (latching velocity, m/s),
//! SIGF, SIGM (GRF tracking scales); DUMP (1: per-sample unit heights), DIAG_ONLY (1).
//! The test's configuration: `TRACK_MOMENTS=1 ONSET=5e-4 LATCH=0.2 KSTART=1e4 Y0=1 BELT=1
//! LOAD_N=36 MAXIT=500 INTERVALS=20 RETIGHTEN=20,10,5`.
use gaitlab_gait::calibrate::*;
use gaitlab_gait::*;
use std::path::PathBuf;

fn env<T: std::str::FromStr>(k: &str, d: T) -> T {
    std::env::var(k).ok().and_then(|v| v.parse().ok()).unwrap_or(d)
}

fn main() {
    let data = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data");
    let (model, _) = gaitlab_opensim::load_model(
        &data
            .join("opensim-reference/gait2354_subject01/subject01_simbody.osim")
            .display()
            .to_string(),
    )
    .unwrap();
    let (t0, t1) = (env("T0", 0.6183), env("T1", 1.6));
    let r = load_opensim_reference(
        &model,
        &data.join("opensim-reference/gait2354_subject01/subject01_walk1_ik.mot"),
        Some(&data.join("opensim-models/Pipelines/Gait2354_Simbody/subject01_walk1_grf.xml")),
        None,
        t0,
        t1,
        &LoadOptions::default(),
    )
    .unwrap();
    let mut setup = ContactSetup::builtin("foot16_6groups").unwrap();
    if let Ok(k) = std::env::var("KSTART") {
        for g in &mut setup.layout.groups {
            g.stiffness_n_per_m.initial = k.parse().unwrap();
        }
    }
    setup.foot_model.smoothing.onset_width_m = env("ONSET", 1e-5);
    setup.foot_model.friction.latching_velocity_m_per_s = env("LATCH", 0.05);
    if env("BELT", 0) == 1 {
        let v = stance_ground_velocity(&model, &r, &setup, env("BELT_LOAD_N", 200.0)).unwrap();
        eprintln!("ground velocity {v:?} m/s");
        setup.foot_model.ground_velocity_m_per_s = v;
    }
    let d = stance_diagnostics(&model, &r, &setup, &setup.initial_group_params()).unwrap();
    for f in &d {
        eprintln!("{f:?}");
    }
    if env("DUMP", 0) == 1 {
        dump(&model, &r, &setup);
    }
    if env("DIAG_ONLY", 0) == 1 {
        return;
    }
    let tol: f64 = env("TOL_N", 30.0);
    let sched: Vec<f64> = std::env::var("SCHEDULE")
        .ok()
        .map(|s| s.split(',').map(|v| v.parse().unwrap()).collect())
        .unwrap_or_default();
    let retighten: Vec<f64> = std::env::var("RETIGHTEN")
        .ok()
        .map(|s| s.split(',').map(|v| v.parse().unwrap()).collect())
        .unwrap_or_default();
    let mut steps = thesis_schedule(tol, Some(tol), &retighten);
    if !sched.is_empty() {
        let mut k = vec![];
        for &t in &sched {
            let mut s = steps[0].clone();
            s.name = format!("K@{t}");
            s.force_tol_n = t;
            s.moment_tol_nm = Some(t);
            k.push(s);
        }
        steps = k.into_iter().chain(steps).collect();
    }
    let y0_free = env("Y0", 0) == 1;
    if y0_free {
        let y0 =
            resting_length_for_load(&model, &r, &setup, &setup.initial_group_params(), 200.0, (-0.08, 0.03)).unwrap();
        eprintln!("start y0 {:.1} mm", 1e3 * y0);
        let (lo, hi): (f64, f64) = (env("Y0_LO", -0.08), env("Y0_HI", 0.03));
        for g in &mut setup.layout.groups {
            g.resting_length_m = gaitlab_contact::layout::ParamRange {
                initial: y0,
                lower: lo.min(y0),
                upper: hi.max(y0),
            };
        }
        for s in steps.iter_mut().skip(env("Y0_SKIP", 0)) {
            s.free.push(ParamKind::RestingLength);
        }
        let d = stance_diagnostics(&model, &r, &setup, &setup.initial_group_params()).unwrap();
        for f in &d {
            eprintln!("with y0: {f:?}");
        }
    }
    if env("TRACK_MOMENTS", 0) == 1 {
        for s in steps.iter_mut().skip(1) {
            s.tracked = GrfTracked::All;
        }
    }
    if env("FORCES_FIRST", 0) == 1 {
        steps[0].tracked = GrfTracked::Forces;
    }
    let nsteps: usize = env("NSTEPS", steps.len());
    steps.truncate(nsteps);
    let mut start = setup.initial_group_params();
    let _ = &mut start;
    if env("KLOAD", 0) == 1 {
        let k = d.iter().map(|f| f.stiffness_for_mean_load_n_per_m).sum::<f64>() / d.len() as f64;
        for g in &mut start {
            g.stiffness_n_per_m = k;
        }
    }
    let cfg = CalibrationConfig {
        track: TrackConfig {
            intervals: env("INTERVALS", 30),
            reduction: Reduction::Fraction(1.0),
            max_iter: env("MAXIT", 300),
            print_level: env("PRINT", 0),
            threads: env("THREADS", 1),
            tol: env("TOL", 1e-6),
            sigma_force_n: env("SIGF", 2.0),
            sigma_moment_nm: env("SIGM", 0.5),
            ..TrackConfig::default()
        },
        steps,
        start: Some(start),
        consistency_load_n: env("LOAD_N", 0.0),
    };
    let t = std::time::Instant::now();
    match calibrate(&model, &r, &setup, &cfg) {
        Ok(res) => {
            for s in &res.steps {
                eprintln!(
                    "step {}: {} it, {:.1} s, q {:.2} deg {:.2} cm, CM {:.1} N {:.1} N m",
                    s.name,
                    s.iterations,
                    s.total_s,
                    s.rmse_deg_mean,
                    s.rmse_cm_mean,
                    s.cm_rmse_grf_n_mean,
                    s.cm_rmse_grm_nm_mean
                );
            }
            for p in &res.params {
                eprintln!(
                    "  {} = {:.4e}{}",
                    p.name,
                    p.value,
                    if p.at_bound { " (bound)" } else { "" }
                );
            }
        }
        Err(e) => eprintln!("FAILED after {:.1} s: {e}", t.elapsed().as_secs_f64()),
    }
}

/// Per stance sample: time, Fy, the lowest unit's height and group, the heel / toe heights.
fn dump(model: &gaitlab_body::Model, r: &TrackingReference, setup: &ContactSetup) {
    use gaitlab_contact::layout::kinematics::{lift_points, unit_kinematics, FootBodies};
    use gaitlab_contact::layout::Side;
    use gaitlab_gait::reference::interp;
    let names = model.dof_names();
    let idx: Vec<usize> = names
        .iter()
        .map(|n| r.dof_names.iter().position(|x| x == n).unwrap())
        .collect();
    let mut ws = gaitlab_body::Workspace::<f64>::new(model);
    for f in &r.grf {
        let side = if f.body.ends_with("_r") {
            Side::Right
        } else {
            Side::Left
        };
        let bodies = FootBodies::find(model, side).unwrap();
        let pts = setup.layout.unit_positions_m(side, &setup.scales);
        for (k, &t) in r.time.iter().enumerate() {
            let fy = interp(&f.time, &f.force.iter().map(|v| v[1]).collect::<Vec<_>>(), t);
            if fy < 1.0 {
                continue;
            }
            let q: Vec<f64> = idx.iter().map(|&i| r.q[i][k]).collect();
            gaitlab_body::forward_kinematics_vel(model, &mut ws, &q, &vec![0.0; q.len()]);
            let u = unit_kinematics(&ws, &bodies, &setup.layout, &lift_points(&pts));
            let ys: Vec<f64> = u.iter().map(|u| u.pos_m.y).collect();
            let (il, lo) = ys
                .iter()
                .enumerate()
                .fold((0, f64::INFINITY), |a, (i, &y)| if y < a.1 { (i, y) } else { a });
            let g = setup.layout.units[il].group + 1;
            let gmin: Vec<String> = setup
                .layout
                .groups
                .iter()
                .enumerate()
                .map(|(gi, _)| {
                    let m = ys
                        .iter()
                        .zip(&setup.layout.units)
                        .filter(|(_, un)| un.group == gi)
                        .map(|(y, _)| *y)
                        .fold(f64::INFINITY, f64::min);
                    format!("{:5.1}", 1e3 * m)
                })
                .collect();
            let o = ws.body_position(bodies.hindfoot);
            let cop = interp(&f.time, &f.point.iter().map(|v| v[0]).collect::<Vec<_>>(), t);
            let copy = interp(&f.time, &f.point.iter().map(|v| v[1]).collect::<Vec<_>>(), t);
            eprintln!(
                "{} t {:.3} Fy {:6.1} lowest {:5.1} mm (g{}) groups [{}] cop x {:.3} y {:.4} calcn x {:.3} z {:.3} stance {}",
                f.body,
                t,
                fy,
                1e3 * lo,
                g,
                gmin.join(" "),
                cop,
                copy,
                o.x,
                o.z,
                fy > 20.0
            );
        }
    }
}
