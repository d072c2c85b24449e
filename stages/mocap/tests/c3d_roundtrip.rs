//! C3D writer round trips and the plate maths against hand-computed wrenches.

use gaitlab_mocap::c3d::{self, C3dFile, LengthUnit, WriteOptions};
use gaitlab_mocap::forceplate;
use gaitlab_mocap::{AnalogData, Capture, Event, ForcePlate, MarkerData};
use std::path::Path;

type V3 = [f64; 3];
fn cross(a: V3, b: V3) -> V3 {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}
fn sub(a: V3, b: V3) -> V3 {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}
fn add(a: V3, b: V3) -> V3 {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}
fn assert_v3(a: V3, b: V3, tol: f64, what: &str) {
    for k in 0..3 {
        assert!((a[k] - b[k]).abs() <= tol, "{what}: {a:?} vs {b:?}");
    }
}

/// A plate 0.5 × 0.6 m in the z = 0 floor, corners in the AMTI order that puts the plate z axis
/// down: plate x = lab +X, plate y = lab −Y, plate z = lab −Z.
fn plate(kind: u32, channels: Vec<usize>) -> ForcePlate {
    ForcePlate {
        plate_type: kind,
        corners_m: [[0.5, 0.0, 0.0], [0.0, 0.0, 0.0], [0.0, 0.6, 0.0], [0.5, 0.6, 0.0]],
        origin_m: [0.001, -0.002, 0.040],
        channels: channels.clone(),
        cal_matrix: (0..channels.len())
            .map(|r| (0..channels.len()).map(|k| if r == k { 1.0 } else { 0.0 }).collect())
            .collect(),
    }
}
fn to_plate(v: V3) -> V3 {
    [v[0], -v[1], -v[2]]
}

// The known load: ground reaction on the subject in the lab, at a known point, with a free moment.
const F_LAB: V3 = [30.0, -20.0, 700.0];
const P_LAB: V3 = [0.30, 0.20, 0.0];
const TZ_LAB: f64 = 5.0;
const CENTRE: V3 = [0.25, 0.3, 0.0];

/// Moment about the plate centre, plate frame.
fn m_centre_plate() -> V3 {
    let f = to_plate(F_LAB);
    let cop = to_plate(sub(P_LAB, CENTRE));
    add(cross(cop, f), to_plate([0.0, 0.0, TZ_LAB]))
}

fn capture_with(plates: Vec<ForcePlate>, chans: Vec<(String, String, f64)>, n: usize) -> Capture {
    let labels = chans.iter().map(|c| c.0.clone()).collect();
    let units = chans.iter().map(|c| c.1.clone()).collect();
    let samples = chans.iter().map(|c| vec![c.2; n]).collect();
    Capture {
        markers: MarkerData {
            rate_hz: 100.0,
            start_time_s: 0.0,
            labels: vec!["M".into()],
            n_frames: n / 10,
            xyz_m: vec![[0.1, 0.2, 0.3]; n / 10],
        },
        analogs: AnalogData {
            rate_hz: 1000.0,
            start_time_s: 0.0,
            labels,
            units,
            samples,
        },
        plates,
        ..Default::default()
    }
}

fn check_expected(cap: &Capture, plate_no: usize) {
    let w = &cap.plate_data.plates[plate_no];
    let expect_m = [m_centre_plate()[0], -m_centre_plate()[1], -m_centre_plate()[2]];
    for s in [0, w.force_n.len() - 1] {
        assert_v3(w.force_n[s], F_LAB, 1e-3, "force");
        assert_v3(w.cop_m[s], P_LAB, 1e-6, "cop");
        assert_v3(w.moment_nm[s], expect_m, 1e-3, "moment about the centre");
        assert!((w.tz_nm[s] - TZ_LAB).abs() < 1e-3, "tz {} vs {TZ_LAB}", w.tz_nm[s]);
    }
    // the moment about the centre is the one of the force at the CoP plus the free moment
    let m = w.moment_nm[0];
    let rebuilt = add(cross(sub(w.cop_m[0], CENTRE), w.force_n[0]), [0.0, 0.0, w.tz_nm[0]]);
    assert_v3(m, rebuilt, 1e-3, "moment consistency");
}

