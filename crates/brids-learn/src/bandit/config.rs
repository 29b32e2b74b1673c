//! The bandit learner's configuration (`[bandit]` of a preset): [`BanditConfig`] as
//! written in TOML, validated into [`BanditParams`], which cannot hold an invalid value.
//! Every default is the `B+` preset's value; docs/LEARNER.md ("A learner beyond the
//! paper") explains each ingredient and its ablation.

use crate::error::{ConfigProblem, LearnError};
use serde::{Deserialize, Serialize};

/// How an iteration's progress is credited to the robots.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Credit {
    /// The robot the beetle approached most (largest e of eq. 3, if > 0) gets d; the
    /// others get 0. With no robot approached, every robot gets d.
    Followed,
    /// Every robot gets d (the team's progress).
    Team,
}

/// How the learner explores.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Exploration {
    /// Thompson sampling from each action's Gaussian posterior of the mean reward.
    Thompson,
    /// The posterior mean, with a uniformly random allowed action with probability
    /// `epsilon`.
    Greedy,
}

/// `[bandit]`: every field optional; unknown fields are rejected.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct BanditConfig {
    /// Body-frame states: sectors of the sub-goal's bearing relative to the beetle's
    /// heading, sector 0 centred straight ahead. Even, 2..=64. Default 8.
    pub bearing_sectors: usize,
    /// One table for every field (true) or one per field (false). Default true.
    pub share_fields: bool,
    /// One table pooled over all robots (true) or one per robot (false). Default true.
    pub pool_robots: bool,
    /// Two roles: robot 0 leads (its table, `credit`), the other robots help (one table
    /// pooled over them, credited with the team's progress d). Overrides `pool_robots`
    /// for robots ≥ 1. Default false.
    pub helper_role: bool,
    /// Left–right mirror symmetry: every sample also updates the mirrored state and
    /// action. Default true.
    pub mirror: bool,
    /// Weight of a neighbouring action's samples (adjacent direction at the same
    /// distance, adjacent distance in the same direction) in an action's estimate, in
    /// [0, 1]. 0 = no generalisation. Default 0.3.
    pub neighbour_weight: f64,
    /// How the learner explores. Default `thompson`.
    pub exploration: Exploration,
    /// Exploration probability with `exploration = "greedy"`, in [0, 1]. Default 0.1.
    pub epsilon: f64,
    /// How progress is credited. Default `followed`.
    pub credit: Credit,
    /// Prior mean of an action's reward, cm per iteration (optimism > 0). Default 2.
    pub prior_mean_cm: f64,
    /// Weight of the prior, in samples, > 0. Default 1.
    pub prior_count: f64,
    /// Standard deviation of one reward sample, cm, > 0 (the posterior's width is
    /// noise / √(count + prior_count)). Default 1.
    pub noise_cm: f64,
    /// Subtracted from the credited reward when the beetle entered a restricted zone or
    /// left the platform in the iteration, cm, ≥ 0. Default 20.
    pub end_penalty_cm: f64,
    /// Whether robots ≥ 1 may choose Hold ([`brids_env::Choice::Hold`]: stay still,
    /// pump off); robot 0 always acts. Default `off` (and then left out of saved
    /// configurations).
    #[serde(skip_serializing_if = "HoldMode::is_off")]
    pub hold: HoldMode,
    /// What the bandit learns per action: `table` (the mean reward per bearing sector ×
    /// point, B+) or `response` (the beetle's body-frame displacement per point, scored
    /// for the exact state; `B+model`). Default `table` (and then left out of saved
    /// configurations).
    #[serde(skip_serializing_if = "ValueModel::is_table")]
    pub model: ValueModel,
    /// With `hold = "episode"`: what an episode's mode is judged by, `success` (Beta
    /// posterior of the success rate, B+hold) or `progress` (Gaussian posterior of the
    /// episode's summed team progress, cm; `B+model`). Default `success` (and then left
    /// out of saved configurations).
    #[serde(skip_serializing_if = "HoldSignal::is_success")]
    pub hold_signal: HoldSignal,
    /// With `hold_signal = "progress"`: the parsimony prior, cm of episode progress. The
    /// second robot must earn its place: acting is chosen only when its posterior draw
    /// beats holding's by this much (0 = no prior), ≥ 0. Default 0 (and then left out of
    /// saved configurations).
    #[serde(skip_serializing_if = "is_zero")]
    pub act_margin_cm: f64,
    /// Where a holding robot waits: `stand` (where it is, B+hold and B+model) or `park`
    /// (it drives, pump off, to a spot out of the beetle's way,
    /// [`brids_env::Arena::parking_point`]; `B+park`). Read by the world the lab builds,
    /// not by the learner. Needs `hold` on. Default `stand` (and then left out of saved
    /// configurations).
    #[serde(skip_serializing_if = "HoldPlace::is_stand")]
    pub hold_place: HoldPlace,
}

