use super::*;
use brids_env::{BeetleObs, Snapshot};
use brids_geom::Pose;

fn learner() -> LearnerParams {
    LearnerParams::paper() // 2 robots, 4 fields, 24 actions, 15 cm
}

fn params(c: BanditConfig) -> BanditParams {
    c.validate("test").unwrap()
}

fn snap(beetle: Pose, robots: [Vec2; 2], field: usize) -> Snapshot {
    Snapshot {
        time_s: 0.0,
        beetles: vec![BeetleObs {
            pose: beetle,
            field,
            subgoal: Vec2::new(100.0, 50.0),
        }],
        robots: robots.iter().map(|p| Pose::new(p.x, p.y, 0.0)).collect(),
    }
}

fn obs(beetle: Pose, field: usize) -> Observation {
    Observation {
        now: snap(beetle, [Vec2::new(0.0, 0.0), Vec2::new(0.0, 90.0)], field),
        feasible: vec![vec![true; 24]; 2],
        iteration: 0,
    }
}

/// The beetle at (50, 50) facing +x walks `dx` cm along x; robot 0 stands 26 cm ahead,
/// robot 1 26 cm behind.
fn step(dx: f64, status: Status) -> Step {
    let robots = [Vec2::new(76.0, 50.0), Vec2::new(24.0, 50.0)];
    let b = Pose::new(50.0, 50.0, 0.0);
    let moved = Pose::new(50.0 + dx, 50.0, 0.0);
    Step {
        t_s: snap(b, robots, 0),
        observation: Observation {
            now: snap(moved, robots, 0),
            feasible: vec![vec![true; 24]; 2],
            iteration: 1,
        },
        status,
        travel_s: 1.0,
        spray_s: 8.0,
        targets: robots.to_vec(),
        clamped: vec![false; 2],
        arrived: vec![true; 2],
        shocks: 0,
    }
}

/// One iteration with the actions forced to `acts` (after a real `act`).
fn iterate(team: &mut BanditTeam, acts: [usize; 2], dx: f64, status: Status) {
    let mut out = [0; 2];
    team.act(&obs(Pose::new(50.0, 50.0, 0.0), 0), &mut out)
        .unwrap();
    team.observe(&step(dx, status), &acts).unwrap();
}

#[test]
fn followed_credit_by_hand() {
    let mut team = BanditTeam::new(&learner(), params(BanditConfig::default()), 7);
    // Sub-goal (100, 50) straight ahead of a beetle facing +x: state 0. The beetle walks
    // 3 cm toward it: d = 50 − 47 = 3. e₀ = 26 − 23 = 3 > 0 (toward robot 0), e₁ = 26 −
    // 29 = −3: robot 0 (action 1, straight ahead at 26 cm) is credited 3, robot 1
    // (action 13, behind at 26 cm) 0.
    iterate(&mut team, [1, 13], 3.0, Status::Running);
    let t = team.state().table();
    assert_eq!((t.n[1], t.sum[1]), (1.0, 3.0));
    assert_eq!((t.n[13], t.sum[13]), (1.0, 0.0));
    // Both actions are their own mirror images in state 0 (directions 0 and 4): once each.
    assert_eq!(t.n.iter().sum::<f64>(), 2.0);
    // Into a restricted zone while walking 2 cm toward robot 0: 2 − 20 = −18.
    let rz = Status::Terminated(Termination::RestrictedZone);
    iterate(&mut team, [1, 13], 2.0, rz);
    let t = team.state().table();
    assert_eq!((t.n[1], t.sum[1]), (2.0, 3.0 - 18.0));
}

