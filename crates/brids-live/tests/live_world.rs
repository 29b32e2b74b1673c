//! The live world end to end through the real protocols: advanced sercom on
//! pseudo-terminals, JSON-lines poses on loopback UDP, a fake table moving the robots
//! by the wheel speeds they receive, at 20 × real time. Each test drives the
//! `Environment` exactly as the lab's episode loop does.

use brids_env::{Environment, Status, Truncation};
use brids_geom::ActionSet;
use brids_live::abort::AbortKind;
use brids_live::live_log::LiveLog;
use brids_live::pose_source::{JsonUdpSource, PoseSource};
use brids_live::rig::Rig;
use brids_live::world::{LiveParts, LiveWorld};
use brids_live::{Calibration, LiveError, rig_open};
use brids_sim::{SimConfig, SimParams};
use std::path::Path;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

#[path = "live_world/faults.rs"]
mod faults;
#[path = "live_world/pacing.rs"]
mod pacing;
mod support;
use support::shared_log::SharedLog;
use support::table::FakeTable;

const SCALE: f64 = 20.0;

fn rig(ports: &[String]) -> Rig {
    Rig::from_str(&rig_text(ports), "test rig", Path::new(".")).unwrap()
}

/// The test rig's text: `ports`' robots on sercom, a JSON tracker, at [`SCALE`].
fn rig_text(ports: &[String]) -> String {
    let arena = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../configs/arena_v1.toml");
    let mut text = format!(
        "arena = {:?}\ncontrol_rate_hz = 10.0\ntime_scale = {SCALE}\n",
        arena.display().to_string()
    );
    for (k, p) in ports.iter().enumerate() {
        text += &format!(
            "[[robot]]\nid = {}\ndriver = \"sercom\"\nport = {p:?}\nmarker_id = {}\n",
            k + 1,
            k + 1
        );
    }
    text += r#"
[beetle]
marker_id = 0
[tracker]
source = "json_udp"
listen = "127.0.0.1:0"
calibration = { scale_x = 1.0, scale_y = 1.0, offset_x_cm = 0.0, offset_y_cm = 0.0, flip_y = false }
[timeouts]
reply_ms = 1000
link_silent_ms = 2000
tracking_stale_ms = 300
[safety]
max_speed_steps_s = 1000
min_beetle_distance_cm = 5.0
platform_margin_cm = 5.0
max_commands_per_s = 20.0
"#;
    text
}

struct Lab {
    table: FakeTable,
    world: LiveWorld,
    log: SharedLog,
    interrupt: Arc<AtomicBool>,
    /// How often the world told its pose source a new beetle was placed.
    new_beetles: Arc<std::sync::atomic::AtomicUsize>,
    /// The tracker's reads are made slow: see [`Slow`].
    slow: Arc<std::sync::Mutex<Slow>>,
}

/// An injected slow tracker read: the next `reads` polls (`u32::MAX`: every one from
/// now) each take `ms` wall milliseconds more (the host loop stalls in its period).
#[derive(Debug, Default, Clone, Copy)]
struct Slow {
    reads: u32,
    ms: u64,
}

/// The tracker, counting the world's `new_beetle` calls; its reads may be made slow.
struct Counting<S> {
    inner: S,
    new_beetles: Arc<std::sync::atomic::AtomicUsize>,
    slow: Arc<std::sync::Mutex<Slow>>,
}

impl<S: PoseSource> PoseSource for Counting<S> {
    fn poll(
        &mut self,
        wait: std::time::Duration,
    ) -> Result<Vec<brids_live::pose_source::Received>, LiveError> {
        let ms = {
            let mut slow = self.slow.lock().unwrap();
            if slow.reads == 0 {
                0
            } else {
                if slow.reads != u32::MAX {
                    slow.reads -= 1;
                }
                slow.ms
            }
        };
        std::thread::sleep(std::time::Duration::from_millis(ms));
        self.inner.poll(wait)
    }
    fn stats(&self) -> &brids_live::pose_source::SourceStats {
        self.inner.stats()
    }
    fn new_beetle(&mut self) {
        self.new_beetles.fetch_add(1, Ordering::SeqCst);
    }
}

