//! Where Experiment B's ceiling comes from (docs/LEARNER.md, "Why B stops short"): does
//! the paper's fuzzy reward rank action points the way progress and success do?
//!
//! Runs `N` episodes of uniformly random feasible action points (B's 24 actions, 1 or 2
//! robots, a fresh beetle per episode, arena_v1, default simulator), logs every
//! iteration's body-frame state (sub-goal bearing relative to the heading, 8 sectors),
//! robot 0's action, d (eq. 2), e₀ (eq. 3), ρ₀ = RewardFIS(d, e₀) and the episode's
//! outcome, and prints correlations and per-state action rankings.
//!
//!     cargo run --release -p brids-lab --example reward_analysis -- 3000 2
//!
//! With `interference` as the first argument it measures instead what a second robot
//! costs the scripted operator (docs/PAPER.md §13) on B's 24 actions: the operator alone,
//! with a second robot at random feasible points, and with a second robot 29 cm straight
//! behind the beetle (N episodes each, the same beetles and seeds):
//!
//!     cargo run --release -p brids-lab --example reward_analysis -- interference 2000
//!
//! `helper-table N`: the same with the second robot always at one body-frame action
//! point (each of the 24 in turn; when infeasible or too close to the operator's, a
//! random allowed one).

use brids_env::{Actor, Environment, Scripted, Step};
use brids_geom::ActionSet;
use brids_learn::{FuzzyReward, RewardModel, StateEncoding, goal_progress_cm, robot_approach_cm};
use brids_sim::{SimParams, SimWorld};

/// One logged iteration.
struct Row {
    state: usize,
    action: usize,
    d_cm: f64,
    rho: f64,
    success: bool,
}

fn arena_v1(root: &std::path::Path) -> brids_env::Arena {
    brids_env::Arena::from_toml_file(root.join("configs/arena_v1.toml")).expect("arena loads")
}

fn pearson(x: &[f64], y: &[f64]) -> f64 {
    let n = x.len() as f64;
    let (mx, my) = (x.iter().sum::<f64>() / n, y.iter().sum::<f64>() / n);
    let (mut sxy, mut sxx, mut syy) = (0.0, 0.0, 0.0);
    for (a, b) in x.iter().zip(y) {
        sxy += (a - mx) * (b - my);
        sxx += (a - mx) * (a - mx);
        syy += (b - my) * (b - my);
    }
    sxy / (sxx * syy).sqrt()
}

/// Ranks (0 = smallest), ties broken by index.
fn ranks(v: &[f64]) -> Vec<f64> {
    let mut idx: Vec<usize> = (0..v.len()).collect();
    idx.sort_by(|&a, &b| v[a].total_cmp(&v[b]));
    let mut r = vec![0.0; v.len()];
    for (rank, &i) in idx.iter().enumerate() {
        r[i] = rank as f64;
    }
    r
}

/// The operator's action (docs/PAPER.md §13, without its reading noise) in relative state s
/// over B's 24 actions: straight ahead at 26 cm when the sub-goal is ahead, else 45° toward
/// it.
fn operator_action(s: usize) -> usize {
    let dir = match s {
        0 => 0,
        1..=4 => 1,
        _ => 7,
    };
    dir * 3 + 1
}

fn run(episodes: u64, robots: usize) -> Vec<Row> {
    let root = brids_lab::preset::repo_root();
    let arena = arena_v1(&root);
    let actions = ActionSet::paper24();
    let world =
        SimWorld::new(arena, SimParams::default(), robots, actions.clone()).expect("world builds");
    let mut fis =
        FuzzyReward::from_file(&root.join("configs/fis/reward.fcl")).expect("reward FIS loads");
    let mut actor = Scripted::random(actions, 15.0);
    let mut rows = Vec::new();
    let mut acts = vec![0; robots];
    for seed in 0..episodes {
        let mut env = world.replication(seed ^ 0xbee7, 1).expect("replication");
        let mut obs = env.reset(seed, 0).expect("reset");
        actor.start_episode(seed).expect("start");
        let first = rows.len();
        loop {
            actor.act(&obs, &mut acts).expect("act");
            let b = obs.now.beetles[0];
            let state = StateEncoding::Relative.encode(&b.pose, b.subgoal);
            let step: Step = env.step(&acts).expect("step");
            let (ts, te) = (&step.t_s, step.t_e());
            let d = goal_progress_cm(ts.beetles[0].pose.pos, te.beetles[0].pose.pos, b.subgoal);
            let e = robot_approach_cm(
                ts.beetles[0].pose.pos,
                ts.robots[0].pos,
                te.beetles[0].pose.pos,
                te.robots[0].pos,
            );
            let rho = fis.reward(d, e).expect("reward").reward;
            rows.push(Row {
                state,
                action: acts[0],
                d_cm: d,
                rho,
                success: false,
            });
            let end = step.status.end_reason();
            obs = step.observation;
            if let Some(r) = end {
                for row in &mut rows[first..] {
                    row.success = r.is_success();
                }
                break;
            }
        }
    }
    rows
}

