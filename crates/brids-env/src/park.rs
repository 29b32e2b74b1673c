//! Where a robot that sits an iteration out goes when it is told to park out of the
//! beetle's way rather than hold where it stands (the bandit's `hold_place = "park"`).
//!
//! A holder that stands still in the arena still costs the team: the beetle walks into it
//! (a shock) or the acting robot plans round it (docs/LEARNER.md, "The parking spot").
//! The parking spot is a point along the platform's border, inset from the outer walls,
//! as far as possible from the beetle's remaining route (the beetle, then the sub-goals
//! of Algorithm 3 field after field, to the goal). It is a function of the arena and the
//! poses alone, written once here so that the simulator and the live world park a robot
//! at the same point.

use crate::arena::Arena;
use brids_geom::{Vec2, point_segment_distance};

/// How the parking spot is chosen. Distances in cm.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ParkRules {
    /// Distance of the candidate spots from the platform's edge, and the wall clearance
    /// they must keep from every wall (as an action point's), cm. Default 8 (the
    /// docs/PAPER.md §4 clearance of 6 plus 2, so that a 3.7 cm e-puck body stays clear of
    /// the wall).
    pub inset_cm: f64,
    /// Spacing of the candidate spots along the border, cm. Default 5.
    pub step_cm: f64,
    /// A robot already at least this far from the beetle's route (and clear of the other
    /// robots' points) stays where it is, and a spot must be this far to be taken: moving
    /// costs travel near the beetle. Default 15 (docs/LEARNER.md, "The parking spot":
    /// 25, 40 and 60 moved the robot more and did worse).
    pub stay_cm: f64,
    /// Least distance from a parking spot to the other robots' points this iteration, cm.
    /// Default 15 (docs/PAPER.md §4's separation).
    pub keep_out_cm: f64,
}

impl Default for ParkRules {
    fn default() -> Self {
        ParkRules {
            inset_cm: 8.0,
            step_cm: 5.0,
            stay_cm: 15.0,
            keep_out_cm: crate::SPEC_MIN_SEPARATION_CM,
        }
    }
}

impl Arena {
    /// The beetle's remaining route from `beetle` in field `field`: the beetle, then the
    /// sub-goal of its field, then the sub-goal of the field that sub-goal lies in, and so
    /// on until a sub-goal repeats or lies in the goal (at most one per area: bounded).
    pub fn route_from(&self, beetle: Vec2, field: usize) -> Vec<Vec2> {
        let mut route = vec![beetle];
        let mut f = field.min(self.areas().len().saturating_sub(1));
        for _ in 0..self.areas().len() {
            let s = self.subgoal(f);
            if route.last() == Some(&s) {
                break;
            }
            route.push(s);
            match self.area_of(s) {
                Some(next) if !self.in_goal(s) && next != f => f = next,
                _ => break,
            }
        }
        route
    }

    /// The parking spot of a robot at `robot` (see the module docs): where it is, when
    /// that is at least `rules.stay_cm` from the beetle's route, an allowed point and at
    /// least `rules.keep_out_cm` from every point in `others`; otherwise the nearest
    /// candidate spot on the border that is that far from the route and from `others`,
    /// preferring spots the robot reaches in a straight line that neither crosses a wall
    /// nor passes within `rules.stay_cm` of the beetle (a spot behind a divider is near
    /// as the crow flies but its route runs round the divider, often through the beetle's
    /// way; a drive past the beetle shocks it or stops short beside it); with no spot
    /// that far, the candidate farthest from the route (the first of equals). With no
    /// allowed candidate at all (a degenerate arena) it stays where it is.
    pub fn parking_point(
        &self,
        rules: &ParkRules,
        robot: Vec2,
        beetle: Vec2,
        field: usize,
        others: &[Vec2],
    ) -> Vec2 {
        let route = self.route_from(beetle, field);
        let apart = |p: Vec2| others.iter().all(|o| o.dist_plain(p) >= rules.keep_out_cm);
        if self.point_feasible(robot, rules.inset_cm.min(6.0))
            && apart(robot)
            && route_distance(&route, robot) >= rules.stay_cm
        {
            return robot;
        }
        // (blocked, travel distance) of the best spot far enough; the farthest.
        let mut nearest_far: Option<((bool, f64), Vec2)> = None;
        let mut farthest: Option<(f64, Vec2)> = None;
        for p in self.border_spots(rules) {
            // (Clear of the walls by the inset: then also by the smaller clearance.)
            if !self.point_feasible(p, rules.inset_cm) || !apart(p) {
                continue;
            }
            let d = route_distance(&route, p);
            if d >= rules.stay_cm {
                let blocked = self.crosses_wall(robot, p).is_some()
                    || point_segment_distance(beetle, robot, p) < rules.stay_cm;
                let key = (blocked, robot.dist_plain(p));
                if nearest_far.is_none_or(|(k, _)| key < k) {
                    nearest_far = Some((key, p));
                }
            }
            if farthest.is_none_or(|(fd, _)| d > fd) {
                farthest = Some((d, p));
            }
        }
        nearest_far
            .map(|(_, p)| p)
            .or(farthest.map(|(_, p)| p))
            .unwrap_or(robot)
    }

