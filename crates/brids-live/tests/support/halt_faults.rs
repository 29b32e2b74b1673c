//! The faults that must stop every robot, each run once through the fake lab's real
//! protocols (sercom on a pty, e-puck2 packets over TCP, TUIO over UDP) in the first
//! iteration of a live episode: what the fake lab's tests assert (a generous bound)
//! and the `halt_latency` bench times (median and p99 over many trials).
//!
//! Each latency is wall time from the moment the fault can first be detected (a key
//! pressed, a flag raised, a robot seen where it must not be, a rule's limit reached)
//! to every robot's wheel stop and pump off as the fake lab received them, on the
//! lab's clock divided by the time scale.

use super::fake_lab_rig::*;
use super::small_disk::SmallDisk;
use brids_env::Environment;
use brids_live::abort::{AbortKind, Aborted};
use brids_live::fake_lab::FakeLabOptions;
use brids_live::fake_lab::lab::{Garbled, Lab, Silent};
use brids_live::fake_lab::tracker::{Late, Misplaced, Missing, SeenAt, TrackerSettings};
use brids_live::live_log::LiveLog;
use brids_live::operator::{Console, ConsoleEvent, ConsoleView, OperatorCommand};
use brids_live::rig::TimeoutConfig;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

/// A fault that must stop every robot.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Fault {
    /// Robot 1 vanishes from the tracker: `stale_tracking` after `tracking_stale_ms`.
    TrackerLosesRobot,
    /// The operator's stop key.
    OperatorStop,
    /// Ctrl-C or SIGTERM (the flag their handler raises).
    Interrupt,
    /// Robot 1 stops answering: its reply times out after `reply_ms`.
    SilentLink,
    /// Robot 1 seen on the beetle's centre (closer than `min_beetle_distance_cm`).
    TooClose,
    /// Robot 1 seen 20 cm left of the platform.
    OffPlatform,
    /// The console cannot be written any more (a closed terminal): its next `show`
    /// fails.
    ConsoleFails,
    /// A panic on the control path (the console's next `show` panics).
    Panic,
    /// The live log's file system fills up (a 64 KiB tmpfs, mostly taken; as root,
    /// else the log is `/dev/full`): the writer thread's first failed write.
    LogFull,
    /// The live log's directory is removed 1 s into the episode: the writer thread
    /// finds its path gone (it looks every 250 ms).
    LogRemoved,
    /// Robot 1 (sercom) answers garbage from `lab_s` on: the first command answered
    /// so times out after `reply_ms` (the driver skips lines that are no reply).
    Garbage,
    /// The tracker (JSON lines, with capture times) sends every frame captured from
    /// `lab_s` on 1 s late: the stale limit by capture age.
    LateFrames,
}

impl Fault {
    /// Every fault, in the order the bench reports them.
    pub const ALL: [Fault; 12] = [
        Fault::TrackerLosesRobot,
        Fault::OperatorStop,
        Fault::Interrupt,
        Fault::SilentLink,
        Fault::TooClose,
        Fault::OffPlatform,
        Fault::ConsoleFails,
        Fault::Panic,
        Fault::LogFull,
        Fault::LogRemoved,
        Fault::Garbage,
        Fault::LateFrames,
    ];

