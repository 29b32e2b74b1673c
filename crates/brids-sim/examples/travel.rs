//! Travel statistics of the planner: the share of iterations that hit the travel time
//! limit (`robot.max_travel_s`), the share in which some robot did not reach its point,
//! mean travel time, and the wall time per episode on this thread.
//!
//!     cargo run --release -p brids-sim --example travel -- [episodes] [robots] [operator|random]
//!
//! `BRIDS_SIM_CONFIG=path.toml` replaces the default simulator parameters.

use brids_env::{Actor, Arena, OperatorPolicy, Scripted, ScriptedPolicy};
use brids_geom::ActionSet;
use brids_sim::calibration::calibration_beetle;
use brids_sim::{Env, SimParams};

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let n: u64 = args.get(1).and_then(|s| s.parse().ok()).unwrap_or(1000);
    let robots: usize = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(2);
    let which = args.get(3).map(String::as_str).unwrap_or("random");
    let params = match std::env::var("BRIDS_SIM_CONFIG") {
        Ok(path) => SimParams::from_toml_file(path).unwrap_or_else(|e| {
            eprintln!("{e}");
            std::process::exit(2)
        }),
        Err(_) => SimParams::default(),
    };
    let policy = match which {
        "operator" => ScriptedPolicy::Operator(OperatorPolicy::new(26.0)),
        _ => ScriptedPolicy::Random,
    };
    let limit = params.robot.max_travel_s;
    let mut env =
        Env::new(Arena::v1(), params.clone(), robots, ActionSet::paper24()).expect("valid");
    let (mut iters, mut at_limit, mut short, mut travel, mut wins) = (0u64, 0u64, 0u64, 0.0, 0u64);
    let mut short_by_robot = vec![0u64; robots];
    let mut travels: Vec<f64> = Vec::new();
    let t0 = std::time::Instant::now();
    for s in 1..=n {
        let beetle = calibration_beetle(&params, s);
        let mut actor = Scripted::new(policy.clone(), ActionSet::paper24(), 15.0);
        let Ok(()) = actor.start_episode(s ^ 0x9E37_79B9_7F4A_7C15);
        let mut obs = env.reset(s, &[beetle]).expect("valid");
        let mut actions = vec![0; robots];
        loop {
            let Ok(()) = actor.act(&obs, &mut actions);
            let step = env.step(&actions).expect("valid");
            // Iterations cut short by the episode's end during travel are not counted.
            if step.status.end_reason().is_none() || step.spray_s > 0.0 {
                iters += 1;
                travel += step.travel_s;
                travels.push(step.travel_s);
                at_limit += (step.travel_s >= limit - 1e-6) as u64;
                short += step.arrived.iter().any(|a| !a) as u64;
                for (k, a) in step.arrived.iter().enumerate() {
                    short_by_robot[k] += !a as u64;
                }
            }
            obs = step.observation;
            if let Some(e) = step.status.end_reason() {
                wins += e.is_success() as u64;
                break;
            }
        }
    }
    let wall = t0.elapsed().as_secs_f64();
    println!(
        "{n} {which} episodes, {robots} robots: success {:.1} %, {:.1} iterations/episode, \
         travel limit hit in {:.2} % of iterations, some robot short of its point in {:.2} %, \
         mean travel {:.2} s, {:.3} ms/episode wall; short per robot {:?}",
        100.0 * wins as f64 / n as f64,
        iters as f64 / n as f64,
        100.0 * at_limit as f64 / iters as f64,
        100.0 * short as f64 / iters as f64,
        travel / iters as f64,
        1000.0 * wall / n as f64,
        short_by_robot
            .iter()
            .map(|&c| format!("{:.2} %", 100.0 * c as f64 / iters as f64))
            .collect::<Vec<_>>()
    );
    travels.sort_by(f64::total_cmp);
    let q = |p: f64| travels[((travels.len() - 1) as f64 * p).round() as usize];
    let long: f64 = travels.iter().filter(|&&t| t > 10.0).sum();
    println!(
        "travel per iteration: median {:.1} s, 90th percentile {:.1} s, 99th {:.1} s; \
         iterations over 10 s: {:.1} % of iterations, {:.1} % of all travel time",
        q(0.5),
        q(0.9),
        q(0.99),
        100.0 * travels.iter().filter(|&&t| t > 10.0).count() as f64 / travels.len() as f64,
        100.0 * long / travel
    );
}