/// Where a holding robot waits (docs/LEARNER.md, "Parking the holder").
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum HoldPlace {
    /// Where it stands: no travel (the arena still holds it as an obstacle).
    #[default]
    Stand,
    /// At its parking spot ([`brids_env::Arena::parking_point`] with the default
    /// [`brids_env::ParkRules`]): it travels there, pump off, and waits.
    Park,
}

impl HoldPlace {
    /// True for [`HoldPlace::Stand`].
    pub fn is_stand(&self) -> bool {
        *self == HoldPlace::Stand
    }

    /// The worlds' form: `None` stand, `Some(rules)` park.
    pub fn park_rules(&self) -> Option<brids_env::ParkRules> {
        match self {
            HoldPlace::Stand => None,
            HoldPlace::Park => Some(brids_env::ParkRules::default()),
        }
    }
}

fn is_zero(v: &f64) -> bool {
    *v == 0.0
}

/// What `hold = "episode"` judges a mode by (docs/LEARNER.md, "The response model").
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum HoldSignal {
    /// Whether the episode succeeded.
    #[default]
    Success,
    /// The team's summed progress toward its sub-goals over the episode, cm, less
    /// `end_penalty_cm` on a restricted-zone or off-platform end
    /// ([`super::episode_mode`]).
    Progress,
}

impl HoldSignal {
    /// True for [`HoldSignal::Success`].
    pub fn is_success(&self) -> bool {
        *self == HoldSignal::Success
    }
}

/// What the bandit learns per action point (docs/LEARNER.md, "The response model").
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ValueModel {
    /// A mean reward per (bearing sector, point) cell.
    #[default]
    Table,
    /// The beetle's displacement per point in its body frame, whatever the sub-goal;
    /// each point is scored by its predicted progress from the exact pose
    /// ([`super::response`]). `bearing_sectors` is unused.
    Response,
}

impl ValueModel {
    /// True for [`ValueModel::Table`].
    pub fn is_table(&self) -> bool {
        *self == ValueModel::Table
    }
}

/// How the bandit decides on Hold (docs/LEARNER.md, "The Hold action").
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum HoldMode {
    /// No Hold: every robot gets an action point every iteration (B+).
    #[default]
    Off,
    /// Every iteration, Hold is one more arm of robots ≥ 1, its posterior read over all
    /// states, credited with the team's progress d.
    Iteration,
    /// Once per episode: robots ≥ 1 hold for the whole episode or act in all of it,
    /// chosen by Thompson sampling over the two modes' episode success rates.
    Episode,
    /// Robots ≥ 1 hold in every episode: not a learner's choice but the reference that
    /// bounds what choosing Hold can add (docs/LEARNER.md, "The response model").
    Always,
}

impl HoldMode {
    /// True for [`HoldMode::Off`].
    pub fn is_off(&self) -> bool {
        *self == HoldMode::Off
    }
}

impl Default for BanditConfig {
    fn default() -> Self {
        Self {
            bearing_sectors: 8,
            share_fields: true,
            pool_robots: true,
            helper_role: false,
            mirror: true,
            neighbour_weight: 0.3,
            exploration: Exploration::Thompson,
            epsilon: 0.1,
            credit: Credit::Followed,
            prior_mean_cm: 2.0,
            prior_count: 1.0,
            noise_cm: 1.0,
            end_penalty_cm: 20.0,
            hold: HoldMode::Off,
            model: ValueModel::Table,
            hold_signal: HoldSignal::Success,
            act_margin_cm: 0.0,
            hold_place: HoldPlace::Stand,
        }
    }
}

/// Validated [`BanditConfig`].
#[derive(Debug, Clone, PartialEq)]
pub struct BanditParams(BanditConfig);

impl std::ops::Deref for BanditParams {
    type Target = BanditConfig;
    fn deref(&self) -> &BanditConfig {
        &self.0
    }
}

