//! The reward and expertise FIS of configs/fis, through the learner's wrappers.

mod common;

use brids_env::{BeetleObs, Snapshot};
use brids_fuzzy::FuzzySystem;
use brids_geom::{Pose, Vec2};
use brids_learn::{
    ExpertiseFis, ExpertiseRecord, FisModels, FuzzyExpertise, FuzzyReward, LearnError,
    LearnerParams, RewardModel, SharingKind, Team,
};
use proptest::prelude::*;
use std::path::PathBuf;

fn fis_path(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../configs/fis")
        .join(name)
}

fn reward() -> FuzzyReward {
    FuzzyReward::from_file(&fis_path("reward.fcl")).unwrap()
}

fn expertise() -> ExpertiseFis {
    ExpertiseFis::from_file(&fis_path("expertise.fcl")).unwrap()
}

fn models() -> FisModels {
    FisModels::none()
        .with_reward(
            FuzzySystem::from_fcl_file(&fis_path("reward.fcl")).unwrap(),
            "reward.fcl",
        )
        .unwrap()
        .with_expertise(
            FuzzySystem::from_fcl_file(&fis_path("expertise.fcl")).unwrap(),
            "expertise.fcl",
        )
        .unwrap()
}

#[test]
fn rewards_for_constructed_reactions() {
    let mut r = reward();
    // Followed and moved to the goal: d = e = 8 cm, both VG with degree 1 and every other
    // set 0, so only rule (VG, VG) → A fires, at strength 1: the centroid of the triangle
    // (0.5, 1, 1) is (0.5 + 1 + 1) / 3 = 0.8333…
    let a = r.reward(8.0, 8.0).unwrap();
    assert!(a.fired);
    assert!((a.reward - 2.5 / 3.0).abs() < 1e-9, "{a:?}");
    // Moved to the goal without following (e = −8: VB) → E, centroid (−1 − 1 − 0.5)/3.
    let e = r.reward(8.0, -8.0).unwrap();
    assert!((e.reward + 2.5 / 3.0).abs() < 1e-9, "{e:?}");
    // Followed the robot the wrong way: d VB, e VG → E.
    let w = r.reward(-8.0, 8.0).unwrap();
    assert!((w.reward + 2.5 / 3.0).abs() < 1e-9, "{w:?}");
    // Nothing happened: NM, NM → C, centroid 0.
    let n = r.reward(0.0, 0.0).unwrap();
    assert!(n.reward.abs() < 1e-12 && n.fired);
    // Beyond the universe the inputs clamp: d = e = 50 behaves like 10.
    let far = r.reward(50.0, 50.0).unwrap();
    assert!((far.reward - 2.5 / 3.0).abs() < 1e-9);
    // Good progress while the beetle followed a bit less (e = 4.5: GD 0.5, VG 0.5):
    // rules A (0.5) and B (0.5) only: positive, below A's centroid.
    let g = r.reward(8.0, 4.5).unwrap();
    assert!(g.reward > 0.4 && g.reward < 2.5 / 3.0, "{g:?}");
}

#[test]
fn team_rewards_the_robot_the_beetle_followed() {
    // Robot 0 stands 23 cm ahead of the beetle, on the way to the goal; robot 1 26 cm
    // behind. The beetle walks 8 cm straight toward robot 0 and the goal: for robot 0
    // d = 8, e = 8 → ≈ +0.83; for robot 1 e = 26 − 34 = −8 → E ≈ −0.83.
    let mut team = Team::new(LearnerParams::paper(), &models(), 1).unwrap();
    let goal = Vec2::new(100.0, 40.0);
    let view = |x: f64| BeetleObs {
        pose: Pose::new(x, 40.0, 0.0),
        field: 0,
        subgoal: goal,
    };
    let robots = vec![Pose::new(73.0, 40.0, 0.0), Pose::new(24.0, 40.0, 0.0)];
    let ts = Snapshot {
        time_s: 0.0,
        beetles: vec![view(50.0)],
        robots: robots.clone(),
    };
    let te = Snapshot {
        time_s: 0.0,
        beetles: vec![view(58.0)],
        robots,
    };
    let r = team.learn(&ts, &ts, &te, &[0, 13], false).unwrap();
    assert!((r.rewards[0] - 2.5 / 3.0).abs() < 1e-9, "{r:?}");
    assert!((r.rewards[1] + 2.5 / 3.0).abs() < 1e-9, "{r:?}");
    assert_eq!(r.fired, vec![true, true]);
}

/// Centroid of μ on [0, 1] by the midpoint rule (2·10⁵ panels): an independent check of
/// the engine's exact centroid.
fn centroid(mu: impl Fn(f64) -> f64) -> f64 {
    let n = 200_000;
    let h = 1.0 / n as f64;
    let (mut num, mut den) = (0.0, 0.0);
    for i in 0..n {
        let u = (i as f64 + 0.5) * h;
        num += u * mu(u) * h;
        den += mu(u) * h;
    }
    num / den
}

