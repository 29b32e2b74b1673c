//! Trajectory summary statistics: how the beetle moves and how it answers the odor, from
//! poses alone (what a camera sees), so that observed and simulated trajectories give
//! the same statistics. Per experiment `E`, added to [`Summaries`]:
//!
//! - `speed_cm_s/E` (sample): the beetle's speed over each [`GRID_S`] step;
//! - `step_cm/E` (sample): the length of each moving bout (consecutive steps faster than
//!   [`STILL_CM_S`]);
//! - `turn_rad/E` (sample): the absolute turning angle, 0..π, between consecutive moving
//!   steps;
//! - `hidden/E` (scalar): the fraction of steps slower than [`STILL_CM_S`] (a hidden or
//!   frozen beetle looks like this to a camera);
//! - `odor_distance_cm/E` (sample): at each grid time with a pump on, the distance from
//!   the beetle to the nearest spraying robot;
//! - `react/E` (scalar) and `latency_s/E` (sample): of the moments a pump goes on (all
//!   were off), the fraction after which the beetle moved [`REACT_CM`] from where it was
//!   before every pump went off again, and the time it took;
//! - `untracked/E` (scalar): the fraction of grid times without a beetle pose, only
//!   when there are such times (a simulator always sees its beetle).
//!
//! Poses are resampled on a grid of [`GRID_S`] (the latest pose at or before each grid
//! time, if at most one grid step old) so that a camera's frame rate and the
//! simulator's control period give comparable steps. Statistics with no values (no pump
//! ever on, say) are left out.

use super::obs::{PoseSample, TrajectoryObs};
use super::stats::Summaries;
use brids_geom::{Vec2, wrap_angle};
use std::collections::BTreeMap;

/// The resampling step, s.
pub const GRID_S: f64 = 1.0;
/// Below this speed the beetle counts as still, cm/s.
pub const STILL_CM_S: f64 = 0.5;
/// A reaction: the beetle is this far from where it was when the pump went on, cm.
pub const REACT_CM: f64 = 1.0;

/// The values of one experiment's trajectories, before they become statistics.
#[derive(Debug, Default, Clone, PartialEq)]
struct Acc {
    speed: Vec<f64>,
    bouts: Vec<f64>,
    turns: Vec<f64>,
    still: usize,
    steps: usize,
    odor: Vec<f64>,
    onsets: usize,
    latencies: Vec<f64>,
    grid_points: usize,
    untracked: usize,
}

/// The trajectory statistics of `trajectories`, per experiment in name order.
pub fn trajectory_summaries(trajectories: &[TrajectoryObs]) -> Summaries {
    let mut by_exp: BTreeMap<&str, Acc> = BTreeMap::new();
    for t in trajectories {
        let acc = by_exp.entry(&t.experiment).or_default();
        movement(&t.samples, acc);
        reactions(&t.samples, acc);
    }
    let mut out = Summaries::default();
    for (exp, a) in by_exp {
        let mut sample = |name: &str, v: Vec<f64>| {
            if !v.is_empty() {
                out.push_sample(format!("{name}/{exp}"), v);
            }
        };
        sample("speed_cm_s", a.speed);
        sample("step_cm", a.bouts);
        sample("turn_rad", a.turns);
        sample("odor_distance_cm", a.odor);
        sample("latency_s", a.latencies);
        if a.steps > 0 {
            out.push_scalar(format!("hidden/{exp}"), a.still as f64 / a.steps as f64);
        }
        if a.onsets > 0 {
            let reacted = out
                .sample(&format!("latency_s/{exp}"))
                .map_or(0, <[f64]>::len);
            out.push_scalar(format!("react/{exp}"), reacted as f64 / a.onsets as f64);
        }
        if a.untracked > 0 {
            out.push_scalar(
                format!("untracked/{exp}"),
                a.untracked as f64 / a.grid_points as f64,
            );
        }
    }
    out
}

