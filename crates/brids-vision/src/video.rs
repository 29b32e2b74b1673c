//! Video files as a frame source, decoded by Debian's `ffmpeg` run as a child process
//! (there is no maintained pure-Rust decoder for H.264 and friends): `ffprobe` gives
//! the size, rate and frame count, `ffmpeg` writes raw 8-bit grey frames to a pipe that
//! a reader thread cuts into frames. Nothing is linked, so no Cargo feature is needed;
//! without ffmpeg installed, opening a video says so.

use crate::{Background, Frame, FrameSource, VisionError};
use image::GrayImage;
use std::io::Read;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::mpsc::{Receiver, RecvTimeoutError, SyncSender, sync_channel};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

/// File extensions taken for video by [`video_path`].
pub const VIDEO_EXTENSIONS: [&str; 5] = ["mp4", "mkv", "avi", "mov", "webm"];

/// The largest frame read, pixels (64 Mpx: a bound on one read, not a camera limit).
const MAX_FRAME_PX: u64 = 64 << 20;
/// The most of ffmpeg's error output kept for a message, bytes.
const MAX_STDERR: usize = 4096;

/// How to run the decoder.
#[derive(Debug, Clone, PartialEq)]
pub struct VideoSettings {
    /// The `ffmpeg` program (default `ffmpeg`, found on PATH).
    pub ffmpeg: PathBuf,
    /// The `ffprobe` program (default `ffprobe`).
    pub ffprobe: PathBuf,
    /// Frames per second for the time stamps; default `None`: the stream's own rate.
    pub fps: Option<f64>,
    /// The longest wait for one frame, or for ffmpeg to finish, s (default 30).
    pub timeout_s: f64,
    /// The longest wait for `ffprobe`, which reads every packet header of the file to
    /// count the frames, s (default 300: hours of video from a local disk).
    pub probe_timeout_s: f64,
}

impl Default for VideoSettings {
    fn default() -> Self {
        VideoSettings {
            ffmpeg: "ffmpeg".into(),
            ffprobe: "ffprobe".into(),
            fps: None,
            timeout_s: 30.0,
            probe_timeout_s: 300.0,
        }
    }
}

/// What `ffprobe` says about the first video stream.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VideoInfo {
    /// Frame width, pixels.
    pub width_px: u32,
    /// Frame height, pixels.
    pub height_px: u32,
    /// The stream's frame rate, frames/s.
    pub fps: f64,
    /// Frames in the stream (packets counted), if known.
    pub frames: Option<u64>,
}

/// `SOURCE` as a video file: a `video:` prefix, or a name ending in one of
/// [`VIDEO_EXTENSIONS`] (any case); `None` for anything else.
pub fn video_path(source: &str) -> Option<&Path> {
    if let Some(rest) = source.strip_prefix("video:") {
        return Some(Path::new(rest));
    }
    let p = Path::new(source);
    let ext = p.extension()?.to_str()?.to_ascii_lowercase();
    VIDEO_EXTENSIONS.contains(&ext.as_str()).then_some(p)
}

/// One piece of the decoder's output.
enum Chunk {
    Frame(Vec<u8>),
    End,
    Truncated(usize),
    Failed(String),
}

/// Frames of a video file, decoded by an `ffmpeg` child (killed when dropped).
pub struct VideoSource {
    name: String,
    path: PathBuf,
    info: VideoInfo,
    fps: f64,
    timeout: Duration,
    child: Child,
    frames: Option<Receiver<Chunk>>,
    reader: Option<JoinHandle<()>>,
    stderr: Option<JoinHandle<String>>,
    next: u64,
    ended: bool,
}

impl std::fmt::Debug for VideoSource {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("VideoSource")
            .field("name", &self.name)
            .field("info", &self.info)
            .field("next", &self.next)
            .finish()
    }
}

fn source_error(path: &Path, message: String) -> VisionError {
    VisionError::Source {
        source_name: path.display().to_string(),
        message,
    }
}

/// The file as ffmpeg's `file:` protocol, so a name is never taken for a URL.
fn file_url(path: &Path) -> String {
    format!("file:{}", path.display())
}

