//! A fake lab on a thread, and a live world on its drivers and tracker: what the fake
//! lab's tests (tests/fake_lab.rs) and the `halt_latency` bench share. All traffic on
//! pseudo-terminals and 127.0.0.1.

use brids_env::Environment;
use brids_geom::ActionSet;
use brids_live::fake_lab::firmware::Action;
use brids_live::fake_lab::lab::{Event, Lab};
use brids_live::fake_lab::tracker::TrackerStats;
use brids_live::fake_lab::{Ended, FakeLab, FakeLabOptions};
use brids_live::live_log::LiveLog;
use brids_live::operator::Console;
use brids_live::pose_source::PoseSource;
use brids_live::rig::{Rig, TableHand};
use brids_live::rig_open;
use brids_live::world::{LiveParts, LiveWorld};
use brids_sim::{SimConfig, SimParams};
use std::net::SocketAddr;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

pub fn configs() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../configs")
}

/// A two-robot rig (robot 1 sercom, robot 2 e-puck2) with the tracker `source` and
/// the pump on the body LED, written into `dir`.
pub fn write_rig(dir: &Path, source: &str, calibration: &str) -> PathBuf {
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

/// How late after its trigger a stop may come in these tests, wall s: generous, so
/// that a loaded machine does not fail them; the latency itself (median, p99, goal
/// 100 ms) is measured by the `halt_latency` bench (docs/LIVE.md).
pub const LATE_BOUND_S: f64 = 1.0;

pub const TUIO_CAL: &str = "calibration = { scale_x = 120.0, scale_y = 90.0, flip_y = true }";
pub const CM_CAL: &str = "calibration = { scale_x = 1.0, scale_y = 1.0 }";

pub fn quiet_sim() -> SimParams {
    let mut c = SimConfig::default();
    c.robot.wheel_noise_frac = 0.0;
    c.validate("<test>").unwrap()
}

/// A fake lab running on a thread, and the rig `brids live` would use.
pub struct Running {
    pub stop: Arc<AtomicBool>,
    pub thread: Option<JoinHandle<(FakeLab, Ended)>>,
    pub rig: Rig,
    /// The host's tracker source, listening before the lab's first frame.
    pub source: Option<Box<dyn PoseSource + Send>>,
    /// When the lab's loop started (wall) and its clock then (experiment s): with the
    /// time scale, the lab's clock at any wall instant.
    pub started: (Instant, f64),
    /// The wall time then, Unix s: JSON lines carry Unix capture times
    /// (`stamps = "unix"` in the derived rig).
    pub started_unix_s: f64,
    pub _dir: tempfile::TempDir,
}

impl Running {
    pub fn start(source: &str, cal: &str, options: FakeLabOptions) -> Running {
        let dir = tempfile::tempdir().unwrap();
        let lab = FakeLab::open(&write_rig(dir.path(), source, cal), options).unwrap();
        let derived = dir.path().join("derived.toml");
        lab.write_rig(&derived).unwrap();
        let rig = Rig::from_file(&derived).unwrap();
        let source = Some(rig_open::open_pose_source(&rig).unwrap());
        let stop = Arc::new(AtomicBool::new(false));
        let flag = stop.clone();
        let mut lab = lab;
        let (tx, rx) = std::sync::mpsc::channel();
        let thread = std::thread::spawn(move || {
            let unix = std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH);
            let started = (Instant::now(), lab.lab().world().clock_s());
            let _ = tx.send((started, unix.unwrap().as_secs_f64()));
            let s = lab.run(&flag, Some(Duration::from_secs(60))).unwrap();
            (lab, s.ended)
        });
        let (started, started_unix_s) = rx.recv_timeout(Duration::from_secs(10)).unwrap();
        Running {
            stop,
            thread: Some(thread),
            rig,
            source,
            started,
            started_unix_s,
            _dir: dir,
        }
    }

    /// The lab's clock at wall instant `t`, experiment s (its loop advances the clock
    /// by the wall time passed, times the scale).
    pub fn clock_at(&self, t: Instant) -> f64 {
        let (wall, clock) = self.started;
        clock + t.saturating_duration_since(wall).as_secs_f64() * self.rig.file.time_scale
    }

    /// The wall instant the lab's clock reaches `clock_s` (experiment s), by the same
    /// rule as [`Running::clock_at`].
    pub fn wall_at(&self, clock_s: f64) -> Instant {
        let (wall, clock) = self.started;
        wall + Duration::from_secs_f64((clock_s - clock).max(0.0) / self.rig.file.time_scale)
    }

    /// The lab's clock when a JSON pose stamped `t` (Unix s) was captured, experiment
    /// s: a little late, never early (the lab stamps a frame after its clock reached
    /// the frame's time).
    pub fn stamp_clock(&self) -> impl Fn(f64) -> f64 + use<> {
        let (c0, u0, scale) = (
            self.started.1,
            self.started_unix_s,
            self.rig.file.time_scale,
        );
        move |t| c0 + (t - u0) * scale
    }

    pub fn control(&self) -> SocketAddr {
        match &self.rig.file.table {
            TableHand::FakeLab { control } => control.parse().unwrap(),
            TableHand::Person => panic!("the derived rig names no fake lab"),
        }
    }

    pub fn finish(self) -> Lab {
        self.finish_lab().lab().clone()
    }

    pub fn finish_stats(self) -> TrackerStats {
        self.finish_lab().tracker_stats()
    }

    pub fn finish_lab(mut self) -> FakeLab {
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

/// The live world over a running fake lab's drivers and tracker, reset into episode 0
/// (beetle 3) ready for its first step.
pub fn live_world(
    lab: &mut Running,
    console: Option<Box<dyn Console + Send>>,
    interrupt: Arc<AtomicBool>,
) -> LiveWorld {
    let host = Host {
        console,
        log: None,
        interrupt,
    };
    live_world_with(lab, host, SimParams::default())
}

/// What the host side of a live world gets besides the lab's drivers and tracker.
pub struct Host {
    pub console: Option<Box<dyn Console + Send>>,
    pub log: Option<LiveLog>,
    pub interrupt: Arc<AtomicBool>,
}

/// [`live_world`] with a live log and simulator parameters of the test's own.
pub fn live_world_with(lab: &mut Running, host: Host, params: SimParams) -> LiveWorld {
    let mut world = live_world_unreset(lab, host, params);
    world.reset(3, 0).unwrap();
    world
}

/// [`live_world_with`] before its first reset (on the lab's rig as the test left it).
pub fn live_world_unreset(lab: &mut Running, host: Host, params: SimParams) -> LiveWorld {
    let Host {
        console,
        log,
        interrupt,
    } = host;
    let rig = lab.rig.clone();
    let parts = LiveParts {
        drivers: rig_open::open_drivers(&rig).unwrap(),
        source: lab.source.take().unwrap(),
        placement: brids_live::placement::from_rig(&rig.file.table).unwrap(),
        console,
        log,
        interrupt,
        halt: brids_live::halt::HaltHandle::new(),
    };
    LiveWorld::new(&rig, params, ActionSet::paper24(), 4, parts).unwrap()
}

/// The abort a step ended with.
pub fn abort_of(r: Result<brids_env::Step, brids_live::LiveError>) -> brids_live::abort::Aborted {
    match r {
        Err(brids_live::LiveError::Aborted(a)) => *a,
        other => panic!("expected an abort, got {other:?}"),
    }
}

/// How long after `from_s` (the lab's clock, experiment s) each robot had received a
/// wheel stop and its pump off, wall s (the lab's clock over `scale`): `[stop, pump]`
/// per robot, the first of each among the lab's events from index `first` on (a
/// delay may be below zero when `first` comes before `from_s`). Robot 1 speaks sercom
/// (`S`), robot 2 the e-puck2's packets (zero speeds; every packet sets the pump too).
/// After its stop and pump off nothing moves a robot's wheel or turns its pump on, and
/// both pumps are off at the end.
pub fn stop_delays_s(lab: &Lab, first: usize, from_s: f64, scale: f64) -> Vec<[f64; 2]> {
    let after: Vec<&Event> = lab.events().iter().skip(first).collect();
    let mut delays = Vec::new();
    for (k, stop) in [(0, Action::Stop), (1, Action::Speeds { left: 0, right: 0 })] {
        let first = |a: Action| {
            after
                .iter()
                .find(|e| e.robot == k && e.action == a)
                .unwrap_or_else(|| panic!("robot {k}: no {a:?} from event {first} on: {after:?}"))
                .clock_s
        };
        let (halt, off) = (first(stop), first(Action::Pump(false)));
        let moved = after.iter().find(|e| {
            e.robot == k
                && e.clock_s > halt.max(off)
                && matches!(e.action, Action::Pump(true) | Action::Speeds { .. })
                && e.action != stop
        });
        assert!(moved.is_none(), "robot {k} moved after its stop: {moved:?}");
        delays.push([(halt - from_s) / scale, (off - from_s) / scale]);
    }
    assert!(!lab.world().pump_on(0) && !lab.world().pump_on(1));
    delays
}

/// When every robot had its wheels stopped and its pump off, wall s after `from_s`.
pub fn stop_latency_s(lab: &Lab, from_s: f64, scale: f64) -> f64 {
    let first = lab.events().partition_point(|e| e.clock_s < from_s);
    stop_delays_s(lab, first, from_s, scale)
        .iter()
        .flatten()
        .fold(0.0, |a, &b| a.max(b))
}