#[test]
fn team_credit_and_mirror_by_hand() {
    let c = BanditConfig {
        credit: Credit::Team,
        ..BanditConfig::default()
    };
    let mut team = BanditTeam::new(&learner(), params(c), 7);
    // Action 4 (45° left, 26 cm) and 22 (45° right): mirror images of each other in
    // state 0. Team credit: both robots get d = 3, and each sample also lands on the
    // other's cell: n = 2, sum = 6 on both.
    iterate(&mut team, [4, 22], 3.0, Status::Running);
    let t = team.state().table();
    assert_eq!((t.n[4], t.sum[4]), (2.0, 6.0));
    assert_eq!((t.n[22], t.sum[22]), (2.0, 6.0));
    // Without pooling, robot 1's samples go to its own group (offset 8 · 24 = 192).
    let c = BanditConfig {
        pool_robots: false,
        mirror: false,
        ..BanditConfig::default()
    };
    let mut team = BanditTeam::new(&learner(), params(c), 7);
    iterate(&mut team, [4, 22], 3.0, Status::Running);
    let t = team.state().table();
    assert_eq!(t.groups, 2);
    assert_eq!(
        (t.n[4], t.n[22], t.n[192 + 22], t.n[192 + 4]),
        (1.0, 0.0, 1.0, 0.0)
    );
}

#[test]
fn learns_the_paying_action_and_keeps_separation() {
    // Greedy without exploration: the posterior mean decides. (Thompson would still try
    // the untried actions, whose prior N(2, 4²) draws often exceed 6.)
    let c = BanditConfig {
        exploration: Exploration::Greedy,
        epsilon: 0.0,
        ..BanditConfig::default()
    };
    let mut team = BanditTeam::new(&learner(), params(c), 3);
    for i in 0..40 {
        iterate(&mut team, [1, 2 * (i % 2)], 6.0, Status::Running);
    }
    // Action 1 pays 6 cm forty times, its neighbours 0 and 2 (23 and 29 cm straight
    // ahead) nothing twenty times each. Posterior means (w = 0.3, prior 2 worth 1):
    // action 1's prior μ0 = (0 + 2) / (0.3 · 40 + 1) = 0.15, mean (240 + 0.15) / 41 =
    // 5.86; untried action 4 next to it: μ0 = (0.3 · 240 + 2) / (0.3 · 40 + 1) = 5.69;
    // action 0: μ0 = (0.3 · 240 + 2) / 13 = 5.69, mean (0 + 5.69) / 21 = 0.27. Robot 0 must choose 1, and robot 1 keep 15 cm from it
    // (actions 0 and 2 are 3 cm away).
    let mut out = [0; 2];
    team.act(&obs(Pose::new(50.0, 50.0, 0.0), 2), &mut out)
        .unwrap();
    assert_eq!(out[0], 1);
    assert!(![0, 1, 2].contains(&out[1]));
}

fn run(team: &mut BanditTeam, iterations: usize) -> Vec<[usize; 2]> {
    let mut chosen = Vec::new();
    for i in 0..iterations {
        let mut out = [0; 2];
        let h = i as f64 * 0.9;
        team.act(&obs(Pose::new(50.0, 50.0, h), i % 4), &mut out)
            .unwrap();
        let dx = (out[0] % 5) as f64 - 2.0;
        team.observe(&step(dx, Status::Running), &out).unwrap();
        chosen.push(out);
        if i % 7 == 6 {
            team.end_episode().unwrap();
        }
    }
    chosen
}

#[test]
fn deterministic_for_a_seed() {
    let make = |seed| BanditTeam::new(&learner(), params(BanditConfig::default()), seed);
    let (mut a, mut b, mut c) = (make(11), make(11), make(12));
    let (ra, rb, rc) = (run(&mut a, 60), run(&mut b, 60), run(&mut c, 60));
    assert_eq!(ra, rb);
    assert_eq!(a.state(), b.state());
    assert_ne!(ra, rc);
}

#[test]
fn save_and_resume_continue_exactly() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("bandit.json");
    let p = params(BanditConfig::default());
    let mut whole = BanditTeam::new(&learner(), p.clone(), 5);
    let mut first = whole.clone();
    run(&mut first, 30);
    first.save(&path).unwrap();
    let state = BanditState::load(&path, &learner(), &p).unwrap();
    assert_eq!(&state, first.state());
    // Save → load → save gives the same bytes.
    assert_eq!(state.to_json(), std::fs::read_to_string(&path).unwrap());
    let mut resumed = BanditTeam::resume(&learner(), p, state);
    run(&mut whole, 30);
    assert_eq!(whole.state(), resumed.state());
    assert_eq!(run(&mut whole, 30), run(&mut resumed, 30));
    assert_eq!(whole.state(), resumed.state());
}

