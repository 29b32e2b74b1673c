//! `brids camera synth`, `brids track` and `brids camera calibrate` end to end (the
//! `camera` feature: `cargo test --all-features`).
#![cfg(feature = "camera")]

use std::path::Path;
use std::process::{Command, Output};

fn brids(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_brids"))
        .args(args)
        .output()
        .unwrap()
}

fn text(o: &Output) -> String {
    format!(
        "{}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    )
}

#[test]
fn synth_then_track_writes_one_row_per_frame_and_object_and_annotated_frames() {
    let dir = tempfile::tempdir().unwrap();
    let d = |p: &str| dir.path().join(p).display().to_string();
    let o = brids(&[
        "camera",
        "synth",
        "--out",
        &d("syn"),
        "--frames",
        "6",
        "--seed",
        "3",
        "--width",
        "960",
    ]);
    assert!(o.status.success(), "{}", text(&o));
    let o = brids(&[
        "track",
        &d("syn/frames"),
        "--camera",
        &d("syn/camera.toml"),
        "--background",
        &d("syn/background.png"),
        "--out",
        &d("poses.csv"),
        "--show",
        &d("show"),
    ]);
    assert!(o.status.success(), "{}", text(&o));
    let poses = std::fs::read_to_string(dir.path().join("poses.csv")).unwrap();
    let lines: Vec<&str> = poses.lines().collect();
    assert_eq!(
        lines[0],
        "frame,t_s,object,marker_id,x_cm,y_cm,heading_rad,quality,measured,detail"
    );
    // Six frames × (two robots + the beetle).
    assert_eq!(lines.len(), 1 + 18);
    assert!(lines[1..].iter().all(|l| l.contains(",good,")), "{poses}");
    assert!(Path::new(&d("show/frame_00005.png")).is_file());
    // Against the truth: robot 1 in the last frame within 0.5 cm.
    let truth = std::fs::read_to_string(dir.path().join("syn/truth.csv")).unwrap();
    let pick = |csv: &str, prefix: &str| -> (f64, f64) {
        let l = csv.lines().find(|l| l.starts_with(prefix)).unwrap();
        let f: Vec<f64> = l
            .split(',')
            .skip(4)
            .take(2)
            .map(|v| v.parse().unwrap())
            .collect();
        (f[0], f[1])
    };
    let (a, b) = (
        pick(&poses, "5,0.1667,robot,1,"),
        pick(&truth, "5,0.1667,robot,1,"),
    );
    assert!((a.0 - b.0).hypot(a.1 - b.1) < 0.5, "{a:?} {b:?}");
}

/// A copy of the Wi-Fi example rig at `dir/rig/r.toml`, with its arena beside it as the
/// rig's relative path expects.
fn wifi_rig_in(dir: &Path) -> std::path::PathBuf {
    let configs = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../configs");
    std::fs::copy(configs.join("arena_v1.toml"), dir.join("arena_v1.toml")).unwrap();
    std::fs::create_dir(dir.join("rig")).unwrap();
    let rig = dir.join("rig/r.toml");
    std::fs::copy(configs.join("rig/epuck2-wifi.toml"), &rig).unwrap();
    rig
}

#[test]
fn calibrate_writes_the_corner_homography_into_a_rig_and_track_errors_are_clear() {
    let dir = tempfile::tempdir().unwrap();
    let rig = wifi_rig_in(dir.path());
    let rig_s = rig.display().to_string();
    let o = brids(&[
        "camera",
        "calibrate",
        "--rig",
        &rig_s,
        "--corners",
        "100,900;1300,900;1300,0;100,0",
    ]);
    assert!(o.status.success(), "{}", text(&o));
    assert!(text(&o).contains("rms residual 0.000 cm"), "{}", text(&o));
    let written = std::fs::read_to_string(&rig).unwrap();
    assert!(written.contains("homography = [[0.1"), "{written}");
    // Tracking a folder that does not exist: a usage-free runtime error naming it.
    let o = brids(&[
        "track",
        "/nonexistent/frames",
        "--rig",
        &rig_s,
        "--out",
        "/tmp/never.csv",
    ]);
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    assert!(text(&o).contains("/nonexistent/frames"), "{}", text(&o));
    // Neither --camera nor --rig: a usage error.
    let o = brids(&["track", "/nonexistent/frames", "--out", "/tmp/never.csv"]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
}

#[test]
fn track_publishes_json_lines_to_a_loopback_listener_and_refuses_a_remote_one() {
    let dir = tempfile::tempdir().unwrap();
    let d = |p: &str| dir.path().join(p).display().to_string();
    let o = brids(&[
        "camera",
        "synth",
        "--out",
        &d("syn"),
        "--frames",
        "3",
        "--seed",
        "2",
        "--width",
        "960",
    ]);
    assert!(o.status.success(), "{}", text(&o));
    let listener = std::net::UdpSocket::bind("127.0.0.1:0").unwrap();
    listener
        .set_read_timeout(Some(std::time::Duration::from_secs(5)))
        .unwrap();
    let to = listener.local_addr().unwrap().to_string();
    let (frames, camera, background, out) = (
        d("syn/frames"),
        d("syn/camera.toml"),
        d("syn/background.png"),
        d("poses.csv"),
    );
    let track = |extra: &[&str]| {
        let mut args = vec![
            "track",
            &frames,
            "--camera",
            &camera,
            "--background",
            &background,
            "--out",
            &out,
        ];
        args.extend_from_slice(extra);
        brids(&args)
    };
    let o = track(&["--publish", "json", "--to", &to]);
    assert!(o.status.success(), "{}", text(&o));
    // One datagram per frame, three poses each, as the CSV has them.
    let csv = std::fs::read_to_string(dir.path().join("poses.csv")).unwrap();
    let mut buf = vec![0u8; 65_536];
    for frame in 0..3 {
        let n = listener.recv(&mut buf).unwrap();
        let poses =
            brids_live::pose_json::decode_lines(std::str::from_utf8(&buf[..n]).unwrap()).unwrap();
        assert_eq!(poses.len(), 3);
        let row: Vec<&str> = csv.lines().nth(1 + 3 * frame).unwrap().split(',').collect();
        let x: f64 = row[4].parse().unwrap();
        // The CSV rounds to 4 decimals.
        assert!((poses[0].x_cm - x).abs() < 1e-3, "{} vs {x}", poses[0].x_cm);
        assert_eq!(poses[0].marker_id.to_string(), row[3]);
    }
    let o = track(&["--publish", "tuio", "--to", "192.0.2.1:3333"]);
    assert!(!o.status.success());
    assert!(text(&o).contains("--allow-remote"), "{}", text(&o));

    // JSON lines over TCP into the host's own listening source (a rig's `json_tcp`):
    // the tracker connects at its first frame; all three frames' poses arrive, in
    // order, with the CSV's robot positions.
    use brids_live::pose_source::PoseSource;
    let mut host = brids_live::pose_tcp::JsonTcpSource::bind(
        "127.0.0.1:0".parse().unwrap(),
        brids_live::Calibration::IDENTITY,
        false,
    )
    .unwrap();
    let to = host.local_addr().unwrap().to_string();
    let o = track(&["--publish", "json-tcp", "--to", &to]);
    assert!(o.status.success(), "{}", text(&o));
    assert!(
        text(&o).contains(&format!("published 3 of 3 frames to {to} (json-tcp)")),
        "{}",
        text(&o)
    );
    let mut got = Vec::new();
    let deadline = std::time::Instant::now() + std::time::Duration::from_secs(5);
    while got.len() < 9 && std::time::Instant::now() < deadline {
        let polled = host.poll(std::time::Duration::from_millis(100)).unwrap();
        got.extend(polled.into_iter().map(|r| r.pose));
    }
    assert_eq!(got.len(), 9, "{got:?}");
    for frame in 0..3 {
        let row: Vec<&str> = csv.lines().nth(1 + 3 * frame).unwrap().split(',').collect();
        let x: f64 = row[4].parse().unwrap();
        assert!(
            (got[3 * frame].x_cm - x).abs() < 1e-3,
            "{:?} vs {x}",
            got[3 * frame]
        );
    }
    // Nobody listening: the frames are dropped, the run still succeeds and says so.
    drop(host);
    let o = track(&["--publish", "json-tcp", "--to", &to]);
    assert!(o.status.success(), "{}", text(&o));
    assert!(text(&o).contains("published 0 of 3 frames"), "{}", text(&o));
}

/// No camera here: a missing device and a device that is not a camera are clear errors.
#[cfg(feature = "v4l2")]
#[test]
fn track_names_a_missing_camera_and_a_device_that_is_not_one() {
    let dir = tempfile::tempdir().unwrap();
    let d = |p: &str| dir.path().join(p).display().to_string();
    let o = brids(&["camera", "synth", "--out", &d("syn"), "--frames", "1"]);
    assert!(o.status.success(), "{}", text(&o));
    for (device, says) in [
        ("/dev/video-none-97", "no such device"),
        ("/dev/null", "not a V4L2 device"),
    ] {
        let o = brids(&[
            "track",
            device,
            "--camera",
            &d("syn/camera.toml"),
            "--out",
            &d("poses.csv"),
            "--frames",
            "3",
        ]);
        assert!(!o.status.success());
        let t = text(&o);
        assert!(t.contains(device) && t.contains(says), "{t}");
    }
}

#[test]
fn a_lens_is_synthesised_calibrated_from_a_grid_into_a_rig_and_a_video_is_tracked() {
    let dir = tempfile::tempdir().unwrap();
    let d = |p: &str| dir.path().join(p).display().to_string();
    let o = brids(&[
        "camera",
        "synth",
        "--out",
        &d("syn"),
        "--frames",
        "4",
        "--width",
        "960",
        "--distortion",
        "-0.12,0.01",
    ]);
    assert!(o.status.success(), "{}", text(&o));
    let camera = std::fs::read_to_string(dir.path().join("syn/camera.toml")).unwrap();
    assert!(
        camera.contains("k1 = -0.12") && camera.contains("radius_px = 600.0"),
        "{camera}"
    );
    let rig = wifi_rig_in(dir.path());
    let rig_s = rig.display().to_string();
    let o = brids(&[
        "camera",
        "calibrate",
        "--rig",
        &rig_s,
        "--grid",
        &d("syn/grid.csv"),
        "--frame",
        &d("syn/grid.png"),
        "--tag-cm",
        "4",
    ]);
    assert!(o.status.success(), "{}", text(&o));
    assert!(text(&o).contains("lens: k1 -0.1"), "{}", text(&o));
    let written = std::fs::read_to_string(&rig).unwrap();
    assert!(written.contains("distortion = { k1 = -0.1"), "{written}");
    // The corners alone fit no lens: the old distortion goes.
    let o = brids(&[
        "camera",
        "calibrate",
        "--rig",
        &rig_s,
        "--corners",
        "100,900;1300,900;1300,0;100,0",
    ]);
    assert!(o.status.success(), "{}", text(&o));
    assert!(
        !std::fs::read_to_string(&rig)
            .unwrap()
            .contains("distortion")
    );
    let o = brids(&[
        "camera",
        "synth",
        "--out",
        &d("x"),
        "--distortion",
        "-0.1,a",
    ]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    if Command::new("ffmpeg").arg("-version").output().is_err() {
        let ci = std::env::var_os("CI").is_some();
        assert!(
            !ci,
            "ffmpeg not installed, and CI needs it (apt-get install ffmpeg)"
        );
        eprintln!("video part skipped: ffmpeg not installed");
        return;
    }
    let status = Command::new("ffmpeg")
        .args(["-v", "error", "-nostdin", "-framerate", "10", "-i"])
        .arg(dir.path().join("syn/frames/frame_%05d.png"))
        .args(["-c:v", "ffv1", "-pix_fmt", "gray"])
        .arg(dir.path().join("clip.mkv"))
        .status()
        .unwrap();
    assert!(status.success());
    for source in [d("clip.mkv"), format!("video:{}", d("clip.mkv"))] {
        let o = brids(&[
            "track",
            &source,
            "--camera",
            &d("syn/camera.toml"),
            "--background",
            &d("syn/background.png"),
            "--out",
            &d("v.csv"),
            "--show",
            &d("vshow"),
        ]);
        assert!(o.status.success(), "{}", text(&o));
        let poses = std::fs::read_to_string(dir.path().join("v.csv")).unwrap();
        // Four frames × three objects; frame 3 at 3 / 10 s (the stream's rate).
        assert_eq!(poses.lines().count(), 1 + 12, "{poses}");
        assert!(
            poses.lines().last().unwrap().starts_with("3,0.3000,"),
            "{poses}"
        );
        // Annotated frames numbered: frame_00000.png … frame_00003.png.
        assert!(dir.path().join("vshow/frame_00003.png").is_file());
        assert_eq!(
            std::fs::read_dir(dir.path().join("vshow")).unwrap().count(),
            4
        );
    }
    let o = brids(&[
        "track",
        &d("none.mp4"),
        "--camera",
        &d("syn/camera.toml"),
        "--out",
        &d("n.csv"),
    ]);
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    assert!(
        text(&o).contains("none.mp4: no such video file"),
        "{}",
        text(&o)
    );
}

/// `brids camera detect` needs no calibration: on synthetic frames of two robots
/// (markers 1 and 2) every frame gives rows for both tags, in the library's pixels,
/// the header exactly as documented; JSON lines carry the same detections; detector
/// settings out of range are refused naming the field.
#[test]
fn detect_lists_every_tag_in_pixels_without_a_calibration() {
    let dir = tempfile::tempdir().unwrap();
    let d = |p: &str| dir.path().join(p).display().to_string();
    let o = brids(&[
        "camera",
        "synth",
        "--out",
        &d("syn"),
        "--frames",
        "3",
        "--seed",
        "5",
    ]);
    assert!(o.status.success(), "{}", text(&o));
    let o = brids(&[
        "camera",
        "detect",
        &d("syn/frames"),
        "--annotate",
        &d("ann"),
    ]);
    assert!(o.status.success(), "{}", text(&o));
    let csv = String::from_utf8(o.stdout.clone()).unwrap();
    let lines: Vec<&str> = csv.lines().collect();
    assert_eq!(
        lines[0],
        "frame,family,id,u_px,v_px,c0_u_px,c0_v_px,c1_u_px,c1_v_px,c2_u_px,c2_v_px,\
         c3_u_px,c3_v_px,margin,hamming"
    );
    let rows: Vec<Vec<&str>> = lines[1..].iter().map(|l| l.split(',').collect()).collect();
    for f in ["frame_00000.png", "frame_00001.png", "frame_00002.png"] {
        let ids: Vec<&str> = rows.iter().filter(|r| r[0] == f).map(|r| r[2]).collect();
        assert_eq!(ids, ["1", "2"], "{f}: {csv}");
    }
    for r in &rows {
        assert_eq!(r.len(), 15);
        assert_eq!(r[1], "tag36h11");
        // The centre lies inside the corners' box.
        let v: Vec<f64> = r[3..13].iter().map(|x| x.parse().unwrap()).collect();
        let us = [v[2], v[4], v[6], v[8]];
        assert!(us.iter().cloned().fold(f64::MAX, f64::min) < v[0]);
        assert!(us.iter().cloned().fold(f64::MIN, f64::max) > v[0]);
    }
    assert!(
        text(&o).contains("6 detections in 3 frames"),
        "{}",
        text(&o)
    );
    assert!(dir.path().join("ann/frame_00002.png").is_file());
    let o = brids(&[
        "camera",
        "detect",
        &d("syn/frames"),
        "--format",
        "json",
        "--out",
        &d("d.jsonl"),
    ]);
    assert!(o.status.success(), "{}", text(&o));
    let json = std::fs::read_to_string(dir.path().join("d.jsonl")).unwrap();
    assert_eq!(json.lines().count(), 6);
    assert!(
        json.lines()
            .all(|l| l.starts_with("{\"frame\":\"frame_0000")),
        "{json}"
    );
    let o = brids(&["camera", "detect", &d("syn/frames"), "--max-hamming", "4"]);
    assert!(!o.status.success());
    assert!(text(&o).contains("bits_corrected"), "{}", text(&o));
}
