//! Butterworth design and zero-phase filtering, resampling, marker gaps.

use gaitlab_mocap::signal::*;
use gaitlab_mocap::MarkerData;

use std::f64::consts::PI;

#[test]
fn design_matches_analytic_bilinear_butterworth() {
    for order in 1..=8 {
        for (fc, fs) in [(6.0, 100.0), (10.0, 60.0), (20.0, 1000.0), (45.0, 100.0), (0.5, 2000.0)] {
            let d = Butterworth::lowpass(order, fc, fs).unwrap();
            assert_eq!(d.sections.len(), order.div_ceil(2));
            assert!((d.magnitude(0.0) - 1.0).abs() < 1e-12, "DC gain");
            assert!(
                (d.magnitude(fc) - std::f64::consts::FRAC_1_SQRT_2).abs() < 1e-9,
                "-3 dB at fc"
            );
            for i in 1..200 {
                let f = fs / 2.0 * i as f64 / 200.0;
                let (h, a) = (d.magnitude(f), d.analytic_magnitude(f));
                assert!((h - a).abs() < 1e-9, "N={order} fc={fc} fs={fs} f={f}: {h} vs {a}");
            }
            // zero at Nyquist: (1 + z^-1)^N
            assert!(d.magnitude(fs / 2.0) < 1e-6);
        }
    }
}

#[test]
fn design_rejects_bad_parameters() {
    let e = Butterworth::lowpass(4, 50.0, 100.0).unwrap_err();
    assert!(
        e.to_string().contains("cutoff_hz") && e.to_string().contains("Nyquist"),
        "{e}"
    );
    assert!(Butterworth::lowpass(4, 60.0, 100.0).is_err());
    assert!(Butterworth::lowpass(0, 6.0, 100.0)
        .unwrap_err()
        .to_string()
        .contains("order"));
    assert!(Butterworth::lowpass(9, 6.0, 100.0).is_err());
    assert!(Butterworth::lowpass(2, 0.0, 100.0).is_err());
    assert!(Butterworth::lowpass(2, f64::NAN, 100.0).is_err());
    assert!(Butterworth::lowpass(2, 6.0, -1.0)
        .unwrap_err()
        .to_string()
        .contains("rate_hz"));
}

fn sine(n: usize, f: f64, fs: f64, phase: f64) -> Vec<f64> {
    (0..n).map(|i| (2.0 * PI * f * i as f64 / fs + phase).sin()).collect()
}

#[test]
fn filtfilt_sine_gain_is_h_squared_and_phase_zero() {
    let fs = 100.0;
    let n = 2000;
    for order in [2, 3, 4] {
        let d = Butterworth::lowpass(order, 6.0, fs).unwrap();
        for f in [2.0, 5.0, 6.0, 8.0, 12.0] {
            let x = sine(n, f, fs, 0.3);
            let y = filtfilt(&x, &d);
            let g = d.analytic_magnitude(f).powi(2);
            // away from the edges, y = |H|^2 x sample by sample (same phase)
            for i in 300..n - 300 {
                assert!(
                    (y[i] - g * x[i]).abs() < 1e-3,
                    "N={order} f={f} i={i}: {} vs {}",
                    y[i],
                    g * x[i]
                );
            }
            // cross-correlation peaks at lag 0
            let xc = |lag: i64| -> f64 { (300..n - 300).map(|i| x[i] * y[(i as i64 + lag) as usize]).sum() };
            let best = (-5..=5).max_by(|a, b| xc(*a).total_cmp(&xc(*b))).unwrap();
            assert_eq!(best, 0, "N={order} f={f}");
        }
    }
}