fn tri(a: f64, b: f64, c: f64) -> impl Fn(f64) -> f64 {
    move |u| {
        if u <= a || u >= c {
            if u == b { 1.0 } else { 0.0 }
        } else if u <= b {
            (u - a) / (b - a)
        } else {
            (c - u) / (c - b)
        }
    }
}

fn history(rewards: &[f64]) -> ExpertiseRecord {
    let mut r = ExpertiseRecord::default();
    for &x in rewards {
        r.record(x, 0.1);
    }
    r
}

#[test]
fn expertise_scores_for_hand_made_histories() {
    let mut fis = expertise();
    // Always well rewarded (ρ = 0.9 > δ): avg 0.9, pst 0.9, cnt 1, all GD with degree 1
    // and every other set 0: rule GGG → A alone, centroid of (0.75, 1, 1) = 2.75/3.
    let good = fis.score_record(&history(&[0.9; 5])).unwrap();
    assert!((good - 2.75 / 3.0).abs() < 1e-9, "{good}");
    // Always punished (ρ = −0.9): avg −0.9 BD, pst 0 BD, cnt 0 BD → E alone, centroid of
    // (0, 0, 0.25) = 0.25/3.
    let bad = fis.score_record(&history(&[-0.9; 5])).unwrap();
    assert!((bad - 0.25 / 3.0).abs() < 1e-9, "{bad}");
    // Mixed [0.5, −0.5]: avg 0 (NM 1), pst 0.25 (BD 0.25, NM 0.75), cnt 0.5 (NM 0.5,
    // GD 0.5). Rules firing (avg N): (cnt G, pst N) → B at 0.5, (G, B) → C at 0.25,
    // (N, N) → C at 0.5, (N, B) → D at 0.25. Aggregate max(min(B, .5), min(C, .5), min(D, .25)).
    let mixed = fis.score_record(&history(&[0.5, -0.5])).unwrap();
    let (b, c, d) = (
        tri(0.5, 0.75, 1.0),
        tri(0.25, 0.5, 0.75),
        tri(0.0, 0.25, 0.5),
    );
    let expect = centroid(|u| b(u).min(0.5).max(c(u).min(0.5)).max(d(u).min(0.25)));
    assert!((mixed - expect).abs() < 1e-6, "{mixed} vs {expect}");
    assert!(bad < mixed && mixed < good);
    // No experience: 0.
    assert_eq!(fis.score_record(&ExpertiseRecord::default()).unwrap(), 0.0);
}

#[test]
fn expertise_inputs_are_avg_pst_cnt_in_that_order() {
    // score(avg, pst_avg, cnt_avg). (0, 0.25, 0.5) is the mixed history above: B at 0.5,
    // C at 0.5, D at 0.25. With pst and cnt swapped, (0, 0.5, 0.25): avg NM 1; pst 0.5 is
    // GD 1; cnt 0.25 is BD (0.4 − 0.25)/0.2 = 0.75 and NM (0.25 − 0.2)/0.2 = 0.25. Rules
    // (avg N, cnt B, pst G) → C at 0.75 and (avg N, cnt N, pst G) → B at 0.25.
    let mut fis = expertise();
    let (b, c, d) = (
        tri(0.5, 0.75, 1.0),
        tri(0.25, 0.5, 0.75),
        tri(0.0, 0.25, 0.5),
    );
    let straight = fis.score(0.0, 0.25, 0.5).unwrap();
    let expect = centroid(|u| b(u).min(0.5).max(c(u).min(0.5)).max(d(u).min(0.25)));
    assert!((straight - expect).abs() < 1e-6, "{straight} vs {expect}");
    let swapped = fis.score(0.0, 0.5, 0.25).unwrap();
    let expect = centroid(|u| c(u).min(0.75).max(b(u).min(0.25)));
    assert!((swapped - expect).abs() < 1e-6, "{swapped} vs {expect}");
    assert!((straight - swapped).abs() > 0.01);
    // avg matters on its own: a well rewarded history (avg GD) outranks a punished one
    // with the same pst and cnt memberships (avg BD): (0.9, 0.9, 1) → A, (−0.9, 0.9, 1)
    // → C (rule F19 as printed): centroids 2.75/3 and 0.5.
    assert!((fis.score(0.9, 0.9, 1.0).unwrap() - 2.75 / 3.0).abs() < 1e-9);
    assert!((fis.score(-0.9, 0.9, 1.0).unwrap() - 0.5).abs() < 1e-9);
}

