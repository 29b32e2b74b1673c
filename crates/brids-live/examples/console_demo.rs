//! A scripted look at the operator console, without robots or a tracker.
//!
//! - `cargo run -p brids-live --example console_demo`: the terminal console for about
//!   ten seconds (three iterations of travel, aim, spray and observe, a stale-tracking
//!   stop, then "place beetle 1"); the keys work (p, r, s, a, n, q).
//! - `-- --plain`: the same as `key=value` lines on stdout, commands read from stdin
//!   (also what runs when stdin or stdout is not a terminal).
//! - `-- --snapshot`: one frame (iteration 2, spraying) as text on a 100 × 33 screen,
//!   the frame docs/LIVE.md shows.

use brids_env::Arena;
use brids_geom::Vec2;
use brids_live::observe::Target;
use brids_live::operator::{
    Console, ConsoleEvent, ConsoleView, EpisodeOutcome, EpisodeProgress, LearnerStatus, LinkStatus,
    OperatorCommand, Phase, RobotStatus, Seen, Subgoal, TrackerStatus, TuiConsole, buffer_text,
    open_console,
};
use brids_live::safety::{State, StopReason, Tracked};
use brids_live::sercom::Battery;
use brids_live::{Pose, Quality};
use ratatui::backend::TestBackend;
use std::error::Error;
use std::time::Duration;

/// The control period, s.
const PERIOD_S: f64 = 0.1;
/// Frames per iteration: 10 travel, 2 aim, 4 spray, 4 observe.
const PER_ITERATION: u32 = 20;
/// Iterations before the scripted stop.
const ITERATIONS: u32 = 3;
/// Frames stopped before the placement request, and frames waiting for it.
const STOPPED_FRAMES: u32 = 10;
const WAITING_FRAMES: u32 = 30;

fn main() -> Result<(), Box<dyn Error>> {
    let arg = std::env::args().nth(1).unwrap_or_default();
    match arg.as_str() {
        "--snapshot" => snapshot(),
        "" | "--plain" => {
            let mut console = open_console(arg == "--plain", Some(Arena::v1()))?;
            run(console.as_mut())
        }
        other => Err(format!("unknown argument {other:?}: use --plain or --snapshot").into()),
    }
}

/// Where the scripted beetle is at iteration `i` (from 0): a walk up and to the right.
fn beetle_at(i: u32) -> (Vec2, f64) {
    let p = Vec2::new(24.0 + 2.0 * f64::from(i), 20.0 + 6.0 * f64::from(i));
    (p, 70f64.to_radians())
}

/// The robots' action points around the beetle at `b` for iteration `i`.
fn targets(i: u32, b: Vec2) -> [Vec2; 2] {
    let spread = 12.0 + 2.0 * f64::from(i % 2);
    [
        b + Vec2::new(-spread, -spread),
        b + Vec2::new(spread, -spread),
    ]
}

fn seen(marker_id: u32, p: Vec2, heading_rad: f64, t_s: f64, stale: bool) -> Seen {
    Seen {
        pose: Pose {
            t_s,
            marker_id,
            x_cm: p.x,
            y_cm: p.y,
            heading_rad,
            quality: Quality::Good,
        },
        age_s: if stale { 0.6 } else { 0.04 },
        stale,
    }
}