fn lab(robots: usize, max_iterations: u32) -> Lab {
    lab_with(robots, max_iterations, None)
}

/// With a console: the person at the table confirms each placement on it.
fn lab_with(
    robots: usize,
    max_iterations: u32,
    console: Option<Box<dyn brids_live::operator::Console + Send>>,
) -> Lab {
    let source =
        JsonUdpSource::bind("127.0.0.1:0".parse().unwrap(), Calibration::IDENTITY, false).unwrap();
    let table = FakeTable::start(robots, source.local_addr().unwrap(), SCALE);
    let rig = rig(&table.ports);
    let log = SharedLog::default();
    let interrupt = Arc::new(AtomicBool::new(false));
    let new_beetles = Arc::default();
    let slow = Arc::default();
    let source = Counting {
        inner: source,
        new_beetles: Arc::clone(&new_beetles),
        slow: Arc::clone(&slow),
    };
    let parts = LiveParts {
        drivers: rig_open::open_drivers(&rig).unwrap(),
        source: Box::new(source),
        placement: console.is_none().then(|| table.placement()),
        console,
        log: Some(LiveLog::new(Box::new(log.clone()), "live.jsonl")),
        interrupt: interrupt.clone(),
        halt: brids_live::halt::HaltHandle::new(),
    };
    let mut config = SimConfig::default();
    config.episode.max_iterations = max_iterations;
    let params: SimParams = config.validate("test").unwrap();
    let world = LiveWorld::new(&rig, params, ActionSet::paper24(), 2, parts).unwrap();
    Lab {
        table,
        world,
        log,
        interrupt,
        new_beetles,
        slow,
    }
}

#[test]
fn iterations_travel_spray_and_end_by_the_simulators_rules() {
    let mut lab = lab(2, 2);
    let obs = lab.world.reset(7, 1).unwrap();
    assert_eq!(lab.table.state.lock().unwrap().placed, [1]);
    // The tracker was told before the beetle went down (a camera forgets the last one).
    assert_eq!(lab.new_beetles.load(Ordering::SeqCst), 1);
    assert_eq!((obs.iteration, obs.now.robots.len()), (0, 2));
    assert_eq!(obs.feasible.len(), 2);
    // Two points on opposite sides of the beetle (actions 0 and 12 of paper24).
    let actions = [0, 12];
    let mut steps = Vec::new();
    loop {
        let step = lab.world.step(&actions).unwrap();
        let done = !step.status.is_running();
        steps.push(step);
        if done {
            break;
        }
    }
    // Two iterations, then the iteration cap (the beetle moves while pumps blow, so
    // it is not exhausted).
    assert_eq!(steps.len(), 2);
    assert_eq!(steps[1].status, Status::Truncated(Truncation::IterationCap));
    for s in &steps {
        // The simulator's spray time, 8 s, to within a control period (0.1 s) and
        // the scheduling of a loaded machine.
        assert!((s.spray_s - 8.0).abs() < 0.5, "spray {}", s.spray_s);
        assert!(
            s.travel_s > 0.0 && s.travel_s <= 20.5,
            "travel {}",
            s.travel_s
        );
        assert!(s.t_s.time_s < s.observation.now.time_s);
        for (k, (&t, &arrived)) in s.targets.iter().zip(&s.arrived).enumerate() {
            if arrived {
                // Arrived within the 1.5 cm tolerance (plus what it rolled since).
                let at = s.t_s.robots[k].pos;
                assert!(at.dist_plain(t) < 3.0, "robot {k} at {at:?}, target {t:?}");
            }
        }
    }
    assert_eq!(steps[1].observation.iteration, 2);
    // Over sercom: wheel speeds, the pump on and off (the default I²C form), stops.
    let state = lab.table.state.lock().unwrap();
    for lines in &state.lines {
        assert!(lines.iter().any(|l| l.starts_with("D,")));
        let on = lines.iter().position(|l| l == "W,160,0,1").unwrap();
        let off = lines.iter().rposition(|l| l == "W,160,0,0").unwrap();
        assert!(on < off);
        assert!(lines.iter().any(|l| l == "S"));
    }
    drop(state);
    // The live log: one decision per iteration, commands and poses.
    let log = lab.log.text();
    let kinds: Vec<String> = log
        .lines()
        .map(|l| serde_json::from_str::<serde_json::Value>(l).unwrap()["kind"].to_string())
        .collect();
    assert_eq!(kinds.iter().filter(|k| *k == "\"decision\"").count(), 2);
    assert!(kinds.iter().any(|k| k == "\"command\""));
    assert!(kinds.iter().any(|k| k == "\"pose\""));
    // A finished episode refuses another step until a reset.
    assert!(matches!(
        lab.world.step(&actions),
        Err(LiveError::BadCall(_))
    ));
}

