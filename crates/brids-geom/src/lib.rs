//! Plane geometry shared by the brids learner and simulator.
//!
//! The learner and the simulator must agree on exactly where an action point lies
//! around the beetle, and on how headings are cut into sectors; both use this crate so
//! the two cannot drift. It knows nothing of robots, beetles or learning.
//!
//! Frame (docs/PAPER.md §0): centimetres; x to the right, y up, origin at the platform's
//! bottom-left corner; angles in radians, counter-clockwise from +x.
#![forbid(unsafe_code)]

pub mod trig;

use serde::{Deserialize, Serialize};
use std::f64::consts::{PI, TAU};
use std::ops::{Add, AddAssign, Mul, Neg, Sub, SubAssign};

/// A point or displacement in the arena plane, in centimetres.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Vec2 {
    /// x coordinate, cm (to the right).
    pub x: f64,
    /// y coordinate, cm (up).
    pub y: f64,
}

impl Vec2 {
    /// The origin.
    pub const ZERO: Vec2 = Vec2 { x: 0.0, y: 0.0 };

    /// A point from its coordinates in cm.
    #[inline]
    pub const fn new(x: f64, y: f64) -> Self {
        Self { x, y }
    }

    /// The unit vector at `angle_rad` from +x.
    #[inline]
    pub fn from_angle(angle_rad: f64) -> Self {
        let (s, c) = trig::sin_cos(angle_rad);
        Self { x: c, y: s }
    }

    /// Dot product.
    #[inline]
    pub fn dot(self, o: Vec2) -> f64 {
        self.x * o.x + self.y * o.y
    }

    /// z component of the cross product (positive when `o` is counter-clockwise of `self`).
    #[inline]
    pub fn cross(self, o: Vec2) -> f64 {
        self.x * o.y - self.y * o.x
    }

    /// Euclidean length, cm.
    #[inline]
    pub fn norm(self) -> f64 {
        self.x.hypot(self.y)
    }

    /// Squared length, cm².
    #[inline]
    pub fn norm_sq(self) -> f64 {
        self.dot(self)
    }

    /// Distance to `o`, cm.
    #[inline]
    pub fn dist(self, o: Vec2) -> f64 {
        (self - o).norm()
    }

    /// Length by a plain square root, cm: no overflow guard (unlike [`Vec2::norm`]'s
    /// `hypot`, several times slower), which arena-sized coordinates never need.
    #[inline]
    pub fn norm_plain(self) -> f64 {
        self.norm_sq().sqrt()
    }

    /// Distance to `o` by a plain square root, cm (see [`Vec2::norm_plain`]).
    #[inline]
    pub fn dist_plain(self, o: Vec2) -> f64 {
        (self - o).norm_sq().sqrt()
    }

    /// Squared distance to `o`, cm² (compare it with a squared radius: no square root).
    #[inline]
    pub fn dist_sq(self, o: Vec2) -> f64 {
        (self - o).norm_sq()
    }

    /// Direction of this vector, radians in (−π, π]; 0 for the zero vector.
    #[inline]
    pub fn angle(self) -> f64 {
        trig::atan2(self.y, self.x)
    }

    /// This vector scaled to length 1, or `None` for a (near-)zero vector.
    #[inline]
    pub fn normalized(self) -> Option<Vec2> {
        let n = self.norm();
        (n > 1e-12).then(|| self * (1.0 / n))
    }

    /// This vector rotated counter-clockwise by `angle_rad`.
    #[inline]
    pub fn rotated(self, angle_rad: f64) -> Vec2 {
        let (s, c) = trig::sin_cos(angle_rad);
        Vec2::new(c * self.x - s * self.y, s * self.x + c * self.y)
    }

    /// True when both coordinates are finite.
    #[inline]
    pub fn is_finite(self) -> bool {
        self.x.is_finite() && self.y.is_finite()
    }
}

