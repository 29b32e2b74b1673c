//! One episode as a picture (`brids episode ... --svg`): the arena to scale, the
//! beetle's path coloured by time with its heading at each iteration start, each
//! iteration's action points and the robots' travel, the reward each iteration earned,
//! how the episode ended, and a strip of small frames as the paper's Figs. 13 and 14.

use super::draw::{self, Detail, Map, ROBOT_COLOURS, robot_colour, time_colour};
use super::{EpisodeView, IterationRecord, iteration_spans};
use crate::plot::{Svg, decimal, fixed};
use brids_env::EndReason;
use brids_geom::Vec2;
use brids_sim::trajectory::{Frame, TrajPhase};

const W: f64 = 960.0;
const MARGIN: f64 = 16.0;
const MAIN_W: f64 = 720.0;
const MAIN_H: f64 = 540.0;
const TOP: f64 = 60.0;
const LEGEND_X: f64 = MARGIN + MAIN_W + 20.0;
const CHART_H: f64 = 150.0;
const FRAME_COLS: usize = 4;
const FRAME_GAP: f64 = 12.0;
const FRAME_LABEL_H: f64 = 18.0;

/// The iterations shown in a strip of `n` frames: evenly spread from the first to the
/// last, without repeats.
pub fn frame_iterations(iterations: usize, n: usize) -> Vec<usize> {
    if iterations == 0 || n == 0 {
        return Vec::new();
    }
    if n == 1 || iterations == 1 {
        return vec![iterations - 1];
    }
    // More frames than iterations would repeat some: the same picks, in bounded memory.
    let n = n.min(iterations);
    let mut out: Vec<usize> = (0..n)
        .map(|j| ((j * (iterations - 1)) as f64 / (n - 1) as f64).round() as usize)
        .collect();
    out.dedup();
    out
}

/// The SVG picture of `view`, with a strip of `frames` small frames below (0: none).
pub fn episode_svg(view: &EpisodeView, frames: usize) -> String {
    let map = Map::fit(&view.arena, MARGIN, TOP, MAIN_W, MAIN_H);
    let arena_h = view.arena.height_cm() * map.scale;
    let chart_top = TOP + arena_h + 36.0;
    let picks = frame_iterations(view.iterations.len(), frames);
    let frame_w = (W - 2.0 * MARGIN - FRAME_GAP * (FRAME_COLS - 1) as f64) / FRAME_COLS as f64;
    let frame_map = Map::fit(&view.arena, 0.0, 0.0, frame_w, frame_w);
    let frame_h = view.arena.height_cm() * frame_map.scale + FRAME_LABEL_H;
    let strip_top = chart_top + CHART_H + 30.0;
    let rows = picks.len().div_ceil(FRAME_COLS);
    let height = if rows == 0 {
        chart_top + CHART_H + 10.0
    } else {
        strip_top + 24.0 + rows as f64 * (frame_h + FRAME_GAP)
    };
    let mut svg = Svg::new(W, height.round(), 12);
    svg.rect(0, 0, W, height.round())
        .attr("fill", "white")
        .end();
    svg.text(MARGIN, 24)
        .attr("font-size", 16)
        .attr("font-weight", "bold")
        .content(&view.title);
    svg.text(MARGIN, 44)
        .attr("font-size", 13)
        .attr("class", "outcome")
        .content(view.outcome());
    draw::arena(&mut svg, &map, &view.arena, Detail::Full);
    let spans = iteration_spans(&view.trajectory);
    travel_and_points(&mut svg, &map, view, &spans);
    beetle_path(&mut svg, &map, view, &spans, None);
    headings(&mut svg, &map, view);
    finals(&mut svg, &map, view);
    legend(&mut svg, view);
    reward_chart(&mut svg, view, chart_top, MARGIN + 40.0, MARGIN + MAIN_W);
    if !picks.is_empty() {
        svg.text(MARGIN, fixed(strip_top + 12.0, 1))
            .attr("font-size", 14)
            .attr("font-weight", "bold")
            .content("Frames: the last spraying step of each iteration shown (as the paper's Figs. 13 and 14)");
        for (j, &k) in picks.iter().enumerate() {
            let x = MARGIN + (j % FRAME_COLS) as f64 * (frame_w + FRAME_GAP);
            let y = strip_top + 24.0 + (j / FRAME_COLS) as f64 * (frame_h + FRAME_GAP);
            let m = Map {
                x0: x,
                y0: y + FRAME_LABEL_H,
                ..frame_map
            };
            frame(&mut svg, &m, view, &spans, k);
        }
    }
    svg.finish()
}

