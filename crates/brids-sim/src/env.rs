//! The environment: `reset(seed, beetles)` and `step(actions)` (docs/PAPER.md §5, §9).

use crate::SimError;
use crate::beetle::{Beetle, BeetleTraits, Behaviour, Source};
use crate::config::{RobotConfig, SimParams};
use crate::robot::{self, Disc, Nav, Phase, Robot, standing_discs};
use crate::trajectory::{BeetleFrame, Frame, RobotFrame, TrajPhase, Trajectory};
use brids_env::{
    ActionRules, Arena, BeetleObs, Choice, Observation, ParkRules, Snapshot, Status, Step,
    Truncation,
};
use brids_geom::{
    ActionSet, Pose, Vec2, deg, point_segment_distance_sq, trig, wrap_angle, wrap_angle_near,
};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Stalls after which a travelling robot gives up and stops where it is in this iteration.
const MAX_REPLANS: u32 = 6;
/// A travelling robot that has not come 1 cm closer to its point for this long stalls, s.
const STALL_S: f64 = 2.0;
/// A travelling robot whose moves have been refused for this long stalls, s.
const BLOCKED_S: f64 = 0.25;

#[inline]
fn sq(x: f64) -> f64 {
    x * x
}

/// Whole control steps in `s` seconds (at least one).
fn ticks_in(s: f64, dt: f64) -> u32 {
    ((s / dt + 0.5) as u32).max(1)
}

/// The arena simulator. One `Env` runs one episode at a time; it owns its random
/// generator, seeded at every `reset`, so two runs with one seed are identical.
#[derive(Debug, Clone)]
pub struct Env {
    arena: Arena,
    params: SimParams,
    actions: ActionSet,
    n_robots: usize,
    nav: Nav,
    rng: ChaCha8Rng,
    beetles: Vec<Beetle>,
    robots: Vec<Robot>,
    fields: Vec<usize>,
    contact: Vec<bool>,
    discs: Vec<Disc>,
    sources: Vec<Source>,
    iteration: u32,
    tick: u64,
    time_s: f64,
    still_iterations: u32,
    status: Status,
    started: bool,
    shocks_total: u32,
    recording: bool,
    trajectory: Option<Trajectory>,
    /// Robot positions at the start of the current control step (contacts are tested
    /// along the way each robot moved, not only where it ended).
    tick_start: Vec<Vec2>,
    /// `BLOCKED_S` and `STALL_S` in control steps.
    blocked_limit: u32,
    stall_limit: u32,
    /// Accept [`Choice::Hold`] (action index = the action count). Default false.
    hold_allowed: bool,
    /// Where a holder goes: `None` stays where it stands (Hold); `Some` parks it out of
    /// the beetle's way ([`Arena::parking_point`]). Default `None`.
    park: Option<ParkRules>,
    /// The last feasibility mask and the bits of beetle 0's pose it was computed for:
    /// a beetle that has not moved over an iteration (a hidden or idle one) has the same
    /// mask, which then costs no 24 free-space and line-of-sight tests.
    mask_memo: Option<([u64; 3], Vec<bool>)>,
}

impl Env {
    /// An environment for `n_robots` robots on `arena` with action set `action_set`
    /// (actions are relative to beetle 0). The number of beetles comes with `reset`.
    pub fn new(
        arena: Arena,
        params: SimParams,
        n_robots: usize,
        action_set: ActionSet,
    ) -> Result<Env, SimError> {
        if n_robots == 0 {
            return Err(SimError::BadCall(
                "an environment needs at least one robot".into(),
            ));
        }
        let nav = Nav::new(&arena, &params.robot);
        let dt = params.timing.control_period_s;
        Ok(Env {
            tick_start: Vec::new(),
            blocked_limit: ticks_in(BLOCKED_S, dt),
            stall_limit: ticks_in(STALL_S, dt),
            arena,
            params,
            actions: action_set,
            n_robots,
            nav,
            rng: ChaCha8Rng::seed_from_u64(0),
            beetles: Vec::new(),
            robots: Vec::new(),
            fields: Vec::new(),
            contact: Vec::new(),
            discs: Vec::new(),
            sources: Vec::new(),
            iteration: 0,
            tick: 0,
            time_s: 0.0,
            still_iterations: 0,
            status: Status::Running,
            started: false,
            shocks_total: 0,
            recording: false,
            trajectory: None,
            hold_allowed: false,
            park: None,
            mask_memo: None,
        })
    }

