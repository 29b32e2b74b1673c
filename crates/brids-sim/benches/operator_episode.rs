//! `operator_episode`: one scripted-operator episode on arena_v1 (one robot, default
//! beetle model, fresh traits per seed), one core. Seeds cycle over 256 episodes so the
//! figure is a mean over successes and failures alike. Also `random_episode_2robots`.

use brids_env::{Arena, OperatorPolicy, ScriptedPolicy};
use brids_geom::ActionSet;
use brids_sim::{BeetleTraits, Env, SimParams, run_scripted};
use criterion::{Criterion, criterion_group, criterion_main};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use std::hint::black_box;

fn bench(c: &mut Criterion) {
    let params = SimParams::default();
    let beetles: Vec<BeetleTraits> = (0..256u64)
        .map(|s| BeetleTraits::draw(params.beetle(), &mut ChaCha8Rng::seed_from_u64(s)))
        .collect();
    for (id, n_robots, policy) in [
        (
            "operator_episode",
            1,
            ScriptedPolicy::Operator(OperatorPolicy::new(26.0)),
        ),
        ("random_episode_2robots", 2, ScriptedPolicy::Random),
    ] {
        let mut env =
            Env::new(Arena::v1(), params.clone(), n_robots, ActionSet::paper24()).expect("valid");
        let mut seed = 0u64;
        c.bench_function(id, |b| {
            b.iter(|| {
                seed = (seed + 1) % 256;
                let s = run_scripted(&mut env, &policy, seed, &beetles[seed as usize..][..1])
                    .expect("valid");
                black_box(s)
            })
        });
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);
