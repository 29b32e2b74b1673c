//! Operators, defuzzifiers, defaults and input handling on small hand-computed systems.

use brids_fuzzy::*;

/// x on [0, 1] with lo = ramp(1, 0) (1 at 0, 0 at 1) and hi = ramp(0, 1);
/// y on [0, 10] with a = trian(0, 2, 4), b = trian(6, 8, 10).
fn two_sets(method: &str, act: &str, rules: &str) -> Evaluator {
    let text = format!(
        "FUNCTION_BLOCK t
VAR_INPUT x : REAL; END_VAR
VAR_OUTPUT y : REAL; END_VAR
FUZZIFY x
    RANGE := (0 .. 1);
    TERM lo := ramp 1 0;
    TERM hi := ramp 0 1;
END_FUZZIFY
DEFUZZIFY y
    RANGE := (0 .. 10);
    TERM a := trian 0 2 4;
    TERM b := trian 6 8 10;
    METHOD : {method};
END_DEFUZZIFY
RULEBLOCK r
    ACT : {act};
{rules}
END_RULEBLOCK
END_FUNCTION_BLOCK"
    );
    Evaluator::new(FuzzySystem::from_fcl_str(&text).unwrap_or_else(|e| panic!("{e}")))
}

const LO_A_HI_B: &str = "RULE 1 : IF x IS lo THEN y IS a;\nRULE 2 : IF x IS hi THEN y IS b;";

fn at(e: &mut Evaluator, x: f64) -> f64 {
    e.evaluate(&[x]).unwrap()[0].value().unwrap()
}

fn close(got: f64, want: f64) {
    assert!((got - want).abs() < 1e-12, "got {got}, want {want}");
}

#[test]
fn defuzzifiers_on_two_clipped_sets() {
    // x = 0.25: lo = 0.75, hi = 0.25. a clipped at 0.75 = trap(0, 1.5, 2.5, 4), area
    // 0.75·(4 + 1)/2 = 1.875, centroid 2; b clipped at 0.25 = trap(6, 6.5, 9.5, 10),
    // area 0.25·(4 + 3)/2 = 0.875, centroid 8.
    // COG = (1.875·2 + 0.875·8)/2.75 = 10.75/2.75 = 43/11.
    close(
        at(&mut two_sets("COG", "MIN", LO_A_HI_B), 0.25),
        43.0 / 11.0,
    );
    // COA: half the area is 1.375. [0, 1.5] holds 0.5625, [1.5, 2.5] 0.75 (1.3125 in
    // all); the last 0.0625 lies on a's falling side μ = 0.75 − 0.5τ from 2.5:
    // 0.75τ − 0.25τ² = 0.0625 ⇒ τ² − 3τ + 0.25 = 0 ⇒ τ = (3 − √8)/2.
    close(
        at(&mut two_sets("COA", "MIN", LO_A_HI_B), 0.25),
        2.5 + (3.0 - 8f64.sqrt()) / 2.0,
    );
    // maximum 0.75 on [1.5, 2.5]
    close(at(&mut two_sets("LM", "MIN", LO_A_HI_B), 0.25), 1.5);
    close(at(&mut two_sets("RM", "MIN", LO_A_HI_B), 0.25), 2.5);
    close(at(&mut two_sets("MM", "MIN", LO_A_HI_B), 0.25), 2.0);
}

#[test]
fn product_implication_scales() {
    // x = 0.25: a scaled by 0.75 (area 0.75·2 = 1.5, centroid 2), b by 0.25 (area 0.5,
    // centroid 8): COG = (3 + 4)/2 = 3.5; the maximum is a's peak, 2.
    close(at(&mut two_sets("COG", "PROD", LO_A_HI_B), 0.25), 3.5);
    close(at(&mut two_sets("LM", "PROD", LO_A_HI_B), 0.25), 2.0);
    close(at(&mut two_sets("RM", "PROD", LO_A_HI_B), 0.25), 2.0);
}

