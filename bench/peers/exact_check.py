"""Independent check of brids-fuzzy's exact centroid on the docs/PAPER.md §6 reward system.

Usage: python3 exact_check.py BRIDS_BINARY [FCL] [--n N] [--seed S]

Draws N (d, e) pairs (seeded: uniform on [-10, 10]^2, plus points on and within 1e-9 of
every input breakpoint, plus the grid of integers), runs `BRIDS fis eval FCL` on them and
compares each output with two references computed here from docs/PAPER.md §6 alone (not from
the FCL):
  * analytic: the aggregated output is piecewise linear; it is linear between consecutive
    points of the set {term vertices} ∪ {pairwise intersections of every line that bounds it
    (term edges, clipping levels)}, so Simpson's rule on each such piece is exact;
  * quadrature: 2·10^6-point midpoint rule (error ~1e-12), a check on the analytic reference.
Prints the largest differences and exits 1 if brids differs from the analytic reference by
more than 1e-9 anywhere (or reports a no-fire where a rule fires).
"""

import argparse
import csv
import io
import random
import subprocess
import sys

try:
    import numpy as np
except ImportError:
    np = None

# docs/PAPER.md §6 sets as point lists (x, membership).
IN_SETS = {
    "VB": [(-10, 1), (-6, 1), (-3, 0)],
    "BD": [(-6, 0), (-3, 1), (0, 0)],
    "NM": [(-3, 0), (0, 1), (3, 0)],
    "GD": [(0, 0), (3, 1), (6, 0)],
    "VG": [(3, 0), (6, 1), (10, 1)],
}
OUT_SETS = {
    "E": [(-1, 1), (-0.5, 0)],
    "D": [(-1, 0), (-0.5, 1), (0, 0)],
    "C": [(-0.5, 0), (0, 1), (0.5, 0)],
    "B": [(0, 0), (0.5, 1), (1, 0)],
    "A": [(0.5, 0), (1, 1)],
}
COLS = ["VG", "GD", "NM", "BD", "VB"]
TABLE = {
    "VG": ["A", "B", "C", "D", "E"],
    "GD": ["B", "C", "C", "D", "E"],
    "NM": ["C", "C", "C", "C", "C"],
    "BD": ["E", "D", "C", "C", "C"],
    "VB": ["E", "D", "C", "C", "C"],
}
LO, HI = -1.0, 1.0


def mf(points, x):
    """Piecewise-linear membership, zero outside [first x, last x]."""
    if x < points[0][0] or x > points[-1][0]:
        return 0.0
    for (x0, m0), (x1, m1) in zip(points, points[1:]):
        if x0 <= x <= x1:
            if x1 == x0:
                return max(m0, m1)
            return m0 + (m1 - m0) * (x - x0) / (x1 - x0)
    return points[-1][1]


def cuts(d, e):
    """Clipping level per output term: max over rules of min(mu_d, mu_e)."""
    level = {t: 0.0 for t in OUT_SETS}
    for row in TABLE:
        for j, col in enumerate(COLS):
            w = min(mf(IN_SETS[row], d), mf(IN_SETS[col], e))
            t = TABLE[row][j]
            level[t] = max(level[t], w)
    return level


def aggregated(level, x):
    return max(min(level[t], mf(pts, x)) for t, pts in OUT_SETS.items())


def analytic(level):
    lines = [(0.0, c) for c in level.values() if c > 0] + [(0.0, 0.0)]
    xs = {LO, HI}
    for pts in OUT_SETS.values():
        for (x0, m0), (x1, m1) in zip(pts, pts[1:]):
            xs.update((x0, x1))
            s = (m1 - m0) / (x1 - x0)
            lines.append((s, m0 - s * x0))
    for i, (s1, b1) in enumerate(lines):
        for s2, b2 in lines[i + 1:]:
            if s1 != s2:
                x = (b2 - b1) / (s1 - s2)
                if LO < x < HI:
                    xs.add(x)
    xs = sorted(xs)
    area = moment = 0.0
    for a, b in zip(xs, xs[1:]):
        fa, fb = aggregated(level, a), aggregated(level, b)
        fm = 0.5 * (fa + fb)
        m = 0.5 * (a + b)
        area += (b - a) * fm
        moment += (b - a) / 6.0 * (a * fa + 4 * m * fm + b * fb)
    return None if area <= 0 else moment / area


