//! The beetle without a marker: which blob is the beetle, which end is its head, and
//! how sure we are. Head and tail are told apart by recent motion (a beetle walks
//! forwards) and by the body's shape (the head end with its mandibles is narrower, so
//! the blob is skewed towards it); the chosen end is kept from frame to frame and only
//! given up when the evidence disagrees for several frames in a row while it moves.

use crate::Blob;
use brids_live::Quality;
use std::collections::VecDeque;
use std::f64::consts::PI;

/// Settings of the beetle detector.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BeetleSettings {
    /// Smallest blob considered at all, cm² (default 1.5).
    pub min_area_cm2: f64,
    /// Largest blob considered (a hand is larger), cm² (default 40).
    pub max_area_cm2: f64,
    /// A blob smaller than this is partly hidden: `Poor`, cm² (default 5; a 6 × 2.4 cm
    /// stag beetle covers about 9.5 cm²).
    pub good_area_cm2: f64,
    /// Motion is judged over this much recent time, s (default 0.5).
    pub motion_window_s: f64,
    /// Moving: the centroid moved at least this far over the window, cm (default 0.8).
    pub moving_cm: f64,
    /// The shape's skew at which shape evidence counts fully (default 0.25).
    pub skew_full: f64,
    /// Weight of shape evidence against motion's 1 (default 0.6).
    pub shape_weight: f64,
    /// Evidence below −this counts against the kept end (default 0.3).
    pub flip_margin: f64,
    /// Frames of disagreeing evidence in a row before the head end is swapped
    /// (default 5).
    pub flip_frames: u32,
    /// A blob this far from the last position is a new beetle (re-decide the head),
    /// cm (default 8).
    pub jump_cm: f64,
}

impl Default for BeetleSettings {
    fn default() -> Self {
        BeetleSettings {
            min_area_cm2: 1.5,
            max_area_cm2: 40.0,
            good_area_cm2: 5.0,
            motion_window_s: 0.5,
            moving_cm: 0.8,
            skew_full: 0.25,
            shape_weight: 0.6,
            flip_margin: 0.3,
            flip_frames: 5,
            jump_cm: 8.0,
        }
    }
}

/// The beetle in one frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BeetleEstimate {
    /// Centroid, cm (the last known one when lost).
    pub x_cm: f64,
    /// Centroid, cm.
    pub y_cm: f64,
    /// Heading towards the head, radians.
    pub heading_rad: f64,
    /// `Good`, `Poor` (partly hidden, touching a robot) or `Lost` (not seen: held).
    pub quality: Quality,
    /// Moving over the motion window.
    pub moving: bool,
}

/// What the detector remembers between frames.
#[derive(Debug, Clone, Default)]
pub struct BeetleState {
    history: VecDeque<(f64, f64, f64)>,
    heading: Option<f64>,
    disagree: u32,
    last: Option<BeetleEstimate>,
}

use brids_geom::wrap_angle as wrap;

impl BeetleState {
    /// Forgets everything (a new beetle on the table).
    pub fn reset(&mut self) {
        *self = BeetleState::default();
    }

    /// The estimate for a frame at `t_s` given the chosen blob (or none).
    pub fn update(
        &mut self,
        blob: Option<&Blob>,
        t_s: f64,
        s: &BeetleSettings,
    ) -> Option<BeetleEstimate> {
        let Some(b) = blob else {
            let held = self.last.map(|e| BeetleEstimate {
                quality: Quality::Lost,
                moving: false,
                ..e
            });
            self.history.clear();
            self.disagree = 0;
            return held;
        };
        let jumped = self
            .last
            .is_some_and(|l| (b.x_cm - l.x_cm).hypot(b.y_cm - l.y_cm) > s.jump_cm);
        if jumped {
            self.reset();
        }
        self.history.push_back((t_s, b.x_cm, b.y_cm));
        while self
            .history
            .front()
            .is_some_and(|h| t_s - h.0 > s.motion_window_s)
        {
            self.history.pop_front();
        }
        let motion = self.motion(b, s);
        let evidence = |d: f64| {
            let m = motion.map_or(0.0, |dir| (dir - d).cos());
            let along = if wrap(d - b.axis_rad).abs() < 0.5 * PI {
                1.0
            } else {
                -1.0
            };
            m + s.shape_weight * along * (b.skew / s.skew_full).clamp(-1.0, 1.0)
        };
        let (a, opp) = (b.axis_rad, wrap(b.axis_rad + PI));
        let heading = match self.heading {
            None => {
                if evidence(a) >= evidence(opp) {
                    a
                } else {
                    opp
                }
            }
            Some(prev) => {
                let (keep, other) = if wrap(a - prev).abs() <= 0.5 * PI {
                    (a, opp)
                } else {
                    (opp, a)
                };
                if motion.is_some() && evidence(keep) < -s.flip_margin {
                    self.disagree += 1;
                } else if motion.is_some() {
                    self.disagree = 0;
                }
                if self.disagree >= s.flip_frames {
                    self.disagree = 0;
                    other
                } else {
                    keep
                }
            }
        };
        self.heading = Some(heading);
        let quality = if b.area_cm2 >= s.good_area_cm2 && !b.touches_mask {
            Quality::Good
        } else {
            Quality::Poor
        };
        let e = BeetleEstimate {
            x_cm: b.x_cm,
            y_cm: b.y_cm,
            heading_rad: heading,
            quality,
            moving: motion.is_some(),
        };
        self.last = Some(e);
        Some(e)
    }

