//! Experiment presets: TOML files that say who acts, on which beetles, for how long, with
//! which learner and simulator parameters.
//!
//! Loading is two-pass so that every error can be named precisely: the file's text is
//! deserialized first (toml's messages give the field, line and column), then the
//! `--set` overrides are applied to the value tree and it is deserialized again (an error
//! there names the override). Validation then reports every problem at once.

use crate::LabError;
use crate::limits::{self, MAX_BEETLES, MAX_EPISODES, MAX_FILE_BYTES, MAX_SEEDS};
use crate::overrides::Override;
use brids_env::shipped::{self, Kind};
use brids_learn::{BanditConfig, BanditParams, LearnerConfig, LearnerParams};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// The presets shipped in `configs/experiments/`, in the order of the default run.
pub const DEFAULT_RUN: [&str; 8] = ["I", "II", "III", "IV", "A", "B", "random", "operator"];

/// Who chooses the robots' action points.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Actor {
    /// The cooperative learner of brids-learn (`[learner]`).
    Learner,
    /// The simulator's scripted operator (docs/PAPER.md §13, Experiment I; `[operator]`).
    Operator,
    /// Uniformly random feasible action points.
    Random,
    /// Beyond the paper: brids-learn's contextual bandit (`[bandit]`; presets `B+`,
    /// `II+`; docs/LEARNER.md "A learner beyond the paper").
    Bandit,
}

impl Actor {
    /// The name used in files.
    pub fn name(self) -> &'static str {
        match self {
            Actor::Learner => "learner",
            Actor::Operator => "operator",
            Actor::Random => "random",
            Actor::Bandit => "bandit",
        }
    }

    /// Whether it learns (has a state worth drawing with `brids policy`).
    pub fn learns(self) -> bool {
        match self {
            Actor::Learner | Actor::Bandit => true,
            Actor::Operator | Actor::Random => false,
        }
    }
}

/// `[experiment]`: the plan.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ExperimentSection {
    /// Short id used in records and reports (`B`, `B+`): letters, digits, `_`, `-`, `+`.
    /// Required.
    pub id: String,
    /// Human-readable name. Default: the id.
    #[serde(default)]
    pub name: String,
    /// `learner`, `operator` or `random`. Default `learner`.
    #[serde(default = "default_actor")]
    pub actor: Actor,
    /// Episodes per replication (the paper: 30 for A and B). Required.
    pub episodes: usize,
    /// Beetles per replication; their traits are drawn from the replication's beetle seed
    /// and kept across its episodes. Default 4.
    #[serde(default = "default_beetles")]
    pub beetles: usize,
    /// Beetle (1-based) used in each episode, cycled if shorter than `episodes`
    /// (Tables 5 and 6 of the paper for A and B). Default: 1, 2, ..., `beetles`.
    #[serde(default)]
    pub beetle_order: Vec<usize>,
    /// Replications `brids run` uses when `--seeds` is not given. Default 200.
    #[serde(default = "default_seeds")]
    pub seeds: usize,
    /// The paper's success rate for this experiment, as a fraction, for reports. Optional.
    #[serde(default)]
    pub paper_success_rate: Option<f64>,
}

fn default_actor() -> Actor {
    Actor::Learner
}
fn default_beetles() -> usize {
    4
}
fn default_seeds() -> usize {
    200
}

/// A whole preset file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PresetFile {
    /// The plan.
    pub experiment: ExperimentSection,
    /// Learner parameters (brids-learn's `LearnerConfig`; its `robots` and `actions` also
    /// apply to the scripted actors). Default: the paper's (Experiment B).
    #[serde(default)]
    pub learner: LearnerConfig,
    /// Simulator parameters.
    #[serde(default)]
    pub sim: crate::sections::SimSection,
    /// Scripted operator parameters (used when `actor = "operator"`).
    #[serde(default)]
    pub operator: crate::sections::OperatorSection,
    /// The bandit learner's parameters (used when `actor = "bandit"`; its robots,
    /// fields, actions and separation come from `[learner]`). Absent in the paper's
    /// presets, and then not written to resolved configs. Default: brids-learn's
    /// `BanditConfig::default()`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub bandit: Option<BanditConfig>,
}

/// A loaded, validated preset.
#[derive(Debug, Clone)]
pub struct Preset {
    /// Where it came from (a file, or `<resolved>` for a run directory's copy).
    pub path: PathBuf,
    /// The file's contents with every default written out and paths made absolute.
    pub file: PresetFile,
    /// Overrides applied on top of the file.
    pub overrides: Vec<Override>,
    /// The learner's validated parameters.
    pub learner: LearnerParams,
    /// The bandit's validated parameters (`actor = "bandit"` only).
    pub bandit: Option<BanditParams>,
    /// The simulator's parameters (defaults, `params` file and inline tables merged).
    pub sim: brids_sim::SimConfig,
    /// The beetle of each episode, 0-based, `episodes` long.
    pub beetle_of_episode: Vec<usize>,
    /// The `sim.params` file the simulator values were read from, if any (absolute).
    pub params_file: Option<PathBuf>,
}

