//! Scoring profiles against a trial's labels and building the landmark → label mapping.

use std::collections::{BTreeMap, BTreeSet, HashMap};

use serde::Serialize;

use super::points::{non_marker_by_name, non_marker_points, NonMarker};
use super::{builtin_profiles, strip_prefix, Profile, ProfileLandmark};
use crate::c3d::C3dFile;

/// Landmarks a gait session cannot do without: named in the message when they are not found.
const ESSENTIAL: &[&str] = &[
    "heel_l", "heel_r", "toe_l", "toe_r", "asis_l", "asis_r", "psis_l", "psis_r",
];

/// The landmark → label mapping of one trial, and what could not be mapped.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct Mapping {
    /// The profile the mapping follows; `None` when no profile fits the labels.
    pub profile: Option<String>,
    /// Landmark → label as the file writes it (prefix included).
    pub landmarks: BTreeMap<String, String>,
    /// Marker labels mapped to no landmark (file order).
    pub unmapped: Vec<String>,
    /// Model outputs and virtual points (not markers; never "unmapped").
    pub non_markers: Vec<NonMarker>,
    /// Landmarks the profile expects that the trial lacks (with no profile: the essential
    /// ones — heels, toes, ASIS, PSIS — that were not found).
    pub missing: Vec<String>,
    /// What was decided along the way: borrowed landmarks, repeated labels, overrides.
    pub notes: Vec<String>,
    /// One line: the profile (or that none fits), landmarks found, score, runner-up.
    pub summary: String,
    /// The summary, then what to add to `[markers]` when something is missing or unmapped.
    pub explanation: String,
}

impl Mapping {
    /// The label of `landmark`, as the file writes it.
    pub fn label(&self, landmark: &str) -> Option<&str> {
        self.landmarks.get(landmark).map(String::as_str)
    }

    /// The forefoot marker for toe-off events on `side` (`"l"` or `"r"`): `toe`, else `mt1`,
    /// else `mt5`, as (landmark, label).
    pub fn event_toe(&self, side: &str) -> Option<(String, &str)> {
        super::first_sided(&self.landmarks, &super::FOREFOOT, side)
    }
}

/// How well one profile fits a trial's labels.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ProfileScore {
    pub profile: String,
    /// Landmarks found (required and optional).
    pub matched: usize,
    pub required: usize,
    pub required_found: usize,
    /// Marker labels this profile cannot map.
    pub unmatched: usize,
    /// `matched − 0.25 × required landmarks missing − 0.5 × marker labels unmatched`.
    pub score: f64,
}

impl ProfileScore {
    fn coverage(&self) -> f64 {
        self.required_found as f64 / self.required.max(1) as f64
    }
    /// At least 4 landmarks, and 30 % of the required ones or every marker label mapped.
    pub fn fits(&self) -> bool {
        self.matched >= 4 && (self.coverage() >= 0.3 || self.unmatched == 0)
    }
}

/// The result of [`recognise`]: the mapping of the best profile and every profile's score.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Recognition {
    pub mapping: Mapping,
    /// Every profile, best first.
    pub ranking: Vec<ProfileScore>,
}

impl Recognition {
    /// The best profile's score (0 without profiles).
    pub fn score(&self) -> f64 {
        self.ranking.first().map_or(0.0, |s| s.score)
    }
}

/// A trial's labels prepared for matching.
pub(crate) struct Prepared<'a> {
    pub labels: &'a [String],
    /// Whether vendor subject prefixes are stripped for matching.
    pub strip: bool,
    /// Match key per label: lower case, prefix stripped when asked.
    pub keys: Vec<String>,
    /// Why a label is not a marker (`None`: a marker).
    pub non_marker: Vec<Option<String>>,
    /// Key → indices of the marker labels with that key (file order).
    index: HashMap<String, Vec<usize>>,
}

impl Prepared<'_> {
    fn n_markers(&self) -> usize {
        self.non_marker.iter().filter(|n| n.is_none()).count()
    }
    /// Index of the label `key` matches that is not taken yet.
    fn take(&self, key: &str, used: &[bool]) -> Option<usize> {
        self.index.get(key)?.iter().copied().find(|&i| !used[i])
    }
    /// The first free label any alias of `lm` matches, marked used.
    fn claim(&self, lm: &ProfileLandmark, used: &mut [bool]) -> Option<usize> {
        let i = lm
            .labels
            .iter()
            .find_map(|a| self.take(&a.trim().to_ascii_lowercase(), used))?;
        used[i] = true;
        Some(i)
    }
    /// A label given by name: exactly as written, else by its match key.
    pub fn find(&self, label: &str) -> Option<usize> {
        self.labels.iter().position(|l| l == label).or_else(|| {
            let k = key_of(label, self.strip);
            self.keys.iter().position(|x| *x == k)
        })
    }
}

fn key_of(label: &str, strip: bool) -> String {
    let l = if strip { strip_prefix(label) } else { label };
    l.trim().to_ascii_lowercase()
}

