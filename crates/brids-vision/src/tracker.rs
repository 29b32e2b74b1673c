//! `track_frame`: one grayscale frame in, every robot's and the beetle's pose out, in
//! arena centimetres, each with a quality.

use crate::blob::Search;
use crate::distortion::{LensDistortion, PixelMap};
use crate::{
    Background, BeetleSettings, BeetleState, Blob, BlobFinder, ForegroundRule, Homography,
    TagDetector, TagPose, TagSettings, VisionError, tag_pose,
};
use brids_live::{Pose, Quality};
use image::GrayImage;

/// Everything the tracker needs to know about the table.
#[derive(Debug, Clone, PartialEq)]
pub struct TrackerConfig {
    /// Pixel → arena cm (from `brids camera calibrate`), applied to undistorted pixels.
    pub px_to_cm: Homography,
    /// The lens's radial distortion, undone on every detected point before
    /// `px_to_cm` (the rig's `tracker.calibration.distortion`; default `None`: a
    /// perfect lens).
    pub distortion: Option<LensDistortion>,
    /// Platform width, cm: the beetle is only looked for on the platform.
    pub arena_width_cm: f64,
    /// Platform height, cm.
    pub arena_height_cm: f64,
    /// The robots' tag ids (the rig's `robot.marker_id`s).
    pub robot_markers: Vec<u32>,
    /// The id the beetle's pose is reported under (the rig's `beetle.marker_id`).
    pub beetle_marker: u32,
    /// Look for a tag with this id on the beetle; when seen it overrides the blob.
    pub beetle_tag: Option<u32>,
    /// The AprilTag detector's settings.
    pub tags: TagSettings,
    /// Decision margin at or above which a tag pose is `Good` (default 30).
    pub good_margin: f32,
    /// Around each robot's tag centre this far is robot, not beetle, cm (default 4.5).
    pub robot_mask_cm: f64,
    /// Foreground rule.
    pub foreground: ForegroundRule,
    /// The beetle detector.
    pub beetle: BeetleSettings,
    /// Background learning rate per frame where nothing covers it (default 0.01).
    pub background_rate: f32,
    /// Frames whose median becomes the background when none is given (default 10;
    /// the beetle is `Lost` until then).
    pub learn_frames: usize,
}

impl TrackerConfig {
    /// Defaults for a platform of `w × h` cm seen through `px_to_cm`.
    pub fn new(
        px_to_cm: Homography,
        w: f64,
        h: f64,
        robot_markers: Vec<u32>,
        beetle_marker: u32,
    ) -> Self {
        TrackerConfig {
            px_to_cm,
            distortion: None,
            arena_width_cm: w,
            arena_height_cm: h,
            robot_markers,
            beetle_marker,
            beetle_tag: None,
            tags: TagSettings::default(),
            good_margin: 30.0,
            robot_mask_cm: 4.5,
            foreground: ForegroundRule::default(),
            beetle: BeetleSettings::default(),
            background_rate: 0.01,
            learn_frames: 10,
        }
    }
}

/// Which object a tracked pose belongs to.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Object {
    /// A robot, by tag id.
    Robot(u32),
    /// The beetle.
    Beetle,
}

/// How a pose was measured.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Measured {
    /// From a tag, with its decision margin.
    Tag {
        /// The decoder's decision margin (of the best detection).
        margin: f32,
        /// Detections of this marker in the frame: 1, or more when the id was seen
        /// twice (a second tag printed with it, a reflection); the pose then comes from
        /// the best-supported detection and is `Poor`, never used to move a robot.
        seen: u32,
    },
    /// From the foreground blob, with its area.
    Blob {
        /// Blob area, cm².
        area_cm2: f64,
    },
    /// Not seen in this frame: the last pose, held.
    Held,
}

/// One object in one frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Tracked {
    /// Which object.
    pub object: Object,
    /// The pose (`marker_id` is the robot's tag or the rig's beetle marker).
    pub pose: Pose,
    /// How it was measured.
    pub measured: Measured,
}

