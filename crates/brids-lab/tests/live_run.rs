//! `brids live` end to end in the lab: preset B on two pty robots speaking advanced
//! sercom and a JSON-lines tracker on loopback UDP (a fake table at 20 × real time),
//! through the lab's runner: the run directory of a simulated run, an episode
//! checkpoint after every episode, `--episodes N` then resume, aborted episodes
//! recorded apart and run again.

use brids_lab::live_run::{self, LiveOptions, LiveOutcome};
use brids_lab::overrides::Override;
use brids_lab::preset::{self, Preset};
use brids_lab::record::{self, EpisodeResult};
use brids_lab::stop::StopSignal;
use brids_live::LiveError;
use brids_live::operator::PlainConsole;
use brids_live::placement::Placement;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::Duration;

#[path = "../../brids-live/tests/support/table.rs"]
#[allow(dead_code)]
mod table;
use table::{FakeTable, State};

const SCALE: f64 = 20.0;

fn preset_b() -> Preset {
    let root = preset::repo_root();
    let sets: Vec<Override> = [
        "experiment.episodes=3",
        "sim.episode.max_iterations=2",
        "sim.timing.spray_s=2.0",
    ]
    .iter()
    .map(|s| Override::parse(s).unwrap())
    .collect();
    preset::load(&preset::find_preset("B", &root).unwrap(), &sets, &root).unwrap()
}

fn free_udp_port() -> u16 {
    let s = std::net::UdpSocket::bind("127.0.0.1:0").unwrap();
    s.local_addr().unwrap().port()
}

/// A fake table and a rig file for it in `dir`.
fn table_and_rig(dir: &Path) -> (FakeTable, PathBuf) {
    let port = free_udp_port();
    let table = FakeTable::start(2, format!("127.0.0.1:{port}").parse().unwrap(), SCALE);
    let arena = std::path::Path::new(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../configs/arena_v1.toml"
    ))
    .to_path_buf();
    let mut text = format!(
        "arena = {:?}\ncontrol_rate_hz = 10.0\ntime_scale = {SCALE}\n",
        arena.display().to_string()
    );
    for (k, p) in table.ports.iter().enumerate() {
        text += &format!(
            "[[robot]]\nid = {}\ndriver = \"sercom\"\nport = {p:?}\nmarker_id = {}\n",
            k + 1,
            k + 1
        );
    }
    text += &format!(
        r#"
[beetle]
marker_id = 0
[tracker]
source = "json_udp"
listen = "127.0.0.1:{port}"
calibration = {{ scale_x = 1.0, scale_y = 1.0, offset_x_cm = 0.0, offset_y_cm = 0.0, flip_y = false }}
[timeouts]
reply_ms = 1000
link_silent_ms = 2000
tracking_stale_ms = 300
[safety]
max_speed_steps_s = 1000
min_beetle_distance_cm = 5.0
platform_margin_cm = 5.0
max_commands_per_s = 20.0
"#
    );
    let rig = dir.join("rig.toml");
    std::fs::write(&rig, text).unwrap();
    (table, rig)
}

/// Places the beetle as the table does; on the placements listed in `hide_after`
/// (0-based), hides the beetle from the tracker 100 ms (wall) later.
struct Hand {
    inner: Box<dyn Placement>,
    state: Arc<Mutex<State>>,
    calls: usize,
    hide_on: Vec<usize>,
}

impl Placement for Hand {
    fn place(&mut self, beetle: usize, seed: u64) -> Result<(), LiveError> {
        self.inner.place(beetle, seed)?;
        self.state.lock().unwrap().hide_beetle = false;
        if self.hide_on.contains(&self.calls) {
            let state = self.state.clone();
            std::thread::spawn(move || {
                std::thread::sleep(Duration::from_millis(100));
                state.lock().unwrap().hide_beetle = true;
            });
        }
        self.calls += 1;
        Ok(())
    }
}

fn options(
    table: &FakeTable,
    rig: Option<PathBuf>,
    episodes: Option<usize>,
    hide_on: Vec<usize>,
) -> LiveOptions {
    LiveOptions {
        rig,
        run_seed: 5,
        episodes,
        command: "brids live B (test)".into(),
        console: None,
        placement: Some(Box::new(Hand {
            inner: table.placement(),
            state: table.state.clone(),
            calls: 0,
            hide_on,
        })),
        interrupt: Arc::new(AtomicBool::new(false)),
        stop: StopSignal::new(),
        halt: brids_live::halt::HaltHandle::new(),
        accept_changed_inputs: false,
        camera: None,
        motion_check: true,
    }
}

/// A shared in-memory writer (the plain console's output).
#[derive(Clone, Default)]
struct Shared(Arc<Mutex<Vec<u8>>>);

