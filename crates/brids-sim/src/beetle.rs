//! The beetle model v1 (docs/PAPER.md §12): behaviour states, odor perception with
//! adaptation, drive, transitions, motion, shocks, and individual traits.

use brids_env::Arena;
use brids_env::draw::{self, exp, ln, standard_normal};
use brids_geom::{Pose, Vec2, deg, trig, wrap_angle_near};
use rand::Rng;
use serde::{Deserialize, Serialize};

/// Every parameter of the beetle model, as written in `configs/beetle.toml` (section
/// `[beetle]` of a simulator config). Defaults are docs/PAPER.md §12 unless the field says
/// it was tuned (see docs/MODEL.md, change log). Rates are per second; validate with
/// [`BeetleConfig::problems`] (done by [`crate::SimConfig::validate`]).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct BeetleConfig {
    // --- stimulus -------------------------------------------------------------------
    /// Reference distance of the stimulus I = ref / max(dist, floor), cm (26: I = 1 at
    /// the middle action distance).
    pub stimulus_ref_cm: f64,
    /// Distance below which the stimulus stops growing, cm (5).
    pub stimulus_floor_cm: f64,
    /// Half angle of the odor jet around the robot's heading, degrees (15).
    pub jet_half_angle_deg: f64,
    /// Stimulus factor for a beetle outside the jet cone (0.1: some odor still drifts).
    pub off_jet_factor: f64,
    /// Whether walls between robot and beetle block the odor (true).
    pub walls_block_odor: bool,

    // --- perception -----------------------------------------------------------------
    /// Time constant of odor adaptation A, s (10; Álvarez-Salvado et al. 2018).
    pub adaptation_tau_s: f64,
    /// Half-saturation constant of the compressed signal C = I / (I + k + A) (0.5).
    pub compression_k: f64,

    // --- distance window ------------------------------------------------------------
    /// Width of the distance window beyond the preferred distance d*, cm (1.0;
    /// docs/PAPER.md §12 starts at 2, tuned in models 1.0.0 and 1.2.0 so that 29 cm is
    /// clearly worse than 26 cm).
    pub sigma_far_cm: f64,
    /// Width of the distance window inside d*, cm (2.0; docs/PAPER.md §12 starts at 6,
    /// tuned in model 1.2.0 so that 23 cm is clearly worse than 26 cm: with 6 cm they did
    /// not differ).
    pub sigma_near_cm: f64,

    // --- transition rates -------------------------------------------------------------
    /// Idle/Explore → Follow rate per unit drive F, 1/s (2.5; docs/PAPER.md §12 starts at
    /// 0.6, tuned in model 1.0.0: the operator succeeded in too few episodes).
    pub follow_gain_per_s: f64,
    /// Idle → Explore rate, 1/s (1/60).
    pub explore_rate_per_s: f64,
    /// Explore → Idle rate, 1/s (1/30).
    pub explore_end_rate_per_s: f64,
    /// Idle → Hidden rate at zero odor, 1/s (1/400; multiplied by 1 − C; docs/PAPER.md §12
    /// starts at 1/150, tuned in model 1.2.0 to win back the operator's success lost to the
    /// narrower distance window without helping careless policies).
    pub hide_rate_per_s: f64,
    /// Hidden → Idle: rate (1/τ_wake)(1 + gain · C); this is the gain (2).
    pub wake_odor_gain: f64,
    /// Follow → Idle base rate, 1/s (1/80).
    pub follow_end_rate_per_s: f64,
    /// Follow → Idle extra rate when the source is off the beetle's heading,
    /// multiplied by (1 − f_θ), 1/s (0.2).
    pub follow_lose_rate_per_s: f64,
    /// Follow → Idle extra rate while no pump is on (the source is gone), 1/s (0.02: a
    /// follower walks on through the robots' travel; tuned in model 1.0.0 from 0.2)
    /// [reconstruction; not in docs/PAPER.md §12's first model].
    pub follow_no_source_rate_per_s: f64,

    // --- motion -----------------------------------------------------------------------
    /// Follow: steering gain in ψ += gain · sin β · dt, rad/s (0.7).
    pub follow_turn_gain_rad_s: f64,
    /// Follow: heading noise, rad/√s (0.25).
    pub follow_heading_noise_rad: f64,
    /// Follow: walking speed, cm/s (2).
    pub follow_speed_cm_s: f64,
    /// Explore: heading noise, rad/√s (0.6).
    pub explore_heading_noise_rad: f64,
    /// Explore: walking speed, cm/s (1).
    pub explore_speed_cm_s: f64,
    /// Flee: running speed, cm/s (4).
    pub flee_speed_cm_s: f64,
    /// Flee: mean duration (exponential), s (8).
    pub flee_mean_s: f64,
    /// Flee: heading noise, rad/√s (0.25) [reconstruction].
    pub flee_heading_noise_rad: f64,
    /// Body radius for wall contact, cm (2.5: a stag beetle is about 5 cm long).
    pub body_radius_cm: f64,

    // --- shocks -----------------------------------------------------------------------
    /// Fear added by one shock (3; docs/PAPER.md §12 starts at 1, tuned in model 1.0.0: a
    /// shocked beetle shuns odor for minutes, which separates careless policies from
    /// careful ones).
    pub fear_per_shock: f64,
    /// Fear decay time constant, s (120).
    pub fear_tau_s: f64,
    /// Probability of fleeing after a shock is this × (0.5 + bold) (0.6).
    pub flee_prob_scale: f64,
    /// Freeze duration scale, s: 60 · LogNormal(0, σ) · (offset − bold) (60).
    pub freeze_scale_s: f64,
    /// σ of the freeze duration's log-normal factor (0.8).
    pub freeze_log_sd: f64,
    /// Offset in the freeze duration's (offset − bold) factor (1.5).
    pub freeze_bold_offset: f64,
    /// Probability that Freeze ends in Hidden rather than Idle (0.5).
    pub freeze_to_hidden_prob: f64,

    // --- individual traits ------------------------------------------------------------
    /// Probability that a beetle is motivated (follows odor at all) (0.82).
    pub motivated_prob: f64,
    /// ρ_ind of a motivated beetle ~ Beta(a, b): a (6).
    pub rho_beta_a: f64,
    /// ρ_ind of a motivated beetle ~ Beta(a, b): b (2).
    pub rho_beta_b: f64,
    /// ρ_ind of an unmotivated beetle ~ U(0, this) (0.02).
    pub rho_unmotivated_max: f64,
    /// Median of τ_wake, s (10; docs/PAPER.md §12 starts at 45, tuned in models 1.0.0 and
    /// 1.2.0: long hiding spells ended too many episodes by exhaustion).
    pub tau_wake_median_s: f64,
    /// σ of τ_wake's log-normal factor (0.5).
    pub tau_wake_log_sd: f64,
    /// Median of κ, the angular sharpness in f_θ = exp(κ (cos β − 1)) (1.2;
    /// docs/PAPER.md §12 starts at 2.3, tuned in models 1.0.0 and 1.2.0: beetles facing a
    /// wall, with only side points feasible, hardly ever turned).
    pub kappa_median: f64,
    /// σ of κ's log-normal factor (0.25).
    pub kappa_log_sd: f64,
    /// Mean of the preferred distance d*, cm (26).
    pub d_star_mean_cm: f64,
    /// Standard deviation of d*, cm (1.0; docs/PAPER.md §12 starts at 2.5, tuned in model
    /// 1.2.0: with a wide spread no single distance is best for most beetles, so the
    /// distance mattered little).
    pub d_star_sd_cm: f64,
    /// Probability that a beetle starts an episode Hidden (else Idle) (0.5).
    pub start_hidden_prob: f64,
}

