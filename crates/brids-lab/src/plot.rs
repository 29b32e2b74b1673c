//! Plain SVG plots: line panels with bands and markers, and bar charts with intervals;
//! and the small SVG writer they are drawn with ([`Svg`], [`fixed`], [`decimal`]), which
//! `brids fis surface` uses too.
//!
//! Written by hand so that producing a figure needs no font file, no C library and no
//! plotting crate: the output is text, and text elements name only the generic
//! `sans-serif` family, which every SVG viewer resolves.

use std::fmt::{self, Display, Write as _};

/// An SVG document being written, one element a line.
///
/// ```
/// use brids_lab::plot::{Svg, fixed};
/// let mut svg = Svg::new(100.0, 50.0, 12);
/// svg.rect(0, 0, 100, 50).attr("fill", "white").end();
/// svg.line(fixed(10.0, 1), 5, 90, 5).attr("stroke", "#000").end();
/// svg.text(50, 30).attr("text-anchor", "middle").content("a < b");
/// let text = svg.finish();
/// assert!(text.contains("<line x1=\"10.0\" y1=\"5\" x2=\"90\" y2=\"5\" stroke=\"#000\"/>\n"));
/// assert!(text.contains(">a &lt; b</text>\n"));
/// assert!(text.ends_with("</svg>\n"));
/// ```
///
/// Attribute values and text are [`Display`] values written as they format (so the
/// caller picks each number's format: [`fixed`], [`decimal`], or plain `f64` display,
/// which prints `70` for 70.0), with `& < > "` escaped.
#[derive(Debug, Clone)]
pub struct Svg {
    buf: String,
}

impl Svg {
    /// Starts a document `width` × `height` (user units = pixels) whose text is
    /// `sans-serif` at `font_size`. Draws nothing: a background is an ordinary rect.
    pub fn new(width: f64, height: f64, font_size: u32) -> Self {
        let mut buf = String::new();
        let _ = writeln!(
            buf,
            r#"<svg xmlns="http://www.w3.org/2000/svg" width="{width}" height="{height}" viewBox="0 0 {width} {height}" font-family="sans-serif" font-size="{font_size}">"#
        );
        Svg { buf }
    }

    /// Starts an element `<name`; add attributes, then end it with [`Element::end`],
    /// [`Element::end_inline`], [`Element::content`] or [`Element::open`].
    pub fn el(&mut self, name: &'static str) -> Element<'_> {
        self.buf.push('<');
        self.buf.push_str(name);
        Element {
            buf: &mut self.buf,
            name,
        }
    }

    /// `<line x1 y1 x2 y2`.
    pub fn line(
        &mut self,
        x1: impl Display,
        y1: impl Display,
        x2: impl Display,
        y2: impl Display,
    ) -> Element<'_> {
        self.el("line")
            .attr("x1", x1)
            .attr("y1", y1)
            .attr("x2", x2)
            .attr("y2", y2)
    }

    /// `<rect x y width height`.
    pub fn rect(
        &mut self,
        x: impl Display,
        y: impl Display,
        width: impl Display,
        height: impl Display,
    ) -> Element<'_> {
        self.el("rect")
            .attr("x", x)
            .attr("y", y)
            .attr("width", width)
            .attr("height", height)
    }

    /// `<text x y`; give the text with [`Element::content`].
    pub fn text(&mut self, x: impl Display, y: impl Display) -> Element<'_> {
        self.el("text").attr("x", x).attr("y", y)
    }

    /// Closes an element opened with [`Element::open`]: `</name>` and a line break.
    pub fn close(&mut self, name: &str) {
        self.buf.push_str("</");
        self.buf.push_str(name);
        self.buf.push_str(">\n");
    }

    /// Closes the document and returns its text.
    pub fn finish(mut self) -> String {
        self.buf.push_str("</svg>\n");
        self.buf
    }
}

/// An element being written by [`Svg`]: its attributes so far. End it with one of its
/// consuming methods; one left unended leaves its tag open in the document.
#[must_use = "an element must be ended (end, end_inline, content or open)"]
#[derive(Debug)]
pub struct Element<'a> {
    buf: &'a mut String,
    name: &'static str,
}

