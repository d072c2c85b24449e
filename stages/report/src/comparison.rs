//! Changes of the parameters of each condition against a reference condition, from the means
//! over the trials of each. Computation only: the CSV is written by [`crate::output`], the
//! report by [`crate::html`].

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

use crate::config::Side;
use crate::nanser;
use crate::params::TrialParameters;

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
