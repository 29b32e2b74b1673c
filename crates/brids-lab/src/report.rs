//! `report.md` and the figures of a run: the paper's tables and figures beside ours.

use crate::paper::{self, Table1Row};
use crate::plot::{self, Axis, Bar, Mark, Panel, Series};
use crate::record::EpisodeRecord;
use crate::summary::{ExperimentComparison, ExperimentSummary};
use std::fmt::Write as _;

/// A figure file: name inside the run directory and its SVG text.
#[derive(Debug, Clone)]
pub struct Figure {
    /// File name (`fig11_A.svg`).
    pub file: String,
    /// What it shows (used as its caption in report.md).
    pub caption: String,
    /// The SVG document.
    pub svg: String,
}

fn pct(x: f64) -> String {
    format!("{:.1} %", 100.0 * x)
}

/// The paper's Fig. 11 (A) or Fig. 12 (B) for one replication: iterations and lap time per
/// episode, successes as dots and failures as crosses, with the paper's series (Tables 5
/// and 6) dashed. The paper's success marks did not survive text extraction, so its series
/// is drawn without them.
pub fn episode_figure(
    id: &str,
    replication: u32,
    episodes: &[EpisodeRecord],
    paper: Option<&Table1Row>,
) -> Figure {
    let marks: Vec<Mark> = episodes
        .iter()
        .map(|r| if r.success() { Mark::Dot } else { Mark::Cross })
        .collect();
    let seed = episodes.first().map(|r| r.seed).unwrap_or(0);
    let n = episodes.len().max(paper.map(|p| p.episodes).unwrap_or(0)) as f64;
    let mk = |label: &str, ours: Vec<(f64, f64)>, theirs: Option<Vec<(f64, f64)>>| {
        let ymax = ours
            .iter()
            .chain(theirs.iter().flatten())
            .map(|p| p.1)
            .fold(1.0, f64::max);
        let mut series = vec![Series {
            marks: Some(marks.clone()),
            ..Series::line(
                format!("brids r{replication} (● success, × failure)"),
                plot::PALETTE[0],
                ours,
            )
        }];
        if let Some(t) = theirs {
            series.push(Series {
                dashed: true,
                ..Series::line(
                    format!("paper ({})", paper.map_or("", |p| p.detail_table)),
                    "#777777",
                    t,
                )
            });
        }
        Panel {
            title: format!(
                "Experiment {id}: {label} per episode (replication {replication}, seed {seed})"
            ),
            x: Axis::new(0.5, n + 0.5, "episode"),
            y: Axis::new(0.0, ymax * 1.08, label),
            series,
        }
    };
    let iters: Vec<(f64, f64)> = episodes
        .iter()
        .map(|r| (f64::from(r.episode), f64::from(r.iterations)))
        .collect();
    let laps: Vec<(f64, f64)> = episodes
        .iter()
        .map(|r| (f64::from(r.episode), r.lap_time_s))
        .collect();
    let p_it = paper.map(|p| {
        p.episode_iterations
            .iter()
            .enumerate()
            .map(|(i, v)| ((i + 1) as f64, f64::from(*v)))
            .collect()
    });
    let p_lap = paper.map(|p| {
        p.episode_lap_time_s
            .iter()
            .enumerate()
            .map(|(i, v)| ((i + 1) as f64, f64::from(*v)))
            .collect()
    });
    let fig_no = paper.map_or("", |p| p.figure);
    Figure {
        file: if fig_no.is_empty() {
            format!("episodes_{id}.svg")
        } else {
            format!("fig{fig_no}_{id}.svg")
        },
        caption: format!(
            "Experiment {id}, replication {replication}: iterations and lap time per episode{}",
            if fig_no.is_empty() {
                String::new()
            } else {
                format!(" (the paper's Fig. {fig_no})")
            }
        ),
        svg: plot::render_panels(&[
            mk("iterations", iters, p_it),
            mk("lap time (s)", laps, p_lap),
        ]),
    }
}

