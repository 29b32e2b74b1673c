//! `brids track --publish`'s seam: a synthetic sequence tracked and published to
//! loopback, received by brids-live's own pose sources (JSON lines in arena cm, TUIO
//! normalized through a calibration) and compared with the synthetic camera's truth.
#![cfg(feature = "apriltag")]

use brids_live::pose_publish::PosePublisher;
use brids_live::pose_source::{JsonUdpSource, PoseSource, TuioUdpSource};
use brids_live::rig::TrackerKind;
use brids_live::{Calibration, Pose, Quality};
use brids_vision::{
    Background, Conditions, Sequence, SequenceSpec, Tracker, TrackerConfig, published_poses,
};
use std::net::SocketAddr;
use std::time::Duration;

const FRAMES: usize = 12;

fn loopback() -> SocketAddr {
    "127.0.0.1:0".parse().unwrap()
}

/// Every pose received for one sent frame (each send is one datagram).
fn receive(source: &mut dyn PoseSource) -> Vec<Pose> {
    let got = source.poll(Duration::from_secs(2)).unwrap();
    assert!(!got.is_empty(), "nothing received within 2 s");
    got.into_iter().map(|r| r.pose).collect()
}

#[test]
fn published_poses_arrive_through_the_live_sources_within_the_accuracy_bounds() {
    let spec = SequenceSpec::new(960, 720, Conditions::MILD).unwrap();
    let cfg = TrackerConfig::new(
        spec.camera.px_to_cm().unwrap(),
        spec.arena_width_cm,
        spec.arena_height_cm,
        spec.robot_markers.clone(),
        0,
    );
    // TUIO normalized over the platform with image rows growing downwards.
    let tuio_cal = Calibration {
        scale_x: spec.arena_width_cm,
        scale_y: spec.arena_height_cm,
        flip_y: true,
        ..Calibration::IDENTITY
    };
    let mut seq = Sequence::new(spec, 5).unwrap();
    let mut tracker = Tracker::new(cfg).unwrap();
    tracker.set_background(Background::from_image(&seq.background().unwrap()));

    let mut json_in = JsonUdpSource::bind(loopback(), Calibration::IDENTITY, false).unwrap();
    let mut tuio_in = TuioUdpSource::bind(loopback(), tuio_cal, false).unwrap();
    let mut json_out = PosePublisher::open(
        TrackerKind::JsonUdp,
        json_in.local_addr().unwrap(),
        Calibration::IDENTITY,
        false,
        "test",
    )
    .unwrap();
    let mut tuio_out = PosePublisher::open(
        TrackerKind::TuioUdp,
        tuio_in.local_addr().unwrap(),
        tuio_cal,
        false,
        "test",
    )
    .unwrap();

    for _ in 0..FRAMES {
        let (img, truth) = seq.next_frame().unwrap();
        let track = tracker.track_frame(&img, truth.t_s).unwrap();
        let poses = published_poses(&track, tracker.config());
        json_out.send(&poses).unwrap();
        tuio_out.send(&poses).unwrap();
        let json = receive(&mut json_in);
        let tuio = receive(&mut tuio_in);
        // Two robots and the beetle, each in both protocols.
        assert_eq!(json.len(), 3, "{json:?}");
        assert_eq!(tuio.len(), 3, "{tuio:?}");
        for (k, r) in truth.scene.robots.iter().enumerate() {
            for got in [json[k], tuio[k]] {
                assert_eq!(got.marker_id, r.marker_id);
                let d = (got.x_cm - r.pose.pos.x).hypot(got.y_cm - r.pose.pos.y);
                // The robot bound, 0.5 cm (TUIO's f32 adds under 1e-5 cm).
                assert!(d <= 0.5, "robot {k}: {got:?} vs {:?}", r.pose);
                let dh = brids_geom::wrap_angle(got.heading_rad - r.pose.heading_rad);
                assert!(dh.abs().to_degrees() <= 3.0, "robot {k}: {got:?}");
            }
        }
        // JSON lines carry the time stamp and quality as tracked.
        assert!((json[0].t_s - truth.t_s).abs() < 1e-9);
        assert_eq!(json[0].quality, Quality::Good);
        let b = truth.scene.beetle.unwrap();
        for got in [json[2], tuio[2]] {
            assert_eq!(got.marker_id, 0);
            let d = (got.x_cm - b.pose.pos.x).hypot(got.y_cm - b.pose.pos.y);
            assert!(d <= 1.0, "beetle {got:?} vs {:?}", b.pose);
        }
    }
    assert_eq!(json_in.stats().malformed + tuio_in.stats().malformed, 0);
}
