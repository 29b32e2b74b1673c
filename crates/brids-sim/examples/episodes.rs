//! Runs N scripted-operator episodes (26 cm, one robot, arena_v1) on one thread and
//! prints the success count: a fixed workload for `perf stat` when the machine is too
//! busy for criterion's wall-clock figures to mean much.
//!
//!     perf stat -e task-clock cargo run --release -p brids-sim --example episodes -- 2000

use brids_sim::calibration::run_batch;
use brids_sim::{Arena, OperatorPolicy, Scripted, SimParams};

fn main() {
    let n: u64 = std::env::args()
        .nth(1)
        .and_then(|s| s.parse().ok())
        .unwrap_or(2000);
    let policy = Scripted::Operator(OperatorPolicy::new(26.0));
    let stats =
        run_batch(&Arena::v1(), &SimParams::default(), &policy, 1..n + 1).expect("valid calls");
    println!(
        "{n} operator episodes: {:.1} % success, {:.1} iterations per success",
        100.0 * stats.success(),
        stats.mean_success_iterations()
    );
}
