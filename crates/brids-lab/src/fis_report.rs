//! Text descriptions of a fuzzy system: what `brids fis check` lists (variables, terms,
//! methods, rule blocks) and the grid table of `brids fis summary`.
//!
//! Numbers are short at any magnitude: exact shortest text ([`Compact`]) in the listing,
//! fixed decimals in the table for ordinary values and exponent form beyond `1e5`.

use crate::LabError;
use crate::plot::decimal;
use brids_fuzzy::{Compact, Defuzzified, Defuzzifier, Evaluator, FuzzySystem, Term, Universe};
use std::fmt::Write as _;
use std::path::Path;

/// The shipped reward system of docs/PAPER.md §6, found by the file lookup (`brids_env::shipped`:
/// `./configs`, the user's config directory, built in); `brids fis summary` reads it when
/// given no file.
pub const SHIPPED_REWARD_FCL: &str = "configs/fis/reward.fcl";

/// `min + width · num / den` of a universe, for grid points: as written where `width ·
/// num` is finite (so ordinary grids keep their bits), with the fraction taken first
/// where it is not (a universe near the ends of the `f64` range).
pub fn grid_point(u: Universe, num: f64, den: f64) -> f64 {
    let w = u.width();
    let p = w * num;
    if p.is_finite() {
        u.min + p / den
    } else {
        u.min + w * (num / den)
    }
}

/// The middle of a universe, without overflow at the ends of the `f64` range (`0.5·min
/// + 0.5·max` equals `0.5·(min + max)` wherever the latter is finite).
pub fn middle(u: Universe) -> f64 {
    0.5 * u.min + 0.5 * u.max
}

fn term_text(t: &Term) -> String {
    let n = |v: &f64| Compact(*v);
    match t {
        Term::Triangle { a, b, c } => format!("triangle({}, {}, {})", n(a), n(b), n(c)),
        Term::Trapezoid { a, b, c, d } => {
            format!("trapezoid({}, {}, {}, {})", n(a), n(b), n(c), n(d))
        }
        Term::Ramp { start, end } => format!("ramp({}, {})", n(start), n(end)),
        Term::Rectangle { start, end } => format!("rectangle({}, {})", n(start), n(end)),
        Term::Points(p) => {
            let pts: Vec<String> = p
                .iter()
                .map(|(x, m)| format!("({}, {})", n(x), n(m)))
                .collect();
            format!("points {}", pts.join(" "))
        }
        Term::Singleton(x) => format!("singleton({})", n(x)),
        Term::Gaussian { mean, sigma } => format!("gaussian(mean {}, sigma {})", n(mean), n(sigma)),
        Term::Bell { a, b, c } => format!("bell({}, {}, {})", n(a), n(b), n(c)),
        Term::Sigmoid { slope, center } => {
            format!("sigmoid(slope {}, center {})", n(slope), n(center))
        }
    }
}

fn method_text(m: Defuzzifier) -> &'static str {
    match m {
        Defuzzifier::Centroid => "centroid (COG)",
        Defuzzifier::CentroidOfSingletons => "centroid of singletons (COGS)",
        Defuzzifier::Bisector => "bisector (COA)",
        Defuzzifier::MeanOfMaximum => "mean of maximum (MM)",
        Defuzzifier::SmallestOfMaximum => "smallest of maximum (LM)",
        Defuzzifier::LargestOfMaximum => "largest of maximum (RM)",
    }
}

/// What `brids fis check FILE` prints for a valid system: a summary line, every
/// variable with its universe and terms, every rule block with its operators.
pub fn check_text(file: &Path, system: &FuzzySystem) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "{}: valid FCL, function block `{}`: {} input(s), {} output(s), {} rule(s)",
        file.display(),
        system.name(),
        system.inputs().len(),
        system.outputs().len(),
        system.rule_count()
    );
    for v in system.inputs() {
        let (lo, hi) = (Compact(v.universe.min), Compact(v.universe.max));
        let _ = writeln!(s, "input  {} in [{lo}, {hi}]", v.name);
        for t in &v.terms {
            let _ = writeln!(s, "    {:<8} {}", t.name, term_text(&t.term));
        }
    }
    for (i, v) in system.outputs().iter().enumerate() {
        let default = match v.default {
            Some(d) => format!("default {} when no rule fires", Compact(d)),
            None => "no default (reports that no rule fired)".into(),
        };
        let exact = if system.output_is_exact(i) {
            "exact"
        } else {
            "adaptive integration"
        };
        let (lo, hi) = (Compact(v.universe.min), Compact(v.universe.max));
        let method = method_text(v.method);
        let _ = writeln!(
            s,
            "output {} in [{lo}, {hi}]: {method}, {exact}, {default}",
            v.name
        );
        for t in &v.terms {
            let _ = writeln!(s, "    {:<8} {}", t.name, term_text(&t.term));
        }
    }
    for b in system.rule_blocks() {
        let _ = writeln!(
            s,
            "rule block {}: {} rule(s), AND {:?}, OR {:?}, implication {:?}, aggregation {:?}",
            b.name,
            b.rules.len(),
            b.and,
            b.or,
            b.implication,
            b.aggregation
        );
    }
    s
}

/// `v` with `decimals` decimals when its magnitude is below 1e5 (or zero), else in
/// exponent form with `decimals − 1` (so that a table of a universe near 1e308 stays a
/// table rather than rows of 309-digit numbers).
pub fn table_number(v: f64, decimals: usize) -> String {
    if v == 0.0 || v.abs() < 1e5 {
        format!("{v:.decimals$}")
    } else {
        format!("{v:.*e}", decimals.saturating_sub(1))
    }
}

