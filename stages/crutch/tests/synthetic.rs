//! Calibration, walking forces, plate subtraction and weld pose on synthetic data with known
//! truth, over several seeds (thresholds are the acceptance limits, not tuned per seed).

mod common;
use common::*;
use gaitlab_crutch::*;
use nalgebra::{Matrix3, Vector3};

const SEEDS: [u64; 5] = [1, 2, 3, 17, 2024];

fn run_cal<'a>(t: &'a CalTrial) -> Result<CrutchCalibration, CrutchError> {
    let input = CalibrationInput {
        trials: vec![CalibrationTrial {
            crutch: t.def.clone(),
            markers: &t.markers,
            plates: &t.plates,
            plate_data: &t.plate_data,
            loadcell: &t.loadcell,
        }],
    };
    calibrate(&input, &CalibrationConfig::default())
}

fn rel_frob(a: &Matrix3<f64>, b: &Matrix3<f64>) -> f64 {
    (a - b).norm() / b.norm()
}

#[test]
fn calibration_recovers_truth() {
    for seed in SEEDS {
        let mut rng = Rng::new(seed);
        let tr = truth(&mut rng);
        let t = cal_trial("r_crutch", &tr, &mut rng, LoadKind::Full);
        let cal = run_cal(&t).unwrap_or_else(|e| panic!("seed {seed}: {e}"));
        let c = &cal.crutches[0];
        let err_a = rel_frob(&c.a(), &tr.a);
        let err_b = (Vector3::from(c.offset) - tr.b).norm();
        let dt = (c.clock_offset_s - tr.offset_s).abs();
        println!(
            "seed {seed}: |A-A0|/|A0| = {:.4}%, |b-b0| = {:.2} N, clock offset {:.4} s (true {:.4}, error {:.2} ms = {:.3} marker samples, corr {:.3}), fit RMS {:.2} N, axis RMS {:?}, cond {:.2}, n {}",
            100.0 * err_a, err_b, c.clock_offset_s, tr.offset_s, 1e3 * dt, dt * RATE, c.clock_correlation[0].unwrap_or(f64::NAN), c.fit_rms_n, c.residual_rms_n, c.condition_number, c.n_samples
        );
        assert!(err_a < 0.01, "seed {seed}: A error {err_a}");
        assert!(dt < 1.0 / LOGGER_RATE, "seed {seed}: clock error {dt}");
        let j = cal.to_json();
        assert!(
            j["crutches"][0]["matrix"].is_array()
                && j["crutches"][0]["offset"].is_array()
                && j["crutches"][0]["clock_offset_s"].is_number()
        );
        let back: CrutchCalibration = serde_json::from_value(j).unwrap();
        assert_eq!(back, cal);
    }
}

#[test]
fn unexcited_axes_are_refused() {
    let mut rng = Rng::new(7);
    let tr = truth(&mut rng);
    let t = cal_trial("r_crutch", &tr, &mut rng, LoadKind::AxialOnly);
    let e = run_cal(&t).unwrap_err().to_string();
    println!("axial only: {e}");
    assert!(
        e.contains("r_crutch") && e.contains("x axis") && e.contains("y axis") && e.contains("do not excite"),
        "{e}"
    );
    let t = cal_trial("l_crutch", &tr, &mut rng, LoadKind::NoCrutchY);
    let e = run_cal(&t).unwrap_err().to_string();
    println!("no y: {e}");
    assert!(
        e.contains("l_crutch") && e.contains("crutch y axis") && !e.contains("x axis"),
        "{e}"
    );
}

