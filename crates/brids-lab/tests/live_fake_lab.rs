//! `brids live` end to end against the fake lab: the scripted operator's preset on one
//! sercom robot (a pseudo-terminal) and a TUIO tracker on loopback UDP, the simulator
//! behind them at 20 × real time, the beetle placed through the fake lab's control
//! socket as the rig's table says. The records are those of a simulated run.

use brids_lab::live_run::{self, LiveOptions, LiveOutcome};
use brids_lab::overrides::Override;
use brids_lab::preset::{self, Preset};
use brids_lab::record::{self, EpisodeResult};
use brids_lab::run::{self, CheckpointMode, RunOptions};
use brids_lab::seeds;
use brids_lab::stats::wilson;
use brids_lab::stop::StopSignal;
use brids_live::fake_lab::firmware::Action;
use brids_live::fake_lab::{Ended, FakeLab, FakeLabOptions, Summary};
use brids_live::rig::TableHand;
use brids_live::table::{self, TableRequest};
use std::path::Path;
use std::sync::Arc;
use std::sync::atomic::AtomicBool;
use std::time::Duration;

const RUN_SEED: u64 = 5;

fn operator_preset(sets: &[&str]) -> Preset {
    load_preset("operator", sets)
}

fn load_preset(id: &str, sets: &[&str]) -> Preset {
    let root = preset::repo_root();
    let sets: Vec<Override> = sets.iter().map(|s| Override::parse(s).unwrap()).collect();
    preset::load(&preset::find_preset(id, &root).unwrap(), &sets, &root).unwrap()
}

/// A rig with `p`'s number of robots (sercom, markers 1, 2, …) for the fake lab in
/// `dir`, at `scale` × real time.
fn rig(dir: &Path, p: &Preset, scale: f64) -> std::path::PathBuf {
    let arena = std::path::Path::new(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../configs/arena_v1.toml"
    ))
    .to_path_buf();
    let robots: String = (1..=p.file.learner.robots)
        .map(|k| {
            format!(
                "[[robot]]\nid = {k}\ndriver = \"sercom\"\nport = \"/dev/null\"\nmarker_id = {k}\n"
            )
        })
        .collect();
    let text = format!(
        r#"arena = {arena:?}
control_rate_hz = 10.0
time_scale = {scale:?}
{robots}[beetle]
marker_id = 0
[tracker]
source = "tuio_udp"
listen = "127.0.0.1:0"
calibration = {{ scale_x = 120.0, scale_y = 90.0, flip_y = true }}
[timeouts]
reply_ms = 300
link_silent_ms = 1500
tracking_stale_ms = 500
[safety]
max_speed_steps_s = 1000
min_beetle_distance_cm = 5.0
platform_margin_cm = 5.0
max_commands_per_s = 20.0
"#
    );
    let path = dir.join("rig.toml");
    std::fs::write(&path, text).unwrap();
    path
}

/// What one live run against a fake lab left.
struct LiveRun {
    out: std::path::PathBuf,
    lab: FakeLab,
    summary: Summary,
}

/// `brids live` of `p` (run seed `run_seed`, one replication) in `tmp` against a fake
/// lab at `scale` × real time holding that replication's beetles: every episode, or
/// (`pause_after`) that many, as `--episodes N` does.
fn live_against_fake_lab(tmp: &Path, p: &Preset, run_seed: u64, scale: f64) -> LiveRun {
    live_against_fake_lab_for(tmp, p, run_seed, scale, None)
}

