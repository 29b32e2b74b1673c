//! The placement protocol between the host and whoever places beetles on the table when
//! that is not a person at the terminal: the fake lab (`brids fake-lab`), or any lab
//! automation that wants to speak it.
//!
//! JSON lines over a loopback TCP connection the host opens to the rig's
//! `table.control` address. One request per line, one reply per request:
//!
//! | request | reply |
//! | --- | --- |
//! | `{"place":{"beetle":N,"seed":S}}` | `{"placed":{"beetle":N}}` once beetle N is on the table, or `{"error":"..."}` |
//! | `{"shutdown":{}}` | `{"stopping":{}}`, then the fake lab ends |
//!
//! `beetle` is the beetle's id in the experiment (0-based, as in
//! `brids_env::Environment::reset`), `seed` the episode's seed (the fake lab draws the
//! start pose from it by the simulator's rules). A line that is not a request is
//! answered `{"error":"..."}` naming what was wrong; the connection stays open.

use crate::LiveError;
use crate::pose_source::check_loopback;
use crate::pose_tcp::Connection;
use serde::{Deserialize, Serialize};
use std::io::{ErrorKind, Read, Write};
use std::net::{SocketAddr, TcpListener, TcpStream};
use std::time::{Duration, Instant};

const WHAT_REQUEST: &str = "table request";
const WHAT_REPLY: &str = "table reply";
/// A request or reply line may not be longer than this, bytes.
pub const MAX_LINE_BYTES: usize = 4096;

/// What the host asks the table.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", deny_unknown_fields)]
pub enum TableRequest {
    /// Put beetle `beetle` (0-based id) on the table for an episode of seed `seed`.
    Place {
        /// The beetle's id in the experiment.
        beetle: u32,
        /// The episode's seed.
        seed: u64,
    },
    /// End the fake lab.
    Shutdown {},
}

/// What the table answers.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", deny_unknown_fields)]
pub enum TableReply {
    /// The beetle is on the table.
    Placed {
        /// The beetle's id.
        beetle: u32,
    },
    /// The fake lab is ending.
    Stopping {},
    /// The request was not carried out; the message says why.
    Error(String),
}

/// One JSON line (without newline) for a request.
pub fn encode_request(r: &TableRequest) -> String {
    // Integers and unit structs always serialize.
    serde_json::to_string(r).unwrap_or_default()
}

/// One JSON line (without newline) for a reply.
pub fn encode_reply(r: &TableReply) -> String {
    serde_json::to_string(r).unwrap_or_default()
}

fn decode<T: serde::de::DeserializeOwned>(what: &'static str, line: &str) -> Result<T, LiveError> {
    let line = line.trim();
    if line.len() > MAX_LINE_BYTES {
        return Err(LiveError::malformed(
            what,
            format!("a line of {} bytes (at most {MAX_LINE_BYTES})", line.len()),
        ));
    }
    serde_json::from_str(line).map_err(|e| LiveError::malformed(what, format!("{line:?}: {e}")))
}

/// Parses a request line.
pub fn decode_request(line: &str) -> Result<TableRequest, LiveError> {
    decode(WHAT_REQUEST, line)
}

/// Parses a reply line.
pub fn decode_reply(line: &str) -> Result<TableReply, LiveError> {
    decode(WHAT_REPLY, line)
}

/// Sends one request to the table at `addr` (loopback only) and waits for its reply:
/// connecting, writing and reading each within what is left of `timeout`.
pub fn request(
    addr: SocketAddr,
    req: &TableRequest,
    timeout: Duration,
) -> Result<TableReply, LiveError> {
    let name = format!("table control {addr}");
    check_loopback(addr, false, &name)?;
    let deadline = Instant::now() + timeout;
    let io = |e| LiveError::io(name.clone(), e);
    let mut stream = TcpStream::connect_timeout(&addr, timeout).map_err(io)?;
    stream
        .set_write_timeout(Some(remaining(deadline)))
        .map_err(io)?;
    let mut line = encode_request(req);
    line.push('\n');
    stream.write_all(line.as_bytes()).map_err(io)?;
    let mut got = Vec::new();
    let mut buf = [0u8; 512];
    let timed_out = || LiveError::Timeout {
        what: format!("{name}: the answer to {}", encode_request(req)),
        timeout_ms: timeout.as_millis() as u64,
    };
    loop {
        let left = remaining(deadline);
        if left.is_zero() {
            return Err(timed_out());
        }
        stream.set_read_timeout(Some(left)).map_err(io)?;
        match stream.read(&mut buf) {
            Ok(0) => {
                return Err(LiveError::malformed(
                    WHAT_REPLY,
                    format!("{name} closed the connection after {} bytes", got.len()),
                ));
            }
            Ok(n) => got.extend_from_slice(&buf[..n]),
            Err(e) if matches!(e.kind(), ErrorKind::WouldBlock | ErrorKind::TimedOut) => {
                return Err(timed_out());
            }
            Err(e) if e.kind() == ErrorKind::Interrupted => {}
            Err(e) => return Err(io(e)),
        }
        if let Some(end) = got.iter().position(|&b| b == b'\n') {
            return decode_reply(&String::from_utf8_lossy(&got[..end]));
        }
        if got.len() > MAX_LINE_BYTES {
            return Err(LiveError::malformed(
                WHAT_REPLY,
                format!("no line end in {} bytes", got.len()),
            ));
        }
    }
}