/// The robots' travel (thin) and the point each robot chose (a dot, hollow where the
/// action was infeasible and replaced).
fn travel_and_points(svg: &mut Svg, map: &Map, view: &EpisodeView, spans: &[(usize, usize)]) {
    let frames = &view.trajectory.frames;
    svg.el("g").attr("class", "travel").open();
    for &(s, e) in spans {
        let end = (s + 1..e)
            .take_while(|&i| frames[i].phase == TrajPhase::Travel)
            .last()
            .unwrap_or(s);
        for k in 0..view.trajectory.n_robots {
            let pts: Vec<Vec2> = frames[s..=end]
                .iter()
                .map(|f| f.robots[k].pose.pos)
                .collect();
            if pts.len() > 1 {
                draw::polyline(svg, map, &dedup(pts))
                    .attr("stroke", robot_colour(k))
                    .attr("stroke-opacity", 0.35)
                    .attr("stroke-width", 1.2)
                    .end();
            }
        }
    }
    svg.close("g");
    svg.el("g").attr("class", "points").open();
    for it in &view.iterations {
        for (k, r) in it.robots.iter().enumerate() {
            let c = robot_colour(k);
            svg.el("circle")
                .attr("class", "point")
                .attr("cx", map.x(r.point.x))
                .attr("cy", map.y(r.point.y))
                .attr("r", 3.5)
                .attr("fill", if r.clamped { "white" } else { c })
                .attr("stroke", if r.clamped { c } else { "white" })
                .attr("stroke-width", 1.2)
                .end();
        }
    }
    svg.close("g");
}

/// Consecutive repeats removed (the beetle moves only at its own steps).
fn dedup(mut pts: Vec<Vec2>) -> Vec<Vec2> {
    pts.dedup_by(|a, b| (a.x - b.x).abs() < 0.05 && (a.y - b.y).abs() < 0.05);
    pts
}

/// The beetle's path, one polyline per iteration coloured by its start time; up to frame
/// `until` (inclusive) when given.
fn beetle_path(
    svg: &mut Svg,
    map: &Map,
    view: &EpisodeView,
    spans: &[(usize, usize)],
    until: Option<usize>,
) {
    let frames = &view.trajectory.frames;
    let total = view.duration_s().max(1e-9);
    let width = if until.is_some() { 1.5 } else { 2.2 };
    svg.el("g").attr("class", "beetle-path").open();
    for &(s, e) in spans {
        let e = until.map_or(e, |u| e.min(u));
        if e <= s {
            continue;
        }
        let pts = dedup(
            frames[s..=e]
                .iter()
                .map(|f| f.beetles[0].pose.pos)
                .collect(),
        );
        if pts.len() < 2 {
            continue; // the beetle did not move in this iteration
        }
        draw::polyline(svg, map, &pts)
            .attr("stroke", time_colour(frames[s].time_s / total))
            .attr("stroke-width", width)
            .attr("stroke-linejoin", "round")
            .end();
    }
    svg.close("g");
}

/// The beetle's heading at each iteration start: an arrow 6 cm long, numbered (every
/// iteration up to 25, else every fifth).
fn headings(svg: &mut Svg, map: &Map, view: &EpisodeView) {
    let total = view.duration_s().max(1e-9);
    let every = if view.iterations.len() <= 25 { 1 } else { 5 };
    svg.el("g").attr("class", "headings").open();
    for it in &view.iterations {
        let p = it.beetle.pos;
        let q = p + it.beetle.forward() * 6.0;
        let c = time_colour(it.start_s / total);
        draw::arrow(
            svg,
            (map.x(p.x).0, map.y(p.y).0),
            (map.x(q.x).0, map.y(q.y).0),
            6.0,
        )
        .attr("class", "heading")
        .attr("stroke", &c)
        .attr("stroke-width", 1.6)
        .attr("fill", "none")
        .end();
        if (it.iteration as usize + 1) % every == 0 || it.iteration == 0 {
            let back = p - it.beetle.forward() * 2.5;
            draw::label(svg, map.x(back.x), map.y(back.y))
                .attr("font-size", 9)
                .attr("text-anchor", "middle")
                .attr("fill", &c)
                .content(it.iteration + 1);
        }
    }
    svg.close("g");
}