fn live_against_fake_lab_for(
    tmp: &Path,
    p: &Preset,
    run_seed: u64,
    scale: f64,
    pause_after: Option<usize>,
) -> LiveRun {
    let options = FakeLabOptions {
        // The beetles of the live run's replication, as the simulator would draw them.
        seed: seeds::beetle_seed(run_seed, 0),
        beetles: p.file.experiment.beetles,
        sim: p.sim.validate(p.id()).unwrap(),
        ..FakeLabOptions::default()
    };
    let mut lab = FakeLab::open(&rig(tmp, p, scale), options).unwrap();
    let live_rig = tmp.join("live.toml");
    lab.write_rig(&live_rig).unwrap();
    let TableHand::FakeLab { control } = lab.rig_file().table.clone() else {
        panic!("no fake lab table")
    };
    let stop = Arc::new(AtomicBool::new(false));
    let flag = stop.clone();
    let thread = std::thread::spawn(move || {
        let s = lab.run(&flag, Some(Duration::from_secs(3600))).unwrap();
        (lab, s)
    });
    let out = tmp.join("run");
    let opts = LiveOptions {
        rig: Some(live_rig),
        run_seed,
        episodes: pause_after,
        command: format!("brids live {} (test)", p.id()),
        console: None,
        placement: None,
        interrupt: Arc::new(AtomicBool::new(false)),
        stop: StopSignal::new(),
        halt: brids_live::halt::HaltHandle::new(),
        accept_changed_inputs: false,
        camera: None,
        motion_check: true,
    };
    let done = live_run::start(p, &out, opts);
    table::request(
        control.parse().unwrap(),
        &TableRequest::Shutdown {},
        Duration::from_secs(5),
    )
    .unwrap();
    let (lab, summary) = thread.join().unwrap();
    let done = done.unwrap();
    match pause_after {
        None => assert!(matches!(done, LiveOutcome::Complete(_)), "{done:?}"),
        Some(_) => assert!(matches!(done, LiveOutcome::Paused { .. }), "{done:?}"),
    }
    assert_eq!(summary.ended, Ended::Shutdown);
    LiveRun { out, lab, summary }
}

#[test]
fn a_live_run_against_the_fake_lab_gives_the_records_of_a_simulated_run() {
    let tmp = tempfile::tempdir().unwrap();
    let p = operator_preset(&[
        "experiment.episodes=3",
        "sim.episode.max_iterations=3",
        "sim.timing.spray_s=2.0",
    ]);
    let LiveRun { out, lab, summary } = live_against_fake_lab(tmp.path(), &p, RUN_SEED, 20.0);
    let rows = record::read_episodes_csv(&out.join("episodes.csv")).unwrap();
    assert_eq!(rows.len(), 3);
    for r in &rows {
        assert!(r.iterations >= 1 && r.iterations <= 3, "{r:?}");
    }
    for f in ["summary.json", "report.md", "run.json", "live.jsonl"] {
        assert!(out.join(f).is_file(), "{f}");
    }
    // The fake lab placed each episode's beetle for that episode's seed: the beetle
    // order and episode seeds of the preset's replication 0.
    let rep = seeds::replication_seed(RUN_SEED, p.id(), 0);
    let placed: Vec<_> = lab
        .lab()
        .placements()
        .iter()
        .map(|x| (x.beetle as usize, x.seed))
        .collect();
    let expected: Vec<_> = (0..3)
        .map(|e| (p.beetle_of_episode[e], seeds::episode_seed(rep, e)))
        .collect();
    assert_eq!(placed, expected);
    // The robot was driven and sprayed: wheel commands and pump switches reached it.
    let events = lab.lab().events();
    assert!(events.len() > 10, "{events:?}");
    assert!(
        summary.commands > 10 && summary.tracker.captured > 100,
        "{summary:?}"
    );
}

