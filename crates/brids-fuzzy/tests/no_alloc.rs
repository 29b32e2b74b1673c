//! `Evaluator::evaluate` allocates nothing: counted with a wrapping global allocator
//! (tests/support/counting_alloc.rs).

use brids_fuzzy::{Evaluator, FuzzySystem};
use std::path::Path;

#[path = "support/counting_alloc.rs"]
mod counting_alloc;
use counting_alloc::allocations;

#[test]
fn evaluation_does_not_allocate() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../configs/fis");
    for (name, dim) in [("reward.fcl", 2), ("expertise.fcl", 3)] {
        let mut e = Evaluator::new(FuzzySystem::from_fcl_file(&dir.join(name)).unwrap());
        let mut x = vec![0.0; dim];
        let mut sum = 0.0;
        let before = allocations();
        for k in 0..2000 {
            for (i, v) in x.iter_mut().enumerate() {
                // a walk over the whole input space, beyond it too
                *v = -1.2 + 2.4 * (((k * 7919 + i * 104_729) % 1000) as f64 / 1000.0);
            }
            if name == "reward.fcl" {
                x.iter_mut().for_each(|v| *v *= 10.0);
            }
            sum += e.evaluate(&x).unwrap()[0].value().unwrap_or(0.0);
        }
        assert_eq!(allocations(), before, "{name} allocated during evaluation");
        assert!(sum.is_finite());
    }
}

#[test]
fn smooth_and_general_systems_do_not_allocate_either() {
    for method in ["COG", "COA", "MM", "LM", "RM"] {
        let text = format!(
            "FUNCTION_BLOCK s
VAR_INPUT x : REAL; y : REAL; END_VAR
VAR_OUTPUT z : REAL; END_VAR
FUZZIFY x
    RANGE := (0 .. 1);
    TERM lo := gauss 0 0.3;
    TERM hi := sigm 8 0.6;
END_FUZZIFY
FUZZIFY y
    RANGE := (0 .. 1);
    TERM lo := (0, 1) (0.5, 0.2) (1, 0);
END_FUZZIFY
DEFUZZIFY z
    RANGE := (0 .. 10);
    TERM a := gauss 3 1;
    TERM b := gbell 2 3 7;
    TERM c := trian 4 5 9;
    METHOD : {method};
END_DEFUZZIFY
RULEBLOCK r
    ACCU : BSUM;
    RULE 1 : IF x IS lo OR NOT (y IS lo) THEN z IS a;
    RULE 2 : IF x IS hi AND y IS NOT lo THEN z IS b WITH 0.7;
    RULE 3 : IF x IS hi OR x IS lo THEN z IS c;
END_RULEBLOCK
END_FUNCTION_BLOCK"
        );
        let mut e = Evaluator::new(FuzzySystem::from_fcl_str(&text).unwrap());
        let before = allocations();
        let mut sum = 0.0;
        for k in 0..50 {
            let x = [k as f64 / 50.0, 1.0 - k as f64 / 50.0];
            sum += e.evaluate(&x).unwrap()[0].value().unwrap_or(0.0);
        }
        assert_eq!(
            allocations(),
            before,
            "{method} allocated during evaluation"
        );
        assert!(sum.is_finite());
    }
}
