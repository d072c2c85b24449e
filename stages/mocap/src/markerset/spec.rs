//! The session's `[markers]` table and resolving it against a trial's labels.

use std::collections::{BTreeMap, BTreeSet};
use std::fmt;

use serde::de::{self, MapAccess, Visitor};
use serde::ser::SerializeMap;
use serde::{Deserialize, Deserializer, Serialize, Serializer};

use super::points::NonMarker;
use super::recognise::{build_mapping, match_profile, prepare, recognise_among, Mapping};
use super::{builtin_profiles, is_landmark, MarkerSetError};

/// The session's `[markers]` table:
///
/// ```toml
/// [markers]
/// profile = "auto"        # or a profile name from data/markersets; default "auto"
/// strip_prefix = true     # default true
/// heel_l = "LHEE"         # optional overrides: landmark = label
/// ```
///
/// Keys other than `profile`, `strip_prefix` and landmark names are refused.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct MarkerSpec {
    pub profile: String,
    pub strip_prefix: bool,
    /// Landmark → label overrides.
    pub overrides: BTreeMap<String, String>,
}

impl Default for MarkerSpec {
    fn default() -> Self {
        MarkerSpec {
            profile: "auto".into(),
            strip_prefix: true,
            overrides: BTreeMap::new(),
        }
    }
}

impl MarkerSpec {
    /// `profile` is `auto` or a built-in profile, every override a landmark with a label.
    pub fn check(&self) -> Result<(), MarkerSetError> {
        if self.profile != "auto" && super::profile(&self.profile).is_none() {
            return Err(unknown_profile(&self.profile));
        }
        for (lm, label) in &self.overrides {
            if !is_landmark(lm) {
                return Err(MarkerSetError(format!(
                    "markers.{lm}: not a landmark of the vocabulary (data/markersets/README.md)"
                )));
            }
            if label.trim().is_empty() {
                return Err(MarkerSetError(format!("markers.{lm}: the label must not be empty")));
            }
        }
        Ok(())
    }
}

fn unknown_profile(name: &str) -> MarkerSetError {
    let mut known = vec!["auto"];
    known.extend(super::profile_names());
    MarkerSetError(format!(
        "markers.profile: unknown marker-set profile '{name}' (known: {})",
        known.join(", ")
    ))
}

impl Serialize for MarkerSpec {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        let mut m = s.serialize_map(Some(2 + self.overrides.len()))?;
        m.serialize_entry("profile", &self.profile)?;
        m.serialize_entry("strip_prefix", &self.strip_prefix)?;
        for (k, v) in &self.overrides {
            m.serialize_entry(k, v)?;
        }
        m.end()
    }
}

impl<'de> Deserialize<'de> for MarkerSpec {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct SpecVisitor;
        impl<'de> Visitor<'de> for SpecVisitor {
            type Value = MarkerSpec;
            fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
                f.write_str("a [markers] table (profile, strip_prefix, landmark = \"LABEL\")")
            }
            fn visit_map<A: MapAccess<'de>>(self, mut a: A) -> Result<MarkerSpec, A::Error> {
                let mut spec = MarkerSpec::default();
                let mut seen = BTreeSet::new();
                while let Some(k) = a.next_key::<String>()? {
                    if !seen.insert(k.clone()) {
                        return Err(de::Error::custom(format!("duplicate key `{k}`")));
                    }
                    match k.as_str() {
                        "profile" => spec.profile = a.next_value()?,
                        "strip_prefix" => spec.strip_prefix = a.next_value()?,
                        lm if is_landmark(lm) => {
                            let label: String = a.next_value()?;
                            if label.trim().is_empty() {
                                return Err(de::Error::custom(format!("{k}: the label must not be empty")));
                            }
                            spec.overrides.insert(k, label);
                        }
                        _ => {
                            return Err(de::Error::custom(format!(
                                "unknown key `{k}`: expected `profile`, `strip_prefix` or a landmark such as \
                                 `heel_l` (see data/markersets/README.md)"
                            )))
                        }
                    }
                }
                Ok(spec)
            }
        }
        d.deserialize_map(SpecVisitor)
    }
}

/// The mapping of one trial under the session's `[markers]` table: see [`resolve_with`].
pub fn resolve(spec: &MarkerSpec, labels: &[String]) -> Result<Mapping, MarkerSetError> {
    resolve_with(spec, labels, &[])
}

