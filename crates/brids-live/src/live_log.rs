//! The live log: one JSON object per line for every command sent, every pose used,
//! every decision and every safety stop, for later analysis. Lines are written whole
//! by a writer thread ([`crate::log_writer`]) and flushed to the system as soon as
//! none wait, so a killed host loses at most the lines of the last milliseconds.
//!
//! Every line has `t_s` (seconds since the host loop started) and `kind`:
//!
//! - `command`: `robot` (index), `command` (what was asked of the driver, for any
//!   link: `speeds L R` in requested steps/s, `stop`, `pump on|off`), `ok`, and
//!   `error` when not ok;
//! - `pose`: `marker_id`, `x_cm`, `y_cm`, `heading_rad`, `quality`;
//! - `decision`: `iteration`, `actions` (one per robot), `targets_cm` ([x, y] per robot),
//!   `clamped` (per robot: the chosen point was infeasible and replaced);
//! - `stop`: `reason`, an object whose `rule` is one of `stale_tracking` (with `who`
//!   and `age_s`), `off_platform` (`robot`, `at`), `too_close_to_beetle` (`robot`,
//!   `distance_cm`), `silent_link` (`robot`, `silent_s`), `link_failed` (`robot`),
//!   `operator`, `signal`;
//! - `reconnect`: `robot`, `attempt` (1-based), `ok`, `detail` (the version text
//!   after a resync, or why the attempt failed);
//! - `link_down`: `robot`, `detail` (a link that failed while paused: the command's
//!   error or the silence; it is reconnected at resume);
//! - `halt`: `cause` (why: an abort, an error or a panic on the control path, a pause,
//!   the world's end), `took_ms`, `robots` (per robot: `robot`, `stop_ok`,
//!   `pump_off_ok`, `answered`): every robot sent stop and pump off by the halt guard.

use crate::log_writer::{FileTarget, Writer};
use crate::safety::StopReason;
use crate::{LiveError, Pose, Quality};
use serde::Serialize;
use std::fs::OpenOptions;
use std::io::Write;
use std::path::Path;

/// One line of the log.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Record {
    /// A command to a robot and its outcome.
    Command {
        /// When, s.
        t_s: f64,
        /// The robot's index.
        robot: usize,
        /// What was sent.
        command: String,
        /// Acknowledged.
        ok: bool,
        /// Why not.
        #[serde(skip_serializing_if = "Option::is_none")]
        error: Option<String>,
    },
    /// A pose the host used.
    Pose {
        /// When it arrived, s.
        t_s: f64,
        /// The marker.
        marker_id: u32,
        /// Position, cm.
        x_cm: f64,
        /// Position, cm.
        y_cm: f64,
        /// Heading, rad.
        heading_rad: f64,
        /// Its quality.
        quality: Quality,
    },
    /// The actor's choice for one iteration.
    Decision {
        /// When, s.
        t_s: f64,
        /// The iteration.
        iteration: u32,
        /// One action per robot.
        actions: Vec<usize>,
        /// Where each robot was sent, cm.
        targets_cm: Vec<[f64; 2]>,
        /// Whether each point was replaced.
        clamped: Vec<bool>,
    },
    /// A robot's link failed while the episode was paused (a command that failed, or
    /// a silence longer than `link_silent_ms`): nothing stops (everything is stopped
    /// already), the link is reconnected at resume.
    LinkDown {
        /// When, s.
        t_s: f64,
        /// The robot's index.
        robot: usize,
        /// What failed: the command's error, or the silence.
        detail: String,
    },
    /// One attempt to reopen and resynchronise a robot's failed link (at a reset, or at
    /// the operator's resume after a pause).
    Reconnect {
        /// When, s.
        t_s: f64,
        /// The robot's index.
        robot: usize,
        /// The attempt, 1-based.
        attempt: u32,
        /// The link is back and resynchronised.
        ok: bool,
        /// The robot's version text when ok, else why not.
        detail: String,
    },
    /// Every robot sent stop and pump off by the halt guard (docs/LIVE.md, "Halt by
    /// construction"): at an abort, an error or a panic on the control path, a pause,
    /// the world's end. Written after the halt, and only if the log still can be.
    Halt {
        /// When the halt ended, s.
        t_s: f64,
        /// Why it halted.
        cause: String,
        /// How long the halt took, from its start until every link answered or its
        /// wait ran out, ms.
        took_ms: f64,
        /// Each robot's outcome.
        robots: Vec<RobotHaltRecord>,
    },
    /// The motion check before the first episode (docs/LIVE.md, "The motion check"):
    /// every robot's figures and what was found wrong (empty: passed).
    MotionCheck {
        /// When it ended, s.
        t_s: f64,
        /// Per robot, rig order.
        robots: Vec<crate::motion_check::RobotMotion>,
        /// What is wrong, in words.
        findings: Vec<String>,
    },
    /// A travelling robot driven for `driven_s` that did not move
    /// (`world::NOT_MOVING_S`): stopped where it is for the rest of the iteration's
    /// travel.
    Stuck {
        /// When, s.
        t_s: f64,
        /// The robot's index.
        robot: usize,
        /// How long it was driven without moving, experiment s.
        driven_s: f64,
        /// How far it moved meanwhile, cm.
        moved_cm: f64,
        /// How far it turned meanwhile, degrees.
        turned_deg: f64,
    },
    /// A control period that came more than one period after its tick
    /// ([`crate::lateness`]): the robots drove on unwatched meanwhile.
    Late {
        /// When, s.
        t_s: f64,
        /// How long after its tick, experiment s.
        late_s: f64,
        /// The control period, experiment s.
        period_s: f64,
    },
    /// Everything stopped.
    Stop {
        /// When, s.
        t_s: f64,
        /// Why.
        reason: StopReason,
    },
    /// The log's last line was torn when this invocation opened it (a crash in the
    /// middle of a write) and was cut: the first record of the invocation that found
    /// it. Nothing of the torn line is used.
    TornTail {
        /// When, s (0: before the first period).
        t_s: f64,
        /// Bytes cut from the end of the file.
        cut_bytes: u64,
    },
}

