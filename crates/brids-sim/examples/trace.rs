//! Prints one operator episode iteration by iteration (for inspecting the model).
//!
//!     cargo run --release -p brids-sim --example trace -- [seed] [distance_cm]

use brids_env::{Actor, Arena, OperatorPolicy, Scripted};
use brids_geom::ActionSet;
use brids_sim::{BeetleTraits, Env, SimParams};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let seed: u64 = args.get(1).and_then(|s| s.parse().ok()).unwrap_or(1);
    let dist: f64 = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(26.0);
    let params = SimParams::default();
    let mut trng = ChaCha8Rng::seed_from_u64(seed.wrapping_mul(0x2545_F491_4F6C_DD1D));
    let beetle = BeetleTraits::draw(params.beetle(), &mut trng);
    println!("traits: {beetle:?}");
    let mut env = Env::new(Arena::v1(), params, 1, ActionSet::paper24()).expect("1 robot");
    let mut op = Scripted::operator(OperatorPolicy::new(dist), ActionSet::paper24(), 15.0);
    let Ok(()) = op.start_episode(seed ^ 0x9E37_79B9_7F4A_7C15);
    let mut obs = env.reset(seed, &[beetle]).expect("one beetle");
    let mut a = [0];
    loop {
        let Ok(()) = op.act(&obs, &mut a);
        let before = env.beetle_behaviour(0).expect("beetle");
        let step = env.step(&a).expect("valid");
        let b = step.t_e().beetles[0];
        println!(
            "it {:2} t {:6.1} a {:2} field {} {:?}->{:?} beetle ({:5.1},{:5.1}) h {:6.1} robot ({:5.1},{:5.1}) travel {:4.1} arrived {:?} clamped {:?} shocks {}",
            step.observation.iteration,
            step.t_e().time_s,
            a[0],
            obs.now.beetles[0].field,
            before,
            env.beetle_behaviour(0).expect("beetle"),
            b.pose.pos.x,
            b.pose.pos.y,
            b.pose.heading_rad.to_degrees(),
            step.t_e().robots[0].pos.x,
            step.t_e().robots[0].pos.y,
            step.travel_s,
            step.arrived,
            step.clamped,
            step.shocks
        );
        obs = step.observation;
        if let Some(e) = step.status.end_reason() {
            println!("end: {e:?}");
            break;
        }
    }
}
