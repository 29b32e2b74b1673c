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

use brids_geom::Pose;
use brids_live::fake_lab::camera::View;
use brids_live::frame_stream::{self, GrayFrame, StreamFrame};
use brids_live::pose_source::PoseSource;
use brids_vision::{
    Background, Conditions, FakeCameraSpec, Sequence, SequenceSpec, StreamSource,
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

fn rig(w: u32, h: u32) -> Rig {
    let spec = SequenceSpec::new(w, h, Conditions::MILD).unwrap();
    let mut cfg = TrackerConfig::new(
        spec.camera.px_to_cm().unwrap(),
        120.0,
        90.0,
        spec.robot_markers.clone(),
        0,
    );
    // Decimation 2 needs about 4.5 px per tag cell (1280 × 960 has 4.8).
    cfg.tags.decimate = if w >= 1280 { 2.0 } else { 1.0 };
    let mut seq = Sequence::new(spec, 42).unwrap();
    let bg = Background::from_image(&seq.background().unwrap());
    let frames = (0..30)
        .map(|_| {
            let img = seq.next_frame().unwrap().0;
            GrayFrame {
                width_px: img.width(),
                height_px: img.height(),
                pixels: img.into_raw(),
            }
        })
        .collect();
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
        let mut r = rig(w, h);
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

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(30).measurement_time(Duration::from_secs(6));
    targets = bench
}
criterion_main!(benches);
