//! The sweep file (TOML): which presets, which `--set` paths take which values (a grid
//! and/or seeded random samples), how many seeds per configuration, which comparisons.
//! docs/SWEEPS.md is the user's guide. Every problem is listed at once, each naming its
//! field.

use crate::LabError;
use crate::limits::{self, MAX_FILE_BYTES, MAX_SEEDS};
use crate::overrides::Override;
use crate::seeds::{mix, name_hash};
use crate::summary::CompareSpec;
use serde::Deserialize;
use std::collections::BTreeMap;
use std::path::Path;

/// Configurations a sweep may hold (grid points × random samples).
pub const MAX_CONFIGURATIONS: usize = 100_000;

/// The file as written.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SweepFile {
    /// What every configuration runs.
    pub sweep: SweepSection,
    /// `--set` path → a list of values or a range; every combination is a configuration.
    #[serde(default)]
    pub grid: BTreeMap<String, toml::Value>,
    /// Seeded random samples, crossed with the grid.
    #[serde(default)]
    pub random: Option<RandomSection>,
    /// Comparisons reported for every configuration (`b − a`).
    #[serde(default)]
    pub compare: Vec<CompareSpec>,
}

/// `[sweep]`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SweepSection {
    /// Preset names or files; each configuration runs every one of them.
    pub presets: Vec<String>,
    /// Replications (seeds) per configuration and preset.
    pub seeds: usize,
    /// The sweep seed: every configuration's seeds derive from it and the configuration id.
    #[serde(default = "one")]
    pub seed: u64,
    /// Overrides applied to every configuration (`experiment.episodes=5`).
    #[serde(default)]
    pub set: Vec<String>,
}

fn one() -> u64 {
    1
}

/// `[random]`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RandomSection {
    /// Samples drawn.
    pub samples: usize,
    /// `--set` path → a list (uniform choice) or a range `{ from, to, log }`.
    pub params: BTreeMap<String, toml::Value>,
}

/// The values one swept path takes.
#[derive(Debug, Clone, PartialEq)]
pub enum Axis {
    /// Given values (grid: each; random: a uniform choice).
    List(Vec<toml::Value>),
    /// `from` to `to`: grid in `steps` equal (or, `log`, geometric) steps; random: uniform
    /// (or log-uniform). Integer ends give integers.
    Range {
        /// First value.
        from: f64,
        /// Last value.
        to: f64,
        /// Grid points (grid only).
        steps: usize,
        /// Geometric spacing.
        log: bool,
        /// Both ends were integers.
        integer: bool,
    },
}

/// A validated sweep file.
#[derive(Debug, Clone)]
pub struct Sweep {
    /// The file as written.
    pub file: SweepFile,
    /// The fixed overrides, parsed.
    pub set: Vec<Override>,
    /// Grid axes by path (sorted).
    pub grid: Vec<(String, Axis)>,
    /// Random axes by path (sorted), with the sample count.
    pub random: Vec<(String, Axis)>,
    /// Random samples (0 without `[random]`).
    pub samples: usize,
}

/// Reads and validates a sweep file.
pub fn load(path: &Path) -> Result<Sweep, LabError> {
    let text = limits::read_text(path, MAX_FILE_BYTES).map_err(|e| LabError::Sweep {
        path: path.to_path_buf(),
        problems: vec![e.to_string()],
    })?;
    parse(&text, path)
}

