"""The one-robot presets as a Gymnasium ``Env`` (``brids/Beetle-v0``) and as a
``gymnasium.vector.VectorEnv`` stepped in lockstep in Rust."""

from __future__ import annotations

from typing import Any, Optional, Sequence

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from . import _common, _native

#: The Gymnasium version of ``brids/Beetle`` for each simulator model version
#: (brids_sim::MODEL_VERSION, docs/MODEL.md): a new model version that could change
#: results is a new environment version. tests/test_gym.py fails until the model
#: version now built in is listed here.
ENV_VERSION_OF_MODEL = {"1.4.0": 0}


def env_version() -> int:
    """The ``brids/Beetle-v*`` version of the simulator this package was built with."""
    try:
        return ENV_VERSION_OF_MODEL[_native.MODEL_VERSION]
    except KeyError:
        return max(ENV_VERSION_OF_MODEL.values()) + 1


ENV_ID = f"brids/Beetle-v{env_version()}"


def _one_robot(batch, preset: str):
    if batch.agents != 1:
        raise ValueError(
            f"preset {preset!r} has {batch.agents} robots; brids/Beetle takes a one-robot "
            "preset (I, II, II+, III, operator, random) - use brids.parallel_env for teams"
        )


class BeetleEnv(gym.Env):
    """One robot of a one-robot preset entices the beetle; one step is one iteration.
    ``action_masks()`` gives the static mask for sb3-contrib's MaskablePPO; the mask is
    also in ``info["action_mask"]``. docs/PYTHON.md is the card."""

    metadata = {"render_modes": ["human", "ansi", "rgb_array"], "render_fps": 2}

    def __init__(
        self,
        preset: str = "II",
        *,
        obs_type: str = "discrete",
        reward: Optional[str] = None,
        run_seed: int = 1,
        replication: int = 0,
        render_mode: Optional[str] = None,
        render_width: int = 480,
        root: Optional[str] = None,
        set: Optional[Sequence[str]] = None,
        **overrides: Any,
    ):
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode {render_mode!r} is not one of {self.metadata['render_modes']}")
        self._batch = _common.make_batch(
            preset,
            overrides,
            set=set,
            obs_type=obs_type,
            reward=reward,
            run_seed=run_seed,
            replication=replication,
            root=root,
        )
        _one_robot(self._batch, preset)
        self.observation_space = _common.agent_obs_space(self._batch)
        self.action_space = spaces.Discrete(self._batch.actions)
        self.render_mode = render_mode
        self.render_width = render_width
        self._ended = True

    @property
    def native(self):
        """The native batch (one environment) under this environment."""
        return self._batch

    def _obs(self):
        return _common.agent_obs(self._batch, 0, 0)

    def _info(self):
        info = self._batch.info(0)
        info["action_mask"] = self._batch.mask(0, 0).astype(bool)
        return info

    def reset(self, *, seed: Optional[int] = None, options: Optional[dict] = None):
        """As ``BeetleParallelEnv.reset``: ``seed`` restarts the episode stream,
        ``options={"sim_seed": s, "beetle": b}`` starts one given episode."""
        super().reset(seed=seed)
        options = options or {}
        if "sim_seed" in options:
            beetle = int(options.get("beetle", 1)) - 1
            self._batch.reset_exact(0, _common.seed_to_u64(options["sim_seed"]), beetle)
        else:
            self._batch.reset_one(0, None if seed is None else _common.seed_to_u64(seed))
        self._ended = False
        if self.render_mode == "human":
            self.render()
        return self._obs(), self._info()

    def step(self, action):
        if self._ended:
            raise RuntimeError("the episode has ended: call reset() first")
        self._batch.step_one(0, [int(action)])
        terminated, truncated, _reason = self._batch.status(0)
        self._ended = terminated or truncated
        if self.render_mode == "human":
            self.render()
        return self._obs(), float(self._batch.rewards(0)[0]), terminated, truncated, self._info()

    def action_masks(self) -> np.ndarray:
        """The static action mask now (True = allowed), for MaskablePPO."""
        return self._batch.mask(0, 0).astype(bool)

    def render(self):
        if self.render_mode is None:
            return None
        if self.render_mode == "rgb_array":
            return self._batch.rgb(0, self.render_width)
        text = self._batch.ansi(0)
        if self.render_mode == "ansi":
            return text
        print(text, end="")
        return None


