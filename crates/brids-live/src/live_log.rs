//! The live log: one JSON object per line for every command sent, every pose used,
//! every decision and every safety stop, for later analysis. Each line is written and
//! flushed whole, so a killed host loses at most the line being written.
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
//!   error or the silence; it is reconnected at resume).

use crate::safety::StopReason;
use crate::{LiveError, Pose, Quality};
use serde::Serialize;
use std::io::Write;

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
    /// Everything stopped.
    Stop {
        /// When, s.
        t_s: f64,
        /// Why.
        reason: StopReason,
    },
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

/// The writer.
pub struct LiveLog<W: Write> {
    out: W,
    name: String,
}

impl<W: Write> LiveLog<W> {
    /// A log writing to `out`; `name` (the file) names it in errors.
    pub fn new(out: W, name: impl Into<String>) -> Self {
        Self {
            out,
            name: name.into(),
        }
    }

    /// Writes and flushes one line.
    pub fn record(&mut self, record: &Record) -> Result<(), LiveError> {
        let mut line =
            serde_json::to_vec(record).map_err(|e| LiveError::io(self.name.clone(), e.into()))?;
        line.push(b'\n');
        self.out
            .write_all(&line)
            .and_then(|()| self.out.flush())
            .map_err(|e| LiveError::io(self.name.clone(), e))
    }

    /// The underlying writer.
    pub fn into_inner(self) -> W {
        self.out
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::safety::Tracked;
    use serde_json::{Value, json};

    #[test]
    fn each_record_is_one_line_in_the_documented_shape() {
        let mut log = LiveLog::new(Vec::new(), "live.jsonl");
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
        let text = String::from_utf8(log.into_inner()).unwrap();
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

    #[test]
    fn a_failing_writer_is_an_error_naming_the_log() {
        let err = LiveLog::new(Full, "live.jsonl").record(&Record::Stop {
            t_s: 0.0,
            reason: StopReason::Signal,
        });
        assert_eq!(err.unwrap_err().to_string(), "live.jsonl: disk full");
    }
}