impl Default for BeetleConfig {
    fn default() -> Self {
        Self {
            stimulus_ref_cm: 26.0,
            stimulus_floor_cm: 5.0,
            jet_half_angle_deg: 15.0,
            off_jet_factor: 0.1,
            walls_block_odor: true,
            adaptation_tau_s: 10.0,
            compression_k: 0.5,
            sigma_far_cm: 1.0,
            sigma_near_cm: 2.0,
            follow_gain_per_s: 2.5,
            explore_rate_per_s: 1.0 / 60.0,
            explore_end_rate_per_s: 1.0 / 30.0,
            hide_rate_per_s: 1.0 / 400.0,
            wake_odor_gain: 2.0,
            follow_end_rate_per_s: 1.0 / 80.0,
            follow_lose_rate_per_s: 0.2,
            follow_no_source_rate_per_s: 0.02,
            follow_turn_gain_rad_s: 0.7,
            follow_heading_noise_rad: 0.25,
            follow_speed_cm_s: 2.0,
            explore_heading_noise_rad: 0.6,
            explore_speed_cm_s: 1.0,
            flee_speed_cm_s: 4.0,
            flee_mean_s: 8.0,
            flee_heading_noise_rad: 0.25,
            body_radius_cm: 2.5,
            fear_per_shock: 3.0,
            fear_tau_s: 120.0,
            flee_prob_scale: 0.6,
            freeze_scale_s: 60.0,
            freeze_log_sd: 0.8,
            freeze_bold_offset: 1.5,
            freeze_to_hidden_prob: 0.5,
            motivated_prob: 0.82,
            rho_beta_a: 6.0,
            rho_beta_b: 2.0,
            rho_unmotivated_max: 0.02,
            tau_wake_median_s: 10.0,
            tau_wake_log_sd: 0.5,
            kappa_median: 1.2,
            kappa_log_sd: 0.25,
            d_star_mean_cm: 26.0,
            d_star_sd_cm: 1.0,
            start_hidden_prob: 0.5,
        }
    }
}