/// Learning curves of every experiment (success rate by episode index, Wilson band).
pub fn learning_curves_figure(summaries: &[ExperimentSummary]) -> Figure {
    let mut series = Vec::new();
    let mut xmax: f64 = 1.0;
    for (i, s) in summaries.iter().enumerate() {
        let color = plot::PALETTE[i % plot::PALETTE.len()];
        let pts: Vec<(f64, f64)> = s
            .learning_curve
            .iter()
            .map(|p| (p.episode as f64, p.rate))
            .collect();
        xmax = xmax.max(pts.len() as f64);
        series.push(Series {
            band: Some(
                s.learning_curve
                    .iter()
                    .map(|p| (p.episode as f64, p.low, p.high))
                    .collect(),
            ),
            ..Series::line(format!("{} ({} seeds)", s.meta.id, s.seeds), color, pts)
        });
    }
    Figure {
        file: "learning_curves.svg".into(),
        caption: "Success rate by episode index across seeds, with Wilson 95 % bands".into(),
        svg: plot::render_panels(&[Panel {
            title: "Learning curves".into(),
            x: Axis::new(1.0, xmax, "episode"),
            y: Axis::new(0.0, 1.0, "success rate"),
            series,
        }]),
    }
}

/// Table 2 as a bar chart: our success rate with its seed-level interval
/// (`ExperimentSummary::reported_interval`), the paper's as a diamond.
pub fn table2_figure(summaries: &[ExperimentSummary]) -> Figure {
    let bars: Vec<Bar> = summaries
        .iter()
        .map(|s| Bar {
            label: s.meta.id.clone(),
            value: s.success_rate,
            low: s.reported_interval().0.low,
            high: s.reported_interval().0.high,
            reference: s.meta.paper_success_rate,
        })
        .collect();
    Figure {
        file: "table2.svg".into(),
        caption:
            "Table 2: success rate on the simulator (bars, 95 % CI) and in the paper (diamonds)"
                .into(),
        svg: plot::bar_chart(
            "Table 2: success rate per experiment",
            "success rate",
            "paper",
            &bars,
        ),
    }
}

/// Table 2 in the paper's layout with our figures beside the paper's (Markdown).
pub fn table2_markdown(summaries: &[ExperimentSummary]) -> String {
    let mut out = String::new();
    out.push_str("| Experiment | Intelligence | Agents | Sharing | Episodes | Actions | Paper | brids (95 % CI over seeds) | seeds |\n");
    out.push_str("|---|---|---|---|---|---|---|---|---|\n");
    for s in summaries {
        let p = paper::table2(&s.meta.id);
        let intelligence = match (s.meta.actor.as_str(), s.meta.reward.as_str()) {
            ("operator", _) => "scripted operator".to_string(),
            ("random", _) => "random action points".to_string(),
            ("bandit", "predicted progress") => {
                "bandit, response model (predicted progress)".to_string()
            }
            ("bandit", _) => "contextual bandit (progress)".to_string(),
            (_, "simple") => "RL (simple reward)".to_string(),
            _ if s.meta.sharing != "none" => format!("FL + RL + {}", s.meta.sharing),
            _ => "FL + RL".to_string(),
        };
        let (ci, kind) = s.reported_interval();
        let one_seed = if kind == crate::summary::RateInterval::WilsonSingleSeed {
            " (Wilson, 1 seed)"
        } else {
            ""
        };
        let _ = writeln!(
            out,
            "| {} | {} | {} | {} | {} | {} | {} | {} [{:.1}, {:.1}]{} | {} |",
            s.meta.id,
            intelligence,
            s.meta.robots,
            if s.meta.sharing == "none" {
                "–".to_string()
            } else {
                s.meta.sharing.clone()
            },
            s.meta.episodes,
            if s.meta.actor == "operator" {
                "–".to_string()
            } else {
                s.meta.actions.to_string()
            },
            p.map(|r| pct(r.success_rate)).unwrap_or_else(|| "–".into()),
            pct(s.success_rate),
            100.0 * ci.low,
            100.0 * ci.high,
            one_seed,
            s.seeds
        );
    }
    out
}

