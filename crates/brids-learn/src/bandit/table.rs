//! The bandit's statistics: per (group, state, action) the number of reward samples and
//! their sum, with the two generalisations of the learner (mirror symmetry on update,
//! neighbouring actions on read) and the Gaussian posterior an action is chosen by.

use super::config::BanditConfig;
use brids_geom::{Pose, Vec2, wrap_angle};
use std::f64::consts::TAU;

/// The body-frame state: the sector of the sub-goal's bearing relative to the beetle's
/// heading, `sectors` equal sectors counter-clockwise, sector 0 centred straight ahead
/// (covering [−180°/sectors, 180°/sectors)). A sub-goal at the beetle's position is
/// straight ahead.
pub fn bearing_state(beetle: &Pose, subgoal: Vec2, sectors: usize) -> usize {
    let to = subgoal - beetle.pos;
    let bearing = if to.norm_sq() == 0.0 {
        0.0
    } else {
        wrap_angle(to.angle() - beetle.heading_rad)
    };
    let width = TAU / sectors as f64;
    let i = ((bearing + width / 2.0) / width).floor() as i64;
    i.rem_euclid(sectors as i64) as usize
}

/// Sample counts and sums, `[group][state][action]` flattened.
#[derive(Debug, Clone, PartialEq)]
pub struct Table {
    /// Groups (robots × fields that keep separate statistics).
    pub groups: usize,
    /// States (bearing sectors).
    pub states: usize,
    /// Action directions.
    pub directions: usize,
    /// Action distances.
    pub distances: usize,
    /// One more arm per state after the points: Hold (`brids_env::Choice::Hold`, action
    /// index `directions · distances`). Its own mirror image; it has no neighbours.
    pub hold: bool,
    /// Samples per cell.
    pub n: Vec<f64>,
    /// Sum of rewards per cell, cm.
    pub sum: Vec<f64>,
}

impl Table {
    /// An empty table.
    pub fn new(groups: usize, states: usize, directions: usize, distances: usize) -> Self {
        let len = groups * states * directions * distances;
        Table {
            groups,
            states,
            directions,
            distances,
            hold: false,
            n: vec![0.0; len],
            sum: vec![0.0; len],
        }
    }

    /// The same empty table with (or without) the Hold arm.
    pub fn with_hold(self, hold: bool) -> Self {
        let mut t = Table { hold, ..self };
        let len = t.groups * t.states * t.actions();
        t.n = vec![0.0; len];
        t.sum = vec![0.0; len];
        t
    }

    /// Action points per state (without Hold).
    pub fn points(&self) -> usize {
        self.directions * self.distances
    }

    /// Arms per state: the points, and Hold when the table has it.
    pub fn actions(&self) -> usize {
        self.points() + usize::from(self.hold)
    }

    fn index(&self, g: usize, s: usize, a: usize) -> usize {
        (g * self.states + s) * self.actions() + a
    }

    /// The mirror image of (state, action): bearing and direction negated, distance kept.
    pub fn mirrored(&self, s: usize, a: usize) -> (usize, usize) {
        let ms = (self.states - s) % self.states;
        if a >= self.points() {
            return (ms, a); // Hold mirrors to Hold
        }
        let (dir, dist) = (a / self.distances, a % self.distances);
        let md = (self.directions - dir) % self.directions;
        (ms, md * self.distances + dist)
    }

    /// Adds one sample `reward_cm` to (g, s, a) and, with `mirror`, to its mirror image
    /// when that is another cell.
    pub fn add(&mut self, g: usize, s: usize, a: usize, reward_cm: f64, mirror: bool) {
        let i = self.index(g, s, a);
        self.n[i] += 1.0;
        self.sum[i] += reward_cm;
        // Hold is read over all states: a mirrored copy would count its sample twice.
        if mirror && a < self.points() {
            let (ms, ma) = self.mirrored(s, a);
            if (ms, ma) != (s, a) {
                let j = self.index(g, ms, ma);
                self.n[j] += 1.0;
                self.sum[j] += reward_cm;
            }
        }
    }

