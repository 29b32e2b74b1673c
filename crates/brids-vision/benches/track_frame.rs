//! Criterion benchmarks of brids-vision (figures in docs/BENCHMARKS.md).
//!
//! - `track_frame_1280x960`: one frame, two robots and a beetle, mild noise, through
//!   the whole tracker (AprilTag detection at decimate 2, robot poses, foreground,
//!   blob, moments, head/tail, background update). Target ≤ 33 ms (30 frames/s) on
//!   one core.
//! - `detect_tags_1280x960`: the AprilTag library alone, for attribution.
//! - After criterion, a latency pass prints the median and 99th percentile of 300
//!   frames, wall clock and this thread's CPU time (the sandbox shares 2 cores).

use brids_vision::{
    Background, Conditions, Sequence, SequenceSpec, TagDetector, TagSettings, Tracker,
    TrackerConfig,
};
use criterion::{Criterion, black_box, criterion_group, criterion_main};
use image::GrayImage;
use std::time::{Duration, Instant};

fn thread_cpu_ns() -> u128 {
    let t = rustix::time::clock_gettime(rustix::time::ClockId::ThreadCPUTime);
    t.tv_sec as u128 * 1_000_000_000 + t.tv_nsec as u128
}

struct Setup {
    frames: Vec<(GrayImage, f64)>,
    tracker: Tracker,
}

fn setup() -> Setup {
    let spec = SequenceSpec::new(1280, 960, Conditions::MILD).unwrap();
    let cfg = TrackerConfig::new(
        spec.camera.px_to_cm().unwrap(),
        120.0,
        90.0,
        spec.robot_markers.clone(),
        0,
    );
    let mut seq = Sequence::new(spec, 42).unwrap();
    let mut tracker = Tracker::new(cfg).unwrap();
    tracker.set_background(Background::from_image(&seq.background().unwrap()));
    let frames = (0..30)
        .map(|_| {
            let (img, t) = seq.next_frame().unwrap();
            (img, t.t_s)
        })
        .collect();
    Setup { frames, tracker }
}

fn bench(c: &mut Criterion) {
    let Setup {
        frames,
        mut tracker,
    } = setup();
    let mut k = 0usize;
    c.bench_function("track_frame_1280x960", |b| {
        b.iter(|| {
            let (img, t) = &frames[k % frames.len()];
            k += 1;
            black_box(
                tracker
                    .track_frame(img, *t + (k / frames.len()) as f64)
                    .unwrap(),
            )
        })
    });
    let mut detector = TagDetector::new(TagSettings::default()).unwrap();
    c.bench_function("detect_tags_1280x960", |b| {
        b.iter(|| black_box(detector.detect(&frames[0].0).unwrap()))
    });
    latency(&frames, &mut tracker);
}

/// Median and p99 per frame over 300 frames, wall and thread CPU.
fn latency(frames: &[(GrayImage, f64)], tracker: &mut Tracker) {
    let (mut wall, mut cpu) = (Vec::new(), Vec::new());
    for k in 0..300 {
        let (img, t) = &frames[k % frames.len()];
        let (w0, c0) = (Instant::now(), thread_cpu_ns());
        black_box(
            tracker
                .track_frame(img, *t + (k / frames.len()) as f64)
                .unwrap(),
        );
        cpu.push(Duration::from_nanos((thread_cpu_ns() - c0) as u64));
        wall.push(w0.elapsed());
    }
    let q = |v: &mut Vec<Duration>, p: f64| {
        v.sort();
        v[((p * v.len() as f64).ceil() as usize).clamp(1, v.len()) - 1]
    };
    println!(
        "track_frame 1280x960 over 300 frames: wall median {:.2?} p99 {:.2?}; thread CPU median {:.2?} p99 {:.2?}",
        q(&mut wall, 0.5),
        q(&mut wall, 0.99),
        q(&mut cpu, 0.5),
        q(&mut cpu, 0.99)
    );
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(30).measurement_time(Duration::from_secs(8));
    targets = bench
}
criterion_main!(benches);
