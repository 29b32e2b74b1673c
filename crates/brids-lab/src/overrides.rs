//! `--set path.to.field=VALUE` overrides, applied to a TOML value tree before it is
//! deserialized, so that any field of any section can be overridden without each config
//! type knowing about it.

use crate::LabError;
use serde::{Deserialize, Serialize};

/// One override: a dotted key path and a TOML value.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Override {
    /// Dotted path, e.g. `learner.epsilon.start`.
    pub key: String,
    /// The value as the user wrote it (TOML syntax; a bare word is taken as a string).
    pub value: String,
}

impl Override {
    /// Parses `path.to.field=VALUE`.
    pub fn parse(s: &str) -> Result<Self, LabError> {
        let (key, value) = s.split_once('=').ok_or_else(|| LabError::Override {
            spec: s.to_string(),
            message: "expected KEY=VALUE, e.g. experiment.episodes=50".into(),
        })?;
        let key = key.trim();
        if key.is_empty() || key.split('.').any(|p| p.trim().is_empty()) {
            return Err(LabError::Override {
                spec: s.to_string(),
                message: "the key must be a dotted path of non-empty names".into(),
            });
        }
        Ok(Override {
            key: key.to_string(),
            value: value.trim().to_string(),
        })
    }

    /// The value as TOML: numbers, booleans, arrays, inline tables and quoted strings are
    /// read as TOML; anything else (a bare word like `fuzzy`) is a string.
    pub fn toml_value(&self) -> toml::Value {
        let doc = format!("v = {}", self.value);
        match doc.parse::<toml::Table>() {
            Ok(mut t) => t
                .remove("v")
                .unwrap_or_else(|| toml::Value::String(self.value.clone())),
            Err(_) => toml::Value::String(self.value.clone()),
        }
    }

    /// Writes this override into `root`, creating intermediate tables as needed.
    pub fn apply(&self, root: &mut toml::Table) -> Result<(), LabError> {
        let parts: Vec<&str> = self.key.split('.').map(str::trim).collect();
        let (last, path) = parts.split_last().expect("parse rejects empty keys");
        let mut table = root;
        let mut walked = Vec::new();
        for p in path {
            walked.push(*p);
            let entry = table
                .entry(p.to_string())
                .or_insert_with(|| toml::Value::Table(toml::Table::new()));
            table = match entry {
                toml::Value::Table(t) => t,
                _ => {
                    return Err(LabError::Override {
                        spec: format!("{}={}", self.key, self.value),
                        message: format!("`{}` is not a table", walked.join(".")),
                    });
                }
            };
        }
        table.insert(last.to_string(), self.toml_value());
        Ok(())
    }
}

impl std::fmt::Display for Override {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}={}", self.key, self.value)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parse_and_apply() {
        let mut t: toml::Table = "[experiment]\nepisodes = 30\n[learner]\nreward = \"fuzzy\"\n"
            .parse()
            .unwrap();
        Override::parse("experiment.episodes=50")
            .unwrap()
            .apply(&mut t)
            .unwrap();
        Override::parse("learner.reward = simple")
            .unwrap()
            .apply(&mut t)
            .unwrap();
        Override::parse("sim.beetle.tau_wake_s=30.5")
            .unwrap()
            .apply(&mut t)
            .unwrap();
        Override::parse("experiment.beetle_order=[1, 2]")
            .unwrap()
            .apply(&mut t)
            .unwrap();
        assert_eq!(t["experiment"]["episodes"].as_integer(), Some(50));
        assert_eq!(t["learner"]["reward"].as_str(), Some("simple"));
        assert_eq!(t["sim"]["beetle"]["tau_wake_s"].as_float(), Some(30.5));
        assert_eq!(t["experiment"]["beetle_order"].as_array().unwrap().len(), 2);
    }

    #[test]
    fn bad_overrides_are_named() {
        assert!(Override::parse("episodes").is_err());
        assert!(Override::parse("a..b=1").is_err());
        let mut t: toml::Table = "x = 1\n".parse().unwrap();
        let e = Override::parse("x.y=2").unwrap().apply(&mut t).unwrap_err();
        assert!(e.to_string().contains("`x` is not a table"), "{e}");
    }
}