/// Everything found in one frame.
#[derive(Debug, Clone, PartialEq)]
pub struct FrameTrack {
    /// The frame's time, s.
    pub t_s: f64,
    /// Robots in `robot_markers` order (missing ones never seen so far are left out),
    /// then the beetle (left out until first seen).
    pub objects: Vec<Tracked>,
    /// Tags seen that are neither a robot's nor the beetle's (reference tags).
    pub other_tags: Vec<TagPose>,
    /// Detections of a robot's or the beetle's marker other than the one its pose came
    /// from (the marker was seen more than once: [`Measured::Tag`]'s `seen`).
    pub duplicates: Vec<TagPose>,
    /// The beetle's blob in this frame, if any (for drawing).
    pub beetle_blob: Option<Blob>,
}

/// The best-supported detection of marker `id` among `tags` (sorted by id, then
/// margin, best first) and how many detections of it there are.
fn best_tag(tags: &[TagPose], id: u32) -> Option<(&TagPose, u32)> {
    let first = tags.iter().position(|t| t.id == id)?;
    let seen = tags[first..].iter().take_while(|t| t.id == id).count();
    Some((&tags[first], seen as u32))
}

/// A marker seen more than once in a frame is ambiguous: its pose is shown, not used.
fn flagged(quality: Quality, seen: u32) -> Quality {
    if seen > 1 && quality == Quality::Good {
        Quality::Poor
    } else {
        quality
    }
}

impl FrameTrack {
    /// The poses, for the live platform.
    pub fn poses(&self) -> Vec<Pose> {
        self.objects.iter().map(|o| o.pose).collect()
    }
}

/// The tracker: a detector, a background, the beetle's state and the last poses.
#[derive(Debug)]
pub struct Tracker {
    config: TrackerConfig,
    map: PixelMap,
    detector: TagDetector,
    finder: BlobFinder,
    background: Option<Background>,
    learning: Vec<GrayImage>,
    beetle: BeetleState,
    last_robots: Vec<Option<Pose>>,
}

impl Tracker {
    /// A tracker; the background is learned from the first frames unless
    /// [`Tracker::set_background`] gives one.
    pub fn new(config: TrackerConfig) -> Result<Tracker, VisionError> {
        let map = PixelMap::new(config.px_to_cm, config.distortion)?;
        Ok(Tracker {
            map,
            detector: TagDetector::new(config.tags)?,
            finder: BlobFinder::default(),
            background: None,
            learning: Vec::new(),
            beetle: BeetleState::default(),
            last_robots: vec![None; config.robot_markers.len()],
            config,
        })
    }

    /// The configuration.
    pub fn config(&self) -> &TrackerConfig {
        &self.config
    }

    /// Camera pixel ↔ arena cm as this tracker maps them (lens and homography).
    pub fn pixel_map(&self) -> &PixelMap {
        &self.map
    }

    /// Uses `bg` as the empty platform from now on.
    pub fn set_background(&mut self, bg: Background) {
        self.background = Some(bg);
        self.learning.clear();
    }

    /// The background in use, if learned.
    pub fn background(&self) -> Option<&Background> {
        self.background.as_ref()
    }

    /// Forgets the beetle (a new one is placed).
    pub fn reset_beetle(&mut self) {
        self.beetle.reset();
    }

