//! One control period of the host loop's motion, pure: from tracked poses to wheel
//! speeds (steps/s) for every robot, through the simulator's own travel planner
//! (`brids_sim::planner`) and wheel controller (`brids_sim::controller`, via
//! [`motion`](crate::motion)). The rules are the simulator's travel and spray rules
//! (`crates/brids-sim/src/env.rs`): prioritised planning round the other robots' points,
//! keep-out discs round the beetle (`beetle_clearance_cm`, 20 cm by default) and round
//! the other robots, stopping short of a point the beetle has come too near, aiming
//! within `aim_tolerance_deg`, backing off a beetle closer than `spray_keep_distance_cm`
//! while spraying, and replanning a robot that has not come 1 cm closer for 2 s.

use crate::motion::{EPUCK_STEPS_PER_CM, aim_steps_s, drive_steps_s};
use brids_env::Arena;
use brids_geom::{Pose, Vec2, deg, trig, wrap_angle_near};
use brids_sim::RobotConfig;
use brids_sim::controller::turn_toward;
use brids_sim::planner::{Disc, Nav, Route, standing_discs};

/// A travelling robot that has not come 1 cm closer to its point for this long replans
/// from where it is, s (the simulator's `STALL_S`).
pub const STALL_S: f64 = 2.0;
/// Replans after which a robot gives up its point for this iteration (the simulator's
/// `MAX_REPLANS`).
pub const MAX_REPLANS: u32 = 6;

/// What a robot is doing in the current iteration.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Phase {
    /// Driving along its route.
    Moving,
    /// At its point (or given up), turning to aim its pump at the beetle.
    Aiming,
    /// Aimed; waits for the spray.
    Ready,
}

/// One robot's travel in the current iteration.
#[derive(Debug, Clone)]
pub struct RobotTravel {
    /// What it is doing.
    pub phase: Phase,
    /// Its route to its action point.
    pub route: Route,
    /// It reached its point (within `arrive_tolerance_cm`).
    pub arrived: bool,
    /// Best distance to the point so far, cm, and when it last improved by 1 cm, s.
    best_dist_cm: f64,
    best_at_s: f64,
    replans: u32,
}

/// The speed at which a beetle is assumed to close in on a robot unless told
/// otherwise, cm/s: the beetle model's `follow_speed_cm_s` default.
pub const BEETLE_SPEED_CM_S: f64 = 2.0;

/// The safety rules' minimum robot–beetle distance unless told otherwise, cm (the
/// rigs' `min_beetle_distance_cm`).
pub const MIN_DISTANCE_CM: f64 = 8.0;

/// The planner and controller of one arena and robot model.
#[derive(Debug, Clone)]
pub struct Travel {
    arena: Arena,
    cfg: RobotConfig,
    nav: Nav,
    discs: Vec<Disc>,
    beetle_speed_cm_s: f64,
    min_distance_cm: f64,
    /// Per robot (by index), the way out it has taken and holds
    /// ([`Travel::keep_clear`]); `None` while it is clear of the beetle.
    held: Vec<Option<Escape>>,
}

fn sq(x: f64) -> f64 {
    x * x
}

impl Travel {
    /// The planner for `arena` and the simulator's robot parameters `cfg`.
    pub fn new(arena: Arena, cfg: RobotConfig) -> Self {
        let nav = Nav::new(&arena, &cfg);
        Self {
            arena,
            cfg,
            nav,
            discs: Vec::new(),
            beetle_speed_cm_s: BEETLE_SPEED_CM_S,
            min_distance_cm: MIN_DISTANCE_CM,
            held: Vec::new(),
        }
    }

    /// The distance below which the safety rules stop everything, cm (default
    /// [`MIN_DISTANCE_CM`]; the live world sets the rig's `min_beetle_distance_cm`):
    /// [`Travel::keep_clear`] leaves early when its best escape would come within
    /// [`EARLY_MARGIN_CM`] of it.
    pub fn set_min_distance(&mut self, cm: f64) {
        self.min_distance_cm = cm;
    }

    /// The speed at which [`Travel::keep_clear`] assumes a beetle closes in, cm/s
    /// (default [`BEETLE_SPEED_CM_S`]; the live world sets the model's
    /// `follow_speed_cm_s`).
    pub fn set_beetle_speed(&mut self, cm_s: f64) {
        self.beetle_speed_cm_s = cm_s;
    }

    /// Forgets every robot's held way out (a new episode: the robots and the beetle
    /// are placed anew).
    pub fn forget_ways(&mut self) {
        self.held.clear();
    }

    /// The way out robot `k` holds ([`Travel::keep_clear`]), if any.
    pub fn held_way(&self, k: usize) -> Option<Escape> {
        self.held.get(k).copied().flatten()
    }

    fn set_held(&mut self, k: usize, way: Option<Escape>) {
        if self.held.len() <= k {
            self.held.resize(k + 1, None);
        }
        self.held[k] = way;
    }

    /// The robot parameters.
    pub fn config(&self) -> &RobotConfig {
        &self.cfg
    }

    /// Plans every robot's route at an iteration's start (at `now_s`): each plans round
    /// the points where the others will stand, as in the simulator.
    pub fn start(&mut self, robots: &[Pose], targets: &[Vec2], now_s: f64) -> Vec<RobotTravel> {
        let keep_out = 2.0 * self.cfg.body_radius_cm + self.cfg.robot_gap_cm;
        let n_b = 1;
        let mut out = Vec::with_capacity(robots.len());
        for (k, pose) in robots.iter().enumerate() {
            standing_discs(targets, k, keep_out, n_b, &mut self.discs);
            let mut route = Route::default();
            route.plan(
                &mut self.nav,
                &self.arena,
                pose.pos,
                targets[k],
                &self.discs,
            );
            out.push(RobotTravel {
                phase: Phase::Moving,
                route,
                arrived: false,
                best_dist_cm: f64::INFINITY,
                best_at_s: now_s,
                replans: 0,
            });
        }
        out
    }

