//! The terminal console's screen: a title line, the map beside the status pane, one
//! line per robot, the latest events and the key legend (or the abort picker).

use super::event::Level;
use super::text::{num, safety_name, stop_text};
use super::tui_keys::{KeyMode, prompt};
use super::tui_map::{MapWidget, fit};
use super::view::{ConsoleView, Phase, RobotStatus, Seen};
use brids_env::Arena;
use ratatui::Frame;
use ratatui::layout::{Constraint, Layout, Rect};
use ratatui::style::{Color, Modifier, Style};
use ratatui::text::Line;
use ratatui::widgets::{Block, Paragraph};
use std::collections::VecDeque;

/// One event line kept for the events pane: when (s), how loud, what.
pub(crate) type Logged = (f64, Level, String);

/// Everything one frame shows.
pub(crate) struct Screen<'a> {
    /// The latest view (None before the host loop's first).
    pub view: Option<&'a ConsoleView>,
    /// The arena, for walls, zones and the goal.
    pub arena: Option<&'a Arena>,
    /// The latest events, oldest first.
    pub log: &'a VecDeque<Logged>,
    /// The keyboard's mode (legend or picker).
    pub mode: &'a KeyMode,
}

/// Lines of the status pane, borders included.
const STATUS_ROWS: u16 = 11;

/// Lines the events pane keeps at least, borders included.
const LOG_ROWS: u16 = 6;

/// Draws one frame.
pub(crate) fn draw(frame: &mut Frame, s: &Screen) {
    let area = frame.area();
    let robots = s.view.map_or(0, |v| v.robots.len()) as u16;
    let [title, middle, robots_area, log, legend] = Layout::vertical([
        Constraint::Length(1),
        Constraint::Length(middle_rows(s.view, area)),
        Constraint::Length(robots + 3),
        Constraint::Min(LOG_ROWS),
        Constraint::Length(1),
    ])
    .areas(area);
    frame.render_widget(title_line(s.view), title);
    frame.render_widget(
        Paragraph::new(prompt(s.mode)).style(Style::default().add_modifier(Modifier::REVERSED)),
        legend,
    );
    frame.render_widget(log_pane(s.log, log.height.saturating_sub(2)), log);
    let Some(v) = s.view else {
        return;
    };
    let (cols, _) = map_cells(v, area, middle.height);
    let [map, status] =
        Layout::horizontal([Constraint::Length(cols + 2), Constraint::Min(10)]).areas(middle);
    frame.render_widget(
        MapWidget {
            view: v,
            arena: s.arena,
        },
        map,
    );
    frame.render_widget(status_pane(v), status);
    frame.render_widget(robots_pane(&v.robots), robots_area);
}

/// The map's grid for a middle band `rows` tall: at most 55 % of the width.
fn map_cells(v: &ConsoleView, area: Rect, rows: u16) -> (u16, u16) {
    let cols = (area.width * 55 / 100).saturating_sub(2);
    fit(
        v.arena_width_cm,
        v.arena_height_cm,
        cols,
        rows.saturating_sub(2),
    )
}

/// The map-and-status band: as tall as the map wants within what the other panes
/// leave, and never shorter than the status pane.
fn middle_rows(view: Option<&ConsoleView>, area: Rect) -> u16 {
    let Some(v) = view else {
        return STATUS_ROWS;
    };
    let others = 1 + (v.robots.len() as u16 + 3) + LOG_ROWS + 1;
    let most = area.height.saturating_sub(others).max(STATUS_ROWS);
    let (_, rows) = map_cells(v, area, most);
    (rows + 2).max(STATUS_ROWS)
}

fn title_line(view: Option<&ConsoleView>) -> Paragraph<'static> {
    let Some(v) = view else {
        return Paragraph::new(" brids live · waiting for the host loop");
    };
    let iteration = match v.max_iterations {
        Some(m) => format!("{}/{m}", v.iteration),
        None => v.iteration.to_string(),
    };
    let text = format!(
        " brids live · {} · episode {}/{} · beetle {} · iteration {} · t {:.1} s",
        v.experiment,
        v.episode.index,
        v.episode.of,
        v.beetle + 1,
        iteration,
        v.t_s
    );
    let style = match v.safety.stop_reason() {
        Some(_) => Style::default().bg(Color::Red).fg(Color::White),
        None => Style::default(),
    };
    Paragraph::new(text).style(style.add_modifier(Modifier::BOLD))
}

fn seen_text(s: Option<&Seen>) -> String {
    match s {
        None => "never seen".to_string(),
        Some(s) => format!(
            "({:.1}, {:.1}) {:>4.0}°",
            s.pose.x_cm,
            s.pose.y_cm,
            s.pose.heading_rad.to_degrees()
        ),
    }
}

fn age_text(s: Option<&Seen>) -> String {
    match s {
        None => "-".to_string(),
        Some(s) if s.stale => format!("STALE {:.2}", s.age_s),
        Some(s) => format!("{:.2} s", s.age_s),
    }
}

