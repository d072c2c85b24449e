//! The report's figure sections: changes against the reference, foot and crutch placements,
//! curves over the gait cycle, Gait Profile Score / Movement Analysis Profile.

use std::fmt::Write;

use super::format::{esc, hex};
use super::layout::{base_key, order_of, pretty_base, wanted_curve};
use super::tables::change_table;
use super::{open_section, Group, Report};
use crate::config::{Element, Side};
use crate::params::{CurveKind, Gps, TrialParameters};
use crate::plots::{self, Mark, Rgb, Series};

/// Colours of the left and right side.
const LEFT: Rgb = (204, 40, 40);
const RIGHT: Rgb = (30, 140, 60);

/// An SVG figure, or its error message in its place.
fn push_svg(h: &mut String, svg: Result<String, String>) {
    match svg {
        Ok(svg) => h.push_str(&svg),
        Err(e) => {
            let _ = write!(h, "<p class=\"err\">{}</p>", esc(&e));
        }
    }
}

/// A legend: per item its label, colour and whether its line is dashed.
fn legend(h: &mut String, items: impl Iterator<Item = (String, Rgb, bool)>) {
    h.push_str("<div class=\"legend\">");
    for (l, c, dashed) in items {
        let _ = write!(
            h,
            "<span class=\"item\"><span class=\"swatch{}\" style=\"border-color:{}\"></span>{}</span>",
            if dashed { " dashed" } else { "" },
            hex(c),
            esc(&l)
        );
    }
    h.push_str("</div>");
}

/// The left / right legend.
fn side_legend(h: &mut String) {
    legend(
        h,
        [("Left".to_string(), LEFT, false), ("Right".to_string(), RIGHT, false)].into_iter(),
    );
}

/// The parameters of the change chart and table: the configured ones, or the temporal and
/// spatial ones that have changes.
fn change_keys(r: &Report) -> Vec<String> {
    if !r.cfg.change_parameters.is_empty() {
        return r.cfg.change_parameters.clone();
    }
    let mut v: Vec<String> = Vec::new();
    for c in r
        .changes
        .iter()
        .filter(|c| c.side == Side::None && (c.group == "temporal" || c.group == "spatial"))
    {
        if !v.contains(&c.key) {
            v.push(c.key.clone());
        }
    }
    v
}

/// Changes relative to the reference condition: bar chart and table (when there is a
/// reference and another condition).
pub(super) fn changes(h: &mut String, r: &Report, sec: &mut usize) {
    let keys = change_keys(r);
    if !(r.has_ref && !keys.is_empty() && r.groups.iter().any(|g| g.condition != r.reference)) {
        return;
    }
    let reference = r.reference;
    open_section(
        h,
        sec,
        "class=\"block\"",
        &format!("Changes relative to {}", esc(reference)),
    );
    let cats: Vec<String> = keys
        .iter()
        .map(|k| {
            r.changes
                .iter()
                .find(|c| &c.key == k)
                .map(|c| c.name.clone())
                .unwrap_or(k.clone())
        })
        .collect();
    let series: Vec<(String, Rgb, Vec<f64>)> = r
        .groups
        .iter()
        .filter(|g| g.condition != reference)
        .map(|g| (g.label.clone(), g.color, change_percents(r, g, &keys)))
        .collect();
    h.push_str("<figure class=\"fig\" id=\"fig-changes\">");
    legend(h, series.iter().map(|s| (s.0.clone(), s.1, false)));
    push_svg(
        h,
        plots::bar_chart(
            &format!("Percentage change vs {reference}"),
            "change (%)",
            &cats,
            &series,
            1000,
        ),
    );
    let _ = write!(h, "<figcaption>Change of the mean of each parameter (bilateral: mean of both sides) relative to {}, 100·(X − X<sub>ref</sub>)/|X<sub>ref</sub>|.</figcaption></figure>", esc(reference));
    change_table(h, &r.changes, reference, &keys);
    h.push_str("</section>\n");
}

