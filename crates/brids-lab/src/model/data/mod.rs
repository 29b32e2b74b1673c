//! Readers of beetle data into [`DataSet`]: one reader per file format, each checking
//! schema and ranges and naming the file, line and field of the first problem
//! ([`LabError::Data`]). docs/OBSERVATIONS.md is the user's guide.
//!
//! | what `--data PATH` is | reader | imported |
//! |---|---|---|
//! | a directory with `observations.toml`, or that file | [`obs_file`] | yes |
//! | a brids run directory (`run.json`, `episodes.csv`) | [`run_dir`] | no |
//! | a live run directory (also `live.json`, `live.jsonl`) | [`live`] | no |
//! | a bare `episodes.csv` (brids' columns) | [`run_dir::read_episodes_file`] | yes |
//! | a `brids track` pose file (`poses.csv`) | [`poses`] | no |
//! | a trace CSV (`brids episode --trace`) | [`trace`] | no |
//!
//! None of them reads the beetle parameters a run recorded: the beetle is what the fit
//! must find.

pub mod live;
pub mod obs_file;
pub mod poses;
pub mod run_dir;
pub mod trace;

use super::obs::DataSet;
use crate::LabError;
use std::path::Path;

/// What kind of data a path holds, by its files and first line.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DataKind {
    /// The observation format ([`obs_file`]).
    Observations,
    /// A brids run directory.
    RunDir,
    /// A live run directory.
    LiveRun,
    /// An `episodes.csv` on its own.
    EpisodesCsv,
    /// A `brids track` pose file.
    PoseCsv,
    /// A simulated episode's trace (`brids episode --trace`).
    TraceCsv,
}

impl DataKind {
    /// The kind of `path`, or an error saying what was expected.
    pub fn of(path: &Path) -> Result<DataKind, LabError> {
        let not = |message: String| LabError::Data {
            path: path.to_path_buf(),
            line: 0,
            field: "--data".into(),
            message,
        };
        if path.is_dir() {
            return if path.join(obs_file::MANIFEST).is_file() {
                Ok(DataKind::Observations)
            } else if path.join(crate::live_run::LIVE_JSON).is_file() {
                Ok(DataKind::LiveRun)
            } else if path.join("run.json").is_file() {
                Ok(DataKind::RunDir)
            } else {
                Err(not(format!(
                    "a directory without {}, run.json or live.json: not a data set",
                    obs_file::MANIFEST
                )))
            };
        }
        if path.extension().is_some_and(|e| e == "toml") {
            return Ok(DataKind::Observations);
        }
        let bytes = crate::limits::read_regular(path, crate::limits::MAX_LARGE_FILE_BYTES)
            .map_err(|e| not(format!("cannot read it ({e})")))?;
        let first = bytes.split(|b| *b == b'\n').next().unwrap_or_default();
        let first = String::from_utf8_lossy(first);
        let first = first.trim_end_matches('\r');
        if first == crate::record::HEADER {
            Ok(DataKind::EpisodesCsv)
        } else if poses::is_pose_header(first) {
            Ok(DataKind::PoseCsv)
        } else if trace::is_trace_header(first) {
            Ok(DataKind::TraceCsv)
        } else {
            Err(not(format!(
                "line 1 `{first}` is not an episodes.csv header, a pose file's \
                 nor a trace's (docs/OBSERVATIONS.md lists the formats)"
            )))
        }
    }
}

/// Reads the data set at `path`, whatever its kind. `experiment` names the preset of a
/// pose file (which does not say); other kinds say themselves and refuse a different one.
pub fn read_data(path: &Path, experiment: Option<&str>) -> Result<DataSet, LabError> {
    let ds = match DataKind::of(path)? {
        DataKind::Observations => obs_file::read(path)?,
        DataKind::RunDir => run_dir::read_run_dir(path)?,
        DataKind::LiveRun => live::read_live_run(path)?,
        DataKind::EpisodesCsv => run_dir::read_episodes_file(path)?,
        DataKind::PoseCsv => return poses::read_pose_file(path, named(path, experiment)?),
        DataKind::TraceCsv => return trace::read_trace(path, named(path, experiment)?),
    };
    if let Some(exp) = experiment {
        let other = ds
            .episodes
            .iter()
            .map(|e| &e.experiment)
            .find(|e| *e != exp);
        if let Some(other) = other {
            return Err(LabError::Data {
                path: path.to_path_buf(),
                line: 0,
                field: "experiment".into(),
                message: format!("asked for experiment {exp}, but the data hold {other}"),
            });
        }
    }
    Ok(ds)
}

/// The experiment a file that does not say its own is named by (`EXPERIMENT=PATH`).
fn named<'a>(path: &Path, experiment: Option<&'a str>) -> Result<&'a str, LabError> {
    experiment.ok_or_else(|| LabError::Data {
        path: path.to_path_buf(),
        line: 0,
        field: "experiment".into(),
        message: "a pose file or trace does not say which preset produced it: name it \
                  (EXPERIMENT=PATH)"
            .into(),
    })
}

