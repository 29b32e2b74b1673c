//! Evaluating a fuzzy system for `brids fis eval`: once at named inputs, reported with
//! memberships and activations; for every row of a CSV table, streamed; and over a dense
//! grid, timed (what `--timing` prints).
//!
//! Numbers are written as the shortest text that reads back exactly
//! ([`brids_fuzzy::Compact`]), so the CSV output is deterministic and lossless.

use crate::LabError;
use crate::fis_report::{grid_point, middle};
use brids_fuzzy::{Compact, Defuzzified, Evaluator, FuzzySystem};
use std::fmt::Write as _;
use std::io::{BufRead, Write};
use std::time::Instant;

fn bad(message: String) -> LabError {
    LabError::FisInput(message)
}

/// Splits `NAME=VALUE` (spaces around either are ignored); NaN is refused.
pub fn parse_assignment(s: &str) -> Result<(&str, f64), LabError> {
    let (name, value) = s
        .split_once('=')
        .ok_or_else(|| bad(format!("`{s}` is not NAME=VALUE")))?;
    let v: f64 = value
        .trim()
        .parse()
        .map_err(|_| bad(format!("`{value}` (for `{name}`) is not a number")))?;
    if v.is_nan() {
        return Err(bad(format!("`{name}` is NaN")));
    }
    Ok((name.trim(), v))
}

fn input_names(system: &FuzzySystem) -> String {
    let names: Vec<&str> = system.inputs().iter().map(|v| v.name.as_str()).collect();
    names.join(", ")
}

/// The values `items` (`NAME=VALUE`, each input at most once) give the system's inputs,
/// in input order; `None` for inputs not named.
pub fn assign_inputs(system: &FuzzySystem, items: &[String]) -> Result<Vec<Option<f64>>, LabError> {
    let mut values = vec![None; system.inputs().len()];
    for item in items {
        let (name, v) = parse_assignment(item)?;
        let i = system.input_index(name).ok_or_else(|| {
            bad(format!(
                "`{name}` is not an input (inputs: {})",
                input_names(system)
            ))
        })?;
        if values[i].is_some() {
            return Err(bad(format!("input `{name}` is given twice")));
        }
        values[i] = Some(v);
    }
    Ok(values)
}

/// Membership degrees and activations, shown to six decimals.
fn round6(v: f64) -> f64 {
    (v * 1e6).round() / 1e6
}

/// Evaluates `system` once at `items` (`NAME=VALUE`, every input once) and describes it:
/// each input with its non-zero memberships (and the value it was clamped to, if any),
/// then each output's value and the terms that were activated.
pub fn eval_once(system: &FuzzySystem, items: &[String]) -> Result<String, LabError> {
    let values = assign_inputs(system, items)?;
    let missing: Vec<&str> = system
        .inputs()
        .iter()
        .zip(&values)
        .filter(|(_, v)| v.is_none())
        .map(|(v, _)| v.name.as_str())
        .collect();
    if !missing.is_empty() {
        return Err(bad(format!("missing --input for: {}", missing.join(", "))));
    }
    let x: Vec<f64> = values.into_iter().map(|v| v.unwrap_or(0.0)).collect();
    let mut eval = Evaluator::new(system.clone());
    let results = eval.evaluate(&x).map_err(|e| bad(e.to_string()))?.to_vec();
    let mut text = String::new();
    for (v, &u) in system.inputs().iter().zip(&x) {
        let clamped = v.universe.clamp(u);
        let memberships: Vec<String> = v
            .terms
            .iter()
            .map(|t| format!("{} {}", t.name, Compact(round6(t.term.membership(clamped)))))
            .filter(|s| !s.ends_with(" 0"))
            .collect();
        let note = if clamped != u {
            format!(" (clamped to {})", Compact(clamped))
        } else {
            String::new()
        };
        let _ = writeln!(
            text,
            "{} = {}{note}: {}",
            v.name,
            Compact(u),
            memberships.join(", ")
        );
    }
    let mut act = Vec::new();
    for (oi, (o, r)) in system.outputs().iter().zip(&results).enumerate() {
        let value = match r {
            Defuzzified::Value(v) => Compact(*v).to_string(),
            Defuzzified::Default(v) => format!("{} (no rule fired; the DEFAULT)", Compact(*v)),
            Defuzzified::NoRuleFired => "none: no rule fired and no DEFAULT is set".into(),
        };
        let _ = writeln!(text, "{} = {value}", o.name);
        eval.term_activations(oi, &mut act);
        let parts: Vec<String> = o
            .terms
            .iter()
            .zip(&act)
            .filter(|(_, a)| **a > 0.0)
            .map(|(t, a)| format!("{} {}", t.name, Compact(round6(*a))))
            .collect();
        if !parts.is_empty() {
            let _ = writeln!(text, "    activated: {}", parts.join(", "));
        }
    }
    Ok(text)
}

