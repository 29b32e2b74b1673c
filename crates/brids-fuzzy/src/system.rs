//! Validation of a [`SystemSpec`] into a [`FuzzySystem`], and what is precomputed then.

use crate::error::{FuzzyError, Location, Problem};
use crate::names::NameIndex;
use crate::number::Compact;
use crate::spec::*;
use crate::term::{Term, points_limit};
use std::collections::{HashMap, HashSet};
use std::path::Path;

/// Words the FCL reader reserves; no variable or term may be called so.
pub(crate) const RESERVED: &[&str] = &[
    "FUNCTION_BLOCK",
    "END_FUNCTION_BLOCK",
    "VAR_INPUT",
    "VAR_OUTPUT",
    "END_VAR",
    "FUZZIFY",
    "END_FUZZIFY",
    "DEFUZZIFY",
    "END_DEFUZZIFY",
    "RULEBLOCK",
    "END_RULEBLOCK",
    "TERM",
    "RANGE",
    "METHOD",
    "DEFAULT",
    "ACT",
    "ACCU",
    "AND",
    "OR",
    "NOT",
    "IF",
    "THEN",
    "IS",
    "WITH",
    "RULE",
    "REAL",
    "NC",
];

pub(crate) fn is_identifier(s: &str) -> bool {
    let mut c = s.chars();
    match c.next() {
        Some(f) if f.is_ascii_alphabetic() || f == '_' => {}
        _ => return false,
    }
    c.all(|ch| ch.is_ascii_alphanumeric() || ch == '_')
        && !RESERVED.iter().any(|r| r.eq_ignore_ascii_case(s))
}

/// Source locations of a spec's elements, parallel to its vectors.
#[derive(Debug, Default, Clone)]
pub(crate) struct SourceMap {
    pub inputs: Vec<Option<Location>>,
    /// Where each input's RANGE is.
    pub input_ranges: Vec<Option<Location>>,
    pub input_terms: Vec<Vec<Option<Location>>>,
    pub outputs: Vec<Option<Location>>,
    pub output_ranges: Vec<Option<Location>>,
    pub output_terms: Vec<Vec<Option<Location>>>,
    pub blocks: Vec<Option<Location>>,
    pub rules: Vec<Vec<Option<Location>>>,
}

fn at<T: Copy>(v: &[T], i: usize) -> Option<T> {
    v.get(i).copied()
}

fn at2(v: &[Vec<Option<Location>>], i: usize, j: usize) -> Option<Location> {
    v.get(i).and_then(|x| x.get(j)).copied().flatten()
}

/// A validated, immutable Mamdani system. Build it from FCL or from a [`SystemSpec`];
/// evaluate it with an [`crate::Evaluator`].
#[derive(Debug, Clone)]
pub struct FuzzySystem {
    spec: SystemSpec,
    pub(crate) compiled: Compiled,
}

impl PartialEq for FuzzySystem {
    /// Two systems are equal when their descriptions are (the precomputed tables follow).
    fn eq(&self, other: &Self) -> bool {
        self.spec == other.spec
    }
}

impl FuzzySystem {
    /// Parses and validates FCL text. Never panics; errors carry line and column.
    pub fn from_fcl_str(text: &str) -> Result<Self, FuzzyError> {
        let (spec, map, problems) = crate::fcl::parse(text)?;
        Self::build(spec, &map, problems)
    }

    /// Reads, parses and validates an FCL file; errors name the file.
    pub fn from_fcl_file(path: &Path) -> Result<Self, FuzzyError> {
        let text = std::fs::read_to_string(path).map_err(|source| FuzzyError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        Self::from_fcl_text(&text, path)
    }

    /// Parses and validates FCL text read from `path` by any reader (a file, a copy
    /// built into a program); errors name `path`.
    pub fn from_fcl_text(text: &str, path: &Path) -> Result<Self, FuzzyError> {
        Self::from_fcl_str(text).map_err(|e| e.in_file(path.to_path_buf()))
    }

    /// Validates a description built in code, reporting every problem at once.
    pub fn from_spec(spec: SystemSpec) -> Result<Self, FuzzyError> {
        Self::build(spec, &SourceMap::default(), Vec::new())
    }

    fn build(
        spec: SystemSpec,
        map: &SourceMap,
        mut problems: Vec<Problem>,
    ) -> Result<Self, FuzzyError> {
        validate(&spec, map, &mut problems);
        if !problems.is_empty() {
            problems.sort_by_key(|p| p.location);
            return Err(FuzzyError::Invalid {
                file: None,
                problems,
            });
        }
        let compiled = compile(&spec);
        Ok(Self { spec, compiled })
    }

    /// The system as canonical FCL; reading it back gives an equal system, and writing
    /// that again gives the same text.
    pub fn to_fcl(&self) -> String {
        crate::fcl::write(&self.spec)
    }

    /// The description the system was built from.
    pub fn spec(&self) -> &SystemSpec {
        &self.spec
    }

    /// The function block's name.
    pub fn name(&self) -> &str {
        &self.spec.name
    }

    /// Inputs in evaluation order.
    pub fn inputs(&self) -> &[InputVariable] {
        &self.spec.inputs
    }

    /// Outputs in result order.
    pub fn outputs(&self) -> &[OutputVariable] {
        &self.spec.outputs
    }

    /// The rule blocks.
    pub fn rule_blocks(&self) -> &[RuleBlock] {
        &self.spec.rule_blocks
    }

    /// Total number of rules over all blocks.
    pub fn rule_count(&self) -> usize {
        self.spec.rule_blocks.iter().map(|b| b.rules.len()).sum()
    }

    /// Position of the input called `name`.
    pub fn input_index(&self, name: &str) -> Option<usize> {
        self.spec.inputs.iter().position(|v| v.name == name)
    }

    /// Position of the output called `name`.
    pub fn output_index(&self, name: &str) -> Option<usize> {
        self.spec.outputs.iter().position(|v| v.name == name)
    }

    /// Whether every term of output `index` is piecewise linear or a singleton, so that
    /// its defuzzified value is exact (up to floating-point rounding).
    pub fn output_is_exact(&self, index: usize) -> bool {
        self.compiled
            .outputs
            .get(index)
            .is_some_and(|o| !matches!(o.shape, Shape::Smooth { .. }))
    }
}

// ---------------------------------------------------------------- validation

/// The inputs' and outputs' names, for lookups per rule.
struct Names<'a> {
    inputs: NameIndex<'a>,
    outputs: NameIndex<'a>,
}

