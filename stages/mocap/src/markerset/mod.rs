//! Marker-set profiles: which label a lab's capture files use for each anatomical landmark.
//!
//! A profile (`data/markersets/<name>.toml`, compiled in) maps landmarks of a fixed vocabulary
//! ([`LANDMARKS`]: `heel_l`, `asis_r`, `c7`, …) to the labels one marker protocol uses, with
//! aliases. [`recognise`] scores every profile against a trial's labels and keeps the best;
//! [`resolve`] applies a session's `[markers]` table ([`MarkerSpec`]): `profile = "auto"`
//! recognises per trial, a named profile is used as is, `landmark = "LABEL"` entries override.
//! Vendor subject prefixes (`Name:LABEL`) are stripped before matching ([`strip_prefix`]);
//! matching ignores case; mapped labels are returned as the file writes them. Model outputs
//! and virtual points (angles, forces, joint centres, …) are told apart from markers
//! ([`non_marker_points`] for the C3D POINT subgroups, name rules otherwise) and never counted
//! as unmapped markers. See `data/markersets/README.md` for the vocabulary and the file format.

mod points;
mod recognise;
mod spec;

pub use points::{non_marker_points, NonMarker};
pub use recognise::{recognise, recognise_c3d, recognise_with, Mapping, ProfileScore, Recognition};
pub use spec::{resolve, resolve_with, MarkerSpec};

use std::collections::{BTreeMap, BTreeSet};
use std::fmt;
use std::sync::OnceLock;

use serde::Deserialize;

/// The landmark vocabulary: base name, whether it comes in `_l`/`_r` pairs, what it is.
pub const LANDMARKS: &[(&str, bool, &str)] = &[
    ("asis", true, "anterior superior iliac spine"),
    ("psis", true, "posterior superior iliac spine"),
    ("sacrum", false, "sacrum (between the PSIS)"),
    ("trochanter", true, "greater trochanter"),
    ("thigh", true, "single thigh marker or wand (lateral thigh)"),
    ("thigh1", true, "thigh cluster marker 1"),
    ("thigh2", true, "thigh cluster marker 2"),
    ("thigh3", true, "thigh cluster marker 3"),
    ("thigh4", true, "thigh cluster marker 4"),
    ("knee_lat", true, "lateral femoral epicondyle"),
    ("knee_med", true, "medial femoral epicondyle"),
    ("fibula_head", true, "head of the fibula"),
    ("tibial_tuberosity", true, "tibial tuberosity"),
    ("shank", true, "single shank marker or wand (lateral shank)"),
    ("shank1", true, "shank cluster marker 1"),
    ("shank2", true, "shank cluster marker 2"),
    ("shank3", true, "shank cluster marker 3"),
    ("shank4", true, "shank cluster marker 4"),
    ("ankle_lat", true, "lateral malleolus"),
    ("ankle_med", true, "medial malleolus"),
    ("heel", true, "calcaneus (posterior heel)"),
    (
        "toe",
        true,
        "forefoot marker used for toe off: toe tip or second metatarsal head",
    ),
    ("mt1", true, "first metatarsal head (medial forefoot)"),
    ("mt5", true, "fifth metatarsal head (lateral forefoot)"),
    ("midfoot_sup", true, "dorsum of the midfoot"),
    ("midfoot_lat", true, "lateral midfoot"),
    ("c7", false, "spinous process of C7"),
    ("t8", false, "spinous process of T8"),
    ("t10", false, "spinous process of T10"),
    ("clavicle", false, "jugular notch (sternal end of the clavicles)"),
    ("clavicle", true, "on the clavicle beside the jugular notch"),
    ("sternum", false, "xiphoid process"),
    ("scapula", true, "on the scapula"),
    ("shoulder", true, "acromion"),
    ("upper_arm", true, "upper-arm marker or wand"),
    ("elbow_lat", true, "lateral humeral epicondyle"),
    ("elbow_med", true, "medial humeral epicondyle"),
    ("forearm", true, "forearm marker or wand"),
    ("wrist_rad", true, "radial styloid"),
    ("wrist_uln", true, "ulnar styloid / ulnar head"),
    ("hand", true, "hand: second metacarpal head or finger marker"),
    ("hand_mc5", true, "fifth metacarpal head"),
    ("head_front", true, "front of the head (temple)"),
    ("head_back", true, "back of the head"),
    ("head_top", false, "top of the head"),
    ("crutch1", true, "instrumented crutch: first frame marker up the shaft"),
    ("crutch2", true, "instrumented crutch: second frame marker"),
    ("crutch3", true, "instrumented crutch: third frame marker"),
    ("crutch_tip", true, "instrumented crutch: tip marker"),
];

