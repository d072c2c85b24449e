//! The artifact store: `<root>/objects/<stage>/<unit>/<key>/` holds a node's artifacts and its
//! `manifest.json`; `<root>/last/<stage>/<unit>.json` is the manifest of the latest good run of
//! that node (used to explain why a node is stale). A node's folder is written under a
//! `.tmp-*` name and renamed into place only when complete, so an interrupted run never leaves a
//! half-written artifact where the cache would find it.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::time::{SystemTime, UNIX_EPOCH};

use serde::{Deserialize, Serialize};

use super::hash;
use super::stage::{Artifact, NodeId, Outputs};

#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct FileInput {
    pub path: String,
    pub hash: String,
}

#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct DepInput {
    pub node: String,
    /// Hash of the upstream node's outputs (not its key), so an upstream rerun that produces
    /// identical artifacts does not invalidate this node.
    pub output_hash: String,
}

#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct OutputFile {
    pub name: String,
    pub file: String,
    pub hash: String,
    pub bytes: u64,
}

/// What a node's key is made of; compared field by field to explain staleness.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct KeyParts {
    pub stage: String,
    pub unit: String,
    pub stage_version: u32,
    /// The stage's code fingerprint: component -> hash.
    #[serde(default)]
    pub code: std::collections::BTreeMap<String, String>,
    pub config_hash: String,
    pub config: serde_json::Value,
    pub files: Vec<FileInput>,
    pub deps: Vec<DepInput>,
}

impl KeyParts {
    pub fn key(&self) -> String {
        let files: Vec<String> = self.files.iter().map(|f| format!("{}={}", f.path, f.hash)).collect();
        let deps: Vec<String> = self
            .deps
            .iter()
            .map(|d| format!("{}={}", d.node, d.output_hash))
            .collect();
        let v = self.stage_version.to_string();
        let code: Vec<String> = self.code.iter().map(|(k, h)| format!("{k}={h}")).collect();
        let (f, d, c) = (files.join("\n"), deps.join("\n"), code.join("\n"));
        hash::parts([
            ("stage", self.stage.as_str()),
            ("unit", self.unit.as_str()),
            ("version", v.as_str()),
            ("code", c.as_str()),
            ("config", self.config_hash.as_str()),
            ("files", f.as_str()),
            ("deps", d.as_str()),
        ])
    }

    /// Human reasons why `self` (now) differs from `old` (last good run).
    pub fn diff(&self, old: &KeyParts) -> Vec<String> {
        let mut why = Vec::new();
        if self.stage_version != old.stage_version {
            why.push(format!("stage version {} -> {}", old.stage_version, self.stage_version));
        }
        if self.code != old.code {
            let mut changed: Vec<&str> = self
                .code
                .iter()
                .filter(|(k, h)| old.code.get(*k) != Some(*h))
                .map(|(k, _)| k.as_str())
                .collect();
            changed.extend(
                old.code
                    .keys()
                    .filter(|k| !self.code.contains_key(*k))
                    .map(|k| k.as_str()),
            );
            why.push(format!("code changed: {}", changed.join(", ")));
        }
        if self.config_hash != old.config_hash {
            let mut keys = Vec::new();
            diff_json("", &old.config, &self.config, &mut keys);
            if keys.is_empty() {
                why.push("config changed".into());
            } else {
                why.push(format!("config changed: {}", keys.join(", ")));
            }
        }
        for f in &self.files {
            match old.files.iter().find(|o| o.path == f.path) {
                None => why.push(format!("new input file {}", f.path)),
                Some(o) if o.hash != f.hash => why.push(format!("input file changed: {}", f.path)),
                _ => {}
            }
        }
        for o in &old.files {
            if !self.files.iter().any(|f| f.path == o.path) {
                why.push(format!("input file dropped: {}", o.path));
            }
        }
        for d in &self.deps {
            match old.deps.iter().find(|o| o.node == d.node) {
                None => why.push(format!("new upstream {}", d.node)),
                Some(o) if o.output_hash != d.output_hash => why.push(format!("upstream {} changed", d.node)),
                _ => {}
            }
        }
        if why.is_empty() {
            why.push("inputs differ from the last run".into());
        }
        why
    }
}

fn diff_json(prefix: &str, a: &serde_json::Value, b: &serde_json::Value, out: &mut Vec<String>) {
    use serde_json::Value::Object;
    match (a, b) {
        (Object(ma), Object(mb)) => {
            for (k, va) in ma {
                let p = if prefix.is_empty() {
                    k.clone()
                } else {
                    format!("{prefix}.{k}")
                };
                match mb.get(k) {
                    Some(vb) => diff_json(&p, va, vb, out),
                    None => out.push(format!("{p} removed")),
                }
            }
            for (k, vb) in mb {
                if !ma.contains_key(k) {
                    let p = if prefix.is_empty() {
                        k.clone()
                    } else {
                        format!("{prefix}.{k}")
                    };
                    out.push(format!("{p} = {vb}"));
                }
            }
        }
        _ if a != b => out.push(format!(
            "{} {} -> {}",
            if prefix.is_empty() { "value" } else { prefix },
            a,
            b
        )),
        _ => {}
    }
}

