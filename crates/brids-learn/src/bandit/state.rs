//! What the bandit keeps between episodes, and its file (`bandit.json`): written
//! atomically, every f64 in its shortest round-trip form, checked against the
//! configuration on load (every mismatch listed).

use super::config::{BanditConfig, BanditParams, HoldMode, HoldSignal, ValueModel};
use super::episode_mode::ModeScores;
use super::response::{Prior, Response};
use super::table::Table;
use crate::atomic::write_atomic;
use crate::config::{ActionsConfig, LearnerConfig, LearnerParams};
use crate::error::LearnError;
use crate::state::RngFile;
use brids_geom::ActionSet;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// The state file's format name.
pub const BANDIT_FORMAT: &str = "brids-bandit-state";
/// The state file's version.
pub const BANDIT_VERSION: u32 = 1;

/// The bandit's persistent state: its statistics, generator and episode count.
#[derive(Debug, Clone, PartialEq)]
pub struct BanditState {
    /// The settings it was built with (checked on load).
    pub(crate) config: BanditConfig,
    /// Action set: directions and distances, cm.
    pub(crate) directions: usize,
    pub(crate) distances_cm: Vec<f64>,
    /// Robots and fields of the team.
    pub(crate) robots: usize,
    pub(crate) fields: usize,
    /// The statistics.
    pub(crate) table: Table,
    /// The generator (Thompson draws, ε choices).
    pub(crate) rng: ChaCha8Rng,
    /// Episodes ended.
    pub(crate) episodes_completed: u64,
    /// `hold = "episode"`: (episodes, successes) of the two modes, [act, hold].
    pub(crate) episode_modes: [(f64, f64); 2],
    /// `model = "response"`: the displacement statistics per group and point.
    pub(crate) response: Response,
    /// `hold_signal = "progress"`: per mode [act, hold] (episodes, Σ score cm, Σ score²).
    pub(crate) episode_progress: ModeScores,
}

/// `[group][state][action]`.
type Cube = Vec<Vec<Vec<f64>>>;

#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct BanditFile {
    format: String,
    version: u32,
    config: BanditConfig,
    action_directions: usize,
    action_distances_cm: Vec<f64>,
    robots: usize,
    fields: usize,
    groups: usize,
    states: usize,
    actions: usize,
    episodes_completed: u64,
    rng: RngFile,
    /// Samples per cell.
    n: Cube,
    /// Sum of rewards per cell, cm.
    sum: Cube,
    /// `hold = "episode"` only: [[episodes, successes] acting, [episodes, successes]
    /// holding].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    episode_modes: Option<[[f64; 2]; 2]>,
    /// `model = "response"` only: its statistics.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    response: Option<ResponseFile>,
    /// `hold = "episode"` with `hold_signal = "progress"` only: [[episodes, Σ score
    /// (cm), Σ score² (cm²)] acting, [...] holding].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    episode_progress: Option<ModeScores>,
}

/// The response model's statistics, each `[group][action point]`.
#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct ResponseFile {
    /// Samples.
    n: Vec<Vec<f64>>,
    /// Summed displacement ahead (body frame), cm.
    sum_x_cm: Vec<Vec<f64>>,
    /// Summed displacement to the left (body frame), cm.
    sum_y_cm: Vec<Vec<f64>>,
    /// Samples whose iteration ended the episode badly.
    bad: Vec<Vec<f64>>,
}

impl ResponseFile {
    fn of(r: &Response) -> Self {
        let rows = |v: &[f64]| v.chunks_exact(r.points()).map(<[f64]>::to_vec).collect();
        ResponseFile {
            n: rows(&r.n),
            sum_x_cm: rows(&r.sum_x),
            sum_y_cm: rows(&r.sum_y),
            bad: rows(&r.bad),
        }
    }

    /// The statistics, checked against `want`'s shape (counts finite and ≥ 0, sums
    /// finite); problems are pushed instead.
    fn into_response(self, want: &Response, problems: &mut Vec<String>) -> Response {
        let mut out = want.clone();
        let before = problems.len();
        for (name, rows, counts, dst) in [
            ("response.n", &self.n, true, &mut out.n),
            ("response.sum_x_cm", &self.sum_x_cm, false, &mut out.sum_x),
            ("response.sum_y_cm", &self.sum_y_cm, false, &mut out.sum_y),
            ("response.bad", &self.bad, true, &mut out.bad),
        ] {
            if rows.len() != want.groups || rows.iter().any(|r| r.len() != want.points()) {
                problems.push(format!(
                    "{name} is not {} groups × {} points",
                    want.groups,
                    want.points()
                ));
            } else if let Some((g, a)) = rows.iter().enumerate().find_map(|(g, r)| {
                r.iter()
                    .position(|v| !v.is_finite() || (counts && *v < 0.0))
                    .map(|a| (g, a))
            }) {
                problems.push(format!("{name}[{g}][{a}] is not a valid value"));
            } else {
                *dst = rows.concat();
            }
        }
        if problems.len() > before {
            return want.clone();
        }
        out
    }
}

