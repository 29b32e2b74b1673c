//! Helpers shared by the lab's integration tests.

use brids_lab::overrides::Override;
use brids_lab::preset::{self, Preset};

/// The shipped preset `name` with `overrides` (`path=value`) applied.
pub fn load(name: &str, overrides: &[&str]) -> Preset {
    let root = preset::repo_root();
    let path = preset::find_preset(name, &root).unwrap();
    let ov: Vec<Override> = overrides
        .iter()
        .map(|s| Override::parse(s).unwrap())
        .collect();
    preset::load(&path, &ov, &root).unwrap()
}
