//! Gait events: foot strike / foot off from force-plate thresholds where a foot stands on a
//! plate, and from heel/toe marker heights everywhere else.
//!
//! Plate rule: a contact is an interval where the plate-normal force exceeds the threshold;
//! its start is a foot strike and its end a foot off (times linearly interpolated between
//! samples), attributed to the foot whose heel marker is horizontally nearest the mean centre
//! of pressure, provided that heel lies within 15 cm of the plate's outline. Contacts touching
//! the start or end of the record give only the event that lies inside.
//!
//! Marker rule: each marker's standing level is the 5th percentile of its height over the
//! trial. A foot strike is the instant the heel marker descends through `level + rise`, a foot
//! off the instant the toe marker climbs through `level + rise` (linear interpolation). A marker
//! rule event closer than 0.15 s to a plate event of the same kind and side is replaced by it.

use crate::types::{Event, ForcePlate, MarkerData, PlateData};

#[derive(Clone, Debug)]
pub struct EventOptions {
    pub plate_threshold_n: f64,
    /// 0 = x, 1 = y, 2 = z.
    pub vertical_axis: usize,
    pub left_heel: String,
    pub left_toe: String,
    pub right_heel: String,
    pub right_toe: String,
    pub marker_rise_m: f64,
}

pub const FOOT_STRIKE: &str = "Foot Strike";
pub const FOOT_OFF: &str = "Foot Off";

fn crossing_time(t0: f64, t1: f64, y0: f64, y1: f64, level: f64) -> f64 {
    if y1 == y0 {
        t0
    } else {
        t0 + (level - y0) / (y1 - y0) * (t1 - t0)
    }
}

fn percentile(v: &[f64], p: f64) -> Option<f64> {
    let mut s: Vec<f64> = v.iter().copied().filter(|x| x.is_finite()).collect();
    if s.is_empty() {
        return None;
    }
    s.sort_by(|a, b| a.partial_cmp(b).unwrap());
    let i = ((s.len() - 1) as f64 * p).round() as usize;
    Some(s[i])
}

/// Upward (`rising = true`) or downward crossings of `level`, skipping NaN samples.
fn crossings(t: &[f64], y: &[f64], level: f64, rising: bool) -> Vec<f64> {
    let mut out = Vec::new();
    let mut prev: Option<(f64, f64)> = None;
    for (&ti, &yi) in t.iter().zip(y) {
        if !yi.is_finite() {
            prev = None;
            continue;
        }
        if let Some((tp, yp)) = prev {
            let up = yp < level && yi >= level;
            let down = yp >= level && yi < level;
            if (rising && up) || (!rising && down) {
                out.push(crossing_time(tp, ti, yp, yi, level));
            }
        }
        prev = Some((ti, yi));
    }
    out
}

fn normal(plate: &ForcePlate) -> [f64; 3] {
    let c = &plate.corners_m;
    let a = [c[1][0] - c[0][0], c[1][1] - c[0][1], c[1][2] - c[0][2]];
    let b = [c[2][0] - c[1][0], c[2][1] - c[1][1], c[2][2] - c[1][2]];
    let n = [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]];
    let l = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt();
    if l == 0.0 {
        [0.0, 0.0, 1.0]
    } else {
        [n[0] / l, n[1] / l, n[2] / l]
    }
}

/// Horizontal distance from `p` to the plate's rectangle outline (0 inside).
fn distance_to_plate(p: [f64; 3], plate: &ForcePlate, vertical: usize) -> f64 {
    let h: Vec<usize> = (0..3).filter(|&k| k != vertical).collect();
    let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
    for c in &plate.corners_m {
        for (j, &k) in h.iter().enumerate() {
            lo[j] = lo[j].min(c[k]);
            hi[j] = hi[j].max(c[k]);
        }
    }
    let mut d2 = 0.0;
    for (j, &k) in h.iter().enumerate() {
        let d = (lo[j] - p[k]).max(p[k] - hi[j]).max(0.0);
        d2 += d * d;
    }
    d2.sqrt()
}

fn marker_at(m: &MarkerData, idx: usize, t: f64) -> Option<[f64; 3]> {
    if m.n_frames == 0 {
        return None;
    }
    let f = ((t - m.start_time_s) * m.rate_hz).round().clamp(0.0, (m.n_frames - 1) as f64) as usize;
    let p = m.get(f, idx);
    p.iter().all(|v| v.is_finite()).then_some(p)
}

