//! A learner beyond the paper (issue 14): a contextual bandit over action points.
//!
//! Each iteration is one decision whose payoff is seen at once: d, how far the beetle
//! walked toward its sub-goal (eq. 2), credited to the robot it followed (eq. 3's e).
//! The context is body-frame: the sector of the sub-goal's bearing relative to the
//! beetle's heading, the same in every field, so one table serves all fields and both
//! robots; every sample also teaches its left–right mirror image, and an action's
//! estimate borrows from its neighbouring points. Robots choose in index order by
//! Thompson sampling from each feasible action's Gaussian posterior, keeping
//! `brids_env::Separation`'s distance from earlier robots' points.
//!
//! With `model = "response"` (presets `B+model`, `II+model`) it learns, instead of the
//! table, the beetle's body-frame displacement per point ([`response`]) and scores each
//! point by its predicted progress from the exact pose; with `hold_signal = "progress"`
//! the episode-level Hold is judged by the episode's summed progress with a parsimony
//! prior ([`episode_mode`]).
//!
//! It reads only what a live rig gives (poses, fields, sub-goals, static masks) and
//! implements [`brids_env::Actor`]. docs/LEARNER.md ("A learner beyond the paper") is
//! the guide, with the analysis behind each ingredient and its ablation.

mod config;
pub mod episode_mode;
pub mod response;
mod state;
mod table;

pub use config::{
    BanditConfig, BanditParams, Credit, Exploration, HoldMode, HoldPlace, HoldSignal, ValueModel,
};
pub use state::{BANDIT_FORMAT, BANDIT_VERSION, BanditState};
pub use table::{Table, bearing_state, posterior};

use crate::config::LearnerParams;
use crate::error::LearnError;
use crate::reward::{goal_progress_cm, robot_approach_cm};
use brids_env::{Actor, ActorEpisode, Choice, Observation, Separation, Status, Step, Termination};
use brids_geom::{ActionSet, Pose, Vec2};
use rand::Rng;
use response::{Prior, body_displacement, predicted_progress_cm};
use std::path::Path;

/// What `act` remembers for `observe`.
#[derive(Debug, Clone, Copy)]
struct Pending {
    field: usize,
    state: usize,
    subgoal: Vec2,
    /// The target beetle's pose at the decision (the response model's body frame).
    pose: Pose,
}

/// The bandit team: its state (tables, generator, episode count) and what it derives
/// from its configuration.
#[derive(Debug, Clone)]
pub struct BanditTeam {
    params: BanditParams,
    robots: usize,
    fields: usize,
    actions: ActionSet,
    separation: Separation,
    state: BanditState,
    pending: Option<Pending>,
    mask: Vec<bool>,
    rewards: Vec<f64>,
    /// The last iteration's team reward (d less the end penalty), cm: a holder's credit.
    team_reward: f64,
    /// Scratch: the earlier robots' points (Hold left out) for the separation rule.
    points: Vec<usize>,
    /// `hold = "episode"`: robots ≥ 1 hold throughout this episode.
    episode_hold: bool,
    /// The episode has ended in success.
    succeeded: bool,
    /// The last iteration's robot followed (`credit = "followed"`), if any.
    followed: Option<usize>,
    /// The last iteration ended the episode in a restricted zone or off the platform.
    bad_end: bool,
    /// This episode's summed team reward so far (d less the end penalty), cm.
    episode_score: f64,
    /// Per robot: whether its last choice explored (see [`BanditTeam::last_explored`]).
    explored: Vec<bool>,
}

fn input(call: &'static str, message: String) -> LearnError {
    LearnError::Input { call, message }
}

impl BanditTeam {
    /// A fresh team: `learner` gives the robots, fields, action set and separation (the
    /// preset's `[learner]`), `params` the bandit's settings; `seed` seeds its generator.
    pub fn new(learner: &LearnerParams, params: BanditParams, seed: u64) -> Self {
        let state = BanditState::new(learner, &params, seed);
        Self::resume(learner, params, state)
    }

