//! The observation format, version 1 (docs/OBSERVATIONS.md): a directory holding
//! `observations.toml` (format, version, name, source, the files, one entry per
//! experiment with its preset and setup) and up to three CSV files: outcomes (one row per
//! episode), counts (successes of N episodes per experiment or insect, where a source
//! gives no more) and trajectories (timestamped poses and pump states). Data in this
//! format are imported: read by schema and range checks, not trusted as brids' own.

use super::{MAX_COORD_CM, MAX_DURATION_S, MAX_ITERATIONS, Row, Table};
use crate::LabError;
use crate::limits::{MAX_FILE_BYTES, MAX_LARGE_FILE_BYTES, MAX_SEEDS, read_regular, read_text};
use crate::model::obs::{DataSet, EpisodeObs, PoseSample, TrajectoryObs};
use brids_env::EndReason;
use brids_geom::Pose;
use serde::Deserialize;
use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

/// The manifest's file name.
pub const MANIFEST: &str = "observations.toml";
/// The manifest's `format`.
pub const FORMAT: &str = "brids-observations";
/// The format version this reader reads.
pub const VERSION: u32 = 1;

/// The columns of the outcomes file; the first three are required.
pub const OUTCOME_COLUMNS: [&str; 9] = [
    "experiment",
    "episode",
    "success",
    "insect",
    "replication",
    "end_reason",
    "iterations",
    "duration_s",
    "source",
];

/// The columns of the counts file; the first three are required.
pub const COUNT_COLUMNS: [&str; 5] = ["experiment", "successes", "episodes", "insect", "source"];

/// `observations.toml`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
struct Manifest {
    format: String,
    version: u32,
    #[serde(default)]
    name: Option<String>,
    #[serde(default)]
    #[allow(dead_code)] // documentation for people, as `setup` is
    source: Option<String>,
    #[serde(default)]
    outcomes: Option<PathBuf>,
    #[serde(default)]
    counts: Option<PathBuf>,
    #[serde(default)]
    trajectories: Option<PathBuf>,
    #[serde(default)]
    experiment: Vec<ExperimentEntry>,
}

/// One `[[experiment]]`: the data's id, the preset that models its setup, the setup.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
struct ExperimentEntry {
    id: String,
    #[serde(default)]
    preset: Option<String>,
    #[serde(default)]
    #[allow(dead_code)] // documentation for people; the fit simulates the preset
    setup: Option<String>,
}

/// Reads a data set in the observation format: `path` is its directory or its
/// `observations.toml`.
pub fn read(path: &Path) -> Result<DataSet, LabError> {
    let (dir, manifest_path) = if path.is_dir() {
        (path.to_path_buf(), path.join(MANIFEST))
    } else {
        let dir = path
            .parent()
            .map_or_else(|| PathBuf::from("."), Path::to_path_buf);
        (dir, path.to_path_buf())
    };
    let m = read_manifest(&manifest_path)?;
    let presets = preset_map(&m, &manifest_path)?;
    let bytes = |file: &Path| {
        let p = dir.join(file);
        read_regular(&p, MAX_LARGE_FILE_BYTES)
            .map(|b| (p.clone(), b))
            .map_err(|e| LabError::Data {
                path: p,
                line: 0,
                field: "file".into(),
                message: format!("cannot read it ({e})"),
            })
    };
    let mut pending = Vec::new();
    let mut outcomes_path = manifest_path.clone();
    if let Some(f) = &m.outcomes {
        let (p, b) = bytes(f)?;
        pending = parse_outcomes(&b, &p, &presets)?;
        outcomes_path = p;
    }
    let mut counts = Vec::new();
    let mut counts_path = manifest_path.clone();
    if let Some(f) = &m.counts {
        let (p, b) = bytes(f)?;
        counts = parse_counts(&b, &p, &presets)?;
        counts_path = p;
    }
    let episodes = resolve(pending, &counts, [&counts_path, &outcomes_path])?;
    let mut trajectories = Vec::new();
    if let Some(f) = &m.trajectories {
        let (p, b) = bytes(f)?;
        trajectories = parse_trajectories(&b, &p, &presets)?;
    }
    Ok(DataSet {
        name: m.name.clone().unwrap_or_else(|| super::short_name(&dir)),
        source: manifest_path,
        imported: true,
        episodes,
        trajectories,
    })
}

