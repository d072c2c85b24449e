//! CSV and tables of the parameters and of the changes against a reference condition (the
//! changes themselves are computed in the crate's `comparison` module, re-exported here).

use gaitlab_table::Table;

pub use crate::comparison::{changes, conditions, ParamChange};
use crate::config::Side;
use crate::params::{TrialParameters, N_POINTS};

fn csv_field(s: &str) -> String {
    if s.contains(',') || s.contains('"') || s.contains('\n') {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}

fn num(v: f64) -> String {
    if v.is_finite() {
        format!("{v}")
    } else {
        String::new()
    }
}

fn side_name(s: Side) -> &'static str {
    match s {
        Side::Left => "left",
        Side::Right => "right",
        Side::None => "none",
    }
}

/// Long-format CSV of every parameter: one row per trial × parameter × side × statistic
/// (`mean`, `sd`, `n`, cycle number from 1), bilateral means as side `both`, SI as side `si`.
pub fn parameters_csv(params: &[TrialParameters]) -> String {
    let mut s = String::from("trial,condition,source,motion,group,key,name,unit,side,statistic,value\n");
    for p in params {
        for q in &p.parameters {
            let mut row = |side: &str, stat: &str, v: f64| {
                s.push_str(&format!(
                    "{},{},{},{},{},{},{},{},{},{},{}\n",
                    csv_field(&p.trial),
                    csv_field(&p.condition),
                    csv_field(&p.source),
                    p.motion.as_str(),
                    q.group,
                    q.key,
                    csv_field(&q.name),
                    csv_field(&q.unit),
                    side,
                    stat,
                    num(v)
                ));
            };
            let mut stats = vec![];
            if q.bilateral {
                stats.push(("left", &q.left));
                stats.push(("right", &q.right));
                row("both", "mean", q.value.mean);
                row("both", "sd", q.value.sd);
                row("si", "value", q.si);
            } else {
                stats.push(("none", &q.value));
            }
            for (side, st) in stats {
                row(side, "mean", st.mean);
                row(side, "sd", st.sd);
                row(side, "n", st.n as f64);
                for (i, v) in st.per_cycle.iter().enumerate() {
                    row(side, &format!("{}", i + 1), *v);
                }
            }
        }
    }
    s
}

/// CSV of [`changes`].
pub fn changes_csv(ch: &[ParamChange]) -> String {
    let mut s = String::from(
        "condition,source,reference_condition,group,key,name,unit,side,value,reference,difference,percent\n",
    );
    for c in ch {
        s.push_str(&format!(
            "{},{},{},{},{},{},{},{},{},{},{},{}\n",
            csv_field(&c.condition),
            csv_field(&c.source),
            csv_field(&c.reference_condition),
            c.group,
            c.key,
            csv_field(&c.name),
            csv_field(&c.unit),
            side_name(c.side),
            num(c.value),
            num(c.reference),
            num(c.difference),
            num(c.percent)
        ));
    }
    s
}

/// One-row table of a trial's parameters (for Parquet): `n_cycles`, and per parameter
/// `<key>.mean`, `<key>.sd`, and for bilateral ones `<key>.left`, `<key>.left_sd`,
/// `<key>.right`, `<key>.right_sd`, `<key>.si`. Units are in the parameters' JSON/CSV.
pub fn parameters_table(p: &TrialParameters) -> Table {
    let mut t = Table::new();
    t.push("n_cycles", vec![p.cycles.len() as f64]).expect("fresh");
    for q in &p.parameters {
        let mut push = |n: String, v: f64| {
            let _ = t.push(n, vec![v]);
        };
        push(format!("{}.mean", q.key), q.value.mean);
        push(format!("{}.sd", q.key), q.value.sd);
        if q.bilateral {
            push(format!("{}.left", q.key), q.left.mean);
            push(format!("{}.left_sd", q.key), q.left.sd);
            push(format!("{}.right", q.key), q.right.mean);
            push(format!("{}.right_sd", q.key), q.right.sd);
            push(format!("{}.si", q.key), q.si);
        }
    }
    t
}

/// The time-normalised curves of a trial: `pct_cycle` (0..100) and `<key>.mean`, `<key>.sd`.
pub fn curves_table(p: &TrialParameters) -> Table {
    let mut t = Table::new();
    t.push(
        "pct_cycle",
        (0..N_POINTS)
            .map(|i| i as f64 * 100.0 / (N_POINTS - 1) as f64)
            .collect(),
    )
    .expect("fresh");
    for c in &p.curves {
        let _ = t.push(format!("{}.mean", c.key), c.mean.clone());
        let _ = t.push(format!("{}.sd", c.key), c.sd.clone());
    }
    t
}
