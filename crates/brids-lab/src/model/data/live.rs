//! A live run directory (`brids live`) as data: its episodes (`episodes.csv` of a
//! finished run, or the episode checkpoint of a paused one) and, from the live log
//! (`live.jsonl`), each episode's poses and pump states as a trajectory. The rig file
//! `live.json` names maps marker ids to the robots and the beetle.
//!
//! The log has no episode marks: an episode's lines start at its first `decision`
//! (iteration numbers restart, or the host's clock does when a later invocation
//! resumes the run) and run until the next episode's first; a `stop` line marks the
//! episode as aborted (it is in `aborted.csv` and was run again), so it is left out.
//! The remaining episodes are matched in order with the records, and cut at each
//! record's lap time. Poses of quality `lost` count as not seen. The log's `t_s` is the
//! host's wall clock; experiment time (the records' lap time, the trajectories' `t_s`)
//! is that times the rig's `time_scale` (1 in a real lab, more against a fake lab).

use super::short_name;
use crate::LabError;
use crate::limits::{MAX_FILE_BYTES, MAX_LARGE_FILE_BYTES, read_text};
use crate::model::obs::{DataSet, EpisodeObs, PoseSample, TrajectoryObs};
use crate::record::EpisodeRecord;
use brids_geom::Pose;
use serde_json::Value;
use std::path::Path;

/// Reads the live run in `dir`.
pub fn read_live_run(dir: &Path) -> Result<DataSet, LabError> {
    let records = live_records(dir)?;
    super::run_dir::check_records(&records, &dir.join("episodes.csv"))?;
    let live = crate::live_run::read_live_json(dir)?;
    let rig = brids_live::rig::Rig::from_file(&live.rig)?;
    let markers = Markers {
        robots: rig.file.robot.iter().map(|r| r.marker_id).collect(),
        beetle: rig.file.beetle.marker_id,
        time_scale: rig.file.time_scale,
    };
    let log_path = dir.join(crate::live_run::LIVE_LOG);
    let text = read_text(&log_path, MAX_LARGE_FILE_BYTES).map_err(|e| LabError::Data {
        path: log_path.clone(),
        line: 0,
        field: "file".into(),
        message: format!("cannot read it ({e})"),
    })?;
    let segments = parse_log(&text, &log_path, &markers)?;
    let done: Vec<Segment> = segments.into_iter().filter(|s| !s.aborted).collect();
    if done.len() != records.len() {
        return Err(LabError::Data {
            path: log_path,
            line: 0,
            field: "decision".into(),
            message: format!(
                "{} completed episodes in the log, {} in the run's records",
                done.len(),
                records.len()
            ),
        });
    }
    let trajectories = records
        .iter()
        .zip(done)
        .map(|(r, s)| TrajectoryObs {
            experiment: r.experiment.clone(),
            insect: Some(r.beetle.to_string()),
            episode: r.episode,
            samples: s
                .samples
                .into_iter()
                .filter(|p| p.t_s <= r.lap_time_s + 1e-6)
                .collect(),
        })
        .collect();
    Ok(DataSet {
        name: short_name(dir),
        source: dir.to_path_buf(),
        imported: false,
        episodes: records.iter().map(EpisodeObs::from_record).collect(),
        trajectories,
    })
}

/// The run's episode records: `episodes.csv` once the run is finished, else the
/// checkpoint of its one replication.
fn live_records(dir: &Path) -> Result<Vec<EpisodeRecord>, LabError> {
    let m = crate::run::read_manifest(dir)?;
    if m.status == crate::run::RunStatus::Complete {
        return Ok(crate::run::read_finished_episodes(dir)?.1);
    }
    let mut out = Vec::new();
    for e in &m.experiments {
        let csv = crate::run::checkpoint_dir(dir, &e.id, 0).join("episodes.csv");
        if csv.is_file() {
            out.extend(crate::record::read_episodes_csv_max(&csv, MAX_FILE_BYTES)?);
        }
    }
    Ok(out)
}