#[test]
fn a_state_of_another_configuration_is_refused_with_every_mismatch() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("bandit.json");
    let team = BanditTeam::new(&learner(), params(BanditConfig::default()), 5);
    team.save(&path).unwrap();
    let other = params(BanditConfig {
        pool_robots: false,
        bearing_sectors: 16,
        ..BanditConfig::default()
    });
    let e = BanditState::load(&path, &learner(), &other).unwrap_err();
    let msg = e.to_string();
    for want in ["config differs", "groups is 1", "states is 8"] {
        assert!(msg.contains(want), "{msg}");
    }
    std::fs::write(&path, "{\"format\": \"brids-bandit-state\"").unwrap();
    let e = BanditState::load(&path, &learner(), &params(BanditConfig::default())).unwrap_err();
    assert!(matches!(e, LearnError::StateFormat { .. }), "{e}");
}

#[test]
fn bad_input_is_an_error_not_a_panic() {
    let mut team = BanditTeam::new(&learner(), params(BanditConfig::default()), 5);
    let mut out = [0; 1];
    let e = team
        .act(&obs(Pose::new(50.0, 50.0, 0.0), 0), &mut out)
        .unwrap_err();
    assert!(
        e.to_string().contains("1 actions and 2 masks for 2 robots"),
        "{e}"
    );
    let mut out = [0; 2];
    let e = team
        .act(&obs(Pose::new(50.0, 50.0, 0.0), 4), &mut out)
        .unwrap_err();
    assert!(e.to_string().contains("field 4"), "{e}");
    let e = team
        .observe(&step(1.0, Status::Running), &[0, 1])
        .unwrap_err();
    assert!(matches!(e, LearnError::NoPendingSelection));
}

fn hold_config(hold: HoldMode) -> BanditConfig {
    BanditConfig {
        hold,
        ..BanditConfig::default()
    }
}

#[test]
fn hold_arm_gets_the_team_reward_and_wins_when_it_pays() {
    let mut team = BanditTeam::new(&learner(), params(hold_config(HoldMode::Iteration)), 3);
    // Hold is action 24 (one past the 24 points). Robot 0 at point 1, robot 1 holds;
    // the beetle walks 3 cm toward the sub-goal: d = 3. Robot 0 is followed (e₀ = 3),
    // robot 1's holding is credited with the team's d = 3 too.
    iterate(&mut team, [1, 24], 3.0, Status::Running);
    let t = team.state().table();
    let hold = |s: usize| (s * 25) + 24; // group 0, state s, 25 arms per state
    assert_eq!((t.n[1], t.sum[1]), (1.0, 3.0));
    assert_eq!((t.n[hold(0)], t.sum[hold(0)]), (1.0, 3.0));
    // Hold is not mirrored (it is read over all states): one sample in all.
    assert_eq!(t.n.iter().sum::<f64>(), 2.0);
    // Teach it: holding pays 5 cm a time, every point −5 (robot 0's point 1 too, but
    // its table is the same, so robot 0 keeps its best point while robot 1 holds).
    let mut team = BanditTeam::new(&learner(), params(hold_config(HoldMode::Iteration)), 3);
    for a in 0..24 {
        for _ in 0..5 {
            iterate(&mut team, [a, a], -5.0, Status::Running);
        }
    }
    for _ in 0..20 {
        iterate(&mut team, [1, 24], 5.0, Status::Running);
    }
    let mut out = [0; 2];
    let mut holds = 0;
    for _ in 0..50 {
        team.act(&obs(Pose::new(50.0, 50.0, 0.0), 0), &mut out)
            .unwrap();
        assert_ne!(out[0], 24, "robot 0 never holds");
        holds += usize::from(out[1] == 24);
        team.observe(&step(5.0, Status::Running), &out).unwrap();
    }
    // Hold's posterior mean is ≈ 5 (sd 1/√21). Robot 0 takes point 1 (20 samples of
    // +5); the separation rule keeps robot 1 off it, and every other point has had
    // five samples of 0 or −5 (and the prior 2): mean ≤ 2/6 ≈ 0.3 even with the
    // neighbour prior, sd ≤ 1/√6. Thompson picks Hold for robot 1 essentially always.
    assert!(holds >= 48, "robot 1 held {holds} of 50 times");
}

