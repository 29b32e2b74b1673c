"""What every form of the environment shares: building the native batch from a preset
and its overrides, and the spaces."""

from __future__ import annotations

from typing import Any, Mapping, Optional, Sequence

import numpy as np
from gymnasium import spaces

from . import _native

#: Bound of every entry of the ``box`` observation and of ``state()``.
VECTOR_BOUND = 2.0


def toml_value(value: Any) -> str:
    """A Python value written as TOML, for one ``--set`` override."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, (int, float)):
        return repr(value)
    if isinstance(value, str):
        return '"' + value.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(toml_value(v) for v in value) + "]"
    raise TypeError(f"override value {value!r} is not a bool, number, string or list")


def override_list(
    overrides: Mapping[str, Any], extra: Optional[Sequence[str]] = None
) -> list:
    """``key=value`` strings: ``learner__epsilon__start=0.2`` (keyword form, ``__`` for
    ``.``) becomes ``learner.epsilon.start=0.2``; ``extra`` holds ready strings."""
    out = list(extra or [])
    for key, value in overrides.items():
        out.append(f"{key.replace('__', '.')}={toml_value(value)}")
    return out


def make_batch(
    preset: str,
    overrides: Mapping[str, Any],
    *,
    set: Optional[Sequence[str]] = None,
    obs_type: str = "discrete",
    reward: Optional[str] = None,
    run_seed: int = 1,
    replication: int = 0,
    num_envs: int = 1,
    autoreset: str = "next_step",
    threads: int = 1,
    root: Optional[str] = None,
) -> "_native.Batch":
    """The native batch of ``num_envs`` environments of ``preset``."""
    return _native.Batch(
        preset,
        override_list(overrides, set),
        obs_type,
        reward,
        run_seed,
        replication,
        num_envs,
        autoreset,
        threads,
        root,
    )


def agent_obs_space(batch: "_native.Batch") -> spaces.Space:
    """One agent's observation without its mask."""
    if batch.obs_type == "discrete":
        return spaces.Discrete(batch.discrete_states)
    return spaces.Box(
        -VECTOR_BOUND, VECTOR_BOUND, shape=(batch.vector_len,), dtype=np.float32
    )


def mask_space(batch: "_native.Batch") -> spaces.Space:
    """An action mask (int8, 1 = allowed), as PettingZoo's masked environments."""
    return spaces.Box(0, 1, shape=(batch.actions,), dtype=np.int8)


def state_space(batch: "_native.Batch") -> spaces.Space:
    """The global state of ``state()``."""
    return spaces.Box(
        -VECTOR_BOUND, VECTOR_BOUND, shape=(batch.vector_len,), dtype=np.float32
    )


def agent_obs(batch: "_native.Batch", i: int, k: int):
    """Agent k's observation (without mask) in environment i."""
    if batch.obs_type == "discrete":
        # A numpy scalar of the space's dtype (PettingZoo's API test checks the dtype).
        return np.int64(batch.discrete(i, k))
    return batch.vector(i, k)


def seed_to_u64(seed: int) -> int:
    """A seed as the unsigned 64-bit integer the simulator takes."""
    if not isinstance(seed, (int, np.integer)):
        raise TypeError(f"seed {seed!r} is not an integer")
    return int(seed) % (1 << 64)