    /// Its name in the bench's table and on its command line.
    pub fn name(self) -> &'static str {
        match self {
            Fault::TrackerLosesRobot => "tracker_loses_robot",
            Fault::OperatorStop => "operator_stop",
            Fault::Interrupt => "interrupt",
            Fault::SilentLink => "silent_link",
            Fault::TooClose => "too_close",
            Fault::OffPlatform => "off_platform",
            Fault::ConsoleFails => "console_fails",
            Fault::Panic => "panic",
            Fault::LogFull => "log_full",
            Fault::LogRemoved => "log_removed",
            Fault::Garbage => "garbage",
            Fault::LateFrames => "late_frames",
        }
    }

    /// The abort it must end in (`Other` for an error or a panic, which are not
    /// aborts: [`FaultRun::abort`] then carries its text).
    pub fn kind(self) -> AbortKind {
        match self {
            Fault::TrackerLosesRobot | Fault::LateFrames => AbortKind::StaleTracking,
            Fault::OperatorStop => AbortKind::OperatorStop,
            Fault::Interrupt => AbortKind::Signal,
            Fault::SilentLink | Fault::Garbage => AbortKind::LinkFailed,
            Fault::TooClose => AbortKind::TooCloseToBeetle,
            Fault::OffPlatform => AbortKind::OffPlatform,
            Fault::ConsoleFails | Fault::Panic | Fault::LogFull | Fault::LogRemoved => {
                AbortKind::Other
            }
        }
    }
}

/// When a fault strikes: the fake lab's clock for the faults it sets off, experiment s
/// (the lab's loop starts at 0; the episode's reset is over well before), and the wall
/// time after the reset for a key or a flag.
#[derive(Debug, Clone, Copy)]
pub struct Timing {
    /// Experiment seconds per wall second.
    pub scale: f64,
    /// When the lab sets its fault off, experiment s.
    pub lab_s: f64,
    /// How long after the reset a key is pressed or a flag raised, wall.
    pub after_reset: Duration,
}

/// One fault's run.
pub struct FaultRun {
    /// How the episode ended.
    pub abort: Aborted,
    /// Per robot `[stop, pump off]`, wall s after the fault could first be detected.
    pub delays: Vec<[f64; 2]>,
    /// What the lab saw.
    pub lab: Lab,
}

impl FaultRun {
    /// The last of every robot's stop and pump off, wall s after detection.
    pub fn latency_s(&self) -> f64 {
        self.delays.iter().flatten().fold(0.0, |a, &b| a.max(b))
    }
}

/// Runs `fault` once.
pub fn run(fault: Fault, t: Timing) -> FaultRun {
    match fault {
        Fault::TrackerLosesRobot => tracker_loses_robot(t),
        Fault::OperatorStop | Fault::Interrupt | Fault::ConsoleFails | Fault::Panic => {
            host_side(fault, t)
        }
        Fault::SilentLink => silent_link(t),
        Fault::LogFull | Fault::LogRemoved => log_fault(fault, t),
        Fault::Garbage => garbage(t),
        Fault::LateFrames => late_frames(t),
        Fault::TooClose => misplaced(t, SeenAt::Beetle),
        Fault::OffPlatform => misplaced(
            t,
            SeenAt::Point {
                x_cm: -20.0,
                y_cm: 45.0,
            },
        ),
    }
}

fn options(t: Timing) -> FakeLabOptions {
    FakeLabOptions {
        time_scale: Some(t.scale),
        ..FakeLabOptions::default()
    }
}

/// Starts a lab with the fault in `options`, resets a live world on it and runs the
/// first iteration, which the fault ends; the abort, what the lab saw, and the rig's
/// timeouts (`reply_ms`, `tracking_stale_ms`) in s. The world ends (and halts once
/// more) after the lab stopped recording.
fn lab_fault(options: FakeLabOptions) -> (Aborted, Lab, TimeoutConfig) {
    lab_fault_on("tuio_udp", TUIO_CAL, options)
}

/// [`lab_fault`] with the tracker `source` and its calibration `cal`.
fn lab_fault_on(source: &str, cal: &str, options: FakeLabOptions) -> (Aborted, Lab, TimeoutConfig) {
    let mut lab = Running::start(source, cal, options);
    let timeouts = lab.rig.file.timeouts.clone();
    let mut world = live_world(&mut lab, None, Arc::new(AtomicBool::new(false)));
    let abort = abort_of(world.step(&[0, 12]));
    let lab = lab.finish();
    drop(world);
    (abort, lab, timeouts)
}

