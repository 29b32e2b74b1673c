//! `trig`: brids-geom's own sine/cosine and arc tangent against the platform's libm
//! (`f64::sin_cos`, `f64::atan2`), each over the same 1 024 fixed angles or points per
//! iteration (headings over (−π, π], points over a 240 cm square), so the figures are per
//! 1 024 calls.

use brids_geom::trig;
use criterion::{Criterion, criterion_group, criterion_main};
use std::hint::black_box;

fn inputs() -> (Vec<f64>, Vec<(f64, f64)>) {
    // A fixed low-discrepancy sequence: no random generator needed for fixed inputs.
    let angles = (0..1024)
        .map(|i| ((i as f64 * 0.618_033_988_749_895).fract() - 0.5) * std::f64::consts::TAU)
        .collect();
    let points = (0..1024)
        .map(|i| {
            let a = (i as f64 * 0.754_877_666).fract() - 0.5;
            let b = (i as f64 * 0.569_840_291).fract() - 0.5;
            (240.0 * a, 240.0 * b)
        })
        .collect();
    (angles, points)
}

fn bench(c: &mut Criterion) {
    let (angles, points) = inputs();
    c.bench_function("sin_cos_brids", |b| {
        b.iter(|| {
            let mut acc = 0.0;
            for &x in &angles {
                let (s, co) = trig::sin_cos(black_box(x));
                acc += s + co;
            }
            acc
        })
    });
    c.bench_function("sin_cos_libm", |b| {
        b.iter(|| {
            let mut acc = 0.0;
            for &x in &angles {
                let (s, co) = black_box(x).sin_cos();
                acc += s + co;
            }
            acc
        })
    });
    c.bench_function("atan2_brids", |b| {
        b.iter(|| {
            let mut acc = 0.0;
            for &(y, x) in &points {
                acc += trig::atan2(black_box(y), x);
            }
            acc
        })
    });
    c.bench_function("atan2_libm", |b| {
        b.iter(|| {
            let mut acc = 0.0;
            for &(y, x) in &points {
                acc += black_box(y).atan2(x);
            }
            acc
        })
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
