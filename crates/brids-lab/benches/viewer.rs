//! `replay_html` and `episode_svg`: writing the replay and the picture of a typical
//! episode (Experiment B, replication 0, episode 3 of run seed 1: 21 iterations, 47 kB of HTML, the
//! median of replication 0 of A and B), from the recorded episode in memory. The issue's
//! budget for the replay is 50 ms.

use brids_lab::preset;
use brids_lab::viewer::{self, episode_svg, replay_html};
use criterion::{Criterion, criterion_group, criterion_main};
use std::hint::black_box;

fn bench(c: &mut Criterion) {
    let root = preset::repo_root();
    let path = preset::find_preset("B", &root).expect("preset exists");
    let p = preset::load(&path, &[], &root).expect("preset loads");
    let rec = viewer::record_episode(&p, 1, 0, 3).expect("episode runs");
    let view = rec.view();
    c.bench_function("replay_html_typical_episode", |b| {
        b.iter(|| black_box(replay_html::replay_html(&view)))
    });
    c.bench_function("episode_svg_typical_episode_8_frames", |b| {
        b.iter(|| black_box(episode_svg::episode_svg(&view, 8)))
    });
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(20);
    targets = bench
}
criterion_main!(benches);
