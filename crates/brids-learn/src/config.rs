//! The learner's configuration: [`LearnerConfig`] as written in TOML, validated into
//! [`LearnerParams`], which cannot hold an invalid value.
//!
//! Every field has the paper's value (Son, Choi & Ahn 2014; docs/PAPER.md §3–§8) as its
//! default, so an empty file is Experiment B. Paths are taken relative to the process's
//! current working directory (the repository root for the `brids` command line), not to the
//! config file, so a preset anywhere can name `configs/fis/reward.fcl`.

use crate::encoding::StateEncoding;
use crate::error::{ConfigProblem, LearnError};
use crate::schedule::Schedule;
use brids_geom::ActionSet;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// Largest Q-table the learner accepts (robots × fields × states × actions entries),
/// so a typo cannot ask for gigabytes.
pub const MAX_Q_ENTRIES: usize = 1 << 26;

/// All learner parameters, as read from TOML (`configs/learner.toml` documents each one).
/// Unknown fields are rejected; missing fields take the paper's values.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct LearnerConfig {
    /// Number of robots N that learn together. Default 2 (Experiments A, B).
    pub robots: usize,
    /// Number of fields L (areas of expertise; one Q-table per robot and field).
    /// Default 4 (arena v1's four areas).
    pub fields: usize,
    /// How the beetle's situation is cut into states. Default `paper` (64 states).
    pub state_encoding: StateEncoding,
    /// Discount factor γ of eq. (1), in [0, 1]. Default 0.95.
    pub gamma: f64,
    /// Dynamic feasibility: an action point closer than this to a point an earlier robot
    /// chose in the same iteration is not feasible, cm, ≥ 0. Default 15.
    pub min_separation_cm: f64,
    /// The action set (docs/PAPER.md §4).
    pub actions: ActionsConfig,
    /// Learning rate α and its per-episode schedule (eq. 24).
    pub alpha: AlphaConfig,
    /// Exploration probability ε and its per-episode schedule (eq. 25).
    pub epsilon: EpsilonConfig,
    /// The reward model (docs/PAPER.md §5–§6).
    pub reward: RewardConfig,
    /// Expertise bookkeeping and the expertise FIS (docs/PAPER.md §8).
    pub expertise: ExpertiseConfig,
    /// Knowledge sharing after each episode (docs/PAPER.md §8).
    pub sharing: SharingConfig,
}

impl Default for LearnerConfig {
    fn default() -> Self {
        Self {
            robots: 2,
            fields: 4,
            state_encoding: StateEncoding::Paper,
            gamma: 0.95,
            min_separation_cm: 15.0,
            actions: ActionsConfig::default(),
            alpha: AlphaConfig::default(),
            epsilon: EpsilonConfig::default(),
            reward: RewardConfig::default(),
            expertise: ExpertiseConfig::default(),
            sharing: SharingConfig::default(),
        }
    }
}

/// Action points around the beetle, in its body frame: `directions` equally spaced
/// directions (0 = straight ahead, counter-clockwise) × `distances_cm`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ActionsConfig {
    /// Number of directions, ≥ 1. Default 8 (every 45°).
    pub directions: usize,
    /// Distances of the action points from the beetle's centre, cm, each > 0.
    /// Default `[23, 26, 29]` (24 actions); Experiments II–IV use `[26]` (8 actions).
    pub distances_cm: Vec<f64>,
}

impl Default for ActionsConfig {
    fn default() -> Self {
        Self {
            directions: 8,
            distances_cm: vec![23.0, 26.0, 29.0],
        }
    }
}

/// Learning rate α: `start` in the first episode, then after each episode
/// α ← max(α − `step`, `floor`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct AlphaConfig {
    /// α in the first episode, in [0, 1]. Default 0.85.
    pub start: f64,
    /// Decrement per episode, ≥ 0. Default 0.008.
    pub step: f64,
    /// Lowest value, in [0, start]. Default 0.6 (reached after 32 episodes).
    pub floor: f64,
}