/// A condition's percentage changes of the given parameters (NaN where there is none).
fn change_percents(r: &Report, g: &Group, keys: &[String]) -> Vec<f64> {
    keys.iter()
        .map(|k| {
            r.changes
                .iter()
                .find(|c| &c.key == k && c.side == Side::None && c.condition == g.condition && c.source == g.source)
                .map_or(f64::NAN, |c| c.percent)
        })
        .collect()
}

/// Foot and crutch placements of the first trial of each condition that has them.
pub(super) fn placements(h: &mut String, r: &Report, sec: &mut usize) {
    if !r
        .groups
        .iter()
        .any(|g| g.trials.iter().any(|&i| !r.params[i].placements.is_empty()))
    {
        return;
    }
    open_section(h, sec, "class=\"block\"", "Foot and crutch placements");
    h.push_str("<div class=\"fig-grid two\" id=\"fig-placements\">");
    for g in &r.groups {
        let Some(&ti) = g.trials.first() else { continue };
        let p = &r.params[ti];
        if !p.placements.is_empty() {
            placement_figure(h, g, p);
        }
    }
    h.push_str("</div>");
    side_legend(h);
    h.push_str("</section>\n");
}

/// The placement plot of one trial with its caption.
fn placement_figure(h: &mut String, g: &Group, p: &TrialParameters) {
    let marks: Vec<Mark> = p
        .placements
        .iter()
        .map(|m| Mark {
            heel: (m.point[0], m.point[1]),
            toe: m.toe.map(|t| (t[0], t[1])),
            crutch: m.element == Element::Crutch,
            color: if m.side == Side::Left { LEFT } else { RIGHT },
        })
        .collect();
    let _ = write!(h, "<figure class=\"panel\">");
    push_svg(
        h,
        plots::placement_plot(&format!("{} – {}", g.label, p.trial), &marks, 560),
    );
    let tm = if p.treadmill {
        " Treadmill: positions in the lab, not on the belt."
    } else {
        ""
    };
    let _ = write!(h, "<figcaption>Transverse plane, walking frame ({}). Feet: heel–toe line at mid-stance; crutch tips: circles at mid-contact.{tm}</figcaption></figure>", esc(&p.frame.method));
}

/// The curve sections: kinematics, joint torques, ground reaction forces (those with curves).
pub(super) fn curves(h: &mut String, r: &Report, sec: &mut usize) {
    for (kind, title, id, caption) in [
        (
            CurveKind::Angle,
            "Kinematics",
            "fig-angles",
            "Joint angles (deg) over the gait cycle: mean ± 1 SD over cycles per condition",
        ),
        (
            CurveKind::Torque,
            "Joint torques",
            "fig-torques",
            "Joint torques in % body weight × height over the gait cycle: mean ± 1 SD",
        ),
        (
            CurveKind::Force,
            "Ground reaction forces",
            "fig-grf",
            "Ground reaction forces of feet and crutches in % body weight over the gait cycle: mean ± 1 SD",
        ),
    ] {
        curve_section(h, r, sec, kind, title, id, caption);
    }
}

/// The curves of one kind that some condition has and the report plots, in plotting order:
/// (key, label, unit).
fn curve_keys(r: &Report, kind: CurveKind) -> Vec<(String, String, String)> {
    let mut keys: Vec<(String, String, String)> = Vec::new();
    for g in &r.groups {
        for c in g
            .curves
            .iter()
            .filter(|c| c.kind == kind && !c.cycles.is_empty() && wanted_curve(r.cfg, &c.key, kind))
        {
            if !keys.iter().any(|k| k.0 == c.key) {
                keys.push((c.key.clone(), c.label.clone(), c.unit.clone()));
            }
        }
    }
    keys.sort_by_key(|k| order_of(&k.0, kind));
    keys
}

