//! The arena's rules every world applies the same way: which action points are allowed
//! (docs/PAPER.md §4), where an infeasible one is moved, which field a beetle is in and
//! when an episode's task has ended (docs/PAPER.md §9). The simulator and the live platform
//! call these; nobody copies them.

use crate::arena::Arena;
use crate::observation::Termination;
use brids_geom::{ActionSet, Pose, Vec2};
use serde::{Deserialize, Serialize};

impl Arena {
    /// The task-ending rule for the target beetle's position: in the goal zone is
    /// success; in a restricted zone, or off the platform, is failure. Checked in that
    /// order (a goal zone overlapping a restricted zone counts as goal).
    pub fn termination(&self, p: Vec2) -> Option<Termination> {
        if self.in_goal(p) {
            Some(Termination::Success)
        } else if self.in_restricted(p) {
            Some(Termination::RestrictedZone)
        } else if !self.on_platform(p) {
            Some(Termination::LeftPlatform)
        } else {
            None
        }
    }

    /// The field of a beetle at `p` that was in field `previous`: the area holding `p`,
    /// or `previous` when `p` lies in no area (a gap between a user arena's areas).
    pub fn field_after(&self, p: Vec2, previous: usize) -> usize {
        self.area_of(p).unwrap_or(previous)
    }

    /// The field of a beetle placed at `p` at an episode's start: the area holding it,
    /// or field 0 when it lies in none.
    pub fn start_field(&self, p: Vec2) -> usize {
        self.area_of(p).unwrap_or(0)
    }
}

/// The static rule for action points (docs/PAPER.md §4): a point is allowed when it is on
/// the platform, at least `wall_clearance_cm` from every wall, outside every restricted
/// zone and, with `line_of_sight`, not behind a wall seen from the beetle.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ActionRules {
    /// Least distance from an action point to any wall, cm. Default 6 (docs/PAPER.md §4).
    pub wall_clearance_cm: f64,
    /// Refuse points the beetle cannot see past a wall. Default true [reconstruction].
    pub line_of_sight: bool,
}

impl Default for ActionRules {
    fn default() -> Self {
        ActionRules {
            wall_clearance_cm: 6.0,
            line_of_sight: true,
        }
    }
}

impl ActionRules {
    /// True when point `p` is allowed around a beetle at `beetle`.
    pub fn allows(&self, arena: &Arena, beetle: &Pose, p: Vec2) -> bool {
        arena.point_feasible(p, self.wall_clearance_cm)
            && !(self.line_of_sight && arena.crosses_wall(beetle.pos, p).is_some())
    }

    /// The static mask over `actions` around a beetle at `beetle`, written into `out`
    /// (resized to the action count); `points` is scratch for the action points.
    pub fn mask_into(
        &self,
        arena: &Arena,
        actions: &ActionSet,
        beetle: &Pose,
        points: &mut Vec<Vec2>,
        out: &mut Vec<bool>,
    ) {
        points.resize(actions.len(), Vec2::ZERO);
        // One sin_cos per direction (bitwise equal to `ActionSet::point`).
        actions.points_into(beetle, points);
        out.clear();
        out.extend(points.iter().map(|&p| self.allows(arena, beetle, p)));
    }

    /// The static mask over `actions` around a beetle at `beetle`.
    pub fn mask(&self, arena: &Arena, actions: &ActionSet, beetle: &Pose) -> Vec<bool> {
        let mut out = Vec::with_capacity(actions.len());
        self.mask_into(arena, actions, beetle, &mut Vec::new(), &mut out);
        out
    }

    /// Where a robot sent to the infeasible point `p` goes instead: the nearest allowed
    /// action point; with none allowed, `p` moved onto the platform's inner rectangle at
    /// the wall clearance.
    pub fn replacement(&self, arena: &Arena, actions: &ActionSet, beetle: &Pose, p: Vec2) -> Vec2 {
        let mut pts = vec![Vec2::ZERO; actions.len()];
        actions.points_into(beetle, &mut pts);
        let mut best: Option<(f64, Vec2)> = None;
        for &q in &pts {
            if self.allows(arena, beetle, q) {
                let d = q.dist_plain(p);
                if best.is_none_or(|(bd, _)| d < bd) {
                    best = Some((d, q));
                }
            }
        }
        best.map(|(_, q)| q).unwrap_or_else(|| {
            let (w, h) = (arena.width_cm(), arena.height_cm());
            let c = self.wall_clearance_cm.min(w / 2.0).min(h / 2.0);
            Vec2::new(p.x.clamp(c, w - c), p.y.clamp(c, h - c))
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn termination_follows_the_arena_v1_zones() {
        let a = Arena::v1();
        // Goal disc of 10 cm around (96, 22.5).
        assert_eq!(
            a.termination(Vec2::new(96.0, 30.0)),
            Some(Termination::Success)
        );
        // Restricted zone around (57, 39) (arena test: inside).
        assert_eq!(
            a.termination(Vec2::new(57.0, 39.0)),
            Some(Termination::RestrictedZone)
        );
        assert_eq!(
            a.termination(Vec2::new(-1.0, 30.0)),
            Some(Termination::LeftPlatform)
        );
        assert_eq!(a.termination(Vec2::new(24.0, 20.0)), None);
    }

    #[test]
    fn a_beetle_in_no_area_keeps_its_field() {
        let a = Arena::v1();
        // (10, 80) is area 1; off the platform no area holds the point.
        assert_eq!(a.field_after(Vec2::new(10.0, 80.0), 3), 1);
        assert_eq!(a.field_after(Vec2::new(-5.0, -5.0), 3), 3);
        assert_eq!(a.start_field(Vec2::new(-5.0, -5.0)), 0);
    }

    #[test]
    fn mask_refuses_points_near_walls_and_behind_them() {
        let a = Arena::v1();
        let rules = ActionRules::default();
        let actions = ActionSet::directions8(26.0).unwrap();
        // A beetle 10 cm from the left wall facing +x: the point behind it (180°, at
        // x = 10 − 26 < 0) is off the platform; the point ahead (x = 36) is free.
        let beetle = Pose {
            pos: Vec2::new(10.0, 30.0),
            heading_rad: 0.0,
        };
        let m = rules.mask(&a, &actions, &beetle);
        assert!(m[0], "straight ahead is allowed");
        assert!(!m[4], "straight behind is off the platform");
        // Its replacement is the nearest allowed point, which is itself allowed.
        let behind = actions.point(&beetle, 4);
        let r = rules.replacement(&a, &actions, &beetle, behind);
        assert!(rules.allows(&a, &beetle, r));
    }
}
