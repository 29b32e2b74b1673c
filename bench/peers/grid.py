"""Write an N x N grid of (d, e) over [-10, 10]^2 as CSV with the header `d,e`.

Usage: python3 grid.py N OUT.csv

Point i of an axis is (20 i - 10 (N - 1)) / (N - 1), one correctly rounded division, so the
grids of different N agree exactly where they share a point (N = 51 is every other point of
N = 101). Values are written with repr, which round-trips exactly.
"""

import sys


def main() -> None:
    if len(sys.argv) != 3:
        sys.exit("usage: python3 grid.py N OUT.csv")
    n = int(sys.argv[1])
    if n < 2:
        sys.exit("grid.py: N must be at least 2")
    axis = [(20 * i - 10 * (n - 1)) / (n - 1) for i in range(n)]
    with open(sys.argv[2], "w") as f:
        f.write("d,e\n")
        for d in axis:
            for e in axis:
                f.write(f"{d!r},{e!r}\n")


if __name__ == "__main__":
    main()
