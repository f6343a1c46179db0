"""Fall rates on seeded courses: plans x roughness x controllers disabled in turn.

Every cell walks one plan over ``--seeds`` seeded courses (:func:`hubowalk.simscene.random_course`
laid along the plan's own footholds) at one roughness, with all controllers on or with one
switched off, and counts the falls. Prints a Markdown table (falls / courses) and the falls by
cause, and the machine it ran on. Deterministic: the same arguments give the same table.

Run (100 seeds per cell, all cores):
    python benchmarks/robustness.py --seeds 100
A quick look while iterating:
    nice -n 10 python benchmarks/robustness.py --seeds 10 --plans forward_walk --rough 10
"""

from __future__ import annotations

import argparse
import os
import platform
import sys
import time
from collections import Counter
from multiprocessing import Pool
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
PLANS = ("forward_walk", "marking_time", "side_step", "turning", "fast_walk")


def one(job: tuple[str, float, int, tuple[str, ...]]) -> tuple[tuple, bool, str]:
    from hubowalk.joints import gait_config
    from hubowalk.model import RobotModel
    from hubowalk.plan import load_plan
    from hubowalk.simscene import footholds, random_course
    from hubowalk.simulate import SimOptions, Simulator

    name, rough, seed, disabled = job
    plan = load_plan(ROOT / "plans" / f"{name}.yaml")
    model = RobotModel.load()
    course = random_course(seed, footholds(plan, gait_config(plan, model)), rough)
    opt = SimOptions(bumps=course, disable=frozenset(disabled), settle=0.5)
    res = Simulator(plan, model, opt).run()
    cause = ""
    if res.fell:
        falls = [e for e in res.events if e.kind == "fall"]
        cause = falls[-1].detail.split(":")[0] if falls else "fall"
    return (name, rough, disabled), res.fell, cause


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=100)
    ap.add_argument("--plans", nargs="*", default=list(PLANS))
    ap.add_argument("--rough", nargs="*", type=float, default=[5.0, 10.0, 15.0],
                    help="roughness in mm")
    ap.add_argument("--disable", nargs="*", default=None,
                    help="controllers to switch off one at a time (default: every one)")
    ap.add_argument("--workers", type=int, default=os.cpu_count() or 1)
    args = ap.parse_args()
    from hubowalk.controllers import CONTROLLERS

    variants: list[tuple[str, ...]] = [()]
    for c in (CONTROLLERS if args.disable is None else args.disable):
        variants.append((c,))
    jobs = [(p, r / 1000.0, s, v) for p in args.plans for r in args.rough for v in variants
            for s in range(args.seeds)]
    t0 = time.perf_counter()
    falls: Counter = Counter()
    causes: dict[tuple, Counter] = {}
    with Pool(args.workers) as pool:
        for key, fell, cause in pool.imap_unordered(one, jobs, chunksize=2):
            falls[key] += fell
            if fell:
                causes.setdefault(key, Counter())[cause] += 1
    wall = time.perf_counter() - t0
    head = ["plan", "roughness"] + ["all on"] + [f"no {v[0]}" for v in variants[1:]]
    print("| " + " | ".join(head) + " |")
    print("|" + "---|" * len(head))
    for p in args.plans:
        for r in args.rough:
            row = [p, f"{r:g} mm"] + [f"{falls[(p, r / 1000.0, v)]}/{args.seeds}"
                                      for v in variants]
            print("| " + " | ".join(row) + " |")
    print()
    print("falls by cause (all controllers on):")
    for p in args.plans:
        for r in args.rough:
            c = causes.get((p, r / 1000.0, ()))
            if c:
                print(f"  {p} {r:g} mm: " + ", ".join(f"{k} {n}" for k, n in c.most_common()))
    print(f"\n{len(jobs)} runs in {wall:.0f} s on {args.workers} workers; "
          f"{platform.processor() or platform.machine()}, {os.cpu_count()} cores, "
          f"Python {sys.version.split()[0]}")


if __name__ == "__main__":
    main()
