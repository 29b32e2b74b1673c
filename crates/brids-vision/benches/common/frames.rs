//! The next `n` frames of a synthetic sequence as frame-stream pictures: what the
//! `camera_loop` and `live_camera` benches send (each reaches this file by path).

use brids_live::frame_stream::GrayFrame;
use brids_vision::Sequence;

/// `n` frames of `seq`, in order.
pub fn gray_frames(seq: &mut Sequence, n: usize) -> Vec<GrayFrame> {
    (0..n)
        .map(|_| {
            let img = seq.next_frame().unwrap().0;
            GrayFrame {
                width_px: img.width(),
                height_px: img.height(),
                pixels: img.into_raw(),
            }
        })
        .collect()
}
