//! Builds the table of the shipped config files (`configs/` of the repository: presets,
//! FIS files, arenas, rigs, sweeps, default configs), each embedded with `include_str!`,
//! for `brids_env::shipped`. Outside the repository (a packaged crate) the table is empty.

use std::path::{Path, PathBuf};

fn main() {
    let manifest = PathBuf::from(std::env::var_os("CARGO_MANIFEST_DIR").expect("set by cargo"));
    let configs = manifest.join("../../configs");
    let mut files = Vec::new();
    if configs.is_dir() {
        println!("cargo:rerun-if-changed={}", configs.display());
        walk(&configs, &mut files);
    }
    files.sort();
    let mut out =
        String::from("/// Every shipped file: (`configs/...` name, contents), sorted by name.\n");
    out.push_str("pub(crate) static FILES: &[(&str, &str)] = &[\n");
    for f in &files {
        let rel = f.strip_prefix(&configs).expect("walked below configs/");
        let name: Vec<String> = rel
            .components()
            .map(|c| c.as_os_str().to_string_lossy().into_owned())
            .collect();
        let abs = std::fs::canonicalize(f).expect("a walked file exists");
        out.push_str(&format!(
            "    ({:?}, include_str!({:?})),\n",
            format!("configs/{}", name.join("/")),
            abs.display().to_string()
        ));
    }
    out.push_str("];\n");
    let dest = PathBuf::from(std::env::var_os("OUT_DIR").expect("set by cargo")).join("shipped.rs");
    std::fs::write(dest, out).expect("OUT_DIR is writable");
}

/// The `.toml` and `.fcl` files below `dir`.
fn walk(dir: &Path, files: &mut Vec<PathBuf>) {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    for e in entries.flatten() {
        let p = e.path();
        if p.is_dir() {
            walk(&p, files);
        } else if p.extension().is_some_and(|x| x == "toml" || x == "fcl") {
            files.push(p);
        }
    }
}
