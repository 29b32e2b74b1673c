//! [`IterationRecord`]: what one iteration of an episode decided and earned, for the
//! pictures and the replay; built by [`IterationRecord::new`] from what the episode loop
//! has at hand (the learner's snapshot, the actions, the simulator's `Step`, the
//! learner's `StepReport`), and its CSV file (`--iterations FILE.csv`).

use crate::LabError;
use crate::plot::decimal;
use brids_env::{EndReason, Snapshot, Step};
use brids_geom::{Pose, Vec2};
use brids_learn::{LearnerState, StepReport};
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::Path;

/// One robot in one iteration.
#[derive(Debug, Clone, PartialEq)]
pub struct RobotIteration {
    /// The action index chosen (`None` when the record was derived from a trace alone).
    pub action: Option<usize>,
    /// The point the robot drove to, cm (the action point, or its feasible replacement).
    pub point: Vec2,
    /// The chosen action was infeasible and replaced by the nearest feasible point.
    pub clamped: bool,
    /// The robot reached its point before the travel time limit.
    pub arrived: bool,
    /// The reward ρ the robot earned (learners only).
    pub reward: Option<f64>,
    /// e (eq. 3), how far the beetle came toward this robot, cm (learners only).
    pub e_cm: Option<f64>,
}

/// One iteration: the situation at its start, each robot's choice and reward, the
/// learner's α and ε, the travel and spray times, and the end of the episode if it came.
#[derive(Debug, Clone, PartialEq)]
pub struct IterationRecord {
    /// Iterations completed before this one (0 for the first, as the trace's column).
    pub iteration: u32,
    /// Episode time at the iteration's start, s.
    pub start_s: f64,
    /// Travel time, s.
    pub travel_s: f64,
    /// Spray time, s.
    pub spray_s: f64,
    /// The beetle's field (area) at the start, 0-based.
    pub field: usize,
    /// Its sub-goal at the start, cm.
    pub subgoal: Vec2,
    /// The beetle's pose at the start.
    pub beetle: Pose,
    /// The learner's state s at the start (learners only).
    pub state: Option<usize>,
    /// α of the episode (learners only).
    pub alpha: Option<f64>,
    /// ε of the episode (learners only).
    pub epsilon: Option<f64>,
    /// d (eq. 2), the beetle's progress toward the sub-goal during the spray, cm
    /// (learners only).
    pub d_cm: Option<f64>,
    /// Robot–beetle contacts in the iteration.
    pub shocks: u32,
    /// Why the episode ended in this iteration, if it did.
    pub end: Option<EndReason>,
    /// Each robot, in index order.
    pub robots: Vec<RobotIteration>,
}

/// What a learning team adds to an iteration's record.
#[derive(Debug, Clone, Copy)]
pub struct LearnerView<'a> {
    /// The team's report of the iteration.
    pub report: &'a StepReport,
    /// α of the episode.
    pub alpha: f64,
    /// ε of the episode.
    pub epsilon: f64,
}

impl<'a> LearnerView<'a> {
    /// The view of a team whose state is `state` (α and ε change only between episodes).
    pub fn new(report: &'a StepReport, state: &LearnerState) -> Self {
        LearnerView {
            report,
            alpha: state.alpha(),
            epsilon: state.epsilon(),
        }
    }
}

impl IterationRecord {
    /// The record of the iteration that began at `start` (the observation's snapshot),
    /// chose `actions` and produced `step`; `learner` when a team learned from it.
    pub fn new(
        start: &Snapshot,
        actions: &[usize],
        step: &Step,
        learner: Option<LearnerView<'_>>,
    ) -> Self {
        let robots = actions
            .iter()
            .enumerate()
            .map(|(k, &a)| RobotIteration {
                action: Some(a),
                point: step.targets[k],
                clamped: step.clamped[k],
                arrived: step.arrived[k],
                reward: learner.and_then(|l| l.report.rewards.get(k).copied()),
                e_cm: learner.and_then(|l| l.report.e_cm.get(k).copied()),
            })
            .collect();
        IterationRecord {
            iteration: step.observation.iteration.saturating_sub(1),
            start_s: step.t_s.time_s - step.travel_s,
            travel_s: step.travel_s,
            spray_s: step.spray_s,
            field: start.beetles[0].field,
            subgoal: start.beetles[0].subgoal,
            beetle: start.beetles[0].pose,
            state: learner.map(|l| l.report.state),
            alpha: learner.map(|l| l.alpha),
            epsilon: learner.map(|l| l.epsilon),
            d_cm: learner.map(|l| l.report.d_cm),
            shocks: step.shocks,
            end: step.status.end_reason(),
            robots,
        }
    }

