//! `gaitlab init DIR [--out session.toml]`: inspect a folder of capture files (C3D, TRC with
//! GRF MOT and OpenSim ExternalLoads XML, crutch load-cell CSV) and write a commented session
//! file: the trials and their kinds, the lab's vertical axis, units and plates, the recognised
//! marker-set profile and its landmark → label mapping, the `[events]` foot markers and the
//! subject fields to fill in. Every guess is explained in a comment next to it. An existing
//! file is never overwritten.

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use gaitlab_mocap as mocap;
use mocap::markerset::{self, Mapping, Recognition};
use mocap::MarkerData;

use crate::session::Session;

/// Force (N) above which a plate counts as loaded.
const LOADED_N: f64 = 20.0;
/// Pelvis travel (m) from which a trial is a walk; below `STATIC_TRAVEL_M` it may be static.
const WALK_TRAVEL_M: f64 = 0.5;
const STATIC_TRAVEL_M: f64 = 0.3;
/// Heel excursion about the pelvis (m) from which the feet step (walking in place too).
const WALK_SWING_M: f64 = 0.35;
const STATIC_SWING_M: f64 = 0.2;

/// One force plate of a C3D trial.
struct PlateScan {
    plate_type: u32,
    loaded_fraction: f64,
    peak_n: f64,
    /// Mean force while loaded (lab frame).
    mean_force_n: [f64; 3],
}

/// A GRF `.mot` file.
struct MotScan {
    file: PathBuf,
    /// Summed |mean| of the `*force_v{x,y,z}` columns per axis.
    force_n: [f64; 3],
    external_loads: Option<PathBuf>,
}

/// What `init` learns about one marker file.
struct TrialScan {
    file: PathBuf,
    name: String,
    markers: MarkerData,
    /// `mm (C3D POINT:UNITS)` and the like.
    units: String,
    plates: Vec<PlateScan>,
    n_events: usize,
    recognition: Recognition,
    /// C3D SUBJECTS:IS_STATIC.
    is_static: Option<bool>,
    subject: SubjectHints,
    mot: Option<MotScan>,
    loadcell: Option<(PathBuf, Vec<String>)>,
}

#[derive(Default, Clone)]
struct SubjectHints {
    id: Option<String>,
    mass_kg: Option<f64>,
    height_m: Option<f64>,
}

/// The kind guessed for a trial and why.
struct KindGuess {
    kind: &'static str,
    why: String,
}

/// Inspect `dir` and write its session file (`out`, default `DIR/session.toml`). Returns a
/// summary for the terminal.
pub fn run(dir: &Path, out: Option<&Path>) -> Result<String, String> {
    let out = out.map(Path::to_path_buf).unwrap_or_else(|| dir.join("session.toml"));
    if out.exists() {
        return Err(format!(
            "{}: already exists; gaitlab init never overwrites a file (remove it or pass another --out)",
            out.display()
        ));
    }
    let out_dir = match out.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    };
    if !out_dir.is_dir() {
        return Err(format!("{}: folder does not exist", out_dir.display()));
    }
    let text = session_text(dir, &out_dir)?;
    let text = checked(&out, text)?;
    let mut f = std::fs::OpenOptions::new()
        .write(true)
        .create_new(true)
        .open(&out)
        .map_err(|e| format!("{}: cannot create: {e}", out.display()))?;
    std::io::Write::write_all(&mut f, text.as_bytes()).map_err(|e| format!("{}: {e}", out.display()))?;
    let n = plural(text.matches("[[trial]]").count(), "trial");
    Ok(format!(
        "wrote {} ({n}); check the CHECK and PLACEHOLDER comments, then: gaitlab run {}",
        out.display(),
        out.display()
    ))
}

/// The session text, checked to load with the session loader.
fn checked(out: &Path, text: String) -> Result<String, String> {
    Session::parse(out, &text).map_err(|e| format!("{}: the session init wrote does not load: {e}", out.display()))?;
    Ok(text)
}

/// Files of `dir` (not its subfolders) by lower-case extension, sorted by name.
fn list_files(dir: &Path) -> Result<BTreeMap<String, Vec<PathBuf>>, String> {
    let rd = std::fs::read_dir(dir).map_err(|e| format!("{}: cannot read the folder: {e}", dir.display()))?;
    let mut files: Vec<PathBuf> = rd.flatten().map(|e| e.path()).filter(|p| p.is_file()).collect();
    files.sort();
    let mut by_ext: BTreeMap<String, Vec<PathBuf>> = BTreeMap::new();
    for f in files {
        let ext = f
            .extension()
            .and_then(|e| e.to_str())
            .unwrap_or("")
            .to_ascii_lowercase();
        by_ext.entry(ext).or_default().push(f);
    }
    Ok(by_ext)
}

fn stem(p: &Path) -> String {
    p.file_stem().and_then(|s| s.to_str()).unwrap_or("").to_string()
}

/// A trial name from a file stem: letters, digits, `_`, `-`; unique among `taken`.
fn trial_name(stem: &str, taken: &[String]) -> String {
    let mut base: String = stem
        .chars()
        .map(|c| if c.is_ascii_alphanumeric() || c == '-' { c } else { '_' })
        .collect();
    base = base.trim_matches('_').to_string();
    if base.is_empty() || base == "session" {
        base = format!("trial_{base}").trim_end_matches('_').to_string();
    }
    let mut name = base.clone();
    let mut k = 2;
    while taken.contains(&name) {
        name = format!("{base}_{k}");
        k += 1;
    }
    name
}

