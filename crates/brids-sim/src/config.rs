//! Simulator parameters: robots (docs/PAPER.md §11), timing (docs/PAPER.md §5), episode-end
//! rules (docs/PAPER.md §9) and the beetle model (docs/PAPER.md §12), read from TOML and
//! validated into [`SimParams`].

use crate::SimError;
use crate::beetle::{BeetleConfig, BeetleParams};
use brids_env::EnvError;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// The e-puck robots and their travel planner (docs/PAPER.md §11, §5 step 3).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RobotConfig {
    /// Body radius, cm (3.7, e-puck).
    pub body_radius_cm: f64,
    /// Distance between the wheels, cm (5.3, e-puck).
    pub wheel_base_cm: f64,
    /// Wheel speed limit, cm/s (12.8: 1000 steps/s, 1000 steps ≈ 12.8 cm).
    pub max_wheel_speed_cm_s: f64,
    /// Cruise speed while travelling, cm/s (8).
    pub cruise_speed_cm_s: f64,
    /// Per-wheel speed noise, fraction (0.05: each wheel's speed × (1 + N(0, 0.05²)) each
    /// control step; 0 turns it off).
    pub wheel_noise_frac: f64,
    /// Gain of the heading controller ω = gain · heading error, 1/s (4).
    pub turn_gain_per_s: f64,
    /// Heading error beyond which the robot turns on the spot before driving, degrees (60).
    pub turn_in_place_deg: f64,
    /// Distance over which the robot slows down before its action point, cm (4).
    pub slow_radius_cm: f64,
    /// The robot has arrived when its centre is this close to its action point, cm (1).
    pub arrive_tolerance_cm: f64,
    /// The pump is aimed when the beetle is within this angle of the robot's heading,
    /// degrees (5; the jet is ±15°).
    pub aim_tolerance_deg: f64,
    /// Least centre distance to every beetle kept while travelling, cm (20;
    /// docs/PAPER.md §5).
    pub beetle_clearance_cm: f64,
    /// A travelling robot whose action point has come within `beetle_clearance_cm` of
    /// the moving beetle stops when it is this close to the beetle, cm (12).
    pub stop_near_beetle_cm: f64,
    /// Gap kept between two robots' bodies while travelling, cm (2).
    pub robot_gap_cm: f64,
    /// Gap kept between a robot's body and walls, and its centre and restricted zones,
    /// cm (0.5).
    pub wall_margin_cm: f64,
    /// Robot–beetle centre distance below which they touch and the beetle is shocked, cm
    /// (6.5, docs/PAPER.md §11).
    pub contact_distance_cm: f64,
    /// Travel gives up after this long and the pumps start wherever the robots are, s (20).
    pub max_travel_s: f64,
    /// Whether robots turn on the spot during the spray to keep the beetle in their jet
    /// (true: the paper's robots blow "towards the bio-insect").
    pub track_during_spray: bool,
    /// During the spray a robot backs away (still aimed) from a beetle that comes closer
    /// than this, cm (12; the paper's robots "move around a related bio-insect at a
    /// restricted distance range"; 0 turns it off) [reconstruction].
    pub spray_keep_distance_cm: f64,
    /// Whether robots may drive backwards (true; e-pucks are symmetric).
    pub allow_reverse: bool,
}

impl Default for RobotConfig {
    fn default() -> Self {
        Self {
            body_radius_cm: 3.7,
            wheel_base_cm: 5.3,
            max_wheel_speed_cm_s: 12.8,
            cruise_speed_cm_s: 8.0,
            wheel_noise_frac: 0.05,
            turn_gain_per_s: 4.0,
            turn_in_place_deg: 60.0,
            slow_radius_cm: 4.0,
            arrive_tolerance_cm: 1.0,
            aim_tolerance_deg: 5.0,
            beetle_clearance_cm: 20.0,
            stop_near_beetle_cm: 12.0,
            robot_gap_cm: 2.0,
            wall_margin_cm: 0.5,
            contact_distance_cm: 6.5,
            max_travel_s: 20.0,
            track_during_spray: true,
            spray_keep_distance_cm: 12.0,
            allow_reverse: true,
        }
    }
}

/// The iteration timeline (docs/PAPER.md §5).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TimingConfig {
    /// Pumps on from t_s to t_e, s (8).
    pub spray_s: f64,
    /// Robot control period: how often the host reads the camera and commands the wheels,
    /// s (0.125, 8 Hz; docs/PAPER.md §11 started at 0.05. Success rates move by up to 4
    /// points, no comparison between experiments changes, and the simulation costs
    /// 1.7× less: docs/MODEL.md, "Control period").
    pub control_period_s: f64,
    /// Beetle integration step, s (0.5; a whole multiple of the control period).
    pub beetle_dt_s: f64,
}

impl Default for TimingConfig {
    fn default() -> Self {
        Self {
            spray_s: 8.0,
            control_period_s: 0.125,
            beetle_dt_s: 0.5,
        }
    }
}