/// Events from plates. `plates.plates[i]` must correspond to `geometry[i]`.
pub fn plate_events(markers: &MarkerData, plates: &PlateData, geometry: &[ForcePlate], o: &EventOptions) -> Vec<Event> {
    let mut out = Vec::new();
    let n = plates.n_samples();
    let t: Vec<f64> = (0..n).map(|i| plates.start_time_s + i as f64 / plates.rate_hz).collect();
    let heels = [("Left", markers.index_of(&o.left_heel)), ("Right", markers.index_of(&o.right_heel))];
    let horiz: Vec<usize> = (0..3).filter(|&k| k != o.vertical_axis).collect();
    for (pi, pw) in plates.plates.iter().enumerate() {
        let Some(geom) = geometry.get(pi) else { continue };
        let nrm = normal(geom);
        let fnorm: Vec<f64> = pw
            .force_n
            .iter()
            .map(|f| (f[0] * nrm[0] + f[1] * nrm[1] + f[2] * nrm[2]).abs())
            .collect();
        let on = crossings(&t, &fnorm, o.plate_threshold_n, true);
        let off = crossings(&t, &fnorm, o.plate_threshold_n, false);
        // pair every contact [start, end]; None for an edge of the record
        let mut intervals: Vec<(Option<f64>, Option<f64>)> = Vec::new();
        let starts_loaded = fnorm.first().is_some_and(|&f| f >= o.plate_threshold_n);
        let mut offs = off.iter().copied().peekable();
        if starts_loaded {
            intervals.push((None, offs.next()));
        }
        for s in on {
            while offs.peek().is_some_and(|&e| e < s) {
                offs.next();
            }
            intervals.push((Some(s), offs.next()));
        }
        for (s, e) in intervals {
            let (a, b) = (s.unwrap_or(t[0]), e.unwrap_or(*t.last().unwrap_or(&0.0)));
            // mean CoP over the contact (finite samples)
            let (mut c, mut k) = ([0.0; 3], 0.0);
            for (i, &ti) in t.iter().enumerate() {
                if ti >= a && ti <= b && pw.cop_m[i].iter().all(|v| v.is_finite()) {
                    for j in 0..3 {
                        c[j] += pw.cop_m[i][j];
                    }
                    k += 1.0;
                }
            }
            if k == 0.0 {
                c = geom.centre_m();
            } else {
                c = [c[0] / k, c[1] / k, c[2] / k];
            }
            let mid = 0.5 * (a + b);
            let mut best: Option<(&str, f64)> = None;
            for (side, idx) in heels {
                let Some(idx) = idx else { continue };
                let Some(p) = marker_at(markers, idx, mid) else { continue };
                if distance_to_plate(p, geom, o.vertical_axis) > 0.15 {
                    continue;
                }
                let d = horiz.iter().map(|&h| (p[h] - c[h]).powi(2)).sum::<f64>().sqrt();
                if best.is_none_or(|(_, bd)| d < bd) {
                    best = Some((side, d));
                }
            }
            let Some((side, _)) = best else { continue };
            if let Some(s) = s {
                out.push(Event { label: FOOT_STRIKE.into(), context: side.into(), time_s: s, source: format!("plate{}", pi + 1) });
            }
            if let Some(e) = e {
                out.push(Event { label: FOOT_OFF.into(), context: side.into(), time_s: e, source: format!("plate{}", pi + 1) });
            }
        }
    }
    out
}

/// Events from heel (strike) and toe (off) marker heights.
pub fn marker_events(markers: &MarkerData, o: &EventOptions) -> Result<Vec<Event>, String> {
    let t = markers.times_s();
    let mut out = Vec::new();
    for (side, heel, toe) in [("Left", &o.left_heel, &o.left_toe), ("Right", &o.right_heel, &o.right_toe)] {
        for (label, name, rising) in [(FOOT_STRIKE, heel, false), (FOOT_OFF, toe, true)] {
            let idx = markers
                .index_of(name)
                .ok_or_else(|| format!("marker '{name}' (events.{}) is not in the trial", if rising { "toe" } else { "heel" }))?;
            let h = markers.trajectory(idx)[o.vertical_axis].clone();
            let Some(level) = percentile(&h, 0.05) else { continue };
            for time_s in crossings(&t, &h, level + o.marker_rise_m, rising) {
                out.push(Event { label: label.into(), context: side.into(), time_s, source: "kinematic".into() });
            }
        }
    }
    Ok(out)
}

