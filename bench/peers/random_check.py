"""Independent check of brids-fuzzy on random Mamdani systems: exact COG against quadrature.

Usage: python3 random_check.py BRIDS_BINARY [--systems K] [--points P] [--seed S] [--keep DIR]

Generates K random FCL systems (seeded) with two inputs and one output: input terms of every
shape (trian, trape, ramp, rect, point lists, gauss, gbell, sigm); output terms piecewise
linear (trian, trape, ramp, rect, point lists) or, for a fifth of the systems, smooth (gauss,
gbell); random antecedents with AND / OR / NOT / parentheses and WITH weights; random AND
(MIN, PROD, BDIF), OR (MAX, ASUM, BSUM), ACT (MIN, PROD) and ACCU (MAX, BSUM, NSUM);
METHOD COG (or, with --methods, one drawn from the list for piecewise-linear outputs: COA,
and MM / LM / RM as brids-fuzzy defines them, MM = midpoint of the smallest and largest
maximiser). Each system is evaluated by `BRIDS fis eval` at P random points (some outside
the universe, to exercise clamping), and each value is compared with a reference computed
here from the standard Mamdani definitions, pointwise: the implied set of every rule, then
the aggregation, then ∫uμ/∫μ: exactly for piecewise-linear outputs (see exact_reference;
tolerance 1e-10 of the output's width), by the midpoint rule on 2·10^6 points for smooth ones
(with 10^6 points as an error estimate). Prints the worst case; exits 1 and prints the FCL and inputs of any case
that differs by more than the reference's own error allows.
"""

import argparse
import csv
import io
import math
import os
import random
import subprocess
import sys

import numpy as np

N_FINE = 2_000_000


# ------------------------------------------------------------------ terms
def rand_term(rng, lo, hi, smooth_ok, linear_only=False):
    w = hi - lo
    xs = sorted(rng.uniform(lo, hi) for _ in range(4))
    kinds = ["trian", "trape", "ramp", "rect", "points"]
    if smooth_ok and not linear_only:
        kinds += ["gauss", "gbell", "sigm"]
    k = rng.choice(kinds)
    r = lambda v: round(v, 3)  # noqa: E731 - short numbers keep the FCL readable
    if k == "trian":
        a, b, c = r(xs[0]), r(xs[1]), r(xs[3])
        if rng.random() < 0.2:
            a = b  # left shoulder
        if a >= c:
            c = a + 0.5
        return ("trian", (a, b, c))
    if k == "trape":
        a, b, c, d = (r(x) for x in xs)
        if a >= d:
            d = a + 0.5
        return ("trape", (a, b, c, d))
    if k == "ramp":
        s, e = r(xs[0]), r(xs[2])
        if s == e:
            e = s + 0.5
        if rng.random() < 0.5:
            s, e = e, s
        return ("ramp", (s, e))
    if k == "rect":
        s, e = r(xs[0]), r(xs[2])
        if s >= e:
            e = s + 0.5
        return ("rect", (s, e))
    if k == "points":
        n = rng.randint(2, 5)
        px = sorted(r(rng.uniform(lo, hi)) for _ in range(n))
        pts = [(x, round(rng.choice([0.0, 1.0, rng.random()]), 3)) for x in px]
        return ("points", tuple(pts))
    if k == "gauss":
        return ("gauss", (r(rng.uniform(lo, hi)), r(rng.uniform(0.05, 0.4) * w)))
    if k == "gbell":
        return ("gbell", (r(rng.uniform(0.05, 0.4) * w), r(rng.uniform(0.5, 3)), r(rng.uniform(lo, hi))))
    return ("sigm", (r(rng.choice([-1, 1]) * rng.uniform(0.5, 5) / w * 10), r(rng.uniform(lo, hi))))


def term_fcl(t):
    k, p = t
    if k == "points":
        return " ".join(f"({x!r}, {m!r})" for x, m in p)
    return k + " " + " ".join(repr(v) for v in p)


