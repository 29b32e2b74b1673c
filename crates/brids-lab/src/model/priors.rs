//! Priors of the fit: each fittable `[beetle]` parameter's plausible range, with the
//! reason for it. This table is the one place the ranges live: docs/MODEL.md
//! ("Fitting", "Plausible ranges") prints it as [`plausible_markdown`] writes it, and a
//! test holds the two equal.
//!
//! A prior is uniform on its range, on a linear or a log scale (a log-uniform prior for
//! rates and time constants that span orders of magnitude). The fit works in the
//! internal coordinate: the value itself, or its natural logarithm.

use crate::LabError;
use brids_sim::beetle::BeetleConfig;
use std::path::Path;

/// The `--set` path prefix of the beetle's parameters.
pub const PATH_PREFIX: &str = "sim.beetle.";

/// How a prior spreads over its range.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Scale {
    /// Uniform in the value.
    Linear,
    /// Uniform in the value's logarithm (the range must be > 0).
    Log,
}

impl Scale {
    /// `linear` or `log`.
    pub fn name(self) -> &'static str {
        match self {
            Scale::Linear => "linear",
            Scale::Log => "log",
        }
    }
}

/// A parameter's plausible range and why.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Plausible {
    /// The `[beetle]` field.
    pub field: &'static str,
    /// Lowest plausible value.
    pub low: f64,
    /// Highest plausible value.
    pub high: f64,
    /// The default prior's scale.
    pub scale: Scale,
    /// Whether it is a population parameter (it shapes how beetles differ: the
    /// distribution each beetle's traits are drawn from).
    pub population: bool,
    /// Why this range.
    pub reason: &'static str,
}

const fn p(
    field: &'static str,
    low: f64,
    high: f64,
    scale: Scale,
    population: bool,
    reason: &'static str,
) -> Plausible {
    Plausible {
        field,
        low,
        high,
        scale,
        population,
        reason,
    }
}

use Scale::{Linear as Lin, Log};