#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct Manifest {
    pub key: String,
    pub inputs: KeyParts,
    pub outputs: Vec<OutputFile>,
    pub output_hash: String,
    pub notes: Vec<String>,
    pub tool: String,
    pub tool_version: String,
    /// Seconds since the Unix epoch when the node finished.
    pub created_unix_s: u64,
    pub wall_s: f64,
}

pub struct Store {
    pub root: PathBuf,
}

fn io_err(p: &Path, e: std::io::Error) -> String {
    format!("{}: {e}", p.display())
}

/// Write bytes to `path` atomically (temp file in the same folder, fsync, rename).
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), String> {
    let dir = path.parent().unwrap_or(Path::new("."));
    std::fs::create_dir_all(dir).map_err(|e| io_err(dir, e))?;
    let tmp = dir.join(format!(
        ".tmp-{}-{}-{}",
        path.file_name().and_then(|s| s.to_str()).unwrap_or("f"),
        std::process::id(),
        unique()
    ));
    let mut f = std::fs::File::create(&tmp).map_err(|e| io_err(&tmp, e))?;
    f.write_all(bytes).map_err(|e| io_err(&tmp, e))?;
    f.sync_all().map_err(|e| io_err(&tmp, e))?;
    drop(f);
    std::fs::rename(&tmp, path).map_err(|e| io_err(path, e))
}

fn dir_size(p: &Path) -> u64 {
    std::fs::read_dir(p)
        .into_iter()
        .flatten()
        .flatten()
        .map(|e| match e.metadata() {
            Ok(m) if m.is_dir() => dir_size(&e.path()),
            Ok(m) => m.len(),
            Err(_) => 0,
        })
        .sum()
}

fn unique() -> u64 {
    use std::sync::atomic::{AtomicU64, Ordering};
    static N: AtomicU64 = AtomicU64::new(0);
    let t = SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map(|d| d.subsec_nanos() as u64)
        .unwrap_or(0);
    (N.fetch_add(1, Ordering::Relaxed) << 32) ^ t
}

impl Store {
    pub fn new(root: impl Into<PathBuf>) -> Self {
        Store { root: root.into() }
    }

    pub fn node_dir(&self, node: &NodeId, key: &str) -> PathBuf {
        self.root.join("objects").join(&node.stage).join(&node.unit).join(key)
    }

    fn last_path(&self, node: &NodeId) -> PathBuf {
        self.root
            .join("last")
            .join(&node.stage)
            .join(format!("{}.json", node.unit))
    }

    /// The manifest of a complete node folder for `key`, if present.
    pub fn lookup(&self, node: &NodeId, key: &str) -> Option<Manifest> {
        let p = self.node_dir(node, key).join("manifest.json");
        let s = std::fs::read_to_string(p).ok()?;
        serde_json::from_str(&s).ok()
    }

    /// Manifest of the last good run of `node` (whatever its key).
    pub fn last(&self, node: &NodeId) -> Option<Manifest> {
        let s = std::fs::read_to_string(self.last_path(node)).ok()?;
        serde_json::from_str(&s).ok()
    }

    /// Write a node's outputs: into a temp folder, then renamed to its key folder.
    pub fn commit(&self, node: &NodeId, inputs: KeyParts, outputs: &Outputs, wall_s: f64) -> Result<Manifest, String> {
        let key = inputs.key();
        let final_dir = self.node_dir(node, &key);
        let parent = final_dir.parent().expect("node dir has a parent").to_path_buf();
        std::fs::create_dir_all(&parent).map_err(|e| io_err(&parent, e))?;
        let tmp = parent.join(format!(".tmp-{key}-{}-{}", std::process::id(), unique()));
        std::fs::create_dir_all(&tmp).map_err(|e| io_err(&tmp, e))?;
        let result = self.write_items(&tmp, node, &key, inputs, outputs, wall_s);
        let manifest = match result {
            Ok(m) => m,
            Err(e) => {
                let _ = std::fs::remove_dir_all(&tmp);
                return Err(e);
            }
        };
        if final_dir.exists() {
            // Another run produced the same key meanwhile (or a forced rerun): replace it.
            let old = parent.join(format!(".old-{key}-{}-{}", std::process::id(), unique()));
            std::fs::rename(&final_dir, &old).map_err(|e| io_err(&final_dir, e))?;
            let _ = std::fs::remove_dir_all(&old);
        }
        std::fs::rename(&tmp, &final_dir).map_err(|e| io_err(&final_dir, e))?;
        let json = serde_json::to_vec_pretty(&manifest).expect("manifest serialises");
        write_atomic(&self.last_path(node), &json)?;
        Ok(manifest)
    }

