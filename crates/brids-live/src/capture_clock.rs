//! Capture times on the host's clock: a tracker stamps each pose with its own clock
//! (JSON lines' `t`), which the host cannot read directly. [`CaptureClock`] estimates
//! the offset between the two and maps each stamp to a host [`Instant`], so that the
//! pose board judges a pose by when it was captured, not by when it arrived
//! (docs/LIVE.md, "Pose freshness").
//!
//! The estimate is the smallest `arrival − stamp` seen (the fastest delivery), allowed
//! to creep up by [`DRIFT_PER_S`] per second so that a tracker clock running slow does
//! not make every pose look older and older. So:
//!
//! - a pose delivered late by `d` more than the fastest delivery so far is seen `d` old
//!   (a tracker that falls 1 s behind is stale at once);
//! - the constant part of the delay (exposure, processing, network) that every pose had
//!   from the first one on is not seen: capture ages are measured from the fastest
//!   delivery, a lower bound of the true age;
//! - a stamp that goes back by more than [`RESTART_BACK_S`] is a tracker restart (a new
//!   clock): the estimate starts again, counted in [`CaptureClock::restarts`].
//!
//! A tracker that stamps by a clock synchronised with the host's (the same machine, or
//! NTP/PTP) can say so (`tracker.stamps = "unix"`: `t` is seconds since the Unix
//! epoch): then no offset is estimated, every delay is seen, and what
//! [`CaptureClock::offset_s`] reports is the smallest delay seen (with the clocks'
//! disagreement in it). The fake lab stamps so.
//!
//! A mapped capture is never after the arrival.

use serde::{Deserialize, Serialize};
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

/// What a tracker's time stamps count (the rig's `tracker.stamps`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Stamps {
    /// The tracker's own clock, at the rig's `time_scale` seconds per wall second; the
    /// host estimates the offset (the default).
    #[default]
    Own,
    /// Seconds since the Unix epoch, wall time, on a clock synchronised with the host's.
    Unix,
}

impl Stamps {
    /// Whether this is the default (left out of written rigs).
    pub fn is_own(&self) -> bool {
        *self == Stamps::Own
    }
}

/// How fast the offset estimate may creep up, s per s (100 ppm: quartz clocks differ by
/// tens of ppm).
pub const DRIFT_PER_S: f64 = 1e-4;
/// A stamp this much older than the last one (tracker s, on the host's scale) is a
/// tracker restart, s.
pub const RESTART_BACK_S: f64 = 1.0;

/// Maps one tracker's stamps to host instants.
#[derive(Debug, Clone)]
pub struct CaptureClock {
    /// The host's Unix time at `epoch`, s, for [`Stamps::Unix`]; `None` for the own
    /// clock.
    epoch_unix_s: Option<f64>,
    /// The smallest `arrival − capture` seen (unix stamps), s.
    min_delay_s: Option<f64>,
    /// Tracker seconds per host wall second (the rig's `time_scale`: the fake lab
    /// stamps experiment seconds).
    rate: f64,
    epoch: Instant,
    /// Host s since `epoch` minus tracker s / rate: the estimate.
    offset_s: Option<f64>,
    /// The last stamp (tracker s / rate) and its arrival (host s).
    last: Option<(f64, f64)>,
    restarts: u64,
}

impl CaptureClock {
    /// A clock for a tracker stamping `stamps`, its own clock running `rate` times
    /// faster than the wall (1 for a real tracker; a rate that is not finite and above 0
    /// is taken as 1; unix stamps are wall time whatever the rate).
    pub fn with_stamps(rate: f64, stamps: Stamps) -> Self {
        let mut c = Self::new(rate);
        if stamps == Stamps::Unix {
            let unix = SystemTime::now()
                .duration_since(UNIX_EPOCH)
                .unwrap_or_default();
            c.epoch = Instant::now();
            c.epoch_unix_s = Some(unix.as_secs_f64());
        }
        c
    }

    /// A clock for a tracker whose own stamps run `rate` times faster than the wall.
    pub fn new(rate: f64) -> Self {
        Self {
            epoch_unix_s: None,
            min_delay_s: None,
            rate: if rate.is_finite() && rate > 0.0 {
                rate
            } else {
                1.0
            },
            epoch: Instant::now(),
            offset_s: None,
            last: None,
            restarts: 0,
        }
    }

    /// The capture instant of a pose stamped `t_s` (tracker s) that arrived at
    /// `arrived`; updates the estimate.
    pub fn captured(&mut self, t_s: f64, arrived: Instant) -> Instant {
        let host_s = arrived.saturating_duration_since(self.epoch).as_secs_f64();
        if let Some(epoch_unix_s) = self.epoch_unix_s {
            let stamp_s = t_s - epoch_unix_s;
            let delay_s = host_s - stamp_s;
            self.min_delay_s = Some(self.min_delay_s.map_or(delay_s, |d| d.min(delay_s)));
            return self.at(stamp_s.min(host_s));
        }
        let stamp_s = t_s / self.rate;
        if let Some((last_stamp, _)) = self.last
            && stamp_s < last_stamp - RESTART_BACK_S
        {
            self.offset_s = None;
            self.restarts += 1;
        }
        let sample = host_s - stamp_s;
        let offset = match (self.offset_s, self.last) {
            (Some(o), Some((_, last_host))) => {
                (o + DRIFT_PER_S * (host_s - last_host).max(0.0)).min(sample)
            }
            _ => sample,
        };
        self.offset_s = Some(offset);
        self.last = Some((stamp_s, host_s));
        self.at((stamp_s + offset).min(host_s))
    }