fn tracker_loses_robot(t: Timing) -> FaultRun {
    let mut options = options(t);
    options.tracker = TrackerSettings {
        missing: Some(Missing {
            robot: 0,
            from_s: t.lab_s,
            for_s: 1e6,
        }),
        ..TrackerSettings::default()
    };
    let (abort, lab, timeouts) = lab_fault(options);
    stale_after(abort, lab, &timeouts, t)
}

/// The delays of a run whose tracker stopped delivering fresh frames of robot 1 at
/// `lab_s`, from the stale limit on the lab's clock: the last fresh frame was captured
/// within one frame period before `lab_s` (the earliest such instant: a latency
/// measured from it is never too short; TUIO's poses are aged from their arrival,
/// later still), plus `tracking_stale_ms`.
fn stale_after(abort: Aborted, lab: Lab, timeouts: &TimeoutConfig, t: Timing) -> FaultRun {
    let stale_s = timeouts.tracking_stale_ms as f64 / 1000.0;
    let frame_s = 1.0 / TrackerSettings::default().rate_hz;
    let limit_s = t.lab_s - frame_s + stale_s * t.scale;
    let first = lab.events().partition_point(|e| e.clock_s < limit_s);
    let delays = stop_delays_s(&lab, first, limit_s, t.scale);
    FaultRun { abort, delays, lab }
}

/// The stop key or the interrupt flag, `after_reset` into the episode (wall).
fn host_side(fault: Fault, t: Timing) -> FaultRun {
    let mut lab = Running::start("tuio_udp", TUIO_CAL, options(t));
    let interrupt = Arc::new(AtomicBool::new(false));
    // The reset takes its time; the trigger counts from its end.
    let key = Arc::new(std::sync::Mutex::new(None::<Instant>));
    let hit = Arc::new(std::sync::Mutex::new(None::<Instant>));
    let console: Option<Box<dyn Console + Send>> = match fault {
        Fault::Interrupt => None,
        _ => Some(Box::new(Trouble {
            fault,
            at: key.clone(),
            hit: hit.clone(),
        })),
    };
    let mut world = live_world(&mut lab, console, interrupt.clone());
    let raised = match fault {
        Fault::Interrupt => {
            // What `brids live`'s handler does: raise the flag, then halt every robot
            // from its own thread, latched (crates/brids/src/live.rs).
            let at = Instant::now() + t.after_reset;
            let halt = world.halt_handle();
            Some(std::thread::spawn(move || {
                std::thread::sleep(at.saturating_duration_since(Instant::now()));
                let now = Instant::now();
                interrupt.store(true, Ordering::SeqCst);
                halt.halt(true);
                now
            }))
        }
        _ => {
            *key.lock().unwrap() = Some(Instant::now() + t.after_reset);
            None
        }
    };
    if fault == Fault::Panic {
        // As `brids live` does: a panic halts every robot before the hook prints.
        brids_live::halt::halt_on_panic(world.halt_handle());
    }
    let step = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| world.step(&[0, 12])));
    if fault == Fault::Panic {
        // Back to the default hook (the test binary's and the bench's own).
        let _ = std::panic::take_hook();
    }
    let abort = match step {
        Ok(Err(brids_live::LiveError::Aborted(a))) => *a,
        Ok(Err(e)) => other(format!("error: {e}")),
        Ok(Ok(s)) => panic!("the step went on: {:?}", s.status),
        Err(_) => other("a panic on the control path".into()),
    };
    // Detected: the key pressed or the flag raised then; the console's failing call.
    let at = match raised {
        Some(thread) => thread.join().unwrap(),
        None if fault == Fault::OperatorStop => key.lock().unwrap().expect("the key's instant"),
        None => hit.lock().unwrap().expect("the console's failing call"),
    };
    let from_s = lab.clock_at(at);
    let lab = lab.finish();
    drop(world);
    let first = lab.events().partition_point(|e| e.clock_s < from_s);
    let delays = stop_delays_s(&lab, first, from_s, t.scale);
    FaultRun { abort, delays, lab }
}

