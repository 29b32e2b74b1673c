//! The Python binding of brids: the native module `brids._native` under the `brids`
//! package (python/, built by maturin; docs/PYTHON.md). It holds no rule of its own: the
//! world is brids-lab's replication of the simulator (brids-env's `Environment`), the
//! rewards are brids-learn's models, the seeds brids-lab's, the frames the lab's SVG.
//! Python adds only the PettingZoo and Gymnasium shapes around it.
//!
//! pyo3's generated glue needs no `unsafe` of ours.
#![forbid(unsafe_code)]

pub mod batch;
pub mod core;
pub mod render;
pub mod spec;

use batch::{Autoreset, Outputs, VecCore};
use brids_env::{Actor, EndReason};
use brids_lab::seeds;
use numpy::{PyArray1, PyArrayMethods, PyReadonlyArrayDyn, PyUntypedArrayMethods};
use pyo3::exceptions::{PyIndexError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use spec::{ObsKind, Spec, SpecArgs};

fn err(e: String) -> PyErr {
    PyValueError::new_err(e)
}

/// N environments of one preset, stepped in lockstep (N = 1 for the single forms).
#[pyclass(module = "brids._native", unsendable)]
pub struct Batch {
    core: VecCore,
    spec: Spec,
}

impl Batch {
    fn env(&self, i: usize) -> PyResult<&core::EnvCore> {
        self.core
            .envs()
            .get(i)
            .ok_or_else(|| PyIndexError::new_err(format!("no environment {i}")))
    }

    fn env_mut(&mut self, i: usize) -> PyResult<&mut core::EnvCore> {
        self.core
            .env_mut(i)
            .ok_or_else(|| PyIndexError::new_err(format!("no environment {i}")))
    }

    fn outputs<'py>(&self, py: Python<'py>, o: Outputs) -> PyResult<Bound<'py, PyDict>> {
        let (n, ag, na, w) = (
            self.core.envs().len(),
            self.core.agents(),
            self.core.actions(),
            self.core.width(),
        );
        let d = PyDict::new(py);
        let obs = |vi: Vec<i64>, vf: Vec<f32>| -> PyResult<Bound<'py, PyAny>> {
            Ok(match self.core.obs_kind() {
                ObsKind::Discrete => PyArray1::from_vec(py, vi).reshape([n, ag])?.into_any(),
                ObsKind::Vector => PyArray1::from_vec(py, vf).reshape([n, ag, w])?.into_any(),
            })
        };
        let same = !o.final_i.is_empty() || !o.final_f.is_empty();
        d.set_item("observation", obs(o.obs_i, o.obs_f)?)?;
        if same {
            d.set_item("final_observation", obs(o.final_i, o.final_f)?)?;
        }
        d.set_item(
            "action_mask",
            PyArray1::from_vec(py, o.masks).reshape([n, ag, na])?,
        )?;
        d.set_item(
            "rewards",
            PyArray1::from_vec(py, o.rewards).reshape([n, ag])?,
        )?;
        d.set_item("terminated", PyArray1::from_vec(py, o.terminated))?;
        d.set_item("truncated", PyArray1::from_vec(py, o.truncated))?;
        d.set_item("end", PyArray1::from_vec(py, o.ends))?;
        Ok(d)
    }
}