    /// Travel, one period at `now_s`: wheel speeds (steps/s) for robot `k`, or `None`
    /// when it is to stand still (aimed, or just arrived).
    pub fn travel_period(
        &mut self,
        k: usize,
        travel: &mut [RobotTravel],
        robots: &[Pose],
        beetle: Vec2,
        now_s: f64,
    ) -> Option<(f64, f64)> {
        let cfg = &self.cfg;
        let pose = robots[k];
        match travel[k].phase {
            Phase::Ready => None,
            Phase::Aiming => {
                let err = wrap_angle_near((beetle - pose.pos).angle() - pose.heading_rad);
                if err.abs() <= deg(cfg.aim_tolerance_deg) {
                    travel[k].phase = Phase::Ready;
                    return None;
                }
                Some(aim_steps_s(&pose, beetle, cfg))
            }
            Phase::Moving => {
                let goal = travel[k].route.goal(pose.pos);
                let near_beetle = beetle.dist_sq(goal) < sq(cfg.beetle_clearance_cm)
                    && beetle.dist_sq(pose.pos) < sq(cfg.stop_near_beetle_cm);
                let at_goal = pose.pos.dist_sq(goal) <= sq(cfg.arrive_tolerance_cm);
                if at_goal || near_beetle {
                    travel[k].arrived = at_goal || !near_beetle;
                    travel[k].phase = Phase::Aiming;
                    return None;
                }
                self.keep_out_discs(k, travel, robots, beetle);
                if self.stalled(&mut travel[k], pose.pos, now_s) {
                    return None;
                }
                let aim = travel[k]
                    .route
                    .steer(pose.pos, &self.nav, &self.arena, &self.discs);
                Some(drive_steps_s(&pose, aim, aim == goal, &self.cfg))
            }
        }
    }

    /// The beetle's disc and every other robot's, into `self.discs`.
    fn keep_out_discs(&mut self, k: usize, travel: &[RobotTravel], robots: &[Pose], beetle: Vec2) {
        let cfg = &self.cfg;
        self.discs.clear();
        self.discs.push(Disc {
            center: beetle,
            radius: cfg.beetle_clearance_cm,
            id: 0,
            robot: false,
            priority: false,
        });
        for (j, other) in robots.iter().enumerate() {
            if j != k {
                self.discs.push(Disc {
                    center: other.pos,
                    radius: 2.0 * cfg.body_radius_cm + cfg.robot_gap_cm,
                    id: 1 + j,
                    robot: true,
                    priority: j < k && travel[j].phase == Phase::Moving,
                });
            }
        }
    }

    /// The progress watchdog: replans a robot that has not come 1 cm closer for
    /// [`STALL_S`], flipping its detour side; after [`MAX_REPLANS`] (or with no route
    /// clear of the discs) it gives up and aims where it is. True when it gave up.
    fn stalled(&mut self, t: &mut RobotTravel, at: Vec2, now_s: f64) -> bool {
        let goal = t.route.goal(at);
        let d = at.dist_plain(goal);
        if d < t.best_dist_cm - 1.0 {
            t.best_dist_cm = d;
            t.best_at_s = now_s;
            return false;
        }
        if now_s - t.best_at_s < STALL_S {
            return false;
        }
        t.best_dist_cm = d;
        t.best_at_s = now_s;
        t.replans += 1;
        let flipped = t.route.detour.map(|(s, id)| (-s, id));
        let found = t
            .route
            .plan(&mut self.nav, &self.arena, at, goal, &self.discs);
        t.route.detour = flipped;
        if !found || t.replans > MAX_REPLANS {
            t.phase = Phase::Aiming;
            t.arrived = false;
            return true;
        }
        false
    }

