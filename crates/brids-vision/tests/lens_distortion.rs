//! Radial lens distortion end to end: the synthetic camera draws through a known lens,
//! `calibrate::from_grid` recovers k1 from a printed grid of tags, and the tracker with
//! the fitted lens is back within the accuracy targets, where without it the
//! robots are centimetres off.
#![cfg(feature = "apriltag")]

use brids_vision::calibrate::{self, from_grid, grid_scene};
use brids_vision::{
    Accuracy, Conditions, LensDistortion, SequenceSpec, SynthCamera, TagSettings, Tracker,
    TrackerConfig, score,
};

/// The lens of these tests: strong barrel distortion (the image's corners drawn 13 %
/// nearer its centre: 1 − 0.15 + 0.02 = 0.87).
const K1: f64 = -0.15;
const K2: f64 = 0.02;

fn spec(conditions: Conditions) -> SequenceSpec {
    let mut s = SequenceSpec::new(960, 720, conditions).unwrap();
    s.camera = s.camera.with_distortion(K1, K2).unwrap();
    s
}

/// A 6 × 5 grid of tags seen through `s`'s camera, and its reference list.
fn grid_frame(s: &SequenceSpec) -> (image::GrayImage, Vec<calibrate::Reference>) {
    let (scene, refs) = grid_scene(120.0, 90.0, (6, 5), 8.0, 100);
    let frame = SynthCamera::new(s.camera, s.conditions, 7)
        .unwrap()
        .render(&scene)
        .unwrap();
    (frame, refs)
}

fn run(
    s: &SequenceSpec,
    seed: u64,
    px_to_cm: brids_vision::Homography,
    lens: Option<LensDistortion>,
) -> Accuracy {
    let mut cfg = TrackerConfig::new(px_to_cm, 120.0, 90.0, s.robot_markers.clone(), 0);
    cfg.distortion = lens;
    let mut tracker = Tracker::new(cfg).unwrap();
    score(s.clone(), seed, 30, &mut tracker, true).unwrap()
}

fn summary(a: &Accuracy) -> String {
    format!(
        "robots det {:.3}, pos p95 {:.3} / max {:.3} cm, head max {:.2}°; beetle good {:.3}, \
         pos max {:.3} cm, within 15° {:.3}, flips {:.3}; swaps {}",
        a.robot_detection_rate(),
        Accuracy::quantile(&a.robot_pos_cm, 0.95),
        Accuracy::quantile(&a.robot_pos_cm, 1.0),
        Accuracy::quantile(&a.robot_heading_deg, 1.0),
        a.beetle_detection_rate(),
        Accuracy::quantile(&a.beetle_pos_cm, 1.0),
        Accuracy::share_within(&a.beetle_heading_deg, 15.0),
        a.beetle_flip_share(),
        a.identity_swaps,
    )
}

#[test]
fn the_grid_fit_recovers_the_lens_and_the_corrected_tracker_meets_the_targets() {
    let s = spec(Conditions::MILD);
    let (frame, refs) = grid_frame(&s);
    let cal = from_grid(&frame, &refs, Some(4.0), TagSettings::default()).unwrap();
    let lens = cal.distortion.unwrap();
    eprintln!(
        "fitted k1 {:.5} (true {K1}), k2 {:.5} (true {K2}), rms {:.3} px, {:.4} cm",
        lens.k1,
        lens.k2,
        cal.rms_px.unwrap(),
        cal.rms_cm
    );
    assert_eq!(cal.used.len(), 30);
    assert!((lens.k1 - K1).abs() < 0.01, "k1 {}", lens.k1);
    assert!((lens.k2 - K2).abs() < 0.02, "k2 {}", lens.k2);
    assert!(cal.rms_px.unwrap() < 0.3 && cal.rms_cm < 0.05, "{cal:?}");
    // Centres alone (no --tag-cm): 30 points, looser but still close.
    let centres = from_grid(&frame, &refs, None, TagSettings::default()).unwrap();
    let k1 = centres.distortion.unwrap().k1;
    eprintln!(
        "centres only: k1 {k1:.5}, rms {:.3} px",
        centres.rms_px.unwrap()
    );
    assert!((k1 - K1).abs() < 0.02, "k1 {k1}");
    let e = from_grid(&frame, &refs, Some(-1.0), TagSettings::default())
        .unwrap_err()
        .to_string();
    assert!(e.contains("tag side"), "{e}");
    for seed in [1, 2] {
        // Before: the homography alone, fitted by the same grid with no lens (the best a
        // lens-blind calibration can do).
        let blind = calibrate::from_tags(&frame, &refs, TagSettings::default()).unwrap();
        let before = run(&s, seed, blind.px_to_cm, None);
        let after = run(&s, seed, cal.px_to_cm, Some(lens));
        eprintln!("seed {seed} before: {}", summary(&before));
        eprintln!("seed {seed} after:  {}", summary(&after));
        assert!(
            Accuracy::quantile(&before.robot_pos_cm, 1.0) > 0.5,
            "{}",
            summary(&before)
        );
        assert!(
            Accuracy::quantile(&after.robot_pos_cm, 1.0) <= 0.5,
            "{}",
            summary(&after)
        );
        assert!(
            Accuracy::quantile(&after.robot_heading_deg, 1.0) <= 3.0,
            "{}",
            summary(&after)
        );
        assert!(after.robot_detection_rate() >= 0.99, "{}", summary(&after));
        assert!(after.beetle_detection_rate() >= 0.95, "{}", summary(&after));
        assert!(
            Accuracy::share_within(&after.beetle_pos_cm, 1.0) >= 0.95,
            "{}",
            summary(&after)
        );
        assert!(
            Accuracy::share_within(&after.beetle_heading_deg, 15.0) >= 0.95,
            "{}",
            summary(&after)
        );
        // Identity swaps and head/tail flips still hold with the lens on.
        assert_eq!(after.identity_swaps, 0, "{}", summary(&after));
        assert!(after.beetle_flip_share() <= 0.05, "{}", summary(&after));
    }
}

