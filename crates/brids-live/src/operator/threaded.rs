//! The console drawn off the control path (docs/LIVE.md, "Operator console"):
//! [`ThreadedConsole`] runs any [`Console`] on a thread of its own, so that a slow
//! terminal (an ssh session on a poor link, a paused `less`) never delays a control
//! period or a stop.
//!
//! - `show` hands the newest view over and returns at once; a view the thread has not
//!   drawn yet is replaced by the newer one (latest wins);
//! - `event` queues the event, in order and never dropped (at most [`EVENT_QUEUE`]
//!   waiting; when the queue stays full for [`EVENT_WAIT`] the call fails: "the
//!   console cannot keep up", which halts the robots like any console error);
//! - `poll` hands over the commands the thread read from the console (it polls it
//!   every [`POLL_EVERY`]).
//!
//! The thread's first error (a terminal that cannot be written) or a panic in the
//! console comes back from the next call, so the live world halts on it as it would
//! on the console's own error. Dropping the wrapper ends the thread and drops the
//! console there (the terminal console restores the terminal then).

use super::{Console, ConsoleEvent, ConsoleView, OperatorCommand};
use crate::LiveError;
use std::sync::mpsc::{Receiver, RecvTimeoutError, SyncSender, TrySendError};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

/// Messages waiting for the console thread, at most.
pub const EVENT_QUEUE: usize = 256;
/// How long `event` waits for room in a full queue before it fails.
pub const EVENT_WAIT: Duration = Duration::from_millis(500);
/// How often the thread asks its console for the operator's commands.
pub const POLL_EVERY: Duration = Duration::from_millis(10);

enum Msg {
    Show(Box<ConsoleView>),
    Event(f64, Box<ConsoleEvent>),
}

/// A console on its own thread (see the module docs).
pub struct ThreadedConsole {
    tx: Option<SyncSender<Msg>>,
    commands: Receiver<OperatorCommand>,
    failed: Arc<Mutex<Option<LiveError>>>,
    thread: Option<JoinHandle<()>>,
}

impl ThreadedConsole {
    /// Starts `console` on its own thread.
    pub fn spawn(console: Box<dyn Console + Send>) -> Result<Self, LiveError> {
        let (tx, rx) = std::sync::mpsc::sync_channel(EVENT_QUEUE);
        let (cmd_tx, commands) = std::sync::mpsc::channel();
        let failed = Arc::new(Mutex::new(None));
        let slot = failed.clone();
        let thread = std::thread::Builder::new()
            .name("brids console".into())
            .spawn(move || {
                let mut console = console;
                let run = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
                    serve(&mut *console, &rx, &cmd_tx)
                }));
                let error = match run {
                    Ok(Ok(())) => return,
                    Ok(Err(e)) => e,
                    Err(_) => console_failed("the console panicked"),
                };
                *slot.lock().unwrap_or_else(|p| p.into_inner()) = Some(error);
            })
            .map_err(|e| LiveError::Io {
                what: "the console's thread".into(),
                source: e,
            })?;
        Ok(Self {
            tx: Some(tx),
            commands,
            failed,
            thread: Some(thread),
        })
    }

    /// The thread's error, once (later calls: that the thread has ended).
    fn check(&self) -> Result<(), LiveError> {
        let mut slot = self.failed.lock().unwrap_or_else(|p| p.into_inner());
        match slot.take() {
            Some(e) => {
                *slot = Some(console_failed("the console's thread ended after an error"));
                Err(e)
            }
            None if self.thread.as_ref().is_none_or(|t| t.is_finished()) => {
                Err(console_failed("the console's thread has ended"))
            }
            None => Ok(()),
        }
    }

    fn sender(&self) -> &SyncSender<Msg> {
        self.tx.as_ref().expect("set until dropped")
    }
}

fn console_failed(why: &str) -> LiveError {
    LiveError::Io {
        what: "console".into(),
        source: std::io::Error::other(why.to_string()),
    }
}

