//! `hold = "episode"` judged by route progress (`hold_signal = "progress"`): whether robots
//! ≥ 1 hold for an episode, by Thompson sampling over the two modes' mean episode score,
//! the team's summed progress toward its sub-goals over the episode (Σ d, cm, less
//! `end_penalty_cm` on a restricted-zone or off-platform end). A continuous score
//! separates the modes sooner than 30 Bernoulli successes: a failed episode that got
//! far still says more than one that never started.

use rand::Rng;

/// Per mode `[act, hold]`: episodes, summed score (cm) and summed squared score (cm²).
pub type ModeScores = [[f64; 3]; 2];

/// Floor of the score's spread, cm (so two identical first scores do not make the
/// posterior a point).
pub const MIN_SPREAD_CM: f64 = 1.0;

/// The posterior (mean, sd) of each mode's mean score, cm: prior mean the mean of every
/// episode so far (either mode), worth one episode; spread σ the pooled standard
/// deviation of all scores about that mean (at least [`MIN_SPREAD_CM`]); mode m's mean
/// (S_m + M) / (n_m + 1), sd σ / √(n_m + 1). Before any episode: mean 0, σ = 1.
pub fn posteriors(s: &ModeScores) -> [(f64, f64); 2] {
    let n = s[0][0] + s[1][0];
    let (mean_all, spread) = if n > 0.0 {
        let m = (s[0][1] + s[1][1]) / n;
        let var = (s[0][2] + s[1][2]) / n - m * m;
        (m, var.max(0.0).sqrt().max(MIN_SPREAD_CM))
    } else {
        (0.0, MIN_SPREAD_CM)
    };
    s.map(|[nm, sm, _]| ((sm + mean_all) / (nm + 1.0), spread / (nm + 1.0).sqrt()))
}

/// Whether robots ≥ 1 hold this episode. Each mode is tried once first, holding first
/// (the spread of the scores is unknown until both have been seen, and a mode never
/// tried could otherwise never win against the margin); then Thompson: hold unless
/// the act mode's draw beats the hold mode's by more than `act_margin_cm` (the
/// parsimony prior; 0 = none).
pub fn choose_hold<R: Rng + ?Sized>(s: &ModeScores, act_margin_cm: f64, rng: &mut R) -> bool {
    if s[1][0] == 0.0 {
        return true;
    }
    if s[0][0] == 0.0 {
        return false;
    }
    let [(ma, sa), (mh, sh)] = posteriors(s);
    let a = ma + sa * brids_env::draw::standard_normal(rng);
    let h = mh + sh * brids_env::draw::standard_normal(rng);
    a <= h + act_margin_cm
}

/// Records an episode's score under its mode.
pub fn record(s: &mut ModeScores, hold: bool, score_cm: f64) {
    let m = &mut s[usize::from(hold)];
    m[0] += 1.0;
    m[1] += score_cm;
    m[2] += score_cm * score_cm;
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn posteriors_by_hand() {
        // Act: scores 10 and 30; hold: 50. Overall mean M = 90 / 3 = 30; pooled
        // variance (100 + 900 + 2500) / 3 − 900 = 3500 / 3 − 900 = 800 / 3, σ = √266.67.
        let mut s = [[0.0; 3]; 2];
        assert_eq!(posteriors(&s), [(0.0, 1.0), (0.0, 1.0)]);
        record(&mut s, false, 10.0);
        record(&mut s, false, 30.0);
        record(&mut s, true, 50.0);
        let [(ma, sa), (mh, sh)] = posteriors(&s);
        let sigma = (800.0f64 / 3.0).sqrt();
        // Act: (40 + 30) / 3, σ / √3; hold: (50 + 30) / 2, σ / √2.
        assert!((ma - 70.0 / 3.0).abs() < 1e-9 && (sa - sigma / 3f64.sqrt()).abs() < 1e-9);
        assert!((mh - 40.0).abs() < 1e-9 && (sh - sigma / 2f64.sqrt()).abs() < 1e-9);
        // Identical scores: the spread is floored at 1 cm.
        let mut t = [[0.0; 3]; 2];
        record(&mut t, true, 5.0);
        record(&mut t, false, 5.0);
        assert_eq!(
            posteriors(&t),
            [(5.0, 1.0 / 2f64.sqrt()), (5.0, 1.0 / 2f64.sqrt())]
        );
    }

    #[test]
    fn each_mode_is_tried_once_first_holding_first() {
        use rand::SeedableRng;
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
        let mut s = [[0.0; 3]; 2];
        assert!(choose_hold(&s, 1e9, &mut rng));
        record(&mut s, true, 5.0);
        // Even a margin no draw can beat lets acting be tried once.
        assert!(!choose_hold(&s, 1e9, &mut rng));
        record(&mut s, false, 5.0);
        assert!(choose_hold(&s, 1e9, &mut rng));
    }

    #[test]
    fn a_clearly_better_mode_is_chosen_almost_always() {
        use rand::SeedableRng;
        let mut s = [[0.0; 3]; 2];
        for i in 0..10 {
            record(&mut s, true, 100.0 + f64::from(i));
            record(&mut s, false, 20.0 + f64::from(i));
        }
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let holds = (0..1000).filter(|_| choose_hold(&s, 0.0, &mut rng)).count();
        // Means ≈ 100 vs 27 (act's prior pulls it toward M = 64.5), σ ≈ 40 → the gap
        // is ≈ 73 / (40 · √(2/11)) ≈ 4 sds: hold in ≳ 99.9 % of draws.
        assert!(holds >= 995, "{holds}");
    }
}
