//! The posterior's pair plot: weighted marginal histograms on the diagonal, weighted
//! two-dimensional histograms (shaded by density) below it, the particles above it
//! (opacity by weight), each axis spanning the prior's range (on a log axis for a
//! log-scale prior), the highest-density draw marked, and known true values where
//! given (parameter recovery).

use super::abc::Generation;
use super::priors::{Prior, Scale};
use crate::plot::{Svg, decimal, fixed};

const CELL: f64 = 170.0;
const MARGIN: f64 = 60.0;
const BINS: usize = 20;

/// The pair plot SVG of `g`; `best` is the highest-density particle, `truth` known
/// values (natural units) or none.
pub fn pair_plot(priors: &[Prior], g: &Generation, best: usize, truth: Option<&[f64]>) -> String {
    let d = priors.len();
    let size = MARGIN * 1.5 + CELL * d as f64;
    let mut svg = Svg::new(size, size + 20.0, 11);
    svg.rect(0, 0, fixed(size, 0), fixed(size + 20.0, 0))
        .attr("fill", "white")
        .end();
    svg.text(fixed(size / 2.0, 1), 16)
        .attr("text-anchor", "middle")
        .content(format!(
            "posterior, generation {} ({} particles, ESS {:.0})",
            g.t,
            g.particles.len(),
            g.ess()
        ));
    let pts = g.points();
    let w = g.weight_values();
    // Each point's position in [0, 1] along each prior's internal range.
    let unit: Vec<Vec<f64>> = pts
        .iter()
        .map(|x| {
            priors
                .iter()
                .zip(x)
                .map(|(p, v)| {
                    let (lo, hi) = p.internal_range();
                    ((v - lo) / (hi - lo)).clamp(0.0, 1.0)
                })
                .collect()
        })
        .collect();
    let truth_unit: Option<Vec<f64>> = truth.map(|t| {
        priors
            .iter()
            .zip(t)
            .map(|(p, v)| {
                let (lo, hi) = p.internal_range();
                ((p.to_internal(*v) - lo) / (hi - lo)).clamp(0.0, 1.0)
            })
            .collect()
    });
    for row in 0..d {
        for col in 0..d {
            let x0 = MARGIN + CELL * col as f64;
            let y0 = 30.0 + CELL * row as f64;
            let cell = Cell {
                x0,
                y0,
                s: CELL - 8.0,
            };
            svg.rect(
                fixed(x0, 1),
                fixed(y0, 1),
                fixed(cell.s, 1),
                fixed(cell.s, 1),
            )
            .attr("fill", "none")
            .attr("stroke", "#999")
            .end();
            let get = |k: usize| -> Vec<f64> { unit.iter().map(|u| u[k]).collect() };
            if row == col {
                marginal(&mut svg, &cell, &get(col), &w);
            } else if row > col {
                density2d(&mut svg, &cell, &get(col), &get(row), &w);
            } else {
                scatter(&mut svg, &cell, &get(col), &get(row), &w);
            }
            let mark = |svg: &mut Svg, u: &[f64], color: &str| {
                let (mx, my) = (cell.x(u[col]), cell.y(u[row]));
                if row == col {
                    svg.line(
                        fixed(mx, 1),
                        fixed(y0, 1),
                        fixed(mx, 1),
                        fixed(y0 + cell.s, 1),
                    )
                    .attr("stroke", color)
                    .attr("stroke-width", 1.5)
                    .end();
                } else {
                    svg.el("circle")
                        .attr("cx", fixed(mx, 1))
                        .attr("cy", fixed(my, 1))
                        .attr("r", 4)
                        .attr("fill", "none")
                        .attr("stroke", color)
                        .attr("stroke-width", 1.5)
                        .end();
                }
            };
            mark(&mut svg, &unit[best], "#d62728");
            if let Some(t) = &truth_unit {
                mark(&mut svg, t, "#2ca02c");
            }
        }
        labels(&mut svg, &priors[row], row, d);
    }
    let legend = if truth.is_some() {
        "red: highest-density draw; green: true value"
    } else {
        "red: highest-density draw"
    };
    svg.text(fixed(MARGIN, 1), fixed(size + 12.0, 1))
        .content(legend);
    svg.finish()
}

