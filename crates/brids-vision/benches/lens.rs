//! What undoing the lens costs (figures in docs/BENCHMARKS.md):
//!
//! - `undistort_1000_points`: `distortion::undistort` on 1000 points spread over a
//!   1280 × 960 image (k1 −0.15, k2 0.02).
//! - `track_frame_1280x960_lens` and `…_lens_uncorrected`: the whole tracker on the
//!   same distorted frames (two robots and a beetle, mild noise), with and without the
//!   lens in its configuration, side by side.

use brids_vision::distortion::{centred, undistort};
use brids_vision::{Background, Conditions, Sequence, SequenceSpec, Tracker, TrackerConfig};
use criterion::{Criterion, black_box, criterion_group, criterion_main};
use std::time::Duration;

fn bench(c: &mut Criterion) {
    let lens = centred(-0.15, 0.02, 1280, 960);
    let points: Vec<(f64, f64)> = (0..1000)
        .map(|k| {
            (
                f64::from(k % 40) * 32.0 + 3.0,
                f64::from(k / 40) * 38.0 + 5.0,
            )
        })
        .collect();
    c.bench_function("undistort_1000_points", |b| {
        b.iter(|| {
            let mut s = 0.0;
            for &p in &points {
                let (u, v) = undistort(&lens, black_box(p));
                s += u + v;
            }
            black_box(s)
        })
    });
    let mut spec = SequenceSpec::new(1280, 960, Conditions::MILD).unwrap();
    spec.camera = spec.camera.with_distortion(lens.k1, lens.k2).unwrap();
    let mut seq = Sequence::new(spec.clone(), 42).unwrap();
    let bg = Background::from_image(&seq.background().unwrap());
    let frames: Vec<_> = (0..20).map(|_| seq.next_frame().unwrap().0).collect();
    for (name, with_lens) in [
        ("track_frame_1280x960_lens", true),
        ("track_frame_1280x960_lens_uncorrected", false),
    ] {
        let mut cfg =
            TrackerConfig::new(spec.camera.px_to_cm().unwrap(), 120.0, 90.0, vec![1, 2], 0);
        cfg.distortion = with_lens.then_some(lens);
        let mut tracker = Tracker::new(cfg).unwrap();
        tracker.set_background(bg.clone());
        let mut k = 0usize;
        c.bench_function(name, |b| {
            b.iter(|| {
                k += 1;
                let t = k as f64 / 30.0;
                black_box(tracker.track_frame(&frames[k % frames.len()], t).unwrap())
            })
        });
    }
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(30).measurement_time(Duration::from_secs(6));
    targets = bench
}
criterion_main!(benches);
