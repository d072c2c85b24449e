//! The clinical report: one self-contained HTML file (inline CSS and SVG, no script, no
//! network resource), A4 print stylesheet.

use std::collections::BTreeMap;
use std::fmt::Write;

use serde::{Deserialize, Serialize};

use crate::config::{Element, MotionType, ReportConfig, Side};
use crate::output::{changes, ParamChange};
use crate::params::{curve_from_cycles, Curve, CurveKind, Parameter, Stat, TrialParameters};
use crate::plots::{self, Mark, Rgb, Series};

/// Session facts printed in the header.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct ReportMeta {
    pub subject_id: String,
    pub session: String,
    /// Free text (capture date).
    pub date: String,
    pub mass_kg: f64,
    pub height_m: f64,
    /// Extra lines for the methods section (e.g. model, filter settings).
    pub notes: Vec<String>,
}

const PALETTE: [Rgb; 7] = [
    (40, 44, 52),
    (31, 119, 180),
    (214, 96, 38),
    (44, 160, 44),
    (148, 103, 189),
    (23, 190, 207),
    (188, 128, 34),
];
const LEFT: Rgb = (204, 40, 40);
const RIGHT: Rgb = (30, 140, 60);

fn esc(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

fn hex(c: Rgb) -> String {
    format!("#{:02x}{:02x}{:02x}", c.0, c.1, c.2)
}

fn decimals(unit: &str) -> usize {
    match unit {
        "s" | "m" => 3,
        "m/s" | "%BW·H" => 2,
        _ => 1,
    }
}

/// Fixed decimals, with a rounded −0 printed as 0.
fn fmt(v: f64, unit: &str) -> String {
    signed(v, decimals(unit), false)
}

fn signed(v: f64, d: usize, plus: bool) -> String {
    if !v.is_finite() {
        return "–".into();
    }
    let s = format!("{:.*}", d, v);
    let zero = s.trim_start_matches('-').chars().all(|c| c == '0' || c == '.');
    if zero {
        format!("{:.*}", d, 0.0)
    } else if plus && v > 0.0 {
        format!("+{s}")
    } else {
        s
    }
}

fn fmt_sd(s: &Stat, unit: &str) -> String {
    if !s.mean.is_finite() {
        return "–".into();
    }
    if s.sd.is_finite() && s.n > 1 {
        format!("{} ± {}", fmt(s.mean, unit), fmt(s.sd, unit))
    } else {
        fmt(s.mean, unit)
    }
}

/// Trials of one condition and source pooled: per-cycle values concatenated.
struct Group {
    label: String,
    condition: String,
    source: String,
    color: Rgb,
    trials: Vec<usize>,
    params: Vec<Parameter>,
    curves: Vec<Curve>,
}

fn pool_stat(v: &[&Stat]) -> Stat {
    let mut all = Vec::new();
    for s in v {
        if s.per_cycle.is_empty() && s.mean.is_finite() {
            all.push(s.mean);
        } else {
            all.extend(s.per_cycle.iter().copied());
        }
    }
    Stat::of(all)
}

fn pool(params: &[&TrialParameters], si: &crate::si::Formula) -> (Vec<Parameter>, Vec<Curve>) {
    let mut order: Vec<&Parameter> = Vec::new();
    for p in params {
        for q in &p.parameters {
            if !order.iter().any(|o| o.key == q.key) {
                order.push(q);
            }
        }
    }
    let mut out = Vec::new();
    for proto in order {
        let qs: Vec<&Parameter> = params.iter().filter_map(|p| p.get(&proto.key)).collect();
        let left = pool_stat(&qs.iter().map(|q| &q.left).collect::<Vec<_>>());
        let right = pool_stat(&qs.iter().map(|q| &q.right).collect::<Vec<_>>());
        let value = if proto.bilateral {
            let mean = match (left.mean.is_finite(), right.mean.is_finite()) {
                (true, true) => 0.5 * (left.mean + right.mean),
                (true, false) => left.mean,
                (false, true) => right.mean,
                _ => f64::NAN,
            };
            let pooled = Stat::of(left.per_cycle.iter().chain(&right.per_cycle).copied().collect());
            Stat {
                mean,
                sd: pooled.sd,
                n: pooled.n,
                per_cycle: Vec::new(),
            }
        } else {
            pool_stat(&qs.iter().map(|q| &q.value).collect::<Vec<_>>())
        };
        let s = if proto.bilateral {
            si.eval(right.mean, left.mean)
        } else {
            f64::NAN
        };
        out.push(Parameter {
            left,
            right,
            value,
            si: s,
            ..proto.clone()
        });
    }
    let mut curves: Vec<Curve> = Vec::new();
    for p in params {
        for c in &p.curves {
            if let Some(e) = curves.iter_mut().find(|e| e.key == c.key) {
                e.cycles.extend(c.cycles.iter().cloned());
            } else {
                curves.push(c.clone());
            }
        }
    }
    let curves = curves
        .into_iter()
        .map(|c| Curve {
            normative_mean: c.normative_mean.clone(),
            normative_sd: c.normative_sd.clone(),
            ..curve_from_cycles(c.key, c.label, c.kind, c.side, c.unit, c.cycles)
        })
        .collect();
    (out, curves)
}

const CLINICAL_ORDER: [&str; 20] = [
    "pelvis_tilt",
    "pelvis_list",
    "pelvis_rotation",
    "hip_flexion",
    "hip_adduction",
    "hip_rotation",
    "knee_angle",
    "ankle_angle",
    "subtalar_angle",
    "lumbar_extension",
    "lumbar_bending",
    "lumbar_rotation",
    "arm_flex",
    "arm_add",
    "arm_rot",
    "elbow_flex",
    "pro_sup",
    "foot_progression",
    "mtp_angle",
    "wrist_flex",
];

fn base_key(k: &str) -> String {
    let k = k.strip_suffix("_moment").unwrap_or(k);
    k.strip_suffix("_r")
        .or_else(|| k.strip_suffix("_l"))
        .unwrap_or(k)
        .to_string()
}

fn order_of(key: &str, kind: CurveKind) -> (usize, usize, u8) {
    let side = Side::of_name(key);
    let s = match side {
        Side::Left => 0,
        Side::Right => 1,
        Side::None => 0,
    };
    if kind == CurveKind::Force {
        let el = if key.contains("crutch") { 1 } else { 0 };
        let comp = if key.ends_with("vertical") {
            0
        } else if key.ends_with(".ap") {
            1
        } else {
            2
        };
        return (el * 3 + comp, 0, s);
    }
    let b = base_key(key);
    (CLINICAL_ORDER.iter().position(|c| *c == b).unwrap_or(99), b.len(), s)
}

fn wanted_curve(cfg: &ReportConfig, key: &str, kind: CurveKind) -> bool {
    if cfg.curves.is_empty() {
        let b = base_key(key);
        match kind {
            CurveKind::Force => !key.ends_with("crutch.ml"),
            _ => {
                !(key.ends_with("_tx") || key.ends_with("_ty") || key.ends_with("_tz") || key.ends_with("_force"))
                    && CLINICAL_ORDER[..17].contains(&b.as_str())
            }
        }
    } else {
        cfg.curves.iter().any(|c| c == key)
    }
}

fn foot_off(g: &Group, side: Side, per_side: bool) -> Option<f64> {
    if !per_side || side == Side::None {
        return None;
    }
    let p = g.params.iter().find(|p| p.key == "stance")?;
    Some(if side == Side::Left { p.left.mean } else { p.right.mean })
}

/// Render the report of all trials (one or more per condition; predictions marked by their
/// `source`). Conditions appear in the order given, the reference condition first.
pub fn render_html(meta: &ReportMeta, params: &[TrialParameters], cfg: &ReportConfig) -> String {
    let reference = cfg.reference_condition.as_str();
    let si_text = params
        .first()
        .map(|p| p.si_formula.clone())
        .unwrap_or_else(|| crate::si::DEFAULT_SI.to_string());
    let si = crate::si::Formula::parse(&si_text).unwrap_or_else(|_| crate::si::Formula::default_si());
    // groups by (condition, source), reference first
    let mut keys: Vec<(String, String)> = Vec::new();
    for c in crate::output::conditions(params, reference) {
        for p in params.iter().filter(|p| p.condition == c) {
            let k = (p.condition.clone(), p.source.clone());
            if !keys.contains(&k) {
                keys.push(k);
            }
        }
    }
    let mut groups: Vec<Group> = Vec::new();
    let mut cond_color: BTreeMap<String, Rgb> = BTreeMap::new();
    for (cond, source) in &keys {
        let n = cond_color.len();
        let color = *cond_color.entry(cond.clone()).or_insert(PALETTE[n % PALETTE.len()]);
        let trials: Vec<usize> = params
            .iter()
            .enumerate()
            .filter(|(_, p)| &p.condition == cond && &p.source == source)
            .map(|(i, _)| i)
            .collect();
        let ps: Vec<&TrialParameters> = trials.iter().map(|&i| &params[i]).collect();
        let (pp, cc) = pool(&ps, &si);
        let label = if source == "experiment" {
            cond.clone()
        } else {
            format!("{cond} ({source})")
        };
        groups.push(Group {
            label,
            condition: cond.clone(),
            source: source.clone(),
            color,
            trials,
            params: pp,
            curves: cc,
        });
    }
    let ch = changes(params, reference);
    let has_ref = params.iter().any(|p| p.condition == reference);

    let mut h = String::with_capacity(1 << 20);
    h.push_str("<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n");
    h.push_str("<meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">\n");
    let _ = writeln!(
        h,
        "<title>{}</title>",
        esc(&format!("{} – {}", cfg.title, meta.subject_id))
    );
    h.push_str("<style>\n");
    h.push_str(CSS);
    h.push_str("</style>\n</head>\n<body>\n<main class=\"report\">\n");

    // ---- header
    h.push_str("<header class=\"masthead\" id=\"report-header\">\n<div class=\"title\">");
    let _ = write!(h, "<h1>{}</h1><div class=\"subtitle\">Instrumented gait analysis · spatiotemporal, kinematic and kinetic parameters</div>", esc(&cfg.title));
    h.push_str("</div>\n<div class=\"brand\">gaitlab ");
    h.push_str(env!("CARGO_PKG_VERSION"));
    h.push_str("</div>\n</header>\n");
    h.push_str("<section class=\"patient\" id=\"patient\"><dl>");
    let bmi = if meta.height_m > 0.0 {
        meta.mass_kg / (meta.height_m * meta.height_m)
    } else {
        f64::NAN
    };
    let cond_list: Vec<String> = groups.iter().map(|g| g.label.clone()).collect();
    let motions: Vec<&str> = {
        let mut v: Vec<&str> = params.iter().map(|p| motion_label(p.motion)).collect();
        v.dedup();
        v
    };
    for (k, v) in [
        ("Subject", esc(&meta.subject_id)),
        ("Session", esc(&meta.session)),
        ("Date", esc(&meta.date)),
        ("Body mass", format!("{:.1} kg", meta.mass_kg)),
        ("Height", format!("{:.2} m", meta.height_m)),
        ("BMI", format!("{bmi:.1} kg/m²")),
        ("Walking", esc(&motions.join(", "))),
        ("Conditions", esc(&cond_list.join(", "))),
        ("Reference", esc(reference)),
        (
            "Trials / cycles",
            format!(
                "{} / {}",
                params.len(),
                params.iter().map(|p| p.cycles.len()).sum::<usize>()
            ),
        ),
    ] {
        let _ = write!(
            h,
            "<div><dt>{k}</dt><dd>{}</dd></div>",
            if v.is_empty() { "–".into() } else { v }
        );
    }
    h.push_str("</dl></section>\n");

    // ---- summary cards
    h.push_str("<section class=\"summary\" id=\"summary\">\n");
    for g in &groups {
        let _ = write!(h, "<div class=\"card\" style=\"border-top-color:{}\"><div class=\"card-title\">{}</div><div class=\"card-body\">", hex(g.color), esc(&g.label));
        for (key, label) in [
            ("speed", "Speed"),
            ("cadence", "Cadence"),
            ("stride_length", "Stride"),
            ("cycle_duration", "Cycle"),
        ] {
            if let Some(p) = g.params.iter().find(|p| p.key == key) {
                let _ = write!(h, "<div class=\"kv\"><span class=\"k\">{label}</span><span class=\"v\">{}</span><span class=\"u\">{}</span></div>", fmt(p.value.mean, &p.unit), esc(&p.unit));
            }
        }
        if let Some(gps) = g.trials.iter().find_map(|&i| params[i].gps.as_ref()) {
            let _ = write!(h, "<div class=\"kv\"><span class=\"k\">GPS</span><span class=\"v\">{:.1}</span><span class=\"u\">deg</span></div>", gps.overall);
        }
        h.push_str("</div></div>\n");
    }
    h.push_str("</section>\n");

    // ---- parameter tables
    let mut sec = 1;
    for (group, title, id) in [
        ("temporal", "Temporal parameters", "stp-table"),
        ("spatial", "Spatial parameters", "spatial-table"),
        ("kinematic", "Kinematic parameters", "kinematic-table"),
        ("kinetic", "Kinetic parameters", "kinetic-table"),
    ] {
        let keys: Vec<&Parameter> = {
            let mut v: Vec<&Parameter> = Vec::new();
            for g in &groups {
                for p in g.params.iter().filter(|p| p.group == group) {
                    if !v.iter().any(|q| q.key == p.key) {
                        v.push(p);
                    }
                }
            }
            v
        };
        if keys.is_empty() {
            continue;
        }
        let _ = writeln!(
            h,
            "<section class=\"block\"><h2><span class=\"num\">{sec}</span>{title}</h2>"
        );
        sec += 1;
        let _ = write!(h, "<table class=\"params\" id=\"{id}\"><colgroup><col style=\"width:22%\"><col style=\"width:8%\"><col style=\"width:15%\"><col style=\"width:13%\"><col style=\"width:13%\"><col style=\"width:13%\"><col style=\"width:7%\"><col style=\"width:9%\"></colgroup><thead><tr><th class=\"pname\">Parameter</th><th>Unit</th><th>Condition</th><th class=\"side-l\">Left</th><th class=\"side-r\">Right</th><th>Mean ± SD</th><th>SI (%)</th>");
        if has_ref {
            let _ = write!(h, "<th>Δ vs {} (%)</th>", esc(reference));
        }
        h.push_str("</tr></thead><tbody>\n");
        for proto in keys {
            let rows: Vec<(&Group, &Parameter)> = groups
                .iter()
                .filter_map(|g| g.params.iter().find(|p| p.key == proto.key).map(|p| (g, p)))
                .collect();
            for (i, (g, p)) in rows.iter().enumerate() {
                h.push_str(if i == 0 { "<tr class=\"first\">" } else { "<tr>" });
                if i == 0 {
                    let _ = write!(h, "<td class=\"pname\" rowspan=\"{}\" title=\"{}\">{}</td><td class=\"unit\" rowspan=\"{}\">{}</td>", rows.len(), esc(&p.definition), esc(&p.name), rows.len(), esc(&p.unit));
                }
                let _ = write!(
                    h,
                    "<td class=\"cond\"><span class=\"chip\" style=\"background:{}\"></span>{}</td>",
                    hex(g.color),
                    esc(&g.label)
                );
                if p.bilateral {
                    let _ = write!(
                        h,
                        "<td class=\"num\">{}</td><td class=\"num\">{}</td>",
                        fmt_sd(&p.left, &p.unit),
                        fmt_sd(&p.right, &p.unit)
                    );
                } else {
                    h.push_str("<td class=\"num na\"></td><td class=\"num na\"></td>");
                }
                let _ = write!(h, "<td class=\"num strong\">{}</td>", fmt_sd(&p.value, &p.unit));
                let _ = write!(
                    h,
                    "<td class=\"num\">{}</td>",
                    if p.si.is_finite() {
                        signed(p.si, 1, true)
                    } else {
                        String::new()
                    }
                );
                if has_ref {
                    let c = ch.iter().find(|c| {
                        c.key == p.key && c.side == Side::None && c.condition == g.condition && c.source == g.source
                    });
                    let txt = match c {
                        Some(c) if c.percent.is_finite() => {
                            let t = signed(c.percent, 1, true);
                            let cls = if t.starts_with('+') {
                                "up"
                            } else if t.starts_with('-') {
                                "down"
                            } else {
                                ""
                            };
                            format!("<span class=\"{cls}\">{t}</span>")
                        }
                        _ if g.condition == reference => "ref".into(),
                        _ => String::new(),
                    };
                    let _ = write!(h, "<td class=\"num\">{txt}</td>");
                }
                h.push_str("</tr>\n");
            }
        }
        h.push_str("</tbody></table></section>\n");
    }

    // ---- changes vs reference
    let change_keys: Vec<String> = if cfg.change_parameters.is_empty() {
        let mut v: Vec<String> = Vec::new();
        for c in ch
            .iter()
            .filter(|c| c.side == Side::None && (c.group == "temporal" || c.group == "spatial"))
        {
            if !v.contains(&c.key) {
                v.push(c.key.clone());
            }
        }
        v
    } else {
        cfg.change_parameters.clone()
    };
    if has_ref && !change_keys.is_empty() && groups.iter().any(|g| g.condition != reference) {
        let _ = writeln!(
            h,
            "<section class=\"block\"><h2><span class=\"num\">{sec}</span>Changes relative to {}</h2>",
            esc(reference)
        );
        sec += 1;
        let cats: Vec<String> = change_keys
            .iter()
            .map(|k| {
                ch.iter()
                    .find(|c| &c.key == k)
                    .map(|c| c.name.clone())
                    .unwrap_or(k.clone())
            })
            .collect();
        let series: Vec<(String, Rgb, Vec<f64>)> = groups
            .iter()
            .filter(|g| g.condition != reference)
            .map(|g| {
                let v = change_keys
                    .iter()
                    .map(|k| {
                        ch.iter()
                            .find(|c| {
                                &c.key == k
                                    && c.side == Side::None
                                    && c.condition == g.condition
                                    && c.source == g.source
                            })
                            .map_or(f64::NAN, |c| c.percent)
                    })
                    .collect();
                (g.label.clone(), g.color, v)
            })
            .collect();
        h.push_str("<figure class=\"fig\" id=\"fig-changes\">");
        legend(&mut h, series.iter().map(|s| (s.0.clone(), s.1, false)));
        match plots::bar_chart(
            &format!("Percentage change vs {reference}"),
            "change (%)",
            &cats,
            &series,
            1000,
        ) {
            Ok(svg) => h.push_str(&svg),
            Err(e) => {
                let _ = write!(h, "<p class=\"err\">{}</p>", esc(&e));
            }
        }
        let _ = write!(h, "<figcaption>Change of the mean of each parameter (bilateral: mean of both sides) relative to {}, 100·(X − X<sub>ref</sub>)/|X<sub>ref</sub>|.</figcaption></figure>", esc(reference));
        change_table(&mut h, &ch, reference, &change_keys);
        h.push_str("</section>\n");
    }

    // ---- placements
    if groups
        .iter()
        .any(|g| g.trials.iter().any(|&i| !params[i].placements.is_empty()))
    {
        let _ = writeln!(
            h,
            "<section class=\"block\"><h2><span class=\"num\">{sec}</span>Foot and crutch placements</h2>"
        );
        sec += 1;
        h.push_str("<div class=\"fig-grid two\" id=\"fig-placements\">");
        for g in &groups {
            let Some(&ti) = g.trials.first() else { continue };
            let p = &params[ti];
            if p.placements.is_empty() {
                continue;
            }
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
            match plots::placement_plot(&format!("{} – {}", g.label, p.trial), &marks, 560) {
                Ok(svg) => h.push_str(&svg),
                Err(e) => {
                    let _ = write!(h, "<p class=\"err\">{}</p>", esc(&e));
                }
            }
            let tm = if p.treadmill {
                " Treadmill: positions in the lab, not on the belt."
            } else {
                ""
            };
            let _ = write!(h, "<figcaption>Transverse plane, walking frame ({}). Feet: heel–toe line at mid-stance; crutch tips: circles at mid-contact.{tm}</figcaption></figure>", esc(&p.frame.method));
        }
        h.push_str("</div>");
        legend(
            &mut h,
            [("Left".to_string(), LEFT, false), ("Right".to_string(), RIGHT, false)].into_iter(),
        );
        h.push_str("</section>\n");
    }

    // ---- curves
    let per_side = params.iter().all(|p| p.per_side_cycles);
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
        let mut keys: Vec<(String, String, String)> = Vec::new();
        for g in &groups {
            for c in g
                .curves
                .iter()
                .filter(|c| c.kind == kind && !c.cycles.is_empty() && wanted_curve(cfg, &c.key, kind))
            {
                if !keys.iter().any(|k| k.0 == c.key) {
                    keys.push((c.key.clone(), c.label.clone(), c.unit.clone()));
                }
            }
        }
        if keys.is_empty() {
            continue;
        }
        keys.sort_by_key(|k| order_of(&k.0, kind));
        let _ = writeln!(
            h,
            "<section class=\"block curves\"><h2><span class=\"num\">{sec}</span>{title}</h2>"
        );
        sec += 1;
        legend(
            &mut h,
            groups
                .iter()
                .map(|g| (g.label.clone(), g.color, g.source != "experiment")),
        );
        let _ = write!(h, "<div class=\"fig-grid three\" id=\"{id}\">");
        for (key, label, unit) in &keys {
            let series: Vec<Series> = groups
                .iter()
                .filter_map(|g| {
                    let c = g.curves.iter().find(|c| &c.key == key && !c.cycles.is_empty())?;
                    Some(Series {
                        color: g.color,
                        dashed: g.source != "experiment",
                        mean: &c.mean,
                        sd: &c.sd,
                        cycles: if cfg.show_cycles { Some(&c.cycles) } else { None },
                        foot_off_pct: foot_off(g, c.side, per_side),
                    })
                })
                .collect();
            let norm = groups
                .iter()
                .find_map(|g| g.curves.iter().find(|c| &c.key == key && !c.normative_mean.is_empty()))
                .map(|c| (c.normative_mean.clone(), c.normative_sd.clone()));
            let _ = write!(h, "<figure class=\"panel\" data-key=\"{}\">", esc(key));
            match plots::curve_panel(
                label,
                unit,
                &series,
                norm.as_ref().map(|(a, b)| (a.as_slice(), b.as_slice())),
                (380, 250),
            ) {
                Ok(svg) => h.push_str(&svg),
                Err(e) => {
                    let _ = write!(h, "<p class=\"err\">{}</p>", esc(&e));
                }
            }
            h.push_str("</figure>");
        }
        h.push_str("</div>");
        let _ = write!(
            h,
            "<p class=\"caption\">{caption}{}. Ticks on the x axis: mean foot off.</p>",
            if kind == CurveKind::Angle && params.iter().any(|p| p.gps.is_some()) {
                "; grey band: normative mean ± 1 SD"
            } else {
                ""
            }
        );
        h.push_str("</section>\n");
    }

    // ---- GPS / MAP
    let with_gps: Vec<&Group> = groups
        .iter()
        .filter(|g| g.trials.iter().any(|&i| params[i].gps.is_some()))
        .collect();
    if !with_gps.is_empty() {
        let _ = writeln!(h, "<section class=\"block\"><h2><span class=\"num\">{sec}</span>Gait Profile Score and Movement Analysis Profile</h2>");
        sec += 1;
        h.push_str("<div class=\"fig-grid two\" id=\"fig-map\">");
        for g in &with_gps {
            let Some(gps) = g.trials.iter().find_map(|&i| params[i].gps.as_ref()) else {
                continue;
            };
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
            let mut r: Vec<f64> = vars.iter().map(|v| val(v, Side::Right)).collect();
            l.push(gps.left);
            r.push(gps.right);
            let series = vec![("Left".to_string(), LEFT, l), ("Right".to_string(), RIGHT, r)];
            h.push_str("<figure class=\"panel\">");
            match plots::bar_chart(
                &format!("MAP – {} (GPS {:.1}°)", g.label, gps.overall),
                "gait variable score (deg)",
                &cats,
                &series,
                560,
            ) {
                Ok(svg) => h.push_str(&svg),
                Err(e) => {
                    let _ = write!(h, "<p class=\"err\">{}</p>", esc(&e));
                }
            }
            let _ = write!(h, "<figcaption>Normative data: {}. GVS = RMS over 51 points (2 % steps) of the difference from the normative mean, averaged over cycles; GPS = RMS of the GVS (Baker et al. 2009). Overall GPS {:.2}°, left {:.2}°, right {:.2}°.</figcaption></figure>", esc(&gps.normative), gps.overall, gps.left, gps.right);
        }
        h.push_str("</div>");
        legend(
            &mut h,
            [("Left".to_string(), LEFT, false), ("Right".to_string(), RIGHT, false)].into_iter(),
        );
        h.push_str("</section>\n");
    }

    // ---- definitions and methods
    let _ = writeln!(h, "<section class=\"block definitions\" id=\"definitions\"><h2><span class=\"num\">{sec}</span>Definitions and methods</h2>");
    h.push_str(
        "<table class=\"defs\"><thead><tr><th>Parameter</th><th>Unit</th><th>Definition</th></tr></thead><tbody>",
    );
    let mut seen: Vec<&str> = Vec::new();
    for g in &groups {
        for p in &g.params {
            if seen.contains(&p.key.as_str()) {
                continue;
            }
            seen.push(&p.key);
            let _ = write!(
                h,
                "<tr><td>{}</td><td>{}</td><td>{}</td></tr>",
                esc(&p.name),
                esc(&p.unit),
                esc(&p.definition)
            );
        }
    }
    h.push_str("</tbody></table>\n<ul class=\"methods\">");
    let _ = write!(h, "<li>Symmetry index: SI = <code>{}</code> %, R = right, L = left (0 = symmetric; positive = right larger).</li>", esc(&si_text));
    h.push_str("<li>Gait cycles: normal walking LHS→LHS, crutch walking RCO→RCO, crutch + orthosis (healthy) LCO→LCO, (SCI) LTO→LTO unless configured otherwise; side-specific values of normal walking over each side's own foot-strike cycles. Curves are time-normalised to 0–100 % (101 points).</li>");
    h.push_str("<li>Changes: 100·(X − X<sub>ref</sub>)/|X<sub>ref</sub>| of condition means; trials of one condition are pooled cycle by cycle.</li>");
    for p in params {
        let cyc: Vec<String> = p
            .cycles
            .iter()
            .map(|c| format!("{:.2}–{:.2} s", c.start_s, c.end_s))
            .collect();
        let _ = write!(
            h,
            "<li><b>{}</b> ({}, {}): {} cycle(s) {} from {}; walking direction: {}.{}</li>",
            esc(&p.trial),
            esc(&p.condition),
            esc(&p.source),
            p.cycles.len(),
            esc(&cyc.join(", ")),
            esc(p.cycles.first().map_or("–", |c| c.event.as_str())),
            esc(&p.frame.method),
            p.notes.iter().map(|n| format!(" {}.", esc(n))).collect::<String>()
        );
    }
    for n in &meta.notes {
        let _ = write!(h, "<li>{}</li>", esc(n));
    }
    h.push_str("</ul></section>\n");
    h.push_str("<footer class=\"foot\">Generated by gaitlab ");
    h.push_str(env!("CARGO_PKG_VERSION"));
    h.push_str(" · self-contained report (no external resources)</footer>\n</main>\n</body>\n</html>\n");
    h
}

fn motion_label(m: MotionType) -> &'static str {
    match m {
        MotionType::Normal => "normal",
        MotionType::Crutch => "crutches",
        MotionType::CrutchOrthosis => "crutches + orthoses",
        MotionType::CrutchOrthosisSci => "crutches + orthoses (SCI)",
    }
}

