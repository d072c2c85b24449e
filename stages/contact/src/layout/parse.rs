//! TOML → [`FootLayout`]: the file's raw form and its checks (one-line errors).

use super::{FootGeometry, FootLayout, Group, LayoutError, ParamRange, Unit};
use crate::spring_damper::Segment;
use nalgebra::Vector3;
use std::collections::BTreeMap;

/// The four parameters of a group; all required in `[defaults]`, optional in a group.
#[derive(Debug, Clone, Default, serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct RawParams {
    stiffness_n_per_m: Option<ParamRange>,
    damping_s_per_m: Option<ParamRange>,
    friction_coefficient: Option<ParamRange>,
    resting_length_m: Option<ParamRange>,
}

#[derive(Debug, serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct RawGroup {
    id: u32,
    segment: Segment,
    stiffness_n_per_m: Option<ParamRange>,
    damping_s_per_m: Option<ParamRange>,
    friction_coefficient: Option<ParamRange>,
    resting_length_m: Option<ParamRange>,
}

#[derive(Debug, serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct RawUnit {
    group: u32,
    position_m: [f64; 3],
}

#[derive(Debug, serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct RawLayout {
    name: String,
    description: String,
    defaults: RawParams,
    #[serde(default)]
    group: Vec<RawGroup>,
    #[serde(default)]
    unit: Vec<RawUnit>,
}

/// A TOML error as one line: `file: line L: message`.
pub(super) fn toml_error(file: &str, text: &str, e: &toml::de::Error) -> LayoutError {
    let msg = e.message().split_whitespace().collect::<Vec<_>>().join(" ");
    match e.span() {
        Some(span) => {
            let line = text[..span.start.min(text.len())].matches('\n').count() + 1;
            LayoutError(format!("{file}: line {line}: {msg}"))
        }
        None => LayoutError(format!("{file}: {msg}")),
    }
}

/// `lower ≤ initial ≤ upper`, all finite.
pub(super) fn check_range(file: &str, item: &str, name: &str, r: &ParamRange) -> Result<(), LayoutError> {
    let err = |what: String| Err(LayoutError(format!("{file}: {item}: {name} {what}")));
    if ![r.initial, r.lower, r.upper].iter().all(|v| v.is_finite()) {
        return err("has a non-finite value".into());
    }
    if r.lower > r.upper {
        return err(format!("bounds inverted (lower {} > upper {})", r.lower, r.upper));
    }
    if r.initial < r.lower || r.initial > r.upper {
        return err(format!("initial {} outside [{}, {}]", r.initial, r.lower, r.upper));
    }
    Ok(())
}

/// Lower bound `> 0` (`strict`) or `≥ 0`.
pub(super) fn check_sign(file: &str, item: &str, name: &str, r: &ParamRange, strict: bool) -> Result<(), LayoutError> {
    let bad = if strict { r.lower <= 0.0 } else { r.lower < 0.0 };
    if bad {
        let rel = if strict { ">" } else { "≥" };
        return Err(LayoutError(format!(
            "{file}: {item}: {name} lower bound {} must be {rel} 0",
            r.lower
        )));
    }
    Ok(())
}

/// `[defaults]` must give all four parameters.
fn defaults(file: &str, d: &RawParams) -> Result<[ParamRange; 4], LayoutError> {
    let need =
        |v: Option<ParamRange>, name: &str| v.ok_or_else(|| LayoutError(format!("{file}: defaults: missing {name}")));
    Ok([
        need(d.stiffness_n_per_m, "stiffness_n_per_m")?,
        need(d.damping_s_per_m, "damping_s_per_m")?,
        need(d.friction_coefficient, "friction_coefficient")?,
        need(d.resting_length_m, "resting_length_m")?,
    ])
}

/// A group with the defaults filled in, checked.
fn group(file: &str, g: &RawGroup, d: &[ParamRange; 4]) -> Result<Group, LayoutError> {
    let group = Group {
        id: g.id,
        segment: g.segment,
        stiffness_n_per_m: g.stiffness_n_per_m.unwrap_or(d[0]),
        damping_s_per_m: g.damping_s_per_m.unwrap_or(d[1]),
        friction_coefficient: g.friction_coefficient.unwrap_or(d[2]),
        resting_length_m: g.resting_length_m.unwrap_or(d[3]),
    };
    let item = format!("group {}", g.id);
    let ranges = [
        ("stiffness_n_per_m", &group.stiffness_n_per_m, Some(false)),
        ("damping_s_per_m", &group.damping_s_per_m, Some(false)),
        ("friction_coefficient", &group.friction_coefficient, Some(false)),
        ("resting_length_m", &group.resting_length_m, None),
    ];
    for (name, r, sign) in ranges {
        check_range(file, &item, name, r)?;
        if let Some(strict) = sign {
            check_sign(file, &item, name, r, strict)?;
        }
    }
    Ok(group)
}

/// Unit `k` (1-based in messages): known group, inside its body's box.
fn unit(
    file: &str,
    k: usize,
    u: &RawUnit,
    index: &BTreeMap<u32, usize>,
    groups: &[Group],
    geometry: &FootGeometry,
) -> Result<Unit, LayoutError> {
    let Some(&g) = index.get(&u.group) else {
        let known: Vec<String> = index.keys().map(|i| i.to_string()).collect();
        return Err(LayoutError(format!(
            "{file}: unit {k}: unknown group {} (groups: {})",
            u.group,
            known.join(", ")
        )));
    };
    let segment = groups[g].segment;
    let p = Vector3::from(u.position_m);
    let b = geometry.of(segment);
    if !b.contains(&p) {
        return Err(LayoutError(format!(
            "{file}: unit {k}: position {:?} m is outside the {} bounding box {:?}…{:?} m",
            u.position_m,
            segment_name(segment),
            b.min_m,
            b.max_m
        )));
    }
    Ok(Unit {
        group: g,
        segment,
        position_m: p,
    })
}

fn segment_name(s: Segment) -> &'static str {
    match s {
        Segment::Hindfoot => "hindfoot (calcn)",
        Segment::Forefoot => "forefoot (toes)",
    }
}

/// Groups, checked and indexed by id.
fn groups(file: &str, raw: &RawLayout) -> Result<(Vec<Group>, BTreeMap<u32, usize>), LayoutError> {
    let d = defaults(file, &raw.defaults)?;
    let mut out = Vec::with_capacity(raw.group.len());
    let mut index = BTreeMap::new();
    for g in &raw.group {
        if index.insert(g.id, out.len()).is_some() {
            return Err(LayoutError(format!("{file}: group {}: defined twice", g.id)));
        }
        out.push(group(file, g, &d)?);
    }
    if out.is_empty() {
        return Err(LayoutError(format!("{file}: no [[group]]")));
    }
    Ok((out, index))
}

/// Parse and validate a layout.
pub(super) fn layout(text: &str, file: &str, geometry: &FootGeometry) -> Result<FootLayout, LayoutError> {
    let raw: RawLayout = toml::from_str(text).map_err(|e| toml_error(file, text, &e))?;
    let (groups, index) = groups(file, &raw)?;
    let units = raw
        .unit
        .iter()
        .enumerate()
        .map(|(k, u)| unit(file, k + 1, u, &index, &groups, geometry))
        .collect::<Result<Vec<_>, _>>()?;
    if let Some(g) = groups
        .iter()
        .enumerate()
        .find(|(i, _)| !units.iter().any(|u| u.group == *i))
    {
        return Err(LayoutError(format!("{file}: group {}: has no units", g.1.id)));
    }
    Ok(FootLayout {
        name: raw.name,
        description: raw.description,
        groups,
        units,
    })
}
