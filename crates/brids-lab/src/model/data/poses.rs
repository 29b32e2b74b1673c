//! `brids track` pose files (`poses.csv`: one row per frame and object; brids-vision's
//! `output::POSES_HEADER`) as one trajectory. Robots are numbered by their marker ids in
//! ascending order; a `lost` pose (predicted or held, not measured) counts as not seen;
//! a pose file has no pump events. The file does not say which preset produced it: the
//! caller names it.

use super::{MAX_COORD_CM, MAX_DURATION_S, Row, Table, short_name};
use crate::LabError;
use crate::limits::{MAX_LARGE_FILE_BYTES, read_regular};
use crate::model::obs::{DataSet, PoseSample, TrajectoryObs};
use brids_geom::Pose;
use std::collections::BTreeMap;
use std::path::Path;

/// The columns this reader needs (the pose file's first eight).
const NEEDED: [&str; 8] = [
    "frame",
    "t_s",
    "object",
    "marker_id",
    "x_cm",
    "y_cm",
    "heading_rad",
    "quality",
];
/// Columns it may have beside them.
const OTHER: [&str; 2] = ["measured", "detail"];

/// Whether `line` (the first of a file) is a pose file's header.
pub fn is_pose_header(line: &str) -> bool {
    line.split(',').take(NEEDED.len()).eq(NEEDED)
}

/// One row: its frame, time, whether it is the beetle, its marker and pose (`None`: lost).
struct PoseRow {
    frame: u64,
    t_s: f64,
    beetle: bool,
    marker: u32,
    pose: Option<Pose>,
}

fn parse_row(row: &Row<'_>) -> Result<PoseRow, LabError> {
    let frame = row.need("frame")?;
    let frame: u64 = frame
        .parse()
        .map_err(|e| row.err("frame", format!("`{frame}`: {e}")))?;
    let beetle = match row.need("object")? {
        "beetle" => true,
        "robot" => false,
        s => return Err(row.err("object", format!("`{s}` is not robot or beetle"))),
    };
    let lost = match row.need("quality")? {
        "good" | "poor" => false,
        "lost" => true,
        s => return Err(row.err("quality", format!("`{s}` is not good, poor or lost"))),
    };
    let need = |name: &str, lo: f64, hi: f64| -> Result<f64, LabError> {
        row.num(name, lo, hi)?.ok_or_else(|| row.err(name, "empty"))
    };
    let pose = Pose::new(
        need("x_cm", -MAX_COORD_CM, MAX_COORD_CM)?,
        need("y_cm", -MAX_COORD_CM, MAX_COORD_CM)?,
        need("heading_rad", -1e3, 1e3)?,
    );
    Ok(PoseRow {
        frame,
        t_s: need("t_s", 0.0, MAX_DURATION_S)?,
        beetle,
        marker: row.int("marker_id", 0, u32::MAX)?.expect("checked by need"),
        pose: (!lost).then_some(pose),
    })
}

/// Reads a pose file as one trajectory of preset `experiment` (episode 1, time from
/// the first frame).
pub fn read_pose_file(path: &Path, experiment: &str) -> Result<DataSet, LabError> {
    let bytes = read_regular(path, MAX_LARGE_FILE_BYTES).map_err(|e| LabError::Data {
        path: path.to_path_buf(),
        line: 0,
        field: "file".into(),
        message: format!("cannot read it ({e})"),
    })?;
    let known = |h: &str| NEEDED.contains(&h) || OTHER.contains(&h);
    let table = Table::parse(&bytes, path, &known, &NEEDED)?;
    let mut rows = Vec::new();
    for row in table.rows() {
        let r = parse_row(&row)?;
        if let Some(last) = rows.last().map(|(_, l): &(usize, PoseRow)| l) {
            if r.frame < last.frame || (r.frame == last.frame && r.t_s != last.t_s) {
                return Err(row.err(
                    "frame",
                    format!("frame {} at t = {} s is out of order", r.frame, r.t_s),
                ));
            }
            if r.frame > last.frame && r.t_s < last.t_s {
                return Err(row.err("t_s", format!("{} goes back in time", r.t_s)));
            }
        }
        rows.push((row.line, r));
    }
    // Robots by ascending marker id.
    let robot_index: BTreeMap<u32, usize> = rows
        .iter()
        .filter(|(_, r)| !r.beetle)
        .map(|(_, r)| (r.marker, 0))
        .collect::<BTreeMap<_, _>>()
        .into_keys()
        .enumerate()
        .map(|(k, m)| (m, k))
        .collect();
    let t0 = rows.first().map_or(0.0, |(_, r)| r.t_s);
    let mut samples: Vec<PoseSample> = Vec::new();
    let mut beetle_marker = None;
    let mut frame = None;
    for (line, r) in &rows {
        if frame != Some(r.frame) {
            frame = Some(r.frame);
            samples.push(PoseSample {
                t_s: r.t_s - t0,
                beetle: None,
                robots: vec![None; robot_index.len()],
                pumps_on: vec![false; robot_index.len()],
            });
        }
        let s = samples.last_mut().expect("pushed above");
        if r.beetle {
            if beetle_marker.is_some_and(|m| m != r.marker) {
                return Err(LabError::Data {
                    path: path.to_path_buf(),
                    line: *line,
                    field: "marker_id".into(),
                    message: format!("a second beetle marker {}", r.marker),
                });
            }
            beetle_marker = Some(r.marker);
            s.beetle = r.pose;
        } else {
            s.robots[robot_index[&r.marker]] = r.pose;
        }
    }
    Ok(DataSet {
        name: short_name(path),
        source: path.to_path_buf(),
        imported: false,
        episodes: Vec::new(),
        trajectories: vec![TrajectoryObs {
            experiment: experiment.to_string(),
            insect: None,
            episode: 1,
            samples,
        }],
    })
}
