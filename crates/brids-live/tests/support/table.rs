//! A small fake table for end-to-end tests of the live world through the real
//! protocols: robots on pseudo-terminals speaking advanced sercom (wheel speeds move
//! them by unicycle kinematics, the pump line switches their pump), a tracker
//! publishing JSON-lines poses over loopback UDP, and a placement that puts the beetle
//! at the start. The beetle walks away from the nearest robot at 2 cm/s while any pump
//! blows. Everything runs on the experiment clock (`time_scale`) and stops when the
//! table is dropped.

use brids_live::LiveError;
use brids_live::placement::Placement;
use brids_live::pose_json::encode_line;
use brids_live::sercom::LineSplitter;
use brids_live::{Pose, Quality};
use serialport::{SerialPort, TTYPort};
use std::io::{Read, Write};
use std::net::{SocketAddr, UdpSocket};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

/// Steps per cm and wheel base of an e-puck (as the simulator's defaults).
const STEPS_PER_CM: f64 = 1000.0 / (std::f64::consts::PI * 4.1);
const WHEEL_BASE_CM: f64 = 5.3;

/// One robot on the table.
#[derive(Debug, Clone, Copy, Default)]
pub struct Body {
    pub x: f64,
    pub y: f64,
    pub heading: f64,
    pub left: f64,
    pub right: f64,
    pub pump: bool,
}

/// What the table holds.
#[derive(Debug, Default)]
pub struct State {
    pub robots: Vec<Body>,
    pub beetle: (f64, f64),
    /// Every sercom line each robot received.
    pub lines: Vec<Vec<String>>,
    /// When each of those lines arrived.
    pub stamps: Vec<Vec<Instant>>,
    /// Beetles placed, in order.
    pub placed: Vec<usize>,
    /// When set, the tracker stops publishing the beetle (a tracking loss).
    pub hide_beetle: bool,
    /// When set, robot 0 stops answering (a lost link).
    pub mute_robot0: bool,
    /// When set, robot 0 answers every line with bytes that are no sercom reply.
    pub garble_robot0: bool,
    /// When set, the tracker publishes nothing at all (a tracker that stopped).
    pub tracker_off: bool,
    /// Wall ms between two frames of poses (0: every 2 ms, the table's step).
    pub frame_ms: u64,
    /// Frames of poses sent.
    pub frames_sent: u64,
}

pub struct FakeTable {
    pub state: Arc<Mutex<State>>,
    pub ports: Vec<String>,
    stop: Arc<AtomicBool>,
    threads: Vec<JoinHandle<()>>,
}

impl Drop for FakeTable {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::SeqCst);
        for t in self.threads.drain(..) {
            t.join().unwrap();
        }
    }
}

pub const START: (f64, f64) = (20.0, 20.0);

fn robot_starts(n: usize) -> Vec<Body> {
    (0..n)
        .map(|k| Body {
            x: 15.0 + 25.0 * k as f64,
            y: 70.0,
            ..Body::default()
        })
        .collect()
}

fn reply(line: &str) -> &'static str {
    match line.chars().next() {
        Some('D') => "d\r\n",
        Some('S') => "s\r\n",
        Some('W') => "w\r\n",
        Some('V') => "v,Version 1.2.2 August 2008 GCtronic\r\n",
        _ => "z,Command not found\r\n",
    }
}

fn obey(line: &str, body: &mut Body) {
    let mut parts = line.split(',');
    match parts.next() {
        Some("D") => {
            let l: f64 = parts.next().unwrap().parse().unwrap();
            let r: f64 = parts.next().unwrap().parse().unwrap();
            (body.left, body.right) = (l, r);
        }
        Some("S") => (body.left, body.right) = (0.0, 0.0),
        // The default pump form: W,160,0,1 on, W,160,0,0 off.
        Some("W") => body.pump = line.ends_with(",1"),
        _ => {}
    }
}

fn robot_thread(
    mut port: TTYPort,
    k: usize,
    state: Arc<Mutex<State>>,
    stop: Arc<AtomicBool>,
) -> JoinHandle<()> {
    port.set_timeout(Duration::from_millis(5)).unwrap();
    std::thread::spawn(move || {
        let mut splitter = LineSplitter::new();
        let mut buf = [0u8; 256];
        while !stop.load(Ordering::SeqCst) {
            let n = match port.read(&mut buf) {
                Ok(n) => n,
                Err(_) => {
                    // A timeout, or no host end open (EIO): look again shortly.
                    std::thread::sleep(Duration::from_millis(1));
                    continue;
                }
            };
            for line in splitter.push(&buf[..n]).unwrap() {
                let (mute, garble) = {
                    let mut s = state.lock().unwrap();
                    obey(&line, &mut s.robots[k]);
                    s.lines[k].push(line.clone());
                    s.stamps[k].push(Instant::now());
                    (k == 0 && s.mute_robot0, k == 0 && s.garble_robot0)
                };
                let answer: &[u8] = if garble {
                    b"\x07\xfe#garbage\xff\r\n"
                } else {
                    reply(&line).as_bytes()
                };
                if !mute {
                    // The host may have closed its end: nothing to answer then.
                    let _ = port.write_all(answer);
                }
            }
        }
    })
}

