//! `brids live` as a process against `brids fake-lab` (all traffic on pseudo-terminals
//! and 127.0.0.1): a few episodes of the scripted operator at 25 × real time, killed
//! with SIGKILL in the middle of an episode, then `--resume` (on a new fake lab, named
//! with `--rig`) to the end: nothing that was saved is lost, and the run directory is a
//! simulated run's.

mod support;

use std::io::BufRead;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

fn configs() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../configs")
}

/// The fake lab for the one-robot rig, its rig written to `rig`; it ends when the test
/// drops its stdin (or after 120 s).
fn fake_lab(rig: &Path) -> Child {
    let mut c = Command::new(env!("CARGO_BIN_EXE_brids"));
    c.args(["fake-lab", "--rig"])
        .arg(configs().join("rig/fake-lab-operator.toml"))
        .arg("--write-rig")
        .arg(rig)
        .args([
            "--time-scale",
            "25",
            "--duration-s",
            "120",
            "--until-stdin-closes",
        ]);
    let (child, _, reader) = support::start_fake_lab(c);
    std::thread::spawn(move || for _ in reader.lines() {});
    child
}

fn live(args: &[&str]) -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_brids"));
    c.arg("live")
        .args(args)
        .arg("--plain")
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::piped());
    c
}

fn rows(path: &Path) -> Vec<String> {
    std::fs::read_to_string(path)
        .map(|t| t.lines().skip(1).map(str::to_owned).collect())
        .unwrap_or_default()
}

/// Waits (at most `limit`) until `done` holds.
fn wait_for(limit: Duration, mut done: impl FnMut() -> bool) {
    let end = Instant::now() + limit;
    while !done() {
        assert!(Instant::now() < end, "timed out");
        std::thread::sleep(Duration::from_millis(20));
    }
}

#[test]
fn a_live_run_killed_mid_episode_resumes_with_nothing_saved_lost() {
    let dir = tempfile::tempdir().unwrap();
    let rig = dir.path().join("rig.toml");
    let mut lab = fake_lab(&rig);
    let out = dir.path().join("run");
    let rig_s = rig.display().to_string();
    let out_s = out.display().to_string();
    let mut first = live(&[
        "operator",
        "--rig",
        &rig_s,
        "--out",
        &out_s,
        "--set",
        "experiment.episodes=3",
    ])
    .spawn()
    .unwrap();
    let cp = out.join("checkpoints/operator/r00000/episodes.csv");
    wait_for(Duration::from_secs(60), || !rows(&cp).is_empty());
    // In the middle of episode 2 (an iteration is about 0.4 s of wall time here).
    std::thread::sleep(Duration::from_millis(300));
    first.kill().unwrap();
    first.wait().unwrap();
    let saved = rows(&cp);
    assert!(!saved.is_empty() && saved.len() < 3, "{saved:?}");
    // A new fake lab (the killed host left its pty marked exclusive, which only root
    // could reopen), named on resume with --rig.
    drop(lab.stdin.take());
    wait_for(Duration::from_secs(10), || {
        lab.try_wait().unwrap().is_some()
    });
    let rig2 = dir.path().join("rig2.toml");
    let mut lab = fake_lab(&rig2);
    let rig2_s = rig2.display().to_string();
    let resumed = live(&["--resume", &out_s, "--rig", &rig2_s])
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&resumed.stderr);
    assert!(resumed.status.success(), "{stderr}");
    let all = rows(&out.join("episodes.csv"));
    assert_eq!(all.len(), 3, "{all:?}");
    assert_eq!(
        all[..saved.len()],
        saved[..],
        "the saved episodes are kept as they were"
    );
    for f in ["summary.json", "report.md", "live.jsonl", "live.json"] {
        assert!(out.join(f).is_file(), "{f}");
    }
    drop(lab.stdin.take());
    wait_for(Duration::from_secs(10), || {
        lab.try_wait().unwrap().is_some()
    });
}