/// Episode-end rules (docs/PAPER.md §9) and action-point rules (docs/PAPER.md §4).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct EpisodeConfig {
    /// Iteration cap (70).
    pub max_iterations: u32,
    /// Episode time cap, s (900).
    pub max_time_s: f64,
    /// The beetle is exhausted after this many consecutive iterations... (10)
    pub exhausted_iterations: u32,
    /// ...in each of which it moved no more than this, cm (3).
    pub exhausted_displacement_cm: f64,
    /// An action point must be at least this far from every wall, cm (6).
    pub action_wall_clearance_cm: f64,
    /// Whether an action point must also be in sight of the beetle: the segment from the
    /// beetle to the point crosses no wall (true; beyond the paper, docs/PAPER.md §4, whose
    /// rule lists platform, walls and restricted zones only: a robot behind a wall cannot
    /// blow odor at the beetle, and walls block odor in this model).
    pub action_line_of_sight: bool,
}

impl Default for EpisodeConfig {
    fn default() -> Self {
        Self {
            max_iterations: 70,
            max_time_s: 900.0,
            exhausted_iterations: 10,
            exhausted_displacement_cm: 3.0,
            action_wall_clearance_cm: 6.0,
            action_line_of_sight: true,
        }
    }
}

/// A simulator config as written in TOML (`configs/sim.toml`; every section and field is
/// optional and defaults to the values documented on each field).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SimConfig {
    /// Robots and travel planner.
    pub robot: RobotConfig,
    /// Timeline.
    pub timing: TimingConfig,
    /// Episode end and action rules.
    pub episode: EpisodeConfig,
    /// The beetle model.
    pub beetle: BeetleConfig,
}

/// Validated simulator parameters; read values through `Deref` to [`SimConfig`].
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SimParams {
    config: SimConfig,
    beetle: BeetleParams,
    ticks_per_beetle_step: u32,
}

impl Default for SimParams {
    fn default() -> Self {
        SimConfig::default()
            .validate("<defaults>")
            .expect("defaults are valid (tested)")
    }
}

impl std::ops::Deref for SimParams {
    type Target = SimConfig;
    fn deref(&self) -> &SimConfig {
        &self.config
    }
}

impl SimParams {
    /// The validated beetle parameters.
    pub fn beetle(&self) -> &BeetleParams {
        &self.beetle
    }

    /// The values.
    pub fn config(&self) -> &SimConfig {
        &self.config
    }

    /// Control steps per beetle step.
    pub fn ticks_per_beetle_step(&self) -> u32 {
        self.ticks_per_beetle_step
    }

    /// Reads a simulator TOML file (sections `[robot]`, `[timing]`, `[episode]`,
    /// `[beetle]`, all optional) and validates it.
    pub fn from_toml_file(path: impl AsRef<Path>) -> Result<SimParams, SimError> {
        let path = path.as_ref();
        let text = read(path)?;
        Self::from_toml_str(&text, &path.display().to_string())
    }

    /// Parses and validates simulator TOML text; `origin` names it in messages.
    pub fn from_toml_str(text: &str, origin: &str) -> Result<SimParams, SimError> {
        let cfg: SimConfig = toml::from_str(text).map_err(|e| {
            SimError::Env(EnvError::Parse {
                origin: origin.to_string(),
                message: e.to_string(),
            })
        })?;
        cfg.validate(origin)
    }

    /// Reads a simulator file and a separate beetle file (`configs/beetle.toml`: the
    /// `[beetle]` fields at top level); the beetle file replaces the `[beetle]` section.
    pub fn from_toml_files(
        sim: impl AsRef<Path>,
        beetle: impl AsRef<Path>,
    ) -> Result<SimParams, SimError> {
        let (sim, beetle) = (sim.as_ref(), beetle.as_ref());
        let mut cfg: SimConfig = toml::from_str(&read(sim)?).map_err(|e| {
            SimError::Env(EnvError::Parse {
                origin: sim.display().to_string(),
                message: e.to_string(),
            })
        })?;
        cfg.beetle = toml::from_str(&read(beetle)?).map_err(|e| {
            SimError::Env(EnvError::Parse {
                origin: beetle.display().to_string(),
                message: e.to_string(),
            })
        })?;
        cfg.validate(&format!("{} + {}", sim.display(), beetle.display()))
    }
}

fn read(path: &Path) -> Result<String, SimError> {
    std::fs::read_to_string(path).map_err(|source| {
        SimError::Env(EnvError::Io {
            path: path.to_path_buf(),
            source,
        })
    })
}

