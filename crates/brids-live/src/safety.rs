//! The safety rules as a pure state machine: given what the host knows at one instant
//! (when each robot and the beetle were last seen well, where they are, when each
//! robot last answered, operator and signal events), decide whether everything must
//! stop. It knows no clocks, sockets or robots, so every rule is tested exactly.
//!
//! Rules (docs/LIVE.md, "Safety"): everything stops (wheels and pumps of every robot)
//! when a robot or the beetle has had no good pose for longer than
//! `tracking_stale_s`, a robot's centre is more than `platform_margin_cm` beyond the
//! platform's edge, a robot's centre is closer than `min_beetle_distance_cm` to the
//! beetle's, a robot has not answered for `link_silent_s`, a command failed, or the
//! operator or a signal (Ctrl-C, SIGTERM) says so. A stop latches: only
//! [`Safety::rearm`] (the operator, between episodes) clears it, and only when no rule
//! is broken any more. Ages are measured from [`Safety::start`] for what was never seen.

use brids_geom::Vec2;
use serde::Serialize;

/// The limits, from the rig's `[safety]` and `[timeouts]`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Limits {
    /// Longest allowed gap between good poses, s.
    pub tracking_stale_s: f64,
    /// Longest allowed silence of a robot's link, s.
    pub link_silent_s: f64,
    /// Closest allowed robot-beetle centre distance, cm.
    pub min_beetle_distance_cm: f64,
    /// How far beyond the platform's edge a robot's centre may go, cm.
    pub platform_margin_cm: f64,
    /// The platform, cm.
    pub platform_width_cm: f64,
    /// The platform, cm.
    pub platform_height_cm: f64,
}

impl Limits {
    /// The limits a validated rig sets.
    pub fn from_rig(rig: &crate::rig::Rig) -> Self {
        let f = &rig.file;
        Self {
            tracking_stale_s: f.timeouts.tracking_stale_ms as f64 / 1000.0,
            link_silent_s: f.timeouts.link_silent_ms as f64 / 1000.0,
            min_beetle_distance_cm: f.safety.min_beetle_distance_cm,
            platform_margin_cm: f.safety.platform_margin_cm,
            platform_width_cm: rig.arena.width_cm(),
            platform_height_cm: rig.arena.height_cm(),
        }
    }
}

/// What one robot looks like to the host now.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RobotView {
    /// The robot's id.
    pub id: u32,
    /// When its last good pose arrived, s.
    pub last_pose_s: Option<f64>,
    /// Where that pose put it.
    pub position: Option<Vec2>,
    /// When it last answered a command, s.
    pub last_reply_s: Option<f64>,
}

/// What the beetle looks like to the host now.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct BeetleView {
    /// When its last good pose arrived, s.
    pub last_pose_s: Option<f64>,
    /// Where.
    pub position: Option<Vec2>,
}

/// Who a tracking rule is about.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Tracked {
    /// A robot, by id.
    Robot(u32),
    /// The beetle.
    Beetle,
}

/// Why everything stopped.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
#[serde(tag = "rule", rename_all = "snake_case")]
pub enum StopReason {
    /// No good pose for too long.
    StaleTracking {
        /// Of whom.
        who: Tracked,
        /// How long, s.
        age_s: f64,
    },
    /// A robot left the platform.
    OffPlatform {
        /// Which.
        robot: u32,
        /// Where, cm.
        at: Vec2,
    },
    /// A robot came too close to the beetle.
    TooCloseToBeetle {
        /// Which.
        robot: u32,
        /// Centre distance, cm.
        distance_cm: f64,
    },
    /// A robot stopped answering.
    SilentLink {
        /// Which.
        robot: u32,
        /// For how long, s.
        silent_s: f64,
    },
    /// A command to a robot failed (I/O error, rejection).
    LinkFailed {
        /// Which.
        robot: u32,
    },
    /// The operator's stop key.
    Operator,
    /// Ctrl-C or SIGTERM.
    Signal,
}

/// An event that is not a measurement.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Event {
    /// The operator pressed stop.
    OperatorStop,
    /// Ctrl-C or SIGTERM arrived.
    Signal,
    /// A command to this robot failed.
    CommandFailed(u32),
}

/// The machine's state.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum State {
    /// Not started: no command may move a robot.
    Idle,
    /// Robots may move.
    Running,
    /// Everything must stay stopped, for this reason, since this time (s).
    Stopped {
        /// The first rule broken.
        reason: StopReason,
        /// When.
        since_s: f64,
    },
}

