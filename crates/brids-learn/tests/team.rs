//! The team's per-iteration API on constructed situations.

mod common;

use brids_env::{BeetleObs, Snapshot};
use brids_geom::{Pose, Vec2, deg};
use brids_learn::{
    FisModels, LearnError, LearnerConfig, LearnerParams, RewardKind, SharingKind, StateEncoding,
    Team,
};
use proptest::prelude::*;

fn params(edit: impl FnOnce(&mut LearnerConfig)) -> LearnerParams {
    let mut c = LearnerConfig::default();
    c.reward.model = RewardKind::Simple;
    c.sharing.strategy = SharingKind::Average;
    edit(&mut c);
    c.validate("<test>").unwrap()
}

fn team(edit: impl FnOnce(&mut LearnerConfig), seed: u64) -> Team {
    Team::new(params(edit), &FisModels::none(), seed).unwrap()
}

fn snap(beetle: Pose, field: usize, subgoal: Vec2, robots: &[(f64, f64)]) -> Snapshot {
    Snapshot {
        time_s: 0.0,
        beetles: vec![BeetleObs {
            pose: beetle,
            field,
            subgoal,
        }],
        robots: robots.iter().map(|&(x, y)| Pose::new(x, y, 0.0)).collect(),
    }
}

#[test]
fn hand_computed_updates_through_the_team() {
    // Simple reward (±1 beyond 1 cm), α = 0.85, γ = 0.95, paper encoding.
    let mut t = team(|_| {}, 1);
    let goal = Vec2::new(100.0, 40.0);
    // Iteration 1 starts in field 1 with the beetle at (50, 40) heading 0° toward the
    // goal straight ahead: s1 = 8·0 + 0 = 0. During travel the beetle drifted into
    // "field 2" and the camera reports another sub-goal: neither may be used.
    let start = snap(
        Pose::new(50.0, 40.0, 0.0),
        1,
        goal,
        &[(0.0, 0.0), (0.0, 0.0)],
    );
    let ts = snap(
        Pose::new(50.0, 40.0, 0.0),
        2,
        Vec2::new(0.0, 0.0),
        &[(73.0, 40.0), (50.0, 14.0)],
    );
    // At t_e the beetle moved 4 cm toward (100, 40) and now heads 90° with its sub-goal at
    // 0°: ŝ = 8·2 + 0 = 16.
    let te = snap(
        Pose::new(54.0, 40.0, deg(90.0)),
        1,
        Vec2::new(100.0, 40.0),
        &[(73.0, 40.0), (50.0, 14.0)],
    );
    let r = t.learn(&start, &ts, &te, &[0, 19], false).unwrap();
    assert_eq!((r.field, r.state, r.next_state), (1, 0, 16));
    // d = |(50,40)−(100,40)| − |(54,40)−(100,40)| = 50 − 46 = 4 → ρ = +1 for both.
    assert!((r.d_cm - 4.0).abs() < 1e-12);
    // e_0 = 23 − 19 = 4; e_1 = 26 − hypot(4, 26) = 26 − 26.30589… = −0.30589…
    assert!((r.e_cm[0] - 4.0).abs() < 1e-12);
    assert!((r.e_cm[1] - (26.0 - 4f64.hypot(26.0))).abs() < 1e-12);
    assert_eq!(r.rewards, vec![1.0, 1.0]);
    // Q = 0.15·0 + 0.85·(1 + 0.95·max Q(16, ·) = 0) = 0.85.
    assert_eq!(t.q().get(0, 1, 0, 0), 0.85);
    assert_eq!(t.q().get(1, 1, 0, 19), 0.85);
    assert_eq!(t.state().expertise(0, 1).iterations, 1);
    assert_eq!(t.state().expertise(0, 2).iterations, 0);

    // Iteration 2 starts in state 16 and ends back in state 0, moving away from the goal:
    // d = 46 − 50 = −4 → ρ = −1. Robot 0 (action 3): max Q(0, ·) = 0.85 →
    // 0.85·(−1 + 0.95·0.85) = 0.85·(−0.1925) = −0.163625.
    let r = t.learn(&te, &te, &start, &[3, 3], false).unwrap();
    assert_eq!((r.state, r.next_state), (16, 0));
    assert_eq!(r.rewards, vec![-1.0, -1.0]);
    assert!((t.q().get(0, 1, 16, 3) - (-0.163625)).abs() < 1e-12);
    // Robot 1's best in state 0 is its own 0.85 too (action 19).
    assert!((t.q().get(1, 1, 16, 3) - (-0.163625)).abs() < 1e-12);

    // A terminal iteration from state 0, action 0: target ρ = +1 alone:
    // 0.15·0.85 + 0.85·1 = 0.1275 + 0.85 = 0.9775.
    let r = t.learn(&start, &ts, &te, &[0, 0], true).unwrap();
    assert!((r.q_updated[0] - 0.9775).abs() < 1e-12);
    // Robot 1 had 0 at action 0: 0.85.
    assert!((r.q_updated[1] - 0.85).abs() < 1e-12);
    let rec = t.state().expertise(1, 1);
    assert_eq!((rec.iterations, rec.sum_cnt), (3, 2));
    assert!((rec.sum_reward - 1.0).abs() < 1e-12);
}

