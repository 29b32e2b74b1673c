//! Evaluation: fuzzification, rule strengths, aggregation and exact defuzzification.

use crate::error::EvalError;
use crate::spec::{Aggregation, AndOp, Defuzzifier, Implication, OrOp, Universe};
use crate::system::{
    Antecedent, CBlock, COutput, Compiled, Entry, FuzzySystem, Op, Shape, SimpleRule, Slot,
};
use crate::term::{Term, points_limit};

/// The crisp value of one output after an evaluation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Defuzzified {
    /// At least one rule concluding about the output fired (strength > 0).
    Value(f64),
    /// No rule fired and a default was set (by the file's `DEFAULT` or the caller).
    Default(f64),
    /// No rule fired and no default was set.
    NoRuleFired,
}

impl Defuzzified {
    /// The number, if there is one (a fired value or a default). Never NaN.
    pub fn value(&self) -> Option<f64> {
        match *self {
            Defuzzified::Value(v) | Defuzzified::Default(v) => Some(v),
            Defuzzified::NoRuleFired => None,
        }
    }

    /// Whether some rule fired.
    pub fn fired(&self) -> bool {
        matches!(self, Defuzzified::Value(_))
    }
}

/// One consequent set on one elementary interval, in local coordinate `t ∈ [0, 1]`.
#[derive(Debug, Clone, Copy, Default)]
struct Act {
    /// Strength.
    s: f64,
    /// The term's value at `t = 0` and its slope in `t`.
    l0: f64,
    l1: f64,
    /// Product implication (scale) rather than min (clip).
    prod: bool,
}

impl Act {
    #[inline(always)]
    fn at(&self, t: f64) -> f64 {
        let l = self.l0 + self.l1 * t;
        if self.prod {
            self.s * l
        } else {
            fmin(l, self.s)
        }
    }
}

/// Evaluates one [`FuzzySystem`] repeatedly without allocating: it owns the system and
/// every scratch buffer an evaluation needs, sized once at construction.
#[derive(Debug, Clone)]
pub struct Evaluator {
    system: FuzzySystem,
    mu: Vec<f64>,
    stack: Vec<f64>,
    strength: Vec<f64>,
    active: Vec<Act>,
    points: Vec<f64>,
    degrees: Vec<f64>,
    defaults: Vec<Option<f64>>,
    results: Vec<Defuzzified>,
}

impl Evaluator {
    /// An evaluator for `system`, with the file's defaults.
    pub fn new(system: FuzzySystem) -> Self {
        let c = &system.compiled;
        let max_active = c.outputs.iter().map(|o| o.max_active).max().unwrap_or(0);
        // every pairwise crossing of 2 lines per set, plus the interval ends
        let lines = 2 * max_active;
        let points = 2 + lines * lines.saturating_sub(1) / 2 + lines;
        let degrees = c
            .outputs
            .iter()
            .map(|o| match &o.shape {
                Shape::Singletons { positions, .. } => positions.len(),
                _ => 0,
            })
            .max()
            .unwrap_or(0);
        Self {
            mu: vec![0.0; 2 * c.input_terms.len()],
            stack: vec![0.0; c.max_stack.max(1)],
            strength: vec![0.0; c.total_slots],
            active: vec![Act::default(); max_active],
            points: vec![0.0; points],
            degrees: vec![0.0; degrees],
            defaults: c.outputs.iter().map(|o| o.default).collect(),
            results: vec![Defuzzified::NoRuleFired; c.outputs.len()],
            system,
        }
    }

    /// The system evaluated.
    pub fn system(&self) -> &FuzzySystem {
        &self.system
    }

    /// Overrides the value output `output` reports when no rule fires (`None`: report
    /// [`Defuzzified::NoRuleFired`]). Out-of-range indices are ignored.
    pub fn set_default(&mut self, output: usize, default: Option<f64>) {
        if let Some(d) = self.defaults.get_mut(output) {
            *d = default.filter(|v| v.is_finite());
        }
    }

