"""The docs/PAPER.md §6 reward system in scikit-fuzzy 0.5.0's control API, evaluated over a
grid.

Usage: python skfuzzy_reward.py GRID.csv OUT.csv [--points N]

GRID.csv has the header `d,e`. OUT.csv gets `d,e,reward` (the input fields copied verbatim;
reward empty where scikit-fuzzy reports that no rule fired). Prints one line:
`skfuzzy-N ns_per_eval_mean=<x> evals=<n>`, the wall time of the whole pass divided by the
number of points (one pass only: at several ms per evaluation, a pass of 10^4 points already
averages out the noise).

scikit-fuzzy samples every universe; N is the number of samples of the output universe
[-1, 1] (default 101, i.e. 100 intervals, the same resolution as fuzzylite's default
Centroid). The input universes [-10, 10] are sampled every 0.2 (101 points): every breakpoint
of the input sets is a sample, so fuzzification is exact and all error comes from the output.
Operators: scikit-fuzzy's defaults, which are docs/PAPER.md §6's: AND = fmin, OR = fmax,
implication clips (min), accumulation fmax, defuzzification centroid.
"""

import argparse
import csv
import sys
import time

try:
    import numpy as np
    import skfuzzy as fuzz
    from skfuzzy import control as ctrl
except ImportError as err:  # pragma: no cover - reported to the person running the script
    sys.exit(f"skfuzzy_reward.py: {err}; run bench/peers/run.sh, which installs scikit-fuzzy")

SETS_IN = {
    "VB": ("trap", [-10, -10, -6, -3]),
    "BD": ("tri", [-6, -3, 0]),
    "NM": ("tri", [-3, 0, 3]),
    "GD": ("tri", [0, 3, 6]),
    "VG": ("trap", [3, 6, 10, 10]),
}
SETS_OUT = {
    "E": [-1, -1, -0.5],
    "D": [-1, -0.5, 0],
    "C": [-0.5, 0, 0.5],
    "B": [0, 0.5, 1],
    "A": [0.5, 1, 1],
}
# docs/PAPER.md §6 Table 3: rows d, columns e.
COLS = ["VG", "GD", "NM", "BD", "VB"]
TABLE = {
    "VG": ["A", "B", "C", "D", "E"],
    "GD": ["B", "C", "C", "D", "E"],
    "NM": ["C", "C", "C", "C", "C"],
    "BD": ["E", "D", "C", "C", "C"],
    "VB": ["E", "D", "C", "C", "C"],
}


def build(points: int) -> ctrl.ControlSystemSimulation:
    universe_in = np.linspace(-10.0, 10.0, 101)
    universe_out = np.linspace(-1.0, 1.0, points)
    d = ctrl.Antecedent(universe_in, "d")
    e = ctrl.Antecedent(universe_in, "e")
    reward = ctrl.Consequent(universe_out, "reward", defuzzify_method="centroid")
    for var in (d, e):
        for name, (kind, abc) in SETS_IN.items():
            f = fuzz.trapmf if kind == "trap" else fuzz.trimf
            var[name] = f(var.universe, abc)
    for name, abc in SETS_OUT.items():
        reward[name] = fuzz.trimf(reward.universe, abc)
    rules = [
        ctrl.Rule(d[row] & e[col], reward[TABLE[row][j]])
        for row in TABLE
        for j, col in enumerate(COLS)
    ]
    system = ctrl.ControlSystem(rules)
    # cache=False: every evaluation is computed, not looked up.
    return ctrl.ControlSystemSimulation(system, cache=False)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("grid")
    ap.add_argument("out")
    ap.add_argument("--points", type=int, default=101)
    args = ap.parse_args()

    with open(args.grid, newline="") as f:
        rows = list(csv.reader(f))
    if not rows or rows[0] != ["d", "e"]:
        sys.exit(f"skfuzzy_reward.py: {args.grid}: header must be `d,e`")
    grid = [(r[0], r[1], float(r[0]), float(r[1])) for r in rows[1:] if r]

    sim = build(args.points)
    outputs = []
    t0 = time.perf_counter()
    for _, _, dv, ev in grid:
        sim.input["d"] = dv
        sim.input["e"] = ev
        try:
            sim.compute()
            outputs.append(sim.output["reward"])
        except (ValueError, AssertionError):
            # scikit-fuzzy raises when no rule fired (empty aggregated set).
            outputs.append(None)
    elapsed = time.perf_counter() - t0

    with open(args.out, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["d", "e", "reward"])
        for (dt, et, _, _), y in zip(grid, outputs):
            w.writerow([dt, et, "" if y is None else repr(float(y))])
    print(
        f"skfuzzy-{args.points} ns_per_eval_mean={elapsed / len(grid) * 1e9:.1f} "
        f"evals={len(grid)}"
    )


if __name__ == "__main__":
    main()
