"""The batched multi-agent API: N environments of a team preset stepped in lockstep in
Rust, arrays of shape [N, agents, ...] in and out. PettingZoo has no vector API for
parallel environments; this one follows Gymnasium's vector conventions where they apply
(docs/PYTHON.md, "Many environments at once")."""

from __future__ import annotations

from typing import Any, Optional, Sequence

import numpy as np
from gymnasium import spaces

from . import _common, _native


class BatchedParallelEnv:
    """``num_envs`` environments of ``preset`` (every robot of each is an agent).

    - ``reset(seed=None)`` -> ``(obs, infos)``
    - ``step(actions)`` with ``actions`` int [N, agents] ->
      ``(obs, rewards [N, agents] float64, terminated [N] bool, truncated [N] bool, infos)``

    ``obs`` is ``{"observation": [N, agents] int64 or [N, agents, F] float32,
    "action_mask": [N, agents, A] int8}``; ``infos`` has ``end_reason`` [N] (None while
    running) with its mask ``_end_reason``. Every robot of an environment ends together,
    so ``terminated`` and ``truncated`` are per environment.

    ``autoreset="next_step"`` (default, as Gymnasium 1.x): the step after an
    environment ended ignores its actions and returns its next first observation with
    reward 0. ``autoreset="same_step"``: the ended environment starts again in the same
    step; its last observation is in ``infos["final_observation"]``. ``autoreset="off"``:
    an ended environment must be reset with ``reset()``; stepping it is an error.

    Environment i faces replication ``replication + i``'s beetles and, without a seed,
    ``brids run``'s episode stream of that replication; ``reset(seed=s)`` seeds
    environment i's stream with ``s + i`` (a list gives one seed per environment)."""

    def __init__(
        self,
        preset: str = "B",
        num_envs: int = 8,
        *,
        obs_type: str = "discrete",
        reward: Optional[str] = None,
        run_seed: int = 1,
        replication: int = 0,
        autoreset: str = "next_step",
        threads: int = 1,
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
            autoreset=autoreset,
            threads=threads,
            root=root,
        )
        self.num_envs = num_envs
        self.num_agents = self._batch.agents
        self.possible_agents = [f"robot_{k}" for k in range(self.num_agents)]
        self.autoreset = autoreset
        self.single_observation_space = spaces.Dict(
            {
                "observation": _common.agent_obs_space(self._batch),
                "action_mask": _common.mask_space(self._batch),
            }
        )
        self.single_action_space = spaces.Discrete(self._batch.actions)
        self.state_space = _common.state_space(self._batch)
        self._names = np.array([None] + list(_native.END_REASONS), dtype=object)

    @property
    def native(self):
        """The native batch."""
        return self._batch

    def _split(self, out):
        obs = {"observation": out["observation"], "action_mask": out["action_mask"]}
        end = out["end"].astype(np.int64)
        infos = {"end_reason": self._names[end + 1], "_end_reason": end >= 0}
        if "final_observation" in out:
            infos["final_observation"] = out["final_observation"]
            infos["_final_observation"] = end >= 0
        return obs, infos

    def reset(self, seed=None):
        if seed is None:
            seeds = None
        elif isinstance(seed, (int, np.integer)):
            seeds = [_common.seed_to_u64(int(seed) + i) for i in range(self.num_envs)]
        else:
            seeds = [_common.seed_to_u64(s) for s in seed]
        return self._split(self._batch.reset(seeds))

    def step(self, actions):
        acts = np.asarray(actions, dtype=np.int64).reshape(self.num_envs, self.num_agents)
        out = self._batch.step(acts)
        obs, infos = self._split(out)
        return obs, out["rewards"], out["terminated"], out["truncated"], infos

    def state(self) -> np.ndarray:
        """[N, F] global states (the ``box`` layout, robots in index order)."""
        return np.stack([self._batch.state(i) for i in range(self.num_envs)])

    def close(self):
        pass
