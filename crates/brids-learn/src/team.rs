//! [`Team`]: N robots learning together, driven by what a camera and a host computer
//! know. It never sees the simulator.

use crate::config::LearnerParams;
use crate::error::LearnError;
use crate::fis::FisModels;
use crate::qtable::QTable;
use crate::reward::{RewardModel, goal_progress_cm, robot_approach_cm};
use crate::select::epsilon_greedy_explained;
use crate::sharing::{ShareScratch, SharingReport, SharingStrategy, share_round};
use crate::state::LearnerState;
use brids_env::{
    Actor, ActorEpisode, BeetleObs, Fallback, Observation, Separation, Snapshot, Step,
};
use brids_geom::Vec2;
use std::path::Path;

/// What [`Team::observe`] computed for one iteration.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct StepReport {
    /// The field l of the iteration (at its start).
    pub field: usize,
    /// The state s at the iteration's start.
    pub state: usize,
    /// The state ŝ at t_e.
    pub next_state: usize,
    /// d (eq. 2), cm: progress toward the sub-goal the iteration started with.
    pub d_cm: f64,
    /// e (eq. 3) per robot, cm.
    pub e_cm: Vec<f64>,
    /// ρ per robot.
    pub rewards: Vec<f64>,
    /// Per robot: whether the reward model had a rule for the reaction (the FIS fired).
    pub fired: Vec<bool>,
    /// The updated Q^{k,l}(s, a_k) per robot.
    pub q_updated: Vec<f64>,
}

/// What [`Team::end_episode`] did.
#[derive(Debug, Clone, PartialEq)]
pub struct EpisodeReport {
    /// Episodes completed, counting the one just ended (1 after the first).
    pub episode: u64,
    /// α and ε the episode ran with.
    pub alpha_used: f64,
    /// ε the episode ran with.
    pub epsilon_used: f64,
    /// α for the next episode.
    pub alpha_next: f64,
    /// ε for the next episode.
    pub epsilon_next: f64,
    /// Iterations observed in the episode.
    pub iterations: u64,
    /// Rewards of the episode for which the reward model had no rule (summed over robots).
    pub rewards_without_rule: u64,
    /// Choices where the dynamic separation rule left no feasible action, so the static
    /// mask alone was used.
    pub fallbacks_static: u64,
    /// Choices where even the static mask was empty, so every action was allowed.
    pub fallbacks_all: u64,
    /// Scores and weights per field.
    pub sharing: SharingReport,
}

#[derive(Debug, Clone, Copy)]
struct Pending {
    state: usize,
    field: usize,
    subgoal: Vec2,
}

#[derive(Debug, Clone, Copy, Default)]
struct EpisodeStats {
    iterations: u64,
    no_rule: u64,
    fallbacks_static: u64,
    fallbacks_all: u64,
}

/// N robots learning together (Algorithm 1): each iteration [`Team::select`] then
/// [`Team::observe`]; after each episode [`Team::end_episode`] (sharing, then decay of α
/// and ε) and usually [`Team::save`].
pub struct Team {
    params: LearnerParams,
    state: LearnerState,
    reward: Box<dyn RewardModel>,
    sharing: Box<dyn SharingStrategy>,
    pending: Option<Pending>,
    stats: EpisodeStats,
    separation: Separation,
    mask: Vec<bool>,
    share: ShareScratch,
    /// What the last [`Actor::observe`] computed (reused buffers).
    last_report: StepReport,
    /// Per robot: whether its last choice was the ε coin's exploration.
    explored: Vec<bool>,
}

impl std::fmt::Debug for Team {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Team")
            .field("reward", &self.reward.name())
            .field("sharing", &self.sharing.name())
            .field("episodes_completed", &self.state.episodes_completed)
            .field("alpha", &self.state.alpha)
            .field("epsilon", &self.state.epsilon)
            .finish_non_exhaustive()
    }
}

