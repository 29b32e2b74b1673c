//! The rig file: the shipped examples load, and bad files list every problem.

use brids_live::LiveError;
use brids_live::pump::PumpCommand;
use brids_live::rig::{DriverKind, Rig, TrackerKind};
use std::path::{Path, PathBuf};

fn rig_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../configs/rig")
}

#[test]
fn the_bluetooth_example_loads() {
    let rig = Rig::from_file(&rig_dir().join("epuck1-bluetooth.toml")).unwrap();
    assert_eq!(rig.file.robot.len(), 2);
    assert_eq!(rig.file.robot[1].port.as_deref(), Some("/dev/rfcomm1"));
    assert_eq!(rig.file.robot[1].baud, 115_200);
    assert_eq!(rig.file.tracker.source, TrackerKind::TuioUdp);
    assert_eq!(rig.file.pump, PumpCommand::default());
    assert_eq!(rig.tracker_listen.port(), 3333);
    assert_eq!(rig.arena.width_cm(), 120.0);
}

#[test]
fn the_wifi_example_loads() {
    let rig = Rig::from_file(&rig_dir().join("epuck2-wifi.toml")).unwrap();
    assert_eq!(rig.file.robot[0].driver, DriverKind::Epuck2Wifi);
    assert_eq!(rig.file.pump, PumpCommand::Led { led: 8 });
    assert!(!rig.file.tracker.calibration.flip_y);
}

fn problems(text: &str) -> Vec<String> {
    match Rig::from_str(text, "bad.toml", &rig_dir()) {
        Err(LiveError::InvalidRig { origin, problems }) => {
            assert_eq!(origin, "bad.toml");
            problems
        }
        other => panic!("expected an invalid rig, got {other:?}"),
    }
}

const BAD: &str = r#"
arena = "../no-such-arena.toml"
control_rate_hz = 0.0
[[robot]]
id = 1
driver = "sercom"
marker_id = 0
wheels = { left_gain = 3.0, right_gain = 1.0 }
[[robot]]
id = 1
driver = "epuck2_wifi"
address = "robot.local"
marker_id = 5
[beetle]
marker_id = 0
[tracker]
source = "json_udp"
listen = "0.0.0.0:5005"
calibration = { scale_x = 0.0, scale_y = 1.0 }
[pump]
form = "led"
led = 12
[timeouts]
reply_ms = 500
link_silent_ms = 100
tracking_stale_ms = 0
open_attempts = 0
[safety]
max_speed_steps_s = 5000
min_beetle_distance_cm = -1.0
max_commands_per_s = 5.0
"#;

#[test]
fn every_problem_is_listed_naming_its_field() {
    let p = problems(BAD);
    let expected = [
        "control_rate_hz = 0",
        "robot[0]: driver \"sercom\" needs a port",
        "robot[0].marker_id = 0: is the beetle's marker",
        "robot[0].wheels.left_gain = 3",
        "robot[1].id = 1: used by an earlier robot",
        "robot[1].address = \"robot.local\"",
        "tracker.listen = \"0.0.0.0:5005\": not a loopback address",
        "tracker.calibration.scale_x = 0",
        "pump.led = 12",
        "pump: robot[1] uses Wi-Fi, and LED 12 cannot be switched",
        "timeouts.tracking_stale_ms = 0",
        "timeouts.open_attempts = 0: must be 1 to 10",
        "timeouts.link_silent_ms = 100: must be at least timeouts.reply_ms (500)",
        "safety.max_speed_steps_s = 5000",
        "safety.min_beetle_distance_cm = -1",
        "arena = \"../no-such-arena.toml\"",
    ];
    for needle in expected {
        assert!(
            p.iter().any(|l| l.starts_with(needle)),
            "missing {needle:?} in {p:#?}"
        );
    }
    // max_commands_per_s = 5 against control_rate_hz = 0 is fine; nothing else is reported.
    assert_eq!(p.len(), expected.len(), "{p:#?}");
}

