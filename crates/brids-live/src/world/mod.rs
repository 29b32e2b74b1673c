//! [`LiveWorld`]: real robots, a tracker and a live beetle behind
//! [`brids_env::Environment`], so the lab's episode loop runs on a table exactly as in
//! the simulator.
//!
//! `reset(seed, beetle)` waits for the beetle to be placed ([`Placement`]), waits for a
//! good pose of every robot and the beetle captured after the placement was confirmed
//! (never the last episode's world), and builds the first observation by
//! brids-env's rules ([`Observer`]). `step(actions)` runs one iteration as the simulator
//! does (`crates/brids-sim/src/env.rs`) with the simulator's own timing values
//! (`SimParams`: `timing.spray_s`, `robot.max_travel_s`, `episode.max_time_s`,
//! `max_iterations`, the exhaustion rule): action points → targets, closed-loop travel
//! at the rig's `control_rate_hz` from tracked poses through the shared planner and
//! controller ([`Travel`]), aim, pumps on for `spray_s`, then the step with its status.
//! Every control period goes through the [`Guard`]; a safety stop, the operator or a
//! signal stops every robot and pump and ends the episode with
//! [`LiveError::Aborted`]. Time is one [`Clock`] scaled by the rig's `time_scale`.
//!
//! Halt by construction (docs/LIVE.md): every robot's driver runs on its own link
//! thread ([`crate::link`]), reachable from any thread through the world's
//! [`HaltHandle`]. The control path has one way out, [`LiveWorld::guarded`], which
//! both `Environment` methods go through: an error that did not stop the robots
//! already, and a panic, halts them (stop and pump off to every robot, bounded) before
//! it leaves; dropping the world halts them too. The halt needs neither the log nor
//! the console; it is logged (a `halt` record) when the log can still be written.

use crate::LiveError;
use crate::abort::{AbortKind, Aborted, describe};
use crate::clock::Clock;
use crate::driver::RobotDriver;
use crate::guard::Guard;
use crate::halt::{HaltHandle, HaltReport};
use crate::host_view::Rate;
use crate::lateness::{Lateness, Verdict};
use crate::link::LinkDriver;
use crate::live_log::{LiveLog, Record};
use crate::observe::Target;
use crate::observe::{Observer, tracked_poses};
use crate::operator::{
    Console, ConsoleEvent, EpisodeOutcome, EpisodeProgress, LearnerSlot, Phase as Shown,
};
use crate::placement::Placement;
use crate::pose_board::PoseBoard;
use crate::pose_source::PoseSource;
use crate::rig::{Pace, Rig};
use crate::safety::{Event, Limits, RateLimiter, Urgency};
use crate::travel::{Phase, RobotTravel, Travel};
use brids_env::{
    ActionRules, BeetleObs, Environment, Observation, ParkRules, Snapshot, Status, Step, Truncation,
};
use brids_geom::{ActionSet, Pose, Vec2};
use brids_sim::SimParams;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

/// How long a step or reset waits, at its end, for the live log's writer thread to
/// have written every record (a slow disk delays the next step by at most this).
const LOG_DRAIN: Duration = Duration::from_millis(500);

/// How often the safety rules are checked between control periods, wall: a rule
/// broken just after a period's check stops everything within this, not a period
/// later (100 ms at the rigs' 10 Hz).
pub const GUARD_EVERY: Duration = Duration::from_millis(10);

/// With [`Pace::Frames`], a period starts no sooner than this many
/// `1 / safety.max_commands_per_s` after the last one began: the rate limiter stamps a
/// command when it is sent, a little after its period began, and a period whose work
/// before its commands is shorter than the last one's would otherwise have them held
/// back.
pub const FRAME_FLOOR_MARGIN: f64 = 1.2;

/// How long a reset waits for a good pose of every robot and the beetle captured after
/// the placement was confirmed, wall s.
pub const FIRST_POSES_WAIT_S: f64 = 5.0;

/// A travelling robot commanded to move that moved less than [`NOT_MOVING_CM`] and
/// turned less than [`NOT_MOVING_DEG`] for this long, experiment s, is stopped where it
/// is for the rest of the iteration's travel (it gives its point up and stands) and
/// reported: a `stuck` log record and a console warning (its motors, its battery, or
/// something holding it: a wall, the other robot). Above the travel watchdog's first
/// replan (`travel::STALL_S`, 2 s), so a robot a new route frees is not stopped.
pub const NOT_MOVING_S: f64 = 5.0;
/// See [`NOT_MOVING_S`], cm.
pub const NOT_MOVING_CM: f64 = 1.0;
/// See [`NOT_MOVING_S`], degrees.
pub const NOT_MOVING_DEG: f64 = 10.0;
/// Wheel speeds below this, steps/s (about 0.5 cm/s), are not a command to move.
const MOVING_STEPS_S: f64 = 40.0;

/// What a live world is built from, besides the rig and the experiment.
pub struct LiveParts {
    /// One driver per robot, in rig order.
    pub drivers: Vec<Box<dyn RobotDriver + Send>>,
    /// The tracker.
    pub source: Box<dyn PoseSource + Send>,
    /// Who places the beetle; `None`: the person at the table, who confirms on the
    /// console (its next-beetle command).
    pub placement: Option<Box<dyn Placement>>,
    /// The operator console, if any.
    pub console: Option<Box<dyn Console + Send>>,
    /// The live log, if any.
    pub log: Option<LiveLog>,
    /// Raised by a Ctrl-C or SIGTERM handler: stop everything now.
    pub interrupt: Arc<AtomicBool>,
    /// The world registers its robots' links here, so that a signal handler holding
    /// a clone halts them without the control thread ([`HaltHandle::halt`]);
    /// `HaltHandle::new()` when nobody else needs to.
    pub halt: HaltHandle,
}