fn scan_c3d(path: &Path, taken: &[String]) -> Result<TrialScan, String> {
    let c = mocap::c3d::C3dFile::open(path).map_err(|e| e.to_string())?;
    let cap = c.to_capture();
    let plates = cap
        .plate_data
        .plates
        .iter()
        .zip(&cap.plates)
        .map(|(w, p)| plate_scan(&w.force_n, p.plate_type))
        .collect();
    let first_f64 = |g: &str, n: &str| c.param(g, n).and_then(|p| p.first()).filter(|v| v.is_finite());
    let subject = SubjectHints {
        id: c
            .strings_multi("SUBJECTS", "NAMES")
            .into_iter()
            .map(|s| s.trim().to_string())
            .find(|s| !s.is_empty()),
        mass_kg: first_f64("PROCESSING", "Bodymass").filter(|m| *m > 0.0 && *m < 500.0),
        height_m: first_f64("PROCESSING", "Height")
            .map(|h| if h > 3.0 { h / 1000.0 } else { h })
            .filter(|h| *h > 0.3 && *h < 3.0),
    };
    Ok(TrialScan {
        file: path.to_path_buf(),
        name: trial_name(&stem(path), taken),
        units: format!("{} (C3D POINT:UNITS)", c.point_units),
        plates,
        n_events: cap.events.len(),
        recognition: markerset::recognise_c3d(&c),
        is_static: first_f64("SUBJECTS", "IS_STATIC").map(|v| v != 0.0),
        subject,
        markers: cap.markers,
        mot: None,
        loadcell: None,
    })
}

fn plate_scan(force_n: &[[f64; 3]], plate_type: u32) -> PlateScan {
    let mut n_finite = 0usize;
    let mut n_loaded = 0usize;
    let mut peak: f64 = 0.0;
    let mut sum = [0.0; 3];
    for f in force_n.iter().filter(|f| f.iter().all(|x| x.is_finite())) {
        n_finite += 1;
        let mag = (f[0] * f[0] + f[1] * f[1] + f[2] * f[2]).sqrt();
        peak = peak.max(mag);
        if mag > LOADED_N {
            n_loaded += 1;
            for k in 0..3 {
                sum[k] += f[k];
            }
        }
    }
    let d = n_loaded.max(1) as f64;
    PlateScan {
        plate_type,
        loaded_fraction: n_loaded as f64 / n_finite.max(1) as f64,
        peak_n: peak,
        mean_force_n: [sum[0] / d, sum[1] / d, sum[2] / d],
    }
}

fn scan_trc(path: &Path, taken: &[String]) -> Result<TrialScan, String> {
    let t = gaitlab_opensim::trc::read_trc_file(path).map_err(|e| e.to_string())?;
    Ok(TrialScan {
        file: path.to_path_buf(),
        name: trial_name(&stem(path), taken),
        units: format!("{} (TRC header)", t.units.as_str()),
        plates: Vec::new(),
        n_events: 0,
        recognition: markerset::recognise(&t.markers.labels),
        is_static: None,
        subject: SubjectHints::default(),
        markers: t.markers,
        mot: None,
        loadcell: None,
    })
}

/// A `.mot` with ground-force columns (`…force_vx|vy|vz`); `None` for other storages (IK
/// results, …).
fn scan_mot(path: &Path) -> Option<MotScan> {
    let st = gaitlab_opensim::storage::read_storage(path).ok()?;
    let mut force = [0.0; 3];
    let mut any = false;
    for (name, col) in st.table.columns() {
        let n = name.to_ascii_lowercase();
        let axis = ["vx", "vy", "vz"].iter().position(|s| n.ends_with(s));
        if let (true, Some(k)) = (n.contains("force"), axis) {
            let finite: Vec<f64> = col.iter().copied().filter(|x| x.is_finite()).collect();
            if !finite.is_empty() {
                force[k] += (finite.iter().sum::<f64>() / finite.len() as f64).abs();
                any = true;
            }
        }
    }
    any.then(|| MotScan {
        file: path.to_path_buf(),
        force_n: force,
        external_loads: None,
    })
}

/// The `<datafile>` an OpenSim ExternalLoads XML names, if the file is one.
fn external_loads_datafile(path: &Path) -> Option<String> {
    let text = std::fs::read_to_string(path).ok()?;
    if !text.contains("<ExternalLoads") {
        return None;
    }
    let start = text.find("<datafile>")? + "<datafile>".len();
    let end = start + text[start..].find("</datafile>")?;
    let df = text[start..end].trim();
    Path::new(df).file_name().and_then(|n| n.to_str()).map(String::from)
}

/// Scan every capture file of `dir`: the trials (with their GRF `.mot`, ExternalLoads XML and
/// load-cell CSV paired by name), and notes on the files left out.
fn scan_dir(dir: &Path) -> Result<(Vec<TrialScan>, Vec<String>), String> {
    let files = list_files(dir)?;
    let get = |e: &str| files.get(e).cloned().unwrap_or_default();
    let mut trials: Vec<TrialScan> = Vec::new();
    let mut notes = Vec::new();
    for (ext, scan) in [("c3d", scan_c3d as fn(&Path, &[String]) -> _), ("trc", scan_trc)] {
        for f in get(ext) {
            let taken: Vec<String> = trials.iter().map(|t| t.name.clone()).collect();
            match scan(&f, &taken) {
                Ok(t) if t.markers.labels.is_empty() => {
                    notes.push(format!("{}: no marker points: left out", file_name(&f)))
                }
                Ok(t) => trials.push(t),
                Err(e) => notes.push(format!("{e}: left out")),
            }
        }
    }
    if trials.is_empty() {
        return Err(format!(
            "{}: no readable capture file (.c3d, or .trc with an optional GRF .mot) in this folder",
            dir.display()
        ));
    }
    let mut mots: Vec<MotScan> = Vec::new();
    for f in get("mot") {
        match scan_mot(&f) {
            Some(m) => mots.push(m),
            None => notes.push(format!(
                "{}: no ground-force columns (not plate data): left out",
                file_name(&f)
            )),
        }
    }
    for x in get("xml") {
        if let Some(df) = external_loads_datafile(&x) {
            if let Some(m) = mots
                .iter_mut()
                .find(|m| file_name(&m.file) == df && m.external_loads.is_none())
            {
                m.external_loads = Some(x);
            }
        }
    }
    pair_by_prefix(&mut trials, &mut mots);
    for f in get("csv") {
        match mocap::loadcell::read_loadcell_csv(&f, &Default::default()) {
            Ok(d) => {
                let owner = longest_prefix_owner(&trials, &stem(&f), |t| t.loadcell.is_none());
                match owner {
                    Some(i) => trials[i].loadcell = Some((f, d.labels)),
                    None => notes.push(format!(
                        "{}: load-cell log of no trial (name it after one): left out",
                        file_name(&f)
                    )),
                }
            }
            Err(e) => notes.push(format!("{e}: not a load-cell log, left out")),
        }
    }
    // a GRF file named after no trial goes with the only walk-like TRC trial without one
    let free: Vec<usize> = (0..trials.len())
        .filter(|&i| trials[i].mot.is_none() && trials[i].plates.is_empty() && is_trc(&trials[i]))
        .filter(|&i| !stem(&trials[i].file).to_ascii_lowercase().contains("static"))
        .collect();
    if let ([i], 1) = (free.as_slice(), mots.len()) {
        let m = mots.remove(0);
        notes.push(format!(
            "{} is named after no trial: paired with {}, the only marker file without plate data",
            file_name(&m.file),
            file_name(&trials[*i].file)
        ));
        trials[*i].mot = Some(m);
    }
    for m in mots {
        notes.push(format!(
            "{}: GRF of no trial (name it after one): left out",
            file_name(&m.file)
        ));
    }
    Ok((trials, notes))
}

