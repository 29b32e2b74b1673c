//! The opt-in Hold action (`brids_env::Choice::Hold`, action index = the action set's
//! length): a holding robot keeps its pose, its pump stays off, its target is where it
//! stands; the other robot drives and sprays as usual.

use brids_env::{Arena, Choice, ParkRules};
use brids_geom::ActionSet;
use brids_sim::{BeetleTraits, Env, SimConfig, SimError, SimParams};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

fn env(robots: usize) -> Env {
    let params = SimConfig::default().validate("test").unwrap();
    let mut env = Env::new(Arena::v1(), params, robots, ActionSet::paper24()).unwrap();
    env.set_hold_allowed(true);
    env
}

fn traits() -> BeetleTraits {
    BeetleTraits::draw(
        SimParams::default().beetle(),
        &mut ChaCha8Rng::seed_from_u64(3),
    )
}

#[test]
fn a_holding_robot_keeps_its_pose_and_its_pump_off() {
    let mut env = env(2);
    env.set_recording(true);
    let obs = env.reset(7, &[traits()]).unwrap();
    let start = obs.now.robots.clone();
    let hold = Choice::hold_index(env.action_set());
    assert_eq!(hold, 24); // 8 directions × 3 distances
    // Robot 0 goes to point 1 (straight ahead, 26 cm); robot 1 holds.
    let step = env.step(&[1, hold]).unwrap();
    // Robot 1: pose unchanged bit for bit at the spray's start and at the end (no
    // travel, no aiming), target = its position, not clamped, counted as arrived.
    assert_eq!(step.t_s.robots[1], start[1]);
    assert_eq!(step.t_e().robots[1], start[1]);
    assert_eq!(step.targets[1], start[1].pos);
    assert!(!step.clamped[1] && step.arrived[1]);
    // Robot 0 did travel.
    assert_ne!(step.t_s.robots[0], start[0]);
    // Every recorded frame of the iteration: robot 1's pump off and its pose kept;
    // robot 0's pump on in the spray frames.
    let t = env.trajectory().unwrap();
    assert!(!t.frames.is_empty());
    assert!(t.frames.iter().all(|f| !f.robots[1].pump_on));
    assert!(t.frames.iter().all(|f| f.robots[1].pose == start[1]));
    assert!(t.frames.iter().any(|f| f.robots[0].pump_on));
}

#[test]
fn hold_is_in_range_and_one_past_it_is_not() {
    let mut env = env(1);
    env.reset(7, &[traits()]).unwrap();
    let hold = Choice::hold_index(env.action_set());
    // Without the opt-in, Hold is out of range (as every index ≥ 24 was before).
    let mut refusing = Env::new(
        Arena::v1(),
        SimConfig::default().validate("t").unwrap(),
        1,
        ActionSet::paper24(),
    )
    .unwrap();
    refusing.reset(7, &[traits()]).unwrap();
    assert!(matches!(refusing.step(&[hold]), Err(SimError::BadCall(_))));
    let err = env.step(&[hold + 1]).unwrap_err();
    assert!(
        matches!(err, SimError::BadCall(ref m) if m.contains("out of range")),
        "{err}"
    );
    // A lone holding robot: nothing sprays, the robot stays put.
    let before = env.observation().now.robots[0];
    let step = env.step(&[hold]).unwrap();
    assert_eq!(step.t_e().robots[0], before);
}

/// Hold with parking on (`Env::set_park`): the holder drives, pump off, to the spot
/// `Arena::parking_point` gives for the poses at the decision, and stands still through
/// the spray. Seed 7 is a hard case on purpose: robot 1 starts within 15 cm of robot 0's
/// point and the beetle wanders toward it along the bottom wall, so its spot moves with
/// the beetle (at t = 0: (8, 62.3), then (42.7, 8) which it reaches in iteration 2, …).
#[test]
fn a_parked_robot_ends_at_its_spot_with_its_pump_off() {
    let mut env = env(2);
    let rules = ParkRules::default();
    env.set_park(Some(rules));
    env.set_recording(true);
    let mut obs = env.reset(7, &[traits()]).unwrap();
    let hold = Choice::hold_index(env.action_set());
    let arena = Arena::v1();
    let (mut moved_there, mut iterations) = (0, 0);
    // Bounded: at most 6 iterations (the episode may end sooner).
    for _ in 0..6 {
        let before = obs.now.clone();
        let b = before.beetles[0];
        let step = env.step(&[1, hold]).unwrap();
        iterations += 1;
        // The spot, computed from the poses at the decision and robot 0's target.
        let spot = arena.parking_point(
            &rules,
            before.robots[1].pos,
            b.pose.pos,
            b.field,
            &step.targets[..1],
        );
        assert_eq!(step.targets[1], spot);
        assert!(!step.clamped[1]);
        // Arrived means within the arrive tolerance (1 cm) of the spot at t_s.
        let at = step.t_s.robots[1].pos;
        assert_eq!(
            step.arrived[1],
            at.dist(spot) <= 1.0 + 1e-9,
            "{at:?} {spot:?}"
        );
        if step.arrived[1] && spot != before.robots[1].pos {
            moved_there += 1;
        }
        // Still through the spray (no aiming, no backing off).
        assert_eq!(step.t_e().robots[1], step.t_s.robots[1]);
        obs = step.observation.clone();
        if !step.status.is_running() {
            break;
        }
    }
    assert!(iterations >= 3, "{iterations}");
    // It drove to a new spot and reached it at least once; its pump never came on,
    // robot 0's did.
    assert!(moved_there >= 1);
    let t = env.trajectory().unwrap();
    assert!(t.frames.iter().all(|f| !f.robots[1].pump_on));
    assert!(t.frames.iter().any(|f| f.robots[0].pump_on));
}

/// Without `set_park` a holder stands (the default is unchanged: the test above is the
/// only one that parks).
#[test]
fn without_parking_a_holder_still_stands() {
    let mut env = env(2);
    let obs = env.reset(7, &[traits()]).unwrap();
    let hold = Choice::hold_index(env.action_set());
    let step = env.step(&[1, hold]).unwrap();
    assert_eq!(step.targets[1], obs.now.robots[1].pos);
}
