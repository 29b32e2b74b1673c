//! [`StopSignal`]: a request, from another thread (a Ctrl-C handler), that a run stop at
//! its next episode boundary, with every finished replication (and, in checkpoint mode
//! `episode`, every finished episode) saved.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicIsize, Ordering};

/// Shared between the runner and whoever may ask it to stop. Cloning shares it.
#[derive(Debug, Clone, Default)]
pub struct StopSignal(Arc<Inner>);

#[derive(Debug, Default)]
struct Inner {
    requested: AtomicBool,
    /// Episodes the run may still start (the runner's episode budget): a request sets it
    /// to 0, which the episode loop checks before every episode.
    budget: AtomicIsize,
}

impl StopSignal {
    /// A signal nobody has raised.
    pub fn new() -> Self {
        Self::default()
    }

    /// Asks the run to stop at its next episode boundary.
    pub fn request(&self) {
        self.0.requested.store(true, Ordering::SeqCst);
        self.0.budget.store(0, Ordering::SeqCst);
    }

    /// Whether a stop was requested.
    pub fn requested(&self) -> bool {
        self.0.requested.load(Ordering::SeqCst)
    }

    /// Arms the episode budget for a run: `limit` episodes (`None`: unlimited), or none at
    /// all when a stop was already requested.
    pub(crate) fn arm(&self, limit: Option<usize>) -> &AtomicIsize {
        let b = &self.0.budget;
        b.store(
            limit.map_or(isize::MAX, |n| n.min(isize::MAX as usize) as isize),
            Ordering::SeqCst,
        );
        // A request that came before (or during) the store wins.
        if self.requested() {
            b.store(0, Ordering::SeqCst);
        }
        b
    }
}

/// What a Ctrl-C handler should do on its `n`-th press (1-based): the first asks for a
/// stop at the next episode boundary, any later one ends the process at once.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Press {
    /// Stop at the next episode boundary.
    Graceful,
    /// Stop now.
    Abort,
}

impl Press {
    /// The action for the `n`-th press.
    pub fn nth(n: usize) -> Press {
        if n <= 1 {
            Press::Graceful
        } else {
            Press::Abort
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_request_before_or_after_arming_empties_the_budget() {
        let s = StopSignal::new();
        assert_eq!(s.arm(Some(5)).load(Ordering::SeqCst), 5);
        assert_eq!(s.arm(None).load(Ordering::SeqCst), isize::MAX);
        s.clone().request();
        assert!(s.requested());
        assert_eq!(s.arm(None).load(Ordering::SeqCst), 0);
    }

    #[test]
    fn the_second_press_aborts() {
        assert_eq!(Press::nth(1), Press::Graceful);
        assert_eq!(Press::nth(2), Press::Abort);
        assert_eq!(Press::nth(7), Press::Abort);
    }
}
