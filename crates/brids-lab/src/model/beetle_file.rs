//! `--beetle FILE`: a complete (or partial) `[beetle]` file, as `brids model fit` writes
//! it and as `configs/beetle.toml` is, turned into `--set sim.beetle.FIELD=VALUE`
//! overrides so that `run`, `live` and `sweep` record it like any other override.

use crate::LabError;
use crate::overrides::Override;
use brids_sim::beetle::BeetleConfig;
use std::path::Path;

/// The overrides of beetle file `path`: its fields at top level (or in a `[beetle]`
/// table), checked against the beetle model (unknown fields, types and invalid values are
/// errors naming the file), one `sim.beetle.FIELD` override per field, in name order.
pub fn beetle_overrides(path: &Path) -> Result<Vec<Override>, LabError> {
    let text = brids_env::shipped::read_to_string(path).map_err(|e| LabError::Io {
        path: path.to_path_buf(),
        source: e,
    })?;
    let malformed = |line: usize, message: String| LabError::Malformed {
        path: path.to_path_buf(),
        line,
        message,
    };
    let mut table: toml::Table = text.parse().map_err(|e: toml::de::Error| {
        malformed(line_of(&text, e.span()), e.message().to_string())
    })?;
    if table.len() == 1 {
        if let Some(toml::Value::Table(inner)) = table.get("beetle") {
            table = inner.clone();
        }
    }
    let config: BeetleConfig =
        toml::Value::Table(table.clone())
            .try_into()
            .map_err(|e: toml::de::Error| {
                malformed(0, format!("not a [beetle] file: {}", e.message()))
            })?;
    let problems = config.problems("");
    if !problems.is_empty() {
        return Err(malformed(0, problems.join("; ")));
    }
    Ok(table
        .iter()
        .map(|(k, v)| Override {
            key: format!("sim.beetle.{k}"),
            value: v.to_string(),
        })
        .collect())
}

fn line_of(text: &str, span: Option<std::ops::Range<usize>>) -> usize {
    span.map_or(0, |s| {
        text[..s.start.min(text.len())].matches('\n').count() + 1
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_beetle_file_becomes_overrides_that_set_it() {
        let dir = tempfile::tempdir().unwrap();
        let f = dir.path().join("b.toml");
        std::fs::write(
            &f,
            "# fitted\nfollow_speed_cm_s = 2.75\nwalls_block_odor = false\n",
        )
        .unwrap();
        let o = beetle_overrides(&f).unwrap();
        assert_eq!(o[0].to_string(), "sim.beetle.follow_speed_cm_s=2.75");
        assert_eq!(o[1].to_string(), "sim.beetle.walls_block_odor=false");
        let root = crate::preset::repo_root();
        let path = crate::preset::find_preset("A", &root).unwrap();
        let p = crate::preset::load(&path, &o, &root).unwrap();
        assert_eq!(p.sim.beetle.follow_speed_cm_s, 2.75);
        assert!(!p.sim.beetle.walls_block_odor);
        // The same file as a [beetle] section.
        std::fs::write(&f, "[beetle]\nfollow_speed_cm_s = 2.75\n").unwrap();
        assert_eq!(beetle_overrides(&f).unwrap().len(), 1);
    }

    #[test]
    fn bad_beetle_files_are_named() {
        let dir = tempfile::tempdir().unwrap();
        let f = dir.path().join("b.toml");
        let err = |text: &str| {
            std::fs::write(&f, text).unwrap();
            beetle_overrides(&f).unwrap_err().to_string()
        };
        let e = err("follow_speed = 2.0\n");
        assert!(e.contains("b.toml") && e.contains("follow_speed"), "{e}");
        let e = err("a = 1\nb = = 2\n");
        assert!(e.contains("b.toml:2"), "{e}");
        let e = err("motivated_prob = 1.5\n");
        assert!(e.contains("motivated_prob"), "{e}");
    }

    #[test]
    fn the_shipped_beetle_file_is_a_beetle_file() {
        // On disk (the source tree's) and built in, by the path the file lookup gives.
        let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
        let o = beetle_overrides(&root.join("configs/beetle.toml")).unwrap();
        assert_eq!(o.len(), 44);
        let built_in = Path::new("built-in:configs/beetle.toml");
        assert_eq!(beetle_overrides(built_in).unwrap(), o);
    }
}
