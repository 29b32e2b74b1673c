//! `brids fis ...`: check, evaluate and plot FCL fuzzy systems.

use crate::UsageError;
use anyhow::{Context as _, anyhow, bail};
use brids_fuzzy::{
    Defuzzified, Defuzzifier, Evaluator, FuzzySystem, InputVariable, OutputVariable, Term,
};
use brids_lab::plot::{Element, Svg, decimal, fixed};
use clap::Subcommand;
use std::fmt::Write as _;
use std::io::{BufRead, Write};
use std::path::{Path, PathBuf};

/// The reward system shipped with brids (SPEC §6), built in so that the summary runs
/// from any directory.
const REWARD_FCL: &str = include_str!("../../../configs/fis/reward.fcl");

#[derive(Debug, Subcommand)]
pub enum FisCommand {
    /// Validate an FCL file and summarise it (or list every problem).
    Check {
        /// The FCL file.
        file: PathBuf,
    },
    /// Evaluate a system: once with `--input NAME=VALUE ...`, or, without `--input`,
    /// for every row of a CSV on stdin (header: the input names, in any order), writing
    /// the rows with one column per output appended (empty where no rule fired).
    Eval {
        /// The FCL file.
        file: PathBuf,
        /// An input value, `NAME=VALUE`; give every input once.
        #[arg(long = "input", value_name = "NAME=VALUE")]
        inputs: Vec<String>,
    },
    /// Plot one output over a grid of two inputs as an SVG heat map.
    Surface {
        /// The FCL file.
        file: PathBuf,
        /// Where to write the SVG.
        #[arg(long)]
        out: PathBuf,
        /// Input on the horizontal axis (default: the first input).
        #[arg(long)]
        x: Option<String>,
        /// Input on the vertical axis (default: the second input).
        #[arg(long)]
        y: Option<String>,
        /// Output to plot (default: the first output).
        #[arg(long)]
        output: Option<String>,
        /// Value of another input, `NAME=VALUE` (default: the middle of its universe).
        #[arg(long = "fix", value_name = "NAME=VALUE")]
        fixed: Vec<String>,
        /// Grid cells per axis.
        #[arg(long, default_value_t = 100)]
        cells: usize,
    },
    /// Evaluate a system (default: the built-in reward system of SPEC §6) over a grid of
    /// its first two inputs and print a readable table.
    Summary {
        /// The FCL file (default: the built-in reward system).
        file: Option<PathBuf>,
    },
}

pub fn run(cmd: FisCommand) -> anyhow::Result<()> {
    match cmd {
        FisCommand::Check { file } => check(&file),
        FisCommand::Eval { file, inputs } => {
            let system = load(&file)?;
            if inputs.is_empty() {
                let stdin = std::io::stdin();
                let stdout = std::io::stdout();
                eval_csv(system, stdin.lock(), stdout.lock())
            } else {
                eval_once(system, &inputs)
            }
        }
        FisCommand::Surface {
            file,
            out,
            x,
            y,
            output,
            fixed,
            cells,
        } => {
            let system = load(&file)?;
            let svg = surface_svg(
                &system,
                x.as_deref(),
                y.as_deref(),
                output.as_deref(),
                &fixed,
                cells,
            )?;
            std::fs::write(&out, svg).with_context(|| format!("writing {}", out.display()))?;
            println!("wrote {}", out.display());
            Ok(())
        }
        FisCommand::Summary { file } => match file {
            Some(f) => summary(&load(&f)?),
            None => default_summary(),
        },
    }
}

fn usage(e: anyhow::Error) -> anyhow::Error {
    anyhow::Error::new(UsageError(e))
}

fn load(file: &Path) -> anyhow::Result<FuzzySystem> {
    FuzzySystem::from_fcl_file(file).map_err(|e| usage(e.into()))
}

/// What `cargo run --release` printed before the experiments existed: the reward system
/// over a grid, with a summary.
pub fn default_summary() -> anyhow::Result<()> {
    let system = FuzzySystem::from_fcl_str(REWARD_FCL).context("the built-in reward.fcl")?;
    println!("Reward FIS of SPEC §6 (configs/fis/reward.fcl), exact centroid.");
    summary(&system)
}

