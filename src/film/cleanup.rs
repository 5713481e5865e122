//! Temporary files to remove if the process is stopped by a signal while writing them: the
//! atomic writes ([`super::write_atomically`]) register their temporary file here for as long
//! as it exists, and the CLI's SIGINT / SIGTERM handler calls [`remove_all`] before exiting,
//! so an interrupted run leaves neither half an image nor a stray `.NAME.PID.tmp`.

use std::path::{Path, PathBuf};
use std::sync::Mutex;

static PENDING: Mutex<Vec<PathBuf>> = Mutex::new(Vec::new());

/// While alive, `path` is removed by [`remove_all`].
pub struct Registered(PathBuf);

/// Registers `path` until the returned guard is dropped.
pub fn register(path: &Path) -> Registered {
    lock().push(path.to_path_buf());
    Registered(path.to_path_buf())
}

impl Drop for Registered {
    fn drop(&mut self) {
        let mut pending = lock();
        if let Some(i) = pending.iter().position(|p| *p == self.0) {
            pending.swap_remove(i);
        }
    }
}

/// Removes every registered file (for a signal handler: it never panics).
pub fn remove_all() {
    for p in lock().drain(..) {
        let _ = std::fs::remove_file(p);
    }
}

/// The list, even if a thread panicked while holding it.
fn lock() -> std::sync::MutexGuard<'static, Vec<PathBuf>> {
    PENDING.lock().unwrap_or_else(|e| e.into_inner())
}

/// Test hook: with `LANCER_TEST_HOLD_TEMP_MS=N` in the environment, an atomic write waits N
/// milliseconds (at most 10 s) with its temporary file complete but not yet renamed, so a test
/// can deliver a signal at that moment.
pub(crate) fn test_hold() {
    if let Some(ms) = std::env::var("LANCER_TEST_HOLD_TEMP_MS")
        .ok()
        .and_then(|v| v.parse::<u64>().ok())
    {
        std::thread::sleep(std::time::Duration::from_millis(ms.min(10_000)));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn registered_files_are_removed_and_dropped_guards_forget_theirs() {
        let dir = tempfile::tempdir().unwrap();
        let (a, b) = (dir.path().join("a"), dir.path().join("b"));
        std::fs::write(&a, "a").unwrap();
        std::fs::write(&b, "b").unwrap();
        let _ga = register(&a);
        drop(register(&b));
        remove_all();
        assert!(!a.exists());
        assert!(b.exists(), "a dropped guard's file is not touched");
    }
}
