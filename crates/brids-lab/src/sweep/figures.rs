//! The merged sweep's figures: for each numeric swept path, the first comparison's
//! difference (or, without comparisons, each experiment's success rate) against it with
//! its 95 % band, one line per combination of the other paths' values.

use super::merge::{ConfigResult, SweepResult};
use crate::plot::{Axis, PALETTE, Panel, Series, render_panels};
use std::collections::BTreeMap;

/// The value shown for a configuration, with its interval, and what it is called.
fn shown(c: &ConfigResult) -> Option<(f64, f64, f64, String)> {
    if let Some(cmp) = c.comparisons.first() {
        let t = cmp.paired.as_ref().unwrap_or(&cmp.test);
        return Some((
            t.difference,
            t.ci_low,
            t.ci_high,
            format!("{} − {} (success rate)", cmp.b, cmp.a),
        ));
    }
    let e = c.experiments.first()?;
    Some((
        e.success_rate,
        e.reported_interval().0.low,
        e.reported_interval().0.high,
        format!("{} success rate", e.meta.id),
    ))
}

/// One panel per numeric swept path (none when no path is numeric).
pub fn panels(res: &SweepResult) -> Vec<Panel> {
    let mut out = Vec::new();
    for p in &res.parameters {
        let numeric = |c: &ConfigResult| c.values.get(p)?.parse::<f64>().ok();
        if res.configurations.iter().any(|c| numeric(c).is_none()) {
            continue;
        }
        // Lines keyed by the other paths' values.
        let mut lines: BTreeMap<String, Vec<(f64, f64, f64, f64)>> = BTreeMap::new();
        let mut label = String::new();
        for c in &res.configurations {
            let (Some(x), Some((y, lo, hi, l))) = (numeric(c), shown(c)) else {
                continue;
            };
            label = l;
            let key: Vec<String> = c
                .values
                .iter()
                .filter(|(k, _)| *k != p && res.parameters.contains(k))
                .map(|(k, v)| format!("{k}={v}"))
                .collect();
            lines.entry(key.join(" ")).or_default().push((x, y, lo, hi));
        }
        let joined = lines.len() <= PALETTE.len();
        let series: Vec<Series> = lines
            .into_iter()
            .enumerate()
            .map(|(i, (name, mut pts))| {
                pts.sort_by(|a, b| a.0.total_cmp(&b.0));
                let mut s = Series::line(
                    if name.is_empty() { "all".into() } else { name },
                    PALETTE[i % PALETTE.len()],
                    pts.iter().map(|q| (q.0, q.1)).collect(),
                );
                s.line = joined;
                s.marks = Some(vec![crate::plot::Mark::Dot; pts.len()]);
                s.band = joined.then(|| pts.iter().map(|q| (q.0, q.2, q.3)).collect());
                s
            })
            .collect();
        let xs = series.iter().flat_map(|s| s.points.iter().map(|q| q.0));
        let (xmin, xmax) = xs.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| {
            (a.min(x), b.max(x))
        });
        let ys = series
            .iter()
            .flat_map(|s| s.band.iter().flatten().flat_map(|b| [b.1, b.2]))
            .chain(series.iter().flat_map(|s| s.points.iter().map(|q| q.1)));
        let (ymin, ymax) = ys.fold((0.0f64, 0.0f64), |(a, b), y| (a.min(y), b.max(y)));
        out.push(Panel {
            title: format!("{label} against {p}"),
            x: Axis::new(xmin, xmax, p.clone()),
            y: Axis::new(ymin, ymax.max(ymin + 0.01), label),
            series,
        });
    }
    out
}

/// `sweep.svg`, or `None` when no swept path is numeric.
pub fn svg(res: &SweepResult) -> Option<String> {
    let p = panels(res);
    (!p.is_empty()).then(|| render_panels(&p))
}

/// A value as the tables print it: a difference in percentage points, a rate in %.
fn as_table(v: f64, difference: bool) -> String {
    if difference {
        format!("{:+.1} pp", 100.0 * v)
    } else {
        format!("{:.1} %", 100.0 * v)
    }
}