#[test]
fn type2_plate_reproduces_a_hand_computed_wrench() {
    // transducer readings: M_origin = M_centre − F × o (o = ORIGIN with ezc3d's sign rule: z > 0 → negated)
    let f = to_plate(F_LAB);
    let o = [-0.001, 0.002, -0.040];
    let mo = sub(m_centre_plate(), cross(f, o));
    let chans = vec![
        ("Fx1".into(), "N".into(), f[0]),
        ("Fy1".into(), "N".into(), f[1]),
        ("Fz1".into(), "N".into(), f[2]),
        ("Mx1".into(), "N.mm".into(), mo[0] * 1000.0),
        ("My1".into(), "N.mm".into(), mo[1] * 1000.0),
        ("Mz1".into(), "N.mm".into(), mo[2] * 1000.0),
    ];
    let cap = capture_with(vec![plate(2, (0..6).collect())], chans, 50);
    let bytes = c3d::write_bytes(&cap, &WriteOptions::default(), "type2.c3d").unwrap();
    let back = c3d::read_bytes(&bytes, "type2.c3d").unwrap();
    check_expected(&back, 0);
    // the unit-inferring public function gives the same on the capture's analogs
    let pd = forceplate::plate_wrenches(&back.analogs, &back.plates).unwrap();
    assert_v3(pd.plates[0].cop_m[3], P_LAB, 1e-6, "plate_wrenches cop");
    // masking: threshold above |Fz| masks everything, below masks nothing
    let mut pd2 = back.plate_data.clone();
    forceplate::mask_cop(&mut pd2, 100.0);
    assert!(pd2.plates[0].cop_m.iter().all(|c| c[0].is_finite()));
    forceplate::mask_cop_with(&mut pd2, &back.plates, 800.0);
    assert!(pd2.plates[0].cop_m.iter().all(|c| c[0].is_nan()) && pd2.plates[0].tz_nm.iter().all(|t| t.is_nan()));
}

#[test]
fn type4_and_type1_plates_reproduce_the_same_wrench() {
    let f = to_plate(F_LAB);
    let o = [-0.001, 0.002, -0.040];
    let mo = sub(m_centre_plate(), cross(f, o));
    // type 4: raw volts = outputs / 2 with CAL_MATRIX = 2·I (rows = outputs)
    let out = [f[0], f[1], f[2], mo[0] * 1000.0, mo[1] * 1000.0, mo[2] * 1000.0];
    let mut p4 = plate(4, (0..6).collect());
    p4.cal_matrix = (0..6)
        .map(|r| (0..6).map(|k| if r == k { 2.0 } else { 0.0 }).collect())
        .collect();
    // type 1: Fx Fy Fz, CoP (plate frame, relative to the centre, mm), Tz (N·mm), plate frame
    let cop_p = to_plate(sub(P_LAB, CENTRE));
    let tz_p = to_plate([0.0, 0.0, TZ_LAB])[2];
    let mut chans: Vec<(String, String, f64)> = (0..6)
        .map(|i| (format!("V{i}"), "V".to_string(), out[i] / 2.0))
        .collect();
    let t1 = [f[0], f[1], f[2], cop_p[0] * 1000.0, cop_p[1] * 1000.0, tz_p * 1000.0];
    let t1u = ["N", "N", "N", "mm", "mm", "N.mm"];
    chans.extend((0..6).map(|i| (format!("T1_{i}"), t1u[i].to_string(), t1[i])));
    let cap = capture_with(vec![p4, plate(1, (6..12).collect())], chans, 20);
    let bytes = c3d::write_bytes(&cap, &WriteOptions::default(), "t41.c3d").unwrap();
    let back = c3d::read_bytes(&bytes, "t41.c3d").unwrap();
    assert_eq!(back.plates[0].cal_matrix[1][1], 2.0);
    check_expected(&back, 0);
    check_expected(&back, 1);
}

