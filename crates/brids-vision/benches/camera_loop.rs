//! The camera in the live loop (figures in docs/BENCHMARKS.md and docs/VISION.md):
//!
//! - `camera_to_pose_{640x480,1280x960}`: camera-to-pose latency, from the moment a
//!   frame's bytes start into a loopback TCP frame stream (brids-live's
//!   `frame_stream`) to its poses returned by `ThreadedCameraSource::poll` on this
//!   thread, as the host loop gets them: the socket, the frame's decoding, the whole
//!   tracker on the camera thread, the channel. Mild synthetic frames, two robots and
//!   a beetle, a saved background; one frame in flight at a time.
//! - `fake_camera_render_{640x480,1280x960}`: the fake lab's synthetic camera drawing
//!   one frame (`SynthRenderer`, mild conditions), which bounds its frame rate.
//! - After criterion, a pass of 300 frames per size prints the median and 99th
//!   percentile of the latency, wall clock.
//! - Then camera-to-command at 1280 × 960: frames sent at 30 fps into the stream, the
//!   host loop's control period (brids-live's `host_loop` bench's period: pose board,
//!   safety, travel, sercom bytes) run either on a tick (10 or 30 Hz, polling the
//!   source without waiting, as the live world does) or as each frame's poses come;
//!   from the moment a frame starts into the stream (its capture) to the moment the
//!   period that first reads its poses has its command bytes. Printed per tracker
//!   setting (the live one, [`TagSettings::live`], and the offline default) and pacing.

#[path = "common/frames.rs"]
mod frames;
#[path = "../../brids-live/benches/common/period.rs"]
mod period;

use brids_geom::{Pose, Vec2};
use brids_live::fake_lab::camera::View;
use brids_live::frame_stream::{self, GrayFrame, StreamFrame};
use brids_live::pose_source::PoseSource;
use brids_vision::{
    Background, Conditions, FakeCameraSpec, Sequence, SequenceSpec, StreamSource, TagSettings,
    ThreadedCameraSource, TrackerConfig, fake_camera,
};
use criterion::{Criterion, black_box, criterion_group, criterion_main};
use std::io::BufWriter;
use std::net::{TcpListener, TcpStream};
use std::time::{Duration, Instant};

/// A frame stream into a threaded camera source, and frames to send.
struct Rig {
    out: BufWriter<TcpStream>,
    source: ThreadedCameraSource,
    frames: Vec<GrayFrame>,
    sent: u64,
}

fn rig(w: u32, h: u32, tags: TagSettings) -> Rig {
    let spec = SequenceSpec::new(w, h, Conditions::MILD).unwrap();
    let mut cfg = TrackerConfig::new(
        spec.camera.px_to_cm().unwrap(),
        120.0,
        90.0,
        spec.robot_markers.clone(),
        0,
    );
    cfg.tags = tags;
    let mut seq = Sequence::new(spec, 42).unwrap();
    let bg = Background::from_image(&seq.background().unwrap());
    let frames = frames::gray_frames(&mut seq, 30);
    let listener = TcpListener::bind("127.0.0.1:0").unwrap();
    let addr = listener.local_addr().unwrap();
    let source =
        ThreadedCameraSource::spawn_with(move || StreamSource::connect(addr, false), cfg, Some(bg))
            .unwrap();
    let (stream, _) = listener.accept().unwrap();
    stream.set_nodelay(true).unwrap();
    Rig {
        out: BufWriter::with_capacity(1 << 16, stream),
        source,
        frames,
        sent: 0,
    }
}

impl Rig {
    /// Sends the next frame and waits for its poses: the latency.
    fn one(&mut self) -> Duration {
        let k = self.sent;
        self.sent += 1;
        let f = StreamFrame {
            t_s: k as f64 / 30.0,
            captured_unix_us: frame_stream::unix_us_now(),
            image: self.frames[k as usize % self.frames.len()].clone(),
        };
        let t0 = Instant::now();
        frame_stream::write_frame(&mut self.out, &f).unwrap();
        let deadline = t0 + Duration::from_secs(5);
        while self
            .source
            .poll(Duration::from_millis(100))
            .unwrap()
            .is_empty()
        {
            assert!(Instant::now() < deadline, "no poses for frame {k}");
        }
        t0.elapsed()
    }
}