#[test]
fn observe_uses_the_selection_snapshot() {
    let mut t = team(|_| {}, 5);
    let goal = Vec2::new(100.0, 40.0);
    let start = snap(
        Pose::new(50.0, 40.0, 0.0),
        3,
        goal,
        &[(0.0, 0.0), (0.0, 0.0)],
    );
    let masks = vec![vec![true; 24]; 2];
    let err = t.observe(&start, &start, &[0, 0], false).unwrap_err();
    assert!(matches!(err, LearnError::NoPendingSelection));
    let actions = t.select(&start, &masks).unwrap();
    let ts = snap(
        Pose::new(50.0, 40.0, 0.0),
        0,
        Vec2::ZERO,
        &[(0.0, 0.0), (0.0, 0.0)],
    );
    let te = snap(
        Pose::new(60.0, 40.0, 0.0),
        0,
        Vec2::ZERO,
        &[(0.0, 0.0), (0.0, 0.0)],
    );
    let r = t.observe(&ts, &te, &actions, false).unwrap();
    // Field and sub-goal come from the selection: d = 50 − 40 = 10.
    assert_eq!(r.field, 3);
    assert!((r.d_cm - 10.0).abs() < 1e-12);
    assert_eq!(t.state().expertise(0, 3).iterations, 1);
    // One observe per select.
    assert!(matches!(
        t.observe(&ts, &te, &actions, false),
        Err(LearnError::NoPendingSelection)
    ));
}

#[test]
fn bad_inputs_are_named() {
    let mut t = team(|_| {}, 1);
    let good = snap(
        Pose::new(50.0, 40.0, 0.0),
        0,
        Vec2::ZERO,
        &[(0.0, 0.0), (1.0, 1.0)],
    );
    let masks = vec![vec![true; 24]; 2];
    let msg = |e: LearnError| e.to_string();
    let one_robot = snap(Pose::new(50.0, 40.0, 0.0), 0, Vec2::ZERO, &[(0.0, 0.0)]);
    assert!(msg(t.select(&one_robot, &masks).unwrap_err()).contains("1 robots, the team 2"));
    let far_field = snap(
        Pose::new(50.0, 40.0, 0.0),
        4,
        Vec2::ZERO,
        &[(0.0, 0.0), (1.0, 1.0)],
    );
    assert!(msg(t.select(&far_field, &masks).unwrap_err()).contains("field 4"));
    let nan = snap(
        Pose::new(f64::NAN, 40.0, 0.0),
        0,
        Vec2::ZERO,
        &[(0.0, 0.0), (1.0, 1.0)],
    );
    assert!(msg(t.select(&nan, &masks).unwrap_err()).contains("not finite"));
    let short = vec![vec![true; 24], vec![true; 8]];
    assert!(msg(t.select(&good, &short).unwrap_err()).contains("robot 1 has 8 entries"));
    assert!(msg(t.select(&good, &masks[..1]).unwrap_err()).contains("1 static masks"));
    let e = t.learn(&good, &good, &good, &[0, 24], false).unwrap_err();
    assert!(msg(e).contains("action 24 of robot 1"));
    let e = t.learn(&good, &good, &good, &[0], false).unwrap_err();
    assert!(msg(e).contains("1 actions for 2 robots"));
    // Nothing was learned from the refused calls.
    assert_eq!(t.state().expertise(0, 0).iterations, 0);
}