fn summary(system: &FuzzySystem) -> anyhow::Result<()> {
    let ins = system.inputs();
    if ins.len() < 2 {
        bail!("the summary needs a system with at least two inputs");
    }
    let (xv, yv) = (&ins[0], &ins[1]);
    let out = &system.outputs()[0];
    let n = 9;
    let mut eval = Evaluator::new(system.clone());
    let mut point: Vec<f64> = ins.iter().map(mid).collect();
    let grid = |v: &InputVariable, k: usize| {
        v.universe.min + v.universe.width() * k as f64 / (n - 1) as f64
    };
    println!(
        "`{}` by `{}` (rows, top = largest) and `{}` (columns){}",
        out.name,
        yv.name,
        xv.name,
        if ins.len() > 2 {
            " with the other inputs at the middle of their universes"
        } else {
            ""
        }
    );
    let mut header = format!("{:>8} |", format!("{}\\{}", yv.name, xv.name));
    for i in 0..n {
        let _ = write!(header, "{:>7}", fmt_short(grid(xv, i)));
    }
    println!("{header}");
    println!("{}", "-".repeat(header.len()));
    let (mut lo, mut hi, mut sum, mut count, mut none) =
        (f64::INFINITY, f64::NEG_INFINITY, 0.0, 0, 0);
    for j in (0..n).rev() {
        let mut line = format!("{:>8} |", fmt_short(grid(yv, j)));
        for i in 0..n {
            point[0] = grid(xv, i);
            point[1] = grid(yv, j);
            let r = eval.evaluate(&point)?[0];
            match r {
                Defuzzified::Value(v) => {
                    lo = lo.min(v);
                    hi = hi.max(v);
                    sum += v;
                    count += 1;
                    let _ = write!(line, "{v:>7.3}");
                }
                _ => {
                    none += 1;
                    let _ = write!(line, "{:>7}", "-");
                }
            }
        }
        println!("{line}");
    }
    println!();
    if count > 0 {
        println!(
            "{} grid points: {} min {:.4}, max {:.4}, mean {:.4}; no rule fired at {}",
            n * n,
            out.name,
            lo,
            hi,
            sum / count as f64,
            none
        );
    }
    // time a dense grid to show what an evaluation costs
    let m = 201;
    let start = std::time::Instant::now();
    let mut acc = 0.0;
    for j in 0..m {
        for i in 0..m {
            point[0] = xv.universe.min + xv.universe.width() * i as f64 / (m - 1) as f64;
            point[1] = yv.universe.min + yv.universe.width() * j as f64 / (m - 1) as f64;
            acc += eval.evaluate(&point)?[0].value().unwrap_or(0.0);
        }
    }
    let ns = start.elapsed().as_secs_f64() * 1e9 / (m * m) as f64;
    println!(
        "{} evaluations on a {m}x{m} grid: {:.0} ns each (mean output {:.4})",
        m * m,
        ns,
        acc / (m * m) as f64
    );
    println!("More: `brids fis check|eval|surface FILE.fcl`, see docs/FUZZY.md.");
    Ok(())
}

fn fmt_short(v: f64) -> String {
    decimal(v, 2)
}

fn mid(v: &InputVariable) -> f64 {
    0.5 * (v.universe.min + v.universe.max)
}

fn term_text(t: &Term) -> String {
    match t {
        Term::Triangle { a, b, c } => format!("triangle({a}, {b}, {c})"),
        Term::Trapezoid { a, b, c, d } => format!("trapezoid({a}, {b}, {c}, {d})"),
        Term::Ramp { start, end } => format!("ramp({start}, {end})"),
        Term::Rectangle { start, end } => format!("rectangle({start}, {end})"),
        Term::Points(p) => {
            let pts: Vec<String> = p.iter().map(|(x, m)| format!("({x}, {m})")).collect();
            format!("points {}", pts.join(" "))
        }
        Term::Singleton(x) => format!("singleton({x})"),
        Term::Gaussian { mean, sigma } => format!("gaussian(mean {mean}, sigma {sigma})"),
        Term::Bell { a, b, c } => format!("bell({a}, {b}, {c})"),
        Term::Sigmoid { slope, center } => format!("sigmoid(slope {slope}, center {center})"),
    }
}

