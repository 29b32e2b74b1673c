//! N environments stepped in lockstep in one call, with Gymnasium's autoreset modes,
//! into flat buffers that become numpy arrays of shape [N, agents, ...].

use crate::core::{EnvCore, RUNNING};
use crate::spec::{ObsKind, Spec};
use rayon::prelude::*;

/// When an ended environment starts its next episode.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Autoreset {
    /// On the next step call, which ignores that environment's actions and returns its
    /// first observation with reward 0 (Gymnasium 1.x's default, `NEXT_STEP`).
    NextStep,
    /// In the step that ended it: the observation returned is the next episode's first,
    /// the last one is kept as the final observation (Stable-Baselines3's `VecEnv`).
    SameStep,
    /// Never: an ended environment stays ended until reset (the batched multi-agent
    /// API resets explicitly).
    Off,
}

impl Autoreset {
    /// Parses `next_step`, `same_step` or `off`.
    pub fn parse(s: &str) -> Result<Self, String> {
        match s {
            "next_step" => Ok(Autoreset::NextStep),
            "same_step" => Ok(Autoreset::SameStep),
            "off" => Ok(Autoreset::Off),
            other => Err(format!(
                "autoreset `{other}` is not one of `next_step`, `same_step` or `off`"
            )),
        }
    }
}

/// The outputs of one lockstep call, flat, in environment-major order.
#[derive(Debug, Clone, Default)]
pub struct Outputs {
    /// Discrete observations [N, agents] (discrete form).
    pub obs_i: Vec<i64>,
    /// Vector observations [N, agents, F] (vector form).
    pub obs_f: Vec<f32>,
    /// Action masks [N, agents, A].
    pub masks: Vec<i8>,
    /// Rewards [N, agents].
    pub rewards: Vec<f64>,
    /// Terminated [N].
    pub terminated: Vec<bool>,
    /// Truncated [N].
    pub truncated: Vec<bool>,
    /// End codes [N]: -1 running, else the index in `EndReason::ALL`.
    pub ends: Vec<i8>,
    /// Same-step autoreset: the final observations of the environments that ended
    /// (discrete form), zero elsewhere.
    pub final_i: Vec<i64>,
    /// Same-step autoreset: the final vector observations.
    pub final_f: Vec<f32>,
}

/// N environments of one spec.
pub struct VecCore {
    envs: Vec<EnvCore>,
    autoreset: Autoreset,
    /// Per environment: it ended and starts again on the next step (next-step mode).
    pending: Vec<bool>,
    pool: Option<rayon::ThreadPool>,
    /// Iteration count (agents), actions, observation width.
    agents: usize,
    actions: usize,
    width: usize,
    obs: ObsKind,
}

/// One environment's share of the output buffers.
struct Slot<'a> {
    obs_i: &'a mut [i64],
    obs_f: &'a mut [f32],
    masks: &'a mut [i8],
    rewards: &'a mut [f64],
    terminated: &'a mut bool,
    truncated: &'a mut bool,
    end: &'a mut i8,
    final_i: &'a mut [i64],
    final_f: &'a mut [f32],
}

impl VecCore {
    /// `n` environments of `spec`, environment i facing replication
    /// `spec.replication + i` (its beetles, and its seed as the default episode stream);
    /// `threads` workers (1: the caller's thread; 0: one
    /// per core). Results do not depend on it.
    pub fn new(
        spec: &Spec,
        n: usize,
        autoreset: Autoreset,
        threads: usize,
    ) -> Result<Self, String> {
        if n == 0 {
            return Err("num_envs must be at least 1".into());
        }
        let envs = (0..n)
            .map(|i| {
                let i = u32::try_from(i).map_err(|_| "too many environments".to_string())?;
                EnvCore::new(spec, i)
            })
            .collect::<Result<Vec<_>, _>>()?;
        let pool = if threads == 1 {
            None
        } else {
            Some(
                rayon::ThreadPoolBuilder::new()
                    .num_threads(threads)
                    .build()
                    .map_err(|e| e.to_string())?,
            )
        };
        let e0 = &envs[0];
        let (agents, actions) = (e0.robots(), e0.actions());
        let width = match spec.obs {
            ObsKind::Discrete => 1,
            ObsKind::Vector => e0.vector_len(),
        };
        Ok(VecCore {
            pending: vec![false; n],
            envs,
            autoreset,
            pool,
            agents,
            actions,
            width,
            obs: spec.obs,
        })
    }