impl Default for AlphaConfig {
    fn default() -> Self {
        Self {
            start: 0.85,
            step: 0.008,
            floor: 0.6,
        }
    }
}

/// Exploration probability ε: `start` in the first episode, then after each episode
/// ε ← max(ε − `step`, `floor`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct EpsilonConfig {
    /// ε in the first episode, in [0, 1]. Default 0.3.
    pub start: f64,
    /// Decrement per episode, ≥ 0. Default 0.02.
    pub step: f64,
    /// Lowest value, in [0, start]. Default 0.03 (reached after 14 episodes).
    pub floor: f64,
}

impl Default for EpsilonConfig {
    fn default() -> Self {
        Self {
            start: 0.3,
            step: 0.02,
            floor: 0.03,
        }
    }
}

/// Which reward model turns the beetle's reaction (d, e) into ρ.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum RewardKind {
    /// The reward FIS of docs/PAPER.md §6 (`fis`).
    Fuzzy,
    /// Experiment III's regular reward: +1 if d > `threshold_cm`, −1 if d < −`threshold_cm`, else 0.
    Simple,
}

/// The reward model's parameters.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RewardConfig {
    /// `fuzzy` or `simple`. Default `fuzzy`.
    pub model: RewardKind,
    /// The reward FIS (FCL; inputs `d`, `e` in cm, output `reward`), relative to the
    /// working directory. Used by `fuzzy`. Default `configs/fis/reward.fcl`.
    pub fis: PathBuf,
    /// Dead band of the `simple` reward, cm, ≥ 0. Default 1.
    pub threshold_cm: f64,
}

impl Default for RewardConfig {
    fn default() -> Self {
        Self {
            model: RewardKind::Fuzzy,
            fis: PathBuf::from("configs/fis/reward.fcl"),
            threshold_cm: 1.0,
        }
    }
}

/// Expertise bookkeeping (docs/PAPER.md §5 step 6, §8).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ExpertiseConfig {
    /// Threshold δ: a reward ρ > δ counts as positive (pst = ρ, cnt = 1), in [−1, 1).
    /// Default 0.1.
    pub delta: f64,
    /// The expertise FIS (FCL; inputs `avg`, `pst`, `cnt`, output `score`), relative to the
    /// working directory. Used by `fuzzy_expertise`. Default `configs/fis/expertise.fcl`.
    pub fis: PathBuf,
}

impl Default for ExpertiseConfig {
    fn default() -> Self {
        Self {
            delta: 0.1,
            fis: PathBuf::from("configs/fis/expertise.fcl"),
        }
    }
}

/// Which sharing strategy runs after each episode (formulas in docs/LEARNER.md).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SharingKind {
    /// No sharing (Experiment A).
    None,
    /// The paper's fuzzy expertise weighting, eqs. 15–23 (Experiment B).
    FuzzyExpertise,
    /// Plain average over the robots with experience in the field.
    Average,
    /// Weighted strategy sharing, expertness max(Σρ, 0).
    WssNormal,
    /// Weighted strategy sharing, expertness Σ|ρ|.
    WssAbsolute,
    /// Weighted strategy sharing, expertness Σρ⁺.
    WssPositive,
    /// Weighted strategy sharing, expertness Σ|ρ⁻|.
    WssNegative,
}

impl SharingKind {
    /// The name used in config files.
    pub fn name(self) -> &'static str {
        match self {
            SharingKind::None => "none",
            SharingKind::FuzzyExpertise => "fuzzy_expertise",
            SharingKind::Average => "average",
            SharingKind::WssNormal => "wss_normal",
            SharingKind::WssAbsolute => "wss_absolute",
            SharingKind::WssPositive => "wss_positive",
            SharingKind::WssNegative => "wss_negative",
        }
    }
}

/// Knowledge sharing.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SharingConfig {
    /// none | fuzzy_expertise | average | wss_normal | wss_absolute | wss_positive |
    /// wss_negative. Default `fuzzy_expertise`.
    pub strategy: SharingKind,
}

impl Default for SharingConfig {
    fn default() -> Self {
        Self {
            strategy: SharingKind::FuzzyExpertise,
        }
    }
}

