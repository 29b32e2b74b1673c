//! An experiment ready to run: a preset with its files loaded, the simulated world it
//! runs in and the actor it names. One replication = the episodes of one persistent
//! actor (a learning team, or a scripted policy), driven by the generic
//! [`episode_loop`](crate::episode_loop).

use crate::LabError;
use crate::checkpoint::{self, Checkpointed};
use crate::episode_loop::{Between, ReplicationPlan, run_episode, run_episodes};
use crate::live_learner::Watched;
use crate::preset::{Actor as ActorKind, Preset};
use crate::preset_actor::PresetActor;
use crate::record::EpisodeRecord;
use crate::seeds;
use crate::summary::ExperimentMeta;
use crate::validate::Expected;
use crate::viewer::{IterationRecord, RecordedEpisode, Recorder};
use brids_env::{Arena, Scripted};
use brids_fuzzy::FuzzySystem;
use brids_geom::ActionSet;
use brids_learn::{BanditParams, BanditTeam, FisModels, LearnerState, Team};
use brids_live::operator::LearnerSlot;
use brids_sim::{SimReplication, SimWorld};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicIsize, AtomicUsize, Ordering};

/// Per-replication hooks the runner passes in.
pub(crate) struct Hooks<'a> {
    /// Where to save the checkpoint after every episode (checkpoint mode `episode`).
    pub checkpoint_dir: Option<PathBuf>,
    /// Incremented after every episode.
    pub progress: Option<&'a AtomicUsize>,
    /// Episodes left before the run stops on purpose (testing aid).
    pub budget: Option<&'a AtomicIsize>,
}

impl<A: Checkpointed> Between<A> for &Hooks<'_> {
    fn before_episode(&mut self, _e: usize) -> Result<(), LabError> {
        match self.budget {
            Some(b) if b.load(Ordering::SeqCst) <= 0 => Err(LabError::Stopped { episodes: 0 }),
            _ => Ok(()),
        }
    }

    fn after_episode(&mut self, actor: &A, records: &[EpisodeRecord]) -> Result<(), LabError> {
        if let Some(dir) = &self.checkpoint_dir {
            checkpoint::save(dir, records, actor)?;
        }
        if let Some(p) = self.progress {
            p.fetch_add(1, Ordering::Relaxed);
        }
        if let Some(b) = self.budget {
            b.fetch_sub(1, Ordering::SeqCst);
        }
        Ok(())
    }
}

/// An experiment ready to run: everything its replications share, loaded once (the
/// preset, the fuzzy systems, the simulated world). `Sync`, so one value serves every
/// worker thread.
pub struct Experiment {
    /// The preset.
    pub preset: Preset,
    models: FisModels,
    world: SimWorld,
    actions: ActionSet,
    robots: usize,
}

fn load_fis(path: &Path) -> Result<FuzzySystem, LabError> {
    brids_learn::read_fcl(path).map_err(|e| LabError::Fis {
        path: path.to_path_buf(),
        message: e.to_string(),
    })
}