impl Team {
    /// A fresh team (zero tables, α and ε at their start values, RNG seeded from `seed`)
    /// with the reward model and sharing strategy `params` names, built from `models`
    /// (already loaded: no file is read here).
    pub fn new(params: LearnerParams, models: &FisModels, seed: u64) -> Result<Self, LearnError> {
        let reward = models.reward_model(&params)?;
        let sharing = models.sharing_strategy(&params)?;
        Ok(Self::with_models(params, reward, sharing, seed))
    }

    /// A fresh team with your own reward model and sharing strategy.
    pub fn with_models(
        params: LearnerParams,
        reward: Box<dyn RewardModel>,
        sharing: Box<dyn SharingStrategy>,
        seed: u64,
    ) -> Self {
        let state = LearnerState::new(&params, seed);
        Self::assemble(params, state, reward, sharing)
    }

    /// A team continuing from `state` (checked against `params` when it was loaded).
    pub fn resume(
        params: LearnerParams,
        models: &FisModels,
        state: LearnerState,
    ) -> Result<Self, LearnError> {
        let reward = models.reward_model(&params)?;
        let sharing = models.sharing_strategy(&params)?;
        Self::resume_with_models(params, reward, sharing, state)
    }

    /// A team continuing from `state` with your own reward model and sharing strategy.
    pub fn resume_with_models(
        params: LearnerParams,
        reward: Box<dyn RewardModel>,
        sharing: Box<dyn SharingStrategy>,
        state: LearnerState,
    ) -> Result<Self, LearnError> {
        state.check(&params)?;
        Ok(Self::assemble(params, state, reward, sharing))
    }

    /// A team continuing from the state file at `path`.
    pub fn load(
        path: &Path,
        params: LearnerParams,
        models: &FisModels,
    ) -> Result<Self, LearnError> {
        let state = LearnerState::load(path, &params)?;
        let reward = models.reward_model(&params)?;
        let sharing = models.sharing_strategy(&params)?;
        Ok(Self::assemble(params, state, reward, sharing))
    }

    fn assemble(
        params: LearnerParams,
        state: LearnerState,
        reward: Box<dyn RewardModel>,
        sharing: Box<dyn SharingStrategy>,
    ) -> Self {
        let a = params.actions();
        Self {
            separation: Separation::new(params.action_set(), params.min_separation_cm()),
            last_report: StepReport::default(),
            explored: vec![false; params.robots()],
            mask: vec![false; a],
            share: ShareScratch::default(),
            pending: None,
            stats: EpisodeStats::default(),
            params,
            state,
            reward,
            sharing,
        }
    }

    /// The parameters.
    pub fn params(&self) -> &LearnerParams {
        &self.params
    }
    /// Everything that persists between episodes.
    pub fn state(&self) -> &LearnerState {
        &self.state
    }
    /// The Q-tables.
    pub fn q(&self) -> &QTable {
        &self.state.q
    }
    /// The reward model's name.
    pub fn reward_name(&self) -> &str {
        self.reward.name()
    }
    /// The sharing strategy's name.
    pub fn sharing_name(&self) -> &str {
        self.sharing.name()
    }

    /// Saves the state atomically to `path` (see [`LearnerState::save`]).
    pub fn save(&self, path: &Path) -> Result<(), LearnError> {
        self.state.save(path)
    }

    /// The state index of a beetle under this team's encoding.
    pub fn encode(&self, beetle: &BeetleObs) -> usize {
        self.params
            .state_encoding()
            .encode(&beetle.pose, beetle.subgoal)
    }

