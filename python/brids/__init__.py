"""brids from Python: the arena (robots that blow odor to guide a stag beetle, after Son,
Choi & Ahn 2014) as PettingZoo and Gymnasium environments on the Rust simulator.

- :func:`parallel_env` / :func:`env`: PettingZoo Parallel and AEC forms, one agent per robot;
- ``gymnasium.make("brids/Beetle-v0")``: one robot (one-robot presets), with
  ``action_masks()``; :class:`BeetleVectorEnv`: N of them stepped in lockstep in Rust;
- :class:`BatchedParallelEnv`: N team environments in lockstep, arrays [N, agents, ...];
- :class:`brids.sb3.BridsVecEnv`: Stable-Baselines3's VecEnv API;
- :class:`PaperLearner`: the paper's learner (brids-learn's Team) acting in an environment;
- :func:`replication_seed`, :func:`episode_seed`: the seeds ``brids run`` uses.

docs/PYTHON.md is the guide and the environment's card.
"""

from __future__ import annotations

from . import _native
from ._gym import ENV_ID, ENV_VERSION_OF_MODEL, BeetleEnv, BeetleVectorEnv, env_version, register
from ._learner import PaperLearner
from ._parallel import BeetleParallelEnv, env, parallel_env
from .batched import BatchedParallelEnv

#: The simulator's model version (docs/MODEL.md) this package was built with.
MODEL_VERSION: str = _native.MODEL_VERSION
#: brids' version.
__version__: str = _native.VERSION
#: End reasons, as ``episodes.csv`` writes them.
END_REASONS = tuple(_native.END_REASONS)


def replication_seed(run_seed: int, experiment: str, replication: int) -> int:
    """The seed ``brids run --seed RUN_SEED`` gives replication ``replication``
    (0-based) of experiment ``experiment`` (its id, e.g. ``"B"``): the seed of the
    learner's generator and of the replication's episode stream. An environment built
    with ``run_seed=RUN_SEED, replication=r`` starts its stream there, so its episodes
    are the replication's; ``reset(seed=replication_seed(...))`` restarts it."""
    return _native.replication_seed(run_seed, experiment, replication)


def episode_seed(replication_seed: int, episode: int) -> int:
    """The simulator seed of episode ``episode`` (0-based) of the replication seeded
    ``replication_seed``: ``reset(options={"sim_seed": ..., "beetle": b})`` runs it."""
    return _native.episode_seed(replication_seed, episode)


def beetle_seed(run_seed: int, replication: int) -> int:
    """The seed replication ``replication``'s beetles are drawn from (the same for
    every experiment of a run)."""
    return _native.beetle_seed(run_seed, replication)


def presets() -> list:
    """The preset names found in configs/experiments/."""
    return _native.preset_names(None)


register()

__all__ = [
    "BatchedParallelEnv",
    "BeetleEnv",
    "BeetleParallelEnv",
    "BeetleVectorEnv",
    "END_REASONS",
    "ENV_ID",
    "ENV_VERSION_OF_MODEL",
    "MODEL_VERSION",
    "PaperLearner",
    "beetle_seed",
    "env",
    "env_version",
    "episode_seed",
    "parallel_env",
    "presets",
    "register",
    "replication_seed",
]