#[test]
fn filtfilt_step_is_antisymmetric_and_constant_is_exact() {
    let d = Butterworth::lowpass(4, 6.0, 100.0).unwrap();
    let n = 600;
    let m = 300; // x[i] = 1 for i >= m: the step lies between samples m-1 and m
    let x: Vec<f64> = (0..n).map(|i| if i >= m { 1.0 } else { 0.0 }).collect();
    let y = filtfilt(&x, &d);
    for j in 0..200 {
        let s = y[m + j] + y[m - 1 - j];
        assert!((s - 1.0).abs() < 1e-9, "j={j}: {} + {} = {s}", y[m + j], y[m - 1 - j]);
    }
    // no edge transient on the flat parts
    assert!(y[0].abs() < 1e-12 && (y[n - 1] - 1.0).abs() < 1e-12);
    for c in [0.0, 1.0, -3.25, 1234.5] {
        for order in 1..=8 {
            let d = Butterworth::lowpass(order, 10.0, 100.0).unwrap();
            let y = filtfilt(&vec![c; 100], &d);
            assert!(
                y.iter().all(|v| (v - c).abs() <= 1e-12 * (1.0 + c.abs())),
                "c={c} N={order}: {y:?}"
            );
        }
    }
    // a ramp (slope 1 unit/s) passes unchanged away from the edges (symmetric impulse response,
    // unit DC gain); at the edges the forward pass starts from a constant's steady state, so a
    // decaying transient of ~2e-3 remains there (as with scipy's sosfiltfilt)
    let r: Vec<f64> = (0..300).map(|i| 0.01 * i as f64).collect();
    let y = filtfilt(&r, &d);
    let e = |a: usize, b: usize| (a..b).map(|i| (r[i] - y[i]).abs()).fold(0.0, f64::max);
    assert!(
        e(100, 200) < 1e-8 && e(50, 250) < 1e-5 && e(0, 300) < 3e-3,
        "{} {} {}",
        e(100, 200),
        e(50, 250),
        e(0, 300)
    );
}

#[test]
fn filtfilt_handles_nan_runs_separately() {
    let d = Butterworth::lowpass(2, 6.0, 100.0).unwrap();
    assert_eq!(d.padlen(), 9);
    let mut x = vec![2.0; 100];
    for v in &mut x[40..45] {
        *v = f64::NAN;
    }
    for v in &mut x[50..52] {
        *v = f64::NAN;
    }
    x[47] = 5.0; // run 45..50 is too short (5 <= padlen) and must come back unchanged
    let (y, rep) = filtfilt_report(&x, &d);
    assert_eq!(rep.filtered, 2);
    assert_eq!(rep.unfiltered, vec![Run { start: 45, len: 5 }]);
    assert!(y[40..45].iter().all(|v| v.is_nan()) && y[50..52].iter().all(|v| v.is_nan()));
    assert_eq!(y[47], 5.0);
    assert!(y[..40].iter().chain(&y[52..]).all(|v| (v - 2.0).abs() < 1e-12));
    assert!(filtfilt(&[], &d).is_empty());
    assert_eq!(filtfilt(&[1.0, f64::NAN], &d)[0], 1.0);
}