impl LearnerConfig {
    /// Parses TOML; `origin` names the text in errors (a path, or `<string>`).
    ///
    /// Invalid TOML is a [`LearnError::ConfigParse`] with line and column. Valid TOML
    /// with unknown fields, mistyped values or unknown names is a
    /// [`LearnError::ConfigInvalid`] listing every such field and, with those fields
    /// taken at their defaults, every value [`LearnerConfig::validate`] would refuse, so
    /// one attempt shows every problem of the file.
    pub fn from_toml_str(text: &str, origin: &str) -> Result<Self, LearnError> {
        let first = match toml::from_str(text) {
            Ok(c) => return Ok(c),
            Err(e) => e,
        };
        let with_line = || LearnError::ConfigParse {
            origin: origin.to_string(),
            message: first.to_string(),
        };
        let Ok(table) = text.parse::<toml::Table>() else {
            return Err(with_line());
        };
        match Self::from_toml_table(table, origin) {
            // Keep the parser's line and column where the walk found nothing to add.
            Err(LearnError::ConfigParse { .. }) | Ok(_) => Err(with_line()),
            Err(e) => Err(e),
        }
    }

    /// [`LearnerConfig::from_toml_str`] for a table already parsed, e.g. the
    /// `[learner]` table of a larger file (prefix nothing: fields are named as in a
    /// learner file). Unknown fields, mistyped values, unknown names and invalid values
    /// are all listed in one [`LearnError::ConfigInvalid`].
    pub fn from_toml_table(mut table: toml::Table, origin: &str) -> Result<Self, LearnError> {
        let mut problems = Vec::new();
        check_tree(&mut table, &default_tree(), "", &mut problems);
        let config =
            Self::deserialize(toml::Value::Table(table)).map_err(|e| LearnError::ConfigParse {
                origin: origin.to_string(),
                message: e.message().to_string(),
            })?;
        if problems.is_empty() {
            return Ok(config);
        }
        if let Err(LearnError::ConfigInvalid { problems: more, .. }) = config.validate(origin) {
            problems.extend(more);
        }
        Err(LearnError::ConfigInvalid {
            origin: origin.to_string(),
            problems,
        })
    }

    /// Reads and parses a TOML file.
    pub fn from_toml_file(path: &Path) -> Result<Self, LearnError> {
        let text = std::fs::read_to_string(path).map_err(|source| LearnError::ConfigRead {
            path: path.to_path_buf(),
            source,
        })?;
        Self::from_toml_str(&text, &path.display().to_string())
    }

    /// This configuration as TOML (for `config.resolved.toml`).
    pub fn to_toml_string(&self) -> String {
        toml::to_string(self).expect("a LearnerConfig always serializes")
    }