/// Plate events where a foot is on a plate, marker events elsewhere; sorted by time.
pub fn detect(markers: &MarkerData, plates: &PlateData, geometry: &[ForcePlate], o: &EventOptions) -> Result<Vec<Event>, String> {
    let mut ev = plate_events(markers, plates, geometry, o);
    for k in marker_events(markers, o)? {
        let covered = ev.iter().any(|p| p.label == k.label && p.context == k.context && (p.time_s - k.time_s).abs() < 0.15);
        if !covered {
            ev.push(k);
        }
    }
    ev.sort_by(|a, b| a.time_s.partial_cmp(&b.time_s).unwrap());
    Ok(ev)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::types::PlateWrench;

    fn opts() -> EventOptions {
        EventOptions {
            plate_threshold_n: 20.0,
            vertical_axis: 2,
            left_heel: "LHEE".into(),
            left_toe: "LTOE".into(),
            right_heel: "RHEE".into(),
            right_toe: "RTOE".into(),
            marker_rise_m: 0.02,
        }
    }

    #[test]
    fn crossing_is_interpolated() {
        let t = [0.0, 1.0, 2.0];
        let y = [0.0, 1.0, 0.0];
        assert_eq!(crossings(&t, &y, 0.25, true), vec![0.25]);
        assert_eq!(crossings(&t, &y, 0.25, false), vec![1.75]);
    }

    /// Heel height h(t) = 0.05 + 0.05 cos(2πt): the analytic crossing of 0.02 m above its
    /// 5th-percentile level gives the strike times.
    #[test]
    fn marker_rule_finds_analytic_crossings() {
        let rate = 200.0;
        let n = 401;
        let labels = vec!["LHEE".into(), "LTOE".into(), "RHEE".into(), "RTOE".into()];
        let mut xyz = Vec::new();
        for f in 0..n {
            let t = f as f64 / rate;
            let h = 0.05 + 0.05 * (2.0 * std::f64::consts::PI * t).cos();
            for _ in 0..4 {
                xyz.push([0.0, 0.0, h]);
            }
        }
        let m = MarkerData { rate_hz: rate, start_time_s: 0.0, labels, n_frames: n, xyz_m: xyz };
        let ev = marker_events(&m, &opts()).unwrap();
        let level = percentile(&m.trajectory(0)[2], 0.05).unwrap() + 0.02;
        // descending crossing in the first half period: cos(2πt) = (level-0.05)/0.05
        let t_exact = ((level - 0.05) / 0.05).acos() / (2.0 * std::f64::consts::PI);
        let fs: Vec<_> = ev.iter().filter(|e| e.label == FOOT_STRIKE && e.context == "Left").collect();
        assert_eq!(fs.len(), 2);
        assert!((fs[0].time_s - t_exact).abs() < 1e-4, "{} vs {t_exact}", fs[0].time_s);
    }

    #[test]
    fn plate_contact_is_attributed_to_the_foot_on_it() {
        let rate = 100.0;
        let n = 200;
        let plate = ForcePlate {
            plate_type: 2,
            corners_m: [[0.5, 0.2, 0.0], [0.0, 0.2, 0.0], [0.0, -0.2, 0.0], [0.5, -0.2, 0.0]],
            origin_m: [0.0, 0.0, -0.04],
            channels: (0..6).collect(),
            cal_matrix: vec![],
        };
        let mut pw = PlateWrench::default();
        for i in 0..n {
            let t = i as f64 / rate;
            let fz = if (0.5..1.2).contains(&t) { 700.0 * ((t - 0.5) / 0.7 * std::f64::consts::PI).sin() } else { 0.0 };
            pw.force_n.push([0.0, 0.0, fz]);
            pw.moment_nm.push([0.0; 3]);
            pw.cop_m.push([0.25, 0.1, 0.0]);
            pw.tz_nm.push(0.0);
        }
        let pd = PlateData { rate_hz: rate, start_time_s: 0.0, plates: vec![pw] };
        let labels = vec!["LHEE".into(), "LTOE".into(), "RHEE".into(), "RTOE".into()];
        let mut xyz = Vec::new();
        for _ in 0..n {
            xyz.extend([[0.2, -0.6, 0.05], [0.3, -0.6, 0.05], [0.2, 0.1, 0.05], [0.3, 0.1, 0.05]]);
        }
        let m = MarkerData { rate_hz: rate, start_time_s: 0.0, labels, n_frames: n, xyz_m: xyz };
        let ev = plate_events(&m, &pd, &[plate], &opts());
        assert_eq!(ev.len(), 2);
        assert!(ev.iter().all(|e| e.context == "Right"));
        // sin crosses 20/700 shortly after 0.5 s and before 1.2 s
        let t_on = 0.5 + (20.0f64 / 700.0).asin() / std::f64::consts::PI * 0.7;
        assert!((ev[0].time_s - t_on).abs() < 2e-3, "{}", ev[0].time_s);
        assert_eq!(ev[0].label, FOOT_STRIKE);
        assert_eq!(ev[1].label, FOOT_OFF);
    }
}