/// The thread: draws the newest view, tells each event in order, and reads the
/// operator's commands every [`POLL_EVERY`], until the wrapper is dropped.
fn serve(
    console: &mut dyn Console,
    rx: &Receiver<Msg>,
    commands: &std::sync::mpsc::Sender<OperatorCommand>,
) -> Result<(), LiveError> {
    loop {
        let mut view = None;
        match rx.recv_timeout(POLL_EVERY) {
            Ok(msg) => take(console, msg, &mut view)?,
            Err(RecvTimeoutError::Timeout) => {}
            Err(RecvTimeoutError::Disconnected) => return Ok(()),
        }
        // Whatever queued meanwhile: older views give way to newer ones.
        while let Ok(msg) = rx.try_recv() {
            take(console, msg, &mut view)?;
        }
        if let Some(v) = view {
            console.show(&v)?;
        }
        if let Some(c) = console.poll(Duration::ZERO)?
            && commands.send(c).is_err()
        {
            return Ok(());
        }
    }
}

/// One message: a view waits in `view` (the newest wins); an event is told after the
/// view before it.
fn take(
    console: &mut dyn Console,
    msg: Msg,
    view: &mut Option<Box<ConsoleView>>,
) -> Result<(), LiveError> {
    match msg {
        Msg::Show(v) => *view = Some(v),
        Msg::Event(t_s, e) => {
            if let Some(v) = view.take() {
                console.show(&v)?;
            }
            console.event(t_s, &e)?;
        }
    }
    Ok(())
}

impl Console for ThreadedConsole {
    fn show(&mut self, view: &ConsoleView) -> Result<(), LiveError> {
        self.check()?;
        match self.sender().try_send(Msg::Show(Box::new(view.clone()))) {
            // Full: the thread is behind; this view is dropped, a newer one follows.
            Ok(()) | Err(TrySendError::Full(_)) => Ok(()),
            Err(TrySendError::Disconnected(_)) => self.check(),
        }
    }

    fn event(&mut self, t_s: f64, event: &ConsoleEvent) -> Result<(), LiveError> {
        self.check()?;
        let deadline = Instant::now() + EVENT_WAIT;
        let mut msg = Msg::Event(t_s, Box::new(event.clone()));
        loop {
            match self.sender().try_send(msg) {
                Ok(()) => return Ok(()),
                Err(TrySendError::Disconnected(_)) => return self.check(),
                Err(TrySendError::Full(back)) if Instant::now() < deadline => {
                    msg = back;
                    std::thread::sleep(Duration::from_millis(1));
                }
                Err(TrySendError::Full(_)) => {
                    return Err(console_failed("the console cannot keep up"));
                }
            }
        }
    }

    fn poll(&mut self, timeout: Duration) -> Result<Option<OperatorCommand>, LiveError> {
        self.check()?;
        match self.commands.recv_timeout(timeout) {
            Ok(c) => Ok(Some(c)),
            Err(RecvTimeoutError::Timeout) => Ok(None),
            Err(RecvTimeoutError::Disconnected) => {
                self.check()?;
                std::thread::sleep(timeout);
                Ok(None)
            }
        }
    }
}