/// Every fittable `[beetle]` parameter, in the order of `configs/beetle.toml`.
pub const PLAUSIBLE: &[Plausible] = &[
    p(
        "stimulus_ref_cm",
        10.0,
        60.0,
        Lin,
        false,
        "I = 1 somewhere between a robot's body length and twice the farthest action distance (29 cm)",
    ),
    p(
        "stimulus_floor_cm",
        2.0,
        10.0,
        Lin,
        false,
        "the stimulus saturates closer than a few body radii; robots touch the beetle at 6.5 cm",
    ),
    p(
        "jet_half_angle_deg",
        5.0,
        45.0,
        Log,
        false,
        "a pump's jet: narrower than 5° is a pencil beam, wider than 45° is no longer aimed",
    ),
    p(
        "off_jet_factor",
        0.0,
        0.5,
        Lin,
        false,
        "odor that drifts outside the jet is weaker than inside it",
    ),
    p(
        "adaptation_tau_s",
        1.0,
        60.0,
        Log,
        false,
        "insect olfactory adaptation acts over seconds to a minute (Álvarez-Salvado et al. 2018)",
    ),
    p(
        "compression_k",
        0.05,
        5.0,
        Log,
        false,
        "half saturation from a tenth to five times the stimulus at the middle action distance (I = 1)",
    ),
    p(
        "sigma_far_cm",
        0.5,
        10.0,
        Log,
        false,
        "from sharper than the 3 cm step between action distances to flat over all of them",
    ),
    p(
        "sigma_near_cm",
        0.5,
        10.0,
        Log,
        false,
        "as sigma_far_cm, inside the preferred distance",
    ),
    p(
        "follow_gain_per_s",
        0.1,
        10.0,
        Log,
        false,
        "at full drive a beetle starts to follow within 0.1 s to 10 s (PAPER.md 0.6, tuned 2.5)",
    ),
    p(
        "explore_rate_per_s",
        0.001667,
        0.1667,
        Log,
        false,
        "an idle beetle starts a walk every 6 s to 10 min",
    ),
    p(
        "explore_end_rate_per_s",
        0.00333,
        0.333,
        Log,
        false,
        "a walk lasts 3 s to 5 min",
    ),
    p(
        "hide_rate_per_s",
        0.000278,
        0.0333,
        Log,
        false,
        "without odor a beetle withdraws once an hour to every 30 s (PAPER.md 1/150, tuned 1/400)",
    ),
    p(
        "wake_odor_gain",
        0.0,
        10.0,
        Lin,
        false,
        "odor speeds waking not at all to elevenfold",
    ),
    p(
        "follow_end_rate_per_s",
        0.001667,
        0.1,
        Log,
        false,
        "a follower keeps at it for 10 s to 10 min on its own",
    ),
    p(
        "follow_lose_rate_per_s",
        0.01,
        2.0,
        Log,
        false,
        "a source behind the beetle is given up within 0.5 s to 100 s",
    ),
    p(
        "follow_no_source_rate_per_s",
        0.001,
        1.0,
        Log,
        false,
        "with the pumps off a follower walks on for 1 s to 15 min",
    ),
    p(
        "follow_turn_gain_rad_s",
        0.1,
        3.0,
        Log,
        false,
        "turning toward the source at 6° to 170° per second",
    ),
    p(
        "follow_heading_noise_rad",
        0.05,
        1.5,
        Log,
        false,
        "from a straight path to one as wandering as exploring",
    ),
    p(
        "follow_speed_cm_s",
        0.5,
        6.0,
        Lin,
        false,
        "stag beetles walk about a body length (5 cm) in 1 to 10 s",
    ),
    p(
        "explore_heading_noise_rad",
        0.1,
        2.0,
        Log,
        false,
        "from nearly straight walks to turning on the spot",
    ),
    p(
        "explore_speed_cm_s",
        0.2,
        4.0,
        Lin,
        false,
        "exploring is walking, at most as fast as following fast",
    ),
    p(
        "flee_speed_cm_s",
        1.0,
        10.0,
        Lin,
        false,
        "a startled beetle runs at up to two body lengths per second",
    ),
    p(
        "flee_mean_s",
        1.0,
        60.0,
        Log,
        false,
        "a flight lasts a second to a minute",
    ),
    p(
        "flee_heading_noise_rad",
        0.05,
        1.5,
        Log,
        false,
        "as follow_heading_noise_rad",
    ),
    p(
        "body_radius_cm",
        1.5,
        4.0,
        Lin,
        false,
        "stag beetles are 3 to 8 cm long; better measured than fitted",
    ),
    p(
        "fear_per_shock",
        0.3,
        10.0,
        Log,
        false,
        "one touch cuts the drive by a quarter (e^−0.3) to nearly all of it (e^−10) (PAPER.md 1, tuned 3)",
    ),
    p(
        "fear_tau_s",
        10.0,
        600.0,
        Log,
        false,
        "a fright wears off in 10 s to 10 min",
    ),
    p(
        "flee_prob_scale",
        0.0,
        0.6666,
        Lin,
        false,
        "a probability scale; above 2/3 the boldest beetle's flee probability would pass 1",
    ),
    p(
        "freeze_scale_s",
        5.0,
        300.0,
        Log,
        false,
        "freezing for seconds to five minutes after a touch",
    ),
    p(
        "freeze_log_sd",
        0.0,
        1.5,
        Lin,
        false,
        "from the same freeze every time to a 20-fold spread within one standard deviation (e^1.5 / e^−1.5)",
    ),
    p(
        "freeze_bold_offset",
        1.0,
        3.0,
        Lin,
        false,
        "≥ 1 keeps every freeze ≥ 0 s; 3 makes boldness matter little",
    ),
    p(
        "freeze_to_hidden_prob",
        0.0,
        1.0,
        Lin,
        false,
        "a probability",
    ),
    p(
        "motivated_prob",
        0.2,
        1.0,
        Lin,
        true,
        "the share of beetles that follow odor at all: the paper's four beetles include one that never succeeded (Table 1), and a bench with fewer than one in five would not have been run",
    ),
    p(
        "rho_beta_a",
        0.5,
        20.0,
        Log,
        true,
        "Beta shape of responsiveness: from U-shaped to tightly concentrated (PAPER.md 6)",
    ),
    p(
        "rho_beta_b",
        0.5,
        20.0,
        Log,
        true,
        "as rho_beta_a (PAPER.md 2: a mean of 0.75)",
    ),
    p(
        "rho_unmotivated_max",
        0.0,
        0.2,
        Lin,
        true,
        "an unmotivated beetle responds at most a fifth as much as a typical motivated one",
    ),
    p(
        "tau_wake_median_s",
        2.0,
        120.0,
        Log,
        true,
        "a hidden beetle wakes within seconds to two minutes (PAPER.md 45, tuned 10)",
    ),
    p(
        "tau_wake_log_sd",
        0.0,
        1.5,
        Lin,
        true,
        "from identical beetles to a 20-fold spread within one standard deviation",
    ),
    p(
        "kappa_median",
        0.2,
        5.0,
        Log,
        true,
        "from steering by any odor ahead or aside to only by odor straight ahead (PAPER.md 2.3, tuned 1.2)",
    ),
    p(
        "kappa_log_sd",
        0.0,
        1.0,
        Lin,
        true,
        "from identical beetles to a 7-fold spread within one standard deviation",
    ),
    p(
        "d_star_mean_cm",
        15.0,
        40.0,
        Lin,
        true,
        "the paper's robots blow from 23 to 29 cm: the preferred distance is near them",
    ),
    p(
        "d_star_sd_cm",
        0.2,
        6.0,
        Log,
        true,
        "from identical beetles to ones that differ by more than the action distances span (PAPER.md 2.5, tuned 1.0)",
    ),
    p("start_hidden_prob", 0.0, 1.0, Lin, true, "a probability"),
];