/// Which marker is which, and the rig's experiment seconds per wall second.
struct Markers {
    robots: Vec<u32>,
    beetle: u32,
    time_scale: f64,
}

/// One episode's lines of the log.
#[derive(Debug)]
struct Segment {
    /// Host time of its first decision, s.
    start_s: f64,
    last_iteration: u32,
    /// Host time of its last line, s.
    last_s: f64,
    aborted: bool,
    /// A later invocation's clock started: nothing more belongs to it.
    closed: bool,
    samples: Vec<PoseSample>,
    pumps_on: Vec<bool>,
}

/// A field of a log line.
fn field<'a>(v: &'a Value, name: &str, path: &Path, line: usize) -> Result<&'a Value, LabError> {
    v.get(name).ok_or_else(|| LabError::Data {
        path: path.to_path_buf(),
        line,
        field: name.into(),
        message: "missing".into(),
    })
}

fn number(v: &Value, name: &str, path: &Path, line: usize) -> Result<f64, LabError> {
    field(v, name, path, line)?
        .as_f64()
        .filter(|x| x.is_finite())
        .ok_or_else(|| LabError::Data {
            path: path.to_path_buf(),
            line,
            field: name.into(),
            message: "not a finite number".into(),
        })
}

fn parse_log(text: &str, path: &Path, markers: &Markers) -> Result<Vec<Segment>, LabError> {
    let mut segments: Vec<Segment> = Vec::new();
    let count = text.lines().count();
    for (k, raw) in text.lines().enumerate() {
        let line = k + 1;
        if raw.trim().is_empty() {
            continue;
        }
        // A last line without its newline is torn (a crash in the middle of a write):
        // never read, and said so.
        let torn = line == count && !text.ends_with('\n');
        let v: Value = serde_json::from_str(raw).map_err(|e| LabError::Data {
            path: path.to_path_buf(),
            line,
            field: "json".into(),
            message: match torn {
                true => format!(
                    "{e}: the last line is torn (no newline: the run crashed while writing \
                     it); resuming the run cuts it, or delete the line"
                ),
                false => e.to_string(),
            },
        })?;
        let t_s = number(&v, "t_s", path, line)?;
        let kind = field(&v, "kind", path, line)?.as_str().unwrap_or_default();
        if let Some(s) = segments.last_mut() {
            if t_s < s.last_s {
                s.closed = true;
            }
        }
        match kind {
            "decision" => {
                let it = number(&v, "iteration", path, line)? as u32;
                let new = segments
                    .last()
                    .is_none_or(|s| s.closed || it <= s.last_iteration);
                if new {
                    segments.push(Segment {
                        start_s: t_s,
                        last_iteration: it,
                        last_s: t_s,
                        aborted: false,
                        closed: false,
                        samples: Vec::new(),
                        pumps_on: vec![false; markers.robots.len()],
                    });
                }
                let s = segments.last_mut().expect("pushed above");
                s.last_iteration = it;
            }
            "pose" => pose_line(&v, t_s, segments.last_mut(), markers, path, line)?,
            "command" => pump_line(&v, segments.last_mut(), markers, path, line)?,
            "stop" => {
                if let Some(s) = segments.last_mut().filter(|s| !s.closed) {
                    s.aborted = true;
                }
            }
            _ => {}
        }
        if let Some(s) = segments.last_mut().filter(|s| !s.closed) {
            s.last_s = t_s;
        }
    }
    Ok(segments)
}

