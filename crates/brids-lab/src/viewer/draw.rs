//! Drawing the arena and its inhabitants with [`Svg`]: a map from cm to pixels (y up in
//! the arena, down on screen), the arena's parts, and glyphs for beetles, robots, odor
//! plumes and arrows. Shared by the episode picture, the replay and the policy view.

use crate::plot::{Element, Fixed, Svg, fixed};
use brids_env::Arena;
use brids_geom::{Pose, Vec2};
use std::fmt::Display;
use std::fmt::Write as _;

/// Robot colours (Okabe–Ito: blue, orange, reddish purple, sky blue), distinct from the
/// beetle's time ramp and the zones' colours.
pub const ROBOT_COLOURS: [&str; 4] = ["#0072B2", "#E69F00", "#CC79A7", "#56B4E9"];

/// The colour of robot `k`.
pub fn robot_colour(k: usize) -> &'static str {
    ROBOT_COLOURS[k % ROBOT_COLOURS.len()]
}

/// Restricted zones.
pub const ZONE_COLOUR: &str = "#D55E00";
/// The goal disc.
pub const GOAL_COLOUR: &str = "#009E73";

/// A perceptually ordered ramp for time (dark purple → blue → green, after viridis), so
/// early and late parts of a path can be told apart without colour names.
const RAMP: [(u8, u8, u8); 5] = [
    (68, 1, 84),
    (59, 82, 139),
    (33, 145, 140),
    (94, 201, 98),
    (173, 220, 48),
];

/// The ramp's colour at `f` in [0, 1] (clamped), as `#rrggbb`.
pub fn time_colour(f: f64) -> String {
    let f = if f.is_finite() {
        f.clamp(0.0, 1.0)
    } else {
        0.0
    };
    let x = f * (RAMP.len() - 1) as f64;
    let i = (x.floor() as usize).min(RAMP.len() - 2);
    let t = x - i as f64;
    let mix = |a: u8, b: u8| (a as f64 + (b as f64 - a as f64) * t).round() as u8;
    let (a, b) = (RAMP[i], RAMP[i + 1]);
    format!(
        "#{:02x}{:02x}{:02x}",
        mix(a.0, b.0),
        mix(a.1, b.1),
        mix(a.2, b.2)
    )
}

/// From arena cm to SVG pixels: `scale` px per cm, the platform's top-left corner at
/// (`x0`, `y0`), y flipped.
#[derive(Debug, Clone, Copy)]
pub struct Map {
    /// Left edge of the platform, px.
    pub x0: f64,
    /// Top edge of the platform, px.
    pub y0: f64,
    /// Pixels per cm.
    pub scale: f64,
    /// The platform's height, cm.
    pub height_cm: f64,
}

impl Map {
    /// A map of `arena` fitting `w` × `h` pixels with its top-left corner at (x0, y0).
    pub fn fit(arena: &Arena, x0: f64, y0: f64, w: f64, h: f64) -> Map {
        let scale = (w / arena.width_cm()).min(h / arena.height_cm());
        Map {
            x0,
            y0,
            scale,
            height_cm: arena.height_cm(),
        }
    }

    /// Screen x of arena x (cm).
    pub fn x(&self, x_cm: f64) -> Fixed {
        fixed(self.x0 + x_cm * self.scale, 1)
    }

    /// Screen y of arena y (cm).
    pub fn y(&self, y_cm: f64) -> Fixed {
        fixed(self.y0 + (self.height_cm - y_cm) * self.scale, 1)
    }

    /// A length in pixels.
    pub fn len(&self, cm: f64) -> Fixed {
        fixed(cm * self.scale, 1)
    }

    /// `x,y ` of a point, appended to a `points` attribute.
    pub fn push_point(&self, out: &mut String, p: Vec2) {
        let _ = write!(out, "{},{} ", self.x(p.x), self.y(p.y));
    }

    /// The SVG `transform` that puts a glyph drawn along +x at `pose`.
    pub fn place(&self, pose: &Pose) -> String {
        format!(
            "translate({} {}) rotate({})",
            self.x(pose.pos.x),
            self.y(pose.pos.y),
            fixed(-pose.heading_rad.to_degrees(), 1)
        )
    }
}

/// How much of the arena to draw.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Detail {
    /// Everything, with labels.
    Full,
    /// Shapes only (small frames).
    Plain,
}