/// Starts `program`; not installed → the advice to install ffmpeg.
fn spawn(program: &Path, args: &[&str], path: &Path) -> Result<Child, VisionError> {
    Command::new(program)
        .args(args)
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .map_err(|e| {
            let message = if e.kind() == std::io::ErrorKind::NotFound {
                format!(
                    "{} not found: install ffmpeg (apt-get install ffmpeg) or extract frames to PNG",
                    program.display()
                )
            } else {
                format!("cannot run {}: {e}", program.display())
            };
            source_error(path, message)
        })
}

/// The child's stdout and stderr (both piped by [`spawn`]).
fn pipes(
    child: &mut Child,
    path: &Path,
) -> Result<(std::process::ChildStdout, std::process::ChildStderr), VisionError> {
    match (child.stdout.take(), child.stderr.take()) {
        (Some(o), Some(e)) => Ok((o, e)),
        _ => {
            let _ = child.kill();
            let _ = child.wait();
            Err(source_error(path, "no pipes to the decoder".into()))
        }
    }
}

/// Reads a pipe to its end on a thread, keeping at most `MAX_STDERR` bytes.
fn drain<R: Read + Send + 'static>(pipe: R) -> JoinHandle<String> {
    std::thread::spawn(move || {
        let mut kept = Vec::new();
        let mut buf = [0u8; 1024];
        let mut pipe = pipe;
        while let Ok(n @ 1..) = pipe.read(&mut buf) {
            let room = MAX_STDERR.saturating_sub(kept.len());
            kept.extend_from_slice(&buf[..n.min(room)]);
        }
        String::from_utf8_lossy(&kept).trim().to_string()
    })
}

/// Waits for `child` at most `timeout` (polling every 5 ms), then kills it; its exit
/// status if it ended.
fn wait_bounded(child: &mut Child, timeout: Duration) -> Option<std::process::ExitStatus> {
    let deadline = Instant::now() + timeout;
    loop {
        match child.try_wait() {
            Ok(Some(status)) => return Some(status),
            Ok(None) if Instant::now() < deadline => std::thread::sleep(Duration::from_millis(5)),
            _ => {
                let _ = child.kill();
                let _ = child.wait();
                return None;
            }
        }
    }
}

/// `30000/1001` or `25` as frames per second.
fn parse_rate(text: &str) -> Option<f64> {
    let (n, d) = text.split_once('/').unwrap_or((text, "1"));
    let (n, d): (f64, f64) = (n.trim().parse().ok()?, d.trim().parse().ok()?);
    let r = n / d;
    (r.is_finite() && r > 0.0).then_some(r)
}

/// Size, rate and frame count of the first video stream, from `ffprobe`.
pub fn probe(path: &Path, settings: &VideoSettings) -> Result<VideoInfo, VisionError> {
    if !path.is_file() {
        return Err(source_error(path, "no such video file".into()));
    }
    let url = file_url(path);
    let args = [
        "-v",
        "error",
        "-select_streams",
        "v:0",
        "-count_packets",
        "-show_entries",
        "stream=width,height,r_frame_rate,nb_read_packets",
        "-of",
        "default=noprint_wrappers=1",
        url.as_str(),
    ];
    let mut child = spawn(&settings.ffprobe, &args, path)?;
    let (out, err) = pipes(&mut child, path)?;
    let (out, err) = (drain(out), drain(err));
    let status = wait_bounded(
        &mut child,
        Duration::from_secs_f64(settings.probe_timeout_s),
    );
    let (out, err) = (
        out.join().unwrap_or_default(),
        err.join().unwrap_or_default(),
    );
    let not_video = |why: &str| source_error(path, format!("not a video ({why})"));
    match status {
        None => return Err(not_video("ffprobe did not finish in time")),
        Some(s) if !s.success() => return Err(not_video(&format!("ffprobe: {err}"))),
        Some(_) => {}
    }
    let field = |key: &str| {
        out.lines()
            .find_map(|l| l.strip_prefix(key)?.strip_prefix('='))
            .map(str::trim)
    };
    let dim = |key: &str| {
        field(key)
            .and_then(|v| v.parse::<u32>().ok())
            .filter(|&v| v > 0)
    };
    let (Some(width_px), Some(height_px)) = (dim("width"), dim("height")) else {
        return Err(not_video("no video stream"));
    };
    if u64::from(width_px) * u64::from(height_px) > MAX_FRAME_PX {
        return Err(not_video(&format!(
            "{width_px}×{height_px} frames are too large"
        )));
    }
    let fps = field("r_frame_rate")
        .and_then(parse_rate)
        .ok_or_else(|| not_video("no frame rate"))?;
    Ok(VideoInfo {
        width_px,
        height_px,
        fps,
        frames: field("nb_read_packets").and_then(|v| v.parse().ok()),
    })
}