#[test]
fn fallbacks_when_separation_leaves_nothing() {
    let mut t = team(|_| {}, 3);
    let s = snap(
        Pose::new(60.0, 45.0, 0.0),
        0,
        Vec2::new(100.0, 45.0),
        &[(0.0, 0.0), (0.0, 0.0)],
    );
    // Only action 7 is statically feasible for both: robot 1 cannot keep 15 cm from
    // robot 0's point, so it falls back to its static mask and takes action 7 too.
    let mut only7 = vec![false; 24];
    only7[7] = true;
    let a = t.select(&s, &[only7.clone(), only7.clone()]).unwrap();
    assert_eq!(a, vec![7, 7]);
    // An empty static mask: every action is allowed.
    let a = t.select(&s, &[only7, vec![false; 24]]).unwrap();
    assert_eq!(a[0], 7);
    assert!(a[1] < 24);
    let rep = t.end_episode().unwrap();
    assert_eq!((rep.fallbacks_static, rep.fallbacks_all), (1, 1));
}

#[test]
fn end_episode_decays_alpha_and_epsilon() {
    let mut t = team(|_| {}, 3);
    let r = t.end_episode().unwrap();
    assert_eq!((r.episode, r.alpha_used, r.epsilon_used), (1, 0.85, 0.3));
    assert!((r.alpha_next - 0.842).abs() < 1e-12 && (r.epsilon_next - 0.28).abs() < 1e-12);
    for _ in 0..40 {
        t.end_episode().unwrap();
    }
    assert_eq!((t.state().alpha(), t.state().epsilon()), (0.6, 0.03));
    assert_eq!(t.state().episodes_completed(), 41);
}

#[test]
fn epsilon_zero_team_exploits_learned_values() {
    let mut t = team(
        |c| {
            c.epsilon.start = 0.0;
            c.epsilon.floor = 0.0;
            c.robots = 1;
        },
        9,
    );
    let goal = Vec2::new(100.0, 40.0);
    let start = snap(Pose::new(50.0, 40.0, 0.0), 0, goal, &[(0.0, 0.0)]);
    let better = snap(Pose::new(55.0, 40.0, 0.0), 0, goal, &[(0.0, 0.0)]);
    // Reward action 13 once: Q(0, 13) = 0.85, every other action 0.
    t.learn(&start, &start, &better, &[13], true).unwrap();
    for _ in 0..50 {
        assert_eq!(t.select(&start, &[vec![true; 24]]).unwrap(), vec![13]);
        assert_eq!(t.last_explored(), &[false]);
    }
}

