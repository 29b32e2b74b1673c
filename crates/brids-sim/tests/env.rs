//! End-to-end behaviour of the environment: determinism, the behaviour digest, the API's
//! contracts (errors, masks, clamping, end reasons) and trajectories.

use brids_env::{Actor, Arena, EndReason, OperatorPolicy, Scripted, ScriptedPolicy};
use brids_geom::{ActionSet, Pose, Vec2, deg};
use brids_sim::{BeetleTraits, Env, SimConfig, SimError, SimParams, Trajectory, run_scripted};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

fn traits(seed: u64) -> BeetleTraits {
    BeetleTraits::draw(
        SimParams::default().beetle(),
        &mut ChaCha8Rng::seed_from_u64(seed),
    )
}

fn run_recorded(
    n_robots: usize,
    beetles: &[BeetleTraits],
    seed: u64,
    policy: &ScriptedPolicy,
    max_it: u32,
) -> (Trajectory, Vec<EndReason>) {
    let mut cfg = SimConfig::default();
    cfg.episode.max_iterations = max_it;
    let params = cfg.validate("test").unwrap();
    let mut env = Env::new(Arena::v1(), params, n_robots, ActionSet::paper24()).unwrap();
    env.set_recording(true);
    let s = run_scripted(&mut env, policy, seed, beetles).unwrap();
    (env.take_trajectory().unwrap(), vec![s.end])
}

/// The short mixed scenario guarded by the digest: one operator episode with one robot,
/// one random episode with two robots and two beetles, 8 iterations at most each.
fn mixed_scenario_digest() -> u64 {
    let mut h = brids_sim::Fnv1a::default();
    let (t, _) = run_recorded(
        1,
        &[traits(1)],
        5,
        &ScriptedPolicy::Operator(OperatorPolicy::new(26.0)),
        8,
    );
    t.hash_into(&mut h);
    let (t, _) = run_recorded(2, &[traits(2), traits(3)], 11, &ScriptedPolicy::Random, 8);
    t.hash_into(&mut h);
    h.finish()
}

/// Re-mint with `BRIDS_REMINT=1 cargo test -p brids-sim --release --test env digest -- --nocapture`.
const MIXED_SCENARIO_DIGEST: u64 = 0x723b31551ab6b1ab;

#[test]
fn behaviour_digest_is_unchanged() {
    let d = mixed_scenario_digest();
    if std::env::var("BRIDS_REMINT").is_ok() {
        println!("new digest: const MIXED_SCENARIO_DIGEST: u64 = {d:#018x};");
        return;
    }
    assert_eq!(
        d, MIXED_SCENARIO_DIGEST,
        "the simulator's behaviour changed (digest {d:#018x}). If the change is intended: \
         bump MODEL_VERSION (crates/brids-sim/src/lib.rs and docs/MODEL.md), add a change-log \
         entry to docs/MODEL.md, and re-mint with \
         `BRIDS_REMINT=1 cargo test -p brids-sim --release --test env digest -- --nocapture`, \
         pasting the printed constant into crates/brids-sim/tests/env.rs. \
         (Every transcendental function and random draw comes from compiled-in code, \
         brids-geom's trig and brids-env's draw, so the digest is the same on every platform.)"
    );
}

#[test]
fn one_seed_gives_identical_trajectories_and_another_differs() {
    let p = ScriptedPolicy::Random;
    let (a, ea) = run_recorded(2, &[traits(7)], 42, &p, 70);
    let (b, eb) = run_recorded(2, &[traits(7)], 42, &p, 70);
    assert_eq!(ea, eb);
    assert_eq!(a, b);
    assert!(a.frames.len() > 100);
    let (c, _) = run_recorded(2, &[traits(7)], 43, &p, 70);
    assert_ne!(a.digest(), c.digest());
    // Re-using one Env for several episodes gives the same as a fresh one.
    let params = SimParams::default();
    let mut env = Env::new(Arena::v1(), params, 2, ActionSet::paper24()).unwrap();
    env.set_recording(true);
    run_scripted(&mut env, &p, 99, &[traits(8)]).unwrap();
    run_scripted(&mut env, &p, 42, &[traits(7)]).unwrap();
    assert_eq!(env.take_trajectory().unwrap(), a);
}

