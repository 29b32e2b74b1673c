"""The lockstep forms: shapes and dtypes, next-step and same-step autoreset, agreement
with the single environments, determinism, thread-count independence, the SB3 adapter's
contract and the batched multi-agent API."""

from __future__ import annotations

import numpy as np
import pytest

import brids
from brids.sb3 import BridsVecEnv


def masked_choice(rng, masks):
    """One allowed action per row of `masks` (the last axis)."""
    flat = masks.reshape(-1, masks.shape[-1]).astype(bool)
    out = np.array([rng.choice(np.flatnonzero(m)) for m in flat], dtype=np.int64)
    return out.reshape(masks.shape[:-1])


@pytest.mark.parametrize("obs_type,shape,dtype", [("discrete", (5,), np.int64), ("box", (5, 16), np.float32)])
def test_shapes_and_dtypes(obs_type, shape, dtype):
    venv = brids.BeetleVectorEnv(5, "II", obs_type=obs_type)
    obs, infos = venv.reset(seed=1)
    assert obs.shape == shape and obs.dtype == dtype
    assert venv.observation_space.contains(obs)
    assert infos["action_mask"].shape == (5, 8) and infos["action_mask"].dtype == bool
    obs, rew, term, trunc, infos = venv.step(np.zeros(5, dtype=np.int64))
    assert obs.shape == shape and obs.dtype == dtype
    assert rew.shape == (5,) and rew.dtype == np.float64
    assert term.shape == trunc.shape == (5,) and term.dtype == trunc.dtype == bool
    assert infos["end_reason"].shape == (5,)


def _singles_like(n, seed, **kw):
    # Vector environment i faces replication i's beetles; so does a single one built
    # with replication=i.
    envs = [brids.BeetleEnv("II", replication=i, **kw) for i in range(n)]
    firsts = [e.reset(seed=seed + i) for i, e in enumerate(envs)]
    return envs, firsts


def test_lockstep_equals_single_environments_through_next_step_autoresets():
    n, seed = 4, 30
    venv = brids.BeetleVectorEnv(n, "II", sim__episode__max_iterations=6)
    singles, firsts = _singles_like(n, seed, sim__episode__max_iterations=6)
    obs, infos = venv.reset(seed=seed)
    np.testing.assert_array_equal(obs, [f[0] for f in firsts])
    pending = [False] * n
    rng = np.random.default_rng(5)
    resets_seen = 0
    for _ in range(40):
        acts = masked_choice(rng, infos["action_mask"])
        obs, rew, term, trunc, infos = venv.step(acts)
        for i, e in enumerate(singles):
            if pending[i]:
                # Next-step autoreset: this step ignored the action and started the
                # stream's next episode, reward 0, not ended.
                o, _ = e.reset()
                assert rew[i] == 0.0 and not term[i] and not trunc[i]
                assert infos["end_reason"][i] is None
                pending[i] = False
                resets_seen += 1
            else:
                o, r, te, tr, info = e.step(int(acts[i]))
                assert rew[i] == r and term[i] == te and trunc[i] == tr
                if te or tr:
                    assert infos["_end_reason"][i] and infos["end_reason"][i] == info["end_reason"]
                    pending[i] = True
            assert obs[i] == o
    assert resets_seen >= n, "every environment ended and restarted at least once"


def _trace(venv, seed, steps=60):
    rng = np.random.default_rng(seed)
    obs, infos = venv.reset(seed=seed)
    out = [obs.copy()]
    for _ in range(steps):
        obs, rew, term, trunc, infos = venv.step(masked_choice(rng, infos["action_mask"]))
        out.extend([obs.copy(), rew.copy(), term.copy(), trunc.copy()])
    return out


def _same(a, b):
    return len(a) == len(b) and all(np.array_equal(x, y) for x, y in zip(a, b))


def test_determinism_and_thread_count_independence():
    a = _trace(brids.BeetleVectorEnv(6, "II", obs_type="box"), 3)
    b = _trace(brids.BeetleVectorEnv(6, "II", obs_type="box"), 3)
    c = _trace(brids.BeetleVectorEnv(6, "II", obs_type="box", threads=2), 3)
    d = _trace(brids.BeetleVectorEnv(6, "II", obs_type="box"), 4)
    assert _same(a, b) and _same(a, c)
    assert not _same(a, d)


