//! Checks of the record and state files a resume reads, against what the run expects of
//! them: a file that fails is refused with an error naming it, never used.
//!
//! [`check_records`] checks the rows of a replication file or of an episode checkpoint
//! (experiment id, replication, seed, episode numbers 1..=n in order, beetles, result
//! against reason, α and ε); [`check_learner_state`] checks a saved learner state against
//! its replication (the RNG seed, which identifies the replication; α and ε, which must
//! be the schedules' values after the episodes it claims) and against the episodes saved
//! beside it.

use crate::LabError;
use crate::episode_loop::ReplicationPlan;
use crate::record::{EpisodeRecord, EpisodeResult};
use brids_env::EndReason;
use brids_learn::{LearnerParams, LearnerState};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use std::path::Path;

/// What the rows of one replication must say: the replication the episode loop ran
/// (its id, index, seed and beetles) and whether a learner acted.
#[derive(Debug, Clone, Copy)]
pub struct Expected<'a> {
    /// The replication (experiment id, index, seed, beetle of each episode; the length
    /// of `beetle_of_episode` is its episode count).
    pub plan: ReplicationPlan<'a>,
    /// Whether a learner acted (rows then carry α and ε; scripted actors' rows do not).
    pub learner: bool,
}

fn refuse(path: &Path, message: String) -> LabError {
    LabError::RunDir {
        path: path.to_path_buf(),
        message,
    }
}

/// Checks `records` read from `path`: all of the replication's episodes when `complete`
/// (a replication file), else its first ones (an episode checkpoint).
pub fn check_records(
    path: &Path,
    records: &[EpisodeRecord],
    exp: &Expected,
    complete: bool,
) -> Result<(), LabError> {
    records_problem(records, exp, complete).map_err(|(row, m)| match row {
        // Line 1 is the header.
        Some(i) => refuse(path, format!("line {}: {m}", i + 2)),
        None => refuse(path, m),
    })
}

/// What [`check_records`] checks, without a file: the first problem, with the 0-based
/// index of the row at fault (`None` for the row count).
pub fn records_problem(
    records: &[EpisodeRecord],
    exp: &Expected,
    complete: bool,
) -> Result<(), (Option<usize>, String)> {
    let n = exp.plan.beetle_of_episode.len();
    if records.len() > n || (complete && records.len() != n) {
        return Err((
            None,
            format!(
                "{} episode rows, expected {}{n}",
                records.len(),
                if complete { "" } else { "at most " }
            ),
        ));
    }
    for (i, r) in records.iter().enumerate() {
        check_row(r, i, exp).map_err(|m| (Some(i), m))?;
    }
    Ok(())
}

/// Row `i` (0-based) against the expectation; the message names the column.
fn check_row(r: &EpisodeRecord, i: usize, exp: &Expected) -> Result<(), String> {
    let want = |col: &str, got: &dyn std::fmt::Display, want: &dyn std::fmt::Display| {
        format!("{col} is {got}, expected {want}")
    };
    if r.experiment != exp.plan.experiment {
        return Err(want("experiment", &r.experiment, &exp.plan.experiment));
    }
    if r.replication != exp.plan.replication {
        return Err(want("replication", &r.replication, &exp.plan.replication));
    }
    if r.seed != exp.plan.seed {
        return Err(want("seed", &r.seed, &exp.plan.seed));
    }
    if r.episode as usize != i + 1 {
        return Err(want("episode", &r.episode, &(i + 1)));
    }
    let beetle = exp.plan.beetle_of_episode[i] + 1;
    if r.beetle as usize != beetle {
        return Err(want("beetle", &r.beetle, &beetle));
    }
    if (r.result == EpisodeResult::Success) != (r.reason == EndReason::Success) {
        return Err(format!(
            "result `{:?}` contradicts reason `{}`",
            r.result,
            r.reason.name()
        ));
    }
    if !(r.lap_time_s.is_finite() && r.lap_time_s >= 0.0) {
        return Err(format!("lap_time_s {} is not a time", r.lap_time_s));
    }
    // brids writes lap times on a 1 ms grid and α, ε on a 1e-9 grid (episode_loop).
    if !on_grid(r.lap_time_s, 1e3) {
        return Err(format!(
            "lap_time_s {} is off the 1 ms grid brids writes",
            r.lap_time_s
        ));
    }
    for (col, v) in [("alpha", r.alpha), ("epsilon", r.epsilon)] {
        match (exp.learner, v) {
            (true, Some(x)) if (0.0..=1.0).contains(&x) && on_grid(x, 1e9) => {}
            (true, Some(x)) if (0.0..=1.0).contains(&x) => {
                return Err(format!("{col} {x} is off the 1e-9 grid brids writes"));
            }
            (true, _) => return Err(format!("{col} must be a value in [0, 1] for a learner")),
            (false, None) => {}
            (false, Some(_)) => return Err(format!("{col} must be empty for a scripted actor")),
        }
    }
    Ok(())
}

