//! The motion check a live run makes before its first episode (docs/LIVE.md, "The
//! motion check"): each robot in turn drives a few centimetres straight and turns a
//! little on the spot while the others stand, and what the tracker saw is compared
//! with what was commanded. A rig that cannot work is refused here, naming the rig
//! field to fix, instead of an episode in which a robot spins on the spot:
//!
//! | seen | cause | what to fix |
//! | --- | --- | --- |
//! | the robot's marker does not move, another robot's does | markers (or links) swapped | `marker_id` (or `port`/`address`) of the two |
//! | nothing moves | robot off, motors unpowered, marker not on it | the robot; its `marker_id` |
//! | it moves along its heading but turns the wrong way, every robot | a mirrored tracker frame | `tracker.calibration.flip_y` (camera: `homography`) |
//! | the same, one robot of several | its wheels swapped | the robot's motor wiring or firmware |
//! | it moves at an angle to its tracked heading | marker turned on it, or another heading convention | the marker's mounting; the tracker |
//! | it moves far more or less than commanded | a wrong scale | `tracker.calibration.scale_x`/`scale_y` |
//!
//! This module is pure (poses in, findings out); the live world drives the robots
//! (`LiveWorld::check_motion`).

use brids_geom::{Pose, Vec2, wrap_angle};
use serde::Serialize;

/// How far the straight leg drives, cm: a few body lengths' fraction, far above the
/// tracker's noise (millimetres) and short enough for a crowded table.
pub const STRAIGHT_CM: f64 = 5.0;
/// The straight leg's wheel speed, cm/s (a third of the e-puck's top speed).
pub const STRAIGHT_SPEED_CM_S: f64 = 4.0;
/// The turn on the spot, rad (30°).
pub const TURN_RAD: f64 = std::f64::consts::FRAC_PI_6;
/// The turn's wheel speed, cm/s (each wheel, opposite ways).
pub const TURN_WHEEL_CM_S: f64 = 2.0;
/// How long the robots stand before each reading of the tracker, experiment s: long
/// enough for a stop to reach the wheels and a new frame to be captured.
pub const SETTLE_S: f64 = 0.4;
/// A robot that moved less than this fraction of what was commanded did not move.
pub const STILL_FRACTION: f64 = 0.3;
/// Moved more than this many times what was commanded (or less than its inverse,
/// above [`STILL_FRACTION`]): the tracker's scale is wrong.
pub const SCALE_FACTOR: f64 = 2.0;
/// The largest angle between the motion seen and the tracked heading (or its reverse
/// for a backward leg) that is still along it, degrees (tracker noise and the
/// e-puck's wheel mismatch stay far inside it).
pub const OFF_HEADING_DEG: f64 = 45.0;
/// A robot that was not driven and moved more than this, cm, was moved by the one
/// that was (its marker is the driven robot's).
pub const OTHER_MOVED_CM: f64 = 1.5;

/// What the tracker saw while robot `driven` was put through the check.
#[derive(Debug, Clone, PartialEq)]
pub struct Trial {
    /// The robot driven (rig index).
    pub driven: usize,
    /// The straight leg commanded, cm along the heading (negative: backward, when
    /// there was no room ahead); 0 when there was room neither way.
    pub straight_cm: f64,
    /// The turn commanded, rad, counter-clockwise positive.
    pub turn_rad: f64,
    /// Every robot's pose before the straight leg, after it, and after the turn.
    pub before: Vec<Pose>,
    /// After the straight leg.
    pub after_straight: Vec<Pose>,
    /// After the turn.
    pub after_turn: Vec<Pose>,
}

