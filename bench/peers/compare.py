"""Compare peer engines against brids-fuzzy's exact reward output.

Usage: python3 compare.py --ours OURS.csv --timings TIMINGS.txt
           [--criterion-ns NS] [--peer NAME=FILE.csv ...] [--markdown OUT.md]

OURS.csv and every peer file are CSV with `d,e,reward` (reward empty where no rule fired).
Points are matched by their (d, e) values; a peer may cover a subset of our grid.
TIMINGS.txt holds lines `NAME ns_per_eval_...=X ...` as the timing programs print them (a
name may repeat: its median is used); the name of a timing line matches a peer name, and
`brids-grid` is our own grid timing.
Prints, per peer: time per evaluation, its ratio to ours (to the criterion median and to our
grid timing, measured the same way as fuzzylite's), and mean and max absolute error against
our output, which is exact (analytic centroid), so the errors are the peers' own.
"""

import argparse
import csv
import math
import re
import statistics
import sys


def read_outputs(path: str) -> dict:
    out = {}
    with open(path, newline="") as f:
        rows = csv.reader(f)
        header = next(rows, None)
        if header is None or header[:2] != ["d", "e"] or len(header) < 3:
            sys.exit(f"compare.py: {path}: header must start with `d,e,<output>`, got {header}")
        for lineno, r in enumerate(rows, start=2):
            if not r:
                continue
            try:
                key = (float(r[0]), float(r[1]))
                out[key] = float(r[2]) if r[2] != "" else None
            except (ValueError, IndexError) as err:
                sys.exit(f"compare.py: {path}:{lineno}: {err}")
    return out


def read_timings(path: str) -> dict:
    """Per name, the median of its timing lines (run.sh alternates engines over rounds)."""
    runs = {}
    with open(path) as f:
        for line in f:
            m = re.match(r"^(\S+) ns_per_eval_\w+=([0-9.eE+-]+)", line.strip())
            if m:
                runs.setdefault(m.group(1), []).append(float(m.group(2)))
    return {name: statistics.median(v) for name, v in runs.items()}


def fmt_ns(ns: float) -> str:
    if ns >= 1e6:
        return f"{ns / 1e6:.2f} ms"
    if ns >= 1e3:
        return f"{ns / 1e3:.2f} µs"
    return f"{ns:.0f} ns"


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--ours", required=True)
    ap.add_argument("--timings", required=True)
    ap.add_argument("--criterion-ns", type=float, default=None)
    ap.add_argument("--peer", action="append", default=[], metavar="NAME=FILE")
    ap.add_argument("--markdown", default=None)
    args = ap.parse_args()

    ours = read_outputs(args.ours)
    times = read_timings(args.timings)
    ours_grid = times.get("brids-grid")
    lines = [
        "| engine | points | time / eval | × ours (criterion) | × ours (grid) "
        "| mean abs err | max abs err | worst at (d, e) | no-fire mismatches |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    crit = args.criterion_ns
    lines.append(
        f"| brids-fuzzy (ours) | {len(ours)} | "
        f"{fmt_ns(crit) if crit else '–'} criterion; "
        f"{fmt_ns(ours_grid) if ours_grid else '–'} grid | 1 | 1 | 0 (exact) | 0 | – | – |"
    )
    for spec in args.peer:
        name, _, path = spec.partition("=")
        peer = read_outputs(path)
        errs, worst, worst_at, mismatch, missing = [], -1.0, None, 0, 0
        for key, y in peer.items():
            if key not in ours:
                missing += 1
                continue
            x = ours[key]
            if (x is None) != (y is None):
                mismatch += 1
                continue
            if x is None:
                continue
            err = abs(x - y)
            errs.append(err)
            if err > worst:
                worst, worst_at = err, key
        if missing:
            sys.exit(f"compare.py: {path}: {missing} points are not on our grid")
        if not errs:
            sys.exit(f"compare.py: {path}: no point to compare")
        mean = math.fsum(errs) / len(errs)
        t = times.get(name)
        r_crit = f"{t / crit:.0f}" if (t and crit) else "–"
        r_grid = f"{t / ours_grid:.0f}" if (t and ours_grid) else "–"
        lines.append(
            f"| {name} | {len(peer)} | {fmt_ns(t) if t else '–'} | {r_crit} | {r_grid} "
            f"| {mean:.2e} | {worst:.2e} | ({worst_at[0]:g}, {worst_at[1]:g}) | {mismatch} |"
        )
    table = "\n".join(lines)
    print(table)
    if args.markdown:
        with open(args.markdown, "w") as f:
            f.write(table + "\n")


if __name__ == "__main__":
    main()