fn is_trc(t: &TrialScan) -> bool {
    t.file.extension().is_some_and(|e| e.eq_ignore_ascii_case("trc"))
}

fn file_name(p: &Path) -> String {
    p.file_name().and_then(|n| n.to_str()).unwrap_or("").to_string()
}

/// The trial whose file stem is the longest prefix of `name` (among those `free` accepts).
fn longest_prefix_owner(trials: &[TrialScan], name: &str, free: impl Fn(&TrialScan) -> bool) -> Option<usize> {
    let name = name.to_ascii_lowercase();
    (0..trials.len())
        .filter(|&i| free(&trials[i]) && name.starts_with(&stem(&trials[i].file).to_ascii_lowercase()))
        .max_by_key(|&i| stem(&trials[i].file).len())
}

fn pair_by_prefix(trials: &mut [TrialScan], mots: &mut Vec<MotScan>) {
    let mut k = 0;
    while k < mots.len() {
        let owner = longest_prefix_owner(trials, &stem(&mots[k].file), |t| t.mot.is_none() && is_trc(t));
        match owner {
            Some(i) => trials[i].mot = Some(mots.remove(k)),
            None => k += 1,
        }
    }
}

/// The lab's vertical axis: where gravity loads the plates (C3D plates and GRF files), else
/// the axis along which the markers spread most in each frame (a standing or walking body is
/// taller than it is wide).
fn vertical_axis(trials: &[TrialScan]) -> (usize, String) {
    let mut force = [0.0; 3];
    let mut n = 0;
    for t in trials {
        let plates = t
            .plates
            .iter()
            .filter(|p| p.loaded_fraction > 0.0)
            .map(|p| p.mean_force_n);
        for f in plates.chain(t.mot.iter().map(|m| m.force_n)) {
            for (acc, x) in force.iter_mut().zip(f) {
                *acc += x.abs();
            }
            n += 1;
        }
    }
    let argmax = |v: [f64; 3]| (0..3).max_by(|&a, &b| v[a].total_cmp(&v[b])).unwrap_or(2);
    let axis_name = |k: usize| ["x", "y", "z"][k];
    if n > 0 && force.iter().sum::<f64>() > 0.0 {
        let k = argmax(force);
        let share = force[k] / force.iter().sum::<f64>();
        return (
            k,
            format!(
                "the loaded plates' force points along {} ({:.0} % of it, {})",
                axis_name(k),
                100.0 * share,
                plural(n, "plate record")
            ),
        );
    }
    let mut spread = [0.0; 3];
    for t in trials {
        let s = median_spread(&t.markers);
        for k in 0..3 {
            spread[k] += s[k];
        }
    }
    let k = argmax(spread);
    let t = trials.len().max(1) as f64;
    (
        k,
        format!(
            "no plate data: the markers spread most along {} in each frame (median {:.2} / {:.2} / {:.2} m along x / y / z)",
            axis_name(k),
            spread[0] / t,
            spread[1] / t,
            spread[2] / t
        ),
    )
}

/// Median over frames of the markers' extent along x, y, z.
fn median_spread(m: &MarkerData) -> [f64; 3] {
    let nm = m.labels.len();
    let mut per_axis: [Vec<f64>; 3] = [Vec::new(), Vec::new(), Vec::new()];
    for f in 0..m.n_frames {
        let pts: Vec<[f64; 3]> = (0..nm)
            .map(|i| m.get(f, i))
            .filter(|p| p.iter().all(|x| x.is_finite()))
            .collect();
        if pts.len() < 3 {
            continue;
        }
        for (k, v) in per_axis.iter_mut().enumerate() {
            let lo = pts.iter().map(|p| p[k]).fold(f64::INFINITY, f64::min);
            let hi = pts.iter().map(|p| p[k]).fold(f64::NEG_INFINITY, f64::max);
            v.push(hi - lo);
        }
    }
    per_axis.map(|mut v| {
        v.sort_by(f64::total_cmp);
        v.get(v.len() / 2).copied().unwrap_or(0.0)
    })
}

/// Extent (m) of a horizontal path: the diagonal of its 2nd–98th percentile box.
fn extent(path: &[[f64; 2]]) -> Option<f64> {
    if path.len() < 2 {
        return None;
    }
    let mut d2 = 0.0;
    for k in 0..2 {
        let mut v: Vec<f64> = path.iter().map(|p| p[k]).collect();
        v.sort_by(f64::total_cmp);
        let lo = v[(v.len() as f64 * 0.02) as usize];
        let hi = v[((v.len() as f64 * 0.98) as usize).min(v.len() - 1)];
        d2 += (hi - lo) * (hi - lo);
    }
    Some(d2.sqrt())
}