#[test]
fn rules_sharing_a_consequent_combine_through_the_aggregation() {
    // Regression: two rules concluding `y IS a` must both count (max of their
    // strengths), whatever their order; the second must not overwrite the first.
    // x = 0.3: lo = 0.7, hi = 0.3. a gets max(0.7, 0.3) = 0.7, b gets 0.3·0.5 = 0.15.
    // a clipped at 0.7 = trap(0, 1.4, 2.6, 4): area 0.7·(4 + 1.2)/2 = 1.82, centroid 2;
    // b clipped at 0.15 = trap(6, 6.3, 9.7, 10): area 0.15·(4 + 3.4)/2 = 0.555, centroid 8.
    // COG = (3.64 + 4.44)/2.375 = 8.08/2.375.
    let want = 8.08 / 2.375;
    let rules = [
        "RULE 1 : IF x IS lo THEN y IS a;\nRULE 2 : IF x IS hi THEN y IS a;\nRULE 3 : IF x IS hi THEN y IS b WITH 0.5;",
        "RULE 1 : IF x IS hi THEN y IS a;\nRULE 2 : IF x IS lo THEN y IS a;\nRULE 3 : IF x IS hi THEN y IS b WITH 0.5;",
        "RULE 1 : IF x IS hi THEN y IS b WITH 0.5;\nRULE 2 : IF x IS hi THEN y IS a;\nRULE 3 : IF x IS lo THEN y IS a;",
    ];
    for r in rules {
        let mut e = two_sets("COG", "MIN", r);
        close(at(&mut e, 0.3), want);
        let mut act = Vec::new();
        e.term_activations(0, &mut act);
        assert_eq!(act.len(), 2);
        close(act[0], 0.7);
        close(act[1], 0.15);
    }
}

#[test]
fn bounded_sum_adds_rules_sharing_a_term() {
    // ACT PROD, ACCU BSUM: y IS a from two rules at 0.7 and 0.3 gives min(1, (0.7 + 0.3)·a)
    // = a unclipped: centroid 2 (no rule concludes b).
    let rules = "ACCU : BSUM;\nRULE 1 : IF x IS lo THEN y IS a;\nRULE 2 : IF x IS hi THEN y IS a;";
    let mut e = two_sets("COG", "PROD", rules);
    close(at(&mut e, 0.3), 2.0);
    let mut act = Vec::new();
    e.term_activations(0, &mut act);
    close(act[0], 1.0);
}

#[test]
fn operators_and_negation() {
    // z = 1 − lo with NOT, combined by OR / AND on one input.
    // x = 0.25: lo = 0.75, hi = 0.25; x IS NOT lo = 0.25.
    // `x IS lo OR x IS hi` under ASUM: 0.75 + 0.25 − 0.1875 = 0.8125 → y IS a at 0.8125.
    let mut e = two_sets(
        "LM",
        "MIN",
        "OR : ASUM;\nRULE 1 : IF x IS lo OR x IS hi THEN y IS a;",
    );
    // a clipped at 0.8125 reaches the level at u = 2·0.8125 = 1.625
    close(at(&mut e, 0.25), 1.625);
    // `NOT (x IS lo AND x IS hi)` under PROD: 1 − 0.75·0.25 = 0.8125, same result.
    let mut e = two_sets(
        "LM",
        "MIN",
        "AND : PROD;\nRULE 1 : IF NOT (x IS lo AND x IS hi) THEN y IS a;",
    );
    close(at(&mut e, 0.25), 1.625);
    // `x IS NOT lo` = 0.25 → LM = 0.5 (a reaches 0.25 at u = 0.5).
    let mut e = two_sets("LM", "MIN", "RULE 1 : IF x IS NOT lo THEN y IS a;");
    close(at(&mut e, 0.25), 0.5);
    // BDIF: max(0, 0.75 + 0.25 − 1) = 0 → nothing fires.
    let mut e = two_sets(
        "COG",
        "MIN",
        "AND : BDIF;\nRULE 1 : IF x IS lo AND x IS hi THEN y IS a;",
    );
    assert_eq!(e.evaluate(&[0.25]).unwrap()[0], Defuzzified::NoRuleFired);
    // BSUM as OR: min(1, 0.75 + 0.25) = 1 → a unclipped, LM = 2.
    let mut e = two_sets(
        "LM",
        "MIN",
        "OR : BSUM;\nRULE 1 : IF x IS lo OR x IS hi THEN y IS a;",
    );
    close(at(&mut e, 0.25), 2.0);
}

