"""Determinism against the command line: a Python loop over a replication's episodes
with the paper's learner acting gives exactly what `brids run` writes for it."""

from __future__ import annotations

import csv
import subprocess

import pytest

import brids


def _python_replication(preset, run_seed, r, episodes):
    env = brids.parallel_env(preset, run_seed=run_seed, replication=r, experiment__episodes=episodes)
    learner = brids.PaperLearner(env)
    rows = []
    for e in range(episodes):
        obs, infos = env.reset()
        while env.agents:
            actions = learner.act_dict(env)
            obs, rew, term, trunc, infos = env.step(actions)
            learner.observe(env, actions)
        alpha, epsilon = learner.end_episode()
        info = infos["robot_0"]
        rows.append(
            {
                "episode": e + 1,
                "beetle": info["beetle"],
                "iterations": info["iteration"],
                # episodes.csv rounds the lap time to the millisecond.
                "lap_time_s": round(info["time_s"] * 1000) / 1000,
                "result": "success" if info["end_reason"] == "success" else "failure",
                "reason": info["end_reason"],
                "alpha": alpha,
                "epsilon": epsilon,
            }
        )
    return rows


def test_python_loop_equals_brids_run(brids_bin, tmp_path):
    run_seed, seeds, episodes = 7, 2, 12
    out = tmp_path / "run"
    for preset in ("B", "II"):
        d = out / preset
        subprocess.run(
            [str(brids_bin), "run", preset, "--seeds", str(seeds), "--seed", str(run_seed),
             "--out", str(d), "--quiet", "--set", f"experiment.episodes={episodes}"],
            check=True,
            capture_output=True,
        )
        with open(d / "episodes.csv", newline="") as f:
            written = list(csv.DictReader(f))
        with open(d / "seeds.csv", newline="") as f:
            seeds_csv = list(csv.DictReader(f))
        assert len(written) == seeds * episodes
        for row in seeds_csv:
            assert int(row["seed"]) == brids.replication_seed(run_seed, row["experiment"], int(row["replication"]))
        for r in range(seeds):
            mine = _python_replication(preset, run_seed, r, episodes)
            theirs = [w for w in written if int(w["replication"]) == r]
            for m, t in zip(mine, theirs):
                assert int(t["episode"]) == m["episode"]
                assert int(t["beetle"]) == m["beetle"], (preset, r, m)
                assert int(t["iterations"]) == m["iterations"], (preset, r, m, t)
                assert float(t["lap_time_s"]) == m["lap_time_s"], (preset, r, m, t)
                assert t["result"] == m["result"] and t["reason"] == m["reason"], (preset, r, m, t)
                assert abs(float(t["alpha"]) - m["alpha"]) < 1e-9
                assert abs(float(t["epsilon"]) - m["epsilon"]) < 1e-9


def test_episode_seeds_replay_one_episode_alone():
    # Episode 3 (0-based 2) of replication 1 under run seed 7, run alone with its
    # simulator seed and beetle, starts where the stream's third episode starts.
    rep = brids.replication_seed(7, "II", 1)
    a = brids.parallel_env("II", run_seed=7, replication=1)
    for _ in range(3):
        obs_stream, info_stream = a.reset()
    b = brids.parallel_env("II", run_seed=7, replication=1)
    obs_alone, info_alone = b.reset(
        options={"sim_seed": brids.episode_seed(rep, 2), "beetle": info_stream["robot_0"]["beetle"]}
    )
    # Everything but the stream's episode count (3 there; an episode outside the
    # stream does not count) agrees.
    assert info_stream["robot_0"].pop("episode") == 3
    assert info_alone["robot_0"].pop("episode") == 0
    assert info_alone == info_stream
    assert obs_alone["robot_0"]["observation"] == obs_stream["robot_0"]["observation"]
    # reset(seed=replication_seed) restarts the stream at its first episode.
    first = brids.parallel_env("II", run_seed=7, replication=1).reset()[1]
    assert a.reset(seed=rep)[1] == first


def test_paper_learner_refuses_presets_without_the_learner():
    # B+park's actor is the bandit, `random`'s a scripted agent: no Team to replay.
    for preset in ("B+park", "random"):
        with pytest.raises(ValueError, match="not the learner"):
            brids.PaperLearner(brids.parallel_env(preset))
