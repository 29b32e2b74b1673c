//! One environment as Python sees it: brids-lab's replication world (the simulator behind
//! brids-env's `Environment`), stepped one iteration at a time, with the observation
//! encodings and the rewards (brids-learn's reward models) computed here, in Rust.

use crate::spec::{ObsKind, RewardSource, Spec};
use brids_env::{EndReason, Environment, Observation, Snapshot, Status, Step};
use brids_geom::{Pose, Vec2};
use brids_lab::seeds;
use brids_learn::{RewardModel, StateEncoding, goal_progress_cm, robot_approach_cm};
use brids_sim::SimReplication;

/// Bound of every entry of the vector observation (positions are scaled by the
/// platform's larger side, so they stay well inside it).
pub const VECTOR_BOUND: f32 = 2.0;
/// Entries of the vector observation before the robots': beetle x, y (platform
/// fractions), cos and sin of its heading, sub-goal dx, dy (beetle frame), iteration and
/// time as fractions of their caps.
const HEAD: usize = 8;
/// Entries per robot: dx, dy in the beetle's frame, cos and sin of its heading relative
/// to the beetle's.
const PER_ROBOT: usize = 4;

/// The code of an episode that still runs, in [`EnvCore::end_code`].
pub const RUNNING: i8 = -1;

/// One environment.
pub struct EnvCore {
    world: SimReplication,
    reward: RewardSource,
    obs_kind: ObsKind,
    encoding: StateEncoding,
    fields: usize,
    robots: usize,
    actions: usize,
    beetle_of_episode: Vec<usize>,
    max_iterations: f64,
    max_time_s: f64,
    scale_cm: f64,
    width_cm: f64,
    height_cm: f64,
    /// The replication whose beetles it faces.
    replication: u32,
    /// The stream episode seeds come from, and how many episodes it gave.
    base_seed: u64,
    episodes: usize,
    /// The episode now: its simulator seed and beetle (0-based).
    sim_seed: u64,
    beetle: usize,
    reset_obs: Option<Observation>,
    last: Option<Step>,
    rewards: Vec<f64>,
    e_cm: Vec<f64>,
    d_cm: f64,
}

impl EnvCore {
    /// A fresh environment of `spec` facing the beetles of replication
    /// `spec.replication + offset` (call a reset before stepping).
    pub fn new(spec: &Spec, offset: u32) -> Result<Self, String> {
        let exp = &spec.experiment;
        let r = spec.replication + offset;
        let world = exp
            .replication_env(spec.run_seed, r)
            .map_err(|e| e.to_string())?;
        let p = world.env().params().config();
        let arena = world.env().arena();
        let (w, h) = (arena.width_cm(), arena.height_cm());
        let robots = world.robots();
        Ok(EnvCore {
            reward: spec.reward.clone(),
            obs_kind: spec.obs,
            encoding: exp.preset.learner.state_encoding(),
            fields: arena.areas().len().max(1),
            robots,
            actions: world.action_set().len(),
            beetle_of_episode: exp.preset.beetle_of_episode.clone(),
            max_iterations: f64::from(p.episode.max_iterations.max(1)),
            max_time_s: p.episode.max_time_s.max(1e-9),
            scale_cm: w.max(h),
            width_cm: w,
            height_cm: h,
            base_seed: spec.replication_seed(offset),
            replication: r,
            episodes: 0,
            sim_seed: 0,
            beetle: 0,
            reset_obs: None,
            last: None,
            rewards: vec![0.0; robots],
            e_cm: vec![0.0; robots],
            d_cm: 0.0,
            world,
        })
    }

    /// The replication whose beetles it faces.
    pub fn replication(&self) -> u32 {
        self.replication
    }
    /// Robots (agents).
    pub fn robots(&self) -> usize {
        self.robots
    }
    /// Actions per robot.
    pub fn actions(&self) -> usize {
        self.actions
    }
    /// The number of discrete observations: fields × states.
    pub fn discrete_states(&self) -> usize {
        self.fields * self.encoding.states()
    }
    /// Entries of one agent's vector observation.
    pub fn vector_len(&self) -> usize {
        HEAD + PER_ROBOT * self.robots + self.fields
    }
    /// The observation form.
    pub fn obs_kind(&self) -> ObsKind {
        self.obs_kind
    }
    /// The simulated replication (arena, parameters).
    pub fn world(&self) -> &SimReplication {
        &self.world
    }