/// Whether `name` is a landmark of the vocabulary (`heel_l`, `c7`, …).
pub fn is_landmark(name: &str) -> bool {
    LANDMARKS.iter().any(|(base, sided, _)| {
        if *sided {
            name.strip_suffix("_l")
                .or_else(|| name.strip_suffix("_r"))
                .is_some_and(|b| b == *base)
        } else {
            name == *base
        }
    })
}

/// The forefoot landmarks that stand for a side's toe-off marker, in order of preference.
pub const FOREFOOT: [&str; 3] = ["toe", "mt1", "mt5"];

/// The landmark (with its side suffix) and label of the first of `bases` that `landmarks`
/// (landmark → label) has on `side` (`"l"` or `"r"`): e.g. `(&FOREFOOT, "l")` gives `toe_l`,
/// else `mt1_l`, else `mt5_l`.
pub fn first_sided<'a>(
    landmarks: &'a std::collections::BTreeMap<String, String>,
    bases: &[&str],
    side: &str,
) -> Option<(String, &'a str)> {
    bases
        .iter()
        .map(|b| format!("{b}_{side}"))
        .find_map(|lm| landmarks.get(&lm).map(|l| (lm, l.as_str())))
}

/// A stage's marker name: `given` when the session names one (an override), else the label of
/// the first of `bases` the trial's mapping has on `side`, else `fallback`.
pub fn given_or_landmark(
    given: &str,
    landmarks: &std::collections::BTreeMap<String, String>,
    bases: &[&str],
    side: &str,
    fallback: &str,
) -> String {
    if !given.is_empty() {
        return given.to_string();
    }
    first_sided(landmarks, bases, side).map_or_else(|| fallback.to_string(), |(_, l)| l.to_string())
}

/// Every landmark name, in vocabulary order (`asis_l`, `asis_r`, `psis_l`, …).
pub fn landmark_names() -> Vec<String> {
    let mut out = Vec::new();
    for (base, sided, _) in LANDMARKS {
        if *sided {
            out.push(format!("{base}_l"));
            out.push(format!("{base}_r"));
        } else {
            out.push(base.to_string());
        }
    }
    out
}

/// The label without a vendor subject prefix: `A22:LTOE` → `LTOE` (the part after the last
/// colon); a label without a colon, or ending in one, is returned unchanged.
pub fn strip_prefix(label: &str) -> &str {
    match label.rsplit_once(':') {
        Some((_, rest)) if !rest.trim().is_empty() => rest,
        _ => label,
    }
}

/// An error of the marker-set module, one line: `FILE: ITEM: what is wrong`.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct MarkerSetError(pub String);

impl fmt::Display for MarkerSetError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.0)
    }
}
impl std::error::Error for MarkerSetError {}

/// One landmark of a profile: the labels it accepts (first = the protocol's own) and whether a
/// trial of the protocol is expected to carry it.
#[derive(Clone, Debug, PartialEq)]
pub struct ProfileLandmark {
    pub landmark: String,
    pub labels: Vec<String>,
    pub required: bool,
}

/// A marker-set profile.
#[derive(Clone, Debug, PartialEq)]
pub struct Profile {
    pub name: String,
    pub description: String,
    /// File it came from (`data/markersets/<name>.toml`), for messages.
    pub file: String,
    /// Landmarks in vocabulary order.
    pub landmarks: Vec<ProfileLandmark>,
    /// Labels that are computed or virtual points in this protocol (not markers).
    pub virtual_points: Vec<String>,
}

impl Profile {
    pub fn landmark(&self, name: &str) -> Option<&ProfileLandmark> {
        self.landmarks.iter().find(|l| l.landmark == name)
    }
    pub fn n_required(&self) -> usize {
        self.landmarks.iter().filter(|l| l.required).count()
    }
}

