//! Camera to command in the live world (issue 23 item 7; figures in docs/BENCHMARKS.md,
//! "Camera to command in the live world"): the fake lab's camera at 1280 × 960 (mild
//! pictures, two AprilTag robots and the markerless beetle, a saved background) served
//! as a frame stream, the rig's camera tracker at its live settings (`RigCamera`, on
//! its own thread), and the real `LiveWorld` loop running episodes against the fake
//! lab's robots (sercom on a pty, an e-puck2 over TCP), at time scale 1, once with the
//! period on its tick (`control_pace = "tick"`, 10 Hz) and once paced by the frames
//! (`"frames"`).
//!
//! Two pictures: the fake lab's own (`drawn`: each frame drawn from the lab's world as
//! it is, closed loop; its frame rate is what the drawing allows, 85 ms a frame on an
//! idle core of this machine), and `pre-drawn`: 30 mild frames of a synthetic
//! sequence drawn before the run and served by the fake camera in turn at its 30
//! frames/s, whatever the lab's world does (open loop: the robots seen do not follow
//! the commands; the path from frame to command is the same).
//!
//! Latency: from a frame's capture, the instant the fake camera has drawn it and its
//! bytes go into the stream (the stream's own stamp is the view's instant before the
//! drawing, which a real camera does not have), to each wheel command that acts on it:
//! the instant the robot's link thread takes the command (its driver's `set_speeds`),
//! for the newest frame the host had read from the tracker by then. "From the stamp"
//! starts at `Received::captured` instead, the host's read of the frame.
//!
//! ```text
//! cargo bench -p brids-vision --features apriltag --bench live_camera            # 40 s a pacing
//! cargo bench -p brids-vision --features apriltag --bench live_camera -- --secs 20 --picture pre-drawn
//! ```

#[path = "common/frames.rs"]
mod frames;

use brids_env::Environment;
use brids_geom::ActionSet;
use brids_live::LiveError;
use brids_live::driver::{Health, RobotDriver};
use brids_live::fake_lab::camera::{FakeCamera, FrameRenderer, View};
use brids_live::fake_lab::{FakeLab, FakeLabOptions};
use brids_live::frame_stream::GrayFrame;
use brids_live::pose_source::{PoseSource, Received, SourceStats};
use brids_live::rig::{Pace, Rig};
use brids_live::rig_open;
use brids_live::sercom::Battery;
use brids_live::world::{LiveParts, LiveWorld};
use brids_vision::{Conditions, FakeCameraSpec, RigCamera, Sequence, SequenceSpec, fake_camera};
use std::collections::HashMap;
use std::path::Path;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

/// A frame's key: its capture time on the camera's clock, µs.
fn key(t_s: f64) -> i64 {
    (t_s * 1e6).round() as i64
}

/// What the three taps saw.
#[derive(Default)]
struct Taps {
    /// Frame key → the instant the fake camera finished drawing it.
    drawn: HashMap<i64, Instant>,
    /// The newest frame the host has read: its key and `Received::captured`.
    newest: Option<(i64, Instant)>,
    /// Each wheel command: when its link took it, and the newest frame read then.
    commands: Vec<(Instant, (i64, Instant))>,
    /// Frames the host read.
    frames_read: u64,
}

type Shared = Arc<Mutex<Taps>>;

/// Pictures drawn before the run, served in turn whatever the view.
struct Replay {
    frames: Vec<GrayFrame>,
    next: usize,
}

impl FrameRenderer for Replay {
    fn render(&mut self, _: &View) -> Result<GrayFrame, String> {
        self.next += 1;
        Ok(self.frames[self.next % self.frames.len()].clone())
    }
}

