//! OpenSim TRC / MOT / STO against the real files in `shared/data` (values hard-coded below
//! were read by eye from the files), round trips, CRLF, and error messages.

use std::path::{Path, PathBuf};

use gaitlab_opensim::storage::*;
use gaitlab_opensim::trc::*;
use gaitlab_opensim::IoError;
use gaitlab_table::Table;

/// `shared/data`, or `None` (with a notice) when absent; with `CI` set, absence fails.
fn data_dir() -> Option<PathBuf> {
    let d = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data");
    if d.is_dir() {
        return Some(d);
    }
    if std::env::var_os("CI").is_some() {
        panic!("test data missing: {} (CI is set, so this is a failure)", d.display());
    }
    eprintln!("NOTICE: {} not found; skipping this data test", d.display());
    None
}

fn tmp(name: &str) -> PathBuf {
    let d = Path::new(env!("CARGO_TARGET_TMPDIR")).join("gaitlab-opensim-opensim_io");
    std::fs::create_dir_all(&d).unwrap();
    d.join(name)
}

fn close(a: f64, b: f64, tol: f64) -> bool {
    (a - b).abs() <= tol
}

fn assert_p(p: [f64; 3], q: [f64; 3], tol: f64) {
    for k in 0..3 {
        assert!(close(p[k], q[k], tol), "{p:?} vs {q:?}");
    }
}

/// Copy `src` to a temp file with CRLF line endings (the shared copies of OpenSim's
/// `*_CRLF_line_ending.*` files were checked out with LF).
fn crlf_copy(src: &Path, name: &str) -> PathBuf {
    let text = std::fs::read_to_string(src)
        .unwrap()
        .replace("\r\n", "\n")
        .replace('\n', "\r\n");
    let p = tmp(name);
    std::fs::write(&p, text).unwrap();
    p
}

fn tables_equal(a: &Table, b: &Table) {
    assert_eq!(a.names(), b.names());
    for ((n, x), (_, y)) in a.columns().zip(b.columns()) {
        for (i, (u, v)) in x.iter().zip(y).enumerate() {
            assert!(
                u.to_bits() == v.to_bits() || (u.is_nan() && v.is_nan()),
                "{n}[{i}]: {u} vs {v}"
            );
        }
    }
}

#[test]
fn trc_subject01_walk1_values() {
    let Some(d) = data_dir() else { return };
    let p = d.join("opensim-models/Pipelines/Gait2354_Simbody/subject01_walk1.trc");
    let trc = read_trc_file(&p).unwrap();
    assert_eq!(trc.name, "subject01_walk1.trc");
    assert_eq!(
        (trc.data_rate_hz, trc.camera_rate_hz, trc.orig_data_rate_hz),
        (60.0, 60.0, 60.0)
    );
    assert_eq!(trc.units, LengthUnit::Mm);
    assert_eq!((trc.orig_data_start_frame, trc.orig_num_frames), (1, 151));
    let md = &trc.markers;
    assert_eq!((md.n_frames, md.labels.len()), (151, 41));
    assert_eq!(md.labels[0], "R.ASIS");
    assert_eq!(md.labels[2], "V.Sacral");
    assert_eq!(md.labels[40], "Top.Head");
    assert_eq!(trc.frame_numbers[0], 1);
    assert_eq!(trc.frame_numbers[150], 151);
    // line 7 (line 6 is blank): "1  0.000000  617.247620  1055.275020  170.781980  639.606380 ..." (mm)
    assert_p(md.get(0, 0), [0.61724762, 1.05527502, 0.17078198], 1e-12);
    // line 8: frame 2 at 0.017 s (1/60 rounded to the ms); L.ASIS x = 641.236210 mm
    assert_eq!(trc.times_s[1], 0.017);
    assert!(close(md.get(1, 1)[0], 0.64123621, 1e-12));
    // line 10: frame 4 at 0.050000
    assert_eq!(trc.times_s[3], 0.05);
    // last line: "151  2.500000  597.613650 1045.068850 169.864320 ... 614.139710 1776.270510 23.298670"
    assert_eq!(trc.times_s[150], 2.5);
    assert_p(md.get(150, 0), [0.59761365, 1.04506885, 0.16986432], 1e-12);
    assert_p(md.get(150, 40), [0.61413971, 1.77627051, 0.02329867], 1e-12);
    assert!(md.xyz_m.iter().all(|p| p.iter().all(|v| v.is_finite())));
    assert_eq!(md.rate_hz, 60.0);
    assert_eq!(md.start_time_s, 0.0);

    // the table keeps the file's rounded times; MarkerData's nominal ones differ
    let t = read_trc_table(&p).unwrap();
    assert_eq!(t.n_cols(), 1 + 3 * 41);
    assert_eq!(t.get("time_s").unwrap()[1], 0.017);
    assert!((md.time_s(1) - 0.017).abs() > 3e-4);
    assert!(close(t.get("Top.Head.y").unwrap()[150], 1.77627051, 1e-12));
    assert_eq!(read_trc(&p).unwrap(), *md);
}