/// Table 1 in the paper's layout for A and B: the paper's single run beside our mean per
/// replication.
pub fn table1_markdown(summaries: &[ExperimentSummary]) -> String {
    let mut out = String::new();
    out.push_str("| | Episodes | Successes (rate) | Iterations | Lap time (s) | Beetle 1 | Beetle 2 | Beetle 3 | Beetle 4 |\n");
    out.push_str("|---|---|---|---|---|---|---|---|---|\n");
    for t in paper::TABLE1 {
        let _ = writeln!(
            out,
            "| paper {} | {} | {} ({}) | {} | {} | {} | {} | {} | {} |",
            t.id,
            t.episodes,
            t.successes,
            pct(t.successes as f64 / t.episodes as f64),
            t.iterations,
            t.lap_time_s,
            pct(t.per_beetle[0]),
            pct(t.per_beetle[1]),
            pct(t.per_beetle[2]),
            pct(t.per_beetle[3]),
        );
        if let Some(s) = summaries.iter().find(|s| s.meta.id == t.id) {
            let beetle = |b: u32| {
                s.per_beetle
                    .iter()
                    .find(|x| x.beetle == b)
                    .map(|x| pct(x.success_rate))
                    .unwrap_or_else(|| "–".into())
            };
            let _ = writeln!(
                out,
                "| brids {} (mean of {} seeds) | {} | {:.1} ({}) | {:.0} | {:.0} | {} | {} | {} | {} |",
                t.id,
                s.seeds,
                s.meta.episodes,
                s.success_rate * s.meta.episodes as f64,
                pct(s.success_rate),
                s.iterations_per_replication.map(|d| d.mean).unwrap_or(0.0),
                s.lap_time_s_per_replication.map(|d| d.mean).unwrap_or(0.0),
                beetle(1),
                beetle(2),
                beetle(3),
                beetle(4),
            );
        }
    }
    out
}

/// The comparisons as a Markdown table.
pub fn comparisons_markdown(comparisons: &[ExperimentComparison]) -> String {
    let mut out = String::new();
    out.push_str("| Comparison | rate a | rate b | b − a | bootstrap 95 % CI | permutation p | paired CI (same beetles) | paired p | seeds |\n");
    out.push_str("|---|---|---|---|---|---|---|---|---|\n");
    for c in comparisons {
        let (pci, pp) = match &c.paired {
            Some(p) => (
                format!("[{:+.1}, {:+.1}] pp", 100.0 * p.ci_low, 100.0 * p.ci_high),
                format!("{:.4}", p.p_value),
            ),
            None => ("–".into(), "–".into()),
        };
        let _ = writeln!(
            out,
            "| {} vs {} | {} | {} | {:+.1} pp | [{:+.1}, {:+.1}] pp | {:.4} | {pci} | {pp} | {} / {} |",
            c.b,
            c.a,
            pct(c.rate_a),
            pct(c.rate_b),
            100.0 * c.test.difference,
            100.0 * c.test.ci_low,
            100.0 * c.test.ci_high,
            c.test.p_value,
            c.seeds_b,
            c.seeds_a
        );
    }
    out.push_str(&p_value_floor_note(comparisons));
    out
}

/// Below how few seeds the paired p-value cannot be small: a sign-flip test over n pairs
/// has 2ⁿ sign patterns, of which the observed one and its mirror are always as extreme,
/// so p ≥ 2/2ⁿ (5 seeds: 0.0625). Noted under the table up to 10 seeds (p ≥ 0.002).
fn p_value_floor_note(comparisons: &[ExperimentComparison]) -> String {
    let mut seeds: Vec<usize> = comparisons
        .iter()
        .filter(|c| c.paired.is_some() && c.seeds_a <= 10)
        .map(|c| c.seeds_a)
        .collect();
    seeds.sort_unstable();
    seeds.dedup();
    seeds
        .iter()
        .map(|&n| {
            let floor = 2.0 / 2f64.powi(n as i32);
            format!(
                "\nWith {n} seeds the paired p-value cannot go below {floor:.3} (2/2^{n}: the \
                 sign-flip test has 2^{n} patterns); run more seeds to resolve a smaller p.\n"
            )
        })
        .collect()
}