fn env1() -> Env {
    Env::new(Arena::v1(), SimParams::default(), 1, ActionSet::paper24()).unwrap()
}

#[test]
fn bad_calls_are_errors_not_panics() {
    assert!(matches!(
        Env::new(Arena::v1(), SimParams::default(), 0, ActionSet::paper24()),
        Err(SimError::BadCall(_))
    ));
    let mut env = env1();
    assert!(matches!(env.step(&[0]), Err(SimError::BadCall(_))));
    assert!(matches!(env.reset(1, &[]), Err(SimError::BadCall(_))));
    env.reset(1, &[traits(1)]).unwrap();
    assert!(matches!(env.step(&[0, 1]), Err(SimError::BadCall(_))));
    assert!(matches!(env.step(&[24]), Err(SimError::BadCall(_))));
    // Run to the end, then one more step is refused.
    let mut cfg = SimConfig::default();
    cfg.episode.max_iterations = 1;
    let mut env = Env::new(
        Arena::v1(),
        cfg.validate("t").unwrap(),
        1,
        ActionSet::paper24(),
    )
    .unwrap();
    env.reset(1, &[traits(1)]).unwrap();
    let s = env.step(&[0]).unwrap();
    assert!(!s.status.is_running());
    assert!(matches!(env.step(&[0]), Err(SimError::EpisodeOver)));
}

#[test]
fn reset_places_everything_by_the_arena_rules() {
    let mut env = Env::new(Arena::v1(), SimParams::default(), 2, ActionSet::paper24()).unwrap();
    for seed in 0..200 {
        let obs = env.reset(seed, &[traits(seed)]).unwrap();
        let b = obs.now.beetles[0].pose.pos;
        // (24, 20) ± 3 cm.
        assert!(
            (b.x - 24.0).abs() <= 3.0 && (b.y - 20.0).abs() <= 3.0,
            "{b:?}"
        );
        assert_eq!(obs.now.beetles[0].field, 0);
        assert_eq!(obs.now.beetles[0].subgoal, Vec2::new(30.0, 67.5));
        assert_eq!((obs.iteration, obs.now.time_s), (0, 0.0));
        let (r0, r1) = (obs.now.robots[0].pos, obs.now.robots[1].pos);
        for r in [r0, r1] {
            assert!(r.x <= 60.0 && r.y <= 45.0, "robot outside area1: {r:?}");
            assert!(r.dist(b) >= 30.0 && env.arena().point_feasible(r, 6.0));
        }
        assert!(r0.dist(r1) >= 15.0);
        assert_eq!(obs.feasible.len(), 2);
        assert_eq!(obs.feasible[0], obs.feasible[1]);
    }
}

#[test]
fn feasibility_mask_matches_hand_geometry() {
    let mut env = env1();
    let mut obs = env.reset(3, &[traits(3)]).unwrap();
    // Recompute by hand for the reset pose: point = beetle + d·(cos, sin)(h + 45°·dir).
    let b = obs.now.beetles[0].pose;
    let set = ActionSet::paper24();
    for a in 0..24 {
        let (dir, d) = set.decompose(a);
        let ang = b.heading_rad + deg(45.0 * dir as f64);
        let p = Vec2::new(b.pos.x + d * ang.cos(), b.pos.y + d * ang.sin());
        let inside = p.x >= 6.0 && p.x <= 114.0 && p.y >= 6.0 && p.y <= 84.0;
        let near_divider =
            brids_geom::point_segment_distance(p, Vec2::new(60.0, 0.0), Vec2::new(60.0, 45.0))
                < 6.0;
        let restricted = (56.0..=64.0).contains(&p.x) && (0.0..=40.0).contains(&p.y);
        // Line of sight: the beetle–point segment must not cross the divider x = 60, y ≤ 45.
        let crosses = (b.pos.x - 60.0) * (p.x - 60.0) < 0.0 && {
            let t = (60.0 - b.pos.x) / (p.x - b.pos.x);
            b.pos.y + t * (p.y - b.pos.y) <= 45.0
        };
        let restricted = restricted || crosses;
        assert_eq!(
            obs.feasible[0][a],
            inside && !near_divider && !restricted,
            "action {a} at {p:?}"
        );
    }
    // The beetle starts near the bottom-left corner, so some points are off the platform.
    assert!(obs.feasible[0].iter().any(|f| !f));
    obs.feasible[0].fill(true);
}

