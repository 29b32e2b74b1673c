//! Whether the host loop holds the asked time scale: each control period's lateness
//! in experiment seconds (how long after its tick the loop got to it, × the time
//! scale), a warning when a period overruns, and a refusal when the loop persistently
//! cannot keep up (docs/LIVE.md, "Holding the time scale").
//!
//! A late period is one that came more than one control period after its tick: the
//! robots drove on unwatched for more than twice the period (at the rigs' 0.1 s and
//! cruise, 8 cm/s, more than 1.6 cm). One such period, or a burst of them, is a
//! hiccup of a loaded machine (warned of); [`TOO_SLOW_LATE`] late periods among the
//! last [`TOO_SLOW_WINDOW`] (half the periods of 10 experiment s at 10 Hz) mean that
//! the loop has run at under half its asked rate for that long, and the episode is
//! aborted ([`crate::abort::AbortKind::HostTooSlow`]) with a lower time scale
//! suggested.

use std::collections::VecDeque;

/// How many of the last periods the rule looks at: 10 experiment s at the rigs'
/// 10 Hz, 0.5 s wall at 20 ×, longer than the bursts a loaded machine makes. The
/// quick start's loop at 20 × on the shared 2-core machine (2026-12-25) had 90 late
/// periods in 15 307 (0.6 %), in bursts of up to 14 in 20 and 19 in 100: a rule of 10
/// of the last 20 aborted 2 of its first 6 episodes while the loop held its rate
/// (median period 5.0 ms wall, 99th percentile 8.2 ms).
pub const TOO_SLOW_WINDOW: usize = 100;
/// How many late periods among the last [`TOO_SLOW_WINDOW`] refuse the time scale:
/// half of them.
pub const TOO_SLOW_LATE: usize = 50;

/// What one period's lateness means.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Verdict {
    /// Within one control period of its tick.
    OnTime,
    /// Late (more than one control period), `late_s` experiment seconds; `warn`: the
    /// episode's first late period (the console is told once an episode, the log
    /// every time: a loaded machine's bursts made hundreds of console warnings in 30
    /// episodes).
    Late {
        /// Experiment seconds after its tick.
        late_s: f64,
        /// Tell the console.
        warn: bool,
    },
    /// [`TOO_SLOW_LATE`] of the last [`TOO_SLOW_WINDOW`] periods were late: the loop
    /// cannot hold the time scale.
    TooSlow {
        /// Experiment seconds this period came after its tick.
        late_s: f64,
        /// The mean lateness over the window, experiment s.
        mean_late_s: f64,
    },
}

/// The lateness of the last periods of one episode.
#[derive(Debug, Clone)]
pub struct Lateness {
    period_s: f64,
    /// The last periods' lateness, experiment s, oldest first.
    window: VecDeque<f64>,
    /// Whether this episode's first late period was warned of.
    warned: bool,
}

impl Lateness {
    /// For a control period of `period_s` experiment seconds.
    pub fn new(period_s: f64) -> Self {
        Self {
            period_s,
            window: VecDeque::with_capacity(TOO_SLOW_WINDOW),
            warned: false,
        }
    }

    /// The control period, experiment s.
    pub fn period_s(&self) -> f64 {
        self.period_s
    }

    /// One period that came `late_s` experiment seconds after its tick (0 when on
    /// time or early).
    pub fn record(&mut self, late_s: f64) -> Verdict {
        if self.window.len() == TOO_SLOW_WINDOW {
            self.window.pop_front();
        }
        self.window.push_back(late_s.max(0.0));
        if late_s <= self.period_s {
            return Verdict::OnTime;
        }
        let late = self.window.iter().filter(|&&l| l > self.period_s).count();
        if late >= TOO_SLOW_LATE {
            let mean_late_s = self.window.iter().sum::<f64>() / self.window.len() as f64;
            return Verdict::TooSlow {
                late_s,
                mean_late_s,
            };
        }
        let warn = !self.warned;
        self.warned = true;
        Verdict::Late { late_s, warn }
    }

    /// Starts afresh (a new episode).
    pub fn clear(&mut self) {
        self.window.clear();
        self.warned = false;
    }
}