fn bench(c: &mut Criterion) {
    for (w, h) in [(640, 480), (1280, 960)] {
        // Decimation 2 needs about 4.5 px per tag cell (1280 × 960 has 4.8).
        let tags = TagSettings {
            decimate: if w >= 1280 { 2.0 } else { 1.0 },
            ..TagSettings::default()
        };
        let mut r = rig(w, h, tags);
        // Let the tracker settle (first frames: the beetle's head decided).
        for _ in 0..5 {
            r.one();
        }
        c.bench_function(&format!("camera_to_pose_{w}x{h}"), |b| {
            b.iter_custom(|iters| (0..iters).map(|_| r.one()).sum())
        });
        let spec = FakeCameraSpec::overhead((120.0, 90.0), (w, h), Conditions::MILD, 1);
        let (mut cam, _) = fake_camera(&spec).unwrap();
        let view = View {
            t_s: 0.0,
            captured_unix_us: 0,
            robots: vec![
                (1, Pose::new(30.0, 20.0, 0.4)),
                (2, Pose::new(90.0, 65.0, -2.0)),
            ],
            beetle: Some(Pose::new(60.0, 45.0, 1.0)),
        };
        c.bench_function(&format!("fake_camera_render_{w}x{h}"), |b| {
            b.iter(|| black_box(cam.renderer.render(&view).unwrap()))
        });
        latency(&mut r, w, h);
    }
    camera_to_command();
}

/// Median and p99 of 300 frames' latency.
fn latency(r: &mut Rig, w: u32, h: u32) {
    let mut ms: Vec<f64> = (0..300).map(|_| r.one().as_secs_f64() * 1e3).collect();
    ms.sort_by(f64::total_cmp);
    let at = |q: f64| ms[((ms.len() - 1) as f64 * q).round() as usize];
    println!(
        "camera-to-pose latency {w}x{h}, 300 frames: median {:.1} ms, p99 {:.1} ms, max {:.1} ms",
        at(0.5),
        at(0.99),
        at(1.0)
    );
}

/// How the host loop meets the frames.
#[derive(Debug, Clone, Copy)]
enum Pacing {
    /// A control period every 1/Hz s, the source polled without waiting (the live
    /// world's `wait_tick`).
    Tick(f64),
    /// A control period as soon as a frame's poses come.
    AsTheyCome,
}

/// One run's figures, ms.
struct Run {
    /// Every frame: capture to the command of the first period that reads its poses.
    first_read: Vec<f64>,
    /// The newest frame a period reads: its capture to that period's command (the age
    /// of the poses a command acts on).
    acted_on: Vec<f64>,
    /// Every frame: `Received::captured` (the host's read of the frame, the capture
    /// stamp the pose board uses) to the first period's command.
    from_stamp: Vec<f64>,
    /// Periods run, and those the safety rules let drive.
    periods: usize,
    driving: usize,
}

/// Frames each run sends (and the first ones left out while the tracker settles).
const RUN_FRAMES: u64 = 910;
const SETTLE_FRAMES: u64 = 10;

