//! The fake lab against brids-live's own drivers, pose sources and table client: all
//! traffic on pseudo-terminals and 127.0.0.1, each lab stopped by the test.

use brids_env::Arena;
use brids_env::Environment;
use brids_geom::ActionSet;
use brids_live::abort::AbortKind;
use brids_live::fake_lab::firmware::Action;
use brids_live::fake_lab::lab::Silent;
use brids_live::fake_lab::lab::{Event, Lab};
use brids_live::fake_lab::tracker::{Misplaced, Missing, SeenAt, TrackerSettings};
use brids_live::fake_lab::{Ended, FakeLab, FakeLabOptions};
use brids_live::motion::EPUCK_STEPS_PER_CM;
use brids_live::operator::{Console, ConsoleEvent, ConsoleView, OperatorCommand, Phase};
use brids_live::pose_source::PoseSource;
use brids_live::rig::Rig;
use brids_live::world::LiveWorld;
use brids_live::{rig_open, table};
use brids_sim::{Env, SimConfig, SimParams, SimWorld};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

mod support;
use support::fake_lab_rig::*;
use support::halt_faults::{self, Fault};
use support::shared_log::SharedLog;

#[path = "fake_lab/motion_check.rs"]
mod motion_check;

/// The first `action` robot `robot` received after the first `skip` events, and its
/// position among the events.
fn event(lab: &Lab, robot: usize, action: Action, skip: usize) -> (usize, Event) {
    lab.events()
        .iter()
        .enumerate()
        .skip(skip)
        .find(|(_, e)| e.robot == robot && e.action == action)
        .map(|(i, e)| (i, e.clone()))
        .unwrap_or_else(|| panic!("no {action:?} for robot {robot}: {:?}", lab.events()))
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

    // Each link was resynchronised when first opened: a wheel stop and the pump off
    // before anything else (robot 2's packets each set the wheels and the pump).
    let firsts = |k: usize| -> Vec<Action> {
        let robot = lab.events().iter().filter(|e| e.robot == k);
        robot.take(2).map(|e| e.action).collect()
    };
    assert_eq!(firsts(0), [Action::Stop, Action::Pump(false)]);
    let still = Action::Speeds { left: 0, right: 0 };
    assert_eq!(firsts(1), [still, Action::Pump(false)]);

    // Robot 1 (sercom): D,500,500 then S. 500 steps/s ÷ 77.637 steps/cm = 6.440 cm/s,
    // straight, for the experiment time between the two commands.
    let go = event(
        &lab,
        0,
        Action::Speeds {
            left: 500,
            right: 500,
        },
        0,
    );
    let (_, halt) = event(&lab, 0, Action::Stop, go.0);
    let go = go.1;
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
        0,
    );
    let (_, halt) = event(&lab, 1, Action::Speeds { left: 0, right: 0 }, go.0);
    let go = go.1;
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
    // The poses' stamps are Unix capture times: the lab's clock then.
    let to_clock = lab.stamp_clock();
    let mut clock: Vec<(u32, f64)> = poses
        .iter()
        .map(|p| (p.marker_id, to_clock(p.t_s)))
        .collect();
    let stats = lab.finish_stats();
    // What was in flight when the lab stopped.
    poses.extend(collect(source.as_mut(), Duration::from_millis(100)));
    clock.extend(
        poses[clock.len()..]
            .iter()
            .map(|p| (p.marker_id, to_clock(p.t_s))),
    );
    // Robot 2 (marker 2) is absent for 0.3 s ≤ t < 0.6 s of experiment time, and only
    // then; robot 1 is there throughout.
    let times = |m: u32| -> Vec<f64> { clock.iter().filter(|p| p.0 == m).map(|p| p.1).collect() };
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

#[test]
fn json_lines_over_tcp_reach_a_host_that_listens() {
    let mut lab = Running::start("json_tcp", CM_CAL, FakeLabOptions::default());
    let mut source = lab.source.take().unwrap();
    let poses = collect(source.as_mut(), Duration::from_millis(800));
    let lab = lab.finish();
    let truth = lab.world().robot_pose(0).unwrap();
    let seen: Vec<_> = poses.iter().filter(|p| p.marker_id == 1).collect();
    assert!(seen.len() > 5, "{} poses", seen.len());
    // No noise asked: the simulated pose, in arena cm (to serde_json's parsing, which
    // may differ from the printed shortest form in the last bit).
    assert!(
        seen.iter()
            .all(|p| (p.x_cm - truth.pos.x).abs() < 1e-9 && (p.y_cm - truth.pos.y).abs() < 1e-9)
    );
}

