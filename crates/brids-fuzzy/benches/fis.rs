//! One evaluation of each shipped system (docs/PAPER.md §6 reward, §8 expertise), with
//! inputs cycling over a fixed pseudo-random set so that branch prediction cannot learn one
//! point.
//!
//! - `reward_fis`, `expertise_fis`: wall clock (the targets).
//! - `reward_fis_cpu`, `expertise_fis_cpu`: the same loops timed with this thread's CPU
//!   clock, which leaves out the time spent waiting for a core on a shared machine (not
//!   the sharing of caches).
//! - `reward_fis_sampled100`: for scale, the centroid sampled at 100 points as sampling
//!   engines do.
//! - `check_rules_100k`: parsing and validating an FCL file of 100 000 rules (what
//!   `brids fis check` does), so that the checks stay linear in the rule count.

use brids_fuzzy::{Evaluator, FuzzySystem};
use criterion::{Criterion, black_box, criterion_group, criterion_main};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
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

fn load(name: &str) -> FuzzySystem {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../configs/fis")
        .join(name);
    FuzzySystem::from_fcl_file(&path).expect("shipped FCL is valid")
}

fn bench(c: &mut Criterion) {
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let reward_points: Vec<[f64; 2]> = (0..1024)
        .map(|_| [rng.random_range(-10.0..10.0), rng.random_range(-10.0..10.0)])
        .collect();
    let expertise_points: Vec<[f64; 3]> = (0..1024)
        .map(|_| {
            [
                rng.random_range(-1.0..1.0),
                rng.random_range(0.0..1.0),
                rng.random_range(0.0..1.0),
            ]
        })
        .collect();

    let mut reward = Evaluator::new(load("reward.fcl"));
    let mut k = 0;
    c.bench_function("reward_fis", |b| {
        b.iter(|| {
            k = (k + 1) & 1023;
            let r = reward
                .evaluate(black_box(&reward_points[k]))
                .expect("valid input");
            black_box(r[0])
        })
    });
    c.bench_function("reward_fis_cpu", |b| {
        b.iter_custom(|iters| {
            cpu_timed(iters, || {
                k = (k + 1) & 1023;
                let r = reward
                    .evaluate(black_box(&reward_points[k]))
                    .expect("valid input");
                black_box(r[0]);
            })
        })
    });
    let mut expertise = Evaluator::new(load("expertise.fcl"));
    c.bench_function("expertise_fis", |b| {
        b.iter(|| {
            k = (k + 1) & 1023;
            let r = expertise
                .evaluate(black_box(&expertise_points[k]))
                .expect("valid input");
            black_box(r[0])
        })
    });
    c.bench_function("expertise_fis_cpu", |b| {
        b.iter_custom(|iters| {
            cpu_timed(iters, || {
                k = (k + 1) & 1023;
                let r = expertise
                    .evaluate(black_box(&expertise_points[k]))
                    .expect("valid input");
                black_box(r[0]);
            })
        })
    });
}

/// For scale, measured in the same run: the same evaluation, but defuzzified the way
/// sampling engines do it (fuzzylite's default: the aggregated set at 100 points of the
/// universe), from the engine's term activations. Not a target; a ratio.
fn sampled_centroid(eval: &mut Evaluator, x: &[f64], act: &mut Vec<f64>) -> f64 {
    eval.evaluate(x).expect("valid input");
    eval.term_activations(0, act);
    let out = &eval.system().outputs()[0];
    let (lo, hi) = (out.universe.min, out.universe.max);
    let n = 100;
    let dx = (hi - lo) / n as f64;
    let (mut area, mut moment) = (0.0, 0.0);
    for k in 0..n {
        let u = lo + (k as f64 + 0.5) * dx;
        let mut m: f64 = 0.0;
        for (t, &s) in out.terms.iter().zip(act.iter()) {
            if s > 0.0 {
                m = m.max(t.term.membership(u).min(s));
            }
        }
        area += m;
        moment += m * u;
    }
    moment / area
}

fn bench_sampled(c: &mut Criterion) {
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let points: Vec<[f64; 2]> = (0..1024)
        .map(|_| [rng.random_range(-10.0..10.0), rng.random_range(-10.0..10.0)])
        .collect();
    let mut reward = Evaluator::new(load("reward.fcl"));
    let mut act = Vec::with_capacity(8);
    // how far the sampled centroid is from the exact one on these points
    let (mut sum, mut max) = (0.0f64, 0.0f64);
    for p in &points {
        let exact = reward.evaluate(p).expect("valid input")[0]
            .value()
            .unwrap_or(0.0);
        let err = (sampled_centroid(&mut reward, p, &mut act) - exact).abs();
        sum += err;
        max = max.max(err);
    }
    eprintln!(
        "100-point sampled centroid vs exact on {} random (d, e): mean |error| {:.2e}, max {:.2e}",
        points.len(),
        sum / points.len() as f64,
        max
    );
    let mut k = 0;
    c.bench_function("reward_fis_sampled100", |b| {
        b.iter(|| {
            k = (k + 1) & 1023;
            black_box(sampled_centroid(
                &mut reward,
                black_box(&points[k]),
                &mut act,
            ))
        })
    });
}

/// An FCL text with `n` rules over two inputs of two terms each (every condition and
/// conclusion repeats; the rule names are distinct).
fn many_rules_fcl(n: usize) -> String {
    let mut s = String::from(
        "FUNCTION_BLOCK many
VAR_INPUT x : REAL; y : REAL; END_VAR
VAR_OUTPUT z : REAL; END_VAR
FUZZIFY x RANGE := (0 .. 1); TERM lo := ramp 1 0; TERM hi := ramp 0 1; END_FUZZIFY
FUZZIFY y RANGE := (0 .. 1); TERM lo := ramp 1 0; TERM hi := ramp 0 1; END_FUZZIFY
DEFUZZIFY z RANGE := (0 .. 10); TERM a := trian 0 2 4; TERM b := trian 6 8 10; END_DEFUZZIFY
RULEBLOCK r
",
    );
    let terms = ["lo", "hi"];
    let outs = ["a", "b"];
    for k in 0..n {
        s.push_str(&format!(
            "RULE {} : IF x IS {} AND y IS {} THEN z IS {};\n",
            k + 1,
            terms[k % 2],
            terms[(k / 2) % 2],
            outs[(k / 4) % 2]
        ));
    }
    s.push_str("END_RULEBLOCK\nEND_FUNCTION_BLOCK\n");
    s
}

fn bench_check(c: &mut Criterion) {
    let text = many_rules_fcl(100_000);
    let mut group = c.benchmark_group("check");
    group.sample_size(10);
    group.bench_function("check_rules_100k", |b| {
        b.iter(|| {
            let s = FuzzySystem::from_fcl_str(black_box(&text)).expect("valid FCL");
            black_box(s.rule_count())
        })
    });
    group.finish();
}

criterion_group!(benches, bench, bench_sampled, bench_check);
criterion_main!(benches);
