//! Planning, status and the scheduler.

use std::collections::{BTreeMap, HashMap};
use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::time::Instant;

use rayon::prelude::*;

use super::hash;
use super::lock::CacheLock;
use super::progress::Progress;
use super::stage::{Inputs, NodeId, NodePlan, StageDef, StageError};
use super::store::{DepInput, FileInput, KeyParts, Manifest, Store};

pub struct Engine<C> {
    stages: Vec<Box<dyn StageDef<C>>>,
    /// Extra code-fingerprint components per stage (see [`Engine::override_code`]).
    code_overrides: BTreeMap<String, String>,
}

#[derive(Clone, Debug, Default)]
pub struct RunOptions {
    /// Worker threads for independent nodes (0 = number of cores).
    pub jobs: usize,
    /// Stages to rerun even when fresh.
    pub force: Vec<String>,
    /// When non-empty, run only nodes of these stages (their upstream must be fresh).
    pub only: Vec<String>,
    /// Show progress bars (a terminal) rather than plain log lines.
    pub bars: bool,
    /// Print nothing but errors.
    pub quiet: bool,
}

#[derive(Clone, Debug, PartialEq)]
pub enum NodeState {
    Fresh,
    /// Has run before with other inputs: the reasons.
    Stale(Vec<String>),
    /// Never run.
    Missing,
    /// Cannot be judged yet: an upstream node is not fresh.
    Waiting(String),
}

#[derive(Clone, Debug)]
pub struct NodeStatus {
    pub node: NodeId,
    pub state: NodeState,
    /// Folder of the current artifacts when fresh.
    pub dir: Option<PathBuf>,
    pub manifest: Option<Manifest>,
}

#[derive(Clone, Debug, Default)]
pub struct RunSummary {
    pub ran: Vec<(NodeId, f64)>,
    pub fresh: Vec<NodeId>,
    pub failed: Vec<(NodeId, String)>,
    pub skipped: Vec<(NodeId, String)>,
}

impl RunSummary {
    pub fn ok(&self) -> bool {
        self.failed.is_empty() && self.skipped.is_empty()
    }
}

struct Planned {
    node: NodeId,
    stage: usize,
    plan: NodePlan,
}

/// File hashes computed once per engine call.
#[derive(Default)]
struct FileHashes(Mutex<HashMap<PathBuf, String>>);

impl FileHashes {
    fn get(&self, p: &Path) -> Result<String, String> {
        if let Some(h) = self.0.lock().unwrap().get(p) {
            return Ok(h.clone());
        }
        let h = hash::file(p).map_err(|e| format!("{}: {e}", p.display()))?;
        self.0.lock().unwrap().insert(p.to_path_buf(), h.clone());
        Ok(h)
    }
}

impl<C: Sync> Engine<C> {
    pub fn new() -> Self {
        Engine {
            stages: Vec::new(),
            code_overrides: BTreeMap::new(),
        }
    }

    /// Add `tag` to stage `stage`'s code fingerprint, as a build with changed code for that
    /// stage would (tests; `GAITLAB_CODE_OVERRIDE` on the CLI).
    pub fn override_code(&mut self, stage: &str, tag: &str) {
        self.code_overrides.insert(stage.to_string(), tag.to_string());
    }

    /// Register a stage. Stages must be registered after the stages they read from.
    pub fn register(&mut self, s: Box<dyn StageDef<C>>) {
        self.stages.push(s);
    }

    pub fn stages(&self) -> impl Iterator<Item = &dyn StageDef<C>> {
        self.stages.iter().map(|s| s.as_ref())
    }

    pub fn has_stage(&self, name: &str) -> bool {
        self.stages.iter().any(|s| s.name() == name)
    }

    fn plan_all(&self, ctx: &C) -> Result<Vec<Planned>, String> {
        let mut out: Vec<Planned> = Vec::new();
        for (i, s) in self.stages.iter().enumerate() {
            for plan in s.plan(ctx).map_err(|e| format!("planning stage {}: {e}", s.name()))? {
                let node = NodeId::new(s.name(), plan.unit.clone());
                for d in &plan.deps {
                    if !out.iter().any(|p| p.node == *d) {
                        return Err(format!("{node} depends on {d}, which is not planned earlier"));
                    }
                }
                out.push(Planned { node, stage: i, plan });
            }
        }
        Ok(out)
    }

