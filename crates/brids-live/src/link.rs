//! One robot's link on its own thread (docs/LIVE.md, "Halt by construction"): the
//! thread owns the driver and does its blocking I/O; the control loop talks to it
//! through a [`LinkDriver`], a [`RobotDriver`] whose calls post a command and wait
//! (bounded) for the answer. The queue holds one command: a newer one replaces a
//! command not yet taken (latest wins), and a halt (stop and pump off,
//! [`RobotDriver::halt`]) goes before any command and discards the one waiting. A halt
//! can be asked from any thread ([`LinkHandle::ask_halt`]): a signal handler's halt
//! never waits for the control thread, and one robot's slow link never delays another
//! robot's stop, since every link stops on its own thread at once.
//!
//! A *latched* halt (a signal, the world dropped) also refuses every command that
//! would move a robot or blow odor until [`LinkHandle::release`], so the control thread
//! cannot undo a stop it has not heard of yet.
//!
//! The thread beats (`beat`) every [`BEAT`] while idle; a command is bounded by the
//! driver's own timeouts, so a link whose thread neither beats nor answers for
//! [`LinkDriver`]'s wait is stuck, and a link whose thread ended (a panic in a driver)
//! is dead: both are reported by [`LinkHandle::liveness`] for the control loop to stop
//! everything.

use crate::LiveError;
use crate::driver::{Health, RobotDriver};
use crate::sercom::Battery;
use std::sync::{Arc, Condvar, Mutex, MutexGuard};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

/// How often an idle link thread beats.
pub const BEAT: Duration = Duration::from_millis(20);

/// What a command asks of the driver.
enum Request {
    Speeds(f64, f64),
    Pump(bool),
    Stop,
    Version,
    Battery,
    DropInput,
    Resync,
    Reconnect,
}

impl Request {
    /// Whether a latched halt refuses it: wheels turning, a pump on.
    fn moves(&self) -> bool {
        match *self {
            Request::Speeds(l, r) => l != 0.0 || r != 0.0,
            Request::Pump(on) => on,
            _ => false,
        }
    }

    fn name(&self) -> &'static str {
        match self {
            Request::Speeds(..) => "speeds",
            Request::Pump(_) => "pump",
            Request::Stop => "stop",
            Request::Version => "version",
            Request::Battery => "battery",
            Request::DropInput => "drop input",
            Request::Resync => "resync",
            Request::Reconnect => "reconnect",
        }
    }
}

enum Answer {
    Done(Result<(), LiveError>),
    Text(Result<String, LiveError>),
    Battery(Result<Battery, LiveError>),
}

/// One robot's outcome of a halt: the stop's and the pump off's, or `None` when the
/// link did not finish within the wait.
pub type HaltOutcome = Option<[Result<(), String>; 2]>;

#[derive(Default)]
struct State {
    pending: Option<(u64, Request)>,
    next_id: u64,
    answer: Option<(u64, Answer)>,
    halts_asked: u64,
    halts_done: u64,
    last_halt: Option<[Result<(), String>; 2]>,
    latched: bool,
    health: Health,
    beat: Option<Instant>,
    /// Set while the thread runs a command or a halt: since when.
    busy_since: Option<Instant>,
    ended: bool,
    exit: bool,
}

struct Shared {
    name: String,
    state: Mutex<State>,
    work: Condvar,
    answered: Condvar,
    /// How long a caller waits for a command (the driver's timeouts and a margin).
    wait: Duration,
}

impl Shared {
    /// The state; a panic while it was held (it holds no invariant a panic can break
    /// halfway) does not keep anyone from stopping.
    fn lock(&self) -> MutexGuard<'_, State> {
        self.state.lock().unwrap_or_else(|p| p.into_inner())
    }
}

/// How a link thread is doing, as the control loop checks it each period.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Liveness {
    /// Beating or answering.
    Alive,
    /// Its thread ended (a panic in the driver): nothing reaches the robot any more.
    Dead,
    /// One command has held it longer than the link's wait.
    Stuck {
        /// For how long, ms.
        busy_ms: u64,
    },
}

