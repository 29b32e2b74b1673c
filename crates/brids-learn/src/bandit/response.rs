//! The response model (`[bandit] model = "response"`, presets `B+model`, `II+model`): what
//! the beetle does when a robot sprays from an action point, learnt once for every
//! sub-goal, then scored for the state at hand.
//!
//! The beetle reacts to where the odor comes from in its own body frame; where the
//! sub-goal lies does not change the reaction, only what it is worth. So per action point
//! (per table group) the model keeps the beetle's displacement over the iteration,
//! measured in its body frame at the iteration's start (x ahead, y to the left, cm), as a
//! sample count and sums, plus the count of iterations that ended the episode badly
//! (restricted zone, off the platform). An action is scored by Thompson sampling: a draw
//! of its mean displacement from a Gaussian posterior (per component; mean shrunk toward a
//! prior that its neighbouring points inform, sd `noise_cm / √(n + prior_count)`), turned
//! into the exact predicted progress toward the sub-goal from the beetle's exact pose,
//! `|b − g| − |b + R(ψ)·disp − g|`, plus an optimism bonus that fades with samples, minus
//! the end penalty times the point's bad-end rate. No bearing sectors: every iteration
//! informs every future state.

use brids_geom::{Pose, Vec2};

/// Displacement statistics per `[group][action point]`, flattened.
#[derive(Debug, Clone, PartialEq)]
pub struct Response {
    /// Groups (robots × fields that keep separate statistics, as the table's).
    pub groups: usize,
    /// Action directions.
    pub directions: usize,
    /// Action distances.
    pub distances: usize,
    /// Samples (weights: a self-mirror point's sample counts once, split over its two
    /// reflections).
    pub n: Vec<f64>,
    /// Sum of the displacement ahead (body-frame x), cm.
    pub sum_x: Vec<f64>,
    /// Sum of the displacement to the left (body-frame y), cm.
    pub sum_y: Vec<f64>,
    /// Samples whose iteration ended the episode in a restricted zone or off the platform.
    pub bad: Vec<f64>,
}

/// One observed reaction to a point.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sample {
    /// Displacement over the iteration, body frame at its start (x ahead, y left), cm.
    pub disp: Vec2,
    /// The iteration ended the episode in a restricted zone or off the platform.
    pub bad: bool,
}

/// One action's posterior, ready to be scored.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Posterior {
    /// Posterior mean of the displacement, body frame (x ahead, y left), cm.
    pub mean: Vec2,
    /// Posterior sd of each component of the mean, cm.
    pub sd: f64,
    /// Optimism bonus, cm: `prior_mean_cm · prior_count / (n + prior_count)`.
    pub bonus_cm: f64,
    /// Bad-end rate per iteration: `bad / (n + prior_count)`.
    pub bad_rate: f64,
}

/// The prior settings a posterior is built with (from `[bandit]`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Prior {
    /// Weight of the neighbouring points' samples in the prior mean, [0, 1].
    pub neighbour_weight: f64,
    /// Optimism, cm per iteration, fading as `prior_count / (n + prior_count)`.
    pub prior_mean_cm: f64,
    /// Weight of the prior, samples (> 0).
    pub prior_count: f64,
    /// Noise of one displacement component, cm (> 0).
    pub noise_cm: f64,
}

impl Prior {
    /// The prior settings of a `[bandit]` configuration.
    pub fn of(c: &super::config::BanditConfig) -> Self {
        Prior {
            neighbour_weight: c.neighbour_weight,
            prior_mean_cm: c.prior_mean_cm,
            prior_count: c.prior_count,
            noise_cm: c.noise_cm,
        }
    }
}

impl Response {
    /// Empty statistics.
    pub fn new(groups: usize, directions: usize, distances: usize) -> Self {
        let len = groups * directions * distances;
        Response {
            groups,
            directions,
            distances,
            n: vec![0.0; len],
            sum_x: vec![0.0; len],
            sum_y: vec![0.0; len],
            bad: vec![0.0; len],
        }
    }

    /// Action points per group.
    pub fn points(&self) -> usize {
        self.directions * self.distances
    }

    fn index(&self, g: usize, a: usize) -> usize {
        g * self.points() + a
    }

