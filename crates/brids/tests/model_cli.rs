//! `brids model` end to end: data simulated by `brids run` at a beetle parameter the fit
//! is not told, `brids model fit` recovering it within its 90 % interval, the fit's
//! files, resuming, `--beetle FILE` on `brids run`, and usage errors.

use std::path::Path;
use std::process::{Command, Output};

fn brids(args: &[&str], cwd: &Path) -> Output {
    Command::new(env!("CARGO_BIN_EXE_brids"))
        .args(args)
        .current_dir(cwd)
        .env("BRIDS_ROOT", concat!(env!("CARGO_MANIFEST_DIR"), "/../.."))
        .output()
        .expect("the binary runs")
}

fn text(b: &[u8]) -> String {
    String::from_utf8_lossy(b).into_owned()
}

fn ok(out: &Output) {
    assert!(
        out.status.success(),
        "exit {:?}\n{}\n{}",
        out.status.code(),
        text(&out.stdout),
        text(&out.stderr)
    );
}

/// The data: the scripted operator (one robot, 30 episodes per replication) over 4
/// replications, with beetles that follow odor slowly (follow_gain_per_s 0.5 against
/// the default 2.5).
const TRUTH: f64 = 0.5;
const FIT: &str = "sim.beetle.follow_gain_per_s=0.1..10";
const FIT_ARGS: [&str; 10] = [
    "--population",
    "50",
    "--budget",
    "600",
    "--generations",
    "5",
    "--seed",
    "3",
    "--threads",
    "2",
];

#[test]
fn fit_recovers_a_parameter_it_was_not_told() {
    let tmp = tempfile::tempdir().unwrap();
    let data = tmp.path().join("data");
    let truth = format!("sim.beetle.follow_gain_per_s={TRUTH}");
    let out = brids(
        &[
            "run",
            "operator",
            "--seeds",
            "4",
            "--quiet",
            "--set",
            &truth,
            "--out",
            data.to_str().unwrap(),
        ],
        tmp.path(),
    );
    ok(&out);
    let fit = tmp.path().join("fit");
    let mut args = vec![
        "model",
        "fit",
        "--data",
        data.to_str().unwrap(),
        "--fit",
        FIT,
    ];
    args.extend(FIT_ARGS);
    args.extend(["--out", fit.to_str().unwrap()]);
    let out = brids(&args, tmp.path());
    ok(&out);
    let stderr = text(&out.stderr);
    assert!(
        stderr.contains("generation  0"),
        "progress on stderr: {stderr}"
    );
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(fit.join("summary.json")).unwrap()).unwrap();
    let p = &summary["params"]["sim.beetle.follow_gain_per_s"];
    let (q05, q95) = (p["q05"].as_f64().unwrap(), p["q95"].as_f64().unwrap());
    assert!(
        q05 <= TRUTH && TRUTH <= q95,
        "90 % interval {q05}..{q95} misses {TRUTH}"
    );
    for k in ["mean", "median", "ess"] {
        assert!(p[k].as_f64().is_some(), "{k} in {p}");
    }
    assert_eq!(summary["seed"], 3);
    let sims = summary["simulations"].as_u64().unwrap();
    assert!((50..=600).contains(&sims), "{sims}");
    // posterior.csv: one row per particle, weights summing to 1.
    let csv = std::fs::read_to_string(fit.join("posterior.csv")).unwrap();
    let mut lines = csv.lines();
    assert_eq!(
        lines.next(),
        Some("particle,weight,distance,sim.beetle.follow_gain_per_s")
    );
    let w: f64 = lines
        .map(|l| l.split(',').nth(1).unwrap().parse::<f64>().unwrap())
        .sum();
    assert!((w - 1.0).abs() < 1e-9, "{w}");
    assert!(
        std::fs::read_to_string(fit.join("pairplot.svg"))
            .unwrap()
            .starts_with("<svg")
    );

    // The same command again resumes: every generation read back, the same summary.
    let before = std::fs::read_to_string(fit.join("summary.json")).unwrap();
    let out = brids(&args, tmp.path());
    ok(&out);
    assert!(
        text(&out.stderr).contains("(saved)"),
        "{}",
        text(&out.stderr)
    );
    assert_eq!(
        std::fs::read_to_string(fit.join("summary.json")).unwrap(),
        before
    );

    // beetle.toml is a complete [beetle] file that `brids run --beetle` takes.
    let beetle = fit.join("beetle.toml");
    let best = summary["highest_density"]["sim.beetle.follow_gain_per_s"]
        .as_f64()
        .unwrap();
    let body = std::fs::read_to_string(&beetle).unwrap();
    assert!(
        body.contains(&format!("follow_gain_per_s = {best:?}")),
        "{body}"
    );
    let rerun = tmp.path().join("rerun");
    let out = brids(
        &[
            "run",
            "operator",
            "--seeds",
            "1",
            "--quiet",
            "--beetle",
            beetle.to_str().unwrap(),
            "--out",
            rerun.to_str().unwrap(),
        ],
        tmp.path(),
    );
    ok(&out);
    let run_json = std::fs::read_to_string(rerun.join("run.json")).unwrap();
    assert!(
        run_json.contains("sim.beetle.follow_gain_per_s"),
        "recorded as an override"
    );
}

