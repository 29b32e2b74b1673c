//! Random systems and a brute-force reference evaluation, shared by the property tests.
#![allow(dead_code)]

use brids_fuzzy::*;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// What kind of terms a random output gets.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum OutputKind {
    PiecewiseLinear,
    Smooth,
    Singletons,
}

/// A breakpoint on a 1/1000 grid of the universe (beyond it by up to 20 %): on the
/// reference's midpoint grid, so that steps fall between samples.
fn grid_x(rng: &mut ChaCha8Rng, u: Universe) -> f64 {
    let k: i32 = rng.random_range(-200..=1200);
    u.min + u.width() * f64::from(k) / 1000.0
}

fn sorted_grid(rng: &mut ChaCha8Rng, u: Universe, n: usize) -> Vec<f64> {
    let mut v: Vec<f64> = (0..n).map(|_| grid_x(rng, u)).collect();
    v.sort_by(f64::total_cmp);
    v
}

pub fn random_pl_term(rng: &mut ChaCha8Rng, u: Universe) -> Term {
    match rng.random_range(0..5) {
        0 => {
            let v = sorted_grid(rng, u, 3);
            Term::Triangle {
                a: v[0],
                b: v[1],
                c: v[2],
            }
        }
        1 => {
            let v = sorted_grid(rng, u, 4);
            Term::Trapezoid {
                a: v[0],
                b: v[1],
                c: v[2],
                d: v[3],
            }
        }
        2 => Term::Ramp {
            start: grid_x(rng, u),
            end: grid_x(rng, u),
        },
        3 => {
            let v = sorted_grid(rng, u, 2);
            Term::Rectangle {
                start: v[0],
                end: v[1],
            }
        }
        _ => {
            let n = rng.random_range(2..=5);
            let xs = sorted_grid(rng, u, n);
            let mut pts: Vec<(f64, f64)> = Vec::new();
            for x in xs {
                // at most two points per x
                let dup = pts.len() >= 2 && pts[pts.len() - 1].0 == x && pts[pts.len() - 2].0 == x;
                if !dup {
                    pts.push((x, rng.random_range(0.0..=1.0)));
                }
            }
            Term::Points(pts)
        }
    }
}

pub fn random_smooth_term(rng: &mut ChaCha8Rng, u: Universe) -> Term {
    let w = u.width();
    let c = u.min + w * rng.random_range(0.0..1.0);
    match rng.random_range(0..3) {
        0 => Term::Gaussian {
            mean: c,
            sigma: w * rng.random_range(0.03..0.4),
        },
        1 => Term::Bell {
            a: w * rng.random_range(0.05..0.4),
            b: rng.random_range(0.5..4.0),
            c,
        },
        _ => {
            let s = rng.random_range(2.0..40.0) / w;
            Term::Sigmoid {
                slope: if rng.random_bool(0.5) { s } else { -s },
                center: c,
            }
        }
    }
}

fn random_universe(rng: &mut ChaCha8Rng) -> Universe {
    let lo = f64::from(rng.random_range(-10..=10)) * 0.5;
    let w = [0.5, 1.0, 2.0, 10.0, 20.0][rng.random_range(0..5)];
    Universe::new(lo, lo + w)
}

fn random_expr(rng: &mut ChaCha8Rng, inputs: &[InputVariable], depth: u32) -> Expr {
    let atom = |rng: &mut ChaCha8Rng| {
        let v = &inputs[rng.random_range(0..inputs.len())];
        let t = &v.terms[rng.random_range(0..v.terms.len())];
        Expr::Is {
            variable: v.name.clone(),
            term: t.name.clone(),
            negated: rng.random_bool(0.15),
        }
    };
    if depth == 0 || rng.random_bool(0.4) {
        return atom(rng);
    }
    match rng.random_range(0..4) {
        0 => Expr::Not(Box::new(random_expr(rng, inputs, depth - 1))),
        1 => Expr::Or(
            (0..rng.random_range(2..=3))
                .map(|_| random_expr(rng, inputs, depth - 1))
                .collect(),
        ),
        _ => Expr::And(
            (0..rng.random_range(2..=3))
                .map(|_| random_expr(rng, inputs, depth - 1))
                .collect(),
        ),
    }
}

