//! What the operator can tell the host loop, and the plain console's command lines.

use std::fmt;

/// One operator command. The host loop decides what each means in its current phase
/// (a Resume while running does nothing) and answers with a
/// [`ConsoleEvent`](super::ConsoleEvent).
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum OperatorCommand {
    /// Stop the robots and pumps and hold the iteration until Resume.
    Pause,
    /// Carry on after a pause.
    Resume,
    /// Everything stops now (the safety machine's operator stop; latches).
    Stop,
    /// End the episode now, recorded as aborted for this reason.
    AbortEpisode(AbortReason),
    /// The beetle is placed: start the next episode (the table's confirmation).
    NextBeetle,
    /// Leave the host loop after stopping everything; completed episodes stay saved.
    Quit,
}

/// Why the operator ended an episode.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum AbortReason {
    /// The beetle stopped responding (the paper swaps an exhausted beetle).
    BeetleExhausted,
    /// The beetle hid (under a wall, in a corner) where the robots cannot work.
    BeetleHid,
    /// Anything else, in the operator's words.
    Other(String),
}

impl AbortReason {
    /// The word records and the plain console use: `beetle_exhausted`, `beetle_hid`,
    /// `other`.
    pub fn name(&self) -> &'static str {
        match self {
            AbortReason::BeetleExhausted => "beetle_exhausted",
            AbortReason::BeetleHid => "beetle_hid",
            AbortReason::Other(_) => "other",
        }
    }
}

impl fmt::Display for AbortReason {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            AbortReason::Other(text) => write!(f, "other: {text}"),
            r => f.write_str(r.name()),
        }
    }
}

impl OperatorCommand {
    /// The word the plain console prints (`pause`, `abort`, ...).
    pub fn name(&self) -> &'static str {
        match self {
            OperatorCommand::Pause => "pause",
            OperatorCommand::Resume => "resume",
            OperatorCommand::Stop => "stop",
            OperatorCommand::AbortEpisode(_) => "abort",
            OperatorCommand::NextBeetle => "next",
            OperatorCommand::Quit => "quit",
        }
    }
}

impl fmt::Display for OperatorCommand {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            OperatorCommand::AbortEpisode(r) => write!(f, "abort ({r})"),
            c => f.write_str(c.name()),
        }
    }
}

/// A line the plain console read, understood.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Input {
    /// A command for the host loop.
    Command(OperatorCommand),
    /// `?`: the console prints its help.
    Help,
}

/// The plain console's commands, one per line of help.
pub const HELP: [&str; 8] = [
    "p: pause (robots stop, pumps off)",
    "r: resume",
    "s: stop everything now",
    "a exhausted | a hid | a other TEXT: abort the episode for that reason",
    "n (or an empty line): the beetle is placed, next episode",
    "q: quit (stops everything; completed episodes stay saved)",
    "?: this help",
    "long forms: pause, resume, stop, abort, next, quit, help",
];

/// One command line: a letter or word, and for abort its reason. An empty line is
/// [`OperatorCommand::NextBeetle`] (the table's "press Enter"). The error says what
/// was wrong and what to type instead.
pub fn parse_line(line: &str) -> Result<Input, String> {
    let line = line.trim();
    let (word, rest) = match line.split_once(char::is_whitespace) {
        Some((w, r)) => (w, r.trim()),
        None => (line, ""),
    };
    let plain = |c: OperatorCommand| {
        if rest.is_empty() {
            Ok(Input::Command(c))
        } else {
            Err(format!("{word} takes no argument (got {rest:?})"))
        }
    };
    match word.to_ascii_lowercase().as_str() {
        "" | "n" | "next" => plain(OperatorCommand::NextBeetle),
        "p" | "pause" => plain(OperatorCommand::Pause),
        "r" | "resume" => plain(OperatorCommand::Resume),
        "s" | "stop" => plain(OperatorCommand::Stop),
        "q" | "quit" => plain(OperatorCommand::Quit),
        "?" | "h" | "help" => {
            if rest.is_empty() {
                Ok(Input::Help)
            } else {
                Err(format!("{word} takes no argument (got {rest:?})"))
            }
        }
        "a" | "abort" => {
            abort_reason(rest).map(|r| Input::Command(OperatorCommand::AbortEpisode(r)))
        }
        _ => Err(format!("unknown command {line:?}; type ? for help")),
    }
}

fn abort_reason(rest: &str) -> Result<AbortReason, String> {
    let (word, text) = match rest.split_once(char::is_whitespace) {
        Some((w, t)) => (w, t.trim()),
        None => (rest, ""),
    };
    let alone = |r: AbortReason| {
        if text.is_empty() {
            Ok(r)
        } else {
            Err(format!(
                "abort {word} takes no text (got {text:?}); use a other TEXT"
            ))
        }
    };
    match word.to_ascii_lowercase().as_str() {
        "exhausted" => alone(AbortReason::BeetleExhausted),
        "hid" => alone(AbortReason::BeetleHid),
        "other" if text.is_empty() => {
            Err("abort other needs a text: a other WHAT HAPPENED".to_string())
        }
        "other" => Ok(AbortReason::Other(text.to_string())),
        "" => Err("abort needs a reason: a exhausted, a hid or a other TEXT".to_string()),
        _ => Err(format!(
            "unknown abort reason {word:?}: a exhausted, a hid or a other TEXT"
        )),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cmd(line: &str) -> OperatorCommand {
        match parse_line(line) {
            Ok(Input::Command(c)) => c,
            other => panic!("{line:?}: {other:?}"),
        }
    }

    #[test]
    fn letters_and_words_parse_to_commands() {
        assert_eq!(cmd("p"), OperatorCommand::Pause);
        assert_eq!(cmd(" PAUSE \r"), OperatorCommand::Pause);
        assert_eq!(cmd("r"), OperatorCommand::Resume);
        assert_eq!(cmd("s"), OperatorCommand::Stop);
        assert_eq!(cmd("n"), OperatorCommand::NextBeetle);
        assert_eq!(cmd(""), OperatorCommand::NextBeetle);
        assert_eq!(cmd("q"), OperatorCommand::Quit);
        assert_eq!(parse_line("?"), Ok(Input::Help));
        assert_eq!(
            cmd("a exhausted"),
            OperatorCommand::AbortEpisode(AbortReason::BeetleExhausted)
        );
        assert_eq!(
            cmd("abort hid"),
            OperatorCommand::AbortEpisode(AbortReason::BeetleHid)
        );
        assert_eq!(
            cmd("a other  flipped on its back "),
            OperatorCommand::AbortEpisode(AbortReason::Other("flipped on its back".into()))
        );
    }

    #[test]
    fn bad_lines_say_what_to_type() {
        let err = |l: &str| parse_line(l).unwrap_err();
        assert_eq!(err("x"), "unknown command \"x\"; type ? for help");
        assert_eq!(
            err("a"),
            "abort needs a reason: a exhausted, a hid or a other TEXT"
        );
        assert_eq!(
            err("a tired"),
            "unknown abort reason \"tired\": a exhausted, a hid or a other TEXT"
        );
        assert_eq!(
            err("a other"),
            "abort other needs a text: a other WHAT HAPPENED"
        );
        assert_eq!(
            err("a hid now"),
            "abort hid takes no text (got \"now\"); use a other TEXT"
        );
        assert_eq!(err("p 3"), "p takes no argument (got \"3\")");
    }
}
