//! Crutch load-cell CSV: the gaitlab layout, options, errors, and the real Smart_Crutches logs.

use std::path::{Path, PathBuf};
use std::time::Instant;

use gaitlab_mocap::loadcell::*;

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

fn tmp(name: &str, text: &str) -> PathBuf {
    let d = Path::new(env!("CARGO_TARGET_TMPDIR")).join("gaitlab-mocap-loadcell");
    std::fs::create_dir_all(&d).unwrap();
    let p = d.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

fn synthetic() -> LoadCellData {
    let n = 160; // 2 s at 80 Hz
    let time_s: Vec<f64> = (0..n).map(|i| 0.25 + i as f64 / 80.0).collect();
    let mut labels = Vec::new();
    let mut channels = Vec::new();
    for side in ["r_crutch", "l_crutch"] {
        for ch in 1..=3 {
            labels.push(format!("{side}.ch{ch}"));
            channels.push(time_s.iter().map(|t| (t * ch as f64).sin() / 3.0).collect::<Vec<f64>>());
        }
    }
    channels[1][7] = f64::NAN;
    channels[4][100] = f64::NAN;
    LoadCellData {
        rate_hz: 80.0,
        time_s,
        labels,
        channels,
        units: Some("V".into()),
        meta: vec![
            ("rate_hz".into(), "80".into()),
            ("units".into(), "V".into()),
            ("logger".into(), "bench rig 2".into()),
        ],
        blank_cells: 2,
    }
}

#[test]
fn gaitlab_layout_round_trip() {
    let lc = synthetic();
    let p = tmp("rt.csv", "");
    write_loadcell_csv(&p, &lc).unwrap();
    let text = std::fs::read_to_string(&p).unwrap();
    assert!(text.starts_with("# rate_hz=80\n# units=V\n# logger=bench rig 2\ntime_s,r_crutch.ch1,r_crutch.ch2,r_crutch.ch3,l_crutch.ch1,"), "{text}");
    let back = read_loadcell_csv(&p, &LoadCellOptions::default()).unwrap();
    assert_eq!(back.rate_hz, 80.0);
    assert_eq!(back.units.as_deref(), Some("V"));
    assert_eq!(back.blank_cells, 2);
    assert_eq!(back.labels, lc.labels);
    assert_eq!(back.time_s, lc.time_s);
    for (a, b) in back.channels.iter().zip(&lc.channels) {
        for (u, v) in a.iter().zip(b) {
            assert!(u == v || (u.is_nan() && v.is_nan()));
        }
    }
    assert_eq!(back.meta, lc.meta);
    let t = back.to_table();
    assert_eq!(t.names()[0], "time_s");
    assert_eq!(t.n_cols(), 7);

    // scale applies to channels, not to time
    let s = read_loadcell_csv(
        &p,
        &LoadCellOptions {
            scale: 250.0,
            ..Default::default()
        },
    )
    .unwrap();
    assert_eq!(s.time_s, lc.time_s);
    assert!((s.channel("l_crutch.ch3").unwrap()[5] - 250.0 * lc.channels[5][5]).abs() < 1e-12);
}

#[test]
fn options_comments_crlf_and_errors() {
    // no time column: times from the '# rate_hz' comment; CRLF; blank cells; comments anywhere
    let p = tmp("norate.csv", "# rate_hz=80\r\n# units=mV\r\n# free text comment\r\nr.ch1,r.ch2\r\n1,2\r\n,4\r\n# late comment\r\n5, 6 \r\n\r\n");
    let lc = read_loadcell_csv(&p, &LoadCellOptions::default()).unwrap();
    assert_eq!(lc.time_s, [0.0, 1.0 / 80.0, 2.0 / 80.0]);
    assert_eq!(lc.units.as_deref(), Some("mV"));
    assert_eq!(lc.blank_cells, 1);
    assert!(lc.channels[0][1].is_nan());
    assert_eq!(lc.channels[1], [2.0, 4.0, 6.0]);
    // the option overrides the comment
    let o = read_loadcell_csv(
        &p,
        &LoadCellOptions {
            rate_hz: Some(100.0),
            ..Default::default()
        },
    )
    .unwrap();
    assert_eq!((o.rate_hz, o.time_s[2]), (100.0, 0.02));

    // time column present, no rate anywhere: 1 / median step
    let p = tmp("t.csv", "time_s,a.ch1\n0,1\n0.0125,1\n0.025,1\n0.04,1\n0.05,1\n");
    let lc = read_loadcell_csv(&p, &LoadCellOptions::default()).unwrap();
    assert!((lc.rate_hz - 80.0).abs() < 1e-9);

    let err = |name: &str, text: &str, opts: LoadCellOptions| {
        read_loadcell_csv(tmp(name, text), &opts).unwrap_err().to_string()
    };
    let e = err("txt.csv", "time_s,a\n0,1\n0.1,abc\n", LoadCellOptions::default());
    assert!(
        e.contains("txt.csv:3:") && e.contains("column 2 ('a')") && e.contains("'abc'"),
        "{e}"
    );
    let e = err("cells.csv", "time_s,a\n0,1\n0.1,1,2\n", LoadCellOptions::default());
    assert!(e.contains(":3:") && e.contains("3 cells, header has 2"), "{e}");
    let e = err("mono.csv", "time_s,a\n0,1\n0.1,1\n0.1,1\n", LoadCellOptions::default());
    assert!(e.contains(":4:") && e.contains("does not increase"), "{e}");
    let e = err("blank_t.csv", "time_s,a\n0,1\n,1\n", LoadCellOptions::default());
    assert!(e.contains(":3:") && e.contains("time is blank"), "{e}");
    let e = err("norate2.csv", "a,b\n1,2\n", LoadCellOptions::default());
    assert!(e.contains("no time column") && e.contains("rate_hz"), "{e}");
    let e = err(
        "tc.csv",
        "a,b\n1,2\n",
        LoadCellOptions {
            time_column: Some("t".into()),
            ..Default::default()
        },
    );
    assert!(e.contains(":1:") && e.contains("time column 't'"), "{e}");
    let e = err("dup.csv", "time_s,a,a\n0,1,2\n", LoadCellOptions::default());
    assert!(e.contains("'a' appears twice"), "{e}");
    let e = err("badrate.csv", "# rate_hz=fast\na\n1\n", LoadCellOptions::default());
    assert!(e.contains("rate_hz='fast'"), "{e}");
    let e = err(
        "neg.csv",
        "a\n1\n",
        LoadCellOptions {
            rate_hz: Some(-5.0),
            ..Default::default()
        },
    );
    assert!(e.contains("rate_hz = -5"), "{e}");
    let e = err("empty.csv", "# only comments\n", LoadCellOptions::default());
    assert!(e.contains("no header row"), "{e}");

    // writer refuses labels that would break the layout
    let mut lc = synthetic();
    lc.labels[0] = "r,crutch".into();
    let e = write_loadcell_csv(tmp("w.csv", ""), &lc).unwrap_err().to_string();
    assert!(e.contains("r,crutch"), "{e}");
}

#[test]
fn resample_onto_marker_clock() {
    // 80 Hz logger, clock 0.137 s behind the marker clock, resampled onto 100 Hz marker times
    let p = |t: f64| 2.0 + t - 0.5 * t * t + 0.1 * t * t * t; // a cubic: the spline is exact
    let offset = 0.137;
    let time_s: Vec<f64> = (0..200).map(|i| i as f64 / 80.0).collect();
    let lc = LoadCellData {
        rate_hz: 80.0,
        channels: vec![time_s.iter().map(|&t| p(t + offset)).collect()],
        labels: vec!["r_crutch.ch1".into()],
        time_s,
        ..Default::default()
    };
    let t_dst: Vec<f64> = (0..260).map(|i| i as f64 / 100.0).collect();
    for cubic in [true, false] {
        let t = lc.resample_onto(&t_dst, offset, cubic).unwrap();
        assert_eq!(t.get("time_s").unwrap(), &t_dst[..]);
        let y = t.get("r_crutch.ch1").unwrap();
        for (i, &tm) in t_dst.iter().enumerate() {
            if tm < offset || tm > offset + 199.0 / 80.0 {
                assert!(y[i].is_nan(), "t={tm}");
            } else {
                let tol = if cubic { 1e-12 } else { 1e-4 };
                assert!(
                    (y[i] - p(tm)).abs() < tol,
                    "cubic={cubic} t={tm}: {} vs {}",
                    y[i],
                    p(tm)
                );
            }
        }
    }
}

#[test]
fn smart_crutches_real_logs() {
    let Some(d) = data_dir() else { return };
    let dir = d.join("crutch/Smart_Crutches");
    let c1 = dir.join("crutch1_COM10_20251105_004706.csv");
    // header: "Timestamp(ms),AlignedTime(s),Force,Qw,Qx,Qy,Qz,Command"; Command is the text "S"
    let e = read_loadcell_csv(
        &c1,
        &LoadCellOptions {
            time_column: Some("AlignedTime(s)".into()),
            ..Default::default()
        },
    )
    .unwrap_err()
    .to_string();
    assert!(
        e.contains("crutch1_COM10_20251105_004706.csv:2:") && e.contains("column 8 ('Command')") && e.contains("'S'"),
        "{e}"
    );
    // no time_s column and no rate: a clear error listing the header
    let e = read_loadcell_csv(&c1, &LoadCellOptions::default())
        .unwrap_err()
        .to_string();
    assert!(e.contains("no time column") && e.contains("AlignedTime(s)"), "{e}");

    let opts = LoadCellOptions {
        time_column: Some("AlignedTime(s)".into()),
        ignore_columns: vec!["Command".into()],
        ..Default::default()
    };
    let lc = read_loadcell_csv(&c1, &opts).unwrap();
    assert_eq!(lc.labels, ["Timestamp(ms)", "Force", "Qw", "Qx", "Qy", "Qz"]);
    assert_eq!(lc.n_samples(), 993);
    assert_eq!(lc.blank_cells, 0);
    assert!((lc.rate_hz - 20.0).abs() < 1e-6, "median step 0.05 s: {}", lc.rate_hz);
    // line 4: "24178,0.108,-231.8,0.999,-0.003,0.007,0.001,S"
    assert_eq!(lc.time_s[2], 0.108);
    assert_eq!(lc.channel("Force").unwrap()[2], -231.8);
    assert_eq!(lc.channel("Timestamp(ms)").unwrap()[2], 24178.0);
    // last line: "75216,51.146,-219.01,0.71,-0.282,0.485,0.424,S"
    assert_eq!(lc.time_s[992], 51.146);
    assert_eq!(lc.channel("Qz").unwrap()[992], 0.424);

    let c2 = read_loadcell_csv(dir.join("crutch2_COM12_20251105_004706.csv"), &opts).unwrap();
    // line 3: "26996,0.05,102.45,..."
    assert_eq!((c2.n_samples(), c2.channel("Force").unwrap()[1]), (1031, 102.45));

    // the combined file: its AlignedTime(s) jumps back at line 995 (50.88 after 50.988: the
    // crutch-2-only tail was appended), so it cannot serve as a time column...
    let comb = dir.join("combined_both_crutches_20251105_004706.csv");
    let e = read_loadcell_csv(
        &comb,
        &LoadCellOptions {
            time_column: Some("AlignedTime(s)".into()),
            ..Default::default()
        },
    )
    .unwrap_err()
    .to_string();
    assert!(
        e.contains(":995:") && e.contains("does not increase (50.88 after 50.988)"),
        "{e}"
    );
    // ...but it reads as plain channels with a nominal rate; blank cells become NaN
    let lc = read_loadcell_csv(
        &comb,
        &LoadCellOptions {
            rate_hz: Some(20.0),
            ..Default::default()
        },
    )
    .unwrap();
    assert_eq!(lc.n_samples(), 1031);
    assert_eq!(lc.labels.len(), 13);
    assert_eq!(lc.blank_cells, 228); // 38 rows (lines 995–1032) x 6 empty crutch-1 cells
                                     // line 995: "50.88,,,,,,,77826,132.89,..."
    assert!(lc.channel("Crutch1_Force").unwrap()[993].is_nan());
    assert_eq!(lc.channel("Crutch2_Force").unwrap()[993], 132.89);
    assert_eq!(lc.channel("AlignedTime(s)").unwrap()[993], 50.88);
}

#[test]
fn hdf5_is_reported_unsupported() {
    let Some(d) = data_dir() else { return };
    let e = read_loadcell_csv(
        d.join("crutch/instrumented_crutches_mads/acq_0001.h5"),
        &LoadCellOptions::default(),
    )
    .unwrap_err();
    assert!(matches!(e, IoError::Unsupported { .. }), "{e}");
    assert!(
        e.to_string().contains("acq_0001.h5") && e.to_string().contains("HDF5"),
        "{e}"
    );
    // detected by signature too, whatever the extension
    let p = tmp("disguised.csv", "\u{89}HDF");
    std::fs::write(&p, b"\x89HDF\r\n\x1a\n\0\0\0\0").unwrap();
    assert!(matches!(
        read_loadcell_csv(&p, &LoadCellOptions::default()),
        Err(IoError::Unsupported { .. })
    ));
}

/// A CSV of 100000 columns: the duplicate-label check compared every label with every other
/// (quadratic: minutes), which fuzzing's 1 s per input flags.
#[test]
fn a_csv_of_100000_columns_reads_in_linear_time() {
    let n = 100_000;
    let header: Vec<String> = std::iter::once("time_s".to_string())
        .chain((1..=n).map(|k| format!("c{k}")))
        .collect();
    let text = format!(
        "{}\n0,{}\n1,{}\n",
        header.join(","),
        vec!["2"; n].join(","),
        vec!["3"; n].join(",")
    );
    let t0 = Instant::now();
    let d = parse_loadcell_csv(Path::new("wide.csv"), text.as_bytes(), &LoadCellOptions::default()).unwrap();
    let dt = t0.elapsed().as_secs_f64();
    eprintln!("{n} columns read in {dt:.3} s");
    assert_eq!((d.labels.len(), d.channel("c100000")), (n, Some(&[2.0, 3.0][..])));
    assert!(dt < 1.0, "{dt} s");
    let dup = format!("{},c9\n", header.join(","));
    let e = parse_loadcell_csv(Path::new("dup.csv"), dup.as_bytes(), &LoadCellOptions::default()).unwrap_err();
    assert_eq!(e.to_string(), "dup.csv:1: column label 'c9' appears twice");
}
