//! `brids sweep` end to end: plan, run (local, per shard, from the environment), status,
//! missing, merge, submit --dry-run.

use std::path::Path;
use std::process::{Command, Output};

fn brids_env(args: &[&str], cwd: &Path, env: &[(&str, &str)]) -> Output {
    let mut c = Command::new(env!("CARGO_BIN_EXE_brids"));
    c.args(args)
        .current_dir(cwd)
        .env("BRIDS_ROOT", concat!(env!("CARGO_MANIFEST_DIR"), "/../.."))
        .env_remove("SLURM_ARRAY_TASK_ID")
        .env_remove("JOB_COMPLETION_INDEX")
        .env_remove("SLURM_CPUS_PER_TASK");
    for (k, v) in env {
        c.env(k, v);
    }
    c.output().expect("the binary runs")
}

fn brids(args: &[&str], cwd: &Path) -> Output {
    brids_env(args, cwd, &[])
}

fn ok(out: Output) -> String {
    let s = String::from_utf8_lossy(&out.stdout).into_owned();
    assert!(
        out.status.success(),
        "{s}\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    s
}

fn stderr(out: &Output) -> String {
    String::from_utf8_lossy(&out.stderr).into_owned()
}

/// 2 ε starts × 2 random γ samples, A and B, 2 seeds, 3 episodes: 16 runs.
const SWEEP: &str = r#"
[sweep]
presets = ["A", "B"]
seeds = 2
seed = 5
set = ["experiment.episodes=3"]

[grid]
"learner.epsilon.start" = [0.1, 0.3]

[random]
samples = 2
[random.params]
"learner.gamma" = { from = 0.8, to = 0.99 }

[[compare]]
a = "A"
b = "B"
"#;

fn plan(tmp: &Path, name: &str, shards: usize) -> String {
    let file = tmp.join("sweep.toml");
    std::fs::write(&file, SWEEP).unwrap();
    let dir = tmp.join(name);
    let out = ok(brids(
        &[
            "sweep",
            "plan",
            file.to_str().unwrap(),
            "--out",
            dir.to_str().unwrap(),
            "--shards",
            &shards.to_string(),
        ],
        tmp,
    ));
    assert!(
        out.contains("4 configurations × 2 presets × 2 seeds = 16 runs"),
        "{out}"
    );
    dir.to_str().unwrap().to_string()
}

fn merged(dir: &str) -> Vec<Vec<u8>> {
    [
        "sweep.csv",
        "sweep.json",
        "report.md",
        "sweep.svg",
        "sweep-heatmap.svg",
    ]
    .iter()
    .map(|f| std::fs::read(Path::new(dir).join(f)).unwrap())
    .collect()
}

#[test]
fn merge_equals_a_local_run_whatever_the_shard_count() {
    let tmp = tempfile::tempdir().unwrap();
    let one = plan(tmp.path(), "one", 1);
    ok(brids(&["sweep", "run", &one, "--threads", "2"], tmp.path()));
    ok(brids(&["sweep", "merge", &one], tmp.path()));
    let reference = merged(&one);
    let csv = String::from_utf8_lossy(&reference[0]).into_owned();
    assert!(
        csv.starts_with("config,learner.epsilon.start,learner.gamma,A.success_rate,"),
        "{csv}"
    );
    assert_eq!(csv.lines().count(), 5, "a header and 4 configurations");
    // 5 shards, run one by one as array tasks would (`i/N` and from the environment).
    let five = plan(tmp.path(), "five", 5);
    for i in 0..4 {
        ok(brids(
            &[
                "sweep",
                "run",
                &five,
                "--shard",
                &format!("{i}/5"),
                "--threads",
                "1",
            ],
            tmp.path(),
        ));
    }
    let status = ok(brids(&["sweep", "status", &five], tmp.path()));
    assert!(status.contains("done         4  0-3"), "{status}");
    assert!(status.contains("missing      1  4"), "{status}");
    // The shard count comes from the plan, never from Slurm.
    ok(brids_env(
        &["sweep", "run", &five, "--shard", "env"],
        tmp.path(),
        &[
            ("SLURM_ARRAY_TASK_ID", "4"),
            ("SLURM_ARRAY_TASK_COUNT", "1"),
            ("SLURM_CPUS_PER_TASK", "1"),
        ],
    ));
    // Done shards are skipped.
    let again = ok(brids(&["sweep", "run", &five], tmp.path()));
    assert!(again.contains("ran 0 shards"), "{again}");
    ok(brids(&["sweep", "merge", &five], tmp.path()));
    assert_eq!(merged(&five), reference);
    // 3 shards, all at once, and the same bytes.
    let three = plan(tmp.path(), "three", 3);
    ok(brids(&["sweep", "run", &three], tmp.path()));
    ok(brids(&["sweep", "merge", &three], tmp.path()));
    assert_eq!(merged(&three), reference);
}

#[test]
fn a_killed_shard_leaves_no_file_and_is_run_again() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = plan(tmp.path(), "k", 2);
    let out = brids(
        &[
            "sweep",
            "run",
            &dir,
            "--shard",
            "0/2",
            "--threads",
            "1",
            "--abort-after-runs",
            "3",
        ],
        tmp.path(),
    );
    // Aborted by a signal (as a kill would), not an error exit.
    assert_eq!(out.status.code(), None, "{}", stderr(&out));
    let shards = Path::new(&dir).join("shards");
    assert_eq!(std::fs::read_dir(&shards).unwrap().count(), 0);
    assert_eq!(ok(brids(&["sweep", "missing", &dir], tmp.path())), "0-1\n");
    // Merging now is refused, naming the missing shard.
    let out = brids(&["sweep", "merge", &dir], tmp.path());
    assert_eq!(out.status.code(), Some(2), "{}", stderr(&out));
    assert!(stderr(&out).contains("00000.json"), "{}", stderr(&out));
    ok(brids(&["sweep", "run", &dir, "--shard", "1/2"], tmp.path()));
    assert_eq!(ok(brids(&["sweep", "missing", &dir], tmp.path())), "0\n");
    // submit --dry-run: an array over the missing shard only, requeued.
    let script = ok(brids(
        &[
            "sweep",
            "submit",
            &dir,
            "--slurm",
            "--dry-run",
            "--partition",
            "short",
            "--cpus-per-task",
            "2",
            "--max-array-size",
            "1001",
        ],
        tmp.path(),
    ));
    for line in [
        "#SBATCH --array=0\n",
        "#SBATCH --requeue\n",
        "#SBATCH --partition=short\n",
        "#SBATCH --cpus-per-task=2\n",
        "sweep run",
        "--shard env --shard-offset 0\n",
    ] {
        assert!(script.contains(line), "{line} not in\n{script}");
    }
    ok(brids(&["sweep", "run", &dir], tmp.path()));
    assert_eq!(ok(brids(&["sweep", "missing", &dir], tmp.path())), "\n");
    ok(brids(&["sweep", "merge", &dir], tmp.path()));
    // The same plan run without a kill merges to the same bytes.
    let clean = plan(tmp.path(), "clean", 2);
    ok(brids(&["sweep", "run", &clean], tmp.path()));
    ok(brids(&["sweep", "merge", &clean], tmp.path()));
    assert_eq!(merged(&clean), merged(&dir));
}

