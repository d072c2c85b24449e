//! An exclusive lock on a cache folder, so two runs on one session never interleave writes.

use std::fs::{File, OpenOptions};
use std::path::Path;

pub struct CacheLock {
    _file: File,
}

impl CacheLock {
    /// Take the lock, waiting for another run to finish; `on_wait` is called once if we must wait.
    pub fn acquire(dir: &Path, on_wait: impl FnOnce()) -> std::io::Result<CacheLock> {
        std::fs::create_dir_all(dir)?;
        let file = OpenOptions::new()
            .create(true)
            .truncate(false)
            .write(true)
            .open(dir.join("lock"))?;
        match file.try_lock() {
            Ok(()) => {}
            Err(std::fs::TryLockError::WouldBlock) => {
                on_wait();
                file.lock()?;
            }
            Err(std::fs::TryLockError::Error(e)) => return Err(e),
        }
        Ok(CacheLock { _file: file })
    }
}
