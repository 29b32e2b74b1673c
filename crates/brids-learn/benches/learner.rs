//! Criterion benchmarks of brids-learn (figures in docs/BENCHMARKS.md).
//!
//! - `learner_step`: one full iteration for two robots with the paper's parameters:
//!   select (ε-greedy with the 15 cm separation rule), fuzzy rewards for both robots,
//!   expertise bookkeeping and the Q update. Target ≤ 1 µs.
//! - `sharing_round`: one fuzzy-expertise sharing round (2 robots × 4 fields × 64 states
//!   × 24 actions, eight expertise-FIS evaluations) plus the α/ε decay of the episode end.
//!   Target ≤ 20 µs.
//! - `select_only`, `observe_only`, `simple_step`: the parts, for attribution.
//! - `bandit_learner_step` (and `_cpu`): the same iteration for the bandit of presets
//!   `B+` / `II+` (issue 14) through its `brids_env::Actor` interface: `act` (Thompson
//!   draws over the feasible actions of both robots with the 15 cm rule) and `observe`
//!   (progress, credit, mirrored update). Target: well under the simulator's iteration
//!   (about 187 000 instructions, docs/BENCHMARKS.md).
//! - `bandit_model_learner_step` (and `_cpu`): the same for B+model's response model
//!   (issue 14): a posterior draw of a displacement and its predicted progress per
//!   feasible point, and the mirrored displacement update.
//! - `learner_step_cpu`, `sharing_round_cpu`: the same two, timed with this thread's CPU
//!   clock instead of the wall clock. The sandbox has 2 cores shared by several builds, so
//!   wall-clock figures include time the thread spent waiting for a core; CPU time does not.

use brids_env::{Actor, BeetleObs, Observation, Snapshot, Status, Step};
use brids_fuzzy::FuzzySystem;
use brids_geom::{Pose, Vec2};
use brids_learn::{
    BanditConfig, BanditTeam, FisModels, HoldSignal, LearnerParams, RewardKind, StepReport, Team,
    ValueModel,
};
use criterion::{Criterion, black_box, criterion_group, criterion_main};
use std::path::PathBuf;
use std::time::Duration;

/// This thread's CPU time, ns.
fn thread_cpu_ns() -> u128 {
    let t = rustix::time::clock_gettime(rustix::time::ClockId::ThreadCPUTime);
    t.tv_sec as u128 * 1_000_000_000 + t.tv_nsec as u128
}

/// Runs `f` `iters` times and returns the thread CPU time it took.
fn cpu_timed(iters: u64, mut f: impl FnMut()) -> Duration {
    let t0 = thread_cpu_ns();
    for _ in 0..iters {
        f();
    }
    Duration::from_nanos((thread_cpu_ns() - t0) as u64)
}

fn fis(name: &str) -> FuzzySystem {
    let p = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../configs/fis")
        .join(name);
    FuzzySystem::from_fcl_file(&p).unwrap_or_else(|e| panic!("{e}"))
}

fn models() -> FisModels {
    FisModels::none()
        .with_reward(fis("reward.fcl"), "reward.fcl")
        .unwrap()
        .with_expertise(fis("expertise.fcl"), "expertise.fcl")
        .unwrap()
}

/// Sixteen situations (start, t_s, t_e) with varied headings, reactions and fields.
fn situations() -> Vec<(Snapshot, Snapshot, Snapshot)> {
    (0..16)
        .map(|i| {
            let f = i as f64;
            let h = f * 0.7;
            let beetle = Pose::new(30.0 + 3.0 * f, 20.0 + 2.0 * f, h);
            let view = |pose: Pose| BeetleObs {
                pose,
                field: i % 4,
                subgoal: Vec2::new(90.0, 72.0),
            };
            let robots = vec![Pose::new(10.0, 10.0, 0.0), Pose::new(80.0, 60.0, 1.0)];
            let start = Snapshot {
                time_s: 0.0,
                beetles: vec![view(beetle)],
                robots: robots.clone(),
            };
            let ts_robots = vec![
                Pose::new(
                    beetle.pos.x + 23.0 * h.cos(),
                    beetle.pos.y + 23.0 * h.sin(),
                    0.0,
                ),
                Pose::new(beetle.pos.x - 26.0, beetle.pos.y, 0.0),
            ];
            let ts = Snapshot {
                time_s: 0.0,
                beetles: vec![view(beetle)],
                robots: ts_robots.clone(),
            };
            let moved = Pose::new(
                beetle.pos.x + (f - 8.0) * 0.9 * h.cos(),
                beetle.pos.y + (f - 8.0) * 0.9 * h.sin(),
                h + 0.3,
            );
            let te = Snapshot {
                time_s: 0.0,
                beetles: vec![view(moved)],
                robots: ts_robots,
            };
            (start, ts, te)
        })
        .collect()
}