/// Cuts the file at `path` after its last newline when it does not end in one (a torn
/// last line); the bytes cut, or `None` when there was nothing to cut (no file, an
/// empty one, or one ending in a newline). Reads backwards in blocks, so a long log
/// is not read whole.
pub fn cut_torn_tail(path: &Path) -> std::io::Result<Option<u64>> {
    use std::io::{Read, Seek, SeekFrom};
    let mut f = match OpenOptions::new().read(true).write(true).open(path) {
        Ok(f) => f,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
        Err(e) => return Err(e),
    };
    let len = f.metadata()?.len();
    let mut end = len;
    let mut block = vec![0u8; 64 * 1024];
    while end > 0 {
        let start = end.saturating_sub(block.len() as u64);
        let part = &mut block[..(end - start) as usize];
        f.seek(SeekFrom::Start(start))?;
        f.read_exact(part)?;
        if let Some(i) = part.iter().rposition(|b| *b == b'\n') {
            end = start + i as u64 + 1;
            break;
        }
        end = start;
    }
    if end == len {
        return Ok(None);
    }
    f.set_len(end)?;
    f.sync_all()?;
    Ok(Some(len - end))
}

/// One robot's part of a `halt` record.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RobotHaltRecord {
    /// The robot's index.
    pub robot: usize,
    /// The stop was acknowledged.
    pub stop_ok: bool,
    /// The pump off was acknowledged.
    pub pump_off_ok: bool,
    /// The link finished the halt within its wait (false: dead or stuck).
    pub answered: bool,
}

impl Record {
    /// The pose record of a pose that arrived at `t_s`.
    pub fn pose(t_s: f64, p: &Pose) -> Record {
        Record::Pose {
            t_s,
            marker_id: p.marker_id,
            x_cm: p.x_cm,
            y_cm: p.y_cm,
            heading_rad: p.heading_rad,
            quality: p.quality,
        }
    }
}

/// The writer: lines go to a writer thread ([`crate::log_writer`]), so a slow or full
/// disk never holds up the control loop; a record fails with the thread's first
/// error (a full disk, the file removed), and every record handed over before it is
/// in the file.
pub struct LiveLog {
    writer: Writer,
    name: String,
}

impl LiveLog {
    /// A log writing to `out`; `name` (the file) names it in errors.
    pub fn new(out: impl Write + Send + 'static, name: impl Into<String>) -> Self {
        let name = name.into();
        // Spawning a thread fails only when the system is out of threads.
        let writer = Writer::spawn(&name, Box::new(out), None).expect("a log writer thread");
        Self { writer, name }
    }

    /// A log appending to the file at `path` (created if missing), synced to the disk
    /// every second and after every `stop` and `halt` record, its path checked to
    /// still lead to it; `name` names it in errors.
    /// A torn last line (a crash in the middle of a write) is cut first and recorded
    /// as the new invocation's first record ([`Record::TornTail`]).
    pub fn append_to(path: &Path, name: impl Into<String>) -> Result<Self, LiveError> {
        let name = name.into();
        let io = |e| LiveError::io(path.display().to_string(), e);
        let cut = cut_torn_tail(path).map_err(io)?;
        let file = OpenOptions::new()
            .create(true)
            .append(true)
            .open(path)
            .map_err(io)?;
        let target = FileTarget {
            file: file.try_clone().map_err(io)?,
            path: path.to_path_buf(),
        };
        let writer = Writer::spawn(&name, Box::new(file), Some(target))?;
        let mut log = Self { writer, name };
        if let Some(cut_bytes) = cut {
            log.record(&Record::TornTail {
                t_s: 0.0,
                cut_bytes,
            })?;
        }
        Ok(log)
    }

