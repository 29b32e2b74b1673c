//! What the robots learned (`brids policy`): for each robot and field, each state's best
//! action point as an arrow around a beetle glyph, its length by the Q-value margin over
//! the second-best action, its colour by where the point lies from the beetle (ahead,
//! aside, behind), faded where the state was never visited. The paper's Q-tables and the
//! bandit's (`brids_learn::BanditState`: posterior mean rewards over body-frame bearing
//! sectors) are drawn alike.

use super::draw::{self, GOAL_COLOUR, ZONE_COLOUR};
use crate::LabError;
use crate::plot::{Svg, decimal, fixed};
use brids_geom::{ActionSet, SECTORS};
use brids_learn::{
    BANDIT_FORMAT, BanditState, HoldMode, QTable, STATE_FORMAT, Shape, StateEncoding,
};
use serde::Deserialize;
use std::f64::consts::PI;
use std::path::Path;

/// The Q-tables of a team with what it takes to read them.
#[derive(Debug, Clone)]
pub struct Policy {
    /// A title naming where the tables come from.
    pub title: String,
    /// How states were encoded.
    pub encoding: StateEncoding,
    /// The action set.
    pub actions: ActionSet,
    /// The tables.
    pub q: QTable,
    /// Field names (area names), or `field l`.
    pub field_names: Vec<String>,
    /// Episodes the team had completed.
    pub episodes_completed: u64,
    /// What the values are.
    pub values: PolicyValues,
    /// Names of the table rows (robots, or robot groups for a pooled bandit); empty:
    /// `robot k`.
    pub robot_names: Vec<String>,
    /// One more line under the title, if any (a bandit's Hold episodes).
    pub note: Option<String>,
}

impl Policy {
    /// The policy in a learner state file (docs/LEARNER.md), named by its path.
    pub fn from_state_file(path: &Path) -> Result<Policy, LabError> {
        let text = std::fs::read_to_string(path).map_err(|e| LabError::io(path, e))?;
        #[derive(Deserialize)]
        struct Format {
            format: String,
        }
        match serde_json::from_str::<Format>(&text) {
            Ok(f) if f.format == BANDIT_FORMAT => {
                let state = BanditState::from_json_described(&text, path)?;
                let fields = (0..state.group_layout().1)
                    .map(|l| format!("field {l}"))
                    .collect();
                Ok(Policy::of_bandit(
                    path.display().to_string(),
                    &state,
                    fields,
                ))
            }
            _ => parse_state_json(&text, path),
        }
    }

    /// A bandit's policy: one row per robot group, one panel per field group, one cell
    /// per bearing sector, valued by posterior mean reward. `field_names` names the
    /// fields (used when fields keep their own tables).
    pub fn of_bandit(title: String, state: &BanditState, field_names: Vec<String>) -> Policy {
        let c = state.config();
        let (robot_groups, field_groups) = state.group_layout();
        let actions = state.action_set();
        let shape = Shape {
            robots: robot_groups,
            fields: field_groups,
            states: c.bearing_sectors,
            actions: actions.len(),
        };
        let q = QTable::from_vec(shape, state.posterior_means_cm())
            .expect("the bandit's layout is [group][state][point]");
        let robot_names = match (c.helper_role, c.pool_robots) {
            (true, true) => vec!["robot 0 (leader)".into(), "robots 1+ (helpers)".into()],
            (_, false) => (0..robot_groups).map(|k| format!("robot {k}")).collect(),
            (false, true) => vec!["all robots (one pooled table)".into()],
        };
        let field_names = if c.share_fields {
            vec!["all fields (one table)".into()]
        } else {
            field_names
        };
        let note = (c.hold == HoldMode::Episode).then(|| {
            let [(na, sa), (nh, sh)] = state.episode_modes();
            format!(
                "Hold by episode: robots 1+ acted in {na} episodes ({sa} successes) and held in {nh} ({sh} successes)."
            )
        });
        Policy {
            title,
            encoding: StateEncoding::Relative,
            actions,
            q,
            field_names,
            episodes_completed: state.episodes_completed(),
            values: PolicyValues::MeanProgressCm,
            robot_names,
            note,
        }
    }
}

/// What a policy's values are.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PolicyValues {
    /// The paper's Q-values.
    Q,
    /// A bandit's posterior mean reward: the beetle's progress per iteration, cm.
    MeanProgressCm,
}