/// `[beetle]` fields the fit refuses, and why.
pub const NOT_FITTED: &[(&str, &str)] = &[(
    "walls_block_odor",
    "a boolean switch of the model's structure; compare the two models by fitting each",
)];

/// One parameter's prior as the fit uses it.
#[derive(Debug, Clone, PartialEq)]
pub struct Prior {
    /// The `[beetle]` field (`follow_speed_cm_s`).
    pub field: String,
    /// Lowest value.
    pub low: f64,
    /// Highest value.
    pub high: f64,
    /// Linear or log.
    pub scale: Scale,
}

impl Prior {
    /// The `--set` path (`sim.beetle.follow_speed_cm_s`): the parameter's name in
    /// every output.
    pub fn name(&self) -> String {
        format!("{PATH_PREFIX}{}", self.field)
    }

    /// The internal coordinate of `value` (the value, or its logarithm).
    pub fn to_internal(&self, value: f64) -> f64 {
        match self.scale {
            Scale::Linear => value,
            Scale::Log => brids_env::draw::ln(value),
        }
    }

    /// The value at internal coordinate `x`.
    pub fn from_internal(&self, x: f64) -> f64 {
        match self.scale {
            Scale::Linear => x,
            Scale::Log => brids_env::draw::exp(x),
        }
    }

    /// The range in the internal coordinate, on which the prior is uniform.
    pub fn internal_range(&self) -> (f64, f64) {
        (self.to_internal(self.low), self.to_internal(self.high))
    }

    /// The range's width in the value.
    pub fn width(&self) -> f64 {
        self.high - self.low
    }

    /// The distance from `a` to `b` as a fraction of the prior's width, both taken in
    /// the prior's own coordinate (the logarithm on a log scale, where 1..10 is as wide
    /// as 10..100): relative errors and "identified" (a 90 % interval at most 0.5) use it.
    pub fn fraction(&self, a: f64, b: f64) -> f64 {
        let (lo, hi) = self.internal_range();
        (self.to_internal(b) - self.to_internal(a)).abs() / (hi - lo)
    }
}

/// The plausible range of `field`, if it is fittable.
pub fn plausible(field: &str) -> Option<&'static Plausible> {
    PLAUSIBLE.iter().find(|p| p.field == field)
}

