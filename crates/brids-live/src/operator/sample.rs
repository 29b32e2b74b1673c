//! A fixed view with hand-placed robots on arena_v1's 120 × 90 cm, for the consoles'
//! tests (their golden files), the benchmark and anyone trying a console.

use super::view::*;
use crate::observe::Target;
use crate::safety::State;
use crate::sercom::Battery;
use crate::{Pose, Quality};
use brids_geom::Vec2;

fn seen(marker_id: u32, x_cm: f64, y_cm: f64, heading_deg: f64, age_s: f64) -> Seen {
    Seen {
        pose: Pose {
            t_s: 12.0,
            marker_id,
            x_cm,
            y_cm,
            heading_rad: heading_deg.to_radians(),
            quality: Quality::Good,
        },
        age_s,
        stale: false,
    }
}

/// Episode 3 of 30, iteration 7, spraying; robot 1 at (40, 20), robot 2 at (20, 40),
/// the beetle at (24, 20) heading 45°.
pub fn view() -> ConsoleView {
    ConsoleView {
        t_s: 12.5,
        experiment: "paper-b".into(),
        episode: EpisodeProgress { index: 3, of: 30 },
        beetle: 1,
        iteration: 7,
        max_iterations: Some(100),
        phase: Phase::Spray,
        arena_width_cm: 120.0,
        arena_height_cm: 90.0,
        robots: vec![
            RobotStatus {
                id: 1,
                pose: Some(seen(11, 40.0, 20.0, 0.0, 0.04)),
                learner: Some(LearnerStatus {
                    state: 16,
                    action: 5,
                    explored: Some(false),
                    q: Some(0.42),
                }),
                target: Some(Target {
                    point: Vec2::new(30.0, 30.0),
                    clamped: false,
                }),
                pumping: true,
                link: LinkStatus {
                    last_reply_age_s: Some(0.08),
                    failures_in_a_row: 0,
                    commands: 120,
                    acknowledged: 120,
                    battery: Some(Battery {
                        raw: 3802,
                        percent: Some(87),
                    }),
                },
            },
            RobotStatus {
                id: 2,
                pose: Some(seen(12, 20.0, 40.0, 90.0, 0.05)),
                learner: Some(LearnerStatus {
                    state: 16,
                    action: 11,
                    explored: Some(true),
                    q: None,
                }),
                target: Some(Target {
                    point: Vec2::new(18.0, 12.0),
                    clamped: true,
                }),
                pumping: true,
                link: LinkStatus {
                    last_reply_age_s: Some(0.31),
                    failures_in_a_row: 1,
                    commands: 118,
                    acknowledged: 117,
                    battery: None,
                },
            },
        ],
        beetle_pose: Some(seen(0, 24.0, 20.0, 45.0, 0.03)),
        subgoal: Some(Subgoal {
            field: 0,
            at_cm: Vec2::new(30.0, 67.5),
        }),
        last_reward: Some(0.25),
        epsilon: Some(0.1),
        alpha: Some(0.5),
        tracker: TrackerStatus {
            fps: 29.8,
            malformed: 2,
            dropped: 1,
            untrusted: 4,
            unknown_markers: 0,
            stale: false,
            last_error: None,
        },
        safety: State::Running,
    }
}

/// The fixture's episode start: episode 3 of 30 with beetle 1.
pub fn started() -> super::ConsoleEvent {
    super::ConsoleEvent::EpisodeStarted {
        episode: 3,
        of: 30,
        beetle: 1,
    }
}

#[cfg(test)]
/// Compares `text` with the golden file `src/operator/golden/NAME`;
/// `BRIDS_BLESS=1` rewrites it (after you have looked).
pub(crate) fn golden(name: &str, text: &str) {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("src/operator/golden")
        .join(name);
    if std::env::var_os("BRIDS_BLESS").is_some() {
        std::fs::create_dir_all(path.parent().unwrap()).unwrap();
        std::fs::write(&path, text).unwrap();
    }
    let want = std::fs::read_to_string(&path).expect("golden file (regenerate with BRIDS_BLESS=1)");
    assert!(
        want == text,
        "{} differs from the golden file (BRIDS_BLESS=1 rewrites it after you have looked):\n{text}",
        path.display()
    );
}
