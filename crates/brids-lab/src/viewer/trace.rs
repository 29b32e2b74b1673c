//! Trace CSV files (`brids episode --trace`): written by brids-sim's
//! `Trajectory::write_csv`, read back here with errors that name the line and column.

use crate::LabError;
use brids_geom::Pose;
use brids_sim::Behaviour;
use brids_sim::Trajectory;
use brids_sim::trajectory::{BeetleFrame, Frame, RobotFrame, TrajPhase};
use std::path::Path;

const PHASES: [TrajPhase; 4] = [
    TrajPhase::Start,
    TrajPhase::Travel,
    TrajPhase::Spray,
    TrajPhase::End,
];
const BEHAVIOURS: [Behaviour; 6] = [
    Behaviour::Hidden,
    Behaviour::Idle,
    Behaviour::Explore,
    Behaviour::Follow,
    Behaviour::Flee,
    Behaviour::Freeze,
];

/// The behaviour named `name` (as `Behaviour::name` writes it).
pub fn behaviour_named(name: &str) -> Option<Behaviour> {
    BEHAVIOURS.into_iter().find(|b| b.name() == name)
}

/// Writes `trajectory` as a trace CSV, atomically.
pub fn write_trace_csv(
    path: &Path,
    trajectory: &Trajectory,
) -> Result<crate::out_file::Written, LabError> {
    let mut buf = Vec::new();
    trajectory
        .write_csv(&mut buf)
        .map_err(|e| LabError::io(path, e))?;
    crate::out_file::write_output(path, &buf)
}

/// The header `Trajectory::write_csv` writes for these counts.
fn trace_header(robots: usize, beetles: usize) -> String {
    let empty = Trajectory {
        n_robots: robots,
        n_beetles: beetles,
        frames: Vec::new(),
    };
    let mut buf = Vec::new();
    empty.write_csv(&mut buf).expect("writing to memory");
    String::from_utf8(buf)
        .expect("the header is UTF-8")
        .trim_end()
        .to_string()
}

/// A row's cells with its line number, for errors that name both.
struct Cells<'a> {
    path: &'a Path,
    line: usize,
    header: &'a [&'a str],
    cells: Vec<&'a str>,
}

impl Cells<'_> {
    fn err(&self, col: usize, message: impl std::fmt::Display) -> LabError {
        LabError::Malformed {
            path: self.path.to_path_buf(),
            line: self.line,
            message: format!("column `{}`: {message}", self.header[col]),
        }
    }

    fn num(&self, col: usize) -> Result<f64, LabError> {
        let s = self.cells[col];
        match s.parse::<f64>() {
            Ok(v) if v.is_finite() => Ok(v),
            Ok(v) => Err(self.err(col, format_args!("{v} is not finite"))),
            Err(e) => Err(self.err(col, format_args!("`{s}`: {e}"))),
        }
    }

    fn pose(&self, col: usize) -> Result<Pose, LabError> {
        Ok(Pose::new(
            self.num(col)?,
            self.num(col + 1)?,
            self.num(col + 2)?.to_radians(),
        ))
    }
}

fn parse_frame(c: &Cells<'_>, robots: usize, beetles: usize) -> Result<Frame, LabError> {
    let iteration = c.cells[1]
        .parse::<u32>()
        .map_err(|e| c.err(1, format_args!("`{}`: {e}", c.cells[1])))?;
    let phase = PHASES
        .into_iter()
        .find(|p| p.name() == c.cells[2])
        .ok_or_else(|| c.err(2, format_args!("`{}` is not a phase", c.cells[2])))?;
    let mut frame = Frame {
        time_s: c.num(0)?,
        iteration,
        phase,
        robots: Vec::with_capacity(robots),
        beetles: Vec::with_capacity(beetles),
    };
    for k in 0..robots {
        let col = 3 + 4 * k;
        let pump_on = match c.cells[col + 3] {
            "0" => false,
            "1" => true,
            s => return Err(c.err(col + 3, format_args!("`{s}` is not 0 or 1"))),
        };
        frame.robots.push(RobotFrame {
            pose: c.pose(col)?,
            pump_on,
        });
    }
    for i in 0..beetles {
        let col = 3 + 4 * robots + 6 * i;
        let behaviour = behaviour_named(c.cells[col + 3]).ok_or_else(|| {
            c.err(
                col + 3,
                format_args!("`{}` is not a behaviour", c.cells[col + 3]),
            )
        })?;
        frame.beetles.push(BeetleFrame {
            pose: c.pose(col)?,
            behaviour,
            fear: c.num(col + 4)?,
            adaptation: c.num(col + 5)?,
        });
    }
    Ok(frame)
}

