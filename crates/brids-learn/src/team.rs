//! [`Team`]: N robots learning together, driven by what a camera and a host computer
//! know. It never sees the simulator.

use crate::config::LearnerParams;
use crate::error::LearnError;
use crate::fis::FisModels;
use crate::qtable::QTable;
use crate::reward::{RewardModel, goal_progress_cm, robot_approach_cm};
use crate::select::epsilon_greedy;
use crate::sharing::{ShareScratch, SharingReport, SharingStrategy, share_round};
use crate::state::LearnerState;
use brids_geom::{Pose, Vec2};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// What the camera and host know of the beetle at one instant.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct BeetleView {
    /// Position (cm) and heading (rad).
    pub pose: Pose,
    /// The field (area) holding the beetle, 0-based, < L.
    pub field: usize,
    /// The beetle's current sub-goal, cm.
    pub subgoal: Vec2,
}

/// One instant: the beetle and every robot (in robot index order).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Snapshot {
    /// The beetle.
    pub beetle: BeetleView,
    /// Every robot's pose, robot k at index k.
    pub robots: Vec<Pose>,
}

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
    /// `too_close[a · A + c]`: action points a and c lie closer than `min_separation_cm`.
    /// The distance between two action points does not depend on the beetle's pose (both
    /// are the beetle's position plus a body-frame offset), so the table is built once.
    too_close: Vec<bool>,
    mask: Vec<bool>,
    share: ShareScratch,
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
        let set = params.action_set();
        let origin = Pose::default();
        let sep = params.min_separation_cm();
        let mut too_close = vec![false; a * a];
        for i in 0..a {
            for j in 0..a {
                too_close[i * a + j] = set.point(&origin, i).dist(set.point(&origin, j)) < sep;
            }
        }
        Self {
            too_close,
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

    /// The state index of a beetle view under this team's encoding.
    pub fn encode(&self, beetle: &BeetleView) -> usize {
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
        let field = at.beetle.field;
        let state = self.encode(&at.beetle);
        let epsilon = self.state.epsilon;
        for (k, stat) in static_masks.iter().enumerate() {
            let stat = stat.as_ref();
            let (earlier, rest) = out.split_at_mut(k);
            let mut allowed = 0usize;
            if earlier.is_empty() {
                self.mask.copy_from_slice(stat);
                allowed = stat.iter().filter(|&&m| m).count();
            } else {
                for ((m, &st), close) in self
                    .mask
                    .iter_mut()
                    .zip(stat)
                    .zip(self.too_close.chunks_exact(a_len))
                {
                    *m = st && !earlier.iter().any(|&c| close[c]);
                    allowed += *m as usize;
                }
            }
            if allowed == 0 {
                if stat.iter().any(|&m| m) {
                    self.stats.fallbacks_static += 1;
                    self.mask.copy_from_slice(stat);
                } else {
                    self.stats.fallbacks_all += 1;
                    self.mask.fill(true);
                }
            }
            let row = self.state.q.row(k, field, state);
            rest[0] = epsilon_greedy(row, &self.mask, epsilon, &mut self.state.rng)
                .expect("mask has a feasible action");
        }
        self.pending = Some(Pending {
            state,
            field,
            subgoal: at.beetle.subgoal,
        });
        Ok(())
    }

    /// Learns from the iteration begun by the last [`Team::select`] (Algorithm 1, steps
    /// 5–7): `ts` and `te` are the snapshots at t_s (all robots arrived, pumps on) and t_e
    /// (pumps off); `actions` the actions executed; `terminal` true when the task ended
    /// in this iteration (success, restricted zone, left the platform: the simulator's
    /// `terminated`). An end by a limit (iteration or time cap, "exhausted": the
    /// simulator's `truncated`) is not terminal: pass false then, so the step bootstraps
    /// from ŝ (docs/LEARNER.md, "Where this differs from SPEC").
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
        let pending = Pending {
            state: self.encode(&start.beetle),
            field: start.beetle.field,
            subgoal: start.beetle.subgoal,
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
        let d = goal_progress_cm(ts.beetle.pose.pos, te.beetle.pose.pos, p.subgoal);
        let next_state = self.encode(&te.beetle);
        // Rewards first, so a failing reward model leaves the state untouched.
        report.e_cm.clear();
        report.rewards.clear();
        report.fired.clear();
        for k in 0..n {
            let e = robot_approach_cm(
                ts.beetle.pose.pos,
                ts.robots[k].pos,
                te.beetle.pose.pos,
                te.robots[k].pos,
            );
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
        if s.beetle.field >= self.params.fields() {
            return Err(input(
                call,
                format!(
                    "{name}: beetle field {} is not in 0..{}",
                    s.beetle.field,
                    self.params.fields()
                ),
            ));
        }
        if !s.beetle.pose.is_finite() || !s.beetle.subgoal.is_finite() {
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

fn input(call: &'static str, message: String) -> LearnError {
    LearnError::Input { call, message }
}