impl Add for Vec2 {
    type Output = Vec2;
    #[inline]
    fn add(self, o: Vec2) -> Vec2 {
        Vec2::new(self.x + o.x, self.y + o.y)
    }
}
impl AddAssign for Vec2 {
    #[inline]
    fn add_assign(&mut self, o: Vec2) {
        self.x += o.x;
        self.y += o.y;
    }
}
impl Sub for Vec2 {
    type Output = Vec2;
    #[inline]
    fn sub(self, o: Vec2) -> Vec2 {
        Vec2::new(self.x - o.x, self.y - o.y)
    }
}
impl SubAssign for Vec2 {
    #[inline]
    fn sub_assign(&mut self, o: Vec2) {
        self.x -= o.x;
        self.y -= o.y;
    }
}
impl Mul<f64> for Vec2 {
    type Output = Vec2;
    #[inline]
    fn mul(self, k: f64) -> Vec2 {
        Vec2::new(self.x * k, self.y * k)
    }
}
impl Neg for Vec2 {
    type Output = Vec2;
    #[inline]
    fn neg(self) -> Vec2 {
        Vec2::new(-self.x, -self.y)
    }
}

/// A position and a heading: what the overhead camera reports for a beetle or a robot.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Pose {
    /// Position, cm.
    pub pos: Vec2,
    /// Heading, radians counter-clockwise from +x (any value; wrap with [`wrap_angle`]).
    pub heading_rad: f64,
}

impl Pose {
    /// A pose from x, y in cm and a heading in radians.
    #[inline]
    pub const fn new(x: f64, y: f64, heading_rad: f64) -> Self {
        Self {
            pos: Vec2::new(x, y),
            heading_rad,
        }
    }

    /// Unit vector along the heading.
    #[inline]
    pub fn forward(&self) -> Vec2 {
        Vec2::from_angle(self.heading_rad)
    }

    /// Bearing of `target` relative to this pose's heading, radians in (−π, π]
    /// (0 = straight ahead, positive = to the left).
    #[inline]
    pub fn bearing_to(&self, target: Vec2) -> f64 {
        wrap_angle((target - self.pos).angle() - self.heading_rad)
    }

    /// True when position and heading are finite.
    #[inline]
    pub fn is_finite(&self) -> bool {
        self.pos.is_finite() && self.heading_rad.is_finite()
    }
}

/// Wraps an angle to (−π, π].
#[inline]
pub fn wrap_angle(a: f64) -> f64 {
    let mut r = a.rem_euclid(TAU); // [0, 2π)
    if r > PI {
        r -= TAU;
    }
    r
}

/// Wraps an angle already within (−3π, 3π] to (−π, π] without a division (the hot-path
/// form of [`wrap_angle`], which handles any value and is used as the fallback).
#[inline]
pub fn wrap_angle_near(a: f64) -> f64 {
    if a > PI {
        if a - TAU <= PI {
            a - TAU
        } else {
            wrap_angle(a)
        }
    } else if a <= -PI {
        if a + TAU > -PI {
            a + TAU
        } else {
            wrap_angle(a)
        }
    } else {
        a
    }
}

/// Degrees to radians.
#[inline]
pub fn deg(d: f64) -> f64 {
    d.to_radians()
}

/// Number of 45° sectors in a full turn.
pub const SECTORS: usize = 8;

/// The 45° sector holding `angle_rad`: sector i covers [45i − 22.5°, 45i + 22.5°)
/// (docs/PAPER.md §3), so 0 is "along +x" (or "straight ahead" for a relative angle), 2 is
/// +y, and the boundaries belong to the sector counter-clockwise of them.
#[inline]
pub fn sector8(angle_rad: f64) -> usize {
    let step = TAU / SECTORS as f64;
    let shifted = (angle_rad + step / 2.0).rem_euclid(TAU);
    // rem_euclid may return exactly TAU for tiny negative inputs through rounding.
    ((shifted / step).floor() as usize) % SECTORS
}