    /// The environments.
    pub fn envs(&self) -> &[EnvCore] {
        &self.envs
    }
    /// Environment `i`, mutable.
    pub fn env_mut(&mut self, i: usize) -> Option<&mut EnvCore> {
        self.envs.get_mut(i)
    }
    /// Agents per environment.
    pub fn agents(&self) -> usize {
        self.agents
    }
    /// Actions per agent.
    pub fn actions(&self) -> usize {
        self.actions
    }
    /// Entries per agent observation (1 for the discrete form).
    pub fn width(&self) -> usize {
        self.width
    }
    /// The observation form.
    pub fn obs_kind(&self) -> ObsKind {
        self.obs
    }

    fn outputs(&self) -> Outputs {
        let n = self.envs.len();
        let per = n * self.agents;
        let (wi, wf) = match self.obs {
            ObsKind::Discrete => (per, 0),
            ObsKind::Vector => (0, per * self.width),
        };
        let same = self.autoreset == Autoreset::SameStep;
        Outputs {
            obs_i: vec![0; wi],
            obs_f: vec![0.0; wf],
            masks: vec![0; per * self.actions],
            rewards: vec![0.0; per],
            terminated: vec![false; n],
            truncated: vec![false; n],
            ends: vec![RUNNING; n],
            final_i: if same { vec![0; wi] } else { Vec::new() },
            final_f: if same { vec![0.0; wf] } else { Vec::new() },
        }
    }

    /// Seeds environment i's stream with `seeds[i]` (when given) and resets every
    /// environment.
    pub fn reset(&mut self, seeds: Option<&[u64]>) -> Result<Outputs, String> {
        if let Some(s) = seeds {
            if s.len() != self.envs.len() {
                return Err(format!(
                    "{} seeds for {} environments",
                    s.len(),
                    self.envs.len()
                ));
            }
            for (e, &seed) in self.envs.iter_mut().zip(s) {
                e.seed(seed);
            }
        }
        self.pending.iter_mut().for_each(|p| *p = false);
        self.run(None)
    }

    /// One lockstep step: `actions` is [N, agents], flat.
    pub fn step(&mut self, actions: &[usize]) -> Result<Outputs, String> {
        let want = self.envs.len() * self.agents;
        if actions.len() != want {
            return Err(format!(
                "{} actions for {} environments × {} agents",
                actions.len(),
                self.envs.len(),
                self.agents
            ));
        }
        self.run(Some(actions))
    }

    fn run(&mut self, actions: Option<&[usize]>) -> Result<Outputs, String> {
        let mut out = self.outputs();
        let (agents, width, na, mode) = (self.agents, self.width, self.actions, self.autoreset);
        let slots = slots(&mut out, agents, width, na, self.obs, mode);
        let work = self
            .envs
            .iter_mut()
            .zip(self.pending.iter_mut())
            .zip(slots)
            .enumerate()
            .collect::<Vec<_>>();
        let one = |(i, ((env, pending), mut slot)): (usize, ((&mut EnvCore, &mut bool), Slot))| {
            let acts = actions.map(|a| &a[i * agents..(i + 1) * agents]);
            advance(env, pending, acts, mode, &mut slot)
                .map_err(|e| format!("environment {i}: {e}"))
        };
        let results: Vec<Result<(), String>> = match &self.pool {
            None => work.into_iter().map(one).collect(),
            Some(pool) => pool.install(|| work.into_par_iter().map(one).collect()),
        };
        results.into_iter().collect::<Result<(), String>>()?;
        Ok(out)
    }
}