#[test]
fn the_team_says_which_choices_explored() {
    // ε = 0.5 for every choice (start and floor): the coin explores about half the
    // time; an explored choice is any action, a greedy one is the learnt action 13
    // (Q = 0.85, every other 0). Over 400 choices both kinds occur, every greedy choice
    // is 13, and an explored one is 13 only by chance (1 in 24).
    let mut t = team(
        |c| {
            c.epsilon.start = 0.5;
            c.epsilon.floor = 0.5;
            c.robots = 1;
        },
        4,
    );
    let goal = Vec2::new(100.0, 40.0);
    let start = snap(Pose::new(50.0, 40.0, 0.0), 0, goal, &[(0.0, 0.0)]);
    let better = snap(Pose::new(55.0, 40.0, 0.0), 0, goal, &[(0.0, 0.0)]);
    assert_eq!(t.last_explored(), &[false], "before any choice");
    t.learn(&start, &start, &better, &[13], true).unwrap();
    let (mut explored, mut explored_13) = (0, 0);
    for _ in 0..400 {
        let a = t.select(&start, &[vec![true; 24]]).unwrap()[0];
        if t.last_explored()[0] {
            explored += 1;
            explored_13 += usize::from(a == 13);
        } else {
            assert_eq!(a, 13, "a greedy choice is the best action");
        }
    }
    // Binomial(400, 0.5): 200 ± 10 (sd); 150..250 is 5 sd either side.
    assert!((150..250).contains(&explored), "{explored} of 400 explored");
    assert!(explored_13 < explored / 4, "{explored_13} of {explored}");
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]
    #[test]
    fn chosen_actions_respect_masks_and_separation(
        x in 10.0f64..110.0, y in 10.0f64..80.0, h in -3.2f64..3.2,
        robots in 1usize..4,
        masks in proptest::collection::vec(proptest::collection::vec(any::<bool>(), 24), 3),
        eps in 0.0f64..=1.0,
        seed in any::<u64>(),
    ) {
        let mut t = team(|c| { c.robots = robots; c.epsilon.start = eps; c.epsilon.floor = 0.0; }, seed);
        let s = Snapshot { time_s: 0.0, beetles: vec![BeetleObs { pose: Pose::new(x, y, h), field: 0, subgoal: Vec2::new(100.0, 45.0) }], robots: vec![Pose::default(); robots] };
        let masks = &masks[..robots];
        let set = t.params().action_set().clone();
        for _ in 0..5 {
            let a = t.select(&s, masks).unwrap();
            for k in 0..robots {
                let any_static = masks[k].iter().any(|&m| m);
                if any_static {
                    prop_assert!(masks[k][a[k]], "robot {} took masked action {}", k, a[k]);
                }
                // Separation holds whenever some statically feasible action had it.
                let sep_ok = |b: usize| (0..k).all(|j| set.point(&s.beetles[0].pose, b).dist(set.point(&s.beetles[0].pose, a[j])) >= 15.0 - 1e-9);
                if (0..24).any(|b| masks[k][b] && sep_ok(b)) {
                    prop_assert!(sep_ok(a[k]), "robot {} too close", k);
                }
            }
        }
    }
}

#[test]
fn relative_encoding_has_eight_states() {
    let mut t = team(|c| c.state_encoding = StateEncoding::Relative, 2);
    let s = snap(
        Pose::new(50.0, 40.0, deg(90.0)),
        0,
        Vec2::new(100.0, 40.0),
        &[(0.0, 0.0), (0.0, 0.0)],
    );
    // Goal at 0°, heading 90°: (0 − 2) mod 8 = 6.
    assert_eq!(t.encode(&s.beetles[0]), 6);
    let a = t.select(&s, &vec![vec![true; 24]; 2]).unwrap();
    let r = t.observe(&s, &s, &a, false).unwrap();
    assert_eq!(r.state, 6);
    assert_eq!(t.q().shape().states, 8);
}

#[test]
fn shipped_example_config_is_the_paper_defaults_and_loads() {
    // configs/learner.toml documents every field with the paper's value.
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let c = LearnerConfig::from_toml_file(&root.join("configs/learner.toml")).unwrap();
    assert_eq!(c, LearnerConfig::default());
    // Its FIS paths are relative to the working directory: from the repository root
    // they load.
    let mut abs = c.clone();
    abs.reward.fis = root.join(&c.reward.fis);
    abs.expertise.fis = root.join(&c.expertise.fis);
    let p = abs.validate("configs/learner.toml").unwrap();
    let models = FisModels::load(&p).unwrap();
    assert!(models.reward_system().is_some() && models.expertise_system().is_some());
    Team::new(p, &models, 1).unwrap();
    // A missing file is named.
    let mut missing = c;
    missing.reward.fis = root.join("configs/fis/none.fcl");
    let err = FisModels::load(&missing.validate("x").unwrap()).unwrap_err();
    assert!(err.to_string().contains("none.fcl"), "{err}");
}

