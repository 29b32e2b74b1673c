//! Scripted reference agents: the operator of docs/PAPER.md §13 (Experiment I) and
//! uniformly random action points. They know only the observation, as a learner does, so
//! they run in any world.

use crate::environment::{Actor, ActorEpisode};
use crate::observation::{Observation, Step};
use crate::separation::Separation;
use brids_geom::{ActionSet, Pose, Vec2, deg, wrap_angle};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Never fails: scripted agents have no fallible step.
#[derive(Debug, thiserror::Error)]
#[error("a scripted policy cannot fail")]
pub enum NoError {}

/// The operator's parameters (docs/PAPER.md §13): one robot, straight ahead of the beetle
/// when the sub-goal's bearing is within ±`straight_half_angle_deg` of the heading it
/// reads, otherwise `side_angle_deg` to the side of the sub-goal, at `distance_cm`; it
/// reads the heading with N(0, `heading_noise_deg`²) error.
#[derive(Debug, Clone, PartialEq)]
pub struct OperatorPolicy {
    /// Distance of the chosen point from the beetle, cm (26; the calibration also uses
    /// 23 and 29).
    pub distance_cm: f64,
    /// Standard deviation of the operator's heading error, degrees (15).
    pub heading_noise_deg: f64,
    /// Half width of the "straight ahead" cone, degrees (22.5).
    pub straight_half_angle_deg: f64,
    /// How far to the side it goes otherwise, degrees (45).
    pub side_angle_deg: f64,
}

impl Default for OperatorPolicy {
    fn default() -> Self {
        Self::new(26.0)
    }
}

impl OperatorPolicy {
    /// The docs/PAPER.md §13 operator at `distance_cm`.
    pub fn new(distance_cm: f64) -> Self {
        Self {
            distance_cm,
            heading_noise_deg: 15.0,
            straight_half_angle_deg: 22.5,
            side_angle_deg: 45.0,
        }
    }

    /// The operator's desired point relative to the beetle's *true* heading: its chosen
    /// angle plus its reading error.
    fn desired<R: Rng + ?Sized>(&self, obs: &Observation, rng: &mut R) -> (f64, f64) {
        let b = &obs.now.beetles[0];
        let z = crate::draw::standard_normal(rng);
        let error = deg(self.heading_noise_deg) * z;
        let read_heading = b.pose.heading_rad + error;
        let bearing = wrap_angle((b.subgoal - b.pose.pos).angle() - read_heading);
        let rel = if bearing.abs() <= deg(self.straight_half_angle_deg) {
            0.0
        } else {
            deg(self.side_angle_deg) * bearing.signum()
        };
        (wrap_angle(rel + error), self.distance_cm)
    }

    /// The first robot's action: the feasible action nearest to what it wants (in the
    /// beetle's frame); with none feasible, what it wants (the world then replaces it).
    fn first_action<R: Rng + ?Sized>(
        &self,
        obs: &Observation,
        actions: &ActionSet,
        rng: &mut R,
    ) -> usize {
        let (angle, dist) = self.desired(obs, rng);
        let target = Vec2::from_angle(angle) * dist;
        let mask = &obs.feasible[0];
        let mut pts = vec![Vec2::ZERO; actions.len()];
        actions.points_into(&Pose::default(), &mut pts);
        (0..actions.len())
            .filter(|&a| mask[a])
            .map(|a| (a, (pts[a] - target).norm_sq()))
            .min_by(|x, y| x.1.total_cmp(&y.1))
            .map(|(a, _)| a)
            .unwrap_or_else(|| actions.nearest(angle, dist))
    }
}

/// Robots `from..` pick uniformly among the actions [`Separation`] allows them.
fn random_rest<R: Rng + ?Sized>(
    obs: &Observation,
    separation: &Separation,
    from: usize,
    out: &mut [usize],
    rng: &mut R,
) {
    let a_len = obs.feasible.first().map_or(0, Vec::len);
    let mut mask = vec![false; a_len];
    let mut pool = Vec::with_capacity(a_len);
    for k in from..out.len() {
        let (earlier, rest) = out.split_at_mut(k);
        separation.allowed_into(&obs.feasible[k], earlier, &mut mask);
        pool.clear();
        pool.extend((0..a_len).filter(|&a| mask[a]));
        rest[0] = pool[rng.random_range(0..pool.len())];
    }
}

/// Which scripted policy a [`Scripted`] actor follows.
#[derive(Debug, Clone, PartialEq)]
pub enum ScriptedPolicy {
    /// The operator for robot 0; random points for the others.
    Operator(OperatorPolicy),
    /// Random points for every robot.
    Random,
}

/// A scripted actor: a policy, the separation rule and a per-episode generator.
#[derive(Debug, Clone)]
pub struct Scripted {
    policy: ScriptedPolicy,
    actions: ActionSet,
    separation: Separation,
    rng: ChaCha8Rng,
}

impl Scripted {
    /// `policy` over `actions`, with `min_separation_cm` between robots' points.
    pub fn new(policy: ScriptedPolicy, actions: ActionSet, min_separation_cm: f64) -> Self {
        let separation = Separation::new(&actions, min_separation_cm);
        Scripted {
            policy,
            actions,
            separation,
            rng: ChaCha8Rng::seed_from_u64(0),
        }
    }

    /// The operator ([`OperatorPolicy`]) for robot 0.
    pub fn operator(p: OperatorPolicy, actions: ActionSet, min_separation_cm: f64) -> Self {
        Self::new(ScriptedPolicy::Operator(p), actions, min_separation_cm)
    }

    /// Random points for every robot.
    pub fn random(actions: ActionSet, min_separation_cm: f64) -> Self {
        Self::new(ScriptedPolicy::Random, actions, min_separation_cm)
    }
}

impl Actor for Scripted {
    type Error = NoError;

    fn start_episode(&mut self, seed: u64) -> Result<(), NoError> {
        self.rng = ChaCha8Rng::seed_from_u64(seed);
        Ok(())
    }

    fn act(&mut self, obs: &Observation, out: &mut [usize]) -> Result<(), NoError> {
        let from = match &self.policy {
            ScriptedPolicy::Operator(p) if !out.is_empty() => {
                out[0] = p.first_action(obs, &self.actions, &mut self.rng);
                1
            }
            _ => 0,
        };
        random_rest(obs, &self.separation, from, out, &mut self.rng);
        Ok(())
    }

    fn observe(&mut self, _step: &Step, _actions: &[usize]) -> Result<(), NoError> {
        Ok(())
    }

    fn end_episode(&mut self) -> Result<ActorEpisode, NoError> {
        Ok(ActorEpisode::default())
    }
}