    /// Evaluates the system at `inputs` (in the system's input order); one result per
    /// output, in output order. Inputs outside their universe are clamped to it; NaN is
    /// an error. Allocates nothing (except to describe an error).
    pub fn evaluate(&mut self, inputs: &[f64]) -> Result<&[Defuzzified], EvalError> {
        let c = &self.system.compiled;
        if inputs.len() != c.input_universes.len() {
            return Err(EvalError::InputCount {
                expected: c.input_universes.len(),
                got: inputs.len(),
            });
        }
        for (i, &x) in inputs.iter().enumerate() {
            if x.is_nan() {
                return Err(EvalError::NanInput {
                    name: self.system.inputs()[i].name.clone(),
                });
            }
            let u = c.input_universes[i].clamp(x);
            let (a, b) = (c.term_starts[i], c.term_starts[i + 1]);
            match &c.trapezoids {
                Some(tr) => {
                    for (m, t) in self.mu[a..b].iter_mut().zip(&tr[a..b]) {
                        *m = crate::term::trapezoid(u, t[0], t[1], t[2], t[3]);
                    }
                }
                None => {
                    for (m, t) in self.mu[a..b].iter_mut().zip(&c.input_terms[a..b]) {
                        *m = t.membership(u);
                    }
                }
            }
        }
        if c.complements {
            let n = c.input_terms.len();
            let (m, comp) = self.mu.split_at_mut(n);
            for (x, y) in comp.iter_mut().zip(m.iter()) {
                *x = 1.0 - y;
            }
        }
        rule_strengths(c, &self.mu, &mut self.stack, &mut self.strength);
        for (oi, o) in c.outputs.iter().enumerate() {
            let s = &self.strength[o.slot_offset..o.slot_offset + o.slots.len()];
            let value = if s.iter().any(|&w| w > 0.0) {
                defuzzify(o, s, &mut self.active, &mut self.points, &mut self.degrees)
            } else {
                None
            };
            self.results[oi] = match (value, self.defaults[oi]) {
                (Some(v), _) => Defuzzified::Value(v),
                (None, Some(d)) => Defuzzified::Default(d),
                (None, None) => Defuzzified::NoRuleFired,
            };
        }
        Ok(&self.results)
    }

    /// Evaluates and returns output `output`'s result (see [`Evaluator::evaluate`]); an
    /// out-of-range `output` gives [`Defuzzified::NoRuleFired`].
    pub fn evaluate_one(
        &mut self,
        inputs: &[f64],
        output: usize,
    ) -> Result<Defuzzified, EvalError> {
        let r = self.evaluate(inputs)?;
        Ok(r.get(output).copied().unwrap_or(Defuzzified::NoRuleFired))
    }

    /// The strength (after `WITH` weights and aggregation of rules sharing a consequent)
    /// with which each term of output `output` was activated by the last evaluation;
    /// written into `out` (resized to the output's term count).
    pub fn term_activations(&self, output: usize, out: &mut Vec<f64>) {
        out.clear();
        let Some(o) = self.system.compiled.outputs.get(output) else {
            return;
        };
        out.resize(self.system.outputs()[output].terms.len(), 0.0);
        for (k, slot) in o.slots.iter().enumerate() {
            let s = self.strength[o.slot_offset + k];
            let t = &mut out[slot.term as usize];
            *t = match o.aggregation {
                Aggregation::Max => t.max(s),
                _ => *t + s,
            };
        }
    }
}

/// `min` for values known not to be NaN (one instruction, unlike `f64::min`).
#[inline(always)]
fn fmin(a: f64, b: f64) -> f64 {
    if a < b { a } else { b }
}

/// `max` for values known not to be NaN.
#[inline(always)]
fn fmax(a: f64, b: f64) -> f64 {
    if a > b { a } else { b }
}

#[inline(always)]
fn and(op: AndOp, a: f64, b: f64) -> f64 {
    match op {
        AndOp::Min => fmin(a, b),
        AndOp::Product => a * b,
        AndOp::BoundedDifference => fmax(a + b - 1.0, 0.0),
    }
}

#[inline(always)]
fn or(op: OrOp, a: f64, b: f64) -> f64 {
    match op {
        OrOp::Max => fmax(a, b),
        OrOp::ProbabilisticSum => a + b - a * b,
        OrOp::BoundedSum => fmin(a + b, 1.0),
    }
}

/// Rules of one simple block: conjunctions of `K` atoms, one consequent each, grouped
/// by first atom (a zero first membership skips the group).
#[inline(always)]
fn simple_rules<const K: usize>(
    groups: &[(u32, u32, u32)],
    rules: &[SimpleRule],
    mu: &[f64],
    strength: &mut [f64],
    and: impl Fn(f64, f64) -> f64,
    combine: impl Fn(f64, f64) -> f64,
) {
    for &(first, start, end) in groups {
        let m = mu[first as usize];
        if m == 0.0 {
            continue;
        }
        for r in &rules[start as usize..end as usize] {
            let mut s = m;
            for &x in &r.atoms[1..K] {
                s = and(s, mu[x as usize]);
            }
            let t = &mut strength[r.slot as usize];
            *t = combine(*t, s * r.weight);
        }
    }
}

fn simple_block<const K: usize>(
    and: AndOp,
    by_max: bool,
    groups: &[(u32, u32, u32)],
    rules: &[SimpleRule],
    mu: &[f64],
    strength: &mut [f64],
) {
    match (and, by_max) {
        (AndOp::Min, true) => simple_rules::<K>(groups, rules, mu, strength, fmin, fmax),
        (op, true) => simple_rules::<K>(
            groups,
            rules,
            mu,
            strength,
            |x, y| self::and(op, x, y),
            fmax,
        ),
        (op, false) => simple_rules::<K>(
            groups,
            rules,
            mu,
            strength,
            |x, y| self::and(op, x, y),
            |x, y| x + y,
        ),
    }
}