/// The refusal's words: what the loop managed and a time scale it could hold. At a
/// period `period_s` that came on average `mean_late_s` late, the loop's pace is one
/// period per `period_s + mean_late_s` experiment s, so it could hold at most
/// `scale × period_s / (period_s + mean_late_s)`; half that is suggested (whole, at
/// least 1), to leave room for the load to vary.
pub fn refusal(scale: f64, period_s: f64, late_s: f64, mean_late_s: f64) -> String {
    let holds = scale * period_s / (period_s + mean_late_s);
    let cause = format!(
        "the host loop cannot hold time scale {scale}: {TOO_SLOW_LATE} of the last \
         {TOO_SLOW_WINDOW} control periods came more than one period ({period_s} s) late \
         (this one {late_s:.2} experiment s, on average {mean_late_s:.2} s; the loop \
         holds about {holds:.1} ×)"
    );
    if scale > 1.0 {
        let suggest = (holds / 2.0).floor().max(1.0);
        format!("{cause}; run with a lower time scale (--time-scale {suggest}) or a lighter load")
    } else {
        format!("{cause}; lighten the host's load or lower control_rate_hz")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_late_period_warns_once_an_episode_and_half_a_window_late_refuses() {
        let mut l = Lateness::new(0.1);
        // Exactly one period late is on time; a little more is late, and the first
        // late one warns.
        assert_eq!(l.record(0.1), Verdict::OnTime);
        assert_eq!(l.record(-0.3), Verdict::OnTime);
        assert_eq!(
            l.record(0.15),
            Verdict::Late {
                late_s: 0.15,
                warn: true
            }
        );
        // 48 more late ones (49 in all): late, no more warnings.
        for _ in 0..48 {
            assert!(matches!(l.record(2.0), Verdict::Late { warn: false, .. }));
        }
        // The 50th late one of the last 100 refuses. The window holds 0.1, 0, 0.15,
        // 48 × 2.0 and 2.0: a mean of (0.1 + 0.15 + 98) / 52 = 1.8894 s.
        match l.record(2.0) {
            Verdict::TooSlow {
                late_s,
                mean_late_s,
            } => {
                assert_eq!(late_s, 2.0);
                assert!((mean_late_s - 98.25 / 52.0).abs() < 1e-12, "{mean_late_s}");
            }
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn late_periods_spread_thinner_than_half_a_window_never_refuse() {
        let mut l = Lateness::new(0.1);
        // One late period in every three: at most 34 of any 100 consecutive ones.
        for i in 0..1000 {
            let v = l.record(if i % 3 == 0 { 0.5 } else { 0.0 });
            assert!(!matches!(v, Verdict::TooSlow { .. }), "period {i}: {v:?}");
            // A warning only for the very first late period of the episode.
            if let Verdict::Late { warn, .. } = v {
                assert_eq!(warn, i == 0, "period {i}");
            }
        }
        // After a clear (a new episode) the count starts again, and so does the
        // warning: 49 late, the first warns, none refuses.
        l.clear();
        assert!(matches!(l.record(1.0), Verdict::Late { warn: true, .. }));
        for _ in 0..48 {
            assert!(matches!(l.record(1.0), Verdict::Late { warn: false, .. }));
        }
        // A hundred on time push them out; a late one after them is not warned of
        // again within the episode.
        for _ in 0..100 {
            assert_eq!(l.record(0.0), Verdict::OnTime);
        }
        assert!(matches!(l.record(1.0), Verdict::Late { warn: false, .. }));
    }

    #[test]
    fn the_refusal_names_the_cause_and_a_scale_the_loop_could_hold() {
        // At 20 ×, periods of 0.1 s coming 0.3 s late on average: the loop's pace is
        // one period per 0.4 experiment s, 20 × 0.1 / 0.4 = 5 ×; half, 2.5, floored: 2.
        let text = refusal(20.0, 0.1, 0.35, 0.3);
        assert!(text.contains("cannot hold time scale 20"), "{text}");
        assert!(text.contains("holds about 5.0 ×"), "{text}");
        assert!(text.contains("--time-scale 2"), "{text}");
        // On a real table (1 ×) there is no lower scale to suggest.
        let text = refusal(1.0, 0.1, 0.35, 0.3);
        assert!(text.contains("control_rate_hz") && !text.contains("--time-scale"));
    }
}
