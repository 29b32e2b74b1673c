//! Runs replications 0..N of one preset in memory and prints its successes and iterations:
//! a fixed workload for instruction counts (`valgrind --tool=callgrind`), which the
//! machine's load does not change.
//!
//!     cargo run --release -p brids-lab --example replicate -- B 4

use brids_lab::Experiment;
use brids_lab::preset;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let name = args.get(1).map(String::as_str).unwrap_or("B");
    let n: u32 = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(4);
    let root = preset::repo_root();
    let path = preset::find_preset(name, &root).expect("preset exists");
    let p = preset::load(&path, &[], &root).expect("preset loads");
    let e = Experiment::new(&p).expect("experiment loads");
    let (mut successes, mut iterations) = (0, 0u64);
    for r in 0..n {
        for rec in e.replicate(1, r).expect("runs") {
            successes += rec.success() as u32;
            iterations += u64::from(rec.iterations);
        }
    }
    println!("{name}: {successes} successes, {iterations} iterations in {n} replications");
}