#[test]
fn merge_refuses_a_shard_of_another_plan() {
    let tmp = tempfile::tempdir().unwrap();
    let a = plan(tmp.path(), "a", 2);
    let b = plan(tmp.path(), "b", 3);
    ok(brids(&["sweep", "run", &a], tmp.path()));
    ok(brids(&["sweep", "run", &b], tmp.path()));
    std::fs::copy(
        Path::new(&a).join("shards/00001.json"),
        Path::new(&b).join("shards/00001.json"),
    )
    .unwrap();
    let out = brids(&["sweep", "merge", &b], tmp.path());
    assert_eq!(out.status.code(), Some(2), "{}", stderr(&out));
    assert!(stderr(&out).contains("belongs to plan"), "{}", stderr(&out));
    assert!(!Path::new(&b).join("sweep.csv").exists());
}

#[test]
fn a_damaged_shard_counts_as_not_done_is_never_merged_and_runs_again() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = plan(tmp.path(), "d", 2);
    ok(brids(&["sweep", "run", &dir], tmp.path()));
    let f0 = Path::new(&dir).join("shards/00000.json");
    let f1 = Path::new(&dir).join("shards/00001.json");
    // Shard 0 cut short (a full disk, a partial copy); shard 1 with a result flipped.
    let whole = std::fs::read(&f0).unwrap();
    std::fs::write(&f0, &whole[..whole.len() / 2]).unwrap();
    let text = std::fs::read_to_string(&f1).unwrap();
    let flipped = text.replacen("\"failure\"", "\"success\"", 1);
    assert_ne!(text, flipped);
    std::fs::write(&f1, flipped).unwrap();
    let out = brids(&["sweep", "status", &dir], tmp.path());
    let status = ok(out.clone());
    assert!(status.contains("done         0"), "{status}");
    assert!(status.contains("damaged      2  0-1"), "{status}");
    let err = stderr(&out);
    assert!(
        err.contains("shard 0 is damaged") && err.contains("00000.json"),
        "{err}"
    );
    assert!(
        err.contains("shard 1 is damaged") && err.contains("checksum"),
        "{err}"
    );
    assert_eq!(ok(brids(&["sweep", "missing", &dir], tmp.path())), "0-1\n");
    let out = brids(&["sweep", "merge", &dir], tmp.path());
    assert_eq!(out.status.code(), Some(2), "{}", stderr(&out));
    assert!(!Path::new(&dir).join("sweep.csv").exists());
    // `run` without --force runs the damaged shards again; the merge is the clean one.
    let ran = ok(brids(&["sweep", "run", &dir], tmp.path()));
    assert!(ran.contains("ran 2 shards"), "{ran}");
    ok(brids(&["sweep", "merge", &dir], tmp.path()));
    let clean = plan(tmp.path(), "clean", 2);
    ok(brids(&["sweep", "run", &clean], tmp.path()));
    ok(brids(&["sweep", "merge", &clean], tmp.path()));
    assert_eq!(merged(&clean), merged(&dir));
    // An offset past the bound is a usage error, never a wrap to shard 0.
    let out = brids_env(
        &[
            "sweep",
            "run",
            &dir,
            "--shard",
            "env",
            "--shard-offset",
            "18446744073709551615",
        ],
        tmp.path(),
        &[("JOB_COMPLETION_INDEX", "1")],
    );
    assert_eq!(out.status.code(), Some(2), "{}", stderr(&out));
    assert!(stderr(&out).contains("0..=1000000"), "{}", stderr(&out));
}

