//! A recorded trace of poses replayed as a [`PoseSource`]: dry runs of the host loop
//! without a camera, and the replay of a session's poses. The file is JSON lines in the
//! [`crate::pose_json`] schema, in time order; a bad line is an error naming the file and
//! line when the trace is opened, not halfway through an episode.

use crate::pose_source::{PoseSource, Received, SourceStats};
use crate::{LiveError, Pose, pose_json};
use std::path::Path;
use std::time::{Duration, Instant};

/// The trace and where the replay stands.
pub struct TraceSource {
    poses: Vec<Pose>,
    next: usize,
    /// Trace seconds per wall-clock second (1 = real time).
    speed: f64,
    started: Option<Instant>,
    stats: SourceStats,
}

impl TraceSource {
    /// Reads a trace file; `speed` trace seconds pass per wall-clock second.
    pub fn open(path: &Path, speed: f64) -> Result<Self, LiveError> {
        let name = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|e| LiveError::io(name.clone(), e))?;
        Self::parse(&text, &name, speed)
    }

    /// Parses trace text; `origin` names it in errors.
    pub fn parse(text: &str, origin: &str, speed: f64) -> Result<Self, LiveError> {
        if !(speed.is_finite() && speed > 0.0) {
            return Err(LiveError::malformed(
                "pose trace",
                format!("{origin}: speed {speed} must be above 0"),
            ));
        }
        let mut poses = Vec::new();
        for (k, line) in text
            .lines()
            .enumerate()
            .filter(|(_, l)| !l.trim().is_empty())
        {
            let pose = pose_json::decode_line(line).map_err(|e| {
                LiveError::malformed("pose trace", format!("{origin}:{}: {e}", k + 1))
            })?;
            if poses.last().is_some_and(|p: &Pose| pose.t_s < p.t_s) {
                return Err(LiveError::malformed(
                    "pose trace",
                    format!("{origin}:{}: t = {} goes back in time", k + 1, pose.t_s),
                ));
            }
            poses.push(pose);
        }
        Ok(Self {
            poses,
            next: 0,
            speed,
            started: None,
            stats: SourceStats::default(),
        })
    }

    /// The poses up to trace time `t_s` (measured from the first pose) not yet given,
    /// each captured when it arrived (a replay has no other capture time).
    pub fn until(&mut self, t_s: f64, arrived: Instant) -> Vec<Received> {
        let t0 = self.poses.first().map_or(0.0, |p| p.t_s);
        let start = self.next;
        while self.next < self.poses.len() && self.poses[self.next].t_s - t0 <= t_s {
            self.next += 1;
        }
        self.stats.datagrams += (self.next - start) as u64;
        self.poses[start..self.next]
            .iter()
            .map(|&pose| Received::at_arrival(pose, arrived))
            .collect()
    }

    /// Whether every pose has been given.
    pub fn finished(&self) -> bool {
        self.next == self.poses.len()
    }
}

impl PoseSource for TraceSource {
    /// The replay clock starts at the first poll.
    fn poll(&mut self, wait: Duration) -> Result<Vec<Received>, LiveError> {
        let started = *self.started.get_or_insert_with(Instant::now);
        let deadline = Instant::now() + wait;
        loop {
            let now = Instant::now();
            let got = self.until(now.duration_since(started).as_secs_f64() * self.speed, now);
            if !got.is_empty() || now >= deadline || self.finished() {
                return Ok(got);
            }
            std::thread::sleep((deadline - now).min(Duration::from_millis(5)));
        }
    }

    fn stats(&self) -> &SourceStats {
        &self.stats
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const TRACE: &str = "\
{\"t\":10.0,\"id\":1,\"x_cm\":1,\"y_cm\":1,\"heading_rad\":0,\"quality\":\"good\"}
{\"t\":10.0,\"id\":0,\"x_cm\":5,\"y_cm\":5,\"heading_rad\":0,\"quality\":\"good\"}

{\"t\":10.5,\"id\":1,\"x_cm\":2,\"y_cm\":1,\"heading_rad\":0,\"quality\":\"good\"}
{\"t\":11.0,\"id\":1,\"x_cm\":3,\"y_cm\":1,\"heading_rad\":0,\"quality\":\"poor\"}
";

    #[test]
    fn poses_come_out_by_trace_time_from_the_first() {
        let mut t = TraceSource::parse(TRACE, "trace.jsonl", 1.0).unwrap();
        let now = Instant::now();
        // t = 0 is trace time 10.0: the first two poses.
        assert_eq!(t.until(0.0, now).len(), 2);
        assert!(t.until(0.4, now).is_empty());
        let got = t.until(0.5, now);
        assert_eq!(got.iter().map(|r| r.pose.x_cm).collect::<Vec<_>>(), [2.0]);
        assert!(!t.finished());
        assert_eq!(t.until(5.0, now).len(), 1);
        assert!(t.finished());
        assert_eq!(t.stats().datagrams, 4);
    }

    #[test]
    fn a_fast_replay_through_poll_gives_every_pose_once() {
        // 1000 trace seconds per second: the whole second of trace in about a millisecond.
        let mut t = TraceSource::parse(TRACE, "trace.jsonl", 1000.0).unwrap();
        let mut got = Vec::new();
        while !t.finished() {
            got.extend(t.poll(Duration::from_millis(50)).unwrap());
        }
        assert_eq!(got.len(), 4);
        assert!(t.poll(Duration::ZERO).unwrap().is_empty());
    }

    #[test]
    fn bad_traces_name_the_file_and_line() {
        let bad = TRACE.replace("\"x_cm\":2", "\"x\":2");
        let err = TraceSource::parse(&bad, "trace.jsonl", 1.0)
            .err()
            .unwrap()
            .to_string();
        assert!(
            err.starts_with("pose trace: trace.jsonl:4: pose JSON:"),
            "{err}"
        );
        let backwards = TRACE.replace("\"t\":11.0", "\"t\":9.0");
        let err = TraceSource::parse(&backwards, "trace.jsonl", 1.0)
            .err()
            .unwrap()
            .to_string();
        assert!(
            err.contains("trace.jsonl:5: t = 9 goes back in time"),
            "{err}"
        );
        assert!(TraceSource::parse(TRACE, "t", 0.0).is_err());
        let missing = TraceSource::open(Path::new("/no/such/trace.jsonl"), 1.0)
            .err()
            .unwrap()
            .to_string();
        assert!(missing.starts_with("/no/such/trace.jsonl:"), "{missing}");
    }
}