fn rule_strengths(c: &Compiled, mu: &[f64], stack: &mut [f64], strength: &mut [f64]) {
    for s in strength.iter_mut() {
        *s = 0.0;
    }
    for b in &c.blocks {
        match b {
            CBlock::Simple {
                arity,
                groups,
                and,
                by_max,
                rules,
            } => {
                let (and, by_max) = (*and, *by_max);
                match arity {
                    1 => simple_block::<1>(and, by_max, groups, rules, mu, strength),
                    2 => simple_block::<2>(and, by_max, groups, rules, mu, strength),
                    3 => simple_block::<3>(and, by_max, groups, rules, mu, strength),
                    _ => simple_block::<4>(and, by_max, groups, rules, mu, strength),
                }
            }
            CBlock::General { start, end } => {
                for r in &c.rules[*start as usize..*end as usize] {
                    general_rule(c, r, mu, stack, strength);
                }
            }
        }
    }
}

fn general_rule(
    c: &Compiled,
    r: &crate::system::CRule,
    mu: &[f64],
    stack: &mut [f64],
    strength: &mut [f64],
) {
    let s = match r.antecedent {
        Antecedent::Atoms { start, end } => {
            let atoms = &c.atoms[start as usize..end as usize];
            let mut s = mu[atoms[0] as usize];
            for &a in &atoms[1..] {
                s = and(r.and, s, mu[a as usize]);
            }
            s
        }
        Antecedent::Program { start, end } => {
            let mut sp = 0usize;
            for op in &c.ops[start as usize..end as usize] {
                match *op {
                    Op::Atom(i) => {
                        stack[sp] = mu[i as usize];
                        sp += 1;
                    }
                    Op::Not => stack[sp - 1] = 1.0 - stack[sp - 1],
                    Op::And(n) | Op::Or(n) => {
                        let base = sp - n as usize;
                        let mut acc = stack[base];
                        for &v in &stack[base + 1..sp] {
                            acc = if matches!(op, Op::And(_)) {
                                and(r.and, acc, v)
                            } else {
                                or(r.or, acc, v)
                            };
                        }
                        stack[base] = acc;
                        sp = base + 1;
                    }
                }
            }
            stack[0]
        }
    };
    if s > 0.0 {
        for k in &c.consequents[r.cons_start as usize..r.cons_end as usize] {
            let w = s * k.weight;
            let slot = &mut strength[k.slot as usize];
            *slot = if k.by_max { fmax(*slot, w) } else { *slot + w };
        }
    }
}

/// The crisp value of one output whose strengths `s` are not all zero; `None` if the
/// aggregated set has no area (strengths so small that the area underflows).
fn defuzzify(
    o: &COutput,
    s: &[f64],
    active: &mut [Act],
    points: &mut [f64],
    degrees: &mut [f64],
) -> Option<f64> {
    // positions are compiled times `o.scale` (1 for every ordinary universe)
    let u = Universe::new(o.universe.min * o.scale, o.universe.max * o.scale);
    let v = match &o.shape {
        Shape::Linear {
            xs,
            starts,
            entries,
            spans,
        } => {
            let mut lin = Linear {
                span: active_span(spans, s)?,
                xs,
                starts,
                entries,
                slots: &o.slots,
                s,
                aggregation: o.aggregation,
                active,
                points,
            };
            linear_value(o.method, u, &mut lin)?
        }
        Shape::Singletons {
            positions,
            slot_position,
        } => {
            let d = &mut degrees[..positions.len()];
            singleton_degrees(o.aggregation, s, slot_position, d);
            singleton_value(o.method, positions, d)?
        }
        Shape::Smooth {
            terms,
            lists,
            knots,
        } => smooth_output_value(o, s, u, terms, lists, knots)?,
    };
    let v = v * o.unscale;
    if v.is_finite() {
        Some(v.clamp(o.universe.min, o.universe.max))
    } else {
        None
    }
}

/// The crisp value of an output with a smooth term (its `terms` and their point lists),
/// in scaled positions over `u`.
fn smooth_output_value(
    o: &COutput,
    s: &[f64],
    u: Universe,
    terms: &[Term],
    lists: &[Option<Vec<(f64, f64)>>],
    knots: &[f64],
) -> Option<f64> {
    // the terms are in the declared unit
    let f = |x: f64, side: Side| {
        smooth_membership(
            terms,
            lists,
            &o.slots,
            s,
            o.aggregation,
            x * o.unscale,
            side,
        )
    };
    // a bound on the aggregate, so that the tolerance is relative to its height
    let height = match o.aggregation {
        Aggregation::Max => s.iter().fold(0.0f64, |m, &w| fmax(m, w)),
        Aggregation::BoundedSum => fmin(s.iter().sum(), 1.0),
        Aggregation::NormalizedSum => s.iter().sum(),
    };
    smooth_value(o.method, u, height, knots, &f)
}