impl SimConfig {
    /// Checks every field and builds [`SimParams`]; all problems are reported at once.
    pub fn validate(&self, origin: &str) -> Result<SimParams, SimError> {
        let mut problems = Vec::new();
        let r = &self.robot;
        for (name, v) in [
            ("body_radius_cm", r.body_radius_cm),
            ("wheel_base_cm", r.wheel_base_cm),
            ("max_wheel_speed_cm_s", r.max_wheel_speed_cm_s),
            ("cruise_speed_cm_s", r.cruise_speed_cm_s),
            ("turn_gain_per_s", r.turn_gain_per_s),
            ("turn_in_place_deg", r.turn_in_place_deg),
            ("slow_radius_cm", r.slow_radius_cm),
            ("arrive_tolerance_cm", r.arrive_tolerance_cm),
            ("aim_tolerance_deg", r.aim_tolerance_deg),
            ("contact_distance_cm", r.contact_distance_cm),
            ("max_travel_s", r.max_travel_s),
        ] {
            if !(v.is_finite() && v > 0.0) {
                problems.push(format!("robot.{name}: must be finite and > 0 (got {v})"));
            }
        }
        for (name, v) in [
            ("wheel_noise_frac", r.wheel_noise_frac),
            ("beetle_clearance_cm", r.beetle_clearance_cm),
            ("stop_near_beetle_cm", r.stop_near_beetle_cm),
            ("robot_gap_cm", r.robot_gap_cm),
            ("wall_margin_cm", r.wall_margin_cm),
            ("spray_keep_distance_cm", r.spray_keep_distance_cm),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                problems.push(format!("robot.{name}: must be finite and ≥ 0 (got {v})"));
            }
        }
        if r.cruise_speed_cm_s > r.max_wheel_speed_cm_s {
            problems.push(format!(
                "robot.cruise_speed_cm_s: {} exceeds max_wheel_speed_cm_s {}",
                r.cruise_speed_cm_s, r.max_wheel_speed_cm_s
            ));
        }
        if r.wheel_noise_frac > 0.5 {
            problems.push(format!(
                "robot.wheel_noise_frac: {} is beyond the sensible 0..0.5",
                r.wheel_noise_frac
            ));
        }
        let t = &self.timing;
        let mut ticks = 0;
        for (name, v) in [
            ("spray_s", t.spray_s),
            ("control_period_s", t.control_period_s),
            ("beetle_dt_s", t.beetle_dt_s),
        ] {
            if !(v.is_finite() && v > 0.0) {
                problems.push(format!("timing.{name}: must be finite and > 0 (got {v})"));
            }
        }
        if t.control_period_s > 0.0 && t.beetle_dt_s > 0.0 {
            let ratio = t.beetle_dt_s / t.control_period_s;
            if (ratio - ratio.round()).abs() > 1e-6 || ratio.round() < 1.0 {
                problems.push(format!(
                    "timing.beetle_dt_s: {} must be a whole multiple of control_period_s {}",
                    t.beetle_dt_s, t.control_period_s
                ));
            } else {
                ticks = ratio.round() as u32;
            }
        }
        let e = &self.episode;
        if e.max_iterations == 0 {
            problems.push("episode.max_iterations: must be ≥ 1".into());
        }
        if e.exhausted_iterations == 0 {
            problems.push("episode.exhausted_iterations: must be ≥ 1".into());
        }
        for (name, v) in [
            ("max_time_s", e.max_time_s),
            ("exhausted_displacement_cm", e.exhausted_displacement_cm),
        ] {
            if !(v.is_finite() && v > 0.0) {
                problems.push(format!("episode.{name}: must be finite and > 0 (got {v})"));
            }
        }
        for (name, v) in [("action_wall_clearance_cm", e.action_wall_clearance_cm)] {
            if !(v.is_finite() && v >= 0.0) {
                problems.push(format!("episode.{name}: must be finite and ≥ 0 (got {v})"));
            }
        }
        problems.extend(self.beetle.problems("beetle."));
        if !problems.is_empty() {
            return Err(SimError::Env(EnvError::Invalid {
                origin: origin.to_string(),
                what: "simulator config",
                problems,
            }));
        }
        let beetle = BeetleParams::new(self.beetle.clone()).map_err(|problems| {
            SimError::Env(EnvError::Invalid {
                origin: origin.to_string(),
                what: "simulator config",
                problems,
            })
        })?;
        Ok(SimParams {
            config: self.clone(),
            beetle,
            ticks_per_beetle_step: ticks,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_the_spec_values() {
        let p = SimParams::default();
        assert_eq!(p.timing.spray_s, 8.0);
        assert_eq!(p.ticks_per_beetle_step(), 4); // 0.5 s / 0.125 s
        assert_eq!(p.episode.max_iterations, 70);
        assert_eq!(p.robot.body_radius_cm, 3.7);
    }

    #[test]
    fn every_problem_is_reported() {
        let text = "[robot]\ncruise_speed_cm_s = 20.0\n[timing]\nbeetle_dt_s = 0.33\n\
                    [episode]\nmax_iterations = 0\n[beetle]\nfear_tau_s = -1.0\n";
        let err = SimParams::from_toml_str(text, "s.toml")
            .unwrap_err()
            .to_string();
        for needle in [
            "s.toml",
            "robot.cruise_speed_cm_s",
            "timing.beetle_dt_s",
            "episode.max_iterations",
            "beetle.fear_tau_s",
        ] {
            assert!(err.contains(needle), "missing {needle}: {err}");
        }
    }

    #[test]
    fn unknown_fields_are_rejected_with_position() {
        let err = SimParams::from_toml_str("[robot]\nspeed = 3.0\n", "s.toml")
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("s.toml") && err.contains("speed") && err.contains("line 2"),
            "{err}"
        );
    }
}