#[test]
fn resample_linear_and_cubic() {
    // a cubic polynomial sampled at 80 Hz on the crutch clock, resampled onto 100 Hz marker times
    let p = |t: f64| 0.5 - 2.0 * t + 3.0 * t * t - 1.5 * t * t * t;
    let offset = 0.0237; // t_on_marker_clock = t_crutch + offset
    let t_crutch: Vec<f64> = (0..81).map(|i| i as f64 / 80.0).collect();
    let y: Vec<f64> = t_crutch.iter().map(|&t| p(t + offset)).collect();
    let t_src = shift_times(&t_crutch, offset);
    let t_dst: Vec<f64> = (0..110).map(|i| i as f64 / 100.0).collect();
    let c = resample_cubic(&t_src, &y, &t_dst).unwrap();
    let l = resample_linear(&t_src, &y, &t_dst).unwrap();
    for (i, &t) in t_dst.iter().enumerate() {
        if t < t_src[0] || t > t_src[80] {
            assert!(c[i].is_nan() && l[i].is_nan(), "t={t} outside must be NaN");
        } else {
            assert!((c[i] - p(t)).abs() < 1e-12, "cubic t={t}: {} vs {}", c[i], p(t));
            assert!((l[i] - p(t)).abs() < 2e-4, "linear t={t}");
        }
    }
    // exact at the source samples and at the ends; linear on a line is exact
    assert_eq!(
        resample_linear(&[0.0, 1.0, 2.0], &[1.0, 3.0, 5.0], &[0.0, 0.25, 2.0, 2.1]).unwrap()[..3],
        [1.0, 1.5, 5.0]
    );
    // NaN in the source: cubic splits into runs, the gap interior is NaN
    let ts: Vec<f64> = (0..20).map(|i| i as f64).collect();
    let mut ys: Vec<f64> = ts.iter().map(|&t| t * t).collect();
    ys[10] = f64::NAN;
    let q = resample_cubic(&ts, &ys, &[5.5, 9.5, 10.0, 15.5]).unwrap();
    assert!((q[0] - 30.25).abs() < 1e-12 && q[1].is_nan() && q[2].is_nan() && (q[3] - 240.25).abs() < 1e-12);
    let q = resample_linear(&ts, &ys, &[9.0, 9.5, 11.0]).unwrap();
    assert!(q[0] == 81.0 && q[1].is_nan() && q[2] == 121.0);
    // short runs: parabola through 3, line through 2, single point
    let q = resample_cubic(&[0.0, 1.0, 2.0], &[0.0, 1.0, 4.0], &[1.5]).unwrap();
    assert!((q[0] - 2.25).abs() < 1e-12);
    assert_eq!(resample_cubic(&[0.0, 1.0], &[0.0, 2.0], &[0.5]).unwrap(), [1.0]);
    assert_eq!(resample_cubic(&[3.0], &[7.0], &[3.0, 3.1]).unwrap()[0], 7.0);
    // non-uniform knots, cubic still exact
    let tn = [0.0, 0.1, 0.35, 0.4, 0.9, 1.0, 1.7];
    let yn: Vec<f64> = tn.iter().map(|&t| p(t)).collect();
    let q = resample_cubic(&tn, &yn, &[0.05, 0.6, 1.3]).unwrap();
    for (v, t) in q.iter().zip([0.05, 0.6, 1.3]) {
        assert!((v - p(t)).abs() < 1e-12);
    }
    // bad inputs
    let e = resample_linear(&[0.0, 1.0, 1.0], &[0.0; 3], &[0.5]).unwrap_err();
    assert_eq!(
        e,
        SignalError::NotIncreasing {
            what: "t_src",
            index: 2
        }
    );
    assert!(resample_cubic(&[0.0, 1.0], &[0.0], &[0.5])
        .unwrap_err()
        .to_string()
        .contains("y_src"));
}

#[test]
fn gaps_cubic_reconstructs_cubic_and_reports_long_gaps() {
    let p = |i: f64| 0.3 + 0.02 * i - 0.001 * i * i + 2e-5 * i * i * i;
    let truth: Vec<f64> = (0..100).map(|i| p(i as f64)).collect();
    let mut x = truth.clone();
    let nan = |x: &mut [f64], r: std::ops::Range<usize>| x[r].iter_mut().for_each(|v| *v = f64::NAN);
    nan(&mut x, 0..3); // leading edge gap
    nan(&mut x, 20..30); // 10 frames: filled
    nan(&mut x, 40..61); // 21 frames: too long
    nan(&mut x, 70..72); // filled: 72, 73 valid
    nan(&mut x, 74..76); // filled: 72, 73 | 76, 77
    nan(&mut x, 80..82); // 82 is a lone valid sample: 3-point (quadratic) fallback on both
    nan(&mut x, 83..85); //   neighbouring gaps
    nan(&mut x, 97..100); // trailing edge gap
    let gaps = find_gaps(&x);
    assert_eq!(gaps.len(), 8);
    assert!(gaps[0].at_start && !gaps[0].at_end && gaps[7].at_end && gaps[1].is_interior());
    assert_eq!((gaps[2].start, gaps[2].len), (40, 21));

    let rep = fill_gaps_cubic(&mut x, 20);
    assert_eq!(
        rep.filled.iter().map(|g| g.start).collect::<Vec<_>>(),
        [20, 70, 74, 80, 83]
    );
    assert_eq!(rep.unfilled.iter().map(|g| g.start).collect::<Vec<_>>(), [0, 40, 97]);
    assert_eq!((rep.n_filled(), rep.n_unfilled()), (18, 27));
    for i in (20..30).chain(70..72).chain(74..76) {
        assert!((x[i] - truth[i]).abs() < 1e-9, "i={i}: {} vs {}", x[i], truth[i]);
    }
    for i in (80..82).chain(83..85) {
        let e = (x[i] - truth[i]).abs(); // quadratic fallback: close, not exact
        assert!(e < 1e-3 && e > 1e-6, "i={i}: {e}");
    }
    assert!(x[40..61].iter().chain(&x[..3]).chain(&x[97..]).all(|v| v.is_nan()));
    assert!(find_gaps(&[]).is_empty());
    assert_eq!(fill_gaps_cubic(&mut [f64::NAN; 4], 10).unfilled.len(), 1);
}

