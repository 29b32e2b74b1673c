//! The fake lab's camera (`brids fake-lab --camera`): what its tracker sees, drawn as
//! frames by a [`FrameRenderer`] the binary supplies (brids-vision's synthetic camera,
//! under the `camera` feature: brids-live cannot depend on it), served over loopback
//! TCP in the [`crate::frame_stream`] format to the host, which tracks them in process.
//!
//! Rendering runs on a thread of its own so that the lab keeps answering its robots
//! while a frame is drawn. The thread draws the newest view only: a view offered while
//! it is still drawing replaces the one waiting (counted as skipped), so a slow renderer
//! lowers the frame rate, never adds a queue's delay.

use crate::LiveError;
use crate::frame_stream::{self, GrayFrame, StreamFrame};
use brids_geom::Pose;
use std::io::{BufWriter, ErrorKind};
use std::net::{SocketAddr, TcpListener, TcpStream};
use std::path::PathBuf;
use std::sync::{Arc, Condvar, Mutex};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

/// How long one frame's write may block before the host counts as gone.
const WRITE_TIMEOUT: Duration = Duration::from_secs(2);
/// How often the idle thread looks for a host connecting.
const IDLE: Duration = Duration::from_millis(50);
/// Render times kept for the summary's median and 99th percentile.
const TIMES_KEPT: usize = 100_000;

/// What the camera sees at one instant, arena cm and radians.
#[derive(Debug, Clone, PartialEq)]
pub struct View {
    /// Capture time, experiment s (the frame's `t_s`).
    pub t_s: f64,
    /// Wall time of the capture, µs since the Unix epoch.
    pub captured_unix_us: u64,
    /// Each robot seen: its marker id and pose (rig order; a robot the fake tracker
    /// misses is left out).
    pub robots: Vec<(u32, Pose)>,
    /// The beetle, if placed.
    pub beetle: Option<Pose>,
}

/// Draws views as frames (brids-vision's synthetic camera, in the binary).
pub trait FrameRenderer: Send {
    /// One frame of `view`; an error is counted and the frame skipped.
    fn render(&mut self, view: &View) -> Result<GrayFrame, String>;
}

/// A renderer and what the written rig must say about its frames.
pub struct FakeCamera {
    /// Draws the frames.
    pub renderer: Box<dyn FrameRenderer>,
    /// Pixel → arena cm, row-major (the rig's `tracker.calibration.homography`): of
    /// undistorted pixels when `distortion` is given. The binary writes what it
    /// calibrated from a frame of its own camera, not the renderer's truth.
    pub px_to_cm: [[f64; 3]; 3],
    /// The lens the homography was fitted through (the rig's
    /// `tracker.calibration.distortion`); `None`: pixels are mapped as they are.
    pub distortion: Option<crate::LensDistortion>,
    /// The empty platform as an image file, absolute (the rig's
    /// `tracker.camera.background`), if the binary wrote one.
    pub background: Option<PathBuf>,
    /// The tracker's quad decimation for these frames (`tracker.camera.decimate`).
    pub decimate: f32,
    /// Frame width, pixels (recorded in the rig).
    pub width_px: u32,
    /// Frame height, pixels.
    pub height_px: u32,
}

/// What the camera did.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct CameraStats {
    /// Frames drawn.
    pub rendered: u64,
    /// Frames sent whole to the host.
    pub sent: u64,
    /// Views replaced by a newer one before they were drawn.
    pub skipped: u64,
    /// Views not drawn because no host was connected, or frames whose write failed.
    pub unsent: u64,
    /// Views the renderer failed on.
    pub errors: u64,
    /// Median time to draw one frame, ms (0 before the first).
    pub render_ms_median: f64,
    /// 99th percentile of the time to draw one frame, ms.
    pub render_ms_p99: f64,
}

#[derive(Default)]
struct Shared {
    waiting: Option<View>,
    closed: bool,
    stats: CameraStats,
    render_ms: Vec<f64>,
    last_error: Option<String>,
}

type Slot = Arc<(Mutex<Shared>, Condvar)>;

/// The camera's server: a loopback listener and the drawing thread.
pub struct CameraOut {
    slot: Slot,
    addr: SocketAddr,
    thread: Option<JoinHandle<()>>,
}

impl CameraOut {
    /// Listens on a free loopback port and starts the drawing thread.
    pub fn start(renderer: Box<dyn FrameRenderer>) -> Result<Self, LiveError> {
        let what = "the fake camera's frame stream";
        let listener = TcpListener::bind("127.0.0.1:0").map_err(|e| LiveError::io(what, e))?;
        let addr = listener.local_addr().map_err(|e| LiveError::io(what, e))?;
        listener
            .set_nonblocking(true)
            .map_err(|e| LiveError::io(what, e))?;
        let slot: Slot = Arc::default();
        let s = slot.clone();
        let thread = std::thread::Builder::new()
            .name("brids-fake-camera".into())
            .spawn(move || draw_loop(listener, renderer, &s))
            .map_err(|e| LiveError::io("the fake camera's thread", e))?;
        Ok(Self {
            slot,
            addr,
            thread: Some(thread),
        })
    }

    /// Where the host connects.
    pub fn addr(&self) -> SocketAddr {
        self.addr
    }

    /// Hands the thread the newest view (replacing one not yet drawn).
    pub fn offer(&self, view: View) {
        let (lock, cv) = &*self.slot;
        if let Ok(mut s) = lock.lock() {
            if s.waiting.replace(view).is_some() {
                s.stats.skipped += 1;
            }
            cv.notify_one();
        }
    }

