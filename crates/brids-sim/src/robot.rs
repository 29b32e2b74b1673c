//! e-puck robots (docs/PAPER.md §11): unicycle kinematics with midpoint integration, a
//! travel planner (a visibility graph around walls and restricted zones, plus reactive
//! circumnavigation of beetles and other robots), and the pump.

use crate::config::RobotConfig;
use brids_env::Arena;
use brids_env::draw::standard_normal_pair;
use brids_geom::{Pose, Vec2, deg, trig, wrap_angle_near};
use brids_geom::{point_segment_distance, point_segment_distance_sq, segment_segment_distance};
use rand::Rng;

/// What a robot is doing in the current iteration.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Phase {
    /// Driving along its route.
    Moving,
    /// At its point, turning to aim the pump at the beetle.
    Aiming,
    /// Arrived and aimed (or gave up); waits for the spray.
    Ready,
}

#[derive(Debug, Clone)]
pub(crate) struct Robot {
    pub pose: Pose,
    /// Unit vector of `pose.heading_rad`, advanced by rotation with each control step
    /// (no sine per step) and set again from the angle at each iteration's start, so it
    /// never drifts more than a few 1e-15 from it.
    pub fwd: Vec2,
    pub pump_on: bool,
    pub phase: Phase,
    /// Waypoints, the action point last.
    pub route: Vec<Vec2>,
    pub route_idx: usize,
    /// Side (+1 counter-clockwise, −1 clockwise) and obstacle id of the current detour.
    pub detour: Option<(i8, usize)>,
    pub arrived: bool,
    /// Spray phase: aimed and not too close; nothing to do until a beetle moves.
    pub settled: bool,
    /// Consecutive control steps whose move was refused.
    pub blocked_ticks: u32,
    /// Travel progress watchdog: the best distance to the point so far, and the control
    /// steps since it last improved by a centimetre.
    pub best_dist: f64,
    pub stall_ticks: u32,
    /// Replans caused by stalls in this iteration (the deadlock breaker counts them).
    pub replans: u32,
    /// Holding this iteration (`brids_env::Choice::Hold`): no travel, no aiming, pump off.
    pub holding: bool,
}

impl Robot {
    pub fn new(pose: Pose) -> Self {
        Self {
            pose,
            fwd: pose.forward(),
            pump_on: false,
            phase: Phase::Ready,
            route: Vec::with_capacity(16),
            route_idx: 0,
            detour: None,
            arrived: false,
            settled: false,
            blocked_ticks: 0,
            best_dist: f64::INFINITY,
            stall_ticks: 0,
            replans: 0,
            holding: false,
        }
    }

    pub fn goal(&self) -> Vec2 {
        self.route.last().copied().unwrap_or(self.pose.pos)
    }
}

/// Extra distance planned routes keep from walls, beyond body radius and wall margin, cm.
const PLAN_MARGIN_CM: f64 = 1.5;

/// Slack on the wall boxes, cm: far more than the rounding of the exact distance test,
/// so the box test never disagrees with it.
const BOX_SLACK_CM: f64 = 1e-6;

/// The static part of the planner: free-space tests and a visibility graph over the
/// corners of inflated inner walls and restricted zones.
#[derive(Debug, Clone)]
pub struct Nav {
    /// Robot centre clearance from walls, cm.
    wall_clear: f64,
    zone_margin: f64,
    /// Bounding boxes (low, high corner) of the inner walls grown by `wall_clear` and
    /// `BOX_SLACK_CM`: a point outside one is certainly clear of that wall.
    wall_boxes: Vec<(Vec2, Vec2)>,
    /// Bounding boxes (low, high corner) of all walls, outer ones included.
    seg_boxes: Vec<(Vec2, Vec2)>,
    nodes: Vec<Vec2>,
    /// visible[i * n + j].
    visible: Vec<bool>,
    // Scratch for Dijkstra (start = n, goal = n + 1).
    dist: Vec<f64>,
    prev: Vec<usize>,
    done: Vec<bool>,
    vis_start: Vec<bool>,
    vis_goal: Vec<bool>,
    dyn_nodes: Vec<Vec2>,
    // Scratch for `plan_with_discs` (its node count varies with the discs).
    dyn_dist: Vec<f64>,
    dyn_prev: Vec<usize>,
    dyn_done: Vec<bool>,
    /// A* heuristic: straight-line distance from each node to the goal.
    dyn_h: Vec<f64>,
    blocking: Vec<Disc>,
}

/// Unit vectors at `N` equal steps round the circle, the first along +x.
fn rim_directions<const N: usize>() -> [Vec2; N] {
    std::array::from_fn(|i| Vec2::from_angle(i as f64 * std::f64::consts::TAU / N as f64))
}

/// The 8 and 12 directions of the polygons round keep-out discs and of escape points, and
/// the circumscribing factors 1 / cos(π/n) (computed once: they are constants).
struct RimTables {
    dir8: [Vec2; 8],
    dir12: [Vec2; 12],
    circum8: f64,
    circum12: f64,
}

fn rim_tables() -> &'static RimTables {
    static TABLES: std::sync::OnceLock<RimTables> = std::sync::OnceLock::new();
    TABLES.get_or_init(|| RimTables {
        dir8: rim_directions::<8>(),
        dir12: rim_directions::<12>(),
        circum8: 1.0 / trig::cos(std::f64::consts::PI / 8.0),
        circum12: 1.0 / trig::cos(std::f64::consts::PI / 12.0),
    })
}

