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

/// The planner and controller of one arena and robot model.
#[derive(Debug, Clone)]
pub struct Travel {
    arena: Arena,
    cfg: RobotConfig,
    nav: Nav,
    discs: Vec<Disc>,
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
        }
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
    /// robot closer to the beetle than `spray_keep_distance_cm` that `speeds` (steps/s;
    /// `None`: standing) would not take away from it backs off instead, in travel as
    /// in spray. Facing the beetle it reverses along the line to it; facing away it
    /// drives on (the approach speed is −cruise · cos² of the bearing); with a wall
    /// or another robot behind it leaves 45° or 90° off that line, the first way that
    /// is free (1.5 cm on, a little more than one control step's travel); cornered,
    /// it stands. A beetle following a
    /// robot walks at 2 cm/s, into one that stands, turns or drives past it
    /// (docs/LIVE.md, "Keeping clear of the beetle").
    pub fn keep_clear(
        &self,
        k: usize,
        robots: &[Pose],
        beetle: Vec2,
        speeds: Option<(f64, f64)>,
    ) -> Option<(f64, f64)> {
        let cfg = &self.cfg;
        let pose = &robots[k];
        let to_b = beetle - pose.pos;
        if to_b.norm_plain() >= cfg.spray_keep_distance_cm {
            return speeds;
        }
        let err = wrap_angle_near(to_b.angle() - pose.heading_rad);
        let cos = trig::cos(err);
        let v_steps = speeds.map_or(0.0, |(l, r)| (l + r) / 2.0);
        if v_steps * cos < 0.0 {
            return speeds; // already moving away
        }
        // Straight away from the beetle, or (a wall or a robot behind) the first free
        // way that still does not lead toward it: 45°, then 90° off to either side;
        // none free (a corner): stand (a move into a wall is refused anyway).
        let away = -to_b * (1.0 / to_b.norm_plain().max(1e-9));
        let body = 2.0 * cfg.body_radius_cm;
        let free = |p: Vec2| {
            self.nav.free(&self.arena, p)
                && robots.iter().enumerate().all(|(j, o)| {
                    j == k || o.pos.dist_sq(p) >= sq(body).min(o.pos.dist_sq(pose.pos))
                })
        };
        let dir = [0.0, 45.0, -45.0, 90.0, -90.0]
            .into_iter()
            .map(|a: f64| away.rotated(deg(a)))
            .find(|d| free(pose.pos + *d * 1.5))?;
        // Turn the robot's nearer end to that way and move along it.
        let e = wrap_angle_near(dir.angle() - pose.heading_rad);
        let c = trig::cos(e);
        let turn = if c >= 0.0 {
            e
        } else {
            wrap_angle_near(e + std::f64::consts::PI)
        };
        let (l, r) = turn_toward(turn, cfg);
        let v = cfg.cruise_speed_cm_s * c;
        Some(((l + v) * EPUCK_STEPS_PER_CM, (r + v) * EPUCK_STEPS_PER_CM))
    }

    /// Spraying, one period: wheel speeds (steps/s) that keep robot `pose` aimed at the
    /// beetle (backing off one that has come closer than `spray_keep_distance_cm`), or
    /// `None` when it is aimed and may stand still.
    pub fn spray_period(&self, pose: &Pose, beetle: Vec2) -> Option<(f64, f64)> {
        let cfg = &self.cfg;
        let to_b = beetle - pose.pos;
        let err = wrap_angle_near(to_b.angle() - pose.heading_rad);
        if to_b.norm_plain() < cfg.spray_keep_distance_cm {
            // Back away along the jet axis, steering to stay aimed.
            let (l, r) = turn_toward(err, cfg);
            let v = -cfg.cruise_speed_cm_s * trig::cos(err).max(0.0);
            return Some(((l + v) * EPUCK_STEPS_PER_CM, (r + v) * EPUCK_STEPS_PER_CM));
        }
        if !cfg.track_during_spray || err.abs() <= deg(cfg.aim_tolerance_deg) {
            return None;
        }
        Some(aim_steps_s(pose, beetle, cfg))
    }
}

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
        // 10 cm keep distance): back off, both wheels backwards.
        assert_eq!(t.spray_period(&robots[0], beetle), None);
        let (l, r) = t.spray_period(&robots[0], Vec2::new(20.0, 39.0)).unwrap();
        assert!(l < 0.0 && r < 0.0, "{l} {r}");
    }

    #[test]
    fn a_robot_near_the_beetle_never_moves_closer() {
        let t = Travel::new(Arena::v1(), RobotConfig::default());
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
        // Side-on (90°): it turns, the end nearer the beetle toward it, and stands.
        let side = [at(40.0, 50.0, std::f64::consts::FRAC_PI_2)];
        let (l, r) = t
            .keep_clear(0, &side, beetle, Some((500.0, 500.0)))
            .unwrap();
        assert!((l + r).abs() < 1e-6 && l != 0.0, "{l} {r}");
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
        // 12 cm or more away: whatever it was doing.
        let far = [at(38.0, 50.0, 0.0)];
        assert_eq!(
            t.keep_clear(0, &far, beetle, Some((1.0, 2.0))),
            Some((1.0, 2.0))
        );
        assert_eq!(t.keep_clear(0, &far, beetle, None), None);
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
