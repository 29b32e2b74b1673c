//! An experiment ready to run: a preset with its files loaded, the simulated world it
//! runs in and the actor it names. One replication = the episodes of one persistent
//! actor (a learning team, or a scripted policy), driven by the generic
//! [`episode_loop`](crate::episode_loop).

use crate::LabError;
use crate::checkpoint::{self, Checkpointed};
use crate::episode_loop::{Between, ReplicationPlan, run_episode, run_episodes};
use crate::preset::{Actor as ActorKind, Preset};
use crate::record::{EpisodeRecord, write_atomic};
use crate::seeds;
use crate::summary::ExperimentMeta;
use crate::validate::Expected;
use brids_env::{Arena, Scripted};
use brids_fuzzy::FuzzySystem;
use brids_geom::ActionSet;
use brids_learn::{FisModels, Team};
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
            checkpoint::save(dir, records, actor.learner())?;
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
    FuzzySystem::from_fcl_file(path).map_err(|e| LabError::Fis {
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
        if learner && lp.fields() != arena.areas().len() {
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
        let world = SimWorld::new(arena, sim, robots, actions.clone())?;
        Ok(Experiment {
            preset: preset.clone(),
            models,
            world,
            actions,
            robots,
        })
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
            } else {
                "none".into()
            },
            reward: if learner {
                match self.preset.learner.reward_kind() {
                    brids_learn::RewardKind::Fuzzy => "fuzzy".into(),
                    brids_learn::RewardKind::Simple => "simple".into(),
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

    fn env(&self, run_seed: u64, r: u32) -> Result<SimReplication, LabError> {
        let beetles = self.preset.file.experiment.beetles;
        Ok(self
            .world
            .replication(seeds::beetle_seed(run_seed, r), beetles)?)
    }

    fn new_team(&self, rep_seed: u64) -> Result<Team, LabError> {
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

    /// Runs replication `r` (or its remainder, from an episode checkpoint).
    pub(crate) fn run_replication(
        &self,
        run_seed: u64,
        r: u32,
        hooks: &Hooks,
    ) -> Result<Vec<EpisodeRecord>, LabError> {
        let rep_seed = seeds::replication_seed(run_seed, self.preset.id(), r);
        let mut env = self.env(run_seed, r)?;
        let plan = self.plan(rep_seed, r);
        let mut between = hooks;
        let learner = self.preset.file.experiment.actor == ActorKind::Learner;
        let expected = Expected {
            experiment: plan.experiment,
            replication: r,
            seed: rep_seed,
            beetle_of_episode: plan.beetle_of_episode,
            learner,
        };
        if learner {
            let resumed = match &hooks.checkpoint_dir {
                Some(dir) => checkpoint::load_learner(
                    dir,
                    &self.preset.learner,
                    &expected,
                    seeds::learner_seed(rep_seed),
                )?,
                None => None,
            };
            let (mut team, done) = match resumed {
                Some((state, done)) => (
                    Team::resume(self.preset.learner.clone(), &self.models, state)?,
                    done,
                ),
                None => (self.new_team(rep_seed)?, Vec::new()),
            };
            run_episodes(&mut env, &mut team, &plan, done, &mut between)
        } else {
            let done = match &hooks.checkpoint_dir {
                Some(dir) => checkpoint::load_records(dir, &expected)?,
                None => Vec::new(),
            };
            let mut actor = self.new_scripted();
            run_episodes(&mut env, &mut actor, &plan, done, &mut between)
        }
    }

    /// Runs episodes 1..=`episode` of replication 0, recording the last, and writes its
    /// trajectory.
    pub(crate) fn trace_episode(
        &self,
        run_seed: u64,
        episode: usize,
        trace: &Path,
    ) -> Result<EpisodeRecord, LabError> {
        if episode == 0 {
            return Err(LabError::Usage("--episode must be at least 1".into()));
        }
        let rep_seed = seeds::replication_seed(run_seed, self.preset.id(), 0);
        let mut env = self.env(run_seed, 0)?;
        let plan = self.plan(rep_seed, 0);
        let record = if self.preset.file.experiment.actor == ActorKind::Learner {
            let mut team = self.new_team(rep_seed)?;
            trace_with(&mut env, &mut team, &plan, episode)?
        } else {
            trace_with(&mut env, &mut self.new_scripted(), &plan, episode)?
        };
        let traj = env
            .take_trajectory()
            .ok_or_else(|| LabError::Usage("the simulator recorded no trajectory".into()))?;
        let mut buf = Vec::new();
        traj.write_csv(&mut buf)
            .map_err(|e| LabError::io(trace, e))?;
        write_atomic(trace, &buf)?;
        Ok(record)
    }
}

/// Runs episodes 1..=`episode` of `plan` with `actor`, recording the last one's
/// trajectory in `env`; returns the last episode's record.
fn trace_with<A: brids_env::Actor>(
    env: &mut SimReplication,
    actor: &mut A,
    plan: &ReplicationPlan,
    episode: usize,
) -> Result<EpisodeRecord, LabError> {
    let mut actions = Vec::new();
    for e in 0..episode {
        env.set_recording(e + 1 == episode);
        let seed = seeds::episode_seed(plan.seed, e);
        let out = run_episode(env, actor, plan.beetle_of_episode[e], seed, &mut actions)?;
        if e + 1 == episode {
            return Ok(plan.record(e, &out));
        }
    }
    Err(LabError::Usage("--episode must be at least 1".into()))
}