/// The last poses, and a mark for how the episode ended at the beetle's last position.
fn finals(svg: &mut Svg, map: &Map, view: &EpisodeView) {
    let Some(last) = view.trajectory.frames.last() else {
        return;
    };
    for (k, r) in last.robots.iter().enumerate() {
        draw::robot(svg, map, &r.pose, robot_colour(k), Some(k));
    }
    let b = &last.beetles[0].pose;
    draw::beetle(svg, map, b, "#222");
    let (x, y) = (map.x(b.pos.x).0, map.y(b.pos.y).0);
    let (colour, text) = match view.end() {
        Some(EndReason::Success) => (draw::GOAL_COLOUR, "success".to_string()),
        Some(r) => (draw::ZONE_COLOUR, r.name().replace('_', " ")),
        None => ("#555", "end".to_string()),
    };
    svg.el("circle")
        .attr("class", "end")
        .attr("cx", fixed(x, 1))
        .attr("cy", fixed(y, 1))
        .attr("r", 16)
        .attr("fill", "none")
        .attr("stroke", colour)
        .attr("stroke-width", 2.5)
        .end();
    draw::label(svg, fixed(x, 1), fixed(y + 30.0, 1))
        .attr("text-anchor", "middle")
        .attr("font-weight", "bold")
        .attr("fill", colour)
        .content(text);
}

fn legend(svg: &mut Svg, view: &EpisodeView) {
    let x = LEGEND_X;
    let mut y = TOP + 10.0;
    svg.text(x, y)
        .attr("font-weight", "bold")
        .content("Beetle path, by time");
    y += 10.0;
    for i in 0..20 {
        svg.rect(fixed(x + i as f64 * 9.0, 1), fixed(y, 1), 9, 10)
            .attr("fill", time_colour(i as f64 / 19.0))
            .end();
    }
    svg.text(x, fixed(y + 24.0, 1)).content("0 s");
    svg.text(x + 180.0, fixed(y + 24.0, 1))
        .attr("text-anchor", "end")
        .content(format_args!("{:.0} s", view.duration_s()));
    y += 48.0;
    draw::arrow(svg, (x, y), (x + 24.0, y), 6.0)
        .attr("stroke", time_colour(0.5))
        .attr("stroke-width", 1.6)
        .attr("fill", "none")
        .end();
    svg.text(x + 32.0, fixed(y + 4.0, 1))
        .content("heading at an iteration's start");
    y += 16.0;
    svg.text(x + 32.0, fixed(y + 4.0, 1))
        .content("(number: the iteration)");
    y += 26.0;
    for k in 0..view.trajectory.n_robots {
        let c = robot_colour(k);
        svg.line(x, fixed(y, 1), x + 24.0, fixed(y, 1))
            .attr("stroke", c)
            .attr("stroke-opacity", 0.6)
            .attr("stroke-width", 1.5)
            .end();
        svg.el("circle")
            .attr("cx", x + 24.0)
            .attr("cy", fixed(y, 1))
            .attr("r", 3.5)
            .attr("fill", c)
            .end();
        svg.text(x + 32.0, fixed(y + 4.0, 1))
            .content(format_args!("robot {k}: travel, action point"));
        y += 20.0;
    }
    svg.el("circle")
        .attr("cx", x + 24.0)
        .attr("cy", fixed(y, 1))
        .attr("r", 3.5)
        .attr("fill", "white")
        .attr("stroke", ROBOT_COLOURS[0])
        .attr("stroke-width", 1.2)
        .end();
    svg.text(x + 32.0, fixed(y + 4.0, 1))
        .content("point replaced (infeasible)");
    legend_arena(svg, view, x, y + 26.0);
}