/// `B+hold`, the bandit that may park its second robot for an episode, through the live
/// loop with two sercom robots: its records, its saved state, and in the episodes it
/// held, a second robot whose pump stayed off.
#[test]
fn the_bandit_with_hold_runs_two_robots_through_the_live_loop() {
    let tmp = tempfile::tempdir().unwrap();
    let p = load_preset(
        "B+hold",
        &[
            "experiment.episodes=5",
            "sim.episode.max_iterations=3",
            "sim.timing.spray_s=2.0",
        ],
    );
    // Paused after 4 of 5 episodes, so the learner's checkpoint is still there.
    let LiveRun { out, lab, .. } =
        live_against_fake_lab_for(tmp.path(), &p, RUN_SEED, 20.0, Some(4));
    let checkpoint = run::checkpoint_dir(&out, "B+hold", 0);
    let rows = record::read_episodes_csv(&checkpoint.join("episodes.csv")).unwrap();
    assert_eq!(rows.len(), 4);
    let state = checkpoint.join("bandit.json");
    let text = std::fs::read_to_string(&state).unwrap_or_else(|e| panic!("{state:?}: {e}"));
    let v: serde_json::Value = serde_json::from_str(&text).unwrap();
    assert_eq!(v["episodes_completed"], 4, "{text}");
    // [[episodes, successes] acting, [episodes, successes] holding]
    let modes = &v["episode_modes"];
    let (acted, held) = (modes[0][0].as_f64().unwrap(), modes[1][0].as_f64().unwrap());
    assert_eq!(acted + held, 4.0, "{modes}");
    // Each pump switched on, by robot: a holding robot sprays nothing in its episode.
    let mut sprays = [0usize; 2];
    for e in lab.lab().events() {
        if e.action == Action::Pump(true) {
            sprays[e.robot] += 1;
        }
    }
    println!("pump-on commands per robot {sprays:?}; episodes acted {acted}, held {held}");
    assert!(sprays[0] >= 4, "robot 0 sprays every iteration: {sprays:?}");
    if held > 0.0 {
        assert!(
            sprays[1] < sprays[0],
            "{sprays:?} with {held} held episodes"
        );
    }
    if acted > 0.0 {
        assert!(sprays[1] > 0, "{sprays:?} with {acted} acting episodes");
    }
}

/// `B+park` with its second robot holding in every episode (`bandit.hold=always`, so the
/// outcome does not hang on the learner's draw), through `brids live`'s loop against the
/// fake lab: the second robot is driven (to its parking spot) but never switches its
/// pump on; the first sprays every iteration.
#[test]
fn the_bandit_with_parking_drives_its_holder_without_spraying_through_the_live_loop() {
    let tmp = tempfile::tempdir().unwrap();
    let p = load_preset(
        "B+park",
        &[
            "experiment.episodes=2",
            "bandit.hold=always",
            "sim.episode.max_iterations=3",
            "sim.timing.spray_s=2.0",
        ],
    );
    let LiveRun { out, lab, .. } = live_against_fake_lab(tmp.path(), &p, RUN_SEED, 20.0);
    let rows = record::read_episodes_csv(&out.join("episodes.csv")).unwrap();
    assert_eq!(rows.len(), 2);
    let (mut sprays, mut moves) = ([0usize; 2], [0usize; 2]);
    for e in lab.lab().events() {
        match e.action {
            Action::Pump(true) => sprays[e.robot] += 1,
            Action::Speeds { left, right } if left != 0 || right != 0 => moves[e.robot] += 1,
            _ => {}
        }
    }
    println!("pump-on commands {sprays:?}, moving wheel commands {moves:?}");
    assert!(sprays[0] >= 2, "robot 0 sprays every iteration: {sprays:?}");
    assert_eq!(sprays[1], 0, "the parked robot never sprays: {sprays:?}");
    assert!(moves[1] > 0, "the holder drove to its spot: {moves:?}");
}

/// Successes among the episodes in `dir`'s episodes.csv, and how many there are.
fn successes(dir: &Path) -> (u64, u64) {
    let rows = record::read_episodes_csv(&dir.join("episodes.csv")).unwrap();
    let ok = rows
        .iter()
        .filter(|r| r.result == EpisodeResult::Success)
        .count();
    (ok as u64, rows.len() as u64)
}

fn env_or<T: std::str::FromStr>(name: &str, default: T) -> T {
    std::env::var(name)
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(default)
}

