//! The posterior predictive check (`brids model check`): the data's summary statistics
//! against their distribution over simulated copies of the data under one beetle.
//!
//! For each statistic of the data: the observed value, the simulated median and 90 %
//! band (5th to 95th percentile), the observed value's quantile among the simulated
//! ones (mid-rank: ties count half), and a verdict. A scalar statistic is checked as it
//! is; a sample statistic twice: its mean, and its Wasserstein-1 distance to all the
//! simulated samples pooled (the observed distance against each copy's own; only a
//! large distance is a misfit, so that row is one-sided). Two-sided rows are `low` below
//! the 5th and `high` above the 95th percentile, the distance row `far` above the 95th;
//! a statistic no copy produced is `not simulated`.

use super::data::read_data;
use super::obs::{DataSet, EpisodeObs, TrajectoryObs};
use super::sim_data::{summaries, trajectory_obs};
use super::stats::{Summaries, wasserstein1};
use crate::LabError;
use crate::experiment::Experiment;
use crate::overrides::Override;
use crate::preset::{self, Preset};
use rayon::prelude::*;
use serde::Serialize;
use std::collections::{BTreeMap, BTreeSet};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};

/// How a check runs.
#[derive(Debug, Clone)]
pub struct CheckOptions {
    /// Simulated copies of the data (default 200).
    pub sims: usize,
    /// Run seed of the first copy; copy i runs under `seed + i`.
    pub seed: u64,
    /// The beetle to check (`--beetle FILE`), applied to every preset.
    pub beetle: Option<PathBuf>,
    /// Further `--set` overrides, after the beetle's.
    pub set: Vec<Override>,
    /// Where presets are looked up (the repository root).
    pub root: PathBuf,
    /// Worker threads (0 = one per core). Results do not depend on it.
    pub threads: usize,
}

/// One experiment to simulate per copy: its world, and per replication the episodes the
/// data observed and those they have trajectories of.
struct CopyPlan {
    experiment: Experiment,
    episodes: Vec<BTreeSet<u32>>,
    trajectories: BTreeSet<u32>,
}

/// Per (data set, replication), the episodes observed.
type Replications = BTreeMap<(usize, Option<u32>), BTreeSet<u32>>;

/// The plans of `data`: per experiment, the episodes observed in each replication
/// (episodes without a replication are one), as the fit groups them (its
/// `simulate::plan`; this local grouping stands in for it until the two meet), plus the
/// episodes the data have trajectories of (one replication where the data have only
/// poses).
fn copy_plans(data: &[DataSet], opts: &CheckOptions) -> Result<Vec<CopyPlan>, LabError> {
    let mut overrides = match &opts.beetle {
        Some(b) => super::beetle_file::beetle_overrides(b)?,
        None => Vec::new(),
    };
    overrides.extend(opts.set.iter().cloned());
    let preset_of = |id: &str| -> Result<Preset, LabError> {
        let path = preset::find_preset(id, &opts.root)?;
        preset::load(&path, &overrides, &opts.root)
    };
    let mut traj: BTreeMap<String, BTreeSet<u32>> = BTreeMap::new();
    for t in data.iter().flat_map(|d| &d.trajectories) {
        traj.entry(t.experiment.clone())
            .or_default()
            .insert(t.episode);
    }
    // Per experiment: per replication (in the data's order), the episodes observed.
    let mut groups: BTreeMap<String, Replications> = BTreeMap::new();
    for (k, d) in data.iter().enumerate() {
        for e in &d.episodes {
            groups
                .entry(e.experiment.clone())
                .or_default()
                .entry((k, e.replication))
                .or_default()
                .insert(e.episode);
        }
    }
    let mut plans = Vec::new();
    for (id, reps) in groups {
        let trajectories = traj.remove(&id).unwrap_or_default();
        let episodes = reps.into_values().collect();
        plans.push(plan_of(&id, preset_of(&id)?, episodes, trajectories)?);
    }
    for (id, trajectories) in traj {
        plans.push(plan_of(
            &id,
            preset_of(&id)?,
            vec![BTreeSet::new()],
            trajectories,
        )?);
    }
    Ok(plans)
}

