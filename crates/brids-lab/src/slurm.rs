//! What every sbatch script brids writes has in common (a sweep's job arrays,
//! `sweep::slurm`; a fit's batch arrays and its driver, `model::fit_slurm`): the options
//! a user gives for the cluster and the script's `#SBATCH` header.

use std::path::PathBuf;

/// What the scripts ask Slurm for.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct SlurmOptions {
    /// `--partition`.
    pub partition: Option<String>,
    /// `--time` (Slurm syntax, `1:00:00`).
    pub time: Option<String>,
    /// `--cpus-per-task`: also the task's threads (through `SLURM_CPUS_PER_TASK`).
    pub cpus_per_task: Option<usize>,
    /// At most this many tasks of an array at once (`--array=...%K`).
    pub array_limit: Option<usize>,
    /// The cluster's `MaxArraySize`: array indices must stay below it.
    pub max_array_size: usize,
    /// Lines put before the command (`module load ...`).
    pub setup: Vec<String>,
}

/// One script's header: `#SBATCH` lines, `set -euo pipefail`, the setup lines.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Header {
    /// `--job-name`.
    pub job_name: String,
    /// `--array` (with its `%K` limit), for a job array.
    pub array: Option<String>,
    /// `--dependency`, e.g. `afterok:123`; the job is cancelled when it can never be met.
    pub dependency: Option<String>,
    /// `--output` (Slurm's `%A`, `%a`, `%j` patterns).
    pub output: PathBuf,
    /// A directory to `cd` into before the setup lines (relative paths of the command).
    pub chdir: Option<PathBuf>,
}

impl Header {
    /// The header's text, with `o`'s partition, time, CPUs and setup lines.
    pub fn text(&self, o: &SlurmOptions) -> String {
        let mut s = String::from("#!/bin/bash\n");
        s.push_str(&format!("#SBATCH --job-name={}\n", self.job_name));
        if let Some(a) = &self.array {
            s.push_str(&format!("#SBATCH --array={a}\n"));
        }
        // A node failure puts the task back in the queue; every file a task writes is
        // written atomically, so a re-run is safe.
        s.push_str("#SBATCH --requeue\n");
        s.push_str(&format!("#SBATCH --output={}\n", self.output.display()));
        if let Some(d) = &self.dependency {
            s.push_str(&format!("#SBATCH --dependency={d}\n"));
            s.push_str("#SBATCH --kill-on-invalid-dep=yes\n");
        }
        if let Some(p) = &o.partition {
            s.push_str(&format!("#SBATCH --partition={p}\n"));
        }
        if let Some(t) = &o.time {
            s.push_str(&format!("#SBATCH --time={t}\n"));
        }
        if let Some(c) = o.cpus_per_task {
            s.push_str(&format!("#SBATCH --cpus-per-task={c}\n"));
        }
        s.push_str("set -euo pipefail\n");
        if let Some(d) = &self.chdir {
            s.push_str(&format!("cd {}\n", quote(&d.display().to_string())));
        }
        for l in &o.setup {
            s.push_str(l);
            s.push('\n');
        }
        s
    }
}

/// `s` quoted for bash: in single quotes, each `'` written `'\''`.
pub fn quote(s: &str) -> String {
    format!("'{}'", s.replace('\'', r"'\''"))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quotes_survive_bash() {
        assert_eq!(quote("it's"), r"'it'\''s'");
        assert_eq!(quote("a b"), "'a b'");
    }

    #[test]
    fn a_dependent_job_is_cancelled_when_its_dependency_fails() {
        let h = Header {
            job_name: "j".into(),
            array: None,
            dependency: Some("afterok:42".into()),
            output: "/d/slurm/driver-%j.log".into(),
            chdir: Some("/work dir".into()),
        };
        let o = SlurmOptions {
            setup: vec!["module load rust".into()],
            ..SlurmOptions::default()
        };
        let t = h.text(&o);
        assert!(t.contains("#SBATCH --dependency=afterok:42\n#SBATCH --kill-on-invalid-dep=yes\n"));
        assert!(!t.contains("--array"));
        assert!(
            t.ends_with("set -euo pipefail\ncd '/work dir'\nmodule load rust\n"),
            "{t}"
        );
    }
}
