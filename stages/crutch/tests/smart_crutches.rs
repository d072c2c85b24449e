//! The real Smart_Crutches logs (~20 Hz, blank cells) through the clock-offset estimation and
//! resampling path.

use std::path::{Path, PathBuf};

use gaitlab_crutch::*;
use gaitlab_mocap::loadcell::{read_loadcell_csv, LoadCellOptions};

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

fn opts() -> LoadCellOptions {
    LoadCellOptions {
        time_column: Some("AlignedTime(s)".into()),
        ignore_columns: vec!["Command".into()],
        ..Default::default()
    }
}

#[test]
fn smart_crutch_force_channels_through_clock_and_resampling() {
    let Some(d) = data_dir() else { return };
    let dir = d.join("crutch/Smart_Crutches");
    let c1 = read_loadcell_csv(dir.join("crutch1_COM10_20251105_004706.csv"), &opts()).unwrap();
    let c2 = read_loadcell_csv(dir.join("crutch2_COM12_20251105_004706.csv"), &opts()).unwrap();
    let (t1, t2) = (c1.to_table(), c2.to_table());
    let f1 = t1.get("Force").expect("Force channel");
    println!(
        "crutch1: {} samples at {:.1} Hz, {} blank cells; crutch2: {} samples",
        c1.n_samples(),
        c1.rate_hz,
        c1.blank_cells,
        c2.n_samples()
    );

    // reference: crutch1 |Force| on a uniform 100 Hz "marker" grid, shifted by a known 0.37 s
    let shift = 0.37;
    let rate = 100.0;
    let t_end = c1.time_s.last().unwrap() + shift;
    let grid: Vec<f64> = (0..((t_end - shift) * rate) as usize)
        .map(|i| shift + i as f64 / rate)
        .collect();
    let r = resample_channels(&t1, &["Force".to_string()], shift, &grid, 4).unwrap();
    let reference: Vec<f64> = r[0].iter().map(|x| x.abs()).collect();
    let co = estimate_clock_offset(grid[0], rate, &reference, &c1.time_s, &[f1], &ClockConfig::default()).unwrap();
    println!(
        "crutch1 vs itself shifted {shift} s: offset {:.4} s, correlation {:.3}",
        co.offset_s, co.correlation
    );
    assert!((co.offset_s - shift).abs() < 1.0 / rate, "{co:?}");

    // crutch2 against crutch1 (two loggers, two crutches): a result or a clear error, no panic
    let f2 = t2.get("Force").expect("Force channel");
    match estimate_clock_offset(grid[0], rate, &reference, &c2.time_s, &[f2], &ClockConfig::default()) {
        Ok(co2) => println!(
            "crutch2 vs crutch1 reference: offset {:.4} s (corr {:.3})",
            co2.offset_s, co2.correlation
        ),
        Err(e) => {
            let m = e.to_string();
            println!("crutch2 vs crutch1 reference: {m}");
            assert!(m.starts_with("clock offset:"), "{m}");
        }
    }
    // resampling every channel of crutch2 onto the grid: finite inside the recording
    let labels: Vec<String> = c2.labels.clone();
    let out = resample_channels(&t2, &labels, 0.0, &grid, 4).unwrap();
    let i = labels.iter().position(|l| l == "Force").unwrap();
    let n_fin = out[i].iter().filter(|x| x.is_finite()).count();
    println!("crutch2 Force on the 100 Hz grid: {n_fin} of {} finite", grid.len());
    assert!(n_fin > grid.len() / 2);
    // the combined log (both crutches, blank cells where one logger had no sample)
    // (this file's AlignedTime(s) steps back at line 995: the reader refuses it with a clear
    // error naming the line; if it ever reads, its forces must go through the same path)
    match read_loadcell_csv(
        dir.join("combined_both_crutches_20251105_004706.csv"),
        &LoadCellOptions {
            ignore_columns: vec![],
            ..opts()
        },
    ) {
        Err(e) => {
            let m = e.to_string();
            println!("combined: {m}");
            assert!(m.contains("does not increase"), "{m}");
        }
        Ok(cb) => {
            let tb = cb.to_table();
            let fb: Vec<&[f64]> = ["Crutch1_Force", "Crutch2_Force"]
                .iter()
                .map(|l| tb.get(l).expect(l))
                .collect();
            let _ = estimate_clock_offset(grid[0], rate, &reference, &cb.time_s, &fb, &ClockConfig::default());
            resample_channels(&tb, &["Crutch1_Force".into(), "Crutch2_Force".into()], 0.0, &grid, 4).unwrap();
        }
    }
    // a missing channel is a clear error
    let e = resample_channels(&t2, &["ch9".to_string()], 0.0, &grid, 4)
        .unwrap_err()
        .to_string();
    assert!(e.contains("no channel 'ch9'") && e.contains("Force"), "{e}");
}
