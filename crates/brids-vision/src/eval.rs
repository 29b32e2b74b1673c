//! Tracker accuracy against ground truth: position and heading errors, detection
//! rates, heading flips and identity swaps, accumulated over a sequence.

use crate::{FrameTrack, Measured, Object, Truth};
use brids_geom::wrap_angle as wrap;
use brids_live::Quality;

/// Errors gathered over frames.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Accuracy {
    /// Robot position errors, cm, one per robot per frame it was measured.
    pub robot_pos_cm: Vec<f64>,
    /// Robot heading errors, degrees (absolute).
    pub robot_heading_deg: Vec<f64>,
    /// Robot-frames in the truth.
    pub robot_frames: usize,
    /// Robot-frames measured from a tag (`Good` or `Poor`).
    pub robot_detected: usize,
    /// Robot-frames measured where a tag's pose lies nearer another robot's truth.
    pub identity_swaps: usize,
    /// Beetle position errors, cm, frames where it is visible and measured `Good`.
    pub beetle_pos_cm: Vec<f64>,
    /// Beetle heading errors, degrees (absolute), same frames.
    pub beetle_heading_deg: Vec<f64>,
    /// Frames with the beetle visible.
    pub beetle_visible: usize,
    /// Visible frames where it was measured `Good`.
    pub beetle_good: usize,
    /// Visible frames measured with the heading more than 90° off (head and tail
    /// swapped).
    pub beetle_flipped: usize,
    /// Hidden frames in which the tracker still claimed a `Good` beetle.
    pub beetle_false_good: usize,
    /// Hidden frames.
    pub beetle_hidden: usize,
}

fn angle_deg(a: f64, b: f64) -> f64 {
    wrap(a - b).abs().to_degrees()
}

impl Accuracy {
    /// Adds one frame.
    pub fn add(&mut self, truth: &Truth, track: &FrameTrack) {
        let robots = &truth.scene.robots;
        for r in robots {
            self.robot_frames += 1;
            let found = track.objects.iter().find(|o| {
                o.object == Object::Robot(r.marker_id) && matches!(o.measured, Measured::Tag { .. })
            });
            let Some(o) = found else { continue };
            self.robot_detected += 1;
            let d = |x: f64, y: f64| (o.pose.x_cm - x).hypot(o.pose.y_cm - y);
            let own = d(r.pose.pos.x, r.pose.pos.y);
            if robots
                .iter()
                .any(|q| q.marker_id != r.marker_id && d(q.pose.pos.x, q.pose.pos.y) < own)
            {
                self.identity_swaps += 1;
            }
            self.robot_pos_cm.push(own);
            self.robot_heading_deg
                .push(angle_deg(o.pose.heading_rad, r.pose.heading_rad));
        }
        let beetle = track.objects.iter().find(|o| o.object == Object::Beetle);
        let good = beetle.filter(|o| o.pose.quality == Quality::Good);
        match truth.scene.beetle {
            Some(b) if !b.hidden => {
                self.beetle_visible += 1;
                if let Some(o) = good {
                    self.beetle_good += 1;
                    let e = angle_deg(o.pose.heading_rad, b.pose.heading_rad);
                    self.beetle_pos_cm
                        .push((o.pose.x_cm - b.pose.pos.x).hypot(o.pose.y_cm - b.pose.pos.y));
                    self.beetle_heading_deg.push(e);
                    if e > 90.0 {
                        self.beetle_flipped += 1;
                    }
                }
            }
            _ => {
                self.beetle_hidden += 1;
                if good.is_some() {
                    self.beetle_false_good += 1;
                }
            }
        }
    }

    /// Adds another run's errors and counts to this one.
    pub fn merge(&mut self, other: Accuracy) {
        self.robot_pos_cm.extend(other.robot_pos_cm);
        self.robot_heading_deg.extend(other.robot_heading_deg);
        self.robot_frames += other.robot_frames;
        self.robot_detected += other.robot_detected;
        self.identity_swaps += other.identity_swaps;
        self.beetle_pos_cm.extend(other.beetle_pos_cm);
        self.beetle_heading_deg.extend(other.beetle_heading_deg);
        self.beetle_visible += other.beetle_visible;
        self.beetle_good += other.beetle_good;
        self.beetle_flipped += other.beetle_flipped;
        self.beetle_false_good += other.beetle_false_good;
        self.beetle_hidden += other.beetle_hidden;
    }

    /// Robot-frames detected / robot-frames.
    pub fn robot_detection_rate(&self) -> f64 {
        ratio(self.robot_detected, self.robot_frames)
    }

    /// Visible beetle frames measured `Good` / visible frames.
    pub fn beetle_detection_rate(&self) -> f64 {
        ratio(self.beetle_good, self.beetle_visible)
    }

    /// Flipped / measured visible frames.
    pub fn beetle_flip_share(&self) -> f64 {
        ratio(self.beetle_flipped, self.beetle_good)
    }

    /// The share of `errors` at or below `bound`.
    pub fn share_within(errors: &[f64], bound: f64) -> f64 {
        ratio(errors.iter().filter(|&&e| e <= bound).count(), errors.len())
    }

    /// The `q`-quantile (0–1) of `errors`, nearest rank; NaN if empty.
    pub fn quantile(errors: &[f64], q: f64) -> f64 {
        if errors.is_empty() {
            return f64::NAN;
        }
        let mut v = errors.to_vec();
        v.sort_by(f64::total_cmp);
        let k = ((q * v.len() as f64).ceil() as usize).clamp(1, v.len());
        v[k - 1]
    }
}

fn ratio(a: usize, b: usize) -> f64 {
    if b == 0 {
        f64::NAN
    } else {
        a as f64 / b as f64
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quantiles_and_shares_by_nearest_rank() {
        let e = [4.0, 1.0, 3.0, 2.0];
        // Sorted 1, 2, 3, 4: median rank ceil(0.5 × 4) = 2 → 2; p95 rank 4 → 4.
        assert_eq!(Accuracy::quantile(&e, 0.5), 2.0);
        assert_eq!(Accuracy::quantile(&e, 0.95), 4.0);
        assert_eq!(Accuracy::share_within(&e, 2.5), 0.5);
        assert!(Accuracy::quantile(&[], 0.5).is_nan());
    }
}
