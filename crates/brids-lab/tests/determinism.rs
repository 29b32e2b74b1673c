//! Determinism pinned at the lab level: the default run's records for a few seeds, and
//! the seed derivation itself, are committed constants. A change of seeding, draw order,
//! the simulator, the learner or the record format fails here.

use brids_lab::Experiment;
use brids_lab::preset::{self, DEFAULT_RUN};
use brids_lab::record;
use brids_lab::seeds::{beetle_seed, episode_seed, replication_seed};
use brids_sim::Fnv1a;

/// Run seed and replications of the pinned default run.
const RUN_SEED: u64 = 1;
const SEEDS: u32 = 2;

/// FNV-1a 64 of `episodes.csv` of the default run (every preset of `DEFAULT_RUN`,
/// replications 0 and 1, run seed 1), as `brids run I II III IV A B random operator
/// --seeds 2` writes it.
const DEFAULT_RUN_DIGEST: u64 = 0x23b4_ab8a_e03d_4e8f;

#[test]
fn default_run_records_are_unchanged() {
    let root = preset::repo_root();
    let mut all = Vec::new();
    for name in DEFAULT_RUN {
        let path = preset::find_preset(name, &root).unwrap();
        let p = preset::load(&path, &[], &root).unwrap();
        let e = Experiment::new(&p).unwrap();
        for r in 0..SEEDS {
            all.extend(e.replicate(RUN_SEED, r).unwrap());
        }
    }
    let csv = record::episodes_csv(&all).unwrap();
    let mut h = Fnv1a::default();
    for b in &csv {
        h.u64(u64::from(*b));
    }
    let digest = h.finish();
    if std::env::var_os("BRIDS_REMINT").is_some() {
        println!("DEFAULT_RUN_DIGEST = {digest:#018x} ({} rows)", all.len());
        return;
    }
    assert_eq!(
        digest,
        DEFAULT_RUN_DIGEST,
        "the default run's records changed ({} rows). If the change is intended (a new \
         model card version, a seeding or record-format change), say why in docs/MODEL.md's \
         change log and re-mint with \
         `BRIDS_REMINT=1 cargo test -p brids-lab --release --test determinism -- --nocapture`",
        all.len()
    );
}

#[test]
fn seed_derivation_is_unchanged() {
    // Constants from an independent re-implementation of the derivation (SplitMix64
    // finaliser over FNV-1a of the id, docs/EXPERIMENTS.md "Seeds"); the first and the
    // beetle seed also appear in `seeds.csv` of a run with seed 1 at commit 282fd51.
    // A change here silently reshuffles every run's seeds.
    assert_eq!(replication_seed(1, "B", 0), 9_202_858_990_682_623_130);
    assert_eq!(replication_seed(1, "B", 7), 1_249_900_423_677_428_544);
    assert_eq!(replication_seed(42, "II", 3), 663_704_814_848_106_498);
    assert_eq!(beetle_seed(1, 0), 11_025_786_364_699_031_969);
    assert_eq!(beetle_seed(1, 5), 13_422_324_579_634_246_508);
    assert_eq!(
        episode_seed(replication_seed(1, "B", 0), 19),
        7_695_351_301_660_102_954
    );
}