#[test]
fn infeasible_actions_are_clamped_to_the_nearest_feasible_point() {
    let mut env = env1();
    let obs = env.reset(3, &[traits(3)]).unwrap();
    let bad = (0..24)
        .find(|&a| !obs.feasible[0][a])
        .expect("start is near a corner");
    let step = env.step(&[bad]).unwrap();
    assert!(step.clamped[0]);
    let set = ActionSet::paper24();
    let b = obs.now.beetles[0].pose;
    let wanted = set.point(&b, bad);
    let best = (0..24)
        .filter(|&a| obs.feasible[0][a])
        .map(|a| set.point(&b, a))
        .min_by(|p, q| p.dist(wanted).total_cmp(&q.dist(wanted)))
        .unwrap();
    assert_eq!(step.targets[0], best);
}

/// The docs/PAPER.md §13 operator at 26 cm with its generator seeded from `seed`.
fn operator(seed: u64) -> Scripted {
    let mut op = Scripted::operator(OperatorPolicy::new(26.0), ActionSet::paper24(), 15.0);
    let Ok(()) = op.start_episode(seed);
    op
}

#[test]
fn iteration_timeline_and_end_flags() {
    let mut env = env1();
    let mut obs = env.reset(5, &[traits(5)]).unwrap();
    let mut op = operator(1);
    let mut a = [0];
    loop {
        let Ok(()) = op.act(&obs, &mut a);
        let s = env.step(&a).unwrap();
        // t_s − start = travel; t_e − t_s = spray (8 s unless the episode ended).
        assert!((s.t_s.time_s - obs.now.time_s - s.travel_s).abs() < 1e-9);
        assert!((s.t_e().time_s - s.t_s.time_s - s.spray_s).abs() < 1e-9);
        if !s.status.is_terminated() {
            assert!((s.spray_s - 8.0).abs() < 1e-9, "{}", s.spray_s);
        }
        assert!(s.travel_s <= 20.0 + 1e-9);
        assert_eq!(s.observation.iteration, obs.iteration + 1);
        // At t_s the fields are those the iteration started with.
        assert_eq!(s.t_s.beetles[0].field, obs.now.beetles[0].field);
        assert_eq!(s.t_s.beetles[0].subgoal, obs.now.beetles[0].subgoal);
        // The status and the end reason say the same thing.
        assert_eq!(
            s.status.end_reason().map(|e| e.status()),
            (!s.status.is_running()).then_some(s.status)
        );
        obs = s.observation;
        if !s.status.is_running() {
            break;
        }
    }
}

#[test]
fn a_beetle_that_never_follows_is_exhausted_or_capped() {
    // An unmotivated, never-waking beetle: it cannot move, so after 10 iterations the
    // exhaustion rule ends the episode (docs/PAPER.md §9).
    let mut t = traits(1);
    t.motivated = false;
    t.rho = 0.0;
    t.tau_wake_s = 1e9;
    let mut cfg = SimConfig::default();
    cfg.beetle.start_hidden_prob = 1.0;
    let mut env = Env::new(
        Arena::v1(),
        cfg.validate("t").unwrap(),
        1,
        ActionSet::paper24(),
    )
    .unwrap();
    let s = run_scripted(
        &mut env,
        &ScriptedPolicy::Operator(OperatorPolicy::new(26.0)),
        4,
        &[t],
    )
    .unwrap();
    assert_eq!(s.end, EndReason::Exhausted);
    assert_eq!(s.iterations, 10);
    // With exhaustion off (needs 100 still iterations), the 70-iteration cap ends it.
    cfg.episode.exhausted_iterations = 100;
    let mut env = Env::new(
        Arena::v1(),
        cfg.validate("t").unwrap(),
        1,
        ActionSet::paper24(),
    )
    .unwrap();
    let s = run_scripted(
        &mut env,
        &ScriptedPolicy::Operator(OperatorPolicy::new(26.0)),
        4,
        &[t],
    )
    .unwrap();
    assert_eq!(s.end, EndReason::IterationCap);
    assert_eq!(s.iterations, 70);
    // And a 100 s time cap comes first: iterations take ≥ 8 s, so it hits within 13.
    cfg.episode.max_time_s = 100.0;
    let mut env = Env::new(
        Arena::v1(),
        cfg.validate("t").unwrap(),
        1,
        ActionSet::paper24(),
    )
    .unwrap();
    let s = run_scripted(
        &mut env,
        &ScriptedPolicy::Operator(OperatorPolicy::new(26.0)),
        4,
        &[t],
    )
    .unwrap();
    assert_eq!(s.end, EndReason::TimeCap);
    assert!((s.time_s - 100.0).abs() < 1e-6, "{}", s.time_s);
}

