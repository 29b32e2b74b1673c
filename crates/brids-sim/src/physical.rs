//! The simulated world as physics only: what the fake lab (`brids fake-lab`) runs behind
//! the real protocols. No learner, no planner, no iterations: whoever holds it sets each
//! robot's wheel speeds and pump, advances time, and reads poses, as a host does with real
//! robots and a tracker.
//!
//! Everything physical is the simulator's own code, shared with [`crate::Env`] and never
//! copied: the start rules for beetles and robots, the e-puck kinematics with their wheel
//! noise, refused moves into walls, restricted zones and other robots, the beetle model
//! living every `timing.beetle_dt_s` under the odor of the robots whose pumps are on, and
//! contact shocks. One seeded ChaCha8 generator drives it all, so the same seed, the same
//! placements and the same command sequence at the same times give the same trajectory.
//!
//! Time runs in whole control steps of `timing.control_period_s`: [`PhysicalWorld::advance`]
//! accumulates the time asked for and runs every step that has fully elapsed.

use crate::SimError;
use crate::beetle::{Beetle, BeetleTraits, Behaviour, Source};
use crate::config::SimParams;
use crate::env::{beetles_live, move_robot, shock_contacts, start_beetles, start_robots};
use crate::robot::{Nav, Robot};
use brids_env::Arena;
use brids_geom::{Pose, Vec2};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

/// What can be seen of the beetle on the table (the hidden state too: this is ground
/// truth, for tests and the fake lab's log, never for a learner).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BeetleView {
    /// Which beetle (0-based id, as placed).
    pub id: usize,
    /// Its pose, arena cm and radians.
    pub pose: Pose,
    /// Its behaviour state.
    pub behaviour: Behaviour,
    /// Its odor adaptation A (the time-filtered stimulus, docs/PAPER.md §12): rises while a
    /// pump blows at it, decays otherwise.
    pub adaptation: f64,
    /// Its fear (from shocks).
    pub fear: f64,
}

/// Where the robots go when a beetle is placed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RobotsAtPlacement {
    /// Put back in the robot start area by the simulator's start rules (what the
    /// simulator does at every episode's start).
    ToStart,
    /// Left where they are (a real table between episodes).
    Stay,
}

/// The physical world: robots driven by wheel speeds and pumps, at most one beetle on
/// the table.
#[derive(Debug, Clone)]
pub struct PhysicalWorld {
    arena: Arena,
    params: SimParams,
    nav: Nav,
    traits: Vec<BeetleTraits>,
    rng: ChaCha8Rng,
    /// The beetle on the table (empty until the first placement) and its id.
    beetles: Vec<Beetle>,
    beetle_id: Option<usize>,
    robots: Vec<Robot>,
    /// Each robot's commanded wheel speeds, cm/s (left, right).
    wheels_cm_s: Vec<(f64, f64)>,
    sources: Vec<Source>,
    contact: Vec<bool>,
    tick_start: Vec<Vec2>,
    tick: u64,
    /// Time asked for by `advance`, s (at least `tick × dt`).
    asked_s: f64,
    shocks: u32,
}

impl PhysicalWorld {
    /// A world of `n_robots` robots (at least one) on `arena`, with the beetles
    /// `traits` (beetle id b at index b, e.g. from [`crate::SimWorld::draw_beetles`])
    /// waiting off the table. The robots start in the robot start area, placed by the
    /// start rules from `seed`.
    pub fn new(
        arena: Arena,
        params: SimParams,
        n_robots: usize,
        traits: Vec<BeetleTraits>,
        seed: u64,
    ) -> Result<Self, SimError> {
        if n_robots == 0 {
            return Err(SimError::BadCall(
                "a physical world needs at least one robot".into(),
            ));
        }
        let nav = Nav::new(&arena, &params.robot);
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut robots = Vec::new();
        start_robots(&arena, &[], n_robots, &mut rng, &mut robots);
        Ok(PhysicalWorld {
            nav,
            traits,
            rng,
            beetles: Vec::new(),
            beetle_id: None,
            tick_start: robots.iter().map(|r| r.pose.pos).collect(),
            wheels_cm_s: vec![(0.0, 0.0); n_robots],
            robots,
            sources: Vec::new(),
            contact: Vec::new(),
            tick: 0,
            asked_s: 0.0,
            shocks: 0,
            arena,
            params,
        })
    }