fn check(file: &Path) -> anyhow::Result<()> {
    let system = match FuzzySystem::from_fcl_file(file) {
        Ok(s) => s,
        Err(e) => return Err(usage(e.into())),
    };
    println!(
        "{}: valid FCL, function block `{}`: {} input(s), {} output(s), {} rule(s)",
        file.display(),
        system.name(),
        system.inputs().len(),
        system.outputs().len(),
        system.rule_count()
    );
    for v in system.inputs() {
        println!(
            "input  {} in [{}, {}]",
            v.name, v.universe.min, v.universe.max
        );
        for t in &v.terms {
            println!("    {:<8} {}", t.name, term_text(&t.term));
        }
    }
    for (i, v) in system.outputs().iter().enumerate() {
        let method = match v.method {
            Defuzzifier::Centroid => "centroid (COG)",
            Defuzzifier::CentroidOfSingletons => "centroid of singletons (COGS)",
            Defuzzifier::Bisector => "bisector (COA)",
            Defuzzifier::MeanOfMaximum => "mean of maximum (MM)",
            Defuzzifier::SmallestOfMaximum => "smallest of maximum (LM)",
            Defuzzifier::LargestOfMaximum => "largest of maximum (RM)",
        };
        let default = match v.default {
            Some(d) => format!("default {d} when no rule fires"),
            None => "no default (reports that no rule fired)".into(),
        };
        let exact = if system.output_is_exact(i) {
            "exact"
        } else {
            "adaptive integration"
        };
        println!(
            "output {} in [{}, {}]: {method}, {exact}, {default}",
            v.name, v.universe.min, v.universe.max
        );
        for t in &v.terms {
            println!("    {:<8} {}", t.name, term_text(&t.term));
        }
    }
    for b in system.rule_blocks() {
        println!(
            "rule block {}: {} rule(s), AND {:?}, OR {:?}, implication {:?}, aggregation {:?}",
            b.name,
            b.rules.len(),
            b.and,
            b.or,
            b.implication,
            b.aggregation
        );
    }
    Ok(())
}

fn parse_assignment(s: &str) -> anyhow::Result<(&str, f64)> {
    let (name, value) = s
        .split_once('=')
        .ok_or_else(|| usage(anyhow!("`{s}` is not NAME=VALUE")))?;
    let v: f64 = value
        .trim()
        .parse()
        .map_err(|_| usage(anyhow!("`{value}` (for `{name}`) is not a number")))?;
    if v.is_nan() {
        return Err(usage(anyhow!("`{name}` is NaN")));
    }
    Ok((name.trim(), v))
}

fn assign_inputs(
    system: &FuzzySystem,
    items: &[String],
    values: &mut [Option<f64>],
) -> anyhow::Result<()> {
    for item in items {
        let (name, v) = parse_assignment(item)?;
        let i = system.input_index(name).ok_or_else(|| {
            let names: Vec<&str> = system.inputs().iter().map(|v| v.name.as_str()).collect();
            usage(anyhow!(
                "`{name}` is not an input (inputs: {})",
                names.join(", ")
            ))
        })?;
        if values[i].is_some() {
            return Err(usage(anyhow!("input `{name}` is given twice")));
        }
        values[i] = Some(v);
    }
    Ok(())
}

