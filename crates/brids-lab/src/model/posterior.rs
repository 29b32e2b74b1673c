//! What a fit writes: the weighted posterior sample (`posterior.csv`), its summary
//! (`summary.json`), and the joint draw of highest posterior density as a complete
//! `[beetle]` file (`beetle.toml`).

use super::abc::{Generation, Outcome, weighted_quantile};
use super::kernel::Kernel;
use super::priors::{Prior, with_values};
use crate::LabError;
use brids_env::draw::exp;
use brids_sim::beetle::BeetleConfig;
use serde::Serialize;
use std::collections::BTreeMap;

/// One parameter's posterior summary (natural units).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ParamSummary {
    /// Weighted mean.
    pub mean: f64,
    /// Weighted median.
    pub median: f64,
    /// Weighted 5 % quantile.
    pub q05: f64,
    /// Weighted 95 % quantile.
    pub q95: f64,
    /// Effective sample size of the population.
    pub ess: f64,
}

/// The final population in natural units: one row per particle.
pub fn values(priors: &[Prior], g: &Generation) -> Vec<Vec<f64>> {
    g.points()
        .iter()
        .map(|x| {
            priors
                .iter()
                .zip(x)
                .map(|(p, v)| p.from_internal(*v))
                .collect()
        })
        .collect()
}

/// Each parameter's summary, by name (the --set path), in the priors' order.
pub fn summarize(priors: &[Prior], g: &Generation) -> Vec<(String, ParamSummary)> {
    let rows = values(priors, g);
    let w = g.weight_values();
    let ess = g.ess();
    priors
        .iter()
        .enumerate()
        .map(|(i, p)| {
            let col: Vec<f64> = rows.iter().map(|r| r[i]).collect();
            let total: f64 = w.iter().sum();
            let mean = col.iter().zip(&w).map(|(v, w)| v * w).sum::<f64>() / total;
            let s = ParamSummary {
                mean,
                median: weighted_quantile(&col, &w, 0.5),
                q05: weighted_quantile(&col, &w, 0.05),
                q95: weighted_quantile(&col, &w, 0.95),
                ess,
            };
            (p.name(), s)
        })
        .collect()
}

/// The index of the particle of highest posterior density: the weighted kernel density
/// estimate Σ_j W_j N(θ_i; θ_j, h² Σ) at each particle, in the priors' internal
/// coordinates, with Scott's factor h = n^(−1/(d+4)).
pub fn hpd_index(priors: &[Prior], g: &Generation) -> usize {
    let pts = g.points();
    let w = g.weight_values();
    let d = priors.len();
    let h = (pts.len() as f64).powf(-1.0 / (d as f64 + 4.0));
    let floor: Vec<f64> = priors
        .iter()
        .map(|p| {
            let (lo, hi) = p.internal_range();
            (hi - lo) * 1e-6
        })
        .collect();
    let kernel = Kernel::for_population(&pts, &w, h * h, &floor);
    let density = |x: &Vec<f64>| -> f64 {
        pts.iter()
            .zip(&w)
            .map(|(c, wj)| wj * exp(kernel.log_density(x, c)))
            .sum()
    };
    let mut best = (0, f64::NEG_INFINITY);
    for (i, x) in pts.iter().enumerate() {
        let v = density(x);
        if v > best.1 {
            best = (i, v);
        }
    }
    best.0
}

/// `posterior.csv`: `particle,weight,distance,NAME...` (natural units, shortest exact
/// decimals).
pub fn posterior_csv(priors: &[Prior], g: &Generation) -> String {
    let mut s = String::from("particle,weight,distance");
    for p in priors {
        s.push(',');
        s.push_str(&p.name());
    }
    s.push('\n');
    let w = g.weight_values();
    let d = g.distance_values();
    for (i, row) in values(priors, g).iter().enumerate() {
        s.push_str(&format!("{i},{},{}", w[i], d[i]));
        for v in row {
            s.push_str(&format!(",{v}"));
        }
        s.push('\n');
    }
    s
}