#[derive(Deserialize)]
#[serde(untagged)]
enum Labels {
    One(String),
    Many(Vec<String>),
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct ProfileFile {
    name: String,
    description: String,
    extends: Option<String>,
    #[serde(default)]
    virtual_points: Vec<String>,
    #[serde(default)]
    landmarks: BTreeMap<String, Labels>,
    #[serde(default)]
    optional: BTreeMap<String, Labels>,
}

/// A parsed profile file before `extends` is resolved.
struct RawProfile {
    file: String,
    extends: Option<String>,
    profile: Profile,
}

const SOURCES: &[(&str, &str)] = &[
    (
        "plugin_gait_lower.toml",
        include_str!("../../../../data/markersets/plugin_gait_lower.toml"),
    ),
    (
        "plugin_gait_full.toml",
        include_str!("../../../../data/markersets/plugin_gait_full.toml"),
    ),
    (
        "helen_hayes.toml",
        include_str!("../../../../data/markersets/helen_hayes.toml"),
    ),
    (
        "cast_qualisys.toml",
        include_str!("../../../../data/markersets/cast_qualisys.toml"),
    ),
    (
        "cast_visual3d.toml",
        include_str!("../../../../data/markersets/cast_visual3d.toml"),
    ),
    (
        "davis_bts.toml",
        include_str!("../../../../data/markersets/davis_bts.toml"),
    ),
    (
        "opensim_gait2354.toml",
        include_str!("../../../../data/markersets/opensim_gait2354.toml"),
    ),
    (
        "opensim_rajagopal.toml",
        include_str!("../../../../data/markersets/opensim_rajagopal.toml"),
    ),
    (
        "opensim_c3d_walking.toml",
        include_str!("../../../../data/markersets/opensim_c3d_walking.toml"),
    ),
    (
        "builtin_fullbody.toml",
        include_str!("../../../../data/markersets/builtin_fullbody.toml"),
    ),
];

/// The compiled-in profile files: (file name, text), for hashing or listing.
pub fn profile_sources() -> &'static [(&'static str, &'static str)] {
    SOURCES
}

/// The compiled-in profiles (`data/markersets/*.toml`), in file order. Their validity is
/// checked by this crate's tests; a broken file is a build defect and panics with its error.
pub fn builtin_profiles() -> &'static [Profile] {
    static CELL: OnceLock<Vec<Profile>> = OnceLock::new();
    CELL.get_or_init(|| {
        let files: Vec<(String, String)> = SOURCES
            .iter()
            .map(|(f, t)| (format!("data/markersets/{f}"), t.to_string()))
            .collect();
        parse_profiles(&files).unwrap_or_else(|e| panic!("{e}"))
    })
}

/// The built-in profile called `name`.
pub fn profile(name: &str) -> Option<&'static Profile> {
    builtin_profiles().iter().find(|p| p.name == name)
}

/// Names of the built-in profiles.
pub fn profile_names() -> Vec<&'static str> {
    builtin_profiles().iter().map(|p| p.name.as_str()).collect()
}

/// Parse profile files `(file name, text)` and resolve their `extends`. The file stem must be
/// the profile's name; names must be unique.
pub fn parse_profiles(files: &[(String, String)]) -> Result<Vec<Profile>, MarkerSetError> {
    let raw: Vec<RawProfile> = files.iter().map(|(f, t)| parse_raw(f, t)).collect::<Result<_, _>>()?;
    let mut seen = BTreeSet::new();
    for r in &raw {
        if !seen.insert(r.profile.name.clone()) {
            return Err(MarkerSetError(format!(
                "{}: name: another profile is called '{}'",
                r.file, r.profile.name
            )));
        }
    }
    raw.iter().map(|r| resolve_extends(r, &raw)).collect()
}

/// Parse one profile file (without resolving `extends`: a profile that extends another must be
/// read with [`parse_profiles`]).
pub fn parse_profile(file: &str, text: &str) -> Result<Profile, MarkerSetError> {
    let r = parse_raw(file, text)?;
    match &r.extends {
        Some(base) => Err(MarkerSetError(format!(
            "{file}: extends: '{base}' can only be resolved with the other profile files (parse_profiles)"
        ))),
        None => Ok(r.profile),
    }
}