#[test]
fn hold_off_never_holds_and_episode_mode_learns_from_outcomes() {
    let mut out = [0; 2];
    let o = obs(Pose::new(50.0, 50.0, 0.0), 0);
    let mut off = BanditTeam::new(&learner(), params(BanditConfig::default()), 5);
    for _ in 0..100 {
        off.act(&o, &mut out).unwrap();
        assert!(out.iter().all(|&a| a < 24));
        off.observe(&step(1.0, Status::Running), &out).unwrap();
    }
    // Episode mode: holding episodes all succeed, acting ones all fail → after 20
    // episodes, robot 1 holds in almost every episode (posterior means 21/22 vs 1/22
    // or so, sd ≤ 0.2).
    let mut team = BanditTeam::new(&learner(), params(hold_config(HoldMode::Episode)), 5);
    let mut held = Vec::new();
    for _ in 0..40 {
        team.start_episode(0).unwrap();
        team.act(&o, &mut out).unwrap();
        assert!(out[0] < 24, "robot 0 acts");
        let holding = out[1] == 24;
        held.push(holding);
        let end = if holding {
            Status::Terminated(Termination::Success)
        } else {
            Status::Truncated(brids_env::Truncation::Exhausted)
        };
        team.observe(&step(1.0, end), &out).unwrap();
        team.end_episode().unwrap();
    }
    let late = held[20..].iter().filter(|&&h| h).count();
    assert!(late >= 18, "held in {late} of the last 20 episodes");
    // The mode statistics survive a save and load.
    let json = team.state().to_json();
    let p = params(hold_config(HoldMode::Episode));
    let back = BanditState::from_json(&json, &learner(), &p, Path::new("t")).unwrap();
    assert_eq!(&back, team.state());
}

/// B+model's `[bandit]`: the response model, episode hold judged by progress, margin 10.
fn model_config() -> BanditConfig {
    BanditConfig {
        model: ValueModel::Response,
        noise_cm: 2.0,
        hold: HoldMode::Episode,
        hold_signal: HoldSignal::Progress,
        act_margin_cm: 10.0,
        ..BanditConfig::default()
    }
}

#[test]
fn response_model_credits_the_followed_robot_by_hand() {
    let c = BanditConfig {
        hold: HoldMode::Off,
        ..model_config()
    };
    let mut team = BanditTeam::new(&learner(), params(c), 7);
    // The beetle at (50, 50) facing +x walks 3 cm along +x: body-frame displacement
    // (3, 0). Robot 0 (26 cm ahead) is approached (e₀ = 3), robot 1 is not: point 1 gets
    // (3, 0); point 13 (behind at 26 cm) is taught "no displacement". Both are their own
    // mirror images: each gets half of (3, 0) and half of (3, −0), one sample in all.
    iterate(&mut team, [1, 13], 3.0, Status::Running);
    let r = &team.state().response;
    assert_eq!(r.own(0, 1), (1.0, Vec2::new(3.0, 0.0), 0.0));
    assert_eq!(r.own(0, 13), (1.0, Vec2::new(0.0, 0.0), 0.0));
    assert_eq!(r.n.iter().sum::<f64>(), 2.0);
    // The value table stays empty: the response model replaces it.
    assert_eq!(team.state().table().n.iter().sum::<f64>(), 0.0);
    // A restricted-zone end while walking 2 cm toward robot 0 counts as bad for it.
    let rz = Status::Terminated(Termination::RestrictedZone);
    iterate(&mut team, [1, 13], 2.0, rz);
    let r = &team.state().response;
    assert_eq!(r.own(0, 1), (2.0, Vec2::new(5.0, 0.0), 1.0));
    assert_eq!(r.own(0, 13), (2.0, Vec2::new(0.0, 0.0), 0.0));
}

