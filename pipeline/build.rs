//! Code fingerprints of the stages, captured at build time (see `src/fingerprint.rs`).
//!
//! For every adapter module `pipeline/src/adapters/<m>.rs` or folder `adapters/<m>/`: the content hashes of the module,
//! of the adapter modules it uses (`super::x`, transitively) and of `adapters/mod.rs`, of every
//! workspace crate it reaches (the `gaitlab_*` crates it names, and their dependencies through
//! `Cargo.lock`; gaitlab-mocap with the marker-set profiles it compiles in,
//! `data/markersets/`), of the artifact writer, and one hash of the versions of the external crates
//! in that dependency closure. A stage's key includes its module's fingerprint, so a rebuilt
//! gaitlab reruns a stage exactly when code that can change its results changed.

use std::collections::{BTreeMap, BTreeSet, VecDeque};
use std::path::{Path, PathBuf};

fn read(p: &Path) -> String {
    std::fs::read_to_string(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

/// Hash of a folder's files (relative path + contents, in path order).
fn hash_tree(dir: &Path, h: &mut blake3::Hasher) {
    let mut files = vec![];
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d)
            .unwrap_or_else(|e| panic!("{}: {e}", d.display()))
            .flatten()
        {
            let p = e.path();
            if p.is_dir() {
                stack.push(p);
            } else {
                files.push(p);
            }
        }
    }
    files.sort();
    for f in files {
        let rel = f.strip_prefix(dir).unwrap().to_string_lossy().replace('\\', "/");
        let bytes = std::fs::read(&f).unwrap();
        h.update(&(rel.len() as u64).to_le_bytes());
        h.update(rel.as_bytes());
        h.update(&(bytes.len() as u64).to_le_bytes());
        h.update(&bytes);
    }
}

fn short(h: blake3::Hasher) -> String {
    h.finalize().to_hex()[..16].to_string()
}

/// Identifiers `gaitlab_xxx` named in a source text, as package names `gaitlab-xxx`.
fn crates_named(text: &str) -> BTreeSet<String> {
    let mut out = BTreeSet::new();
    let b = text.as_bytes();
    let mut i = 0;
    while let Some(k) = text[i..].find("gaitlab_") {
        let start = i + k;
        let before_ok = start == 0 || !(b[start - 1].is_ascii_alphanumeric() || b[start - 1] == b'_');
        let mut end = start + "gaitlab_".len();
        while end < b.len() && (b[end].is_ascii_alphanumeric() || b[end] == b'_') {
            end += 1;
        }
        if before_ok && end > start + "gaitlab_".len() {
            out.insert(text[start..end].replace('_', "-"));
        }
        i = end;
    }
    out
}

/// Words that follow `super::` or `crate::adapters::` (including inside `{...}` groups).
fn modules_named(text: &str) -> BTreeSet<String> {
    let mut out = BTreeSet::new();
    for pat in ["super::", "crate::adapters::"] {
        let mut i = 0;
        while let Some(k) = text[i..].find(pat) {
            let mut j = i + k + pat.len();
            let rest = &text[j..];
            let group = if rest.starts_with('{') {
                let end = rest.find('}').unwrap_or(rest.len());
                j += end;
                rest[1..end].to_string()
            } else {
                let end = rest
                    .find(|c: char| !(c.is_ascii_alphanumeric() || c == '_'))
                    .unwrap_or(rest.len());
                j += end;
                rest[..end].to_string()
            };
            for w in group.split(|c: char| !(c.is_ascii_alphanumeric() || c == '_')) {
                if !w.is_empty() {
                    out.insert(w.to_string());
                }
            }
            i = j.max(i + k + pat.len());
        }
    }
    out
}