fn eval_once(system: FuzzySystem, items: &[String]) -> anyhow::Result<()> {
    let mut values = vec![None; system.inputs().len()];
    assign_inputs(&system, items, &mut values)?;
    let missing: Vec<&str> = system
        .inputs()
        .iter()
        .zip(&values)
        .filter(|(_, v)| v.is_none())
        .map(|(v, _)| v.name.as_str())
        .collect();
    if !missing.is_empty() {
        return Err(usage(anyhow!(
            "missing --input for: {}",
            missing.join(", ")
        )));
    }
    let x: Vec<f64> = values.into_iter().map(|v| v.unwrap_or(0.0)).collect();
    let mut eval = Evaluator::new(system);
    let results = eval.evaluate(&x)?.to_vec();
    let system = eval.system().clone();
    for (v, &u) in system.inputs().iter().zip(&x) {
        let clamped = v.universe.clamp(u);
        let memberships: Vec<String> = v
            .terms
            .iter()
            .map(|t| format!("{} {}", t.name, round(t.term.membership(clamped))))
            .filter(|s| !s.ends_with(" 0"))
            .collect();
        let note = if clamped != u {
            format!(" (clamped to {clamped})")
        } else {
            String::new()
        };
        println!("{} = {u}{note}: {}", v.name, memberships.join(", "));
    }
    let mut act = Vec::new();
    for (oi, (o, r)) in system.outputs().iter().zip(&results).enumerate() {
        let text = match r {
            Defuzzified::Value(v) => {
                let mut b = String::new();
                write_number(&mut b, *v);
                b
            }
            Defuzzified::Default(v) => format!("{v} (no rule fired; the DEFAULT)"),
            Defuzzified::NoRuleFired => "none: no rule fired and no DEFAULT is set".into(),
        };
        println!("{} = {text}", o.name);
        eval.term_activations(oi, &mut act);
        let parts: Vec<String> = o
            .terms
            .iter()
            .zip(&act)
            .filter(|(_, a)| **a > 0.0)
            .map(|(t, a)| format!("{} {}", t.name, round(*a)))
            .collect();
        if !parts.is_empty() {
            println!("    activated: {}", parts.join(", "));
        }
    }
    Ok(())
}

/// The shortest text that reads back as exactly `v`: positional for ordinary
/// magnitudes, scientific below 1e-5 and from 1e16 (where positional text runs long).
fn write_number(buf: &mut String, v: f64) {
    let a = v.abs();
    if a != 0.0 && !(1e-5..1e16).contains(&a) {
        let _ = write!(buf, "{v:e}");
    } else {
        let _ = write!(buf, "{v}");
    }
}

fn round(v: f64) -> f64 {
    (v * 1e6).round() / 1e6
}

/// Streams CSV rows through the system: header = the input names (any order), output =
/// each input row followed by one column per output (empty where no rule fired).
pub fn eval_csv(
    system: FuzzySystem,
    input: impl BufRead,
    output: impl Write,
) -> anyhow::Result<()> {
    let mut reader = csv::ReaderBuilder::new()
        .has_headers(true)
        .trim(csv::Trim::All)
        .from_reader(input);
    let header = reader
        .byte_headers()
        .context("reading the CSV header")?
        .clone();
    let n = system.inputs().len();
    let mut column_of = vec![usize::MAX; n];
    for (c, name) in header.iter().enumerate() {
        let name = String::from_utf8_lossy(name);
        match system.input_index(&name) {
            Some(i) if column_of[i] == usize::MAX => column_of[i] = c,
            Some(_) => {
                return Err(usage(anyhow!(
                    "column `{name}` appears twice in the CSV header"
                )));
            }
            None => {
                let names: Vec<&str> = system.inputs().iter().map(|v| v.name.as_str()).collect();
                return Err(usage(anyhow!(
                    "CSV column `{name}` is not an input (inputs: {})",
                    names.join(", ")
                )));
            }
        }
    }
    let missing: Vec<&str> = system
        .inputs()
        .iter()
        .zip(&column_of)
        .filter(|(_, c)| **c == usize::MAX)
        .map(|(v, _)| v.name.as_str())
        .collect();
    if !missing.is_empty() {
        return Err(usage(anyhow!(
            "the CSV header lacks input column(s): {}",
            missing.join(", ")
        )));
    }
    let mut writer =
        csv::WriterBuilder::new().from_writer(std::io::BufWriter::with_capacity(1 << 16, output));
    let mut out_header = header.clone();
    for o in system.outputs() {
        out_header.push_field(o.name.as_bytes());
    }
    writer.write_byte_record(&out_header)?;
    let mut eval = Evaluator::new(system);
    let mut record = csv::ByteRecord::new();
    let mut x = vec![0.0; n];
    let mut out = csv::ByteRecord::new();
    let mut buf = String::new();
    let mut row = 1usize;
    while reader
        .read_byte_record(&mut record)
        .context("reading the CSV")?
    {
        row += 1;
        for (i, &c) in column_of.iter().enumerate() {
            let field = record.get(c).unwrap_or(b"");
            let text = std::str::from_utf8(field).unwrap_or("");
            x[i] = match text.parse::<f64>() {
                Ok(v) if !v.is_nan() => v,
                _ => {
                    return Err(usage(anyhow!(
                        "CSV line {row}: `{}` for `{}` is not a number",
                        String::from_utf8_lossy(field),
                        eval.system().inputs()[i].name
                    )));
                }
            };
        }
        let results = eval.evaluate(&x)?;
        out.clear();
        for f in record.iter() {
            out.push_field(f);
        }
        for r in results {
            buf.clear();
            if let Defuzzified::Value(v) = r {
                write_number(&mut buf, *v);
            }
            out.push_field(buf.as_bytes());
        }
        writer.write_byte_record(&out)?;
    }
    writer.flush()?;
    Ok(())
}