/// `<polygon points=…` through `map`; add attributes and end it.
pub fn polygon<'a>(svg: &'a mut Svg, map: &Map, vertices: &[Vec2]) -> Element<'a> {
    let mut pts = String::new();
    for &v in vertices {
        map.push_point(&mut pts, v);
    }
    svg.el("polygon").attr("points", pts.trim_end())
}

/// `<polyline points=…` through `map`, unfilled; add the stroke and end it.
pub fn polyline<'a>(svg: &'a mut Svg, map: &Map, points: &[Vec2]) -> Element<'a> {
    let mut pts = String::new();
    for &v in points {
        map.push_point(&mut pts, v);
    }
    svg.el("polyline")
        .attr("points", pts.trim_end())
        .attr("fill", "none")
}

/// Text with a white halo, readable over paths.
pub fn label<'a>(svg: &'a mut Svg, x: impl Display, y: impl Display) -> Element<'a> {
    svg.text(x, y)
        .attr("stroke", "white")
        .attr("stroke-width", 3)
        .attr("paint-order", "stroke")
}

/// The arena: platform, areas (named with `Detail::Full`), restricted zones, the goal
/// disc with its radius, sub-goals, the beetle's start square and the walls.
pub fn arena(svg: &mut Svg, map: &Map, arena: &Arena, detail: Detail) {
    let full = detail == Detail::Full;
    svg.el("g").attr("class", "arena").open();
    svg.rect(
        map.x(0.0),
        map.y(arena.height_cm()),
        map.len(arena.width_cm()),
        map.len(arena.height_cm()),
    )
    .attr("fill", "#ffffff")
    .end();
    for (i, a) in arena.areas().iter().enumerate() {
        let fill = if i % 2 == 0 { "#f2f2f2" } else { "#fafafa" };
        polygon(svg, map, a.shape.vertices())
            .attr("fill", fill)
            .attr("stroke", "#d0d0d0")
            .end();
    }
    if full {
        for a in arena.areas() {
            let (lo, hi) = bounds(a.shape.vertices());
            svg.text(map.x(lo.x + 1.5), fixed(map.y(hi.y).0 + 13.0, 1))
                .attr("fill", "#777")
                .attr("font-size", 11)
                .content(&a.name);
        }
    }
    for z in arena.restricted() {
        polygon(svg, map, z.shape.vertices())
            .attr("fill", ZONE_COLOUR)
            .attr("fill-opacity", 0.22)
            .attr("stroke", ZONE_COLOUR)
            .attr("stroke-dasharray", "4 3")
            .end();
    }
    let g = arena.goal_center();
    svg.el("circle")
        .attr("cx", map.x(g.x))
        .attr("cy", map.y(g.y))
        .attr("r", map.len(arena.goal_radius_cm()))
        .attr("fill", GOAL_COLOUR)
        .attr("fill-opacity", 0.15)
        .attr("stroke", GOAL_COLOUR)
        .end();
    subgoals(svg, map, arena, full);
    let st = &arena.config().start.beetle;
    let j = st.jitter_cm;
    svg.rect(
        map.x(st.center_cm[0] - j),
        map.y(st.center_cm[1] + j),
        map.len(2.0 * j),
        map.len(2.0 * j),
    )
    .attr("fill", "none")
    .attr("stroke", "#999")
    .attr("stroke-dasharray", "2 2")
    .end();
    let wall_px = (0.8 * map.scale).max(1.5);
    for w in arena.walls() {
        svg.line(map.x(w.a.x), map.y(w.a.y), map.x(w.b.x), map.y(w.b.y))
            .attr("stroke", "#333")
            .attr("stroke-width", fixed(wall_px, 1))
            .attr("stroke-linecap", "round")
            .end();
    }
    svg.close("g");
}