/// How far the pelvis (or, without pelvis markers, the marker centroid) travels horizontally,
/// and how far the heels move about it; plus what the travel was measured on.
fn motion(t: &TrialScan, vertical: usize) -> (Option<f64>, Option<f64>, &'static str) {
    let m = &t.markers;
    let map = &t.recognition.mapping;
    let idx = |lms: &[&str]| -> Vec<usize> {
        lms.iter()
            .filter_map(|lm| map.label(lm))
            .filter_map(|l| m.index_of(l))
            .collect()
    };
    let pelvis = idx(&["asis_l", "asis_r", "psis_l", "psis_r", "sacrum"]);
    let markers: Vec<usize> = m
        .labels
        .iter()
        .enumerate()
        .filter(|(_, l)| !map.non_markers.iter().any(|n| &n.label == *l))
        .map(|(i, _)| i)
        .collect();
    let (body, what) = if pelvis.len() >= 2 {
        (pelvis, "pelvis")
    } else {
        (markers, "marker centroid")
    };
    let h: Vec<usize> = (0..3).filter(|&k| k != vertical).collect();
    let centroid = |f: usize| -> Option<[f64; 2]> {
        let pts: Vec<[f64; 3]> = body
            .iter()
            .map(|&i| m.get(f, i))
            .filter(|p| p.iter().all(|x| x.is_finite()))
            .collect();
        (pts.len() >= 2.min(body.len()) && !pts.is_empty()).then(|| {
            let n = pts.len() as f64;
            [
                pts.iter().map(|p| p[h[0]]).sum::<f64>() / n,
                pts.iter().map(|p| p[h[1]]).sum::<f64>() / n,
            ]
        })
    };
    let path: Vec<[f64; 2]> = (0..m.n_frames).filter_map(centroid).collect();
    let travel = extent(&path);
    let swing = idx(&["heel_l", "heel_r"])
        .into_iter()
        .filter_map(|i| {
            let rel: Vec<[f64; 2]> = (0..m.n_frames)
                .filter_map(|f| {
                    let p = m.get(f, i);
                    let c = centroid(f)?;
                    p.iter()
                        .all(|x| x.is_finite())
                        .then(|| [p[h[0]] - c[0], p[h[1]] - c[1]])
                })
                .collect();
            extent(&rel)
        })
        .reduce(f64::max);
    (travel, swing, what)
}

fn kind_of(t: &TrialScan, vertical: usize) -> KindGuess {
    let (travel, swing, what) = motion(t, vertical);
    let map = &t.recognition.mapping;
    let has_body = ["asis_l", "asis_r", "heel_l", "heel_r"]
        .iter()
        .any(|l| map.label(l).is_some());
    let lower = stem(&t.file).to_ascii_lowercase();
    let mut why = match travel {
        Some(d) => format!("the {what} travels {d:.2} m"),
        None => format!("the {what} is never seen"),
    };
    if let Some(s) = swing {
        let _ = write!(why, ", the heels move {s:.2} m about it");
    }
    let walking = travel.is_some_and(|d| d >= WALK_TRAVEL_M) || swing.is_some_and(|s| s >= WALK_SWING_M);
    let still = travel.is_none_or(|d| d < STATIC_TRAVEL_M) && swing.is_none_or(|s| s < STATIC_SWING_M);
    if t.loadcell.is_some() && (!has_body || (still && !walking)) {
        let body = if has_body { "" } else { " and no body markers" };
        return KindGuess {
            kind: "crutch_calibration",
            why: format!("a load-cell log{body}; {why}"),
        };
    }
    if walking {
        let treadmill = if travel.is_some_and(|d| d < STATIC_TRAVEL_M) {
            " (walking in place: a treadmill?)"
        } else {
            ""
        };
        return KindGuess {
            kind: "walk",
            why: format!("{why}{treadmill}"),
        };
    }
    if still {
        return KindGuess { kind: "static", why };
    }
    // in between: the file's own word, then its name
    let (kind, hint) = match t.is_static {
        Some(true) => ("static", "C3D SUBJECTS:IS_STATIC is 1"),
        Some(false) => ("walk", "C3D SUBJECTS:IS_STATIC is 0"),
        None if lower.contains("static") || lower.contains("stand") => ("static", "the file name says so"),
        None => ("walk", "the default"),
    };
    KindGuess {
        kind,
        why: format!("CHECK: {why}, neither clearly still nor walking; {kind} because {hint}"),
    }
}

fn session_text(dir: &Path, out_dir: &Path) -> Result<String, String> {
    let (trials, notes) = scan_dir(dir)?;
    let (vertical, vertical_why) = vertical_axis(&trials);
    let kinds: Vec<KindGuess> = trials
        .iter()
        .map(|t| {
            let (own, _) = vertical_axis(std::slice::from_ref(t));
            let mut k = kind_of(t, own);
            if own != vertical {
                k.why = format!(
                    "CHECK: this file's vertical is {}, not the session's {}; {}",
                    ["x", "y", "z"][own],
                    ["x", "y", "z"][vertical],
                    k.why
                );
            }
            k
        })
        .collect();
    let mut s = String::new();
    let _ = writeln!(
        s,
        "# gaitlab session written by `gaitlab init {}` from {}.\n\
         # Every value is a guess from the files, explained next to it: check the lines marked CHECK and\n\
         # set the PLACEHOLDER subject values before `gaitlab run`. Paths are relative to this file; unknown\n\
         # keys are refused. Every setting: configs/example_session.toml.",
        dir.display(),
        plural(trials.len(), "capture file")
    );
    for n in &notes {
        let _ = writeln!(s, "# note: {n}");
    }
    write_subject(&mut s, dir, &trials);
    write_model_and_markers(&mut s, dir, &trials, &kinds);
    for (t, k) in trials.iter().zip(&kinds) {
        write_trial(&mut s, t, k, out_dir);
    }
    write_events(&mut s, &trials, &kinds, vertical, &vertical_why);
    Ok(s)
}

/// A TOML string (JSON escaping is valid TOML basic-string escaping).
fn q(s: &str) -> String {
    serde_json::to_string(s).expect("string")
}