impl Preset {
    /// The experiment id.
    pub fn id(&self) -> &str {
        &self.file.experiment.id
    }
    /// Episodes per replication.
    pub fn episodes(&self) -> usize {
        self.file.experiment.episodes
    }
    /// The resolved preset as TOML (every default written out).
    pub fn to_toml(&self) -> String {
        toml::to_string(&self.file).expect("a preset always serializes")
    }
}

/// The directory whose `configs/` the file lookup tries after a path as given
/// (`brids_env::shipped`: then the user's config directory, then the built-in copy):
/// `$BRIDS_ROOT` if set, else the working directory. Not where runs go (`./runs`).
pub fn repo_root() -> PathBuf {
    if let Some(r) = std::env::var_os("BRIDS_ROOT") {
        return PathBuf::from(r);
    }
    std::env::current_dir().unwrap_or_else(|_| PathBuf::from("."))
}

/// Finds a preset by the file lookup: a file path, or a name (`B`, `B+-fields`) in
/// `configs/experiments/` or `configs/ablations/` of `root`, of the user's config
/// directory, or built in. The error lists every place looked.
pub fn find_preset(name_or_file: &str, root: &Path) -> Result<PathBuf, LabError> {
    shipped::find(Kind::Preset, name_or_file, root)
        .map(|f| f.path)
        .map_err(LabError::NotFound)
}

/// Resolves a relative path a preset names (`configs/fis/reward.fcl`) by the file
/// lookup: as given (relative to the working directory), in `configs/` of `root`, of
/// the user's config directory, or built in; absolute and built-in paths are kept.
/// Not found anywhere, it is the list of places looked (a problem of the preset).
pub fn resolve_path(p: &Path, root: &Path) -> Result<PathBuf, String> {
    if p.is_absolute() || p.as_os_str().is_empty() || shipped::built_in(p).is_some() {
        return Ok(p.to_path_buf());
    }
    let name = p.to_string_lossy();
    shipped::find(Kind::File, &name, root)
        .map(|f| match f.origin {
            // recorded absolute, so that a resume elsewhere reads the same file
            shipped::Origin::Given => std::path::absolute(&f.path).unwrap_or(f.path),
            _ => f.path,
        })
        .map_err(|e| e.to_string())
}

/// When a preset does not parse because of its `[learner]` table, every problem of that
/// table (unknown fields, mistyped values, invalid values), as the learner's own loader
/// lists them, as lines to add below the parser's message (which names the first
/// problem's line and column); empty when `[learner]` is fine.
fn learner_problems(tree: Option<&toml::Table>, path: &Path) -> String {
    let Some(learner) = tree
        .and_then(|t| t.get("learner"))
        .and_then(|l| l.as_table())
    else {
        return String::new();
    };
    match brids_learn::LearnerConfig::from_toml_table(learner.clone(), &path.display().to_string())
    {
        Err(brids_learn::LearnError::ConfigInvalid { problems, .. }) => {
            let mut out = String::from("\nevery problem of [learner]:");
            for p in problems {
                out.push_str(&format!("\n  - learner.{p}"));
            }
            out
        }
        _ => String::new(),
    }
}

/// Loads a preset file, applies overrides, resolves paths, validates.
pub fn load(path: &Path, overrides: &[Override], root: &Path) -> Result<Preset, LabError> {
    let text = limits::read_text(path, MAX_FILE_BYTES).map_err(|e| match e.kind() {
        // Not text, or not a file one can read as a preset: the user's input is at fault.
        std::io::ErrorKind::InvalidData | std::io::ErrorKind::InvalidInput => {
            LabError::PresetParse {
                path: path.to_path_buf(),
                message: e.to_string(),
            }
        }
        _ => LabError::io(path, e),
    })?;
    load_str(&text, path, overrides, root)
}