/// One robot's figures (the `motion_check` record of the live log).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RobotMotion {
    /// The robot's id.
    pub robot: u32,
    /// The straight leg commanded, cm (signed along the heading).
    pub commanded_cm: f64,
    /// How far its marker moved, cm.
    pub moved_cm: f64,
    /// The angle from its tracked heading (reversed for a backward leg) to the motion
    /// seen, degrees.
    pub off_heading_deg: f64,
    /// The turn commanded, degrees.
    pub commanded_turn_deg: f64,
    /// The turn seen, degrees.
    pub turned_deg: f64,
}

/// What is wrong with the rig, robot ids as the rig names them.
#[derive(Debug, Clone, PartialEq)]
pub enum Finding {
    /// Driving `robot` moved `seen_on`'s marker and not its own.
    SeenOn {
        /// The robot driven.
        robot: u32,
        /// Its marker.
        marker: u32,
        /// The robot whose marker moved.
        seen_on: u32,
        /// That marker.
        seen_marker: u32,
    },
    /// Nothing moved.
    Still {
        /// The robot.
        robot: u32,
        /// Its marker.
        marker: u32,
        /// How far it moved, cm.
        moved_cm: f64,
    },
    /// It moved far more or less than commanded.
    Scale {
        /// The robot.
        robot: u32,
        /// How far it moved, cm.
        moved_cm: f64,
        /// How far it was sent, cm.
        commanded_cm: f64,
    },
    /// It moved at an angle to its tracked heading.
    OffHeading {
        /// The robot.
        robot: u32,
        /// The angle, degrees.
        off_deg: f64,
    },
    /// It turned the other way (or not at all) while driving along its heading; with
    /// `every_robot`, every robot of the rig did (a mirrored tracker frame).
    TurnsWrong {
        /// The robot.
        robot: u32,
        /// The turn seen, degrees.
        turned_deg: f64,
        /// The turn commanded, degrees.
        commanded_deg: f64,
        /// Every robot of the rig turned the wrong way.
        every_robot: bool,
    },
}

impl std::fmt::Display for Finding {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match *self {
            Finding::SeenOn {
                robot,
                marker,
                seen_on,
                seen_marker,
            } => write!(
                f,
                "driving robot {robot} moved marker {seen_marker} (robot {seen_on}'s), not its own \
                 marker {marker}: the rig's `marker_id` of robots {robot} and {seen_on} are swapped \
                 (or their `port`/`address`)"
            ),
            Finding::Still {
                robot,
                marker,
                moved_cm,
            } => write!(
                f,
                "robot {robot} did not move ({moved_cm:.1} cm of {STRAIGHT_CM} cm commanded): is it \
                 switched on with its motors powered, and is marker {marker} (its `marker_id`) the \
                 one on it?"
            ),
            Finding::Scale {
                robot,
                moved_cm,
                commanded_cm,
            } => write!(
                f,
                "robot {robot} moved {moved_cm:.1} cm where {:.1} cm were commanded: the tracker's \
                 scale is wrong (`tracker.calibration.scale_x`/`scale_y`, cm per tracker unit; a \
                 camera rig: `brids camera calibrate`)",
                commanded_cm.abs()
            ),
            Finding::OffHeading { robot, off_deg } => write!(
                f,
                "robot {robot} moved {off_deg:.0}° off its tracked heading: its marker is mounted \
                 turned (the marker's forward must be the robot's), or the tracker measures heading \
                 from another axis"
            ),
            Finding::TurnsWrong {
                robot,
                turned_deg,
                commanded_deg,
                every_robot: true,
            } => write!(
                f,
                "robot {robot} turned {turned_deg:.0}° where {commanded_deg:.0}° \
                 (counter-clockwise) were commanded, as every robot of the rig did: the tracker's \
                 frame is mirrored (`tracker.calibration.flip_y`; a camera rig: its `homography`)"
            ),
            Finding::TurnsWrong {
                robot,
                turned_deg,
                commanded_deg,
                every_robot: false,
            } => write!(
                f,
                "robot {robot} turned {turned_deg:.0}° where {commanded_deg:.0}° \
                 (counter-clockwise) were commanded, unlike the rig's other robots: its wheels are \
                 swapped (the left motor's command reaches the right wheel: its wiring or firmware)"
            ),
        }
    }
}

