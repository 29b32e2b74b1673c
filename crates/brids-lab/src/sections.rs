//! The `[sim]` and `[operator]` sections of a preset, mapped onto the simulator's
//! parameters (brids-sim) and the scripted operator (brids-env).

use crate::preset::resolve_path;
use brids_env::OperatorPolicy;
use brids_sim::SimConfig;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// `[sim]`: the arena file and the simulator's parameters.
///
/// The parameters come from brids-sim's `SimConfig` (sections `robot`, `timing`,
/// `episode`, `beetle`; docs/MODEL.md documents every field): first the defaults, then
/// the optional `params` file, then the inline `[sim.robot]`, `[sim.timing]`,
/// `[sim.episode]` and `[sim.beetle]` tables field by field (so `--set
/// sim.beetle.follow_speed_cm_s=2.5` changes one value). A resolved preset has every
/// value written inline and no `params`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SimSection {
    /// Arena TOML file; a relative path is found by the file lookup (the working
    /// directory, its `configs/`, the user's config directory, the built-in copy:
    /// docs/EXPERIMENTS.md). Default `configs/arena_v1.toml`.
    #[serde(default = "default_arena")]
    pub arena: PathBuf,
    /// Optional simulator TOML file (`[robot]`, `[timing]`, `[episode]`, `[beetle]`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub params: Option<PathBuf>,
    /// `[sim.robot]`: e-puck kinematics and travel planner.
    #[serde(default)]
    pub robot: toml::Table,
    /// `[sim.timing]`: spray time, control period, beetle step.
    #[serde(default)]
    pub timing: toml::Table,
    /// `[sim.episode]`: episode-end rules and action-point rules.
    #[serde(default)]
    pub episode: toml::Table,
    /// `[sim.beetle]`: the beetle model and the distribution of individual traits.
    #[serde(default)]
    pub beetle: toml::Table,
}

fn default_arena() -> PathBuf {
    PathBuf::from("configs/arena_v1.toml")
}

fn merge(base: &mut toml::Table, over: &toml::Table) {
    for (k, v) in over {
        match (base.get_mut(k), v) {
            (Some(toml::Value::Table(b)), toml::Value::Table(o)) => merge(b, o),
            _ => {
                base.insert(k.clone(), v.clone());
            }
        }
    }
}

impl SimSection {
    /// Resolves paths, merges defaults, `params` file and inline tables into a
    /// `SimConfig`, and writes every value back inline (dropping `params`). Problems are
    /// returned as `sim.field: message` lines.
    pub fn resolve(&mut self, root: &Path) -> Result<SimConfig, Vec<String>> {
        let arena = resolve_path(&self.arena, root).map(|a| self.arena = a);
        let mut tree = toml::Table::new();
        if let Some(p) = &self.params {
            let p = resolve_path(p, root).map_err(|e| vec![format!("sim.params: {e}")])?;
            let text = crate::limits::read_text(&p, crate::limits::MAX_FILE_BYTES)
                .map_err(|e| vec![format!("sim.params: cannot read {}: {e}", p.display())])?;
            tree = text
                .parse()
                .map_err(|e| vec![format!("sim.params: {}: {e}", p.display())])?;
        }
        for (name, t) in [
            ("robot", &self.robot),
            ("timing", &self.timing),
            ("episode", &self.episode),
            ("beetle", &self.beetle),
        ] {
            let mut sec = toml::Table::new();
            sec.insert(name.to_string(), toml::Value::Table(t.clone()));
            merge(&mut tree, &sec);
        }
        let cfg = SimConfig::deserialize(toml::Value::Table(tree))
            .map_err(|e| vec![format!("sim: {}", e.message())])?;
        let mut problems: Vec<String> = arena
            .err()
            .map(|e| format!("sim.arena: {e}"))
            .into_iter()
            .collect();
        if let Err(e) = cfg.clone().validate("[sim]") {
            match e {
                brids_sim::SimError::Env(brids_env::EnvError::Invalid { problems: p, .. }) => {
                    problems.extend(p.into_iter().map(|x| format!("sim.{x}")))
                }
                other => problems.push(format!("sim: {other}")),
            }
        }
        if !problems.is_empty() {
            return Err(problems);
        }
        let full = toml::Value::try_from(&cfg).map_err(|e| vec![format!("sim: {e}")])?;
        let get = |k: &str| {
            full.get(k)
                .and_then(|v| v.as_table())
                .cloned()
                .unwrap_or_default()
        };
        self.robot = get("robot");
        self.timing = get("timing");
        self.episode = get("episode");
        self.beetle = get("beetle");
        self.params = None;
        Ok(cfg)
    }
}

/// `[operator]`: the scripted operator of Experiment I (docs/PAPER.md §13; brids-env's
/// `OperatorPolicy`). Robots after the first choose at random, kept
/// `learner.min_separation_cm` apart (the one place the separation is set).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct OperatorSection {
    /// Distance of the operator's action point from the beetle, cm. Default 26.
    pub distance_cm: f64,
    /// Standard deviation of the operator's error reading the beetle's heading, degrees.
    /// Default 15.
    pub heading_noise_deg: f64,
    /// Half width of the "straight ahead" cone around the heading read, degrees.
    /// Default 22.5.
    pub straight_half_angle_deg: f64,
    /// How far to the sub-goal's side the operator goes otherwise, degrees. Default 45.
    pub side_angle_deg: f64,
}

impl Default for OperatorSection {
    fn default() -> Self {
        let p = OperatorPolicy::default();
        OperatorSection {
            distance_cm: p.distance_cm,
            heading_noise_deg: p.heading_noise_deg,
            straight_half_angle_deg: p.straight_half_angle_deg,
            side_angle_deg: p.side_angle_deg,
        }
    }
}

impl OperatorSection {
    /// The simulator's policy with these values.
    pub fn policy(&self) -> OperatorPolicy {
        OperatorPolicy {
            distance_cm: self.distance_cm,
            heading_noise_deg: self.heading_noise_deg,
            straight_half_angle_deg: self.straight_half_angle_deg,
            side_angle_deg: self.side_angle_deg,
        }
    }

    /// Every problem, as `operator.field: message`.
    pub fn problems(&self) -> Vec<String> {
        let mut p = Vec::new();
        for (name, v, positive) in [
            ("distance_cm", self.distance_cm, true),
            ("heading_noise_deg", self.heading_noise_deg, false),
            (
                "straight_half_angle_deg",
                self.straight_half_angle_deg,
                false,
            ),
            ("side_angle_deg", self.side_angle_deg, false),
        ] {
            let ok = v.is_finite() && if positive { v > 0.0 } else { v >= 0.0 };
            if !ok {
                p.push(format!(
                    "operator.{name}: {v} must be finite and {}",
                    if positive { "> 0" } else { ">= 0" }
                ));
            }
        }
        p
    }
}