def test_sb3_adapter_contract_same_step_autoreset():
    n = 3
    venv = BridsVecEnv(n, "II", sim__episode__max_iterations=4)
    ref = brids.BeetleVectorEnv(n, "II", sim__episode__max_iterations=4)
    assert venv.num_envs == n
    assert venv.seed(8) == [8, 9, 10]
    obs = venv.reset()
    r_obs, r_infos = ref.reset(seed=8)
    np.testing.assert_array_equal(obs, r_obs)
    masks = np.stack(venv.env_method("action_masks"))
    assert masks.shape == (n, 8) and masks.dtype == bool
    dones_seen = 0
    rng = np.random.default_rng(0)
    for _ in range(10):
        acts = masked_choice(rng, masks)
        venv.step_async(acts)
        obs, rew, dones, infos = venv.step_wait()
        assert obs.shape == (n,) and rew.dtype == np.float32 and dones.dtype == bool
        assert len(infos) == n
        r_obs, r_rew, r_term, r_trunc, r_infos = ref.step(acts)
        np.testing.assert_array_equal(rew, r_rew.astype(np.float32))
        np.testing.assert_array_equal(dones, r_term | r_trunc)
        for i in np.flatnonzero(dones):
            dones_seen += 1
            # The terminal observation is the ended episode's last; the returned one is
            # the next episode's first (which the next-step vector returns one step later).
            assert infos[i]["terminal_observation"] == r_obs[i]
            assert infos[i]["TimeLimit.truncated"] == bool(r_trunc[i] and not r_term[i])
            assert infos[i]["end_reason"] == r_infos["end_reason"][i]
        if dones.any():
            # Let the reference catch up: its next step is the autoreset.
            r_obs2, *_ = ref.step(acts)
            for i in np.flatnonzero(dones):
                assert obs[i] == r_obs2[i]
            # Steps of the envs that did not end diverge now; restart both in lockstep.
            venv.seed(100)
            obs = venv.reset()
            r_obs, r_infos = ref.reset(seed=100)
        masks = np.stack(venv.env_method("action_masks"))
    assert dones_seen > 0
    assert venv.env_is_wrapped(object) == [False] * n


def test_batched_multi_agent_api_equals_parallel_envs():
    n, seed = 3, 50
    batch = brids.BatchedParallelEnv("B", n, obs_type="box")
    singles = [brids.parallel_env("B", obs_type="box", replication=i) for i in range(n)]
    obs, infos = batch.reset(seed=seed)
    assert obs["observation"].shape == (n, 2, 20) and obs["observation"].dtype == np.float32
    assert obs["action_mask"].shape == (n, 2, 24) and obs["action_mask"].dtype == np.int8
    s_obs = [e.reset(seed=seed + i)[0] for i, e in enumerate(singles)]
    rng = np.random.default_rng(1)
    for _ in range(15):
        for i in range(n):
            for k in range(2):
                np.testing.assert_array_equal(obs["observation"][i, k], s_obs[i][f"robot_{k}"]["observation"])
                np.testing.assert_array_equal(obs["action_mask"][i, k], s_obs[i][f"robot_{k}"]["action_mask"])
        acts = masked_choice(rng, obs["action_mask"])
        obs, rew, term, trunc, infos = batch.step(acts)
        assert rew.shape == (n, 2) and term.shape == (n,)
        for i, e in enumerate(singles):
            if not e.agents:
                s_obs[i], _ = e.reset()
                continue
            s_obs[i], s_rew, s_term, s_trunc, _ = e.step({f"robot_{k}": int(acts[i, k]) for k in range(2)})
            assert list(rew[i]) == [s_rew["robot_0"], s_rew["robot_1"]]
            assert term[i] == s_term["robot_0"]
    assert batch.state().shape == (n, 20)


def test_batched_autoreset_off_refuses_stepping_an_ended_environment():
    batch = brids.BatchedParallelEnv("B", 2, autoreset="off", sim__episode__max_iterations=1)
    obs, _ = batch.reset(seed=0)
    obs, rew, term, trunc, infos = batch.step(np.zeros((2, 2), dtype=np.int64))
    assert (term | trunc).all()
    with pytest.raises(ValueError, match="call reset"):
        batch.step(np.zeros((2, 2), dtype=np.int64))
    batch.reset()
    batch.step(np.zeros((2, 2), dtype=np.int64))


def test_wrong_action_shapes_are_named():
    venv = brids.BeetleVectorEnv(2, "II")
    venv.reset(seed=0)
    with pytest.raises(ValueError, match="shape"):
        venv.native.step(np.zeros((3, 1), dtype=np.int64))