/// The measurement issue 11 asks for (minutes long, so run by hand; docs/LIVE.md has
/// the figures): the scripted operator's success rate through the live loop against
/// the fake lab, beside the simulator's on the very same episodes (run seeds, beetles,
/// episode seeds), each with its 95 % Wilson interval. The two intervals must overlap.
///
/// `BRIDS_FAKE_LAB_RUNS` runs (run seeds 1..=R, default 4) × `BRIDS_FAKE_LAB_EPISODES`
/// episodes (default 10) at `BRIDS_FAKE_LAB_SCALE` × real time (default 20):
/// `cargo test --release -p brids-lab --test live_fake_lab -- --ignored --nocapture`
#[test]
#[ignore = "minutes long: a measurement, run by hand"]
fn the_operators_success_rate_through_the_live_loop_matches_the_simulators() {
    let runs: u64 = env_or("BRIDS_FAKE_LAB_RUNS", 4);
    let episodes: usize = env_or("BRIDS_FAKE_LAB_EPISODES", 10);
    let scale: f64 = env_or("BRIDS_FAKE_LAB_SCALE", 20.0);
    let p = operator_preset(&[&format!("experiment.episodes={episodes}")]);
    let (mut live, mut sim, mut aborts) = ((0, 0), (0, 0), 0);
    let started = std::time::Instant::now();
    for run_seed in 1..=runs {
        let tmp = tempfile::tempdir().unwrap();
        let run = live_against_fake_lab(tmp.path(), &p, run_seed, scale);
        let (ok, n) = successes(&run.out);
        let aborted = brids_lab::aborted::read(&run.out).map_or(0, |a| a.len());
        aborts += aborted;
        let sim_out = tmp.path().join("sim");
        let opts = RunOptions {
            seeds: Some(1),
            run_seed,
            threads: 1,
            checkpoint: CheckpointMode::Replication,
            stop_after_episodes: None,
            command: "brids run operator (test)".into(),
            progress: None,
            comparisons: Some(Vec::new()),
            stop: None,
        };
        run::run(std::slice::from_ref(&p), &sim_out, &opts).unwrap();
        let (sok, sn) = successes(&sim_out);
        println!(
            "run seed {run_seed}: live {ok}/{n} ({aborted} aborted and run again), \
             simulator {sok}/{sn}, {} commands, {} frames",
            run.summary.commands, run.summary.tracker.captured
        );
        live = (live.0 + ok, live.1 + n);
        sim = (sim.0 + sok, sim.1 + sn);
    }
    let (li, si) = (
        wilson(live.0, live.1).unwrap(),
        wilson(sim.0, sim.1).unwrap(),
    );
    println!(
        "live {}/{} = {:.1} % [{:.1}, {:.1}]; simulator {}/{} = {:.1} % [{:.1}, {:.1}]; \
         {} episodes each at {scale} x real time ({aborts} live episodes aborted and run \
         again), {:.0} s wall",
        live.0,
        live.1,
        100.0 * live.0 as f64 / live.1 as f64,
        100.0 * li.low,
        100.0 * li.high,
        sim.0,
        sim.1,
        100.0 * sim.0 as f64 / sim.1 as f64,
        100.0 * si.low,
        100.0 * si.high,
        live.1,
        started.elapsed().as_secs_f64()
    );
    assert!(
        li.low <= si.high && si.low <= li.high,
        "the intervals do not overlap"
    );
}

