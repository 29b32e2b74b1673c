//! Frames that cannot be decoded — a PNG or JPEG cut short, a zero-byte file — give
//! errors naming the file, from `read_frame` and from an image sequence, and a
//! sequence goes on past them.
#![cfg(feature = "apriltag")]

use brids_vision::{FrameSource, ImageSequence, read_frame};
use image::{GrayImage, ImageFormat, Luma};
use std::path::Path;

/// A 64 × 48 gradient in `format`, as bytes.
fn encoded(format: ImageFormat) -> Vec<u8> {
    let img = GrayImage::from_fn(64, 48, |x, y| Luma([(x * 3 + y) as u8]));
    let mut out = std::io::Cursor::new(Vec::new());
    img.write_to(&mut out, format).unwrap();
    out.into_inner()
}

fn error_of(path: &Path) -> String {
    read_frame(path).unwrap_err().to_string()
}

#[test]
fn truncated_and_empty_frames_are_named_and_skipped() {
    let dir = tempfile::tempdir().unwrap();
    let png = encoded(ImageFormat::Png);
    let jpg = encoded(ImageFormat::Jpeg);
    let write = |name: &str, bytes: &[u8]| {
        let p = dir.path().join(name);
        std::fs::write(&p, bytes).unwrap();
        p
    };
    let good = write("a_good.png", &png);
    assert_eq!(read_frame(&good).unwrap().dimensions(), (64, 48));
    assert_eq!(
        read_frame(&write("a_good.jpg", &jpg)).unwrap().dimensions(),
        (64, 48)
    );
    for (name, bytes) in [
        ("b_cut.png", &png[..png.len() / 2]),
        ("c_cut.jpg", &jpg[..jpg.len() / 2]),
        ("d_empty.png", &[][..]),
        ("e_empty.jpg", &[][..]),
    ] {
        let e = error_of(&write(name, bytes));
        assert!(e.starts_with("frame ") && e.contains(name), "{name}: {e}");
    }
    // In a sequence (name order): two good frames, four errors each naming its file,
    // then the end.
    let mut seq = ImageSequence::open(dir.path().to_str().unwrap(), 30.0).unwrap();
    assert_eq!(seq.len(), 6);
    assert!(seq.next_frame().unwrap().is_some() && seq.next_frame().unwrap().is_some());
    for name in ["b_cut.png", "c_cut.jpg", "d_empty.png", "e_empty.jpg"] {
        let e = seq.next_frame().unwrap_err().to_string();
        assert!(e.contains(name), "{e}");
    }
    assert!(seq.next_frame().unwrap().is_none());
}