impl Nav {
    /// The planner for `arena` and robots of `robot`'s size and margins.
    pub fn new(arena: &Arena, robot: &RobotConfig) -> Self {
        let wall_clear = robot.body_radius_cm + robot.wall_margin_cm;
        let zone_margin = robot.wall_margin_cm;
        // Nodes and planned legs keep PLAN_MARGIN_CM more than the hard clearance, so
        // that wheel noise and the controller's overshoot do not graze a wall end.
        let node_off = wall_clear + PLAN_MARGIN_CM + 0.5;
        let mut cand = Vec::new();
        let n_inner = arena.config().walls.len();
        for w in &arena.walls()[..n_inner] {
            let Some(t) = (w.b - w.a).normalized() else {
                continue;
            };
            let n = Vec2::new(-t.y, t.x);
            for (end, dir) in [(w.a, -1.0), (w.b, 1.0)] {
                cand.push(end + t * (dir * node_off) + n * node_off);
                cand.push(end + t * (dir * node_off) - n * node_off);
            }
        }
        for z in arena.restricted() {
            let v = z.shape.vertices();
            let k = v.len();
            let area: f64 = (0..k).map(|i| v[i].cross(v[(i + 1) % k])).sum::<f64>() / 2.0;
            let orient = area.signum();
            for i in 0..k {
                let (p, c, nx) = (v[(i + k - 1) % k], v[i], v[(i + 1) % k]);
                let e1 = c - p;
                let e2 = nx - c;
                // Convex corner (for the polygon's orientation)?
                if e1.cross(e2) * orient <= 0.0 {
                    continue;
                }
                // Outward normals: rotate edges clockwise for a counter-clockwise polygon.
                let out = |e: Vec2| {
                    let u = e.normalized().unwrap_or(Vec2::ZERO);
                    Vec2::new(u.y, -u.x) * orient
                };
                cand.push(c + (out(e1) + out(e2)) * (zone_margin + 0.5));
            }
        }
        let grow = wall_clear + BOX_SLACK_CM;
        let wall_boxes = arena.walls()[..n_inner]
            .iter()
            .map(|w| {
                (
                    Vec2::new(w.a.x.min(w.b.x) - grow, w.a.y.min(w.b.y) - grow),
                    Vec2::new(w.a.x.max(w.b.x) + grow, w.a.y.max(w.b.y) + grow),
                )
            })
            .collect();
        let mut nav = Self {
            wall_clear,
            zone_margin,
            wall_boxes,
            seg_boxes: arena
                .walls()
                .iter()
                .map(|w| {
                    (
                        Vec2::new(w.a.x.min(w.b.x), w.a.y.min(w.b.y)),
                        Vec2::new(w.a.x.max(w.b.x), w.a.y.max(w.b.y)),
                    )
                })
                .collect(),
            nodes: Vec::new(),
            visible: Vec::new(),
            dist: Vec::new(),
            prev: Vec::new(),
            done: Vec::new(),
            vis_start: Vec::new(),
            vis_goal: Vec::new(),
            dyn_nodes: Vec::new(),
            dyn_dist: Vec::new(),
            dyn_prev: Vec::new(),
            dyn_done: Vec::new(),
            dyn_h: Vec::new(),
            blocking: Vec::new(),
        };
        nav.nodes = cand.into_iter().filter(|&p| nav.free(arena, p)).collect();
        let n = nav.nodes.len();
        nav.visible = vec![false; n * n];
        for i in 0..n {
            for j in 0..n {
                nav.visible[i * n + j] = i != j
                    && nav.segment_clear(
                        arena,
                        nav.nodes[i],
                        nav.nodes[j],
                        wall_clear + PLAN_MARGIN_CM,
                    );
            }
        }
        nav.dist = vec![0.0; n + 2];
        nav.prev = vec![0; n + 2];
        nav.done = vec![false; n + 2];
        nav.vis_start = vec![false; n];
        nav.vis_goal = vec![false; n];
        nav
    }

    /// True when a robot centre may stand at `p`.
    pub fn free(&self, arena: &Arena, p: Vec2) -> bool {
        let c = self.wall_clear;
        let n_inner = arena.config().walls.len();
        // Outer walls (the platform's border) reduce to coordinate tests.
        let inside = if arena.config().platform.outer_walls {
            p.x >= c && p.x <= arena.width_cm() - c && p.y >= c && p.y <= arena.height_cm() - c
        } else {
            arena.on_platform(p)
        };
        inside
            && arena.walls()[..n_inner]
                .iter()
                .zip(&self.wall_boxes)
                .all(|(w, &(lo, hi))| {
                    // Outside the grown box: farther than `c` (the exact test agrees).
                    p.x < lo.x
                        || p.x > hi.x
                        || p.y < lo.y
                        || p.y > hi.y
                        || point_segment_distance_sq(p, w.a, w.b) >= c * c
                })
            && arena.restricted().iter().all(|z| {
                !z.shape.near_bbox(p, self.zone_margin) || z.shape.distance(p) >= self.zone_margin
            })
    }

