//! The replay (`brids replay ... --html`): one self-contained HTML file that plays an
//! episode. The arena is drawn here as inline SVG; the frames travel as compact columns
//! (below) in a JSON block; a small inline script (`replay.js`) decodes them and moves
//! the beetle, the robots and their odor plumes. Nothing is fetched.
//!
//! # The frame columns
//!
//! Each column is a list of integers — time in ms, positions in mm, headings in whole
//! degrees, fear and adaptation in hundredths, codes for the phase, behaviour and pump —
//! written as the differences between consecutive values (headings wrapped to
//! [−180, 180)), comma-separated, with a run of n equal differences d written `d*n`.
//! [`decode_column`] reads one back.

use super::draw::{self, Detail, Map, robot_colour};
use super::{EpisodeView, IterationRecord, iteration_spans};
use crate::plot::{Svg, escape};
use brids_sim::Trajectory;
use serde_json::{Value, json};
use std::fmt::Write as _;

const STYLE: &str = include_str!("assets/replay.css");
const SCRIPT: &str = include_str!("assets/replay.js");
/// Width of the arena drawing, px.
const STAGE_W: f64 = 720.0;
/// Height of the arena drawing, px.
const STAGE_H: f64 = 540.0;

/// How a column is quantised.
#[derive(Debug, Clone, Copy)]
enum Unit {
    /// × `per_unit`, rounded.
    Scale(f64),
    /// Degrees from radians, rounded, differences wrapped.
    Degrees,
}

fn quantise(v: f64, unit: Unit) -> i64 {
    match unit {
        Unit::Scale(k) => (v * k).round() as i64,
        Unit::Degrees => v.to_degrees().round() as i64,
    }
}

/// Encodes `values` (already quantised) as run-length coded differences; `wrap`
/// wraps differences to [−180, 180).
pub fn encode_column(values: &[i64], wrap: bool) -> String {
    let mut out = String::new();
    let mut prev = 0i64;
    let mut run: Option<(i64, usize)> = None;
    let flush = |out: &mut String, (d, n): (i64, usize)| {
        if !out.is_empty() {
            out.push(',');
        }
        if n == 1 {
            let _ = write!(out, "{d}");
        } else {
            let _ = write!(out, "{d}*{n}");
        }
    };
    for &v in values {
        let mut d = v - prev;
        if wrap {
            d = (d + 180).rem_euclid(360) - 180;
        }
        prev += d;
        run = match run {
            Some((rd, n)) if rd == d => Some((rd, n + 1)),
            Some(r) => {
                flush(&mut out, r);
                Some((d, 1))
            }
            None => Some((d, 1)),
        };
    }
    if let Some(r) = run {
        flush(&mut out, r);
    }
    out
}

/// Decodes a column written by [`encode_column`] (headings come back unwrapped: equal
/// to the original modulo 360).
pub fn decode_column(text: &str) -> Result<Vec<i64>, String> {
    let mut out = Vec::new();
    let mut v = 0i64;
    if text.is_empty() {
        return Ok(out);
    }
    for tok in text.split(',') {
        let (d, n) = match tok.split_once('*') {
            Some((d, n)) => (d, n.parse::<usize>().map_err(|e| format!("`{tok}`: {e}"))?),
            None => (tok, 1),
        };
        let d: i64 = d.parse().map_err(|e| format!("`{tok}`: {e}"))?;
        for _ in 0..n {
            v += d;
            out.push(v);
        }
    }
    Ok(out)
}

/// The column names and their values for `traj`, in the order the script reads them:
/// `t it ph`, per robot `rK_x rK_y rK_h rK_p`, per beetle `bI_x bI_y bI_h bI_s bI_f bI_a`.
pub fn frame_columns(traj: &Trajectory) -> Vec<(String, String)> {
    let col = |name: String, unit: Unit, get: &dyn Fn(&brids_sim::trajectory::Frame) -> f64| {
        let values: Vec<i64> = traj.frames.iter().map(|f| quantise(get(f), unit)).collect();
        (name, encode_column(&values, matches!(unit, Unit::Degrees)))
    };
    let ms = Unit::Scale(1000.0);
    let mm = Unit::Scale(10.0);
    let one = Unit::Scale(1.0);
    let hundredths = Unit::Scale(100.0);
    let mut cols = vec![
        col("t".into(), ms, &|f| f.time_s),
        col("it".into(), one, &|f| f.iteration as f64),
        col("ph".into(), one, &|f| f.phase as u8 as f64),
    ];
    for k in 0..traj.n_robots {
        cols.push(col(format!("r{k}_x"), mm, &|f| f.robots[k].pose.pos.x));
        cols.push(col(format!("r{k}_y"), mm, &|f| f.robots[k].pose.pos.y));
        cols.push(col(format!("r{k}_h"), Unit::Degrees, &|f| {
            f.robots[k].pose.heading_rad
        }));
        cols.push(col(format!("r{k}_p"), one, &|f| {
            f.robots[k].pump_on as u8 as f64
        }));
    }
    for i in 0..traj.n_beetles {
        cols.push(col(format!("b{i}_x"), mm, &|f| f.beetles[i].pose.pos.x));
        cols.push(col(format!("b{i}_y"), mm, &|f| f.beetles[i].pose.pos.y));
        cols.push(col(format!("b{i}_h"), Unit::Degrees, &|f| {
            f.beetles[i].pose.heading_rad
        }));
        cols.push(col(format!("b{i}_s"), one, &|f| {
            f.beetles[i].behaviour.code() as f64
        }));
        cols.push(col(format!("b{i}_f"), hundredths, &|f| f.beetles[i].fear));
        cols.push(col(format!("b{i}_a"), hundredths, &|f| {
            f.beetles[i].adaptation
        }));
    }
    cols
}