    /// A team continuing from a saved state (checked against the configuration by
    /// [`BanditState::load`]).
    pub fn resume(learner: &LearnerParams, params: BanditParams, state: BanditState) -> Self {
        let actions = learner.action_set().clone();
        BanditTeam {
            separation: Separation::new(&actions, learner.min_separation_cm()),
            mask: vec![false; actions.len()],
            rewards: vec![0.0; learner.robots()],
            team_reward: 0.0,
            points: Vec::with_capacity(learner.robots()),
            episode_hold: false,
            succeeded: false,
            followed: None,
            bad_end: false,
            episode_score: 0.0,
            explored: vec![false; learner.robots()],
            robots: learner.robots(),
            fields: learner.fields(),
            actions,
            params,
            state,
            pending: None,
        }
    }

    /// The state that persists between episodes.
    pub fn state(&self) -> &BanditState {
        &self.state
    }

    /// The settings.
    pub fn params(&self) -> &BanditParams {
        &self.params
    }

    /// The body-frame state of `beetle` (the sector of its sub-goal's bearing).
    pub fn state_of(&self, beetle: &brids_env::BeetleObs) -> usize {
        bearing_state(&beetle.pose, beetle.subgoal, self.params.bearing_sectors)
    }

    /// Per robot: whether its last choice explored, i.e. was not a choice of highest
    /// posterior mean among the actions it was allowed: a Thompson draw (or the
    /// response model's optimism bonus) that put another first, or the greedy
    /// variant's ε coin. A robot held by the episode's mode did not explore. All false
    /// before the first choice.
    pub fn last_explored(&self) -> &[bool] {
        &self.explored
    }

    /// Each robot's reward credited for the last iteration observed, cm (0 before one).
    pub fn last_rewards(&self) -> &[f64] {
        &self.rewards
    }

    /// The posterior mean reward, cm per iteration, of robot `k`'s `action` (Hold
    /// included) in `field` and bearing state `state`: what the greedy choice ranks by.
    /// For `model = "response"`, [`BanditState::response_progress_cm`] (progress toward a
    /// distant sub-goal in that sector's direction; Hold 0).
    pub fn mean_reward_cm(&self, k: usize, field: usize, state: usize, action: usize) -> f64 {
        let t = &self.state.table;
        let g = self.group(k.min(self.robots - 1), field.min(self.fields - 1));
        let (s, a) = (state.min(t.states - 1), action.min(t.actions() - 1));
        match self.params.model {
            ValueModel::Table => t.posterior_of(&self.params, g, s, a).0,
            ValueModel::Response => self.state.response_progress_cm(g, s, a),
        }
    }

    /// Saves the state atomically (see [`BanditState::save`]).
    pub fn save(&self, path: &Path) -> Result<(), LearnError> {
        self.state.save(path)
    }

    /// The table group of robot k in field l.
    fn group(&self, k: usize, l: usize) -> usize {
        let p = &self.params;
        let r = match (p.helper_role, p.pool_robots) {
            (true, true) => k.min(1),
            (_, false) => k,
            (false, true) => 0,
        };
        let f = if self.params.share_fields { 0 } else { l };
        r * if self.params.share_fields {
            1
        } else {
            self.fields
        } + f
    }

    /// The value an action is ranked by: a posterior draw (Thompson) or the posterior
    /// mean (greedy), of the table's mean reward or of the response model's predicted
    /// progress.
    /// Also the value ranked by the posterior mean alone, which says whether the
    /// choice explored.
    fn score(&mut self, g: usize, at: &Pending, a: usize) -> (f64, f64) {
        if self.params.model == ValueModel::Response {
            return self.score_response(g, at, a);
        }
        let (mean, sd) = self.state.table.posterior_of(&self.params, g, at.state, a);
        let score = match self.params.exploration {
            Exploration::Thompson => {
                mean + sd * brids_env::draw::standard_normal(&mut self.state.rng)
            }
            Exploration::Greedy => mean,
        };
        (score, mean)
    }

