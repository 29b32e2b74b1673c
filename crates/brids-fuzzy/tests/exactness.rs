//! The defuzzified values against brute-force midpoint integration with 10^6 cells, on
//! random systems (terms, operators, implication and aggregation all drawn at random).

mod common;

use brids_fuzzy::{Defuzzified, Defuzzifier, Evaluator};
use common::*;
use proptest::prelude::*;

const CELLS: usize = 1_000_000;

fn check(kind: OutputKind, seed: u64, input_seed: u64, tol: f64) -> Result<(), TestCaseError> {
    let system = random_system(seed, kind);
    let x = random_inputs(&system, input_seed);
    let width = system.outputs()[0].universe.width();
    let (area, centroid, bisector) = midpoint_reference(&system, &x, CELLS);
    let mut eval = Evaluator::new(system.clone());
    let r = eval.evaluate(&x).unwrap()[0];
    match r {
        Defuzzified::Value(v) => {
            prop_assert!(area > 0.0, "engine fired but reference area is 0");
            prop_assert!(
                (v - centroid).abs() <= tol * width,
                "centroid {v} vs reference {centroid} (area {area})\n{}",
                system.to_fcl()
            );
        }
        other => {
            prop_assert!(
                area == 0.0,
                "engine says {other:?} but reference area is {area}\n{}",
                system.to_fcl()
            );
            let d = system.outputs()[0].default;
            prop_assert_eq!(other.value(), d);
        }
    }
    if kind == OutputKind::PiecewiseLinear && area > 1e-6 * width {
        let mut b = Evaluator::new(with_method(&system, Defuzzifier::Bisector));
        let v = b.evaluate(&x).unwrap()[0].value().unwrap();
        // the reference bisector interpolates within a cell: accurate to about one cell
        prop_assert!(
            (v - bisector).abs() <= 1e-5 * width,
            "bisector {v} vs reference {bisector}\n{}",
            system.to_fcl()
        );
    }
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 40, ..ProptestConfig::default() })]

    #[test]
    fn piecewise_linear_centroid_is_exact(seed in any::<u64>(), input_seed in any::<u64>()) {
        // breakpoints lie on the reference grid, so the reference itself is accurate to
        // O(h²) at the kinks: far below this tolerance
        check(OutputKind::PiecewiseLinear, seed, input_seed, 1e-7)?;
    }

    #[test]
    fn smooth_centroid_meets_its_tolerance(seed in any::<u64>(), input_seed in any::<u64>()) {
        check(OutputKind::Smooth, seed, input_seed, 1e-7)?;
    }

    #[test]
    fn maxima_are_maximisers(seed in any::<u64>(), input_seed in any::<u64>()) {
        // LM, RM and MM on random piecewise-linear systems: the aggregate at LM and RM
        // reaches the largest value seen at the midpoints of a 10^5-cell grid (never on a
        // breakpoint, so never a one-point spike at a step), LM ≤ RM, MM is their middle
        let system = random_system(seed, OutputKind::PiecewiseLinear);
        let x = random_inputs(&system, input_seed);
        let (acts, agg) = activations(&system, &x);
        let u = system.outputs()[0].universe;
        let n = 100_000;
        let sampled_max = (0..n)
            .map(|k| aggregated(&system, &acts, agg, u.min + u.width() * (k as f64 + 0.5) / n as f64))
            .fold(0.0f64, f64::max);
        let get = |m| Evaluator::new(with_method(&system, m)).evaluate(&x).unwrap()[0];
        let (lm, rm, mm) = (
            get(Defuzzifier::SmallestOfMaximum),
            get(Defuzzifier::LargestOfMaximum),
            get(Defuzzifier::MeanOfMaximum),
        );
        if !lm.fired() {
            prop_assert!(sampled_max == 0.0);
            return Ok(());
        }
        let (lm, rm, mm) = (lm.value().unwrap(), rm.value().unwrap(), mm.value().unwrap());
        prop_assert!(lm <= rm);
        prop_assert!((mm - 0.5 * (lm + rm)).abs() <= 1e-12 * u.width());
        for p in [lm, rm] {
            let at = aggregated(&system, &acts, agg, p);
            prop_assert!(at >= sampled_max * (1.0 - 1e-9) - 1e-12,
                "μ({p}) = {at} below the sampled maximum {sampled_max}\n{}", system.to_fcl());
        }
    }

    #[test]
    fn singleton_centroid_is_the_weighted_mean(seed in any::<u64>(), input_seed in any::<u64>()) {
        let system = random_system(seed, OutputKind::Singletons);
        let x = random_inputs(&system, input_seed);
        let (acts, agg) = activations(&system, &x);
        // weighted mean of the singleton positions, degrees aggregated per position
        let out = &system.outputs()[0];
        let mut pos: Vec<(f64, f64)> = Vec::new();
        for &(t, w, _) in &acts {
            if w <= 0.0 { continue; }
            let xpos = match out.terms[t].term { brids_fuzzy::Term::Singleton(p) => p, _ => unreachable!() };
            match pos.iter_mut().find(|p| p.0 == xpos) {
                Some(p) => p.1 = if agg == brids_fuzzy::Aggregation::Max { p.1.max(w) } else { p.1 + w },
                None => pos.push((xpos, w)),
            }
        }
        if agg == brids_fuzzy::Aggregation::BoundedSum {
            pos.iter_mut().for_each(|p| p.1 = p.1.min(1.0));
        }
        let total: f64 = pos.iter().map(|p| p.1).sum();
        let r = Evaluator::new(system.clone()).evaluate(&x).unwrap()[0];
        if total > 0.0 {
            let want = pos.iter().map(|p| p.0 * p.1).sum::<f64>() / total;
            let got = r.value().unwrap();
            prop_assert!(r.fired());
            prop_assert!((got - want).abs() <= 1e-12 * out.universe.width().max(1.0), "{got} vs {want}");
        } else {
            prop_assert!(!r.fired());
        }
    }

    #[test]
    fn values_are_never_nan_and_stay_in_the_universe(seed in any::<u64>(), input_seed in any::<u64>(), k in 0..3usize) {
        let kind = [OutputKind::PiecewiseLinear, OutputKind::Smooth, OutputKind::Singletons][k];
        let system = random_system(seed, kind);
        let u = system.outputs()[0].universe;
        for method in [Defuzzifier::Centroid, Defuzzifier::Bisector, Defuzzifier::MeanOfMaximum,
                       Defuzzifier::SmallestOfMaximum, Defuzzifier::LargestOfMaximum] {
            let mut e = Evaluator::new(with_method(&system, method));
            for j in 0..8 {
                let x = random_inputs(&system, input_seed.wrapping_add(j));
                if let Some(v) = e.evaluate(&x).unwrap()[0].value() {
                    prop_assert!(v.is_finite() && v >= u.min && v <= u.max, "{method:?} gave {v}");
                }
            }
        }
    }
}

