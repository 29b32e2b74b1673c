//! The synthetic camera: renders a [`Scene`] into a grayscale frame as a camera would
//! see it (supersampled, uneven light, shadows, blur, sensor noise), from a seeded
//! generator, with the scene itself as exact ground truth.

use crate::scene::{Shader, TagArt};
use crate::{Camera, Scene, TagFamily, VisionError};
use image::GrayImage;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

/// How bad the picture is.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Conditions {
    /// Sensor noise, standard deviation in grey levels (0–255; default 0).
    pub noise_sigma: f64,
    /// Gaussian blur (defocus, motion), standard deviation in pixels (default 0).
    pub blur_px: f64,
    /// Light falling off towards the image corners: brightness at a corner is
    /// `1 − vignette` of the centre's (default 0).
    pub vignette: f64,
    /// Light from one side: brightness changes by `±gradient / 2` from the left to the
    /// right edge (default 0).
    pub gradient: f64,
    /// Shadows cast by robots and the beetle, offset in cm (default none).
    pub shadow_offset_cm: Option<(f64, f64)>,
    /// Brightness of a white surface under full light, grey levels (default 230).
    pub white_level: f64,
}

impl Conditions {
    /// A perfect picture.
    pub const CLEAN: Conditions = Conditions {
        noise_sigma: 0.0,
        blur_px: 0.0,
        vignette: 0.0,
        gradient: 0.0,
        shadow_offset_cm: None,
        white_level: 230.0,
    };

    /// A cheap camera under a desk lamp: noise 6, blur 0.8 px, vignette 0.25,
    /// gradient 0.2, shadows 0.8 cm.
    pub const NOISY: Conditions = Conditions {
        noise_sigma: 6.0,
        blur_px: 0.8,
        vignette: 0.25,
        gradient: 0.2,
        shadow_offset_cm: Some((0.6, -0.5)),
        white_level: 230.0,
    };

    /// Between the two: noise 3, blur 0.5 px, vignette 0.12, gradient 0.1, shadows.
    pub const MILD: Conditions = Conditions {
        noise_sigma: 3.0,
        blur_px: 0.5,
        vignette: 0.12,
        gradient: 0.1,
        shadow_offset_cm: Some((0.4, -0.3)),
        white_level: 230.0,
    };
}

/// Renders scenes; owns the noise generator.
pub struct SynthCamera {
    /// Geometry.
    pub camera: Camera,
    /// Picture quality.
    pub conditions: Conditions,
    px_to_cm: crate::distortion::PixelMap,
    art: TagArt,
    rng: ChaCha8Rng,
}

impl SynthCamera {
    /// A camera with `conditions` whose noise comes from `seed`.
    pub fn new(camera: Camera, conditions: Conditions, seed: u64) -> Result<Self, VisionError> {
        Ok(SynthCamera {
            camera,
            conditions,
            px_to_cm: camera.pixel_map()?,
            art: TagArt::new(TagFamily::tag36h11()?),
            rng: ChaCha8Rng::seed_from_u64(seed),
        })
    }

    /// One frame of `scene`.
    pub fn render(&mut self, scene: &Scene) -> Result<GrayImage, VisionError> {
        let ids = scene.robots.iter().map(|r| r.marker_id);
        let beetle_tag = scene.beetle.and_then(|b| b.tag);
        self.art.prepare(ids.chain(beetle_tag))?;
        let shader = Shader::new(scene, &self.art, self.conditions.shadow_offset_cm);
        let (w, h) = (
            self.camera.width_px as usize,
            self.camera.height_px as usize,
        );
        // Two pixels' width in cm at the image centre (widened by the most a lens
        // shrinks the picture anywhere), for the flat-floor shortcut.
        let pad_cm = 2.0
            * self
                .px_to_cm
                .pixel_area_cm2(0.5 * scene.arena_width_cm, 0.5 * scene.arena_height_cm)
                .sqrt()
            / self.camera.distortion.map_or(1.0, |d| least_scale(&d));
        let mut lum = vec![0f32; w * h];
        for (row, line) in lum.chunks_mut(w).enumerate() {
            for (col, v) in line.iter_mut().enumerate() {
                *v = self.pixel(&shader, col, row, pad_cm);
            }
        }
        if self.conditions.blur_px > 0.0 {
            gaussian_blur(&mut lum, w, h, self.conditions.blur_px);
        }
        Ok(self.expose(&lum, w, h))
    }