    /// Direction of travel over the window, if it moved far enough.
    fn motion(&self, b: &Blob, s: &BeetleSettings) -> Option<f64> {
        let &(t0, x0, y0) = self.history.front()?;
        let t1 = self.history.back()?.0;
        let (dx, dy) = (b.x_cm - x0, b.y_cm - y0);
        (t1 - t0 >= 0.3 * s.motion_window_s && dx.hypot(dy) >= s.moving_cm).then(|| dy.atan2(dx))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn blob(x: f64, y: f64, axis: f64, skew: f64) -> Blob {
        Blob {
            area_px: 900,
            area_cm2: 9.0,
            x_cm: x,
            y_cm: y,
            axis_rad: axis,
            elongation: 2.5,
            skew,
            touches_mask: false,
            bbox_px: (0, 0, 1, 1),
        }
    }

    #[test]
    fn shape_decides_the_first_heading_and_motion_overrides_it_after_five_frames() {
        let s = BeetleSettings::default();
        let mut st = BeetleState::default();
        // Axis 0, skew −0.3: the thin end lies at −x, so the head points at π.
        let e = st
            .update(Some(&blob(50.0, 50.0, 0.0, -0.3)), 0.0, &s)
            .unwrap();
        assert!((e.heading_rad - PI).abs() < 1e-12, "{}", e.heading_rad);
        assert_eq!(e.quality, Quality::Good);
        // Now it walks towards +x, 0.125 cm per frame at 30 fps, with the shape
        // neutral: motion evidence cos(0 − π) = −1 < −0.3 for the kept end.
        let mut flipped_at = None;
        for k in 1..40 {
            let t = k as f64 / 30.0;
            let e = st
                .update(Some(&blob(50.0 + 0.125 * k as f64, 50.0, 0.0, 0.0)), t, &s)
                .unwrap();
            if flipped_at.is_none() && e.heading_rad.abs() < 1e-12 {
                flipped_at = Some(k);
            }
        }
        // Moving needs 0.8 cm over ≥ 0.15 s: from frame 7 (0.875 cm after 0.233 s);
        // frames 7, 8, 9, 10, 11 disagree, so at frame 11 the head flips to +x.
        assert_eq!(flipped_at, Some(11));
    }

    #[test]
    fn a_still_beetle_keeps_its_head_against_its_shape_and_a_lost_one_is_held() {
        let s = BeetleSettings::default();
        let mut st = BeetleState::default();
        st.update(Some(&blob(50.0, 50.0, 0.5, 0.4)), 0.0, &s);
        for k in 1..30 {
            // Standing still; the shape now says the other end (noise).
            let e = st
                .update(Some(&blob(50.0, 50.0, 0.5, -0.4)), k as f64 / 30.0, &s)
                .unwrap();
            assert!((e.heading_rad - 0.5).abs() < 1e-12);
            assert!(!e.moving);
        }
        let lost = st.update(None, 1.0, &s).unwrap();
        assert_eq!(lost.quality, Quality::Lost);
        assert_eq!((lost.x_cm, lost.y_cm, lost.heading_rad), (50.0, 50.0, 0.5));
        let small = Blob {
            area_cm2: 3.0,
            ..blob(50.0, 50.0, 0.5, 0.0)
        };
        assert_eq!(
            st.update(Some(&small), 1.1, &s).unwrap().quality,
            Quality::Poor
        );
    }
}