impl BeetleConfig {
    /// Every problem with these values, each naming its field (prefixed by `prefix`).
    pub fn problems(&self, prefix: &str) -> Vec<String> {
        let mut out = Vec::new();
        let positive = [
            ("stimulus_ref_cm", self.stimulus_ref_cm),
            ("stimulus_floor_cm", self.stimulus_floor_cm),
            ("adaptation_tau_s", self.adaptation_tau_s),
            ("compression_k", self.compression_k),
            ("sigma_far_cm", self.sigma_far_cm),
            ("sigma_near_cm", self.sigma_near_cm),
            ("flee_mean_s", self.flee_mean_s),
            ("body_radius_cm", self.body_radius_cm),
            ("fear_tau_s", self.fear_tau_s),
            ("rho_beta_a", self.rho_beta_a),
            ("rho_beta_b", self.rho_beta_b),
            ("tau_wake_median_s", self.tau_wake_median_s),
            ("kappa_median", self.kappa_median),
            ("d_star_mean_cm", self.d_star_mean_cm),
        ];
        for (name, v) in positive {
            if !(v.is_finite() && v > 0.0) {
                out.push(format!("{prefix}{name}: must be finite and > 0 (got {v})"));
            }
        }
        let non_negative = [
            ("follow_gain_per_s", self.follow_gain_per_s),
            ("explore_rate_per_s", self.explore_rate_per_s),
            ("explore_end_rate_per_s", self.explore_end_rate_per_s),
            ("hide_rate_per_s", self.hide_rate_per_s),
            ("wake_odor_gain", self.wake_odor_gain),
            ("follow_end_rate_per_s", self.follow_end_rate_per_s),
            ("follow_lose_rate_per_s", self.follow_lose_rate_per_s),
            (
                "follow_no_source_rate_per_s",
                self.follow_no_source_rate_per_s,
            ),
            ("follow_turn_gain_rad_s", self.follow_turn_gain_rad_s),
            ("follow_heading_noise_rad", self.follow_heading_noise_rad),
            ("follow_speed_cm_s", self.follow_speed_cm_s),
            ("explore_heading_noise_rad", self.explore_heading_noise_rad),
            ("explore_speed_cm_s", self.explore_speed_cm_s),
            ("flee_speed_cm_s", self.flee_speed_cm_s),
            ("flee_heading_noise_rad", self.flee_heading_noise_rad),
            ("fear_per_shock", self.fear_per_shock),
            ("freeze_scale_s", self.freeze_scale_s),
            ("freeze_log_sd", self.freeze_log_sd),
            ("rho_unmotivated_max", self.rho_unmotivated_max),
            ("tau_wake_log_sd", self.tau_wake_log_sd),
            ("kappa_log_sd", self.kappa_log_sd),
            ("d_star_sd_cm", self.d_star_sd_cm),
        ];
        for (name, v) in non_negative {
            if !(v.is_finite() && v >= 0.0) {
                out.push(format!("{prefix}{name}: must be finite and ≥ 0 (got {v})"));
            }
        }
        let probability = [
            ("off_jet_factor", self.off_jet_factor),
            ("freeze_to_hidden_prob", self.freeze_to_hidden_prob),
            ("motivated_prob", self.motivated_prob),
            ("start_hidden_prob", self.start_hidden_prob),
        ];
        for (name, v) in probability {
            if !(0.0..=1.0).contains(&v) {
                out.push(format!("{prefix}{name}: must be in [0, 1] (got {v})"));
            }
        }
        if !(self.jet_half_angle_deg.is_finite()
            && self.jet_half_angle_deg > 0.0
            && self.jet_half_angle_deg <= 180.0)
        {
            out.push(format!(
                "{prefix}jet_half_angle_deg: must be in (0, 180] (got {})",
                self.jet_half_angle_deg
            ));
        }
        if !(self.flee_prob_scale.is_finite()
            && self.flee_prob_scale >= 0.0
            && self.flee_prob_scale * 1.5 <= 1.0)
        {
            out.push(format!(
                "{prefix}flee_prob_scale: must be in [0, 2/3] so that scale · (0.5 + bold) ≤ 1 (got {})",
                self.flee_prob_scale
            ));
        }
        if !(self.freeze_bold_offset.is_finite() && self.freeze_bold_offset >= 1.0) {
            out.push(format!(
                "{prefix}freeze_bold_offset: must be ≥ 1 so that freezes last ≥ 0 s (got {})",
                self.freeze_bold_offset
            ));
        }
        out
    }
}

/// Validated beetle parameters (read the values through `Deref` to [`BeetleConfig`]).
#[derive(Debug, Clone, PartialEq, Default, Serialize)]
pub struct BeetleParams(BeetleConfig);

impl std::ops::Deref for BeetleParams {
    type Target = BeetleConfig;
    fn deref(&self) -> &BeetleConfig {
        &self.0
    }
}