    /// Seeds the episode stream: the next reset is the stream's first episode.
    pub fn seed(&mut self, seed: u64) {
        self.base_seed = seed;
        self.episodes = 0;
    }

    /// Starts the stream's next episode: simulator seed `episode_seed(stream, k)` and
    /// beetle `beetle_of_episode[k]` (cycled) for the k-th reset since seeding, which is
    /// exactly episode k of `brids run` when the stream is a replication's seed.
    pub fn reset(&mut self) -> Result<(), String> {
        let k = self.episodes;
        let seed = seeds::episode_seed(self.base_seed, k);
        let beetle = self.beetle_of_episode[k % self.beetle_of_episode.len()];
        self.reset_exact(seed, beetle)?;
        self.episodes = k + 1;
        Ok(())
    }

    /// Starts an episode with simulator seed `seed` and beetle `beetle` (0-based).
    pub fn reset_exact(&mut self, seed: u64, beetle: usize) -> Result<(), String> {
        let obs = self.world.reset(seed, beetle).map_err(|e| e.to_string())?;
        self.sim_seed = seed;
        self.beetle = beetle;
        self.reset_obs = Some(obs);
        self.last = None;
        self.rewards.iter_mut().for_each(|r| *r = 0.0);
        self.e_cm.iter_mut().for_each(|e| *e = 0.0);
        self.d_cm = 0.0;
        Ok(())
    }

    /// The observation now (after a reset or a step).
    pub fn observation(&self) -> Option<&Observation> {
        match &self.last {
            Some(s) => Some(&s.observation),
            None => self.reset_obs.as_ref(),
        }
    }

    /// The last step, if one was taken since the reset.
    pub fn last_step(&self) -> Option<&Step> {
        self.last.as_ref()
    }

    /// Where the episode stands.
    pub fn status(&self) -> Status {
        self.last.as_ref().map_or(Status::Running, |s| s.status)
    }

    /// -1 while running, else the index of the end reason in [`EndReason::ALL`].
    pub fn end_code(&self) -> i8 {
        match self.status().end_reason() {
            None => RUNNING,
            Some(r) => EndReason::ALL.iter().position(|&x| x == r).unwrap_or(0) as i8,
        }
    }

    /// The simulator seed and beetle of the episode now, and the episodes the stream gave.
    pub fn episode(&self) -> (u64, usize, usize) {
        (self.sim_seed, self.beetle, self.episodes)
    }

    /// Per robot, the reward of the last step.
    pub fn rewards(&self) -> &[f64] {
        &self.rewards
    }
    /// d (eq. 2) and e per robot (eq. 3) of the last step, cm.
    pub fn reaction(&self) -> (f64, &[f64]) {
        (self.d_cm, &self.e_cm)
    }

    /// Runs one iteration with `actions[k]` for robot k, then computes the rewards.
    pub fn step(&mut self, actions: &[usize]) -> Result<(), String> {
        if actions.len() != self.robots {
            return Err(format!(
                "{} actions for {} robots",
                actions.len(),
                self.robots
            ));
        }
        if let Some((k, a)) = actions
            .iter()
            .enumerate()
            .find(|(_, a)| **a >= self.actions)
        {
            return Err(format!(
                "action {a} of robot {k} is not in 0..{}",
                self.actions
            ));
        }
        if self.reset_obs.is_none() {
            return Err("call reset before step".into());
        }
        if !self.status().is_running() {
            return Err("the episode has ended: call reset before stepping again".into());
        }
        let subgoal = target(self.observation().map(|o| &o.now))?.subgoal;
        let step = self.world.step(actions).map_err(|e| e.to_string())?;
        self.reward_of(&step, subgoal)?;
        self.last = Some(step);
        Ok(())
    }