    /// The live world's last resort before the `min_beetle_distance_cm` rule (the
    /// simulator has no such rule: its beetle walks into robots and is shocked): a
    /// robot closer to the beetle than `spray_keep_distance_cm`, or up to
    /// [`EARLY_WITHIN_CM`] farther when even its best escape would let a beetle
    /// walking straight at it come within [`EARLY_MARGIN_CM`] of the minimum distance
    /// (a robot in a corner or against the other robot, which must leave before the
    /// beetle cuts its way off), leaves it, in travel as in spray. It keeps `speeds`
    /// (steps/s; `None`: standing) only when they take it away from the beetle and
    /// their way, as far as the simulator would let it go (a wall, a restricted zone
    /// or another robot refuses the move and the robot stands while the beetle walks
    /// on into it), keeps it as clear as it is now or about as clear as the best
    /// escape ([`Travel::escape`]); otherwise it turns its nearer end to the best
    /// escape and drives along it at `cruise_speed_cm_s` × cos of the turn still to
    /// make. Within [`EARLY_WITHIN_CM`] of the keep distance, not leaving, it stands
    /// rather than close in faster than [`APPROACH_LOOKAHEAD_S`] allows (docs/LIVE.md,
    /// "Keeping clear of the beetle").
    ///
    /// The way out holds ([`Travel::way_out`]): once robot `k` has taken one, with
    /// one end leading, it keeps that way and that end while the way is open and no
    /// other scores more than [`HOLD_MARGIN_CM`] better, and its own speeds go on
    /// only while they drive it within [`ALONG_DEG`] of that way; it forgets the way
    /// when it is clear (the rule lets it go on as it was).
    pub fn keep_clear(
        &mut self,
        k: usize,
        robots: &[Pose],
        beetle: Vec2,
        speeds: Option<(f64, f64)>,
    ) -> Option<(f64, f64)> {
        let cfg = &self.cfg;
        let pose = &robots[k];
        let to_b = beetle - pose.pos;
        let d = to_b.norm_plain();
        let keep = cfg.spray_keep_distance_cm;
        if d >= keep + EARLY_WITHIN_CM {
            self.set_held(k, None);
            return speeds;
        }
        let escape = self.way_out(k, robots, beetle);
        if d >= keep && escape.clearance_cm >= self.min_distance_cm + EARLY_MARGIN_CM {
            self.set_held(k, None);
            // Not yet: it goes on, but not toward the beetle faster than would bring
            // it inside the keep distance within APPROACH_LOOKAHEAD_S (a loop that
            // lags a few periods must not find it there; the travel planner would
            // drive a robot it backed off straight back in).
            let closing = speeds.map_or(0.0, |(l, r)| {
                (l + r) / 2.0 / EPUCK_STEPS_PER_CM * pose.forward().dot(to_b) / d
            });
            if d - closing * APPROACH_LOOKAHEAD_S < keep {
                return None;
            }
            return speeds;
        }
        let held = self.held_way(k);
        if let Some((l, r)) = speeds {
            let v = (l + r) / 2.0 / EPUCK_STEPS_PER_CM;
            let way = pose.forward() * v.signum();
            // Once it has taken a way out, its own speeds go on only along that way,
            // now and after ESCAPE_STEP_S of their turn: a planner that turns it
            // elsewhere would take it back off the way period after period (the
            // escape turning it one way, the planner the other; issue 27's quick
            // start, 2026-12-25: a robot by the top wall swung between −102° and
            // −146° and walked into the beetle's path).
            let omega = (r - l) / EPUCK_STEPS_PER_CM / cfg.wheel_base_cm;
            let later =
                Vec2::new(1.0, 0.0).rotated(pose.heading_rad + omega * ESCAPE_STEP_S) * v.signum();
            let cos_along = trig::cos(deg(ALONG_DEG));
            let along = held.is_none()
                || (way.dot(escape.dir) >= cos_along && later.dot(escape.dir) >= cos_along);
            if along && v * pose.forward().dot(to_b) < 0.0 {
                let reach = self.reach(k, robots, way);
                let kept = self.clearance(pose.pos, way, v.abs(), 0.0, reach, beetle);
                let enough = (escape.clearance_cm - KEEP_SLACK_CM).min(d);
                if kept >= enough {
                    // Already leaving: it outruns even a beetle walking straight at
                    // it, or leaves about as well as it could.
                    return speeds;
                }
            }
        }
        self.set_held(k, Some(escape));
        let cfg = &self.cfg;
        // Turn the way's leading end to it and move along it (standing while that end
        // is more than 90° off the way: a held end may be the farther one for a while).
        let e = wrap_angle_near(escape.dir.angle() - pose.heading_rad);
        let c = trig::cos(e);
        let (turn, sign) = if escape.reverse {
            (wrap_angle_near(e + std::f64::consts::PI), -1.0)
        } else {
            (e, 1.0)
        };
        let (l, r) = turn_toward(turn, cfg);
        let v = sign * cfg.cruise_speed_cm_s * (sign * c).max(0.0);
        let (mut l, mut r) = (l + v, r + v);
        let m = l.abs().max(r.abs());
        if m > cfg.max_wheel_speed_cm_s {
            let s = cfg.max_wheel_speed_cm_s / m;
            l *= s;
            r *= s;
        }
        Some((l * EPUCK_STEPS_PER_CM, r * EPUCK_STEPS_PER_CM))
    }

    /// Robot `k`'s best way away from the beetle: of the straight line away and the 24
    /// headings 15° apart, the one whose [`clearance`](Self::clearance) is largest (the
    /// first in that order on a tie). Each way is followed as far as the simulator's
    /// motion rules let the robot go ([`reach`](Self::reach)) after the time the robot
    /// needs to turn its nearer end to it (at the controller's top turn rate,
    /// `cruise_speed_cm_s` ÷ half the wheel base).
    pub fn escape(&self, k: usize, robots: &[Pose], beetle: Vec2) -> Escape {
        let pose = &robots[k];
        let away = pose.pos - beetle;
        let away = if away.norm_plain() > 1e-9 {
            away * (1.0 / away.norm_plain())
        } else {
            pose.forward() * -1.0
        };
        let mut best: Option<Escape> = None;
        let ways = std::iter::once(away)
            .chain((0..24).map(|i| Vec2::new(1.0, 0.0).rotated(deg(15.0 * f64::from(i)))));
        for dir in ways {
            let e = wrap_angle_near(dir.angle() - pose.heading_rad).abs();
            let reverse = e > std::f64::consts::FRAC_PI_2;
            let c = self.score(k, robots, beetle, dir, reverse);
            if best.is_none_or(|b| c > b.clearance_cm) {
                best = Some(Escape {
                    dir,
                    reverse,
                    clearance_cm: c,
                });
            }
        }
        best.expect("at least one way")
    }

    /// The [`clearance`](Self::clearance) of robot `k` leaving along `dir` with its
    /// front end leading (`reverse`: its back end): it turns that end to the way at the
    /// controller's top turn rate, then goes at `cruise_speed_cm_s` as far as
    /// [`reach`](Self::reach) lets it.
    pub fn score(&self, k: usize, robots: &[Pose], beetle: Vec2, dir: Vec2, reverse: bool) -> f64 {
        let cfg = &self.cfg;
        let pose = &robots[k];
        let omega_max = cfg.cruise_speed_cm_s / (cfg.wheel_base_cm / 2.0);
        let e = wrap_angle_near(dir.angle() - pose.heading_rad).abs();
        let turn = if reverse { std::f64::consts::PI - e } else { e };
        let reach = self.reach(k, robots, dir);
        self.clearance(
            pose.pos,
            dir,
            cfg.cruise_speed_cm_s,
            turn / omega_max,
            reach,
            beetle,
        )
    }

    /// The way out robot `k` takes now: the way it holds, scored from where it is with
    /// the same end leading, while that way is open (at least one [`REACH_STEP_CM`])
    /// and the best [`escape`](Self::escape) does not beat it by more than
    /// [`HOLD_MARGIN_CM`]; otherwise the best escape. Without it a robot whose two
    /// best ways score alike (or whose best way lies about 90° off its heading, so
    /// that which end is nearer flips) turned one way, then the other, period after
    /// period, and the beetle reached it.
    pub fn way_out(&self, k: usize, robots: &[Pose], beetle: Vec2) -> Escape {
        let best = self.escape(k, robots, beetle);
        let Some(held) = self.held_way(k) else {
            return best;
        };
        if self.reach(k, robots, held.dir) < REACH_STEP_CM {
            return best;
        }
        let kept = self.score(k, robots, beetle, held.dir, held.reverse);
        if best.clearance_cm > kept + HOLD_MARGIN_CM {
            best
        } else {
            Escape {
                clearance_cm: kept,
                ..held
            }
        }
    }

