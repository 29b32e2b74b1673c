//! The fit's ABC-SMC on a toy model with an exact posterior, against that posterior and
//! against pyabc (PyPI) run with the same statistic, distance and tolerance schedule
//! (tools/abc_crosscheck.py); its determinism over thread counts; and resuming a fit
//! from its directory.
//!
//! Toy model: a normal mean μ with prior U(0, 3); the data are N = 10 draws of N(μ, 1)
//! summarised by their mean m_obs = 0.4, so a simulation is μ + Z/√N and the distance
//! |m − m_obs|. As ε → 0 the ABC posterior is the exact one: N(m_obs, 1/N) truncated
//! to [0, 3].

use brids_env::draw::standard_normal;
use brids_lab::LabError;
use brids_lab::model::Summaries;
use brids_lab::model::abc::{
    Abc, Batches, Distance, Outcome, Run, Settings, Simulator, Store, weighted_quantile,
};
use brids_lab::model::priors::{Prior, Scale};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use std::path::Path;

const N: f64 = 10.0;
const OBSERVED: f64 = 0.4;
const LOW: f64 = 0.0;
const HIGH: f64 = 3.0;

struct NormalMean;

impl Simulator for NormalMean {
    fn simulate(&self, values: &[f64], seed: u64) -> Result<Summaries, LabError> {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut s = Summaries::default();
        s.push_scalar("m", values[0] + standard_normal(&mut rng) / N.sqrt());
        Ok(s)
    }
}

fn prior() -> Vec<Prior> {
    vec![Prior {
        field: "toy_mu".into(),
        low: LOW,
        high: HIGH,
        scale: Scale::Linear,
    }]
}

fn observed() -> Distance {
    let mut s = Summaries::default();
    s.push_scalar("m", OBSERVED);
    Distance::new(s)
}

fn settings(population: usize, generations: usize) -> Settings {
    let mut s = Settings::new(population, 1_000_000, 1);
    s.max_generations = generations;
    s
}

fn run(settings: Settings, store: Option<&Store>) -> Outcome {
    let priors = prior();
    let distance = observed();
    let abc = Abc {
        priors: &priors,
        simulator: &NormalMean,
        distance: &distance,
        settings,
    };
    abc.run(store, &mut |_| {}).unwrap()
}

/// Weighted mean, standard deviation and ESS of the last population.
fn moments(o: &Outcome) -> (f64, f64, f64) {
    let g = o.last();
    let x: Vec<f64> = g.points().iter().map(|p| p[0]).collect();
    let w = g.weight_values();
    let total: f64 = w.iter().sum();
    let mean = x.iter().zip(&w).map(|(x, w)| x * w).sum::<f64>() / total;
    let var = x
        .iter()
        .zip(&w)
        .map(|(x, w)| w * (x - mean).powi(2))
        .sum::<f64>()
        / total;
    (mean, var.sqrt(), g.ess())
}

/// The exact posterior's mean and standard deviation: N(0.4, 0.1) truncated to [0, 3],
/// by Simpson's rule on 30,000 intervals. (Closed form for the mean: 0.4 + σ φ(α) /
/// (1 − Φ(α)) with σ = 0.3162, α = −1.265: 0.4 + 0.3162 · 0.1792 / 0.8971 ≈ 0.4632.)
fn exact_posterior() -> (f64, f64) {
    let sd = 1.0 / N.sqrt();
    let f = |x: f64| (-0.5 * ((x - OBSERVED) / sd).powi(2)).exp();
    let n = 30_000;
    let h = (HIGH - LOW) / n as f64;
    let simpson = |g: &dyn Fn(f64) -> f64| {
        (0..=n)
            .map(|i| {
                let c = if i == 0 || i == n {
                    1.0
                } else if i % 2 == 1 {
                    4.0
                } else {
                    2.0
                };
                c * g(LOW + i as f64 * h)
            })
            .sum::<f64>()
            * h
            / 3.0
    };
    let z = simpson(&f);
    let mean = simpson(&|x| x * f(x)) / z;
    let var = simpson(&|x| (x - mean).powi(2) * f(x)) / z;
    (mean, var.sqrt())
}