/// A grid label: at most two decimals, trailing zeros dropped; exponent form from 1e5.
fn grid_label(v: f64) -> String {
    if v == 0.0 || v.abs() < 1e5 {
        decimal(v, 2)
    } else {
        format!("{v:.1e}")
    }
}

/// Points per axis of the summary table.
const SUMMARY_POINTS: usize = 9;
/// 2^-7: 81 values up to `f64::MAX` times this sum to a finite number.
const SUM_SCALE: f64 = 1.0 / 128.0;

/// The values of the summary grid, row `j` (from the bottom) then column `i`, with
/// their range and mean.
struct SummaryGrid {
    values: Vec<Option<f64>>,
    lo: f64,
    hi: f64,
    mean: f64,
    fired: usize,
}

fn summary_grid(system: &FuzzySystem) -> Result<SummaryGrid, LabError> {
    let ins = system.inputs();
    let n = SUMMARY_POINTS;
    let mut eval = Evaluator::new(system.clone());
    let mut point: Vec<f64> = ins.iter().map(|v| middle(v.universe)).collect();
    let mut values = Vec::with_capacity(n * n);
    // the sum of the values times 2^-7 (exact, and 81 values of any size cannot overflow)
    let (mut lo, mut hi, mut sum, mut fired) = (f64::INFINITY, f64::NEG_INFINITY, 0.0, 0);
    for j in 0..n {
        for i in 0..n {
            point[0] = grid_point(ins[0].universe, i as f64, (n - 1) as f64);
            point[1] = grid_point(ins[1].universe, j as f64, (n - 1) as f64);
            let r = eval
                .evaluate(&point)
                .map_err(|e| LabError::FisInput(e.to_string()))?[0];
            values.push(match r {
                Defuzzified::Value(v) => {
                    (lo, hi, sum, fired) = (lo.min(v), hi.max(v), sum + v * SUM_SCALE, fired + 1);
                    Some(v)
                }
                _ => None,
            });
        }
    }
    let mean = sum / fired.max(1) as f64 / SUM_SCALE;
    Ok(SummaryGrid {
        values,
        lo,
        hi,
        mean,
        fired,
    })
}

/// The table `brids fis summary` prints: the first output over a 9 × 9 grid of the first
/// two inputs (the others at the middle of their universes), rows from the largest
/// value of the second input down, with the range and mean of the values. Columns are 7
/// characters wide, wider when a value needs exponent form.
pub fn summary_text(system: &FuzzySystem) -> Result<String, LabError> {
    let ins = system.inputs();
    if ins.len() < 2 {
        return Err(LabError::FisInput(
            "the summary needs a system with at least two inputs".into(),
        ));
    }
    let (xv, yv, out) = (&ins[0], &ins[1], &system.outputs()[0]);
    let n = SUMMARY_POINTS;
    let g = summary_grid(system)?;
    let label = |u: Universe, k: usize| grid_label(grid_point(u, k as f64, (n - 1) as f64));
    let cells: Vec<String> = g
        .values
        .iter()
        .map(|v| v.map_or_else(|| "-".to_string(), |v| table_number(v, 3)))
        .collect();
    let x_labels: Vec<String> = (0..n).map(|i| label(xv.universe, i)).collect();
    let widest = cells
        .iter()
        .chain(&x_labels)
        .map(String::len)
        .max()
        .unwrap_or(0);
    let w = (widest + 1).max(7);
    let mut s = String::new();
    let others = if ins.len() > 2 {
        " with the other inputs at the middle of their universes"
    } else {
        ""
    };
    let _ = writeln!(
        s,
        "`{}` by `{}` (rows, top = largest) and `{}` (columns){others}",
        out.name, yv.name, xv.name
    );
    let mut header = format!("{:>8} |", format!("{}\\{}", yv.name, xv.name));
    for l in &x_labels {
        let _ = write!(header, "{l:>w$}");
    }
    let _ = writeln!(s, "{header}\n{}", "-".repeat(header.len()));
    for j in (0..n).rev() {
        let mut line = format!("{:>8} |", label(yv.universe, j));
        for c in &cells[j * n..(j + 1) * n] {
            let _ = write!(line, "{c:>w$}");
        }
        let _ = writeln!(s, "{line}");
    }
    let _ = writeln!(s);
    if g.fired > 0 {
        let _ = writeln!(
            s,
            "{} grid points: {} min {}, max {}, mean {}; no rule fired at {}",
            n * n,
            out.name,
            table_number(g.lo, 4),
            table_number(g.hi, 4),
            table_number(g.mean, 4),
            n * n - g.fired
        );
    }
    let _ = writeln!(
        s,
        "More: `brids fis check|eval|surface FILE.fcl`, see docs/FUZZY.md."
    );
    Ok(s)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn table_numbers_stay_short_at_any_magnitude() {
        assert_eq!(table_number(-0.8333333, 3), "-0.833");
        assert_eq!(table_number(0.0, 4), "0.0000");
        assert_eq!(table_number(99_999.0, 3), "99999.000");
        assert_eq!(table_number(1.4e154, 3), "1.40e154");
        assert_eq!(table_number(-1e308, 4), "-1.000e308");
        assert_eq!(grid_label(-7.5e307), "-7.5e307");
        assert_eq!(grid_label(2.5), "2.5");
        assert_eq!(middle(Universe::new(1e308, 1.7e308)), 1.35e308);
        assert_eq!(middle(Universe::new(-10.0, 10.0)), 0.0);
        // 0 + 1e308 · 7 / 8 overflowed in the product; the fraction first: 8.75e307
        assert_eq!(
            grid_point(Universe::new(0.0, 1e308), 7.0, 8.0),
            1e308 * (7.0 / 8.0)
        );
        assert_eq!(grid_point(Universe::new(-10.0, 10.0), 3.0, 8.0), -2.5);
    }
}
