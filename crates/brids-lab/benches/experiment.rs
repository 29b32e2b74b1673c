//! `experiment_b`: one 30-episode Experiment B (two learning robots, fuzzy reward,
//! fuzzy-expertise sharing, 24 actions) on the simulator, on the calling thread.
//! Also `experiment_a` beside it, and `default_run_replication`: one replication of
//! every preset of the default run (what one seed of `brids` costs).

use brids_lab::Experiment;
use brids_lab::preset::{self, DEFAULT_RUN};
use criterion::{Criterion, criterion_group, criterion_main};
use std::hint::black_box;

fn load(name: &str) -> Experiment {
    let root = preset::repo_root();
    let path = preset::find_preset(name, &root).expect("preset exists");
    let p = preset::load(&path, &[], &root).expect("preset loads");
    Experiment::new(&p).expect("experiment loads")
}

fn bench(c: &mut Criterion) {
    let b = load("B");
    let a = load("A");
    let mut r = 0u32;
    c.bench_function("experiment_b", |bench| {
        bench.iter(|| {
            r = r.wrapping_add(1);
            black_box(b.replicate(1, r % 64).expect("runs"))
        })
    });
    c.bench_function("experiment_a", |bench| {
        bench.iter(|| {
            r = r.wrapping_add(1);
            black_box(a.replicate(1, r % 64).expect("runs"))
        })
    });
    let all: Vec<Experiment> = DEFAULT_RUN.iter().map(|n| load(n)).collect();
    c.bench_function("default_run_replication", |bench| {
        bench.iter(|| {
            r = r.wrapping_add(1);
            for e in &all {
                black_box(e.replicate(1, r % 64).expect("runs"));
            }
        })
    });
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(20);
    targets = bench
}
criterion_main!(benches);