impl PolicyValues {
    /// How the header names them.
    pub fn name(self) -> &'static str {
        match self {
            PolicyValues::Q => "Q-value",
            PolicyValues::MeanProgressCm => "posterior mean progress (cm)",
        }
    }

    /// How a cell's tooltip names one.
    pub fn symbol(self) -> &'static str {
        match self {
            PolicyValues::Q => "Q",
            PolicyValues::MeanProgressCm => "mean progress cm",
        }
    }
}

/// The parts of a state file the picture needs (serde ignores the rest).
#[derive(Deserialize)]
struct StateFile {
    format: String,
    state_encoding: StateEncoding,
    action_directions: usize,
    action_distances_cm: Vec<f64>,
    robots: usize,
    fields: usize,
    states: usize,
    actions: usize,
    episodes_completed: u64,
    q: Vec<Vec<Vec<Vec<f64>>>>,
}

fn parse_state_json(text: &str, path: &Path) -> Result<Policy, LabError> {
    let bad = |line: usize, message: String| LabError::Malformed {
        path: path.to_path_buf(),
        line,
        message,
    };
    let f: StateFile = serde_json::from_str(text).map_err(|e| bad(e.line(), e.to_string()))?;
    if f.format != STATE_FORMAT {
        return Err(bad(
            0,
            format!("format is `{}`, not `{STATE_FORMAT}`", f.format),
        ));
    }
    let actions = ActionSet::new(f.action_directions, f.action_distances_cm.clone())
        .map_err(|e| bad(0, format!("action set: {e}")))?;
    let shape = Shape {
        robots: f.robots,
        fields: f.fields,
        states: f.states,
        actions: f.actions,
    };
    if f.states != f.state_encoding.states() || f.actions != actions.len() {
        return Err(bad(
            0,
            format!(
                "{} states and {} actions do not fit encoding `{}` ({} states) and {} × {} action points",
                f.states,
                f.actions,
                f.state_encoding.name(),
                f.state_encoding.states(),
                f.action_directions,
                f.action_distances_cm.len()
            ),
        ));
    }
    let flat = flatten_q(&f).map_err(|m| bad(0, m))?;
    let q = QTable::from_vec(shape, flat).expect("dimensions checked");
    Ok(Policy {
        title: path.display().to_string(),
        encoding: f.state_encoding,
        actions,
        q,
        field_names: (0..f.fields).map(|l| format!("field {l}")).collect(),
        episodes_completed: f.episodes_completed,
        values: PolicyValues::Q,
        robot_names: Vec::new(),
        note: None,
    })
}

/// The tables `q[k][l][s][a]` as one vector, or the first place where they do not fit
/// the file's dimensions.
fn flatten_q(f: &StateFile) -> Result<Vec<f64>, String> {
    let mut flat = Vec::with_capacity(f.robots * f.fields * f.states * f.actions);
    let want = |what: &str, got: usize, n: usize| {
        (got != n).then(|| format!("{what} has {got} entries, expected {n}"))
    };
    if let Some(m) = want("q", f.q.len(), f.robots) {
        return Err(m);
    }
    for (k, robot) in f.q.iter().enumerate() {
        if let Some(m) = want(&format!("q[{k}]"), robot.len(), f.fields) {
            return Err(m);
        }
        for (l, table) in robot.iter().enumerate() {
            if let Some(m) = want(&format!("q[{k}][{l}]"), table.len(), f.states) {
                return Err(m);
            }
            for (s, row) in table.iter().enumerate() {
                if let Some(m) = want(&format!("q[{k}][{l}][{s}]"), row.len(), f.actions) {
                    return Err(m);
                }
                if let Some(a) = row.iter().position(|v| !v.is_finite()) {
                    return Err(format!("q[{k}][{l}][{s}][{a}] is not finite"));
                }
                flat.extend_from_slice(row);
            }
        }
    }
    Ok(flat)
}

/// One state's learned choice.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Choice {
    /// The best action (the first of equals).
    pub best: usize,
    /// Its Q-value.
    pub q: f64,
    /// Its margin over the second-best action (0 for a tie).
    pub margin: f64,
    /// Whether any Q-value of the state differs from 0, i.e. it was ever updated.
    pub visited: bool,
}

/// The choice in the row `row` of one state (one value per action).
pub fn choice(row: &[f64]) -> Choice {
    let mut best = 0;
    for (a, &v) in row.iter().enumerate() {
        if v > row[best] {
            best = a;
        }
    }
    let second = row
        .iter()
        .enumerate()
        .filter(|&(a, _)| a != best)
        .map(|(_, &v)| v)
        .fold(f64::NEG_INFINITY, f64::max);
    Choice {
        best,
        q: row[best],
        margin: if second.is_finite() {
            row[best] - second
        } else {
            0.0
        },
        visited: row.iter().any(|&v| v != 0.0),
    }
}