def membership(t, u):
    """Vectorised membership (u a numpy array), the standard definitions."""
    k, p = t
    if k in ("trian", "trape"):
        a, b, c, d = (p[0], p[1], p[1], p[2]) if k == "trian" else p
        y = np.zeros_like(u)
        up = (u >= a) & (u < b)
        y[up] = (u[up] - a) / (b - a)
        y[(u >= b) & (u <= c)] = 1.0
        dn = (u > c) & (u <= d)
        y[dn] = (d - u[dn]) / (d - c)
        return y
    if k == "ramp":
        s, e = p
        return np.clip((u - s) / (e - s), 0.0, 1.0)
    if k == "rect":
        s, e = p
        return ((u >= s) & (u <= e)).astype(float)
    if k == "points":
        px = np.array([q[0] for q in p])
        pm = np.array([q[1] for q in p])
        return np.interp(u, px, pm)  # constant beyond the ends, as IEC 61131-7 reads
    if k == "gauss":
        m, s = p
        return np.exp(-0.5 * ((u - m) / s) ** 2)
    if k == "gbell":
        a, b, c = p
        return 1.0 / (1.0 + np.abs((u - c) / a) ** (2 * b))
    if k == "sigm":
        s, c = p
        return 1.0 / (1.0 + np.exp(-s * (u - c)))
    raise ValueError(k)


def mu1(t, x):
    return float(membership(t, np.array([x], dtype=float))[0])


# ------------------------------------------------------------------ rules
def rand_expr(rng, inputs, depth=0):
    r = rng.random()
    if depth < 2 and r < 0.35:
        op = rng.choice(["AND", "OR"])
        return (op, rand_expr(rng, inputs, depth + 1), rand_expr(rng, inputs, depth + 1))
    if depth < 2 and r < 0.42:
        return ("NOT", rand_expr(rng, inputs, depth + 1))
    v = rng.choice(list(inputs))
    t = rng.choice(list(inputs[v]))
    return ("IS", v, t, rng.random() < 0.2)


def expr_fcl(e):
    if e[0] == "IS":
        return f"{e[1]} IS {'NOT ' if e[3] else ''}{e[2]}"
    if e[0] == "NOT":
        return f"NOT ({expr_fcl(e[1])})"
    return f"({expr_fcl(e[1])} {e[0]} {expr_fcl(e[2])})"


def expr_val(e, mus, ops):
    if e[0] == "IS":
        m = mus[(e[1], e[2])]
        return 1.0 - m if e[3] else m
    if e[0] == "NOT":
        return 1.0 - expr_val(e[1], mus, ops)
    a, b = expr_val(e[1], mus, ops), expr_val(e[2], mus, ops)
    if e[0] == "AND":
        return {"MIN": min(a, b), "PROD": a * b, "BDIF": max(0.0, a + b - 1.0)}[ops["AND"]]
    return {"MAX": max(a, b), "ASUM": a + b - a * b, "BSUM": min(1.0, a + b)}[ops["OR"]]


# ------------------------------------------------------------------ systems
def rand_system(rng, idx, methods=("COG",)):
    methods = list(methods)
    smooth_out = rng.random() < 0.2
    inputs = {}
    uni = {}
    for v in ("x", "y"):
        lo = round(rng.uniform(-20, 5), 2)
        hi = round(lo + rng.uniform(1, 30), 2)
        uni[v] = (lo, hi)
        inputs[v] = {f"t{j}": rand_term(rng, lo, hi, True) for j in range(rng.randint(2, 4))}
    lo = round(rng.uniform(-5, 5), 2)
    hi = round(lo + rng.uniform(0.5, 10), 2)
    out_uni = (lo, hi)
    if smooth_out:
        out_terms = {}
        for j in range(rng.randint(2, 4)):
            t = rand_term(rng, lo, hi, True)
            while t[0] not in ("gauss", "gbell"):
                t = rand_term(rng, lo, hi, True)
            out_terms[f"o{j}"] = t
    else:
        out_terms = {f"o{j}": rand_term(rng, lo, hi, False, True) for j in range(rng.randint(2, 5))}
    ops = {
        "AND": rng.choice(["MIN", "PROD", "BDIF"]),
        "OR": rng.choice(["MAX", "ASUM", "BSUM"]),
        "ACT": rng.choice(["MIN", "PROD"]),
        "ACCU": rng.choice(["MAX", "BSUM", "NSUM"]),
    }
    rules = []
    for _ in range(rng.randint(2, 8)):
        w = 1.0 if rng.random() < 0.6 else round(rng.uniform(0.1, 1.0), 3)
        rules.append((rand_expr(rng, inputs), rng.choice(list(out_terms)), w))
    # Repeat some consequents so rules share output terms (the aggregation must combine them).
    if len(rules) >= 2 and rng.random() < 0.5:
        e, _, w = rules[-1]
        rules[-1] = (e, rules[0][1], w)
    sysd = {"inputs": inputs, "uni": uni, "out_uni": out_uni, "out_terms": out_terms,
            "ops": ops, "rules": rules, "name": f"rand{idx}"}
    if methods != ["COG"] and not smooth_out:
        sysd["method"] = rng.choice(methods)
    return sysd


