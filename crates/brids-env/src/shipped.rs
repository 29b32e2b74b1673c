//! Where brids finds a config file: the one lookup every command and crate uses for
//! presets, FIS files, arenas, rigs, sweeps and the default configs.
//!
//! A name or path is tried, in order:
//! 1. as given, relative to the working directory;
//! 2. in `configs/` of the base directory (the working directory, or `$BRIDS_ROOT`);
//! 3. in the user's config directory (`$XDG_CONFIG_HOME/brids`, else `~/.config/brids`),
//!    laid out as `configs/` is (`brids init ~/.config/brids` fills it);
//! 4. in the copy of `configs/` built into the binary.
//!
//! A bare name (`reward`, `B`) is tried in the folders of its [`Kind`] (`fis/reward.fcl`);
//! a path is tried as it is, with a leading `configs/` removed for steps 2–4, so the docs'
//! `configs/fis/reward.fcl` works from any directory. A built-in file is named by the path
//! `built-in:configs/...`, which every reader of config files accepts through
//! [`read_to_string`] and which a run records with the file's hash.

use crate::EnvError;
use std::path::{Component, Path, PathBuf};

include!(concat!(env!("OUT_DIR"), "/shipped.rs"));

/// How a built-in file's path starts (`built-in:configs/fis/reward.fcl`).
pub const BUILT_IN: &str = "built-in:";

/// What is looked for; it decides the folders and extension a bare name is tried with.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kind {
    /// An experiment preset (`experiments/NAME.toml`, `ablations/NAME.toml`).
    Preset,
    /// A fuzzy inference system (`fis/NAME.fcl`).
    Fis,
    /// An arena (`NAME.toml`, `arenas/NAME.toml`).
    Arena,
    /// A rig (`rig/NAME.toml`).
    Rig,
    /// A sweep (`sweeps/NAME.toml`).
    Sweep,
    /// Any file named by its path (a preset's `fis`, `arena`, `params`).
    File,
}

impl Kind {
    /// The folders below `configs/` a bare name is tried in.
    fn folders(self) -> &'static [&'static str] {
        match self {
            Kind::Preset => &["experiments/", "ablations/"],
            Kind::Fis => &["fis/"],
            Kind::Arena => &["", "arenas/"],
            Kind::Rig => &["rig/"],
            Kind::Sweep => &["sweeps/"],
            Kind::File => &[""],
        }
    }
    fn extension(self) -> &'static str {
        match self {
            Kind::Fis => "fcl",
            _ => "toml",
        }
    }
    /// What it is called in messages.
    pub fn what(self) -> &'static str {
        match self {
            Kind::Preset => "preset",
            Kind::Fis => "FIS file",
            Kind::Arena => "arena",
            Kind::Rig => "rig",
            Kind::Sweep => "sweep",
            Kind::File => "config file",
        }
    }
    /// The built-in files of this kind, by the names they can be asked for (`B`, `reward`).
    pub fn built_in_names(self) -> Vec<String> {
        let ext = format!(".{}", self.extension());
        let mut names: Vec<String> = FILES
            .iter()
            .filter_map(|(name, _)| {
                let rel = name.strip_prefix("configs/")?;
                self.folders().iter().find_map(|f| {
                    let stem = rel.strip_prefix(f)?.strip_suffix(&ext)?;
                    (!stem.contains('/')).then(|| stem.to_string())
                })
            })
            .collect();
        names.sort();
        names.dedup();
        names
    }
}

/// Which step of the lookup found a file.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Origin {
    /// The path as given.
    Given,
    /// `configs/` of the base directory.
    Local,
    /// The user's config directory.
    User,
    /// The copy built into the binary.
    BuiltIn,
}

/// A file the lookup found.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Found {
    /// Its path: as given (step 1), absolute (steps 2 and 3), or `built-in:configs/...`.
    pub path: PathBuf,
    /// Which step found it.
    pub origin: Origin,
}

/// The built-in file (`configs/...`) that `path`, a file in `configs/` of `base` or in
/// the user's config directory, is used instead of.
pub fn shadowed_by(path: &Path, base: &Path) -> Option<&'static str> {
    let path = absolute(path);
    let local = absolute(&base.join("configs"));
    let user = user_dir().map(|u| absolute(&u));
    let rel = path
        .strip_prefix(&local)
        .ok()
        .or_else(|| path.strip_prefix(user.as_ref()?).ok())?;
    let name = format!("configs/{}", rel.to_str()?);
    FILES.iter().find(|(n, _)| *n == name).map(|(n, _)| *n)
}

