//! The dynamic rule for choosing action points (docs/PAPER.md §4): robots choose in index
//! order, and robot k may not take a point closer than `min_cm` to the points robots 0..k
//! took this iteration. When that leaves nothing, the static mask alone applies; when that
//! is empty too, every action does. Every agent (learner or scripted) applies it through
//! [`Separation`], so it is written once.

use brids_geom::{ActionSet, Pose};

/// Which mask a choice fell back to.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Fallback {
    /// The full rule (static mask and separation) left choices.
    None,
    /// Separation left nothing; the static mask alone was used.
    StaticOnly,
    /// The static mask was empty too; every action was allowed.
    All,
}

/// docs/PAPER.md §4's least distance between robots' points in one iteration, cm: the
/// default of `learner.min_separation_cm`, the one place a preset sets it.
pub const SPEC_MIN_SEPARATION_CM: f64 = 15.0;

/// The separation rule over one action set: which pairs of action points are too close.
#[derive(Debug, Clone, PartialEq)]
pub struct Separation {
    min_cm: f64,
    actions: usize,
    /// `too_close[a · A + c]`: points a and c lie closer than `min_cm`. The distance
    /// between two action points does not depend on the beetle's pose (both are its
    /// position plus a body-frame offset), so the table is built once.
    too_close: Vec<bool>,
}

impl Separation {
    /// The rule for `actions` with least distance `min_cm` between robots' points.
    pub fn new(actions: &ActionSet, min_cm: f64) -> Self {
        let a = actions.len();
        let origin = Pose::default();
        let mut too_close = vec![false; a * a];
        for i in 0..a {
            for j in 0..a {
                too_close[i * a + j] =
                    actions.point(&origin, i).dist(actions.point(&origin, j)) < min_cm;
            }
        }
        Separation {
            min_cm,
            actions: a,
            too_close,
        }
    }

    /// The least distance, cm.
    pub fn min_cm(&self) -> f64 {
        self.min_cm
    }

    /// True when points `a` and `c` lie closer than the least distance.
    pub fn too_close(&self, a: usize, c: usize) -> bool {
        self.too_close[a * self.actions + c]
    }

    /// The mask robot k chooses from, given its static mask and the actions `earlier`
    /// robots 0..k chose: written into `out` (one entry per action; both slices have
    /// the action set's length). Returns which fallback applied.
    pub fn allowed_into(
        &self,
        static_mask: &[bool],
        earlier: &[usize],
        out: &mut [bool],
    ) -> Fallback {
        debug_assert_eq!(static_mask.len(), self.actions);
        debug_assert_eq!(out.len(), self.actions);
        let mut allowed = 0usize;
        if earlier.is_empty() {
            out.copy_from_slice(static_mask);
            allowed = static_mask.iter().filter(|&&m| m).count();
        } else {
            for ((m, &st), close) in out
                .iter_mut()
                .zip(static_mask)
                .zip(self.too_close.chunks_exact(self.actions))
            {
                *m = st && !earlier.iter().any(|&c| close[c]);
                allowed += *m as usize;
            }
        }
        if allowed > 0 {
            Fallback::None
        } else if static_mask.iter().any(|&m| m) {
            out.copy_from_slice(static_mask);
            Fallback::StaticOnly
        } else {
            out.fill(true);
            Fallback::All
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn separation_by_hand_on_eight_directions() {
        // Eight directions at 26 cm: neighbours are 2 · 26 · sin(22.5°) = 19.9 cm apart,
        // so at 15 cm nothing but a point itself is too close; at 25 cm neighbours are.
        let set = ActionSet::directions8(26.0).unwrap();
        let s15 = Separation::new(&set, 15.0);
        assert!(s15.too_close(0, 0) && !s15.too_close(0, 1));
        let s25 = Separation::new(&set, 25.0);
        assert!(s25.too_close(0, 1) && s25.too_close(0, 7) && !s25.too_close(0, 2));

        let all = [true; 8];
        let mut out = [false; 8];
        assert_eq!(s25.allowed_into(&all, &[0], &mut out), Fallback::None);
        assert_eq!(out, [false, false, true, true, true, true, true, false]);
        // Only 0 and 1 statically allowed, robot 0 took 0: separation leaves nothing,
        // so the static mask alone applies.
        let only01 = [true, true, false, false, false, false, false, false];
        assert_eq!(
            s25.allowed_into(&only01, &[0], &mut out),
            Fallback::StaticOnly
        );
        assert_eq!(out, only01);
        assert_eq!(s25.allowed_into(&[false; 8], &[0], &mut out), Fallback::All);
        assert_eq!(out, [true; 8]);
    }
}