    /// True when a robot centre may move along `a`–`b` keeping `clear` from walls.
    fn segment_clear(&self, arena: &Arena, a: Vec2, b: Vec2, clear: f64) -> bool {
        let (lo_x, hi_x) = (a.x.min(b.x) - clear, a.x.max(b.x) + clear);
        let (lo_y, hi_y) = (a.y.min(b.y) - clear, a.y.max(b.y) + clear);
        arena.on_platform(a)
            && arena.on_platform(b)
            && arena
                .walls()
                .iter()
                .zip(&self.seg_boxes)
                .all(|(w, &(lo, hi))| {
                    // Bounding boxes at least `clear` apart: the distance is at least
                    // `clear` (the same answer as the exact test, which allows 1e-9 of
                    // rounding).
                    hi.x < lo_x
                        || lo.x > hi_x
                        || hi.y < lo_y
                        || lo.y > hi_y
                        || segment_segment_distance(a, b, w.a, w.b) >= clear - 1e-9
                })
            && arena
                .restricted()
                .iter()
                .all(|z| !z.shape.intersects_segment(a, b))
    }

    /// Plans a route from `start` to `goal` around the static obstacles *and* the keep-out
    /// `discs` as they are now (each approximated by a circumscribed polygon), into
    /// `route`. Used when the reactive layer is stuck (a robot parked on the rim of the
    /// beetle's disc, say). Returns false, leaving a static route, when no such route
    /// exists.
    pub fn plan_with_discs(
        &mut self,
        arena: &Arena,
        start: Vec2,
        goal: Vec2,
        discs: &[Disc],
        route: &mut Vec<Vec2>,
    ) -> bool {
        let clear = self.wall_clear + PLAN_MARGIN_CM;
        let start_clear = clear.min(arena.wall_distance(start)) - 1e-6;
        // The straight leg, when it is clear, is the shortest route: no graph needed.
        // (The same test as the graph's start–goal edge below.)
        let holds = |d: &Disc, p: Vec2| p.dist_sq(d.center) < d.radius * d.radius;
        if discs.iter().all(|d| {
            holds(d, start)
                || holds(d, goal)
                || point_segment_distance_sq(d.center, start, goal) >= d.radius * d.radius
        }) && self.segment_clear(arena, start, goal, start_clear)
        {
            route.clear();
            route.push(goal);
            return true;
        }
        let mut pts = std::mem::take(&mut self.dyn_nodes);
        pts.clear();
        pts.extend_from_slice(&self.nodes);
        let rims = rim_tables();
        for d in discs {
            let (dirs, circum): (&[Vec2], f64) = if d.radius > 12.0 {
                (&rims.dir12, rims.circum12)
            } else {
                (&rims.dir8, rims.circum8)
            };
            let r = (d.radius + 1.0) * circum;
            for &u in dirs {
                let q = d.center + u * r;
                if discs
                    .iter()
                    .all(|o| q.dist_sq(o.center) >= o.radius * o.radius)
                    && self.free(arena, q)
                {
                    pts.push(q);
                }
            }
        }
        let n = pts.len();
        let (s, g) = (n, n + 1);
        let node = |i: usize| {
            if i == s {
                start
            } else if i == g {
                goal
            } else {
                pts[i]
            }
        };
        // Discs holding the start (the robot is leaving them) or the goal do not block.
        // Legs between two static nodes reuse the static visibility (the same test).
        let n_static = self.nodes.len();
        let (mut dist, mut prev, mut done) = (
            std::mem::take(&mut self.dyn_dist),
            std::mem::take(&mut self.dyn_prev),
            std::mem::take(&mut self.dyn_done),
        );
        let mut blocking = std::mem::take(&mut self.blocking);
        let mut h = std::mem::take(&mut self.dyn_h);
        blocking.clear();
        blocking.extend(
            discs
                .iter()
                .filter(|d| {
                    !(start.dist_plain(d.center) < d.radius || goal.dist_plain(d.center) < d.radius)
                })
                .copied(),
        );
        let linked = |u: usize, v: usize| {
            let (a, b) = (node(u), node(v));
            let c = if u == s || v == s { start_clear } else { clear };
            // Both tests are pure: the cheap disc test goes first.
            blocking
                .iter()
                .all(|d| point_segment_distance_sq(d.center, a, b) >= d.radius * d.radius)
                && if u < n_static && v < n_static {
                    self.visible[u * n_static + v]
                } else {
                    self.segment_clear(arena, a, b, c)
                }
        };
        dist.clear();
        dist.resize(n + 2, f64::INFINITY);
        prev.clear();
        prev.resize(n + 2, usize::MAX);
        done.clear();
        done.resize(n + 2, false);
        // A*: the straight-line distance to the goal never overestimates and obeys the
        // triangle inequality, so the first time the goal is taken its route is a
        // shortest one, after far fewer nodes (and far fewer leg tests) than Dijkstra.
        h.clear();
        h.extend((0..n + 2).map(|i| node(i).dist_plain(goal)));
        dist[s] = 0.0;
        loop {
            let mut u = usize::MAX;
            let mut best_f = f64::INFINITY;
            for i in 0..n + 2 {
                if !done[i] && dist[i] + h[i] < best_f {
                    best_f = dist[i] + h[i];
                    u = i;
                }
            }
            if u == usize::MAX || u == g {
                break;
            }
            done[u] = true;
            let best = dist[u];
            let pu = node(u);
            for v in 0..n + 2 {
                if done[v] || v == s {
                    continue;
                }
                let d = best + pu.dist_plain(node(v));
                if d < dist[v] && linked(u, v) {
                    dist[v] = d;
                    prev[v] = u;
                }
            }
        }
        route.clear();
        let found = dist[g].is_finite();
        if found {
            let mut v = g;
            while v != s {
                route.push(node(v));
                v = prev[v];
            }
            route.reverse();
        }
        self.dyn_nodes = pts;
        self.blocking = blocking;
        self.dyn_dist = dist;
        self.dyn_prev = prev;
        self.dyn_done = done;
        self.dyn_h = h;
        if !found {
            self.plan(arena, start, goal, route);
        }
        found
    }