#[test]
fn walking_forces_and_plate_subtraction() {
    for seed in SEEDS {
        let mut rng = Rng::new(100 + seed);
        let (tr_r, tr_l) = (truth(&mut rng), truth(&mut rng));
        let cr = run_cal(&cal_trial("r_crutch", &tr_r, &mut rng, LoadKind::Full)).unwrap();
        let mut cl = run_cal(&cal_trial("l_crutch", &tr_l, &mut rng, LoadKind::Full)).unwrap();
        cl.crutches[0].crutch.side = "Left".into();
        let cal = CrutchCalibration {
            crutches: vec![cr.crutches[0].clone(), cl.crutches[0].clone()],
        };
        let w = walking(["r_crutch", "l_crutch"], [&tr_r, &tr_l], &mut rng);
        let input = WalkingInput {
            markers: &w.markers,
            streams: vec![
                CrutchStream {
                    crutch: "r_crutch",
                    loadcell: &w.loadcells[0],
                    clock_offset_s: tr_r.offset_s,
                },
                CrutchStream {
                    crutch: "l_crutch",
                    loadcell: &w.loadcells[1],
                    clock_offset_s: tr_l.offset_s,
                },
            ],
            plates: &w.plates,
            plate_data: Some(&w.plate_data),
        };
        let out = crutch_forces(&input, &cal, &ForcesConfig::default()).unwrap();
        let mut line = format!("seed {seed}:");
        for (c, tk) in out.crutches.iter().enumerate() {
            let truth = &w.crutch_truth[c];
            let peak = truth.iter().map(|f| f.norm()).fold(0.0, f64::max);
            let mut se = 0.0;
            let mut n = 0;
            for (f, t) in tk.force_n.iter().zip(truth) {
                if f.iter().all(|x| x.is_finite()) {
                    se += (Vector3::from(*f) - t).norm_squared();
                    n += 1;
                }
            }
            assert!(n > w.markers.n_frames * 9 / 10);
            let rel = (se / n as f64).sqrt() / peak;
            line += &format!(" {} tip force RMS {:.3}% of peak {:.0} N;", tk.name, 100.0 * rel, peak);
            assert!(rel < 0.02, "seed {seed} {}: tip force error {rel}", tk.name);
            // events: one strike and one off per stance, within 0.12 s of the true start / end
            let strikes: Vec<f64> = tk
                .events
                .iter()
                .filter(|e| e.label == "Crutch Strike")
                .map(|e| e.time_s)
                .collect();
            let offs: Vec<f64> = tk
                .events
                .iter()
                .filter(|e| e.label == "Crutch Off")
                .map(|e| e.time_s)
                .collect();
            assert_eq!(
                strikes.len(),
                w.stances[c].len(),
                "seed {seed} {}: {:?}",
                tk.name,
                tk.events
            );
            assert_eq!(offs.len(), w.stances[c].len());
            for (s, st) in strikes.iter().zip(&w.stances[c]) {
                assert!((s - st.t0).abs() < 0.12, "strike {s} vs {}", st.t0);
            }
            for (s, st) in offs.iter().zip(&w.stances[c]) {
                assert!((s - st.t1).abs() < 0.12, "off {s} vs {}", st.t1);
            }
            assert!(tk
                .events
                .iter()
                .all(|e| e.context == if c == 0 { "Right" } else { "Left" }));
        }
        // foot wrench after subtraction
        let fp = out.foot_plates.as_ref().unwrap();
        for p in 0..2 {
            let (tf, tm) = (&w.foot_truth.plates[p].force_n, &w.foot_truth.plates[p].moment_nm);
            let peak_f = tf.iter().map(|f| Vector3::from(*f).norm()).fold(0.0, f64::max);
            let peak_m = tm.iter().map(|f| Vector3::from(*f).norm()).fold(0.0, f64::max);
            let (mut sf, mut sm, mut n) = (0.0, 0.0, 0);
            for k in 0..tf.len() {
                let (ef, em) = (
                    Vector3::from(fp.plates[p].force_n[k]),
                    Vector3::from(fp.plates[p].moment_nm[k]),
                );
                if ef.iter().chain(em.iter()).all(|x| x.is_finite()) {
                    sf += (ef - Vector3::from(tf[k])).norm_squared();
                    sm += (em - Vector3::from(tm[k])).norm_squared();
                    n += 1;
                }
            }
            let (rf, rm) = ((sf / n as f64).sqrt() / peak_f, (sm / n as f64).sqrt() / peak_m);
            line += &format!(
                " plate {} foot F RMS {:.3}%, M RMS {:.3}% of peak;",
                p + 1,
                100.0 * rf,
                100.0 * rm
            );
            assert!(
                rf < 0.02 && rm < 0.02,
                "seed {seed} plate {p}: foot error F {rf} M {rm}"
            );
        }
        // the shared frames really were corrected (tips on plates 1 and 2)
        assert!(
            out.crutches[0].plate.iter().any(|p| *p == Some(0)) && out.crutches[0].plate.iter().any(|p| *p == Some(1))
        );
        line += &format!(" flags {}", out.flags.len());
        assert!(
            out.flags.is_empty(),
            "seed {seed}: {:?}",
            &out.flags[..out.flags.len().min(3)]
        );
        println!("{line}");
        let t = out.to_table();
        assert!(t.get("r_crutch.fz").is_some() && t.get("l_crutch.contact").is_some());
    }
}

