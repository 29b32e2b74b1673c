//! Usage: grid_timer FILE.fcl GRID.csv PASSES
//!
//! GRID.csv has a header naming the system's inputs (any order) and one point per line.
//! Prints `brids-grid ns_per_eval_median=<x> evals_per_pass=<n> passes=<r>`: the median over
//! passes of (pass wall time / points), the statistic fuzzylite_reward.cpp prints.

use std::hint::black_box;
use std::process::ExitCode;
use std::time::Instant;

use brids_fuzzy::{Evaluator, FuzzySystem};

fn run() -> Result<String, String> {
    let args: Vec<String> = std::env::args().collect();
    let [_, fcl, grid, passes] = args.as_slice() else {
        return Err("usage: grid_timer FILE.fcl GRID.csv PASSES".into());
    };
    let passes: usize = passes
        .parse()
        .map_err(|e| format!("PASSES `{passes}`: {e}"))?;
    let text = std::fs::read_to_string(fcl).map_err(|e| format!("{fcl}: {e}"))?;
    let system = FuzzySystem::from_fcl_str(&text).map_err(|e| format!("{fcl}: {e}"))?;
    let grid_text = std::fs::read_to_string(grid).map_err(|e| format!("{grid}: {e}"))?;
    let mut lines = grid_text.lines();
    let header: Vec<&str> = lines
        .next()
        .ok_or_else(|| format!("{grid}: empty"))?
        .split(',')
        .collect();
    // Column j of the file feeds input slot[j] of the system.
    let slot: Vec<usize> = header
        .iter()
        .map(|name| {
            system
                .input_index(name)
                .ok_or_else(|| format!("{grid}: `{name}` is not an input of {fcl}"))
        })
        .collect::<Result<_, _>>()?;
    let n_inputs = slot.len();
    let mut points: Vec<f64> = Vec::new();
    for (i, line) in lines.enumerate() {
        if line.is_empty() {
            continue;
        }
        let mut row = vec![0.0; n_inputs];
        let fields: Vec<&str> = line.split(',').collect();
        if fields.len() != n_inputs {
            return Err(format!("{grid}:{}: expected {n_inputs} fields", i + 2));
        }
        for (j, f) in fields.iter().enumerate() {
            row[slot[j]] = f
                .parse()
                .map_err(|e| format!("{grid}:{}: `{f}`: {e}", i + 2))?;
        }
        points.extend_from_slice(&row);
    }
    let n_points = points.len() / n_inputs.max(1);
    if n_points == 0 {
        return Err(format!("{grid}: no points"));
    }
    let mut evaluator = Evaluator::new(system);
    let mut per_eval_ns = Vec::with_capacity(passes.max(1));
    for _ in 0..passes.max(1) {
        let t0 = Instant::now();
        for x in points.chunks_exact(n_inputs) {
            let _ = black_box(evaluator.evaluate(black_box(x)));
        }
        per_eval_ns.push(t0.elapsed().as_nanos() as f64 / n_points as f64);
    }
    per_eval_ns.sort_by(f64::total_cmp);
    let median = per_eval_ns[per_eval_ns.len() / 2];
    Ok(format!(
        "brids-grid ns_per_eval_median={median:.1} evals_per_pass={n_points} passes={}",
        per_eval_ns.len()
    ))
}

fn main() -> ExitCode {
    match run() {
        Ok(line) => {
            println!("{line}");
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("grid_timer: {e}");
            ExitCode::FAILURE
        }
    }
}