/// Robot 0 is the operator; robot 1 (if any) random or, with `behind`, 29 cm straight
/// behind the beetle (action 14 of B's 24: direction 4, distance index 2).
struct OperatorPlus {
    inner: Scripted,
    helper: Helper,
    shocks: u32,
}

/// Where the operator's second robot goes.
#[derive(Clone, Copy)]
enum Helper {
    /// Random feasible points.
    Random,
    /// 29 cm straight behind the beetle.
    Behind,
    /// The allowed point nearest to where it stands (least travel).
    Nearest,
    /// Always action a (when feasible and separated).
    Fixed(usize),
}

impl Actor for OperatorPlus {
    type Error = <Scripted as Actor>::Error;
    fn start_episode(&mut self, seed: u64) -> Result<(), Self::Error> {
        self.inner.start_episode(seed)
    }
    fn act(&mut self, obs: &brids_env::Observation, out: &mut [usize]) -> Result<(), Self::Error> {
        self.inner.act(obs, out)?;
        if out.len() < 2 {
            return Ok(());
        }
        let b = obs.now.beetles[0].pose;
        let set = ActionSet::paper24();
        let sep = brids_env::Separation::new(&set, 15.0);
        match self.helper {
            Helper::Random => {}
            Helper::Behind | Helper::Fixed(_) => {
                let a = match self.helper {
                    Helper::Fixed(a) => a,
                    _ => 14,
                };
                if obs.feasible[1][a] && !sep.too_close(out[0], a) {
                    out[1] = a;
                }
            }
            Helper::Nearest => {
                let here = obs.now.robots[1].pos;
                let best = (0..24)
                    .filter(|&a| obs.feasible[1][a] && !sep.too_close(out[0], a))
                    .min_by(|&x, &y| {
                        let dx = (set.point(&b, x) - here).norm_sq();
                        let dy = (set.point(&b, y) - here).norm_sq();
                        dx.total_cmp(&dy)
                    });
                if let Some(a) = best {
                    out[1] = a;
                }
            }
        }
        Ok(())
    }
    fn observe(&mut self, step: &Step, actions: &[usize]) -> Result<(), Self::Error> {
        self.shocks += step.shocks;
        self.inner.observe(step, actions)
    }
    fn end_episode(&mut self) -> Result<brids_env::ActorEpisode, Self::Error> {
        self.inner.end_episode()
    }
}