impl State {
    /// Why everything stopped, or `None` while idle or running.
    pub fn stop_reason(self) -> Option<StopReason> {
        match self {
            State::Stopped { reason, .. } => Some(reason),
            _ => None,
        }
    }
}

/// The safety state machine.
#[derive(Debug, Clone)]
pub struct Safety {
    limits: Limits,
    state: State,
    started_s: f64,
}

impl Safety {
    /// A machine in [`State::Idle`].
    pub fn new(limits: Limits) -> Self {
        Self {
            limits,
            state: State::Idle,
            started_s: 0.0,
        }
    }

    /// The current state.
    pub fn state(&self) -> State {
        self.state
    }

    /// Whether robots may move now.
    pub fn may_move(&self) -> bool {
        self.state == State::Running
    }

    /// Starts an episode at `now_s`: ages of what was never seen count from here.
    pub fn start(&mut self, now_s: f64) {
        if self.state == State::Idle {
            self.state = State::Running;
            self.started_s = now_s;
        }
    }

    /// Feeds an event; returns the state after it.
    pub fn event(&mut self, now_s: f64, event: Event) -> State {
        let reason = match event {
            Event::OperatorStop => StopReason::Operator,
            Event::Signal => StopReason::Signal,
            Event::CommandFailed(robot) => StopReason::LinkFailed { robot },
        };
        self.stop(now_s, reason)
    }

    /// Checks every rule at `now_s`; returns the state after the check. The first
    /// broken rule (robots in order, then the beetle) is the reason recorded.
    pub fn check(&mut self, now_s: f64, robots: &[RobotView], beetle: &BeetleView) -> State {
        if self.state != State::Running {
            return self.state;
        }
        match self.broken_rule(now_s, robots, beetle, true) {
            Some(reason) => self.stop(now_s, reason),
            None => self.state,
        }
    }

    /// As [`Safety::check`] while the episode is paused: every robot is stopped
    /// already, so a link silent for longer than `link_silent_s` does not stop
    /// anything; it is returned instead, `(index in robots, silent_s)`, for the host to
    /// mark the link down and reconnect it at resume. Every other rule stops as in
    /// `check`.
    pub fn check_paused(
        &mut self,
        now_s: f64,
        robots: &[RobotView],
        beetle: &BeetleView,
    ) -> (State, Vec<(usize, f64)>) {
        let silent = robots
            .iter()
            .enumerate()
            .map(|(k, r)| (k, self.age(now_s, r.last_reply_s)))
            .filter(|&(_, s)| s > self.limits.link_silent_s)
            .collect();
        if self.state != State::Running {
            return (self.state, silent);
        }
        let state = match self.broken_rule(now_s, robots, beetle, false) {
            Some(reason) => self.stop(now_s, reason),
            None => self.state,
        };
        (state, silent)
    }

    /// Clears a stop (the operator, between episodes) if no rule is broken at `now_s`;
    /// the machine goes back to [`State::Idle`] until the next [`Safety::start`].
    /// Returns the rule still broken otherwise.
    pub fn rearm(
        &mut self,
        now_s: f64,
        robots: &[RobotView],
        beetle: &BeetleView,
    ) -> Result<(), StopReason> {
        let saved = self.started_s;
        self.started_s = now_s;
        match self.broken_rule(now_s, robots, beetle, true) {
            Some(reason) => {
                self.started_s = saved;
                Err(reason)
            }
            None => {
                self.state = State::Idle;
                Ok(())
            }
        }
    }

    fn stop(&mut self, now_s: f64, reason: StopReason) -> State {
        if !matches!(self.state, State::Stopped { .. }) {
            self.state = State::Stopped {
                reason,
                since_s: now_s,
            };
        }
        self.state
    }

    /// How long ago `last` was at `now_s`, s; what never happened counts from the
    /// start.
    fn age(&self, now_s: f64, last: Option<f64>) -> f64 {
        now_s - last.unwrap_or(self.started_s).max(self.started_s)
    }

    /// The first rule broken at `now_s`; the link-silence rule only with `links`.
    fn broken_rule(
        &self,
        now_s: f64,
        robots: &[RobotView],
        beetle: &BeetleView,
        links: bool,
    ) -> Option<StopReason> {
        let l = &self.limits;
        let age = |last: Option<f64>| self.age(now_s, last);
        for r in robots {
            let age_s = age(r.last_pose_s);
            if age_s > l.tracking_stale_s {
                return Some(StopReason::StaleTracking {
                    who: Tracked::Robot(r.id),
                    age_s,
                });
            }
            let silent_s = age(r.last_reply_s);
            if links && silent_s > l.link_silent_s {
                return Some(StopReason::SilentLink {
                    robot: r.id,
                    silent_s,
                });
            }
            let Some(at) = r.position else { continue };
            if !self.on_platform(at) {
                return Some(StopReason::OffPlatform { robot: r.id, at });
            }
            if let Some(b) = beetle.position {
                let distance_cm = (at - b).norm();
                if distance_cm < l.min_beetle_distance_cm {
                    return Some(StopReason::TooCloseToBeetle {
                        robot: r.id,
                        distance_cm,
                    });
                }
            }
        }
        let age_s = age(beetle.last_pose_s);
        (age_s > l.tracking_stale_s).then_some(StopReason::StaleTracking {
            who: Tracked::Beetle,
            age_s,
        })
    }

