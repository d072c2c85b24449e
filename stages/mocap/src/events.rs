//! Gait events: foot strike / foot off from force-plate thresholds where a foot stands on a
//! plate, and from heel/toe marker heights everywhere else.
//!
//! Plate rule: a contact is an interval where the plate-normal force exceeds the threshold;
//! its start is a foot strike and its end a foot off (times linearly interpolated between
//! samples; contacts separated by dips shorter than a tenth of `plate_min_contact_s` are merged
//! and contacts shorter than it dropped, so an unloaded plate's noise is not a step). The
//! normal force is signed so that loading is positive. A contact is attributed to the foot
//! whose heel–toe segment is horizontally nearest the mean centre of pressure over the first
//! fifth of the contact (at foot strike the heel is over the CoP; later the other heel may
//! swing past above it), among the feet with heel or toe within 15 cm of the plate's outline.
//! A contact whose foot has only its toe there (a forefoot landing or a foot rolling onto the
//! plate late in stance: the heel struck elsewhere) gives its foot off but no strike. Contacts touching the
//! start or end of the record give only the event that lies inside.
//!
//! Marker rule: each marker's standing level is the 5th percentile of its height over the
//! trial. A swing is a run above `level + rise` that peaks above `level + 2·rise`; a foot
//! strike is the instant the heel marker descends through `level + rise` at the end of a swing,
//! a foot off the instant the toe marker climbs through it at the start of one (linear
//! interpolation), moved later to the first frame (within 0.2 s) where the heel's horizontal
//! speed is below `strike_speed_fraction` of its mean speed (the heel glides in just above the
//! floor before it stops). Smaller excursions (noise, heel rise in late stance) are ignored. A toe
//! rise while the heel is still down (foot flat, the second toe hump of terminal swing) is
//! not a foot off. Finally strikes and offs must alternate per side (duplicates: the plate
//! event wins, else the earlier). A marker
//! rule event closer than 0.15 s to a plate event of the same kind and side is replaced by it.
//!
//! This module is the project's one event detector: the crutch events from tip markers
//! ([`tip_events`]), strike/off from any force series ([`force_events`]) and the
//! hysteresis/debounce contact flags of the instrumented crutches ([`contact_flags`],
//! [`flag_events`]) live here too; the report and crutch crates call them.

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
    /// Plate contacts shorter than this are noise, not steps (after merging contacts separated
    /// by less than a tenth of it).
    pub plate_min_contact_s: f64,
    /// A heel strike is confirmed when the heel's horizontal speed drops below this fraction of
    /// its mean speed over the trial (the walking speed).
    pub strike_speed_fraction: f64,
}

pub const FOOT_STRIKE: &str = "Foot Strike";
pub const FOOT_OFF: &str = "Foot Off";
pub const CRUTCH_STRIKE: &str = "Crutch Strike";
pub const CRUTCH_OFF: &str = "Crutch Off";

/// C3D events in the names this crate uses: labs also write abbreviations with the side in the
/// label and a `General` context (Qualisys: `LHS`, `RTO`; others: `LFS`, `RFO`, `Heel Strike`,
/// `Toe Off`). Such an event becomes `Foot Strike`/`Foot Off` with context `Left`/`Right`;
/// anything else is kept as it is.
pub fn normalise_c3d_events(events: &[Event]) -> Vec<Event> {
    events
        .iter()
        .map(|e| {
            let label = e.label.trim();
            let upper = label.to_ascii_uppercase();
            let side_of = |c: char| match c {
                'L' => Some("Left"),
                'R' => Some("Right"),
                _ => None,
            };
            let kind = |rest: &str| match rest {
                "HS" | "FS" | "IC" => Some(FOOT_STRIKE),
                "TO" | "FO" => Some(FOOT_OFF),
                _ => None,
            };
            let sided = (upper.len() == 3)
                .then(|| side_of(upper.chars().next().unwrap()).zip(kind(&upper[1..])))
                .flatten();
            let (context, label) = match sided {
                Some((side, k)) => (side.to_string(), k),
                None => match upper.as_str() {
                    "HEEL STRIKE" | "FOOT CONTACT" | "INITIAL CONTACT" => (e.context.clone(), FOOT_STRIKE),
                    "TOE OFF" => (e.context.clone(), FOOT_OFF),
                    _ => return e.clone(),
                },
            };
            Event {
                label: label.to_string(),
                context,
                ..e.clone()
            }
        })
        .collect()
}