fn read_manifest(path: &Path) -> Result<Manifest, LabError> {
    let err = |line: usize, field: &str, message: String| LabError::Data {
        path: path.to_path_buf(),
        line,
        field: field.into(),
        message,
    };
    let text = read_text(path, MAX_FILE_BYTES)
        .map_err(|e| err(0, "file", format!("cannot read it ({e})")))?;
    let m: Manifest = toml::from_str(&text).map_err(|e| {
        let line = e
            .span()
            .map_or(0, |s| text[..s.start].matches('\n').count() + 1);
        err(line, "toml", e.message().to_string())
    })?;
    if m.format != FORMAT {
        return Err(err(
            0,
            "format",
            format!("`{}` is not `{FORMAT}`", m.format),
        ));
    }
    if m.version != VERSION {
        return Err(err(
            0,
            "version",
            format!("{} is not the supported {VERSION}", m.version),
        ));
    }
    if m.outcomes.is_none() && m.counts.is_none() && m.trajectories.is_none() {
        return Err(err(
            0,
            "outcomes",
            "names no outcomes, counts or trajectories file".into(),
        ));
    }
    Ok(m)
}

/// The data's experiment ids and the preset each stands for; empty when the manifest
/// lists none (then every id is its own preset).
fn preset_map(m: &Manifest, path: &Path) -> Result<BTreeMap<String, String>, LabError> {
    let mut map = BTreeMap::new();
    for (k, e) in m.experiment.iter().enumerate() {
        let preset = e.preset.clone().unwrap_or_else(|| e.id.clone());
        if e.id.is_empty() || map.insert(e.id.clone(), preset).is_some() {
            return Err(LabError::Data {
                path: path.to_path_buf(),
                line: 0,
                field: format!("experiment[{k}].id"),
                message: format!("`{}` is empty or listed twice", e.id),
            });
        }
    }
    Ok(map)
}

/// The preset of a row's experiment id.
fn preset_of(row: &Row<'_>, presets: &BTreeMap<String, String>) -> Result<String, LabError> {
    let id = row.need("experiment")?;
    if presets.is_empty() {
        return Ok(id.to_string());
    }
    presets.get(id).cloned().ok_or_else(|| {
        let ids: Vec<&str> = presets.keys().map(String::as_str).collect();
        row.err(
            "experiment",
            format!(
                "`{id}` is not an experiment of {MANIFEST} ({})",
                ids.join(", ")
            ),
        )
    })
}

/// An outcome row before the counts settle the rows whose success the source leaves
/// open (`?`).
#[derive(Debug)]
struct Pending {
    obs: EpisodeObs,
    known: Option<bool>,
    line: usize,
}

fn parse_success(row: &Row<'_>) -> Result<Option<bool>, LabError> {
    match row.need("success")? {
        "1" | "true" | "success" => Ok(Some(true)),
        "0" | "false" | "failure" => Ok(Some(false)),
        "?" => Ok(None),
        s => Err(row.err("success", format!("`{s}` is not 1, 0 or ?"))),
    }
}

fn parse_end_reason(row: &Row<'_>) -> Result<Option<EndReason>, LabError> {
    let Some(s) = row.get("end_reason") else {
        return Ok(None);
    };
    EndReason::ALL
        .into_iter()
        .find(|r| r.name() == s)
        .map(Some)
        .ok_or_else(|| {
            let names: Vec<&str> = EndReason::ALL.iter().map(|r| r.name()).collect();
            row.err(
                "end_reason",
                format!("`{s}` is not one of {}", names.join(", ")),
            )
        })
}

fn parse_outcome(row: &Row<'_>, presets: &BTreeMap<String, String>) -> Result<Pending, LabError> {
    let known = parse_success(row)?;
    let end_reason = parse_end_reason(row)?;
    if let Some(r) = end_reason {
        if known != Some(r.is_success()) {
            return Err(row.err(
                "end_reason",
                format!("`{r}` contradicts success `{}`", row.need("success")?),
            ));
        }
    }
    let obs = EpisodeObs {
        experiment: preset_of(row, presets)?,
        insect: row.get("insect").map(str::to_string),
        replication: row.int("replication", 0, MAX_SEEDS as u32)?,
        episode: row.int("episode", 1, u32::MAX)?.expect("a required column"),
        success: known.unwrap_or(false),
        end_reason,
        iterations: row.int("iterations", 0, MAX_ITERATIONS)?,
        duration_s: row.num("duration_s", 0.0, MAX_DURATION_S)?,
    };
    Ok(Pending {
        obs,
        known,
        line: row.line,
    })
}