/// The `[beetle]` field a NAME names: `sim.beetle.FIELD`, with a helpful error for
/// anything else.
fn field_of(name: &str) -> Result<&str, String> {
    let name = name.trim();
    let field = match name.strip_prefix(PATH_PREFIX) {
        Some(f) => f,
        None if plausible(name).is_some() => {
            return Err(format!("name it by its --set path: {PATH_PREFIX}{name}"));
        }
        None => {
            return Err(format!(
                "only [beetle] parameters are fitted; NAME is a --set path starting \
                 `{PATH_PREFIX}` (`brids model priors` lists them)"
            ));
        }
    };
    if let Some((_, why)) = NOT_FITTED.iter().find(|(f, _)| *f == field) {
        return Err(format!("{field} is not fitted: {why}"));
    }
    if plausible(field).is_none() {
        return Err(format!(
            "{field} is not a [beetle] parameter (`brids model priors` lists them)"
        ));
    }
    Ok(field)
}

/// Checks a prior: a finite, non-empty range, > 0 on a log scale, and both ends valid
/// values of the parameter (every other parameter at its default).
fn check(prior: &Prior) -> Result<(), String> {
    let (lo, hi) = (prior.low, prior.high);
    if !(lo.is_finite() && hi.is_finite() && lo < hi) {
        return Err(format!(
            "the range {lo}..{hi} must be finite with LOW < HIGH"
        ));
    }
    if prior.scale == Scale::Log && lo <= 0.0 {
        return Err(format!("a log-scale range must be > 0 (got {lo}..{hi})"));
    }
    for v in [lo, hi] {
        let problems =
            with_values(&BeetleConfig::default(), &[(&prior.field, v)])?.problems("sim.beetle.");
        if let Some(problem) = problems.first() {
            return Err(format!("{v} is outside what the model accepts: {problem}"));
        }
    }
    Ok(())
}

/// A beetle config as a TOML table (every field).
fn table_of(config: &BeetleConfig) -> toml::Table {
    match toml::Value::try_from(config) {
        Ok(toml::Value::Table(t)) => t,
        _ => unreachable!("a BeetleConfig serializes to a table"),
    }
}

/// The value of numeric field `field` in `config`, if it has one.
pub fn value_of(config: &BeetleConfig, field: &str) -> Option<f64> {
    table_of(config).get(field).and_then(toml::Value::as_float)
}

/// `base` with `values` (field, value) written in, through the TOML value tree so that
/// any field can be set by name.
pub fn with_values(base: &BeetleConfig, values: &[(&str, f64)]) -> Result<BeetleConfig, String> {
    let mut tree = table_of(base);
    for (field, v) in values {
        tree.insert((*field).to_string(), toml::Value::Float(*v));
    }
    toml::Value::Table(tree)
        .try_into()
        .map_err(|e: toml::de::Error| e.to_string())
}

/// Parses one `--fit NAME[=LOW..HIGH]` (the plausible range when no range is given;
/// a given range keeps the parameter's default scale).
pub fn parse_fit_arg(spec: &str) -> Result<Prior, LabError> {
    let err = |message: String| LabError::Usage(format!("--fit {spec}: {message}"));
    let (name, range) = match spec.split_once('=') {
        Some((n, r)) => (n, Some(r)),
        None => (spec, None),
    };
    let field = field_of(name).map_err(err)?;
    let plaus = plausible(field).expect("field_of checked it");
    let (low, high) = match range {
        None => (plaus.low, plaus.high),
        Some(r) => parse_range(r).map_err(err)?,
    };
    let prior = Prior {
        field: field.to_string(),
        low,
        high,
        scale: plaus.scale,
    };
    check(&prior).map_err(err)?;
    Ok(prior)
}

fn parse_range(r: &str) -> Result<(f64, f64), String> {
    let (lo, hi) = r
        .split_once("..")
        .ok_or_else(|| format!("expected LOW..HIGH, e.g. 1.0..4.0 (got `{r}`)"))?;
    let num = |s: &str| {
        s.trim()
            .parse::<f64>()
            .map_err(|_| format!("`{}` is not a number", s.trim()))
    };
    Ok((num(lo)?, num(hi)?))
}