#[test]
fn the_exact_posterior_by_hand() {
    let (mean, sd) = exact_posterior();
    assert!((mean - 0.4632).abs() < 5e-4, "{mean}");
    // Truncation narrows it below 0.3162.
    assert!(sd < 0.3162 && sd > 0.25, "{sd}");
}

#[test]
fn abc_smc_finds_the_toy_models_exact_posterior() {
    let o = run(settings(1000, 8), None);
    let (mean, sd, ess) = moments(&o);
    let (exact_mean, exact_sd) = exact_posterior();
    // Monte-Carlo standard error of the mean: sd / √ESS ≈ 0.29 / √500 ≈ 0.013; allow 4,
    // plus the final tolerance (≈ 0.01), which widens the ABC posterior a little.
    let eps = o.last().epsilon.unwrap().0;
    let tol = 4.0 * exact_sd / ess.sqrt() + eps;
    assert!(
        (mean - exact_mean).abs() < tol,
        "mean {mean} vs {exact_mean} (±{tol})"
    );
    assert!(
        (sd - exact_sd).abs() < 0.1 * exact_sd + eps,
        "sd {sd} vs {exact_sd}"
    );
    // The ε schedule falls: each generation's ε is the previous population's median.
    let eps: Vec<f64> = o.generations[1..]
        .iter()
        .map(|g| g.epsilon.unwrap().0)
        .collect();
    assert!(eps.windows(2).all(|w| w[1] < w[0]), "{eps:?}");
    // ε₁ is the weighted median of generation 0's distances.
    let g0 = &o.generations[0];
    assert_eq!(
        eps[0],
        weighted_quantile(&g0.distance_values(), &g0.weight_values(), 0.5)
    );
}

#[test]
fn the_fit_is_the_same_for_any_thread_count() {
    let one = brids_lab::model::in_pool(1, || run(settings(200, 4), None)).unwrap();
    let two = brids_lab::model::in_pool(2, || run(settings(200, 4), None)).unwrap();
    assert_eq!(one, two);
}

fn fingerprint() -> serde_json::Value {
    serde_json::json!({"toy": "normal mean", "population": 200})
}

#[test]
fn a_fit_cut_short_resumes_to_the_uninterrupted_result() {
    let whole = run(settings(200, 5), None);
    let dir = tempfile::tempdir().unwrap();
    let store = Store::open(dir.path(), &fingerprint()).unwrap();
    run(settings(200, 5), Some(&store));
    // As if killed after generation 2 had been saved: later files gone.
    for t in 3..5 {
        std::fs::remove_file(dir.path().join(format!("generations/gen-{t:03}.json"))).unwrap();
    }
    std::fs::remove_file(dir.path().join("finished.json")).unwrap();
    let mut resumed = Vec::new();
    let again = run_with_progress(settings(200, 5), &store, &mut resumed);
    assert_eq!(again, whole);
    assert_eq!(resumed, vec![true, true, true, false, false]);
    // A finished fit run again is read back whole.
    assert_eq!(run(settings(200, 5), Some(&store)), whole);
    // Another fit's directory is refused.
    let other = serde_json::json!({"toy": "something else"});
    let e = Store::open(dir.path(), &other).unwrap_err().to_string();
    assert!(e.contains("holds another fit"), "{e}");
}