impl Experiment {
    /// Loads what the preset names (FIS files, arena), validates the simulator
    /// parameters, and checks that the learner has one field per arena area.
    pub fn new(preset: &Preset) -> Result<Self, LabError> {
        let lp = &preset.learner;
        let learner = preset.file.experiment.actor == ActorKind::Learner;
        let mut models = FisModels::none();
        if learner {
            if lp.reward_kind() == brids_learn::RewardKind::Fuzzy {
                let p = lp.reward_fis();
                models = models.with_reward(load_fis(p)?, &p.display().to_string())?;
            }
            if lp.sharing() == brids_learn::SharingKind::FuzzyExpertise {
                let p = lp.expertise_fis();
                models = models.with_expertise(load_fis(p)?, &p.display().to_string())?;
            }
        }
        let arena_path = &preset.file.sim.arena;
        let arena = Arena::from_toml_file(arena_path)?;
        let learns = learner || preset.file.experiment.actor == ActorKind::Bandit;
        if learns && lp.fields() != arena.areas().len() {
            return Err(LabError::FieldCount {
                preset: preset.path.clone(),
                arena: arena_path.clone(),
                fields: lp.fields(),
                areas: arena.areas().len(),
            });
        }
        let sim = preset
            .sim
            .clone()
            .validate(&format!("{} [sim]", preset.path.display()))?;
        let (actions, robots) = match preset.file.experiment.actor {
            ActorKind::Operator => (
                ActionSet::directions8(preset.file.operator.distance_cm)
                    .map_err(|e| LabError::Usage(format!("operator.distance_cm: {e}")))?,
                1,
            ),
            _ => (lp.action_set().clone(), lp.robots()),
        };
        // Hold is opt-in: only a bandit with `hold` on may choose it.
        let hold = preset.bandit.as_ref().is_some_and(|b| !b.hold.is_off());
        // Where a holder waits (`hold_place`, docs/LEARNER.md "Parking the holder").
        let park = preset
            .bandit
            .as_ref()
            .and_then(|b| b.hold_place.park_rules());
        let world = SimWorld::new(arena, sim, robots, actions.clone())?
            .with_hold(hold)
            .with_park(park);
        Ok(Experiment {
            preset: preset.clone(),
            models,
            world,
            actions,
            robots,
        })
    }

    /// The action set the experiment's actor chooses from.
    pub fn actions(&self) -> &ActionSet {
        &self.actions
    }

    /// The number of robots.
    pub fn robots(&self) -> usize {
        self.robots
    }

    /// The validated simulator parameters (the iteration timeline a live world keeps).
    pub fn sim_params(&self) -> &brids_sim::SimParams {
        self.world.params()
    }

    /// The experiment's description for summaries.
    pub fn meta(&self) -> ExperimentMeta {
        let e = &self.preset.file.experiment;
        let learner = e.actor == ActorKind::Learner;
        ExperimentMeta {
            id: e.id.clone(),
            name: e.name.clone(),
            actor: e.actor.name().into(),
            robots: self.robots,
            actions: self.actions.len(),
            sharing: if learner {
                self.preset.learner.sharing().name().into()
            } else if e.actor == ActorKind::Bandit {
                match self.preset.bandit.as_ref() {
                    Some(b) if b.pool_robots && self.robots > 1 => "pooled".into(),
                    _ => "none".into(),
                }
            } else {
                "none".into()
            },
            reward: if learner {
                match self.preset.learner.reward_kind() {
                    brids_learn::RewardKind::Fuzzy => "fuzzy".into(),
                    brids_learn::RewardKind::Simple => "simple".into(),
                }
            } else if e.actor == ActorKind::Bandit {
                match self.preset.bandit.as_ref().map(|b| b.model) {
                    Some(brids_learn::ValueModel::Response) => "predicted progress".into(),
                    _ => "progress".into(),
                }
            } else {
                "none".into()
            },
            episodes: e.episodes,
            beetles: e.beetles,
            paper_success_rate: e.paper_success_rate,
            overrides: self
                .preset
                .overrides
                .iter()
                .map(|o| o.to_string())
                .collect(),
        }
    }

    /// Replication `r`'s simulated world in a run seeded `run_seed`: the beetles
    /// `brids run` gives it, for stepping outside the lab's episode loop (the Python
    /// package, docs/PYTHON.md).
    pub fn replication_env(&self, run_seed: u64, r: u32) -> Result<SimReplication, LabError> {
        let beetles = self.preset.file.experiment.beetles;
        Ok(self
            .world
            .replication(seeds::beetle_seed(run_seed, r), beetles)?)
    }

    fn new_bandit(&self, rep_seed: u64) -> Result<BanditTeam, LabError> {
        Ok(BanditTeam::new(
            &self.preset.learner,
            self.bandit_params()?.clone(),
            seeds::learner_seed(rep_seed),
        ))
    }