#[test]
fn the_exact_lens_gives_the_targets_on_noisy_frames() {
    let s = spec(Conditions::NOISY);
    let a = run(&s, 3, s.camera.px_to_cm().unwrap(), s.camera.distortion);
    eprintln!("noisy, exact lens: {}", summary(&a));
    assert!(
        Accuracy::quantile(&a.robot_pos_cm, 1.0) <= 0.5,
        "{}",
        summary(&a)
    );
    assert!(
        Accuracy::share_within(&a.beetle_pos_cm, 1.0) >= 0.95,
        "{}",
        summary(&a)
    );
    assert_eq!(a.identity_swaps, 0);
    assert!(a.beetle_flip_share() <= 0.05);
}

#[test]
fn a_lens_that_folds_over_or_too_few_grid_tags_are_refused() {
    let s = SequenceSpec::new(960, 720, Conditions::CLEAN).unwrap();
    let e = s.camera.with_distortion(-0.5, 0.0).unwrap_err().to_string();
    assert!(e.contains("folds over"), "{e}");
    // Four tags only: a lens fit needs six.
    let (scene, refs) = grid_scene(120.0, 90.0, (2, 2), 10.0, 100);
    let frame = SynthCamera::new(s.camera, Conditions::CLEAN, 1)
        .unwrap()
        .render(&scene)
        .unwrap();
    let e = from_grid(&frame, &refs, Some(4.0), TagSettings::default())
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("only 4 of the 4 grid tags") && e.contains("at least 6"),
        "{e}"
    );
}

#[test]
fn the_lens_goes_into_a_rig_file_keeping_its_comments_and_a_bad_one_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let configs = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../configs");
    std::fs::copy(
        configs.join("arena_v1.toml"),
        dir.path().join("arena_v1.toml"),
    )
    .unwrap();
    std::fs::create_dir(dir.path().join("rig")).unwrap();
    let rig = dir.path().join("rig/r.toml");
    std::fs::copy(configs.join("rig/epuck2-wifi.toml"), &rig).unwrap();
    let h = brids_vision::Homography::affine_scale(0.1, -0.1, 0.0, 90.0);
    let lens = brids_vision::distortion::centred(K1, K2, 1280, 960);
    calibrate::write_into_rig(&rig, &h, Some(&lens)).unwrap();
    let text = std::fs::read_to_string(&rig).unwrap();
    assert!(
        text.contains("# The tracker already speaks arena centimetres."),
        "{text}"
    );
    let loaded = brids_live::rig::Rig::from_file(&rig).unwrap();
    assert_eq!(loaded.file.tracker.calibration.distortion, Some(lens));
    assert_eq!(loaded.file.tracker.calibration.homography, Some(h.0));
    // A lens that folds over inside the image: the rig no longer loads, and says why.
    let bad = LensDistortion { k1: -0.6, ..lens };
    calibrate::write_into_rig(&rig, &h, Some(&bad)).unwrap();
    let e = anyhow_chain(brids_live::rig::Rig::from_file(&rig).unwrap_err());
    assert!(
        e.contains("tracker.calibration.distortion: k1 = -0.6"),
        "{e}"
    );
    // Without a lens the old one is removed.
    calibrate::write_into_rig(&rig, &h, None).unwrap();
    let loaded = brids_live::rig::Rig::from_file(&rig).unwrap();
    assert_eq!(loaded.file.tracker.calibration.distortion, None);
}

/// An error and its sources, one line.
fn anyhow_chain(e: impl std::error::Error) -> String {
    let mut s = e.to_string();
    let mut cur = e.source();
    while let Some(c) = cur {
        s.push_str(&format!(": {c}"));
        cur = c.source();
    }
    s
}