/// The plan of experiment `id`; an episode beyond the preset's is an error.
fn plan_of(
    id: &str,
    preset: Preset,
    episodes: Vec<BTreeSet<u32>>,
    trajectories: BTreeSet<u32>,
) -> Result<CopyPlan, LabError> {
    let n = preset.episodes() as u32;
    let all = episodes.iter().flatten().chain(&trajectories);
    if let Some(bad) = all.copied().find(|e| *e == 0 || *e > n) {
        return Err(LabError::Usage(format!(
            "experiment {id}: the data hold episode {bad}, the preset {} has episodes 1..={n}",
            preset.path.display()
        )));
    }
    Ok(CopyPlan {
        experiment: Experiment::new(&preset)?,
        episodes,
        trajectories,
    })
}

/// One simulated copy of the data under run seed `seed`.
fn copy(plans: &[CopyPlan], seed: u64) -> Result<DataSet, LabError> {
    let mut episodes: Vec<EpisodeObs> = Vec::new();
    let mut trajectories: Vec<TrajectoryObs> = Vec::new();
    for p in plans {
        for (r, keep) in p.episodes.iter().enumerate() {
            let r = r as u32;
            if p.trajectories.is_empty() {
                let recs = p.experiment.replicate(seed, r)?;
                episodes.extend(
                    recs.iter()
                        .filter(|x| keep.contains(&x.episode))
                        .map(EpisodeObs::from_record),
                );
                continue;
            }
            for (rec, t) in p.experiment.replicate_recorded(seed, r)? {
                if keep.contains(&rec.episode) {
                    episodes.push(EpisodeObs::from_record(&rec));
                }
                if p.trajectories.contains(&rec.episode) {
                    trajectories.push(trajectory_obs(&rec, &t));
                }
            }
        }
    }
    Ok(DataSet {
        name: format!("copy {seed}"),
        source: PathBuf::from(format!("simulated:seed={seed}")),
        imported: false,
        episodes,
        trajectories,
    })
}

/// Runs the check of `data` (every copy in parallel on the current rayon pool; the same
/// result for any number of threads). `progress` counts finished copies.
pub fn run_check(
    data: &[DataSet],
    opts: &CheckOptions,
    progress: Option<&AtomicUsize>,
) -> Result<CheckReport, LabError> {
    if opts.sims < 2 {
        return Err(LabError::Usage(format!(
            "--sims {}: at least 2 copies are needed",
            opts.sims
        )));
    }
    let plans = copy_plans(data, opts)?;
    let sims: Vec<Summaries> = crate::run::pool(opts.threads)?.install(|| {
        (0..opts.sims as u64)
            .into_par_iter()
            .map(|i| {
                let s = copy(&plans, opts.seed.wrapping_add(i)).map(|c| summaries(&c));
                if let Some(p) = progress {
                    p.fetch_add(1, Ordering::Relaxed);
                }
                s
            })
            .collect::<Result<_, _>>()
    })?;
    Ok(CheckReport {
        data: data.iter().map(DataInfo::of).collect(),
        beetle: opts.beetle.clone(),
        simulations: opts.sims,
        seed: opts.seed,
        stats: compare(&observed(data), &sims),
    })
}

/// The verdict on one statistic.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Verdict {
    /// Inside the simulated 90 % band.
    Consistent,
    /// Below the 5th percentile.
    Low,
    /// Above the 95th percentile.
    High,
    /// A distribution farther from the simulated one than 95 % of the copies are.
    Far,
    /// No simulated copy has this statistic.
    NotSimulated,
}