#[test]
fn unknown_fields_and_missing_tables_are_parse_errors_naming_them() {
    let good = std::fs::read_to_string(rig_dir().join("epuck2-wifi.toml")).unwrap();
    let typo = good.replace("control_rate_hz", "control_rate");
    let err = Rig::from_str(&typo, "typo.toml", &rig_dir())
        .unwrap_err()
        .to_string();
    assert!(
        err.starts_with("typo.toml:") && err.contains("control_rate"),
        "{err}"
    );
    let no_safety = good.split("[safety]").next().unwrap();
    let err = Rig::from_str(no_safety, "short.toml", &rig_dir())
        .unwrap_err()
        .to_string();
    assert!(err.contains("missing field `safety`"), "{err}");
    let missing = Rig::from_file(Path::new("/no/such/rig.toml"))
        .unwrap_err()
        .to_string();
    assert!(
        missing.starts_with("cannot read /no/such/rig.toml"),
        "{missing}"
    );
}

#[test]
fn safety_limits_come_from_the_rig_in_seconds() {
    let rig = Rig::from_file(&rig_dir().join("epuck1-bluetooth.toml")).unwrap();
    let l = brids_live::safety::Limits::from_rig(&rig);
    // tracking_stale_ms = 300, link_silent_ms = 400; platform 120 x 90 cm.
    assert_eq!((l.tracking_stale_s, l.link_silent_s), (0.3, 0.4));
    assert_eq!((l.platform_width_cm, l.platform_height_cm), (120.0, 90.0));
    assert_eq!((l.min_beetle_distance_cm, l.platform_margin_cm), (8.0, 2.0));
}

#[test]
fn a_wifi_robot_needs_an_led_pump() {
    let good = std::fs::read_to_string(rig_dir().join("epuck2-wifi.toml")).unwrap();
    let i2c = good.replace(
        "form = \"led\"\nled = 8",
        "form = \"i2c_write\"\naddress = 160\nregister = 0\non_value = 1\noff_value = 0",
    );
    assert_ne!(i2c, good);
    let p = problems(&i2c);
    assert_eq!(p.len(), 1, "{p:?}");
    assert!(p[0].starts_with("pump: robot[0] uses Wi-Fi"), "{p:?}");
}

#[test]
fn time_scale_and_the_table_hand_default_to_a_real_table_and_are_checked() {
    use brids_live::rig::TableHand;
    let text = std::fs::read_to_string(rig_dir().join("epuck1-bluetooth.toml")).unwrap();
    let rig = Rig::from_str(&text, "ok.toml", &rig_dir()).unwrap();
    assert_eq!(rig.file.time_scale, 1.0);
    assert_eq!(rig.file.table, TableHand::Person);
    // Prepending keeps both keys at the top level, before the first table.
    let fake = format!(
        "time_scale = 8.0\ntable = {{ hand = \"fake_lab\", control = \"127.0.0.1:7001\" }}\n{text}"
    );
    let rig = Rig::from_str(&fake, "fake.toml", &rig_dir()).unwrap();
    assert_eq!(rig.file.time_scale, 8.0);
    assert_eq!(
        rig.file.table,
        TableHand::FakeLab {
            control: "127.0.0.1:7001".into()
        }
    );
    let bad = format!(
        "time_scale = 0.0\ntable = {{ hand = \"fake_lab\", control = \"10.0.0.2:7001\" }}\n{text}"
    );
    let p = problems(&bad);
    assert!(
        p.iter()
            .any(|m| m.starts_with("time_scale = 0: must be above 0")),
        "{p:?}"
    );
    assert!(
        p.iter().any(|m| m.starts_with(
            "table.control = \"10.0.0.2:7001\": the fake lab's control socket must be on loopback"
        )),
        "{p:?}"
    );
}