/// As [`load`], from text; `path` names it in errors.
pub fn parse(text: &str, path: &Path) -> Result<Sweep, LabError> {
    let invalid = |problems: Vec<String>| LabError::Sweep {
        path: path.to_path_buf(),
        problems,
    };
    let tree: toml::Table = text.parse().map_err(|e| invalid(vec![format!("{e}")]))?;
    let unknown = unknown_keys(&tree);
    if !unknown.is_empty() {
        return Err(invalid(unknown));
    }
    let file: SweepFile = toml::from_str(text).map_err(|e| invalid(vec![e.to_string()]))?;
    let mut problems = Vec::new();
    let s = &file.sweep;
    if s.presets.is_empty() {
        problems.push("sweep.presets: name at least one preset".to_string());
    }
    if s.seeds == 0 {
        problems.push("sweep.seeds: must be at least 1".to_string());
    }
    problems.extend(limits::check("sweep.seeds", s.seeds as u64, MAX_SEEDS as u64).err());
    let mut set = Vec::new();
    for (i, o) in s.set.iter().enumerate() {
        match Override::parse(o) {
            Ok(o) => set.push(o),
            Err(e) => problems.push(format!("sweep.set[{i}]: {e}")),
        }
    }
    let grid = axes("grid", &file.grid, true, &mut problems);
    let (random, samples) = match &file.random {
        None => (Vec::new(), 0),
        Some(r) => {
            if r.samples == 0 {
                problems.push("random.samples: must be at least 1".to_string());
            }
            if r.params.is_empty() {
                problems.push("random.params: name at least one path".to_string());
            }
            (
                axes("random.params", &r.params, false, &mut problems),
                r.samples,
            )
        }
    };
    for (key, _) in &random {
        if file.grid.contains_key(key) {
            problems.push(format!("random.params.\"{key}\": also in [grid]"));
        }
    }
    for (key, _) in grid.iter().chain(&random) {
        if set.iter().any(|o| &o.key == key) {
            problems.push(format!("\"{key}\": both swept and fixed in sweep.set"));
        }
    }
    let points: usize = grid.iter().map(|(_, a)| axis_len(a)).product();
    let total = points.saturating_mul(samples.max(1));
    problems.extend(limits::check("configurations", total as u64, MAX_CONFIGURATIONS as u64).err());
    if !problems.is_empty() {
        return Err(invalid(problems));
    }
    Ok(Sweep {
        file,
        set,
        grid,
        random,
        samples,
    })
}

/// Every unknown key of the file's tables at once (serde stops at the first).
fn unknown_keys(tree: &toml::Table) -> Vec<String> {
    let mut out = Vec::new();
    let mut check = |where_: &str, t: &toml::Table, known: &[&str]| {
        for k in t.keys().filter(|k| !known.contains(&k.as_str())) {
            out.push(format!(
                "{where_}{k}: unknown field `{k}`, expected one of {}",
                known.join(", ")
            ));
        }
    };
    check("", tree, &["sweep", "grid", "random", "compare"]);
    if let Some(t) = tree.get("sweep").and_then(|v| v.as_table()) {
        check("sweep.", t, &["presets", "seeds", "seed", "set"]);
    }
    if let Some(t) = tree.get("random").and_then(|v| v.as_table()) {
        check("random.", t, &["samples", "params"]);
    }
    if let Some(list) = tree.get("compare").and_then(|v| v.as_array()) {
        for (i, c) in list.iter().enumerate() {
            if let Some(t) = c.as_table() {
                check(&format!("compare[{i}]."), t, &["a", "b", "paired"]);
            }
        }
    }
    out
}

fn axis_len(a: &Axis) -> usize {
    match a {
        Axis::List(v) => v.len(),
        Axis::Range { steps, .. } => *steps,
    }
}

/// The axes of one table, problems named `table."path"`.
fn axes(
    table: &str,
    map: &BTreeMap<String, toml::Value>,
    grid: bool,
    problems: &mut Vec<String>,
) -> Vec<(String, Axis)> {
    let mut out = Vec::new();
    for (key, value) in map {
        let field = format!("{table}.\"{key}\"");
        if let Err(e) = Override::parse(&format!("{key}=0")) {
            problems.push(format!("{field}: {e}"));
            continue;
        }
        match axis(value, grid) {
            Ok(a) => out.push((key.clone(), a)),
            Err(p) => problems.push(format!("{field}: {p}")),
        }
    }
    out
}

fn number(t: &toml::Table, k: &str) -> Result<Option<(f64, bool)>, String> {
    match t.get(k) {
        None => Ok(None),
        Some(toml::Value::Integer(i)) => Ok(Some((*i as f64, true))),
        Some(toml::Value::Float(f)) if f.is_finite() => Ok(Some((*f, false))),
        Some(v) => Err(format!("`{k}` must be a finite number, not {v}")),
    }
}

