//! `brids fis check | eval | surface | summary`, end to end through the binary.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn reward() -> PathBuf {
    root().join("configs/fis/reward.fcl")
}

fn brids(args: &[&str], stdin: Option<&str>) -> Output {
    let mut child = Command::new(env!("CARGO_BIN_EXE_brids"))
        .args(args)
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("the binary runs");
    {
        let mut pipe = child.stdin.take().unwrap();
        if let Some(s) = stdin {
            pipe.write_all(s.as_bytes()).unwrap();
        }
    }
    child.wait_with_output().unwrap()
}

fn text(b: &[u8]) -> String {
    String::from_utf8_lossy(b).into_owned()
}

#[test]
fn check_summarises_a_valid_file() {
    let out = brids(&["fis", "check", reward().to_str().unwrap()], None);
    assert!(out.status.success(), "{}", text(&out.stderr));
    let s = text(&out.stdout);
    assert!(s.contains("2 input(s), 1 output(s), 25 rule(s)"), "{s}");
    assert!(s.contains("VB       trapezoid(-10, -10, -6, -3)"), "{s}");
    assert!(
        s.contains("output reward in [-1, 1]: centroid (COG), exact, default 0"),
        "{s}"
    );
}

#[test]
fn check_lists_every_problem_and_exits_2() {
    let dir = tempfile::tempdir().unwrap();
    let bad = dir.path().join("bad.fcl");
    let fcl = std::fs::read_to_string(reward())
        .unwrap()
        .replace("TERM BD := trian -6 -3 0;", "TERM BD := trian 0 -3 -6;")
        .replace(
            "RULE 25 : IF d IS VB AND e IS VB THEN reward IS C;",
            "RULE 25 : IF d IS VB AND q IS VB THEN reward IS Z;",
        );
    std::fs::write(&bad, fcl).unwrap();
    let out = brids(&["fis", "check", bad.to_str().unwrap()], None);
    assert_eq!(out.status.code(), Some(2));
    let err = text(&out.stderr);
    assert!(err.contains("bad.fcl"), "{err}");
    assert!(err.contains("4 problem(s)"), "{err}");
    assert!(err.contains("term `BD` of `d`: triangle needs"), "{err}");
    assert!(err.contains("term `BD` of `e`: triangle needs"), "{err}");
    assert!(err.contains("unknown input variable `q`"), "{err}");
    assert!(err.contains("output `reward` has no term `Z`"), "{err}");
}

#[test]
fn eval_once_prints_inputs_memberships_and_output() {
    // d = 4, e = -2: -7/22, computed by hand in brids-fuzzy's tests
    let out = brids(
        &[
            "fis",
            "eval",
            reward().to_str().unwrap(),
            "--input",
            "d=4",
            "--input",
            "e=-2",
        ],
        None,
    );
    assert!(out.status.success(), "{}", text(&out.stderr));
    let s = text(&out.stdout);
    assert!(s.contains("d = 4: GD 0.666667, VG 0.333333"), "{s}");
    assert!(s.contains("e = -2: BD 0.666667, NM 0.333333"), "{s}");
    assert!(s.contains("reward = -0.31818181818"), "{s}");
    assert!(s.contains("activated: D 0.666667, C 0.333333"), "{s}");
    // clamping is reported
    let out = brids(
        &[
            "fis",
            "eval",
            reward().to_str().unwrap(),
            "--input",
            "d=25",
            "--input",
            "e=-10",
        ],
        None,
    );
    assert!(text(&out.stdout).contains("d = 25 (clamped to 10)"));
}

#[test]
fn eval_once_rejects_bad_inputs() {
    let f = reward();
    let f = f.to_str().unwrap();
    for (args, want) in [
        (vec!["--input", "d=1"], "missing --input for: e"),
        (
            vec!["--input", "d=1", "--input", "q=2"],
            "`q` is not an input",
        ),
        (vec!["--input", "d=x", "--input", "e=1"], "is not a number"),
        (vec!["--input", "d=1", "--input", "d=2"], "given twice"),
        (vec!["--input", "d=NaN", "--input", "e=1"], "NaN"),
    ] {
        let mut all = vec!["fis", "eval", f];
        all.extend(args);
        let out = brids(&all, None);
        assert_eq!(out.status.code(), Some(2), "{all:?}");
        assert!(
            text(&out.stderr).contains(want),
            "{all:?}: {}",
            text(&out.stderr)
        );
    }
}