fn pretty_base(b: &str) -> String {
    let mut s = b.replace('_', " ");
    if let Some(f) = s.get_mut(0..1) {
        f.make_ascii_uppercase();
    }
    s
}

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

fn change_table(h: &mut String, ch: &[ParamChange], reference: &str, keys: &[String]) {
    let rows: Vec<&ParamChange> = ch
        .iter()
        .filter(|c| c.side == Side::None && keys.contains(&c.key))
        .collect();
    if rows.is_empty() {
        return;
    }
    let _ = write!(h, "<table class=\"params compact\" id=\"changes-table\"><colgroup><col style=\"width:22%\"><col style=\"width:8%\"><col style=\"width:15%\"><col style=\"width:13%\"><col style=\"width:13%\"><col style=\"width:13%\"><col style=\"width:16%\"></colgroup><thead><tr><th class=\"pname\">Parameter</th><th>Unit</th><th>Condition</th><th>{}</th><th>Value</th><th>Difference</th><th>Change (%)</th></tr></thead><tbody>", esc(reference));
    for c in rows {
        let label = if c.source == "experiment" {
            c.condition.clone()
        } else {
            format!("{} ({})", c.condition, c.source)
        };
        let _ = write!(
            h,
            "<tr><td class=\"pname\">{}</td><td class=\"unit\">{}</td><td>{}</td><td class=\"num\">{}</td><td class=\"num\">{}</td><td class=\"num\">{}</td><td class=\"num\">{}</td></tr>",
            esc(&c.name),
            esc(&c.unit),
            esc(&label),
            fmt(c.reference, &c.unit),
            fmt(c.value, &c.unit),
            signed(c.difference, decimals(&c.unit), true),
            signed(c.percent, 1, true)
        );
    }
    h.push_str("</tbody></table>");
}