/// `sweep-heatmap.svg` for a sweep over exactly two paths: the shown value (as in
/// [`panels`]) of each cell, in pp (differences) or % (rates) as the tables print them,
/// blue above zero and orange below, stronger further from it, with the colour scale.
pub fn heatmap(res: &SweepResult) -> Option<String> {
    use crate::plot::{Svg, fixed};
    let [px, py] = &res.parameters[..] else {
        return None;
    };
    let axis_values = |p: &str| {
        let mut v: Vec<String> = Vec::new();
        for c in &res.configurations {
            let x = c.values.get(p)?;
            if !v.contains(x) {
                v.push(x.clone());
            }
        }
        Some(v)
    };
    let (xs, ys) = (axis_values(px)?, axis_values(py)?);
    let cells: Vec<(usize, usize, f64)> = res
        .configurations
        .iter()
        .filter_map(|c| {
            let i = xs.iter().position(|x| *x == c.values[px])?;
            let j = ys.iter().position(|y| *y == c.values[py])?;
            Some((i, j, shown(c)?.0))
        })
        .collect();
    let label = res.configurations.first().and_then(shown)?.3;
    let difference = !res.configurations.first()?.comparisons.is_empty();
    let scale = cells.iter().map(|c| c.2.abs()).fold(1e-9, f64::max);
    let (cw, ch, left, top) = (90.0, 40.0, 120.0, 50.0);
    let title = format!("{label}: {px} across, {py} down");
    let legend_x = left + cw * xs.len() as f64 + 30.0;
    // About 7 px per character of 12 px text.
    let w = (legend_x + 110.0).max(20.0 + 7.0 * title.chars().count() as f64);
    let h = top + ch * ys.len() as f64 + 40.0;
    let mut svg = Svg::new(w, h, 12);
    svg.rect(0, 0, w, h).attr("fill", "white").end();
    svg.text(10, 25).attr("font-weight", "bold").content(title);
    for &(i, j, v) in &cells {
        let (x, y) = (left + cw * i as f64, top + ch * j as f64);
        let colour = if v >= 0.0 { "#0072B2" } else { "#D55E00" };
        svg.rect(fixed(x, 1), fixed(y, 1), cw, ch)
            .attr("fill", colour)
            .attr("fill-opacity", fixed(0.1 + 0.8 * v.abs() / scale, 3))
            .attr("stroke", "white")
            .end();
        svg.text(fixed(x + cw / 2.0, 1), fixed(y + ch / 2.0 + 4.0, 1))
            .attr("text-anchor", "middle")
            .content(as_table(v, difference));
    }
    colour_scale(
        &mut svg,
        legend_x,
        top,
        ch * ys.len() as f64,
        scale,
        difference,
    );
    for (i, x) in xs.iter().enumerate() {
        let cx = left + cw * (i as f64 + 0.5);
        let ty = top + ch * ys.len() as f64 + 18.0;
        svg.text(fixed(cx, 1), fixed(ty, 1))
            .attr("text-anchor", "middle")
            .content(x);
    }
    for (j, y) in ys.iter().enumerate() {
        let cy = top + ch * (j as f64 + 0.5) + 4.0;
        svg.text(left - 8.0, fixed(cy, 1))
            .attr("text-anchor", "end")
            .content(y);
    }
    Some(svg.finish())
}

/// The heat map's colour scale: a column from +`scale` (top) through 0 to −`scale`
/// (bottom; rates: from `scale` down to 0), `height` px tall at (`x`, `top`), labelled at
/// both ends and at zero.
fn colour_scale(
    svg: &mut crate::plot::Svg,
    x: f64,
    top: f64,
    height: f64,
    scale: f64,
    difference: bool,
) {
    use crate::plot::fixed;
    const STEPS: usize = 11;
    let step_h = height / STEPS as f64;
    let low = if difference { -scale } else { 0.0 };
    for k in 0..STEPS {
        // k = 0 is `scale`, the last `low`.
        let v = scale - (scale - low) * k as f64 / (STEPS - 1) as f64;
        let colour = if v >= 0.0 { "#0072B2" } else { "#D55E00" };
        svg.rect(
            fixed(x, 1),
            fixed(top + step_h * k as f64, 1),
            20.0,
            fixed(step_h, 2),
        )
        .attr("fill", colour)
        .attr("fill-opacity", fixed(0.1 + 0.8 * v.abs() / scale, 3))
        .end();
    }
    let mut labels = vec![(scale, top + 8.0), (low, top + height)];
    if difference {
        labels.push((0.0, top + height / 2.0 + 4.0));
    }
    for (v, y) in labels {
        svg.text(fixed(x + 26.0, 1), fixed(y, 1))
            .content(as_table(v, difference));
    }
}
