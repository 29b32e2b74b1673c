//! IEC 61131-7 Fuzzy Control Language: reader and canonical writer.
//!
//! Keywords are case-insensitive; names are case-sensitive. Comments: `(* ... *)`,
//! `/* ... */` and `// ...` to the end of the line. See `docs/FUZZY.md` for the dialect.

use crate::error::{FuzzyError, Location, Problem};
use crate::spec::*;
use crate::system::SourceMap;
use crate::term::Term;
use std::fmt::Write as _;

#[derive(Debug, Clone, PartialEq)]
enum Tok {
    Ident(String),
    /// A number and its source text.
    Num(f64, String),
    Assign,
    Colon,
    Semi,
    LParen,
    RParen,
    Comma,
    DotDot,
    Eof,
}

impl Tok {
    fn describe(&self) -> String {
        match self {
            Tok::Ident(s) => format!("`{s}`"),
            Tok::Num(_, s) => format!("number `{s}`"),
            Tok::Assign => "`:=`".into(),
            Tok::Colon => "`:`".into(),
            Tok::Semi => "`;`".into(),
            Tok::LParen => "`(`".into(),
            Tok::RParen => "`)`".into(),
            Tok::Comma => "`,`".into(),
            Tok::DotDot => "`..`".into(),
            Tok::Eof => "end of file".into(),
        }
    }
}

fn err(loc: Location, message: impl Into<String>) -> FuzzyError {
    FuzzyError::Parse {
        file: None,
        line: loc.line,
        column: loc.column,
        message: message.into(),
    }
}

fn lex(text: &str) -> Result<Vec<(Tok, Location)>, FuzzyError> {
    let chars: Vec<char> = text.chars().collect();
    let mut out = Vec::new();
    let (mut i, mut line, mut col) = (0usize, 1usize, 1usize);
    let advance = |i: &mut usize, line: &mut usize, col: &mut usize, n: usize| {
        for _ in 0..n {
            if *i < chars.len() {
                if chars[*i] == '\n' {
                    *line += 1;
                    *col = 1;
                } else {
                    *col += 1;
                }
                *i += 1;
            }
        }
    };
    while i < chars.len() {
        let c = chars[i];
        let next = chars.get(i + 1).copied();
        let loc = Location { line, column: col };
        if c.is_whitespace() {
            advance(&mut i, &mut line, &mut col, 1);
        } else if (c == '(' && next == Some('*')) || (c == '/' && next == Some('*')) {
            let close = if c == '(' { ')' } else { '/' };
            advance(&mut i, &mut line, &mut col, 2);
            loop {
                if i >= chars.len() {
                    return Err(err(loc, "comment is not closed"));
                }
                if chars[i] == '*' && chars.get(i + 1) == Some(&close) {
                    advance(&mut i, &mut line, &mut col, 2);
                    break;
                }
                advance(&mut i, &mut line, &mut col, 1);
            }
        } else if c == '/' && next == Some('/') {
            while i < chars.len() && chars[i] != '\n' {
                advance(&mut i, &mut line, &mut col, 1);
            }
        } else if c.is_ascii_alphabetic() || c == '_' {
            let start = i;
            while i < chars.len() && (chars[i].is_ascii_alphanumeric() || chars[i] == '_') {
                advance(&mut i, &mut line, &mut col, 1);
            }
            out.push((Tok::Ident(chars[start..i].iter().collect()), loc));
        } else if c.is_ascii_digit()
            || ((c == '-' || c == '+' || c == '.')
                && next.is_some_and(|n| n.is_ascii_digit() || (n == '.' && c != '.')))
        {
            let start = i;
            let mut j = i;
            if chars[j] == '-' || chars[j] == '+' {
                j += 1;
            }
            while j < chars.len() && chars[j].is_ascii_digit() {
                j += 1;
            }
            if j < chars.len() && chars[j] == '.' && chars.get(j + 1) != Some(&'.') {
                j += 1;
                while j < chars.len() && chars[j].is_ascii_digit() {
                    j += 1;
                }
            }
            if j < chars.len() && (chars[j] == 'e' || chars[j] == 'E') {
                let mut k = j + 1;
                if k < chars.len() && (chars[k] == '-' || chars[k] == '+') {
                    k += 1;
                }
                if k < chars.len() && chars[k].is_ascii_digit() {
                    while k < chars.len() && chars[k].is_ascii_digit() {
                        k += 1;
                    }
                    j = k;
                }
            }
            let raw: String = chars[start..j].iter().collect();
            advance(&mut i, &mut line, &mut col, j - start);
            match raw.parse::<f64>() {
                Ok(v) if v.is_finite() => out.push((Tok::Num(v, raw), loc)),
                _ => return Err(err(loc, format!("`{raw}` is not a finite number"))),
            }
        } else {
            let (tok, n) = match (c, next) {
                (':', Some('=')) => (Tok::Assign, 2),
                (':', _) => (Tok::Colon, 1),
                (';', _) => (Tok::Semi, 1),
                ('(', _) => (Tok::LParen, 1),
                (')', _) => (Tok::RParen, 1),
                (',', _) => (Tok::Comma, 1),
                ('.', Some('.')) => (Tok::DotDot, 2),
                _ => return Err(err(loc, format!("unexpected character `{c}`"))),
            };
            advance(&mut i, &mut line, &mut col, n);
            out.push((tok, loc));
        }
    }
    out.push((Tok::Eof, Location { line, column: col }));
    Ok(out)
}

