//! sbatch scripts for a sweep: one job array over the shards still to run, split into
//! several arrays when an index would reach the cluster's `MaxArraySize`.
//!
//! Array task k of a script with offset o runs shard o + k (`brids sweep run DIR --shard
//! env --shard-offset o`): the task id is the shard index less the offset, so an array's
//! indices stay below `MaxArraySize` however many shards there are.

use std::path::Path;

pub use crate::slurm::SlurmOptions;
use crate::slurm::{Header, quote};

/// One sbatch script: its shards and its text.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Script {
    /// The shards it runs.
    pub shards: Vec<usize>,
    /// The script.
    pub text: String,
}

/// Scripts running `shards` (sorted) of the sweep in `dir` with the binary `exe`.
pub fn scripts(
    dir: &Path,
    exe: &Path,
    plan_hash: &str,
    shards: &[usize],
    o: &SlurmOptions,
) -> Vec<Script> {
    let size = o.max_array_size.max(1);
    let mut by_block: std::collections::BTreeMap<usize, Vec<usize>> = Default::default();
    for s in shards {
        by_block.entry(s / size).or_default().push(*s);
    }
    by_block
        .into_iter()
        .map(|(block, shards)| {
            let offset = block * size;
            let local: Vec<usize> = shards.iter().map(|s| s - offset).collect();
            Script {
                text: script(dir, exe, plan_hash, offset, &local, o),
                shards,
            }
        })
        .collect()
}

fn script(
    dir: &Path,
    exe: &Path,
    plan_hash: &str,
    offset: usize,
    local: &[usize],
    o: &SlurmOptions,
) -> String {
    let mut array = super::shard::array_list(local);
    if let Some(k) = o.array_limit {
        array.push_str(&format!("%{k}"));
    }
    let mut s = Header {
        job_name: format!("brids-sweep-{}", &plan_hash[..8]),
        array: Some(array),
        dependency: None,
        output: dir.join("slurm").join("%A_%a.log"),
        chdir: None,
    }
    .text(o);
    s.push_str(&format!(
        "exec {} sweep run {} --shard env --shard-offset {offset}\n",
        quote(&exe.display().to_string()),
        quote(&dir.display().to_string())
    ));
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn arrays_split_below_max_array_size() {
        let o = SlurmOptions {
            max_array_size: 4,
            array_limit: Some(2),
            ..SlurmOptions::default()
        };
        // Shards 1, 2, 5, 6, 7, 9 with MaxArraySize 4: blocks [0, 4) [4, 8) [8, 12),
        // offsets 0, 4, 8, array indices 1-2, 1-3, 1.
        let s = scripts(
            Path::new("/d"),
            Path::new("/bin/brids"),
            "0123456789abcdef",
            &[1, 2, 5, 6, 7, 9],
            &o,
        );
        assert_eq!(s.len(), 3);
        assert!(s[0].text.contains("--array=1-2%2\n"), "{}", s[0].text);
        assert!(s[1].text.contains("--array=1-3%2\n"));
        assert!(s[1].text.contains("--shard env --shard-offset 4\n"));
        assert!(s[2].text.contains("--array=1%2\n"));
        assert!(s[2].text.contains("--shard-offset 8\n"));
        assert!(s[0].text.contains("#SBATCH --requeue\n"));
        assert_eq!(s[1].shards, [5, 6, 7]);
    }
}