def system_fcl(s):
    lines = [f"FUNCTION_BLOCK {s['name']}", "VAR_INPUT"]
    lines += [f"    {v} : REAL;" for v in s["inputs"]]
    lines += ["END_VAR", "VAR_OUTPUT", "    z : REAL;", "END_VAR"]
    for v, terms in s["inputs"].items():
        lo, hi = s["uni"][v]
        lines += [f"FUZZIFY {v}", f"    RANGE := ({lo!r} .. {hi!r});"]
        lines += [f"    TERM {n} := {term_fcl(t)};" for n, t in terms.items()]
        lines += ["END_FUZZIFY"]
    lo, hi = s["out_uni"]
    lines += ["DEFUZZIFY z", f"    RANGE := ({lo!r} .. {hi!r});"]
    lines += [f"    TERM {n} := {term_fcl(t)};" for n, t in s["out_terms"].items()]
    lines += [f"    METHOD : {s.get('method', 'COG')};", "END_DEFUZZIFY", "RULEBLOCK rules"]
    lines += [f"    {k} : {v};" for k, v in s["ops"].items()]
    for i, (e, t, w) in enumerate(s["rules"], start=1):
        with_ = f" WITH {w!r}" if w != 1.0 else ""
        lines.append(f"    RULE {i} : IF {expr_fcl(e)} THEN z IS {t}{with_};")
    lines += ["END_RULEBLOCK", "END_FUNCTION_BLOCK", ""]
    return "\n".join(lines)


def reference(s, x, y, n):
    """(COG, fired) by the pointwise Mamdani definition, midpoint rule on n points."""
    pt = {"x": min(max(x, s["uni"]["x"][0]), s["uni"]["x"][1]),
          "y": min(max(y, s["uni"]["y"][0]), s["uni"]["y"][1])}
    mus = {(v, t): mu1(term, pt[v]) for v, terms in s["inputs"].items() for t, term in terms.items()}
    lo, hi = s["out_uni"]
    h = (hi - lo) / n
    u = lo + h * (np.arange(n) + 0.5)
    agg = np.zeros(n)
    fired = False
    term_mu = {}
    for e, t, w in s["rules"]:
        st = expr_val(e, mus, s["ops"]) * w
        if st <= 0:
            continue
        fired = True
        if t not in term_mu:
            term_mu[t] = membership(s["out_terms"][t], u)
        m = term_mu[t]
        implied = np.minimum(m, st) if s["ops"]["ACT"] == "MIN" else m * st
        agg = np.maximum(agg, implied) if s["ops"]["ACCU"] == "MAX" else agg + implied
    if s["ops"]["ACCU"] == "BSUM":
        agg = np.minimum(agg, 1.0)
    area = agg.sum()
    if not fired:
        return None, False
    if area <= 0:
        return None, True
    return float((u * agg).sum() / area), True


def breakpoints(t):
    k, p = t
    if k == "points":
        return [q[0] for q in p]
    return list(p)


