//! The fake lab (`brids fake-lab`): the simulator as the physical world behind the real
//! protocols, so that `brids live` runs with no hardware (docs/LIVE.md, "Fake lab").
//!
//! - one pseudo-terminal per sercom robot, answering advanced sercom: `D,l,r` (steps/s)
//!   drives the simulated robot, `S` stops it, the rig's pump line switches its pump
//!   (the beetle's odor stimulus), `V` and `b` answer as the firmware does;
//! - one loopback TCP server per e-puck2 Wi-Fi robot, answering its 21-byte packets;
//! - a tracker publishing the simulated poses in the rig's protocol (TUIO 1.1 or JSON
//!   lines, UDP or TCP) to the rig's tracker address, through its calibration inverted,
//!   with noise, latency, dropped frames and a robot that goes missing
//!   ([`tracker::TrackerSettings`]);
//! - or, with a [`camera::FakeCamera`] (`brids fake-lab --camera`), the same sightings
//!   drawn as camera frames and served as a frame stream, for the host's in-process
//!   camera tracker;
//! - the table's control socket ([`crate::table`]): the host asks it to place a beetle.
//!
//! Its clock runs at `time_scale` experiment seconds per wall second. [`FakeLab::rig_file`]
//! is the rig to give `brids live`: the ports, addresses, time scale and table it made.

pub mod camera;
pub mod firmware;
pub mod lab;
pub mod links;
pub mod tracker;

use crate::LiveError;
use crate::capture_clock::Stamps;
use crate::pose_publish::PublishLink;
use crate::rig::{DriverKind, MAX_TIME_SCALE, Rig, RigFile, TableHand, TrackerKind};
use crate::rig_camera::{CameraConfig, STREAM_PREFIX};
use crate::table::{TableRequest, TableServer};
use brids_env::Arena;
use brids_geom::ActionSet;
use brids_sim::physical::{PhysicalWorld, RobotsAtPlacement};
use brids_sim::{SimParams, SimWorld};
use camera::{CameraOut, CameraStats, FakeCamera, View};
use lab::Lab;
use links::{PtyRobot, WifiRobot};
use std::net::{SocketAddr, TcpListener, UdpSocket};
use std::path::Path;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};
use tracker::{TrackerSettings, TrackerSim, TrackerStats};

/// How long the loop sleeps between polls, wall time.
const POLL: Duration = Duration::from_millis(2);

/// What the fake lab simulates and how.
#[derive(Debug, Clone)]
pub struct FakeLabOptions {
    /// Experiment seconds per wall second; `None`: the rig's `time_scale`.
    pub time_scale: Option<f64>,
    /// Seeds the beetles' traits, the robots' first places and the tracker's noise.
    pub seed: u64,
    /// How many beetles can be placed (ids 0..beetles; default 4, the paper's).
    pub beetles: usize,
    /// The simulator's parameters (default: the simulator's defaults).
    pub sim: SimParams,
    /// The tracker's imperfections.
    pub tracker: TrackerSettings,
    /// Whether placing a beetle puts the robots back at the start (default, as the
    /// simulator does each episode) or leaves them.
    pub robots_at_placement: RobotsAtPlacement,
    /// A robot that stops answering at some time (default none; see [`lab::Silent`]).
    pub silent: Option<lab::Silent>,
    /// A sercom robot that answers garbage from some time on (default none; see
    /// [`lab::Garbled`]).
    pub garbled: Option<lab::Garbled>,
    /// A robot whose motors are swapped or dead (default none; see [`lab::MotorFault`]).
    pub motor_fault: Option<lab::MotorFault>,
}

impl Default for FakeLabOptions {
    fn default() -> Self {
        Self {
            time_scale: None,
            seed: 1,
            beetles: 4,
            sim: SimParams::default(),
            tracker: TrackerSettings::default(),
            robots_at_placement: RobotsAtPlacement::ToStart,
            silent: None,
            garbled: None,
            motor_fault: None,
        }
    }
}

/// Why [`FakeLab::run`] returned.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Ended {
    /// The wall-clock limit passed.
    Duration,
    /// The stop flag was raised (a signal, stdin closed).
    Stopped,
    /// A `{"shutdown":{}}` control request.
    Shutdown,
}

/// What a run did.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Summary {
    /// Why it ended.
    pub ended: Ended,
    /// Wall time, s.
    pub wall_s: f64,
    /// Experiment time, s.
    pub experiment_s: f64,
    /// Sercom lines and e-puck2 packets answered.
    pub commands: u64,
    /// Beetles placed.
    pub placements: u32,
    /// The tracker's counts.
    pub tracker: TrackerStats,
    /// Frames that could not be sent (no host listening yet).
    pub unsent_frames: u64,
    /// The camera's counts and render times (`--camera` only).
    pub camera: Option<CameraStats>,
}

