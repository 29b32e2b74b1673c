//! `brids fis surface`: one output of a fuzzy system over a grid of two inputs, drawn as
//! an SVG heat map with the terms' anchors along the axes and a colour bar, with the
//! [`crate::plot::Svg`] writer.

use crate::LabError;
use crate::fis_eval::assign_inputs;
use crate::fis_report::{grid_point, middle};
use crate::plot::{Element, Svg, decimal, fixed};
use brids_fuzzy::{
    Compact, Defuzzified, Evaluator, FuzzySystem, InputVariable, OutputVariable, Term,
};

/// What to plot; `None` picks the default.
#[derive(Debug, Clone, Default)]
pub struct SurfaceOptions {
    /// Input on the horizontal axis (default: the first input).
    pub x: Option<String>,
    /// Input on the vertical axis (default: the second, or the first if `x` is it).
    pub y: Option<String>,
    /// Output plotted (default: the first).
    pub output: Option<String>,
    /// Values of the other inputs, `NAME=VALUE` (default: the middle of each universe).
    pub fixed: Vec<String>,
    /// Grid cells per axis, 2..=1000.
    pub cells: usize,
}

fn bad(message: String) -> LabError {
    LabError::FisInput(message)
}

/// The values to draw: the output at the centre of each grid cell (`None` where no rule
/// fired and there is no default), row `j` from the bottom.
struct Surface<'a> {
    xv: &'a InputVariable,
    yv: &'a InputVariable,
    ov: &'a OutputVariable,
    cells: usize,
    values: Vec<Option<f64>>,
    /// `name = value` of the inputs held fixed, for the title.
    others: Vec<String>,
}

/// The SVG heat map of `opts.output` over `opts.x` and `opts.y`.
pub fn surface_svg(system: &FuzzySystem, opts: &SurfaceOptions) -> Result<String, LabError> {
    let s = evaluate_surface(system, opts)?;
    Ok(render(&s))
}

fn evaluate_surface<'a>(
    system: &'a FuzzySystem,
    opts: &SurfaceOptions,
) -> Result<Surface<'a>, LabError> {
    let ins = system.inputs();
    if ins.len() < 2 {
        return Err(bad(
            "a surface needs a system with at least two inputs".into()
        ));
    }
    let cells = opts.cells;
    if !(2..=1000).contains(&cells) {
        return Err(bad(format!("--cells must be in 2..=1000, got {cells}")));
    }
    let pick_in = |name: Option<&str>, default: usize| match name {
        None => Ok(default),
        Some(n) => system
            .input_index(n)
            .ok_or_else(|| bad(format!("`{n}` is not an input"))),
    };
    let xi = pick_in(opts.x.as_deref(), 0)?;
    let yi = pick_in(opts.y.as_deref(), if xi == 1 { 0 } else { 1 })?;
    if xi == yi {
        return Err(bad("--x and --y name the same input".into()));
    }
    let oi = match opts.output.as_deref() {
        None => 0,
        Some(n) => system
            .output_index(n)
            .ok_or_else(|| bad(format!("`{n}` is not an output")))?,
    };
    let values = assign_inputs(system, &opts.fixed)?;
    let mut point: Vec<f64> = ins
        .iter()
        .zip(&values)
        .map(|(v, f)| f.unwrap_or_else(|| middle(v.universe)))
        .collect();
    let (xv, yv) = (&ins[xi], &ins[yi]);
    let mut eval = Evaluator::new(system.clone());
    let mut grid = vec![None; cells * cells];
    for j in 0..cells {
        for i in 0..cells {
            // cell centres
            point[xi] = grid_point(xv.universe, i as f64 + 0.5, cells as f64);
            point[yi] = grid_point(yv.universe, j as f64 + 0.5, cells as f64);
            let r = eval.evaluate(&point).map_err(|e| bad(e.to_string()))?;
            grid[j * cells + i] = match r[oi] {
                Defuzzified::Value(v) => Some(v),
                _ => None,
            };
        }
    }
    let others = ins
        .iter()
        .enumerate()
        .filter(|(k, _)| *k != xi && *k != yi)
        .map(|(k, v)| format!("{} = {}", v.name, Compact(point[k])))
        .collect();
    Ok(Surface {
        xv,
        yv,
        ov: &system.outputs()[oi],
        cells,
        values: grid,
        others,
    })
}