/// The elementary intervals (first, end) that some set with a positive strength
/// touches; `None` if there are none.
fn active_span(spans: &[(u32, u32)], s: &[f64]) -> Option<(usize, usize)> {
    let (mut first, mut end) = (u32::MAX, 0u32);
    for (&(f, e), &w) in spans.iter().zip(s) {
        if w > 0.0 {
            first = first.min(f);
            end = end.max(e);
        }
    }
    (first < end).then_some((first as usize, end as usize))
}

/// The crisp value of a piecewise-linear output by `method` over universe `u`.
fn linear_value(method: Defuzzifier, u: Universe, lin: &mut Linear) -> Option<f64> {
    match method {
        Defuzzifier::Centroid | Defuzzifier::CentroidOfSingletons => linear_centroid(lin),
        Defuzzifier::Bisector => linear_bisector(lin, u),
        Defuzzifier::MeanOfMaximum
        | Defuzzifier::SmallestOfMaximum
        | Defuzzifier::LargestOfMaximum => linear_maximum(method, lin),
    }
}

/// `∫uμ / ∫μ`, summed piece by piece as 2∫μ and 6∫uμ and scaled once at the end.
fn linear_centroid(lin: &mut Linear) -> Option<f64> {
    let (mut area2, mut moment6) = (0.0, 0.0);
    lin.segments(|x0, m0, x1, m1| {
        let (a, m) = segment_integrals_scaled(x0, m0, x1, m1);
        area2 += a;
        moment6 += m;
        true
    });
    (area2 > 0.0).then(|| moment6 / (3.0 * area2))
}

/// Where the area reaches half of the whole, found in the piece that crosses it.
fn linear_bisector(lin: &mut Linear, u: Universe) -> Option<f64> {
    let mut area = 0.0;
    lin.segments(|x0, m0, x1, m1| {
        area += 0.5 * (x1 - x0) * (m0 + m1);
        true
    });
    if area <= 0.0 {
        return None;
    }
    let half = 0.5 * area;
    let (mut cum, mut z) = (0.0, u.max);
    lin.segments(|x0, m0, x1, m1| {
        let a = 0.5 * (x1 - x0) * (m0 + m1);
        if cum + a >= half && a > 0.0 {
            z = x0 + split_linear(x0, m0, x1, m1, half - cum);
            return false;
        }
        cum += a;
        true
    });
    Some(z)
}

/// The smallest, largest or middle position of the maximum (within a relative 1e-12 of
/// the height), from the pieces' ends.
fn linear_maximum(method: Defuzzifier, lin: &mut Linear) -> Option<f64> {
    let mut h: f64 = 0.0;
    lin.segments(|_, m0, _, m1| {
        h = h.max(m0).max(m1);
        true
    });
    if h <= 0.0 {
        return None;
    }
    let eps = h * 1e-12;
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    lin.segments(|x0, m0, x1, m1| {
        if m0 >= h - eps {
            lo = lo.min(x0);
            hi = hi.max(x0);
        }
        if m1 >= h - eps {
            lo = lo.min(x1);
            hi = hi.max(x1);
        }
        true
    });
    Some(pick_max(method, lo, hi))
}

/// The aggregated degree of each singleton position into `d` (zeroed first): the
/// strengths of the slots at a position combined by the output's aggregation.
fn singleton_degrees(aggregation: Aggregation, s: &[f64], slot_position: &[u32], d: &mut [f64]) {
    d.fill(0.0);
    for (k, &w) in s.iter().enumerate() {
        if w > 0.0 {
            let p = &mut d[slot_position[k] as usize];
            *p = match aggregation {
                Aggregation::Max => p.max(w),
                _ => *p + w,
            };
        }
    }
    if aggregation == Aggregation::BoundedSum {
        d.iter_mut().for_each(|x| *x = x.min(1.0));
    }
}

fn pick_max(method: Defuzzifier, lo: f64, hi: f64) -> f64 {
    match method {
        Defuzzifier::SmallestOfMaximum => lo,
        Defuzzifier::LargestOfMaximum => hi,
        _ => 0.5 * (lo + hi),
    }
}

/// `2∫μ` and `6∫uμ` over `[x0, x1]` for μ linear from `m0` to `m1` (exact formulas,
/// scaled to save divisions).
#[inline(always)]
fn segment_integrals_scaled(x0: f64, m0: f64, x1: f64, m1: f64) -> (f64, f64) {
    let w = x1 - x0;
    (
        w * (m0 + m1),
        w * (x0 * (2.0 * m0 + m1) + x1 * (m0 + 2.0 * m1)),
    )
}

