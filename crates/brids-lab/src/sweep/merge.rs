//! Merging a sweep's shards into `sweep.csv`, `sweep.json`, `report.md` and `sweep.svg`.
//!
//! The outputs depend on the plan's content hash and the records only, never on the shard
//! count, so a sweep run in 1 shard or 100, here or on a cluster, merges to the same bytes.

use super::plan::Plan;
use super::shard::{self, RunRecords};
use crate::record::{EpisodeRecord, write_atomic};
use crate::summary::{self, ExperimentComparison, ExperimentSummary};
use crate::{Experiment, LabError};
use serde::Serialize;
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::Path;

/// One configuration's results.
#[derive(Debug, Clone, Serialize)]
pub struct ConfigResult {
    /// Configuration id.
    pub id: String,
    /// Its run seed.
    pub run_seed: u64,
    /// Path → value.
    pub values: BTreeMap<String, String>,
    /// One summary per preset, in plan order.
    pub experiments: Vec<ExperimentSummary>,
    /// One per configured comparison.
    pub comparisons: Vec<ExperimentComparison>,
}

/// `sweep.json`.
#[derive(Debug, Clone, Serialize)]
pub struct SweepResult {
    /// The plan's content hash (the same for any shard count).
    pub content_hash: String,
    /// The sweep seed.
    pub sweep_seed: u64,
    /// Seeds per configuration.
    pub seeds: usize,
    /// Swept paths.
    pub parameters: Vec<String>,
    /// Configurations in plan order.
    pub configurations: Vec<ConfigResult>,
}

type RunMap = BTreeMap<(String, String, u32), Vec<EpisodeRecord>>;

/// Reads every shard, refusing missing ones, shards of another plan and duplicate runs.
fn collect(dir: &Path, plan: &Plan) -> Result<RunMap, LabError> {
    let mut problems = Vec::new();
    let mut runs: RunMap = BTreeMap::new();
    let mut checks = shard::PlanChecks::default();
    for i in 0..plan.shards {
        match shard::read(dir, plan, i, &mut checks) {
            Ok(f) => {
                for RunRecords {
                    config,
                    experiment,
                    replication,
                    records,
                } in f.runs
                {
                    let key = (config, experiment, replication);
                    let name = format!("{}/{}/r{}", key.0, key.1, key.2);
                    if let std::collections::btree_map::Entry::Vacant(v) = runs.entry(key) {
                        v.insert(records);
                    } else {
                        problems.push(format!("shard {i}: run {name} appears twice"));
                    }
                }
            }
            Err(LabError::Sweep { problems: p, path }) => {
                problems.extend(p.into_iter().map(|m| format!("{}: {m}", path.display())));
            }
            Err(e) => return Err(e),
        }
    }
    let expected = plan.run_count();
    if problems.is_empty() && runs.len() != expected {
        problems.push(format!(
            "the shards hold {} runs, the plan has {expected}",
            runs.len()
        ));
    }
    let (states, _) = shard::states(dir, plan)?;
    let todo: Vec<usize> = ["missing", "failed", "damaged"]
        .iter()
        .flat_map(|k| states.get(k).cloned().unwrap_or_default())
        .collect();
    if !todo.is_empty() {
        problems.push(format!(
            "{} of {} shards are not done: run `brids sweep run {}` (or `brids sweep \
             submit` on a Slurm cluster), then merge again",
            todo.len(),
            plan.shards,
            dir.display()
        ));
    }
    if problems.is_empty() {
        Ok(runs)
    } else {
        Err(LabError::Sweep {
            path: dir.to_path_buf(),
            problems,
        })
    }
}

/// Summaries and comparisons of every configuration.
pub fn results(dir: &Path, plan: &Plan) -> Result<SweepResult, LabError> {
    let runs = collect(dir, plan)?;
    let mut configurations = Vec::new();
    for (c, conf) in plan.configurations.iter().enumerate() {
        let mut by_exp: BTreeMap<String, Vec<&EpisodeRecord>> = BTreeMap::new();
        let mut experiments = Vec::new();
        for (p, pp) in plan.presets.iter().enumerate() {
            let mut recs: Vec<&EpisodeRecord> = Vec::new();
            for r in 0..plan.seeds as u32 {
                let run = runs
                    .get(&(conf.id.clone(), pp.id.clone(), r))
                    .ok_or_else(|| LabError::Sweep {
                        path: dir.to_path_buf(),
                        problems: vec![format!("no shard holds run {}/{}/r{r}", conf.id, pp.id)],
                    })?;
                recs.extend(run);
            }
            let meta = Experiment::new(&plan.load_preset(c, p)?)?.meta();
            experiments.push(summary::summarise(meta, &recs));
            by_exp.insert(pp.id.clone(), recs);
        }
        let comparisons = plan
            .comparisons
            .iter()
            .filter_map(|s| {
                let (a, b) = (by_exp.get(&s.a)?, by_exp.get(&s.b)?);
                let mut cmp = summary::compare_records(&s.a, a, &s.b, b, true)?;
                if !s.paired {
                    cmp.paired = None;
                }
                Some(cmp)
            })
            .collect();
        configurations.push(ConfigResult {
            id: conf.id.clone(),
            run_seed: conf.run_seed,
            values: conf.values.clone(),
            experiments,
            comparisons,
        });
    }
    Ok(SweepResult {
        content_hash: plan.content_hash.clone(),
        sweep_seed: plan.sweep_seed,
        seeds: plan.seeds,
        parameters: plan.parameters.clone(),
        configurations,
    })
}