    /// How far robot `k` can go along the unit vector `dir`, cm (at most what
    /// [`ESCAPE_HORIZON_S`] at `cruise_speed_cm_s` covers), in steps of
    /// [`REACH_STEP_CM`], each checked by the simulator's rules for a move: into the
    /// planner's free space (or anywhere from outside it), and not deeper into
    /// another robot's body than it already is (two body radii).
    pub fn reach(&self, k: usize, robots: &[Pose], dir: Vec2) -> f64 {
        let cfg = &self.cfg;
        let body = 2.0 * cfg.body_radius_cm;
        let max = cfg.cruise_speed_cm_s * ESCAPE_HORIZON_S;
        let mut at = robots[k].pos;
        let mut s = 0.0;
        while s + REACH_STEP_CM <= max + 1e-9 {
            let next = at + dir * REACH_STEP_CM;
            let free = (self.nav.free(&self.arena, next) || !self.nav.free(&self.arena, at))
                && robots
                    .iter()
                    .enumerate()
                    .all(|(j, o)| j == k || o.pos.dist_sq(next) >= sq(body).min(o.pos.dist_sq(at)));
            if !free {
                break;
            }
            at = next;
            s += REACH_STEP_CM;
        }
        s
    }

    /// The worst distance to the beetle, cm, of a robot at `from` that stands for
    /// `turn_s`, then goes along `dir` at `speed_cm_s` for at most `reach_cm`, against a
    /// beetle that closes in at `beetle_speed_cm_s` (walking straight at the robot,
    /// the worst a follower can do): over the samples every [`ESCAPE_STEP_S`] up to
    /// [`ESCAPE_HORIZON_S`], the least of (distance to where the beetle is now) −
    /// `beetle_speed_cm_s` × t.
    pub fn clearance(
        &self,
        from: Vec2,
        dir: Vec2,
        speed_cm_s: f64,
        turn_s: f64,
        reach_cm: f64,
        beetle: Vec2,
    ) -> f64 {
        let n = (ESCAPE_HORIZON_S / ESCAPE_STEP_S).round() as u32;
        (1..=n)
            .map(|i| {
                let t = f64::from(i) * ESCAPE_STEP_S;
                let s = (speed_cm_s * (t - turn_s).max(0.0)).min(reach_cm);
                (from + dir * s).dist_plain(beetle) - self.beetle_speed_cm_s * t
            })
            .fold(f64::INFINITY, f64::min)
    }

    /// Spraying, one period: wheel speeds (steps/s) that keep robot `k` aimed at the
    /// beetle, or `None` when it is aimed and may stand still, through
    /// [`Travel::keep_clear`]: one closer than `spray_keep_distance_cm`, or cornered a
    /// little farther, leaves instead (backing away along the jet axis when that way is
    /// open, which keeps it aimed).
    pub fn spray_period(&mut self, k: usize, robots: &[Pose], beetle: Vec2) -> Option<(f64, f64)> {
        let cfg = &self.cfg;
        let pose = &robots[k];
        let err = wrap_angle_near((beetle - pose.pos).angle() - pose.heading_rad);
        let aim = if !cfg.track_during_spray || err.abs() <= deg(cfg.aim_tolerance_deg) {
            None
        } else {
            Some(aim_steps_s(pose, beetle, cfg))
        };
        self.keep_clear(k, robots, beetle, aim)
    }
}

/// A robot's best way away from the beetle ([`Travel::escape`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Escape {
    /// Unit vector, arena frame.
    pub dir: Vec2,
    /// The robot's back end leads along it (it reverses); else its front end.
    pub reverse: bool,
    /// Its [`Travel::clearance`], cm.
    pub clearance_cm: f64,
}

/// How far ahead an escape is judged, s: long enough that a dead end scores below a
/// way along a wall past the beetle. A way into a corner holds the beetle off only
/// until it gets there; at 4 s a robot by the divider took the way down into the
/// pocket between the bottom wall and the restricted zone (open for 12.5 cm) and was
/// caught there 7.6 cm from the beetle (issue 27's CI test, 2026-12-25); at 8 s it
/// leaves up.
pub const ESCAPE_HORIZON_S: f64 = 8.0;
/// The escape's time step, s (the simulator's control period).
pub const ESCAPE_STEP_S: f64 = 0.125;
/// The step in which [`Travel::reach`] walks a way, cm.
pub const REACH_STEP_CM: f64 = 0.5;
/// How much farther than `spray_keep_distance_cm` a robot may leave early, cm (the
/// 4 cm a beetle at 2 cm/s covers in 2 s).
pub const EARLY_WITHIN_CM: f64 = 4.0;
/// A robot within [`EARLY_WITHIN_CM`] of the keep distance leaves early when its best
/// escape's clearance is below the minimum distance plus this, cm (half of the 4 cm
/// between the keep distance and the minimum distance).
pub const EARLY_MARGIN_CM: f64 = 2.0;
/// Within [`EARLY_WITHIN_CM`] of the keep distance a robot stands rather than close
/// in on the beetle so fast that it would be inside the keep distance this much
/// later, s (five of the rigs' 0.1 s control periods).
pub const APPROACH_LOOKAHEAD_S: f64 = 0.5;
/// A robot keeps the way out it has taken unless another scores more than this much
/// better, cm ([`Travel::way_out`]): the 1 cm a beetle at 2 cm/s walks in 0.5 s, five
/// of the rigs' 0.1 s control periods. Between two periods a way's score moves by
/// about what the beetle walks in one (0.2 cm) plus the robot's own turn (a 2° change
/// of heading moves a 15°-off way's score by under 0.1 cm): far less than 1 cm, so two
/// ways that score alike no longer trade places; a way that loses 1 cm or more (the
/// beetle cuts it off, a wall or the other robot closes it) is given up. Below the
/// 2 cm of [`EARLY_MARGIN_CM`], so a held way never costs the early leave more than
/// half its margin.
pub const HOLD_MARGIN_CM: f64 = 1.0;
/// A robot that holds a way out keeps its own wheel speeds only when they drive it
/// within this of that way, now and after [`ESCAPE_STEP_S`] of their turn, degrees
/// (one of [`Travel::escape`]'s 15° steps).
pub const ALONG_DEG: f64 = 15.0;
/// A robot already leaving keeps its own way when it is at most this much worse than
/// the best escape, cm (so that travel goes on while it leaves well enough).
pub const KEEP_SLACK_CM: f64 = 0.5;

