//! A run directory's life: created whole in one step, swept of what killed processes left,
//! and its replication files sealed by checksums.
//!
//! **Creation.** The directory is built under a temporary name beside its target
//! (`.NAME.tmp-PID-N`, locked from the start) and renamed into place: another process
//! sees either no directory or one with its lock held and its manifest written, never a
//! half-made one, and of two runs given the same `--out` exactly one gets it (a rename
//! onto a non-empty directory fails).
//!
//! **Orphans.** A process killed mid-write leaves temporary files (`.NAME.tmp-PID-N`,
//! from [`crate::record::write_atomic`]); the next process to lock the directory removes
//! them. A creation locks a marker `.NAME.tmp-PID-N.lock` beside its temporary directory
//! before it makes the directory and removes it after the rename ([`Marker`]): a creation
//! killed at any moment leaves a marker whose lock the kernel freed, and the next
//! creation beside it removes the marker and its directory.
//!
//! **Checksums.** `checksums.csv` (`file,fnv1a64,bytes`) gets one line per replication
//! file, appended and synced before the file itself is written, so every replication file
//! on disk has its line and `resume` can tell a changed file from the one brids wrote.

use crate::LabError;
use crate::limits::{self, MAX_FILE_BYTES};
use crate::lock::{Marker, RunLock};
use crate::seeds::fnv1a64;
use std::collections::BTreeMap;
use std::fs::{File, OpenOptions};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::sync::atomic::{AtomicU64, Ordering};

/// The checksum file's name inside a run directory.
pub const CHECKSUMS: &str = "checksums.csv";
const CHECKSUMS_HEADER: &str = "file,fnv1a64,bytes\n";

static DIR_COUNTER: AtomicU64 = AtomicU64::new(0);

/// Whether `name` is a temporary name of [`brids_learn::atomic::write_atomic`] or of
/// [`create`]: `.NAME.tmp-PID-N` with PID and N decimal.
pub fn is_temporary_name(name: &str) -> bool {
    let Some(rest) = name.strip_prefix('.') else {
        return false;
    };
    let Some((stem, tail)) = rest.rsplit_once(".tmp-") else {
        return false;
    };
    let digits = |s: &str| !s.is_empty() && s.bytes().all(|b| b.is_ascii_digit());
    !stem.is_empty()
        && tail
            .split_once('-')
            .is_some_and(|(p, n)| digits(p) && digits(n))
}

/// Creates the run directory `out` with the files `write` puts into it, in one step, and
/// returns its lock (held). Fails with a usage error when `out` exists and is not empty,
/// whoever made it; leaves nothing behind on any failure.
pub fn create(
    out: &Path,
    write: impl FnOnce(&Path) -> Result<(), LabError>,
) -> Result<RunLock, LabError> {
    let taken = || {
        LabError::Usage(format!(
            "run directory {} exists and is not empty (use `brids resume` to continue a run)",
            out.display()
        ))
    };
    let out = match std::fs::symlink_metadata(out) {
        // Rename would replace the link itself; create where it points.
        Ok(m) if m.file_type().is_symlink() => {
            std::fs::canonicalize(out).map_err(|e| LabError::io(out, e))?
        }
        _ => out.to_path_buf(),
    };
    let parent = match out.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    };
    let name = out
        .file_name()
        .ok_or_else(|| LabError::Usage(format!("--out {}: not a directory name", out.display())))?
        .to_string_lossy()
        .into_owned();
    std::fs::create_dir_all(&parent).map_err(|source| LabError::Write {
        path: parent.clone(),
        action: "creating directory",
        source,
    })?;
    sweep_abandoned_creations(&parent);
    let (tmp, marker) = loop {
        let tmp = parent.join(format!(
            ".{name}.tmp-{}-{}",
            std::process::id(),
            DIR_COUNTER.fetch_add(1, Ordering::Relaxed)
        ));
        if let Some(m) = Marker::create(&marker_of(&tmp))? {
            break (tmp, m);
        }
    };
    if let Err(source) = std::fs::create_dir(&tmp) {
        marker.remove();
        return Err(LabError::Write {
            path: tmp.clone(),
            action: "creating directory",
            source,
        });
    }
    let result = (|| {
        let mut lock = RunLock::acquire(&tmp)?;
        write(&tmp)?;
        match std::fs::rename(&tmp, &out) {
            Ok(()) => {}
            Err(e) if out.is_dir() && e.kind() != std::io::ErrorKind::PermissionDenied => {
                return Err(taken());
            }
            Err(source) => {
                return Err(LabError::Write {
                    path: out.clone(),
                    action: "renaming the new run directory into place",
                    source,
                });
            }
        }
        lock.moved_to(&out);
        sync_dir(&parent)?;
        Ok(lock)
    })();
    if result.is_err() {
        let _ = std::fs::remove_dir_all(&tmp);
    }
    marker.remove();
    result
}