/// A handle on a link from any thread: halt it, check it.
#[derive(Clone)]
pub struct LinkHandle(Arc<Shared>);

impl LinkHandle {
    /// The link's name ("robot 2").
    pub fn name(&self) -> &str {
        &self.0.name
    }

    /// Asks for a halt (stop and pump off before anything else; a waiting command is
    /// discarded); with `latch`, motion is refused from now on until
    /// [`LinkHandle::release`]. Returns the halt's number for [`LinkHandle::wait_halt`].
    pub fn ask_halt(&self, latch: bool) -> u64 {
        let mut s = self.0.lock();
        s.halts_asked += 1;
        s.latched |= latch;
        if let Some((id, r)) = s.pending.take() {
            let e = halted(&self.0.name, r.name());
            s.answer = Some((id, answer_err(&r, e)));
            self.0.answered.notify_all();
        }
        self.0.work.notify_all();
        s.halts_asked
    }

    /// Waits until halt `n` is done or `deadline`; its outcome (`None`: not done).
    pub fn wait_halt(&self, n: u64, deadline: Instant) -> HaltOutcome {
        let mut s = self.0.lock();
        loop {
            if s.halts_done >= n {
                return s.last_halt.clone();
            }
            let now = Instant::now();
            if now >= deadline || s.ended {
                return None;
            }
            s = wait(&self.0.answered, s, deadline - now);
        }
    }

    /// Ends a latched halt: commands that move are carried out again.
    pub fn release(&self) {
        self.0.lock().latched = false;
    }

    /// Whether the thread is alive, dead or stuck in one command.
    pub fn liveness(&self) -> Liveness {
        let s = self.0.lock();
        if s.ended {
            return Liveness::Dead;
        }
        match s.busy_since {
            Some(t) if t.elapsed() > self.0.wait => Liveness::Stuck {
                busy_ms: t.elapsed().as_millis() as u64,
            },
            _ => Liveness::Alive,
        }
    }

    /// How long a halt of this link may take: its command wait.
    pub fn halt_wait(&self) -> Duration {
        self.0.wait
    }
}

fn wait<'a>(cv: &Condvar, s: MutexGuard<'a, State>, d: Duration) -> MutexGuard<'a, State> {
    match cv.wait_timeout(s, d) {
        Ok((s, _)) => s,
        Err(p) => p.into_inner().0,
    }
}

fn halted(name: &str, what: &str) -> LiveError {
    LiveError::Halted {
        robot: name.to_string(),
        what: what.to_string(),
    }
}

fn answer_err(r: &Request, e: LiveError) -> Answer {
    match r {
        Request::Version | Request::Resync | Request::Reconnect => Answer::Text(Err(e)),
        Request::Battery => Answer::Battery(Err(e)),
        _ => Answer::Done(Err(e)),
    }
}

/// The control loop's side of a link thread: a [`RobotDriver`]. Dropping it halts the
/// robot (latched: stop and pump off, waited for at most the link's wait) and ends the
/// thread.
pub struct LinkDriver {
    shared: Arc<Shared>,
    thread: Option<JoinHandle<()>>,
    /// A halt begun ([`RobotDriver::begin_halt`]) and not waited for yet.
    begun: Option<u64>,
}

impl LinkDriver {
    /// Moves `driver` onto its own thread, named `name` ("robot 2"); a caller waits
    /// at most `wait` for any one command (give the driver's reply timeout times the
    /// replies a command may await, and a margin).
    pub fn spawn(
        name: &str,
        driver: Box<dyn RobotDriver + Send>,
        wait: Duration,
    ) -> Result<Self, LiveError> {
        let shared = Arc::new(Shared {
            name: name.to_string(),
            state: Mutex::new(State {
                health: driver.health(),
                beat: Some(Instant::now()),
                ..State::default()
            }),
            work: Condvar::new(),
            answered: Condvar::new(),
            wait,
        });
        let inner = shared.clone();
        let thread = std::thread::Builder::new()
            .name(format!("brids link {name}"))
            .spawn(move || run(&inner, driver))
            .map_err(|e| LiveError::io(format!("{name}: its link thread"), e))?;
        Ok(Self {
            shared,
            thread: Some(thread),
            begun: None,
        })
    }

