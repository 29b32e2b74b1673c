//! TUIO 1.1 object messages (reacTIVision and most fiducial trackers), decoded from
//! OSC with the `rosc` crate.
//!
//! A tracker sends one OSC bundle per camera frame holding messages at the address
//! `/tuio/2Dobj`: `source NAME` (optional), `alive s1 s2 ...` (the session ids still
//! seen), one `set s i x y a X Y A m r` per object (session id, class id = the
//! fiducial's marker id, normalized position 0-1, angle in radians, velocities and
//! accelerations), and `fseq f` (the frame number). Other addresses (`/tuio/2Dcur`,
//! `/tuio/2Dblb`) are ignored.

use crate::LiveError;
use rosc::{OscMessage, OscPacket, OscType};

const WHAT: &str = "TUIO";
const ADDRESS: &str = "/tuio/2Dobj";
/// Bundles nested deeper than this are refused (a frame has one level).
const MAX_DEPTH: usize = 4;

/// One `set` message: an object as the tracker sees it, in its own coordinates.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TuioObject {
    /// The tracker's session id for this sighting.
    pub session_id: i32,
    /// The fiducial (marker) id.
    pub class_id: i32,
    /// Normalized x, 0-1 left to right.
    pub x: f32,
    /// Normalized y, 0-1 top to bottom (image rows).
    pub y: f32,
    /// Angle, radians.
    pub angle_rad: f32,
}

/// Everything one UDP datagram said about objects.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct TuioFrame {
    /// The frame number, if an `fseq` message came.
    pub fseq: Option<i32>,
    /// Session ids in the `alive` message, if one came.
    pub alive: Option<Vec<i32>>,
    /// The `set` messages, in order.
    pub objects: Vec<TuioObject>,
}

/// Decodes one UDP datagram.
pub fn decode_datagram(bytes: &[u8]) -> Result<TuioFrame, LiveError> {
    let (_rest, packet) = rosc::decoder::decode_udp(bytes)
        .map_err(|e| LiveError::malformed(WHAT, format!("not an OSC packet: {e}")))?;
    let mut frame = TuioFrame::default();
    collect(&packet, 0, &mut frame)?;
    Ok(frame)
}

/// Encodes a frame as a tracker sends it: one OSC bundle (time tag "immediately")
/// holding `source NAME`, `alive` (the frame's `alive`, or else its objects' session
/// ids), one `set` per object (velocities and accelerations 0) and `fseq` (when
/// given). What the fake lab's tracker sends.
pub fn encode_frame(frame: &TuioFrame, source: &str) -> Vec<u8> {
    let msg = |args: Vec<OscType>| {
        OscPacket::Message(OscMessage {
            addr: ADDRESS.into(),
            args,
        })
    };
    let alive = frame
        .alive
        .clone()
        .unwrap_or_else(|| frame.objects.iter().map(|o| o.session_id).collect());
    let mut content = vec![
        msg(vec!["source".to_string().into(), source.to_string().into()]),
        msg(std::iter::once(OscType::from("alive".to_string()))
            .chain(alive.into_iter().map(OscType::Int))
            .collect()),
    ];
    for o in &frame.objects {
        let mut args = vec![
            "set".to_string().into(),
            OscType::Int(o.session_id),
            OscType::Int(o.class_id),
        ];
        args.extend([o.x, o.y, o.angle_rad, 0.0, 0.0, 0.0, 0.0, 0.0].map(OscType::Float));
        content.push(msg(args));
    }
    if let Some(f) = frame.fseq {
        content.push(msg(vec!["fseq".to_string().into(), OscType::Int(f)]));
    }
    let bundle = OscPacket::Bundle(rosc::OscBundle {
        timetag: rosc::OscTime::from((0, 1)),
        content,
    });
    // Strings, ints and floats always encode.
    rosc::encoder::encode(&bundle).unwrap_or_default()
}

fn collect(packet: &OscPacket, depth: usize, frame: &mut TuioFrame) -> Result<(), LiveError> {
    match packet {
        OscPacket::Message(m) => message(m, frame),
        OscPacket::Bundle(b) if depth < MAX_DEPTH => {
            for p in &b.content {
                collect(p, depth + 1, frame)?;
            }
            Ok(())
        }
        OscPacket::Bundle(_) => Err(LiveError::malformed(
            WHAT,
            format!("bundles nested deeper than {MAX_DEPTH}"),
        )),
    }
}

fn message(m: &OscMessage, frame: &mut TuioFrame) -> Result<(), LiveError> {
    if m.addr != ADDRESS {
        return Ok(());
    }
    let bad = |why: String| LiveError::malformed(WHAT, format!("{ADDRESS} {why}"));
    let (command, args) = match m.args.split_first() {
        Some((OscType::String(c), args)) => (c.as_str(), args),
        _ => return Err(bad("message without a command string".into())),
    };
    match command {
        "set" => frame.objects.push(set(args).map_err(bad)?),
        "alive" => {
            let ids = args
                .iter()
                .map(|a| int(a, "alive session id"))
                .collect::<Result<Vec<_>, _>>()
                .map_err(bad)?;
            frame.alive = Some(ids);
        }
        "fseq" => match args {
            [a] => frame.fseq = Some(int(a, "fseq").map_err(bad)?),
            _ => return Err(bad(format!("fseq has {} arguments, not 1", args.len()))),
        },
        "source" => {}
        other => return Err(bad(format!("unknown command {other:?}"))),
    }
    Ok(())
}