#[test]
fn no_rule_fired_and_defaults() {
    // Only `x IS lo` has a rule; at x = 1, lo = 0.
    let mut e = two_sets("COG", "MIN", "RULE 1 : IF x IS lo THEN y IS a;");
    assert_eq!(e.evaluate(&[1.0]).unwrap()[0], Defuzzified::NoRuleFired);
    assert_eq!(e.evaluate(&[1.0]).unwrap()[0].value(), None);
    e.set_default(0, Some(-3.0));
    assert_eq!(e.evaluate(&[1.0]).unwrap()[0], Defuzzified::Default(-3.0));
    // a fired value is reported as such, not as the default
    assert_eq!(e.evaluate(&[0.0]).unwrap()[0], Defuzzified::Value(2.0));
    e.set_default(0, None);
    assert_eq!(e.evaluate(&[1.0]).unwrap()[0], Defuzzified::NoRuleFired);
    // the file's DEFAULT
    let text = FuzzySystem::from_fcl_str(
        &e.system()
            .to_fcl()
            .replace("DEFAULT := NC;", "DEFAULT := 7.5;"),
    )
    .unwrap();
    let mut e = Evaluator::new(text);
    assert_eq!(e.evaluate(&[1.0]).unwrap()[0], Defuzzified::Default(7.5));
}

#[test]
fn inputs_are_clamped_nan_is_an_error() {
    let mut e = two_sets("COG", "MIN", LO_A_HI_B);
    // x = −5 is clamped to 0: lo = 1 → a alone → 2
    close(at(&mut e, -5.0), 2.0);
    close(at(&mut e, f64::NEG_INFINITY), 2.0);
    // x = +∞ → 1: hi = 1 → b alone → 8
    close(at(&mut e, f64::INFINITY), 8.0);
    assert_eq!(
        e.evaluate(&[f64::NAN]).unwrap_err(),
        EvalError::NanInput { name: "x".into() }
    );
    assert_eq!(
        e.evaluate(&[0.1, 0.2]).unwrap_err(),
        EvalError::InputCount {
            expected: 1,
            got: 2
        }
    );
}

#[test]
fn singleton_outputs() {
    let text = "FUNCTION_BLOCK s
VAR_INPUT x : REAL; END_VAR
VAR_OUTPUT y : REAL; END_VAR
FUZZIFY x
    RANGE := (0 .. 1);
    TERM lo := ramp 1 0;
    TERM hi := ramp 0 1;
END_FUZZIFY
DEFUZZIFY y
    RANGE := (0 .. 10);
    TERM a := 2;
    TERM b := 8;
    METHOD : COGS;
END_DEFUZZIFY
RULEBLOCK r
    RULE 1 : IF x IS lo THEN y IS a;
    RULE 2 : IF x IS hi THEN y IS b;
END_RULEBLOCK
END_FUNCTION_BLOCK";
    let mut e = Evaluator::new(FuzzySystem::from_fcl_str(text).unwrap());
    // x = 0.25: (0.75·2 + 0.25·8)/(0.75 + 0.25) = 3.5
    close(at(&mut e, 0.25), 3.5);
    assert!(e.system().output_is_exact(0));
}