/// Reads a priors file: one table per parameter, keyed by its --set path, e.g.
///
/// ```toml
/// ["sim.beetle.follow_speed_cm_s"]
/// low = 1.0
/// high = 4.0
/// scale = "linear"   # or "log"; default: the parameter's own
/// ```
///
/// `low` and `high` default to the plausible range. Every problem is reported at once.
pub fn read_priors_file(path: &Path) -> Result<Vec<Prior>, LabError> {
    let text = std::fs::read_to_string(path).map_err(|e| LabError::io(path, e))?;
    let malformed = |message: String| LabError::Malformed {
        path: path.to_path_buf(),
        line: 0,
        message,
    };
    let table: toml::Table = text.parse().map_err(|e| malformed(format!("{e}")))?;
    let mut priors = Vec::new();
    let mut problems = Vec::new();
    for (name, value) in &table {
        match prior_of_entry(name, value) {
            Ok(p) => priors.push(p),
            Err(m) => problems.push(format!("[\"{name}\"]: {m}")),
        }
    }
    if priors.is_empty() && problems.is_empty() {
        problems.push("names no parameter".into());
    }
    if !problems.is_empty() {
        return Err(malformed(problems.join("; ")));
    }
    Ok(priors)
}

fn prior_of_entry(name: &str, value: &toml::Value) -> Result<Prior, String> {
    let field = field_of(name)?;
    let plaus = plausible(field).expect("field_of checked it");
    let t = value
        .as_table()
        .ok_or("expected a table with low, high and scale")?;
    let num = |key: &str, default: f64| match t.get(key) {
        None => Ok(default),
        Some(toml::Value::Float(f)) => Ok(*f),
        Some(toml::Value::Integer(i)) => Ok(*i as f64),
        Some(_) => Err(format!("{key}: expected a number")),
    };
    let scale = match t.get("scale") {
        None => plaus.scale,
        Some(v) => match v.as_str() {
            Some("linear") => Scale::Linear,
            Some("log") => Scale::Log,
            _ => return Err(format!("scale: expected \"linear\" or \"log\" (got {v})")),
        },
    };
    if let Some(k) = t
        .keys()
        .find(|k| !["low", "high", "scale"].contains(&k.as_str()))
    {
        return Err(format!("unknown key `{k}` (expected low, high, scale)"));
    }
    let prior = Prior {
        field: field.to_string(),
        low: num("low", plaus.low)?,
        high: num("high", plaus.high)?,
        scale,
    };
    check(&prior)?;
    Ok(prior)
}

/// Checks a set of priors: at least one, none twice.
pub fn check_set(priors: &[Prior]) -> Result<(), LabError> {
    if priors.is_empty() {
        return Err(LabError::Usage(
            "name the parameters to fit: --fit sim.beetle.FIELD[=LOW..HIGH] (repeatable) or \
             --priors FILE (`brids model priors` lists the parameters)"
                .into(),
        ));
    }
    for (i, p) in priors.iter().enumerate() {
        if priors[..i].iter().any(|q| q.field == p.field) {
            return Err(LabError::Usage(format!("{} is fitted twice", p.name())));
        }
    }
    Ok(())
}

