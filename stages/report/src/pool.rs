//! Trials of one condition and source pooled cycle by cycle: the per-condition parameters,
//! symmetry indices and mean curves that the report shows. Computation only; the HTML report
//! ([`crate::html`]) reads these and renders them.

use crate::comparison::conditions;
use crate::params::{curve_from_cycles, Curve, Parameter, Stat, TrialParameters};
use crate::si::{Formula, DEFAULT_SI};

/// The trials of one (condition, source) pair, pooled: per-cycle values concatenated.
pub(crate) struct Pooled {
    pub condition: String,
    pub source: String,
    /// Indices of the pooled trials in the input slice.
    pub trials: Vec<usize>,
    pub params: Vec<Parameter>,
    pub curves: Vec<Curve>,
}

/// The symmetry-index formula of a set of trials: the first trial's, or the default when there
/// is none; its text as given and the parsed formula (the default SI where it does not parse).
pub(crate) fn si_formula(params: &[TrialParameters]) -> (String, Formula) {
    let text = params
        .first()
        .map(|p| p.si_formula.clone())
        .unwrap_or_else(|| DEFAULT_SI.to_string());
    let formula = Formula::parse(&text).unwrap_or_else(|_| Formula::default_si());
    (text, formula)
}

/// The trials pooled per (condition, source): conditions in the order of [`conditions`]
/// (the reference first), the sources of a condition in order of appearance.
pub(crate) fn by_condition(params: &[TrialParameters], reference: &str, si: &Formula) -> Vec<Pooled> {
    let mut keys: Vec<(String, String)> = Vec::new();
    for c in conditions(params, reference) {
        for p in params.iter().filter(|p| p.condition == c) {
            let k = (p.condition.clone(), p.source.clone());
            if !keys.contains(&k) {
                keys.push(k);
            }
        }
    }
    keys.into_iter()
        .map(|(condition, source)| {
            let trials: Vec<usize> = params
                .iter()
                .enumerate()
                .filter(|(_, p)| p.condition == condition && p.source == source)
                .map(|(i, _)| i)
                .collect();
            let ps: Vec<&TrialParameters> = trials.iter().map(|&i| &params[i]).collect();
            Pooled {
                params: pool_parameters(&ps, si),
                curves: pool_curves(&ps),
                condition,
                source,
                trials,
            }
        })
        .collect()
}

/// One statistic over the cycles of several trials (a trial without per-cycle values counts
/// with its mean).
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

/// Every parameter that any of the trials has, in order of first appearance, pooled; bilateral
/// ones get the mean of both sides and the SI of the pooled side means.
fn pool_parameters(params: &[&TrialParameters], si: &Formula) -> Vec<Parameter> {
    let mut order: Vec<&Parameter> = Vec::new();
    for p in params {
        for q in &p.parameters {
            if !order.iter().any(|o| o.key == q.key) {
                order.push(q);
            }
        }
    }
    order
        .into_iter()
        .map(|proto| {
            let qs: Vec<&Parameter> = params.iter().filter_map(|p| p.get(&proto.key)).collect();
            let left = pool_stat(&qs.iter().map(|q| &q.left).collect::<Vec<_>>());
            let right = pool_stat(&qs.iter().map(|q| &q.right).collect::<Vec<_>>());
            let (value, s) = if proto.bilateral {
                (bilateral_value(&left, &right), si.eval(right.mean, left.mean))
            } else {
                (pool_stat(&qs.iter().map(|q| &q.value).collect::<Vec<_>>()), f64::NAN)
            };
            Parameter {
                left,
                right,
                value,
                si: s,
                ..proto.clone()
            }
        })
        .collect()
}

/// Mean of the two side means (or the one that exists), SD and count over the cycles of both.
fn bilateral_value(left: &Stat, right: &Stat) -> Stat {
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
}

/// Every curve that any of the trials has, in order of first appearance, recomputed over the
/// cycles of all of them; the normative band is that of the first trial with the curve.
fn pool_curves(params: &[&TrialParameters]) -> Vec<Curve> {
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
    curves
        .into_iter()
        .map(|c| Curve {
            normative_mean: c.normative_mean.clone(),
            normative_sd: c.normative_sd.clone(),
            ..curve_from_cycles(c.key, c.label, c.kind, c.side, c.unit, c.cycles)
        })
        .collect()
}
