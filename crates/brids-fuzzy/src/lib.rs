//! `brids-fuzzy`: a Mamdani fuzzy inference engine whose centroid is exact.
//!
//! Other engines sample the aggregated output set (fuzzylite's default: 100 points) to
//! defuzzify; that is slow and off by about 1e-4 on a typical system. Here, for
//! piecewise-linear terms, the aggregated set is integrated analytically: it is linear
//! between the terms' breakpoints, the points where a clipped term meets its clip level,
//! and the points where two activated terms cross, so `∫μ` and `∫uμ` are sums of exact
//! per-segment formulas. Smooth terms (gaussian, bell, sigmoid) are integrated adaptively
//! to a documented tolerance ([`SMOOTH_TOL`]).
//!
//! Systems are read from and written to IEC 61131-7 Fuzzy Control Language
//! ([`FuzzySystem::from_fcl_str`], [`FuzzySystem::to_fcl`]); the accepted dialect is
//! described in `docs/FUZZY.md`. The crate knows nothing of robots.
//!
//! ```
//! use brids_fuzzy::{Defuzzified, Evaluator, FuzzySystem};
//! let fcl = "FUNCTION_BLOCK tip
//! VAR_INPUT service : REAL; END_VAR
//! VAR_OUTPUT tip : REAL; END_VAR
//! FUZZIFY service
//!   RANGE := (0 .. 10);
//!   TERM poor := trape 0 0 2 5;
//!   TERM good := trape 5 8 10 10;
//! END_FUZZIFY
//! DEFUZZIFY tip
//!   RANGE := (0 .. 30);
//!   TERM low := trian 0 5 10;
//!   TERM high := trian 20 25 30;
//!   METHOD : COG;
//! END_DEFUZZIFY
//! RULEBLOCK rules
//!   RULE 1 : IF service IS poor THEN tip IS low;
//!   RULE 2 : IF service IS good THEN tip IS high;
//! END_RULEBLOCK
//! END_FUNCTION_BLOCK";
//! let system = FuzzySystem::from_fcl_str(fcl).unwrap();
//! let mut eval = Evaluator::new(system);
//! // only `poor` fires (μ = 1): the centroid of the symmetric triangle `low` is 5
//! assert_eq!(eval.evaluate(&[1.0]).unwrap()[0], Defuzzified::Value(5.0));
//! // between 5 and 5: no term is non-zero at service = 5, so no rule fires
//! assert_eq!(eval.evaluate(&[5.0]).unwrap()[0], Defuzzified::NoRuleFired);
//! ```
#![forbid(unsafe_code)]

mod error;
mod eval;
mod fcl;
mod names;
mod number;
mod spec;
mod system;
mod term;

pub use error::{EvalError, FuzzyError, Location, Problem};
pub use eval::{Defuzzified, Evaluator, SMOOTH_MAX_GRID, SMOOTH_TOL};
pub use number::Compact;
pub use spec::{
    Aggregation, AndOp, Consequent, Defuzzifier, Expr, Implication, InputVariable, NamedTerm, OrOp,
    OutputVariable, Rule, RuleBlock, SystemSpec, Universe,
};
pub use system::FuzzySystem;
pub use term::Term;