/// `key = value` with its comment aligned.
fn kv(s: &mut String, key: &str, value: &str, comment: &str) {
    let line = format!("{key} = {value}");
    if comment.is_empty() {
        let _ = writeln!(s, "{line}");
    } else {
        let _ = writeln!(s, "{line:<33} # {comment}");
    }
}

fn write_subject(s: &mut String, dir: &Path, trials: &[TrialScan]) {
    let folder = std::fs::canonicalize(dir)
        .ok()
        .and_then(|d| d.file_name().map(|n| n.to_string_lossy().to_string()))
        .unwrap_or_else(|| "session".into());
    let from = |f: fn(&SubjectHints) -> bool| trials.iter().find(|t| f(&t.subject));
    let _ = writeln!(s, "\n[session]");
    kv(s, "name", &q(&folder), "the folder's name");
    let _ = writeln!(s, "\n[subject]");
    match from(|h| h.id.is_some()) {
        Some(t) => kv(
            s,
            "id",
            &q(t.subject.id.as_deref().unwrap_or_default()),
            &format!("CHECK: C3D SUBJECTS:NAMES of {}", file_name(&t.file)),
        ),
        None => kv(s, "id", &q(&folder), "CHECK: the folder's name"),
    }
    type Get = fn(&SubjectHints) -> Option<f64>;
    let numbers: [(&str, Get, &str, &str, &str); 2] = [
        ("mass_kg", |h| h.mass_kg, "PROCESSING:Bodymass", "70.0", "mass (kg)"),
        ("height_m", |h| h.height_m, "PROCESSING:Height", "1.7", "height (m)"),
    ];
    for (key, get, param, placeholder, what) in numbers {
        match trials.iter().find_map(|t| get(&t.subject).map(|v| (v, t))) {
            Some((v, t)) => kv(
                s,
                key,
                &format!("{v:?}"),
                &format!("C3D {param} of {}", file_name(&t.file)),
            ),
            None => kv(
                s,
                key,
                placeholder,
                &format!("PLACEHOLDER: set the subject's measured {what}"),
            ),
        }
    }
    kv(s, "sex", "\"unspecified\"", "CHECK: female | male | unspecified");
    kv(s, "condition", "\"\"", "free text, e.g. \"healthy\", \"SCI T10 AIS B\"");
}

/// The profile most trials were recognised with (trials without a fitting profile abstain).
fn session_profile(trials: &[TrialScan]) -> (Option<String>, usize) {
    let mut count: BTreeMap<String, usize> = BTreeMap::new();
    for t in trials {
        if let Some(p) = &t.recognition.mapping.profile {
            *count.entry(p.clone()).or_default() += 1;
        }
    }
    let n_fit: usize = count.values().sum();
    match count.len() {
        1 => (count.into_keys().next(), n_fit),
        _ => (None, n_fit),
    }
}

/// `landmark = LABEL` pairs as comment lines of at most ~100 characters.
fn wrapped(s: &mut String, prefix: &str, items: &[String]) {
    let mut line = String::from(prefix);
    for it in items {
        if line.len() + it.len() > 100 && line.len() > prefix.len() {
            let _ = writeln!(s, "{}", line.trim_end_matches([',', ' ']));
            line = String::from(prefix);
        }
        line.push_str(it);
        line.push_str(", ");
    }
    if line.len() > prefix.len() {
        let _ = writeln!(s, "{}", line.trim_end_matches([',', ' ']));
    }
}

/// `text` as comment lines of at most ~100 characters (words kept whole).
fn comment(s: &mut String, text: &str) {
    let mut line = String::from("#");
    for w in text.split_whitespace() {
        if line.len() + w.len() > 100 && line.len() > 1 {
            let _ = writeln!(s, "{line}");
            line = String::from("#  ");
        }
        line.push(' ');
        line.push_str(w);
    }
    let _ = writeln!(s, "{line}");
}

fn plural(n: usize, one: &str) -> String {
    if n == 1 {
        format!("1 {one}")
    } else {
        format!("{n} {one}s")
    }
}

/// The mapping of `t` as comment lines; with `like`, a trial of the same profile whose mapping
/// was written in full, only the differences to it.
fn mapping_comment(s: &mut String, t: &TrialScan, like: Option<&TrialScan>) {
    let m: &Mapping = &t.recognition.mapping;
    match like.filter(|r| r.recognition.mapping.profile == m.profile && m.profile.is_some()) {
        Some(r) => {
            let base = &r.recognition.mapping.landmarks;
            let score = t.recognition.score();
            let _ = writeln!(
                s,
                "# {}: {}, {} landmarks, score {score:.1}; as {} except:",
                file_name(&t.file),
                m.profile.as_deref().unwrap_or_default(),
                m.landmarks.len(),
                file_name(&r.file)
            );
            let mut diff: Vec<String> = m
                .landmarks
                .iter()
                .filter(|(k, v)| base.get(*k) != Some(*v))
                .map(|(k, v)| format!("{k} = {v}"))
                .collect();
            diff.extend(
                base.keys()
                    .filter(|k| !m.landmarks.contains_key(*k))
                    .map(|k| format!("no {k}")),
            );
            if diff.is_empty() {
                diff.push("nothing".into());
            }
            wrapped(s, "#   ", &diff);
        }
        None => {
            comment(s, &format!("{}: {}", file_name(&t.file), m.summary));
            let pairs: Vec<String> = m.landmarks.iter().map(|(k, v)| format!("{k} = {v}")).collect();
            wrapped(s, "#   ", &pairs);
        }
    }
    if !m.unmapped.is_empty() {
        wrapped(s, "#   unmapped: ", &m.unmapped);
    }
    if !m.non_markers.is_empty() {
        let shown: Vec<String> = m.non_markers.iter().take(8).map(|n| n.label.clone()).collect();
        let more = m.non_markers.len().saturating_sub(shown.len());
        let _ = writeln!(
            s,
            "#   {} model outputs / virtual points, not markers: {}{}",
            m.non_markers.len(),
            shown.join(", "),
            if more > 0 {
                format!(" and {more} more")
            } else {
                String::new()
            }
        );
    }
    for n in &m.notes {
        let _ = writeln!(s, "#   note: {n}");
    }
    let essential = ["heel_l", "heel_r", "toe_l", "toe_r", "asis_l", "asis_r"];
    let lacking: Vec<&str> = essential
        .iter()
        .copied()
        .filter(|l| m.label(l).is_none() && (m.profile.is_none() || m.missing.iter().any(|x| x == l)))
        .collect();
    if !lacking.is_empty() {
        let _ = writeln!(
            s,
            "#   not found: {} (name them in [markers] as landmark = \"LABEL\" if the trial has them)",
            lacking.join(", ")
        );
    }
}

