//! The halt latency (docs/LIVE.md, "Every trigger's stop, timed"): each fault that must
//! stop every robot, run N times through the fake lab's real protocols at time scale 1
//! (wall clock is experiment clock), and the median, 99th percentile and maximum of
//! the time from the fault's first detectable moment to the last robot's wheel stop
//! and pump off as the fake lab received them. The goal: p99 ≤ 100 ms for every fault.
//!
//! ```text
//! cargo bench -p brids-live --bench halt_latency                       # 20 trials each
//! cargo bench -p brids-live --bench halt_latency -- --trials 5 --only silent_link,interrupt
//! ```
//!
//! Trials run one at a time (each starts its own fake lab), about 4 s each. Output: a
//! Markdown table on stdout, one line per trial on stderr as it ends.

// The fake-lab tests' own harness and faults (each takes part of them).
#[allow(dead_code)]
#[path = "../tests/support/fake_lab_rig.rs"]
mod fake_lab_rig;
#[allow(dead_code)]
#[path = "../tests/support/halt_faults.rs"]
mod halt_faults;
#[path = "../tests/support/small_disk.rs"]
mod small_disk;

use halt_faults::{Fault, Timing};
use std::time::Duration;

/// The p-th quantile (0 to 1) of sorted `v`, by the nearest rank (so with 20 trials
/// the 99th percentile is the largest).
fn quantile(sorted: &[f64], p: f64) -> f64 {
    let rank = (p * sorted.len() as f64).ceil() as usize;
    sorted[rank.clamp(1, sorted.len()) - 1]
}

struct Args {
    trials: usize,
    only: Vec<Fault>,
    scale: f64,
}

fn args() -> Result<Args, String> {
    let mut a = Args {
        trials: 20,
        only: Fault::ALL.to_vec(),
        scale: 1.0,
    };
    let mut it = std::env::args().skip(1);
    while let Some(arg) = it.next() {
        let mut value = |name: &str| it.next().ok_or(format!("{name} needs a value"));
        match arg.as_str() {
            "--trials" => {
                a.trials = (value("--trials")?.parse()).map_err(|e| format!("--trials: {e}"))?;
            }
            "--scale" => {
                a.scale = (value("--scale")?.parse()).map_err(|e| format!("--scale: {e}"))?;
            }
            "--only" => {
                let names = value("--only")?;
                a.only = (names.split(','))
                    .map(|n| {
                        (Fault::ALL.into_iter().find(|f| f.name() == n))
                            .ok_or(format!("--only: no fault {n:?}"))
                    })
                    .collect::<Result<_, _>>()?;
            }
            // cargo bench passes --bench to every bench binary.
            "--bench" => {}
            other => return Err(format!("unknown argument {other:?}")),
        }
    }
    if a.trials == 0 {
        return Err("--trials: at least 1".into());
    }
    Ok(a)
}

fn main() {
    let a = match args() {
        Ok(a) => a,
        Err(e) => {
            eprintln!("halt_latency: {e}");
            std::process::exit(2);
        }
    };
    // At 1 × the lab's faults come 3 s after its start (the reset is over by then),
    // the key and the flag 1 s into the episode.
    let timing = Timing {
        scale: a.scale,
        lab_s: 3.0 * a.scale,
        after_reset: Duration::from_secs(1),
    };
    println!(
        "| fault | trials | median ms | p99 ms | max ms | ended otherwise |\n| --- | --- | --- | --- | --- | --- |"
    );
    for fault in &a.only {
        let mut late_ms = Vec::with_capacity(a.trials);
        let mut other = Vec::new();
        for trial in 0..a.trials {
            // Every robot's stop and pump off were received, and nothing moved it
            // after (`stop_delays_s` panics otherwise).
            let run = halt_faults::run(*fault, timing);
            if run.abort.kind != fault.kind() {
                // Another rule stopped the episode first (a loaded machine's tracker
                // thread late by more than the stale limit): not this fault's trial.
                eprintln!(
                    "{} trial {}: ended as {:?} ({})",
                    fault.name(),
                    trial + 1,
                    run.abort.kind,
                    run.abort.detail
                );
                other.push(format!("{:?}", run.abort.kind));
                continue;
            }
            let ms = run.latency_s() * 1e3;
            eprintln!("{} trial {}: {ms:.1} ms", fault.name(), trial + 1);
            late_ms.push(ms);
        }
        if late_ms.is_empty() {
            println!(
                "| `{}` | 0 | – | – | – | {} |",
                fault.name(),
                other.join(", ")
            );
            continue;
        }
        late_ms.sort_by(f64::total_cmp);
        println!(
            "| `{}` | {} | {:.1} | {:.1} | {:.1} | {} |",
            fault.name(),
            late_ms.len(),
            quantile(&late_ms, 0.5),
            quantile(&late_ms, 0.99),
            late_ms[late_ms.len() - 1],
            if other.is_empty() {
                "–".to_string()
            } else {
                other.join(", ")
            },
        );
    }
}
