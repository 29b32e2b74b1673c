//! The corruption fuzzer's long run (docs/INTEGRITY.md):
//!
//! ```text
//! cargo run --release -p brids-lab --example fuzz -- --cases 10000 [--seed S] [--first I] [--timeout-s T]
//! ```
//!
//! Runs cases I..I+N of the fuzzing run seeded S (the CI test runs 0..300 of seed 1),
//! prints progress to stderr every 100 cases and the figures at the end; exits 1 when a
//! case failed (each printed with its seed, file and damage).

use std::sync::OnceLock;
use std::time::{Duration, Instant};

#[path = "../tests/common/fuzz.rs"]
mod fuzz;

fn main() -> std::process::ExitCode {
    let mut args = std::env::args().skip(1);
    let (mut seed, mut first, mut cases, mut timeout_s) = (1u64, 0u64, 1000u64, 60u64);
    while let Some(a) = args.next() {
        let mut value = || -> u64 {
            let v = args.next().unwrap_or_default();
            v.parse().unwrap_or_else(|_| {
                eprintln!("{a} needs a whole number, got `{v}`");
                std::process::exit(2)
            })
        };
        match a.as_str() {
            "--seed" => seed = value(),
            "--first" => first = value(),
            "--cases" => cases = value(),
            "--timeout-s" => timeout_s = value(),
            _ => {
                eprintln!("usage: fuzz [--cases N] [--seed S] [--first I] [--timeout-s T]");
                return std::process::ExitCode::from(2);
            }
        }
    }
    static G: OnceLock<fuzz::Goldens> = OnceLock::new();
    let g = G.get_or_init(fuzz::Goldens::make);
    let start = Instant::now();
    let end = first.saturating_add(cases);
    let mut shown = 0;
    let r = fuzz::fuzz(
        g,
        seed,
        first..end,
        Duration::from_secs(timeout_s),
        |i, r| {
            // Each failure as soon as it is seen (a long run may be stopped).
            for f in &r.failures[shown..] {
                eprintln!("FAIL {f}");
            }
            shown = r.failures.len();
            if (i + 1 - first) % 100 == 0 {
                eprintln!(
                    "{} cases, {} failures, {:.0} s",
                    i + 1 - first,
                    r.failures.len(),
                    start.elapsed().as_secs_f64()
                );
            }
        },
    );
    for f in &r.failures {
        println!("FAIL {f}");
    }
    println!(
        "seed {seed}, cases {first}..{end}: {} cases ({:?}), {} reader calls refused naming the file, {} gave the clean result, {} failures (panics, hangs, other numbers, unnamed refusals), {:.0} s",
        r.cases,
        r.by_target,
        r.refused,
        r.reproduced,
        r.failures.len(),
        start.elapsed().as_secs_f64()
    );
    if r.failures.is_empty() {
        std::process::ExitCode::SUCCESS
    } else {
        std::process::ExitCode::from(1)
    }
}
