//! The fake lab's overhead tracker: frames of the simulated poses at a frame rate, with
//! the imperfections a real tracker has (position and heading noise, latency, dropped
//! frames, a robot that goes missing for a while), encoded in the rig's tracker protocol
//! through its calibration inverted, so that the host's own source maps them back.

use crate::pose_publish::{self, PublishedPose};
use crate::rig::TrackerKind;
use crate::{Calibration, Pose as TrackedPose, Quality};
use brids_env::draw::standard_normal_pair;
use brids_sim::physical::PhysicalWorld;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::collections::VecDeque;

/// A robot the tracker does not see for a while.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Missing {
    /// The robot (index in the rig's robot list, 0-based).
    pub robot: usize,
    /// From this experiment time, s.
    pub from_s: f64,
    /// For this long, s.
    pub for_s: f64,
}

/// A tracker that falls behind: every frame captured from `from_s` (experiment s) on
/// is sent `by_s` later than the others (on top of the latency), carrying its capture
/// time (JSON lines' `t`; TUIO has none, and its late frames look fresh).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Late {
    /// From this experiment time, s.
    pub from_s: f64,
    /// How much later, s.
    pub by_s: f64,
}

/// A robot whose marker is mounted turned on it: the tracker sees its heading
/// `by_rad` counter-clockwise of the robot's forward (a marker glued on sideways,
/// or a tracker that measures heading from another axis). Its position is true.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TurnedMarker {
    /// The robot (index in the rig's robot list, 0-based).
    pub robot: usize,
    /// How far the marker is turned, rad.
    pub by_rad: f64,
}

/// Where a misplaced robot is seen.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum SeenAt {
    /// At this point, arena cm.
    Point {
        /// x, cm.
        x_cm: f64,
        /// y, cm.
        y_cm: f64,
    },
    /// On the beetle's centre (where no beetle is placed, where the robot is).
    Beetle,
}

/// A robot the tracker sees somewhere else from some time on, in one jump at a known
/// moment (a mistaken marker; for the safety tests, a robot off the platform or on the
/// beetle, the moment the rule is broken known to the frame), until the next beetle is
/// placed (the table set up anew) or for the rest of the run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Misplaced {
    /// The robot (index in the rig's robot list, 0-based).
    pub robot: usize,
    /// From this experiment time, s (until the next placement after it).
    pub from_s: f64,
    /// Where it is seen then.
    pub at: SeenAt,
}

/// How the fake tracker sees.
#[derive(Debug, Clone, PartialEq)]
pub struct TrackerSettings {
    /// Frames per experiment second (default 30).
    pub rate_hz: f64,
    /// Standard deviation of the position noise, each axis, cm (default 0).
    pub position_noise_cm: f64,
    /// Standard deviation of the heading noise, rad (default 0).
    pub heading_noise_rad: f64,
    /// How long after its capture a frame is sent, experiment s (default 0).
    pub latency_s: f64,
    /// Probability that a frame is dropped whole, 0 to 1 (default 0).
    pub drop_prob: f64,
    /// A robot that goes missing (default none).
    pub missing: Option<Missing>,
    /// A robot seen elsewhere (default none).
    pub misplaced: Option<Misplaced>,
    /// A robot whose marker is mounted turned (default none).
    pub turned_marker: Option<TurnedMarker>,
    /// Frames sent late from some time on (default none).
    pub late: Option<Late>,
}

impl Default for TrackerSettings {
    fn default() -> Self {
        Self {
            rate_hz: 30.0,
            position_noise_cm: 0.0,
            heading_noise_rad: 0.0,
            latency_s: 0.0,
            drop_prob: 0.0,
            missing: None,
            misplaced: None,
            turned_marker: None,
            late: None,
        }
    }
}

