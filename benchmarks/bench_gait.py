"""Gait generation speed: a 1,000-step plan at 1 kHz, batch and online.

Prints, measured side by side in this run:
- batch samples per second of ``hubowalk.gait.generate`` (everything: building the pieces,
  locating each sample's piece, positions and velocities of all 12 channels);
- the floor: the same closed-form functions (a cubic and a cycloid's sine/cosine per channel)
  evaluated with plain numpy over the same time grid, with every per-sample coefficient
  already in place -- and the ratio of the two (the issue's aim: at most 3x);
- the cost of one online tick (``WalkGenerator.sample_with_velocity``), and its ratio to one
  sample of the batch path.

Run: python benchmarks/bench_gait.py
"""

from __future__ import annotations

import math
import platform
import time

import numpy as np

from hubowalk.gait import GaitConfig, WalkGenerator, generate
from hubowalk.plan import Plan, Step


def best(fn, repeat=5):
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


def main() -> None:
    rng = np.random.default_rng(0)
    steps = tuple(Step(period=float(rng.uniform(0.7, 0.95)), stride=float(rng.uniform(0, 0.2)),
                       dsp_ratio=0.05, sway=0.05, turn=math.radians(float(rng.uniform(-5, 5))))
                  for _ in range(1000))
    plan = Plan(steps=steps, rate=1000.0)
    traj = generate(plan)
    n = len(traj.t)

    t_batch = best(lambda: generate(plan), repeat=3)

    # the floor: 12 channels of c0 + c1 u + c2 u^2 + c3 u^3 + c4 sin(w u) + c5 cos(w u), with
    # every per-sample coefficient, u and w precomputed (not timed)
    table = traj.pieces
    k = np.clip(np.searchsorted(table.t_start, traj.t, side="right") - 1, 0,
                len(table.t_start) - 1)
    u = (traj.t - table.t_start[k]) * table.inv_d[k]
    w = table.omega[k]
    C = np.ascontiguousarray(np.moveaxis(table.coef[k], 0, -1))   # (12, 6, N)
    inv = table.inv_d[k]

    def floor():
        s, c = np.sin(w * u), np.cos(w * u)
        pos = ((C[:, 3] * u + C[:, 2]) * u + C[:, 1]) * u + C[:, 0] + C[:, 4] * s + C[:, 5] * c
        vel = ((3 * C[:, 3] * u + 2 * C[:, 2]) * u + C[:, 1] + w * (C[:, 4] * c - C[:, 5] * s)) \
            * inv
        return pos, vel

    pos_f, _ = floor()
    assert np.allclose(pos_f.T, traj.pos, atol=1e-9)
    t_floor = best(floor)

    gen = WalkGenerator(GaitConfig.from_plan(plan))
    gen.extend(plan.steps)
    ticks = traj.t[: 200_000]
    t0 = time.perf_counter()
    for t in ticks:
        gen.sample_with_velocity(t)
    t_online = (time.perf_counter() - t0) / len(ticks)

    print(f"machine: {platform.machine()} {platform.processor() or ''} "
          f"python {platform.python_version()} numpy {np.__version__}")
    print(f"plan: {len(steps)} steps, {traj.duration:.1f} s at 1 kHz = {n} samples x 12 channels")
    print(f"batch generate:  {t_batch * 1e3:8.1f} ms  {n / t_batch / 1e6:6.2f} M samples/s")
    print(f"numpy floor:     {t_floor * 1e3:8.1f} ms  {n / t_floor / 1e6:6.2f} M samples/s")
    print(f"ratio batch / floor: {t_batch / t_floor:.2f}x (aim <= 3x)")
    print(f"online tick:     {t_online * 1e6:8.2f} us/tick "
          f"({t_online / (t_batch / n):.0f}x one batch sample)")


if __name__ == "__main__":
    main()
