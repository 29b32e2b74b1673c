//! The fake lab's camera (`brids fake-lab --camera`): the synthetic camera over the
//! simulated table, straight overhead or tilted (a keystone) and behind a Brown lens,
//! and **calibrated as a real rig is**: a grid of tags is drawn through the same view
//! and fitted by the library's own calibration (`calibrate::from_grid` with a lens,
//! `calibrate::from_tags` without, the code behind `brids camera calibrate`), so the rig
//! the fake lab writes carries a fitted homography and lens, not the renderer's truth.
//! docs/VISION.md, "The camera in the live loop".

use crate::calibrate::{self, Calibrated};
use crate::offline::{grid_frame, save_grid, save_png};
use crate::{Camera, Conditions, PixelMap, Scene, SynthCamera, TagSettings, VisionError};
use brids_live::fake_lab::camera::{FakeCamera, FrameRenderer, View};
use brids_live::frame_stream::GrayFrame;
use std::path::Path;

/// Table visible around the platform in the fake lab's camera, cm on each side.
pub const FAKE_MARGIN_CM: f64 = 5.0;
/// The largest keystone tilt the fake camera draws (`Camera::with_keystone`: the top
/// edge `2 × tilt` narrower). At 0.15 the far tags have 0.7 of the near ones' pixels;
/// beyond it they fall under the detector's few pixels per cell at common sizes.
pub const MAX_TILT: f64 = 0.15;
/// The largest |k1| the fake camera draws: 0.25 moves the image corners by a quarter of
/// their distance from the centre, past what cheap wide lenses do; the lens fit was
/// measured up to |k1| = 0.15 (docs/VISION.md, "Lens distortion").
pub const MAX_K1: f64 = 0.25;
/// The largest |k2| the fake camera draws.
pub const MAX_K2: f64 = 0.1;
/// Spacing of the arena points where a map is measured over the platform, cm.
const LATTICE_CM: f64 = 2.5;

/// How the fake camera looks at the platform.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct FakeView {
    /// Keystone tilt, a fraction of the image (`Camera::with_keystone`; 0: straight
    /// overhead, 0.05: the top edge 10 % narrower), 0 to [`MAX_TILT`].
    pub tilt: f64,
    /// Brown radial distortion ρ² coefficient, centred, ρ = 1 at the image corners
    /// (k1 < 0 barrel), −[`MAX_K1`] to [`MAX_K1`]; 0 with `k2` 0: no lens.
    pub k1: f64,
    /// The ρ⁴ coefficient, −[`MAX_K2`] to [`MAX_K2`].
    pub k2: f64,
}

impl FakeView {
    /// Whether the view has a lens (k1 or k2 not zero).
    pub fn has_lens(&self) -> bool {
        self.k1 != 0.0 || self.k2 != 0.0
    }

    /// Refuses a tilt or lens outside the ranges above (the field named: `tilt`,
    /// `k1`, `k2`); the lens must also not fold over (`LensDistortion::problem`).
    pub fn check(&self) -> Result<(), VisionError> {
        let bad = |field, value: f64, message| {
            Err(VisionError::Setting {
                field,
                value: value.to_string(),
                message,
            })
        };
        if !(self.tilt.is_finite() && (0.0..=MAX_TILT).contains(&self.tilt)) {
            return bad(
                "tilt",
                self.tilt,
                "must be 0 to 0.15 (a fraction of the image)",
            );
        }
        if !(self.k1.is_finite() && self.k1.abs() <= MAX_K1) {
            return bad("k1", self.k1, "must be −0.25 to 0.25");
        }
        if !(self.k2.is_finite() && self.k2.abs() <= MAX_K2) {
            return bad("k2", self.k2, "must be −0.1 to 0.1");
        }
        // ρ is normalised, so whether the lens folds over does not depend on the size.
        if crate::distortion::centred(self.k1, self.k2, 2, 2)
            .problem()
            .is_some()
        {
            return Err(VisionError::Setting {
                field: "k1, k2",
                value: format!("{}, {}", self.k1, self.k2),
                message: "the lens folds over inside the image (1 + 3 k1 ρ² + 5 k2 ρ⁴ ≤ 0 somewhere)",
            });
        }
        Ok(())
    }
}