/// The toy fit with its batches simulated "elsewhere": the run stops at each missing
/// batch, the batches it asks for are simulated one by one (as a Slurm array's tasks
/// would, on one thread), and the run goes on from the directory.
#[test]
fn a_fit_whose_batches_run_elsewhere_ends_where_a_fit_run_here_does() {
    // Budget 2600 with population 200: at most 13 batches in all.
    let mut s = settings(200, 5);
    s.budget = 2600;
    let here = run(s.clone(), None);
    let dir = tempfile::tempdir().unwrap();
    let store = Store::open(dir.path(), &fingerprint()).unwrap();
    let (priors, distance) = (prior(), observed());
    let abc = Abc {
        priors: &priors,
        simulator: &NormalMean,
        distance: &distance,
        settings: s,
    };
    let mut rounds = Vec::new();
    let elsewhere = loop {
        match abc
            .run_with(Some(&store), Batches::Elsewhere, &mut |_| {})
            .unwrap()
        {
            Run::Finished(o) => break o,
            Run::Needs(n) => {
                // Generation 0 keeps every finite draw: one batch is enough.
                if n.t == 0 {
                    assert_eq!((n.first, n.likely), (0, 1));
                }
                let want = n.likely.min(n.allowed);
                let todo = store.missing_batches(n.t, n.first..n.first + want);
                assert_eq!(todo.first(), Some(&n.first), "{n:?}");
                for b in &todo {
                    let ran = brids_lab::model::in_pool(1, || abc.simulate_batch(&store, n.t, *b));
                    assert!(ran.unwrap().unwrap());
                    // Run twice (a requeued task), it does nothing.
                    assert!(!abc.simulate_batch(&store, n.t, *b).unwrap());
                }
                rounds.push((n.t, todo));
            }
        }
    };
    assert_eq!(elsewhere, here, "rounds {rounds:?}");
    assert!(
        rounds.len() >= 5,
        "one round per generation at least: {rounds:?}"
    );
    // Each generation's batch files are gone once it is saved.
    let left = std::fs::read_dir(dir.path().join("batches"))
        .unwrap()
        .count();
    assert_eq!(left, 0);
    // A batch of a generation that cannot start yet is refused.
    let early = tempfile::tempdir().unwrap();
    let fresh = Store::open(early.path(), &fingerprint()).unwrap();
    let e = abc.simulate_batch(&fresh, 2, 0).unwrap_err().to_string();
    assert!(e.contains("cannot start yet"), "{e}");
}

/// A batch file that does not belong to the fit is reported, naming the file.
#[test]
fn a_batch_of_another_fit_is_refused_by_name() {
    let dir = tempfile::tempdir().unwrap();
    let store = Store::open(dir.path(), &fingerprint()).unwrap();
    let (priors, distance) = (prior(), observed());
    let small = Abc {
        priors: &priors,
        simulator: &NormalMean,
        distance: &distance,
        settings: settings(100, 3),
    };
    assert!(small.simulate_batch(&store, 0, 0).unwrap());
    // The same directory read by a fit of population 200: the batch holds 100.
    let large = Abc {
        settings: settings(200, 3),
        ..small
    };
    let e = large
        .run(Some(&store), &mut |_| {})
        .unwrap_err()
        .to_string();
    assert!(e.contains("batch-00000.json"), "{e}");
    assert!(e.contains("the fit's population is 200"), "{e}");
}

fn run_with_progress(settings: Settings, store: &Store, resumed: &mut Vec<bool>) -> Outcome {
    let priors = prior();
    let distance = observed();
    let abc = Abc {
        priors: &priors,
        simulator: &NormalMean,
        distance: &distance,
        settings,
    };
    abc.run(Some(store), &mut |p| resumed.push(p.resumed))
        .unwrap()
}

/// The python that has pyabc: `BRIDS_PYTHON`, else `python3`. `None` (skip) when it
/// lacks pyabc, unless `CI` is set: there a missing pyabc is a failure.
fn python_with_pyabc() -> Option<String> {
    let python = std::env::var("BRIDS_PYTHON").unwrap_or_else(|_| "python3".into());
    let ok = std::process::Command::new(&python)
        .args(["-c", "import pyabc"])
        .output()
        .is_ok_and(|o| o.status.success());
    if ok {
        return Some(python);
    }
    assert!(
        std::env::var_os("CI").is_none(),
        "{python} has no pyabc: pip install pyabc==0.13.0"
    );
    eprintln!("skipped: {python} has no pyabc (pip install pyabc==0.13.0)");
    None
}