/// The faults at 2 × real time: robot 1 vanishes, is seen on the beetle or off the
/// platform, or falls silent 6 experiment s after the lab starts (3 s wall, in the
/// first iteration); the stop key and the interrupt flag come 1 s (wall) after the
/// reset.
const FAULT_TIMING: halt_faults::Timing = halt_faults::Timing {
    scale: 2.0,
    lab_s: 6.0,
    after_reset: Duration::from_secs(1),
};

/// Runs `fault` at [`FAULT_TIMING`]: it ends the episode as it must, and every robot's
/// wheel stop and pump off (after which nothing moves it, both pumps off at the end)
/// come within [`LATE_BOUND_S`] of the moment the fault could first be detected.
fn assert_stops(fault: Fault) -> halt_faults::FaultRun {
    let run = halt_faults::run(fault, FAULT_TIMING);
    assert_eq!(run.abort.kind, fault.kind(), "{}", run.abort.detail);
    println!(
        "{}: ms (wall) after detection, robot 1 stop {:.0}, pump off {:.0}; robot 2 stop \
         {:.0}, pump off {:.0}",
        fault.name(),
        run.delays[0][0] * 1e3,
        run.delays[0][1] * 1e3,
        run.delays[1][0] * 1e3,
        run.delays[1][1] * 1e3
    );
    let late_s = run.latency_s();
    assert!(
        late_s <= LATE_BOUND_S,
        "{}: the last stop came {late_s:.3} s after",
        fault.name()
    );
    run
}

/// Robot 1 vanishes from the tracker; the rig's stale limit is 500 ms wall.
#[test]
fn a_robot_lost_by_the_tracker_is_stopped_soon_after_the_stale_limit() {
    let run = assert_stops(Fault::TrackerLosesRobot);
    // Stopped after the robot vanished, not before.
    assert!(run.delays[0][0] > 0.0, "{:?}", run.delays);
}

/// The operator's stop key.
#[test]
fn the_operators_stop_key_stops_every_robot_and_pump() {
    assert_stops(Fault::OperatorStop);
}

/// Ctrl-C or SIGTERM: the interrupt flag the world watches, raised from another thread.
#[test]
fn an_interrupt_stops_every_robot_and_pump() {
    assert_stops(Fault::Interrupt);
}

/// Robot 1 (sercom) stops answering (it still obeys what reaches it): the first
/// command it leaves unanswered times out after the rig's `reply_ms` (200 ms wall),
/// and every robot is stopped with its pump off, the silent one too: its pump off
/// leaves in the same write as its stop (`RobotDriver::halt`), not a reply timeout
/// later.
#[test]
fn a_silent_link_stops_every_robot_and_pump_soon_after_the_reply_limit() {
    let run = assert_stops(Fault::SilentLink);
    assert!(
        run.abort.detail.starts_with("robot 1"),
        "{}",
        run.abort.detail
    );
}

/// Robot 1 seen on the beetle's centre (0 cm; the rig's limit is 8 cm).
#[test]
fn a_robot_too_close_to_the_beetle_stops_every_robot_and_pump() {
    assert_stops(Fault::TooClose);
}

/// Robot 1 seen 20 cm left of the platform (its margin is 2 cm).
#[test]
fn a_robot_off_the_platform_stops_every_robot_and_pump() {
    assert_stops(Fault::OffPlatform);
}

/// The console cannot be written any more (a closed terminal): the step fails with
/// its error, every robot halted.
#[test]
fn a_console_that_fails_stops_every_robot_and_pump() {
    let run = assert_stops(Fault::ConsoleFails);
    assert!(
        run.abort.detail.contains("the terminal went away"),
        "{}",
        run.abort.detail
    );
}

/// A panic on the control path (in the console's `show`): every robot halted before it
/// goes on unwinding.
#[test]
fn a_panic_on_the_control_path_stops_every_robot_and_pump() {
    let run = assert_stops(Fault::Panic);
    assert_eq!(run.abort.detail, "a panic on the control path");
}