#[test]
fn response_model_chooses_by_predicted_progress_for_any_bearing() {
    // Greedy: the posterior mean decides. Teach point 4 (45° left, 26 cm): the beetle
    // walks 4 cm to its left each time (body frame (0, 4)); by the mirror, point 22
    // (45° right) walks it 4 cm to the right. Every other point: no displacement.
    let c = BanditConfig {
        exploration: Exploration::Greedy,
        epsilon: 0.0,
        hold: HoldMode::Off,
        neighbour_weight: 0.0,
        prior_mean_cm: 0.0,
        ..model_config()
    };
    let mut team = BanditTeam::new(&learner(), params(c), 3);
    let left = Pose::new(50.0, 50.0, 0.0);
    let mut out = [0; 2];
    for a in 0..24 {
        let disp = if a == 4 { 4.0 } else { 0.0 };
        for _ in 0..5 {
            team.act(&obs(left, 0), &mut out).unwrap();
            // Robot 0 followed: e₀ > 0 because robot 0 stands 26 cm ahead in `step`.
            let mut s = step(0.0, Status::Running);
            s.observation.now.beetles[0].pose.pos = Vec2::new(50.0, 50.0 + disp);
            s.observation.now.robots[0] = Pose::new(50.0, 50.0 + disp, 0.0);
            team.observe(&s, &[a, (a + 12) % 24]).unwrap();
        }
    }
    // A beetle facing +x with its sub-goal (100, 50) straight ahead: walking 4 cm to a
    // side gains √(50²) − √(50² + 4²) ≈ −0.16 cm, nothing else moves it, so the best
    // point gains 0. Put the sub-goal to its left instead: facing −y (−90°) at (50, 50),
    // the sub-goal (100, 50) lies to its left (+x is its left-hand side), 50 cm away:
    // point 4's (0, 4) moves it 4 cm toward it, predicted progress 4 cm (mean 4 · 5/6
    // with the prior worth one sample of no displacement: 3.33 cm).
    let facing_down = Pose::new(50.0, 50.0, -std::f64::consts::FRAC_PI_2);
    team.act(&obs(facing_down, 0), &mut out).unwrap();
    assert_eq!(out[0], 4);
    // Facing +y, the sub-goal lies to its right: the mirror image, point 22.
    let facing_up = Pose::new(50.0, 50.0, std::f64::consts::FRAC_PI_2);
    team.act(&obs(facing_up, 0), &mut out).unwrap();
    assert_eq!(out[0], 22);
}

/// Runs `episodes` episodes of 5 iterations in which the beetle walks `act_cm` per
/// iteration toward the sub-goal when robot 1 acts and `hold_cm` when it holds; returns
/// whether robot 1 held, per episode.
fn hold_episodes(team: &mut BanditTeam, episodes: usize, act_cm: f64, hold_cm: f64) -> Vec<bool> {
    let o = obs(Pose::new(50.0, 50.0, 0.0), 0);
    let mut out = [0; 2];
    let mut held = Vec::new();
    for _ in 0..episodes {
        team.start_episode(0).unwrap();
        let mut holding = false;
        for _ in 0..5 {
            team.act(&o, &mut out).unwrap();
            assert!(out[0] < 24, "robot 0 acts");
            holding = out[1] == 24;
            let dx = if holding { hold_cm } else { act_cm };
            team.observe(&step(dx, Status::Running), &out).unwrap();
        }
        held.push(holding);
        team.end_episode().unwrap();
    }
    held
}