    fn bandit_params(&self) -> Result<&BanditParams, LabError> {
        self.preset
            .bandit
            .as_ref()
            .ok_or_else(|| LabError::Usage("the preset's actor is not the bandit".into()))
    }

    /// The paper's learning team of the replication seeded `rep_seed`, fresh, exactly
    /// as `brids run` starts it (for driving it outside the lab's episode loop).
    pub fn new_team(&self, rep_seed: u64) -> Result<Team, LabError> {
        Ok(Team::new(
            self.preset.learner.clone(),
            &self.models,
            seeds::learner_seed(rep_seed),
        )?)
    }

    /// The scripted actor of an operator or random preset. Both keep the learner
    /// section's `min_separation_cm` between robots' points (the one place it is set).
    fn new_scripted(&self) -> Scripted {
        let sep = self.preset.learner.min_separation_cm();
        match self.preset.file.experiment.actor {
            ActorKind::Operator => Scripted::operator(
                self.preset.file.operator.policy(),
                self.actions.clone(),
                sep,
            ),
            _ => Scripted::random(self.actions.clone(), sep),
        }
    }

    fn plan<'a>(&'a self, rep_seed: u64, r: u32) -> ReplicationPlan<'a> {
        ReplicationPlan {
            experiment: self.preset.id(),
            replication: r,
            seed: rep_seed,
            beetle_of_episode: &self.preset.beetle_of_episode,
        }
    }

    /// Runs replication `r` of a run with seed `run_seed` in memory: its episodes'
    /// records, a pure function of (run seed, experiment id, r).
    pub fn replicate(&self, run_seed: u64, r: u32) -> Result<Vec<EpisodeRecord>, LabError> {
        let hooks = Hooks {
            checkpoint_dir: None,
            progress: None,
            budget: None,
        };
        self.run_replication(run_seed, r, &hooks)
    }

    /// As [`Experiment::replicate`], with each episode's trajectory (every control step)
    /// beside its record: the same records, as recording does not touch the world's
    /// random streams.
    pub fn replicate_recorded(
        &self,
        run_seed: u64,
        r: u32,
    ) -> Result<Vec<(EpisodeRecord, brids_sim::Trajectory)>, LabError> {
        let rep_seed = seeds::replication_seed(run_seed, self.preset.id(), r);
        let plan = self.plan(rep_seed, r);
        let mut env = self.replication_env(run_seed, r)?;
        let mut actor = self.new_actor(rep_seed)?;
        env.set_recording(true);
        let mut actions = Vec::new();
        let mut out = Vec::with_capacity(plan.episodes());
        for e in 0..plan.episodes() {
            let seed = seeds::episode_seed(plan.seed, e);
            let o = run_episode(
                &mut env,
                &mut actor,
                plan.beetle_of_episode[e],
                seed,
                &mut actions,
            )?;
            let trajectory = env
                .take_trajectory()
                .ok_or_else(|| LabError::Usage("the simulator recorded no trajectory".into()))?;
            out.push((plan.record(e, &o), trajectory));
        }
        Ok(out)
    }

    /// Runs replication `r` (or its remainder, from an episode checkpoint).
    pub(crate) fn run_replication(
        &self,
        run_seed: u64,
        r: u32,
        hooks: &Hooks,
    ) -> Result<Vec<EpisodeRecord>, LabError> {
        let mut env = self.replication_env(run_seed, r)?;
        self.run_replication_in(&mut env, run_seed, r, hooks, None)
    }

    /// Runs replication `r` (or its remainder, from an episode checkpoint) in any world
    /// (the live platform's); the world must have this experiment's robots and actions.
    /// With `watch`, the actor's reports go to that slot for the live console.
    pub(crate) fn run_replication_in<E: brids_env::Environment>(
        &self,
        env: &mut E,
        run_seed: u64,
        r: u32,
        hooks: &Hooks,
        watch: Option<&LearnerSlot>,
    ) -> Result<Vec<EpisodeRecord>, LabError> {
        let rep_seed = seeds::replication_seed(run_seed, self.preset.id(), r);
        let plan = self.plan(rep_seed, r);
        let mut between = hooks;
        let (mut actor, done) = self.actor_from(hooks.checkpoint_dir.as_deref(), &plan)?;
        run_watched(env, &mut actor, &plan, done, &mut between, watch)
    }

    /// The preset's actor for `plan`'s replication, fresh, or resumed from the
    /// checkpoint in `checkpoint_dir` when one is there, with the records done so far.
    fn actor_from(
        &self,
        checkpoint_dir: Option<&Path>,
        plan: &ReplicationPlan<'_>,
    ) -> Result<(PresetActor, Vec<EpisodeRecord>), LabError> {
        let learner = self.preset.file.experiment.actor == ActorKind::Learner;
        let expected = Expected {
            plan: *plan,
            learner,
        };
        let Some(dir) = checkpoint_dir else {
            return Ok((self.new_actor(plan.seed)?, Vec::new()));
        };
        let lp = &self.preset.learner;
        let resumed = match self.preset.file.experiment.actor {
            ActorKind::Learner => {
                let r_max = self.models.reward_model(lp)?.max_abs_reward();
                checkpoint::load_learner(dir, lp, &expected, seeds::learner_seed(plan.seed), r_max)?
                    .map(|(state, done)| -> Result<_, LabError> {
                        let team = Team::resume(lp.clone(), &self.models, state)?;
                        Ok((PresetActor::Team(team), done))
                    })
                    .transpose()?
            }
            ActorKind::Bandit => {
                let params = self.bandit_params()?;
                checkpoint::load_bandit(dir, lp, params, &expected)?.map(|(state, done)| {
                    let team = BanditTeam::resume(lp, params.clone(), state);
                    (PresetActor::Bandit(team), done)
                })
            }
            ActorKind::Operator | ActorKind::Random => {
                let done = checkpoint::load_records(dir, &expected)?;
                Some((self.new_actor(plan.seed)?, done))
            }
        };
        match resumed {
            Some(r) => Ok(r),
            None => Ok((self.new_actor(plan.seed)?, Vec::new())),
        }
    }

    /// The preset's actor, fresh, for the replication seeded `rep_seed`.
    fn new_actor(&self, rep_seed: u64) -> Result<PresetActor, LabError> {
        Ok(match self.preset.file.experiment.actor {
            ActorKind::Learner => PresetActor::Team(self.new_team(rep_seed)?),
            ActorKind::Bandit => PresetActor::Bandit(self.new_bandit(rep_seed)?),
            ActorKind::Operator | ActorKind::Random => PresetActor::Scripted(self.new_scripted()),
        })
    }

    /// Runs episodes 1..=`episode` of replication `r`, recording the last: its
    /// trajectory, its iterations and the learner state after it (for the viewer).
    pub(crate) fn record_episode(
        &self,
        run_seed: u64,
        r: u32,
        episode: usize,
    ) -> Result<RecordedEpisode, LabError> {
        let mut out = None;
        self.record_episodes(run_seed, r, &[episode], |_, rec| {
            out = Some(rec);
            Ok(())
        })?;
        out.ok_or_else(|| LabError::Usage("the simulator recorded no episode".into()))
    }

    /// As [`Experiment::record_episode`] for each of `episodes` (numbers from 1, any
    /// order, repeats allowed), in one pass over replication `r`: episodes 1..=the
    /// largest run once, and `each` gets every wanted one (its number and recording,
    /// ascending, once each) as soon as it is recorded, so that only one recording is
    /// held at a time. Each is the same as its own [`Experiment::record_episode`]
    /// (recording touches neither the world's random streams nor the actor).
    pub(crate) fn record_episodes(
        &self,
        run_seed: u64,
        r: u32,
        episodes: &[usize],
        mut each: impl FnMut(usize, RecordedEpisode) -> Result<(), LabError>,
    ) -> Result<(), LabError> {
        if let Some(&bad) = episodes
            .iter()
            .find(|&&e| e == 0 || e > self.preset.episodes())
        {
            return Err(LabError::Usage(format!(
                "--episode {bad} is not in 1..={} (the preset's episodes)",
                self.preset.episodes()
            )));
        }
        let rep_seed = seeds::replication_seed(run_seed, self.preset.id(), r);
        let mut env = self.replication_env(run_seed, r)?;
        let plan = self.plan(rep_seed, r);
        let mut actor = self.new_actor(rep_seed)?;
        record_with(&mut env, &mut actor, &plan, episodes, |episode, parts| {
            let (record, trajectory, iterations, (learner, bandit)) = parts;
            each(
                episode,
                RecordedEpisode {
                    record,
                    arena: self.world.arena().clone(),
                    actions: self.actions.clone(),
                    trajectory,
                    iterations,
                    learner,
                    bandit,
                    encoding: self.preset.learner.state_encoding(),
                },
            )
        })
    }
}