    /// Chooses one action per robot, in robot index order (Algorithm 1, step 2).
    ///
    /// Robot k may choose action a when `static_masks[k][a]` is true (the environment's
    /// static rule: on the platform, away from walls and restricted zones) and a's point
    /// ([`brids_geom::ActionSet::point`] on the beetle's pose) lies at least
    /// `min_separation_cm` from the points robots 0..k chose this iteration. If that
    /// leaves nothing, the static mask alone is used; if that is empty too, every action
    /// is allowed; both fallbacks are counted in the [`EpisodeReport`].
    ///
    /// The field, state and sub-goal of `at` are kept for the next [`Team::observe`]; a
    /// second `select` before it replaces them.
    pub fn select<M: AsRef<[bool]>>(
        &mut self,
        at: &Snapshot,
        static_masks: &[M],
    ) -> Result<Vec<usize>, LearnError> {
        let mut out = vec![0; self.params.robots()];
        self.select_into(at, static_masks, &mut out)?;
        Ok(out)
    }

    /// [`Team::select`] writing into `out` (one entry per robot), without allocating.
    pub fn select_into<M: AsRef<[bool]>>(
        &mut self,
        at: &Snapshot,
        static_masks: &[M],
        out: &mut [usize],
    ) -> Result<(), LearnError> {
        const CALL: &str = "Team::select";
        let n = self.params.robots();
        let a_len = self.params.actions();
        self.check_snapshot(CALL, "snapshot", at)?;
        if static_masks.len() != n {
            return Err(input(
                CALL,
                format!("{} static masks for {n} robots", static_masks.len()),
            ));
        }
        if let Some((k, m)) = static_masks
            .iter()
            .enumerate()
            .find(|(_, m)| m.as_ref().len() != a_len)
        {
            return Err(input(
                CALL,
                format!(
                    "static mask of robot {k} has {} entries, the action set {a_len}",
                    m.as_ref().len()
                ),
            ));
        }
        if out.len() != n {
            return Err(input(
                CALL,
                format!("output has {} slots for {n} robots", out.len()),
            ));
        }
        let target = target(CALL, "snapshot", at)?;
        let field = target.field;
        let state = self.encode(target);
        let epsilon = self.state.epsilon;
        for (k, stat) in static_masks.iter().enumerate() {
            let (earlier, rest) = out.split_at_mut(k);
            match self
                .separation
                .allowed_into(stat.as_ref(), earlier, &mut self.mask)
            {
                Fallback::None => {}
                Fallback::StaticOnly => self.stats.fallbacks_static += 1,
                Fallback::All => self.stats.fallbacks_all += 1,
            }
            let row = self.state.q.row(k, field, state);
            let (a, explored) =
                epsilon_greedy_explained(row, &self.mask, epsilon, &mut self.state.rng)
                    .expect("mask has a feasible action");
            rest[0] = a;
            self.explored[k] = explored;
        }
        self.pending = Some(Pending {
            state,
            field,
            subgoal: target.subgoal,
        });
        Ok(())
    }

    /// Learns from the iteration begun by the last [`Team::select`] (Algorithm 1, steps
    /// 5–7): `ts` and `te` are the snapshots at t_s (all robots arrived, pumps on) and t_e
    /// (pumps off); `actions` the actions executed; `terminal` true when the task ended
    /// in this iteration (success, restricted zone, left the platform: the simulator's
    /// `terminated`). An end by a limit (iteration or time cap, "exhausted": the
    /// simulator's `truncated`) is not terminal: pass false then, so the step bootstraps
    /// from ŝ (docs/LEARNER.md, "Where this differs from the paper").
    ///
    /// d uses the sub-goal the iteration started with; the field and state are those at
    /// the iteration's start; ŝ is encoded from `te`; a terminal step's target is ρ alone.
    pub fn observe(
        &mut self,
        ts: &Snapshot,
        te: &Snapshot,
        actions: &[usize],
        terminal: bool,
    ) -> Result<StepReport, LearnError> {
        let mut report = StepReport::default();
        self.observe_into(ts, te, actions, terminal, &mut report)?;
        Ok(report)
    }

    /// [`Team::observe`] writing into `report` (its vectors are reused).
    pub fn observe_into(
        &mut self,
        ts: &Snapshot,
        te: &Snapshot,
        actions: &[usize],
        terminal: bool,
        report: &mut StepReport,
    ) -> Result<(), LearnError> {
        let pending = self.pending.ok_or(LearnError::NoPendingSelection)?;
        self.learn_from(pending, "Team::observe", ts, te, actions, terminal, report)?;
        self.pending = None;
        Ok(())
    }

