//! Fault injection through the real protocols (docs/LIVE.md, "Halt by construction"):
//! for each way out of the control path, every robot that can still be reached gets
//! stop and pump off as its last two sercom lines, and the live log keeps every record
//! written before the fault. The process-level faults (SIGINT twice, SIGTERM, SIGHUP)
//! are in crates/brids/tests/live_cli.rs; the latencies over 20 trials each are the
//! `halt_latency` bench.

use super::support::small_disk::SmallDisk;
use super::*;
use brids_live::live_log::LiveLog;
use brids_live::operator::{Console, ConsoleEvent, ConsoleView, OperatorCommand, PlainConsole};
use std::time::{Duration, Instant};

/// A fake table, and a live world on it with its own placement, `console` and `log`.
fn faulty(
    robots: usize,
    console: Option<Box<dyn Console + Send>>,
    log: LiveLog,
) -> (FakeTable, LiveWorld) {
    let source =
        JsonUdpSource::bind("127.0.0.1:0".parse().unwrap(), Calibration::IDENTITY, false).unwrap();
    let table = FakeTable::start(robots, source.local_addr().unwrap(), SCALE);
    let rig = rig(&table.ports);
    let parts = LiveParts {
        drivers: rig_open::open_drivers(&rig).unwrap(),
        source: Box::new(source),
        placement: Some(table.placement()),
        console,
        log: Some(log),
        interrupt: Arc::new(AtomicBool::new(false)),
        halt: brids_live::halt::HaltHandle::new(),
    };
    let mut config = SimConfig::default();
    config.episode.max_iterations = 3;
    let params: SimParams = config.validate("test").unwrap();
    let world = LiveWorld::new(&rig, params, ActionSet::paper24(), 2, parts).unwrap();
    (table, world)
}

/// Runs episodes (opposite points, as the first test) until a reset or step fails, at
/// most 60 s; that error.
fn run_until_error(world: &mut LiveWorld, robots: usize) -> LiveError {
    let actions: Vec<usize> = (0..robots).map(|k| (k * 12) % 24).collect();
    let end = Instant::now() + Duration::from_secs(60);
    while Instant::now() < end {
        if let Err(e) = world.reset(1, 0) {
            return e;
        }
        loop {
            match world.step(&actions) {
                Err(e) => return e,
                Ok(s) if !s.status.is_running() => break,
                Ok(_) => {}
            }
        }
    }
    panic!("no fault within 60 s");
}

/// Stop and pump off are the last two lines every robot received.
fn assert_halted(table: &FakeTable) {
    let s = table.state.lock().unwrap();
    for (k, lines) in s.lines.iter().enumerate() {
        let n = lines.len();
        let tail = &lines[n.saturating_sub(6)..];
        assert!(
            n >= 2 && lines[n - 2..] == ["S", "W,160,0,0"],
            "robot {k}: the last lines were {tail:?}"
        );
    }
}

/// Every line of `text` is one whole record (no torn or lost lines before the fault).
fn whole_records(text: &str) -> Vec<serde_json::Value> {
    text.lines()
        .map(|l| serde_json::from_str(l).unwrap_or_else(|e| panic!("torn line {l:?}: {e}")))
        .collect()
}

#[test]
fn a_full_disk_halts_every_robot_and_keeps_the_records_written_before() {
    let disk = SmallDisk::mount();
    let path = if disk.mounted {
        // Most of the 64 KiB taken already: the log fills the rest within a second.
        let filler = vec![0u8; 48 * 1024];
        std::fs::write(disk.dir.path().join("filler"), filler).unwrap();
        disk.dir.path().join("live.jsonl")
    } else {
        // Not root (mount refused): /dev/full, where every write fails with ENOSPC.
        eprintln!("no tmpfs mount (not root?): the log goes to /dev/full");
        std::path::PathBuf::from("/dev/full")
    };
    let log = LiveLog::append_to(&path, "live.jsonl").unwrap();
    let (table, mut world) = faulty(2, None, log);
    let err = run_until_error(&mut world, 2);
    assert!(err.to_string().contains("No space left on device"), "{err}");
    assert_halted(&table);
    if disk.mounted {
        let records = whole_records(&std::fs::read_to_string(&path).unwrap_or_default());
        assert!(
            !records.is_empty(),
            "records before the disk filled are kept"
        );
        assert!(records.iter().any(|r| r["kind"] == "decision"));
    }
}

