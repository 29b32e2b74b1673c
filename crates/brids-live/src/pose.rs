//! A tracked pose: what every tracker source delivers, in arena centimetres.

use serde::{Deserialize, Serialize};

/// How much a tracker trusts one pose. The safety rules only act on `Good` poses.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Quality {
    /// A fresh, confident detection.
    Good,
    /// Detected but uncertain (occluded marker, blurred frame); shown, never used to move.
    Poor,
    /// Predicted or held from an earlier frame; not a measurement.
    Lost,
}

/// One marker's pose at one instant.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Pose {
    /// The tracker's time stamp, seconds (its own clock; sources also record arrival).
    pub t_s: f64,
    /// The marker (fiducial) id; the rig maps ids to robots and the beetle.
    pub marker_id: u32,
    /// Position, cm from the platform's bottom-left corner.
    pub x_cm: f64,
    /// Position, cm.
    pub y_cm: f64,
    /// Heading, radians counter-clockwise from +x.
    pub heading_rad: f64,
    /// How much to trust it.
    pub quality: Quality,
}

impl Pose {
    /// Its position, arena cm.
    pub fn position(&self) -> brids_geom::Vec2 {
        brids_geom::Vec2::new(self.x_cm, self.y_cm)
    }

    /// Position and heading as the planner, controller and observations take them.
    pub fn arena_pose(&self) -> brids_geom::Pose {
        brids_geom::Pose {
            pos: self.position(),
            heading_rad: self.heading_rad,
        }
    }
}

/// Maps a tracker's coordinates to arena centimetres: `x_cm = x * scale_x + offset_x`,
/// likewise for y; `flip_y` first turns image rows (y down) into the arena's y up.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Calibration {
    /// cm per tracker unit along x (for normalized TUIO: the platform width in cm).
    pub scale_x: f64,
    /// cm per tracker unit along y.
    pub scale_y: f64,
    /// cm added after scaling along x.
    #[serde(default)]
    pub offset_x_cm: f64,
    /// cm added after scaling along y.
    #[serde(default)]
    pub offset_y_cm: f64,
    /// Image coordinates grow downwards: use `1 - y` (normalized) before scaling, and
    /// negate the heading.
    #[serde(default)]
    pub flip_y: bool,
    /// Camera pixel → arena cm, a row-major 3 × 3 homography, written by
    /// `brids camera calibrate` for the in-process camera tracker (brids-vision,
    /// docs/VISION.md). Absent by default; the network sources ignore it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub homography: Option<[[f64; 3]; 3]>,
    /// The camera lens's radial distortion, written by `brids camera calibrate --grid`
    /// for the in-process camera tracker, which undistorts detected points with it
    /// before the homography (docs/VISION.md). Absent by default (no correction); the
    /// network sources ignore it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub distortion: Option<LensDistortion>,
}

/// Brown's radial lens distortion around the principal point: an ideal (pinhole) pixel
/// `p` is seen at `c + (p − c)(1 + k1 ρ² + k2 ρ⁴)`, `ρ = |p − c| / radius_px`.
/// brids-vision does the arithmetic (`brids_vision::distortion`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LensDistortion {
    /// The ρ² coefficient (negative: barrel, positive: pincushion; no default).
    pub k1: f64,
    /// The ρ⁴ coefficient (default 0).
    #[serde(default)]
    pub k2: f64,
    /// The principal point (distortion centre), pixel column (no default; the image
    /// centre, width / 2, as `brids camera calibrate` writes it).
    pub cx_px: f64,
    /// The principal point, pixel row (no default; height / 2).
    pub cy_px: f64,
    /// The radius at which ρ = 1, pixels (no default; half the image diagonal as
    /// `brids camera calibrate` and `brids camera synth` write it, so ρ ≤ 1 over the
    /// whole image).
    pub radius_px: f64,
}

impl LensDistortion {
    /// Why this distortion is unusable, if it is: a value not finite, a radius not
    /// positive, or a model that folds over (not monotonic in ρ on [0, 1], i.e.
    /// `1 + 3 k1 ρ² + 5 k2 ρ⁴ ≤ 0` somewhere there; checked at 101 points).
    pub fn problem(&self) -> Option<String> {
        let all = [self.k1, self.k2, self.cx_px, self.cy_px, self.radius_px];
        if !all.iter().all(|v| v.is_finite()) {
            return Some("every value must be finite".into());
        }
        if self.radius_px <= 0.0 {
            return Some(format!("radius_px = {}: must be positive", self.radius_px));
        }
        let folds = (0..=100).any(|i| {
            let r2 = (f64::from(i) / 100.0).powi(2);
            1.0 + 3.0 * self.k1 * r2 + 5.0 * self.k2 * r2 * r2 <= 0.0
        });
        folds.then(|| {
            format!(
                "k1 = {}, k2 = {}: the distortion folds over inside radius_px (|k1| too large?)",
                self.k1, self.k2
            )
        })
    }
}

