//! A run directory's `index.html`: one self-contained page with Table 2 and its
//! intervals, Table 1, the comparisons, the learning curves, Figs. 11 and 12, links to
//! replays of the best and worst episodes of replication 0 (written to `replays/`), and
//! the policies the learners had learned at the end of replication 0.
//!
//! It is built from the run directory's own files (`run.json`, `summary.json`,
//! `episodes.csv`, the figures, `config.resolved.toml`), so it can be written at the end
//! of a run and again, for an older run, by `brids open`.

use super::policy_svg::policy_svg;
use super::{RecordedEpisode, record_episodes, replay_html};
use crate::LabError;
use crate::plot::escape;
use crate::preset::Preset;
use crate::record::{EpisodeRecord, write_atomic};
use crate::report;
use crate::run::{self, Manifest};
use crate::rundir::{self, ChecksumLog};
use crate::summary::{ExperimentComparison, ExperimentSummary};
use rayon::prelude::*;
use serde::Deserialize;
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// What `index.html` reads of `summary.json`.
#[derive(Deserialize)]
struct SummaryFile {
    experiments: BTreeMap<String, ExperimentSummary>,
    order: Vec<String>,
    comparisons: Vec<ExperimentComparison>,
}

const STYLE: &str = "body{font:15px/1.45 sans-serif;margin:16px auto;max-width:1280px;padding:0 16px;color:#111}\
h1{font-size:22px}h2{font-size:18px;margin-top:28px;border-bottom:1px solid #ddd}\
table{border-collapse:collapse;margin:8px 0}td,th{border:1px solid #ccc;padding:3px 8px;text-align:left}\
th{background:#f3f3f3}svg{max-width:100%;height:auto}code{background:#f5f5f5;padding:0 3px}\
details{margin:8px 0}summary{cursor:pointer;font-weight:600}.meta{color:#444}";

/// A Markdown table (as `report` writes them) as an HTML table.
pub fn markdown_table_html(md: &str) -> String {
    let mut out = String::from("<table>\n");
    for (i, line) in md.lines().filter(|l| l.starts_with('|')).enumerate() {
        if i == 1 {
            continue; // the |---| separator
        }
        let tag = if i == 0 { "th" } else { "td" };
        out.push_str("<tr>");
        let inner = line.trim().trim_start_matches('|').trim_end_matches('|');
        for cell in inner.split('|') {
            let _ = write!(out, "<{tag}>{}</{tag}>", escape(cell.trim()));
        }
        out.push_str("</tr>\n");
    }
    out.push_str("</table>\n");
    out
}

/// The episodes worth watching in one replication: the best (the success with the
/// shortest lap time) and the worst (the failure with the longest lap time; with no
/// failure, the slowest success).
pub fn best_and_worst(
    episodes: &[&EpisodeRecord],
) -> (Option<EpisodeRecord>, Option<EpisodeRecord>) {
    let by_time = |a: &&&EpisodeRecord, b: &&&EpisodeRecord| a.lap_time_s.total_cmp(&b.lap_time_s);
    let best = episodes.iter().filter(|r| r.success()).min_by(by_time);
    let worst = episodes
        .iter()
        .filter(|r| !r.success())
        .max_by(by_time)
        .or_else(|| episodes.iter().filter(|r| r.success()).max_by(by_time));
    (best.map(|r| (*r).clone()), worst.map(|r| (*r).clone()))
}

fn replay_file(id: &str, episode: u32) -> String {
    format!("replays/{id}_r0_e{episode}.html")
}

fn describe(r: &EpisodeRecord) -> String {
    format!(
        "episode {}: {}, {} iterations, {:.0} s",
        r.episode,
        if r.success() {
            "success".to_string()
        } else {
            r.reason.name().replace('_', " ")
        },
        r.iterations,
        r.lap_time_s
    )
}

/// The replays row and, for a learner (`policy_open` given), the policy section of
/// `preset`, from one re-simulation of its replication 0 recording the best and worst
/// episodes of `rep0` and the last (each page written as soon as its episode is
/// recorded, so that one recording is held at a time).
fn preset_sections(
    dir: &Path,
    log: &ChecksumLog,
    preset: &Preset,
    run_seed: u64,
    rep0: &[&EpisodeRecord],
    policy_open: Option<bool>,
) -> Result<(String, String), LabError> {
    let picks = {
        let (best, worst) = best_and_worst(rep0);
        [best, worst]
    };
    let mut wanted: Vec<usize> = picks.iter().flatten().map(|r| r.episode as usize).collect();
    if policy_open.is_some() {
        wanted.push(preset.episodes());
    }
    let (mut cells, mut policy) = ([None, None], String::new());
    if !wanted.is_empty() {
        record_episodes(preset, run_seed, 0, &wanted, |episode, rec| {
            // Best and worst may be one episode (a single success): both cells.
            for (cell, pick) in cells.iter_mut().zip(&picks) {
                if let Some(r) = pick.as_ref().filter(|r| r.episode as usize == episode) {
                    *cell = Some(replay_cell(dir, log, preset.id(), r, &rec)?);
                }
            }
            if let Some(open) = policy_open.filter(|_| episode == preset.episodes()) {
                policy = policy_section(preset.id(), &rec, open);
            }
            Ok(())
        })?;
    }
    let mut row = format!("<tr><td>{}</td>", escape(preset.id()));
    for cell in cells {
        row.push_str(cell.as_deref().unwrap_or("<td>–</td>"));
    }
    row.push_str("</tr>\n");
    Ok((row, policy))
}

