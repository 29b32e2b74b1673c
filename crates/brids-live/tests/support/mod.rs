//! A fake e-puck speaking advanced sercom on the far end of a pseudo-terminal pair.
#![allow(dead_code)] // each test file uses part of the support

use brids_live::sercom::LineSplitter;
use serialport::{SerialPort, TTYPort};
use std::io::{Read, Write};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{Receiver, channel};
use std::thread::JoinHandle;
use std::time::Duration;

/// How the fake robot behaves (each test file uses some of the forms).
#[allow(dead_code)]
#[derive(Clone, Copy)]
pub enum Firmware {
    /// Answers like the e-puck1 firmware.
    Normal,
    /// Reads but never answers (a robot out of range).
    Silent,
    /// Answers every command with `z,Command not found`.
    Confused,
}

/// The robot thread; dropping it stops and joins the thread.
pub struct FakeRobot {
    /// Every line the robot received, in order.
    pub received: Receiver<String>,
    stop: Arc<AtomicBool>,
    thread: Option<JoinHandle<()>>,
}

impl Drop for FakeRobot {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::SeqCst);
        if let Some(t) = self.thread.take() {
            t.join().unwrap();
        }
    }
}

fn answer(line: &str) -> String {
    match line.chars().next() {
        Some('D') => "d\r\n".into(),
        Some('S') => "s\r\n".into(),
        // Two lines, as the firmware sends them.
        Some('V') => "v,Version 1.2.2 August 2008 GCtronic\r\nHW version: 3\r\n".into(),
        Some('b') => "b,3802 (87%)\r\n".into(),
        Some('W') => "w\r\n".into(),
        Some('L') => "l\r\n".into(),
        Some('T') => "t\r\n".into(),
        _ => "z,Command not found\r\n".into(),
    }
}

fn spawn_robot(mut port: TTYPort, firmware: Firmware) -> FakeRobot {
    let (tx, rx) = channel();
    let stop = Arc::new(AtomicBool::new(false));
    let flag = stop.clone();
    port.set_timeout(Duration::from_millis(10)).unwrap();
    let thread = std::thread::spawn(move || {
        let mut splitter = LineSplitter::new();
        let mut buf = [0u8; 64];
        while !flag.load(Ordering::SeqCst) {
            let n = match port.read(&mut buf) {
                Ok(n) => n,
                Err(_) => continue,
            };
            for line in splitter.push(&buf[..n]).unwrap() {
                let reply = match firmware {
                    Firmware::Normal => answer(&line),
                    Firmware::Silent => String::new(),
                    Firmware::Confused => "z,Command not found\r\n".into(),
                };
                tx.send(line).unwrap();
                port.write_all(reply.as_bytes()).unwrap();
            }
        }
    });
    FakeRobot {
        received: rx,
        stop,
        thread: Some(thread),
    }
}

/// The host's end (reads time out after 10 ms) and a fake robot on the other.
pub fn pty_robot(firmware: Firmware) -> (TTYPort, FakeRobot) {
    let (mut host, robot) = TTYPort::pair().expect("a pseudo-terminal pair");
    host.set_timeout(Duration::from_millis(10)).unwrap();
    (host, spawn_robot(robot, firmware))
}

/// The next line the robot received.
pub fn next(robot: &FakeRobot) -> String {
    robot.received.recv_timeout(Duration::from_secs(5)).unwrap()
}

/// A fake table (robots on ptys, a UDP tracker, a placement) for live-world tests.
#[allow(dead_code)]
pub mod fake_lab_rig;
pub mod halt_faults;
pub mod shared_log;
pub mod small_disk;
pub mod table;