impl TrackerSettings {
    /// Problems with these settings, each naming its option.
    pub fn problems(&self) -> Vec<String> {
        let mut p = Vec::new();
        if !(self.rate_hz.is_finite() && self.rate_hz > 0.0 && self.rate_hz <= 1000.0) {
            p.push(format!(
                "tracker rate {} Hz: must be above 0 and at most 1000",
                self.rate_hz
            ));
        }
        for (name, v) in [
            ("position noise (cm)", self.position_noise_cm),
            ("heading noise (rad)", self.heading_noise_rad),
            ("latency (s)", self.latency_s),
            (
                "late frames' start (s)",
                self.late.map_or(0.0, |l| l.from_s),
            ),
            ("late frames' delay (s)", self.late.map_or(0.0, |l| l.by_s)),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                p.push(format!("{name} {v}: must be 0 or more"));
            }
        }
        if !(0.0..=1.0).contains(&self.drop_prob) {
            p.push(format!(
                "drop probability {}: must be 0 to 1",
                self.drop_prob
            ));
        }
        if let Some(m) = self.missing
            && !(m.from_s.is_finite() && m.for_s.is_finite() && m.from_s >= 0.0 && m.for_s >= 0.0)
        {
            p.push("missing robot: start and length must be 0 or more seconds".into());
        }
        if let Some(m) = self.misplaced {
            let point_ok = match m.at {
                SeenAt::Point { x_cm, y_cm } => x_cm.is_finite() && y_cm.is_finite(),
                SeenAt::Beetle => true,
            };
            if !(m.from_s.is_finite() && m.from_s >= 0.0 && point_ok) {
                p.push("misplaced robot: the start must be 0 s or more, the point finite".into());
            }
        }
        if self.turned_marker.is_some_and(|t| !t.by_rad.is_finite()) {
            p.push("turned marker: the angle must be finite".into());
        }
        p
    }
}

/// One marker in a frame, in arena coordinates (noise included).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sighting {
    /// Session id (stable per marker: robots 1..n, the beetle n+1).
    pub session_id: i32,
    /// The marker id.
    pub marker_id: u32,
    /// Position, arena cm.
    pub x_cm: f64,
    /// Position, arena cm.
    pub y_cm: f64,
    /// Heading, rad.
    pub heading_rad: f64,
}

/// One captured frame.
#[derive(Debug, Clone, PartialEq)]
pub struct Frame {
    /// Capture time, experiment s.
    pub t_s: f64,
    /// Frame number (a dropped frame uses one too, so the gap shows).
    pub fseq: i32,
    /// What was seen.
    pub sightings: Vec<Sighting>,
}

/// Counts of what the tracker did.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct TrackerStats {
    /// Frames captured.
    pub captured: u64,
    /// Frames dropped.
    pub dropped: u64,
    /// Robot sightings left out because the robot was missing.
    pub missing: u64,
}

/// The simulated camera.
#[derive(Debug, Clone)]
pub struct TrackerSim {
    settings: TrackerSettings,
    robot_markers: Vec<u32>,
    beetle_marker: u32,
    rng: ChaCha8Rng,
    next_s: f64,
    fseq: i32,
    queue: VecDeque<Frame>,
    stats: TrackerStats,
    /// When the last beetle was placed, experiment s.
    placed_s: Option<f64>,
}

impl TrackerSim {
    /// A tracker seeing robots with `robot_markers` (rig order) and the beetle with
    /// `beetle_marker`; its noise and drops draw from a ChaCha8 generator seeded with
    /// `seed`.
    pub fn new(
        settings: TrackerSettings,
        robot_markers: Vec<u32>,
        beetle_marker: u32,
        seed: u64,
    ) -> Self {
        Self {
            settings,
            robot_markers,
            beetle_marker,
            rng: ChaCha8Rng::seed_from_u64(seed),
            next_s: 0.0,
            fseq: 0,
            queue: VecDeque::new(),
            stats: TrackerStats::default(),
            placed_s: None,
        }
    }

    /// A beetle was placed at `clock_s` (experiment s): a misplaced robot is seen where
    /// it is again.
    pub fn placed(&mut self, clock_s: f64) {
        self.placed_s = Some(clock_s);
    }

    /// What it has done.
    pub fn stats(&self) -> TrackerStats {
        self.stats
    }

    /// Captures a frame if one is due at the world's clock (at most one per call: a
    /// host loop slower than the frame rate gets fewer frames), and returns the frames
    /// whose latency has passed, oldest first.
    pub fn poll(&mut self, world: &PhysicalWorld) -> Vec<Frame> {
        let now = world.clock_s();
        if now + 1e-9 >= self.next_s {
            let period = 1.0 / self.settings.rate_hz;
            while self.next_s <= now + 1e-9 {
                self.next_s += period;
            }
            self.capture(world, now);
        }
        let mut out = Vec::new();
        let s = &self.settings;
        let delay =
            |t_s: f64| s.latency_s + s.late.filter(|l| t_s >= l.from_s).map_or(0.0, |l| l.by_s);
        while self
            .queue
            .front()
            .is_some_and(|f| f.t_s + delay(f.t_s) <= now + 1e-9)
        {
            out.extend(self.queue.pop_front());
        }
        out
    }

