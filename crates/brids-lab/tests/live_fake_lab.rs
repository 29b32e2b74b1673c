//! `brids live` end to end against the fake lab: the scripted operator's preset on one
//! sercom robot (a pseudo-terminal) and a TUIO tracker on loopback UDP, the simulator
//! behind them at 20 × real time, the beetle placed through the fake lab's control
//! socket as the rig's table says. The records are those of a simulated run.

use brids_lab::live_run::{self, LiveOptions, LiveOutcome};
use brids_lab::overrides::Override;
use brids_lab::preset::{self, Preset};
use brids_lab::record;
use brids_lab::seeds;
use brids_lab::stop::StopSignal;
use brids_live::fake_lab::{Ended, FakeLab, FakeLabOptions};
use brids_live::rig::TableHand;
use brids_live::table::{self, TableRequest};
use brids_live::watch::Unwatched;
use std::path::Path;
use std::sync::Arc;
use std::sync::atomic::AtomicBool;
use std::time::Duration;

const RUN_SEED: u64 = 5;

fn operator_preset() -> Preset {
    let root = preset::repo_root();
    let sets: Vec<Override> = [
        "experiment.episodes=3",
        "sim.episode.max_iterations=3",
        "sim.timing.spray_s=2.0",
    ]
    .iter()
    .map(|s| Override::parse(s).unwrap())
    .collect();
    preset::load(
        &preset::find_preset("operator", &root).unwrap(),
        &sets,
        &root,
    )
    .unwrap()
}

/// A one-robot rig for the fake lab in `dir`.
fn rig(dir: &Path) -> std::path::PathBuf {
    let arena = preset::repo_root().join("configs/arena_v1.toml");
    let text = format!(
        r#"arena = {arena:?}
control_rate_hz = 10.0
time_scale = 20.0
[[robot]]
id = 1
driver = "sercom"
port = "/dev/null"
marker_id = 1
[beetle]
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

#[test]
fn a_live_run_against_the_fake_lab_gives_the_records_of_a_simulated_run() {
    let tmp = tempfile::tempdir().unwrap();
    let p = operator_preset();
    let options = FakeLabOptions {
        // The beetles of the live run's replication, as the simulator would draw them.
        seed: seeds::beetle_seed(RUN_SEED, 0),
        beetles: p.file.experiment.beetles,
        sim: p.sim.validate("operator").unwrap(),
        ..FakeLabOptions::default()
    };
    let mut lab = FakeLab::open(&rig(tmp.path()), options).unwrap();
    let live_rig = tmp.path().join("live.toml");
    lab.write_rig(&live_rig).unwrap();
    let TableHand::FakeLab { control } = lab.rig_file().table.clone() else {
        panic!("no fake lab table")
    };
    let stop = Arc::new(AtomicBool::new(false));
    let flag = stop.clone();
    let thread = std::thread::spawn(move || {
        let s = lab.run(&flag, Some(Duration::from_secs(120))).unwrap();
        (lab, s)
    });

    let out = tmp.path().join("run");
    let opts = LiveOptions {
        rig: Some(live_rig),
        run_seed: RUN_SEED,
        episodes: None,
        command: "brids live operator (test)".into(),
        watcher: Box::new(Unwatched),
        placement: None,
        interrupt: Arc::new(AtomicBool::new(false)),
        stop: StopSignal::new(),
        accept_changed_inputs: false,
    };
    let done = live_run::start(&p, &out, opts);
    table::request(
        control.parse().unwrap(),
        &TableRequest::Shutdown {},
        Duration::from_secs(5),
    )
    .unwrap();
    let (lab, summary) = thread.join().unwrap();
    let done = done.unwrap();
    assert!(matches!(done, LiveOutcome::Complete(_)), "{done:?}");
    assert_eq!(summary.ended, Ended::Shutdown);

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