impl Verdict {
    /// The word the table shows.
    pub fn name(self) -> &'static str {
        match self {
            Verdict::Consistent => "ok",
            Verdict::Low => "low",
            Verdict::High => "high",
            Verdict::Far => "far",
            Verdict::NotSimulated => "not simulated",
        }
    }
}

/// One row of the check.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct StatCheck {
    /// The statistic (`success/B`, `iterations/A (mean)`, `iterations/A (W1)`).
    pub name: String,
    /// Its value in the data.
    pub observed: f64,
    /// Median over the simulated copies (`None` when not simulated).
    pub median: Option<f64>,
    /// 5th percentile.
    pub q05: Option<f64>,
    /// 95th percentile.
    pub q95: Option<f64>,
    /// Fraction of copies below the observed value, ties counted half.
    pub quantile: Option<f64>,
    /// The verdict.
    pub verdict: Verdict,
}

/// The whole check.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CheckReport {
    /// The data sets, as read (`imported` marks data brids did not write).
    pub data: Vec<DataInfo>,
    /// The beetle file checked.
    pub beetle: Option<PathBuf>,
    /// Simulated copies.
    pub simulations: usize,
    /// The run seed of the first copy (copy i uses seed + i).
    pub seed: u64,
    /// One row per statistic, in the data's order.
    pub stats: Vec<StatCheck>,
}

/// A data set as the report names it.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct DataInfo {
    /// Its name.
    pub name: String,
    /// Where it was read.
    pub source: PathBuf,
    /// Imported (not written by brids).
    pub imported: bool,
    /// Episodes.
    pub episodes: usize,
    /// Trajectories.
    pub trajectories: usize,
}

impl DataInfo {
    /// The description of `ds`.
    pub fn of(ds: &DataSet) -> Self {
        DataInfo {
            name: ds.name.clone(),
            source: ds.source.clone(),
            imported: ds.imported,
            episodes: ds.episodes.len(),
            trajectories: ds.trajectories.len(),
        }
    }
}

/// The `p`-quantile (0..=1) of sorted `v` by linear interpolation between order
/// statistics (type 7, as R's and NumPy's default).
pub fn quantile(sorted: &[f64], p: f64) -> f64 {
    let h = (sorted.len() - 1) as f64 * p;
    let (lo, hi) = (h.floor() as usize, h.ceil() as usize);
    sorted[lo] + (h - lo as f64) * (sorted[hi] - sorted[lo])
}

/// The row of a statistic observed at `observed` and simulated at `sims`.
fn row(name: String, observed: f64, sims: &[f64], one_sided: bool) -> StatCheck {
    if sims.is_empty() {
        return StatCheck {
            name,
            observed,
            median: None,
            q05: None,
            q95: None,
            quantile: None,
            verdict: Verdict::NotSimulated,
        };
    }
    let mut v = sims.to_vec();
    v.sort_by(f64::total_cmp);
    let below = v.iter().filter(|x| **x < observed).count() as f64;
    let ties = v.iter().filter(|x| **x == observed).count() as f64;
    let q = (below + ties / 2.0) / v.len() as f64;
    let verdict = match (q < 0.05, q > 0.95) {
        (_, true) if one_sided => Verdict::Far,
        (true, _) if !one_sided => Verdict::Low,
        (_, true) => Verdict::High,
        _ => Verdict::Consistent,
    };
    StatCheck {
        name,
        observed,
        median: Some(quantile(&v, 0.5)),
        q05: Some(quantile(&v, 0.05)),
        q95: Some(quantile(&v, 0.95)),
        quantile: Some(q),
        verdict,
    }
}

fn mean(v: &[f64]) -> f64 {
    v.iter().sum::<f64>() / v.len() as f64
}

