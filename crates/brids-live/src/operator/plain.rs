//! The plain console (`--plain`): one `key=value` line per event or change, for logs
//! and ssh; commands read as lines from any reader on a background thread.
//!
//! Every line starts `t_s=SECONDS kind=KIND`; values are bare tokens or double-quoted
//! strings (docs/LIVE.md, "Operator console", lists every kind and field).

use super::command::{HELP, Input, parse_line};
use super::event::ConsoleEvent;
use super::text::{join_fields, num, outcome_fields, safety_name, stop_fields};
use super::view::{ConsoleView, RobotStatus, Seen};
use super::{Console, OperatorCommand};
use crate::{LiveError, Quality};
use std::io::{BufRead, ErrorKind, Write};
use std::sync::mpsc::{Receiver, RecvTimeoutError, Sender, channel};
use std::time::{Duration, Instant};

/// What the reader thread hands over.
enum Read {
    /// One line, lossily decoded, without its end.
    Line(String),
    /// End of input, or the read error that ended it.
    Closed(Option<String>),
}

/// The part of a view whose change is worth a status line (not ages or positions,
/// which change every period).
#[derive(Debug, Clone, PartialEq)]
struct Key {
    episode: (u32, u32),
    beetle: usize,
    iteration: u32,
    phase: super::Phase,
    safety: String,
    tracker_stale: bool,
    robots: Vec<(bool, bool, bool, bool)>,
}

impl Key {
    fn of(v: &ConsoleView) -> Self {
        Key {
            episode: (v.episode.index, v.episode.of),
            beetle: v.beetle,
            iteration: v.iteration,
            phase: v.phase,
            safety: v.stop_reason().map_or_else(
                || safety_name(v.safety).to_string(),
                |r| super::text::rule_name(&r).to_string(),
            ),
            tracker_stale: v.tracker.stale,
            robots: v
                .robots
                .iter()
                .map(|r| {
                    (
                        r.pose.is_none_or(|p| p.stale),
                        r.link.failures_in_a_row > 0,
                        r.pumping,
                        r.target.is_some(),
                    )
                })
                .collect(),
        }
    }
}

/// The plain console, writing to `W`.
pub struct PlainConsole<W: Write> {
    out: W,
    input: Receiver<Read>,
    closed: bool,
    every_period: bool,
    last: Option<Key>,
    last_t_s: f64,
}

impl<W: Write> PlainConsole<W> {
    /// A console printing to `out` and reading commands from `input` on a thread of
    /// its own (which ends at the input's end, or when the console is dropped and
    /// another line arrives).
    pub fn new<R: BufRead + Send + 'static>(input: R, out: W) -> Result<Self, LiveError> {
        let (tx, rx) = channel();
        std::thread::Builder::new()
            .name("console-input".into())
            .spawn(move || read_lines(input, tx))
            .map_err(|e| LiveError::io("console input thread", e))?;
        Ok(Self {
            out,
            input: rx,
            closed: false,
            every_period: false,
            last: None,
            last_t_s: 0.0,
        })
    }

    /// Print a status line at every [`Console::show`], not only when something
    /// worth a line changed (default: only on change).
    pub fn every_period(mut self, yes: bool) -> Self {
        self.every_period = yes;
        self
    }

    /// The writer.
    pub fn into_inner(self) -> W {
        self.out
    }

    fn line<K: AsRef<str>>(
        &mut self,
        t_s: f64,
        kind: &str,
        fields: &[(K, String)],
    ) -> Result<(), LiveError> {
        let mut text = format!("t_s={t_s:.3} kind={kind}");
        if !fields.is_empty() {
            text.push(' ');
            text.push_str(&join_fields(fields));
        }
        text.push('\n');
        self.out
            .write_all(text.as_bytes())
            .and_then(|()| self.out.flush())
            .map_err(|e| LiveError::io("console output", e))
    }

    /// Handles one line read; a command is returned, anything else answered.
    fn take(&mut self, line: &str) -> Result<Option<OperatorCommand>, LiveError> {
        let t = self.last_t_s;
        match parse_line(line) {
            Ok(Input::Command(c)) => Ok(Some(c)),
            Ok(Input::Help) => {
                for h in HELP {
                    self.line(t, "help", &[("text", h.to_string())])?;
                }
                Ok(None)
            }
            Err(error) => {
                let fields = [("input", line.trim().to_string()), ("error", error)];
                self.line(t, "unknown_input", &fields)?;
                Ok(None)
            }
        }
    }
}