/// The point of segment `a`–`b` nearest to `p` (`a` itself for a zero-length segment).
#[inline]
pub fn closest_point_on_segment(p: Vec2, a: Vec2, b: Vec2) -> Vec2 {
    let ab = b - a;
    let len_sq = ab.norm_sq();
    if len_sq <= 1e-24 {
        return a;
    }
    let t = ((p - a).dot(ab) / len_sq).clamp(0.0, 1.0);
    a + ab * t
}

/// Squared distance from `p` to segment `a`–`b`, cm².
#[inline]
pub fn point_segment_distance_sq(p: Vec2, a: Vec2, b: Vec2) -> f64 {
    (p - closest_point_on_segment(p, a, b)).norm_sq()
}

/// Distance from `p` to segment `a`–`b`, cm. A plain square root, not [`Vec2::norm`]'s
/// `hypot`: its overflow guard is never needed at arena scale and costs several times
/// more, and the simulator's inner loops call this.
#[inline]
pub fn point_segment_distance(p: Vec2, a: Vec2, b: Vec2) -> f64 {
    point_segment_distance_sq(p, a, b).sqrt()
}

/// True when segments `a`–`b` and `c`–`d` share at least one point (touching counts).
#[inline]
pub fn segments_intersect(a: Vec2, b: Vec2, c: Vec2, d: Vec2) -> bool {
    let orient = |p: Vec2, q: Vec2, r: Vec2| (q - p).cross(r - p);
    let on_seg = |p: Vec2, q: Vec2, r: Vec2| {
        // r collinear with p–q: is it within the bounding box?
        r.x >= p.x.min(q.x) - 1e-12
            && r.x <= p.x.max(q.x) + 1e-12
            && r.y >= p.y.min(q.y) - 1e-12
            && r.y <= p.y.max(q.y) + 1e-12
    };
    let d1 = orient(c, d, a);
    let d2 = orient(c, d, b);
    let d3 = orient(a, b, c);
    let d4 = orient(a, b, d);
    if ((d1 > 0.0 && d2 < 0.0) || (d1 < 0.0 && d2 > 0.0))
        && ((d3 > 0.0 && d4 < 0.0) || (d3 < 0.0 && d4 > 0.0))
    {
        return true;
    }
    (d1 == 0.0 && on_seg(c, d, a))
        || (d2 == 0.0 && on_seg(c, d, b))
        || (d3 == 0.0 && on_seg(a, b, c))
        || (d4 == 0.0 && on_seg(a, b, d))
}

/// Shortest distance between segments `a`–`b` and `c`–`d`, cm (0 when they intersect).
#[inline]
pub fn segment_segment_distance(a: Vec2, b: Vec2, c: Vec2, d: Vec2) -> f64 {
    if segments_intersect(a, b, c, d) {
        return 0.0;
    }
    point_segment_distance_sq(a, c, d)
        .min(point_segment_distance_sq(b, c, d))
        .min(point_segment_distance_sq(c, a, b))
        .min(point_segment_distance_sq(d, a, b))
        .sqrt()
}

/// Errors in building geometry from user parameters.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum GeomError {
    /// An action set needs at least one distance.
    #[error("an action set needs at least one distance")]
    NoDistances,
    /// Distances must be finite and positive.
    #[error("action distance {0} cm must be finite and > 0")]
    BadDistance(f64),
    /// Directions must be 1 or more.
    #[error("an action set needs at least one direction")]
    NoDirections,
}

/// The action points a robot can choose, in the beetle's body frame (docs/PAPER.md §4):
/// `directions` equally spaced directions (0 = straight ahead of the beetle's heading,
/// then counter-clockwise) × the listed distances from the beetle's centre.
///
/// Action index `a = direction * distances.len() + distance_index`, so for the paper's
/// 24 actions, 0..3 are straight ahead at 23, 26 and 29 cm, 3..6 are 45° to the left, and
/// so on.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ActionSet {
    directions: usize,
    distances_cm: Vec<f64>,
}