fn toml_error(file: &str, text: &str, e: &toml::de::Error) -> MarkerSetError {
    let msg = e.message().trim().replace('\n', " ");
    match e.span() {
        Some(s) => {
            let line = text[..s.start.min(text.len())].matches('\n').count() + 1;
            let item = text
                .lines()
                .nth(line - 1)
                .and_then(|l| l.split('=').next())
                .map(|k| k.trim().trim_matches(|c| c == '[' || c == ']'))
                .filter(|k| !k.is_empty() && !k.starts_with('#'))
                .map(|k| format!(" {k}:"))
                .unwrap_or_default();
            MarkerSetError(format!("{file}:{line}:{item} {msg}"))
        }
        None => MarkerSetError(format!("{file}: {msg}")),
    }
}

fn parse_raw(file: &str, text: &str) -> Result<RawProfile, MarkerSetError> {
    let f: ProfileFile = toml::from_str(text).map_err(|e| toml_error(file, text, &e))?;
    let err = |item: &str, why: String| MarkerSetError(format!("{file}: {item}: {why}"));
    let stem = std::path::Path::new(file)
        .file_stem()
        .and_then(|s| s.to_str())
        .unwrap_or("");
    if f.name != stem {
        return Err(err("name", format!("'{}' must be the file's name '{stem}'", f.name)));
    }
    if f.description.trim().is_empty() {
        return Err(err("description", "must not be empty".into()));
    }
    let mut landmarks = Vec::new();
    let mut owner: BTreeMap<String, String> = BTreeMap::new();
    for (table, map, required) in [("landmarks", &f.landmarks, true), ("optional", &f.optional, false)] {
        for (lm, labels) in map {
            let item = format!("{table}.{lm}");
            if !is_landmark(lm) {
                return Err(err(
                    &item,
                    "not a landmark of the vocabulary (data/markersets/README.md)".into(),
                ));
            }
            if landmarks.iter().any(|l: &ProfileLandmark| &l.landmark == lm) {
                return Err(err(&item, "listed in both [landmarks] and [optional]".into()));
            }
            let labels = match labels {
                Labels::One(s) => vec![s.clone()],
                Labels::Many(v) => v.clone(),
            };
            if labels.is_empty() || labels.iter().any(|l| l.trim().is_empty()) {
                return Err(err(&item, "needs one or more non-empty labels".into()));
            }
            for l in &labels {
                if let Some(other) = owner.insert(l.trim().to_ascii_lowercase(), lm.clone()) {
                    if &other != lm {
                        return Err(err(&item, format!("label '{l}' is also given for {other}")));
                    }
                }
            }
            landmarks.push(ProfileLandmark {
                landmark: lm.clone(),
                labels,
                required,
            });
        }
    }
    Ok(RawProfile {
        file: file.to_string(),
        extends: f.extends,
        profile: Profile {
            name: f.name,
            description: f.description,
            file: file.to_string(),
            landmarks,
            virtual_points: f.virtual_points,
        },
    })
}