pub(crate) fn prepare<'a>(
    labels: &'a [String],
    known: &[NonMarker],
    strip: bool,
    profiles: &[Profile],
) -> Prepared<'a> {
    let keys: Vec<String> = labels.iter().map(|l| key_of(l, strip)).collect();
    let all_upper: BTreeSet<String> = keys.iter().map(|k| k.to_ascii_uppercase()).collect();
    let non_marker: Vec<Option<String>> = labels
        .iter()
        .zip(&keys)
        .map(|(l, k)| {
            known
                .iter()
                .find(|n| &n.label == l)
                .map(|n| n.reason.clone())
                .or_else(|| non_marker_by_name(k, &all_upper, profiles))
        })
        .collect();
    let mut index: HashMap<String, Vec<usize>> = HashMap::new();
    for (i, k) in keys.iter().enumerate() {
        if non_marker[i].is_none() && !k.is_empty() {
            index.entry(k.clone()).or_default().push(i);
        }
    }
    Prepared {
        labels,
        strip,
        keys,
        non_marker,
        index,
    }
}

/// Match one profile: landmark → label index, and its score.
pub(crate) fn match_profile(p: &Profile, prep: &Prepared) -> (BTreeMap<String, usize>, ProfileScore) {
    let mut used = vec![false; prep.labels.len()];
    let mut map = BTreeMap::new();
    for lm in &p.landmarks {
        if let Some(i) = prep.claim(lm, &mut used) {
            map.insert(lm.landmark.clone(), i);
        }
    }
    let required = p.n_required();
    let required_found = p
        .landmarks
        .iter()
        .filter(|l| l.required && map.contains_key(&l.landmark))
        .count();
    let unmatched = prep.n_markers() - map.len();
    let score = map.len() as f64 - 0.25 * (required - required_found) as f64 - 0.5 * unmatched as f64;
    let s = ProfileScore {
        profile: p.name.clone(),
        matched: map.len(),
        required,
        required_found,
        unmatched,
        score,
    };
    (map, s)
}

/// Recognise the marker set of a trial from its point labels (prefixes stripped, no C3D
/// subgroup information): see [`recognise_with`].
pub fn recognise(labels: &[String]) -> Recognition {
    recognise_with(labels, &[], true)
}

/// Recognise the marker set of a C3D file: its point labels, with the points its POINT
/// subgroups declare as model outputs left out.
pub fn recognise_c3d(c3d: &C3dFile) -> Recognition {
    recognise_with(&c3d.point_labels, &non_marker_points(c3d), true)
}

/// Score every built-in profile against `labels` and map the best one's landmarks. `known`:
/// labels already known not to be markers (e.g. [`non_marker_points`]); `strip`: match
/// without vendor subject prefixes. Labels of other profiles map the landmarks the best one
/// leaves unmapped ("borrowed", noted). When no profile fits, the mapping holds what could be
/// found and its explanation says what to add.
pub fn recognise_with(labels: &[String], known: &[NonMarker], strip: bool) -> Recognition {
    recognise_among(builtin_profiles(), labels, known, strip)
}

pub(crate) fn recognise_among(
    profiles: &[Profile],
    labels: &[String],
    known: &[NonMarker],
    strip: bool,
) -> Recognition {
    let prep = prepare(labels, known, strip, profiles);
    let mut scored: Vec<(BTreeMap<String, usize>, ProfileScore, &Profile)> = profiles
        .iter()
        .map(|p| {
            let (m, s) = match_profile(p, &prep);
            (m, s, p)
        })
        .collect();
    scored.sort_by(|a, b| {
        b.1.score
            .total_cmp(&a.1.score)
            .then(b.1.coverage().total_cmp(&a.1.coverage()))
            .then(a.1.profile.cmp(&b.1.profile))
    });
    let ranking: Vec<ProfileScore> = scored.iter().map(|s| s.1.clone()).collect();
    let Some((best_map, best, best_p)) = scored.into_iter().next() else {
        let mapping = build_mapping(None, BTreeMap::new(), &prep, Vec::new());
        return Recognition { mapping, ranking };
    };
    let mut assigned = best_map;
    let mut notes = Vec::new();
    borrow(profiles, &prep, &mut assigned, &mut notes);
    let fits = best.fits();
    let mut mapping = build_mapping(fits.then_some(best_p), assigned, &prep, notes);
    let runner_up = ranking
        .get(1)
        .map(|r| format!("; next: {} (score {:.1})", r.profile, r.score))
        .unwrap_or_default();
    let borrowed = mapping.landmarks.len() - best.matched;
    let borrowed = if borrowed > 0 {
        format!(" (+{borrowed} by other profiles' labels)")
    } else {
        String::new()
    };
    let head = if fits {
        format!(
            "{} ({}): {} landmarks{borrowed}, {}/{} required, score {:.1}{runner_up}",
            best.profile, best_p.description, best.matched, best.required_found, best.required, best.score
        )
    } else {
        format!(
            "no marker-set profile fits these {} marker labels (best: {} with {} landmarks, score {:.1}){runner_up}",
            prep.n_markers(),
            best.profile,
            best.matched,
            best.score
        )
    };
    mapping.explanation = format!("{head}. {}", mapping.explanation);
    mapping.summary = head;
    Recognition { mapping, ranking }
}

