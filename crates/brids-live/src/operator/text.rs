//! Words and numbers as both consoles print them: `key=value` fields for the plain
//! console, short phrases for the terminal's panes.

use super::event::{ConsoleEvent, EpisodeOutcome, Level};
use crate::safety::{State, StopReason, Tracked};

/// A value as a `key=value` line holds it: bare when it is one plain token, otherwise
/// double-quoted with `\"` and `\\` escaped (Rust's string literal syntax).
pub(crate) fn quote(value: &str) -> String {
    let bare = !value.is_empty()
        && value
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || "_.:,/+-@%".contains(c));
    if bare {
        value.to_string()
    } else {
        format!("{value:?}")
    }
}

/// `v` with `decimals` places, or `-` when unknown.
pub(crate) fn num(v: Option<f64>, decimals: usize) -> String {
    match v {
        Some(v) => format!("{v:.decimals$}"),
        None => "-".to_string(),
    }
}

/// `idle`, `running`, `stopped`.
pub(crate) fn safety_name(state: State) -> &'static str {
    match state {
        State::Idle => "idle",
        State::Running => "running",
        State::Stopped { .. } => "stopped",
    }
}

/// The live log's rule name (`stale_tracking`, `operator`, ...).
pub(crate) fn rule_name(reason: &StopReason) -> &'static str {
    match reason {
        StopReason::StaleTracking { .. } => "stale_tracking",
        StopReason::OffPlatform { .. } => "off_platform",
        StopReason::TooCloseToBeetle { .. } => "too_close_to_beetle",
        StopReason::SilentLink { .. } => "silent_link",
        StopReason::LinkFailed { .. } => "link_failed",
        StopReason::Operator => "operator",
        StopReason::Signal => "signal",
    }
}

fn who(w: Tracked) -> String {
    match w {
        Tracked::Robot(id) => format!("robot{id}"),
        Tracked::Beetle => "beetle".to_string(),
    }
}

/// `stop=RULE` and the rule's details as fields (the live log's names).
pub(crate) fn stop_fields(reason: &StopReason) -> Vec<(&'static str, String)> {
    let mut f = vec![("stop", rule_name(reason).to_string())];
    match *reason {
        StopReason::StaleTracking { who: w, age_s } => {
            f.push(("who", who(w)));
            f.push(("age_s", format!("{age_s:.2}")));
        }
        StopReason::OffPlatform { robot, at } => {
            f.push(("robot", robot.to_string()));
            f.push(("at_cm", format!("{:.1},{:.1}", at.x, at.y)));
        }
        StopReason::TooCloseToBeetle { robot, distance_cm } => {
            f.push(("robot", robot.to_string()));
            f.push(("distance_cm", format!("{distance_cm:.1}")));
        }
        StopReason::SilentLink { robot, silent_s } => {
            f.push(("robot", robot.to_string()));
            f.push(("silent_s", format!("{silent_s:.2}")));
        }
        StopReason::LinkFailed { robot } => f.push(("robot", robot.to_string())),
        StopReason::Operator | StopReason::Signal => {}
    }
    f
}

/// A stop reason in words, for the safety pane.
pub(crate) fn stop_text(reason: &StopReason) -> String {
    match *reason {
        StopReason::StaleTracking { who: w, age_s } => {
            format!("no good pose of {} for {age_s:.2} s", who(w))
        }
        StopReason::OffPlatform { robot, at } => {
            format!(
                "robot{robot} off the platform at ({:.1}, {:.1})",
                at.x, at.y
            )
        }
        StopReason::TooCloseToBeetle { robot, distance_cm } => {
            format!("robot{robot} {distance_cm:.1} cm from the beetle")
        }
        StopReason::SilentLink { robot, silent_s } => {
            format!("robot{robot} silent for {silent_s:.2} s")
        }
        StopReason::LinkFailed { robot } => format!("a command to robot{robot} failed"),
        StopReason::Operator => "the operator's stop".to_string(),
        StopReason::Signal => "Ctrl-C or SIGTERM".to_string(),
    }
}

