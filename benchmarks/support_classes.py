"""What the feet really stand on when a seeded course makes the robot fall.

For every fall in a sweep's ``results.csv`` (``--roughness``, default 10 mm) this rebuilds the
course (``random_course`` of the plan's footholds, seed and roughness: a deterministic
function of them) and, at the step the fall event names as its cause, samples the ground
under the planned soles of the stance foot (the one that carries the body while the other
swings) and of the landing foot on a 21 x 21 grid. Each sole is classed as

- ``flat``: the floor under all of it;
- ``full``: one bump or one pit under all of it;
- ``edge``: an edge crosses the sole: part of it meets the highest ground under it (where a
  rigid sole rests), the rest does not. ``support`` is that supported fraction of the sole;
  ``lever`` the distance (mm) from the ankle to the centre of the supported part, sideways
  (+ outward) and forward: where the sole pivots.

Usage::

    python benchmarks/support_classes.py robustness_all_on/results.csv [--roughness 0.01]
"""

from __future__ import annotations

import argparse
import csv
import math
import re
import sys
from collections import Counter

import numpy as np

from hubowalk.gait import GaitConfig, build
from hubowalk.plan import load_plan
from hubowalk.simscene import SOLE_BACK, SOLE_FRONT, SOLE_WIDTH, footholds, random_course

N = 21


def sole_ground(bumps, x: float, y: float, yaw: float):
    """(N*N,) ground height under the sole's grid and the grid's foot-frame coordinates."""
    a = np.linspace(-SOLE_BACK, SOLE_FRONT, N)
    b = np.linspace(-0.5 * SOLE_WIDTH, 0.5 * SOLE_WIDTH, N)
    A, B = np.meshgrid(a, b)
    A, B = A.ravel(), B.ravel()
    c, s = math.cos(yaw), math.sin(yaw)
    px, py = x + c * A - s * B, y + s * A + c * B
    g = np.zeros(px.shape)
    for bump in bumps:
        inside = (np.abs(px - bump.x) < 0.5 * bump.length) & \
            (np.abs(py - bump.y) < 0.5 * bump.width)
        g = np.where(inside, bump.height if bump.height > 0 else np.minimum(g, bump.height), g)
    return g, A, B


def classify(bumps, x: float, y: float, yaw: float, outward: float):
    """(kind, supported fraction, lever sideways and forward (mm), height (m), outer (mm))."""
    g, A, B = sole_ground(bumps, x, y, yaw)
    top = g.max()
    on = np.abs(g - top) < 1e-6
    frac = float(on.mean())
    if frac > 0.999:
        kind = "flat" if abs(top) < 1e-9 else ("full bump" if top > 0 else "full pit")
        return kind, 1.0, 0.0, 0.0, float(top), 1e3 * 0.5 * SOLE_WIDTH
    # the sole rests on a bump, or on the floor beside a pit
    kind = "edge bump" if top > 0 else "edge pit"
    return (kind, frac, 1e3 * float(B[on].mean()) * outward, 1e3 * float(A[on].mean()),
            float(top), 1e3 * float((B[on] * outward).max()))