    /// The response model's score of point `a` (module [`response`]): the predicted
    /// progress of a displacement drawn from its posterior (its mean with `greedy`),
    /// plus the fading optimism bonus, minus `end_penalty_cm` × its bad-end rate; and
    /// the same of the mean displacement without the bonus.
    fn score_response(&mut self, g: usize, at: &Pending, a: usize) -> (f64, f64) {
        let prior = self.prior();
        let p = &self.params;
        let q = self.state.response.posterior(g, a, &prior);
        let disp = match p.exploration {
            Exploration::Thompson => {
                let (zx, zy) = brids_env::draw::standard_normal_pair(&mut self.state.rng);
                q.mean + Vec2::new(zx, zy) * q.sd
            }
            Exploration::Greedy => q.mean,
        };
        let penalty = p.end_penalty_cm * q.bad_rate;
        (
            predicted_progress_cm(&at.pose, disp, at.subgoal) + q.bonus_cm - penalty,
            predicted_progress_cm(&at.pose, q.mean, at.subgoal) - penalty,
        )
    }

    /// The response model's settings as a [`Prior`].
    fn prior(&self) -> Prior {
        Prior::of(&self.params)
    }

    /// Robot k's action among `self.mask`'s allowed ones (at least one is: the
    /// separation rule falls back to every action).
    /// With `hold_ok`, Hold (index `self.mask.len()`) is one more candidate, after the
    /// points.
    /// Also whether the choice explored ([`BanditTeam::last_explored`]).
    fn choose(&mut self, g: usize, at: &Pending, hold_ok: bool) -> (usize, bool) {
        let hold = Choice::hold_index(&self.actions);
        let allowed = |a: usize, mask: &[bool]| if a == hold { hold_ok } else { mask[a] };
        if self.params.exploration == Exploration::Greedy
            && self.state.rng.random::<f64>() < self.params.epsilon
        {
            let count = self.mask.iter().filter(|&&m| m).count() + usize::from(hold_ok);
            let i = self.state.rng.random_range(0..count);
            let a = (0..=hold)
                .filter(|&a| allowed(a, &self.mask))
                .nth(i)
                .expect("i < count");
            return (a, true);
        }
        let (mut best, mut best_mean) = ((0, f64::NEG_INFINITY), f64::NEG_INFINITY);
        let mut chosen_mean = f64::NEG_INFINITY;
        for a in 0..=hold {
            if allowed(a, &self.mask) {
                let (v, mean) = self.score(g, at, a);
                if v > best.1 {
                    best = (a, v);
                    chosen_mean = mean;
                }
                best_mean = best_mean.max(mean);
            }
        }
        (best.0, chosen_mean < best_mean)
    }

    /// Whether robot k may hold: with Hold enabled, every robot but robot 0 (which
    /// always acts, so the roles stay put and someone always sprays).
    fn hold_allowed(&self, k: usize) -> bool {
        self.params.hold == HoldMode::Iteration && k > 0
    }

    /// `hold = "episode"`: whether robots ≥ 1 hold this episode, by a draw from each
    /// mode's posterior of the episode success rate (mean (s + 1)/(n + 2), the Beta
    /// posterior's, with its sd (p(1 − p)/(n + 3))^½: a Gaussian approximation).
    fn choose_episode_hold(&mut self) -> bool {
        let draw = |(n, s): (f64, f64), rng: &mut rand_chacha::ChaCha8Rng| {
            let p = (s + 1.0) / (n + 2.0);
            p + (p * (1.0 - p) / (n + 3.0)).sqrt() * brids_env::draw::standard_normal(rng)
        };
        let [act, hold] = self.state.episode_modes;
        let a = draw(act, &mut self.state.rng);
        let h = draw(hold, &mut self.state.rng);
        h > a
    }

