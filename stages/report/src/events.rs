//! Contact intervals from events, crutch events from tip markers, events and per-element
//! contact forces from force series or plates.
//!
//! Contact-force tables (`forces`): `time_s` and `<element>.fx|fy|fz` (N, lab frame, the
//! ground reaction on the subject), element one of [`ELEMENTS`]; NaN where not measured.

use gaitlab_mocap::{Event, ForcePlate, MarkerData, PlateData};
use gaitlab_table::Table;

use crate::config::{Element, MarkerNames, Side, CRUTCH_OFF, CRUTCH_STRIKE, FOOT_OFF, FOOT_STRIKE};
use crate::geom::{finite, marker_at};
use crate::ReportError;

/// Column prefixes of the contact elements in a forces table.
pub const ELEMENTS: [(&str, Element, Side); 4] = [
    ("left_foot", Element::Foot, Side::Left),
    ("right_foot", Element::Foot, Side::Right),
    ("left_crutch", Element::Crutch, Side::Left),
    ("right_crutch", Element::Crutch, Side::Right),
];

pub fn element_name(e: Element, s: Side) -> &'static str {
    ELEMENTS
        .iter()
        .find(|(_, ee, ss)| *ee == e && *ss == s)
        .map(|x| x.0)
        .unwrap_or("")
}

pub fn labels(e: Element) -> (&'static str, &'static str) {
    match e {
        Element::Foot => (FOOT_STRIKE, FOOT_OFF),
        Element::Crutch => (CRUTCH_STRIKE, CRUTCH_OFF),
    }
}

/// Sorted times of the events with this label and side.
pub fn times(events: &[Event], label: &str, side: Side) -> Vec<f64> {
    let mut v: Vec<f64> = events
        .iter()
        .filter(|e| e.label == label && e.context == side.context() && e.time_s.is_finite())
        .map(|e| e.time_s)
        .collect();
    v.sort_by(|a, b| a.partial_cmp(b).unwrap());
    v
}

/// Contact intervals of one element from its strike/off events; the state before the first
/// event and after the last follows from them (an off first means contact from −∞, a strike
/// last contact until +∞). None when the element has no events.
pub fn contact_intervals(events: &[Event], e: Element, s: Side) -> Option<Vec<(f64, f64)>> {
    let (ls, lo) = labels(e);
    let mut ev: Vec<(f64, bool)> = times(events, ls, s).into_iter().map(|t| (t, true)).collect();
    ev.extend(times(events, lo, s).into_iter().map(|t| (t, false)));
    if ev.is_empty() {
        return None;
    }
    ev.sort_by(|a, b| a.0.partial_cmp(&b.0).unwrap());
    let mut out = Vec::new();
    let mut cur = if !ev[0].1 { Some(f64::NEG_INFINITY) } else { None };
    for (t, strike) in ev {
        match (strike, cur) {
            (true, None) => cur = Some(t),
            (false, Some(a)) => {
                out.push((a, t));
                cur = None;
            }
            _ => {}
        }
    }
    if let Some(a) = cur {
        out.push((a, f64::INFINITY));
    }
    Some(out)
}

/// Total length of `iv` inside `[t0, t1]`.
pub fn measure(iv: &[(f64, f64)], t0: f64, t1: f64) -> f64 {
    iv.iter().map(|&(a, b)| (b.min(t1) - a.max(t0)).max(0.0)).sum()
}

pub fn intersect(a: &[(f64, f64)], b: &[(f64, f64)]) -> Vec<(f64, f64)> {
    let mut out = Vec::new();
    for &(a0, a1) in a {
        for &(b0, b1) in b {
            let (s, e) = (a0.max(b0), a1.min(b1));
            if e > s {
                out.push((s, e));
            }
        }
    }
    out
}

pub fn in_contact(iv: &[(f64, f64)], t: f64) -> bool {
    iv.iter().any(|&(a, b)| t >= a && t <= b)
}

pub use gaitlab_mocap::events::{crossings, percentile};

/// Crutch strike / off from the tip markers' heights
/// ([`gaitlab_mocap::events::tip_events`], the one event detector).
pub fn crutch_events_from_markers(
    m: &MarkerData,
    names: &MarkerNames,
    vertical_axis: usize,
    rise_m: f64,
) -> Vec<Event> {
    let tips: Vec<(&str, &str)> = [Side::Left, Side::Right]
        .into_iter()
        .map(|side| (side.context(), names.crutch_tip(side)))
        .collect();
    gaitlab_mocap::events::tip_events(m, &tips, vertical_axis, rise_m)
}

/// Strike / off events of every element in a forces table: where its vertical force crosses
/// `threshold_n` upwards (strike) and downwards (off) ([`gaitlab_mocap::events::force_events`]).
pub fn events_from_forces(forces: &Table, threshold_n: f64, vertical_axis: usize) -> Result<Vec<Event>, ReportError> {
    let t = forces
        .require("time_s")
        .map_err(|e| ReportError::Data(format!("forces: {e}")))?;
    let axis = ["fx", "fy", "fz"][vertical_axis];
    let series: Vec<gaitlab_mocap::events::ForceSeries> = ELEMENTS
        .iter()
        .filter_map(|(name, el, side)| {
            let (strike, off) = labels(*el);
            forces
                .get(&format!("{name}.{axis}"))
                .map(|f| gaitlab_mocap::events::ForceSeries {
                    strike,
                    off,
                    context: side.context(),
                    force_n: f,
                })
        })
        .collect();
    Ok(gaitlab_mocap::events::force_events(t, &series, threshold_n))
}