    fn capture(&mut self, world: &PhysicalWorld, now: f64) {
        self.fseq = self.fseq.wrapping_add(1);
        self.stats.captured += 1;
        let s = &self.settings;
        // Every draw happens whether the frame is kept or not, so a drop does not shift
        // the noise of later frames.
        let dropped = self.rng.random::<f64>() < s.drop_prob;
        let mut sightings = Vec::new();
        let n = self.robot_markers.len();
        let beetle = world.beetle().map(|b| (n, self.beetle_marker, b.pose));
        let robots =
            (0..n).filter_map(|k| world.robot_pose(k).map(|p| (k, self.robot_markers[k], p)));
        let beetle_at = beetle.map(|b| b.2.pos);
        for (k, marker, mut pose) in robots.chain(beetle) {
            if let Some(m) = s.misplaced
                && m.robot == k
                && k < n
                && now >= m.from_s
                && self.placed_s.is_none_or(|p| p < m.from_s)
            {
                pose.pos = match m.at {
                    SeenAt::Point { x_cm, y_cm } => brids_geom::Vec2::new(x_cm, y_cm),
                    SeenAt::Beetle => beetle_at.unwrap_or(pose.pos),
                };
            }
            if let Some(t) = s.turned_marker
                && t.robot == k
                && k < n
            {
                pose.heading_rad += t.by_rad;
            }
            let (zx, zy) = standard_normal_pair(&mut self.rng);
            let (zh, _) = standard_normal_pair(&mut self.rng);
            let gone = s.missing.is_some_and(|m| {
                m.robot == k && k < n && now >= m.from_s && now < m.from_s + m.for_s
            });
            if gone {
                self.stats.missing += 1;
                continue;
            }
            sightings.push(Sighting {
                session_id: k as i32 + 1,
                marker_id: marker,
                x_cm: pose.pos.x + s.position_noise_cm * zx,
                y_cm: pose.pos.y + s.position_noise_cm * zy,
                heading_rad: brids_geom::wrap_angle(pose.heading_rad + s.heading_noise_rad * zh),
            });
        }
        if dropped {
            self.stats.dropped += 1;
            return;
        }
        self.queue.push_back(Frame {
            t_s: now,
            fseq: self.fseq,
            sightings,
        });
    }
}