    fn check_observation(&self, obs: &Observation, out: &[usize]) -> Result<(), LearnError> {
        let call = "BanditTeam::act";
        if out.len() != self.robots || obs.feasible.len() != self.robots {
            return Err(input(
                call,
                format!(
                    "{} actions and {} masks for {} robots",
                    out.len(),
                    obs.feasible.len(),
                    self.robots
                ),
            ));
        }
        if let Some(m) = obs.feasible.iter().find(|m| m.len() != self.actions.len()) {
            return Err(input(
                call,
                format!(
                    "a mask has {} entries, expected {}",
                    m.len(),
                    self.actions.len()
                ),
            ));
        }
        let b = obs
            .now
            .target()
            .ok_or_else(|| input(call, "the observation has no beetle".into()))?;
        if b.field >= self.fields {
            return Err(input(
                call,
                format!("field {} ≥ fields {}", b.field, self.fields),
            ));
        }
        if !b.pose.is_finite() || !b.subgoal.is_finite() {
            return Err(input(
                call,
                "the beetle's pose or sub-goal is not finite".into(),
            ));
        }
        Ok(())
    }

    /// The reward each robot is credited with for an iteration (into `self.rewards`).
    /// A holding robot cannot be the one followed (it sprays nothing).
    fn credit(&mut self, step: &Step, p: &Pending, actions: &[usize]) -> Result<(), LearnError> {
        let call = "BanditTeam::observe";
        let (ts, te) = (&step.t_s, step.t_e());
        if ts.robots.len() != self.robots || te.robots.len() != self.robots {
            return Err(input(
                call,
                format!("the step has not {} robots", self.robots),
            ));
        }
        let (bs, be) = match (ts.target(), te.target()) {
            (Some(a), Some(b)) => (a.pose.pos, b.pose.pos),
            _ => return Err(input(call, "the step has no beetle".into())),
        };
        let d = goal_progress_cm(bs, be, p.subgoal);
        let penalty = match step.status {
            Status::Terminated(Termination::RestrictedZone | Termination::LeftPlatform) => {
                self.params.end_penalty_cm
            }
            _ => 0.0,
        };
        self.bad_end = matches!(
            step.status,
            Status::Terminated(Termination::RestrictedZone | Termination::LeftPlatform)
        );
        let reward = d - penalty;
        if !reward.is_finite() {
            return Err(input(call, "the step's poses are not finite".into()));
        }
        self.team_reward = reward;
        let followed = match self.params.credit {
            Credit::Team => None,
            Credit::Followed => (0..self.robots)
                .filter(|&k| !Choice::is_hold(&self.actions, actions[k]))
                .map(|k| {
                    (
                        k,
                        robot_approach_cm(bs, ts.robots[k].pos, be, te.robots[k].pos),
                    )
                })
                .filter(|&(_, e)| e > 0.0)
                .max_by(|x, y| x.1.total_cmp(&y.1))
                .map(|(k, _)| k),
        };
        self.followed = followed;
        let helpers = self.params.helper_role;
        for (k, r) in self.rewards.iter_mut().enumerate() {
            *r = match followed {
                _ if helpers && k > 0 => reward,
                Some(f) if f != k => 0.0,
                _ => reward,
            };
        }
        Ok(())
    }
}

impl BanditTeam {
    /// The response model's update: the beetle's displacement from the decision to t_e,
    /// in its body frame at the decision, goes to the robot it followed (or, when it
    /// followed none or with `credit = "team"`, to every acting robot); the other acting
    /// robots' points are taught "no displacement". Holders learn nothing.
    fn learn_response(
        &mut self,
        step: &Step,
        p: &Pending,
        actions: &[usize],
    ) -> Result<(), LearnError> {
        let end = step
            .t_e()
            .target()
            .ok_or_else(|| input("BanditTeam::observe", "the step has no beetle".into()))?;
        let disp = body_displacement(&p.pose, end.pose.pos);
        let none = Vec2::new(0.0, 0.0);
        for (k, &a) in actions.iter().enumerate() {
            if Choice::is_hold(&self.actions, a) || (self.episode_hold && k > 0) {
                continue;
            }
            let credited = self.followed.is_none_or(|f| f == k);
            let (disp, bad) = if credited {
                (disp, self.bad_end)
            } else {
                (none, false)
            };
            let g = self.group(k, p.field);
            let sample = response::Sample { disp, bad };
            self.state.response.add(g, a, &sample, self.params.mirror);
        }
        Ok(())
    }
}

