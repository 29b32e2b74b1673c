//! Expertise bookkeeping per (robot, field) (docs/PAPER.md §5 step 6, eqs. 10–14).

use serde::{Deserialize, Serialize};

/// Everything the sharing strategies know about one robot's experience in one field,
/// summed since the experiment began (never reset between episodes).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ExpertiseRecord {
    /// M^{k,l}: iterations this robot spent in this field.
    pub iterations: u64,
    /// Σ ρ.
    pub sum_reward: f64,
    /// Σ pst, with pst = ρ if ρ > δ else 0.
    pub sum_pst: f64,
    /// Σ cnt, with cnt = 1 if ρ > δ else 0.
    pub sum_cnt: u64,
    /// Σ |ρ| (WSS Absolute expertness).
    pub sum_abs_reward: f64,
    /// Σ max(ρ, 0) (WSS Positive expertness).
    pub sum_pos_reward: f64,
    /// Σ max(−ρ, 0) (WSS Negative expertness).
    pub sum_neg_reward: f64,
}

impl ExpertiseRecord {
    /// Adds one iteration with reward `reward`; δ = `delta` separates positive rewards.
    pub fn record(&mut self, reward: f64, delta: f64) {
        self.iterations += 1;
        self.sum_reward += reward;
        if reward > delta {
            self.sum_pst += reward;
            self.sum_cnt += 1;
        }
        self.sum_abs_reward += reward.abs();
        self.sum_pos_reward += reward.max(0.0);
        self.sum_neg_reward += (-reward).max(0.0);
    }

    /// True when the robot has spent at least one iteration in the field.
    pub fn has_experience(&self) -> bool {
        self.iterations > 0
    }

    /// (avg, pst_avg, cnt_avg) = (Σρ, Σpst, Σcnt) / M, the expertise FIS's inputs
    /// (eqs. 12–14); `None` when M = 0.
    pub fn averages(&self) -> Option<(f64, f64, f64)> {
        if self.iterations == 0 {
            return None;
        }
        let m = self.iterations as f64;
        Some((
            self.sum_reward / m,
            self.sum_pst / m,
            self.sum_cnt as f64 / m,
        ))
    }

    /// True when every sum is finite and the counts are consistent (used when loading).
    pub fn is_consistent(&self) -> bool {
        let sums = [
            self.sum_reward,
            self.sum_pst,
            self.sum_abs_reward,
            self.sum_pos_reward,
            self.sum_neg_reward,
        ];
        sums.iter().all(|v| v.is_finite())
            && self.sum_cnt <= self.iterations
            && self.sum_abs_reward >= 0.0
            && self.sum_pos_reward >= 0.0
            && self.sum_neg_reward >= 0.0
            && (self.iterations > 0 || sums.iter().all(|&v| v == 0.0))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bookkeeping_by_hand() {
        // Rewards 0.8, 0.05, −0.5, 0.3 with δ = 0.1:
        // Σρ = 0.65; pst = 0.8 + 0.3 = 1.1 (0.05 ≤ δ); cnt = 2; Σ|ρ| = 1.65;
        // Σρ⁺ = 1.15; Σ|ρ⁻| = 0.5; averages 0.1625, 0.275, 0.5.
        let mut r = ExpertiseRecord::default();
        assert_eq!(r.averages(), None);
        for rho in [0.8, 0.05, -0.5, 0.3] {
            r.record(rho, 0.1);
        }
        assert_eq!(r.iterations, 4);
        assert_eq!(r.sum_cnt, 2);
        assert!((r.sum_reward - 0.65).abs() < 1e-12);
        assert!((r.sum_pst - 1.1).abs() < 1e-12);
        assert!((r.sum_abs_reward - 1.65).abs() < 1e-12);
        assert!((r.sum_pos_reward - 1.15).abs() < 1e-12);
        assert!((r.sum_neg_reward - 0.5).abs() < 1e-12);
        let (a, p, c) = r.averages().unwrap();
        assert!((a - 0.1625).abs() < 1e-12 && (p - 0.275).abs() < 1e-12 && c == 0.5);
        assert!(r.is_consistent());
    }

    #[test]
    fn reward_equal_to_delta_is_not_positive() {
        let mut r = ExpertiseRecord::default();
        r.record(0.1, 0.1);
        assert_eq!((r.sum_cnt, r.sum_pst), (0, 0.0));
    }
}