#[test]
fn the_parsimony_prior_still_learns_to_act_when_acting_helps() {
    // Acting: 6 cm per iteration, 30 cm an episode; holding: 1 cm, 5 cm an episode. The
    // spread of the scores is ≈ 12.5 cm, so after a few episodes of each the act mode's
    // draw beats the hold mode's + 10 cm almost always: it is learnt, not hard-coded.
    let mut team = BanditTeam::new(&learner(), params(model_config()), 5);
    let held = hold_episodes(&mut team, 30, 6.0, 1.0);
    let late = held[20..].iter().filter(|&&h| h).count();
    assert!(late <= 1, "held in {late} of the last 10 episodes");
    // And the other way round it holds: acting 1 cm, holding 6 cm.
    let mut team = BanditTeam::new(&learner(), params(model_config()), 5);
    let held = hold_episodes(&mut team, 30, 1.0, 6.0);
    let late = held[20..].iter().filter(|&&h| h).count();
    assert!(late >= 9, "held in {late} of the last 10 episodes");
    // The mode scores are kept: [episodes, Σ score, Σ score²] per mode.
    let [act, hold] = team.state().episode_progress;
    assert_eq!(act[0] + hold[0], 30.0);
    assert!(
        (hold[1] - 30.0 * hold[0]).abs() < 1e-9,
        "every hold episode scored 30 cm"
    );
}

#[test]
fn response_model_saves_and_resumes_exactly() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("bandit.json");
    let p = params(model_config());
    let mut whole = BanditTeam::new(&learner(), p.clone(), 5);
    let mut first = whole.clone();
    // `run` ends an episode every 7 iterations (28 = 4 episodes) without starting one:
    // acting, as a fresh team does. The lab saves between episodes, as here.
    run(&mut first, 28);
    hold_episodes(&mut first, 6, 3.0, 2.0);
    first.save(&path).unwrap();
    let state = BanditState::load(&path, &learner(), &p).unwrap();
    assert_eq!(&state, first.state());
    assert_eq!(state.to_json(), std::fs::read_to_string(&path).unwrap());
    let mut resumed = BanditTeam::resume(&learner(), p.clone(), state);
    run(&mut whole, 28);
    hold_episodes(&mut whole, 6, 3.0, 2.0);
    assert_eq!(whole.state(), resumed.state());
    assert_eq!(
        hold_episodes(&mut whole, 12, 3.0, 2.0),
        hold_episodes(&mut resumed, 12, 3.0, 2.0)
    );
    assert_eq!(whole.state(), resumed.state());
    // The table model's file (B+) has no response statistics; loading it as a response
    // model names what is missing, and a corrupted count is named by its cell.
    let table = BanditTeam::new(&learner(), params(BanditConfig::default()), 5);
    let e = BanditState::from_json(&table.state().to_json(), &learner(), &p, &path).unwrap_err();
    let msg = e.to_string();
    for want in [
        "config differs",
        "response statistics missing",
        "episode_progress missing",
    ] {
        assert!(msg.contains(want), "{msg}");
    }
    let json = whole.state().to_json();
    let mut v: serde_json::Value = serde_json::from_str(&json).unwrap();
    v["response"]["n"][0][3] = serde_json::json!(-1.0);
    let e = BanditState::from_json(&v.to_string(), &learner(), &p, &path).unwrap_err();
    assert!(
        e.to_string()
            .contains("response.n[0][3] is not a valid value"),
        "{e}"
    );
}

