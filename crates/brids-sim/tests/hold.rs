//! The opt-in Hold action (`brids_env::Choice::Hold`, action index = the action set's
//! length): a holding robot keeps its pose, its pump stays off, its target is where it
//! stands; the other robot drives and sprays as usual.

use brids_env::{Arena, Choice};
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
