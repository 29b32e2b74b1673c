//! Property: corrupt one file of a finished run directory at random (truncate it,
//! duplicate a part, swap two parts, flip bytes); `resume` then either reproduces the
//! uninterrupted result byte for byte or refuses with an error naming the file. It never
//! succeeds with different numbers.

use brids_lab::run::{self, RunOptions};
use proptest::prelude::*;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

mod common;
use common::load;

/// Files a resume writes from the records: they must come out as in the uninterrupted run.
const DERIVED: [&str; 6] = [
    "episodes.csv",
    "summary.json",
    "report.md",
    "seeds.csv",
    "learning_curves.svg",
    "table2.svg",
];

struct Golden {
    _tmp: tempfile::TempDir,
    dir: PathBuf,
}

/// One finished run (a learner with its checkpointed state and a scripted actor), made
/// once for all cases.
fn golden() -> &'static Golden {
    static G: OnceLock<Golden> = OnceLock::new();
    G.get_or_init(|| {
        let tmp = tempfile::tempdir().unwrap();
        let dir = tmp.path().join("golden");
        let presets = vec![load("B", &["experiment.episodes=4"]), load("random", &[])];
        let opts = RunOptions {
            seeds: Some(3),
            run_seed: 11,
            threads: 1,
            command: "corruption test".into(),
            ..RunOptions::default()
        };
        run::run(&presets, &dir, &opts).unwrap();
        Golden { _tmp: tmp, dir }
    })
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

#[derive(Debug, Clone)]
enum Corruption {
    /// Keep the first `at` fraction of the bytes.
    Truncate(f64),
    /// Insert a copy of lines `from..from+len` right after them.
    DuplicateLines { from: f64, len: usize },
    /// Exchange two lines.
    SwapLines(f64, f64),
    /// XOR bytes at these positions with these non-zero masks.
    FlipBytes(Vec<(f64, u8)>),
}

fn corruption() -> impl Strategy<Value = Corruption> {
    prop_oneof![
        (0.0..1.0f64).prop_map(Corruption::Truncate),
        (0.0..1.0f64, 1usize..4).prop_map(|(from, len)| Corruption::DuplicateLines { from, len }),
        (0.0..1.0f64, 0.0..1.0f64).prop_map(|(a, b)| Corruption::SwapLines(a, b)),
        prop::collection::vec((0.0..1.0f64, 1u8..=255), 1..4).prop_map(Corruption::FlipBytes),
    ]
}

fn index(frac: f64, len: usize) -> usize {
    ((frac * len as f64) as usize).min(len.saturating_sub(1))
}

fn apply(c: &Corruption, bytes: &[u8]) -> Vec<u8> {
    let mut lines: Vec<&[u8]> = bytes.split_inclusive(|b| *b == b'\n').collect();
    match c {
        Corruption::Truncate(at) => bytes[..(at * bytes.len() as f64) as usize].to_vec(),
        Corruption::DuplicateLines { from, len } if !lines.is_empty() => {
            let from = index(*from, lines.len());
            let to = (from + len).min(lines.len());
            let copy: Vec<&[u8]> = lines[from..to].to_vec();
            lines.splice(to..to, copy);
            lines.concat()
        }
        Corruption::SwapLines(a, b) if !lines.is_empty() => {
            let (a, b) = (index(*a, lines.len()), index(*b, lines.len()));
            lines.swap(a, b);
            lines.concat()
        }
        Corruption::FlipBytes(flips) if !bytes.is_empty() => {
            let mut out = bytes.to_vec();
            for (at, mask) in flips {
                out[index(*at, bytes.len())] ^= mask;
            }
            out
        }
        _ => bytes.to_vec(),
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 96, ..ProptestConfig::default() })]

    #[test]
    fn resume_of_a_corrupted_run_reproduces_it_or_names_the_file(
        pick in 0.0..1.0f64,
        c in corruption(),
    ) {
        let g = golden();
        let tmp = tempfile::tempdir().unwrap();
        let dir = tmp.path().join("run");
        copy_dir(&g.dir, &dir);
        let all = files(&dir);
        let victim = &all[index(pick, all.len())];
        let before = std::fs::read(victim).unwrap();
        std::fs::write(victim, apply(&c, &before)).unwrap();
        let name = victim.file_name().unwrap().to_string_lossy().into_owned();
        match run::resume(&dir, 1, None) {
            Ok(_) => {
                for f in DERIVED {
                    let want = std::fs::read(g.dir.join(f)).unwrap();
                    let got = std::fs::read(dir.join(f)).unwrap();
                    prop_assert!(want == got, "{f} differs after corrupting {name} with {c:?}");
                }
            }
            Err(e) => {
                let msg = e.to_string();
                prop_assert!(msg.contains(&name), "corrupted {name} with {c:?}, error: {msg}");
            }
        }
    }
}