impl<'a> Names<'a> {
    fn new(spec: &'a SystemSpec) -> Self {
        Names {
            inputs: NameIndex::new(spec.inputs.iter().map(|v| (v.name.as_str(), &v.terms[..]))),
            outputs: NameIndex::new(spec.outputs.iter().map(|v| (v.name.as_str(), &v.terms[..]))),
        }
    }
}

fn validate(spec: &SystemSpec, map: &SourceMap, out: &mut Vec<Problem>) {
    let mut push =
        |location: Option<Location>, message: String| out.push(Problem { location, message });
    check_system(spec, &mut push);
    check_variable_names(spec, map, &mut push);
    for (i, v) in spec.inputs.iter().enumerate() {
        check_input(v, i, map, &mut push);
    }
    for (i, v) in spec.outputs.iter().enumerate() {
        check_output(v, i, map, &mut push);
    }
    check_rules(spec, map, &mut push);
}

/// The function block's name and that it has inputs and outputs at all.
fn check_system(spec: &SystemSpec, push: &mut impl FnMut(Option<Location>, String)) {
    if !spec.name.is_empty() && !is_identifier(&spec.name) {
        push(
            None,
            format!(
                "function block name `{}` is not a valid identifier",
                spec.name
            ),
        );
    }
    if spec.inputs.is_empty() {
        push(None, "the system has no input variable".into());
    }
    if spec.outputs.is_empty() {
        push(None, "the system has no output variable".into());
    }
}

/// Every variable's name is an identifier, unique over inputs and outputs, and it has terms.
fn check_variable_names(
    spec: &SystemSpec,
    map: &SourceMap,
    push: &mut impl FnMut(Option<Location>, String),
) {
    // sets, not vectors: a file may hold hundreds of thousands of names, and a scan per
    // name would make the check quadratic (problems are still reported in source order)
    let mut seen: HashSet<&str> = HashSet::new();
    let vars = spec
        .inputs
        .iter()
        .enumerate()
        .map(|(i, v)| (&v.name, &v.terms, at(&map.inputs, i).flatten(), "input"))
        .chain(
            spec.outputs
                .iter()
                .enumerate()
                .map(|(i, v)| (&v.name, &v.terms, at(&map.outputs, i).flatten(), "output")),
        );
    for (name, terms, loc, kind) in vars {
        if !is_identifier(name) {
            push(
                loc,
                format!("{kind} name `{name}` is not a valid identifier or is reserved"),
            );
        }
        if !seen.insert(name.as_str()) {
            push(loc, format!("variable `{name}` is declared more than once"));
        }
        if terms.is_empty() {
            push(loc, format!("{kind} `{name}` has no terms"));
        }
    }
}

/// Input `i`: its universe and terms, and that each term reaches into the universe.
fn check_input(
    v: &InputVariable,
    i: usize,
    map: &SourceMap,
    push: &mut impl FnMut(Option<Location>, String),
) {
    let loc = at(&map.inputs, i).flatten();
    let range_loc = at(&map.input_ranges, i).flatten().or(loc);
    check_universe(&v.name, v.universe, range_loc, push);
    check_terms(&v.name, &v.terms, i, &map.input_terms, push);
    if universe_ok(v.universe) && check_extent(&v.name, v.universe, &v.terms, range_loc, push) {
        for (j, t) in v.terms.iter().enumerate() {
            if t.term.check().is_empty() && !term_reaches(&t.term, v.universe) {
                push(
                    at2(&map.input_terms, i, j),
                    format!(
                        "term `{}` of `{}` lies outside its universe [{}, {}]",
                        t.name,
                        v.name,
                        Compact(v.universe.min),
                        Compact(v.universe.max)
                    ),
                );
            }
        }
    }
}

/// Output `i`: its universe and terms, the kinds of its terms against its method, its
/// DEFAULT, and that each term has area inside the universe.
fn check_output(
    v: &OutputVariable,
    i: usize,
    map: &SourceMap,
    push: &mut impl FnMut(Option<Location>, String),
) {
    let loc = at(&map.outputs, i).flatten();
    let range_loc = at(&map.output_ranges, i).flatten().or(loc);
    check_universe(&v.name, v.universe, range_loc, push);
    check_terms(&v.name, &v.terms, i, &map.output_terms, push);
    let singles = v.terms.iter().filter(|t| t.term.is_singleton()).count();
    if singles > 0 && singles < v.terms.len() {
        push(
            loc,
            format!(
                "output `{}` mixes singleton and non-singleton terms; a singleton has no \
                 area, so its weight in a centroid would be undefined",
                v.name
            ),
        );
    }
    if v.method == Defuzzifier::CentroidOfSingletons && singles < v.terms.len() {
        push(
            loc,
            format!(
                "output `{}` uses COGS but not all its terms are singletons",
                v.name
            ),
        );
    }
    if let Some(d) = v.default
        && !d.is_finite()
    {
        push(loc, format!("output `{}` has a non-finite DEFAULT", v.name));
    }
    if universe_ok(v.universe) && check_extent(&v.name, v.universe, &v.terms, range_loc, push) {
        check_output_areas(v, i, map, push);
    }
}

/// Each valid term of output `i` has area inside its universe (a singleton: lies in it).
fn check_output_areas(
    v: &OutputVariable,
    i: usize,
    map: &SourceMap,
    push: &mut impl FnMut(Option<Location>, String),
) {
    for (j, t) in v.terms.iter().enumerate() {
        if !t.term.check().is_empty() {
            continue;
        }
        let ok = match &t.term {
            Term::Singleton(x) => *x >= v.universe.min && *x <= v.universe.max,
            term => match term.points() {
                Some(p) => area_within(&p, v.universe) > 0.0,
                None => true,
            },
        };
        if !ok {
            push(
                at2(&map.output_terms, i, j),
                format!(
                    "term `{}` of output `{}` has no area inside its universe [{}, {}]",
                    t.name,
                    v.name,
                    Compact(v.universe.min),
                    Compact(v.universe.max)
                ),
            );
        }
    }
}

