//! [`LearnerState`]: everything that persists between episodes (docs/PAPER.md §10), and its
//! file.
//!
//! The file is JSON (format `brids-learner-state`, version [`STATE_VERSION`]), written
//! atomically by [`crate::atomic::write_atomic`]: a temporary file in the same directory,
//! fsync, rename over the target, fsync of the directory. A crash at any moment leaves
//! the old file or the new one.
//! docs/LEARNER.md describes every field.

use crate::atomic::write_atomic;
use crate::config::LearnerParams;
use crate::encoding::StateEncoding;
use crate::error::LearnError;
use crate::expertise::ExpertiseRecord;
use crate::qtable::{QTable, Shape};
use brids_geom::ActionSet;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use std::fs;
use std::io::Write;
use std::path::{Path, PathBuf};

/// The `format` field of a state file.
pub const STATE_FORMAT: &str = "brids-learner-state";
/// The current state file version. Version 1: the layout in docs/LEARNER.md.
pub const STATE_VERSION: u32 = 1;

/// All Q-tables, the expertise records, α, ε, the episode counter and the team's RNG.
#[derive(Debug, Clone, PartialEq)]
pub struct LearnerState {
    pub(crate) encoding: StateEncoding,
    pub(crate) action_set: ActionSet,
    pub(crate) q: QTable,
    /// `expertise[k · L + l]`.
    pub(crate) expertise: Vec<ExpertiseRecord>,
    pub(crate) alpha: f64,
    pub(crate) epsilon: f64,
    pub(crate) episodes_completed: u64,
    pub(crate) rng: ChaCha8Rng,
}

impl LearnerState {
    /// The state at the start of an experiment: zero tables, no experience, α and ε at
    /// their start values, and a ChaCha8 RNG seeded from `seed`.
    pub fn new(params: &LearnerParams, seed: u64) -> Self {
        let shape = shape_of(params);
        Self {
            encoding: params.state_encoding(),
            action_set: params.action_set().clone(),
            q: QTable::zeros(shape),
            expertise: vec![ExpertiseRecord::default(); shape.robots * shape.fields],
            alpha: params.alpha().start(),
            epsilon: params.epsilon().start(),
            episodes_completed: 0,
            rng: ChaCha8Rng::seed_from_u64(seed),
        }
    }

    /// Checks that this state fits `params` (shapes, encoding, action set).
    pub fn check(&self, params: &LearnerParams) -> Result<(), LearnError> {
        let mut problems = Vec::new();
        let (got, want) = (self.q.shape(), shape_of(params));
        if got != want {
            problems.push(format!(
                "tables are {got:?}, the configuration needs {want:?}"
            ));
        }
        if self.encoding != params.state_encoding() {
            problems.push(format!(
                "state_encoding is `{}`, the configuration has `{}`",
                self.encoding.name(),
                params.state_encoding().name()
            ));
        }
        if &self.action_set != params.action_set() {
            problems.push("the action set differs from the configuration's".to_string());
        }
        if problems.is_empty() {
            Ok(())
        } else {
            Err(LearnError::StateMismatch {
                path: PathBuf::from("<memory>"),
                problems,
            })
        }
    }

    /// The first Q value (robot, field, state, action, value) beyond `r_max / (1 − γ)`,
    /// the most any Q value can reach from zero tables with rewards |ρ| ≤ `r_max`, each
    /// update and each sharing round being a convex combination; a relative slack of
    /// 1e-9 allows for rounding. `None` when every value is within it, or when γ = 1 or
    /// `r_max` is infinite (no bound).
    pub fn q_beyond_bound(
        &self,
        r_max: f64,
        gamma: f64,
    ) -> Option<((usize, usize, usize, usize), f64)> {
        let bound = r_max / (1.0 - gamma);
        if !bound.is_finite() || bound < 0.0 {
            return None;
        }
        let limit = bound * (1.0 + 1e-9);
        let shape = self.q.shape();
        let i = self.q.as_slice().iter().position(|v| v.abs() > limit)?;
        let (a, rest) = (i % shape.actions, i / shape.actions);
        let (s, rest) = (rest % shape.states, rest / shape.states);
        let (l, k) = (rest % shape.fields, rest / shape.fields);
        Some(((k, l, s, a), self.q.as_slice()[i]))
    }