#[test]
fn trc_other_real_files_parse() {
    let Some(d) = data_dir() else { return };
    for (f, frames, markers) in [
        (
            "opensim-models/Pipelines/Gait2354_Simbody/subject01_static.trc",
            300,
            49,
        ),
        (
            "opensim-models/Pipelines/Rajagopal/ExpData/motion_capture_walk.trc",
            238,
            41,
        ),
        ("opensim-models/Pipelines/Rajagopal/ExpData/static_walk_1.trc", 287, 64),
        (
            "opensim-core/OpenSim/Tests/shared/gait10dof18musc_walk_CRLF_line_ending.trc",
            10,
            41,
        ),
    ] {
        let trc = read_trc_file(d.join(f)).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(
            (trc.markers.n_frames, trc.markers.labels.len()),
            (frames, markers),
            "{f}"
        );
    }
    // Rajagopal walk, line 3 has values separated by double tabs: "  100.0\t\t  100.0\t\t    238 ..."
    // line 7: "1  0.00000  -652.630  1529.542  -94.520  -629.159 ..."
    let trc = read_trc_file(d.join("opensim-models/Pipelines/Rajagopal/ExpData/motion_capture_walk.trc")).unwrap();
    assert_eq!(trc.data_rate_hz, 100.0);
    assert_p(trc.markers.get(0, 0), [-0.65263, 1.529542, -0.09452], 1e-12);
}

#[test]
fn trc_crlf_matches_lf() {
    let Some(d) = data_dir() else { return };
    let src = d.join("opensim-core/OpenSim/Tests/shared/gait10dof18musc_walk_CRLF_line_ending.trc");
    let lf = read_trc_file(&src).unwrap();
    let crlf = read_trc_file(crlf_copy(&src, "walk_crlf.trc")).unwrap();
    assert_eq!(lf, crlf);
    // last line: "10  0.150000  637.739260  1057.854370  144.716320 ..."
    assert_eq!(crlf.times_s[9], 0.15);
    assert_p(crlf.markers.get(9, 0), [0.63773926, 1.05785437, 0.14471632], 1e-12);
}

#[test]
fn trc_round_trip() {
    let Some(d) = data_dir() else { return };
    let trc = read_trc_file(d.join("opensim-models/Pipelines/Gait2354_Simbody/subject01_walk1.trc")).unwrap();
    let out = tmp("rt.trc");
    write_trc_file(&out, &trc).unwrap();
    let back = read_trc_file(&out).unwrap();
    assert_eq!(back.times_s, trc.times_s);
    assert_eq!(back.frame_numbers, trc.frame_numbers);
    assert_eq!(back.markers.labels, trc.markers.labels);
    assert_eq!(
        (back.data_rate_hz, back.units, back.orig_num_frames),
        (60.0, LengthUnit::Mm, 151)
    );
    for (a, b) in back.markers.xyz_m.iter().zip(&trc.markers.xyz_m) {
        assert_p(*a, *b, 1e-12); // the file's 6 decimals in mm are written back unchanged
    }
    // MarkerData writer in metres and centimetres: nominal times, 1 nm resolution
    for units in [LengthUnit::M, LengthUnit::Cm] {
        write_trc(&out, &trc.markers, units).unwrap();
        let b = read_trc_file(&out).unwrap();
        assert_eq!(b.units, units);
        assert_eq!(b.times_s, trc.markers.times_s());
        for (x, y) in b.markers.xyz_m.iter().zip(&trc.markers.xyz_m) {
            assert_p(*x, *y, 1.0e-9);
        }
    }
}

