//! The two systems of the method, against values computed by hand.
//!
//! Reward output terms (docs/PAPER.md §6): E trian(-1,-1,-0.5), D trian(-1,-0.5,0),
//! C trian(-0.5,0,0.5), B trian(0,0.5,1), A trian(0.5,1,1). Expertise output terms
//! (docs/PAPER.md §8): E trian(0,0,0.25), D trian(0,0.25,0.5), C trian(0.25,0.5,0.75),
//! B trian(0.5,0.75,1), A trian(0.75,1,1). The centroid of a triangle (a, b, c) is
//! (a + b + c) / 3.

use brids_fuzzy::{Defuzzified, Evaluator, FuzzySystem};
use std::path::Path;

fn load(name: &str) -> Evaluator {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../configs/fis")
        .join(name);
    Evaluator::new(FuzzySystem::from_fcl_file(&path).expect("shipped file is valid"))
}

fn value(e: &mut Evaluator, x: &[f64]) -> f64 {
    match e.evaluate(x).expect("valid input")[0] {
        Defuzzified::Value(v) => v,
        other => panic!("expected a fired value at {x:?}, got {other:?}"),
    }
}

fn close(got: f64, want: f64) {
    assert!((got - want).abs() < 1e-12, "got {got}, want {want}");
}

#[test]
fn reward_has_25_rules_and_the_spec_variables() {
    let e = load("reward.fcl");
    let s = e.system();
    assert_eq!(s.rule_count(), 25);
    assert_eq!(s.input_index("d"), Some(0));
    assert_eq!(s.input_index("e"), Some(1));
    assert_eq!(s.output_index("reward"), Some(0));
    assert_eq!(
        (s.inputs()[0].universe.min, s.inputs()[0].universe.max),
        (-10.0, 10.0)
    );
    assert!(s.output_is_exact(0));
}

#[test]
fn reward_single_rule_points() {
    let mut e = load("reward.fcl");
    // d = 0, e = 0: NM(d) = NM(e) = 1, every other term 0 → only rule NM,NM → C at 1.
    // Centroid of C = (-0.5 + 0 + 0.5) / 3 = 0.
    close(value(&mut e, &[0.0, 0.0]), 0.0);
    // d = 6, e = 6: VG = 1 for both → A: (0.5 + 1 + 1) / 3 = 5/6.
    close(value(&mut e, &[6.0, 6.0]), 5.0 / 6.0);
    // d = -10, e = 10: VB(d) = 1, VG(e) = 1 → row VB, column VG → E: (-1 - 1 - 0.5) / 3.
    close(value(&mut e, &[-10.0, 10.0]), -5.0 / 6.0);
    // Inputs outside [-10, 10] are clamped: (20, -20) → (10, -10) → VG,VB → E = -5/6.
    close(value(&mut e, &[20.0, -20.0]), -5.0 / 6.0);
}

#[test]
fn reward_two_clipped_sets() {
    let mut e = load("reward.fcl");
    // d = 1.5: NM = (3 - 1.5)/3 = 0.5, GD = 1.5/3 = 0.5.
    // e = 4.5: GD = (6 - 4.5)/3 = 0.5, VG = (4.5 - 3)/3 = 0.5.
    // Rules: NM,GD→C 0.5; NM,VG→C 0.5; GD,GD→C 0.5 (F07 = C); GD,VG→B 0.5.
    // C clipped at 0.5 = trap(-0.5,-0.25,0.25,0.5); B clipped = trap(0,0.25,0.75,1);
    // their max is trap(-0.5,-0.25,0.75,1) at height 0.5, symmetric about 0.25.
    close(value(&mut e, &[1.5, 4.5]), 0.25);
    // d = 7.5: VG = 1. e = 1.5: NM = 0.5, GD = 0.5. Rules VG,NM→C 0.5 and VG,GD→B 0.5:
    // the same set as above → 0.25.
    close(value(&mut e, &[7.5, 1.5]), 0.25);
    // d = 1.5: NM 0.5, GD 0.5. e = -1.5: NM = (-1.5 + 3)/3 = 0.5, BD = 1.5/3 = 0.5.
    // NM,NM→C; NM,BD→C; GD,NM→C; GD,BD→D, all 0.5. D clipped = trap(-1,-0.75,-0.25,0),
    // C clipped = trap(-0.5,-0.25,0.25,0.5): max = trap(-1,-0.75,0.25,0.5) at 0.5,
    // symmetric about -0.25.
    close(value(&mut e, &[1.5, -1.5]), -0.25);
}