    /// A handle for halting and checking this link from anywhere.
    pub fn handle(&self) -> LinkHandle {
        LinkHandle(self.shared.clone())
    }

    /// Posts `r` (replacing a command not yet taken) and waits for its answer.
    fn call(&mut self, r: Request) -> Answer {
        let sh = &self.shared;
        let what = r.name();
        let mut s = sh.lock();
        if s.ended {
            return answer_err(&r, dead(&sh.name, what));
        }
        s.next_id += 1;
        let id = s.next_id;
        if let Some((old, stale)) = s.pending.replace((id, r)) {
            let e = LiveError::BadCall(format!("{}: {} replaced", sh.name, stale.name()));
            s.answer = Some((old, answer_err(&stale, e)));
        }
        sh.work.notify_all();
        let deadline = Instant::now() + sh.wait;
        loop {
            if s.answer.as_ref().is_some_and(|(a, _)| *a == id) {
                return s.answer.take().expect("checked").1;
            }
            let now = Instant::now();
            if s.ended || now >= deadline {
                let e = if s.ended {
                    dead(&sh.name, what)
                } else {
                    LiveError::Timeout {
                        what: format!("{}: its link thread, {what}", sh.name),
                        timeout_ms: sh.wait.as_millis() as u64,
                    }
                };
                s.health.failed();
                return Answer::Done(Err(e));
            }
            s = wait(&sh.answered, s, deadline - now);
        }
    }

    fn done(&mut self, r: Request) -> Result<(), LiveError> {
        match self.call(r) {
            Answer::Done(r) => r,
            _ => Err(LiveError::BadCall("link: mismatched answer".into())),
        }
    }

    fn text(&mut self, r: Request) -> Result<String, LiveError> {
        match self.call(r) {
            Answer::Text(r) => r,
            Answer::Done(Err(e)) => Err(e),
            _ => Err(LiveError::BadCall("link: mismatched answer".into())),
        }
    }
}

fn dead(name: &str, what: &str) -> LiveError {
    LiveError::Io {
        what: format!("{name}: {what}"),
        source: std::io::Error::other("the link thread ended (a panic in its driver)"),
    }
}

impl RobotDriver for LinkDriver {
    fn set_speeds(&mut self, left_steps_s: f64, right_steps_s: f64) -> Result<(), LiveError> {
        self.done(Request::Speeds(left_steps_s, right_steps_s))
    }
    fn pump(&mut self, on: bool) -> Result<(), LiveError> {
        self.done(Request::Pump(on))
    }
    fn stop(&mut self) -> Result<(), LiveError> {
        self.done(Request::Stop)
    }
    fn version(&mut self) -> Result<String, LiveError> {
        self.text(Request::Version)
    }
    fn battery(&mut self) -> Result<Battery, LiveError> {
        match self.call(Request::Battery) {
            Answer::Battery(r) => r,
            Answer::Done(Err(e)) => Err(e),
            _ => Err(LiveError::BadCall("link: mismatched answer".into())),
        }
    }
    fn health(&self) -> Health {
        self.shared.lock().health
    }
    fn drop_input(&mut self) {
        let _ = self.done(Request::DropInput);
    }
    fn resync(&mut self) -> Result<String, LiveError> {
        self.text(Request::Resync)
    }
    fn begin_halt(&mut self) {
        self.begun = Some(self.handle().ask_halt(false));
    }
    fn halt(&mut self) -> [Result<(), LiveError>; 2] {
        let h = self.handle();
        let n = self.begun.take().unwrap_or_else(|| h.ask_halt(false));
        let outcome = h.wait_halt(n, Instant::now() + self.shared.wait);
        let err = |e: String| LiveError::io(self.shared.name.clone(), std::io::Error::other(e));
        match outcome {
            Some([a, b]) => [a.map_err(err), b.map_err(err)],
            None => {
                let t = || LiveError::Timeout {
                    what: format!("{}: halt", self.shared.name),
                    timeout_ms: self.shared.wait.as_millis() as u64,
                };
                [Err(t()), Err(t())]
            }
        }
    }
    fn reconnect(&mut self) -> Result<String, LiveError> {
        self.text(Request::Reconnect)
    }
}

