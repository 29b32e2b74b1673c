//! Wheel commands for real e-pucks from the simulator's own controller
//! (`brids_sim::controller`, shared, not copied): the host closes the loop on tracked
//! poses, asks the controller for wheel speeds in cm/s and sends them in motor steps/s.

use brids_geom::{Pose, Vec2, wrap_angle_near};
use brids_sim::RobotConfig;
use brids_sim::controller::{drive_toward, turn_toward};

/// Motor steps per centimetre of wheel travel on an e-puck: 1000 steps per wheel turn,
/// wheels 41 mm across, so 1000 / (π · 4.1) ≈ 77.64.
pub const EPUCK_STEPS_PER_CM: f64 = 1000.0 / (std::f64::consts::PI * 4.1);

/// Wheel speeds, steps/s (left, right), that drive a robot at `pose` toward `aim`;
/// `final_goal` slows it down near the point, as in the simulator.
pub fn drive_steps_s(pose: &Pose, aim: Vec2, final_goal: bool, cfg: &RobotConfig) -> (f64, f64) {
    let (l, r) = drive_toward(pose, pose.forward(), aim, final_goal, cfg);
    (l * EPUCK_STEPS_PER_CM, r * EPUCK_STEPS_PER_CM)
}

/// Wheel speeds, steps/s, that turn a robot at `pose` on the spot to face `toward`
/// (aiming the pump at the beetle).
pub fn aim_steps_s(pose: &Pose, toward: Vec2, cfg: &RobotConfig) -> (f64, f64) {
    let err = wrap_angle_near((toward - pose.pos).angle() - pose.heading_rad);
    let (l, r) = turn_toward(err, cfg);
    (l * EPUCK_STEPS_PER_CM, r * EPUCK_STEPS_PER_CM)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: (f64, f64), b: (f64, f64)) -> bool {
        (a.0 - b.0).abs() < 1e-6 && (a.1 - b.1).abs() < 1e-6
    }

    const ORIGIN: Pose = Pose {
        pos: Vec2 { x: 0.0, y: 0.0 },
        heading_rad: 0.0,
    };

    #[test]
    fn straight_ahead_is_cruise_speed_in_steps() {
        let cfg = RobotConfig::default();
        // Aim dead ahead, far: both wheels at cruise 8 cm/s = 8 · 77.6365 = 621.09 steps/s.
        let s = drive_steps_s(&ORIGIN, Vec2::new(100.0, 0.0), false, &cfg);
        assert!(
            close(s, (8.0 * EPUCK_STEPS_PER_CM, 8.0 * EPUCK_STEPS_PER_CM)),
            "{s:?}"
        );
        assert!((8.0 * EPUCK_STEPS_PER_CM - 621.09).abs() < 0.01);
    }

    #[test]
    fn a_point_to_the_left_turns_on_the_spot_and_one_behind_is_reached_in_reverse() {
        let cfg = RobotConfig::default();
        // 90° > 60°: turn in place at ω = min(4 · π/2, 8 / 2.65) = 3.0189 rad/s, so the
        // wheels run at ∓ω · 2.65 = ∓8 cm/s.
        let s = drive_steps_s(&ORIGIN, Vec2::new(0.0, 100.0), false, &cfg);
        let w = 8.0 * EPUCK_STEPS_PER_CM;
        assert!(close(s, (-w, w)), "{s:?}");
        // Behind: reverse at cruise speed, no turn.
        let s = drive_steps_s(&ORIGIN, Vec2::new(-100.0, 0.0), false, &cfg);
        assert!(close(s, (-w, -w)), "{s:?}");
        // Aiming at a point on the right turns clockwise.
        let (l, r) = aim_steps_s(&ORIGIN, Vec2::new(0.0, -10.0), &cfg);
        assert!(l > 0.0 && r < 0.0 && (l + r).abs() < 1e-9);
    }
}