    /// Accepts (or refuses, the default) the opt-in [`Choice::Hold`] in `step`.
    pub fn set_hold_allowed(&mut self, allowed: bool) {
        self.hold_allowed = allowed;
    }

    /// Makes a holding robot park out of the beetle's way (`Some`: it drives, pump off,
    /// to [`Arena::parking_point`] and stands there) or stay where it is (`None`, the
    /// default).
    pub fn set_park(&mut self, park: Option<ParkRules>) {
        self.park = park;
    }

    /// The arena.
    pub fn arena(&self) -> &Arena {
        &self.arena
    }

    /// The parameters.
    pub fn params(&self) -> &SimParams {
        &self.params
    }

    /// The action set.
    pub fn action_set(&self) -> &ActionSet {
        &self.actions
    }

    /// Number of robots.
    pub fn n_robots(&self) -> usize {
        self.n_robots
    }

    /// Episode time, s.
    pub fn time_s(&self) -> f64 {
        self.time_s
    }

    /// Iterations completed.
    pub fn iteration(&self) -> u32 {
        self.iteration
    }

    /// Where the current episode stands.
    pub fn status(&self) -> Status {
        self.status
    }

    /// The static rule for action points, from `episode.action_wall_clearance_cm` and
    /// `episode.action_line_of_sight`.
    pub fn action_rules(&self) -> ActionRules {
        let e = &self.params.episode;
        ActionRules {
            wall_clearance_cm: e.action_wall_clearance_cm,
            line_of_sight: e.action_line_of_sight,
        }
    }

    /// Shocks (robot–beetle contacts) so far in this episode.
    pub fn shocks(&self) -> u32 {
        self.shocks_total
    }

    /// The hidden behaviour state of beetle `b` (ground truth for analysis and plots; a
    /// camera cannot see it, so learners must not use it). `None` before `reset` or for
    /// a beetle that does not exist.
    pub fn beetle_behaviour(&self, b: usize) -> Option<Behaviour> {
        self.beetles.get(b).map(|x| x.state)
    }

    /// Record a trajectory (every control step) from the next `reset` on.
    pub fn set_recording(&mut self, on: bool) {
        self.recording = on;
        if !on {
            self.trajectory = None;
        }
    }

    /// The trajectory of the current episode, when recording.
    pub fn trajectory(&self) -> Option<&Trajectory> {
        self.trajectory.as_ref()
    }

    /// Takes the trajectory of the current episode out of the environment.
    pub fn take_trajectory(&mut self) -> Option<Trajectory> {
        self.trajectory.take()
    }

    /// Starts an episode: seeds the generator with `seed`, places the beetles (one per
    /// entry of `beetles`, with those traits; beetle 0 is the target) and the robots.
    pub fn reset(&mut self, seed: u64, beetles: &[BeetleTraits]) -> Result<Observation, SimError> {
        if beetles.is_empty() {
            return Err(SimError::BadCall("reset needs at least one beetle".into()));
        }
        self.rng = ChaCha8Rng::seed_from_u64(seed);
        start_beetles(
            &self.arena,
            &self.params,
            beetles,
            &mut self.rng,
            &mut self.beetles,
        );
        self.fields.clear();
        for b in &self.beetles {
            self.fields.push(self.arena.start_field(b.pose.pos));
        }
        self.place_robots();
        self.contact.clear();
        self.contact
            .resize(self.n_robots * self.beetles.len(), false);
        self.iteration = 0;
        self.tick = 0;
        self.time_s = 0.0;
        self.still_iterations = 0;
        self.status = Status::Running;
        self.started = true;
        self.shocks_total = 0;
        self.trajectory = self
            .recording
            .then(|| Trajectory::new(self.n_robots, self.beetles.len()));
        self.record(TrajPhase::Start);
        self.refresh_mask_memo();
        Ok(self.observation())
    }

    fn place_robots(&mut self) {
        start_robots(
            &self.arena,
            &self.beetles,
            self.n_robots,
            &mut self.rng,
            &mut self.robots,
        );
    }