/// The episode under way.
struct Episode {
    guard: Guard,
    clock: Clock,
    /// When the next period is due at the latest.
    next_tick: Instant,
    /// When the last period started, and the newest capture on the board then
    /// ([`Pace::Frames`]: a period starts for a pose captured after it).
    last_start: Instant,
    seen: Option<Instant>,
    /// The last periods' lateness.
    lateness: Lateness,
    iteration: u32,
    field: usize,
    still_iterations: u32,
    status: Status,
    moving: Vec<bool>,
    targets: Vec<Target>,
    stage: Shown,
    pumping: bool,
    /// Robots holding this iteration (`brids_env::Choice::Hold`): wheels 0, pump off.
    holding: Vec<bool>,
    beetle: usize,
    /// The operator paused the episode: a failed link marks it down rather than
    /// aborting (every robot is stopped); it is reconnected at resume.
    paused: bool,
    /// Per robot, while it is commanded to move: since when (episode s) and from
    /// which pose it has not moved ([`NOT_MOVING_S`]).
    motionless: Vec<Option<(f64, Pose)>>,
}

/// Robots, tracker and beetle as an [`Environment`].
pub struct LiveWorld {
    params: SimParams,
    observer: Observer,
    travel: Travel,
    parts: LiveParts,
    limits: Limits,
    markers: Vec<(u32, u32)>,
    beetle_marker: u32,
    period_s: f64,
    /// When a period starts: on its tick, or as new poses come.
    pace: Pace,
    time_scale: f64,
    max_commands_per_s: f64,
    limiter: RateLimiter,
    beetles: usize,
    started: Instant,
    ep: Option<Episode>,
    experiment: String,
    progress: EpisodeProgress,
    /// The last episode was aborted: the next reset runs it again.
    retry: bool,
    fps: Rate,
    /// (α, ε) of each episode (0-based), for the console (learners only).
    rates: Vec<(f64, f64)>,
    /// What the actor last reported, for the console.
    learner: LearnerSlot,
    /// Per robot: its link went down while paused (a failed command or a silence) and
    /// has not been reconnected since.
    down: Vec<bool>,
    /// Where holders wait: `None` where they stand, `Some` at their parking spot.
    park: Option<ParkRules>,
    /// Every robot was sent stop and pump off and nothing that moves went out since
    /// (a way out of the control path halts again only when this is false).
    stopped: bool,
}

impl LiveWorld {
    /// A live world on `rig` for an experiment with simulator parameters `params` (the
    /// timing and travel rules), action set `actions` and `beetles` beetles.
    pub fn new(
        rig: &Rig,
        params: SimParams,
        actions: ActionSet,
        beetles: usize,
        parts: LiveParts,
    ) -> Result<Self, LiveError> {
        let n = rig.file.robot.len();
        if parts.drivers.len() != n {
            return Err(LiveError::BadCall(format!(
                "{} drivers for the rig's {n} robots",
                parts.drivers.len()
            )));
        }
        let e = &params.episode;
        let rules = ActionRules {
            wall_clearance_cm: e.action_wall_clearance_cm,
            line_of_sight: e.action_line_of_sight,
        };
        let f = &rig.file;
        let mut parts = parts;
        let wait = link_wait(Duration::from_millis(f.timeouts.reply_ms));
        let mut handles = Vec::new();
        for (k, d) in std::mem::take(&mut parts.drivers).into_iter().enumerate() {
            let link = LinkDriver::spawn(&format!("robot {}", f.robot[k].id), d, wait)?;
            handles.push(link.handle());
            parts.drivers.push(Box::new(link));
        }
        parts.halt.register(handles);
        if let Some(log) = &parts.log {
            parts.halt.register_log(log.progress());
        }
        let mut travel = Travel::new(rig.arena.clone(), params.robot.clone());
        travel.set_beetle_speed(params.beetle().follow_speed_cm_s);
        travel.set_min_distance(rig.file.safety.min_beetle_distance_cm);
        Ok(Self {
            observer: Observer::new(rig.arena.clone(), rules, actions),
            travel,
            params,
            parts,
            limits: Limits::from_rig(rig),
            markers: f.robot.iter().map(|r| (r.id, r.marker_id)).collect(),
            beetle_marker: f.beetle.marker_id,
            period_s: 1.0 / f.control_rate_hz,
            pace: f.control_pace,
            time_scale: f.time_scale,
            max_commands_per_s: f.safety.max_commands_per_s,
            limiter: RateLimiter::new(n, f.safety.max_commands_per_s),
            beetles,
            started: Instant::now(),
            ep: None,
            experiment: String::new(),
            progress: EpisodeProgress::default(),
            retry: false,
            fps: Rate::default(),
            rates: Vec::new(),
            learner: LearnerSlot::default(),
            down: vec![false; n],
            park: None,
            stopped: false,
        })
    }