/// The live log's file system fills up (a tmpfs as root, else `/dev/full`): the step
/// fails with the disk's error, every robot halted.
#[test]
fn a_full_log_disk_stops_every_robot_and_pump() {
    let run = assert_stops(Fault::LogFull);
    assert!(
        run.abort.detail.contains("No space left on device"),
        "{}",
        run.abort.detail
    );
}

/// The live log's directory is removed mid-episode: the writer finds its path gone.
#[test]
fn a_removed_log_directory_stops_every_robot_and_pump() {
    let run = assert_stops(Fault::LogRemoved);
    assert!(
        run.abort.detail.contains("was removed"),
        "{}",
        run.abort.detail
    );
}

/// Robot 1 (sercom) answers garbage: a failed link.
#[test]
fn a_robot_answering_garbage_stops_every_robot_and_pump() {
    let run = assert_stops(Fault::Garbage);
    assert!(
        run.abort.detail.starts_with("robot 1"),
        "{}",
        run.abort.detail
    );
}

/// The tracker's frames come 1 s late with their old capture times: stale by capture
/// age (the rig's limit 500 ms), although frames keep arriving.
#[test]
fn frames_a_second_late_stop_every_robot_and_pump_by_their_capture_age() {
    let run = assert_stops(Fault::LateFrames);
    // Stopped after the frames fell behind, not before.
    assert!(run.delays[0][0] > 0.0, "{:?}", run.delays);
}

/// Draws every robot seen as one bright pixel per robot in the top row.
struct Dots;
impl brids_live::fake_lab::camera::FrameRenderer for Dots {
    fn render(
        &mut self,
        view: &brids_live::fake_lab::camera::View,
    ) -> Result<brids_live::frame_stream::GrayFrame, String> {
        let mut pixels = vec![0u8; 8 * 4];
        pixels[..view.robots.len().min(8)].fill(255);
        Ok(brids_live::frame_stream::GrayFrame {
            width_px: 8,
            height_px: 4,
            pixels,
        })
    }
}

#[test]
fn with_a_camera_the_fake_lab_writes_a_camera_rig_and_serves_its_frames() {
    use brids_live::fake_lab::camera::FakeCamera;
    use brids_live::rig::TrackerKind;
    use brids_live::rig_camera::CameraFrames;
    let dir = tempfile::tempdir().unwrap();
    let rig_path = write_rig(dir.path(), "tuio_udp", TUIO_CAL);
    let lens = brids_live::LensDistortion {
        k1: -0.1,
        k2: 0.01,
        cx_px: 4.0,
        cy_px: 2.0,
        radius_px: 20f64.sqrt(),
    };
    let camera = || FakeCamera {
        renderer: Box::new(Dots),
        px_to_cm: [[0.5, 0.0, 0.0], [0.0, 0.5, 0.0], [0.0, 0.0, 1.0]],
        distortion: Some(lens),
        background: None,
        decimate: 1.0,
        width_px: 8,
        height_px: 4,
    };
    let mut lab =
        FakeLab::open_with_camera(&rig_path, FakeLabOptions::default(), Some(camera())).unwrap();
    let out = dir.path().join("out.toml");
    lab.write_rig(&out).unwrap();
    let rig = Rig::from_file(&out).unwrap();
    assert_eq!(rig.file.tracker.source, TrackerKind::Camera);
    assert_eq!(rig.file.tracker.calibration.homography.unwrap()[0][0], 0.5);
    // The camera's lens is written beside its homography.
    assert_eq!(rig.file.tracker.calibration.distortion, Some(lens));
    let CameraFrames::Stream(addr) = rig.camera.unwrap().frames else {
        panic!("not a stream");
    };
    // A host reads one frame while the lab runs for at most 10 s.
    let stop = Arc::new(AtomicBool::new(false));
    let flag = stop.clone();
    let host = std::thread::spawn(move || {
        let s = std::net::TcpStream::connect(addr).unwrap();
        s.set_read_timeout(Some(Duration::from_secs(5))).unwrap();
        let mut r = std::io::BufReader::new(s);
        let f = brids_live::frame_stream::read_frame(&mut r, 0);
        flag.store(true, Ordering::SeqCst);
        f
    });
    let summary = lab.run(&stop, Some(Duration::from_secs(10))).unwrap();
    let frame = host.join().unwrap().unwrap().unwrap();
    // Two robots seen: two bright pixels, then dark.
    assert_eq!(&frame.image.pixels[..3], &[255, 255, 0]);
    assert_eq!(summary.ended, Ended::Stopped);
    assert!(summary.camera.unwrap().sent >= 1);
    // A camera rig without the camera: refused, naming the option.
    let err = FakeLab::open(&out, FakeLabOptions::default())
        .err()
        .unwrap()
        .to_string();
    assert!(err.contains("only with --camera"), "{err}");
}

