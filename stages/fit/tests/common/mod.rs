//! Shared helpers for the integration tests.
#![allow(dead_code)]

use std::path::{Path, PathBuf};

/// `/work/shared/data/<rel>` (as `../../../shared/data` from this crate). None (after a
/// notice) when absent; panics when `CI` is set.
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

/// A fresh temporary folder.
pub fn tmpdir(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!(
        "gaitlab-fit-{tag}-{}-{}",
        std::process::id(),
        std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .unwrap()
            .as_nanos()
    ));
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Copy the files of `src` (not recursive) into `dst`; returns dst.
pub fn copy_dir(src: &Path, dst: &Path) -> PathBuf {
    std::fs::create_dir_all(dst).unwrap();
    for e in std::fs::read_dir(src).unwrap() {
        let e = e.unwrap();
        if e.file_type().unwrap().is_file() {
            std::fs::copy(e.path(), dst.join(e.file_name())).unwrap();
        }
    }
    dst.to_path_buf()
}

/// Per-column RMS and max difference of two storages, row by row (same number of rows).
pub fn compare_columns(a: &gaitlab_fit::filter::Series, b: &gaitlab_fit::filter::Series) -> Vec<(String, f64, f64)> {
    let n = a.len().min(b.len());
    let mut out = vec![];
    for (k, name) in b.names.iter().enumerate() {
        if let Some(ca) = a.col(name) {
            let mut ss = 0.0;
            let mut mx: f64 = 0.0;
            for i in 0..n {
                let d = ca[i] - b.cols[k][i];
                ss += d * d;
                mx = mx.max(d.abs());
            }
            out.push((name.clone(), (ss / n as f64).sqrt(), mx));
        }
    }
    out
}

/// Recursive copy.
pub fn copy_tree(src: &Path, dst: &Path) -> PathBuf {
    std::fs::create_dir_all(dst).unwrap();
    for e in std::fs::read_dir(src).unwrap() {
        let e = e.unwrap();
        let t = e.file_type().unwrap();
        if t.is_dir() {
            copy_tree(&e.path(), &dst.join(e.file_name()));
        } else if t.is_file() {
            std::fs::copy(e.path(), dst.join(e.file_name())).unwrap();
        }
    }
    dst.to_path_buf()
}