    /// Makes holding robots park out of the beetle's way (`Some`: they drive, pump off,
    /// to [`brids_env::Arena::parking_point`] and wait there, as in the simulator) or
    /// stand where they are (`None`, the default).
    pub fn set_park(&mut self, park: Option<ParkRules>) {
        self.park = park;
    }

    /// Names the experiment and where it stands for the console: `next_episode`
    /// (1-based) is the episode the next reset starts, of `of`.
    pub fn set_progress(&mut self, experiment: &str, next_episode: u32, of: u32) {
        self.experiment = experiment.to_string();
        self.progress = EpisodeProgress {
            index: next_episode.saturating_sub(1),
            of,
        };
        self.retry = false;
    }

    /// The learning rate α and exploration rate ε of each episode (0-based), shown on
    /// the console (learners' schedules; empty for scripted actors).
    pub fn set_rates(&mut self, rates: Vec<(f64, f64)>) {
        self.rates = rates;
    }

    /// The slot the actor's reports reach the console through: whoever drives the
    /// actor writes into it (`brids_lab::live_run`), the world reads it for each view.
    pub fn learner_slot(&self) -> LearnerSlot {
        self.learner.clone()
    }

    /// Writes the live log to `log` from now on.
    pub fn set_log(&mut self, log: LiveLog) {
        self.parts.halt.register_log(log.progress());
        self.parts.log = Some(log);
    }

    /// The simulator parameters the world times its iterations by.
    pub fn params(&self) -> &SimParams {
        &self.params
    }

    fn log(&mut self, record: Record) -> Result<(), LiveError> {
        match &mut self.parts.log {
            Some(log) => log.record(&record),
            None => Ok(()),
        }
    }

    fn host_s(&self) -> f64 {
        self.started.elapsed().as_secs_f64()
    }

    /// The placement is confirmed now: what the tracker delivered until now is set
    /// aside (for a source without stamps, TUIO, a pose read after this instant is
    /// one first seen after it). Returns the instant and how many poses were set aside.
    fn confirm_placement(&mut self) -> Result<(Instant, u64), LiveError> {
        let flushed = self.parts.source.poll(Duration::ZERO)?.len() as u64;
        Ok((Instant::now(), flushed))
    }

    /// Waits (at most [`FIRST_POSES_WAIT_S`]) for a good pose of every robot and the
    /// beetle captured at or after `confirmed`, on a fresh board that takes no older
    /// pose from then on ([`PoseBoard::require_after`]); `flushed` poses were set
    /// aside at the confirmation. Nothing is judged before: the episode's first
    /// observation, termination and safety rules all see the world as it is now.
    fn fresh_poses(&mut self, confirmed: Instant, flushed: u64) -> Result<PoseBoard, LiveError> {
        let mut board = PoseBoard::new(self.markers.clone(), self.beetle_marker);
        board.require_after(confirmed);
        board.before_placement = flushed;
        let deadline = Instant::now() + Duration::from_secs_f64(FIRST_POSES_WAIT_S);
        loop {
            if self.parts.interrupt.load(Ordering::SeqCst) {
                return Err(self.abort(AbortKind::Signal, "Ctrl-C or SIGTERM".into()));
            }
            let received = self.parts.source.poll(Duration::from_millis(20))?;
            board.update(&received);
            let missing = board.missing();
            if missing.is_empty() {
                return Ok(board);
            }
            if Instant::now() >= deadline {
                return Err(LiveError::NoFreshPoses {
                    missing,
                    waited_s: FIRST_POSES_WAIT_S,
                    before: board.before_placement,
                });
            }
        }
    }

    fn snapshot(
        &self,
        board: &PoseBoard,
        time_s: f64,
        field: usize,
    ) -> Result<Snapshot, LiveError> {
        let (robots, beetle) = tracked_poses(board, self.markers.len())?;
        Ok(Snapshot {
            time_s,
            beetles: vec![BeetleObs {
                pose: beetle,
                field,
                subgoal: self.observer.arena().subgoal(field),
            }],
            robots,
        })
    }

    fn board(&self) -> Result<&PoseBoard, LiveError> {
        self.ep
            .as_ref()
            .map(|e| e.guard.board())
            .ok_or_else(|| LiveError::BadCall("call reset before step".into()))
    }

    fn episode(&mut self) -> Result<&mut Episode, LiveError> {
        self.ep
            .as_mut()
            .ok_or_else(|| LiveError::BadCall("call reset before step".into()))
    }

    /// An abort: everything stopped (once more, in case the guard did not), the stop
    /// logged, the episode over.
    fn abort(&mut self, kind: AbortKind, detail: String) -> LiveError {
        self.halt(&format!("abort ({kind:?}): {detail}"));
        let (iteration, time_s) = self
            .ep
            .take()
            .map_or((0, 0.0), |e| (e.iteration, e.clock.now_s()));
        self.retry = true;
        let _ = self.tell(ConsoleEvent::Note {
            level: crate::operator::Level::Alarm,
            text: format!("episode aborted ({kind:?}): {detail}; it will be run again"),
        });
        LiveError::Aborted(Box::new(Aborted {
            kind,
            detail,
            iteration,
            time_s,
        }))
    }