#[test]
fn fuzzy_sharing_weights_and_rules() {
    let mut params = LearnerParams::paper().config().clone();
    params.sharing.strategy = SharingKind::FuzzyExpertise;
    let params = params.validate("<t>").unwrap();
    let mut team = Team::new(params, &models(), 4).unwrap();
    // Both robots act in fields 0 and 1 (every robot records every iteration); fields
    // 2 and 3 see no iteration.
    let goal = Vec2::new(100.0, 40.0);
    let view = |x: f64, field: usize| BeetleObs {
        pose: Pose::new(x, 40.0, 0.0),
        field,
        subgoal: goal,
    };
    let robots = vec![Pose::new(73.0, 40.0, 0.0), Pose::new(24.0, 40.0, 0.0)];
    let s = |x, f| Snapshot {
        time_s: 0.0,
        beetles: vec![view(x, f)],
        robots: robots.clone(),
    };
    team.learn(&s(50.0, 0), &s(50.0, 0), &s(58.0, 0), &[0, 13], false)
        .unwrap();
    team.learn(&s(50.0, 1), &s(50.0, 1), &s(58.0, 1), &[0, 13], false)
        .unwrap();
    team.learn(&s(58.0, 1), &s(58.0, 1), &s(50.0, 1), &[5, 13], false)
        .unwrap();
    let before = team.q().clone();
    let rep = team.end_episode().unwrap();
    let f0 = &rep.sharing.fields[0];
    let w = f0.weights.as_ref().unwrap();
    assert!((w.iter().sum::<f64>() - 1.0).abs() < 1e-12);
    // Robot 0 was rewarded (0.83 → avg, pst 0.83, cnt 1: A), robot 1 punished (E):
    // S = 2.75/3 and 0.25/3, so weights 2.75/3 and 0.25/3 (they sum to 1 already).
    assert!(
        (w[0] - 2.75 / 3.0).abs() < 1e-9 && (w[1] - 0.25 / 3.0).abs() < 1e-9,
        "{w:?}"
    );
    // Q^0 = w0 Q^{0,0} + w1 Q^{1,0}: entry (s = 0, a = 0) is 0.85·0.8333 for robot 0, 0
    // for robot 1.
    let expect = w[0] * before.get(0, 0, 0, 0) + w[1] * before.get(1, 0, 0, 0);
    assert!((team.q().get(1, 0, 0, 0) - expect).abs() < 1e-12);
    assert_eq!(team.q().block(0, 0), team.q().block(1, 0));
    let w1 = rep.sharing.fields[1].weights.as_ref().unwrap();
    assert!((w1.iter().sum::<f64>() - 1.0).abs() < 1e-12);
    // Fields 2, 3: S^l = 0, unchanged.
    for l in 2..4 {
        assert_eq!(rep.sharing.fields[l].weights, None);
        for k in 0..2 {
            assert_eq!(team.q().block(k, l), before.block(k, l));
        }
    }
}

const NEVER_FIRES: &str = r#"
FUNCTION_BLOCK picky
VAR_INPUT avg : REAL; pst : REAL; cnt : REAL; END_VAR
VAR_OUTPUT score : REAL; END_VAR
FUZZIFY avg RANGE := (-1 .. 1); TERM top := trian 0.95 0.98 1; END_FUZZIFY
FUZZIFY pst RANGE := (0 .. 1); TERM any := trape 0 0 1 1; END_FUZZIFY
FUZZIFY cnt RANGE := (0 .. 1); TERM any := trape 0 0 1 1; END_FUZZIFY
DEFUZZIFY score RANGE := (0 .. 1); TERM hi := trian 0.5 1 1; METHOD : COG; DEFAULT := 0; END_DEFUZZIFY
RULEBLOCK r AND : MIN; ACT : MIN; ACCU : MAX;
RULE 1 : IF avg IS top AND pst IS any AND cnt IS any THEN score IS hi;
END_RULEBLOCK
END_FUNCTION_BLOCK
"#;

#[test]
fn zero_total_score_leaves_tables_unchanged() {
    // Both robots have experience, but the (custom) expertise FIS gives both 0: S^l = 0.
    let sys = FuzzySystem::from_fcl_str(NEVER_FIRES).unwrap_or_else(|e| panic!("{e}"));
    let strategy = FuzzyExpertise::new(ExpertiseFis::new(sys, "picky").unwrap());
    let mut team = Team::with_models(
        LearnerParams::paper(),
        Box::new(reward()),
        Box::new(strategy),
        3,
    );
    let goal = Vec2::new(100.0, 40.0);
    let robots = vec![Pose::new(73.0, 40.0, 0.0), Pose::new(24.0, 40.0, 0.0)];
    let s = |x: f64| Snapshot {
        time_s: 0.0,
        beetles: vec![BeetleObs {
            pose: Pose::new(x, 40.0, 0.0),
            field: 0,
            subgoal: goal,
        }],
        robots: robots.clone(),
    };
    team.learn(&s(50.0), &s(50.0), &s(58.0), &[0, 13], false)
        .unwrap();
    let before = team.q().clone();
    let rep = team.end_episode().unwrap();
    assert_eq!(rep.sharing.fields[0].scores, vec![0.0, 0.0]);
    assert_eq!(rep.sharing.fields[0].weights, None);
    assert_eq!(team.q(), &before);
}