/// What checking the rules keeps from block to block.
struct RuleCheck<'a> {
    names: Names<'a>,
    /// Per output: the aggregation of the first block that concludes about it, and that
    /// block's name (all blocks must agree).
    aggregation: Vec<Option<(Aggregation, &'a str)>>,
    /// Per output: whether some rule concludes about it.
    used: Vec<bool>,
}

/// The rule blocks and their rules; that there are rules, and that every output is
/// concluded about.
fn check_rules(
    spec: &SystemSpec,
    map: &SourceMap,
    push: &mut impl FnMut(Option<Location>, String),
) {
    let mut check = RuleCheck {
        names: Names::new(spec),
        aggregation: vec![None; spec.outputs.len()],
        used: vec![false; spec.outputs.len()],
    };
    let mut total_rules = 0;
    let mut block_names: HashSet<&str> = HashSet::new();
    for (bi, b) in spec.rule_blocks.iter().enumerate() {
        let bloc = at(&map.blocks, bi).flatten();
        if !is_identifier(&b.name) {
            push(
                bloc,
                format!(
                    "rule block name `{}` is not a valid identifier or is reserved",
                    b.name
                ),
            );
        }
        if !block_names.insert(b.name.as_str()) {
            push(
                bloc,
                format!("rule block `{}` is declared more than once", b.name),
            );
        }
        let mut rule_names: HashSet<&str> = HashSet::with_capacity(b.rules.len());
        for (ri, r) in b.rules.iter().enumerate() {
            total_rules += 1;
            let loc = at2(&map.rules, bi, ri).or(bloc);
            check.rule(b, r, &mut rule_names, (loc, bloc), push);
        }
    }
    if total_rules == 0 {
        push(None, "the system has no rules".into());
    }
    for (oi, o) in spec.outputs.iter().enumerate() {
        if !check.used[oi] {
            push(
                at(&map.outputs, oi).flatten(),
                format!("output `{}` is the consequent of no rule", o.name),
            );
        }
    }
}

impl<'a> RuleCheck<'a> {
    /// Rule `r` of block `b`: its name (unique in the block), condition and consequents;
    /// `(loc, bloc)` is where the rule and its block are.
    fn rule(
        &mut self,
        b: &'a RuleBlock,
        r: &'a Rule,
        rule_names: &mut HashSet<&'a str>,
        (loc, bloc): (Option<Location>, Option<Location>),
        push: &mut impl FnMut(Option<Location>, String),
    ) {
        let who = format!("rule `{}` of block `{}`", r.name, b.name);
        let numeric = !r.name.is_empty() && r.name.chars().all(|c| c.is_ascii_digit());
        if !numeric && !is_identifier(&r.name) {
            push(
                loc,
                format!("{who}: a rule name must be a number or an identifier"),
            );
        }
        if !rule_names.insert(r.name.as_str()) {
            push(loc, format!("{who} is declared more than once"));
        }
        check_expr(&self.names, &r.antecedent, &who, loc, push);
        if r.consequents.is_empty() {
            push(loc, format!("{who} has no consequent"));
        }
        for c in &r.consequents {
            self.consequent(b, c, &who, (loc, bloc), push);
        }
    }

    /// One consequent: its weight, its output and term, and that its block aggregates
    /// the output as the other blocks concluding about it do.
    fn consequent(
        &mut self,
        b: &'a RuleBlock,
        c: &Consequent,
        who: &str,
        (loc, bloc): (Option<Location>, Option<Location>),
        push: &mut impl FnMut(Option<Location>, String),
    ) {
        if !(c.weight.is_finite() && (0.0..=1.0).contains(&c.weight)) {
            push(loc, format!("{who}: weight {} is not in [0, 1]", c.weight));
        }
        match self.names.outputs.var(&c.variable) {
            Some(oi) => {
                self.used[oi] = true;
                if self.names.outputs.term(oi, &c.term).is_none() {
                    push(
                        loc,
                        format!("{who}: output `{}` has no term `{}`", c.variable, c.term),
                    );
                }
                match self.aggregation[oi] {
                    None => self.aggregation[oi] = Some((b.aggregation, &b.name)),
                    Some((a, other)) if a != b.aggregation => push(
                        bloc,
                        format!(
                            "blocks `{other}` and `{}` aggregate output `{}` differently",
                            b.name, c.variable
                        ),
                    ),
                    _ => {}
                }
            }
            None if self.names.inputs.var(&c.variable).is_some() => push(
                loc,
                format!("{who} concludes about `{}`, which is an input", c.variable),
            ),
            None => push(
                loc,
                format!("{who}: unknown output variable `{}`", c.variable),
            ),
        }
    }
}

fn universe_ok(u: Universe) -> bool {
    u.min.is_finite() && u.max.is_finite() && u.min < u.max
}

fn check_universe(
    name: &str,
    u: Universe,
    loc: Option<Location>,
    push: &mut impl FnMut(Option<Location>, String),
) {
    if !(u.min.is_finite() && u.max.is_finite()) {
        push(loc, format!("the RANGE of `{name}` is not finite"));
    } else if u.min >= u.max {
        push(
            loc,
            format!(
                "the RANGE of `{name}` is empty or inverted: ({} .. {})",
                Compact(u.min),
                Compact(u.max)
            ),
        );
    }
}

