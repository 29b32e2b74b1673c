//! What an environment is made of, chosen once from Python's arguments: the experiment
//! (a preset with its overrides, through brids-lab), the observation form and the
//! reward, with every bad argument named.

use brids_lab::overrides::Override;
use brids_lab::{Experiment, preset};
use brids_learn::{FuzzyReward, RewardKind, SimpleReward};
use std::path::PathBuf;
use std::sync::Arc;

/// What each agent observes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ObsKind {
    /// The paper's state: field × (heading sector, sub-goal sector), one integer.
    Discrete,
    /// A float vector of poses relative to the beetle, sub-goal, field and progress.
    Vector,
}

impl ObsKind {
    /// Parses `discrete` or `box`.
    pub fn parse(s: &str) -> Result<Self, String> {
        match s {
            "discrete" => Ok(ObsKind::Discrete),
            "box" => Ok(ObsKind::Vector),
            other => Err(format!(
                "obs_type `{other}` is not one of `discrete` (the paper's state) or `box`"
            )),
        }
    }
}

/// Where each step's reward comes from.
#[derive(Debug, Clone)]
pub enum RewardSource {
    /// The paper's reward FIS on (d, e) per robot (brids-learn's `FuzzyReward`).
    Fuzzy(Box<FuzzyReward>),
    /// Experiment III's ±1 rule on d (brids-learn's `SimpleReward`).
    Simple(SimpleReward),
    /// 1 for every robot on the step the beetle reaches the goal, else 0.
    Sparse,
}

impl RewardSource {
    /// The name Python sees.
    pub fn name(&self) -> &'static str {
        match self {
            RewardSource::Fuzzy(_) => "fuzzy",
            RewardSource::Simple(_) => "simple",
            RewardSource::Sparse => "sparse",
        }
    }
}

/// Everything every environment of a batch shares.
#[derive(Clone)]
pub struct Spec {
    /// The preset, its simulated world and its learner, loaded once.
    pub experiment: Arc<Experiment>,
    /// The observation form.
    pub obs: ObsKind,
    /// The reward (cloned into each environment: the FIS evaluator keeps scratch).
    pub reward: RewardSource,
    /// The run seed the beetles and default episode seeds come from.
    pub run_seed: u64,
    /// The replication whose beetles the environments face.
    pub replication: u32,
}

/// Python's arguments for a [`Spec`].
pub struct SpecArgs<'a> {
    /// A preset name in `configs/experiments/` or a path to a preset file.
    pub preset: &'a str,
    /// `key=value` overrides, as `brids run --set`.
    pub overrides: &'a [String],
    /// `discrete` or `box`.
    pub obs: &'a str,
    /// `fuzzy`, `simple`, `sparse`, or `None` for the preset's own reward.
    pub reward: Option<&'a str>,
    /// The run seed.
    pub run_seed: u64,
    /// The replication.
    pub replication: u32,
    /// The directory holding `configs/`; `None`: brids-lab's lookup.
    pub root: Option<PathBuf>,
}

impl Spec {
    /// Loads the preset with its overrides and checks the choices.
    pub fn new(a: &SpecArgs) -> Result<Spec, String> {
        let root = a.root.clone().unwrap_or_else(preset::repo_root);
        let path = preset::find_preset(a.preset, &root).map_err(|e| e.to_string())?;
        let overrides = a
            .overrides
            .iter()
            .map(|s| Override::parse(s))
            .collect::<Result<Vec<_>, _>>()
            .map_err(|e| e.to_string())?;
        let loaded = preset::load(&path, &overrides, &root).map_err(|e| e.to_string())?;
        let experiment = Experiment::new(&loaded).map_err(|e| e.to_string())?;
        let obs = ObsKind::parse(a.obs)?;
        let lp = &loaded.learner;
        let kind = match a.reward {
            None => match lp.reward_kind() {
                RewardKind::Fuzzy => "fuzzy",
                RewardKind::Simple => "simple",
            },
            Some(k) => k,
        };
        let reward = match kind {
            "fuzzy" => RewardSource::Fuzzy(Box::new(
                FuzzyReward::from_file(lp.reward_fis()).map_err(|e| e.to_string())?,
            )),
            "simple" => RewardSource::Simple(
                SimpleReward::new(lp.reward_threshold_cm()).expect("validated by the learner"),
            ),
            "sparse" => RewardSource::Sparse,
            other => {
                return Err(format!(
                    "reward `{other}` is not one of `fuzzy` (the paper's), `simple` or `sparse`"
                ));
            }
        };
        Ok(Spec {
            experiment: Arc::new(experiment),
            obs,
            reward,
            run_seed: a.run_seed,
            replication: a.replication,
        })
    }

    /// The seed `brids run` gives replication `replication + offset` of this
    /// experiment.
    pub fn replication_seed(&self, offset: u32) -> u64 {
        brids_lab::seeds::replication_seed(
            self.run_seed,
            self.experiment.preset.id(),
            self.replication + offset,
        )
    }
}
