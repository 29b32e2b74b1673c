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
        e.success_ci_low,
        e.success_ci_high,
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