/// A random valid system with one output of the given kind.
pub fn random_system(seed: u64, kind: OutputKind) -> FuzzySystem {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    loop {
        let spec = random_spec(&mut rng, kind);
        if let Ok(s) = FuzzySystem::from_spec(spec) {
            return s;
        }
    }
}

fn random_spec(rng: &mut ChaCha8Rng, kind: OutputKind) -> SystemSpec {
    let n_in = rng.random_range(1..=3);
    let inputs: Vec<InputVariable> = (0..n_in)
        .map(|i| {
            let u = random_universe(rng);
            let n = rng.random_range(1..=4);
            InputVariable {
                name: format!("in{i}"),
                universe: u,
                terms: (0..n)
                    .map(|k| NamedTerm::new(format!("t{k}"), random_pl_term(rng, u)))
                    .collect(),
            }
        })
        .collect();
    let u = random_universe(rng);
    let n_out = rng.random_range(1..=5);
    let terms = (0..n_out)
        .map(|k| {
            let term = match kind {
                OutputKind::PiecewiseLinear => random_pl_term(rng, u),
                OutputKind::Smooth => {
                    if rng.random_bool(0.7) {
                        random_smooth_term(rng, u)
                    } else {
                        random_pl_term(rng, u)
                    }
                }
                OutputKind::Singletons => Term::Singleton(
                    u.min + u.width() * f64::from(rng.random_range(0..=100)) / 100.0,
                ),
            };
            NamedTerm::new(format!("o{k}"), term)
        })
        .collect::<Vec<_>>();
    let method = match kind {
        OutputKind::Singletons if rng.random_bool(0.5) => Defuzzifier::CentroidOfSingletons,
        _ => Defuzzifier::Centroid,
    };
    let output = OutputVariable {
        name: "out".into(),
        universe: u,
        terms,
        method,
        default: if rng.random_bool(0.5) {
            Some(u.min)
        } else {
            None
        },
    };
    let mut block = RuleBlock::new("rules");
    block.and = [AndOp::Min, AndOp::Product, AndOp::BoundedDifference][rng.random_range(0..3)];
    block.or = [OrOp::Max, OrOp::ProbabilisticSum, OrOp::BoundedSum][rng.random_range(0..3)];
    block.implication = [Implication::Min, Implication::Product][rng.random_range(0..2)];
    block.aggregation = [
        Aggregation::Max,
        Aggregation::BoundedSum,
        Aggregation::NormalizedSum,
    ][rng.random_range(0..3)];
    let n_rules = rng.random_range(1..=7);
    for r in 0..n_rules {
        let k = rng.random_range(0..n_out);
        block.rules.push(Rule {
            name: format!("{}", r + 1),
            antecedent: random_expr(rng, &inputs, 2),
            consequents: vec![Consequent {
                variable: "out".into(),
                term: format!("o{k}"),
                weight: if rng.random_bool(0.7) {
                    1.0
                } else {
                    rng.random_range(0.1..1.0)
                },
            }],
        });
    }
    SystemSpec {
        name: "random".into(),
        inputs,
        outputs: vec![output],
        rule_blocks: vec![block],
    }
}

/// Random crisp inputs, sometimes outside the universes.
pub fn random_inputs(system: &FuzzySystem, seed: u64) -> Vec<f64> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0x9e37_79b9_7f4a_7c15);
    system
        .inputs()
        .iter()
        .map(|v| {
            v.universe.min - 0.1 * v.universe.width()
                + 1.2 * v.universe.width() * rng.random_range(0.0..1.0)
        })
        .collect()
}