    /// Checks every field and returns parameters that cannot be invalid, or every problem
    /// at once. `origin` names the config in the error.
    pub fn validate(&self, origin: &str) -> Result<LearnerParams, LearnError> {
        let mut problems = Vec::new();
        let mut bad = |field: &str, message: String| {
            problems.push(ConfigProblem {
                field: field.to_string(),
                message,
            })
        };
        if self.robots == 0 {
            bad("robots", "must be at least 1".into());
        }
        if self.fields == 0 {
            bad("fields", "must be at least 1".into());
        }
        if !(self.gamma.is_finite() && (0.0..=1.0).contains(&self.gamma)) {
            bad("gamma", format!("{} must lie in [0, 1]", self.gamma));
        }
        if !(self.min_separation_cm.is_finite() && self.min_separation_cm >= 0.0) {
            bad(
                "min_separation_cm",
                format!("{} must be finite and >= 0", self.min_separation_cm),
            );
        }
        if self.actions.directions == 0 {
            bad("actions.directions", "must be at least 1".into());
        }
        if self.actions.distances_cm.is_empty() {
            bad("actions.distances_cm", "needs at least one distance".into());
        }
        for (i, d) in self.actions.distances_cm.iter().enumerate() {
            if !(d.is_finite() && *d > 0.0) {
                bad(
                    &format!("actions.distances_cm[{i}]"),
                    format!("{d} must be finite and > 0"),
                );
            }
        }
        let mut schedule = |name: &str, start: f64, step: f64, floor: f64| {
            let ok_unit = |v: f64| v.is_finite() && (0.0..=1.0).contains(&v);
            if !ok_unit(start) {
                bad(
                    &format!("{name}.start"),
                    format!("{start} must lie in [0, 1]"),
                );
            }
            if !(step.is_finite() && step >= 0.0) {
                bad(
                    &format!("{name}.step"),
                    format!("{step} must be finite and >= 0"),
                );
            }
            if !ok_unit(floor) {
                bad(
                    &format!("{name}.floor"),
                    format!("{floor} must lie in [0, 1]"),
                );
            } else if ok_unit(start) && floor > start {
                bad(
                    &format!("{name}.floor"),
                    format!("{floor} must not exceed {name}.start = {start}"),
                );
            }
        };
        schedule("alpha", self.alpha.start, self.alpha.step, self.alpha.floor);
        schedule(
            "epsilon",
            self.epsilon.start,
            self.epsilon.step,
            self.epsilon.floor,
        );
        if !(self.reward.threshold_cm.is_finite() && self.reward.threshold_cm >= 0.0) {
            bad(
                "reward.threshold_cm",
                format!("{} must be finite and >= 0", self.reward.threshold_cm),
            );
        }
        if self.reward.model == RewardKind::Fuzzy && self.reward.fis.as_os_str().is_empty() {
            bad("reward.fis", "the fuzzy reward needs a FIS file".into());
        }
        if !(self.expertise.delta.is_finite() && (-1.0..1.0).contains(&self.expertise.delta)) {
            bad(
                "expertise.delta",
                format!("{} must lie in [-1, 1)", self.expertise.delta),
            );
        }
        if self.sharing.strategy == SharingKind::FuzzyExpertise
            && self.expertise.fis.as_os_str().is_empty()
        {
            bad(
                "expertise.fis",
                "sharing strategy fuzzy_expertise needs a FIS file".into(),
            );
        }
        let entries = self
            .robots
            .checked_mul(self.fields)
            .and_then(|v| v.checked_mul(self.state_encoding.states()))
            .and_then(|v| {
                v.checked_mul(
                    self.actions
                        .directions
                        .checked_mul(self.actions.distances_cm.len())?,
                )
            });
        match entries {
            Some(n) if n <= MAX_Q_ENTRIES => {}
            _ => bad(
                "robots",
                format!(
                    "robots × fields × states × actions exceeds {MAX_Q_ENTRIES} Q-table entries"
                ),
            ),
        }
        if !problems.is_empty() {
            return Err(LearnError::ConfigInvalid {
                origin: origin.to_string(),
                problems,
            });
        }
        let actions = ActionSet::new(self.actions.directions, self.actions.distances_cm.clone())
            .expect("checked above");
        Ok(LearnerParams {
            config: self.clone(),
            actions,
            alpha: Schedule::new_unchecked(self.alpha.start, self.alpha.step, self.alpha.floor),
            epsilon: Schedule::new_unchecked(
                self.epsilon.start,
                self.epsilon.step,
                self.epsilon.floor,
            ),
        })
    }
}

/// The defaults as a TOML tree: every known field with a value of its type.
fn default_tree() -> toml::Table {
    match toml::Value::try_from(LearnerConfig::default()) {
        Ok(toml::Value::Table(t)) => t,
        _ => unreachable!("a LearnerConfig serializes to a table"),
    }
}

