//! The terminal console: ratatui on crossterm. [`TuiConsole::open`] takes the
//! terminal (raw mode, the alternate screen) and gives it back when the console is
//! dropped, on error or on panic (ratatui's panic hook restores it first).

use super::event::{ConsoleEvent, Level};
use super::text::event_text;
use super::tui_draw::{Logged, Screen, draw};
use super::tui_keys::{KeyMode, on_key};
use super::view::ConsoleView;
use super::{Console, OperatorCommand};
use crate::LiveError;
use brids_env::Arena;
use ratatui::Terminal;
use ratatui::backend::{Backend, CrosstermBackend};
use ratatui::buffer::Buffer;
use ratatui::crossterm::event::{self, Event};
use std::collections::VecDeque;
use std::io;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

/// How many events the events pane keeps.
const LOG_LINES: usize = 200;

/// The most terminal events one poll handles.
const MAX_EVENTS_PER_POLL: usize = 1000;

/// Where terminal events come from: crossterm's input, or a script in tests.
pub trait KeySource: Send {
    /// The next event, waiting up to `timeout`.
    fn next(&mut self, timeout: Duration) -> io::Result<Option<Event>>;
}

/// The terminal's own input, through crossterm.
#[derive(Debug, Default)]
pub struct CrosstermKeys;

impl KeySource for CrosstermKeys {
    fn next(&mut self, timeout: Duration) -> io::Result<Option<Event>> {
        if event::poll(timeout)? {
            event::read().map(Some)
        } else {
            Ok(None)
        }
    }
}

/// No keyboard at all (a frame drawn for docs or a benchmark): every poll times out
/// at once.
#[derive(Debug, Default)]
pub struct NoKeys;

impl KeySource for NoKeys {
    fn next(&mut self, _timeout: Duration) -> io::Result<Option<Event>> {
        Ok(None)
    }
}

/// The terminal console over any ratatui backend `B`, reading events from `K`.
pub struct TuiConsole<B: Backend, K: KeySource> {
    terminal: Terminal<B>,
    keys: K,
    arena: Option<Arena>,
    mode: KeyMode,
    view: Option<ConsoleView>,
    log: VecDeque<Logged>,
    restore_on_drop: bool,
}

/// Whether a [`TuiConsole::open`] holds the terminal (raw mode, the alternate screen).
static TERMINAL_TAKEN: AtomicBool = AtomicBool::new(false);

/// Gives the terminal back (raw mode off, the main screen, the cursor shown) if a
/// terminal console took it; callable from any thread and more than once (a second
/// Ctrl-C's handler, before the process ends without unwinding).
pub fn restore_terminal() {
    if TERMINAL_TAKEN.swap(false, Ordering::SeqCst) {
        ratatui::restore();
        let _ = ratatui::crossterm::execute!(io::stdout(), ratatui::crossterm::cursor::Show);
    }
}

fn terminal_error(e: impl std::fmt::Display) -> LiveError {
    LiveError::io("terminal", io::Error::other(e.to_string()))
}

/// A drawn buffer as text, one line per row with trailing blanks cut (what a test or
/// the docs show of a `TestBackend` frame).
pub fn buffer_text(buf: &Buffer) -> String {
    let mut out = String::new();
    for y in 0..buf.area.height {
        let row: String = (0..buf.area.width).map(|x| buf[(x, y)].symbol()).collect();
        out.push_str(row.trim_end());
        out.push('\n');
    }
    out
}

impl TuiConsole<CrosstermBackend<io::Stdout>, CrosstermKeys> {
    /// Takes the terminal: raw mode and the alternate screen, restored when the
    /// console is dropped (also while unwinding from a panic) and by ratatui's panic
    /// hook. `arena` draws walls, restricted zones and the goal on the map.
    pub fn open(arena: Option<Arena>) -> Result<Self, LiveError> {
        let terminal = match ratatui::try_init() {
            Ok(t) => t,
            Err(e) => {
                ratatui::restore();
                return Err(LiveError::io("terminal", e));
            }
        };
        let mut console = Self::from_terminal(terminal, CrosstermKeys, arena);
        console.restore_on_drop = true;
        TERMINAL_TAKEN.store(true, Ordering::SeqCst);
        Ok(console)
    }
}

impl<B: Backend, K: KeySource> TuiConsole<B, K> {
    /// A console drawing on `backend` (ratatui's `TestBackend` in tests) and reading
    /// `keys`; the terminal is the caller's to set up and restore.
    pub fn with_backend(backend: B, keys: K, arena: Option<Arena>) -> Result<Self, LiveError> {
        let terminal = Terminal::new(backend).map_err(terminal_error)?;
        Ok(Self::from_terminal(terminal, keys, arena))
    }

