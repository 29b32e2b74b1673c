//! The motion check through the fake lab's real protocols (sercom on a pty, e-puck2
//! packets over TCP, TUIO over UDP): a rig that works passes with figures close to the
//! commanded, and each way a rig cannot work is refused naming what to fix.

use super::*;
use brids_live::LiveError;
use brids_live::fake_lab::lab::{MotorFault, MotorFaultKind};
use brids_live::fake_lab::tracker::TurnedMarker;
use brids_live::motion_check::{MotionReport, STRAIGHT_CM};

/// What the host's rig gets wrong.
#[derive(Clone, Copy, PartialEq)]
enum HostRig {
    Right,
    /// `flip_y` the other way from the tracker's.
    Mirrored,
    /// Robots 1 and 2's `marker_id` exchanged.
    MarkersSwapped,
}

/// Runs the motion check of a live world over a fake lab with `options` (at 10×,
/// with its default wheel noise), the host's rig spoilt as `host`; the check's result
/// and the live log's records.
fn motion_check(
    options: FakeLabOptions,
    host: HostRig,
) -> (Result<MotionReport, LiveError>, Vec<serde_json::Value>) {
    let options = FakeLabOptions {
        time_scale: Some(10.0),
        ..options
    };
    let mut lab = Running::start("tuio_udp", TUIO_CAL, options);
    let mut rig = lab.rig.clone();
    match host {
        HostRig::Right => {}
        HostRig::Mirrored => {
            // The source decodes with the rig's calibration: reopen it mirrored.
            lab.source = None;
            rig.file.tracker.calibration.flip_y = !rig.file.tracker.calibration.flip_y;
            lab.source = Some(rig_open::open_pose_source(&rig).unwrap());
        }
        HostRig::MarkersSwapped => {
            let (a, b) = (rig.file.robot[0].marker_id, rig.file.robot[1].marker_id);
            rig.file.robot[0].marker_id = b;
            rig.file.robot[1].marker_id = a;
        }
    }
    lab.rig = rig;
    let log = SharedLog::default();
    let host = Host {
        console: None,
        log: Some(log.live_log()),
        interrupt: Arc::new(AtomicBool::new(false)),
    };
    let mut world = live_world_unreset(&mut lab, host, SimParams::default());
    let result = world.check_motion();
    drop(world);
    let _ = lab.finish();
    (result, log.records())
}

/// A fake lab whose robot `robot` has faulty motors.
fn motors(robot: usize, kind: MotorFaultKind) -> FakeLabOptions {
    FakeLabOptions {
        motor_fault: Some(MotorFault { robot, kind }),
        ..FakeLabOptions::default()
    }
}

fn findings(result: Result<MotionReport, LiveError>) -> String {
    match result {
        Err(LiveError::MotionCheck { findings }) => findings.join("\n"),
        other => panic!("not refused by the motion check: {other:?}"),
    }
}

#[test]
fn a_rig_that_works_passes_the_motion_check_with_its_figures_logged() {
    let (result, records) = motion_check(FakeLabOptions::default(), HostRig::Right);
    let report = result.unwrap();
    for m in &report.robots {
        // 5 cm commanded at 4 cm/s; the wheels' noise and the stop's reply time make
        // it a little more or less; 30° commanded.
        assert!(
            (m.moved_cm - STRAIGHT_CM).abs() < 1.5,
            "robot {}: {} cm",
            m.robot,
            m.moved_cm
        );
        assert!(m.off_heading_deg.abs() < 15.0, "{m:?}");
        assert!((m.turned_deg - 30.0).abs() < 10.0, "{m:?}");
    }
    let check: Vec<_> = records
        .iter()
        .filter(|r| r["kind"] == "motion_check")
        .collect();
    assert_eq!(check.len(), 1);
    assert_eq!(check[0]["findings"].as_array().unwrap().len(), 0);
    assert_eq!(check[0]["robots"].as_array().unwrap().len(), 2);
    // Every robot's last command is a stop.
    for k in 0..2 {
        let last = records
            .iter()
            .rev()
            .find(|r| r["kind"] == "command" && r["robot"] == k)
            .unwrap();
        assert_eq!(last["command"], "stop", "robot {k}");
    }
}