impl BeetleParams {
    /// Validates `config`; the problems list names every bad field.
    pub fn new(config: BeetleConfig) -> Result<Self, Vec<String>> {
        let p = config.problems("beetle.");
        if p.is_empty() {
            Ok(Self(config))
        } else {
            Err(p)
        }
    }

    /// The underlying values.
    pub fn config(&self) -> &BeetleConfig {
        &self.0
    }
}

/// One beetle's individual traits, drawn once per beetle (an experiment draws its four
/// beetles from its seed and keeps them across episodes).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct BeetleTraits {
    /// Whether it follows odor at all.
    pub motivated: bool,
    /// Individual responsiveness ρ_ind in [0, 1].
    pub rho: f64,
    /// Wake-up time constant τ_wake, s.
    pub tau_wake_s: f64,
    /// Angular sharpness κ of f_θ = exp(κ (cos β − 1)).
    pub kappa: f64,
    /// Boldness in [0, 1]: bold beetles flee more and freeze shorter.
    pub bold: f64,
    /// Preferred distance d* to the odor source, cm.
    pub d_star_cm: f64,
}

fn lognormal_factor<R: Rng + ?Sized>(sd: f64, rng: &mut R) -> f64 {
    exp(sd * standard_normal(rng))
}

impl BeetleTraits {
    /// Draws traits from `rng` (docs/PAPER.md §12: motivated ~ Bernoulli, ρ ~ Beta or
    /// U(0, ε), τ_wake and κ log-normal around their medians, bold ~ U(0, 1), d* ~ N).
    pub fn draw<R: Rng + ?Sized>(params: &BeetleParams, rng: &mut R) -> Self {
        let p = params.config();
        let motivated = rng.random::<f64>() < p.motivated_prob;
        let rho = if motivated {
            // Both shapes are validated > 0.
            draw::beta(p.rho_beta_a, p.rho_beta_b, rng)
        } else {
            rng.random::<f64>() * p.rho_unmotivated_max
        };
        let tau_wake_s = p.tau_wake_median_s * lognormal_factor(p.tau_wake_log_sd, rng);
        let kappa = p.kappa_median * lognormal_factor(p.kappa_log_sd, rng);
        let bold = rng.random::<f64>();
        let z = standard_normal(rng);
        // d* below 1 cm would make no physical sense (the bodies touch at 6.5 cm).
        let d_star_cm = (p.d_star_mean_cm + p.d_star_sd_cm * z).max(1.0);
        Self {
            motivated,
            rho,
            tau_wake_s,
            kappa,
            bold,
            d_star_cm,
        }
    }

    /// The traits of a typical beetle: motivated, ρ at the Beta mean, τ_wake, κ and d* at
    /// their medians, bold = 0.5. Handy for tests and demonstrations.
    pub fn typical(params: &BeetleParams) -> Self {
        let p = params.config();
        Self {
            motivated: true,
            rho: p.rho_beta_a / (p.rho_beta_a + p.rho_beta_b),
            tau_wake_s: p.tau_wake_median_s,
            kappa: p.kappa_median,
            bold: 0.5,
            d_star_cm: p.d_star_mean_cm,
        }
    }
}

/// The beetle's behaviour state (docs/PAPER.md §12).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum Behaviour {
    /// Antennae withdrawn: does not move and does not react.
    Hidden,
    /// Awake, standing.
    Idle,
    /// Random walk.
    Explore,
    /// Walking toward an odor source.
    Follow,
    /// Running away after a shock.
    Flee,
    /// Motionless after a shock.
    Freeze,
}

impl Behaviour {
    /// A short name for records.
    pub fn name(self) -> &'static str {
        match self {
            Behaviour::Hidden => "hidden",
            Behaviour::Idle => "idle",
            Behaviour::Explore => "explore",
            Behaviour::Follow => "follow",
            Behaviour::Flee => "flee",
            Behaviour::Freeze => "freeze",
        }
    }

    /// A small integer code (0 Hidden … 5 Freeze), for digests and plots.
    pub fn code(self) -> u8 {
        self as u8
    }
}

/// What a beetle senses of one robot at one instant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Source {
    pub pos: Vec2,
    /// Unit vector along the jet (the robot's heading).
    pub jet_dir: Vec2,
    pub pump_on: bool,
}

/// What a beetle perceives of one source, from the geometry alone: `None` when a wall
/// blocks the odor, else the stimulus I_k (cone factor included), the bearing factor fθ
/// and the distance factor w_d (docs/PAPER.md §12).
type Percept = Option<(f64, f64, f64)>;

/// The last [`Percept`] of each of the first `MEMO_SOURCES` sources, with the bits of
/// the beetle's pose and the source's position and jet it was computed from. A beetle
/// standing still near robots standing still (most spray steps) perceives the same
/// again: the memo gives it back without two `exp`, a square root and three divisions
/// per source. A cache, not state: every memo compares equal, and the results are the
/// bits a fresh computation gives.
#[derive(Debug, Clone, Default)]
pub(crate) struct PerceptMemo([Option<([u64; 7], Percept)>; MEMO_SOURCES]);