/// For each input, the CSV column that holds it: the header names the inputs, each once,
/// in any order, and nothing else.
fn input_columns(system: &FuzzySystem, header: &csv::ByteRecord) -> Result<Vec<usize>, LabError> {
    let mut column_of = vec![usize::MAX; system.inputs().len()];
    for (c, name) in header.iter().enumerate() {
        let name = String::from_utf8_lossy(name);
        match system.input_index(&name) {
            Some(i) if column_of[i] == usize::MAX => column_of[i] = c,
            Some(_) => {
                return Err(bad(format!(
                    "column `{name}` appears twice in the CSV header"
                )));
            }
            None => {
                return Err(bad(format!(
                    "CSV column `{name}` is not an input (inputs: {})",
                    input_names(system)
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
        return Err(bad(format!(
            "the CSV header lacks input column(s): {}",
            missing.join(", ")
        )));
    }
    Ok(column_of)
}

/// A CSV error on reading: the stream's own failure, or a malformed table.
fn read_error(e: csv::Error) -> LabError {
    if e.is_io_error() {
        match e.into_kind() {
            csv::ErrorKind::Io(source) => LabError::ReadInput { source },
            other => bad(format!("reading the CSV: {other:?}")),
        }
    } else {
        bad(format!("reading the CSV: {e}"))
    }
}

/// A CSV error on writing: always the stream's (the records are well formed).
fn write_error(e: csv::Error) -> LabError {
    match e.into_kind() {
        csv::ErrorKind::Io(source) => LabError::WriteOutput { source },
        other => LabError::WriteOutput {
            source: std::io::Error::other(format!("{other:?}")),
        },
    }
}

/// Streams CSV rows through the system: the header names the inputs (any order); each
/// row is written back followed by one column per output (empty where no rule fired and
/// there is no DEFAULT). Returns the number of rows evaluated.
pub fn eval_csv(
    system: &FuzzySystem,
    input: impl BufRead,
    output: impl Write,
) -> Result<usize, LabError> {
    let mut reader = csv::ReaderBuilder::new()
        .has_headers(true)
        .trim(csv::Trim::All)
        .from_reader(input);
    let header = reader.byte_headers().map_err(read_error)?.clone();
    let column_of = input_columns(system, &header)?;
    let mut writer =
        csv::WriterBuilder::new().from_writer(std::io::BufWriter::with_capacity(1 << 16, output));
    let mut out_header = header;
    for o in system.outputs() {
        out_header.push_field(o.name.as_bytes());
    }
    writer.write_byte_record(&out_header).map_err(write_error)?;
    let mut eval = Evaluator::new(system.clone());
    let (mut record, mut out) = (csv::ByteRecord::new(), csv::ByteRecord::new());
    let mut x = vec![0.0; column_of.len()];
    let mut buf = String::new();
    let mut rows = 0usize;
    while reader.read_byte_record(&mut record).map_err(read_error)? {
        rows += 1;
        for (i, &c) in column_of.iter().enumerate() {
            let field = record.get(c).unwrap_or(b"");
            x[i] = match std::str::from_utf8(field).map(str::parse::<f64>) {
                Ok(Ok(v)) if !v.is_nan() => v,
                _ => {
                    let line = record.position().map_or(rows as u64 + 1, |p| p.line());
                    return Err(bad(format!(
                        "CSV line {line}: `{}` for `{}` is not a number",
                        String::from_utf8_lossy(field),
                        system.inputs()[i].name
                    )));
                }
            };
        }
        let results = eval.evaluate(&x).map_err(|e| bad(e.to_string()))?;
        out.clear();
        for f in record.iter() {
            out.push_field(f);
        }
        for r in results {
            buf.clear();
            if let Defuzzified::Value(v) = r {
                let _ = write!(buf, "{}", Compact(*v));
            }
            out.push_field(buf.as_bytes());
        }
        writer.write_byte_record(&out).map_err(write_error)?;
    }
    writer
        .flush()
        .map_err(|source| LabError::WriteOutput { source })?;
    Ok(rows)
}

/// What one dense grid of evaluations cost.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GridTiming {
    /// Evaluations made.
    pub evaluations: usize,
    /// Wall-clock time per evaluation, ns (varies between runs and machines).
    pub ns_per_evaluation: f64,
    /// The mean of the first output over the grid (0 where no rule fired and there is no
    /// default); computed so that the loop cannot be optimised away.
    pub mean_output: f64,
}

/// Evaluates the system on a `points × points` grid of its first two inputs (the others
/// at the middle of their universes) and times it.
pub fn time_grid(system: &FuzzySystem, points: usize) -> Result<GridTiming, LabError> {
    let ins = system.inputs();
    if ins.len() < 2 || points < 2 {
        return Err(bad("timing needs two inputs and two points per axis".into()));
    }
    let (xu, yu) = (ins[0].universe, ins[1].universe);
    let mut point: Vec<f64> = ins.iter().map(|v| middle(v.universe)).collect();
    let mut eval = Evaluator::new(system.clone());
    let evaluations = points * points;
    // the sum times a power of two at most 1/evaluations: exact, and never infinite
    let scale = 1.0 / evaluations.next_power_of_two() as f64;
    let start = Instant::now();
    let mut acc = 0.0;
    for j in 0..points {
        for i in 0..points {
            point[0] = grid_point(xu, i as f64, (points - 1) as f64);
            point[1] = grid_point(yu, j as f64, (points - 1) as f64);
            let r = eval.evaluate(&point).map_err(|e| bad(e.to_string()))?;
            acc += r[0].value().unwrap_or(0.0) * scale;
        }
    }
    Ok(GridTiming {
        evaluations,
        ns_per_evaluation: start.elapsed().as_secs_f64() * 1e9 / evaluations as f64,
        mean_output: acc / evaluations as f64 / scale,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn reward() -> FuzzySystem {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../..")
            .join(crate::fis_report::SHIPPED_REWARD_FCL);
        FuzzySystem::from_fcl_file(&path).unwrap()
    }

    /// A stream that refuses every write with `kind`.
    struct Refusing(std::io::ErrorKind);

    impl Write for Refusing {
        fn write(&mut self, _: &[u8]) -> std::io::Result<usize> {
            Err(self.0.into())
        }
        fn flush(&mut self) -> std::io::Result<()> {
            Err(self.0.into())
        }
    }

    #[test]
    fn a_failed_output_keeps_its_io_kind() {
        // the command line tells a closed pipe (quiet) from a full disk (exit 1) by it
        for kind in [
            std::io::ErrorKind::BrokenPipe,
            std::io::ErrorKind::StorageFull,
        ] {
            match eval_csv(&reward(), &b"d,e\n1,2\n"[..], Refusing(kind)) {
                Err(LabError::WriteOutput { source }) => assert_eq!(source.kind(), kind),
                other => panic!("{other:?}"),
            }
        }
    }

    #[test]
    fn csv_rows_come_back_with_exact_outputs() {
        // d = 4, e = -2: -7/22 (brids-fuzzy's hand-computed case, to rounding), written
        // as the shortest text that reads back as the engine's value
        let mut out = Vec::new();
        let rows = eval_csv(&reward(), &b"e,d\n-2,4\n"[..], &mut out).unwrap();
        assert_eq!(rows, 1);
        let text = String::from_utf8(out).unwrap();
        let value: f64 = text
            .strip_prefix("e,d,reward\n-2,4,")
            .unwrap()
            .trim_end()
            .parse()
            .unwrap();
        assert!((value + 7.0 / 22.0).abs() < 1e-15, "{text}");
        let engine = Evaluator::new(reward()).evaluate(&[4.0, -2.0]).unwrap()[0];
        assert_eq!(engine.value().unwrap().to_bits(), value.to_bits());
    }

    #[test]
    fn assignments_are_parsed_or_refused_by_name() {
        assert_eq!(parse_assignment(" d = 4.5").unwrap(), ("d", 4.5));
        for (bad, why) in [
            ("d", "not NAME=VALUE"),
            ("d=x", "not a number"),
            ("d=NaN", "NaN"),
        ] {
            let e = parse_assignment(bad).unwrap_err().to_string();
            assert!(e.contains(why), "{bad}: {e}");
        }
        let values = assign_inputs(&reward(), &["e=1".into()]).unwrap();
        assert_eq!(values, [None, Some(1.0)]);
        let e = assign_inputs(&reward(), &["q=1".into()])
            .unwrap_err()
            .to_string();
        assert_eq!(e, "`q` is not an input (inputs: d, e)");
    }
}