#[test]
fn a_removed_log_directory_halts_every_robot() {
    let dir = tempfile::tempdir().unwrap();
    let run = dir.path().join("run");
    std::fs::create_dir(&run).unwrap();
    let log = LiveLog::append_to(&run.join("live.jsonl"), "live.jsonl").unwrap();
    let (table, mut world) = faulty(2, None, log);
    let remover = std::thread::spawn(move || {
        std::thread::sleep(Duration::from_millis(400));
        std::fs::remove_dir_all(&run).unwrap();
    });
    let err = run_until_error(&mut world, 2);
    remover.join().unwrap();
    assert!(err.to_string().contains("was removed"), "{err}");
    assert_halted(&table);
}

/// A console that panics at its `at`-th view: a panic on the control path.
struct PanicAt {
    shows: usize,
    at: usize,
}

impl Console for PanicAt {
    fn show(&mut self, _: &ConsoleView) -> Result<(), LiveError> {
        self.shows += 1;
        assert!(self.shows != self.at, "injected panic at view {}", self.at);
        Ok(())
    }
    fn event(&mut self, _: f64, _: &ConsoleEvent) -> Result<(), LiveError> {
        Ok(())
    }
    fn poll(&mut self, _: Duration) -> Result<Option<OperatorCommand>, LiveError> {
        Ok(None)
    }
}

#[test]
fn a_panic_on_the_control_path_halts_every_robot_and_keeps_the_log() {
    let log = SharedLog::default();
    let console = PanicAt { shows: 0, at: 40 };
    let live = LiveLog::new(log.clone(), "live.jsonl");
    let (table, mut world) = faulty(2, Some(Box::new(console)), live);
    let ran = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        run_until_error(&mut world, 2)
    }));
    let panic = ran.expect_err("the injected panic goes on unwinding after the halt");
    let text = panic.downcast_ref::<String>().cloned().unwrap_or_default();
    assert!(text.contains("injected panic"), "{text}");
    assert_halted(&table);
    let records = whole_records(&log.text());
    let halt = records
        .iter()
        .rfind(|r| r["kind"] == "halt")
        .expect("a halt record");
    assert_eq!(halt["cause"], "a panic on the control path");
    assert!(records.iter().any(|r| r["kind"] == "pose"));
}

#[test]
fn a_console_that_cannot_be_written_halts_every_robot() {
    let (master, slave) = serialport::TTYPort::pair().expect("a pseudo-terminal pair");
    // The terminal's reader goes away after 300 ms: writes to the console then fail
    // (EIO), as when the operator's terminal closes.
    let reader = std::thread::spawn(move || {
        let mut master = master;
        let end = Instant::now() + Duration::from_millis(300);
        let mut buf = [0u8; 4096];
        while Instant::now() < end {
            let _ = std::io::Read::read(&mut master, &mut buf);
        }
    });
    let console = PlainConsole::new(std::io::BufReader::new(std::io::empty()), slave).unwrap();
    let log = SharedLog::default();
    let live = LiveLog::new(log.clone(), "live.jsonl");
    let (table, mut world) = faulty(2, Some(Box::new(console)), live);
    let err = run_until_error(&mut world, 2);
    reader.join().unwrap();
    assert!(matches!(err, LiveError::Io { .. }), "{err}");
    assert_halted(&table);
    let records = whole_records(&log.text());
    assert!(
        records.iter().any(|r| r["kind"] == "halt"),
        "the halt is logged"
    );
}

