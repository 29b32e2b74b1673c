//! What the synthetic camera looks at, in arena centimetres: the platform, its walls,
//! e-pucks with their tags, and a stag beetle. A scene is built from poses, so it can
//! be fed from the simulator's state (`Scene::from_poses`).

use crate::TagFamily;
use brids_geom::Pose;

/// Reflectances (0 black … 1 white) of everything drawn.
mod shade {
    pub const FLOOR: f32 = 0.82;
    pub const WALL: f32 = 0.45;
    pub const TABLE: f32 = 0.30;
    pub const ROBOT: f32 = 0.55;
    pub const TAG_WHITE: f32 = 0.95;
    pub const TAG_BLACK: f32 = 0.06;
    pub const BEETLE: f32 = 0.10;
    pub const BEETLE_HEAD: f32 = 0.07;
    /// A shadow multiplies what it falls on by this.
    pub const SHADOW: f32 = 0.72;
}

/// Sizes of the things drawn (defaults: an e-puck and a stag beetle).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Bodies {
    /// E-puck radius, cm (default 3.7).
    pub robot_radius_cm: f64,
    /// Side of a tag's black border square, cm (default 4.0: 8 cells of 0.5 cm for
    /// tag36h11; the white ring adds a cell on each side).
    pub tag_side_cm: f64,
    /// Beetle length, mandibles to abdomen tip, cm (default 6.0).
    pub beetle_length_cm: f64,
    /// Beetle width across the elytra, cm (default 2.4).
    pub beetle_width_cm: f64,
    /// Wall thickness around the platform, cm (default 2.0).
    pub wall_cm: f64,
    /// Black-border side of a tag on the beetle's elytra, cm (default 1.6).
    pub beetle_tag_cm: f64,
}

impl Default for Bodies {
    fn default() -> Self {
        Bodies {
            robot_radius_cm: 3.7,
            tag_side_cm: 4.0,
            beetle_length_cm: 6.0,
            beetle_width_cm: 2.4,
            wall_cm: 2.0,
            beetle_tag_cm: 1.6,
        }
    }
}

/// One e-puck in a scene.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SceneRobot {
    /// The tag on its top (tag36h11 id).
    pub marker_id: u32,
    /// Centre and heading, cm and radians (the tag's +x points along the heading).
    pub pose: Pose,
}

/// The beetle in a scene.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SceneBeetle {
    /// Body centroid and heading (towards the head), cm and radians.
    pub pose: Pose,
    /// Hidden (e.g. under a cover): not drawn; ground truth says not visible.
    pub hidden: bool,
    /// An optional tag on its elytra (tag36h11 id), drawn `Bodies::beetle_tag_cm` wide,
    /// centred 0.15 × length behind the centroid.
    pub tag: Option<u32>,
}

/// A platform with robots and a beetle.
#[derive(Debug, Clone, PartialEq)]
pub struct Scene {
    /// Platform width (x), cm.
    pub arena_width_cm: f64,
    /// Platform height (y), cm.
    pub arena_height_cm: f64,
    /// The robots.
    pub robots: Vec<SceneRobot>,
    /// The beetle, if any.
    pub beetle: Option<SceneBeetle>,
    /// Sizes.
    pub bodies: Bodies,
}

impl Scene {
    /// A scene from poses (e.g. a simulator snapshot): robot `k` carries tag `marker_ids[k]`.
    pub fn from_poses(
        arena_width_cm: f64,
        arena_height_cm: f64,
        robots: &[Pose],
        marker_ids: &[u32],
        beetle: Option<Pose>,
    ) -> Scene {
        Scene {
            arena_width_cm,
            arena_height_cm,
            robots: robots
                .iter()
                .zip(marker_ids)
                .map(|(&pose, &marker_id)| SceneRobot { marker_id, pose })
                .collect(),
            beetle: beetle.map(|pose| SceneBeetle {
                pose,
                hidden: false,
                tag: None,
            }),
            bodies: Bodies::default(),
        }
    }
}

/// Tag cells of every id used, prepared once.
#[derive(Debug, Clone)]
pub(crate) struct TagArt {
    family: TagFamily,
    cache: Vec<(u32, Vec<bool>)>,
}

impl TagArt {
    pub(crate) fn new(family: TagFamily) -> Self {
        TagArt {
            family,
            cache: Vec::new(),
        }
    }

    pub(crate) fn prepare(
        &mut self,
        ids: impl Iterator<Item = u32>,
    ) -> Result<(), crate::VisionError> {
        for id in ids {
            if !self.cache.iter().any(|(i, _)| *i == id) {
                let cells = self.family.cells(id)?;
                self.cache.push((id, cells));
            }
        }
        Ok(())
    }

    fn cells(&self, id: u32) -> Option<&[bool]> {
        self.cache
            .iter()
            .find(|(i, _)| *i == id)
            .map(|(_, c)| c.as_slice())
    }
}

