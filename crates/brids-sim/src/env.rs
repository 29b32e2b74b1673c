//! The environment: `reset(seed, beetles)` and `step(actions)` (SPEC §5, §9).

use crate::SimError;
use crate::arena::Arena;
use crate::beetle::{Beetle, BeetleTraits, Behaviour, Source};
use crate::config::SimParams;
use crate::fast::{FastVec, wrap};
use crate::robot::{self, Disc, Nav, Phase, Robot};
use crate::trajectory::{BeetleFrame, Frame, RobotFrame, TrajPhase, Trajectory};
use brids_geom::{ActionSet, Pose, Vec2, deg, point_segment_distance_sq, trig, wrap_angle};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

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

/// Why an episode ended (SPEC §9).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum EndReason {
    /// The target beetle reached the final goal zone (terminated).
    Success,
    /// The target beetle entered a restricted zone (terminated).
    RestrictedZone,
    /// The target beetle left the platform (terminated; only without outer walls).
    LeftPlatform,
    /// The iteration cap was reached (truncated).
    IterationCap,
    /// The episode time cap was reached (truncated).
    TimeCap,
    /// The beetle moved too little for too many iterations (truncated).
    Exhausted,
}

impl EndReason {
    /// True for success.
    pub fn is_success(self) -> bool {
        self == EndReason::Success
    }

    /// True for the reasons that end the task itself (Gymnasium's `terminated`):
    /// success, restricted zone, left platform. The others are limits (`truncated`).
    pub fn is_terminal(self) -> bool {
        matches!(
            self,
            EndReason::Success | EndReason::RestrictedZone | EndReason::LeftPlatform
        )
    }

    /// A short name for records.
    pub fn name(self) -> &'static str {
        match self {
            EndReason::Success => "success",
            EndReason::RestrictedZone => "restricted_zone",
            EndReason::LeftPlatform => "left_platform",
            EndReason::IterationCap => "iteration_cap",
            EndReason::TimeCap => "time_cap",
            EndReason::Exhausted => "exhausted",
        }
    }
}

/// What the camera and host computer know of one beetle.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct BeetleObs {
    /// Position and heading.
    pub pose: Pose,
    /// The area (field) holding it, 0-based; when it stands in no area (on a gap of a
    /// user arena), the last area it was seen in.
    pub field: usize,
    /// The sub-goal of that field (Algorithm 3), cm.
    pub subgoal: Vec2,
}

/// The observation at the start of an iteration (after `reset`, or at t_e of the
/// previous iteration).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Observation {
    /// Every beetle; beetle 0 is the target the robots entice and the actions refer to.
    pub beetles: Vec<BeetleObs>,
    /// Every robot's pose.
    pub robots: Vec<Pose>,
    /// Static feasibility per robot and action (SPEC §4): the action point (around
    /// beetle 0) is on the platform, at least `episode.action_wall_clearance_cm` from
    /// every wall, outside restricted zones and (with `episode.action_line_of_sight`,
    /// the default) not behind a wall seen from the beetle. The rows are equal for all
    /// robots; the
    /// 15 cm separation between robots' points is left to whoever chooses, in robot order.
    pub feasible: Vec<Vec<bool>>,
    /// Iterations completed in this episode.
    pub iteration: u32,
    /// Episode time, s.
    pub time_s: f64,
}

/// Poses of everything at one instant.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Snapshot {
    /// Episode time, s.
    pub time_s: f64,
    /// Every beetle's pose.
    pub beetles: Vec<Pose>,
    /// Every robot's pose.
    pub robots: Vec<Pose>,
}