fn write_model_and_markers(s: &mut String, dir: &Path, trials: &[TrialScan], kinds: &[KindGuess]) {
    let _ = writeln!(s, "\n[model]");
    kv(
        s,
        "source",
        "\"builtin:fullbody\"",
        "or a path to an OpenSim .osim file",
    );
    kv(
        s,
        "variant",
        "\"full\"",
        "CHECK: full | hat | crutches:forearm | crutches:hand | orthoses",
    );
    if let Ok(files) = list_files(dir) {
        for o in files.get("osim").into_iter().flatten() {
            let _ = writeln!(
                s,
                "# this folder holds the model {} (source = \"...\" to use it)",
                file_name(o)
            );
        }
    }
    let (profile, n_fit) = session_profile(trials);
    let _ = writeln!(
        s,
        "\n# Marker set, recognised per trial (landmark = label as the file writes it):"
    );
    // the trial with the most landmarks in full, the others as differences to it
    let full = trials
        .iter()
        .enumerate()
        .max_by_key(|(i, t)| (t.recognition.mapping.landmarks.len(), std::cmp::Reverse(*i)))
        .map(|(i, _)| i);
    if let Some(f) = full {
        mapping_comment(s, &trials[f], None);
        for t in trials.iter().enumerate().filter(|(i, _)| *i != f).map(|(_, t)| t) {
            mapping_comment(s, t, Some(&trials[f]));
        }
    }
    let _ = writeln!(s, "[markers]");
    match &profile {
        Some(p) => kv(
            s,
            "profile",
            &q(p),
            &format!(
                "{n_fit} of {} trials fit it; \"auto\" recognises each trial",
                trials.len()
            ),
        ),
        None => kv(
            s,
            "profile",
            "\"auto\"",
            "the trials fit different profiles or none: recognised per trial",
        ),
    }
    let prefixed = trials.iter().any(|t| t.markers.labels.iter().any(|l| l.contains(':')));
    let why = if prefixed {
        "the labels carry subject prefixes (Name:LABEL)"
    } else {
        "no subject prefixes in these files"
    };
    kv(s, "strip_prefix", "true", why);
    let _ = writeln!(
        s,
        "# add landmark = \"LABEL\" lines to override the mapping, e.g. heel_l = \"LHEE\""
    );
    let builtin = profile.as_deref() == Some("builtin_fullbody");
    if builtin && kinds.iter().any(|k| k.kind == "static") {
        let _ = writeln!(
            s,
            "\n# the captures carry builtin:fullbody's markers: scale it from the static trial, fit it, torques\n\
             [scale]\nenabled = true\n\n[ik]\nenabled = true\n\n[id]\nenabled = true"
        );
    } else if kinds.iter().any(|k| k.kind == "static") && kinds.iter().any(|k| k.kind == "walk") {
        // the pelvis and foot landmarks weigh 10, as in OpenSim's gait IK setups
        let heavy: Vec<String> = full
            .map(|f| {
                let lm = &trials[f].recognition.mapping.landmarks;
                HEAVY_LANDMARKS
                    .iter()
                    .filter_map(|k| lm.get(*k))
                    .map(|l| format!("{} = 10.0", q(l)))
                    .collect()
            })
            .unwrap_or_default();
        let _ = writeln!(
            s,
            "\n# another marker set: scale builtin:fullbody from the static trial by the landmarks the\n\
             # mapping found, register every other marker on the body it moves with (static and walks;\n\
             # register/session registration.md lists them), fit the walks on the captures' own names\n\
             [scale]\nenabled = true\n\n[register]\nenabled = true\n\n[ik]\nenabled = true\n\
             # the pelvis and foot landmarks weigh 10 (OpenSim's gait setups); names: the captures' or the model's\n\
             weights = {{ {} }}\n\n\
             # [id] stays off: set the feet the plates load ([id] left_foot, right_foot) first",
            heavy.join(", ")
        );
    } else {
        let _ = writeln!(
            s,
            "\n# [scale], [register], [ik] and [id] stay off: they need a static trial and a walk"
        );
    }
    write_crutches(s, trials);
}

/// Landmarks the IK weighs 10 in a session `init` writes for another marker set.
const HEAVY_LANDMARKS: [&str; 13] = [
    "asis_l",
    "asis_r",
    "psis_l",
    "psis_r",
    "sacrum",
    "heel_l",
    "heel_r",
    "toe_l",
    "toe_r",
    "knee_lat_l",
    "knee_lat_r",
    "ankle_lat_l",
    "ankle_lat_r",
];