    /// Candidate spots: the rectangle `rules.inset_cm` inside the platform's edge, walked
    /// counter-clockwise from its bottom-left corner every `rules.step_cm` (corners
    /// included). Empty when the platform is narrower than twice the inset.
    fn border_spots(&self, rules: &ParkRules) -> Vec<Vec2> {
        let c = rules.inset_cm;
        let (w, h) = (self.width_cm() - c, self.height_cm() - c);
        if w < c || h < c || rules.step_cm.is_nan() || rules.step_cm <= 0.0 {
            return Vec::new();
        }
        let corners = [
            Vec2::new(c, c),
            Vec2::new(w, c),
            Vec2::new(w, h),
            Vec2::new(c, h),
        ];
        let mut spots = Vec::new();
        for i in 0..4 {
            let (a, b) = (corners[i], corners[(i + 1) % 4]);
            let n = (a.dist_plain(b) / rules.step_cm).ceil().max(1.0) as usize;
            spots.extend((0..n).map(|j| a + (b - a) * (j as f64 / n as f64)));
        }
        spots
    }
}

/// Distance from `p` to the polyline `route`, cm (to its one point when it has one).
fn route_distance(route: &[Vec2], p: Vec2) -> f64 {
    match route {
        [] => f64::INFINITY,
        [only] => only.dist_plain(p),
        _ => route
            .windows(2)
            .map(|s| point_segment_distance(p, s[0], s[1]))
            .fold(f64::INFINITY, f64::min),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_route_follows_the_subgoals_to_the_goal() {
        // arena_v1: area1's sub-goal (30, 67.5) lies in area2, whose (90, 72) lies in
        // area3, whose (96, 22.5) is the goal: 4 points.
        let a = Arena::v1();
        let r = a.route_from(Vec2::new(24.0, 20.0), 0);
        assert_eq!(
            r,
            vec![
                Vec2::new(24.0, 20.0),
                Vec2::new(30.0, 67.5),
                Vec2::new(90.0, 72.0),
                Vec2::new(96.0, 22.5)
            ]
        );
        // From area4 the sub-goal is the goal: 2 points.
        assert_eq!(a.route_from(Vec2::new(100.0, 30.0), 3).len(), 2);
    }

    #[test]
    fn a_robot_far_from_the_route_stays() {
        // Beetle at (24, 20) in area1. A robot at (10, 80): its nearest route point is
        // the vertex (30, 67.5) (it projects before the segment to (90, 72)), at
        // √(20² + 12.5²) = 23.6 ≥ 15: it stays. A robot at (27, 40) lies 22.5 / 47.9 =
        // 0.47 cm from the segment (24, 20)–(30, 67.5) (cross product 6·20 − 47.5·3 over
        // its length √(6² + 47.5²)): it moves to a spot ≥ 15 cm from the route.
        let a = Arena::v1();
        let rules = ParkRules::default();
        let b = Vec2::new(24.0, 20.0);
        let stay = Vec2::new(10.0, 80.0);
        assert_eq!(a.parking_point(&rules, stay, b, 0, &[]), stay);
        let moved = a.parking_point(&rules, Vec2::new(27.0, 40.0), b, 0, &[]);
        assert!(
            route_distance(&a.route_from(b, 0), moved) >= 15.0,
            "{moved:?}"
        );
    }

    #[test]
    fn a_robot_in_the_way_goes_to_the_nearest_clear_spot() {
        // Beetle at (100, 30) in area4: the route is (100, 30)–(96, 22.5). A robot at
        // (100, 40) is 10 cm from it and must move (every straight line from it passes
        // within 15 cm of the beetle, so none is preferred for that). The right side x = 112 runs 8 → 82
        // in 15 steps of 74/15 = 4.93 cm. Spot 6, (112, 37.6), projects before the
        // segment's start: √(12² + 7.6²) = 14.2 < 15, not clear; spot 7, (112, 42.53):
        // √(12² + 12.53²) = 17.35 ≥ 15, the robot √(12² + 2.53²) = 12.26 cm away, the
        // nearest clear spot.
        let a = Arena::v1();
        let rules = ParkRules::default();
        let p = a.parking_point(
            &rules,
            Vec2::new(100.0, 40.0),
            Vec2::new(100.0, 30.0),
            3,
            &[],
        );
        assert_eq!(p, Vec2::new(112.0, 8.0 + 7.0 * (74.0 / 15.0)), "{p:?}");
    }

    #[test]
    fn parking_keeps_clear_of_other_robots_points() {
        // The same case with the other robot's point at that spot, (112, 42.53): spots
        // 8–10 up the side lie 4.9, 9.9 and 14.8 cm from it (< 15); spot 11, (112,
        // 62.27), is 25.30 cm from the robot (√(12² + 22.27²)); down the side spot 2,
        // (112, 17.87), is 16.3 cm from the route (≥ 15; nearest to (96, 22.5)), 24.7
        // cm from the taken point and √(12² + 22.13²) = 25.18 cm from the robot: it
        // wins by 0.12 cm.
        let a = Arena::v1();
        let rules = ParkRules::default();
        let taken = Vec2::new(112.0, 8.0 + 7.0 * (74.0 / 15.0));
        let robot = Vec2::new(100.0, 40.0);
        let p = a.parking_point(&rules, robot, Vec2::new(100.0, 30.0), 3, &[taken]);
        assert!(p.dist_plain(taken) >= 15.0, "{p:?}");
        assert_eq!(p, Vec2::new(112.0, 8.0 + 2.0 * (74.0 / 15.0)), "{p:?}");
    }

    #[test]
    fn a_spot_behind_the_divider_loses_to_one_in_reach() {
        // Robot at (52, 10) in area1, 8.9 cm from the other robot's point (44, 14): it
        // must move. Beetle at (20, 30): route (20, 30)–(30, 67.5)–(90, 72)–(96, 22.5).
        // Bottom spots lie at x = 8 + j · 104/21: (52.57, 8) is 7.4 cm from the divider
        // (< 8), (47.6, 8) … (32.8, 8) are within 15 cm of (44, 14); across the divider
        // (72.38, 8) is 20.5 cm away in a straight line and 27.7 cm from the route's end,
        // but the line crosses the wall; (27.81, 8) is √(24.19² + 2²) = 24.27 cm away
        // and 23.3 cm from the route: it is taken.
        let a = Arena::v1();
        let p = a.parking_point(
            &ParkRules::default(),
            Vec2::new(52.0, 10.0),
            Vec2::new(20.0, 30.0),
            0,
            &[Vec2::new(44.0, 14.0)],
        );
        assert_eq!(p, Vec2::new(8.0 + 4.0 * 104.0 / 21.0, 8.0), "{p:?}");
    }

    #[test]
    fn no_candidate_far_enough_takes_the_farthest_and_none_at_all_stays() {
        // stay_cm 1000: no spot is that far from anything on a 120 × 90 platform, so
        // the spot farthest from the route is taken: with the beetle at (24, 20) in
        // area4 (route (24, 20)–(96, 22.5)), that is on the top side, y = 82.
        let a = Arena::v1();
        let far = ParkRules {
            stay_cm: 1000.0,
            ..ParkRules::default()
        };
        let p = a.parking_point(&far, Vec2::new(50.0, 50.0), Vec2::new(24.0, 20.0), 3, &[]);
        assert_eq!(p.y, 82.0, "{p:?}");
        // An inset wider than half the platform leaves no candidate: it stays.
        let none = ParkRules {
            inset_cm: 60.0,
            stay_cm: 1000.0,
            ..ParkRules::default()
        };
        let here = Vec2::new(50.0, 50.0);
        assert_eq!(
            a.parking_point(&none, here, Vec2::new(24.0, 20.0), 3, &[]),
            here
        );
    }

    #[test]
    fn spots_stay_on_the_platform_and_out_of_restricted_zones() {
        let a = Arena::v1();
        let rules = ParkRules::default();
        for x in [10.0, 50.0, 90.0] {
            for y in [10.0, 45.0, 80.0] {
                let p = a.parking_point(&rules, Vec2::new(x, y), Vec2::new(x + 5.0, y), 0, &[]);
                assert!(a.point_feasible(p, 6.0), "{p:?}");
            }
        }
    }
}