const SMALL_TRC: &str = "PathFileType\t4\t(X/Y/Z)\tsmall.trc\n\
DataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits\tOrigDataRate\tOrigDataStartFrame\tOrigNumFrames\n\
100\t100\t3\t2\tcm\t100\t1\t3\n\
Frame#\tTime\tRHEE\t\t\tLHEE\t\t\n\
\t\tX1\tY1\tZ1\tX2\tY2\tZ2\n\
1\t0.00\t1\t2\t3\t4\t5\t6\n\
2\t0.01\t\t\t\t4.5\t5.5\t6.5\n\
3\t0.02\t1.2\t2.2\t3.2\t\t\t\n";

#[test]
fn trc_blank_cells_spaces_and_nan_round_trip() {
    let p = tmp("small.trc");
    std::fs::write(&p, SMALL_TRC).unwrap();
    let trc = read_trc_file(&p).unwrap();
    assert_eq!(trc.units, LengthUnit::Cm);
    assert_p(trc.markers.get(0, 1), [0.04, 0.05, 0.06], 1e-15);
    assert!(trc.markers.get(1, 0).iter().all(|v| v.is_nan()));
    assert!(trc.markers.get(2, 1).iter().all(|v| v.is_nan()));
    assert_p(trc.markers.get(2, 0), [0.012, 0.022, 0.032], 1e-15);

    // space-separated, "NaN" tokens
    let spaced = "PathFileType 4 (X/Y/Z) small.trc\n\
DataRate CameraRate NumFrames NumMarkers Units OrigDataRate OrigDataStartFrame OrigNumFrames\n\
100 100 3 2 cm 100 1 3\n\
Frame# Time RHEE LHEE\n\
   X1 Y1 Z1 X2 Y2 Z2\n\
1 0.00 1 2 3 4 5 6\n\
2 0.01 NaN NaN NaN 4.5 5.5 6.5\n\
3 0.02 1.2 2.2 3.2 nan nan nan\n";
    let ps = tmp("small_spaces.trc");
    std::fs::write(&ps, spaced).unwrap();
    let s = read_trc_file(&ps).unwrap_or_else(|e| panic!("{e}\n{spaced}"));
    assert_eq!(s.markers.labels, ["RHEE", "LHEE"]);
    assert!(s.markers.get(1, 0)[0].is_nan());
    assert_p(s.markers.get(2, 0), [0.012, 0.022, 0.032], 1e-15);

    // NaN written as blank cells and read back as NaN
    let out = tmp("small_rt.trc");
    write_trc_file(&out, &trc).unwrap();
    let back = read_trc_file(&out).unwrap();
    assert!(back.markers.get(1, 0)[2].is_nan());
    assert_eq!(back.times_s, [0.0, 0.01, 0.02]);
}