impl Element<'_> {
    /// Adds ` name="value"`, the value escaped.
    pub fn attr(self, name: &str, value: impl Display) -> Self {
        self.buf.push(' ');
        self.buf.push_str(name);
        self.buf.push_str("=\"");
        let _ = write!(Escaped(self.buf), "{value}");
        self.buf.push('"');
        self
    }

    /// Ends an empty element: `/>` and a line break.
    pub fn end(self) {
        self.buf.push_str("/>\n");
    }

    /// Ends an empty element without a line break, so the next one follows on its line.
    pub fn end_inline(self) {
        self.buf.push_str("/>");
    }

    /// Ends the element with `text` (escaped) inside: `>text</name>` and a line break.
    pub fn content(self, text: impl Display) {
        self.buf.push('>');
        let _ = write!(Escaped(self.buf), "{text}");
        self.buf.push_str("</");
        self.buf.push_str(self.name);
        self.buf.push_str(">\n");
    }

    /// Ends the start tag of an element with children (`>` and a line break); close it
    /// with [`Svg::close`].
    pub fn open(self) {
        self.buf.push_str(">\n");
    }
}

/// Writes into a string, escaping `& < > "` for SVG text and attribute values.
struct Escaped<'a>(&'a mut String);

impl fmt::Write for Escaped<'_> {
    fn write_str(&mut self, s: &str) -> fmt::Result {
        if !s.contains(['&', '<', '>', '"']) {
            self.0.push_str(s);
            return Ok(());
        }
        for c in s.chars() {
            match c {
                '&' => self.0.push_str("&amp;"),
                '<' => self.0.push_str("&lt;"),
                '>' => self.0.push_str("&gt;"),
                '"' => self.0.push_str("&quot;"),
                c => self.0.push(c),
            }
        }
        Ok(())
    }
}

/// Escapes text for an SVG text node or attribute (`& < > "`).
pub fn escape(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    let _ = Escaped(&mut out).write_str(s);
    out
}

/// `v` with exactly `decimals` decimals (`fixed(12.345, 1)` shows `12.3`), for
/// coordinates.
pub fn fixed(v: f64, decimals: usize) -> Fixed {
    Fixed(v, decimals)
}

/// A number shown with a fixed number of decimals; see [`fixed`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Fixed(pub f64, pub usize);

impl Display for Fixed {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{:.*}", self.1, self.0)
    }
}

/// `v` rounded to at most `decimals` decimals, without trailing zeros or a trailing
/// point, and `-0` written as `0`: `decimal(0.250, 3)` is `0.25`, `decimal(5.0, 3)` is
/// `5`, `decimal(-0.0004, 3)` is `0`. For tick labels and tables.
pub fn decimal(v: f64, decimals: usize) -> String {
    let mut s = format!("{v:.decimals$}");
    if s.contains('.') {
        let keep = s.trim_end_matches('0').trim_end_matches('.').len();
        s.truncate(keep);
    }
    if s == "-0" { "0".into() } else { s }
}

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

