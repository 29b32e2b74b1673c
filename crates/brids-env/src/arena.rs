//! The arena: platform, walls, areas with their sub-goals, restricted zones, goal and start
//! regions (docs/PAPER.md §2), read from TOML and validated into an [`Arena`] that cannot be
//! invalid.

use crate::EnvError;
use brids_geom::{Vec2, segments_intersect};
use brids_geom::{point_segment_distance, segment_segment_distance};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// An axis-aligned rectangle in a config file, cm.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RectConfig {
    /// Left edge, cm.
    pub x_min: f64,
    /// Bottom edge, cm.
    pub y_min: f64,
    /// Right edge, cm.
    pub x_max: f64,
    /// Top edge, cm.
    pub y_max: f64,
}

/// The platform: a `width_cm` × `height_cm` rectangle with its bottom-left corner at the
/// origin.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlatformConfig {
    /// Width along x, cm (arena_v1: 120).
    pub width_cm: f64,
    /// Height along y, cm (arena_v1: 90).
    pub height_cm: f64,
    /// Whether walls stand on the platform's border (default true). Without them a beetle
    /// can walk off the platform, which ends the episode (docs/PAPER.md §9).
    #[serde(default = "yes")]
    pub outer_walls: bool,
}

fn yes() -> bool {
    true
}

/// A wall: a segment beetles and robots cannot cross.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WallConfig {
    /// One end, cm.
    pub from_cm: [f64; 2],
    /// The other end, cm.
    pub to_cm: [f64; 2],
}

/// An area (a field of the learner, docs/PAPER.md §2 and Algorithm 3). Give exactly one of
/// `rect_cm` and `polygon_cm`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AreaConfig {
    /// Name, for messages and records.
    pub name: String,
    /// The area as a rectangle.
    #[serde(default)]
    pub rect_cm: Option<RectConfig>,
    /// The area as a simple polygon (vertices in order, not repeated at the end).
    #[serde(default)]
    pub polygon_cm: Option<Vec<[f64; 2]>>,
    /// The sub-goal the beetle is led to while it is in this area (Algorithm 3), cm. It
    /// usually lies in the next area of the way.
    pub subgoal_cm: [f64; 2],
}

/// A restricted zone: robots never enter it; a beetle entering it fails the episode.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ZoneConfig {
    /// Name, for messages and records.
    pub name: String,
    /// The zone as a rectangle.
    #[serde(default)]
    pub rect_cm: Option<RectConfig>,
    /// The zone as a simple polygon.
    #[serde(default)]
    pub polygon_cm: Option<Vec<[f64; 2]>>,
}

/// The final goal zone: a disc; the beetle's centre inside it is success.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GoalConfig {
    /// Centre, cm (arena_v1: sub-goal #4, (96, 22.5)).
    pub center_cm: [f64; 2],
    /// Radius, cm (arena_v1: 10).
    pub radius_cm: f64,
}

/// Where the beetle starts.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BeetleStartConfig {
    /// Centre of the start square, cm (arena_v1: (24, 20)).
    pub center_cm: [f64; 2],
    /// Half side of the start square: x and y are each drawn uniformly within ± this, cm
    /// (arena_v1: 3).
    pub jitter_cm: f64,
    /// Fixed start heading, degrees; absent: uniform in [0°, 360°) (arena_v1: absent).
    #[serde(default)]
    pub heading_deg: Option<f64>,
}

/// Where the robots start: random free points of one area.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RobotStartConfig {
    /// Name of the area the robots start in (arena_v1: the start area).
    pub area: String,
    /// Least distance from a robot's start to the beetle, cm (arena_v1: 30).
    pub min_beetle_distance_cm: f64,
    /// Least distance between two robots' starts, cm (arena_v1: 15).
    pub min_robot_distance_cm: f64,
    /// Least distance from a robot's start to any wall, cm (default 6, as for action
    /// points).
    #[serde(default = "six")]
    pub wall_clearance_cm: f64,
}

fn six() -> f64 {
    6.0
}

/// Start regions.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StartConfig {
    /// The beetle's start.
    pub beetle: BeetleStartConfig,
    /// The robots' start.
    pub robots: RobotStartConfig,
}

/// An arena as written in a TOML file (see `configs/arena_v1.toml`); validate it with
/// [`ArenaConfig::validate`] or read and validate at once with [`Arena::from_toml_file`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ArenaConfig {
    /// Name, for records.
    pub name: String,
    /// The platform.
    pub platform: PlatformConfig,
    /// Inner walls (the outer walls come from `platform.outer_walls`).
    #[serde(default)]
    pub walls: Vec<WallConfig>,
    /// The areas (fields), in field order: field l is `areas[l]` (0-based).
    pub areas: Vec<AreaConfig>,
    /// Restricted zones.
    #[serde(default)]
    pub restricted: Vec<ZoneConfig>,
    /// The final goal zone.
    pub goal: GoalConfig,
    /// Start regions.
    pub start: StartConfig,
}