impl Drop for LinkDriver {
    fn drop(&mut self) {
        let h = self.handle();
        let n = h.ask_halt(true);
        h.wait_halt(n, Instant::now() + self.shared.wait);
        let mut s = self.shared.lock();
        s.exit = true;
        self.shared.work.notify_all();
        let finished = s.ended;
        drop(s);
        // A thread still in a blocking call is left to end on its own (its driver's
        // timeouts bound it); joining it would make the drop wait for it.
        if let Some(t) = self.thread.take()
            && finished
        {
            let _ = t.join();
        }
    }
}

/// Marks the link ended when its thread ends, by return or by panic.
struct EndGuard<'a>(&'a Shared);

impl Drop for EndGuard<'_> {
    fn drop(&mut self) {
        let mut s = self.0.lock();
        s.ended = true;
        s.busy_since = None;
        self.0.answered.notify_all();
    }
}

enum Job {
    Halt(u64),
    Command(u64, Request),
}

/// The link thread: halts first, then the waiting command, else a beat.
fn run(sh: &Shared, mut driver: Box<dyn RobotDriver + Send>) {
    let _end = EndGuard(sh);
    loop {
        let job = {
            let mut s = sh.lock();
            loop {
                if s.halts_asked > s.halts_done {
                    break Job::Halt(s.halts_asked);
                }
                if let Some((id, r)) = s.pending.take() {
                    break Job::Command(id, r);
                }
                if s.exit {
                    return;
                }
                s.beat = Some(Instant::now());
                s = wait(&sh.work, s, BEAT);
            }
        };
        sh.lock().busy_since = Some(Instant::now());
        match job {
            Job::Halt(n) => {
                let outcome = driver.halt().map(|r| r.map_err(|e| e.to_string()));
                let mut s = sh.lock();
                s.halts_done = s.halts_done.max(n);
                s.last_halt = Some(outcome);
                finish(sh, &mut s, driver.as_ref());
            }
            Job::Command(id, r) => {
                let latched = sh.lock().latched;
                let answer = if latched && r.moves() {
                    answer_err(&r, halted(&sh.name, r.name()))
                } else {
                    carry_out(driver.as_mut(), r)
                };
                let mut s = sh.lock();
                s.answer = Some((id, answer));
                finish(sh, &mut s, driver.as_ref());
            }
        }
    }
}

fn finish(sh: &Shared, s: &mut State, driver: &dyn RobotDriver) {
    s.health = driver.health();
    s.busy_since = None;
    s.beat = Some(Instant::now());
    sh.answered.notify_all();
}

fn carry_out(d: &mut dyn RobotDriver, r: Request) -> Answer {
    match r {
        Request::Speeds(l, r) => Answer::Done(d.set_speeds(l, r)),
        Request::Pump(on) => Answer::Done(d.pump(on)),
        Request::Stop => Answer::Done(d.stop()),
        Request::Version => Answer::Text(d.version()),
        Request::Battery => Answer::Battery(d.battery()),
        Request::DropInput => {
            d.drop_input();
            Answer::Done(Ok(()))
        }
        Request::Resync => Answer::Text(d.resync()),
        Request::Reconnect => Answer::Text(d.reconnect()),
    }
}