/// A forces table from named columns of another table (e.g. an OpenSim GRF storage):
/// `map` = `(element, [x column, y column, z column])`.
pub fn forces_from_columns(src: &Table, map: &[(&str, [&str; 3])]) -> Result<Table, ReportError> {
    let mut t = Table::new();
    let time = src.require("time_s").map_err(|e| ReportError::Data(e.to_string()))?;
    t.push("time_s", time.to_vec())
        .map_err(|e| ReportError::Data(e.to_string()))?;
    for (el, cols) in map {
        if !ELEMENTS.iter().any(|(n, _, _)| n == el) {
            return Err(ReportError::Config(format!(
                "force element '{el}': expected one of left_foot, right_foot, left_crutch, right_crutch"
            )));
        }
        for (k, c) in cols.iter().enumerate() {
            let v = src.require(c).map_err(|e| ReportError::Data(format!("forces: {e}")))?;
            t.push(format!("{el}.f{}", ["x", "y", "z"][k]), v.to_vec())
                .map_err(|e| ReportError::Data(e.to_string()))?;
        }
    }
    Ok(t)
}

/// Per-element contact forces from plates: every interval where a plate's vertical force
/// exceeds `threshold_n` goes to the heel or crutch-tip marker horizontally nearest its mean
/// centre of pressure at mid-contact (within 0.25 m); NaN elsewhere. A plate loaded by a foot
/// and a crutch at once cannot be split here (crutch loads are subtracted upstream, §1.7).
pub fn forces_from_plates(
    m: &MarkerData,
    plates: &PlateData,
    geometry: &[ForcePlate],
    names: &MarkerNames,
    vertical_axis: usize,
    threshold_n: f64,
) -> Table {
    let n = plates.n_samples();
    let t: Vec<f64> = (0..n)
        .map(|i| plates.start_time_s + i as f64 / plates.rate_hz)
        .collect();
    let mut cols: Vec<[Vec<f64>; 3]> = ELEMENTS
        .iter()
        .map(|_| [vec![f64::NAN; n], vec![f64::NAN; n], vec![f64::NAN; n]])
        .collect();
    let cands: Vec<(usize, usize)> = ELEMENTS
        .iter()
        .enumerate()
        .filter_map(|(k, (_, el, s))| {
            let name = if *el == Element::Foot {
                names.heel(*s)
            } else {
                names.crutch_tip(*s)
            };
            m.index_of(name).map(|i| (k, i))
        })
        .collect();
    let h: Vec<usize> = (0..3).filter(|&k| k != vertical_axis).collect();
    for (pi, pw) in plates.plates.iter().enumerate() {
        let fv: Vec<f64> = pw.force_n.iter().map(|f| f[vertical_axis].abs()).collect();
        let mut i = 0;
        while i < n {
            if !(fv[i] > threshold_n) {
                i += 1;
                continue;
            }
            let a = i;
            while i < n && fv[i] > threshold_n {
                i += 1;
            }
            let b = i; // [a, b)
            let (mut c, mut k) = ([0.0; 3], 0.0);
            for j in a..b {
                if finite(pw.cop_m[j]) {
                    for q in 0..3 {
                        c[q] += pw.cop_m[j][q];
                    }
                    k += 1.0;
                }
            }
            if k > 0.0 {
                c = [c[0] / k, c[1] / k, c[2] / k];
            } else if let Some(g) = geometry.get(pi) {
                c = g.centre_m();
            } else {
                continue;
            }
            let mid = 0.5 * (t[a] + t[b - 1]);
            let mut best: Option<(usize, f64)> = None;
            for &(k, mi) in &cands {
                let Some(p) = marker_at(m, mi, mid) else { continue };
                let d = h.iter().map(|&q| (p[q] - c[q]).powi(2)).sum::<f64>().sqrt();
                if d < 0.25 && best.is_none_or(|(_, bd)| d < bd) {
                    best = Some((k, d));
                }
            }
            let Some((k, _)) = best else { continue };
            for j in a..b {
                for q in 0..3 {
                    let v = &mut cols[k][q][j];
                    *v = if v.is_nan() {
                        pw.force_n[j][q]
                    } else {
                        *v + pw.force_n[j][q]
                    };
                }
            }
        }
    }
    let mut out = Table::new();
    out.push("time_s", t).expect("fresh table");
    for ((name, _, _), c) in ELEMENTS.iter().zip(cols) {
        if c[0].iter().any(|v| v.is_finite()) {
            for (q, col) in c.into_iter().enumerate() {
                out.push(format!("{name}.f{}", ["x", "y", "z"][q]), col)
                    .expect("same length");
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ev(label: &str, side: &str, t: f64) -> Event {
        Event {
            label: label.into(),
            context: side.into(),
            time_s: t,
            source: "test".into(),
        }
    }

    #[test]
    fn intervals_follow_events_at_the_edges() {
        let e = vec![
            ev(FOOT_OFF, "Left", 0.2),
            ev(FOOT_STRIKE, "Left", 0.7),
            ev(FOOT_OFF, "Left", 1.3),
            ev(FOOT_STRIKE, "Left", 1.8),
        ];
        let iv = contact_intervals(&e, Element::Foot, Side::Left).unwrap();
        assert_eq!(iv, vec![(f64::NEG_INFINITY, 0.2), (0.7, 1.3), (1.8, f64::INFINITY)]);
        assert!((measure(&iv, 0.0, 2.0) - (0.2 + 0.6 + 0.2)).abs() < 1e-12);
        assert!(contact_intervals(&e, Element::Foot, Side::Right).is_none());
        let both = intersect(&iv, &[(0.0, 1.0)]);
        assert_eq!(both, vec![(0.0, 0.2), (0.7, 1.0)]);
    }
}