/// What the fake camera is asked to be.
#[derive(Debug, Clone, Copy)]
pub struct FakeCameraSpec<'a> {
    /// Platform width, cm.
    pub arena_w_cm: f64,
    /// Platform height, cm.
    pub arena_h_cm: f64,
    /// Frame width × height, pixels.
    pub size_px: (u32, u32),
    /// Picture conditions (also of the calibration frame).
    pub conditions: Conditions,
    /// Seeds the frames' noise (and, mixed, the calibration frame's).
    pub seed: u64,
    /// Tilt and lens.
    pub view: FakeView,
    /// Where to save the empty platform (PNG, no noise) for the rig, if anywhere.
    pub background: Option<&'a Path>,
}

impl FakeCameraSpec<'static> {
    /// Straight overhead, no lens, no background saved.
    pub fn overhead(
        (arena_w_cm, arena_h_cm): (f64, f64),
        size_px: (u32, u32),
        conditions: Conditions,
        seed: u64,
    ) -> Self {
        FakeCameraSpec {
            arena_w_cm,
            arena_h_cm,
            size_px,
            conditions,
            seed,
            view: FakeView::default(),
            background: None,
        }
    }
}

/// How the fake camera was calibrated, and how well, against the truth only the fake
/// lab knows.
#[derive(Debug, Clone, PartialEq)]
pub struct FakeCalibration {
    /// The library's fit (homography, lens, residuals, grid tags used).
    pub fit: Calibrated,
    /// Grid tags drawn.
    pub grid_tags: usize,
    /// The fitted map's largest error over the platform against the true camera, cm
    /// (every 2.5 cm, edges included: a true pixel mapped back through the fit).
    pub max_error_cm: f64,
    /// The fewest pixels a tag cell (0.5 cm) spans anywhere on the platform, through
    /// the true camera (below about 2.5 the detector starts to miss tags).
    pub min_px_per_cell: f64,
}

/// The synthetic camera drawing the fake lab's views.
pub struct SynthRenderer {
    camera: SynthCamera,
    arena_width_cm: f64,
    arena_height_cm: f64,
}

impl FrameRenderer for SynthRenderer {
    fn render(&mut self, view: &View) -> Result<GrayFrame, String> {
        let poses: Vec<_> = view.robots.iter().map(|r| r.1).collect();
        let ids: Vec<u32> = view.robots.iter().map(|r| r.0).collect();
        let scene = Scene::from_poses(
            self.arena_width_cm,
            self.arena_height_cm,
            &poses,
            &ids,
            view.beetle,
        );
        let img = self.camera.render(&scene).map_err(|e| e.to_string())?;
        Ok(GrayFrame {
            width_px: img.width(),
            height_px: img.height(),
            pixels: img.into_raw(),
        })
    }
}

/// The true camera of `spec`: overhead with [`FAKE_MARGIN_CM`] of table, then the
/// keystone, then the lens; refused when the platform does not fit in the frame (a
/// pincushion lens or a tilt pushing a corner out), naming the point.
pub fn true_camera(spec: &FakeCameraSpec<'_>) -> Result<Camera, VisionError> {
    spec.view.check()?;
    let (w, h) = spec.size_px;
    let camera = Camera::overhead(spec.arena_w_cm, spec.arena_h_cm, FAKE_MARGIN_CM, w, h)?
        .with_keystone(spec.view.tilt)?
        .with_distortion(spec.view.k1, spec.view.k2)?;
    let map = camera.pixel_map()?;
    for (x, y) in crate::tracker::platform_outline(spec.arena_w_cm, spec.arena_h_cm) {
        let inside = map.to_px(x, y).filter(|&(u, v)| {
            (0.0..=f64::from(w)).contains(&u) && (0.0..=f64::from(h)).contains(&v)
        });
        if inside.is_none() {
            return Err(VisionError::Setting {
                field: "view",
                value: format!(
                    "tilt {}, k1 {}, k2 {} at {w}×{h} px: platform point ({x:.1}, {y:.1}) cm",
                    spec.view.tilt, spec.view.k1, spec.view.k2
                ),
                message: "falls outside the frame (less pincushion k1 > 0, or less tilt)",
            });
        }
    }
    Ok(camera)
}