    /// The current observation.
    pub fn observation(&self) -> Observation {
        let mask = self.feasible_mask();
        Observation {
            now: self.snapshot(),
            feasible: vec![mask; self.n_robots],
            iteration: self.iteration,
        }
    }

    /// The static feasibility of every action around beetle 0 now.
    pub fn feasible_mask(&self) -> Vec<bool> {
        let Some(b0) = self.beetles.first() else {
            return vec![false; self.actions.len()];
        };
        match &self.mask_memo {
            Some((key, mask)) if *key == pose_bits(&b0.pose) => mask.clone(),
            _ => self
                .action_rules()
                .mask(&self.arena, &self.actions, &b0.pose),
        }
    }

    /// Brings the memo of [`Env::feasible_mask`] up to beetle 0's pose now.
    fn refresh_mask_memo(&mut self) {
        let Some(b0) = self.beetles.first() else {
            return;
        };
        let key = pose_bits(&b0.pose);
        if self.mask_memo.as_ref().is_none_or(|(k, _)| *k != key) {
            let mask = self
                .action_rules()
                .mask(&self.arena, &self.actions, &b0.pose);
            self.mask_memo = Some((key, mask));
        }
    }

    /// Every pose now, with each beetle's field and sub-goal as of the last iteration
    /// boundary.
    fn snapshot(&self) -> Snapshot {
        Snapshot {
            time_s: self.time_s,
            beetles: self
                .beetles
                .iter()
                .zip(&self.fields)
                .map(|(b, &f)| BeetleObs {
                    pose: b.pose,
                    field: f,
                    subgoal: self.arena.subgoal(f),
                })
                .collect(),
            robots: self.robots.iter().map(|r| r.pose).collect(),
        }
    }

