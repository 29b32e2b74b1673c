//! `brids model`: fit the beetle model to data, list the priors, validate the fit
//! (docs/MODEL.md, "Fitting"), check a beetle against data (`model_check`,
//! docs/OBSERVATIONS.md).

use crate::model_slurm::Mode;
use crate::{beetle_and_set, lab, usage};
use brids_lab::model::abc::{Batches, Progress, Settings};
use brids_lab::model::{fit, priors, simulate, validate};
use brids_lab::overrides::Override;
use brids_lab::preset::{self, Preset};
use clap::Subcommand;
use std::collections::BTreeMap;
use std::path::PathBuf;
use std::time::Instant;

/// The `brids model` commands.
#[derive(Debug, Subcommand)]
pub enum ModelCommand {
    /// Fit `[beetle]` parameters to data by ABC-SMC (likelihood-free Bayesian
    /// inference): posterior.csv, summary.json, pairplot.svg and beetle.toml in --out.
    ///
    /// Each data set names the presets that produced it (its `experiment` column); the
    /// fit simulates copies of the data under those presets with the fitted values set,
    /// and never reads the beetle a run recorded. Killed, it resumes from --out when run
    /// again with the same arguments.
    Fit(FitArgs),
    /// The fittable `[beetle]` parameters with their plausible ranges (the default
    /// priors) and the reason for each.
    Priors {
        /// As the markdown table docs/MODEL.md prints.
        #[arg(long)]
        markdown: bool,
    },
    /// Test the fit on synthetic data from known parameters: recovery, shrinkage with
    /// more data, and simulation-based calibration (--sbc N).
    Validate(ValidateArgs),
    /// Posterior predictive check: each summary statistic of the data against its
    /// distribution over simulated copies of the data under one beetle (observed value,
    /// simulated median and 90 % band, quantile, verdict).
    Check(crate::model_check::CheckArgs),
}

/// What both `fit` and `validate` take: the parameters, the base model, the ABC settings.
#[derive(Debug, clap::Args)]
pub struct FitOptions {
    /// A parameter to fit, by its --set path, with an optional range (default: its
    /// plausible range, `brids model priors`): `--fit sim.beetle.follow_speed_cm_s=1..4`.
    /// Repeatable.
    #[arg(long = "fit", value_name = "NAME[=LOW..HIGH]")]
    fit: Vec<String>,
    /// A priors file (TOML, one table per parameter: low, high, scale); with --fit, both.
    #[arg(long, value_name = "FILE")]
    priors: Option<PathBuf>,
    /// A beetle file whose values the unfitted parameters take (default: each preset's).
    #[arg(long, value_name = "FILE")]
    beetle: Option<PathBuf>,
    /// Override a preset field of the simulated experiments (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    set: Vec<String>,
    /// Particles per generation.
    #[arg(long, default_value_t = 200)]
    population: usize,
    /// Most simulations (copies of the data) in all.
    #[arg(long, default_value_t = 10_000)]
    budget: u64,
    /// Most generations (generation 0, from the prior, included).
    #[arg(long, default_value_t = 30)]
    generations: usize,
    /// Stop after a generation that accepts fewer than this fraction of its proposals.
    #[arg(long, default_value_t = 0.01)]
    min_acceptance: f64,
    /// The fit's seed: the result depends on it alone.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Worker threads (0 = one per core). Results do not depend on it.
    #[arg(long, default_value_t = 0)]
    threads: usize,
    /// No progress on stderr.
    #[arg(long)]
    quiet: bool,
}

/// `brids model fit`.
#[derive(Debug, clap::Args)]
pub struct FitArgs {
    /// A data set (repeatable), in any form `brids model check` reads: an
    /// observation-format directory or its observations.toml (data/paper/), a run
    /// directory, a live run directory, an episodes.csv, or EXPERIMENT=FILE for a pose
    /// file or an episode trace (docs/OBSERVATIONS.md). The fit uses the episodes'
    /// outcomes and, where the data hold poses, the trajectory statistics.
    #[arg(long = "data", value_name = "PATH", required = true)]
    data: Vec<String>,
    /// Fit only this experiment of the data (repeatable; default: all): `--experiment A
    /// --experiment B` fits the paper's bench without Table 2's other setups.
    #[arg(long = "experiment", value_name = "ID")]
    experiment: Vec<String>,
    /// Fit only the statistics of this kind (repeatable; default: all the data have):
    /// success, insect_success, end, iterations, duration_s. `--statistics success
    /// --statistics insect_success` leaves out lap times, which the robots' travel sets
    /// as much as the beetle.
    #[arg(long = "statistics", value_name = "KIND")]
    statistics: Vec<String>,
    /// The preset of experiment ID when it is not configs/experiments/ID.toml.
    #[arg(long = "preset", value_name = "ID=FILE")]
    preset: Vec<String>,
    /// The fit's directory (created; an existing one holding the same fit is resumed).
    #[arg(long)]
    out: PathBuf,
    #[command(flatten)]
    opts: FitOptions,
    #[command(flatten)]
    cluster: crate::model_slurm::FitSlurmArgs,
}