/// Reads whole frames of `len` bytes from `pipe` into `tx` until the end, a short
/// final frame, an error, or the receiver hangs up.
fn read_frames<R: Read>(mut pipe: R, len: usize, tx: SyncSender<Chunk>) {
    loop {
        let mut buf = vec![0u8; len];
        let mut got = 0;
        while got < len {
            match pipe.read(&mut buf[got..]) {
                Ok(0) => break,
                Ok(n) => got += n,
                Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
                Err(e) => {
                    let _ = tx.send(Chunk::Failed(e.to_string()));
                    return;
                }
            }
        }
        let chunk = match got {
            0 => Chunk::End,
            n if n < len => Chunk::Truncated(n),
            _ => Chunk::Frame(buf),
        };
        let last = !matches!(chunk, Chunk::Frame(_));
        if tx.send(chunk).is_err() || last {
            return;
        }
    }
}

impl VideoSource {
    /// Opens `path` (a file; the `video:` prefix already removed) and starts decoding.
    pub fn open(path: &Path, settings: &VideoSettings) -> Result<VideoSource, VisionError> {
        let info = probe(path, settings)?;
        let fps = match settings.fps {
            Some(f) if f.is_finite() && f > 0.0 => f,
            Some(f) => {
                return Err(source_error(
                    path,
                    format!("frame rate {f} must be positive"),
                ));
            }
            None => info.fps,
        };
        let url = file_url(path);
        let args = [
            "-v",
            "error",
            "-nostdin",
            "-i",
            &url,
            "-map",
            "0:v:0",
            "-fps_mode",
            "passthrough",
            "-f",
            "rawvideo",
            "-pix_fmt",
            "gray",
            "-",
        ];
        let mut child = spawn(&settings.ffmpeg, &args, path)?;
        let (stdout, stderr) = pipes(&mut child, path)?;
        let stderr = drain(stderr);
        let len = info.width_px as usize * info.height_px as usize;
        // Two frames decoded ahead at most.
        let (tx, rx) = sync_channel(2);
        let reader = std::thread::spawn(move || read_frames(stdout, len, tx));
        Ok(VideoSource {
            name: path.display().to_string(),
            path: path.to_path_buf(),
            info,
            fps,
            timeout: Duration::from_secs_f64(settings.timeout_s),
            child,
            frames: Some(rx),
            reader: Some(reader),
            stderr: Some(stderr),
            next: 0,
            ended: false,
        })
    }

    /// What `ffprobe` said.
    pub fn info(&self) -> VideoInfo {
        self.info
    }

    /// The ffmpeg child's process id (it is killed and reaped when `self` drops).
    pub fn child_id(&self) -> u32 {
        self.child.id()
    }

    fn fail(&self, message: String) -> VisionError {
        source_error(&self.path, message)
    }

    /// At the end of the stream: ffmpeg must have exited cleanly, said nothing at
    /// error level, and delivered every frame ffprobe counted.
    fn finish(&mut self) -> Result<(), VisionError> {
        let status = wait_bounded(&mut self.child, self.timeout);
        let said = self
            .stderr
            .take()
            .and_then(|h| h.join().ok())
            .unwrap_or_default();
        let at = format!("after {} frames", self.next);
        match status {
            None => Err(self.fail(format!("ffmpeg did not finish {at}"))),
            Some(s) if !s.success() => Err(self.fail(format!("ffmpeg failed {at} ({s}): {said}"))),
            Some(_) if !said.is_empty() => Err(self.fail(format!("decoding stopped {at}: {said}"))),
            Some(_) => match self.info.frames {
                Some(n) if n > self.next => {
                    Err(self.fail(format!("ended {at} of the {n} the file lists (truncated?)")))
                }
                _ => Ok(()),
            },
        }
    }