const MEMO_SOURCES: usize = 4;

impl PartialEq for PerceptMemo {
    fn eq(&self, _: &Self) -> bool {
        true
    }
}

/// The exact bits a percept depends on (besides the beetle's traits and the
/// configuration, which a beetle keeps for life).
fn percept_key(pose: &Pose, s: &Source) -> [u64; 7] {
    [
        pose.pos.x.to_bits(),
        pose.pos.y.to_bits(),
        pose.heading_rad.to_bits(),
        s.pos.x.to_bits(),
        s.pos.y.to_bits(),
        s.jet_dir.x.to_bits(),
        s.jet_dir.y.to_bits(),
    ]
}

/// A living beetle.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Beetle {
    pub pose: Pose,
    pub state: Behaviour,
    pub traits: BeetleTraits,
    /// Odor adaptation A.
    pub adaptation: f64,
    pub fear: f64,
    /// Time left in Flee or Freeze, s.
    pub timer_s: f64,
    /// Heading of a flight, radians.
    pub flee_heading_rad: f64,
    /// The robot being followed.
    pub followed: Option<usize>,
    /// The last percept of each source (a cache; see [`PerceptMemo`]).
    memo: PerceptMemo,
}

impl Beetle {
    pub fn new<R: Rng + ?Sized>(
        pose: Pose,
        traits: BeetleTraits,
        params: &BeetleConfig,
        rng: &mut R,
    ) -> Self {
        let hidden = rng.random::<f64>() < params.start_hidden_prob;
        Self {
            pose,
            state: if hidden {
                Behaviour::Hidden
            } else {
                Behaviour::Idle
            },
            traits,
            adaptation: 0.0,
            fear: 0.0,
            timer_s: 0.0,
            flee_heading_rad: 0.0,
            followed: None,
            memo: PerceptMemo::default(),
        }
    }

    /// A robot's body touched the beetle (docs/PAPER.md §12, "Shock").
    pub fn shock<R: Rng + ?Sized>(&mut self, robot_pos: Vec2, p: &BeetleConfig, rng: &mut R) {
        self.fear += p.fear_per_shock;
        self.followed = None;
        let flee_p = p.flee_prob_scale * (0.5 + self.traits.bold);
        if rng.random::<f64>() < flee_p {
            self.state = Behaviour::Flee;
            let away = self.pose.pos - robot_pos;
            self.flee_heading_rad = if away.norm_sq() > 1e-12 {
                away.angle()
            } else {
                self.pose.heading_rad + std::f64::consts::PI
            };
            self.pose.heading_rad = self.flee_heading_rad;
            let u: f64 = rng.random::<f64>();
            self.timer_s = -p.flee_mean_s * ln(1.0 - u);
        } else {
            self.state = Behaviour::Freeze;
            self.timer_s = p.freeze_scale_s
                * lognormal_factor(p.freeze_log_sd, rng)
                * (p.freeze_bold_offset - self.traits.bold);
        }
    }

