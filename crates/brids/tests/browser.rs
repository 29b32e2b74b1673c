//! The replay and a run's index.html in a real browser: headless Chromium (Debian's
//! `chromium`) loads the files offline, the test reads the DOM after the scripts ran and
//! saves screenshots under the target directory.
//!
//! `.ci/run` installs chromium and sets BRIDS_BROWSER_TESTS=1, which makes a missing
//! browser a failure. Without that variable and without a browser, the tests say that
//! they were skipped.

use brids_lab::viewer::replay_html::quantised_pose;
use brids_lab::viewer::trace::read_trace_csv;
use brids_sim::trajectory::TrajPhase;
use std::path::{Path, PathBuf};
use std::process::Command;

fn brids(args: &[&str], cwd: &Path) {
    let out = Command::new(env!("CARGO_BIN_EXE_brids"))
        .args(args)
        .current_dir(cwd)
        .env("BRIDS_ROOT", concat!(env!("CARGO_MANIFEST_DIR"), "/../.."))
        .output()
        .expect("the binary runs");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
}

/// The browser, or `None` (with a note) when it is missing and not required.
fn browser() -> Option<PathBuf> {
    let path = std::env::var_os("PATH").unwrap_or_default();
    let found = ["chromium", "chromium-browser", "google-chrome"]
        .iter()
        .flat_map(|name| std::env::split_paths(&path).map(move |d| d.join(name)))
        .find(|p| p.is_file());
    match found {
        Some(p) => Some(p),
        None if std::env::var_os("BRIDS_BROWSER_TESTS").is_some() => {
            panic!(
                "BRIDS_BROWSER_TESTS is set but no chromium is on PATH (apt-get install -y chromium)"
            )
        }
        None => {
            eprintln!("browser test skipped: no chromium on PATH and BRIDS_BROWSER_TESTS unset");
            None
        }
    }
}