#[test]
fn posterior_means_by_hand_and_a_state_read_on_its_own() {
    let mut team = BanditTeam::new(&learner(), params(BanditConfig::default()), 7);
    // As in `followed_credit_by_hand`: state 0, action 1 gets (n 1, sum 3), action 13
    // (n 1, sum 0).
    iterate(&mut team, [1, 13], 3.0, Status::Running);
    let st = team.state();
    assert_eq!(st.group_layout(), (1, 1));
    let m = st.posterior_means_cm();
    assert_eq!(m.len(), 8 * 24);
    // Action 1: no neighbour has samples, so μ₀ = prior 2; mean (3 + 1·2)/(1 + 1) = 2.5.
    assert!((m[1] - 2.5).abs() < 1e-12, "{}", m[1]);
    // Action 0 (23 cm ahead): its neighbour action 1 (n 1, sum 3) at weight 0.3:
    // μ₀ = (0.3·3 + 1·2)/(0.3·1 + 1) = 2.9/1.3; no own samples, so the mean is μ₀.
    assert!((m[0] - 2.9 / 1.3).abs() < 1e-12, "{}", m[0]);
    // Action 13: μ₀ = 2, mean (0 + 2)/(1 + 1) = 1.
    assert!((m[13] - 1.0).abs() < 1e-12, "{}", m[13]);
    // State 1 was never reached: 0 throughout.
    assert!(m[24..48].iter().all(|&v| v == 0.0));

    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("bandit.json");
    team.save(&path).unwrap();
    assert_eq!(&BanditState::read(&path).unwrap(), team.state());
    // Anything but a bandit state is refused, naming the file.
    std::fs::write(&path, r#"{"format":"brids-learner-state","version":1}"#).unwrap();
    let e = BanditState::read(&path).unwrap_err().to_string();
    assert!(e.contains("bandit.json"), "{e}");
}

#[test]
fn a_response_models_policy_values_by_hand() {
    let mut team = BanditTeam::new(&learner(), params(model_config()), 7);
    // The beetle facing +x walks 3 cm straight on toward robot 0 (action 1, ahead at 26
    // cm): action 1 learns the body-frame displacement (3, 0), its own mirror image, so
    // n = 1. Posterior mean with no neighbour samples and one prior sample of no
    // displacement: (3, 0)/(1 + 1) = (1.5, 0).
    iterate(&mut team, [1, 13], 3.0, Status::Running);
    let st = team.state();
    // Toward a distant sub-goal straight ahead (sector 0): 1.5 cm; 90° left (sector 2):
    // 0; behind (sector 4): −1.5.
    assert!((st.response_progress_cm(0, 0, 1) - 1.5).abs() < 1e-12);
    assert!(st.response_progress_cm(0, 2, 1).abs() < 1e-12);
    assert!((st.response_progress_cm(0, 4, 1) + 1.5).abs() < 1e-12);
    // The picture's values are these, and the console's the same.
    let m = st.posterior_means_cm();
    assert!((m[1] - 1.5).abs() < 1e-12 && (m[4 * 24 + 1] + 1.5).abs() < 1e-12);
    assert!((team.mean_reward_cm(0, 0, 0, 1) - 1.5).abs() < 1e-12);
    // Hold has no displacement of its own: 0.
    assert_eq!(team.mean_reward_cm(1, 0, 0, 24), 0.0);
}

#[test]
fn a_choice_explored_when_its_posterior_mean_was_not_the_highest() {
    // Thompson over the table: action 1 pays 6 cm forty times (mean 5.86, see
    // `learns_the_paying_action_and_keeps_separation`, the highest), but the draws of
    // 21 untried actions (prior means 2 to 5.69, sd up to 4) often beat its draw.
    // Robot 0 has no earlier robot to keep clear of, so every action is allowed to it:
    // it explored exactly when its action's posterior mean is below the best mean.
    let mut team = BanditTeam::new(&learner(), params(BanditConfig::default()), 3);
    for i in 0..40 {
        iterate(&mut team, [1, 2 * (i % 2)], 6.0, Status::Running);
    }
    let beetle = Pose::new(50.0, 50.0, 0.0);
    let state = 0; // sub-goal straight ahead
    let best = (0..24)
        .map(|a| team.mean_reward_cm(0, 0, state, a))
        .fold(f64::NEG_INFINITY, f64::max);
    let (mut explored, mut greedy) = (0, 0);
    for _ in 0..300 {
        let mut out = [0; 2];
        team.act(&obs(beetle, 0), &mut out).unwrap();
        let mean = team.mean_reward_cm(0, 0, state, out[0]);
        assert_eq!(team.last_explored()[0], mean < best, "action {}", out[0]);
        if team.last_explored()[0] {
            explored += 1;
        } else {
            greedy += 1;
        }
    }
    assert!(
        explored > 0 && greedy > 0,
        "{explored} explored, {greedy} not"
    );
    // The greedy variant's ε coin: ε = 1 explores every time.
    let c = BanditConfig {
        exploration: Exploration::Greedy,
        epsilon: 1.0,
        ..BanditConfig::default()
    };
    let mut team = BanditTeam::new(&learner(), params(c), 5);
    let mut out = [0; 2];
    team.act(&obs(beetle, 0), &mut out).unwrap();
    assert_eq!(team.last_explored(), &[true, true]);
}
