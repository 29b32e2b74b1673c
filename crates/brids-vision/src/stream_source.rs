//! Frames from a frame stream (brids-live's [`frame_stream`] format over TCP: the fake
//! lab's synthetic camera, or any program that writes it), as a [`FrameSource`]. The
//! host connects; a frame that does not decode is reported once and ends the source
//! (the stream cannot be trusted after it), as does the sender closing it.

use crate::{Frame, FrameSource, VisionError};
use brids_live::LiveError;
use brids_live::frame_stream;
use image::GrayImage;
use std::io::BufReader;
use std::net::{SocketAddr, TcpStream};
use std::time::Duration;

/// How long to wait for the connection.
const CONNECT_TIMEOUT: Duration = Duration::from_secs(2);
/// How long one read waits before `next_frame` reports "no frame" (and is called
/// again); it bounds how long a dropped [`crate::ThreadedCameraSource`] waits.
const READ_TIMEOUT: Duration = Duration::from_millis(500);

/// A connected frame stream.
pub struct StreamSource {
    name: String,
    reader: BufReader<TcpStream>,
    next: u64,
    ended: bool,
}

impl StreamSource {
    /// Connects to `addr` (loopback only unless `allow_remote`).
    pub fn connect(addr: SocketAddr, allow_remote: bool) -> Result<Self, VisionError> {
        let name = format!("{}{addr}", brids_live::rig_camera::STREAM_PREFIX);
        let fail = |message: String| VisionError::Source {
            source_name: name.clone(),
            message,
        };
        if !addr.ip().is_loopback() && !allow_remote {
            return Err(fail(
                "not a loopback address (set tracker.allow_remote = true)".into(),
            ));
        }
        let stream = TcpStream::connect_timeout(&addr, CONNECT_TIMEOUT).map_err(|e| {
            fail(format!(
                "cannot connect ({e}); is the camera (e.g. `brids fake-lab --camera`) running?"
            ))
        })?;
        stream
            .set_read_timeout(Some(READ_TIMEOUT))
            .map_err(|e| fail(e.to_string()))?;
        Ok(StreamSource {
            name: name.clone(),
            reader: BufReader::with_capacity(1 << 16, stream),
            next: 0,
            ended: false,
        })
    }
}

impl FrameSource for StreamSource {
    fn next_frame(&mut self) -> Result<Option<Frame>, VisionError> {
        if self.ended {
            return Ok(None);
        }
        let fail = |message: String| VisionError::Source {
            source_name: self.name.clone(),
            message,
        };
        let f = match frame_stream::read_frame(&mut self.reader, self.next) {
            Ok(Some(f)) => f,
            Ok(None) => {
                self.ended = true;
                return Ok(None);
            }
            Err(LiveError::Timeout { .. }) => {
                return Err(fail(format!(
                    "no frame for {} ms",
                    READ_TIMEOUT.as_millis()
                )));
            }
            Err(e) => {
                self.ended = true;
                return Err(fail(format!("{e}; the stream is closed")));
            }
        };
        let index = self.next;
        self.next += 1;
        let g = f.image;
        let image = GrayImage::from_raw(g.width_px, g.height_px, g.pixels)
            .ok_or_else(|| fail(format!("frame {index}: pixel count does not match")))?;
        Ok(Some(Frame {
            index,
            t_s: f.t_s,
            image,
            origin: format!("{} frame {index}", self.name),
        }))
    }

    fn name(&self) -> &str {
        &self.name
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use brids_live::frame_stream::{GrayFrame, StreamFrame};
    use std::io::Write;
    use std::net::TcpListener;

    #[test]
    fn frames_arrive_in_order_and_a_bad_one_ends_the_source() {
        let listener = TcpListener::bind("127.0.0.1:0").unwrap();
        let addr = listener.local_addr().unwrap();
        let sender = std::thread::spawn(move || {
            let (mut s, _) = listener.accept().unwrap();
            for k in 0..2u8 {
                let f = StreamFrame {
                    t_s: f64::from(k) * 0.5,
                    captured_unix_us: 0,
                    image: GrayFrame {
                        width_px: 2,
                        height_px: 2,
                        pixels: vec![k; 4],
                    },
                };
                frame_stream::write_frame(&mut s, &f).unwrap();
            }
            s.write_all(b"BRIDSFRAME/1 2 2 1.0 0\nab").unwrap();
        });
        let mut src = StreamSource::connect(addr, false).unwrap();
        for k in 0..2u8 {
            let f = src.next_frame().unwrap().unwrap();
            assert_eq!((f.index, f.t_s), (u64::from(k), f64::from(k) * 0.5));
            assert_eq!(f.image.as_raw(), &vec![k; 4]);
        }
        sender.join().unwrap();
        let err = src.next_frame().unwrap_err().to_string();
        assert!(
            err.contains("frame 2: truncated: the stream ended after 2 of 4 pixel bytes"),
            "{err}"
        );
        assert!(src.next_frame().unwrap().is_none());
        let remote: SocketAddr = "10.1.2.3:4000".parse().unwrap();
        let refused = StreamSource::connect(remote, false)
            .err()
            .unwrap()
            .to_string();
        assert!(refused.contains("not a loopback address"), "{refused}");
    }
}