#[cfg(test)]
mod tests {
    use super::*;

    fn at(x: f64, y: f64, h: f64) -> Pose {
        Pose {
            pos: Vec2::new(x, y),
            heading_rad: h,
        }
    }

    #[test]
    fn a_robot_drives_to_its_point_then_aims_then_waits() {
        let mut t = Travel::new(Arena::v1(), RobotConfig::default());
        let beetle = Vec2::new(20.0, 60.0);
        // Robot at (20, 20) facing +x, its point (20, 35) straight up: 25 cm from the
        // beetle, outside its 20 cm disc.
        let mut robots = [at(20.0, 20.0, 0.0)];
        let mut tr = t.start(&robots, &[Vec2::new(20.0, 35.0)], 0.0);
        assert_eq!(tr[0].route.waypoints, vec![Vec2::new(20.0, 35.0)]);
        // Facing 90° away from the point: the controller turns it on the spot,
        // counter-clockwise (left wheel back, right forward).
        let (l, r) = t.travel_period(0, &mut tr, &robots, beetle, 0.0).unwrap();
        assert!(l < 0.0 && r > 0.0 && (l + r).abs() < 1e-9, "{l} {r}");
        // Within the 1.5 cm arrival tolerance: arrived, aiming, no command this period.
        robots[0] = at(20.0, 34.0, 0.0);
        assert_eq!(t.travel_period(0, &mut tr, &robots, beetle, 0.1), None);
        assert_eq!((tr[0].phase, tr[0].arrived), (Phase::Aiming, true));
        // Aiming: the beetle is straight up, the robot faces +x: turn left.
        let (l, r) = t.travel_period(0, &mut tr, &robots, beetle, 0.2).unwrap();
        assert!(l < 0.0 && r > 0.0);
        // Facing the beetle: ready.
        robots[0] = at(20.0, 34.0, std::f64::consts::FRAC_PI_2);
        assert_eq!(t.travel_period(0, &mut tr, &robots, beetle, 0.3), None);
        assert_eq!(tr[0].phase, Phase::Ready);
        // Spraying aimed: stand still; with the beetle 5 cm ahead (closer than the
        // 12 cm keep distance): back off, both wheels backwards.
        assert_eq!(t.spray_period(0, &robots, beetle), None);
        let (l, r) = t.spray_period(0, &robots, Vec2::new(20.0, 39.0)).unwrap();
        assert!(l < 0.0 && r < 0.0, "{l} {r}");
    }

    #[test]
    fn a_robot_near_the_beetle_never_moves_closer() {
        let mut t = Travel::new(Arena::v1(), RobotConfig::default());
        let beetle = Vec2::new(50.0, 50.0);
        // 10 cm from the beetle (inside the 12 cm keep distance), facing it: standing
        // or driving forward, it reverses; the wheels' mean is −8 cm/s × cos 0 =
        // −8 cm/s, −621.1 steps/s (77.637 steps/cm).
        let facing = [at(40.0, 50.0, 0.0)];
        for speeds in [None, Some((600.0, 600.0))] {
            let (l, r) = t.keep_clear(0, &facing, beetle, speeds).unwrap();
            assert!(
                ((l + r) / 2.0 + 8.0 * EPUCK_STEPS_PER_CM).abs() < 1e-9,
                "{l} {r}"
            );
        }
        // Already reversing: left as it is; facing away, it drives forward (away).
        assert_eq!(
            t.keep_clear(0, &facing, beetle, Some((-300.0, -300.0))),
            Some((-300.0, -300.0))
        );
        let away = [at(40.0, 50.0, std::f64::consts::PI)];
        let (l, r) = t.keep_clear(0, &away, beetle, None).unwrap();
        assert!((l + r) / 2.0 > 0.0, "{l} {r}");
        // Side-on (facing +y, the beetle on its right), driving ahead (the way is
        // square to the line, so not away): it leaves at 105°, 15° left of ahead
        // (clearance 9.834 cm: turning 15° takes 0.2618 / 3.0189 rad/s = 0.0867 s, so
        // at the first sample, 0.125 s, it has gone 8 · 0.0383 = 0.306 cm to
        // (39.921, 50.296), 10.0836 cm from the beetle, − 2 cm/s · 0.125 s = 9.8336,
        // its worst; tied with 255° behind, listed later; straight away,
        // 90° of turning, scores 9.0 at most: it stands 0.52 s while the beetle
        // comes 1.04 cm on), so it turns left and drives forward.
        let side = [at(40.0, 50.0, std::f64::consts::FRAC_PI_2)];
        let e = t.escape(0, &side, beetle);
        assert!(e.dir.dist_plain(Vec2::new(1.0, 0.0).rotated(deg(105.0))) < 1e-12);
        assert!((e.clearance_cm - 9.8336).abs() < 1e-4, "{e:?}");
        let (l, r) = t
            .keep_clear(0, &side, beetle, Some((500.0, 500.0)))
            .unwrap();
        assert!(r > l && l + r > 0.0, "{l} {r}");
        // Backed against the bottom wall (y = 0) by a beetle above it: not straight
        // down into the wall but off to a side, along the wall or up and away.
        let beetle_low = Vec2::new(50.0, 14.0);
        let pinned = [at(50.0, 4.5, std::f64::consts::FRAC_PI_2)];
        let (l, r) = t.keep_clear(0, &pinned, beetle_low, None).unwrap();
        assert!((r - l).abs() > 1.0, "it turns off the line: {l} {r}");
        // Another robot touching it behind (7.4 cm, two body radii): off to a side.
        let pair = [at(40.0, 50.0, 0.0), at(32.6, 50.0, 0.0)];
        let (l, r) = t.keep_clear(0, &pair, beetle, None).unwrap();
        assert!((r - l).abs() > 1.0, "it turns off the line: {l} {r}");
        // 16 cm (12 + 4) or more away: whatever it was doing, even driving at it.
        let far = [at(34.0, 50.0, 0.0)];
        assert_eq!(
            t.keep_clear(0, &far, beetle, Some((600.0, 600.0))),
            Some((600.0, 600.0))
        );
        // 12 cm away in the open: turning on the spot goes on (its escape keeps
        // more than 10 cm), creeping at it does not (12 − 0.02 · 0.5 < 12).
        let near = [at(38.0, 50.0, 0.0)];
        assert_eq!(
            t.keep_clear(0, &near, beetle, Some((1.0, -1.0))),
            Some((1.0, -1.0))
        );
        assert_eq!(t.keep_clear(0, &near, beetle, Some((1.0, 2.0))), None);
        assert_eq!(t.keep_clear(0, &far, beetle, None), None);
    }