#[test]
fn a_mirrored_tracker_frame_is_refused_naming_flip_y() {
    let (result, _) = motion_check(FakeLabOptions::default(), HostRig::Mirrored);
    let text = findings(result);
    assert!(text.contains("robot 1 turned"), "{text}");
    assert!(text.contains("robot 2 turned"), "{text}");
    assert!(text.contains("tracker.calibration.flip_y"), "{text}");
}

#[test]
fn swapped_wheels_on_one_robot_are_refused_naming_that_robot() {
    let text = findings(motion_check(motors(1, MotorFaultKind::Swapped), HostRig::Right).0);
    assert!(text.contains("robot 2 turned"), "{text}");
    assert!(text.contains("wheels are swapped"), "{text}");
    assert!(!text.contains("robot 1"), "{text}");
}

#[test]
fn swapped_marker_ids_are_refused_naming_both_robots() {
    let text = findings(motion_check(FakeLabOptions::default(), HostRig::MarkersSwapped).0);
    assert!(text.contains("`marker_id` of robots 1 and 2"), "{text}");
    assert!(text.contains("`marker_id` of robots 2 and 1"), "{text}");
}

#[test]
fn a_robot_that_does_not_move_or_a_turned_marker_is_refused() {
    let text = findings(motion_check(motors(0, MotorFaultKind::Dead), HostRig::Right).0);
    assert!(text.contains("robot 1 did not move"), "{text}");
    assert!(!text.contains("robot 2"), "{text}");

    let mut turned = FakeLabOptions::default();
    turned.tracker.turned_marker = Some(TurnedMarker {
        robot: 1,
        by_rad: std::f64::consts::FRAC_PI_2,
    });
    // The tracker sees robot 2 facing 90° counter-clockwise of its forward, so it
    // moves 90° clockwise (−90°) of its tracked heading.
    let text = findings(motion_check(turned, HostRig::Right).0);
    let off: f64 = text
        .strip_prefix("robot 2 moved ")
        .and_then(|t| t.split_once("° off its tracked heading"))
        .map(|(deg, _)| deg.parse().unwrap())
        .unwrap_or_else(|| panic!("{text}"));
    // The wheels' noise turns the leg by a degree or two.
    assert!((off + 90.0).abs() < 10.0, "{text}");
}

#[test]
fn a_robot_that_does_not_move_while_driven_is_stopped_and_reported() {
    // Robot 1's motors are dead from the start (no motion check here: the world is
    // reset straight away), at 20 × so that the 5 s rule takes a quarter second.
    let options = FakeLabOptions {
        time_scale: Some(20.0),
        ..motors(0, MotorFaultKind::Dead)
    };
    let mut lab = Running::start("tuio_udp", TUIO_CAL, options);
    let log = SharedLog::default();
    let host = Host {
        console: None,
        log: Some(log.live_log()),
        interrupt: Arc::new(AtomicBool::new(false)),
    };
    let mut world = live_world_with(&mut lab, host, SimParams::default());
    // The iteration goes on (robot 2 travels, aims and sprays): no abort.
    let step = world.step(&[0, 12]).unwrap();
    drop(world);
    let _ = lab.finish();
    let records = log.records();
    let stuck: Vec<_> = records.iter().filter(|r| r["kind"] == "stuck").collect();
    assert_eq!(stuck.len(), 1, "{stuck:?}");
    assert_eq!(stuck[0]["robot"], 0);
    let driven_s = stuck[0]["driven_s"].as_f64().unwrap();
    assert!((5.0..6.0).contains(&driven_s), "{driven_s}");
    assert!(stuck[0]["moved_cm"].as_f64().unwrap() < 1.0);
    // After it was reported, robot 1 was sent a stop and no wheel speeds in travel.
    let t = stuck[0]["t_s"].as_f64().unwrap();
    let after: Vec<_> = (records.iter())
        .filter(|r| r["kind"] == "command" && r["robot"] == 0)
        .filter(|r| r["t_s"].as_f64().unwrap() >= t)
        .collect();
    assert_eq!(
        after.first().map(|r| &r["command"]),
        Some(&"stop".into()),
        "{after:?}"
    );
    assert_eq!(step.observation.iteration, 1);
}
