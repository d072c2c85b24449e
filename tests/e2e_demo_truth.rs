//! End-to-end against the generator's ground truth: what `sync` and `events` recover from the
//! demo's C3D and crutch files matches what the generator put in.

mod common;
use common::*;

use gaitlab_pipeline::engine::parquet_io;

#[test]
fn plate_forces_after_sync_match_the_truth() {
    for seed in [21, 22] {
        let (dir, s) = demo(seed);
        run_ok(&["run", s.to_str().unwrap()]);
        let plates = parquet_io::read(&show(&s, "sync/walk_normal", "forceplates.parquet")).unwrap();
        let truth = parquet_io::read(&dir.path().join("truth/walk_normal_foot_grf.parquet")).unwrap();
        let t_sync = plates.get("time_s").unwrap();
        let t_truth = truth.get("time_s").unwrap();
        assert_eq!(t_sync.len(), t_truth.len());
        // total vertical force on both plates vs the truth of the feet standing on them (the
        // plate tables hold the ground reaction on the subject, lab frame, z up)
        let fz: Vec<f64> = (0..t_sync.len())
            .map(|i| plates.get("fp1.fz").unwrap()[i] + plates.get("fp2.fz").unwrap()[i])
            .collect();
        let peak = fz.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        assert!(peak > 400.0, "plates saw {peak} N");
        // truth restricted to feet on plates: wherever the plates are loaded, the loaded foot's
        // vertical GRF equals the plate's load (the other foot is elsewhere)
        let lf = truth.get("left.fz").unwrap();
        let rf = truth.get("right.fz").unwrap();
        let (mut se, mut n) = (0.0, 0.0);
        for i in 0..fz.len() {
            if fz[i].abs() > 50.0 {
                // which foot: the one whose truth force best explains the plate
                let cand = [lf[i], rf[i], lf[i] + rf[i]];
                let e = cand.iter().map(|c| (fz[i] - c).abs()).fold(f64::INFINITY, f64::min);
                se += e * e;
                n += 1.0;
            }
        }
        let rms = (se / n).sqrt();
        // the 6 Hz zero-phase filter rounds the loading onset; the rest is plate noise
        assert!(
            rms / peak < 0.03,
            "seed {seed}: vertical force RMS error {rms:.1} N of peak {peak:.0} N"
        );
    }
}

#[test]
fn plate_events_are_within_one_frame_of_the_truth() {
    let (dir, s) = demo(23);
    run_ok(&["run", s.to_str().unwrap()]);
    let ev = read_json(&show(&s, "events/walk_normal", "events.json"));
    let truth = read_json(&dir.path().join("truth/walk_normal.json"));
    let plate_ev = plate_events_vs_truth(&ev, &truth);
    assert_eq!(plate_ev.len(), 4, "{ev}");
    for (e, nearest) in plate_ev {
        // threshold 20 N on a force rising from zero: the crossing lags the true contact by a
        // few ms; a marker frame is 10 ms
        assert!(nearest < 0.010, "{e}: {nearest} s from the truth");
    }
}

#[test]
fn crutch_channels_are_put_on_the_marker_clock() {
    let (dir, s) = demo(24);
    run_ok(&["run", s.to_str().unwrap()]);
    let lc = parquet_io::read(&show(&s, "sync/walk_crutch", "loadcell.parquet")).unwrap();
    let markers = parquet_io::read(&show(&s, "sync/walk_crutch", "markers.parquet")).unwrap();
    assert_eq!(lc.get("time_s").unwrap(), markers.get("time_s").unwrap());
    let truth: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("truth/walk_crutch.json")).unwrap()).unwrap();
    // The right crutch is loaded while the left foot swings, as a half-sine over the swing. A
    // zero-phase filter keeps a symmetric hump's peak where it was, so on the marker clock the
    // peak of its axial channel (ch3) must sit at the middle of each true left swing.
    let ch3 = lc.get("r_crutch.ch3").unwrap();
    let t = lc.get("time_s").unwrap();
    let ev = truth["events"].as_array().unwrap();
    let mut checked = 0;
    for (k, e) in ev.iter().enumerate() {
        if e["label"] != "Foot Off" || e["context"] != "Left" {
            continue;
        }
        let to = e["time_s"].as_f64().unwrap();
        let Some(fs) = ev[k..]
            .iter()
            .find(|x| x["label"] == "Foot Strike" && x["context"] == "Left")
        else {
            continue;
        };
        let fs = fs["time_s"].as_f64().unwrap();
        if to < 0.3 || fs > t[t.len() - 1] - 0.3 {
            continue;
        }
        let (i0, i1) = (
            t.iter().position(|&x| x >= to).unwrap(),
            t.iter().position(|&x| x >= fs).unwrap(),
        );
        let ipk = (i0..i1).max_by(|&a, &b| ch3[a].partial_cmp(&ch3[b]).unwrap()).unwrap();
        let mid = 0.5 * (to + fs);
        assert!(
            (t[ipk] - mid).abs() <= 0.0101,
            "peak at {} vs swing middle {mid}",
            t[ipk]
        );
        checked += 1;
    }
    assert!(checked >= 2, "{checked}");
}