impl Calibration {
    /// The identity: the tracker already speaks arena centimetres.
    pub const IDENTITY: Calibration = Calibration {
        scale_x: 1.0,
        scale_y: 1.0,
        offset_x_cm: 0.0,
        offset_y_cm: 0.0,
        flip_y: false,
        homography: None,
        distortion: None,
    };

    /// Arena position and heading of a tracker position and angle.
    pub fn apply(&self, x: f64, y: f64, angle_rad: f64) -> (f64, f64, f64) {
        let (y, angle) = if self.flip_y {
            (1.0 - y, -angle_rad)
        } else {
            (y, angle_rad)
        };
        (
            x * self.scale_x + self.offset_x_cm,
            y * self.scale_y + self.offset_y_cm,
            angle,
        )
    }

    /// The tracker position and angle that [`Calibration::apply`] maps to arena
    /// position (`x_cm`, `y_cm`) and heading: what a fake tracker must send. Scales are
    /// non-zero in a validated rig.
    pub fn invert(&self, x_cm: f64, y_cm: f64, heading_rad: f64) -> (f64, f64, f64) {
        let x = (x_cm - self.offset_x_cm) / self.scale_x;
        let y = (y_cm - self.offset_y_cm) / self.scale_y;
        if self.flip_y {
            (x, 1.0 - y, -heading_rad)
        } else {
            (x, y, heading_rad)
        }
    }

    /// A pose with its position and heading mapped.
    pub fn apply_to(&self, pose: Pose) -> Pose {
        let (x_cm, y_cm, heading_rad) = self.apply(pose.x_cm, pose.y_cm, pose.heading_rad);
        Pose {
            x_cm,
            y_cm,
            heading_rad,
            ..pose
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn calibration_maps_normalized_image_coordinates_to_arena_cm() {
        let c = Calibration {
            scale_x: 200.0,
            scale_y: 100.0,
            offset_x_cm: 5.0,
            offset_y_cm: 0.0,
            flip_y: true,
            homography: None,
            distortion: None,
        };
        // x: 0.25 * 200 + 5 = 55; y: (1 - 0.2) * 100 = 80; heading negated.
        let (x, y, h) = c.apply(0.25, 0.2, 0.5);
        assert!((x - 55.0).abs() < 1e-12);
        assert!((y - 80.0).abs() < 1e-12);
        assert!((h + 0.5).abs() < 1e-12);
        assert_eq!(Calibration::IDENTITY.apply(3.0, 4.0, 1.0), (3.0, 4.0, 1.0));
        // And back: (55 − 5) / 200 = 0.25; 1 − 80 / 100 = 0.2; the angle negated again.
        let (x, y, h) = c.invert(55.0, 80.0, -0.5);
        assert!((x - 0.25).abs() < 1e-12 && (y - 0.2).abs() < 1e-12 && (h - 0.5).abs() < 1e-12);
    }

    #[test]
    fn a_lens_must_be_finite_have_a_radius_and_not_fold_over() {
        let ok = LensDistortion {
            k1: -0.3,
            k2: 0.0,
            cx_px: 640.0,
            cy_px: 480.0,
            radius_px: 800.0,
        };
        // 1 + 3 · (−0.3) · ρ² ≥ 0.1 on ρ ≤ 1.
        assert_eq!(ok.problem(), None);
        // 1 + 3 · (−0.34) = −0.02 at ρ = 1: folds over.
        let folds = LensDistortion { k1: -0.34, ..ok };
        assert!(folds.problem().unwrap().contains("folds over"));
        // k2 can rescue it: 1 − 1.02 + 5 · 0.01 = 0.03 at ρ = 1, and larger inside.
        assert_eq!(LensDistortion { k2: 0.01, ..folds }.problem(), None);
        let flat = LensDistortion {
            radius_px: 0.0,
            ..ok
        };
        assert!(flat.problem().unwrap().contains("radius_px = 0"));
        let nan = LensDistortion {
            cx_px: f64::NAN,
            ..ok
        };
        assert!(nan.problem().unwrap().contains("finite"));
    }
}