/// The distance `τ` into `[x0, x1]` (μ linear from `m0` to `m1`) where `∫_{x0}^{x0+τ} μ`
/// reaches `r`.
fn split_linear(x0: f64, m0: f64, x1: f64, m1: f64, r: f64) -> f64 {
    let w = x1 - x0;
    let k = (m1 - m0) / w;
    // k/2 τ² + m0 τ − r = 0, in the form that does not cancel
    let disc = (m0 * m0 + 2.0 * k * r).max(0.0);
    let denom = m0 + disc.sqrt();
    if denom > 0.0 {
        (2.0 * r / denom).clamp(0.0, w)
    } else {
        0.0
    }
}

/// An output of piecewise-linear terms under given strengths.
struct Linear<'a> {
    /// The elementary intervals to visit.
    span: (usize, usize),
    xs: &'a [f64],
    starts: &'a [u32],
    entries: &'a [Entry],
    slots: &'a [Slot],
    s: &'a [f64],
    aggregation: Aggregation,
    active: &'a mut [Act],
    points: &'a mut [f64],
}

/// A crossing known (by signs) to lie strictly inside (0, 1), kept there: the quotient
/// that locates it may round onto an end (to 1.0 when a strength is below the epsilon),
/// and a crossing on the end would lose the piece before it.
#[inline(always)]
fn inside_unit(t: f64) -> f64 {
    const BELOW_ONE: f64 = 1.0 - f64::EPSILON / 2.0;
    t.clamp(f64::MIN_POSITIVE, BELOW_ONE)
}

impl Linear<'_> {
    /// Calls `f(x0, m0, x1, m1)` for consecutive pieces, left to right, on which the
    /// aggregated membership is exactly linear from `m0` to `m1`; stops when `f` returns
    /// false.
    #[inline(always)]
    fn segments(&mut self, mut f: impl FnMut(f64, f64, f64, f64) -> bool) {
        let by_max = self.aggregation == Aggregation::Max;
        let bounded = self.aggregation == Aggregation::BoundedSum;
        for i in self.span.0..self.span.1 {
            let n = self.activate(i);
            if n == 0 {
                continue;
            }
            let (a, b) = (self.xs[i], self.xs[i + 1]);
            let cont = if n == 1 && !bounded {
                one_set_pieces(self.active[0], a, b, &mut f)
            } else {
                let act = &self.active[..n];
                let np = piece_bounds(act, by_max, self.points);
                pieces(act, by_max, bounded, &self.points[..np], (a, b), &mut f)
            };
            if !cont {
                return;
            }
        }
    }

    /// Puts the sets with a positive strength on elementary interval `i` first in
    /// `active`, as linear forms in `t ∈ [0, 1]` across the interval; how many there are.
    #[inline(always)]
    fn activate(&mut self, i: usize) -> usize {
        let es = &self.entries[self.starts[i] as usize..self.starts[i + 1] as usize];
        let mut n = 0;
        for e in es {
            let s = self.s[e.slot as usize];
            if s > 0.0 {
                self.active[n] = Act {
                    s,
                    l0: e.left,
                    l1: e.right - e.left,
                    prod: self.slots[e.slot as usize].implication == Implication::Product,
                };
                n += 1;
            }
        }
        n
    }
}

/// The pieces of `[a, b]` with one set active and no bound on the sum: the set clipped
/// (two linear pieces at most) or scaled. Calls `f` as [`Linear::segments`] does;
/// false when `f` stops.
#[inline(always)]
fn one_set_pieces(x: Act, a: f64, b: f64, f: &mut impl FnMut(f64, f64, f64, f64) -> bool) -> bool {
    let w = b - a;
    let (m0, m1) = (x.at(0.0), x.at(1.0));
    // the clip level crosses the term strictly inside the interval iff the
    // term is above it at one end and below at the other; test the signs
    // rather than the rounded quotient, which rounds to 1.0 for strengths
    // below the epsilon and would lose the plateau
    let (d0, d1) = (x.s - x.l0, x.s - (x.l0 + x.l1));
    if !x.prod && ((d0 < 0.0 && d1 > 0.0) || (d0 > 0.0 && d1 < 0.0)) {
        let xc = a + w * inside_unit(d0 / x.l1);
        f(a, m0, xc, x.s) && f(xc, x.s, b, m1)
    } else {
        f(a, m0, b, m1)
    }
}

