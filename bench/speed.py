#!/usr/bin/env python3
"""The simulator's speed against a reference commit, side by side (docs/BENCHMARKS.md).

Builds the reference commit (default ef7956d) in a git worktree of its own
(/tmp/brids-ref-COMMIT, made when missing, with its own target/) and the current tree,
then runs each workload with both builds in alternation (odd rounds the reference first,
even rounds the current build first) and prints the medians of wall time, CPU time (user
+ system, of the process and its children, from os.wait4) and peak resident memory
(from /usr/bin/time), with the ratios current / reference. Every performance claim in docs/BENCHMARKS.md's
"simulator speed" sections comes from this script.

Each build runs from its own tree, so that it reads its own configs/. Workloads:

  run_b      brids run B --seeds N --threads 1 --quiet --out DIR: 30-episode two-robot
             Experiment B, N replications on one thread (the figure: CPU time)
  run_op     brids run operator --seeds N --threads 1 --quiet --out DIR: one-robot
             operator episodes (CPU time)
  run_op1    brids run operator --seeds 1 --quiet --out DIR: the run directory's fixed
             costs, end to end (wall time; issue 21's target is under 0.2 s)
  default    brids --quiet --out DIR: the default run, 44,800 episodes on every core
             (wall time, and peak memory)
  mem_b      replicate B N (brids-lab's example): N replications of B in memory, no run
             directory (CPU time)

    python3 bench/speed.py                          # every workload, 5 rounds
    python3 bench/speed.py --rounds 3 --only run_b,run_op1
    python3 bench/speed.py --ref 282fd51 --no-build --json /tmp/speed.json

It prints one line per run on stderr, then a Markdown table on stdout. Runs of one
workload print the same result line (for `brids run`, the episodes.csv checksum; for
replicate, its output) when their results agree; the script says when the two builds'
results differ (expected after a model change, a red flag for a bit-identical one).
"""

import argparse
import hashlib
import json
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent


def sh(cmd, cwd, env=None):
    """Runs `cmd`, failing loudly with the end of its output when it fails."""
    out = subprocess.run([str(c) for c in cmd], cwd=cwd, env=env, capture_output=True,
                         text=True)
    if out.returncode != 0:
        sys.exit(f"failed ({out.returncode}): {' '.join(map(str, cmd))} in {cwd}\n"
                 f"{out.stdout[-3000:]}\n{out.stderr[-3000:]}")
    return out.stdout


class Build:
    """One build: a source tree, its target directory, its binaries and its revision."""

    def __init__(self, name, tree):
        self.name, self.tree = name, Path(tree)
        self.target = self.tree / "target"
        self.brids = self.target / "release" / "brids"
        self.replicate = self.target / "release" / "examples" / "replicate"
        rev = sh(["git", "rev-parse", "--short", "HEAD"], self.tree).strip()
        dirty = sh(["git", "status", "--porcelain", "--untracked-files=no"], self.tree)
        self.rev = rev + ("+changes" if dirty.strip() else "")

    def built(self, example):
        return self.brids.exists() and (self.replicate.exists() or not example)

    def build(self, example):
        """`nice -n 10 cargo build --release` of the binary (and the example, when
        `example`: a build of its own, as brids-lab alone has other features)."""
        env = dict(os.environ)
        env.pop("CARGO_TARGET_DIR", None)  # each tree builds into its own target/
        print(f"building {self.name} ({self.rev}) in {self.tree}", file=sys.stderr)
        sh(["nice", "-n", "10", "cargo", "build", "--release", "-p", "brids", "--bin", "brids"],
           self.tree, env)
        if example:
            sh(["nice", "-n", "10", "cargo", "build", "--release", "-p", "brids-lab",
                "--example", "replicate"], self.tree, env)