    /// The mirror image of action point `a`: direction negated, distance kept.
    pub fn mirrored(&self, a: usize) -> usize {
        let (dir, dist) = (a / self.distances, a % self.distances);
        ((self.directions - dir) % self.directions) * self.distances + dist
    }

    fn add_weighted(&mut self, g: usize, a: usize, s: &Sample, w: f64) {
        let i = self.index(g, a);
        self.n[i] += w;
        self.sum_x[i] += w * s.disp.x;
        self.sum_y[i] += w * s.disp.y;
        self.bad[i] += w * f64::from(u8::from(s.bad));
    }

    /// Adds one sample after spraying from `a`. With `mirror` the reflected sample (a's
    /// mirror image, y negated) is added too; a point that is its own
    /// mirror image gets half of each, so its count grows by one.
    pub fn add(&mut self, g: usize, a: usize, s: &Sample, mirror: bool) {
        if !mirror {
            return self.add_weighted(g, a, s, 1.0);
        }
        let m = self.mirrored(a);
        let flipped = Sample {
            disp: Vec2::new(s.disp.x, -s.disp.y),
            bad: s.bad,
        };
        let w = if m == a { 0.5 } else { 1.0 };
        self.add_weighted(g, a, s, w);
        self.add_weighted(g, m, &flipped, w);
    }

    /// Own (n, Σx, Σy, bad) of (g, a).
    pub fn own(&self, g: usize, a: usize) -> (f64, Vec2, f64) {
        let i = self.index(g, a);
        (
            self.n[i],
            Vec2::new(self.sum_x[i], self.sum_y[i]),
            self.bad[i],
        )
    }

    /// Summed (n, Σdisp) of a's neighbours: directions ± 1 at the same distance,
    /// distances ± 1 in the same direction.
    pub fn neighbours(&self, g: usize, a: usize) -> (f64, Vec2) {
        super::table::neighbour_points(a, self.directions, self.distances).fold(
            (0.0, Vec2::new(0.0, 0.0)),
            |(n, s), j| {
                let (jn, js, _) = self.own(g, j);
                (n + jn, s + js)
            },
        )
    }

    /// The posterior of (g, a): prior mean μ₀ = w·Σ_nb / (w·n_nb + n₀) (the neighbours'
    /// samples at weight w, pulled toward no displacement by n₀ samples), then
    /// mean = (Σ + n₀·μ₀) / (n + n₀), sd = noise / √(n + n₀).
    pub fn posterior(&self, g: usize, a: usize, p: &Prior) -> Posterior {
        let (n, sum, bad) = self.own(g, a);
        let (nb_n, nb_sum) = if p.neighbour_weight > 0.0 {
            self.neighbours(g, a)
        } else {
            (0.0, Vec2::new(0.0, 0.0))
        };
        let w = p.neighbour_weight;
        let mu0 = nb_sum * (w / (w * nb_n + p.prior_count));
        let m = n + p.prior_count;
        Posterior {
            mean: (sum + mu0 * p.prior_count) * (1.0 / m),
            sd: p.noise_cm / m.sqrt(),
            bonus_cm: p.prior_mean_cm * p.prior_count / m,
            bad_rate: bad / m,
        }
    }
}

/// A displacement in the body frame of `pose` (x ahead, y to the left), cm.
pub fn body_displacement(pose: &Pose, to: Vec2) -> Vec2 {
    (to - pose.pos).rotated(-pose.heading_rad)
}

/// Predicted progress toward `subgoal` if a beetle at `pose` moves by `disp` (its body
/// frame), cm: `|b − g| − |b + R(ψ)·disp − g|`.
pub fn predicted_progress_cm(pose: &Pose, disp: Vec2, subgoal: Vec2) -> f64 {
    let moved = pose.pos + disp.rotated(pose.heading_rad);
    (pose.pos - subgoal).norm() - (moved - subgoal).norm()
}

#[cfg(test)]
mod tests {
    use super::*;
    use brids_geom::deg;

    fn sample(x: f64, y: f64, bad: bool) -> Sample {
        Sample {
            disp: Vec2::new(x, y),
            bad,
        }
    }

    fn close(a: f64, b: f64) -> bool {
        (a - b).abs() < 1e-9
    }

