//! ε-greedy action selection over feasible actions (docs/PAPER.md §7).

use rand::Rng;

/// Picks an action for one robot from its Q-row `q_row` (one value per action), among the
/// actions whose `mask` entry is true: with probability `epsilon` a uniformly random
/// feasible action, otherwise a feasible action of highest Q, ties broken uniformly at
/// random. A state whose feasible values are all still 0 thus gets a uniformly random
/// action ("learned knowledge is empty"). Returns `None` when no action is feasible.
///
/// NaN values are never the best (a row of only NaN is treated as unlearned).
/// Draws one f64 for the ε coin, then one index unless a single candidate remains.
/// `q_row` and `mask` must have the same length (checked in debug builds; the team checks
/// it for callers).
pub fn epsilon_greedy<R: Rng + ?Sized>(
    q_row: &[f64],
    mask: &[bool],
    epsilon: f64,
    rng: &mut R,
) -> Option<usize> {
    epsilon_greedy_explained(q_row, mask, epsilon, rng).map(|(a, _)| a)
}

/// [`epsilon_greedy`], also saying whether the ε coin chose exploration (then the
/// action is uniformly random among the feasible ones, and may still be a best one).
/// The same draws in the same order: the two give the same action for one generator.
pub fn epsilon_greedy_explained<R: Rng + ?Sized>(
    q_row: &[f64],
    mask: &[bool],
    epsilon: f64,
    rng: &mut R,
) -> Option<(usize, bool)> {
    debug_assert_eq!(q_row.len(), mask.len());
    // One pass for the feasible count, the best value, its ties and its first index.
    let (mut feasible, mut ties, mut first_best) = (0usize, 0usize, 0usize);
    let mut best = f64::NEG_INFINITY;
    for (a, (&q, &m)) in q_row.iter().zip(mask).enumerate() {
        if m {
            feasible += 1;
            if q > best {
                best = q;
                ties = 1;
                first_best = a;
            } else if q == best {
                ties += 1;
            }
        }
    }
    if feasible == 0 {
        return None;
    }
    let explore = rng.random::<f64>() < epsilon;
    if !explore && ties == 1 {
        return Some((first_best, false));
    }
    // ties = 0 only when every feasible value is NaN: then nothing is best, pick uniformly.
    let (count, pick_best) = if explore || ties == 0 {
        (feasible, false)
    } else {
        (ties, true)
    };
    let pick = if count == 1 {
        0
    } else {
        rng.random_range(0..count)
    };
    let mut left = pick;
    for (a, (&q, &m)) in q_row.iter().zip(mask).enumerate() {
        if m && (!pick_best || q == best) {
            if left == 0 {
                return Some((a, explore));
            }
            left -= 1;
        }
    }
    unreachable!("the pick is below the candidate count")
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    #[test]
    fn explained_says_when_the_coin_explored_and_draws_the_same() {
        // ε = 0: never exploring; ε = 1: always (the coin is < 1 for every draw).
        let q = [0.0, 2.0, 1.0];
        let m = [true; 3];
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        assert_eq!(
            epsilon_greedy_explained(&q, &m, 0.0, &mut rng),
            Some((1, false))
        );
        for _ in 0..20 {
            let (_, explored) = epsilon_greedy_explained(&q, &m, 1.0, &mut rng).unwrap();
            assert!(explored);
        }
        // Same generator state, same action, for ε in between.
        let (mut a, mut b) = (ChaCha8Rng::seed_from_u64(3), ChaCha8Rng::seed_from_u64(3));
        for _ in 0..200 {
            let plain = epsilon_greedy(&q, &m, 0.4, &mut a);
            let told = epsilon_greedy_explained(&q, &m, 0.4, &mut b).map(|(x, _)| x);
            assert_eq!(plain, told);
        }
    }

    #[test]
    fn epsilon_zero_picks_the_argmax() {
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let q = [0.1, -0.5, 0.7, 0.3];
        for _ in 0..100 {
            assert_eq!(epsilon_greedy(&q, &[true; 4], 0.0, &mut rng), Some(2));
        }
        // With the argmax masked out, the best feasible one.
        let mask = [true, true, false, true];
        for _ in 0..100 {
            assert_eq!(epsilon_greedy(&q, &mask, 0.0, &mut rng), Some(3));
        }
    }

    #[test]
    fn ties_spread_over_all_tied_actions() {
        // Actions 1, 3 and 4 tie at 0.5 (4 is the only other with a value, 0.5 too);
        // action 0 is lower; 20 000 draws: each tied action expects 6 667 with standard
        // deviation sqrt(20000·(1/3)·(2/3)) ≈ 66.7, so ±400 is six sigmas.
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        let q = [0.2, 0.5, 0.1, 0.5, 0.5];
        let mut counts = [0usize; 5];
        for _ in 0..20_000 {
            counts[epsilon_greedy(&q, &[true; 5], 0.0, &mut rng).unwrap()] += 1;
        }
        assert_eq!(counts[0] + counts[2], 0);
        for a in [1, 3, 4] {
            assert!((counts[a] as i64 - 6667).abs() < 400, "{counts:?}");
        }
    }

    #[test]
    fn empty_knowledge_is_uniform_over_feasible_actions() {
        // All Q = 0, four feasible of six: each expects 5 000 of 20 000 (σ ≈ 61).
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let mask = [true, false, true, true, false, true];
        let mut counts = [0usize; 6];
        for _ in 0..20_000 {
            counts[epsilon_greedy(&[0.0; 6], &mask, 0.0, &mut rng).unwrap()] += 1;
        }
        for (a, &c) in counts.iter().enumerate() {
            if mask[a] {
                assert!((c as i64 - 5000).abs() < 400, "{counts:?}");
            } else {
                assert_eq!(c, 0);
            }
        }
    }

    #[test]
    fn epsilon_one_explores_uniformly() {
        // ε = 1: the argmax (action 0) gets no preference: 4 actions, 1/4 each of 20 000.
        let mut rng = ChaCha8Rng::seed_from_u64(11);
        let q = [5.0, 0.0, 0.0, 0.0];
        let mut counts = [0usize; 4];
        for _ in 0..20_000 {
            counts[epsilon_greedy(&q, &[true; 4], 1.0, &mut rng).unwrap()] += 1;
        }
        for &c in &counts {
            assert!((c as i64 - 5000).abs() < 400, "{counts:?}");
        }
    }

    #[test]
    fn exploration_rate_matches_epsilon() {
        // ε = 0.3 over 3 actions with a unique argmax: the argmax is chosen with
        // probability 0.7 + 0.3/3 = 0.8, i.e. 16 000 of 20 000 (σ ≈ 57).
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        let q = [0.0, 1.0, 0.0];
        let best = (0..20_000)
            .filter(|_| epsilon_greedy(&q, &[true; 3], 0.3, &mut rng) == Some(1))
            .count();
        assert!((best as i64 - 16_000).abs() < 350, "{best}");
    }

    #[test]
    fn nan_values_are_never_preferred() {
        let mut rng = ChaCha8Rng::seed_from_u64(2);
        let q = [f64::NAN, -1.0, f64::NAN];
        for _ in 0..50 {
            assert_eq!(epsilon_greedy(&q, &[true; 3], 0.0, &mut rng), Some(1));
        }
        let all_nan = [f64::NAN; 3];
        for _ in 0..50 {
            assert!(
                epsilon_greedy(&all_nan, &[true, false, true], 0.0, &mut rng)
                    .is_some_and(|a| a != 1)
            );
        }
    }

    #[test]
    fn nothing_feasible_gives_none() {
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        assert_eq!(
            epsilon_greedy(&[1.0, 2.0], &[false, false], 0.5, &mut rng),
            None
        );
    }

    proptest! {
        #[test]
        fn masked_actions_are_never_chosen(
            q in proptest::collection::vec(-2.0f64..2.0, 24),
            mask in proptest::collection::vec(any::<bool>(), 24),
            eps in 0.0f64..=1.0,
            seed in any::<u64>(),
        ) {
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            for _ in 0..20 {
                match epsilon_greedy(&q, &mask, eps, &mut rng) {
                    Some(a) => prop_assert!(mask[a]),
                    None => prop_assert!(mask.iter().all(|&m| !m)),
                }
            }
        }
    }
}