    fn on_platform(&self, p: Vec2) -> bool {
        let m = self.limits.platform_margin_cm;
        let l = &self.limits;
        (-m..=l.platform_width_cm + m).contains(&p.x)
            && (-m..=l.platform_height_cm + m).contains(&p.y)
    }
}

/// At most one command per `min_interval_s` to each robot, except stops, which always
/// go (a stop must never wait behind the limit).
#[derive(Debug, Clone)]
pub struct RateLimiter {
    min_interval_s: f64,
    last_sent_s: Vec<Option<f64>>,
}

/// What a command is, for the limiter.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Urgency {
    /// Wheel speeds, pump on: may be held back.
    Normal,
    /// Stop, pump off: always sent.
    Stop,
}

impl RateLimiter {
    /// A limiter for `robots` robots at `max_per_s` commands per second each.
    pub fn new(robots: usize, max_per_s: f64) -> Self {
        Self {
            min_interval_s: 1.0 / max_per_s,
            last_sent_s: vec![None; robots],
        }
    }

    /// Moves every command sent back by `by_s`: the host's clock was stopped for that
    /// long (a pause, whose heartbeat stops were stamped on the running clock), so
    /// that after it the intervals are what they were in time not paused.
    pub fn rewind(&mut self, by_s: f64) {
        for t in self.last_sent_s.iter_mut().flatten() {
            *t -= by_s;
        }
    }

