//! The seeded corruption fuzzer of run directories, episode checkpoints and sweeps
//! (docs/INTEGRITY.md). Shared by the CI test (tests/corruption.rs, a few hundred cases)
//! and the long run (`cargo run --release -p brids-lab --example fuzz -- --cases N`).
//!
//! Each case copies one of three finished or half-finished directories, damages one file
//! (truncate, flip bytes, duplicate, swap or delete lines, edit a number, empty or
//! delete the file) and runs what reads it:
//!
//! - a finished run: `open` (index.html), `compare` against the clean run, `resume`;
//! - a run stopped mid-replication with episode checkpoints: `resume`;
//! - a sweep with every shard done: `status`, `merge`, then `run` (which must run damaged
//!   shards again) and `merge`.
//!
//! A reader must either give the clean result byte for byte, or refuse with an error
//! naming the damaged file. A case fails on any success with other numbers, any error
//! that names another file, any panic, and any hang (a per-case timeout).

#![allow(dead_code)]

use brids_lab::overrides::Override;
use brids_lab::preset::{self, Preset};
use brids_lab::run::{self, CheckpointMode, RunOptions};
use brids_lab::summary;
use brids_lab::sweep::{self, shard};
use brids_lab::viewer::index_html;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::path::{Path, PathBuf};
use std::time::Duration;

/// Files a finished run's readers give back: equal to the clean run's after a success.
const RUN_OUTPUTS: [&str; 7] = [
    "episodes.csv",
    "summary.json",
    "report.md",
    "seeds.csv",
    "learning_curves.svg",
    "table2.svg",
    "index.html",
];
/// The files `sweep merge` writes.
const SWEEP_OUTPUTS: [&str; 3] = ["sweep.csv", "sweep.json", "report.md"];

/// The three clean directories every case starts from.
pub struct Goldens {
    _tmp: tempfile::TempDir,
    /// A finished run (B and random, 2 seeds, 3 episodes).
    pub finished: PathBuf,
    /// The same run stopped after 4 episodes with episode checkpoints.
    pub stopped: PathBuf,
    /// A sweep of B over two ε starts, 2 seeds, 2 shards, all done and merged.
    pub sweep: PathBuf,
}

fn load(name: &str, overrides: &[&str]) -> Preset {
    let root = preset::repo_root();
    let path = preset::find_preset(name, &root).unwrap();
    let ov: Vec<Override> = overrides
        .iter()
        .map(|s| Override::parse(s).unwrap())
        .collect();
    preset::load(&path, &ov, &root).unwrap()
}

fn presets() -> Vec<Preset> {
    vec![load("B", &["experiment.episodes=3"]), load("random", &[])]
}

fn opts(checkpoint: CheckpointMode, stop: Option<usize>) -> RunOptions {
    RunOptions {
        seeds: Some(2),
        run_seed: 11,
        threads: 1,
        checkpoint,
        stop_after_episodes: stop,
        command: "corruption fuzzer".into(),
        ..RunOptions::default()
    }
}

const SWEEP: &str = r#"
[sweep]
presets = ["B"]
seeds = 2
seed = 3
set = ["experiment.episodes=2"]

[grid]
"learner.epsilon.start" = [0.1, 0.3]
"#;

impl Goldens {
    /// Makes the three directories (a few seconds).
    pub fn make() -> Goldens {
        let tmp = tempfile::tempdir().unwrap();
        // Each under a parent of its own, named as the copies are (the run's name is on
        // its page).
        let finished = tmp.path().join("finished/run");
        run::run(
            &presets(),
            &finished,
            &opts(CheckpointMode::Replication, None),
        )
        .unwrap();
        let stopped = tmp.path().join("stopped/run");
        let e = run::run(
            &presets(),
            &stopped,
            &opts(CheckpointMode::Episode, Some(4)),
        );
        assert!(
            matches!(e, Err(brids_lab::LabError::Stopped { .. })),
            "{e:?}"
        );
        let sweep_dir = tmp.path().join("sweep/run");
        let file = tmp.path().join("sweep.toml");
        std::fs::write(&file, SWEEP).unwrap();
        sweep::plan_into(&file, &sweep_dir, 2).unwrap();
        let s = shard::run(&sweep_dir, None, 1, false, &shard::AbortAfter::new(None)).unwrap();
        assert!(s.failed.is_empty(), "{s:?}");
        sweep::merge::merge(&sweep_dir).unwrap();
        Goldens {
            _tmp: tmp,
            finished,
            stopped,
            sweep: sweep_dir,
        }
    }
}