/// Sends `RUN_FRAMES` at 30 fps into a threaded camera source tracking with `tags`,
/// and runs the host loop's period at `pacing`.
fn command_run(tags: TagSettings, pacing: Pacing) -> Run {
    use std::sync::mpsc;
    let Rig {
        mut out,
        mut source,
        frames,
        ..
    } = rig(1280, 960, tags);
    let (cap_tx, cap_rx) = mpsc::channel::<Instant>();
    let start = Instant::now() + Duration::from_millis(200);
    let sender = std::thread::spawn(move || {
        for k in 0..RUN_FRAMES {
            let due = start + Duration::from_secs_f64(k as f64 / 30.0);
            if let Some(d) = due.checked_duration_since(Instant::now()) {
                std::thread::sleep(d);
            }
            let f = StreamFrame {
                t_s: k as f64 / 30.0,
                captured_unix_us: frame_stream::unix_us_now(),
                image: frames[k as usize % frames.len()].clone(),
            };
            cap_tx.send(Instant::now()).unwrap();
            if frame_stream::write_frame(&mut out, &f).is_err() {
                break; // the source is gone (a run past its deadline)
            }
        }
    });
    let mut period = period::Period::new(
        [(20.0, 70.0), (45.0, 70.0)],
        [Vec2::new(30.0, 45.0), Vec2::new(60.0, 70.0)],
        start,
    );
    let mut captures: Vec<Instant> = Vec::new();
    let mut run = Run {
        first_read: Vec::new(),
        acted_on: Vec::new(),
        from_stamp: Vec::new(),
        periods: 0,
        driving: 0,
    };
    let mut bytes = Vec::with_capacity(64);
    let mut next_tick = start;
    let mut last_frame = None;
    let deadline = start + Duration::from_secs_f64(RUN_FRAMES as f64 / 30.0 + 10.0);
    while last_frame != Some(RUN_FRAMES - 1) && Instant::now() < deadline {
        let received = match pacing {
            Pacing::Tick(hz) => {
                if let Some(d) = next_tick.checked_duration_since(Instant::now()) {
                    std::thread::sleep(d);
                }
                // A tick a little slower than 1/hz: the host's and the camera's clocks
                // are not locked, and over a run the tick drifts through one frame period
                // of phase (1/900 slower: 33 ms over 900 frames), so the wait is
                // sampled over every phase rather than one.
                let tick = Duration::from_secs_f64(1.0 / hz * (1.0 + 1.0 / 900.0));
                next_tick = (next_tick + tick).max(Instant::now());
                source.poll(Duration::ZERO).unwrap()
            }
            Pacing::AsTheyCome => {
                let r = source.poll(Duration::from_millis(100)).unwrap();
                if r.is_empty() {
                    continue;
                }
                r
            }
        };
        run.driving += usize::from(period.run(&received, Instant::now(), &mut bytes));
        let sent = Instant::now();
        black_box(&bytes);
        run.periods += 1;
        captures.extend(cap_rx.try_iter());
        // This period's frames, each with its earliest capture stamp.
        let mut read: Vec<(u64, Instant)> = Vec::new();
        for r in &received {
            let k = (r.pose.t_s * 30.0).round() as u64;
            match read.iter_mut().find(|(j, _)| *j == k) {
                Some((_, c)) => *c = (*c).min(r.captured),
                None => read.push((k, r.captured)),
            }
        }
        read.sort_by_key(|&(k, _)| k);
        let ms = |d: Duration| d.as_secs_f64() * 1e3;
        for &(k, stamp) in &read {
            if k >= SETTLE_FRAMES {
                run.first_read.push(ms(sent - captures[k as usize]));
                run.from_stamp.push(ms(sent - stamp));
            }
        }
        if let Some(&(k, _)) = read.last() {
            if k >= SETTLE_FRAMES {
                run.acted_on.push(ms(sent - captures[k as usize]));
            }
            last_frame = Some(k);
        }
    }
    drop(source);
    sender.join().unwrap();
    run
}

/// Camera-to-command latency per tracker setting and pacing, side by side.
fn camera_to_command() {
    let live = TagSettings::live();
    let offline = TagSettings::default();
    let two = TagSettings { threads: 2, ..live };
    let runs = [
        ("live", live, Pacing::AsTheyCome),
        ("live, 2 threads", two, Pacing::AsTheyCome),
        ("live", live, Pacing::Tick(30.0)),
        ("live", live, Pacing::Tick(10.0)),
        ("offline default", offline, Pacing::AsTheyCome),
        ("offline default", offline, Pacing::Tick(10.0)),
    ];
    println!(
        "camera-to-command 1280x960, frames at 30 fps, {} frames a run (first {SETTLE_FRAMES} left out):",
        RUN_FRAMES
    );
    println!(
        "| tracker | control period | frames read | first read: median / p99 / max ms | acted on: n, median / p99 / max ms | from the capture stamp: median / p99 ms | periods (driving) |"
    );
    println!("|---|---|---|---|---|---|---|");
    for (name, tags, pacing) in runs {
        let mut r = command_run(tags, pacing);
        let at = |v: &mut Vec<f64>, q: f64| {
            v.sort_by(f64::total_cmp);
            v[((v.len() - 1) as f64 * q).round() as usize]
        };
        let pacing = match pacing {
            Pacing::Tick(hz) => format!("tick {hz} Hz"),
            Pacing::AsTheyCome => "as frames come".into(),
        };
        println!(
            "| {name} (decimate {}, blur {} px, {} thread(s)) | {pacing} | {} | {:.1} / {:.1} / {:.1} | {}, {:.1} / {:.1} / {:.1} | {:.1} / {:.1} | {} ({}) |",
            tags.decimate,
            tags.sigma,
            tags.threads,
            r.first_read.len(),
            at(&mut r.first_read, 0.5),
            at(&mut r.first_read, 0.99),
            at(&mut r.first_read, 1.0),
            r.acted_on.len(),
            at(&mut r.acted_on, 0.5),
            at(&mut r.acted_on, 0.99),
            at(&mut r.acted_on, 1.0),
            at(&mut r.from_stamp, 0.5),
            at(&mut r.from_stamp, 0.99),
            r.periods,
            r.driving,
        );
    }
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(30).measurement_time(Duration::from_secs(6));
    targets = bench
}
criterion_main!(benches);
