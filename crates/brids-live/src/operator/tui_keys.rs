//! The terminal console's keys as a pure function: a key and the current input mode
//! give the next mode and, maybe, a command. Abort takes a reason from a small picker.

use super::command::{AbortReason, OperatorCommand};
use ratatui::crossterm::event::{KeyCode, KeyEvent, KeyEventKind, KeyModifiers};

/// Where the keyboard is.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub enum KeyMode {
    /// Single keys are commands.
    #[default]
    Normal,
    /// `a` was pressed: `e`, `h` or `o` picks the abort reason, Esc cancels.
    PickReason,
    /// `a o`: typing the reason's text; Enter confirms, Esc cancels.
    TypeReason(String),
}

/// The legend of [`KeyMode::Normal`], as the console's bottom line shows it.
pub const LEGEND: &str = "p pause  r resume  s STOP  a abort episode  n/Enter next beetle  q quit";

/// The next mode and the command, if any, for one key in one mode. Key releases and
/// repeats of nothing are ignored; Ctrl-C is Quit (raw mode turns it into a key,
/// and Quit stops everything before leaving).
pub fn on_key(mode: &KeyMode, key: KeyEvent) -> (KeyMode, Option<OperatorCommand>) {
    if key.kind == KeyEventKind::Release {
        return (mode.clone(), None);
    }
    if key.modifiers.contains(KeyModifiers::CONTROL) && key.code == KeyCode::Char('c') {
        return (KeyMode::Normal, Some(OperatorCommand::Quit));
    }
    match mode {
        KeyMode::Normal if matches!(key.code, KeyCode::Char('a' | 'A')) => {
            (KeyMode::PickReason, None)
        }
        KeyMode::Normal => (KeyMode::Normal, normal(key.code)),
        KeyMode::PickReason => pick(key.code),
        KeyMode::TypeReason(text) => type_reason(text, key.code),
    }
}

fn normal(code: KeyCode) -> Option<OperatorCommand> {
    let c = match code {
        KeyCode::Enter => return Some(OperatorCommand::NextBeetle),
        KeyCode::Char(c) => c.to_ascii_lowercase(),
        _ => return None,
    };
    match c {
        'p' => Some(OperatorCommand::Pause),
        'r' => Some(OperatorCommand::Resume),
        's' => Some(OperatorCommand::Stop),
        'n' => Some(OperatorCommand::NextBeetle),
        'q' => Some(OperatorCommand::Quit),
        _ => None,
    }
}

fn pick(code: KeyCode) -> (KeyMode, Option<OperatorCommand>) {
    let abort = |r| (KeyMode::Normal, Some(OperatorCommand::AbortEpisode(r)));
    match code {
        KeyCode::Char('e' | 'E') => abort(AbortReason::BeetleExhausted),
        KeyCode::Char('h' | 'H') => abort(AbortReason::BeetleHid),
        KeyCode::Char('o' | 'O') => (KeyMode::TypeReason(String::new()), None),
        KeyCode::Esc => (KeyMode::Normal, None),
        _ => (KeyMode::PickReason, None),
    }
}

fn type_reason(text: &str, code: KeyCode) -> (KeyMode, Option<OperatorCommand>) {
    let mut text = text.to_string();
    match code {
        KeyCode::Esc => return (KeyMode::Normal, None),
        KeyCode::Enter if !text.trim().is_empty() => {
            let reason = AbortReason::Other(text.trim().to_string());
            return (KeyMode::Normal, Some(OperatorCommand::AbortEpisode(reason)));
        }
        KeyCode::Backspace => {
            text.pop();
        }
        KeyCode::Char(c) if text.chars().count() < 80 => text.push(c),
        _ => {}
    }
    (KeyMode::TypeReason(text), None)
}