struct Parser {
    toks: Vec<(Tok, Location)>,
    pos: usize,
}

impl Parser {
    fn peek(&self) -> &Tok {
        &self.toks[self.pos.min(self.toks.len() - 1)].0
    }
    fn loc(&self) -> Location {
        self.toks[self.pos.min(self.toks.len() - 1)].1
    }
    fn bump(&mut self) -> Tok {
        let t = self.peek().clone();
        if self.pos < self.toks.len() - 1 {
            self.pos += 1;
        }
        t
    }
    fn is_kw(&self, kw: &str) -> bool {
        matches!(self.peek(), Tok::Ident(s) if s.eq_ignore_ascii_case(kw))
    }
    fn expect_kw(&mut self, kw: &str) -> Result<(), FuzzyError> {
        if self.is_kw(kw) {
            self.bump();
            Ok(())
        } else {
            Err(err(
                self.loc(),
                format!("expected `{kw}`, found {}", self.peek().describe()),
            ))
        }
    }
    fn expect(&mut self, t: Tok) -> Result<(), FuzzyError> {
        if *self.peek() == t {
            self.bump();
            Ok(())
        } else {
            Err(err(
                self.loc(),
                format!(
                    "expected {}, found {}",
                    t.describe(),
                    self.peek().describe()
                ),
            ))
        }
    }
    fn name(&mut self, what: &str) -> Result<(String, Location), FuzzyError> {
        let loc = self.loc();
        match self.peek().clone() {
            Tok::Ident(s)
                if !crate::system::RESERVED
                    .iter()
                    .any(|r| r.eq_ignore_ascii_case(&s)) =>
            {
                self.bump();
                Ok((s, loc))
            }
            t => Err(err(loc, format!("expected {what}, found {}", t.describe()))),
        }
    }
    fn number(&mut self) -> Result<f64, FuzzyError> {
        match self.peek().clone() {
            Tok::Num(v, _) => {
                self.bump();
                Ok(v)
            }
            t => Err(err(
                self.loc(),
                format!("expected a number, found {}", t.describe()),
            )),
        }
    }
    fn word(&mut self, what: &str) -> Result<(String, Location), FuzzyError> {
        let loc = self.loc();
        match self.peek().clone() {
            Tok::Ident(s) => {
                self.bump();
                Ok((s.to_ascii_uppercase(), loc))
            }
            t => Err(err(loc, format!("expected {what}, found {}", t.describe()))),
        }
    }
}

struct RawVar {
    name: String,
    loc: Location,
    range: Option<Universe>,
    /// Where the (first) RANGE is.
    range_loc: Option<Location>,
    terms: Vec<(NamedTerm, Location)>,
    method: Option<Defuzzifier>,
    default: Option<Option<f64>>,
}