/// A team whose Q-tables are set from `(robot, field, state, row)` entries, by editing a
/// fresh state's file form (the public way to put values into a table).
fn team_with_rows(
    edit: impl FnOnce(&mut LearnerConfig),
    rows: &[(usize, usize, usize, Vec<f64>)],
) -> Team {
    let p = params(edit);
    let fresh = Team::new(p.clone(), &FisModels::none(), 1).unwrap();
    let mut v: serde_json::Value = serde_json::from_str(&fresh.state().to_json()).unwrap();
    for (k, l, s, row) in rows {
        v["q"][*k][*l][*s] = serde_json::json!(row);
    }
    let state =
        brids_learn::LearnerState::from_json(&v.to_string(), &p, std::path::Path::new("<rows>"))
            .unwrap();
    Team::resume(p, &FisModels::none(), state).unwrap()
}

#[test]
fn field_change_during_an_iteration_updates_the_starting_fields_table() {
    // One robot, simple reward, paper encoding. The iteration starts in field 1 with
    // the beetle at (50, 40) heading 0° and its sub-goal (100, 40) straight ahead:
    // s = 8·0 + 0 = 0. By t_e it walked to (54, 40), turned to 90° (sector 2) and
    // crossed into field 2, whose sub-goal (54, 0) lies at −90° (sector 6):
    // ŝ = 8·2 + 6 = 22 (with the old sub-goal it would be 8·2 + 0 = 16).
    let row = |v: f64| {
        let mut r = vec![0.0; 24];
        r[5] = v;
        r
    };
    let mut t = team_with_rows(
        |c| c.robots = 1,
        &[
            (0, 1, 22, row(0.4)),
            (0, 1, 16, row(0.2)),
            (0, 2, 22, row(3.0)),
            (0, 2, 16, row(3.0)),
        ],
    );
    let start = snap(
        Pose::new(50.0, 40.0, 0.0),
        1,
        Vec2::new(100.0, 40.0),
        &[(0.0, 0.0)],
    );
    let te = snap(
        Pose::new(54.0, 40.0, deg(90.0)),
        2,
        Vec2::new(54.0, 0.0),
        &[(0.0, 0.0)],
    );
    let before = t.q().clone();
    let r = t.learn(&start, &start, &te, &[7], false).unwrap();
    assert_eq!((r.field, r.state, r.next_state), (1, 0, 22));
    // d uses the starting sub-goal: |(50,40)−(100,40)| − |(54,40)−(100,40)| = 50 − 46 = 4
    // → ρ = +1. Target 1 + 0.95·max Q^{0,1}(22, ·) = 1 + 0.95·0.4 = 1.38;
    // Q^{0,1}(0, 7) = 0.15·0 + 0.85·1.38 = 1.173. (Field 2's table would give
    // 0.85·(1 + 2.85) = 3.2725, the old sub-goal's ŝ = 16 would give 0.85·1.19 = 1.0115.)
    assert!((r.d_cm - 4.0).abs() < 1e-12);
    assert!((t.q().get(0, 1, 0, 7) - 1.173).abs() < 1e-12, "{r:?}");
    // Field 2's table and its expertise record are untouched.
    assert_eq!(t.q().block(0, 2), before.block(0, 2));
    assert_eq!(t.state().expertise(0, 1).iterations, 1);
    assert_eq!(t.state().expertise(0, 2).iterations, 0);
    // The next iteration starts in field 2 (the observation at t_e): its state is ŝ.
    let masks = [vec![true; 24]];
    t.select(&te, &masks).unwrap();
    let r = t.observe(&te, &te, &[0], true).unwrap();
    assert_eq!((r.field, r.state), (2, 22));
    assert_eq!(t.state().expertise(0, 2).iterations, 1);
}