/// The bottom line for a mode.
pub fn prompt(mode: &KeyMode) -> String {
    match mode {
        KeyMode::Normal => LEGEND.to_string(),
        KeyMode::PickReason => {
            "abort because: e beetle exhausted  h beetle hid  o other...  Esc cancel".to_string()
        }
        KeyMode::TypeReason(text) => {
            format!("abort, other reason: {text}_   (Enter confirms, Esc cancels)")
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use ratatui::crossterm::event::KeyEventState;

    fn key(code: KeyCode) -> KeyEvent {
        KeyEvent::new(code, KeyModifiers::NONE)
    }

    fn press(mode: &KeyMode, c: char) -> (KeyMode, Option<OperatorCommand>) {
        on_key(mode, key(KeyCode::Char(c)))
    }

    #[test]
    fn single_keys_are_commands() {
        let n = KeyMode::Normal;
        assert_eq!(press(&n, 'p'), (n.clone(), Some(OperatorCommand::Pause)));
        assert_eq!(press(&n, 'R'), (n.clone(), Some(OperatorCommand::Resume)));
        assert_eq!(press(&n, 's'), (n.clone(), Some(OperatorCommand::Stop)));
        assert_eq!(
            press(&n, 'n'),
            (n.clone(), Some(OperatorCommand::NextBeetle))
        );
        assert_eq!(
            on_key(&n, key(KeyCode::Enter)),
            (n.clone(), Some(OperatorCommand::NextBeetle))
        );
        assert_eq!(press(&n, 'q'), (n.clone(), Some(OperatorCommand::Quit)));
        assert_eq!(press(&n, 'x'), (n.clone(), None));
        let ctrl_c = KeyEvent::new(KeyCode::Char('c'), KeyModifiers::CONTROL);
        assert_eq!(on_key(&n, ctrl_c), (n.clone(), Some(OperatorCommand::Quit)));
        // A release (terminals that report them) does nothing.
        let release = KeyEvent::new_with_kind_and_state(
            KeyCode::Char('s'),
            KeyModifiers::NONE,
            KeyEventKind::Release,
            KeyEventState::NONE,
        );
        assert_eq!(on_key(&n, release), (n, None));
    }

    #[test]
    fn abort_picks_a_reason_or_cancels() {
        let (m, c) = press(&KeyMode::Normal, 'a');
        assert_eq!((m.clone(), c), (KeyMode::PickReason, None));
        let abort = |r| Some(OperatorCommand::AbortEpisode(r));
        assert_eq!(
            press(&m, 'e'),
            (KeyMode::Normal, abort(AbortReason::BeetleExhausted))
        );
        assert_eq!(
            press(&m, 'h'),
            (KeyMode::Normal, abort(AbortReason::BeetleHid))
        );
        // Other keys keep the picker open; s does not stop from inside it.
        assert_eq!(press(&m, 's'), (KeyMode::PickReason, None));
        assert_eq!(on_key(&m, key(KeyCode::Esc)), (KeyMode::Normal, None));
    }

    #[test]
    fn other_takes_typed_text_with_backspace_and_refuses_empty_text() {
        let (mut m, _) = press(&KeyMode::PickReason, 'o');
        assert_eq!(
            on_key(&m, key(KeyCode::Enter)),
            (KeyMode::TypeReason(String::new()), None)
        );
        for c in "wet!".chars() {
            m = press(&m, c).0;
        }
        m = on_key(&m, key(KeyCode::Backspace)).0;
        assert_eq!(m, KeyMode::TypeReason("wet".into()));
        // q while typing is text, not quit.
        m = press(&m, 'q').0;
        assert_eq!(
            on_key(&m, key(KeyCode::Enter)),
            (
                KeyMode::Normal,
                Some(OperatorCommand::AbortEpisode(AbortReason::Other(
                    "wetq".into()
                )))
            )
        );
        assert_eq!(on_key(&m, key(KeyCode::Esc)), (KeyMode::Normal, None));
        assert!(prompt(&m).starts_with("abort, other reason: wetq_"));
    }
}