    /// The Q-tables.
    pub fn q(&self) -> &QTable {
        &self.q
    }
    /// Robot `robot`'s expertise record in field `field`. Panics when out of range.
    pub fn expertise(&self, robot: usize, field: usize) -> &ExpertiseRecord {
        let fields = self.q.shape().fields;
        assert!(robot < self.q.shape().robots && field < fields);
        &self.expertise[robot * fields + field]
    }
    /// Every expertise record, `[k · L + l]`.
    pub fn expertise_records(&self) -> &[ExpertiseRecord] {
        &self.expertise
    }
    /// α for the next episode.
    pub fn alpha(&self) -> f64 {
        self.alpha
    }
    /// ε for the next episode.
    pub fn epsilon(&self) -> f64 {
        self.epsilon
    }
    /// Episodes completed so far.
    pub fn episodes_completed(&self) -> u64 {
        self.episodes_completed
    }
    /// The team's RNG (read-only; the team draws from it).
    pub fn rng(&self) -> &ChaCha8Rng {
        &self.rng
    }

    /// The state as the JSON text of a state file.
    pub fn to_json(&self) -> String {
        let shape = self.q.shape();
        let q = (0..shape.robots)
            .map(|k| {
                (0..shape.fields)
                    .map(|l| {
                        self.q
                            .block(k, l)
                            .chunks_exact(shape.actions)
                            .map(<[f64]>::to_vec)
                            .collect()
                    })
                    .collect()
            })
            .collect();
        let expertise = self
            .expertise
            .chunks_exact(shape.fields)
            .map(<[ExpertiseRecord]>::to_vec)
            .collect();
        let file = StateFile {
            format: STATE_FORMAT.to_string(),
            version: STATE_VERSION,
            state_encoding: self.encoding,
            action_directions: self.action_set.directions(),
            action_distances_cm: self.action_set.distances_cm().to_vec(),
            robots: shape.robots,
            fields: shape.fields,
            states: shape.states,
            actions: shape.actions,
            episodes_completed: self.episodes_completed,
            alpha: self.alpha,
            epsilon: self.epsilon,
            rng: RngFile::of(&self.rng),
            expertise,
            q,
        };
        let mut buf = Vec::with_capacity(32 * shape.len() + 4096);
        let mut ser = serde_json::Serializer::with_formatter(&mut buf, RowFormatter::default());
        file.serialize(&mut ser).expect("state always serializes");
        buf.push(b'\n');
        String::from_utf8(buf).expect("serde_json writes UTF-8")
    }