/// Fitting from a live log, its data half (issue 20, item 6): a live run against a fake
/// lab whose beetle the model is not told (a follower at 1.5 cm/s, the preset's is 2.0)
/// read back as data. Its episodes are the run's records; each has a trajectory from
/// the live log, in experiment seconds, with the beetle seen and the pump on at times;
/// and the posterior predictive check of the preset's own beetle runs on it, with the
/// same statistics from the simulated copies.
#[test]
fn a_live_run_against_the_fake_lab_is_data_for_the_model() {
    use brids_lab::model::check::{self, CheckOptions, Verdict};
    use brids_lab::model::data::read_data;
    let tmp = tempfile::tempdir().unwrap();
    let sets = [
        "experiment.episodes=3",
        "sim.episode.max_iterations=3",
        "sim.timing.spray_s=2.0",
    ];
    let hidden: Vec<&str> = sets
        .iter()
        .copied()
        .chain(["sim.beetle.follow_speed_cm_s=1.5"])
        .collect();
    let LiveRun { out, .. } =
        live_against_fake_lab(tmp.path(), &operator_preset(&hidden), RUN_SEED, 20.0);
    let ds = read_data(&out, None).unwrap();
    assert!(!ds.imported, "brids' own run");
    let records = record::read_episodes_csv(&out.join("episodes.csv")).unwrap();
    let from_records: Vec<_> = records
        .iter()
        .map(brids_lab::model::EpisodeObs::from_record)
        .collect();
    assert_eq!(ds.episodes, from_records);
    assert_eq!(ds.trajectories.len(), 3);
    for (t, r) in ds.trajectories.iter().zip(&records) {
        assert_eq!((t.experiment.as_str(), t.episode), ("operator", r.episode));
        let times: Vec<f64> = t.samples.iter().map(|s| s.t_s).collect();
        assert!(times.windows(2).all(|w| w[0] < w[1]), "{times:?}");
        // Cut at the record's lap time, and spanning most of it (experiment seconds:
        // the log's wall seconds times 20).
        let last = *times.last().unwrap();
        assert!(
            last <= r.lap_time_s + 1e-6 && last > 0.5 * r.lap_time_s,
            "{last} of {r:?}"
        );
        let seen = t.samples.iter().filter(|s| s.beetle.is_some()).count();
        assert!(seen * 2 > t.samples.len(), "{seen} of {}", t.samples.len());
        assert!(t.samples.iter().any(|s| s.pumps_on[0]), "the pump went on");
    }
    let opts = CheckOptions {
        sims: 3,
        seed: 1,
        beetle: None,
        set: sets.iter().map(|s| Override::parse(s).unwrap()).collect(),
        root: preset::repo_root(),
        threads: 1,
    };
    let report = check::run_check(std::slice::from_ref(&ds), &opts, None).unwrap();
    let row = |name: &str| report.stats.iter().find(|c| c.name == name);
    for name in [
        "success/operator",
        "speed_cm_s/operator (mean)",
        "odor_distance_cm/operator (W1)",
        "hidden/operator",
    ] {
        let c = row(name).unwrap_or_else(|| panic!("no {name} in {:?}", report.stats));
        assert_ne!(c.verdict, Verdict::NotSimulated, "{name}");
    }
    println!("{}", check::table(&report));
    // And a fit of the hidden follow speed from the same log, end to end (issue 20 item
    // 6; a few generations: that it runs on a live log's outcomes and poses and writes a
    // beetle that `--beetle` takes, not what it recovers from three short episodes).
    use brids_lab::model::{beetle_file, fit, priors, simulate};
    let data = vec![ds];
    let plans = simulate::plan(&data, &mut |_| Ok(operator_preset(&sets))).unwrap();
    let prior = priors::parse_fit_arg("sim.beetle.follow_speed_cm_s").unwrap();
    let mut settings = brids_lab::model::abc::Settings::new(20, 80, 3);
    settings.max_generations = 3;
    let dir = tmp.path().join("fit");
    let result = brids_lab::model::in_pool(1, || {
        fit::fit(&data, plans, vec![prior], &[], settings, &dir, &mut |_| {})
    })
    .unwrap()
    .unwrap();
    let fitted = &result.summary["statistics"];
    for name in [
        "success/operator",
        "speed_cm_s/operator",
        "odor_distance_cm/operator",
    ] {
        assert!(fitted.get(name).is_some(), "{name} not fitted: {fitted}");
    }
    let beetle = beetle_file::beetle_overrides(&dir.join("beetle.toml")).unwrap();
    let speed = beetle
        .iter()
        .find(|o| o.key == "sim.beetle.follow_speed_cm_s")
        .map(|o| o.value.parse::<f64>().unwrap());
    assert_eq!(
        speed,
        Some(result.best[0]),
        "beetle.toml holds the best draw: {beetle:?}"
    );
}