/// A wall segment, cm.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Segment {
    /// One end.
    pub a: Vec2,
    /// The other end.
    pub b: Vec2,
}

impl Segment {
    /// Distance from `p` to this segment, cm.
    pub fn distance(&self, p: Vec2) -> f64 {
        point_segment_distance(p, self.a, self.b)
    }
}

/// A simple polygon (rectangles included), cm.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Polygon {
    vertices: Vec<Vec2>,
    min: Vec2,
    max: Vec2,
    is_rect: bool,
}

impl Polygon {
    fn rect(r: &RectConfig) -> Self {
        let v = vec![
            Vec2::new(r.x_min, r.y_min),
            Vec2::new(r.x_max, r.y_min),
            Vec2::new(r.x_max, r.y_max),
            Vec2::new(r.x_min, r.y_max),
        ];
        Self {
            vertices: v,
            min: Vec2::new(r.x_min, r.y_min),
            max: Vec2::new(r.x_max, r.y_max),
            is_rect: true,
        }
    }

    fn from_points(points: &[[f64; 2]]) -> Self {
        let vertices: Vec<Vec2> = points.iter().map(|p| Vec2::new(p[0], p[1])).collect();
        let mut min = Vec2::new(f64::INFINITY, f64::INFINITY);
        let mut max = Vec2::new(f64::NEG_INFINITY, f64::NEG_INFINITY);
        for v in &vertices {
            min = Vec2::new(min.x.min(v.x), min.y.min(v.y));
            max = Vec2::new(max.x.max(v.x), max.y.max(v.y));
        }
        Self {
            vertices,
            min,
            max,
            is_rect: false,
        }
    }

    /// The vertices, in order.
    pub fn vertices(&self) -> &[Vec2] {
        &self.vertices
    }

    /// The edges as (start, end) pairs.
    pub fn edges(&self) -> impl Iterator<Item = (Vec2, Vec2)> + '_ {
        let n = self.vertices.len();
        (0..n).map(move |i| (self.vertices[i], self.vertices[(i + 1) % n]))
    }

    /// True when `p` is inside or on the border.
    pub fn contains(&self, p: Vec2) -> bool {
        if p.x < self.min.x || p.x > self.max.x || p.y < self.min.y || p.y > self.max.y {
            return false;
        }
        if self.is_rect {
            return true;
        }
        if self
            .edges()
            .any(|(a, b)| point_segment_distance(p, a, b) < 1e-12)
        {
            return true;
        }
        self.strictly_contains(p)
    }

    /// Crossing-number test (points on the border may go either way).
    fn strictly_contains(&self, p: Vec2) -> bool {
        let mut inside = false;
        for (a, b) in self.edges() {
            if (a.y > p.y) != (b.y > p.y) {
                let x = a.x + (p.y - a.y) * (b.x - a.x) / (b.y - a.y);
                if x > p.x {
                    inside = !inside;
                }
            }
        }
        inside
    }

    /// True when segment `a`–`b` passes through the polygon (touching counts).
    pub fn intersects_segment(&self, a: Vec2, b: Vec2) -> bool {
        if a.x.max(b.x) < self.min.x
            || a.x.min(b.x) > self.max.x
            || a.y.max(b.y) < self.min.y
            || a.y.min(b.y) > self.max.y
        {
            return false;
        }
        self.contains(a)
            || self.contains(b)
            || self.edges().any(|(c, d)| segments_intersect(a, b, c, d))
    }

    /// Distance from `p` to the polygon (0 inside), cm.
    pub fn distance(&self, p: Vec2) -> f64 {
        if self.contains(p) {
            return 0.0;
        }
        self.edges()
            .map(|(a, b)| point_segment_distance(p, a, b))
            .fold(f64::INFINITY, f64::min)
    }

    /// True when `p` is within `margin` of the bounding box (a quick reject for
    /// distance tests).
    pub fn near_bbox(&self, p: Vec2, margin: f64) -> bool {
        p.x >= self.min.x - margin
            && p.x <= self.max.x + margin
            && p.y >= self.min.y - margin
            && p.y <= self.max.y + margin
    }

    /// Signed area (positive counter-clockwise), cm².
    fn signed_area(&self) -> f64 {
        self.edges().map(|(a, b)| a.cross(b)).sum::<f64>() / 2.0
    }

    fn centroid(&self) -> Vec2 {
        let n = self.vertices.len() as f64;
        self.vertices.iter().fold(Vec2::ZERO, |s, &v| s + v) * (1.0 / n)
    }
}

