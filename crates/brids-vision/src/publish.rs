//! Tracked poses for other programs: a frame's poses as brids-live's publisher sends
//! them (`brids track --publish`), with TUIO session ids stable per object.

use crate::{FrameTrack, Object, TrackerConfig};
use brids_live::pose_publish::PublishedPose;

/// The poses of `track` with session ids: robot `k` of `config.robot_markers` (0-based)
/// is `k + 1`, the beetle `robots + 1` (the fake lab's numbering); a robot tag not in
/// the list (cannot happen for a tracker built from `config`) is left out.
pub fn published_poses(track: &FrameTrack, config: &TrackerConfig) -> Vec<PublishedPose> {
    let n = config.robot_markers.len();
    track
        .objects
        .iter()
        .filter_map(|o| {
            let index = match o.object {
                Object::Robot(id) => config.robot_markers.iter().position(|&m| m == id)?,
                Object::Beetle => n,
            };
            Some(PublishedPose {
                session_id: index as i32 + 1,
                pose: o.pose,
            })
        })
        .collect()
}
