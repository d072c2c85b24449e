//! Helpers shared by this crate's integration tests.

use std::path::{Path, PathBuf};

/// `shared/data` next to the project, or `None` with a notice that `what` is skipped (an error
/// when CI is set).
pub fn shared_data(what: &str) -> Option<PathBuf> {
    let d = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data");
    if d.is_dir() {
        return Some(d);
    }
    if std::env::var_os("CI").is_some() {
        panic!(
            "shared test data not found at {} (CI is set, so this is an error)",
            d.display()
        );
    }
    eprintln!("NOTICE: {} is absent; skipping {what}", d.display());
    None
}