/// Parses FCL into a description, the locations of its parts, and the structural
/// problems found while assembling it (validation adds the rest).
pub(crate) fn parse(text: &str) -> Result<(SystemSpec, SourceMap, Vec<Problem>), FuzzyError> {
    let mut p = Parser {
        toks: lex(text)?,
        pos: 0,
    };
    let mut problems = Vec::new();
    let mut problem = |loc: Location, message: String| {
        problems.push(Problem {
            location: Some(loc),
            message,
        })
    };
    p.expect_kw("FUNCTION_BLOCK")?;
    let name = if let Tok::Ident(s) = p.peek().clone() {
        if s.eq_ignore_ascii_case("VAR_INPUT")
            || s.eq_ignore_ascii_case("VAR_OUTPUT")
            || s.eq_ignore_ascii_case("END_FUNCTION_BLOCK")
        {
            String::new()
        } else {
            p.name("a function block name")?.0
        }
    } else {
        String::new()
    };
    let mut declared_in: Vec<(String, Location)> = Vec::new();
    let mut declared_out: Vec<(String, Location)> = Vec::new();
    let mut fuzzify: Vec<RawVar> = Vec::new();
    let mut defuzzify: Vec<RawVar> = Vec::new();
    let mut blocks: Vec<(RuleBlock, Location, Vec<Location>)> = Vec::new();
    loop {
        let loc = p.loc();
        if p.is_kw("END_FUNCTION_BLOCK") {
            p.bump();
            break;
        } else if p.is_kw("VAR_INPUT") || p.is_kw("VAR_OUTPUT") {
            let input = p.is_kw("VAR_INPUT");
            p.bump();
            while !p.is_kw("END_VAR") {
                let (n, l) = p.name("a variable name or `END_VAR`")?;
                p.expect(Tok::Colon)?;
                p.expect_kw("REAL")?;
                p.expect(Tok::Semi)?;
                if input {
                    declared_in.push((n, l));
                } else {
                    declared_out.push((n, l));
                }
            }
            p.bump();
        } else if p.is_kw("FUZZIFY") || p.is_kw("DEFUZZIFY") {
            let input = p.is_kw("FUZZIFY");
            let end = if input {
                "END_FUZZIFY"
            } else {
                "END_DEFUZZIFY"
            };
            p.bump();
            let (n, l) = p.name("a variable name")?;
            let mut v = RawVar {
                name: n,
                loc: l,
                range: None,
                range_loc: None,
                terms: Vec::new(),
                method: None,
                default: None,
            };
            while !p.is_kw(end) {
                let iloc = p.loc();
                if p.is_kw("TERM") {
                    p.bump();
                    let (tn, _) = p.name("a term name")?;
                    p.expect(Tok::Assign)?;
                    let term = parse_term(&mut p)?;
                    p.expect(Tok::Semi)?;
                    v.terms.push((NamedTerm::new(tn, term), iloc));
                } else if p.is_kw("RANGE") {
                    p.bump();
                    p.expect(Tok::Assign)?;
                    p.expect(Tok::LParen)?;
                    let lo = p.number()?;
                    p.expect(Tok::DotDot)?;
                    let hi = p.number()?;
                    p.expect(Tok::RParen)?;
                    p.expect(Tok::Semi)?;
                    if v.range.is_some() {
                        problem(iloc, format!("`{}` has more than one RANGE", v.name));
                    } else {
                        v.range_loc = Some(iloc);
                    }
                    v.range = Some(Universe::new(lo, hi));
                } else if !input && p.is_kw("METHOD") {
                    p.bump();
                    p.expect(Tok::Colon)?;
                    let (m, ml) = p.word("a defuzzification method")?;
                    let method = match m.as_str() {
                        "COG" => Defuzzifier::Centroid,
                        "COGS" => Defuzzifier::CentroidOfSingletons,
                        "COA" => Defuzzifier::Bisector,
                        "MM" => Defuzzifier::MeanOfMaximum,
                        "LM" => Defuzzifier::SmallestOfMaximum,
                        "RM" => Defuzzifier::LargestOfMaximum,
                        _ => {
                            return Err(err(
                                ml,
                                format!("unknown METHOD `{m}` (COG, COGS, COA, MM, LM or RM)"),
                            ));
                        }
                    };
                    p.expect(Tok::Semi)?;
                    if v.method.is_some() {
                        problem(iloc, format!("`{}` has more than one METHOD", v.name));
                    }
                    v.method = Some(method);
                } else if !input && p.is_kw("DEFAULT") {
                    p.bump();
                    p.expect(Tok::Assign)?;
                    let d = if p.is_kw("NC") {
                        p.bump();
                        None
                    } else {
                        Some(p.number()?)
                    };
                    p.expect(Tok::Semi)?;
                    if v.default.is_some() {
                        problem(iloc, format!("`{}` has more than one DEFAULT", v.name));
                    }
                    v.default = Some(d);
                } else {
                    let allowed = if input {
                        "`TERM`, `RANGE` or `END_FUZZIFY`"
                    } else {
                        "`TERM`, `RANGE`, `METHOD`, `DEFAULT` or `END_DEFUZZIFY`"
                    };
                    return Err(err(
                        iloc,
                        format!("expected {allowed}, found {}", p.peek().describe()),
                    ));
                }
            }
            p.bump();
            if input {
                fuzzify.push(v);
            } else {
                defuzzify.push(v);
            }
        } else if p.is_kw("RULEBLOCK") {
            p.bump();
            let (bn, _) = p.name("a rule block name")?;
            let mut block = RuleBlock::new(bn);
            let (mut and_set, mut or_set) = (false, false);
            let mut rule_locs = Vec::new();
            while !p.is_kw("END_RULEBLOCK") {
                let iloc = p.loc();
                let (kw, _) = p.word("`AND`, `OR`, `ACT`, `ACCU`, `RULE` or `END_RULEBLOCK`")?;
                match kw.as_str() {
                    "AND" | "OR" | "ACT" | "ACCU" => {
                        p.expect(Tok::Colon)?;
                        let (op, ol) = p.word("an operator")?;
                        let bad = |what: &str, ok: &str| {
                            err(ol, format!("unknown {what} operator `{op}` ({ok})"))
                        };
                        match kw.as_str() {
                            "AND" => {
                                block.and = match op.as_str() {
                                    "MIN" => AndOp::Min,
                                    "PROD" => AndOp::Product,
                                    "BDIF" => AndOp::BoundedDifference,
                                    _ => return Err(bad("AND", "MIN, PROD or BDIF")),
                                };
                                and_set = true;
                            }
                            "OR" => {
                                block.or = match op.as_str() {
                                    "MAX" => OrOp::Max,
                                    "ASUM" => OrOp::ProbabilisticSum,
                                    "BSUM" => OrOp::BoundedSum,
                                    _ => return Err(bad("OR", "MAX, ASUM or BSUM")),
                                };
                                or_set = true;
                            }
                            "ACT" => {
                                block.implication = match op.as_str() {
                                    "MIN" => Implication::Min,
                                    "PROD" => Implication::Product,
                                    _ => return Err(bad("ACT", "MIN or PROD")),
                                };
                            }
                            _ => {
                                block.aggregation = match op.as_str() {
                                    "MAX" => Aggregation::Max,
                                    "BSUM" => Aggregation::BoundedSum,
                                    "NSUM" => Aggregation::NormalizedSum,
                                    _ => return Err(bad("ACCU", "MAX, BSUM or NSUM")),
                                };
                            }
                        }
                        p.expect(Tok::Semi)?;
                    }
                    "RULE" => {
                        let rname = match p.bump() {
                            Tok::Num(_, raw) => raw,
                            Tok::Ident(s) => s,
                            t => {
                                return Err(err(
                                    p.toks[p.pos - 1].1,
                                    format!(
                                        "expected a rule name or number, found {}",
                                        t.describe()
                                    ),
                                ));
                            }
                        };
                        p.expect(Tok::Colon)?;
                        p.expect_kw("IF")?;
                        let antecedent = parse_or(&mut p, 0)?;
                        p.expect_kw("THEN")?;
                        let mut consequents = Vec::new();
                        loop {
                            let (variable, _) = p.name("an output variable")?;
                            p.expect_kw("IS")?;
                            let (term, _) = p.name("an output term")?;
                            let weight = if p.is_kw("WITH") {
                                p.bump();
                                p.number()?
                            } else {
                                1.0
                            };
                            consequents.push(Consequent {
                                variable,
                                term,
                                weight,
                            });
                            if *p.peek() == Tok::Comma || p.is_kw("AND") {
                                p.bump();
                            } else {
                                break;
                            }
                        }
                        p.expect(Tok::Semi)?;
                        block.rules.push(Rule {
                            name: rname,
                            antecedent,
                            consequents,
                        });
                        rule_locs.push(iloc);
                    }
                    _ => {
                        return Err(err(
                            iloc,
                            format!(
                                "expected `AND`, `OR`, `ACT`, `ACCU`, `RULE` or `END_RULEBLOCK`, found `{kw}`"
                            ),
                        ));
                    }
                }
            }
            p.bump();
            // an operator named alone brings its dual (MIN/MAX, PROD/ASUM, BDIF/BSUM)
            if and_set && !or_set {
                block.or = match block.and {
                    AndOp::Min => OrOp::Max,
                    AndOp::Product => OrOp::ProbabilisticSum,
                    AndOp::BoundedDifference => OrOp::BoundedSum,
                };
            } else if or_set && !and_set {
                block.and = match block.or {
                    OrOp::Max => AndOp::Min,
                    OrOp::ProbabilisticSum => AndOp::Product,
                    OrOp::BoundedSum => AndOp::BoundedDifference,
                };
            }
            blocks.push((block, loc, rule_locs));
        } else {
            return Err(err(
                loc,
                format!(
                    "expected `VAR_INPUT`, `VAR_OUTPUT`, `FUZZIFY`, `DEFUZZIFY`, `RULEBLOCK` or \
                     `END_FUNCTION_BLOCK`, found {}",
                    p.peek().describe()
                ),
            ));
        }
    }
    if *p.peek() != Tok::Eof {
        return Err(err(
            p.loc(),
            format!(
                "unexpected {} after END_FUNCTION_BLOCK",
                p.peek().describe()
            ),
        ));
    }

    // assemble
    let mut map = SourceMap::default();
    let mut spec = SystemSpec {
        name,
        inputs: Vec::new(),
        outputs: Vec::new(),
        rule_blocks: Vec::new(),
    };
    let nan = Universe::new(f64::NAN, f64::NAN);
    for (n, l) in &declared_in {
        let found: Vec<&RawVar> = fuzzify.iter().filter(|v| &v.name == n).collect();
        if found.is_empty() {
            problem(*l, format!("input `{n}` has no FUZZIFY block"));
        }
        if found.len() > 1 {
            problem(
                found[1].loc,
                format!("input `{n}` has more than one FUZZIFY block"),
            );
        }
        let v = found.first();
        if let Some(v) = v
            && v.range.is_none()
        {
            problem(v.loc, format!("FUZZIFY `{n}` has no RANGE"));
        }
        spec.inputs.push(InputVariable {
            name: n.clone(),
            universe: v.and_then(|v| v.range).unwrap_or(nan),
            terms: v
                .map(|v| v.terms.iter().map(|t| t.0.clone()).collect())
                .unwrap_or_default(),
        });
        map.inputs.push(Some(*l));
        map.input_ranges.push(v.and_then(|v| v.range_loc));
        map.input_terms.push(
            v.map(|v| v.terms.iter().map(|t| Some(t.1)).collect())
                .unwrap_or_default(),
        );
    }
    for (n, l) in &declared_out {
        let found: Vec<&RawVar> = defuzzify.iter().filter(|v| &v.name == n).collect();
        if found.is_empty() {
            problem(*l, format!("output `{n}` has no DEFUZZIFY block"));
        }
        if found.len() > 1 {
            problem(
                found[1].loc,
                format!("output `{n}` has more than one DEFUZZIFY block"),
            );
        }
        let v = found.first();
        if let Some(v) = v
            && v.range.is_none()
        {
            problem(v.loc, format!("DEFUZZIFY `{n}` has no RANGE"));
        }
        spec.outputs.push(OutputVariable {
            name: n.clone(),
            universe: v.and_then(|v| v.range).unwrap_or(nan),
            terms: v
                .map(|v| v.terms.iter().map(|t| t.0.clone()).collect())
                .unwrap_or_default(),
            method: v.and_then(|v| v.method).unwrap_or(Defuzzifier::Centroid),
            default: v.and_then(|v| v.default).flatten(),
        });
        map.outputs.push(Some(*l));
        map.output_ranges.push(v.and_then(|v| v.range_loc));
        map.output_terms.push(
            v.map(|v| v.terms.iter().map(|t| Some(t.1)).collect())
                .unwrap_or_default(),
        );
    }
    for v in &fuzzify {
        if declared_out.iter().any(|d| d.0 == v.name) {
            problem(
                v.loc,
                format!(
                    "FUZZIFY `{}` names an output; outputs use DEFUZZIFY",
                    v.name
                ),
            );
        } else if !declared_in.iter().any(|d| d.0 == v.name) {
            problem(
                v.loc,
                format!(
                    "FUZZIFY `{}` names no variable declared in VAR_INPUT",
                    v.name
                ),
            );
        }
    }
    for v in &defuzzify {
        if declared_in.iter().any(|d| d.0 == v.name) {
            problem(
                v.loc,
                format!("DEFUZZIFY `{}` names an input; inputs use FUZZIFY", v.name),
            );
        } else if !declared_out.iter().any(|d| d.0 == v.name) {
            problem(
                v.loc,
                format!(
                    "DEFUZZIFY `{}` names no variable declared in VAR_OUTPUT",
                    v.name
                ),
            );
        }
    }
    for (b, l, rl) in blocks {
        spec.rule_blocks.push(b);
        map.blocks.push(Some(l));
        map.rules.push(rl.into_iter().map(Some).collect());
    }
    Ok((spec, map, problems))
}