/// A line for the output naming `path` when it is used instead of a built-in file
/// ([`shadowed_by`]), and whether its contents differ; `None` otherwise.
pub fn shadow_note(path: &Path, base: &Path) -> Option<String> {
    let name = shadowed_by(path, base)?;
    let same = std::fs::read_to_string(path).ok().as_deref() == built_in_text(name);
    Some(format!(
        "note: {} is used instead of the built-in {name} ({})",
        path.display(),
        if same { "same contents" } else { "edited" }
    ))
}

/// The built-in files: (`configs/...` name, contents), sorted by name (for `brids init`).
pub fn built_in_files() -> &'static [(&'static str, &'static str)] {
    FILES
}

/// The contents of built-in file `name` (`configs/fis/reward.fcl`).
pub fn built_in_text(name: &str) -> Option<&'static str> {
    FILES.iter().find(|(n, _)| *n == name).map(|(_, t)| *t)
}

/// The built-in file a `built-in:` path names (`..` and `.` resolved), as (name, text);
/// `None` for any other path.
pub fn built_in(path: &Path) -> Option<(&'static str, &'static str)> {
    let rest = path.to_str()?.strip_prefix(BUILT_IN)?;
    let name = normalize(rest)?;
    FILES.iter().find(|(n, _)| *n == name).copied()
}

/// `a/b/../c` → `a/c`; `None` if `..` climbs above the start.
fn normalize(rel: &str) -> Option<String> {
    let mut parts: Vec<&str> = Vec::new();
    for c in Path::new(rel).components() {
        match c {
            Component::Normal(s) => parts.push(s.to_str()?),
            Component::ParentDir => {
                parts.pop()?;
            }
            Component::CurDir => {}
            _ => return None,
        }
    }
    Some(parts.join("/"))
}

/// Reads a config file, from disk or (a `built-in:` path) from the binary.
pub fn read_to_string(path: &Path) -> std::io::Result<String> {
    if path.to_str().is_some_and(|s| s.starts_with(BUILT_IN)) {
        return built_in(path).map(|(_, t)| t.to_string()).ok_or_else(|| {
            std::io::Error::new(std::io::ErrorKind::NotFound, "no such built-in file")
        });
    }
    std::fs::read_to_string(path)
}

/// The user's config directory: `$XDG_CONFIG_HOME/brids`, else `$HOME/.config/brids`.
pub fn user_dir() -> Option<PathBuf> {
    let nonempty = |k: &str| std::env::var_os(k).filter(|v| !v.is_empty());
    nonempty("XDG_CONFIG_HOME")
        .map(PathBuf::from)
        .or_else(|| nonempty("HOME").map(|h| PathBuf::from(h).join(".config")))
        .map(|d| d.join("brids"))
}

/// The names below `configs/` that `name` is tried as in steps 2–4.
fn relative_names(kind: Kind, name: &str) -> Vec<String> {
    let path = Path::new(name);
    if path.is_absolute() || name.is_empty() {
        return Vec::new();
    }
    let bare = !name.contains('/') && path.extension().is_none();
    if bare {
        return kind
            .folders()
            .iter()
            .map(|f| format!("{f}{name}.{}", kind.extension()))
            .collect();
    }
    let rel = normalize(name).unwrap_or_default();
    let rel = rel.strip_prefix("configs/").unwrap_or(&rel).to_string();
    if rel.is_empty() {
        Vec::new()
    } else {
        vec![rel]
    }
}