/// Adds a pose line to its episode's sample at that time (a new sample per period).
fn pose_line(
    v: &Value,
    t_s: f64,
    seg: Option<&mut Segment>,
    markers: &Markers,
    path: &Path,
    line: usize,
) -> Result<(), LabError> {
    let Some(seg) = seg.filter(|s| !s.closed) else {
        return Ok(());
    };
    let marker = number(v, "marker_id", path, line)? as u32;
    let pose = Pose::new(
        number(v, "x_cm", path, line)?,
        number(v, "y_cm", path, line)?,
        number(v, "heading_rad", path, line)?,
    );
    let quality = field(v, "quality", path, line)?
        .as_str()
        .unwrap_or_default();
    let seen = match quality {
        "good" | "poor" => Some(pose),
        "lost" => None,
        q => {
            return Err(LabError::Data {
                path: path.to_path_buf(),
                line,
                field: "quality".into(),
                message: format!("`{q}` is not good, poor or lost"),
            });
        }
    };
    let t = (t_s - seg.start_s) * markers.time_scale;
    if seg.samples.last().is_none_or(|s| s.t_s != t) {
        seg.samples.push(PoseSample {
            t_s: t,
            beetle: None,
            robots: vec![None; markers.robots.len()],
            pumps_on: seg.pumps_on.clone(),
        });
    }
    let sample = seg.samples.last_mut().expect("pushed above");
    if marker == markers.beetle {
        sample.beetle = seen;
    } else if let Some(k) = markers.robots.iter().position(|m| *m == marker) {
        sample.robots[k] = seen;
    }
    Ok(())
}