    /// Episode time at the end of the iteration, s.
    pub fn end_s(&self) -> f64 {
        self.start_s + self.travel_s + self.spray_s
    }
}

/// The end reason named `name`.
pub fn end_reason_named(name: &str) -> Option<EndReason> {
    EndReason::ALL.into_iter().find(|r| r.name() == name)
}

const COLUMNS: [&str; 16] = [
    "iteration",
    "start_s",
    "travel_s",
    "spray_s",
    "field",
    "subgoal_x_cm",
    "subgoal_y_cm",
    "beetle_x_cm",
    "beetle_y_cm",
    "beetle_heading_deg",
    "state",
    "alpha",
    "epsilon",
    "d_cm",
    "shocks",
    "end",
];
const ROBOT_COLUMNS: [&str; 7] = [
    "action",
    "point_x_cm",
    "point_y_cm",
    "clamped",
    "arrived",
    "reward",
    "e_cm",
];

fn opt(v: Option<f64>, decimals: usize) -> String {
    v.map(|x| decimal(x, decimals)).unwrap_or_default()
}

/// The header of an iterations CSV for `robots` robots.
pub fn iterations_header(robots: usize) -> String {
    let mut h = COLUMNS.join(",");
    for k in 0..robots {
        for c in ROBOT_COLUMNS {
            let _ = write!(h, ",r{k}_{c}");
        }
    }
    h
}

/// The CSV text of `records`: one row per iteration (docs/VIEWER.md lists the columns).
/// Learner-only columns are empty for scripted actors; `end` is empty but in the last row.
pub fn iterations_csv(records: &[IterationRecord]) -> String {
    let robots = records.first().map_or(0, |r| r.robots.len());
    let mut out = iterations_header(robots);
    out.push('\n');
    for r in records {
        let _ = write!(
            out,
            "{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{}",
            r.iteration,
            decimal(r.start_s, 3),
            decimal(r.travel_s, 3),
            decimal(r.spray_s, 3),
            r.field,
            decimal(r.subgoal.x, 3),
            decimal(r.subgoal.y, 3),
            decimal(r.beetle.pos.x, 3),
            decimal(r.beetle.pos.y, 3),
            decimal(r.beetle.heading_rad.to_degrees(), 2),
            r.state.map(|s| s.to_string()).unwrap_or_default(),
            opt(r.alpha, 9),
            opt(r.epsilon, 9),
            opt(r.d_cm, 3),
            r.shocks,
            r.end.map(EndReason::name).unwrap_or_default(),
        );
        for b in &r.robots {
            let _ = write!(
                out,
                ",{},{},{},{},{},{},{}",
                b.action.map(|a| a.to_string()).unwrap_or_default(),
                decimal(b.point.x, 3),
                decimal(b.point.y, 3),
                b.clamped as u8,
                b.arrived as u8,
                opt(b.reward, 6),
                opt(b.e_cm, 3),
            );
        }
        out.push('\n');
    }
    out
}

/// One row being parsed: its cells by column name, and where it is for errors.
struct Row<'a> {
    path: &'a Path,
    line: usize,
    cells: &'a csv::StringRecord,
    index: &'a BTreeMap<String, usize>,
}

