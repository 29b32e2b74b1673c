//! The whole loop without hardware, through the camera: `brids fake-lab --camera`
//! draws its simulated table with the synthetic camera and serves the frames over
//! loopback TCP; `brids live II` tracks them in process (AprilTag robots, the
//! marker-less beetle), learns, and commands the fake lab's robot (the `camera`
//! feature: `cargo test --all-features`).
#![cfg(feature = "camera")]

mod support;

use std::io::BufRead;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

fn configs() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../configs")
}

/// The fake lab with its camera (`view`: more options, e.g. a tilt and a lens), its rig
/// written to `rig`; it ends when the test drops its stdin (or after 120 s). Returns
/// what it printed up to "rig written", and a thread returning the rest of its output.
fn fake_lab(rig: &Path, view: &[&str]) -> (Child, String, JoinHandle<String>) {
    let mut c = Command::new(env!("CARGO_BIN_EXE_brids"));
    c.args(["fake-lab", "--rig"])
        .arg(configs().join("rig/fake-lab-operator.toml"))
        .arg("--write-rig")
        .arg(rig)
        .args(["--time-scale", "10", "--camera", "--camera-size", "640x480"])
        .args(["--conditions", "clean", "--duration-s", "120"])
        .args(view)
        .arg("--until-stdin-closes");
    let (child, seen, reader) = support::start_fake_lab(c);
    assert!(
        seen.contains("tracker Camera to frames served at tcp://127.0.0.1:"),
        "{seen}"
    );
    let rest = std::thread::spawn(move || {
        reader
            .lines()
            .map_while(Result::ok)
            .collect::<Vec<_>>()
            .join("\n")
    });
    (child, seen, rest)
}

/// Waits for `child` at most `limit`, killing it after.
fn wait(child: &mut Child, limit: Duration) -> Option<std::process::ExitStatus> {
    let end = Instant::now() + limit;
    loop {
        if let Some(s) = child.try_wait().unwrap() {
            return Some(s);
        }
        if Instant::now() >= end {
            let _ = child.kill();
            let _ = child.wait();
            return None;
        }
        std::thread::sleep(Duration::from_millis(50));
    }
}

#[test]
fn live_learns_and_commands_through_the_fake_labs_camera() {
    let dir = tempfile::tempdir().unwrap();
    let rig = dir.path().join("rig.toml");
    let (lab, seen, lab_out) = fake_lab(&rig, &[]);
    // Calibrated from the grid of tags (a homography alone: no lens).
    assert!(
        seen.contains("camera calibrated: homography from 30 of 30 grid tags"),
        "{seen}"
    );
    let written = std::fs::read_to_string(&rig).unwrap();
    assert!(!written.contains("distortion"), "{written}");
    learn_through(dir.path(), lab, lab_out);
}

/// As above with the camera tilted and behind a barrel lens: the rig the fake lab
/// writes is calibrated from its grid frame (homography and lens), and II tracks the
/// robot and the beetle through it.
#[test]
fn live_learns_through_a_tilted_camera_with_a_lens() {
    let dir = tempfile::tempdir().unwrap();
    let rig = dir.path().join("rig.toml");
    let view = ["--camera-tilt", "0.04", "--camera-distortion", "-0.1,0.01"];
    let (lab, seen, lab_out) = fake_lab(&rig, &view);
    assert!(
        seen.contains("camera calibrated: lens and homography from "),
        "{seen}"
    );
    let r = brids_live::rig::Rig::from_file(&rig).unwrap();
    let lens = r.file.tracker.calibration.distortion.expect("a lens");
    assert!((lens.k1 + 0.1).abs() < 0.02, "{lens:?}");
    for f in ["rig.background.grid.png", "rig.background.grid.csv"] {
        assert!(dir.path().join(f).is_file(), "{f}");
    }
    learn_through(dir.path(), lab, lab_out);
}