/// Whether `x` is a whole number of `1/per_unit` (as `episode_loop` rounds it).
fn on_grid(x: f64, per_unit: f64) -> bool {
    (x * per_unit).round() / per_unit == x
}

/// Checks a learner state read from `path` for the replication whose learner RNG was
/// seeded with `learner_seed` (see `seeds::learner_seed`), with `rows` episode rows saved
/// beside it. Episodes are saved before the state, so there may be one row more than
/// the state's episodes, never fewer, never two more.
pub fn check_learner_state(
    path: &Path,
    state: &LearnerState,
    params: &LearnerParams,
    learner_seed: u64,
    rows: usize,
) -> Result<(), LabError> {
    if state.rng().get_seed() != ChaCha8Rng::seed_from_u64(learner_seed).get_seed() {
        return Err(refuse(
            path,
            "the learner state belongs to another replication (its RNG seed is not this \
             replication's)"
                .into(),
        ));
    }
    let k = state.episodes_completed();
    for (name, got, schedule) in [
        ("alpha", state.alpha(), params.alpha()),
        ("epsilon", state.epsilon(), params.epsilon()),
    ] {
        let want = schedule.after(k);
        if got.to_bits() != want.to_bits() {
            return Err(refuse(
                path,
                format!(
                    "episodes_completed = {k}, but {name} = {got} is not the schedule's value \
                     after {k} episodes ({want})"
                ),
            ));
        }
    }
    if !(rows as u64 == k || rows as u64 == k + 1) {
        return Err(refuse(
            path,
            format!(
                "episodes_completed = {k}, but episodes.csv beside it has {rows} rows (expected \
                 {k}, or {} after a crash between the two saves)",
                k + 1
            ),
        ));
    }
    Ok(())
}