fn grid_csv(swap: bool) -> String {
    let values = [-12.0, -10.0, -4.5, -2.0, 0.0, 1.5, 4.0, 7.5, 10.0];
    let mut s = String::from(if swap { "e,d\n" } else { "d,e\n" });
    for d in values {
        for e in values {
            if swap {
                s.push_str(&format!("{e},{d}\n"));
            } else {
                s.push_str(&format!("{d},{e}\n"));
            }
        }
    }
    s
}

#[test]
fn eval_csv_matches_the_golden_file() {
    let out = brids(
        &["fis", "eval", reward().to_str().unwrap()],
        Some(&grid_csv(false)),
    );
    assert!(out.status.success(), "{}", text(&out.stderr));
    let golden = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fis_golden/reward_grid.csv");
    if std::env::var_os("BRIDS_BLESS").is_some() {
        std::fs::write(&golden, &out.stdout).unwrap();
    }
    let want =
        std::fs::read_to_string(&golden).expect("golden file (regenerate with BRIDS_BLESS=1)");
    assert_eq!(text(&out.stdout), want);
    // hand-computed rows inside it: (0, 0) → 0; (4, -2) → -7/22; (1.5, 4.0)...
    let row = |d: &str, e: &str| -> f64 {
        let line = want
            .lines()
            .find(|l| l.starts_with(&format!("{d},{e},")))
            .unwrap();
        line.rsplit(',').next().unwrap().parse().unwrap()
    };
    assert_eq!(row("0", "0"), 0.0);
    assert!((row("4", "-2") + 7.0 / 22.0).abs() < 1e-12);
    // d = 10, e = -10: VG, VB → E = -5/6; d = -12 is clamped to -10: VB, e = 10 VG → E
    assert!((row("10", "-10") + 5.0 / 6.0).abs() < 1e-12);
    assert!((row("-12", "10") + 5.0 / 6.0).abs() < 1e-12);
}

#[test]
fn eval_csv_accepts_columns_in_any_order() {
    let a = text(
        &brids(
            &["fis", "eval", reward().to_str().unwrap()],
            Some(&grid_csv(false)),
        )
        .stdout,
    );
    let b = text(
        &brids(
            &["fis", "eval", reward().to_str().unwrap()],
            Some(&grid_csv(true)),
        )
        .stdout,
    );
    assert!(b.starts_with("e,d,reward\n"));
    // the same outputs, row for row
    for (la, lb) in a.lines().zip(b.lines()).skip(1) {
        let fa: Vec<&str> = la.split(',').collect();
        let fb: Vec<&str> = lb.split(',').collect();
        assert_eq!((fa[0], fa[1], fa[2]), (fb[1], fb[0], fb[2]));
    }
}

#[test]
fn eval_csv_leaves_the_field_empty_when_no_rule_fires() {
    let dir = tempfile::tempdir().unwrap();
    let f = dir.path().join("one.fcl");
    std::fs::write(
        &f,
        "FUNCTION_BLOCK one
VAR_INPUT x : REAL; END_VAR
VAR_OUTPUT y : REAL; END_VAR
FUZZIFY x
    RANGE := (0 .. 1);
    TERM lo := ramp 1 0;
END_FUZZIFY
DEFUZZIFY y
    RANGE := (0 .. 10);
    TERM a := trian 0 2 4;
END_DEFUZZIFY
RULEBLOCK r
    RULE 1 : IF x IS lo THEN y IS a;
END_RULEBLOCK
END_FUNCTION_BLOCK",
    )
    .unwrap();
    // lo(1) = 0: nothing fires; lo(0) = 1: a alone → its centroid 2
    let out = brids(&["fis", "eval", f.to_str().unwrap()], Some("x\n1\n0\n"));
    assert!(out.status.success(), "{}", text(&out.stderr));
    assert_eq!(text(&out.stdout), "x,y\n1,\n0,2\n");
}

