//! Writing a file a user named on the command line (`--svg`, `--html`, `--trace`,
//! `--iterations`, `fis surface --out`): what the path is decides how.
//!
//! | the path is | written |
//! |---|---|
//! | `-` | to standard output |
//! | missing, or a regular file | by temporary file and rename ([`crate::record::write_atomic`]): the old content or the new, whole |
//! | a FIFO or a character device (`/dev/stdout`, a pipe, a terminal) | directly, opened for writing, never replaced |
//! | a symbolic link | followed: the file it points to is written by these rules, the link stays |
//! | a directory, a socket, a block device, a dangling link | refused (a usage error) |
//!
//! A write that fails (a full device: `/dev/full`) is an error naming the path and the
//! device's own error.

use crate::LabError;
use std::io::Write;
use std::path::{Path, PathBuf};

/// Where [`write_output`] put the bytes.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Written {
    /// A regular file, replaced whole (the path written, after following links).
    File(PathBuf),
    /// A FIFO or character device, written in place.
    Stream(PathBuf),
    /// Standard output (`-`).
    Stdout,
}

impl Written {
    /// How an output line names it.
    pub fn name(&self, asked: &Path) -> String {
        match self {
            Written::Stdout => "standard output".into(),
            _ => asked.display().to_string(),
        }
    }
}

fn refuse(path: &Path, what: &str) -> LabError {
    LabError::Usage(format!(
        "{}: {what}; name a regular file, `-` for standard output, or a FIFO or device",
        path.display()
    ))
}

/// Writes `bytes` to the user-named `path` by the rules of the module docs.
pub fn write_output(path: &Path, bytes: &[u8]) -> Result<Written, LabError> {
    if path.as_os_str() == "-" {
        let mut out = std::io::stdout().lock();
        out.write_all(bytes)
            .and_then(|()| out.flush())
            .map_err(|source| LabError::WriteOutput { source })?;
        return Ok(Written::Stdout);
    }
    let meta = match std::fs::symlink_metadata(path) {
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
            crate::record::write_atomic(path, bytes)?;
            return Ok(Written::File(path.to_path_buf()));
        }
        Err(e) => return Err(LabError::io(path, e)),
        Ok(m) => m,
    };
    if meta.file_type().is_symlink() {
        return match std::fs::canonicalize(path) {
            // A link to a link to ... resolves in one step; the target is not a link.
            Ok(target) => write_output(&target, bytes),
            Err(_) => Err(refuse(path, "a symbolic link to nothing")),
        };
    }
    if meta.is_file() {
        crate::record::write_atomic(path, bytes)?;
        return Ok(Written::File(path.to_path_buf()));
    }
    if meta.is_dir() {
        return Err(refuse(path, "a directory"));
    }
    if is_stream(&meta) {
        let fail = |source| LabError::Write {
            path: path.to_path_buf(),
            action: "writing",
            source,
        };
        let mut f = std::fs::OpenOptions::new()
            .write(true)
            .open(path)
            .map_err(fail)?;
        f.write_all(bytes).and_then(|()| f.flush()).map_err(fail)?;
        return Ok(Written::Stream(path.to_path_buf()));
    }
    Err(refuse(path, "a socket or block device"))
}

#[cfg(unix)]
fn is_stream(meta: &std::fs::Metadata) -> bool {
    use std::os::unix::fs::FileTypeExt;
    let t = meta.file_type();
    t.is_fifo() || t.is_char_device()
}

#[cfg(not(unix))]
fn is_stream(_meta: &std::fs::Metadata) -> bool {
    false
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn regular_files_are_replaced_and_links_followed() {
        let tmp = tempfile::tempdir().unwrap();
        let f = tmp.path().join("a.svg");
        assert_eq!(write_output(&f, b"one").unwrap(), Written::File(f.clone()));
        write_output(&f, b"two").unwrap();
        assert_eq!(std::fs::read(&f).unwrap(), b"two");
        #[cfg(unix)]
        {
            let link = tmp.path().join("link.svg");
            std::os::unix::fs::symlink(&f, &link).unwrap();
            write_output(&link, b"three").unwrap();
            assert!(
                std::fs::symlink_metadata(&link)
                    .unwrap()
                    .file_type()
                    .is_symlink()
            );
            assert_eq!(std::fs::read(&f).unwrap(), b"three");
            let dangling = tmp.path().join("dangling.svg");
            std::os::unix::fs::symlink(tmp.path().join("none/x"), &dangling).unwrap();
            let e = write_output(&dangling, b"x").unwrap_err();
            assert!(
                e.is_usage() && e.to_string().contains("link to nothing"),
                "{e}"
            );
        }
    }

    #[test]
    fn a_directory_is_refused() {
        let tmp = tempfile::tempdir().unwrap();
        let e = write_output(tmp.path(), b"x").unwrap_err();
        assert!(e.is_usage() && e.to_string().contains("a directory"), "{e}");
    }

    #[cfg(target_os = "linux")]
    #[test]
    fn devices_are_written_in_place_and_a_full_one_fails_with_its_error() {
        use std::os::unix::fs::FileTypeExt;
        let null = Path::new("/dev/null");
        assert_eq!(
            write_output(null, b"x").unwrap(),
            Written::Stream(null.to_path_buf())
        );
        assert!(
            std::fs::metadata(null)
                .unwrap()
                .file_type()
                .is_char_device()
        );
        let e = write_output(Path::new("/dev/full"), b"x").unwrap_err();
        let msg = e.to_string();
        assert!(
            msg.contains("/dev/full") && msg.contains("No space left"),
            "{msg}"
        );
    }

    #[cfg(target_os = "linux")]
    #[test]
    fn a_fifo_is_written_not_replaced() {
        use std::os::unix::fs::FileTypeExt;
        let tmp = tempfile::tempdir().unwrap();
        let fifo = tmp.path().join("pipe");
        let made = std::process::Command::new("mkfifo").arg(&fifo).status();
        assert!(
            made.is_ok_and(|s| s.success()),
            "mkfifo is needed for this test"
        );
        let reader = {
            let fifo = fifo.clone();
            std::thread::spawn(move || std::fs::read(fifo).unwrap())
        };
        assert_eq!(
            write_output(&fifo, b"through the pipe").unwrap(),
            Written::Stream(fifo.clone())
        );
        assert_eq!(reader.join().unwrap(), b"through the pipe");
        let t = std::fs::symlink_metadata(&fifo).unwrap().file_type();
        assert!(t.is_fifo());
    }
}