/// `brids model validate`.
#[derive(Debug, clap::Args)]
pub struct ValidateArgs {
    /// The preset whose episodes make the synthetic data (a name or a file).
    #[arg(long, default_value = "operator")]
    preset: String,
    /// Episodes of synthetic data for the recovery.
    #[arg(long, default_value_t = 120)]
    episodes: usize,
    /// The true values (NAME=VALUE, repeatable); default: the preset's beetle.
    #[arg(long = "truth", value_name = "NAME=VALUE")]
    truth: Vec<String>,
    /// Also fit 30 and 300 episodes and compare the 90 % intervals' widths.
    #[arg(long)]
    shrinkage: bool,
    /// Simulation-based calibration over this many data sets drawn from the prior
    /// (0: none; at least 50 for a verdict).
    #[arg(long, default_value_t = 0)]
    sbc: usize,
    /// Write validation.json and recovery.svg (the recovery's pair plot, the truth
    /// marked) in this directory.
    #[arg(long)]
    out: Option<PathBuf>,
    #[command(flatten)]
    opts: FitOptions,
}

/// Runs a `brids model` command.
pub fn run(cmd: ModelCommand) -> anyhow::Result<()> {
    match cmd {
        ModelCommand::Fit(args) => fit_cmd(args),
        ModelCommand::Priors { markdown } => {
            if markdown {
                print!("{}", priors::plausible_markdown());
            } else {
                for p in priors::PLAUSIBLE {
                    println!(
                        "{}{:<28} {:>9} .. {:<9} {:<6} {}",
                        priors::PATH_PREFIX,
                        p.field,
                        p.low,
                        p.high,
                        p.scale.name(),
                        p.reason
                    );
                }
                for (f, why) in priors::NOT_FITTED {
                    println!("{}{f:<28} not fitted: {why}", priors::PATH_PREFIX);
                }
            }
            Ok(())
        }
        ModelCommand::Validate(args) => validate_cmd(args),
        ModelCommand::Check(args) => crate::model_check::run(args),
    }
}

impl FitOptions {
    fn priors(&self) -> anyhow::Result<Vec<priors::Prior>> {
        let mut out = Vec::new();
        if let Some(f) = &self.priors {
            out.extend(priors::read_priors_file(f).map_err(lab)?);
        }
        for spec in &self.fit {
            out.push(priors::parse_fit_arg(spec).map_err(lab)?);
        }
        priors::check_set(&out).map_err(lab)?;
        Ok(out)
    }

    fn base_overrides(&self) -> anyhow::Result<Vec<Override>> {
        beetle_and_set(self.beetle.as_deref(), &self.set)
    }

    fn settings(&self) -> Settings {
        let mut s = Settings::new(self.population, self.budget, self.seed);
        s.max_generations = self.generations;
        s.min_acceptance = self.min_acceptance;
        s
    }

    fn progress(&self) -> impl FnMut(Progress) + use<> {
        let quiet = self.quiet;
        let start = Instant::now();
        move |p: Progress| {
            if !quiet {
                eprintln!(
                    "generation {:>2}{}: ε {:<10.4} acceptance {:>5.1} %  ESS {:>6.1}  {} simulations  {:.0} s",
                    p.t,
                    if p.resumed { " (saved)" } else { "" },
                    p.epsilon,
                    100.0 * p.acceptance,
                    p.ess,
                    p.simulations,
                    start.elapsed().as_secs_f64()
                );
            }
        }
    }
}

fn load_preset(name: &str, overrides: &[Override]) -> anyhow::Result<Preset> {
    let root = preset::repo_root();
    let path = preset::find_preset(name, &root).map_err(lab)?;
    preset::load(&path, overrides, &root).map_err(lab)
}