#[test]
fn beetle_walking_into_the_restricted_zone_fails_and_into_the_goal_succeeds() {
    // A beetle that explores fast and never stops, started next to the restricted zone
    // heading into it.
    let text = brids_env::arena::ARENA_V1_TOML.replace(
        "center_cm = [24.0, 20.0]\njitter_cm = 3.0",
        "center_cm = [52.0, 20.0]\njitter_cm = 0.0\nheading_deg = 0.0",
    );
    let arena = Arena::from_toml_str(&text, "t").unwrap();
    let mut cfg = SimConfig::default();
    cfg.beetle.start_hidden_prob = 0.0;
    cfg.beetle.explore_rate_per_s = 100.0;
    cfg.beetle.explore_end_rate_per_s = 0.0;
    cfg.beetle.explore_heading_noise_rad = 0.0;
    cfg.beetle.explore_speed_cm_s = 4.0;
    let params = cfg.validate("t").unwrap();
    let mut t = traits(1);
    t.rho = 0.0;
    let mut env = Env::new(arena, params.clone(), 1, ActionSet::paper24()).unwrap();
    let s = run_scripted(&mut env, &ScriptedPolicy::Random, 1, &[t]).unwrap();
    assert_eq!(s.end, EndReason::RestrictedZone);
    assert_eq!(s.iterations, 1);
    // Started just left of the goal zone heading into it: success.
    let text = brids_env::arena::ARENA_V1_TOML
        .replace(
            "center_cm = [24.0, 20.0]\njitter_cm = 3.0",
            "center_cm = [80.0, 22.5]\njitter_cm = 0.0\nheading_deg = 0.0",
        )
        .replace("area = \"area1\"", "area = \"area4\"");
    let arena = Arena::from_toml_str(&text, "t").unwrap();
    let mut env = Env::new(arena, params, 1, ActionSet::paper24()).unwrap();
    let s = run_scripted(&mut env, &ScriptedPolicy::Random, 1, &[t]).unwrap();
    assert_eq!(s.end, EndReason::Success);
    assert!(s.iterations <= 2);
}

#[test]
fn trajectory_csv_has_one_row_per_control_step() {
    let (t, _) = run_recorded(2, &[traits(4)], 8, &ScriptedPolicy::Random, 3);
    let mut buf = Vec::new();
    t.write_csv(&mut buf).unwrap();
    let text = String::from_utf8(buf).unwrap();
    let mut lines = text.lines();
    let header = lines.next().unwrap();
    assert!(
        header.starts_with("time_s,iteration,phase,r0_x_cm,r0_y_cm,r0_heading_deg,r0_pump,r1_x_cm")
    );
    assert!(header.ends_with("b0_state,b0_fear,b0_adaptation"));
    let cols = header.split(',').count();
    assert_eq!(cols, 3 + 2 * 4 + 6);
    let rows: Vec<&str> = lines.collect();
    assert_eq!(rows.len(), t.frames.len());
    assert!(rows.iter().all(|r| r.split(',').count() == cols));
    // Spray frames have the pumps on, travel frames off; each spray lasts 8 s = 64 steps
    // of 0.125 s.
    let spray = t
        .frames
        .iter()
        .filter(|f| f.phase == brids_sim::trajectory::TrajPhase::Spray);
    assert!(spray.clone().all(|f| f.robots.iter().all(|r| r.pump_on)));
    assert!(spray.count() <= 3 * 64);
    // Control steps are 125 ms apart.
    let times: Vec<f64> = t.frames.iter().map(|f| f.time_s).collect();
    assert!(times.windows(2).all(|w| w[1] - w[0] < 0.125 + 1e-9));
}