fn bench(c: &mut Criterion) {
    let models = models();
    let sits = situations();
    let masks = vec![vec![true; 24]; 2];

    let mut team = Team::new(LearnerParams::paper(), &models, 1).unwrap();
    let mut actions = vec![0usize; 2];
    let mut report = StepReport::default();
    let mut i = 0usize;
    c.bench_function("learner_step", |b| {
        b.iter(|| {
            let (start, ts, te) = &sits[i % sits.len()];
            i += 1;
            team.select_into(black_box(start), &masks, &mut actions)
                .unwrap();
            team.observe_into(ts, te, &actions, false, &mut report)
                .unwrap();
            black_box(report.rewards[1])
        })
    });

    c.bench_function("learner_step_cpu", |b| {
        b.iter_custom(|iters| {
            cpu_timed(iters, || {
                let (start, ts, te) = &sits[i % sits.len()];
                i += 1;
                team.select_into(black_box(start), &masks, &mut actions)
                    .unwrap();
                team.observe_into(ts, te, &actions, false, &mut report)
                    .unwrap();
                black_box(report.rewards[1]);
            })
        })
    });

    c.bench_function("select_only", |b| {
        b.iter(|| {
            let (start, _, _) = &sits[i % sits.len()];
            i += 1;
            team.select_into(black_box(start), &masks, &mut actions)
                .unwrap();
            black_box(actions[1])
        })
    });

    c.bench_function("observe_only", |b| {
        b.iter(|| {
            let (start, ts, te) = &sits[i % sits.len()];
            i += 1;
            let r = team
                .learn(black_box(start), ts, te, &[3, 17], false)
                .unwrap();
            black_box(r.rewards[1])
        })
    });

    let mut cfg = LearnerParams::paper().config().clone();
    cfg.reward.model = RewardKind::Simple;
    let mut simple = Team::new(cfg.validate("<bench>").unwrap(), &models, 1).unwrap();
    c.bench_function("simple_step", |b| {
        b.iter(|| {
            let (start, ts, te) = &sits[i % sits.len()];
            i += 1;
            simple
                .select_into(black_box(start), &masks, &mut actions)
                .unwrap();
            simple
                .observe_into(ts, te, &actions, false, &mut report)
                .unwrap();
            black_box(report.rewards[1])
        })
    });

    // Experience in every (robot, field), and non-trivial tables, before sharing.
    let mut sharer = Team::new(LearnerParams::paper(), &models, 2).unwrap();
    for _ in 0..20 {
        for (start, ts, te) in &sits {
            sharer.select_into(start, &masks, &mut actions).unwrap();
            sharer
                .observe_into(ts, te, &actions, false, &mut report)
                .unwrap();
        }
    }
    c.bench_function("sharing_round", |b| {
        b.iter(|| black_box(sharer.end_episode().unwrap().episode))
    });
    c.bench_function("sharing_round_cpu", |b| {
        b.iter_custom(|iters| {
            cpu_timed(iters, || {
                black_box(sharer.end_episode().unwrap().episode);
            })
        })
    });
}

/// The situations as the bandit sees them: an observation at the start, a step after.
fn bandit_situations() -> Vec<(Observation, Step)> {
    situations()
        .into_iter()
        .map(|(start, ts, te)| {
            let feasible = vec![vec![true; 24]; 2];
            let obs = Observation {
                now: start,
                feasible: feasible.clone(),
                iteration: 0,
            };
            let targets = ts.robots.iter().map(|p| p.pos).collect();
            let step = Step {
                t_s: ts,
                observation: Observation {
                    now: te,
                    feasible,
                    iteration: 1,
                },
                status: Status::Running,
                travel_s: 3.0,
                spray_s: 8.0,
                targets,
                clamped: vec![false; 2],
                arrived: vec![true; 2],
                shocks: 0,
            };
            (obs, step)
        })
        .collect()
}

fn bench_bandit(c: &mut Criterion) {
    bench_bandit_as(c, "bandit_learner_step", BanditConfig::default());
    // B+model's learner with both robots acting (its most expensive iteration).
    let model = BanditConfig {
        model: ValueModel::Response,
        noise_cm: 2.0,
        hold_signal: HoldSignal::Progress,
        act_margin_cm: 10.0,
        ..BanditConfig::default()
    };
    bench_bandit_as(c, "bandit_model_learner_step", model);
}

fn bench_bandit_as(c: &mut Criterion, name: &str, config: BanditConfig) {
    let sits = bandit_situations();
    let params = config.validate("<bench>").unwrap();
    let mut team = BanditTeam::new(&LearnerParams::paper(), params, 1);
    let mut actions = vec![0usize; 2];
    let mut i = 0usize;
    let mut step = |team: &mut BanditTeam, actions: &mut Vec<usize>| {
        let (obs, step) = &sits[i % sits.len()];
        i += 1;
        team.act(black_box(obs), actions).unwrap();
        team.observe(step, actions).unwrap();
        black_box(actions[1]);
    };
    c.bench_function(name, |b| b.iter(|| step(&mut team, &mut actions)));
    c.bench_function(&format!("{name}_cpu"), |b| {
        b.iter_custom(|iters| cpu_timed(iters, || step(&mut team, &mut actions)))
    });
}

criterion_group!(benches, bench, bench_bandit);
criterion_main!(benches);