    /// Runs one iteration: every robot drives to its action point (`actions[k]`, an
    /// index into the action set, relative to beetle 0 now), then all pumps blow for
    /// `timing.spray_s`. An infeasible action is replaced by the nearest feasible action
    /// point (see [`Step::clamped`]). The opt-in action index `actions.len()`
    /// ([`Choice::Hold`]) keeps a robot where it is with its pump off for the iteration
    /// (its target is its position; others plan around it; contacts still shock).
    pub fn step(&mut self, actions: &[usize]) -> Result<Step, SimError> {
        if !self.started {
            return Err(SimError::BadCall("call reset before step".into()));
        }
        if !self.status.is_running() {
            return Err(SimError::EpisodeOver);
        }
        if actions.len() != self.n_robots {
            return Err(SimError::BadCall(format!(
                "step got {} actions for {} robots",
                actions.len(),
                self.n_robots
            )));
        }
        if let Some(&a) = actions
            .iter()
            .find(|&&a| match Choice::decode(&self.actions, a) {
                Some(Choice::Point(_)) => false,
                Some(Choice::Hold) => !self.hold_allowed,
                None => true,
            })
        {
            let hold = if self.hold_allowed { " or Hold" } else { "" };
            return Err(SimError::BadCall(format!(
                "action {a} is out of range 0..{}{hold}",
                self.actions.len()
            )));
        }
        let iter_start_time = self.time_s;
        let b0_start = self.beetles[0].pose.pos;
        let rules = self.action_rules();
        let b0 = self.beetles[0].pose;
        let mut targets = Vec::with_capacity(self.n_robots);
        let mut clamped = Vec::with_capacity(self.n_robots);
        for (k, &a) in actions.iter().enumerate() {
            if Choice::is_hold(&self.actions, a) {
                // Hold: its target is where it stands (always allowed), or with parking
                // the spot out of the way, clear of the earlier robots' points.
                let here = self.robots[k].pose.pos;
                targets.push(match &self.park {
                    None => here,
                    Some(rules) => {
                        self.arena
                            .parking_point(rules, here, b0.pos, self.fields[0], &targets)
                    }
                });
                clamped.push(false);
                continue;
            }
            let p = self.actions.point(&b0, a);
            if rules.allows(&self.arena, &b0, p) {
                targets.push(p);
                clamped.push(false);
            } else {
                targets.push(rules.replacement(&self.arena, &self.actions, &b0, p));
                clamped.push(true);
            }
        }
        // Prioritised planning: every robot plans around the points where the others will
        // stand (their keep-out discs), so that no route runs through a parked robot.
        let keep_out = 2.0 * self.params.robot.body_radius_cm + self.params.robot.robot_gap_cm;
        let n_b = self.beetles.len();
        for (k, r) in self.robots.iter_mut().enumerate() {
            // The heading's unit vector from the angle itself (it is advanced by rotations
            // within the iteration).
            r.fwd = r.pose.forward();
            r.route_idx = 0;
            r.detour = None;
            r.blocked_ticks = 0;
            r.best_dist = f64::INFINITY;
            r.stall_ticks = 0;
            r.replans = 0;
            r.arrived = false;
            r.phase = Phase::Moving;
            r.holding = Choice::is_hold(&self.actions, actions[k]);
            if r.holding && targets[k] == r.pose.pos {
                // Hold (or parked already): no travel, no aiming; it stands as an
                // obstacle. A parking holder plans its route like any robot and skips
                // the aiming when it gets there.
                r.route.clear();
                r.arrived = true;
                r.phase = Phase::Ready;
                continue;
            }
            standing_discs(&targets, k, keep_out, n_b, &mut self.discs);
            if self.discs.is_empty() {
                self.nav
                    .plan(&self.arena, r.pose.pos, targets[k], &mut r.route);
            } else {
                // Without such a route it plans around the static obstacles only.
                self.nav.plan_with_discs(
                    &self.arena,
                    r.pose.pos,
                    targets[k],
                    &self.discs,
                    &mut r.route,
                );
            }
        }
        let shocks_before = self.shocks_total;
        let dt = self.params.timing.control_period_s;

        // Travel.
        let max_travel_ticks = (self.params.robot.max_travel_s / dt).round() as u64;
        let mut ticks = 0;
        while self.status.is_running()
            && ticks < max_travel_ticks
            && self.robots.iter().any(|r| r.phase != Phase::Ready)
        {
            self.tick_once(false);
            ticks += 1;
        }
        let arrived = self.robots.iter().map(|r| r.arrived).collect();
        let t_s = self.snapshot();
        let travel_s = self.time_s - iter_start_time;

        // Spray.
        if self.status.is_running() {
            for r in &mut self.robots {
                r.pump_on = !r.holding; // a holding robot keeps its pump off
                r.phase = Phase::Ready;
                r.settled = false;
            }
            let spray_ticks = (self.params.timing.spray_s / dt).round() as u64;
            let per_beetle = self.params.ticks_per_beetle_step() as u64;
            let cap_tick = (self.params.episode.max_time_s / dt - 1e-9).ceil() as u64;
            let mut done = 0;
            while done < spray_ticks {
                // With every robot settled (aimed, not too close) and nothing recorded,
                // the control steps before the next beetle step change nothing: skip
                // them (the results are bit-for-bit those of stepping through).
                if self.trajectory.is_none() && self.robots.iter().all(|r| r.settled || r.holding) {
                    let next_beetle = (self.tick / per_beetle + 1) * per_beetle;
                    let skip = (next_beetle - 1 - self.tick)
                        .min(spray_ticks - done - 1)
                        .min(cap_tick.saturating_sub(self.tick + 1));
                    self.tick += skip;
                    done += skip;
                }
                self.tick_once(true);
                done += 1;
                if !self.status.is_running() {
                    break;
                }
            }
            for r in &mut self.robots {
                r.pump_on = false;
            }
        }
        let spray_s = self.time_s - t_s.time_s;
        self.iteration += 1;

        // Episode-end rules that look at whole iterations.
        if self.status.is_running() {
            let moved = self.beetles[0].pose.pos.dist_plain(b0_start);
            if moved <= self.params.episode.exhausted_displacement_cm {
                self.still_iterations += 1;
            } else {
                self.still_iterations = 0;
            }
            if self.still_iterations >= self.params.episode.exhausted_iterations {
                self.status = Status::Truncated(Truncation::Exhausted);
            } else if self.iteration >= self.params.episode.max_iterations {
                self.status = Status::Truncated(Truncation::IterationCap);
            }
        }
        for (b, f) in self.beetles.iter().zip(&mut self.fields) {
            *f = self.arena.field_after(b.pose.pos, *f);
        }
        self.record(TrajPhase::End);
        self.refresh_mask_memo();
        Ok(Step {
            t_s,
            observation: self.observation(),
            status: self.status,
            travel_s,
            spray_s,
            targets,
            clamped,
            arrived,
            shocks: self.shocks_total - shocks_before,
        })
    }

