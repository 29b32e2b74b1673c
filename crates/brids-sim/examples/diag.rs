//! Diagnostics for calibration: behaviour-state time shares and end reasons, split by
//! motivated and unmotivated beetles, for the operator at a given distance.
//!
//!     cargo run --release -p brids-sim --example diag -- [episodes] [distance_cm]

use brids_env::{Arena, OperatorPolicy, ScriptedPolicy};
use brids_geom::ActionSet;
use brids_sim::{BeetleTraits, Env, SimParams, run_scripted};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use std::collections::BTreeMap;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let n: u64 = args.get(1).and_then(|s| s.parse().ok()).unwrap_or(300);
    let dist: f64 = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(26.0);
    let params = match std::env::var("BRIDS_SIM_CONFIG") {
        Ok(path) => SimParams::from_toml_file(path).unwrap_or_else(|e| {
            eprintln!("{e}");
            std::process::exit(2)
        }),
        Err(_) => SimParams::default(),
    };
    let mut env = Env::new(Arena::v1(), params.clone(), 1, ActionSet::paper24()).expect("1 robot");
    env.set_recording(true);
    let policy = ScriptedPolicy::Operator(OperatorPolicy::new(dist));
    let mut ends: BTreeMap<(bool, &str), u32> = BTreeMap::new();
    let mut states: BTreeMap<(bool, &str), u64> = BTreeMap::new();
    let mut iters_by_end: BTreeMap<&str, (u64, u64)> = BTreeMap::new();
    for s in 1..=n {
        let mut trng = ChaCha8Rng::seed_from_u64(s.wrapping_mul(0x2545_F491_4F6C_DD1D));
        let beetle = BeetleTraits::draw(params.beetle(), &mut trng);
        let sum = run_scripted(&mut env, &policy, s, &[beetle]).expect("valid");
        *ends.entry((beetle.motivated, sum.end.name())).or_default() += 1;
        let e = iters_by_end.entry(sum.end.name()).or_default();
        e.0 += sum.iterations as u64;
        e.1 += 1;
        let t = env.take_trajectory().expect("recording");
        if sum.end.name() == "restricted_zone" && std::env::var("DIAG_ZONE").is_ok() {
            let last = t.frames.last().expect("frames");
            let b = last.beetles[0];
            println!(
                "zone seed {s}: motivated {} state {} at ({:.1},{:.1}) h {:.0} phase {:?} robot ({:.1},{:.1})",
                beetle.motivated,
                b.behaviour.name(),
                b.pose.pos.x,
                b.pose.pos.y,
                b.pose.heading_rad.to_degrees(),
                last.phase,
                last.robots[0].pose.pos.x,
                last.robots[0].pose.pos.y
            );
        }
        if beetle.motivated && sum.end.name() == "exhausted" && std::env::var("DIAG_SHOW").is_ok() {
            let last = t.frames.last().expect("frames");
            let hidden = t
                .frames
                .iter()
                .filter(|f| f.beetles[0].behaviour.name() == "hidden")
                .count();
            let b = last.beetles[0].pose;
            let r = last.robots[0].pose;
            println!(
                "seed {s}: rho {:.2} tau_wake {:.0} kappa {:.2} d* {:.1} | hidden share {:.2} | beetle ({:.0},{:.0}) h {:.0} robot ({:.0},{:.0}) dist {:.1} bearing {:.0}",
                beetle.rho,
                beetle.tau_wake_s,
                beetle.kappa,
                beetle.d_star_cm,
                hidden as f64 / t.frames.len() as f64,
                b.pos.x,
                b.pos.y,
                b.heading_rad.to_degrees(),
                r.pos.x,
                r.pos.y,
                b.pos.dist(r.pos),
                b.bearing_to(r.pos).to_degrees()
            );
        }
        for f in &t.frames {
            *states
                .entry((beetle.motivated, f.beetles[0].behaviour.name()))
                .or_default() += 1;
        }
    }
    println!("end reasons (motivated, reason): {ends:?}");
    for m in [true, false] {
        let tot: u64 = states
            .iter()
            .filter(|((mm, _), _)| *mm == m)
            .map(|(_, v)| v)
            .sum();
        let shares: Vec<String> = states
            .iter()
            .filter(|((mm, _), _)| *mm == m)
            .map(|((_, k), v)| format!("{k} {:.1}%", 100.0 * *v as f64 / tot as f64))
            .collect();
        println!("motivated={m}: {}", shares.join(", "));
    }
    for (k, (it, c)) in iters_by_end {
        println!(
            "{k}: {c} episodes, mean {:.1} iterations",
            it as f64 / c as f64
        );
    }
}