/// Compares `user` with the defaults' tree `reference` and moves every unknown field,
/// mistyped value or unknown name out of `user` (so the rest can be read) into
/// `problems`. Integers are accepted where a float is expected, as serde does.
fn check_tree(
    user: &mut toml::Table,
    reference: &toml::Table,
    prefix: &str,
    problems: &mut Vec<ConfigProblem>,
) {
    let keys: Vec<String> = user.keys().cloned().collect();
    for key in keys {
        let path = format!("{prefix}{key}");
        let mut bad = |message: String| {
            problems.push(ConfigProblem {
                field: path.clone(),
                message,
            })
        };
        let Some(want) = reference.get(&key) else {
            let known: Vec<&str> = reference.keys().map(String::as_str).collect();
            bad(format!(
                "unknown field, expected one of {}",
                known.join(", ")
            ));
            user.remove(&key);
            continue;
        };
        let got = &mut user[&key];
        let ok = match (want, &mut *got) {
            (toml::Value::Table(w), toml::Value::Table(g)) => {
                check_tree(g, w, &format!("{path}."), problems);
                true
            }
            (toml::Value::Array(w), toml::Value::Array(g)) => {
                let mut ok = true;
                if let Some(w0) = w.first() {
                    for (i, v) in g.iter().enumerate() {
                        if !same_kind(w0, v) {
                            problems.push(ConfigProblem {
                                field: format!("{path}[{i}]"),
                                message: format!(
                                    "expected {}, found {}",
                                    with_article(w0),
                                    with_article(v)
                                ),
                            });
                            ok = false;
                        }
                    }
                }
                ok
            }
            (w, g) if !same_kind(w, g) => {
                bad(format!(
                    "expected {}, found {}",
                    with_article(w),
                    with_article(g)
                ));
                false
            }
            (toml::Value::Integer(_), toml::Value::Integer(i)) if *i < 0 => {
                bad(format!("{i} must be a non-negative integer"));
                false
            }
            (_, g) => match name_problem(&path, g) {
                Some(m) => {
                    bad(m);
                    false
                }
                None => true,
            },
        };
        if !ok {
            user.remove(&key);
        }
    }
}

/// "a string", "an integer", ... for messages.
fn with_article(v: &toml::Value) -> String {
    let kind = v.type_str();
    let article = if kind.starts_with(['a', 'i']) {
        "an"
    } else {
        "a"
    };
    format!("{article} {kind}")
}

fn same_kind(want: &toml::Value, got: &toml::Value) -> bool {
    use toml::Value::{Float, Integer};
    matches!((want, got), (Float(_), Integer(_))) || want.type_str() == got.type_str()
}

/// For the fields that take a name from a fixed list, serde's message when `v` is none.
fn name_problem(path: &str, v: &toml::Value) -> Option<String> {
    let v = v.clone();
    let err = match path {
        "state_encoding" => StateEncoding::deserialize(v).err(),
        "reward.model" => RewardKind::deserialize(v).err(),
        "sharing.strategy" => SharingKind::deserialize(v).err(),
        _ => None,
    };
    err.map(|e| e.message().to_string())
}

/// A validated [`LearnerConfig`]: every value is in range, the action set is built.
/// Obtain one from [`LearnerConfig::validate`].
#[derive(Debug, Clone, PartialEq)]
pub struct LearnerParams {
    config: LearnerConfig,
    actions: ActionSet,
    alpha: Schedule,
    epsilon: Schedule,
}

impl LearnerParams {
    /// The paper's parameters (Experiment B: 2 robots, 24 actions, fuzzy reward, fuzzy
    /// expertise sharing).
    pub fn paper() -> Self {
        LearnerConfig::default()
            .validate("<defaults>")
            .expect("defaults are valid")
    }