/// Rule conditions nest at most this deep (a guard against stack exhaustion).
const MAX_NESTING: usize = 64;

fn parse_or(p: &mut Parser, depth: usize) -> Result<Expr, FuzzyError> {
    if depth > MAX_NESTING {
        return Err(err(
            p.loc(),
            format!("condition nested deeper than {MAX_NESTING} levels"),
        ));
    }
    let mut items = vec![parse_and(p, depth)?];
    while p.is_kw("OR") {
        p.bump();
        items.push(parse_and(p, depth)?);
    }
    Ok(if items.len() == 1 {
        items.pop().unwrap_or(Expr::And(Vec::new()))
    } else {
        Expr::Or(items)
    })
}

fn parse_and(p: &mut Parser, depth: usize) -> Result<Expr, FuzzyError> {
    let mut items = vec![parse_unary(p, depth)?];
    while p.is_kw("AND") {
        p.bump();
        items.push(parse_unary(p, depth)?);
    }
    Ok(if items.len() == 1 {
        items.pop().unwrap_or(Expr::And(Vec::new()))
    } else {
        Expr::And(items)
    })
}

fn parse_unary(p: &mut Parser, depth: usize) -> Result<Expr, FuzzyError> {
    if depth > MAX_NESTING {
        return Err(err(
            p.loc(),
            format!("condition nested deeper than {MAX_NESTING} levels"),
        ));
    }
    if p.is_kw("NOT") {
        p.bump();
        return Ok(Expr::Not(Box::new(parse_unary(p, depth + 1)?)));
    }
    if *p.peek() == Tok::LParen {
        p.bump();
        let e = parse_or(p, depth + 1)?;
        p.expect(Tok::RParen)?;
        return Ok(e);
    }
    let (variable, _) = p.name("an input variable, `NOT` or `(`")?;
    p.expect_kw("IS")?;
    let negated = if p.is_kw("NOT") {
        p.bump();
        true
    } else {
        false
    };
    let (term, _) = p.name("a term name")?;
    Ok(Expr::Is {
        variable,
        term,
        negated,
    })
}

