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
//! - the table's control socket ([`crate::table`]): the host asks it to place a beetle.
//!
//! Its clock runs at `time_scale` experiment seconds per wall second. [`FakeLab::rig_file`]
//! is the rig to give `brids live`: the ports, addresses, time scale and table it made.

pub mod firmware;
pub mod lab;
pub mod links;
pub mod tracker;

use crate::LiveError;
use crate::rig::{DriverKind, MAX_TIME_SCALE, Rig, RigFile, TableHand, TrackerKind};
use crate::table::{TableRequest, TableServer};
use brids_env::Arena;
use brids_geom::ActionSet;
use brids_sim::physical::{PhysicalWorld, RobotsAtPlacement};
use brids_sim::{SimParams, SimWorld};
use lab::Lab;
use links::{PtyRobot, TrackerOut, WifiRobot};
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
}

/// A running fake lab: the core and its wires.
pub struct FakeLab {
    lab: Lab,
    tracker: TrackerSim,
    kind: TrackerKind,
    calibration: crate::Calibration,
    out: TrackerOut,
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
        let rig = Rig::from_file(rig_path)?;
        let mut problems = options.tracker.problems();
        let time_scale = options.time_scale.unwrap_or(rig.file.time_scale);
        if !(time_scale.is_finite() && time_scale > 0.0 && time_scale <= MAX_TIME_SCALE) {
            problems.push(format!(
                "time scale {time_scale}: must be above 0 and at most {MAX_TIME_SCALE}"
            ));
        }
        if options.beetles == 0 {
            problems.push("beetles: at least one".into());
        }
        if let Some(s) = options.silent
            && s.robot >= rig.file.robot.len()
        {
            problems.push(format!(
                "silent robot {}: the rig has {} robots",
                s.robot,
                rig.file.robot.len()
            ));
        }
        if !problems.is_empty() {
            return Err(LiveError::InvalidRig {
                origin: "fake lab options".into(),
                problems,
            });
        }
        let world = world(&rig.arena, rig.file.robot.len(), &options)?;
        let mut lab = Lab::new(world, &rig.file.pump, options.robots_at_placement)?;
        lab.silence(options.silent);
        let mut rig_file = rig.file.clone();
        let base = rig_path.parent().unwrap_or(Path::new("."));
        let arena = base.join(&rig.file.arena);
        rig_file.arena = std::fs::canonicalize(&arena)
            .map_err(|e| LiveError::io(arena.display().to_string(), e))?;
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
        let kind = rig.file.tracker.source;
        let mut listen = rig.tracker_listen;
        if listen.port() == 0 {
            listen.set_port(free_port(kind)?);
        }
        rig_file.tracker.listen = listen.to_string();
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
            kind,
            calibration: rig.file.tracker.calibration,
            out: TrackerOut::open(kind, listen)?,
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
        })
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
        for frame in self.tracker.poll(self.lab.world()) {
            let bytes = tracker::encode(&frame, self.kind, &self.calibration);
            if !self.out.send(&bytes) {
                self.unsent += 1;
            }
        }
        Ok(handled.contains(&TableRequest::Shutdown {}))
    }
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