    /// The (count, sum) of group g's Hold arm over every state (Hold's value is read
    /// state-free: whether a second robot helps depends little on the bearing, and
    /// pooling learns it eight times faster). (0, 0) without Hold.
    pub fn hold_all_states(&self, g: usize) -> (f64, f64) {
        if !self.hold {
            return (0.0, 0.0);
        }
        (0..self.states)
            .map(|s| self.own(g, s, self.points()))
            .fold((0.0, 0.0), |acc, x| (acc.0 + x.0, acc.1 + x.1))
    }

    /// Own (count, sum) of (g, s, a).
    pub fn own(&self, g: usize, s: usize, a: usize) -> (f64, f64) {
        let i = self.index(g, s, a);
        (self.n[i], self.sum[i])
    }

    /// The summed (count, sum) of the neighbours of (g, s, a): directions dir ± 1 at the
    /// same distance, distances dist ± 1 in the same direction.
    pub fn neighbours(&self, g: usize, s: usize, a: usize) -> (f64, f64) {
        if a >= self.points() {
            return (0.0, 0.0); // Hold has no neighbours
        }
        let base = self.index(g, s, 0);
        let (mut n, mut sum) = (0.0, 0.0);
        for j in neighbour_points(a, self.directions, self.distances) {
            n += self.n[base + j];
            sum += self.sum[base + j];
        }
        (n, sum)
    }
}

/// The neighbours of action point `a` (of `directions` × `distances`, direction-major):
/// directions ± 1 at the same distance, then distances ± 1 in the same direction, in
/// that order (sums over them are then the same to the bit wherever they are taken).
pub(crate) fn neighbour_points(
    a: usize,
    directions: usize,
    distances: usize,
) -> impl Iterator<Item = usize> {
    let (dir, dist) = (a / distances, a % distances);
    let d = directions;
    let around = [
        (d > 1).then(|| ((dir + 1) % d) * distances + dist),
        (d > 2).then(|| ((dir + d - 1) % d) * distances + dist),
        (dist + 1 < distances).then(|| a + 1),
        (dist > 0).then(|| a - 1),
    ];
    around.into_iter().flatten()
}

impl Table {
    /// The posterior (mean, sd) of (g, s, a) under configuration `c`, cm: its own
    /// samples (Hold: its samples over all states) on the neighbour-updated prior.
    pub fn posterior_of(&self, c: &BanditConfig, g: usize, s: usize, a: usize) -> (f64, f64) {
        let nb = if c.neighbour_weight > 0.0 {
            self.neighbours(g, s, a)
        } else {
            (0.0, 0.0)
        };
        let own = if a < self.points() {
            self.own(g, s, a)
        } else {
            self.hold_all_states(g)
        };
        posterior(
            own,
            nb,
            c.neighbour_weight,
            c.prior_mean_cm,
            c.prior_count,
            c.noise_cm,
        )
    }
}

/// The Gaussian posterior (mean, sd) of an action's mean reward, cm. Its prior mean is
/// the global prior `prior_mean` (worth `prior_count` samples) updated by the
/// neighbours' samples at weight `w` (the generalisation between neighbouring points);
/// that prior, worth `prior_count` samples, is then updated by the action's own samples;
/// the width is `noise / √(own count + prior_count)`.
#[allow(clippy::too_many_arguments)]
pub fn posterior(
    own: (f64, f64),
    neighbours: (f64, f64),
    w: f64,
    prior_mean: f64,
    prior_count: f64,
    noise: f64,
) -> (f64, f64) {
    let mu0 = (w * neighbours.1 + prior_count * prior_mean) / (w * neighbours.0 + prior_count);
    let m = own.0 + prior_count;
    ((own.1 + prior_count * mu0) / m, noise / m.sqrt())
}

#[cfg(test)]
mod tests {
    use super::*;
    use brids_geom::deg;