    /// Puts beetle `beetle` on the table (taking off the one there) by the simulator's
    /// start rules, drawing from a generator seeded with `seed` as [`crate::Env::reset`]
    /// does: with [`RobotsAtPlacement::ToStart`] the beetle and the robots are exactly
    /// where `Env::reset(seed, &[traits[beetle]])` puts them. Wheels stop and pumps turn
    /// off. The clock runs on.
    pub fn place(
        &mut self,
        beetle: usize,
        seed: u64,
        robots: RobotsAtPlacement,
    ) -> Result<(), SimError> {
        let traits = *self.traits.get(beetle).ok_or_else(|| {
            SimError::BadCall(format!(
                "beetle {beetle} does not exist (there are {})",
                self.traits.len()
            ))
        })?;
        self.rng = ChaCha8Rng::seed_from_u64(seed);
        start_beetles(
            &self.arena,
            &self.params,
            &[traits],
            &mut self.rng,
            &mut self.beetles,
        );
        if robots == RobotsAtPlacement::ToStart {
            let n = self.robots.len();
            start_robots(
                &self.arena,
                &self.beetles,
                n,
                &mut self.rng,
                &mut self.robots,
            );
        }
        for (r, w) in self.robots.iter_mut().zip(&mut self.wheels_cm_s) {
            r.pump_on = false;
            *w = (0.0, 0.0);
        }
        self.beetle_id = Some(beetle);
        self.contact.clear();
        self.contact.resize(self.robots.len(), false);
        Ok(())
    }

    /// Takes the beetle off the table.
    pub fn remove_beetle(&mut self) {
        self.beetles.clear();
        self.beetle_id = None;
        self.contact.clear();
    }

    /// Sets robot `k`'s wheel speeds (left, right), cm/s, clamped to the motors'
    /// `robot.max_wheel_speed_cm_s`; a non-finite speed is 0. Held until changed.
    pub fn set_wheels(
        &mut self,
        k: usize,
        left_cm_s: f64,
        right_cm_s: f64,
    ) -> Result<(), SimError> {
        let max = self.params.robot.max_wheel_speed_cm_s;
        let clamp = |v: f64| {
            if v.is_finite() {
                v.clamp(-max, max)
            } else {
                0.0
            }
        };
        let r = self.robot_mut(k)?;
        // The heading's unit vector from the angle itself, so it never drifts.
        r.fwd = r.pose.forward();
        self.wheels_cm_s[k] = (clamp(left_cm_s), clamp(right_cm_s));
        Ok(())
    }

    /// Switches robot `k`'s pump on or off: its odor reaches the beetle from the next
    /// beetle step on.
    pub fn set_pump(&mut self, k: usize, on: bool) -> Result<(), SimError> {
        self.robot_mut(k)?.pump_on = on;
        Ok(())
    }

    fn robot_mut(&mut self, k: usize) -> Result<&mut Robot, SimError> {
        let n = self.robots.len();
        self.robots
            .get_mut(k)
            .ok_or_else(|| SimError::BadCall(format!("robot {k} does not exist (there are {n})")))
    }

    /// Lets `dt_s` seconds pass (a negative or non-finite value counts as 0): runs every
    /// control step that has now fully elapsed. Returns how many ran.
    pub fn advance(&mut self, dt_s: f64) -> u64 {
        if dt_s.is_finite() && dt_s > 0.0 {
            self.asked_s += dt_s;
        }
        let dt = self.params.timing.control_period_s;
        let mut ran = 0;
        while ((self.tick + 1) as f64) * dt <= self.asked_s + 1e-9 {
            self.tick_once();
            ran += 1;
        }
        ran
    }