    /// The counts and render times so far.
    pub fn stats(&self) -> CameraStats {
        let Ok(s) = self.slot.0.lock() else {
            return CameraStats::default();
        };
        let mut times = s.render_ms.clone();
        times.sort_by(f64::total_cmp);
        let at = |q: f64| {
            times
                .get(((times.len() as f64 - 1.0) * q).round() as usize)
                .copied()
                .unwrap_or(0.0)
        };
        CameraStats {
            render_ms_median: at(0.5),
            render_ms_p99: at(0.99),
            ..s.stats
        }
    }

    /// The renderer's last error, if any.
    pub fn last_error(&self) -> Option<String> {
        self.slot.0.lock().ok().and_then(|s| s.last_error.clone())
    }
}

impl Drop for CameraOut {
    /// Stops the thread (it ends after the frame it is drawing) and waits for it.
    fn drop(&mut self) {
        let (lock, cv) = &*self.slot;
        if let Ok(mut s) = lock.lock() {
            s.closed = true;
        }
        cv.notify_all();
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

/// The next view, or `None` when closed; waits at most [`IDLE`] (then `Some(None)`).
fn next_view(slot: &Slot) -> Option<Option<View>> {
    let (lock, cv) = &**slot;
    let guard = lock.lock().ok()?;
    let (mut s, _) = cv
        .wait_timeout_while(guard, IDLE, |s| s.waiting.is_none() && !s.closed)
        .ok()?;
    if s.closed {
        return None;
    }
    Some(s.waiting.take())
}

fn accept(listener: &TcpListener) -> Option<BufWriter<TcpStream>> {
    match listener.accept() {
        Ok((stream, _)) => {
            let ok = stream.set_nonblocking(false).is_ok()
                && stream.set_write_timeout(Some(WRITE_TIMEOUT)).is_ok()
                && stream.set_nodelay(true).is_ok();
            ok.then(|| BufWriter::with_capacity(1 << 16, stream))
        }
        Err(e) if e.kind() == ErrorKind::WouldBlock => None,
        Err(_) => None,
    }
}

fn draw_loop(listener: TcpListener, mut renderer: Box<dyn FrameRenderer>, slot: &Slot) {
    let mut host: Option<BufWriter<TcpStream>> = None;
    let update = |f: &mut dyn FnMut(&mut Shared)| {
        if let Ok(mut s) = slot.0.lock() {
            f(&mut s);
        }
    };
    while let Some(view) = next_view(slot) {
        if host.is_none() {
            host = accept(&listener);
        }
        let Some(view) = view else { continue };
        let Some(out) = host.as_mut() else {
            update(&mut |s| s.stats.unsent += 1);
            continue;
        };
        let started = Instant::now();
        let image = match renderer.render(&view) {
            Ok(i) => i,
            Err(e) => {
                update(&mut |s| {
                    s.stats.errors += 1;
                    s.last_error = Some(e.clone());
                });
                continue;
            }
        };
        let ms = started.elapsed().as_secs_f64() * 1e3;
        let frame = StreamFrame {
            t_s: view.t_s,
            captured_unix_us: view.captured_unix_us,
            image,
        };
        let sent = frame_stream::write_frame(out, &frame).is_ok();
        if !sent {
            host = None;
        }
        update(&mut |s| {
            s.stats.rendered += 1;
            if s.render_ms.len() < TIMES_KEPT {
                s.render_ms.push(ms);
            }
            if sent {
                s.stats.sent += 1;
            } else {
                s.stats.unsent += 1;
            }
        });
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::io::BufReader;

    /// Draws the number of robots seen as every pixel's value.
    struct Count;
    impl FrameRenderer for Count {
        fn render(&mut self, view: &View) -> Result<GrayFrame, String> {
            Ok(GrayFrame {
                width_px: 3,
                height_px: 2,
                pixels: vec![view.robots.len() as u8; 6],
            })
        }
    }

    fn view(t_s: f64, robots: usize) -> View {
        View {
            t_s,
            captured_unix_us: 1000,
            robots: vec![(1, Pose::default()); robots],
            beetle: None,
        }
    }

    #[test]
    fn views_are_drawn_only_for_a_host_and_arrive_as_frames() {
        let cam = CameraOut::start(Box::new(Count)).unwrap();
        cam.offer(view(0.0, 1));
        // Nobody connected: the view is counted, not drawn.
        let deadline = Instant::now() + Duration::from_secs(5);
        while cam.stats().unsent == 0 {
            assert!(Instant::now() < deadline, "{:?}", cam.stats());
            std::thread::sleep(Duration::from_millis(5));
        }
        let stream = TcpStream::connect(cam.addr()).unwrap();
        stream
            .set_read_timeout(Some(Duration::from_secs(5)))
            .unwrap();
        let mut r = BufReader::new(stream);
        // The thread accepts within one idle period; offer until a frame comes.
        let mut got = None;
        for k in 0..100 {
            cam.offer(view(f64::from(k), 2));
            std::thread::sleep(Duration::from_millis(20));
            if cam.stats().sent > 0 {
                got = frame_stream::read_frame(&mut r, 0).unwrap();
                break;
            }
        }
        let f = got.expect("a frame");
        assert_eq!(f.image.pixels, vec![2u8; 6]);
        assert_eq!(f.captured_unix_us, 1000);
        let s = cam.stats();
        assert_eq!(s.rendered, s.sent);
        assert!(s.render_ms_median >= 0.0 && s.render_ms_p99 >= s.render_ms_median);
        drop(cam);
    }
}
