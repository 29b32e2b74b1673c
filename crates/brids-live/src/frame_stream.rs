//! The frame stream: grayscale camera frames over a byte stream (loopback TCP from the
//! fake lab's synthetic camera to the host's in-process tracker; docs/VISION.md,
//! "Frame stream"). Each frame is one header line, then the raw pixels:
//!
//! ```text
//! BRIDSFRAME/1 <width_px> <height_px> <t_s> <captured_unix_us>\n
//! <width_px × height_px bytes: 8-bit gray, rows top to bottom, no padding>
//! ```
//!
//! `t_s` is the capture time on the camera's own clock (the fake lab's experiment
//! seconds), `captured_unix_us` the wall time of the capture (microseconds since the
//! Unix epoch, for latency on one machine). The header is at most
//! [`MAX_HEADER_BYTES`]; each side at most [`MAX_SIDE_PX`]. A stream ends cleanly only
//! between frames; a header that does not parse, an oversize frame or a stream that ends
//! inside a frame is an error naming the frame.

use crate::LiveError;
use std::io::{BufRead, ErrorKind, Write};
use std::time::{Duration, Instant};

/// The header's first word (protocol and version).
pub const MAGIC: &str = "BRIDSFRAME/1";
/// The longest header line, newline included, bytes.
pub const MAX_HEADER_BYTES: usize = 128;
/// The largest width or height, pixels.
pub const MAX_SIDE_PX: u32 = 8192;
/// How long a frame already begun may take to arrive whole, when the stream has a read
/// timeout.
pub const MID_FRAME_WAIT: Duration = Duration::from_secs(2);

const WHAT: &str = "frame stream";

/// One 8-bit grayscale picture.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct GrayFrame {
    /// Width, pixels.
    pub width_px: u32,
    /// Height, pixels.
    pub height_px: u32,
    /// `width_px × height_px` bytes, row-major from the top-left.
    pub pixels: Vec<u8>,
}

/// One frame with its time stamps.
#[derive(Debug, Clone, PartialEq)]
pub struct StreamFrame {
    /// Capture time on the camera's clock, s.
    pub t_s: f64,
    /// Wall time of the capture, µs since the Unix epoch.
    pub captured_unix_us: u64,
    /// The picture.
    pub image: GrayFrame,
}

/// The wall clock now, µs since the Unix epoch (0 before 1970).
pub fn unix_us_now() -> u64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_micros() as u64)
}

/// Writes one frame (header line, then pixels). The picture's size must match its
/// sides, each at most [`MAX_SIDE_PX`].
pub fn write_frame(w: &mut impl Write, f: &StreamFrame) -> std::io::Result<()> {
    let g = &f.image;
    let sides_ok =
        (1..=MAX_SIDE_PX).contains(&g.width_px) && (1..=MAX_SIDE_PX).contains(&g.height_px);
    if !sides_ok || g.pixels.len() != g.width_px as usize * g.height_px as usize {
        return Err(std::io::Error::new(
            ErrorKind::InvalidInput,
            format!(
                "a {} × {} frame with {} bytes",
                g.width_px,
                g.height_px,
                g.pixels.len()
            ),
        ));
    }
    let header = format!(
        "{MAGIC} {} {} {} {}\n",
        g.width_px, g.height_px, f.t_s, f.captured_unix_us
    );
    w.write_all(header.as_bytes())?;
    w.write_all(&g.pixels)?;
    w.flush()
}