/// Stop and pump off were among the last four lines robot 1 was sent.
fn stopped_last(lab: &Lab) {
    let s = lab.table.state.lock().unwrap();
    let tail: Vec<&str> = s.lines[0]
        .iter()
        .rev()
        .take(4)
        .map(|l| l.as_str())
        .collect();
    assert!(
        tail.contains(&"S") && tail.contains(&"W,160,0,0"),
        "{tail:?}"
    );
}

fn aborted(r: Result<brids_env::Step, LiveError>) -> brids_live::abort::Aborted {
    match r {
        Err(LiveError::Aborted(a)) => *a,
        other => panic!("expected an abort, got {other:?}"),
    }
}

#[test]
fn a_lost_beetle_or_a_signal_aborts_the_episode_with_everything_stopped() {
    let mut lab = lab(1, 5);
    lab.world.reset(1, 0).unwrap();
    lab.table.state.lock().unwrap().hide_beetle = true;
    let a = aborted(lab.world.step(&[0]));
    assert_eq!(a.kind, AbortKind::StaleTracking);
    assert!(a.detail.contains("Beetle"), "{}", a.detail);
    stopped_last(&lab);
    assert!(matches!(lab.world.step(&[0]), Err(LiveError::BadCall(_))));
    // Another episode; then Ctrl-C.
    lab.table.state.lock().unwrap().hide_beetle = false;
    lab.world.reset(2, 1).unwrap();
    lab.interrupt.store(true, Ordering::SeqCst);
    let a = aborted(lab.world.step(&[0]));
    assert_eq!(a.kind, AbortKind::Signal);
    assert!(a.kind.stops_the_run());
    let log = lab.log.text();
    assert!(log.contains(r#""rule":"stale_tracking""#) && log.contains(r#""rule":"signal""#));
}

/// The `late` records of the live log: how late each period came, experiment s.
fn late_records(log: &SharedLog) -> Vec<f64> {
    log.records()
        .iter()
        .filter(|r| r["kind"] == "late")
        .map(|r| r["late_s"].as_f64().unwrap())
        .collect()
}

#[test]
fn a_stalled_period_is_logged_and_a_loop_too_slow_for_the_time_scale_is_refused() {
    let mut lab = lab(1, 5);
    lab.world.reset(1, 0).unwrap();
    // One tracker read in the step's first period takes 150 ms more: the next period
    // comes at least 150 − 5 = 145 ms wall (the 0.1 s period is 5 ms at 20 ×) after
    // its tick, 2.9 experiment s, more than one period: logged as late, and one late
    // period of the last 100 is not 50: the step goes on.
    *lab.slow.lock().unwrap() = Slow { reads: 1, ms: 150 };
    let step = lab.world.step(&[0]);
    let late = late_records(&lab.log);
    assert!(late.iter().any(|&l| l >= 2.9), "{late:?}");
    if let Err(LiveError::Aborted(a)) = &step {
        assert_ne!(a.kind, AbortKind::HostTooSlow, "{}", a.detail);
    }
    // Every read from now on takes 20 ms more: every period but a stage's first comes
    // at least 15 ms wall (0.3 experiment s) late, so the 50th late one refuses the
    // time scale, with everything stopped. The last 100 periods hold every one since
    // the reset: a step lasts at most 20 s of travel and 8 of spray, at 0.4 experiment
    // s (20 ms wall) or more a period at most 70 periods, two of them (each stage's
    // first) on time, so the 50th late one comes in the first or second step, about
    // 20 experiment s in: well before this table's beetle walks off the platform
    // (about 32 s; with 30 ms reads, 50 late periods took 30 s or more and the beetle
    // sometimes left first).
    lab.world.reset(2, 0).unwrap();
    let before = late_records(&lab.log).len();
    *lab.slow.lock().unwrap() = Slow {
        reads: u32::MAX,
        ms: 20,
    };
    let mut result = lab.world.step(&[0]);
    for _ in 0..5 {
        match &result {
            Ok(s) if s.status.is_running() => result = lab.world.step(&[0]),
            _ => break,
        }
    }
    let a = aborted(result);
    *lab.slow.lock().unwrap() = Slow::default();
    assert_eq!(a.kind, AbortKind::HostTooSlow, "{}", a.detail);
    assert!(!a.kind.stops_the_run());
    assert!(
        a.detail.contains("cannot hold time scale 20") && a.detail.contains("--time-scale"),
        "{}",
        a.detail
    );
    let late = &late_records(&lab.log)[before..];
    assert_eq!(late.len(), 50, "{late:?}");
    assert!(late.iter().all(|&l| l >= 0.3), "{late:?}");
    stopped_last(&lab);
}

#[test]
fn a_silent_robot_aborts_the_episode() {
    let mut lab = lab(1, 5);
    lab.world.reset(1, 0).unwrap();
    lab.table.state.lock().unwrap().mute_robot0 = true;
    let a = aborted(lab.world.step(&[0]));
    // The first command unanswered within reply_ms fails: the link failed.
    assert_eq!(a.kind, AbortKind::LinkFailed);
    assert!(a.detail.starts_with("robot 1:"), "{}", a.detail);
}

#[test]
fn a_lost_beetle_stops_every_robot_and_pump_after_the_tracking_limit() {
    let mut lab = lab(2, 5);
    lab.world.reset(3, 0).unwrap();
    let state = lab.table.state.clone();
    let hider = std::thread::spawn(move || {
        std::thread::sleep(std::time::Duration::from_millis(150));
        let mut s = state.lock().unwrap();
        s.hide_beetle = true;
        std::time::Instant::now()
    });
    let a = aborted(lab.world.step(&[0, 12]));
    let hidden_at = hider.join().unwrap();
    assert_eq!(a.kind, AbortKind::StaleTracking);
    let s = lab.table.state.lock().unwrap();
    for k in 0..2 {
        // The guard's stop-all (stop, pump off), then the abort's again: the last four
        // lines. The guard's stop is the one that counts.
        let n = s.lines[k].len();
        assert_eq!(
            s.lines[k][n - 4..],
            ["S", "W,160,0,0", "S", "W,160,0,0"],
            "robot {k}"
        );
        let after = (s.stamps[k][n - 3] - hidden_at).as_secs_f64();
        eprintln!(
            "robot {k}: pump off {:.0} ms after the beetle's last frame",
            after * 1e3
        );
        // tracking_stale_ms = 300: not before the limit (less the 2 ms between the
        // fake table's frames), and within a generous second after it (the latency
        // itself is the `halt_latency` bench's).
        assert!(
            after > 0.3 - 0.01 && after < 0.3 + 1.0,
            "robot {k}: pump off {after} s after"
        );
    }
}

#[test]
fn the_operator_confirms_the_beetle_pauses_resumes_and_aborts_from_the_console() {
    use brids_live::operator::{AbortReason, OperatorCommand, Phase, ScriptedConsole, When};
    let script = [
        (When::InPhase(Phase::Spray), OperatorCommand::Pause),
        (When::InPhase(Phase::Paused), OperatorCommand::Resume),
        (
            When::AtIteration {
                episode: 1,
                iteration: 1,
            },
            OperatorCommand::AbortEpisode(AbortReason::BeetleHid),
        ),
    ];
    let console = ScriptedConsole::new(script).confirming_placement();
    let mut lab = lab_with(1, 5, Some(Box::new(console)));
    // No placement: the console's "next beetle" confirms it.
    lab.world.reset(4, 0).unwrap();
    let step = lab.world.step(&[0]).unwrap();
    // Paused and resumed during the spray: the pause does not count, the spray is
    // still the simulator's 8 s (to within a period and a loaded machine).
    assert!((step.spray_s - 8.0).abs() < 0.5, "spray {}", step.spray_s);
    let a = aborted(lab.world.step(&[0]));
    assert_eq!(
        (a.kind, a.detail.as_str()),
        (AbortKind::BeetleHid, "beetle_hid")
    );
    assert_eq!(a.iteration, 1);
    // Everything was stopped: the last lines the robot got are stop and pump off.
    let s = lab.table.state.lock().unwrap();
    let n = s.lines[0].len();
    assert_eq!(s.lines[0][n - 2..], ["S", "W,160,0,0"]);
}

#[test]
fn a_failed_link_aborts_its_episode_and_is_reopened_and_resynchronised_at_the_next_reset() {
    let mut lab = lab(1, 5);
    lab.world.reset(1, 0).unwrap();
    lab.table.state.lock().unwrap().mute_robot0 = true;
    let a = aborted(lab.world.step(&[0]));
    assert_eq!(a.kind, AbortKind::LinkFailed);
    // The robot answers again; the next episode reopens its port first.
    let before = {
        let mut s = lab.table.state.lock().unwrap();
        s.mute_robot0 = false;
        s.lines[0].len()
    };
    lab.world.reset(1, 0).unwrap();
    lab.world.step(&[0]).unwrap();
    let s = lab.table.state.lock().unwrap();
    let after: Vec<&str> = s.lines[0][before..].iter().map(|l| l.as_str()).collect();
    // Stop, version, pump off (the default i2c form), and only then anything else.
    assert_eq!(after[..3], ["S", "V", "W,160,0,0"], "{after:?}");
    assert!(after.iter().any(|l| l.starts_with("D,")), "{after:?}");
    let log = lab.log.text();
    let reconnects: Vec<serde_json::Value> = log
        .lines()
        .map(|l| serde_json::from_str::<serde_json::Value>(l).unwrap())
        .filter(|v| v["kind"] == "reconnect")
        .collect();
    assert_eq!(reconnects.len(), 1, "{log}");
    assert_eq!(reconnects[0]["ok"], true);
    assert_eq!(reconnects[0]["attempt"], 1);
    assert_eq!(
        reconnects[0]["detail"],
        "Version 1.2.2 August 2008 GCtronic"
    );
}

/// Hold with parking (`LiveWorld::set_park`, what `hold_place = "park"` turns on): robot
/// 2 holds, gets its parking spot by the simulator's rule (`Arena::parking_point` from
/// the tracked poses at the decision and robot 1's target), drives there and never
/// switches its pump on; robot 1 sprays as usual.
#[test]
fn a_parking_holder_drives_to_its_spot_with_its_pump_off() {
    let mut lab = lab(2, 2);
    lab.world.set_park(Some(brids_env::ParkRules::default()));
    let mut obs = lab.world.reset(7, 1).unwrap();
    let arena = brids_env::Arena::v1();
    let hold = brids_env::Choice::hold_index(&ActionSet::paper24());
    let mut steps = Vec::new();
    // Bounded by the iteration cap of 2.
    loop {
        let b = obs.now.beetles[0];
        let step = lab.world.step(&[0, hold]).unwrap();
        let spot = arena.parking_point(
            &brids_env::ParkRules::default(),
            obs.now.robots[1].pos,
            b.pose.pos,
            b.field,
            &step.targets[..1],
        );
        assert_eq!(step.targets[1], spot);
        if step.arrived[1] {
            // Within the 1.5 cm tolerance (plus what it rolled since).
            let at = step.t_s.robots[1].pos;
            assert!(
                at.dist_plain(spot) < 3.0,
                "robot 2 at {at:?}, spot {spot:?}"
            );
        }
        obs = step.observation.clone();
        let done = !step.status.is_running();
        steps.push(step);
        if done {
            break;
        }
    }
    assert_eq!(steps.len(), 2);
    // Over sercom: both robots drove (wheel commands); only robot 1 switched its pump on.
    let state = lab.table.state.lock().unwrap();
    assert!(state.lines[0].iter().any(|l| l == "W,160,0,1"));
    assert!(!state.lines[1].iter().any(|l| l == "W,160,0,1"));
    assert!(
        state.lines[1]
            .iter()
            .any(|l| l.starts_with("D,") && l != "D,0,0")
    );
}
