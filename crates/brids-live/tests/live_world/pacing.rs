//! The control period's pacing (docs/LIVE.md, "The host loop"): on its tick, or with
//! `control_pace = "frames"` as each new frame of poses comes, the tick then the
//! latest a period waits, and a tracker that stops still stopped by its stale rule.

use super::*;
use std::time::{Duration, Instant};

/// Time scale of these tests: 10 Hz periods are 50 ms wall.
const PACE_SCALE: f64 = 2.0;
/// The fake table's frames, wall ms: 3.3 frames a nominal period.
const FRAME_MS: u64 = 15;

/// A fake table sending a frame every [`FRAME_MS`], and a live world on it paced by
/// `pace` (`"tick"` or `"frames"`) with `max_commands_per_s` 50 (the frames' floor
/// 1.2 / 50 s, 12 ms wall: below the frame interval).
fn paced(pace: &str) -> (FakeTable, LiveWorld, SharedLog) {
    let source =
        JsonUdpSource::bind("127.0.0.1:0".parse().unwrap(), Calibration::IDENTITY, false).unwrap();
    let table = FakeTable::start(1, source.local_addr().unwrap(), PACE_SCALE);
    table.state.lock().unwrap().frame_ms = FRAME_MS;
    let text = rig_text(&table.ports)
        .replace(
            &format!("time_scale = {SCALE}\n"),
            &format!("time_scale = {PACE_SCALE}\ncontrol_pace = {pace:?}\n"),
        )
        .replace("max_commands_per_s = 20.0", "max_commands_per_s = 50.0");
    let rig = Rig::from_str(&text, "test rig", Path::new(".")).unwrap();
    assert_eq!(rig.file.time_scale, PACE_SCALE);
    let log = SharedLog::default();
    let parts = LiveParts {
        drivers: rig_open::open_drivers(&rig).unwrap(),
        source: Box::new(source),
        placement: Some(table.placement()),
        console: None,
        log: Some(LiveLog::new(log.clone(), "live.jsonl")),
        interrupt: Arc::new(AtomicBool::new(false)),
        halt: brids_live::halt::HaltHandle::new(),
    };
    let params: SimParams = SimConfig::default().validate("test").unwrap();
    let world = LiveWorld::new(&rig, params, ActionSet::paper24(), 2, parts).unwrap();
    (table, world, log)
}

/// Control periods the world ran: each writes the poses it used, all stamped with the
/// period's instant, so one distinct `t_s` among the `pose` records is one period.
fn periods(log: &SharedLog) -> usize {
    let mut t: Vec<f64> = (log.records().iter())
        .filter(|r| r["kind"] == "pose")
        .map(|r| r["t_s"].as_f64().unwrap())
        .collect();
    t.dedup();
    t.len()
}

/// Runs the first iteration for `wall` and ends it with a halt from another thread
/// (a signal's); the periods run, the frames the table sent meanwhile, and the wall
/// time the step lasted.
fn periods_in(pace: &str, wall: Duration) -> (usize, u64, f64) {
    let (table, mut world, log) = paced(pace);
    world.reset(1, 0).unwrap();
    let frames_before = table.state.lock().unwrap().frames_sent;
    let halt = world.halt_handle();
    let started = Instant::now();
    let stopper = std::thread::spawn(move || {
        std::thread::sleep(wall);
        halt.halt(true);
    });
    let step = world.step(&[0]);
    let lasted = started.elapsed().as_secs_f64();
    stopper.join().unwrap();
    assert!(step.is_err(), "the halt ends the step");
    let frames = table.state.lock().unwrap().frames_sent - frames_before;
    (periods(&log), frames, lasted)
}

#[test]
fn with_frames_pacing_periods_follow_the_frames_and_on_a_tick_they_do_not() {
    let wall = Duration::from_millis(1500);
    // On its tick: one period every 50 ms wall (0.1 experiment s at 2 ×), whatever
    // the frames: over the step's time s at most s / 0.05 + 2 periods (the first is
    // due at once).
    let (ticked, frames, lasted) = periods_in("tick", wall);
    let ticks = lasted / 0.05;
    assert!(
        (ticked as f64) <= ticks + 2.0,
        "{ticked} periods on a tick in {lasted:.2} s ({frames} frames)"
    );
    // Paced by the frames: a period for each new frame (one every 15 ms), at most one
    // per frame plus the ticks' fallbacks, and (generously, for a loaded machine)
    // more than one and a half times what the tick gives: with a frame every 15 ms
    // the tick (50 ms) never comes first on an idle machine.
    let (paced, frames, lasted) = periods_in("frames", wall);
    let ticks = lasted / 0.05;
    assert!(
        (paced as f64) <= frames as f64 + ticks + 2.0,
        "{paced} periods for {frames} frames in {lasted:.2} s"
    );
    assert!(
        paced as f64 > 1.5 * ticks,
        "{paced} periods for {frames} frames in {lasted:.2} s ({ticks:.0} ticks)"
    );
    eprintln!("periods: {ticked} on a tick; {paced} paced by {frames} frames");
}

#[test]
fn with_frames_pacing_a_tracker_that_stops_is_stopped_by_its_stale_rule() {
    let (table, mut world, log) = paced("frames");
    world.reset(1, 0).unwrap();
    let state = table.state.clone();
    let stopper = std::thread::spawn(move || {
        std::thread::sleep(Duration::from_millis(300));
        state.lock().unwrap().tracker_off = true;
        Instant::now()
    });
    let a = aborted(world.step(&[0]));
    let off = stopper.join().unwrap();
    assert_eq!(a.kind, AbortKind::StaleTracking, "{}", a.detail);
    // The periods go on without frames (each at its tick), the guard checks every
    // 10 ms: the stop comes once the last frame is older than tracking_stale_ms
    // (300 ms), counted from its capture, at most a frame (15 ms) before the tracker
    // stopped; not much sooner (200 ms: the capture clock's offset is estimated), and
    // (a generous bound) within 1 s more.
    let s = table.state.lock().unwrap();
    let stop = (s.lines[0].iter().zip(&s.stamps[0]))
        .find(|(l, t)| *l == "S" && **t >= off)
        .map(|(_, t)| t.duration_since(off).as_secs_f64())
        .expect("a stop after the tracker stopped");
    assert!(
        (0.2..0.3 + 1.0).contains(&stop),
        "stopped {stop:.3} s after"
    );
    drop(s);
    assert!(
        (log.records().iter())
            .any(|r| r["kind"] == "stop" && r["reason"]["rule"] == "stale_tracking")
    );
}