fn parse_term(p: &mut Parser) -> Result<Term, FuzzyError> {
    let loc = p.loc();
    match p.peek().clone() {
        Tok::LParen => {
            let mut pts = Vec::new();
            while *p.peek() == Tok::LParen {
                p.bump();
                let x = p.number()?;
                p.expect(Tok::Comma)?;
                let m = p.number()?;
                p.expect(Tok::RParen)?;
                pts.push((x, m));
            }
            Ok(Term::Points(pts))
        }
        Tok::Num(v, _) => {
            p.bump();
            Ok(Term::Singleton(v))
        }
        Tok::Ident(s) => {
            p.bump();
            let mut nums =
                |n: usize| -> Result<Vec<f64>, FuzzyError> { (0..n).map(|_| p.number()).collect() };
            Ok(match s.to_ascii_lowercase().as_str() {
                "trian" | "triangle" => {
                    let v = nums(3)?;
                    Term::Triangle {
                        a: v[0],
                        b: v[1],
                        c: v[2],
                    }
                }
                "trape" | "trapezoid" => {
                    let v = nums(4)?;
                    Term::Trapezoid {
                        a: v[0],
                        b: v[1],
                        c: v[2],
                        d: v[3],
                    }
                }
                "ramp" => {
                    let v = nums(2)?;
                    Term::Ramp {
                        start: v[0],
                        end: v[1],
                    }
                }
                "rect" | "rectangle" => {
                    let v = nums(2)?;
                    Term::Rectangle {
                        start: v[0],
                        end: v[1],
                    }
                }
                "gauss" | "gaussian" => {
                    let v = nums(2)?;
                    Term::Gaussian {
                        mean: v[0],
                        sigma: v[1],
                    }
                }
                "gbell" | "bell" => {
                    let v = nums(3)?;
                    Term::Bell {
                        a: v[0],
                        b: v[1],
                        c: v[2],
                    }
                }
                "sigm" | "sigmoid" => {
                    let v = nums(2)?;
                    Term::Sigmoid {
                        slope: v[0],
                        center: v[1],
                    }
                }
                "singleton" => Term::Singleton(nums(1)?[0]),
                _ => {
                    return Err(err(
                        loc,
                        format!(
                            "unknown term shape `{s}` (a point list, a number, trian, trape, \
                             ramp, rect, gauss, gbell, sigm or singleton)"
                        ),
                    ));
                }
            })
        }
        t => Err(err(
            loc,
            format!("expected a term definition, found {}", t.describe()),
        )),
    }
}

