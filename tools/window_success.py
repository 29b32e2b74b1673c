#!/usr/bin/env python3
"""Success rates of a finished brids run in a window of episodes, with paired differences.

    tools/window_success.py RUN_DIR [--lo 21 --hi 30] [--pair BASE:OTHER ...]

Per experiment: success % in episodes lo..hi (pooled over replications) with a Wilson
95 % interval, and over all episodes. Per pair: the mean over replications r of
(success rate of OTHER in r) - (success rate of BASE in r), replication r of both having
faced the same beetles, with a 95 % bootstrap interval (10 000 resamples of
replications, seed 1). Reads only RUN_DIR/episodes.csv; the standard library only.
"""
import argparse, collections, csv, math, random

def wilson(k, n, z=1.96):
    if n == 0:
        return (0.0, 0.0)
    p = k / n
    d = 1 + z * z / n
    c = (p + z * z / (2 * n)) / d
    h = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / d
    return (100 * (c - h), 100 * (c + h))

def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("run")
    ap.add_argument("--lo", type=int, default=21)
    ap.add_argument("--hi", type=int, default=30)
    ap.add_argument("--pair", action="append", default=[])
    a = ap.parse_args()
    per = collections.defaultdict(lambda: collections.defaultdict(list))  # exp -> rep -> [0/1]
    allr = collections.defaultdict(list)
    order = []
    with open(a.run + "/episodes.csv") as f:
        for r in csv.DictReader(f):
            e = r["experiment"]
            if e not in order:
                order.append(e)
            ok = r["result"] == "success"
            allr[e].append(ok)
            if a.lo <= int(r["episode"]) <= a.hi:
                per[e][int(r["replication"])].append(ok)
    print(f"| experiment | episodes {a.lo}-{a.hi} (95 % CI) | all episodes | replications |")
    print("|---|---|---|---|")
    for e in order:
        w = [x for v in per[e].values() for x in v]
        k, n = sum(w), len(w)
        lo, hi = wilson(k, n)
        print(f"| {e} | {100*k/max(n,1):.1f} % [{lo:.1f}, {hi:.1f}] | {100*sum(allr[e])/len(allr[e]):.1f} % | {len(per[e])} |")
    if a.pair:
        print()
        print(f"| pair (other - base) | episodes {a.lo}-{a.hi}: paired difference [95 % bootstrap CI] | replications |")
        print("|---|---|---|")
    rng = random.Random(1)
    for p in a.pair:
        base, other = p.split(":")
        reps = sorted(set(per[base]) & set(per[other]))
        diffs = [sum(per[other][r]) / len(per[other][r]) - sum(per[base][r]) / len(per[base][r]) for r in reps]
        m = sum(diffs) / len(diffs)
        boots = sorted(sum(rng.choice(diffs) for _ in diffs) / len(diffs) for _ in range(10000))
        print(f"| {other} - {base} | {100*m:+.1f} pp [{100*boots[249]:+.1f}, {100*boots[9749]:+.1f}] | {len(reps)} |")

main()