impl Actor for BanditTeam {
    type Error = LearnError;

    fn start_episode(&mut self, _seed: u64) -> Result<(), LearnError> {
        self.pending = None;
        self.succeeded = false;
        self.episode_score = 0.0;
        self.episode_hold = match self.params.hold {
            HoldMode::Always => true,
            HoldMode::Episode if self.params.hold_signal == HoldSignal::Progress => {
                let margin = self.params.act_margin_cm;
                episode_mode::choose_hold(&self.state.episode_progress, margin, &mut self.state.rng)
            }
            HoldMode::Episode => self.choose_episode_hold(),
            HoldMode::Off | HoldMode::Iteration => false,
        };
        Ok(())
    }

    fn act(&mut self, obs: &Observation, out: &mut [usize]) -> Result<(), LearnError> {
        self.check_observation(obs, out)?;
        let b = obs.now.beetles[0];
        let state = bearing_state(&b.pose, b.subgoal, self.params.bearing_sectors);
        let at = Pending {
            field: b.field,
            state,
            subgoal: b.subgoal,
            pose: b.pose,
        };
        let hold = Choice::hold_index(&self.actions);
        for k in 0..self.robots {
            let mut mask = std::mem::take(&mut self.mask);
            // Separation from the earlier robots' points (a holding robot has none).
            self.points.clear();
            self.points.extend(out[..k].iter().filter(|&&a| a != hold));
            self.separation
                .allowed_into(&obs.feasible[k], &self.points, &mut mask);
            self.mask = mask;
            if k > 0 && self.episode_hold {
                out[k] = hold;
                self.explored[k] = false;
                continue;
            }
            let hold_ok = self.hold_allowed(k);
            (out[k], self.explored[k]) = self.choose(self.group(k, b.field), &at, hold_ok);
        }
        self.pending = Some(at);
        Ok(())
    }

    fn observe(&mut self, step: &Step, actions: &[usize]) -> Result<(), LearnError> {
        let p = self.pending.take().ok_or(LearnError::NoPendingSelection)?;
        let top = self.state.table.actions();
        if actions.len() != self.robots || actions.iter().any(|&a| a >= top) {
            return Err(input(
                "BanditTeam::observe",
                format!("actions {actions:?} do not fit {} robots", self.robots),
            ));
        }
        self.credit(step, &p, actions)?;
        self.succeeded |= step.status == Status::Terminated(Termination::Success);
        self.episode_score += self.team_reward;
        if self.params.model == ValueModel::Response {
            return self.learn_response(step, &p, actions);
        }
        for (k, &a) in actions.iter().enumerate() {
            if self.episode_hold && k > 0 {
                continue; // the episode's mode is learnt from its outcome
            }
            let g = self.group(k, p.field);
            // A holding robot left the beetle to the others: it gets the team's d.
            let r = if Choice::is_hold(&self.actions, a) {
                self.team_reward
            } else {
                self.rewards[k]
            };
            self.state.table.add(g, p.state, a, r, self.params.mirror);
        }
        Ok(())
    }

    fn end_episode(&mut self) -> Result<ActorEpisode, LearnError> {
        self.state.episodes_completed += 1;
        if self.params.hold == HoldMode::Episode && self.params.hold_signal == HoldSignal::Progress
        {
            let s = self.episode_score;
            episode_mode::record(&mut self.state.episode_progress, self.episode_hold, s);
        } else if self.params.hold == HoldMode::Episode {
            let m = &mut self.state.episode_modes[usize::from(self.episode_hold)];
            m.0 += 1.0;
            m.1 += f64::from(u8::from(self.succeeded));
        }
        Ok(ActorEpisode::default())
    }
}

#[cfg(test)]
mod tests;