/// The sample in force at each grid time: the latest at or before it, if at most one
/// grid step old.
fn grid(samples: &[PoseSample]) -> Vec<Option<&PoseSample>> {
    let (Some(first), Some(last)) = (samples.first(), samples.last()) else {
        return Vec::new();
    };
    let n = ((last.t_s - first.t_s) / GRID_S + 1e-9).floor() as usize + 1;
    let mut out = Vec::with_capacity(n);
    let mut k = 0;
    for i in 0..n {
        let g = first.t_s + i as f64 * GRID_S;
        while k + 1 < samples.len() && samples[k + 1].t_s <= g + 1e-9 {
            k += 1;
        }
        out.push((g - samples[k].t_s <= GRID_S + 1e-9).then_some(&samples[k]));
    }
    out
}

fn pos(s: Option<&PoseSample>) -> Option<Vec2> {
    s.and_then(|s| s.beetle).map(|p| p.pos)
}

/// Speeds, bouts, turns, stillness, odor distances and tracking over the grid.
fn movement(samples: &[PoseSample], acc: &mut Acc) {
    let g = grid(samples);
    acc.grid_points += g.len();
    acc.untracked += g.iter().filter(|s| pos(**s).is_none()).count();
    let mut bout = 0.0;
    let mut last_move: Option<Vec2> = None;
    for w in g.windows(2) {
        let step = pos(w[0]).zip(pos(w[1])).map(|(a, b)| b - a);
        let moving = step.filter(|d| d.norm() / GRID_S >= STILL_CM_S);
        if let Some(d) = step {
            acc.speed.push(d.norm() / GRID_S);
            acc.steps += 1;
        }
        match moving {
            Some(d) => {
                bout += d.norm();
                if let Some(prev) = last_move {
                    acc.turns.push(wrap_angle(d.angle() - prev.angle()).abs());
                }
                last_move = Some(d);
            }
            None => {
                if step.is_some() {
                    acc.still += 1;
                }
                if bout > 0.0 {
                    acc.bouts.push(bout);
                }
                bout = 0.0;
                last_move = None;
            }
        }
    }
    if bout > 0.0 {
        acc.bouts.push(bout);
    }
    for s in g.iter().flatten() {
        if let Some(d) = odor_distance(s) {
            acc.odor.push(d);
        }
    }
}

/// The distance from the beetle to the nearest robot whose pump is on, if any is.
fn odor_distance(s: &PoseSample) -> Option<f64> {
    let b = s.beetle?.pos;
    s.robots
        .iter()
        .zip(&s.pumps_on)
        .filter(|(_, on)| **on)
        .filter_map(|(r, _)| r.map(|r| r.pos.dist(b)))
        .min_by(f64::total_cmp)
}

