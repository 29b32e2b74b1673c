"""A tabular Q learner written in Python, beside the paper's learner on the same beetles.

Each replication r gives both learners a fresh start on replication r of the preset
under the run seed: the same four beetles, the same episode seeds, the same episode
budget. Ours is plain one-step Q-learning with ε-greedy choice over the action mask,
one table per robot over the discrete observation (field × paper state); the paper's is
brids-learn's Team (fuzzy reward, expertise sharing, schedules of α and ε), driven
through brids.PaperLearner. Success = the episode ended with the beetle in the goal.

    python python/examples/q_learning.py                    # preset B, 20 replications
    python python/examples/q_learning.py --preset II --replications 50
"""

from __future__ import annotations

import argparse
import time

import numpy as np

import brids


def q_learning_replication(preset, run_seed, r, alpha, gamma, epsilon, seed):
    env = brids.parallel_env(preset, run_seed=run_seed, replication=r)
    n_obs = env.observation_space("robot_0")["observation"].n
    n_act = env.action_space("robot_0").n
    q = {a: np.zeros((n_obs, n_act)) for a in env.possible_agents}
    rng = np.random.default_rng(seed)
    successes = 0
    for _ in range(env.native.episodes):
        obs, infos = env.reset()
        while env.agents:
            acts = {}
            for a in env.agents:
                allowed = np.flatnonzero(obs[a]["action_mask"])
                s = obs[a]["observation"]
                if rng.random() < epsilon:
                    acts[a] = int(rng.choice(allowed))
                else:
                    row = q[a][s, allowed]
                    acts[a] = int(allowed[rng.choice(np.flatnonzero(row == row.max()))])
            nxt, rew, term, trunc, infos = env.step(acts)
            for a, act in acts.items():
                s, s2 = obs[a]["observation"], nxt[a]["observation"]
                target = rew[a] + (0.0 if term[a] else gamma * q[a][s2].max())
                q[a][s, act] += alpha * (target - q[a][s, act])
            obs = nxt
        successes += infos["robot_0"]["end_reason"] == "success"
    return successes, env.native.episodes


def paper_replication(preset, run_seed, r):
    env = brids.parallel_env(preset, run_seed=run_seed, replication=r)
    learner = brids.PaperLearner(env)
    successes = 0
    for _ in range(env.native.episodes):
        env.reset()
        while env.agents:
            acts = learner.act_dict(env)
            obs, rew, term, trunc, infos = env.step(acts)
            learner.observe(env, acts)
        learner.end_episode()
        successes += infos["robot_0"]["end_reason"] == "success"
    return successes, env.native.episodes


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--preset", default="B", help="a learner preset (default B)")
    p.add_argument("--replications", type=int, default=20)
    p.add_argument("--run-seed", type=int, default=1)
    p.add_argument("--alpha", type=float, default=0.5)
    p.add_argument("--gamma", type=float, default=0.9)
    p.add_argument("--epsilon", type=float, default=0.1)
    args = p.parse_args(argv)
    t0 = time.perf_counter()
    ours = [q_learning_replication(args.preset, args.run_seed, r, args.alpha, args.gamma, args.epsilon, r)
            for r in range(args.replications)]
    paper = [paper_replication(args.preset, args.run_seed, r) for r in range(args.replications)]
    rate = lambda xs: sum(s for s, _ in xs) / sum(n for _, n in xs)
    print(f"preset {args.preset}, run seed {args.run_seed}, {args.replications} replications "
          f"x {ours[0][1]} episodes, the same beetles and episode seeds for both:")
    print(f"  tabular Q (Python)     success {rate(ours):6.1%}")
    print(f"  the paper's learner    success {rate(paper):6.1%}")
    print(f"  ({time.perf_counter() - t0:.1f} s)")
    return rate(ours), rate(paper)


if __name__ == "__main__":
    main()