/// What `brids live` of `p` did against a fake lab of LIVE.md's quick start
/// (configs/rig/fake-lab.toml: robot 1 sercom on a pty, robot 2 an e-puck2 over
/// loopback TCP, TUIO, `min_beetle_distance_cm` 8) at `scale` × real time.
struct QuickStart {
    out: std::path::PathBuf,
    /// The runner's answer (three aborts in a row end it with an error).
    done: Result<LiveOutcome, brids_lab::LabError>,
    aborted: Vec<brids_lab::aborted::AbortRecord>,
    episodes: Vec<record::EpisodeRecord>,
}

fn quick_start(tmp: &Path, p: &Preset, run_seed: u64, scale: f64) -> QuickStart {
    let options = FakeLabOptions {
        time_scale: Some(scale),
        seed: seeds::beetle_seed(run_seed, 0),
        beetles: p.file.experiment.beetles,
        sim: p.sim.validate(p.id()).unwrap(),
        ..FakeLabOptions::default()
    };
    let rig = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../configs/rig/fake-lab.toml");
    let mut lab = FakeLab::open(&rig, options).unwrap();
    let live_rig = tmp.join("live.toml");
    lab.write_rig(&live_rig).unwrap();
    let TableHand::FakeLab { control } = lab.rig_file().table.clone() else {
        panic!("no fake lab table")
    };
    let stop = Arc::new(AtomicBool::new(false));
    let flag = stop.clone();
    let thread = std::thread::spawn(move || lab.run(&flag, Some(Duration::from_secs(7200))));
    let out = tmp.join("run");
    let opts = LiveOptions {
        rig: Some(live_rig),
        run_seed,
        episodes: None,
        command: format!("brids live {} (test)", p.id()),
        console: None,
        placement: None,
        interrupt: Arc::new(AtomicBool::new(false)),
        stop: StopSignal::new(),
        halt: brids_live::halt::HaltHandle::new(),
        accept_changed_inputs: false,
        camera: None,
        motion_check: true,
    };
    let done = live_run::start(p, &out, opts);
    table::request(
        control.parse().unwrap(),
        &TableRequest::Shutdown {},
        Duration::from_secs(5),
    )
    .unwrap();
    thread.join().unwrap().unwrap();
    let episodes = record::read_episodes_csv(&out.join("episodes.csv")).unwrap_or_default();
    let aborted = brids_lab::aborted::read(&out).unwrap();
    if let Ok(d) = std::env::var("BRIDS_DIAG_DIR") {
        let _ = std::fs::create_dir_all(&d);
        for f in ["live.jsonl", "episodes.csv", "aborted.csv"] {
            let _ = std::fs::copy(out.join(f), Path::new(&d).join(f));
        }
    }
    QuickStart {
        out,
        done,
        aborted,
        episodes,
    }
}

/// Each `too_close_to_beetle` stop in a live log, with the wall time the host loop
/// lost before it: from the last period whose poses it logged to the stop, s.
fn too_close_stops(live_log: &Path) -> Vec<(f64, f64)> {
    let text = std::fs::read_to_string(live_log).unwrap();
    let mut last_pose_s = f64::NAN;
    let mut out = Vec::new();
    for line in text.lines() {
        let v: serde_json::Value = serde_json::from_str(line).unwrap();
        let t_s = v["t_s"].as_f64().unwrap_or(f64::NAN);
        match v["kind"].as_str() {
            Some("pose") => last_pose_s = t_s,
            Some("stop") if v["reason"]["rule"] == "too_close_to_beetle" => {
                out.push((t_s, t_s - last_pose_s));
            }
            _ => {}
        }
    }
    out
}