/// Colour of `t ∈ [0, 1]` on a viridis-like ramp.
fn colour(t: f64) -> (u8, u8, u8) {
    const STOPS: [(f64, f64, f64); 6] = [
        (68.0, 1.0, 84.0),
        (65.0, 68.0, 135.0),
        (42.0, 120.0, 142.0),
        (34.0, 168.0, 132.0),
        (122.0, 209.0, 81.0),
        (253.0, 231.0, 37.0),
    ];
    let t = t.clamp(0.0, 1.0) * (STOPS.len() - 1) as f64;
    let k = (t.floor() as usize).min(STOPS.len() - 2);
    let f = t - k as f64;
    let (a, b) = (STOPS[k], STOPS[k + 1]);
    let mix = |p: f64, q: f64| (p + (q - p) * f).round() as u8;
    (mix(a.0, b.0), mix(a.1, b.1), mix(a.2, b.2))
}

fn hex((r, g, b): (u8, u8, u8)) -> String {
    format!("#{r:02x}{g:02x}{b:02x}")
}

/// Where a term is "at home": the middle of its core (membership 1) or its centre.
fn term_anchor(t: &Term) -> f64 {
    // halves added rather than a sum halved: the same where the sum is finite
    let mid = |a: f64, b: f64| 0.5 * a + 0.5 * b;
    match t {
        Term::Triangle { b, .. } => *b,
        Term::Trapezoid { b, c, .. } => mid(*b, *c),
        Term::Ramp { end, .. } => *end,
        Term::Rectangle { start, end } => mid(*start, *end),
        Term::Points(p) => {
            let top = p.iter().map(|q| q.1).fold(0.0, f64::max);
            let xs: Vec<f64> = p.iter().filter(|q| q.1 == top).map(|q| q.0).collect();
            mid(xs[0], xs[xs.len() - 1])
        }
        Term::Singleton(x) => *x,
        Term::Gaussian { mean, .. } => *mean,
        Term::Bell { c, .. } => *c,
        Term::Sigmoid { slope, center } => center + 2.0 / slope,
    }
}

/// Round tick positions in `[lo, hi]` (steps of 1, 2, 2.5 or 5 × 10^k, at most about
/// six), with their labels.
fn ticks(lo: f64, hi: f64) -> Vec<(f64, String)> {
    let span = hi - lo;
    let raw = span / 5.0;
    let mag = 10f64.powf(raw.log10().floor());
    let step = [1.0, 2.0, 2.5, 5.0, 10.0]
        .iter()
        .map(|m| m * mag)
        .find(|s| span / s <= 6.0)
        .unwrap_or(10.0 * mag);
    // enough decimals for steps like 0.25
    let decimals = (-(step.log10().floor()) + 1.0).max(0.0) as usize;
    let first = (lo / step - 1e-9).ceil() as i64;
    let last = (hi / step + 1e-9).floor() as i64;
    (first..=last)
        .map(|k| {
            let v = k as f64 * step;
            // positional text of a value near 1e308 runs to 309 digits
            let label = if v.abs() >= 1e16 {
                Compact(v).to_string()
            } else {
                decimal(v, decimals)
            };
            (v, label)
        })
        .collect()
}

/// Plot geometry: the square panel and the colour bar to its right.
struct Frame {
    left: f64,
    top: f64,
    size: f64,
    bar_x: f64,
}

const FRAME: Frame = Frame {
    left: 90.0,
    top: 60.0,
    size: 500.0,
    bar_x: 650.0,
};
const BAR_WIDTH: f64 = 24.0;

/// Computed positions with two decimals; round ones as they are (`500`).
fn f2(v: f64) -> crate::plot::Fixed {
    fixed(v, 2)
}

fn render(s: &Surface<'_>) -> String {
    let fr = &FRAME;
    let mut svg = Svg::new(fr.bar_x + 150.0, fr.top + fr.size + 110.0, 13);
    svg.el("rect")
        .attr("width", "100%")
        .attr("height", "100%")
        .attr("fill", "white")
        .end();
    let title = format!("{} over {} and {}", s.ov.name, s.xv.name, s.yv.name);
    let title = if s.others.is_empty() {
        title
    } else {
        format!("{title} ({})", s.others.join(", "))
    };
    svg.text(fr.left + fr.size / 2.0, 30)
        .attr("text-anchor", "middle")
        .attr("font-size", 16)
        .content(title);
    draw_cells(&mut svg, s);
    svg.rect(fr.left, fr.top, fr.size, fr.size)
        .attr("fill", "none")
        .attr("stroke", "black")
        .end();
    draw_term_guides(&mut svg, s);
    draw_axes(&mut svg, s);
    draw_colour_bar(&mut svg, s);
    svg.finish()
}