    /// Every planned node with its plan, in dependency order (for inspection and tests).
    pub fn plans(&self, ctx: &C) -> Result<Vec<(NodeId, NodePlan)>, String> {
        Ok(self.plan_all(ctx)?.into_iter().map(|p| (p.node, p.plan)).collect())
    }

    fn key_parts(
        &self,
        p: &Planned,
        base: &Path,
        hashes: &FileHashes,
        dep_hash: &dyn Fn(&NodeId) -> Option<String>,
    ) -> Result<Result<KeyParts, String>, String> {
        let mut files = Vec::new();
        for f in &p.plan.files {
            let h = hashes.get(f)?;
            let shown = f.strip_prefix(base).unwrap_or(f).to_string_lossy().replace('\\', "/");
            files.push(FileInput { path: shown, hash: h });
        }
        let mut deps = Vec::new();
        for d in &p.plan.deps {
            match dep_hash(d) {
                Some(h) => deps.push(DepInput {
                    node: d.to_string(),
                    output_hash: h,
                }),
                None => return Ok(Err(format!("upstream {d} is not up to date"))),
            }
        }
        let mut code = self.stages[p.stage].code();
        if let Some(tag) = self.code_overrides.get(&p.node.stage) {
            code.insert("override".into(), tag.clone());
        }
        Ok(Ok(KeyParts {
            stage: p.node.stage.clone(),
            unit: p.node.unit.clone(),
            stage_version: self.stages[p.stage].version(),
            code,
            config_hash: hash::json(&p.plan.config),
            config: p.plan.config.clone(),
            files,
            deps,
        }))
    }

    /// Fresh / stale / missing for every node, without running anything.
    pub fn status(&self, ctx: &C, store: &Store, base: &Path) -> Result<Vec<NodeStatus>, String> {
        let planned = self.plan_all(ctx)?;
        let hashes = FileHashes::default();
        let mut fresh: HashMap<NodeId, String> = HashMap::new();
        let mut out = Vec::new();
        for p in &planned {
            let parts = self.key_parts(p, base, &hashes, &|d| fresh.get(d).cloned())?;
            let st = match parts {
                Err(why) => NodeStatus {
                    node: p.node.clone(),
                    state: NodeState::Waiting(why),
                    dir: None,
                    manifest: None,
                },
                Ok(parts) => {
                    let key = parts.key();
                    match store.lookup(&p.node, &key) {
                        Some(m) => {
                            fresh.insert(p.node.clone(), m.output_hash.clone());
                            NodeStatus {
                                node: p.node.clone(),
                                state: NodeState::Fresh,
                                dir: Some(store.node_dir(&p.node, &key)),
                                manifest: Some(m),
                            }
                        }
                        None => {
                            let state = match store.last(&p.node) {
                                Some(last) => NodeState::Stale(parts.diff(&last.inputs)),
                                None => NodeState::Missing,
                            };
                            NodeStatus {
                                node: p.node.clone(),
                                state,
                                dir: None,
                                manifest: None,
                            }
                        }
                    }
                }
            };
            out.push(st);
        }
        Ok(out)
    }

    /// Remove the stored objects that no node of the current plan references (the fresh
    /// nodes' objects are kept; a stale node's old objects are not referenced by the plan).
    /// Returns the removed folders and bytes.
    pub fn gc(&self, ctx: &C, store: &Store, base: &Path, dry_run: bool) -> Result<(Vec<PathBuf>, u64), String> {
        let _lock = lock(store)?;
        let status = self.status(ctx, store, base)?;
        let planned = status.iter().map(|n| n.node.clone()).collect();
        let keep: BTreeMap<NodeId, String> = status
            .into_iter()
            .filter_map(|n| n.manifest.map(|m| (n.node, m.key)))
            .collect();
        store.gc(&keep, &planned, dry_run)
    }