    /// Parses a state file's text and checks it against `params`; `origin` names it in
    /// errors. Every mismatch is reported at once.
    pub fn from_json(
        text: &str,
        params: &LearnerParams,
        origin: &Path,
    ) -> Result<Self, LearnError> {
        let format_err = |e: serde_json::Error| LearnError::StateFormat {
            path: origin.to_path_buf(),
            message: e.to_string(),
        };
        // The header first, so a file from another version is named as such rather than
        // as a list of unknown fields.
        let header: Header = serde_json::from_str(text).map_err(format_err)?;
        if header.format != STATE_FORMAT || header.version != STATE_VERSION {
            return Err(LearnError::StateMismatch {
                path: origin.to_path_buf(),
                problems: vec![format!(
                    "format `{}` version {} (this build reads `{STATE_FORMAT}` version {STATE_VERSION})",
                    header.format, header.version
                )],
            });
        }
        let file: StateFile = serde_json::from_str(text).map_err(format_err)?;
        let mut problems = Vec::new();
        let expect = shape_of(params);
        let mut check = |name: &str, got: usize, want: usize| {
            if got != want {
                problems.push(format!("{name} is {got}, the configuration has {want}"));
            }
        };
        check("robots", file.robots, expect.robots);
        check("fields", file.fields, expect.fields);
        check("states", file.states, expect.states);
        check("actions", file.actions, expect.actions);
        if file.state_encoding != params.state_encoding() {
            problems.push(format!(
                "state_encoding is `{}`, the configuration has `{}`",
                file.state_encoding.name(),
                params.state_encoding().name()
            ));
        }
        if file.action_directions != params.action_set().directions()
            || file.action_distances_cm != params.action_set().distances_cm()
        {
            problems.push(format!(
                "action set is {} directions × {:?} cm, the configuration has {} × {:?} cm",
                file.action_directions,
                file.action_distances_cm,
                params.action_set().directions(),
                params.action_set().distances_cm()
            ));
        }
        for (name, v) in [("alpha", file.alpha), ("epsilon", file.epsilon)] {
            if !(v.is_finite() && (0.0..=1.0).contains(&v)) {
                problems.push(format!("{name} = {v} is not in [0, 1]"));
            }
        }
        // Nested shapes of the tables, against the configuration.
        let mut flat = Vec::with_capacity(expect.len());
        if file.q.len() != expect.robots {
            problems.push(format!(
                "q has {} robots, expected {}",
                file.q.len(),
                expect.robots
            ));
        }
        'outer: for (k, robot) in file.q.iter().enumerate() {
            if robot.len() != expect.fields {
                problems.push(format!(
                    "q[{k}] has {} fields, expected {}",
                    robot.len(),
                    expect.fields
                ));
                break;
            }
            for (l, table) in robot.iter().enumerate() {
                if table.len() != expect.states {
                    problems.push(format!(
                        "q[{k}][{l}] has {} states, expected {}",
                        table.len(),
                        expect.states
                    ));
                    break 'outer;
                }
                for (s, row) in table.iter().enumerate() {
                    if row.len() != expect.actions {
                        problems.push(format!(
                            "q[{k}][{l}][{s}] has {} actions, expected {}",
                            row.len(),
                            expect.actions
                        ));
                        break 'outer;
                    }
                    if let Some(a) = row.iter().position(|v| !v.is_finite()) {
                        problems.push(format!("q[{k}][{l}][{s}][{a}] is not finite"));
                        break 'outer;
                    }
                    flat.extend_from_slice(row);
                }
            }
        }
        if file.expertise.len() != expect.robots {
            problems.push(format!(
                "expertise has {} robots, expected {}",
                file.expertise.len(),
                expect.robots
            ));
        }
        let mut expertise = Vec::with_capacity(expect.robots * expect.fields);
        for (k, robot) in file.expertise.iter().enumerate() {
            if robot.len() != expect.fields {
                problems.push(format!(
                    "expertise[{k}] has {} fields, expected {}",
                    robot.len(),
                    expect.fields
                ));
                continue;
            }
            for (l, r) in robot.iter().enumerate() {
                if !r.is_consistent() {
                    problems.push(format!(
                        "expertise[{k}][{l}] is inconsistent (non-finite or negative sums, or sum_cnt > iterations)"
                    ));
                }
            }
            expertise.extend_from_slice(robot);
        }
        let rng = match parse_rng(&file.rng) {
            Ok(r) => Some(r),
            Err(msg) => {
                problems.push(msg);
                None
            }
        };
        if !problems.is_empty() {
            return Err(LearnError::StateMismatch {
                path: origin.to_path_buf(),
                problems,
            });
        }
        Ok(Self {
            encoding: file.state_encoding,
            action_set: params.action_set().clone(),
            q: QTable::from_vec(expect, flat).expect("shape checked"),
            expertise,
            alpha: file.alpha,
            epsilon: file.epsilon,
            episodes_completed: file.episodes_completed,
            rng: rng.expect("checked"),
        })
    }

    /// Writes the state to `path` atomically (temporary file beside it, fsync, rename,
    /// fsync of the directory). On error the previous file at `path` is untouched.
    pub fn save(&self, path: &Path) -> Result<(), LearnError> {
        write_atomic(path, self.to_json().as_bytes(), |path, action, source| {
            LearnError::StateIo {
                path,
                action,
                source,
            }
        })
    }

    /// Reads a state file and checks it against `params`.
    pub fn load(path: &Path, params: &LearnerParams) -> Result<Self, LearnError> {
        let text = fs::read_to_string(path).map_err(|source| LearnError::StateIo {
            path: path.to_path_buf(),
            action: "reading",
            source,
        })?;
        Self::from_json(&text, params, path)
    }
}

fn shape_of(params: &LearnerParams) -> Shape {
    Shape {
        robots: params.robots(),
        fields: params.fields(),
        states: params.states(),
        actions: params.actions(),
    }
}

/// Pretty JSON, two-space indent, except that containers nested five deep or more (the
/// rows `q[k][l][s]`, one line of action values per state) are written on one line.
#[derive(Default)]
struct RowFormatter {
    depth: usize,
    has_value: bool,
}

impl RowFormatter {
    const INLINE_DEPTH: usize = 5;