/// LIVE.md's quick start, two robots, B, at its time scale (20): issue 27's symptoms
/// were an episode "ended" 4 ms in on the last episode's beetle pose
/// (`restricted_zone`, 1 iteration, lap 0.021 s), a second `too_close_to_beetle` 11 ms
/// into the retry of an aborted episode, and three aborts in a row ending the run;
/// then robots whose move the simulator refused (into the other robot, into a corner)
/// while a following beetle walked into them. Now the run completes its three
/// episodes, every one a real one (its first iteration whole), and robots keep clear
/// of the beetle (`travel::Travel::keep_clear`, docs/LIVE.md, "Keeping clear of the
/// beetle"): at most one `too_close_to_beetle` stop (retried), not counting those
/// after the host loop stalled. With the way out held (hysteresis) 30 of 30
/// episodes ran without one, but a CI-test run later had one at 7.4 cm: about 1 in 36
/// episodes (docs/LIVE.md), so one in three episodes is allowed and two are not. On a
/// loaded machine a period can come 100 ms wall late (2 experiment s at 20 ×, 16 cm
/// at cruise), which no rule of the loop's can cover: a stop counts as after a stall
/// when the loop lost at least 0.4 experiment s (the 4 cm between the keep distance
/// and the limit at 8 + 2 cm/s) just before it. `BRIDS_DIAG_DIR=DIR` keeps the live
/// log.
#[test]
fn the_two_robot_quick_start_completes_with_no_robot_too_close_to_the_beetle() {
    let tmp = tempfile::tempdir().unwrap();
    let p = load_preset("B", &["experiment.episodes=3"]);
    let scale = 20.0;
    let q = quick_start(tmp.path(), &p, 1, scale);
    for a in &q.aborted {
        println!(
            "aborted: episode {} at {:.3} s: {:?} {}",
            a.episode, a.time_s, a.reason, a.detail
        );
    }
    for e in &q.episodes {
        println!(
            "episode {}: {:?} after {} iterations, lap {:.3} s",
            e.episode, e.reason, e.iterations, e.lap_time_s
        );
    }
    let stops = too_close_stops(&q.out.join("live.jsonl"));
    for (t_s, lost_s) in &stops {
        println!("too close at {t_s:.3} s, after the loop lost {lost_s:.3} s wall");
    }
    let unstalled = stops.iter().filter(|(_, lost_s)| lost_s * scale < 0.4);
    assert!(unstalled.count() <= 1, "{stops:?}");
    match &q.done {
        Ok(LiveOutcome::Complete(_)) => assert_eq!(q.episodes.len(), 3, "{:?}", q.out),
        Ok(other) => panic!("{other:?}"),
        Err(e) => panic!("{e}"),
    }
    let spray_s = p.sim.validate(p.id()).unwrap().timing.spray_s;
    for e in &q.episodes {
        assert!(
            e.lap_time_s >= spray_s,
            "an episode shorter than one iteration: {e:?}"
        );
    }
    for a in &q.aborted {
        assert!(
            a.time_s >= 1.0,
            "an abort judged at the retry's start: {a:?}"
        );
        assert_ne!(
            a.reason,
            brids_live::abort::AbortKind::StaleTracking,
            "{a:?}"
        );
    }
    // The motion check ran before the first episode, once, and passed.
    let log = std::fs::read_to_string(q.out.join("live.jsonl")).unwrap();
    let checks: Vec<&str> = (log.lines())
        .filter(|l| l.contains(r#""kind":"motion_check""#))
        .collect();
    assert_eq!(checks.len(), 1, "{checks:?}");
    assert!(checks[0].contains(r#""findings":[]"#), "{}", checks[0]);
    let first_decision = log.find(r#""kind":"decision""#).unwrap();
    assert!(log.find(r#""kind":"motion_check""#).unwrap() < first_decision);
}