/// Pump onsets (some pump on after none was), and how long the beetle took to move
/// [`REACT_CM`] from its place at the onset while a pump stayed on.
fn reactions(samples: &[PoseSample], acc: &mut Acc) {
    let any_on = |s: &PoseSample| s.pumps_on.iter().any(|p| *p);
    let mut k = 0;
    while k < samples.len() {
        let onset = any_on(&samples[k]) && (k == 0 || !any_on(&samples[k - 1]));
        if !onset {
            k += 1;
            continue;
        }
        acc.onsets += 1;
        let t0 = samples[k].t_s;
        // Where it was at the onset: the sample's pose, else the latest before it.
        let from = samples[..=k]
            .iter()
            .rev()
            .find_map(|s| s.beetle.map(|p| p.pos));
        let mut j = k;
        while j < samples.len() && any_on(&samples[j]) {
            let moved = from
                .zip(samples[j].beetle)
                .is_some_and(|(a, b)| b.pos.dist(a) >= REACT_CM);
            if moved {
                acc.latencies.push(samples[j].t_s - t0);
                break;
            }
            j += 1;
        }
        while j < samples.len() && any_on(&samples[j]) {
            j += 1;
        }
        k = j.max(k + 1);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use brids_geom::Pose;

    fn at(t_s: f64, x: f64, y: f64, pump: bool) -> PoseSample {
        PoseSample {
            t_s,
            beetle: Some(Pose::new(x, y, 0.0)),
            robots: vec![Some(Pose::new(0.0, 0.0, 0.0))],
            pumps_on: vec![pump],
        }
    }

    fn traj(samples: Vec<PoseSample>) -> TrajectoryObs {
        TrajectoryObs {
            experiment: "B".into(),
            insect: None,
            episode: 1,
            samples,
        }
    }

    #[test]
    fn movement_statistics_by_hand() {
        // Grid 0, 1, 2, 3, 4 s; the beetle at x = 10, 13, 13, 13, then (13, 4).
        // Steps: 3, 0, 0, then 4 (straight down) cm in 1 s: speeds 3, 0, 0, 4.
        // Still steps (< 0.5 cm/s): 2 of 4, hidden = 0.5. Bouts: [3] then [4].
        // No turn: the two moving steps are not consecutive.
        let s = vec![
            at(0.0, 10.0, 0.0, false),
            at(1.0, 13.0, 0.0, false),
            at(2.0, 13.0, 0.0, false),
            at(3.0, 13.0, 0.0, false),
            at(4.0, 13.0, -4.0, false),
        ];
        let sum = trajectory_summaries(&[traj(s)]);
        assert_eq!(sum.sample("speed_cm_s/B"), Some(&[3.0, 0.0, 0.0, 4.0][..]));
        assert_eq!(sum.sample("step_cm/B"), Some(&[3.0, 4.0][..]));
        assert_eq!(sum.sample("turn_rad/B"), None);
        assert_eq!(sum.scalar("hidden/B"), Some(0.5));
        assert_eq!(sum.scalar("untracked/B"), None);
        assert_eq!(sum.scalar("react/B"), None, "no pump ever on");
    }

    #[test]
    fn turns_bouts_and_resampling() {
        // Samples every 0.5 s; the grid takes those at 0, 1, 2 s: (0,0), (2,0), (2,2).
        // One bout of 2 + 2 = 4 cm; the turn from +x to +y is π/2.
        let s = vec![
            at(0.0, 0.0, 0.0, false),
            at(0.5, 1.0, 0.0, false),
            at(1.0, 2.0, 0.0, false),
            at(1.5, 2.0, 1.0, false),
            at(2.0, 2.0, 2.0, false),
        ];
        let sum = trajectory_summaries(&[traj(s)]);
        assert_eq!(sum.sample("speed_cm_s/B"), Some(&[2.0, 2.0][..]));
        assert_eq!(sum.sample("step_cm/B"), Some(&[4.0][..]));
        let turn = sum.sample("turn_rad/B").unwrap();
        assert!(
            (turn[0] - std::f64::consts::FRAC_PI_2).abs() < 1e-12,
            "{turn:?}"
        );
        assert_eq!(sum.scalar("hidden/B"), Some(0.0));
    }

    #[test]
    fn odor_distance_latency_and_tracking_by_hand() {
        // The spraying robot stands at the origin. Pump on at t = 1 (beetle at (3,4):
        // 5 cm away) and t = 2 (at (3.5,4): 5.32 cm; 0.5 cm moved, under REACT_CM);
        // at t = 3 it is at (3, 5.5): 1.58 cm from (3,4) ≥ 1 cm, latency 3 − 1 = 2 s.
        // The pump goes off at t = 4 and on again at t = 5 with the beetle not seen
        // until the pump is off at t = 6: an onset without a reaction, react = 1/2.
        let mut lost = at(5.0, 0.0, 0.0, true);
        lost.beetle = None;
        let s = vec![
            at(0.0, 3.0, 4.0, false),
            at(1.0, 3.0, 4.0, true),
            at(2.0, 3.5, 4.0, true),
            at(3.0, 3.0, 5.5, true),
            at(4.0, 3.0, 5.5, false),
            lost,
            at(6.0, 3.0, 5.5, false),
        ];
        let sum = trajectory_summaries(&[traj(s)]);
        let d = sum.sample("odor_distance_cm/B").unwrap();
        assert_eq!(d.len(), 3);
        assert!((d[0] - 5.0).abs() < 1e-12);
        assert!((d[1] - (3.5f64.powi(2) + 16.0).sqrt()).abs() < 1e-12);
        assert!((d[2] - (9.0f64 + 5.5 * 5.5).sqrt()).abs() < 1e-12);
        assert_eq!(sum.sample("latency_s/B"), Some(&[2.0][..]));
        assert_eq!(sum.scalar("react/B"), Some(0.5));
        // 1 of the 7 grid times has no beetle.
        assert_eq!(sum.scalar("untracked/B"), Some(1.0 / 7.0));
    }
}