#[pymethods]
impl Batch {
    /// Loads `preset` (a name in configs/experiments/ or a file) with `overrides`
    /// (`key=value`, as `brids run --set`) and builds `num_envs` environments.
    #[new]
    #[pyo3(signature = (preset, overrides=Vec::new(), obs_type="discrete", reward=None,
        run_seed=1, replication=0, num_envs=1, autoreset="next_step", threads=1, root=None))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        preset: &str,
        overrides: Vec<String>,
        obs_type: &str,
        reward: Option<&str>,
        run_seed: u64,
        replication: u32,
        num_envs: usize,
        autoreset: &str,
        threads: usize,
        root: Option<std::path::PathBuf>,
    ) -> PyResult<Self> {
        let spec = Spec::new(&SpecArgs {
            preset,
            overrides: &overrides,
            obs: obs_type,
            reward,
            run_seed,
            replication,
            root,
        })
        .map_err(err)?;
        let mode = Autoreset::parse(autoreset).map_err(err)?;
        let core = VecCore::new(&spec, num_envs, mode, threads).map_err(err)?;
        Ok(Batch { core, spec })
    }

    /// Environments.
    #[getter]
    fn num_envs(&self) -> usize {
        self.core.envs().len()
    }
    /// Robots (agents) per environment.
    #[getter]
    fn agents(&self) -> usize {
        self.core.agents()
    }
    /// Actions per agent (the preset's action set).
    #[getter]
    fn actions(&self) -> usize {
        self.core.actions()
    }
    /// Entries of one vector observation.
    #[getter]
    fn vector_len(&self) -> usize {
        self.core.envs()[0].vector_len()
    }
    /// Values of the discrete observation (fields × states).
    #[getter]
    fn discrete_states(&self) -> usize {
        self.core.envs()[0].discrete_states()
    }
    /// `discrete` or `box`.
    #[getter]
    fn obs_type(&self) -> &'static str {
        match self.core.obs_kind() {
            ObsKind::Discrete => "discrete",
            ObsKind::Vector => "box",
        }
    }
    /// `fuzzy`, `simple` or `sparse`.
    #[getter]
    fn reward(&self) -> &'static str {
        self.spec.reward.name()
    }
    /// The experiment id.
    #[getter]
    fn experiment(&self) -> String {
        self.spec.experiment.preset.id().to_string()
    }
    /// The preset resolved, as TOML (every default written out).
    #[getter]
    fn preset_toml(&self) -> String {
        self.spec.experiment.preset.to_toml()
    }
    /// The run seed and replication the beetles come from.
    #[getter]
    fn run_seed(&self) -> u64 {
        self.spec.run_seed
    }
    #[getter]
    fn replication(&self) -> u32 {
        self.spec.replication
    }
    /// Environment i's replication, and its seed under `brids run` (the default seed
    /// of its episode stream).
    #[pyo3(signature = (i=0))]
    fn replication_of(&self, i: usize) -> PyResult<(u32, u64)> {
        let r = self.env(i)?.replication();
        Ok((r, self.spec.replication_seed(r - self.spec.replication)))
    }
    /// Episodes of the preset (one replication).
    #[getter]
    fn episodes(&self) -> usize {
        self.spec.experiment.preset.episodes()
    }
    /// The iteration cap and the time cap (s) of an episode.
    #[getter]
    fn limits(&self) -> (u32, f64) {
        let e = &self.spec.experiment.sim_params().config().episode;
        (e.max_iterations, e.max_time_s)
    }

    /// Resets every environment; `seeds[i]` (when given) seeds environment i's stream.
    #[pyo3(signature = (seeds=None))]
    fn reset<'py>(
        &mut self,
        py: Python<'py>,
        seeds: Option<Vec<u64>>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let core = &mut self.core;
        let out = py
            .allow_threads(|| core.reset(seeds.as_deref()))
            .map_err(err)?;
        self.outputs(py, out)
    }

    /// One lockstep step with `actions` of shape [N, agents] (integers).
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        actions: PyReadonlyArrayDyn<'py, i64>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let want = self.core.envs().len() * self.core.agents();
        if actions.len() != want {
            return Err(err(format!(
                "actions have shape {:?}; expected ({}, {})",
                actions.shape(),
                self.core.envs().len(),
                self.core.agents()
            )));
        }
        let acts = to_actions(actions.as_array().iter().copied())?;
        let core = &mut self.core;
        let out = py.allow_threads(|| core.step(&acts)).map_err(err)?;
        self.outputs(py, out)
    }

    /// Seeds environment `i`'s stream (when `seed` is given) and starts its next episode.
    #[pyo3(signature = (i, seed=None))]
    fn reset_one(&mut self, i: usize, seed: Option<u64>) -> PyResult<()> {
        let e = self.env_mut(i)?;
        if let Some(s) = seed {
            e.seed(s);
        }
        e.reset().map_err(err)
    }

    /// Starts environment `i`'s episode with simulator seed `sim_seed` and beetle
    /// `beetle` (0-based), outside the stream.
    fn reset_exact(&mut self, i: usize, sim_seed: u64, beetle: usize) -> PyResult<()> {
        self.env_mut(i)?.reset_exact(sim_seed, beetle).map_err(err)
    }

    /// Steps environment `i` alone with one action per robot.
    fn step_one(&mut self, i: usize, actions: Vec<i64>) -> PyResult<()> {
        let acts = to_actions(actions.into_iter())?;
        self.env_mut(i)?.step(&acts).map_err(err)
    }

    /// Agent k's discrete observation in environment i.
    fn discrete(&self, i: usize, k: usize) -> PyResult<i64> {
        Ok(self.env(i)?.discrete(k))
    }

    /// Agent k's vector observation in environment i.
    fn vector<'py>(
        &self,
        py: Python<'py>,
        i: usize,
        k: usize,
    ) -> PyResult<Bound<'py, PyArray1<f32>>> {
        let e = self.env(i)?;
        let mut v = vec![0.0; e.vector_len()];
        e.vector_into(k, &mut v);
        Ok(PyArray1::from_vec(py, v))
    }

    /// The global state of environment i (the vector layout, robots in index order).
    fn state<'py>(&self, py: Python<'py>, i: usize) -> PyResult<Bound<'py, PyArray1<f32>>> {
        let e = self.env(i)?;
        let mut v = vec![0.0; e.vector_len()];
        e.state_into(&mut v);
        Ok(PyArray1::from_vec(py, v))
    }

    /// Agent k's action mask (int8, 1 = allowed) in environment i.
    fn mask<'py>(&self, py: Python<'py>, i: usize, k: usize) -> PyResult<Bound<'py, PyArray1<i8>>> {
        let e = self.env(i)?;
        let mut m = vec![0; e.actions()];
        e.mask_into(k, &mut m);
        Ok(PyArray1::from_vec(py, m))
    }

    /// Per robot, the last step's reward in environment i.
    fn rewards(&self, i: usize) -> PyResult<Vec<f64>> {
        Ok(self.env(i)?.rewards().to_vec())
    }

    /// (terminated, truncated, end reason or None) of environment i.
    fn status(&self, i: usize) -> PyResult<(bool, bool, Option<&'static str>)> {
        let s = self.env(i)?.status();
        Ok((
            s.is_terminated(),
            s.is_truncated(),
            s.end_reason().map(EndReason::name),
        ))
    }

    /// What environment i's last step did, for `infos`.
    fn info<'py>(&self, py: Python<'py>, i: usize) -> PyResult<Bound<'py, PyDict>> {
        let e = self.env(i)?;
        info_dict(py, e)
    }

    /// Environment i's frame as SVG, `width` px wide.
    #[pyo3(signature = (i, width=480))]
    fn svg(&self, i: usize, width: u32) -> PyResult<String> {
        render::svg(self.env(i)?, width).map_err(err)
    }

    /// Environment i's frame as an RGB array of shape (height, width, 3), uint8.
    #[pyo3(signature = (i, width=480))]
    fn rgb<'py>(&self, py: Python<'py>, i: usize, width: u32) -> PyResult<Bound<'py, PyAny>> {
        let (h, w, data) = render::rgb(self.env(i)?, width).map_err(err)?;
        Ok(PyArray1::from_vec(py, data).reshape([h, w, 3])?.into_any())
    }

    /// Environment i as text.
    fn ansi(&self, i: usize) -> PyResult<String> {
        Ok(render::ansi(self.env(i)?))
    }
}