/// A validated area.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Area {
    /// Name.
    pub name: String,
    /// Its shape.
    pub shape: Polygon,
    /// The sub-goal while the beetle is in this area, cm.
    pub subgoal: Vec2,
}

/// A validated restricted zone.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Zone {
    /// Name.
    pub name: String,
    /// Its shape.
    pub shape: Polygon,
}

/// A validated arena; build it with [`Arena::from_toml_file`], [`Arena::from_toml_str`],
/// [`Arena::v1`] or [`ArenaConfig::validate`].
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Arena {
    config: ArenaConfig,
    walls: Vec<Segment>,
    areas: Vec<Area>,
    restricted: Vec<Zone>,
    goal_center: Vec2,
    robot_start_area: usize,
}

/// The beetle's body radius used for "start inside a wall" checks, cm (a stag beetle is
/// about 5 cm long).
const START_WALL_CLEARANCE_CM: f64 = 2.5;

/// The text of the default arena, compiled in so that tests and examples do not depend on
/// the working directory. The crate carries its own copy (`data/arena_v1.toml`, so that
/// it packages on its own); a test keeps it byte-equal to `configs/arena_v1.toml`, the
/// copy users read and edit.
pub const ARENA_V1_TOML: &str = include_str!("../data/arena_v1.toml");

fn v2(p: [f64; 2]) -> Vec2 {
    Vec2::new(p[0], p[1])
}

fn finite2(p: [f64; 2]) -> bool {
    p[0].is_finite() && p[1].is_finite()
}

impl ArenaConfig {
    /// Checks everything and builds the arena; `origin` names the file in messages.
    pub fn validate(self, origin: &str) -> Result<Arena, EnvError> {
        let mut problems = Vec::new();
        let p = &self.platform;
        let platform_ok = p.width_cm.is_finite()
            && p.width_cm > 0.0
            && p.height_cm.is_finite()
            && p.height_cm > 0.0;
        if !platform_ok {
            problems.push(format!(
                "platform: width_cm and height_cm must be finite and > 0 (got {} × {})",
                p.width_cm, p.height_cm
            ));
        }
        let (w, h) = (p.width_cm, p.height_cm);
        let on_platform = |q: Vec2| platform_ok && q.x >= 0.0 && q.x <= w && q.y >= 0.0 && q.y <= h;

        let walls = walls_of(
            &self.walls,
            (p.outer_walls && platform_ok).then_some((w, h)),
            &on_platform,
            &mut problems,
        );

        let mut restricted = Vec::new();
        for (i, z) in self.restricted.iter().enumerate() {
            if let Some(s) = polygon_of(
                &format!("restricted[{i}] ({})", z.name),
                &z.rect_cm,
                &z.polygon_cm,
                &on_platform,
                &mut problems,
            ) {
                restricted.push(Zone {
                    name: z.name.clone(),
                    shape: s,
                });
            }
        }
        let in_restricted = |q: Vec2| restricted.iter().any(|z| z.shape.contains(q));

        if self.areas.is_empty() {
            problems.push("areas: at least one area is needed".to_string());
        }
        let (areas, area_index) = areas_of(
            &self.areas,
            &walls,
            &on_platform,
            &in_restricted,
            &mut problems,
        );
        if platform_ok && areas.len() > 1 {
            problems.extend(area_overlaps(&areas, &area_index, w, h));
        }

        problems.extend(goal_problems(&self.goal, &on_platform, &in_restricted));

        problems.extend(beetle_start_problems(
            &self.start.beetle,
            &self.goal,
            &walls,
            &restricted,
            &areas,
            &on_platform,
        ));
        let robot_start_area = areas.iter().position(|a| a.name == self.start.robots.area);
        problems.extend(robot_start_problems(&self.start.robots, robot_start_area));

        if !problems.is_empty() {
            return Err(EnvError::Invalid {
                origin: origin.to_string(),
                what: "arena",
                problems,
            });
        }
        let goal_center = v2(self.goal.center_cm);
        Ok(Arena {
            config: self,
            walls,
            areas,
            restricted,
            goal_center,
            robot_start_area: robot_start_area.unwrap_or(0),
        })
    }
}

impl Polygon {
    fn strictly_contains_or_rect(&self, p: Vec2) -> bool {
        if self.is_rect {
            p.x > self.min.x && p.x < self.max.x && p.y > self.min.y && p.y < self.max.y
        } else {
            self.strictly_contains(p) && self.distance_to_border(p) > 1e-9
        }
    }

    fn distance_to_border(&self, p: Vec2) -> f64 {
        self.edges()
            .map(|(a, b)| point_segment_distance(p, a, b))
            .fold(f64::INFINITY, f64::min)
    }
}

