//! The plan of a sweep (`plan.json`): every configuration with its stable id and seed,
//! the runs (configuration × preset × replication) and their shards.
//!
//! A configuration's id is `seeds::mix` (SplitMix64's finaliser, for avalanche) of FNV-1a
//! 64 of its canonical form, in 16 hex digits. The canonical form is
//! the line `brids-sweep-configuration/1`, then one line `path=VALUE` per swept or fixed
//! override, sorted by path, VALUE in TOML syntax (`0.3`, `"none"`). Its run seed is
//! `mix(sweep_seed ^ fnv1a64(id))`; replication r of its experiment E then has the seed
//! `seeds::replication_seed(run_seed, E, r)`, and its beetles `seeds::beetle_seed(run_seed,
//! r)`. So a configuration's results depend on the sweep seed, its id and the seed index
//! only: not on the other configurations, the shard count or the machine.

use super::file::{self, Sweep};
use crate::LabError;
use crate::overrides::Override;
use crate::preset::{self, Preset};
use crate::seeds::{fnv1a64, mix};
use crate::summary::CompareSpec;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// Runs (configuration × preset × replication) a sweep may hold.
pub const MAX_RUNS: usize = 10_000_000;

/// Format version of `plan.json`.
pub const PLAN_FORMAT: u32 = 1;

/// A preset a sweep runs, with the hash of its file as planned.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PlannedPreset {
    /// As the sweep file names it.
    pub name: String,
    /// The file (absolute).
    pub path: PathBuf,
    /// Its experiment id.
    pub id: String,
    /// FNV-1a 64 of the file: a run refuses a preset changed since the plan.
    pub fnv1a64: String,
}

/// One configuration: the overrides every preset runs with.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Configuration {
    /// Stable id (module docs).
    pub id: String,
    /// The run seed of its replications.
    pub run_seed: u64,
    /// Swept path → value (TOML syntax).
    pub values: BTreeMap<String, String>,
}

/// `plan.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Plan {
    /// Format version.
    pub format: u32,
    /// The sweep seed.
    pub sweep_seed: u64,
    /// Replications per configuration and preset.
    pub seeds: usize,
    /// Shards the runs are split into.
    pub shards: usize,
    /// The presets, in report order.
    pub presets: Vec<PlannedPreset>,
    /// Fixed overrides of every configuration.
    pub set: Vec<String>,
    /// The swept paths, sorted.
    pub parameters: Vec<String>,
    /// Comparisons reported per configuration.
    pub comparisons: Vec<CompareSpec>,
    /// Configurations in sweep order (grid order, then random sample order).
    pub configurations: Vec<Configuration>,
    /// FNV-1a 64 of this plan without the shard count and hashes: what the results depend
    /// on (merged outputs carry it, so they are the same for any shard count).
    pub content_hash: String,
    /// FNV-1a 64 of this plan with `plan_hash` empty: shard files carry it.
    pub plan_hash: String,
}

/// One unit of work: replication `replication` of preset `preset` in configuration
/// `config` (indices into the plan).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct RunKey {
    /// Configuration index.
    pub config: usize,
    /// Preset index.
    pub preset: usize,
    /// Replication.
    pub replication: u32,
}

/// The canonical form of a configuration's overrides (module docs).
pub fn canonical_form(values: &BTreeMap<String, String>) -> String {
    let mut s = String::from("brids-sweep-configuration/1\n");
    for (k, v) in values {
        s.push_str(&format!("{k}={v}\n"));
    }
    s
}

/// The id of a configuration with these overrides.
pub fn configuration_id(values: &BTreeMap<String, String>) -> String {
    format!("{:016x}", mix(fnv1a64(canonical_form(values).as_bytes())))
}

/// The run seed of configuration `id` in a sweep with seed `sweep_seed`.
pub fn configuration_seed(sweep_seed: u64, id: &str) -> u64 {
    mix(sweep_seed ^ fnv1a64(id.as_bytes()))
}

