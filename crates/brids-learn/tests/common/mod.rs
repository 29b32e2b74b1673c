//! A tiny fake environment for the learner's tests: not the simulator, just enough
//! world for a team to act in. The beetle steps toward the action point nearest its
//! heading with some seeded noise; the episode ends at the goal or after 25 iterations.
#![allow(dead_code)]

use brids_env::{BeetleObs, Snapshot};
use brids_geom::{ActionSet, Pose, Vec2, wrap_angle};
use brids_learn::Team;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

pub const GOAL: Vec2 = Vec2::new(100.0, 70.0);

pub struct FakeEnv {
    pub beetle: Pose,
    pub robots: Vec<Pose>,
    pub fields: usize,
    rng: ChaCha8Rng,
}

impl FakeEnv {
    pub fn new(robots: usize, fields: usize, seed: u64) -> Self {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let beetle = Pose::new(
            20.0 + rng.random::<f64>() * 5.0,
            20.0,
            rng.random::<f64>() * 6.0 - 3.0,
        );
        let robots = (0..robots)
            .map(|k| Pose::new(5.0 + 10.0 * k as f64, 80.0, 0.0))
            .collect();
        Self {
            beetle,
            robots,
            fields,
            rng,
        }
    }

    pub fn field(&self) -> usize {
        // Vertical strips of the 120 cm platform.
        ((self.beetle.pos.x / 120.0 * self.fields as f64)
            .floor()
            .max(0.0) as usize)
            .min(self.fields - 1)
    }

    pub fn snapshot(&self) -> Snapshot {
        Snapshot {
            time_s: 0.0,
            beetles: vec![BeetleObs {
                pose: self.beetle,
                field: self.field(),
                subgoal: GOAL,
            }],
            robots: self.robots.clone(),
        }
    }

    /// Static mask: action points on the 120 × 90 platform, 6 cm from its border.
    pub fn masks(&self, set: &ActionSet) -> Vec<Vec<bool>> {
        let m: Vec<bool> = (0..set.len())
            .map(|a| {
                let p = set.point(&self.beetle, a);
                p.x >= 6.0 && p.x <= 114.0 && p.y >= 6.0 && p.y <= 84.0
            })
            .collect();
        vec![m; self.robots.len()]
    }

    /// Runs one iteration; returns (t_s, t_e, terminal).
    pub fn step(&mut self, set: &ActionSet, actions: &[usize]) -> (Snapshot, Snapshot, bool) {
        for (r, &a) in self.robots.iter_mut().zip(actions) {
            let p = set.point(&self.beetle, a);
            *r = Pose::new(p.x, p.y, (self.beetle.pos - p).angle());
        }
        let ts = self.snapshot();
        // Follow the robot most nearly ahead, if it is within 60° of the heading.
        let best = self
            .robots
            .iter()
            .map(|r| self.beetle.bearing_to(r.pos))
            .min_by(|a, b| a.abs().total_cmp(&b.abs()))
            .unwrap();
        if best.abs() < 1.05 && self.rng.random::<f64>() < 0.8 {
            self.beetle.heading_rad = wrap_angle(self.beetle.heading_rad + 0.7 * best);
            let step = self.beetle.forward() * 6.0;
            self.beetle.pos += step;
        } else {
            self.beetle.heading_rad =
                wrap_angle(self.beetle.heading_rad + self.rng.random::<f64>() - 0.5);
        }
        self.beetle.pos.x = self.beetle.pos.x.clamp(1.0, 119.0);
        self.beetle.pos.y = self.beetle.pos.y.clamp(1.0, 89.0);
        let te = self.snapshot();
        let terminal = self.beetle.pos.dist(GOAL) < 10.0;
        (ts, te, terminal)
    }
}

/// Everything observable about one episode, for comparisons.
#[derive(Debug, Clone, PartialEq)]
pub struct Trace {
    pub actions: Vec<Vec<usize>>,
    pub rewards: Vec<Vec<u64>>,
    pub weights: Vec<Option<Vec<u64>>>,
}

/// Runs one episode of `team` in a fake environment seeded with `env_seed`.
pub fn run_episode(team: &mut Team, env_seed: u64) -> Trace {
    let set = team.params().action_set().clone();
    let mut env = FakeEnv::new(team.params().robots(), team.params().fields(), env_seed);
    let mut trace = Trace {
        actions: vec![],
        rewards: vec![],
        weights: vec![],
    };
    for _ in 0..25 {
        let start = env.snapshot();
        let masks = env.masks(&set);
        let actions = team.select(&start, &masks).unwrap();
        let (ts, te, terminal) = env.step(&set, &actions);
        let rep = team.observe(&ts, &te, &actions, terminal).unwrap();
        trace.actions.push(actions);
        trace
            .rewards
            .push(rep.rewards.iter().map(|r| r.to_bits()).collect());
        if terminal {
            break;
        }
    }
    let ep = team.end_episode().unwrap();
    trace.weights = ep
        .sharing
        .fields
        .iter()
        .map(|f| {
            f.weights
                .as_ref()
                .map(|w| w.iter().map(|x| x.to_bits()).collect())
        })
        .collect();
    trace
}
