"""Landings into the README's pit at several depths: the largest normal force on a foot over
the robot's weight (over the whole run, and in the 0.8 s from the end of the deepest landing
hold: the pit's own landing), the ticks with both feet under 20 N (airborne), and whether it
fell.

The pit is the README's (``x=1.27, y=0.1, length=0.4, width=0.18``) under the forward walk's
left foot, at depths 10-60 mm; each row also walks the same plan on a flat floor.

Run: python benchmarks/pit_landing.py [--enable NAME,...] [--disable NAME,...]
[--depths 10,20,...] [PLAN.yaml]
"""

from __future__ import annotations

import math
import os
import platform
import sys
from multiprocessing import Pool
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent


def measure(args: tuple[str, float, frozenset[str], frozenset[str]]
            ) -> tuple[float, float, int, bool]:
    from hubowalk.model import RobotModel
    from hubowalk.plan import load_plan
    from hubowalk.simulate import SimOptions, Simulator
    from hubowalk.terrain import Bump

    path, depth, enable, disable = args
    bumps = (Bump(x=1.27, y=0.1, length=0.4, width=0.18, height=-depth),) if depth else ()
    model = RobotModel.load()
    res = Simulator(load_plan(path), model,
                    SimOptions(bumps=bumps, enable=enable, disable=disable)).run()
    weight = 9.81 * model.mass
    fl, fr = res.log["ft_left"][:, 2], res.log["ft_right"][:, 2]
    t = res.log["t"].ravel()
    f = np.maximum(fl, fr)
    holds = [(res.hold_times[i], e.t) for i, e in
             enumerate(e for e in res.events if e.kind == "landing_hold_end")]
    at_pit = math.nan
    if holds:
        t_end = max(holds)[1]
        at_pit = float(f[(t >= t_end) & (t <= t_end + 0.8)].max() / weight)
    return float(f.max() / weight), at_pit, int(((fl < 20.0) & (fr < 20.0)).sum()), \
        bool(res.fell)


def main() -> None:
    argv, enable, disable = sys.argv[1:], frozenset(), frozenset()
    depths = [0, 10, 20, 30, 40, 50, 60]
    while argv and argv[0].startswith("--"):
        opt = argv.pop(0)
        if opt == "--enable":
            enable = frozenset(n for n in argv.pop(0).split(",") if n)
        elif opt == "--disable":
            disable = frozenset(n for n in argv.pop(0).split(",") if n)
        elif opt == "--depths":
            depths = [int(v) for v in argv.pop(0).split(",")]
        else:
            sys.exit(f"unknown option {opt}")
    path = argv[0] if argv else str(ROOT / "plans" / "forward_walk.yaml")
    print(f"{Path(path).stem}, the README's pit; enabled: {', '.join(sorted(enable)) or '-'};"
          f" disabled: {', '.join(sorted(disable)) or '-'}; {platform.machine()}, "
          f"Python {platform.python_version()}\n")
    print("| depth | peak / weight | at the pit's landing | ticks airborne | fell |\n"
          "|---|---|---|---|---|")
    with Pool(min(2, os.cpu_count() or 1)) as pool:
        out = pool.map(measure, [(path, d / 1000.0, enable, disable) for d in depths])
    for d, (peak, at_pit, air, fell) in zip(depths, out):
        print(f"| {d or 'flat'}{' mm' if d else ''} | {peak:.2f} | "
              f"{'-' if math.isnan(at_pit) else f'{at_pit:.2f}'} | {air} | "
              f"{'yes' if fell else 'no'} |")


if __name__ == "__main__":
    main()