/// 30 mild 1280 × 960 frames of a synthetic sequence (robots 1 and 2, the beetle),
/// its background saved at `background`: a fake camera serving them.
fn pre_drawn(background: &Path) -> FakeCamera {
    let spec = SequenceSpec::new(1280, 960, Conditions::MILD).unwrap();
    let px_to_cm = spec.camera.px_to_cm().unwrap().0;
    let mut seq = Sequence::new(spec, 42).unwrap();
    seq.background().unwrap().save(background).unwrap();
    let frames = frames::gray_frames(&mut seq, 30);
    FakeCamera {
        renderer: Box::new(Replay { frames, next: 0 }),
        px_to_cm,
        distortion: None,
        background: Some(background.to_path_buf()),
        decimate: 2.0,
        width_px: 1280,
        height_px: 960,
    }
}

/// The fake camera's renderer, noting when each frame is drawn.
struct Drawn(Box<dyn FrameRenderer>, Shared);

impl FrameRenderer for Drawn {
    fn render(&mut self, view: &View) -> Result<GrayFrame, String> {
        let frame = self.0.render(view)?;
        let now = Instant::now();
        self.1.lock().unwrap().drawn.insert(key(view.t_s), now);
        Ok(frame)
    }
}

/// The camera tracker, noting the newest frame the host read.
struct Read(Box<dyn PoseSource + Send>, Shared);

impl PoseSource for Read {
    fn poll(&mut self, wait: Duration) -> Result<Vec<Received>, LiveError> {
        let got = self.0.poll(wait)?;
        let mut taps = self.1.lock().unwrap();
        for r in &got {
            let k = key(r.pose.t_s);
            if taps.newest.is_none_or(|(n, _)| k > n) {
                taps.newest = Some((k, r.captured));
                taps.frames_read += 1;
            }
        }
        Ok(got)
    }
    fn stats(&self) -> &SourceStats {
        self.0.stats()
    }
    fn new_beetle(&mut self) {
        self.0.new_beetle();
    }
}

/// A robot's driver, noting each wheel command as its link thread takes it.
struct Commanded(Box<dyn RobotDriver + Send>, Shared);

impl RobotDriver for Commanded {
    fn set_speeds(&mut self, l: f64, r: f64) -> Result<(), LiveError> {
        let now = Instant::now();
        {
            let mut taps = self.1.lock().unwrap();
            if let Some(n) = taps.newest {
                taps.commands.push((now, n));
            }
        }
        self.0.set_speeds(l, r)
    }
    fn pump(&mut self, on: bool) -> Result<(), LiveError> {
        self.0.pump(on)
    }
    fn stop(&mut self) -> Result<(), LiveError> {
        self.0.stop()
    }
    fn version(&mut self) -> Result<String, LiveError> {
        self.0.version()
    }
    fn battery(&mut self) -> Result<Battery, LiveError> {
        self.0.battery()
    }
    fn health(&self) -> Health {
        self.0.health()
    }
    fn drop_input(&mut self) {
        self.0.drop_input();
    }
    fn resync(&mut self) -> Result<String, LiveError> {
        self.0.resync()
    }
    fn halt(&mut self) -> [Result<(), LiveError>; 2] {
        self.0.halt()
    }
    fn begin_halt(&mut self) {
        self.0.begin_halt();
    }
    fn reconnect(&mut self) -> Result<String, LiveError> {
        self.0.reconnect()
    }
}

/// One pacing's figures.
struct Run {
    acted_on_ms: Vec<f64>,
    from_stamp_ms: Vec<f64>,
    frames_drawn: usize,
    frames_read: u64,
    render_ms: (f64, f64),
    episodes: u32,
    aborts: Vec<String>,
    /// How long the lab ran, wall s (the last step runs to its end past `secs`).
    secs: f64,
}