    #[test]
    fn body_frame_and_predicted_progress_by_hand() {
        // A beetle at (10, 10) facing +y (90°): a point 3 cm further along +y is 3 cm
        // ahead (x = 3), one at (8, 10) is 2 cm to its left (y = +2).
        let b = Pose::new(10.0, 10.0, deg(90.0));
        let d = body_displacement(&b, Vec2::new(10.0, 13.0));
        assert!(close(d.x, 3.0) && close(d.y, 0.0));
        let d = body_displacement(&b, Vec2::new(8.0, 10.0));
        assert!(close(d.x, 0.0) && close(d.y, 2.0));
        // Sub-goal at (10, 30), 20 cm ahead: 3 cm ahead brings it 3 cm closer.
        let g = Vec2::new(10.0, 30.0);
        assert!(close(
            predicted_progress_cm(&b, Vec2::new(3.0, 0.0), g),
            3.0
        ));
        // 4 cm to the left puts it at (6, 10): |(6, 10) − (10, 30)| = √(16 + 400), so
        // progress 20 − √416 ≈ −0.396.
        let p = predicted_progress_cm(&b, Vec2::new(0.0, 4.0), g);
        assert!(close(p, 20.0 - 416f64.sqrt()));
    }

    #[test]
    fn mirror_update_by_hand() {
        // 8 directions × 3 distances. Action 4 = direction 1 (45° left) at 26 cm; its
        // mirror is direction 7 at 26 cm = 22.
        let mut r = Response::new(1, 8, 3);
        assert_eq!(r.mirrored(4), 22);
        assert_eq!(r.mirrored(1), 1); // straight ahead is its own mirror
        r.add(0, 4, &sample(2.0, 1.0, false), true);
        assert_eq!(r.own(0, 4), (1.0, Vec2::new(2.0, 1.0), 0.0));
        assert_eq!(r.own(0, 22), (1.0, Vec2::new(2.0, -1.0), 0.0));
        // A self-mirror point: half of (3, 2) and half of (3, −2), one sample in all.
        r.add(0, 1, &sample(3.0, 2.0, true), true);
        assert_eq!(r.own(0, 1), (1.0, Vec2::new(3.0, 0.0), 1.0));
        // Without the mirror only the point itself.
        r.add(0, 7, &sample(1.0, 1.0, false), false);
        assert_eq!(r.own(0, 17), (0.0, Vec2::new(0.0, 0.0), 0.0));
    }

    #[test]
    fn posterior_by_hand() {
        let mut r = Response::new(1, 8, 3);
        // Action 4's neighbours: 7 (dir 2), 1 (dir 0), 5 (29 cm), 3 (23 cm).
        r.add(0, 7, &sample(4.0, 0.0, false), false);
        r.add(0, 5, &sample(2.0, 2.0, false), false);
        let p = Prior {
            neighbour_weight: 0.5,
            prior_mean_cm: 2.0,
            prior_count: 1.0,
            noise_cm: 3.0,
        };
        // μ₀ = 0.5 · (6, 2) / (0.5 · 2 + 1) = (1.5, 0.5); no own samples: mean μ₀, sd
        // 3 / √1, bonus 2 · 1 / 1.
        let q = r.posterior(0, 4, &p);
        assert!(close(q.mean.x, 1.5) && close(q.mean.y, 0.5));
        assert!(close(q.sd, 3.0) && close(q.bonus_cm, 2.0) && q.bad_rate == 0.0);
        // Two own samples (1, 1) and (3, −1), one bad: mean ((4, 0) + (1.5, 0.5)) / 3,
        // sd 3 / √3, bonus 2 / 3, bad rate 1 / 3.
        r.add(0, 4, &sample(1.0, 1.0, true), false);
        r.add(0, 4, &sample(3.0, -1.0, false), false);
        let q = r.posterior(0, 4, &p);
        assert!(close(q.mean.x, 5.5 / 3.0) && close(q.mean.y, 0.5 / 3.0));
        assert!(close(q.sd, 3f64.sqrt()) && close(q.bonus_cm, 2.0 / 3.0));
        assert!(close(q.bad_rate, 1.0 / 3.0));
    }
}