/// A body placed in the arena: its centre, heading's cosine and sine, and how far
/// from the centre anything of it reaches (for a quick rejection), cm.
#[derive(Debug, Clone, Copy)]
struct Placed {
    x: f64,
    y: f64,
    cos: f64,
    sin: f64,
    reach2_cm2: f64,
}

impl Placed {
    fn new(pose: &Pose, reach_cm: f64) -> Placed {
        let (sin, cos) = pose.heading_rad.sin_cos();
        Placed {
            x: pose.pos.x,
            y: pose.pos.y,
            cos,
            sin,
            reach2_cm2: reach_cm * reach_cm,
        }
    }

    /// A point in the body's frame, `(forward, left)` cm, or `None` if out of reach.
    fn local(&self, x: f64, y: f64) -> Option<(f64, f64)> {
        let (dx, dy) = (x - self.x, y - self.y);
        if dx * dx + dy * dy > self.reach2_cm2 {
            return None;
        }
        Some((
            self.cos * dx + self.sin * dy,
            -self.sin * dx + self.cos * dy,
        ))
    }
}

/// Inside the ellipse centred at `(cx, 0)` with semi-axes `(a, b)`.
fn in_ellipse(f: f64, l: f64, cx: f64, cy: f64, a: f64, b: f64) -> bool {
    let (u, v) = ((f - cx) / a, (l - cy) / b);
    u * u + v * v <= 1.0
}

/// The beetle's outline in its body frame, length `len` and width `wid`, before the
/// shift that puts its area centroid at the origin: `Some(head)` inside, `None` outside.
fn beetle_part(f: f64, l: f64, len: f64, wid: f64) -> Option<bool> {
    let elytra = in_ellipse(f, l, -0.15 * len, 0.0, 0.32 * len, 0.5 * wid);
    let pronotum = in_ellipse(f, l, 0.19 * len, 0.0, 0.12 * len, 0.40 * wid);
    let head = in_ellipse(f, l, 0.31 * len, 0.0, 0.07 * len, 0.27 * wid);
    let mandible = in_ellipse(f, l, 0.41 * len, 0.10 * wid, 0.09 * len, 0.05 * wid)
        || in_ellipse(f, l, 0.41 * len, -0.10 * wid, 0.09 * len, 0.05 * wid);
    if head || mandible {
        Some(true)
    } else if elytra || pronotum {
        Some(false)
    } else {
        None
    }
}

/// How far forward the outline's area centroid lies (numerically, on a fine grid), as
/// a fraction of the length; the drawn beetle is shifted back by it.
pub(crate) fn beetle_centroid_shift(len: f64, wid: f64) -> f64 {
    let n = 400;
    let (mut sum, mut count) = (0.0, 0.0);
    for i in 0..n {
        let f = -0.5 * len + len * (i as f64 + 0.5) / n as f64;
        for j in 0..n / 4 {
            let l = -0.5 * wid + wid * (j as f64 + 0.5) / (n / 4) as f64;
            if beetle_part(f, l, len, wid).is_some() {
                sum += f;
                count += 1.0;
            }
        }
    }
    if count > 0.0 { sum / count } else { 0.0 }
}

/// Evaluates reflectance at arena points.
pub(crate) struct Shader<'a> {
    scene: &'a Scene,
    art: &'a TagArt,
    /// Offset of shadows, cm (light from the opposite side).
    shadow_offset_cm: Option<(f64, f64)>,
    beetle_shift_cm: f64,
    robots: Vec<(u32, Placed)>,
    beetle: Option<(Option<u32>, Placed)>,
}

impl<'a> Shader<'a> {
    pub(crate) fn new(
        scene: &'a Scene,
        art: &'a TagArt,
        shadow_offset_cm: Option<(f64, f64)>,
    ) -> Self {
        let b = &scene.bodies;
        let tag_reach = b.tag_side_cm * 10.0 / 8.0 * std::f64::consts::FRAC_1_SQRT_2;
        let robot_reach = b.robot_radius_cm.max(tag_reach);
        Shader {
            scene,
            art,
            shadow_offset_cm,
            beetle_shift_cm: beetle_centroid_shift(b.beetle_length_cm, b.beetle_width_cm),
            robots: scene
                .robots
                .iter()
                .map(|r| (r.marker_id, Placed::new(&r.pose, robot_reach)))
                .collect(),
            beetle: scene
                .beetle
                .filter(|bt| !bt.hidden)
                .map(|bt| (bt.tag, Placed::new(&bt.pose, 0.75 * b.beetle_length_cm))),
        }
    }