    /// Plans a route from `start` to `goal` into `route` (waypoints, `goal` last).
    pub fn plan(&mut self, arena: &Arena, start: Vec2, goal: Vec2, route: &mut Vec<Vec2>) {
        route.clear();
        // A robot pressed against a wall may leave it: clear from its own position.
        let clear = self.wall_clear + PLAN_MARGIN_CM;
        let start_clear = clear.min(arena.wall_distance(start)) - 1e-6;
        if self.segment_clear(arena, start, goal, start_clear.min(clear)) {
            route.push(goal);
            return;
        }
        let n = self.nodes.len();
        for i in 0..n {
            self.vis_start[i] = self.segment_clear(arena, start, self.nodes[i], start_clear);
            self.vis_goal[i] = self.segment_clear(arena, self.nodes[i], goal, clear);
        }
        // Dijkstra over nodes 0..n, start = n, goal = n + 1 (O(n²), n is small).
        let (s, g) = (n, n + 1);
        for i in 0..n + 2 {
            self.dist[i] = f64::INFINITY;
            self.done[i] = false;
            self.prev[i] = usize::MAX;
        }
        self.dist[s] = 0.0;
        let pos = |nav: &Nav, i: usize| {
            if i == s {
                start
            } else if i == g {
                goal
            } else {
                nav.nodes[i]
            }
        };
        loop {
            let mut u = usize::MAX;
            let mut best = f64::INFINITY;
            for i in 0..n + 2 {
                if !self.done[i] && self.dist[i] < best {
                    best = self.dist[i];
                    u = i;
                }
            }
            if u == usize::MAX || u == g {
                break;
            }
            self.done[u] = true;
            let pu = pos(self, u);
            for v in 0..n + 2 {
                if self.done[v] || v == s {
                    continue;
                }
                let linked = match (u, v) {
                    (u, v) if u == s && v == g => false,
                    (u, v) if u == s => self.vis_start[v],
                    (u, v) if v == g => u < n && self.vis_goal[u],
                    (u, v) => self.visible[u * n + v],
                };
                if linked {
                    let d = best + pu.dist_plain(pos(self, v));
                    if d < self.dist[v] {
                        self.dist[v] = d;
                        self.prev[v] = u;
                    }
                }
            }
        }
        if self.dist[g].is_finite() {
            let mut v = g;
            while v != s {
                route.push(pos(self, v));
                v = self.prev[v];
            }
            route.reverse();
        } else {
            // Unreachable: head straight for it; the reactive layer and the travel time
            // limit deal with the rest.
            route.push(goal);
        }
    }
}

/// A disc a travelling robot keeps out of.
#[derive(Debug, Clone, Copy)]
pub struct Disc {
    /// Centre, cm.
    pub center: Vec2,
    /// Radius, cm (a beetle's `beetle_clearance_cm`; for a robot two body radii and
    /// `robot_gap_cm`).
    pub radius: f64,
    /// A distinct id per disc (beetles first, then robots), so a detour keeps its side.
    pub id: usize,
    /// The disc is another robot's.
    pub robot: bool,
    /// That robot has the right of way (a lower index, and moving): give way to it.
    pub priority: bool,
}

/// Fills `discs` with the keep-out discs of the points where the other robots will
/// stand (`targets[j]`, j ≠ k), each of radius `keep_out_cm`, skipping points within
/// `keep_out_cm` of robot k's own; ids start after the `first_id` beetle discs. Every
/// robot plans its route round these at an iteration's start, in the simulator and on
/// the live platform alike.
pub fn standing_discs(
    targets: &[Vec2],
    k: usize,
    keep_out_cm: f64,
    first_id: usize,
    discs: &mut Vec<Disc>,
) {
    discs.clear();
    for (j, &t) in targets.iter().enumerate() {
        if j != k && t.dist_plain(targets[k]) >= keep_out_cm {
            discs.push(Disc {
                center: t,
                radius: keep_out_cm,
                id: first_id + j,
                robot: true,
                priority: false,
            });
        }
    }
}

/// Chooses where robot `k` should head this control step. `discs` holds the keep-out
/// discs of beetles and other robots (not robot `k` itself).
pub(crate) fn steer_point(robot: &mut Robot, nav: &Nav, arena: &Arena, discs: &[Disc]) -> Vec2 {
    let p = robot.pose.pos;
    steer(
        p,
        &robot.route,
        &mut robot.route_idx,
        &mut robot.detour,
        nav,
        arena,
        discs,
    )
}

/// A route being followed: the planner's waypoints, the next one, and the side of the
/// obstacle currently being gone round. The live platform follows routes with it
/// through the very code the simulator's robots use ([`steer_point`]).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Route {
    /// Waypoints, cm, the destination last (empty: no route yet).
    pub waypoints: Vec<Vec2>,
    /// Index of the waypoint headed for.
    pub next: usize,
    /// Side (+1 counter-clockwise, −1 clockwise) and disc id of the current detour.
    pub detour: Option<(i8, usize)>,
}

