//! Seed derivation. Every random stream of a run is a pure function of the run seed and
//! names (experiment id, replication, episode), never of thread scheduling, so results are
//! identical for any thread count and any resume point.

/// SplitMix64 finaliser: a bijective mixer with good avalanche (Steele et al. 2014).
pub fn mix(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9e37_79b9_7f4a_7c15);
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

/// FNV-1a of a name: stable across platforms and Rust versions (unlike `std`'s hasher).
pub fn name_hash(name: &str) -> u64 {
    fnv1a64(name.as_bytes())
}

/// FNV-1a 64 (offset basis 0xcbf29ce484222325, prime 0x100000001b3) of `bytes`; also the
/// content hash of a run's input and record files (docs/EXPERIMENTS.md).
pub fn fnv1a64(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325, |h, b| {
        (h ^ u64::from(*b)).wrapping_mul(0x0100_0000_01b3)
    })
}

/// The seed of replication `replication_seed`'s learner RNG (the learner's stream is
/// salted apart from the simulator's). Resume checks a saved learner state against it.
pub fn learner_seed(replication_seed: u64) -> u64 {
    // `Experiment` seeds every team with this, so the two cannot drift apart.
    replication_seed ^ 0x1ea7_4e75
}

/// Seed of replication `r` of experiment `id` in a run with seed `run_seed`: drives the
/// learner's RNG and the episodes' simulator seeds.
pub fn replication_seed(run_seed: u64, id: &str, r: u32) -> u64 {
    mix(mix(run_seed ^ name_hash(id)) ^ u64::from(r))
}

/// Seed of the beetles of replication `r`: the same for every experiment of a run, so
/// that experiment A's replication r and experiment B's replication r face the same four
/// individuals (a common-random-numbers design that makes comparisons sharper).
pub fn beetle_seed(run_seed: u64, r: u32) -> u64 {
    replication_seed(run_seed, "\u{0}beetles", r)
}

/// Seed of the simulator for episode `e` (0-based) of a replication.
pub fn episode_seed(replication_seed: u64, e: usize) -> u64 {
    mix(replication_seed ^ mix(e as u64 ^ 0x0e9e_0de5))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fnv_known_values() {
        // FNV-1a 64 of "" is the offset basis; of "a" is 0xaf63dc4c8601ec8c (reference value).
        assert_eq!(name_hash(""), 0xcbf2_9ce4_8422_2325);
        assert_eq!(name_hash("a"), 0xaf63_dc4c_8601_ec8c);
    }

    #[test]
    fn seeds_differ_by_every_input() {
        let s = replication_seed(1, "A", 0);
        assert_ne!(s, replication_seed(2, "A", 0));
        assert_ne!(s, replication_seed(1, "B", 0));
        assert_ne!(s, replication_seed(1, "A", 1));
        assert_eq!(s, replication_seed(1, "A", 0));
        assert_ne!(beetle_seed(1, 0), beetle_seed(1, 1));
        assert_ne!(episode_seed(s, 0), episode_seed(s, 1));
    }
}
