//! Synthetic sequences: robots and a beetle moving over the platform, drawn by the
//! synthetic camera, with the exact poses beside every frame. A seeded generator
//! drives everything; the same seed gives the same frames and truth.

use crate::{Camera, Conditions, Scene, SceneBeetle, SceneRobot, SynthCamera, VisionError};
use brids_geom::{Pose, wrap_angle as wrap};
use image::GrayImage;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::f64::consts::PI;

/// What a sequence shows.
#[derive(Debug, Clone, PartialEq)]
pub struct SequenceSpec {
    /// Platform width, cm (default 120).
    pub arena_width_cm: f64,
    /// Platform height, cm (default 90).
    pub arena_height_cm: f64,
    /// The robots' tag ids (default 1, 2).
    pub robot_markers: Vec<u32>,
    /// Frames per second (default 30).
    pub fps: f64,
    /// The beetle's walking speed, cm/s (default 2.5; it also stops now and then).
    pub beetle_speed_cm_s: f64,
    /// The robots' speed, cm/s (default 4).
    pub robot_speed_cm_s: f64,
    /// Frames `[start, end)` during which the beetle is hidden (default none).
    pub hidden_frames: Option<(usize, usize)>,
    /// The camera.
    pub camera: Camera,
    /// Picture quality.
    pub conditions: Conditions,
}

impl SequenceSpec {
    /// The defaults at `width × height` pixels, straight overhead, 5 cm of table seen.
    pub fn new(width_px: u32, height_px: u32, conditions: Conditions) -> Result<Self, VisionError> {
        Ok(SequenceSpec {
            arena_width_cm: 120.0,
            arena_height_cm: 90.0,
            robot_markers: vec![1, 2],
            fps: 30.0,
            beetle_speed_cm_s: 2.5,
            robot_speed_cm_s: 4.0,
            hidden_frames: None,
            camera: Camera::overhead(120.0, 90.0, 5.0, width_px, height_px)?,
            conditions,
        })
    }
}

/// The truth of one frame.
#[derive(Debug, Clone, PartialEq)]
pub struct Truth {
    /// Frame index.
    pub frame: usize,
    /// Time, s.
    pub t_s: f64,
    /// The scene drawn (robots' and the beetle's exact poses).
    pub scene: Scene,
}

impl Truth {
    /// Whether the beetle is visible.
    pub fn beetle_visible(&self) -> bool {
        self.scene.beetle.is_some_and(|b| !b.hidden)
    }
}

/// Generates frames one by one.
pub struct Sequence {
    spec: SequenceSpec,
    camera: SynthCamera,
    rng: ChaCha8Rng,
    scene: Scene,
    beetle_still_s: f64,
    frame: usize,
}

impl Sequence {
    /// A sequence from `seed` (motion and sensor noise both derive from it).
    pub fn new(spec: SequenceSpec, seed: u64) -> Result<Sequence, VisionError> {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let camera = SynthCamera::new(spec.camera, spec.conditions, rng.random())?;
        let (w, h) = (spec.arena_width_cm, spec.arena_height_cm);
        let beetle = Pose::new(
            rng.random_range(0.3 * w..0.7 * w),
            rng.random_range(0.3 * h..0.7 * h),
            rng.random_range(-PI..PI),
        );
        let robots = spec
            .robot_markers
            .iter()
            .enumerate()
            .map(|(k, &marker_id)| {
                let x = w * (0.15 + 0.7 * (k as f64 + 0.5) / spec.robot_markers.len() as f64);
                let y = if k % 2 == 0 { 0.2 * h } else { 0.8 * h };
                SceneRobot {
                    marker_id,
                    pose: Pose::new(x, y, rng.random_range(-PI..PI)),
                }
            })
            .collect();
        let scene = Scene {
            arena_width_cm: w,
            arena_height_cm: h,
            robots,
            beetle: Some(SceneBeetle {
                pose: beetle,
                hidden: false,
                tag: None,
            }),
            bodies: Default::default(),
        };
        Ok(Sequence {
            spec,
            camera,
            rng,
            scene,
            beetle_still_s: 0.0,
            frame: 0,
        })
    }

    /// The empty platform as this camera sees it (a saved background).
    pub fn background(&mut self) -> Result<GrayImage, VisionError> {
        let empty = Scene {
            robots: Vec::new(),
            beetle: None,
            ..self.scene.clone()
        };
        self.camera.render(&empty)
    }

    /// The next frame and its truth.
    pub fn next_frame(&mut self) -> Result<(GrayImage, Truth), VisionError> {
        if self.frame > 0 {
            self.step();
        }
        let hidden = self
            .spec
            .hidden_frames
            .is_some_and(|(a, b)| (a..b).contains(&self.frame));
        if let Some(b) = self.scene.beetle.as_mut() {
            b.hidden = hidden;
        }
        let img = self.camera.render(&self.scene)?;
        let truth = Truth {
            frame: self.frame,
            t_s: self.frame as f64 / self.spec.fps,
            scene: self.scene.clone(),
        };
        self.frame += 1;
        Ok((img, truth))
    }

    /// Moves everything by one frame.
    fn step(&mut self) {
        let dt = 1.0 / self.spec.fps;
        let (w, h) = (self.spec.arena_width_cm, self.spec.arena_height_cm);
        let margin = 8.0;
        if let Some(b) = self.scene.beetle.as_mut() {
            let p = &mut b.pose;
            if self.beetle_still_s > 0.0 {
                self.beetle_still_s -= dt;
            } else if self.rng.random::<f64>() < 0.3 * dt {
                // About one pause every three seconds, 0.5–2 s long.
                self.beetle_still_s = self.rng.random_range(0.5..2.0);
            } else {
                p.heading_rad += self.rng.random_range(-1.5..1.5) * dt;
                let to_centre = (0.5 * h - p.pos.y).atan2(0.5 * w - p.pos.x);
                if p.pos.x < margin
                    || p.pos.y < margin
                    || p.pos.x > w - margin
                    || p.pos.y > h - margin
                {
                    p.heading_rad += 2.0 * dt * (to_centre - p.heading_rad).sin();
                }
                p.heading_rad = wrap(p.heading_rad);
                let v = self.spec.beetle_speed_cm_s * dt;
                p.pos.x += v * p.heading_rad.cos();
                p.pos.y += v * p.heading_rad.sin();
            }
        }
        let beetle = self.scene.beetle.map(|b| b.pose.pos);
        let positions: Vec<_> = self.scene.robots.iter().map(|r| r.pose.pos).collect();
        for (k, r) in self.scene.robots.iter_mut().enumerate() {
            let p = &mut r.pose;
            p.heading_rad = wrap(p.heading_rad + self.rng.random_range(-1.0..1.0) * dt);
            let v = self.spec.robot_speed_cm_s * dt;
            let next = (
                p.pos.x + v * p.heading_rad.cos(),
                p.pos.y + v * p.heading_rad.sin(),
            );
            let inside =
                next.0 > margin && next.1 > margin && next.0 < w - margin && next.1 < h - margin;
            let clear_of_beetle = beetle.is_none_or(|b| (b.x - next.0).hypot(b.y - next.1) > 9.0);
            let clear_of_robots = positions
                .iter()
                .enumerate()
                .all(|(j, q)| j == k || (q.x - next.0).hypot(q.y - next.1) > 9.0);
            if inside && clear_of_beetle && clear_of_robots {
                p.pos.x = next.0;
                p.pos.y = next.1;
            } else {
                p.heading_rad = wrap(p.heading_rad + 0.5 * PI);
            }
        }
    }
}