#[test]
fn missing_variables_are_named_with_the_file() {
    let text = std::fs::read_to_string(fis_path("reward.fcl")).unwrap();
    let renamed = text
        .replace("    e : REAL;", "    ee : REAL;")
        .replace("FUZZIFY e\n", "FUZZIFY ee\n")
        .replace(" e IS ", " ee IS ");
    let sys = FuzzySystem::from_fcl_str(&renamed).unwrap_or_else(|e| panic!("{e}"));
    let err = FuzzyReward::new(sys.clone(), "my/reward.fcl").unwrap_err();
    let msg = err.to_string();
    assert!(matches!(err, LearnError::FisVariable { .. }), "{msg}");
    assert!(
        msg.contains("my/reward.fcl") && msg.contains("`e`"),
        "{msg}"
    );
    let err = FisModels::none()
        .with_reward(sys, "my/reward.fcl")
        .unwrap_err();
    assert!(err.to_string().contains("`e`"));
    // The expertise FIS is not a reward FIS.
    let exp = FuzzySystem::from_fcl_file(&fis_path("expertise.fcl")).unwrap();
    let err = FuzzyReward::new(exp, "expertise.fcl").unwrap_err();
    assert!(err.to_string().contains("expertise.fcl"), "{err}");
    // A file that does not exist.
    let err = FuzzyReward::from_file(&fis_path("nope.fcl")).unwrap_err();
    assert!(err.to_string().contains("nope.fcl"), "{err}");
    // A team asked for fuzzy rewards without the system.
    let err = Team::new(LearnerParams::paper(), &FisModels::none(), 1).unwrap_err();
    assert!(err.to_string().contains("reward FIS"), "{err}");
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(16))]
    /// Whatever the beetle does, a team's Q values stay within r_max / (1 − γ): the
    /// paper's reward lies in [−1, 1] (r_max 1) and γ is 0.95, so |Q| ≤ 20, which is
    /// what a resumed checkpoint is held to.
    #[test]
    fn q_values_stay_within_r_max_over_one_minus_gamma(
        moves in proptest::collection::vec((-12.0f64..12.0, 0usize..24, 0usize..24), 1..120),
        episodes in 1usize..4,
    ) {
        let mut team = Team::new(LearnerParams::paper(), &models(), 7).unwrap();
        let r_max = reward().max_abs_reward();
        prop_assert_eq!(r_max, 1.0);
        let goal = Vec2::new(100.0, 40.0);
        let view = |x: f64| BeetleObs { pose: Pose::new(x, 40.0, 0.0), field: 0, subgoal: goal };
        let robots = vec![Pose::new(73.0, 40.0, 0.0), Pose::new(24.0, 40.0, 0.0)];
        let snap = |x: f64| Snapshot { time_s: 0.0, beetles: vec![view(x)], robots: robots.clone() };
        for _ in 0..episodes {
            for (dx, a0, a1) in &moves {
                let (ts, te) = (snap(50.0), snap(50.0 + dx));
                team.learn(&ts, &ts, &te, &[*a0, *a1], false).unwrap();
            }
            team.end_episode().unwrap();
        }
        prop_assert_eq!(team.state().q_beyond_bound(r_max, 0.95), None);
        // And the bound is near-tight in kind: some value moved off zero.
        prop_assert!(team.q().as_slice().iter().any(|v| *v != 0.0));
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(48))]
    #[test]
    fn fuzzy_scores_are_zero_exactly_without_experience_and_weights_sum_to_one(
        rewards in proptest::collection::vec(proptest::collection::vec(-1.0f64..1.0, 0..6), 3),
    ) {
        use brids_learn::SharingStrategy;
        let mut strategy = FuzzyExpertise::new(expertise());
        let records: Vec<ExpertiseRecord> = rewards.iter().map(|r| history(r)).collect();
        let mut scores = vec![0.0; 3];
        strategy.score(0, &records, &mut scores).unwrap();
        for (s, r) in scores.iter().zip(&records) {
            // The output universe is [0, 1] and the smallest centroid is E's 0.25/3.
            prop_assert!(*s >= 0.0 && *s <= 1.0);
            prop_assert_eq!(*s == 0.0, !r.has_experience());
        }
        let total: f64 = scores.iter().sum();
        if total > 0.0 {
            let w: Vec<f64> = scores.iter().map(|s| s / total).collect();
            prop_assert!((w.iter().sum::<f64>() - 1.0).abs() < 1e-12);
        }
    }
}
