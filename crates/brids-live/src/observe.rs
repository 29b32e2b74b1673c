//! What a live world tells the agents, built from tracked poses with brids-env's own
//! rules (never re-implemented here): the snapshot (fields by `Arena::field_after`,
//! sub-goals), the observation (feasibility by `ActionRules::mask`), where each chosen
//! action sends its robot (`ActionRules::replacement` for an infeasible point) and
//! whether the beetle's position ends the episode (`Arena::termination`).

use crate::LiveError;
use crate::pose_board::PoseBoard;
use brids_env::{ActionRules, Arena, BeetleObs, Observation, ParkRules, Snapshot, Status};
use brids_geom::{ActionSet, Pose, Vec2};

/// The latest good poses of the first `robots` robots (rig order) and of the beetle,
/// in arena terms; a robot or beetle without one is an error naming it.
pub fn tracked_poses(board: &PoseBoard, robots: usize) -> Result<(Vec<Pose>, Pose), LiveError> {
    let pose = |p: crate::Pose| p.arena_pose();
    let not_seen = |what: String| LiveError::NotTracked { what };
    let beetle = board
        .beetle()
        .map(pose)
        .ok_or_else(|| not_seen("the beetle".into()))?;
    let robots = (0..robots)
        .map(|k| {
            board
                .robot(k)
                .map(pose)
                .ok_or_else(|| not_seen(format!("robot {k}")))
        })
        .collect::<Result<Vec<_>, _>>()?;
    Ok((robots, beetle))
}

/// The rules a live world observes by.
#[derive(Debug, Clone)]
pub struct Observer {
    arena: Arena,
    rules: ActionRules,
    actions: ActionSet,
}

/// Where one robot is sent for one iteration.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Target {
    /// The point, cm.
    pub point: Vec2,
    /// The chosen action's point was infeasible and was replaced.
    pub clamped: bool,
}

impl Observer {
    /// An observer for an arena, its action rules and the action set.
    pub fn new(arena: Arena, rules: ActionRules, actions: ActionSet) -> Self {
        Self {
            arena,
            rules,
            actions,
        }
    }

    /// The action set.
    pub fn actions(&self) -> &ActionSet {
        &self.actions
    }

    /// The arena.
    pub fn arena(&self) -> &Arena {
        &self.arena
    }

    /// Everything's pose from the board's latest good poses; `previous_field` is the
    /// beetle's field at the last iteration boundary (None at an episode's start).
    /// A robot or beetle without a good pose is an error naming it.
    pub fn snapshot(
        &self,
        board: &PoseBoard,
        robots: usize,
        time_s: f64,
        previous_field: Option<usize>,
    ) -> Result<Snapshot, LiveError> {
        let (robots, beetle) = tracked_poses(board, robots)?;
        let field = match previous_field {
            Some(previous) => self.arena.field_after(beetle.pos, previous),
            None => self.arena.start_field(beetle.pos),
        };
        Ok(Snapshot {
            time_s,
            beetles: vec![BeetleObs {
                pose: beetle,
                field,
                subgoal: self.arena.subgoal(field),
            }],
            robots,
        })
    }

    /// The observation at an iteration's start: the snapshot and, for every robot, the
    /// static mask around the target beetle.
    pub fn observation(&self, now: Snapshot, iteration: u32) -> Observation {
        let mask = now
            .target()
            .map(|b| self.rules.mask(&self.arena, &self.actions, &b.pose))
            .unwrap_or_else(|| vec![false; self.actions.len()]);
        let feasible = vec![mask; now.robots.len()];
        Observation {
            now,
            feasible,
            iteration,
        }
    }

    /// Where each robot goes for `actions` around a beetle at `beetle`.
    pub fn targets(&self, beetle: &Pose, actions: &[usize]) -> Result<Vec<Target>, LiveError> {
        actions
            .iter()
            .enumerate()
            .map(|(k, &a)| {
                if a >= self.actions.len() {
                    return Err(LiveError::BadAction {
                        robot: k,
                        action: a,
                        actions: self.actions.len(),
                    });
                }
                let p = self.actions.point(beetle, a);
                Ok(if self.rules.allows(&self.arena, beetle, p) {
                    Target {
                        point: p,
                        clamped: false,
                    }
                } else {
                    Target {
                        point: self
                            .rules
                            .replacement(&self.arena, &self.actions, beetle, p),
                        clamped: true,
                    }
                })
            })
            .collect()
    }

    /// [`Observer::targets`] with the opt-in Hold ([`brids_env::Choice::Hold`], index
    /// = the action count): a holding robot's target is where it stands (`robots[k]`).
    pub fn targets_with_hold(
        &self,
        beetle: &Pose,
        robots: &[Pose],
        actions: &[usize],
    ) -> Result<Vec<Target>, LiveError> {
        self.targets_with_park(beetle, robots, actions, None)
    }

    /// [`Observer::targets_with_hold`] where, with `park` = (rules, the beetle's field),
    /// a holding robot's target is its parking spot instead
    /// ([`brids_env::Arena::parking_point`], clear of the earlier robots' targets), as the
    /// simulator computes it.
    pub fn targets_with_park(
        &self,
        beetle: &Pose,
        robots: &[Pose],
        actions: &[usize],
        park: Option<(&ParkRules, usize)>,
    ) -> Result<Vec<Target>, LiveError> {
        let hold = brids_env::Choice::hold_index(&self.actions);
        // Points for every robot (a holder's placeholder 0), then holders' own targets.
        let points: Vec<usize> = actions
            .iter()
            .map(|&a| if a == hold { 0 } else { a })
            .collect();
        let mut targets = self.targets(beetle, &points)?;
        for k in 0..targets.len() {
            let (Some(&a), Some(r)) = (actions.get(k), robots.get(k)) else {
                continue;
            };
            if a != hold {
                continue;
            }
            let here = r.pos;
            let point = match park {
                None => here,
                Some((rules, field)) => {
                    let earlier: Vec<Vec2> = targets[..k].iter().map(|t| t.point).collect();
                    self.arena
                        .parking_point(rules, here, beetle.pos, field, &earlier)
                }
            };
            targets[k] = Target {
                point,
                clamped: false,
            };
        }
        Ok(targets)
    }