/// Whether the RANGE bounds of a variable and the points of its (valid) piecewise-linear
/// terms lie within a finite distance of each other; if not, says so. Evaluation and the
/// checks below subtract any two of them (a term's slope, an input's distance from a
/// foot): beyond the largest finite number the difference is infinite and the
/// memberships NaN or wrong.
fn check_extent(
    name: &str,
    u: Universe,
    terms: &[NamedTerm],
    loc: Option<Location>,
    push: &mut impl FnMut(Option<Location>, String),
) -> bool {
    let (mut lo, mut hi) = (u.min, u.max);
    for t in terms {
        if let (true, Some(p)) = (t.term.check().is_empty(), t.term.points()) {
            for (x, _) in p {
                lo = lo.min(x);
                hi = hi.max(x);
            }
        }
    }
    let ok = (hi - lo).is_finite();
    if !ok {
        push(
            loc,
            format!(
                "the RANGE and terms of `{name}` reach from {} to {}, farther apart than the \
                 largest number (about 1.8e308): distances between its values cannot be computed",
                Compact(lo),
                Compact(hi)
            ),
        );
    }
    ok
}

fn check_terms(
    var: &str,
    terms: &[NamedTerm],
    vi: usize,
    locs: &[Vec<Option<Location>>],
    push: &mut impl FnMut(Option<Location>, String),
) {
    let mut names: HashSet<&str> = HashSet::with_capacity(terms.len());
    for (j, t) in terms.iter().enumerate() {
        let loc = at2(locs, vi, j);
        if !is_identifier(&t.name) {
            push(
                loc,
                format!(
                    "term name `{}` of `{var}` is not a valid identifier or is reserved",
                    t.name
                ),
            );
        }
        if !names.insert(t.name.as_str()) {
            push(
                loc,
                format!("term `{}` of `{var}` is defined more than once", t.name),
            );
        }
        for m in t.term.check() {
            push(loc, format!("term `{}` of `{var}`: {m}", t.name));
        }
    }
}

fn check_expr(
    names: &Names,
    e: &Expr,
    who: &str,
    loc: Option<Location>,
    push: &mut impl FnMut(Option<Location>, String),
) {
    match e {
        Expr::Is { variable, term, .. } => match names.inputs.var(variable) {
            Some(v) => {
                if names.inputs.term(v, term).is_none() {
                    push(
                        loc,
                        format!("{who}: input `{variable}` has no term `{term}`"),
                    );
                }
            }
            None if names.outputs.var(variable).is_some() => push(
                loc,
                format!(
                    "{who} uses output `{variable}` in its condition; only inputs may appear there"
                ),
            ),
            None => push(loc, format!("{who}: unknown input variable `{variable}`")),
        },
        Expr::Not(inner) => check_expr(names, inner, who, loc, push),
        Expr::And(v) | Expr::Or(v) => {
            if v.len() < 2 {
                push(loc, format!("{who}: AND/OR needs at least two operands"));
            }
            for x in v {
                check_expr(names, x, who, loc, push);
            }
        }
    }
}

/// Whether a term is non-zero somewhere in the universe.
fn term_reaches(t: &Term, u: Universe) -> bool {
    match t {
        Term::Singleton(x) => *x >= u.min && *x <= u.max,
        term => match term.points() {
            Some(p) => {
                let mut xs: Vec<f64> = p.iter().map(|q| q.0.clamp(u.min, u.max)).collect();
                xs.push(u.min);
                xs.push(u.max);
                xs.iter().any(|&x| crate::term::points_eval(&p, x) > 0.0)
                    || area_within(&p, u) > 0.0
            }
            None => true,
        },
    }
}

/// `∫ μ` over the universe for a point list.
pub(crate) fn area_within(p: &[(f64, f64)], u: Universe) -> f64 {
    let xs = breakpoints(std::slice::from_ref(&p.to_vec()), u);
    xs.windows(2)
        .map(|w| {
            let l = points_limit(p, w[0], true);
            let r = points_limit(p, w[1], false);
            0.5 * (w[1] - w[0]) * (l + r)
        })
        .sum()
}

/// Sorted distinct breakpoints of point lists inside the universe, with its ends.
fn breakpoints(lists: &[Vec<(f64, f64)>], u: Universe) -> Vec<f64> {
    let mut xs = vec![u.min, u.max];
    for p in lists {
        for &(x, _) in p {
            if x > u.min && x < u.max {
                xs.push(x);
            }
        }
    }
    xs.sort_by(f64::total_cmp);
    xs.dedup();
    xs
}

// ---------------------------------------------------------------- compiled form

/// One input term in the form fastest to evaluate.
#[derive(Debug, Clone)]
pub(crate) enum FastTerm {
    Trapezoid { a: f64, b: f64, c: f64, d: f64 },
    Other(Term),
}

impl FastTerm {
    #[inline(always)]
    pub(crate) fn membership(&self, u: f64) -> f64 {
        match self {
            FastTerm::Trapezoid { a, b, c, d } => crate::term::trapezoid(u, *a, *b, *c, *d),
            FastTerm::Other(t) => t.membership(u),
        }
    }
}

/// A step of a rule condition in postfix form.
#[derive(Debug, Clone, Copy)]
pub(crate) enum Op {
    /// Push `mu[index]` (memberships, then their complements).
    Atom(u32),
    Not,
    And(u32),
    Or(u32),
}

/// How a rule's strength is computed.
#[derive(Debug, Clone, Copy)]
pub(crate) enum Antecedent {
    /// Conjunction of `mu[atoms[start..end]]`.
    Atoms { start: u32, end: u32 },
    /// Postfix program `ops[start..end]`.
    Program { start: u32, end: u32 },
}

/// A conjunction of up to [`SIMPLE_ATOMS`] atoms with one consequent.
#[derive(Debug, Clone, Copy)]
pub(crate) struct SimpleRule {
    pub atoms: [u32; SIMPLE_ATOMS],
    pub slot: u32,
    pub weight: f64,
}

/// Most atoms of a rule on the fast path.
pub(crate) const SIMPLE_ATOMS: usize = 4;

/// A rule block compiled for speed.
#[derive(Debug, Clone)]
pub(crate) enum CBlock {
    /// Every rule a conjunction of `arity` atoms with one consequent: rule `r` reads
    /// `mu[atoms[r*arity..(r+1)*arity]]` and feeds `slots[r]` with weight `weights[r]`.
    /// Rules are sorted by their first atom; `groups` lists `(first atom, first rule,
    /// end rule)`, so that a zero first membership skips the whole group (every AND
    /// operator gives 0 when one operand is 0).
    Simple {
        arity: usize,
        groups: Vec<(u32, u32, u32)>,
        and: AndOp,
        by_max: bool,
        rules: Vec<SimpleRule>,
    },
    /// Rules `rules[start..end]`, evaluated one by one.
    General { start: u32, end: u32 },
}