#[test]
fn writer_refuses_moment_units_that_contradict_point_units() {
    let chans = (0..6)
        .map(|i| (format!("C{i}"), if i < 3 { "N" } else { "N.m" }.to_string(), 1.0))
        .collect();
    let cap = capture_with(vec![plate(2, (0..6).collect())], chans, 10);
    let e = c3d::write_bytes(&cap, &WriteOptions::default(), "bad.c3d").unwrap_err();
    assert!(e.to_string().contains("N.m"), "{e}");
    // with metres it is fine
    let bytes = c3d::write_bytes(
        &cap,
        &WriteOptions {
            units: LengthUnit::Metre,
        },
        "ok.c3d",
    )
    .unwrap();
    let f = C3dFile::from_bytes(&bytes, "ok.c3d").unwrap();
    assert_eq!(f.point_units, "m");
}

#[test]
fn synthetic_capture_round_trips() {
    let n_frames = 25;
    let labels: Vec<String> = (0..300).map(|i| format!("MK{i}")).collect(); // > 255: LABELS2
    let mut xyz = Vec::new();
    for f in 0..n_frames {
        for m in 0..labels.len() {
            xyz.push(if (f + m) % 17 == 0 {
                [f64::NAN; 3]
            } else {
                [0.001 * m as f64, 0.5 + 0.01 * f as f64, -0.25]
            });
        }
    }
    let cap = Capture {
        markers: MarkerData {
            rate_hz: 120.0,
            start_time_s: 0.5,
            labels: labels.clone(),
            n_frames,
            xyz_m: xyz,
        },
        analogs: AnalogData {
            rate_hz: 1200.0,
            start_time_s: 0.5,
            labels: vec!["EMG1".into(), "Load".into()],
            units: vec!["V".into(), "N".into()],
            samples: vec![
                (0..250).map(|i| (i as f64 * 0.1).sin()).collect(),
                (0..250).map(|i| i as f64).collect(),
            ],
        },
        events: vec![
            Event {
                label: "Foot Strike".into(),
                context: "Left".into(),
                time_s: 0.61,
                source: "c3d".into(),
            },
            Event {
                label: "Foot Off".into(),
                context: "Right".into(),
                time_s: 75.25,
                source: "c3d".into(),
            },
        ],
        ..Default::default()
    };
    let dir = std::env::temp_dir().join(format!("gaitlab_c3d_rt_{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("rt.c3d");
    c3d::write(&path, &cap, &WriteOptions::default()).unwrap();
    let back = c3d::read(&path).unwrap();
    std::fs::remove_dir_all(&dir).ok();
    assert_eq!(back.markers.labels, labels);
    assert_eq!(back.markers.n_frames, n_frames);
    assert!((back.markers.rate_hz - 120.0).abs() < 1e-9 && (back.analogs.rate_hz - 1200.0).abs() < 1e-9);
    assert!((back.markers.start_time_s - 0.5).abs() < 1e-9);
    for (a, b) in back.markers.xyz_m.iter().zip(&cap.markers.xyz_m) {
        for k in 0..3 {
            assert!(
                (a[k].is_nan() && b[k].is_nan()) || (a[k] - b[k]).abs() < 1e-7,
                "{a:?} vs {b:?}"
            );
        }
    }
    assert_eq!(back.analogs.labels, cap.analogs.labels);
    assert_eq!(back.analogs.units, cap.analogs.units);
    for (a, b) in back.analogs.samples.iter().zip(&cap.analogs.samples) {
        assert_eq!(a.len(), b.len());
        for (x, y) in a.iter().zip(b) {
            assert!((x - y).abs() <= 1e-6 * y.abs().max(1.0));
        }
    }
    assert_eq!(back.events.len(), 2);
    for (a, b) in back.events.iter().zip(&cap.events) {
        assert_eq!((&a.label, &a.context), (&b.label, &b.context));
        assert!((a.time_s - b.time_s).abs() < 1e-4);
    }
}

#[test]
fn more_than_65535_frames_round_trip() {
    let n = 70_000;
    let cap = Capture {
        markers: MarkerData {
            rate_hz: 1000.0,
            start_time_s: 0.0,
            labels: vec!["A".into()],
            n_frames: n,
            xyz_m: (0..n).map(|i| [i as f64 * 1e-3, 0.0, 0.0]).collect(),
        },
        analogs: AnalogData {
            rate_hz: 1000.0,
            labels: vec!["X".into()],
            units: vec!["V".into()],
            samples: vec![(0..n).map(|i| i as f64).collect()],
            ..Default::default()
        },
        ..Default::default()
    };
    let bytes = c3d::write_bytes(&cap, &WriteOptions::default(), "long.c3d").unwrap();
    let f = C3dFile::from_bytes(&bytes, "long.c3d").unwrap();
    assert_eq!(f.header.last_frame, 0xFFFF);
    assert_eq!(f.n_frames, n);
    assert_eq!(f.analogs[0][n - 1], (n - 1) as f64);
    assert!((f.points[n - 1][0] - (n - 1) as f64).abs() < 1e-2);
}

#[test]
fn real_file_round_trips_with_plates() {
    let d = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data");
    if !d.is_dir() {
        assert!(
            std::env::var_os("CI").is_none(),
            "shared test data missing at {} (CI is set)",
            d.display()
        );
        eprintln!("NOTICE: {} is absent; skipping", d.display());
        return;
    }
    for name in ["c3d/opensim-core/walking2.c3d", "c3d/ezc3d-testFiles/FP_Type3.c3d"] {
        let cap = c3d::read(d.join(name)).unwrap();
        let bytes = c3d::write_bytes(&cap, &WriteOptions::default(), name).unwrap();
        let back = c3d::read_bytes(&bytes, name).unwrap();
        assert_eq!(back.markers.labels, cap.markers.labels);
        assert_eq!(back.markers.n_frames, cap.markers.n_frames);
        assert!((back.markers.start_time_s - cap.markers.start_time_s).abs() < 1e-9);
        for (a, b) in back.markers.xyz_m.iter().zip(&cap.markers.xyz_m) {
            for k in 0..3 {
                assert!((a[k].is_nan() && b[k].is_nan()) || (a[k] - b[k]).abs() < 1e-6);
            }
        }
        assert_eq!(back.plates.len(), cap.plates.len());
        for (pa, pb) in back.plate_data.plates.iter().zip(&cap.plate_data.plates) {
            for s in (0..pa.force_n.len()).step_by(97) {
                for k in 0..3 {
                    assert!((pa.force_n[s][k] - pb.force_n[s][k]).abs() < 1e-3);
                    let (x, y) = (pa.cop_m[s][k], pb.cop_m[s][k]);
                    // FP_Type3's FPCOPPOLY correction is not written: compare walking2 exactly only
                    if name.contains("walking2") {
                        assert!(
                            (x.is_nan() && y.is_nan()) || (x - y).abs() < 1e-5,
                            "{name} cop {x} vs {y}"
                        );
                    }
                }
            }
        }
    }
}

#[test]
fn info_json_lists_the_essentials() {
    let cap = capture_with(
        vec![plate(2, (0..6).collect())],
        (0..6)
            .map(|i| (format!("C{i}"), if i < 3 { "N" } else { "Nmm" }.to_string(), 0.0))
            .collect(),
        20,
    );
    let bytes = c3d::write_bytes(&cap, &WriteOptions::default(), "i.c3d").unwrap();
    let f = C3dFile::from_bytes(&bytes, "i.c3d").unwrap();
    let j = f.info_json();
    assert_eq!(j["processor"], "Intel");
    assert_eq!(j["points"]["count"], 1);
    assert_eq!(j["analogs"]["rate_hz"], 1000.0);
    assert_eq!(j["force_platforms"][0]["type"], 2);
    assert_eq!(j["force_platforms"][0]["channels"][5], 6);
    assert!(f.parameters_json()["FORCE_PLATFORM"]["CAL_MATRIX"]["dims"] == serde_json::json!([6, 6, 1]));
}
