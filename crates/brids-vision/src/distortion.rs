//! Radial lens distortion (Brown's k1, k2 around the principal point) and the tracker's
//! whole pixel → arena cm map: undistort a point, then the homography. Points are
//! corrected, not images, so the cost is a few multiplications per detected point.

use crate::{Homography, VisionError};
pub use brids_live::LensDistortion;

/// Newton steps at most when undistorting one point (it converges in 3–5 for any
/// distortion that passes `LensDistortion::problem`).
const MAX_NEWTON: usize = 20;

/// The distortion factor `1 + k1 ρ² + k2 ρ⁴` at `ρ²`.
fn factor(d: &LensDistortion, r2: f64) -> f64 {
    1.0 + d.k1 * r2 + d.k2 * r2 * r2
}

/// Where the lens shows the ideal (pinhole) pixel `(u, v)`.
pub fn distort(d: &LensDistortion, (u, v): (f64, f64)) -> (f64, f64) {
    let (dx, dy) = (u - d.cx_px, v - d.cy_px);
    let r2 = (dx * dx + dy * dy) / (d.radius_px * d.radius_px);
    let f = factor(d, r2);
    (d.cx_px + dx * f, d.cy_px + dy * f)
}

/// The ideal pixel the lens shows at `(u, v)`: the inverse of [`distort`], by Newton's
/// method on the radius `ρ_u (1 + k1 ρ_u² + k2 ρ_u⁴) = ρ_d` (at most 20 steps, to
/// 1e-12 of the radius).
pub fn undistort(d: &LensDistortion, (u, v): (f64, f64)) -> (f64, f64) {
    let (dx, dy) = (u - d.cx_px, v - d.cy_px);
    let rd = dx.hypot(dy) / d.radius_px;
    if rd == 0.0 {
        return (u, v);
    }
    let mut ru = rd;
    for _ in 0..MAX_NEWTON {
        let r2 = ru * ru;
        let g = ru * factor(d, r2) - rd;
        let slope = 1.0 + 3.0 * d.k1 * r2 + 5.0 * d.k2 * r2 * r2;
        if slope <= 0.0 {
            break;
        }
        let step = g / slope;
        ru -= step;
        if step.abs() < 1e-12 {
            break;
        }
    }
    let s = ru / rd;
    (d.cx_px + dx * s, d.cy_px + dy * s)
}

/// The centred default for an image: principal point at the image centre, ρ = 1 at
/// the corners (half the diagonal).
pub fn centred(k1: f64, k2: f64, width_px: u32, height_px: u32) -> LensDistortion {
    let (w, h) = (f64::from(width_px), f64::from(height_px));
    LensDistortion {
        k1,
        k2,
        cx_px: 0.5 * w,
        cy_px: 0.5 * h,
        radius_px: 0.5 * w.hypot(h),
    }
}

/// Checks a distortion (the rig's own rule), naming the setting.
pub fn check(d: &LensDistortion) -> Result<(), VisionError> {
    match d.problem() {
        None => Ok(()),
        Some(why) => Err(VisionError::Homography(format!("lens distortion: {why}"))),
    }
}

/// Pixel (as the camera delivers it) → arena cm: the lens undistorted, then the
/// homography; and back.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PixelMap {
    /// Ideal pixel → cm.
    pub px_to_cm: Homography,
    /// cm → ideal pixel (the inverse).
    cm_to_px: Homography,
    /// The lens; `None`: a perfect lens (the homography alone).
    pub distortion: Option<LensDistortion>,
}

impl PixelMap {
    /// The map through `px_to_cm` (invertible) after undoing `distortion`.
    pub fn new(
        px_to_cm: Homography,
        distortion: Option<LensDistortion>,
    ) -> Result<PixelMap, VisionError> {
        if let Some(d) = &distortion {
            check(d)?;
        }
        Ok(PixelMap {
            cm_to_px: px_to_cm.inverse()?,
            px_to_cm,
            distortion,
        })
    }