#[test]
fn eval_csv_rejects_bad_tables() {
    let f = reward();
    let f = f.to_str().unwrap();
    for (csv, want) in [
        ("d\n1\n", "lacks input column(s): e"),
        ("d,e,q\n1,2,3\n", "column `q` is not an input"),
        (
            "d,e\n1,2\n3,oops\n",
            "CSV line 3: `oops` for `e` is not a number",
        ),
        ("d,e\n1,NaN\n", "is not a number"),
        ("d,d,e\n1,2,3\n", "appears twice"),
    ] {
        let out = brids(&["fis", "eval", f], Some(csv));
        assert_eq!(out.status.code(), Some(2), "{csv}");
        assert!(
            text(&out.stderr).contains(want),
            "{csv}: {}",
            text(&out.stderr)
        );
    }
}

#[test]
fn surface_writes_an_svg_heat_map() {
    let dir = tempfile::tempdir().unwrap();
    let svg = dir.path().join("reward.svg");
    let out = brids(
        &[
            "fis",
            "surface",
            reward().to_str().unwrap(),
            "--out",
            svg.to_str().unwrap(),
            "--cells",
            "40",
        ],
        None,
    );
    assert!(out.status.success(), "{}", text(&out.stderr));
    let s = std::fs::read_to_string(&svg).unwrap();
    assert!(s.starts_with("<svg xmlns=\"http://www.w3.org/2000/svg\""));
    assert!(s.trim_end().ends_with("</svg>"));
    assert!(s.contains(">reward over d and e<"));
    // term names of both axes and of the output (colour bar)
    for t in [">VB<", ">BD<", ">NM<", ">GD<", ">VG<", ">A<", ">E<"] {
        assert!(s.contains(t), "missing {t}");
    }
    // the corners take the colours of the table: top right (VG, VG → A, high) and top
    // left (VB, VG → E, low) differ
    assert!(s.matches("<rect").count() > 100);
    // bad axis
    let out = brids(
        &[
            "fis",
            "surface",
            reward().to_str().unwrap(),
            "--out",
            svg.to_str().unwrap(),
            "--x",
            "zz",
        ],
        None,
    );
    assert_eq!(out.status.code(), Some(2));
    assert!(text(&out.stderr).contains("`zz` is not an input"));
}

#[test]
fn summary_prints_the_reward_grid() {
    let out = brids(&["fis", "summary"], None);
    assert!(out.status.success(), "{}", text(&out.stderr));
    let s = text(&out.stdout);
    assert!(s.contains("Reward FIS of docs/PAPER.md §6"), "{s}");
    // the row e = 10 starts at d = -10 with E = -5/6 = -0.833 and ends with A = 0.833
    let row = s
        .lines()
        .find(|l| l.trim_start().starts_with("10 |"))
        .unwrap();
    assert!(
        row.contains("-0.833") && row.trim_end().ends_with("0.833"),
        "{row}"
    );
}

#[test]
fn summary_is_deterministic_and_times_only_when_asked() {
    // the summary once ended with "40401 evaluations on a 201x201 grid: N ns each", a
    // different N every run; now that goes to stderr with --timing only
    let out = brids(&["fis", "summary"], None);
    assert!(out.status.success(), "{}", text(&out.stderr));
    let golden = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fis_golden/reward_summary.txt");
    if std::env::var_os("BRIDS_BLESS").is_some() {
        std::fs::write(&golden, &out.stdout).unwrap();
    }
    let want =
        std::fs::read_to_string(&golden).expect("golden file (regenerate with BRIDS_BLESS=1)");
    assert_eq!(text(&out.stdout), want);
    assert!(!want.contains(" ns "), "{want}");
    assert_eq!(text(&out.stderr), "");
    let timed = brids(&["fis", "summary", "--timing"], None);
    assert_eq!(text(&timed.stdout), want);
    let err = text(&timed.stderr);
    assert!(
        err.starts_with("40401 evaluations on a 201x201 grid: ") && err.contains(" ns each"),
        "{err}"
    );
    // the CSV stream: the same rows with and without --timing, the timing on stderr
    let plain = brids(
        &["fis", "eval", reward().to_str().unwrap()],
        Some(&grid_csv(false)),
    );
    let timed = brids(
        &["fis", "eval", reward().to_str().unwrap(), "--timing"],
        Some(&grid_csv(false)),
    );
    assert_eq!(plain.stdout, timed.stdout);
    assert!(
        text(&timed.stderr).starts_with("81 rows in "),
        "{}",
        text(&timed.stderr)
    );
}