#[test]
fn trc_missing_marker_column_is_a_clear_error() {
    // a data row lacking the last marker's three cells
    let bad = SMALL_TRC.replace("3\t0.02\t1.2\t2.2\t3.2\t\t\t\n", "3\t0.02\t1.2\t2.2\t3.2\n");
    let p = tmp("missing_col.trc");
    std::fs::write(&p, bad).unwrap();
    let e = read_trc(&p).unwrap_err().to_string();
    assert!(e.contains("missing_col.trc:8:"), "{e}");
    assert!(e.contains("marker column for 'LHEE' missing"), "{e}");

    // the X/Y/Z sub-header lacking the last triplet
    let bad = SMALL_TRC.replace("\tX2\tY2\tZ2\n", "\n");
    std::fs::write(&p, bad).unwrap();
    let e = read_trc(&p).unwrap_err();
    assert!(matches!(e, IoError::Parse { line: 5, .. }), "{e}");
    assert!(e.to_string().contains("'LHEE'"), "{e}");

    // a real file with one cell removed from line 15 (frame 9): the last marker is short
    let Some(d) = data_dir() else { return };
    let src = std::fs::read_to_string(d.join("opensim-models/Pipelines/Gait2354_Simbody/subject01_walk1.trc")).unwrap();
    let mut lines: Vec<String> = src.lines().map(String::from).collect();
    let mut cells: Vec<&str> = lines[14].split('\t').collect();
    cells.truncate(cells.len() - 2); // drop the trailing blank and Top.Head's z
    lines[14] = cells.join("\t");
    std::fs::write(&p, lines.join("\n")).unwrap();
    let e = read_trc(&p).unwrap_err().to_string();
    assert!(
        e.contains(":15:") && e.contains("'Top.Head'") && e.contains("124 columns"),
        "{e}"
    );

    // other header errors
    std::fs::write(&p, SMALL_TRC.replace("\tcm\t", "\tfurlong\t")).unwrap();
    assert!(read_trc(&p).unwrap_err().to_string().contains("Units='furlong'"));
    std::fs::write(&p, SMALL_TRC.replace("100\t100\t3\t2", "100\t100\t4\t2")).unwrap();
    assert!(read_trc(&p).unwrap_err().to_string().contains("NumFrames=4"));
    std::fs::write(&p, SMALL_TRC.replace("4.5\t5.5", "4.5\tabc")).unwrap();
    let e = read_trc(&p).unwrap_err().to_string();
    assert!(e.contains(":7:") && e.contains("LHEE.y") && e.contains("'abc'"), "{e}");
    let e = read_trc(tmp("does_not_exist.trc")).unwrap_err();
    assert!(matches!(e, IoError::Io { .. }) && e.to_string().contains("does_not_exist.trc"));
}

#[test]
fn mot_grf_values() {
    let Some(d) = data_dir() else { return };
    let st = read_storage(d.join("opensim-models/Pipelines/Gait2354_Simbody/subject01_walk1_grf.mot")).unwrap();
    assert_eq!(st.name, "subject01_walk1_grf.mot");
    assert_eq!(st.in_degrees, Some(true));
    assert_eq!(st.header_value("version"), Some("1")); // "version=1\t\t\t..." trailing tabs trimmed
    assert_eq!(st.header_value("nRows"), Some("1501"));
    let t = &st.table;
    assert_eq!((t.n_rows(), t.n_cols()), (1501, 19));
    assert_eq!(t.names()[0], "time_s");
    assert_eq!(t.names()[1], "ground_force_vx");
    assert_eq!(t.names()[18], "1_ground_torque_z");
    // line 8: "0  101.5119767  745.4661142  -47.44870554 ..."; line 9 starts "0.0017"
    assert_eq!(t.get("ground_force_vy").unwrap()[0], 745.4661142);
    assert_eq!(t.get("time_s").unwrap()[1], 0.0017);
    // last line: "2.5  121.2435375  726.293838  -28.6511314 ... 0.99444594"
    assert_eq!(t.get("time_s").unwrap()[1500], 2.5);
    assert_eq!(t.get("ground_force_vx").unwrap()[1500], 121.2435375);
    assert_eq!(t.get("1_ground_torque_z").unwrap()[1500], 0.99444594);
}

