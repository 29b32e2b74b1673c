//! Per-episode schedules of α and ε (eqs. 24–25).

/// A value that starts at `start` and, after each episode, steps down by `step` until it
/// reaches `floor`: v ← max(v − step, floor). Built only from a validated config, so
/// 0 ≤ floor ≤ start ≤ 1 and step ≥ 0.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Schedule {
    start: f64,
    step: f64,
    floor: f64,
}

impl Schedule {
    pub(crate) fn new_unchecked(start: f64, step: f64, floor: f64) -> Self {
        Self { start, step, floor }
    }

    /// The value in the first episode.
    pub fn start(&self) -> f64 {
        self.start
    }
    /// Decrement per episode.
    pub fn step(&self) -> f64 {
        self.step
    }
    /// Lowest value.
    pub fn floor(&self) -> f64 {
        self.floor
    }

    /// The value for the episode after one that ran with `current`.
    pub fn next(&self, current: f64) -> f64 {
        (current - self.step).max(self.floor)
    }

    /// The value after `episodes` completed episodes (the same repeated subtraction the
    /// learner performs, so the two agree bit for bit).
    pub fn after(&self, episodes: u64) -> f64 {
        let mut v = self.start;
        for _ in 0..episodes {
            if v <= self.floor {
                break;
            }
            v = self.next(v);
        }
        v
    }

    /// How many completed episodes it takes to reach the floor (`None` when `step` is 0
    /// and the start lies above the floor).
    pub fn episodes_to_floor(&self) -> Option<u64> {
        let mut v = self.start;
        let mut n = 0;
        while v > self.floor {
            if self.step == 0.0 {
                return None;
            }
            v = self.next(v);
            n += 1;
        }
        Some(n)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paper_alpha_reaches_its_floor_after_32_episodes() {
        // 0.85 − 0.6 = 0.25; 0.25 / 0.008 = 31.25, so 31 steps leave 0.85 − 0.248 = 0.602
        // and the 32nd would give 0.594 < 0.6, clamped to 0.6: ceil(31.25) = 32.
        let a = Schedule::new_unchecked(0.85, 0.008, 0.6);
        assert!((a.after(31) - 0.602).abs() < 1e-12);
        assert_eq!(a.after(32), 0.6);
        assert_eq!(a.after(100), 0.6);
        assert_eq!(a.episodes_to_floor(), Some(32));
        // Episode 1 (no episode completed yet) runs with 0.85; episode 2 with 0.842.
        assert_eq!(a.after(0), 0.85);
        assert!((a.after(1) - 0.842).abs() < 1e-12);
    }

    #[test]
    fn paper_epsilon_reaches_its_floor_after_14_episodes() {
        // 0.3 − 0.03 = 0.27; 0.27 / 0.02 = 13.5: 13 steps leave 0.04, the 14th clamps to 0.03.
        let e = Schedule::new_unchecked(0.3, 0.02, 0.03);
        assert!((e.after(13) - 0.04).abs() < 1e-12);
        assert_eq!(e.after(14), 0.03);
        assert_eq!(e.episodes_to_floor(), Some(14));
    }

    #[test]
    fn zero_step_stays_put() {
        let s = Schedule::new_unchecked(0.5, 0.0, 0.1);
        assert_eq!(s.after(10), 0.5);
        assert_eq!(s.episodes_to_floor(), None);
        let s = Schedule::new_unchecked(0.1, 0.0, 0.1);
        assert_eq!(s.episodes_to_floor(), Some(0));
    }
}