def stance_class(frac: float, outer: float) -> str:
    if frac > 0.999:
        return "whole"
    if outer < 15.0:
        return "outer < 15 mm"
    return "part < 50 %" if frac < 0.5 else "part >= 50 %"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("results")
    ap.add_argument("--roughness", type=float, default=0.01)
    ap.add_argument("--plans", default="plans")
    args = ap.parse_args(argv)
    rows = [r for r in csv.DictReader(open(args.results))
            if abs(float(r["roughness"]) - args.roughness) < 1e-9 and r["fell"] == "1"
            and r["disabled"] in ("none", "")]
    cache = {}
    table = Counter()
    at_fall: dict[str, Counter] = {}
    at_fall_land: dict[str, Counter] = {}
    print("plan,seed,cause,step,swing,stance_kind,stance_support,stance_lever_y_mm,"
          "stance_lever_x_mm,stance_h_mm,landing_kind,landing_support,landing_lever_y_mm,"
          "landing_lever_x_mm,landing_h_mm")
    for r in rows:
        name = r["plan"]
        if name not in cache:
            plan = load_plan(f"{args.plans}/{name}.yaml")
            cfg = GaitConfig.from_plan(plan)
            cache[name] = (plan, footholds(plan, cfg), build(plan.steps, cfg).records)
        plan, feet, records = cache[name]
        m = re.search(r"at step (\d+)", r["fall_cause"])
        k = int(m.group(1)) if m else -1
        cause = r["fall_cause"].split(":")[0]
        bumps = random_course(int(r["seed"]), feet, args.roughness)
        if k < 0 or k >= len(records):
            print(f"{name},{r['seed']},{cause},{k},,,,,,,,,,,")
            continue
        rec = records[k]
        # the stance foot: the other side's last foothold before step k
        stance = "left" if rec.swing == "right" else "right"
        start = feet[0 if stance == "left" else 1]
        sx, sy, syaw = start.x, start.y, 0.0
        for j in range(k):
            if records[j].swing == stance:
                sx, sy, syaw = feet[2 + j].x, feet[2 + j].y, feet[2 + j].yaw
        land = feet[2 + k]
        so = 1.0 if stance == "left" else -1.0
        st = classify(bumps, sx, sy, syaw, so)
        la = classify(bumps, land.x, land.y, land.yaw, -so)
        table[(cause, st[0], la[0])] += 1
        at_fall.setdefault(name, Counter())[stance_class(st[1], st[5])] += 1
        at_fall_land.setdefault(name, Counter())[stance_class(la[1], la[5])] += 1
        print(f"{name},{r['seed']},{cause},{k},{rec.swing},{st[0]},{st[1]:.2f},{st[2]:.0f},"
              f"{st[3]:.0f},{1e3 * st[4]:.1f},{la[0]},{la[1]:.2f},{la[2]:.0f},{la[3]:.0f},"
              f"{1e3 * la[4]:.1f}")
    print("\ncause | stance sole | landing sole | falls", file=sys.stderr)
    for (c, s, l), n in sorted(table.items(), key=lambda kv: -kv[1]):
        print(f"{c} | {s} | {l} | {n}", file=sys.stderr)
    seeds = sorted({int(r["seed"]) for r in csv.DictReader(open(args.results))})
    classes = ("whole", "outer < 15 mm", "part < 50 %", "part >= 50 %")
    print("\nstance sole at the fall's step (falls) against at every step (base rate)",
          file=sys.stderr)
    print("| plan | falls | " + " | ".join(classes) + " |", file=sys.stderr)
    print("|---|---|" + "---|" * len(classes), file=sys.stderr)
    lines = []
    for name, (_plan, feet, records) in cache.items():
        base, base_land = Counter(), Counter()
        for seed in seeds:
            bumps = random_course(seed, feet, args.roughness)
            cur = {"left": (feet[0].x, feet[0].y, 0.0), "right": (feet[1].x, feet[1].y, 0.0)}
            for k, rec in enumerate(records):
                st = "left" if rec.swing == "right" else "right"
                c = classify(bumps, *cur[st], 1.0 if st == "left" else -1.0)
                base[stance_class(c[1], c[5])] += 1
                f = feet[2 + k]
                c = classify(bumps, f.x, f.y, f.yaw, -1.0 if st == "left" else 1.0)
                base_land[stance_class(c[1], c[5])] += 1
                cur[rec.swing] = (f.x, f.y, f.yaw)
        n, fc = sum(base.values()), at_fall.get(name, Counter())
        nf = sum(fc.values())
        cells = [f"{fc[c]} ({100 * fc[c] / max(nf, 1):.0f} %; {100 * base[c] / n:.0f} %)"
                 for c in classes]
        print(f"| {name} | {nf} | " + " | ".join(cells) + " |", file=sys.stderr)
        fl = at_fall_land.get(name, Counter())
        lines.append(f"| {name} | {nf} | " + " | ".join(
            f"{fl[c]} ({100 * fl[c] / max(nf, 1):.0f} %; {100 * base_land[c] / n:.0f} %)"
            for c in classes) + " |")
    print("\nlanding sole at the fall's step (falls) against at every step (base rate)",
          file=sys.stderr)
    print("| plan | falls | " + " | ".join(classes) + " |", file=sys.stderr)
    print("|---|---|" + "---|" * len(classes), file=sys.stderr)
    print("\n".join(lines), file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
