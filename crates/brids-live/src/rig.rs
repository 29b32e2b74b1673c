//! The rig file: everything about one lab's table that an experiment preset does not
//! say. TOML, unknown fields refused, and every problem found is listed at once, each
//! naming its field (docs/LIVE.md, "The rig file").

use crate::capture_clock::Stamps;
use crate::driver::WheelCalibration;
use crate::pump::PumpCommand;
use crate::rig_camera::{CameraConfig, CameraSetup};
use crate::{Calibration, LiveError};
use brids_env::Arena;
use serde::{Deserialize, Serialize};
use std::net::SocketAddr;
use std::path::{Path, PathBuf};

/// The e-puck firmware's own speed limit (e-puck2; e-puck1 stops at 1000).
pub const FIRMWARE_MAX_STEPS_S: u16 = 1200;

/// How the host talks to one robot.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum DriverKind {
    /// Advanced sercom ASCII over a serial port (e-puck1 or e-puck2, Bluetooth or USB).
    Sercom,
    /// The e-puck2's TCP packets over Wi-Fi.
    Epuck2Wifi,
}

/// When the host loop's control period starts (the rig's `control_pace`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Pace {
    /// Every `1 / control_rate_hz` experiment seconds, whatever the tracker does (the
    /// default): the newest pose waits up to one period for its command.
    #[default]
    Tick,
    /// As soon as the tracker delivers a pose captured after the newest one the last
    /// period read (a new camera frame), but no sooner than `1.2 /
    /// safety.max_commands_per_s` after the last period's start, so that the rate
    /// limiter does not hold a period's commands back (`world::FRAME_FLOOR_MARGIN`); `1 / control_rate_hz` after the
    /// last start at the latest (a tracker that stops still gets its periods, and its
    /// stale rule). At most one period per frame.
    Frames,
}

impl Pace {
    /// Whether this is the default, [`Pace::Tick`].
    pub fn is_tick(&self) -> bool {
        *self == Pace::Tick
    }
}

/// One `[[robot]]` table.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RobotConfig {
    /// The robot's index in the experiment (1, 2, ...).
    pub id: u32,
    /// How it is driven.
    pub driver: DriverKind,
    /// The serial port (sercom only), e.g. `/dev/rfcomm0`.
    #[serde(default)]
    pub port: Option<String>,
    /// The serial speed (sercom only); Bluetooth RFCOMM ignores it.
    #[serde(default = "default_baud")]
    pub baud: u32,
    /// `host:port` of the robot's TCP server (e-puck2 Wi-Fi only; port 1000).
    #[serde(default)]
    pub address: Option<String>,
    /// The tracker's marker id on this robot.
    pub marker_id: u32,
    /// Wheel gains measured on the table.
    #[serde(default)]
    pub wheels: WheelCalibration,
}

fn default_baud() -> u32 {
    115_200
}

fn default_time_scale() -> f64 {
    1.0
}

/// The fastest a fake lab may be driven: experiment seconds per wall second.
pub const MAX_TIME_SCALE: f64 = 50.0;

/// Which tracker protocol.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum TrackerKind {
    /// TUIO 1.1 `/tuio/2Dobj` over UDP.
    TuioUdp,
    /// JSON-lines poses over UDP.
    JsonUdp,
    /// JSON-lines poses over TCP (the tracker connects to `listen`).
    JsonTcp,
    /// An overhead camera tracked in this process (`[tracker.camera]`; the binary's
    /// `camera` feature): frames from a device, an image sequence or a frame stream,
    /// through `calibration.homography`. Needs no `listen`.
    Camera,
}

/// The `[tracker]` table.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TrackerConfig {
    /// The protocol.
    pub source: TrackerKind,
    /// `ip:port` to listen on (every source but `camera`, which must leave it out).
    #[serde(default, skip_serializing_if = "String::is_empty")]
    pub listen: String,
    /// Allow a non-loopback `listen` address.
    #[serde(default)]
    pub allow_remote: bool,
    /// Tracker coordinates to arena centimetres.
    pub calibration: Calibration,
    /// What a JSON tracker's `t` counts: `own` (its own clock, at `time_scale`; the
    /// host estimates the offset, default) or `unix` (Unix time on a clock synchronised
    /// with the host's: every delay is seen). docs/LIVE.md, "Pose freshness".
    #[serde(default, skip_serializing_if = "Stamps::is_own")]
    pub stamps: Stamps,
    /// The camera (`source = "camera"` only).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub camera: Option<CameraConfig>,
}

/// The `[beetle]` table.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BeetleConfig {
    /// The marker glued on the beetle's back.
    pub marker_id: u32,
}