/// One axis: a non-empty list, or `{ from, to, steps, log }` (`steps` grid only).
fn axis(value: &toml::Value, grid: bool) -> Result<Axis, String> {
    let t = match value {
        toml::Value::Array(v) if v.is_empty() => return Err("the list is empty".into()),
        toml::Value::Array(v) => return Ok(Axis::List(v.clone())),
        toml::Value::Table(t) => t,
        other => {
            return Err(format!(
                "expected a list of values or {{ from, to, ... }}, not {other}"
            ));
        }
    };
    let allowed: &[&str] = if grid {
        &["from", "to", "steps", "log"]
    } else {
        &["from", "to", "log"]
    };
    if let Some(k) = t.keys().find(|k| !allowed.contains(&k.as_str())) {
        return Err(format!(
            "unknown key `{k}` (expected {})",
            allowed.join(", ")
        ));
    }
    let (Some((from, fi)), Some((to, ti))) = (number(t, "from")?, number(t, "to")?) else {
        return Err("a range needs `from` and `to`".into());
    };
    let log = match t.get("log") {
        None => false,
        Some(toml::Value::Boolean(b)) => *b,
        Some(v) => return Err(format!("`log` must be true or false, not {v}")),
    };
    let steps = match t.get("steps") {
        None if grid => return Err("a grid range needs `steps`".into()),
        None => 0,
        Some(toml::Value::Integer(n)) if *n >= 1 && (*n >= 2 || from == to) => *n as usize,
        Some(v) => {
            return Err(format!(
                "`steps` must be an integer ≥ 2 (1 when from = to), not {v}"
            ));
        }
    };
    if log && (from <= 0.0 || to <= 0.0) {
        return Err("a log range needs from > 0 and to > 0".into());
    }
    if steps > MAX_CONFIGURATIONS {
        return Err(format!("`steps` exceeds {MAX_CONFIGURATIONS}"));
    }
    Ok(Axis::Range {
        from,
        to,
        steps,
        log,
        integer: fi && ti && !log,
    })
}

/// `x` rounded to 12 significant digits, so that computed grid points print as written
/// (`0.6`, not `0.6000000000000001`) and equal the same value typed in a list.
fn tidy(x: f64) -> f64 {
    format!("{x:.11e}").parse().unwrap_or(x)
}

fn range_value(from: f64, to: f64, u: f64, log: bool, integer: bool) -> toml::Value {
    use brids_env::draw::{exp, ln};
    if integer {
        let (lo, hi) = (from.min(to) as i64, from.max(to) as i64);
        let k = lo + ((u * (hi - lo + 1) as f64) as i64).min(hi - lo);
        return toml::Value::Integer(k);
    }
    let x = if log {
        exp(ln(from) + u * (ln(to) - ln(from)))
    } else {
        from + u * (to - from)
    };
    toml::Value::Float(tidy(x))
}

/// The grid's points of one axis, in order.
pub fn grid_values(a: &Axis) -> Vec<toml::Value> {
    match a {
        Axis::List(v) => v.clone(),
        Axis::Range {
            from,
            to,
            steps,
            log,
            integer,
        } => (0..*steps)
            .map(|i| {
                let u = if *steps == 1 {
                    0.0
                } else {
                    i as f64 / (*steps - 1) as f64
                };
                if *integer {
                    // Evenly spaced integers, rounded to the nearest.
                    toml::Value::Integer((from + u * (to - from)).round() as i64)
                } else {
                    range_value(*from, *to, u, *log, false)
                }
            })
            .collect(),
    }
}