impl Route {
    /// Plans a new route from `start` to `goal` (around the static obstacles and, when
    /// `discs` is not empty, the keep-out discs as they are now) and starts following it
    /// (the detour side is kept: a replanning robot flips it first, as the simulator's
    /// do). Returns false when no route clears the discs (a static route is planned).
    pub fn plan(
        &mut self,
        nav: &mut Nav,
        arena: &Arena,
        start: Vec2,
        goal: Vec2,
        discs: &[Disc],
    ) -> bool {
        self.next = 0;
        if discs.is_empty() {
            nav.plan(arena, start, goal, &mut self.waypoints);
            true
        } else {
            nav.plan_with_discs(arena, start, goal, discs, &mut self.waypoints)
        }
    }

    /// The destination (the last waypoint), or `at` without a route.
    pub fn goal(&self, at: Vec2) -> Vec2 {
        self.waypoints.last().copied().unwrap_or(at)
    }

    /// Where a robot at `p` should head this control step, going round `discs` (the
    /// keep-out discs of beetles and other robots); `p` itself without a route.
    pub fn steer(&mut self, p: Vec2, nav: &Nav, arena: &Arena, discs: &[Disc]) -> Vec2 {
        if self.waypoints.is_empty() {
            return p;
        }
        steer(
            p,
            &self.waypoints,
            &mut self.next,
            &mut self.detour,
            nav,
            arena,
            discs,
        )
    }
}

/// The one route-following rule behind [`steer_point`] and [`Route::steer`].
fn steer(
    p: Vec2,
    route: &[Vec2],
    route_idx: &mut usize,
    detour: &mut Option<(i8, usize)>,
    nav: &Nav,
    arena: &Arena,
    discs: &[Disc],
) -> Vec2 {
    // Advance along the route (within 2 cm of a waypoint: the next one).
    while *route_idx + 1 < route.len() && p.dist_sq(route[*route_idx]) < 4.0 {
        *route_idx += 1;
    }
    let w = route[(*route_idx).min(route.len() - 1)];
    // Distances are compared squared (no square roots): r² for "within r", and
    // `inner(d)²` for "more than 0.5 cm inside the rim".
    let inner = |d: &Disc| {
        let r = (d.radius - 0.5).max(0.0);
        r * r
    };
    // Too close to a robot with the right of way: back off from it (or step aside).
    for d in discs {
        let rel = p - d.center;
        let r2 = rel.norm_sq();
        if d.priority && r2 < d.radius * d.radius {
            let away = if r2 > 1e-24 {
                rel * (1.0 / r2.sqrt())
            } else {
                Vec2::new(1.0, 0.0)
            };
            for dir in [away, Vec2::new(-away.y, away.x), Vec2::new(away.y, -away.x)] {
                if nav.free(arena, p + dir * 3.0) {
                    return p + dir * 10.0;
                }
            }
        }
    }
    // Inside a disc: get out first, unless the waypoint itself leads away. A robot
    // with the right of way does not leave another robot's disc: that one backs off.
    for d in discs {
        let rel = p - d.center;
        if d.robot && !d.priority {
            continue;
        }
        if rel.norm_sq() < inner(d) && w.dist_sq(d.center) >= d.radius * d.radius {
            if (w - p).dot(rel) > 0.0 && nav.free(arena, p + (w - p) * 0.5) {
                return w;
            }
            return escape_point(p, w, d, discs, nav, arena);
        }
    }
    // The nearest disc blocking the straight way to the waypoint.
    let mut block: Option<(f64, Disc)> = None;
    for d in discs {
        let r2 = d.radius * d.radius;
        if w.dist_sq(d.center) < r2 || p.dist_sq(d.center) < inner(d) {
            continue;
        }
        if point_segment_distance_sq(d.center, p, w) < r2 {
            let along = (d.center - p).dot(w - p);
            if block.is_none_or(|(a, _)| along < a) {
                block = Some((along, *d));
            }
        }
    }
    let Some((_, d)) = block else {
        *detour = None;
        return w;
    };
    let side = match *detour {
        Some((s, id)) if id == d.id => s,
        _ => {
            let s0: i8 = if (w - p).cross(d.center - p) >= 0.0 {
                1
            } else {
                -1
            };
            // Prefer the shorter side unless its way round is not free.
            let s = if nav.free(arena, detour_point(p, &d, s0, LEAD_CHOOSE)) {
                s0
            } else {
                -s0
            };
            *detour = Some((s, d.id));
            s
        }
    };
    detour_point(p, &d, side, LEAD_STEER)
}

/// Where to leave disc `d` from inside it: the free rim point (of 12) that makes the
/// shortest way robot → rim → waypoint, preferring points on the robot's side.
fn escape_point(p: Vec2, w: Vec2, d: &Disc, discs: &[Disc], nav: &Nav, arena: &Arena) -> Vec2 {
    let r = d.radius + 2.0;
    // The rim directions start from the robot's own bearing from the centre.
    let rel = p - d.center;
    let n = rel.norm_plain();
    let base = if n > 1e-12 {
        rel * (1.0 / n)
    } else {
        Vec2::new(1.0, 0.0)
    };
    let mut best: Option<(f64, Vec2)> = None;
    for &u in &rim_tables().dir12 {
        let q = d.center + rotate(u, base) * r;
        // The tests are pure, so the cheap ones go first: a point that crosses another
        // disc, or that would not beat the best so far, needs no free-space test (the
        // same choice as testing free space first).
        // Not through another disc the robot is not already in.
        // Passing close by the centre is what the disc is for: penalise it.
        let graze = point_segment_distance(d.center, p, q);
        let cost = p.dist_plain(q) + q.dist_plain(w) + 3.0 * (d.radius - graze).max(0.0);
        if !best.is_none_or(|(c, _)| cost < c) {
            continue;
        }
        let crosses_other = discs.iter().any(|o| {
            let r2 = o.radius * o.radius;
            o.id != d.id
                && p.dist_sq(o.center) >= r2
                && point_segment_distance_sq(o.center, p, q) < r2
        });
        if crosses_other {
            continue;
        }
        if !nav.free(arena, q) || !nav.free(arena, (p + q) * 0.5) {
            continue;
        }
        best = Some((cost, q));
    }
    best.map(|(_, q)| q).unwrap_or(w)
}