fn fit_cmd(args: FitArgs) -> anyhow::Result<()> {
    let priors = args.opts.priors()?;
    let base = args.opts.base_overrides()?;
    let mut files = BTreeMap::new();
    for spec in &args.preset {
        let (id, file) = spec
            .split_once('=')
            .ok_or_else(|| usage(format!("--preset {spec}: expected ID=FILE")))?;
        files.insert(id.to_string(), file.to_string());
    }
    let data = brids_lab::model::check::read_all(&args.data).map_err(lab)?;
    let data = brids_lab::model::obs::only_experiments(data, &args.experiment).map_err(lab)?;
    let mut preset_of = |id: &str| -> Result<Preset, brids_lab::LabError> {
        let name = files.get(id).map_or(id, String::as_str);
        let root = preset::repo_root();
        let path = preset::find_preset(name, &root)?;
        preset::load(&path, &base, &root)
    };
    let plans = simulate::plan(&data, &mut preset_of).map_err(lab)?;
    let mode = args.cluster.mode()?;
    let f = fit::Fit::open(
        &data,
        plans,
        priors.clone(),
        &args.statistics,
        args.opts.settings(),
        &args.out,
    )
    .map_err(lab)?;
    let mut progress = args.opts.progress();
    let start = Instant::now();
    let result = match mode {
        Mode::Task { t, batch } => {
            let threads =
                crate::cluster::threads_of((args.opts.threads > 0).then_some(args.opts.threads));
            let ran = brids_lab::model::in_pool(threads, || f.simulate_batch(t, batch))
                .map_err(lab)?
                .map_err(lab)?;
            println!(
                "batch {batch} of generation {t}: {} ({:.0} s)",
                if ran {
                    "simulated"
                } else {
                    "saved already, nothing to do"
                },
                start.elapsed().as_secs_f64()
            );
            return Ok(());
        }
        Mode::Submit => match crate::model_slurm::submit(&f, &args.cluster, &mut progress)? {
            Some(result) => result,
            None => return Ok(()),
        },
        Mode::Here => {
            let run = || f.run(Batches::Here, &mut progress);
            match brids_lab::model::in_pool(args.opts.threads, run)
                .map_err(lab)?
                .map_err(lab)?
            {
                fit::FitStep::Finished(result) => result,
                fit::FitStep::Needs(n) => anyhow::bail!("a fit run here needs no batches: {n:?}"),
            }
        }
    };
    println!(
        "{} simulations, {} generations, stopped by {:?} ({:.0} s)",
        result.outcome.finished.simulations,
        result.outcome.generations.len(),
        result.outcome.finished.reason,
        start.elapsed().as_secs_f64()
    );
    print_params(&result.summary, &priors);
    println!("fit directory: {}", result.dir.display());
    Ok(())
}

fn print_params(summary: &serde_json::Value, priors: &[priors::Prior]) {
    println!(
        "{:<40} {:>10} {:>10} {:>10} {:>10} {:>10}  identified",
        "parameter", "best", "median", "q05", "q95", "ESS"
    );
    for p in priors {
        let s = &summary["params"][p.name()];
        let f = |k: &str| s[k].as_f64().unwrap_or(f64::NAN);
        println!(
            "{:<40} {:>10.4} {:>10.4} {:>10.4} {:>10.4} {:>10.1}  {}",
            p.name(),
            summary["highest_density"][p.name()]
                .as_f64()
                .unwrap_or(f64::NAN),
            f("median"),
            f("q05"),
            f("q95"),
            f("ess"),
            if summary["identified"][p.name()].as_bool() == Some(true) {
                "yes"
            } else {
                "no"
            }
        );
    }
}

fn truth_of(
    args: &ValidateArgs,
    priors: &[priors::Prior],
    preset: &Preset,
) -> anyhow::Result<Vec<f64>> {
    let mut given = BTreeMap::new();
    for spec in &args.truth {
        let (k, v) = spec
            .split_once('=')
            .ok_or_else(|| usage(format!("--truth {spec}: expected NAME=VALUE")))?;
        let v: f64 = v
            .trim()
            .parse()
            .map_err(|_| usage(format!("--truth {spec}: `{v}` is not a number")))?;
        if !priors.iter().any(|p| p.name() == k.trim()) {
            return Err(usage(format!(
                "--truth {spec}: {k} is not fitted (give it with --fit)"
            )));
        }
        given.insert(k.trim().to_string(), v);
    }
    priors
        .iter()
        .map(|p| match given.get(&p.name()) {
            Some(v) => Ok(*v),
            None => priors::value_of(&preset.sim.beetle, &p.field)
                .ok_or_else(|| anyhow::anyhow!("{}: no default value", p.name())),
        })
        .collect()
}

