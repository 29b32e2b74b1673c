//! Prints docs/BENCHMARKS.md's table of the tracker's detector settings at 1280 × 960:
//! per setting, the time of a whole `track_frame` (wall clock and thread CPU, median and
//! 99th percentile) and its accuracy against the synthetic camera's truth (mild
//! conditions, two robots and a beetle, a saved background). The settings run side by
//! side, frame by frame, each with a tracker of its own, so they share the machine's
//! load. `cargo run --release -p brids-vision --features apriltag --example
//! live_settings [FRAMES_PER_SEED [DECIMATE:BLUR:THREADS ...]]` (default 150 frames,
//! three seeds, the settings below).

use brids_vision::{
    Accuracy, Background, Conditions, Sequence, SequenceSpec, TagSettings, Tracker, TrackerConfig,
};
use std::time::Instant;

fn thread_cpu_ms() -> f64 {
    let t = rustix::time::clock_gettime(rustix::time::ClockId::ThreadCPUTime);
    t.tv_sec as f64 * 1e3 + t.tv_nsec as f64 / 1e6
}

/// The value at quantile `q` of sorted `v`.
fn at(v: &mut [f64], q: f64) -> f64 {
    v.sort_by(f64::total_cmp);
    v[((v.len() - 1) as f64 * q).round() as usize]
}

/// `DECIMATE:BLUR:THREADS`.
fn setting(a: &str) -> (f32, f32, usize) {
    let v: Vec<&str> = a.split(':').collect();
    assert_eq!(v.len(), 3, "{a}: want DECIMATE:BLUR:THREADS");
    (
        v[0].parse().expect("decimate"),
        v[1].parse().expect("blur"),
        v[2].parse().expect("threads"),
    )
}

struct Row {
    name: String,
    wall_ms: Vec<f64>,
    cpu_ms: Vec<f64>,
    acc: Accuracy,
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let frames: usize = args
        .first()
        .map(|a| a.parse().expect("frames per seed"))
        .unwrap_or(150);
    let given: Vec<(f32, f32, usize)> = args.iter().skip(1).map(|a| setting(a)).collect();
    let defaults = vec![
        (2.0, 0.8, 1),
        (2.0, 0.8, 2),
        (3.0, 0.0, 1),
        (3.0, 0.8, 1),
        (3.0, 0.8, 2),
        (4.0, 0.0, 1),
        (4.0, 0.8, 1),
    ];
    let settings = if given.is_empty() { defaults } else { given };
    let mut rows: Vec<Row> = settings
        .iter()
        .map(|&(d, s, t)| Row {
            name: format!("decimate {d}, blur {s} px, {t} thread(s)"),
            wall_ms: Vec::new(),
            cpu_ms: Vec::new(),
            acc: Accuracy::default(),
        })
        .collect();
    for seed in 1..=3 {
        let spec = SequenceSpec::new(1280, 960, Conditions::MILD).unwrap();
        let mut trackers: Vec<Tracker> = settings
            .iter()
            .map(|&(decimate, sigma, threads)| {
                let mut cfg = TrackerConfig::new(
                    spec.camera.px_to_cm().unwrap(),
                    120.0,
                    90.0,
                    spec.robot_markers.clone(),
                    0,
                );
                cfg.tags = TagSettings {
                    decimate,
                    sigma,
                    threads,
                    ..TagSettings::default()
                };
                Tracker::new(cfg).unwrap()
            })
            .collect();
        let mut seq = Sequence::new(spec, seed).unwrap();
        let bg = seq.background().unwrap();
        for t in &mut trackers {
            t.set_background(Background::from_image(&bg));
        }
        for _ in 0..frames {
            let (img, truth) = seq.next_frame().unwrap();
            for (t, row) in trackers.iter_mut().zip(&mut rows) {
                let (w0, c0) = (Instant::now(), thread_cpu_ms());
                let track = t.track_frame(&img, truth.t_s).unwrap();
                row.cpu_ms.push(thread_cpu_ms() - c0);
                row.wall_ms.push(w0.elapsed().as_secs_f64() * 1e3);
                row.acc.add(&truth, &track);
            }
        }
    }
    println!(
        "| setting | wall median / p99 ms | thread CPU median / p99 ms | robot det. | robot pos. p95 / max cm | swaps | beetle det. | beetle pos. p95 cm |"
    );
    println!("|---|---|---|---|---|---|---|---|");
    for mut r in rows {
        let q = Accuracy::quantile;
        println!(
            "| {} | {:.1} / {:.1} | {:.1} / {:.1} | {:.3} | {:.3} / {:.3} | {} | {:.3} | {:.3} |",
            r.name,
            at(&mut r.wall_ms, 0.5),
            at(&mut r.wall_ms, 0.99),
            at(&mut r.cpu_ms, 0.5),
            at(&mut r.cpu_ms, 0.99),
            r.acc.robot_detection_rate(),
            q(&r.acc.robot_pos_cm, 0.95),
            q(&r.acc.robot_pos_cm, 1.0),
            r.acc.identity_swaps,
            r.acc.beetle_detection_rate(),
            q(&r.acc.beetle_pos_cm, 0.95),
        );
    }
}