fn read_lines<R: BufRead>(mut input: R, tx: Sender<Read>) {
    loop {
        let mut buf = Vec::new();
        let read = match input.read_until(b'\n', &mut buf) {
            Ok(0) => Read::Closed(None),
            Ok(_) => Read::Line(String::from_utf8_lossy(&buf).into_owned()),
            Err(e) if e.kind() == ErrorKind::Interrupted => continue,
            Err(e) => Read::Closed(Some(e.to_string())),
        };
        let last = matches!(read, Read::Closed(_));
        if tx.send(read).is_err() || last {
            return;
        }
    }
}

impl<W: Write + Send> Console for PlainConsole<W> {
    fn show(&mut self, view: &ConsoleView) -> Result<(), LiveError> {
        self.last_t_s = view.t_s;
        let key = Key::of(view);
        if !self.every_period && self.last.as_ref() == Some(&key) {
            return Ok(());
        }
        self.last = Some(key);
        self.line(view.t_s, "status", &status_fields(view))
    }

    fn event(&mut self, t_s: f64, event: &ConsoleEvent) -> Result<(), LiveError> {
        self.last_t_s = t_s;
        let (kind, fields) = event_fields(event);
        self.line(t_s, kind, &fields)
    }

    fn poll(&mut self, timeout: Duration) -> Result<Option<OperatorCommand>, LiveError> {
        let deadline = Instant::now() + timeout;
        while !self.closed {
            let left = deadline.saturating_duration_since(Instant::now());
            match self.input.recv_timeout(left) {
                Ok(Read::Line(line)) => {
                    if let Some(c) = self.take(&line)? {
                        return Ok(Some(c));
                    }
                }
                Ok(Read::Closed(error)) => {
                    self.closed = true;
                    let fields: Vec<_> = error.into_iter().map(|e| ("error", e)).collect();
                    self.line(self.last_t_s, "input_closed", &fields)?;
                }
                Err(RecvTimeoutError::Timeout) => return Ok(None),
                Err(RecvTimeoutError::Disconnected) => self.closed = true,
            }
        }
        std::thread::sleep(deadline.saturating_duration_since(Instant::now()));
        Ok(None)
    }
}

/// `x,y,heading_deg,quality,age_s`; the quality reads `stale` when the pose is older
/// than the rig allows.
fn pose_value(seen: Option<&Seen>) -> String {
    let Some(s) = seen else {
        return "-".to_string();
    };
    let quality = match (s.stale, s.pose.quality) {
        (true, _) => "stale",
        (false, Quality::Good) => "good",
        (false, Quality::Poor) => "poor",
        (false, Quality::Lost) => "lost",
    };
    format!(
        "{:.1},{:.1},{:.0},{quality},{:.2}",
        s.pose.x_cm,
        s.pose.y_cm,
        s.pose.heading_rad.to_degrees(),
        s.age_s
    )
}

fn robot_fields(r: &RobotStatus, out: &mut Vec<(String, String)>) {
    let key = |what: &str| format!("r{}_{what}", r.id);
    out.push((key("pose"), pose_value(r.pose.as_ref())));
    let target = r.target.map_or("-".to_string(), |t| {
        let clamped = if t.clamped { ",clamped" } else { "" };
        format!("{:.1},{:.1}{clamped}", t.point.x, t.point.y)
    });
    out.push((key("target"), target));
    let learner = r.learner.map_or("-".to_string(), |l| {
        let how = match l.explored {
            Some(true) => ",explore",
            Some(false) => ",greedy",
            None => "",
        };
        format!("{},{}{how}", l.state, l.action)
    });
    out.push((key("learner"), learner));
    out.push((key("q"), num(r.learner.and_then(|l| l.q), 3)));
    out.push((key("pump"), if r.pumping { "on" } else { "off" }.into()));
    let link = format!(
        "{},{}",
        num(r.link.last_reply_age_s, 2),
        r.link.failures_in_a_row
    );
    out.push((key("link"), link));
    let battery = r.link.battery.map_or("-".to_string(), |b| match b.percent {
        Some(p) => format!("{p}%"),
        None => format!("raw{}", b.raw),
    });
    out.push((key("battery"), battery));
}

