"""Write an N x N grid of (d, e) over [-10, 10]^2 as CSV with the header `d,e`.

Usage: python3 grid.py N OUT.csv [--shuffle SEED]

Point i of an axis is (20 i - 10 (N - 1)) / (N - 1), one correctly rounded division, so the
grids of different N agree exactly where they share a point (N = 51 is every other point of
N = 101). Values are written with repr, which round-trips exactly.
With --shuffle the points come in a seeded random order (for timing: consecutive grid points
fire the same rules, which branch predictors learn).
"""

import random
import sys


def main() -> None:
    args = sys.argv[1:]
    seed = None
    if len(args) == 4 and args[2] == "--shuffle":
        seed = int(args[3])
        args = args[:2]
    if len(args) != 2:
        sys.exit("usage: python3 grid.py N OUT.csv [--shuffle SEED]")
    n = int(args[0])
    if n < 2:
        sys.exit("grid.py: N must be at least 2")
    axis = [(20 * i - 10 * (n - 1)) / (n - 1) for i in range(n)]
    points = [(d, e) for d in axis for e in axis]
    if seed is not None:
        random.Random(seed).shuffle(points)
    with open(args[1], "w") as f:
        f.write("d,e\n")
        for d, e in points:
            f.write(f"{d!r},{e!r}\n")


if __name__ == "__main__":
    main()