impl Row<'_> {
    fn err(&self, column: &str, message: impl std::fmt::Display) -> LabError {
        LabError::Malformed {
            path: self.path.to_path_buf(),
            line: self.line,
            message: format!("column `{column}`: {message}"),
        }
    }

    fn cell(&self, column: &str) -> &str {
        self.index
            .get(column)
            .and_then(|&i| self.cells.get(i))
            .unwrap_or("")
    }

    fn parse<T: std::str::FromStr>(&self, column: &str) -> Result<T, LabError>
    where
        T::Err: std::fmt::Display,
    {
        let s = self.cell(column);
        s.parse()
            .map_err(|e| self.err(column, format_args!("`{s}`: {e}")))
    }

    fn optional<T: std::str::FromStr>(&self, column: &str) -> Result<Option<T>, LabError>
    where
        T::Err: std::fmt::Display,
    {
        if self.cell(column).is_empty() {
            Ok(None)
        } else {
            self.parse(column).map(Some)
        }
    }

    fn finite(&self, column: &str) -> Result<f64, LabError> {
        let v: f64 = self.parse(column)?;
        if v.is_finite() {
            Ok(v)
        } else {
            Err(self.err(column, format_args!("{v} is not finite")))
        }
    }

    fn flag(&self, column: &str) -> Result<bool, LabError> {
        match self.cell(column) {
            "0" => Ok(false),
            "1" => Ok(true),
            s => Err(self.err(column, format_args!("`{s}` is not 0 or 1"))),
        }
    }
}

fn parse_row(row: &Row<'_>, robots: usize) -> Result<IterationRecord, LabError> {
    let end = match row.cell("end") {
        "" => None,
        s => Some(
            end_reason_named(s)
                .ok_or_else(|| row.err("end", format_args!("`{s}` is not an end reason")))?,
        ),
    };
    let robots = (0..robots)
        .map(|k| {
            let c = |name: &str| format!("r{k}_{name}");
            Ok(RobotIteration {
                action: row.optional(&c("action"))?,
                point: Vec2::new(row.finite(&c("point_x_cm"))?, row.finite(&c("point_y_cm"))?),
                clamped: row.flag(&c("clamped"))?,
                arrived: row.flag(&c("arrived"))?,
                reward: row.optional(&c("reward"))?,
                e_cm: row.optional(&c("e_cm"))?,
            })
        })
        .collect::<Result<Vec<_>, LabError>>()?;
    Ok(IterationRecord {
        iteration: row.parse("iteration")?,
        start_s: row.finite("start_s")?,
        travel_s: row.finite("travel_s")?,
        spray_s: row.finite("spray_s")?,
        field: row.parse("field")?,
        subgoal: Vec2::new(row.finite("subgoal_x_cm")?, row.finite("subgoal_y_cm")?),
        beetle: Pose::new(
            row.finite("beetle_x_cm")?,
            row.finite("beetle_y_cm")?,
            row.finite("beetle_heading_deg")?.to_radians(),
        ),
        state: row.optional("state")?,
        alpha: row.optional("alpha")?,
        epsilon: row.optional("epsilon")?,
        d_cm: row.optional("d_cm")?,
        shocks: row.parse("shocks")?,
        end,
        robots,
    })
}

/// Parses an iterations CSV (`path` names it in errors, which give the line and column).
pub fn parse_iterations_csv(text: &str, path: &Path) -> Result<Vec<IterationRecord>, LabError> {
    let malformed = |line: usize, message: String| LabError::Malformed {
        path: path.to_path_buf(),
        line,
        message,
    };
    let mut rd = csv::ReaderBuilder::new()
        .has_headers(true)
        .from_reader(text.as_bytes());
    let header = rd
        .headers()
        .map_err(|e| malformed(1, e.to_string()))?
        .clone();
    let robots = (0..)
        .take_while(|k| header.iter().any(|h| h == format!("r{k}_action")))
        .count();
    let want = iterations_header(robots);
    if header.iter().collect::<Vec<_>>().join(",") != want {
        return Err(malformed(
            1,
            format!("the header is not that of an iterations file (expected `{want}`)"),
        ));
    }
    let index: BTreeMap<String, usize> = header
        .iter()
        .enumerate()
        .map(|(i, h)| (h.to_string(), i))
        .collect();
    let mut out: Vec<IterationRecord> = Vec::new();
    for cells in rd.records() {
        let cells = cells.map_err(|e| {
            let line = e.position().map_or(0, |p| p.line() as usize);
            malformed(line, e.to_string())
        })?;
        let line = cells.position().map_or(0, |p| p.line() as usize);
        let row = Row {
            path,
            line,
            cells: &cells,
            index: &index,
        };
        let rec = parse_row(&row, robots)?;
        if rec.iteration as usize != out.len() {
            return Err(row.err(
                "iteration",
                format_args!("{} where {} was expected", rec.iteration, out.len()),
            ));
        }
        out.push(rec);
    }
    Ok(out)
}