fn to_actions(it: impl Iterator<Item = i64>) -> PyResult<Vec<usize>> {
    it.map(|a| usize::try_from(a).map_err(|_| err(format!("action {a} is negative"))))
        .collect()
}

fn info_dict<'py>(py: Python<'py>, e: &core::EnvCore) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    let (sim_seed, beetle, episode) = e.episode();
    d.set_item("end_reason", e.status().end_reason().map(EndReason::name))?;
    d.set_item("sim_seed", sim_seed)?;
    d.set_item("beetle", beetle + 1)?;
    d.set_item("episode", episode)?;
    if let Some(o) = e.observation() {
        d.set_item("iteration", o.iteration)?;
        d.set_item("time_s", o.now.time_s)?;
        if let Some(b) = o.now.target() {
            d.set_item("field", b.field + 1)?;
        }
    }
    if let Some(s) = e.last_step() {
        let (d_cm, e_cm) = e.reaction();
        d.set_item("travel_s", s.travel_s)?;
        d.set_item("spray_s", s.spray_s)?;
        d.set_item("shocks", s.shocks)?;
        d.set_item("clamped", s.clamped.clone())?;
        d.set_item("d_cm", d_cm)?;
        d.set_item("e_cm", e_cm.to_vec())?;
    }
    Ok(d)
}

/// The paper's learning team (brids-learn's `Team`, with the preset's reward, sharing
/// and schedules), driven from Python over a [`Batch`]'s environment: the same learner
/// and the same random draws as `brids run`.
#[pyclass(module = "brids._native", unsendable)]
pub struct PaperLearner {
    team: brids_learn::Team,
    actions: Vec<usize>,
}

