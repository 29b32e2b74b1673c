//! Plain SVG plots: line panels with bands and markers, and bar charts with intervals.
//!
//! Written by hand so that producing a figure needs no font file, no C library and no
//! plotting crate: the output is text, and text elements name only the generic
//! `sans-serif` family, which every SVG viewer resolves.

use std::fmt::Write as _;

/// Colours for series, chosen to stay distinguishable for common colour-vision deficiencies
/// (Okabe–Ito palette).
pub const PALETTE: [&str; 8] = [
    "#0072B2", "#D55E00", "#009E73", "#CC79A7", "#E69F00", "#56B4E9", "#F0E442", "#000000",
];

/// How a point of a series is marked.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Mark {
    /// Filled circle (success in the paper's figures).
    Dot,
    /// Diagonal cross (failure).
    Cross,
    /// Filled diamond (a reference value such as the paper's).
    Diamond,
}

/// One series of a line panel.
#[derive(Debug, Clone)]
pub struct Series {
    /// Legend text.
    pub name: String,
    /// Stroke colour (any SVG colour).
    pub color: String,
    /// Points (x, y), drawn joined in the given order when `line` is set.
    pub points: Vec<(f64, f64)>,
    /// Whether to join the points.
    pub line: bool,
    /// Dashed stroke (used for reference series such as the paper's).
    pub dashed: bool,
    /// Marker per point (same length as `points`), or none.
    pub marks: Option<Vec<Mark>>,
    /// Band (x, low, high) drawn as a translucent area under the line.
    pub band: Option<Vec<(f64, f64, f64)>>,
}

impl Series {
    /// A plain solid line.
    pub fn line(
        name: impl Into<String>,
        color: impl Into<String>,
        points: Vec<(f64, f64)>,
    ) -> Self {
        Series {
            name: name.into(),
            color: color.into(),
            points,
            line: true,
            dashed: false,
            marks: None,
            band: None,
        }
    }
}

/// An axis: range, label, ticks.
#[derive(Debug, Clone)]
pub struct Axis {
    /// Value at the start of the axis.
    pub min: f64,
    /// Value at the end of the axis.
    pub max: f64,
    /// Label text.
    pub label: String,
}

impl Axis {
    /// An axis over `[min, max]`, widened to a non-empty range if needed.
    pub fn new(min: f64, max: f64, label: impl Into<String>) -> Self {
        let (min, max) = if max > min {
            (min, max)
        } else {
            (min, min + 1.0)
        };
        Axis {
            min,
            max,
            label: label.into(),
        }
    }

    /// An axis from 0 to a little above the largest value.
    pub fn from_zero(values: impl IntoIterator<Item = f64>, label: impl Into<String>) -> Self {
        let max = values
            .into_iter()
            .filter(|v| v.is_finite())
            .fold(0.0, f64::max);
        Axis::new(0.0, if max > 0.0 { max * 1.05 } else { 1.0 }, label)
    }
}

/// "Nice" tick positions (steps of 1, 2 or 5 × 10^k), about `target` of them.
pub fn nice_ticks(min: f64, max: f64, target: usize) -> Vec<f64> {
    let span = max - min;
    if span.partial_cmp(&0.0) != Some(std::cmp::Ordering::Greater) || !span.is_finite() {
        return vec![min];
    }
    let raw = span / target.max(1) as f64;
    let mag = 10f64.powf(raw.log10().floor());
    let step = [1.0, 2.0, 5.0, 10.0]
        .iter()
        .map(|m| m * mag)
        .find(|s| *s >= raw)
        .unwrap_or(10.0 * mag);
    let first = (min / step).ceil() * step;
    let mut out = Vec::new();
    let mut k = 0.0;
    loop {
        let t = first + k * step;
        if t > max + step * 1e-9 {
            break;
        }
        // Round away float dust (3 × 0.2 = 0.6000000000000001).
        let t = (t / step * 1e6).round() / 1e6 * step;
        let t = (t * 1e9).round() / 1e9;
        out.push(if t.abs() < step * 1e-9 { 0.0 } else { t });
        k += 1.0;
    }
    out
}

fn fmt_tick(t: f64) -> String {
    if (t - t.round()).abs() < 1e-9 {
        format!("{}", t.round() as i64)
    } else {
        let s = format!("{t:.3}");
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    }
}

/// Escapes text for an SVG text node or attribute.
pub fn escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// One panel of a figure.
#[derive(Debug, Clone)]
pub struct Panel {
    /// Title above the panel.
    pub title: String,
    /// Horizontal axis.
    pub x: Axis,
    /// Vertical axis.
    pub y: Axis,
    /// Series in drawing order.
    pub series: Vec<Series>,
}

