//! The command line's side of the file lookup (`brids_env::shipped`): files named on the
//! command line, a note for each local file used instead of a built-in one, and `brids
//! init`, which writes the built-in files out for editing.

use crate::output::{outln, to_stderr};
use crate::usage;

use brids_env::shipped::{self, Kind};
use brids_lab::preset;
use std::path::{Path, PathBuf};

/// Finds a file named on the command line (a path, or a name of its kind: `reward`,
/// `fake-lab`), noting on stderr a local file used instead of a built-in one. Not found
/// is a usage error (exit 2) listing every place looked.
pub fn find(kind: Kind, arg: &Path) -> anyhow::Result<PathBuf> {
    let root = preset::repo_root();
    let found =
        shipped::find(kind, &arg.to_string_lossy(), &root).map_err(|e| usage(e.to_string()))?;
    note_shadows([found.path.as_path()]);
    Ok(found.path)
}

/// Finds and loads a rig named on the command line; a rig that is missing or does not
/// load is a usage error (exit 2). (The camera commands' rigs; `fake-lab` and `live`
/// find theirs with [`find`].)
#[cfg(feature = "camera")]
pub fn open_rig(arg: &Path) -> anyhow::Result<(PathBuf, brids_live::rig::Rig)> {
    let path = find(Kind::Rig, arg)?;
    let rig = brids_live::rig::Rig::from_file(&path).map_err(|e| usage(e.to_string()))?;
    Ok((path, rig))
}

/// Writes a note on stderr for each of `paths` that is used instead of a built-in file.
pub fn note_shadows<'a>(paths: impl IntoIterator<Item = &'a Path>) {
    let root = preset::repo_root();
    let mut seen = Vec::new();
    for p in paths {
        if seen.contains(&p) {
            continue;
        }
        seen.push(p);
        if let Some(note) = shipped::shadow_note(p, &root) {
            to_stderr(&note);
        }
    }
}

/// Notes the inputs of `presets` that are local files used instead of built-in ones.
pub fn note_inputs(presets: &[brids_lab::preset::Preset]) -> anyhow::Result<()> {
    let inputs = brids_lab::inputs::collect(presets, true).map_err(crate::lab)?;
    note_shadows(inputs.iter().map(|i| Path::new(&i.path)));
    Ok(())
}

/// A new run directory under `runs/` of the working directory.
pub fn new_run_dir() -> anyhow::Result<PathBuf> {
    brids_lab::run::new_run_dir(Path::new("runs")).map_err(crate::lab)
}

/// Options of `brids init`.
#[derive(Debug, clap::Args)]
pub struct InitArgs {
    /// Where to write them: `configs` of the working directory by default, which brids
    /// then reads before its built-in copy (a user-wide copy: `~/.config/brids`).
    #[arg(default_value = "configs")]
    pub dir: PathBuf,
    /// Overwrite files that exist.
    #[arg(long)]
    pub force: bool,
}

/// `brids init [DIR]`: the built-in presets, FIS files, arenas, rigs, sweeps and default
/// configs, written into DIR with the layout of the repository's `configs/`. Refuses
/// (exit 2, every such file named) to overwrite a file without `--force`.
pub fn init(args: InitArgs) -> anyhow::Result<()> {
    let files: Vec<(PathBuf, &str)> = shipped::built_in_files()
        .iter()
        .map(|(name, text)| {
            let rel = name.strip_prefix("configs/").unwrap_or(name);
            (args.dir.join(rel), *text)
        })
        .collect();
    let existing: Vec<String> = files
        .iter()
        .filter(|(p, _)| p.exists())
        .map(|(p, _)| p.display().to_string())
        .collect();
    if !existing.is_empty() && !args.force {
        return Err(usage(format!(
            "{} of the {} files exist already (give --force to overwrite them):\n  - {}",
            existing.len(),
            files.len(),
            existing.join("\n  - ")
        )));
    }
    for (path, text) in &files {
        if let Some(parent) = path.parent() {
            std::fs::create_dir_all(parent)
                .map_err(|e| anyhow::anyhow!("creating {}: {e}", parent.display()))?;
        }
        brids_lab::record::write_atomic(path, text.as_bytes()).map_err(crate::lab)?;
    }
    outln!(
        "wrote {} files to {} (experiments/, ablations/, fis/, arenas/, rig/, sweeps/)",
        files.len(),
        args.dir.display()
    )?;
    if args.dir == Path::new("configs") {
        outln!("brids now reads them before its built-in copy; edit them in place")?;
    }
    Ok(())
}
