//! The fake lab against brids-live's own drivers, pose sources and table client: all
//! traffic on pseudo-terminals and 127.0.0.1, each lab stopped by the test.

use brids_env::Arena;
use brids_geom::ActionSet;
use brids_live::fake_lab::firmware::Action;
use brids_live::fake_lab::lab::Lab;
use brids_live::fake_lab::tracker::{Missing, TrackerSettings, TrackerStats};
use brids_live::fake_lab::{Ended, FakeLab, FakeLabOptions};
use brids_live::motion::EPUCK_STEPS_PER_CM;
use brids_live::pose_source::PoseSource;
use brids_live::rig::{Rig, TableHand};
use brids_live::{rig_open, table};
use brids_sim::{Env, SimConfig, SimParams, SimWorld};
use std::net::SocketAddr;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

fn configs() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../configs")
}

/// A two-robot rig (robot 1 sercom, robot 2 e-puck2) with the tracker `source` and
/// the pump on the body LED, written into `dir`.
fn write_rig(dir: &Path, source: &str, calibration: &str) -> PathBuf {
    let text = std::fs::read_to_string(configs().join("rig/fake-lab.toml"))
        .unwrap()
        .replace(
            "arena = \"../arena_v1.toml\"",
            &format!("arena = {:?}", configs().join("arena_v1.toml")),
        )
        .replace("source = \"tuio_udp\"", &format!("source = {source:?}"))
        .replace(
            "calibration = { scale_x = 120.0, scale_y = 90.0, flip_y = true }",
            calibration,
        );
    let path = dir.join("rig.toml");
    std::fs::write(&path, text).unwrap();
    path
}

const TUIO_CAL: &str = "calibration = { scale_x = 120.0, scale_y = 90.0, flip_y = true }";
const CM_CAL: &str = "calibration = { scale_x = 1.0, scale_y = 1.0 }";

fn quiet_sim() -> SimParams {
    let mut c = SimConfig::default();
    c.robot.wheel_noise_frac = 0.0;
    c.validate("<test>").unwrap()
}

/// A fake lab running on a thread, and the rig `brids live` would use.
struct Running {
    stop: Arc<AtomicBool>,
    thread: Option<JoinHandle<(FakeLab, Ended)>>,
    rig: Rig,
    /// The host's tracker source, listening before the lab's first frame.
    source: Option<Box<dyn PoseSource + Send>>,
    _dir: tempfile::TempDir,
}

impl Running {
    fn start(source: &str, cal: &str, options: FakeLabOptions) -> Running {
        let dir = tempfile::tempdir().unwrap();
        let lab = FakeLab::open(&write_rig(dir.path(), source, cal), options).unwrap();
        let derived = dir.path().join("derived.toml");
        lab.write_rig(&derived).unwrap();
        let rig = Rig::from_file(&derived).unwrap();
        let source = Some(rig_open::open_pose_source(&rig).unwrap());
        let stop = Arc::new(AtomicBool::new(false));
        let flag = stop.clone();
        let mut lab = lab;
        let thread = std::thread::spawn(move || {
            let s = lab.run(&flag, Some(Duration::from_secs(30))).unwrap();
            (lab, s.ended)
        });
        Running {
            stop,
            thread: Some(thread),
            rig,
            source,
            _dir: dir,
        }
    }

    fn control(&self) -> SocketAddr {
        match &self.rig.file.table {
            TableHand::FakeLab { control } => control.parse().unwrap(),
            TableHand::Person => panic!("the derived rig names no fake lab"),
        }
    }

    fn finish(self) -> Lab {
        self.finish_lab().lab().clone()
    }

    fn finish_stats(self) -> TrackerStats {
        self.finish_lab().tracker_stats()
    }

    fn finish_lab(mut self) -> FakeLab {
        self.stop.store(true, Ordering::SeqCst);
        let (lab, ended) = self.thread.take().unwrap().join().unwrap();
        assert_eq!(ended, Ended::Stopped);
        lab
    }
}

impl Drop for Running {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::SeqCst);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

fn event(lab: &Lab, robot: usize, action: Action) -> brids_live::fake_lab::lab::Event {
    lab.events()
        .iter()
        .find(|e| e.robot == robot && e.action == action)
        .unwrap_or_else(|| panic!("no {action:?} for robot {robot}: {:?}", lab.events()))
        .clone()
}