#[test]
fn reward_unequal_strengths_with_crossings() {
    let mut e = load("reward.fcl");
    // d = 4: GD = (6-4)/3 = 2/3, VG = (4-3)/3 = 1/3. e = -2: BD = 2/3, NM = 1/3.
    // GD,BD→D 2/3; GD,NM→C 1/3; VG,BD→D 1/3; VG,NM→C 1/3 ⇒ D at 2/3, C at 1/3.
    // Aggregate (max of clipped D and C), piece by piece:
    //   [-1, -2/3]   D rising 2(u+1), 0 → 2/3:   area 1/9,  moment 1/9·(-7/9) = -7/81
    //   [-2/3, -1/3] flat 2/3:                    area 2/9,  moment 2/9·(-1/2) = -1/9
    //   [-1/3, -1/6] D falling -2u, 2/3 → 1/3 (meets C's clip level at -1/6):
    //                area 1/12, moment (1/6)((-1/3)(5/3) + (-1/6)(4/3))/6 = -7/324
    //   [-1/6, 1/3]  flat 1/3 (C clipped):        area 1/6,  moment 1/6·(1/12) = 1/72
    //   [1/3, 1/2]   C falling, 1/3 → 0:          area 1/36, moment 1/36·(7/18) = 7/648
    // area = 22/36 = 11/18; moment = (-56 - 72 - 14 + 9 + 7)/648 = -7/36;
    // centroid = (-7/36)/(11/18) = -7/22.
    close(value(&mut e, &[4.0, -2.0]), -7.0 / 22.0);
    // Mirror image: d = 4 and e = 2 → GD,GD→C (F07) and GD,VG... e = 2: NM = 1/3,
    // GD = 2/3. GD,GD→C 2/3; GD,NM→C 1/3; VG,GD→B 1/3; VG,NM→C 1/3 ⇒ C 2/3, B 1/3.
    // Mirror of the case above shifted: C clipped at 2/3 = trap(-0.5,-1/6,1/6,0.5);
    // B clipped at 1/3 = trap(0,1/6,5/6,1). Pieces:
    //   [-0.5,-1/6] rising 0→2/3: area 1/9, centroid (-0.5 + 2(-1/6))/3 = -5/18
    //   [-1/6, 1/6] flat 2/3:     area 2/9, centroid 0
    //   [1/6, 1/3]  C falling 2/3→1/3: area 1/12, moment (1/6)((1/6)(5/3)+(1/3)(4/3))/6 = 13/648
    //   [1/3, 5/6]  flat 1/3:     area 1/6, centroid 7/12
    //   [5/6, 1]    B falling 1/3→0: area 1/36, centroid (2(5/6) + 1)/3 = 8/9
    // moment = -5/162 + 0 + 13/648 + 7/72 + 8/324 = (-20 + 13 + 63 + 16)/648 = 72/648 = 1/9
    // centroid = (1/9)/(11/18) = 2/11.
    close(value(&mut e, &[4.0, 2.0]), 2.0 / 11.0);
}

