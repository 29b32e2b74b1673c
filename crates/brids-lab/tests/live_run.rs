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
    let arena = preset::repo_root().join("configs/arena_v1.toml");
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
        accept_changed_inputs: false,
    }
}

#[test]
fn a_live_run_pauses_after_n_episodes_and_resumes_to_the_records_of_a_simulated_run() {
    let tmp = tempfile::tempdir().unwrap();
    let (table, rig) = table_and_rig(tmp.path());
    let out = tmp.path().join("run");
    let p = preset_b();
    let first = live_run::start(&p, &out, options(&table, Some(rig), Some(2), vec![])).unwrap();
    assert!(matches!(first, LiveOutcome::Paused { .. }), "{first:?}");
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
