//! The host loop's pose-to-command latency: one control period's work for two robots,
//! from the tracker's poses to the command bytes (pose board → safety rules → the
//! simulator's planner and controller → wheel calibration → sercom `D,l,r` lines).
//! I/O is not included (a pty write is a system call; see docs/BENCHMARKS.md for the
//! whole loop's CPU use against the fake lab).

use brids_env::Arena;
use brids_geom::{Pose as GeomPose, Vec2};
use brids_live::driver::WheelCalibration;
use brids_live::observe::tracked_poses;
use brids_live::pose_board::PoseBoard;
use brids_live::pose_source::Received;
use brids_live::safety::{Limits, Safety};
use brids_live::sercom::Command;
use brids_live::travel::{RobotTravel, Travel};
use brids_live::{Pose, Quality};
use brids_sim::RobotConfig;
use criterion::{Criterion, black_box, criterion_group, criterion_main};
use std::time::Instant;

const LIMITS: Limits = Limits {
    tracking_stale_s: 0.3,
    link_silent_s: 0.4,
    min_beetle_distance_cm: 8.0,
    platform_margin_cm: 2.0,
    platform_width_cm: 120.0,
    platform_height_cm: 90.0,
};

struct Loop {
    board: PoseBoard,
    safety: Safety,
    travel: Travel,
    tr: Vec<RobotTravel>,
    received: Vec<Received>,
    epoch: Instant,
    calibration: WheelCalibration,
}

fn setup(robots: [(f64, f64); 2], targets: [Vec2; 2], beetle: (f64, f64)) -> Loop {
    let epoch = Instant::now();
    let at = |marker_id, (x_cm, y_cm): (f64, f64), heading_rad| Received {
        pose: Pose {
            t_s: 0.0,
            marker_id,
            x_cm,
            y_cm,
            heading_rad,
            quality: Quality::Good,
        },
        arrived: epoch,
        captured: epoch,
    };
    let received = vec![
        at(1, robots[0], 0.3),
        at(2, robots[1], 2.0),
        at(0, beetle, 0.0),
    ];
    let mut travel = Travel::new(Arena::v1(), RobotConfig::default());
    let start: Vec<GeomPose> = robots
        .iter()
        .map(|&(x, y)| GeomPose::new(x, y, 0.0))
        .collect();
    let tr = travel.start(&start, &targets, 0.0);
    let mut safety = Safety::new(LIMITS);
    safety.start(0.0);
    Loop {
        board: PoseBoard::new(vec![(1, 1), (2, 2)], 0),
        safety,
        travel,
        tr,
        received,
        epoch,
        calibration: WheelCalibration::default(),
    }
}

impl Loop {
    /// One control period; the bytes that would go to the robots.
    fn period(&mut self, bytes: &mut Vec<u8>) {
        bytes.clear();
        self.board.update(&self.received);
        let now = Some(self.epoch);
        let (robots_v, beetle_v) = self.board.views(self.epoch, &[now, now]);
        let state = self.safety.check(0.05, &robots_v, &beetle_v);
        assert!(state.stop_reason().is_none());
        let (robots, beetle) = tracked_poses(&self.board, 2).unwrap();
        for k in 0..2 {
            let cmd = match self
                .travel
                .travel_period(k, &mut self.tr, &robots, beetle.pos, 0.5)
            {
                Some((l, r)) => {
                    let (left, right) = self.calibration.apply(l, r, 1000);
                    Command::SetSpeed { left, right }
                }
                None => Command::Stop,
            };
            bytes.extend_from_slice(&cmd.encode());
        }
    }
}

fn bench(c: &mut Criterion) {
    let mut g = c.benchmark_group("host_loop_period");
    // Open field: both robots head straight for points clear of the beetle's disc.
    let mut open = setup(
        [(20.0, 70.0), (45.0, 70.0)],
        [Vec2::new(30.0, 45.0), Vec2::new(60.0, 70.0)],
        (20.0, 20.0),
    );
    // Round obstacles: robot 1 behind the inner wall (x = 60, y ≤ 45) from its point,
    // robot 2 with the beetle's disc in its way.
    let mut detour = setup(
        [(40.0, 30.0), (20.0, 80.0)],
        [Vec2::new(80.0, 30.0), Vec2::new(20.0, 5.0)],
        (20.0, 40.0),
    );
    let mut bytes = Vec::with_capacity(64);
    open.period(&mut bytes);
    assert!(
        bytes.starts_with(b"D,"),
        "{:?}",
        String::from_utf8_lossy(&bytes)
    );
    g.bench_function("two_robots_open_field", |b| {
        b.iter(|| {
            open.period(&mut bytes);
            black_box(&bytes);
        })
    });
    g.bench_function("two_robots_round_wall_and_beetle", |b| {
        b.iter(|| {
            detour.period(&mut bytes);
            black_box(&bytes);
        })
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
