//! State encoding (docs/PAPER.md §3): what the learner calls "the situation" of the beetle.

use brids_geom::{Pose, SECTORS, Vec2, sector8};
use serde::{Deserialize, Serialize};

/// How a beetle's pose and sub-goal become a state index.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum StateEncoding {
    /// The paper's s = (h, g): heading sector h and sector g of the direction from the
    /// beetle to its sub-goal, index `8 h + g`, 64 states.
    Paper,
    /// Beyond the paper: (g − h) mod 8, the goal direction relative to the heading, 8
    /// states that share experience across headings.
    Relative,
}

impl StateEncoding {
    /// Number of states.
    pub const fn states(self) -> usize {
        match self {
            StateEncoding::Paper => SECTORS * SECTORS,
            StateEncoding::Relative => SECTORS,
        }
    }

    /// The name used in config and state files.
    pub fn name(self) -> &'static str {
        match self {
            StateEncoding::Paper => "paper",
            StateEncoding::Relative => "relative",
        }
    }

    /// The state of a beetle at `beetle` heading for `subgoal` (cm). A sub-goal exactly
    /// at the beetle's position counts as lying along +x (sector 0).
    pub fn encode(self, beetle: &Pose, subgoal: Vec2) -> usize {
        let h = sector8(beetle.heading_rad);
        let g = sector8((subgoal - beetle.pos).angle());
        match self {
            StateEncoding::Paper => h * SECTORS + g,
            StateEncoding::Relative => (g + SECTORS - h) % SECTORS,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use brids_geom::deg;

    #[test]
    fn paper_states_on_constructed_poses() {
        // Heading 90° (sector 2), sub-goal straight to the right (sector 0): 8·2 + 0 = 16.
        let b = Pose::new(10.0, 10.0, deg(90.0));
        assert_eq!(StateEncoding::Paper.encode(&b, Vec2::new(50.0, 10.0)), 16);
        // Relative: (0 − 2) mod 8 = 6, "goal 90° to the right".
        assert_eq!(StateEncoding::Relative.encode(&b, Vec2::new(50.0, 10.0)), 6);
        // Heading −135° (sector 5), sub-goal up-left at 135° (sector 3): 43; relative 6.
        let b = Pose::new(0.0, 0.0, deg(-135.0));
        assert_eq!(StateEncoding::Paper.encode(&b, Vec2::new(-5.0, 5.0)), 43);
        assert_eq!(StateEncoding::Relative.encode(&b, Vec2::new(-5.0, 5.0)), 6);
    }

    #[test]
    fn sector_boundaries_belong_to_the_counter_clockwise_sector() {
        // Sector i covers [45i − 22.5°, 45i + 22.5°). Heading exactly 22.5° is sector 1,
        // −22.5° (= 337.5°) sector 0, 22.4° sector 0.
        let goal = |deg_: f64| Vec2::from_angle(deg(deg_)) * 10.0;
        let at = |h: f64| Pose::new(0.0, 0.0, deg(h));
        // h = 1; goal at 22.6° → g = 1: 8·1 + 1 = 9; 22.4° → g = 0: 8; −22.6° → g = 7: 15.
        assert_eq!(StateEncoding::Paper.encode(&at(22.5), goal(22.6)), 9);
        assert_eq!(StateEncoding::Paper.encode(&at(22.5), goal(22.4)), 8);
        assert_eq!(StateEncoding::Paper.encode(&at(22.5), goal(-22.6)), 15);
        // Relative: (1 − 1) = 0, (0 − 1) mod 8 = 7, (7 − 1) = 6.
        assert_eq!(StateEncoding::Relative.encode(&at(22.5), goal(22.6)), 0);
        assert_eq!(StateEncoding::Relative.encode(&at(22.5), goal(22.4)), 7);
        assert_eq!(StateEncoding::Relative.encode(&at(22.5), goal(-22.6)), 6);
        // h = 0 for −22.5°, 337.5° and 22.4°; goal at −22.4° → g = 0: state 0.
        for h in [-22.5, 337.5, 22.4] {
            assert_eq!(StateEncoding::Paper.encode(&at(h), goal(-22.4)), 0, "{h}");
        }
        // Heading −22.6° is sector 7: 8·7 + 0 = 56.
        assert_eq!(StateEncoding::Paper.encode(&at(-22.6), goal(0.0)), 56);
    }

    #[test]
    fn every_state_is_reachable_and_in_range() {
        for enc in [StateEncoding::Paper, StateEncoding::Relative] {
            let mut seen = vec![false; enc.states()];
            for h in 0..8 {
                for g in 0..8 {
                    let b = Pose::new(0.0, 0.0, deg(45.0 * h as f64));
                    let goal = Vec2::from_angle(deg(45.0 * g as f64)) * 10.0;
                    seen[enc.encode(&b, goal)] = true;
                }
            }
            assert!(seen.iter().all(|&s| s), "{enc:?}");
        }
    }
}
