"""PettingZoo's own API, seed and render tests on the arena, and what the card says of
observations, rewards and ends."""

from __future__ import annotations

import numpy as np
import pytest
from pettingzoo.test import api_test, parallel_api_test, parallel_seed_test, render_test

import brids


@pytest.mark.parametrize("obs_type", ["discrete", "box"])
def test_parallel_api_test_passes(obs_type):
    parallel_api_test(brids.parallel_env("B", obs_type=obs_type), num_cycles=200)


def test_parallel_seed_test_passes():
    parallel_seed_test(lambda: brids.parallel_env("B"))
    parallel_seed_test(lambda: brids.parallel_env("B", obs_type="box"))


def test_render_test_on_the_aec_form():
    render_test(lambda render_mode=None: brids.env("B", render_mode=render_mode))


def test_aec_api_test_passes():
    api_test(brids.env("B"), num_cycles=100)


def test_agents_spaces_and_state():
    env = brids.parallel_env("B", obs_type="box")
    obs, infos = env.reset(seed=3)
    assert env.agents == ["robot_0", "robot_1"]
    space = env.observation_space("robot_0")
    for a in env.agents:
        assert space.contains(obs[a]), obs[a]
        assert obs[a]["action_mask"].dtype == np.int8
        assert obs[a]["action_mask"].shape == (24,)
    # Box layout: 8 head entries + 4 per robot + 4 fields (arena v1) = 20.
    assert obs["robot_0"]["observation"].shape == (20,)
    s = env.state()
    assert s.shape == env.state_space.shape == (20,)
    # Robot 0's own view is the global state (it comes first in both); robot 1's puts
    # itself first: entries 8..12 and 12..16 swap.
    np.testing.assert_array_equal(obs["robot_0"]["observation"], s)
    o1 = obs["robot_1"]["observation"]
    np.testing.assert_array_equal(o1[8:12], s[12:16])
    np.testing.assert_array_equal(o1[12:16], s[8:12])
    # The field one-hot sums to 1.
    assert s[16:].sum() == 1.0


def test_discrete_observation_is_field_times_state():
    env = brids.parallel_env("B")
    obs, infos = env.reset(seed=1)
    # 4 fields × 64 states of the paper's encoding.
    assert env.observation_space("robot_0")["observation"].n == 256
    o = obs["robot_0"]["observation"]
    assert o // 64 == infos["robot_0"]["field"] - 1
    # Every robot sees the same beetle.
    assert obs["robot_1"]["observation"] == o


def _run(env, seed, policy_seed):
    rng = np.random.default_rng(policy_seed)
    obs, _ = env.reset(seed=seed)
    trace = []
    while env.agents:
        acts = {a: int(rng.choice(np.flatnonzero(obs[a]["action_mask"]))) for a in env.agents}
        obs, rew, term, trunc, info = env.step(acts)
        trace.append((acts, rew, info["robot_0"]))
    return trace


def test_reset_with_a_seed_twice_gives_the_same_trajectory_and_seeds_differ():
    env = brids.parallel_env("B")
    a = _run(env, 11, 0)
    b = _run(env, 11, 0)
    assert a == b
    c = _run(env, 12, 0)
    assert c != a


def test_episodes_end_with_a_reason_and_every_agent_leaves():
    env = brids.parallel_env("B", experiment__episodes=2)
    trace = _run(env, 5, 1)
    last = trace[-1][2]
    assert last["end_reason"] in brids.END_REASONS
    assert env.agents == []
    with pytest.raises(RuntimeError):
        env.step({"robot_0": 0, "robot_1": 0})


def test_iteration_cap_override_truncates():
    # sim.episode.max_iterations=3: the episode is cut after 3 iterations at most, a
    # truncation (unless the task ended first, which 3 iterations cannot do from the
    # start square of arena v1).
    env = brids.parallel_env("II", sim__episode__max_iterations=3)
    obs, _ = env.reset(seed=2)
    steps = 0
    while env.agents:
        obs, rew, term, trunc, info = env.step({"robot_0": 0})
        steps += 1
    assert steps == 3
    assert trunc["robot_0"] and not term["robot_0"]
    assert info["robot_0"]["end_reason"] == "iteration_cap"


def test_rewards_simple_sparse_and_fuzzy():
    seeds = (4, 1)
    simple = _run(brids.parallel_env("B", reward="simple"), *seeds)
    sparse = _run(brids.parallel_env("B", reward="sparse"), *seeds)
    fuzzy = _run(brids.parallel_env("B"), *seeds)
    # The reward does not change the world: the same trajectory under each.
    assert [t[2]["d_cm"] for t in simple] == [t[2]["d_cm"] for t in fuzzy]
    for acts, rew, info in simple:
        d = info["d_cm"]
        # Experiment III's rule with the 1 cm dead band, for every robot.
        want = 1.0 if d > 1.0 else (-1.0 if d < -1.0 else 0.0)
        assert rew == {"robot_0": want, "robot_1": want}
    for acts, rew, info in sparse:
        want = 1.0 if info["end_reason"] == "success" else 0.0
        assert set(rew.values()) == {want}
    # The fuzzy reward differs per robot (it reads e, the approach to each robot) and
    # lies in [-1, 1].
    values = [r for _, rew, _ in fuzzy for r in rew.values()]
    assert all(-1.0 <= r <= 1.0 for r in values)
    assert any(rew["robot_0"] != rew["robot_1"] for _, rew, _ in fuzzy)


def test_the_presets_own_reward_is_the_default():
    assert brids.parallel_env("III").native.reward == "simple"
    assert brids.parallel_env("B").native.reward == "fuzzy"


def test_bad_arguments_are_named():
    with pytest.raises(ValueError, match="not one of"):
        brids.parallel_env("B", reward="dense")
    with pytest.raises(ValueError, match="obs_type"):
        brids.parallel_env("B", obs_type="image")
    with pytest.raises(ValueError, match="nosuch"):
        brids.parallel_env("nosuch")
    with pytest.raises(ValueError, match="learner"):
        brids.parallel_env("B", learner__gamma=2.0)
    env = brids.parallel_env("B")
    env.reset(seed=0)
    with pytest.raises(ValueError, match="not in 0..24"):
        env.step({"robot_0": 24, "robot_1": 0})


def test_rgb_frames_come_from_the_svg_frame():
    env = brids.parallel_env("B", render_mode="rgb_array", render_width=300)
    env.reset(seed=0)
    img = env.render()
    assert img.dtype == np.uint8 and img.ndim == 3 and img.shape[1] == 300 and img.shape[2] == 3
    svg = env.render_svg(300)
    assert svg.count('class="robot"') == 2
    # Not blank: the arena, the beetle and the robots put colour on white.
    assert (img < 250).any()
    assert img.reshape(-1, 3).std(axis=0).max() > 10
    # The robots' Okabe-Ito blue (#0072B2) is there.
    blue = np.all(np.abs(img.astype(int) - [0, 114, 178]) < 40, axis=2)
    assert blue.sum() > 20
    ansi = brids.parallel_env("B", render_mode="ansi")
    ansi.reset(seed=0)
    text = ansi.render()
    assert "robot_1" in text and "beetle" in text