#[test]
fn separation_is_at_least_min_separation_in_robot_index_order() {
    // 2 directions (0°, 180°) × [7.5, 20] cm: a0 = 7.5 ahead, a1 = 20 ahead, a2 = 7.5
    // behind, a3 = 20 behind. From a0: a1 is 12.5 cm away (too close), a2 exactly 15 cm
    // (allowed: the rule is "at least 15"), a3 27.5 cm.
    let cfg = |sep: f64| {
        move |c: &mut LearnerConfig| {
            c.actions.directions = 2;
            c.actions.distances_cm = vec![7.5, 20.0];
            c.min_separation_cm = sep;
            c.epsilon.start = 1.0; // every choice is a uniform random allowed action
        }
    };
    let s = snap(
        Pose::new(60.0, 45.0, 0.7),
        0,
        Vec2::new(100.0, 45.0),
        &[(0.0, 0.0), (0.0, 0.0)],
    );
    let r0 = vec![true, false, false, false];
    let r1 = vec![true, true, true, false];
    let mut t = team(cfg(15.0), 4);
    for _ in 0..50 {
        // Robot 0 chooses first, unconstrained by robot 1; robot 1 keeps 15 cm from it.
        assert_eq!(t.select(&s, &[r0.clone(), r1.clone()]).unwrap(), vec![0, 2]);
    }
    // Robot 0 is never constrained by a later robot: with its point free to be a1 it
    // still takes it even though robot 1 could then only use a3.
    let mut seen = [false; 4];
    for _ in 0..50 {
        let a = t
            .select(&s, &[vec![false, true, false, false], vec![true; 4]])
            .unwrap();
        assert_eq!(a[0], 1);
        // From a1 (20 ahead): a0 12.5, a2 27.5, a3 40 → robot 1 never takes a0 or a1.
        assert!(a[1] == 2 || a[1] == 3, "{a:?}");
        seen[a[1]] = true;
    }
    assert!(seen[2] && seen[3]);
    assert_eq!(t.end_episode().unwrap().fallbacks_static, 0);
    // A hair more than 15 cm required: a2 is too close now, nothing is left for robot 1,
    // so it falls back to its static mask (counted).
    let mut t = team(cfg(15.0 + 1e-9), 4);
    let a = t.select(&s, &[r0, r1]).unwrap();
    assert_eq!(a[0], 0);
    assert!(a[1] <= 2);
    assert_eq!(t.end_episode().unwrap().fallbacks_static, 1);
}

#[test]
fn expertise_sums_run_since_the_experiment_began() {
    // Simple reward; two episodes in field 0 for one robot: ρ = +1, then ρ = −1 and 0.
    // After both, M = 3, Σρ = 0, Σcnt = 1 (only the +1 exceeds δ = 0.1), Σpst = 1:
    // end_episode must not reset the records.
    let mut t = team(
        |c| {
            c.robots = 1;
            c.sharing.strategy = SharingKind::None;
        },
        6,
    );
    let goal = Vec2::new(100.0, 40.0);
    let at = |x: f64| snap(Pose::new(x, 40.0, 0.0), 0, goal, &[(0.0, 0.0)]);
    t.learn(&at(50.0), &at(50.0), &at(54.0), &[0], false)
        .unwrap(); // d = +4
    t.end_episode().unwrap();
    t.learn(&at(50.0), &at(50.0), &at(46.0), &[0], false)
        .unwrap(); // d = −4
    t.learn(&at(50.0), &at(50.0), &at(50.5), &[0], true)
        .unwrap(); // d = 0.5, dead band
    t.end_episode().unwrap();
    let r = t.state().expertise(0, 0);
    assert_eq!((r.iterations, r.sum_cnt), (3, 1));
    assert_eq!((r.sum_reward, r.sum_pst), (0.0, 1.0));
    // avg = 0/3, pst_avg = 1/3, cnt_avg = 1/3.
    let (a, p, c) = r.averages().unwrap();
    assert_eq!(a, 0.0);
    assert!((p - 1.0 / 3.0).abs() < 1e-15 && (c - 1.0 / 3.0).abs() < 1e-15);
}
