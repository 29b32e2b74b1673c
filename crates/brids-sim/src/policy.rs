//! Scripted policies: the operator of SPEC §13 and uniformly random action points.

use crate::env::Observation;
use brids_geom::{ActionSet, Vec2, deg, wrap_angle};
use rand::Rng;
use rand_distr::StandardNormal;

/// The scripted operator (SPEC §13, Experiment I): one robot, straight ahead of the
/// beetle when the sub-goal's bearing is within ±`straight_half_angle_deg` of the heading
/// it reads, otherwise `side_angle_deg` to the side of the sub-goal, at `distance_cm`;
/// it reads the heading with N(0, `heading_noise_deg`²) error. Robots after the first
/// get uniformly random feasible points, as [`RandomPolicy`] chooses them.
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
    /// Separation for the other robots' random points, cm (15, SPEC §4).
    pub separation_cm: f64,
}

impl Default for OperatorPolicy {
    fn default() -> Self {
        Self::new(26.0)
    }
}

impl OperatorPolicy {
    /// The SPEC §13 operator at `distance_cm`.
    pub fn new(distance_cm: f64) -> Self {
        Self {
            distance_cm,
            heading_noise_deg: 15.0,
            straight_half_angle_deg: 22.5,
            side_angle_deg: 45.0,
            separation_cm: 15.0,
        }
    }

    /// The operator's desired point relative to the beetle's *true* heading: its chosen
    /// angle plus its reading error.
    fn desired<R: Rng + ?Sized>(&self, obs: &Observation, rng: &mut R) -> (f64, f64) {
        let b = &obs.beetles[0];
        let z: f64 = rng.sample(StandardNormal);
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

    /// Actions for every robot of `obs`.
    pub fn act<R: Rng + ?Sized>(
        &self,
        obs: &Observation,
        actions: &ActionSet,
        rng: &mut R,
    ) -> Vec<usize> {
        let (angle, dist) = self.desired(obs, rng);
        let target = Vec2::from_angle(angle) * dist;
        let origin = brids_geom::Pose::default();
        let mask = &obs.feasible[0];
        let mut pts = vec![Vec2::ZERO; actions.len()];
        actions.points_into(&origin, &mut pts);
        // The feasible action nearest to what it wants (in the beetle's frame); with
        // none feasible, what it wants (the environment then clamps).
        let first = (0..actions.len())
            .filter(|&a| mask[a])
            .map(|a| (a, (pts[a] - target).norm_sq()))
            .min_by(|x, y| x.1.total_cmp(&y.1))
            .map(|(a, _)| a)
            .unwrap_or_else(|| actions.nearest(angle, dist));
        let mut chosen = vec![first];
        random_rest(obs, actions, self.separation_cm, &mut chosen, rng);
        chosen
    }
}

/// Uniformly random action points: each robot in index order picks uniformly among the
/// actions that are feasible and at least `separation_cm` from the points the robots
/// before it chose (falling back to feasible only, then to any action).
#[derive(Debug, Clone, PartialEq)]
pub struct RandomPolicy {
    /// Least distance between robots' points, cm (15, SPEC §4).
    pub separation_cm: f64,
}

impl Default for RandomPolicy {
    fn default() -> Self {
        Self {
            separation_cm: 15.0,
        }
    }
}

impl RandomPolicy {
    /// Actions for every robot of `obs`.
    pub fn act<R: Rng + ?Sized>(
        &self,
        obs: &Observation,
        actions: &ActionSet,
        rng: &mut R,
    ) -> Vec<usize> {
        let mut chosen = Vec::with_capacity(obs.robots.len());
        random_rest(obs, actions, self.separation_cm, &mut chosen, rng);
        chosen
    }
}

fn random_rest<R: Rng + ?Sized>(
    obs: &Observation,
    actions: &ActionSet,
    separation_cm: f64,
    chosen: &mut Vec<usize>,
    rng: &mut R,
) {
    let b = &obs.beetles[0].pose;
    let mut pool = Vec::with_capacity(actions.len());
    // Every action point once (bitwise equal to `ActionSet::point`).
    let mut pts = vec![Vec2::ZERO; actions.len()];
    actions.points_into(b, &mut pts);
    while chosen.len() < obs.robots.len() {
        let k = chosen.len();
        let mask = &obs.feasible[k];
        let far = |a: usize| chosen.iter().all(|&c| pts[c].dist(pts[a]) >= separation_cm);
        pool.clear();
        pool.extend((0..actions.len()).filter(|&a| mask[a] && far(a)));
        if pool.is_empty() {
            pool.extend((0..actions.len()).filter(|&a| mask[a]));
        }
        if pool.is_empty() {
            pool.extend(0..actions.len());
        }
        chosen.push(pool[rng.random_range(0..pool.len())]);
    }
}
