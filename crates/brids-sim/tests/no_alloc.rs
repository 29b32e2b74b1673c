//! The control steps allocate nothing: an iteration (`Env::step`) allocates only its
//! outputs (the `Step`: targets, flags, two snapshots, the observation and its masks),
//! however many control steps it runs. Counted with a wrapping global allocator
//! (brids-fuzzy's tests/support/counting_alloc.rs).

use brids_env::Arena;
use brids_geom::ActionSet;
use brids_sim::{BeetleTraits, Env, SimParams};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

#[path = "../../brids-fuzzy/tests/support/counting_alloc.rs"]
mod counting_alloc;
use counting_alloc::allocations;

/// The allocations of one `Step`'s outputs for two robots, whatever the number of
/// beetles: targets, clamped, arrived (3); the start-of-spray snapshot's beetles and
/// robots (2); the observation's snapshot (2); the per-robot masks' vector and its two
/// copies of the mask (3); the mask computed afresh and its point scratch when beetle 0
/// has moved (2; none when the memo holds it).
const MAX_PER_STEP: usize = 12;

#[test]
fn control_steps_do_not_allocate() {
    let params = SimParams::default();
    let dt = params.timing.control_period_s;
    let mut env = Env::new(Arena::v1(), params, 2, ActionSet::paper24()).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let (mut steps, mut ticks, mut worst, mut extra) = (0usize, 0usize, 0usize, 0usize);
    for episode in 0..12u64 {
        let n_beetles = 1 + (episode % 2) as usize;
        let beetles: Vec<BeetleTraits> = (0..n_beetles)
            .map(|b| {
                BeetleTraits::draw(
                    SimParams::default().beetle(),
                    &mut ChaCha8Rng::seed_from_u64(episode * 10 + b as u64),
                )
            })
            .collect();
        env.reset(episode, &beetles).unwrap();
        while env.status().is_running() {
            let actions = [rng.random_range(0..24), rng.random_range(0..24)];
            let before = allocations();
            let step = env.step(&actions).unwrap();
            let made = allocations() - before;
            // The first two episodes warm the scratch vectors up (planner, discs).
            if episode >= 2 {
                steps += 1;
                ticks += ((step.travel_s + step.spray_s) / dt).round() as usize;
                worst = worst.max(made);
                // One more per clamped action: `replacement`'s table of action points.
                let clamped = step.clamped.iter().filter(|&&c| c).count();
                extra += made.saturating_sub(MAX_PER_STEP + clamped);
            }
        }
    }
    // Beyond the outputs, only a scratch vector (a route, the planner's node lists)
    // reaching a new largest size allocates: its capacity doubles, so a handful of times
    // in all. One allocation per control step run would be thousands.
    assert!(
        extra <= 8,
        "{extra} allocations beyond the outputs in {steps} iterations"
    );
    // Enough iterations of enough control steps that one allocation per control step
    // would have shown: each iteration's spray alone is 8 s = 64 control steps.
    assert!(steps >= 100, "{steps} iterations");
    assert!(
        ticks >= 64 * steps,
        "{ticks} control steps in {steps} iterations"
    );
    println!(
        "{steps} iterations, {ticks} control steps, at most {worst} allocations each, \
         {extra} beyond the outputs"
    );
}