    /// Hands one line to the writer thread; the thread's error if it failed.
    pub fn record(&mut self, record: &Record) -> Result<(), LiveError> {
        let mut line =
            serde_json::to_vec(record).map_err(|e| LiveError::io(self.name.clone(), e.into()))?;
        line.push(b'\n');
        let sync = matches!(record, Record::Stop { .. } | Record::Halt { .. });
        self.writer
            .send(line, sync)
            .map_err(|e| LiveError::io(self.name.clone(), std::io::Error::other(e)))
    }

    /// Waits (at most `limit`) until every record handed over is written and flushed
    /// to the system; whether they all were.
    pub fn drain(&self, limit: std::time::Duration) -> bool {
        self.writer.drain(limit)
    }

    /// The writer thread's first error (a write failed: a full disk; the file or its
    /// directory removed) and the instant the thread found it, if any: the next
    /// [`LiveLog::record`] fails with it, and the live world checks it every
    /// `world::GUARD_EVERY` (a failed log halts the robots then, not at the next
    /// record).
    pub fn failure(&self) -> Option<(String, std::time::Instant)> {
        self.writer.failed_at()
    }

    /// The error the next [`LiveLog::record`] would fail with, if the writer thread
    /// has failed.
    pub fn check(&self) -> Result<(), LiveError> {
        match self.writer.failure() {
            Some(e) => Err(LiveError::io(self.name.clone(), std::io::Error::other(e))),
            None => Ok(()),
        }
    }

    /// How far its writer thread is, for [`crate::halt::HaltHandle::drain_log`].
    pub(crate) fn progress(&self) -> crate::log_writer::Progress {
        self.writer.progress()
    }