/// The output's value as a fraction of its universe, for the colour ramp.
fn norm(ov: &OutputVariable, v: f64) -> f64 {
    (v - ov.universe.min) / ov.universe.width()
}

/// Horizontal and vertical pixel of an input value.
fn px(s: &Surface<'_>, u: f64) -> f64 {
    FRAME.left + (u - s.xv.universe.min) / s.xv.universe.width() * FRAME.size
}

fn py(s: &Surface<'_>, u: f64) -> f64 {
    FRAME.top + FRAME.size - (u - s.yv.universe.min) / s.yv.universe.width() * FRAME.size
}

/// The cells, one rect per run of equal colour in a row.
fn draw_cells(svg: &mut Svg, s: &Surface<'_>) {
    let fr = &FRAME;
    let (cells, cell) = (s.cells, fr.size / s.cells as f64);
    let colour_at = |j: usize, i: usize| s.values[j * cells + i].map(|v| colour(norm(s.ov, v)));
    svg.el("g").attr("shape-rendering", "crispEdges").open();
    for j in 0..cells {
        let yy = fr.top + fr.size - (j + 1) as f64 * cell;
        let mut i = 0;
        while i < cells {
            let c = colour_at(j, i);
            let mut k = i + 1;
            while k < cells && colour_at(j, k) == c {
                k += 1;
            }
            let fill = c.map_or_else(|| "#d0d0d0".into(), hex);
            svg.rect(
                f2(fr.left + i as f64 * cell),
                f2(yy),
                f2((k - i) as f64 * cell + 0.05),
                f2(cell + 0.05),
            )
            .attr("fill", fill)
            .end();
            i = k;
        }
    }
    svg.close("g");
}

/// Dashed guides at the input terms' anchors, with the terms' names along the axes.
fn draw_term_guides(svg: &mut Svg, s: &Surface<'_>) {
    let fr = &FRAME;
    for t in &s.xv.terms {
        let a = term_anchor(&t.term);
        if a >= s.xv.universe.min && a <= s.xv.universe.max {
            let x = f2(px(s, a));
            guide(svg.line(x, fr.top, x, fr.top + fr.size));
            term_name(
                svg.text(x, fr.top - 8.0).attr("text-anchor", "middle"),
                &t.name,
            );
        }
    }
    for t in &s.yv.terms {
        let a = term_anchor(&t.term);
        if a >= s.yv.universe.min && a <= s.yv.universe.max {
            let y = f2(py(s, a));
            guide(svg.line(fr.left, y, fr.left + fr.size, y));
            let e = svg.text(fr.left + fr.size + 6.0, f2(py(s, a) + 4.0));
            term_name(e.attr("text-anchor", "start"), &t.name);
        }
    }
}

fn draw_axes(svg: &mut Svg, s: &Surface<'_>) {
    let fr = &FRAME;
    let bottom = fr.top + fr.size;
    for (v, label) in ticks(s.xv.universe.min, s.xv.universe.max) {
        let x = f2(px(s, v));
        svg.line(x, bottom, x, bottom + 6.0)
            .attr("stroke", "black")
            .end_inline();
        svg.text(x, bottom + 21.0)
            .attr("text-anchor", "middle")
            .content(label);
    }
    for (v, label) in ticks(s.yv.universe.min, s.yv.universe.max) {
        let y = f2(py(s, v));
        svg.line(fr.left - 6.0, y, fr.left, y)
            .attr("stroke", "black")
            .end_inline();
        svg.text(fr.left - 9.0, f2(py(s, v) + 4.0))
            .attr("text-anchor", "end")
            .content(label);
    }
    svg.text(fr.left + fr.size / 2.0, bottom + 45.0)
        .attr("text-anchor", "middle")
        .attr("font-size", 15)
        .content(&s.xv.name);
    let (lx, ly) = (fr.left - 55.0, fr.top + fr.size / 2.0);
    svg.text(lx, ly)
        .attr("text-anchor", "middle")
        .attr("font-size", 15)
        .attr("transform", format_args!("rotate(-90 {lx} {ly})"))
        .content(&s.yv.name);
}

