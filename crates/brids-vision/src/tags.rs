//! AprilTag detection through the real library (libapriltag via the `apriltag` crate):
//! a grayscale frame in, tag ids with their centre, corners and decision margin out,
//! in pixels.

use crate::VisionError;
use image::GrayImage;

/// Detector settings (the library's own knobs).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TagSettings {
    /// Quad detection on an image shrunk by this factor (default 2.0: 4× faster; 1.0
    /// for tags under about 4 px per cell). The decoding still uses full resolution.
    pub decimate: f32,
    /// Gaussian blur before quad detection, pixels (default 0.8: sensor noise makes
    /// many small segments, and the library then spends 2× longer finding quads;
    /// decoding still samples the sharp image).
    pub sigma: f32,
    /// Snap quad edges to strong gradients (default true; improves corners).
    pub refine_edges: bool,
    /// Bit errors the decoder may correct (default 1; tag36h11 allows up to 3, but
    /// each more raises the false-positive rate).
    pub bits_corrected: usize,
    /// Worker threads the library may use within one frame (default 1; 0 is taken as
    /// 1).
    pub threads: usize,
}

impl Default for TagSettings {
    fn default() -> Self {
        TagSettings {
            decimate: 2.0,
            sigma: 0.8,
            refine_edges: true,
            bits_corrected: 1,
            threads: 1,
        }
    }
}

/// One detected tag, in pixels.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TagDetection {
    /// The tag's id in tag36h11.
    pub id: u32,
    /// Bits the decoder corrected.
    pub hamming: u32,
    /// The decoder's decision margin (mean distance of the data bits from the
    /// black/white threshold, grey levels); higher is surer.
    pub decision_margin: f32,
    /// The centre, pixels.
    pub center_px: (f64, f64),
    /// The black border's corners, pixels, in the library's order: for a tag seen
    /// upright, bottom-left, bottom-right, top-right, top-left.
    pub corners_px: [(f64, f64); 4],
}

impl TagSettings {
    /// Blur before quad detection for the live camera, pixels (docs/BENCHMARKS.md,
    /// "Camera to command").
    pub const LIVE_SIGMA: f32 = 1.2;

    /// The live camera's settings: the defaults with a 1.2 px blur before quad
    /// detection instead of 0.8, so that a 1280 × 960 frame's whole tracking fits in one
    /// frame period at 30 fps on two cores shared with the host loop (on mild frames the
    /// library finds fewer tiny segments and takes about half the time) while every
    /// robot is still found; 1.6 px would lose half the robots. Offline tracking keeps
    /// 0.8 px, which has margin on noisier frames.
    pub fn live() -> Self {
        TagSettings {
            sigma: Self::LIVE_SIGMA,
            ..TagSettings::default()
        }
    }

    /// The live settings at a rig's quad decimation: [`TagSettings::live`] where quads
    /// are searched on a decimated image (decimation 2 or more: tag cells of about
    /// 4.5 px and more, as measured); at decimation 1 (small cells, e.g. 2.4 px at
    /// 640 × 480) the default 0.8 px blur, since a stronger one was not measured there
    /// and 1.6 px already merges 4.9 px cells.
    pub fn live_at(decimate: f32) -> Self {
        let base = if decimate >= 2.0 {
            Self::live()
        } else {
            Self::default()
        };
        TagSettings { decimate, ..base }
    }
}

/// The library's detector with a reusable image buffer.
pub struct TagDetector {
    detector: apriltag::Detector,
    buffer: Option<apriltag::Image>,
    settings: TagSettings,
}

impl std::fmt::Debug for TagDetector {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("TagDetector")
            .field("settings", &self.settings)
            .finish()
    }
}

impl TagDetector {
    /// A tag36h11 detector on `settings.threads` threads.
    pub fn new(settings: TagSettings) -> Result<TagDetector, VisionError> {
        if !(settings.decimate >= 1.0 && settings.decimate <= 8.0) {
            return Err(VisionError::Setting {
                field: "decimate",
                value: settings.decimate.to_string(),
                message: "must be between 1 and 8",
            });
        }
        if settings.bits_corrected > 3 {
            return Err(VisionError::Setting {
                field: "bits_corrected",
                value: settings.bits_corrected.to_string(),
                message: "tag36h11 corrects at most 3 bits",
            });
        }
        let family = apriltag::Family::tag_36h11();
        let mut detector = apriltag::Detector::builder()
            .add_family_bits(family, settings.bits_corrected)
            .build()
            .map_err(|e| VisionError::Detector(e.to_string()))?;
        detector.set_thread_number(settings.threads.clamp(1, 64) as _);
        detector.set_decimation(settings.decimate);
        detector.set_sigma(settings.sigma);
        detector.set_refine_edges(settings.refine_edges);
        Ok(TagDetector {
            detector,
            buffer: None,
            settings,
        })
    }

    /// The settings in force.
    pub fn settings(&self) -> TagSettings {
        self.settings
    }

    /// Every tag in `frame`, sorted by id then margin (best first).
    pub fn detect(&mut self, frame: &GrayImage) -> Result<Vec<TagDetection>, VisionError> {
        let (w, h) = (frame.width() as usize, frame.height() as usize);
        let fits = self
            .buffer
            .as_ref()
            .is_some_and(|b| b.width() == w && b.height() == h);
        if !fits {
            let img = apriltag::Image::zeros_with_alignment(
                w,
                h,
                apriltag::image_buf::DEFAULT_ALIGNMENT_U8,
            )
            .map_err(|e| VisionError::Detector(e.to_string()))?;
            self.buffer = Some(img);
        }
        let Some(buf) = self.buffer.as_mut() else {
            return Err(VisionError::Detector("no image buffer".into()));
        };
        let stride = buf.stride();
        let dst = buf.as_slice_mut();
        for (row, src) in frame.as_raw().chunks_exact(w).enumerate() {
            dst[row * stride..row * stride + w].copy_from_slice(src);
        }
        let mut out: Vec<TagDetection> = self
            .detector
            .detect(buf)
            .iter()
            .map(|d| {
                let c = d.center();
                let p = d.corners();
                TagDetection {
                    id: d.id() as u32,
                    hamming: d.hamming() as u32,
                    decision_margin: d.decision_margin(),
                    center_px: (c[0], c[1]),
                    corners_px: p.map(|q| (q[0], q[1])),
                }
            })
            .collect();
        out.sort_by(|a, b| {
            a.id.cmp(&b.id)
                .then(b.decision_margin.total_cmp(&a.decision_margin))
        });
        Ok(out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_live_blur_applies_only_where_quads_are_decimated() {
        let d2 = TagSettings::live_at(2.0);
        assert_eq!((d2.decimate, d2.sigma), (2.0, 1.2));
        let d3 = TagSettings::live_at(3.0);
        assert_eq!((d3.decimate, d3.sigma), (3.0, 1.2));
        // Decimation 1: small tag cells keep the default 0.8 px.
        let d1 = TagSettings::live_at(1.0);
        assert_eq!((d1.decimate, d1.sigma), (1.0, 0.8));
        // Everything else is the default.
        let rest = TagSettings {
            decimate: 2.0,
            sigma: 1.2,
            ..TagSettings::default()
        };
        assert_eq!(d2, rest);
    }
}