/// Parses a header line (without its newline): the sides, `t_s`, the wall time.
pub fn parse_header(line: &str) -> Result<(u32, u32, f64, u64), String> {
    let words: Vec<&str> = line.split(' ').collect();
    let [magic, w, h, t, unix] = words.as_slice() else {
        return Err(format!("header {line:?}: expected {MAGIC} W H T_S UNIX_US"));
    };
    if *magic != MAGIC {
        return Err(format!("header {line:?}: does not start with {MAGIC}"));
    }
    let side = |name: &str, v: &str| match v.parse::<u32>() {
        Ok(n) if (1..=MAX_SIDE_PX).contains(&n) => Ok(n),
        _ => Err(format!(
            "header {line:?}: {name} {v:?} is not 1 to {MAX_SIDE_PX} pixels"
        )),
    };
    let t_s = t
        .parse::<f64>()
        .ok()
        .filter(|t| t.is_finite())
        .ok_or_else(|| format!("header {line:?}: t_s {t:?} is not a finite number"))?;
    let unix = unix
        .parse::<u64>()
        .map_err(|_| format!("header {line:?}: captured_unix_us {unix:?} is not a whole number"))?;
    Ok((side("width", w)?, side("height", h)?, t_s, unix))
}

/// Reads the next frame; `Ok(None)` when the stream ends between frames. `index` (the
/// frame's number, from 0) names it in errors. With a read timeout on the stream, a
/// timeout before the first byte is a [`LiveError::Timeout`] (nothing lost: call
/// again); inside a frame it waits up to [`MID_FRAME_WAIT`] for the rest.
pub fn read_frame(r: &mut impl BufRead, index: u64) -> Result<Option<StreamFrame>, LiveError> {
    let mut header = Vec::with_capacity(64);
    let mut deadline = None;
    loop {
        let buf = match r.fill_buf() {
            Ok(b) => b,
            Err(e) if e.kind() == ErrorKind::Interrupted => continue,
            Err(e) if matches!(e.kind(), ErrorKind::WouldBlock | ErrorKind::TimedOut) => {
                if header.is_empty() {
                    return Err(LiveError::Timeout {
                        what: format!("{WHAT} frame {index}"),
                        timeout_ms: 0,
                    });
                }
                wait_or_fail(&mut deadline, index, "in its header")?;
                continue;
            }
            Err(e) => return Err(LiveError::io(format!("{WHAT} frame {index}"), e)),
        };
        if buf.is_empty() {
            if header.is_empty() {
                return Ok(None);
            }
            return Err(malformed(index, "the stream ended in its header"));
        }
        let (line_end, take) = match buf.iter().position(|&b| b == b'\n') {
            Some(i) => (true, i + 1),
            None => (false, buf.len()),
        };
        header.extend_from_slice(&buf[..take]);
        r.consume(take);
        if header.len() > MAX_HEADER_BYTES {
            return Err(malformed(
                index,
                &format!("header longer than {MAX_HEADER_BYTES} bytes"),
            ));
        }
        if line_end {
            break;
        }
    }
    header.pop();
    let line = std::str::from_utf8(&header).map_err(|_| malformed(index, "header not UTF-8"))?;
    let (w, h, t_s, unix) = parse_header(line).map_err(|m| malformed(index, &m))?;
    let mut pixels = vec![0u8; w as usize * h as usize];
    read_pixels(r, &mut pixels, index)?;
    Ok(Some(StreamFrame {
        t_s,
        captured_unix_us: unix,
        image: GrayFrame {
            width_px: w,
            height_px: h,
            pixels,
        },
    }))
}

fn read_pixels(r: &mut impl BufRead, out: &mut [u8], index: u64) -> Result<(), LiveError> {
    let mut got = 0;
    let mut deadline = None;
    while got < out.len() {
        match r.read(&mut out[got..]) {
            Ok(0) => {
                return Err(malformed(
                    index,
                    &format!(
                        "truncated: the stream ended after {got} of {} pixel bytes",
                        out.len()
                    ),
                ));
            }
            Ok(n) => got += n,
            Err(e) if e.kind() == ErrorKind::Interrupted => {}
            Err(e) if matches!(e.kind(), ErrorKind::WouldBlock | ErrorKind::TimedOut) => {
                wait_or_fail(
                    &mut deadline,
                    index,
                    &format!("after {got} of {} pixel bytes", out.len()),
                )?;
            }
            Err(e) => return Err(LiveError::io(format!("{WHAT} frame {index}"), e)),
        }
    }
    Ok(())
}