#[test]
fn the_drivers_move_the_simulated_robots_by_the_kinematics() {
    let options = FakeLabOptions {
        sim: quiet_sim(),
        ..FakeLabOptions::default()
    };
    let lab = Running::start("tuio_udp", TUIO_CAL, options);
    let mut drivers = rig_open::open_drivers(&lab.rig).unwrap();
    assert!(drivers[0].version().unwrap().contains("brids fake lab"));
    assert_eq!(drivers[1].battery().unwrap().raw, 3840);
    drivers[0].set_speeds(500.0, 500.0).unwrap();
    drivers[1].set_speeds(-300.0, 300.0).unwrap();
    std::thread::sleep(Duration::from_millis(400));
    drivers[0].stop().unwrap();
    drivers[1].stop().unwrap();
    drivers[0].pump(true).unwrap();
    drivers[1].pump(true).unwrap();
    let lab = lab.finish();

    // Robot 1 (sercom): D,500,500 then S. 500 steps/s ÷ 77.637 steps/cm = 6.440 cm/s,
    // straight, for the experiment time between the two commands.
    let go = event(
        &lab,
        0,
        Action::Speeds {
            left: 500,
            right: 500,
        },
    );
    let halt = event(&lab, 0, Action::Stop);
    let dt = halt.t_s - go.t_s;
    assert!(dt > 0.2, "{dt}");
    let d = halt.pose.pos.dist_plain(go.pose.pos);
    assert!(
        (d - 500.0 / EPUCK_STEPS_PER_CM * dt).abs() < 1e-9,
        "{d} in {dt} s"
    );
    assert!((halt.pose.heading_rad - go.pose.heading_rad).abs() < 1e-12);

    // Robot 2 (Wi-Fi): -300, 300 steps/s turns on the spot at
    // ω = (2 · 300 / 77.637 cm/s) / 5.3 cm = 1.458 rad/s.
    let go = event(
        &lab,
        1,
        Action::Speeds {
            left: -300,
            right: 300,
        },
    );
    let halt = event(&lab, 1, Action::Speeds { left: 0, right: 0 });
    let dt = halt.t_s - go.t_s;
    let omega = 2.0 * 300.0 / EPUCK_STEPS_PER_CM / 5.3;
    let turned = brids_geom::wrap_angle_near(halt.pose.heading_rad - go.pose.heading_rad);
    assert!(
        (turned - brids_geom::wrap_angle_near(omega * dt)).abs() < 1e-9,
        "{turned} in {dt} s"
    );
    assert!(halt.pose.pos.dist_plain(go.pose.pos) < 1e-9);

    // The body LED switched both pumps, through L,8,1 and through the packet's LED byte.
    assert!(lab.world().pump_on(0) && lab.world().pump_on(1));
}

#[test]
fn placement_puts_the_beetle_and_robots_at_the_simulators_start() {
    let options = FakeLabOptions {
        seed: 11,
        ..FakeLabOptions::default()
    };
    let params = options.sim.clone();
    let lab = Running::start("json_udp", CM_CAL, options);
    let control = lab.control();
    table::place(control, 2, 42, Duration::from_secs(5)).unwrap();
    let err = table::place(control, 4, 42, Duration::from_secs(5)).unwrap_err();
    assert!(err.to_string().contains("beetle 4 does not exist"), "{err}");
    let lab = lab.finish();

    // The simulator's own start for that beetle (drawn from beetle seed 11, as a
    // replication would) and episode seed 42.
    let arena = Arena::from_toml_file(configs().join("arena_v1.toml")).unwrap();
    let sim = SimWorld::new(arena.clone(), params.clone(), 2, ActionSet::paper24()).unwrap();
    let traits = sim.draw_beetles(11, 4);
    let mut env = Env::new(arena, params, 2, ActionSet::paper24()).unwrap();
    let start = env.reset(42, &traits[2..3]).unwrap().now;
    let placed = &lab.placements()[0];
    assert_eq!((placed.beetle, placed.seed), (2, 42));
    assert_eq!(placed.beetle_pose, start.beetles[0].pose);
    assert_eq!(placed.robots, start.robots);
    assert_eq!(lab.placements().len(), 1);
}

/// Every pose the source gives within `wall`.
fn collect(source: &mut dyn PoseSource, wall: Duration) -> Vec<brids_live::Pose> {
    let end = Instant::now() + wall;
    let mut got = Vec::new();
    while Instant::now() < end {
        got.extend(
            source
                .poll(Duration::from_millis(20))
                .unwrap()
                .into_iter()
                .map(|r| r.pose),
        );
    }
    got
}