#[derive(Debug, Clone)]
pub(crate) struct CRule {
    pub antecedent: Antecedent,
    pub and: AndOp,
    pub or: OrOp,
    /// Consequents `consequents[start..end]`.
    pub cons_start: u32,
    pub cons_end: u32,
}

#[derive(Debug, Clone, Copy)]
pub(crate) struct CCons {
    /// Index into the evaluator's flat strength buffer.
    pub slot: u32,
    pub weight: f64,
    /// Whether strengths meeting in the slot combine by max (else by sum).
    pub by_max: bool,
}

/// A consequent set as it enters the aggregation: a term under an implication.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Slot {
    pub term: u32,
    pub implication: Implication,
}

/// One term's linear piece on one elementary interval of an output.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Entry {
    /// Slot index local to the output.
    pub slot: u32,
    /// One-sided limits at the interval's ends.
    pub left: f64,
    pub right: f64,
}

#[derive(Debug, Clone)]
pub(crate) enum Shape {
    /// Every term piecewise linear: elementary intervals `xs[i]..xs[i+1]`, on which each
    /// term is one linear piece; `entries[starts[i]..starts[i+1]]` lists the non-zero ones.
    Linear {
        xs: Vec<f64>,
        starts: Vec<u32>,
        entries: Vec<Entry>,
        /// Per slot, the elementary intervals `first..end` where its term is non-zero
        /// (only those touched by some active slot are visited).
        spans: Vec<(u32, u32)>,
    },
    /// Every term a singleton: sorted distinct positions, and each slot's position.
    Singletons {
        positions: Vec<f64>,
        slot_position: Vec<u32>,
    },
    /// Some term smooth: adaptive integration; `knots` split the universe first (every
    /// step of a piecewise-linear term is one). `lists` holds the piecewise-linear terms'
    /// points, for their one-sided limits at the knots.
    Smooth {
        terms: Vec<Term>,
        lists: Vec<Option<Vec<(f64, f64)>>>,
        knots: Vec<f64>,
    },
}

#[derive(Debug, Clone)]
pub(crate) struct COutput {
    /// The universe as declared (results are clamped to it).
    pub universe: Universe,
    /// Positions in the compiled form (the universe here, breakpoints, singleton
    /// positions, knots) are the declared ones times this power of two; see
    /// [`position_scale`].
    pub scale: f64,
    /// `1 / scale`, exactly: turns a result back into the declared unit.
    pub unscale: f64,
    pub method: Defuzzifier,
    pub aggregation: Aggregation,
    pub default: Option<f64>,
    /// First slot in the evaluator's flat strength buffer.
    pub slot_offset: usize,
    pub slots: Vec<Slot>,
    pub shape: Shape,
    /// Most entries on one elementary interval (Linear only).
    pub max_active: usize,
}

#[derive(Debug, Clone)]
pub(crate) struct Compiled {
    pub input_universes: Vec<Universe>,
    /// Input terms, flattened over inputs; input `i` owns `term_starts[i]..term_starts[i+1]`.
    pub input_terms: Vec<FastTerm>,
    /// The same terms as `[a, b, c, d]` when every one is a triangle or trapezoid.
    pub trapezoids: Option<Vec<[f64; 4]>>,
    pub term_starts: Vec<usize>,
    /// Whether some condition negates a term (complements are then computed).
    pub complements: bool,
    pub blocks: Vec<CBlock>,
    pub rules: Vec<CRule>,
    pub atoms: Vec<u32>,
    pub ops: Vec<Op>,
    pub consequents: Vec<CCons>,
    pub outputs: Vec<COutput>,
    pub total_slots: usize,
    pub max_stack: usize,
}

fn compile(spec: &SystemSpec) -> Compiled {
    let (input_terms, term_starts) = fast_input_terms(spec);
    let n_terms = input_terms.len();
    let names = Names::new(spec);
    let term_index = |var: &str, term: &str, negated: bool| -> u32 {
        let vi = names.inputs.var(var).unwrap_or(0);
        let ti = names.inputs.term(vi, term).unwrap_or(0);
        (term_starts[vi] + ti + if negated { n_terms } else { 0 }) as u32
    };
    let aggregation = output_aggregations(spec, &names);
    let mut code = RuleCode::new(spec.outputs.len());
    for b in &spec.rule_blocks {
        for r in &b.rules {
            code.rule(b, r, &names, &aggregation, &term_index);
        }
    }
    let (outputs, total_slots) = compile_outputs(spec, &mut code.slots, &aggregation);
    let consequents: Vec<CCons> = code
        .consequents
        .into_iter()
        .map(|(oi, slot, weight)| CCons {
            slot: (outputs[oi].slot_offset as u32) + slot,
            weight,
            by_max: outputs[oi].aggregation == Aggregation::Max,
        })
        .collect();
    let blocks = compile_blocks(spec, &code.rules, &code.atoms, &consequents);
    let complements = code.atoms.iter().any(|&a| a as usize >= n_terms)
        || code
            .ops
            .iter()
            .any(|o| matches!(o, Op::Atom(a) if *a as usize >= n_terms));
    let trapezoids = input_terms
        .iter()
        .map(|t| match *t {
            FastTerm::Trapezoid { a, b, c, d } => Some([a, b, c, d]),
            FastTerm::Other(_) => None,
        })
        .collect();
    Compiled {
        trapezoids,
        complements,
        blocks,
        input_universes: spec.inputs.iter().map(|v| v.universe).collect(),
        input_terms,
        term_starts,
        rules: code.rules,
        atoms: code.atoms,
        ops: code.ops,
        consequents,
        outputs,
        total_slots,
        max_stack: code.max_stack,
    }
}