/// Where the tracker's frames go.
enum Output {
    /// Poses in the rig's protocol, through its calibration inverted.
    Poses {
        kind: TrackerKind,
        calibration: crate::Calibration,
        out: PublishLink,
    },
    /// Drawn by the camera and streamed.
    Camera(CameraOut),
}

/// A running fake lab: the core and its wires.
pub struct FakeLab {
    lab: Lab,
    tracker: TrackerSim,
    output: Output,
    ptys: Vec<PtyRobot>,
    wifi: Vec<WifiRobot>,
    table: TableServer,
    time_scale: f64,
    rig_file: RigFile,
    commands: u64,
    unsent: u64,
}

fn free_port(kind: TrackerKind) -> Result<u16, LiveError> {
    let what = |e| LiveError::io("a free loopback port for the tracker", e);
    match kind {
        TrackerKind::JsonTcp => TcpListener::bind("127.0.0.1:0").and_then(|l| l.local_addr()),
        _ => UdpSocket::bind("127.0.0.1:0").and_then(|s| s.local_addr()),
    }
    .map(|a| a.port())
    .map_err(what)
}

impl FakeLab {
    /// Builds the lab for the rig file at `rig_path`: its arena, its robots (each on a
    /// new pseudo-terminal or loopback server), its tracker protocol and calibration
    /// (a tracker port of 0 picks a free one), its pump form.
    pub fn open(rig_path: &Path, options: FakeLabOptions) -> Result<Self, LiveError> {
        Self::open_with_camera(rig_path, options, None)
    }

    /// As [`FakeLab::open`], and with `camera` the tracker's sightings are drawn and
    /// served as a frame stream instead: the written rig then has a `camera` tracker
    /// reading that stream through the camera's homography, whatever tracker the rig
    /// at `rig_path` names. A `camera` rig needs `camera`.
    pub fn open_with_camera(
        rig_path: &Path,
        options: FakeLabOptions,
        camera: Option<FakeCamera>,
    ) -> Result<Self, LiveError> {
        let rig = Rig::from_file(rig_path)?;
        let time_scale = options.time_scale.unwrap_or(rig.file.time_scale);
        let problems = option_problems(&rig, &options, time_scale, camera.is_some());
        if !problems.is_empty() {
            return Err(LiveError::InvalidRig {
                origin: "fake lab options".into(),
                problems,
            });
        }
        let world = world(&rig.arena, rig.file.robot.len(), &options)?;
        let mut lab = Lab::new(world, &rig.file.pump, options.robots_at_placement)?;
        lab.silence(options.silent);
        lab.garble(options.garbled);
        lab.set_motor_fault(options.motor_fault);
        let mut rig_file = rig.file.clone();
        let base = rig_path.parent().unwrap_or(Path::new("."));
        // The arena the rig loaded (beside it, else built in), absolute or built-in.
        let arena = brids_env::shipped::beside(base, &rig.file.arena, "rig");
        rig_file.arena = match brids_env::shipped::built_in(&arena) {
            Some(_) => arena,
            None => std::fs::canonicalize(&arena)
                .map_err(|e| LiveError::io(arena.display().to_string(), e))?,
        };
        rig_file.time_scale = time_scale;
        let (mut ptys, mut wifi) = (Vec::new(), Vec::new());
        for (k, r) in rig_file.robot.iter_mut().enumerate() {
            match r.driver {
                DriverKind::Sercom => {
                    let pty = PtyRobot::open(k)?;
                    r.port = Some(pty.path.clone());
                    ptys.push(pty);
                }
                DriverKind::Epuck2Wifi => {
                    let w = WifiRobot::open(k)?;
                    r.address = Some(w.addr.to_string());
                    wifi.push(w);
                }
            }
        }
        let output = open_output(&rig, &mut rig_file, camera, options.tracker.rate_hz)?;
        let table = TableServer::bind(SocketAddr::from(([127, 0, 0, 1], 0)))?;
        rig_file.table = TableHand::FakeLab {
            control: table.local_addr()?.to_string(),
        };
        let markers = rig.file.robot.iter().map(|r| r.marker_id).collect();
        Ok(Self {
            tracker: TrackerSim::new(
                options.tracker.clone(),
                markers,
                rig.file.beetle.marker_id,
                options.seed ^ 0x0074_7261_636b_6572,
            ),
            lab,
            output,
            ptys,
            wifi,
            table,
            time_scale,
            rig_file,
            commands: 0,
            unsent: 0,
        })
    }

    /// The rig to give `brids live`: this lab's ports, addresses, time scale and table,
    /// the arena as an absolute path.
    pub fn rig_file(&self) -> &RigFile {
        &self.rig_file
    }