    /// Run every stale node in dependency order; independent nodes in parallel.
    pub fn run(&self, ctx: &C, store: &Store, base: &Path, opts: &RunOptions) -> Result<RunSummary, String> {
        for s in opts.force.iter().chain(&opts.only) {
            if !self.has_stage(s) {
                let names: Vec<_> = self.stages.iter().map(|s| s.name()).collect();
                return Err(format!("unknown stage '{s}' (stages: {})", names.join(", ")));
            }
        }
        let _lock = lock(store)?;
        let planned = self.plan_all(ctx)?;
        let hashes = FileHashes::default();
        let progress = Progress::new(planned.len(), opts.bars, opts.quiet);
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(opts.jobs)
            .build()
            .map_err(|e| format!("thread pool: {e}"))?;

        // node -> Ok(output hash) or Err(reason it is unavailable)
        let mut done: BTreeMap<NodeId, Result<(String, PathBuf), String>> = BTreeMap::new();
        let mut summary = RunSummary::default();
        let mut pending: Vec<&Planned> = planned.iter().collect();
        while !pending.is_empty() {
            let (ready, rest): (Vec<&Planned>, Vec<&Planned>) = pending
                .into_iter()
                .partition(|p| p.plan.deps.iter().all(|d| done.contains_key(d)));
            pending = rest;
            if ready.is_empty() {
                return Err("dependency cycle among stages".into());
            }
            let mut to_run: Vec<(&Planned, KeyParts)> = Vec::new();
            for p in ready {
                if let Some(bad) = p.plan.deps.iter().find(|d| done[*d].is_err()) {
                    let why = format!("upstream {bad} unavailable");
                    summary.skipped.push((p.node.clone(), why.clone()));
                    progress.skipped(&p.node, &why);
                    done.insert(p.node.clone(), Err(why));
                    continue;
                }
                let parts = self
                    .key_parts(p, base, &hashes, &|d| {
                        done.get(d).and_then(|r| r.as_ref().ok()).map(|x| x.0.clone())
                    })?
                    .expect("deps are resolved");
                let key = parts.key();
                let forced = opts.force.iter().any(|s| *s == p.node.stage);
                let selected = opts.only.is_empty() || opts.only.iter().any(|s| *s == p.node.stage);
                match store.lookup(&p.node, &key) {
                    Some(m) if !forced => {
                        summary.fresh.push(p.node.clone());
                        progress.fresh(&p.node);
                        done.insert(p.node.clone(), Ok((m.output_hash, store.node_dir(&p.node, &key))));
                    }
                    _ if !selected => {
                        let why = "stale, not selected by --only".to_string();
                        summary.skipped.push((p.node.clone(), why.clone()));
                        progress.skipped(&p.node, &why);
                        done.insert(p.node.clone(), Err(why));
                    }
                    _ => to_run.push((p, parts)),
                }
            }
            let results: Vec<(NodeId, Result<(Manifest, PathBuf, f64), String>)> = pool.install(|| {
                to_run
                    .par_iter()
                    .map(|(p, parts)| {
                        progress.started(&p.node);
                        let r = self.run_node(base, store, p, parts.clone(), &done);
                        match &r {
                            Ok((_, _, wall)) => progress.finished(&p.node, *wall),
                            Err(e) => progress.failed(&p.node, e),
                        }
                        (p.node.clone(), r)
                    })
                    .collect()
            });
            for (node, r) in results {
                match r {
                    Ok((m, dir, wall)) => {
                        summary.ran.push((node.clone(), wall));
                        done.insert(node, Ok((m.output_hash, dir)));
                    }
                    Err(e) => {
                        summary.failed.push((node.clone(), e.clone()));
                        done.insert(node, Err(e));
                    }
                }
            }
        }
        progress.finish();
        Ok(summary)
    }

    fn run_node(
        &self,
        base: &Path,
        store: &Store,
        p: &Planned,
        parts: KeyParts,
        done: &BTreeMap<NodeId, Result<(String, PathBuf), String>>,
    ) -> Result<(Manifest, PathBuf, f64), String> {
        let upstream = p
            .plan
            .deps
            .iter()
            .map(|d| (d.clone(), done[d].as_ref().expect("deps ok").1.clone()))
            .collect();
        let inputs = Inputs {
            node: &p.node,
            plan: &p.plan,
            base: base.to_path_buf(),
            upstream,
        };
        let t0 = Instant::now();
        let stage = &self.stages[p.stage];
        let out = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| stage.run(&inputs)))
            .unwrap_or_else(|e| {
                let msg = e
                    .downcast_ref::<String>()
                    .cloned()
                    .or_else(|| e.downcast_ref::<&str>().map(|s| s.to_string()))
                    .unwrap_or_else(|| "panic".into());
                Err(StageError::Internal(format!("stage panicked: {msg}")))
            })
            .map_err(|e| e.to_string())?;
        let wall = t0.elapsed().as_secs_f64();
        let key = parts.key();
        let m = store.commit(&p.node, parts, &out, wall)?;
        Ok((m, store.node_dir(&p.node, &key), wall))
    }
}