/// Writes the replay of episode `r` of replication 0 of experiment `id` (`rec`, its
/// recording); returns the table cell linking it.
fn replay_cell(
    dir: &Path,
    log: &ChecksumLog,
    id: &str,
    r: &EpisodeRecord,
    rec: &RecordedEpisode,
) -> Result<String, LabError> {
    let file = replay_file(id, r.episode);
    let page = replay_html::replay_html(&rec.view());
    log.record(&file, page.as_bytes())?;
    write_atomic(&dir.join(&file), page.as_bytes())?;
    Ok(format!(
        "<td><a href=\"{file}\">{}</a></td>",
        escape(&describe(r))
    ))
}

/// The policy of replication 0 of learner experiment `id` after its last episode
/// (`last`, recorded).
fn policy_section(id: &str, last: &RecordedEpisode, open: bool) -> String {
    let Some(policy) = last.policy(format!("{id}, replication 0")) else {
        return String::new();
    };
    format!(
        "<details{}><summary>{}</summary>\n{}</details>\n",
        if open { " open" } else { "" },
        escape(&format!("Experiment {id}")),
        policy_svg(&policy)
    )
}

fn header_html(dir: &Path, m: &Manifest) -> String {
    let name = dir
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let mut out = format!("<h1>brids run {}</h1>\n<p class=meta>", escape(&name));
    let _ = write!(
        out,
        "brids {} (commit <code>{}</code>), run seed {}, command <code>{}</code>{}, status {}.",
        escape(&m.brids_version),
        escape(&m.git_commit),
        m.run_seed,
        escape(&m.command),
        if m.overrides.is_empty() {
            String::new()
        } else {
            format!(
                ", overrides <code>{}</code>",
                escape(&m.overrides.join(" "))
            )
        },
        match m.status {
            run::RunStatus::Running => "running",
            run::RunStatus::Complete => "complete",
        }
    );
    out.push_str(" Files: <a href=\"report.md\">report.md</a>, <a href=\"episodes.csv\">episodes.csv</a>, <a href=\"summary.json\">summary.json</a>, <a href=\"config.resolved.toml\">config.resolved.toml</a>.</p>\n");
    out
}

/// Table 2, Table 1, the comparisons and the run's figures, in HTML.
fn tables_and_figures(
    reports: &BTreeMap<String, Vec<u8>>,
    summaries: &[ExperimentSummary],
    comparisons: &[ExperimentComparison],
) -> String {
    let mut html = String::new();
    html.push_str("<h2>Table 2: success rate per experiment</h2>\n<p>Our rate over all episodes of all seeds with its 95 % interval over seeds (a bootstrap of replications; Wilson over episodes for a single seed), beside the paper's single run on real beetles.</p>\n");
    html.push_str(&markdown_table_html(&report::table2_markdown(summaries)));
    let figure = |file: &str| {
        let bytes = reports.get(file)?;
        Some(String::from_utf8_lossy(bytes).into_owned())
    };
    if let Some(svg) = figure("table2.svg") {
        html.push_str(&svg);
    }
    if summaries
        .iter()
        .any(|s| s.meta.id == "A" || s.meta.id == "B")
    {
        html.push_str("<h2>Table 1: Experiments A and B</h2>\n");
        html.push_str(&markdown_table_html(&report::table1_markdown(summaries)));
    }
    if !comparisons.is_empty() {
        html.push_str("<h2>Does it help? Comparisons</h2>\n<p>Difference of the mean per-seed success rates, percentile bootstrap interval and permutation p-value; paired by replication where both faced the same beetles.</p>\n");
        html.push_str(&markdown_table_html(&report::comparisons_markdown(
            comparisons,
        )));
    }
    html.push_str("<h2>Learning curves</h2>\n");
    html.push_str(&figure("learning_curves.svg").unwrap_or_default());
    for (file, title) in [
        ("fig11_A.svg", "Fig. 11 (Experiment A)"),
        ("fig12_B.svg", "Fig. 12 (Experiment B)"),
    ] {
        if let Some(svg) = figure(file) {
            let _ = write!(html, "<h2>{title}</h2>\n{svg}");
        }
    }
    html
}