    /// Waits for the next control period ([`LiveWorld::wait_period`]), reading the
    /// tracker and checking the safety rules every [`GUARD_EVERY`] meanwhile
    /// ([`LiveWorld::guard_tick`]): a stale pose, a robot too close or off the
    /// platform, a signal is stopped within that time (plus the tracker's frame), not a
    /// whole period later. A period the loop reaches more than one control period after
    /// its tick (the latest it was due) is logged (`late`), the episode's first told
    /// to the console; persistently late ones abort the episode ([`crate::lateness`]).
    /// Not while paused (nothing moves).
    fn wait_tick(&mut self) -> Result<(), LiveError> {
        let wall_period = Duration::from_secs_f64(self.period_s / self.time_scale);
        let scale = self.time_scale;
        let arrived = Instant::now();
        let late_s =
            (arrived.saturating_duration_since(self.episode()?.next_tick)).as_secs_f64() * scale;
        let with_frame = self.wait_period()?;
        let now = Instant::now();
        let ep = self.episode()?;
        ep.next_tick = if with_frame {
            now + wall_period
        } else {
            (ep.next_tick + wall_period).max(now)
        };
        ep.last_start = now;
        ep.seen = ep.guard.board().newest_capture();
        if ep.paused {
            return Ok(());
        }
        let verdict = ep.lateness.record(late_s);
        self.late(verdict)
    }

    /// Waits until the next period is due, checking the guard meanwhile: its tick; or,
    /// with [`Pace::Frames`], before it, a pose captured after the newest the last
    /// period saw, once `1 / max_commands_per_s` has passed since that period began
    /// (× [`FRAME_FLOOR_MARGIN`]; the tracker is then polled with a wait, so a frame
    /// starts its period as it comes). Returns whether a new pose started it before its tick.
    fn wait_period(&mut self) -> Result<bool, LiveError> {
        let frames = self.pace == Pace::Frames;
        let floor =
            Duration::from_secs_f64(FRAME_FLOOR_MARGIN / self.max_commands_per_s / self.time_scale);
        loop {
            let ep = self.episode()?;
            let (next, now) = (ep.next_tick, Instant::now());
            if next <= now {
                return Ok(false);
            }
            let wait = (next - now).min(GUARD_EVERY);
            if !frames {
                std::thread::sleep(wait);
                if Instant::now() < next {
                    self.guard_tick()?;
                }
                continue;
            }
            let earliest = ep.last_start + floor;
            let fresh = ep.guard.board().newest_capture() > ep.seen;
            if fresh && now >= earliest {
                return Ok(true);
            }
            // A new pose before the earliest start: wait for that instant only.
            let wait = if fresh {
                wait.min(earliest - now)
            } else {
                wait
            };
            self.guard_tick_waiting(wait)?;
        }
    }

    /// The next period is due now: the robots stood still since the last one (the
    /// gap between two steps, the pumps turned on, a pause), so the wait is not
    /// counted as the loop's lateness.
    fn tick_now(&mut self) -> Result<(), LiveError> {
        self.episode()?.next_tick = Instant::now();
        Ok(())
    }

    /// Logs a late period, warns of the episode's first, refuses a time scale the
    /// loop persistently cannot hold.
    fn late(&mut self, verdict: Verdict) -> Result<(), LiveError> {
        let period_s = self.period_s;
        let late_s = match verdict {
            Verdict::OnTime => return Ok(()),
            Verdict::Late { late_s, .. } | Verdict::TooSlow { late_s, .. } => late_s,
        };
        let t_s = self.host_s();
        self.log(Record::Late {
            t_s,
            late_s,
            period_s,
        })?;
        if let Verdict::TooSlow { mean_late_s, .. } = verdict {
            let detail = crate::lateness::refusal(self.time_scale, period_s, late_s, mean_late_s);
            return Err(self.abort(AbortKind::HostTooSlow, detail));
        }
        if matches!(verdict, Verdict::Late { warn: true, .. }) {
            let text = format!(
                "the host loop is late: a control period came {late_s:.2} experiment s \
                 after its tick (the period is {period_s} s; time scale {}); robots drove \
                 on unwatched meanwhile (later late periods of this episode: the log's \
                 `late` records)",
                self.time_scale
            );
            self.tell(ConsoleEvent::Note {
                level: crate::operator::Level::Warning,
                text,
            })?;
        }
        Ok(())
    }

    /// Reads the tracker and checks the safety rules and the signal; a stop stops
    /// everything and aborts the episode. While paused a silent link is marked down
    /// instead ([`Guard::tick_paused`]).
    fn guard_tick(&mut self) -> Result<(), LiveError> {
        self.guard_tick_waiting(Duration::ZERO)
    }

    /// [`LiveWorld::guard_tick`], the tracker polled with a wait of up to `wait` for
    /// its first pose.
    fn guard_tick_waiting(&mut self, wait: Duration) -> Result<(), LiveError> {
        self.episode()?;
        let ep = self.ep.as_mut().expect("checked above");
        let mut refs = driver_refs(&mut self.parts.drivers);
        let source = self.parts.source.as_mut();
        let (mut tick, silent) = if ep.paused {
            ep.guard.tick_paused(source, &mut refs, wait)?
        } else {
            (ep.guard.tick(source, &mut refs, wait)?, Vec::new())
        };
        if self.parts.interrupt.load(Ordering::SeqCst) {
            tick = ep.guard.event(Event::Signal, &mut refs);
        }
        drop(refs);
        if let Some(log) = &self.parts.log {
            // A log that can no longer be written (a full disk, its directory gone)
            // halts now, not at the next record.
            log.check()?;
        }
        if let Some((k, how)) = self.parts.halt.unwell().into_iter().next() {
            // A link thread that died or hangs: nothing may move on a rig with it.
            let t_s = self.host_s();
            let reason = crate::safety::StopReason::LinkFailed {
                robot: self.markers[k].0,
            };
            let _ = self.log(Record::Stop { t_s, reason });
            let detail = format!("robot {}: its link thread is {how:?}", self.markers[k].0);
            return Err(self.abort(AbortKind::LinkFailed, detail));
        }
        let Some(reason) = tick.state.stop_reason() else {
            return self.silent_while_paused(&silent);
        };
        let t_s = self.host_s();
        self.log(Record::Stop { t_s, reason })?;
        let _ = self.tell(ConsoleEvent::Stopped(reason));
        Err(self.abort(AbortKind::of_stop(&reason), describe(&reason)))
    }