fn parse_outcomes(
    bytes: &[u8],
    path: &Path,
    presets: &BTreeMap<String, String>,
) -> Result<Vec<Pending>, LabError> {
    let known = |h: &str| OUTCOME_COLUMNS.contains(&h);
    let table = Table::parse(bytes, path, &known, &OUTCOME_COLUMNS[..3])?;
    let mut seen = BTreeSet::new();
    let mut out = Vec::new();
    for row in table.rows() {
        let p = parse_outcome(&row, presets)?;
        let key = (
            p.obs.experiment.clone(),
            p.obs.insect.clone(),
            p.obs.replication,
            p.obs.episode,
        );
        if !seen.insert(key) {
            return Err(row.err("episode", "this episode appears twice"));
        }
        out.push(p);
    }
    Ok(out)
}

/// A counts row: `successes` of `episodes`, for an experiment or one of its insects.
#[derive(Debug)]
struct Count {
    experiment: String,
    insect: Option<String>,
    successes: u32,
    episodes: u32,
    line: usize,
}

fn parse_counts(
    bytes: &[u8],
    path: &Path,
    presets: &BTreeMap<String, String>,
) -> Result<Vec<Count>, LabError> {
    let known = |h: &str| COUNT_COLUMNS.contains(&h);
    let table = Table::parse(bytes, path, &known, &COUNT_COLUMNS[..3])?;
    let mut out: Vec<Count> = Vec::new();
    for row in table.rows() {
        let max = crate::limits::MAX_EPISODES as u32;
        let c = Count {
            experiment: preset_of(&row, presets)?,
            insect: row.get("insect").map(str::to_string),
            successes: row.int("successes", 0, max)?.expect("required"),
            episodes: row.int("episodes", 1, max)?.expect("required"),
            line: row.line,
        };
        if c.successes > c.episodes {
            return Err(row.err("successes", format!("more than {} episodes", c.episodes)));
        }
        if out
            .iter()
            .any(|o| o.experiment == c.experiment && o.insect == c.insect)
        {
            return Err(row.err("insect", "this experiment and insect are counted twice"));
        }
        out.push(c);
    }
    Ok(out)
}

/// Settles the outcome rows of unknown success (`?`) by the counts, and makes rows for
/// experiments that only have counts. Within one count's rows, the unknown ones take the
/// successes left in file order: the rates per experiment and per insect, and the
/// iteration and duration distributions, are then exactly the source's; which episode
/// succeeded is not (docs/OBSERVATIONS.md "Counts").
fn resolve(
    mut pending: Vec<Pending>,
    counts: &[Count],
    [path, outcomes]: [&Path; 2],
) -> Result<Vec<EpisodeObs>, LabError> {
    let err = |line: usize, field: &str, message: String| LabError::Data {
        path: path.to_path_buf(),
        line,
        field: field.into(),
        message,
    };
    let mut generated = Vec::new();
    let with_rows: BTreeSet<String> = pending.iter().map(|p| p.obs.experiment.clone()).collect();
    for exp in counts
        .iter()
        .map(|c| &c.experiment)
        .collect::<BTreeSet<_>>()
    {
        if !with_rows.contains(exp) {
            generated.extend(rows_from_counts(exp, counts));
        }
    }
    // Insect counts first, then what is left of each experiment's.
    let mut ordered: Vec<&Count> = counts.iter().filter(|c| c.insect.is_some()).collect();
    ordered.extend(counts.iter().filter(|c| c.insect.is_none()));
    for c in ordered {
        let rows: Vec<usize> = (0..pending.len())
            .filter(|&k| {
                let o = &pending[k].obs;
                o.experiment == c.experiment && (c.insect.is_none() || o.insect == c.insect)
            })
            .collect();
        if rows.is_empty() {
            continue;
        }
        if rows.len() != c.episodes as usize {
            return Err(err(
                c.line,
                "episodes",
                format!("{} here, but the outcomes have {}", c.episodes, rows.len()),
            ));
        }
        let known = rows
            .iter()
            .filter(|&&k| pending[k].known == Some(true))
            .count() as u32;
        let open: Vec<usize> = rows
            .iter()
            .copied()
            .filter(|&k| pending[k].known.is_none())
            .collect();
        if c.successes < known || c.successes > known + open.len() as u32 {
            return Err(err(
                c.line,
                "successes",
                format!(
                    "{} here, but the outcomes have {known} successes and {} open (`?`)",
                    c.successes,
                    open.len()
                ),
            ));
        }
        for (j, &k) in open.iter().enumerate() {
            let success = (j as u32) < c.successes - known;
            pending[k].known = Some(success);
            pending[k].obs.success = success;
        }
    }
    if let Some(p) = pending.iter().find(|p| p.known.is_none()) {
        return Err(LabError::Data {
            path: outcomes.to_path_buf(),
            line: p.line,
            field: "success".into(),
            message: format!(
                "`?` needs a counts row for experiment {} (or its insect)",
                p.obs.experiment
            ),
        });
    }
    let mut out: Vec<EpisodeObs> = pending.into_iter().map(|p| p.obs).collect();
    out.extend(generated);
    Ok(out)
}

