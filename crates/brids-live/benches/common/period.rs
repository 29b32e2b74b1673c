//! One control period's work for two robots, as the live world does it: the tracker's
//! poses onto the pose board → the safety rules → the simulator's planner and
//! controller → wheel calibration → sercom `D,l,r` lines. Shared by brids-live's
//! `host_loop` bench and brids-vision's `camera_loop` bench (which reaches it by path).

use brids_env::Arena;
use brids_geom::{Pose as GeomPose, Vec2};
use brids_live::driver::WheelCalibration;
use brids_live::observe::tracked_poses;
use brids_live::pose_board::PoseBoard;
use brids_live::pose_source::Received;
use brids_live::safety::{Limits, Safety};
use brids_live::sercom::Command;
use brids_live::travel::{RobotTravel, Travel};
use brids_sim::RobotConfig;
use std::time::Instant;

const LIMITS: Limits = Limits {
    tracking_stale_s: 0.3,
    link_silent_s: 0.4,
    min_beetle_distance_cm: 8.0,
    platform_margin_cm: 2.0,
    platform_width_cm: 120.0,
    platform_height_cm: 90.0,
};

/// The host loop's state for two robots (markers 1 and 2) and the beetle (marker 0).
pub struct Period {
    board: PoseBoard,
    safety: Safety,
    travel: Travel,
    tr: Vec<RobotTravel>,
    epoch: Instant,
    calibration: WheelCalibration,
}

impl Period {
    /// Two robots starting at `robots` for `targets`, the safety rules started at
    /// `epoch`.
    pub fn new(robots: [(f64, f64); 2], targets: [Vec2; 2], epoch: Instant) -> Self {
        let mut travel = Travel::new(Arena::v1(), RobotConfig::default());
        let start: Vec<GeomPose> = robots
            .iter()
            .map(|&(x, y)| GeomPose::new(x, y, 0.0))
            .collect();
        let tr = travel.start(&start, &targets, 0.0);
        let mut safety = Safety::new(LIMITS);
        safety.start(0.0);
        Period {
            board: PoseBoard::new(vec![(1, 1), (2, 2)], 0),
            safety,
            travel,
            tr,
            epoch,
            calibration: WheelCalibration::default(),
        }
    }

    /// One period at `now` with `received` new poses (links last heard at `now`):
    /// `bytes` becomes what would go to the robots; whether the safety rules let them
    /// drive (a stop sends `Stop` to both).
    pub fn run(&mut self, received: &[Received], now: Instant, bytes: &mut Vec<u8>) -> bool {
        bytes.clear();
        self.board.update(received);
        let t_s = now.saturating_duration_since(self.epoch).as_secs_f64();
        let (robots_v, beetle_v) = self.board.views(self.epoch, &[Some(now), Some(now)]);
        let state = self.safety.check(t_s, &robots_v, &beetle_v);
        let tracked = tracked_poses(&self.board, 2);
        let (Ok((robots, beetle)), None) = (tracked, state.stop_reason()) else {
            for _ in 0..2 {
                bytes.extend_from_slice(&Command::Stop.encode());
            }
            return false;
        };
        for k in 0..2 {
            let cmd = match self
                .travel
                .travel_period(k, &mut self.tr, &robots, beetle.pos, t_s)
            {
                Some((l, r)) => {
                    let (left, right) = self.calibration.apply(l, r, 1000);
                    Command::SetSpeed { left, right }
                }
                None => Command::Stop,
            };
            bytes.extend_from_slice(&cmd.encode());
        }
        true
    }
}