fn interference(episodes: u64, table: bool) {
    let root = brids_lab::preset::repo_root();
    let arena = arena_v1(&root);
    let actions = ActionSet::paper24();
    println!(
        "| team ({episodes} episodes, same beetles) | success | restricted zone | shocks / episode |"
    );
    println!("|---|---|---|---|");
    let mut teams = vec![
        ("operator alone".to_string(), 1, Helper::Random),
        ("operator + random robot".to_string(), 2, Helper::Random),
        (
            "operator + robot behind at 29 cm".to_string(),
            2,
            Helper::Behind,
        ),
        (
            "operator + robot at the allowed point nearest to it".to_string(),
            2,
            Helper::Nearest,
        ),
    ];
    if table {
        teams = (0..24)
            .map(|a| {
                let label = format!(
                    "operator + robot at {}°/{} cm",
                    45 * (a / 3),
                    [23, 26, 29][a % 3]
                );
                (label, 2, Helper::Fixed(a))
            })
            .collect();
    }
    for (label, robots, helper) in teams {
        let world = SimWorld::new(arena.clone(), SimParams::default(), robots, actions.clone())
            .expect("world builds");
        let mut actor = OperatorPlus {
            inner: Scripted::operator(brids_env::OperatorPolicy::default(), actions.clone(), 15.0),
            helper,
            shocks: 0,
        };
        let (mut ok, mut rz) = (0, 0);
        let mut acts = vec![0; robots];
        for seed in 0..episodes {
            let mut env = world.replication(seed ^ 0xbee7, 1).expect("replication");
            let out =
                brids_lab::episode_loop::run_episode(&mut env, &mut actor, 0, seed, &mut acts)
                    .expect("episode");
            ok += u32::from(out.reason.is_success());
            rz += u32::from(out.reason == brids_env::EndReason::RestrictedZone);
        }
        let pct = |n: u32| 100.0 * f64::from(n) / episodes as f64;
        println!(
            "| {label} | {:.1} % | {:.1} % | {:.2} |",
            pct(ok),
            pct(rz),
            f64::from(actor.shocks) / episodes as f64
        );
    }
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let mode = args.get(1).map(String::as_str);
    if mode == Some("interference") || mode == Some("helper-table") {
        let n = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(2000);
        interference(n, mode == Some("helper-table"));
        return;
    }
    let episodes: u64 = args.get(1).and_then(|s| s.parse().ok()).unwrap_or(3000);
    let robots: usize = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(2);
    let rows = run(episodes, robots);
    let rho: Vec<f64> = rows.iter().map(|r| r.rho).collect();
    let d: Vec<f64> = rows.iter().map(|r| r.d_cm).collect();
    let succ: Vec<f64> = rows
        .iter()
        .map(|r| f64::from(u8::from(r.success)))
        .collect();
    println!(
        "{episodes} random episodes, {robots} robot(s), {} iterations",
        rows.len()
    );
    println!("corr(rho0, d)       = {:+.3}", pearson(&rho, &d));
    println!("corr(rho0, success) = {:+.3}", pearson(&rho, &succ));
    println!("corr(d, success)    = {:+.3}", pearson(&d, &succ));
    println!();
    println!(
        "| state (goal bearing) | n | best by mean rho | best by mean d | best by success | Spearman(rho, d) | Spearman(rho, success) | operator's rank by rho / d / success (of 24) |"
    );
    println!("|---|---|---|---|---|---|---|---|");
    let (mut sum_rd, mut sum_rs) = (0.0, 0.0);
    for s in 0..8 {
        let mut stats = [[0.0f64; 4]; 24]; // n, Σρ, Σd, Σsuccess
        for r in rows.iter().filter(|r| r.state == s) {
            let c = &mut stats[r.action];
            c[0] += 1.0;
            c[1] += r.rho;
            c[2] += r.d_cm;
            c[3] += f64::from(u8::from(r.success));
        }
        let mean = |j: usize| -> Vec<f64> {
            stats
                .iter()
                .map(|c| {
                    if c[0] > 0.0 {
                        c[j] / c[0]
                    } else {
                        f64::NEG_INFINITY
                    }
                })
                .collect()
        };
        let (mr, md, ms) = (mean(1), mean(2), mean(3));
        let best = |v: &[f64]| (0..24).max_by(|&a, &b| v[a].total_cmp(&v[b])).unwrap_or(0);
        let (rr, rd, rs) = (ranks(&mr), ranks(&md), ranks(&ms));
        let (srd, srs) = (pearson(&rr, &rd), pearson(&rr, &rs));
        sum_rd += srd;
        sum_rs += srs;
        let op = operator_action(s);
        let n: f64 = stats.iter().map(|c| c[0]).sum();
        let name = |a: usize| format!("{}°/{}cm", 45 * (a / 3), [23, 26, 29][a % 3]);
        println!(
            "| {} ({}°) | {} | {} | {} | {} | {:+.2} | {:+.2} | {} / {} / {} |",
            s,
            45 * s,
            n,
            name(best(&mr)),
            name(best(&md)),
            name(best(&ms)),
            srd,
            srs,
            24 - rr[op] as usize,
            24 - rd[op] as usize,
            24 - rs[op] as usize
        );
    }
    println!(
        "mean Spearman(rho, d) = {:+.2}, mean Spearman(rho, success) = {:+.2}",
        sum_rd / 8.0,
        sum_rs / 8.0
    );
}