fn validate_cmd(args: ValidateArgs) -> anyhow::Result<()> {
    let priors = args.opts.priors()?;
    let preset = load_preset(&args.preset, &args.opts.base_overrides()?)?;
    let truth = truth_of(&args, &priors, &preset)?;
    let settings = args.opts.settings();
    let quiet = args.opts.quiet;
    let sim_for = |episodes: usize| simulate::BeetleSim {
        plans: vec![validate::synthetic_plan(&preset, episodes)],
        priors: priors.clone(),
        trajectories: false,
    };
    let mut report = serde_json::Map::new();
    brids_lab::model::in_pool(args.opts.threads, || -> anyhow::Result<()> {
        let start = Instant::now();
        let data_seed = brids_lab::seeds::mix(settings.seed ^ 0xda7a);
        let (rows, outcome) =
            validate::recovery(&sim_for(args.episodes), &truth, data_seed, &settings)
                .map_err(lab)?;
        println!(
            "recovery: preset {}, {} episodes, {} simulations, {} generations ({:.0} s)",
            preset.id(),
            args.episodes,
            outcome.finished.simulations,
            outcome.generations.len(),
            start.elapsed().as_secs_f64()
        );
        print_recovery(&rows);
        if let Some(dir) = &args.out {
            let g = outcome.last();
            let best = brids_lab::model::posterior::hpd_index(&priors, g);
            let svg = brids_lab::model::pairplot::pair_plot(&priors, g, best, Some(&truth));
            brids_lab::record::write_atomic(&dir.join("recovery.svg"), svg.as_bytes())
                .map_err(lab)?;
        }
        report.insert(
            "recovery".into(),
            serde_json::json!({
                "preset": preset.id(), "episodes": args.episodes, "rows": rows,
                "simulations": outcome.finished.simulations,
            }),
        );
        if args.shrinkage {
            let shrink = shrinkage(&sim_for, &truth, data_seed, &settings, &priors)?;
            report.insert("shrinkage".into(), shrink);
        }
        if args.sbc > 0 {
            let mut on_fit = |k: usize, n: usize| {
                if !quiet {
                    eprintln!(
                        "calibration: {k}/{n} fits ({:.0} s)",
                        start.elapsed().as_secs_f64()
                    );
                }
            };
            let cal = validate::calibration(
                &sim_for(args.episodes),
                args.sbc,
                settings.seed,
                &settings,
                &mut on_fit,
            )
            .map_err(lab)?;
            println!(
                "simulation-based calibration over {} data sets ({} episodes each):",
                args.sbc, args.episodes
            );
            println!(
                "{:<40} {:>8} {:>8}  rank histogram (10 bins)",
                "parameter", "cover50", "cover90"
            );
            for c in &cal {
                println!(
                    "{:<40} {:>7.0}% {:>7.0}%  {:?}",
                    c.name,
                    100.0 * c.coverage50,
                    100.0 * c.coverage90,
                    c.histogram
                );
            }
            report.insert("calibration".into(), serde_json::json!(cal));
        }
        Ok(())
    })
    .map_err(lab)??;
    if let Some(dir) = &args.out {
        let text = serde_json::to_string_pretty(&serde_json::Value::Object(report))?;
        brids_lab::record::write_atomic(
            &dir.join("validation.json"),
            format!("{text}\n").as_bytes(),
        )
        .map_err(lab)?;
        println!("wrote {}", dir.join("validation.json").display());
    }
    Ok(())
}

fn print_recovery(rows: &[validate::Recovered]) {
    println!(
        "{:<40} {:>10} {:>10} {:>10} {:>10} {:>9} {:>8} {:>11}  identified",
        "parameter", "truth", "median", "q05", "q95", "rel.error", "covered", "width/prior"
    );
    for r in rows {
        println!(
            "{:<40} {:>10.4} {:>10.4} {:>10.4} {:>10.4} {:>8.1}% {:>8} {:>10.0}%  {}",
            r.name,
            r.truth,
            r.median,
            r.q05,
            r.q95,
            100.0 * r.relative_error,
            if r.covered { "yes" } else { "no" },
            100.0 * r.width_ratio,
            if r.identified {
                "yes"
            } else {
                "not identifiable from these data"
            }
        );
    }
}

fn shrinkage(
    sim_for: &dyn Fn(usize) -> simulate::BeetleSim,
    truth: &[f64],
    data_seed: u64,
    settings: &Settings,
    priors: &[priors::Prior],
) -> anyhow::Result<serde_json::Value> {
    let (small, _) = validate::recovery(&sim_for(30), truth, data_seed, settings).map_err(lab)?;
    let (large, _) = validate::recovery(&sim_for(300), truth, data_seed, settings).map_err(lab)?;
    println!("shrinkage: 90 % interval width / prior width, 30 vs 300 episodes");
    let mut rows = Vec::new();
    for ((p, s), l) in priors.iter().zip(&small).zip(&large) {
        let narrower = 1.0 - l.width_ratio / s.width_ratio;
        println!(
            "{:<40} {:>6.0}% {:>6.0}%  {:.0} % narrower",
            p.name(),
            100.0 * s.width_ratio,
            100.0 * l.width_ratio,
            100.0 * narrower
        );
        rows.push(serde_json::json!({"name": p.name(), "width30": s.width_ratio, "width300": l.width_ratio, "narrower": narrower}));
    }
    Ok(serde_json::json!(rows))
}