/// The view at frame `k` of an iteration-phase frame (k < ITERATIONS × PER_ITERATION).
fn working_view(k: u32) -> ConsoleView {
    let i = k / PER_ITERATION;
    let f = k % PER_ITERATION;
    let phase = match f {
        0..10 => Phase::Travel,
        10..12 => Phase::Aim,
        12..16 => Phase::Spray,
        _ => Phase::Observe,
    };
    let (beetle, heading) = beetle_at(i);
    let from = if i == 0 {
        [Vec2::new(45.0, 10.0), Vec2::new(10.0, 40.0)]
    } else {
        targets(i - 1, beetle_at(i - 1).0)
    };
    let to = targets(i, beetle);
    let travelled = (f64::from(f) / 10.0).min(1.0);
    let t_s = f64::from(k) * PERIOD_S;
    let robots = (0..2)
        .map(|r| {
            let p = from[r] + (to[r] - from[r]) * travelled;
            let facing = (beetle - p).angle();
            robot(
                r as u32 + 1,
                seen(r as u32 + 11, p, facing, t_s, false),
                i,
                to[r],
                phase,
            )
        })
        .collect();
    ConsoleView {
        t_s,
        experiment: "paper-b".into(),
        episode: EpisodeProgress { index: 1, of: 3 },
        beetle: 0,
        iteration: i + 1,
        max_iterations: Some(100),
        phase,
        arena_width_cm: 120.0,
        arena_height_cm: 90.0,
        robots,
        beetle_pose: Some(seen(0, beetle, heading, t_s, false)),
        subgoal: Some(Subgoal {
            field: 0,
            at_cm: Vec2::new(30.0, 67.5),
        }),
        last_reward: (i > 0).then(|| 0.2 * f64::from(i)),
        epsilon: Some(0.1),
        alpha: Some(0.5),
        tracker: TrackerStatus {
            fps: 30.0,
            ..TrackerStatus::default()
        },
        safety: State::Running,
    }
}

fn robot(id: u32, pose: Seen, i: u32, target: Vec2, phase: Phase) -> RobotStatus {
    RobotStatus {
        id,
        pose: Some(pose),
        learner: Some(LearnerStatus {
            state: 16 + i as usize,
            action: (5 * id + i) as usize % 24,
            explored: Some(id == 2 && i == 1),
            q: Some(0.1 * f64::from(i)),
        }),
        target: Some(Target {
            point: target,
            clamped: false,
        }),
        pumping: phase == Phase::Spray,
        link: LinkStatus {
            last_reply_age_s: Some(0.05 * f64::from(id)),
            commands: u64::from(40 * i + id),
            acknowledged: u64::from(40 * i + id),
            battery: Some(Battery {
                raw: 3800,
                percent: Some(90 - id as u8),
            }),
            ..LinkStatus::default()
        },
    }
}

/// What the script does after the working frames: the stale-tracking stop.
fn stale_stop() -> StopReason {
    StopReason::StaleTracking {
        who: Tracked::Beetle,
        age_s: 0.6,
    }
}

/// Plays the script on `console` at the control period, answering the operator's keys.
fn run(console: &mut dyn Console) -> Result<(), Box<dyn Error>> {
    let mut script = Script::default();
    console.event(0.0, &script.started())?;
    while let Some(view) = script.view() {
        console.show(&view)?;
        for (t, e) in script.events.drain(..) {
            console.event(t, &e)?;
        }
        if let Some(command) = console.poll(Duration::from_secs_f64(PERIOD_S))? {
            let answer = script.command(&command, view.t_s);
            console.event(view.t_s, &answer)?;
        }
    }
    Ok(())
}

/// The demo's state: the frame, whether paused, and what happened.
#[derive(Default)]
struct Script {
    frame: u32,
    paused: bool,
    stop: Option<StopReason>,
    stopped_at: Option<u32>,
    waiting_at: Option<u32>,
    done: bool,
    last: Option<ConsoleView>,
    events: Vec<(f64, ConsoleEvent)>,
}

impl Script {
    fn started(&self) -> ConsoleEvent {
        ConsoleEvent::EpisodeStarted {
            episode: 1,
            of: 3,
            beetle: 0,
        }
    }

    /// The next frame's view, or None when the script is over.
    fn view(&mut self) -> Option<ConsoleView> {
        if self.done {
            return None;
        }
        let working = ITERATIONS * PER_ITERATION;
        if self.stop.is_none() && self.frame >= working {
            self.stop_now(stale_stop());
        }
        let mut v = match &self.last {
            Some(last) if self.stop.is_some() || self.paused => last.clone(),
            _ => working_view(self.frame.min(working - 1)),
        };
        v.t_s = f64::from(self.frame) * PERIOD_S;
        if self.paused {
            v.phase = Phase::Paused;
            v.robots.iter_mut().for_each(|r| r.pumping = false);
        }
        self.stopped_view(&mut v);
        self.frame += 1;
        self.last = Some(v.clone());
        Some(v)
    }

