//! The plain description of a Mamdani system, before validation.
//!
//! The FCL reader produces a [`SystemSpec`]; code may also build one directly. Either
//! way it becomes usable only through [`crate::FuzzySystem::from_spec`], which checks
//! everything at once.

use crate::term::Term;

/// A closed interval `[min, max]` of a variable's values, in the variable's unit.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Universe {
    /// Lower bound.
    pub min: f64,
    /// Upper bound, > `min`.
    pub max: f64,
}

impl Universe {
    /// `[min, max]`.
    pub const fn new(min: f64, max: f64) -> Self {
        Self { min, max }
    }

    /// `max − min`.
    pub fn width(&self) -> f64 {
        self.max - self.min
    }

    /// `u` clamped into the universe (crisp inputs outside it are clamped, not rejected).
    pub fn clamp(&self, u: f64) -> f64 {
        u.clamp(self.min, self.max)
    }
}

/// A linguistic term: a name and its membership function.
#[derive(Debug, Clone, PartialEq)]
pub struct NamedTerm {
    /// Name, unique within its variable.
    pub name: String,
    /// Membership function.
    pub term: Term,
}

impl NamedTerm {
    /// A term called `name`.
    pub fn new(name: impl Into<String>, term: Term) -> Self {
        Self {
            name: name.into(),
            term,
        }
    }
}

/// A crisp input, fuzzified through its terms.
#[derive(Debug, Clone, PartialEq)]
pub struct InputVariable {
    /// Name, unique among all variables.
    pub name: String,
    /// Values outside it are clamped to it before fuzzification.
    pub universe: Universe,
    /// The terms, in file order.
    pub terms: Vec<NamedTerm>,
}

/// How an output's aggregated fuzzy set becomes one number.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Defuzzifier {
    /// Centre of gravity `∫u μ / ∫μ` (FCL `COG`); for an all-singleton output the
    /// weighted mean of the singletons.
    Centroid,
    /// Centre of gravity of singletons (FCL `COGS`); all terms must be singletons.
    CentroidOfSingletons,
    /// The point splitting the area in two halves (FCL `COA`).
    Bisector,
    /// Midpoint of the smallest and largest maximiser (FCL `MM`).
    MeanOfMaximum,
    /// Smallest maximiser (FCL `LM`).
    SmallestOfMaximum,
    /// Largest maximiser (FCL `RM`).
    LargestOfMaximum,
}

/// A crisp output: the aggregated consequents of the rules, defuzzified.
#[derive(Debug, Clone, PartialEq)]
pub struct OutputVariable {
    /// Name, unique among all variables.
    pub name: String,
    /// The interval the output set is integrated over.
    pub universe: Universe,
    /// The terms, in file order.
    pub terms: Vec<NamedTerm>,
    /// Defuzzification method; FCL default `COG`.
    pub method: Defuzzifier,
    /// Value reported (as [`crate::Defuzzified::Default`]) when no rule fires; `None`
    /// (FCL `NC` or no `DEFAULT`) reports [`crate::Defuzzified::NoRuleFired`].
    pub default: Option<f64>,
}

/// Conjunction (FCL `AND :`). Default `MIN`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum AndOp {
    /// `min(a, b)`; FCL `MIN`.
    Min,
    /// `a·b`; FCL `PROD`.
    Product,
    /// `max(0, a + b − 1)`; FCL `BDIF`.
    BoundedDifference,
}

/// Disjunction (FCL `OR :`). Default `MAX`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum OrOp {
    /// `max(a, b)`; FCL `MAX`.
    Max,
    /// `a + b − a·b`; FCL `ASUM`.
    ProbabilisticSum,
    /// `min(1, a + b)`; FCL `BSUM`.
    BoundedSum,
}

/// How a rule's strength shapes its consequent set (FCL `ACT :`). Default `MIN`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Implication {
    /// Clip the set at the strength; FCL `MIN`.
    Min,
    /// Scale the set by the strength; FCL `PROD`.
    Product,
}

/// How the rules' consequent sets combine into one set per output (FCL `ACCU :`).
/// Default `MAX`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Aggregation {
    /// Pointwise maximum; FCL `MAX`.
    Max,
    /// Pointwise `min(1, Σ)`; FCL `BSUM`.
    BoundedSum,
    /// Pointwise sum divided by its maximum over the universe when that exceeds 1; FCL
    /// `NSUM`. Every defuzzifier is scale invariant, so this gives the same values as the
    /// plain sum.
    NormalizedSum,
}

/// A condition over the inputs.
#[derive(Debug, Clone, PartialEq)]
pub enum Expr {
    /// `variable IS term` or `variable IS NOT term` (`1 − μ`).
    Is {
        /// Input variable.
        variable: String,
        /// One of its terms.
        term: String,
        /// Whether written `IS NOT`.
        negated: bool,
    },
    /// `NOT (...)`: `1 − x`.
    Not(Box<Expr>),
    /// Conjunction of two or more conditions.
    And(Vec<Expr>),
    /// Disjunction of two or more conditions.
    Or(Vec<Expr>),
}

impl Expr {
    /// `variable IS term`.
    pub fn is(variable: impl Into<String>, term: impl Into<String>) -> Self {
        Expr::Is {
            variable: variable.into(),
            term: term.into(),
            negated: false,
        }
    }
}

/// `variable IS term WITH weight`.
#[derive(Debug, Clone, PartialEq)]
pub struct Consequent {
    /// Output variable.
    pub variable: String,
    /// One of its terms.
    pub term: String,
    /// Multiplies the rule's strength, in `[0, 1]`; default 1.
    pub weight: f64,
}

/// `RULE name : IF antecedent THEN consequents;`
#[derive(Debug, Clone, PartialEq)]
pub struct Rule {
    /// Name (the FCL rule number or identifier), unique within its block.
    pub name: String,
    /// The condition; its value is the rule's strength.
    pub antecedent: Expr,
    /// One or more consequents.
    pub consequents: Vec<Consequent>,
}

/// A `RULEBLOCK`: rules sharing operators.
#[derive(Debug, Clone, PartialEq)]
pub struct RuleBlock {
    /// Name, unique among blocks.
    pub name: String,
    /// Conjunction operator.
    pub and: AndOp,
    /// Disjunction operator.
    pub or: OrOp,
    /// Implication.
    pub implication: Implication,
    /// Aggregation; blocks writing the same output must agree on it.
    pub aggregation: Aggregation,
    /// The rules, in file order.
    pub rules: Vec<Rule>,
}

impl RuleBlock {
    /// An empty block with the FCL defaults (AND MIN, OR MAX, ACT MIN, ACCU MAX).
    pub fn new(name: impl Into<String>) -> Self {
        Self {
            name: name.into(),
            and: AndOp::Min,
            or: OrOp::Max,
            implication: Implication::Min,
            aggregation: Aggregation::Max,
            rules: Vec::new(),
        }
    }
}

/// A whole Mamdani system (one FCL `FUNCTION_BLOCK`).
#[derive(Debug, Clone, PartialEq)]
pub struct SystemSpec {
    /// The function block's name.
    pub name: String,
    /// Inputs, in declaration order (the order of [`crate::Evaluator::evaluate`]'s slice).
    pub inputs: Vec<InputVariable>,
    /// Outputs, in declaration order (the order of the results).
    pub outputs: Vec<OutputVariable>,
    /// Rule blocks, in file order.
    pub rule_blocks: Vec<RuleBlock>,
}