/// All inputs' terms in one list (triangles as trapezoids), and where each input's
/// terms start in it (with the end as the last entry).
fn fast_input_terms(spec: &SystemSpec) -> (Vec<FastTerm>, Vec<usize>) {
    let mut input_terms = Vec::new();
    let mut term_starts = vec![0];
    for v in &spec.inputs {
        for t in &v.terms {
            input_terms.push(match t.term {
                Term::Triangle { a, b, c } => FastTerm::Trapezoid { a, b, c: b, d: c },
                Term::Trapezoid { a, b, c, d } => FastTerm::Trapezoid { a, b, c, d },
                ref other => FastTerm::Other(other.clone()),
            });
        }
        term_starts.push(input_terms.len());
    }
    (input_terms, term_starts)
}

/// Each output's aggregation: that of the blocks concluding about it (validation made
/// them agree), MAX for an output no rule names.
fn output_aggregations(spec: &SystemSpec, names: &Names) -> Vec<Aggregation> {
    let mut aggregation = vec![Aggregation::Max; spec.outputs.len()];
    for b in &spec.rule_blocks {
        for r in &b.rules {
            for c in &r.consequents {
                if let Some(oi) = names.outputs.var(&c.variable) {
                    aggregation[oi] = b.aggregation;
                }
            }
        }
    }
    aggregation
}

/// The rules in evaluation form, before the outputs' slots are laid out in one buffer.
struct RuleCode {
    rules: Vec<CRule>,
    atoms: Vec<u32>,
    ops: Vec<Op>,
    /// Per consequent: its output, its slot local to the output, its weight.
    consequents: Vec<(usize, u32, f64)>,
    max_stack: usize,
    /// Per output: its slots.
    slots: Vec<Vec<Slot>>,
    /// Per output: the shared slot of each (term, product implication).
    shared: Vec<HashMap<(u32, bool), usize>>,
}

impl RuleCode {
    fn new(n_outputs: usize) -> Self {
        RuleCode {
            rules: Vec::new(),
            atoms: Vec::new(),
            ops: Vec::new(),
            consequents: Vec::new(),
            max_stack: 1,
            slots: vec![Vec::new(); n_outputs],
            shared: vec![HashMap::new(); n_outputs],
        }
    }

    /// Compiles rule `r` of block `b`.
    fn rule(
        &mut self,
        b: &RuleBlock,
        r: &Rule,
        names: &Names,
        aggregation: &[Aggregation],
        term_index: &impl Fn(&str, &str, bool) -> u32,
    ) {
        let antecedent = self.antecedent(&r.antecedent, term_index);
        let cons_start = self.consequents.len() as u32;
        for c in &r.consequents {
            let oi = names.outputs.var(&c.variable).unwrap_or(0);
            let term = names.outputs.term(oi, &c.term).unwrap_or(0) as u32;
            let slot = self.slot(oi, term, b.implication, aggregation[oi]);
            self.consequents.push((oi, slot as u32, c.weight));
        }
        self.rules.push(CRule {
            antecedent,
            and: b.and,
            or: b.or,
            cons_start,
            cons_end: self.consequents.len() as u32,
        });
    }

    /// A condition as a list of atoms when it is a plain conjunction, else as a program.
    fn antecedent(
        &mut self,
        e: &Expr,
        term_index: &impl Fn(&str, &str, bool) -> u32,
    ) -> Antecedent {
        match conjunction_atoms(e) {
            Some(list) => {
                let start = self.atoms.len() as u32;
                for (var, term, negated) in list {
                    self.atoms.push(term_index(var, term, negated));
                }
                Antecedent::Atoms {
                    start,
                    end: self.atoms.len() as u32,
                }
            }
            None => {
                let start = self.ops.len() as u32;
                let depth = emit(e, &mut self.ops, term_index);
                self.max_stack = self.max_stack.max(depth);
                Antecedent::Program {
                    start,
                    end: self.ops.len() as u32,
                }
            }
        }
    }

    /// The slot of output `oi` that `term` under `implication` feeds. Consequents of one
    /// term share a slot where their sets combine into one anyway: under MAX
    /// aggregation, or under PROD implication (sets scaled by strengths add up to one
    /// scaled by their sum).
    fn slot(
        &mut self,
        oi: usize,
        term: u32,
        implication: Implication,
        aggregation: Aggregation,
    ) -> usize {
        let share = aggregation == Aggregation::Max || implication == Implication::Product;
        let key = (term, implication == Implication::Product);
        let found = if share {
            self.shared[oi].get(&key).copied()
        } else {
            None
        };
        match found {
            Some(s) => s,
            None => {
                self.slots[oi].push(Slot { term, implication });
                if share {
                    self.shared[oi].insert(key, self.slots[oi].len() - 1);
                }
                self.slots[oi].len() - 1
            }
        }
    }
}

/// The outputs with their slots laid out one after another in one buffer, and the
/// buffer's length.
fn compile_outputs(
    spec: &SystemSpec,
    slots: &mut [Vec<Slot>],
    aggregation: &[Aggregation],
) -> (Vec<COutput>, usize) {
    let mut outputs = Vec::new();
    let mut offset = 0;
    for (oi, o) in spec.outputs.iter().enumerate() {
        let s = std::mem::take(&mut slots[oi]);
        let (shape, max_active) = output_shape(o, &s);
        let (scale, unscale) = position_scale(o.universe);
        outputs.push(COutput {
            universe: o.universe,
            scale,
            unscale,
            shape: shape.scaled(scale),
            method: o.method,
            aggregation: aggregation[oi],
            default: o.default,
            slot_offset: offset,
            max_active,
            slots: s,
        });
        offset += outputs[oi].slots.len();
    }
    (outputs, offset)
}

/// The rule blocks: blocks of plain conjunctions with one consequent each take the
/// fast path, the others are evaluated rule by rule.
fn compile_blocks(
    spec: &SystemSpec,
    rules: &[CRule],
    atoms: &[u32],
    consequents: &[CCons],
) -> Vec<CBlock> {
    let mut blocks = Vec::new();
    let mut first = 0usize;
    for b in &spec.rule_blocks {
        let range = first..first + b.rules.len();
        first = range.end;
        match simple_block(b, range.clone(), rules, atoms, consequents) {
            Some(block) => blocks.push(block),
            None => blocks.push(CBlock::General {
                start: range.start as u32,
                end: range.end as u32,
            }),
        }
    }
    blocks
}