/// One section of curve panels, all conditions overlaid in each panel.
fn curve_section(h: &mut String, r: &Report, sec: &mut usize, kind: CurveKind, title: &str, id: &str, caption: &str) {
    let keys = curve_keys(r, kind);
    if keys.is_empty() {
        return;
    }
    open_section(h, sec, "class=\"block curves\"", title);
    legend(
        h,
        r.groups
            .iter()
            .map(|g| (g.label.clone(), g.color, g.source != "experiment")),
    );
    let _ = write!(h, "<div class=\"fig-grid three\" id=\"{id}\">");
    let per_side = r.params.iter().all(|p| p.per_side_cycles);
    for (key, label, unit) in &keys {
        curve_panel(h, r, key, label, unit, per_side);
    }
    h.push_str("</div>");
    let _ = write!(
        h,
        "<p class=\"caption\">{caption}{}. Ticks on the x axis: mean foot off.</p>",
        if kind == CurveKind::Angle && r.params.iter().any(|p| p.gps.is_some()) {
            "; grey band: normative mean ± 1 SD"
        } else {
            ""
        }
    );
    h.push_str("</section>\n");
}

/// The panel of one curve: mean ± SD per condition (predictions dashed), the normative band.
fn curve_panel(h: &mut String, r: &Report, key: &str, label: &str, unit: &str, per_side: bool) {
    let series: Vec<Series> = r
        .groups
        .iter()
        .filter_map(|g| {
            let c = g.curves.iter().find(|c| c.key == key && !c.cycles.is_empty())?;
            Some(Series {
                color: g.color,
                dashed: g.source != "experiment",
                mean: &c.mean,
                sd: &c.sd,
                cycles: if r.cfg.show_cycles { Some(&c.cycles) } else { None },
                foot_off_pct: foot_off(g, c.side, per_side),
            })
        })
        .collect();
    let norm = r
        .groups
        .iter()
        .find_map(|g| g.curves.iter().find(|c| c.key == key && !c.normative_mean.is_empty()))
        .map(|c| (c.normative_mean.clone(), c.normative_sd.clone()));
    let _ = write!(h, "<figure class=\"panel\" data-key=\"{}\">", esc(key));
    push_svg(
        h,
        plots::curve_panel(
            label,
            unit,
            &series,
            norm.as_ref().map(|(a, b)| (a.as_slice(), b.as_slice())),
            (380, 250),
        ),
    );
    h.push_str("</figure>");
}

/// Mean foot off (% cycle) of a side's curve, when the sides have their own cycles.
fn foot_off(g: &Group, side: Side, per_side: bool) -> Option<f64> {
    if !per_side || side == Side::None {
        return None;
    }
    let p = g.params.iter().find(|p| p.key == "stance")?;
    Some(if side == Side::Left { p.left.mean } else { p.right.mean })
}

/// GPS and MAP: one bar chart per condition with a GPS.
pub(super) fn gps_map(h: &mut String, r: &Report, sec: &mut usize) {
    let with_gps: Vec<&Group> = r
        .groups
        .iter()
        .filter(|g| g.trials.iter().any(|&i| r.params[i].gps.is_some()))
        .collect();
    if with_gps.is_empty() {
        return;
    }
    open_section(
        h,
        sec,
        "class=\"block\"",
        "Gait Profile Score and Movement Analysis Profile",
    );
    h.push_str("<div class=\"fig-grid two\" id=\"fig-map\">");
    for g in &with_gps {
        if let Some(gps) = g.trials.iter().find_map(|&i| r.params[i].gps.as_ref()) {
            map_figure(h, g, gps);
        }
    }
    h.push_str("</div>");
    side_legend(h);
    h.push_str("</section>\n");
}