/// A representative (heading, direction to the sub-goal) of state `s` of `states`,
/// radians: the sector centres for the paper's encoding; heading up for the relative one
/// (`states` sectors counter-clockwise, sector 0 straight ahead).
pub fn state_angles(encoding: StateEncoding, states: usize, s: usize) -> (f64, f64) {
    match encoding {
        StateEncoding::Paper => {
            let sector = 2.0 * PI / SECTORS as f64;
            ((s / SECTORS) as f64 * sector, (s % SECTORS) as f64 * sector)
        }
        StateEncoding::Relative => (PI / 2.0, PI / 2.0 + s as f64 * 2.0 * PI / states as f64),
    }
}

/// Where an action point lies from the beetle: 0 ahead (within ±22.5°), 1 ahead aside
/// (45°), 2 beside (90°), 3 behind.
pub fn bearing_class(relative_rad: f64) -> usize {
    let deg = brids_geom::wrap_angle(relative_rad).to_degrees().abs();
    match deg {
        d if d < 22.5 => 0,
        d if d < 67.5 => 1,
        d if d < 112.5 => 2,
        _ => 3,
    }
}

const BEARING_COLOURS: [&str; 4] = [GOAL_COLOUR, "#0072B2", "#E69F00", ZONE_COLOUR];
const BEARING_NAMES: [&str; 4] = ["ahead", "45° aside", "90° aside", "behind"];
const CELL: f64 = 36.0;
const LEFT: f64 = 84.0;
const TOP: f64 = 100.0;
const GAP: f64 = 36.0;
const PANEL_HEAD: f64 = 40.0;

/// Robots whose tables are equal in every field (after sharing they usually are), in
/// groups drawn once.
pub fn robot_groups(q: &QTable) -> Vec<Vec<usize>> {
    let sh = q.shape();
    let same = |a: usize, b: usize| (0..sh.fields).all(|l| q.block(a, l) == q.block(b, l));
    let mut groups: Vec<Vec<usize>> = Vec::new();
    for k in 0..sh.robots {
        match groups.iter_mut().find(|g| same(g[0], k)) {
            Some(g) => g.push(k),
            None => groups.push(vec![k]),
        }
    }
    groups
}

/// An id for this picture's glyph, so that several pictures can share one HTML page.
fn glyph_id(title: &str) -> String {
    let slug: String = title
        .chars()
        .map(|c| if c.is_ascii_alphanumeric() { c } else { '-' })
        .collect();
    format!("policy-beetle-{slug}")
}

/// The picture of `policy`: one panel per group of robots with equal tables (rows) and
/// field (columns); in each, one cell per state (rows: the beetle's heading sector;
/// columns: the direction to its sub-goal; one row for the relative encoding).
pub fn policy_svg(policy: &Policy) -> String {
    let sh = policy.q.shape();
    let groups = robot_groups(&policy.q);
    let (rows, cols) = match policy.encoding {
        StateEncoding::Paper => (SECTORS, SECTORS),
        StateEncoding::Relative => (1, sh.states),
    };
    let pw = cols as f64 * CELL;
    let ph = rows as f64 * CELL + PANEL_HEAD + 16.0;
    let width = (LEFT + sh.fields as f64 * (pw + GAP)).max(760.0);
    let top = TOP + if policy.note.is_some() { 16.0 } else { 0.0 };
    let height = top + groups.len() as f64 * (ph + GAP);
    let max_margin = (0..sh.robots * sh.fields * sh.states)
        .map(|i| {
            let (k, l, s) = (
                i / (sh.fields * sh.states),
                i / sh.states % sh.fields,
                i % sh.states,
            );
            choice(policy.q.row(k, l, s)).margin
        })
        .fold(0.0, f64::max);
    let mut svg = Svg::new(width.round(), height.round(), 11);
    svg.rect(0, 0, width.round(), height.round())
        .attr("fill", "white")
        .end();
    let id = glyph_id(&policy.title);
    svg.el("defs").open();
    svg.el("g").attr("id", &id).open();
    draw::beetle_shape(&mut svg, CELL * 0.3, 1.0, "#777", "rotate(0)");
    svg.close("g");
    svg.close("defs");
    svg.text(16, 24)
        .attr("font-size", 16)
        .attr("font-weight", "bold")
        .content(format_args!(
            "What the robots learned: {} ({} episodes)",
            policy.title, policy.episodes_completed
        ));
    svg.text(16, 44).attr("font-size", 12).content(
        "Each cell is a state: the beetle's heading (rows, the grey beetle) and the direction to its sub-goal (columns, the green dot).",
    );
    svg.text(16, 60).attr("font-size", 12).content(format_args!(
        "The arrow points to the best action point, its length by the {v} margin over the second best (longest {}); faded: never visited (all {v}s 0).",
        decimal(max_margin, 3),
        v = policy.values.name()
    ));
    if let Some(note) = &policy.note {
        svg.text(16, 76).attr("font-size", 12).content(note);
    }
    let legend_y = top - 22.0;
    let mut x = 16.0;
    for (c, name) in BEARING_COLOURS.iter().zip(BEARING_NAMES) {
        svg.line(fixed(x, 1), legend_y, fixed(x + 18.0, 1), legend_y)
            .attr("stroke", *c)
            .attr("stroke-width", 3)
            .end();
        svg.text(fixed(x + 24.0, 1), legend_y + 4.0)
            .content(format_args!("best point {name}"));
        x += 150.0;
    }
    for (gi, group) in groups.iter().enumerate() {
        for l in 0..sh.fields {
            let x0 = LEFT + l as f64 * (pw + GAP);
            let y0 = top + gi as f64 * (ph + GAP);
            let ctx = PanelCtx {
                robots: group,
                field: l,
                origin: (x0, y0),
                grid: (rows, cols),
                max_margin,
                glyph: &id,
            };
            panel(&mut svg, policy, &ctx);
        }
    }
    svg.finish()
}

