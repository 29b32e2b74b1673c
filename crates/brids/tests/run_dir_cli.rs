//! The run directory's guarantees through the binary: exit codes for bad inputs, nothing
//! made before everything is checked, one writer at a time, Ctrl-C.

use std::io::Read;
use std::path::Path;
use std::process::{Child, Command, Output, Stdio};
use std::time::{Duration, Instant};

const ROOT: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../..");

fn cmd(args: &[&str], cwd: &Path) -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_brids"));
    c.args(args).current_dir(cwd).env("BRIDS_ROOT", ROOT);
    c
}

/// `run B --seeds SEEDS --out DIR --quiet --threads 1` and `extra`.
fn run_b<'a>(seeds: &'a str, dir: &'a Path, extra: &[&'a str]) -> Vec<&'a str> {
    let mut v = vec!["run", "B", "--seeds", seeds, "--out", s(dir), "--quiet"];
    v.extend(["--threads", "1"]);
    v.extend(extra);
    v
}

/// Starts the binary in the background, its stderr captured for [`finish`].
fn spawn(args: &[&str], cwd: &Path) -> Child {
    cmd(args, cwd)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap()
}

fn brids(args: &[&str], cwd: &Path) -> Output {
    cmd(args, cwd).output().expect("the binary runs")
}

fn text(b: &[u8]) -> String {
    String::from_utf8_lossy(b).into_owned()
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

#[test]
fn bad_inputs_exit_2_and_leave_no_directory() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("out");
    // Invalid UTF-8 in a preset.
    let bad = tmp.path().join("bad.toml");
    std::fs::write(&bad, b"[experiment]\nid = \"X\xff\"\nepisodes = 3\n").unwrap();
    let o = brids(&["run", s(&bad), "--out", s(&out), "--quiet"], tmp.path());
    assert_eq!(o.status.code(), Some(2), "{}", text(&o.stderr));
    let err = text(&o.stderr);
    assert!(
        err.contains("bad.toml") && err.contains("UTF-8") && err.contains("line 2"),
        "{err}"
    );
    // A FIFO as the arena (it would block a reader forever).
    let fifo = tmp.path().join("arena.fifo");
    let made = Command::new("mkfifo").arg(&fifo).status().unwrap();
    assert!(made.success());
    let fifo_set = format!("sim.arena={}", s(&fifo));
    for set in [
        "sim.arena=/nonexistent/arena.toml",
        "sim.arena=/dev/zero",
        fifo_set.as_str(),
        "learner.expertise.fis=/nonexistent/e.fcl",
    ] {
        let o = brids(
            &[
                "run",
                "B",
                "--seeds",
                "1",
                "--out",
                s(&out),
                "--quiet",
                "--set",
                set,
            ],
            tmp.path(),
        );
        let err = text(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{set}: {err}");
        assert!(
            err.contains("preset B: sim.arena") || err.contains("learner.expertise.fis"),
            "{err}"
        );
        assert!(!out.exists(), "{set} left the run directory");
    }
    // Limits, named.
    for (args, needle) in [
        (
            vec!["--seeds", "1000000000000"],
            "--seeds: 1000000000000 exceeds the limit of 100000",
        ),
        (
            vec!["--threads", "5000"],
            "--threads: 5000 exceeds the limit of 1024",
        ),
        (
            vec!["--set", "experiment.episodes=4294967296"],
            "experiment.episodes: 4294967296 exceeds the limit of 100000",
        ),
        (
            vec!["--set", "experiment.beetles=100000000"],
            "experiment.beetles: 100000000 exceeds the limit of 1000",
        ),
    ] {
        let mut a = vec!["run", "random", "--out", s(&out), "--quiet"];
        a.extend(args);
        let o = brids(&a, tmp.path());
        assert_eq!(o.status.code(), Some(2), "{a:?}");
        assert!(text(&o.stderr).contains(needle), "{}", text(&o.stderr));
        assert!(!out.exists());
    }
}

/// Waits (polling; the test asserts no time) until `path` exists.
fn wait_for(path: &Path, child: &mut Child) {
    let start = Instant::now();
    while !path.exists() {
        assert!(child.try_wait().unwrap().is_none(), "the run ended early");
        assert!(
            start.elapsed() < Duration::from_secs(120),
            "{} never appeared",
            path.display()
        );
        std::thread::sleep(Duration::from_millis(20));
    }
}

fn interrupt(child: &Child) {
    let ok = Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(ok.success());
}

fn finish(mut child: Child) -> (Option<i32>, String) {
    let status = child.wait().unwrap();
    let mut err = String::new();
    child
        .stderr
        .take()
        .unwrap()
        .read_to_string(&mut err)
        .unwrap();
    (status.code(), err)
}

#[test]
fn one_writer_at_a_time_and_ctrl_c_stops_resumably() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("run");
    let args = run_b("60", &dir, &["--checkpoint", "episode"]);
    let mut child = spawn(&args, tmp.path());
    wait_for(&dir.join("replications/B/r00001.csv"), &mut child);
    // While it runs: a second run into the directory and a resume are both refused.
    let o = brids(
        &["run", "random", "--seeds", "1", "--out", s(&dir), "--quiet"],
        tmp.path(),
    );
    assert_eq!(o.status.code(), Some(2), "{}", text(&o.stderr));
    assert!(text(&o.stderr).contains("exists and is not empty"));
    let o = brids(&["resume", s(&dir), "--quiet"], tmp.path());
    assert_eq!(o.status.code(), Some(1), "{}", text(&o.stderr));
    let err = text(&o.stderr);
    assert!(
        err.contains(&format!("pid {}", child.id())) && err.contains("run.lock"),
        "{err}"
    );
    // Ctrl-C: stops at an episode boundary, says how to resume, exit 1.
    interrupt(&child);
    let (code, err) = finish(child);
    assert_eq!(code, Some(1), "{err}");
    assert!(
        err.contains("interrupted") && err.contains(&format!("brids resume {}", s(&dir))),
        "{err}"
    );
    let m = std::fs::read_to_string(dir.join("run.json")).unwrap();
    assert!(m.contains("\"status\": \"running\""));
    // Resumed, it gives the uninterrupted result.
    let o = brids(&["resume", s(&dir), "--quiet"], tmp.path());
    assert_eq!(o.status.code(), Some(0), "{}", text(&o.stderr));
    let full = tmp.path().join("full");
    let o = brids(
        &["run", "B", "--seeds", "60", "--out", s(&full), "--quiet"],
        tmp.path(),
    );
    assert_eq!(o.status.code(), Some(0), "{}", text(&o.stderr));
    let read = |d: &Path| std::fs::read(d.join("episodes.csv")).unwrap();
    assert!(read(&full) == read(&dir), "resumed records differ");
}