// ---------------------------------------------------------------- surface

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

/// Where a term is "at home": the middle of its core (membership 1) or its centre.
fn term_anchor(t: &Term) -> f64 {
    match t {
        Term::Triangle { b, .. } => *b,
        Term::Trapezoid { b, c, .. } => 0.5 * (b + c),
        Term::Ramp { end, .. } => *end,
        Term::Rectangle { start, end } => 0.5 * (start + end),
        Term::Points(p) => {
            let top = p.iter().map(|q| q.1).fold(0.0, f64::max);
            let xs: Vec<f64> = p.iter().filter(|q| q.1 == top).map(|q| q.0).collect();
            0.5 * (xs[0] + xs[xs.len() - 1])
        }
        Term::Singleton(x) => *x,
        Term::Gaussian { mean, .. } => *mean,
        Term::Bell { c, .. } => *c,
        Term::Sigmoid { slope, center } => center + 2.0 / slope,
    }
}

/// Round tick positions in `[lo, hi]`, with their labels.
fn nice_ticks(lo: f64, hi: f64) -> Vec<(f64, String)> {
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
            (v, decimal(v, decimals))
        })
        .collect()
}

pub fn surface_svg(
    system: &FuzzySystem,
    x: Option<&str>,
    y: Option<&str>,
    output: Option<&str>,
    fixed: &[String],
    cells: usize,
) -> anyhow::Result<String> {
    let ins = system.inputs();
    if ins.len() < 2 {
        return Err(usage(anyhow!(
            "a surface needs a system with at least two inputs"
        )));
    }
    if !(2..=1000).contains(&cells) {
        return Err(usage(anyhow!("--cells must be in 2..=1000, got {cells}")));
    }
    let pick_in = |name: Option<&str>, default: usize| -> anyhow::Result<usize> {
        match name {
            None => Ok(default),
            Some(n) => system
                .input_index(n)
                .ok_or_else(|| usage(anyhow!("`{n}` is not an input"))),
        }
    };
    let xi = pick_in(x, 0)?;
    let yi = pick_in(y, if xi == 1 { 0 } else { 1 })?;
    if xi == yi {
        return Err(usage(anyhow!("--x and --y name the same input")));
    }
    let oi = match output {
        None => 0,
        Some(n) => system
            .output_index(n)
            .ok_or_else(|| usage(anyhow!("`{n}` is not an output")))?,
    };
    let mut values: Vec<Option<f64>> = vec![None; ins.len()];
    assign_inputs(system, fixed, &mut values)?;
    let mut point: Vec<f64> = ins
        .iter()
        .zip(&values)
        .map(|(v, f)| f.unwrap_or_else(|| mid(v)))
        .collect();
    let (xv, yv, ov) = (&ins[xi], &ins[yi], &system.outputs()[oi]);
    let mut eval = Evaluator::new(system.clone());
    let mut grid = vec![None; cells * cells];
    for j in 0..cells {
        for i in 0..cells {
            // cell centres
            point[xi] = xv.universe.min + xv.universe.width() * (i as f64 + 0.5) / cells as f64;
            point[yi] = yv.universe.min + yv.universe.width() * (j as f64 + 0.5) / cells as f64;
            grid[j * cells + i] = match eval.evaluate(&point)?[oi] {
                Defuzzified::Value(v) => Some(v),
                _ => None,
            };
        }
    }
    Ok(render_svg(xv, yv, ov, &grid, cells, ins, &point, xi, yi))
}