impl BanditConfig {
    /// Every problem of the values, each naming its field.
    pub fn problems(&self) -> Vec<ConfigProblem> {
        let mut p = Vec::new();
        let mut bad = |field: &str, message: String| {
            p.push(ConfigProblem {
                field: field.to_string(),
                message,
            })
        };
        let s = self.bearing_sectors;
        if !(2..=64).contains(&s) || s % 2 != 0 {
            bad("bearing_sectors", format!("{s} must be even and in 2..=64"));
        }
        for (field, v) in [
            ("neighbour_weight", self.neighbour_weight),
            ("epsilon", self.epsilon),
        ] {
            if !(v.is_finite() && (0.0..=1.0).contains(&v)) {
                bad(field, format!("{v} must lie in [0, 1]"));
            }
        }
        for (field, v) in [
            ("prior_count", self.prior_count),
            ("noise_cm", self.noise_cm),
        ] {
            if !(v.is_finite() && v > 0.0) {
                bad(field, format!("{v} must be finite and > 0"));
            }
        }
        if !(self.end_penalty_cm.is_finite() && self.end_penalty_cm >= 0.0) {
            bad(
                "end_penalty_cm",
                format!("{} must be finite and ≥ 0", self.end_penalty_cm),
            );
        }
        if !self.prior_mean_cm.is_finite() {
            bad("prior_mean_cm", "must be finite".to_string());
        }
        if !(self.act_margin_cm.is_finite() && self.act_margin_cm >= 0.0) {
            bad(
                "act_margin_cm",
                format!("{} must be finite and ≥ 0", self.act_margin_cm),
            );
        }
        if self.act_margin_cm != 0.0 && self.hold_signal != HoldSignal::Progress {
            bad(
                "act_margin_cm",
                "needs hold_signal = \"progress\"".to_string(),
            );
        }
        if self.hold_place == HoldPlace::Park && self.hold.is_off() {
            bad("hold_place", "`park` needs hold on".to_string());
        }
        if self.model == ValueModel::Response && self.hold == HoldMode::Iteration {
            bad(
                "hold",
                "`iteration` needs model = \"table\" (the response model has no Hold arm)"
                    .to_string(),
            );
        }
        p
    }

    /// Validates; `origin` names the file in the error, which lists every problem.
    pub fn validate(self, origin: &str) -> Result<BanditParams, LearnError> {
        let problems = self.problems();
        if problems.is_empty() {
            Ok(BanditParams(self))
        } else {
            Err(LearnError::ConfigInvalid {
                origin: origin.to_string(),
                problems,
            })
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_validate_and_every_bad_field_is_named() {
        assert!(BanditConfig::default().validate("x").is_ok());
        let bad = BanditConfig {
            bearing_sectors: 7,
            neighbour_weight: 1.5,
            noise_cm: 0.0,
            end_penalty_cm: -1.0,
            prior_mean_cm: f64::NAN,
            ..BanditConfig::default()
        };
        let fields: Vec<String> = bad.problems().into_iter().map(|p| p.field).collect();
        assert_eq!(
            fields,
            [
                "bearing_sectors",
                "neighbour_weight",
                "noise_cm",
                "end_penalty_cm",
                "prior_mean_cm"
            ]
        );
    }

    #[test]
    fn the_response_model_fields_are_checked_by_name() {
        let bad = BanditConfig {
            act_margin_cm: -1.0,
            model: ValueModel::Response,
            hold: HoldMode::Iteration,
            ..BanditConfig::default()
        };
        let problems = bad.problems();
        let fields: Vec<&str> = problems.iter().map(|p| p.field.as_str()).collect();
        // −1 is out of range, and a margin needs the progress signal; the response
        // model has no per-iteration Hold arm.
        assert_eq!(fields, ["act_margin_cm", "act_margin_cm", "hold"]);
        let ok = BanditConfig {
            model: ValueModel::Response,
            hold: HoldMode::Episode,
            hold_signal: HoldSignal::Progress,
            act_margin_cm: 10.0,
            ..BanditConfig::default()
        };
        assert!(ok.problems().is_empty());
        let c: BanditConfig =
            toml::from_str("model = \"response\"\nhold_signal = \"progress\"\nhold = \"always\"")
                .unwrap();
        assert_eq!(
            (c.model, c.hold_signal, c.hold),
            (ValueModel::Response, HoldSignal::Progress, HoldMode::Always)
        );
        assert!(toml::from_str::<BanditConfig>("model = \"tables\"").is_err());
    }

    #[test]
    fn park_needs_hold_and_stand_is_left_out_of_saved_configs() {
        let c: BanditConfig = toml::from_str("hold_place = \"park\"").unwrap();
        let fields: Vec<String> = c.problems().into_iter().map(|p| p.field).collect();
        assert_eq!(fields, ["hold_place"]);
        let ok = BanditConfig {
            hold: HoldMode::Episode,
            hold_place: HoldPlace::Park,
            ..BanditConfig::default()
        };
        assert!(ok.problems().is_empty());
        assert!(ok.hold_place.park_rules().is_some());
        let saved = serde_json::to_string(&BanditConfig::default()).unwrap();
        assert!(!saved.contains("hold_place"), "{saved}");
        assert!(toml::from_str::<BanditConfig>("hold_place = \"corner\"").is_err());
    }

    #[test]
    fn toml_names_and_unknown_fields() {
        let c: BanditConfig =
            toml::from_str("credit = \"team\"\nexploration = \"greedy\"\nmirror = false").unwrap();
        assert_eq!(c.credit, Credit::Team);
        assert_eq!(c.exploration, Exploration::Greedy);
        assert!(!c.mirror && c.pool_robots);
        assert!(toml::from_str::<BanditConfig>("mirrors = true").is_err());
    }
}
