//! The seam between experiments and worlds: a world written here, in a few lines, drives
//! the lab's episode loop end to end with the real learner and a scripted agent. If the
//! loop needed anything simulator-specific, this file would not compile.

use brids_env::{
    Actor, BeetleObs, EndReason, Environment, Observation, Scripted, Snapshot, Status, Step,
    Termination, Truncation,
};
use brids_geom::{ActionSet, Pose, Vec2};
use brids_lab::episode_loop::{Between, NothingBetween, ReplicationPlan, run_episodes};
use brids_lab::record::EpisodeRecord;
use brids_learn::{FisModels, LearnerConfig, Team};

/// A straight corridor along x with the goal at x = 100 cm. Each iteration the beetle,
/// facing +x, walks 10 cm away from robot 0 when robot 0 stands behind it (action point
/// at 180°, index 4 of each ring of eight) and 2 cm back otherwise. Twelve iterations at
/// most. Deterministic: it needs no seed.
struct Corridor {
    actions: ActionSet,
    x_cm: f64,
    iteration: u32,
    resets: Vec<(u64, usize)>,
}

const GOAL_X_CM: f64 = 100.0;
const MAX_ITERATIONS: u32 = 12;

impl Corridor {
    fn new() -> Self {
        Corridor {
            actions: ActionSet::paper24(),
            x_cm: 0.0,
            iteration: 0,
            resets: Vec::new(),
        }
    }

    fn snapshot(&self) -> Snapshot {
        let pose = Pose::new(self.x_cm, 45.0, 0.0);
        Snapshot {
            time_s: f64::from(self.iteration) * 10.0,
            beetles: vec![BeetleObs {
                pose,
                field: 0,
                subgoal: Vec2::new(GOAL_X_CM, 45.0),
            }],
            robots: vec![Pose::new(self.x_cm - 20.0, 45.0, 0.0); 2],
        }
    }

    fn observation(&self) -> Observation {
        Observation {
            now: self.snapshot(),
            feasible: vec![vec![true; self.actions.len()]; 2],
            iteration: self.iteration,
        }
    }
}

impl Environment for Corridor {
    type Error = std::io::Error;

    fn robots(&self) -> usize {
        2
    }
    fn action_set(&self) -> &ActionSet {
        &self.actions
    }
    fn beetles(&self) -> usize {
        2
    }
    fn reset(&mut self, seed: u64, beetle: usize) -> Result<Observation, Self::Error> {
        self.resets.push((seed, beetle));
        self.x_cm = 0.0;
        self.iteration = 0;
        Ok(self.observation())
    }
    fn step(&mut self, actions: &[usize]) -> Result<Step, Self::Error> {
        let t_s = self.snapshot();
        let behind = actions[0] % 8 == 4;
        self.x_cm += if behind { 10.0 } else { -2.0 };
        self.iteration += 1;
        let status = if self.x_cm >= GOAL_X_CM {
            Status::Terminated(Termination::Success)
        } else if self.iteration >= MAX_ITERATIONS {
            Status::Truncated(Truncation::IterationCap)
        } else {
            Status::Running
        };
        Ok(Step {
            t_s,
            observation: self.observation(),
            status,
            travel_s: 2.0,
            spray_s: 8.0,
            targets: vec![Vec2::ZERO; 2],
            clamped: vec![false; 2],
            arrived: vec![true; 2],
            shocks: 0,
        })
    }
}

/// Two robots, one field, the simple reward (+1 when the beetle gains more than 1 cm
/// on its sub-goal, −1 when it loses more), averaging after each episode, ε decaying
/// from 0.5: nothing to load from files.
fn team(seed: u64) -> Team {
    let cfg = LearnerConfig::from_toml_str(
        "robots = 2\nfields = 1\n[reward]\nmodel = \"simple\"\n[sharing]\nstrategy = \"average\"\n\
         [epsilon]\nstart = 0.5\n",
        "<seam test>",
    )
    .expect("valid learner config");
    let params = cfg.validate("<seam test>").expect("valid learner params");
    Team::new(params, &FisModels::none(), seed).expect("no files needed")
}

fn plan(beetles: &[usize]) -> ReplicationPlan<'_> {
    ReplicationPlan {
        experiment: "corridor",
        replication: 3,
        seed: 77,
        beetle_of_episode: beetles,
    }
}

const BEETLES: [usize; 8] = [0, 1, 0, 1, 0, 1, 0, 1];