/// `[[crutches.crutch]]` tables when crutch markers and `<crutch>.ch<k>` load-cell channels
/// are there; otherwise nothing.
fn write_crutches(s: &mut String, trials: &[TrialScan]) {
    let Some(channels) = trials.iter().find_map(|t| t.loadcell.as_ref().map(|(_, c)| c.clone())) else {
        return;
    };
    for (side, lc, word) in [("r", 'r', "Right"), ("l", 'l', "Left")] {
        let Some(map) = trials
            .iter()
            .map(|t| &t.recognition.mapping)
            .find(|m| m.label(&format!("crutch_tip_{side}")).is_some())
        else {
            continue;
        };
        let markers: Vec<String> = (1..=3)
            .filter_map(|k| map.label(&format!("crutch{k}_{side}")).map(q))
            .collect();
        let mut groups: BTreeMap<&str, Vec<&String>> = BTreeMap::new();
        for c in &channels {
            if let Some((g, _)) = c.split_once('.') {
                groups.entry(g).or_default().push(c);
            }
        }
        let group = groups
            .iter()
            .find(|(g, ch)| g.to_ascii_lowercase().starts_with(lc) && ch.len() == 3);
        let (Some((name, ch)), 3) = (group, markers.len()) else {
            continue;
        };
        let ch: Vec<String> = ch.iter().map(|c| q(c)).collect();
        let _ = writeln!(
            s,
            "\n# instrumented crutch: markers from the mapping, channels from the load-cell log's columns\n\
             [[crutches.crutch]]\nname = {}\nside = \"{word}\"\nmarkers = [{}]\ntip = {{ Marker = {} }}\nchannels = [{}]",
            q(name),
            markers.join(", "),
            q(map.label(&format!("crutch_tip_{side}")).unwrap_or_default()),
            ch.join(", ")
        );
    }
}

/// A path as the session file writes it: relative to the session's folder when inside it.
fn rel(file: &Path, out_dir: &Path) -> String {
    let abs = |p: &Path| std::fs::canonicalize(p).unwrap_or_else(|_| p.to_path_buf());
    let (f, d) = (abs(file), abs(out_dir));
    let shown = match f.strip_prefix(&d) {
        Ok(r) => r.to_path_buf(),
        Err(_) => f,
    };
    shown.to_string_lossy().replace('\\', "/")
}

fn write_trial(s: &mut String, t: &TrialScan, k: &KindGuess, out_dir: &Path) {
    let m = &t.markers;
    let _ = writeln!(s, "\n[[trial]]");
    let plates = if t.plates.is_empty() {
        match &t.mot {
            Some(mot) => format!("ground forces from {}", file_name(&mot.file)),
            None => "no plate data".to_string(),
        }
    } else {
        let each: Vec<String> = t
            .plates
            .iter()
            .map(|p| {
                format!(
                    "type {} loaded {:.0} % of the time (peak {:.0} N)",
                    p.plate_type,
                    100.0 * p.loaded_fraction,
                    p.peak_n
                )
            })
            .collect();
        format!("{}: {}", plural(t.plates.len(), "force plate"), each.join(", "))
    };
    comment(
        s,
        &format!(
            "{}: {}, {} at {} Hz, {}; {plates}; {}",
            file_name(&t.file),
            plural(m.labels.len(), "point"),
            plural(m.n_frames, "frame"),
            m.rate_hz,
            t.units,
            plural(t.n_events, "event")
        ),
    );
    kv(s, "name", &q(&t.name), "");
    kv(s, "kind", &q(k.kind), &k.why);
    let mut files = vec![q(&rel(&t.file, out_dir))];
    if let Some(mot) = &t.mot {
        files.push(q(&rel(&mot.file, out_dir)));
    }
    kv(s, "files", &format!("[{}]", files.join(", ")), "");
    kv(s, "condition", "\"\"", "e.g. barefoot, PASS, ACT40");
    match &t.loadcell {
        Some((csv, labels)) => {
            kv(
                s,
                "device",
                "[\"crutches\"]",
                "CHECK: a load-cell log goes with it; add \"orthoses\" / \"walker\" if used",
            );
            kv(
                s,
                "loadcell",
                &format!("{{ file = {} }}", q(&rel(csv, out_dir))),
                &if k.kind == "crutch_calibration" {
                    format!(
                        "{} channels; clock_offset_s left out: this stage estimates it",
                        labels.len()
                    )
                } else {
                    format!(
                        "{} channels; CHECK: add clock_offset_s = logger-to-marker offset (s) if known (sync assumes 0)",
                        labels.len()
                    )
                },
            );
        }
        None => kv(
            s,
            "device",
            "\"none\"",
            "CHECK: crutches | walker | orthoses, or a list",
        ),
    }
    if let Some(x) = t.mot.as_ref().and_then(|m| m.external_loads.as_ref()) {
        kv(
            s,
            "external_loads",
            &q(&rel(x, out_dir)),
            "OpenSim ExternalLoads naming the .mot above",
        );
    }
}

fn write_events(s: &mut String, trials: &[TrialScan], kinds: &[KindGuess], vertical: usize, why: &str) {
    let _ = writeln!(s, "\n[events]");
    kv(s, "vertical_axis", &q(["x", "y", "z"][vertical]), why);
    // foot markers: from the static trial's mapping, else the first trial that has heels
    let reference = trials
        .iter()
        .zip(kinds)
        .filter(|(t, _)| t.recognition.mapping.label("heel_l").is_some())
        .min_by_key(|(_, k)| k.kind != "static")
        .map(|(t, _)| t);
    match reference {
        Some(t) => {
            let m = &t.recognition.mapping;
            let from = file_name(&t.file);
            let _ = writeln!(
                s,
                "# heel and toe markers come from each trial's [markers] mapping; uncomment to override"
            );
            let kv = |s: &mut String, key: &str, value: &str, comment: &str| {
                s.push_str("# ");
                kv(s, key, value, comment)
            };
            for (key, side, word) in [("left", "l", "left"), ("right", "r", "right")] {
                match m.label(&format!("heel_{side}")) {
                    Some(h) => kv(s, &format!("{key}_heel"), &q(h), &format!("heel_{side} of {from}")),
                    None => {
                        let _ = writeln!(s, "# {key}_heel: {from} has no {word} heel marker: name it here");
                    }
                }
                match m.event_toe(side) {
                    Some((lm, l)) => kv(s, &format!("{key}_toe"), &q(l), &format!("{lm} of {from}")),
                    None => {
                        let _ = writeln!(s, "# {key}_toe: {from} has no {word} forefoot marker: name it here");
                    }
                }
            }
        }
        None => {
            let _ = writeln!(
                s,
                "# no trial has heel markers the profiles know: events come from the plates and the C3D files only.\n\
                 # Name the foot markers: left_heel = \"...\", left_toe, right_heel, right_toe"
            );
        }
    }
    let with_events: Vec<String> = trials
        .iter()
        .filter(|t| t.n_events > 0)
        .map(|t| format!("{} ({})", file_name(&t.file), t.n_events))
        .collect();
    let comment = if with_events.is_empty() {
        "no file carries events: they are detected".to_string()
    } else {
        format!("events in {}", with_events.join(", "))
    };
    kv(s, "use_c3d_events", "true", &comment);
}

