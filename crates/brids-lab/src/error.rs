//! The crate's one error type.

use std::path::PathBuf;

/// Everything that can go wrong in brids-lab. Each variant names the file, field or
/// argument at fault. [`LabError::is_usage`] tells a command line whether the user's input
/// was at fault (exit code 2) or the run itself failed (exit code 1).
#[derive(Debug, thiserror::Error)]
pub enum LabError {
    /// A file could not be read or written.
    #[error("{path}: {source}")]
    Io {
        /// The file or directory.
        path: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
    /// A file could not be written; `action` names the step that failed.
    #[error("{path}: {action}: {source}")]
    Write {
        /// The file or directory the step worked on (the target, its temporary file, or
        /// its directory).
        path: PathBuf,
        /// The step (`creating directory`, `renaming temporary file over it`, ...).
        action: &'static str,
        /// The I/O error.
        source: std::io::Error,
    },
    /// A preset could not be parsed (TOML syntax, unknown or mistyped field).
    #[error("preset {path}: {message}")]
    PresetParse {
        /// The preset file.
        path: PathBuf,
        /// The parser's message (names the field, line and column).
        message: String,
    },
    /// A preset parsed but some values are invalid; every problem is listed.
    #[error("preset {path} is invalid:{}", .problems.iter().map(|p| format!("\n  - {p}")).collect::<String>())]
    PresetInvalid {
        /// The preset file.
        path: PathBuf,
        /// `field: problem`, one per problem.
        problems: Vec<String>,
    },
    /// A config file (a preset, FIS file, arena, sweep) is nowhere the file lookup
    /// looked; the message lists the places.
    #[error(transparent)]
    NotFound(brids_env::EnvError),
    /// A `--set KEY=VALUE` override is malformed or clashes with the preset.
    #[error("--set {spec}: {message}")]
    Override {
        /// The override as given.
        spec: String,
        /// What is wrong.
        message: String,
    },
    /// The learner rejected its configuration or failed.
    #[error("learner: {0}")]
    Learn(#[from] brids_learn::LearnError),
    /// The simulator rejected its configuration or failed.
    #[error("simulator: {0}")]
    Sim(#[from] brids_sim::SimError),
    /// The arena file could not be read or is invalid.
    #[error("arena: {0}")]
    Arena(#[from] brids_env::EnvError),
    /// The learner's tables have one field per arena area; the two files disagree.
    #[error(
        "preset {preset}: learner.fields = {fields}, but the arena {arena} has {areas} areas \
         (one Q-table per robot and area: set learner.fields = {areas} or use another arena)"
    )]
    FieldCount {
        /// The preset file.
        preset: PathBuf,
        /// The arena file.
        arena: PathBuf,
        /// `learner.fields`.
        fields: usize,
        /// Areas in the arena.
        areas: usize,
    },
    /// The world (simulator or live platform) failed during an episode.
    #[error("world: {0}")]
    World(Box<dyn std::error::Error + Send + Sync>),
    /// The actor (learner or scripted policy) failed during an episode.
    #[error("actor: {0}")]
    Actor(Box<dyn std::error::Error + Send + Sync>),
    /// A fuzzy system file could not be loaded.
    #[error("fuzzy system {path}: {message}")]
    Fis {
        /// The FCL file.
        path: PathBuf,
        /// The parser's message (line and column).
        message: String,
    },
    /// A run directory is missing a file or holds something unexpected.
    #[error("run directory {path}: {message}")]
    RunDir {
        /// The run directory or file in it.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
    /// A record file (CSV, JSON) is malformed.
    #[error("{path}: {message}")]
    Record {
        /// The file.
        path: PathBuf,
        /// What is wrong (with line where known).
        message: String,
    },
    /// The run was stopped on purpose before it finished (`stop_after_episodes`).
    #[error("run stopped after {episodes} episodes as asked; `brids resume` continues it")]
    Stopped {
        /// Episodes completed in this process.
        episodes: usize,
    },
    /// An argument is out of range.
    #[error("{0}")]
    Usage(String),
    /// A file a preset names (arena, FIS, parameters) cannot be used: missing, not a
    /// regular file, too large, not UTF-8.
    #[error("{what} {path}: {message}")]
    Input {
        /// Who names it (`preset B: sim.arena`).
        what: String,
        /// The file.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
    /// Another process holds the run directory's lock.
    #[error(
        "run directory {dir} is in use by another brids process ({}, holding {dir}/run.lock); wait for it to end or stop it",
        .pid.map_or("pid unknown".to_string(), |p| format!("pid {p}"))
    )]
    Locked {
        /// The run directory.
        dir: PathBuf,
        /// The holder's process id, as it wrote it in the lock file.
        pid: Option<u32>,
    },
    /// `resume` found inputs or a build that differ from the run's record.
    #[error(
        "run directory {dir}: the inputs changed since the run started:{}\n`brids resume --accept-changed-inputs` continues anyway (recorded in run.json)",
        .changes.iter().map(|c| format!("\n  - {c}")).collect::<String>()
    )]
    InputsChanged {
        /// The run directory.
        dir: PathBuf,
        /// One line per changed file or build property.
        changes: Vec<String>,
    },
    /// The live platform failed: a rig file, a robot, the tracker, the table.
    #[error(transparent)]
    Live(#[from] brids_live::LiveError),
    /// Live episodes were aborted too many times in a row: something on the table
    /// needs a person (the reasons are in `aborted.csv`).
    #[error(
        "{aborts} live episodes aborted in a row (the last: {last}); fix the table, then continue with `brids live --resume {}`",
        .dir.display()
    )]
    TooManyAborts {
        /// The run directory.
        dir: PathBuf,
        /// Aborts in a row.
        aborts: usize,
        /// The last one's reason in words.
        last: String,
    },
    /// The run was interrupted (Ctrl-C) and stopped at an episode boundary.
    #[error(
        "interrupted: stopped at an episode boundary, every finished replication saved; continue with `brids resume {}`",
        .dir.display()
    )]
    Interrupted {
        /// The run directory.
        dir: PathBuf,
    },
    /// An input file for the viewer (a trace or iterations CSV, a learner state) is
    /// malformed; `line` is 1-based, 0 when the file as a whole is at fault.
    #[error("{path}{}: {message}", if *.line > 0 { format!(":{}", .line) } else { String::new() })]
    Malformed {
        /// The file.
        path: PathBuf,
        /// The line at fault (1 = the header), or 0.
        line: usize,
        /// What is wrong (names the column where one is at fault).
        message: String,
    },
    /// The input of a fuzzy-system command is malformed: a `NAME=VALUE` argument, a CSV
    /// table (header, field; with its line), a choice of axes.
    #[error("{0}")]
    FisInput(String),
    /// Reading a command's input stream failed.
    #[error("reading the input: {source}")]
    ReadInput {
        /// The I/O error.
        source: std::io::Error,
    },
    /// Writing a command's output stream failed (a closed pipe: its kind is
    /// `BrokenPipe`, which a command line ends on quietly).
    #[error("writing the output: {source}")]
    WriteOutput {
        /// The I/O error.
        source: std::io::Error,
    },
    /// A sweep file or sweep directory is invalid; every problem is listed, each naming
    /// its field (or file).
    #[error("sweep {path} is invalid:{}", .problems.iter().map(|p| format!("\n  - {p}")).collect::<String>())]
    Sweep {
        /// The sweep file or directory.
        path: PathBuf,
        /// `field: problem`, one per problem.
        problems: Vec<String>,
    },
    /// A data file for the fit (observations, a run's or live run's records, a pose
    /// file) is malformed or out of range; `line` is 1-based (1 = the header), 0 when
    /// the file as a whole is at fault; `field` names the column or key.
    #[error("{path}{}: {field}: {message}", if *.line > 0 { format!(":{}", .line) } else { String::new() })]
    Data {
        /// The file.
        path: PathBuf,
        /// The line at fault, or 0.
        line: usize,
        /// The column or key at fault.
        field: String,
        /// What is wrong.
        message: String,
    },
}

impl LabError {
    /// Whether the user's input (preset, override, argument, run directory) is at fault.
    pub fn is_usage(&self) -> bool {
        matches!(
            self,
            LabError::PresetParse { .. }
                | LabError::PresetInvalid { .. }
                | LabError::NotFound(_)
                | LabError::Override { .. }
                | LabError::RunDir { .. }
                | LabError::Usage(_)
                | LabError::Malformed { .. }
                | LabError::FisInput(_)
                | LabError::Sweep { .. }
                | LabError::Data { .. }
                | LabError::Fis { .. }
                | LabError::FieldCount { .. }
                | LabError::Arena(
                    brids_env::EnvError::Parse { .. } | brids_env::EnvError::Invalid { .. }
                )
                | LabError::Input { .. }
                | LabError::InputsChanged { .. }
                | LabError::Learn(
                    brids_learn::LearnError::ConfigParse { .. }
                        | brids_learn::LearnError::ConfigInvalid { .. }
                )
                | LabError::Sim(brids_sim::SimError::Env(
                    brids_env::EnvError::Parse { .. } | brids_env::EnvError::Invalid { .. }
                ))
        )
    }

    pub(crate) fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        LabError::Io {
            path: path.into(),
            source,
        }
    }
}
