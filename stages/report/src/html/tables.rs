//! The report's text and table sections: patient block, summary cards, parameter tables, the
//! change table, definitions and methods.

use std::fmt::Write;

use super::format::{decimals, esc, fmt, fmt_sd, hex, signed};
use super::layout::motion_label;
use super::{open_section, Group, Report};
use crate::comparison::ParamChange;
use crate::config::Side;
use crate::params::Parameter;

/// The subject and session facts, the conditions and the trial and cycle counts.
pub(super) fn patient(h: &mut String, r: &Report) {
    let (meta, params) = (r.meta, r.params);
    h.push_str("<section class=\"patient\" id=\"patient\"><dl>");
    let bmi = if meta.height_m > 0.0 {
        meta.mass_kg / (meta.height_m * meta.height_m)
    } else {
        f64::NAN
    };
    let cond_list: Vec<String> = r.groups.iter().map(|g| g.label.clone()).collect();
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
        ("Reference", esc(r.reference)),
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
}

/// One card per condition: speed, cadence, stride, cycle time and GPS.
pub(super) fn summary(h: &mut String, r: &Report) {
    h.push_str("<section class=\"summary\" id=\"summary\">\n");
    for g in &r.groups {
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
        if let Some(gps) = g.trials.iter().find_map(|&i| r.params[i].gps.as_ref()) {
            let _ = write!(h, "<div class=\"kv\"><span class=\"k\">GPS</span><span class=\"v\">{:.1}</span><span class=\"u\">deg</span></div>", gps.overall);
        }
        h.push_str("</div></div>\n");
    }
    h.push_str("</section>\n");
}

/// The temporal, spatial, kinematic and kinetic parameter tables (those with parameters).
pub(super) fn parameters(h: &mut String, r: &Report, sec: &mut usize) {
    for (group, title, id) in [
        ("temporal", "Temporal parameters", "stp-table"),
        ("spatial", "Spatial parameters", "spatial-table"),
        ("kinematic", "Kinematic parameters", "kinematic-table"),
        ("kinetic", "Kinetic parameters", "kinetic-table"),
    ] {
        parameter_table(h, r, sec, group, title, id);
    }
}

/// The table of one parameter group: per parameter one row per condition.
fn parameter_table(h: &mut String, r: &Report, sec: &mut usize, group: &str, title: &str, id: &str) {
    let mut keys: Vec<&Parameter> = Vec::new();
    for g in &r.groups {
        for p in g.params.iter().filter(|p| p.group == group) {
            if !keys.iter().any(|q| q.key == p.key) {
                keys.push(p);
            }
        }
    }
    if keys.is_empty() {
        return;
    }
    open_section(h, sec, "class=\"block\"", title);
    let _ = write!(h, "<table class=\"params\" id=\"{id}\"><colgroup><col style=\"width:22%\"><col style=\"width:8%\"><col style=\"width:15%\"><col style=\"width:13%\"><col style=\"width:13%\"><col style=\"width:13%\"><col style=\"width:7%\"><col style=\"width:9%\"></colgroup><thead><tr><th class=\"pname\">Parameter</th><th>Unit</th><th>Condition</th><th class=\"side-l\">Left</th><th class=\"side-r\">Right</th><th>Mean ± SD</th><th>SI (%)</th>");
    if r.has_ref {
        let _ = write!(h, "<th>Δ vs {} (%)</th>", esc(r.reference));
    }
    h.push_str("</tr></thead><tbody>\n");
    for proto in keys {
        parameter_rows(h, r, proto);
    }
    h.push_str("</tbody></table></section>\n");
}

/// The rows of one parameter, one per condition that has it; name and unit span them.
fn parameter_rows(h: &mut String, r: &Report, proto: &Parameter) {
    let rows: Vec<(&Group, &Parameter)> = r
        .groups
        .iter()
        .filter_map(|g| g.params.iter().find(|p| p.key == proto.key).map(|p| (g, p)))
        .collect();
    for (i, (g, p)) in rows.iter().enumerate() {
        h.push_str(if i == 0 { "<tr class=\"first\">" } else { "<tr>" });
        if i == 0 {
            let _ = write!(
                h,
                "<td class=\"pname\" rowspan=\"{}\" title=\"{}\">{}</td><td class=\"unit\" rowspan=\"{}\">{}</td>",
                rows.len(),
                esc(&p.definition),
                esc(&p.name),
                rows.len(),
                esc(&p.unit)
            );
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
        if r.has_ref {
            let _ = write!(h, "<td class=\"num\">{}</td>", change_cell(r, g, p));
        }
        h.push_str("</tr>\n");
    }
}

/// The change column of a row: the signed percentage against the reference (coloured up or
/// down), `ref` in the reference condition's rows, empty where there is none.
fn change_cell(r: &Report, g: &Group, p: &Parameter) -> String {
    let c = r
        .changes
        .iter()
        .find(|c| c.key == p.key && c.side == Side::None && c.condition == g.condition && c.source == g.source);
    match c {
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
        _ if g.condition == r.reference => "ref".into(),
        _ => String::new(),
    }
}

/// The changes of the chosen parameters (bilateral means / unsided values) as a table.
pub(super) fn change_table(h: &mut String, ch: &[ParamChange], reference: &str, keys: &[String]) {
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

/// The definitions of all parameters shown, then the methods list.
pub(super) fn definitions(h: &mut String, r: &Report, sec: &mut usize) {
    open_section(
        h,
        sec,
        "class=\"block definitions\" id=\"definitions\"",
        "Definitions and methods",
    );
    h.push_str(
        "<table class=\"defs\"><thead><tr><th>Parameter</th><th>Unit</th><th>Definition</th></tr></thead><tbody>",
    );
    let mut seen: Vec<&str> = Vec::new();
    for g in &r.groups {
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
    h.push_str("</tbody></table>\n");
    methods(h, r);
    h.push_str("</section>\n");
}

/// The methods list: SI formula, cycle and change conventions, per trial its cycles, events,
/// walking direction and notes, then the session notes.
fn methods(h: &mut String, r: &Report) {
    h.push_str("<ul class=\"methods\">");
    let _ = write!(h, "<li>Symmetry index: SI = <code>{}</code> %, R = right, L = left (0 = symmetric; positive = right larger).</li>", esc(&r.si_text));
    h.push_str("<li>Gait cycles: normal walking LHS→LHS, crutch walking RCO→RCO, crutch + orthosis (healthy) LCO→LCO, (SCI) LTO→LTO unless configured otherwise; side-specific values of normal walking over each side's own foot-strike cycles. Curves are time-normalised to 0–100 % (101 points).</li>");
    h.push_str("<li>Changes: 100·(X − X<sub>ref</sub>)/|X<sub>ref</sub>| of condition means; trials of one condition are pooled cycle by cycle.</li>");
    for p in r.params {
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
    for n in &r.meta.notes {
        let _ = write!(h, "<li>{}</li>", esc(n));
    }
    h.push_str("</ul>");
}