    /// Whether the beetle at `p` ends the episode (success, restricted zone, off the
    /// platform); iteration and time caps are the world's to add.
    pub fn status(&self, p: Vec2) -> Status {
        self.arena
            .termination(p)
            .map_or(Status::Running, Status::Terminated)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::pose_source::Received;
    use crate::{Pose as Tracked, Quality};
    use brids_env::Termination;
    use std::time::Instant;

    fn board(beetle: Option<(f64, f64)>, robots: &[(f64, f64)]) -> PoseBoard {
        let markers = (0..robots.len() as u32).map(|k| (k + 1, k + 1)).collect();
        let mut b = PoseBoard::new(markers, 0);
        let now = Instant::now();
        let at = |id: u32, (x, y): (f64, f64)| Received {
            pose: Tracked {
                t_s: 0.0,
                marker_id: id,
                x_cm: x,
                y_cm: y,
                heading_rad: 0.0,
                quality: Quality::Good,
            },
            arrived: now,
            captured: now,
        };
        let mut r: Vec<_> = robots
            .iter()
            .enumerate()
            .map(|(k, &p)| at(k as u32 + 1, p))
            .collect();
        r.extend(beetle.map(|p| at(0, p)));
        b.update(&r);
        b
    }

    fn observer() -> Observer {
        Observer::new(Arena::v1(), ActionRules::default(), ActionSet::paper24())
    }

    #[test]
    fn the_snapshot_uses_the_arenas_fields_and_subgoals() {
        let o = observer();
        let arena = Arena::v1();
        let b = board(Some((20.0, 20.0)), &[(40.0, 20.0), (20.0, 40.0)]);
        let s = o.snapshot(&b, 2, 1.5, None).unwrap();
        let field = arena.start_field(Vec2::new(20.0, 20.0));
        assert_eq!(s.beetles[0].field, field);
        assert_eq!(s.beetles[0].subgoal, arena.subgoal(field));
        assert_eq!(s.robots[1].pos, Vec2::new(20.0, 40.0));
        let obs = o.observation(s, 3);
        assert_eq!(obs.iteration, 3);
        assert_eq!(obs.feasible.len(), 2);
        let beetle = Pose {
            pos: Vec2::new(20.0, 20.0),
            heading_rad: 0.0,
        };
        assert_eq!(
            obs.feasible[0],
            ActionRules::default().mask(&arena, &ActionSet::paper24(), &beetle)
        );
    }

    #[test]
    fn an_untracked_robot_or_beetle_is_an_error_naming_it() {
        let o = observer();
        let err = o
            .snapshot(&board(None, &[(40.0, 20.0)]), 1, 0.0, None)
            .unwrap_err();
        assert_eq!(err.to_string(), "the beetle has no good pose");
        let err = o
            .snapshot(&board(Some((20.0, 20.0)), &[(40.0, 20.0)]), 2, 0.0, None)
            .unwrap_err();
        assert_eq!(err.to_string(), "robot 1 has no good pose");
    }

    #[test]
    fn a_holding_robots_target_is_where_it_stands() {
        let o = observer();
        let beetle = Pose {
            pos: Vec2::new(50.0, 40.0),
            heading_rad: 0.0,
        };
        let robots = [Pose::new(10.0, 10.0, 0.0), Pose::new(20.0, 70.0, 1.0)];
        // 24 actions: index 24 is Hold. Robot 0 goes to point 1, robot 1 holds.
        let t = o.targets_with_hold(&beetle, &robots, &[1, 24]).unwrap();
        assert_eq!(t[0].point, o.targets(&beetle, &[1]).unwrap()[0].point);
        assert_eq!(t[1].point, Vec2::new(20.0, 70.0));
        assert!(!t[1].clamped);
        assert!(o.targets_with_hold(&beetle, &robots, &[1, 25]).is_err());
    }

    #[test]
    fn targets_replace_infeasible_points_and_refuse_unknown_actions() {
        let o = observer();
        let arena = Arena::v1();
        let rules = ActionRules::default();
        // A beetle in the bottom-left corner: some action points fall off the platform.
        let beetle = Pose {
            pos: Vec2::new(8.0, 8.0),
            heading_rad: 0.0,
        };
        let all: Vec<usize> = (0..o.actions().len()).collect();
        let targets = o.targets(&beetle, &all).unwrap();
        assert!(targets.iter().any(|t| t.clamped) && targets.iter().any(|t| !t.clamped));
        for (a, t) in targets.iter().enumerate() {
            let p = ActionSet::paper24().point(&beetle, a);
            assert_eq!(t.clamped, !rules.allows(&arena, &beetle, p));
            // Some points are allowed, so a replacement is the nearest allowed one.
            assert!(rules.allows(&arena, &beetle, t.point), "{a}");
        }
        let err = o.targets(&beetle, &[0, 99]).unwrap_err().to_string();
        assert_eq!(err, "robot 1 chose action 99 of 24");
    }

    #[test]
    fn the_goal_ends_the_episode() {
        let o = observer();
        let goal = Arena::v1().goal_center();
        assert_eq!(o.status(goal), Status::Terminated(Termination::Success));
        assert_eq!(o.status(Vec2::new(20.0, 20.0)), Status::Running);
    }
}