/// A tick label: at most three decimals.
fn fmt_tick(t: f64) -> String {
    decimal(t, 3)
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

/// Coordinates in the figures: one decimal.
fn f1(v: f64) -> Fixed {
    fixed(v, 1)
}

fn header(w: f64, h: f64) -> Svg {
    let mut svg = Svg::new(w, h, 12);
    svg.el("rect")
        .attr("width", w)
        .attr("height", h)
        .attr("fill", "white")
        .end();
    svg
}

/// Horizontal grid lines and y tick labels at `ticks`, for a plot `pw` wide whose y axis
/// maps through `sy`.
fn y_grid(svg: &mut Svg, ticks: Vec<f64>, sy: impl Fn(f64) -> f64, pw: f64) {
    for t in ticks {
        let y = sy(t);
        svg.line(LEFT, f1(y), f1(LEFT + pw), f1(y))
            .attr("stroke", "#ddd")
            .end();
        svg.text(f1(LEFT - 6.0), f1(y + 4.0))
            .attr("text-anchor", "end")
            .content(fmt_tick(t));
    }
}

/// A vertical axis label, centred on (`x`, `y`) and turned a quarter left.
fn y_label(svg: &mut Svg, x: f64, y: f64, label: &str) {
    svg.text(x, f1(y))
        .attr("text-anchor", "middle")
        .attr("transform", format_args!("rotate(-90 {x} {y:.1})"))
        .content(label);
}

fn mark_svg(svg: &mut Svg, m: Mark, x: f64, y: f64, color: &str) {
    match m {
        Mark::Dot => {
            svg.el("circle")
                .attr("cx", f1(x))
                .attr("cy", f1(y))
                .attr("r", 3.5)
                .attr("fill", color)
                .end();
        }
        Mark::Cross => {
            let r = 3.5;
            let d = format!(
                "M{:.1} {:.1}L{:.1} {:.1}M{:.1} {:.1}L{:.1} {:.1}",
                x - r,
                y - r,
                x + r,
                y + r,
                x - r,
                y + r,
                x + r,
                y - r
            );
            svg.el("path")
                .attr("d", d)
                .attr("stroke", color)
                .attr("stroke-width", 1.8)
                .end();
        }
        Mark::Diamond => {
            let r = 5.0;
            let d = format!(
                "M{x:.1} {:.1}L{:.1} {y:.1}L{x:.1} {:.1}L{:.1} {y:.1}Z",
                y - r,
                x + r,
                y + r,
                x - r
            );
            svg.el("path")
                .attr("d", d)
                .attr("fill", color)
                .attr("stroke", "white")
                .attr("stroke-width", 0.8)
                .end();
        }
    }
}

/// Renders panels stacked vertically into one SVG document, each with axes, grid, ticks,
/// title and a legend on its right.
pub fn render_panels(panels: &[Panel]) -> String {
    let total_h = PANEL_H * panels.len().max(1) as f64;
    let mut svg = header(W, total_h);
    for (i, p) in panels.iter().enumerate() {
        let oy = i as f64 * PANEL_H;
        let pw = W - LEFT - RIGHT;
        let ph = PANEL_H - TOP - BOTTOM;
        let sx = |x: f64| LEFT + (x - p.x.min) / (p.x.max - p.x.min) * pw;
        let sy = |y: f64| oy + TOP + ph - (y - p.y.min) / (p.y.max - p.y.min) * ph;
        svg.text(f1(LEFT), f1(oy + TOP - 14.0))
            .attr("font-size", 14)
            .attr("font-weight", "bold")
            .content(&p.title);
        // Grid and ticks.
        y_grid(&mut svg, nice_ticks(p.y.min, p.y.max, 5), sy, pw);
        for t in nice_ticks(p.x.min, p.x.max, 8) {
            let x = sx(t);
            svg.line(f1(x), f1(oy + TOP + ph), f1(x), f1(oy + TOP + ph + 5.0))
                .attr("stroke", "#000")
                .end();
            svg.text(f1(x), f1(oy + TOP + ph + 18.0))
                .attr("text-anchor", "middle")
                .content(fmt_tick(t));
        }
        svg.rect(LEFT, f1(oy + TOP), f1(pw), f1(ph))
            .attr("fill", "none")
            .attr("stroke", "black")
            .end();
        svg.text(f1(LEFT + pw / 2.0), f1(oy + TOP + ph + 36.0))
            .attr("text-anchor", "middle")
            .content(&p.x.label);
        y_label(&mut svg, 18.0, oy + TOP + ph / 2.0, &p.y.label);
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
                d.push('Z');
                svg.el("path")
                    .attr("d", d)
                    .attr("fill", &s.color)
                    .attr("fill-opacity", 0.18)
                    .attr("stroke", "none")
                    .end();
            }
        }
        for s in &p.series {
            if s.line && s.points.len() > 1 {
                let pts: Vec<String> = s
                    .points
                    .iter()
                    .map(|(x, y)| format!("{:.1},{:.1}", sx(*x), sy(*y)))
                    .collect();
                let e = svg
                    .el("polyline")
                    .attr("points", pts.join(" "))
                    .attr("fill", "none")
                    .attr("stroke", &s.color)
                    .attr("stroke-width", 1.6);
                dashed(e, s.dashed).end();
            }
            if let Some(marks) = &s.marks {
                for ((x, y), m) in s.points.iter().zip(marks) {
                    mark_svg(&mut svg, *m, sx(*x), sy(*y), &s.color);
                }
            }
        }
        // Legend.
        let lx = LEFT + pw + 14.0;
        for (j, s) in p.series.iter().enumerate() {
            let y = oy + TOP + 10.0 + j as f64 * 18.0;
            if s.line {
                let e = svg
                    .line(f1(lx), f1(y), f1(lx + 22.0), f1(y))
                    .attr("stroke", &s.color)
                    .attr("stroke-width", 2);
                dashed(e, s.dashed).end();
            }
            // A marker in the legend only when the series uses one kind (otherwise the
            // legend text names them).
            if let Some(m) = s.marks.as_ref().and_then(|m| m.first()) {
                if s.marks.iter().flatten().all(|x| x == m) {
                    mark_svg(&mut svg, *m, lx + 11.0, y, &s.color);
                }
            }
            svg.text(f1(lx + 28.0), f1(y + 4.0)).content(&s.name);
        }
    }
    svg.finish()
}