/// Writes into `pts`, sorted, 0, 1 and every point inside (0, 1) where two of the lines
/// of the sets `act` (activated term, clip level) cross: between them the aggregate is
/// linear. Returns how many points it wrote.
#[inline(always)]
fn piece_bounds(act: &[Act], by_max: bool, pts: &mut [f64]) -> usize {
    pts[0] = 0.0;
    let mut np = 1;
    let mut add = |p0: f64, p1: f64, q0: f64, q1: f64| {
        // the lines cross inside (0, 1) iff their difference changes sign there;
        // test before dividing
        let d0 = q0 - p0;
        let d1 = d0 + q1 - p1;
        if (d0 < 0.0 && d1 > 0.0) || (d0 > 0.0 && d1 < 0.0) {
            pts[np] = inside_unit(d0 / (p1 - q1));
            np += 1;
        }
    };
    for (j, x) in act.iter().enumerate() {
        let (xl0, xl1) = if x.prod {
            (x.s * x.l0, x.s * x.l1)
        } else {
            add(x.l0, x.l1, x.s, 0.0);
            (x.l0, x.l1)
        };
        if by_max {
            for y in &act[j + 1..] {
                let (yl0, yl1) = if y.prod {
                    (y.s * y.l0, y.s * y.l1)
                } else {
                    add(xl0, xl1, y.s, 0.0);
                    (y.l0, y.l1)
                };
                add(xl0, xl1, yl0, yl1);
                if !x.prod {
                    add(yl0, yl1, x.s, 0.0);
                }
            }
        }
    }
    pts[np] = 1.0;
    np += 1;
    let pts = &mut pts[..np];
    // insertion sort: a handful of points
    for k in 2..np - 1 {
        let v = pts[k];
        let mut m = k;
        while m > 1 && pts[m - 1] > v {
            pts[m] = pts[m - 1];
            m -= 1;
        }
        pts[m] = v;
    }
    np
}

/// The pieces of `[a, b]` between consecutive points `pts` (from [`piece_bounds`]) of
/// the aggregate of `act` (cut at 1 when `bounded`). Calls `f` as [`Linear::segments`]
/// does; false when `f` stops.
#[inline(always)]
fn pieces(
    act: &[Act],
    by_max: bool,
    bounded: bool,
    pts: &[f64],
    (a, b): (f64, f64),
    f: &mut impl FnMut(f64, f64, f64, f64) -> bool,
) -> bool {
    let w = b - a;
    let mut t0 = 0.0;
    let mut x0 = a;
    for &t1 in &pts[1..] {
        if t1 <= t0 {
            continue;
        }
        let (m0, m1) = piece_ends(act, by_max, t0, t1);
        let x1 = if t1 == 1.0 { b } else { a + w * t1 };
        if bounded && (m0 - 1.0) * (m1 - 1.0) < 0.0 {
            let tc = (1.0 - m0) / (m1 - m0);
            let xc = x0 + (x1 - x0) * tc;
            if !f(x0, fmin(m0, 1.0), xc, 1.0) || !f(xc, 1.0, x1, fmin(m1, 1.0)) {
                return false;
            }
        } else if bounded {
            if !f(x0, fmin(m0, 1.0), x1, fmin(m1, 1.0)) {
                return false;
            }
        } else if !f(x0, m0, x1, m1) {
            return false;
        }
        t0 = t1;
        x0 = x1;
    }
    true
}

/// The aggregate's values at `t0` and `t1`, the ends of a piece on which it is linear.
/// They come from the piece's own linear form (which set dominates, and whether each
/// set is clipped, decided at the midpoint), not from the aggregate at the ends: there a
/// clipped set meets its level and rounding may put it on either side, which for
/// strengths near the epsilon would turn a plateau into a ramp.
#[inline(always)]
fn piece_ends(act: &[Act], by_max: bool, t0: f64, t1: f64) -> (f64, f64) {
    let tm = 0.5 * (t0 + t1);
    let form = |x: &Act| -> (f64, f64) {
        if x.prod {
            (x.s * x.l0, x.s * x.l1)
        } else if x.l0 + x.l1 * tm >= x.s {
            (x.s, 0.0)
        } else {
            (x.l0, x.l1)
        }
    };
    let (c0, c1) = if by_max {
        let mut best = act[0];
        let mut top = best.at(tm);
        for x in &act[1..] {
            let v = x.at(tm);
            if v > top {
                top = v;
                best = *x;
            }
        }
        form(&best)
    } else {
        act.iter()
            .map(form)
            .fold((0.0, 0.0), |(p, q), (u, v)| (p + u, q + v))
    };
    (c0 + c1 * t0, c0 + c1 * t1)
}

fn singleton_value(method: Defuzzifier, x: &[f64], d: &[f64]) -> Option<f64> {
    let total: f64 = d.iter().sum();
    if total <= 0.0 {
        return None;
    }
    Some(match method {
        Defuzzifier::Centroid | Defuzzifier::CentroidOfSingletons => {
            x.iter().zip(d).map(|(x, d)| x * d).sum::<f64>() / total
        }
        Defuzzifier::Bisector => {
            let mut cum = 0.0;
            let mut z = x[x.len() - 1];
            for (xi, di) in x.iter().zip(d) {
                cum += di;
                if cum >= 0.5 * total {
                    z = *xi;
                    break;
                }
            }
            z
        }
        _ => {
            let h = d.iter().fold(0.0f64, |m, &v| m.max(v));
            let lo = x.iter().zip(d).find(|(_, d)| **d == h).map(|p| *p.0)?;
            let hi = x
                .iter()
                .zip(d)
                .rev()
                .find(|(_, d)| **d == h)
                .map(|p| *p.0)?;
            pick_max(method, lo, hi)
        }
    })
}

