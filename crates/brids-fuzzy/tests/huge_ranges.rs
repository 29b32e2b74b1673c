//! Universes far from 1 (issue 10 item 6). An output's centroid is `∫uμ / ∫μ`, whose
//! moment grows like the square of the positions: it overflowed near 1.4e154 (the
//! result then read as "no rule fired") and underflowed for tiny universes. Outputs are
//! now computed in positions scaled by a power of two, and a variable whose RANGE and
//! terms span more than the largest finite number is rejected at load.

mod common;

use brids_fuzzy::{Defuzzified, Evaluator, FuzzyError, FuzzySystem, Term};
use common::*;

/// One input `x` on [0, 1] with `hi := ramp 0 1`, one output with `body`, one rule.
fn one_rule(out_body: &str) -> String {
    format!(
        "FUNCTION_BLOCK big
VAR_INPUT x : REAL; END_VAR
VAR_OUTPUT y : REAL; END_VAR
FUZZIFY x
    RANGE := (0 .. 1);
    TERM hi := ramp 0 1;
END_FUZZIFY
DEFUZZIFY y
{out_body}
END_DEFUZZIFY
RULEBLOCK r
    RULE 1 : IF x IS hi THEN y IS a;
END_RULEBLOCK
END_FUNCTION_BLOCK"
    )
}

fn eval_at(text: &str, x: f64) -> Defuzzified {
    let system = FuzzySystem::from_fcl_str(text).expect("valid system");
    Evaluator::new(system).evaluate(&[x]).unwrap()[0]
}

#[test]
fn an_output_universe_of_1_4e154_gives_its_centroid() {
    // x = 1 fires `a` fully; the centroid of triangle (0, 7e153, 1.4e154) is
    // (0 + 7e153 + 1.4e154) / 3 = 7e153. Unscaled, 6∫uμ ≈ 6 · 1.4e154² / 3 ≈ 3.9e308
    // overflowed and the output read "no rule fired".
    for method in ["COG", "COA", "MM", "LM", "RM"] {
        let text = one_rule(&format!(
            "    RANGE := (0 .. 1.4e154);\n    TERM a := trian 0 7e153 1.4e154;\n    METHOD : {method};"
        ));
        let Defuzzified::Value(v) = eval_at(&text, 1.0) else {
            panic!("{method}: no value");
        };
        // symmetric triangle: centroid, bisector and maximum are all its peak
        assert!((v / 7e153 - 1.0).abs() < 1e-15, "{method}: {v:e}");
    }
    // half strength: the clipped triangle is still symmetric about 7e153
    let text = one_rule("    RANGE := (0 .. 1.4e154);\n    TERM a := trian 0 7e153 1.4e154;");
    let Defuzzified::Value(v) = eval_at(&text, 0.5) else {
        panic!("no value at half strength");
    };
    assert!((v / 7e153 - 1.0).abs() < 1e-15, "{v:e}");
}

#[test]
fn the_largest_finite_universes_and_tiny_ones_work() {
    // singletons at the top of the range: (1.7e308 · 1 + 1.6e308 · 1) / 2 overflowed the
    // weighted sum
    let text = one_rule(
        "    RANGE := (1.5e308 .. 1.75e308);\n    TERM a := 1.7e308;\n    TERM b := 1.6e308;",
    )
    .replace(
        "THEN y IS a;",
        "THEN y IS a;\n    RULE 2 : IF x IS hi THEN y IS b;",
    );
    let Defuzzified::Value(v) = eval_at(&text, 1.0) else {
        panic!("no value");
    };
    assert!((v / 1.65e308 - 1.0).abs() < 1e-15, "{v:e}");
    // a universe of width 1e-200: the moment (about 1e-400) underflowed to 0, giving 0
    // for a triangle centred on 2e-200; (1e-200 + 2e-200 + 3e-200) / 3 = 2e-200
    let text = one_rule("    RANGE := (0 .. 4e-200);\n    TERM a := trian 1e-200 2e-200 3e-200;");
    let Defuzzified::Value(v) = eval_at(&text, 1.0) else {
        panic!("no value");
    };
    assert!((v / 2e-200 - 1.0).abs() < 1e-15, "{v:e}");
}

/// The term with every position multiplied by `f` (a power of two).
fn scale_term(t: &Term, f: f64) -> Term {
    match t.clone() {
        Term::Triangle { a, b, c } => Term::Triangle {
            a: a * f,
            b: b * f,
            c: c * f,
        },
        Term::Trapezoid { a, b, c, d } => Term::Trapezoid {
            a: a * f,
            b: b * f,
            c: c * f,
            d: d * f,
        },
        Term::Ramp { start, end } => Term::Ramp {
            start: start * f,
            end: end * f,
        },
        Term::Rectangle { start, end } => Term::Rectangle {
            start: start * f,
            end: end * f,
        },
        Term::Points(p) => Term::Points(p.into_iter().map(|(x, m)| (x * f, m)).collect()),
        Term::Singleton(x) => Term::Singleton(x * f),
        Term::Gaussian { mean, sigma } => Term::Gaussian {
            mean: mean * f,
            sigma: sigma * f,
        },
        Term::Bell { a, b, c } => Term::Bell {
            a: a * f,
            b,
            c: c * f,
        },
        Term::Sigmoid { slope, center } => Term::Sigmoid {
            slope: slope / f,
            center: center * f,
        },
    }
}

