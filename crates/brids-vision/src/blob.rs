//! The beetle's blob: pixels much darker than the background and not under a robot,
//! grouped into 4-connected components; the chosen one's moments in arena cm.

use crate::Background;
use crate::distortion::PixelMap;
use image::GrayImage;

/// How a pixel counts as foreground.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ForegroundRule {
    /// A pixel darker than `ratio × background` (default 0.5: a shadow darkens by
    /// about 0.7, the beetle by about 0.1).
    pub ratio: f32,
    /// And at least this many grey levels darker (default 25), against noise in dark
    /// corners.
    pub min_drop: f32,
}

impl Default for ForegroundRule {
    fn default() -> Self {
        ForegroundRule {
            ratio: 0.5,
            min_drop: 25.0,
        }
    }
}

/// Image moments of one blob, in arena cm.
#[derive(Debug, Clone, PartialEq)]
pub struct Blob {
    /// Pixels in the blob.
    pub area_px: usize,
    /// Area, cm² (pixels weighted by their footprint through the homography).
    pub area_cm2: f64,
    /// Centroid, cm.
    pub x_cm: f64,
    /// Centroid, cm.
    pub y_cm: f64,
    /// The major axis's direction, radians in (−π/2, π/2] (either end).
    pub axis_rad: f64,
    /// Major / minor standard deviation (1 for a disc).
    pub elongation: f64,
    /// Third standardised moment along the axis's positive direction: positive when
    /// the long thin end (the head) lies that way.
    pub skew: f64,
    /// Touches a masked (robot) pixel.
    pub touches_mask: bool,
    /// Bounding box in pixels: min col, min row, max col, max row.
    pub bbox_px: (u32, u32, u32, u32),
}

/// Where and how to look for blobs in one frame.
pub struct Search<'a> {
    /// The foreground rule.
    pub rule: ForegroundRule,
    /// Min col, min row, max col exclusive, max row exclusive.
    pub roi: (u32, u32, u32, u32),
    /// Whether pixel `(col, row)` is under a robot.
    pub masked: &'a dyn Fn(u32, u32) -> bool,
    /// Camera pixel → cm (lens undistorted, then the homography).
    pub px_to_cm: &'a PixelMap,
    /// Blobs smaller than this are dropped, pixels.
    pub min_area_px: usize,
}

/// Reusable buffers for blob search.
#[derive(Debug, Default)]
pub struct BlobFinder {
    fg: Vec<u8>,
    stack: Vec<u32>,
    pixels: Vec<u32>,
}

/// Foreground states in `fg`.
const BACK: u8 = 0;
const FORE: u8 = 1;
const MASKED: u8 = 2;
const SEEN: u8 = 3;

impl BlobFinder {
    /// Every blob of foreground (darker than the background by the rule, not under
    /// a robot) inside the search's region, in scan order.
    pub fn find(&mut self, frame: &GrayImage, bg: &Background, search: &Search<'_>) -> Vec<Blob> {
        let Search {
            rule,
            roi,
            masked,
            px_to_cm,
            min_area_px,
        } = *search;
        let w = frame.width() as usize;
        self.fg.clear();
        self.fg.resize(frame.as_raw().len(), BACK);
        let raw = frame.as_raw();
        for row in roi.1..roi.3 {
            for col in roi.0..roi.2 {
                let i = row as usize * w + col as usize;
                let (v, b) = (f32::from(raw[i]), bg.at(i));
                if v < rule.ratio * b && b - v >= rule.min_drop {
                    self.fg[i] = if masked(col, row) { MASKED } else { FORE };
                }
            }
        }
        let mut blobs = Vec::new();
        for row in roi.1..roi.3 {
            for col in roi.0..roi.2 {
                let i = row as usize * w + col as usize;
                if self.fg[i] == FORE {
                    let touches = self.flood(i as u32, w, roi);
                    if self.pixels.len() >= min_area_px {
                        blobs.push(moments(&self.pixels, w, touches, px_to_cm));
                    }
                }
            }
        }
        blobs
    }

    /// Per pixel, whether the last search found it in front of the background
    /// (foreground, masked or frozen by [`BlobFinder::freeze_disc`]): such pixels must
    /// not leak into the background.
    pub fn frozen(&self) -> impl Iterator<Item = bool> + '_ {
        self.fg.iter().map(|&s| s != BACK)
    }

    /// Freezes every pixel within `r_px` of `(u, v)` (a robot's body).
    pub fn freeze_disc(&mut self, w: u32, h: u32, (u, v): (f64, f64), r_px: f64) {
        if self.fg.len() != w as usize * h as usize {
            return;
        }
        let clampi = |x: f64, hi: u32| x.floor().clamp(0.0, f64::from(hi)) as u32;
        let (c0, c1) = (clampi(u - r_px, w), clampi(u + r_px + 1.0, w));
        let (r0, r1) = (clampi(v - r_px, h), clampi(v + r_px + 1.0, h));
        for row in r0..r1 {
            for col in c0..c1 {
                let (dx, dy) = (f64::from(col) + 0.5 - u, f64::from(row) + 0.5 - v);
                if dx * dx + dy * dy <= r_px * r_px {
                    self.fg[row as usize * w as usize + col as usize] = MASKED;
                }
            }
        }
    }

    /// Collects the 4-connected component of `start` into `pixels`; says whether it
    /// borders a masked pixel.
    fn flood(&mut self, start: u32, w: usize, roi: (u32, u32, u32, u32)) -> bool {
        self.pixels.clear();
        self.stack.clear();
        self.stack.push(start);
        self.fg[start as usize] = SEEN;
        let mut touches = false;
        while let Some(i) = self.stack.pop() {
            self.pixels.push(i);
            let (col, row) = (i as usize % w, i as usize / w);
            let mut visit = |j: usize| match self.fg[j] {
                FORE => {
                    self.fg[j] = SEEN;
                    self.stack.push(j as u32);
                }
                MASKED => touches = true,
                _ => {}
            };
            if col > roi.0 as usize {
                visit(i as usize - 1);
            }
            if col + 1 < roi.2 as usize {
                visit(i as usize + 1);
            }
            if row > roi.1 as usize {
                visit(i as usize - w);
            }
            if row + 1 < roi.3 as usize {
                visit(i as usize + w);
            }
        }
        touches
    }
}