def exact_reference(s, x, y):
    """(COG, fired) for piecewise-linear outputs, without sampling.

    Every implied set is linear between its term's breakpoints and the points where the term
    meets its clip level; on each interval between consecutive such points, MAX adds the
    pairwise crossings of the implied lines and BSUM the crossing of their sum with 1. The
    aggregate is then linear inside every final interval (jumps only at the ends), so a
    2-point Gauss-Legendre rule on it, which only samples the interior, is exact for ∫μ and
    ∫uμ.
    """
    pt = {"x": min(max(x, s["uni"]["x"][0]), s["uni"]["x"][1]),
          "y": min(max(y, s["uni"]["y"][0]), s["uni"]["y"][1])}
    mus = {(v, t): mu1(term, pt[v]) for v, terms in s["inputs"].items() for t, term in terms.items()}
    lo, hi = s["out_uni"]
    act, accu = s["ops"]["ACT"], s["ops"]["ACCU"]
    implied = []  # (term, strength)
    for e, t, w in s["rules"]:
        st = expr_val(e, mus, s["ops"]) * w
        if st > 0:
            implied.append((s["out_terms"][t], st))
    if not implied:
        return None, False
    xs = {lo, hi}
    for t, st in implied:
        bp = sorted(b for b in breakpoints(t))
        xs.update(b for b in bp if lo < b < hi)
        if act == "MIN":
            grid = sorted({lo, hi, *[b for b in bp if lo < b < hi]})
            for a, b in zip(grid, grid[1:]):
                if not a + 0.25 * (b - a) < a + 0.75 * (b - a):
                    continue
                fa, fb = interior_line(t, 1.0, "PROD", a, b)
                if fa != fb and min(fa, fb) < st < max(fa, fb):
                    xs.add(a + (st - fa) / (fb - fa) * (b - a))
    xs = sorted(xs)
    final = set(xs)
    for a, b in zip(xs, xs[1:]):
        if not a + 0.25 * (b - a) < a + 0.75 * (b - a):
            continue  # no room for a crossing (and no area worth one)
        lines = [interior_line(t, st, act, a, b) for t, st in implied]
        cands = []
        if accu == "MAX":
            for i, (p0, p1) in enumerate(lines):
                for q0, q1 in lines[i + 1:]:
                    d0, d1 = p0 - q0, p1 - q1
                    if d0 * d1 < 0:
                        cands.append(a + d0 / (d0 - d1) * (b - a))
        elif accu == "BSUM":
            s0, s1 = sum(l[0] for l in lines), sum(l[1] for l in lines)
            if (s0 - 1) * (s1 - 1) < 0:
                cands.append(a + (1 - s0) / (s1 - s0) * (b - a))
        final.update(c for c in cands if a < c < b)
    final = sorted(final)
    g = 0.5 / math.sqrt(3.0)
    area = moment = 0.0
    segs = []  # (a, b, limit at a, limit at b): the aggregate is linear inside each
    for a, b in zip(final, final[1:]):
        if b <= a:
            continue
        m, h = 0.5 * (a + b), b - a
        u1, u2 = m - g * h, m + g * h
        f1, f2 = (aggregate(implied, act, accu, u) for u in (u1, u2))
        area += 0.5 * h * (f1 + f2)
        moment += 0.5 * h * (u1 * f1 + u2 * f2)
        slope = (f2 - f1) / (u2 - u1) if u2 > u1 else 0.0
        segs.append((a, b, f1 - slope * (u1 - a), f2 + slope * (b - u2)))
    if area <= 0:
        return None, True
    method = s.get("method", "COG")
    if method == "COG":
        return moment / area, True
    if method == "COA":
        half, cum = 0.5 * area, 0.0
        for a, b, fa, fb in segs:
            piece = 0.5 * (b - a) * (fa + fb)
            if cum + piece >= half and piece > 0:
                r, k = half - cum, (fb - fa) / (b - a)
                # k/2 τ² + fa τ = r
                tau = r / fa if k == 0 else (-fa + math.sqrt(max(fa * fa + 2 * k * r, 0.0))) / k
                return a + min(max(tau, 0.0), b - a), True
            cum += piece
        return segs[-1][1], True
    top = max(max(fa, fb) for _, _, fa, fb in segs)

    def pick(rel):
        at_max = [x for a, b, fa, fb in segs for x, f in ((a, fa), (b, fb)) if f >= top * (1 - rel)]
        lo_m, hi_m = min(at_max), max(at_max)
        return {"LM": lo_m, "RM": hi_m, "MM": 0.5 * (lo_m + hi_m)}[method]

    # Extrapolating a steep piece's Gauss-point line to its end costs ~1e-16 · slope · |u|,
    # so near-ties (a plateau within 1e-9 of the top, as 0.99999999987 beside 1) cannot be
    # judged here: such points are skipped (AMBIGUOUS), the others must match.
    loose, strict = pick(1e-9), pick(1e-14)
    if loose != strict:
        return AMBIGUOUS, True
    return loose, True


AMBIGUOUS = "ambiguous"