/// Finds `name` (a name of its kind or a path) by the lookup of this module, `base`
/// holding the local `configs/`. The error lists every place looked, and the built-in
/// names of the kind.
pub fn find(kind: Kind, name: &str, base: &Path) -> Result<Found, EnvError> {
    if built_in(Path::new(name)).is_some() {
        return Ok(found(PathBuf::from(name), Origin::BuiltIn));
    }
    let rels = relative_names(kind, name);
    let mut looked = Vec::new();
    let given = Path::new(name);
    if given.is_file() {
        return Ok(found(given.to_path_buf(), Origin::Given));
    }
    looked.push(given.display().to_string());
    let user = user_dir();
    let dirs = [
        (Some(base.join("configs")), Origin::Local),
        (user, Origin::User),
    ];
    for (dir, origin) in dirs {
        let Some(dir) = dir else { continue };
        for rel in &rels {
            let p = dir.join(rel);
            if p.is_file() {
                return Ok(found(absolute(&p), origin));
            }
            looked.push(p.display().to_string());
        }
    }
    for rel in &rels {
        let b = format!("configs/{rel}");
        if built_in_text(&b).is_some() {
            return Ok(found(
                PathBuf::from(format!("{BUILT_IN}{b}")),
                Origin::BuiltIn,
            ));
        }
        looked.push(format!("{BUILT_IN}{b}"));
    }
    Err(EnvError::NotFound {
        what: kind.what(),
        name: name.to_string(),
        looked,
        known: kind.built_in_names(),
    })
}

fn found(path: PathBuf, origin: Origin) -> Found {
    Found { path, origin }
}

fn absolute(p: &Path) -> PathBuf {
    std::path::absolute(p).unwrap_or_else(|_| p.to_path_buf())
}

/// A relative path inside a config file that lives in folder `dir` (a rig's arena):
/// beside the file if it exists there, else the built-in file it names from `folder` of
/// `configs/` (a rig copied out of `configs/rig/` keeps its `../arena_v1.toml`), else the
/// path beside the file (whose read error names it).
pub fn beside(dir: &Path, rel: &Path, folder: &str) -> PathBuf {
    if built_in(rel).is_some() {
        return rel.to_path_buf();
    }
    let near = dir.join(rel);
    if rel.is_absolute() || built_in(&near).is_some() || near.is_file() {
        return near;
    }
    let from_built_in = PathBuf::from(format!("{BUILT_IN}configs/{folder}")).join(rel);
    match built_in(&from_built_in) {
        Some((name, _)) => PathBuf::from(format!("{BUILT_IN}{name}")),
        None => near,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_table_holds_configs() {
        assert!(
            built_in_text("configs/fis/reward.fcl").is_some_and(|t| t.contains("FUNCTION_BLOCK"))
        );
        assert!(Kind::Preset.built_in_names().contains(&"B".to_string()));
        assert!(Kind::Fis.built_in_names() == ["expertise", "reward"]);
        assert!(
            Kind::Arena
                .built_in_names()
                .contains(&"arena_v1".to_string())
        );
    }

    #[test]
    fn built_in_paths_resolve_dot_dot() {
        let p = Path::new("built-in:configs/rig/../arena_v1.toml");
        assert_eq!(built_in(p).map(|(n, _)| n), Some("configs/arena_v1.toml"));
        assert!(built_in(Path::new("built-in:../../etc/passwd")).is_none());
        assert!(read_to_string(Path::new("built-in:configs/none.toml")).is_err());
    }

    #[test]
    fn names_and_paths_reach_the_built_in_copy() {
        let empty = tempfile::tempdir().unwrap();
        for (kind, name) in [
            (Kind::Fis, "reward"),
            (Kind::Fis, "configs/fis/reward.fcl"),
            (Kind::Preset, "B"),
            (Kind::Preset, "B+-fields"),
            (Kind::Rig, "fake-lab"),
            (Kind::Sweep, "tiny"),
        ] {
            let f = find(kind, name, empty.path()).unwrap();
            assert_eq!(f.origin, Origin::BuiltIn, "{name}");
            assert!(read_to_string(&f.path).is_ok(), "{name}");
        }
    }

    #[test]
    fn a_local_copy_shadows_and_a_miss_lists_every_place() {
        let tmp = tempfile::tempdir().unwrap();
        let dir = tmp.path();
        std::fs::create_dir_all(dir.join("configs/fis")).unwrap();
        std::fs::write(dir.join("configs/fis/reward.fcl"), "edited").unwrap();
        let f = find(Kind::Fis, "reward", dir).unwrap();
        assert_eq!(f.origin, Origin::Local);
        assert_eq!(shadowed_by(&f.path, dir), Some("configs/fis/reward.fcl"));
        assert!(shadow_note(&f.path, dir).unwrap().ends_with("(edited)"));
        let e = find(Kind::Fis, "nope", dir).unwrap_err().to_string();
        for part in [
            "nope",
            "configs/fis/nope.fcl",
            "built-in:configs/fis/nope.fcl",
            "reward",
        ] {
            assert!(e.contains(part), "{part} in {e}");
        }
    }
}
