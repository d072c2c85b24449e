//! The clinical report: one self-contained HTML file (inline CSS and SVG, no script, no
//! network resource), A4 print stylesheet.
//!
//! The static text, the page skeleton and the stylesheet, lives in the repository's
//! `reports/` folder (`report.html`, `report.css`) and is compiled in with `include_str!`.
//! The sections are generated here, one function per section: tables (patient, summary,
//! parameters, definitions) in `html/tables.rs`, figures (changes, placements, curves,
//! GPS/MAP) in `html/figures.rs`. The numbers come pooled per condition from the
//! crate's `pool` module and the changes from [`crate::output::changes`]; this module only
//! renders them.

use std::collections::BTreeMap;
use std::fmt::Write;

use serde::{Deserialize, Serialize};

use crate::comparison::{changes, ParamChange};
use crate::config::ReportConfig;
use crate::params::{Curve, Parameter, TrialParameters};
use crate::plots::Rgb;
use crate::pool;

mod figures;
mod format;
mod layout;
mod tables;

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
    /// Contact-model against measured ground reactions (one per solved cycle), if any.
    pub contact: Vec<ContactComparison>,
}

/// The calibrated foot contact model's ground reactions against the plates' over one solved
/// cycle (the DC cycle, or the calibration window).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct ContactComparison {
    pub trial: String,
    /// Which solve the motion comes from (e.g. `DC cycle`, `calibration`).
    pub source: String,
    /// % of the window at each node.
    pub percent: Vec<f64>,
    pub feet: Vec<ContactFoot>,
    /// Mean RMSE of the contact model against the plates where they measure: forces (N),
    /// moments (N m).
    pub rmse_force_n: f64,
    pub rmse_moment_nm: f64,
}

/// One foot: per force component (x, y, z; ground frame, N) the contact model's and the
/// measured series at the nodes.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct ContactFoot {
    pub body: String,
    pub model_n: [Vec<f64>; 3],
    pub measured_n: [Vec<f64>; 3],
}

/// The page skeleton; placeholders `{{title}}`, `{{css}}`, `{{heading}}`, `{{version}}`,
/// `{{sections}}` (see `reports/README.md`).
const PAGE: &str = include_str!("../../../reports/report.html");
/// The stylesheet, inlined into the page's `<style>`.
const CSS: &str = include_str!("../../../reports/report.css");

/// Condition colours, in order of the conditions.
const PALETTE: [Rgb; 7] = [
    (40, 44, 52),
    (31, 119, 180),
    (214, 96, 38),
    (44, 160, 44),
    (148, 103, 189),
    (23, 190, 207),
    (188, 128, 34),
];

/// The trials of one condition and source as the report shows them: pooled (see
/// [`pool::Pooled`]), with a label and the condition's colour.
struct Group {
    label: String,
    condition: String,
    source: String,
    color: Rgb,
    trials: Vec<usize>,
    params: Vec<Parameter>,
    curves: Vec<Curve>,
}

/// Everything the sections read.
struct Report<'a> {
    meta: &'a ReportMeta,
    params: &'a [TrialParameters],
    cfg: &'a ReportConfig,
    reference: &'a str,
    /// The symmetry-index formula as given.
    si_text: String,
    /// Per (condition, source), the reference condition first.
    groups: Vec<Group>,
    changes: Vec<ParamChange>,
    /// Some trial is of the reference condition.
    has_ref: bool,
}