/// Asks the table to place beetle `beetle` for an episode of seed `seed` and waits for
/// `placed`; an `error` reply, or a reply for another beetle, is an error.
pub fn place(addr: SocketAddr, beetle: u32, seed: u64, timeout: Duration) -> Result<(), LiveError> {
    match request(addr, &TableRequest::Place { beetle, seed }, timeout)? {
        TableReply::Placed { beetle: b } if b == beetle => Ok(()),
        other => Err(LiveError::malformed(
            WHAT_REPLY,
            format!(
                "asked to place beetle {beetle}, the table answered {}",
                encode_reply(&other)
            ),
        )),
    }
}

fn remaining(deadline: Instant) -> Duration {
    deadline.saturating_duration_since(Instant::now())
}

/// The table's side: a non-blocking loopback listener polled by its owner (the fake
/// lab's loop), which answers each request with a handler.
pub struct TableServer {
    listener: TcpListener,
    name: String,
    connections: Vec<Connection>,
}

impl TableServer {
    /// Listens on `addr` (loopback only; port 0 picks a free one).
    pub fn bind(addr: SocketAddr) -> Result<Self, LiveError> {
        let name = format!("table control {addr}");
        check_loopback(addr, false, &name)?;
        let listener = TcpListener::bind(addr)
            .and_then(|l| l.set_nonblocking(true).map(|()| l))
            .map_err(|e| LiveError::io(name.clone(), e))?;
        Ok(Self {
            listener,
            name,
            connections: Vec::new(),
        })
    }

    /// The address actually bound.
    pub fn local_addr(&self) -> Result<SocketAddr, LiveError> {
        self.listener
            .local_addr()
            .map_err(|e| LiveError::io(self.name.clone(), e))
    }

    /// Accepts new connections and answers every complete request line received so far
    /// with `handle` (a line that is not a request is answered with an error without
    /// calling it). Never blocks. Returns the requests handled, in order.
    pub fn serve_pending(
        &mut self,
        mut handle: impl FnMut(&TableRequest) -> TableReply,
    ) -> Result<Vec<TableRequest>, LiveError> {
        self.accept()?;
        let mut handled = Vec::new();
        let mut buf = [0u8; 1024];
        self.connections.retain_mut(|c| {
            loop {
                match c.stream.read(&mut buf) {
                    Ok(0) => return false,
                    Ok(n) => c.pending.extend_from_slice(&buf[..n]),
                    Err(e) if e.kind() == ErrorKind::WouldBlock => break,
                    Err(e) if e.kind() == ErrorKind::Interrupted => {}
                    Err(_) => return false,
                }
            }
            while let Some(end) = c.pending.iter().position(|&b| b == b'\n') {
                let line: Vec<u8> = c.pending.drain(..=end).collect();
                let text = String::from_utf8_lossy(&line);
                if text.trim().is_empty() {
                    continue;
                }
                let reply = match decode_request(&text) {
                    Ok(req) => {
                        handled.push(req);
                        handle(&req)
                    }
                    Err(e) => TableReply::Error(e.to_string()),
                };
                let mut out = encode_reply(&reply);
                out.push('\n');
                // The reply is small; a peer that cannot take it is dropped.
                if c.stream.set_nonblocking(false).is_err()
                    || c.stream
                        .set_write_timeout(Some(Duration::from_secs(1)))
                        .is_err()
                    || c.stream.write_all(out.as_bytes()).is_err()
                    || c.stream.set_nonblocking(true).is_err()
                {
                    return false;
                }
            }
            c.pending.len() <= MAX_LINE_BYTES
        });
        Ok(handled)
    }