/// The marker of the temporary directory `tmp`: `tmp` with `.lock` appended.
fn marker_of(tmp: &Path) -> PathBuf {
    let mut name = tmp.as_os_str().to_os_string();
    name.push(".lock");
    PathBuf::from(name)
}

fn sync_dir(dir: &Path) -> Result<(), LabError> {
    #[cfg(unix)]
    File::open(dir)
        .and_then(|d| d.sync_all())
        .map_err(|source| LabError::Write {
            path: dir.to_path_buf(),
            action: "syncing directory",
            source,
        })?;
    Ok(())
}

/// Removes what killed creations left: a temporary directory whose marker no process
/// holds (or, from a brids before markers, whose `run.lock` no process holds), and a
/// marker left alone. Best effort: a failure leaves the orphan for next time.
fn sweep_abandoned_creations(parent: &Path) {
    let Ok(entries) = std::fs::read_dir(parent) else {
        return;
    };
    for e in entries.flatten() {
        let path = e.path();
        let name = e.file_name().to_string_lossy().into_owned();
        if let Some(dir) = name.strip_suffix(".lock").filter(|d| is_temporary_name(d)) {
            // A marker: its directory goes with it (or is already gone).
            if let Some(m) = Marker::take_abandoned(&path) {
                let _ = std::fs::remove_dir_all(parent.join(dir));
                m.remove();
            }
            continue;
        }
        let unmarked_orphan = is_temporary_name(&name)
            && e.file_type().is_ok_and(|t| t.is_dir())
            && !marker_of(&path).exists()
            && path.join(crate::lock::LOCK_FILE).is_file()
            && !RunLock::is_held(&path);
        if unmarked_orphan {
            let _ = std::fs::remove_dir_all(&path);
        }
    }
}

/// Removes the temporary files killed writers left anywhere in `dir`. Call it holding
/// the directory's lock (no other brids process writes there then). Returns how many.
pub fn sweep_temporary_files(dir: &Path) -> Result<usize, LabError> {
    let mut removed = 0;
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).map_err(|e| LabError::io(&d, e))? {
            let e = e.map_err(|e| LabError::io(&d, e))?;
            let t = e.file_type().map_err(|err| LabError::io(e.path(), err))?;
            if t.is_dir() {
                stack.push(e.path());
            } else if t.is_file() && is_temporary_name(&e.file_name().to_string_lossy()) {
                std::fs::remove_file(e.path()).map_err(|err| LabError::io(e.path(), err))?;
                removed += 1;
            }
        }
    }
    Ok(removed)
}

/// A file's checksum as `checksums.csv` records it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Checksum {
    /// FNV-1a 64 of the bytes.
    pub fnv1a64: u64,
    /// Length.
    pub bytes: u64,
}

impl Checksum {
    /// The checksum of `bytes`.
    pub fn of(bytes: &[u8]) -> Self {
        Checksum {
            fnv1a64: fnv1a64(bytes),
            bytes: bytes.len() as u64,
        }
    }
}