    /// The rewards of `step`, whose iteration started with sub-goal `subgoal` (as
    /// brids-learn's `Team` computes them: d toward that sub-goal from t_s to t_e, e to
    /// each robot over the same span).
    fn reward_of(&mut self, step: &Step, subgoal: Vec2) -> Result<(), String> {
        let ts = &step.t_s;
        let te = step.t_e();
        let (bs, be) = (target(Some(ts))?, target(Some(te))?);
        self.d_cm = goal_progress_cm(bs.pose.pos, be.pose.pos, subgoal);
        for k in 0..self.robots {
            self.e_cm[k] =
                robot_approach_cm(bs.pose.pos, ts.robots[k].pos, be.pose.pos, te.robots[k].pos);
        }
        let success = step.status.end_reason() == Some(EndReason::Success);
        for k in 0..self.robots {
            self.rewards[k] = match &mut self.reward {
                RewardSource::Fuzzy(m) => m.reward(self.d_cm, self.e_cm[k]),
                RewardSource::Simple(m) => m.reward(self.d_cm, self.e_cm[k]),
                RewardSource::Sparse => continue,
            }
            .map_err(|e| e.to_string())?
            .reward;
        }
        if matches!(self.reward, RewardSource::Sparse) {
            let r = if success { 1.0 } else { 0.0 };
            self.rewards.iter_mut().for_each(|x| *x = r);
        }
        Ok(())
    }

    /// Agent `k`'s discrete observation: `field × states + state` of the paper's
    /// encoding (or the preset's `state_encoding`).
    pub fn discrete(&self, k: usize) -> i64 {
        let _ = k;
        match self.observation().and_then(|o| o.now.target()) {
            Some(b) => {
                (b.field * self.encoding.states() + self.encoding.encode(&b.pose, b.subgoal)) as i64
            }
            None => 0,
        }
    }

    /// Agent `k`'s vector observation into `out` ([`EnvCore::vector_len`] entries): the
    /// shared head, then robot k, then the other robots in index order, then the field
    /// one-hot.
    pub fn vector_into(&self, k: usize, out: &mut [f32]) {
        self.write_vector(Some(k), out);
    }

    /// The global state into `out` (the same layout, robots in index order).
    pub fn state_into(&self, out: &mut [f32]) {
        self.write_vector(None, out);
    }

    fn write_vector(&self, first: Option<usize>, out: &mut [f32]) {
        out.iter_mut().for_each(|x| *x = 0.0);
        let Some(o) = self.observation() else { return };
        let Some(b) = o.now.target() else { return };
        let (c, s) = (b.pose.heading_rad.cos(), b.pose.heading_rad.sin());
        let rel = |p: Vec2| {
            let d = p - b.pose.pos;
            (
                (c * d.x + s * d.y) / self.scale_cm,
                (-s * d.x + c * d.y) / self.scale_cm,
            )
        };
        let (gx, gy) = rel(b.subgoal);
        let head = [
            b.pose.pos.x / self.width_cm,
            b.pose.pos.y / self.height_cm,
            c,
            s,
            gx,
            gy,
            f64::from(o.iteration) / self.max_iterations,
            o.now.time_s / self.max_time_s,
        ];
        let mut i = 0;
        let mut put = |out: &mut [f32], v: f64| {
            out[i] = (v as f32).clamp(-VECTOR_BOUND, VECTOR_BOUND);
            i += 1;
        };
        head.iter().for_each(|&v| put(out, v));
        let order = first
            .into_iter()
            .chain((0..self.robots).filter(|&j| Some(j) != first));
        for j in order {
            let r: &Pose = &o.now.robots[j];
            let (x, y) = rel(r.pos);
            let dh = r.heading_rad - b.pose.heading_rad;
            for v in [x, y, dh.cos(), dh.sin()] {
                put(out, v);
            }
        }
        let base = HEAD + PER_ROBOT * self.robots;
        if let Some(f) = out.get_mut(base + b.field.min(self.fields - 1)) {
            *f = 1.0;
        }
    }

    /// Agent `k`'s static action mask (1 = allowed) into `out` (the actions' count).
    pub fn mask_into(&self, k: usize, out: &mut [i8]) {
        match self.observation().and_then(|o| o.feasible.get(k)) {
            Some(row) => {
                for (o, &f) in out.iter_mut().zip(row) {
                    *o = i8::from(f);
                }
            }
            None => out.iter_mut().for_each(|o| *o = 1),
        }
    }
}

fn target(s: Option<&Snapshot>) -> Result<&brids_env::BeetleObs, String> {
    s.and_then(|s| s.target())
        .ok_or_else(|| "the world gave no beetle".to_string())
}

/// The snapshot now, for drawing.
pub fn snapshot(core: &EnvCore) -> Option<&Snapshot> {
    core.observation().map(|o| &o.now)
}
