//! The viewer: the episode picture against a golden file and by its structure, the
//! replay's data decoded back to the trace it came from, iterations and traces through
//! their files, policies.

use brids_env::{Arena, EndReason};
use brids_geom::{Pose, Vec2};
use brids_lab::preset::{self, Preset};
use brids_lab::viewer::policy_svg::{self, Policy};
use brids_lab::viewer::replay_html::{self, decode_column, quantised_pose};
use brids_lab::viewer::{
    self, EpisodeView, IterationRecord, RobotIteration, episode_svg, iterations_csv, trace,
};
use brids_sim::trajectory::{BeetleFrame, Frame, RobotFrame, TrajPhase};
use brids_sim::{Behaviour, Trajectory};
use std::path::Path;

fn load(name: &str) -> Preset {
    load_with(name, &[])
}

fn load_with(name: &str, sets: &[&str]) -> Preset {
    let root = preset::repo_root();
    let sets: Vec<brids_lab::overrides::Override> = sets
        .iter()
        .map(|s| brids_lab::overrides::Override::parse(s).unwrap())
        .collect();
    preset::load(&preset::find_preset(name, &root).unwrap(), &sets, &root).unwrap()
}

fn frame(
    t: f64,
    it: u32,
    phase: TrajPhase,
    robot: (f64, f64, f64, bool),
    beetle: (f64, f64, f64),
) -> Frame {
    Frame {
        time_s: t,
        iteration: it,
        phase,
        robots: vec![RobotFrame {
            pose: Pose::new(robot.0, robot.1, robot.2.to_radians()),
            pump_on: robot.3,
        }],
        beetles: vec![BeetleFrame {
            pose: Pose::new(beetle.0, beetle.1, beetle.2.to_radians()),
            behaviour: if robot.3 {
                Behaviour::Follow
            } else {
                Behaviour::Idle
            },
            fear: 0.0,
            adaptation: 0.25,
        }],
    }
}

/// A hand-made episode of two iterations: the robot drives to a point ahead of the
/// beetle, sprays, the beetle walks 2 cm toward it; then again, and the episode ends.
fn tiny_view() -> EpisodeView {
    use TrajPhase::*;
    let frames = vec![
        frame(0.0, 0, Start, (40.0, 20.0, 180.0, false), (24.0, 20.0, 0.0)),
        frame(
            0.125,
            0,
            Travel,
            (45.0, 20.0, 180.0, false),
            (24.0, 20.0, 0.0),
        ),
        frame(
            0.25,
            0,
            Travel,
            (50.0, 20.0, 180.0, false),
            (24.0, 20.0, 0.0),
        ),
        frame(
            0.375,
            0,
            Spray,
            (50.0, 20.0, 180.0, true),
            (25.0, 20.0, 0.0),
        ),
        frame(0.5, 0, Spray, (50.0, 20.0, 180.0, true), (26.0, 20.0, 0.0)),
        frame(0.5, 1, End, (50.0, 20.0, 180.0, false), (26.0, 20.0, 0.0)),
        frame(
            0.625,
            1,
            Travel,
            (52.0, 22.0, 90.0, false),
            (26.0, 20.0, 10.0),
        ),
        frame(0.75, 1, Spray, (52.0, 22.0, 90.0, true), (27.0, 21.0, 20.0)),
        frame(0.75, 2, End, (52.0, 22.0, 90.0, false), (27.0, 21.0, 20.0)),
    ];
    let it = |i: u32, start: f64, beetle: Pose, point: Vec2, reward: f64, end| IterationRecord {
        iteration: i,
        start_s: start,
        travel_s: 0.25,
        spray_s: 0.25,
        field: 0,
        subgoal: Vec2::new(30.0, 67.5),
        beetle,
        state: Some(2),
        alpha: Some(0.85),
        epsilon: Some(0.3),
        d_cm: Some(1.0),
        shocks: 0,
        end,
        robots: vec![RobotIteration {
            action: Some(1),
            point,
            clamped: i == 1,
            arrived: true,
            reward: Some(reward),
            e_cm: Some(2.0),
        }],
    };
    EpisodeView {
        title: "tiny · replication 0 · episode 1 · beetle 1".into(),
        arena: Arena::v1(),
        actions: Some(brids_geom::ActionSet::paper24()),
        encoding: Some(brids_learn::StateEncoding::Paper),
        trajectory: Trajectory {
            n_robots: 1,
            n_beetles: 1,
            frames,
        },
        iterations: vec![
            it(
                0,
                0.0,
                Pose::new(24.0, 20.0, 0.0),
                Vec2::new(50.0, 20.0),
                0.5,
                None,
            ),
            it(
                1,
                0.5,
                Pose::new(26.0, 20.0, 0.0),
                Vec2::new(52.0, 22.0),
                -0.25,
                Some(EndReason::IterationCap),
            ),
        ],
        derived: false,
    }
}

