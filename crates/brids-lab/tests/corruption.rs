//! Property: damage one file of a finished run directory, of a run stopped mid-way with
//! episode checkpoints, or of a finished sweep (truncate it, flip bytes, duplicate,
//! delete or swap lines, edit a number, empty or delete it); every reader (`open`,
//! `compare`, `resume`, `sweep status`, `merge`, `run`) then either gives the clean
//! result byte for byte or refuses with an error naming the file. Never another result,
//! never a panic, never a hang (tests/common/fuzz.rs, docs/INTEGRITY.md).
//!
//! CI runs `BRIDS_FUZZ_CASES` cases (default 300) from `BRIDS_FUZZ_SEED` (default 1);
//! the long run is `cargo run --release -p brids-lab --example fuzz -- --cases 10000`.

use std::sync::OnceLock;
use std::time::Duration;

#[path = "common/fuzz.rs"]
mod fuzz;

fn env_or(name: &str, default: u64) -> u64 {
    match std::env::var(name) {
        Ok(v) => v
            .parse()
            .unwrap_or_else(|_| panic!("{name}={v} is not a number")),
        Err(_) => default,
    }
}

#[test]
fn every_reader_of_a_damaged_file_gives_the_clean_result_or_names_the_file() {
    static G: OnceLock<fuzz::Goldens> = OnceLock::new();
    let g = G.get_or_init(fuzz::Goldens::make);
    let (seed, cases) = (
        env_or("BRIDS_FUZZ_SEED", 1),
        env_or("BRIDS_FUZZ_CASES", 300),
    );
    let r = fuzz::fuzz(g, seed, 0..cases, Duration::from_secs(60), |_, _| {});
    assert!(
        r.failures.is_empty(),
        "{} of {} cases failed (rerun one with BRIDS_FUZZ_SEED={seed} and the case's \
         index, or the example with --seed {seed} --first I --cases 1):\n{}",
        r.failures.len(),
        r.cases,
        r.failures.join("\n")
    );
    // The cases reached every target and both outcomes.
    assert_eq!(r.by_target.len(), 3, "{:?}", r.by_target);
    assert!(r.refused > 0 && r.reproduced > 0, "{r:?}");
}