/// The dash pattern of reference series, when `dashed`.
fn dashed(e: Element<'_>, dashed: bool) -> Element<'_> {
    if dashed {
        e.attr("stroke-dasharray", "6 4")
    } else {
        e
    }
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
pub fn bar_chart(title: &str, y_label_text: &str, reference_label: &str, bars: &[Bar]) -> String {
    let h = 380.0;
    let mut svg = header(W, h);
    let pw = W - LEFT - RIGHT;
    let ph = h - TOP - BOTTOM - 10.0;
    let sy = |y: f64| TOP + ph - y.clamp(0.0, 1.0) * ph;
    svg.text(LEFT, f1(TOP - 14.0))
        .attr("font-size", 14)
        .attr("font-weight", "bold")
        .content(title);
    y_grid(&mut svg, nice_ticks(0.0, 1.0, 5), sy, pw);
    let slot = pw / bars.len().max(1) as f64;
    for (i, b) in bars.iter().enumerate() {
        let cx = LEFT + slot * (i as f64 + 0.5);
        let bw = (slot * 0.55).min(70.0);
        svg.rect(
            f1(cx - bw / 2.0),
            f1(sy(b.value)),
            f1(bw),
            f1(sy(0.0) - sy(b.value)),
        )
        .attr("fill", PALETTE[0])
        .end();
        let whisker = format!(
            "M{cx:.1} {:.1}V{:.1}M{:.1} {:.1}h12M{:.1} {:.1}h12",
            sy(b.low),
            sy(b.high),
            cx - 6.0,
            sy(b.low),
            cx - 6.0,
            sy(b.high)
        );
        svg.el("path")
            .attr("d", whisker)
            .attr("stroke", "#000")
            .attr("stroke-width", 1.4)
            .end();
        if let Some(r) = b.reference {
            mark_svg(&mut svg, Mark::Diamond, cx, sy(r), PALETTE[1]);
        }
        svg.text(f1(cx), f1(sy(0.0) + 18.0))
            .attr("text-anchor", "middle")
            .content(&b.label);
    }
    svg.rect(LEFT, TOP, f1(pw), f1(ph))
        .attr("fill", "none")
        .attr("stroke", "black")
        .end();
    y_label(&mut svg, 18.0, TOP + ph / 2.0, y_label_text);
    let lx = LEFT + pw + 14.0;
    svg.rect(f1(lx), f1(TOP + 4.0), 14, 12)
        .attr("fill", PALETTE[0])
        .end();
    svg.text(f1(lx + 22.0), f1(TOP + 14.0))
        .content("brids (95 % CI)");
    mark_svg(&mut svg, Mark::Diamond, lx + 7.0, TOP + 30.0, PALETTE[1]);
    svg.text(f1(lx + 22.0), f1(TOP + 34.0))
        .content(reference_label);
    svg.finish()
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
    fn svg_writer_elements_escaping_and_numbers() {
        let mut svg = Svg::new(10.0, 5.5, 12);
        svg.el("g").attr("id", "a\"b&c").open();
        svg.text(1, fixed(2.26, 1)).content("x<y>z");
        svg.close("g");
        svg.rect(0.5, 0, 10, 5.5).attr("fill", "none").end_inline();
        svg.line(fixed(1.0, 2), 0, 9, -0.0).end();
        let want = concat!(
            r#"<svg xmlns="http://www.w3.org/2000/svg" width="10" height="5.5" viewBox="0 0 10 5.5" font-family="sans-serif" font-size="12">"#,
            "\n",
            "<g id=\"a&quot;b&amp;c\">\n",
            "<text x=\"1\" y=\"2.3\">x&lt;y&gt;z</text>\n",
            "</g>\n",
            "<rect x=\"0.5\" y=\"0\" width=\"10\" height=\"5.5\" fill=\"none\"/>",
            "<line x1=\"1.00\" y1=\"0\" x2=\"9\" y2=\"-0\"/>\n",
            "</svg>\n",
        );
        assert_eq!(svg.finish(), want);
        assert_eq!(
            escape(r#"<a href="x">&</a>"#),
            "&lt;a href=&quot;x&quot;&gt;&amp;&lt;/a&gt;"
        );
    }

    #[test]
    fn decimal_trims_and_writes_minus_zero_as_zero() {
        assert_eq!(decimal(0.25, 3), "0.25"); // "0.250"
        assert_eq!(decimal(5.0, 3), "5"); // "5.000"
        assert_eq!(decimal(100.0, 2), "100"); // "100.00": zeros stop at the point
        assert_eq!(decimal(100.0, 0), "100"); // no point: nothing trimmed
        assert_eq!(decimal(1234.6, 0), "1235");
        assert_eq!(decimal(-0.0004, 3), "0"); // "-0.000"
        assert_eq!(decimal(-0.0, 2), "0");
        assert_eq!(decimal(-2.5, 2), "-2.5");
        assert_eq!(decimal(0.0005, 4), "0.0005");
        assert_eq!(decimal(2.9999999999, 3), "3"); // a tick with float dust
    }

    #[test]
    fn bar_geometry() {
        // One bar at 0.5 with whiskers 0.4..0.6. Plot width 760 − 70 − 230 = 460, plot
        // height 380 − 40 − 50 − 10 = 280; the bar's slot is the whole width, centre
        // 70 + 230 = 300, width min(0.55 · 460, 70) = 70, so x = 265; sy(0.5) = 40 + 280 −
        // 140 = 180 and the bar is 140 high; sy(0.4) = 208, sy(0.6) = 152.
        let svg = bar_chart(
            "t",
            "rate",
            "paper",
            &[Bar {
                label: "B".into(),
                value: 0.5,
                low: 0.4,
                high: 0.6,
                reference: None,
            }],
        );
        assert!(
            svg.contains("\n<rect x=\"265.0\" y=\"180.0\" width=\"70.0\" height=\"140.0\" fill=\"#0072B2\"/>\n"),
            "{svg}"
        );
        assert!(svg.contains(
            "<path d=\"M300.0 208.0V152.0M294.0 208.0h12M294.0 152.0h12\" stroke=\"#000\" stroke-width=\"1.4\"/>"
        ));
        // The y label, turned about its own centre (18, 40 + 140).
        assert!(svg.contains(
            "<text x=\"18\" y=\"180.0\" text-anchor=\"middle\" transform=\"rotate(-90 18 180.0)\">rate</text>"
        ));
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