/// The `[timeouts]` table, milliseconds.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TimeoutConfig {
    /// How long to wait for a robot's reply to one command.
    pub reply_ms: u64,
    /// A robot that has not answered for this long is a lost link: stop everything.
    pub link_silent_ms: u64,
    /// No good pose of a robot or the beetle for this long: stop everything.
    pub tracking_stale_ms: u64,
    /// Attempts to open each robot's link when `brids live` starts, backoff 0.25 s
    /// doubling between them (a Bluetooth port often refuses the first connection
    /// after pairing; a robot may be switched on a moment late). 1 to 10, default 3.
    #[serde(default = "default_open_attempts")]
    pub open_attempts: u32,
}

fn default_open_attempts() -> u32 {
    3
}

/// The `[safety]` table.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SafetyConfig {
    /// Wheel speeds are clamped to ±this, steps/s (at most 1200).
    pub max_speed_steps_s: u16,
    /// A robot's centre closer than this to the beetle's stops everything, cm.
    pub min_beetle_distance_cm: f64,
    /// A robot this far outside the platform's edge stops everything, cm (0: any part
    /// of the centre outside).
    #[serde(default)]
    pub platform_margin_cm: f64,
    /// At most this many commands per second to one robot.
    pub max_commands_per_s: f64,
}

/// Who puts the next beetle on the table between episodes.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case", tag = "hand", deny_unknown_fields)]
pub enum TableHand {
    /// A person: the host prints "place beetle N, press Enter" and waits.
    #[default]
    Person,
    /// The fake lab (`brids fake-lab`): the host sends it a placement request on its
    /// loopback control socket `control` (`ip:port`) and waits for the answer.
    FakeLab {
        /// The fake lab's control address, `ip:port`.
        control: String,
    },
}

/// A rig file as written.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RigFile {
    /// The arena file, relative to the rig file's folder.
    pub arena: PathBuf,
    /// Host control loop rate, Hz: with [`Pace::Frames`] the longest a period waits
    /// for a new pose.
    pub control_rate_hz: f64,
    /// When a control period starts (default [`Pace::Tick`]).
    #[serde(default, skip_serializing_if = "Pace::is_tick")]
    pub control_pace: Pace,
    /// Experiment seconds per wall-clock second (default 1: a real table). Only the fake
    /// lab can run faster than real time; it and the host loop both honour this value.
    #[serde(default = "default_time_scale")]
    pub time_scale: f64,
    /// Who places the beetle between episodes (default: a person at the terminal).
    #[serde(default)]
    pub table: TableHand,
    /// The robots.
    pub robot: Vec<RobotConfig>,
    /// The beetle's marker.
    pub beetle: BeetleConfig,
    /// The tracker.
    pub tracker: TrackerConfig,
    /// How the pump is switched (default: I²C write, see [`PumpCommand`]).
    #[serde(default)]
    pub pump: PumpCommand,
    /// Timeouts.
    pub timeouts: TimeoutConfig,
    /// Safety limits.
    pub safety: SafetyConfig,
}

/// A validated rig: the file, its arena loaded, and the parsed tracker address.
#[derive(Debug, Clone)]
pub struct Rig {
    /// The file as written.
    pub file: RigFile,
    /// The arena, loaded and validated.
    pub arena: Arena,
    /// Where the tracker listens (`camera`: unused, `127.0.0.1:0`).
    pub tracker_listen: SocketAddr,
    /// The camera table, validated (`source = "camera"` only).
    pub camera: Option<CameraSetup>,
}

impl Rig {
    /// Reads and validates a rig file (or a built-in one, `brids_env::shipped`); the
    /// arena path is relative to its folder, else the built-in arena it names from
    /// `configs/rig/` (a copied rig keeps `../arena_v1.toml`).
    pub fn from_file(path: &Path) -> Result<Rig, LiveError> {
        let text =
            brids_env::shipped::read_to_string(path).map_err(|source| LiveError::ReadRig {
                path: path.to_path_buf(),
                source,
            })?;
        let base = path.parent().unwrap_or(Path::new("."));
        Rig::from_str(&text, &path.display().to_string(), base)
    }