/// The distinct sub-goals in area order, numbered from 2 as in the paper (#1 is the
/// start), as crosshairs; with labels the goal's radius is named too.
fn subgoals(svg: &mut Svg, map: &Map, arena: &Arena, labels: bool) {
    let mut seen: Vec<Vec2> = Vec::new();
    for a in arena.areas() {
        if !seen.contains(&a.subgoal) {
            seen.push(a.subgoal);
        }
    }
    let r = (1.5 * map.scale).max(3.0);
    for (i, p) in seen.iter().enumerate() {
        let (x, y) = (map.x(p.x).0, map.y(p.y).0);
        svg.el("path")
            .attr(
                "d",
                format_args!(
                    "M{} {}H{}M{} {}V{}",
                    fixed(x - r, 1),
                    fixed(y, 1),
                    fixed(x + r, 1),
                    fixed(x, 1),
                    fixed(y - r, 1),
                    fixed(y + r, 1)
                ),
            )
            .attr("stroke", GOAL_COLOUR)
            .attr("stroke-width", 1.5)
            .end();
        if labels && arena.in_goal(*p) {
            // Below the goal disc, clear of paths that end inside it.
            let below = y + arena.goal_radius_cm() * map.scale + 14.0;
            label(svg, fixed(x, 1), fixed(below, 1))
                .attr("fill", GOAL_COLOUR)
                .attr("font-size", 11)
                .attr("text-anchor", "middle")
                .content(format_args!(
                    "#{} goal (r = {} cm)",
                    i + 2,
                    arena.goal_radius_cm()
                ));
        } else if labels {
            label(svg, fixed(x + r + 2.0, 1), fixed(y - r, 1))
                .attr("fill", GOAL_COLOUR)
                .attr("font-size", 11)
                .content(format_args!("#{}", i + 2));
        }
    }
}

fn bounds(v: &[Vec2]) -> (Vec2, Vec2) {
    v.iter().fold(
        (
            Vec2::new(f64::INFINITY, f64::INFINITY),
            Vec2::new(f64::NEG_INFINITY, f64::NEG_INFINITY),
        ),
        |(lo, hi), p| {
            (
                Vec2::new(lo.x.min(p.x), lo.y.min(p.y)),
                Vec2::new(hi.x.max(p.x), hi.y.max(p.y)),
            )
        },
    )
}

/// A stag beetle seen from above, `length_cm` long, heading along +x before `transform`.
pub fn beetle_shape(svg: &mut Svg, length_cm: f64, scale: f64, fill: &str, transform: &str) {
    let l = length_cm * scale;
    let (rx, ry) = (0.36 * l, 0.22 * l);
    svg.el("g")
        .attr("class", "beetle")
        .attr("transform", transform)
        .open();
    svg.el("ellipse")
        .attr("cx", fixed(-0.08 * l, 1))
        .attr("cy", 0)
        .attr("rx", fixed(rx, 1))
        .attr("ry", fixed(ry, 1))
        .attr("fill", fill)
        .end();
    // Head and mandibles, so the heading reads at a glance.
    svg.el("path")
        .attr(
            "d",
            format_args!(
                "M{a} {b}L{c} {d}M{a} {e}L{c} {f}",
                a = fixed(0.26 * l, 1),
                b = fixed(-0.08 * l, 1),
                c = fixed(0.5 * l, 1),
                d = fixed(-0.14 * l, 1),
                e = fixed(0.08 * l, 1),
                f = fixed(0.14 * l, 1)
            ),
        )
        .attr("stroke", fill)
        .attr("stroke-width", fixed((0.05 * l).max(1.0), 1))
        .attr("stroke-linecap", "round")
        .end();
    svg.el("circle")
        .attr("cx", fixed(0.27 * l, 1))
        .attr("cy", 0)
        .attr("r", fixed(0.12 * l, 1))
        .attr("fill", fill)
        .end();
    svg.close("g");
}

/// A beetle glyph at `pose` (5 cm long, as a stag beetle).
pub fn beetle(svg: &mut Svg, map: &Map, pose: &Pose, fill: &str) {
    beetle_shape(svg, 5.0, map.scale, fill, &map.place(pose));
}

/// An e-puck body of radius `r` px (a disc with a heading tick along +x) under
/// `transform`.
pub fn robot_shape(svg: &mut Svg, r: f64, colour: &str, transform: &str) {
    svg.el("g")
        .attr("class", "robot")
        .attr("transform", transform)
        .open();
    svg.el("circle")
        .attr("r", fixed(r, 1))
        .attr("fill", colour)
        .attr("fill-opacity", 0.85)
        .attr("stroke", "#222")
        .attr("stroke-width", 0.8)
        .end();
    svg.line(0, 0, fixed(r, 1), 0)
        .attr("stroke", "white")
        .attr("stroke-width", fixed((0.25 * r).max(1.0), 1))
        .end();
    svg.close("g");
}