#[test]
fn a_world_written_here_drives_the_loop_with_the_real_learner() {
    let mut env = Corridor::new();
    let mut t = team(5);
    let p = plan(&BEETLES);
    let recs = run_episodes(&mut env, &mut t, &p, Vec::new(), &mut NothingBetween).unwrap();
    assert_eq!(recs.len(), 8);
    for (e, r) in recs.iter().enumerate() {
        assert_eq!(
            (r.experiment.as_str(), r.replication, r.seed),
            ("corridor", 3, 77)
        );
        assert_eq!(r.episode as usize, e + 1);
        assert_eq!(r.beetle as usize, BEETLES[e] + 1, "records are 1-based");
        // Success needs 10 steps behind (10 × 10 cm); anything else hits the cap of 12.
        match r.reason {
            EndReason::Success => assert!((10..=12).contains(&r.iterations), "{r:?}"),
            EndReason::IterationCap => assert_eq!(r.iterations, MAX_ITERATIONS),
            other => panic!("unexpected reason {other}"),
        }
        // Lap time is the last snapshot's time: 10 s per iteration here.
        assert_eq!(r.lap_time_s, f64::from(r.iterations) * 10.0);
        assert!(r.alpha.is_some() && r.epsilon.is_some());
    }
    // ε decays episode by episode (the schedule is the learner's own).
    assert!(recs[7].epsilon < recs[0].epsilon);
    // Every episode reset the world with its beetle and a seed from the plan.
    let beetles: Vec<usize> = env.resets.iter().map(|r| r.1).collect();
    assert_eq!(beetles, BEETLES);
    let mut seeds: Vec<u64> = env.resets.iter().map(|r| r.0).collect();
    seeds.dedup();
    assert_eq!(seeds.len(), 8, "one seed per episode");
    // The learner learned something from this world: standing behind the beetle (the
    // only rewarded choice) is its best action in the state it saw.
    let s = t.encode(&env.snapshot().beetles[0]);
    let row = t.q().row(0, 0, s);
    let best = (0..row.len())
        .max_by(|&a, &b| row[a].total_cmp(&row[b]))
        .unwrap();
    assert_eq!(best % 8, 4, "Q row {row:?}");
}

#[test]
fn the_loop_is_deterministic_and_resumes_to_the_same_records() {
    let uninterrupted = || {
        let mut t = team(9);
        let p = plan(&BEETLES);
        run_episodes(
            &mut Corridor::new(),
            &mut t,
            &p,
            Vec::new(),
            &mut NothingBetween,
        )
        .unwrap()
    };
    let whole = uninterrupted();
    assert_eq!(whole, uninterrupted());
    // Stop after 3 episodes (as a kill would), save the learner, continue from there.
    struct StopAfter(usize);
    impl<A> Between<A> for StopAfter {
        fn before_episode(&mut self, e: usize) -> Result<(), brids_lab::LabError> {
            if e == self.0 {
                return Err(brids_lab::LabError::Stopped { episodes: e });
            }
            Ok(())
        }
    }
    let mut t = team(9);
    let mut env = Corridor::new();
    let p = plan(&BEETLES);
    let err = run_episodes(&mut env, &mut t, &p, Vec::new(), &mut StopAfter(3)).unwrap_err();
    assert!(matches!(err, brids_lab::LabError::Stopped { episodes: 3 }));
    let dir = tempfile::tempdir().unwrap();
    let state = dir.path().join("learner.json");
    t.save(&state).unwrap();
    let first3: Vec<EpisodeRecord> = whole[..3].to_vec();
    let params = t.params().clone();
    let mut resumed = Team::load(&state, params, &FisModels::none()).unwrap();
    let rest = run_episodes(
        &mut Corridor::new(),
        &mut resumed,
        &p,
        first3,
        &mut NothingBetween,
    )
    .unwrap();
    assert_eq!(rest, whole);
}

#[test]
fn scripted_agents_run_through_the_same_loop() {
    let mut random = Scripted::random(ActionSet::paper24(), 15.0);
    let mut count = 0;
    struct Count<'a>(&'a mut usize);
    impl<A: Actor> Between<A> for Count<'_> {
        fn after_episode(
            &mut self,
            _: &A,
            records: &[EpisodeRecord],
        ) -> Result<(), brids_lab::LabError> {
            *self.0 += 1;
            assert_eq!(records.len(), *self.0);
            Ok(())
        }
    }
    let recs = run_episodes(
        &mut Corridor::new(),
        &mut random,
        &plan(&BEETLES),
        Vec::new(),
        &mut Count(&mut count),
    )
    .unwrap();
    assert_eq!(count, 8);
    // Scripted agents have no learning rates.
    assert!(
        recs.iter()
            .all(|r| r.alpha.is_none() && r.epsilon.is_none())
    );
    // Random points stand behind the beetle 1 time in 8: it almost never gets 100 cm.
    assert!(recs.iter().all(|r| r.iterations >= 10));
}
