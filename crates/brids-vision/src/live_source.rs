//! The tracker in-process as the live platform's [`PoseSource`]: each poll reads the
//! next frame, tracks it and hands over its poses. A frame that fails to read or
//! decode is counted and skipped like a malformed datagram; the end of a sequence
//! gives no more poses (the live platform's staleness rule then stops the robots).

use crate::{FrameSource, FrameTrack, Tracker};
use brids_live::LiveError;
use brids_live::pose_source::{PoseSource, Received, SourceStats};
use std::time::{Duration, Instant};

/// A frame source and a tracker behind `PoseSource`.
pub struct CameraPoseSource<S: FrameSource> {
    source: S,
    tracker: Tracker,
    stats: SourceStats,
    ended: bool,
    last: Option<FrameTrack>,
}

impl<S: FrameSource> CameraPoseSource<S> {
    /// Tracks `source`'s frames with `tracker`.
    pub fn new(source: S, tracker: Tracker) -> Self {
        CameraPoseSource {
            source,
            tracker,
            stats: SourceStats::default(),
            ended: false,
            last: None,
        }
    }

    /// The last frame's full result (for a console or `--show`).
    pub fn last_track(&self) -> Option<&FrameTrack> {
        self.last.as_ref()
    }

    /// Whether the source has no more frames.
    pub fn ended(&self) -> bool {
        self.ended
    }
}

impl<S: FrameSource> PoseSource for CameraPoseSource<S> {
    /// Tracks one frame. `wait` is not used: reading a frame blocks for as long as
    /// the source needs (a file, or a camera's next exposure).
    fn poll(&mut self, _wait: Duration) -> Result<Vec<Received>, LiveError> {
        if self.ended {
            return Ok(Vec::new());
        }
        let frame = match self.source.next_frame() {
            Ok(Some(f)) => f,
            Ok(None) => {
                self.ended = true;
                return Ok(Vec::new());
            }
            Err(e) => {
                self.stats.malformed += 1;
                self.stats.last_error = Some(e.to_string());
                return Ok(Vec::new());
            }
        };
        let track = match self.tracker.track_frame(&frame.image, frame.t_s) {
            Ok(t) => t,
            Err(e) => {
                self.stats.malformed += 1;
                self.stats.last_error = Some(format!("{}: {e}", frame.origin));
                return Ok(Vec::new());
            }
        };
        self.stats.datagrams += 1;
        let arrived = Instant::now();
        let out = track
            .poses()
            .into_iter()
            .map(|pose| Received::at_arrival(pose, arrived))
            .collect();
        self.last = Some(track);
        Ok(out)
    }

    fn stats(&self) -> &SourceStats {
        &self.stats
    }

    fn new_beetle(&mut self) {
        self.tracker.reset_beetle();
    }
}

/// What the tracking thread sends.
enum Message {
    /// One frame's poses, or why the frame was skipped, and when the frame was read:
    /// its capture time on the host's clock (a frame queued while the host was busy
    /// keeps it, so a frame read before a placement is never taken for one after).
    Frame(Result<Vec<brids_live::Pose>, String>, Instant),
    /// The source has no more frames.
    Ended,
}

/// The tracker on a thread of its own, behind a `Send` [`PoseSource`] (the live world
/// holds a `Box<dyn PoseSource + Send>`; libapriltag's detector is not `Send`, so it
/// is built and used on that thread only). The thread reads and tracks frames as fast
/// as the source gives them, at most `QUEUE` frames ahead of the polls; it ends with the
/// source, or when this handle is dropped.
pub struct ThreadedCameraSource {
    rx: std::sync::mpsc::Receiver<Message>,
    /// Raised by [`PoseSource::new_beetle`]; the thread forgets the beetle before its
    /// next frame.
    new_beetle: std::sync::Arc<std::sync::atomic::AtomicBool>,
    stats: SourceStats,
    ended: bool,
    thread: Option<std::thread::JoinHandle<()>>,
}

/// Frames the tracking thread may run ahead of the polls: enough for half a second of a
/// 30 frames/s camera, so that a host polling at its 10 Hz control rate (three frames a
/// period) never holds the tracker back. With 2, the thread waited on every third frame
/// and frames backed up in the camera's stream, each read (and stamped captured) later
/// than the last (docs/BENCHMARKS.md, "Camera to command").
const QUEUE: usize = 16;

