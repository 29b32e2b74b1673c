//! Upper bounds on what a run may ask for, and the one way the lab reads a file: a
//! regular file no larger than a limit. Without them a typo (`episodes = 4294967296`,
//! `--seeds 1000000000000`) exhausts memory, and an arena path that names `/dev/zero` or a
//! FIFO reads forever.
//!
//! The limits are far above any experiment of the paper (30 episodes, 4 beetles, 200
//! seeds) and below what the machine can hold: every record of a run is kept in memory
//! (about 100 bytes each), so [`MAX_RUN_EPISODES`] bounds a run at a few GB.

use std::io::Read;
use std::path::Path;

/// Episodes per replication.
pub const MAX_EPISODES: usize = 100_000;
/// Replications (seeds) per experiment.
pub const MAX_SEEDS: usize = 100_000;
/// Beetles per replication.
pub const MAX_BEETLES: usize = 1_000;
/// Episodes of a whole run: the sum over its experiments of seeds × episodes.
pub const MAX_RUN_EPISODES: u64 = 20_000_000;
/// Worker threads.
pub const MAX_THREADS: usize = 1_024;
/// Small frames in an episode picture's strip (`--frames`).
pub const MAX_STRIP_FRAMES: usize = 1_000;
/// Shards of a sweep (`--shards`, `--shard-offset`).
pub const MAX_SHARDS: usize = 1_000_000;
/// Size of a preset, arena, FIS, parameter file or run-directory record file.
pub const MAX_FILE_BYTES: u64 = 64 << 20;
/// Size of a learner state file (Q-tables of up to 2^26 values, about 25 bytes each) or
/// of a run's `episodes.csv` (up to [`MAX_RUN_EPISODES`] rows of about 100 bytes).
pub const MAX_LARGE_FILE_BYTES: u64 = 4 << 30;

/// `Err(message)` naming `what` and the limit when `value > limit`.
pub fn check(what: &str, value: u64, limit: u64) -> Result<(), String> {
    if value > limit {
        Err(format!("{what}: {value} exceeds the limit of {limit}"))
    } else {
        Ok(())
    }
}

/// Reads `path` whole when it is a regular file (after following symbolic links) of at
/// most `max_bytes`; a directory, FIFO, socket or device is refused without reading it.
pub fn read_regular(path: &Path, max_bytes: u64) -> std::io::Result<Vec<u8>> {
    if let Some((_, text)) = brids_env::shipped::built_in(path) {
        return Ok(text.as_bytes().to_vec());
    }
    let meta = std::fs::metadata(path)?;
    if !meta.is_file() {
        return Err(std::io::Error::new(
            std::io::ErrorKind::InvalidInput,
            "not a regular file (a directory, FIFO, socket or device)",
        ));
    }
    let too_big = |n: u64| {
        std::io::Error::new(
            std::io::ErrorKind::InvalidData,
            format!("{n} bytes or more, above the limit of {max_bytes} bytes"),
        )
    };
    if meta.len() > max_bytes {
        return Err(too_big(meta.len()));
    }
    let file = std::fs::File::open(path)?;
    let mut bytes = Vec::with_capacity(meta.len() as usize);
    // `take`: the file may grow between the size check and the read.
    file.take(max_bytes + 1).read_to_end(&mut bytes)?;
    if bytes.len() as u64 > max_bytes {
        return Err(too_big(bytes.len() as u64));
    }
    Ok(bytes)
}

/// As [`read_regular`], as UTF-8 text; invalid UTF-8 is an `InvalidData` error giving the
/// line and column of the first bad byte.
pub fn read_text(path: &Path, max_bytes: u64) -> std::io::Result<String> {
    let bytes = read_regular(path, max_bytes)?;
    String::from_utf8(bytes).map_err(|e| {
        let ok = &e.as_bytes()[..e.utf8_error().valid_up_to()];
        let line = ok.iter().filter(|b| **b == b'\n').count() + 1;
        let column = ok.len() - ok.iter().rposition(|b| *b == b'\n').map_or(0, |i| i + 1) + 1;
        std::io::Error::new(
            std::io::ErrorKind::InvalidData,
            format!("not UTF-8 text: invalid byte at line {line}, column {column}"),
        )
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn devices_fifos_and_directories_are_refused_unread() {
        let e = read_regular(Path::new("/dev/zero"), 10).unwrap_err();
        assert!(e.to_string().contains("not a regular file"), "{e}");
        let dir = tempfile::tempdir().unwrap();
        let e = read_regular(dir.path(), 10).unwrap_err();
        assert!(e.to_string().contains("not a regular file"), "{e}");
    }

    #[test]
    fn size_limit_and_utf8() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("f");
        std::fs::write(&p, b"abcdef").unwrap();
        assert_eq!(read_regular(&p, 6).unwrap(), b"abcdef");
        let e = read_regular(&p, 5).unwrap_err();
        assert!(e.to_string().contains("limit of 5 bytes"), "{e}");
        // The bad byte 0xff is the 3rd character of line 2.
        std::fs::write(&p, b"ab\ncd\xffe").unwrap();
        let e = read_text(&p, 100).unwrap_err();
        assert!(e.to_string().contains("line 2, column 3"), "{e}");
    }

    #[test]
    fn check_names_the_limit() {
        assert!(check("x", 5, 5).is_ok());
        assert_eq!(check("x", 6, 5).unwrap_err(), "x: 6 exceeds the limit of 5");
    }
}