/// One way to damage a file.
#[derive(Debug, Clone)]
pub enum Damage {
    /// Keep the first `n` bytes.
    Truncate(usize),
    /// XOR the byte at each position with its mask (non-zero).
    Flip(Vec<(usize, u8)>),
    /// Insert a copy of lines `from..from+len` after them.
    DuplicateLines { from: usize, len: usize },
    /// Remove lines `from..from+len`.
    DeleteLines { from: usize, len: usize },
    /// Exchange two lines.
    SwapLines(usize, usize),
    /// Replace the `k`-th run of digits (mod their count) by `with`.
    EditNumber { k: usize, with: String },
    /// Make it empty.
    Empty,
    /// Remove it.
    Delete,
}

fn damage(rng: &mut ChaCha8Rng, len: usize) -> Damage {
    let at = |rng: &mut ChaCha8Rng| rng.random_range(0..len.max(1));
    match rng.random_range(0..8) {
        0 => Damage::Truncate(at(rng)),
        1 => Damage::Flip(
            (0..rng.random_range(1..4))
                .map(|_| (at(rng), rng.random_range(1..=255u8)))
                .collect(),
        ),
        2 => Damage::DuplicateLines {
            from: rng.random::<u32>() as usize,
            len: rng.random_range(1..4),
        },
        3 => Damage::DeleteLines {
            from: rng.random::<u32>() as usize,
            len: rng.random_range(1..3),
        },
        4 => Damage::SwapLines(rng.random::<u32>() as usize, rng.random::<u32>() as usize),
        5 => Damage::EditNumber {
            k: rng.random::<u32>() as usize,
            with: match rng.random_range(0..5) {
                0 => "0".into(),
                1 => "18446744073709551615".into(),
                2 => "1e308".into(),
                3 => "-1".into(),
                _ => rng.random_range(1..100_000u32).to_string(),
            },
        },
        6 => Damage::Empty,
        _ => Damage::Delete,
    }
}

/// The damaged bytes (`None`: delete the file).
fn apply(d: &Damage, bytes: &[u8]) -> Option<Vec<u8>> {
    let mut lines: Vec<&[u8]> = bytes.split_inclusive(|b| *b == b'\n').collect();
    let n = lines.len();
    Some(match d {
        Damage::Truncate(k) => bytes[..(*k).min(bytes.len())].to_vec(),
        Damage::Flip(flips) => {
            let mut out = bytes.to_vec();
            for (at, mask) in flips {
                if let Some(b) = out.get_mut(*at) {
                    *b ^= mask;
                }
            }
            out
        }
        Damage::DuplicateLines { from, len } if n > 0 => {
            let from = from % n;
            let to = (from + len).min(n);
            let copy = lines[from..to].to_vec();
            lines.splice(to..to, copy);
            lines.concat()
        }
        Damage::DeleteLines { from, len } if n > 0 => {
            let from = from % n;
            lines.drain(from..(from + len).min(n));
            lines.concat()
        }
        Damage::SwapLines(a, b) if n > 0 => {
            lines.swap(a % n, b % n);
            lines.concat()
        }
        Damage::EditNumber { k, with } => {
            let runs = digit_runs(bytes);
            if runs.is_empty() {
                return Some(bytes.to_vec());
            }
            let (s, e) = runs[k % runs.len()];
            [&bytes[..s], with.as_bytes(), &bytes[e..]].concat()
        }
        Damage::Empty => Vec::new(),
        Damage::Delete => return None,
        _ => bytes.to_vec(),
    })
}

fn digit_runs(b: &[u8]) -> Vec<(usize, usize)> {
    let mut out = Vec::new();
    let mut i = 0;
    while i < b.len() {
        if b[i].is_ascii_digit() {
            let s = i;
            while i < b.len() && b[i].is_ascii_digit() {
                i += 1;
            }
            out.push((s, i));
        } else {
            i += 1;
        }
    }
    out
}

