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

/// A position in the source being lexed, counting lines and columns as it moves.
struct Cursor {
    chars: Vec<char>,
    i: usize,
    line: usize,
    col: usize,
}

impl Cursor {
    fn at(&self, i: usize) -> Option<char> {
        self.chars.get(i).copied()
    }
    fn loc(&self) -> Location {
        Location {
            line: self.line,
            column: self.col,
        }
    }
    /// Moves `n` characters on (never past the end).
    fn advance(&mut self, n: usize) {
        for _ in 0..n {
            if self.i < self.chars.len() {
                if self.chars[self.i] == '\n' {
                    self.line += 1;
                    self.col = 1;
                } else {
                    self.col += 1;
                }
                self.i += 1;
            }
        }
    }
}

fn lex(text: &str) -> Result<Vec<(Tok, Location)>, FuzzyError> {
    let mut cur = Cursor {
        chars: text.chars().collect(),
        i: 0,
        line: 1,
        col: 1,
    };
    let mut out = Vec::new();
    while cur.i < cur.chars.len() {
        let c = cur.chars[cur.i];
        let next = cur.at(cur.i + 1);
        let loc = cur.loc();
        if c.is_whitespace() {
            cur.advance(1);
        } else if (c == '(' && next == Some('*')) || (c == '/' && next == Some('*')) {
            skip_block_comment(&mut cur, if c == '(' { ')' } else { '/' }, loc)?;
        } else if c == '/' && next == Some('/') {
            while cur.i < cur.chars.len() && cur.chars[cur.i] != '\n' {
                cur.advance(1);
            }
        } else if c.is_ascii_alphabetic() || c == '_' {
            let start = cur.i;
            while cur.i < cur.chars.len()
                && (cur.chars[cur.i].is_ascii_alphanumeric() || cur.chars[cur.i] == '_')
            {
                cur.advance(1);
            }
            out.push((Tok::Ident(cur.chars[start..cur.i].iter().collect()), loc));
        } else if c.is_ascii_digit()
            || ((c == '-' || c == '+' || c == '.')
                && next.is_some_and(|n| n.is_ascii_digit() || (n == '.' && c != '.')))
        {
            let start = cur.i;
            let end = number_end(&cur.chars, start);
            let raw: String = cur.chars[start..end].iter().collect();
            cur.advance(end - start);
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
            cur.advance(n);
            out.push((tok, loc));
        }
    }
    out.push((Tok::Eof, cur.loc()));
    Ok(out)
}

/// Skips a `(* ... *)` or `/* ... */` comment (`close` is its last character), which
/// must be closed; `loc` is where it opens.
fn skip_block_comment(cur: &mut Cursor, close: char, loc: Location) -> Result<(), FuzzyError> {
    cur.advance(2);
    loop {
        if cur.i >= cur.chars.len() {
            return Err(err(loc, "comment is not closed"));
        }
        if cur.chars[cur.i] == '*' && cur.at(cur.i + 1) == Some(close) {
            cur.advance(2);
            return Ok(());
        }
        cur.advance(1);
    }
}

