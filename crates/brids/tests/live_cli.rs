//! `brids live` as a process against `brids fake-lab` (all traffic on pseudo-terminals
//! and 127.0.0.1): a few episodes of the scripted operator at 25 × real time, killed
//! with SIGKILL in the middle of an episode, then `--resume` (on a new fake lab, named
//! with `--rig`) to the end: nothing that was saved is lost, and the run directory is a
//! simulated run's. And signals (SIGINT twice 20 ms apart, SIGTERM, SIGHUP) in the
//! middle of an episode of two robots (sercom and e-puck2 Wi-Fi): every robot's last
//! commands are stop and pump off, as the fake lab saw them, and every line of the
//! live log is whole.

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

/// The two-robot fake lab (sercom and Wi-Fi) at 25 × real time; the thread reading
/// its output hands back every line it printed once it ended.
fn fake_lab_two(rig: &Path) -> (Child, std::thread::JoinHandle<Vec<String>>) {
    fake_lab_two_with(rig, &[])
}

/// [`fake_lab_two`] with more of `brids fake-lab`'s options.
fn fake_lab_two_with(rig: &Path, more: &[&str]) -> (Child, std::thread::JoinHandle<Vec<String>>) {
    let mut c = Command::new(env!("CARGO_BIN_EXE_brids"));
    c.args(["fake-lab", "--rig"])
        .arg(configs().join("rig/fake-lab.toml"))
        .arg("--write-rig")
        .arg(rig)
        .args([
            "--time-scale",
            "25",
            "--duration-s",
            "120",
            "--until-stdin-closes",
        ])
        .args(more);
    let (child, _, reader) = support::start_fake_lab(c);
    let lines = std::thread::spawn(move || reader.lines().map_while(Result::ok).collect());
    (child, lines)
}

/// Sends `signal` ("INT", "TERM", "HUP") to process `pid`.
fn kill(signal: &str, pid: u32) {
    let ok = Command::new("kill")
        .arg(format!("-{signal}"))
        .arg(pid.to_string())
        .status()
        .unwrap()
        .success();
    assert!(ok, "kill -{signal} {pid}");
}

/// What a signalled `brids live` left behind.
struct Signalled {
    /// Its exit code.
    code: Option<i32>,
    /// What the fake lab said each robot was last told ("robot 1: last commands: ...").
    last: Vec<String>,
    /// The live log.
    log: String,
    /// What it printed on stderr.
    stderr: String,
}

/// `brids live B` on the two-robot fake lab; once the first decision is logged (the
/// robots driving), `signals` are sent `gap` apart.
fn signalled(signals: &[&str], gap: Duration) -> Signalled {
    let dir = tempfile::tempdir().unwrap();
    let rig = dir.path().join("rig.toml");
    let (mut lab, said) = fake_lab_two(&rig);
    let out = dir.path().join("run");
    let (rig_s, out_s) = (rig.display().to_string(), out.display().to_string());
    // Its stderr to a file: a pipe nobody reads would fill and block it.
    let err_path = dir.path().join("stderr.txt");
    let mut host = live(&["B", "--rig", &rig_s, "--out", &out_s])
        .stderr(std::fs::File::create(&err_path).unwrap())
        .spawn()
        .unwrap();
    let log = out.join("live.jsonl");
    let decided =
        || std::fs::read_to_string(&log).is_ok_and(|t| t.contains(r#""kind":"decision""#));
    wait_for(Duration::from_secs(60), decided);
    std::thread::sleep(Duration::from_millis(100));
    for (i, sig) in signals.iter().enumerate() {
        if i > 0 {
            std::thread::sleep(gap);
        }
        kill(sig, host.id());
    }
    wait_for(Duration::from_secs(30), || {
        host.try_wait().unwrap().is_some()
    });
    let code = host.wait().unwrap().code();
    drop(lab.stdin.take());
    wait_for(Duration::from_secs(10), || {
        lab.try_wait().unwrap().is_some()
    });
    let last = (said.join().unwrap().into_iter())
        .filter(|l| l.contains("last commands"))
        .collect();
    Signalled {
        code,
        last,
        log: std::fs::read_to_string(&log).unwrap_or_default(),
        stderr: std::fs::read_to_string(&err_path).unwrap_or_default(),
    }
}

/// Both robots' last commands are stop and pump off (the Wi-Fi robot's packet sets
/// both wheels to 0 with the pump bit off), and the log is whole lines.
fn assert_halted(last: &[String], log: &str) {
    assert_eq!(
        last,
        [
            "robot 1: last commands: Stop, Pump(false)",
            "robot 2: last commands: Speeds { left: 0, right: 0 }, Pump(false)"
        ],
        "what the fake lab saw last"
    );
    for l in log.lines() {
        assert!(
            serde_json::from_str::<serde_json::Value>(l).is_ok(),
            "a torn log line: {l:?}"
        );
    }
}

#[test]
fn sigint_twice_20_ms_apart_halts_every_robot_and_quits() {
    let r = signalled(&["INT", "INT"], Duration::from_millis(20));
    // 130 from the second press (the run may end on the first already: then 1).
    assert!(
        matches!(r.code, Some(130) | Some(1)),
        "exit {:?}: {}",
        r.code,
        r.stderr
    );
    assert_halted(&r.last, &r.log);
    assert!(r.stderr.contains("every robot halted"), "{}", r.stderr);
}

#[test]
fn sigterm_and_sighup_halt_every_robot_and_end_the_run() {
    for sig in ["TERM", "HUP"] {
        let r = signalled(&[sig], Duration::ZERO);
        assert_eq!(r.code, Some(1), "SIG{sig}: {}", r.stderr);
        assert_halted(&r.last, &r.log);
        assert!(
            r.log.contains(r#""rule":"signal""#),
            "SIG{sig}: the stop is logged"
        );
        assert!(
            r.log.contains(r#""kind":"halt""#),
            "SIG{sig}: the halt is logged"
        );
    }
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

#[test]
fn a_robot_with_swapped_wheels_is_refused_before_any_episode_naming_it() {
    let dir = tempfile::tempdir().unwrap();
    let rig = dir.path().join("rig.toml");
    let (mut lab, said) = fake_lab_two_with(&rig, &["--motor-fault", "1,swapped"]);
    let out = dir.path().join("run");
    let (rig_s, out_s) = (rig.display().to_string(), out.display().to_string());
    let host = live(&["B", "--rig", &rig_s, "--out", &out_s])
        .output()
        .unwrap();
    drop(lab.stdin.take());
    wait_for(Duration::from_secs(10), || {
        lab.try_wait().unwrap().is_some()
    });
    let stderr = String::from_utf8_lossy(&host.stderr);
    assert_eq!(host.status.code(), Some(1), "{stderr}");
    assert!(
        stderr.contains("the motion check refused the rig"),
        "{stderr}"
    );
    assert!(stderr.contains("robot 2 turned"), "{stderr}");
    assert!(stderr.contains("wheels are swapped"), "{stderr}");
    assert!(!stderr.contains("robot 1 turned"), "{stderr}");
    // No episode ran; the check's figures are in the live log, and every robot was
    // left with its wheels stopped and its pump off.
    assert!(rows(&out.join("episodes.csv")).is_empty());
    let log = std::fs::read_to_string(out.join("live.jsonl")).unwrap();
    assert!(log.contains(r#""kind":"motion_check""#), "{log}");
    assert!(!log.contains(r#""kind":"decision""#), "{log}");
    let last: Vec<String> = (said.join().unwrap().into_iter())
        .filter(|l| l.contains("last commands"))
        .collect();
    assert_halted(&last, &log);
}