    /// Writes [`FakeLab::rig_file`] as TOML to `path` (whole, through a temporary file).
    pub fn write_rig(&self, path: &Path) -> Result<(), LiveError> {
        let text = toml::to_string(&self.rig_file).map_err(|e| LiveError::ParseRig {
            origin: path.display().to_string(),
            message: e.to_string(),
        })?;
        let header = "# Written by `brids fake-lab`: valid while it runs.\n";
        let tmp = path.with_extension("toml.tmp");
        let io = |e| LiveError::io(path.display().to_string(), e);
        std::fs::write(&tmp, format!("{header}{text}")).map_err(io)?;
        std::fs::rename(&tmp, path).map_err(io)
    }

    /// The core (the simulated world, the commands received).
    pub fn lab(&self) -> &Lab {
        &self.lab
    }

    /// The tracker's counts so far.
    pub fn tracker_stats(&self) -> TrackerStats {
        self.tracker.stats()
    }

    /// Runs until `stop` is raised, a shutdown request comes, or `max_wall` passes.
    pub fn run(
        &mut self,
        stop: &AtomicBool,
        max_wall: Option<Duration>,
    ) -> Result<Summary, LiveError> {
        let start = Instant::now();
        let mut last = start;
        let t0 = self.lab.world().time_s();
        let ended = loop {
            if stop.load(Ordering::SeqCst) {
                break Ended::Stopped;
            }
            if max_wall.is_some_and(|m| start.elapsed() >= m) {
                break Ended::Duration;
            }
            let now = Instant::now();
            self.lab
                .advance((now - last).as_secs_f64() * self.time_scale);
            last = now;
            if self.serve()? {
                break Ended::Shutdown;
            }
            std::thread::sleep(POLL);
        };
        Ok(Summary {
            ended,
            wall_s: start.elapsed().as_secs_f64(),
            experiment_s: self.lab.world().time_s() - t0,
            commands: self.commands,
            placements: self.lab.placements().len() as u32,
            tracker: self.tracker.stats(),
            unsent_frames: self.unsent,
            camera: self.camera_stats(),
        })
    }

    /// The camera's counts so far (`--camera` only).
    pub fn camera_stats(&self) -> Option<CameraStats> {
        match &self.output {
            Output::Camera(c) => Some(c.stats()),
            Output::Poses { .. } => None,
        }
    }

    /// One round: every link answered, the table served, due frames sent. Returns
    /// whether a shutdown was requested.
    fn serve(&mut self) -> Result<bool, LiveError> {
        for p in &mut self.ptys {
            self.commands += p.serve(&mut self.lab) as u64;
        }
        for w in &mut self.wifi {
            self.commands += w.serve(&mut self.lab) as u64;
        }
        let lab = &mut self.lab;
        let handled = self.table.serve_pending(|r| lab.table(r))?;
        let n = self.rig_file.robot.len();
        let clock_s = self.lab.world().clock_s();
        if handled
            .iter()
            .any(|r| matches!(r, TableRequest::Place { .. }))
        {
            self.tracker.placed(clock_s);
        }
        for frame in self.tracker.poll(self.lab.world()) {
            match &mut self.output {
                Output::Poses {
                    kind,
                    calibration,
                    out,
                } => {
                    let frame = stamped(frame, *kind, clock_s, self.time_scale);
                    let bytes = tracker::encode(&frame, *kind, calibration);
                    if !matches!(out.send(&bytes), Ok(true)) {
                        self.unsent += 1;
                    }
                }
                Output::Camera(c) => c.offer(view(&frame, n, clock_s, self.time_scale)),
            }
        }
        Ok(handled.contains(&TableRequest::Shutdown {}))
    }
}

/// The tracker's output, and the written rig's tracker table to match: poses in the
/// rig's protocol to its `listen` address (port 0: a free one), or the camera's stream.
fn open_output(
    rig: &Rig,
    rig_file: &mut RigFile,
    camera: Option<FakeCamera>,
    rate_hz: f64,
) -> Result<Output, LiveError> {
    let Some(cam) = camera else {
        let kind = rig.file.tracker.source;
        let mut listen = rig.tracker_listen;
        if listen.port() == 0 {
            listen.set_port(free_port(kind)?);
        }
        rig_file.tracker.listen = listen.to_string();
        if kind != TrackerKind::TuioUdp {
            rig_file.tracker.stamps = Stamps::Unix;
        }
        return Ok(Output::Poses {
            kind,
            calibration: rig.file.tracker.calibration,
            out: PublishLink::open(kind, listen)?,
        });
    };
    let out = CameraOut::start(cam.renderer)?;
    let t = &mut rig_file.tracker;
    t.source = TrackerKind::Camera;
    t.listen = String::new();
    t.allow_remote = false;
    t.calibration = crate::Calibration {
        homography: Some(cam.px_to_cm),
        distortion: cam.distortion,
        ..crate::Calibration::IDENTITY
    };
    t.camera = Some(CameraConfig {
        frames: format!("{STREAM_PREFIX}{}", out.addr()),
        fps: rate_hz,
        background: cam.background,
        decimate: cam.decimate,
        width_px: cam.width_px,
        height_px: cam.height_px,
    });
    Ok(Output::Camera(out))
}