    fn accept(&mut self) -> Result<(), LiveError> {
        crate::pose_tcp::accept_waiting(&self.listener, &self.name, &mut self.connections)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn requests_and_replies_match_the_documented_lines() {
        let place = TableRequest::Place { beetle: 2, seed: 7 };
        assert_eq!(encode_request(&place), r#"{"place":{"beetle":2,"seed":7}}"#);
        assert_eq!(
            decode_request(r#" {"place": {"beetle": 2, "seed": 7}} "#).unwrap(),
            place
        );
        assert_eq!(
            decode_request(r#"{"shutdown":{}}"#).unwrap(),
            TableRequest::Shutdown {}
        );
        assert_eq!(
            encode_reply(&TableReply::Placed { beetle: 2 }),
            r#"{"placed":{"beetle":2}}"#
        );
        assert_eq!(
            decode_reply(r#"{"error":"no such beetle"}"#).unwrap(),
            TableReply::Error("no such beetle".into())
        );
        assert_eq!(
            decode_reply(r#"{"stopping":{}}"#).unwrap(),
            TableReply::Stopping {}
        );
        // The largest seed survives (u64, not a float).
        let big = TableRequest::Place {
            beetle: 0,
            seed: u64::MAX,
        };
        assert_eq!(decode_request(&encode_request(&big)).unwrap(), big);
    }

    #[test]
    fn malformed_and_truncated_lines_are_clear_errors() {
        let cases = [
            (r#"{"place":{"beetle":2,"seed":7}"#, "EOF"),
            (r#"{"place":{"beetle":2}}"#, "missing field `seed`"),
            (
                r#"{"place":{"beetle":2,"seed":7,"x":1}}"#,
                "unknown field `x`",
            ),
            (r#"{"place":{"beetle":-1,"seed":7}}"#, "beetle"),
            (
                r#"{"plaice":{"beetle":2,"seed":7}}"#,
                "unknown variant `plaice`",
            ),
            (r#"{"place":{"beetle":2.5,"seed":7}}"#, "2.5"),
            ("", "EOF"),
            ("\u{0}\u{1}garbage", "expected"),
        ];
        for (line, needle) in cases {
            let err = decode_request(line).unwrap_err().to_string();
            assert!(
                err.starts_with("table request:") && err.contains(needle),
                "{line:?}: {err}"
            );
        }
        let long = format!("{{\"error\":\"{}\"}}", "x".repeat(MAX_LINE_BYTES));
        assert!(
            decode_reply(&long)
                .unwrap_err()
                .to_string()
                .contains("bytes")
        );
        let err = decode_reply(r#"{"placed":{}}"#).unwrap_err().to_string();
        assert!(
            err.starts_with("table reply:") && err.contains("beetle"),
            "{err}"
        );
    }

    /// Serves `server` on a thread until `stop` requests arrive or 5 s pass.
    fn serve(mut server: TableServer) -> std::thread::JoinHandle<Vec<TableRequest>> {
        std::thread::spawn(move || {
            let mut all = Vec::new();
            let deadline = Instant::now() + Duration::from_secs(5);
            while Instant::now() < deadline {
                let got = server
                    .serve_pending(|r| match *r {
                        TableRequest::Place { beetle, .. } if beetle < 4 => {
                            TableReply::Placed { beetle }
                        }
                        TableRequest::Place { beetle, .. } => {
                            TableReply::Error(format!("beetle {beetle} does not exist"))
                        }
                        TableRequest::Shutdown {} => TableReply::Stopping {},
                    })
                    .unwrap();
                let stop = got.contains(&TableRequest::Shutdown {});
                all.extend(got);
                if stop {
                    break;
                }
                std::thread::sleep(Duration::from_millis(2));
            }
            all
        })
    }

    #[test]
    fn a_client_places_beetles_and_stops_the_server() {
        let server = TableServer::bind("127.0.0.1:0".parse().unwrap()).unwrap();
        let addr = server.local_addr().unwrap();
        let thread = serve(server);
        let t = Duration::from_secs(2);
        place(addr, 3, 11, t).unwrap();
        let err = place(addr, 9, 11, t).unwrap_err().to_string();
        assert!(err.contains("beetle 9 does not exist"), "{err}");
        // A garbage line on a raw connection is answered with an error, not a hang-up.
        let mut raw = TcpStream::connect(addr).unwrap();
        raw.write_all(b"hello\n").unwrap();
        raw.set_read_timeout(Some(t)).unwrap();
        let mut buf = [0u8; 256];
        let n = raw.read(&mut buf).unwrap();
        let reply = decode_reply(&String::from_utf8_lossy(&buf[..n])).unwrap();
        assert!(matches!(reply, TableReply::Error(m) if m.contains("hello")));
        assert_eq!(
            request(addr, &TableRequest::Shutdown {}, t).unwrap(),
            TableReply::Stopping {}
        );
        let handled = thread.join().unwrap();
        assert_eq!(
            handled,
            [
                TableRequest::Place {
                    beetle: 3,
                    seed: 11
                },
                TableRequest::Place {
                    beetle: 9,
                    seed: 11
                },
                TableRequest::Shutdown {}
            ]
        );
    }

    #[test]
    fn a_silent_table_times_out_and_a_closed_port_is_refused() {
        let listener = TcpListener::bind("127.0.0.1:0").unwrap();
        let addr = listener.local_addr().unwrap();
        let err = place(addr, 0, 1, Duration::from_millis(100)).unwrap_err();
        assert!(
            matches!(
                err,
                LiveError::Timeout {
                    timeout_ms: 100,
                    ..
                }
            ),
            "{err}"
        );
        drop(listener);
        assert!(matches!(
            place(addr, 0, 1, Duration::from_millis(100)).unwrap_err(),
            LiveError::Io { .. }
        ));
        let remote: SocketAddr = "10.0.0.1:9".parse().unwrap();
        assert!(place(remote, 0, 1, Duration::from_millis(100)).is_err());
        assert!(TableServer::bind("0.0.0.0:0".parse().unwrap()).is_err());
    }
}
