//! One writer per run directory: an advisory lock on `run.lock` (`flock` on Unix), held
//! from the directory's creation (or the start of a resume) until the process ends. The
//! kernel drops the lock when the process dies, however it dies, so a killed run never
//! leaves a stale lock; the file itself stays and holds the last holder's pid, which the
//! refusal message quotes.

use crate::LabError;
use std::fs::{File, OpenOptions};
use std::io::{Read, Seek, Write};
use std::path::{Path, PathBuf};

/// The lock file's name inside a run directory.
pub const LOCK_FILE: &str = "run.lock";

/// A held lock on a run directory; dropping it releases the lock.
#[derive(Debug)]
pub struct RunLock {
    /// Kept open: closing it would release the lock.
    _file: File,
    dir: PathBuf,
}

impl RunLock {
    /// Takes the lock of `dir` (creating `run.lock` when missing) and writes this
    /// process's pid into it, or fails with [`LabError::Locked`] naming the holder.
    pub fn acquire(dir: &Path) -> Result<RunLock, LabError> {
        let path = dir.join(LOCK_FILE);
        let mut file = OpenOptions::new()
            .read(true)
            .write(true)
            .create(true)
            .truncate(false)
            .open(&path)
            .map_err(|e| LabError::io(&path, e))?;
        match try_lock(&file) {
            Ok(true) => {}
            Ok(false) => {
                let mut text = String::new();
                let _ = file.read_to_string(&mut text);
                return Err(LabError::Locked {
                    dir: dir.to_path_buf(),
                    pid: text.trim().parse().ok(),
                });
            }
            Err(e) => return Err(LabError::io(&path, e)),
        }
        let pid = format!("{}\n", std::process::id());
        file.set_len(0)
            .and_then(|()| file.rewind())
            .and_then(|()| file.write_all(pid.as_bytes()))
            .map_err(|e| LabError::io(&path, e))?;
        Ok(RunLock {
            _file: file,
            dir: dir.to_path_buf(),
        })
    }

    /// Whether some process holds the lock of `dir` (a directory without `run.lock` is
    /// not locked). Used to tell an orphan from a directory being created.
    pub fn is_held(dir: &Path) -> bool {
        match File::open(dir.join(LOCK_FILE)) {
            Ok(f) => matches!(try_lock(&f), Ok(false)),
            Err(_) => false,
        }
    }

    /// The directory it locks.
    pub fn dir(&self) -> &Path {
        &self.dir
    }

    /// After the locked directory was renamed to `dir` (the lock follows the file).
    pub(crate) fn moved_to(&mut self, dir: &Path) {
        self.dir = dir.to_path_buf();
    }
}

/// A marker file, locked, that says "a live process owns what is named for me": the
/// temporary directory of a run being created ([`crate::rundir::create`]) has one beside
/// it from before its first byte, so that a kill at any moment leaves a marker whose lock
/// the kernel has freed, and the next creation removes both.
#[derive(Debug)]
pub struct Marker {
    file: File,
    path: PathBuf,
}

impl Marker {
    /// Creates `path` (which must not exist) and locks it: `Ok(None)` when it exists, or
    /// was taken or removed by a sweeper before this process held it (choose another
    /// name).
    pub fn create(path: &Path) -> Result<Option<Marker>, LabError> {
        let file = match OpenOptions::new().write(true).create_new(true).open(path) {
            Ok(f) => f,
            Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => return Ok(None),
            Err(e) => return Err(LabError::io(path, e)),
        };
        if !try_lock(&file).map_err(|e| LabError::io(path, e))? {
            return Ok(None);
        }
        // A sweeper unlinks a marker only while it holds its lock: linked now, held by
        // us, it stays ours.
        Ok(still_linked(&file, path).then(|| Marker {
            file,
            path: path.to_path_buf(),
        }))
    }

    /// Takes the marker at `path` when no process holds it (its owner died): `None`
    /// when it is held, missing, or unreadable.
    pub fn take_abandoned(path: &Path) -> Option<Marker> {
        let file = OpenOptions::new().write(true).open(path).ok()?;
        match try_lock(&file) {
            Ok(true) if still_linked(&file, path) => Some(Marker {
                file,
                path: path.to_path_buf(),
            }),
            _ => None,
        }
    }

    /// Removes the marker (still holding its lock while it does).
    pub fn remove(self) {
        let _ = std::fs::remove_file(&self.path);
        drop(self.file);
    }
}

/// Whether `path` still names the file `file` is open on.
#[cfg(unix)]
fn still_linked(file: &File, path: &Path) -> bool {
    use std::os::unix::fs::MetadataExt;
    match (file.metadata(), std::fs::symlink_metadata(path)) {
        (Ok(a), Ok(b)) => (a.dev(), a.ino()) == (b.dev(), b.ino()),
        _ => false,
    }
}

#[cfg(not(unix))]
fn still_linked(_file: &File, path: &Path) -> bool {
    path.exists()
}

/// Takes an exclusive advisory lock on `file` without waiting: `Ok(false)` when another
/// open file description holds it. Released when the file is closed.
#[cfg(unix)]
fn try_lock(file: &File) -> std::io::Result<bool> {
    use rustix::fs::{FlockOperation, flock};
    match flock(file, FlockOperation::NonBlockingLockExclusive) {
        Ok(()) => Ok(true),
        Err(e) if e == rustix::io::Errno::WOULDBLOCK => Ok(false),
        Err(e) => Err(e.into()),
    }
}

/// Elsewhere there is no lock (brids is built and tested on Linux).
#[cfg(not(unix))]
fn try_lock(_file: &File) -> std::io::Result<bool> {
    Ok(true)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn second_holder_is_refused_with_the_first_ones_pid() {
        let dir = tempfile::tempdir().unwrap();
        let held = RunLock::acquire(dir.path()).unwrap();
        assert!(RunLock::is_held(dir.path()));
        // A second open file description conflicts even within one process.
        let e = RunLock::acquire(dir.path()).unwrap_err();
        let msg = e.to_string();
        assert!(
            msg.contains(&format!("pid {}", std::process::id())),
            "{msg}"
        );
        assert!(matches!(e, LabError::Locked { pid: Some(_), .. }));
        drop(held);
        assert!(!RunLock::is_held(dir.path()));
        let again = RunLock::acquire(dir.path()).unwrap();
        assert_eq!(again.dir(), dir.path());
    }
}
