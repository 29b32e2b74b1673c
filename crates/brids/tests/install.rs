//! `cargo install --path crates/brids` gives a binary that works from any directory: run
//! from an empty one, it finds its presets, FIS files, arenas and rigs built in, writes
//! runs to `./runs`, records which built-in file (and its hash) a run used, writes the
//! shipped files out with `brids init`, and then names the local copies it uses instead.

use std::path::Path;
use std::process::{Command, Output};

/// "Installs" the binary under test into `root/bin` as `cargo install --path crates/brids`
/// does: a copy of the release binary cargo built for this test (default features unless
/// the test is built with more), so that nothing but the one file goes with it. A second
/// `cargo install` build here would cost minutes on CI's two cores and prove no more: the
/// installed binary is this one, its only link to the source tree is the compile-time path
/// that the lookup must no longer use (the records below say `built-in:`, not a path).
fn install(root: &Path) -> std::path::PathBuf {
    let bin = root.join("bin");
    std::fs::create_dir_all(&bin).unwrap();
    let dest = bin.join("brids");
    std::fs::copy(env!("CARGO_BIN_EXE_brids"), &dest).expect("copy the binary");
    dest
}

fn run(bin: &Path, cwd: &Path, args: &[&str]) -> Output {
    Command::new(bin)
        .args(args)
        .current_dir(cwd)
        .env("HOME", cwd)
        .env_remove("BRIDS_ROOT")
        .env_remove("XDG_CONFIG_HOME")
        .output()
        .expect("brids runs")
}

fn text(o: &Output) -> (String, String) {
    (
        String::from_utf8_lossy(&o.stdout).into_owned(),
        String::from_utf8_lossy(&o.stderr).into_owned(),
    )
}

#[test]
fn the_installed_binary_runs_from_an_empty_directory() {
    let prefix = tempfile::tempdir().unwrap();
    let bin = install(prefix.path());
    let work = tempfile::tempdir().unwrap();
    let cwd = work.path();

    // A run by name: built-in preset, FIS files and arena; the run goes to ./runs.
    let o = run(&bin, cwd, &["run", "B", "--seeds", "2", "--quiet"]);
    let (out, err) = text(&o);
    assert!(o.status.success(), "{out}{err}");
    assert!(out.contains("| B |"), "{out}");
    let runs: Vec<_> = std::fs::read_dir(cwd.join("runs"))
        .unwrap()
        .flatten()
        .collect();
    assert_eq!(runs.len(), 1, "one run directory under ./runs");
    let manifest = std::fs::read_to_string(runs[0].path().join("run.json")).unwrap();
    for used in [
        "built-in:configs/experiments/B.toml",
        "built-in:configs/fis/reward.fcl",
        "built-in:configs/fis/expertise.fcl",
        "built-in:configs/arena_v1.toml",
    ] {
        assert!(
            manifest.contains(used),
            "run.json records {used}:\n{manifest}"
        );
    }
    assert!(manifest.contains("fnv1a64"), "{manifest}");

    // A FIS file by name, then by the docs' configs/ path.
    for name in ["reward", "configs/fis/reward.fcl"] {
        let o = run(&bin, cwd, &["fis", "check", name]);
        let (out, err) = text(&o);
        assert!(o.status.success(), "{name}: {out}{err}");
        assert!(
            out.starts_with("built-in:configs/fis/reward.fcl: valid FCL"),
            "{out}"
        );
    }

    // Not found: exit 2, every place looked named.
    let o = run(&bin, cwd, &["fis", "check", "rewrd"]);
    let (_, err) = text(&o);
    assert_eq!(o.status.code(), Some(2), "{err}");
    for place in [
        "configs/fis/rewrd.fcl",
        ".config/brids/fis/rewrd.fcl",
        "built-in:configs/fis/rewrd.fcl",
        "built in: expertise, reward",
    ] {
        assert!(err.contains(place), "{place} in {err}");
    }

    // brids init writes the shipped files; the local copy is then used, and named.
    let o = run(&bin, cwd, &["init"]);
    let (out, err) = text(&o);
    assert!(o.status.success(), "{out}{err}");
    assert!(cwd.join("configs/experiments/B.toml").is_file());
    assert!(cwd.join("configs/rig/fake-lab.toml").is_file());
    let o = run(&bin, cwd, &["init"]);
    assert_eq!(o.status.code(), Some(2), "init refuses to overwrite");
    assert!(text(&o).1.contains("--force"), "{}", text(&o).1);
    assert!(run(&bin, cwd, &["init", "--force"]).status.success());
    let reward = cwd.join("configs/fis/reward.fcl");
    let edited = std::fs::read_to_string(&reward).unwrap().replacen(
        "FUNCTION_BLOCK",
        "(* edited *)\nFUNCTION_BLOCK",
        1,
    );
    std::fs::write(&reward, edited).unwrap();
    let o = run(&bin, cwd, &["fis", "check", "reward"]);
    let (out, err) = text(&o);
    assert!(o.status.success(), "{out}{err}");
    assert!(out.contains("configs/fis/reward.fcl: valid FCL") && !out.contains("built-in"));
    assert!(
        err.contains("is used instead of the built-in configs/fis/reward.fcl (edited)"),
        "{err}"
    );

    // A rig copied out of configs/rig/ still finds its arena (built in).
    let elsewhere = tempfile::tempdir().unwrap();
    let rig = elsewhere.path().join("my-rig.toml");
    std::fs::copy(cwd.join("configs/rig/fake-lab.toml"), &rig).unwrap();
    let fake = elsewhere.path().join("fake.toml");
    let o = run(
        &bin,
        elsewhere.path(),
        &[
            "fake-lab",
            "--rig",
            "my-rig.toml",
            "--write-rig",
            "fake.toml",
            "--duration-s",
            "0.5",
        ],
    );
    let (out, err) = text(&o);
    assert!(o.status.success(), "{out}{err}");
    let written = std::fs::read_to_string(fake).unwrap();
    assert!(
        written.contains("built-in:configs/arena_v1.toml"),
        "{written}"
    );
}