impl ThreadedCameraSource {
    /// Starts the thread: it builds a [`Tracker`] from `config` (with `background`, if
    /// given) and tracks `source`. A tracker that cannot be built is an error here.
    pub fn spawn<S: FrameSource + Send + 'static>(
        source: S,
        config: crate::TrackerConfig,
        background: Option<crate::Background>,
    ) -> Result<Self, crate::VisionError> {
        Self::spawn_with(move || Ok(source), config, background)
    }

    /// As [`ThreadedCameraSource::spawn`], the source opened by `open` on the thread
    /// itself (for a source that cannot move between threads, such as a V4L2 device's
    /// mapped buffers). A source that cannot be opened is an error here.
    pub fn spawn_with<S, F>(
        open: F,
        config: crate::TrackerConfig,
        background: Option<crate::Background>,
    ) -> Result<Self, crate::VisionError>
    where
        S: FrameSource,
        F: FnOnce() -> Result<S, crate::VisionError> + Send + 'static,
    {
        let (tx, rx) = std::sync::mpsc::sync_channel(QUEUE);
        let (ready_tx, ready_rx) = std::sync::mpsc::channel();
        let new_beetle = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
        let forget = new_beetle.clone();
        let thread = std::thread::Builder::new()
            .name("brids-camera".into())
            .spawn(move || {
                let opened = Tracker::new(config).and_then(|t| Ok((t, open()?)));
                let (mut tracker, source) = match opened {
                    Ok(t) => t,
                    Err(e) => {
                        let _ = ready_tx.send(Err(e));
                        return;
                    }
                };
                if let Some(bg) = background {
                    tracker.set_background(bg);
                }
                let _ = ready_tx.send(Ok(()));
                track_loop(source, tracker, &tx, &forget);
            })
            .map_err(|e| {
                crate::VisionError::Detector(format!("cannot start the camera thread: {e}"))
            })?;
        match ready_rx.recv() {
            Ok(Ok(())) => Ok(ThreadedCameraSource {
                rx,
                new_beetle,
                stats: SourceStats::default(),
                ended: false,
                thread: Some(thread),
            }),
            Ok(Err(e)) => Err(e),
            Err(_) => Err(crate::VisionError::Detector(
                "the camera thread stopped while starting".into(),
            )),
        }
    }

    /// Whether the source has no more frames (all delivered).
    pub fn ended(&self) -> bool {
        self.ended
    }

    fn take(&mut self, m: Message, arrived: Instant, out: &mut Vec<Received>) {
        match m {
            Message::Frame(Ok(poses), read) => {
                self.stats.datagrams += 1;
                out.extend(poses.into_iter().map(|pose| Received {
                    pose,
                    arrived,
                    captured: read.min(arrived),
                }));
            }
            Message::Frame(Err(e), _) => {
                self.stats.malformed += 1;
                self.stats.last_error = Some(e);
            }
            Message::Ended => self.ended = true,
        }
    }
}

/// Reads, tracks and sends until the source ends or nobody listens.
fn track_loop<S: FrameSource>(
    mut source: S,
    mut tracker: Tracker,
    tx: &std::sync::mpsc::SyncSender<Message>,
    new_beetle: &std::sync::atomic::AtomicBool,
) {
    loop {
        let next = source.next_frame();
        let read = Instant::now();
        // After the read, so a frame that arrives after `new_beetle` is tracked afresh.
        if new_beetle.swap(false, std::sync::atomic::Ordering::SeqCst) {
            tracker.reset_beetle();
        }
        let msg = match next {
            Ok(Some(f)) => Message::Frame(
                tracker
                    .track_frame(&f.image, f.t_s)
                    .map(|t| t.poses())
                    .map_err(|e| format!("{}: {e}", f.origin)),
                read,
            ),
            Ok(None) => {
                let _ = tx.send(Message::Ended);
                return;
            }
            Err(e) => Message::Frame(Err(e.to_string()), read),
        };
        if tx.send(msg).is_err() {
            return;
        }
    }
}

impl PoseSource for ThreadedCameraSource {
    /// Poses of every frame tracked since the last call, waiting up to `wait` for
    /// the first.
    fn poll(&mut self, wait: Duration) -> Result<Vec<Received>, LiveError> {
        let mut out = Vec::new();
        if self.ended {
            return Ok(out);
        }
        let first = if wait.is_zero() {
            self.rx.try_recv().ok()
        } else {
            self.rx.recv_timeout(wait).ok()
        };
        if let Some(m) = first {
            self.take(m, Instant::now(), &mut out);
            while let Ok(m) = self.rx.try_recv() {
                self.take(m, Instant::now(), &mut out);
            }
        }
        Ok(out)
    }

    fn stats(&self) -> &SourceStats {
        &self.stats
    }

    fn new_beetle(&mut self) {
        self.new_beetle
            .store(true, std::sync::atomic::Ordering::SeqCst);
    }
}

impl Drop for ThreadedCameraSource {
    /// Stops the thread: drains the queue so a blocked send returns, then joins.
    fn drop(&mut self) {
        let Some(thread) = self.thread.take() else {
            return;
        };
        let (_dummy_tx, dummy_rx) = std::sync::mpsc::sync_channel(0);
        let rx = std::mem::replace(&mut self.rx, dummy_rx);
        drop(rx);
        let _ = thread.join();
    }
}
