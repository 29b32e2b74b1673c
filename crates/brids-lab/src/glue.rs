//! The glue between the simulator and the actors: one replication = a sequence of
//! episodes over one persistent actor (a learning team, or a scripted policy).

use crate::LabError;
use crate::preset::{Actor, Preset};
use crate::record::{self, EpisodeRecord, write_atomic};
use crate::seeds;
use crate::summary::ExperimentMeta;
use crate::viewer::{IterationRecord, LearnerView, RecordedEpisode};
use brids_fuzzy::FuzzySystem;
use brids_geom::ActionSet;
use brids_learn::{BeetleView, FisModels, LearnerState, Snapshot, StepReport, Team};
use brids_sim::{Arena, BeetleTraits, Env, Observation, OperatorPolicy, RandomPolicy, SimParams};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicIsize, AtomicUsize, Ordering};

/// Per-replication hooks the runner passes in.
pub(crate) struct Hooks<'a> {
    /// Where to save the learner state after every episode (checkpoint mode `episode`).
    pub checkpoint_dir: Option<PathBuf>,
    /// Incremented after every episode.
    pub progress: Option<&'a AtomicUsize>,
    /// Episodes left before the run stops on purpose (testing aid).
    pub budget: Option<&'a AtomicIsize>,
}

impl Hooks<'_> {
    fn before_episode(&self) -> Result<(), LabError> {
        match self.budget {
            Some(b) if b.load(Ordering::SeqCst) <= 0 => Err(LabError::Stopped { episodes: 0 }),
            _ => Ok(()),
        }
    }

    fn after_episode(&self) {
        if let Some(p) = self.progress {
            p.fetch_add(1, Ordering::Relaxed);
        }
        if let Some(b) = self.budget {
            b.fetch_sub(1, Ordering::SeqCst);
        }
    }
}

/// Salt separating the learner's RNG stream from the simulator's.
const LEARNER_SALT: u64 = 0x1ea7_4e75;
/// Salt of scripted policies' per-episode RNG.
const POLICY_SALT: u64 = 0x5c21_9700;

/// An experiment ready to run: everything its replications share, loaded once (the
/// preset, the fuzzy systems, the arena, the simulator parameters). `Sync`, so one
/// value serves every worker thread.
pub struct Experiment {
    /// The preset.
    pub preset: Preset,
    models: FisModels,
    arena: Arena,
    sim: SimParams,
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
    /// Loads what the preset names (FIS files, arena) and validates the simulator
    /// parameters.
    pub fn new(preset: &Preset) -> Result<Self, LabError> {
        let lp = &preset.learner;
        let mut models = FisModels::none();
        if preset.file.experiment.actor == Actor::Learner {
            if lp.reward_kind() == brids_learn::RewardKind::Fuzzy {
                let p = lp.reward_fis();
                models = models.with_reward(load_fis(p)?, &p.display().to_string())?;
            }
            if lp.sharing() == brids_learn::SharingKind::FuzzyExpertise {
                let p = lp.expertise_fis();
                models = models.with_expertise(load_fis(p)?, &p.display().to_string())?;
            }
        }
        let arena = Arena::from_toml_file(&preset.file.sim.arena)?;
        let sim = preset
            .sim
            .clone()
            .validate(&format!("{} [sim]", preset.path.display()))?;
        let (actions, robots) = match preset.file.experiment.actor {
            Actor::Operator => (
                ActionSet::directions8(preset.file.operator.distance_cm)
                    .map_err(|e| LabError::Usage(format!("operator.distance_cm: {e}")))?,
                1,
            ),
            _ => (lp.action_set().clone(), lp.robots()),
        };
        Ok(Experiment {
            preset: preset.clone(),
            models,
            arena,
            sim,
            actions,
            robots,
        })
    }

