//! Runs many learner steps in a plain loop, for load-independent timing with
//! `perf stat -e task-clock` (docs/BENCHMARKS.md):
//!
//!     cargo build --release -p brids-learn --example step_loop
//!     perf stat -e task-clock target/release/examples/step_loop step 2000000
//!
//! Modes: `select` (selection only), `step` (select + observe with the paper's fuzzy
//! reward). Run from the repository root (it reads configs/fis/*.fcl).

use brids_env::{BeetleObs, Snapshot};
use brids_geom::{Pose, Vec2};
use brids_learn::{FisModels, LearnerParams, StepReport, Team};
use std::process::ExitCode;

fn main() -> ExitCode {
    let mut args = std::env::args().skip(1);
    let mode = args.next().unwrap_or_else(|| "step".into());
    let n: usize = match args.next().map(|s| s.parse()) {
        None => 1_000_000,
        Some(Ok(n)) => n,
        Some(Err(e)) => {
            eprintln!("step count: {e}");
            return ExitCode::FAILURE;
        }
    };
    if mode != "select" && mode != "step" {
        eprintln!("mode must be `select` or `step`, not `{mode}`");
        return ExitCode::FAILURE;
    }
    let params = LearnerParams::paper();
    let run = || -> Result<f64, brids_learn::LearnError> {
        let models = FisModels::load(&params)?;
        let mut team = Team::new(params.clone(), &models, 1)?;
        let situations = situations();
        let masks = vec![vec![true; 24]; 2];
        let mut actions = vec![0; 2];
        let mut report = StepReport::default();
        let mut checksum = 0.0;
        for i in 0..n {
            let (start, ts, te) = &situations[i % situations.len()];
            team.select_into(start, &masks, &mut actions)?;
            if mode == "step" {
                team.observe_into(ts, te, &actions, false, &mut report)?;
                checksum += report.rewards[0];
            }
            checksum += actions[1] as f64;
        }
        Ok(checksum)
    };
    match run() {
        Ok(c) => {
            println!("{n} {mode} iterations, checksum {c}");
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("{e}");
            ExitCode::FAILURE
        }
    }
}

/// The benchmark's sixteen situations (start, t_s, t_e).
fn situations() -> Vec<(Snapshot, Snapshot, Snapshot)> {
    (0..16)
        .map(|i| {
            let f = i as f64;
            let h = f * 0.7;
            let beetle = Pose::new(30.0 + 3.0 * f, 20.0 + 2.0 * f, h);
            let view = |pose: Pose| BeetleObs {
                pose,
                field: i % 4,
                subgoal: Vec2::new(90.0, 72.0),
            };
            let robots = vec![Pose::new(10.0, 10.0, 0.0), Pose::new(80.0, 60.0, 1.0)];
            let at_spray = vec![
                Pose::new(
                    beetle.pos.x + 23.0 * h.cos(),
                    beetle.pos.y + 23.0 * h.sin(),
                    0.0,
                ),
                Pose::new(beetle.pos.x - 26.0, beetle.pos.y, 0.0),
            ];
            let moved = Pose::new(
                beetle.pos.x + (f - 8.0) * 0.9 * h.cos(),
                beetle.pos.y + (f - 8.0) * 0.9 * h.sin(),
                h + 0.3,
            );
            (
                Snapshot {
                    time_s: 0.0,
                    beetles: vec![view(beetle)],
                    robots,
                },
                Snapshot {
                    time_s: 0.0,
                    beetles: vec![view(beetle)],
                    robots: at_spray.clone(),
                },
                Snapshot {
                    time_s: 0.0,
                    beetles: vec![view(moved)],
                    robots: at_spray,
                },
            )
        })
        .collect()
}