/// The legend's arena part, from `y` down: zones, goal, walls, start; and a note when
/// the iterations were estimated from a trace.
fn legend_arena(svg: &mut Svg, view: &EpisodeView, x: f64, mut y: f64) {
    let swatch = |svg: &mut Svg, y: f64, fill: &str, text: &str| {
        svg.rect(x, fixed(y - 6.0, 1), 24, 12)
            .attr("fill", fill)
            .attr("fill-opacity", 0.3)
            .attr("stroke", fill)
            .end();
        svg.text(x + 32.0, fixed(y + 4.0, 1)).content(text);
    };
    swatch(svg, y, draw::ZONE_COLOUR, "restricted zone");
    swatch(svg, y + 20.0, draw::GOAL_COLOUR, "goal; + sub-goals");
    y += 40.0;
    svg.line(x, fixed(y, 1), x + 24.0, fixed(y, 1))
        .attr("stroke", "#333")
        .attr("stroke-width", 4)
        .end();
    svg.text(x + 32.0, fixed(y + 4.0, 1)).content("wall");
    y += 20.0;
    svg.rect(x + 6.0, fixed(y - 6.0, 1), 12, 12)
        .attr("fill", "none")
        .attr("stroke", "#999")
        .attr("stroke-dasharray", "2 2")
        .end();
    svg.text(x + 32.0, fixed(y + 4.0, 1))
        .content("beetle start");
    if view.derived {
        y += 30.0;
        svg.text(x, fixed(y, 1))
            .attr("fill", "#a33")
            .content("From a trace alone: points are");
        svg.text(x, fixed(y + 15.0, 1))
            .attr("fill", "#a33")
            .content("where travel ended; no rewards.");
    }
}

/// The reward each robot earned per iteration, as bars over [−1, 1] (wider if needed).
fn reward_chart(svg: &mut Svg, view: &EpisodeView, top: f64, left: f64, right: f64) {
    let its = &view.iterations;
    svg.text(MARGIN, fixed(top - 10.0, 1))
        .attr("font-size", 14)
        .attr("font-weight", "bold")
        .content("Reward ρ of each robot, per iteration");
    let rewards: Vec<f64> = its
        .iter()
        .flat_map(|i| i.robots.iter().filter_map(|r| r.reward))
        .collect();
    let h = CHART_H - 24.0;
    svg.rect(
        fixed(left, 1),
        fixed(top, 1),
        fixed(right - left, 1),
        fixed(h, 1),
    )
    .attr("fill", "none")
    .attr("stroke", "#000")
    .end();
    if rewards.is_empty() {
        svg.text(fixed((left + right) / 2.0, 1), fixed(top + h / 2.0, 1))
            .attr("text-anchor", "middle")
            .attr("fill", "#555")
            .content(if view.derived {
                "no rewards: the trace alone does not hold them (give --iterations)"
            } else {
                "no rewards: a scripted actor does not learn"
            });
        return;
    }
    let lo = rewards.iter().copied().fold(-1.0, f64::min);
    let hi = rewards.iter().copied().fold(1.0, f64::max);
    let sy = |v: f64| top + h - (v - lo) / (hi - lo) * h;
    for t in [lo, 0.0, hi] {
        svg.line(
            fixed(left, 1),
            fixed(sy(t), 1),
            fixed(right, 1),
            fixed(sy(t), 1),
        )
        .attr("stroke", if t == 0.0 { "#888" } else { "#ddd" })
        .end();
        svg.text(fixed(left - 6.0, 1), fixed(sy(t) + 4.0, 1))
            .attr("text-anchor", "end")
            .content(decimal(t, 2));
    }
    reward_bars(svg, view, (left, right), sy);
    let slot = (right - left) / its.len().max(1) as f64;
    let every = if its.len() <= 30 { 5 } else { 10 };
    for i in (0..its.len()).filter(|i| (i + 1) % every == 0 || *i == 0) {
        svg.text(
            fixed(left + slot * (i as f64 + 0.5), 1),
            fixed(top + h + 14.0, 1),
        )
        .attr("text-anchor", "middle")
        .content(i + 1);
    }
    svg.text(fixed((left + right) / 2.0, 1), fixed(top + h + 28.0, 1))
        .attr("text-anchor", "middle")
        .attr("fill", "#555")
        .content("iteration");
}

