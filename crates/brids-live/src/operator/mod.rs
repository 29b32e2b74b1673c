//! The operator console: what the person running a live experiment sees each control
//! period and the keys they press (docs/LIVE.md, "Operator console").
//!
//! The host loop owns the console through the [`Console`] trait, once per control
//! period: it builds a [`ConsoleView`] from what it already holds and calls
//! [`Console::show`], tells [`Console::event`] what happened once (an episode
//! started, a stop, a command accepted), and asks [`Console::poll`] for the
//! operator's [`OperatorCommand`] with a timeout no longer than what is left of the
//! period. The console decides nothing: the host loop acts on each command and
//! answers with an event ([`ConsoleEvent::Accepted`] or [`ConsoleEvent::Refused`]).
//!
//! Two consoles for people: [`PlainConsole`] (`--plain`: one `key=value` line per
//! event or change, commands as lines from any reader) and [`TuiConsole`] (ratatui: a
//! map of the arena, status panes, a key legend); and [`ScriptedConsole`] for tests and
//! unattended runs (commands given when the views meet their conditions).
//!
//! The module knows nothing of the lab: views carry ids, indices and numbers.

mod command;
mod event;
mod plain;
pub mod sample;
mod scripted;
mod text;
mod threaded;
mod tui;
mod tui_draw;
mod tui_keys;
mod tui_map;
mod view;

pub use command::{AbortReason, HELP, Input, OperatorCommand, parse_line};
pub use event::{ConsoleEvent, EpisodeOutcome, Level};
pub use plain::PlainConsole;
pub use scripted::{ScriptedConsole, When};
pub use threaded::ThreadedConsole;
pub use tui::{CrosstermKeys, KeySource, NoKeys, TuiConsole, buffer_text, restore_terminal};
pub use tui_keys::{KeyMode, LEGEND, on_key, prompt};
pub use view::{
    ConsoleView, EpisodeProgress, LearnerReport, LearnerSlot, LearnerStatus, LinkStatus, Phase,
    RobotStatus, Seen, Subgoal, TrackerStatus,
};

use crate::LiveError;
use std::time::Duration;

/// An operator console, driven by the host loop (which may run on its own thread,
/// hence `Send`).
pub trait Console: Send {
    /// Shows the state at this control period. Consoles redraw or print only what
    /// changed; calling it every period is expected.
    fn show(&mut self, view: &ConsoleView) -> Result<(), LiveError>;

    /// Tells the operator what happened at `t_s` (seconds since the host loop started).
    fn event(&mut self, t_s: f64, event: &ConsoleEvent) -> Result<(), LiveError>;

    /// The operator's next command, waiting up to `timeout` for one (zero: don't
    /// wait). `Ok(None)` when none came by then; once the input has ended (end of
    /// file) always `Ok(None)`, still after waiting out the timeout, so a loop paced by
    /// `poll` keeps its pace.
    fn poll(&mut self, timeout: Duration) -> Result<Option<OperatorCommand>, LiveError>;
}

impl<C: Console + ?Sized> Console for Box<C> {
    fn show(&mut self, view: &ConsoleView) -> Result<(), LiveError> {
        (**self).show(view)
    }

    fn event(&mut self, t_s: f64, event: &ConsoleEvent) -> Result<(), LiveError> {
        (**self).event(t_s, event)
    }

    fn poll(&mut self, timeout: Duration) -> Result<Option<OperatorCommand>, LiveError> {
        (**self).poll(timeout)
    }
}

/// The console a command line asks for: the plain one when `plain` is set or when
/// standard input or output is not a terminal (a pipe, a log file, CI), the terminal
/// one otherwise. The plain console reads standard input and writes standard output;
/// the terminal console draws `arena` (walls, restricted zones, goal) on its map.
pub fn open_console(
    plain: bool,
    arena: Option<brids_env::Arena>,
) -> Result<Box<dyn Console>, LiveError> {
    use std::io::IsTerminal;
    let terminal = std::io::stdin().is_terminal() && std::io::stdout().is_terminal();
    if plain || !terminal {
        let input = std::io::BufReader::new(std::io::stdin());
        Ok(Box::new(PlainConsole::new(input, std::io::stdout())?))
    } else {
        Ok(Box::new(TuiConsole::open(arena)?))
    }
}