/// Where a smooth output's aggregate is read: at a point, or as its limit from one side.
/// They differ at a step of a piecewise-linear term (a rectangle's edge), which is always
/// a knot: a panel ending there must see the limit from its own side, or its samples may
/// all agree by accident (a step up to the level of a plateau) and hide a dip between
/// them from the error estimate.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Side {
    At,
    FromLeft,
    FromRight,
}

fn smooth_membership(
    terms: &[Term],
    lists: &[Option<Vec<(f64, f64)>>],
    slots: &[Slot],
    s: &[f64],
    agg: Aggregation,
    x: f64,
    side: Side,
) -> f64 {
    let mut acc = 0.0f64;
    for (slot, &w) in slots.iter().zip(s) {
        if w > 0.0 {
            let k = slot.term as usize;
            let m = match (side, &lists[k]) {
                (Side::At, _) | (_, None) => terms[k].membership(x),
                (side, Some(p)) => points_limit(p, x, side == Side::FromRight),
            };
            let v = match slot.implication {
                Implication::Min => m.min(w),
                Implication::Product => m * w,
            };
            acc = if agg == Aggregation::Max {
                acc.max(v)
            } else {
                acc + v
            };
        }
    }
    if agg == Aggregation::BoundedSum {
        acc.min(1.0)
    } else {
        acc
    }
}

/// Relative tolerance of the adaptive integration of smooth outputs: each of `∫μ` and
/// `∫uμ` is computed to within about `SMOOTH_TOL` times the aggregate's height bound
/// (the largest strength under `MAX`, the capped sum of strengths under the sums) times
/// the universe's width (times its largest |bound| for `∫uμ`).
pub const SMOOTH_TOL: f64 = 1e-11;
/// Deepest bisection of one panel in the adaptive integration.
const MAX_DEPTH: u32 = 40;
/// Grid cells over which a smooth output's maximum is searched before refinement.
pub const SMOOTH_MAX_GRID: usize = 4096;

type Pair = (f64, f64);

/// Adaptive Simpson over `[a, b]` for `(∫f, ∫u f)`, calling `visit(a, b, area, moment)`
/// for each accepted panel in order; returns false when `visit` asked to stop.
#[allow(clippy::too_many_arguments)]
fn simpson(
    f: &impl Fn(f64) -> f64,
    a: f64,
    b: f64,
    fa: f64,
    fm: f64,
    fb: f64,
    whole: Pair,
    tol: Pair,
    depth: u32,
    visit: &mut impl FnMut(f64, f64, f64, f64) -> bool,
) -> bool {
    let m = 0.5 * (a + b);
    let (lm, rm) = (0.5 * (a + m), 0.5 * (m + b));
    let (flm, frm) = (f(lm), f(rm));
    let left = simpson_rule(a, m, fa, flm, fm);
    let right = simpson_rule(m, b, fm, frm, fb);
    let da = left.0 + right.0 - whole.0;
    let dm = left.1 + right.1 - whole.1;
    if depth == 0 || (da.abs() <= 15.0 * tol.0 && dm.abs() <= 15.0 * tol.1) {
        return visit(
            a,
            b,
            left.0 + right.0 + da / 15.0,
            left.1 + right.1 + dm / 15.0,
        );
    }
    let half = (0.5 * tol.0, 0.5 * tol.1);
    simpson(f, a, m, fa, flm, fm, left, half, depth - 1, visit)
        && simpson(f, m, b, fm, frm, fb, right, half, depth - 1, visit)
}

fn simpson_rule(a: f64, b: f64, fa: f64, fm: f64, fb: f64) -> Pair {
    let m = 0.5 * (a + b);
    let h = (b - a) / 6.0;
    (
        h * (fa + 4.0 * fm + fb),
        h * (a * fa + 4.0 * m * fm + b * fb),
    )
}

fn smooth_panels(
    u: Universe,
    height: f64,
    knots: &[f64],
    g: &impl Fn(f64, Side) -> f64,
    visit: &mut impl FnMut(f64, f64, f64, f64) -> bool,
) {
    let f = &|x: f64| g(x, Side::At);
    let scale = u.min.abs().max(u.max.abs()).max(u.width());
    for w in knots.windows(2) {
        let (a, b) = (w[0], w[1]);
        let frac = (b - a) / u.width();
        let tol = (
            SMOOTH_TOL * height * u.width() * frac,
            SMOOTH_TOL * height * u.width() * scale * frac,
        );
        // the panel's own one-sided values at the knots
        let (fa, fm, fb) = (
            g(a, Side::FromRight),
            f(0.5 * (a + b)),
            g(b, Side::FromLeft),
        );
        let whole = simpson_rule(a, b, fa, fm, fb);
        if !simpson(f, a, b, fa, fm, fb, whole, tol, MAX_DEPTH, visit) {
            return;
        }
    }
}

