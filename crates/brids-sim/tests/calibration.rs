//! Calibration targets of issue 4 / docs/PAPER.md §12 on arena_v1 with the default beetle,
//! over 800 episodes per policy (seeds 1..=800, a fresh beetle per episode, the same beetle
//! for every policy in one episode so the comparisons are paired). Bounds allow for
//! sampling noise: 2.5 standard errors of an 800-episode proportion beyond each target
//! band. The full table (2000 episodes) is in docs/MODEL.md; reproduce it with
//! `cargo run --release -p brids-sim --example calibrate -- 2000`.

use brids_env::{Arena, OperatorPolicy, ScriptedPolicy};
use brids_sim::SimParams;
use brids_sim::calibration::{BatchStats, paired_difference, run_batch};

const N: u64 = 800;

fn batch(policy: ScriptedPolicy) -> BatchStats {
    run_batch(&Arena::v1(), &SimParams::default(), &policy, 1..N + 1).expect("valid calls")
}

/// 2.5 standard errors of a proportion near `p` over `N` episodes.
fn tol(p: f64) -> f64 {
    2.5 * (p * (1.0 - p) / N as f64).sqrt()
}

#[test]
fn operator_random_and_distance_targets() {
    let op23 = batch(ScriptedPolicy::Operator(OperatorPolicy::new(23.0)));
    let op26 = batch(ScriptedPolicy::Operator(OperatorPolicy::new(26.0)));
    let op29 = batch(ScriptedPolicy::Operator(OperatorPolicy::new(29.0)));
    let random = batch(ScriptedPolicy::Random);
    let (s23, s26, s29, sr) = (
        op23.success(),
        op26.success(),
        op29.success(),
        random.success(),
    );
    eprintln!("success: 23 cm {s23:.3}, 26 cm {s26:.3}, 29 cm {s29:.3}, random {sr:.3}");

    // The operator succeeds in 75–85 % (tolerance 2.5 se at p = 0.8, N = 800: ±0.035).
    assert!(
        (0.75 - tol(0.8)..=0.85 + tol(0.8)).contains(&s26),
        "operator at 26 cm: {s26:.3}, target 0.75–0.85"
    );
    // Random action points: at most 15 % (+ 2.5 se at p = 0.15, N = 800: 0.032).
    assert!(sr <= 0.15 + tol(0.15), "random: {sr:.3}, target ≤ 0.15");

    // The distance matters (the learner must find it): 26 cm is clearly better than
    // both 23 and 29 cm. Paired over the same beetles, each difference must exceed 2
    // of its standard errors and 3 points; at 2000 episodes they are +9.4 (se 1.0) and
    // +8.1 (se 1.0) points, so at 800 episodes (se ≈ 1.5) they sit about 5–6 se out.
    for (other, name) in [(&op23, "23"), (&op29, "29")] {
        let (d, se) = paired_difference(&op26, other);
        eprintln!("26 − {name} cm: {d:.3} (se {se:.3})");
        assert!(
            d > 2.0 * se && d >= 0.03,
            "26 − {name} cm: {d:.3} (se {se:.3})"
        );
    }

    // Successful operator episodes: about 10–30 iterations, about 10 s per iteration.
    let it = op26.mean_success_iterations();
    assert!(
        (10.0..=30.0).contains(&it),
        "mean iterations of successes: {it:.1}"
    );
    let spi = op26.success_seconds_per_iteration();
    assert!(
        (8.5..=13.0).contains(&spi),
        "seconds per iteration: {spi:.2}"
    );
}