impl<'a> Report<'a> {
    fn new(meta: &'a ReportMeta, params: &'a [TrialParameters], cfg: &'a ReportConfig) -> Self {
        let reference = cfg.reference_condition.as_str();
        let (si_text, si) = pool::si_formula(params);
        let mut cond_color: BTreeMap<String, Rgb> = BTreeMap::new();
        let groups = pool::by_condition(params, reference, &si)
            .into_iter()
            .map(|p| {
                let n = cond_color.len();
                let color = *cond_color
                    .entry(p.condition.clone())
                    .or_insert(PALETTE[n % PALETTE.len()]);
                let label = if p.source == "experiment" {
                    p.condition.clone()
                } else {
                    format!("{} ({})", p.condition, p.source)
                };
                Group {
                    label,
                    condition: p.condition,
                    source: p.source,
                    color,
                    trials: p.trials,
                    params: p.params,
                    curves: p.curves,
                }
            })
            .collect();
        Report {
            meta,
            params,
            cfg,
            reference,
            si_text,
            groups,
            changes: changes(params, reference),
            has_ref: params.iter().any(|p| p.condition == reference),
        }
    }
}

/// Render the report of all trials (one or more per condition; predictions marked by their
/// `source`). Conditions appear in the order given, the reference condition first.
pub fn render_html(meta: &ReportMeta, params: &[TrialParameters], cfg: &ReportConfig) -> String {
    let r = Report::new(meta, params, cfg);
    let title = format::esc(&format!("{} – {}", cfg.title, meta.subject_id));
    fill(
        PAGE,
        &[
            ("title", &title),
            ("css", CSS),
            ("heading", &format::esc(&cfg.title)),
            ("version", env!("CARGO_PKG_VERSION")),
            ("sections", &sections(&r)),
        ],
    )
}

/// The sections of the page in order, numbered where they have a heading.
fn sections(r: &Report) -> String {
    let mut h = String::with_capacity(1 << 20);
    let mut sec = 1;
    tables::patient(&mut h, r);
    tables::summary(&mut h, r);
    tables::parameters(&mut h, r, &mut sec);
    figures::changes(&mut h, r, &mut sec);
    figures::placements(&mut h, r, &mut sec);
    figures::curves(&mut h, r, &mut sec);
    figures::gps_map(&mut h, r, &mut sec);
    figures::contact(&mut h, r, &mut sec);
    tables::definitions(&mut h, r, &mut sec);
    h
}

/// Open a numbered section: `<section {attrs}>` and its `<h2>` heading (`title` is HTML).
fn open_section(h: &mut String, sec: &mut usize, attrs: &str, title: &str) {
    let _ = writeln!(h, "<section {attrs}><h2><span class=\"num\">{sec}</span>{title}</h2>");
    *sec += 1;
}

/// `template` with each `{{name}}` replaced by its value, in one pass: the values are not
/// searched for placeholders. An unknown placeholder is kept as it is.
fn fill(template: &str, values: &[(&str, &str)]) -> String {
    let mut out = String::with_capacity(template.len() + values.iter().map(|(_, v)| v.len()).sum::<usize>());
    let mut rest = template;
    while let Some(i) = rest.find("{{") {
        out.push_str(&rest[..i]);
        let after = &rest[i + 2..];
        let known = after.find("}}").and_then(|j| {
            let name = &after[..j];
            values.iter().find(|(n, _)| *n == name).map(|(_, v)| (j, *v))
        });
        match known {
            Some((j, v)) => {
                out.push_str(v);
                rest = &after[j + 2..];
            }
            None => {
                out.push_str("{{");
                rest = after;
            }
        }
    }
    out.push_str(rest);
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fill_replaces_known_placeholders_once() {
        let t = "a {{x}} b {{y}}{{x}} {{z}} {{ c";
        assert_eq!(fill(t, &[("x", "{{y}}"), ("y", "2")]), "a {{y}} b 2{{y}} {{z}} {{ c");
    }

    #[test]
    fn the_page_template_uses_only_known_placeholders() {
        let names = ["title", "css", "heading", "version", "sections"];
        let mut rest = PAGE;
        while let Some(i) = rest.find("{{") {
            let after = &rest[i + 2..];
            let j = after.find("}}").expect("closed placeholder");
            assert!(names.contains(&&after[..j]), "unknown placeholder {}", &after[..j]);
            rest = &after[j + 2..];
        }
        assert!(!CSS.contains("{{"), "the stylesheet has no placeholders");
    }
}