    /// Advances the beetle by `dt` seconds under the odor of `sources`.
    pub fn step<R: Rng + ?Sized>(
        &mut self,
        p: &BeetleConfig,
        arena: &Arena,
        sources: &[Source],
        dt: f64,
        rng: &mut R,
    ) {
        // Perception: stimulus per robot, adaptation on the total (docs/PAPER.md §12).
        // Computed at the first pump that is on (most steps have none).
        let mut i_total = 0.0;
        let mut best_f = 0.0;
        let mut best_k = None;
        let mut best_ftheta = 0.0;
        let mut followed_ftheta = None;
        let mut any_on = false;
        // Whether the followed robot's odor reaches the beetle this step.
        let mut followed_perceived = false;
        // exp(−0) = 1 exactly: skip the call for a beetle without fear.
        let fear_factor = if self.fear == 0.0 {
            1.0
        } else {
            exp(-self.fear)
        };
        // The jet's half-angle cosine and the heading's unit vector, when a percept
        // has to be computed.
        let mut fixed = None;
        for (k, s) in sources.iter().enumerate() {
            if !s.pump_on {
                continue;
            }
            any_on = true;
            let Some((i_k, ftheta, wd)) = self.percept(k, s, p, arena, &mut fixed) else {
                continue;
            };
            i_total += i_k;
            let c_k = i_k / (i_k + p.compression_k + self.adaptation);
            let f = c_k * wd * ftheta * self.traits.rho * fear_factor;
            if f > best_f {
                best_f = f;
                best_k = Some(k);
                best_ftheta = ftheta;
            }
            if self.followed == Some(k) {
                followed_ftheta = Some(ftheta);
                followed_perceived = true;
            }
        }
        let c_total = i_total / (i_total + p.compression_k + self.adaptation);
        self.adaptation += (i_total - self.adaptation) / p.adaptation_tau_s * dt;
        if self.fear != 0.0 {
            self.fear *= exp(-dt / p.fear_tau_s);
        }

        // Transitions (competing exponential risks over dt).
        use Behaviour::*;
        match self.state {
            Hidden => {
                let r = (1.0 + p.wake_odor_gain * c_total) / self.traits.tau_wake_s;
                if rng.random::<f64>() < 1.0 - exp(-r * dt) {
                    self.state = Idle;
                }
            }
            Idle | Explore => {
                let r_follow = p.follow_gain_per_s * best_f;
                let (r_other, other) = if self.state == Idle {
                    (p.explore_rate_per_s, Explore)
                } else {
                    (p.explore_end_rate_per_s, Idle)
                };
                let r_hide = if self.state == Idle {
                    p.hide_rate_per_s * (1.0 - c_total)
                } else {
                    0.0
                };
                let total = r_follow + r_other + r_hide;
                if total > 0.0 && rng.random::<f64>() < 1.0 - exp(-total * dt) {
                    let u = rng.random::<f64>() * total;
                    if u < r_follow {
                        self.state = Follow;
                        self.followed = best_k;
                    } else if u < r_follow + r_other {
                        self.state = other;
                    } else {
                        self.state = Hidden;
                    }
                }
            }
            Follow => {
                // Follow the strongest drive when there is one; keep the old source else.
                if best_k.is_some() {
                    self.followed = best_k;
                    followed_ftheta = Some(best_ftheta);
                    followed_perceived = true;
                }
                let lose = match (any_on, followed_ftheta) {
                    (true, Some(ft)) => p.follow_lose_rate_per_s * (1.0 - ft),
                    (true, None) => p.follow_lose_rate_per_s,
                    (false, _) => p.follow_no_source_rate_per_s,
                };
                let r = p.follow_end_rate_per_s + lose;
                if rng.random::<f64>() < 1.0 - exp(-r * dt) {
                    self.state = Idle;
                    self.followed = None;
                }
            }
            Flee | Freeze => {
                self.timer_s -= dt;
                if self.timer_s <= 0.0 {
                    self.timer_s = 0.0;
                    self.state =
                        if self.state == Freeze && rng.random::<f64>() < p.freeze_to_hidden_prob {
                            Hidden
                        } else {
                            Idle
                        };
                }
            }
        }

        // Motion.
        let sqrt_dt = dt.sqrt();
        let speed = match self.state {
            Follow => {
                // Steer toward the followed source only while its odor reaches the beetle;
                // otherwise walk on (persistence).
                let mut turn = 0.0;
                if followed_perceived {
                    if let Some(s) = self.followed.and_then(|k| sources.get(k)) {
                        // sin of the bearing: the cross product of heading and direction.
                        let to = s.pos - self.pose.pos;
                        let d = to.norm_plain();
                        let sin_beta = if d > 1e-9 {
                            self.pose.forward().cross(to) / d
                        } else {
                            0.0
                        };
                        turn = p.follow_turn_gain_rad_s * sin_beta;
                    }
                }
                let z = standard_normal(rng);
                self.pose.heading_rad = wrap_angle_near(
                    self.pose.heading_rad + turn * dt + p.follow_heading_noise_rad * sqrt_dt * z,
                );
                p.follow_speed_cm_s
            }
            Explore => {
                let z = standard_normal(rng);
                self.pose.heading_rad = wrap_angle_near(
                    self.pose.heading_rad + p.explore_heading_noise_rad * sqrt_dt * z,
                );
                p.explore_speed_cm_s
            }
            Flee => {
                let z = standard_normal(rng);
                self.pose.heading_rad =
                    wrap_angle_near(self.pose.heading_rad + p.flee_heading_noise_rad * sqrt_dt * z);
                p.flee_speed_cm_s
            }
            Idle | Hidden | Freeze => 0.0,
        };
        if speed > 0.0 {
            self.walk(speed * dt, p.body_radius_cm, arena);
        }
    }

    /// What the beetle perceives of source `k`, `s` ([`Percept`]), from its memo when
    /// nothing it depends on has changed. `fixed` holds (cos of the jet's half-angle,
    /// the heading's unit vector) once a percept has needed them in this step.
    fn percept(
        &mut self,
        k: usize,
        s: &Source,
        p: &BeetleConfig,
        arena: &Arena,
        fixed: &mut Option<(f64, Vec2)>,
    ) -> Percept {
        let key = percept_key(&self.pose, s);
        if let Some(Some((seen, percept))) = self.memo.0.get(k) {
            if *seen == key {
                return *percept;
            }
        }
        let (cos_jet, forward) = *fixed
            .get_or_insert_with(|| (trig::cos(deg(p.jet_half_angle_deg)), self.pose.forward()));
        let percept = self.perceive(s, p, arena, cos_jet, forward);
        if let Some(slot) = self.memo.0.get_mut(k) {
            *slot = Some((key, percept));
        }
        percept
    }