fn files(dir: &Path) -> Vec<PathBuf> {
    let mut out = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                stack.push(p);
            } else {
                out.push(p);
            }
        }
    }
    out.sort();
    out
}

fn copy_dir(from: &Path, to: &Path) {
    for f in files(from) {
        let target = to.join(f.strip_prefix(from).unwrap());
        std::fs::create_dir_all(target.parent().unwrap()).unwrap();
        std::fs::copy(&f, &target).unwrap();
    }
}

/// Which directory a case damages.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum Target {
    /// [`Goldens::finished`].
    Finished,
    /// [`Goldens::stopped`].
    Stopped,
    /// [`Goldens::sweep`].
    Sweep,
}

/// What the fuzzer saw.
#[derive(Debug, Default)]
pub struct Report {
    /// Cases run.
    pub cases: usize,
    /// Reader calls that refused with an error naming the damaged file.
    pub refused: usize,
    /// Reader calls that gave the clean result.
    pub reproduced: usize,
    /// Cases per target.
    pub by_target: std::collections::BTreeMap<String, usize>,
    /// Each failing case: its seed, target, file, damage and what went wrong.
    pub failures: Vec<String>,
}

/// The seed of case `i` of a fuzzing run seeded `seed` (a case is rerun alone from it).
pub fn case_seed(seed: u64, i: u64) -> u64 {
    let mut z = seed ^ i.wrapping_mul(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// Outcome of one reader call: `Ok(true)` the clean result, `Ok(false)` refused naming
/// the file, `Err` a failure.
type Check = Result<bool, String>;

fn same_files(a: &Path, b: &Path, names: &[&str]) -> Check {
    for f in names {
        let (x, y) = (std::fs::read(a.join(f)).ok(), std::fs::read(b.join(f)).ok());
        if x != y {
            return Err(format!("succeeded, but {f} differs from the clean result"));
        }
    }
    Ok(true)
}

fn refused(e: &brids_lab::LabError, victim: &str) -> Check {
    let msg = e.to_string();
    if msg.contains(victim) {
        Ok(false)
    } else {
        Err(format!("refused without naming {victim}: {msg}"))
    }
}

fn check_finished(g: &Goldens, dir: &Path, victim: &str) -> Vec<Check> {
    let mut out = Vec::new();
    out.push(match index_html::ensure_index(dir) {
        Ok(_) => same_files(&g.finished, dir, &["index.html"]),
        Err(e) => refused(&e, victim),
    });
    // Two directories' comparisons name each side by its run; the numbers are what must
    // match the clean run's.
    let numbers = |mut c: Vec<summary::ExperimentComparison>| {
        for x in &mut c {
            x.a.clear();
            x.b.clear();
        }
        c
    };
    let clean = numbers(run::compare_dirs(&g.finished, &g.finished, None, None).unwrap());
    out.push(match run::compare_dirs(dir, &g.finished, None, None) {
        Ok(c) if numbers(c.clone()) == clean => Ok(true),
        Ok(_) => Err("compare succeeded with other numbers".into()),
        Err(e) => refused(&e, victim),
    });
    out.push(match run::resume(dir, 1, None) {
        Ok(_) => same_files(&g.finished, dir, &RUN_OUTPUTS),
        Err(e) => refused(&e, victim),
    });
    out
}

fn check_stopped(g: &Goldens, dir: &Path, victim: &str) -> Vec<Check> {
    vec![match run::resume(dir, 1, None) {
        Ok(_) => same_files(&g.finished, dir, &RUN_OUTPUTS),
        Err(e) => refused(&e, victim),
    }]
}

fn check_sweep(g: &Goldens, dir: &Path, victim: &str) -> Vec<Check> {
    let mut out = Vec::new();
    let plan = match sweep::plan::read(dir) {
        Ok(p) => p,
        Err(e) => return vec![refused(&e, victim)],
    };
    // A shard counted done holds the clean shard's runs.
    out.push(match shard::states(dir, &plan) {
        Ok((states, _)) => states["done"]
            .iter()
            .map(|i| {
                let read = |d: &Path| {
                    let bytes = std::fs::read(shard::shard_path(d, *i)).ok()?;
                    serde_json::from_slice::<shard::ShardFile>(&bytes).ok()
                };
                match (read(dir), read(&g.sweep)) {
                    (Some(a), Some(b)) if a.runs == b.runs => Ok(true),
                    _ => Err(format!("shard {i} counted done with other runs")),
                }
            })
            .collect::<Result<Vec<_>, _>>()
            .map(|_| true),
        Err(e) => refused(&e, victim),
    });
    out.push(match sweep::merge::merge(dir) {
        Ok(_) => same_files(&g.sweep, dir, &SWEEP_OUTPUTS),
        Err(e) => refused(&e, victim),
    });
    // `run` must run what is damaged again, and the merge then be the clean one.
    out.push(
        match shard::run(dir, None, 1, false, &shard::AbortAfter::new(None)) {
            Ok(s) if !s.failed.is_empty() => Err(format!("shards failed: {:?}", s.failed)),
            Ok(_) => match sweep::merge::merge(dir) {
                Ok(_) => same_files(&g.sweep, dir, &SWEEP_OUTPUTS),
                Err(e) => Err(format!("merge after run failed: {e}")),
            },
            Err(e) => refused(&e, victim),
        },
    );
    out
}

/// Runs case `i` of the run seeded `seed`; returns its target, the reader outcomes, and
/// a description of the case.
fn run_case(g: &Goldens, seed: u64, i: u64) -> (Target, Vec<Check>, String) {
    let cs = case_seed(seed, i);
    let mut rng = ChaCha8Rng::seed_from_u64(cs);
    let target = match rng.random_range(0..3) {
        0 => Target::Finished,
        1 => Target::Stopped,
        _ => Target::Sweep,
    };
    let golden = match target {
        Target::Finished => &g.finished,
        Target::Stopped => &g.stopped,
        Target::Sweep => &g.sweep,
    };
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("run");
    copy_dir(golden, &dir);
    let all = files(&dir);
    let victim = &all[rng.random_range(0..all.len())];
    let before = std::fs::read(victim).unwrap();
    let d = damage(&mut rng, before.len());
    match apply(&d, &before) {
        Some(b) => std::fs::write(victim, b).unwrap(),
        None => std::fs::remove_file(victim).unwrap(),
    }
    let rel = victim.strip_prefix(&dir).unwrap().display().to_string();
    let name = victim.file_name().unwrap().to_string_lossy().into_owned();
    let what = format!("case {i} (seed {cs:#018x}): {target:?} {rel} {d:?}");
    let checks = match target {
        Target::Finished => check_finished(g, &dir, &name),
        Target::Stopped => check_stopped(g, &dir, &name),
        Target::Sweep => check_sweep(g, &dir, &name),
    };
    (target, checks, what)
}

/// Runs cases `cases` (indices) of the run seeded `seed`, each within `timeout` (a case
/// that takes longer is a hang), calling `progress` after each.
pub fn fuzz(
    g: &'static Goldens,
    seed: u64,
    cases: std::ops::Range<u64>,
    timeout: Duration,
    mut progress: impl FnMut(u64, &Report),
) -> Report {
    let mut report = Report::default();
    for i in cases {
        let (tx, rx) = std::sync::mpsc::channel();
        let worker = std::thread::spawn(move || {
            let r = std::panic::catch_unwind(|| run_case(g, seed, i));
            let _ = tx.send(r);
        });
        report.cases += 1;
        match rx.recv_timeout(timeout) {
            Ok(Ok((target, checks, what))) => {
                let _ = worker.join();
                *report.by_target.entry(format!("{target:?}")).or_default() += 1;
                for c in checks {
                    match c {
                        Ok(true) => report.reproduced += 1,
                        Ok(false) => report.refused += 1,
                        Err(m) => report.failures.push(format!("{what}: {m}")),
                    }
                }
            }
            Ok(Err(panic)) => {
                let _ = worker.join();
                let msg = panic
                    .downcast_ref::<String>()
                    .cloned()
                    .or_else(|| panic.downcast_ref::<&str>().map(|s| s.to_string()))
                    .unwrap_or_default();
                report.failures.push(format!(
                    "case {i} (seed {:#018x}): panicked: {msg}",
                    case_seed(seed, i)
                ));
            }
            Err(_) => report.failures.push(format!(
                "case {i} (seed {:#018x}): no answer within {timeout:?} (a hang)",
                case_seed(seed, i)
            )),
        }
        progress(i, &report);
    }
    report
}