/// Centroid, axis and skew of pixel centres mapped to cm.
fn moments(pixels: &[u32], w: usize, touches_mask: bool, h: &PixelMap) -> Blob {
    let mut pts = Vec::with_capacity(pixels.len());
    let mut bbox = (u32::MAX, u32::MAX, 0, 0);
    for &i in pixels {
        let (col, row) = ((i as usize % w) as u32, (i as usize / w) as u32);
        bbox = (
            bbox.0.min(col),
            bbox.1.min(row),
            bbox.2.max(col),
            bbox.3.max(row),
        );
        if let Some(p) = h.to_cm(f64::from(col) + 0.5, f64::from(row) + 0.5) {
            pts.push(p);
        }
    }
    let n = pts.len().max(1) as f64;
    let (mx, my) = pts
        .iter()
        .fold((0.0, 0.0), |a, p| (a.0 + p.0 / n, a.1 + p.1 / n));
    let (mut sxx, mut syy, mut sxy) = (0.0, 0.0, 0.0);
    for p in &pts {
        let (dx, dy) = (p.0 - mx, p.1 - my);
        sxx += dx * dx / n;
        syy += dy * dy / n;
        sxy += dx * dy / n;
    }
    let axis = 0.5 * (2.0 * sxy).atan2(sxx - syy);
    let (s, c) = axis.sin_cos();
    let (mut m2, mut m3, mut minor) = (0.0, 0.0, 0.0);
    for p in &pts {
        let (dx, dy) = (p.0 - mx, p.1 - my);
        let along = c * dx + s * dy;
        let across = -s * dx + c * dy;
        m2 += along * along / n;
        m3 += along * along * along / n;
        minor += across * across / n;
    }
    let skew = if m2 > 0.0 { m3 / m2.powf(1.5) } else { 0.0 };
    let px_area = h.pixel_area_cm2(mx, my);
    Blob {
        area_px: pixels.len(),
        area_cm2: pixels.len() as f64 * px_area,
        x_cm: mx,
        y_cm: my,
        axis_rad: axis,
        elongation: if minor > 0.0 {
            (m2 / minor).sqrt()
        } else {
            f64::INFINITY
        },
        skew,
        touches_mask,
        bbox_px: bbox,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Homography;

    fn identity() -> PixelMap {
        PixelMap::new(Homography::IDENTITY, None).unwrap()
    }

    #[test]
    fn a_drawn_bar_with_a_thin_end_gives_centroid_axis_and_skew() {
        // A 20 × 6 px background at 200; a dark bar rows 2..4 (3 rows), cols 4..12 (8
        // cols) plus a thin tail row 3, cols 12..16 (4 px): 24 + 4 = 28 px.
        let mut frame = GrayImage::from_pixel(20, 6, image::Luma([200]));
        for row in 2..5 {
            for col in 4..12 {
                frame.put_pixel(col, row, image::Luma([20]));
            }
        }
        for col in 12..16 {
            frame.put_pixel(col, 3, image::Luma([20]));
        }
        let bg = Background::from_image(&GrayImage::from_pixel(20, 6, image::Luma([200])));
        let mut finder = BlobFinder::default();
        let h = identity();
        let search = Search {
            rule: ForegroundRule::default(),
            roi: (0, 0, 20, 6),
            masked: &|_, _| false,
            px_to_cm: &h,
            min_area_px: 5,
        };
        let blobs = finder.find(&frame, &bg, &search);
        assert_eq!(blobs.len(), 1);
        let b = &blobs[0];
        assert_eq!(b.area_px, 28);
        // x centres: bar 3 rows × (4.5..11.5, mean 8.0) = 24 px at mean 8.0, tail 4 px
        // at centres 12.5..15.5, mean 14.0; centroid (24·8 + 4·14) / 28 = 248 / 28.
        assert!((b.x_cm - 248.0 / 28.0).abs() < 1e-9, "{}", b.x_cm);
        assert!((b.y_cm - 3.5).abs() < 1e-9);
        assert!(b.axis_rad.abs() < 1e-9);
        // The thin end lies at +x: positive skew.
        assert!(b.skew > 0.3, "{}", b.skew);
        assert_eq!(b.bbox_px, (4, 2, 15, 4));
    }

    #[test]
    fn masked_pixels_are_not_foreground_and_are_reported_as_touching() {
        let mut frame = GrayImage::from_pixel(10, 3, image::Luma([200]));
        for col in 1..9 {
            frame.put_pixel(col, 1, image::Luma([10]));
        }
        let bg = Background::from_image(&GrayImage::from_pixel(10, 3, image::Luma([200])));
        let mut finder = BlobFinder::default();
        let search = Search {
            rule: ForegroundRule::default(),
            roi: (0, 0, 10, 3),
            masked: &|c, _| c >= 6,
            px_to_cm: &identity(),
            min_area_px: 1,
        };
        let blobs = finder.find(&frame, &bg, &search);
        // Cols 1..6 remain (5 px), bordering the masked col 6.
        assert_eq!(blobs.len(), 1);
        assert_eq!(blobs[0].area_px, 5);
        assert!(blobs[0].touches_mask);
    }
}