def reference(commit):
    """The reference build's worktree (made once, reused)."""
    tree = Path(tempfile.gettempdir()) / f"brids-ref-{commit}"
    if not (tree / "Cargo.toml").exists():
        sh(["git", "worktree", "add", "--detach", tree, commit], REPO)
    return Build(f"reference {commit}", tree)


def timed(cmd, cwd):
    """Runs `cmd` (output to files): wall s, CPU s (user + sys), peak RSS KB, stdout.

    The CPU time comes from os.wait4 (the command's and its children's); the peak
    memory from /usr/bin/time's %M, which sees the command alone (the process this
    script forks keeps Python's own high-water mark across exec, so wait4's ru_maxrss
    would never read below Python's size)."""
    with tempfile.TemporaryFile("w+") as fo, tempfile.TemporaryFile("w+") as fe, \
            tempfile.NamedTemporaryFile("r", suffix=".time") as ft:
        t0 = time.perf_counter()
        proc = subprocess.Popen(["/usr/bin/time", "-f", "%M", "-o", ft.name]
                                + [str(c) for c in cmd], cwd=cwd, stdout=fo, stderr=fe)
        _, status, ru = os.wait4(proc.pid, 0)
        wall = time.perf_counter() - t0
        proc.returncode = os.waitstatus_to_exitcode(status)
        fo.seek(0)
        fe.seek(0)
        out, err = fo.read(), fe.read()
        peak = ft.read().strip().splitlines()
    if proc.returncode != 0:
        sys.exit(f"failed ({proc.returncode}): {' '.join(map(str, cmd))} in {cwd}\n"
                 f"{out[-2000:]}\n{err[-2000:]}")
    return wall, ru.ru_utime + ru.ru_stime, int(peak[-1]), out


def run_command(extra):
    """A `brids` workload: the run directory is made fresh, checksummed and removed."""
    def go(b, scratch):
        out = Path(scratch) / f"run-{time.monotonic_ns()}"
        wall, cpu, kb, _ = timed([b.brids] + extra + ["--quiet", "--out", out], b.tree)
        csvs = sorted(out.rglob("episodes.csv"))
        digest = hashlib.sha256(b"".join(p.read_bytes() for p in csvs)).hexdigest()[:16]
        shutil.rmtree(out, ignore_errors=True)
        return wall, cpu, kb, f"episodes.csv sha256 {digest}"
    return go


def workloads(args):
    """name -> (what it runs, the figure it is for, function(build, scratch))."""
    def replicate(preset, n):
        def go(b, scratch):
            wall, cpu, kb, out = timed([b.replicate, preset, n], b.tree)
            return wall, cpu, kb, out.strip()
        return go

    seeds_b, seeds_op = str(args.b_seeds), str(args.op_seeds)
    return {
        "run_b": (f"brids run B --seeds {seeds_b} --threads 1", "cpu",
                  run_command(["run", "B", "--seeds", seeds_b, "--threads", "1"])),
        "run_op": (f"brids run operator --seeds {seeds_op} --threads 1", "cpu",
                   run_command(["run", "operator", "--seeds", seeds_op, "--threads", "1"])),
        "run_op1": ("brids run operator --seeds 1", "wall",
                    run_command(["run", "operator", "--seeds", "1"])),
        "default": ("brids (the default run, every core)", "wall", run_command([])),
        "mem_b": (f"replicate B {args.mem_reps} (in memory)", "cpu",
                  replicate("B", str(args.mem_reps))),
    }


def measure(names, table, ref, cur, rounds):
    """Alternating rounds: raw[name][ref|cur] = list of (wall, cpu, kb); results seen."""
    raw = {n: {"ref": [], "cur": []} for n in names}
    results = {n: {"ref": set(), "cur": set()} for n in names}
    with tempfile.TemporaryDirectory(prefix="brids-speed-") as scratch:
        for rnd in range(rounds):
            order = [("ref", ref), ("cur", cur)]
            if rnd % 2:
                order.reverse()
            for n in names:
                for key, b in order:
                    wall, cpu, kb, result = table[n][2](b, scratch)
                    raw[n][key].append((wall, cpu, kb))
                    results[n][key].add(result)
                    print(f"round {rnd + 1} {n:8} {key}: wall {wall:7.3f} s, cpu {cpu:7.3f} s,"
                          f" peak {kb / 1024:6.1f} MB  [{result}]", file=sys.stderr)
    return raw, results


