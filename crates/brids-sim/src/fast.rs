//! Hot-path twins of a few `brids_geom` helpers. `f64::hypot` (used by `brids_geom::Vec2::norm`)
//! guards against overflow and is several times slower than a plain square root, which
//! arena-sized coordinates never need. (Segment distances use `brids_geom`'s own
//! plain-square-root `point_segment_distance` and `segment_segment_distance`.)

use brids_geom::Vec2;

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

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        #[test]
        fn agrees_with_the_geom_crate(
            px in -200.0f64..200.0, py in -200.0f64..200.0,
            ax in -200.0f64..200.0, ay in -200.0f64..200.0,
        ) {
            let (p, a) = (Vec2::new(px, py), Vec2::new(ax, ay));
            prop_assert!((p.fdist(a) - p.dist(a)).abs() < 1e-9);
            let ang = px / 200.0 * 3.0 * std::f64::consts::PI;
            prop_assert!((wrap(ang) - brids_geom::wrap_angle(ang)).abs() < 1e-12);
        }
    }
}