    /// Learns from an iteration whose actions were chosen elsewhere (an operator, a
    /// replay): `start` is the snapshot at the iteration's start, the rest as in
    /// [`Team::observe`]. Draws nothing from the RNG.
    pub fn learn(
        &mut self,
        start: &Snapshot,
        ts: &Snapshot,
        te: &Snapshot,
        actions: &[usize],
        terminal: bool,
    ) -> Result<StepReport, LearnError> {
        const CALL: &str = "Team::learn";
        self.check_snapshot(CALL, "start", start)?;
        let b = target(CALL, "start", start)?;
        let pending = Pending {
            state: self.encode(b),
            field: b.field,
            subgoal: b.subgoal,
        };
        let mut report = StepReport::default();
        self.learn_from(pending, CALL, ts, te, actions, terminal, &mut report)?;
        Ok(report)
    }

    #[allow(clippy::too_many_arguments)]
    fn learn_from(
        &mut self,
        p: Pending,
        call: &'static str,
        ts: &Snapshot,
        te: &Snapshot,
        actions: &[usize],
        terminal: bool,
        report: &mut StepReport,
    ) -> Result<(), LearnError> {
        let n = self.params.robots();
        self.check_snapshot(call, "ts", ts)?;
        self.check_snapshot(call, "te", te)?;
        if actions.len() != n {
            return Err(input(
                call,
                format!("{} actions for {n} robots", actions.len()),
            ));
        }
        let a_len = self.params.actions();
        if let Some((k, a)) = actions.iter().enumerate().find(|(_, a)| **a >= a_len) {
            return Err(input(
                call,
                format!("action {a} of robot {k} is not in 0..{a_len}"),
            ));
        }
        let (bs, be) = (target(call, "ts", ts)?, target(call, "te", te)?);
        let d = goal_progress_cm(bs.pose.pos, be.pose.pos, p.subgoal);
        let next_state = self.encode(be);
        // Rewards first, so a failing reward model leaves the state untouched.
        report.e_cm.clear();
        report.rewards.clear();
        report.fired.clear();
        for k in 0..n {
            let e = robot_approach_cm(bs.pose.pos, ts.robots[k].pos, be.pose.pos, te.robots[k].pos);
            let r = self.reward.reward(d, e)?;
            if !r.reward.is_finite() {
                return Err(input(
                    call,
                    format!(
                        "reward model `{}` returned {} for robot {k}",
                        self.reward.name(),
                        r.reward
                    ),
                ));
            }
            report.e_cm.push(e);
            report.rewards.push(r.reward);
            report.fired.push(r.fired);
        }
        let (alpha, gamma, delta) = (self.state.alpha, self.params.gamma(), self.params.delta());
        let fields = self.params.fields();
        report.q_updated.clear();
        for (k, &a) in actions.iter().enumerate() {
            let rho = report.rewards[k];
            self.state.expertise[k * fields + p.field].record(rho, delta);
            if !report.fired[k] {
                self.stats.no_rule += 1;
            }
            let next = (!terminal).then_some(next_state);
            let v = self
                .state
                .q
                .update(k, p.field, p.state, a, rho, next, alpha, gamma);
            report.q_updated.push(v);
        }
        self.stats.iterations += 1;
        report.field = p.field;
        report.state = p.state;
        report.next_state = next_state;
        report.d_cm = d;
        Ok(())
    }