/// The short name of a data set read from `path`: its file or directory name.
pub(crate) fn short_name(path: &Path) -> String {
    path.file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| path.display().to_string())
}

/// A CSV file read whole, with its header and each row's line, for errors naming both.
pub(crate) struct Table<'a> {
    path: &'a Path,
    header: Vec<String>,
    rows: Vec<(usize, csv::StringRecord)>,
}

impl<'a> Table<'a> {
    /// Parses `bytes` (from `path`); every column must be one of `known`, and each of
    /// `required` must be there.
    pub fn parse(
        bytes: &[u8],
        path: &'a Path,
        known: &dyn Fn(&str) -> bool,
        required: &[&str],
    ) -> Result<Table<'a>, LabError> {
        let err = |line: usize, field: &str, message: String| LabError::Data {
            path: path.to_path_buf(),
            line,
            field: field.into(),
            message,
        };
        let mut rd = csv::ReaderBuilder::new().from_reader(bytes);
        let header: Vec<String> = rd
            .headers()
            .map_err(|e| err(1, "header", e.to_string()))?
            .iter()
            .map(|h| h.trim().to_string())
            .collect();
        for (k, h) in header.iter().enumerate() {
            if !known(h) {
                return Err(err(1, h, "not a column of this format".into()));
            }
            if header[..k].contains(h) {
                return Err(err(1, h, "appears twice".into()));
            }
        }
        if let Some(r) = required.iter().find(|r| !header.iter().any(|h| h == *r)) {
            return Err(err(1, r, "this required column is missing".into()));
        }
        let mut rows = Vec::new();
        for rec in rd.records() {
            let rec = rec.map_err(|e| {
                let line = e.position().map_or(0, |p| p.line() as usize);
                err(line, "row", e.to_string())
            })?;
            let line = rec.position().map_or(0, |p| p.line() as usize);
            rows.push((line, rec));
        }
        Ok(Table { path, header, rows })
    }

    /// The rows, in file order.
    pub fn rows(&self) -> impl Iterator<Item = Row<'_>> {
        self.rows.iter().map(move |(line, rec)| Row {
            table: self,
            line: *line,
            rec,
        })
    }

    /// The column names.
    pub fn header(&self) -> &[String] {
        &self.header
    }

    /// Whether the file has column `name`.
    pub fn has(&self, name: &str) -> bool {
        self.header.iter().any(|h| h == name)
    }
}

/// One row of a [`Table`].
pub(crate) struct Row<'a> {
    table: &'a Table<'a>,
    /// The row's line in the file (1 = the header).
    pub line: usize,
    rec: &'a csv::StringRecord,
}

impl Row<'_> {
    /// An error about `field` of this row.
    pub fn err(&self, field: &str, message: impl Into<String>) -> LabError {
        LabError::Data {
            path: self.table.path.to_path_buf(),
            line: self.line,
            field: field.into(),
            message: message.into(),
        }
    }

    /// The cell of column `name`, trimmed; `None` when the column is absent or the cell
    /// empty.
    pub fn get(&self, name: &str) -> Option<&str> {
        let k = self.table.header.iter().position(|h| h == name)?;
        self.rec.get(k).map(str::trim).filter(|s| !s.is_empty())
    }

    /// The cell of a required column.
    pub fn need(&self, name: &str) -> Result<&str, LabError> {
        self.get(name).ok_or_else(|| self.err(name, "empty"))
    }

    /// An optional unsigned integer in `lo..=hi`.
    pub fn int(&self, name: &str, lo: u32, hi: u32) -> Result<Option<u32>, LabError> {
        let Some(s) = self.get(name) else {
            return Ok(None);
        };
        let v: u32 = s
            .parse()
            .map_err(|e| self.err(name, format!("`{s}`: {e}")))?;
        if !(lo..=hi).contains(&v) {
            return Err(self.err(name, format!("{v} is not in {lo}..={hi}")));
        }
        Ok(Some(v))
    }

    /// An optional finite number in `lo..=hi`.
    pub fn num(&self, name: &str, lo: f64, hi: f64) -> Result<Option<f64>, LabError> {
        let Some(s) = self.get(name) else {
            return Ok(None);
        };
        let v: f64 = s
            .parse()
            .map_err(|e| self.err(name, format!("`{s}`: {e}")))?;
        if !(v.is_finite() && (lo..=hi).contains(&v)) {
            return Err(self.err(name, format!("{v} is not in {lo}..={hi}")));
        }
        Ok(Some(v))
    }
}

/// Largest coordinate accepted, cm (a platform is a metre or two across).
pub(crate) const MAX_COORD_CM: f64 = 10_000.0;
/// Longest episode accepted, s.
pub(crate) const MAX_DURATION_S: f64 = 1e6;
/// Most iterations accepted in one episode.
pub(crate) const MAX_ITERATIONS: u32 = 1_000_000;