impl std::io::Write for Shared {
    fn write(&mut self, b: &[u8]) -> std::io::Result<usize> {
        self.0.lock().unwrap().extend_from_slice(b);
        Ok(b.len())
    }
    fn flush(&mut self) -> std::io::Result<()> {
        Ok(())
    }
}

/// A status line's value of `key`.
fn field<'a>(line: &'a str, key: &str) -> Option<&'a str> {
    line.split(' ')
        .find_map(|kv| kv.strip_prefix(key)?.strip_prefix('='))
}

/// Drops consecutive repeats.
fn runs<T: PartialEq>(v: Vec<T>) -> Vec<T> {
    let mut out: Vec<T> = Vec::new();
    for x in v {
        if out.last() != Some(&x) {
            out.push(x);
        }
    }
    out
}

/// The console's learner fields come from the learner: each robot's shown action is
/// the one the live log's decision records say, in the same order; once an iteration
/// has been learnt from, the reward and each robot's Q are numbers.
fn learner_fields_follow_the_decisions(text: &str, log: &Path) {
    let status: Vec<&str> = text.lines().filter(|l| l.contains("kind=status")).collect();
    let log = std::fs::read_to_string(log).unwrap();
    let decisions: Vec<serde_json::Value> = log
        .lines()
        .map(|l| serde_json::from_str::<serde_json::Value>(l).unwrap())
        .filter(|v| v["kind"] == "decision")
        .collect();
    assert!(!decisions.is_empty());
    for (k, id) in ["r1", "r2"].into_iter().enumerate() {
        let shown: Vec<u64> = status
            .iter()
            .filter_map(|l| field(l, &format!("{id}_learner")))
            .filter(|v| *v != "-")
            .map(|v| v.split(',').nth(1).unwrap().parse().unwrap())
            .collect();
        let decided: Vec<u64> = decisions
            .iter()
            .map(|d| d["actions"][k].as_u64().unwrap())
            .collect();
        assert_eq!(runs(shown), runs(decided), "{id}");
        // Q of the chosen action after an update: a number on some status line.
        assert!(
            status
                .iter()
                .filter_map(|l| field(l, &format!("{id}_q")))
                .any(|q| q.parse::<f64>().is_ok_and(f64::is_finite)),
            "{id}"
        );
    }
    // The fuzzy reward ρ lies in [-1, 1] (docs/PAPER.md §6, the output universe); its mean
    // too.
    let rewards: Vec<f64> = status
        .iter()
        .filter_map(|l| field(l, "reward")?.parse().ok())
        .collect();
    assert!(!rewards.is_empty(), "{text}");
    assert!(
        rewards.iter().all(|r| (-1.0..=1.0).contains(r)),
        "{rewards:?}"
    );
}

#[test]
fn a_live_run_pauses_after_n_episodes_and_resumes_to_the_records_of_a_simulated_run() {
    let tmp = tempfile::tempdir().unwrap();
    let (table, rig) = table_and_rig(tmp.path());
    let out = tmp.path().join("run");
    let p = preset_b();
    let mut opts = options(&table, Some(rig), Some(2), vec![]);
    // The plain console, reading no commands.
    let shown = Shared::default();
    let console = PlainConsole::new(std::io::BufReader::new(std::io::empty()), shown.clone());
    opts.console = Some(Box::new(console.unwrap()));
    let first = live_run::start(&p, &out, opts).unwrap();
    assert!(matches!(first, LiveOutcome::Paused { .. }), "{first:?}");
    // The console showed each episode's rates, as the records have them: B's schedules
    // give episode 1 ε = 0.3, α = 0.85 and episode 2 α = 0.85 − 0.008 = 0.842.
    let text = String::from_utf8(shown.0.lock().unwrap().clone()).unwrap();
    assert!(
        text.contains("episode=1/3") && text.contains("episode=2/3"),
        "{text}"
    );
    assert!(
        text.contains("epsilon=0.300") && text.contains("alpha=0.850"),
        "{text}"
    );
    assert!(text.contains("alpha=0.842"), "{text}");
    learner_fields_follow_the_decisions(&text, &out.join("live.jsonl"));
    let saved = record::read_episodes_csv(&out.join("checkpoints/B/r00000/episodes.csv")).unwrap();
    assert_eq!(saved[1].alpha, Some(0.842));
    // Two episodes saved in the checkpoint, with the learner after them.
    let cp = out.join("checkpoints/B/r00000");
    assert_eq!(
        record::read_episodes_csv(&cp.join("episodes.csv"))
            .unwrap()
            .len(),
        2
    );
    assert!(cp.join("learner.json").is_file());
    assert!(out.join("live.json").is_file());
    let log_lines = std::fs::read_to_string(out.join("live.jsonl"))
        .unwrap()
        .lines()
        .count();
    assert!(log_lines > 10, "{log_lines}");
    assert!(!out.join("aborted.csv").exists());
    // Resume: the rig from live.json, the third episode, the reports.
    let done = live_run::resume(&out, options(&table, None, None, vec![])).unwrap();
    let LiveOutcome::Complete(run) = done else {
        panic!("{done:?}")
    };
    assert_eq!(run.summaries.len(), 1);
    let rows = record::read_episodes_csv(&out.join("episodes.csv")).unwrap();
    assert_eq!(rows.len(), 3);
    assert_eq!(
        rows.iter().map(|r| r.episode).collect::<Vec<_>>(),
        [1, 2, 3]
    );
    for r in &rows {
        // At most two iterations each (the override), learner rates recorded.
        assert!(r.iterations <= 2 && r.alpha.is_some() && r.epsilon.is_some());
    }
    for f in ["summary.json", "report.md", "run.json", "checksums.csv"] {
        assert!(out.join(f).is_file(), "{f}");
    }
    assert!(
        !cp.exists(),
        "the finished replication supersedes its checkpoint"
    );
    let later = std::fs::read_to_string(out.join("live.jsonl"))
        .unwrap()
        .lines()
        .count();
    assert!(
        later > log_lines,
        "the live log is appended across invocations"
    );
}

