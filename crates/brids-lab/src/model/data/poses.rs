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

#[cfg(test)]
mod tests {
    use super::*;

    const HEADER: &str =
        "frame,t_s,object,marker_id,x_cm,y_cm,heading_rad,quality,measured,detail\n";

    fn read(rows: &str) -> Result<DataSet, LabError> {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("poses.csv");
        std::fs::write(&path, format!("{HEADER}{rows}")).unwrap();
        assert!(is_pose_header(HEADER.trim_end()));
        crate::model::data::read_data(&path, Some("B"))
    }

    #[test]
    fn a_pose_file_is_one_trajectory() {
        let ds = read(
            "0,10.0,robot,2,1,1,0,good,1,\n\
             0,10.0,beetle,0,50,40,0.5,good,1,\n\
             0,10.0,robot,1,3,3,0,poor,1,\n\
             1,10.5,beetle,0,51,40,0.5,lost,0,held\n\
             1,10.5,robot,1,4,3,0,good,1,\n",
        )
        .unwrap();
        assert!(!ds.imported && ds.episodes.is_empty());
        let t = &ds.trajectories[0];
        assert_eq!((t.experiment.as_str(), t.episode), ("B", 1));
        // Time from the first frame: 10.0 → 0, 10.5 → 0.5. Robots by marker id:
        // marker 1 first, marker 2 second (not seen in frame 1).
        assert_eq!(t.samples.len(), 2);
        assert_eq!((t.samples[0].t_s, t.samples[1].t_s), (0.0, 0.5));
        assert_eq!(t.samples[0].beetle, Some(Pose::new(50.0, 40.0, 0.5)));
        assert_eq!(
            t.samples[0].robots,
            [
                Some(Pose::new(3.0, 3.0, 0.0)),
                Some(Pose::new(1.0, 1.0, 0.0))
            ]
        );
        assert_eq!(t.samples[1].beetle, None, "lost: not seen");
        assert_eq!(t.samples[1].robots, [Some(Pose::new(4.0, 3.0, 0.0)), None]);
        assert_eq!(t.samples[1].pumps_on, [false, false]);
    }

    #[test]
    fn bad_pose_files_name_line_and_field() {
        let err = |rows: &str| read(rows).unwrap_err().to_string();
        let e = err("0,0.0,beetle,0,1,1,0,good,1,\n0,0.0,fish,3,1,1,0,good,1,\n");
        assert!(
            e.ends_with("poses.csv:3: object: `fish` is not robot or beetle"),
            "{e}"
        );
        let e = err("1,0.5,beetle,0,1,1,0,good,1,\n0,0.0,beetle,0,1,1,0,good,1,\n");
        assert!(
            e.ends_with("poses.csv:3: frame: frame 0 at t = 0 s is out of order"),
            "{e}"
        );
        let e = err("0,0.0,beetle,0,1,,0,good,1,\n");
        assert!(e.ends_with("poses.csv:2: y_cm: empty"), "{e}");
        let e = err("0,0.0,beetle,0,1e9,1,0,good,1,\n");
        assert!(
            e.ends_with("poses.csv:2: x_cm: 1000000000 is not in -10000..=10000"),
            "{e}"
        );
        let e = err("0,0.0,beetle,0,1,1,0,good,1,\n1,1.0,beetle,7,1,1,0,good,1,\n");
        assert!(
            e.ends_with("poses.csv:3: marker_id: a second beetle marker 7"),
            "{e}"
        );
        // Without the experiment's name a pose file cannot be read.
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("p.csv");
        std::fs::write(&path, HEADER).unwrap();
        let e = crate::model::data::read_data(&path, None)
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("p.csv: experiment: a pose file or trace does not say"),
            "{e}"
        );
    }
}