    /// Robot 0's best escape is straight down (−y), keeping `clearance_cm`.
    fn escapes_down(t: &Travel, robots: &[Pose], beetle: Vec2, clearance_cm: f64) {
        let e = t.escape(0, robots, beetle);
        assert!(e.dir.dist_plain(Vec2::new(0.0, -1.0)) < 1e-12, "{e:?}");
        assert!((e.clearance_cm - clearance_cm).abs() < 1e-9, "{e:?}");
    }

    #[test]
    fn a_cornered_robot_leaves_along_the_wall_that_does_not_pass_the_beetle() {
        let mut t = Travel::new(Arena::v1(), RobotConfig::default());
        // The top-right corner of the 120 × 90 cm platform: a robot centre may stand
        // up to 3.7 + 0.5 = 4.2 cm from a wall, x ≤ 115.8 and y ≤ 85.8. The robot at
        // (115, 85) faces up (+y); the beetle at (107, 80) came up behind it toward
        // the corner, √(8² + 5²) = 9.43 cm off (inside the 12 cm keep distance).
        // Straight away (32°, into the corner) is open for 1 cm only, up (90°) for
        // 0.5 cm, right (0°) for 0.5 cm. Left along the top wall (180°) passes 5 cm
        // above the beetle. Down along the right wall (270°) is open for the whole
        // 8 s at 8 cm/s (64 cm), in reverse with no turn: at t its distance is
        // √(8² + (5 − 8t)²) − 2t (a beetle closing in at 2 cm/s), whose least over
        // the samples every 0.125 s is at t = 0.875 (y = 78): √(64 + 4) − 1.75 =
        // 8.2462 − 1.75 = 6.4962 cm. Into the corner (45°, 1 cm open) it would stand
        // at √(9² + 6²) − 8 = 10.82 − 8 = 2.82 cm or less by t = 4 s, and below 0 by 8 s.
        let robots = [at(115.0, 85.0, std::f64::consts::FRAC_PI_2)];
        let beetle = Vec2::new(107.0, 80.0);
        escapes_down(&t, &robots, beetle, 68f64.sqrt() - 1.75);
        let into_corner = Vec2::new(1.0, 1.0) * std::f64::consts::FRAC_1_SQRT_2;
        assert_eq!(t.reach(0, &robots, into_corner), 1.0);
        assert_eq!(t.reach(0, &robots, Vec2::new(0.0, -1.0)), 64.0);
        // Standing (as in spray), it reverses down at cruise: both wheels −8 cm/s =
        // −621.09 steps/s.
        let (l, r) = t.keep_clear(0, &robots, beetle, None).unwrap();
        let w = 8.0 * EPUCK_STEPS_PER_CM;
        assert!((l + w).abs() < 1e-6 && (r + w).abs() < 1e-6, "{l} {r}");
        // Driving up into the wall (a move the simulator refuses): the same.
        assert_eq!(
            t.keep_clear(0, &robots, beetle, Some((600.0, 600.0))),
            Some((l, r))
        );
        // A robot that blocks the way down (just below, touching): it now leaves up
        // the top wall's other way or stands its ground no worse than the corner;
        // never the blocked way down.
        let pair = [robots[0], at(115.0, 77.6, 0.0)];
        assert_eq!(t.reach(0, &pair, Vec2::new(0.0, -1.0)), 0.0);
        let e2 = t.escape(0, &pair, beetle);
        assert!(e2.dir.y > -0.5, "{e2:?}");
        // Already reversing down at cruise: its own way is kept.
        assert_eq!(
            t.keep_clear(0, &robots, beetle, Some((-w, -w))),
            Some((-w, -w))
        );
        // Early: the beetle at (103, 78), √(12² + 7²) = 13.89 cm off (outside the
        // 12 cm keep distance, inside 12 + 4). The best way is still down, where it
        // passes 12 cm from the beetle: least of √(12² + (7 − 8t)²) − 2t at t = 1.25
        // (y = 75), √153 − 2.5 = 9.8694 cm, below 8 + 2: it leaves now.
        let beetle = Vec2::new(103.0, 78.0);
        escapes_down(&t, &robots, beetle, 153f64.sqrt() - 2.5);
        assert_eq!(t.keep_clear(0, &robots, beetle, None), Some((l, r)));
        // Spraying there, aimed at the beetle or not, it leaves the same way (the
        // spray stage goes through the same rule).
        assert_eq!(t.spray_period(0, &robots, beetle), Some((l, r)));
        // The same 14 cm in the open (robot at (60, 70) facing +x, the beetle below
        // it): the best escape, 15° off ahead, keeps 13.83 cm, so it stays.
        let open = [at(60.0, 70.0, 0.0)];
        let below = Vec2::new(60.0, 56.0);
        assert!(t.escape(0, &open, below).clearance_cm > 13.8);
        assert_eq!(t.keep_clear(0, &open, below, None), None);
        // Spraying there it only turns to aim (the beetle is 90° to its right).
        let (al, ar) = t.spray_period(0, &open, below).unwrap();
        assert!(al > 0.0 && ar < 0.0 && (al + ar).abs() < 1e-9, "{al} {ar}");
        // Driving on there: across (+x) it goes on; toward the beetle (facing it)
        // at cruise it would close 8 cm/s × 0.5 s = 4 cm, to 10 cm, inside 12: it
        // stands; at 2 cm/s (155.3 steps/s) only 1 cm, to 13 cm: it goes on.
        let w2 = 2.0 * EPUCK_STEPS_PER_CM;
        assert_eq!(t.keep_clear(0, &open, below, Some((w, w))), Some((w, w)));
        let facing = [at(60.0, 70.0, -std::f64::consts::FRAC_PI_2)];
        assert_eq!(t.keep_clear(0, &facing, below, Some((w, w))), None);
        assert_eq!(
            t.keep_clear(0, &facing, below, Some((w2, w2))),
            Some((w2, w2))
        );
    }