/// `v` rounded to `decimals` decimals, for JSON.
fn r(v: f64, decimals: i32) -> f64 {
    let k = 10f64.powi(decimals);
    (v * k).round() / k
}

fn iteration_json(it: &IterationRecord) -> Value {
    let robots: Vec<Value> = it
        .robots
        .iter()
        .map(|b| {
            json!({
                "a": b.action,
                "x": r(b.point.x, 1),
                "y": r(b.point.y, 1),
                "c": b.clamped as u8,
                "ar": b.arrived as u8,
                "rw": b.reward.map(|v| r(v, 3)),
                "e": b.e_cm.map(|v| r(v, 2)),
            })
        })
        .collect();
    json!({
        "s": r(it.start_s, 3),
        "tr": r(it.travel_s, 3),
        "sp": r(it.spray_s, 3),
        "f": it.field,
        "bx": r(it.beetle.pos.x, 1),
        "by": r(it.beetle.pos.y, 1),
        "gx": r(it.subgoal.x, 1),
        "gy": r(it.subgoal.y, 1),
        "st": it.state,
        "al": it.alpha.map(|v| r(v, 4)),
        "ep": it.epsilon.map(|v| r(v, 4)),
        "d": it.d_cm.map(|v| r(v, 2)),
        "sh": it.shocks,
        "end": it.end.map(|e| e.name()),
        "r": robots,
    })
}

/// The data block of the replay of `view` drawn through `map`.
fn data_json(view: &EpisodeView, map: &Map) -> String {
    let cols: serde_json::Map<String, Value> = frame_columns(&view.trajectory)
        .into_iter()
        .map(|(k, v)| (k, Value::String(v)))
        .collect();
    let starts: Vec<usize> = iteration_spans(&view.trajectory)
        .iter()
        .map(|s| s.0)
        .collect();
    let data = json!({
        "format": "brids-replay",
        "version": 1,
        "title": view.title,
        "outcome": view.outcome(),
        "derived": view.derived,
        "frames": view.trajectory.frames.len(),
        "robots": view.trajectory.n_robots,
        "beetles": view.trajectory.n_beetles,
        "map": {"x0": map.x0, "y0": map.y0, "scale": map.scale, "h": map.height_cm},
        "fields": view.arena.areas().iter().map(|a| a.name.clone()).collect::<Vec<_>>(),
        "actions": view.actions.as_ref().map(|a| json!({
            "dirs": a.directions(), "dists": a.distances_cm()
        })),
        "encoding": view.encoding.map(|e| e.name()),
        "colours": (0..view.trajectory.n_robots).map(robot_colour).collect::<Vec<_>>(),
        "starts": starts,
        "iters": view.iterations.iter().map(iteration_json).collect::<Vec<_>>(),
        "cols": cols,
    });
    // `<` only occurs inside strings; escaped, no `</script>` can end the block early.
    data.to_string().replace('<', "\\u003c")
}

/// The arena with the empty groups the script fills.
fn stage_svg(view: &EpisodeView, map: &Map) -> String {
    let w = STAGE_W;
    let h = (view.arena.height_cm() * map.scale).round();
    let mut svg = Svg::new(w, h, 12);
    draw::arena(&mut svg, map, &view.arena, Detail::Full);
    for id in ["trail", "points"] {
        svg.el("g").attr("id", id).open();
        svg.close("g");
    }
    for k in 0..view.trajectory.n_robots {
        svg.el("g")
            .attr("id", format_args!("plume{k}"))
            .attr("visibility", "hidden")
            .open();
        draw::plume_shape(&mut svg, map.scale, robot_colour(k), "").end();
        svg.close("g");
    }
    for k in 0..view.trajectory.n_robots {
        svg.el("g").attr("id", format_args!("robot{k}")).open();
        draw::robot_shape(&mut svg, 3.7 * map.scale, robot_colour(k), "");
        svg.close("g");
    }
    for i in 0..view.trajectory.n_beetles {
        svg.el("g").attr("id", format_args!("beetle{i}")).open();
        let fill = if i == 0 { "#222" } else { "#999" };
        draw::beetle_shape(&mut svg, 5.0, map.scale, fill, "");
        svg.close("g");
    }
    svg.finish()
}

