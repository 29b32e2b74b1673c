//! Distance helpers for the inner loops. `f64::hypot` (used by `brids_geom::Vec2::norm`)
//! guards against overflow and is several times slower than a plain square root, which
//! arena-sized coordinates never need.

use brids_geom::{Vec2, segments_intersect};

/// Plain-sqrt length and distance.
pub(crate) trait FastVec {
    /// Length, cm.
    fn fnorm(self) -> f64;
    /// Distance to `o`, cm.
    fn fdist(self, o: Vec2) -> f64;
}

impl FastVec for Vec2 {
    #[inline]
    fn fnorm(self) -> f64 {
        self.norm_sq().sqrt()
    }
    #[inline]
    fn fdist(self, o: Vec2) -> f64 {
        (self - o).norm_sq().sqrt()
    }
}

/// Wraps an angle already within (−3π, 3π] to (−π, π] without a division (the hot-path
/// twin of `brids_geom::wrap_angle`, which handles any value); falls back to it otherwise.
#[inline]
pub(crate) fn wrap(a: f64) -> f64 {
    use std::f64::consts::{PI, TAU};
    if a > PI {
        if a - TAU <= PI {
            a - TAU
        } else {
            brids_geom::wrap_angle(a)
        }
    } else if a <= -PI {
        if a + TAU > -PI {
            a + TAU
        } else {
            brids_geom::wrap_angle(a)
        }
    } else {
        a
    }
}

/// Squared distance from `p` to segment `a`–`b`, cm².
#[inline]
pub(crate) fn seg_dist_sq(p: Vec2, a: Vec2, b: Vec2) -> f64 {
    let ab = b - a;
    let len_sq = ab.norm_sq();
    let t = if len_sq <= 1e-24 {
        0.0
    } else {
        ((p - a).dot(ab) / len_sq).clamp(0.0, 1.0)
    };
    (p - (a + ab * t)).norm_sq()
}

/// Distance from `p` to segment `a`–`b`, cm.
#[inline]
pub(crate) fn seg_dist(p: Vec2, a: Vec2, b: Vec2) -> f64 {
    seg_dist_sq(p, a, b).sqrt()
}

/// Distance between segments `a`–`b` and `c`–`d`, cm (0 when they meet).
pub(crate) fn seg_seg_dist(a: Vec2, b: Vec2, c: Vec2, d: Vec2) -> f64 {
    if segments_intersect(a, b, c, d) {
        return 0.0;
    }
    seg_dist_sq(a, c, d)
        .min(seg_dist_sq(b, c, d))
        .min(seg_dist_sq(c, a, b))
        .min(seg_dist_sq(d, a, b))
        .sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;
    use brids_geom::{point_segment_distance, segment_segment_distance};
    use proptest::prelude::*;

    proptest! {
        #[test]
        fn agrees_with_the_geom_crate(
            px in -200.0f64..200.0, py in -200.0f64..200.0,
            ax in -200.0f64..200.0, ay in -200.0f64..200.0,
            bx in -200.0f64..200.0, by in -200.0f64..200.0,
            cx in -200.0f64..200.0, cy in -200.0f64..200.0,
        ) {
            let (p, a, b, c) = (Vec2::new(px, py), Vec2::new(ax, ay), Vec2::new(bx, by), Vec2::new(cx, cy));
            prop_assert!((seg_dist(p, a, b) - point_segment_distance(p, a, b)).abs() < 1e-9);
            prop_assert!((seg_seg_dist(p, a, b, c) - segment_segment_distance(p, a, b, c)).abs() < 1e-9);
            prop_assert!((p.fdist(a) - p.dist(a)).abs() < 1e-9);
            let ang = px / 200.0 * 3.0 * std::f64::consts::PI;
            prop_assert!((wrap(ang) - brids_geom::wrap_angle(ang)).abs() < 1e-12);
            let ang = px / 200.0 * 3.0 * std::f64::consts::PI;
            prop_assert!((wrap(ang) - brids_geom::wrap_angle(ang)).abs() < 1e-12);
        }
    }
}