/// Follows a robot's pump through its `pump on|off` commands that were acknowledged.
fn pump_line(
    v: &Value,
    seg: Option<&mut Segment>,
    markers: &Markers,
    path: &Path,
    line: usize,
) -> Result<(), LabError> {
    let Some(seg) = seg.filter(|s| !s.closed) else {
        return Ok(());
    };
    let command = field(v, "command", path, line)?
        .as_str()
        .unwrap_or_default();
    let on = match command {
        "pump on" => true,
        "pump off" => false,
        _ => return Ok(()),
    };
    if v.get("ok").and_then(Value::as_bool) != Some(true) {
        return Ok(());
    }
    let robot = number(v, "robot", path, line)? as usize;
    if robot >= markers.robots.len() {
        return Err(LabError::Data {
            path: path.to_path_buf(),
            line,
            field: "robot".into(),
            message: format!(
                "{robot} is not a robot of the rig (0..{})",
                markers.robots.len()
            ),
        });
    }
    seg.pumps_on[robot] = on;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Robot 0 carries marker 1, the beetle marker 0; real time.
    fn markers() -> Markers {
        Markers {
            robots: vec![1],
            beetle: 0,
            time_scale: 1.0,
        }
    }

    fn pose(t: f64, marker: u32, x: f64, quality: &str) -> String {
        format!(
            r#"{{"t_s":{t},"kind":"pose","marker_id":{marker},"x_cm":{x},"y_cm":20.0,"heading_rad":0.0,"quality":"{quality}"}}"#
        )
    }

    fn decision(t: f64, iteration: u32) -> String {
        format!(
            r#"{{"t_s":{t},"kind":"decision","iteration":{iteration},"actions":[0],"targets_cm":[[0,0]],"clamped":[false]}}"#
        )
    }

    #[test]
    fn the_log_splits_into_episodes_of_poses_and_pumps() {
        let lines = [
            decision(10.0, 1),
            pose(10.1, 0, 50.0, "good"),
            pose(10.1, 1, 5.0, "good"),
            r#"{"t_s":10.2,"kind":"command","robot":0,"command":"pump on","ok":true}"#.into(),
            // Not acknowledged: the pump state does not change.
            r#"{"t_s":10.25,"kind":"command","robot":0,"command":"pump off","ok":false,"error":"timeout"}"#.into(),
            pose(10.3, 0, 51.0, "lost"),
            decision(11.0, 2),
            // Iteration 1 again: episode 2, aborted by its stop line.
            decision(20.0, 1),
            pose(20.5, 0, 60.0, "poor"),
            r#"{"t_s":20.6,"kind":"stop","reason":{"rule":"operator"}}"#.into(),
            // Episode 3 (the rerun).
            decision(30.0, 1),
            pose(30.5, 0, 70.0, "good"),
        ];
        let text = lines.join("\n") + "\n";
        let s = parse_log(&text, Path::new("live.jsonl"), &markers()).unwrap();
        assert_eq!(s.len(), 3);
        assert_eq!(
            s.iter().map(|s| s.aborted).collect::<Vec<_>>(),
            [false, true, false]
        );
        // Episode 1: times from its first decision at 10.0 s: 10.1 → 0.1, 10.3 → 0.3.
        let e1 = &s[0].samples;
        assert_eq!(e1.len(), 2);
        assert!((e1[0].t_s - 0.1).abs() < 1e-9 && (e1[1].t_s - 0.3).abs() < 1e-9);
        assert_eq!(e1[0].beetle, Some(Pose::new(50.0, 20.0, 0.0)));
        assert_eq!(e1[0].robots, [Some(Pose::new(5.0, 20.0, 0.0))]);
        assert_eq!(e1[0].pumps_on, [false]);
        // After the acknowledged `pump on`; the lost pose counts as not seen.
        assert_eq!((e1[1].beetle, e1[1].pumps_on.clone()), (None, vec![true]));
        assert_eq!(s[2].samples.len(), 1);
        assert!((s[2].samples[0].t_s - 0.5).abs() < 1e-9);
    }

    #[test]
    fn a_resumed_runs_clock_restart_starts_an_episode() {
        // The second invocation's clock starts again at 0: iteration 5 after 3 would
        // continue the episode, but the clock going back closes it.
        let text = [
            decision(50.0, 3),
            decision(1.0, 5),
            pose(1.5, 0, 1.0, "good"),
        ]
        .join("\n");
        let fast = Markers {
            time_scale: 20.0,
            ..markers()
        };
        let s = parse_log(&text, Path::new("live.jsonl"), &fast).unwrap();
        assert_eq!(s.len(), 2);
        assert!(s[0].samples.is_empty());
        // 0.5 wall s after the episode's first decision, at 20 × real time: 10 s.
        assert_eq!(s[1].samples.len(), 1);
        assert!((s[1].samples[0].t_s - 10.0).abs() < 1e-9);
    }

    #[test]
    fn bad_log_lines_name_line_and_field() {
        let err = |bad: &str| {
            let text = [decision(0.0, 1), bad.to_string()].join("\n");
            parse_log(&text, Path::new("run/live.jsonl"), &markers())
                .unwrap_err()
                .to_string()
        };
        let e = err(&pose(0.5, 0, 1.0, "blurry"));
        assert_eq!(
            e,
            "run/live.jsonl:2: quality: `blurry` is not good, poor or lost"
        );
        let e = err(r#"{"kind":"pose"}"#);
        assert_eq!(e, "run/live.jsonl:2: t_s: missing");
        let e = err(r#"{"t_s":"soon","kind":"pose"}"#);
        assert_eq!(e, "run/live.jsonl:2: t_s: not a finite number");
        let e = err(
            r#"{"t_s":1,"kind":"pose","marker_id":0,"x_cm":1,"heading_rad":0,"quality":"good"}"#,
        );
        assert_eq!(e, "run/live.jsonl:2: y_cm: missing");
        let e = err(r#"{"t_s":1,"kind":"command","robot":3,"command":"pump on","ok":true}"#);
        assert!(
            e.starts_with("run/live.jsonl:2: robot: 3 is not a robot of the rig"),
            "{e}"
        );
        // Torn: the last line without its newline (a crash mid-write) is named so;
        // the same bad line with its newline is plain bad JSON.
        let e = err("{not json");
        assert!(e.starts_with("run/live.jsonl:2: json: "), "{e}");
        assert!(e.contains("the last line is torn"), "{e}");
        let e = err("{not json\n");
        assert!(!e.contains("torn"), "{e}");
    }
}