    fn write_items(
        &self,
        dir: &Path,
        _node: &NodeId,
        key: &str,
        inputs: KeyParts,
        outputs: &Outputs,
        wall_s: f64,
    ) -> Result<Manifest, String> {
        let mut files = Vec::new();
        for (name, item) in &outputs.items {
            let file = item.file_name(name);
            let p = dir.join(&file);
            match item {
                Artifact::Table(t, meta) => {
                    super::parquet_io::write(&p, t, meta).map_err(|e| e.to_string())?;
                }
                Artifact::Json(v) => {
                    let b = serde_json::to_vec_pretty(v).expect("json serialises");
                    std::fs::write(&p, b).map_err(|e| io_err(&p, e))?;
                }
                Artifact::File(b) => std::fs::write(&p, b).map_err(|e| io_err(&p, e))?,
            }
            let h = hash::file(&p).map_err(|e| io_err(&p, e))?;
            let bytes = std::fs::metadata(&p).map(|m| m.len()).unwrap_or(0);
            files.push(OutputFile {
                name: name.clone(),
                file,
                hash: h,
                bytes,
            });
        }
        let output_hash = hash::parts(files.iter().map(|f| (f.file.as_str(), f.hash.as_str())));
        let manifest = Manifest {
            key: key.to_string(),
            inputs,
            outputs: files,
            output_hash,
            notes: outputs.notes.clone(),
            tool: "gaitlab".into(),
            tool_version: env!("CARGO_PKG_VERSION").into(),
            created_unix_s: SystemTime::now()
                .duration_since(UNIX_EPOCH)
                .map(|d| d.as_secs())
                .unwrap_or(0),
            wall_s,
        };
        let p = dir.join("manifest.json");
        let b = serde_json::to_vec_pretty(&manifest).expect("manifest serialises");
        let mut f = std::fs::File::create(&p).map_err(|e| io_err(&p, e))?;
        f.write_all(&b).map_err(|e| io_err(&p, e))?;
        f.sync_all().map_err(|e| io_err(&p, e))?;
        Ok(manifest)
    }

    /// Every entry under `objects/<stage>/<unit>/`: (node, entry name, path), complete object
    /// folders and the `.tmp-*` / `.old-*` folders of interrupted writes alike.
    fn entries(&self) -> Vec<(NodeId, String, PathBuf)> {
        let mut out = vec![];
        let Ok(stages) = std::fs::read_dir(self.root.join("objects")) else {
            return out;
        };
        for s in stages.flatten() {
            let stage = s.file_name().to_string_lossy().to_string();
            for u in std::fs::read_dir(s.path()).into_iter().flatten().flatten() {
                let unit = u.file_name().to_string_lossy().to_string();
                for k in std::fs::read_dir(u.path()).into_iter().flatten().flatten() {
                    let name = k.file_name().to_string_lossy().to_string();
                    out.push((NodeId::new(stage.clone(), unit.clone()), name, k.path()));
                }
            }
        }
        out
    }

    /// Every complete object folder in the store: (node, key, folder).
    pub fn objects(&self) -> Vec<(NodeId, String, PathBuf)> {
        let mut out: Vec<_> = self
            .entries()
            .into_iter()
            .filter(|(_, key, _)| !key.starts_with('.'))
            .collect();
        out.sort();
        out
    }

    /// Remove every object folder not in `keep` (node -> key), and the `last` records of nodes
    /// not `planned`. Returns the removed folders and their size in bytes. Call under the lock.
    pub fn gc(
        &self,
        keep: &std::collections::BTreeMap<NodeId, String>,
        planned: &std::collections::BTreeSet<NodeId>,
        dry_run: bool,
    ) -> Result<(Vec<PathBuf>, u64), String> {
        let mut removed = vec![];
        let mut bytes = 0;
        for (node, key, dir) in self.objects() {
            if keep.get(&node) == Some(&key) {
                continue;
            }
            bytes += dir_size(&dir);
            if !dry_run {
                std::fs::remove_dir_all(&dir).map_err(|e| io_err(&dir, e))?;
                // empty unit / stage folders go too
                for up in [dir.parent(), dir.parent().and_then(|p| p.parent())]
                    .into_iter()
                    .flatten()
                {
                    let _ = std::fs::remove_dir(up);
                }
                let last = self.last_path(&node);
                if !planned.contains(&node) && last.exists() {
                    std::fs::remove_file(&last).map_err(|e| io_err(&last, e))?;
                }
            }
            removed.push(dir);
        }
        Ok((removed, bytes))
    }

    /// Remove temp folders left by interrupted runs (call under the lock).
    pub fn clean_temps(&self) {
        for (_, name, path) in self.entries() {
            if name.starts_with(".tmp-") || name.starts_with(".old-") {
                let _ = std::fs::remove_dir_all(path);
            }
        }
    }
}