fn plan_fails(text: &str) -> String {
    let tmp = tempfile::tempdir().unwrap();
    let file = tmp.path().join("bad.toml");
    std::fs::write(&file, text).unwrap();
    let out_dir = tmp.path().join("out");
    let out = brids(
        &[
            "sweep",
            "plan",
            file.to_str().unwrap(),
            "--out",
            out_dir.to_str().unwrap(),
        ],
        tmp.path(),
    );
    assert_eq!(out.status.code(), Some(2), "{}", stderr(&out));
    assert!(!out_dir.join("plan.json").exists());
    let err = stderr(&out);
    assert!(err.contains("bad.toml"), "{err}");
    err
}

#[test]
fn malformed_sweep_files_exit_2_naming_the_field() {
    let head = "[sweep]\npresets = [\"A\", \"B\"]\nseeds = 2\nset = [\"experiment.episodes=2\"]\n";
    let err = plan_fails(&format!("{head}shards = 3\n"));
    assert!(err.contains("unknown field `shards`"), "{err}");
    let err = plan_fails(&format!(
        "{head}[grid]\n\"learner.gamma\" = {{ from = 0.5, to = 0.9, step = 3 }}\n\
         \"learner.alpha.floor\" = \"high\"\n"
    ));
    assert!(
        err.contains("grid.\"learner.gamma\": unknown key `step`"),
        "{err}"
    );
    assert!(
        err.contains("grid.\"learner.alpha.floor\": expected a list"),
        "{err}"
    );
    // A path the presets do not have is found at plan time, naming it.
    let err = plan_fails(&format!("{head}[grid]\n\"learner.alpah.start\" = [0.5]\n"));
    assert!(err.contains("alpah"), "{err}");
    let err = plan_fails(&format!("{head}[[compare]]\na = \"A\"\nb = \"C\"\n"));
    assert!(err.contains("compare[0]: `C`"), "{err}");
    let err = plan_fails("[sweep]\npresets = [\"nosuch\"]\nseeds = 1\n");
    assert!(
        err.contains("sweep.presets[0]") && err.contains("nosuch"),
        "{err}"
    );
}

#[test]
fn bad_shard_arguments_exit_2() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = plan(tmp.path(), "s", 2);
    for (args, needle) in [
        (vec!["--shard", "env"], "SLURM_ARRAY_TASK_ID"),
        (vec!["--shard", "1/3"], "the plan has 2 shards, not 3"),
        (vec!["--shard", "2/2"], "shard 2 is not in 0..2"),
        (vec!["--shard", "one"], "write i/N"),
    ] {
        let mut a = vec!["sweep", "run", dir.as_str()];
        a.extend(args);
        let out = brids(&a, tmp.path());
        assert_eq!(out.status.code(), Some(2), "{a:?}: {}", stderr(&out));
        assert!(stderr(&out).contains(needle), "{a:?}: {}", stderr(&out));
    }
    // Nothing ran, nothing was written.
    assert_eq!(
        std::fs::read_dir(Path::new(&dir).join("shards"))
            .unwrap()
            .count(),
        0
    );
    // The environment's index beyond the plan is refused too (offset included).
    let out = brids_env(
        &[
            "sweep",
            "run",
            &dir,
            "--shard",
            "env",
            "--shard-offset",
            "1",
        ],
        tmp.path(),
        &[("JOB_COMPLETION_INDEX", "1")],
    );
    assert_eq!(out.status.code(), Some(2), "{}", stderr(&out));
    // Planning another sweep over this directory is refused; the same plan is harmless.
    let file = tmp.path().join("sweep.toml");
    let again = brids(
        &[
            "sweep",
            "plan",
            file.to_str().unwrap(),
            "--out",
            &dir,
            "--shards",
            "2",
        ],
        tmp.path(),
    );
    assert!(again.status.success(), "{}", stderr(&again));
    let other = brids(
        &[
            "sweep",
            "plan",
            file.to_str().unwrap(),
            "--out",
            &dir,
            "--shards",
            "3",
        ],
        tmp.path(),
    );
    assert_eq!(other.status.code(), Some(2));
    assert!(
        stderr(&other).contains("holds another plan"),
        "{}",
        stderr(&other)
    );
}