/// What the pausing console was told and when it acted, for the test to read.
#[derive(Default)]
struct Told {
    notes: Vec<String>,
    /// The wall instants it gave Pause and Resume.
    paused_at: Option<Instant>,
    resumed_at: Option<Instant>,
}

/// The operator who pauses at the first travel view and resumes once the host has told
/// them a link went down while paused and `resume_not_before` has passed. Bounded: 30 s
/// (wall) after the pause it resumes whatever it was told (the test's checks then
/// fail, not hang).
struct Pauser {
    told: Arc<Mutex<Told>>,
    resume_not_before: Instant,
    phase: Option<Phase>,
}

impl Console for Pauser {
    fn show(&mut self, view: &ConsoleView) -> Result<(), brids_live::LiveError> {
        self.phase = Some(view.phase);
        Ok(())
    }
    fn event(&mut self, _: f64, event: &ConsoleEvent) -> Result<(), brids_live::LiveError> {
        if let ConsoleEvent::Note { text, .. } = event {
            self.told.lock().unwrap().notes.push(text.clone());
        }
        Ok(())
    }
    fn poll(
        &mut self,
        timeout: Duration,
    ) -> Result<Option<OperatorCommand>, brids_live::LiveError> {
        let now = Instant::now();
        let mut told = self.told.lock().unwrap();
        match (self.phase, told.paused_at, told.resumed_at) {
            (Some(Phase::Travel), None, _) => {
                told.paused_at = Some(now);
                return Ok(Some(OperatorCommand::Pause));
            }
            (Some(Phase::Paused), Some(paused), None) => {
                let down = told
                    .notes
                    .iter()
                    .any(|n| n.contains("link down while paused"));
                let bound = now >= paused + Duration::from_secs(30);
                if (down && now >= self.resume_not_before) || bound {
                    told.resumed_at = Some(now);
                    return Ok(Some(OperatorCommand::Resume));
                }
            }
            _ => {}
        }
        drop(told);
        std::thread::sleep(timeout);
        Ok(None)
    }
}

/// The fake lab at 4 × real time with `silent`, a live world with a [`Pauser`] (resuming
/// no earlier than `resume_not_before_s` on the lab's clock) and a live log, episodes of
/// one iteration; the lab, the world, what the console was told and the log.
fn paused_lab(
    silent: Silent,
    resume_not_before_s: f64,
) -> (Running, LiveWorld, Arc<Mutex<Told>>, SharedLog) {
    let options = FakeLabOptions {
        time_scale: Some(4.0),
        silent: Some(silent),
        ..FakeLabOptions::default()
    };
    let mut lab = Running::start("tuio_udp", TUIO_CAL, options);
    let told = Arc::new(Mutex::new(Told::default()));
    let console = Pauser {
        told: told.clone(),
        resume_not_before: lab.wall_at(resume_not_before_s),
        phase: None,
    };
    let log = SharedLog::default();
    let live_log = log.live_log();
    let mut config = SimConfig::default();
    config.episode.max_iterations = 1;
    let params = config.validate("<test>").unwrap();
    let host = Host {
        console: Some(Box::new(console)),
        log: Some(live_log),
        interrupt: Arc::new(AtomicBool::new(false)),
    };
    let world = live_world_with(&mut lab, host, params);
    (lab, world, told, log)
}

/// When a robot falls silent in the paused tests, experiment s: 4 s wall after the lab
/// starts at 4 × real time, so that the pause (at the first travel view, right after
/// the reset's placement) comes first even on a loaded machine.
const PAUSED_SILENCE_FROM_S: f64 = 16.0;

