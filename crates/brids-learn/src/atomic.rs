//! [`write_atomic`]: the one atomic file writer of brids.
//!
//! It lives here, in the learner, because the learner is the lowest crate that must write
//! a file that survives a crash (its state after every episode, docs/PAPER.md §10) and it
//! must not depend on the lab; the lab depends on the learner and writes its records (run
//! directory files, per-replication and per-episode checkpoints) with the same function.
//!
//! The function takes the caller's error constructor instead of returning an error type
//! of its own, so that each crate keeps its one error enum: the learner maps a failure
//! into [`crate::LearnError::StateIo`], the lab into its `LabError::Write`, and both name
//! the path and the step that failed.

use std::fs;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

/// Distinguishes the temporary files of one process: with the process id in the name,
/// no two writers (threads or processes) ever share a temporary file, even when they
/// write the same target at the same time.
static TMP_COUNTER: AtomicU64 = AtomicU64::new(0);

/// Writes `bytes` to `path` so that `path` holds either its old content or all of
/// `bytes`, never a mixture, whatever happens (crash, power loss, a concurrent writer of
/// the same path: the last rename wins, whole).
///
/// The steps: create a temporary file `.NAME.tmp-PID-N` in `path`'s directory, write,
/// fsync, rename it over `path`, fsync the directory so that the rename itself is
/// durable. When a step before the rename fails, or the rename fails, the temporary file
/// is removed and `path` is untouched. A failed directory fsync is reported too (the new
/// content is in place, but it might not survive a crash).
///
/// The parent directory must exist; creating it is the caller's choice. On failure,
/// `error(path, action, source)` builds the caller's error: `path` is the file the step
/// worked on (the temporary file, the target, or the directory) and `action` names the
/// step (`creating temporary file`, `renaming temporary file over it`, ...).
pub fn write_atomic<E>(
    path: &Path,
    bytes: &[u8],
    error: impl Fn(PathBuf, &'static str, std::io::Error) -> E,
) -> Result<(), E> {
    let fail = |action: &'static str, p: &Path| {
        let p = p.to_path_buf();
        let error = &error;
        move |source| error(p, action, source)
    };
    let Some(name) = path.file_name() else {
        return Err(error(
            path.to_path_buf(),
            "naming the file",
            std::io::Error::new(std::io::ErrorKind::InvalidInput, "path has no file name"),
        ));
    };
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
        _ => PathBuf::from("."),
    };
    let tmp = dir.join(format!(
        ".{}.tmp-{}-{}",
        name.to_string_lossy(),
        std::process::id(),
        TMP_COUNTER.fetch_add(1, Ordering::Relaxed)
    ));
    let result = (|| {
        let mut f = fs::File::create(&tmp).map_err(fail("creating temporary file", &tmp))?;
        f.write_all(bytes)
            .map_err(fail("writing temporary file", &tmp))?;
        f.sync_all().map_err(fail("syncing temporary file", &tmp))?;
        drop(f);
        fs::rename(&tmp, path).map_err(fail("renaming temporary file over it", path))
    })();
    if result.is_err() {
        let _ = fs::remove_file(&tmp);
        return result;
    }
    // Make the rename itself durable. Directories cannot be opened for syncing on every
    // platform; where they can, a failure is an error.
    #[cfg(unix)]
    fs::File::open(&dir)
        .and_then(|d| d.sync_all())
        .map_err(fail("syncing directory", &dir))?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The error as the callers build it: path, action, message.
    fn err(path: PathBuf, action: &'static str, source: std::io::Error) -> String {
        format!("{}: {action}: {source}", path.display())
    }

    fn names(dir: &Path) -> Vec<String> {
        let mut v: Vec<String> = fs::read_dir(dir)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        v.sort();
        v
    }

    #[test]
    fn writes_and_replaces_whole() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("a.csv");
        write_atomic(&path, b"first\n", err).unwrap();
        write_atomic(&path, b"second, longer\n", err).unwrap();
        assert_eq!(fs::read(&path).unwrap(), b"second, longer\n");
        assert_eq!(names(dir.path()), ["a.csv"]);
    }

    #[test]
    fn target_is_a_directory_fails_naming_it_and_leaves_no_temporary_file() {
        // Renaming a file over a directory fails (EISDIR) whoever runs the test, root
        // included, so this is the failure at the last step, after the temporary file
        // was written and synced.
        let dir = tempfile::tempdir().unwrap();
        let target = dir.path().join("episodes.csv");
        fs::create_dir(&target).unwrap();
        let e = write_atomic(&target, b"x\n", err).unwrap_err();
        assert!(e.contains("episodes.csv"), "{e}");
        assert!(e.contains("renaming temporary file over it"), "{e}");
        assert_eq!(names(dir.path()), ["episodes.csv"]);
        assert!(target.is_dir() && names(&target).is_empty());
    }

    #[test]
    fn missing_directory_fails_naming_the_temporary_file() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("no/such/state.json");
        let e = write_atomic(&path, b"{}", err).unwrap_err();
        assert!(e.contains("no/such/.state.json.tmp-"), "{e}");
        assert!(e.contains("creating temporary file"), "{e}");
        assert!(names(dir.path()).is_empty());
    }

    #[test]
    fn no_file_name_is_an_error() {
        let e = write_atomic(Path::new("/"), b"x", err).unwrap_err();
        assert!(e.starts_with("/: naming the file"), "{e}");
    }

    #[test]
    fn concurrent_writers_of_one_path_never_mix() {
        // Eight threads write the same file 50 times each, every content a different
        // length. With one temporary name per process (the lab's old writer) two threads
        // truncate and rename each other's file; here every write succeeds and the file
        // always holds one whole content.
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("shared.csv");
        let content = |t: usize, k: usize| format!("{t},{k},{}\n", "x".repeat(t * 1000 + k));
        std::thread::scope(|s| {
            for t in 0..8 {
                let path = &path;
                s.spawn(move || {
                    for k in 0..50 {
                        write_atomic(path, content(t, k).as_bytes(), err).unwrap();
                        let text = fs::read_to_string(path).unwrap();
                        let mut f = text.trim_end().splitn(3, ',');
                        let (t2, k2) = (f.next().unwrap(), f.next().unwrap());
                        let want = content(t2.parse().unwrap(), k2.parse().unwrap());
                        assert_eq!(text, want);
                    }
                });
            }
        });
        assert_eq!(names(dir.path()), ["shared.csv"]);
    }
}