    /// One control period: waits for its tick, reads the tracker, checks the safety
    /// rules, the signal and the operator. Returns every robot's pose and the beetle's,
    /// read after the operator's command (after a pause: the poses of its resume).
    fn period(&mut self) -> Result<(Vec<Pose>, Pose), LiveError> {
        self.wait_tick()?;
        self.guard_tick()?;
        let stage = self.episode()?.stage;
        self.show(stage)?;
        self.operator()?;
        let (robots, beetle) = tracked_poses(self.board()?, self.markers.len())?;
        self.log_poses()?;
        Ok((robots, beetle))
    }

    fn log_poses(&mut self) -> Result<(), LiveError> {
        if self.parts.log.is_none() {
            return Ok(());
        }
        let Some(ep) = &self.ep else { return Ok(()) };
        let board = ep.guard.board();
        let poses: Vec<crate::Pose> = (0..self.markers.len())
            .filter_map(|k| board.robot(k))
            .chain(board.beetle())
            .collect();
        let t_s = self.host_s();
        for p in &poses {
            self.log(Record::pose(t_s, p))?;
        }
        Ok(())
    }

    /// Sends robot `k` wheel speeds (steps/s), or with `None` a stop when it is moving
    /// (or has not answered for a third of `link_silent_ms`: a heartbeat).
    /// A failed command stops everything and aborts the episode (while paused it marks
    /// the link down instead: see `relink`).
    fn drive(&mut self, k: usize, speeds: Option<(f64, f64)>) -> Result<(), LiveError> {
        let ep = self.episode()?;
        let now = ep.clock.now_s();
        let moving = ep.moving[k];
        let (result, command) = match speeds {
            Some((l, r)) => {
                if !self.limiter.allow(k, now, Urgency::Normal) {
                    return Ok(());
                }
                let result = self.parts.drivers[k].set_speeds(l, r);
                (result, format!("speeds {l:.0} {r:.0}"))
            }
            None => {
                // A robot standing still is sent a stop again now and then, so that its
                // link never looks silent to the guard.
                let heartbeat = Duration::from_secs_f64(self.limits.link_silent_s / 3.0);
                let quiet = self.parts.drivers[k]
                    .health()
                    .last_reply
                    .is_none_or(|t| t.elapsed() >= heartbeat);
                if !moving && !quiet {
                    return Ok(());
                }
                self.limiter.allow(k, now, Urgency::Stop);
                (self.parts.drivers[k].stop(), "stop".to_string())
            }
        };
        self.episode()?.moving[k] = speeds.is_some();
        self.stopped &= speeds.is_none();
        self.command_done(k, command, result)
    }

    /// The no-progress rule ([`NOT_MOVING_S`]) for travelling robot `k`, at `pose`,
    /// about to be sent `speeds` (steps/s): `None` (stop it, it gives its point up)
    /// when it has been driven that long without moving, else `speeds`.
    fn watch_motion(
        &mut self,
        k: usize,
        pose: Pose,
        speeds: Option<(f64, f64)>,
    ) -> Result<Option<(f64, f64)>, LiveError> {
        let ep = self.episode()?;
        let now = ep.clock.now_s();
        let driven = speeds.is_some_and(|(l, r)| l.abs().max(r.abs()) >= MOVING_STEPS_S);
        let (since, at) = match ep.motionless[k] {
            Some(m) if driven => m,
            _ => {
                ep.motionless[k] = driven.then_some((now, pose));
                return Ok(speeds);
            }
        };
        let moved_cm = pose.pos.dist_plain(at.pos);
        let turned_deg = brids_geom::wrap_angle(pose.heading_rad - at.heading_rad)
            .abs()
            .to_degrees();
        if moved_cm >= NOT_MOVING_CM || turned_deg >= NOT_MOVING_DEG {
            ep.motionless[k] = Some((now, pose));
            return Ok(speeds);
        }
        let driven_s = now - since;
        if driven_s < NOT_MOVING_S {
            return Ok(speeds);
        }
        ep.motionless[k] = None;
        let t_s = self.host_s();
        self.log(Record::Stuck {
            t_s,
            robot: k,
            driven_s,
            moved_cm,
            turned_deg,
        })?;
        self.tell(ConsoleEvent::Note {
            level: crate::operator::Level::Warning,
            text: format!(
                "robot {} was driven for {driven_s:.1} s and moved {moved_cm:.1} cm, turned \
                 {turned_deg:.0}°: stopped where it is for this iteration (its motors, its \
                 battery, or something holding it?)",
                self.markers[k].0
            ),
        })?;
        Ok(None)
    }