/// Robot 1 (sercom) falls silent while the operator has paused the first iteration
/// (experiment s 16 to 22 at 4 × real time: 4 to 5.5 s wall after the lab starts; the
/// pause comes at the first travel view, well before). Its heartbeat stop goes
/// unanswered: an alarm, a `link_down` record, no abort. The operator resumes after it
/// answers again: its pty is reopened and resynchronised (`S`, `V`, pump off) before it
/// moves, and the episode runs to its end (one iteration: the iteration cap), its clock
/// not counting the pause.
#[test]
fn a_link_lost_while_paused_is_reconnected_at_resume_and_the_episode_goes_on() {
    const FROM_S: f64 = PAUSED_SILENCE_FROM_S;
    const UNTIL_S: f64 = PAUSED_SILENCE_FROM_S + 6.0;
    let silent = Silent {
        robot: 0,
        from_s: FROM_S,
        until_s: Some(UNTIL_S),
    };
    // Resume 1 experiment s after the robot answers again.
    let (lab, mut world, told, log) = paused_lab(silent, UNTIL_S + 1.0);
    let started = Instant::now();
    let step = world
        .step(&[0, 12])
        .expect("the episode goes on after the resume");
    let step_wall_s = started.elapsed().as_secs_f64();
    assert!(!step.status.is_running(), "{:?}", step.status);
    let told = told.lock().unwrap();
    let (paused, resumed) = (told.paused_at.unwrap(), told.resumed_at.unwrap());
    // The silence began after the pause and ended before the resume.
    assert!(
        lab.clock_at(paused) < FROM_S,
        "paused at {}",
        lab.clock_at(paused)
    );
    assert!(lab.clock_at(resumed) >= UNTIL_S);
    let down: Vec<&String> = told
        .notes
        .iter()
        .filter(|n| n.contains("link down"))
        .collect();
    assert_eq!(down.len(), 1, "{:?}", told.notes);
    assert!(
        down[0].starts_with("robot 1: link down while paused"),
        "{}",
        down[0]
    );
    assert!(
        told.notes
            .iter()
            .any(|n| n == "robot 1 reconnected (attempt 1); resynchronised"),
        "{:?}",
        told.notes
    );
    assert!(
        !told.notes.iter().any(|n| n.contains("aborted")),
        "{:?}",
        told.notes
    );
    // The episode clock leaves the pause out: at most the step's wall time less the
    // pause, times the scale, plus a second of scheduling slack.
    let pause_s = (resumed - paused).as_secs_f64();
    let end_s = step.observation.now.time_s;
    println!(
        "paused {pause_s:.2} s wall; step {step_wall_s:.2} s wall; episode clock {end_s:.2} \
         experiment s (travel {:.2}, spray {:.2})",
        step.travel_s, step.spray_s
    );
    assert!(
        end_s <= (step_wall_s - pause_s) * 4.0 + 1.0,
        "episode time {end_s} s, step {step_wall_s} s wall with a {pause_s} s pause"
    );
    drop(told);
    drop(world);
    let lab = lab.finish();
    // Robot 1's commands once it answers again: the resync's stop and pump off first
    // (the `V` between them moves nothing), only then wheel speeds.
    let after: Vec<Action> = lab
        .events()
        .iter()
        .filter(|e| e.robot == 0 && e.clock_s >= UNTIL_S)
        .map(|e| e.action)
        .collect();
    assert_eq!(after[..2], [Action::Stop, Action::Pump(false)], "{after:?}");
    assert!(
        after.iter().any(|a| matches!(a, Action::Speeds { .. })),
        "robot 1 never moved again: {after:?}"
    );
    // The log: the link down, one reconnect (the version text: `V` was answered), no
    // stop record, and robot 1's next command after it.
    let records = log.records();
    let at = |kind: &str| records.iter().position(|r| r["kind"] == kind);
    let (down, reconnect) = (at("link_down").unwrap(), at("reconnect").unwrap());
    assert_eq!(records[down]["robot"], 0);
    let r = &records[reconnect];
    assert_eq!(
        (r["robot"].clone(), r["attempt"].clone(), r["ok"].clone()),
        (0.into(), 1.into(), true.into())
    );
    assert!(
        r["detail"].as_str().unwrap().contains("brids fake lab"),
        "{r}"
    );
    assert!(down < reconnect);
    assert_eq!(
        records.iter().filter(|r| r["kind"] == "reconnect").count(),
        1
    );
    assert!(at("stop").is_none(), "a stop record");
}