fn by_time(mut ev: Vec<Event>) -> Vec<Event> {
    ev.sort_by(|a, b| a.time_s.partial_cmp(&b.time_s).unwrap());
    ev
}

/// Crutch strike / off from tip marker heights (`tips`: context and marker label per crutch):
/// the standing level is the 5th percentile of the tip height; strike when the tip descends
/// through level + `rise_m`, off when it climbs through it (the foot marker rule, applied to the
/// tips). Source `kinematic`; sorted by time.
pub fn tip_events(markers: &MarkerData, tips: &[(&str, &str)], vertical_axis: usize, rise_m: f64) -> Vec<Event> {
    let t = markers.times_s();
    let mut out = Vec::new();
    for (context, name) in tips {
        let Some(idx) = markers.index_of(name) else {
            continue;
        };
        let h = markers.trajectory(idx)[vertical_axis].clone();
        let Some(level) = percentile(&h, 0.05) else { continue };
        for (label, rising) in [(CRUTCH_STRIKE, false), (CRUTCH_OFF, true)] {
            for time_s in crossings(&t, &h, level + rise_m, rising) {
                out.push(Event {
                    label: label.into(),
                    context: context.to_string(),
                    time_s,
                    source: "kinematic".into(),
                });
            }
        }
    }
    by_time(out)
}

/// One contact element's vertical force for [`force_events`]: its strike and off labels, its
/// context (side) and the force samples.
pub struct ForceSeries<'a> {
    pub strike: &'a str,
    pub off: &'a str,
    pub context: &'a str,
    pub force_n: &'a [f64],
}

/// Strike / off of every element where its vertical force crosses `threshold_n` upwards
/// (strike) and downwards (off), linearly interpolated. Source `force`; sorted by time.
pub fn force_events(time_s: &[f64], series: &[ForceSeries], threshold_n: f64) -> Vec<Event> {
    let mut out = Vec::new();
    for s in series {
        for (label, rising) in [(s.strike, true), (s.off, false)] {
            for time_s in crossings(time_s, s.force_n, threshold_n, rising) {
                out.push(Event {
                    label: label.into(),
                    context: s.context.into(),
                    time_s,
                    source: "force".into(),
                });
            }
        }
    }
    by_time(out)
}

/// Hysteresis and debouncing of a contact force magnitude: contact starts above `on_n` and
/// ends below `off_n`; gaps shorter than `min_gap_s` inside the record are closed, then
/// contacts shorter than `min_contact_s` dropped. NaN counts as no force.
pub fn contact_flags(
    mag: &[f64],
    rate_hz: f64,
    on_n: f64,
    off_n: f64,
    min_contact_s: f64,
    min_gap_s: f64,
) -> Vec<bool> {
    let mut on = false;
    let mut c: Vec<bool> = mag
        .iter()
        .map(|&m| {
            if on {
                if !(m >= off_n) {
                    on = false;
                }
            } else if m > on_n {
                on = true;
            }
            on
        })
        .collect();
    let min_gap = (min_gap_s * rate_hz).round() as usize;
    let min_con = (min_contact_s * rate_hz).round() as usize;
    let runs = |c: &[bool], val: bool| -> Vec<(usize, usize)> {
        let mut r = Vec::new();
        let mut i = 0;
        while i < c.len() {
            if c[i] == val {
                let s = i;
                while i < c.len() && c[i] == val {
                    i += 1;
                }
                r.push((s, i));
            } else {
                i += 1;
            }
        }
        r
    };
    for (s, e) in runs(&c, false) {
        if s > 0 && e < c.len() && e - s < min_gap {
            c[s..e].iter_mut().for_each(|x| *x = true);
        }
    }
    for (s, e) in runs(&c, true) {
        if e - s < min_con {
            c[s..e].iter_mut().for_each(|x| *x = false);
        }
    }
    c
}

/// Events at the frames where contact flags change: `strike` where contact begins, `off` where
/// it ends (at that frame's time).
pub fn flag_events(time_s: &[f64], flags: &[bool], strike: &str, off: &str, context: &str, source: &str) -> Vec<Event> {
    (1..flags.len())
        .filter(|&f| flags[f] != flags[f - 1])
        .map(|f| Event {
            label: if flags[f] { strike } else { off }.into(),
            context: context.into(),
            time_s: time_s[f],
            source: source.into(),
        })
        .collect()
}

