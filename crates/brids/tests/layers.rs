//! The crate graph keeps its layers (docs/ARCHITECTURE.md, the rules under the crate table): each
//! world is a sibling over a shared floor and nothing points up. Read from every
//! crates/*/Cargo.toml's `[dependencies]` and `[build-dependencies]` (tests may reach
//! further); a new forbidden edge fails here, and so does a listed exception that is gone
//! (then delete its line: the list says what is still to be moved, and nothing more).

use std::collections::BTreeSet;
use std::path::Path;

/// What each crate may depend on (brids-* crates only).
const ALLOWED: &[(&str, &[&str])] = &[
    ("brids-geom", &[]),
    ("brids-fuzzy", &[]),
    ("brids-env", &["brids-geom", "brids-fuzzy"]),
    ("brids-learn", &["brids-geom", "brids-fuzzy", "brids-env"]),
    ("brids-sim", &["brids-geom", "brids-fuzzy", "brids-env"]),
    ("brids-live", &["brids-geom", "brids-fuzzy", "brids-env"]),
    ("brids-vision", &["brids-geom"]),
    (
        "brids-lab",
        &[
            "brids-geom",
            "brids-fuzzy",
            "brids-env",
            "brids-learn",
            "brids-sim",
            "brids-live",
        ],
    ),
    (
        "brids-py",
        &[
            "brids-geom",
            "brids-fuzzy",
            "brids-env",
            "brids-learn",
            "brids-sim",
            "brids-lab",
        ],
    ),
    (
        "brids",
        &[
            "brids-geom",
            "brids-fuzzy",
            "brids-env",
            "brids-learn",
            "brids-sim",
            "brids-live",
            "brids-vision",
            "brids-lab",
        ],
    ),
];

/// Edges that break the layers today, each with what removes it (issue 24 item 1).
const STILL_TO_MOVE: &[(&str, &str, &str)] = &[
    (
        "brids-live",
        "brids-sim",
        "the planner, controller and physical world the live travel and the fake lab use: move them to a motion crate and the fake lab to its own",
    ),
    (
        "brids-vision",
        "brids-live",
        "pose quality, calibration, the frame stream, the rig camera opener and the fake lab camera: move them to a track crate",
    ),
    (
        "brids-vision",
        "brids-learn",
        "the atomic file writes: move them to an io crate",
    ),
    (
        "brids-vision",
        "brids-env",
        "brids_env::draw (the seeded normal draws of the synthetic camera): move the numerics to brids-geom",
    ),
];

fn deps(manifest: &Path) -> BTreeSet<String> {
    let text = std::fs::read_to_string(manifest).unwrap();
    let doc: toml::Table = text
        .parse()
        .unwrap_or_else(|e| panic!("{}: {e}", manifest.display()));
    ["dependencies", "build-dependencies"]
        .iter()
        .filter_map(|s| doc.get(*s).and_then(|t| t.as_table()))
        .flat_map(|t| t.keys())
        .filter(|k| k.starts_with("brids"))
        .cloned()
        .collect()
}

#[test]
fn no_crate_depends_on_a_layer_it_must_not() {
    let crates = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let mut found = BTreeSet::new();
    let mut problems = Vec::new();
    for entry in std::fs::read_dir(&crates).unwrap() {
        let dir = entry.unwrap().path();
        let manifest = dir.join("Cargo.toml");
        if !manifest.is_file() {
            continue;
        }
        let name = dir.file_name().unwrap().to_string_lossy().into_owned();
        let Some((_, allowed)) = ALLOWED.iter().find(|(c, _)| *c == name) else {
            problems.push(format!("{name}: a new crate; give it its layer in ALLOWED"));
            continue;
        };
        for d in deps(&manifest) {
            let excepted = STILL_TO_MOVE
                .iter()
                .any(|(c, to, _)| *c == name && *to == d);
            if excepted {
                found.insert((name.clone(), d));
            } else if !allowed.contains(&d.as_str()) {
                problems.push(format!("{name} depends on {d}: a layer it must not reach"));
            }
        }
    }
    for (c, to, why) in STILL_TO_MOVE {
        if !found.contains(&(c.to_string(), to.to_string())) {
            problems.push(format!(
                "{c} no longer depends on {to} ({why}): delete its STILL_TO_MOVE line"
            ));
        }
    }
    assert!(problems.is_empty(), "{}", problems.join("\n"));
}