    /// Mean reflectance × light over a 2 × 2 grid inside pixel `(col, row)`, or
    /// the centre's alone where nothing but flat floor is within a pixel or two.
    fn pixel(&self, shader: &Shader<'_>, col: usize, row: usize, pad_cm: f64) -> f32 {
        let (uc, vc) = (col as f64 + 0.5, row as f64 + 0.5);
        let light = self.light(uc, vc) as f32;
        let Some((x, y)) = self.px_to_cm.to_cm(uc, vc) else {
            return 0.0;
        };
        if !shader.busy(x, y, pad_cm) {
            return shader.at(x, y) * light;
        }
        let mut sum = 0.0;
        for (dx, dy) in [(0.25, 0.25), (0.75, 0.25), (0.25, 0.75), (0.75, 0.75)] {
            let (u, v) = (col as f64 + dx, row as f64 + dy);
            if let Some((x, y)) = self.px_to_cm.to_cm(u, v) {
                sum += shader.at(x, y);
            }
        }
        0.25 * sum * light
    }

    fn light(&self, u: f64, v: f64) -> f64 {
        let (w, h) = (
            f64::from(self.camera.width_px),
            f64::from(self.camera.height_px),
        );
        let (nx, ny) = (2.0 * u / w - 1.0, 2.0 * v / h - 1.0);
        let r2 = 0.5 * (nx * nx + ny * ny);
        1.0 - self.conditions.vignette * r2 + 0.5 * self.conditions.gradient * nx
    }

    fn expose(&mut self, lum: &[f32], w: usize, h: usize) -> GrayImage {
        let white = self.conditions.white_level;
        let sigma = self.conditions.noise_sigma;
        let mut img = GrayImage::new(w as u32, h as u32);
        for (p, &l) in img.as_mut().iter_mut().zip(lum) {
            // The project's one normal sampler (brids_env::draw), as the simulator's.
            let n = if sigma > 0.0 {
                sigma * brids_env::draw::standard_normal(&mut self.rng)
            } else {
                0.0
            };
            *p = (f64::from(l) * white / 0.95 + n).round().clamp(0.0, 255.0) as u8;
        }
        img
    }
}

/// The smallest local scale of a lens over ρ ∈ [0, 1], radial (`1 + 3 k1 ρ² + 5 k2 ρ⁴`)
/// or tangential (`1 + k1 ρ² + k2 ρ⁴`), sampled at 51 points; at most 1.
fn least_scale(d: &crate::LensDistortion) -> f64 {
    (0..=50)
        .map(|i| (f64::from(i) / 50.0).powi(2))
        .map(|r2| {
            let radial = 1.0 + 3.0 * d.k1 * r2 + 5.0 * d.k2 * r2 * r2;
            radial.min(1.0 + d.k1 * r2 + d.k2 * r2 * r2)
        })
        .fold(1.0, f64::min)
        .max(1e-3)
}

/// Separable Gaussian blur in place, kernel radius 3σ, edges clamped.
fn gaussian_blur(buf: &mut [f32], w: usize, h: usize, sigma: f64) {
    let r = (3.0 * sigma).ceil() as isize;
    let mut k: Vec<f32> = (-r..=r)
        .map(|i| (-(i * i) as f64 / (2.0 * sigma * sigma)).exp() as f32)
        .collect();
    let total: f32 = k.iter().sum();
    k.iter_mut().for_each(|v| *v /= total);
    let mut tmp = vec![0f32; buf.len()];
    let clamp = |i: isize, n: usize| i.clamp(0, n as isize - 1) as usize;
    for y in 0..h {
        for x in 0..w {
            tmp[y * w + x] = (-r..=r)
                .zip(&k)
                .map(|(d, kv)| kv * buf[y * w + clamp(x as isize + d, w)])
                .sum();
        }
    }
    for y in 0..h {
        for x in 0..w {
            buf[y * w + x] = (-r..=r)
                .zip(&k)
                .map(|(d, kv)| kv * tmp[clamp(y as isize + d, h) * w + x])
                .sum();
        }
    }
}