    #[test]
    fn bearing_states_by_hand() {
        let b = Pose::new(0.0, 0.0, deg(90.0));
        // Sub-goal straight ahead (+y): bearing 0 → sector 0.
        assert_eq!(bearing_state(&b, Vec2::new(0.0, 10.0), 8), 0);
        // To the right (+x): bearing −90° → sector −2 mod 8 = 6.
        assert_eq!(bearing_state(&b, Vec2::new(10.0, 0.0), 8), 6);
        // Behind-left (−x, −y): angle −135°, bearing −225° = +135° → 3; with 16
        // sectors of 22.5°, 135 / 22.5 = 6.
        assert_eq!(bearing_state(&b, Vec2::new(-10.0, -10.0), 8), 3);
        assert_eq!(bearing_state(&b, Vec2::new(-10.0, -10.0), 16), 6);
        // At the beetle: sector 0.
        assert_eq!(bearing_state(&b, Vec2::new(0.0, 0.0), 8), 0);
    }

    #[test]
    fn mirror_and_neighbours_by_hand() {
        // 8 states, 8 directions × 3 distances.
        let mut t = Table::new(1, 8, 8, 3);
        // State 1 (goal 45° left), action 4 = direction 1 at the middle distance; its
        // mirror is state 7, direction 7 → action 22.
        assert_eq!(t.mirrored(1, 4), (7, 22));
        assert_eq!(t.mirrored(0, 1), (0, 1)); // straight ahead is its own mirror
        t.add(0, 1, 4, 6.0, true);
        t.add(0, 0, 1, 3.0, true);
        assert_eq!((t.n[22 + 7 * 24], t.sum[22 + 7 * 24]), (1.0, 6.0));
        assert_eq!(t.n[1], 1.0); // self-mirror counted once
        // Neighbours of (state 1, action 1 = dir 0, 26 cm): dir 1 same distance is
        // action 4 (one sample of 6); dir 7 is action 22 (none); distances 23 and 29 cm
        // are actions 0 and 2 (none).
        assert_eq!(t.neighbours(0, 1, 1), (1.0, 6.0));
        assert_eq!(t.own(0, 1, 1), (0.0, 0.0));
        // Posterior with w = 0.5, prior mean 2 worth 1 sample, noise 4: prior mean
        // μ0 = (0.5 · 6 + 1 · 2) / (0.5 · 1 + 1) = 5 / 1.5; no own samples, so the mean
        // is μ0 and the sd 4 / √1.
        let (m, sd) = posterior((0.0, 0.0), (1.0, 6.0), 0.5, 2.0, 1.0, 4.0);
        assert!((m - 5.0 / 1.5).abs() < 1e-12 && sd == 4.0);
        // With two own samples summing to 2: (2 + 1 · 5/1.5) / 3, sd 4 / √3.
        let (m, sd) = posterior((2.0, 2.0), (1.0, 6.0), 0.5, 2.0, 1.0, 4.0);
        assert!((m - (2.0 + 5.0 / 1.5) / 3.0).abs() < 1e-12);
        assert!((sd - 4.0 / 3f64.sqrt()).abs() < 1e-12);
    }
}

#[cfg(test)]
mod mirror_property {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        /// Reflecting the world across the x axis (y → −y, heading → −heading) maps a
        /// state to its mirror image: the encoding is as symmetric as the mirror update
        /// assumes (away from sector boundaries, which have measure zero).
        #[test]
        fn reflected_world_gives_the_mirrored_state(
            h in -3.1f64..3.1, gx in -50.0f64..50.0, gy in -50.0f64..50.0, half in 1usize..8
        ) {
            let sectors = 2 * half;
            let b = Pose::new(1.0, 2.0, h);
            let g = Vec2::new(gx, gy);
            let width = TAU / sectors as f64;
            let bearing = wrap_angle((g - b.pos).angle() - h);
            let frac = ((bearing + width / 2.0) / width).fract().abs();
            prop_assume!(frac > 1e-6 && frac < 1.0 - 1e-6 && (g - b.pos).norm() > 1e-3);
            let rb = Pose::new(1.0, -2.0, -h);
            let rg = Vec2::new(gx, -gy);
            let t = Table::new(1, sectors, 8, 1);
            let s = bearing_state(&b, g, sectors);
            prop_assert_eq!(bearing_state(&rb, rg, sectors), t.mirrored(s, 0).0);
        }
    }
}