fn status_fields(v: &ConsoleView) -> Vec<(String, String)> {
    let iteration = match v.max_iterations {
        Some(m) => format!("{}/{m}", v.iteration),
        None => v.iteration.to_string(),
    };
    let mut f = vec![
        ("experiment", v.experiment.clone()),
        ("episode", format!("{}/{}", v.episode.index, v.episode.of)),
        ("beetle", (v.beetle + 1).to_string()),
        ("iteration", iteration),
        ("phase", v.phase.name().to_string()),
        ("safety", safety_name(v.safety).to_string()),
    ];
    if let Some(r) = v.stop_reason() {
        f.extend(stop_fields(&r));
    }
    let mut f: Vec<(String, String)> = f.into_iter().map(|(k, v)| (k.to_string(), v)).collect();
    let more = [
        ("epsilon", num(v.epsilon, 3)),
        ("alpha", num(v.alpha, 3)),
        ("reward", num(v.last_reward, 3)),
        (
            "tracker",
            if v.tracker.stale { "stale" } else { "ok" }.into(),
        ),
        ("fps", format!("{:.1}", v.tracker.fps)),
        ("malformed", v.tracker.malformed.to_string()),
        ("dropped", v.tracker.dropped.to_string()),
        ("beetle_pose", pose_value(v.beetle_pose.as_ref())),
    ];
    f.extend(more.into_iter().map(|(k, v)| (k.to_string(), v)));
    for r in &v.robots {
        robot_fields(r, &mut f);
    }
    f
}

fn event_fields(event: &ConsoleEvent) -> (&'static str, Vec<(&'static str, String)>) {
    match event {
        ConsoleEvent::EpisodeStarted {
            episode,
            of,
            beetle,
        } => (
            "episode_started",
            vec![
                ("episode", episode.to_string()),
                ("of", of.to_string()),
                ("beetle", (beetle + 1).to_string()),
            ],
        ),
        ConsoleEvent::EpisodeEnded {
            episode,
            outcome,
            iterations,
        } => {
            let mut f = vec![("episode", episode.to_string())];
            f.extend(outcome_fields(outcome));
            f.push(("iterations", iterations.to_string()));
            ("episode_ended", f)
        }
        ConsoleEvent::PlaceBeetle { beetle } => (
            "place_beetle",
            vec![
                ("beetle", (beetle + 1).to_string()),
                ("hint", format!("place beetle {}, then type n", beetle + 1)),
            ],
        ),
        ConsoleEvent::Stopped(r) => ("stopped", stop_fields(r)),
        ConsoleEvent::Rearmed => ("rearmed", vec![]),
        ConsoleEvent::Accepted(c) => ("accepted", command_fields(c)),
        ConsoleEvent::Refused { command, why } => {
            let mut f = command_fields(command);
            f.push(("why", why.clone()));
            ("refused", f)
        }
        ConsoleEvent::Note { level, text } => (
            "note",
            vec![("level", level.name().into()), ("text", text.clone())],
        ),
    }
}

fn command_fields(c: &OperatorCommand) -> Vec<(&'static str, String)> {
    let mut f = vec![("command", c.name().to_string())];
    if let OperatorCommand::AbortEpisode(r) = c {
        f.push(("reason", r.name().to_string()));
        if let super::AbortReason::Other(text) = r {
            f.push(("text", text.clone()));
        }
    }
    f
}

#[cfg(test)]
mod tests {
    use super::super::sample::{golden, started, view};
    use super::super::{AbortReason, EpisodeOutcome, Level, Phase};
    use super::*;
    use crate::safety::{State, StopReason, Tracked};
    use std::io::Cursor;

    fn console(input: &str) -> PlainConsole<Vec<u8>> {
        PlainConsole::new(Cursor::new(input.as_bytes().to_vec()), Vec::new()).unwrap()
    }

    fn text(c: PlainConsole<Vec<u8>>) -> String {
        String::from_utf8(c.into_inner()).unwrap()
    }