    fn inline(&self) -> bool {
        self.depth >= Self::INLINE_DEPTH
    }

    fn open<W: ?Sized + Write>(&mut self, w: &mut W, bracket: &[u8]) -> std::io::Result<()> {
        self.depth += 1;
        self.has_value = false;
        w.write_all(bracket)
    }

    fn close<W: ?Sized + Write>(&mut self, w: &mut W, bracket: &[u8]) -> std::io::Result<()> {
        if !self.inline() && self.has_value {
            w.write_all(b"\n")?;
            self.indent(w, self.depth - 1)?;
        }
        self.depth -= 1;
        w.write_all(bracket)
    }

    fn item<W: ?Sized + Write>(&mut self, w: &mut W, first: bool) -> std::io::Result<()> {
        if self.inline() {
            w.write_all(if first { b"" } else { b", " })
        } else {
            w.write_all(if first { b"\n" } else { b",\n" })?;
            self.indent(w, self.depth)
        }
    }

    fn indent<W: ?Sized + Write>(&self, w: &mut W, depth: usize) -> std::io::Result<()> {
        for _ in 0..depth {
            w.write_all(b"  ")?;
        }
        Ok(())
    }
}

impl serde_json::ser::Formatter for RowFormatter {
    fn begin_array<W: ?Sized + Write>(&mut self, w: &mut W) -> std::io::Result<()> {
        self.open(w, b"[")
    }
    fn end_array<W: ?Sized + Write>(&mut self, w: &mut W) -> std::io::Result<()> {
        self.close(w, b"]")
    }
    fn begin_array_value<W: ?Sized + Write>(
        &mut self,
        w: &mut W,
        first: bool,
    ) -> std::io::Result<()> {
        self.item(w, first)
    }
    fn end_array_value<W: ?Sized + Write>(&mut self, _: &mut W) -> std::io::Result<()> {
        self.has_value = true;
        Ok(())
    }
    fn begin_object<W: ?Sized + Write>(&mut self, w: &mut W) -> std::io::Result<()> {
        self.open(w, b"{")
    }
    fn end_object<W: ?Sized + Write>(&mut self, w: &mut W) -> std::io::Result<()> {
        self.close(w, b"}")
    }
    fn begin_object_key<W: ?Sized + Write>(
        &mut self,
        w: &mut W,
        first: bool,
    ) -> std::io::Result<()> {
        self.item(w, first)
    }
    fn begin_object_value<W: ?Sized + Write>(&mut self, w: &mut W) -> std::io::Result<()> {
        w.write_all(b": ")
    }
    fn end_object_value<W: ?Sized + Write>(&mut self, _: &mut W) -> std::io::Result<()> {
        self.has_value = true;
        Ok(())
    }
}

fn hex(bytes: &[u8]) -> String {
    bytes.iter().map(|b| format!("{b:02x}")).collect()
}

fn parse_rng(r: &RngFile) -> Result<ChaCha8Rng, String> {
    if r.algorithm != "ChaCha8" {
        return Err(format!(
            "rng.algorithm is `{}`, expected `ChaCha8`",
            r.algorithm
        ));
    }
    let s = r.seed.as_bytes();
    if s.len() != 64 || !r.seed.bytes().all(|c| c.is_ascii_hexdigit()) {
        return Err("rng.seed must be 64 hexadecimal digits".to_string());
    }
    let mut seed = [0u8; 32];
    for (i, b) in seed.iter_mut().enumerate() {
        *b = u8::from_str_radix(&r.seed[2 * i..2 * i + 2], 16).expect("checked hex");
    }
    let word_pos: u128 = r.word_pos.parse().map_err(|_| {
        format!(
            "rng.word_pos `{}` is not a non-negative integer",
            r.word_pos
        )
    })?;
    let mut rng = ChaCha8Rng::from_seed(seed);
    rng.set_stream(r.stream);
    rng.set_word_pos(word_pos);
    Ok(rng)
}

#[derive(Deserialize)]
struct Header {
    format: String,
    version: u32,
}

/// The on-disk form of a [`LearnerState`], version 1.
#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct StateFile {
    format: String,
    version: u32,
    state_encoding: StateEncoding,
    action_directions: usize,
    action_distances_cm: Vec<f64>,
    robots: usize,
    fields: usize,
    states: usize,
    actions: usize,
    episodes_completed: u64,
    alpha: f64,
    epsilon: f64,
    rng: RngFile,
    /// `[robot][field]`.
    expertise: Vec<Vec<ExpertiseRecord>>,
    /// `[robot][field][state][action]`.
    q: Vec<Vec<Vec<Vec<f64>>>>,
}

