//! A V4L2 camera as a frame source (the `v4l2` feature, through the `v4l` crate): a
//! device path, a requested resolution and pixel format, frames turned to grayscale
//! (GREY copied, YUYV's luma bytes taken, MJPG decoded). Errors name the device.

use crate::{Frame, FrameSource, VisionError};
use image::GrayImage;
use std::path::Path;
use std::time::{Duration, Instant};
use v4l::buffer::Type;
use v4l::capability::Flags;
use v4l::io::mmap::Stream;
use v4l::io::traits::CaptureStream;
use v4l::video::Capture;
use v4l::{Device, FourCC};

/// Mapped buffers the driver fills in turn.
const BUFFERS: u32 = 4;

/// The pixel formats read, in order of preference.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PixelFormat {
    /// 8-bit grayscale (`GREY`).
    Grey,
    /// Packed YUV 4:2:2 (`YUYV`): the luma of every pixel is taken.
    Yuyv,
    /// Motion JPEG (`MJPG`): each frame decoded.
    Mjpg,
}

impl PixelFormat {
    fn fourcc(self) -> FourCC {
        FourCC::new(match self {
            PixelFormat::Grey => b"GREY",
            PixelFormat::Yuyv => b"YUYV",
            PixelFormat::Mjpg => b"MJPG",
        })
    }

    fn of(f: FourCC) -> Option<PixelFormat> {
        [PixelFormat::Grey, PixelFormat::Yuyv, PixelFormat::Mjpg]
            .into_iter()
            .find(|p| p.fourcc() == f)
    }
}

/// What to ask the camera for.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct V4l2Settings {
    /// Width, pixels (default 1280; the driver may pick the nearest it has).
    pub width_px: u32,
    /// Height, pixels (default 960).
    pub height_px: u32,
    /// Pixel format (default YUYV, which nearly every webcam has).
    pub format: PixelFormat,
    /// How long to wait for a frame before giving up, ms (default 2000).
    pub timeout_ms: u64,
    /// Frames to capture, then the source ends (default 300: 10 s at 30 frames/s).
    pub frames: u64,
}

impl Default for V4l2Settings {
    fn default() -> Self {
        Self {
            width_px: 1280,
            height_px: 960,
            format: PixelFormat::Yuyv,
            timeout_ms: 2000,
            frames: 300,
        }
    }
}

/// A V4L2 capture device.
pub struct V4l2Source {
    name: String,
    stream: Stream<'static>,
    width: u32,
    height: u32,
    stride: usize,
    format: PixelFormat,
    started: Instant,
    index: u64,
    frames: u64,
    // Held so the device stays open while the stream uses it.
    _device: Device,
}

impl std::fmt::Debug for V4l2Source {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("V4l2Source")
            .field("name", &self.name)
            .field("size", &(self.width, self.height))
            .field("format", &self.format)
            .finish()
    }
}

impl V4l2Source {
    /// Opens `path` (e.g. `/dev/video0`), checks it is a streaming capture device and
    /// sets the format. A missing path, a file that is not a V4L2 device or a format the
    /// camera does not give is an error naming the device.
    pub fn open(path: &Path, settings: V4l2Settings) -> Result<V4l2Source, VisionError> {
        let name = path.display().to_string();
        let err = |message: String| VisionError::Source {
            source_name: name.clone(),
            message,
        };
        if !path.exists() {
            return Err(err("no such device".into()));
        }
        let device = Device::with_path(path).map_err(|e| err(format!("cannot open: {e}")))?;
        let caps = device
            .query_caps()
            .map_err(|e| err(format!("not a V4L2 device (VIDIOC_QUERYCAP: {e})")))?;
        if !caps
            .capabilities
            .contains(Flags::VIDEO_CAPTURE | Flags::STREAMING)
        {
            return Err(err(format!(
                "{} ({}) is not a streaming video capture device",
                caps.card, caps.driver
            )));
        }
        let mut fmt = device
            .format()
            .map_err(|e| err(format!("reading the format: {e}")))?;
        fmt.width = settings.width_px;
        fmt.height = settings.height_px;
        fmt.fourcc = settings.format.fourcc();
        let fmt = device
            .set_format(&fmt)
            .map_err(|e| err(format!("setting the format: {e}")))?;
        let format = PixelFormat::of(fmt.fourcc).ok_or_else(|| {
            err(format!(
                "the camera gives {} instead of {:?}; try another --v4l2-format",
                fmt.fourcc, settings.format
            ))
        })?;
        let mut stream = Stream::with_buffers(&device, Type::VideoCapture, BUFFERS)
            .map_err(|e| err(format!("mapping buffers: {e}")))?;
        stream.set_timeout(Duration::from_millis(settings.timeout_ms));
        Ok(V4l2Source {
            name,
            stream,
            width: fmt.width,
            height: fmt.height,
            stride: fmt.stride as usize,
            format,
            started: Instant::now(),
            index: 0,
            frames: settings.frames,
            _device: device,
        })
    }