/// The MAP of one condition: the GVS per variable and side, and the GPS, with its caption.
fn map_figure(h: &mut String, g: &Group, gps: &Gps) {
    let mut vars: Vec<String> = Vec::new();
    for m in &gps.map {
        let b = base_key(&m.coordinate);
        if !vars.contains(&b) {
            vars.push(b);
        }
    }
    let val = |b: &str, s: Side| {
        gps.map
            .iter()
            .find(|m| base_key(&m.coordinate) == b && m.side == s)
            .map_or(f64::NAN, |m| m.value)
    };
    let mut cats: Vec<String> = vars.iter().map(|v| pretty_base(v)).collect();
    cats.push("GPS".into());
    let mut l: Vec<f64> = vars.iter().map(|v| val(v, Side::Left)).collect();
    let mut rt: Vec<f64> = vars.iter().map(|v| val(v, Side::Right)).collect();
    l.push(gps.left);
    rt.push(gps.right);
    let series = vec![("Left".to_string(), LEFT, l), ("Right".to_string(), RIGHT, rt)];
    h.push_str("<figure class=\"panel\">");
    push_svg(
        h,
        plots::bar_chart(
            &format!("MAP – {} (GPS {:.1}°)", g.label, gps.overall),
            "gait variable score (deg)",
            &cats,
            &series,
            560,
        ),
    );
    let _ = write!(h, "<figcaption>Normative data: {}. GVS = RMS over 51 points (2 % steps) of the difference from the normative mean, averaged over cycles; GPS = RMS of the GVS (Baker et al. 2009). Overall GPS {:.2}°, left {:.2}°, right {:.2}°.</figcaption></figure>", esc(&gps.normative), gps.overall, gps.left, gps.right);
}

/// Ground contact model: per solved cycle and foot, the contact model's force components
/// (solid) against the plates' (dashed), with the RMSE where the plates measure.
pub(super) fn contact(h: &mut String, r: &Report, sec: &mut usize) {
    if r.meta.contact.is_empty() {
        return;
    }
    const MODEL: Rgb = (31, 119, 180);
    const PLATES: Rgb = (40, 44, 52);
    open_section(h, sec, "class=\"block contact\" id=\"contact\"", "Ground contact model");
    legend(
        h,
        [
            ("contact model".to_string(), MODEL, false),
            ("force plates".to_string(), PLATES, true),
        ]
        .into_iter(),
    );
    for c in &r.meta.contact {
        let _ = write!(
            h,
            "<h3>{} – {}: contact model against the plates, RMSE {:.1} N (forces), {:.1} N·m (moments)</h3>",
            esc(&c.trial),
            esc(&c.source),
            c.rmse_force_n,
            c.rmse_moment_nm
        );
        let _ = write!(h, "<div class=\"fig-grid three\" data-trial=\"{}\">", esc(&c.trial));
        let zeros = vec![0.0; c.percent.len()];
        for f in &c.feet {
            for (k, axis) in ["x (forward)", "y (vertical)", "z (lateral)"].iter().enumerate() {
                let series = [
                    Series {
                        color: MODEL,
                        dashed: false,
                        mean: &f.model_n[k],
                        sd: &zeros,
                        cycles: None,
                        foot_off_pct: None,
                    },
                    Series {
                        color: PLATES,
                        dashed: true,
                        mean: &f.measured_n[k],
                        sd: &zeros,
                        cycles: None,
                        foot_off_pct: None,
                    },
                ];
                let _ = write!(h, "<figure class=\"panel\" data-key=\"{}_{k}\">", esc(&f.body));
                push_svg(
                    h,
                    plots::curve_panel(&format!("{} force {axis}", f.body), "N", &series, None, (380, 250)),
                );
                h.push_str("</figure>");
            }
        }
        h.push_str("</div>");
    }
    h.push_str(
        "<p class=\"caption\">Ground reaction forces on each foot (N, ground frame: x forward, y up, z lateral) over the solved window: the calibrated contact model at the dynamically consistent motion against the force plates.</p></section>\n",
    );
}