/// The colour bar with the output's ticks and term names, and the key for "no rule
/// fired" if some cell has no value.
fn draw_colour_bar(svg: &mut Svg, s: &Surface<'_>) {
    let fr = &FRAME;
    let (ov, bar_x, steps) = (s.ov, fr.bar_x, 100);
    svg.el("g").attr("shape-rendering", "crispEdges").open();
    for k in 0..steps {
        svg.rect(
            bar_x,
            f2(fr.top + fr.size - (k + 1) as f64 * fr.size / steps as f64),
            BAR_WIDTH,
            f2(fr.size / steps as f64 + 0.05),
        )
        .attr("fill", hex(colour((k as f64 + 0.5) / steps as f64)))
        .end();
    }
    svg.close("g");
    svg.rect(bar_x, fr.top, BAR_WIDTH, fr.size)
        .attr("fill", "none")
        .attr("stroke", "black")
        .end();
    let by = |v: f64| fr.top + fr.size - norm(ov, v) * fr.size;
    for (v, label) in ticks(ov.universe.min, ov.universe.max) {
        let y = f2(by(v));
        svg.line(bar_x + BAR_WIDTH, y, bar_x + BAR_WIDTH + 5.0, y)
            .attr("stroke", "black")
            .end_inline();
        svg.text(bar_x + BAR_WIDTH + 8.0, f2(by(v) + 4.0))
            .content(label);
    }
    for t in &ov.terms {
        let a = term_anchor(&t.term);
        if a >= ov.universe.min && a <= ov.universe.max {
            term_name(svg.text(bar_x + BAR_WIDTH + 55.0, f2(by(a) + 4.0)), &t.name);
        }
    }
    svg.text(bar_x + BAR_WIDTH / 2.0, fr.top - 25.0)
        .attr("text-anchor", "middle")
        .attr("font-size", 15)
        .content(&ov.name);
    if s.values.iter().any(|v| v.is_none()) {
        svg.rect(bar_x, fr.top + fr.size + 30.0, BAR_WIDTH, 14)
            .attr("fill", "#d0d0d0")
            .attr("stroke", "black")
            .end_inline();
        svg.text(bar_x + BAR_WIDTH + 8.0, fr.top + fr.size + 42.0)
            .content("no rule fired");
    }
}

/// A dashed guide line at a term's anchor.
fn guide(line: Element<'_>) {
    line.attr("stroke", "white")
        .attr("stroke-opacity", 0.5)
        .attr("stroke-dasharray", "4 4")
        .end();
}

/// A term's name beside an axis or the colour bar.
fn term_name(text: Element<'_>, name: &str) {
    text.attr("font-weight", "bold")
        .attr("fill", "#333")
        .content(name);
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ticks_pick_a_round_step_and_label_it_short() {
        // [0, 0.003]: span / 5 = 0.0006, magnitude 1e-4; steps 1, 2, 2.5 (× 1e-4) give
        // 30, 15, 12 intervals (more than 6), 5e-4 gives 6: step 0.0005, shown with
        // −floor(log10 5e-4) + 1 = 5 decimals, then trimmed.
        let labels: Vec<String> = ticks(0.0, 0.003).into_iter().map(|t| t.1).collect();
        assert_eq!(
            labels,
            ["0", "0.0005", "0.001", "0.0015", "0.002", "0.0025", "0.003"]
        );
        // [−10, 10]: steps 1, 2, 2.5 give 20, 10, 8 intervals; 5 gives 4: −10 … 10.
        let t = ticks(-10.0, 10.0);
        assert_eq!(t, [-10.0, -5.0, 0.0, 5.0, 10.0].map(|v| (v, decimal(v, 1))));
        assert_eq!(t[0].1, "-10");
        // [−8e307, 8e307]: span 1.6e308, magnitude 1e307; 2.5e307 gives 6.4 intervals,
        // 5e307 gives 3.2: −5e307, 0, 5e307, in exponent form
        let labels: Vec<String> = ticks(-8e307, 8e307).into_iter().map(|t| t.1).collect();
        assert_eq!(labels, ["-5e307", "0", "5e307"]);
    }

    #[test]
    fn anchors_of_terms_at_the_end_of_the_range_are_finite() {
        let t = Term::Trapezoid {
            a: 1e308,
            b: 1.2e308,
            c: 1.6e308,
            d: 1.7e308,
        };
        // 0.5 · 1.2e308 + 0.5 · 1.6e308 = 1.4e308 (to rounding), where (b + c) / 2
        // overflowed to infinity and the anchor was dropped
        assert!((term_anchor(&t) / 1.4e308 - 1.0).abs() < 1e-15);
        // ordinary values: the same bits as the halved sum
        let t = Term::Trapezoid {
            a: -10.0,
            b: -7.3,
            c: 2.9,
            d: 3.0,
        };
        assert_eq!(term_anchor(&t).to_bits(), (0.5 * (-7.3 + 2.9f64)).to_bits());
    }
}
