//! The detector on a real photograph no one here made: ViSP's `AprilTag.pgm` (twelve
//! tag36h11 tags, ids 8–19, on a printed sheet, 640 × 480), shipped by Debian's
//! `visp-images-data` package with ViSP's own ground-truth corners
//! (`ground_truth_detection.txt`). Neither file is copied into brids (GPL-2 data):
//! both are read where the package installs them (.ci/run installs it), or from
//! `BRIDS_VISP_IMAGES`.
#![cfg(feature = "apriltag")]

use brids_vision::{TagDetector, TagSettings, annotate_tags, read_frame};
use std::path::PathBuf;

fn visp_dir() -> Option<PathBuf> {
    let dir = std::env::var_os("BRIDS_VISP_IMAGES")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from("/usr/share/visp-images-data/ViSP-images"))
        .join("AprilTag");
    if dir.join("AprilTag.pgm").is_file() {
        return Some(dir);
    }
    // In CI the package is installed by .ci/run: a missing file is a failure there.
    assert!(
        std::env::var_os("CI").is_none(),
        "{} missing: apt-get install visp-images-data",
        dir.display()
    );
    eprintln!(
        "skipped: {} missing (apt-get install visp-images-data)",
        dir.display()
    );
    None
}

/// ViSP's ground truth: `36h11_id:_N` then four corner lines `i j` (ViSP's image
/// points are row, column), returned as pixel `(u, v) = (j, i)`.
fn ground_truth(text: &str) -> Vec<(u32, [(f64, f64); 4])> {
    let lines: Vec<&str> = text.lines().filter(|l| !l.trim().is_empty()).collect();
    lines
        .chunks(5)
        .map(|c| {
            let id = c[0].rsplit('_').next().unwrap().parse().unwrap();
            let corner = |l: &str| {
                let mut it = l.split_whitespace().map(|v| v.parse::<f64>().unwrap());
                let (i, j) = (it.next().unwrap(), it.next().unwrap());
                (j, i)
            };
            (id, [corner(c[1]), corner(c[2]), corner(c[3]), corner(c[4])])
        })
        .collect()
}

#[test]
fn the_library_finds_every_tag_of_a_real_photo_within_half_a_pixel_of_visps_corners() {
    let Some(dir) = visp_dir() else { return };
    let frame = read_frame(&dir.join("AprilTag.pgm")).unwrap();
    assert_eq!(frame.dimensions(), (640, 480));
    let truth =
        ground_truth(&std::fs::read_to_string(dir.join("ground_truth_detection.txt")).unwrap());
    assert_eq!(truth.len(), 12);
    let mut detector = TagDetector::new(TagSettings {
        decimate: 1.0,
        sigma: 0.0,
        ..Default::default()
    })
    .unwrap();
    let found = detector.detect(&frame).unwrap();
    let ids: Vec<u32> = found.iter().map(|d| d.id).collect();
    assert_eq!(ids, (8..20).collect::<Vec<_>>());
    let mut worst: f64 = 0.0;
    for (id, corners) in &truth {
        let d = found.iter().find(|d| d.id == *id).unwrap();
        assert_eq!(d.hamming, 0, "tag {id}");
        // Each of ViSP's corners against the nearest of ours (ViSP starts its
        // corner list elsewhere on the square).
        for b in corners {
            let near = d
                .corners_px
                .iter()
                .map(|a| (a.0 - b.0).hypot(a.1 - b.1))
                .fold(f64::INFINITY, f64::min);
            worst = worst.max(near);
        }
    }
    eprintln!("worst corner distance to ViSP's ground truth: {worst:.3} px");
    assert!(worst < 0.5, "{worst}");
    // The annotated picture, for a person to look at.
    let out = std::env::var_os("BRIDS_SHOW_DIR").map(PathBuf::from);
    if let Some(out) = out {
        annotate_tags(&frame, &found)
            .save(out.join("visp-apriltag-annotated.png"))
            .unwrap();
    }
}
