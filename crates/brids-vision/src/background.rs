//! The empty platform as the camera sees it: a per-pixel background, learned as the
//! median of a few frames (a beetle that moves is gone from most of them) or loaded
//! from a saved image, then updated slowly where nothing is in front of it.

use crate::VisionError;
use image::GrayImage;

/// Per-pixel background brightness, grey levels.
#[derive(Debug, Clone, PartialEq)]
pub struct Background {
    width: u32,
    height: u32,
    level: Vec<f32>,
}

impl Background {
    /// A saved image of the empty platform.
    pub fn from_image(img: &GrayImage) -> Background {
        Background {
            width: img.width(),
            height: img.height(),
            level: img.as_raw().iter().map(|&v| f32::from(v)).collect(),
        }
    }

    /// The per-pixel median of `frames` (all the same size; at least one).
    pub fn median_of(frames: &[GrayImage]) -> Result<Background, VisionError> {
        let first = frames.first().ok_or(VisionError::Setting {
            field: "background frames",
            value: "0".into(),
            message: "needs at least one frame",
        })?;
        let (w, h) = first.dimensions();
        if let Some(f) = frames.iter().find(|f| f.dimensions() != (w, h)) {
            return Err(VisionError::Setting {
                field: "background frames",
                value: format!("{}×{} among {w}×{h}", f.width(), f.height()),
                message: "all frames must have the same size",
            });
        }
        let mut column = vec![0u8; frames.len()];
        let level = (0..(w as usize * h as usize))
            .map(|i| {
                for (c, f) in column.iter_mut().zip(frames) {
                    *c = f.as_raw()[i];
                }
                column.sort_unstable();
                f32::from(column[column.len() / 2])
            })
            .collect();
        Ok(Background {
            width: w,
            height: h,
            level,
        })
    }

    /// Image size, pixels.
    pub fn dimensions(&self) -> (u32, u32) {
        (self.width, self.height)
    }

    /// Brightness of pixel `i` (row-major).
    #[inline]
    pub fn at(&self, i: usize) -> f32 {
        self.level[i]
    }

    /// Moves every pixel not in `frozen` a fraction `rate` towards the frame.
    pub fn update(&mut self, frame: &GrayImage, frozen: impl Iterator<Item = bool>, rate: f32) {
        for ((b, &v), f) in self.level.iter_mut().zip(frame.as_raw()).zip(frozen) {
            if !f {
                *b += rate * (f32::from(v) - *b);
            }
        }
    }

    /// The background as an image (rounded).
    pub fn to_image(&self) -> GrayImage {
        let raw = self
            .level
            .iter()
            .map(|v| v.round().clamp(0.0, 255.0) as u8)
            .collect();
        GrayImage::from_raw(self.width, self.height, raw).unwrap_or_else(|| GrayImage::new(1, 1))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_median_drops_a_dark_object_seen_in_a_minority_of_frames() {
        // Three 2×1 frames: pixel 0 is 200, 20 (object), 200 → median 200; pixel 1 is
        // 10, 20, 30 → median 20.
        let f = |a, b| GrayImage::from_raw(2, 1, vec![a, b]).unwrap();
        let bg = Background::median_of(&[f(200, 10), f(20, 20), f(200, 30)]).unwrap();
        assert_eq!((bg.at(0), bg.at(1)), (200.0, 20.0));
        assert!(Background::median_of(&[]).is_err());
        let other = GrayImage::new(3, 1);
        assert!(Background::median_of(&[f(1, 1), other]).is_err());
    }

    #[test]
    fn the_update_moves_only_unfrozen_pixels_by_the_rate() {
        let mut bg = Background::from_image(&GrayImage::from_raw(2, 1, vec![100, 100]).unwrap());
        let frame = GrayImage::from_raw(2, 1, vec![200, 200]).unwrap();
        bg.update(&frame, [false, true].into_iter(), 0.1);
        // 100 + 0.1 × (200 − 100) = 110; the frozen pixel stays 100.
        assert_eq!((bg.at(0), bg.at(1)), (110.0, 100.0));
    }
}