/// An e-puck (3.7 cm body radius) at `pose`, numbered `index` when large enough.
pub fn robot(svg: &mut Svg, map: &Map, pose: &Pose, colour: &str, index: Option<usize>) {
    let r = 3.7 * map.scale;
    robot_shape(svg, r, colour, &map.place(pose));
    if let (Some(k), true) = (index, map.scale >= 3.0) {
        svg.text(map.x(pose.pos.x), fixed(map.y(pose.pos.y).0 - r - 3.0, 1))
            .attr("text-anchor", "middle")
            .attr("font-size", 10)
            .attr("fill", colour)
            .content(format_args!("robot {k}"));
    }
}

/// An odor plume along +x under `transform`: a 25 cm cone of ±20° at `scale` px/cm.
pub fn plume_shape<'a>(svg: &'a mut Svg, scale: f64, colour: &str, transform: &str) -> Element<'a> {
    let l = 25.0 * scale;
    let w = l * 20f64.to_radians().tan();
    svg.el("path")
        .attr("class", "plume")
        .attr("transform", transform)
        .attr(
            "d",
            format_args!(
                "M0 0L{} {}L{} {}Z",
                fixed(l, 1),
                fixed(-w, 1),
                fixed(l, 1),
                fixed(w, 1)
            ),
        )
        .attr("fill", colour)
        .attr("fill-opacity", 0.16)
}

/// An odor plume blown along a robot's heading at `pose`.
pub fn plume(svg: &mut Svg, map: &Map, pose: &Pose, colour: &str) {
    plume_shape(svg, map.scale, colour, &map.place(pose)).end();
}

/// An arrow from `a` to `b` (screen px) with a head `head` px long.
pub fn arrow(svg: &mut Svg, a: (f64, f64), b: (f64, f64), head: f64) -> Element<'_> {
    let (dx, dy) = (b.0 - a.0, b.1 - a.1);
    let n = (dx * dx + dy * dy).sqrt().max(1e-9);
    let (ux, uy) = (dx / n, dy / n);
    let (hx, hy) = (b.0 - ux * head, b.1 - uy * head);
    let (px, py) = (-uy * head * 0.5, ux * head * 0.5);
    svg.el("path").attr(
        "d",
        format_args!(
            "M{} {}L{} {}M{} {}L{} {}L{} {}",
            fixed(a.0, 1),
            fixed(a.1, 1),
            fixed(b.0, 1),
            fixed(b.1, 1),
            fixed(hx + px, 1),
            fixed(hy + py, 1),
            fixed(b.0, 1),
            fixed(b.1, 1),
            fixed(hx - px, 1),
            fixed(hy - py, 1)
        ),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn time_ramp_ends_and_middle() {
        assert_eq!(time_colour(0.0), "#440154");
        assert_eq!(time_colour(1.0), "#addc30");
        // f = 0.5 is anchor 2 exactly: (33, 145, 140).
        assert_eq!(time_colour(0.5), "#21918c");
        // f = 0.125: halfway between anchors 0 and 1: ((68+59)/2, (1+82)/2, (84+139)/2)
        // = (63.5, 41.5, 111.5), rounded half away from zero: (64, 42, 112).
        assert_eq!(time_colour(0.125), "#402a70");
        assert_eq!(time_colour(-3.0), "#440154");
        assert_eq!(time_colour(f64::NAN), "#440154");
    }

    #[test]
    fn map_flips_y_and_scales() {
        let a = Arena::v1();
        // 120 × 90 cm into 600 × 600 px: scale min(5, 6.67) = 5.
        let m = Map::fit(&a, 10.0, 20.0, 600.0, 600.0);
        assert_eq!(m.scale, 5.0);
        // (0, 0) is the bottom-left corner: y = 20 + 90·5 = 470.
        assert_eq!((m.x(0.0).0, m.y(0.0).0), (10.0, 470.0));
        assert_eq!((m.x(120.0).0, m.y(90.0).0), (610.0, 20.0));
        // Heading 90° (up in the arena) turns by −90° on screen (y down).
        assert_eq!(
            m.place(&Pose::new(0.0, 90.0, 90f64.to_radians())),
            "translate(10.0 20.0) rotate(-90.0)"
        );
    }
}