/// What a state file says about itself, enough to rebuild its configuration.
#[derive(Deserialize)]
struct SelfDescription {
    config: BanditConfig,
    action_directions: usize,
    action_distances_cm: Vec<f64>,
    robots: usize,
    fields: usize,
}

#[derive(Deserialize)]
struct Header {
    format: String,
    version: u32,
}

/// A state file's text, or an error naming it.
fn read_text(path: &Path) -> Result<String, LearnError> {
    std::fs::read_to_string(path).map_err(|source| LearnError::StateIo {
        path: path.to_path_buf(),
        action: "reading",
        source,
    })
}

/// Table groups: robot groups × field groups (see `BanditTeam::group`).
pub(crate) fn robot_groups(robots: usize, c: &BanditConfig) -> usize {
    match (c.helper_role, c.pool_robots) {
        (true, true) => robots.min(2),
        (true, false) | (false, false) => robots,
        (false, true) => 1,
    }
}

fn groups_of(learner: &LearnerParams, c: &BanditConfig) -> usize {
    let r = robot_groups(learner.robots(), c);
    let f = if c.share_fields { 1 } else { learner.fields() };
    r * f
}

fn cube(v: &[f64], t: &Table) -> Cube {
    v.chunks_exact(t.states * t.actions())
        .map(|g| g.chunks_exact(t.actions()).map(<[f64]>::to_vec).collect())
        .collect()
}

/// Flattens a cube checked to be `groups × states × actions` of finite values ≥ 0 (`n`)
/// or finite values (`sum`); a problem is pushed instead.
fn flatten(name: &str, c: &Cube, t: &Table, counts: bool, problems: &mut Vec<String>) -> Vec<f64> {
    let mut out = Vec::with_capacity(t.n.len());
    if c.len() != t.groups {
        problems.push(format!(
            "{name} has {} groups, expected {}",
            c.len(),
            t.groups
        ));
        return out;
    }
    for (g, rows) in c.iter().enumerate() {
        if rows.len() != t.states {
            problems.push(format!(
                "{name}[{g}] has {} states, expected {}",
                rows.len(),
                t.states
            ));
            return out;
        }
        for (s, row) in rows.iter().enumerate() {
            if row.len() != t.actions() {
                problems.push(format!(
                    "{name}[{g}][{s}] has {} actions, expected {}",
                    row.len(),
                    t.actions()
                ));
                return out;
            }
            if let Some(a) = row
                .iter()
                .position(|v| !v.is_finite() || (counts && *v < 0.0))
            {
                problems.push(format!("{name}[{g}][{s}][{a}] is not a valid value"));
                return out;
            }
            out.extend_from_slice(row);
        }
    }
    out
}

/// The response statistics of a file, checked against the configuration `want` was
/// built from (present exactly when `model = "response"`); problems are pushed instead.
fn response_of(
    file: Option<ResponseFile>,
    want: &BanditState,
    problems: &mut Vec<String>,
) -> Response {
    match (file, want.config.model) {
        (Some(r), ValueModel::Response) => r.into_response(&want.response, problems),
        (None, ValueModel::Response) => {
            problems.push("response statistics missing (model = \"response\")".into());
            want.response.clone()
        }
        (Some(_), ValueModel::Table) => {
            problems.push("response statistics present, but model = \"table\"".into());
            want.response.clone()
        }
        (None, ValueModel::Table) => want.response.clone(),
    }
}

/// Checks a file's episode-mode scores: present (and finite) exactly when
/// `hold_signal = "progress"` is in use.
fn check_progress(scores: Option<&ModeScores>, want: &BanditState, problems: &mut Vec<String>) {
    match (scores, want.progress_signal()) {
        (Some(p), true) if p.iter().flatten().all(|v| v.is_finite()) => {}
        (Some(_), true) => problems.push("episode_progress has a value that is not finite".into()),
        (None, true) => {
            problems.push("episode_progress missing (hold_signal = \"progress\")".into())
        }
        (Some(_), false) => {
            problems.push("episode_progress present, but hold_signal is not \"progress\"".into())
        }
        (None, false) => {}
    }
}