#[test]
fn the_camera_example_loads_with_its_table_parsed() {
    use brids_live::rig_camera::CameraFrames;
    let rig = Rig::from_file(&rig_dir().join("camera-usb.toml")).unwrap();
    assert_eq!(rig.file.tracker.source, TrackerKind::Camera);
    let c = rig.camera.as_ref().unwrap();
    assert_eq!(c.frames, CameraFrames::Device("/dev/video0".into()));
    assert_eq!((c.config.width_px, c.config.height_px), (1280, 960));
    assert_eq!(c.background, None);
    // Pixel (64, 912) is the platform's (0, 0) corner: 0.1041667 × 64 − 6.6667 = 0 and
    // −0.1041667 × 912 + 95 = 0.
    let h = rig.file.tracker.calibration.homography.unwrap();
    assert!((h[0][0] * 64.0 + h[0][2]).abs() < 1e-9);
    assert!((h[1][1] * 912.0 + h[1][2]).abs() < 1e-9);
    // A sequence is made absolute against the rig's folder.
    let text = std::fs::read_to_string(rig_dir().join("camera-usb.toml")).unwrap();
    let seq = text.replace("frames = \"/dev/video0\"", "frames = \"rec/*.png\"");
    let rig = Rig::from_str(&seq, "seq.toml", &rig_dir()).unwrap();
    let want = rig_dir().join("rec/*.png").display().to_string();
    assert_eq!(rig.camera.unwrap().frames, CameraFrames::Sequence(want));
}

#[test]
fn a_camera_rig_lists_every_problem_with_its_camera_fields() {
    let text = std::fs::read_to_string(rig_dir().join("camera-usb.toml")).unwrap();
    let bad = text
        .replace("source = \"camera\"", "source = \"camera\"\nlisten = \"127.0.0.1:3333\"")
        .replace(", homography = [[0.10416666666666667, 0.0, -6.666666666666667], [0.0, -0.10416666666666667, 95.0], [0.0, 0.0, 1.0]]", "")
        .replace("frames = \"/dev/video0\"", "frames = \"tcp://192.168.1.9:5000\"")
        .replace("fps = 30.0", "fps = -1.0")
        .replace("# background = \"empty-platform.png\"", "background = \"missing.png\"");
    let p = problems(&bad);
    let expected = [
        "tracker.listen = \"127.0.0.1:3333\": not used by source = \"camera\"",
        "tracker.calibration.homography: source = \"camera\" needs the pixel → cm homography",
        "tracker.camera.frames = \"tcp://192.168.1.9:5000\": not a loopback address",
        "tracker.camera.fps = -1: must be above 0",
        "tracker.camera.background = \"missing.png\": no such file",
    ];
    for needle in expected {
        assert!(
            p.iter().any(|l| l.starts_with(needle)),
            "missing {needle:?} in {p:#?}"
        );
    }
    assert_eq!(p.len(), expected.len(), "{p:#?}");
    // A camera without its table, and a table on another tracker.
    let no_table = text.split("[tracker.camera]").next().unwrap().to_string()
        + &text[text.find("[pump]").unwrap()..];
    let p = problems(&no_table);
    assert_eq!(p.len(), 1, "{p:?}");
    assert!(p[0].starts_with("tracker.camera: source = \"camera\" needs a [tracker.camera] table"));
    let tuio = text.replace(
        "source = \"camera\"",
        "source = \"tuio_udp\"\nlisten = \"127.0.0.1:3333\"",
    );
    let p = problems(&tuio);
    assert_eq!(p, ["tracker.camera: only for source = \"camera\""], "{p:?}");
    // Other trackers still need `listen`.
    let wifi = std::fs::read_to_string(rig_dir().join("epuck2-wifi.toml")).unwrap();
    let p = problems(&wifi.replace("listen = \"127.0.0.1:5005\"", ""));
    assert_eq!(p, ["tracker.listen = \"\": not ip:port"], "{p:?}");
}