/// Take the cache lock (waiting for another run of the session) and remove what interrupted
/// writes left behind.
fn lock(store: &Store) -> Result<CacheLock, String> {
    let lock = CacheLock::acquire(&store.root, || {
        eprintln!("waiting for another gaitlab run on this session to finish ...")
    })
    .map_err(|e| format!("{}: cannot lock the cache: {e}", store.root.display()))?;
    store.clean_temps();
    Ok(lock)
}

impl<C: Sync> Default for Engine<C> {
    fn default() -> Self {
        Self::new()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::engine::stage::Outputs;
    use gaitlab_table::Table;

    /// A toy context: a value per unit, and a switch that makes stage `b` fail or panic.
    struct Ctx {
        units: Vec<&'static str>,
        value: f64,
        b_mode: &'static str,
    }

    struct A;
    struct B;

    impl StageDef<Ctx> for A {
        fn name(&self) -> &'static str {
            "a"
        }
        fn code(&self) -> BTreeMap<String, String> {
            BTreeMap::new()
        }
        fn plan(&self, c: &Ctx) -> Result<Vec<NodePlan>, String> {
            Ok(c.units
                .iter()
                .map(|u| NodePlan {
                    unit: u.to_string(),
                    files: vec![],
                    deps: vec![],
                    config: serde_json::json!({"v": c.value}),
                })
                .collect())
        }
        fn run(&self, i: &Inputs) -> Result<Outputs, StageError> {
            let v = i.config()["v"].as_f64().unwrap();
            let mut o = Outputs::new();
            o.table("t", Table::new().with("x", vec![v.round(), 2.0]).unwrap());
            Ok(o)
        }
    }