def quadrature(level, n=2_000_000):
    h = (HI - LO) / n
    x = LO + h * (np.arange(n) + 0.5)
    agg = np.zeros(n)
    for t, pts in OUT_SETS.items():
        px = np.array([p[0] for p in pts], dtype=float)
        pm = np.array([p[1] for p in pts], dtype=float)
        m = np.interp(x, px, pm, left=0.0, right=0.0)
        agg = np.maximum(agg, np.minimum(m, level[t]))
    area = agg.sum()
    return None if area <= 0 else float((x * agg).sum() / area)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("brids")
    ap.add_argument("fcl", nargs="?", default="configs/fis/reward.fcl")
    ap.add_argument("--n", type=int, default=2000)
    ap.add_argument("--seed", type=int, default=20261213)
    ap.add_argument("--quadrature", type=int, default=50, help="points also checked by quadrature")
    args = ap.parse_args()

    rng = random.Random(args.seed)
    pts = [(rng.uniform(-10, 10), rng.uniform(-10, 10)) for _ in range(args.n)]
    bps = [-10, -6, -3, 0, 3, 6, 10]
    near = [b + o for b in bps for o in (-1e-9, 0.0, 1e-9)]
    near = [v for v in near if -10 <= v <= 10]
    pts += [(a, rng.uniform(-10, 10)) for a in near] + [(rng.uniform(-10, 10), a) for a in near]
    pts += [(float(a), float(b)) for a in range(-10, 11) for b in range(-10, 11)]

    text = "d,e\n" + "".join(f"{d!r},{e!r}\n" for d, e in pts)
    run = subprocess.run([args.brids, "fis", "eval", args.fcl], input=text,
                         capture_output=True, text=True)
    if run.returncode != 0:
        sys.exit(f"exact_check.py: brids fis eval failed:\n{run.stderr}")
    rows = list(csv.reader(io.StringIO(run.stdout)))
    header, rows = rows[0], [r for r in rows[1:] if r]
    if header[:2] != ["d", "e"] or len(rows) != len(pts):
        sys.exit(f"exact_check.py: unexpected output header {header} or {len(rows)} rows")
    col = header.index("reward")

    worst, worst_at, bad, q_worst = 0.0, None, 0, 0.0
    for i, ((d, e), r) in enumerate(zip(pts, rows)):
        if float(r[0]) != d or float(r[1]) != e:
            sys.exit(f"exact_check.py: row {i}: inputs echoed as {r[:2]}, sent {d!r},{e!r}")
        level = cuts(d, e)
        ref = analytic(level)
        ours = None if r[col] == "" else float(r[col])
        if (ref is None) != (ours is None):
            bad += 1
            print(f"no-fire mismatch at d={d!r} e={e!r}: brids {r[col]!r}, reference {ref}")
            continue
        if ref is None:
            continue
        err = abs(ours - ref)
        if err > worst:
            worst, worst_at = err, (d, e, ours, ref)
        if err > 1e-9:
            bad += 1
            if bad <= 10:
                print(f"MISMATCH d={d!r} e={e!r}: brids {ours!r}, exact {ref!r}, diff {err:.3e}")
        if np is not None and i < args.quadrature:
            q = quadrature(level)
            q_worst = max(q_worst, abs(q - ref))
    print(f"points: {len(pts)}; max |brids - analytic| = {worst:.3e}"
          + (f" at d={worst_at[0]!r} e={worst_at[1]!r}" if worst_at else ""))
    if np is not None:
        print(f"reference check: max |analytic - 2e6-point quadrature| over {min(args.quadrature, len(pts))} "
              f"points = {q_worst:.3e}")
    if bad:
        print(f"{bad} point(s) differ by more than 1e-9")
        sys.exit(1)


if __name__ == "__main__":
    main()