#[allow(clippy::too_many_arguments)]
fn render_svg(
    xv: &InputVariable,
    yv: &InputVariable,
    ov: &OutputVariable,
    grid: &[Option<f64>],
    cells: usize,
    ins: &[InputVariable],
    point: &[f64],
    xi: usize,
    yi: usize,
) -> String {
    let (left, top, size) = (90.0, 60.0, 500.0);
    let bar_x = left + size + 60.0;
    let width = bar_x + 150.0;
    let height = top + size + 110.0;
    let cell = size / cells as f64;
    let (olo, ohi) = (ov.universe.min, ov.universe.max);
    let norm = |v: f64| (v - olo) / (ohi - olo);
    let px = |u: f64| left + (u - xv.universe.min) / xv.universe.width() * size;
    let py = |u: f64| top + size - (u - yv.universe.min) / yv.universe.width() * size;
    // Computed positions with two decimals; round ones as they are (`500`).
    let f2 = |v: f64| fixed(v, 2);
    let hex = |(r, g, b): (u8, u8, u8)| format!("#{r:02x}{g:02x}{b:02x}");
    let mut s = Svg::new(width, height, 13);
    s.el("rect")
        .attr("width", "100%")
        .attr("height", "100%")
        .attr("fill", "white")
        .end();
    let others: Vec<String> = ins
        .iter()
        .enumerate()
        .filter(|(k, _)| *k != xi && *k != yi)
        .map(|(k, v)| format!("{} = {}", v.name, point[k]))
        .collect();
    let title = if others.is_empty() {
        format!("{} over {} and {}", ov.name, xv.name, yv.name)
    } else {
        format!(
            "{} over {} and {} ({})",
            ov.name,
            xv.name,
            yv.name,
            others.join(", ")
        )
    };
    s.text(left + size / 2.0, 30)
        .attr("text-anchor", "middle")
        .attr("font-size", 16)
        .content(title);
    // cells, one rect per run of equal colour in a row
    s.el("g").attr("shape-rendering", "crispEdges").open();
    for j in 0..cells {
        let yy = top + size - (j + 1) as f64 * cell;
        let mut i = 0;
        while i < cells {
            let c = grid[j * cells + i].map(|v| colour(norm(v)));
            let mut k = i + 1;
            while k < cells && grid[j * cells + k].map(|v| colour(norm(v))) == c {
                k += 1;
            }
            let fill = c.map_or_else(|| "#d0d0d0".into(), hex);
            s.rect(
                f2(left + i as f64 * cell),
                f2(yy),
                f2((k - i) as f64 * cell + 0.05),
                f2(cell + 0.05),
            )
            .attr("fill", fill)
            .end();
            i = k;
        }
    }
    s.close("g");
    s.rect(left, top, size, size)
        .attr("fill", "none")
        .attr("stroke", "black")
        .end();
    // term anchors: dashed guides and names along both axes
    for t in &xv.terms {
        let a = term_anchor(&t.term);
        if a >= xv.universe.min && a <= xv.universe.max {
            let x = f2(px(a));
            guide(s.line(x, top, x, top + size));
            term_name(s.text(x, top - 8.0).attr("text-anchor", "middle"), &t.name);
        }
    }
    for t in &yv.terms {
        let a = term_anchor(&t.term);
        if a >= yv.universe.min && a <= yv.universe.max {
            let y = f2(py(a));
            guide(s.line(left, y, left + size, y));
            let e = s.text(left + size + 6.0, f2(py(a) + 4.0));
            term_name(e.attr("text-anchor", "start"), &t.name);
        }
    }
    // axes
    for (v, label) in nice_ticks(xv.universe.min, xv.universe.max) {
        let x = f2(px(v));
        s.line(x, top + size, x, top + size + 6.0)
            .attr("stroke", "black")
            .end_inline();
        s.text(x, top + size + 21.0)
            .attr("text-anchor", "middle")
            .content(label);
    }
    for (v, label) in nice_ticks(yv.universe.min, yv.universe.max) {
        let y = f2(py(v));
        s.line(left - 6.0, y, left, y)
            .attr("stroke", "black")
            .end_inline();
        s.text(left - 9.0, f2(py(v) + 4.0))
            .attr("text-anchor", "end")
            .content(label);
    }
    s.text(left + size / 2.0, top + size + 45.0)
        .attr("text-anchor", "middle")
        .attr("font-size", 15)
        .content(&xv.name);
    let (lx, ly) = (left - 55.0, top + size / 2.0);
    s.text(lx, ly)
        .attr("text-anchor", "middle")
        .attr("font-size", 15)
        .attr("transform", format_args!("rotate(-90 {lx} {ly})"))
        .content(&yv.name);
    // colour bar
    let bar_w = 24.0;
    let steps = 100;
    s.el("g").attr("shape-rendering", "crispEdges").open();
    for k in 0..steps {
        s.rect(
            bar_x,
            f2(top + size - (k + 1) as f64 * size / steps as f64),
            bar_w,
            f2(size / steps as f64 + 0.05),
        )
        .attr("fill", hex(colour((k as f64 + 0.5) / steps as f64)))
        .end();
    }
    s.close("g");
    s.rect(bar_x, top, bar_w, size)
        .attr("fill", "none")
        .attr("stroke", "black")
        .end();
    let by = |v: f64| top + size - norm(v) * size;
    for (v, label) in nice_ticks(olo, ohi) {
        let y = f2(by(v));
        s.line(bar_x + bar_w, y, bar_x + bar_w + 5.0, y)
            .attr("stroke", "black")
            .end_inline();
        s.text(bar_x + bar_w + 8.0, f2(by(v) + 4.0)).content(label);
    }
    for t in &ov.terms {
        let a = term_anchor(&t.term);
        if a >= olo && a <= ohi {
            term_name(s.text(bar_x + bar_w + 55.0, f2(by(a) + 4.0)), &t.name);
        }
    }
    s.text(bar_x + bar_w / 2.0, top - 25.0)
        .attr("text-anchor", "middle")
        .attr("font-size", 15)
        .content(&ov.name);
    if grid.iter().any(|v| v.is_none()) {
        s.rect(bar_x, top + size + 30.0, bar_w, 14)
            .attr("fill", "#d0d0d0")
            .attr("stroke", "black")
            .end_inline();
        s.text(bar_x + bar_w + 8.0, top + size + 42.0)
            .content("no rule fired");
    }
    s.finish()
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
    fn surface_ticks_pick_a_round_step_and_label_it_short() {
        // [0, 0.003]: span / 5 = 0.0006, magnitude 1e-4; steps 1, 2, 2.5 (× 1e-4) give
        // 30, 15, 12 intervals (more than 6), 5e-4 gives 6: step 0.0005, shown with
        // −floor(log10 5e-4) + 1 = 5 decimals, then trimmed.
        let labels: Vec<String> = nice_ticks(0.0, 0.003).into_iter().map(|t| t.1).collect();
        assert_eq!(
            labels,
            ["0", "0.0005", "0.001", "0.0015", "0.002", "0.0025", "0.003"]
        );
        // [−10, 10]: steps 1, 2, 2.5 give 20, 10, 8 intervals; 5 gives 4: −10 … 10.
        let ticks = nice_ticks(-10.0, 10.0);
        assert_eq!(
            ticks,
            [-10.0, -5.0, 0.0, 5.0, 10.0].map(|v| (v, decimal(v, 1)))
        );
        assert_eq!(ticks[0].1, "-10");
    }
}
