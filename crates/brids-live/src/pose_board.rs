//! The latest good pose of each robot and of the beetle, keyed by the rig's marker
//! ids: what the safety rules and the host loop read each control period.
//! Poor and lost poses are counted but never replace a good one (a robot must not
//! be steered, or judged safe, on a guess).
//!
//! Poses are judged by their capture time ([`Received::captured`]), not their arrival:
//! a pose older than the one a slot holds does not replace it, and after
//! [`PoseBoard::require_after`] (the placement of a beetle was confirmed) a pose
//! captured before that instant is set aside (counted in
//! [`PoseBoard::before_placement`]), so an episode never starts, or is judged, on the
//! last episode's world (docs/LIVE.md, "Pose freshness").

use crate::pose_source::Received;
use crate::safety::{BeetleView, RobotView};
use crate::{Pose, Quality};
use std::time::Instant;

/// One tracked body's latest good pose and when it was captured.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
struct Slot {
    pose: Option<Pose>,
    captured: Option<Instant>,
}

/// The board for one rig: robots in rig order, then the beetle.
#[derive(Debug, Clone)]
pub struct PoseBoard {
    robot_markers: Vec<(u32, u32)>,
    beetle_marker: u32,
    robots: Vec<Slot>,
    beetle: Slot,
    /// Poses captured before this instant are set aside.
    not_before: Option<Instant>,
    /// Poses of markers the rig does not know (another fiducial on the table).
    pub unknown_markers: u64,
    /// Poses not good enough to use.
    pub untrusted: u64,
    /// Good poses captured before the placement was confirmed, set aside.
    pub before_placement: u64,
    /// Good poses captured before the one their slot holds (delivered out of order).
    pub older: u64,
}

impl PoseBoard {
    /// A board for robots `(robot id, marker id)` in rig order and the beetle's marker.
    pub fn new(robot_markers: Vec<(u32, u32)>, beetle_marker: u32) -> Self {
        let robots = vec![Slot::default(); robot_markers.len()];
        Self {
            robot_markers,
            beetle_marker,
            robots,
            beetle: Slot::default(),
            not_before: None,
            unknown_markers: 0,
            untrusted: 0,
            before_placement: 0,
            older: 0,
        }
    }

    /// From now on only poses captured at or after `t` count (a placement confirmed
    /// at `t`); what the board holds from before `t` is forgotten.
    pub fn require_after(&mut self, t: Instant) {
        self.not_before = Some(t);
        for slot in self
            .robots
            .iter_mut()
            .chain(std::iter::once(&mut self.beetle))
        {
            if slot.captured.is_some_and(|c| c < t) {
                *slot = Slot::default();
            }
        }
    }

    /// Takes in poses, in arrival order.
    pub fn update(&mut self, received: &[Received]) {
        for r in received {
            let slot = if r.pose.marker_id == self.beetle_marker {
                Some(&mut self.beetle)
            } else {
                self.robot_markers
                    .iter()
                    .position(|&(_, m)| m == r.pose.marker_id)
                    .map(|k| &mut self.robots[k])
            };
            match (slot, r.pose.quality) {
                (None, _) => self.unknown_markers += 1,
                (Some(_), Quality::Poor | Quality::Lost) => self.untrusted += 1,
                (Some(_), Quality::Good) if self.not_before.is_some_and(|t| r.captured < t) => {
                    self.before_placement += 1;
                }
                (Some(slot), Quality::Good) if slot.captured.is_some_and(|c| r.captured < c) => {
                    self.older += 1;
                }
                (Some(slot), Quality::Good) => {
                    *slot = Slot {
                        pose: Some(r.pose),
                        captured: Some(r.captured),
                    };
                }
            }
        }
    }

    /// The capture time of the newest good pose the board holds, of any robot or the
    /// beetle (`None` before the first): a later value means a new frame came.
    pub fn newest_capture(&self) -> Option<Instant> {
        (self.robots.iter().chain(std::iter::once(&self.beetle)))
            .filter_map(|s| s.captured)
            .max()
    }

    /// The latest good pose of robot `index` (rig order).
    pub fn robot(&self, index: usize) -> Option<Pose> {
        self.robots.get(index).and_then(|s| s.pose)
    }

    /// The latest good pose of the beetle.
    pub fn beetle(&self) -> Option<Pose> {
        self.beetle.pose
    }

    /// What has no good pose yet, in words, robots by id ("robot 2", "the beetle");
    /// empty when everything has one.
    pub fn missing(&self) -> Vec<String> {
        let robots = self.robots.iter().zip(&self.robot_markers);
        robots
            .filter(|(s, _)| s.pose.is_none())
            .map(|(_, &(id, marker))| format!("robot {id} (marker {marker})"))
            .chain(
                self.beetle
                    .pose
                    .is_none()
                    .then(|| format!("the beetle (marker {})", self.beetle_marker)),
            )
            .collect()
    }

