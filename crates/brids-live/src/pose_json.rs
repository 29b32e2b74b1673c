//! JSON-lines poses: the schema any tracker a lab already has can speak.
//!
//! One JSON object per line (per UDP datagram, a datagram may hold several lines):
//!
//! ```json
//! {"t": 12.5, "id": 3, "x_cm": 40.0, "y_cm": 22.5, "heading_rad": 1.57, "quality": "good"}
//! ```
//!
//! `t` is the tracker's time in seconds, `id` the marker id (the rig maps it to a robot
//! or the beetle), positions are arena centimetres (the rig's calibration applies on
//! top), `quality` is `good`, `poor` or `lost`. Every field is required; unknown fields
//! are refused so a misspelt `x` is an error, not a robot at 0.

use crate::{LiveError, Pose, Quality};
use serde::{Deserialize, Serialize};

const WHAT: &str = "pose JSON";

#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct Line {
    t: f64,
    id: u32,
    x_cm: f64,
    y_cm: f64,
    heading_rad: f64,
    quality: Quality,
}

/// Parses one line.
pub fn decode_line(line: &str) -> Result<Pose, LiveError> {
    let l: Line = serde_json::from_str(line)
        .map_err(|e| LiveError::malformed(WHAT, format!("{line:?}: {e}")))?;
    let values = [
        ("t", l.t),
        ("x_cm", l.x_cm),
        ("y_cm", l.y_cm),
        ("heading_rad", l.heading_rad),
    ];
    if let Some((name, _)) = values.iter().find(|(_, v)| !v.is_finite()) {
        return Err(LiveError::malformed(
            WHAT,
            format!("{line:?}: {name} is not finite"),
        ));
    }
    Ok(Pose {
        t_s: l.t,
        marker_id: l.id,
        x_cm: l.x_cm,
        y_cm: l.y_cm,
        heading_rad: l.heading_rad,
        quality: l.quality,
    })
}

/// Parses every non-blank line of a datagram or chunk; the first bad line is the error.
pub fn decode_lines(text: &str) -> Result<Vec<Pose>, LiveError> {
    text.lines()
        .filter(|l| !l.trim().is_empty())
        .map(decode_line)
        .collect()
}

/// The line for a pose (no trailing newline): what a fake tracker sends.
pub fn encode_line(p: &Pose) -> String {
    let l = Line {
        t: p.t_s,
        id: p.marker_id,
        x_cm: p.x_cm,
        y_cm: p.y_cm,
        heading_rad: p.heading_rad,
        quality: p.quality,
    };
    // Serializing plain numbers and an enum cannot fail.
    serde_json::to_string(&l).unwrap_or_default()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_documented_line_decodes() {
        let p = decode_line(
            r#"{"t": 12.5, "id": 3, "x_cm": 40.0, "y_cm": 22.5, "heading_rad": 1.57, "quality": "good"}"#,
        )
        .unwrap();
        assert_eq!(
            p,
            Pose {
                t_s: 12.5,
                marker_id: 3,
                x_cm: 40.0,
                y_cm: 22.5,
                heading_rad: 1.57,
                quality: Quality::Good
            }
        );
        assert_eq!(decode_line(&encode_line(&p)).unwrap(), p);
    }

    #[test]
    fn several_lines_and_blank_lines() {
        let text = "{\"t\":1,\"id\":1,\"x_cm\":0,\"y_cm\":0,\"heading_rad\":0,\"quality\":\"poor\"}\n\n\
                    {\"t\":1,\"id\":2,\"x_cm\":5,\"y_cm\":6,\"heading_rad\":0,\"quality\":\"lost\"}\n";
        let poses = decode_lines(text).unwrap();
        assert_eq!(poses.len(), 2);
        assert_eq!(poses[1].quality, Quality::Lost);
    }

    #[test]
    fn malformed_truncated_and_misspelt_lines_are_errors() {
        let cases = [
            (r#"{"t": 1, "id": 3, "x_cm": 4"#, "EOF"),
            (
                r#"{"t": 1, "id": 3, "x": 4, "y_cm": 1, "heading_rad": 0, "quality": "good"}"#,
                "unknown field `x`",
            ),
            (
                r#"{"t": 1, "id": 3, "x_cm": 4, "y_cm": 1, "heading_rad": 0}"#,
                "missing field `quality`",
            ),
            (
                r#"{"t": 1, "id": -3, "x_cm": 4, "y_cm": 1, "heading_rad": 0, "quality": "good"}"#,
                "id",
            ),
            (
                r#"{"t": 1, "id": 3, "x_cm": 4, "y_cm": 1, "heading_rad": 0, "quality": "great"}"#,
                "unknown variant `great`",
            ),
            ("not json", "expected"),
        ];
        for (line, needle) in cases {
            let err = decode_line(line).unwrap_err().to_string();
            assert!(
                err.starts_with("pose JSON:") && err.contains(needle),
                "{line}: {err}"
            );
        }
    }
}