/// A frame as bytes in the rig's protocol (`pose_publish::encode_frame`): one TUIO
/// bundle, or JSON lines (one per sighting, each ended by a newline), every sighting
/// `Good`. Positions go through `calibration` inverted.
pub fn encode(frame: &Frame, kind: TrackerKind, calibration: &Calibration) -> Vec<u8> {
    let poses: Vec<PublishedPose> = frame
        .sightings
        .iter()
        .map(|s| PublishedPose {
            session_id: s.session_id,
            pose: TrackedPose {
                t_s: frame.t_s,
                marker_id: s.marker_id,
                x_cm: s.x_cm,
                y_cm: s.y_cm,
                heading_rad: s.heading_rad,
                quality: Quality::Good,
            },
        })
        .collect();
    pose_publish::encode_frame(
        frame.fseq,
        &poses,
        kind,
        calibration,
        "brids-fake-lab@127.0.0.1",
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{pose_json, tuio};
    use brids_env::Arena;
    use brids_sim::SimParams;
    use brids_sim::physical::RobotsAtPlacement;

    fn world() -> PhysicalWorld {
        let params = SimParams::default();
        let traits = vec![brids_sim::BeetleTraits::typical(params.beetle())];
        let mut w = PhysicalWorld::new(Arena::v1(), params, 2, traits, 3).unwrap();
        w.place(0, 3, RobotsAtPlacement::ToStart).unwrap();
        w
    }

    #[test]
    fn frames_come_at_the_rate_after_the_latency_with_the_world_poses() {
        let mut w = world();
        let settings = TrackerSettings {
            rate_hz: 4.0,
            latency_s: 0.25,
            ..TrackerSettings::default()
        };
        let mut t = TrackerSim::new(settings, vec![10, 11], 7, 1);
        // At t = 0 a frame is captured but held for 0.25 s.
        assert!(t.poll(&w).is_empty());
        w.advance(0.25);
        let f = t.poll(&w);
        // Captured at 0 (sent now) and at 0.25 (held).
        assert_eq!(f.len(), 1);
        assert_eq!((f[0].t_s, f[0].fseq), (0.0, 1));
        let ids: Vec<_> = f[0]
            .sightings
            .iter()
            .map(|s| (s.session_id, s.marker_id))
            .collect();
        assert_eq!(ids, [(1, 10), (2, 11), (3, 7)]);
        let r0 = w.robot_pose(0).unwrap();
        assert_eq!(
            (f[0].sightings[0].x_cm, f[0].sightings[0].y_cm),
            (r0.pos.x, r0.pos.y)
        );
        w.advance(0.25);
        assert_eq!(t.poll(&w)[0].fseq, 2);
    }

    #[test]
    fn frames_from_the_late_start_on_come_late_with_their_capture_times() {
        let mut w = world();
        let settings = TrackerSettings {
            rate_hz: 4.0,
            late: Some(Late {
                from_s: 0.5,
                by_s: 1.0,
            }),
            ..TrackerSettings::default()
        };
        let mut t = TrackerSim::new(settings, vec![10, 11], 7, 1);
        let mut got = Vec::new();
        // Every 0.25 s a frame is captured; those of 0 and 0.25 s come at once, those
        // of 0.5 s and later 1 s after their capture: (arrival, capture) pairs.
        for k in 0..8 {
            got.extend(t.poll(&w).iter().map(|f| (f64::from(k) * 0.25, f.t_s)));
            w.advance(0.25);
        }
        assert_eq!(
            got,
            [(0.0, 0.0), (0.25, 0.25), (1.5, 0.5), (1.75, 0.75)],
            "the frame of 1 s comes at 2 s, after the last poll"
        );
    }

    #[test]
    fn drops_and_a_missing_robot_are_left_out() {
        let mut w = world();
        let settings = TrackerSettings {
            rate_hz: 8.0,
            drop_prob: 0.3,
            missing: Some(Missing {
                robot: 1,
                from_s: 1.0,
                for_s: 1.0,
            }),
            ..TrackerSettings::default()
        };
        let mut t = TrackerSim::new(settings, vec![10, 11], 7, 2);
        let mut frames = Vec::new();
        for _ in 0..32 {
            frames.extend(t.poll(&w));
            w.advance(0.125);
        }
        let s = t.stats();
        assert_eq!(s.captured, 32);
        assert_eq!(frames.len() as u64, 32 - s.dropped);
        // 30 % of 32: some dropped, most not.
        assert!(s.dropped > 0 && s.dropped < 20, "{s:?}");
        for f in &frames {
            let has_11 = f.sightings.iter().any(|x| x.marker_id == 11);
            assert_eq!(has_11, !(1.0..2.0).contains(&f.t_s), "t = {}", f.t_s);
        }
        // 8 frames in [1, 2) lose robot 1, dropped or not.
        assert_eq!(s.missing, 8);
    }

    #[test]
    fn encoded_frames_decode_back_through_the_calibration() {
        let cal = Calibration {
            scale_x: 200.0,
            scale_y: 100.0,
            offset_x_cm: 5.0,
            offset_y_cm: 0.0,
            flip_y: true,
            homography: None,
            distortion: None,
        };
        let frame = Frame {
            t_s: 2.5,
            fseq: 9,
            sightings: vec![Sighting {
                session_id: 1,
                marker_id: 4,
                x_cm: 55.0,
                y_cm: 80.0,
                heading_rad: 0.5,
            }],
        };
        let tuio = tuio::decode_datagram(&encode(&frame, TrackerKind::TuioUdp, &cal)).unwrap();
        let o = tuio.objects[0];
        // (55 − 5) / 200 = 0.25; 1 − 80/100 = 0.2; angle −0.5.
        assert_eq!(
            (tuio.fseq, o.class_id, o.x, o.y, o.angle_rad),
            (Some(9), 4, 0.25, 0.2, -0.5)
        );
        let bytes = encode(&frame, TrackerKind::JsonUdp, &cal);
        let text = String::from_utf8(bytes).unwrap();
        let p = cal.apply_to(pose_json::decode_lines(&text).unwrap()[0]);
        assert!(
            (p.x_cm - 55.0).abs() < 1e-9
                && (p.y_cm - 80.0).abs() < 1e-9
                && (p.heading_rad - 0.5).abs() < 1e-12
        );
        assert_eq!(p.t_s, 2.5);
    }
}