fn advance(s: &mut State, dt: f64) {
    for b in &mut s.robots {
        let (l, r) = (b.left / STEPS_PER_CM, b.right / STEPS_PER_CM);
        let v = (l + r) / 2.0;
        let w = (r - l) / WHEEL_BASE_CM;
        let mid = b.heading + w * dt / 2.0;
        b.x += v * dt * mid.cos();
        b.y += v * dt * mid.sin();
        b.heading = (b.heading + w * dt).rem_euclid(std::f64::consts::TAU);
    }
    if s.robots.iter().any(|b| b.pump) {
        let (bx, by) = s.beetle;
        let nearest = s
            .robots
            .iter()
            .min_by(|a, b| {
                let d = |r: &&Body| (r.x - bx).hypot(r.y - by);
                d(a).total_cmp(&d(b))
            })
            .unwrap();
        let (dx, dy) = (bx - nearest.x, by - nearest.y);
        let d = dx.hypot(dy).max(1e-9);
        s.beetle = (bx + 2.0 * dt * dx / d, by + 2.0 * dt * dy / d);
    }
}

fn poses(s: &State, t_s: f64) -> String {
    let mut lines = Vec::new();
    let pose = |marker_id, x_cm, y_cm, heading_rad| Pose {
        t_s,
        marker_id,
        x_cm,
        y_cm,
        heading_rad,
        quality: Quality::Good,
    };
    for (k, b) in s.robots.iter().enumerate() {
        lines.push(encode_line(&pose(k as u32 + 1, b.x, b.y, b.heading)));
    }
    if !s.hide_beetle {
        lines.push(encode_line(&pose(0, s.beetle.0, s.beetle.1, 0.0)));
    }
    lines.join("\n")
}

fn world_thread(
    tracker: SocketAddr,
    scale: f64,
    state: Arc<Mutex<State>>,
    stop: Arc<AtomicBool>,
) -> JoinHandle<()> {
    std::thread::spawn(move || {
        let socket = UdpSocket::bind("127.0.0.1:0").unwrap();
        let start = Instant::now();
        let mut last = start;
        let mut last_frame = start;
        while !stop.load(Ordering::SeqCst) {
            std::thread::sleep(Duration::from_millis(2));
            let now = Instant::now();
            let dt = (now - last).as_secs_f64() * scale;
            last = now;
            let text = {
                let mut s = state.lock().unwrap();
                advance(&mut s, dt);
                let due = now - last_frame >= Duration::from_millis(s.frame_ms);
                let send = !s.tracker_off && due;
                if send {
                    last_frame = now;
                    s.frames_sent += 1;
                }
                send.then(|| poses(&s, (now - start).as_secs_f64() * scale))
            };
            if let Some(text) = text {
                let _ = socket.send_to(text.as_bytes(), tracker);
            }
        }
    })
}

impl FakeTable {
    /// `robots` robots on ptys; poses sent to `tracker` every 2 ms wall.
    pub fn start(robots: usize, tracker: SocketAddr, scale: f64) -> FakeTable {
        let state = Arc::new(Mutex::new(State {
            robots: robot_starts(robots),
            beetle: START,
            lines: vec![Vec::new(); robots],
            stamps: vec![Vec::new(); robots],
            ..State::default()
        }));
        let stop = Arc::new(AtomicBool::new(false));
        let mut threads = Vec::new();
        let mut ports = Vec::new();
        for k in 0..robots {
            // The robot keeps the master end; the host opens the slave by its path
            // (the slave handle is closed at once so that the host's open is the only
            // one, as with a real /dev/rfcomm port).
            let (robot, host) = TTYPort::pair().expect("a pseudo-terminal pair");
            ports.push(host.name().expect("a pty slave has a name"));
            threads.push(robot_thread(robot, k, state.clone(), stop.clone()));
        }
        threads.push(world_thread(tracker, scale, state.clone(), stop.clone()));
        FakeTable {
            state,
            ports,
            stop,
            threads,
        }
    }

    /// A placement that puts the beetle back at the start and the robots at theirs.
    pub fn placement(&self) -> Box<dyn Placement> {
        Box::new(Hand(self.state.clone()))
    }
}

struct Hand(Arc<Mutex<State>>);

impl Placement for Hand {
    fn place(&mut self, beetle: usize, _seed: u64) -> Result<(), LiveError> {
        let mut s = self.0.lock().unwrap();
        let n = s.robots.len();
        s.robots = robot_starts(n);
        s.beetle = START;
        s.placed.push(beetle);
        Ok(())
    }
}