#[test]
fn inseparable_plates_are_flagged() {
    let mut rng = Rng::new(55);
    let (tr_r, tr_l) = (truth(&mut rng), truth(&mut rng));
    let mut cal = run_cal(&cal_trial("r_crutch", &tr_r, &mut rng, LoadKind::Full)).unwrap();
    // a wrong (too large) calibration: the crutch load removed from the plate is 60 % too big
    for r in cal.crutches[0].matrix.iter_mut() {
        for x in r.iter_mut() {
            *x *= 1.6;
        }
    }
    let w = walking(["r_crutch", "l_crutch"], [&tr_r, &tr_l], &mut rng);
    let input = WalkingInput {
        markers: &w.markers,
        streams: vec![CrutchStream {
            crutch: "r_crutch",
            loadcell: &w.loadcells[0],
            clock_offset_s: tr_r.offset_s,
        }],
        plates: &w.plates,
        plate_data: Some(&w.plate_data),
    };
    let out = crutch_forces(&input, &cal, &ForcesConfig::default()).unwrap();
    println!("{} flags, first {:?}", out.flags.len(), out.flags.first());
    // the right crutch's 3rd stance (4.5–5.3 s) stands alone on plate 2: negative foot force
    assert!(out
        .flags
        .iter()
        .any(|f| f.plate == 1 && f.time_s > 4.5 && f.time_s < 5.3 && f.reason.contains("negative")));
    assert!(out.flags.iter().all(|f| f.crutch == "r_crutch"));
    let e = crutch_forces(
        &WalkingInput {
            streams: vec![CrutchStream {
                crutch: "nope",
                loadcell: &w.loadcells[0],
                clock_offset_s: 0.0,
            }],
            ..input.clone()
        },
        &cal,
        &ForcesConfig::default(),
    )
    .unwrap_err();
    assert!(e.to_string().contains("no calibration for crutch 'nope'"), "{e}");
}