/// Parses a trace CSV (`path` names it in errors). Checks the header, every cell, and
/// that time and iteration never go back.
pub fn parse_trace_csv(text: &str, path: &Path) -> Result<Trajectory, LabError> {
    let malformed = |line: usize, message: String| LabError::Malformed {
        path: path.to_path_buf(),
        line,
        message,
    };
    let mut lines = text.lines();
    let head = lines.next().unwrap_or("");
    let header: Vec<&str> = head.split(',').collect();
    let count = |suffix: &str| header.iter().filter(|h| h.ends_with(suffix)).count();
    let (robots, beetles) = (count("_pump"), count("_adaptation"));
    let want = trace_header(robots, beetles);
    if head != want || robots == 0 || beetles == 0 {
        return Err(malformed(
            1,
            format!(
                "not a trace header (a trace starts `time_s,iteration,phase,r0_x_cm,...`; for {robots} robots and {beetles} beetles expected `{want}`)"
            ),
        ));
    }
    let mut frames: Vec<Frame> = Vec::new();
    for (i, text) in lines.enumerate() {
        let line = i + 2;
        if text.is_empty() {
            continue;
        }
        let c = Cells {
            path,
            line,
            header: &header,
            cells: text.split(',').collect(),
        };
        if c.cells.len() != header.len() {
            return Err(malformed(
                line,
                format!(
                    "{} cells where the header has {}",
                    c.cells.len(),
                    header.len()
                ),
            ));
        }
        let f = parse_frame(&c, robots, beetles)?;
        if let Some(prev) = frames.last() {
            if f.time_s < prev.time_s {
                return Err(c.err(
                    0,
                    format_args!("time goes back ({} after {})", f.time_s, prev.time_s),
                ));
            }
            if f.iteration < prev.iteration {
                return Err(c.err(1, "iteration goes back"));
            }
        }
        frames.push(f);
    }
    if frames.is_empty() {
        return Err(malformed(0, "the trace has no frames".into()));
    }
    Ok(Trajectory {
        n_robots: robots,
        n_beetles: beetles,
        frames,
    })
}

/// Reads a trace CSV file.
pub fn read_trace_csv(path: &Path) -> Result<Trajectory, LabError> {
    let text = std::fs::read_to_string(path).map_err(|e| LabError::io(path, e))?;
    parse_trace_csv(&text, path)
}

#[cfg(test)]
mod tests {
    use super::*;

    const TRACE: &str = "time_s,iteration,phase,r0_x_cm,r0_y_cm,r0_heading_deg,r0_pump,b0_x_cm,b0_y_cm,b0_heading_deg,b0_state,b0_fear,b0_adaptation
0.00,0,start,50.623,44.045,-87.56,0,23.012,22.849,-148.47,hidden,0.0000,0.0000
0.12,0,travel,50.617,44.070,-66.34,0,23.012,22.849,-148.47,hidden,0.0000,0.0000
0.25,0,spray,50.000,44.000,-66.34,1,23.100,22.900,-140.00,follow,0.0000,0.5000
0.25,1,end,50.000,44.000,-66.34,0,23.100,22.900,-140.00,follow,0.0000,0.5000
";

    #[test]
    fn reads_what_the_simulator_writes() {
        let t = parse_trace_csv(TRACE, Path::new("t.csv")).unwrap();
        assert_eq!((t.n_robots, t.n_beetles, t.frames.len()), (1, 1, 4));
        let f = &t.frames[2];
        assert_eq!(f.phase, TrajPhase::Spray);
        assert!(f.robots[0].pump_on);
        assert_eq!(f.beetles[0].behaviour, Behaviour::Follow);
        assert!((f.beetles[0].pose.heading_rad.to_degrees() + 140.0).abs() < 1e-9);
        // Written again, the same text.
        let mut buf = Vec::new();
        t.write_csv(&mut buf).unwrap();
        assert_eq!(String::from_utf8(buf).unwrap(), TRACE);
    }

    #[test]
    fn errors_name_line_and_column() {
        let p = Path::new("t.csv");
        let bad = TRACE.replace(
            "follow,0.0000,0.5000\n0.25,1",
            "walking,0.0000,0.5000\n0.25,1",
        );
        assert_eq!(
            parse_trace_csv(&bad, p).unwrap_err().to_string(),
            "t.csv:4: column `b0_state`: `walking` is not a behaviour"
        );
        let bad = TRACE.replace("0.12,0,travel,50.617", "0.12,0,travel,5o.617");
        let e = parse_trace_csv(&bad, p).unwrap_err().to_string();
        assert!(e.starts_with("t.csv:3: column `r0_x_cm`: `5o.617`"), "{e}");
        let bad = TRACE.replace("0.25,1,end", "0.20,1,end");
        let e = parse_trace_csv(&bad, p).unwrap_err().to_string();
        assert!(
            e.starts_with("t.csv:5: column `time_s`: time goes back"),
            "{e}"
        );
        let bad = TRACE.replace(",0.5000\n0.25,1", "\n0.25,1");
        assert_eq!(
            parse_trace_csv(&bad, p).unwrap_err().to_string(),
            "t.csv:4: 12 cells where the header has 13"
        );
        let e = parse_trace_csv("experiment,replication\n", p).unwrap_err();
        assert!(
            e.to_string().starts_with("t.csv:1: not a trace header"),
            "{e}"
        );
        assert!(e.is_usage());
    }
}
