//! Pinned digests of evaluation results, bit for bit: the shipped systems over a grid
//! and random systems of every output kind under every defuzzifier. A change to the
//! engine that moves any result by one bit (a reordered sum, a scaling that is not
//! exact) fails here. The constants were minted on the engine before the centroid was
//! scaled for huge universes (commit 282fd51); if a change is meant to move results,
//! re-mint them by running this test and copying the printed digest, and say why in
//! the commit. History: the smooth digest was re-minted when panels began to read a
//! knot as the limit from their own side (a step at a knot had hidden a dip from the
//! error estimate; `exactness.rs`); the other three are unchanged since 282fd51.

mod common;

use brids_fuzzy::{Defuzzified, Evaluator, FuzzySystem};
use common::*;
use std::path::Path;

/// FNV-1a over the results' bit patterns (and which variant each is).
#[derive(Debug)]
struct Digest(u64);

impl Digest {
    fn new() -> Self {
        Digest(0xcbf2_9ce4_8422_2325)
    }
    fn word(&mut self, w: u64) {
        for b in w.to_le_bytes() {
            self.0 ^= u64::from(b);
            self.0 = self.0.wrapping_mul(0x0100_0000_01b3);
        }
    }
    fn result(&mut self, r: Defuzzified) {
        match r {
            Defuzzified::Value(v) => {
                self.word(1);
                self.word(v.to_bits());
            }
            Defuzzified::Default(v) => {
                self.word(2);
                self.word(v.to_bits());
            }
            Defuzzified::NoRuleFired => self.word(3),
        }
    }
}

fn shipped(name: &str) -> FuzzySystem {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../configs/fis")
        .join(name);
    FuzzySystem::from_fcl_file(&path).expect("shipped file is valid")
}

/// Every grid point of `n` steps per input (universe ends included).
fn grid_digest(system: FuzzySystem, n: usize) -> u64 {
    let ins: Vec<_> = system.inputs().iter().map(|v| v.universe).collect();
    let mut eval = Evaluator::new(system);
    let mut d = Digest::new();
    let points = (n + 1).pow(ins.len() as u32);
    let mut x = vec![0.0; ins.len()];
    for mut k in 0..points {
        for (xi, u) in x.iter_mut().zip(&ins) {
            *xi = u.min + u.width() * (k % (n + 1)) as f64 / n as f64;
            k /= n + 1;
        }
        for &r in eval.evaluate(&x).expect("valid input") {
            d.result(r);
        }
    }
    d.0
}

#[test]
fn shipped_systems_give_the_pinned_bits() {
    let reward = grid_digest(shipped("reward.fcl"), 200);
    let expertise = grid_digest(shipped("expertise.fcl"), 40);
    println!("reward {reward:#018x}, expertise {expertise:#018x}");
    assert_eq!(reward, 0x81d5_0ba9_d154_36db, "reward.fcl results moved");
    assert_eq!(
        expertise, 0xcaf1_8cc8_769a_8071,
        "expertise.fcl results moved"
    );
}

#[test]
fn random_systems_give_the_pinned_bits() {
    let digest = |kind: OutputKind| {
        let mut d = Digest::new();
        for seed in 0..40 {
            let system = random_system(seed, kind);
            for m in DEFUZZIFIERS {
                let mut eval = Evaluator::new(with_method(&system, m));
                for input_seed in 0..8 {
                    let x = random_inputs(&system, 1000 * seed + input_seed);
                    for &r in eval.evaluate(&x).expect("valid input") {
                        d.result(r);
                    }
                }
            }
        }
        d.0
    };
    let linear = digest(OutputKind::PiecewiseLinear);
    let smooth = digest(OutputKind::Smooth);
    let singletons = digest(OutputKind::Singletons);
    println!("linear {linear:#018x}, smooth {smooth:#018x}, singletons {singletons:#018x}");
    assert_eq!(
        linear, 0x6b77_0a66_f73c_cb4c,
        "piecewise-linear outputs moved"
    );
    assert_eq!(smooth, 0xad68_5220_c24a_50f1, "smooth outputs moved");
    assert_eq!(singletons, 0xe6d2_d628_1648_9224, "singleton outputs moved");
}