def interior_line(t, st, act, a, b):
    """The implied set's linear piece on (a, b), extended to the ends: (value at a, at b)."""
    q1, q3 = a + 0.25 * (b - a), a + 0.75 * (b - a)
    f1, f3 = (implied_at(t, st, act, u) for u in (q1, q3))
    slope = (f3 - f1) / (q3 - q1)
    return f1 - slope * (q1 - a), f3 + slope * (b - q3)


def implied_at(t, st, act, u):
    m = mu1(t, u)
    return min(m, st) if act == "MIN" else m * st


def aggregate(implied, act, accu, u):
    vals = [implied_at(t, st, act, u) for t, st in implied]
    if accu == "MAX":
        return max(vals)
    tot = sum(vals)
    return min(tot, 1.0) if accu == "BSUM" else tot


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("brids")
    ap.add_argument("--systems", type=int, default=40)
    ap.add_argument("--points", type=int, default=25)
    ap.add_argument("--seed", type=int, default=20261213)
    ap.add_argument("--methods", default="COG",
                    help="comma-separated METHODs for piecewise-linear outputs: COG,COA,MM,LM,RM")
    ap.add_argument("--keep", default=None, help="write each generated FCL into this folder")
    args = ap.parse_args()
    rng = random.Random(args.seed)
    worst = (0.0, None)
    failures = 0
    evaluated = 0
    ambiguous = 0
    for k in range(args.systems):
        s = rand_system(rng, k, args.methods.split(","))
        fcl = system_fcl(s)
        path = os.path.join(args.keep or "/tmp", f"random_check_{k}.fcl")
        if args.keep:
            os.makedirs(args.keep, exist_ok=True)
        with open(path, "w") as f:
            f.write(fcl)
        pts = []
        for _ in range(args.points):
            pv = []
            for v in ("x", "y"):
                lo, hi = s["uni"][v]
                pv.append(rng.uniform(lo - 0.1 * (hi - lo), hi + 0.1 * (hi - lo)))
            pts.append(pv)
        text = "x,y\n" + "".join(f"{a!r},{b!r}\n" for a, b in pts)
        run = subprocess.run([args.brids, "fis", "eval", path], input=text,
                             capture_output=True, text=True)
        if run.returncode != 0:
            msg = run.stderr.strip()
            # A random system may be legitimately invalid (e.g. a term outside its universe).
            print(f"system {k}: rejected: {msg.splitlines()[0] if msg else run.returncode}")
            continue
        rows = [r for r in csv.reader(io.StringIO(run.stdout))][1:]
        lo, hi = s["out_uni"]
        width = hi - lo
        for (a, b), r in zip(pts, rows):
            linear = all(t[0] not in ("gauss", "gbell", "sigm") for t in s["out_terms"].values())
            if linear:
                ref, fired = exact_reference(s, a, b)
            else:
                ref, fired = reference(s, a, b, N_FINE)
            ours = None if r[2] == "" else float(r[2])
            if ref is AMBIGUOUS:
                ambiguous += 1
                continue
            evaluated += 1
            if ref is None or ours is None:
                if (ref is None) != (ours is None):
                    failures += 1
                    print(f"system {k} ({path}) at x={a!r} y={b!r}: brids {r[2]!r}, reference "
                          f"{ref} (fired={fired})")
                continue
            if linear:
                allowed = 1e-10 * width
            else:
                coarse, _ = reference(s, a, b, N_FINE // 2)
                allowed = 10 * abs(ref - coarse) + 1e-9 * width
            err = abs(ours - ref)
            if err / width > worst[0]:
                worst = (err / width, (k, a, b, ours, ref, allowed))
            if err > allowed:
                failures += 1
                print(f"MISMATCH system {k} ({path}) at x={a!r} y={b!r}: brids {ours!r}, "
                      f"reference {ref!r} (±{allowed:.1e}), diff {err:.3e}")
    print(f"evaluated {evaluated} points over {args.systems} systems ({ambiguous} near-tie "
          f"maxima skipped); worst |brids - reference| / "
          f"width = {worst[0]:.2e}" + (f" (system {worst[1][0]})" if worst[1] else ""))
    if failures:
        print(f"{failures} mismatch(es)")
        sys.exit(1)


if __name__ == "__main__":
    main()