    fn tick_once(&mut self) {
        let cfg = &self.params.robot;
        let dt = self.params.timing.control_period_s;
        self.tick_start.clear();
        self.tick_start
            .extend(self.robots.iter().map(|r| r.pose.pos));
        for k in 0..self.robots.len() {
            let wheels = self.wheels_cm_s[k];
            if wheels == (0.0, 0.0) {
                continue;
            }
            let start = (self.robots[k].pose, self.robots[k].fwd);
            move_robot(
                &self.arena,
                &self.nav,
                &mut self.robots,
                k,
                start,
                wheels,
                dt,
                cfg,
                &mut self.rng,
            );
        }
        self.tick += 1;
        if self.beetles.is_empty() {
            return;
        }
        if self.tick % self.params.ticks_per_beetle_step() as u64 == 0 {
            beetles_live(
                &self.params,
                &self.arena,
                &mut self.robots,
                &mut self.beetles,
                &mut self.sources,
                &mut self.rng,
            );
        }
        self.shocks += shock_contacts(
            &self.params,
            &mut self.beetles,
            &self.robots,
            &self.tick_start,
            &mut self.contact,
            &mut self.rng,
        );
    }

    /// The world's clock: control steps run × `timing.control_period_s`, s.
    pub fn time_s(&self) -> f64 {
        self.tick as f64 * self.params.timing.control_period_s
    }

    /// The time asked for so far by [`PhysicalWorld::advance`], s: the world's clock
    /// between control steps (poses change only at [`PhysicalWorld::time_s`], the last
    /// whole step, at most one control period behind).
    pub fn clock_s(&self) -> f64 {
        self.asked_s
    }

    /// Number of robots.
    pub fn n_robots(&self) -> usize {
        self.robots.len()
    }

    /// Number of beetles that can be placed.
    pub fn n_beetles(&self) -> usize {
        self.traits.len()
    }

    /// Robot `k`'s pose (arena cm, radians), if it exists.
    pub fn robot_pose(&self, k: usize) -> Option<Pose> {
        self.robots.get(k).map(|r| r.pose)
    }

    /// Whether robot `k`'s pump is on.
    pub fn pump_on(&self, k: usize) -> bool {
        self.robots.get(k).is_some_and(|r| r.pump_on)
    }

    /// Robot `k`'s wheel speeds as set (after clamping), cm/s.
    pub fn wheels_cm_s(&self, k: usize) -> Option<(f64, f64)> {
        self.wheels_cm_s.get(k).copied()
    }

    /// The beetle on the table, if any.
    pub fn beetle(&self) -> Option<BeetleView> {
        let (b, id) = (self.beetles.first()?, self.beetle_id?);
        Some(BeetleView {
            id,
            pose: b.pose,
            behaviour: b.state,
            adaptation: b.adaptation,
            fear: b.fear,
        })
    }

    /// Robot–beetle contacts so far.
    pub fn shocks(&self) -> u32 {
        self.shocks
    }

    /// The arena.
    pub fn arena(&self) -> &Arena {
        &self.arena
    }

