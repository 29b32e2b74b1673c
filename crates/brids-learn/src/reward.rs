//! Rewards from the beetle's reaction (docs/PAPER.md §5 eqs. 2–3, §6).

use crate::error::LearnError;
use brids_geom::Vec2;

/// Euclidean distance, cm, as √(dx² + dy²): `hypot`'s overflow care is not needed at
/// arena scale and costs twice as much in the per-step hot path.
fn dist(a: Vec2, b: Vec2) -> f64 {
    (a - b).norm_sq().sqrt()
}

/// d (eq. 2): how much closer the beetle got to its sub-goal between t_s and t_e, cm.
/// Positive when it approached the goal.
pub fn goal_progress_cm(beetle_ts: Vec2, beetle_te: Vec2, subgoal: Vec2) -> f64 {
    dist(beetle_ts, subgoal) - dist(beetle_te, subgoal)
}

/// e (eq. 3): how much closer beetle and robot got between t_s and t_e, cm. Positive
/// when the beetle approached the robot (it followed the odor).
pub fn robot_approach_cm(beetle_ts: Vec2, robot_ts: Vec2, beetle_te: Vec2, robot_te: Vec2) -> f64 {
    dist(beetle_ts, robot_ts) - dist(beetle_te, robot_te)
}

/// A reward and whether the model had a rule for the reaction.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Rewarded {
    /// ρ, in [−1, 1] for the built-in models.
    pub reward: f64,
    /// False when no rule of the model applied (the fuzzy model: no rule fired, ρ = 0 or
    /// the output's DEFAULT).
    pub fired: bool,
}

/// Turns a reaction (d, e) into a reward ρ. Implement it to plug in your own reward; hand
/// it to [`crate::Team::with_models`]. `&mut self` lets a model keep scratch buffers
/// (the fuzzy evaluator does); one model serves every robot of a team, called once per
/// robot and iteration, in robot index order.
pub trait RewardModel: Send {
    /// A short name for records (`fuzzy`, `simple`).
    fn name(&self) -> &str;
    /// ρ for beetle progress `d_cm` (eq. 2) and approach to this robot `e_cm` (eq. 3).
    /// Both are finite. The result must be finite.
    fn reward(&mut self, d_cm: f64, e_cm: f64) -> Result<Rewarded, LearnError>;
    /// The largest |ρ| the model can give, r_max: with it every Q value stays within
    /// r_max / (1 − γ), which a resumed learner state is checked against. Infinite
    /// (no bound, only finiteness checked) unless the model says.
    fn max_abs_reward(&self) -> f64 {
        f64::INFINITY
    }
}

/// Experiment III's "simple regular reward": ρ = +1 if d > threshold, −1 if
/// d < −threshold, else 0; e is ignored.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SimpleReward {
    threshold_cm: f64,
}

impl SimpleReward {
    /// A simple reward with dead band `threshold_cm` (docs/PAPER.md §6: 1 cm); `None`
    /// unless it is finite and ≥ 0.
    pub fn new(threshold_cm: f64) -> Option<Self> {
        (threshold_cm.is_finite() && threshold_cm >= 0.0).then_some(Self { threshold_cm })
    }

    /// The dead band, cm.
    pub fn threshold_cm(&self) -> f64 {
        self.threshold_cm
    }
}

impl RewardModel for SimpleReward {
    fn name(&self) -> &str {
        "simple"
    }
    fn reward(&mut self, d_cm: f64, _e_cm: f64) -> Result<Rewarded, LearnError> {
        let reward = if d_cm > self.threshold_cm {
            1.0
        } else if d_cm < -self.threshold_cm {
            -1.0
        } else {
            0.0
        };
        Ok(Rewarded {
            reward,
            fired: true,
        })
    }
    fn max_abs_reward(&self) -> f64 {
        1.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn d_and_e_signs_on_constructed_poses() {
        let goal = Vec2::new(100.0, 0.0);
        // Beetle walks from x = 10 to x = 14 toward a goal at x = 100: d = 90 − 86 = +4.
        let d = goal_progress_cm(Vec2::new(10.0, 0.0), Vec2::new(14.0, 0.0), goal);
        assert!((d - 4.0).abs() < 1e-12);
        // Walking away from it: d = 90 − 93 = −3.
        let d = goal_progress_cm(Vec2::new(10.0, 0.0), Vec2::new(7.0, 0.0), goal);
        assert!((d + 3.0).abs() < 1e-12);
        // Robot fixed at (36, 0), beetle 10 → 14: e = 26 − 22 = +4 (it followed).
        let r = Vec2::new(36.0, 0.0);
        let e = robot_approach_cm(Vec2::new(10.0, 0.0), r, Vec2::new(14.0, 0.0), r);
        assert!((e - 4.0).abs() < 1e-12);
        // Robot behind at (−16, 0): e = 26 − 30 = −4 (walked away from it).
        let r = Vec2::new(-16.0, 0.0);
        let e = robot_approach_cm(Vec2::new(10.0, 0.0), r, Vec2::new(14.0, 0.0), r);
        assert!((e + 4.0).abs() < 1e-12);
        // Sideways step at equal distance from the goal: d = 0 (3-4-5 triangle).
        let goal = Vec2::new(0.0, 0.0);
        let d = goal_progress_cm(Vec2::new(5.0, 0.0), Vec2::new(3.0, 4.0), goal);
        assert!(d.abs() < 1e-12);
    }

    #[test]
    fn simple_reward_thresholds() {
        let mut r = SimpleReward::new(1.0).unwrap();
        assert_eq!(r.reward(1.5, -9.0).unwrap().reward, 1.0);
        assert_eq!(r.reward(1.0, 9.0).unwrap().reward, 0.0);
        assert_eq!(r.reward(-1.0, 0.0).unwrap().reward, 0.0);
        assert_eq!(r.reward(-1.01, 0.0).unwrap().reward, -1.0);
        assert!(SimpleReward::new(-1.0).is_none());
        assert!(SimpleReward::new(f64::NAN).is_none());
    }
}