/// The outcome of one iteration.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Step {
    /// At t_s: travel over, pumps on (if the episode ended during travel, t_s = t_e).
    pub t_s: Snapshot,
    /// At t_e: pumps off (or the moment the episode ended).
    pub t_e: Snapshot,
    /// The observation for the next iteration (at t_e).
    pub observation: Observation,
    /// The task ended: success, restricted zone or left platform.
    pub terminated: bool,
    /// A limit ended the episode: iteration cap, time cap, exhausted.
    pub truncated: bool,
    /// Why the episode ended, if it did.
    pub end: Option<EndReason>,
    /// Travel time, s (t_s minus the iteration's start).
    pub travel_s: f64,
    /// Spray time, s (t_e − t_s; shorter than `timing.spray_s` when the episode ended).
    pub spray_s: f64,
    /// The action point each robot drove to, cm.
    pub targets: Vec<Vec2>,
    /// Per robot: its action was infeasible and was replaced by the nearest feasible
    /// action point (or, with none feasible, by its point moved onto the platform).
    pub clamped: Vec<bool>,
    /// Per robot: it reached its point before the travel time limit.
    pub arrived: Vec<bool>,
    /// Robot–beetle contacts (shocks) during the iteration.
    pub shocks: u32,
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
    end: Option<EndReason>,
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
            end: None,
            started: false,
            shocks_total: 0,
            recording: false,
            trajectory: None,
        })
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

    /// Why the current episode ended, if it has.
    pub fn end_reason(&self) -> Option<EndReason> {
        self.end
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
        let start = &self.arena.config().start.beetle;
        let center = Vec2::new(start.center_cm[0], start.center_cm[1]);
        let j = start.jitter_cm;
        let fixed_heading = start.heading_deg.map(deg);
        self.beetles.clear();
        for traits in beetles {
            let dx = (self.rng.random::<f64>() * 2.0 - 1.0) * j;
            let dy = (self.rng.random::<f64>() * 2.0 - 1.0) * j;
            let h =
                fixed_heading.unwrap_or_else(|| self.rng.random::<f64>() * std::f64::consts::TAU);
            let pose = Pose {
                pos: center + Vec2::new(dx, dy),
                heading_rad: wrap_angle(h),
            };
            let b = Beetle::new(pose, *traits, self.params.beetle(), &mut self.rng);
            self.beetles.push(b);
        }
        self.fields.clear();
        for b in &self.beetles {
            self.fields
                .push(self.arena.area_of(b.pose.pos).unwrap_or(0));
        }
        self.place_robots();
        self.contact.clear();
        self.contact
            .resize(self.n_robots * self.beetles.len(), false);
        self.iteration = 0;
        self.tick = 0;
        self.time_s = 0.0;
        self.still_iterations = 0;
        self.end = None;
        self.started = true;
        self.shocks_total = 0;
        self.trajectory = self
            .recording
            .then(|| Trajectory::new(self.n_robots, self.beetles.len()));
        self.record(TrajPhase::Start);
        Ok(self.observation())
    }

    fn place_robots(&mut self) {
        let rs = &self.arena.config().start.robots;
        let area = &self.arena.areas()[self.arena.robot_start_area()].shape;
        let (lo, hi) = bbox(area.vertices());
        self.robots.clear();
        for _ in 0..self.n_robots {
            let mut best: Option<(f64, Vec2)> = None;
            for _try in 0..10_000 {
                let p = Vec2::new(
                    lo.x + self.rng.random::<f64>() * (hi.x - lo.x),
                    lo.y + self.rng.random::<f64>() * (hi.y - lo.y),
                );
                if !area.contains(p) || !self.arena.point_feasible(p, rs.wall_clearance_cm) {
                    continue;
                }
                // Slack: how far the tightest distance rule is satisfied.
                let mut slack = self
                    .beetles
                    .iter()
                    .map(|b| b.pose.pos.fdist(p) - rs.min_beetle_distance_cm)
                    .fold(f64::INFINITY, f64::min);
                for r in &self.robots {
                    slack = slack.min(r.pose.pos.fdist(p) - rs.min_robot_distance_cm);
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
            let h = self.rng.random::<f64>() * std::f64::consts::TAU;
            self.robots.push(Robot::new(Pose {
                pos: p,
                heading_rad: wrap_angle(h),
            }));
        }
    }

    /// The current observation.
    pub fn observation(&self) -> Observation {
        let beetles = self
            .beetles
            .iter()
            .zip(&self.fields)
            .map(|(b, &f)| BeetleObs {
                pose: b.pose,
                field: f,
                subgoal: self.arena.subgoal(f),
            })
            .collect();
        let mask = self.feasible_mask();
        Observation {
            beetles,
            robots: self.robots.iter().map(|r| r.pose).collect(),
            feasible: vec![mask; self.n_robots],
            iteration: self.iteration,
            time_s: self.time_s,
        }
    }

    /// The static feasibility of every action around beetle 0 now.
    pub fn feasible_mask(&self) -> Vec<bool> {
        let Some(b0) = self.beetles.first() else {
            return vec![false; self.actions.len()];
        };
        // One sin_cos per direction (bitwise equal to `ActionSet::point`).
        let mut pts = vec![Vec2::ZERO; self.actions.len()];
        self.actions.points_into(&b0.pose, &mut pts);
        pts.iter()
            .map(|&p| self.action_feasible(&b0.pose, p))
            .collect()
    }

    /// The static rule for one action point `p` around a beetle at `b`.
    fn action_feasible(&self, b: &Pose, p: Vec2) -> bool {
        let e = &self.params.episode;
        self.arena.point_feasible(p, e.action_wall_clearance_cm)
            && !(e.action_line_of_sight && self.arena.crosses_wall(b.pos, p).is_some())
    }

    fn snapshot(&self) -> Snapshot {
        Snapshot {
            time_s: self.time_s,
            beetles: self.beetles.iter().map(|b| b.pose).collect(),
            robots: self.robots.iter().map(|r| r.pose).collect(),
        }
    }

    /// Runs one iteration: every robot drives to its action point (`actions[k]`, an
    /// index into the action set, relative to beetle 0 now), then all pumps blow for
    /// `timing.spray_s`. An infeasible action is replaced by the nearest feasible action
    /// point (see [`Step::clamped`]).
    pub fn step(&mut self, actions: &[usize]) -> Result<Step, SimError> {
        if !self.started {
            return Err(SimError::BadCall("call reset before step".into()));
        }
        if self.end.is_some() {
            return Err(SimError::EpisodeOver);
        }
        if actions.len() != self.n_robots {
            return Err(SimError::BadCall(format!(
                "step got {} actions for {} robots",
                actions.len(),
                self.n_robots
            )));
        }
        if let Some(&a) = actions.iter().find(|&&a| a >= self.actions.len()) {
            return Err(SimError::BadCall(format!(
                "action {a} is out of range 0..{}",
                self.actions.len()
            )));
        }
        let iter_start_time = self.time_s;
        let b0_start = self.beetles[0].pose.pos;
        let clear = self.params.episode.action_wall_clearance_cm;
        let b0 = self.beetles[0].pose;
        let mut targets = Vec::with_capacity(self.n_robots);
        let mut clamped = Vec::with_capacity(self.n_robots);
        for &a in actions {
            let p = self.actions.point(&b0, a);
            if self.action_feasible(&b0, p) {
                targets.push(p);
                clamped.push(false);
            } else {
                targets.push(self.clamp_point(&b0, p, clear));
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
            self.discs.clear();
            for (j, &t) in targets.iter().enumerate() {
                if j != k && t.fdist(targets[k]) >= keep_out {
                    self.discs.push(Disc {
                        center: t,
                        radius: keep_out,
                        id: n_b + j,
                        robot: true,
                        priority: false,
                    });
                }
            }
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
        while self.end.is_none()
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
        if self.end.is_none() {
            for r in &mut self.robots {
                r.pump_on = true;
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
                if self.trajectory.is_none() && self.robots.iter().all(|r| r.settled) {
                    let next_beetle = (self.tick / per_beetle + 1) * per_beetle;
                    let skip = (next_beetle - 1 - self.tick)
                        .min(spray_ticks - done - 1)
                        .min(cap_tick.saturating_sub(self.tick + 1));
                    self.tick += skip;
                    done += skip;
                }
                self.tick_once(true);
                done += 1;
                if self.end.is_some() {
                    break;
                }
            }
            for r in &mut self.robots {
                r.pump_on = false;
            }
        }
        let t_e = self.snapshot();
        let spray_s = t_e.time_s - t_s.time_s;
        self.iteration += 1;

        // Episode-end rules that look at whole iterations.
        if self.end.is_none() {
            let moved = self.beetles[0].pose.pos.fdist(b0_start);
            if moved <= self.params.episode.exhausted_displacement_cm {
                self.still_iterations += 1;
            } else {
                self.still_iterations = 0;
            }
            if self.still_iterations >= self.params.episode.exhausted_iterations {
                self.end = Some(EndReason::Exhausted);
            } else if self.iteration >= self.params.episode.max_iterations {
                self.end = Some(EndReason::IterationCap);
            }
        }
        for (k, b) in self.beetles.iter().enumerate() {
            if let Some(f) = self.arena.area_of(b.pose.pos) {
                self.fields[k] = f;
            }
        }
        self.record(TrajPhase::End);
        let end = self.end;
        Ok(Step {
            t_s,
            t_e,
            observation: self.observation(),
            terminated: end.is_some_and(|e| e.is_terminal()),
            truncated: end.is_some_and(|e| !e.is_terminal()),
            end,
            travel_s,
            spray_s,
            targets,
            clamped,
            arrived,
            shocks: self.shocks_total - shocks_before,
        })
    }

    /// The nearest feasible action point to `p`; with none feasible, `p` moved onto the
    /// platform's inner rectangle at the wall clearance.
    fn clamp_point(&self, b0: &Pose, p: Vec2, clear: f64) -> Vec2 {
        let mut best: Option<(f64, Vec2)> = None;
        let mut pts = vec![Vec2::ZERO; self.actions.len()];
        self.actions.points_into(b0, &mut pts);
        for &q in &pts {
            if self.action_feasible(b0, q) {
                let d = q.fdist(p);
                if best.is_none_or(|(bd, _)| d < bd) {
                    best = Some((d, q));
                }
            }
        }
        best.map(|(_, q)| q).unwrap_or_else(|| {
            let (w, h) = (self.arena.width_cm(), self.arena.height_cm());
            let c = clear.min(w / 2.0).min(h / 2.0);
            Vec2::new(p.x.clamp(c, w - c), p.y.clamp(c, h - c))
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
            let idle = if spraying {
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
                let err = wrap(to_b.angle() - pose.heading_rad);
                let close = to_b.fnorm() < cfg.spray_keep_distance_cm;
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
                    Phase::Aiming => {
                        let err = wrap((b0 - pose.pos).angle() - pose.heading_rad);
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
            let (next, next_fwd) = robot::integrate(&pose, fwd, wheels, dt, cfg, &mut self.rng);
            let body = 2.0 * cfg.body_radius_cm;
            // A move is refused when it would bring the body into a wall or a
            // restricted zone, or closer to another robot's body than touching.
            let blocked = (!self.nav.free(&self.arena, next.pos)
                && self.nav.free(&self.arena, pose.pos))
                || self.robots.iter().enumerate().any(|(j, o)| {
                    let d_next = o.pose.pos.dist_sq(next.pos);
                    j != k && d_next < body * body && d_next < o.pose.pos.dist_sq(pose.pos)
                });
            let r = &mut self.robots[k];
            r.fwd = next_fwd;
            if blocked {
                r.pose.heading_rad = next.heading_rad;
                r.blocked_ticks += 1;
            } else {
                r.pose = next;
                r.blocked_ticks = 0;
            }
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
            self.sources.clear();
            for r in &self.robots {
                self.sources.push(Source {
                    pos: r.pose.pos,
                    jet_dir: r.fwd,
                    pump_on: r.pump_on,
                });
            }
            let bdt = self.params.timing.beetle_dt_s;
            for r in &mut self.robots {
                r.settled = false;
            }
            for b in &mut self.beetles {
                b.step(
                    self.params.beetle(),
                    &self.arena,
                    &self.sources,
                    bdt,
                    &mut self.rng,
                );
            }
            let p0 = self.beetles[0].pose.pos;
            if self.arena.in_goal(p0) {
                self.end = Some(EndReason::Success);
            } else if self.arena.in_restricted(p0) {
                self.end = Some(EndReason::RestrictedZone);
            } else if !self.arena.on_platform(p0) {
                self.end = Some(EndReason::LeftPlatform);
            }
        }
        // Contacts shock the beetle on their first control step. A robot touches when its
        // path over the step (start to end) comes within the contact distance, so that
        // a contact does not depend on where the control steps happen to sample it.
        let contact_d = self.params.robot.contact_distance_cm;
        for (bi, b) in self.beetles.iter_mut().enumerate() {
            for (k, r) in self.robots.iter().enumerate() {
                let from = self.tick_start[k];
                let touching =
                    point_segment_distance_sq(b.pose.pos, from, r.pose.pos) < contact_d * contact_d;
                let idx = bi * self.n_robots + k;
                if touching && !self.contact[idx] {
                    b.shock(r.pose.pos, self.params.beetle(), &mut self.rng);
                    self.shocks_total += 1;
                }
                self.contact[idx] = touching;
            }
        }
        if self.end.is_none() && self.time_s >= self.params.episode.max_time_s - 1e-9 {
            self.end = Some(EndReason::TimeCap);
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

fn bbox(v: &[Vec2]) -> (Vec2, Vec2) {
    let mut lo = Vec2::new(f64::INFINITY, f64::INFINITY);
    let mut hi = Vec2::new(f64::NEG_INFINITY, f64::NEG_INFINITY);
    for p in v {
        lo = Vec2::new(lo.x.min(p.x), lo.y.min(p.y));
        hi = Vec2::new(hi.x.max(p.x), hi.y.max(p.y));
    }
    (lo, hi)
}