/// Where the number that starts at `start` ends: sign, digits, a fraction (a `.` not
/// followed by another, which would be `..`), and an exponent only if it has digits.
fn number_end(chars: &[char], start: usize) -> usize {
    let mut j = start;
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
    j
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

impl RawVar {
    /// Takes the RANGE at `iloc`; a second one is a problem (the last one counts).
    fn set_range(&mut self, range: Universe, iloc: Location, problems: &mut Vec<Problem>) {
        if self.range.is_some() {
            let message = format!("`{}` has more than one RANGE", self.name);
            problem(problems, iloc, message);
        } else {
            self.range_loc = Some(iloc);
        }
        self.range = Some(range);
    }

    /// Takes the METHOD at `iloc`; a second one is a problem (the last one counts).
    fn set_method(&mut self, method: Defuzzifier, iloc: Location, problems: &mut Vec<Problem>) {
        if self.method.is_some() {
            let message = format!("`{}` has more than one METHOD", self.name);
            problem(problems, iloc, message);
        }
        self.method = Some(method);
    }

    /// Takes the DEFAULT at `iloc`; a second one is a problem (the last one counts).
    fn set_default(&mut self, d: Option<f64>, iloc: Location, problems: &mut Vec<Problem>) {
        if self.default.is_some() {
            let message = format!("`{}` has more than one DEFAULT", self.name);
            problem(problems, iloc, message);
        }
        self.default = Some(d);
    }
}

/// What the sections of a function block declare, in source order, before assembly.
#[derive(Default)]
struct Sections {
    declared_in: Vec<(String, Location)>,
    declared_out: Vec<(String, Location)>,
    fuzzify: Vec<RawVar>,
    defuzzify: Vec<RawVar>,
    blocks: Vec<(RuleBlock, Location, Vec<Location>)>,
}

/// The words that name one side, inputs or outputs, in messages.
struct Side {
    var: &'static str,
    block: &'static str,
    section: &'static str,
}

const INPUTS: Side = Side {
    var: "input",
    block: "FUZZIFY",
    section: "VAR_INPUT",
};

const OUTPUTS: Side = Side {
    var: "output",
    block: "DEFUZZIFY",
    section: "VAR_OUTPUT",
};

/// Records a structural problem; parsing goes on, so that all are reported together.
fn problem(problems: &mut Vec<Problem>, loc: Location, message: String) {
    problems.push(Problem {
        location: Some(loc),
        message,
    });
}

/// Parses FCL into a description, the locations of its parts, and the structural
/// problems found while assembling it (validation adds the rest).
pub(crate) fn parse(text: &str) -> Result<(SystemSpec, SourceMap, Vec<Problem>), FuzzyError> {
    let mut p = Parser {
        toks: lex(text)?,
        pos: 0,
    };
    let mut problems = Vec::new();
    p.expect_kw("FUNCTION_BLOCK")?;
    let name = function_block_name(&mut p)?;
    let sections = function_block_body(&mut p, &mut problems)?;
    if *p.peek() != Tok::Eof {
        return Err(err(
            p.loc(),
            format!(
                "unexpected {} after END_FUNCTION_BLOCK",
                p.peek().describe()
            ),
        ));
    }
    let (spec, map) = assemble(name, sections, &mut problems);
    Ok((spec, map, problems))
}

/// The name after FUNCTION_BLOCK, which may be left out (then empty).
fn function_block_name(p: &mut Parser) -> Result<String, FuzzyError> {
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
    Ok(name)
}

/// The sections of a function block, through END_FUNCTION_BLOCK.
fn function_block_body(
    p: &mut Parser,
    problems: &mut Vec<Problem>,
) -> Result<Sections, FuzzyError> {
    let mut s = Sections::default();
    loop {
        let loc = p.loc();
        if p.is_kw("END_FUNCTION_BLOCK") {
            p.bump();
            return Ok(s);
        } else if p.is_kw("VAR_INPUT") {
            p.bump();
            var_section(p, &mut s.declared_in)?;
        } else if p.is_kw("VAR_OUTPUT") {
            p.bump();
            var_section(p, &mut s.declared_out)?;
        } else if p.is_kw("FUZZIFY") {
            p.bump();
            s.fuzzify.push(variable_block(p, true, problems)?);
        } else if p.is_kw("DEFUZZIFY") {
            p.bump();
            s.defuzzify.push(variable_block(p, false, problems)?);
        } else if p.is_kw("RULEBLOCK") {
            p.bump();
            let (block, rule_locs) = rule_block(p)?;
            s.blocks.push((block, loc, rule_locs));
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
}

/// A VAR_INPUT or VAR_OUTPUT section after its keyword: `name : REAL;` lines through END_VAR.
fn var_section(p: &mut Parser, declared: &mut Vec<(String, Location)>) -> Result<(), FuzzyError> {
    while !p.is_kw("END_VAR") {
        let (n, l) = p.name("a variable name or `END_VAR`")?;
        p.expect(Tok::Colon)?;
        p.expect_kw("REAL")?;
        p.expect(Tok::Semi)?;
        declared.push((n, l));
    }
    p.bump();
    Ok(())
}

/// A FUZZIFY (`input`) or DEFUZZIFY block after its keyword, through its END keyword.
/// Both take TERM and RANGE; only DEFUZZIFY takes METHOD and DEFAULT.
fn variable_block(
    p: &mut Parser,
    input: bool,
    problems: &mut Vec<Problem>,
) -> Result<RawVar, FuzzyError> {
    let end = if input {
        "END_FUZZIFY"
    } else {
        "END_DEFUZZIFY"
    };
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
            v.terms.push((term_line(p)?, iloc));
        } else if p.is_kw("RANGE") {
            p.bump();
            let range = range_line(p)?;
            v.set_range(range, iloc, problems);
        } else if !input && p.is_kw("METHOD") {
            p.bump();
            let method = method_line(p)?;
            v.set_method(method, iloc, problems);
        } else if !input && p.is_kw("DEFAULT") {
            p.bump();
            let default = default_line(p)?;
            v.set_default(default, iloc, problems);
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
    Ok(v)
}

/// `name := membership function;` after TERM.
fn term_line(p: &mut Parser) -> Result<NamedTerm, FuzzyError> {
    let (tn, _) = p.name("a term name")?;
    p.expect(Tok::Assign)?;
    let term = parse_term(p)?;
    p.expect(Tok::Semi)?;
    Ok(NamedTerm::new(tn, term))
}

/// `:= (lo .. hi);` after RANGE.
fn range_line(p: &mut Parser) -> Result<Universe, FuzzyError> {
    p.expect(Tok::Assign)?;
    p.expect(Tok::LParen)?;
    let lo = p.number()?;
    p.expect(Tok::DotDot)?;
    let hi = p.number()?;
    p.expect(Tok::RParen)?;
    p.expect(Tok::Semi)?;
    Ok(Universe::new(lo, hi))
}

/// `: COG;` (or another method's FCL name) after METHOD.
fn method_line(p: &mut Parser) -> Result<Defuzzifier, FuzzyError> {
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
    Ok(method)
}

/// `:= number;` or `:= NC;` (no change: `None`) after DEFAULT.
fn default_line(p: &mut Parser) -> Result<Option<f64>, FuzzyError> {
    p.expect(Tok::Assign)?;
    let d = if p.is_kw("NC") {
        p.bump();
        None
    } else {
        Some(p.number()?)
    };
    p.expect(Tok::Semi)?;
    Ok(d)
}

/// A RULEBLOCK after its keyword, through END_RULEBLOCK: the block and where each rule is.
fn rule_block(p: &mut Parser) -> Result<(RuleBlock, Vec<Location>), FuzzyError> {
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
                set_operator(&mut block, &kw, &op, ol)?;
                and_set |= kw == "AND";
                or_set |= kw == "OR";
                p.expect(Tok::Semi)?;
            }
            "RULE" => {
                block.rules.push(rule_line(p)?);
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
    pair_duals(&mut block, and_set, or_set);
    Ok((block, rule_locs))
}

/// Sets the block's AND, OR, ACT or ACCU operator (`kw`) from its FCL name `op`.
fn set_operator(block: &mut RuleBlock, kw: &str, op: &str, ol: Location) -> Result<(), FuzzyError> {
    let bad = |what: &str, ok: &str| err(ol, format!("unknown {what} operator `{op}` ({ok})"));
    match kw {
        "AND" => {
            block.and = match op {
                "MIN" => AndOp::Min,
                "PROD" => AndOp::Product,
                "BDIF" => AndOp::BoundedDifference,
                _ => return Err(bad("AND", "MIN, PROD or BDIF")),
            };
        }
        "OR" => {
            block.or = match op {
                "MAX" => OrOp::Max,
                "ASUM" => OrOp::ProbabilisticSum,
                "BSUM" => OrOp::BoundedSum,
                _ => return Err(bad("OR", "MAX, ASUM or BSUM")),
            };
        }
        "ACT" => {
            block.implication = match op {
                "MIN" => Implication::Min,
                "PROD" => Implication::Product,
                _ => return Err(bad("ACT", "MIN or PROD")),
            };
        }
        _ => {
            block.aggregation = match op {
                "MAX" => Aggregation::Max,
                "BSUM" => Aggregation::BoundedSum,
                "NSUM" => Aggregation::NormalizedSum,
                _ => return Err(bad("ACCU", "MAX, BSUM or NSUM")),
            };
        }
    }
    Ok(())
}

/// An operator named alone brings its dual (MIN/MAX, PROD/ASUM, BDIF/BSUM).
fn pair_duals(block: &mut RuleBlock, and_set: bool, or_set: bool) {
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
}

/// `name : IF condition THEN output IS term [WITH w], ...;` after RULE.
fn rule_line(p: &mut Parser) -> Result<Rule, FuzzyError> {
    let rname = match p.bump() {
        Tok::Num(_, raw) => raw,
        Tok::Ident(s) => s,
        t => {
            return Err(err(
                p.toks[p.pos - 1].1,
                format!("expected a rule name or number, found {}", t.describe()),
            ));
        }
    };
    p.expect(Tok::Colon)?;
    p.expect_kw("IF")?;
    let antecedent = parse_or(p, 0)?;
    p.expect_kw("THEN")?;
    let consequents = consequents(p)?;
    p.expect(Tok::Semi)?;
    Ok(Rule {
        name: rname,
        antecedent,
        consequents,
    })
}

/// `output IS term [WITH w]`, joined by `,` or AND, after THEN.
fn consequents(p: &mut Parser) -> Result<Vec<Consequent>, FuzzyError> {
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
            return Ok(consequents);
        }
    }
}

/// Builds the description and where its parts are from the sections; a declared variable
/// without its block, or a block for no declared variable, is a problem.
fn assemble(name: String, s: Sections, problems: &mut Vec<Problem>) -> (SystemSpec, SourceMap) {
    let mut map = SourceMap::default();
    let mut spec = SystemSpec {
        name,
        inputs: Vec::new(),
        outputs: Vec::new(),
        rule_blocks: Vec::new(),
    };
    let nan = Universe::new(f64::NAN, f64::NAN);
    for (n, l) in &s.declared_in {
        let v = block_of(&s.fuzzify, n, *l, &INPUTS, problems);
        spec.inputs.push(InputVariable {
            name: n.clone(),
            universe: v.and_then(|v| v.range).unwrap_or(nan),
            terms: named_terms(v),
        });
        map.inputs.push(Some(*l));
        map.input_ranges.push(v.and_then(|v| v.range_loc));
        map.input_terms.push(term_locations(v));
    }
    for (n, l) in &s.declared_out {
        let v = block_of(&s.defuzzify, n, *l, &OUTPUTS, problems);
        spec.outputs.push(OutputVariable {
            name: n.clone(),
            universe: v.and_then(|v| v.range).unwrap_or(nan),
            terms: named_terms(v),
            method: v.and_then(|v| v.method).unwrap_or(Defuzzifier::Centroid),
            default: v.and_then(|v| v.default).flatten(),
        });
        map.outputs.push(Some(*l));
        map.output_ranges.push(v.and_then(|v| v.range_loc));
        map.output_terms.push(term_locations(v));
    }
    undeclared_blocks(
        &s.fuzzify,
        &INPUTS,
        &s.declared_in,
        &OUTPUTS,
        &s.declared_out,
        problems,
    );
    undeclared_blocks(
        &s.defuzzify,
        &OUTPUTS,
        &s.declared_out,
        &INPUTS,
        &s.declared_in,
        problems,
    );
    for (b, l, rl) in s.blocks {
        spec.rule_blocks.push(b);
        map.blocks.push(Some(l));
        map.rules.push(rl.into_iter().map(Some).collect());
    }
    (spec, map)
}

/// The (first) block of declared variable `n`; a missing block, a second one or a
/// missing RANGE is a problem.
fn block_of<'a>(
    blocks: &'a [RawVar],
    n: &str,
    l: Location,
    side: &Side,
    problems: &mut Vec<Problem>,
) -> Option<&'a RawVar> {
    let found: Vec<&RawVar> = blocks.iter().filter(|v| v.name == n).collect();
    let (var, block) = (side.var, side.block);
    if found.is_empty() {
        problem(problems, l, format!("{var} `{n}` has no {block} block"));
    }
    if found.len() > 1 {
        problem(
            problems,
            found[1].loc,
            format!("{var} `{n}` has more than one {block} block"),
        );
    }
    let v = found.first().copied();
    if let Some(v) = v
        && v.range.is_none()
    {
        problem(problems, v.loc, format!("{block} `{n}` has no RANGE"));
    }
    v
}