#[test]
fn sto_reference_values() {
    let Some(d) = data_dir() else { return };
    let r = d.join("opensim-reference/gait2354_subject01");
    let ik = read_storage(r.join("subject01_walk1_ik.mot")).unwrap();
    assert_eq!(ik.name, "Coordinates");
    assert_eq!(ik.in_degrees, Some(true));
    assert!(ik
        .header
        .iter()
        .any(|(k, v)| k.is_empty() && v.starts_with("Units are S.I. units")));
    assert_eq!((ik.table.n_rows(), ik.table.n_cols()), (73, 24));
    // line 12: "0.40000000  4.81695379 ... " knee_angle_r (column 11) = -55.18742822
    assert_eq!(ik.table.get("knee_angle_r").unwrap()[0], -55.18742822);
    assert_eq!(ik.table.get("time_s").unwrap()[0], 0.4);

    let id = read_storage(r.join("id_own_chain.sto")).unwrap();
    assert_eq!(id.name, "Inverse Dynamics Generalized Forces");
    assert_eq!(id.in_degrees, Some(false));
    // line 8: "0.39200000  8.60636845 ..." ; last line: "1.59200000  -10.33454757 ... 0.04393263"
    assert_eq!(id.table.get("pelvis_tilt_moment").unwrap()[0], 8.60636845);
    assert_eq!(id.table.get("time_s").unwrap()[75], 1.592);
    assert_eq!(id.table.get("mtp_angle_l_moment").unwrap()[75], 0.04393263);

    let raj = read_storage(d.join("opensim-reference/rajagopal_walk/id_walk.sto")).unwrap();
    // last line: "1.80000000  -11.39027497 ..."
    assert_eq!(raj.table.n_rows(), 136);
    assert_eq!(raj.table.get("pelvis_tilt_moment").unwrap()[135], -11.39027497);
}

#[test]
fn mot_crlf() {
    let Some(d) = data_dir() else { return };
    let src = d.join("opensim-core/OpenSim/Tests/shared/gait10dof18musc_ik_CRLF_line_ending.mot");
    let lf = read_storage(&src).unwrap();
    let crlf = read_storage(crlf_copy(&src, "ik_crlf.mot")).unwrap();
    assert_eq!(lf, crlf);
    // last line: "0.23333333  10.x ... knee_angle_r -62.71873112"
    assert_eq!((crlf.table.n_rows(), crlf.table.n_cols()), (15, 11));
    assert_eq!(crlf.table.get("time_s").unwrap()[14], 0.23333333);
    assert_eq!(crlf.table.get("knee_angle_r").unwrap()[14], -62.71873112);
}

#[test]
fn storage_round_trips_of_real_files() {
    let Some(d) = data_dir() else { return };
    let files = [
        "opensim-models/Pipelines/Gait2354_Simbody/subject01_walk1_grf.mot",
        "opensim-models/Pipelines/Gait2354_Simbody/subject01_walk1_ik.mot",
        "opensim-models/Pipelines/Gait2354_Simbody/OutputReference/ResultsInverseDynamics/inverse_dynamics.sto",
        "opensim-models/Pipelines/Gait2354_Simbody/OutputReference/ResultsRRA/subject01_walk1_RRA_Kinematics_q.sto",
        "opensim-reference/gait2354_subject01/subject01_walk1_ik.mot",
        "opensim-reference/gait2354_subject01/id_own_chain.sto",
        "opensim-reference/gait2354_subject01/subject01_ik_marker_errors.sto",
        "opensim-reference/gait2354_subject01/subject01_static_output.mot",
        "opensim-reference/rajagopal_walk/ik_output_walk.mot",
        "opensim-reference/rajagopal_walk/id_walk.sto",
        "opensim-core/OpenSim/Tests/shared/gait10dof18musc_ik_CRLF_line_ending.mot",
    ];
    for f in files {
        let st = read_storage(d.join(f)).unwrap_or_else(|e| panic!("{e}"));
        let out = tmp("rt.sto");
        write_storage(&out, &st).unwrap();
        let back = read_storage(&out).unwrap_or_else(|e| panic!("{f}: {e}"));
        assert_eq!(back.name, st.name, "{f}");
        assert_eq!(back.header, st.header, "{f}");
        assert_eq!(back.in_degrees, st.in_degrees, "{f}");
        tables_equal(&back.table, &st.table); // shortest round-trip repr: bit-identical
    }
}