    /// Parses and validates rig text; `origin` names it in errors.
    pub fn from_str(text: &str, origin: &str, base: &Path) -> Result<Rig, LiveError> {
        let file: RigFile = toml::from_str(text).map_err(|e| LiveError::ParseRig {
            origin: origin.to_string(),
            message: e.to_string(),
        })?;
        let mut problems = file.problems();
        let camera = file.camera_setup(base, &mut problems);
        let arena_path = brids_env::shipped::beside(base, &file.arena, "rig");
        let arena = match Arena::from_toml_file(arena_path) {
            Ok(a) => Some(a),
            Err(e) => {
                problems.push(format!("arena = {:?}: {e}", file.arena));
                None
            }
        };
        let listen = match file.tracker.source {
            TrackerKind::Camera => Ok(SocketAddr::from(([127, 0, 0, 1], 0))),
            _ => file.tracker.listen.parse::<SocketAddr>(),
        };
        match (problems.is_empty(), arena, listen) {
            (true, Some(arena), Ok(tracker_listen)) => Ok(Rig {
                file,
                arena,
                tracker_listen,
                camera,
            }),
            _ => Err(LiveError::InvalidRig {
                origin: origin.to_string(),
                problems,
            }),
        }
    }
}

impl RigFile {
    /// Every problem, each naming its field.
    pub fn problems(&self) -> Vec<String> {
        let mut p = Vec::new();
        if !(self.control_rate_hz.is_finite()
            && self.control_rate_hz > 0.0
            && self.control_rate_hz <= 50.0)
        {
            p.push(format!(
                "control_rate_hz = {}: must be above 0 and at most 50",
                self.control_rate_hz
            ));
        }
        if !(self.time_scale.is_finite()
            && self.time_scale > 0.0
            && self.time_scale <= MAX_TIME_SCALE)
        {
            p.push(format!(
                "time_scale = {}: must be above 0 and at most {MAX_TIME_SCALE}",
                self.time_scale
            ));
        }
        if let TableHand::FakeLab { control } = &self.table {
            match control.parse::<SocketAddr>() {
                Ok(a) if a.ip().is_loopback() => {}
                Ok(_) => p.push(format!(
                    "table.control = {control:?}: the fake lab's control socket must be on loopback"
                )),
                Err(_) => p.push(format!("table.control = {control:?}: not ip:port")),
            }
        }
        self.robot_problems(&mut p);
        self.tracker_problems(&mut p);
        p.extend(self.pump.problems("pump"));
        self.limit_problems(&mut p);
        p
    }

    fn robot_problems(&self, p: &mut Vec<String>) {
        if self.robot.is_empty() {
            p.push("robot: at least one [[robot]] is needed".into());
        }
        for (k, r) in self.robot.iter().enumerate() {
            let f = format!("robot[{k}]");
            if self.robot[..k].iter().any(|o| o.id == r.id) {
                p.push(format!("{f}.id = {}: used by an earlier robot", r.id));
            }
            if self.robot[..k].iter().any(|o| o.marker_id == r.marker_id) {
                p.push(format!(
                    "{f}.marker_id = {}: used by an earlier robot",
                    r.marker_id
                ));
            }
            if r.marker_id == self.beetle.marker_id {
                p.push(format!(
                    "{f}.marker_id = {}: is the beetle's marker",
                    r.marker_id
                ));
            }
            match (r.driver, &r.port, &r.address) {
                (DriverKind::Sercom, Some(port), None) if !port.is_empty() => {}
                (DriverKind::Sercom, _, _) => {
                    p.push(format!(
                        "{f}: driver \"sercom\" needs a port (e.g. \"/dev/rfcomm0\") and no address"
                    ));
                }
                (DriverKind::Epuck2Wifi, None, Some(a)) => {
                    if a.parse::<SocketAddr>().is_err() {
                        p.push(format!(
                            "{f}.address = {a:?}: not ip:port (the e-puck2 listens on port 1000)"
                        ));
                    }
                    if let Some(why) = crate::wifi_driver::pump_problem(&self.pump) {
                        p.push(format!("pump: robot[{k}] uses Wi-Fi, and {why}"));
                    }
                }
                (DriverKind::Epuck2Wifi, _, _) => {
                    p.push(format!(
                        "{f}: driver \"epuck2_wifi\" needs an address (\"ip:1000\") and no port"
                    ));
                }
            }
            for (name, g) in [
                ("left_gain", r.wheels.left_gain),
                ("right_gain", r.wheels.right_gain),
            ] {
                if !(g.is_finite() && (0.5..=2.0).contains(&g)) {
                    p.push(format!(
                        "{f}.wheels.{name} = {g}: must be between 0.5 and 2"
                    ));
                }
            }
        }
    }