    /// Whether a command to robot `index` may be sent at `now_s`; if so it is counted.
    pub fn allow(&mut self, index: usize, now_s: f64, urgency: Urgency) -> bool {
        let Some(last) = self.last_sent_s.get_mut(index) else {
            return false;
        };
        let ok = urgency == Urgency::Stop
            || last.is_none_or(|t| now_s - t >= self.min_interval_s - 1e-9);
        if ok {
            *last = Some(now_s);
        }
        ok
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const LIMITS: Limits = Limits {
        tracking_stale_s: 0.3,
        link_silent_s: 0.4,
        min_beetle_distance_cm: 8.0,
        platform_margin_cm: 2.0,
        platform_width_cm: 120.0,
        platform_height_cm: 90.0,
    };

    fn robot(id: u32, now_s: f64, x: f64, y: f64) -> RobotView {
        RobotView {
            id,
            last_pose_s: Some(now_s),
            position: Some(Vec2::new(x, y)),
            last_reply_s: Some(now_s),
        }
    }

    fn beetle(now_s: f64) -> BeetleView {
        BeetleView {
            last_pose_s: Some(now_s),
            position: Some(Vec2::new(60.0, 60.0)),
        }
    }

    fn running() -> Safety {
        let mut s = Safety::new(LIMITS);
        s.start(0.0);
        s
    }

    fn reason(state: State) -> StopReason {
        state.stop_reason().expect("stopped")
    }

    #[test]
    fn idle_until_started_and_running_while_all_is_well() {
        let mut s = Safety::new(LIMITS);
        assert!(!s.may_move());
        assert_eq!(
            s.check(0.1, &[robot(1, 0.1, 10.0, 10.0)], &beetle(0.1)),
            State::Idle
        );
        s.start(0.0);
        assert_eq!(
            s.check(0.2, &[robot(1, 0.2, 10.0, 10.0)], &beetle(0.2)),
            State::Running
        );
        assert!(s.may_move());
    }

    #[test]
    fn a_stale_robot_or_beetle_stops_everything() {
        let mut s = running();
        // Robot last seen at 1.0: at 1.31 its pose is 0.31 s old > 0.3.
        let r = robot(1, 1.0, 10.0, 10.0);
        assert_eq!(
            s.check(
                1.29,
                &[RobotView {
                    last_reply_s: Some(1.29),
                    ..r
                }],
                &beetle(1.29)
            ),
            State::Running
        );
        let state = s.check(
            1.31,
            &[RobotView {
                last_reply_s: Some(1.31),
                ..r
            }],
            &beetle(1.31),
        );
        let StopReason::StaleTracking { who, age_s } = reason(state) else {
            panic!()
        };
        assert_eq!(who, Tracked::Robot(1));
        assert!((age_s - 0.31).abs() < 1e-9);
        let mut s = running();
        let state = s.check(0.5, &[robot(1, 0.5, 10.0, 10.0)], &BeetleView::default());
        assert!(matches!(
            reason(state),
            StopReason::StaleTracking {
                who: Tracked::Beetle,
                ..
            }
        ));
    }

    #[test]
    fn never_seen_counts_from_the_start() {
        let mut s = Safety::new(LIMITS);
        s.start(10.0);
        let unseen = RobotView {
            id: 2,
            last_pose_s: None,
            position: None,
            last_reply_s: Some(10.2),
        };
        assert_eq!(s.check(10.2, &[unseen], &beetle(10.2)), State::Running);
        let state = s.check(
            10.35,
            &[RobotView {
                last_reply_s: Some(10.35),
                ..unseen
            }],
            &beetle(10.35),
        );
        assert!(matches!(
            reason(state),
            StopReason::StaleTracking {
                who: Tracked::Robot(2),
                ..
            }
        ));
    }

    #[test]
    fn a_silent_link_stops_everything() {
        let mut s = running();
        let r = RobotView {
            last_reply_s: Some(0.5),
            ..robot(3, 0.95, 10.0, 10.0)
        };
        // 0.95 - 0.5 = 0.45 s of silence > 0.4.
        let state = s.check(0.95, &[r], &beetle(0.95));
        let StopReason::SilentLink { robot, silent_s } = reason(state) else {
            panic!()
        };
        assert_eq!(robot, 3);
        assert!((silent_s - 0.45).abs() < 1e-9);
    }

    #[test]
    fn paused_a_silent_link_is_reported_not_a_stop_and_the_other_rules_still_stop() {
        let mut s = running();
        let quiet = |id, x| RobotView {
            last_reply_s: Some(0.5),
            ..robot(id, 0.95, x, 10.0)
        };
        let fine = robot(4, 0.95, 30.0, 10.0);
        // Robot 3 (index 0): 0.95 - 0.5 = 0.45 s > 0.4, reported; robot 4 answered now.
        let (state, silent) = s.check_paused(0.95, &[quiet(3, 10.0), fine], &beetle(0.95));
        assert_eq!(state, State::Running);
        assert_eq!(silent.len(), 1);
        assert_eq!(silent[0].0, 0);
        assert!((silent[0].1 - 0.45).abs() < 1e-9);
        // Off the platform while paused and silent: a stop, for the platform.
        let (state, silent) = s.check_paused(1.0, &[quiet(3, -10.0)], &beetle(1.0));
        assert!(matches!(
            reason(state),
            StopReason::OffPlatform { robot: 3, .. }
        ));
        assert_eq!(silent.len(), 1);
        // Once resumed, the same silence is the SilentLink stop (a fresh machine: the
        // stop above latched).
        let mut s = running();
        s.check_paused(0.95, &[quiet(3, 10.0)], &beetle(0.95));
        let state = s.check(0.95, &[quiet(3, 10.0)], &beetle(0.95));
        assert!(matches!(
            reason(state),
            StopReason::SilentLink { robot: 3, .. }
        ));
    }

    #[test]
    fn leaving_the_platform_beyond_the_margin_stops_everything() {
        // x = -1.9 is inside the 2 cm margin; x = -2.1 and y = 92.5 are not.
        let mut s = running();
        assert_eq!(
            s.check(1.0, &[robot(1, 1.0, -1.9, 10.0)], &beetle(1.0)),
            State::Running
        );
        for (x, y) in [(-2.1, 10.0), (50.0, 92.5), (122.5, 40.0), (50.0, -3.0)] {
            let mut s = running();
            let state = s.check(1.0, &[robot(1, 1.0, x, y)], &beetle(1.0));
            assert_eq!(
                reason(state),
                StopReason::OffPlatform {
                    robot: 1,
                    at: Vec2::new(x, y)
                }
            );
        }
    }

    #[test]
    fn coming_too_close_to_the_beetle_stops_everything() {
        let mut s = running();
        // Beetle at (60, 60); robot at (66, 60): 6 cm < 8. At (68, 60): 8 cm, allowed.
        assert_eq!(
            s.check(1.0, &[robot(1, 1.0, 68.0, 60.0)], &beetle(1.0)),
            State::Running
        );
        let state = s.check(1.1, &[robot(1, 1.1, 66.0, 60.0)], &beetle(1.1));
        assert_eq!(
            reason(state),
            StopReason::TooCloseToBeetle {
                robot: 1,
                distance_cm: 6.0
            }
        );
    }

    #[test]
    fn operator_signal_and_failed_commands_stop_everything_and_the_first_reason_sticks() {
        for (event, expected) in [
            (Event::OperatorStop, StopReason::Operator),
            (Event::Signal, StopReason::Signal),
            (Event::CommandFailed(2), StopReason::LinkFailed { robot: 2 }),
        ] {
            let mut s = running();
            assert_eq!(reason(s.event(0.5, event)), expected);
            // A later rule does not overwrite the first reason, and the stop latches.
            let state = s.check(0.6, &[robot(1, 0.6, -50.0, 0.0)], &beetle(0.6));
            assert_eq!(
                state,
                State::Stopped {
                    reason: expected,
                    since_s: 0.5
                }
            );
            assert!(!s.may_move());
        }
    }

    #[test]
    fn rearming_needs_every_rule_satisfied() {
        let mut s = running();
        s.event(1.0, Event::OperatorStop);
        let off = robot(1, 2.0, 130.0, 10.0);
        assert!(matches!(
            s.rearm(2.0, &[off], &beetle(2.0)),
            Err(StopReason::OffPlatform { .. })
        ));
        assert!(matches!(s.state(), State::Stopped { .. }));
        s.rearm(3.0, &[robot(1, 3.0, 10.0, 10.0)], &beetle(3.0))
            .unwrap();
        assert_eq!(s.state(), State::Idle);
        s.start(3.0);
        assert!(s.may_move());
    }

    /// With checks at the control period, a stale pose is caught at the first check
    /// after the limit: never later than limit + one period after the last pose.
    #[test]
    fn staleness_is_caught_within_one_control_period_of_the_limit() {
        for period_s in [0.02, 0.05, 0.1] {
            for stale_s in [0.1, 0.15, 0.3] {
                let limits = Limits {
                    tracking_stale_s: stale_s,
                    ..LIMITS
                };
                let mut s = Safety::new(limits);
                s.start(0.0);
                let last_pose_s = 1.0;
                let mut k = 0;
                let stopped_at = loop {
                    let now = k as f64 * period_s;
                    let seen = now.min(last_pose_s);
                    let r = RobotView {
                        last_reply_s: Some(now),
                        ..robot(1, seen, 10.0, 10.0)
                    };
                    if let State::Stopped { since_s, .. } = s.check(now, &[r], &beetle(now)) {
                        break since_s;
                    }
                    k += 1;
                };
                assert!(
                    stopped_at > last_pose_s + stale_s - 1e-9,
                    "{period_s} {stale_s}: {stopped_at}"
                );
                assert!(
                    stopped_at <= last_pose_s + stale_s + period_s + 1e-9,
                    "{period_s} {stale_s}: {stopped_at}"
                );
            }
        }
    }

    #[test]
    fn the_rate_limiter_holds_back_commands_but_never_stops() {
        // 10 per second: one per 0.1 s per robot.
        let mut r = RateLimiter::new(2, 10.0);
        assert!(r.allow(0, 0.0, Urgency::Normal));
        assert!(!r.allow(0, 0.05, Urgency::Normal));
        assert!(
            r.allow(1, 0.05, Urgency::Normal),
            "robots are limited separately"
        );
        assert!(r.allow(0, 0.06, Urgency::Stop));
        assert!(!r.allow(0, 0.1, Urgency::Normal), "the stop at 0.06 counts");
        assert!(r.allow(0, 0.16, Urgency::Normal));
        assert!(!r.allow(5, 1.0, Urgency::Stop), "no such robot");
    }

    #[test]
    fn a_rewound_limiter_counts_intervals_on_the_clock_that_was_stopped() {
        // A stop at 5.0 on the running clock during a 3 s pause; the clock resumes at
        // 2.0 (its reading when the pause began). Rewound by 3 s, the stop was at 2.0:
        // a command at 2.05 is too soon (0.05 < 0.1), one at 2.1 goes. Not rewound, no
        // command would go until 5.1.
        let mut r = RateLimiter::new(1, 10.0);
        assert!(r.allow(0, 5.0, Urgency::Stop));
        let mut stale = r.clone();
        r.rewind(3.0);
        assert!(!r.allow(0, 2.05, Urgency::Normal));
        assert!(r.allow(0, 2.1, Urgency::Normal));
        assert!(!stale.allow(0, 2.1, Urgency::Normal));
    }
}