#[test]
fn fit_usage_errors_name_what_is_wrong() {
    let tmp = tempfile::tempdir().unwrap();
    let e = |args: &[&str]| {
        let out = brids(args, tmp.path());
        assert_eq!(out.status.code(), Some(2), "{}", text(&out.stderr));
        text(&out.stderr)
    };
    let d = tmp.path().join("missing").display().to_string();
    let err = e(&[
        "model",
        "fit",
        "--data",
        &d,
        "--fit",
        "sim.beetle.walls_block_odor",
        "--out",
        "x",
    ]);
    assert!(err.contains("walls_block_odor is not fitted"), "{err}");
    let err = e(&["model", "fit", "--data", &d, "--out", "x"]);
    assert!(err.contains("name the parameters to fit"), "{err}");
    let err = e(&["run", "operator", "--beetle", &d]);
    assert!(err.contains("missing"), "{err}");
    // The paper's data have success, insect_success, iterations and duration_s
    // statistics (no end reasons): a kind they lack is named, with those they have.
    let paper = concat!(env!("CARGO_MANIFEST_DIR"), "/../../data/paper");
    let err = e(&[
        "model",
        "fit",
        "--data",
        paper,
        "--experiment",
        "A",
        "--statistics",
        "success",
        "--statistics",
        "end",
        "--fit",
        FIT,
        "--out",
        "x",
    ]);
    assert!(
        err.contains("--statistics end: not in the data, which hold duration_s, insect_success, iterations, success"),
        "{err}"
    );
    assert!(
        !tmp.path().join("x").exists(),
        "nothing written for a refused fit"
    );
}

/// `--slurm --dry-run` writes and prints generation 0's array (one batch: every prior
/// draw is kept) and its driver, each running this very command less `--dry-run`; a
/// task outside a Slurm array is a usage error; neither simulates anything.
#[test]
fn a_fit_on_slurm_prints_its_first_array_and_driver() {
    let tmp = tempfile::tempdir().unwrap();
    let paper = concat!(env!("CARGO_MANIFEST_DIR"), "/../../data/paper");
    let fit = [
        "model",
        "fit",
        "--data",
        paper,
        "--experiment",
        "A",
        "--fit",
        FIT,
        "--population",
        "10",
        "--out",
        "f",
        "--slurm",
    ];
    let out = brids(
        &[&fit[..], &["--dry-run", "--cpus-per-task", "2"]].concat(),
        tmp.path(),
    );
    ok(&out);
    let s = text(&out.stdout);
    assert!(s.contains("#SBATCH --array=0\n"), "{s}");
    assert!(s.contains("#SBATCH --cpus-per-task=2\n"), "{s}");
    assert!(
        s.contains("#SBATCH --dependency=afterok:ARRAY_JOB_ID\n"),
        "{s}"
    );
    assert!(
        s.contains("'--slurm' '--cpus-per-task' '2' --slurm-task 0:0\n"),
        "{s}"
    );
    assert!(!s.contains("--dry-run"), "{s}");
    let array = std::fs::read_to_string(tmp.path().join("f/slurm/gen-000.sbatch")).unwrap();
    assert!(s.contains(&array), "the printed script is the one written");
    assert!(!tmp.path().join("f/batches").exists(), "nothing simulated");
    let task = brids(&[&fit[..], &["--slurm-task", "0:0"]].concat(), tmp.path());
    assert_eq!(task.status.code(), Some(2), "{}", text(&task.stderr));
    assert!(text(&task.stderr).contains("SLURM_ARRAY_TASK_ID is not set"));
}

#[test]
fn priors_lists_every_parameter() {
    let tmp = tempfile::tempdir().unwrap();
    let out = brids(&["model", "priors"], tmp.path());
    ok(&out);
    let s = text(&out.stdout);
    assert_eq!(s.lines().count(), 44, "43 ranges and walls_block_odor");
    assert!(s.contains("sim.beetle.follow_speed_cm_s"));
}