    #[test]
    fn one_line_per_event_and_per_change_matches_the_golden_file() {
        let mut c = console("");
        let mut v = view();
        c.event(10.0, &started()).unwrap();
        c.show(&v).unwrap();
        // Only ages and positions change: no line.
        v.t_s += 0.1;
        v.robots[0].pose.as_mut().unwrap().age_s = 0.02;
        v.robots[0].pose.as_mut().unwrap().pose.x_cm = 41.0;
        c.show(&v).unwrap();
        // The phase changes: a line.
        v.t_s += 0.1;
        v.phase = Phase::Observe;
        v.robots.iter_mut().for_each(|r| r.pumping = false);
        c.show(&v).unwrap();
        let stop = StopReason::StaleTracking {
            who: Tracked::Beetle,
            age_s: 0.35,
        };
        c.event(13.0, &ConsoleEvent::Stopped(stop)).unwrap();
        v.t_s = 13.0;
        v.phase = Phase::Stopped;
        v.safety = State::Stopped {
            reason: stop,
            since_s: 13.0,
        };
        v.beetle_pose.as_mut().unwrap().stale = true;
        c.show(&v).unwrap();
        let other = AbortReason::Other("flipped over".into());
        let events = [
            ConsoleEvent::Accepted(OperatorCommand::AbortEpisode(other.clone())),
            ConsoleEvent::EpisodeEnded {
                episode: 3,
                outcome: EpisodeOutcome::Aborted(other),
                iterations: 7,
            },
            ConsoleEvent::EpisodeEnded {
                episode: 2,
                outcome: EpisodeOutcome::Ended(brids_env::EndReason::Success),
                iterations: 41,
            },
            ConsoleEvent::PlaceBeetle { beetle: 2 },
            ConsoleEvent::Refused {
                command: OperatorCommand::Resume,
                why: "nothing to resume".into(),
            },
            ConsoleEvent::Rearmed,
            ConsoleEvent::Note {
                level: Level::Warning,
                text: "robot2 reconnected; resynchronised".into(),
            },
        ];
        for e in &events {
            c.event(14.0, e).unwrap();
        }
        let out = text(c);
        // 7 events + 1 start + 1 stop, 3 status lines (the unchanged view printed none).
        assert_eq!(out.lines().count(), 12);
        assert_eq!(out.lines().filter(|l| l.contains("kind=status")).count(), 3);
        golden("plain.txt", &out);
    }

    #[test]
    fn every_period_prints_a_status_line_at_every_show() {
        let mut c = console("").every_period(true);
        let v = view();
        for _ in 0..3 {
            c.show(&v).unwrap();
        }
        assert_eq!(text(c).lines().count(), 3);
    }

    #[test]
    fn command_lines_become_commands_and_the_rest_is_answered() {
        let mut c = console("p\nxyz\n?\na hid\n\nq\n");
        let wait = Duration::from_secs(10);
        let got: Vec<_> = (0..4).map(|_| c.poll(wait).unwrap().unwrap()).collect();
        assert_eq!(
            got,
            [
                OperatorCommand::Pause,
                OperatorCommand::AbortEpisode(AbortReason::BeetleHid),
                OperatorCommand::NextBeetle,
                OperatorCommand::Quit
            ]
        );
        // After the end of input, polls return nothing (at their timeout).
        wait_closed(&mut c);
        assert_eq!(c.poll(Duration::ZERO).unwrap(), None);
        let out = text(c);
        let lines: Vec<&str> = out.lines().collect();
        assert_eq!(
            lines[0],
            r#"t_s=0.000 kind=unknown_input input=xyz error="unknown command \"xyz\"; type ? for help""#
        );
        assert_eq!(
            lines[1],
            r#"t_s=0.000 kind=help text="p: pause (robots stop, pumps off)""#
        );
        assert_eq!(lines.len(), 1 + HELP.len() + 1);
        assert_eq!(lines[lines.len() - 1], "t_s=0.000 kind=input_closed");
    }

    /// Polls until the reader thread's end of input has arrived (bounded: 10 s).
    fn wait_closed<W: Write + Send>(c: &mut PlainConsole<W>) {
        for _ in 0..1000 {
            assert_eq!(c.poll(Duration::from_millis(10)).unwrap(), None);
            if c.closed {
                return;
            }
        }
        panic!("the input never closed");
    }

    /// A reader that fails after its first line.
    struct Broken(bool);
    impl std::io::Read for Broken {
        fn read(&mut self, _: &mut [u8]) -> std::io::Result<usize> {
            Err(std::io::Error::other("unused"))
        }
    }
    impl BufRead for Broken {
        fn fill_buf(&mut self) -> std::io::Result<&[u8]> {
            if self.0 {
                Err(std::io::Error::other("terminal gone"))
            } else {
                Ok(b"s\n")
            }
        }
        fn consume(&mut self, _: usize) {
            self.0 = true;
        }
    }

    #[test]
    fn a_read_error_ends_the_input_with_a_line_naming_it() {
        let mut c = PlainConsole::new(Broken(false), Vec::new()).unwrap();
        let wait = Duration::from_secs(10);
        assert_eq!(c.poll(wait).unwrap(), Some(OperatorCommand::Stop));
        wait_closed(&mut c);
        assert_eq!(
            text(c).trim_end(),
            r#"t_s=0.000 kind=input_closed error="terminal gone""#
        );
    }
}