/// The crisp value of a smooth output by `method` over `u`, from its aggregated membership
/// `g` (with one-sided limits at the `knots`), integrated panel by panel.
fn smooth_value(
    method: Defuzzifier,
    u: Universe,
    height: f64,
    knots: &[f64],
    g: &impl Fn(f64, Side) -> f64,
) -> Option<f64> {
    match method {
        Defuzzifier::Centroid | Defuzzifier::CentroidOfSingletons => {
            let (mut area, mut moment) = (0.0, 0.0);
            smooth_panels(u, height, knots, g, &mut |_, _, a, m| {
                area += a;
                moment += m;
                true
            });
            (area > 0.0).then(|| moment / area)
        }
        Defuzzifier::Bisector => smooth_bisector(u, height, knots, g),
        _ => smooth_maximum(method, u, knots, g),
    }
}

/// Where the area reaches half of the whole: the panel that crosses it, bisected with
/// Simpson's rule.
fn smooth_bisector(
    u: Universe,
    height: f64,
    knots: &[f64],
    g: &impl Fn(f64, Side) -> f64,
) -> Option<f64> {
    let f = |x: f64| g(x, Side::At);
    let mut area = 0.0;
    smooth_panels(u, height, knots, g, &mut |_, _, a, _| {
        area += a;
        true
    });
    if area <= 0.0 {
        return None;
    }
    let half = 0.5 * area;
    let mut cum = 0.0;
    let mut z = u.max;
    smooth_panels(u, height, knots, g, &mut |a, b, pa, _| {
        if cum + pa >= half && pa > 0.0 {
            // the panel is small and resolved: bisect with Simpson on [a, z]
            let (mut lo, mut hi) = (a, b);
            for _ in 0..60 {
                let mid = 0.5 * (lo + hi);
                let fa = g(a, Side::FromRight);
                let part = simpson_rule(a, mid, fa, f(0.5 * (a + mid)), f(mid)).0;
                if cum + part < half {
                    lo = mid;
                } else {
                    hi = mid;
                }
            }
            z = 0.5 * (lo + hi);
            return false;
        }
        cum += pa;
        true
    });
    Some(z)
}

/// The smallest, largest or middle position of the maximum (within a relative 1e-9 of
/// the height), sampled on a grid and at the knots, its edges refined by bisection.
fn smooth_maximum(
    method: Defuzzifier,
    u: Universe,
    knots: &[f64],
    g: &impl Fn(f64, Side) -> f64,
) -> Option<f64> {
    let f = |x: f64| g(x, Side::At);
    let n = SMOOTH_MAX_GRID;
    let at = |k: usize| u.min + u.width() * k as f64 / n as f64;
    let mut h = 0.0f64;
    for k in 0..=n {
        h = h.max(f(at(k)));
    }
    for &x in knots {
        h = h.max(f(x));
    }
    if h <= 0.0 {
        return None;
    }
    let eps = h * 1e-9;
    let hit = |x: f64| f(x) >= h - eps;
    // the first and last sample (grid points and knots) at the maximum
    let mut first = (0..=n).map(at).find(|&x| hit(x)).unwrap_or(u.max);
    let mut last = (0..=n).rev().map(at).find(|&x| hit(x)).unwrap_or(u.min);
    if let Some(&x) = knots.iter().find(|&&x| x < first && hit(x)) {
        first = x;
    }
    if let Some(&x) = knots.iter().rev().find(|&&x| x > last && hit(x)) {
        last = x;
    }
    if first > last {
        return None;
    }
    let cell = u.width() / n as f64;
    let lo = maximum_edge(u, cell, first, true, &hit);
    let hi = maximum_edge(u, cell, last, false, &hit);
    Some(pick_max(method, lo, hi))
}

/// The edge of the maximum next to sample `inside` (on its `left` or right), bisected
/// between `inside` and the grid point (of spacing `cell`) outside the maximum.
fn maximum_edge(
    u: Universe,
    cell: f64,
    inside: f64,
    left: bool,
    hit: &impl Fn(f64) -> bool,
) -> f64 {
    let k = ((inside - u.min) / cell).floor();
    let mut outside = if left {
        let g = u.min + k * cell;
        if g < inside { g } else { g - cell }
    } else {
        let g = u.min + (k + 1.0) * cell;
        if g > inside { g } else { g + cell }
    };
    outside = outside.clamp(u.min, u.max);
    let mut inside = inside;
    if outside == inside || hit(outside) {
        return inside;
    }
    for _ in 0..60 {
        let mid = 0.5 * (outside + inside);
        if hit(mid) {
            inside = mid;
        } else {
            outside = mid;
        }
    }
    inside
}