/// Compares the data's statistics with those of the simulated copies: one row per
/// scalar, two per sample statistic (see the module docs), in the data's order.
pub fn compare(observed: &Summaries, sims: &[Summaries]) -> Vec<StatCheck> {
    let mut out = Vec::new();
    for (name, value) in &observed.scalars {
        let s: Vec<f64> = sims.iter().filter_map(|s| s.scalar(name)).collect();
        out.push(row(name.clone(), *value, &s, false));
    }
    for (name, values) in &observed.samples {
        if values.is_empty() {
            continue;
        }
        let per_copy: Vec<&[f64]> = sims
            .iter()
            .filter_map(|s| s.sample(name))
            .filter(|v| !v.is_empty())
            .collect();
        let means: Vec<f64> = per_copy.iter().map(|v| mean(v)).collect();
        out.push(row(format!("{name} (mean)"), mean(values), &means, false));
        let pooled: Vec<f64> = per_copy.iter().flat_map(|v| v.iter().copied()).collect();
        let observed_w1 = wasserstein1(values, &pooled).unwrap_or(f64::NAN);
        let w1s: Vec<f64> = per_copy
            .iter()
            .filter_map(|v| wasserstein1(v, &pooled))
            .collect();
        if !pooled.is_empty() {
            out.push(row(format!("{name} (W1)"), observed_w1, &w1s, true));
        }
    }
    out
}

/// All of `data` as one data set (for statistics over every source).
pub fn merged(data: &[DataSet]) -> DataSet {
    DataSet {
        name: data
            .iter()
            .map(|d| d.name.as_str())
            .collect::<Vec<_>>()
            .join("+"),
        source: data.first().map(|d| d.source.clone()).unwrap_or_default(),
        imported: data.iter().any(|d| d.imported),
        episodes: data.iter().flat_map(|d| d.episodes.clone()).collect(),
        trajectories: data.iter().flat_map(|d| d.trajectories.clone()).collect(),
    }
}

/// Reads each `--data` argument: `PATH`, or `EXPERIMENT=PATH` to name the preset of a
/// pose file (or to insist on it).
pub fn read_all(args: &[String]) -> Result<Vec<DataSet>, LabError> {
    args.iter()
        .map(|a| match a.split_once('=') {
            Some((exp, path)) if !exp.contains(['/', '.']) => read_data(Path::new(path), Some(exp)),
            _ => read_data(Path::new(a), None),
        })
        .collect()
}

/// The observed statistics of `data`.
pub fn observed(data: &[DataSet]) -> Summaries {
    summaries(&merged(data))
}

/// The terminal table of a report.
pub fn table(r: &CheckReport) -> String {
    let mut s = String::new();
    for d in &r.data {
        let _ = writeln!(
            s,
            "data {}: {} episodes, {} trajectories{} ({})",
            d.name,
            d.episodes,
            d.trajectories,
            if d.imported { ", imported" } else { "" },
            d.source.display()
        );
    }
    let _ = writeln!(
        s,
        "{} simulated copies, seeds {}..{}\n",
        r.simulations,
        r.seed,
        r.seed + r.simulations as u64
    );
    let w = r
        .stats
        .iter()
        .map(|c| c.name.len())
        .max()
        .unwrap_or(9)
        .max(9);
    let _ = writeln!(
        s,
        "{:<w$}  {:>10}  {:>10}  {:>23}  {:>8}  verdict",
        "statistic", "observed", "median", "90 % band", "quantile"
    );
    let num = |v: Option<f64>| v.map_or("-".to_string(), |v| format!("{v:.4}"));
    for c in &r.stats {
        let band = match (c.q05, c.q95) {
            (Some(a), Some(b)) => format!("{a:.4} .. {b:.4}"),
            _ => "-".into(),
        };
        let _ = writeln!(
            s,
            "{:<w$}  {:>10.4}  {:>10}  {:>23}  {:>8}  {}",
            c.name,
            c.observed,
            num(c.median),
            band,
            c.quantile.map_or("-".into(), |q| format!("{q:.3}")),
            c.verdict.name()
        );
    }
    let bad = r
        .stats
        .iter()
        .filter(|c| c.verdict != Verdict::Consistent)
        .count();
    let _ = writeln!(
        s,
        "\n{} of {} statistics outside the 90 % band",
        bad,
        r.stats.len()
    );
    s
}

