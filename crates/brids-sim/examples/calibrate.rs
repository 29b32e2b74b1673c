//! Prints the calibration table of docs/MODEL.md: the scripted operator at 23, 26 and 29 cm
//! and random action points on arena_v1 with the default beetle, a fresh beetle per
//! episode (the same beetle for every policy in episode `seed`). Runs the four policies
//! on separate threads; results do not depend on the thread count.
//!
//!     cargo run --release -p brids-sim --example calibrate -- [episodes] [first_seed]
//!
//! `BRIDS_SIM_CONFIG=path.toml` replaces the default simulator parameters (for tuning).

use brids_env::{Arena, OperatorPolicy, ScriptedPolicy};
use brids_sim::SimParams;
use brids_sim::calibration::{END_REASONS, paired_difference, run_batch};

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
            ScriptedPolicy::Operator(OperatorPolicy::new(23.0)),
        ),
        (
            "operator 26 cm",
            ScriptedPolicy::Operator(OperatorPolicy::new(26.0)),
        ),
        (
            "operator 29 cm",
            ScriptedPolicy::Operator(OperatorPolicy::new(29.0)),
        ),
        ("random", ScriptedPolicy::Random),
    ];
    let stats: Vec<_> = std::thread::scope(|scope| {
        let handles: Vec<_> = policies
            .iter()
            .map(|(_, p)| scope.spawn(|| run_batch(&arena, &params, p, first..first + n)))
            .collect();
        handles
            .into_iter()
            .map(|h| h.join().expect("no panic").expect("valid calls"))
            .collect()
    });
    println!(
        "{n} episodes per policy, seeds {first}..{}, one robot, fresh beetle per episode, arena_v1, model {}",
        first + n,
        brids_sim::MODEL_VERSION
    );
    println!(
        "\n| policy | success % (95% CI) | iterations (successes) | s / iteration (successes) | travel s / iteration | shocks / episode | {} |",
        END_REASONS.map(|r| format!("{} %", r.name())).join(" | ")
    );
    println!(
        "|---|---|---|---|---|---|{}",
        "---|".repeat(END_REASONS.len())
    );
    for ((name, _), s) in policies.iter().zip(&stats) {
        let p = s.success();
        let se = s.success_se();
        println!(
            "| {name} | {:.1} ({:.1}–{:.1}) | {:.1} | {:.2} | {:.2} | {:.2} | {} |",
            100.0 * p,
            100.0 * (p - 1.96 * se),
            100.0 * (p + 1.96 * se),
            s.mean_success_iterations(),
            s.success_seconds_per_iteration(),
            s.travel_seconds_per_iteration(),
            s.shocks_per_episode(),
            END_REASONS
                .map(|r| format!("{:.1}", 100.0 * s.share(r)))
                .join(" | ")
        );
    }
    for (i, j) in [(1, 0), (1, 2), (1, 3)] {
        let (d, se) = paired_difference(&stats[i], &stats[j]);
        println!(
            "\npaired difference {} − {}: {:+.1} points (se {:.1})",
            policies[i].0,
            policies[j].0,
            100.0 * d,
            100.0 * se
        );
    }
}