/// Not an abort: an error or a panic, as [`Fault::kind`] says (`Other`).
fn other(detail: String) -> Aborted {
    Aborted {
        kind: AbortKind::Other,
        detail,
        iteration: 0,
        time_s: 0.0,
    }
}

/// An operator console in trouble from a wall instant set once the world is reset:
/// its stop key pressed then (read at the next poll, as a real key), or its next
/// `show` failing (a closed terminal) or panicking; `hit` is when that call came.
struct Trouble {
    fault: Fault,
    at: Arc<std::sync::Mutex<Option<Instant>>>,
    hit: Arc<std::sync::Mutex<Option<Instant>>>,
}

impl Trouble {
    /// Whether the trouble is due now (and not yet struck).
    fn due(&self) -> bool {
        let at = *self.at.lock().unwrap();
        self.hit.lock().unwrap().is_none() && at.is_some_and(|at| Instant::now() >= at)
    }
}

impl Console for Trouble {
    fn show(&mut self, _: &ConsoleView) -> Result<(), brids_live::LiveError> {
        if self.fault == Fault::OperatorStop || !self.due() {
            return Ok(());
        }
        *self.hit.lock().unwrap() = Some(Instant::now());
        if self.fault == Fault::Panic {
            panic!("an injected panic on the control path");
        }
        Err(brids_live::LiveError::Io {
            what: "console".into(),
            source: std::io::Error::other("the terminal went away"),
        })
    }
    fn event(&mut self, _: f64, _: &ConsoleEvent) -> Result<(), brids_live::LiveError> {
        Ok(())
    }
    fn poll(
        &mut self,
        timeout: Duration,
    ) -> Result<Option<OperatorCommand>, brids_live::LiveError> {
        if self.fault == Fault::OperatorStop && self.due() {
            *self.hit.lock().unwrap() = Some(Instant::now());
            return Ok(Some(OperatorCommand::Stop));
        }
        std::thread::sleep(timeout);
        Ok(None)
    }
}

/// Robot 1 (sercom) stops answering at `lab_s` (it still obeys what reaches it). The
/// first command it leaves unanswered times out after the rig's `reply_ms`: the limit.
fn silent_link(t: Timing) -> FaultRun {
    let options = FakeLabOptions {
        silent: Some(Silent {
            robot: 0,
            from_s: t.lab_s,
            until_s: None,
        }),
        ..options(t)
    };
    unanswered(options, t)
}

/// A lab whose robot 1 leaves its commands from `lab_s` on unanswered (no reply, or
/// none the driver takes): the first such command times out after `reply_ms`, the
/// limit.
fn unanswered(options: FakeLabOptions, t: Timing) -> FaultRun {
    let (abort, lab, timeouts) = lab_fault(options);
    let reply_s = timeouts.reply_ms as f64 / 1000.0;
    let unanswered = lab
        .events()
        .iter()
        .position(|e| e.robot == 0 && e.clock_s >= t.lab_s)
        .expect("a command to robot 1 after its fault began");
    let limit_s = lab.events()[unanswered].clock_s + reply_s * t.scale;
    // The stops are looked for among the commands after the unanswered one, not from
    // the limit on: the lab stamps a command when it gets to it, so under load the
    // unanswered command (and the limit with it) can be stamped later than the host
    // wrote it, and a stop sent right at the host's limit can carry a stamp a few ms
    // before ours. Nothing reaches robot 2 between the two: the host waits on robot
    // 1's reply.
    let delays = stop_delays_s(&lab, unanswered + 1, limit_s, t.scale);
    FaultRun { abort, delays, lab }
}