    /// One control step: robots move (or aim), beetles live every `beetle_dt_s`,
    /// contacts shock, end conditions are checked.
    fn tick_once(&mut self, spraying: bool) {
        let cfg = &self.params.robot;
        let dt = self.params.timing.control_period_s;
        let (blocked_limit, stall_limit) = (self.blocked_limit, self.stall_limit);
        let n_b = self.beetles.len();
        let aim_tol = deg(cfg.aim_tolerance_deg);
        let b0 = self.beetles[0].pose.pos;
        self.tick_start.clear();
        self.tick_start
            .extend(self.robots.iter().map(|r| r.pose.pos));
        for k in 0..self.robots.len() {
            let pose = self.robots[k].pose;
            let idle = if self.robots[k].holding {
                // Hold: it keeps still all iteration; parking, it travels to its spot
                // and then keeps still.
                spraying || self.robots[k].phase == Phase::Ready
            } else if spraying {
                self.robots[k].settled
            } else {
                self.robots[k].phase == Phase::Ready
            };
            if idle {
                continue;
            }
            // The heading's unit vector, for the controller and the integrator.
            let fwd = self.robots[k].fwd;
            let wheels = if spraying {
                let to_b = b0 - pose.pos;
                let err = wrap_angle_near(to_b.angle() - pose.heading_rad);
                let close = to_b.norm_plain() < cfg.spray_keep_distance_cm;
                if close {
                    // Back away along the jet axis, steering to stay aimed.
                    let (l, r) = robot::turn_toward(err, cfg);
                    let v = -cfg.cruise_speed_cm_s * trig::cos(err).max(0.0);
                    (l + v, r + v)
                } else if !cfg.track_during_spray || err.abs() <= aim_tol {
                    self.robots[k].settled = true;
                    continue;
                } else {
                    robot::turn_toward(err, cfg)
                }
            } else {
                match self.robots[k].phase {
                    Phase::Ready => continue, // (idle: skipped above)
                    Phase::Aiming if self.robots[k].holding => {
                        // Parked: no aiming, the pump stays off.
                        self.robots[k].phase = Phase::Ready;
                        continue;
                    }
                    Phase::Aiming => {
                        let err = wrap_angle_near((b0 - pose.pos).angle() - pose.heading_rad);
                        if err.abs() <= aim_tol {
                            self.robots[k].phase = Phase::Ready;
                            continue;
                        }
                        robot::turn_toward(err, cfg)
                    }
                    Phase::Moving => {
                        let goal = self.robots[k].goal();
                        // Its point has come too near a moving beetle: stop short.
                        // (Squared distances throughout: no square roots on the hot path.)
                        let near_beetle = self.beetles.iter().any(|b| {
                            b.pose.pos.dist_sq(goal) < sq(cfg.beetle_clearance_cm)
                                && b.pose.pos.dist_sq(pose.pos) < sq(cfg.stop_near_beetle_cm)
                        });
                        let at_goal = pose.pos.dist_sq(goal) <= sq(cfg.arrive_tolerance_cm);
                        if at_goal || near_beetle {
                            self.robots[k].arrived = at_goal || !near_beetle;
                            self.robots[k].phase = Phase::Aiming;
                            continue;
                        }
                        self.discs.clear();
                        for (i, b) in self.beetles.iter().enumerate() {
                            self.discs.push(Disc {
                                center: b.pose.pos,
                                radius: cfg.beetle_clearance_cm,
                                id: i,
                                robot: false,
                                priority: false,
                            });
                        }
                        for (j, other) in self.robots.iter().enumerate() {
                            if j != k {
                                self.discs.push(Disc {
                                    center: other.pose.pos,
                                    radius: 2.0 * cfg.body_radius_cm + cfg.robot_gap_cm,
                                    id: n_b + j,
                                    robot: true,
                                    priority: j < k && other.phase == Phase::Moving,
                                });
                            }
                        }
                        let aim = robot::steer_point(
                            &mut self.robots[k],
                            &self.nav,
                            &self.arena,
                            &self.discs,
                        );
                        let last = aim == goal;
                        robot::drive_toward(&pose, fwd, aim, last, cfg)
                    }
                }
            };
            move_robot(
                &self.arena,
                &self.nav,
                &mut self.robots,
                k,
                (pose, fwd),
                wheels,
                dt,
                cfg,
                &mut self.rng,
            );
            let r = &mut self.robots[k];
            if !spraying && r.phase == Phase::Moving {
                // Unsticking: a robot whose moves keep being refused, or that has not
                // come 1 cm closer to its point for 2 s, replans from where it is and
                // tries the other side of what it is going round.
                // (Compared squared; the root only when the best improves.)
                let d2 = r.pose.pos.dist_sq(r.goal());
                let better = r.best_dist - 1.0;
                if better > 0.0 && d2 < better * better {
                    r.best_dist = d2.sqrt();
                    r.stall_ticks = 0;
                } else {
                    r.stall_ticks += 1;
                }
                if r.blocked_ticks >= blocked_limit || r.stall_ticks >= stall_limit {
                    r.blocked_ticks = 0;
                    r.stall_ticks = 0;
                    r.best_dist = d2.sqrt();
                    r.replans += 1;
                    r.detour = r.detour.map(|(s, id)| (-s, id));
                    let goal = r.goal();
                    r.route_idx = 0;
                    let found = self.nav.plan_with_discs(
                        &self.arena,
                        r.pose.pos,
                        goal,
                        &self.discs,
                        &mut r.route,
                    );
                    // Deadlock breaker: after MAX_REPLANS stalls in one iteration the
                    // robot stops where it is rather than circling until the time limit.
                    if !found || r.replans > MAX_REPLANS {
                        // Its point cannot be reached without passing closer to a beetle
                        // than the clearance (a beetle near a corner, say): stop here.
                        r.phase = Phase::Aiming;
                        r.arrived = false;
                    }
                }
            }
        }
        self.tick += 1;
        self.time_s = self.tick as f64 * dt;
        if self.tick % self.params.ticks_per_beetle_step() as u64 == 0 {
            beetles_live(
                &self.params,
                &self.arena,
                &mut self.robots,
                &mut self.beetles,
                &mut self.sources,
                &mut self.rng,
            );
            if let Some(t) = self.arena.termination(self.beetles[0].pose.pos) {
                self.status = Status::Terminated(t);
            }
        }
        // Contacts shock the beetle on their first control step. A robot touches when its
        // path over the step (start to end) comes within the contact distance, so that
        // a contact does not depend on where the control steps happen to sample it.
        self.shocks_total += shock_contacts(
            &self.params,
            &mut self.beetles,
            &self.robots,
            &self.tick_start,
            &mut self.contact,
            &mut self.rng,
        );
        if self.status.is_running() && self.time_s >= self.params.episode.max_time_s - 1e-9 {
            self.status = Status::Truncated(Truncation::TimeCap);
        }
        self.record(if spraying {
            TrajPhase::Spray
        } else {
            TrajPhase::Travel
        });
    }