    /// [`Percept`] of source `s` computed afresh; `forward` is the heading's unit vector.
    fn perceive(
        &self,
        s: &Source,
        p: &BeetleConfig,
        arena: &Arena,
        cos_jet: f64,
        forward: Vec2,
    ) -> Percept {
        let to_beetle = self.pose.pos - s.pos;
        let dist = to_beetle.norm_plain();
        if p.walls_block_odor && arena.crosses_wall(s.pos, self.pose.pos).is_some() {
            return None;
        }
        let cos_off = if dist > 1e-9 {
            to_beetle.dot(s.jet_dir) / dist
        } else {
            1.0
        };
        let cone = if cos_off >= cos_jet {
            1.0
        } else {
            p.off_jet_factor
        };
        let i_k = p.stimulus_ref_cm / dist.max(p.stimulus_floor_cm) * cone;
        // cos of the bearing of the robot from the beetle's heading.
        let cos_beta = if dist > 1e-9 {
            -to_beetle.dot(forward) / dist
        } else {
            1.0
        };
        let ftheta = exp(self.traits.kappa * (cos_beta - 1.0));
        let sigma = if dist > self.traits.d_star_cm {
            p.sigma_far_cm
        } else {
            p.sigma_near_cm
        };
        let z = (dist - self.traits.d_star_cm) / sigma;
        let wd = exp(-0.5 * z * z);
        Some((i_k, ftheta, wd))
    }