/// Where and what one panel draws.
struct PanelCtx<'a> {
    robots: &'a [usize],
    field: usize,
    origin: (f64, f64),
    grid: (usize, usize),
    max_margin: f64,
    glyph: &'a str,
}

fn robots_label(robots: &[usize], names: &[String]) -> String {
    match robots {
        [k] if *k < names.len() => names[*k].clone(),
        [k] => format!("robot {k}"),
        _ => format!(
            "robots {} (equal tables)",
            robots
                .iter()
                .map(|k| k.to_string())
                .collect::<Vec<_>>()
                .join(", ")
        ),
    }
}

fn panel(svg: &mut Svg, policy: &Policy, p: &PanelCtx<'_>) {
    let (k, l) = (p.robots[0], p.field);
    let (x0, y0) = p.origin;
    let (rows, cols) = p.grid;
    let states = policy.q.shape().states;
    let choices: Vec<Choice> = (0..states).map(|s| choice(policy.q.row(k, l, s))).collect();
    let visited = choices.iter().filter(|c| c.visited).count();
    let ahead = choices
        .iter()
        .filter(|c| c.visited && bearing_class(policy.actions.relative_angle(c.best)) == 0)
        .count();
    svg.el("g").attr("class", "policy-panel").open();
    svg.text(fixed(x0, 1), fixed(y0 + 12.0, 1))
        .attr("font-weight", "bold")
        .attr("font-size", 12)
        .content(format_args!(
            "{} · {}",
            robots_label(p.robots, &policy.robot_names),
            policy.field_names.get(l).map_or("?", String::as_str)
        ));
    svg.text(fixed(x0, 1), fixed(y0 + 27.0, 1))
        .attr("fill", "#444")
        .content(format_args!(
            "{visited} of {states} states visited; best point ahead in {ahead}"
        ));
    let gy = y0 + PANEL_HEAD;
    if policy.encoding == StateEncoding::Paper && l == 0 {
        for h in 0..rows {
            svg.text(
                fixed(x0 - 6.0, 1),
                fixed(gy + (h as f64 + 0.5) * CELL + 4.0, 1),
            )
            .attr("text-anchor", "end")
            .attr("fill", "#666")
            .content(format_args!("heading {}°", 45 * h));
        }
    }
    for (s, ch) in choices.iter().enumerate() {
        let (r, c) = (s / cols, s % cols);
        let centre = (x0 + (c as f64 + 0.5) * CELL, gy + (r as f64 + 0.5) * CELL);
        cell(svg, policy, *ch, s, centre, p);
    }
    for c in 0..cols {
        let angle = state_angles(policy.encoding, states, c)
            .1
            .to_degrees()
            .rem_euclid(360.0);
        svg.text(
            fixed(x0 + (c as f64 + 0.5) * CELL, 1),
            fixed(gy + rows as f64 * CELL + 12.0, 1),
        )
        .attr("text-anchor", "middle")
        .attr("fill", "#666")
        .attr("font-size", 9)
        .content(format_args!("{angle:.0}°"));
    }
    svg.text(
        fixed(x0 + cols as f64 * CELL / 2.0, 1),
        fixed(gy + rows as f64 * CELL + 25.0, 1),
    )
    .attr("text-anchor", "middle")
    .attr("fill", "#666")
    .attr("font-size", 10)
    .content("direction to the sub-goal");
    svg.close("g");
}