/// The fake lab with its camera (`drawn`: its own pictures, else pre-drawn ones) on a
/// thread, a live world paced by `pace` on it, run for `secs` wall s of episodes.
fn run(pace: Pace, drawn: bool, secs: f64) -> Run {
    let dir = tempfile::tempdir().unwrap();
    let taps = Shared::default();
    let (mut lab, mut rig) = lab_with_camera(dir.path(), drawn, &taps);
    rig.file.control_pace = pace;
    // At or above the camera's 30 frames/s, so that the rate limiter lets a command
    // go for every frame (the frames' floor: 1.2 / 40 s = 30 ms).
    rig.file.safety.max_commands_per_s = 40.0;
    let stop = Arc::new(AtomicBool::new(false));
    let flag = stop.clone();
    let started = Instant::now();
    let lab_thread = std::thread::spawn(move || {
        lab.run(&flag, Some(Duration::from_secs_f64(secs + 60.0)))
            .unwrap();
        lab
    });
    let mut world = world_on(&rig, &taps);
    let (episodes, aborts) = episodes(&mut world, secs);
    drop(world);
    stop.store(true, Ordering::SeqCst);
    let lab = lab_thread.join().unwrap();
    let camera = lab.camera_stats().unwrap_or_default();
    let taps = taps.lock().unwrap();
    let (mut acted_on_ms, mut from_stamp_ms) = (Vec::new(), Vec::new());
    let ms = |d: Duration| d.as_secs_f64() * 1e3;
    for &(at, (k, stamp)) in &taps.commands {
        if let Some(&drawn) = taps.drawn.get(&k) {
            acted_on_ms.push(ms(at.saturating_duration_since(drawn)));
            from_stamp_ms.push(ms(at.saturating_duration_since(stamp)));
        }
    }
    Run {
        acted_on_ms,
        from_stamp_ms,
        frames_drawn: taps.drawn.len(),
        frames_read: taps.frames_read,
        render_ms: (camera.render_ms_median, camera.render_ms_p99),
        episodes,
        aborts,
        secs: started.elapsed().as_secs_f64(),
    }
}

/// The fake lab on configs/rig/fake-lab.toml at time scale 1 with its camera (its own
/// pictures when `drawn`, else pre-drawn ones), every frame's drawing noted in `taps`;
/// the rig it writes for the host (files in `dir`).
fn lab_with_camera(dir: &Path, drawn: bool, taps: &Shared) -> (FakeLab, Rig) {
    let configs = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../configs");
    let text = std::fs::read_to_string(configs.join("rig/fake-lab.toml"))
        .unwrap()
        .replace(
            "arena = \"../arena_v1.toml\"",
            &format!("arena = {:?}", configs.join("arena_v1.toml")),
        );
    let rig_path = dir.join("rig.toml");
    std::fs::write(&rig_path, text).unwrap();
    let background = dir.join("background.png");
    let cam = if drawn {
        let mut spec = FakeCameraSpec::overhead((120.0, 90.0), (1280, 960), Conditions::MILD, 7);
        spec.background = Some(&background);
        fake_camera(&spec).unwrap().0
    } else {
        pre_drawn(&background)
    };
    let cam = FakeCamera {
        renderer: Box::new(Drawn(cam.renderer, taps.clone())),
        ..cam
    };
    let options = FakeLabOptions {
        time_scale: Some(1.0),
        ..FakeLabOptions::default()
    };
    let lab = FakeLab::open_with_camera(&rig_path, options, Some(cam)).unwrap();
    let derived = dir.join("derived.toml");
    lab.write_rig(&derived).unwrap();
    (lab, Rig::from_file(&derived).unwrap())
}

/// A live world on `rig` as `brids live` opens it (the camera through `RigCamera`),
/// its tracker and drivers tapped.
fn world_on(rig: &Rig, taps: &Shared) -> LiveWorld {
    let source = rig_open::open_pose_source_with(rig, Some(&RigCamera)).unwrap();
    let drivers = rig_open::open_drivers(rig).unwrap();
    let parts = LiveParts {
        drivers: (drivers.into_iter())
            .map(|d| Box::new(Commanded(d, taps.clone())) as Box<dyn RobotDriver + Send>)
            .collect(),
        source: Box::new(Read(source, taps.clone())),
        placement: brids_live::placement::from_rig(&rig.file.table).unwrap(),
        console: None,
        log: None,
        interrupt: Arc::new(AtomicBool::new(false)),
        halt: brids_live::halt::HaltHandle::new(),
    };
    let params = brids_sim::SimParams::default();
    LiveWorld::new(rig, params, ActionSet::paper24(), 4, parts).unwrap()
}