#[pymethods]
impl PaperLearner {
    /// The learner of `batch`'s preset for the replication seeded `seed` (default:
    /// environment i's replication's, as `brids run` seeds it).
    #[new]
    #[pyo3(signature = (batch, i=0, seed=None))]
    fn new(batch: &Batch, i: usize, seed: Option<u64>) -> PyResult<Self> {
        let r = batch.env(i)?.replication();
        let preset = &batch.spec.experiment.preset;
        let actor = preset.file.experiment.actor;
        if actor != brids_lab::preset::Actor::Learner {
            return Err(err(format!(
                "preset `{}`'s actor is {actor:?}, not the learner: PaperLearner drives the \
                 Q-learning presets (A, B, I, II, ...) only",
                preset.id()
            )));
        }
        let rep_seed =
            seed.unwrap_or_else(|| batch.spec.replication_seed(r - batch.spec.replication));
        let team = batch
            .spec
            .experiment
            .new_team(rep_seed)
            .map_err(|e| err(e.to_string()))?;
        Ok(PaperLearner {
            team,
            actions: vec![0; batch.core.agents()],
        })
    }

    /// Chooses one action per robot for environment `i`'s observation now.
    #[pyo3(signature = (batch, i=0))]
    fn act(&mut self, batch: &Batch, i: usize) -> PyResult<Vec<usize>> {
        let obs = batch
            .env(i)?
            .observation()
            .ok_or_else(|| err("call reset before act".into()))?;
        self.team
            .act(obs, &mut self.actions)
            .map_err(|e| err(e.to_string()))?;
        Ok(self.actions.clone())
    }

    /// Learns from environment `i`'s last step, taken with `actions`.
    #[pyo3(signature = (batch, actions, i=0))]
    fn observe(&mut self, batch: &Batch, actions: Vec<usize>, i: usize) -> PyResult<()> {
        let step = batch
            .env(i)?
            .last_step()
            .ok_or_else(|| err("no step to observe".into()))?;
        // The Actor's observe (the lab's episode loop's), not Team's inherent one.
        Actor::observe(&mut self.team, step, &actions).map_err(|e| err(e.to_string()))
    }

    /// Ends the episode (sharing, decay): returns (α, ε) the episode ran with.
    fn end_episode(&mut self) -> PyResult<(f64, f64)> {
        let r = self.team.end_episode().map_err(|e| err(e.to_string()))?;
        Ok((r.alpha_used, r.epsilon_used))
    }
}

/// The seed `brids run --seed run_seed` gives replication `replication` of experiment
/// `experiment`: the learner's stream and the episodes' stream.
#[pyfunction]
fn replication_seed(run_seed: u64, experiment: &str, replication: u32) -> u64 {
    seeds::replication_seed(run_seed, experiment, replication)
}

/// The simulator seed of episode `episode` (0-based) of the replication seeded `seed`.
#[pyfunction]
fn episode_seed(seed: u64, episode: usize) -> u64 {
    seeds::episode_seed(seed, episode)
}

/// The seed of replication `replication`'s beetles (the same for every experiment).
#[pyfunction]
fn beetle_seed(run_seed: u64, replication: u32) -> u64 {
    seeds::beetle_seed(run_seed, replication)
}

/// The preset names brids knows: the built-in ones (experiments and ablations), and
/// with `root` also those in `root`'s configs/experiments/; sorted, each once.
#[pyfunction]
#[pyo3(signature = (root=None))]
fn preset_names(root: Option<std::path::PathBuf>) -> Vec<String> {
    let mut names = brids_env::shipped::Kind::Preset.built_in_names();
    if let Some(root) = root {
        let dir = std::fs::read_dir(root.join("configs/experiments"));
        for entry in dir.into_iter().flatten().flatten() {
            let p = entry.path();
            if p.extension().is_some_and(|e| e == "toml")
                && let Some(stem) = p.file_stem()
            {
                names.push(stem.to_string_lossy().into_owned());
            }
        }
    }
    names.sort();
    names.dedup();
    names
}

/// The repository root brids-lab finds configs/ in.
#[pyfunction]
fn repo_root() -> std::path::PathBuf {
    brids_lab::preset::repo_root()
}

/// The module.
#[pymodule]
fn _native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<Batch>()?;
    m.add_class::<PaperLearner>()?;
    m.add_function(wrap_pyfunction!(replication_seed, m)?)?;
    m.add_function(wrap_pyfunction!(episode_seed, m)?)?;
    m.add_function(wrap_pyfunction!(beetle_seed, m)?)?;
    m.add_function(wrap_pyfunction!(preset_names, m)?)?;
    m.add_function(wrap_pyfunction!(repo_root, m)?)?;
    m.add("MODEL_VERSION", brids_sim::MODEL_VERSION)?;
    m.add("VERSION", brids_lab::run::VERSION)?;
    m.add(
        "END_REASONS",
        EndReason::ALL.iter().map(|r| r.name()).collect::<Vec<_>>(),
    )?;
    Ok(())
}
