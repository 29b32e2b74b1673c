"""An adapter to Stable-Baselines3's ``VecEnv`` API over the lockstep batch of a
one-robot preset: ``reset() -> obs``, ``step_async`` / ``step_wait -> (obs, rewards,
dones, infos)`` with SB3's same-step autoreset (the last observation of an ended
episode in ``infos[i]["terminal_observation"]``, a limit's end flagged
``infos[i]["TimeLimit.truncated"]``), and ``env_method("action_masks")`` for
sb3-contrib's MaskablePPO.

Stable-Baselines3 itself is optional: with it installed the adapter is a subclass of
its ``VecEnv``; without it (no torch), the same class stands alone with the same
methods, so it can be tested and used by code that only needs the contract."""

from __future__ import annotations

from typing import Any, List, Optional, Sequence

import numpy as np
from gymnasium import spaces

from . import _common, _native
from ._gym import _one_robot

try:  # pragma: no cover - depends on the installation
    from stable_baselines3.common.vec_env.base_vec_env import VecEnv as _Base

    HAVE_SB3 = True
except ImportError:  # pragma: no cover
    _Base = object
    HAVE_SB3 = False


class BridsVecEnv(_Base):
    """``num_envs`` environments of a one-robot preset for Stable-Baselines3."""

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
            autoreset="same_step",
            threads=threads,
            root=root,
        )
        _one_robot(self._batch, preset)
        observation_space = _common.agent_obs_space(self._batch)
        action_space = spaces.Discrete(self._batch.actions)
        if HAVE_SB3:
            super().__init__(num_envs, observation_space, action_space)
        else:
            self.num_envs = num_envs
            self.observation_space = observation_space
            self.action_space = action_space
            self.render_mode = None
        self._seeds: Optional[List[int]] = None
        self._actions = None
        self._masks = np.ones((num_envs, self._batch.actions), dtype=bool)
        self._names = [None] + list(_native.END_REASONS)

    @property
    def native(self):
        return self._batch

    def seed(self, seed: Optional[int] = None):
        """Seeds environment i's episode stream with ``seed + i`` at the next reset."""
        if seed is None:
            self._seeds = None
            return [None] * self.num_envs
        self._seeds = [_common.seed_to_u64(seed + i) for i in range(self.num_envs)]
        return list(self._seeds)

    def reset(self):
        out = self._batch.reset(self._seeds)
        self._seeds = None
        self._masks = out["action_mask"][:, 0].astype(bool)
        self.reset_infos = [{} for _ in range(self.num_envs)]
        return out["observation"][:, 0]

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = np.asarray(actions, dtype=np.int64).reshape(self.num_envs, 1)

    def step_wait(self):
        if self._actions is None:
            raise RuntimeError("step_wait without step_async")
        out = self._batch.step(self._actions)
        self._actions = None
        obs = out["observation"][:, 0]
        final = out["final_observation"][:, 0]
        self._masks = out["action_mask"][:, 0].astype(bool)
        term, trunc, end = out["terminated"], out["truncated"], out["end"]
        dones = term | trunc
        infos = []
        for i in range(self.num_envs):
            info = {}
            if dones[i]:
                info["terminal_observation"] = final[i]
                info["TimeLimit.truncated"] = bool(trunc[i] and not term[i])
                info["end_reason"] = self._names[int(end[i]) + 1]
            infos.append(info)
        return obs, out["rewards"][:, 0].astype(np.float32), dones, infos

    def step(self, actions):
        self.step_async(actions)
        return self.step_wait()

    def close(self) -> None:
        pass

    def _indices(self, indices) -> List[int]:
        if indices is None:
            return list(range(self.num_envs))
        if isinstance(indices, int):
            return [indices]
        return list(indices)

    def get_attr(self, attr_name: str, indices=None) -> List[Any]:
        return [getattr(self, attr_name) for _ in self._indices(indices)]

    def set_attr(self, attr_name: str, value: Any, indices=None) -> None:
        setattr(self, attr_name, value)

    def env_method(self, method_name: str, *args, indices=None, **kwargs) -> List[Any]:
        idx = self._indices(indices)
        if method_name == "action_masks":
            return [self._masks[i].copy() for i in idx]
        if method_name == "render":
            return [self._batch.rgb(i, 240) for i in idx]
        raise AttributeError(f"BridsVecEnv environments have no method {method_name!r}")

    def env_is_wrapped(self, wrapper_class, indices=None) -> List[bool]:
        return [False for _ in self._indices(indices)]

    def get_images(self) -> Sequence[np.ndarray]:
        return [self._batch.rgb(i, 240) for i in range(self.num_envs)]

    def action_masks(self) -> np.ndarray:
        """[N, A] static masks now (True = allowed)."""
        return self._masks