fn main() {
    let pipeline = PathBuf::from(std::env::var("CARGO_MANIFEST_DIR").unwrap());
    let root = pipeline.parent().unwrap().to_path_buf();
    let ws: toml::Table = toml::from_str(&read(&root.join("Cargo.toml"))).unwrap();
    // members, with `dir/*` globs expanded to the folders under dir that hold a crate
    let mut members: Vec<String> = vec![];
    for m in ws["workspace"]["members"].as_array().unwrap() {
        let m = m.as_str().unwrap();
        match m.strip_suffix("/*") {
            Some(dir) => {
                println!("cargo:rerun-if-changed={}", root.join(dir).display());
                let mut found: Vec<String> = std::fs::read_dir(root.join(dir))
                    .unwrap()
                    .flatten()
                    .filter(|e| e.path().join("Cargo.toml").is_file())
                    .map(|e| format!("{dir}/{}", e.file_name().to_string_lossy()))
                    .collect();
                found.sort();
                members.extend(found);
            }
            None => members.push(m.to_string()),
        }
    }
    // workspace crates: package name -> source hash
    let mut local: BTreeMap<String, String> = BTreeMap::new();
    for m in &members {
        let dir = root.join(m);
        let manifest = dir.join("Cargo.toml");
        let t: toml::Table = toml::from_str(&read(&manifest)).unwrap();
        let name = t["package"]["name"].as_str().unwrap().to_string();
        let mut h = blake3::Hasher::new();
        h.update(read(&manifest).as_bytes());
        hash_tree(&dir.join("src"), &mut h);
        // data a crate compiles in from outside its src/ (include_str!)
        for (krate, dir) in [("gaitlab-mocap", "data/markersets"), ("gaitlab-report", "reports")] {
            if name == krate {
                let data = root.join(dir);
                hash_tree(&data, &mut h);
                println!("cargo:rerun-if-changed={}", data.display());
            }
        }
        local.insert(name, short(h));
        println!("cargo:rerun-if-changed={}", manifest.display());
        println!("cargo:rerun-if-changed={}", dir.join("src").display());
    }
    // the dependency graph of Cargo.lock: "name version" -> dependencies
    let lock_path = root.join("Cargo.lock");
    println!("cargo:rerun-if-changed={}", lock_path.display());
    let lock: toml::Table = toml::from_str(&read(&lock_path)).unwrap();
    let mut versions: BTreeMap<String, Vec<String>> = BTreeMap::new();
    let mut deps: BTreeMap<String, Vec<String>> = BTreeMap::new();
    for p in lock["package"].as_array().unwrap() {
        let id = format!("{} {}", p["name"].as_str().unwrap(), p["version"].as_str().unwrap());
        versions
            .entry(p["name"].as_str().unwrap().to_string())
            .or_default()
            .push(id.clone());
        let d = p
            .get("dependencies")
            .and_then(|d| d.as_array())
            .map(|a| a.iter().map(|x| x.as_str().unwrap().to_string()).collect())
            .unwrap_or_default();
        deps.insert(id, d);
    }
    let resolve = |dep: &str| -> Option<String> {
        let mut parts = dep.split(' ');
        let name = parts.next()?;
        match parts.next() {
            Some(v) => Some(format!("{name} {v}")),
            None => versions.get(name).and_then(|v| v.first().cloned()),
        }
    };
    let adapters = pipeline.join("src/adapters");
    println!("cargo:rerun-if-changed={}", adapters.display());
    let artifact_io = pipeline.join("src/engine/parquet_io.rs");
    println!("cargo:rerun-if-changed={}", artifact_io.display());
    // adapter modules: `adapters/<m>.rs`, or a folder `adapters/<m>/` (its `mod.rs` and every
    // other file in it: a stage added as a folder is declared by the generated
    // `adapter_folders.rs`, so it needs no `pub mod` line)
    let mut modules: BTreeMap<String, String> = BTreeMap::new();
    let mut folders: BTreeMap<String, PathBuf> = BTreeMap::new();
    let mut entries: Vec<PathBuf> = std::fs::read_dir(&adapters)
        .unwrap()
        .flatten()
        .map(|e| e.path())
        .collect();
    entries.sort();
    for p in entries {
        let name = p.file_stem().unwrap().to_string_lossy().to_string();
        if p.extension().is_some_and(|x| x == "rs") {
            modules.insert(name, read(&p));
        } else if p.join("mod.rs").is_file() {
            println!("cargo:rerun-if-changed={}", p.display());
            let mut text = String::new();
            let mut h = blake3::Hasher::new();
            hash_tree(&p, &mut h);
            // the folder's content hash first, so that any file in it (data included) counts
            text.push_str(&format!("// folder {}\n", short(h)));
            let mut files: Vec<PathBuf> = std::fs::read_dir(&p).unwrap().flatten().map(|e| e.path()).collect();
            files.sort();
            for f in files.iter().filter(|f| f.extension().is_some_and(|x| x == "rs")) {
                text.push_str(&read(f));
            }
            modules.insert(name.clone(), text);
            folders.insert(name, p.join("mod.rs"));
        }
    }
    let mut decl =
        String::from("// Adapter folders (generated by build.rs): one module per `adapters/<name>/mod.rs`.\n");
    for (name, path) in &folders {
        decl.push_str(&format!(
            "#[path = {:?}]\npub mod {name};\n",
            path.display().to_string()
        ));
    }
    let out_dir = PathBuf::from(std::env::var("OUT_DIR").unwrap());
    std::fs::write(out_dir.join("adapter_folders.rs"), decl).unwrap();
    let mut out = String::from(
        "/// Adapter module -> (component, hash) of the code computing its stages (generated by build.rs).\npub static ADAPTERS: &[(&str, &[(&str, &str)])] = &[\n",
    );
    for name in modules.keys() {
        if name == "mod" {
            continue;
        }
        // adapter modules it reaches
        let mut seen = BTreeSet::from([name.clone(), "mod".to_string()]);
        let mut queue = VecDeque::from([name.clone()]);
        while let Some(m) = queue.pop_front() {
            for w in modules_named(&modules[&m]) {
                if modules.contains_key(&w) && seen.insert(w.clone()) {
                    queue.push_back(w);
                }
            }
        }
        let mut comps: BTreeMap<String, String> = BTreeMap::new();
        let mut crates = BTreeSet::new();
        for m in &seen {
            let mut h = blake3::Hasher::new();
            h.update(modules[m].as_bytes());
            let file = if folders.contains_key(m) {
                format!("adapters/{m}/")
            } else {
                format!("adapters/{m}.rs")
            };
            comps.insert(file, short(h));
            crates.extend(crates_named(&modules[m]).into_iter().filter(|c| local.contains_key(c)));
        }
        let mut h = blake3::Hasher::new();
        h.update(read(&artifact_io).as_bytes());
        comps.insert("engine/parquet_io.rs".into(), short(h));
        // crates reached through Cargo.lock
        let mut external = BTreeSet::new();
        let mut visited = BTreeSet::new();
        let mut queue: VecDeque<String> = crates.iter().filter_map(|c| resolve(c)).collect();
        while let Some(id) = queue.pop_front() {
            if !visited.insert(id.clone()) {
                continue;
            }
            let pkg = id.split(' ').next().unwrap().to_string();
            match local.get(&pkg) {
                Some(hash) => {
                    comps.insert(pkg, hash.clone());
                }
                None => {
                    external.insert(id.clone());
                }
            }
            for d in deps.get(&id).into_iter().flatten() {
                if let Some(r) = resolve(d) {
                    queue.push_back(r);
                }
            }
        }
        let mut h = blake3::Hasher::new();
        for x in &external {
            h.update(x.as_bytes());
            h.update(b"\n");
        }
        comps.insert("external crates".into(), short(h));
        out.push_str(&format!("    ({name:?}, &["));
        for (k, v) in &comps {
            out.push_str(&format!("({k:?}, {v:?}), "));
        }
        out.push_str("]),\n");
    }
    out.push_str("];\n");
    let dest = PathBuf::from(std::env::var("OUT_DIR").unwrap()).join("code_fingerprints.rs");
    std::fs::write(dest, out).unwrap();
}
