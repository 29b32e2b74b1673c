//! Annotated frames for a person to look at: tags outlined, robots' and the beetle's
//! headings drawn as arrows, the beetle's blob boxed. Colours: green `Good`, orange
//! `Poor`, red `Lost`, blue other tags.

use crate::distortion::PixelMap;
use crate::{FrameTrack, Measured, Object};
use brids_live::Quality;
use image::{GrayImage, Rgb, RgbImage};

fn colour(q: Quality) -> Rgb<u8> {
    match q {
        Quality::Good => Rgb([40, 200, 40]),
        Quality::Poor => Rgb([255, 150, 0]),
        Quality::Lost => Rgb([230, 30, 30]),
    }
}

/// Draws a line, clipped to the image (Bresenham, `width` pixels thick).
fn line(img: &mut RgbImage, a: (f64, f64), b: (f64, f64), c: Rgb<u8>, width: i64) {
    let (w, h) = (i64::from(img.width()), i64::from(img.height()));
    let steps = (b.0 - a.0)
        .abs()
        .max((b.1 - a.1).abs())
        .ceil()
        .clamp(1.0, 10_000.0) as i64;
    for s in 0..=steps {
        let t = s as f64 / steps as f64;
        let (x, y) = (
            (a.0 + t * (b.0 - a.0)) as i64,
            (a.1 + t * (b.1 - a.1)) as i64,
        );
        for dy in -(width / 2)..=(width / 2) {
            for dx in -(width / 2)..=(width / 2) {
                let (px, py) = (x + dx, y + dy);
                if px >= 0 && py >= 0 && px < w && py < h {
                    img.put_pixel(px as u32, py as u32, c);
                }
            }
        }
    }
}

/// An arrow from arena point `(x, y)` along `heading` for `len_cm`, in pixels.
fn arrow(
    img: &mut RgbImage,
    to_px: &PixelMap,
    (x, y): (f64, f64),
    heading: f64,
    len_cm: f64,
    c: Rgb<u8>,
) {
    let tip = (x + len_cm * heading.cos(), y + len_cm * heading.sin());
    let (Some(a), Some(b)) = (to_px.to_px(x, y), to_px.to_px(tip.0, tip.1)) else {
        return;
    };
    line(img, a, b, c, 3);
    for side in [2.6, -2.6] {
        let back = (
            tip.0 + 0.3 * len_cm * (heading + side).cos(),
            tip.1 + 0.3 * len_cm * (heading + side).sin(),
        );
        if let Some(p) = to_px.to_px(back.0, back.1) {
            line(img, b, p, c, 3);
        }
    }
}

/// The frame in colour with `track` drawn on it; `map` is the tracker's
/// ([`crate::Tracker::pixel_map`]).
pub fn annotate(frame: &GrayImage, track: &FrameTrack, map: &PixelMap) -> RgbImage {
    let mut img = image::DynamicImage::ImageLuma8(frame.clone()).to_rgb8();
    let to_px = map;
    if let Some(b) = &track.beetle_blob {
        let (x0, y0, x1, y1) = b.bbox_px;
        let (x0, y0, x1, y1) = (
            f64::from(x0),
            f64::from(y0),
            f64::from(x1) + 1.0,
            f64::from(y1) + 1.0,
        );
        let c = Rgb([200, 0, 200]);
        for (a, bb) in [
            ((x0, y0), (x1, y0)),
            ((x1, y0), (x1, y1)),
            ((x1, y1), (x0, y1)),
            ((x0, y1), (x0, y0)),
        ] {
            line(&mut img, a, bb, c, 1);
        }
    }
    for t in &track.other_tags {
        arrow(
            &mut img,
            to_px,
            (t.x_cm, t.y_cm),
            t.heading_rad,
            4.0,
            Rgb([40, 120, 255]),
        );
    }
    // A tracked marker's other detections (its id seen twice), in red.
    for t in &track.duplicates {
        arrow(
            &mut img,
            to_px,
            (t.x_cm, t.y_cm),
            t.heading_rad,
            7.0,
            Rgb([230, 30, 30]),
        );
    }
    for o in &track.objects {
        let len = match o.object {
            Object::Robot(_) => 7.0,
            Object::Beetle => 5.0,
        };
        let c = colour(o.pose.quality);
        arrow(
            &mut img,
            to_px,
            (o.pose.x_cm, o.pose.y_cm),
            o.pose.heading_rad,
            len,
            c,
        );
        if matches!(o.measured, Measured::Held) {
            if let Some(p) = to_px.to_px(o.pose.x_cm, o.pose.y_cm) {
                line(
                    &mut img,
                    (p.0 - 8.0, p.1 - 8.0),
                    (p.0 + 8.0, p.1 + 8.0),
                    c,
                    3,
                );
                line(
                    &mut img,
                    (p.0 - 8.0, p.1 + 8.0),
                    (p.0 + 8.0, p.1 - 8.0),
                    c,
                    3,
                );
            }
        }
    }
    img
}

/// The frame in colour with raw detections outlined in pixels: the quad in green, its
/// corner 0 → 1 edge (the tag's +x) in red, a cross at the centre.
pub fn annotate_tags(frame: &GrayImage, tags: &[crate::TagDetection]) -> RgbImage {
    let mut img = image::DynamicImage::ImageLuma8(frame.clone()).to_rgb8();
    for d in tags {
        let c = d.corners_px;
        for k in 0..4 {
            let colour = if k == 0 {
                Rgb([230, 30, 30])
            } else {
                Rgb([40, 200, 40])
            };
            line(&mut img, c[k], c[(k + 1) % 4], colour, 3);
        }
        let (u, v) = d.center_px;
        line(&mut img, (u - 5.0, v), (u + 5.0, v), Rgb([40, 120, 255]), 3);
        line(&mut img, (u, v - 5.0), (u, v + 5.0), Rgb([40, 120, 255]), 3);
    }
    img
}
