//! Where a camera looks: image size, the arena cm → pixel homography, and optional
//! radial lens distortion.

use crate::distortion::{self, LensDistortion, PixelMap};
use crate::{Homography, VisionError};

/// An overhead camera's geometry.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Camera {
    /// Image width, pixels.
    pub width_px: u32,
    /// Image height, pixels.
    pub height_px: u32,
    /// Arena cm → ideal (undistorted) pixel (pixel centres at integer + 0.5).
    pub cm_to_px: Homography,
    /// The lens: where it shows each ideal pixel (default `None`: a perfect lens).
    pub distortion: Option<LensDistortion>,
}

impl Camera {
    /// Straight down over an `arena_w × arena_h` cm platform with `margin_cm` of table
    /// visible around it, same scale in x and y, centred; image rows grow downwards
    /// while arena y grows upwards.
    pub fn overhead(
        arena_w_cm: f64,
        arena_h_cm: f64,
        margin_cm: f64,
        width_px: u32,
        height_px: u32,
    ) -> Result<Camera, VisionError> {
        let (w, h) = (arena_w_cm + 2.0 * margin_cm, arena_h_cm + 2.0 * margin_cm);
        if !(w > 0.0 && h > 0.0 && width_px > 0 && height_px > 0) {
            return Err(VisionError::Setting {
                field: "camera",
                value: format!("{arena_w_cm}×{arena_h_cm} cm at {width_px}×{height_px} px"),
                message: "sizes must be positive",
            });
        }
        let s = (f64::from(width_px) / w).min(f64::from(height_px) / h);
        let tx = 0.5 * (f64::from(width_px) - s * arena_w_cm);
        let ty = 0.5 * (f64::from(height_px) + s * arena_h_cm);
        Ok(Camera {
            width_px,
            height_px,
            cm_to_px: Homography::affine_scale(s, -s, tx, ty),
            distortion: None,
        })
    }

    /// The same camera tilted: the image's four corners move inwards by
    /// `tilt × (width, height)` at the top edge only (a keystone, as a camera not
    /// quite above the centre sees it). `tilt` 0 is `self`.
    pub fn with_keystone(self, tilt: f64) -> Result<Camera, VisionError> {
        let (w, h) = (f64::from(self.width_px), f64::from(self.height_px));
        let from = [(0.0, 0.0), (w, 0.0), (w, h), (0.0, h)];
        let to = [
            (tilt * w, tilt * h),
            (w - tilt * w, tilt * h),
            (w, h),
            (0.0, h),
        ];
        let warp = Homography::fit(&from, &to)?;
        Ok(Camera {
            cm_to_px: warp.compose(&self.cm_to_px),
            ..self
        })
    }

    /// The same camera behind a lens with radial distortion `k1`, `k2` (Brown's model,
    /// [`crate::distortion`]) centred on the image, ρ = 1 at its corners; `k1 = k2 = 0`
    /// is `self` with no lens.
    pub fn with_distortion(self, k1: f64, k2: f64) -> Result<Camera, VisionError> {
        if k1 == 0.0 && k2 == 0.0 {
            return Ok(Camera {
                distortion: None,
                ..self
            });
        }
        let d = distortion::centred(k1, k2, self.width_px, self.height_px);
        distortion::check(&d)?;
        Ok(Camera {
            distortion: Some(d),
            ..self
        })
    }

    /// Ideal pixel → arena cm (the homography; undistort camera pixels first, or use
    /// [`Camera::pixel_map`]).
    pub fn px_to_cm(&self) -> Result<Homography, VisionError> {
        self.cm_to_px.inverse()
    }

    /// Camera pixel ↔ arena cm through the lens and the homography.
    pub fn pixel_map(&self) -> Result<PixelMap, VisionError> {
        PixelMap::new(self.px_to_cm()?, self.distortion)
    }
}
