//! Prints docs/VISION.md's accuracy table: the tracker on synthetic sequences against
//! exact truth. `cargo run --release -p brids-vision --example accuracy_table`.

use brids_vision::{Accuracy, Conditions, SequenceSpec, Tracker, TrackerConfig, score};

fn main() {
    let harsh = Conditions {
        noise_sigma: 12.0,
        blur_px: 1.5,
        vignette: 0.4,
        gradient: 0.3,
        ..Conditions::NOISY
    };
    let rows: [(&str, Conditions, u32, f64); 6] = [
        ("clean", Conditions::CLEAN, 1280, 0.0),
        ("mild", Conditions::MILD, 1280, 0.0),
        ("noisy", Conditions::NOISY, 1280, 0.0),
        ("noisy, keystone 0.05", Conditions::NOISY, 1280, 0.05),
        ("noisy, 640 × 480", Conditions::NOISY, 640, 0.0),
        ("harsh (noise 12, blur 1.5 px)", harsh, 1280, 0.0),
    ];
    println!(
        "| conditions | frames | robot det. | robot pos. p95 / max cm | robot head. p95 / max ° | swaps | beetle det. | beetle ≤ 1 cm | beetle ≤ 15° | beetle pos. p95 cm | beetle head. p95 ° | flipped |"
    );
    println!("|---|---|---|---|---|---|---|---|---|---|---|---|");
    for (name, c, w, tilt) in rows {
        let mut total = Accuracy::default();
        for seed in 1..=3 {
            let mut spec = SequenceSpec::new(w, w * 3 / 4, c).unwrap();
            spec.camera = spec.camera.with_keystone(tilt).unwrap();
            let cfg = TrackerConfig::new(
                spec.camera.px_to_cm().unwrap(),
                120.0,
                90.0,
                spec.robot_markers.clone(),
                0,
            );
            let mut tracker = Tracker::new(cfg).unwrap();
            let a = score(spec, seed, 100, &mut tracker, true).unwrap();
            total.merge(a);
        }
        let q = Accuracy::quantile;
        println!(
            "| {name} | {} | {:.3} | {:.3} / {:.3} | {:.2} / {:.2} | {} | {:.3} | {:.3} | {:.3} | {:.3} | {:.1} | {:.3} |",
            total.beetle_visible + total.beetle_hidden,
            total.robot_detection_rate(),
            q(&total.robot_pos_cm, 0.95),
            q(&total.robot_pos_cm, 1.0),
            q(&total.robot_heading_deg, 0.95),
            q(&total.robot_heading_deg, 1.0),
            total.identity_swaps,
            total.beetle_detection_rate(),
            Accuracy::share_within(&total.beetle_pos_cm, 1.0),
            Accuracy::share_within(&total.beetle_heading_deg, 15.0),
            q(&total.beetle_pos_cm, 0.95),
            q(&total.beetle_heading_deg, 0.95),
            total.beetle_flip_share(),
        );
    }
}