    /// The instant `s` host seconds after the epoch (before it when negative: a pose
    /// captured before the source opened).
    fn at(&self, s: f64) -> Instant {
        let d = Duration::from_secs_f64(s.abs());
        if s >= 0.0 {
            self.epoch + d
        } else {
            self.epoch.checked_sub(d).unwrap_or(self.epoch)
        }
    }

    /// The estimated offset, host s minus tracker s (scaled by the rate), measured from
    /// this clock's creation; for unix stamps the smallest delay seen, s (the clocks'
    /// disagreement included); `None` before the first stamp.
    pub fn offset_s(&self) -> Option<f64> {
        match self.epoch_unix_s {
            Some(_) => self.min_delay_s,
            None => self.offset_s,
        }
    }

    /// How many times the tracker's clock went back (a restart).
    pub fn restarts(&self) -> u64 {
        self.restarts
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn s(x: f64) -> Duration {
        Duration::from_secs_f64(x)
    }

    /// Age of a capture at its arrival, s.
    fn age(c: &mut CaptureClock, t_s: f64, arrived: Instant) -> f64 {
        (arrived - c.captured(t_s, arrived)).as_secs_f64()
    }

    #[test]
    fn late_deliveries_are_seen_old_by_their_extra_delay() {
        let mut c = CaptureClock::new(1.0);
        let e = c.epoch;
        // The tracker's clock reads 100 s when the host's reads 0; poses take 10 ms,
        // the first one 12 ms.
        assert!(age(&mut c, 100.0, e + s(0.012)) < 1e-9);
        // 10 ms: faster than the first, the new estimate; age 0.
        assert!(age(&mut c, 100.1, e + s(0.110)) < 1e-9);
        // 30 ms: 20 ms older than the fastest (plus the creep: 1e-4 × 0.1 s).
        let a = age(&mut c, 100.2, e + s(0.230));
        assert!((a - 0.02).abs() < 1e-4, "{a}");
        // A frame captured at 100.3 s (0.310 s on the host's clock by the fastest
        // delivery) arriving at 1.310 s: 1 s old, less the creep (1e-4 × 1.2 s).
        let a = age(&mut c, 100.3, e + s(1.310));
        assert!((a - (1.0 - 1.2e-4)).abs() < 1e-5, "{a}");
        // offset = host − tracker = 0.110 − 100.1 = −99.99 s.
        assert!((c.offset_s().unwrap() + 99.99).abs() < 1e-3);
    }

    #[test]
    fn a_scaled_tracker_and_a_restart() {
        // The fake lab at 20 × stamps experiment seconds: 1 tracker s = 50 ms wall.
        let mut c = CaptureClock::new(20.0);
        let e = c.epoch;
        assert!(age(&mut c, 40.0, e + s(0.001)) < 1e-9);
        // Captured 1 experiment s later (50 ms wall), delivered 20 ms late: 20 ms old.
        let a = age(&mut c, 41.0, e + s(0.071));
        assert!((a - 0.02).abs() < 1e-4, "{a}");
        // The tracker restarts at 0: a new estimate, not a pose 2 s in the past.
        assert!(age(&mut c, 0.0, e + s(0.1)) < 1e-9);
        assert_eq!(c.restarts(), 1);
    }

    #[test]
    fn unix_stamps_show_every_delay() {
        let mut c = CaptureClock::with_stamps(20.0, Stamps::Unix);
        let (e, unix) = (c.epoch, c.epoch_unix_s.unwrap());
        // Captured 0.5 s after the epoch, arrived 2 ms later: 2 ms old (no scaling).
        let a = age(&mut c, unix + 0.5, e + s(0.502));
        assert!((a - 0.002).abs() < 1e-6, "{a}");
        // Captured at 1.0 s, delivered 1 s late: 1 s old, not hidden by an estimate.
        let a = age(&mut c, unix + 1.0, e + s(2.0));
        assert!((a - 1.0).abs() < 1e-6, "{a}");
        assert!((c.offset_s().unwrap() - 0.002).abs() < 1e-6);
        // A stamp from the future (clocks out of step) is taken as captured on arrival.
        assert!(age(&mut c, unix + 9.0, e + s(2.1)).abs() < 1e-9);
    }

    #[test]
    fn a_slow_tracker_clock_is_followed_by_the_creep() {
        // The tracker's clock runs 50 ppm slow: after 1000 s it is 50 ms behind; the
        // estimate creeps up by 100 ppm, so the ages stay near 0.
        let mut c = CaptureClock::new(1.0);
        let e = c.epoch;
        let mut worst: f64 = 0.0;
        for k in 0..=1000 {
            let host = f64::from(k);
            worst = worst.max(age(&mut c, host * (1.0 - 50e-6), e + s(host)));
        }
        // Behind by at most the drift of one second: 50 µs.
        assert!(worst < 1e-4, "{worst}");
        // A stamp that never advances is a pose ever older (1 s per s).
        let mut c = CaptureClock::new(1.0);
        let e = c.epoch;
        c.captured(5.0, e);
        let a = age(&mut c, 5.0, e + s(2.0));
        assert!((a - 2.0).abs() < 1e-3, "{a}");
    }
}
