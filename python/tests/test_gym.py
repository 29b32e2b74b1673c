"""The one-robot Gymnasium form: Gymnasium's own checker, registration and version,
masks."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import brids


@pytest.mark.parametrize("obs_type", ["discrete", "box"])
def test_check_env_passes(obs_type):
    check_env(brids.BeetleEnv("II", obs_type=obs_type))
    check_env(gym.make(brids.ENV_ID, obs_type=obs_type).unwrapped)


def test_the_env_version_follows_the_model_version():
    # A new simulator model version (docs/MODEL.md) is a new environment version: add it
    # to brids._gym.ENV_VERSION_OF_MODEL with the next number when MODEL_VERSION bumps.
    assert brids.MODEL_VERSION in brids.ENV_VERSION_OF_MODEL, (
        f"model {brids.MODEL_VERSION} has no brids/Beetle version: add it to "
        "ENV_VERSION_OF_MODEL in python/brids/_gym.py with the next version number"
    )
    assert brids.ENV_ID == f"brids/Beetle-v{brids.ENV_VERSION_OF_MODEL[brids.MODEL_VERSION]}"
    assert brids.ENV_ID in gym.registry


def test_action_masks_match_the_info_and_the_episode_runs_to_an_end():
    env = gym.make(brids.ENV_ID)
    obs, info = env.reset(seed=9)
    rng = np.random.default_rng(0)
    steps = 0
    while True:
        mask = env.unwrapped.action_masks()
        assert mask.dtype == bool and mask.shape == (8,)
        np.testing.assert_array_equal(mask, info["action_mask"])
        obs, reward, terminated, truncated, info = env.step(int(rng.choice(np.flatnonzero(mask))))
        steps += 1
        assert isinstance(reward, float)
        if terminated or truncated:
            break
    assert info["end_reason"] in brids.END_REASONS
    assert info["iteration"] == steps


def test_team_presets_are_refused_with_the_reason():
    with pytest.raises(ValueError, match="2 robots"):
        brids.BeetleEnv("B")


def test_make_vec_uses_the_lockstep_vector():
    venv = gym.make_vec(brids.ENV_ID, num_envs=3, vectorization_mode="vector_entry_point")
    assert isinstance(venv, brids.BeetleVectorEnv)
    obs, infos = venv.reset(seed=0)
    assert obs.shape == (3,)
    venv.close()