fn crossing_time(t0: f64, t1: f64, y0: f64, y1: f64, level: f64) -> f64 {
    if y1 == y0 {
        t0
    } else {
        t0 + (level - y0) / (y1 - y0) * (t1 - t0)
    }
}

/// The `p` quantile (0..1, nearest rank) of the finite values.
pub fn percentile(v: &[f64], p: f64) -> Option<f64> {
    let mut s: Vec<f64> = v.iter().copied().filter(|x| x.is_finite()).collect();
    if s.is_empty() {
        return None;
    }
    s.sort_by(|a, b| a.partial_cmp(b).unwrap());
    let i = ((s.len() - 1) as f64 * p).round() as usize;
    Some(s[i])
}

/// Upward (`rising = true`) or downward crossings of `level` (linear interpolation; NaN
/// samples break the run).
pub fn crossings(t: &[f64], y: &[f64], level: f64, rising: bool) -> Vec<f64> {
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
    let f = ((t - m.start_time_s) * m.rate_hz)
        .round()
        .clamp(0.0, (m.n_frames - 1) as f64) as usize;
    let p = m.get(f, idx);
    p.iter().all(|v| v.is_finite()).then_some(p)
}

/// Events from plates. `plates.plates[i]` must correspond to `geometry[i]`.
pub fn plate_events(markers: &MarkerData, plates: &PlateData, geometry: &[ForcePlate], o: &EventOptions) -> Vec<Event> {
    let mut out = Vec::new();
    let n = plates.n_samples();
    let t: Vec<f64> = (0..n)
        .map(|i| plates.start_time_s + i as f64 / plates.rate_hz)
        .collect();
    let heels = [
        ("Left", markers.index_of(&o.left_heel), markers.index_of(&o.left_toe)),
        ("Right", markers.index_of(&o.right_heel), markers.index_of(&o.right_toe)),
    ];
    let horiz: Vec<usize> = (0..3).filter(|&k| k != o.vertical_axis).collect();
    for (pi, pw) in plates.plates.iter().enumerate() {
        let Some(geom) = geometry.get(pi) else { continue };
        let nrm = crate::sync::plate_frame(geom).0;
        // Normal force, signed so that loading is positive whatever the file's convention
        // (reaction on the subject or action on the plate): the sign of the largest sample.
        // An unloaded plate's offset of the other sign then never looks like a contact.
        let raw: Vec<f64> = pw
            .force_n
            .iter()
            .map(|f| f[0] * nrm[0] + f[1] * nrm[1] + f[2] * nrm[2])
            .collect();
        let big = raw
            .iter()
            .copied()
            .filter(|v| v.is_finite())
            .fold(0.0f64, |m, v| if v.abs() > m.abs() { v } else { m });
        let sign = if big < 0.0 { -1.0 } else { 1.0 };
        let fnorm: Vec<f64> = raw.iter().map(|v| sign * v).collect();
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
        // Debounce: an unloaded plate's noise can cross a low threshold many times. Merge
        // contacts separated by short dips, then drop contacts too short to be a step.
        let min = o.plate_min_contact_s;
        let mut merged: Vec<(Option<f64>, Option<f64>)> = Vec::new();
        for iv in intervals {
            if let (Some(last), Some(s)) = (merged.last_mut(), iv.0) {
                if let Some(e) = last.1 {
                    if s - e < 0.1 * min {
                        last.1 = iv.1;
                        continue;
                    }
                }
            }
            merged.push(iv);
        }
        let t_first = t.first().copied().unwrap_or(0.0);
        let t_last = t.last().copied().unwrap_or(0.0);
        let intervals: Vec<_> = merged
            .into_iter()
            .filter(|(s, e)| e.unwrap_or(t_last) - s.unwrap_or(t_first) >= min)
            .collect();
        for (s, e) in intervals {
            let (a, b) = (s.unwrap_or(t[0]), e.unwrap_or(*t.last().unwrap_or(&0.0)));
            // Attribute the contact at its start: at foot strike the striking heel sits over
            // the early centre of pressure, while later in stance the other foot's heel can
            // swing past above it. Window: the first fifth of the contact (the whole contact
            // when it began before the record).
            let (wa, wb) = if s.is_some() { (a, a + 0.2 * (b - a)) } else { (a, b) };
            let (mut c, mut k) = ([0.0; 3], 0.0);
            for (i, &ti) in t.iter().enumerate() {
                if ti >= wa && ti <= wb && pw.cop_m[i].iter().all(|v| v.is_finite()) {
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
            let mid = 0.5 * (wa + wb);
            // (side, distance of the CoP from the heel–toe segment, heel over the plate)
            let mut best: Option<(&str, f64, bool)> = None;
            for (side, idx, toe) in heels {
                let Some(idx) = idx else { continue };
                let Some(p) = marker_at(markers, idx, mid) else {
                    continue;
                };
                let q = toe.and_then(|i| marker_at(markers, i, mid));
                let heel_on = distance_to_plate(p, geom, o.vertical_axis) <= 0.15;
                let toe_on = q.is_some_and(|q| distance_to_plate(q, geom, o.vertical_axis) <= 0.15);
                if !heel_on && !toe_on {
                    continue;
                }
                let q = q.unwrap_or(p);
                let (dx, dy) = (q[horiz[0]] - p[horiz[0]], q[horiz[1]] - p[horiz[1]]);
                let (cx, cy) = (c[horiz[0]] - p[horiz[0]], c[horiz[1]] - p[horiz[1]]);
                let len2 = dx * dx + dy * dy;
                let u = if len2 > 0.0 {
                    ((cx * dx + cy * dy) / len2).clamp(0.0, 1.0)
                } else {
                    0.0
                };
                let d = (cx - u * dx).hypot(cy - u * dy);
                if best.is_none_or(|(_, bd, _)| d < bd) {
                    best = Some((side, d, heel_on));
                }
            }
            let Some((side, _, heel_on)) = best else { continue };
            // a forefoot-only contact (the heel struck off the plate, the foot rolled onto it)
            // ends in a foot off but does not start with a strike
            let s = s.filter(|_| heel_on);
            if let Some(s) = s {
                out.push(Event {
                    label: FOOT_STRIKE.into(),
                    context: side.into(),
                    time_s: s,
                    source: format!("plate{}", pi + 1),
                });
            }
            if let Some(e) = e {
                out.push(Event {
                    label: FOOT_OFF.into(),
                    context: side.into(),
                    time_s: e,
                    source: format!("plate{}", pi + 1),
                });
            }
        }
    }
    out
}

/// Swing intervals of a marker: maximal runs above `level + rise` (entered and left by linear
/// crossing of that height) whose peak reaches `level + 2·rise`. Runs that never get that high
/// are noise or a heel lifting in late stance, not a swing. Returns (start, end) times; `None`
/// where the run touches the record's edge or a gap.
fn swings(t: &[f64], y: &[f64], level: f64, rise: f64) -> Vec<(Option<f64>, Option<f64>)> {
    let hi = level + rise;
    let mut out = Vec::new();
    let mut start: Option<Option<f64>> = None; // Some(..) while above hi
    let mut peak = f64::NEG_INFINITY;
    let mut prev: Option<(f64, f64)> = None;
    for (&ti, &yi) in t.iter().zip(y) {
        if !yi.is_finite() {
            if start.is_some() {
                if peak >= level + 2.0 * rise {
                    out.push((start.unwrap(), None));
                }
                start = None;
            }
            prev = None;
            continue;
        }
        match (prev, start) {
            (None, _) if yi >= hi => {
                start = Some(None);
                peak = yi;
            }
            (Some((tp, yp)), None) if yp < hi && yi >= hi => {
                start = Some(Some(crossing_time(tp, ti, yp, yi, hi)));
                peak = yi;
            }
            (Some((tp, yp)), Some(s)) if yi < hi => {
                if peak >= level + 2.0 * rise {
                    out.push((s, Some(crossing_time(tp, ti, yp, yi, hi))));
                }
                start = None;
            }
            _ => {
                if start.is_some() {
                    peak = peak.max(yi);
                }
            }
        }
        prev = Some((ti, yi));
    }
    if let Some(s) = start {
        if peak >= level + 2.0 * rise {
            out.push((s, None));
        }
    }
    out
}

/// Horizontal speed of a marker per frame (central differences; NaN next to gaps).
fn horizontal_speed(m: &MarkerData, idx: usize, vertical: usize) -> Vec<f64> {
    let tr = m.trajectory(idx);
    let h: Vec<usize> = (0..3).filter(|&k| k != vertical).collect();
    let n = m.n_frames;
    (0..n)
        .map(|f| {
            let (a, b) = (f.saturating_sub(1), (f + 1).min(n.saturating_sub(1)));
            if b <= a {
                return f64::NAN;
            }
            let dt = (b - a) as f64 / m.rate_hz;
            let d2: f64 = h.iter().map(|&k| (tr[k][b] - tr[k][a]).powi(2)).sum();
            d2.sqrt() / dt
        })
        .collect()
}

fn mean_finite(v: &[f64]) -> f64 {
    let (s, n) = v
        .iter()
        .filter(|x| x.is_finite())
        .fold((0.0, 0.0), |(s, n), x| (s + x, n + 1.0));
    if n > 0.0 {
        s / n
    } else {
        f64::NAN
    }
}

/// Events from heel (strike) and toe (off) marker heights: a foot off is the start of a toe
/// swing, a foot strike the end of a heel swing (see [`swings`]).
pub fn marker_events(markers: &MarkerData, o: &EventOptions) -> Result<Vec<Event>, String> {
    let t = markers.times_s();
    let mut out = Vec::new();
    for (side, heel, toe) in [
        ("Left", &o.left_heel, &o.left_toe),
        ("Right", &o.right_heel, &o.right_toe),
    ] {
        for (label, name, is_toe) in [(FOOT_STRIKE, heel, false), (FOOT_OFF, toe, true)] {
            let idx = markers.index_of(name).ok_or_else(|| {
                format!(
                    "marker '{name}' (events.{}) is not in the trial",
                    if is_toe { "toe" } else { "heel" }
                )
            })?;
            let h = markers.trajectory(idx)[o.vertical_axis].clone();
            let Some(level) = percentile(&h, 0.05) else { continue };
            // heel height and level, to confirm a toe off: the heel is already up at toe off,
            // but down when the toe merely rises again in terminal swing or at foot flat
            let heel_idx = markers.index_of(heel);
            let heel_h = heel_idx.map(|i| markers.trajectory(i)[o.vertical_axis].clone());
            let heel_level = heel_h.as_ref().and_then(|hh| percentile(hh, 0.05));
            let speed = horizontal_speed(markers, idx, o.vertical_axis);
            let walking = mean_finite(&speed);
            for (start, end) in swings(&t, &h, level, o.marker_rise_m) {
                let at = if is_toe { start } else { end };
                let Some(mut time_s) = at else { continue };
                if !is_toe {
                    // The heel glides in just above the floor before it stops: the strike is
                    // the first frame within 0.2 s where its horizontal speed falls below
                    // `strike_speed_fraction` of its mean (walking) speed.
                    let f0 = ((time_s - markers.start_time_s) * markers.rate_hz).ceil().max(0.0) as usize;
                    let f1 = (f0 + (0.2 * markers.rate_hz) as usize).min(speed.len());
                    if let Some(f) =
                        (f0..f1).find(|&f| speed[f].is_finite() && speed[f] < o.strike_speed_fraction * walking)
                    {
                        time_s = time_s.max(markers.time_s(f));
                    }
                }
                if is_toe {
                    if let (Some(hh), Some(hl)) = (&heel_h, heel_level) {
                        let f = ((time_s - markers.start_time_s) * markers.rate_hz).round().max(0.0) as usize;
                        if hh.get(f).is_some_and(|v| v.is_finite() && *v < hl + o.marker_rise_m) {
                            continue;
                        }
                    }
                }
                out.push(Event {
                    label: label.into(),
                    context: side.into(),
                    time_s,
                    source: "kinematic".into(),
                });
            }
        }
    }
    Ok(out)
}

/// Plate events where a foot is on a plate, marker events elsewhere; sorted by time.
pub fn detect(
    markers: &MarkerData,
    plates: &PlateData,
    geometry: &[ForcePlate],
    o: &EventOptions,
) -> Result<Vec<Event>, String> {
    let mut ev = plate_events(markers, plates, geometry, o);
    for k in marker_events(markers, o)? {
        let covered = ev
            .iter()
            .any(|p| p.label == k.label && p.context == k.context && (p.time_s - k.time_s).abs() < 0.15);
        if !covered {
            ev.push(k);
        }
    }
    ev.sort_by(|a, b| a.time_s.partial_cmp(&b.time_s).unwrap());
    Ok(alternate(ev))
}

/// Per side, strikes and offs must alternate: of two consecutive events with the same label
/// keep the plate one if there is one, else the earlier.
fn alternate(ev: Vec<Event>) -> Vec<Event> {
    let mut out: Vec<Event> = Vec::with_capacity(ev.len());
    for e in ev {
        let prev = out
            .iter()
            .rposition(|p| p.context == e.context && (p.label == FOOT_STRIKE || p.label == FOOT_OFF));
        if let Some(i) = prev {
            if out[i].label == e.label {
                if e.source.starts_with("plate") && !out[i].source.starts_with("plate") {
                    out.remove(i);
                } else {
                    continue;
                }
            }
        }
        out.push(e);
    }
    out
}

/// A gait cycle between two consecutive foot strikes of one side.
#[derive(Clone, Debug, PartialEq)]
pub struct Cycle {
    /// `Left` or `Right`: the side whose strikes bound it.
    pub side: String,
    pub start_s: f64,
    pub end_s: f64,
}

/// The earliest cycle (consecutive strikes of `side`: `Left`, `Right`, or `any`) inside
/// `[t_min, t_max]` whose every foot contact overlapping it was measured by a plate (its strike
/// and its off both come from a `plate…` source), apart from the bounding side's contact that
/// begins at the cycle's end. What dynamically consistent tracking needs: no foot on the floor
/// without a measured ground reaction.
pub fn measured_cycle(events: &[Event], side: &str, t_min: f64, t_max: f64) -> Option<Cycle> {
    let mut ev: Vec<&Event> = events
        .iter()
        .filter(|e| (e.label == FOOT_STRIKE || e.label == FOOT_OFF) && (e.context == "Left" || e.context == "Right"))
        .collect();
    ev.sort_by(|a, b| a.time_s.total_cmp(&b.time_s));
    // contact intervals per side: (start, end, measured)
    let contacts = |ctx: &str| {
        let mut out = vec![];
        let mut open: Option<&Event> = None;
        let mut first = true;
        for e in ev.iter().filter(|e| e.context == ctx) {
            if e.label == FOOT_STRIKE {
                open = Some(e);
            } else {
                let measured = open.is_some_and(|s| s.source.starts_with("plate")) && e.source.starts_with("plate");
                let start = open.map_or(if first { f64::NEG_INFINITY } else { e.time_s }, |s| s.time_s);
                out.push((start, e.time_s, measured));
                open = None;
            }
            first = false;
        }
        if let Some(s) = open {
            out.push((s.time_s, f64::INFINITY, false));
        }
        out
    };
    let (left, right) = (contacts("Left"), contacts("Right"));
    let mut best: Option<Cycle> = None;
    for ctx in ["Left", "Right"] {
        if !(side.eq_ignore_ascii_case("any") || side.eq_ignore_ascii_case(ctx)) {
            continue;
        }
        let strikes: Vec<f64> = ev
            .iter()
            .filter(|e| e.context == ctx && e.label == FOOT_STRIKE)
            .map(|e| e.time_s)
            .collect();
        for w in strikes.windows(2) {
            let (a, b) = (w[0], w[1]);
            if a < t_min || b > t_max {
                continue;
            }
            let ok = [("Left", &left), ("Right", &right)].iter().all(|(c, list)| {
                list.iter().all(|&(s, e, measured)| {
                    let overlaps = s.max(a) < e.min(b) - 1e-9;
                    let starts_at_end = *c == ctx && (s - b).abs() < 1e-9;
                    !overlaps || measured || starts_at_end
                })
            });
            if ok && best.as_ref().is_none_or(|c| a < c.start_s) {
                best = Some(Cycle {
                    side: ctx.to_string(),
                    start_s: a,
                    end_s: b,
                });
            }
        }
    }
    best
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
            plate_min_contact_s: 0.1,
            strike_speed_fraction: 0.3,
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
        let m = MarkerData {
            rate_hz: rate,
            start_time_s: 0.0,
            labels,
            n_frames: n,
            xyz_m: xyz,
        };
        let ev = marker_events(&m, &opts()).unwrap();
        let level = percentile(&m.trajectory(0)[2], 0.05).unwrap() + 0.02;
        // descending crossing in the first half period: cos(2πt) = (level-0.05)/0.05
        let t_exact = ((level - 0.05) / 0.05).acos() / (2.0 * std::f64::consts::PI);
        let fs: Vec<_> = ev
            .iter()
            .filter(|e| e.label == FOOT_STRIKE && e.context == "Left")
            .collect();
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
            let fz = if (0.5..1.2).contains(&t) {
                700.0 * ((t - 0.5) / 0.7 * std::f64::consts::PI).sin()
            } else {
                0.0
            };
            pw.force_n.push([0.0, 0.0, fz]);
            pw.moment_nm.push([0.0; 3]);
            pw.cop_m.push([0.25, 0.1, 0.0]);
            pw.tz_nm.push(0.0);
        }
        let pd = PlateData {
            rate_hz: rate,
            start_time_s: 0.0,
            plates: vec![pw],
        };
        let labels = vec!["LHEE".into(), "LTOE".into(), "RHEE".into(), "RTOE".into()];
        let mut xyz = Vec::new();
        for _ in 0..n {
            xyz.extend([[0.2, -0.6, 0.05], [0.3, -0.6, 0.05], [0.2, 0.1, 0.05], [0.3, 0.1, 0.05]]);
        }
        let m = MarkerData {
            rate_hz: rate,
            start_time_s: 0.0,
            labels,
            n_frames: n,
            xyz_m: xyz,
        };
        let ev = plate_events(&m, &pd, &[plate], &opts());
        assert_eq!(ev.len(), 2);
        assert!(ev.iter().all(|e| e.context == "Right"));
        // sin crosses 20/700 shortly after 0.5 s and before 1.2 s
        let t_on = 0.5 + (20.0f64 / 700.0).asin() / std::f64::consts::PI * 0.7;
        assert!((ev[0].time_s - t_on).abs() < 2e-3, "{}", ev[0].time_s);
        assert_eq!(ev[0].label, FOOT_STRIKE);
        assert_eq!(ev[1].label, FOOT_OFF);
    }

    #[test]
    fn measured_cycle_needs_every_contact_on_a_plate() {
        let e = |label: &str, ctx: &str, t: f64, src: &str| Event {
            label: label.into(),
            context: ctx.into(),
            time_s: t,
            source: src.into(),
        };
        // the demo's normal walk: three plates (L, R, L), markers elsewhere
        let mut ev = vec![
            e(FOOT_OFF, "Left", 0.34, "kinematic"),
            e(FOOT_STRIKE, "Left", 0.57, "plate1"),
            e(FOOT_OFF, "Right", 0.90, "kinematic"),
            e(FOOT_STRIKE, "Right", 1.12, "plate2"),
            e(FOOT_OFF, "Left", 1.20, "plate1"),
            e(FOOT_STRIKE, "Left", 1.67, "plate3"),
            e(FOOT_OFF, "Right", 1.75, "plate2"),
            e(FOOT_STRIKE, "Right", 2.18, "kinematic"),
            e(FOOT_OFF, "Left", 2.30, "plate3"),
            e(FOOT_STRIKE, "Left", 2.72, "kinematic"),
        ];
        let c = measured_cycle(&ev, "any", 0.0, 3.0).unwrap();
        assert_eq!((c.side.as_str(), c.start_s, c.end_s), ("Right", 1.12, 2.18));
        // the left cycle 0.57 -> 1.67 has the right foot's unmeasured contact before 0.90
        assert!(measured_cycle(&ev, "left", 0.0, 3.0).is_none());
        // outside the coordinates' time range
        assert!(measured_cycle(&ev, "any", 0.0, 2.0).is_none());
        // the left contact from 0.57 measured by markers only: no cycle
        ev[1].source = "kinematic".into();
        assert!(measured_cycle(&ev, "any", 0.0, 3.0).is_none());
    }
}

#[cfg(test)]
mod normalise_tests {
    use super::*;

    fn ev(label: &str, context: &str) -> Event {
        Event {
            label: label.into(),
            context: context.into(),
            time_s: 1.0,
            source: "c3d".into(),
        }
    }

    #[test]
    fn abbreviated_c3d_events_get_their_side_and_kind() {
        let got = normalise_c3d_events(&[
            ev("LHS", "General"),
            ev("RTO", "General"),
            ev("rfs", ""),
            ev("Heel Strike", "Left"),
            ev("Foot Strike", "Right"),
            ev("Event", "General"),
        ]);
        let pairs: Vec<(&str, &str)> = got.iter().map(|e| (e.label.as_str(), e.context.as_str())).collect();
        assert_eq!(
            pairs,
            [
                ("Foot Strike", "Left"),
                ("Foot Off", "Right"),
                ("Foot Strike", "Right"),
                ("Foot Strike", "Left"),
                ("Foot Strike", "Right"),
                ("Event", "General"),
            ]
        );
    }
}