/// Map labels the chosen profile leaves over through the other profiles' aliases.
fn borrow(profiles: &[Profile], prep: &Prepared, assigned: &mut BTreeMap<String, usize>, notes: &mut Vec<String>) {
    let mut used = vec![false; prep.labels.len()];
    for &i in assigned.values() {
        used[i] = true;
    }
    for p in profiles {
        for lm in &p.landmarks {
            if assigned.contains_key(&lm.landmark) {
                continue;
            }
            if let Some(i) = prep.claim(lm, &mut used) {
                assigned.insert(lm.landmark.clone(), i);
                notes.push(format!("{} = {} (a label of {})", lm.landmark, prep.labels[i], p.name));
            }
        }
    }
}

/// The mapping from assigned label indices; its explanation says what is missing and what to
/// add.
pub(crate) fn build_mapping(
    profile: Option<&Profile>,
    assigned: BTreeMap<String, usize>,
    prep: &Prepared,
    mut notes: Vec<String>,
) -> Mapping {
    let used: BTreeSet<usize> = assigned.values().copied().collect();
    let mut unmapped = Vec::new();
    let mut non_markers = Vec::new();
    for (i, l) in prep.labels.iter().enumerate() {
        match &prep.non_marker[i] {
            Some(reason) => non_markers.push(NonMarker {
                label: l.clone(),
                reason: reason.clone(),
            }),
            None if !used.contains(&i) => unmapped.push(l.clone()),
            None => {}
        }
    }
    let mut repeated: BTreeMap<&str, usize> = BTreeMap::new();
    for (k, nm) in prep.keys.iter().zip(&prep.non_marker) {
        if nm.is_none() && !k.is_empty() {
            *repeated.entry(k.as_str()).or_default() += 1;
        }
    }
    if prep.strip {
        let prefixes: BTreeSet<&str> = prep
            .labels
            .iter()
            .filter_map(|l| l.rsplit_once(':').filter(|(_, r)| !r.trim().is_empty()).map(|(p, _)| p))
            .collect();
        if !prefixes.is_empty() {
            let list: Vec<String> = prefixes.iter().map(|p| format!("'{p}:'")).collect();
            notes.push(format!("subject prefixes {} stripped for matching", list.join(", ")));
        }
    }
    for (k, n) in repeated.iter().filter(|(_, n)| **n > 1) {
        notes.push(format!(
            "'{k}' occurs {n} times (several subjects?): the first is mapped, the others are unmapped"
        ));
    }
    let landmarks: BTreeMap<String, String> = assigned
        .into_iter()
        .map(|(lm, i)| (lm, prep.labels[i].clone()))
        .collect();
    let missing: Vec<String> = match profile {
        Some(p) => p
            .landmarks
            .iter()
            .filter(|l| l.required && !landmarks.contains_key(&l.landmark))
            .map(|l| l.landmark.clone())
            .collect(),
        None => ESSENTIAL
            .iter()
            .filter(|l| !landmarks.contains_key(**l))
            .map(|l| l.to_string())
            .collect(),
    };
    let mut advice = Vec::new();
    let essential_missing: Vec<&String> = missing.iter().filter(|m| ESSENTIAL.contains(&m.as_str())).collect();
    if profile.is_none() {
        advice.push(
            "map the landmarks in the session's [markers] table (heel_l = \"LABEL\", toe_l, heel_r, toe_r, asis_l, \
             asis_r, …) or add a profile to data/markersets (see its README)"
                .to_string(),
        );
    } else if !essential_missing.is_empty() {
        let list: Vec<String> = essential_missing.iter().map(|m| format!("{m} = \"LABEL\"")).collect();
        advice.push(format!(
            "not found: add {} to [markers] if the trial has them",
            list.join(", ")
        ));
    }
    if !unmapped.is_empty() {
        let shown: Vec<&str> = unmapped.iter().take(12).map(String::as_str).collect();
        let more = if unmapped.len() > shown.len() {
            format!(" and {} more", unmapped.len() - shown.len())
        } else {
            String::new()
        };
        advice.push(format!(
            "{} marker labels unmapped ({}{more}): name the landmarks among them in [markers]",
            unmapped.len(),
            shown.join(", ")
        ));
    }
    Mapping {
        summary: String::new(),
        profile: profile.map(|p| p.name.clone()),
        landmarks,
        unmapped,
        non_markers,
        missing,
        notes,
        explanation: if advice.is_empty() {
            "Every marker label is mapped.".into()
        } else {
            format!("{}.", advice.join("; "))
        },
    }
}