/// Robot 2 (e-puck2 over Wi-Fi) falls silent while paused and stays so: at the resume
/// its 5 reconnect attempts fail and the episode is aborted as a failed link, every
/// robot's wheels and pump off.
#[test]
fn a_link_still_down_at_resume_aborts_the_episode_with_everything_off() {
    let silent = Silent {
        robot: 1,
        from_s: PAUSED_SILENCE_FROM_S,
        until_s: None,
    };
    let (lab, mut world, told, log) = paused_lab(silent, 0.0);
    let a = abort_of(world.step(&[0, 12]));
    assert_eq!(a.kind, AbortKind::LinkFailed, "{}", a.detail);
    assert!(
        a.detail.starts_with(
            "robot 2: the link is still down after 5 reconnect attempts at the resume"
        ),
        "{}",
        a.detail
    );
    assert_eq!(a.iteration, 0);
    let notes = told.lock().unwrap().notes.clone();
    assert!(
        notes
            .iter()
            .any(|n| n.starts_with("robot 2: link down while paused")),
        "{notes:?}"
    );
    assert!(
        notes
            .iter()
            .any(|n| n.contains("reconnect attempt 5 of 5 failed")),
        "{notes:?}"
    );
    drop(world);
    let lab = lab.finish();
    for k in 0..2 {
        assert!(!lab.world().pump_on(k), "robot {k}'s pump is on");
        assert_eq!(
            lab.world().wheels_cm_s(k),
            Some((0.0, 0.0)),
            "robot {k} moves"
        );
    }
    let records = log.records();
    let tried: Vec<&serde_json::Value> = records
        .iter()
        .filter(|r| r["kind"] == "reconnect")
        .collect();
    assert_eq!(tried.len(), 5);
    assert!(tried.iter().all(|r| r["ok"] == false && r["robot"] == 1));
    let stop = records
        .iter()
        .find(|r| r["kind"] == "stop")
        .expect("a stop record");
    assert_eq!(stop["reason"]["rule"], "link_failed");
    assert_eq!(stop["reason"]["robot"], 2);
}

/// Steps with the same actions until the episode ends: the last step's result.
fn run_episode(world: &mut LiveWorld) -> Result<brids_env::Step, brids_live::LiveError> {
    loop {
        let step = world.step(&[0, 12])?;
        if !step.status.is_running() {
            return Ok(step);
        }
    }
}

/// Issue 27's first symptom, made certain: a tracker 0.4 experiment s late (JSON lines
/// stamped with the capture's wall time, as the fake lab's rig says), so that for
/// 20 ms wall after the next beetle is placed every frame that arrives shows the last
/// episode's world. The episode after one that ended must start from its own placement
/// (before, its first observation and first rules were the old beetle's: a 4 ms
/// `restricted_zone` episode of one iteration).
#[test]
fn the_episode_after_one_that_ended_starts_from_its_own_placement() {
    const SCALE: f64 = 20.0;
    let options = FakeLabOptions {
        time_scale: Some(SCALE),
        tracker: TrackerSettings {
            latency_s: 0.4,
            ..TrackerSettings::default()
        },
        ..FakeLabOptions::default()
    };
    let mut lab = Running::start("json_udp", CM_CAL, options);
    let mut c = SimConfig::default();
    c.episode.max_iterations = 2;
    let host = Host {
        console: None,
        log: None,
        interrupt: Arc::new(AtomicBool::new(false)),
    };
    let mut world = live_world_with(&mut lab, host, c.validate("<test>").unwrap());
    // The first episode only has to end: a safety stop ends it as well as its last
    // iteration does (a robot boxed in beside the beetle is stopped about once in 36
    // episodes, docs/LIVE.md; CI once met it here).
    let old = match run_episode(&mut world) {
        Ok(last) => {
            assert!(!last.status.is_running());
            Some(last.observation.now.beetles[0].pose.pos)
        }
        Err(brids_live::LiveError::Aborted(a)) => {
            println!("the first episode was aborted: {a:?}");
            None
        }
        Err(e) => panic!("{e}"),
    };
    // Beetle 2 for episode seed 11: another start.
    let first = world.reset(11, 1).unwrap();
    let seen = first.now.beetles[0].pose.pos;
    let step = world.step(&[0, 12]).unwrap();
    let lab = lab.finish();
    let placed = lab.placements()[1].beetle_pose.pos;
    // The new start is usually well away from where the old beetle ended (the first
    // episode's end depends on the loop's timing, so this is not asserted).
    if let Some(old) = old {
        println!(
            "new start {:.1} cm from the old beetle",
            placed.dist_plain(old)
        );
    }
    // Placed, then seen a frame or two later (the beetle explores at 1 cm/s).
    assert!(
        seen.dist_plain(placed) < 1.5,
        "the episode began on {seen:?}, placed at {placed:?}, the old beetle at {old:?}"
    );
    // A whole iteration: travel and spray (the simulator's 3 s spray at least).
    assert!(step.spray_s >= 2.9, "{step:?}");
}

