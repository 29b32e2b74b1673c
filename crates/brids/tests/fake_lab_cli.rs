//! `brids fake-lab` as a process: it writes a rig `brids live` can load, answers the
//! table's control socket, and stops on a shutdown request, on stdin closing and on
//! SIGTERM, each well before its own duration limit.

use brids_live::rig::{DriverKind, Rig, TableHand};
use brids_live::table::{self, TableReply, TableRequest};
use std::io::{BufRead, BufReader};
use std::net::SocketAddr;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

fn rig() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../configs/rig/fake-lab.toml")
}

/// Starts the fake lab writing its rig to `out`, and waits (at most 20 s) for it to
/// say so; returns the child and its first lines.
fn start(out: &Path, extra: &[&str]) -> (Child, Vec<String>) {
    let mut child = Command::new(env!("CARGO_BIN_EXE_brids"))
        .args(["fake-lab", "--rig"])
        .arg(rig())
        .arg("--write-rig")
        .arg(out)
        .args(["--duration-s", "60", "--time-scale", "5"])
        .args(extra)
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .spawn()
        .unwrap();
    let mut lines = Vec::new();
    let mut reader = BufReader::new(child.stdout.take().unwrap());
    while !lines.iter().any(|l: &String| l.starts_with("rig written")) {
        let mut line = String::new();
        assert!(
            reader.read_line(&mut line).unwrap() > 0,
            "the fake lab ended: {lines:?}"
        );
        lines.push(line.trim_end().to_string());
    }
    // Keep reading its stdout on a thread, so it never blocks on a full pipe.
    std::thread::spawn(move || for _ in reader.lines() {});
    (child, lines)
}

/// Waits (at most 10 s) for the child to end; its exit status.
fn wait(child: &mut Child) -> std::process::ExitStatus {
    let end = Instant::now() + Duration::from_secs(10);
    loop {
        if let Some(status) = child.try_wait().unwrap() {
            return status;
        }
        if Instant::now() > end {
            child.kill().unwrap();
            panic!("the fake lab did not stop");
        }
        std::thread::sleep(Duration::from_millis(20));
    }
}

#[test]
fn the_written_rig_loads_and_a_shutdown_request_stops_the_lab() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("live.toml");
    let (mut child, lines) = start(&out, &["--seed", "3"]);
    assert!(
        lines[0].starts_with("fake lab ready: time scale 5"),
        "{lines:?}"
    );
    let rig = Rig::from_file(&out).unwrap();
    assert_eq!(rig.file.time_scale, 5.0);
    assert_eq!(rig.file.robot[0].driver, DriverKind::Sercom);
    let pty = rig.file.robot[0].port.clone().unwrap();
    assert!(pty.starts_with("/dev/pts/"), "{pty}");
    assert!(Path::new(&pty).exists());
    let wifi: SocketAddr = rig.file.robot[1]
        .address
        .as_deref()
        .unwrap()
        .parse()
        .unwrap();
    assert!(wifi.ip().is_loopback() && wifi.port() != 1000);
    assert_ne!(rig.tracker_listen.port(), 0);
    let TableHand::FakeLab { control } = &rig.file.table else {
        panic!("no fake lab table in {:?}", rig.file.table)
    };
    let control: SocketAddr = control.parse().unwrap();
    let t = Duration::from_secs(5);
    table::place(control, 3, 9, t).unwrap();
    assert_eq!(
        table::request(control, &TableRequest::Shutdown {}, t).unwrap(),
        TableReply::Stopping {}
    );
    assert!(wait(&mut child).success());
}

#[test]
fn closing_stdin_or_sigterm_stops_the_lab() {
    let dir = tempfile::tempdir().unwrap();
    let (mut child, _) = start(&dir.path().join("a.toml"), &["--until-stdin-closes"]);
    drop(child.stdin.take());
    assert!(wait(&mut child).success());

    let (mut child, _) = start(&dir.path().join("b.toml"), &[]);
    // The shell's own kill: no procps needed.
    let killed = Command::new("sh")
        .args(["-c", &format!("kill -TERM {}", child.id())])
        .status()
        .unwrap();
    assert!(killed.success());
    assert!(wait(&mut child).success());
}

#[test]
fn bad_options_are_usage_errors() {
    let out = Command::new(env!("CARGO_BIN_EXE_brids"))
        .args(["fake-lab", "--rig"])
        .arg(rig())
        .args([
            "--time-scale",
            "500",
            "--drop-prob",
            "2",
            "--duration-s",
            "1",
        ])
        .stdin(Stdio::null())
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("time scale 500") && err.contains("drop probability 2"),
        "{err}"
    );
    let out = Command::new(env!("CARGO_BIN_EXE_brids"))
        .args(["fake-lab", "--rig"])
        .arg(rig())
        .args(["--missing", "1,2", "--duration-s", "1"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("INDEX,FROM_S,FOR_S"));
    // The motion check's faults: a kind it does not know, a robot the rig lacks.
    for (option, value, said) in [
        (
            "--motor-fault",
            "1,sideways",
            "expected INDEX,swapped or INDEX,dead",
        ),
        (
            "--motor-fault",
            "5,dead",
            "motor fault of robot 5: the rig has 2 robots",
        ),
        ("--turned-marker", "0,ninety", "expected INDEX,DEGREES"),
        (
            "--turned-marker",
            "2,90",
            "turned marker of robot 2: the rig has 2 robots",
        ),
    ] {
        let out = Command::new(env!("CARGO_BIN_EXE_brids"))
            .args(["fake-lab", "--rig"])
            .arg(rig())
            .args([option, value, "--duration-s", "1"])
            .stdin(Stdio::null())
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{option} {value}: {err}");
        assert!(err.contains(said), "{option} {value}: {err}");
    }
}

/// A build without the `camera` feature says how to get one, for the fake lab's camera
/// and for a camera rig in `brids live` (before opening any robot's port).
#[cfg(not(feature = "camera"))]
#[test]
fn without_the_camera_feature_camera_requests_say_how_to_rebuild() {
    let rigs = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../configs/rig");
    let fake = Command::new(env!("CARGO_BIN_EXE_brids"))
        .args(["fake-lab", "--camera", "--rig"])
        .arg(rigs.join("fake-lab.toml"))
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&fake.stderr);
    assert_eq!(fake.status.code(), Some(2), "{err}");
    assert!(err.contains("rebuild with --features camera"), "{err}");
    // The view's options are accepted (their syntax checked) and lead to the same.
    let view = ["--camera-tilt", "0.05", "--camera-distortion", "-0.1,0.01"];
    let fake = Command::new(env!("CARGO_BIN_EXE_brids"))
        .args(["fake-lab", "--camera", "--rig"])
        .arg(rigs.join("fake-lab.toml"))
        .args(view)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&fake.stderr);
    assert_eq!(fake.status.code(), Some(2), "{err}");
    assert!(err.contains("rebuild with --features camera"), "{err}");
    let dir = tempfile::tempdir().unwrap();
    let live = Command::new(env!("CARGO_BIN_EXE_brids"))
        .args(["live", "I", "--plain", "--rig"])
        .arg(rigs.join("camera-usb.toml"))
        .arg("--out")
        .arg(dir.path().join("run"))
        .stdin(Stdio::null())
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&live.stderr);
    assert!(!live.status.success(), "{err}");
    assert!(
        err.contains("this build has no camera support: rebuild with --features camera"),
        "{err}"
    );
    assert!(!err.contains("rfcomm"), "{err}");
}