/// A read timed out inside a frame: fine until [`MID_FRAME_WAIT`] has passed since the
/// first such timeout.
fn wait_or_fail(deadline: &mut Option<Instant>, index: u64, at: &str) -> Result<(), LiveError> {
    let d = *deadline.get_or_insert_with(|| Instant::now() + MID_FRAME_WAIT);
    if Instant::now() >= d {
        return Err(malformed(
            index,
            &format!("stalled {at} for {} ms", MID_FRAME_WAIT.as_millis()),
        ));
    }
    Ok(())
}

fn malformed(index: u64, message: &str) -> LiveError {
    LiveError::malformed(WHAT, format!("frame {index}: {message}"))
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::io::Cursor;

    fn frame(w: u32, h: u32, t_s: f64) -> StreamFrame {
        StreamFrame {
            t_s,
            captured_unix_us: 1_790_000_000_123_456,
            image: GrayFrame {
                width_px: w,
                height_px: h,
                pixels: (0..w * h).map(|i| (i * 7 % 256) as u8).collect(),
            },
        }
    }

    fn bytes(frames: &[StreamFrame]) -> Vec<u8> {
        let mut out = Vec::new();
        for f in frames {
            write_frame(&mut out, f).unwrap();
        }
        out
    }

    #[test]
    fn frames_round_trip_and_the_stream_ends_between_frames() {
        let sent = [frame(4, 3, 0.25), frame(2, 5, 12.5)];
        let b = bytes(&sent);
        // Header "BRIDSFRAME/1 4 3 0.25 1790000000123456\n": 12 + 2 + 2 + 5 + 17 + 1 = 39
        // bytes, then 4 × 3 = 12 pixels; the second 39 + 2 × 5.
        assert_eq!(&b[..39], b"BRIDSFRAME/1 4 3 0.25 1790000000123456\n");
        assert_eq!(b.len(), 39 + 12 + 39 + 10);
        let mut r = Cursor::new(b);
        assert_eq!(read_frame(&mut r, 0).unwrap().as_ref(), Some(&sent[0]));
        assert_eq!(read_frame(&mut r, 1).unwrap().as_ref(), Some(&sent[1]));
        assert_eq!(read_frame(&mut r, 2).unwrap(), None);
    }

    #[test]
    fn truncated_malformed_and_oversize_frames_are_errors_naming_the_frame() {
        let b = bytes(&[frame(4, 3, 1.0)]);
        for cut in [5, b.len() - 1] {
            let err = read_frame(&mut Cursor::new(&b[..cut]), 7)
                .unwrap_err()
                .to_string();
            assert!(err.starts_with("frame stream: frame 7: "), "{err}");
            let why = if cut == 5 {
                "ended in its header"
            } else {
                "after 11 of 12 pixel bytes"
            };
            assert!(err.contains(why), "{err}");
        }
        for (header, why) in [
            (
                "BRIDSFRAME/1 9000 10 0 0\n",
                "width \"9000\" is not 1 to 8192",
            ),
            ("BRIDSFRAME/1 10 0 0 0\n", "height \"0\" is not 1 to 8192"),
            (
                "BRIDSFRAME/2 10 10 0 0\n",
                "does not start with BRIDSFRAME/1",
            ),
            ("BRIDSFRAME/1 10 10 NaN 0\n", "t_s \"NaN\""),
            (
                "BRIDSFRAME/1 10 10 0\n",
                "expected BRIDSFRAME/1 W H T_S UNIX_US",
            ),
        ] {
            let err = read_frame(&mut Cursor::new(header.as_bytes()), 0)
                .unwrap_err()
                .to_string();
            assert!(err.contains(why), "{header:?}: {err}");
        }
        // No newline within 128 bytes: refused before reading any further.
        let long = vec![b'B'; 4096];
        let err = read_frame(&mut Cursor::new(long), 3)
            .unwrap_err()
            .to_string();
        assert!(err.contains("header longer than 128 bytes"), "{err}");
        let mut sink = Vec::new();
        let mut bad = frame(4, 3, 0.0);
        bad.image.pixels.pop();
        assert!(write_frame(&mut sink, &bad).is_err());
    }
}