    impl StageDef<Ctx> for B {
        fn name(&self) -> &'static str {
            "b"
        }
        fn code(&self) -> BTreeMap<String, String> {
            BTreeMap::new()
        }
        fn plan(&self, c: &Ctx) -> Result<Vec<NodePlan>, String> {
            Ok(c.units
                .iter()
                .map(|u| NodePlan {
                    unit: u.to_string(),
                    files: vec![],
                    deps: vec![NodeId::new("a", *u)],
                    config: serde_json::json!({ "mode": c.b_mode }),
                })
                .collect())
        }
        fn run(&self, i: &Inputs) -> Result<Outputs, StageError> {
            let t = i.table(&NodeId::new("a", i.unit()), "t")?;
            match i.config()["mode"].as_str().unwrap() {
                "fail" => return Err(StageError::Failed("solver did not converge".into())),
                "panic" => panic!("boom"),
                _ => {}
            }
            let mut o = Outputs::new();
            o.json("sum", serde_json::json!(t.get("x").unwrap().iter().sum::<f64>()));
            Ok(o)
        }
    }

    fn engine() -> Engine<Ctx> {
        let mut e = Engine::new();
        e.register(Box::new(A));
        e.register(Box::new(B));
        e
    }

    fn ctx(value: f64, b_mode: &'static str) -> Ctx {
        Ctx {
            units: vec!["u1", "u2"],
            value,
            b_mode,
        }
    }

    fn opts() -> RunOptions {
        RunOptions {
            jobs: 2,
            quiet: true,
            ..Default::default()
        }
    }

    #[test]
    fn failed_and_panicking_nodes_cache_nothing_and_block_dependents_only() {
        let dir = tempfile::tempdir().unwrap();
        let store = Store::new(dir.path().join("cache"));
        let e = engine();
        for mode in ["fail", "panic"] {
            let c = ctx(1.0, mode);
            let s = e.run(&c, &store, dir.path(), &opts()).unwrap();
            assert_eq!(s.failed.len(), 2, "{mode}");
            assert!(
                s.failed[0]
                    .1
                    .contains(if mode == "fail" { "did not converge" } else { "boom" }),
                "{:?}",
                s.failed
            );
            assert!(
                !dir.path().join("cache/objects/b").exists()
                    || std::fs::read_dir(dir.path().join("cache/objects/b/u1"))
                        .unwrap()
                        .count()
                        == 0
            );
            let st = e.status(&c, &store, dir.path()).unwrap();
            assert!(st
                .iter()
                .filter(|n| n.node.stage == "b")
                .all(|n| n.state == NodeState::Missing));
        }
        // a good run afterwards computes b, and a's cached result is reused
        let c = ctx(1.0, "ok");
        let s = e.run(&c, &store, dir.path(), &opts()).unwrap();
        assert_eq!(s.ran.len(), 2);
        assert_eq!(s.fresh.len(), 2);
    }

    #[test]
    fn early_cutoff_when_upstream_output_is_unchanged() {
        let dir = tempfile::tempdir().unwrap();
        let store = Store::new(dir.path().join("cache"));
        let e = engine();
        e.run(&ctx(1.0, "ok"), &store, dir.path(), &opts()).unwrap();
        // 1.2 rounds to the same output: a reruns, b stays fresh
        let c = ctx(1.2, "ok");
        let st = e.status(&c, &store, dir.path()).unwrap();
        assert!(
            matches!(&st[0].state, NodeState::Stale(w) if w[0].contains("v 1.0 -> 1.2")),
            "{:?}",
            st[0].state
        );
        let s = e.run(&c, &store, dir.path(), &opts()).unwrap();
        assert_eq!(s.ran.len(), 2);
        assert!(s.ran.iter().all(|(n, _)| n.stage == "a"));
        assert_eq!(s.fresh.len(), 2);
        // 2.0 changes a's output: both rerun
        let s = e.run(&ctx(2.0, "ok"), &store, dir.path(), &opts()).unwrap();
        assert_eq!(s.ran.len(), 4);
    }

    #[test]
    fn only_refuses_to_run_on_stale_upstream() {
        let dir = tempfile::tempdir().unwrap();
        let store = Store::new(dir.path().join("cache"));
        let e = engine();
        let o = RunOptions {
            only: vec!["b".into()],
            ..opts()
        };
        let s = e.run(&ctx(1.0, "ok"), &store, dir.path(), &o).unwrap();
        assert!(s.ran.is_empty());
        assert_eq!(s.skipped.len(), 4, "{:?}", s.skipped);
        assert!(s.skipped[0].1.contains("--only"));
    }

    #[test]
    fn gc_removes_exactly_the_objects_the_current_plan_does_not_reference() {
        let dir = tempfile::tempdir().unwrap();
        let store = Store::new(dir.path().join("cache"));
        let e = engine();
        e.run(&ctx(1.0, "ok"), &store, dir.path(), &opts()).unwrap();
        // a second setting: a's objects for v = 2 and b's for its new input; the v = 1 ones are
        // garbage now
        let c2 = ctx(2.0, "ok");
        e.run(&c2, &store, dir.path(), &opts()).unwrap();
        assert_eq!(store.objects().len(), 8);
        let (listed, _) = e.gc(&c2, &store, dir.path(), true).unwrap();
        assert_eq!(listed.len(), 4);
        assert_eq!(store.objects().len(), 8, "a dry run removes nothing");
        let (removed, bytes) = e.gc(&c2, &store, dir.path(), false).unwrap();
        assert_eq!(removed, listed);
        assert!(bytes > 0);
        assert_eq!(store.objects().len(), 4);
        // the current plan is intact: nothing reruns
        let s = e.run(&c2, &store, dir.path(), &opts()).unwrap();
        assert!(s.ran.is_empty() && s.fresh.len() == 4, "{:?}", s.ran);
        // and the old setting must recompute
        let s = e.run(&ctx(1.0, "ok"), &store, dir.path(), &opts()).unwrap();
        assert_eq!(s.ran.len(), 4);
    }

    #[test]
    fn interrupted_writes_are_invisible_and_cleaned() {
        let dir = tempfile::tempdir().unwrap();
        let store = Store::new(dir.path().join("cache"));
        let e = engine();
        let c = ctx(1.0, "ok");
        // simulate a crash mid-write: a temp folder with a partial artifact
        let tmp = dir.path().join("cache/objects/a/u1/.tmp-deadbeef-1-1");
        std::fs::create_dir_all(&tmp).unwrap();
        std::fs::write(tmp.join("t.parquet"), b"PAR1 half").unwrap();
        let st = e.status(&c, &store, dir.path()).unwrap();
        assert_eq!(st[0].state, NodeState::Missing);
        e.run(&c, &store, dir.path(), &opts()).unwrap();
        assert!(!tmp.exists());
    }
}