#[test]
fn marker_helpers() {
    let n = 200;
    let labels = vec!["A".to_string(), "B".to_string()];
    let mut xyz = Vec::new();
    for f in 0..n {
        let t = f as f64 / 100.0;
        xyz.push([t, 2.0 * t, 1.0]);
        xyz.push([1.0, t * t, -t]);
    }
    let mut md = MarkerData {
        rate_hz: 100.0,
        start_time_s: 0.0,
        labels,
        n_frames: n,
        xyz_m: xyz.clone(),
    };
    md.xyz_m[50 * 2 + 1] = [f64::NAN, 0.3, 0.3]; // one coordinate missing → whole point missing
    md.xyz_m[51 * 2 + 1][2] = f64::NAN;
    let rep = fill_marker_gaps(&mut md, 5);
    assert_eq!(rep[0].1, GapReport::default());
    assert_eq!(rep[1].0, "B");
    assert_eq!(rep[1].1.filled.len(), 1);
    for f in [50, 51] {
        let (got, want) = (md.get(f, 1), xyz[f * 2 + 1]);
        assert!(
            got.iter().zip(want).all(|(a, b)| (a - b).abs() < 1e-12),
            "{got:?} vs {want:?}"
        );
    }
    let d = Butterworth::lowpass(4, 6.0, 100.0).unwrap();
    assert_eq!(filter_markers(&mut md, &d), 0);
    assert!((md.get(100, 0)[1] - 2.0).abs() < 1e-6 && (md.get(0, 0)[2] - 1.0).abs() < 1e-12);
}

#[test]
fn filtfilt_matches_scipy_sosfiltfilt() {
    // Reference values computed once with scipy 1.17.1 (not needed at test time):
    //   i = arange(40); x = sin(0.3 i) + 0.5 cos(1.7 i) + 0.01 i²
    //   sosfiltfilt(butter(N, fc, fs=fs, output='sos'), x)[[0, 1, 5, 20, 38, 39]]
    let x: Vec<f64> = (0..40)
        .map(|i| {
            let i = i as f64;
            (0.3 * i).sin() + 0.5 * (1.7 * i).cos() + 0.01 * i * i
        })
        .collect();
    let cases = [
        (
            4,
            6.0,
            100.0,
            [
                0.5310012232723166,
                0.6804561737584378,
                1.1125624495984185,
                3.772075025980793,
                13.347934238035554,
                14.00179117001369,
            ],
        ),
        (
            3,
            10.0,
            60.0,
            [
                0.4999566597131162,
                0.4218028606018936,
                1.2575517318472207,
                3.7135406210406448,
                13.43461013349089,
                13.974103163234878,
            ],
        ),
    ];
    for (order, fc, fs, want) in cases {
        let d = Butterworth::lowpass(order, fc, fs).unwrap();
        assert_eq!(d.padlen(), 3 * (order + 1)); // scipy: 15 and 12
        let y = filtfilt(&x, &d);
        for (k, i) in [0, 1, 5, 20, 38, 39].into_iter().enumerate() {
            assert!(
                (y[i] - want[k]).abs() < 1e-10,
                "N={order} y[{i}] = {} vs scipy {}",
                y[i],
                want[k]
            );
        }
    }
}

#[test]
fn cubic_matches_scipy_cubicspline_not_a_knot() {
    // scipy 1.17.1: CubicSpline(t, sin(3t) + t)(q), default bc_type='not-a-knot'
    let t = [0.0, 0.1, 0.35, 0.4, 0.9, 1.0, 1.7];
    let y: Vec<f64> = t.iter().map(|&t: &f64| (3.0 * t).sin() + t).collect();
    let q = [0.05, 0.2, 0.6, 1.3, 1.69];
    let want = [
        0.19993341608031334,
        0.7632731625845997,
        1.5584870791557108,
        0.5621282930839087,
        0.7427892360588542,
    ];
    for (v, w) in resample_cubic(&t, &y, &q).unwrap().iter().zip(want) {
        assert!((v - w).abs() < 1e-12, "{v} vs scipy {w}");
    }
}