// ---------------------------------------------------------------- writer

fn term_text(t: &Term) -> String {
    match t {
        Term::Triangle { a, b, c } => format!("trian {a} {b} {c}"),
        Term::Trapezoid { a, b, c, d } => format!("trape {a} {b} {c} {d}"),
        Term::Ramp { start, end } => format!("ramp {start} {end}"),
        Term::Rectangle { start, end } => format!("rect {start} {end}"),
        Term::Points(p) => p
            .iter()
            .map(|(x, m)| format!("({x}, {m})"))
            .collect::<Vec<_>>()
            .join(" "),
        Term::Singleton(x) => format!("{x}"),
        Term::Gaussian { mean, sigma } => format!("gauss {mean} {sigma}"),
        Term::Bell { a, b, c } => format!("gbell {a} {b} {c}"),
        Term::Sigmoid { slope, center } => format!("sigm {slope} {center}"),
    }
}

fn expr_text(e: &Expr) -> String {
    match e {
        Expr::Is {
            variable,
            term,
            negated,
        } => format!("{variable} IS {}{term}", if *negated { "NOT " } else { "" }),
        Expr::Not(inner) => format!("NOT ({})", expr_text(inner)),
        Expr::And(v) => v
            .iter()
            .map(|x| match x {
                Expr::And(_) | Expr::Or(_) => format!("({})", expr_text(x)),
                _ => expr_text(x),
            })
            .collect::<Vec<_>>()
            .join(" AND "),
        Expr::Or(v) => v
            .iter()
            .map(|x| match x {
                Expr::Or(_) => format!("({})", expr_text(x)),
                _ => expr_text(x),
            })
            .collect::<Vec<_>>()
            .join(" OR "),
    }
}