#[test]
fn a_step_at_a_knot_does_not_hide_a_dip_from_the_smooth_integration() {
    // Found by `smooth_centroid_meets_its_tolerance` (seed 12709561854760456749). The
    // aggregate min(o2 + 0.537·o4 + rect, 1) is capped at 1 on [9.0, ~9.19], dips to
    // 0.985 just before 9.22, and the rectangle lifts it back to 1 from 9.22: the panel
    // [9.0, 9.22] read 1 at all five Simpson samples (its right end took the rectangle's
    // value), estimated no error and gained 1.9e-4 of area: centroid 6.6482799. Panels
    // now read a knot as the limit from their own side. (`o3` fires nowhere, but its
    // edges are knots and place the panels as in the case found.)
    let fcl = "FUNCTION_BLOCK dip
VAR_INPUT on : REAL; END_VAR
VAR_OUTPUT out : REAL; END_VAR
FUZZIFY on RANGE := (0 .. 1); TERM yes := rect 0.5 1; END_FUZZIFY
DEFUZZIFY out
    RANGE := (-3.5 .. 16.5);
    TERM o0 := rect 9.22 9.32;
    TERM o1 := sigm 1.8374776660706025 9.287412372059833;
    TERM o2 := trian -1.1600000000000001 8.6 10.44;
    TERM o3 := rect 7.4 14.3;
    TERM o4 := trian 2.0199999999999996 3.5999999999999996 17.62;
END_DEFUZZIFY
RULEBLOCK rules
    ACT : PROD; ACCU : BSUM;
    RULE 1 : IF on IS yes THEN out IS o2;
    RULE 2 : IF on IS NOT yes THEN out IS o1;
    RULE 3 : IF on IS yes THEN out IS o4 WITH 0.537396518814889;
    RULE 4 : IF on IS yes THEN out IS o0;
END_RULEBLOCK
END_FUNCTION_BLOCK";
    let system = brids_fuzzy::FuzzySystem::from_fcl_str(fcl).unwrap();
    let (area, centroid, _) = midpoint_reference(&system, &[1.0], CELLS);
    // the midpoint sums with 10^6 and 4·10^6 cells agree to 1e-13: 6.64822458463
    assert!((centroid - 6.648_224_584_63).abs() < 1e-9, "{centroid}");
    assert!((area - 8.941_506_085_67).abs() < 1e-9, "{area}");
    let got = Evaluator::new(system).evaluate(&[1.0]).unwrap()[0];
    let Defuzzified::Value(v) = got else {
        panic!("{got:?}");
    };
    assert!((v - centroid).abs() < 1e-9, "{v} vs {centroid}");
}