#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RngFile {
    algorithm: String,
    /// 32 bytes as 64 hex digits.
    seed: String,
    stream: u64,
    /// A u128 as a decimal string (JSON numbers lose precision beyond 2^53 in most readers).
    word_pos: String,
}

impl RngFile {
    /// The on-disk form of `rng` (also used by the bandit's state file).
    pub(crate) fn of(rng: &ChaCha8Rng) -> Self {
        RngFile {
            algorithm: "ChaCha8".to_string(),
            seed: hex(&rng.get_seed()),
            stream: rng.get_stream(),
            word_pos: rng.get_word_pos().to_string(),
        }
    }

    /// The generator it describes, or what is wrong with it.
    pub(crate) fn rng(&self) -> Result<ChaCha8Rng, String> {
        parse_rng(self)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::Rng;

    #[test]
    fn q_values_are_bounded_by_r_max_over_one_minus_gamma() {
        let params = crate::LearnerParams::paper();
        let mut st = LearnerState::new(&params, 42);
        // r_max 1, γ 0.95: the bound is 1 / 0.05 = 20; zero tables are within it.
        assert_eq!(st.q_beyond_bound(1.0, 0.95), None);
        let shape = st.q.shape();
        st.q.set(1, 0, 5, 3, -20.0);
        assert_eq!(
            st.q_beyond_bound(1.0, 0.95),
            None,
            "exactly the bound is allowed"
        );
        st.q.set(1, 0, 5, 3, -20.001);
        assert_eq!(st.q_beyond_bound(1.0, 0.95), Some(((1, 0, 5, 3), -20.001)));
        // The last entry of the last table is found at its own indices too.
        st.q.set(1, 0, 5, 3, 0.0);
        let last = (
            shape.robots - 1,
            shape.fields - 1,
            shape.states - 1,
            shape.actions - 1,
        );
        st.q.set(last.0, last.1, last.2, last.3, 1e308);
        assert_eq!(st.q_beyond_bound(1.0, 0.95), Some((last, 1e308)));
        // γ = 1 or an unbounded reward: no bound.
        assert_eq!(st.q_beyond_bound(1.0, 1.0), None);
        assert_eq!(st.q_beyond_bound(f64::INFINITY, 0.95), None);
    }

    #[test]
    fn every_f64_round_trips_exactly() {
        // Random bit patterns (finite ones) across the whole range, plus awkward values.
        let params = crate::LearnerParams::paper();
        let mut st = LearnerState::new(&params, 42);
        let mut rng = ChaCha8Rng::seed_from_u64(99);
        let n = st.q.shape().len();
        let mut values: Vec<f64> = vec![
            0.1,
            1.0 / 3.0,
            -0.0,
            f64::MIN_POSITIVE,
            5e-324,
            f64::MAX,
            f64::MIN,
            0.85 - 0.008 * 7.0,
            f64::from_bits(0x000f_ffff_ffff_ffff), // largest subnormal
            9007199254740993.0,
        ];
        while values.len() < n {
            let v = f64::from_bits(rng.random::<u64>());
            if v.is_finite() {
                values.push(v);
            }
        }
        st.q = QTable::from_vec(st.q.shape(), values.clone()).unwrap();
        st.alpha = 0.6020000000000003;
        st.expertise[3].record(0.8333333333333334, 0.1);
        st.expertise[3].record(-0.123_456_789_012_345_68, 0.1);
        // Advance the RNG so its word position is not 0.
        for _ in 0..1001 {
            st.rng.random::<u32>();
        }
        let back = LearnerState::from_json(&st.to_json(), &params, Path::new("<t>")).unwrap();
        for (a, b) in back.q.as_slice().iter().zip(&values) {
            assert_eq!(a.to_bits(), b.to_bits(), "{b:e}");
        }
        assert_eq!(back, st);
        assert_eq!(back.alpha.to_bits(), st.alpha.to_bits());
        // And the RNG continues identically.
        let (mut r1, mut r2) = (st.rng.clone(), back.rng.clone());
        for _ in 0..100 {
            assert_eq!(r1.random::<u64>(), r2.random::<u64>());
        }
    }
}