/// Issue 27's second symptom, made certain: robot 1 is seen on the beetle from
/// [`TRIGGER_S`] until the beetle is placed again, through a tracker 0.4 experiment s
/// late (200 ms wall at 2 ×). The abort is followed by a retry judged on poses captured
/// after its placement: no second `too_close_to_beetle` on the old frames still
/// arriving (before, one real abort counted twice, 11 ms into the retry).
#[test]
fn a_retry_after_an_abort_is_judged_on_poses_captured_after_its_placement() {
    const SCALE: f64 = 2.0;
    let options = FakeLabOptions {
        time_scale: Some(SCALE),
        tracker: TrackerSettings {
            latency_s: 0.4,
            misplaced: Some(Misplaced {
                robot: 0,
                from_s: FAULT_TIMING.lab_s,
                at: SeenAt::Beetle,
            }),
            ..TrackerSettings::default()
        },
        ..FakeLabOptions::default()
    };
    let mut lab = Running::start("json_udp", CM_CAL, options);
    let mut world = live_world(&mut lab, None, Arc::new(AtomicBool::new(false)));
    let a = abort_of(run_episode(&mut world));
    assert_eq!(a.kind, AbortKind::TooCloseToBeetle, "{}", a.detail);
    let retry_at = Instant::now();
    // The retry: the same beetle and seed, placed again.
    world.reset(3, 0).unwrap();
    let waited = retry_at.elapsed();
    let step = world.step(&[0, 12]);
    let lab = lab.finish();
    match step {
        Ok(s) => assert!(s.spray_s >= 2.9, "{s:?}"),
        Err(e) => panic!("the retry's first iteration: {e}"),
    }
    assert_eq!(lab.placements().len(), 2);
    // The reset waited for a frame captured after the placement: at least the
    // tracker's latency (200 ms wall) went by.
    assert!(waited >= Duration::from_millis(190), "{waited:?}");
}

/// Median and 99th percentile of `v`, sorted in place.
fn median_p99(v: &mut [f64]) -> (f64, f64) {
    v.sort_by(f64::total_cmp);
    let at = |q: f64| v[((v.len() - 1) as f64 * q).round() as usize];
    (at(0.5), at(0.99))
}

/// The capture ages the host sees, measured ("Pose freshness" in docs/LIVE.md): the
/// fake lab at 20 × stamps JSON lines with the capture's Unix time, once without delay
/// and once 1 experiment s late (50 ms wall). The first ages are the loopback's
/// delivery, well under 20 ms; the late ones are seen 50 ms older (the estimate of an
/// own-clock tracker would have hidden that constant delay).
#[test]
fn capture_ages_show_the_trackers_delay() {
    let ages = |latency_s: f64| {
        let options = FakeLabOptions {
            time_scale: Some(20.0),
            tracker: TrackerSettings {
                latency_s,
                ..TrackerSettings::default()
            },
            ..FakeLabOptions::default()
        };
        let mut lab = Running::start("json_udp", CM_CAL, options);
        let mut source = lab.source.take().unwrap();
        let end = Instant::now() + Duration::from_millis(600);
        let mut ages = Vec::new();
        while Instant::now() < end {
            let got = source.poll(Duration::from_millis(20)).unwrap();
            ages.extend(got.iter().map(|r| (r.arrived - r.captured).as_secs_f64()));
        }
        let delay = source.stats().clock_offset_s.unwrap();
        drop(lab);
        let (median, p99) = median_p99(&mut ages);
        println!(
            "latency {latency_s} s at 20 ×: {} poses, capture age at arrival median {:.2} ms, p99 {:.2} ms, smallest delay {:.3} ms",
            ages.len(),
            median * 1e3,
            p99 * 1e3,
            delay * 1e3
        );
        (median, delay)
    };
    let (prompt, delay) = ages(0.0);
    assert!(
        prompt < 0.02 && (0.0..0.02).contains(&delay),
        "{prompt} {delay}"
    );
    let (late, delay) = ages(1.0);
    assert!((0.05..0.07).contains(&late), "{late}");
    assert!((0.05..0.07).contains(&delay), "{delay}");
}