/// The header of a new `checksums.csv`.
pub fn checksums_header() -> &'static [u8] {
    CHECKSUMS_HEADER.as_bytes()
}

/// `checksums.csv` open for appending, shared by the worker threads.
#[derive(Debug)]
pub struct ChecksumLog {
    path: PathBuf,
    file: Mutex<File>,
}

impl ChecksumLog {
    /// Opens the log of the run directory `dir` (creating it with its header if missing).
    pub fn open(dir: &Path) -> Result<Self, LabError> {
        let path = dir.join(CHECKSUMS);
        let fail = |source| LabError::Write {
            path: path.clone(),
            action: "opening for appending",
            source,
        };
        let mut file = OpenOptions::new()
            .read(true)
            .append(true)
            .create(true)
            .open(&path)
            .map_err(fail)?;
        // Cut an append a crash tore, so that the next line starts on a line of its own.
        let bytes = limits::read_regular(&path, MAX_FILE_BYTES).map_err(fail)?;
        let keep = bytes.iter().rposition(|b| *b == b'\n').map_or(0, |i| i + 1);
        if keep < bytes.len() {
            file.set_len(keep as u64).map_err(fail)?;
        }
        if keep == 0 {
            file.write_all(checksums_header()).map_err(fail)?;
        }
        Ok(ChecksumLog {
            file: Mutex::new(file),
            path,
        })
    }

    /// Records `bytes` as the content of `rel` (a path relative to the run directory),
    /// durably, before the caller writes the file.
    pub fn record(&self, rel: &str, bytes: &[u8]) -> Result<(), LabError> {
        let c = Checksum::of(bytes);
        let line = format!("{rel},{:016x},{}\n", c.fnv1a64, c.bytes);
        let file = self.file.lock().unwrap_or_else(|p| p.into_inner());
        let mut f: &File = &file;
        f.write_all(line.as_bytes())
            .and_then(|()| f.sync_data())
            .map_err(|source| LabError::Write {
                path: self.path.clone(),
                action: "appending a checksum",
                source,
            })
    }
}

/// Reads the file `rel` of the run directory `dir` (at most `max_bytes`) and checks it
/// against `want`, its FNV-1a 64 as `run.json` records it (16 hex digits). A mismatch is a
/// [`LabError::RunDir`] naming the file and the check.
pub fn read_hashed(dir: &Path, rel: &str, want: &str, max_bytes: u64) -> Result<Vec<u8>, LabError> {
    let path = dir.join(rel);
    let bytes = limits::read_regular(&path, max_bytes).map_err(|e| LabError::RunDir {
        path: path.clone(),
        message: format!("cannot read it ({e})"),
    })?;
    let got = crate::inputs::hex(fnv1a64(&bytes));
    if got != want {
        return Err(LabError::RunDir {
            path,
            message: format!(
                "its FNV-1a 64 hash {got} is not the {want} run.json records: it was changed \
                 after brids wrote it (`brids resume {}` writes it again)",
                dir.display()
            ),
        });
    }
    Ok(bytes)
}

/// Whether the file `rel` of `dir` is as its last line in `checksums.csv` says (false when
/// it is missing, has no line, or differs): for files brids writes again rather than
/// refuse, such as `index.html`.
pub fn matches_checksum(dir: &Path, rel: &str) -> bool {
    let Ok(sums) = read_checksums(dir) else {
        return false;
    };
    let Ok(bytes) = limits::read_regular(&dir.join(rel), limits::MAX_LARGE_FILE_BYTES) else {
        return false;
    };
    sums.get(rel) == Some(&Checksum::of(&bytes))
}

/// Reads `checksums.csv` of `dir`: file → its last recorded checksum. A last line without
/// its newline (an append cut short by a crash) is ignored; any other malformed line is
/// an error naming the line.
pub fn read_checksums(dir: &Path) -> Result<BTreeMap<String, Checksum>, LabError> {
    Ok(read_checksum_history(dir)?
        .into_iter()
        .filter_map(|(f, mut v)| v.pop().map(|c| (f, c)))
        .collect())
}

