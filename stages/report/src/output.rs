//! Changes against a reference condition, CSV and tables.

use std::collections::BTreeMap;

use gaitlab_table::Table;
use serde::{Deserialize, Serialize};

use crate::config::Side;
use crate::nanser;
use crate::params::{TrialParameters, N_POINTS};

/// Change of one parameter (one side, or the bilateral mean / unsided value as `Side::None`)
/// of a condition against the reference condition (means over the trials of each).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ParamChange {
    pub key: String,
    pub name: String,
    pub unit: String,
    pub group: String,
    pub side: Side,
    pub condition: String,
    pub source: String,
    pub reference_condition: String,
    #[serde(with = "nanser::f")]
    pub value: f64,
    #[serde(with = "nanser::f")]
    pub reference: f64,
    /// value − reference, in the parameter's unit.
    #[serde(with = "nanser::f")]
    pub difference: f64,
    /// 100 · (value − reference) / |reference|.
    #[serde(with = "nanser::f")]
    pub percent: f64,
}

fn mean(v: &[f64]) -> f64 {
    let f: Vec<f64> = v.iter().copied().filter(|x| x.is_finite()).collect();
    if f.is_empty() {
        f64::NAN
    } else {
        f.iter().sum::<f64>() / f.len() as f64
    }
}

/// Condition order as first seen, the reference first.
pub fn conditions(params: &[TrialParameters], reference: &str) -> Vec<String> {
    let mut v: Vec<String> = Vec::new();
    if params.iter().any(|p| p.condition == reference) {
        v.push(reference.to_string());
    }
    for p in params {
        if !v.contains(&p.condition) {
            v.push(p.condition.clone());
        }
    }
    v
}

/// Every parameter of every non-reference condition against the reference condition (PASS by
/// default). Predictions are compared with the reference predictions when there are any, else
/// with the reference experiment.
pub fn changes(params: &[TrialParameters], reference: &str) -> Vec<ParamChange> {
    // (condition, source) -> key -> side -> values over trials
    type Acc = BTreeMap<String, BTreeMap<u8, (Vec<f64>, String, String, String)>>;
    let mut groups: BTreeMap<(String, String), Acc> = BTreeMap::new();
    let mut order: Vec<String> = Vec::new();
    for p in params {
        let g = groups.entry((p.condition.clone(), p.source.clone())).or_default();
        for q in &p.parameters {
            if !order.contains(&q.key) {
                order.push(q.key.clone());
            }
            let e = g.entry(q.key.clone()).or_default();
            let mut add = |s: Side, v: f64| {
                let x = e
                    .entry(s as u8)
                    .or_insert_with(|| (Vec::new(), q.name.clone(), q.unit.clone(), q.group.clone()));
                x.0.push(v);
            };
            add(Side::None, q.value.mean);
            if q.bilateral {
                add(Side::Left, q.left.mean);
                add(Side::Right, q.right.mean);
            }
        }
    }
    let mut out = Vec::new();
    for cond in conditions(params, reference) {
        if cond == reference {
            continue;
        }
        for ((c, source), acc) in &groups {
            if *c != cond {
                continue;
            }
            let Some(refg) = groups
                .get(&(reference.to_string(), source.clone()))
                .or_else(|| groups.get(&(reference.to_string(), "experiment".to_string())))
            else {
                continue;
            };
            for key in &order {
                let (Some(a), Some(r)) = (acc.get(key), refg.get(key)) else {
                    continue;
                };
                for side in [Side::None, Side::Left, Side::Right] {
                    let (Some(va), Some(vr)) = (a.get(&(side as u8)), r.get(&(side as u8))) else {
                        continue;
                    };
                    let (x, x0) = (mean(&va.0), mean(&vr.0));
                    let percent = if x0 != 0.0 {
                        100.0 * (x - x0) / x0.abs()
                    } else {
                        f64::NAN
                    };
                    out.push(ParamChange {
                        key: key.clone(),
                        name: va.1.clone(),
                        unit: va.2.clone(),
                        group: va.3.clone(),
                        side,
                        condition: cond.clone(),
                        source: source.clone(),
                        reference_condition: reference.to_string(),
                        value: x,
                        reference: x0,
                        difference: x - x0,
                        percent,
                    });
                }
            }
        }
    }
    out
}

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