fn golden(name: &str, text: &str) {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/viewer_golden")
        .join(name);
    if std::env::var_os("BRIDS_BLESS").is_some() {
        std::fs::create_dir_all(path.parent().unwrap()).unwrap();
        std::fs::write(&path, text).unwrap();
    }
    let want = std::fs::read_to_string(&path).expect("golden file (regenerate with BRIDS_BLESS=1)");
    assert!(
        want == text,
        "{} differs from the golden file (BRIDS_BLESS=1 rewrites it after you have looked)",
        path.display()
    );
}

#[test]
fn tiny_episode_svg_matches_the_golden_file() {
    let svg = episode_svg::episode_svg(&tiny_view(), 2);
    golden("tiny_episode.svg", &svg);
}

#[test]
fn tiny_episode_svg_by_hand() {
    let svg = episode_svg::episode_svg(&tiny_view(), 2);
    // Arena to scale: 120 × 90 cm into 720 × 540 px is 6 px/cm, the platform's
    // top-left corner at (16, 60).
    assert!(
        svg.contains(r##"<rect x="16.0" y="60.0" width="720.0" height="540.0" fill="#ffffff"/>"##),
        "{svg}"
    );
    // The divider wall (60, 0)–(60, 45): x = 16 + 360 = 376, y from 60 + 540 = 600 to
    // 60 + 45·6 = 330.
    assert!(svg.contains(r##"<line x1="376.0" y1="600.0" x2="376.0" y2="330.0" stroke="#333""##));
    // The goal disc: centre (96, 22.5) → (592, 465), radius 10 cm = 60 px.
    assert!(svg.contains(r#"<circle cx="592.0" cy="465.0" r="60.0""#));
    // Two iterations: two heading arrows, two action points, two reward bars, two
    // frames; the second point was replaced (hollow).
    assert_eq!(svg.matches(r#"class="heading""#).count(), 2);
    assert_eq!(svg.matches(r#"<circle class="point""#).count(), 2);
    assert_eq!(svg.matches(r#"class="reward""#).count(), 2);
    assert_eq!(svg.matches(r#"<g class="frame">"#).count(), 2);
    assert!(svg.contains(r#"<circle class="point" cx="328.0" cy="468.0" r="3.5" fill="white""#));
    // Beetle path of iteration 1: x 24, 25, 26 at y 20 → px 160, 166, 172 at y 480
    // (the repeated 24 and the end frame's 26 are dropped).
    assert!(
        svg.contains(r#"points="160.0,480.0 166.0,480.0 172.0,480.0""#),
        "{svg}"
    );
    assert!(svg.contains("failure (iteration cap) after 2 iterations, 1 s"));
}

#[test]
fn real_episode_svg_structure() {
    let rec = viewer::record_episode(&load("B"), 1, 0, 4).unwrap();
    let view = rec.view();
    let n = view.iterations.len();
    assert_eq!(n as u32, rec.record.iterations);
    let svg = episode_svg::episode_svg(&view, 6);
    assert_eq!(svg.matches(r#"class="heading""#).count(), n);
    assert_eq!(svg.matches(r#"<circle class="point""#).count(), 2 * n);
    assert_eq!(svg.matches(r#"<g class="frame">"#).count(), 6.min(n));
    // Every point of the beetle's path is a recorded position, mapped at 6 px/cm.
    let map = |p: Vec2| (16.0 + 6.0 * p.x, 60.0 + 6.0 * (90.0 - p.y));
    let recorded: Vec<(f64, f64)> = rec
        .trajectory
        .frames
        .iter()
        .map(|f| map(f.beetles[0].pose.pos))
        .collect();
    let path = svg
        .split(r#"<g class="beetle-path">"#)
        .nth(1)
        .unwrap()
        .split("</g>")
        .next()
        .unwrap();
    let mut count = 0;
    for pts in path.split("points=\"").skip(1) {
        for xy in pts.split('"').next().unwrap().split(' ') {
            let (x, y) = xy.split_once(',').unwrap();
            let (x, y): (f64, f64) = (x.parse().unwrap(), y.parse().unwrap());
            assert!(
                recorded
                    .iter()
                    .any(|r| (r.0 - x).abs() <= 0.051 && (r.1 - y).abs() <= 0.051),
                "{x},{y}"
            );
            count += 1;
        }
    }
    assert!(count > n, "{count} path points for {n} iterations");
    assert!(svg.contains(&view.outcome()));
}

/// Decodes the replay's columns and checks every frame against `traj` at the replay's
/// precision (time in ms, positions in mm, headings in whole degrees).
fn assert_replay_equals(html: &str, traj: &Trajectory) {
    let data = replay_html::data_block(html).expect("a data block");
    assert_eq!(data["frames"].as_u64(), Some(traj.frames.len() as u64));
    let col = |name: &str| decode_column(data["cols"][name].as_str().unwrap()).unwrap();
    let (t, it, ph) = (col("t"), col("it"), col("ph"));
    for (i, f) in traj.frames.iter().enumerate() {
        assert_eq!(t[i], (f.time_s * 1000.0).round() as i64, "frame {i}");
        assert_eq!(
            (it[i], ph[i]),
            (f.iteration as i64, f.phase as i64),
            "frame {i}"
        );
    }
    for k in 0..traj.n_robots {
        let (x, y, h, p) = (
            col(&format!("r{k}_x")),
            col(&format!("r{k}_y")),
            col(&format!("r{k}_h")),
            col(&format!("r{k}_p")),
        );
        for (i, f) in traj.frames.iter().enumerate() {
            let r = &f.robots[k];
            let want = quantised_pose(r.pose.pos.x, r.pose.pos.y, r.pose.heading_rad);
            assert_eq!(
                (x[i], y[i], h[i].rem_euclid(360)),
                want,
                "robot {k} frame {i}"
            );
            assert_eq!(p[i], r.pump_on as i64);
        }
    }
    for b in 0..traj.n_beetles {
        let (x, y, h, s) = (
            col(&format!("b{b}_x")),
            col(&format!("b{b}_y")),
            col(&format!("b{b}_h")),
            col(&format!("b{b}_s")),
        );
        for (i, f) in traj.frames.iter().enumerate() {
            let be = &f.beetles[b];
            let want = quantised_pose(be.pose.pos.x, be.pose.pos.y, be.pose.heading_rad);
            assert_eq!(
                (x[i], y[i], h[i].rem_euclid(360)),
                want,
                "beetle {b} frame {i}"
            );
            assert_eq!(s[i], be.behaviour.code() as i64);
        }
    }
}

#[test]
fn replay_data_decodes_to_the_trace_it_came_from() {
    let tmp = tempfile::tempdir().unwrap();
    let rec = viewer::record_episode(&load("B"), 1, 0, 19).unwrap();
    // Straight from the simulator.
    let html = replay_html::replay_html(&rec.view());
    assert_replay_equals(&html, &rec.trajectory);
    assert_eq!(
        replay_html::data_block(&html).unwrap()["iters"]
            .as_array()
            .unwrap()
            .len(),
        rec.iterations.len()
    );
    // Through the trace and iterations files, as `brids replay trace.csv` reads them.
    let tr = tmp.path().join("t.csv");
    let its = tmp.path().join("it.csv");
    trace::write_trace_csv(&tr, &rec.trajectory).unwrap();
    std::fs::write(&its, iterations_csv(&rec.iterations)).unwrap();
    let view = EpisodeView::from_files(&tr, Some(&its), Arena::v1()).unwrap();
    let from_file = trace::read_trace_csv(&tr).unwrap();
    let html = replay_html::replay_html(&view);
    assert_replay_equals(&html, &from_file);
    assert_eq!(view.end(), rec.iterations.last().unwrap().end);
    // Self-contained: nothing is fetched.
    for needle in ["http://", "https://", "src=", "<link", "import(", "fetch("] {
        let hits: Vec<&str> = html.matches(needle).collect();
        let allowed =
            needle == "http://" && html.matches("http://www.w3.org/2000/svg").count() == hits.len();
        assert!(hits.is_empty() || allowed, "{needle} in the replay");
    }
}

#[test]
fn a_trace_alone_gives_estimated_iterations() {
    let tmp = tempfile::tempdir().unwrap();
    let rec = viewer::record_episode(&load("operator"), 1, 0, 1).unwrap();
    let tr = tmp.path().join("t.csv");
    trace::write_trace_csv(&tr, &rec.trajectory).unwrap();
    let view = EpisodeView::from_files(&tr, None, Arena::v1()).unwrap();
    assert!(view.derived);
    assert_eq!(view.iterations.len(), rec.iterations.len());
    for (d, r) in view.iterations.iter().zip(&rec.iterations) {
        // Start times and the beetle's start pose come from the trace (2 decimals in s,
        // 3 in cm); travel ends where the robot stood at its last travel step.
        assert!(
            (d.start_s - r.start_s).abs() < 0.01,
            "{} {}",
            d.start_s,
            r.start_s
        );
        assert!(d.beetle.pos.dist(r.beetle.pos) < 0.01);
        assert_eq!(d.field, r.field);
        assert!(d.robots[0].action.is_none() && d.robots[0].reward.is_none());
    }
    // Only success, restricted zone and leaving the platform show in a pose.
    let end = rec.iterations.last().unwrap().end.unwrap();
    let seen = view.end();
    if matches!(end, EndReason::Success | EndReason::RestrictedZone) {
        assert_eq!(seen, Some(end));
    } else {
        assert_eq!(seen, None);
    }
    // An iterations file that does not fit the trace is refused, naming both.
    let its = tmp.path().join("it.csv");
    std::fs::write(&its, iterations_csv(&rec.iterations[..1])).unwrap();
    let err = EpisodeView::from_files(&tr, Some(&its), Arena::v1())
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("it.csv") && err.contains("t.csv") && err.contains("1 iterations"),
        "{err}"
    );
}

#[test]
fn iteration_records_agree_with_the_episode() {
    let rec = viewer::record_episode(&load("A"), 1, 0, 5).unwrap();
    let its = &rec.iterations;
    assert_eq!(its.len() as u32, rec.record.iterations);
    for (i, it) in its.iter().enumerate() {
        assert_eq!(it.iteration as usize, i);
        assert_eq!(it.robots.len(), 2);
        assert!(
            it.robots
                .iter()
                .all(|r| r.reward.is_some() && r.action.is_some())
        );
        // The record rounds α to 1e-9.
        assert!((it.alpha.unwrap() - rec.record.alpha.unwrap()).abs() < 1e-9);
        if i > 0 {
            // Iterations follow each other without a gap.
            assert!((its[i - 1].end_s() - it.start_s).abs() < 1e-9);
        }
        assert_eq!(it.end.is_some(), i + 1 == its.len());
    }
    assert!((its.last().unwrap().end_s() - rec.record.lap_time_s).abs() < 1e-3);
    assert_eq!(its.last().unwrap().end, Some(rec.record.reason));
}

#[test]
fn policy_of_a_state_file_and_of_a_replay_agree() {
    let tmp = tempfile::tempdir().unwrap();
    let rec = viewer::record_episode(&load("B"), 1, 0, 30).unwrap();
    let from_run = rec.policy("B".into()).unwrap();
    let path = tmp.path().join("learner.json");
    rec.learner.as_ref().unwrap().save(&path).unwrap();
    let from_file = Policy::from_state_file(&path).unwrap();
    assert_eq!(from_file.q, from_run.q);
    assert_eq!(from_file.actions, from_run.actions);
    assert_eq!(from_file.episodes_completed, 30);
    let svg = policy_svg::policy_svg(&from_run);
    // B shares: both robots' tables are equal, so one row of 4 field panels.
    assert_eq!(policy_svg::robot_groups(&from_run.q), vec![vec![0, 1]]);
    assert_eq!(svg.matches(r#"class="policy-panel""#).count(), 4);
    // One cell per state and field, an arrow in each visited one.
    let states = 4 * 64;
    let unvisited = svg.matches(r#"class="state unvisited""#).count();
    assert_eq!(svg.matches(r#"<g class="state"#).count(), states);
    assert_eq!(svg.matches(r#"class="best""#).count(), states - unvisited);
    assert!(unvisited > 0 && unvisited < states);
    // A, without sharing: two rows.
    let a = viewer::record_episode(&load("A"), 1, 0, 30).unwrap();
    let pa = a.policy("A".into()).unwrap();
    assert_eq!(policy_svg::robot_groups(&pa.q), vec![vec![0], vec![1]]);
    // A malformed state file: an error naming the file.
    std::fs::write(&path, "{\"format\": \"brids-learner-state\", \"q\": 3}").unwrap();
    let err = Policy::from_state_file(&path).unwrap_err();
    assert!(
        err.is_usage() && err.to_string().contains("learner.json"),
        "{err}"
    );
}

#[test]
fn a_bandits_policy_from_a_replay_and_from_its_state_file() {
    let tmp = tempfile::tempdir().unwrap();
    let rec = viewer::record_episode(&load("B+hold"), 1, 0, 30).unwrap();
    assert!(rec.learner.is_none());
    let state = rec.bandit.as_ref().expect("a bandit's state");
    let from_run = rec.policy("B+hold".into()).unwrap();
    let path = tmp.path().join("bandit.json");
    state.save(&path).unwrap();
    let from_file = Policy::from_state_file(&path).unwrap();
    assert_eq!(from_file.q, from_run.q);
    assert_eq!(from_file.episodes_completed, 30);
    // One pooled table over every field: one panel of 8 bearing sectors × 24 points,
    // valued by the posterior means the learner keeps.
    let sh = from_run.q.shape();
    assert_eq!((sh.robots, sh.fields, sh.states, sh.actions), (1, 1, 8, 24));
    assert_eq!(
        from_run.q.row(0, 0, 3),
        &state.posterior_means_cm()[3 * 24..4 * 24]
    );
    let svg = policy_svg::policy_svg(&from_run);
    assert_eq!(svg.matches(r#"class="policy-panel""#).count(), 1);
    assert_eq!(svg.matches(r#"<g class="state"#).count(), 8);
    assert!(svg.contains("all robots (one pooled table)"), "{svg}");
    assert!(svg.contains("all fields (one table)"));
    // The Hold episodes' tally, as the state holds it, 30 episodes in all.
    let [(acted, _), (held, _)] = state.episode_modes();
    assert_eq!(acted + held, 30.0);
    assert!(svg.contains(&format!("acted in {acted} episodes")), "{svg}");
    assert!(svg.contains(&format!("held in {held} (")));
    // Without pooling or sharing fields: a row per robot, a panel per field.
    let rec = viewer::record_episode(
        &load_with(
            "B+",
            &["bandit.pool_robots=false", "bandit.share_fields=false"],
        ),
        1,
        0,
        3,
    )
    .unwrap();
    let p = rec.policy("B+ apart".into()).unwrap();
    let sh = p.q.shape();
    assert_eq!((sh.robots, sh.fields), (2, 4));
    assert_eq!(p.field_names.len(), 4);
}