/// The terms of a variable's block (none without one).
fn named_terms(v: Option<&RawVar>) -> Vec<NamedTerm> {
    v.map(|v| v.terms.iter().map(|t| t.0.clone()).collect())
        .unwrap_or_default()
}

/// Where the terms of a variable's block are (none without one).
fn term_locations(v: Option<&RawVar>) -> Vec<Option<Location>> {
    v.map(|v| v.terms.iter().map(|t| Some(t.1)).collect())
        .unwrap_or_default()
}

/// A FUZZIFY or DEFUZZIFY block (of `side`) must name a variable declared on its own side.
fn undeclared_blocks(
    blocks: &[RawVar],
    side: &Side,
    own: &[(String, Location)],
    other: &Side,
    others: &[(String, Location)],
    problems: &mut Vec<Problem>,
) {
    for v in blocks {
        if others.iter().any(|d| d.0 == v.name) {
            let o = other.var;
            problem(
                problems,
                v.loc,
                format!(
                    "{} `{}` names an {o}; {o}s use {}",
                    side.block, v.name, other.block
                ),
            );
        } else if !own.iter().any(|d| d.0 == v.name) {
            problem(
                problems,
                v.loc,
                format!(
                    "{} `{}` names no variable declared in {}",
                    side.block, v.name, side.section
                ),
            );
        }
    }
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
        Tok::LParen => point_list(p),
        Tok::Num(v, _) => {
            p.bump();
            Ok(Term::Singleton(v))
        }
        Tok::Ident(s) => {
            p.bump();
            named_shape(p, &s, loc)
        }
        t => Err(err(
            loc,
            format!("expected a term definition, found {}", t.describe()),
        )),
    }
}