#[test]
fn summary_finds_the_shipped_reward_system_from_any_directory() {
    // the binary carries configs/ built in (brids_env::shipped): an empty directory
    // works; a local configs/fis/reward.fcl is used instead, and named
    let dir = tempfile::tempdir().unwrap();
    let run = |envs: &[(&str, &std::ffi::OsStr)]| {
        let mut c = Command::new(env!("CARGO_BIN_EXE_brids"));
        c.args(["fis", "summary"])
            .current_dir(dir.path())
            .env("HOME", dir.path())
            .env_remove("XDG_CONFIG_HOME")
            .env_remove("BRIDS_ROOT");
        for (k, v) in envs {
            c.env(k, v);
        }
        c.output().unwrap()
    };
    let out = run(&[]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    assert!(
        text(&out.stdout).starts_with("Reward FIS of docs/PAPER.md §6 (configs/fis/reward.fcl)")
    );
    // a broken local copy: exit 2, naming the file and that it shadows the built-in one
    let local = dir.path().join("root/configs/fis");
    std::fs::create_dir_all(&local).unwrap();
    std::fs::write(local.join("reward.fcl"), "FUNCTION_BLOCK x").unwrap();
    let out = run(&[("BRIDS_ROOT", dir.path().join("root").as_os_str())]);
    assert_eq!(out.status.code(), Some(2));
    let err = text(&out.stderr);
    assert!(
        err.contains("is used instead of the built-in configs/fis/reward.fcl (edited)")
            && err.contains("root/configs/fis/reward.fcl"),
        "{err}"
    );
}

/// `one.fcl`-like system: input x on `x_range` with a ramp over it, output y with
/// `y_body`, one rule.
fn write_system(dir: &Path, x_range: &str, ramp: &str, y_body: &str) -> PathBuf {
    let f = dir.join("wide.fcl");
    std::fs::write(
        &f,
        format!(
            "FUNCTION_BLOCK wide
VAR_INPUT x : REAL; z : REAL; END_VAR
VAR_OUTPUT y : REAL; END_VAR
FUZZIFY x
    RANGE := ({x_range});
    TERM hi := ramp {ramp};
END_FUZZIFY
FUZZIFY z
    RANGE := (0 .. 1);
    TERM any := trape 0 0 1 1;
END_FUZZIFY
DEFUZZIFY y
{y_body}
END_DEFUZZIFY
RULEBLOCK r
    RULE 1 : IF x IS hi AND z IS any THEN y IS a;
END_RULEBLOCK
END_FUNCTION_BLOCK"
        ),
    )
    .unwrap();
    f
}

#[test]
fn huge_universes_are_evaluated_checked_and_printed_short() {
    let dir = tempfile::tempdir().unwrap();
    // output near 1.4e154: "no rule fired" before, although the rule fires fully; the
    // triangle's centroid (0 + 7e153 + 1.4e154) / 3 = 7e153
    let f = write_system(
        dir.path(),
        "0 .. 1",
        "0 1",
        "    RANGE := (0 .. 1.4e154);\n    TERM a := trian 0 7e153 1.4e154;",
    );
    let f = f.to_str().unwrap();
    let out = brids(
        &["fis", "eval", f, "--input", "x=1", "--input", "z=0.5"],
        None,
    );
    assert!(out.status.success(), "{}", text(&out.stderr));
    let s = text(&out.stdout);
    assert!(s.contains("y = 7e153\n"), "{s}");
    // check lists the universe in short form, not 155 digits
    let s = text(&brids(&["fis", "check", f], None).stdout);
    assert!(
        s.contains("output y in [0, 1.4e154]: centroid (COG)"),
        "{s}"
    );
    assert!(s.contains("a        triangle(0, 7e153, 1.4e154)"), "{s}");
    // an input over ±1e308 is rejected at its RANGE line (NaN in the surface before)
    let f = write_system(
        dir.path(),
        "-1e308 .. 1e308",
        "-1e308 1e308",
        "    RANGE := (0 .. 10);\n    TERM a := trian 0 5 10;",
    );
    let svg = dir.path().join("w.svg");
    let out = brids(
        &[
            "fis",
            "surface",
            f.to_str().unwrap(),
            "--out",
            svg.to_str().unwrap(),
        ],
        None,
    );
    assert_eq!(out.status.code(), Some(2));
    let err = text(&out.stderr);
    assert!(
        err.contains("wide.fcl: 1 problem(s)")
            && err.contains("5:5: the RANGE and terms of `x` reach from -1e308 to 1e308"),
        "{err}"
    );
    assert!(!svg.exists());
    // ±8e307 is within reach: the surface has no NaN and short tick labels, the summary
    // short numbers (309-digit grid labels before)
    let f = write_system(
        dir.path(),
        "-8e307 .. 8e307",
        "-8e307 8e307",
        "    RANGE := (-1e300 .. 1e300);\n    TERM a := trian -1e300 5e299 1e300;",
    );
    let f = f.to_str().unwrap();
    let out = brids(
        &[
            "fis",
            "surface",
            f,
            "--out",
            svg.to_str().unwrap(),
            "--cells",
            "8",
        ],
        None,
    );
    assert!(out.status.success(), "{}", text(&out.stderr));
    let s = std::fs::read_to_string(&svg).unwrap();
    assert!(!s.contains("NaN") && !s.contains("inf"), "{s}");
    assert!(s.contains(">-5e307<") && s.contains(">5e307<"), "{s}");
    let out = brids(&["fis", "summary", f], None);
    assert!(out.status.success(), "{}", text(&out.stderr));
    let s = text(&out.stdout);
    assert!(s.lines().all(|l| l.len() < 120), "{s}");
    assert!(s.contains("-8.0e307") && s.contains("8.0e307"), "{s}");
    // input and output up to 1e308: the grid points (width · k overflowed to inf), the
    // table (columns widen for exponent form), the timing line (a 309-digit mean)
    let f = write_system(
        dir.path(),
        "0 .. 1e308",
        "0 1e308",
        "    RANGE := (0 .. 1e308);\n    TERM a := trian 0 1e308 1e308;",
    );
    let f = f.to_str().unwrap();
    // x = 1e308 fires `a` fully: its centroid (0 + 1e308 + 1e308) / 3
    let out = brids(
        &["fis", "eval", f, "--input", "x=1e308", "--input", "z=1"],
        None,
    );
    assert!(
        text(&out.stdout).contains("y = 6.666666666666667e307\n"),
        "{}",
        text(&out.stdout)
    );
    let out = brids(&["fis", "summary", f, "--timing"], None);
    assert!(out.status.success(), "{}", text(&out.stderr));
    let s = text(&out.stdout);
    assert!(
        !s.contains("inf") && s.lines().all(|l| l.len() < 120),
        "{s}"
    );
    // the top row: no rule fires at x = 0, then values up to the full triangle's centroid
    let top = s
        .lines()
        .find(|l| l.trim_start().starts_with("1 |"))
        .unwrap();
    let fields: Vec<&str> = top.split('|').nth(1).unwrap().split_whitespace().collect();
    assert_eq!(fields.len(), 9, "{top}");
    assert_eq!((fields[0], fields[8]), ("-", "6.67e307"), "{top}");
    let err = text(&out.stderr);
    assert!(
        err.len() < 100 && err.contains("mean output ") && !err.contains("inf"),
        "{err}"
    );
}