    /// The configuration these parameters came from.
    pub fn config(&self) -> &LearnerConfig {
        &self.config
    }
    /// Number of robots N.
    pub fn robots(&self) -> usize {
        self.config.robots
    }
    /// Number of fields L.
    pub fn fields(&self) -> usize {
        self.config.fields
    }
    /// The state encoding.
    pub fn state_encoding(&self) -> StateEncoding {
        self.config.state_encoding
    }
    /// Number of states per table.
    pub fn states(&self) -> usize {
        self.config.state_encoding.states()
    }
    /// The action set.
    pub fn action_set(&self) -> &ActionSet {
        &self.actions
    }
    /// Number of actions.
    pub fn actions(&self) -> usize {
        self.actions.len()
    }
    /// Discount factor γ.
    pub fn gamma(&self) -> f64 {
        self.config.gamma
    }
    /// Minimum distance between action points chosen in one iteration, cm.
    pub fn min_separation_cm(&self) -> f64 {
        self.config.min_separation_cm
    }
    /// Schedule of α.
    pub fn alpha(&self) -> Schedule {
        self.alpha
    }
    /// Schedule of ε.
    pub fn epsilon(&self) -> Schedule {
        self.epsilon
    }
    /// The reward model's kind.
    pub fn reward_kind(&self) -> RewardKind {
        self.config.reward.model
    }
    /// Path of the reward FIS (relative to the working directory).
    pub fn reward_fis(&self) -> &Path {
        &self.config.reward.fis
    }
    /// Dead band of the simple reward, cm.
    pub fn reward_threshold_cm(&self) -> f64 {
        self.config.reward.threshold_cm
    }
    /// δ of the expertise bookkeeping.
    pub fn delta(&self) -> f64 {
        self.config.expertise.delta
    }
    /// Path of the expertise FIS (relative to the working directory).
    pub fn expertise_fis(&self) -> &Path {
        &self.config.expertise.fis
    }
    /// The sharing strategy.
    pub fn sharing(&self) -> SharingKind {
        self.config.sharing.strategy
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn empty_file_gives_paper_defaults() {
        let c = LearnerConfig::from_toml_str("", "<t>").unwrap();
        assert_eq!(c, LearnerConfig::default());
        let p = c.validate("<t>").unwrap();
        assert_eq!(
            (p.robots(), p.fields(), p.states(), p.actions()),
            (2, 4, 64, 24)
        );
        assert_eq!(p.alpha().start(), 0.85);
        assert_eq!(p.epsilon().floor(), 0.03);
        assert_eq!(p.sharing(), SharingKind::FuzzyExpertise);
    }

    #[test]
    fn unknown_fields_are_rejected_with_their_name() {
        let e = LearnerConfig::from_toml_str("[alpha]\nstrat = 0.5\n", "x.toml").unwrap_err();
        let msg = e.to_string();
        assert!(msg.contains("x.toml") && msg.contains("strat"), "{msg}");
        let e = LearnerConfig::from_toml_str("robotz = 3\n", "x.toml").unwrap_err();
        assert!(e.to_string().contains("robotz"), "{e}");
    }

    #[test]
    fn every_problem_is_reported_at_once() {
        let text = r#"
            robots = 0
            gamma = 1.5
            [actions]
            distances_cm = [23.0, -1.0]
            [alpha]
            start = 0.5
            floor = 0.7
            [epsilon]
            step = -0.1
            [sharing]
            strategy = "wss_negative"
        "#;
        let c = LearnerConfig::from_toml_str(text, "bad.toml").unwrap();
        let LearnError::ConfigInvalid { origin, problems } = c.validate("bad.toml").unwrap_err()
        else {
            panic!("expected ConfigInvalid")
        };
        assert_eq!(origin, "bad.toml");
        let fields: Vec<&str> = problems.iter().map(|p| p.field.as_str()).collect();
        assert_eq!(
            fields,
            [
                "robots",
                "gamma",
                "actions.distances_cm[1]",
                "alpha.floor",
                "epsilon.step"
            ]
        );
    }

    #[test]
    fn every_bad_field_of_a_file_is_named_at_once() {
        // Two unknown fields, three mistyped values, an unknown name, and two values
        // validate refuses (robots = 0; alpha.floor 0.9 > alpha.start 0.85): all eight
        // in one error, with the file's name; mistyped fields are not reported twice.
        let text = r#"
            robots = 0
            robotz = 3
            gamma = "high"
            state_encoding = "absolute"
            [actions]
            distances_cm = [23.0, "far"]
            [alpha]
            floor = 0.9
            strat = 0.5
            [epsilon]
            step = true
        "#;
        let err = LearnerConfig::from_toml_str(text, "bad.toml").unwrap_err();
        let msg = err.to_string();
        let LearnError::ConfigInvalid { origin, problems } = err else {
            panic!("{msg}")
        };
        assert_eq!(origin, "bad.toml");
        let mut fields: Vec<&str> = problems.iter().map(|p| p.field.as_str()).collect();
        fields.sort_unstable();
        assert_eq!(
            fields,
            [
                "actions.distances_cm[1]",
                "alpha.floor",
                "alpha.strat",
                "epsilon.step",
                "gamma",
                "robots",
                "robotz",
                "state_encoding",
            ],
            "{msg}"
        );
        assert!(msg.contains("bad.toml"), "{msg}");
        assert!(msg.contains("robotz: unknown field"), "{msg}");
        assert!(
            msg.contains("alpha.strat: unknown field, expected one of floor, start, step"),
            "{msg}"
        );
        assert!(
            msg.contains("gamma: expected a float, found a string"),
            "{msg}"
        );
        assert!(msg.contains("absolute"), "{msg}");
        // Integers where floats are expected are fine, negative counts are not.
        assert!(LearnerConfig::from_toml_str("gamma = 1", "<t>").is_ok());
        let msg = LearnerConfig::from_toml_str("fields = -2", "f.toml")
            .unwrap_err()
            .to_string();
        assert!(
            msg.contains("f.toml") && msg.contains("fields: -2"),
            "{msg}"
        );
        // The same through a table parsed elsewhere (a preset's `[learner]`).
        let table: toml::Table = text.parse().unwrap();
        let Err(LearnError::ConfigInvalid {
            problems: again, ..
        }) = LearnerConfig::from_toml_table(table, "preset.toml")
        else {
            panic!("expected ConfigInvalid")
        };
        assert_eq!(again.len(), 8);
        let msg = LearnerConfig::from_toml_str("alpha = 3", "s.toml")
            .unwrap_err()
            .to_string();
        assert!(
            msg.contains("alpha: expected a table, found an integer"),
            "{msg}"
        );
        let ok: toml::Table = "robots = 3\n[alpha]\nstart = 0.9\n".parse().unwrap();
        let c = LearnerConfig::from_toml_table(ok, "<t>").unwrap();
        assert_eq!((c.robots, c.alpha.start, c.alpha.floor), (3, 0.9, 0.6));
        // Broken TOML keeps the parser's line and column.
        let msg = LearnerConfig::from_toml_str("robots = \n", "syntax.toml")
            .unwrap_err()
            .to_string();
        assert!(
            msg.contains("syntax.toml") && msg.contains("line 1"),
            "{msg}"
        );
    }

    #[test]
    fn kind_names_match_the_toml_spelling() {
        use SharingKind::*;
        for kind in [
            None,
            FuzzyExpertise,
            Average,
            WssNormal,
            WssAbsolute,
            WssPositive,
            WssNegative,
        ] {
            let text = format!("[sharing]\nstrategy = \"{}\"\n", kind.name());
            let c = LearnerConfig::from_toml_str(&text, "<t>").unwrap();
            assert_eq!(c.sharing.strategy, kind);
        }
        for enc in [StateEncoding::Paper, StateEncoding::Relative] {
            let text = format!("state_encoding = \"{}\"\n", enc.name());
            assert_eq!(
                LearnerConfig::from_toml_str(&text, "<t>")
                    .unwrap()
                    .state_encoding,
                enc
            );
        }
        let e =
            LearnerConfig::from_toml_str("[sharing]\nstrategy = \"wss\"\n", "p.toml").unwrap_err();
        assert!(
            e.to_string().contains("wss") && e.to_string().contains("p.toml"),
            "{e}"
        );
    }

    #[test]
    fn toml_round_trip() {
        let mut c = LearnerConfig {
            state_encoding: StateEncoding::Relative,
            ..Default::default()
        };
        c.actions.distances_cm = vec![26.0];
        c.sharing.strategy = SharingKind::WssPositive;
        c.reward.model = RewardKind::Simple;
        let back = LearnerConfig::from_toml_str(&c.to_toml_string(), "<t>").unwrap();
        assert_eq!(back, c);
        let p = back.validate("<t>").unwrap();
        assert_eq!((p.states(), p.actions()), (8, 8));
    }
}
