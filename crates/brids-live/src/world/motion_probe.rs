//! The motion check's driving half (the judging is [`crate::motion_check`]): before a
//! run's first episode each robot in turn, the others standing, drives
//! [`STRAIGHT_CM`] along its tracked heading (backward when there is no room ahead)
//! and turns [`TURN_RAD`] counter-clockwise on the spot; the tracker's poses after each
//! leg, settled, are the trial. Commands are open loop (fixed wheel speeds for a fixed
//! experiment time), so a mirrored frame cannot be steered around by the closed loop.
//! It goes through [`LiveWorld::guarded`] like a step: every way out halts.

use super::LiveWorld;
use crate::LiveError;
use crate::abort::{AbortKind, Aborted};
use crate::clock::Clock;
use crate::live_log::Record;
use crate::motion::EPUCK_STEPS_PER_CM;
use crate::motion_check::{
    self, MotionReport, SETTLE_S, STRAIGHT_CM, STRAIGHT_SPEED_CM_S, TURN_RAD, TURN_WHEEL_CM_S,
    Trial,
};
use crate::operator::{ConsoleEvent, Level};
use crate::pose_board::PoseBoard;
use brids_geom::{Pose, Vec2};
use std::sync::atomic::Ordering;
use std::time::{Duration, Instant};

impl LiveWorld {
    /// The motion check (docs/LIVE.md, "The motion check"): drives each robot a little
    /// and compares what the tracker saw with what was commanded. `Ok` with every
    /// robot's figures when the rig works; [`LiveError::MotionCheck`] naming what to
    /// fix when it does not. Logged as a `motion_check` record; every robot is stopped
    /// when it returns, whichever way.
    pub fn check_motion(&mut self) -> Result<MotionReport, LiveError> {
        self.guarded(|w| w.check_motion_unguarded())
    }

    fn check_motion_unguarded(&mut self) -> Result<MotionReport, LiveError> {
        self.ep = None;
        let clock = Clock::start(self.time_scale);
        let n = self.markers.len();
        for k in 0..n {
            let result = self.parts.drivers[k].stop();
            self.probe_command(k, "stop", result)?;
        }
        let mut trials = Vec::with_capacity(n);
        for k in 0..n {
            let (before, beetle) = self.settled_poses(&clock)?;
            let straight_cm = self.room_for_straight(k, &before, beetle);
            let v = STRAIGHT_SPEED_CM_S.copysign(straight_cm);
            let straight_s = straight_cm.abs() / STRAIGHT_SPEED_CM_S;
            self.drive_for(k, (v, v), straight_s, &clock)?;
            let (after_straight, _) = self.settled_poses(&clock)?;
            // Counter-clockwise: the right wheel forward, the left back.
            let w = TURN_WHEEL_CM_S;
            let omega = 2.0 * w / self.params.robot.wheel_base_cm;
            self.drive_for(k, (-w, w), TURN_RAD / omega, &clock)?;
            let (after_turn, _) = self.settled_poses(&clock)?;
            trials.push(Trial {
                driven: k,
                straight_cm,
                turn_rad: TURN_RAD,
                before,
                after_straight,
                after_turn,
            });
        }
        let ids: Vec<u32> = self.markers.iter().map(|m| m.0).collect();
        let markers: Vec<u32> = self.markers.iter().map(|m| m.1).collect();
        let report = motion_check::judge(&trials, &ids, &markers);
        self.report_motion_check(&report)?;
        if report.findings.is_empty() {
            Ok(report)
        } else {
            Err(LiveError::MotionCheck {
                findings: report.findings.iter().map(|f| f.to_string()).collect(),
            })
        }
    }

    /// Logs the check's figures and tells the console its outcome.
    fn report_motion_check(&mut self, report: &MotionReport) -> Result<(), LiveError> {
        let t_s = self.host_s();
        let findings: Vec<String> = report.findings.iter().map(|f| f.to_string()).collect();
        self.log(Record::MotionCheck {
            t_s,
            robots: report.robots.clone(),
            findings: findings.clone(),
        })?;
        let (level, text) = if findings.is_empty() {
            let moved: Vec<String> = report
                .robots
                .iter()
                .map(|m| {
                    format!(
                        "robot {} {:.1} cm, {:.0}°",
                        m.robot, m.moved_cm, m.turned_deg
                    )
                })
                .collect();
            (
                Level::Info,
                format!("motion check passed: {}", moved.join("; ")),
            )
        } else {
            (
                Level::Alarm,
                format!("motion check failed: {}", findings.join("; ")),
            )
        };
        self.tell(ConsoleEvent::Note { level, text })
    }

