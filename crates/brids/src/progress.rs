//! A small progress bar on stderr, fed by an atomic episode counter that the runner's
//! worker threads increment.

use std::io::{IsTerminal, Write};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

/// A running progress bar.
pub struct Bar {
    done: Arc<AtomicUsize>,
    stop: Arc<AtomicBool>,
    handle: Option<JoinHandle<()>>,
}

fn draw(done: usize, total: usize, unit: &str, started: Instant, tty: bool) {
    let frac = if total == 0 {
        1.0
    } else {
        (done as f64 / total as f64).min(1.0)
    };
    let width = 30;
    let filled = (frac * width as f64).round() as usize;
    let line = format!(
        "[{}{}] {done}/{total} {unit}, {:.1} s",
        "#".repeat(filled),
        "-".repeat(width - filled),
        started.elapsed().as_secs_f64()
    );
    let mut err = std::io::stderr().lock();
    let _ = if tty {
        write!(err, "\r{line}")
    } else {
        writeln!(err, "{line}")
    };
    let _ = err.flush();
}

impl Bar {
    /// Starts drawing a bar for `total` episodes (redrawn every 100 ms on a terminal,
    /// every 10 % otherwise).
    pub fn start(total: usize) -> Self {
        Self::start_counting(total, "episodes")
    }

    /// As [`Bar::start`], for `total` things called `unit` (`frames`).
    pub fn start_counting(total: usize, unit: &'static str) -> Self {
        let done = Arc::new(AtomicUsize::new(0));
        let stop = Arc::new(AtomicBool::new(false));
        let (d, s) = (done.clone(), stop.clone());
        let handle = std::thread::spawn(move || {
            let started = Instant::now();
            let tty = std::io::stderr().is_terminal();
            let mut last_decile = 0;
            while !s.load(Ordering::Relaxed) {
                let n = d.load(Ordering::Relaxed);
                let decile = (n * 10).checked_div(total).unwrap_or(10);
                if tty || decile > last_decile {
                    draw(n, total, unit, started, tty);
                    last_decile = decile;
                }
                std::thread::sleep(Duration::from_millis(100));
            }
            draw(d.load(Ordering::Relaxed), total, unit, started, tty);
            if tty {
                // not eprintln!, which panics when stderr is gone
                let _ = writeln!(std::io::stderr());
            }
        });
        Bar {
            done,
            stop,
            handle: Some(handle),
        }
    }

    /// The counter the runner increments once per finished episode.
    pub fn counter(&self) -> Arc<AtomicUsize> {
        self.done.clone()
    }

    /// Draws the final state and stops.
    pub fn finish(mut self) {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(h) = self.handle.take() {
            let _ = h.join();
        }
    }
}