/// Everything `report.md` holds beyond its tables: the run's identity.
#[derive(Debug, Clone)]
pub struct ReportHeader {
    /// Command line that produced the run.
    pub command: String,
    /// brids version.
    pub version: String,
    /// Git commit of the build.
    pub commit: String,
    /// The run seed.
    pub run_seed: u64,
    /// `--set` overrides applied.
    pub overrides: Vec<String>,
}

/// The whole `report.md`.
pub fn report_markdown(
    header: &ReportHeader,
    summaries: &[ExperimentSummary],
    comparisons: &[ExperimentComparison],
    figures: &[Figure],
) -> String {
    let mut out = String::new();
    let _ = writeln!(out, "# brids run report\n");
    let _ = writeln!(
        out,
        "brids {} (commit {}), run seed {}, command `{}`{}.\n",
        header.version,
        header.commit,
        header.run_seed,
        header.command,
        if header.overrides.is_empty() {
            String::new()
        } else {
            format!(", overrides `{}`", header.overrides.join("`, `"))
        }
    );
    out.push_str("Every experiment is repeated over independent seeds on the simulator; the paper ran each once on real beetles. Intervals are 95 % intervals over seeds, a percentile bootstrap of replications, as the episodes of one seed share a learner; a single seed gets a Wilson interval over its episodes, marked as such (see docs/EXPERIMENTS.md for the formulas).\n\n");
    out.push_str("## Table 2\n\n");
    out.push_str(&table2_markdown(summaries));
    if summaries.iter().any(|s| !s.meta.overrides.is_empty()) {
        out.push_str(
            "\n## Overrides per experiment\n\n| Experiment | `--set` overrides |\n|---|---|\n",
        );
        for s in summaries {
            let o = if s.meta.overrides.is_empty() {
                "–".to_string()
            } else {
                format!("`{}`", s.meta.overrides.join("`, `"))
            };
            let _ = writeln!(out, "| {} | {o} |", s.meta.id);
        }
    }
    if summaries
        .iter()
        .any(|s| paper::table1(&s.meta.id).is_some())
    {
        out.push_str("\n## Table 1 (Experiments A and B)\n\n");
        out.push_str(&table1_markdown(summaries));
    }
    if !comparisons.is_empty() {
        out.push_str("\n## Does it help?\n\nDifference in success rate (per-seed rates; replication = unit), percentile bootstrap interval, two-sided permutation p-value.\n\n");
        out.push_str(&comparisons_markdown(comparisons));
    }
    out.push_str("\n## Failure reasons\n\n| Experiment | reasons (count) |\n|---|---|\n");
    for s in summaries {
        let r: Vec<String> = s
            .failure_reasons
            .iter()
            .map(|(k, v)| format!("{k} {v}"))
            .collect();
        let _ = writeln!(out, "| {} | {} |", s.meta.id, r.join(", "));
    }
    out.push_str("\n## Iterations and lap time\n\n| Experiment | iterations (success) median [q1, q3] | iterations (failure) | lap time s (success) | lap time s (failure) |\n|---|---|---|---|---|\n");
    let d = |x: &Option<crate::stats::Describe>| {
        x.map(|d| format!("{:.0} [{:.0}, {:.0}]", d.median, d.q1, d.q3))
            .unwrap_or_else(|| "–".into())
    };
    for s in summaries {
        let _ = writeln!(
            out,
            "| {} | {} | {} | {} | {} |",
            s.meta.id,
            d(&s.iterations_success),
            d(&s.iterations_failure),
            d(&s.lap_time_s_success),
            d(&s.lap_time_s_failure)
        );
    }
    if !figures.is_empty() {
        out.push_str("\n## Figures\n\n");
        for f in figures {
            let _ = writeln!(out, "![{}]({})\n", f.caption, f.file);
        }
    }
    out
}