/// Runs II for 2 episodes against the fake lab whose rig is `dir/rig.toml`, then stops
/// the lab, and checks the robot moved as tracked and commanded, the beetle was
/// tracked, and the frames came from the camera.
fn learn_through(dir: &Path, mut lab: Child, lab_out: JoinHandle<String>) {
    let rig = dir.join("rig.toml");
    let written = std::fs::read_to_string(&rig).unwrap();
    assert!(written.contains("source = \"camera\""), "{written}");
    assert!(dir.join("rig.background.png").is_file());
    let out = dir.join("run");
    let mut live = Command::new(env!("CARGO_BIN_EXE_brids"))
        .args(["live", "II", "--plain", "--rig"])
        .arg(&rig)
        .arg("--out")
        .arg(&out)
        .args(["--set", "experiment.episodes=2"])
        .args(["--set", "sim.episode.max_iterations=2"])
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let status = wait(&mut live, Duration::from_secs(90));
    let mut stderr = String::new();
    std::io::Read::read_to_string(&mut live.stderr.take().unwrap(), &mut stderr).unwrap();
    drop(lab.stdin.take());
    let lab_status = wait(&mut lab, Duration::from_secs(10));
    let lab_text = lab_out.join().unwrap();
    assert!(status.is_some_and(|s| s.success()), "{status:?}: {stderr}");
    assert!(lab_status.is_some_and(|s| s.success()), "{lab_text}");

    let episodes = std::fs::read_to_string(out.join("episodes.csv")).unwrap();
    assert_eq!(episodes.lines().count(), 1 + 2, "{episodes}");
    let record = std::fs::read_to_string(out.join("live.json")).unwrap();
    assert!(record.contains("\"tracker\": \"camera\""), "{record}");

    // The robot (marker 1) moved as the camera saw it, and was commanded to.
    let log = std::fs::read_to_string(out.join("live.jsonl")).unwrap();
    let lines: Vec<serde_json::Value> = log
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    let robot: Vec<(f64, f64)> = lines
        .iter()
        .filter(|v| v["kind"] == "pose" && v["marker_id"] == 1)
        .map(|v| (v["x_cm"].as_f64().unwrap(), v["y_cm"].as_f64().unwrap()))
        .collect();
    let (x0, y0) = robot[0];
    let farthest = robot
        .iter()
        .map(|(x, y)| (x - x0).hypot(y - y0))
        .fold(0.0, f64::max);
    assert!(farthest > 3.0, "the robot moved {farthest} cm");
    let speeds = lines
        .iter()
        .filter(|v| v["kind"] == "command" && v["command"].as_str().unwrap().starts_with("speeds"))
        .count();
    assert!(speeds > 10, "{speeds} speed commands");
    // The beetle was tracked too (the marker-less detector, reported as marker 0).
    assert!(
        lines
            .iter()
            .any(|v| v["kind"] == "pose" && v["marker_id"] == 0)
    );

    // The frames came from the camera: drawn and sent by the fake lab.
    let camera = lab_text
        .lines()
        .find(|l| l.starts_with("camera: "))
        .unwrap_or_else(|| panic!("{lab_text}"));
    let sent: u64 = camera
        .split(", ")
        .nth(1)
        .and_then(|s| s.strip_suffix(" sent"))
        .and_then(|n| n.parse().ok())
        .unwrap_or_else(|| panic!("{camera}"));
    assert!(sent > 20, "{camera}");
}

/// A tilt or lens out of range, or a lens pushing the platform out of the frame, is a
/// usage error (exit 2) naming the option, before anything is opened.
#[test]
fn a_view_out_of_range_is_refused_naming_the_option() {
    let dir = tempfile::tempdir().unwrap();
    for (view, want) in [
        (
            ["--camera-tilt", "0.2"],
            "--camera-tilt: tilt = 0.2: must be 0 to 0.15",
        ),
        (
            ["--camera-tilt", "-0.1"],
            "--camera-tilt: tilt = -0.1: must be 0 to 0.15",
        ),
        (
            ["--camera-distortion", "-0.3"],
            "--camera-distortion: k1 = -0.3: must be",
        ),
        (
            ["--camera-distortion", "0.1,x"],
            "--camera-distortion \"0.1,x\": expected k1 or k1,k2",
        ),
        (
            ["--camera-distortion", "0.25"],
            "falls outside the frame (less pincushion",
        ),
        (
            ["--camera-distortion", "-0.25,-0.1"],
            "--camera-distortion: k1, k2 = -0.25, -0.1: the lens folds over",
        ),
    ] {
        let out = Command::new(env!("CARGO_BIN_EXE_brids"))
            .args(["fake-lab", "--rig"])
            .arg(configs().join("rig/fake-lab-operator.toml"))
            .arg("--write-rig")
            .arg(dir.path().join("rig.toml"))
            .args(["--camera", "--camera-size", "640x480", "--duration-s", "1"])
            .args(view)
            .stdin(Stdio::null())
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{view:?}: {err}");
        assert!(err.contains(want), "{view:?}: {err}");
    }
    assert!(!dir.path().join("rig.toml").exists());
}