/// Arena points every [`LATTICE_CM`] over the platform, its edges included.
fn lattice(w_cm: f64, h_cm: f64) -> Vec<(f64, f64)> {
    let (nx, ny) = (
        (w_cm / LATTICE_CM).ceil() as u32,
        (h_cm / LATTICE_CM).ceil() as u32,
    );
    (0..=ny)
        .flat_map(|j| (0..=nx).map(move |i| (i, j)))
        .map(|(i, j)| {
            (
                w_cm * f64::from(i) / f64::from(nx),
                h_cm * f64::from(j) / f64::from(ny),
            )
        })
        .collect()
}

/// The fewest pixels 0.5 cm spans along x or y anywhere on the platform.
fn min_px_per_cell(map: &PixelMap, w_cm: f64, h_cm: f64) -> f64 {
    let span = |a: Option<(f64, f64)>, b: Option<(f64, f64)>| match (a, b) {
        (Some(a), Some(b)) => (a.0 - b.0).hypot(a.1 - b.1),
        _ => 0.0,
    };
    lattice(w_cm, h_cm)
        .into_iter()
        .map(|(x, y)| {
            let p = map.to_px(x, y);
            let dx = span(p, map.to_px(x + 0.5, y));
            dx.min(span(p, map.to_px(x, y + 0.5)))
        })
        .fold(f64::INFINITY, f64::min)
}

/// The largest distance, cm, between a platform point and where `fit` maps the pixel
/// the true camera (`truth`) shows it at.
pub fn max_error_cm(truth: &PixelMap, fit: &PixelMap, w_cm: f64, h_cm: f64) -> f64 {
    lattice(w_cm, h_cm)
        .into_iter()
        .map(
            |(x, y)| match truth.to_px(x, y).and_then(|(u, v)| fit.to_cm(u, v)) {
                Some((a, b)) => (a - x).hypot(b - y),
                None => f64::INFINITY,
            },
        )
        .fold(0.0, f64::max)
}

