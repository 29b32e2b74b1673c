//! Runs N scripted episodes on arena_v1 on one thread and prints a summary: a fixed
//! workload for `perf stat` when the machine is too busy for criterion's wall-clock
//! figures to mean much. `operator` (26 cm, one robot) or `random2` (random points, two
//! robots).
//!
//!     perf stat -e task-clock target-sim/release/examples/episodes 2000 operator

use brids_env::{Arena, OperatorPolicy, ScriptedPolicy};
use brids_geom::ActionSet;
use brids_sim::calibration::calibration_beetle;
use brids_sim::{Env, SimParams, run_scripted};

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let n: u64 = args.get(1).and_then(|s| s.parse().ok()).unwrap_or(2000);
    let which = args.get(2).map(String::as_str).unwrap_or("operator");
    let (robots, policy) = match which {
        "random2" => (2, ScriptedPolicy::Random),
        _ => (1, ScriptedPolicy::Operator(OperatorPolicy::new(26.0))),
    };
    let params = SimParams::default();
    let mut env =
        Env::new(Arena::v1(), params.clone(), robots, ActionSet::paper24()).expect("valid");
    let (mut wins, mut iterations) = (0u32, 0u64);
    for s in 1..=n {
        let beetle = calibration_beetle(&params, s);
        let e = run_scripted(&mut env, &policy, s, &[beetle]).expect("valid calls");
        wins += e.end.is_success() as u32;
        iterations += e.iterations as u64;
    }
    println!(
        "{n} {which} episodes: {wins} successes, {:.1} iterations per episode",
        iterations as f64 / n as f64
    );
}