/// Refuses a learner state with a Q value beyond r_max / (1 − γ)
/// ([`LearnerState::q_beyond_bound`]): no run of the learner can have written it.
pub fn check_q_bound(
    path: &Path,
    state: &LearnerState,
    params: &LearnerParams,
    r_max: f64,
) -> Result<(), LabError> {
    match state.q_beyond_bound(r_max, params.gamma()) {
        None => Ok(()),
        Some(((k, l, s, a), v)) => Err(refuse(
            path,
            format!(
                "q[{k}][{l}][{s}][{a}] = {v:e} lies beyond r_max / (1 − γ) = {r_max} / (1 − {}) \
                 = {:.3}, the most any Q value can reach",
                params.gamma(),
                r_max / (1.0 - params.gamma())
            ),
        )),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn row(rep: u32, ep: u32, beetle: u32, ok: bool) -> EpisodeRecord {
        EpisodeRecord {
            experiment: "B".into(),
            replication: rep,
            seed: 77,
            episode: ep,
            beetle,
            iterations: 20,
            lap_time_s: 200.0,
            result: EpisodeResult::of(ok),
            reason: if ok {
                EndReason::Success
            } else {
                EndReason::TimeCap
            },
            alpha: Some(0.85),
            epsilon: Some(0.3),
        }
    }

    const ORDER: [usize; 3] = [0, 0, 1];

    fn exp() -> Expected<'static> {
        Expected {
            plan: ReplicationPlan {
                experiment: "B",
                replication: 2,
                seed: 77,
                beetle_of_episode: &ORDER,
            },
            learner: true,
        }
    }

    fn good() -> Vec<EpisodeRecord> {
        vec![row(2, 1, 1, true), row(2, 2, 1, false), row(2, 3, 2, true)]
    }

    fn err(recs: &[EpisodeRecord], complete: bool) -> String {
        check_records(Path::new("r00002.csv"), recs, &exp(), complete)
            .unwrap_err()
            .to_string()
    }

    #[test]
    fn good_rows_pass_whole_or_in_part() {
        check_records(Path::new("x"), &good(), &exp(), true).unwrap();
        check_records(Path::new("x"), &good()[..1], &exp(), false).unwrap();
        check_records(Path::new("x"), &[], &exp(), false).unwrap();
    }

    #[test]
    fn every_bad_row_is_named_with_its_line() {
        // Empty (header only) and short files of a finished replication.
        assert!(err(&[], true).contains("0 episode rows, expected 3"));
        assert!(err(&good()[..2], true).contains("2 episode rows"));
        // A duplicated row: too many rows, or a wrong episode number.
        let mut dup = good();
        dup.insert(1, dup[0].clone());
        assert!(err(&dup, true).contains("4 episode rows"));
        assert!(err(&dup[..3], false).contains("line 3: episode is 1, expected 2"));
        let mut v = good();
        v[2].replication = 5;
        assert!(err(&v, true).contains("r00002.csv: line 4: replication is 5, expected 2"));
        let mut v = good();
        v[0].experiment = "A".into();
        assert!(err(&v, true).contains("experiment is A"));
        let mut v = good();
        v[1].seed = 78;
        assert!(err(&v, true).contains("seed is 78"));
        let mut v = good();
        v[2].beetle = 1;
        assert!(err(&v, true).contains("beetle is 1, expected 2"));
        let mut v = good();
        v[1].result = EpisodeResult::Success;
        assert!(err(&v, true).contains("contradicts reason `time_cap`"));
        let mut v = good();
        v[0].alpha = None;
        assert!(err(&v, true).contains("alpha must be a value"));
        let mut v = good();
        v[0].lap_time_s = f64::NAN;
        assert!(err(&v, true).contains("lap_time_s"));
        // 200.0005 s is half a millisecond off the grid; 200.001 s is on it.
        let mut v = good();
        v[0].lap_time_s = 200.0005;
        assert!(err(&v, true).contains("line 2: lap_time_s 200.0005 is off the 1 ms grid"));
        v[0].lap_time_s = 200.001;
        check_records(Path::new("x"), &v, &exp(), true).unwrap();
        // ε 0.3 + 1e-12 is off the 1e-9 grid.
        let mut v = good();
        v[2].epsilon = Some(0.3 + 1e-12);
        let m = err(&v, true);
        assert!(
            m.contains("line 4: epsilon 0.3") && m.contains("off the 1e-9 grid"),
            "{m}"
        );
    }

    #[test]
    fn scripted_rows_carry_no_alpha() {
        let e = Expected {
            learner: false,
            ..exp()
        };
        let msg = check_records(Path::new("x"), &good(), &e, true)
            .unwrap_err()
            .to_string();
        assert!(msg.contains("alpha must be empty"), "{msg}");
    }

    #[test]
    fn a_q_value_no_learner_can_reach_is_refused() {
        let params = brids_learn::LearnerParams::paper();
        let mut text = LearnerState::new(&params, 1234).to_json();
        // The first Q value, 0, edited to 1e308 (as the corruption fuzzer does).
        let at = text.find("\"q\"").unwrap();
        let zero = at + text[at..].find("0.0").unwrap();
        text.replace_range(zero..zero + 3, "1e308");
        let p = Path::new("learner.json");
        let st = LearnerState::from_json(&text, &params, p).unwrap();
        // The paper's reward lies in [−1, 1] and γ is 0.95: the bound is 1 / 0.05 = 20.
        let e = check_q_bound(p, &st, &params, 1.0).unwrap_err().to_string();
        assert!(e.contains("learner.json"), "{e}");
        assert!(
            e.contains(
                "q[0][0][0][0] = 1e308 lies beyond r_max / (1 − γ) = 1 / (1 − 0.95) = 20.000"
            ),
            "{e}"
        );
        check_q_bound(p, &LearnerState::new(&params, 1234), &params, 1.0).unwrap();
    }

    #[test]
    fn learner_state_must_be_this_replications_and_agree_with_its_rows() {
        let params = brids_learn::LearnerParams::paper();
        let st = LearnerState::new(&params, 1234);
        let p = Path::new("learner.json");
        // Fresh: 0 episodes, α and ε at their start; 0 or 1 rows beside it.
        check_learner_state(p, &st, &params, 1234, 0).unwrap();
        check_learner_state(p, &st, &params, 1234, 1).unwrap();
        let e = check_learner_state(p, &st, &params, 1235, 0).unwrap_err();
        assert!(e.to_string().contains("another replication"), "{e}");
        let e = check_learner_state(p, &st, &params, 1234, 2).unwrap_err();
        assert!(e.to_string().contains("has 2 rows"), "{e}");
        // `episodes_completed` raised (or lowered) by hand: α is still the start value
        // 0.85, while 3 episodes would have left 0.85 − 3 · 0.008 = 0.826.
        let json = st
            .to_json()
            .replace("\"episodes_completed\": 0,", "\"episodes_completed\": 3,");
        let edited = LearnerState::from_json(&json, &params, p).unwrap();
        assert_eq!(edited.episodes_completed(), 3);
        let e = check_learner_state(p, &edited, &params, 1234, 3).unwrap_err();
        assert!(
            e.to_string().contains("alpha = 0.85 is not the schedule"),
            "{e}"
        );
    }
}