/// The whole HTML document replaying `view`.
pub fn replay_html(view: &EpisodeView) -> String {
    let map = Map::fit(&view.arena, 0.0, 0.0, STAGE_W, STAGE_H);
    let title = escape(&view.title);
    let mut legend = String::new();
    for k in 0..view.trajectory.n_robots {
        let _ = write!(
            legend,
            "<span><i style=\"background:{}\"></i>robot {k}</span>",
            robot_colour(k)
        );
    }
    format!(
        r#"<!DOCTYPE html>
<html lang="en">
<head>
<meta charset="utf-8">
<meta name="viewport" content="width=device-width, initial-scale=1">
<title>brids replay: {title}</title>
<style>{STYLE}</style>
</head>
<body>
<header><h1>{title}</h1><p id="outcome">{outcome}</p></header>
<main>
<div id="stage">{svg}<p class="legend">{legend}<span><i class="beetle"></i>beetle</span><span><i class="trail"></i>its path</span><span><i class="plume"></i>odor plume</span><span><i class="point"></i>point chosen this iteration</span><span><i class="goal"></i>current sub-goal</span></p></div>
<aside id="info" aria-live="polite"></aside>
</main>
<div id="controls">
<button id="play" title="play / pause (space)">▶ play</button>
<button id="prev-it" title="previous iteration ([ or PageUp)">« iteration</button>
<button id="prev" title="previous step (←)">◀ step</button>
<button id="next" title="next step (→)">step ▶</button>
<button id="next-it" title="next iteration (] or PageDown)">iteration »</button>
<label>speed <select id="speed" title="speed (+ / −)">{speeds}</select></label>
<input id="scrub" type="range" min="0" max="{last}" value="0" step="1" aria-label="time">
<span id="clock"></span>
</div>
<p id="keys">Keys: space play/pause · ← → one step · [ ] or PageUp/PageDown one iteration · + − speed · Home End first/last step. A link ending in <code>#t=SECONDS</code> opens at that time, <code>#play</code> plays at once.</p>
<p id="errors" role="alert"></p>
<output id="status" data-ready="0"></output>
<script type="application/json" id="data">{data}</script>
<script>{SCRIPT}</script>
</body>
</html>
"#,
        outcome = escape(&view.outcome()),
        svg = stage_svg(view, &map),
        speeds = [1, 2, 5, 10, 20, 50]
            .iter()
            .map(|s| format!(
                "<option value=\"{s}\"{}>{s}×</option>",
                if *s == 5 { " selected" } else { "" }
            ))
            .collect::<String>(),
        last = view.trajectory.frames.len().saturating_sub(1),
        data = data_json(view, &map),
    )
}

/// A quantised frame as the replay holds it: time in ms, positions in mm, headings in
/// degrees modulo 360 (in [0, 360)), as [`frame_columns`] writes them.
pub fn quantised_pose(x_cm: f64, y_cm: f64, heading_rad: f64) -> (i64, i64, i64) {
    (
        quantise(x_cm, Unit::Scale(10.0)),
        quantise(y_cm, Unit::Scale(10.0)),
        quantise(heading_rad, Unit::Degrees).rem_euclid(360),
    )
}

/// The data block of a replay document (for checks and tools): the JSON between
/// `<script type="application/json" id="data">` and `</script>`.
pub fn data_block(html: &str) -> Option<Value> {
    let open = r#"<script type="application/json" id="data">"#;
    let start = html.find(open)? + open.len();
    let end = start + html[start..].find("</script>")?;
    serde_json::from_str(&html[start..end]).ok()
}

/// Arena-scale lengths in the replay, px per cm (for checks).
pub fn stage_scale(view: &EpisodeView) -> f64 {
    Map::fit(&view.arena, 0.0, 0.0, STAGE_W, STAGE_H).scale
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn columns_are_run_length_coded_differences() {
        // 0, 125, 250, 375 ms: differences 0, 125, 125, 125.
        assert_eq!(encode_column(&[0, 125, 250, 375], false), "0,125*3");
        assert_eq!(decode_column("0,125*3").unwrap(), vec![0, 125, 250, 375]);
        // Headings 170, −170 (= 190), 175: differences 170, +20 (not −340), −15.
        let e = encode_column(&[170, -170, 175], true);
        assert_eq!(e, "170,20,-15");
        let d = decode_column(&e).unwrap();
        assert_eq!(d, vec![170, 190, 175]);
        assert_eq!(
            d.iter().map(|v| v.rem_euclid(360)).collect::<Vec<_>>(),
            vec![170, 190, 175]
        );
        assert_eq!(encode_column(&[], false), "");
        assert!(decode_column("").unwrap().is_empty());
        assert!(decode_column("1,x*2").is_err());
        // −180 stays −180 (the wrap is to [−180, 180)).
        assert_eq!(encode_column(&[0, 180], true), "0,-180");
    }
}