/// Every configuration of `sweep`: grid points (last path fastest) crossed with random
/// samples, fixed overrides included in each.
pub fn configurations(sweep: &Sweep) -> Vec<Configuration> {
    let seed = sweep.file.sweep.seed;
    let mut points: Vec<BTreeMap<String, String>> = vec![BTreeMap::new()];
    for (key, axis) in &sweep.grid {
        let values = file::grid_values(axis);
        points = points
            .into_iter()
            .flat_map(|p| {
                values.iter().map(move |v| {
                    let mut p = p.clone();
                    p.insert(key.clone(), v.to_string());
                    p
                })
            })
            .collect();
    }
    if sweep.samples > 0 {
        points = points
            .into_iter()
            .flat_map(|p| {
                (0..sweep.samples).map(move |i| {
                    let mut p = p.clone();
                    for (key, axis) in &sweep.random {
                        p.insert(
                            key.clone(),
                            file::random_value(seed, key, i, axis).to_string(),
                        );
                    }
                    p
                })
            })
            .collect();
    }
    points
        .into_iter()
        .map(|mut values| {
            for o in &sweep.set {
                values.insert(o.key.clone(), o.toml_value().to_string());
            }
            let id = configuration_id(&values);
            Configuration {
                run_seed: configuration_seed(seed, &id),
                id,
                values,
            }
        })
        .collect()
}

impl Configuration {
    /// The overrides of this configuration.
    pub fn overrides(&self) -> Vec<Override> {
        self.values
            .iter()
            .map(|(k, v)| Override {
                key: k.clone(),
                value: v.clone(),
            })
            .collect()
    }
}

impl Plan {
    fn hash_with(&self, f: impl FnOnce(&mut Plan)) -> String {
        let mut p = self.clone();
        p.content_hash.clear();
        p.plan_hash.clear();
        f(&mut p);
        let json = serde_json::to_vec(&p).expect("a plan serializes");
        format!("{:016x}", fnv1a64(&json))
    }

    /// Fills in both hashes.
    pub fn seal(&mut self) {
        self.content_hash = self.hash_with(|p| p.shards = 0);
        self.plan_hash = self.hash_with(|_| {});
    }

    /// How many runs the plan has.
    pub fn run_count(&self) -> usize {
        self.configurations.len() * self.presets.len() * self.seeds
    }

    /// Run k in plan order: configuration, then preset, then replication.
    pub fn run_key(&self, k: usize) -> RunKey {
        let per_config = self.presets.len() * self.seeds;
        RunKey {
            config: k / per_config,
            preset: (k % per_config) / self.seeds,
            replication: (k % self.seeds) as u32,
        }
    }

    /// The runs of shard `shard`: run k belongs to shard k mod shards (round robin, so
    /// shards get similar work).
    pub fn shard_runs(&self, shard: usize) -> Vec<RunKey> {
        (shard..self.run_count())
            .step_by(self.shards)
            .map(|k| self.run_key(k))
            .collect()
    }

    /// Loads preset `preset` with the overrides of configuration `config`.
    pub fn load_preset(&self, config: usize, preset: usize) -> Result<Preset, LabError> {
        let p = &self.presets[preset];
        preset::load(
            &p.path,
            &self.configurations[config].overrides(),
            &preset::repo_root(),
        )
    }

    /// Refuses to run when a preset file changed since the plan.
    pub fn check_presets(&self, dir: &Path) -> Result<(), LabError> {
        let problems: Vec<String> = self
            .presets
            .iter()
            .filter_map(|p| {
                let now = crate::limits::read_regular(&p.path, crate::limits::MAX_FILE_BYTES)
                    .map(|b| format!("{:016x}", fnv1a64(&b)))
                    .unwrap_or_else(|e| e.to_string());
                (now != p.fnv1a64).then(|| {
                    format!(
                        "preset {}: {} changed since the plan (plan again)",
                        p.name,
                        p.path.display()
                    )
                })
            })
            .collect();
        if problems.is_empty() {
            Ok(())
        } else {
            Err(LabError::Sweep {
                path: dir.to_path_buf(),
                problems,
            })
        }
    }
}