    fn from_terminal(terminal: Terminal<B>, keys: K, arena: Option<Arena>) -> Self {
        Self {
            terminal,
            keys,
            arena,
            mode: KeyMode::Normal,
            view: None,
            log: VecDeque::new(),
            restore_on_drop: false,
        }
    }

    /// The backend (to read a `TestBackend`'s buffer).
    pub fn backend(&self) -> &B {
        self.terminal.backend()
    }

    /// The keyboard's mode (normal, or the abort picker).
    pub fn mode(&self) -> &KeyMode {
        &self.mode
    }

    /// Draws the current state.
    pub fn redraw(&mut self) -> Result<(), LiveError> {
        let screen = Screen {
            view: self.view.as_ref(),
            arena: self.arena.as_ref(),
            log: &self.log,
            mode: &self.mode,
        };
        self.terminal
            .draw(|frame| draw(frame, &screen))
            .map(|_| ())
            .map_err(terminal_error)
    }

    fn push_log(&mut self, t_s: f64, level: Level, text: String) {
        if self.log.len() == LOG_LINES {
            self.log.pop_front();
        }
        self.log.push_back((t_s, level, text));
    }
}

impl<B: Backend, K: KeySource> Drop for TuiConsole<B, K> {
    fn drop(&mut self) {
        if self.restore_on_drop {
            let _ = self.terminal.show_cursor();
            restore_terminal();
        }
    }
}

impl<B: Backend + Send, K: KeySource> Console for TuiConsole<B, K> {
    fn show(&mut self, view: &ConsoleView) -> Result<(), LiveError> {
        self.view = Some(view.clone());
        self.redraw()
    }

    fn event(&mut self, t_s: f64, event: &ConsoleEvent) -> Result<(), LiveError> {
        let (level, text) = event_text(event);
        self.push_log(t_s, level, text);
        self.redraw()
    }

    fn poll(&mut self, timeout: Duration) -> Result<Option<OperatorCommand>, LiveError> {
        let deadline = Instant::now() + timeout;
        // Bounded: a burst of events (mouse, resizes) cannot hold the host loop.
        for _ in 0..MAX_EVENTS_PER_POLL {
            let left = deadline.saturating_duration_since(Instant::now());
            let next = self
                .keys
                .next(left)
                .map_err(|e| LiveError::io("terminal input", e))?;
            match next {
                Some(Event::Key(key)) => {
                    let (mode, command) = on_key(&self.mode, key);
                    if mode != self.mode {
                        self.mode = mode;
                        self.redraw()?;
                    }
                    if command.is_some() {
                        return Ok(command);
                    }
                }
                Some(Event::Resize(..)) => {
                    self.terminal.autoresize().map_err(terminal_error)?;
                    self.redraw()?;
                }
                Some(_) => {}
                None => return Ok(None),
            }
            if !timeout.is_zero() && Instant::now() >= deadline {
                return Ok(None);
            }
        }
        Ok(None)
    }
}

#[cfg(test)]
mod tests {
    use super::super::sample::{golden, started, view};
    use super::super::{AbortReason, EpisodeOutcome, Phase};
    use super::*;
    use crate::safety::{State, StopReason};
    use ratatui::backend::TestBackend;
    use ratatui::crossterm::event::{KeyCode, KeyEvent, KeyModifiers};

    /// Scripted events; none left reads as a timeout.
    #[derive(Default)]
    struct Script(VecDeque<Event>);

    impl KeySource for Script {
        fn next(&mut self, _: Duration) -> io::Result<Option<Event>> {
            Ok(self.0.pop_front())
        }
    }

    fn keys(text: &str) -> Script {
        let key = |code| Event::Key(KeyEvent::new(code, KeyModifiers::NONE));
        Script(
            text.chars()
                .map(|c| match c {
                    '\n' => key(KeyCode::Enter),
                    c => key(KeyCode::Char(c)),
                })
                .collect(),
        )
    }

    fn console(script: Script) -> TuiConsole<TestBackend, Script> {
        TuiConsole::with_backend(TestBackend::new(100, 33), script, Some(Arena::v1())).unwrap()
    }

    fn screen(c: &TuiConsole<TestBackend, Script>) -> String {
        buffer_text(c.backend().buffer())
    }

    fn at(c: &TuiConsole<TestBackend, Script>, x: u16, y: u16) -> String {
        c.backend().buffer()[(x, y)].symbol().to_string()
    }