const CSS: &str = r#"
:root { --ink:#1e242c; --muted:#5a6069; --rule:#d6dae0; --band:#f4f6f8; --accent:#1f4e79; }
* { box-sizing: border-box; }
html { background:#e9ecef; }
body { margin:0; color:var(--ink); font-family:"Helvetica Neue", Helvetica, Arial, "Liberation Sans", "DejaVu Sans", sans-serif; font-size:13px; line-height:1.4; }
.report { max-width:1180px; margin:0 auto; background:#fff; padding:28px 40px 24px; min-height:100vh; }
.masthead { display:flex; justify-content:space-between; align-items:flex-end; border-bottom:3px solid var(--accent); padding-bottom:10px; }
.masthead h1 { margin:0; font-size:26px; letter-spacing:0.3px; color:var(--accent); font-weight:700; }
.subtitle { color:var(--muted); font-size:13px; margin-top:2px; }
.brand { color:var(--muted); font-size:12px; text-transform:uppercase; letter-spacing:1px; }
.patient dl { display:grid; grid-template-columns:repeat(5, 1fr); gap:0; margin:14px 0 8px; border:1px solid var(--rule); border-radius:4px; overflow:hidden; }
.patient dl div { padding:6px 10px; border-right:1px solid var(--rule); border-bottom:1px solid var(--rule); background:#fafbfc; }
.patient dt { font-size:10.5px; text-transform:uppercase; letter-spacing:0.6px; color:var(--muted); }
.patient dd { margin:1px 0 0; font-weight:600; font-size:13.5px; }
.summary { display:flex; gap:12px; margin:12px 0 6px; flex-wrap:wrap; }
.card { flex:1 1 200px; border:1px solid var(--rule); border-top:4px solid var(--accent); border-radius:4px; padding:8px 12px; }
.card-title { font-weight:700; font-size:14px; margin-bottom:4px; }
.card-body { display:flex; flex-wrap:wrap; gap:4px 16px; }
.kv { display:flex; align-items:baseline; gap:4px; }
.kv .k { color:var(--muted); font-size:11px; text-transform:uppercase; letter-spacing:0.4px; }
.kv .v { font-size:17px; font-weight:700; font-variant-numeric:tabular-nums; }
.kv .u { color:var(--muted); font-size:11px; }
h2 { font-size:16px; margin:20px 0 8px; padding-bottom:4px; border-bottom:1px solid var(--rule); color:var(--accent); }
h2 .num { display:inline-block; min-width:22px; height:22px; line-height:22px; text-align:center; border-radius:11px; background:var(--accent); color:#fff; font-size:12px; margin-right:8px; }
table.params, table.defs { width:100%; border-collapse:collapse; font-size:12px; }
table.params { table-layout:fixed; }
table.params td.cond { overflow:hidden; text-overflow:ellipsis; }
table.params th, table.defs th { text-align:left; font-weight:600; color:var(--muted); font-size:11px; text-transform:uppercase; letter-spacing:0.4px; border-bottom:2px solid var(--rule); padding:4px 6px; background:var(--band); }
table.params td, table.defs td { padding:3px 6px; border-bottom:1px solid #eceef1; vertical-align:top; }
table.params tr.first td { border-top:1px solid var(--rule); }
td.pname { font-weight:600; }
td.unit { color:var(--muted); white-space:nowrap; }
td.num, th.num { text-align:right; font-variant-numeric:tabular-nums; white-space:nowrap; }
table.params th:nth-child(n+4) { text-align:right; }
td.strong { font-weight:700; }
td.cond { white-space:nowrap; }
.chip { display:inline-block; width:10px; height:10px; border-radius:2px; margin-right:6px; vertical-align:-1px; }
th.side-l { color:#cc2828 !important; } th.side-r { color:#1e8c3c !important; }
.up { color:#1e6fb4; } .down { color:#b4461e; }
table.compact { margin-top:10px; }
.fig { margin:6px 0; }
.fig svg, .panel svg { width:100%; height:auto; display:block; }
.fig-grid { display:grid; gap:8px 14px; }
.fig-grid.three { grid-template-columns:repeat(3, 1fr); }
.fig-grid.two { grid-template-columns:repeat(2, 1fr); }
figure { margin:0; }
.panel { border:1px solid #eceef1; border-radius:3px; padding:2px; }
figcaption, .caption { color:var(--muted); font-size:11px; margin-top:4px; }
.legend { display:flex; gap:16px; flex-wrap:wrap; margin:4px 0 8px; font-size:12px; }
.legend .item { display:inline-flex; align-items:center; gap:6px; }
.swatch { display:inline-block; width:26px; height:0; border-top:3px solid; }
.swatch.dashed { border-top-style:dashed; }
.defs td:first-child { font-weight:600; white-space:nowrap; }
.methods { color:var(--ink); font-size:12px; padding-left:18px; }
.methods li { margin:3px 0; }
code { font-family:"DejaVu Sans Mono", Menlo, Consolas, monospace; font-size:11.5px; background:var(--band); padding:0 3px; border-radius:2px; }
.err { color:#b00020; }
.foot { margin-top:18px; padding-top:6px; border-top:1px solid var(--rule); color:var(--muted); font-size:11px; }
@page { size: A4; margin: 12mm 11mm 14mm; }
@media print {
  html { background:#fff; }
  body { font-size:10pt; -webkit-print-color-adjust:exact; print-color-adjust:exact; }
  .report { max-width:none; padding:0; min-height:0; }
  .patient dl { grid-template-columns:repeat(5, 1fr); }
  h2 { break-after:avoid; page-break-after:avoid; }
  .panel, .card, figure, tr { break-inside:avoid; page-break-inside:avoid; }
  section.curves { break-before:page; page-break-before:always; }
  .fig-grid.three { grid-template-columns:repeat(3, 1fr); }
  a { color:inherit; text-decoration:none; }
}
"#;