    /// Tracks one frame taken at `t_s`.
    pub fn track_frame(&mut self, frame: &GrayImage, t_s: f64) -> Result<FrameTrack, VisionError> {
        let wrong_size = self
            .background
            .as_ref()
            .is_some_and(|bg| bg.dimensions() != frame.dimensions());
        if wrong_size {
            return Err(VisionError::Setting {
                field: "frame size",
                value: format!("{}×{}", frame.width(), frame.height()),
                message: "differs from the background's",
            });
        }
        let tags: Vec<TagPose> = self
            .detector
            .detect(frame)?
            .iter()
            .filter_map(|d| tag_pose(d, &self.map, self.config.good_margin))
            .collect();
        let mut objects = self.robots(&tags, t_s);
        let beetle_tag = self
            .config
            .beetle_tag
            .and_then(|id| best_tag(&tags, id))
            .filter(|(t, _)| t.quality == Quality::Good);
        let blob = self.beetle_blob(frame, &tags);
        let beetle = match beetle_tag {
            Some((t, seen)) => Some(Tracked {
                object: Object::Beetle,
                pose: self.pose(
                    self.config.beetle_marker,
                    t_s,
                    t.x_cm,
                    t.y_cm,
                    t.heading_rad,
                    flagged(t.quality, seen),
                ),
                measured: Measured::Tag {
                    margin: t.decision_margin,
                    seen,
                },
            }),
            None => self.beetle_pose(blob.as_ref(), t_s),
        };
        objects.extend(beetle);
        let known =
            |id: u32| self.config.robot_markers.contains(&id) || self.config.beetle_tag == Some(id);
        // Tags are sorted by id then margin: every known tag after its id's first lost
        // to that one.
        let duplicates = tags
            .iter()
            .enumerate()
            .filter(|(i, t)| known(t.id) && *i > 0 && tags[i - 1].id == t.id)
            .map(|(_, t)| *t)
            .collect();
        Ok(FrameTrack {
            t_s,
            objects,
            other_tags: tags.into_iter().filter(|t| !known(t.id)).collect(),
            duplicates,
            beetle_blob: blob,
        })
    }

    fn pose(
        &self,
        marker_id: u32,
        t_s: f64,
        x_cm: f64,
        y_cm: f64,
        heading_rad: f64,
        quality: Quality,
    ) -> Pose {
        Pose {
            t_s,
            marker_id,
            x_cm,
            y_cm,
            heading_rad,
            quality,
        }
    }

    /// Each robot's best tag this frame (`Poor` when its marker was seen more than
    /// once), or its last pose held as `Lost`.
    fn robots(&mut self, tags: &[TagPose], t_s: f64) -> Vec<Tracked> {
        let mut out = Vec::new();
        for (k, &id) in self.config.robot_markers.iter().enumerate() {
            match best_tag(tags, id) {
                Some((t, seen)) => {
                    let quality = flagged(t.quality, seen);
                    let pose = self.pose(id, t_s, t.x_cm, t.y_cm, t.heading_rad, quality);
                    self.last_robots[k] = Some(pose);
                    out.push(Tracked {
                        object: Object::Robot(id),
                        pose,
                        measured: Measured::Tag {
                            margin: t.decision_margin,
                            seen,
                        },
                    });
                }
                None => {
                    if let Some(last) = self.last_robots[k] {
                        let pose = Pose {
                            t_s,
                            quality: Quality::Lost,
                            ..last
                        };
                        out.push(Tracked {
                            object: Object::Robot(id),
                            pose,
                            measured: Measured::Held,
                        });
                    }
                }
            }
        }
        out
    }

    /// The largest plausible blob on the platform, robots masked out; updates the
    /// background where nothing is in front of it.
    fn beetle_blob(&mut self, frame: &GrayImage, tags: &[TagPose]) -> Option<Blob> {
        let Some(bg) = self.background.as_mut() else {
            self.learning.push(frame.clone());
            if self.learning.len() >= self.config.learn_frames.max(1) {
                self.background = Background::median_of(&self.learning).ok();
                self.learning.clear();
            }
            return None;
        };
        let c = &self.config;
        let map = &self.map;
        let (w, h) = frame.dimensions();
        // Robot discs in pixels: every tag but the beetle's, and robots held as lost.
        let mut discs: Vec<(f64, f64, f64)> = Vec::new();
        let held = self.last_robots.iter().flatten().map(|p| (p.x_cm, p.y_cm));
        let seen = tags
            .iter()
            .filter(|t| Some(t.id) != c.beetle_tag)
            .map(|t| (t.x_cm, t.y_cm));
        for (x, y) in seen.chain(held) {
            let area = map.pixel_area_cm2(x, y);
            if let (Some((u, v)), true) = (map.to_px(x, y), area > 0.0) {
                discs.push((u, v, c.robot_mask_cm / area.sqrt()));
            }
        }
        let masked = |col: u32, row: u32| {
            let (u, v) = (f64::from(col) + 0.5, f64::from(row) + 0.5);
            discs
                .iter()
                .any(|&(du, dv, r)| (u - du).powi(2) + (v - dv).powi(2) <= r * r)
        };
        let roi = arena_roi(map, c.arena_width_cm, c.arena_height_cm, w, h);
        let px_area = map.pixel_area_cm2(0.5 * c.arena_width_cm, 0.5 * c.arena_height_cm);
        let min_px = if px_area > 0.0 {
            (c.beetle.min_area_cm2 / px_area) as usize
        } else {
            1
        };
        let search = Search {
            rule: c.foreground,
            roi,
            masked: &masked,
            px_to_cm: map,
            min_area_px: min_px.max(1),
        };
        let blobs = self.finder.find(frame, bg, &search);
        for &(u, v, r) in &discs {
            self.finder.freeze_disc(w, h, (u, v), r);
        }
        bg.update(frame, self.finder.frozen(), c.background_rate);
        let max = c.beetle.max_area_cm2;
        blobs
            .into_iter()
            .filter(|b| b.area_cm2 <= max)
            .max_by(|a, b| a.area_px.cmp(&b.area_px))
    }