    /// The straight leg robot `k` has room for from `poses`: [`STRAIGHT_CM`] forward
    /// when its end (and the body around it) stays on the platform, clear of the
    /// walls, the other robots and a tracked beetle; else backward; else none (0).
    fn room_for_straight(&self, k: usize, poses: &[Pose], beetle: Option<Vec2>) -> f64 {
        let cfg = &self.params.robot;
        let arena = self.observer.arena();
        let clear = |to: Vec2| {
            let body = cfg.body_radius_cm + 1.0;
            arena.on_platform(to)
                && arena.wall_distance(to) >= body
                && poses
                    .iter()
                    .enumerate()
                    .all(|(j, p)| j == k || p.pos.dist_plain(to) >= 2.0 * body)
                && beetle.is_none_or(|b| b.dist_plain(to) >= cfg.beetle_clearance_cm)
        };
        let p = poses[k];
        [STRAIGHT_CM, -STRAIGHT_CM]
            .into_iter()
            .find(|&d| clear(p.pos + p.forward() * d) && clear(p.pos + p.forward() * (d / 2.0)))
            .unwrap_or(0.0)
    }

    /// Drives robot `k` at wheel speeds `(left, right)` cm/s for `experiment_s`, then
    /// stops it; the tracker is read meanwhile (and the signal watched).
    fn drive_for(
        &mut self,
        k: usize,
        (left, right): (f64, f64),
        experiment_s: f64,
        clock: &Clock,
    ) -> Result<(), LiveError> {
        if experiment_s <= 0.0 {
            return Ok(());
        }
        let (l, r) = (left * EPUCK_STEPS_PER_CM, right * EPUCK_STEPS_PER_CM);
        self.stopped = false;
        let result = self.parts.drivers[k].set_speeds(l, r);
        self.probe_command(k, &format!("speeds {l:.0} {r:.0}"), result)?;
        let until = clock.instant_at(clock.now_s() + experiment_s);
        self.watch_until(until)?;
        let result = self.parts.drivers[k].stop();
        self.probe_command(k, "stop", result)
    }

    /// Reads (and drops) what the tracker sends until `until`, watching the signal.
    fn watch_until(&mut self, until: Instant) -> Result<(), LiveError> {
        loop {
            if self.parts.interrupt.load(Ordering::SeqCst) {
                return Err(self.probe_interrupted());
            }
            let now = Instant::now();
            if now >= until {
                return Ok(());
            }
            let wait = (until - now).min(Duration::from_millis(10));
            self.parts.source.poll(wait)?;
        }
    }

    /// Every robot's pose captured after the robots stood for [`SETTLE_S`] (at most
    /// [`super::FIRST_POSES_WAIT_S`] wall s of waiting for them), and the beetle's
    /// position if it was seen meanwhile.
    fn settled_poses(&mut self, clock: &Clock) -> Result<(Vec<Pose>, Option<Vec2>), LiveError> {
        self.watch_until(clock.instant_at(clock.now_s() + SETTLE_S))?;
        let mut board = PoseBoard::new(self.markers.clone(), self.beetle_marker);
        board.require_after(Instant::now());
        let deadline = Instant::now() + Duration::from_secs_f64(super::FIRST_POSES_WAIT_S);
        let n = self.markers.len();
        loop {
            if self.parts.interrupt.load(Ordering::SeqCst) {
                return Err(self.probe_interrupted());
            }
            let received = self.parts.source.poll(Duration::from_millis(10))?;
            board.update(&received);
            let poses: Option<Vec<Pose>> = (0..n)
                .map(|k| board.robot(k).map(|p| p.arena_pose()))
                .collect();
            if let Some(poses) = poses {
                let beetle = board.beetle().map(|b| b.position());
                return Ok((poses, beetle));
            }
            if Instant::now() >= deadline {
                let mut missing = board.missing();
                missing.retain(|m| !m.starts_with("the beetle"));
                return Err(LiveError::NotTracked {
                    what: format!(
                        "{} (the motion check waited {} s)",
                        missing.join(", "),
                        super::FIRST_POSES_WAIT_S
                    ),
                });
            }
        }
    }

    /// A signal during the check: every robot halted, the check ends as an aborted
    /// `signal` (no episode was under way, so none is run again).
    fn probe_interrupted(&mut self) -> LiveError {
        self.halt("abort (Signal): Ctrl-C or SIGTERM during the motion check");
        LiveError::Aborted(Box::new(Aborted {
            kind: AbortKind::Signal,
            detail: "Ctrl-C or SIGTERM during the motion check".into(),
            iteration: 0,
            time_s: 0.0,
        }))
    }

    /// Logs one of the check's commands; a failed one is the check's error.
    fn probe_command(
        &mut self,
        k: usize,
        command: &str,
        result: Result<(), LiveError>,
    ) -> Result<(), LiveError> {
        let t_s = self.host_s();
        self.log(Record::Command {
            t_s,
            robot: k,
            command: command.to_string(),
            ok: result.is_ok(),
            error: result.as_ref().err().map(|e| e.to_string()),
        })?;
        result
    }
}