impl BanditState {
    /// A fresh state: empty statistics, the generator seeded with `seed`.
    pub fn new(learner: &LearnerParams, params: &BanditParams, seed: u64) -> Self {
        let a = learner.action_set();
        BanditState {
            config: (**params).clone(),
            directions: a.directions(),
            distances_cm: a.distances_cm().to_vec(),
            robots: learner.robots(),
            fields: learner.fields(),
            table: Table::new(
                groups_of(learner, params),
                params.bearing_sectors,
                a.directions(),
                a.distances_cm().len(),
            )
            .with_hold(!params.hold.is_off()),
            rng: ChaCha8Rng::seed_from_u64(seed),
            episodes_completed: 0,
            episode_modes: [(0.0, 0.0); 2],
            response: Response::new(
                if params.model == ValueModel::Response {
                    groups_of(learner, params)
                } else {
                    0
                },
                a.directions(),
                a.distances_cm().len(),
            ),
            episode_progress: [[0.0; 3]; 2],
        }
    }

    /// Whether the episode mode is judged by progress (its scores are saved).
    fn progress_signal(&self) -> bool {
        self.config.hold == HoldMode::Episode && self.config.hold_signal == HoldSignal::Progress
    }

    /// Episodes ended so far.
    pub fn episodes_completed(&self) -> u64 {
        self.episodes_completed
    }

    /// The statistics.
    pub fn table(&self) -> &Table {
        &self.table
    }

    /// The generator.
    pub fn rng(&self) -> &ChaCha8Rng {
        &self.rng
    }

    /// The configuration the state was built with.
    pub fn config(&self) -> &BanditConfig {
        &self.config
    }

    /// The action set the statistics are over.
    pub fn action_set(&self) -> ActionSet {
        ActionSet::new(self.directions, self.distances_cm.clone())
            .expect("checked when the state was built")
    }

    /// (robot groups, field groups): table group `g` is robot group `g / field groups`
    /// and field group `g % field groups` (one field group when fields share a table).
    pub fn group_layout(&self) -> (usize, usize) {
        let f = if self.config.share_fields {
            1
        } else {
            self.fields
        };
        (robot_groups(self.robots, &self.config), f)
    }

    /// `hold = "episode"`: (episodes, successes) acting and holding, in that order.
    pub fn episode_modes(&self) -> [(f64, f64); 2] {
        self.episode_modes
    }

    /// The posterior mean reward of every action point, cm per iteration, flattened
    /// `[group][state][point]` (Hold left out): what the greedy learner ranks points by,
    /// the neighbour prior included. A state no sample has reached reads 0 throughout,
    /// so a picture can tell it from a learned one. For `model = "response"`, whose
    /// choice has no states, the states are `bearing_sectors` directions of a distant
    /// sub-goal and the value is [`BanditState::response_progress_cm`].
    pub fn posterior_means_cm(&self) -> Vec<f64> {
        let t = &self.table;
        let mut out = Vec::with_capacity(t.groups * t.states * t.points());
        for g in 0..t.groups {
            for s in 0..t.states {
                let seen = match self.config.model {
                    ValueModel::Table => (0..t.points()).any(|a| t.own(g, s, a).0 > 0.0),
                    ValueModel::Response => {
                        (0..t.points()).any(|a| self.response.own(g, a).0 > 0.0)
                    }
                };
                for a in 0..t.points() {
                    let mean = match self.config.model {
                        ValueModel::Table => t.posterior_of(&self.config, g, s, a).0,
                        ValueModel::Response => self.response_progress_cm(g, s, a),
                    };
                    out.push(if seen { mean } else { 0.0 });
                }
            }
        }
        out
    }

    /// `model = "response"`: the progress per iteration, cm, that point `a`'s posterior
    /// mean displacement (group `g`) makes toward a distant sub-goal in the centre of
    /// bearing sector `s` (of `bearing_sectors`, counter-clockwise from straight ahead):
    /// the displacement's component along that direction. 0 for the table model.
    pub fn response_progress_cm(&self, g: usize, s: usize, a: usize) -> f64 {
        if self.config.model != ValueModel::Response || a >= self.response.points() {
            return 0.0;
        }
        let q = self.response.posterior(g, a, &Prior::of(&self.config));
        let bearing = s as f64 * std::f64::consts::TAU / self.table.states as f64;
        q.mean.x * bearing.cos() + q.mean.y * bearing.sin()
    }

    /// Reads a state file on its own, with no preset: the file's configuration, robots,
    /// fields and action set are taken as given, then checked as [`BanditState::load`]
    /// checks them. For tools that only look (`brids policy`).
    pub fn read(path: &Path) -> Result<Self, LearnError> {
        Self::from_json_described(&read_text(path)?, path)
    }

    /// [`BanditState::read`] of a state file's text; `origin` names it in errors.
    pub fn from_json_described(text: &str, origin: &Path) -> Result<Self, LearnError> {
        let bad = |message: String| LearnError::StateFormat {
            path: origin.to_path_buf(),
            message,
        };
        let f: SelfDescription = serde_json::from_str(text).map_err(|e| bad(e.to_string()))?;
        let name = origin.display().to_string();
        let learner = LearnerConfig {
            robots: f.robots,
            fields: f.fields,
            actions: ActionsConfig {
                directions: f.action_directions,
                distances_cm: f.action_distances_cm,
            },
            ..LearnerConfig::default()
        }
        .validate(&name)
        .map_err(|e| bad(e.to_string()))?;
        let params = f.config.validate(&name).map_err(|e| bad(e.to_string()))?;
        Self::from_json(text, &learner, &params, origin)
    }

