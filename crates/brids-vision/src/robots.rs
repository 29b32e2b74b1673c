//! Robots from their tags: position from the tag's centre, heading from its corners,
//! quality from the decoder's decision margin, all mapped to arena centimetres.

use crate::TagDetection;
use crate::distortion::PixelMap;
use brids_live::Quality;

/// A tag's pose in the arena.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TagPose {
    /// The tag id.
    pub id: u32,
    /// Centre, cm.
    pub x_cm: f64,
    /// Centre, cm.
    pub y_cm: f64,
    /// The direction of the tag's +x (columns of its own image), radians
    /// counter-clockwise from the arena's +x.
    pub heading_rad: f64,
    /// `Good` when the margin reaches the threshold with no corrected bit.
    pub quality: Quality,
    /// The decoder's decision margin.
    pub decision_margin: f32,
}

/// Maps one detection; `None` if a corner maps to infinity.
///
/// The library gives corners bottom-left, bottom-right, top-right, top-left of the tag
/// as drawn (its corner 0 → 1 runs along the tag's +x), so the heading is the direction
/// from the midpoint of corners 0 and 3 to that of corners 1 and 2, measured after the
/// homography (perspective-correct), averaged with the 3 → 0 direction turned by +90°.
/// Centre and corners are undistorted first when `px_to_cm` has a lens.
pub fn tag_pose(d: &TagDetection, px_to_cm: &PixelMap, good_margin: f32) -> Option<TagPose> {
    let (x_cm, y_cm) = px_to_cm.to_cm(d.center_px.0, d.center_px.1)?;
    let mut c = [(0.0, 0.0); 4];
    for (out, p) in c.iter_mut().zip(d.corners_px) {
        *out = px_to_cm.to_cm(p.0, p.1)?;
    }
    // Along +x: (c1 + c2) - (c0 + c3). Along +y: (c3 + c2) - (c0 + c1). The two axes are
    // averaged after turning +y onto +x. Which way to turn depends on whether the map
    // keeps or mirrors the image's orientation at the tag (the sign of its Jacobian,
    // read off the mapped axes' cross product): +x is +y turned by -90° when the mapped
    // axes run counter-clockwise, by +90° when they run clockwise. A fixed turn would
    // be right under one of the two only.
    let ax = (
        c[1].0 + c[2].0 - c[0].0 - c[3].0,
        c[1].1 + c[2].1 - c[0].1 - c[3].1,
    );
    let ay = (
        c[3].0 + c[2].0 - c[0].0 - c[1].0,
        c[3].1 + c[2].1 - c[0].1 - c[1].1,
    );
    let turn = if ax.0 * ay.1 - ax.1 * ay.0 >= 0.0 {
        1.0
    } else {
        -1.0
    };
    let (hx, hy) = (ax.0 + turn * ay.1, ax.1 - turn * ay.0);
    let quality = if d.hamming == 0 && d.decision_margin >= good_margin {
        Quality::Good
    } else {
        Quality::Poor
    };
    Some(TagPose {
        id: d.id,
        x_cm,
        y_cm,
        heading_rad: hy.atan2(hx),
        quality,
        decision_margin: d.decision_margin,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A tag turned by +90° in the arena of the map `x = u / 10, y = 90 - v / 10`: its +x
    /// points up (arena +y), which is up in the image (−v). Corners 0..3 in cm: (32,28),
    /// (32,32), (28,32), (28,28); in pixels v = (90 - y) * 10.
    fn turned_tag() -> TagDetection {
        TagDetection {
            id: 4,
            hamming: 0,
            decision_margin: 80.0,
            center_px: (300.0, 600.0),
            corners_px: [
                (320.0, 620.0),
                (320.0, 580.0),
                (280.0, 580.0),
                (280.0, 620.0),
            ],
        }
    }

    #[test]
    fn centre_and_heading_of_a_hand_placed_tag() {
        // Pixels → cm: x = u / 10, y = 90 - v / 10 (rows grow downwards).
        let h = PixelMap::new(crate::Homography::affine_scale(0.1, -0.1, 0.0, 90.0), None).unwrap();
        let d = turned_tag();
        let p = tag_pose(&d, &h, 50.0).unwrap();
        // Centre (300, 600) px → (30, 90 - 60) = (30, 30) cm.
        assert!((p.x_cm - 30.0).abs() < 1e-12 && (p.y_cm - 30.0).abs() < 1e-12);
        assert!((p.heading_rad - std::f64::consts::FRAC_PI_2).abs() < 1e-12);
        assert_eq!(p.quality, Quality::Good);
        let weak = TagDetection {
            decision_margin: 20.0,
            ..d
        };
        assert_eq!(tag_pose(&weak, &h, 50.0).unwrap().quality, Quality::Poor);
        let corrected = TagDetection { hamming: 1, ..d };
        assert_eq!(
            tag_pose(&corrected, &h, 50.0).unwrap().quality,
            Quality::Poor
        );
    }

    /// The tag of the test above, seen through maps that keep or mirror the image's
    /// orientation: its heading is the tag's +x axis carried through each map.
    #[test]
    fn heading_follows_the_tag_axis_under_mirrored_and_unmirrored_maps() {
        let d = turned_tag();
        // The tag's +x in pixels: (c1 + c2) - (c0 + c3) = (0, -80) px, i.e. up the image.
        // (sx, sy) scales: the arena heading is atan2(-80 sy, 0 sx).
        let cases = [
            // y mirrored (rows grow down, arena y up): +x → (0, +8) cm, heading +90°.
            (0.1, -0.1, std::f64::consts::FRAC_PI_2),
            // not mirrored (identity up to scale): +x → (0, -8) cm, heading -90°.
            (0.1, 0.1, -std::f64::consts::FRAC_PI_2),
            // x mirrored: +x → (0, -8) cm, heading -90°.
            (-0.1, 0.1, -std::f64::consts::FRAC_PI_2),
            // both mirrored (a half turn, orientation kept): +x → (0, +8), +90°.
            (-0.1, -0.1, std::f64::consts::FRAC_PI_2),
        ];
        for (sx, sy, want) in cases {
            let h = PixelMap::new(crate::Homography::affine_scale(sx, sy, 0.0, 0.0), None).unwrap();
            let p = tag_pose(&d, &h, 50.0).unwrap();
            assert!(
                (p.heading_rad - want).abs() < 1e-12,
                "scales ({sx}, {sy}): heading {} rad, want {want}",
                p.heading_rad
            );
        }
        // A rotated, unmirrored map (a quarter turn, u → y, v → -x): the tag's +x
        // (0, -80) px → (80, 0) · 0.1 = (+8, 0) cm, heading 0.
        let quarter = crate::Homography([[0.0, -0.1, 0.0], [0.1, 0.0, 0.0], [0.0, 0.0, 1.0]]);
        let p = tag_pose(&d, &PixelMap::new(quarter, None).unwrap(), 50.0).unwrap();
        assert!(
            p.heading_rad.abs() < 1e-12,
            "quarter turn: {}",
            p.heading_rad
        );
    }
}