#[test]
fn weld_pose_mean() {
    use nalgebra::{Rotation3, Unit};
    for seed in SEEDS {
        let mut rng = Rng::new(900 + seed);
        // true weld: crutch frame in the hand frame
        let rw = rot(rng.range(-3.0, 3.0), rng.range(0.2, 1.2), rng.range(-3.0, 3.0));
        let tw = Vector3::new(rng.range(-0.05, 0.05), rng.range(-0.05, 0.05), rng.range(-0.15, -0.05));
        let hand_local = [[0.0, 0.0, 0.0], [0.0, 0.0, 0.08], [0.06, 0.0, 0.03]];
        let n = 600;
        let mut names = Vec::new();
        let mut pts: Vec<Vec<[f64; 3]>> = vec![Vec::new(); 7];
        for f in 0..n {
            let t = f as f64 / RATE;
            let rh = rot(
                0.5 * (1.3 * t).sin(),
                0.4 + 0.3 * (0.9 * t).cos(),
                0.7 * (0.6 * t).sin(),
            );
            let ph = Vector3::new(0.3 * t, 0.2 * (1.1 * t).sin(), 0.9 + 0.05 * (2.0 * t).sin());
            // grip jitter: the crutch moves in the hand by ±1.5° / ±2 mm
            let ax = Unit::new_normalize(Vector3::new(rng.n(), rng.n(), rng.n()));
            let jit = Rotation3::from_axis_angle(&ax, 0.026 * rng.n()).into_inner();
            let rc = rh * rw * jit;
            let pc = ph + rh * (tw + Vector3::new(rng.n(), rng.n(), rng.n()) * 0.002);
            for (m, l) in hand_local.iter().enumerate() {
                let p = ph + rh * Vector3::from(*l);
                pts[m].push([p.x, p.y, p.z]);
            }
            for (m, l) in LOCAL_MARKERS.iter().enumerate() {
                let p = pc + rc * Vector3::from(*l);
                pts[3 + m].push([p.x, p.y, p.z]);
            }
        }
        for k in 0..7 {
            names.push(format!("m{k}"));
        }
        let extra: Vec<(String, Vec<[f64; 3]>)> = names.iter().cloned().zip(pts).collect();
        let md = {
            let mut r2 = Rng::new(seed);
            let dummy: Vec<Vec<State>> = vec![vec![
                State {
                    r: Matrix3::identity(),
                    tip: Vector3::zeros(),
                    f_c: Vector3::zeros()
                };
                n
            ]];
            let mut md = markers_from(&def("tmp", "x").markers, &dummy, &mut r2, &extra);
            // drop the dummy crutch
            md.labels.drain(0..4);
            let nl = md.labels.len();
            md.xyz_m = (0..n)
                .flat_map(|f| (0..nl).map(move |m| (f, m)))
                .map(|(f, m)| md.xyz_m[f * (nl + 4) + 4 + m])
                .collect();
            md
        };
        let hand: Vec<Transform> = (0..n)
            .map(|f| frame_from_three(md.get(f, 0), md.get(f, 1), md.get(f, 2)).unwrap())
            .collect();
        let crutch: Vec<Transform> = (0..n)
            .map(|f| {
                rigid_fit(
                    &LOCAL_MARKERS,
                    &[md.get(f, 3), md.get(f, 4), md.get(f, 5), md.get(f, 6)],
                )
                .unwrap()
            })
            .collect();
        let wp = mean_weld_pose(&hand, &crutch).unwrap();
        let dt = (Vector3::from(wp.translation_m) - tw).norm();
        let rm = Matrix3::from_fn(|i, j| wp.rotation[i][j]);
        let ang = Rotation3::from_matrix(&(rm.transpose() * rw)).angle();
        println!(
            "seed {seed}: weld translation error {:.3} mm, rotation error {:.4}°, spread {:.2} mm / {:.2}°, XYZ {:?} vs coordinate mean {:?}",
            1e3 * dt, ang.to_degrees(), 1e3 * wp.translation_rms_m, wp.rotation_rms_rad.to_degrees(), wp.orientation_xyz_rad, wp.coordinate_mean_xyz_rad
        );
        assert!(dt < 0.002 && ang.to_degrees() < 1.0, "seed {seed}: {dt} m, {ang} rad");
        // angles reproduce the rotation
        let [a, b, c] = wp.orientation_xyz_rad;
        let rr = (Rotation3::from_axis_angle(&Vector3::x_axis(), a)
            * Rotation3::from_axis_angle(&Vector3::y_axis(), b)
            * Rotation3::from_axis_angle(&Vector3::z_axis(), c))
        .into_inner();
        assert!((rr - rm).norm() < 1e-9);
    }
}
