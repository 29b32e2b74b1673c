//! Who watches the host loop: shown every control period what the loop is doing, and
//! asked whether the operator wants to stop or abort. [`Plain`] prints one line per
//! iteration stage (for logs and ssh); [`Unwatched`] shows nothing.

use crate::abort::AbortKind;
use brids_geom::{Pose, Vec2};
use std::io::Write;

/// The stage of an iteration.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Stage {
    /// Robots drive to their action points.
    Travel,
    /// Pumps on.
    Spray,
}

/// What the loop is doing in one control period.
#[derive(Debug, Clone, Copy)]
pub struct PeriodView<'a> {
    /// Episode time, s.
    pub t_s: f64,
    /// Iterations completed.
    pub iteration: u32,
    /// The stage.
    pub stage: Stage,
    /// Every robot's tracked pose.
    pub robots: &'a [Pose],
    /// The beetle's.
    pub beetle: Pose,
    /// Where each robot is going this iteration, cm.
    pub targets: &'a [Vec2],
}

/// What the operator asks for.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum OperatorRequest {
    /// Stop everything and end the run (the stop key).
    Stop,
    /// Stop everything and abort this episode; the run goes on.
    Abort {
        /// Why (beetle exhausted, hid, other).
        kind: AbortKind,
        /// In words.
        detail: String,
    },
}

/// Whoever watches the loop.
pub trait Watcher: Send {
    /// Called every control period; returns the operator's request, if any.
    fn period(&mut self, view: &PeriodView<'_>) -> Option<OperatorRequest>;
}

/// Nobody watches.
pub struct Unwatched;

impl Watcher for Unwatched {
    fn period(&mut self, _view: &PeriodView<'_>) -> Option<OperatorRequest> {
        None
    }
}

/// One line per iteration stage on a writer (stderr, a log file).
pub struct Plain<W> {
    out: W,
    last: Option<(u32, Stage)>,
}

impl<W: Write + Send> Plain<W> {
    /// Lines to `out`.
    pub fn new(out: W) -> Self {
        Self { out, last: None }
    }
}

impl<W: Write + Send> Watcher for Plain<W> {
    fn period(&mut self, v: &PeriodView<'_>) -> Option<OperatorRequest> {
        if self.last == Some((v.iteration, v.stage)) {
            return None;
        }
        self.last = Some((v.iteration, v.stage));
        let robots: Vec<String> = v
            .robots
            .iter()
            .map(|r| format!("({:.1}, {:.1})", r.pos.x, r.pos.y))
            .collect();
        // A failed write to a progress stream must not stop the robots' loop.
        let _ = writeln!(
            self.out,
            "t {:>7.1} s  iteration {:>2}  {:<6}  beetle ({:.1}, {:.1})  robots {}",
            v.t_s,
            v.iteration + 1,
            match v.stage {
                Stage::Travel => "travel",
                Stage::Spray => "spray",
            },
            v.beetle.pos.x,
            v.beetle.pos.y,
            robots.join(" ")
        );
        None
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn plain_prints_one_line_per_stage() {
        let mut out = Vec::new();
        let robots = [Pose::new(10.0, 20.0, 0.0)];
        let view = |t_s, stage| PeriodView {
            t_s,
            iteration: 0,
            stage,
            robots: &robots,
            beetle: Pose::new(60.0, 45.0, 0.0),
            targets: &[],
        };
        let mut p = Plain::new(&mut out);
        for (t, s) in [
            (0.0, Stage::Travel),
            (0.1, Stage::Travel),
            (3.0, Stage::Spray),
        ] {
            assert_eq!(p.period(&view(t, s)), None);
        }
        let text = String::from_utf8(out).unwrap();
        assert_eq!(
            text,
            "t     0.0 s  iteration  1  travel  beetle (60.0, 45.0)  robots (10.0, 20.0)\n\
             t     3.0 s  iteration  1  spray   beetle (60.0, 45.0)  robots (10.0, 20.0)\n"
        );
    }
}