    /// Turns robot `k`'s pump on or off.
    fn pump(&mut self, k: usize, on: bool) -> Result<(), LiveError> {
        self.stopped &= !on;
        let result = self.parts.drivers[k].pump(on);
        let command = format!("pump {}", if on { "on" } else { "off" });
        self.command_done(k, command, result)
    }

    fn command_done(
        &mut self,
        k: usize,
        command: String,
        result: Result<(), LiveError>,
    ) -> Result<(), LiveError> {
        let t_s = self.host_s();
        let error = result.as_ref().err().map(|e| e.to_string());
        self.log(Record::Command {
            t_s,
            robot: k,
            command,
            ok: error.is_none(),
            error: error.clone(),
        })?;
        let Some(error) = error else { return Ok(()) };
        if self.episode()?.paused {
            return self.link_down(k, error);
        }
        let id = self.markers[k].0;
        let reason = if self.parts.interrupt.load(Ordering::SeqCst) {
            // A signal's latched halt refused the command: the stop is the signal's.
            crate::safety::StopReason::Signal
        } else {
            crate::safety::StopReason::LinkFailed { robot: id }
        };
        self.log(Record::Stop { t_s, reason })?;
        if reason == crate::safety::StopReason::Signal {
            let _ = self.tell(ConsoleEvent::Stopped(reason));
            return Err(self.abort(AbortKind::Signal, describe(&reason)));
        }
        // The driver's error names the robot already.
        Err(self.abort(AbortKind::LinkFailed, error))
    }

    /// The episode-end rules that look at one instant: the beetle's position (success,
    /// restricted zone, off the platform) and the time cap.
    fn check_end(&mut self, beetle: Vec2) -> Result<bool, LiveError> {
        let max_time_s = self.params.episode.max_time_s;
        let status = self.observer.status(beetle);
        let ep = self.episode()?;
        if ep.status.is_running() {
            if !status.is_running() {
                ep.status = status;
            } else if ep.clock.now_s() >= max_time_s - 1e-9 {
                ep.status = Status::Truncated(Truncation::TimeCap);
            }
        }
        Ok(ep.status.is_running())
    }

    /// Travel: every robot to its point, until all are aimed, the travel time limit, or
    /// the episode's end.
    fn travel_stage(&mut self, travel: &mut [RobotTravel], start_s: f64) -> Result<(), LiveError> {
        let max_travel_s = self.params.robot.max_travel_s;
        self.tick_now()?;
        loop {
            let (robots, beetle) = self.period()?;
            let now = self.episode()?.clock.now_s();
            if !self.check_end(beetle.pos)?
                || travel.iter().all(|t| t.phase == Phase::Ready)
                || now - start_s >= max_travel_s
            {
                break;
            }
            for k in 0..robots.len() {
                let speeds = if self.episode()?.holding[k] && travel[k].phase != Phase::Moving {
                    // Hold: wheels stay at 0; a parking holder at its spot does not aim.
                    travel[k].phase = Phase::Ready;
                    None
                } else {
                    self.travel
                        .travel_period(k, travel, &robots, beetle.pos, now)
                };
                let speeds = self.travel.keep_clear(k, &robots, beetle.pos, speeds);
                let speeds = self.watch_motion(k, robots[k], speeds)?;
                if speeds.is_none() && travel[k].phase == Phase::Moving {
                    // Stuck: it gives its point up (as the travel watchdog does).
                    travel[k].phase = Phase::Ready;
                }
                self.drive(k, speeds)?;
            }
        }
        (0..self.markers.len()).try_for_each(|k| self.drive(k, None))
    }

    /// Spray: pumps on for `timing.spray_s`, robots kept aimed, then pumps off.
    fn spray_stage(&mut self) -> Result<(), LiveError> {
        let n = self.markers.len();
        let holding = self.episode()?.holding.clone();
        (0..n)
            .filter(|&k| !holding[k])
            .try_for_each(|k| self.pump(k, true))?;
        let ep = self.episode()?;
        ep.stage = Shown::Spray;
        ep.pumping = true;
        let end_s = ep.clock.now_s() + self.params.timing.spray_s;
        self.tick_now()?;
        loop {
            let (robots, beetle) = self.period()?;
            if !self.check_end(beetle.pos)? || self.episode()?.clock.now_s() >= end_s - 1e-9 {
                break;
            }
            for (k, &held) in holding.iter().enumerate() {
                let speeds = if held {
                    self.travel.keep_clear(k, &robots, beetle.pos, None)
                } else {
                    self.travel.spray_period(k, &robots, beetle.pos)
                };
                self.drive(k, speeds)?;
            }
        }
        (0..n).try_for_each(|k| self.drive(k, None))?;
        self.episode()?.pumping = false;
        (0..n).try_for_each(|k| self.pump(k, false))
    }