#[test]
fn smooth_terms_are_integrated_to_tolerance() {
    let text = |term: &str, act: &str| {
        format!(
            "FUNCTION_BLOCK g
VAR_INPUT x : REAL; END_VAR
VAR_OUTPUT y : REAL; END_VAR
FUZZIFY x
    RANGE := (0 .. 1);
    TERM lo := ramp 1 0;
END_FUZZIFY
DEFUZZIFY y
    RANGE := (0 .. 10);
    TERM g := {term};
END_DEFUZZIFY
RULEBLOCK r
    ACT : {act};
    RULE 1 : IF x IS lo THEN y IS g;
END_RULEBLOCK
END_FUNCTION_BLOCK"
        )
    };
    // A gaussian clipped at 0.4, symmetric inside the universe: centroid = mean = 5.
    let mut e = Evaluator::new(FuzzySystem::from_fcl_str(&text("gauss 5 1", "MIN")).unwrap());
    assert!(!e.system().output_is_exact(0));
    assert!((at(&mut e, 0.6) - 5.0).abs() < 1e-9);
    // gauss(2, 1) scaled (PROD) and truncated to [0, 10]: the mean of a normal
    // truncated to [α, β] = [−2, 8] (in σ) is μ + σ(φ(α) − φ(β))/(Φ(β) − Φ(α)), with
    // φ(2) = e^{-2}/√(2π) and Φ(−2) = 0.022750131948179195 (φ(8), 1 − Φ(8) < 1e-14).
    let phi2 = (-2.0f64).exp() / (2.0 * std::f64::consts::PI).sqrt();
    let want = 2.0 + phi2 / (1.0 - 0.022750131948179195);
    let mut e = Evaluator::new(FuzzySystem::from_fcl_str(&text("gauss 2 1", "PROD")).unwrap());
    let got = at(&mut e, 0.6);
    assert!((got - want).abs() < 1e-9, "{got} vs {want}");
    // The maximum of the scaled gaussian is at its mean, 2.
    let e2 = FuzzySystem::from_fcl_str(
        &text("gauss 2 1", "PROD").replace("END_DEFUZZIFY", "METHOD : MM;\nEND_DEFUZZIFY"),
    )
    .unwrap();
    let mut e2 = Evaluator::new(e2);
    assert!((at(&mut e2, 0.6) - 2.0).abs() < 1e-6);
}

#[test]
fn systems_are_send_sync_clone() {
    fn check<T: Send + Sync + Clone>() {}
    check::<FuzzySystem>();
    check::<Evaluator>();
}

/// Regression (found by bench/peers/random_check.py): a rule whose strength is below
/// f64's epsilon. The clip crossing on the falling edge of trian(4, 5, 9) lies at
/// t = 1 − 1e-17 of the piece [5, 9], which rounds to 1.0; the engine used to drop it and
/// integrate the plateau as a ramp, giving 5.7222 instead of 6.5.
#[test]
fn strength_below_epsilon_keeps_its_plateau() {
    for (with, extra) in [
        ("1e-17", ""),
        ("1e-17", "RULE 2 : IF x IS all THEN z IS b WITH 1e-18;"),
    ] {
        let text = format!(
            "FUNCTION_BLOCK tiny
VAR_INPUT x : REAL; END_VAR
VAR_OUTPUT z : REAL; END_VAR
FUZZIFY x
    RANGE := (0 .. 1);
    TERM all := trape 0 0 1 1;
END_FUZZIFY
DEFUZZIFY z
    RANGE := (3.93 .. 10.04);
    TERM a := trian 4 5 9;
    TERM b := trian 4 6 9;
    METHOD : COG;
END_DEFUZZIFY
RULEBLOCK rules
    RULE 1 : IF x IS all THEN z IS a WITH {with};
    {extra}
END_RULEBLOCK
END_FUNCTION_BLOCK"
        );
        let mut e = Evaluator::new(FuzzySystem::from_fcl_str(&text).unwrap());
        // Clipped at s ≈ 1e-17 (and the second set at 1e-18, below the first), the
        // aggregate is a plateau of height s over [4, 9] up to ramps ~1e-16 wide, so
        // the centroid is the plateau's middle, (4 + 9) / 2 = 6.5, within ~1e-15.
        let got = at(&mut e, 0.5);
        assert!((got - 6.5).abs() < 1e-9, "got {got}, want 6.5 ({extra:?})");
    }
}