#[test]
fn expertise_hand_computed() {
    let mut e = load("expertise.fcl");
    assert_eq!(e.system().rule_count(), 27);
    // Input order: avg, pst, cnt.
    // (1, 1, 1): every input GD = 1 → rule G,G,G → A: (0.75 + 1 + 1)/3 = 11/12.
    close(value(&mut e, &[1.0, 1.0, 1.0]), 11.0 / 12.0);
    // (-1, 0, 0): every input BD = 1 → B,B,B → E: (0 + 0 + 0.25)/3 = 1/12.
    close(value(&mut e, &[-1.0, 0.0, 0.0]), 1.0 / 12.0);
    // (0, 0.3, 0.4): NM = 1 for each (peaks at 0, 0.3, 0.4), the rest 0 → N,N,N → C = 0.5.
    close(value(&mut e, &[0.0, 0.3, 0.4]), 0.5);
    // (-1, 1, 1): avg BD = 1, cnt GD = 1, pst GD = 1 → F19 (B,G,G) → C = 0.5 as printed
    // (the "grades" reading would give B).
    close(value(&mut e, &[-1.0, 1.0, 1.0]), 0.5);
    // (0.2, 0.4, 0.5): avg NM = (0.4-0.2)/0.4 = 0.5, GD = 0.2/0.4 = 0.5;
    // pst NM = (0.5-0.4)/0.2 = 0.5, GD = (0.4-0.3)/0.2 = 0.5;
    // cnt NM = (0.6-0.5)/0.2 = 0.5, GD = (0.5-0.4)/0.2 = 0.5.
    // Fired (avg,cnt,pst): GGG A, GGN A, GNG A, GNN B, NGG A, NGN B, NNG B, NNN C, all 0.5.
    // max of A, B, C clipped at 0.5: rising 0→0.5 on [0.25, 0.375], then flat to 1.
    // area = 0.125·0.5/2 + 0.625·0.5 = 11/32;
    // moment = (1/32)·(0.25 + 2·0.375)/3 + (5/16)·(0.375 + 1)/2 = 1/96 + 55/256 = 173/768;
    // centroid = (173/768)/(11/32) = 173/264.
    close(value(&mut e, &[0.2, 0.4, 0.5]), 173.0 / 264.0);
}

#[test]
fn expertise_follows_table_4_at_the_corners() {
    // At the 27 corner points (each input at the peak of one set) exactly one rule fires
    // with strength 1, so the score is the centroid of Table 4's grade.
    let mut e = load("expertise.fcl");
    let grade = |g: char| match g {
        'A' => (0.75 + 1.0 + 1.0) / 3.0,
        'B' => 0.75,
        'C' => 0.5,
        'D' => 0.25,
        _ => 0.25 / 3.0,
    };
    // peaks: avg B/N/G at -1/0/1; pst B/N/G at 0/0.3/1; cnt B/N/G at 0/0.4/1
    let avg = [('G', 1.0), ('N', 0.0), ('B', -1.0)];
    let cnt = [('G', 1.0), ('N', 0.4), ('B', 0.0)];
    let pst = [('G', 1.0), ('N', 0.3), ('B', 0.0)];
    let table = [
        "AAB", "ABC", "BCD", "ABC", "BCD", "CDE", "CCD", "CDE", "DEE",
    ];
    for (ai, (_, a)) in avg.iter().enumerate() {
        for (ci, (_, c)) in cnt.iter().enumerate() {
            let row: Vec<char> = table[ai * 3 + ci].chars().collect();
            for (pi, (_, p)) in pst.iter().enumerate() {
                close(value(&mut e, &[*a, *p, *c]), grade(row[pi]));
            }
        }
    }
}

#[test]
fn reward_follows_table_3_at_the_peaks() {
    let mut e = load("reward.fcl");
    let peaks = [('G', 8.0), ('g', 3.0), ('N', 0.0), ('b', -3.0), ('B', -8.0)]; // VG GD NM BD VB
    let table = ["ABCDE", "BCCDE", "CCCCC", "EDCCC", "EDCCC"];
    let grade = |g: char| match g {
        'A' => 5.0 / 6.0,
        'B' => 0.5,
        'C' => 0.0,
        'D' => -0.5,
        _ => -5.0 / 6.0,
    };
    for (di, (_, d)) in peaks.iter().enumerate() {
        let row: Vec<char> = table[di].chars().collect();
        for (ei, (_, x)) in peaks.iter().enumerate() {
            close(value(&mut e, &[*d, *x]), grade(row[ei]));
        }
    }
}
