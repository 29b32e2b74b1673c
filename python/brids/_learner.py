"""The paper's learner (brids-learn's ``Team``, with the preset's reward, sharing and
schedules) acting in an environment of this package, for comparisons and replays."""

from __future__ import annotations

from typing import Optional

from . import _native


def _native_of(env):
    env = getattr(env, "unwrapped", env)
    native = getattr(env, "native", None)
    if native is None:
        raise TypeError(f"{env!r} is not a brids environment")
    return native


class PaperLearner:
    """The learner ``brids run`` drives for the environment's preset and replication,
    seeded as ``brids run`` seeds it (or from ``seed``, a replication seed). Per
    iteration: ``actions = learner.act(env)``, ``env.step(...)``,
    ``learner.observe(env, actions)``; after the episode ``learner.end_episode()``.
    ``i`` picks an environment of a batch."""

    def __init__(self, env, i: int = 0, seed: Optional[int] = None):
        self._native = _native_of(env)
        self._i = i
        self._team = _native.PaperLearner(self._native, i, seed)

    def act(self, env=None) -> list:
        """One action per robot for the observation now."""
        return self._team.act(self._native, self._i)

    def act_dict(self, env) -> dict:
        """The actions as a PettingZoo actions dict."""
        return {f"robot_{k}": a for k, a in enumerate(self.act(env))}

    def observe(self, env, actions) -> None:
        """Learns from the step just taken with ``actions`` (a list, or a dict)."""
        if isinstance(actions, dict):
            actions = [int(actions[f"robot_{k}"]) for k in range(len(actions))]
        self._team.observe(self._native, [int(a) for a in actions], self._i)

    def end_episode(self):
        """Shares and decays; returns (alpha, epsilon) the episode ran with."""
        return self._team.end_episode()