    /// Records a frame when recording (inlined so that the common case costs a test).
    #[inline]
    fn record(&mut self, phase: TrajPhase) {
        if self.trajectory.is_some() {
            self.record_frame(phase);
        }
    }

    fn record_frame(&mut self, phase: TrajPhase) {
        let Some(t) = self.trajectory.as_mut() else {
            return;
        };
        t.frames.push(Frame {
            time_s: self.time_s,
            iteration: self.iteration,
            phase,
            robots: self
                .robots
                .iter()
                .map(|r| RobotFrame {
                    pose: r.pose,
                    pump_on: r.pump_on,
                })
                .collect(),
            beetles: self
                .beetles
                .iter()
                .map(|b| BeetleFrame {
                    pose: b.pose,
                    behaviour: b.state,
                    fear: b.fear,
                    adaptation: b.adaptation,
                })
                .collect(),
        });
    }
}

/// Places `n_robots` robots in the arena's robot start area by the start rules
/// (docs/PAPER.md §2): random feasible points, each at least the start distances from the
/// beetles and the robots placed before it (the best point of 10 000 tries when none is),
/// with random headings; `robots` is cleared first. Shared by [`Env::reset`] and
/// [`crate::physical::PhysicalWorld::place`].
pub(crate) fn start_robots(
    arena: &Arena,
    beetles: &[Beetle],
    n_robots: usize,
    rng: &mut ChaCha8Rng,
    robots: &mut Vec<Robot>,
) {
    let rs = &arena.config().start.robots;
    let area = &arena.areas()[arena.robot_start_area()].shape;
    let (lo, hi) = bbox(area.vertices());
    robots.clear();
    for _ in 0..n_robots {
        let mut best: Option<(f64, Vec2)> = None;
        for _try in 0..10_000 {
            let p = Vec2::new(
                lo.x + rng.random::<f64>() * (hi.x - lo.x),
                lo.y + rng.random::<f64>() * (hi.y - lo.y),
            );
            if !area.contains(p) || !arena.point_feasible(p, rs.wall_clearance_cm) {
                continue;
            }
            // Slack: how far the tightest distance rule is satisfied.
            let mut slack = beetles
                .iter()
                .map(|b| b.pose.pos.dist_plain(p) - rs.min_beetle_distance_cm)
                .fold(f64::INFINITY, f64::min);
            for r in robots.iter() {
                slack = slack.min(r.pose.pos.dist_plain(p) - rs.min_robot_distance_cm);
            }
            if slack >= 0.0 {
                best = Some((slack, p));
                break;
            }
            if best.is_none_or(|(s, _)| slack > s) {
                best = Some((slack, p));
            }
        }
        // The start area is validated to exist; with no free point at all (a tiny
        // user area), fall back to the area's first vertex moved toward its centre.
        let p = best.map(|(_, p)| p).unwrap_or((lo + hi) * 0.5);
        let h = rng.random::<f64>() * std::f64::consts::TAU;
        robots.push(Robot::new(Pose {
            pos: p,
            heading_rad: wrap_angle(h),
        }));
    }
}