impl ActionSet {
    /// A validated action set.
    pub fn new(directions: usize, distances_cm: Vec<f64>) -> Result<Self, GeomError> {
        if directions == 0 {
            return Err(GeomError::NoDirections);
        }
        if distances_cm.is_empty() {
            return Err(GeomError::NoDistances);
        }
        if let Some(&d) = distances_cm.iter().find(|d| !(d.is_finite() && **d > 0.0)) {
            return Err(GeomError::BadDistance(d));
        }
        Ok(Self {
            directions,
            distances_cm,
        })
    }

    /// The paper's 24 actions (Experiments A, B): 8 directions × 23, 26, 29 cm.
    pub fn paper24() -> Self {
        Self::new(8, vec![23.0, 26.0, 29.0]).expect("valid constants")
    }

    /// 8 directions at one distance (Experiments II–IV; 26 cm by default).
    pub fn directions8(distance_cm: f64) -> Result<Self, GeomError> {
        Self::new(8, vec![distance_cm])
    }

    /// Number of actions.
    pub fn len(&self) -> usize {
        self.directions * self.distances_cm.len()
    }

    /// Never true (an action set holds at least one action); here for clippy's sake.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Number of directions.
    pub fn directions(&self) -> usize {
        self.directions
    }

    /// The distances, cm.
    pub fn distances_cm(&self) -> &[f64] {
        &self.distances_cm
    }

    /// (direction index, distance in cm) of action `a`. Panics when `a >= len()`.
    pub fn decompose(&self, a: usize) -> (usize, f64) {
        assert!(a < self.len(), "action {a} out of range 0..{}", self.len());
        let n = self.distances_cm.len();
        (a / n, self.distances_cm[a % n])
    }

    /// Angle of action `a`'s direction relative to the beetle's heading, radians.
    pub fn relative_angle(&self, a: usize) -> f64 {
        let (dir, _) = self.decompose(a);
        TAU * dir as f64 / self.directions as f64
    }

    /// The action point of action `a` for a beetle at `beetle`, in arena coordinates.
    pub fn point(&self, beetle: &Pose, a: usize) -> Vec2 {
        let (_, d) = self.decompose(a);
        beetle.pos + Vec2::from_angle(beetle.heading_rad + self.relative_angle(a)) * d
    }

    /// Every action point for a beetle at `beetle`, written into `out[a]` (`out` must hold
    /// at least `len()` entries; extra entries are left alone). Bitwise equal to
    /// [`ActionSet::point`] for each `a`, but one `sin_cos` per direction instead of one
    /// per action, so the learner's per-iteration separation check stays cheap.
    pub fn points_into(&self, beetle: &Pose, out: &mut [Vec2]) {
        let n = self.distances_cm.len();
        for (dir, chunk) in out[..self.len()].chunks_exact_mut(n).enumerate() {
            let rel = TAU * dir as f64 / self.directions as f64;
            let unit = Vec2::from_angle(beetle.heading_rad + rel);
            for (p, &d) in chunk.iter_mut().zip(&self.distances_cm) {
                *p = beetle.pos + unit * d;
            }
        }
    }

