//! sbatch scripts for a fit on Slurm (`brids model fit --slurm`): each generation's
//! batches of proposals as one job array, and after it (the barrier) a driver job that
//! runs the same `brids model fit` command again. The driver reads the batches, goes on
//! with the fit as far as they take it, and submits the next array and driver, until
//! the fit ends and writes its files. A batch is the same wherever it runs
//! ([`super::batches`]), so the result is that of the fit run on one machine.
//!
//! Array task k of an array with offset o simulates batch o + k (`--slurm-task T:o`,
//! the binary adding `SLURM_ARRAY_TASK_ID`), so indices stay below `MaxArraySize`.

use crate::slurm::{Header, SlurmOptions, quote};
use crate::sweep::shard::array_list;
use std::path::Path;

/// What the scripts run: the binary, the directory its relative paths start from, and
/// the `brids model fit` arguments as given (with `--slurm`).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct FitCommand<'a> {
    /// The `brids` binary (on a path every node sees).
    pub exe: &'a Path,
    /// The directory the command was given in.
    pub cwd: &'a Path,
    /// The arguments after `brids`.
    pub args: &'a [String],
}

impl FitCommand<'_> {
    fn line(&self, extra: &str) -> String {
        let mut s = format!("exec {}", quote(&self.exe.display().to_string()));
        for a in self.args {
            s.push(' ');
            s.push_str(&quote(a));
        }
        s.push_str(extra);
        s.push('\n');
        s
    }
}

/// The job array simulating `batches` (sorted, all ≥ `batches[0]`, fewer apart than
/// the cluster's `MaxArraySize`) of generation `t` of the fit in `dir`.
pub fn array_script(
    dir: &Path,
    cmd: &FitCommand,
    t: usize,
    batches: &[u64],
    o: &SlurmOptions,
) -> String {
    let offset = batches.first().copied().unwrap_or(0);
    let local: Vec<usize> = batches.iter().map(|b| (b - offset) as usize).collect();
    let mut array = array_list(&local);
    if let Some(k) = o.array_limit {
        array.push_str(&format!("%{k}"));
    }
    let mut s = Header {
        job_name: format!("brids-fit-gen{t:03}"),
        array: Some(array),
        dependency: None,
        output: dir.join("slurm").join("%A_%a.log"),
        chdir: Some(cmd.cwd.to_path_buf()),
    }
    .text(o);
    s.push_str(&cmd.line(&format!(" --slurm-task {t}:{offset}")));
    s
}

/// The driver that goes on with the fit in `dir` once job `after` has succeeded; it
/// needs one CPU (it simulates nothing).
pub fn driver_script(dir: &Path, cmd: &FitCommand, after: &str, o: &SlurmOptions) -> String {
    let one_cpu = SlurmOptions {
        cpus_per_task: Some(1),
        ..o.clone()
    };
    let mut s = Header {
        job_name: "brids-fit-driver".into(),
        array: None,
        dependency: Some(format!("afterok:{after}")),
        output: dir.join("slurm").join("driver-%j.log"),
        chdir: Some(cmd.cwd.to_path_buf()),
    }
    .text(&one_cpu);
    s.push_str(&cmd.line(""));
    s
}

/// `T:FIRST` of `--slurm-task` and the array task id: (generation, batch).
pub fn parse_task(spec: &str, task_id: Option<&str>) -> Result<(usize, u64), String> {
    let (t, first) = spec
        .split_once(':')
        .ok_or_else(|| format!("--slurm-task {spec}: expected GENERATION:FIRST_BATCH"))?;
    let t: usize = t
        .parse()
        .map_err(|_| format!("--slurm-task {spec}: generation {t:?} is not a number"))?;
    let first: u64 = first
        .parse()
        .map_err(|_| format!("--slurm-task {spec}: first batch {first:?} is not a number"))?;
    let id = task_id.ok_or("--slurm-task outside a Slurm array: SLURM_ARRAY_TASK_ID is not set")?;
    let k: u64 = id
        .parse()
        .map_err(|_| format!("SLURM_ARRAY_TASK_ID {id:?} is not a number"))?;
    Ok((t, first + k))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cmd<'a>(args: &'a [String]) -> FitCommand<'a> {
        FitCommand {
            exe: Path::new("/bin/brids"),
            cwd: Path::new("/home/lab"),
            args,
        }
    }

    #[test]
    fn an_array_runs_its_batches_by_offset() {
        let args: Vec<String> = ["model", "fit", "--data", "my data", "--slurm"]
            .map(String::from)
            .into();
        let o = SlurmOptions {
            array_limit: Some(4),
            ..SlurmOptions::default()
        };
        // Batches 12, 13, 15 of generation 3: offset 12, indices 0-1,3.
        let s = array_script(Path::new("/fit"), &cmd(&args), 3, &[12, 13, 15], &o);
        assert!(s.contains("#SBATCH --array=0-1,3%4\n"), "{s}");
        assert!(s.contains("#SBATCH --job-name=brids-fit-gen003\n"));
        assert!(s.contains("#SBATCH --output=/fit/slurm/%A_%a.log\n"));
        assert!(s.contains("cd '/home/lab'\n"));
        assert!(s.ends_with(
            "exec '/bin/brids' 'model' 'fit' '--data' 'my data' '--slurm' --slurm-task 3:12\n"
        ));
    }

    #[test]
    fn the_driver_waits_for_the_array_on_one_cpu() {
        let args: Vec<String> = vec!["model".into(), "fit".into()];
        let o = SlurmOptions {
            cpus_per_task: Some(8),
            ..SlurmOptions::default()
        };
        let s = driver_script(Path::new("/fit"), &cmd(&args), "4711", &o);
        assert!(s.contains("#SBATCH --dependency=afterok:4711\n"), "{s}");
        assert!(s.contains("#SBATCH --cpus-per-task=1\n"));
        assert!(!s.contains("--array"));
        assert!(s.ends_with("exec '/bin/brids' 'model' 'fit'\n"));
    }

    #[test]
    fn a_task_is_its_offset_plus_the_array_index() {
        assert_eq!(parse_task("3:12", Some("5")), Ok((3, 17)));
        let e = parse_task("3:12", None).unwrap_err();
        assert!(e.contains("SLURM_ARRAY_TASK_ID"), "{e}");
        assert!(
            parse_task("x:1", Some("0"))
                .unwrap_err()
                .contains("generation")
        );
        assert!(
            parse_task("3", Some("0"))
                .unwrap_err()
                .contains("GENERATION:FIRST")
        );
    }
}