    /// The state as JSON text (pretty-printed).
    pub fn to_json(&self) -> String {
        let t = &self.table;
        let file = BanditFile {
            format: BANDIT_FORMAT.to_string(),
            version: BANDIT_VERSION,
            config: self.config.clone(),
            action_directions: self.directions,
            action_distances_cm: self.distances_cm.clone(),
            robots: self.robots,
            fields: self.fields,
            groups: t.groups,
            states: t.states,
            actions: t.actions(),
            episodes_completed: self.episodes_completed,
            rng: RngFile::of(&self.rng),
            n: cube(&t.n, t),
            sum: cube(&t.sum, t),
            episode_modes: (self.config.hold == HoldMode::Episode)
                .then(|| self.episode_modes.map(|(n, s)| [n, s])),
            response: (self.config.model == ValueModel::Response)
                .then(|| ResponseFile::of(&self.response)),
            episode_progress: self.progress_signal().then_some(self.episode_progress),
        };
        let mut s = serde_json::to_string_pretty(&file).expect("state always serializes");
        s.push('\n');
        s
    }

    /// Parses a state file's text and checks it against the configuration; `origin`
    /// names it in errors. Every mismatch is reported at once.
    pub fn from_json(
        text: &str,
        learner: &LearnerParams,
        params: &BanditParams,
        origin: &Path,
    ) -> Result<Self, LearnError> {
        let format_err = |e: serde_json::Error| LearnError::StateFormat {
            path: origin.to_path_buf(),
            message: e.to_string(),
        };
        let mismatch = |problems| LearnError::StateMismatch {
            path: origin.to_path_buf(),
            problems,
        };
        let header: Header = serde_json::from_str(text).map_err(format_err)?;
        if header.format != BANDIT_FORMAT || header.version != BANDIT_VERSION {
            return Err(mismatch(vec![format!(
                "format `{}` version {} (this build reads `{BANDIT_FORMAT}` version {BANDIT_VERSION})",
                header.format, header.version
            )]));
        }
        let mut f: BanditFile = serde_json::from_str(text).map_err(format_err)?;
        let want = BanditState::new(learner, params, 0);
        let mut problems = Vec::new();
        if f.config != want.config {
            problems.push("config differs from the preset's [bandit]".to_string());
        }
        let a = learner.action_set();
        if f.action_directions != a.directions() || f.action_distances_cm != a.distances_cm() {
            problems.push(format!(
                "action set is {} directions × {:?} cm, the configuration has {} × {:?} cm",
                f.action_directions,
                f.action_distances_cm,
                a.directions(),
                a.distances_cm()
            ));
        }
        let t = &want.table;
        for (name, got, expect) in [
            ("robots", f.robots, want.robots),
            ("fields", f.fields, want.fields),
            ("groups", f.groups, t.groups),
            ("states", f.states, t.states),
            ("actions", f.actions, t.actions()),
        ] {
            if got != expect {
                problems.push(format!("{name} is {got}, the configuration has {expect}"));
            }
        }
        let n = flatten("n", &f.n, t, true, &mut problems);
        let sum = flatten("sum", &f.sum, t, false, &mut problems);
        let response = response_of(f.response.take(), &want, &mut problems);
        check_progress(f.episode_progress.as_ref(), &want, &mut problems);
        let rng = f.rng.rng().map_err(|m| problems.push(m)).ok();
        if !problems.is_empty() {
            return Err(mismatch(problems));
        }
        let mut table = want.table.clone();
        table.n = n;
        table.sum = sum;
        Ok(BanditState {
            table,
            rng: rng.expect("no problems"),
            episodes_completed: f.episodes_completed,
            episode_modes: f
                .episode_modes
                .map_or([(0.0, 0.0); 2], |m| m.map(|[n, s]| (n, s))),
            response,
            episode_progress: f.episode_progress.unwrap_or([[0.0; 3]; 2]),
            ..want
        })
    }

    /// Writes the state to `path` atomically; on error the previous file is untouched.
    pub fn save(&self, path: &Path) -> Result<(), LearnError> {
        write_atomic(path, self.to_json().as_bytes(), |path, action, source| {
            LearnError::StateIo {
                path,
                action,
                source,
            }
        })
    }

    /// Reads and checks a state file (see [`BanditState::from_json`]).
    pub fn load(
        path: &Path,
        learner: &LearnerParams,
        params: &BanditParams,
    ) -> Result<Self, LearnError> {
        Self::from_json(&read_text(path)?, learner, params, path)
    }
}