    /// Ends an episode (Algorithm 2, then eqs. 24–25): runs the sharing strategy over
    /// every field, decays α and ε, counts the episode. A selection not yet observed is
    /// dropped. On a sharing error nothing changes.
    pub fn end_episode(&mut self) -> Result<EpisodeReport, LearnError> {
        let sharing = share_round(
            self.sharing.as_mut(),
            &mut self.state.q,
            &self.state.expertise,
            &mut self.share,
        )?;
        self.pending = None;
        let s = &mut self.state;
        let (alpha_used, epsilon_used) = (s.alpha, s.epsilon);
        s.alpha = self.params.alpha().next(s.alpha);
        s.epsilon = self.params.epsilon().next(s.epsilon);
        s.episodes_completed += 1;
        let stats = std::mem::take(&mut self.stats);
        Ok(EpisodeReport {
            episode: s.episodes_completed,
            alpha_used,
            epsilon_used,
            alpha_next: s.alpha,
            epsilon_next: s.epsilon,
            iterations: stats.iterations,
            rewards_without_rule: stats.no_rule,
            fallbacks_static: stats.fallbacks_static,
            fallbacks_all: stats.fallbacks_all,
            sharing,
        })
    }

    fn check_snapshot(
        &self,
        call: &'static str,
        name: &str,
        s: &Snapshot,
    ) -> Result<(), LearnError> {
        let n = self.params.robots();
        if s.robots.len() != n {
            return Err(input(
                call,
                format!("{name} has {} robots, the team {n}", s.robots.len()),
            ));
        }
        let b = target(call, name, s)?;
        if b.field >= self.params.fields() {
            return Err(input(
                call,
                format!(
                    "{name}: beetle field {} is not in 0..{}",
                    b.field,
                    self.params.fields()
                ),
            ));
        }
        if !b.pose.is_finite() || !b.subgoal.is_finite() {
            return Err(input(
                call,
                format!("{name}: beetle pose or sub-goal is not finite"),
            ));
        }
        if let Some(k) = s.robots.iter().position(|r| !r.is_finite()) {
            return Err(input(
                call,
                format!("{name}: pose of robot {k} is not finite"),
            ));
        }
        Ok(())
    }
}

/// The target beetle of `s`, or an error naming the call and the snapshot.
fn target<'s>(
    call: &'static str,
    name: &str,
    s: &'s Snapshot,
) -> Result<&'s BeetleObs, LearnError> {
    s.target()
        .ok_or_else(|| input(call, format!("{name} has no beetle")))
}

/// The learning team as an agent: choose with [`Team::select_into`], learn from each
/// step with [`Team::observe_into`] (terminal when the task ended, not when a limit
/// cut the episode), share and decay at the episode's end.
impl Actor for Team {
    type Error = LearnError;

    fn start_episode(&mut self, _seed: u64) -> Result<(), LearnError> {
        // The team's generator lives in its saved state, so that a resumed run draws
        // exactly what an uninterrupted one does.
        Ok(())
    }

    fn act(&mut self, observation: &Observation, actions: &mut [usize]) -> Result<(), LearnError> {
        self.select_into(&observation.now, &observation.feasible, actions)
    }

    fn observe(&mut self, step: &Step, actions: &[usize]) -> Result<(), LearnError> {
        let mut report = std::mem::take(&mut self.last_report);
        let r = self.observe_into(
            &step.t_s,
            step.t_e(),
            actions,
            step.status.is_terminated(),
            &mut report,
        );
        self.last_report = report;
        r
    }

    fn end_episode(&mut self) -> Result<ActorEpisode, LearnError> {
        let rep = Team::end_episode(self)?;
        Ok(ActorEpisode {
            alpha: Some(rep.alpha_used),
            epsilon: Some(rep.epsilon_used),
        })
    }
}

impl Team {
    /// What the last step seen through [`Actor::observe`] computed (states, rewards).
    pub fn last_report(&self) -> &StepReport {
        &self.last_report
    }

    /// Per robot: whether the last [`Team::select`] explored (the ε coin chose a
    /// uniformly random feasible action) rather than took a best one; all false before
    /// the first choice.
    pub fn last_explored(&self) -> &[bool] {
        &self.explored
    }
}

fn input(call: &'static str, message: String) -> LearnError {
    LearnError::Input { call, message }
}
