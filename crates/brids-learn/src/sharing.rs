//! Knowledge sharing after an episode (docs/PAPER.md §8, eqs. 22–23, and WSS).
//!
//! Every strategy has the same form: per field l it scores each robot's expertise
//! S^{k,l} ≥ 0; the team then sets every robot's table for l to
//! Q^l = Σ_k (S^{k,l} / S^l) Q^{k,l} with S^l = Σ_k S^{k,l}. Two rules hold for every
//! strategy, built-in or not: a robot with no iteration in field l (M^{k,l} = 0) gets
//! weight 0 whatever its score; and when S^l = 0 field l is left as it is.

use crate::error::LearnError;
use crate::expertise::ExpertiseRecord;
use crate::qtable::QTable;

/// Scores robots' expertise in one field. Implement it to plug in your own strategy;
/// hand it to [`crate::Team::with_models`].
pub trait SharingStrategy: Send {
    /// A short name for records (`fuzzy_expertise`, `wss_normal`, ...).
    fn name(&self) -> &str;
    /// Writes `scores[k]` = S^{k,l} for field `field` from every robot's record there
    /// (`records[k]`, one per robot). Scores must be finite and ≥ 0.
    fn score(
        &mut self,
        field: usize,
        records: &[ExpertiseRecord],
        scores: &mut [f64],
    ) -> Result<(), LearnError>;
}

/// Experiment A: no sharing. Every score is 0, so every field stays as it is.
#[derive(Debug, Clone, Copy, Default)]
pub struct NoSharing;

impl SharingStrategy for NoSharing {
    fn name(&self) -> &str {
        "none"
    }
    fn score(
        &mut self,
        _: usize,
        _: &[ExpertiseRecord],
        scores: &mut [f64],
    ) -> Result<(), LearnError> {
        scores.fill(0.0);
        Ok(())
    }
}

/// Plain averaging: score 1 for every robot with experience in the field, so the shared
/// table is the mean of the experienced robots' tables.
#[derive(Debug, Clone, Copy, Default)]
pub struct Average;

impl SharingStrategy for Average {
    fn name(&self) -> &str {
        "average"
    }
    fn score(
        &mut self,
        _: usize,
        records: &[ExpertiseRecord],
        scores: &mut [f64],
    ) -> Result<(), LearnError> {
        for (s, r) in scores.iter_mut().zip(records) {
            *s = if r.has_experience() { 1.0 } else { 0.0 };
        }
        Ok(())
    }
}

/// The expertness measures of Weighted Strategy Sharing (Ahmadabadi & Asadpour 2002),
/// each summed per (robot, field) since the experiment began.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Expertness {
    /// Σρ, clipped at 0 (a robot whose rewards sum to less than nothing teaches nothing;
    /// weights stay proportional, so equal expertness gives the plain average).
    Normal,
    /// Σ|ρ|.
    Absolute,
    /// Σρ⁺ = Σ max(ρ, 0).
    Positive,
    /// Σ|ρ⁻| = Σ max(−ρ, 0): punishments received also count as knowledge.
    Negative,
}

/// Weighted Strategy Sharing, "learning from all": every robot learns from every robot in
/// proportion to its expertness in the field.
#[derive(Debug, Clone, Copy)]
pub struct Wss {
    expertness: Expertness,
}

impl Wss {
    /// WSS with the given expertness measure.
    pub fn new(expertness: Expertness) -> Self {
        Self { expertness }
    }
}

impl SharingStrategy for Wss {
    fn name(&self) -> &str {
        match self.expertness {
            Expertness::Normal => "wss_normal",
            Expertness::Absolute => "wss_absolute",
            Expertness::Positive => "wss_positive",
            Expertness::Negative => "wss_negative",
        }
    }
    fn score(
        &mut self,
        _: usize,
        records: &[ExpertiseRecord],
        scores: &mut [f64],
    ) -> Result<(), LearnError> {
        for (s, r) in scores.iter_mut().zip(records) {
            *s = match self.expertness {
                Expertness::Normal => r.sum_reward,
                Expertness::Absolute => r.sum_abs_reward,
                Expertness::Positive => r.sum_pos_reward,
                Expertness::Negative => r.sum_neg_reward,
            };
        }
        if self.expertness == Expertness::Normal {
            for s in scores.iter_mut() {
                *s = s.max(0.0);
            }
        }
        Ok(())
    }
}

/// What sharing did to one field.
#[derive(Debug, Clone, PartialEq)]
pub struct FieldSharing {
    /// S^{k,l} per robot, after the M = 0 rule.
    pub scores: Vec<f64>,
    /// S^{k,l} / S^l per robot, or `None` when S^l = 0 and the field was left unchanged.
    pub weights: Option<Vec<f64>>,
}