/// `outcome=...` and its details as fields.
pub(crate) fn outcome_fields(outcome: &EpisodeOutcome) -> Vec<(&'static str, String)> {
    match outcome {
        EpisodeOutcome::Ended(r) => vec![("outcome", r.name().to_string())],
        EpisodeOutcome::Aborted(r) => {
            let mut f = vec![
                ("outcome", "aborted".to_string()),
                ("reason", r.name().into()),
            ];
            if let super::AbortReason::Other(text) = r {
                f.push(("text", text.clone()));
            }
            f
        }
        EpisodeOutcome::Stopped(r) => {
            let mut f = vec![("outcome", "stopped".to_string())];
            f.extend(stop_fields(r));
            f
        }
    }
}

/// An event in words for the terminal's event pane, and how loud it is.
pub(crate) fn event_text(event: &ConsoleEvent) -> (Level, String) {
    use ConsoleEvent as E;
    match event {
        E::EpisodeStarted {
            episode,
            of,
            beetle,
        } => (
            Level::Info,
            format!("episode {episode}/{of} started with beetle {}", beetle + 1),
        ),
        E::EpisodeEnded {
            episode,
            outcome,
            iterations,
        } => {
            let how = match outcome {
                EpisodeOutcome::Ended(r) => r.name().to_string(),
                EpisodeOutcome::Aborted(r) => format!("aborted ({r})"),
                EpisodeOutcome::Stopped(r) => format!("stopped: {}", stop_text(r)),
            };
            (
                Level::Info,
                format!(
                    "episode {episode} ended after {iterations} iteration{}: {how}",
                    if *iterations == 1 { "" } else { "s" }
                ),
            )
        }
        E::PlaceBeetle { beetle } => (
            Level::Alarm,
            format!("place beetle {} on the table, then press n", beetle + 1),
        ),
        E::Stopped(r) => (Level::Alarm, format!("STOP: {}", stop_text(r))),
        E::Rearmed => (Level::Info, "safety re-armed".to_string()),
        E::Accepted(c) => (Level::Info, format!("{c}: done")),
        E::Refused { command, why } => (Level::Warning, format!("{command} refused: {why}")),
        E::Note { level, text } => (*level, text.clone()),
    }
}

/// Fields joined as `k=v k=v`, each value quoted if needed.
pub(crate) fn join_fields<K: AsRef<str>>(fields: &[(K, String)]) -> String {
    fields
        .iter()
        .map(|(k, v)| format!("{}={}", k.as_ref(), quote(v)))
        .collect::<Vec<_>>()
        .join(" ")
}

#[cfg(test)]
mod tests {
    use super::*;
    use brids_geom::Vec2;

    #[test]
    fn values_are_bare_tokens_or_quoted_strings() {
        assert_eq!(quote("beetle_hid"), "beetle_hid");
        assert_eq!(quote("12.5,3.0"), "12.5,3.0");
        assert_eq!(quote("beetle flipped"), "\"beetle flipped\"");
        assert_eq!(quote("say \"hi\""), r#""say \"hi\"""#);
        assert_eq!(quote(""), "\"\"");
        assert_eq!(quote("a=b"), "\"a=b\"");
    }

    #[test]
    fn stop_reasons_become_the_live_logs_fields() {
        let r = StopReason::StaleTracking {
            who: Tracked::Beetle,
            age_s: 0.351,
        };
        assert_eq!(
            join_fields(&stop_fields(&r)),
            "stop=stale_tracking who=beetle age_s=0.35"
        );
        let r = StopReason::OffPlatform {
            robot: 2,
            at: Vec2::new(-3.04, 50.0),
        };
        assert_eq!(
            join_fields(&stop_fields(&r)),
            "stop=off_platform robot=2 at_cm=-3.0,50.0"
        );
        assert_eq!(stop_text(&r), "robot2 off the platform at (-3.0, 50.0)");
        assert_eq!(
            join_fields(&stop_fields(&StopReason::Signal)),
            "stop=signal"
        );
    }
}