/// The tracker sees robot 1 at `at` from `lab_s` on.
fn misplaced(t: Timing, at: SeenAt) -> FaultRun {
    let mut options = options(t);
    options.tracker = TrackerSettings {
        misplaced: Some(Misplaced {
            robot: 0,
            from_s: t.lab_s,
            at,
        }),
        ..TrackerSettings::default()
    };
    let (abort, lab, _) = lab_fault(options);
    let first = lab.events().partition_point(|e| e.clock_s < t.lab_s);
    let delays = stop_delays_s(&lab, first, t.lab_s, t.scale);
    FaultRun { abort, delays, lab }
}

/// The live log fills its file system, or its directory is removed `after_reset` into
/// the episode; the delay counts from the instant the log's writer thread found it
/// ([`brids_live::world::LiveWorld::log_failure`]).
fn log_fault(fault: Fault, t: Timing) -> FaultRun {
    let disk = SmallDisk::mount();
    let run_dir = disk.dir.path().join("run");
    std::fs::create_dir(&run_dir).unwrap();
    let path = match fault {
        Fault::LogFull if disk.mounted => {
            // 56 of the 64 KiB taken: the reset's records fit, the episode's first
            // second or two of poses and commands (about 6 KB/s at 1 ×) fill the rest.
            std::fs::write(disk.dir.path().join("filler"), vec![0u8; 56 * 1024]).unwrap();
            run_dir.join("live.jsonl")
        }
        // Not root (mount refused): every write to /dev/full fails with ENOSPC.
        Fault::LogFull => std::path::PathBuf::from("/dev/full"),
        _ => run_dir.join("live.jsonl"),
    };
    let mut lab = Running::start("tuio_udp", TUIO_CAL, options(t));
    let host = Host {
        console: None,
        log: None,
        interrupt: Arc::new(AtomicBool::new(false)),
    };
    let mut world = live_world_with(&mut lab, host, brids_sim::SimParams::default());
    // Logged from the episode on: the reset stays clear of the fault.
    world.set_log(LiveLog::append_to(&path, "live.jsonl").unwrap());
    let remover = (fault == Fault::LogRemoved).then(|| {
        let after = t.after_reset;
        std::thread::spawn(move || {
            std::thread::sleep(after);
            std::fs::remove_dir_all(&run_dir).unwrap();
        })
    });
    let abort = match world.step(&[0, 12]) {
        Err(brids_live::LiveError::Aborted(a)) => *a,
        Err(e) => other(format!("error: {e}")),
        Ok(s) => panic!("the step went on: {:?}", s.status),
    };
    if let Some(r) = remover {
        r.join().unwrap();
    }
    let (_, found) = world.log_failure().expect("the log's failure");
    let from_s = lab.clock_at(found);
    let lab = lab.finish();
    drop(world);
    drop(disk);
    let first = lab.events().partition_point(|e| e.clock_s < from_s);
    let delays = stop_delays_s(&lab, first, from_s, t.scale);
    FaultRun { abort, delays, lab }
}

/// Robot 1 (sercom) answers garbage from `lab_s` on. The host's driver skips a line
/// that is no reply (as it skips a late answer to a timed-out command) and waits on
/// for the reply, so the first command answered with garbage times out after the
/// rig's `reply_ms`: the limit, as for a silent link.
fn garbage(t: Timing) -> FaultRun {
    let options = FakeLabOptions {
        garbled: Some(Garbled {
            robot: 0,
            from_s: t.lab_s,
        }),
        ..options(t)
    };
    unanswered(options, t)
}

/// The JSON tracker sends every frame captured from `lab_s` on 1 s late, with its
/// capture time: the last frame on time was captured within a frame period before
/// `lab_s`, and the stale limit counts from it, as for a robot lost.
fn late_frames(t: Timing) -> FaultRun {
    let mut options = options(t);
    options.tracker = TrackerSettings {
        late: Some(Late {
            from_s: t.lab_s,
            by_s: 1.0 * t.scale,
        }),
        ..TrackerSettings::default()
    };
    let (abort, lab, timeouts) = lab_fault_on("json_udp", CM_CAL, options);
    stale_after(abort, lab, &timeouts, t)
}