/// Places one beetle per entry of `beetles` (with those traits) round the arena's beetle
/// start by the start rules (uniform jitter, the start heading or a random one), drawing
/// from `rng`; `out` is cleared first. Shared by [`Env::reset`] and
/// [`crate::physical::PhysicalWorld::place`].
pub(crate) fn start_beetles(
    arena: &Arena,
    params: &SimParams,
    beetles: &[BeetleTraits],
    rng: &mut ChaCha8Rng,
    out: &mut Vec<Beetle>,
) {
    let start = &arena.config().start.beetle;
    let center = Vec2::new(start.center_cm[0], start.center_cm[1]);
    let j = start.jitter_cm;
    let fixed_heading = start.heading_deg.map(deg);
    out.clear();
    for traits in beetles {
        let dx = (rng.random::<f64>() * 2.0 - 1.0) * j;
        let dy = (rng.random::<f64>() * 2.0 - 1.0) * j;
        let h = fixed_heading.unwrap_or_else(|| rng.random::<f64>() * std::f64::consts::TAU);
        let pose = Pose {
            pos: center + Vec2::new(dx, dy),
            heading_rad: wrap_angle(h),
        };
        let b = Beetle::new(pose, *traits, params.beetle(), rng);
        out.push(b);
    }
}

/// One control step of robot `k`'s motion from `(pose, fwd)` (its pose and heading unit
/// vector at the step's start) under `wheels` (left, right, cm/s): integrated with the
/// wheel noise drawn from `rng`. The move is refused when it would bring the body into a
/// wall or a restricted zone, or closer to another robot's body than touching; a refused
/// move still turns. Counts refused moves in `blocked_ticks`. Shared by the simulated
/// iteration and [`crate::physical::PhysicalWorld`].
#[allow(clippy::too_many_arguments)]
#[inline]
pub(crate) fn move_robot(
    arena: &Arena,
    nav: &Nav,
    robots: &mut [Robot],
    k: usize,
    (pose, fwd): (Pose, Vec2),
    wheels: (f64, f64),
    dt: f64,
    cfg: &RobotConfig,
    rng: &mut ChaCha8Rng,
) {
    let (next, next_fwd) = robot::integrate(&pose, fwd, wheels, dt, cfg, rng);
    let body = 2.0 * cfg.body_radius_cm;
    let blocked = (!nav.free(arena, next.pos) && nav.free(arena, pose.pos))
        || robots.iter().enumerate().any(|(j, o)| {
            let d_next = o.pose.pos.dist_sq(next.pos);
            j != k && d_next < body * body && d_next < o.pose.pos.dist_sq(pose.pos)
        });
    let r = &mut robots[k];
    r.fwd = next_fwd;
    if blocked {
        r.pose.heading_rad = next.heading_rad;
        r.blocked_ticks += 1;
    } else {
        r.pose = next;
        r.blocked_ticks = 0;
    }
}