/// One bar per robot and iteration, from 0 to its reward; `sy` maps a reward to y.
fn reward_bars(
    svg: &mut Svg,
    view: &EpisodeView,
    (left, right): (f64, f64),
    sy: impl Fn(f64) -> f64,
) {
    let its = &view.iterations;
    let slot = (right - left) / its.len().max(1) as f64;
    let bw = slot * 0.8 / view.trajectory.n_robots.max(1) as f64;
    svg.el("g").attr("class", "rewards").open();
    for (i, it) in its.iter().enumerate() {
        for (k, r) in it.robots.iter().enumerate() {
            let Some(v) = r.reward else { continue };
            let x = left + slot * (i as f64 + 0.1) + bw * k as f64;
            let (y0, y1) = (sy(v.max(0.0)), sy(v.min(0.0)));
            svg.rect(
                fixed(x, 1),
                fixed(y0, 1),
                fixed(bw, 1),
                fixed((y1 - y0).max(0.5), 1),
            )
            .attr("class", "reward")
            .attr("fill", robot_colour(k))
            .end();
        }
    }
    svg.close("g");
}

/// The frame of iteration `k` shown in the strip: its last spraying step, or its end.
fn shown_frame(frames: &[Frame], span: (usize, usize)) -> usize {
    (span.0..span.1)
        .rev()
        .find(|&i| frames[i].phase == TrajPhase::Spray)
        .unwrap_or(span.1)
}

/// One small frame: the path so far, that iteration's action points, the robots
/// (spraying) and the beetle.
fn frame(svg: &mut Svg, map: &Map, view: &EpisodeView, spans: &[(usize, usize)], k: usize) {
    let frames = &view.trajectory.frames;
    let at = shown_frame(frames, spans[k]);
    let f = &frames[at];
    svg.el("g").attr("class", "frame").open();
    let it: &IterationRecord = &view.iterations[k];
    let mut text = format!("iteration {} · {:.0} s", k + 1, f.time_s);
    if k + 1 == view.iterations.len() {
        if let Some(r) = view.end() {
            text.push_str(&format!(" · {}", r.name().replace('_', " ")));
        }
    }
    svg.text(map.x0, fixed(map.y0 - 5.0, 1)).content(text);
    draw::arena(svg, map, &view.arena, Detail::Plain);
    beetle_path(svg, map, view, &spans[..=k], Some(at));
    for (k, (r, rf)) in it.robots.iter().zip(&f.robots).enumerate() {
        let c = robot_colour(k);
        if rf.pump_on {
            draw::plume(svg, map, &rf.pose, c);
        }
        svg.el("circle")
            .attr("cx", map.x(r.point.x))
            .attr("cy", map.y(r.point.y))
            .attr("r", 2)
            .attr("fill", c)
            .end();
    }
    for (r, rf) in f.robots.iter().enumerate() {
        draw::robot(svg, map, &rf.pose, robot_colour(r), None);
    }
    draw::beetle(svg, map, &f.beetles[0].pose, "#222");
    svg.close("g");
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn frames_spread_evenly_over_the_iterations() {
        // 31 iterations, 4 frames: j·30/3 = 0, 10, 20, 30.
        assert_eq!(frame_iterations(31, 4), vec![0, 10, 20, 30]);
        // 10 iterations, 4 frames: j·9/3 = 0, 3, 6, 9.
        assert_eq!(frame_iterations(10, 4), vec![0, 3, 6, 9]);
        // More frames than iterations: each iteration once.
        assert_eq!(frame_iterations(3, 8), vec![0, 1, 2]);
        assert_eq!(frame_iterations(5, 1), vec![4]);
        assert!(frame_iterations(0, 3).is_empty());
        assert!(frame_iterations(7, 0).is_empty());
    }
}