    /// Waits (at most 2 s) for every line to be written; the underlying writer, if
    /// the thread gave it back.
    pub fn close(mut self) -> Option<Box<dyn Write + Send>> {
        self.writer.close()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::safety::Tracked;
    use serde_json::{Value, json};

    #[test]
    fn each_record_is_one_line_in_the_documented_shape() {
        let buf = Buffer::default();
        let mut log = LiveLog::new(buf.clone(), "live.jsonl");
        let pose = Pose {
            t_s: 9.0,
            marker_id: 2,
            x_cm: 1.5,
            y_cm: 2.5,
            heading_rad: 0.25,
            quality: Quality::Good,
        };
        let records = [
            Record::Command {
                t_s: 0.5,
                robot: 0,
                command: "D,100,100".into(),
                ok: true,
                error: None,
            },
            Record::Command {
                t_s: 0.6,
                robot: 1,
                command: "S".into(),
                ok: false,
                error: Some("timeout".into()),
            },
            Record::pose(0.7, &pose),
            Record::Decision {
                t_s: 0.8,
                iteration: 3,
                actions: vec![4, 7],
                targets_cm: vec![[1.0, 2.0], [3.0, 4.0]],
                clamped: vec![false, true],
            },
            Record::Stop {
                t_s: 0.9,
                reason: StopReason::StaleTracking {
                    who: Tracked::Beetle,
                    age_s: 0.35,
                },
            },
            Record::Stop {
                t_s: 1.0,
                reason: StopReason::Operator,
            },
        ];
        for r in &records {
            log.record(r).unwrap();
        }
        assert!(log.close().is_some(), "the thread wrote everything");
        let text = String::from_utf8(buf.0.lock().unwrap().clone()).unwrap();
        let lines: Vec<Value> = text
            .lines()
            .map(|l| serde_json::from_str(l).unwrap())
            .collect();
        assert_eq!(lines.len(), 6);
        assert_eq!(
            lines[0],
            json!({"kind": "command", "t_s": 0.5, "robot": 0, "command": "D,100,100", "ok": true})
        );
        assert_eq!(lines[1]["error"], "timeout");
        assert_eq!(
            lines[2],
            json!({"kind": "pose", "t_s": 0.7, "marker_id": 2, "x_cm": 1.5, "y_cm": 2.5, "heading_rad": 0.25, "quality": "good"})
        );
        assert_eq!(lines[3]["targets_cm"], json!([[1.0, 2.0], [3.0, 4.0]]));
        assert_eq!(
            lines[4]["reason"],
            json!({"rule": "stale_tracking", "who": "beetle", "age_s": 0.35})
        );
        assert_eq!(lines[5]["reason"], json!({"rule": "operator"}));
    }

    /// A writer that always fails.
    struct Full;
    impl Write for Full {
        fn write(&mut self, _: &[u8]) -> std::io::Result<usize> {
            Err(std::io::Error::other("disk full"))
        }
        fn flush(&mut self) -> std::io::Result<()> {
            Ok(())
        }
    }

    /// A writer into memory the test keeps a handle on.
    #[derive(Clone, Default)]
    struct Buffer(std::sync::Arc<std::sync::Mutex<Vec<u8>>>);
    impl Write for Buffer {
        fn write(&mut self, b: &[u8]) -> std::io::Result<usize> {
            self.0.lock().unwrap().extend_from_slice(b);
            Ok(b.len())
        }
        fn flush(&mut self) -> std::io::Result<()> {
            Ok(())
        }
    }

    #[test]
    fn a_failing_writer_is_an_error_naming_the_log() {
        let mut log = LiveLog::new(Full, "live.jsonl");
        let stop = Record::Stop {
            t_s: 0.0,
            reason: StopReason::Signal,
        };
        // The first record is handed over; the thread's failure comes back with a
        // later one (within the 5 s bound of this loop; it takes a millisecond).
        let end = std::time::Instant::now() + std::time::Duration::from_secs(5);
        let err = loop {
            match log.record(&stop) {
                Err(e) => break e,
                Ok(()) if std::time::Instant::now() < end => {
                    std::thread::sleep(std::time::Duration::from_millis(1))
                }
                Ok(()) => panic!("the failure never came back"),
            }
        };
        assert_eq!(err.to_string(), "live.jsonl: disk full");
    }

    #[test]
    fn a_torn_last_line_is_cut_and_recorded_when_the_log_is_opened_again() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("live.jsonl");
        // Two whole records, then a crash 17 bytes into the third.
        let whole = "{\"kind\":\"stop\",\"t_s\":1.0}\n{\"kind\":\"stop\",\"t_s\":2.0}\n";
        std::fs::write(&path, format!("{whole}{{\"kind\":\"pose\",\"t")).unwrap();
        let log = LiveLog::append_to(&path, "live.jsonl").unwrap();
        assert!(log.drain(std::time::Duration::from_secs(5)));
        drop(log.close());
        let text = std::fs::read_to_string(&path).unwrap();
        assert!(text.starts_with(whole), "{text}");
        assert_eq!(
            &text[whole.len()..],
            "{\"kind\":\"torn_tail\",\"t_s\":0.0,\"cut_bytes\":17}\n"
        );
        // Whole lines: nothing to cut. No newline at all (`{"kind"`, 7 bytes): all of
        // it is torn.
        assert_eq!(cut_torn_tail(&path).unwrap(), None);
        assert_eq!(cut_torn_tail(&dir.path().join("none")).unwrap(), None);
        std::fs::write(&path, "{\"kind\"").unwrap();
        assert_eq!(cut_torn_tail(&path).unwrap(), Some(7));
        assert_eq!(std::fs::read(&path).unwrap(), b"");
        // A newline further back than one block is found.
        let long = format!("{{}}\n{}", "x".repeat(70_000));
        std::fs::write(&path, &long).unwrap();
        assert_eq!(cut_torn_tail(&path).unwrap(), Some(70_000));
        assert_eq!(std::fs::read_to_string(&path).unwrap(), "{}\n");
    }

    #[test]
    fn a_removed_log_file_is_an_error_and_what_came_before_is_kept() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("live.jsonl");
        let mut log = LiveLog::append_to(&path, "live.jsonl").unwrap();
        let stop = Record::Stop {
            t_s: 1.0,
            reason: StopReason::Operator,
        };
        log.record(&stop).unwrap();
        // A stop is synced at once: it is in the file before the file goes.
        let end = std::time::Instant::now() + std::time::Duration::from_secs(5);
        while std::fs::read_to_string(&path)
            .unwrap_or_default()
            .is_empty()
        {
            assert!(std::time::Instant::now() < end, "never written");
            std::thread::sleep(std::time::Duration::from_millis(1));
        }
        let kept = std::fs::read_to_string(&path).unwrap();
        assert_eq!(
            kept,
            "{\"kind\":\"stop\",\"t_s\":1.0,\"reason\":{\"rule\":\"operator\"}}\n"
        );
        std::fs::remove_file(&path).unwrap();
        let err = loop {
            match log.record(&stop) {
                Err(e) => break e,
                Ok(()) if std::time::Instant::now() < end => {
                    std::thread::sleep(std::time::Duration::from_millis(5))
                }
                Ok(()) => panic!("the removal was never noticed"),
            }
        };
        assert!(err.to_string().contains("was removed"), "{err}");
    }
}