    #[test]
    fn a_robot_keeps_the_way_out_it_took_between_two_that_score_alike() {
        let mut t = Travel::new(Arena::v1(), RobotConfig::default());
        // A robot side-on to the beetle, 10 cm off (inside the 12 cm keep distance),
        // at (30, 45), halfway between the bottom and top walls' margins (4.2 and
        // 85.8), the divider (x = 60) and the zone (x ≥ 56) beyond the beetle: the
        // platform is mirror-symmetric about y = 45 wherever its ways lead (left,
        // away from the beetle). Facing up (90°) its two best ways are 105° (front end,
        // 15° left) and 255° (back end, 15° right), mirror images: at 90° they tie
        // (the side-on case above). The heading the tracker reports jitters by a
        // degree: at 91° the front end's 105° is 14° off and 255° 16°, at 89° the
        // other way round, and the mirror makes the two cases' scores swap exactly.
        let beetle = Vec2::new(40.0, 45.0);
        let up = |h_deg: f64| [at(30.0, 45.0, deg(h_deg))];
        let (w105, w255) = (
            Vec2::new(1.0, 0.0).rotated(deg(105.0)),
            Vec2::new(1.0, 0.0).rotated(deg(255.0)),
        );
        let front_91 = t.score(0, &up(91.0), beetle, w105, false);
        let back_91 = t.score(0, &up(91.0), beetle, w255, true);
        let front_89 = t.score(0, &up(89.0), beetle, w105, false);
        let back_89 = t.score(0, &up(89.0), beetle, w255, true);
        assert!((front_91 - back_89).abs() < 1e-9 && (back_91 - front_89).abs() < 1e-9);
        // Turning 2° less is worth a little (the beetle walks 2 cm/s × 2° ÷ 3.02 rad/s
        // ≈ 0.023 cm less before the robot moves; the scores are 9.847 and 9.820 cm)
        // and far less than the 1 cm margin.
        let gap = front_91 - back_91;
        assert!(gap > 0.0 && gap < HOLD_MARGIN_CM, "{gap}");
        // Each on its own, the best escape alternates with the jitter: the old rule
        // (no held way) turned left and drove forward at 91°, right and reversed at
        // 89°, period after period.
        let e91 = t.escape(0, &up(91.0), beetle);
        let e89 = t.escape(0, &up(89.0), beetle);
        assert!(e91.dir.dist_plain(w105) < 1e-12 && !e91.reverse, "{e91:?}");
        assert!(e89.dir.dist_plain(w255) < 1e-12 && e89.reverse, "{e89:?}");
        // Held: it takes 105° forward at 91° and keeps it through 89°, 91°, 89°: left
        // wheel slower than the right (turning left), their mean forward. (With
        // `way_out` returning the best escape, as the old rule did, this fails at the
        // first 89°: wheels −402, −804 steps/s, turning right, reversing.)
        for h in [91.0, 89.0, 91.0, 89.0] {
            let (l, r) = t.keep_clear(0, &up(h), beetle, None).unwrap();
            assert!(r > l && l + r > 0.0, "at {h}°: {l} {r}");
            assert!(t.held_way(0).is_some_and(|w| w.dir == w105 && !w.reverse));
        }
        // The other robot touching it ahead-left, 7.4 cm (two body radii) along 105°:
        // that way is closed (no 0.5 cm step that does not go deeper into its body),
        // so it is given up for the best open one, behind (turning right, reversing).
        let blocked = [
            up(89.0)[0],
            at(30.0 + 7.4 * w105.x, 45.0 + 7.4 * w105.y, 0.0),
        ];
        assert_eq!(t.reach(0, &blocked, w105), 0.0);
        let (l, r) = t.keep_clear(0, &blocked, beetle, None).unwrap();
        assert!(l > r && l + r < 0.0, "{l} {r}");
        assert!(t.held_way(0).is_some_and(|w| w.reverse));
        // Clear (16 cm or more off): the held way is forgotten, and the next time it
        // is near the beetle it chooses afresh: at 89° 255° behind, the mirror of the
        // 91° case, and holds that through 91°.
        let far = [at(30.0, 70.0, deg(89.0))];
        assert_eq!(t.keep_clear(0, &far, beetle, None), None);
        assert_eq!(t.held_way(0), None);
        for h in [89.0, 91.0] {
            let (l, r) = t.keep_clear(0, &up(h), beetle, None).unwrap();
            assert!(l > r && l + r < 0.0, "at {h}°: {l} {r}");
            assert!(t.held_way(0).is_some_and(|w| w.dir == w255 && w.reverse));
        }
        // A held way is given up only when beaten by more than the margin: with the
        // beetle at (26, 52), up-left, straight down (270°, reversing, 8.653 cm)
        // scores 0.654 cm better than the held 255° (7.999 cm): under 1 cm, it keeps
        // 255°.
        let ahead_left = Vec2::new(26.0, 52.0);
        t.keep_clear(0, &up(91.0), ahead_left, None).unwrap();
        assert!(t.held_way(0).is_some_and(|w| w.dir == w255));
        // The beetle comes round below-left instead, onto the 255° way (at (26, 38)):
        // 255° now leads at it and some other way beats it by more than 1 cm.
        let below_left = Vec2::new(26.0, 38.0);
        let best = t.escape(0, &up(91.0), below_left);
        let kept = t.score(0, &up(91.0), below_left, w255, true);
        assert!(best.clearance_cm > kept + HOLD_MARGIN_CM, "{best:?} {kept}");
        t.keep_clear(0, &up(91.0), below_left, None).unwrap();
        assert_eq!(t.held_way(0), Some(best));
    }