/// `set s i x y a X Y A m r`: ten arguments; velocities and accelerations are checked
/// for type but not kept (the host differentiates poses itself).
fn set(args: &[OscType]) -> Result<TuioObject, String> {
    if args.len() != 10 {
        return Err(format!("set has {} arguments, not 10", args.len()));
    }
    for (k, a) in args[5..].iter().enumerate() {
        float(a, ["X", "Y", "A", "m", "r"][k])?;
    }
    Ok(TuioObject {
        session_id: int(&args[0], "session id")?,
        class_id: int(&args[1], "class id")?,
        x: float(&args[2], "x")?,
        y: float(&args[3], "y")?,
        angle_rad: float(&args[4], "angle")?,
    })
}

fn int(a: &OscType, name: &str) -> Result<i32, String> {
    match a {
        OscType::Int(v) => Ok(*v),
        other => Err(format!("{name} should be an int32, got {other:?}")),
    }
}

fn float(a: &OscType, name: &str) -> Result<f32, String> {
    match a {
        OscType::Float(v) if v.is_finite() => Ok(*v),
        other => Err(format!("{name} should be a finite float32, got {other:?}")),
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    /// `/tuio/2Dobj set 5 3 0.5 0.25 1.0 0 0 0 0 0`, written out byte by byte.
    pub(crate) const SET_MESSAGE: &[u8] = b"/tuio/2Dobj\0\
        ,siiffffffff\0\0\0\0\
        set\0\
        \x00\x00\x00\x05\
        \x00\x00\x00\x03\
        \x3f\x00\x00\x00\
        \x3e\x80\x00\x00\
        \x3f\x80\x00\x00\
        \0\0\0\0\0\0\0\0\0\0\0\0\0\0\0\0\0\0\0\0";

    /// A whole frame as a tracker sends it, through [`encode_frame`].
    pub(crate) fn frame_bytes(objects: &[(i32, i32, f32, f32, f32)], fseq: i32) -> Vec<u8> {
        let frame = TuioFrame {
            fseq: Some(fseq),
            alive: None,
            objects: objects
                .iter()
                .map(|&(session_id, class_id, x, y, angle_rad)| TuioObject {
                    session_id,
                    class_id,
                    x,
                    y,
                    angle_rad,
                })
                .collect(),
        };
        encode_frame(&frame, "fake@127.0.0.1")
    }

    #[test]
    fn hand_written_set_message_decodes() {
        assert_eq!(SET_MESSAGE.len(), 72);
        let f = decode_datagram(SET_MESSAGE).unwrap();
        assert_eq!(f.fseq, None);
        assert_eq!(
            f.objects,
            [TuioObject {
                session_id: 5,
                class_id: 3,
                x: 0.5,
                y: 0.25,
                angle_rad: 1.0
            }]
        );
    }

    #[test]
    fn a_frame_bundle_gives_objects_alive_and_fseq() {
        let bytes = frame_bytes(&[(1, 10, 0.1, 0.2, 0.0), (2, 11, 0.9, 0.8, 3.0)], 42);
        let f = decode_datagram(&bytes).unwrap();
        assert_eq!(f.fseq, Some(42));
        assert_eq!(f.alive, Some(vec![1, 2]));
        assert_eq!(
            f.objects.iter().map(|o| o.class_id).collect::<Vec<_>>(),
            [10, 11]
        );
    }

    #[test]
    fn truncated_and_malformed_datagrams_are_errors() {
        for cut in [0, 3, 12, 30, 71] {
            let err = decode_datagram(&SET_MESSAGE[..cut])
                .unwrap_err()
                .to_string();
            assert!(err.starts_with("TUIO:"), "{cut}: {err}");
        }
        // x sent as an int: the type tag says 'i' where 'f' belongs.
        let mut wrong = SET_MESSAGE.to_vec();
        wrong[16] = b'i';
        let err = decode_datagram(&wrong).unwrap_err().to_string();
        assert!(err.contains("x should be a finite float32"), "{err}");
        let nine_args = frame_bytes(&[], 1);
        assert!(decode_datagram(&nine_args).is_ok());
        let unknown = rosc::encoder::encode(&OscPacket::Message(OscMessage {
            addr: ADDRESS.into(),
            args: vec!["jump".to_string().into()],
        }))
        .unwrap();
        assert!(
            decode_datagram(&unknown)
                .unwrap_err()
                .to_string()
                .contains("\"jump\"")
        );
    }

    #[test]
    fn other_tuio_profiles_are_ignored() {
        let cursor = rosc::encoder::encode(&OscPacket::Message(OscMessage {
            addr: "/tuio/2Dcur".into(),
            args: vec!["set".to_string().into(), OscType::Int(1)],
        }))
        .unwrap();
        assert_eq!(decode_datagram(&cursor).unwrap(), TuioFrame::default());
    }
}