class BeetleVectorEnv(VectorEnv):
    """``num_envs`` copies of :class:`BeetleEnv` stepped in lockstep in Rust (one call,
    no Python loop per environment). Environment i faces replication
    ``replication + i``'s beetles; ``reset(seed=s)`` seeds environment i's episode
    stream with ``s + i``. Autoreset is Gymnasium 1.x's next-step mode: the step after
    an episode ends ignores that environment's action and returns its next first
    observation with reward 0. ``infos`` has ``action_mask`` [N, A] (bool) and
    ``end_reason`` [N] with its ``_end_reason`` mask."""

    metadata = {"autoreset_mode": AutoresetMode.NEXT_STEP, "render_modes": ["rgb_array"]}

    def __init__(
        self,
        num_envs: int = 8,
        preset: str = "II",
        *,
        obs_type: str = "discrete",
        reward: Optional[str] = None,
        run_seed: int = 1,
        replication: int = 0,
        threads: int = 1,
        render_mode: Optional[str] = None,
        render_width: int = 240,
        root: Optional[str] = None,
        set: Optional[Sequence[str]] = None,
        **overrides: Any,
    ):
        self._batch = _common.make_batch(
            preset,
            overrides,
            set=set,
            obs_type=obs_type,
            reward=reward,
            run_seed=run_seed,
            replication=replication,
            num_envs=num_envs,
            autoreset="next_step",
            threads=threads,
            root=root,
        )
        _one_robot(self._batch, preset)
        self.num_envs = num_envs
        self.single_observation_space = _common.agent_obs_space(self._batch)
        self.single_action_space = spaces.Discrete(self._batch.actions)
        self.observation_space = batch_space(self.single_observation_space, num_envs)
        self.action_space = batch_space(self.single_action_space, num_envs)
        self.render_mode = render_mode
        self.render_width = render_width
        self._masks = np.ones((num_envs, self._batch.actions), dtype=bool)

    @property
    def native(self):
        """The native batch under this vector."""
        return self._batch

    def _convert(self, out):
        obs = out["observation"][:, 0]
        self._masks = out["action_mask"][:, 0].astype(bool)
        end = out["end"]
        names = np.array([None] + list(_native.END_REASONS), dtype=object)
        infos = {
            "action_mask": self._masks,
            "end_reason": names[end.astype(np.int64) + 1],
            "_end_reason": end >= 0,
            "_action_mask": np.ones(self.num_envs, dtype=bool),
        }
        return obs, infos

    def reset(self, *, seed=None, options: Optional[dict] = None):
        if seed is None:
            seeds = None
        elif isinstance(seed, (int, np.integer)):
            seeds = [_common.seed_to_u64(int(seed) + i) for i in range(self.num_envs)]
        else:
            seeds = [_common.seed_to_u64(s) for s in seed]
        if isinstance(seed, (int, np.integer)):
            self._np_random, self._np_random_seed = gym.utils.seeding.np_random(int(seed))
        out = self._batch.reset(seeds)
        return self._convert(out)

    def step(self, actions):
        acts = np.asarray(actions, dtype=np.int64).reshape(self.num_envs, 1)
        out = self._batch.step(acts)
        obs, infos = self._convert(out)
        return (
            obs,
            out["rewards"][:, 0],
            out["terminated"],
            out["truncated"],
            infos,
        )

    def action_masks(self) -> np.ndarray:
        """[N, A] static masks now (True = allowed)."""
        return self._masks

    def render(self):
        if self.render_mode != "rgb_array":
            return None
        return tuple(self._batch.rgb(i, self.render_width) for i in range(self.num_envs))

    def close_extras(self, **kwargs):
        pass


def register() -> None:
    """Registers ``brids/Beetle-v*`` (idempotent)."""
    if ENV_ID in gym.registry:
        return
    gym.register(
        id=ENV_ID,
        entry_point="brids._gym:BeetleEnv",
        vector_entry_point="brids._gym:BeetleVectorEnv",
        kwargs={"preset": "II"},
    )