    #[test]
    fn a_fixed_view_renders_as_the_golden_frame() {
        let mut c = console(Script::default());
        c.event(10.0, &started()).unwrap();
        c.event(
            11.0,
            &ConsoleEvent::EpisodeEnded {
                episode: 2,
                outcome: EpisodeOutcome::Aborted(AbortReason::BeetleHid),
                iterations: 12,
            },
        )
        .unwrap();
        c.show(&view()).unwrap();
        golden("tui.txt", &screen(&c));
    }

    #[test]
    fn robots_beetle_and_targets_sit_where_the_arithmetic_puts_them() {
        let mut c = console(Script::default());
        c.show(&view()).unwrap();
        // 100 × 33: the map's grid is 48 × 18 cells of 2.5 × 5 cm, inside a border
        // at row 1 (under the title): cell (col, row from the bottom) is screen
        // (1 + col, 2 + 17 - row).
        // Robot 1 at (40, 20): col 16, row 4 → (17, 15).
        assert_eq!(at(&c, 17, 15), "1");
        // Robot 2 at (20, 40): col 8, row 8 → (9, 11).
        assert_eq!(at(&c, 9, 11), "2");
        // The beetle at (24, 20) heading 45°: col 9, row 4 → (10, 15), ↗.
        assert_eq!(at(&c, 10, 15), "↗");
        // Robot 1's target (30, 30): col 12, row 6 → (13, 13); robot 2's replaced
        // target (18, 12): col 7, row 2 → (8, 17).
        assert_eq!(at(&c, 13, 13), "+");
        assert_eq!(at(&c, 8, 17), "x");
        // The sub-goal (30, 67.5): col 12, row 13 → (13, 6).
        assert_eq!(at(&c, 13, 6), "*");
        // The divider wall x = 60 from y = 0 to 45: col 24, rows 0..=9 → x 25, y 10..=19.
        for y in 10..=19 {
            assert_eq!(at(&c, 25, y), "#", "y {y}");
        }
        assert_eq!(at(&c, 25, 9), " ");
        // The restricted zone 56..64 × 0..40 has cell centres at x 56.25 (col 22).
        assert_eq!(at(&c, 23, 19), "░");
    }

    #[test]
    fn a_stop_shows_its_reason_and_a_heading_turns_the_arrow() {
        let mut c = console(Script::default());
        let mut v = view();
        v.phase = Phase::Stopped;
        v.safety = State::Stopped {
            reason: StopReason::TooCloseToBeetle {
                robot: 2,
                distance_cm: 14.2,
            },
            since_s: 12.4,
        };
        v.beetle_pose.as_mut().unwrap().pose.heading_rad = std::f64::consts::PI;
        c.show(&v).unwrap();
        let text = screen(&c);
        assert!(
            text.contains("safety   STOPPED: robot2 14.2 cm from the beetle"),
            "{text}"
        );
        assert_eq!(at(&c, 10, 15), "←");
    }

    #[test]
    fn any_screen_size_and_odd_values_render_without_panic() {
        let mut v = view();
        // Off the platform, not a number, and no beetle at all.
        v.robots[0].pose.as_mut().unwrap().pose.x_cm = -40.0;
        v.robots[1].pose.as_mut().unwrap().pose.y_cm = f64::NAN;
        v.beetle_pose = None;
        for (w, h) in [(1, 1), (5, 3), (20, 8), (40, 12), (80, 24), (200, 60)] {
            let mut c = TuiConsole::with_backend(
                TestBackend::new(w, h),
                Script::default(),
                Some(Arena::v1()),
            )
            .unwrap();
            c.show(&v).unwrap();
            c.event(1.0, &started()).unwrap();
        }
        // The robot off the platform's left edge is drawn on the edge (screen x 1).
        let mut c = console(Script::default());
        c.show(&v).unwrap();
        assert_eq!(at(&c, 1, 15), "1");
    }

    #[test]
    fn keys_become_commands_and_the_picker_shows_on_the_bottom_line() {
        let mut c = console(keys("xp"));
        assert_eq!(
            c.poll(Duration::ZERO).unwrap(),
            Some(OperatorCommand::Pause)
        );
        assert_eq!(c.poll(Duration::ZERO).unwrap(), None);
        let mut c = console(keys("a"));
        c.show(&view()).unwrap();
        assert_eq!(c.poll(Duration::ZERO).unwrap(), None);
        assert_eq!(c.mode(), &KeyMode::PickReason);
        let last = screen(&c).lines().nth(32).unwrap().to_string();
        assert!(
            last.starts_with("abort because: e beetle exhausted"),
            "{last}"
        );
        let mut c = console(keys("aowet\n"));
        assert_eq!(
            c.poll(Duration::ZERO).unwrap(),
            Some(OperatorCommand::AbortEpisode(AbortReason::Other(
                "wet".into()
            )))
        );
        assert_eq!(c.mode(), &KeyMode::Normal);
    }
}