/// What an actor had learned: the paper's Team's state, the bandit's, or neither.
type LearnedStates = (Option<LearnerState>, Option<brids_learn::BanditState>);

/// One recorded episode: its record, its trajectory, its iterations and what the actor
/// had learned.
type RecordedParts = (
    EpisodeRecord,
    brids_sim::Trajectory,
    Vec<IterationRecord>,
    LearnedStates,
);

/// Runs episodes 1..=max(`episodes`) of `plan` with `actor`, recording each of
/// `episodes` (its trajectory in `env`, its iterations through a [`Recorder`]) and
/// handing it to `each` (ascending, once each): its number, record, trajectory,
/// iterations and the learner's (Team's or bandit's) state after it.
fn record_with<A: brids_env::Actor + Checkpointed>(
    env: &mut SimReplication,
    actor: &mut A,
    plan: &ReplicationPlan,
    episodes: &[usize],
    mut each: impl FnMut(usize, RecordedParts) -> Result<(), LabError>,
) -> Result<(), LabError> {
    let last = episodes.iter().copied().max().unwrap_or(0);
    let mut actions = Vec::new();
    for e in 0..last {
        let seed = seeds::episode_seed(plan.seed, e);
        let wanted = episodes.contains(&(e + 1));
        env.set_recording(wanted);
        if !wanted {
            run_episode(env, actor, plan.beetle_of_episode[e], seed, &mut actions)?;
            continue;
        }
        let mut recorder = Recorder::new(actor);
        let o = run_episode(
            env,
            &mut recorder,
            plan.beetle_of_episode[e],
            seed,
            &mut actions,
        )?;
        let learned = (
            recorder.learner().map(|t| t.state().clone()),
            recorder.bandit().map(|b| b.state().clone()),
        );
        let trajectory = env
            .take_trajectory()
            .ok_or_else(|| LabError::Usage("the simulator recorded no trajectory".into()))?;
        each(
            e + 1,
            (plan.record(e, &o), trajectory, recorder.iterations, learned),
        )?;
    }
    Ok(())
}

/// [`run_episodes`], with the actor wrapped in [`Watched`] when there is a slot.
fn run_watched<E, A>(
    env: &mut E,
    actor: &mut A,
    plan: &ReplicationPlan,
    done: Vec<EpisodeRecord>,
    between: &mut &Hooks<'_>,
    watch: Option<&LearnerSlot>,
) -> Result<Vec<EpisodeRecord>, LabError>
where
    E: brids_env::Environment,
    A: brids_env::Actor + Checkpointed,
{
    match watch {
        Some(slot) => run_episodes(
            env,
            &mut Watched::new(actor, slot.clone()),
            plan,
            done,
            between,
        ),
        None => run_episodes(env, actor, plan, done, between),
    }
}