/// A point on the disc's rim ahead of the robot's tangent point on side `side`.
/// `lead` is (cos, sin) of the lead angle past the tangent point.
fn detour_point(p: Vec2, d: &Disc, side: i8, lead: (f64, f64)) -> Vec2 {
    let rel = p - d.center;
    let dist = rel.norm_plain().max(1e-9);
    let r = d.radius + 1.0;
    // The tangent point is at angle α = acos(r / dist) from the robot's bearing.
    let (cos_a, sin_a) = if dist > r {
        let c = r / dist;
        (c, ((1.0 - c) * (1.0 + c)).sqrt())
    } else {
        (1.0, 0.0)
    };
    let s = side as f64;
    // Rotation by s · (α + lead), composed from the two rotations' cosines and sines.
    let rot = rotate(Vec2::new(cos_a, s * sin_a), Vec2::new(lead.0, s * lead.1));
    d.center + rotate(rot, rel * (1.0 / dist)) * r
}

/// `u` rotated by the angle of the unit vector `by` (complex multiplication).
#[inline]
fn rotate(u: Vec2, by: Vec2) -> Vec2 {
    Vec2::new(u.x * by.x - u.y * by.y, u.x * by.y + u.y * by.x)
}

/// (cos, sin) of the lead angles past the tangent point: 0.6 rad to choose a side,
/// 0.35 rad to steer.
const LEAD_CHOOSE: (f64, f64) = (0.8253356149096783, 0.5646424733950354);
const LEAD_STEER: (f64, f64) = (0.9393727128473789, 0.34289780745545134);

/// Wheel speeds (left, right), cm/s, that drive toward `aim`. `final_goal`: slow down.
/// `fwd` is the unit vector of `pose.heading_rad` (computed once per control step).
pub fn drive_toward(
    pose: &Pose,
    fwd: Vec2,
    aim: Vec2,
    final_goal: bool,
    cfg: &RobotConfig,
) -> (f64, f64) {
    let to = aim - pose.pos;
    // cos(err) from the vectors, not from err: it does not wait for the arc tangent.
    let dist = to.norm_plain();
    let cos_err = if dist > 1e-12 {
        (fwd.dot(to) * (1.0 / dist)).clamp(-1.0, 1.0)
    } else {
        1.0
    };
    let mut err = wrap_angle_near(to.angle() - pose.heading_rad);
    // An e-puck drives backwards as well as forwards: a point behind is reached in
    // reverse rather than after a half turn.
    let dir = if cfg.allow_reverse && err.abs() > std::f64::consts::FRAC_PI_2 {
        err = wrap_angle_near(err - std::f64::consts::PI);
        -1.0
    } else {
        1.0
    };
    let half_base = cfg.wheel_base_cm / 2.0;
    let omega_max = cfg.cruise_speed_cm_s / half_base;
    let omega = (cfg.turn_gain_per_s * err).clamp(-omega_max, omega_max);
    let v = if err.abs() > deg(cfg.turn_in_place_deg) {
        0.0
    } else {
        let slow = if final_goal {
            (dist * (1.0 / cfg.slow_radius_cm)).clamp(0.15, 1.0)
        } else {
            1.0
        };
        // Reversing turns the error by π: its cosine changes sign.
        cfg.cruise_speed_cm_s * slow * (dir * cos_err).max(0.0) * dir
    };
    wheels(v, omega, cfg)
}

/// Wheel speeds that turn on the spot toward bearing error `err`.
pub fn turn_toward(err: f64, cfg: &RobotConfig) -> (f64, f64) {
    let half_base = cfg.wheel_base_cm / 2.0;
    let omega_max = cfg.cruise_speed_cm_s / half_base;
    wheels(
        0.0,
        (cfg.turn_gain_per_s * err).clamp(-omega_max, omega_max),
        cfg,
    )
}

fn wheels(v: f64, omega: f64, cfg: &RobotConfig) -> (f64, f64) {
    let half_base = cfg.wheel_base_cm / 2.0;
    let (mut l, mut r) = (v - omega * half_base, v + omega * half_base);
    let m = l.abs().max(r.abs());
    if m > cfg.max_wheel_speed_cm_s {
        let k = cfg.max_wheel_speed_cm_s / m;
        l *= k;
        r *= k;
    }
    (l, r)
}