    /// One iteration (see the module docs).
    fn iterate(&mut self, actions: &[usize]) -> Result<Step, LiveError> {
        let n = self.markers.len();
        if actions.len() != n {
            return Err(LiveError::BadCall(format!(
                "step got {} actions for {n} robots",
                actions.len()
            )));
        }
        let ep = self.episode()?;
        let (start_s, field) = (ep.clock.now_s(), ep.field);
        let (robots, beetle) = tracked_poses(self.board()?, n)?;
        let park = self.park.as_ref().map(|r| (r, field));
        let targets = self
            .observer
            .targets_with_park(&beetle, &robots, actions, park)?;
        let hold = brids_env::Choice::hold_index(self.observer.actions());
        let holding: Vec<bool> = actions.iter().map(|&a| a == hold).collect();
        let points: Vec<Vec2> = targets.iter().map(|t| t.point).collect();
        let clamped: Vec<bool> = targets.iter().map(|t| t.clamped).collect();
        let ep = self.episode()?;
        ep.targets.clone_from(&targets);
        ep.holding.clone_from(&holding);
        ep.stage = Shown::Travel;
        let iteration = ep.iteration;
        let t_s = self.host_s();
        self.log(Record::Decision {
            t_s,
            iteration,
            actions: actions.to_vec(),
            targets_cm: points.iter().map(|p| [p.x, p.y]).collect(),
            clamped: clamped.clone(),
        })?;
        let mut travel = self.travel.start(&robots, &points, start_s);
        for (k, (t, &held)) in travel.iter_mut().zip(&holding).enumerate() {
            if held && points[k] == robots[k].pos {
                t.phase = Phase::Ready; // Hold: no travel, already where it should be
                t.arrived = true;
            }
        }
        self.travel_stage(&mut travel, start_s)?;
        let ep = self.episode()?;
        let (at_t_s, running) = (ep.clock.now_s(), ep.status.is_running());
        let t_s = self.snapshot(self.board()?, at_t_s, field)?;
        if running {
            self.spray_stage()?;
        }
        let observation = self.end_iteration(beetle.pos)?;
        let ep = self.episode()?;
        if let Some(end) = ep.status.end_reason() {
            let iterations = ep.iteration;
            self.tell(ConsoleEvent::EpisodeEnded {
                episode: self.progress.index,
                outcome: EpisodeOutcome::Ended(end),
                iterations,
            })?;
        }
        let ep = self.episode()?;
        Ok(Step {
            travel_s: at_t_s - start_s,
            spray_s: observation.now.time_s - at_t_s,
            t_s,
            observation,
            status: ep.status,
            targets: points,
            clamped,
            arrived: travel.iter().map(|t| t.arrived).collect(),
            // Contacts are not observed on a real table (docs/LIVE.md).
            shocks: 0,
        })
    }

    /// The rules that look at whole iterations (exhaustion, the iteration cap) and the
    /// fields for the next one; the observation at t_e.
    fn end_iteration(&mut self, beetle_start: Vec2) -> Result<Observation, LiveError> {
        let e = self.params.episode.clone();
        let n = self.markers.len();
        let arena = self.observer.arena().clone();
        let (_, beetle) = tracked_poses(self.board()?, n)?;
        let ep = self.episode()?;
        let time_s = ep.clock.now_s();
        ep.iteration += 1;
        if ep.status.is_running() {
            if beetle.pos.dist_plain(beetle_start) <= e.exhausted_displacement_cm {
                ep.still_iterations += 1;
            } else {
                ep.still_iterations = 0;
            }
            if ep.still_iterations >= e.exhausted_iterations {
                ep.status = Status::Truncated(Truncation::Exhausted);
            } else if ep.iteration >= e.max_iterations {
                ep.status = Status::Truncated(Truncation::IterationCap);
            }
        }
        ep.field = arena.field_after(beetle.pos, ep.field);
        let (field, iteration) = (ep.field, ep.iteration);
        let now = self.snapshot(self.board()?, time_s, field)?;
        Ok(self.observer.observation(now, iteration))
    }
}

/// How long a caller waits for one command on a link whose replies may take
/// `reply`: a reconnect (open, then stop, version and pump off) awaits up to five
/// replies, and a margin.
fn link_wait(reply: Duration) -> Duration {
    reply * 5 + Duration::from_millis(250)
}

/// What the halt record says of one robot.
fn halt_records(report: &HaltReport) -> Vec<crate::live_log::RobotHaltRecord> {
    report
        .robots
        .iter()
        .enumerate()
        .map(|(k, r)| crate::live_log::RobotHaltRecord {
            robot: k,
            stop_ok: r.outcome.as_ref().is_some_and(|o| o[0].is_ok()),
            pump_off_ok: r.outcome.as_ref().is_some_and(|o| o[1].is_ok()),
            answered: r.outcome.is_some(),
        })
        .collect()
}

impl LiveWorld {
    /// The live log's writer thread's first error and the instant it found it, if
    /// any ([`LiveLog::failure`]).
    pub fn log_failure(&self) -> Option<(String, Instant)> {
        self.parts.log.as_ref().and_then(LiveLog::failure)
    }

    /// A handle that halts this world's robots from any thread (a signal handler).
    pub fn halt_handle(&self) -> HaltHandle {
        self.parts.halt.clone()
    }

    /// Stops every robot's wheels and pump now ([`HaltHandle::halt`], bounded), then,
    /// if they can still be written, logs it (`halt`) and tells the console; `cause`
    /// says why. Never fails: what could not be stopped is in the report.
    pub fn halt(&mut self, cause: &str) -> HaltReport {
        self.halt_latched(cause, false)
    }

