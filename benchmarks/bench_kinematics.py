"""Leg kinematics speed: vectorized IK throughput and one online IK tick, each against
Pinocchio's forward kinematics of one pose of the same model, measured in this run.

Run: python benchmarks/bench_kinematics.py
"""

from __future__ import annotations

import time

import numpy as np
import pinocchio as pin

from hubowalk.kinematics import leg_fk, leg_ik, leg_ik_tick
from hubowalk.model import RobotModel
from hubowalk.rotations import rot_z


def per_call(fn, n):
    t0 = time.perf_counter()
    for _ in range(n):
        fn()
    return (time.perf_counter() - t0) / n


def main() -> None:
    model = RobotModel.load()
    leg = model.legs["left"]
    rng = np.random.default_rng(0)
    n = 200_000
    q = np.column_stack([rng.uniform(-0.3, 0.3, n), rng.uniform(-0.2, 0.2, n),
                         rng.uniform(-0.8, 0.2, n), rng.uniform(0.2, 1.5, n),
                         rng.uniform(-0.6, 0.3, n), rng.uniform(-0.2, 0.2, n)])
    P = rng.normal(size=(n, 3))
    R = rot_z(rng.uniform(-3, 3, n))
    A, Ra = leg_fk(leg, P, R, q)

    t0 = time.perf_counter()
    leg_ik(leg, P, R, A, Ra)
    t_batch = (time.perf_counter() - t0) / n

    P1, R1, A1, Ra1 = P[0].tolist(), R[0].tolist(), A[0].tolist(), Ra[0].tolist()
    out = np.empty(6)
    t_tick = per_call(lambda: leg_ik_tick(leg, P1, R1, A1, Ra1, out), 50_000)

    pm = pin.buildModelFromMJCF(model.path)
    pd = pm.createData()
    cfg = pin.neutral(pm)
    t_pin = per_call(lambda: pin.forwardKinematics(pm, pd, cfg), 100_000)

    print(f"vectorized IK, one leg: {t_batch * 1e9:8.1f} ns/pose "
          f"({1 / t_batch / 1e6:.2f} M poses/s)")
    print(f"online IK tick (leg_ik_tick, 1 pose): {t_tick * 1e6:7.2f} us")
    print(f"Pinocchio FK, one pose of the whole model: {t_pin * 1e6:.2f} us")
    print(f"ratio vectorized IK per pose / Pinocchio FK: {t_batch / t_pin:.3f}")
    print(f"ratio online IK tick / Pinocchio FK: {t_tick / t_pin:.1f}")


if __name__ == "__main__":
    main()
