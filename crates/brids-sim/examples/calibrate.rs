//! Prints the calibration table of docs/MODEL.md: the scripted operator at 23, 26 and 29 cm
//! and random action points on arena_v1 with the default beetle, fresh beetle traits per
//! episode.
//!
//!     cargo run --release -p brids-sim --example calibrate -- [episodes] [first_seed]

use brids_geom::ActionSet;
use brids_sim::{
    Arena, BeetleTraits, EndReason, Env, OperatorPolicy, RandomPolicy, Scripted, SimParams,
    run_scripted,
};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

const REASONS: [EndReason; 6] = [
    EndReason::Success,
    EndReason::RestrictedZone,
    EndReason::LeftPlatform,
    EndReason::IterationCap,
    EndReason::TimeCap,
    EndReason::Exhausted,
];

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let n: u64 = args.get(1).and_then(|s| s.parse().ok()).unwrap_or(1000);
    let first: u64 = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(1);
    let params = match std::env::var("BRIDS_SIM_CONFIG") {
        Ok(path) => SimParams::from_toml_file(path).unwrap_or_else(|e| {
            eprintln!("{e}");
            std::process::exit(2)
        }),
        Err(_) => SimParams::default(),
    };
    let arena = Arena::v1();
    let policies = [
        (
            "operator 23 cm",
            Scripted::Operator(OperatorPolicy::new(23.0)),
        ),
        (
            "operator 26 cm",
            Scripted::Operator(OperatorPolicy::new(26.0)),
        ),
        (
            "operator 29 cm",
            Scripted::Operator(OperatorPolicy::new(29.0)),
        ),
        ("random", Scripted::Random(RandomPolicy::default())),
    ];
    println!(
        "{n} episodes each, seeds {first}..{}, fresh beetle per episode, arena_v1, model {}",
        first + n,
        brids_sim::MODEL_VERSION
    );
    println!(
        "| policy | success % (95% CI) | iterations (successes, mean) | s / iteration | travel s / it | shocks / ep | {} |",
        REASONS.map(|r| r.name()).join(" | ")
    );
    println!("|---|---|---|---|---|---|{}", "---|".repeat(REASONS.len()));
    for (name, policy) in &policies {
        let mut env =
            Env::new(arena.clone(), params.clone(), 1, ActionSet::paper24()).expect("one robot");
        let mut counts = [0u32; 6];
        let (mut it_succ, mut n_succ) = (0u64, 0u64);
        let (mut time, mut iters, mut travel, mut shocks) = (0.0, 0u64, 0.0, 0u64);
        for s in first..first + n {
            let mut trng = ChaCha8Rng::seed_from_u64(s.wrapping_mul(0x2545_F491_4F6C_DD1D));
            let beetle = BeetleTraits::draw(params.beetle(), &mut trng);
            let sum = run_scripted(&mut env, policy, s, &[beetle]).expect("valid calls");
            counts[REASONS.iter().position(|&r| r == sum.end).unwrap()] += 1;
            if sum.end.is_success() {
                it_succ += sum.iterations as u64;
                n_succ += 1;
            }
            time += sum.time_s;
            iters += sum.iterations as u64;
            travel += sum.travel_s;
            shocks += sum.shocks as u64;
        }
        let p = counts[0] as f64 / n as f64;
        let se = (p * (1.0 - p) / n as f64).sqrt();
        println!(
            "| {name} | {:.1} ({:.1}–{:.1}) | {:.1} | {:.2} | {:.2} | {:.2} | {} |",
            100.0 * p,
            100.0 * (p - 1.96 * se),
            100.0 * (p + 1.96 * se),
            if n_succ > 0 {
                it_succ as f64 / n_succ as f64
            } else {
                f64::NAN
            },
            time / iters as f64,
            travel / iters as f64,
            shocks as f64 / n as f64,
            counts
                .map(|c| format!("{:.1}", 100.0 * c as f64 / n as f64))
                .join(" | ")
        );
    }
}