/// The plausible ranges as the markdown table docs/MODEL.md prints.
pub fn plausible_markdown() -> String {
    let defaults = table_of(&BeetleConfig::default());
    let mut s = String::from(
        "| parameter (`sim.beetle.`…) | default | plausible range | scale | population | why |\n\
         |---|---|---|---|---|---|\n",
    );
    for p in PLAUSIBLE {
        let d = defaults
            .get(p.field)
            .map(|v| v.to_string())
            .unwrap_or_default();
        s.push_str(&format!(
            "| `{}` | {} | {} – {} | {} | {} | {} |\n",
            p.field,
            d,
            p.low,
            p.high,
            p.scale.name(),
            if p.population { "yes" } else { "" },
            p.reason
        ));
    }
    for (f, why) in NOT_FITTED {
        s.push_str(&format!("| `{f}` | | not fitted | | | {why} |\n"));
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_numeric_field_has_a_range_that_holds_its_default() {
        let tree = table_of(&BeetleConfig::default());
        for (field, v) in &tree {
            if let Some(d) = v.as_float() {
                let p = plausible(field).unwrap_or_else(|| panic!("{field} has no range"));
                assert!(p.low <= d && d <= p.high, "{field}: default {d} outside");
                let prior = parse_fit_arg(&format!("{PATH_PREFIX}{field}")).unwrap();
                assert_eq!((prior.low, prior.high), (p.low, p.high));
            } else {
                assert!(NOT_FITTED.iter().any(|(f, _)| f == field), "{field}");
            }
        }
        assert_eq!(tree.len(), PLAUSIBLE.len() + NOT_FITTED.len());
    }

    #[test]
    fn fit_arguments() {
        let p = parse_fit_arg("sim.beetle.follow_speed_cm_s=1..3.5").unwrap();
        assert_eq!(
            (p.field.as_str(), p.low, p.high),
            ("follow_speed_cm_s", 1.0, 3.5)
        );
        assert_eq!(p.name(), "sim.beetle.follow_speed_cm_s");
        let e = |s: &str| parse_fit_arg(s).unwrap_err().to_string();
        assert!(e("sim.beetle.walls_block_odor").contains("not fitted"));
        assert!(e("follow_speed_cm_s").contains("sim.beetle.follow_speed_cm_s"));
        assert!(e("sim.robot.cruise_speed_cm_s").contains("only [beetle]"));
        assert!(e("sim.beetle.nope").contains("not a [beetle] parameter"));
        assert!(e("sim.beetle.follow_speed_cm_s=3..1").contains("LOW < HIGH"));
        assert!(e("sim.beetle.follow_speed_cm_s=a..1").contains("not a number"));
        assert!(e("sim.beetle.motivated_prob=0.5..1.5").contains("outside what the model"));
        assert!(e("sim.beetle.fear_tau_s=0..10").contains("log-scale"));
    }

    #[test]
    fn fractions_of_the_prior_by_hand() {
        // Linear 1..6: 2 to 3.5 is 1.5 / 5 = 0.3.
        let p = parse_fit_arg("sim.beetle.follow_speed_cm_s=1..6").unwrap();
        assert!((p.fraction(3.5, 2.0) - 0.3).abs() < 1e-12);
        // Log 10..1000: 10 to 100 is ln 10 / ln 100 = 0.5.
        let p = parse_fit_arg("sim.beetle.fear_tau_s=10..1000").unwrap();
        assert!((p.fraction(10.0, 100.0) - 0.5).abs() < 1e-12);
    }

    #[test]
    fn log_scale_round_trip() {
        let p = parse_fit_arg("sim.beetle.fear_tau_s").unwrap();
        assert_eq!(p.scale, Scale::Log);
        assert!((p.from_internal(p.to_internal(120.0)) - 120.0).abs() < 1e-9);
        assert_eq!(p.internal_range().0, brids_env::draw::ln(10.0));
    }

    #[test]
    fn priors_file_reports_every_problem() {
        let dir = tempfile::tempdir().unwrap();
        let f = dir.path().join("p.toml");
        std::fs::write(
            &f,
            "[\"sim.beetle.follow_speed_cm_s\"]\nlow = 1\nhigh = 3.0\n\
             [\"sim.beetle.walls_block_odor\"]\n[\"sim.beetle.fear_tau_s\"]\nscale = \"cubic\"\n",
        )
        .unwrap();
        let e = read_priors_file(&f).unwrap_err().to_string();
        assert!(e.contains("walls_block_odor") && e.contains("cubic"), "{e}");
        std::fs::write(&f, "[\"sim.beetle.follow_speed_cm_s\"]\nlow = 1\n").unwrap();
        let p = read_priors_file(&f).unwrap();
        assert_eq!((p[0].low, p[0].high), (1.0, 6.0));
        assert!(check_set(&[p[0].clone(), p[0].clone()]).is_err());
        assert!(check_set(&[]).is_err());
    }

    #[test]
    fn the_model_card_prints_this_table() {
        let card =
            std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/../../docs/MODEL.md"))
                .unwrap();
        assert!(
            card.contains(&plausible_markdown()),
            "docs/MODEL.md's plausible ranges differ from model::priors::PLAUSIBLE; \
             paste `brids model priors --markdown` into the card"
        );
    }
}