/// The runs of rules (positions in `order`, sorted by first atom) that share their first
/// atom: `(first atom, first position, end position)`.
fn first_atom_groups(order: &[usize], first_atom: impl Fn(usize) -> u32) -> Vec<(u32, u32, u32)> {
    let mut groups: Vec<(u32, u32, u32)> = Vec::new();
    for (pos, &k) in order.iter().enumerate() {
        let f = first_atom(k);
        match groups.last_mut() {
            Some(g) if g.0 == f => g.2 = pos as u32 + 1,
            _ => groups.push((f, pos as u32, pos as u32 + 1)),
        }
    }
    groups
}

/// Block `b` (rules `range`) on the fast path, if every rule is a conjunction of the
/// same number of atoms (at most [`SIMPLE_ATOMS`]) with one consequent, all combined
/// the same way; its rules sorted and grouped by their first atom.
fn simple_block(
    b: &RuleBlock,
    range: std::ops::Range<usize>,
    rules: &[CRule],
    atoms: &[u32],
    consequents: &[CCons],
) -> Option<CBlock> {
    let simple = b.rules.iter().all(|r| r.consequents.len() == 1)
        && range
            .clone()
            .all(|k| matches!(rules[k].antecedent, Antecedent::Atoms { .. }));
    let arity = |k: usize| match rules[k].antecedent {
        Antecedent::Atoms { start, end } => (end - start) as usize,
        Antecedent::Program { .. } => 0,
    };
    let a0 = range.clone().next().map(arity).unwrap_or(0);
    let by_max = |k: usize| consequents[rules[k].cons_start as usize].by_max;
    let m0 = range.clone().next().map(by_max).unwrap_or(true);
    if !(simple
        && !range.is_empty()
        && a0 <= SIMPLE_ATOMS
        && range.clone().all(|k| arity(k) == a0 && by_max(k) == m0))
    {
        return None;
    }
    let mut order: Vec<usize> = range.collect();
    let first_atom = |k: usize| match rules[k].antecedent {
        Antecedent::Atoms { start, .. } => atoms[start as usize],
        Antecedent::Program { .. } => 0,
    };
    order.sort_by_key(|&k| (first_atom(k), k));
    let groups = first_atom_groups(&order, first_atom);
    let mut simple_rules = Vec::new();
    for k in order {
        let mut a = [0u32; SIMPLE_ATOMS];
        if let Antecedent::Atoms { start, end } = rules[k].antecedent {
            a[..a0].copy_from_slice(&atoms[start as usize..end as usize]);
        }
        let c = consequents[rules[k].cons_start as usize];
        simple_rules.push(SimpleRule {
            atoms: a,
            slot: c.slot,
            weight: c.weight,
        });
    }
    Some(CBlock::Simple {
        arity: a0,
        groups,
        and: b.and,
        by_max: m0,
        rules: simple_rules,
    })
}

/// The atoms of a condition that is one atom or a conjunction of atoms.
fn conjunction_atoms(e: &Expr) -> Option<Vec<(&str, &str, bool)>> {
    match e {
        Expr::Is {
            variable,
            term,
            negated,
        } => Some(vec![(variable.as_str(), term.as_str(), *negated)]),
        Expr::And(v) => v
            .iter()
            .map(|x| match x {
                Expr::Is {
                    variable,
                    term,
                    negated,
                } => Some((variable.as_str(), term.as_str(), *negated)),
                _ => None,
            })
            .collect(),
        _ => None,
    }
}

/// Appends the postfix form of `e`; returns the stack depth it needs.
fn emit(e: &Expr, ops: &mut Vec<Op>, idx: &impl Fn(&str, &str, bool) -> u32) -> usize {
    match e {
        Expr::Is {
            variable,
            term,
            negated,
        } => {
            ops.push(Op::Atom(idx(variable, term, *negated)));
            1
        }
        Expr::Not(inner) => {
            let d = emit(inner, ops, idx);
            ops.push(Op::Not);
            d
        }
        Expr::And(v) | Expr::Or(v) => {
            let mut depth = 0;
            for (k, x) in v.iter().enumerate() {
                depth = depth.max(k + emit(x, ops, idx));
            }
            ops.push(if matches!(e, Expr::And(_)) {
                Op::And(v.len() as u32)
            } else {
                Op::Or(v.len() as u32)
            });
            depth
        }
    }
}

/// How output `o`'s aggregated set is computed from the strengths of its `slots`, and
/// how many sets at most are active on one elementary interval.
fn output_shape(o: &OutputVariable, slots: &[Slot]) -> (Shape, usize) {
    if o.terms.iter().all(|t| t.term.is_singleton()) {
        return (singletons_shape(o, slots), 0);
    }
    let lists: Option<Vec<Vec<(f64, f64)>>> = o.terms.iter().map(|t| t.term.points()).collect();
    match lists {
        Some(lists) => linear_shape(o.universe, &lists, slots),
        None => (smooth_shape(o), 0),
    }
}

/// An output of singletons: its distinct positions, sorted, and each slot's position.
fn singletons_shape(o: &OutputVariable, slots: &[Slot]) -> Shape {
    let mut positions: Vec<f64> = o
        .terms
        .iter()
        .map(|t| match t.term {
            Term::Singleton(x) => x,
            _ => 0.0,
        })
        .collect();
    positions.sort_by(f64::total_cmp);
    positions.dedup();
    let slot_position = slots
        .iter()
        .map(|s| {
            let x = match o.terms[s.term as usize].term {
                Term::Singleton(x) => x,
                _ => 0.0,
            };
            positions.iter().position(|&p| p == x).unwrap_or(0) as u32
        })
        .collect();
    Shape::Singletons {
        positions,
        slot_position,
    }
}

