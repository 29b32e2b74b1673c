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
            .map(|pose| Received { pose, arrived })
            .collect();
        self.last = Some(track);
        Ok(out)
    }

    fn stats(&self) -> &SourceStats {
        &self.stats
    }
}