    #[test]
    fn a_robot_that_took_a_way_out_is_not_turned_off_it_by_its_own_speeds() {
        // From issue 27's quick start (robot 1, 2026-12-25): at (87.6, 78.5) by the
        // top wall (its margin at y = 85.8), facing −116°, the beetle at (95.4, 71.0),
        // 10.8 cm off, coming up from the lower right; the other robot far below.
        // Its best way is 210° (−150°, front end, 34° to turn), along the wall and
        // away; it takes it.
        let mut t = Travel::new(Arena::v1(), RobotConfig::default());
        let beetle = Vec2::new(95.4, 71.0);
        let other = at(84.1, 36.0, 0.0);
        let w210 = Vec2::new(1.0, 0.0).rotated(deg(210.0));
        let first = [at(87.6, 78.5, deg(-116.0)), other];
        let (l, r) = t.keep_clear(0, &first, beetle, None).unwrap();
        assert!(l > r, "it turns right, toward −150°: {l} {r}");
        assert!(t.held_way(0).is_some_and(|w| w.dir == w210 && !w.reverse));
        // Turned to −145° (5° short), the planner's speeds from the log, −243 and
        // 994 steps/s, drive forward (away from the beetle) at (994 − 243) / 2 /
        // 77.637 = 4.837 cm/s but turn left at (994 + 243) / 77.637 / 5.3 =
        // 3.006 rad/s: 21.5° in 0.125 s, to −123.5°, 26.5° off the way. It keeps the
        // way out (turning right) instead.
        let turned = [at(87.6, 78.5, deg(-145.0)), other];
        let (l, r) = t
            .keep_clear(0, &turned, beetle, Some((-243.0, 994.0)))
            .unwrap();
        assert!(l > r, "{l} {r}");
        assert!(t.held_way(0).is_some_and(|w| w.dir == w210));
        // The old rule kept them (and the next period, turned to −120°, took the way
        // out again): their straight way keeps 10.53 cm, at least the best way's
        // 10.81 cm less 0.5.
        let f = turned[0].forward();
        let reach = t.reach(0, &turned, f);
        let kept = t.clearance(turned[0].pos, f, 4.837, 0.0, reach, beetle);
        let best = t.escape(0, &turned, beetle).clearance_cm;
        assert!(kept >= best - KEEP_SLACK_CM, "{kept} {best}");
        // Speeds that drive it on along the way, turning right at 400 / 77.637 / 5.3
        // = 0.972 rad/s (7° in 0.125 s, to −152°, 2° past it), go on as they are.
        let onto = Some((800.0, 400.0));
        assert_eq!(t.keep_clear(0, &turned, beetle, onto), onto);
    }

    #[test]
    fn a_robot_by_the_divider_does_not_escape_into_the_dead_end_below() {
        // From issue 27's CI test (robot 2, 2026-12-25): robot at (53.1, 16.8) facing
        // up, left of the restricted zone (x > 56 − 0.5 is not free), the beetle at
        // (42.8, 22.6), 11.8 cm off, the other robot far off. Down is open to the
        // bottom wall's margin only (16.8 − 4.2 = 12.6 cm: 25 steps of 0.5 cm), a dead
        // end with the zone on one side; up is open the whole 64 cm. The robot that
        // took the way down was caught there; it leaves up, in the direction it faces.
        let mut t = Travel::new(Arena::v1(), RobotConfig::default());
        let robots = [
            at(53.1, 16.8, std::f64::consts::FRAC_PI_2),
            at(29.0, 37.7, 0.0),
        ];
        let beetle = Vec2::new(42.8, 22.6);
        assert_eq!(t.reach(0, &robots, Vec2::new(0.0, -1.0)), 12.5);
        assert_eq!(t.reach(0, &robots, Vec2::new(0.0, 1.0)), 64.0);
        let e = t.escape(0, &robots, beetle);
        assert!(e.dir.dist_plain(Vec2::new(0.0, 1.0)) < 1e-12, "{e:?}");
        let (l, r) = t.keep_clear(0, &robots, beetle, None).unwrap();
        let w = 8.0 * EPUCK_STEPS_PER_CM;
        assert!((l - w).abs() < 1e-6 && (r - w).abs() < 1e-6, "{l} {r}");
    }

    #[test]
    fn a_route_round_the_divider_and_a_stall_replans_then_gives_up() {
        let mut t = Travel::new(Arena::v1(), RobotConfig::default());
        let beetle = Vec2::new(100.0, 80.0);
        let robots = [at(40.0, 30.0, 0.0)];
        let mut tr = t.start(&robots, &[Vec2::new(80.0, 30.0)], 0.0);
        // The inner wall at x = 60 is in the way: more than one leg, the point last.
        assert!(tr[0].route.waypoints.len() >= 2);
        assert_eq!(tr[0].route.goal(robots[0].pos), Vec2::new(80.0, 30.0));
        // Never moving, periods of 0.25 s (exact in binary): a replan every 2 s; the
        // seventh replan, at 7 · 2 = 14 s, gives up and aims (the loop then stands at
        // 14.25 s).
        let mut s = 0.0;
        while tr[0].phase == Phase::Moving && s < 100.0 {
            t.travel_period(0, &mut tr, &robots, beetle, s);
            s += 0.25;
        }
        assert_eq!((tr[0].phase, tr[0].arrived), (Phase::Aiming, false));
        assert_eq!(tr[0].replans, MAX_REPLANS + 1);
        assert_eq!(s, 14.25);
    }
}
