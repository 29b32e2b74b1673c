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
}

impl Calibration {
    /// The identity: the tracker already speaks arena centimetres.
    pub const IDENTITY: Calibration = Calibration {
        scale_x: 1.0,
        scale_y: 1.0,
        offset_x_cm: 0.0,
        offset_y_cm: 0.0,
        flip_y: false,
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
}

impl Calibration {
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
}