#[test]
fn robots_keep_clear_of_the_beetle_while_travelling() {
    // Travel frames: every robot stays ≥ 20 cm from the beetle unless it started closer
    // (it then only moves away) or its point came near the moving beetle. Checked loosely
    // over many episodes: contacts are rare.
    let mut env = Env::new(Arena::v1(), SimParams::default(), 2, ActionSet::paper24()).unwrap();
    let mut shocks = 0;
    let mut iterations = 0;
    for seed in 0..40 {
        let s = run_scripted(&mut env, &ScriptedPolicy::Random, seed, &[traits(seed)]).unwrap();
        shocks += s.shocks;
        iterations += s.iterations;
    }
    assert!(
        (shocks as f64) < 0.1 * iterations as f64,
        "{shocks} shocks in {iterations} iterations"
    );
    let _ = Pose::default();
}

#[test]
fn committed_configs_are_the_defaults() {
    let root = concat!(env!("CARGO_MANIFEST_DIR"), "/../../configs/");
    let sim = SimParams::from_toml_files(format!("{root}sim.toml"), format!("{root}beetle.toml"))
        .unwrap();
    assert_eq!(sim, SimParams::default());
    let a = Arena::from_toml_file(format!("{root}arena_v1.toml")).unwrap();
    assert_eq!(a, Arena::v1());
    let err = Arena::from_toml_file(format!("{root}no_such.toml"))
        .unwrap_err()
        .to_string();
    assert!(err.contains("no_such.toml"), "{err}");
}

#[test]
fn recording_does_not_change_results() {
    // Without recording the spray phase skips idle control steps; every Step must be
    // identical to a recorded run's.
    let run = |record: bool, seed: u64| {
        let mut env = Env::new(Arena::v1(), SimParams::default(), 2, ActionSet::paper24()).unwrap();
        env.set_recording(record);
        let mut obs = env.reset(seed, &[traits(seed)]).unwrap();
        let mut op = operator(seed);
        let mut a = [0, 0];
        let mut steps = Vec::new();
        loop {
            let Ok(()) = op.act(&obs, &mut a);
            let s = env.step(&a).unwrap();
            obs = s.observation.clone();
            let running = s.status.is_running();
            steps.push(s);
            if !running {
                return steps;
            }
        }
    };
    for seed in 0..12 {
        assert_eq!(run(true, seed), run(false, seed), "seed {seed}");
    }
}

/// Two robots with random points (Experiments IV, A, B): the deadlock breaker and the
/// prioritised routes keep travel-limit hits rare. Model 1.0.0 hit the 20 s limit in
/// 8 % of these iterations; 1.1.0 in about 1 % over 1000 episodes (docs/MODEL.md §10).
/// Over 40 episodes (~1300 iterations) the bound of 4 % is more than 6 standard errors
/// from 1 % and about 4 below 8 %.
#[test]
fn two_robots_rarely_hit_the_travel_limit() {
    let params = SimParams::default();
    let limit = params.robot.max_travel_s;
    let mut env = Env::new(Arena::v1(), params, 2, ActionSet::paper24()).unwrap();
    let mut policy = Scripted::random(ActionSet::paper24(), 15.0);
    let (mut iterations, mut at_limit) = (0u32, 0u32);
    let mut a = [0, 0];
    for seed in 1..=40u64 {
        let Ok(()) = policy.start_episode(seed ^ 0x5bd1);
        let mut obs = env.reset(seed, &[traits(seed)]).unwrap();
        loop {
            let Ok(()) = policy.act(&obs, &mut a);
            let step = env.step(&a).unwrap();
            iterations += 1;
            at_limit += (step.travel_s >= limit - 1e-6) as u32;
            // Both robots stand apart, whatever the travel gave.
            assert!(step.t_s.robots[0].pos.dist(step.t_s.robots[1].pos) >= 7.4 - 1e-6);
            obs = step.observation;
            if step.status.end_reason().is_some() {
                break;
            }
        }
    }
    let share = at_limit as f64 / iterations as f64;
    assert!(
        share < 0.04,
        "{at_limit} of {iterations} iterations hit the travel limit"
    );
}