#[test]
fn a_second_ctrl_c_stops_at_once() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("run");
    let args = run_b("200", &dir, &[]);
    let mut child = spawn(&args, tmp.path());
    wait_for(&dir.join("replications/B/r00000.csv"), &mut child);
    interrupt(&child);
    interrupt(&child);
    let (code, err) = finish(child);
    // Two presses may be seen as one when the first stop is already complete; either
    // way the process says what happened and the directory resumes.
    match code {
        Some(130) => assert!(err.contains("second interrupt: stopping now"), "{err}"),
        Some(1) => assert!(err.contains("interrupted"), "{err}"),
        other => panic!("exit {other:?}: {err}"),
    }
    let o = brids(
        &["resume", s(&dir), "--quiet", "--threads", "2"],
        tmp.path(),
    );
    assert_eq!(o.status.code(), Some(0), "{}", text(&o.stderr));
}

#[test]
fn two_runs_into_one_directory_never_mix() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("run");
    let start = |eps: &str| spawn(&run_b("20", &dir, &["--set", eps]), tmp.path());
    let a = start("learner.epsilon.start=0.3");
    let b = start("learner.epsilon.start=0.9");
    let (ca, ea) = finish(a);
    let (cb, eb) = finish(b);
    let mut codes = [ca, cb];
    codes.sort();
    assert_eq!(codes, [Some(0), Some(2)], "{ea}\n{eb}");
    let loser = if ca == Some(2) { ea } else { eb };
    assert!(loser.contains("exists and is not empty"), "{loser}");
    // Every episode of the directory is the winner's: its ε start appears alone.
    let csv = std::fs::read_to_string(dir.join("episodes.csv")).unwrap();
    let firsts: std::collections::BTreeSet<&str> = csv
        .lines()
        .filter(|l| l.starts_with("B,") && l.split(',').nth(3) == Some("1"))
        .map(|l| l.rsplit(',').next().unwrap())
        .collect();
    assert_eq!(firsts.len(), 1, "{firsts:?}");
}

#[test]
fn resume_refuses_changed_inputs_unless_accepted() {
    let tmp = tempfile::tempdir().unwrap();
    let fis = tmp.path().join("reward.fcl");
    std::fs::copy(Path::new(ROOT).join("configs/fis/reward.fcl"), &fis).unwrap();
    let dir = tmp.path().join("run");
    let set = format!("learner.reward.fis=\"{}\"", s(&fis));
    let o = brids(
        &[
            "run",
            "B",
            "--seeds",
            "3",
            "--out",
            s(&dir),
            "--quiet",
            "--set",
            &set,
            "--stop-after-episodes",
            "40",
        ],
        tmp.path(),
    );
    assert_eq!(o.status.code(), Some(1), "{}", text(&o.stderr));
    let mut t = std::fs::read_to_string(&fis).unwrap();
    t.push('\n');
    std::fs::write(&fis, t).unwrap();
    let o = brids(&["resume", s(&dir), "--quiet"], tmp.path());
    assert_eq!(o.status.code(), Some(2), "{}", text(&o.stderr));
    let err = text(&o.stderr);
    assert!(
        err.contains(s(&fis)) && err.contains("--accept-changed-inputs"),
        "{err}"
    );
    let o = brids(
        &["resume", s(&dir), "--quiet", "--accept-changed-inputs"],
        tmp.path(),
    );
    assert_eq!(o.status.code(), Some(0), "{}", text(&o.stderr));
    let m = std::fs::read_to_string(dir.join("run.json")).unwrap();
    assert!(
        m.contains("\"accepted_changes\"") && m.contains("--accept-changed-inputs"),
        "{m}"
    );
}
