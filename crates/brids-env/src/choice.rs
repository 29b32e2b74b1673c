//! What one robot is told to do in one iteration, and the one place that fixes how it
//! is written as an action index.
//!
//! Actions are `usize` indices ([`crate::Environment::step`], [`crate::Actor::act`]):
//! `0..n` are the action set's `n` points and index `n` (one past the last point) is
//! [`Choice::Hold`]: the robot stays where it is, does not travel, and its pump stays off
//! for the iteration (it still stands in the arena: other robots plan around it and a
//! beetle walking into it is shocked). Hold is opt-in: the paper's learner and the
//! scripted agents never choose it, and an actor that does says so in its configuration
//! (the bandit's `hold`). Hold is always feasible; the static masks
//! ([`crate::Observation::feasible`]) cover the points only.

use brids_geom::ActionSet;

/// One robot's instruction for an iteration.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Choice {
    /// Drive to action point `i` (an index into the action set) and spray.
    Point(usize),
    /// Stay where it is with its pump off.
    Hold,
}

impl Choice {
    /// The action index of [`Choice::Hold`] for `actions`: `actions.len()`.
    pub fn hold_index(actions: &ActionSet) -> usize {
        actions.len()
    }

    /// True when `index` is [`Choice::Hold`] for `actions`.
    pub fn is_hold(actions: &ActionSet, index: usize) -> bool {
        index == actions.len()
    }

    /// The choice action `index` stands for, or `None` when it is out of range
    /// (greater than [`Choice::hold_index`]).
    pub fn decode(actions: &ActionSet, index: usize) -> Option<Choice> {
        match index.cmp(&actions.len()) {
            std::cmp::Ordering::Less => Some(Choice::Point(index)),
            std::cmp::Ordering::Equal => Some(Choice::Hold),
            std::cmp::Ordering::Greater => None,
        }
    }

    /// The action index of this choice for `actions`.
    pub fn index(self, actions: &ActionSet) -> usize {
        match self {
            Choice::Point(i) => i,
            Choice::Hold => Self::hold_index(actions),
        }
    }
}

impl std::fmt::Display for Choice {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Choice::Point(i) => write!(f, "point {i}"),
            Choice::Hold => f.write_str("hold"),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hold_is_one_past_the_last_point() {
        // 8 directions × 3 distances = 24 points: 0..=23 are points, 24 is Hold.
        let a = ActionSet::paper24();
        assert_eq!(Choice::hold_index(&a), 24);
        assert_eq!(Choice::decode(&a, 23), Some(Choice::Point(23)));
        assert_eq!(Choice::decode(&a, 24), Some(Choice::Hold));
        assert_eq!(Choice::decode(&a, 25), None);
        assert!(Choice::is_hold(&a, 24) && !Choice::is_hold(&a, 0));
        assert_eq!(Choice::Hold.index(&a), 24);
        assert_eq!(Choice::Point(5).index(&a), 5);
        assert_eq!(Choice::Hold.to_string(), "hold");
    }
}