#[test]
fn an_aborted_episode_is_recorded_apart_and_run_again_and_a_signal_stops_the_run() {
    let tmp = tempfile::tempdir().unwrap();
    let (table, rig) = table_and_rig(tmp.path());
    let out = tmp.path().join("run");
    let p = preset_b();
    // The beetle vanishes from the tracker during the first attempt at episode 1.
    let first = live_run::start(&p, &out, options(&table, Some(rig), Some(1), vec![0])).unwrap();
    assert!(matches!(first, LiveOutcome::Paused { .. }), "{first:?}");
    let aborts = brids_lab::aborted::read(&out).unwrap();
    assert_eq!(aborts.len(), 1);
    let a = &aborts[0];
    assert_eq!(
        (a.episode, a.beetle, a.reason),
        (1, 1, brids_live::abort::AbortKind::StaleTracking)
    );
    // Episode 1 ran again and completed: one row, a success or a failure, never aborted.
    let cp = out.join("checkpoints/B/r00000/episodes.csv");
    let rows = record::read_episodes_csv(&cp).unwrap();
    assert_eq!(rows.len(), 1);
    assert!(matches!(
        rows[0].result,
        EpisodeResult::Success | EpisodeResult::Failure
    ));
    // Ctrl-C during episode 2: stopped, recorded as a signal abort, nothing else lost.
    let mut opts = options(&table, None, None, vec![]);
    let interrupt = opts.interrupt.clone();
    let stop = opts.stop.clone();
    opts.placement = Some(Box::new(Signaller {
        inner: opts.placement.take().unwrap(),
        interrupt,
        stop,
    }));
    let err = live_run::resume(&out, opts).unwrap_err();
    assert!(
        matches!(err, brids_lab::LabError::Interrupted { .. }),
        "{err}"
    );
    let aborts = brids_lab::aborted::read(&out).unwrap();
    assert_eq!(aborts.len(), 2);
    assert_eq!(
        (aborts[1].episode, aborts[1].reason),
        (2, brids_live::abort::AbortKind::Signal)
    );
    assert_eq!(record::read_episodes_csv(&cp).unwrap(), rows);
    // Resume to the end: three completed episodes; the report lists the two aborts.
    let done = live_run::resume(&out, options(&table, None, None, vec![])).unwrap();
    assert!(matches!(done, LiveOutcome::Complete(_)));
    assert_eq!(
        record::read_episodes_csv(&out.join("episodes.csv"))
            .unwrap()
            .len(),
        3
    );
    let report = std::fs::read_to_string(out.join("report.md")).unwrap();
    assert!(report.contains("2 episode(s) aborted"), "{report}");
    let summary = std::fs::read_to_string(out.join("summary.json")).unwrap();
    assert!(summary.contains("\"aborted\""), "{summary}");
}

/// Raises Ctrl-C 150 ms (wall) after placing the beetle.
struct Signaller {
    inner: Box<dyn Placement>,
    interrupt: Arc<AtomicBool>,
    stop: StopSignal,
}

impl Placement for Signaller {
    fn place(&mut self, beetle: usize, seed: u64) -> Result<(), LiveError> {
        self.inner.place(beetle, seed)?;
        let (interrupt, stop) = (self.interrupt.clone(), self.stop.clone());
        std::thread::spawn(move || {
            std::thread::sleep(Duration::from_millis(150));
            interrupt.store(true, Ordering::SeqCst);
            stop.request();
        });
        Ok(())
    }
}