fn resolve_extends(r: &RawProfile, all: &[RawProfile]) -> Result<Profile, MarkerSetError> {
    let mut p = r.profile.clone();
    let mut chain = vec![p.name.clone()];
    let mut next = r.extends.clone();
    while let Some(base) = next {
        let b = all
            .iter()
            .find(|x| x.profile.name == base)
            .ok_or_else(|| MarkerSetError(format!("{}: extends: no profile called '{base}'", r.file)))?;
        if chain.contains(&base) {
            return Err(MarkerSetError(format!(
                "{}: extends: '{base}' extends this profile again ({})",
                r.file,
                chain.join(" -> ")
            )));
        }
        chain.push(base);
        for l in &b.profile.landmarks {
            if p.landmark(&l.landmark).is_none() {
                p.landmarks.push(l.clone());
            }
        }
        p.virtual_points.extend(b.profile.virtual_points.iter().cloned());
        next = b.extends.clone();
    }
    let order = landmark_names();
    let rank = |n: &str| order.iter().position(|o| o == n).unwrap_or(usize::MAX);
    p.landmarks.sort_by_key(|l| rank(&l.landmark));
    Ok(p)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_builtin_profile_parses_and_is_named_after_its_file() {
        let ps = builtin_profiles();
        assert_eq!(ps.len(), SOURCES.len());
        for p in ps {
            assert!(p.file.ends_with(&format!("{}.toml", p.name)), "{}", p.file);
            assert!(p.n_required() >= 4, "{}: {} required landmarks", p.name, p.n_required());
        }
        // extends: the full body carries the lower body's landmarks
        let full = profile("plugin_gait_full").unwrap();
        assert_eq!(full.landmark("heel_l").unwrap().labels, ["LHEE"]);
        assert!(!full.landmark("sacrum").unwrap().required);
    }

    #[test]
    fn a_label_means_the_same_landmark_in_every_profile() {
        let mut seen: BTreeMap<String, (String, String)> = BTreeMap::new();
        for p in builtin_profiles() {
            for l in &p.landmarks {
                for label in &l.labels {
                    let key = label.to_ascii_lowercase();
                    if let Some((lm, other)) = seen.get(&key) {
                        assert_eq!(
                            lm, &l.landmark,
                            "'{label}' is {} in {} but {lm} in {other}",
                            l.landmark, p.name
                        );
                    } else {
                        seen.insert(key, (l.landmark.clone(), p.name.clone()));
                    }
                }
            }
        }
    }

    #[test]
    fn the_readme_documents_every_landmark_and_profile() {
        let readme = include_str!("../../../../data/markersets/README.md");
        for n in landmark_names() {
            let base = n.strip_suffix("_l").or_else(|| n.strip_suffix("_r")).unwrap_or(&n);
            assert!(readme.contains(&format!("`{base}")), "README lacks landmark {n}");
        }
        for p in builtin_profiles() {
            assert!(
                readme.contains(&format!("`{}`", p.name)),
                "README lacks profile {}",
                p.name
            );
        }
    }

    #[test]
    fn profile_errors_are_one_line_and_name_the_file_and_item() {
        let bad = [
            ("x.toml", "name = \"x\"\ndescription = \"d\"\nfoo = 1\n", "x.toml:3"),
            ("x.toml", "name = \"y\"\ndescription = \"d\"\n", "x.toml: name:"),
            (
                "x.toml",
                "name = \"x\"\ndescription = \"d\"\n[landmarks]\nheel_q = \"LHEE\"\n",
                "x.toml: landmarks.heel_q: not a landmark",
            ),
            (
                "x.toml",
                "name = \"x\"\ndescription = \"d\"\n[landmarks]\nheel_l = \"LHEE\"\ntoe_l = \"lhee\"\n",
                "x.toml: landmarks.toe_l: label 'lhee' is also given for heel_l",
            ),
            (
                "x.toml",
                "name = \"x\"\ndescription = \"d\"\n[landmarks]\nheel_l = []\n",
                "x.toml: landmarks.heel_l: needs one or more",
            ),
        ];
        for (f, t, want) in bad {
            let e = parse_profile(f, t).unwrap_err().to_string();
            assert!(e.starts_with(want), "{e:?} does not start with {want:?}");
            assert!(!e.contains('\n'), "{e:?}");
        }
        let files = vec![(
            "a.toml".to_string(),
            "name = \"a\"\ndescription = \"d\"\nextends = \"b\"\n".to_string(),
        )];
        let e = parse_profiles(&files).unwrap_err().to_string();
        assert_eq!(e, "a.toml: extends: no profile called 'b'");
    }

    #[test]
    fn prefixes_are_stripped_only_before_a_colon() {
        assert_eq!(strip_prefix("A22:LTOE"), "LTOE");
        assert_eq!(strip_prefix("Sub:ject:LTOE"), "LTOE");
        assert_eq!(strip_prefix("LTOE"), "LTOE");
        assert_eq!(strip_prefix("odd:"), "odd:");
        assert!(is_landmark("heel_l") && is_landmark("c7") && is_landmark("clavicle_r"));
        assert!(!is_landmark("heel") && !is_landmark("c7_l") && !is_landmark("profile"));
    }
}