/// Splits the output buffers into one slot per environment.
fn slots(
    out: &mut Outputs,
    agents: usize,
    width: usize,
    actions: usize,
    obs: ObsKind,
    mode: Autoreset,
) -> Vec<Slot<'_>> {
    let n = out.terminated.len();
    let (ci, cf) = match obs {
        ObsKind::Discrete => (agents, 0),
        ObsKind::Vector => (0, agents * width),
    };
    let same = mode == Autoreset::SameStep;
    let mut obs_i = chunks(&mut out.obs_i, ci, n);
    let mut obs_f = chunks(&mut out.obs_f, cf, n);
    let mut fin_i = chunks(&mut out.final_i, if same { ci } else { 0 }, n);
    let mut fin_f = chunks(&mut out.final_f, if same { cf } else { 0 }, n);
    let masks = out.masks.chunks_mut(agents * actions);
    let rewards = out.rewards.chunks_mut(agents);
    let flags = out
        .terminated
        .iter_mut()
        .zip(out.truncated.iter_mut())
        .zip(out.ends.iter_mut());
    masks
        .zip(rewards)
        .zip(flags)
        .map(|((m, r), ((te, tr), end))| Slot {
            obs_i: obs_i.next().expect("n chunks"),
            obs_f: obs_f.next().expect("n chunks"),
            masks: m,
            rewards: r,
            terminated: te,
            truncated: tr,
            end,
            final_i: fin_i.next().expect("n chunks"),
            final_f: fin_f.next().expect("n chunks"),
        })
        .collect()
}

/// `n` chunks of `size` (empty chunks when `size` is 0).
fn chunks<T>(v: &mut [T], size: usize, n: usize) -> Box<dyn Iterator<Item = &mut [T]> + '_> {
    if size == 0 {
        Box::new((0..n).map(|_| <&mut [T]>::default()))
    } else {
        Box::new(v.chunks_mut(size))
    }
}

/// Resets (`actions` None, or a pending next-step autoreset) or steps one environment,
/// then writes its outputs.
fn advance(
    env: &mut EnvCore,
    pending: &mut bool,
    actions: Option<&[usize]>,
    mode: Autoreset,
    slot: &mut Slot,
) -> Result<(), String> {
    let acts = match actions {
        None => {
            env.reset()?;
            write_obs(env, slot.obs_i, slot.obs_f);
            write_masks(env, slot.masks);
            return Ok(());
        }
        Some(a) => a,
    };
    if *pending {
        *pending = false;
        env.reset()?;
        write_obs(env, slot.obs_i, slot.obs_f);
        write_masks(env, slot.masks);
        return Ok(());
    }
    env.step(acts)?;
    slot.rewards.copy_from_slice(env.rewards());
    let status = env.status();
    *slot.terminated = status.is_terminated();
    *slot.truncated = status.is_truncated();
    *slot.end = env.end_code();
    let ended = !status.is_running();
    match (ended, mode) {
        (true, Autoreset::NextStep) => *pending = true,
        (true, Autoreset::SameStep) => {
            write_obs(env, slot.final_i, slot.final_f);
            env.reset()?;
        }
        _ => {}
    }
    write_obs(env, slot.obs_i, slot.obs_f);
    write_masks(env, slot.masks);
    Ok(())
}

fn write_obs(env: &EnvCore, obs_i: &mut [i64], obs_f: &mut [f32]) {
    for (k, o) in obs_i.iter_mut().enumerate() {
        *o = env.discrete(k);
    }
    if !obs_f.is_empty() {
        let w = obs_f.len() / env.robots();
        for (k, o) in obs_f.chunks_mut(w).enumerate() {
            env.vector_into(k, o);
        }
    }
}

fn write_masks(env: &EnvCore, masks: &mut [i8]) {
    let a = env.actions();
    for (k, m) in masks.chunks_mut(a).enumerate() {
        env.mask_into(k, m);
    }
}