    /// The camera table validated against the rig's folder `base` (problems added to
    /// `p`), for `source = "camera"`.
    fn camera_setup(&self, base: &Path, p: &mut Vec<String>) -> Option<CameraSetup> {
        let t = &self.tracker;
        match (t.source, &t.camera) {
            (TrackerKind::Camera, Some(c)) => {
                let found = c.problems(t.allow_remote, base);
                let setup = c
                    .setup(t.allow_remote, base)
                    .ok()
                    .filter(|_| found.is_empty());
                p.extend(found);
                setup
            }
            (TrackerKind::Camera, None) => {
                p.push(
                    "tracker.camera: source = \"camera\" needs a [tracker.camera] table (frames = ...)"
                        .into(),
                );
                None
            }
            (_, Some(_)) => {
                p.push("tracker.camera: only for source = \"camera\"".into());
                None
            }
            (_, None) => None,
        }
    }

    fn tracker_problems(&self, p: &mut Vec<String>) {
        let t = &self.tracker;
        if t.source == TrackerKind::Camera {
            if !t.listen.is_empty() {
                p.push(format!(
                    "tracker.listen = {:?}: not used by source = \"camera\" (frames come from tracker.camera.frames); leave it out",
                    t.listen
                ));
            }
            if t.calibration.homography.is_none() {
                p.push(
                    "tracker.calibration.homography: source = \"camera\" needs the pixel → cm homography (`brids camera calibrate`)"
                        .into(),
                );
            }
        }
        if t.stamps == Stamps::Unix
            && matches!(t.source, TrackerKind::TuioUdp | TrackerKind::Camera)
        {
            p.push(
                "tracker.stamps = \"unix\": only JSON lines carry a time stamp (json_udp, json_tcp); leave it out"
                    .into(),
            );
        }
        match t.listen.parse::<SocketAddr>() {
            _ if t.source == TrackerKind::Camera => {}
            Err(_) => p.push(format!("tracker.listen = {:?}: not ip:port", t.listen)),
            Ok(a) if !a.ip().is_loopback() && !t.allow_remote => p.push(format!(
                "tracker.listen = {:?}: not a loopback address; set tracker.allow_remote = true to listen on it",
                t.listen
            )),
            Ok(_) => {}
        }
        let c = &t.calibration;
        for (name, v) in [("scale_x", c.scale_x), ("scale_y", c.scale_y)] {
            if !(v.is_finite() && v != 0.0) {
                p.push(format!(
                    "tracker.calibration.{name} = {v}: must be finite and not 0"
                ));
            }
        }
        for (name, v) in [
            ("offset_x_cm", c.offset_x_cm),
            ("offset_y_cm", c.offset_y_cm),
        ] {
            if !v.is_finite() {
                p.push(format!("tracker.calibration.{name} = {v}: must be finite"));
            }
        }
        let bad_homography = c
            .homography
            .is_some_and(|h| !h.iter().flatten().all(|v| v.is_finite()));
        if bad_homography {
            p.push("tracker.calibration.homography: every entry must be finite".to_string());
        }
        if let Some(why) = c.distortion.as_ref().and_then(|d| d.problem()) {
            p.push(format!("tracker.calibration.distortion: {why}"));
        }
    }

    fn limit_problems(&self, p: &mut Vec<String>) {
        let t = &self.timeouts;
        for (name, v) in [
            ("reply_ms", t.reply_ms),
            ("link_silent_ms", t.link_silent_ms),
            ("tracking_stale_ms", t.tracking_stale_ms),
        ] {
            if v == 0 || v > 10_000 {
                p.push(format!("timeouts.{name} = {v}: must be 1 to 10000"));
            }
        }
        if !(1..=10).contains(&t.open_attempts) {
            p.push(format!(
                "timeouts.open_attempts = {}: must be 1 to 10",
                t.open_attempts
            ));
        }
        if t.link_silent_ms < t.reply_ms {
            p.push(format!(
                "timeouts.link_silent_ms = {}: must be at least timeouts.reply_ms ({})",
                t.link_silent_ms, t.reply_ms
            ));
        }
        let s = &self.safety;
        if s.max_speed_steps_s == 0 || s.max_speed_steps_s > FIRMWARE_MAX_STEPS_S {
            p.push(format!(
                "safety.max_speed_steps_s = {}: must be 1 to {FIRMWARE_MAX_STEPS_S}",
                s.max_speed_steps_s
            ));
        }
        for (name, v) in [
            ("min_beetle_distance_cm", s.min_beetle_distance_cm),
            ("platform_margin_cm", s.platform_margin_cm),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                p.push(format!("safety.{name} = {v}: must be 0 or more"));
            }
        }
        if !(s.max_commands_per_s.is_finite() && s.max_commands_per_s >= self.control_rate_hz) {
            p.push(format!(
                "safety.max_commands_per_s = {}: must be at least control_rate_hz ({}), one command per robot per period",
                s.max_commands_per_s, self.control_rate_hz
            ));
        }
    }
}
