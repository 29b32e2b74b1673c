//! The host loop's pose-to-command latency: one control period's work for two robots,
//! from the tracker's poses to the command bytes (pose board → safety rules → the
//! simulator's planner and controller → wheel calibration → sercom `D,l,r` lines).
//! I/O is not included (a pty write is a system call; see docs/BENCHMARKS.md for the
//! whole loop's CPU use against the fake lab).

#[path = "common/period.rs"]
mod period;

use brids_geom::Vec2;
use brids_live::pose_source::Received;
use brids_live::{Pose, Quality};
use criterion::{Criterion, black_box, criterion_group, criterion_main};
use period::Period;
use std::time::Instant;

/// The period's state, the poses it reads every period, and its clock's start.
struct Loop {
    period: Period,
    received: Vec<Received>,
    epoch: Instant,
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
    Loop {
        period: Period::new(robots, targets, epoch),
        received,
        epoch,
    }
}

impl Loop {
    /// One control period; the bytes that would go to the robots.
    fn period(&mut self, bytes: &mut Vec<u8>) {
        let driving = self.period.run(&self.received, self.epoch, bytes);
        assert!(driving, "a safety stop in the bench's scene");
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
