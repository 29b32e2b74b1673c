"""Masked PPO (sb3-contrib's MaskablePPO) on the one-robot arena, beside the paper's
learner on the same beetles. Run by hand: it needs torch, which stays out of CI.

    pip install sb3-contrib            # brings stable-baselines3 and torch
    python python/examples/masked_ppo.py --timesteps 200000

It trains one policy on 16 lockstep environments (brids.sb3.BridsVecEnv: replications
0..15 of preset II, the box observation, the paper's fuzzy reward), then evaluates it
greedily with masks on replications 100.. (held-out beetles), 30 episodes each, against
the paper's learner learning on those same replications from scratch.
"""

from __future__ import annotations

import argparse

import numpy as np

import brids
from brids.sb3 import BridsVecEnv


def evaluate_policy(model, preset, run_seed, replications, first):
    wins = total = 0
    for r in range(first, first + replications):
        env = brids.BeetleEnv(preset, obs_type="box", run_seed=run_seed, replication=r)
        for _ in range(env.native.episodes):
            obs, info = env.reset()
            while True:
                action, _ = model.predict(obs, action_masks=env.action_masks(), deterministic=True)
                obs, reward, term, trunc, info = env.step(int(action))
                if term or trunc:
                    break
            wins += info["end_reason"] == "success"
            total += 1
    return wins / total


def paper(preset, run_seed, replications, first):
    wins = total = 0
    for r in range(first, first + replications):
        env = brids.parallel_env(preset, run_seed=run_seed, replication=r)
        learner = brids.PaperLearner(env)
        for _ in range(env.native.episodes):
            env.reset()
            while env.agents:
                acts = learner.act_dict(env)
                obs, rew, term, trunc, infos = env.step(acts)
                learner.observe(env, acts)
            learner.end_episode()
            wins += infos["robot_0"]["end_reason"] == "success"
            total += 1
    return wins / total


def main(argv=None):
    from sb3_contrib import MaskablePPO

    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--preset", default="II")
    p.add_argument("--timesteps", type=int, default=200_000)
    p.add_argument("--envs", type=int, default=16)
    p.add_argument("--eval-replications", type=int, default=20)
    p.add_argument("--run-seed", type=int, default=1)
    args = p.parse_args(argv)
    venv = BridsVecEnv(args.envs, args.preset, obs_type="box", run_seed=args.run_seed, threads=2)
    venv.seed(0)
    model = MaskablePPO("MlpPolicy", venv, n_steps=256, batch_size=512, gamma=0.95, seed=0, verbose=0)
    model.learn(total_timesteps=args.timesteps)
    ours = evaluate_policy(model, args.preset, args.run_seed, args.eval_replications, 100)
    theirs = paper(args.preset, args.run_seed, args.eval_replications, 100)
    print(f"preset {args.preset}: held-out replications 100..{100 + args.eval_replications - 1}, "
          f"{args.timesteps} training steps")
    print(f"  MaskablePPO (greedy)   success {ours:6.1%}")
    print(f"  the paper's learner    success {theirs:6.1%}")


if __name__ == "__main__":
    main()