/// Writes `index.html` (and the replays it links to) into the finished run in `dir`,
/// from its files checked against their hashes in `run.json` ([`run::load_finished`]);
/// returns its path. Each page written gets its line in `checksums.csv`.
pub fn write_index(dir: &Path) -> Result<PathBuf, LabError> {
    let run::FinishedRun {
        manifest,
        presets,
        records,
        reports,
    } = run::load_finished(dir)?;
    let summary_path = dir.join("summary.json");
    let summary_bytes = reports
        .get("summary.json")
        .ok_or_else(|| LabError::RunDir {
            path: dir.join("run.json"),
            message: "it records no hash of summary.json".into(),
        })?;
    let summary: SummaryFile =
        serde_json::from_slice(summary_bytes).map_err(|e| LabError::RunDir {
            path: summary_path.clone(),
            message: e.to_string(),
        })?;
    let summaries: Vec<ExperimentSummary> = summary
        .order
        .iter()
        .filter_map(|id| summary.experiments.get(id).cloned())
        .collect();
    let log = ChecksumLog::open(dir)?;
    let mut html = format!(
        "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n<meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">\n<title>brids run</title>\n<style>{STYLE}</style>\n</head>\n<body>\n"
    );
    html.push_str(&header_html(dir, &manifest));
    html.push_str(&tables_and_figures(
        &reports,
        &summaries,
        &summary.comparisons,
    ));
    html.push_str("<h2>Episodes to watch (replication 0)</h2>\n<p>Replays in the browser, one self-contained file each: the best episode (the fastest success) and the worst (the slowest failure; without failures, the slowest success).</p>\n<table>\n<tr><th>experiment</th><th>best</th><th>worst</th></tr>\n");
    // Each experiment's replays and policy re-simulate its replication 0: in parallel.
    let sections: Vec<(String, String)> = presets
        .par_iter()
        .enumerate()
        .map(|(i, p)| {
            let rep0: Vec<&EpisodeRecord> = records
                .iter()
                .filter(|r| r.experiment == p.id() && r.replication == 0)
                .collect();
            let policy_open = p.file.experiment.actor.learns().then(|| {
                presets[..i]
                    .iter()
                    .all(|q| !q.file.experiment.actor.learns())
            });
            preset_sections(dir, &log, p, manifest.run_seed, &rep0, policy_open)
        })
        .collect::<Result<_, LabError>>()?;
    for (row, _) in &sections {
        html.push_str(row);
    }
    html.push_str(
        "</table>\n<h2>What the robots learned (replication 0, after its last episode)</h2>\n",
    );
    for (_, policy) in &sections {
        html.push_str(policy);
    }
    html.push_str("</body>\n</html>\n");
    let path = dir.join(INDEX);
    log.record(INDEX, html.as_bytes())?;
    write_atomic(&path, html.as_bytes())?;
    Ok(path)
}

const INDEX: &str = "index.html";

/// The path of `dir`'s `index.html` after checking the run's files against `run.json`
/// ([`run::load_finished`]; a mismatch is an error naming the file): the page as it is
/// when it and its replays match their lines in `checksums.csv`, else written again.
/// Returns whether it was written.
pub fn ensure_index(dir: &Path) -> Result<(PathBuf, bool), LabError> {
    run::load_finished(dir)?;
    let replays = |html: &[u8]| -> Vec<String> {
        let text = String::from_utf8_lossy(html);
        text.match_indices("href=\"replays/")
            .filter_map(|(i, m)| {
                let rest = &text[i + m.len() - "replays/".len()..];
                rest.split_once('"').map(|(f, _)| f.to_string())
            })
            .collect()
    };
    let intact = rundir::matches_checksum(dir, INDEX)
        && std::fs::read(dir.join(INDEX))
            .is_ok_and(|h| replays(&h).iter().all(|f| rundir::matches_checksum(dir, f)));
    if intact {
        Ok((dir.join(INDEX), false))
    } else {
        Ok((write_index(dir)?, true))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn markdown_tables_become_html() {
        let md = "| a | b <c> |\n|---|---|\n| 1 | 2 & 3 |\n";
        assert_eq!(
            markdown_table_html(md),
            "<table>\n<tr><th>a</th><th>b &lt;c&gt;</th></tr>\n<tr><td>1</td><td>2 &amp; 3</td></tr>\n</table>\n"
        );
    }

    fn rec(episode: u32, result: &str, lap: f64) -> EpisodeRecord {
        EpisodeRecord {
            experiment: "B".into(),
            replication: 0,
            seed: 1,
            episode,
            beetle: 1,
            iterations: 10,
            lap_time_s: lap,
            result: crate::record::EpisodeResult::of(result == "success"),
            reason: if result == "success" {
                brids_env::EndReason::Success
            } else {
                brids_env::EndReason::TimeCap
            },
            alpha: None,
            epsilon: None,
        }
    }

    #[test]
    fn best_is_the_fastest_success_worst_the_slowest_failure() {
        let rs = [
            rec(1, "failure", 300.0),
            rec(2, "success", 200.0),
            rec(3, "success", 150.0),
            rec(4, "failure", 500.0),
        ];
        let refs: Vec<&EpisodeRecord> = rs.iter().collect();
        let (b, w) = best_and_worst(&refs);
        assert_eq!((b.unwrap().episode, w.unwrap().episode), (3, 4));
        // No failure: the slowest success is the worst.
        let (b, w) = best_and_worst(&refs[1..3]);
        assert_eq!((b.unwrap().episode, w.unwrap().episode), (3, 2));
        // No success: no best.
        let (b, w) = best_and_worst(&[&rs[0]]);
        assert!(b.is_none() && w.unwrap().episode == 1);
    }
}