#[test]
fn tuio_poses_decode_to_the_simulated_poses_within_the_noise() {
    let options = FakeLabOptions {
        tracker: TrackerSettings {
            position_noise_cm: 0.5,
            heading_noise_rad: 0.02,
            ..TrackerSettings::default()
        },
        ..FakeLabOptions::default()
    };
    let mut lab = Running::start("tuio_udp", TUIO_CAL, options);
    let mut source = lab.source.take().unwrap();
    let poses = collect(source.as_mut(), Duration::from_millis(700));
    let lab = lab.finish();
    // The robots stood still; their true poses are the world's now. 4 σ: 2 cm, 0.08 rad.
    for (k, marker) in [(0, 1), (1, 2)] {
        let truth = lab.world().robot_pose(k).unwrap();
        let seen: Vec<_> = poses.iter().filter(|p| p.marker_id == marker).collect();
        assert!(seen.len() > 5, "robot {k}: {} poses", seen.len());
        for p in &seen {
            let d = ((p.x_cm - truth.pos.x).powi(2) + (p.y_cm - truth.pos.y).powi(2)).sqrt();
            let dh = brids_geom::wrap_angle_near(p.heading_rad - truth.heading_rad);
            assert!(
                d < 2.0 * 2f64.sqrt() && dh.abs() < 0.08,
                "{p:?} vs {truth:?}"
            );
        }
        // Noise there is: not every pose is the same.
        assert!(seen.iter().any(|p| p.x_cm != seen[0].x_cm));
        let mean_x = seen.iter().map(|p| p.x_cm).sum::<f64>() / seen.len() as f64;
        assert!(
            (mean_x - truth.pos.x).abs() < 0.5,
            "{mean_x} vs {}",
            truth.pos.x
        );
    }
    // No beetle until one is placed.
    assert!(poses.iter().all(|p| p.marker_id != 0));
}

#[test]
fn dropped_frames_and_a_missing_robot_are_seen_as_such() {
    let options = FakeLabOptions {
        tracker: TrackerSettings {
            rate_hz: 50.0,
            drop_prob: 0.3,
            missing: Some(Missing {
                robot: 1,
                from_s: 0.3,
                for_s: 0.3,
            }),
            ..TrackerSettings::default()
        },
        ..FakeLabOptions::default()
    };
    let mut lab = Running::start("json_udp", CM_CAL, options);
    let mut source = lab.source.take().unwrap();
    let control = lab.control();
    table::place(control, 0, 5, Duration::from_secs(5)).unwrap();
    let mut poses = collect(source.as_mut(), Duration::from_millis(1000));
    let stats = lab.finish_stats();
    // What was in flight when the lab stopped.
    poses.extend(collect(source.as_mut(), Duration::from_millis(100)));
    // Robot 2 (marker 2) is absent for 0.3 s ≤ t < 0.6 s of experiment time, and only
    // then; robot 1 is there throughout.
    let times = |m: u32| -> Vec<f64> {
        poses
            .iter()
            .filter(|p| p.marker_id == m)
            .map(|p| p.t_s)
            .collect()
    };
    let (one, two) = (times(1), times(2));
    assert!(two.iter().all(|t| !(0.3..0.6).contains(t)), "{two:?}");
    assert!(two.iter().any(|&t| t < 0.3) && two.iter().any(|&t| t >= 0.6));
    assert!(
        one.iter().filter(|t| (0.3..0.6).contains(*t)).count() > 3,
        "{one:?}"
    );
    // Each frame kept is one datagram; dropped frames never arrive, and their frame
    // times leave gaps of two periods or more.
    let mut frames: Vec<f64> = one.clone();
    frames.dedup();
    let gaps = frames
        .windows(2)
        .filter(|w| w[1] - w[0] > 1.5 / 50.0)
        .count();
    assert!(gaps > 0, "no gap in {frames:?}");
    assert_eq!(source.stats().datagrams as usize, frames.len());
    // And the receiver got exactly the frames the tracker kept.
    assert_eq!(frames.len() as u64, stats.captured - stats.dropped);
    assert!(stats.dropped > 0);
    // The beetle, placed, is tracked too.
    assert!(poses.iter().any(|p| p.marker_id == 0));
}
