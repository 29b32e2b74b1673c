"""Throughput of the brids environments from Python, beside PettingZoo's fastest
reference environment (classic rock-paper-scissors, rps_v2) in the same run.

One step is one iteration of the paper's task (every robot drives to its point, then
the pumps blow: hundreds of simulator control steps). Random masked actions are drawn
in advance so that the policy costs nothing; medians of --repeats timed runs.

    python python/examples/benchmark.py                 # the figures in docs/PYTHON.md
    python python/examples/benchmark.py --steps 2000 --repeats 3
"""

from __future__ import annotations

import argparse
import platform
import statistics
import time

import numpy as np

import brids


def _median_rate(fn, steps, repeats):
    """Median steps per wall second and per CPU second of this process (all its
    threads): on a machine shared with other work the CPU figure is the one that
    does not depend on the load."""
    wall, cpu = [], []
    for _ in range(repeats):
        t0, c0 = time.perf_counter(), time.process_time()
        n = fn(steps)
        wall.append(n / (time.perf_counter() - t0))
        cpu.append(n / max(time.process_time() - c0, 1e-9))
    return statistics.median(wall), statistics.median(cpu)


def rps(steps):
    from pettingzoo.classic import rps_v2

    env = rps_v2.parallel_env()
    env.reset(seed=0)
    acts = np.random.default_rng(0).integers(0, 3, size=(steps, 2))
    done = 0
    while done < steps:
        if not env.agents:
            env.reset()
        env.step({"player_0": int(acts[done, 0]), "player_1": int(acts[done, 1])})
        done += 1
    return done


def parallel(preset):
    def run(steps):
        env = brids.parallel_env(preset)
        obs, _ = env.reset(seed=0)
        rng = np.random.default_rng(0)
        done = 0
        while done < steps:
            if not env.agents:
                obs, _ = env.reset()
            acts = {a: int(rng.choice(np.flatnonzero(obs[a]["action_mask"]))) for a in env.agents}
            obs, *_ = env.step(acts)
            done += 1
        return done

    return run


def gym_single(steps):
    env = brids.BeetleEnv("II")
    obs, info = env.reset(seed=0)
    rng = np.random.default_rng(0)
    done = 0
    while done < steps:
        a = int(rng.choice(np.flatnonzero(info["action_mask"])))
        obs, r, term, trunc, info = env.step(a)
        done += 1
        if term or trunc:
            obs, info = env.reset()
    return done


def native_single(steps):
    # The native batch of one environment stepped through its per-environment call:
    # the floor under the Python wrappers.
    b = brids.BeetleEnv("II").native
    b.reset_one(0, 0)
    done = 0
    while done < steps:
        b.step_one(0, [0])
        done += 1
        if b.status(0)[2] is not None:
            b.reset_one(0, None)
    return done


def vector(n, threads, preset="II"):
    def run(steps):
        venv = brids.BeetleVectorEnv(n, preset, threads=threads)
        obs, infos = venv.reset(seed=0)
        rng = np.random.default_rng(0)
        calls = max(1, steps // n)
        for _ in range(calls):
            m = infos["action_mask"]
            # First allowed action with a random offset: cheap and always allowed.
            acts = np.argmax(np.roll(m, rng.integers(0, m.shape[1]), axis=1), axis=1)
            obs, r, te, tr, infos = venv.step(acts)
        return calls * n

    return run


def batched(n, threads, preset="B"):
    def run(steps):
        env = brids.BatchedParallelEnv(preset, n, threads=threads)
        obs, infos = env.reset(seed=0)
        calls = max(1, steps // n)
        for _ in range(calls):
            acts = np.argmax(obs["action_mask"], axis=2)
            obs, r, te, tr, infos = env.step(acts)
        return calls * n

    return run


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--steps", type=int, default=20000, help="steps per timed run")
    p.add_argument("--repeats", type=int, default=5)
    p.add_argument("--threads", type=int, default=2, help="worker threads of the vectors")
    args = p.parse_args(argv)
    cases = [
        ("pettingzoo rps_v2 parallel (reference)", rps, args.steps),
        ("brids parallel_env('B'), 2 robots", parallel("B"), args.steps),
        ("brids BeetleEnv('II'), 1 robot", gym_single, args.steps),
        ("brids native step_one('II'), no wrapper", native_single, args.steps),
        ("brids BeetleVectorEnv 64 x 'II', 1 thread", vector(64, 1), args.steps * 4),
        (f"brids BeetleVectorEnv 64 x 'II', {args.threads} threads", vector(64, args.threads), args.steps * 4),
        (f"brids BatchedParallelEnv 64 x 'B', {args.threads} threads", batched(64, args.threads), args.steps * 4),
    ]
    print(f"python {platform.python_version()}, {platform.machine()}, brids {brids.__version__}, "
          f"model {brids.MODEL_VERSION}; median of {args.repeats} runs")
    print(f"{'case':<52} {'steps/s':>12} {'steps/CPU-s':>12}")
    results = {}
    for name, fn, steps in cases:
        rate, cpu = _median_rate(fn, steps, args.repeats)
        results[name] = rate
        print(f"{name:<52} {rate:>12,.0f} {cpu:>12,.0f}", flush=True)
    return results


if __name__ == "__main__":
    main()