/// `(x, m) (x, m) ...`: a term given by its points.
fn point_list(p: &mut Parser) -> Result<Term, FuzzyError> {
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

/// The parameters of shape `s` (named at `loc`, in any case), read after its name.
fn named_shape(p: &mut Parser, s: &str, loc: Location) -> Result<Term, FuzzyError> {
    Ok(match s.to_ascii_lowercase().as_str() {
        "trian" | "triangle" => {
            let [a, b, c] = numbers(p)?;
            Term::Triangle { a, b, c }
        }
        "trape" | "trapezoid" => {
            let [a, b, c, d] = numbers(p)?;
            Term::Trapezoid { a, b, c, d }
        }
        "ramp" => {
            let [start, end] = numbers(p)?;
            Term::Ramp { start, end }
        }
        "rect" | "rectangle" => {
            let [start, end] = numbers(p)?;
            Term::Rectangle { start, end }
        }
        "gauss" | "gaussian" => {
            let [mean, sigma] = numbers(p)?;
            Term::Gaussian { mean, sigma }
        }
        "gbell" | "bell" => {
            let [a, b, c] = numbers(p)?;
            Term::Bell { a, b, c }
        }
        "sigm" | "sigmoid" => {
            let [slope, center] = numbers(p)?;
            Term::Sigmoid { slope, center }
        }
        "singleton" => {
            let [x] = numbers(p)?;
            Term::Singleton(x)
        }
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

/// `N` numbers in a row.
fn numbers<const N: usize>(p: &mut Parser) -> Result<[f64; N], FuzzyError> {
    let mut v = [0.0; N];
    for x in &mut v {
        *x = p.number()?;
    }
    Ok(v)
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
        write_range_and_terms(&mut s, &v.universe, &v.terms);
        s.push_str("END_FUZZIFY\n");
    }
    for v in &spec.outputs {
        write_defuzzify(&mut s, v);
    }
    for b in &spec.rule_blocks {
        write_rule_block(&mut s, b);
    }
    s.push_str("\nEND_FUNCTION_BLOCK\n");
    s
}

/// The RANGE and TERM lines that FUZZIFY and DEFUZZIFY blocks share.
fn write_range_and_terms(s: &mut String, universe: &Universe, terms: &[NamedTerm]) {
    let _ = writeln!(s, "    RANGE := ({} .. {});", universe.min, universe.max);
    for t in terms {
        let _ = writeln!(s, "    TERM {} := {};", t.name, term_text(&t.term));
    }
}

/// An output's DEFUZZIFY block, METHOD and DEFAULT always written out.
fn write_defuzzify(s: &mut String, v: &OutputVariable) {
    let _ = writeln!(s, "\nDEFUZZIFY {}", v.name);
    write_range_and_terms(s, &v.universe, &v.terms);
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

/// A RULEBLOCK with all four operators written out, then its rules.
fn write_rule_block(s: &mut String, b: &RuleBlock) {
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
        let _ = writeln!(
            s,
            "    RULE {} : IF {} THEN {};",
            r.name,
            expr_text(&r.antecedent),
            consequents_text(&r.consequents)
        );
    }
    s.push_str("END_RULEBLOCK\n");
}

/// `output IS term`, with `WITH w` unless the weight is 1, joined by commas.
fn consequents_text(consequents: &[Consequent]) -> String {
    consequents
        .iter()
        .map(|c| {
            if c.weight == 1.0 {
                format!("{} IS {}", c.variable, c.term)
            } else {
                format!("{} IS {} WITH {}", c.variable, c.term, c.weight)
            }
        })
        .collect::<Vec<_>>()
        .join(", ")
}