/// One beetle step (`timing.beetle_dt_s`): every beetle lives under the odor of the
/// robots whose pumps are on (their positions and jet directions now, gathered into
/// `sources`), and no robot is settled any more. Shared by the simulated iteration and
/// [`crate::physical::PhysicalWorld`].
pub(crate) fn beetles_live(
    params: &SimParams,
    arena: &Arena,
    robots: &mut [Robot],
    beetles: &mut [Beetle],
    sources: &mut Vec<Source>,
    rng: &mut ChaCha8Rng,
) {
    sources.clear();
    for r in robots.iter() {
        sources.push(Source {
            pos: r.pose.pos,
            jet_dir: r.fwd,
            pump_on: r.pump_on,
        });
    }
    let bdt = params.timing.beetle_dt_s;
    for r in robots.iter_mut() {
        r.settled = false;
    }
    for b in beetles.iter_mut() {
        b.step(params.beetle(), arena, sources, bdt, rng);
    }
}

/// Contacts shock a beetle on their first control step. A robot touches when its path
/// over the step (from `tick_start[k]` to where it is now) comes within the contact
/// distance, so that a contact does not depend on where the control steps sample it.
/// `contact[b * robots + k]` remembers who touched at the last step. Returns the
/// shocks given. Shared by the simulated iteration and [`crate::physical::PhysicalWorld`].
pub(crate) fn shock_contacts(
    params: &SimParams,
    beetles: &mut [Beetle],
    robots: &[Robot],
    tick_start: &[Vec2],
    contact: &mut [bool],
    rng: &mut ChaCha8Rng,
) -> u32 {
    let contact_d = params.robot.contact_distance_cm;
    // A beetle farther than this from the path's bounding box in x or y is farther than
    // the contact distance from the path: no need for the exact distance (the slack is
    // far above its rounding, so the answer is the same).
    let reach = contact_d + 1e-6;
    let mut shocks = 0;
    for (bi, b) in beetles.iter_mut().enumerate() {
        for (k, r) in robots.iter().enumerate() {
            let (from, to, p) = (tick_start[k], r.pose.pos, b.pose.pos);
            let far = p.x < from.x.min(to.x) - reach
                || p.x > from.x.max(to.x) + reach
                || p.y < from.y.min(to.y) - reach
                || p.y > from.y.max(to.y) + reach;
            let touching = !far && point_segment_distance_sq(p, from, to) < contact_d * contact_d;
            let idx = bi * robots.len() + k;
            if touching && !contact[idx] {
                b.shock(r.pose.pos, params.beetle(), rng);
                shocks += 1;
            }
            contact[idx] = touching;
        }
    }
    shocks
}

/// The exact bits of a pose (a memo key: equal bits, equal results).
fn pose_bits(p: &Pose) -> [u64; 3] {
    [
        p.pos.x.to_bits(),
        p.pos.y.to_bits(),
        p.heading_rad.to_bits(),
    ]
}

fn bbox(v: &[Vec2]) -> (Vec2, Vec2) {
    let mut lo = Vec2::new(f64::INFINITY, f64::INFINITY);
    let mut hi = Vec2::new(f64::NEG_INFINITY, f64::NEG_INFINITY);
    for p in v {
        lo = Vec2::new(lo.x.min(p.x), lo.y.min(p.y));
        hi = Vec2::new(hi.x.max(p.x), hi.y.max(p.y));
    }
    (lo, hi)
}