#[test]
fn pyabc_agrees_on_the_toy_model() {
    let Some(python) = python_with_pyabc() else {
        return;
    };
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../tools/abc_crosscheck.py");
    let out = std::process::Command::new(python)
        .arg(script)
        .args(["--observed", "0.4", "--low", "0", "--high", "3"])
        .args(["--population", "1000", "--generations", "6", "--seed", "1"])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let line = String::from_utf8_lossy(&out.stdout);
    let theirs: serde_json::Value = serde_json::from_str(line.lines().last().unwrap()).unwrap();
    let (their_mean, their_sd, their_ess) = (
        theirs["mean"].as_f64().unwrap(),
        theirs["sd"].as_f64().unwrap(),
        theirs["ess"].as_f64().unwrap(),
    );
    let (mean, sd, ess) = moments(&run(settings(1000, 6), None));
    // Means within Monte-Carlo error: 4 standard errors of the difference.
    let se = (sd * sd / ess + their_sd * their_sd / their_ess).sqrt();
    assert!(
        (mean - their_mean).abs() < 4.0 * se,
        "brids {mean} (sd {sd}, ESS {ess}) vs pyabc {their_mean} (sd {their_sd}, ESS {their_ess})"
    );
    assert!(
        (sd - their_sd).abs() < 0.15 * their_sd,
        "sd {sd} vs {their_sd}"
    );
}

/// The fit reads trajectories when the data hold poses: an operator replication
/// (20 episodes) simulated at `follow_speed_cm_s` = 4 (the default beetle follows at 2), kept as poses
/// only (as a `brids track` file gives them: no episode rows), fitted with the walking
/// speed over its plausible range 0.5–6. The beetle's speed distribution
/// (`speed_cm_s/operator`) shows the follow speed directly, so the 90 % interval must
/// cover 4 and be at most half the prior's width (identified).
#[test]
fn the_fit_recovers_a_walking_speed_from_poses_alone() {
    use brids_lab::model::{fit, sim_data, simulate};
    use brids_lab::{overrides::Override, preset};
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let load = |sets: &[&str]| {
        let o: Vec<Override> = sets.iter().map(|s| Override::parse(s).unwrap()).collect();
        preset::load(&preset::find_preset("operator", &root).unwrap(), &o, &root).unwrap()
    };
    let truth = load(&["sim.beetle.follow_speed_cm_s=4", "experiment.episodes=20"]);
    let mut data = sim_data::simulate_preset(&truth, 11, 0, 1, true).unwrap();
    data.episodes.clear();
    assert_eq!(data.trajectories.len(), 20);
    let observed = fit::observed_statistics(std::slice::from_ref(&data));
    assert!(
        observed.sample("speed_cm_s/operator").is_some(),
        "{observed:?}"
    );
    assert!(
        observed.scalar("success/operator").is_none(),
        "no episode rows, no outcomes"
    );
    let data = vec![data];
    let base = load(&["experiment.episodes=20"]);
    let plans = simulate::plan(&data, &mut |_| Ok(base.clone())).unwrap();
    assert_eq!(
        plans[0].episodes,
        vec![(1..=20).collect()],
        "the poses' episodes"
    );
    let prior = brids_lab::model::priors::parse_fit_arg("sim.beetle.follow_speed_cm_s").unwrap();
    let mut s = Settings::new(80, 800, 5);
    s.max_generations = 6;
    let dir = tempfile::tempdir().unwrap();
    let result = brids_lab::model::in_pool(2, || {
        fit::fit(&data, plans, vec![prior], &[], s, dir.path(), &mut |_| {})
    })
    .unwrap()
    .unwrap();
    let p = &result.summary["params"]["sim.beetle.follow_speed_cm_s"];
    let (q05, q95) = (p["q05"].as_f64().unwrap(), p["q95"].as_f64().unwrap());
    eprintln!("follow_speed_cm_s: 90 % interval {q05:.3}..{q95:.3}");
    assert!(
        q05 <= 4.0 && 4.0 <= q95,
        "90 % interval {q05}..{q95} misses 4"
    );
    assert!(
        q95 - q05 <= 0.5 * (6.0 - 0.5),
        "not identified: {q05}..{q95}"
    );
}
