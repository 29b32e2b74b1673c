//! One evaluation of each shipped system (SPEC §6 reward, §8 expertise), with inputs
//! cycling over a fixed pseudo-random set so that branch prediction cannot learn one
//! point.

use brids_fuzzy::{Evaluator, FuzzySystem};
use criterion::{Criterion, black_box, criterion_group, criterion_main};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn load(name: &str) -> FuzzySystem {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../configs/fis")
        .join(name);
    FuzzySystem::from_fcl_file(&path).expect("shipped FCL is valid")
}

fn bench(c: &mut Criterion) {
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let reward_points: Vec<[f64; 2]> = (0..1024)
        .map(|_| [rng.random_range(-10.0..10.0), rng.random_range(-10.0..10.0)])
        .collect();
    let expertise_points: Vec<[f64; 3]> = (0..1024)
        .map(|_| {
            [
                rng.random_range(-1.0..1.0),
                rng.random_range(0.0..1.0),
                rng.random_range(0.0..1.0),
            ]
        })
        .collect();

    let mut reward = Evaluator::new(load("reward.fcl"));
    let mut k = 0;
    c.bench_function("reward_fis", |b| {
        b.iter(|| {
            k = (k + 1) & 1023;
            let r = reward
                .evaluate(black_box(&reward_points[k]))
                .expect("valid input");
            black_box(r[0])
        })
    });
    let mut expertise = Evaluator::new(load("expertise.fcl"));
    c.bench_function("expertise_fis", |b| {
        b.iter(|| {
            k = (k + 1) & 1023;
            let r = expertise
                .evaluate(black_box(&expertise_points[k]))
                .expect("valid input");
            black_box(r[0])
        })
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