#[test]
fn storage_4x_layout_new_and_errors() {
    // OpenSim 4.x TimeSeriesTable layout: no name line, no nRows/nColumns
    let p = tmp("v4.sto");
    std::fs::write(&p, "DataType=double\r\nversion=3\r\nOpenSimVersion=4.5\r\nendheader\r\ntime\ta\tb\r\n0\t1\t2\r\n0.01\tNaN\t-3.5e-7\r\n").unwrap();
    let st = read_storage(&p).unwrap();
    assert_eq!(st.name, "");
    assert_eq!(st.in_degrees, None);
    assert_eq!(st.header_value("OpenSimVersion"), Some("4.5"));
    assert_eq!(st.table.names(), ["time_s", "a", "b"]);
    assert!(st.table.get("a").unwrap()[1].is_nan());
    assert_eq!(st.table.get("b").unwrap()[1], -3.5e-7);
    write_storage(&p, &st).unwrap();
    let text = std::fs::read_to_string(&p).unwrap();
    assert!(
        !text.contains("nRows") && text.starts_with("DataType=double\nversion=3\n"),
        "{text}"
    );
    assert_eq!(read_storage(&p).unwrap().header, st.header);

    // a new storage: classic header; time written first whatever its position
    let t = Table::new()
        .with("x", vec![1.0, 2.0])
        .unwrap()
        .with("time_s", vec![0.0, 0.1])
        .unwrap();
    let st = Storage::new("made", Some(false), t);
    write_storage(&p, &st).unwrap();
    let text = std::fs::read_to_string(&p).unwrap();
    assert!(
        text.starts_with("made\nversion=1\nnRows=2\nnColumns=2\ninDegrees=no\nendheader\ntime\tx\n0\t1\n0.1\t2\n"),
        "{text}"
    );
    let back = read_storage(&p).unwrap();
    assert_eq!(back.table.names(), ["time_s", "x"]);
    assert_eq!(back.in_degrees, Some(false));

    // errors name the file, the line and what is wrong
    let hdr = "name\nversion=1\nnRows=2\nnColumns=3\ninDegrees=no\nendheader\ntime\ta\tb\n";
    let cases = [
        (
            format!("{hdr}0\t1\t2\n0.1\t1\n"),
            ":9:",
            "row 2 has 2 columns, header has 3",
        ),
        (
            format!("{hdr}0\t1\t2\n0.1\t1\tx\n"),
            ":9:",
            "column 3 ('b'): cannot parse 'x'",
        ),
        (format!("{hdr}0\t1\t2\n"), "", "nRows=2 but the file has 1 data rows"),
        (
            hdr.replace("nColumns=3", "nColumns=4"),
            ":7:",
            "nColumns=4 but 3 column labels",
        ),
        (
            hdr.replace("inDegrees=no", "inDegrees=maybe"),
            ":5:",
            "inDegrees='maybe'",
        ),
        (hdr.replace("endheader\n", ""), "", "no 'endheader'"),
        (hdr.replace("time\t", "frame\t"), ":7:", "expected 'time'"),
        (hdr.replace("time\ta\tb", "time\ta\ta"), ":7:", "'a' appears twice"),
    ];
    for (text, line, what) in cases {
        std::fs::write(&p, text).unwrap();
        let e = read_storage(&p).unwrap_err().to_string();
        assert!(e.contains("v4.sto") && e.contains(line) && e.contains(what), "{e}");
    }
    std::fs::write(&p, "DataType=Vec3\nversion=3\nendheader\ntime\tm\n").unwrap();
    assert!(matches!(read_storage(&p), Err(IoError::Unsupported { .. })));

    let bad = Storage::new("x", None, Table::new().with("a", vec![1.0]).unwrap());
    assert!(write_storage(&p, &bad).unwrap_err().to_string().contains("no 'time_s'"));
}