/// Plans `sweep` (read from `path`) into `shards` shards: finds the presets, loads every
/// configuration of every preset (so a bad `--set` path is found now, not on the
/// cluster), checks the comparisons' ids.
pub fn plan(sweep: &Sweep, path: &Path, shards: usize) -> Result<Plan, LabError> {
    let invalid = |problems: Vec<String>| LabError::Sweep {
        path: path.to_path_buf(),
        problems,
    };
    let configurations = configurations(sweep);
    let runs = configurations.len() * sweep.file.sweep.presets.len() * sweep.file.sweep.seeds;
    if runs > MAX_RUNS {
        return Err(invalid(vec![format!(
            "configurations × presets × seeds = {runs} runs exceeds the limit of {MAX_RUNS}"
        )]));
    }
    if shards == 0 || shards > runs.max(1) {
        return Err(LabError::Usage(format!(
            "--shards {shards}: must be in 1..={} (the sweep's runs)",
            runs.max(1)
        )));
    }
    let (presets, mut problems) = planned_presets(sweep);
    if !problems.is_empty() {
        return Err(invalid(problems));
    }
    let ids: Vec<&str> = presets.iter().map(|p| p.id.as_str()).collect();
    for (i, p) in ids.iter().enumerate() {
        if ids[..i].contains(p) {
            problems.push(format!("sweep.presets: experiment id `{p}` appears twice"));
        }
    }
    for (i, c) in sweep.file.compare.iter().enumerate() {
        for id in [&c.a, &c.b] {
            if !ids.contains(&id.as_str()) {
                problems.push(format!(
                    "compare[{i}]: `{id}` is not an experiment of the sweep ({})",
                    ids.join(", ")
                ));
            }
        }
    }
    let mut plan = Plan {
        format: PLAN_FORMAT,
        sweep_seed: sweep.file.sweep.seed,
        seeds: sweep.file.sweep.seeds,
        shards,
        presets,
        set: sweep.set.iter().map(|o| o.to_string()).collect(),
        parameters: sweep
            .grid
            .iter()
            .chain(&sweep.random)
            .map(|(k, _)| k.clone())
            .collect(),
        comparisons: sweep.file.compare.clone(),
        configurations,
        content_hash: String::new(),
        plan_hash: String::new(),
    };
    plan.parameters.sort();
    check_configurations(&plan, &mut problems);
    if !problems.is_empty() {
        return Err(invalid(problems));
    }
    plan.seal();
    Ok(plan)
}

/// The sweep's presets, found, loaded with the fixed overrides and hashed; the problems of
/// those that fail, named by their place in `sweep.presets`.
fn planned_presets(sweep: &Sweep) -> (Vec<PlannedPreset>, Vec<String>) {
    let root = preset::repo_root();
    let mut presets = Vec::new();
    let mut problems = Vec::new();
    for (i, name) in sweep.file.sweep.presets.iter().enumerate() {
        match preset::find_preset(name, &root).and_then(|p| {
            let bytes =
                crate::limits::read_regular(&p, crate::limits::MAX_FILE_BYTES).map_err(|e| {
                    LabError::Io {
                        path: p.clone(),
                        source: e,
                    }
                })?;
            let loaded = preset::load(&p, &sweep.set, &root)?;
            Ok(PlannedPreset {
                name: name.clone(),
                // absolute, or a built-in path (`brids_env::shipped`)
                path: match brids_env::shipped::built_in(&p) {
                    Some(_) => p,
                    None => std::path::absolute(&p).unwrap_or(p),
                },
                id: loaded.id().to_string(),
                fnv1a64: format!("{:016x}", fnv1a64(&bytes)),
            })
        }) {
            Ok(p) => presets.push(p),
            Err(e) => problems.push(format!("sweep.presets[{i}]: {e}")),
        }
    }
    (presets, problems)
}

/// Every configuration loads with every preset, and no two are the same.
fn check_configurations(plan: &Plan, problems: &mut Vec<String>) {
    let mut seen: BTreeMap<&str, usize> = BTreeMap::new();
    for (c, conf) in plan.configurations.iter().enumerate() {
        if let Some(first) = seen.insert(&conf.id, c) {
            problems.push(format!(
                "configurations {first} and {c} are the same ({})",
                canonical_form(&conf.values)
                    .lines()
                    .skip(1)
                    .collect::<Vec<_>>()
                    .join(" ")
            ));
            continue;
        }
        for p in 0..plan.presets.len() {
            if let Err(e) = plan.load_preset(c, p) {
                problems.push(format!(
                    "configuration {} with preset {}: {e}",
                    conf.id, plan.presets[p].name
                ));
                if problems.len() >= 20 {
                    problems.push("(further problems not listed)".into());
                    return;
                }
            }
        }
    }
}