/// What one sharing round did, per field.
#[derive(Debug, Clone, PartialEq)]
pub struct SharingReport {
    /// The strategy's name.
    pub strategy: String,
    /// One entry per field.
    pub fields: Vec<FieldSharing>,
}

/// Scratch space for sharing rounds, so a round allocates only its report.
#[derive(Debug, Clone, Default)]
pub(crate) struct ShareScratch {
    records: Vec<ExpertiseRecord>,
    scores: Vec<f64>,
    combined: Vec<f64>,
}

/// Runs one sharing round over every field: scores, weights, and the element-wise
/// combination written back into every robot's table. `expertise[k · L + l]` is robot k's
/// record in field l.
pub(crate) fn share_round(
    strategy: &mut dyn SharingStrategy,
    q: &mut QTable,
    expertise: &[ExpertiseRecord],
    scratch: &mut ShareScratch,
) -> Result<SharingReport, LearnError> {
    let shape = q.shape();
    let (n, fields) = (shape.robots, shape.fields);
    let mut report = SharingReport {
        strategy: strategy.name().to_string(),
        fields: Vec::with_capacity(fields),
    };
    // Score every field first: a strategy error then leaves every table untouched.
    for l in 0..fields {
        scratch.records.clear();
        scratch
            .records
            .extend((0..n).map(|k| expertise[k * fields + l]));
        scratch.scores.clear();
        scratch.scores.resize(n, 0.0);
        strategy.score(l, &scratch.records, &mut scratch.scores)?;
        for (s, r) in scratch.scores.iter_mut().zip(&scratch.records) {
            if !(s.is_finite() && *s >= 0.0) {
                return Err(LearnError::Sharing {
                    strategy: strategy.name().to_string(),
                    field: l,
                    message: format!("score {s} is not finite and >= 0"),
                });
            }
            if !r.has_experience() {
                *s = 0.0;
            }
        }
        let total: f64 = scratch.scores.iter().sum();
        let weights = (total > 0.0).then(|| scratch.scores.iter().map(|s| s / total).collect());
        report.fields.push(FieldSharing {
            scores: scratch.scores.clone(),
            weights,
        });
    }
    for (l, f) in report.fields.iter().enumerate() {
        if let Some(w) = &f.weights {
            combine(q, l, w, &mut scratch.combined);
        }
    }
    Ok(report)
}