/// Canonical FCL for a valid description.
pub(crate) fn write(spec: &SystemSpec) -> String {
    let mut s = String::new();
    if spec.name.is_empty() {
        s.push_str("FUNCTION_BLOCK\n\n");
    } else {
        let _ = writeln!(s, "FUNCTION_BLOCK {}\n", spec.name);
    }
    s.push_str("VAR_INPUT\n");
    for v in &spec.inputs {
        let _ = writeln!(s, "    {} : REAL;", v.name);
    }
    s.push_str("END_VAR\n\nVAR_OUTPUT\n");
    for v in &spec.outputs {
        let _ = writeln!(s, "    {} : REAL;", v.name);
    }
    s.push_str("END_VAR\n");
    for v in &spec.inputs {
        let _ = writeln!(s, "\nFUZZIFY {}", v.name);
        let _ = writeln!(
            s,
            "    RANGE := ({} .. {});",
            v.universe.min, v.universe.max
        );
        for t in &v.terms {
            let _ = writeln!(s, "    TERM {} := {};", t.name, term_text(&t.term));
        }
        s.push_str("END_FUZZIFY\n");
    }
    for v in &spec.outputs {
        let _ = writeln!(s, "\nDEFUZZIFY {}", v.name);
        let _ = writeln!(
            s,
            "    RANGE := ({} .. {});",
            v.universe.min, v.universe.max
        );
        for t in &v.terms {
            let _ = writeln!(s, "    TERM {} := {};", t.name, term_text(&t.term));
        }
        let method = match v.method {
            Defuzzifier::Centroid => "COG",
            Defuzzifier::CentroidOfSingletons => "COGS",
            Defuzzifier::Bisector => "COA",
            Defuzzifier::MeanOfMaximum => "MM",
            Defuzzifier::SmallestOfMaximum => "LM",
            Defuzzifier::LargestOfMaximum => "RM",
        };
        let _ = writeln!(s, "    METHOD : {method};");
        match v.default {
            Some(d) => {
                let _ = writeln!(s, "    DEFAULT := {d};");
            }
            None => s.push_str("    DEFAULT := NC;\n"),
        }
        s.push_str("END_DEFUZZIFY\n");
    }
    for b in &spec.rule_blocks {
        let _ = writeln!(s, "\nRULEBLOCK {}", b.name);
        let and = match b.and {
            AndOp::Min => "MIN",
            AndOp::Product => "PROD",
            AndOp::BoundedDifference => "BDIF",
        };
        let or = match b.or {
            OrOp::Max => "MAX",
            OrOp::ProbabilisticSum => "ASUM",
            OrOp::BoundedSum => "BSUM",
        };
        let act = match b.implication {
            Implication::Min => "MIN",
            Implication::Product => "PROD",
        };
        let accu = match b.aggregation {
            Aggregation::Max => "MAX",
            Aggregation::BoundedSum => "BSUM",
            Aggregation::NormalizedSum => "NSUM",
        };
        let _ = writeln!(
            s,
            "    AND : {and};\n    OR : {or};\n    ACT : {act};\n    ACCU : {accu};"
        );
        for r in &b.rules {
            let cons = r
                .consequents
                .iter()
                .map(|c| {
                    if c.weight == 1.0 {
                        format!("{} IS {}", c.variable, c.term)
                    } else {
                        format!("{} IS {} WITH {}", c.variable, c.term, c.weight)
                    }
                })
                .collect::<Vec<_>>()
                .join(", ");
            let _ = writeln!(
                s,
                "    RULE {} : IF {} THEN {};",
                r.name,
                expr_text(&r.antecedent),
                cons
            );
        }
        s.push_str("END_RULEBLOCK\n");
    }
    s.push_str("\nEND_FUNCTION_BLOCK\n");
    s
}