/// Runs headless Chromium on `url` with `extra` arguments (a fresh profile, no network
/// services) and returns its standard output.
fn chromium(bin: &Path, extra: &[&str], url: &str) -> String {
    let profile = tempfile::tempdir().unwrap();
    let out = Command::new(bin)
        .args([
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--disable-background-networking",
            "--disable-component-update",
            "--disable-sync",
            "--no-first-run",
            "--hide-scrollbars",
            "--virtual-time-budget=5000",
        ])
        .arg(format!("--user-data-dir={}", profile.path().display()))
        .args(extra)
        .arg(url)
        .output()
        .expect("chromium runs");
    assert!(
        out.status.success(),
        "chromium: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&out.stdout).into_owned()
}

fn url(p: &Path, hash: &str) -> String {
    format!("file://{}{hash}", p.canonicalize().unwrap().display())
}

/// The value of attribute `name` of the element whose start tag holds `id="ID"`.
fn attr(dom: &str, id: &str, name: &str) -> Option<String> {
    let start = dom.find(&format!("id=\"{id}\""))?;
    let tag_start = dom[..start].rfind('<')?;
    let tag = &dom[tag_start..tag_start + dom[tag_start..].find('>')?];
    let key = format!(" {name}=\"");
    let v = tag.find(&key)? + key.len();
    Some(tag[v..v + tag[v..].find('"')?].to_string())
}

fn screenshot(bin: &Path, file: &Path, name: &str, size: &str, hash: &str) {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("screenshots");
    std::fs::create_dir_all(&dir).unwrap();
    let png = dir.join(name);
    chromium(
        bin,
        &[
            &format!("--screenshot={}", png.display()),
            &format!("--window-size={size}"),
        ],
        &url(file, hash),
    );
    let len = std::fs::metadata(&png).map(|m| m.len()).unwrap_or(0);
    assert!(len > 10_000, "{}: {len} bytes", png.display());
    eprintln!("screenshot: {}", png.display());
}

#[test]
fn the_replay_plays_and_the_scrubber_moves_the_beetle_to_the_recorded_pose() {
    let Some(bin) = browser() else { return };
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    brids(
        &[
            "episode",
            "B",
            "--seed",
            "1",
            "--episode",
            "19",
            "--trace",
            "t.csv",
            "--html",
            "e.html",
        ],
        d,
    );
    let trace = read_trace_csv(&d.join("t.csv")).unwrap();
    let frames = &trace.frames;
    // A time halfway between two steps 0.125 s apart, past the middle of the episode.
    let j = (frames.len() / 2..frames.len() - 1)
        .find(|&i| frames[i + 1].time_s - frames[i].time_s > 0.1)
        .unwrap();
    let t = (frames[j].time_s + frames[j + 1].time_s) / 2.0;
    let html = d.join("e.html");
    let dom = chromium(&bin, &["--dump-dom"], &url(&html, &format!("#t={t:.3}")));
    assert_eq!(
        attr(&dom, "status", "data-ready").as_deref(),
        Some("1"),
        "the player did not start"
    );
    assert_eq!(attr(&dom, "status", "data-error"), None);
    assert!(
        dom.contains(r#"<p id="errors" role="alert"></p>"#),
        "script errors shown"
    );
    assert_eq!(
        attr(&dom, "status", "data-frames"),
        Some(frames.len().to_string())
    );
    assert_eq!(attr(&dom, "status", "data-frame"), Some(j.to_string()));
    // The beetle's pose at that step, as recorded (mm and whole degrees; the trace keeps
    // 3 decimals of a cm, so allow 1 mm or 1° of rounding).
    let b = &frames[j].beetles[0].pose;
    let want = quantised_pose(b.pos.x, b.pos.y, b.heading_rad);
    let got: Vec<i64> = attr(&dom, "status", "data-beetle")
        .unwrap()
        .split(',')
        .map(|v| v.parse().unwrap())
        .collect();
    let dh = (got[2] - want.2)
        .rem_euclid(360)
        .min((want.2 - got[2]).rem_euclid(360));
    assert!(
        (got[0] - want.0).abs() <= 1 && (got[1] - want.1).abs() <= 1 && dh <= 1,
        "{got:?} vs {want:?}"
    );
    // The SVG holds what the step shows: both robots placed, plumes as the pumps, the
    // iteration's two action points, the path so far.
    let it = frames[j].iteration - u32::from(frames[j].phase == TrajPhase::End);
    assert_eq!(attr(&dom, "status", "data-iteration"), Some(it.to_string()));
    assert_eq!(attr(&dom, "status", "data-points").as_deref(), Some("2"));
    for k in 0..2 {
        assert!(
            attr(&dom, &format!("robot{k}"), "transform")
                .unwrap()
                .starts_with("translate(")
        );
        let visible = if frames[j].robots[k].pump_on {
            "visible"
        } else {
            "hidden"
        };
        assert_eq!(
            attr(&dom, &format!("plume{k}"), "visibility").as_deref(),
            Some(visible)
        );
    }
    let trail = dom.split(r#"<g id="trail">"#).nth(1).unwrap();
    let points = trail
        .split("points=\"")
        .nth(1)
        .unwrap()
        .split('"')
        .next()
        .unwrap();
    assert_eq!(points.split_whitespace().count(), j + 1);
    // By step number too.
    let dom = chromium(&bin, &["--dump-dom"], &url(&html, "#frame=7"));
    assert_eq!(attr(&dom, "status", "data-frame").as_deref(), Some("7"));
    // Playing from a time moves on from the step at that time. The player's fallback
    // timer runs in the browser's virtual time (animation frames may not come at all
    // headless), so the 5 s budget plays about 25 s of the episode at the default 5×.
    let dom = chromium(
        &bin,
        &["--dump-dom"],
        &url(&html, &format!("#t={t:.3}&play")),
    );
    assert_eq!(attr(&dom, "status", "data-playing").as_deref(), Some("1"));
    let at: usize = attr(&dom, "status", "data-frame").unwrap().parse().unwrap();
    // 5 s × 5 = 25 s (seen: 25.2–25.3 s idle, 30.3 s at load average 14: the browser's
    // virtual clock runs on while a starved renderer catches up); the player shows the
    // last step at or before its clock, and a timer may fire late. What is tested is that
    // it plays at about 5× (1× would give 5 s, 10× 50 s), so 15–40 s.
    let played_s = frames[at].time_s - t;
    eprintln!("played {played_s:.2} s of the episode in the 5 s budget at 5×");
    assert!(
        (15.0..=40.0).contains(&played_s),
        "played {played_s:.2} s of the episode (step {j} to {at}) in a 5 s budget at 5×"
    );
    screenshot(&bin, &html, "replay.png", "1280,900", &format!("#t={t:.3}"));
}

#[test]
fn the_run_index_renders_with_its_replays() {
    let Some(bin) = browser() else { return };
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    brids(
        &["run", "A", "B", "--seeds", "2", "--out", "run", "--quiet"],
        d,
    );
    let index = d.join("run/index.html");
    let dom = chromium(&bin, &["--dump-dom"], &url(&index, ""));
    assert!(dom.contains("<h2>Table 2: success rate per experiment</h2>"));
    // Table 2, the figures and both policies are inline SVG documents.
    assert!(
        dom.matches("<svg").count() >= 6,
        "{} svg",
        dom.matches("<svg").count()
    );
    let link = dom
        .split("href=\"replays/")
        .nth(1)
        .unwrap()
        .split('"')
        .next()
        .unwrap();
    let replay = d.join("run/replays").join(link);
    let rdom = chromium(&bin, &["--dump-dom"], &url(&replay, "#t=1"));
    assert_eq!(attr(&rdom, "status", "data-ready").as_deref(), Some("1"));
    screenshot(&bin, &index, "index.png", "1280,2400", "");
}