    /// The parameters.
    pub fn params(&self) -> &SimParams {
        &self.params
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Env;
    use brids_geom::ActionSet;

    fn quiet() -> SimParams {
        let mut c = crate::SimConfig::default();
        c.robot.wheel_noise_frac = 0.0;
        c.validate("<test>").unwrap()
    }

    fn world(params: SimParams, n: usize) -> PhysicalWorld {
        let traits = vec![BeetleTraits::typical(params.beetle()); 2];
        PhysicalWorld::new(Arena::v1(), params, n, traits, 5).unwrap()
    }

    #[test]
    fn placement_is_the_simulators_start() {
        let params = SimParams::default();
        let mut w = world(params.clone(), 2);
        w.place(1, 42, RobotsAtPlacement::ToStart).unwrap();
        let mut env = Env::new(Arena::v1(), params, 2, ActionSet::paper24()).unwrap();
        let obs = env.reset(42, &[w.traits[1]]).unwrap();
        let b = w.beetle().unwrap();
        assert_eq!(b.id, 1);
        assert_eq!(b.pose, obs.now.beetles[0].pose);
        assert_eq!(Some(b.behaviour), env.beetle_behaviour(0));
        for k in 0..2 {
            assert_eq!(w.robot_pose(k), Some(obs.now.robots[k]));
        }
        // Staying robots stay.
        let before = w.robot_pose(0);
        w.place(0, 43, RobotsAtPlacement::Stay).unwrap();
        assert_eq!(w.robot_pose(0), before);
        assert!(w.place(2, 1, RobotsAtPlacement::Stay).is_err());
    }

    #[test]
    fn wheels_move_a_robot_by_the_kinematics() {
        let mut w = world(quiet(), 1);
        let p0 = w.robot_pose(0).unwrap();
        // Both wheels 5 cm/s for 1 s (8 steps of 0.125 s): 5 cm straight ahead (the
        // start area is clear of walls; a refused move would fall short).
        w.set_wheels(0, 5.0, 5.0).unwrap();
        assert_eq!(w.advance(0.5), 4);
        assert_eq!(w.advance(0.5), 4);
        let p1 = w.robot_pose(0).unwrap();
        assert!((w.time_s() - 1.0).abs() < 1e-12);
        assert!((p1.heading_rad - p0.heading_rad).abs() < 1e-12);
        let moved = p1.pos - p0.pos;
        assert!((moved.norm_plain() - 5.0).abs() < 1e-9, "{moved:?}");
        assert!((moved.angle() - p0.heading_rad).abs() < 1e-9);
        // Spin: (−2.65, 2.65) cm/s on a 5.3 cm base is 1 rad/s; 0.25 s → 0.25 rad.
        w.set_wheels(0, -2.65, 2.65).unwrap();
        w.advance(0.25);
        let p2 = w.robot_pose(0).unwrap();
        let turned = brids_geom::wrap_angle_near(p2.heading_rad - p1.heading_rad);
        assert!((turned - 0.25).abs() < 1e-9 && p2.pos.dist_plain(p1.pos) < 1e-9);
        // Past the motors' limit (12.8 cm/s) the speed is clamped; NaN is 0.
        w.set_wheels(0, 100.0, f64::NAN).unwrap();
        assert_eq!(w.wheels_cm_s(0), Some((12.8, 0.0)));
        // Partial steps wait: 0.1 s is less than one 0.125 s step.
        w.set_wheels(0, 0.0, 0.0).unwrap();
        let t = w.time_s();
        assert_eq!(w.advance(0.1), 0);
        assert!((w.clock_s() - (t + 0.1)).abs() < 1e-12 && w.time_s() == t);
        assert_eq!(w.advance(0.03), 1);
    }

    #[test]
    fn a_pump_blowing_at_the_beetle_raises_its_stimulus() {
        let mut on = world(SimParams::default(), 1);
        on.place(0, 9, RobotsAtPlacement::ToStart).unwrap();
        let mut off = on.clone();
        on.set_pump(0, true).unwrap();
        assert!(on.pump_on(0) && !off.pump_on(0));
        on.advance(2.0);
        off.advance(2.0);
        assert!(on.beetle().unwrap().adaptation > 0.0);
        assert_eq!(off.beetle().unwrap().adaptation, 0.0);
    }

    #[test]
    fn the_same_seed_and_commands_give_the_same_trajectory() {
        let run = || {
            let mut w = world(SimParams::default(), 2);
            w.place(0, 3, RobotsAtPlacement::ToStart).unwrap();
            let mut trace = Vec::new();
            for i in 0..80 {
                w.set_wheels(i % 2, 6.0, 4.0 + (i % 5) as f64).unwrap();
                w.set_pump(1, i % 3 == 0).unwrap();
                w.advance(0.1);
                trace.push((w.robot_pose(0), w.robot_pose(1), w.beetle().unwrap().pose));
            }
            trace
        };
        let (a, b) = (run(), run());
        assert_eq!(a, b);
        // And the noise does something: two different seeds differ.
        let mut w = world(SimParams::default(), 1);
        let mut v = w.clone();
        w.place(0, 1, RobotsAtPlacement::Stay).unwrap();
        v.place(0, 2, RobotsAtPlacement::Stay).unwrap();
        w.set_wheels(0, 5.0, 5.0).unwrap();
        v.set_wheels(0, 5.0, 5.0).unwrap();
        w.advance(1.0);
        v.advance(1.0);
        assert_ne!(w.robot_pose(0), v.robot_pose(0));
    }
}