    /// The background as the median of up to `n` frames spread evenly over the whole
    /// video (decoded once more from the start; every frame when the count is unknown
    /// and `n` exceeds what was read).
    pub fn median_background(
        path: &Path,
        settings: &VideoSettings,
        n: usize,
    ) -> Result<Background, VisionError> {
        let mut src = VideoSource::open(path, settings)?;
        let total = src.info.frames.unwrap_or(n as u64).max(1);
        let n = (n as u64).clamp(1, total);
        let mut wanted = (0..n).map(|k| k * total / n).peekable();
        let mut picked = Vec::new();
        while let (Some(&k), Some(f)) = (wanted.peek(), src.next_frame()?) {
            if f.index == k {
                picked.push(f.image);
                wanted.next();
            }
        }
        Background::median_of(&picked)
    }
}

impl FrameSource for VideoSource {
    fn next_frame(&mut self) -> Result<Option<Frame>, VisionError> {
        if self.ended {
            return Ok(None);
        }
        let Some(rx) = self.frames.as_ref() else {
            return Ok(None);
        };
        let chunk = match rx.recv_timeout(self.timeout) {
            Ok(c) => c,
            Err(RecvTimeoutError::Timeout) => {
                self.ended = true;
                return Err(self.fail(format!(
                    "no frame from ffmpeg within {:.0} s (frame {})",
                    self.timeout.as_secs_f64(),
                    self.next
                )));
            }
            Err(RecvTimeoutError::Disconnected) => Chunk::End,
        };
        let len = self.info.width_px as usize * self.info.height_px as usize;
        match chunk {
            Chunk::Frame(buf) => {
                let index = self.next;
                self.next += 1;
                let image = GrayImage::from_raw(self.info.width_px, self.info.height_px, buf)
                    .ok_or_else(|| self.fail("frame buffer of the wrong size".into()))?;
                Ok(Some(Frame {
                    index,
                    t_s: index as f64 / self.fps,
                    image,
                    origin: format!("{} frame {index}", self.name),
                }))
            }
            Chunk::End => {
                self.ended = true;
                self.finish().map(|()| None)
            }
            Chunk::Truncated(got) => {
                self.ended = true;
                Err(self.fail(format!(
                    "truncated final frame: {got} of {len} bytes after {} frames",
                    self.next
                )))
            }
            Chunk::Failed(e) => {
                self.ended = true;
                Err(self.fail(format!("reading ffmpeg's output: {e}")))
            }
        }
    }

    fn name(&self) -> &str {
        &self.name
    }
}

impl Drop for VideoSource {
    /// Hangs up on the reader, kills ffmpeg (if still running) and joins the threads.
    fn drop(&mut self) {
        self.frames = None;
        let _ = self.child.kill();
        let _ = self.child.wait();
        if let Some(h) = self.reader.take() {
            let _ = h.join();
        }
        if let Some(h) = self.stderr.take() {
            let _ = h.join();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn video_names_and_rates_are_recognised() {
        assert_eq!(video_path("clip.MP4"), Some(Path::new("clip.MP4")));
        assert_eq!(video_path("rec/a.webm"), Some(Path::new("rec/a.webm")));
        assert_eq!(video_path("video:odd.bin"), Some(Path::new("odd.bin")));
        assert_eq!(video_path("frames/*.png"), None);
        assert_eq!(video_path("frames"), None);
        // 30000 / 1001 = 29.97…
        assert!((parse_rate("30000/1001").unwrap() - 30000.0 / 1001.0).abs() < 1e-12);
        assert_eq!(parse_rate("25"), Some(25.0));
        assert_eq!(parse_rate("0/0"), None);
        assert_eq!(parse_rate("x"), None);
    }

    #[test]
    fn the_reader_cuts_frames_and_reports_a_short_last_one() {
        // 2.5 frames of 4 bytes: two frames, then 2 bytes of a third.
        let (tx, rx) = sync_channel(8);
        read_frames(&[1u8, 2, 3, 4, 5, 6, 7, 8, 9, 10][..], 4, tx);
        let got: Vec<Chunk> = rx.iter().collect();
        assert!(matches!(&got[0], Chunk::Frame(b) if b == &[1, 2, 3, 4]));
        assert!(matches!(&got[1], Chunk::Frame(b) if b == &[5, 6, 7, 8]));
        assert!(matches!(got[2], Chunk::Truncated(2)));
        assert_eq!(got.len(), 3);
        let (tx, rx) = sync_channel(8);
        read_frames(&[1u8, 2, 3, 4][..], 4, tx);
        let got: Vec<Chunk> = rx.iter().collect();
        assert!(matches!(got[1], Chunk::End) && got.len() == 2);
    }
}