/// The comparison's test the tables show: paired when configured and available.
fn shown(c: &ExperimentComparison) -> &crate::stats::Comparison {
    c.paired.as_ref().unwrap_or(&c.test)
}

/// `sweep.csv`: one row per configuration.
pub fn csv(res: &SweepResult) -> String {
    let mut head = vec!["config".to_string()];
    head.extend(res.parameters.iter().cloned());
    if let Some(first) = res.configurations.first() {
        for e in &first.experiments {
            let id = &e.meta.id;
            head.extend([
                format!("{id}.success_rate"),
                format!("{id}.ci_low"),
                format!("{id}.ci_high"),
            ]);
        }
        for c in &first.comparisons {
            let n = format!("{}-{}", c.b, c.a);
            head.extend([
                format!("{n}.difference"),
                format!("{n}.ci_low"),
                format!("{n}.ci_high"),
                format!("{n}.p_value"),
            ]);
        }
    }
    let mut w = csv::Writer::from_writer(Vec::new());
    w.write_record(&head).expect("writing to memory");
    for c in &res.configurations {
        let mut row = vec![c.id.clone()];
        row.extend(res.parameters.iter().map(|p| c.values[p].clone()));
        for e in &c.experiments {
            row.extend(
                [
                    e.success_rate,
                    e.reported_interval().0.low,
                    e.reported_interval().0.high,
                ]
                .map(|x| x.to_string()),
            );
        }
        for cmp in &c.comparisons {
            let t = shown(cmp);
            row.extend([t.difference, t.ci_low, t.ci_high, t.p_value].map(|x| x.to_string()));
        }
        w.write_record(&row).expect("writing to memory");
    }
    String::from_utf8(w.into_inner().expect("writing to memory")).expect("UTF-8 in, UTF-8 out")
}

/// `report.md`: the table of configurations.
pub fn report(res: &SweepResult) -> String {
    let mut s = format!(
        "# Sweep {}\n\nSweep seed {}, {} seeds per configuration and experiment, {} configurations.\n\
         Success rates with 95 % intervals over seeds (percentile bootstrap of replications; Wilson over episodes when a configuration has one seed); differences b − a of per-seed success rates \
         with bootstrap 95 % intervals and permutation p-values (paired by seed where configured).\n\n",
        res.content_hash,
        res.sweep_seed,
        res.seeds,
        res.configurations.len()
    );
    let Some(first) = res.configurations.first() else {
        return s;
    };
    let mut head: Vec<String> = vec!["config".into()];
    head.extend(res.parameters.iter().map(|p| format!("`{p}`")));
    head.extend(first.experiments.iter().map(|e| e.meta.id.clone()));
    head.extend(
        first
            .comparisons
            .iter()
            .map(|c| format!("{} − {}", c.b, c.a)),
    );
    let _ = writeln!(s, "| {} |", head.join(" | "));
    let _ = writeln!(s, "|{}", "---|".repeat(head.len()));
    for c in &res.configurations {
        let mut row = vec![format!("`{}`", &c.id[..8])];
        row.extend(res.parameters.iter().map(|p| c.values[p].clone()));
        row.extend(c.experiments.iter().map(|e| {
            format!(
                "{:.1} % [{:.1}, {:.1}]",
                100.0 * e.success_rate,
                100.0 * e.reported_interval().0.low,
                100.0 * e.reported_interval().0.high
            )
        }));
        row.extend(c.comparisons.iter().map(|cmp| {
            let t = shown(cmp);
            format!(
                "{:+.1} pp [{:+.1}, {:+.1}] p = {:.3}",
                100.0 * t.difference,
                100.0 * t.ci_low,
                100.0 * t.ci_high,
                t.p_value
            )
        }));
        let _ = writeln!(s, "| {} |", row.join(" | "));
    }
    s
}

/// Merges the shards of the sweep in `dir`: writes `sweep.csv`, `sweep.json` and
/// `report.md` there, `sweep.svg` when a swept path is numeric and `sweep-heatmap.svg`
/// for two swept paths (atomically, each).
pub fn merge(dir: &Path) -> Result<SweepResult, LabError> {
    let plan = super::plan::read(dir)?;
    let res = results(dir, &plan)?;
    write_atomic(&dir.join("sweep.csv"), csv(&res).as_bytes())?;
    let mut json = serde_json::to_string_pretty(&res).expect("results serialize");
    json.push('\n');
    write_atomic(&dir.join("sweep.json"), json.as_bytes())?;
    let mut md = report(&res);
    if let Some(svg) = super::figures::svg(&res) {
        write_atomic(&dir.join("sweep.svg"), svg.as_bytes())?;
        md.push_str("\n![each comparison against each swept parameter](sweep.svg)\n");
    }
    if let Some(svg) = super::figures::heatmap(&res) {
        write_atomic(&dir.join("sweep-heatmap.svg"), svg.as_bytes())?;
        md.push_str("\n![the two-parameter grid as a heat map](sweep-heatmap.svg)\n");
    }
    write_atomic(&dir.join("report.md"), md.as_bytes())?;
    Ok(res)
}
