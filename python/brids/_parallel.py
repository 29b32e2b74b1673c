"""The arena as a PettingZoo ``ParallelEnv``: one agent per robot."""

from __future__ import annotations

import functools
from typing import Any, Optional, Sequence

import numpy as np
from gymnasium import spaces
from pettingzoo import ParallelEnv

from . import _common


class BeetleParallelEnv(ParallelEnv):
    """Robots ``robot_0 ..`` of a brids preset entice a simulated stag beetle to the
    goal; one step is one iteration of the paper's task (every robot drives to its
    action point, then all pumps blow). docs/PYTHON.md is the environment's card."""

    metadata = {
        "name": "brids_beetle_v0",
        "render_modes": ["human", "ansi", "rgb_array"],
        "render_fps": 2,
        "is_parallelizable": True,
    }

    def __init__(
        self,
        preset: str = "B",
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
            raise ValueError(
                f"render_mode {render_mode!r} is not one of {self.metadata['render_modes']}"
            )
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
        self.render_mode = render_mode
        self.render_width = render_width
        self.possible_agents = [f"robot_{k}" for k in range(self._batch.agents)]
        self.agents = []
        self._act_space = {a: spaces.Discrete(self._batch.actions) for a in self.possible_agents}
        self._obs_spaces = {}
        for a in self.possible_agents:
            self._obs_spaces[a] = spaces.Dict(
                {
                    "observation": _common.agent_obs_space(self._batch),
                    "action_mask": _common.mask_space(self._batch),
                }
            )
        self.state_space = _common.state_space(self._batch)

    # Spaces: the same object every call (PettingZoo's API test checks it).
    def observation_space(self, agent):
        return self._obs_spaces[agent]

    def action_space(self, agent):
        return self._act_space[agent]

    @property
    def native(self):
        """The native batch (one environment) under this environment."""
        return self._batch

    def _observations(self):
        b = self._batch
        return {
            a: {
                "observation": _common.agent_obs(b, 0, k),
                "action_mask": b.mask(0, k),
            }
            for k, a in enumerate(self.possible_agents)
        }

    def _infos(self):
        info = self._batch.info(0)
        return {a: dict(info) for a in self.possible_agents}

    def reset(self, seed: Optional[int] = None, options: Optional[dict] = None):
        """Starts the next episode of the episode stream. ``seed`` restarts the stream
        (the first episode after ``reset(seed=s)`` is always the same); without any seed
        the stream is ``brids run``'s for this replication. ``options={"sim_seed": s,
        "beetle": b}`` starts one episode with simulator seed s and beetle b (1-based)."""
        options = options or {}
        if "sim_seed" in options:
            beetle = int(options.get("beetle", 1)) - 1
            self._batch.reset_exact(0, _common.seed_to_u64(options["sim_seed"]), beetle)
        else:
            s = None if seed is None else _common.seed_to_u64(seed)
            self._batch.reset_one(0, s)
        self.agents = self.possible_agents[:]
        if self.render_mode == "human":
            self.render()
        return self._observations(), self._infos()

    def step(self, actions):
        if not self.agents:
            raise RuntimeError("the episode has ended: call reset() first")
        missing = [a for a in self.agents if a not in actions]
        if missing:
            raise ValueError(f"no action for {missing}: every robot acts each iteration")
        self._batch.step_one(0, [int(actions[a]) for a in self.possible_agents])
        rewards = self._batch.rewards(0)
        terminated, truncated, _reason = self._batch.status(0)
        obs = self._observations()
        infos = self._infos()
        rew = {a: float(rewards[k]) for k, a in enumerate(self.possible_agents)}
        terms = {a: terminated for a in self.possible_agents}
        truncs = {a: truncated for a in self.possible_agents}
        if terminated or truncated:
            self.agents = []
        if self.render_mode == "human":
            self.render()
        return obs, rew, terms, truncs, infos

    def state(self) -> np.ndarray:
        """The global state for centralised critics: the ``box`` layout with the robots
        in index order."""
        return self._batch.state(0)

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

    def render_svg(self, width: int = 480) -> str:
        """The frame as SVG (what ``rgb_array`` rasterises)."""
        return self._batch.svg(0, width)

    def close(self):
        pass


@functools.wraps(BeetleParallelEnv.__init__)
def parallel_env(preset: str = "B", **kwargs) -> BeetleParallelEnv:
    """The arena of ``preset`` as a PettingZoo ``ParallelEnv`` (docs/PYTHON.md)."""
    return BeetleParallelEnv(preset, **kwargs)


def env(preset: str = "B", **kwargs):
    """The AEC form of :func:`parallel_env` (PettingZoo's own conversion)."""
    from pettingzoo.utils.conversions import parallel_to_aec

    return parallel_to_aec(BeetleParallelEnv(preset, **kwargs))