impl Arena {
    /// Reads and validates an arena TOML file (or a built-in one, [`crate::shipped`]);
    /// errors name the file and the fields.
    pub fn from_toml_file(path: impl AsRef<Path>) -> Result<Arena, EnvError> {
        let path = path.as_ref();
        let text = crate::shipped::read_to_string(path).map_err(|source| EnvError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        Self::from_toml_str(&text, &path.display().to_string())
    }

    /// Parses and validates arena TOML text; `origin` names it in messages.
    pub fn from_toml_str(text: &str, origin: &str) -> Result<Arena, EnvError> {
        let cfg: ArenaConfig = toml::from_str(text).map_err(|e| EnvError::Parse {
            origin: origin.to_string(),
            message: e.to_string(),
        })?;
        cfg.validate(origin)
    }

    /// The default arena of docs/PAPER.md §2 (`configs/arena_v1.toml`, compiled in).
    pub fn v1() -> Arena {
        Self::from_toml_str(ARENA_V1_TOML, "configs/arena_v1.toml")
            .expect("the committed arena_v1.toml is valid (tested)")
    }

    /// The configuration it was built from.
    pub fn config(&self) -> &ArenaConfig {
        &self.config
    }

    /// Platform width, cm.
    pub fn width_cm(&self) -> f64 {
        self.config.platform.width_cm
    }

    /// Platform height, cm.
    pub fn height_cm(&self) -> f64 {
        self.config.platform.height_cm
    }

    /// Every wall, inner walls first, then the outer walls (if any).
    pub fn walls(&self) -> &[Segment] {
        &self.walls
    }

    /// The areas, in field order.
    pub fn areas(&self) -> &[Area] {
        &self.areas
    }

    /// The restricted zones.
    pub fn restricted(&self) -> &[Zone] {
        &self.restricted
    }

    /// Centre of the final goal zone, cm.
    pub fn goal_center(&self) -> Vec2 {
        self.goal_center
    }

    /// Radius of the final goal zone, cm.
    pub fn goal_radius_cm(&self) -> f64 {
        self.config.goal.radius_cm
    }

    /// Index of the area robots start in.
    pub fn robot_start_area(&self) -> usize {
        self.robot_start_area
    }

    /// The first area (in field order) holding `p`, if any.
    pub fn area_of(&self, p: Vec2) -> Option<usize> {
        self.areas.iter().position(|a| a.shape.contains(p))
    }

    /// The sub-goal for field `field` (Algorithm 3). Panics when `field` is out of range.
    pub fn subgoal(&self, field: usize) -> Vec2 {
        self.areas[field].subgoal
    }

    /// True when `p` is on the platform (border included).
    pub fn on_platform(&self, p: Vec2) -> bool {
        p.x >= 0.0 && p.x <= self.width_cm() && p.y >= 0.0 && p.y <= self.height_cm()
    }

    /// True when `p` lies in a restricted zone.
    pub fn in_restricted(&self, p: Vec2) -> bool {
        self.restricted.iter().any(|z| z.shape.contains(p))
    }

    /// True when `p` lies in the final goal zone.
    pub fn in_goal(&self, p: Vec2) -> bool {
        p.dist_plain(self.goal_center) <= self.config.goal.radius_cm
    }

    /// Distance from `p` to the nearest wall, cm (infinite without walls).
    pub fn wall_distance(&self, p: Vec2) -> f64 {
        self.walls
            .iter()
            .map(|w| w.distance(p))
            .fold(f64::INFINITY, f64::min)
    }

    /// The static feasibility of an action point (docs/PAPER.md §4): on the platform, at
    /// least `wall_clearance_cm` from every wall and outside every restricted zone.
    pub fn point_feasible(&self, p: Vec2, wall_clearance_cm: f64) -> bool {
        // A point outside a wall's bounding box grown by the clearance (and a slack far
        // above the exact test's rounding) is certainly clear of it: the same answer.
        let grow = wall_clearance_cm + 1e-6;
        self.on_platform(p)
            && !self.in_restricted(p)
            && self.walls.iter().all(|w| {
                p.x < w.a.x.min(w.b.x) - grow
                    || p.x > w.a.x.max(w.b.x) + grow
                    || p.y < w.a.y.min(w.b.y) - grow
                    || p.y > w.a.y.max(w.b.y) + grow
                    || w.distance(p) >= wall_clearance_cm
            })
    }

    /// True when segment `a`–`b` crosses a wall.
    pub fn crosses_wall(&self, a: Vec2, b: Vec2) -> Option<usize> {
        self.walls.iter().position(|w| {
            // Bounding-box reject first: most segments are nowhere near most walls.
            a.x.max(b.x) >= w.a.x.min(w.b.x)
                && a.x.min(b.x) <= w.a.x.max(w.b.x)
                && a.y.max(b.y) >= w.a.y.min(w.b.y)
                && a.y.min(b.y) <= w.a.y.max(w.b.y)
                && segments_intersect(a, b, w.a, w.b)
        })
    }
}

/// The goal's problems: its numbers, and its centre on the platform and outside every
/// restricted zone.
fn goal_problems(
    g: &GoalConfig,
    on_platform: &dyn Fn(Vec2) -> bool,
    in_restricted: &dyn Fn(Vec2) -> bool,
) -> Vec<String> {
    let mut problems = Vec::new();
    if !(finite2(g.center_cm) && g.radius_cm.is_finite() && g.radius_cm > 0.0) {
        problems.push("goal: center_cm must be finite and radius_cm finite and > 0".into());
    } else {
        let c = v2(g.center_cm);
        if !on_platform(c) {
            problems.push("goal.center_cm: lies off the platform".into());
        }
        if in_restricted(c) {
            problems.push("goal.center_cm: lies in a restricted zone".into());
        }
    }
    problems
}

/// The robots' start's problems: its area (`area`: the index of the area it names,
/// if one does) and its distances.
fn robot_start_problems(r: &RobotStartConfig, area: Option<usize>) -> Vec<String> {
    let mut problems = Vec::new();
    if area.is_none() {
        problems.push(format!("start.robots.area: no area is named {:?}", r.area));
    }
    for (name, v) in [
        ("min_beetle_distance_cm", r.min_beetle_distance_cm),
        ("min_robot_distance_cm", r.min_robot_distance_cm),
        ("wall_clearance_cm", r.wall_clearance_cm),
    ] {
        if !(v.is_finite() && v >= 0.0) {
            problems.push(format!(
                "start.robots.{name}: must be finite and ≥ 0 (got {v})"
            ));
        }
    }
    problems
}

/// The walls of `config` (each problem into `problems`) and, with `outer` (the
/// platform's width and height, cm), the platform's four edges.
fn walls_of(
    config: &[WallConfig],
    outer: Option<(f64, f64)>,
    on_platform: &dyn Fn(Vec2) -> bool,
    problems: &mut Vec<String>,
) -> Vec<Segment> {
    let mut walls = Vec::new();
    for (i, wall) in config.iter().enumerate() {
        if !finite2(wall.from_cm) || !finite2(wall.to_cm) {
            problems.push(format!("walls[{i}]: ends must be finite"));
            continue;
        }
        let (a, b) = (v2(wall.from_cm), v2(wall.to_cm));
        if a.dist_plain(b) < 1e-9 {
            problems.push(format!("walls[{i}]: from_cm and to_cm are the same point"));
        }
        if !on_platform(a) || !on_platform(b) {
            problems.push(format!("walls[{i}]: an end lies off the platform"));
        }
        walls.push(Segment { a, b });
    }
    if let Some((w, h)) = outer {
        let c = [
            Vec2::new(0.0, 0.0),
            Vec2::new(w, 0.0),
            Vec2::new(w, h),
            Vec2::new(0.0, h),
        ];
        for i in 0..4 {
            walls.push(Segment {
                a: c[i],
                b: c[(i + 1) % 4],
            });
        }
    }
    walls
}

/// The areas of `config` that are whole, with the config index of each (for
/// messages); each problem into `problems`, a sub-goal outside every area among them.
fn areas_of(
    config: &[AreaConfig],
    walls: &[Segment],
    on_platform: &dyn Fn(Vec2) -> bool,
    in_restricted: &dyn Fn(Vec2) -> bool,
    problems: &mut Vec<String>,
) -> (Vec<Area>, Vec<usize>) {
    let mut areas = Vec::new();
    // The config index of each validated area, for messages.
    let mut area_index = Vec::new();
    for (i, a) in config.iter().enumerate() {
        let field = format!("areas[{i}] ({})", a.name);
        if config[..i].iter().any(|b| b.name == a.name) {
            problems.push(format!("{field}: name used twice"));
        }
        let s = polygon_of(&field, &a.rect_cm, &a.polygon_cm, on_platform, problems);
        if !finite2(a.subgoal_cm) {
            problems.push(format!("{field}.subgoal_cm: must be finite"));
            continue;
        }
        let sg = v2(a.subgoal_cm);
        if !on_platform(sg) {
            problems.push(format!("{field}.subgoal_cm: {sg:?} lies off the platform"));
        }
        if in_restricted(sg) {
            problems.push(format!("{field}.subgoal_cm: lies in a restricted zone"));
        }
        if walls
            .iter()
            .any(|wall| wall.distance(sg) < START_WALL_CLEARANCE_CM)
        {
            problems.push(format!(
                "{field}.subgoal_cm: lies within {START_WALL_CLEARANCE_CM} cm of a wall"
            ));
        }
        if let Some(s) = s {
            area_index.push(i);
            areas.push(Area {
                name: a.name.clone(),
                shape: s,
                subgoal: sg,
            });
        }
    }
    // Every sub-goal must lie in some area, or the beetle could never be recognised there.
    for (i, a) in areas.iter().enumerate() {
        if !areas.iter().any(|b| b.shape.contains(a.subgoal)) {
            problems.push(format!(
                "areas[{}] ({}).subgoal_cm: lies outside every area",
                area_index[i], a.name
            ));
        }
    }
    (areas, area_index)
}

/// The polygon of an area or zone given as exactly one of `rect` and `poly` (`field`
/// names it in messages): a rectangle with finite, ordered sides, or a simple polygon of
/// at least 3 finite vertices with non-zero area, on the platform. `None` (with the
/// problem pushed) when it cannot be built.
fn polygon_of(
    field: &str,
    rect: &Option<RectConfig>,
    poly: &Option<Vec<[f64; 2]>>,
    on_platform: &dyn Fn(Vec2) -> bool,
    problems: &mut Vec<String>,
) -> Option<Polygon> {
    match (rect, poly) {
        (Some(_), Some(_)) | (None, None) => {
            problems.push(format!(
                "{field}: give exactly one of rect_cm and polygon_cm"
            ));
            None
        }
        (Some(r), None) => {
            let ok = [r.x_min, r.x_max, r.y_min, r.y_max]
                .iter()
                .all(|v| v.is_finite())
                && r.x_min < r.x_max
                && r.y_min < r.y_max;
            if !ok {
                problems.push(format!(
                    "{field}.rect_cm: needs finite x_min < x_max and y_min < y_max"
                ));
                return None;
            }
            let poly = Polygon::rect(r);
            if !poly.vertices.iter().all(|&v| on_platform(v)) {
                problems.push(format!("{field}.rect_cm: reaches off the platform"));
            }
            Some(poly)
        }
        (None, Some(pts)) => {
            if pts.len() < 3 || !pts.iter().all(|q| finite2(*q)) {
                problems.push(format!(
                    "{field}.polygon_cm: needs at least 3 finite vertices"
                ));
                return None;
            }
            let poly = Polygon::from_points(pts);
            if poly.signed_area().abs() < 1e-9 {
                problems.push(format!("{field}.polygon_cm: has zero area"));
                return None;
            }
            let n = poly.vertices.len();
            let edges: Vec<_> = poly.edges().collect();
            let mut simple = true;
            for i in 0..n {
                for j in i + 1..n {
                    let adjacent = j == i + 1 || (i == 0 && j == n - 1);
                    if !adjacent
                        && segments_intersect(edges[i].0, edges[i].1, edges[j].0, edges[j].1)
                    {
                        simple = false;
                    }
                }
            }
            if !simple {
                problems.push(format!("{field}.polygon_cm: edges cross (not simple)"));
            }
            if !poly.vertices.iter().all(|&v| on_platform(v)) {
                problems.push(format!("{field}.polygon_cm: reaches off the platform"));
            }
            Some(poly)
        }
    }
}

/// Pairs of areas that overlap, sampled on a 0.5 cm grid of cell centres over the
/// `w` × `h` cm platform, plus each area's vertex centroid (catches identical areas);
/// `area_index` is each area's index in the config, for the messages.
fn area_overlaps(areas: &[Area], area_index: &[usize], w: f64, h: f64) -> Vec<String> {
    let mut problems = Vec::new();
    let step = 0.5;
    let nx = (w / step).ceil() as usize;
    let ny = (h / step).ceil() as usize;
    let mut overlap = vec![false; areas.len() * areas.len()];
    for ix in 0..nx {
        for iy in 0..ny {
            let q = Vec2::new((ix as f64 + 0.5) * step, (iy as f64 + 0.5) * step);
            let mut first = None;
            for (k, a) in areas.iter().enumerate() {
                if a.shape.strictly_contains_or_rect(q) {
                    if let Some(f) = first {
                        overlap[f * areas.len() + k] = true;
                    } else {
                        first = Some(k);
                    }
                }
            }
        }
    }
    for i in 0..areas.len() {
        for j in i + 1..areas.len() {
            let c = areas[i].shape.centroid();
            let centroid_shared = areas[j].shape.strictly_contains_or_rect(c)
                && areas[i].shape.strictly_contains_or_rect(c);
            if overlap[i * areas.len() + j] || centroid_shared {
                problems.push(format!(
                    "areas[{}] ({}) and areas[{}] ({}) overlap",
                    area_index[i], areas[i].name, area_index[j], areas[j].name
                ));
            }
        }
    }
    problems
}

/// What is wrong with the beetle's start square (`center_cm` ± `jitter_cm`): off the
/// platform, within START_WALL_CLEARANCE_CM of a wall, touching a restricted zone or the
/// goal, not covered by the areas, a non-finite heading.
fn beetle_start_problems(
    b: &BeetleStartConfig,
    g: &GoalConfig,
    walls: &[Segment],
    restricted: &[Zone],
    areas: &[Area],
    on_platform: &dyn Fn(Vec2) -> bool,
) -> Vec<String> {
    let mut problems = Vec::new();
    if !(finite2(b.center_cm) && b.jitter_cm.is_finite() && b.jitter_cm >= 0.0) {
        problems.push("start.beetle: center_cm must be finite and jitter_cm ≥ 0".into());
        return problems;
    }
    let c = v2(b.center_cm);
    let j = b.jitter_cm;
    let corners = [
        c + Vec2::new(-j, -j),
        c + Vec2::new(j, -j),
        c + Vec2::new(j, j),
        c + Vec2::new(-j, j),
    ];
    if !corners.iter().all(|&q| on_platform(q)) {
        problems.push("start.beetle: the start square reaches off the platform".into());
    }
    let square_wall_dist = walls
        .iter()
        .map(|wall| {
            let mut d = f64::INFINITY;
            for i in 0..4 {
                d = d.min(segment_segment_distance(
                    wall.a,
                    wall.b,
                    corners[i],
                    corners[(i + 1) % 4],
                ));
            }
            if (wall.a.x - c.x).abs() <= j && (wall.a.y - c.y).abs() <= j {
                d = 0.0;
            }
            d
        })
        .fold(f64::INFINITY, f64::min);
    if square_wall_dist < START_WALL_CLEARANCE_CM {
        problems.push(format!(
            "start.beetle: the start square comes within {START_WALL_CLEARANCE_CM} cm of a wall (start inside a wall)"
        ));
    }
    if restricted.iter().any(|z| {
        corners.iter().any(|&q| z.shape.contains(q))
            || (0..4).any(|i| z.shape.intersects_segment(corners[i], corners[(i + 1) % 4]))
    }) {
        problems.push("start.beetle: the start square touches a restricted zone".into());
    }
    if finite2(g.center_cm)
        && corners
            .iter()
            .any(|&q| q.dist_plain(v2(g.center_cm)) <= g.radius_cm)
    {
        problems.push("start.beetle: the start square touches the goal zone".into());
    }
    if !corners
        .iter()
        .all(|&q| areas.iter().any(|a| a.shape.contains(q)))
    {
        problems.push("start.beetle: the start square is not covered by the areas".into());
    }
    if let Some(hd) = b.heading_deg {
        if !hd.is_finite() {
            problems.push("start.beetle.heading_deg: must be finite".into());
        }
    }
    problems
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn v1_matches_spec_section_2() {
        let a = Arena::v1();
        assert_eq!((a.width_cm(), a.height_cm()), (120.0, 90.0));
        // One inner wall plus four outer walls.
        assert_eq!(a.walls().len(), 5);
        assert_eq!(a.areas().len(), 4);
        // Algorithm 3: area 1 → #2, 2 → #3, 3 → #4, 4 → #4.
        assert_eq!(a.area_of(Vec2::new(10.0, 10.0)), Some(0));
        assert_eq!(a.subgoal(0), Vec2::new(30.0, 67.5));
        assert_eq!(a.area_of(Vec2::new(10.0, 80.0)), Some(1));
        assert_eq!(a.subgoal(1), Vec2::new(90.0, 72.0));
        assert_eq!(a.area_of(Vec2::new(100.0, 80.0)), Some(2));
        assert_eq!(a.subgoal(2), Vec2::new(96.0, 22.5));
        assert_eq!(a.area_of(Vec2::new(100.0, 10.0)), Some(3));
        assert_eq!(a.subgoal(3), Vec2::new(96.0, 22.5));
        assert!(a.in_restricted(Vec2::new(57.0, 39.0)));
        assert!(!a.in_restricted(Vec2::new(57.0, 41.0)));
        // Goal: disc of 10 cm around (96, 22.5); (104, 28.5) is at √(64 + 36) = 10 cm.
        assert!(a.in_goal(Vec2::new(104.0, 28.5)));
        assert!(!a.in_goal(Vec2::new(104.1, 28.5)));
        // A point 5 cm from the left wall is not feasible at 6 cm clearance, 7 cm is.
        assert!(!a.point_feasible(Vec2::new(5.0, 30.0), 6.0));
        assert!(a.point_feasible(Vec2::new(7.0, 30.0), 6.0));
        // The inner wall at x = 60 above the restricted zone (y 40..45): 53.5 is 6.5 cm off.
        assert!(a.point_feasible(Vec2::new(53.5, 44.0), 6.0));
        assert!(!a.point_feasible(Vec2::new(55.0, 44.0), 6.0));
    }

    #[test]
    fn the_compiled_in_arena_is_the_shipped_config_file() {
        let shipped =
            std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../configs/arena_v1.toml");
        // Outside the repository (a packaged crate) there is no configs/ to compare with.
        if let Ok(text) = std::fs::read_to_string(&shipped) {
            assert_eq!(
                text, ARENA_V1_TOML,
                "configs/arena_v1.toml and crates/brids-env/data/arena_v1.toml differ: copy one over the other"
            );
        }
    }

    fn v1_config() -> ArenaConfig {
        toml::from_str(ARENA_V1_TOML).unwrap()
    }

    #[test]
    fn validation_reports_every_problem_at_once() {
        let mut c = v1_config();
        // Area 2 grows into area 3: overlap.
        c.areas[1].rect_cm.as_mut().unwrap().x_max = 70.0;
        // Sub-goal of area 4 off the platform.
        c.areas[3].subgoal_cm = [130.0, 10.0];
        // Beetle start inside the divider wall.
        c.start.beetle.center_cm = [60.0, 20.0];
        // A wall with both ends equal.
        c.walls.push(WallConfig {
            from_cm: [10.0, 10.0],
            to_cm: [10.0, 10.0],
        });
        c.start.robots.area = "nowhere".into();
        let err = c.validate("test.toml").unwrap_err();
        let EnvError::Invalid {
            problems, origin, ..
        } = &err
        else {
            panic!("{err}")
        };
        assert_eq!(origin, "test.toml");
        let all = problems.join("\n");
        for needle in [
            "areas[1] (area2) and areas[2] (area3) overlap",
            "areas[3] (area4).subgoal_cm",
            "start inside a wall",
            "walls[1]: from_cm and to_cm are the same point",
            "start.robots.area",
            "restricted zone",
        ] {
            assert!(all.contains(needle), "missing {needle:?} in:\n{all}");
        }
    }

    #[test]
    fn subgoal_outside_every_area_and_bad_shapes_are_named() {
        let mut c = v1_config();
        c.areas.truncate(2); // only the left half remains
        c.areas[0].polygon_cm = Some(vec![[0.0, 0.0], [10.0, 0.0]]);
        let err = c.validate("x").unwrap_err().to_string();
        assert!(
            err.contains("areas[1] (area2).subgoal_cm: lies outside every area"),
            "{err}"
        );
        assert!(
            err.contains("give exactly one of rect_cm and polygon_cm"),
            "{err}"
        );
    }

    #[test]
    fn polygon_areas_work_and_unknown_fields_are_rejected() {
        let text = ARENA_V1_TOML.replace(
            "rect_cm = { x_min = 0.0, y_min = 0.0, x_max = 60.0, y_max = 45.0 }",
            "polygon_cm = [[0.0, 0.0], [60.0, 0.0], [60.0, 45.0], [0.0, 45.0]]",
        );
        assert_ne!(text, ARENA_V1_TOML, "the replacement must hit");
        let a = Arena::from_toml_str(&text, "poly").unwrap();
        assert_eq!(a.area_of(Vec2::new(30.0, 20.0)), Some(0));
        let bad = format!("{ARENA_V1_TOML}\ncolour = \"red\"\n");
        let err = Arena::from_toml_str(&bad, "bad.toml")
            .unwrap_err()
            .to_string();
        assert!(
            err.starts_with("bad.toml:") && err.contains("colour"),
            "{err}"
        );
    }

    #[test]
    fn polygon_contains_and_segment_tests() {
        // A triangle (0,0), (10,0), (0,10).
        let t = Polygon::from_points(&[[0.0, 0.0], [10.0, 0.0], [0.0, 10.0]]);
        assert!(t.contains(Vec2::new(2.0, 2.0)));
        assert!(t.contains(Vec2::new(5.0, 5.0))); // on the hypotenuse
        assert!(!t.contains(Vec2::new(6.0, 6.0)));
        assert!(t.intersects_segment(Vec2::new(-5.0, 2.0), Vec2::new(20.0, 2.0)));
        assert!(!t.intersects_segment(Vec2::new(-5.0, 20.0), Vec2::new(20.0, 20.0)));
        // Distance from (10, 10) to the hypotenuse x + y = 10: |20 − 10| / √2 = 7.0710…
        assert!((t.distance(Vec2::new(10.0, 10.0)) - 10.0 / 2f64.sqrt()).abs() < 1e-9);
    }
}