    fn stop_now(&mut self, reason: StopReason) {
        let t = f64::from(self.frame) * PERIOD_S;
        self.stop = Some(reason);
        self.stopped_at = Some(self.frame);
        self.events.push((t, ConsoleEvent::Stopped(reason)));
    }

    /// Stopped, then the episode recorded, then waiting for the next beetle.
    fn stopped_view(&mut self, v: &mut ConsoleView) {
        let (Some(reason), Some(at)) = (self.stop, self.stopped_at) else {
            return;
        };
        v.safety = State::Stopped {
            reason,
            since_s: f64::from(at) * PERIOD_S,
        };
        v.phase = Phase::Stopped;
        v.robots.iter_mut().for_each(|r| r.pumping = false);
        if let StopReason::StaleTracking { .. } = reason {
            if let Some(b) = v.beetle_pose.as_mut() {
                b.stale = true;
                b.age_s = 0.6;
            }
            v.tracker.stale = true;
        }
        if self.frame == at + STOPPED_FRAMES {
            self.wait_for_placement(v.t_s, EpisodeOutcome::Stopped(reason), v.iteration);
        }
        if let Some(w) = self.waiting_at {
            v.phase = Phase::WaitingForPlacement { beetle: 1 };
            self.done = self.frame >= w + WAITING_FRAMES;
        }
    }

    fn wait_for_placement(&mut self, t: f64, outcome: EpisodeOutcome, iterations: u32) {
        if self.waiting_at.is_some() {
            return;
        }
        self.waiting_at = Some(self.frame);
        self.events.push((
            t,
            ConsoleEvent::EpisodeEnded {
                episode: 1,
                outcome,
                iterations,
            },
        ));
        self.events
            .push((t, ConsoleEvent::PlaceBeetle { beetle: 1 }));
    }

    /// What the demo's "host loop" answers to a command.
    fn command(&mut self, c: &OperatorCommand, t: f64) -> ConsoleEvent {
        let refuse = |why: &str| ConsoleEvent::Refused {
            command: c.clone(),
            why: why.to_string(),
        };
        match c {
            OperatorCommand::Pause if self.stop.is_some() => return refuse("already stopped"),
            OperatorCommand::Pause => self.paused = true,
            OperatorCommand::Resume if !self.paused => return refuse("nothing to resume"),
            OperatorCommand::Resume => self.paused = false,
            OperatorCommand::Stop if self.stop.is_none() => self.stop_now(StopReason::Operator),
            OperatorCommand::Stop => return refuse("already stopped"),
            OperatorCommand::AbortEpisode(r) => {
                if self.stop.is_none() {
                    self.stop_now(StopReason::Operator);
                }
                let i = self.last.as_ref().map_or(0, |v| v.iteration);
                self.wait_for_placement(t, EpisodeOutcome::Aborted(r.clone()), i);
            }
            OperatorCommand::NextBeetle if self.waiting_at.is_none() => {
                return refuse("no beetle to place yet");
            }
            OperatorCommand::NextBeetle | OperatorCommand::Quit => self.done = true,
        }
        ConsoleEvent::Accepted(c.clone())
    }
}

/// One frame, iteration 2 while spraying, on a 100 × 33 test screen, printed as text.
fn snapshot() -> Result<(), Box<dyn Error>> {
    let keys = NoKeys;
    let mut console = TuiConsole::with_backend(TestBackend::new(100, 33), keys, Some(Arena::v1()))?;
    let mut script = Script::default();
    console.event(0.0, &script.started())?;
    let spray = PER_ITERATION + 13;
    let mut last = None;
    for _ in 0..=spray {
        last = script.view();
    }
    if let Some(v) = last {
        console.show(&v)?;
    }
    print!("{}", buffer_text(console.backend().buffer()));
    Ok(())
}

/// No keyboard: the snapshot reads none.
struct NoKeys;

impl brids_live::operator::KeySource for NoKeys {
    fn next(&mut self, _: Duration) -> std::io::Result<Option<ratatui::crossterm::event::Event>> {
        Ok(None)
    }
}