    /// The action whose point is nearest to (`relative_angle_rad`, `distance_cm`) in the
    /// beetle's frame; used by scripted policies that think in angles.
    pub fn nearest(&self, relative_angle_rad: f64, distance_cm: f64) -> usize {
        let target = Vec2::from_angle(relative_angle_rad) * distance_cm;
        let origin = Pose::default();
        (0..self.len())
            .min_by(|&a, &b| {
                let da = self.point(&origin, a).dist(target);
                let db = self.point(&origin, b).dist(target);
                da.total_cmp(&db)
            })
            .expect("non-empty")
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn sectors_follow_spec_boundaries() {
        // Sector i covers [45i − 22.5°, 45i + 22.5°).
        assert_eq!(sector8(deg(0.0)), 0);
        assert_eq!(sector8(deg(22.4)), 0);
        assert_eq!(sector8(deg(22.5)), 1);
        assert_eq!(sector8(deg(-22.5)), 0);
        assert_eq!(sector8(deg(-22.6)), 7);
        assert_eq!(sector8(deg(90.0)), 2);
        assert_eq!(sector8(deg(180.0)), 4);
        assert_eq!(sector8(deg(-180.0)), 4);
        assert_eq!(sector8(deg(337.5)), 0);
        assert_eq!(sector8(deg(720.0 + 45.0)), 1);
    }

    #[test]
    fn paper_action_points() {
        let set = ActionSet::paper24();
        assert_eq!(set.len(), 24);
        // Beetle at (50, 40) heading +y (90°). Action 0: straight ahead at 23 cm → (50, 63).
        let b = Pose::new(50.0, 40.0, deg(90.0));
        let p = set.point(&b, 0);
        assert!(
            (p.x - 50.0).abs() < 1e-9 && (p.y - 63.0).abs() < 1e-9,
            "{p:?}"
        );
        // Action 5: direction 1 (45° to the beetle's left) at 29 cm: heading 135°,
        // (50 − 29·√½, 40 + 29·√½) = (29.4939…, 60.5060…).
        let p = set.point(&b, 5);
        let h = 29.0 * std::f64::consts::FRAC_1_SQRT_2;
        assert!((p.x - (50.0 - h)).abs() < 1e-9 && (p.y - (40.0 + h)).abs() < 1e-9);
        // Action 13: direction 4 (behind) at 26 cm → (50, 14).
        let p = set.point(&b, 13);
        assert!((p.x - 50.0).abs() < 1e-9 && (p.y - 14.0).abs() < 1e-9);
        assert_eq!(set.decompose(13), (4, 26.0));
    }

    #[test]
    fn nearest_inverts_point() {
        let set = ActionSet::paper24();
        for a in 0..set.len() {
            let (_, d) = set.decompose(a);
            assert_eq!(set.nearest(set.relative_angle(a), d), a);
        }
    }

    #[test]
    fn segment_helpers_hand_values() {
        let a = Vec2::new(0.0, 0.0);
        let b = Vec2::new(10.0, 0.0);
        // (3, 4) projects onto (3, 0): distance 4.
        assert!((point_segment_distance(Vec2::new(3.0, 4.0), a, b) - 4.0).abs() < 1e-12);
        // (13, 4) is beyond b: distance to (10, 0) = √(9 + 16) = 5.
        assert!((point_segment_distance(Vec2::new(13.0, 4.0), a, b) - 5.0).abs() < 1e-12);
        // A zero-length segment is its point: |(3, 4)| = 5.
        assert!((point_segment_distance(Vec2::new(3.0, 4.0), a, a) - 5.0).abs() < 1e-12);
        // Crossing segments: distance 0.
        let (c, d) = (Vec2::new(5.0, -1.0), Vec2::new(5.0, 1.0));
        assert!(segments_intersect(a, b, c, d));
        assert_eq!(segment_segment_distance(a, b, c, d), 0.0);
        // Touching at an endpoint counts as intersecting.
        assert!(segments_intersect(a, b, b, Vec2::new(10.0, 5.0)));
        // Parallel at height 2, overlapping in x: distance 2.
        let (e, f) = (Vec2::new(2.0, 2.0), Vec2::new(8.0, 2.0));
        assert!(!segments_intersect(a, b, e, f));
        assert!((segment_segment_distance(a, b, e, f) - 2.0).abs() < 1e-12);
        // Collinear, disjoint: (12, 0)–(15, 0) is 2 from b.
        let (g, h) = (Vec2::new(12.0, 0.0), Vec2::new(15.0, 0.0));
        assert!(!segments_intersect(a, b, g, h));
        assert!((segment_segment_distance(a, b, g, h) - 2.0).abs() < 1e-12);
    }

    #[test]
    fn invalid_sets_rejected() {
        assert_eq!(ActionSet::new(8, vec![]), Err(GeomError::NoDistances));
        assert_eq!(ActionSet::new(0, vec![1.0]), Err(GeomError::NoDirections));
        assert!(matches!(
            ActionSet::new(8, vec![f64::NAN]),
            Err(GeomError::BadDistance(_))
        ));
    }

    proptest! {
        #[test]
        fn wrap_is_in_range_and_equivalent(a in -100.0f64..100.0) {
            let w = wrap_angle(a);
            prop_assert!(w > -PI - 1e-12 && w <= PI + 1e-12);
            prop_assert!((w.sin() - a.sin()).abs() < 1e-9 && (w.cos() - a.cos()).abs() < 1e-9);
        }

        #[test]
        fn action_point_is_at_its_distance(x in 0.0f64..120.0, y in 0.0f64..90.0, h in -7.0f64..7.0, a in 0usize..24) {
            let set = ActionSet::paper24();
            let b = Pose::new(x, y, h);
            let (_, d) = set.decompose(a);
            prop_assert!((set.point(&b, a).dist(b.pos) - d).abs() < 1e-9);
            // Its bearing from the beetle is the action's direction.
            let rel = wrap_angle(b.bearing_to(set.point(&b, a)) - set.relative_angle(a));
            prop_assert!(rel.abs() < 1e-9);
        }

        #[test]
        fn points_into_equals_point_bitwise(x in 0.0f64..120.0, y in 0.0f64..90.0, h in -7.0f64..7.0) {
            let b = Pose::new(x, y, h);
            for set in [ActionSet::paper24(), ActionSet::directions8(26.0).unwrap()] {
                let mut out = vec![Vec2::ZERO; set.len()];
                set.points_into(&b, &mut out);
                for (a, p) in out.iter().enumerate() {
                    let q = set.point(&b, a);
                    prop_assert_eq!(p.x.to_bits(), q.x.to_bits());
                    prop_assert_eq!(p.y.to_bits(), q.y.to_bits());
                }
            }
        }

        #[test]
        fn segment_distance_is_symmetric_and_bounded(
            ax in -50.0f64..50.0, ay in -50.0f64..50.0, bx in -50.0f64..50.0, by in -50.0f64..50.0,
            cx in -50.0f64..50.0, cy in -50.0f64..50.0, dx in -50.0f64..50.0, dy in -50.0f64..50.0,
        ) {
            let (a, b, c, d) = (Vec2::new(ax, ay), Vec2::new(bx, by), Vec2::new(cx, cy), Vec2::new(dx, dy));
            let d1 = segment_segment_distance(a, b, c, d);
            let d2 = segment_segment_distance(c, d, a, b);
            prop_assert!((d1 - d2).abs() < 1e-9);
            // Never more than the distance between any two endpoints, never negative.
            prop_assert!(d1 >= 0.0 && d1 <= a.dist(c) + 1e-9 && d1 <= b.dist(d) + 1e-9);
            // Sampled points of both segments are never closer than the distance.
            for i in 0..=10 {
                for j in 0..=10 {
                    let p = a + (b - a) * (i as f64 / 10.0);
                    let q = c + (d - c) * (j as f64 / 10.0);
                    prop_assert!(p.dist(q) >= d1 - 1e-9);
                }
            }
        }

        #[test]
        fn sector_is_nearest_multiple_of_45(a in -20.0f64..20.0) {
            let s = sector8(a);
            let centre = s as f64 * TAU / 8.0;
            prop_assert!(wrap_angle(a - centre).abs() <= TAU / 16.0 + 1e-12);
        }
    }
}

#[cfg(test)]
mod plain_tests {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        #[test]
        fn plain_forms_agree_with_the_guarded_ones(
            px in -200.0f64..200.0, py in -200.0f64..200.0,
            ax in -200.0f64..200.0, ay in -200.0f64..200.0,
        ) {
            let (p, a) = (Vec2::new(px, py), Vec2::new(ax, ay));
            prop_assert!((p.dist_plain(a) - p.dist(a)).abs() < 1e-9);
            prop_assert!(((p - a).norm_plain() - (p - a).norm()).abs() < 1e-9);
            let ang = px / 200.0 * 3.0 * std::f64::consts::PI;
            prop_assert!((wrap_angle_near(ang) - wrap_angle(ang)).abs() < 1e-12);
        }
    }
}
