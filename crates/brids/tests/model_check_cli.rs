//! `brids model check` through the binary: the paper's data (imported, counts and
//! per-episode rows) and a run directory brids wrote, against simulated copies; the
//! table, JSON and SVG; the same report for any thread count; bad data exit 2 naming
//! file, line and field. Each run is a few copies: seconds.

use std::path::Path;
use std::process::{Command, Output};

const ROOT: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../..");

fn brids(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_brids"))
        .args(args)
        .env("BRIDS_ROOT", ROOT)
        .output()
        .expect("the binary runs")
}

fn text(b: &[u8]) -> String {
    String::from_utf8_lossy(b).into_owned()
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

fn check_paper(threads: &str, json: &Path, svg: &Path) -> String {
    let paper = format!("{ROOT}/data/paper");
    let o = brids(&[
        "model",
        "check",
        "--data",
        &paper,
        "--sims",
        "4",
        "--seed",
        "3",
        "--threads",
        threads,
        "--quiet",
        "--json",
        s(json),
        "--svg",
        s(svg),
    ]);
    assert!(o.status.success(), "{}", text(&o.stderr));
    text(&o.stdout)
}

#[test]
fn the_papers_data_are_checked_as_a_table_json_and_svg() {
    let tmp = tempfile::tempdir().unwrap();
    let (json, svg) = (tmp.path().join("c.json"), tmp.path().join("c.svg"));
    let table = check_paper("1", &json, &svg);
    // 6 experiments of Table 2, 30 + 30 per-episode rows of A and B and 10 + 32 + 32 +
    // 30 counted ones: 164 episodes.
    assert!(
        table.contains("data paper: 164 episodes, 0 trajectories, imported"),
        "{table}"
    );
    assert!(table.contains("4 simulated copies, seeds 3..7"), "{table}");
    for name in [
        "success/I ",
        "success/B ",
        "insect_success/A (W1)",
        "duration_s/B (mean)",
    ] {
        assert!(table.contains(name), "{name} in {table}");
    }
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    assert_eq!(report["simulations"], 4);
    assert_eq!(report["seed"], 3);
    assert_eq!(report["data"][0]["imported"], true);
    let stats = report["stats"].as_array().unwrap();
    // 6 success rates; insect success, iterations and lap time of A and B, two rows each.
    assert_eq!(stats.len(), 6 + 2 * 3 * 2, "{stats:?}");
    // success/B: 16 of 30 (Table 2).
    let b = stats.iter().find(|r| r["name"] == "success/B").unwrap();
    assert!((b["observed"].as_f64().unwrap() - 16.0 / 30.0).abs() < 1e-12);
    for r in stats {
        let q = r["quantile"].as_f64().unwrap();
        assert!((0.0..=1.0).contains(&q), "{r}");
        assert!(r["q05"].as_f64() <= r["median"].as_f64(), "{r}");
        assert!(r["median"].as_f64() <= r["q95"].as_f64(), "{r}");
    }
    let picture = std::fs::read_to_string(&svg).unwrap();
    assert!(
        picture.starts_with("<svg") && picture.contains("success/B"),
        "{picture}"
    );
    // Two threads: the same report, byte for byte.
    let json2 = tmp.path().join("c2.json");
    check_paper("2", &json2, &tmp.path().join("c2.svg"));
    assert_eq!(
        std::fs::read(&json).unwrap(),
        std::fs::read(&json2).unwrap()
    );
}

#[test]
fn a_run_directory_is_checked_as_brids_own_data() {
    let tmp = tempfile::tempdir().unwrap();
    let run = tmp.path().join("run");
    let o = brids(&[
        "run",
        "A",
        "--seeds",
        "1",
        "--seed",
        "7",
        "--set",
        "experiment.episodes=4",
        "--out",
        s(&run),
        "--quiet",
        "--threads",
        "1",
    ]);
    assert!(o.status.success(), "{}", text(&o.stderr));
    let o = brids(&[
        "model",
        "check",
        "--data",
        s(&run),
        "--sims",
        "3",
        "--quiet",
    ]);
    assert!(o.status.success(), "{}", text(&o.stderr));
    let table = text(&o.stdout);
    assert!(
        table.contains("data run: 4 episodes, 0 trajectories ("),
        "{table}"
    );
    // brids' own records give end reasons too.
    assert!(table.contains("end/A/exhausted"), "{table}");
}

#[test]
fn bad_data_exit_2_naming_file_line_and_field() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    std::fs::write(
        dir.join("observations.toml"),
        "format = \"brids-observations\"\nversion = 1\noutcomes = \"o.csv\"\n",
    )
    .unwrap();
    std::fs::write(
        dir.join("o.csv"),
        "experiment,episode,success\nA,1,1\nA,2,yes\n",
    )
    .unwrap();
    let o = brids(&["model", "check", "--data", s(dir), "--sims", "2", "--quiet"]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o.stderr));
    let err = text(&o.stderr);
    assert!(
        err.contains("o.csv:3: success: `yes` is not 1, 0 or ?"),
        "{err}"
    );
    // A directory that is no data set at all.
    let empty = dir.join("empty");
    std::fs::create_dir(&empty).unwrap();
    let o = brids(&["model", "check", "--data", s(&empty), "--quiet"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        text(&o.stderr).contains("not a data set"),
        "{}",
        text(&o.stderr)
    );
}

#[test]
fn experiment_keeps_only_the_named_experiments_of_the_data() {
    let paper = format!("{ROOT}/data/paper");
    let o = brids(&[
        "model",
        "check",
        "--data",
        &paper,
        "--experiment",
        "A",
        "--experiment",
        "B",
        // The shipped fit of A and B (built in: found by its configs/ path from anywhere).
        "--beetle",
        "configs/beetles/paper-ab-outcomes.toml",
        "--sims",
        "2",
        "--quiet",
    ]);
    assert!(o.status.success(), "{}", text(&o.stderr));
    let table = text(&o.stdout);
    // 30 per-episode rows of A and 30 of B; Table 2's I–IV (10 + 32 + 32 + 30) are left out.
    assert!(
        table.contains("data paper: 60 episodes, 0 trajectories, imported"),
        "{table}"
    );
    assert!(
        table.contains("success/A ") && table.contains("success/B "),
        "{table}"
    );
    assert!(
        !table.contains("success/I") && !table.contains("/IV"),
        "{table}"
    );
    let o = brids(&[
        "model",
        "check",
        "--data",
        &paper,
        "--experiment",
        "V",
        "--quiet",
    ]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o.stderr));
    let err = text(&o.stderr);
    assert!(
        err.contains("--experiment V: not in the data, which hold A, B, I, II, III, IV"),
        "{err}"
    );
}
