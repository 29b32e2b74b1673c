//! Batches of scripted episodes for calibration (docs/MODEL.md): the operator at several
//! distances and random action points, one robot, a fresh beetle per episode.

use crate::{BeetleTraits, Env, EpisodeSummary, SimError, SimParams, run_scripted};
use brids_env::{Arena, EndReason, ScriptedPolicy};
use brids_geom::ActionSet;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

/// Every end reason, in report order.
pub const END_REASONS: [EndReason; 6] = EndReason::ALL;

/// The beetle of calibration episode `seed`: traits drawn from their own stream, so that
/// every policy meets the same beetle in episode `seed` (paired comparisons).
pub fn calibration_beetle(params: &SimParams, seed: u64) -> BeetleTraits {
    let mut rng = ChaCha8Rng::seed_from_u64(seed.wrapping_mul(0x2545_F491_4F6C_DD1D));
    BeetleTraits::draw(params.beetle(), &mut rng)
}

/// What a batch of episodes gave.
#[derive(Debug, Clone, PartialEq)]
pub struct BatchStats {
    /// One summary per episode, in seed order.
    pub episodes: Vec<EpisodeSummary>,
}

impl BatchStats {
    /// Number of episodes.
    pub fn n(&self) -> usize {
        self.episodes.len()
    }

    /// Fraction of episodes that ended for `reason`.
    pub fn share(&self, reason: EndReason) -> f64 {
        self.episodes.iter().filter(|e| e.end == reason).count() as f64 / self.n().max(1) as f64
    }

    /// Success rate.
    pub fn success(&self) -> f64 {
        self.share(EndReason::Success)
    }

    /// Mean iterations of the successful episodes (NaN without any).
    pub fn mean_success_iterations(&self) -> f64 {
        let s: Vec<f64> = self
            .episodes
            .iter()
            .filter(|e| e.end.is_success())
            .map(|e| e.iterations as f64)
            .collect();
        s.iter().sum::<f64>() / s.len() as f64
    }

    /// Mean seconds per iteration over the successful episodes (NaN without any).
    pub fn success_seconds_per_iteration(&self) -> f64 {
        let (t, i) = self
            .episodes
            .iter()
            .filter(|e| e.end.is_success())
            .fold((0.0, 0u64), |(t, i), e| {
                (t + e.time_s, i + e.iterations as u64)
            });
        t / i as f64
    }

    /// Mean travel seconds per iteration over all episodes.
    pub fn travel_seconds_per_iteration(&self) -> f64 {
        let (t, i) = self.episodes.iter().fold((0.0, 0u64), |(t, i), e| {
            (t + e.travel_s, i + e.iterations as u64)
        });
        t / i as f64
    }

    /// Mean shocks per episode.
    pub fn shocks_per_episode(&self) -> f64 {
        self.episodes.iter().map(|e| e.shocks as f64).sum::<f64>() / self.n().max(1) as f64
    }

    /// Standard error of the success rate (binomial).
    pub fn success_se(&self) -> f64 {
        let p = self.success();
        (p * (1.0 - p) / self.n().max(1) as f64).sqrt()
    }
}

/// Runs `policy` with one robot for every seed in `seeds`, a fresh
/// [`calibration_beetle`] each.
pub fn run_batch(
    arena: &Arena,
    params: &SimParams,
    policy: &ScriptedPolicy,
    seeds: std::ops::Range<u64>,
) -> Result<BatchStats, SimError> {
    let mut env = Env::new(arena.clone(), params.clone(), 1, ActionSet::paper24())?;
    let mut episodes = Vec::with_capacity(seeds.end.saturating_sub(seeds.start) as usize);
    for s in seeds {
        let beetle = calibration_beetle(params, s);
        episodes.push(run_scripted(&mut env, policy, s, &[beetle])?);
    }
    Ok(BatchStats { episodes })
}

/// Paired difference of success rates `a − b` over the same seeds, with its standard
/// error (from the discordant pairs, as in McNemar's test).
pub fn paired_difference(a: &BatchStats, b: &BatchStats) -> (f64, f64) {
    let n = a.n().min(b.n()).max(1) as f64;
    let (mut only_a, mut only_b) = (0.0, 0.0);
    for (x, y) in a.episodes.iter().zip(&b.episodes) {
        match (x.end.is_success(), y.end.is_success()) {
            (true, false) => only_a += 1.0,
            (false, true) => only_b += 1.0,
            _ => {}
        }
    }
    let diff = (only_a - only_b) / n;
    let var = ((only_a + only_b) / n - diff * diff) / n;
    (diff, var.max(0.0).sqrt())
}