/// The value random sample `i` takes on axis `a` of path `key`: a pure function of the
/// sweep seed, the path and `i`, so adding samples or paths keeps earlier draws.
pub fn random_value(sweep_seed: u64, key: &str, i: usize, a: &Axis) -> toml::Value {
    let bits = mix(mix(sweep_seed ^ name_hash(&format!("random:{key}"))) ^ i as u64);
    // 53 high bits → a uniform double in [0, 1).
    let u = (bits >> 11) as f64 / (1u64 << 53) as f64;
    match a {
        Axis::List(v) => v[((u * v.len() as f64) as usize).min(v.len() - 1)].clone(),
        Axis::Range {
            from,
            to,
            log,
            integer,
            ..
        } => range_value(*from, *to, u, *log, *integer),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn problems(text: &str) -> Vec<String> {
        match parse(text, Path::new("s.toml")) {
            Err(LabError::Sweep { problems, .. }) => problems,
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn grid_ranges_by_hand() {
        // 0.4 + (0.8 − 0.4)·i/2 for i = 0, 1, 2 → 0.4, 0.6, 0.8 (tidied).
        let a = axis(
            &toml::toml! { from = 0.4
            to = 0.8
            steps = 3 }
            .into(),
            true,
        )
        .unwrap();
        assert_eq!(
            grid_values(&a),
            [0.4, 0.6, 0.8].map(toml::Value::Float).to_vec()
        );
        // log: 0.01 · 100^(i/2) → 0.01, 0.1, 1.
        let a = axis(
            &toml::toml! { from = 0.01
            to = 1.0
            steps = 3
            log = true }
            .into(),
            true,
        )
        .unwrap();
        assert_eq!(
            grid_values(&a),
            [0.01, 0.1, 1.0].map(toml::Value::Float).to_vec()
        );
        // integers 1..=3 in 3 steps.
        let a = axis(
            &toml::toml! { from = 1
            to = 3
            steps = 3 }
            .into(),
            true,
        )
        .unwrap();
        assert_eq!(
            grid_values(&a),
            [1, 2, 3].map(toml::Value::Integer).to_vec()
        );
    }

    #[test]
    fn random_values_stay_in_range_and_depend_on_index_only() {
        let a = Axis::Range {
            from: 0.5,
            to: 2.0,
            steps: 0,
            log: true,
            integer: false,
        };
        for i in 0..200 {
            let v = random_value(7, "learner.gamma", i, &a).as_float().unwrap();
            assert!((0.5..=2.0).contains(&v), "{v}");
            assert_eq!(random_value(7, "learner.gamma", i, &a).as_float(), Some(v));
        }
        assert_ne!(
            random_value(7, "learner.gamma", 0, &a),
            random_value(8, "learner.gamma", 0, &a)
        );
    }

    #[test]
    fn every_problem_is_named() {
        let p = problems(
            "[sweep]\npresets = []\nseeds = 0\nset = [\"nokey\"]\n\
             [grid]\n\"learner.gamma\" = []\n\"learner.alpha.floor\" = { from = 0.1, to = 0.2 }\n\
             \"a..b\" = [1]\n\
             [random]\nsamples = 0\n[random.params]\n\"learner.gamma\" = { from = 0, to = 1, steps = 3 }\n",
        );
        let all = p.join("\n");
        for needle in [
            "sweep.presets",
            "sweep.seeds",
            "sweep.set[0]",
            "grid.\"learner.gamma\": the list is empty",
            "grid.\"learner.alpha.floor\": a grid range needs `steps`",
            "grid.\"a..b\"",
            "random.samples",
            "random.params.\"learner.gamma\": unknown key `steps`",
        ] {
            assert!(all.contains(needle), "{needle} not in\n{all}");
        }
        // Unknown keys are refused by name, all at once.
        let p = problems(
            "[sweep]\npresets = [\"A\"]\nseeds = 1\nsed = 3\n[[compare]]\na = \"A\"\nb = \"B\"\npaird = true\n[grids]\n",
        );
        assert_eq!(p.len(), 3, "{p:?}");
        assert!(p[0].starts_with("grids: unknown field `grids`"), "{p:?}");
        assert!(p[1].starts_with("sweep.sed: unknown field `sed`"), "{p:?}");
        assert!(p[2].starts_with("compare[0].paird: unknown field"), "{p:?}");
    }
}