fn cell(
    svg: &mut Svg,
    policy: &Policy,
    ch: Choice,
    s: usize,
    (cx, cy): (f64, f64),
    p: &PanelCtx<'_>,
) {
    let (heading, goal) = state_angles(policy.encoding, policy.q.shape().states, s);
    let r = CELL * 0.46;
    let e = svg.el("g").attr(
        "class",
        if ch.visited {
            "state"
        } else {
            "state unvisited"
        },
    );
    let e = if ch.visited {
        e
    } else {
        e.attr("opacity", 0.25)
    };
    e.open();
    if ch.visited {
        let rel = policy.actions.relative_angle(ch.best);
        let (_, dist) = policy.actions.decompose(ch.best);
        svg.el("title").content(format_args!(
            "state {s}: best action {} ({:.0}° left of the heading, {} cm), {} = {}, margin {}",
            ch.best,
            brids_geom::wrap_angle(rel).to_degrees(),
            decimal(dist, 1),
            policy.values.symbol(),
            decimal(ch.q, 3),
            decimal(ch.margin, 3)
        ));
    }
    svg.el("circle")
        .attr("cx", fixed(cx, 1))
        .attr("cy", fixed(cy, 1))
        .attr("r", fixed(r, 1))
        .attr("fill", "#f7f7f7")
        .attr("stroke", "#ddd")
        .end();
    svg.el("circle")
        .attr("cx", fixed(cx + r * goal.cos(), 1))
        .attr("cy", fixed(cy - r * goal.sin(), 1))
        .attr("r", 2.5)
        .attr("fill", GOAL_COLOUR)
        .end();
    svg.el("use")
        .attr("href", format_args!("#{}", p.glyph))
        .attr(
            "transform",
            format_args!(
                "translate({} {}) rotate({})",
                fixed(cx, 1),
                fixed(cy, 1),
                fixed(-heading.to_degrees(), 0)
            ),
        )
        .end();
    if ch.visited {
        let rel = policy.actions.relative_angle(ch.best);
        let f = if p.max_margin > 0.0 {
            ch.margin / p.max_margin
        } else {
            0.0
        };
        let len = r * (0.55 + 0.45 * f);
        let a = heading + rel;
        draw::arrow(svg, (cx, cy), (cx + len * a.cos(), cy - len * a.sin()), 5.0)
            .attr("class", "best")
            .attr("stroke", BEARING_COLOURS[bearing_class(rel)])
            .attr("stroke-width", 2.2)
            .attr("fill", "none")
            .end();
    }
    svg.close("g");
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn choice_margin_and_visits() {
        // Best 0.5 at action 2, second 0.2: margin 0.3.
        let c = choice(&[0.1, 0.2, 0.5, -1.0]);
        assert_eq!((c.best, c.visited), (2, true));
        assert!((c.margin - 0.3).abs() < 1e-12 && c.q == 0.5);
        // A tie keeps the first and has no margin.
        let c = choice(&[0.4, 0.4]);
        assert_eq!((c.best, c.margin), (0, 0.0));
        // All zero: never visited.
        assert!(!choice(&[0.0, 0.0, 0.0]).visited);
        // One action: no second best, no margin.
        assert_eq!(choice(&[0.7]).margin, 0.0);
    }

    #[test]
    fn state_angles_and_bearings() {
        // Paper state 8·2 + 5 = 21: heading 90°, goal 225°.
        let (h, g) = state_angles(StateEncoding::Paper, 64, 21);
        assert!((h.to_degrees() - 90.0).abs() < 1e-9 && (g.to_degrees() - 225.0).abs() < 1e-9);
        // Relative state 2: heading up, goal 90° + 2·45° = 180°.
        let (h, g) = state_angles(StateEncoding::Relative, 8, 2);
        assert!((h.to_degrees() - 90.0).abs() < 1e-9 && (g.to_degrees() - 180.0).abs() < 1e-9);
        // A bandit's 16 sectors: state 3 is 90° + 3·22.5° = 157.5°.
        let (_, g) = state_angles(StateEncoding::Relative, 16, 3);
        assert!((g.to_degrees() - 157.5).abs() < 1e-9);
        let b = |d: f64| bearing_class(d.to_radians());
        assert_eq!(
            (b(0.0), b(45.0), b(-90.0), b(180.0), b(315.0)),
            (0, 1, 2, 3, 1)
        );
    }
}