/// The check's outcome: every robot's figures and what is wrong (empty: the rig works).
#[derive(Debug, Clone, PartialEq)]
pub struct MotionReport {
    /// Per robot, in rig order.
    pub robots: Vec<RobotMotion>,
    /// What is wrong, every problem found.
    pub findings: Vec<Finding>,
}

/// Judges the trials of a rig whose robots are `ids` with markers `markers` (rig
/// order): one trial per robot, each robot driven once.
pub fn judge(trials: &[Trial], ids: &[u32], markers: &[u32]) -> MotionReport {
    let mut robots = Vec::new();
    let mut findings = Vec::new();
    let mut turns_wrong = Vec::new();
    for t in trials {
        let k = t.driven;
        let motion = figures(t, ids[k]);
        let moved = motion.moved_cm;
        let commanded = t.straight_cm.abs();
        let other = (0..t.before.len())
            .filter(|&j| j != k)
            .find(|&j| moved_cm(t, j) > OTHER_MOVED_CM);
        if commanded > 0.0 && moved < STILL_FRACTION * commanded {
            findings.push(match other {
                Some(j) => Finding::SeenOn {
                    robot: ids[k],
                    marker: markers[k],
                    seen_on: ids[j],
                    seen_marker: markers[j],
                },
                None => Finding::Still {
                    robot: ids[k],
                    marker: markers[k],
                    moved_cm: moved,
                },
            });
        } else if commanded > 0.0 && motion.off_heading_deg.abs() > OFF_HEADING_DEG {
            findings.push(Finding::OffHeading {
                robot: ids[k],
                off_deg: motion.off_heading_deg,
            });
        } else {
            if commanded > 0.0
                && !(commanded / SCALE_FACTOR..=commanded * SCALE_FACTOR).contains(&moved)
            {
                findings.push(Finding::Scale {
                    robot: ids[k],
                    moved_cm: moved,
                    commanded_cm: t.straight_cm,
                });
            }
            // A turn of under a third of what was asked, or the other way, is wrong.
            let asked = motion.commanded_turn_deg;
            if motion.turned_deg * asked.signum() < asked.abs() / 3.0 {
                turns_wrong.push((k, motion.turned_deg, asked));
            }
        }
        robots.push(motion);
    }
    let every_robot = turns_wrong.len() == trials.len();
    findings.extend(
        turns_wrong
            .into_iter()
            .map(|(k, turned_deg, commanded_deg)| Finding::TurnsWrong {
                robot: ids[k],
                turned_deg,
                commanded_deg,
                every_robot,
            }),
    );
    MotionReport { robots, findings }
}

/// How far robot `j`'s marker moved during the trial's straight leg, cm.
fn moved_cm(t: &Trial, j: usize) -> f64 {
    t.after_straight[j].pos.dist_plain(t.before[j].pos)
}

