//! Shared helpers for the integration tests.
#![allow(dead_code)]

use std::path::PathBuf;

/// Path of a file under /work/shared/data (as `../../../shared/data/...` from this crate).
/// Returns None (after printing a notice) when the shared data are absent; panics if `CI`
/// is set, because CI must have the data.
pub fn shared(rel: &str) -> Option<PathBuf> {
    let p = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../../shared/data")
        .join(rel);
    if p.exists() {
        return Some(p);
    }
    if std::env::var_os("CI").is_some() {
        panic!(
            "shared test data missing: {} (CI is set, so this is an error)",
            p.display()
        );
    }
    eprintln!("NOTICE: shared test data missing ({}); skipping", p.display());
    None
}

/// Path of committed reference data `data/opensim_refs/<name>`.
pub fn refs(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../data/opensim_refs")
        .join(name)
}

pub fn load_json(name: &str) -> serde_json::Value {
    let p = refs(name);
    let s = std::fs::read_to_string(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
    serde_json::from_str(&s).unwrap()
}

pub fn f(v: &serde_json::Value) -> f64 {
    v.as_f64().unwrap()
}

pub fn v3(v: &serde_json::Value) -> nalgebra::Vector3<f64> {
    let a = v.as_array().unwrap();
    nalgebra::Vector3::new(f(&a[0]), f(&a[1]), f(&a[2]))
}

/// Tiny deterministic RNG (xorshift) so tests need no extra crates.
pub struct Rng(pub u64);
impl Rng {
    pub fn next(&mut self) -> f64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
    pub fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.next()
    }
}