/// The system with input positions times `fi` and output positions times `fo`.
fn scaled(s: &FuzzySystem, fi: f64, fo: f64) -> FuzzySystem {
    let mut spec = s.spec().clone();
    for v in &mut spec.inputs {
        v.universe.min *= fi;
        v.universe.max *= fi;
        for t in &mut v.terms {
            t.term = scale_term(&t.term, fi);
        }
    }
    for v in &mut spec.outputs {
        v.universe.min *= fo;
        v.universe.max *= fo;
        v.default = v.default.map(|d| d * fo);
        for t in &mut v.terms {
            t.term = scale_term(&t.term, fo);
        }
    }
    FuzzySystem::from_spec(spec).expect("a scaled valid system is valid")
}

#[test]
fn scaling_every_position_by_a_power_of_two_scales_the_result_exactly() {
    // Multiplying by a power of two is exact and every step of the evaluation (sums,
    // products, quotients, comparisons) commutes with it as long as nothing overflows or
    // underflows; so a system whose positions are 2^k times another's must give exactly
    // 2^k times its result, bit for bit, also where 2^k puts the unscaled moment beyond
    // the range of f64. Exponents on both sides of the ±400 threshold.
    let mut compared = 0;
    for kind in [
        OutputKind::PiecewiseLinear,
        OutputKind::Smooth,
        OutputKind::Singletons,
    ] {
        for seed in 0..30 {
            let base = random_system(seed, kind);
            for (ki, ko) in [(0, 520), (600, -600), (-900, 1000), (450, 399), (0, -1010)] {
                let (fi, fo) = (2f64.powi(ki), 2f64.powi(ko));
                for m in DEFUZZIFIERS {
                    let a = with_method(&base, m);
                    let b = scaled(&a, fi, fo);
                    let (mut ea, mut eb) = (Evaluator::new(a), Evaluator::new(b));
                    for input_seed in 0..4 {
                        let x = random_inputs(ea.system(), 100 * seed + input_seed);
                        let xb: Vec<f64> = x.iter().map(|v| v * fi).collect();
                        let ra = ea.evaluate(&x).unwrap()[0];
                        let rb = eb.evaluate(&xb).unwrap()[0];
                        let want = match ra {
                            Defuzzified::Value(v) => Defuzzified::Value(v * fo),
                            Defuzzified::Default(v) => Defuzzified::Default(v * fo),
                            Defuzzified::NoRuleFired => Defuzzified::NoRuleFired,
                        };
                        assert_eq!(
                            rb, want,
                            "{kind:?} seed {seed} {m:?}, inputs ×2^{ki}, output ×2^{ko}, x {x:?}"
                        );
                        compared += 1;
                    }
                }
            }
        }
    }
    assert_eq!(compared, 3 * 30 * 5 * 5 * 4);
}

fn problems(text: &str) -> Vec<String> {
    match FuzzySystem::from_fcl_str(text) {
        Err(FuzzyError::Invalid { problems, .. }) => {
            problems.iter().map(|p| p.to_string()).collect()
        }
        other => panic!("expected problems, got {other:?}"),
    }
}

#[test]
fn a_variable_spanning_more_than_the_largest_number_is_rejected_naming_its_range() {
    // ±1e308: the width 2e308 is not a finite number. The input's ramp gave NaN
    // memberships (inf / inf), which wrote NaN into surface plots.
    let text = one_rule("    RANGE := (0 .. 1);\n    TERM a := trian 0 0.5 1;").replace(
        "RANGE := (0 .. 1);\n    TERM hi := ramp 0 1;",
        "RANGE := (-1e308 .. 1e308);\n    TERM hi := ramp -1e308 1e308;",
    );
    assert_eq!(
        problems(&text),
        [
            "5:5: the RANGE and terms of `x` reach from -1e308 to 1e308, farther apart than the \
          largest number (about 1.8e308): distances between its values cannot be computed"
        ]
    );
    // a narrow RANGE whose term reaches far: (u − start) / (end − start) = 1 / inf gave 0
    // instead of 0.5 at u = 0
    let text = one_rule("    RANGE := (0 .. 1);\n    TERM a := trian 0 0.5 1;").replace(
        "RANGE := (0 .. 1);\n    TERM hi := ramp 0 1;",
        "RANGE := (-1 .. 1);\n    TERM hi := ramp -1e308 1e308;",
    );
    assert_eq!(problems(&text).len(), 1);
    assert!(problems(&text)[0].starts_with("5:5: the RANGE and terms of `x` reach from -1e308"));
    // the same for an output, at its RANGE line (9)
    let text = one_rule("    RANGE := (-1e308 .. 1e308);\n    TERM a := trian -1e308 0 1e308;");
    assert_eq!(problems(&text).len(), 1, "{:?}", problems(&text));
    assert!(
        problems(&text)[0].starts_with("9:5: the RANGE and terms of `y`"),
        "{:?}",
        problems(&text)
    );
    // just inside the limit is fine: ramp over ±8e307 is 0.5 at 0
    let text = one_rule("    RANGE := (0 .. 1);\n    TERM a := trian 0 0.5 1;").replace(
        "RANGE := (0 .. 1);\n    TERM hi := ramp 0 1;",
        "RANGE := (-8e307 .. 8e307);\n    TERM hi := ramp -8e307 8e307;",
    );
    let system = FuzzySystem::from_fcl_str(&text).unwrap();
    assert_eq!(system.inputs()[0].terms[0].term.membership(0.0), 0.5);
    // triangle (0, 0.5, 1) clipped at 0.5 is symmetric: centroid 0.5
    assert_eq!(eval_at(&text, 0.0), Defuzzified::Value(0.5));
}