#[test]
fn a_robot_that_stops_answering_mid_command_does_not_delay_the_others_stop() {
    let log = SharedLog::default();
    let (table, mut world) = faulty(2, None, LiveLog::new(log.clone(), "live.jsonl"));
    world.reset(1, 0).unwrap();
    let handle = world.halt_handle();
    let state = table.state.clone();
    // Robot 1 falls silent; 300 ms later (the control thread waiting on its reply,
    // reply_ms = 1000) a signal's halt comes from another thread.
    let signal = std::thread::spawn(move || {
        std::thread::sleep(Duration::from_millis(100));
        state.lock().unwrap().mute_robot0 = true;
        std::thread::sleep(Duration::from_millis(300));
        let at = Instant::now();
        (at, handle.halt(true))
    });
    let err = world.step(&[0, 12]).unwrap_err();
    let (halt_at, report) = signal.join().unwrap();
    assert!(matches!(&err, LiveError::Aborted(_)), "{err}");
    assert_halted(&table);
    // Robot 2 acknowledged its stop; robot 1 could not.
    assert!(
        matches!(report.robots[1].outcome, Some([Ok(()), Ok(())])),
        "{report:?}"
    );
    let s = table.state.lock().unwrap();
    let first_stop_after = |k: usize| {
        (0..s.lines[k].len())
            .find(|&i| s.lines[k][i] == "S" && s.stamps[k][i] >= halt_at)
            .map(|i| s.stamps[k][i] - halt_at)
            .unwrap()
    };
    // Robot 2's stop went out on its own link at once; waiting behind robot 1's
    // command would have put it at the end of that command's 1 s reply timeout
    // (at least 700 ms after the halt). A generous bound, far from both.
    let other = first_stop_after(1);
    assert!(
        other < Duration::from_millis(500),
        "robot 2 stopped {other:?} after"
    );
    let silent = first_stop_after(0);
    eprintln!("stops after the halt: robot 2 {other:?}, the silent robot 1 {silent:?}");
}

#[test]
fn a_robot_answering_garbage_halts_every_robot() {
    let (table, mut world) = faulty(2, None, LiveLog::new(SharedLog::default(), "live.jsonl"));
    world.reset(1, 0).unwrap();
    table.state.lock().unwrap().garble_robot0 = true;
    let err = world.step(&[0, 12]).unwrap_err();
    assert!(
        matches!(&err, LiveError::Aborted(a) if a.kind == AbortKind::LinkFailed),
        "{err}"
    );
    assert_halted(&table);
}

#[test]
fn a_tracker_that_stops_halts_every_robot() {
    let log = SharedLog::default();
    let (table, mut world) = faulty(2, None, LiveLog::new(log.clone(), "live.jsonl"));
    world.reset(1, 0).unwrap();
    let state = table.state.clone();
    let stopper = std::thread::spawn(move || {
        std::thread::sleep(Duration::from_millis(150));
        state.lock().unwrap().tracker_off = true;
    });
    let err = world.step(&[0, 12]).unwrap_err();
    stopper.join().unwrap();
    assert!(
        matches!(&err, LiveError::Aborted(a) if a.kind == AbortKind::StaleTracking),
        "{err}"
    );
    assert_halted(&table);
    let records = whole_records(&log.text());
    assert!(
        records
            .iter()
            .any(|r| r["kind"] == "stop" && r["reason"]["rule"] == "stale_tracking")
    );
    assert!(records.iter().any(|r| r["kind"] == "halt"));
}

#[test]
fn dropping_the_world_mid_episode_halts_every_robot() {
    let (table, mut world) = faulty(2, None, LiveLog::new(SharedLog::default(), "live.jsonl"));
    world.reset(1, 0).unwrap();
    // A handle halts from another thread: what a signal handler does.
    let handle = world.halt_handle();
    let report = handle.halt(true);
    assert!(report.all_stopped(), "{:?}", report.failures());
    assert_halted(&table);
    // Latched: the world's next step cannot move a robot; it fails and halts again.
    let err = world.step(&[0, 12]).unwrap_err();
    assert!(err.to_string().contains("halted"), "{err}");
    drop(world);
    assert_halted(&table);
}