struct Cell {
    x0: f64,
    y0: f64,
    s: f64,
}

impl Cell {
    fn x(&self, u: f64) -> f64 {
        self.x0 + u * self.s
    }
    fn y(&self, u: f64) -> f64 {
        self.y0 + (1.0 - u) * self.s
    }
}

fn bin(u: f64) -> usize {
    ((u * BINS as f64) as usize).min(BINS - 1)
}

fn marginal(svg: &mut Svg, c: &Cell, u: &[f64], w: &[f64]) {
    let mut h = [0.0; BINS];
    for (v, wi) in u.iter().zip(w) {
        h[bin(*v)] += wi;
    }
    let max = h.iter().copied().fold(0.0, f64::max).max(f64::MIN_POSITIVE);
    let bw = c.s / BINS as f64;
    for (k, v) in h.iter().enumerate() {
        let bh = v / max * (c.s - 4.0);
        svg.rect(
            fixed(c.x0 + k as f64 * bw, 1),
            fixed(c.y0 + c.s - bh, 1),
            fixed(bw, 1),
            fixed(bh, 1),
        )
        .attr("fill", "#1f77b4")
        .end();
    }
}

fn density2d(svg: &mut Svg, c: &Cell, ux: &[f64], uy: &[f64], w: &[f64]) {
    let mut h = vec![0.0; BINS * BINS];
    for ((x, y), wi) in ux.iter().zip(uy).zip(w) {
        h[bin(*y) * BINS + bin(*x)] += wi;
    }
    let max = h.iter().copied().fold(0.0, f64::max).max(f64::MIN_POSITIVE);
    let bw = c.s / BINS as f64;
    for (k, v) in h.iter().enumerate().filter(|(_, v)| **v > 0.0) {
        let (i, j) = (k % BINS, k / BINS);
        svg.rect(
            fixed(c.x0 + i as f64 * bw, 1),
            fixed(c.y0 + c.s - (j + 1) as f64 * bw, 1),
            fixed(bw, 1),
            fixed(bw, 1),
        )
        .attr("fill", "#1f77b4")
        .attr("fill-opacity", decimal(0.1 + 0.9 * v / max, 2))
        .end();
    }
}

fn scatter(svg: &mut Svg, c: &Cell, ux: &[f64], uy: &[f64], w: &[f64]) {
    let max = w.iter().copied().fold(0.0, f64::max).max(f64::MIN_POSITIVE);
    for ((x, y), wi) in ux.iter().zip(uy).zip(w) {
        svg.el("circle")
            .attr("cx", fixed(c.x(*x), 1))
            .attr("cy", fixed(c.y(*y), 1))
            .attr("r", 1.5)
            .attr("fill", "#444")
            .attr("fill-opacity", decimal(0.15 + 0.85 * wi / max, 2))
            .end();
    }
}

/// The parameter's name under its column and beside its row, with its range's ends.
fn labels(svg: &mut Svg, p: &Prior, k: usize, d: usize) {
    let x0 = MARGIN + CELL * k as f64;
    let y_bottom = 30.0 + CELL * d as f64;
    let s = CELL - 8.0;
    let unit = if p.scale == Scale::Log { " (log)" } else { "" };
    svg.text(fixed(x0 + s / 2.0, 1), fixed(y_bottom + 10.0, 1))
        .attr("text-anchor", "middle")
        .content(format!("{}{unit}", p.field));
    svg.text(fixed(x0, 1), fixed(y_bottom + 22.0, 1))
        .content(p.low);
    svg.text(fixed(x0 + s, 1), fixed(y_bottom + 22.0, 1))
        .attr("text-anchor", "end")
        .content(p.high);
    let y0 = 30.0 + CELL * k as f64;
    svg.text(14, fixed(y0 + s / 2.0, 1))
        .attr("text-anchor", "middle")
        .attr(
            "transform",
            format!("rotate(-90 14 {})", fixed(y0 + s / 2.0, 1)),
        )
        .content(&p.field);
}
