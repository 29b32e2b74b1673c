//! Fuzz target `fcl_parse`: arbitrary bytes into brids-fuzzy's FCL reader.
//!
//! Properties checked (a panic anywhere is a finding):
//! 1. `FuzzySystem::from_fcl_str` returns, never panics, for any text (bytes are read as
//!    UTF-8, invalid sequences replaced, so every input reaches the parser).
//! 2. A system that parses writes FCL that parses back to an equal system, and writing that
//!    again gives the same text (round-trip stable).
//! 3. Evaluating it at the universe midpoints (and at the lower and upper bounds) succeeds,
//!    gives the same results for the re-read system, and every fired value is finite and
//!    inside its output's universe.
#![no_main]

use brids_fuzzy::{Defuzzified, Evaluator, FuzzySystem};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let text = String::from_utf8_lossy(data);
    let Ok(system) = FuzzySystem::from_fcl_str(&text) else {
        return;
    };
    let fcl = system.to_fcl();
    let again = match FuzzySystem::from_fcl_str(&fcl) {
        Ok(s) => s,
        Err(e) => panic!("to_fcl output does not parse: {e}\n--- written:\n{fcl}"),
    };
    assert!(
        again.spec() == system.spec(),
        "round trip changed the system\n--- written:\n{fcl}"
    );
    let fcl2 = again.to_fcl();
    assert_eq!(fcl, fcl2, "to_fcl is not stable across a round trip");

    let points: [Vec<f64>; 3] = [
        // Halves first: (min + max) / 2 overflows for universes near ±f64::MAX.
        system
            .inputs()
            .iter()
            .map(|v| v.universe.min / 2.0 + v.universe.max / 2.0)
            .collect(),
        system.inputs().iter().map(|v| v.universe.min).collect(),
        system.inputs().iter().map(|v| v.universe.max).collect(),
    ];
    let mut first = Evaluator::new(system);
    let mut second = Evaluator::new(again);
    for x in &points {
        let a: Vec<Defuzzified> = match first.evaluate(x) {
            Ok(r) => r.to_vec(),
            Err(e) => panic!("evaluation at {x:?} failed: {e}"),
        };
        let b: Vec<Defuzzified> = second.evaluate(x).expect("re-read system").to_vec();
        assert_eq!(a, b, "re-read system evaluates differently at {x:?}");
        for (out, r) in first.system().outputs().iter().zip(&a) {
            if let Defuzzified::Value(v) = *r {
                let u = out.universe;
                let slack = 1e-9 * (u.max - u.min).abs().max(f64::MIN_POSITIVE);
                assert!(
                    v.is_finite() && v >= u.min - slack && v <= u.max + slack,
                    "output `{}` = {v} at {x:?} lies outside its universe [{}, {}]",
                    out.name,
                    u.min,
                    u.max
                );
            }
        }
    }
});