/// Reads `checksums.csv` of `dir`: file → every checksum recorded for it, oldest first
/// (as [`read_checksums`]).
pub fn read_checksum_history(dir: &Path) -> Result<BTreeMap<String, Vec<Checksum>>, LabError> {
    let path = dir.join(CHECKSUMS);
    let text = limits::read_text(&path, MAX_FILE_BYTES).map_err(|e| LabError::RunDir {
        path: path.clone(),
        message: format!("cannot read it ({e})"),
    })?;
    let bad = |line: usize, what: &str| LabError::RunDir {
        path: path.clone(),
        message: format!("line {line}: {what}"),
    };
    let mut lines = text.split_inclusive('\n').enumerate();
    match lines.next() {
        Some((_, h)) if h == CHECKSUMS_HEADER => {}
        _ => return Err(bad(1, "expected the header `file,fnv1a64,bytes`")),
    }
    let mut map: BTreeMap<String, Vec<Checksum>> = BTreeMap::new();
    for (i, line) in lines {
        let Some(line) = line.strip_suffix('\n') else {
            break; // torn last append
        };
        let f: Vec<&str> = line.split(',').collect();
        let parsed = match f[..] {
            [file, h, n] if h.len() == 16 => u64::from_str_radix(h, 16)
                .ok()
                .zip(n.parse().ok())
                .map(|(fnv1a64, bytes)| (file, Checksum { fnv1a64, bytes })),
            _ => None,
        };
        let (file, c) = parsed.ok_or_else(|| bad(i + 1, "expected `file,16 hex digits,length`"))?;
        map.entry(file.to_string()).or_default().push(c);
    }
    Ok(map)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn temporary_names() {
        assert!(is_temporary_name(".r00003.csv.tmp-4242-0"));
        assert!(is_temporary_name(".run.tmp-1-17"));
        for n in [
            "r00003.csv",
            ".r00003.csv",
            ".tmp-1-2",
            ".a.tmp-1-",
            ".a.tmp-x-1",
            "a.tmp-1-2",
        ] {
            assert!(!is_temporary_name(n), "{n}");
        }
    }

    #[test]
    fn creation_is_all_or_nothing() {
        let tmp = tempfile::tempdir().unwrap();
        let out = tmp.path().join("runs/x");
        // A failing writer leaves nothing: neither the target nor a temporary directory.
        let e = create(&out, |_| Err(LabError::Usage("no".into()))).unwrap_err();
        assert_eq!(e.to_string(), "no");
        assert!(!out.exists());
        assert_eq!(
            std::fs::read_dir(tmp.path().join("runs")).unwrap().count(),
            0
        );
        // Success: the files and the lock, held, under the final name.
        let lock = create(&out, |d| {
            std::fs::write(d.join("run.json"), "{}").map_err(|e| LabError::io(d, e))
        })
        .unwrap();
        assert_eq!(lock.dir(), out);
        assert!(out.join("run.json").is_file() && RunLock::is_held(&out));
        // A second creation of the same target is refused and leaves no trace.
        let e = create(&out, |_| Ok(())).unwrap_err();
        assert!(e.to_string().contains("exists and is not empty"), "{e}");
        assert_eq!(
            std::fs::read_dir(tmp.path().join("runs")).unwrap().count(),
            1
        );
    }

    #[test]
    fn abandoned_creations_and_temporary_files_are_swept() {
        let tmp = tempfile::tempdir().unwrap();
        // A creation killed before its rename: a temporary directory with a free lock.
        let orphan = tmp.path().join(".x.tmp-99999-0");
        std::fs::create_dir(&orphan).unwrap();
        std::fs::write(orphan.join("run.lock"), "99999\n").unwrap();
        // One being made right now by a live process (its lock is held): kept.
        let live = tmp.path().join(".y.tmp-1-0");
        std::fs::create_dir(&live).unwrap();
        let _held = RunLock::acquire(&live).unwrap();
        let out = tmp.path().join("x");
        let _lock = create(&out, |_| Ok(())).unwrap();
        assert!(!orphan.exists() && live.exists());
        // Temporary files inside a run directory.
        std::fs::create_dir_all(out.join("replications/B")).unwrap();
        std::fs::write(out.join("replications/B/.r00001.csv.tmp-5-3"), "x").unwrap();
        std::fs::write(out.join(".run.json.tmp-5-4"), "x").unwrap();
        std::fs::write(out.join("replications/B/r00001.csv"), "keep").unwrap();
        assert_eq!(sweep_temporary_files(&out).unwrap(), 2);
        assert!(out.join("replications/B/r00001.csv").is_file());
    }

    #[test]
    fn a_creation_killed_before_its_first_byte_is_swept_by_its_marker() {
        let tmp = tempfile::tempdir().unwrap();
        // Killed right after making its directory (no run.lock yet): the marker is
        // there, its lock freed by the kernel.
        let dead = tmp.path().join(".x.tmp-99999-0");
        std::fs::create_dir(&dead).unwrap();
        std::fs::write(marker_of(&dead), "").unwrap();
        // Killed after the rename, before removing its marker: a marker alone.
        let lone = tmp.path().join(".z.tmp-99999-1.lock");
        std::fs::write(&lone, "").unwrap();
        // Being made now: its marker is held (by this process, through another open
        // file description), its directory still empty.
        let live = tmp.path().join(".y.tmp-1-0");
        let held = Marker::create(&marker_of(&live)).unwrap().unwrap();
        std::fs::create_dir(&live).unwrap();
        let _lock = create(&tmp.path().join("x"), |_| Ok(())).unwrap();
        assert!(!dead.exists() && !marker_of(&dead).exists() && !lone.exists());
        assert!(live.is_dir() && marker_of(&live).exists());
        held.remove();
        let mut names: Vec<String> = std::fs::read_dir(tmp.path())
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        names.sort();
        // The finished run has no marker left beside it.
        assert_eq!(names, [".y.tmp-1-0", "x"]);
    }

    #[test]
    fn checksum_log_round_trip_ignores_a_torn_last_line() {
        let tmp = tempfile::tempdir().unwrap();
        let log = ChecksumLog::open(tmp.path()).unwrap();
        log.record("replications/B/r00000.csv", b"abc").unwrap();
        log.record("replications/B/r00000.csv", b"abcd").unwrap();
        drop(log);
        let mut f = OpenOptions::new()
            .append(true)
            .open(tmp.path().join(CHECKSUMS))
            .unwrap();
        f.write_all(b"replications/B/r00001.csv,0123").unwrap();
        let map = read_checksums(tmp.path()).unwrap();
        assert_eq!(map.len(), 1);
        assert_eq!(map["replications/B/r00000.csv"], Checksum::of(b"abcd"));
        // A malformed line inside the file is named.
        f.write_all(b"\nx,y,z\n").unwrap();
        let e = read_checksums(tmp.path()).unwrap_err().to_string();
        assert!(e.contains("checksums.csv") && e.contains("line 4"), "{e}");
    }

    #[test]
    fn reopening_cuts_a_torn_append() {
        let tmp = tempfile::tempdir().unwrap();
        let path = tmp.path().join(CHECKSUMS);
        std::fs::write(
            &path,
            format!("{CHECKSUMS_HEADER}a,0000000000000001,1\nb,00"),
        )
        .unwrap();
        ChecksumLog::open(tmp.path())
            .unwrap()
            .record("c", b"x")
            .unwrap();
        let map = read_checksums(tmp.path()).unwrap();
        assert_eq!(map.keys().collect::<Vec<_>>(), ["a", "c"]);
    }
}