fn status_pane(v: &ConsoleView) -> Paragraph<'static> {
    let phase = match v.phase {
        Phase::WaitingForPlacement { beetle } => {
            format!("waiting: place beetle {}, then n", beetle + 1)
        }
        p => p.name().to_string(),
    };
    let safety = match v.safety.stop_reason() {
        Some(r) => format!("STOPPED: {}", stop_text(&r)),
        None => safety_name(v.safety).to_string(),
    };
    let t = &v.tracker;
    let subgoal = v.subgoal.map_or("-".to_string(), |s| {
        format!("field {} → ({:.1}, {:.1})", s.field, s.at_cm.x, s.at_cm.y)
    });
    let alarm = Style::default().fg(Color::Red).add_modifier(Modifier::BOLD);
    let mut lines = vec![
        Line::from(format!("phase    {phase}")),
        Line::from(format!("safety   {safety}")),
        Line::from(format!(
            "ε        {:<8} α {}",
            num(v.epsilon, 3),
            num(v.alpha, 3)
        )),
        Line::from(format!("reward   {}", num(v.last_reward, 3))),
        Line::from(format!(
            "tracker  {}  {:.1} fps  dropped {}",
            if t.stale { "STALE" } else { "ok" },
            t.fps,
            t.dropped
        )),
        Line::from(format!(
            "         malformed {}  untrusted {}  unknown {}",
            t.malformed, t.untrusted, t.unknown_markers
        )),
        Line::from(format!(
            "beetle   {}  {}",
            seen_text(v.beetle_pose.as_ref()),
            age_text(v.beetle_pose.as_ref())
        )),
        Line::from(format!("subgoal  {subgoal}")),
    ];
    if let Some(e) = &t.last_error {
        lines.push(Line::from(format!("         last error: {e}")));
    }
    if v.safety.stop_reason().is_some() {
        lines[1] = lines[1].clone().style(alarm);
    }
    if matches!(v.phase, Phase::WaitingForPlacement { .. }) {
        lines[0] = lines[0].clone().style(alarm);
    }
    Paragraph::new(lines).block(Block::bordered().title(" status "))
}

fn robot_line(r: &RobotStatus) -> Line<'static> {
    let target = r.target.map_or("-".to_string(), |t| {
        let replaced = if t.clamped { " repl" } else { "" };
        format!("({:.1}, {:.1}){replaced}", t.point.x, t.point.y)
    });
    let learner = r.learner.map_or("-".to_string(), |l| {
        let how = match l.explored {
            Some(true) => " explore",
            Some(false) => " greedy",
            None => "",
        };
        let q = l.q.map_or(String::new(), |q| format!(" q {q:.2}"));
        format!("s{} a{}{how}{q}", l.state, l.action)
    });
    let link = match (r.link.last_reply_age_s, r.link.failures_in_a_row) {
        (None, _) => "no reply".to_string(),
        (Some(a), 0) => format!("{a:.2} s"),
        (Some(a), f) => format!("{a:.2} s {f} fail"),
    };
    let battery = r.link.battery.map_or("-".to_string(), |b| match b.percent {
        Some(p) => format!("{p}%"),
        None => format!("raw {}", b.raw),
    });
    let text = format!(
        "{:<3}{:<19}{:<11}{:<18}{:<24}{:<5}{:<14}{}",
        r.id,
        seen_text(r.pose.as_ref()),
        age_text(r.pose.as_ref()),
        target,
        learner,
        if r.pumping { "on" } else { "off" },
        link,
        battery
    );
    let bad = r.pose.is_none_or(|p| p.stale) || r.link.failures_in_a_row > 0;
    let style = if bad {
        Style::default().fg(Color::Red)
    } else {
        Style::default()
    };
    Line::from(text).style(style)
}

fn robots_pane(robots: &[RobotStatus]) -> Paragraph<'static> {
    let header = format!(
        "{:<3}{:<19}{:<11}{:<18}{:<24}{:<5}{:<14}{}",
        "id", "pose (cm, °)", "age", "target (cm)", "learner", "pump", "link", "batt"
    );
    let mut lines = vec![Line::from(header).style(Style::default().add_modifier(Modifier::BOLD))];
    lines.extend(robots.iter().map(robot_line));
    Paragraph::new(lines).block(Block::bordered().title(" robots "))
}

fn log_pane(log: &VecDeque<Logged>, rows: u16) -> Paragraph<'static> {
    let skip = log.len().saturating_sub(usize::from(rows));
    let lines: Vec<Line> = log
        .iter()
        .skip(skip)
        .map(|(t, level, text)| {
            let style = match level {
                Level::Info => Style::default(),
                Level::Warning => Style::default().fg(Color::Yellow),
                Level::Alarm => Style::default().fg(Color::Red).add_modifier(Modifier::BOLD),
            };
            Line::from(format!("{t:>9.3}  {text}")).style(style)
        })
        .collect();
    Paragraph::new(lines).block(Block::bordered().title(" events "))
}