/// The check as an SVG: one row per statistic on its own axis, the simulated 90 % band
/// as a bar, the median as a tick, the observed value as a dot (red when outside).
pub fn svg(r: &CheckReport) -> String {
    use crate::plot::{Svg, fixed};
    let (left, width, row_h) = (260.0, 360.0, 22.0);
    let height = 50.0 + row_h * r.stats.len() as f64;
    let mut svg = Svg::new(left + width + 40.0, height, 12);
    svg.rect(0, 0, left + width + 40.0, height)
        .attr("fill", "white")
        .end();
    svg.text(10, 20)
        .attr("font-weight", "bold")
        .content(format!(
            "Posterior predictive check: {} copies (band 5-95 %, tick median, dot observed)",
            r.simulations
        ));
    for (k, c) in r.stats.iter().enumerate() {
        let y = 40.0 + row_h * k as f64;
        svg.text(left - 8.0, fixed(y + 4.0, 1))
            .attr("text-anchor", "end")
            .content(&c.name);
        let vals: Vec<f64> = [Some(c.observed), c.q05, c.q95]
            .into_iter()
            .flatten()
            .filter(|v| v.is_finite())
            .collect();
        let (lo, hi) = vals
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
                (a.min(*v), b.max(*v))
            });
        let pad = ((hi - lo) * 0.1).max(1e-9);
        let x = |v: f64| left + 10.0 + (v - lo + pad) / (hi - lo + 2.0 * pad) * (width - 20.0);
        svg.line(left, fixed(y, 1), left + width, fixed(y, 1))
            .attr("stroke", "#ddd")
            .end();
        if let (Some(a), Some(b), Some(m)) = (c.q05, c.q95, c.median) {
            svg.rect(
                fixed(x(a), 1),
                fixed(y - 5.0, 1),
                fixed((x(b) - x(a)).max(1.0), 1),
                10,
            )
            .attr("fill", "#9ecae1")
            .end();
            svg.line(
                fixed(x(m), 1),
                fixed(y - 7.0, 1),
                fixed(x(m), 1),
                fixed(y + 7.0, 1),
            )
            .attr("stroke", "#08519c")
            .attr("stroke-width", 2)
            .end();
        }
        if c.observed.is_finite() {
            let color = if c.verdict == Verdict::Consistent {
                "#222"
            } else {
                "#d62728"
            };
            svg.el("circle")
                .attr("cx", fixed(x(c.observed), 1))
                .attr("cy", fixed(y, 1))
                .attr("r", 4)
                .attr("fill", color)
                .end();
        }
        svg.text(left + width + 4.0, fixed(y + 4.0, 1))
            .content(c.verdict.name());
    }
    svg.finish()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quantiles_and_verdicts_by_hand() {
        // Simulated 1..=21 (21 copies). Type-7 quantiles: median at h = 10 → 11;
        // 5th percentile h = 1 → 2; 95th h = 19 → 20.
        let sims: Vec<f64> = (1..=21).map(f64::from).collect();
        let r = row("x".into(), 11.0, &sims, false);
        assert_eq!(
            (r.median, r.q05, r.q95),
            (Some(11.0), Some(2.0), Some(20.0))
        );
        // 10 below, 1 tie: (10 + 0.5) / 21 = 0.5.
        assert_eq!(r.quantile, Some(0.5));
        assert_eq!(r.verdict, Verdict::Consistent);
        // 0.5 is below all: quantile 0 → low; 30 above all → high (far one-sided).
        assert_eq!(row("x".into(), 0.5, &sims, false).verdict, Verdict::Low);
        assert_eq!(row("x".into(), 30.0, &sims, false).verdict, Verdict::High);
        assert_eq!(row("x".into(), 30.0, &sims, true).verdict, Verdict::Far);
        // One-sided: a small distance is never a misfit.
        assert_eq!(
            row("x".into(), 0.5, &sims, true).verdict,
            Verdict::Consistent
        );
        assert_eq!(
            row("x".into(), 1.0, &[], false).verdict,
            Verdict::NotSimulated
        );
    }

    #[test]
    fn samples_get_a_mean_row_and_a_distance_row() {
        let mut obs = Summaries::default();
        obs.push_scalar("success/B", 0.5);
        obs.push_sample("iterations/B", vec![10.0, 30.0]);
        let mut a = Summaries::default();
        a.push_scalar("success/B", 0.25);
        a.push_sample("iterations/B", vec![10.0, 20.0]);
        let mut b = Summaries::default();
        b.push_scalar("success/B", 0.75);
        b.push_sample("iterations/B", vec![20.0, 30.0]);
        let rows = compare(&obs, &[a, b]);
        let names: Vec<&str> = rows.iter().map(|r| r.name.as_str()).collect();
        assert_eq!(
            names,
            ["success/B", "iterations/B (mean)", "iterations/B (W1)"]
        );
        // Means: observed 20, copies 15 and 25 → one below: quantile 1/2.
        assert_eq!(rows[1].observed, 20.0);
        assert_eq!(rows[1].quantile, Some(0.5));
        // Pooled {10, 20, 20, 30}. Observed {10, 30}: F_obs − F_pool is 1/2 − 1/4 on
        // [10, 20) and 1/2 − 3/4 on [20, 30): W1 = 10/4 + 10/4 = 5. Copy {10, 20}:
        // |1/2 − 1/4|·10 + |1 − 3/4|·10 = 5; copy {20, 30}: 5 likewise.
        assert_eq!(rows[2].observed, 5.0);
        assert_eq!(rows[2].median, Some(5.0));
        assert_eq!(rows[2].quantile, Some(0.5));
    }

    #[test]
    fn the_copy_under_the_datas_own_seed_is_the_data() {
        // Data: replication 0 of A under run seed 7, episodes 2..=4, with the trajectory
        // of episode 3. The copy under seed 7 runs that same replication (recording
        // does not touch the world's random streams): the same episodes and trajectory.
        let root = crate::preset::repo_root();
        let path = preset::find_preset("A", &root).unwrap();
        let exp = Experiment::new(&preset::load(&path, &[], &root).unwrap()).unwrap();
        let recorded = exp.replicate_recorded(7, 0).unwrap();
        let plain = exp.replicate(7, 0).unwrap();
        assert!(recorded.iter().map(|(r, _)| r).eq(plain.iter()));
        let data = DataSet {
            name: "d".into(),
            source: "d".into(),
            imported: false,
            episodes: plain
                .iter()
                .filter(|r| (2..=4).contains(&r.episode))
                .map(EpisodeObs::from_record)
                .collect(),
            trajectories: vec![trajectory_obs(&recorded[2].0, &recorded[2].1)],
        };
        let mut opts = CheckOptions {
            sims: 2,
            seed: 7,
            beetle: None,
            set: Vec::new(),
            root,
            threads: 1,
        };
        let plans = copy_plans(std::slice::from_ref(&data), &opts).unwrap();
        let same = copy(&plans, 7).unwrap();
        assert_eq!(
            (&same.episodes, &same.trajectories),
            (&data.episodes, &data.trajectories)
        );
        let other = copy(&plans, 8).unwrap();
        let eps: Vec<u32> = other.episodes.iter().map(|e| e.episode).collect();
        assert_eq!(eps, [2, 3, 4]);
        assert_eq!(other.trajectories[0].episode, 3);
        // An episode the preset does not have (A has 30) is refused.
        let mut bad = data.clone();
        bad.episodes[0].episode = 31;
        opts.seed = 1;
        let e = copy_plans(&[bad], &opts).err().unwrap().to_string();
        assert!(e.contains("experiment A: the data hold episode 31"), "{e}");
    }
}