/// `summary.json`: `{"params": {NAME: {mean, median, q05, q95, ess}}, "simulations": N,
/// "seed": S}` plus the generations, the stop reason, the highest-density draw, each
/// parameter's prior and whether the data identify it (90 % interval ≤ half the prior's
/// width), and `extra` (the data, the statistics).
pub fn summary_json(
    priors: &[Prior],
    outcome: &Outcome,
    seed: u64,
    extra: serde_json::Map<String, serde_json::Value>,
) -> serde_json::Value {
    let g = outcome.last();
    let in_prior_order = summarize(priors, g);
    // Whether each is identified, from its own row: `params` below is sorted by name,
    // the priors are in the order they were given.
    let identified: BTreeMap<String, bool> = in_prior_order
        .iter()
        .zip(priors)
        .map(|((n, s), p)| (n.clone(), p.fraction(s.q05, s.q95) <= 0.5))
        .collect();
    let params: BTreeMap<String, ParamSummary> = in_prior_order.into_iter().collect();
    let best = &values(priors, g)[hpd_index(priors, g)];
    let mut out = serde_json::json!({
        "params": params,
        "simulations": outcome.finished.simulations,
        "seed": seed,
        "stop": outcome.finished.reason,
        "population": g.particles.len(),
        "generations": outcome.generations.iter().map(|g| serde_json::json!({
            "t": g.t,
            "epsilon": g.epsilon.map(|e| e.0),
            "proposed": g.proposed,
            "acceptance": g.acceptance(),
            "ess": g.ess(),
            "simulations": g.simulations,
        })).collect::<Vec<_>>(),
        "highest_density": priors.iter().zip(best).map(|(p, v)| (p.name(), *v)).collect::<BTreeMap<_, _>>(),
        "priors": priors.iter().map(|p| (p.name(), serde_json::json!({
            "low": p.low, "high": p.high, "scale": p.scale.name(),
        }))).collect::<BTreeMap<_, _>>(),
        "identified": identified,
    });
    if let serde_json::Value::Object(o) = &mut out {
        o.extend(extra);
    }
    out
}

/// The highest-density draw written into `base` (the data's `[beetle]`), as a complete
/// beetle file: every field at top level, as `configs/beetle.toml` and `--beetle FILE`
/// take it.
pub fn beetle_toml(
    priors: &[Prior],
    g: &Generation,
    base: &BeetleConfig,
    header: &str,
) -> Result<String, LabError> {
    let best = &values(priors, g)[hpd_index(priors, g)];
    let fields: Vec<(&str, f64)> = priors
        .iter()
        .zip(best)
        .map(|(p, v)| (p.field.as_str(), *v))
        .collect();
    let config = with_values(base, &fields).map_err(LabError::Usage)?;
    let body = toml::to_string(&config).map_err(|e| LabError::Usage(e.to_string()))?;
    let mut s = String::new();
    for line in header.lines() {
        s.push_str(&format!("# {line}\n"));
    }
    s.push_str(&body);
    Ok(s)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::abc::{Exact, Finished, StopReason};
    use crate::model::priors::Scale;

    fn prior(field: &str, low: f64, high: f64) -> Prior {
        Prior {
            field: field.into(),
            low,
            high,
            scale: Scale::Linear,
        }
    }

    /// "identified" belongs to each parameter's own interval, whatever order the priors
    /// came in (a regression: it was zipped with the name-sorted summaries).
    #[test]
    fn identified_follows_each_parameters_own_interval() {
        // Given out of alphabetical order: z_wide first, a_narrow second.
        let priors = vec![prior("z_wide", 0.0, 10.0), prior("a_narrow", 0.0, 10.0)];
        // 20 equally weighted particles: z_wide spread over 0..9.5 (a 90 % interval of
        // about 0.5..9 = 85 % of the prior: not identified), a_narrow over 5.0..5.95
        // (about 9 % of the prior: identified).
        let particles: Vec<Vec<Exact>> = (0..20)
            .map(|i| vec![Exact(0.5 * i as f64), Exact(5.0 + 0.05 * i as f64)])
            .collect();
        let g = Generation {
            t: 0,
            epsilon: None,
            particles,
            weights: vec![Exact(1.0 / 20.0); 20],
            distances: vec![Exact(0.0); 20],
            scales: vec![Exact(1.0)],
            proposed: 20,
            simulations: 20,
        };
        let outcome = Outcome {
            generations: vec![g],
            finished: Finished {
                reason: StopReason::Budget,
                simulations: 20,
            },
        };
        let s = summary_json(&priors, &outcome, 1, serde_json::Map::new());
        let id = &s["identified"];
        assert_eq!(id["sim.beetle.a_narrow"], serde_json::json!(true), "{s}");
        assert_eq!(id["sim.beetle.z_wide"], serde_json::json!(false), "{s}");
    }
}