    /// What the safety rules see, times in seconds since `epoch` (a pose's capture);
    /// `last_reply` gives each robot's last answer (from its driver's health).
    pub fn views(
        &self,
        epoch: Instant,
        last_reply: &[Option<Instant>],
    ) -> (Vec<RobotView>, BeetleView) {
        let secs = |t: Option<Instant>| t.map(|t| t.saturating_duration_since(epoch).as_secs_f64());
        let at = |p: Option<Pose>| p.map(|p| p.position());
        let robots = self
            .robots
            .iter()
            .zip(&self.robot_markers)
            .enumerate()
            .map(|(k, (slot, &(id, _)))| RobotView {
                id,
                last_pose_s: secs(slot.captured),
                position: at(slot.pose),
                last_reply_s: secs(last_reply.get(k).copied().flatten()),
            })
            .collect();
        let beetle = BeetleView {
            last_pose_s: secs(self.beetle.captured),
            position: at(self.beetle.pose),
        };
        (robots, beetle)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use brids_geom::Vec2;
    use std::time::Duration;

    fn received(marker_id: u32, x_cm: f64, quality: Quality, arrived: Instant) -> Received {
        let pose = Pose {
            t_s: 0.0,
            marker_id,
            x_cm,
            y_cm: 5.0,
            heading_rad: 0.0,
            quality,
        };
        Received::at_arrival(pose, arrived)
    }

    #[test]
    fn good_poses_land_in_their_slots_and_others_are_counted() {
        let epoch = Instant::now();
        let t1 = epoch + Duration::from_millis(100);
        let t2 = epoch + Duration::from_millis(250);
        let mut b = PoseBoard::new(vec![(1, 11), (2, 12)], 0);
        b.update(&[
            received(11, 10.0, Quality::Good, t1),
            received(0, 50.0, Quality::Good, t1),
            received(11, 99.0, Quality::Poor, t2),
            received(7, 1.0, Quality::Good, t2),
            received(12, 30.0, Quality::Lost, t2),
        ]);
        assert_eq!(
            b.robot(0).unwrap().x_cm,
            10.0,
            "the poor pose did not replace the good one"
        );
        assert_eq!(b.robot(1), None);
        assert_eq!(b.beetle().unwrap().x_cm, 50.0);
        assert_eq!((b.unknown_markers, b.untrusted), (1, 2));
        let (robots, beetle) = b.views(epoch, &[Some(t2), None]);
        assert_eq!(robots[0].id, 1);
        assert!((robots[0].last_pose_s.unwrap() - 0.1).abs() < 1e-9);
        assert!((robots[0].last_reply_s.unwrap() - 0.25).abs() < 1e-9);
        assert_eq!(robots[0].position, Some(Vec2::new(10.0, 5.0)));
        assert_eq!(
            (robots[1].id, robots[1].last_pose_s, robots[1].last_reply_s),
            (2, None, None)
        );
        assert_eq!(beetle.position, Some(Vec2::new(50.0, 5.0)));
    }

    fn captured_at(marker_id: u32, x_cm: f64, arrived: Instant, captured: Instant) -> Received {
        Received {
            captured,
            ..received(marker_id, x_cm, Quality::Good, arrived)
        }
    }

    #[test]
    fn after_a_placement_only_poses_captured_since_count_and_age_is_by_capture() {
        let epoch = Instant::now();
        let ms = |m: u64| epoch + Duration::from_millis(m);
        let mut b = PoseBoard::new(vec![(1, 11)], 0);
        b.update(&[captured_at(11, 10.0, ms(100), ms(100))]);
        b.update(&[captured_at(0, 50.0, ms(100), ms(100))]);
        // The placement is confirmed at 200 ms: what the board held is forgotten.
        b.require_after(ms(200));
        assert_eq!(
            b.missing(),
            ["robot 1 (marker 11)", "the beetle (marker 0)"]
        );
        // A beetle pose captured at 150 ms arriving at 300 ms (a late frame of the last
        // episode's world) is set aside; one captured at 250 ms is taken.
        b.update(&[
            captured_at(0, 60.0, ms(300), ms(150)),
            captured_at(11, 20.0, ms(300), ms(250)),
        ]);
        assert_eq!(b.beetle(), None);
        assert_eq!(b.robot(0).unwrap().x_cm, 20.0);
        assert_eq!(b.missing(), ["the beetle (marker 0)"]);
        assert_eq!(b.before_placement, 1);
        b.update(&[captured_at(0, 70.0, ms(320), ms(310))]);
        assert!(b.missing().is_empty());
        // An older capture delivered after a newer one does not replace it.
        b.update(&[captured_at(11, 30.0, ms(400), ms(240))]);
        assert_eq!((b.robot(0).unwrap().x_cm, b.older), (20.0, 1));
        // The rules see capture times: the robot's pose is 250 ms after the epoch
        // although it arrived at 300 ms.
        let (robots, beetle) = b.views(epoch, &[None]);
        assert!((robots[0].last_pose_s.unwrap() - 0.25).abs() < 1e-9);
        assert!((beetle.last_pose_s.unwrap() - 0.31).abs() < 1e-9);
    }

    #[test]
    fn the_newest_capture_moves_only_with_a_newer_good_pose() {
        let epoch = Instant::now();
        let ms = |m: u64| epoch + Duration::from_millis(m);
        let mut b = PoseBoard::new(vec![(1, 11), (2, 12)], 0);
        assert_eq!(b.newest_capture(), None);
        b.update(&[captured_at(11, 10.0, ms(100), ms(90))]);
        b.update(&[captured_at(0, 50.0, ms(110), ms(120))]);
        // The newest of robot 1's 90 ms and the beetle's 120 ms.
        assert_eq!(b.newest_capture(), Some(ms(120)));
        // An older capture (robot 2 at 100 ms) and a poor pose do not move it.
        b.update(&[captured_at(12, 20.0, ms(130), ms(100))]);
        b.update(&[Received {
            captured: ms(200),
            ..received(11, 30.0, Quality::Poor, ms(200))
        }]);
        assert_eq!(b.newest_capture(), Some(ms(120)));
        b.update(&[captured_at(12, 21.0, ms(140), ms(133))]);
        assert_eq!(b.newest_capture(), Some(ms(133)));
    }
}