    /// The experiment's description for summaries.
    pub fn meta(&self) -> ExperimentMeta {
        let e = &self.preset.file.experiment;
        let learner = e.actor == Actor::Learner;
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
        }
    }

    fn beetles(&self, run_seed: u64, r: u32) -> Vec<BeetleTraits> {
        let mut rng = ChaCha8Rng::seed_from_u64(seeds::beetle_seed(run_seed, r));
        (0..self.preset.file.experiment.beetles)
            .map(|_| BeetleTraits::draw(self.sim.beetle(), &mut rng))
            .collect()
    }

    fn new_env(&self) -> Result<Env, LabError> {
        Ok(Env::new(
            self.arena.clone(),
            self.sim.clone(),
            self.robots,
            self.actions.clone(),
        )?)
    }

    fn new_actor(&self, rep_seed: u64) -> Result<ActorState, LabError> {
        Ok(match self.preset.file.experiment.actor {
            Actor::Learner => ActorState::Team(Box::new(Team::new(
                self.preset.learner.clone(),
                &self.models,
                rep_seed ^ LEARNER_SALT,
            )?)),
            Actor::Operator => ActorState::Operator(self.preset.file.operator.policy()),
            Actor::Random => ActorState::Random(RandomPolicy {
                separation_cm: self.preset.learner.min_separation_cm(),
            }),
        })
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
        let id = self.preset.id().to_string();
        let rep_seed = seeds::replication_seed(run_seed, &id, r);
        let beetles = self.beetles(run_seed, r);
        let mut env = self.new_env()?;
        let mut actor = self.new_actor(rep_seed)?;
        let mut records = Vec::with_capacity(self.preset.episodes());
        if let Some(dir) = &hooks.checkpoint_dir {
            let (a, recs) = self.load_checkpoint(dir, rep_seed)?;
            if let Some(a) = a {
                actor = a;
            }
            records = recs;
        }
        let mut scratch = Scratch::default();
        for e in records.len()..self.preset.episodes() {
            hooks.before_episode()?;
            let b = self.preset.beetle_of_episode[e];
            let ep_seed = seeds::episode_seed(rep_seed, e);
            let out = self.episode(&mut env, &mut actor, &beetles[b], ep_seed, &mut scratch)?;
            records.push(out.record(id.clone(), r, rep_seed, (e + 1) as u32, (b + 1) as u32));
            if let Some(dir) = &hooks.checkpoint_dir {
                self.save_checkpoint(dir, &actor, &records)?;
            }
            hooks.after_episode();
        }
        Ok(records)
    }

    /// Episode records first, then the learner state: a crash between the two leaves the
    /// records one episode ahead, and loading trims them to the state's episode count.
    fn save_checkpoint(
        &self,
        dir: &Path,
        actor: &ActorState,
        records: &[EpisodeRecord],
    ) -> Result<(), LabError> {
        write_atomic(&dir.join("episodes.csv"), &record::episodes_csv(records)?)?;
        if let ActorState::Team(t) = actor {
            t.save(&dir.join("learner.json"))?;
        }
        Ok(())
    }

    fn load_checkpoint(
        &self,
        dir: &Path,
        _rep_seed: u64,
    ) -> Result<(Option<ActorState>, Vec<EpisodeRecord>), LabError> {
        let csv = dir.join("episodes.csv");
        if !csv.is_file() {
            return Ok((None, Vec::new()));
        }
        let mut records = record::read_episodes_csv(&csv)?;
        if self.preset.file.experiment.actor != Actor::Learner {
            return Ok((None, records));
        }
        let state_path = dir.join("learner.json");
        if !state_path.is_file() {
            return Ok((None, Vec::new()));
        }
        let state = LearnerState::load(&state_path, &self.preset.learner)?;
        let done = state.episodes_completed() as usize;
        if records.len() < done {
            return Err(LabError::RunDir {
                path: dir.to_path_buf(),
                message: format!(
                    "learner state has {done} episodes but episodes.csv only {}",
                    records.len()
                ),
            });
        }
        records.truncate(done);
        let team = Team::resume(self.preset.learner.clone(), &self.models, state)?;
        Ok((Some(ActorState::Team(Box::new(team))), records))
    }

    fn episode(
        &self,
        env: &mut Env,
        actor: &mut ActorState,
        beetle: &BeetleTraits,
        ep_seed: u64,
        s: &mut Scratch,
    ) -> Result<EpisodeOutcome, LabError> {
        let mut obs = env.reset(ep_seed, std::slice::from_ref(beetle))?;
        let mut policy_rng = ChaCha8Rng::seed_from_u64(ep_seed ^ POLICY_SALT);
        s.actions.resize(self.robots, 0);
        let end = loop {
            let start = learner_snapshot(&obs);
            match actor {
                ActorState::Team(t) => t.select_into(&start, &obs.feasible, &mut s.actions)?,
                ActorState::Operator(p) => {
                    let a = p.act(&obs, &self.actions, &mut policy_rng);
                    s.actions.copy_from_slice(&a);
                }
                ActorState::Random(p) => {
                    let a = p.act(&obs, &self.actions, &mut policy_rng);
                    s.actions.copy_from_slice(&a);
                }
            }
            let step = env.step(&s.actions)?;
            if let ActorState::Team(t) = actor {
                let b = &step.observation.beetles[0];
                let ts = Snapshot {
                    beetle: BeetleView {
                        pose: step.t_s.beetles[0],
                        ..start.beetle
                    },
                    robots: step.t_s.robots.clone(),
                };
                let te = Snapshot {
                    beetle: BeetleView {
                        pose: step.t_e.beetles[0],
                        field: b.field,
                        subgoal: b.subgoal,
                    },
                    robots: step.t_e.robots.clone(),
                };
                t.observe_into(&ts, &te, &s.actions, step.terminated, &mut s.report)?;
            }
            // Viewer hook: what the pictures need of this iteration.
            if let Some(log) = s.iterations.as_mut() {
                let learner = match actor {
                    ActorState::Team(t) => Some(LearnerView::new(&s.report, t.state())),
                    _ => None,
                };
                log.push(IterationRecord::new(&start, &s.actions, &step, learner));
            }
            if let Some(end) = step.end {
                break end;
            }
            obs = step.observation;
        };
        let (alpha, epsilon) = match actor {
            ActorState::Team(t) => {
                let rep = t.end_episode()?;
                (
                    Some(round(rep.alpha_used, 1e9)),
                    Some(round(rep.epsilon_used, 1e9)),
                )
            }
            _ => (None, None),
        };
        Ok(EpisodeOutcome {
            iterations: env.iteration(),
            lap_time_s: round(env.time_s(), 1e3),
            success: end.is_success(),
            reason: end.name(),
            alpha,
            epsilon,
        })
    }

    /// Runs episodes 1..=`episode` of replication `r`, recording the last: its
    /// trajectory, its iterations and the learner state after it (viewer hook).
    pub(crate) fn record_episode(
        &self,
        run_seed: u64,
        r: u32,
        episode: usize,
    ) -> Result<RecordedEpisode, LabError> {
        let id = self.preset.id().to_string();
        let rep_seed = seeds::replication_seed(run_seed, &id, r);
        let beetles = self.beetles(run_seed, r);
        let mut env = self.new_env()?;
        let mut actor = self.new_actor(rep_seed)?;
        let mut scratch = Scratch::default();
        for e in 0..episode {
            let last = e + 1 == episode;
            env.set_recording(last);
            scratch.iterations = last.then(Vec::new);
            let b = self.preset.beetle_of_episode[e];
            let ep_seed = seeds::episode_seed(rep_seed, e);
            let out = self.episode(&mut env, &mut actor, &beetles[b], ep_seed, &mut scratch)?;
            if last {
                let trajectory = env.take_trajectory().ok_or_else(|| {
                    LabError::Usage("the simulator recorded no trajectory".into())
                })?;
                return Ok(RecordedEpisode {
                    record: out.record(id, r, rep_seed, episode as u32, (b + 1) as u32),
                    arena: self.arena.clone(),
                    actions: self.actions.clone(),
                    trajectory,
                    iterations: scratch.iterations.take().unwrap_or_default(),
                    learner: match &actor {
                        ActorState::Team(t) => Some(t.state().clone()),
                        _ => None,
                    },
                    encoding: self.preset.learner.state_encoding(),
                });
            }
        }
        Err(LabError::Usage("--episode must be at least 1".into()))
    }
}