/// `frame` as the tracker sends it in `kind`'s protocol: JSON lines carry the capture's
/// wall time, Unix seconds (the written rig says `stamps = "unix"`), `frame`'s
/// experiment age (now `clock_s`) back from now; TUIO carries no time.
fn stamped(frame: tracker::Frame, kind: TrackerKind, clock_s: f64, scale: f64) -> tracker::Frame {
    if kind == TrackerKind::TuioUdp {
        return frame;
    }
    let now_s = crate::frame_stream::unix_us_now() as f64 / 1e6;
    tracker::Frame {
        t_s: now_s - (clock_s - frame.t_s).max(0.0) / scale,
        ..frame
    }
}

/// What the camera sees in `frame`: sightings with session ids 1..=n are the robots,
/// n + 1 the beetle; the capture's wall time is `frame`'s experiment age (now
/// `clock_s`) back from now.
fn view(frame: &tracker::Frame, n: usize, clock_s: f64, time_scale: f64) -> View {
    let pose = |s: &tracker::Sighting| brids_geom::Pose {
        pos: brids_geom::Vec2::new(s.x_cm, s.y_cm),
        heading_rad: s.heading_rad,
    };
    let age_us = ((clock_s - frame.t_s).max(0.0) / time_scale * 1e6) as u64;
    View {
        t_s: frame.t_s,
        captured_unix_us: crate::frame_stream::unix_us_now().saturating_sub(age_us),
        robots: frame
            .sightings
            .iter()
            .filter(|s| s.session_id as usize <= n)
            .map(|s| (s.marker_id, pose(s)))
            .collect(),
        beetle: frame
            .sightings
            .iter()
            .find(|s| s.session_id as usize == n + 1)
            .map(pose),
    }
}

/// Every problem with the fake lab's `options` for `rig` (its time scale resolved to
/// `time_scale`; `camera`: frames are drawn), each naming its option.
fn option_problems(
    rig: &Rig,
    options: &FakeLabOptions,
    time_scale: f64,
    camera: bool,
) -> Vec<String> {
    let mut problems = options.tracker.problems();
    if !(time_scale.is_finite() && time_scale > 0.0 && time_scale <= MAX_TIME_SCALE) {
        problems.push(format!(
            "time scale {time_scale}: must be above 0 and at most {MAX_TIME_SCALE}"
        ));
    }
    if options.beetles == 0 {
        problems.push("beetles: at least one".into());
    }
    if !camera && rig.file.tracker.source == TrackerKind::Camera {
        problems.push(
            "tracker.source = \"camera\": the fake lab draws camera frames only with --camera (the binary's `camera` feature)"
                .into(),
        );
    }
    let n = rig.file.robot.len();
    for (what, robot) in [
        ("silent robot", options.silent.map(|s| s.robot)),
        ("garbled robot", options.garbled.map(|g| g.robot)),
        ("motor fault of robot", options.motor_fault.map(|f| f.robot)),
        (
            "turned marker of robot",
            options.tracker.turned_marker.map(|t| t.robot),
        ),
    ] {
        if let Some(k) = robot
            && k >= n
        {
            problems.push(format!("{what} {k}: the rig has {n} robots"));
        }
    }
    if let Some(g) = options.garbled
        && rig
            .file
            .robot
            .get(g.robot)
            .is_some_and(|r| r.driver != DriverKind::Sercom)
    {
        problems.push(format!(
            "garbled robot {}: only a sercom robot answers garbage",
            g.robot
        ));
    }
    if let Some(s) = options.silent
        && let Some(until_s) = s.until_s
        && until_s.partial_cmp(&s.from_s) != Some(std::cmp::Ordering::Greater)
    {
        problems.push(format!(
            "silent robot {}: until {until_s} s must come after from {} s",
            s.robot, s.from_s
        ));
    }
    problems
}

fn world(arena: &Arena, n_robots: usize, o: &FakeLabOptions) -> Result<PhysicalWorld, LiveError> {
    let bad = |e: brids_sim::SimError| LiveError::InvalidRig {
        origin: "fake lab".into(),
        problems: vec![e.to_string()],
    };
    // The simulator's beetle factory: the traits a replication with beetle seed `seed`
    // would draw.
    let factory =
        SimWorld::new(arena.clone(), o.sim.clone(), n_robots, ActionSet::paper24()).map_err(bad)?;
    let traits = factory.draw_beetles(o.seed, o.beetles);
    PhysicalWorld::new(arena.clone(), o.sim.clone(), n_robots, traits, o.seed).map_err(bad)
}