/// An output of piecewise-linear terms (point `lists`) over `u`: its elementary
/// intervals and each slot's linear piece on each interval it is non-zero on.
fn linear_shape(u: Universe, lists: &[Vec<(f64, f64)>], slots: &[Slot]) -> (Shape, usize) {
    let xs = breakpoints(lists, u);
    let intervals = xs.len() - 1;
    // each slot's non-zero pieces, slot by slot; visiting only the intervals its
    // term can reach keeps this linear when an output has many narrow terms
    let mut found: Vec<(u32, Entry)> = Vec::new();
    let mut spans = vec![(u32::MAX, 0u32); slots.len()];
    for (si, s) in slots.iter().enumerate() {
        let p = &lists[s.term as usize];
        for wi in reach(p, &xs) {
            let left = points_limit(p, xs[wi], true);
            let right = points_limit(p, xs[wi + 1], false);
            if left > 0.0 || right > 0.0 {
                spans[si].0 = spans[si].0.min(wi as u32);
                spans[si].1 = wi as u32 + 1;
                let slot = si as u32;
                found.push((wi as u32, Entry { slot, left, right }));
            }
        }
    }
    // interval by interval, slots in order within each (the sort is stable)
    found.sort_by_key(|e| e.0);
    let mut starts = vec![0u32; intervals + 1];
    for &(wi, _) in &found {
        starts[wi as usize + 1] += 1;
    }
    let mut max_active = 0;
    for i in 0..intervals {
        max_active = max_active.max(starts[i + 1] as usize);
        starts[i + 1] += starts[i];
    }
    let entries: Vec<Entry> = found.into_iter().map(|e| e.1).collect();
    (
        Shape::Linear {
            xs,
            starts,
            entries,
            spans,
        },
        max_active,
    )
}

/// An output with a smooth term: its terms and the knots that split the universe into
/// integration panels (the terms' features, and a uniform grid).
fn smooth_shape(o: &OutputVariable) -> Shape {
    let u = o.universe;
    let mut knots = vec![u.min, u.max];
    for t in &o.terms {
        let extra: Vec<f64> = match &t.term {
            Term::Gaussian { mean, .. } => vec![*mean],
            Term::Bell { a, c, .. } => vec![*c - *a, *c, *c + *a],
            Term::Sigmoid { center, .. } => vec![*center],
            Term::Singleton(x) => vec![*x],
            other => other
                .points()
                .map(|p| p.iter().map(|q| q.0).collect())
                .unwrap_or_default(),
        };
        knots.extend(extra.into_iter().filter(|&x| x > u.min && x < u.max));
    }
    // a uniform grid so that no feature narrower than the universe hides
    // between samples
    for k in 1..SMOOTH_PANELS {
        knots.push(u.min + u.width() * k as f64 / SMOOTH_PANELS as f64);
    }
    knots.sort_by(f64::total_cmp);
    knots.dedup();
    Shape::Smooth {
        terms: o.terms.iter().map(|t| t.term.clone()).collect(),
        lists: o.terms.iter().map(|t| t.term.points()).collect(),
        knots,
    }
}

/// Magnitudes of an output's positions beyond which it is computed scaled. The centroid's
/// `6·∫uμ` grows like the square of the positions: near 1.4e154 it overflows (the
/// result then read as "no rule fired"), at 2^400 it is about 2^800, far from it; small
/// universes underflow the same way.
const UNSCALED_EXPONENT: i32 = 400;

/// The power of two `scale` (and its exact inverse) by which an output's positions are
/// multiplied in the compiled form: 1 when the largest magnitude of the universe's
/// bounds is within `2^±400` (every ordinary system: its results are then exactly those
/// of the unscaled arithmetic), else the power that brings that magnitude into
/// `[1, 2)`. Multiplying by a power of two is exact, so a scaled evaluation rounds as
/// an unscaled one would if the exponent range were wider.
pub(crate) fn position_scale(u: Universe) -> (f64, f64) {
    let m = u.min.abs().max(u.max.abs());
    let e = if m > 0.0 && m.is_finite() {
        m.log2().floor() as i32
    } else {
        0
    };
    if e.abs() < UNSCALED_EXPONENT {
        return (1.0, 1.0);
    }
    // 2^-e and 2^e built from their exponent bits (both normal numbers)
    let e = e.clamp(-1000, 1022);
    let pow2 = |k: i32| f64::from_bits(((1023 + k) as u64) << 52);
    (pow2(-e), pow2(e))
}

impl Shape {
    /// The same shape with every position multiplied by `scale` (a power of two).
    fn scaled(self, scale: f64) -> Self {
        if scale == 1.0 {
            return self;
        }
        let times = |v: Vec<f64>| v.into_iter().map(|x| x * scale).collect();
        match self {
            Shape::Linear {
                xs,
                starts,
                entries,
                spans,
            } => Shape::Linear {
                xs: times(xs),
                starts,
                entries,
                spans,
            },
            Shape::Singletons {
                positions,
                slot_position,
            } => Shape::Singletons {
                positions: times(positions),
                slot_position,
            },
            Shape::Smooth {
                terms,
                lists,
                knots,
            } => Shape::Smooth {
                terms,
                lists,
                knots: times(knots),
            },
        }
    }
}

/// The elementary intervals `xs[i]..xs[i + 1]` on which a point list can be non-zero: all
/// of them beyond an end whose membership is non-zero, else those between its first and
/// last point (one more on each side, for safety: the caller tests each).
fn reach(p: &[(f64, f64)], xs: &[f64]) -> std::ops::Range<usize> {
    let intervals = xs.len() - 1;
    let (first, last) = (p[0], p[p.len() - 1]);
    let lo = if first.1 > 0.0 {
        0
    } else {
        xs.partition_point(|&x| x < first.0).saturating_sub(1)
    };
    let hi = if last.1 > 0.0 {
        intervals
    } else {
        xs.partition_point(|&x| x <= last.0).min(intervals)
    };
    lo..hi.max(lo)
}

/// Uniform panels the universe of a smooth output is cut into before adaptive refinement.
pub(crate) const SMOOTH_PANELS: usize = 64;