/// The driven robot's figures.
fn figures(t: &Trial, id: u32) -> RobotMotion {
    let k = t.driven;
    let (p0, p1, p2) = (t.before[k], t.after_straight[k], t.after_turn[k]);
    let d: Vec2 = p1.pos - p0.pos;
    // The direction the leg should have taken: the heading, reversed when backward.
    let expected = if t.straight_cm < 0.0 {
        p0.heading_rad + std::f64::consts::PI
    } else {
        p0.heading_rad
    };
    let off = if d.norm() > 0.0 {
        wrap_angle(d.angle() - expected).to_degrees()
    } else {
        0.0
    };
    RobotMotion {
        robot: id,
        commanded_cm: t.straight_cm,
        moved_cm: d.norm(),
        off_heading_deg: off,
        commanded_turn_deg: t.turn_rad.to_degrees(),
        turned_deg: wrap_angle(p2.heading_rad - p1.heading_rad).to_degrees(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const IDS: [u32; 2] = [1, 2];
    const MARKERS: [u32; 2] = [11, 12];

    fn pose(x: f64, y: f64, heading_deg: f64) -> Pose {
        Pose {
            pos: Vec2::new(x, y),
            heading_rad: heading_deg.to_radians(),
        }
    }

    /// Robot `driven` of two (robot 0 at (20, 20) facing +x, robot 1 at (60, 20)
    /// facing +y) is sent 5 cm forward and 30° counter-clockwise; `straight` and
    /// `turn` say where each robot is after each leg.
    fn trial(
        driven: usize,
        straight: impl Fn(usize, Pose) -> Pose,
        turn: impl Fn(usize, Pose) -> Pose,
    ) -> Trial {
        let before = vec![pose(20.0, 20.0, 0.0), pose(60.0, 20.0, 90.0)];
        let after_straight: Vec<Pose> = (0..2).map(|j| straight(j, before[j])).collect();
        let after_turn = (0..2).map(|j| turn(j, after_straight[j])).collect();
        Trial {
            driven,
            straight_cm: STRAIGHT_CM,
            turn_rad: TURN_RAD,
            before,
            after_straight,
            after_turn,
        }
    }

    /// The driven robot moves `cm` along `dir_deg` from its heading (others stand).
    fn moves(driven: usize, cm: f64, dir_deg: f64) -> impl Fn(usize, Pose) -> Pose {
        move |j, p: Pose| {
            if j != driven {
                return p;
            }
            let step = Vec2::from_angle(p.heading_rad + dir_deg.to_radians()) * cm;
            Pose {
                pos: p.pos + step,
                ..p
            }
        }
    }

    /// The driven robot turns by `deg` (others stand).
    fn turns(driven: usize, deg: f64) -> impl Fn(usize, Pose) -> Pose {
        move |j, p: Pose| {
            if j != driven {
                return p;
            }
            Pose {
                heading_rad: p.heading_rad + deg.to_radians(),
                ..p
            }
        }
    }

    fn check(trials: &[Trial]) -> MotionReport {
        judge(trials, &IDS, &MARKERS)
    }

    #[test]
    fn a_rig_that_moves_as_commanded_passes_with_its_figures() {
        // Robot 0 drives 4.8 cm at 5° off its heading and turns 28°; robot 1 the same.
        let r = check(&[
            trial(0, moves(0, 4.8, 5.0), turns(0, 28.0)),
            trial(1, moves(1, 4.8, 5.0), turns(1, 28.0)),
        ]);
        assert_eq!(r.findings, vec![]);
        let m = &r.robots[1];
        assert_eq!(m.robot, 2);
        assert!((m.moved_cm - 4.8).abs() < 1e-9);
        assert!((m.off_heading_deg - 5.0).abs() < 1e-9);
        assert!((m.turned_deg - 28.0).abs() < 1e-9);
        assert!((m.commanded_turn_deg - 30.0).abs() < 1e-9);
    }

    #[test]
    fn a_backward_leg_is_judged_against_the_reversed_heading() {
        // straight_cm −5: moving 5 cm at 180° from the heading is along the leg.
        let mut t = trial(0, moves(0, 5.0, 180.0), turns(0, 30.0));
        t.straight_cm = -STRAIGHT_CM;
        let r = check(&[t]);
        assert_eq!(r.findings, vec![]);
        assert!(r.robots[0].off_heading_deg.abs() < 1e-9);
    }

    #[test]
    fn every_robot_turning_the_wrong_way_is_a_mirrored_frame() {
        // A mirror (y → −y) keeps motion along the heading but flips every turn.
        let r = check(&[
            trial(0, moves(0, 5.0, 0.0), turns(0, -30.0)),
            trial(1, moves(1, 5.0, 0.0), turns(1, -30.0)),
        ]);
        assert_eq!(r.findings.len(), 2);
        assert!(matches!(
            r.findings[0],
            Finding::TurnsWrong {
                robot: 1,
                every_robot: true,
                ..
            }
        ));
        assert!(
            r.findings[0]
                .to_string()
                .contains("tracker.calibration.flip_y")
        );
    }

    #[test]
    fn one_robot_of_two_turning_the_wrong_way_has_its_wheels_swapped() {
        let r = check(&[
            trial(0, moves(0, 5.0, 0.0), turns(0, 30.0)),
            trial(1, moves(1, 5.0, 0.0), turns(1, -30.0)),
        ]);
        assert_eq!(r.findings.len(), 1);
        let Finding::TurnsWrong {
            robot,
            turned_deg,
            every_robot,
            ..
        } = r.findings[0]
        else {
            panic!("{:?}", r.findings)
        };
        assert_eq!((robot, every_robot), (2, false));
        assert!((turned_deg + 30.0).abs() < 1e-9);
        assert!(r.findings[0].to_string().contains("wheels are swapped"));
    }

    #[test]
    fn a_turn_of_under_a_third_of_the_asked_is_wrong_too() {
        // 9° of 30° asked: 9 < 30 / 3 = 10.
        let r = check(&[trial(0, moves(0, 5.0, 0.0), turns(0, 9.0))]);
        assert!(matches!(
            r.findings[..],
            [Finding::TurnsWrong { robot: 1, .. }]
        ));
        // 11° passes.
        let r = check(&[trial(0, moves(0, 5.0, 0.0), turns(0, 11.0))]);
        assert_eq!(r.findings, vec![]);
    }

    #[test]
    fn the_driven_robots_motion_on_another_marker_is_swapped_markers() {
        // Robot 1 (index 0) is driven; the marker that moves 5 cm is robot 2's.
        let r = check(&[trial(0, moves(1, 5.0, 0.0), turns(1, 30.0))]);
        assert_eq!(
            r.findings,
            vec![Finding::SeenOn {
                robot: 1,
                marker: 11,
                seen_on: 2,
                seen_marker: 12
            }]
        );
        assert!(
            r.findings[0]
                .to_string()
                .contains("`marker_id` of robots 1 and 2")
        );
    }

    #[test]
    fn a_robot_that_does_not_move_is_named_with_its_marker() {
        // 1.4 cm of 5: 1.4 < 0.3 · 5 = 1.5.
        let r = check(&[trial(0, moves(0, 1.4, 0.0), turns(0, 0.0))]);
        assert!(matches!(
            r.findings[..],
            [Finding::Still {
                robot: 1,
                marker: 11,
                ..
            }]
        ));
    }

    #[test]
    fn motion_across_the_heading_is_a_turned_marker() {
        // Drives 5 cm at 90° to the tracked heading (a marker glued on sideways).
        let r = check(&[trial(0, moves(0, 5.0, 90.0), turns(0, 30.0))]);
        let [Finding::OffHeading { robot: 1, off_deg }] = r.findings[..] else {
            panic!("{:?}", r.findings)
        };
        assert!((off_deg - 90.0).abs() < 1e-9);
        // 40° off is within the 45° allowed.
        let r = check(&[trial(0, moves(0, 5.0, 40.0), turns(0, 30.0))]);
        assert_eq!(r.findings, vec![]);
    }

    #[test]
    fn moving_far_more_than_commanded_is_a_wrong_scale() {
        // 12 cm for 5: 12 > 2 · 5; 2.4 cm (above the still 1.5) < 5 / 2.
        for cm in [12.0, 2.4] {
            let r = check(&[trial(0, moves(0, cm, 0.0), turns(0, 30.0))]);
            assert!(
                matches!(r.findings[..], [Finding::Scale { robot: 1, .. }]),
                "{cm}: {:?}",
                r.findings
            );
        }
    }
}