/// Episodes (actions 0 and 12 of paper24, opposite sides of the beetle) until `secs`
/// have passed (the step under way then runs to its end); how many started, and how
/// each abort ended.
fn episodes(world: &mut LiveWorld, secs: f64) -> (u32, Vec<String>) {
    let end = Instant::now() + Duration::from_secs_f64(secs);
    let (mut started, mut aborts) = (0, Vec::new());
    let mut seed = 1;
    while Instant::now() < end {
        seed += 1;
        if let Err(e) = world.reset(seed, (seed % 4) as usize) {
            aborts.push(format!("reset: {e}"));
            continue;
        }
        started += 1;
        while Instant::now() < end {
            match world.step(&[0, 12]) {
                Ok(s) if s.status.is_running() => {}
                Ok(_) => break,
                Err(LiveError::Aborted(a)) => {
                    aborts.push(format!("{:?}", a.kind));
                    break;
                }
                Err(e) => panic!("the live world failed: {e}"),
            }
        }
    }
    (started, aborts)
}

fn quantile(v: &mut [f64], q: f64) -> f64 {
    v.sort_by(f64::total_cmp);
    let rank = (q * v.len() as f64).ceil() as usize;
    v[rank.clamp(1, v.len()) - 1]
}

fn main() {
    let mut secs = 40.0;
    let mut picture = String::from("both");
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        match a.as_str() {
            "--secs" => secs = args.next().and_then(|s| s.parse().ok()).expect("--secs S"),
            "--picture" => picture = args.next().expect("--picture drawn|pre-drawn|both"),
            "--bench" => {}
            other => panic!("unknown argument {other:?}"),
        }
    }
    println!(
        "| picture | control period | commands | acted on: median / p99 / max ms | from the stamp: median / p99 ms | frames drawn / read | fake camera's draw: median / p99 ms | episodes | aborts |"
    );
    println!("|---|---|---|---|---|---|---|---|---|");
    let runs = [
        ("pre-drawn", false, "frames", Pace::Frames),
        ("pre-drawn", false, "tick 10 Hz", Pace::Tick),
        ("drawn", true, "frames", Pace::Frames),
        ("drawn", true, "tick 10 Hz", Pace::Tick),
    ];
    let runs = runs
        .into_iter()
        .filter(|r| picture == "both" || picture == r.0);
    for (picture, drawn, name, pace) in runs {
        let mut r = run(pace, drawn, secs);
        assert!(!r.acted_on_ms.is_empty(), "{name}: no wheel command");
        let n = r.acted_on_ms.len();
        println!(
            "| {picture} | {name} | {n} | {:.1} / {:.1} / {:.1} | {:.1} / {:.1} | {} / {} ({:.1} frames/s) | {:.1} / {:.1} | {} | {} |",
            quantile(&mut r.acted_on_ms, 0.5),
            quantile(&mut r.acted_on_ms, 0.99),
            quantile(&mut r.acted_on_ms, 1.0),
            quantile(&mut r.from_stamp_ms, 0.5),
            quantile(&mut r.from_stamp_ms, 0.99),
            r.frames_drawn,
            r.frames_read,
            r.frames_drawn as f64 / r.secs,
            r.render_ms.0,
            r.render_ms.1,
            r.episodes,
            if r.aborts.is_empty() {
                "–".to_string()
            } else {
                r.aborts.join(", ")
            },
        );
    }
}
