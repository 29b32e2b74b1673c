#!/usr/bin/env python3
"""A flame graph (SVG) from `perf script` output, for docs/BENCHMARKS.md's profiles.

    perf record -F 1500 --call-graph dwarf,16384 -o perf.data -- \
        target/release/brids run B --seeds 60 --threads 1 --quiet --out /tmp/prof-b
    perf script -i perf.data --no-inline | python3 bench/flamegraph.py \
        --focus brids_lab::episode_loop::run_episode --title "brids run B" > flame.svg

(`--no-inline` leaves out the inlined frames, which perf would otherwise look up one by
one, minutes for a few thousand samples; what is inlined counts in its caller.)

Each sample's stack (outermost frame first) is folded into a tree; a frame's width is its
share of the samples. Frames narrower than --min-pct are dropped; Rust hashes
(`::h0123...`) and generic parameters are trimmed from the names. Hovering over a frame
shows its full name, its samples and its percentage. `--folded` prints the folded stacks
(`a;b;c count`) instead.
"""

import argparse
import html
import re
import sys
from collections import defaultdict


def frames(lines):
    """Yields each sample's stack, outermost first, from `perf script` text."""
    stack = []
    for line in lines:
        line = line.rstrip("\n")
        if not line.strip():
            if stack:
                yield list(reversed(stack))
            stack = []
            continue
        if line[0] not in " \t":
            continue  # the sample's header line (command, pid, time, event)
        parts = line.strip().split(None, 1)
        if len(parts) < 2:
            continue
        sym = parts[1]
        sym = re.sub(r"\s+\([^)]*\)$", "", sym)  # the (dso) suffix
        sym = re.sub(r"\+0x[0-9a-f]+$", "", sym)
        stack.append(clean(sym))
    if stack:
        yield list(reversed(stack))


def clean(sym):
    """A shorter name: no hash, no generic parameters, no `<impl ...>` detail."""
    sym = re.sub(r"::h[0-9a-f]{16}$", "", sym)
    out, depth = [], 0
    for ch in sym:
        if ch == "<":
            depth += 1
            if depth == 1:
                out.append("<..>")
            continue
        if ch == ">" and depth:
            depth -= 1
            continue
        if depth == 0:
            out.append(ch)
    # `<impl X for Y>::f` keeps `::f`; `Vec<T>::push` keeps `Vec::push`.
    s = "".join(out).replace("<..>", "").lstrip(":")
    return s or sym


class Node:
    def __init__(self, name):
        self.name, self.count, self.kids = name, 0, {}


def focus_on(st, name):
    """The stack from the outermost frame called `name` on; `[outside name]` without one
    (so that the widths stay shares of all samples)."""
    if name is None:
        return st
    if name in st:
        return st[st.index(name):]
    return [f"[outside {name}]"]


def fold(stacks, skip_outer, focus=None):
    root = Node("all")
    for st in stacks:
        st = st[skip_outer:] if len(st) > skip_outer else st
        st = focus_on(st, focus)
        node = root
        node.count += 1
        for f in st:
            node = node.kids.setdefault(f, Node(f))
            node.count += 1
    return root


def colour(name):
    h = sum(ord(c) for c in name)
    if "brids_sim" in name:
        return f"rgb({220 + h % 30},{110 + h % 60},{40 + h % 30})"
    if "brids_learn" in name or "brids_fuzzy" in name:
        return f"rgb({90 + h % 40},{160 + h % 50},{210 + h % 40})"
    if "brids_geom" in name or "brids_env" in name:
        return f"rgb({230 + h % 20},{180 + h % 50},{60 + h % 30})"
    return f"rgb({200 + h % 50},{200 + h % 40},{150 + h % 40})"


def svg(root, title, min_pct, width=1200, row=16):
    total = root.count
    rects = []

    def walk(node, x, depth):
        rects.append((node, x, depth))
        cx = x
        for k in sorted(node.kids.values(), key=lambda n: n.name):
            if 100.0 * k.count / total >= min_pct:
                walk(k, cx, depth + 1)
            cx += k.count

    walk(root, 0, 0)
    depth_max = max(d for _, _, d in rects)
    height = (depth_max + 1) * row + 50
    out = [f'<svg xmlns="http://www.w3.org/2000/svg" width="{width}" height="{height}" '
           f'font-family="monospace" font-size="11">',
           f'<rect width="100%" height="100%" fill="#fbfbf6"/>',
           f'<text x="{width / 2}" y="20" text-anchor="middle" font-size="15">'
           f'{html.escape(title)}</text>',
           f'<text x="{width / 2}" y="36" text-anchor="middle" fill="#555">{total} samples; '
           f'frames under {min_pct} % omitted; hover for names</text>']
    scale = (width - 20) / total
    for node, x, d in rects:
        w = node.count * scale
        y = height - (d + 1) * row - 4
        pct = 100.0 * node.count / total
        label = html.escape(node.name)
        out.append(f'<g><title>{label} ({node.count} samples, {pct:.1f} %)</title>'
                   f'<rect x="{10 + x * scale:.1f}" y="{y}" width="{max(w - 0.5, 0.1):.1f}" '
                   f'height="{row - 1}" fill="{colour(node.name)}" rx="2"/>')
        chars = int(w / 6.6)
        if chars >= 4:
            text = node.name if len(node.name) <= chars else node.name[: chars - 2] + ".."
            out.append(f'<text x="{10 + x * scale + 3:.1f}" y="{y + row - 4}">'
                       f'{html.escape(text)}</text>')
        out.append("</g>")
    out.append("</svg>")
    return "\n".join(out)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--title", default="flame graph")
    ap.add_argument("--min-pct", type=float, default=0.3)
    ap.add_argument("--skip-outer", type=int, default=0,
                    help="drop this many outermost frames (start-up glue)")
    ap.add_argument("--focus", metavar="FRAME",
                    help="start every stack at this frame (e.g. the episode loop); samples "
                         "outside it form one frame of their own")
    ap.add_argument("--folded", action="store_true", help="print folded stacks")
    args = ap.parse_args()
    stacks = list(frames(sys.stdin))
    if not stacks:
        sys.exit("no samples in the input (is it `perf script` output?)")
    if args.folded:
        counts = defaultdict(int)
        for st in stacks:
            counts[";".join(focus_on(st, args.focus))] += 1
        for k, v in sorted(counts.items()):
            print(f"{k} {v}")
        return
    print(svg(fold(stacks, args.skip_outer, args.focus), args.title, args.min_pct))


if __name__ == "__main__":
    main()