/// The rows of an experiment known only by its counts: per insect where the counts give
/// insects, else for the experiment; successes first, episodes numbered in order.
fn rows_from_counts(exp: &str, counts: &[Count]) -> Vec<EpisodeObs> {
    let per_insect: Vec<&Count> = counts
        .iter()
        .filter(|c| c.experiment == exp && c.insect.is_some())
        .collect();
    let groups: Vec<&Count> = if per_insect.is_empty() {
        counts.iter().filter(|c| c.experiment == exp).collect()
    } else {
        per_insect
    };
    let mut out = Vec::new();
    for c in groups {
        for k in 0..c.episodes {
            out.push(EpisodeObs {
                experiment: exp.to_string(),
                insect: c.insect.clone(),
                replication: None,
                episode: out.len() as u32 + 1,
                success: k < c.successes,
                end_reason: None,
                iterations: None,
                duration_s: None,
            });
        }
    }
    out
}

/// The pose columns of the trajectories file: the beetle's, then robot k's (1-based).
fn pose_columns(who: &str) -> [String; 3] {
    ["x_cm", "y_cm", "heading_rad"].map(|c| format!("{who}_{c}"))
}

fn trajectory_column(h: &str) -> bool {
    ["experiment", "replication", "episode", "insect", "t_s"].contains(&h)
        || pose_columns("beetle").iter().any(|c| c == h)
        || robot_of_column(h).is_some()
}

/// `robotK_...` → K (1-based).
fn robot_of_column(h: &str) -> Option<usize> {
    let rest = h.strip_prefix("robot")?;
    let (k, field) = rest.split_once('_')?;
    let k: usize = k.parse().ok().filter(|k| *k >= 1)?;
    ["x_cm", "y_cm", "heading_rad", "pump"]
        .contains(&field)
        .then_some(k)
}

/// A pose from three optional cells: all empty is "not seen", some empty an error.
pub(crate) fn pose_cells(row: &Row<'_>, cols: &[String; 3]) -> Result<Option<Pose>, LabError> {
    let x = row.num(&cols[0], -MAX_COORD_CM, MAX_COORD_CM)?;
    let y = row.num(&cols[1], -MAX_COORD_CM, MAX_COORD_CM)?;
    let h = row.num(&cols[2], -1e3, 1e3)?;
    match (x, y, h) {
        (Some(x), Some(y), Some(h)) => Ok(Some(Pose::new(x, y, h))),
        (None, None, None) => Ok(None),
        _ => Err(row.err(
            &cols[0],
            "a pose needs x, y and heading, or none of them (not seen)",
        )),
    }
}