/// Reads `DIR/plan.json`, checking its hash.
pub fn read(dir: &Path) -> Result<Plan, LabError> {
    let path = dir.join("plan.json");
    let bad = |m: String| LabError::Sweep {
        path: path.clone(),
        problems: vec![m],
    };
    let bytes = crate::limits::read_regular(&path, crate::limits::MAX_LARGE_FILE_BYTES)
        .map_err(|e| bad(format!("{e} (is {} a planned sweep?)", dir.display())))?;
    let plan: Plan = serde_json::from_slice(&bytes).map_err(|e| bad(e.to_string()))?;
    let mut check = plan.clone();
    check.seal();
    if check.plan_hash != plan.plan_hash || check.content_hash != plan.content_hash {
        return Err(bad(
            "its hashes do not match its content (edited by hand?)".into()
        ));
    }
    Ok(plan)
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::Path;

    fn sweep(grid: &str, samples: usize) -> Sweep {
        let text = format!(
            "[sweep]\npresets = [\"A\"]\nseeds = 2\nseed = 9\nset = [\"experiment.episodes=2\"]\n\
             [grid]\n{grid}\n[random]\nsamples = {samples}\n\
             [random.params]\n\"learner.gamma\" = {{ from = 0.8, to = 0.99 }}\n"
        );
        file::parse(&text, Path::new("s.toml")).unwrap()
    }

    #[test]
    fn canonical_form_by_hand() {
        let mut v = BTreeMap::new();
        v.insert("b".to_string(), "\"x\"".to_string());
        v.insert("a".to_string(), "1".to_string());
        assert_eq!(
            canonical_form(&v),
            "brids-sweep-configuration/1\na=1\nb=\"x\"\n"
        );
        assert_eq!(
            configuration_id(&v),
            format!(
                "{:016x}",
                mix(fnv1a64(b"brids-sweep-configuration/1\na=1\nb=\"x\"\n"))
            )
        );
    }

    #[test]
    fn adding_configurations_keeps_every_other_id_and_seed() {
        let small = configurations(&sweep("\"learner.epsilon.start\" = [0.1, 0.3]", 2));
        let big = configurations(&sweep(
            "\"learner.epsilon.start\" = [0.1, 0.3, 0.5]\n\"learner.alpha.floor\" = [0.6]",
            3,
        ));
        assert_eq!((small.len(), big.len()), (4, 9));
        // The alpha floor 0.6 is a new path: the small sweep's configurations are not in
        // the big one. Without it, every small configuration is in the big sweep whole.
        let big = configurations(&sweep("\"learner.epsilon.start\" = [0.1, 0.5, 0.3]", 3));
        for c in &small {
            let same = big.iter().find(|b| b.id == c.id).expect("kept");
            assert_eq!(same, c);
            assert_eq!(c.run_seed, configuration_seed(9, &c.id));
        }
        // Ids are distinct, and a configuration's id names its values.
        let mut ids: Vec<&str> = big.iter().map(|c| c.id.as_str()).collect();
        ids.sort_unstable();
        ids.dedup();
        assert_eq!(ids.len(), 9);
        assert!(big.iter().all(|c| c.id == configuration_id(&c.values)));
        assert!(big.iter().all(|c| c.values["experiment.episodes"] == "2"));
    }

    #[test]
    fn runs_are_dealt_round_robin() {
        let preset = |id: &str| PlannedPreset {
            name: id.into(),
            path: PathBuf::from(id),
            id: id.into(),
            fnv1a64: String::new(),
        };
        let conf = |id: &str| Configuration {
            id: id.into(),
            run_seed: 0,
            values: BTreeMap::new(),
        };
        let plan = Plan {
            format: PLAN_FORMAT,
            sweep_seed: 1,
            seeds: 3,
            shards: 4,
            presets: vec![preset("A"), preset("B")],
            set: vec![],
            parameters: vec![],
            comparisons: vec![],
            configurations: vec![conf("c0"), conf("c1")],
            content_hash: String::new(),
            plan_hash: String::new(),
        };
        // 2 configurations × 2 presets × 3 seeds = 12 runs; run k = (k / 6, k % 6 / 3, k % 3).
        assert_eq!(plan.run_count(), 12);
        let key = |config, preset, replication| RunKey {
            config,
            preset,
            replication,
        };
        assert_eq!(plan.run_key(7), key(1, 0, 1));
        // Shard 1 of 4 holds runs 1, 5, 9.
        assert_eq!(
            plan.shard_runs(1),
            [key(0, 0, 1), key(0, 1, 2), key(1, 1, 0)]
        );
        let all: usize = (0..4).map(|s| plan.shard_runs(s).len()).sum();
        assert_eq!(all, 12);
    }
}