/// The mapping of one trial: `profile = "auto"` recognises the marker set from `labels`
/// ([`super::recognise_with`]); a named profile is used as is; then the `landmark = "LABEL"`
/// overrides replace what the profile chose (a label the trial lacks leaves its landmark
/// unmapped, with a note). `known`: labels known not to be markers. Errors: an unknown profile
/// (the message lists the known ones) or an override that is no landmark.
pub fn resolve_with(spec: &MarkerSpec, labels: &[String], known: &[NonMarker]) -> Result<Mapping, MarkerSetError> {
    spec.check()?;
    let profiles = builtin_profiles();
    let prep = prepare(labels, known, spec.strip_prefix, profiles);
    let mut mapping = if spec.profile == "auto" {
        recognise_among(profiles, labels, known, spec.strip_prefix).mapping
    } else {
        let p = super::profile(&spec.profile).ok_or_else(|| unknown_profile(&spec.profile))?;
        let (assigned, s) = match_profile(p, &prep);
        let mut m = build_mapping(Some(p), assigned, &prep, Vec::new());
        m.summary = format!(
            "{} (named in [markers]): {} landmarks, {}/{} required, {} marker labels unmapped",
            p.name, s.matched, s.required_found, s.required, s.unmatched
        );
        m.explanation = format!("{}. {}", m.summary, m.explanation);
        m
    };
    apply_overrides(&mut mapping, spec, &prep);
    Ok(mapping)
}

fn apply_overrides(m: &mut Mapping, spec: &MarkerSpec, prep: &super::recognise::Prepared) {
    for (lm, wanted) in &spec.overrides {
        let previous = m.landmarks.remove(lm);
        let found = prep.find(wanted).map(|i| prep.labels[i].clone());
        if let Some(old) = previous.filter(|old| found.as_ref() != Some(old)) {
            m.unmapped.push(old);
        }
        match found {
            Some(label) => {
                if let Some(other) = m.landmarks.iter().find(|(_, l)| **l == label).map(|(k, _)| k.clone()) {
                    m.landmarks.remove(&other);
                    m.notes
                        .push(format!("{other} unmapped: [markers] gives its label {label} to {lm}"));
                    if !m.missing.contains(&other) {
                        m.missing.push(other);
                    }
                }
                m.unmapped.retain(|l| *l != label);
                m.non_markers.retain(|n| n.label != label);
                m.missing.retain(|x| x != lm);
                m.notes.push(format!("{lm} = {label} set by [markers]"));
                m.landmarks.insert(lm.clone(), label);
            }
            None => {
                m.notes.push(format!(
                    "[markers] {lm} = \"{wanted}\": this trial has no such label; {lm} is unmapped"
                ));
                if !m.missing.contains(lm) {
                    m.missing.push(lm.clone());
                }
            }
        }
    }
    m.unmapped
        .sort_by_key(|l| prep.labels.iter().position(|x| x == l).unwrap_or(usize::MAX));
    m.unmapped.dedup();
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_markers_table_parses_with_defaults_and_refuses_unknown_keys() {
        let s: MarkerSpec = toml::from_str("").unwrap();
        assert_eq!(s, MarkerSpec::default());
        let s: MarkerSpec =
            toml::from_str("profile = \"plugin_gait_lower\"\nstrip_prefix = false\nheel_l = \"LHEL\"\n").unwrap();
        assert_eq!(s.profile, "plugin_gait_lower");
        assert!(!s.strip_prefix);
        assert_eq!(s.overrides["heel_l"], "LHEL");
        let e = toml::from_str::<MarkerSpec>("heel_x = \"LHEE\"\n")
            .unwrap_err()
            .to_string();
        assert!(e.contains("unknown key `heel_x`"), "{e}");
        let e = toml::from_str::<MarkerSpec>("strip_prefix = \"yes\"\n")
            .unwrap_err()
            .to_string();
        assert!(e.contains("bool") || e.contains("boolean"), "{e}");
        // JSON round trip (stage configs travel as JSON)
        let j = serde_json::to_value(&s).unwrap();
        assert_eq!(j["heel_l"], "LHEL");
        assert_eq!(serde_json::from_value::<MarkerSpec>(j).unwrap(), s);
    }
}