const W: f64 = 760.0;
const PANEL_H: f64 = 300.0;
const LEFT: f64 = 70.0;
const RIGHT: f64 = 230.0;
const TOP: f64 = 40.0;
const BOTTOM: f64 = 50.0;

fn header(out: &mut String, w: f64, h: f64) {
    let _ = writeln!(
        out,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{w}" height="{h}" viewBox="0 0 {w} {h}" font-family="sans-serif" font-size="12">"#
    );
    let _ = writeln!(out, r#"<rect width="{w}" height="{h}" fill="white"/>"#);
}

/// Horizontal grid lines and y tick labels at `ticks`, for a plot `pw` wide whose y axis
/// maps through `sy`.
fn y_grid(out: &mut String, ticks: Vec<f64>, sy: impl Fn(f64) -> f64, pw: f64) {
    for t in ticks {
        let y = sy(t);
        let _ = writeln!(
            out,
            "<line x1=\"{LEFT}\" y1=\"{y:.1}\" x2=\"{:.1}\" y2=\"{y:.1}\" stroke=\"#ddd\"/>",
            LEFT + pw
        );
        let _ = writeln!(
            out,
            r#"<text x="{:.1}" y="{:.1}" text-anchor="end">{}</text>"#,
            LEFT - 6.0,
            y + 4.0,
            fmt_tick(t)
        );
    }
}

fn mark_svg(out: &mut String, m: Mark, x: f64, y: f64, color: &str) {
    match m {
        Mark::Dot => {
            let _ = writeln!(
                out,
                r#"<circle cx="{x:.1}" cy="{y:.1}" r="3.5" fill="{color}"/>"#
            );
        }
        Mark::Cross => {
            let r = 3.5;
            let _ = writeln!(
                out,
                r#"<path d="M{:.1} {:.1}L{:.1} {:.1}M{:.1} {:.1}L{:.1} {:.1}" stroke="{color}" stroke-width="1.8"/>"#,
                x - r,
                y - r,
                x + r,
                y + r,
                x - r,
                y + r,
                x + r,
                y - r
            );
        }
        Mark::Diamond => {
            let r = 5.0;
            let _ = writeln!(
                out,
                r#"<path d="M{x:.1} {:.1}L{:.1} {y:.1}L{x:.1} {:.1}L{:.1} {y:.1}Z" fill="{color}" stroke="white" stroke-width="0.8"/>"#,
                y - r,
                x + r,
                y + r,
                x - r
            );
        }
    }
}

/// Renders panels stacked vertically into one SVG document, each with axes, grid, ticks,
/// title and a legend on its right.
pub fn render_panels(panels: &[Panel]) -> String {
    let total_h = PANEL_H * panels.len().max(1) as f64;
    let mut out = String::new();
    header(&mut out, W, total_h);
    for (i, p) in panels.iter().enumerate() {
        let oy = i as f64 * PANEL_H;
        let pw = W - LEFT - RIGHT;
        let ph = PANEL_H - TOP - BOTTOM;
        let sx = |x: f64| LEFT + (x - p.x.min) / (p.x.max - p.x.min) * pw;
        let sy = |y: f64| oy + TOP + ph - (y - p.y.min) / (p.y.max - p.y.min) * ph;
        let _ = writeln!(
            out,
            r#"<text x="{:.1}" y="{:.1}" font-size="14" font-weight="bold">{}</text>"#,
            LEFT,
            oy + TOP - 14.0,
            escape(&p.title)
        );
        // Grid and ticks.
        y_grid(&mut out, nice_ticks(p.y.min, p.y.max, 5), sy, pw);
        for t in nice_ticks(p.x.min, p.x.max, 8) {
            let x = sx(t);
            let _ = writeln!(
                out,
                "<line x1=\"{x:.1}\" y1=\"{:.1}\" x2=\"{x:.1}\" y2=\"{:.1}\" stroke=\"#000\"/>",
                oy + TOP + ph,
                oy + TOP + ph + 5.0
            );
            let _ = writeln!(
                out,
                r#"<text x="{x:.1}" y="{:.1}" text-anchor="middle">{}</text>"#,
                oy + TOP + ph + 18.0,
                fmt_tick(t)
            );
        }
        let _ = writeln!(
            out,
            r#"<rect x="{LEFT}" y="{:.1}" width="{pw:.1}" height="{ph:.1}" fill="none" stroke="black"/>"#,
            oy + TOP
        );
        let _ = writeln!(
            out,
            r#"<text x="{:.1}" y="{:.1}" text-anchor="middle">{}</text>"#,
            LEFT + pw / 2.0,
            oy + TOP + ph + 36.0,
            escape(&p.x.label)
        );
        let (lx, ly) = (18.0, oy + TOP + ph / 2.0);
        let _ = writeln!(
            out,
            r#"<text x="{lx}" y="{ly:.1}" text-anchor="middle" transform="rotate(-90 {lx} {ly:.1})">{}</text>"#,
            escape(&p.y.label)
        );
        // Bands first, then lines, then marks, so marks stay on top.
        for s in &p.series {
            if let Some(band) = &s.band {
                if band.is_empty() {
                    continue;
                }
                let mut d = String::new();
                for (j, (x, _, hi)) in band.iter().enumerate() {
                    let _ = write!(
                        d,
                        "{}{:.1} {:.1}",
                        if j == 0 { "M" } else { "L" },
                        sx(*x),
                        sy(*hi)
                    );
                }
                for (x, lo, _) in band.iter().rev() {
                    let _ = write!(d, "L{:.1} {:.1}", sx(*x), sy(*lo));
                }
                let _ = writeln!(
                    out,
                    r#"<path d="{d}Z" fill="{}" fill-opacity="0.18" stroke="none"/>"#,
                    s.color
                );
            }
        }
        for s in &p.series {
            if s.line && s.points.len() > 1 {
                let pts: Vec<String> = s
                    .points
                    .iter()
                    .map(|(x, y)| format!("{:.1},{:.1}", sx(*x), sy(*y)))
                    .collect();
                let dash = if s.dashed {
                    r#" stroke-dasharray="6 4""#
                } else {
                    ""
                };
                let _ = writeln!(
                    out,
                    r#"<polyline points="{}" fill="none" stroke="{}" stroke-width="1.6"{dash}/>"#,
                    pts.join(" "),
                    s.color
                );
            }
            if let Some(marks) = &s.marks {
                for ((x, y), m) in s.points.iter().zip(marks) {
                    mark_svg(&mut out, *m, sx(*x), sy(*y), &s.color);
                }
            }
        }
        // Legend.
        let lx = LEFT + pw + 14.0;
        for (j, s) in p.series.iter().enumerate() {
            let y = oy + TOP + 10.0 + j as f64 * 18.0;
            if s.line {
                let dash = if s.dashed {
                    r#" stroke-dasharray="6 4""#
                } else {
                    ""
                };
                let _ = writeln!(
                    out,
                    r#"<line x1="{lx:.1}" y1="{y:.1}" x2="{:.1}" y2="{y:.1}" stroke="{}" stroke-width="2"{dash}/>"#,
                    lx + 22.0,
                    s.color
                );
            }
            // A marker in the legend only when the series uses one kind (otherwise the
            // legend text names them).
            if let Some(m) = s.marks.as_ref().and_then(|m| m.first()) {
                if s.marks.iter().flatten().all(|x| x == m) {
                    mark_svg(&mut out, *m, lx + 11.0, y, &s.color);
                }
            }
            let _ = writeln!(
                out,
                r#"<text x="{:.1}" y="{:.1}">{}</text>"#,
                lx + 28.0,
                y + 4.0,
                escape(&s.name)
            );
        }
    }
    out.push_str("</svg>\n");
    out
}

/// One bar of a bar chart.
#[derive(Debug, Clone)]
pub struct Bar {
    /// Category label under the bar.
    pub label: String,
    /// Bar height.
    pub value: f64,
    /// Whisker, lower end.
    pub low: f64,
    /// Whisker, upper end.
    pub high: f64,
    /// A reference value drawn as a diamond (the paper's), if any.
    pub reference: Option<f64>,
}

/// A vertical bar chart on [0, 1] with interval whiskers and reference diamonds.
pub fn bar_chart(title: &str, y_label: &str, reference_label: &str, bars: &[Bar]) -> String {
    let h = 380.0;
    let mut out = String::new();
    header(&mut out, W, h);
    let pw = W - LEFT - RIGHT;
    let ph = h - TOP - BOTTOM - 10.0;
    let sy = |y: f64| TOP + ph - y.clamp(0.0, 1.0) * ph;
    let _ = writeln!(
        out,
        r#"<text x="{LEFT}" y="{:.1}" font-size="14" font-weight="bold">{}</text>"#,
        TOP - 14.0,
        escape(title)
    );
    y_grid(&mut out, nice_ticks(0.0, 1.0, 5), sy, pw);
    let slot = pw / bars.len().max(1) as f64;
    for (i, b) in bars.iter().enumerate() {
        let cx = LEFT + slot * (i as f64 + 0.5);
        let bw = (slot * 0.55).min(70.0);
        let _ = writeln!(
            out,
            r#"<rect x="{:.1}" y="{:.1}" width="{bw:.1}" height="{:.1}" fill="{}"/>"#,
            cx - bw / 2.0,
            sy(b.value),
            sy(0.0) - sy(b.value),
            PALETTE[0]
        );
        let _ = writeln!(
            out,
            "<path d=\"M{cx:.1} {:.1}V{:.1}M{:.1} {:.1}h12M{:.1} {:.1}h12\" stroke=\"#000\" stroke-width=\"1.4\"/>",
            sy(b.low),
            sy(b.high),
            cx - 6.0,
            sy(b.low),
            cx - 6.0,
            sy(b.high)
        );
        if let Some(r) = b.reference {
            mark_svg(&mut out, Mark::Diamond, cx, sy(r), PALETTE[1]);
        }
        let _ = writeln!(
            out,
            r#"<text x="{cx:.1}" y="{:.1}" text-anchor="middle">{}</text>"#,
            sy(0.0) + 18.0,
            escape(&b.label)
        );
    }
    let _ = writeln!(
        out,
        r#"<rect x="{LEFT}" y="{TOP}" width="{pw:.1}" height="{ph:.1}" fill="none" stroke="black"/>"#
    );
    let (lx, ly) = (18.0, TOP + ph / 2.0);
    let _ = writeln!(
        out,
        r#"<text x="{lx}" y="{ly:.1}" text-anchor="middle" transform="rotate(-90 {lx} {ly:.1})">{}</text>"#,
        escape(y_label)
    );
    let lx = LEFT + pw + 14.0;
    let _ = writeln!(
        out,
        r#"<rect x="{lx:.1}" y="{:.1}" width="14" height="12" fill="{}"/>"#,
        TOP + 4.0,
        PALETTE[0]
    );
    let _ = writeln!(
        out,
        r#"<text x="{:.1}" y="{:.1}">brids (95 % CI)</text>"#,
        lx + 22.0,
        TOP + 14.0
    );
    mark_svg(&mut out, Mark::Diamond, lx + 7.0, TOP + 30.0, PALETTE[1]);
    let _ = writeln!(
        out,
        r#"<text x="{:.1}" y="{:.1}">{}</text>"#,
        lx + 22.0,
        TOP + 34.0,
        escape(reference_label)
    );
    out.push_str("</svg>\n");
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ticks_are_nice() {
        assert_eq!(nice_ticks(0.0, 1.0, 5), vec![0.0, 0.2, 0.4, 0.6, 0.8, 1.0]);
        assert_eq!(
            nice_ticks(1.0, 30.0, 8),
            vec![5.0, 10.0, 15.0, 20.0, 25.0, 30.0]
        );
        assert_eq!(nice_ticks(2.0, 2.0, 5), vec![2.0]);
    }

    #[test]
    fn text_is_escaped_and_document_closed() {
        let p = Panel {
            title: "A <&> B".into(),
            x: Axis::new(1.0, 3.0, "episode"),
            y: Axis::new(0.0, 1.0, "rate"),
            series: vec![Series {
                marks: Some(vec![Mark::Dot, Mark::Cross, Mark::Diamond]),
                band: Some(vec![(1.0, 0.1, 0.3), (2.0, 0.2, 0.4), (3.0, 0.3, 0.5)]),
                ..Series::line("s", PALETTE[0], vec![(1.0, 0.2), (2.0, 0.3), (3.0, 0.4)])
            }],
        };
        let svg = render_panels(&[p]);
        assert!(svg.starts_with("<svg") && svg.trim_end().ends_with("</svg>"));
        assert!(svg.contains("A &lt;&amp;&gt; B"));
        assert!(!svg.contains("NaN"));
        // One dot in the plot; none in the legend, as the series mixes marks.
        assert_eq!(svg.matches("<circle").count(), 1);
        let bars = bar_chart(
            "t",
            "rate",
            "paper",
            &[Bar {
                label: "A".into(),
                value: 0.3,
                low: 0.2,
                high: 0.4,
                reference: Some(0.3),
            }],
        );
        assert!(bars.contains("<rect") && bars.trim_end().ends_with("</svg>"));
    }
}