/// Q^l = Σ_k w_k Q^{k,l}, computed as Q^{b,l} + Σ_{k≠b} w_k (Q^{k,l} − Q^{b,l}) with b the
/// robot of largest weight: equal mathematically (Σ w = 1), and exact where it matters:
/// identical tables stay bit-identical and a weight of 1 copies that table exactly.
fn combine(q: &mut QTable, field: usize, weights: &[f64], combined: &mut Vec<f64>) {
    let base = weights
        .iter()
        .enumerate()
        .fold(0, |b, (k, &w)| if w > weights[b] { k } else { b });
    combined.clear();
    combined.extend_from_slice(q.block(base, field));
    for (k, &w) in weights.iter().enumerate() {
        if k == base || w == 0.0 {
            continue;
        }
        let qb = q.block(base, field);
        let qk = q.block(k, field);
        for ((c, &x), &b) in combined.iter_mut().zip(qk).zip(qb) {
            *c += w * (x - b);
        }
    }
    for k in 0..weights.len() {
        q.block_mut(k, field).copy_from_slice(combined);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::qtable::Shape;

    fn rec(rewards: &[f64]) -> ExpertiseRecord {
        let mut r = ExpertiseRecord::default();
        for &x in rewards {
            r.record(x, 0.1);
        }
        r
    }

    fn two_robot_tables() -> QTable {
        let shape = Shape {
            robots: 2,
            fields: 2,
            states: 2,
            actions: 2,
        };
        // Robot 0, field 0: 1 2 3 4; robot 1, field 0: 5 6 7 8; field 1 all −1 / +1.
        let mut q = Vec::new();
        q.extend([1.0, 2.0, 3.0, 4.0, -1.0, -1.0, -1.0, -1.0]);
        q.extend([5.0, 6.0, 7.0, 8.0, 1.0, 1.0, 1.0, 1.0]);
        QTable::from_vec(shape, q).unwrap()
    }

    #[test]
    fn wss_variants_against_hand_computations() {
        // Field 0: robot 0 rewards [0.5, −0.2] (Σρ = 0.3, Σ|ρ| = 0.7, Σρ⁺ = 0.5, Σ|ρ⁻| = 0.2)
        //          robot 1 rewards [0.9, −0.6, −0.4] (Σρ = −0.1, Σ|ρ| = 1.9, Σρ⁺ = 0.9, Σ|ρ⁻| = 1.0)
        // Field 1: nobody has experience → unchanged.
        let expertise = [
            rec(&[0.5, -0.2]),
            rec(&[]),
            rec(&[0.9, -0.6, -0.4]),
            rec(&[]),
        ];
        let cases: [(Expertness, [f64; 2]); 4] = [
            // Normal: (0.3, −0.1) clipped at 0: (0.3, 0) → weights (1, 0).
            (Expertness::Normal, [1.0, 0.0]),
            // Absolute: 0.7 / 2.6, 1.9 / 2.6.
            (Expertness::Absolute, [0.7 / 2.6, 1.9 / 2.6]),
            // Positive: 0.5 / 1.4, 0.9 / 1.4.
            (Expertness::Positive, [0.5 / 1.4, 0.9 / 1.4]),
            // Negative: 0.2 / 1.2, 1.0 / 1.2.
            (Expertness::Negative, [0.2 / 1.2, 1.0 / 1.2]),
        ];
        for (ex, w) in cases {
            let mut q = two_robot_tables();
            let mut scratch = ShareScratch::default();
            let report = share_round(&mut Wss::new(ex), &mut q, &expertise, &mut scratch).unwrap();
            let got = report.fields[0].weights.as_ref().unwrap();
            assert!(
                (got[0] - w[0]).abs() < 1e-12 && (got[1] - w[1]).abs() < 1e-12,
                "{ex:?} {got:?}"
            );
            // Entry 0 of field 0: w0·1 + w1·5.
            let expect = w[0] * 1.0 + w[1] * 5.0;
            for k in 0..2 {
                assert!((q.block(k, 0)[0] - expect).abs() < 1e-12, "{ex:?}");
                // Entry 3: w0·4 + w1·8.
                assert!((q.block(k, 0)[3] - (w[0] * 4.0 + w[1] * 8.0)).abs() < 1e-12);
            }
            assert_eq!(report.fields[1].weights, None);
            assert_eq!(q.block(0, 1), &[-1.0; 4]);
            assert_eq!(q.block(1, 1), &[1.0; 4]);
        }
    }

    #[test]
    fn weight_one_copies_exactly() {
        // WSS Normal gave (1, 0) above: robot 1 must get robot 0's table bit for bit.
        let expertise = [
            rec(&[0.5, -0.2]),
            rec(&[]),
            rec(&[0.9, -0.6, -0.4]),
            rec(&[]),
        ];
        let mut q = two_robot_tables();
        share_round(
            &mut Wss::new(Expertness::Normal),
            &mut q,
            &expertise,
            &mut ShareScratch::default(),
        )
        .unwrap();
        assert_eq!(q.block(0, 0), &[1.0, 2.0, 3.0, 4.0]);
        assert_eq!(q.block(1, 0), &[1.0, 2.0, 3.0, 4.0]);
    }

    #[test]
    fn average_uses_only_experienced_robots() {
        // Field 0: both experienced → mean; field 1: only robot 1 → its table.
        let expertise = [rec(&[0.5]), rec(&[]), rec(&[-0.5]), rec(&[0.2])];
        let mut q = two_robot_tables();
        let rep = share_round(
            &mut Average,
            &mut q,
            &expertise,
            &mut ShareScratch::default(),
        )
        .unwrap();
        assert_eq!(q.block(0, 0), &[3.0, 4.0, 5.0, 6.0]);
        assert_eq!(q.block(1, 0), &[3.0, 4.0, 5.0, 6.0]);
        assert_eq!(rep.fields[1].weights, Some(vec![0.0, 1.0]));
        assert_eq!(q.block(0, 1), &[1.0; 4]);
    }

    #[test]
    fn no_sharing_leaves_everything() {
        let expertise = [rec(&[0.5]), rec(&[0.3]), rec(&[-0.5]), rec(&[0.2])];
        let mut q = two_robot_tables();
        let before = q.clone();
        let rep = share_round(
            &mut NoSharing,
            &mut q,
            &expertise,
            &mut ShareScratch::default(),
        )
        .unwrap();
        assert_eq!(q, before);
        assert!(rep.fields.iter().all(|f| f.weights.is_none()));
    }

    struct Fixed(Vec<f64>);
    impl SharingStrategy for Fixed {
        fn name(&self) -> &str {
            "fixed"
        }
        fn score(
            &mut self,
            _: usize,
            _: &[ExpertiseRecord],
            s: &mut [f64],
        ) -> Result<(), LearnError> {
            s.copy_from_slice(&self.0);
            Ok(())
        }
    }

    #[test]
    fn inexperienced_robot_gets_weight_zero_whatever_its_score() {
        // Robot 1 has no iteration in field 0 but the strategy scores it 5.
        let expertise = [rec(&[0.5]), rec(&[0.5]), rec(&[]), rec(&[0.5])];
        let mut q = two_robot_tables();
        let rep = share_round(
            &mut Fixed(vec![1.0, 5.0]),
            &mut q,
            &expertise,
            &mut ShareScratch::default(),
        )
        .unwrap();
        assert_eq!(rep.fields[0].scores, vec![1.0, 0.0]);
        assert_eq!(rep.fields[0].weights, Some(vec![1.0, 0.0]));
        assert_eq!(q.block(1, 0), &[1.0, 2.0, 3.0, 4.0]);
        // Field 1: weights 1/6, 5/6 of (−1, +1): −1/6 + 5/6 = 2/3.
        assert!((q.block(0, 1)[0] - 2.0 / 3.0).abs() < 1e-12);
    }

    #[test]
    fn bad_scores_are_rejected() {
        let expertise = [rec(&[0.5]), rec(&[0.5]), rec(&[0.5]), rec(&[0.5])];
        let mut q = two_robot_tables();
        let err = share_round(
            &mut Fixed(vec![-1.0, 1.0]),
            &mut q,
            &expertise,
            &mut ShareScratch::default(),
        )
        .unwrap_err();
        assert!(
            err.to_string().contains("fixed") && err.to_string().contains("field 0"),
            "{err}"
        );
    }

    proptest::proptest! {
        #[test]
        fn shared_tables_are_convex_combinations(
            rewards in proptest::collection::vec(proptest::collection::vec(-1.0f64..1.0, 0..5), 6),
            q in proptest::collection::vec(-5.0f64..5.0, 3 * 2 * 4),
            which in 0usize..5,
        ) {
            // 3 robots × 2 fields × 2 states × 2 actions; records [k·2 + l].
            let shape = Shape { robots: 3, fields: 2, states: 2, actions: 2 };
            let mut table = QTable::from_vec(shape, q).unwrap();
            let before = table.clone();
            let expertise: Vec<ExpertiseRecord> = rewards.iter().map(|r| rec(r)).collect();
            let mut strategy: Box<dyn SharingStrategy> = match which {
                0 => Box::new(Average),
                1 => Box::new(Wss::new(Expertness::Normal)),
                2 => Box::new(Wss::new(Expertness::Absolute)),
                3 => Box::new(Wss::new(Expertness::Positive)),
                _ => Box::new(Wss::new(Expertness::Negative)),
            };
            let rep = share_round(strategy.as_mut(), &mut table, &expertise, &mut ShareScratch::default()).unwrap();
            for (l, f) in rep.fields.iter().enumerate() {
                match &f.weights {
                    None => for k in 0..3 {
                        proptest::prop_assert_eq!(table.block(k, l), before.block(k, l));
                    },
                    Some(w) => {
                        proptest::prop_assert!((w.iter().sum::<f64>() - 1.0).abs() < 1e-12);
                        for k in 0..3 {
                            if !expertise[k * 2 + l].has_experience() {
                                proptest::prop_assert_eq!(w[k], 0.0);
                            }
                            proptest::prop_assert_eq!(table.block(k, l), table.block(0, l));
                        }
                        for i in 0..4 {
                            let vals: Vec<f64> = (0..3).filter(|&k| w[k] > 0.0).map(|k| before.block(k, l)[i]).collect();
                            let lo = vals.iter().copied().fold(f64::INFINITY, f64::min);
                            let hi = vals.iter().copied().fold(f64::NEG_INFINITY, f64::max);
                            let v = table.block(0, l)[i];
                            proptest::prop_assert!(v >= lo - 1e-12 && v <= hi + 1e-12);
                        }
                    }
                }
            }
        }
    }

    #[test]
    fn identical_tables_stay_identical_bitwise() {
        let shape = Shape {
            robots: 3,
            fields: 1,
            states: 3,
            actions: 4,
        };
        let block: Vec<f64> = (0..12).map(|i| (i as f64 * 0.37).sin()).collect();
        let mut flat = Vec::new();
        for _ in 0..3 {
            flat.extend(&block);
        }
        let mut q = QTable::from_vec(shape, flat).unwrap();
        let expertise = [rec(&[0.3]), rec(&[0.7, 0.1]), rec(&[0.2, 0.2, -0.9])];
        share_round(
            &mut Fixed(vec![0.3, 0.3, 0.4]),
            &mut q,
            &expertise,
            &mut ShareScratch::default(),
        )
        .unwrap();
        for k in 0..3 {
            assert_eq!(q.block(k, 0), block.as_slice());
        }
    }
}