impl Drop for ThreadedConsole {
    fn drop(&mut self) {
        // Disconnecting ends the thread's loop; the console is dropped on it.
        drop(self.tx.take());
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::operator::Level;
    use crate::operator::sample;

    /// What the inner console saw, shared with the test.
    #[derive(Default)]
    struct Seen {
        shown: Vec<f64>,
        events: Vec<String>,
    }

    /// A console that takes `draw` to draw each view (a slow terminal), fails its
    /// `fail_at`-th event, panics on a view at `panic_t_s`, and gives `commands` to
    /// the first polls.
    struct Slow {
        seen: Arc<Mutex<Seen>>,
        draw: Duration,
        fail_at: Option<usize>,
        panic_t_s: Option<f64>,
        commands: Vec<OperatorCommand>,
    }

    impl Console for Slow {
        fn show(&mut self, view: &ConsoleView) -> Result<(), LiveError> {
            assert!(Some(view.t_s) != self.panic_t_s, "a console bug");
            std::thread::sleep(self.draw);
            self.seen.lock().unwrap().shown.push(view.t_s);
            Ok(())
        }
        fn event(&mut self, _: f64, event: &ConsoleEvent) -> Result<(), LiveError> {
            let mut seen = self.seen.lock().unwrap();
            if Some(seen.events.len()) == self.fail_at {
                return Err(console_failed("the terminal went away"));
            }
            seen.events.push(format!("{event:?}"));
            Ok(())
        }
        fn poll(&mut self, _: Duration) -> Result<Option<OperatorCommand>, LiveError> {
            Ok(self.commands.pop())
        }
    }

    fn slow(draw_ms: u64) -> (Slow, Arc<Mutex<Seen>>) {
        let seen = Arc::new(Mutex::new(Seen::default()));
        let console = Slow {
            seen: seen.clone(),
            draw: Duration::from_millis(draw_ms),
            fail_at: None,
            panic_t_s: None,
            commands: Vec::new(),
        };
        (console, seen)
    }

    fn view_at(t_s: f64) -> ConsoleView {
        ConsoleView {
            t_s,
            ..sample::view()
        }
    }

    fn note(i: usize) -> ConsoleEvent {
        ConsoleEvent::Note {
            level: Level::Info,
            text: format!("note {i}"),
        }
    }

    #[test]
    fn a_slow_console_draws_the_newest_view_and_every_event_in_order() {
        // Each view takes 50 ms to draw; 100 views and 20 events are handed over at
        // once: the calls do not wait for the drawing, older views give way (far fewer
        // than 100 drawn), the last view is drawn, and every event arrives in order.
        let (inner, seen) = slow(50);
        let mut c = ThreadedConsole::spawn(Box::new(inner)).unwrap();
        for i in 0..100 {
            c.show(&view_at(i as f64)).unwrap();
            if i % 5 == 0 {
                c.event(i as f64, &note(i / 5)).unwrap();
            }
        }
        // The last view waits behind at most one drawing in progress.
        let until = Instant::now() + Duration::from_secs(5);
        while seen.lock().unwrap().shown.last() != Some(&99.0) {
            assert!(Instant::now() < until, "the last view was never drawn");
            std::thread::sleep(Duration::from_millis(10));
        }
        drop(c);
        let seen = seen.lock().unwrap();
        assert!(seen.shown.len() < 100, "{:?}", seen.shown);
        assert!(
            seen.shown.windows(2).all(|w| w[0] < w[1]),
            "{:?}",
            seen.shown
        );
        let want: Vec<String> = (0..20).map(|i| format!("{:?}", note(i))).collect();
        assert_eq!(seen.events, want);
    }

    #[test]
    fn the_operators_commands_come_out_of_poll() {
        let (mut inner, _) = slow(0);
        inner.commands = vec![OperatorCommand::Resume, OperatorCommand::Pause];
        let mut c = ThreadedConsole::spawn(Box::new(inner)).unwrap();
        // Polled in the thread every 10 ms: Pause then Resume (popped from the end).
        let first = c.poll(Duration::from_secs(5)).unwrap();
        let second = c.poll(Duration::from_secs(5)).unwrap();
        assert_eq!(
            (first, second),
            (Some(OperatorCommand::Pause), Some(OperatorCommand::Resume))
        );
        assert_eq!(c.poll(Duration::from_millis(30)).unwrap(), None);
    }

    /// Polls until a call fails (at most 5 s): the error the thread left.
    fn first_error(c: &mut ThreadedConsole) -> LiveError {
        let until = Instant::now() + Duration::from_secs(5);
        loop {
            match c.poll(Duration::from_millis(5)) {
                Err(e) => return e,
                Ok(_) => assert!(Instant::now() < until, "no error came back"),
            }
        }
    }

    #[test]
    fn the_consoles_error_comes_back_from_the_next_call_and_every_later_one() {
        let (mut inner, _) = slow(0);
        inner.fail_at = Some(1);
        let mut c = ThreadedConsole::spawn(Box::new(inner)).unwrap();
        c.event(0.0, &note(0)).unwrap();
        c.event(0.1, &note(1)).unwrap(); // fails on the thread
        let e = first_error(&mut c);
        assert!(e.to_string().contains("the terminal went away"), "{e}");
        let later = c.event(0.2, &note(2)).unwrap_err();
        assert!(later.to_string().contains("ended"), "{later}");
        assert!(c.poll(Duration::ZERO).is_err());
    }

    #[test]
    fn a_panic_in_the_console_is_an_error_of_the_next_call() {
        let (mut inner, _) = slow(0);
        inner.panic_t_s = Some(7.0);
        let mut c = ThreadedConsole::spawn(Box::new(inner)).unwrap();
        c.show(&view_at(7.0)).unwrap();
        let e = first_error(&mut c);
        assert!(e.to_string().contains("the console panicked"), "{e}");
    }
}