    /// A camera pixel's arena point; `None` where the homography sends it to infinity.
    pub fn to_cm(&self, u: f64, v: f64) -> Option<(f64, f64)> {
        let (u, v) = match &self.distortion {
            Some(d) => undistort(d, (u, v)),
            None => (u, v),
        };
        self.px_to_cm.apply(u, v)
    }

    /// An arena point's camera pixel.
    pub fn to_px(&self, x_cm: f64, y_cm: f64) -> Option<(f64, f64)> {
        let p = self.cm_to_px.apply(x_cm, y_cm)?;
        Some(match &self.distortion {
            Some(d) => distort(d, p),
            None => p,
        })
    }

    /// Area of one camera pixel at arena point `(x, y)`, cm² (the map's local Jacobian,
    /// by differences over one pixel); 0 where undefined.
    pub fn pixel_area_cm2(&self, x_cm: f64, y_cm: f64) -> f64 {
        let Some((u, v)) = self.to_px(x_cm, y_cm) else {
            return 0.0;
        };
        match (
            self.to_cm(u, v),
            self.to_cm(u + 1.0, v),
            self.to_cm(u, v + 1.0),
        ) {
            (Some(a), Some(b), Some(c)) => {
                ((b.0 - a.0) * (c.1 - a.1) - (b.1 - a.1) * (c.0 - a.0)).abs()
            }
            _ => 0.0,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_point_is_moved_by_the_brown_factor_and_undistorted_back() {
        // Centre (500, 400), radius 500; k1 = −0.2, k2 = 0.05. The pixel (800, 800) is
        // (300, 400) from the centre: ρ = 500 / 500 = 1, factor 1 − 0.2 + 0.05 = 0.85,
        // seen at (500 + 255, 400 + 340) = (755, 740).
        let d = LensDistortion {
            k1: -0.2,
            k2: 0.05,
            cx_px: 500.0,
            cy_px: 400.0,
            radius_px: 500.0,
        };
        let (u, v) = distort(&d, (800.0, 800.0));
        assert!(
            (u - 755.0).abs() < 1e-12 && (v - 740.0).abs() < 1e-12,
            "{u} {v}"
        );
        let (u, v) = undistort(&d, (755.0, 740.0));
        assert!(
            (u - 800.0).abs() < 1e-9 && (v - 800.0).abs() < 1e-9,
            "{u} {v}"
        );
        // The centre stays; every point round-trips.
        assert_eq!(undistort(&d, (500.0, 400.0)), (500.0, 400.0));
        for (u, v) in [(0.0, 0.0), (1000.0, 800.0), (123.0, 456.0), (510.0, 399.0)] {
            let back = undistort(&d, distort(&d, (u, v)));
            assert!((back.0 - u).abs() < 1e-9 && (back.1 - v).abs() < 1e-9);
        }
    }

    #[test]
    fn the_map_without_a_lens_is_the_homography_and_a_bad_lens_is_refused() {
        let h = Homography::affine_scale(0.1, -0.1, 0.0, 90.0);
        let m = PixelMap::new(h, None).unwrap();
        assert_eq!(m.to_cm(300.0, 600.0), h.apply(300.0, 600.0));
        // 0.1 cm per pixel each way: 0.01 cm² per pixel.
        assert!((m.pixel_area_cm2(30.0, 30.0) - 0.01).abs() < 1e-12);
        let d = centred(-0.1, 0.0, 1000, 800);
        let m = PixelMap::new(h, Some(d)).unwrap();
        let (x, y) = m.to_cm(100.0, 700.0).unwrap();
        let (u, v) = m.to_px(x, y).unwrap();
        assert!((u - 100.0).abs() < 1e-9 && (v - 700.0).abs() < 1e-9);
        // 1 + 3 k1 ρ² ≤ 0 at ρ = 1 for k1 = −0.4: folds over.
        let e = PixelMap::new(h, Some(centred(-0.4, 0.0, 1000, 800)))
            .unwrap_err()
            .to_string();
        assert!(e.contains("folds over"), "{e}");
    }
}