/// As [`load`], from text; `path` names it in errors.
pub fn load_str(
    text: &str,
    path: &Path,
    overrides: &[Override],
    root: &Path,
) -> Result<Preset, LabError> {
    let parse_err = |message: String| LabError::PresetParse {
        path: path.to_path_buf(),
        message,
    };
    // Pass 1: the file as written, for messages with line and column.
    let mut file: PresetFile = match toml::from_str(text) {
        Ok(f) => f,
        Err(e) => {
            let tree = text.parse::<toml::Table>().ok();
            return Err(parse_err(format!(
                "{e}{}",
                learner_problems(tree.as_ref(), path)
            )));
        }
    };
    // Pass 2: with overrides.
    if !overrides.is_empty() {
        let mut tree: toml::Table = text.parse().map_err(|e| parse_err(format!("{e}")))?;
        for o in overrides {
            o.apply(&mut tree)?;
        }
        file = match PresetFile::deserialize(toml::Value::Table(tree.clone())) {
            Ok(f) => f,
            Err(e) => {
                return Err(LabError::Override {
                    spec: overrides
                        .iter()
                        .map(|o| o.to_string())
                        .collect::<Vec<_>>()
                        .join(" --set "),
                    message: format!(
                        "{} (in preset {}){}",
                        e.message(),
                        path.display(),
                        learner_problems(Some(&tree), path)
                    ),
                });
            }
        };
    }
    let mut path_problems = Vec::new();
    let mut resolve = |field: &str, p: &mut PathBuf| match resolve_path(p, root) {
        Ok(r) => *p = r,
        Err(e) => path_problems.push(format!("{field}: {e}")),
    };
    resolve("learner.reward.fis", &mut file.learner.reward.fis);
    resolve("learner.expertise.fis", &mut file.learner.expertise.fis);
    // A `sim.params` that is not found is a problem `SimSection::resolve` reports.
    let params_file = file
        .sim
        .params
        .as_deref()
        .and_then(|p| resolve_path(p, root).ok());
    let sim = file.sim.resolve(root);
    let e = &mut file.experiment;
    if e.name.is_empty() {
        e.name = e.id.clone();
    }
    // Validation: every problem at once; the limits first, before anything is sized by
    // the values.
    let mut problems: Vec<String> = [
        ("experiment.episodes", e.episodes, MAX_EPISODES),
        ("experiment.beetles", e.beetles, MAX_BEETLES),
        ("experiment.seeds", e.seeds, MAX_SEEDS),
        (
            "experiment.beetle_order (length)",
            e.beetle_order.len(),
            MAX_EPISODES,
        ),
    ]
    .into_iter()
    .filter_map(|(what, v, max)| limits::check(what, v as u64, max as u64).err())
    .collect();
    if !problems.is_empty() {
        return Err(LabError::PresetInvalid {
            path: path.to_path_buf(),
            problems,
        });
    }
    if e.beetle_order.is_empty() {
        e.beetle_order = (1..=e.beetles).collect();
    }
    problems.extend(path_problems);
    if e.id.trim().is_empty()
        || !e
            .id
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-' || c == '+')
    {
        problems.push(format!(
            "experiment.id: `{}` must be non-empty letters, digits, `_`, `-` or `+`",
            e.id
        ));
    }
    if e.episodes == 0 {
        problems.push("experiment.episodes: must be at least 1".to_string());
    }
    if e.beetles == 0 {
        problems.push("experiment.beetles: must be at least 1".to_string());
    }
    if e.seeds == 0 {
        problems.push("experiment.seeds: must be at least 1".to_string());
    }
    for (i, b) in e.beetle_order.iter().enumerate() {
        if *b == 0 || *b > e.beetles {
            problems.push(format!(
                "experiment.beetle_order[{i}]: beetle {b} is not in 1..={}",
                e.beetles
            ));
        }
    }
    if let Some(r) = e.paper_success_rate {
        if !(0.0..=1.0).contains(&r) {
            problems.push(format!(
                "experiment.paper_success_rate: {r} must lie in [0, 1]"
            ));
        }
    }
    let sim = match sim {
        Ok(c) => Some(c),
        Err(p) => {
            problems.extend(p);
            None
        }
    };
    problems.extend(file.operator.problems());
    let learner = file.learner.validate(&path.display().to_string());
    let learner = match learner {
        Ok(l) => Some(l),
        Err(brids_learn::LearnError::ConfigInvalid { problems: lp, .. }) => {
            problems.extend(lp.iter().map(|p| format!("learner.{p}")));
            None
        }
        Err(other) => return Err(other.into()),
    };
    let bandit = bandit_params(&mut file, &mut problems);
    if !problems.is_empty() {
        return Err(LabError::PresetInvalid {
            path: path.to_path_buf(),
            problems,
        });
    }
    let e = &file.experiment;
    let beetle_of_episode = (0..e.episodes)
        .map(|i| e.beetle_order[i % e.beetle_order.len()] - 1)
        .collect();
    Ok(Preset {
        path: path.to_path_buf(),
        learner: learner.expect("no problems means validated"),
        bandit,
        sim: sim.expect("no problems means resolved"),
        overrides: overrides.to_vec(),
        beetle_of_episode,
        params_file,
        file,
    })
}

/// The bandit's parameters of a preset whose actor is the bandit (its `[bandit]` table,
/// written out with every default), or `None` for other actors; problems are pushed,
/// each named `bandit.FIELD`.
fn bandit_params(file: &mut PresetFile, problems: &mut Vec<String>) -> Option<BanditParams> {
    if file.experiment.actor != Actor::Bandit {
        return None;
    }
    let config = file
        .bandit
        .get_or_insert_with(BanditConfig::default)
        .clone();
    let found = config.problems();
    if found.is_empty() {
        config.validate("[bandit]").ok()
    } else {
        problems.extend(found.iter().map(|p| format!("bandit.{p}")));
        None
    }
}