/// The fake lab's camera for `spec`, calibrated from a grid frame drawn through the same
/// view: with a lens by `calibrate::from_grid` (centres and corners, 4 cm tags: the
/// homography and k1, k2), without one by `calibrate::from_tags` (the homography). The
/// [`FakeCamera`] carries the fit (what the written rig says); its renderer draws the
/// truth. With `spec.background`, the empty platform is saved there, and the grid
/// frame and its tags beside it (`….grid.png`, `….grid.csv`, for `brids camera
/// calibrate`). Quad decimation 2 where a tag cell spans at least 4.5 pixels
/// everywhere on the platform, else 1.
pub fn fake_camera(
    spec: &FakeCameraSpec<'_>,
) -> Result<(FakeCamera, FakeCalibration), VisionError> {
    let camera = true_camera(spec)?;
    let (w_cm, h_cm) = (spec.arena_w_cm, spec.arena_h_cm);
    let truth = camera.pixel_map()?;
    let min_px = min_px_per_cell(&truth, w_cm, h_cm);
    let decimate = if min_px >= 4.5 { 2.0 } else { 1.0 };
    let settings = TagSettings {
        decimate,
        ..TagSettings::default()
    };
    let grid_seed = spec.seed ^ 0x0067_7269_6400;
    let (grid, refs) = grid_frame(camera, spec.conditions, grid_seed, (w_cm, h_cm))?;
    let fit = if spec.view.has_lens() {
        calibrate::from_grid(
            &grid,
            &refs,
            Some(crate::Bodies::default().tag_side_cm),
            settings,
        )?
    } else {
        calibrate::from_tags(&grid, &refs, settings)?
    };
    let fitted = PixelMap::new(fit.px_to_cm, fit.distortion)?;
    if let Some(path) = spec.background {
        let quiet = Conditions {
            noise_sigma: 0.0,
            ..spec.conditions
        };
        let empty = Scene::from_poses(w_cm, h_cm, &[], &[], None);
        save_png(&SynthCamera::new(camera, quiet, 0)?.render(&empty)?, path)?;
        save_grid(&grid, &refs, &path.with_extension("grid.png"))?;
    }
    let cam = FakeCamera {
        renderer: Box::new(SynthRenderer {
            camera: SynthCamera::new(camera, spec.conditions, spec.seed)?,
            arena_width_cm: w_cm,
            arena_height_cm: h_cm,
        }),
        px_to_cm: fit.px_to_cm.0,
        distortion: fit.distortion,
        background: spec.background.map(Path::to_path_buf),
        decimate,
        width_px: spec.size_px.0,
        height_px: spec.size_px.1,
    };
    let report = FakeCalibration {
        max_error_cm: max_error_cm(&truth, &fitted, w_cm, h_cm),
        grid_tags: refs.len(),
        min_px_per_cell: min_px,
        fit,
    };
    Ok((cam, report))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn spec(view: FakeView) -> FakeCameraSpec<'static> {
        FakeCameraSpec {
            view,
            ..FakeCameraSpec::overhead((120.0, 90.0), (640, 480), Conditions::CLEAN, 1)
        }
    }

    #[test]
    fn views_out_of_range_are_refused_naming_the_setting() {
        for (view, field) in [
            (
                FakeView {
                    tilt: -0.01,
                    ..FakeView::default()
                },
                "tilt = -0.01",
            ),
            (
                FakeView {
                    tilt: 0.2,
                    ..FakeView::default()
                },
                "tilt = 0.2",
            ),
            (
                FakeView {
                    tilt: f64::NAN,
                    ..FakeView::default()
                },
                "tilt = NaN",
            ),
            (
                FakeView {
                    k1: -0.3,
                    ..FakeView::default()
                },
                "k1 = -0.3",
            ),
            (
                FakeView {
                    k1: 0.1,
                    k2: 0.2,
                    ..FakeView::default()
                },
                "k2 = 0.2",
            ),
            // 1 + 3 (−0.25) + 5 (−0.1) = −0.25 ≤ 0 at ρ = 1: folds over.
            (
                FakeView {
                    k1: -0.25,
                    k2: -0.1,
                    ..FakeView::default()
                },
                "k1, k2 = -0.25, -0.1: the lens folds over",
            ),
        ] {
            let e = true_camera(&spec(view)).unwrap_err().to_string();
            assert!(e.starts_with(field), "{e}");
        }
        // A pincushion lens of 0.25 pushes the platform's corners out of the frame:
        // at 4.8 px/cm the corner (0, 0) cm is (288, 216) px from the centre, ρ =
        // 360 / 400 = 0.9 of the half diagonal, seen at 0.9 × (1 + 0.25 × 0.81) = 1.08
        // > 1, beyond the image's corner.
        let e = true_camera(&spec(FakeView {
            k1: 0.25,
            ..FakeView::default()
        }))
        .unwrap_err()
        .to_string();
        assert!(e.contains("falls outside the frame"), "{e}");
        assert!(
            true_camera(&spec(FakeView {
                tilt: 0.15,
                k1: -0.25,
                k2: 0.1
            }))
            .is_ok()
        );
    }

    #[test]
    fn the_truth_maps_to_itself_and_the_lattice_covers_the_edges() {
        // 120 / 2.5 = 48 and 90 / 2.5 = 36 steps: 49 × 37 points, corners included.
        let l = lattice(120.0, 90.0);
        assert_eq!(l.len(), 49 * 37);
        assert!(l.contains(&(0.0, 0.0)) && l.contains(&(120.0, 90.0)));
        let cam = true_camera(&spec(FakeView {
            tilt: 0.05,
            k1: -0.1,
            k2: 0.0,
        }))
        .unwrap();
        let m = cam.pixel_map().unwrap();
        assert!(max_error_cm(&m, &m, 120.0, 90.0) < 1e-9);
        // Straight overhead at 640 × 480: min(640 / 130, 480 / 100) = min(4.92, 4.8)
        // = 4.8 px/cm, so 2.4 px per 0.5 cm cell.
        let flat = true_camera(&spec(FakeView::default())).unwrap();
        let px = min_px_per_cell(&flat.pixel_map().unwrap(), 120.0, 90.0);
        assert!((px - 2.4).abs() < 1e-9, "{px}");
    }
}