fn expr_value(e: &Expr, s: &FuzzySystem, x: &[f64], b: &RuleBlock) -> f64 {
    match e {
        Expr::Is {
            variable,
            term,
            negated,
        } => {
            let i = s.input_index(variable).unwrap();
            let v = &s.inputs()[i];
            let t = v.terms.iter().find(|t| &t.name == term).unwrap();
            let m = t
                .term
                .membership(x[i].clamp(v.universe.min, v.universe.max));
            if *negated { 1.0 - m } else { m }
        }
        Expr::Not(inner) => 1.0 - expr_value(inner, s, x, b),
        Expr::And(v) => v
            .iter()
            .map(|e| expr_value(e, s, x, b))
            .reduce(|p, q| match b.and {
                AndOp::Min => p.min(q),
                AndOp::Product => p * q,
                AndOp::BoundedDifference => (p + q - 1.0).max(0.0),
            })
            .unwrap(),
        Expr::Or(v) => v
            .iter()
            .map(|e| expr_value(e, s, x, b))
            .reduce(|p, q| match b.or {
                OrOp::Max => p.max(q),
                OrOp::ProbabilisticSum => p + q - p * q,
                OrOp::BoundedSum => (p + q).min(1.0),
            })
            .unwrap(),
    }
}

/// `(term index, strength, implication, aggregation)` of every consequent on output 0.
pub fn activations(s: &FuzzySystem, x: &[f64]) -> (Vec<(usize, f64, Implication)>, Aggregation) {
    let out = &s.outputs()[0];
    let mut acts = Vec::new();
    let mut agg = Aggregation::Max;
    for b in s.rule_blocks() {
        for r in &b.rules {
            let w = expr_value(&r.antecedent, s, x, b);
            for c in &r.consequents {
                let t = out.terms.iter().position(|t| t.name == c.term).unwrap();
                acts.push((t, w * c.weight, b.implication));
                agg = b.aggregation;
            }
        }
    }
    (acts, agg)
}

/// The aggregated membership of output 0 at `u`, pointwise from the definitions.
pub fn aggregated(
    s: &FuzzySystem,
    acts: &[(usize, f64, Implication)],
    agg: Aggregation,
    u: f64,
) -> f64 {
    let out = &s.outputs()[0];
    let mut acc = 0.0f64;
    for &(t, w, imp) in acts {
        if w <= 0.0 {
            continue;
        }
        let m = out.terms[t].term.membership(u);
        let v = match imp {
            Implication::Min => m.min(w),
            Implication::Product => m * w,
        };
        acc = if agg == Aggregation::Max {
            acc.max(v)
        } else {
            acc + v
        };
    }
    if agg == Aggregation::BoundedSum {
        acc.min(1.0)
    } else {
        acc
    }
}

/// Midpoint reference over `n` cells: `(area, centroid, bisector)`.
pub fn midpoint_reference(s: &FuzzySystem, x: &[f64], n: usize) -> (f64, f64, f64) {
    let (acts, agg) = activations(s, x);
    let u = s.outputs()[0].universe;
    let h = u.width() / n as f64;
    let mut mu = Vec::with_capacity(n);
    let (mut area, mut moment) = (0.0, 0.0);
    for k in 0..n {
        let p = u.min + (k as f64 + 0.5) * h;
        let m = aggregated(s, &acts, agg, p);
        mu.push(m);
        area += m;
        moment += m * p;
    }
    let mut cum = 0.0;
    let mut bis = u.max;
    for (k, m) in mu.iter().enumerate() {
        if cum + m >= 0.5 * area && *m > 0.0 {
            bis = u.min + h * (k as f64 + (0.5 * area - cum) / m);
            break;
        }
        cum += m;
    }
    (
        area * h,
        if area > 0.0 { moment / area } else { f64::NAN },
        bis,
    )
}

/// The same system with another defuzzifier on output 0.
pub fn with_method(s: &FuzzySystem, method: Defuzzifier) -> FuzzySystem {
    let mut spec = s.spec().clone();
    spec.outputs[0].method = method;
    FuzzySystem::from_spec(spec).unwrap()
}

/// Every defuzzifier that applies to any output kind (COGS needs all singletons).
pub const DEFUZZIFIERS: [Defuzzifier; 5] = [
    Defuzzifier::Centroid,
    Defuzzifier::Bisector,
    Defuzzifier::MeanOfMaximum,
    Defuzzifier::SmallestOfMaximum,
    Defuzzifier::LargestOfMaximum,
];