def report(names, table, raw, results, ref, cur, rounds):
    """The Markdown table of medians and ratios, and notes on differing results."""
    load = os.getloadavg()
    print(f"\nreference {ref.rev} vs current {cur.rev}; {rounds} alternating rounds; "
          f"{time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}; {os.cpu_count()} cores; "
          f"load average {load[0]:.1f} / {load[1]:.1f} / {load[2]:.1f} at the end\n")
    print("| workload | command | figure | reference | current | ratio | wall ratio "
          "| CPU ratio | peak MB ref / cur |")
    print("|---|---|---|---|---|---|---|---|---|")
    med = statistics.median
    for n in names:
        what, fig, _ = table[n]
        m = {k: [med(x[i] for x in raw[n][k]) for i in range(3)] for k in ("ref", "cur")}
        i = 1 if fig == "cpu" else 0
        unit = "CPU s" if fig == "cpu" else "wall s"
        print(f"| {n} | `{what}` | {unit} | {m['ref'][i]:.3f} | {m['cur'][i]:.3f} "
              f"| **{m['cur'][i] / m['ref'][i]:.3f}** | {m['cur'][0] / m['ref'][0]:.3f} "
              f"| {m['cur'][1] / m['ref'][1]:.3f} "
              f"| {m['ref'][2] / 1024:.1f} / {m['cur'][2] / 1024:.1f} |")
    for n in names:
        r, c = results[n]["ref"], results[n]["cur"]
        if len(r) > 1 or len(c) > 1:
            print(f"\nnote: {n}: runs of one build gave different results: {r} / {c}")
        elif r != c:
            print(f"\nnote: {n}: the builds' results differ ({r.pop()} / {c.pop()})")


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--ref", default="ef7956d", help="reference commit (default ef7956d)")
    ap.add_argument("--rounds", type=int, default=5, help="alternating rounds (default 5)")
    ap.add_argument("--only", help="comma-separated workloads (default: all)")
    ap.add_argument("--b-seeds", type=int, default=200, help="seeds for run_b (default 200)")
    ap.add_argument("--op-seeds", type=int, default=200,
                    help="seeds for run_op (default 200)")
    ap.add_argument("--mem-reps", type=int, default=40, help="replications for mem_b")
    ap.add_argument("--no-build", action="store_true",
                    help="use the binaries as they are (each must exist)")
    ap.add_argument("--json", help="also write the raw figures here")
    args = ap.parse_args()

    table = workloads(args)
    names = args.only.split(",") if args.only else list(table)
    unknown = [n for n in names if n not in table]
    if unknown:
        sys.exit(f"unknown workload(s) {unknown}; known: {', '.join(table)}")
    example = "mem_b" in names
    ref, cur = reference(args.ref), Build("current", REPO)
    for b in (ref, cur):
        # The reference's tree does not change: built once, then kept.
        if not (args.no_build or (b is ref and b.built(example))):
            b.build(example)
        if not b.built(example):
            sys.exit(f"{b.name}: no {b.brids}" + (f" or {b.replicate}" if example else ""))
    raw, results = measure(names, table, ref, cur, args.rounds)
    report(names, table, raw, results, ref, cur, args.rounds)
    if args.json:
        Path(args.json).write_text(json.dumps(
            {"ref": ref.rev, "cur": cur.rev, "raw": raw,
             "results": {n: {k: sorted(v) for k, v in r.items()} for n, r in results.items()}},
            indent=1))


if __name__ == "__main__":
    main()