/// Rounds so that records survive a CSV round trip exactly (resume compares them).
fn round(x: f64, per_unit: f64) -> f64 {
    (x * per_unit).round() / per_unit
}

fn learner_snapshot(obs: &Observation) -> Snapshot {
    let b = &obs.beetles[0];
    Snapshot {
        beetle: BeetleView {
            pose: b.pose,
            field: b.field,
            subgoal: b.subgoal,
        },
        robots: obs.robots.clone(),
    }
}

/// Buffers reused across iterations.
#[derive(Default)]
struct Scratch {
    actions: Vec<usize>,
    report: StepReport,
    /// Viewer hook: collects each iteration's record when `Some`.
    iterations: Option<Vec<IterationRecord>>,
}

enum ActorState {
    Team(Box<Team>),
    Operator(OperatorPolicy),
    Random(RandomPolicy),
}

struct EpisodeOutcome {
    iterations: u32,
    lap_time_s: f64,
    success: bool,
    reason: &'static str,
    alpha: Option<f64>,
    epsilon: Option<f64>,
}

impl EpisodeOutcome {
    /// The `episodes.csv` row of this outcome (episode and beetle 1-based).
    fn record(
        &self,
        experiment: String,
        replication: u32,
        seed: u64,
        episode: u32,
        beetle: u32,
    ) -> EpisodeRecord {
        EpisodeRecord {
            experiment,
            replication,
            seed,
            episode,
            beetle,
            iterations: self.iterations,
            lap_time_s: self.lap_time_s,
            result: if self.success { "success" } else { "failure" }.into(),
            reason: self.reason.into(),
            alpha: self.alpha,
            epsilon: self.epsilon,
        }
    }
}