/// Reads an iterations CSV file.
pub fn read_iterations_csv(path: &Path) -> Result<Vec<IterationRecord>, LabError> {
    let text = std::fs::read_to_string(path).map_err(|e| LabError::io(path, e))?;
    parse_iterations_csv(&text, path)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample() -> Vec<IterationRecord> {
        let robot = |a, x: f64, reward| RobotIteration {
            action: a,
            point: Vec2::new(x, 20.5),
            clamped: a == Some(3),
            arrived: true,
            reward,
            e_cm: reward.map(|_| 1.25),
        };
        vec![
            IterationRecord {
                iteration: 0,
                start_s: 0.0,
                travel_s: 4.125,
                spray_s: 8.0,
                field: 0,
                subgoal: Vec2::new(30.0, 67.5),
                beetle: Pose::new(23.0, 22.8, 90f64.to_radians()),
                state: Some(17),
                alpha: Some(0.85),
                epsilon: Some(0.3),
                d_cm: Some(-0.5),
                shocks: 0,
                end: None,
                robots: vec![
                    robot(Some(3), 40.0, Some(0.5)),
                    robot(Some(9), 10.0, Some(-1.0)),
                ],
            },
            IterationRecord {
                iteration: 1,
                start_s: 12.125,
                travel_s: 2.0,
                spray_s: 3.5,
                field: 1,
                subgoal: Vec2::new(90.0, 72.0),
                beetle: Pose::new(25.0, 46.0, -45f64.to_radians()),
                state: None,
                alpha: None,
                epsilon: None,
                d_cm: None,
                shocks: 2,
                end: Some(EndReason::RestrictedZone),
                robots: vec![robot(None, 41.0, None), robot(Some(0), 11.0, None)],
            },
        ]
    }

    #[test]
    fn csv_round_trip_at_its_precision() {
        let recs = sample();
        let text = iterations_csv(&recs);
        let lines: Vec<&str> = text.lines().collect();
        // 16 episode columns + 7 per robot × 2 = 30.
        assert_eq!(lines[0].split(',').count(), 30);
        assert_eq!(
            lines[1],
            "0,0,4.125,8,0,30,67.5,23,22.8,90,17,0.85,0.3,-0.5,0,,3,40,20.5,1,1,0.5,1.25,9,10,20.5,0,1,-1,1.25"
        );
        let back = parse_iterations_csv(&text, Path::new("it.csv")).unwrap();
        assert_eq!(back.len(), 2);
        assert_eq!(back[1], recs[1]);
        assert_eq!(back[0].robots, recs[0].robots);
        assert!((back[0].beetle.heading_rad - recs[0].beetle.heading_rad).abs() < 1e-9);
    }

    #[test]
    fn malformed_rows_name_line_and_column() {
        let text = iterations_csv(&sample());
        let bad = text.replace(",restricted_zone,", ",restricted,");
        let err = parse_iterations_csv(&bad, Path::new("it.csv")).unwrap_err();
        assert_eq!(
            err.to_string(),
            "it.csv:3: column `end`: `restricted` is not an end reason"
        );
        let bad = text.replacen("\n0,0,4.125", "\n0,0,x4.125", 1);
        let err = parse_iterations_csv(&bad, Path::new("it.csv")).unwrap_err();
        assert!(
            err.to_string()
                .starts_with("it.csv:2: column `travel_s`: `x4.125`"),
            "{err}"
        );
        let err = parse_iterations_csv("a,b\n1,2\n", Path::new("it.csv")).unwrap_err();
        assert!(err.to_string().starts_with("it.csv:1: the header"), "{err}");
        // A missing row: iteration 1 follows 0, not 2.
        let skipped: String = text
            .lines()
            .enumerate()
            .filter(|(i, _)| *i != 1)
            .map(|(_, l)| format!("{l}\n"))
            .collect();
        let err = parse_iterations_csv(&skipped, Path::new("it.csv")).unwrap_err();
        assert_eq!(
            err.to_string(),
            "it.csv:2: column `iteration`: 1 where 0 was expected"
        );
        assert!(err_is_usage(&err));
    }

    fn err_is_usage(e: &LabError) -> bool {
        e.is_usage()
    }
}