    fn beetle_pose(&mut self, blob: Option<&Blob>, t_s: f64) -> Option<Tracked> {
        let e = self.beetle.update(blob, t_s, &self.config.beetle)?;
        let measured = match (blob, e.quality) {
            (Some(b), q) if q != Quality::Lost => Measured::Blob {
                area_cm2: b.area_cm2,
            },
            _ => Measured::Held,
        };
        Some(Tracked {
            object: Object::Beetle,
            pose: self.pose(
                self.config.beetle_marker,
                t_s,
                e.x_cm,
                e.y_cm,
                e.heading_rad,
                e.quality,
            ),
            measured,
        })
    }
}

/// Points along the platform's edge: 16 per side from each corner (a lens bows the
/// edges, so the corners alone may not bound them).
const EDGE_SAMPLES: usize = 16;

/// Points along the platform's edge, arena cm: [`EDGE_SAMPLES`] per side, from each
/// corner on (a lens bows the edges, so the corners alone may not bound them).
pub(crate) fn platform_outline(w_cm: f64, h_cm: f64) -> Vec<(f64, f64)> {
    let corners = [
        (0.0, 0.0),
        (w_cm, 0.0),
        (w_cm, h_cm),
        (0.0, h_cm),
        (0.0, 0.0),
    ];
    let n = EDGE_SAMPLES;
    corners
        .windows(2)
        .flat_map(|s| {
            let ((x0, y0), (x1, y1)) = (s[0], s[1]);
            (0..n).map(move |k| {
                let f = k as f64 / n as f64;
                (x0 + f * (x1 - x0), y0 + f * (y1 - y0))
            })
        })
        .collect()
}

/// The platform's bounding box in pixels, clamped to the image: (min col, min row,
/// max col exclusive, max row exclusive).
fn arena_roi(map: &PixelMap, w_cm: f64, h_cm: f64, w: u32, h: u32) -> (u32, u32, u32, u32) {
    let pts: Vec<(f64, f64)> = platform_outline(w_cm, h_cm)
        .into_iter()
        .filter_map(|(x, y)| map.to_px(x, y))
        .collect();
    if pts.len() < 4 * EDGE_SAMPLES {
        return (0, 0, w, h);
    }
    let lo = |f: fn(&(f64, f64)) -> f64| pts.iter().map(f).fold(f64::INFINITY, f64::min);
    let hi = |f: fn(&(f64, f64)) -> f64| pts.iter().map(f).fold(f64::NEG_INFINITY, f64::max);
    let c = |v: f64, m: u32| v.clamp(0.0, f64::from(m)) as u32;
    (
        c(lo(|p| p.0).floor(), w),
        c(lo(|p| p.1).floor(), h),
        c(hi(|p| p.0).ceil(), w),
        c(hi(|p| p.1).ceil(), h),
    )
}