    /// Whether anything but flat floor, wall or table lies within `pad_cm` of
    /// `(x, y)`: an object (or its shadow) or an edge between floor, wall and table.
    pub(crate) fn busy(&self, x: f64, y: f64, pad_cm: f64) -> bool {
        let near = |p: &Placed, sx: f64, sy: f64| {
            let (dx, dy) = (x - sx - p.x, y - sy - p.y);
            let r = p.reach2_cm2.sqrt() + pad_cm;
            dx * dx + dy * dy <= r * r
        };
        let shadows = [(0.0, 0.0), self.shadow_offset_cm.unwrap_or((0.0, 0.0))];
        let objects = self
            .robots
            .iter()
            .map(|(_, p)| p)
            .chain(self.beetle.iter().map(|(_, p)| p));
        for p in objects {
            if shadows.iter().any(|&(sx, sy)| near(p, sx, sy)) {
                return true;
            }
        }
        let (w, h, wall) = (
            self.scene.arena_width_cm,
            self.scene.arena_height_cm,
            self.scene.bodies.wall_cm,
        );
        let edge = |v: f64, lines: [f64; 4]| lines.iter().any(|l| (v - l).abs() <= pad_cm);
        edge(x, [0.0, w, -wall, w + wall]) || edge(y, [0.0, h, -wall, h + wall])
    }

    /// Reflectance at `(x, y)` cm.
    pub(crate) fn at(&self, x: f64, y: f64) -> f32 {
        let s = self.scene;
        let b = &s.bodies;
        if let Some(v) = self.robots_at(x, y) {
            return v;
        }
        if let Some(v) = self.beetle_at(x, y) {
            return v;
        }
        let base = if x >= 0.0 && y >= 0.0 && x <= s.arena_width_cm && y <= s.arena_height_cm {
            shade::FLOOR
        } else if x >= -b.wall_cm
            && y >= -b.wall_cm
            && x <= s.arena_width_cm + b.wall_cm
            && y <= s.arena_height_cm + b.wall_cm
        {
            shade::WALL
        } else {
            shade::TABLE
        };
        match self.shadow_offset_cm {
            Some((dx, dy)) if self.casts_shadow(x - dx, y - dy) => base * shade::SHADOW,
            _ => base,
        }
    }

    fn casts_shadow(&self, x: f64, y: f64) -> bool {
        self.robot_index_at(x, y).is_some() || self.beetle_at(x, y).is_some()
    }

    fn robot_index_at(&self, x: f64, y: f64) -> Option<usize> {
        let r = self.scene.bodies.robot_radius_cm;
        self.robots
            .iter()
            .position(|(_, p)| p.local(x, y).is_some_and(|(f, l)| f * f + l * l <= r * r))
    }

    fn robots_at(&self, x: f64, y: f64) -> Option<f32> {
        let r = self.scene.bodies.robot_radius_cm;
        let side = self.scene.bodies.tag_side_cm;
        for (id, placed) in &self.robots {
            let Some((f, l)) = placed.local(x, y) else {
                continue;
            };
            if let Some(v) = self.tag_at(*id, f, l, side) {
                return Some(v);
            }
            if f * f + l * l <= r * r {
                return Some(shade::ROBOT);
            }
        }
        None
    }

    /// The tag's cell under body-frame point `(f, l)`: columns run along +f (the
    /// heading), rows along −l (to the right), as in the tag's own image.
    fn tag_at(&self, id: u32, f: f64, l: f64, border_side_cm: f64) -> Option<f32> {
        let cells = self.art.cells(id)?;
        let fam = &self.art.family;
        let cell = border_side_cm / fam.width_at_border as f64;
        let w = fam.total_width as f64;
        let half = 0.5 * w * cell;
        let (cx, cy) = ((f + half) / cell, (half - l) / cell);
        if cx < 0.0 || cy < 0.0 || cx >= w || cy >= w {
            return None;
        }
        let idx = cy as usize * fam.total_width as usize + cx as usize;
        Some(if cells[idx] {
            shade::TAG_WHITE
        } else {
            shade::TAG_BLACK
        })
    }

    fn beetle_at(&self, x: f64, y: f64) -> Option<f32> {
        let (tag, placed) = self.beetle.as_ref()?;
        let (f, l) = placed.local(x, y)?;
        let b = &self.scene.bodies;
        let tag =
            tag.and_then(|id| self.tag_at(id, f + 0.15 * b.beetle_length_cm, l, b.beetle_tag_cm));
        if tag.is_some() {
            return tag;
        }
        let head = beetle_part(
            f + self.beetle_shift_cm,
            l,
            b.beetle_length_cm,
            b.beetle_width_cm,
        )?;
        Some(if head {
            shade::BEETLE_HEAD
        } else {
            shade::BEETLE
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_beetle_outline_is_heavier_at_the_tail() {
        // Elytra (the largest part) sit behind the middle, so the centroid lies behind
        // the outline's midpoint at 0: the shift is negative and a few percent of L.
        let s = beetle_centroid_shift(6.0, 2.4);
        assert!(s < -0.1 && s > -1.0, "{s}");
        // Head end narrower: at 0.3 L ahead of centre, the outline is at most 0.27 W
        // half-wide; at 0.3 L behind it, elytra reach about 0.4 W.
        assert!(beetle_part(1.8, 0.7, 6.0, 2.4).is_none());
        assert!(beetle_part(-1.8, 0.7, 6.0, 2.4).is_some());
    }
}