    /// Moves `dist` cm along the heading; a wall in the way reflects the heading and the
    /// beetle stays where it was for this step ("walls block and reflect").
    fn walk(&mut self, dist: f64, radius: f64, arena: &Arena) {
        let next = self.pose.pos + self.pose.forward() * dist;
        // Only walls whose bounding box, grown by the radius, overlaps the step's can
        // be within `radius` of `next` or cross the step (the slack is far above the
        // exact tests' rounding and `segments_intersect`'s 1e-12): the rest are
        // skipped, with the same outcome as testing them.
        let grow = radius.max(0.0) + 1e-6;
        let p = self.pose.pos;
        for w in arena.walls() {
            if p.x.max(next.x) < w.a.x.min(w.b.x) - grow
                || p.x.min(next.x) > w.a.x.max(w.b.x) + grow
                || p.y.max(next.y) < w.a.y.min(w.b.y) - grow
                || p.y.min(next.y) > w.a.y.max(w.b.y) + grow
            {
                continue;
            }
            let d_next = w.distance(next);
            if d_next < radius || brids_geom::segments_intersect(self.pose.pos, next, w.a, w.b) {
                // Only walls we approach block (a beetle already touching may walk away).
                if d_next < w.distance(self.pose.pos) || d_next < 1e-9 {
                    let wall_dir = (w.b - w.a).angle();
                    self.pose.heading_rad = wrap_angle_near(2.0 * wall_dir - self.pose.heading_rad);
                    return;
                }
            }
        }
        self.pose.pos = next;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use brids_geom::wrap_angle;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    #[test]
    fn trait_distributions_match_spec_moments() {
        let params = BeetleParams::default();
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let n = 20_000;
        let draws: Vec<_> = (0..n)
            .map(|_| BeetleTraits::draw(&params, &mut rng))
            .collect();
        let mot = draws.iter().filter(|t| t.motivated).count() as f64 / n as f64;
        // Bernoulli(0.82): se = √(0.82 · 0.18 / 20000) ≈ 0.0027; allow 4 se.
        assert!((mot - 0.82).abs() < 0.011, "{mot}");
        let rho_m: Vec<f64> = draws
            .iter()
            .filter(|t| t.motivated)
            .map(|t| t.rho)
            .collect();
        let mean = rho_m.iter().sum::<f64>() / rho_m.len() as f64;
        // Beta(6, 2) mean 6/8 = 0.75, sd √(12/(64·9)) ≈ 0.144; se ≈ 0.0011.
        assert!((mean - 0.75).abs() < 0.006, "{mean}");
        assert!(draws.iter().filter(|t| !t.motivated).all(|t| t.rho <= 0.02));
        // Median of the log-normal τ_wake: the default 10 s (σ 0.5: the sample median's
        // relative se ≈ 1.2533 · 0.5 / √20000 ≈ 0.0044; allow 0.03).
        let mut tw: Vec<f64> = draws.iter().map(|t| t.tau_wake_s).collect();
        tw.sort_by(f64::total_cmp);
        assert!((tw[n / 2] / 10.0 - 1.0).abs() < 0.03, "{}", tw[n / 2]);
        // d* ~ N(26, 1.0²): mean se 0.007, sd se 0.005; allow 0.05.
        let ds = draws.iter().map(|t| t.d_star_cm).sum::<f64>() / n as f64;
        assert!((ds - 26.0).abs() < 0.05, "{ds}");
        let var = draws
            .iter()
            .map(|t| (t.d_star_cm - ds).powi(2))
            .sum::<f64>()
            / (n - 1) as f64;
        assert!((var.sqrt() - 1.0).abs() < 0.05, "{}", var.sqrt());
    }

    #[test]
    fn defaults_validate_and_bad_values_are_named() {
        assert!(BeetleParams::new(BeetleConfig::default()).is_ok());
        let bad = BeetleConfig {
            adaptation_tau_s: 0.0,
            motivated_prob: 1.5,
            flee_prob_scale: 0.9,
            ..BeetleConfig::default()
        };
        let p = BeetleParams::new(bad).unwrap_err().join("\n");
        assert!(p.contains("beetle.adaptation_tau_s"), "{p}");
        assert!(p.contains("beetle.motivated_prob"), "{p}");
        assert!(p.contains("beetle.flee_prob_scale"), "{p}");
    }

    fn idle_beetle(pose: Pose) -> Beetle {
        let params = BeetleParams::default();
        Beetle {
            pose,
            state: Behaviour::Idle,
            traits: BeetleTraits::typical(&params),
            adaptation: 0.0,
            fear: 0.0,
            timer_s: 0.0,
            flee_heading_rad: 0.0,
            followed: None,
            memo: PerceptMemo::default(),
        }
    }

    #[test]
    fn a_jet_ahead_at_d_star_draws_the_beetle_and_one_behind_does_not() {
        let arena = Arena::v1();
        let p = BeetleConfig::default();
        // Beetle at (30, 20) heading +x; robot 26 cm ahead aiming back at it.
        let ahead = [Source {
            pos: Vec2::new(56.0 - 0.5, 20.0),
            jet_dir: Vec2::new(-1.0, 0.0),
            pump_on: true,
        }];
        let behind = [Source {
            pos: Vec2::new(4.5, 20.0),
            jet_dir: Vec2::new(1.0, 0.0),
            pump_on: true,
        }];
        let mut followed_ahead = 0;
        let mut followed_behind = 0;
        for seed in 0..200 {
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            let mut b = idle_beetle(Pose::new(30.0, 20.0, 0.0));
            for _ in 0..16 {
                b.step(&p, &arena, &ahead, 0.5, &mut rng);
            }
            followed_ahead += (b.pose.pos.x > 33.0) as u32;
            let mut b = idle_beetle(Pose::new(30.0, 20.0, 0.0));
            for _ in 0..16 {
                b.step(&p, &arena, &behind, 0.5, &mut rng);
            }
            followed_behind += (b.pose.pos.x < 27.0) as u32;
        }
        // Ahead: F ≈ C · w_d · 1 · 0.75 ≈ 0.4 → rate ≈ 0.5/s; P(follow within 8 s) > 0.9.
        assert!(followed_ahead > 120, "{followed_ahead}");
        // Behind: f_θ = exp(1.5 · (−2)) ≈ 0.05, so F is ~20× smaller.
        assert!(followed_behind < 20, "{followed_behind}");
    }

    #[test]
    fn walls_reflect() {
        let arena = Arena::v1();
        // Heading straight into the left wall at x = 0 from x = 3 (radius 2.5).
        let mut b = idle_beetle(Pose::new(3.0, 20.0, std::f64::consts::PI));
        b.walk(1.0, 2.5, &arena);
        assert_eq!(b.pose.pos, Vec2::new(3.0, 20.0));
        // Reflected about the vertical wall: heading π → 2·(π/2) − π = 0 (or its wrap).
        assert!(
            wrap_angle(b.pose.heading_rad).abs() < 1e-9,
            "{}",
            b.pose.heading_rad
        );
        b.walk(1.0, 2.5, &arena);
        assert!((b.pose.pos.x - 4.0).abs() < 1e-9);
    }

    #[test]
    fn shock_makes_flee_or_freeze_and_adds_fear() {
        let p = BeetleConfig::default();
        let mut flee = 0;
        for seed in 0..400 {
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            let mut b = idle_beetle(Pose::new(30.0, 20.0, 0.0));
            b.shock(Vec2::new(25.0, 20.0), &p, &mut rng);
            assert_eq!(b.fear, 3.0);
            match b.state {
                Behaviour::Flee => {
                    flee += 1;
                    // Away from the robot at (25, 20): heading 0.
                    assert!(b.pose.heading_rad.abs() < 1e-9);
                }
                Behaviour::Freeze => assert!(b.timer_s > 0.0),
                s => panic!("{s:?}"),
            }
        }
        // bold = 0.5: P(flee) = 0.6 · (0.5 + 0.5) = 0.6; se ≈ 0.0245 for 400.
        assert!((flee as f64 / 400.0 - 0.6).abs() < 0.08, "{flee}");
    }
}
