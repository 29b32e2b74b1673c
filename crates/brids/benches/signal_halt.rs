//! The halt latency of signals through the process (docs/LIVE.md, "Every trigger's
//! stop, timed"): `brids live B` against `brids fake-lab` (configs/rig/fake-lab.toml:
//! robot 1 sercom on a pty, robot 2 an e-puck2 over loopback TCP; TUIO on loopback
//! UDP) at time scale 1; 1 s after the first decision is logged (the robots driving)
//! the signals are sent with `kill`, and the delay runs from the first signal to the
//! moment the last robot was stopped for good (the first of its last commands that
//! all stop it: wheel stop and pump off), as the fake lab prints it on the wall clock.
//!
//! ```text
//! cargo bench -p brids --bench signal_halt                          # 20 trials each
//! cargo bench -p brids --bench signal_halt -- --trials 3 --only HUP
//! ```
//!
//! Output: a Markdown table on stdout, one line per trial on stderr.

#[path = "../tests/support/mod.rs"]
mod support;

use std::io::BufRead;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

fn configs() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../configs")
}

/// The wall clock now, Unix s.
fn unix_s() -> f64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0.0, |d| d.as_secs_f64())
}

fn wait_for(limit: Duration, mut done: impl FnMut() -> bool) -> bool {
    let end = Instant::now() + limit;
    while !done() {
        if Instant::now() >= end {
            return false;
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    true
}

/// One trial: the signals (`"INT"`, `"TERM"`, `"HUP"`) `gap` apart; per robot, how
/// long after the first signal it was stopped for good, ms (well below 0: it stood
/// still already), and the exit code. `Err` says what went wrong.
fn trial(signals: &[&str], gap: Duration) -> Result<(Vec<f64>, Option<i32>), String> {
    let dir = tempfile::tempdir().map_err(|e| e.to_string())?;
    let rig = dir.path().join("rig.toml");
    let mut c = Command::new(env!("CARGO_BIN_EXE_brids"));
    c.args(["fake-lab", "--rig"])
        .arg(configs().join("rig/fake-lab.toml"))
        .arg("--write-rig")
        .arg(&rig)
        .args(["--time-scale", "1", "--duration-s", "120"])
        .arg("--until-stdin-closes");
    let (mut lab, _, reader) = support::start_fake_lab(c);
    let said = std::thread::spawn(move || reader.lines().map_while(Result::ok).collect::<Vec<_>>());
    let out = dir.path().join("run");
    let mut host = Command::new(env!("CARGO_BIN_EXE_brids"))
        .args(["live", "B", "--plain", "--rig"])
        .arg(&rig)
        .arg("--out")
        .arg(&out)
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .map_err(|e| e.to_string())?;
    let log = out.join("live.jsonl");
    let decided =
        || std::fs::read_to_string(&log).is_ok_and(|t| t.contains(r#""kind":"decision""#));
    let driving = wait_for(Duration::from_secs(60), decided);
    std::thread::sleep(Duration::from_secs(1));
    let sent = unix_s();
    for (i, sig) in signals.iter().enumerate() {
        if i > 0 {
            std::thread::sleep(gap);
        }
        let _ = Command::new("kill")
            .arg(format!("-{sig}"))
            .arg(host.id().to_string())
            .status();
    }
    let ended = wait_for(Duration::from_secs(30), || {
        host.try_wait().ok().flatten().is_some()
    });
    if !ended {
        let _ = host.kill();
    }
    let code = host.wait().ok().and_then(|s| s.code());
    drop(lab.stdin.take());
    let _ = lab.wait();
    let lines = said.join().map_err(|_| "the fake lab's reader panicked")?;
    if !driving {
        return Err("no decision logged within 60 s".into());
    }
    Ok((stops_after(&lines, sent)?, code))
}

/// From what the fake lab printed, each robot's stop for good, ms after `sent` (Unix
/// s); an error unless both robots' last commands were stop and pump off.
fn stops_after(lines: &[String], sent: f64) -> Result<Vec<f64>, String> {
    let stopped: Vec<f64> = (lines.iter())
        .filter_map(|l| l.split_once("stopped for good at Unix s "))
        .filter_map(|(_, t)| t.trim().parse::<f64>().ok())
        .map(|t| (t - sent) * 1e3)
        .collect();
    let halted = lines
        .iter()
        .filter(|l| l.contains("last commands"))
        .all(|l| {
            l.ends_with("Stop, Pump(false)")
                || l.ends_with("Speeds { left: 0, right: 0 }, Pump(false)")
        });
    if stopped.len() != 2 || !halted {
        return Err(format!("not every robot was stopped: {lines:?}"));
    }
    Ok(stopped)
}

/// The p-th quantile (0 to 1) of sorted `v`, by the nearest rank.
fn quantile(sorted: &[f64], p: f64) -> f64 {
    let rank = (p * sorted.len() as f64).ceil() as usize;
    sorted[rank.clamp(1, sorted.len()) - 1]
}

/// How early a stop's stamp may read and still count as the halt's, ms.
const EARLY_MS: f64 = 5.0;

/// `--trials N` and `--only NAME`.
fn args() -> (usize, Option<String>) {
    let (mut trials, mut only) = (20, None);
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        match a.as_str() {
            "--trials" => {
                trials = args
                    .next()
                    .and_then(|t| t.parse().ok())
                    .expect("--trials N")
            }
            "--only" => only = args.next(),
            "--bench" => {}
            other => panic!("unknown argument {other:?}"),
        }
    }
    (trials, only)
}

fn main() {
    let (trials, only) = args();
    let cases: [(&str, &[&str]); 3] = [
        ("INT,INT", &["INT", "INT"]),
        ("TERM", &["TERM"]),
        ("HUP", &["HUP"]),
    ];
    println!("| signals | trials | median ms | p99 ms | max ms | exit codes | left out |");
    println!("| --- | --- | --- | --- | --- | --- | --- |");
    for (name, signals) in cases {
        if only.as_deref().is_none_or(|o| o == name) {
            case(name, signals, trials);
        }
    }
}

/// `trials` trials of `signals` (20 ms apart), and their row of the table.
fn case(name: &str, signals: &[&str], trials: usize) {
    let (mut ms, mut codes, mut left_out) = (Vec::new(), Vec::new(), Vec::new());
    for k in 0..trials {
        match trial(signals, Duration::from_millis(20)) {
            // The last robot stopped times the halt (one that stood still already,
            // arrived, has its stops before the signal). Both still before it: no
            // halt to time (a stamp may read a little early: `EARLY_MS`).
            Ok((stops, code)) if stops.iter().any(|&s| s >= -EARLY_MS) => {
                let last = stops.iter().fold(f64::MIN, |a, &b| a.max(b));
                eprintln!(
                    "{name} trial {}: {last:.1} ms ({stops:?}), exit {code:?}",
                    k + 1
                );
                ms.push(last);
                codes.push(code);
            }
            Ok((stops, _)) => {
                eprintln!(
                    "{name} trial {}: both robots stood still already ({stops:?})",
                    k + 1
                );
                left_out.push("stood still");
            }
            Err(e) => {
                eprintln!("{name} trial {}: {e}", k + 1);
                left_out.push("failed");
            }
        }
    }
    if ms.is_empty() {
        println!("| {name} | 0 | – | – | – | – | {} |", left_out.join(", "));
        return;
    }
    ms.sort_by(f64::total_cmp);
    codes.sort();
    codes.dedup();
    let left_out = if left_out.is_empty() {
        "–".to_string()
    } else {
        left_out.join(", ")
    };
    println!(
        "| {name} | {} | {:.1} | {:.1} | {:.1} | {codes:?} | {left_out} |",
        ms.len(),
        quantile(&ms, 0.5),
        quantile(&ms, 0.99),
        ms[ms.len() - 1],
    );
}