#[cfg(test)]
mod tests {
    use super::*;

    fn shared() -> Option<PathBuf> {
        let d = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../shared/data");
        if d.is_dir() {
            return Some(d);
        }
        eprintln!("NOTICE: {} is absent; skipping init on real files", d.display());
        None
    }

    /// Init `dir`, load what it wrote with the session loader, and return the session with
    /// the file's text (with its live `[markers]` table).
    fn init_and_load(dir: &Path) -> (Session, String) {
        let out = dir.join("session.toml");
        run(dir, None).unwrap();
        let text = std::fs::read_to_string(&out).unwrap();
        let s = Session::load(&out).unwrap_or_else(|e| panic!("{e}\n{text}"));
        assert!(text.lines().any(|l| l.trim() == "[markers]"), "{text}");
        (s, text)
    }

    fn kinds(s: &Session) -> Vec<(String, String)> {
        s.file
            .trials
            .iter()
            .map(|t| {
                (
                    t.name.clone(),
                    serde_json::to_value(t.kind).unwrap().as_str().unwrap().to_string(),
                )
            })
            .collect()
    }

    #[test]
    fn init_on_a_demo_folder_finds_its_trials_kinds_and_crutches() {
        let tmp = tempfile::tempdir().unwrap();
        let dir = tmp.path();
        crate::adapters::demo::write(dir, 3, crate::adapters::demo::Generator::Model).unwrap();
        std::fs::rename(dir.join("session.toml"), dir.join("demo_session.toml.orig")).unwrap();
        let (s, text) = init_and_load(dir);
        let mut k = kinds(&s);
        k.sort();
        let want: Vec<(String, String)> = [
            ("crutch_cal", "crutch_calibration"),
            ("static", "static"),
            ("walk_act40", "walk"),
            ("walk_act60", "walk"),
            ("walk_normal", "walk"),
            ("walk_pass", "walk"),
        ]
        .iter()
        .map(|(a, b)| (a.to_string(), b.to_string()))
        .collect();
        assert_eq!(k, want, "{text}");
        assert_eq!(s.file.events.vertical_axis, crate::session::Axis::Z);
        // foot markers are the mapping's: [events] names them only as commented overrides
        assert_eq!(
            (s.file.events.left_heel.as_str(), s.file.events.right_toe.as_str()),
            ("", "")
        );
        assert!(text.contains("# left_heel = \"LHEE\""), "{text}");
        assert_eq!(s.file.crutches.crutch.len(), 2, "{text}");
        assert!(s.file.scale.enabled && s.file.ik.enabled);
        let pass = s.trial("walk_pass").unwrap();
        assert!(pass.loadcell.as_ref().is_some_and(|l| l.clock_offset_s.is_none()));
        assert!(text.contains("profile = \"builtin_fullbody\""), "{text}");
        // never overwrites
        let e = run(dir, None).unwrap_err();
        assert!(e.contains("session.toml: already exists"), "{e}");
    }

    #[test]
    fn init_on_real_captures_of_other_labs() {
        let Some(data) = shared() else { return };
        let cases = [
            (
                "c3d/c3d.org_via_c3dio/sample_00/Vicon Motion Systems/pyCGM2 lower limb CGM24 Walking01.c3d",
                "walk",
                "plugin_gait_lower",
            ),
            ("c3d/opensim-core/walking2.c3d", "walk", "opensim_c3d_walking"),
        ];
        for (rel_path, kind, profile) in cases {
            let src = data.join(rel_path);
            if !src.is_file() {
                eprintln!("NOTICE: {} is absent; skipped", src.display());
                continue;
            }
            let tmp = tempfile::tempdir().unwrap();
            std::fs::copy(&src, tmp.path().join(src.file_name().unwrap())).unwrap();
            let (s, text) = init_and_load(tmp.path());
            eprintln!("{text}");
            assert_eq!(kinds(&s)[0].1, kind, "{text}");
            assert!(text.contains(&format!("profile = \"{profile}\"")), "{text}");
            assert_eq!(s.file.events.vertical_axis, crate::session::Axis::Z, "{text}");
        }
    }

    #[test]
    fn init_pairs_opensim_trcs_with_their_grf_and_external_loads() {
        let Some(data) = shared() else { return };
        let src = data.join("opensim-models/Pipelines/Gait2354_Simbody");
        if !src.is_dir() {
            return;
        }
        let tmp = tempfile::tempdir().unwrap();
        for f in [
            "subject01_static.trc",
            "subject01_walk1.trc",
            "subject01_walk1_grf.mot",
            "subject01_walk1_grf.xml",
            "subject01_walk1_ik.mot",
        ] {
            std::fs::copy(src.join(f), tmp.path().join(f)).unwrap();
        }
        let (s, text) = init_and_load(tmp.path());
        let mut k = kinds(&s);
        k.sort();
        assert_eq!(
            k,
            [
                ("subject01_static".to_string(), "static".to_string()),
                ("subject01_walk1".to_string(), "walk".to_string())
            ],
            "{text}"
        );
        let walk = s.trial("subject01_walk1").unwrap();
        assert_eq!(walk.files.len(), 2, "{text}");
        assert!(walk.external_loads.is_some(), "{text}");
        assert_eq!(s.file.events.vertical_axis, crate::session::Axis::Y, "{text}");
        assert!(text.contains("# left_toe = \"L.Toe.Tip\""), "{text}");
        assert!(
            text.contains("subject01_walk1_ik.mot: no ground-force columns"),
            "{text}"
        );
    }
}
