//! Trajectories: every control step of an episode, for replay, plots and the behaviour
//! digest. Recording is off unless asked for ([`crate::Env::set_recording`]).

use crate::beetle::Behaviour;
use brids_geom::Pose;
use serde::{Deserialize, Serialize};
use std::io::Write;

/// Which part of the iteration a frame belongs to.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum TrajPhase {
    /// The state right after `reset`.
    Start,
    /// Robots travelling, pumps off.
    Travel,
    /// Pumps on.
    Spray,
    /// The state at the end of an iteration (t_e), after the end rules ran.
    End,
}

impl TrajPhase {
    /// A short name for CSV.
    pub fn name(self) -> &'static str {
        match self {
            TrajPhase::Start => "start",
            TrajPhase::Travel => "travel",
            TrajPhase::Spray => "spray",
            TrajPhase::End => "end",
        }
    }
}

/// One robot in one frame.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct RobotFrame {
    /// Pose.
    pub pose: Pose,
    /// Pump state.
    pub pump_on: bool,
}

/// One beetle in one frame.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct BeetleFrame {
    /// Pose.
    pub pose: Pose,
    /// Behaviour state.
    pub behaviour: Behaviour,
    /// Fear level (dimensionless; +1 per shock, decays).
    pub fear: f64,
    /// Odor adaptation A (stimulus units).
    pub adaptation: f64,
}

/// One control step.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Frame {
    /// Episode time, s.
    pub time_s: f64,
    /// Iterations completed before this frame (the iteration it belongs to, 0-based).
    pub iteration: u32,
    /// Phase.
    pub phase: TrajPhase,
    /// Robots, in index order.
    pub robots: Vec<RobotFrame>,
    /// Beetles, in index order.
    pub beetles: Vec<BeetleFrame>,
}

/// A recorded episode.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Trajectory {
    /// Number of robots.
    pub n_robots: usize,
    /// Number of beetles.
    pub n_beetles: usize,
    /// The frames, in time order.
    pub frames: Vec<Frame>,
}

const FNV_OFFSET: u64 = 0xcbf2_9ce4_8422_2325;
const FNV_PRIME: u64 = 0x0000_0100_0000_01b3;

/// FNV-1a, 64 bit, fed 8 bytes at a time.
#[derive(Debug, Clone, Copy)]
pub struct Fnv1a(u64);

impl Default for Fnv1a {
    fn default() -> Self {
        Self(FNV_OFFSET)
    }
}

impl Fnv1a {
    /// Feeds the little-endian bytes of `v`.
    pub fn u64(&mut self, v: u64) {
        for b in v.to_le_bytes() {
            self.0 ^= b as u64;
            self.0 = self.0.wrapping_mul(FNV_PRIME);
        }
    }

    /// Feeds the bits of `v`.
    pub fn f64(&mut self, v: f64) {
        self.u64(v.to_bits());
    }

    /// The hash so far.
    pub fn finish(&self) -> u64 {
        self.0
    }
}

impl Trajectory {
    pub(crate) fn new(n_robots: usize, n_beetles: usize) -> Self {
        Self {
            n_robots,
            n_beetles,
            frames: Vec::new(),
        }
    }

    /// Feeds every value of every frame into `h` (the f64 bits, so any change shows).
    pub fn hash_into(&self, h: &mut Fnv1a) {
        for f in &self.frames {
            h.f64(f.time_s);
            h.u64(f.iteration as u64);
            h.u64(f.phase as u64);
            for r in &f.robots {
                h.f64(r.pose.pos.x);
                h.f64(r.pose.pos.y);
                h.f64(r.pose.heading_rad);
                h.u64(r.pump_on as u64);
            }
            for b in &f.beetles {
                h.f64(b.pose.pos.x);
                h.f64(b.pose.pos.y);
                h.f64(b.pose.heading_rad);
                h.u64(b.behaviour.code() as u64);
                h.f64(b.fear);
                h.f64(b.adaptation);
            }
        }
    }

    /// FNV-1a digest of the whole trajectory.
    pub fn digest(&self) -> u64 {
        let mut h = Fnv1a::default();
        self.hash_into(&mut h);
        h.finish()
    }

    /// Writes one CSV row per frame: `time_s,iteration,phase`, then per robot
    /// `r{k}_x_cm,r{k}_y_cm,r{k}_heading_deg,r{k}_pump`, then per beetle
    /// `b{i}_x_cm,b{i}_y_cm,b{i}_heading_deg,b{i}_state,b{i}_fear,b{i}_adaptation`.
    pub fn write_csv<W: Write>(&self, mut w: W) -> std::io::Result<()> {
        let mut header = String::from("time_s,iteration,phase");
        for k in 0..self.n_robots {
            header.push_str(&format!(",r{k}_x_cm,r{k}_y_cm,r{k}_heading_deg,r{k}_pump"));
        }
        for i in 0..self.n_beetles {
            header.push_str(&format!(
                ",b{i}_x_cm,b{i}_y_cm,b{i}_heading_deg,b{i}_state,b{i}_fear,b{i}_adaptation"
            ));
        }
        writeln!(w, "{header}")?;
        for f in &self.frames {
            write!(w, "{:.2},{},{}", f.time_s, f.iteration, f.phase.name())?;
            for r in &f.robots {
                write!(
                    w,
                    ",{:.3},{:.3},{:.2},{}",
                    r.pose.pos.x,
                    r.pose.pos.y,
                    r.pose.heading_rad.to_degrees(),
                    r.pump_on as u8
                )?;
            }
            for b in &f.beetles {
                write!(
                    w,
                    ",{:.3},{:.3},{:.2},{},{:.4},{:.4}",
                    b.pose.pos.x,
                    b.pose.pos.y,
                    b.pose.heading_rad.to_degrees(),
                    b.behaviour.name(),
                    b.fear,
                    b.adaptation
                )?;
            }
            writeln!(w)?;
        }
        Ok(())
    }
}