    /// [`LiveWorld::halt`]; with `latch`, nothing moves again until the next reset.
    fn halt_latched(&mut self, cause: &str, latch: bool) -> HaltReport {
        let report = self.parts.halt.halt(latch);
        self.stopped = true;
        let t_s = self.host_s();
        let failures = report.failures();
        let _ = self.log(Record::Halt {
            t_s,
            cause: cause.to_string(),
            took_ms: report.took.as_secs_f64() * 1e3,
            robots: halt_records(&report),
        });
        if !failures.is_empty() {
            let _ = self.tell(ConsoleEvent::Note {
                level: crate::operator::Level::Alarm,
                text: format!("halt: not acknowledged by {}", failures.join(", ")),
            });
        }
        report
    }

    /// The control path's one way out: runs `f`; an error that left a robot
    /// possibly moving, and any panic, halts every robot before leaving (the panic
    /// goes on unwinding after the halt).
    fn guarded<T>(
        &mut self,
        f: impl FnOnce(&mut Self) -> Result<T, LiveError>,
    ) -> Result<T, LiveError> {
        let result = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| f(&mut *self)));
        let result = self.halt_unless_stopped(result);
        if let Some(log) = &self.parts.log {
            // Records the caller may read are in the file when a step or reset returns
            // (the robots stand still between them).
            log.drain(LOG_DRAIN);
        }
        match result {
            Ok(v) => v,
            Err(panic) => std::panic::resume_unwind(panic),
        }
    }

    /// A way out of the control path: an error that did not stop every robot halts
    /// them; a panic halts them and is handed back to go on unwinding.
    fn halt_unless_stopped<T>(
        &mut self,
        result: std::thread::Result<Result<T, LiveError>>,
    ) -> std::thread::Result<Result<T, LiveError>> {
        match result {
            Ok(Ok(v)) => Ok(Ok(v)),
            Ok(Err(e)) => {
                if !self.stopped {
                    self.halt(&format!("error: {e}"));
                }
                Ok(Err(e))
            }
            Err(panic) => {
                self.halt("a panic on the control path");
                Err(panic)
            }
        }
    }

    fn reset_unguarded(&mut self, seed: u64, beetle: usize) -> Result<Observation, LiveError> {
        if beetle >= self.beetles {
            return Err(LiveError::BadCall(format!(
                "beetle {beetle} of {}",
                self.beetles
            )));
        }
        if !self.parts.interrupt.load(Ordering::SeqCst) {
            // A latched halt (a signal's) holds until an episode starts without one.
            self.parts.halt.release();
        }
        self.ep = None;
        if !std::mem::take(&mut self.retry) {
            self.progress.index += 1;
        }
        self.reconnect_failed_links()?;
        self.place(beetle, seed)?;
        let (confirmed, flushed) = self.confirm_placement()?;
        let board = self.fresh_poses(confirmed, flushed)?;
        let n = self.markers.len();
        let (_, b) = tracked_poses(&board, n)?;
        let field = self.observer.arena().start_field(b.pos);
        let now = self.snapshot(&board, 0.0, field)?;
        self.limiter = RateLimiter::new(n, self.max_commands_per_s);
        self.travel.forget_ways();
        let clock = Clock::start(self.time_scale);
        let seen = board.newest_capture();
        self.ep = Some(Episode {
            guard: Guard::start(self.limits, board),
            next_tick: Instant::now(),
            last_start: Instant::now(),
            seen,
            lateness: Lateness::new(self.period_s),
            clock,
            iteration: 0,
            field,
            still_iterations: 0,
            status: Status::Running,
            moving: vec![true; n],
            targets: Vec::new(),
            stage: Shown::Travel,
            pumping: false,
            holding: vec![false; n],
            beetle,
            paused: false,
            motionless: vec![None; n],
        });
        self.tell(ConsoleEvent::EpisodeStarted {
            episode: self.progress.index,
            of: self.progress.of,
            beetle,
        })?;
        Ok(self.observer.observation(now, 0))
    }

    fn step_unguarded(&mut self, actions: &[usize]) -> Result<Step, LiveError> {
        if !self.episode()?.status.is_running() {
            return Err(LiveError::BadCall(
                "the episode is over: reset first".into(),
            ));
        }
        self.iterate(actions)
    }
}

impl Environment for LiveWorld {
    type Error = LiveError;

    fn robots(&self) -> usize {
        self.markers.len()
    }

    fn action_set(&self) -> &ActionSet {
        self.observer.actions()
    }

    fn beetles(&self) -> usize {
        self.beetles
    }

    fn reset(&mut self, seed: u64, beetle: usize) -> Result<Observation, LiveError> {
        self.guarded(|w| w.reset_unguarded(seed, beetle))
    }

    fn step(&mut self, actions: &[usize]) -> Result<Step, LiveError> {
        self.guarded(|w| w.step_unguarded(actions))
    }
}

impl Drop for LiveWorld {
    /// Halts every robot (all at once, bounded) before the links go; each link's own
    /// drop then halts it once more on its way out.
    fn drop(&mut self) {
        self.halt_latched("the live world ended", true);
    }
}

mod motion_probe;
mod operator;
mod relink;

/// The world's drivers lent as plain trait objects, as the guard and `stop_all` take
/// them.
pub(super) fn driver_refs(
    drivers: &mut [Box<dyn RobotDriver + Send>],
) -> Vec<&mut dyn RobotDriver> {
    drivers
        .iter_mut()
        .map(|d| d.as_mut() as &mut dyn RobotDriver)
        .collect()
}
