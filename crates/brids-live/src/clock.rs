//! The host loop's one clock: experiment seconds = wall seconds × the rig's
//! `time_scale` (1 on a real table; a fake lab may run faster, and both sides honour
//! the same scale). Safety limits (`timeouts`) are about links and stay in wall time.

use std::time::{Duration, Instant};

/// A clock started at an instant and running `scale` times faster than the wall.
#[derive(Debug, Clone, Copy)]
pub struct Clock {
    start: Instant,
    scale: f64,
}

impl Clock {
    /// A clock reading 0 now, at `scale` experiment seconds per wall second (> 0).
    pub fn start(scale: f64) -> Self {
        Self {
            start: Instant::now(),
            scale,
        }
    }

    /// Experiment seconds since the start.
    pub fn now_s(&self) -> f64 {
        self.start.elapsed().as_secs_f64() * self.scale
    }

    /// The wall-clock duration of `experiment_s` experiment seconds.
    pub fn wall(&self, experiment_s: f64) -> Duration {
        Duration::from_secs_f64((experiment_s / self.scale).max(0.0))
    }

    /// The instant the clock reads `experiment_s`.
    pub fn instant_at(&self, experiment_s: f64) -> Instant {
        self.start + self.wall(experiment_s)
    }

    /// Stops the clock for `wall` (a pause that has just lasted that long): the
    /// clock reads what it read when the pause began.
    pub fn pause(&mut self, wall: Duration) {
        self.start += wall;
    }

    /// Experiment seconds per wall second.
    pub fn scale(&self) -> f64 {
        self.scale
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn experiment_time_is_wall_time_scaled() {
        let c = Clock::start(10.0);
        // 8 experiment seconds at scale 10 are 0.8 wall seconds.
        assert_eq!(c.wall(8.0), Duration::from_millis(800));
        assert_eq!(
            c.instant_at(8.0) - c.instant_at(0.0),
            Duration::from_millis(800)
        );
        assert_eq!(c.wall(-1.0), Duration::ZERO);
        let before = c.now_s();
        std::thread::sleep(Duration::from_millis(20));
        // At least 20 ms of wall time passed: at least 0.2 experiment seconds.
        assert!(c.now_s() - before >= 0.2);
    }
}
