//! The tracker against the synthetic camera's exact truth.

use brids_vision::{
    Accuracy, Background, Conditions, Sequence, SequenceSpec, Tracker, TrackerConfig,
};

fn run(conditions: Conditions, seed: u64, frames: usize, w: u32, h: u32) -> Accuracy {
    let spec = SequenceSpec::new(w, h, conditions).unwrap();
    let px_to_cm = spec.camera.px_to_cm().unwrap();
    let markers = spec.robot_markers.clone();
    let mut seq = Sequence::new(spec, seed).unwrap();
    let mut tracker = Tracker::new(TrackerConfig::new(px_to_cm, 120.0, 90.0, markers, 0)).unwrap();
    tracker.set_background(Background::from_image(&seq.background().unwrap()));
    let mut acc = Accuracy::default();
    for _ in 0..frames {
        let (img, truth) = seq.next_frame().unwrap();
        let track = tracker.track_frame(&img, truth.t_s).unwrap();
        acc.add(&truth, &track);
    }
    acc
}

fn summary(a: &Accuracy) -> String {
    format!(
        "robot det {:.3} p95 pos {:.3} cm head {:.2}°; beetle det {:.3} p95 pos {:.3} cm head {:.1}° flips {:.3} swaps {}",
        a.robot_detection_rate(),
        Accuracy::quantile(&a.robot_pos_cm, 0.95),
        Accuracy::quantile(&a.robot_heading_deg, 0.95),
        a.beetle_detection_rate(),
        Accuracy::quantile(&a.beetle_pos_cm, 0.95),
        Accuracy::quantile(&a.beetle_heading_deg, 0.95),
        a.beetle_flip_share(),
        a.identity_swaps
    )
}

#[test]
fn probe_accuracy() {
    for (name, c) in [
        ("clean", Conditions::CLEAN),
        ("mild", Conditions::MILD),
        ("noisy", Conditions::NOISY),
    ] {
        for seed in [1, 2] {
            let a = run(c, seed, 60, 1280, 960);
            eprintln!("{name} seed {seed}: {}", summary(&a));
        }
    }
}