    /// The frame size the driver chose, pixels.
    pub fn size(&self) -> (u32, u32) {
        (self.width, self.height)
    }
}

/// A captured buffer as grayscale; `None` when it is too short for the format.
fn to_gray(bytes: &[u8], w: u32, h: u32, stride: usize, f: PixelFormat) -> Option<GrayImage> {
    let (wu, hu) = (w as usize, h as usize);
    let bpp = match f {
        PixelFormat::Grey => 1,
        PixelFormat::Yuyv => 2,
        PixelFormat::Mjpg => {
            let img = image::load_from_memory_with_format(bytes, image::ImageFormat::Jpeg).ok()?;
            return Some(img.to_luma8());
        }
    };
    let stride = stride.max(wu * bpp);
    if bytes.len() < stride * (hu.max(1) - 1) + wu * bpp {
        return None;
    }
    let mut px = Vec::with_capacity(wu * hu);
    for row in 0..hu {
        let line = &bytes[row * stride..row * stride + wu * bpp];
        px.extend(line.iter().step_by(bpp));
    }
    GrayImage::from_raw(w, h, px)
}

impl FrameSource for V4l2Source {
    fn next_frame(&mut self) -> Result<Option<Frame>, VisionError> {
        if self.index >= self.frames {
            return Ok(None);
        }
        let (bytes, _meta) = self.stream.next().map_err(|e| VisionError::Source {
            source_name: self.name.clone(),
            message: format!("capturing a frame: {e}"),
        })?;
        let image =
            to_gray(bytes, self.width, self.height, self.stride, self.format).ok_or_else(|| {
                VisionError::Frame {
                    path: self.name.clone().into(),
                    message: format!(
                        "a {:?} frame of {} bytes does not hold {} × {} pixels",
                        self.format,
                        bytes.len(),
                        self.width,
                        self.height
                    ),
                }
            })?;
        let frame = Frame {
            index: self.index,
            t_s: self.started.elapsed().as_secs_f64(),
            image,
            origin: format!("{}#{}", self.name, self.index),
        };
        self.index += 1;
        Ok(Some(frame))
    }

    fn name(&self) -> &str {
        &self.name
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn yuyv_keeps_the_luma_bytes_and_honours_the_stride() {
        // 2 × 2 pixels, rows of 4 bytes padded to 6: Y U Y V _ _.
        let bytes = [10, 99, 20, 99, 0, 0, 30, 99, 40, 99, 0, 0];
        let g = to_gray(&bytes, 2, 2, 6, PixelFormat::Yuyv).unwrap();
        assert_eq!(g.into_raw(), [10, 20, 30, 40]);
        let g = to_gray(&[1, 2, 3, 4], 2, 2, 2, PixelFormat::Grey).unwrap();
        assert_eq!(g.into_raw(), [1, 2, 3, 4]);
        // One byte short.
        assert!(to_gray(&bytes[..9], 2, 2, 6, PixelFormat::Yuyv).is_none());
    }

    #[test]
    fn a_missing_device_and_a_plain_file_are_named_errors() {
        let e = V4l2Source::open(Path::new("/dev/video-none-97"), V4l2Settings::default())
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("/dev/video-none-97") && e.contains("no such device"),
            "{e}"
        );
        let dir = tempfile::tempdir().unwrap();
        let file = dir.path().join("not-a-camera");
        std::fs::write(&file, b"hello").unwrap();
        let e = V4l2Source::open(&file, V4l2Settings::default())
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("not-a-camera") && e.contains("not a V4L2 device"),
            "{e}"
        );
    }
}