/// One control step of unicycle kinematics with midpoint integration; returns the new
/// pose (the caller decides whether the move is allowed).
/// `fwd` is the unit vector of `pose.heading_rad`; the robot moves along it turned by half
/// the step's rotation (the midpoint heading), so only the small half-angle needs a sine.
/// Returns the new pose and the new heading's unit vector (`fwd` turned by the whole
/// rotation, from the half-angle's cosine and sine by the double-angle formulas).
pub(crate) fn integrate<R: Rng + ?Sized>(
    pose: &Pose,
    fwd: Vec2,
    wheels: (f64, f64),
    dt: f64,
    cfg: &RobotConfig,
    rng: &mut R,
) -> (Pose, Vec2) {
    let (mut l, mut r) = wheels;
    if cfg.wheel_noise_frac > 0.0 {
        let (zl, zr) = standard_normal_pair(rng);
        l *= 1.0 + cfg.wheel_noise_frac * zl;
        r *= 1.0 + cfg.wheel_noise_frac * zr;
        l = l.clamp(-cfg.max_wheel_speed_cm_s, cfg.max_wheel_speed_cm_s);
        r = r.clamp(-cfg.max_wheel_speed_cm_s, cfg.max_wheel_speed_cm_s);
    }
    let v = (l + r) / 2.0;
    // Times the reciprocal: the division does not wait for the wheel speeds.
    let omega = (r - l) * (1.0 / cfg.wheel_base_cm);
    let (s, c) = trig::sin_cos_small(omega * dt / 2.0);
    let half = Vec2::new(c, s);
    let mid = rotate(fwd, half);
    (
        Pose {
            pos: pose.pos + mid * (v * dt),
            heading_rad: wrap_angle_near(pose.heading_rad + omega * dt),
        },
        rotate(mid, half),
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    fn quiet() -> RobotConfig {
        RobotConfig {
            wheel_noise_frac: 0.0,
            ..RobotConfig::default()
        }
    }

    #[test]
    fn midpoint_unicycle_hand_values() {
        let cfg = quiet();
        let mut rng = ChaCha8Rng::seed_from_u64(0);
        // One 0.05 s step from the origin, heading +x.
        let mut step = |wheels| {
            integrate(
                &Pose::new(0.0, 0.0, 0.0),
                Vec2::new(1.0, 0.0),
                wheels,
                0.05,
                &cfg,
                &mut rng,
            )
        };
        // Straight: both wheels 8 cm/s for 0.05 s → 0.4 cm along +x.
        let (p, _) = step((8.0, 8.0));
        assert!((p.pos.x - 0.4).abs() < 1e-12 && p.pos.y.abs() < 1e-12);
        // Spin: (−2.65, 2.65) → ω = 5.3 / 5.3 = 1 rad/s; 0.05 s → 0.05 rad, no move.
        let (p, fwd) = step((-2.65, 2.65));
        assert!((p.heading_rad - 0.05).abs() < 1e-12 && p.pos.norm_plain() < 1e-12);
        // The returned unit vector is that of the new heading: (cos 0.05, sin 0.05) =
        // (0.99875026, 0.04997917).
        assert!((fwd.x - 0.05f64.cos()).abs() < 1e-15 && (fwd.y - 0.05f64.sin()).abs() < 1e-15);
        // Arc: l = 7, r = 9 → v = 8, ω = 2/5.3; midpoint heading ω·dt/2 = 0.009434;
        // x = 0.4 cos(0.009434) = 0.399982, y = 0.4 sin(0.009434) = 0.0037735.
        let (p, _) = step((7.0, 9.0));
        let mid: f64 = 2.0 / 5.3 * 0.025;
        assert!((p.pos.x - 0.4 * mid.cos()).abs() < 1e-12);
        assert!((p.pos.y - 0.4 * mid.sin()).abs() < 1e-12);
    }

    #[test]
    fn wheel_speeds_respect_the_limit() {
        let cfg = quiet();
        for e in [-3.0, -1.0, -0.1, 0.0, 0.3, 2.0] {
            let aim = Vec2::from_angle(e) * 50.0;
            let (l, r) = drive_toward(
                &Pose::new(0.0, 0.0, 0.0),
                Vec2::new(1.0, 0.0),
                aim,
                false,
                &cfg,
            );
            assert!(
                l.abs() <= 12.8 + 1e-12 && r.abs() <= 12.8 + 1e-12,
                "{l} {r}"
            );
        }
    }

    #[test]
    fn a_public_route_steers_exactly_as_a_simulated_robot() {
        // The live platform's `Route` and the simulator's `steer_point` are one rule:
        // walking a robot along its steer points, both give the same points and detours.
        let arena = Arena::v1();
        let mut nav = Nav::new(&arena, &quiet());
        let (start, goal) = (Vec2::new(40.0, 30.0), Vec2::new(80.0, 30.0));
        let beetle = Disc {
            center: Vec2::new(50.0, 55.0),
            radius: 20.0,
            id: 0,
            robot: false,
            priority: false,
        };
        let mut robot = Robot::new(Pose::new(start.x, start.y, 0.0));
        nav.plan(&arena, start, goal, &mut robot.route);
        let mut route = Route::default();
        route.plan(&mut nav, &arena, start, goal, &[]);
        assert_eq!(route.waypoints, robot.route);
        assert_eq!(route.goal(start), goal);
        let mut p = start;
        for _ in 0..200 {
            robot.pose.pos = p;
            let a = steer_point(&mut robot, &nav, &arena, &[beetle]);
            let b = route.steer(p, &nav, &arena, &[beetle]);
            assert_eq!(a, b);
            assert_eq!((route.next, route.detour), (robot.route_idx, robot.detour));
            p = p + (a - p) * (1.0f64).min(1.0 / (a - p).norm_plain().max(1e-9));
        }
        // Without a route a robot stays where it is.
        assert_eq!(Route::default().steer(p, &nav, &arena, &[]), p);
    }

    #[test]
    fn route_goes_around_the_divider() {
        let arena = Arena::v1();
        let mut nav = Nav::new(&arena, &quiet());
        let mut route = Vec::new();
        // From area 1 (40, 30) to area 4 (80, 30): the wall x = 60, y ≤ 45 is in the way.
        nav.plan(
            &arena,
            Vec2::new(40.0, 30.0),
            Vec2::new(80.0, 30.0),
            &mut route,
        );
        assert!(route.len() >= 2, "{route:?}");
        assert_eq!(*route.last().unwrap(), Vec2::new(80.0, 30.0));
        // Every leg keeps the robot clear of the wall and out of the restricted zone.
        let mut prev = Vec2::new(40.0, 30.0);
        for &w in &route {
            assert!(
                nav.segment_clear(&arena, prev, w, 4.2 - 1e-6),
                "{prev:?} → {w:?}"
            );
            assert!(w.y > 45.0 || w == Vec2::new(80.0, 30.0));
            prev = w;
        }
        // A clear straight line stays one leg.
        nav.plan(
            &arena,
            Vec2::new(10.0, 10.0),
            Vec2::new(40.0, 30.0),
            &mut route,
        );
        assert_eq!(route, vec![Vec2::new(40.0, 30.0)]);
    }

    #[test]
    fn detours_keep_out_of_the_beetle_disc() {
        let arena = Arena::v1();
        let cfg = quiet();
        let nav = Nav::new(&arena, &cfg);
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        // Beetle at (60, 65); robot from (30, 65) to (90, 65), straight through it.
        let disc = [Disc {
            center: Vec2::new(60.0, 65.0),
            radius: 20.0,
            id: 0,
            robot: false,
            priority: false,
        }];
        let mut r = Robot::new(Pose::new(30.0, 65.0, 0.0));
        r.route.push(Vec2::new(90.0, 65.0));
        let mut min_d = f64::INFINITY;
        let mut reached = false;
        for _ in 0..2000 {
            let aim = steer_point(&mut r, &nav, &arena, &disc);
            let w = drive_toward(&r.pose, r.fwd, aim, true, &cfg);
            (r.pose, r.fwd) = integrate(&r.pose, r.fwd, w, 0.05, &cfg, &mut rng);
            min_d = min_d.min(r.pose.pos.dist_plain(disc[0].center));
            if r.pose.pos.dist_plain(Vec2::new(90.0, 65.0)) < 1.0 {
                reached = true;
                break;
            }
        }
        assert!(reached, "ended at {:?}", r.pose);
        assert!(min_d >= 19.5, "came within {min_d} cm");
    }

    #[test]
    fn lead_constants_are_their_angles() {
        // (cos 0.6, sin 0.6) and (cos 0.35, sin 0.35), to the last bit or one ulp.
        for (lead, a) in [(LEAD_CHOOSE, 0.6f64), (LEAD_STEER, 0.35)] {
            assert!((lead.0 - a.cos()).abs() < 2e-16 && (lead.1 - a.sin()).abs() < 2e-16);
        }
    }

    #[test]
    fn detour_point_by_hand() {
        // Robot at (40, 0), disc of radius 20 at the origin: rim radius r = 21, the tangent
        // point is at α = acos(21/40) = 58.33° from the robot's bearing (0°). With no lead:
        // (21 · 0.525, ±21 · sin α) = (11.025, ±17.8717).
        let d = Disc {
            center: Vec2::ZERO,
            radius: 20.0,
            id: 0,
            robot: false,
            priority: false,
        };
        let sin_a = (1.0f64 - 0.525 * 0.525).sqrt();
        for side in [1i8, -1] {
            let q = detour_point(Vec2::new(40.0, 0.0), &d, side, (1.0, 0.0));
            assert!((q.x - 11.025).abs() < 1e-12, "{q:?}");
            assert!((q.y - side as f64 * 21.0 * sin_a).abs() < 1e-12, "{q:?}");
        }
        // A lead of 90° from there: the rim point at 58.33° + 90° = 148.33°.
        let q = detour_point(Vec2::new(40.0, 0.0), &d, 1, (0.0, 1.0));
        let phi = 0.525f64.acos() + std::f64::consts::FRAC_PI_2;
        assert!((q.x - 21.0 * phi.cos()).abs() < 1e-12 && (q.y - 21.0 * phi.sin()).abs() < 1e-12);
    }

    #[test]
    fn heading_vector_stays_on_its_angle() {
        // 2000 noisy steps of turning and driving: the rotated unit vector and the summed
        // angle agree to rounding (the env resets the vector from the angle each
        // iteration anyway, after about 100 steps).
        let cfg = RobotConfig::default();
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        let mut pose = Pose::new(10.0, 10.0, 1.0);
        let mut fwd = pose.forward();
        for i in 0..2000 {
            let w = if i % 3 == 0 { (-3.0, 5.0) } else { (8.0, 7.5) };
            (pose, fwd) = integrate(&pose, fwd, w, 0.125, &cfg, &mut rng);
        }
        let exact = pose.forward();
        assert!((fwd.x - exact.x).abs() < 1e-12 && (fwd.y - exact.y).abs() < 1e-12);
        assert!((fwd.norm_sq() - 1.0).abs() < 1e-12);
    }
}