fn parse_trajectories(
    bytes: &[u8],
    path: &Path,
    presets: &BTreeMap<String, String>,
) -> Result<Vec<TrajectoryObs>, LabError> {
    let table = Table::parse(
        bytes,
        path,
        &trajectory_column,
        &["experiment", "episode", "t_s", "beetle_x_cm"],
    )?;
    let robots = table
        .header()
        .iter()
        .filter_map(|h| robot_of_column(h))
        .max()
        .unwrap_or(0);
    for k in 1..=robots {
        let cols: Vec<String> = pose_columns(&format!("robot{k}"))
            .into_iter()
            .chain([format!("robot{k}_pump")])
            .collect();
        if let Some(missing) = cols.iter().find(|c| !table.has(c)) {
            return Err(LabError::Data {
                path: path.to_path_buf(),
                line: 1,
                field: missing.clone(),
                message: "robots need all four columns (x_cm, y_cm, heading_rad, pump), \
                          numbered from 1 without gaps"
                    .into(),
            });
        }
    }
    let beetle = pose_columns("beetle");
    let robot_cols: Vec<[String; 3]> = (1..=robots)
        .map(|k| pose_columns(&format!("robot{k}")))
        .collect();
    type Key = (String, Option<u32>, u32);
    let mut done: BTreeSet<Key> = BTreeSet::new();
    let mut out: Vec<(Key, TrajectoryObs)> = Vec::new();
    for row in table.rows() {
        let key: Key = (
            preset_of(&row, presets)?,
            row.int("replication", 0, MAX_SEEDS as u32)?,
            row.int("episode", 1, u32::MAX)?.expect("required"),
        );
        let insect = row.get("insect").map(str::to_string);
        let sample = PoseSample {
            t_s: row.num("t_s", 0.0, MAX_DURATION_S)?.expect("required"),
            beetle: pose_cells(&row, &beetle)?,
            robots: robot_cols
                .iter()
                .map(|c| pose_cells(&row, c))
                .collect::<Result<_, _>>()?,
            pumps_on: (1..=robots)
                .map(|k| match row.get(&format!("robot{k}_pump")) {
                    Some("1") => Ok(true),
                    Some("0") | None => Ok(false),
                    Some(s) => {
                        Err(row.err(&format!("robot{k}_pump"), format!("`{s}` is not 0 or 1")))
                    }
                })
                .collect::<Result<_, _>>()?,
        };
        match out.last_mut() {
            Some((k, t)) if *k == key => {
                if t.insect != insect {
                    return Err(row.err("insect", "changes within an episode"));
                }
                if t.samples.last().is_some_and(|s| sample.t_s < s.t_s) {
                    return Err(row.err("t_s", format!("{} goes back in time", sample.t_s)));
                }
                t.samples.push(sample);
            }
            _ => {
                if !done.insert(key.clone()) {
                    return Err(row.err("episode", "this episode's rows are not together"));
                }
                let t = TrajectoryObs {
                    experiment: key.0.clone(),
                    insect,
                    episode: key.2,
                    samples: vec![sample],
                };
                out.push((key, t));
            }
        }
    }
    Ok(out.into_iter().map(|(_, t)| t).collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn write(dir: &Path, files: &[(&str, &str)]) {
        for (name, text) in files {
            std::fs::write(dir.join(name), text).unwrap();
        }
    }

    const MANIFEST_TEXT: &str = "format = \"brids-observations\"\nversion = 1\n\
        outcomes = \"o.csv\"\ncounts = \"c.csv\"\ntrajectories = \"t.csv\"\n\
        [[experiment]]\nid = \"wk1\"\npreset = \"B\"\n";

    #[test]
    fn reads_outcomes_counts_and_trajectories() {
        let dir = tempfile::tempdir().unwrap();
        write(
            dir.path(),
            &[
                (MANIFEST, MANIFEST_TEXT),
                (
                    "o.csv",
                    "experiment,episode,success,insect,iterations,duration_s,end_reason\n\
                     wk1,1,1,a,12,130.5,success\n\
                     wk1,2,?,a,40,,\n\
                     wk1,3,?,a,70,700,\n\
                     wk1,4,0,b,70,700,iteration_cap\n",
                ),
                // Insect a: 2 of 3, one known: the first `?` (episode 2) succeeds.
                ("c.csv", "experiment,insect,successes,episodes\nwk1,a,2,3\n"),
                (
                    "t.csv",
                    "experiment,episode,t_s,beetle_x_cm,beetle_y_cm,beetle_heading_rad,\
                     robot1_x_cm,robot1_y_cm,robot1_heading_rad,robot1_pump\n\
                     wk1,1,0.0,10,20,0.5,0,0,0,0\n\
                     wk1,1,0.5,,,,0,0,0,1\n\
                     wk1,2,0.0,1,2,3,,,,\n",
                ),
            ],
        );
        let ds = read(dir.path()).unwrap();
        assert!(ds.imported);
        assert_eq!(ds.name, crate::model::data::short_name(dir.path()));
        let e: Vec<(&str, u32, bool)> = ds
            .episodes
            .iter()
            .map(|e| (e.experiment.as_str(), e.episode, e.success))
            .collect();
        assert_eq!(
            e,
            [
                ("B", 1, true),
                ("B", 2, true),
                ("B", 3, false),
                ("B", 4, false)
            ]
        );
        assert_eq!(ds.episodes[0].duration_s, Some(130.5));
        assert_eq!(ds.episodes[1].duration_s, None);
        assert_eq!(ds.episodes[3].end_reason, Some(EndReason::IterationCap));
        assert_eq!(ds.episodes[3].insect.as_deref(), Some("b"));
        assert_eq!(ds.trajectories.len(), 2);
        let t = &ds.trajectories[0];
        assert_eq!(
            (t.experiment.as_str(), t.episode, t.samples.len()),
            ("B", 1, 2)
        );
        assert_eq!(t.samples[0].beetle, Some(Pose::new(10.0, 20.0, 0.5)));
        assert_eq!(t.samples[1].beetle, None);
        assert_eq!(t.samples[1].pumps_on, [true]);
        assert_eq!(ds.trajectories[1].samples[0].robots, [None]);
    }

    #[test]
    fn counts_alone_make_rows() {
        let dir = tempfile::tempdir().unwrap();
        write(
            dir.path(),
            &[
                (
                    MANIFEST,
                    "format = \"brids-observations\"\nversion = 1\ncounts = \"c.csv\"\n",
                ),
                (
                    "c.csv",
                    "experiment,successes,episodes,source\nI,2,3,Table 2\n",
                ),
            ],
        );
        let ds = read(&dir.path().join(MANIFEST)).unwrap();
        let s: Vec<(u32, bool)> = ds.episodes.iter().map(|e| (e.episode, e.success)).collect();
        assert_eq!(s, [(1, true), (2, true), (3, false)]);
        assert!(
            ds.episodes
                .iter()
                .all(|e| e.insect.is_none() && e.iterations.is_none())
        );
    }

    /// The error of reading a data set whose file `name` is `text`, the others valid.
    fn error_with(name: &str, text: &str) -> String {
        let dir = tempfile::tempdir().unwrap();
        write(
            dir.path(),
            &[
                (MANIFEST, MANIFEST_TEXT),
                ("o.csv", "experiment,episode,success\nwk1,1,1\n"),
                ("c.csv", "experiment,successes,episodes\n"),
                (
                    "t.csv",
                    "experiment,episode,t_s,beetle_x_cm,beetle_y_cm,beetle_heading_rad\n",
                ),
            ],
        );
        write(dir.path(), &[(name, text)]);
        let e = read(dir.path()).unwrap_err();
        assert!(matches!(e, LabError::Data { .. }), "{e:?}");
        e.to_string()
    }

    #[test]
    fn bad_files_name_file_line_and_field() {
        let e = error_with(
            "o.csv",
            "experiment,episode,success\nwk1,1,1\nwk1,2,maybe\n",
        );
        assert!(
            e.ends_with("o.csv:3: success: `maybe` is not 1, 0 or ?"),
            "{e}"
        );
        let e = error_with(
            "o.csv",
            "experiment,episode,success,iterations\nwk1,1,1,12.5\n",
        );
        assert!(e.contains("o.csv:2: iterations: `12.5`"), "{e}");
        let e = error_with("o.csv", "experiment,episode,success\nwk2,1,1\n");
        assert!(
            e.contains("o.csv:2: experiment: `wk2` is not an experiment"),
            "{e}"
        );
        let e = error_with("o.csv", "experiment,episode\nwk1,1\n");
        assert!(
            e.contains("o.csv:1: success: this required column is missing"),
            "{e}"
        );
        let e = error_with("o.csv", "experiment,episode,success,colour\nwk1,1,1,red\n");
        assert!(e.contains("o.csv:1: colour: not a column"), "{e}");
        let e = error_with(
            "o.csv",
            "experiment,episode,success,end_reason\nwk1,1,0,success\n",
        );
        assert!(
            e.contains("o.csv:2: end_reason: `success` contradicts"),
            "{e}"
        );
        let e = error_with(
            "o.csv",
            "experiment,episode,success,duration_s\nwk1,1,1,-3\n",
        );
        assert!(e.contains("o.csv:2: duration_s: -3 is not in 0..="), "{e}");
        let e = error_with("c.csv", "experiment,successes,episodes\nwk1,2,1\n");
        assert!(
            e.contains("c.csv:2: successes: more than 1 episodes"),
            "{e}"
        );
        let e = error_with("c.csv", "experiment,successes,episodes\nwk1,0,2\n");
        assert!(
            e.contains("c.csv:2: episodes: 2 here, but the outcomes have 1"),
            "{e}"
        );
        let e = error_with(
            "t.csv",
            "experiment,episode,t_s,beetle_x_cm,beetle_y_cm,beetle_heading_rad\n\
             wk1,1,2.0,1,1,0\nwk1,1,1.0,1,1,0\n",
        );
        assert!(e.contains("t.csv:3: t_s: 1 goes back in time"), "{e}");
        let e = error_with(
            "t.csv",
            "experiment,episode,t_s,beetle_x_cm,beetle_y_cm,beetle_heading_rad\nwk1,1,0,1,,0\n",
        );
        assert!(
            e.contains("t.csv:2: beetle_x_cm: a pose needs x, y and heading"),
            "{e}"
        );
        let e = error_with(
            "t.csv",
            "experiment,episode,t_s,beetle_x_cm,beetle_y_cm,beetle_heading_rad,robot2_x_cm\n",
        );
        assert!(
            e.contains("t.csv:1: robot1_x_cm: robots need all four columns"),
            "{e}"
        );
        let e = error_with(MANIFEST, "format = \"brids-observations\"\nversion = 2\n");
        assert!(
            e.contains("observations.toml: version: 2 is not the supported 1"),
            "{e}"
        );
        let e = error_with(
            MANIFEST,
            "format = \"brids-observations\"\nversion = 1\nsauce = 1\n",
        );
        assert!(
            e.contains("observations.toml:3: toml: unknown field `sauce`"),
            "{e}"
        );
    }

    /// The paper's data agree with the numbers brids reports beside its own
    /// (crate::paper): Table 2's counts, Table 1's per-insect rates, Tables 5 and 6's
    /// iterations, lap times and insects.
    #[test]
    fn the_papers_data_are_the_papers_tables() {
        let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../data/paper");
        let ds = read(&dir).unwrap();
        let s = crate::model::Summaries::outcomes(&ds.episodes);
        for row in crate::paper::TABLE2 {
            let got = s.scalar(&format!("success/{}", row.id)).unwrap();
            assert!((got - row.success_rate).abs() < 1e-12, "{}: {got}", row.id);
            let n = ds
                .episodes
                .iter()
                .filter(|e| e.experiment == row.id)
                .count();
            assert_eq!(n, row.episodes, "{}", row.id);
        }
        for t in crate::paper::TABLE1 {
            let eps: Vec<&EpisodeObs> = ds
                .episodes
                .iter()
                .filter(|e| e.experiment == t.id)
                .collect();
            let it: Vec<u32> = eps.iter().map(|e| e.iterations.unwrap()).collect();
            assert_eq!(it, t.episode_iterations, "{}", t.id);
            let lap: Vec<f64> = eps.iter().map(|e| e.duration_s.unwrap()).collect();
            let want: Vec<f64> = t.episode_lap_time_s.iter().map(|v| f64::from(*v)).collect();
            assert_eq!(lap, want, "{}", t.id);
            let insect: Vec<String> = eps.iter().map(|e| e.insect.clone().unwrap()).collect();
            let want: Vec<String> = t.episode_beetle.iter().map(|b| b.to_string()).collect();
            assert_eq!(insect, want, "{}", t.id);
            for (k, rate) in t.per_beetle.iter().enumerate() {
                let mine: Vec<&&EpisodeObs> = eps
                    .iter()
                    .filter(|e| e.insect.as_deref() == Some(&(k + 1).to_string()))
                    .collect();
                let ok = mine.iter().filter(|e| e.success).count() as f64;
                assert!(
                    (ok / mine.len() as f64 - rate).abs() < 1e-12,
                    "{} insect {}",
                    t.id,
                    k + 1
                );
            }
        }
    }
}
