"""A two-minute walk, whole process, against bare MuJoCo physics for the same simulated time.

Runs, side by side in this run:
1. ``hubowalk simulate`` on a 2-minute forward walk (150 steps of 0.8 s, 70 mm), as a
   process: start-up, plan, generator, kinematics, controllers, sensors, logging to MCAP;
2. a process that loads the same scene and calls ``mujoco.mj_step`` for the same simulated
   time, holding the robot's standing pose with its servos (the floor under everything);
and prints both wall times and their ratio (the issue's aim: at most 1.3x).

Run: python benchmarks/bench_simulate.py
"""

from __future__ import annotations

import os
import platform
import subprocess
import sys
import tempfile
import time

BARE = r"""
import sys, time
import mujoco
from hubowalk.model import builtin_scene
m = mujoco.MjModel.from_xml_path(builtin_scene())
d = mujoco.MjData(m)
# stand: the crouched pose of the walking height, held by the servos
from hubowalk.plan import Plan, Step
from hubowalk.gait import generate
from hubowalk.joints import gait_config, solve_joints
from hubowalk.model import RobotModel
rm = RobotModel.load()
plan = Plan(steps=(Step(),))
traj = generate(plan, config=gait_config(plan, rm))
q0 = solve_joints(rm, traj.t[:1], traj.pos[:1]).qpos()[0]
d.qpos[:] = q0
for i in range(m.nu):
    d.ctrl[i] = d.qpos[m.jnt_qposadr[m.actuator_trnid[i, 0]]]
n = int(round(float(sys.argv[1]) / m.opt.timestep))
for _ in range(n // 10):
    mujoco.mj_step(m, d, 10)
"""


def timed(cmd: list[str]) -> float:
    t0 = time.perf_counter()
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL)
    return time.perf_counter() - t0


def main() -> None:
    with tempfile.TemporaryDirectory() as tmp:
        plan = os.path.join(tmp, "two_minutes.yaml")
        with open(plan, "w") as fh:
            fh.write("name: two minutes\nstart_duration: 1.2\nstop_duration: 1.2\n"
                     "defaults: {period: 0.8}\nsteps:\n  - {stride: 0.07, repeat: 147}\n"
                     "  - {stride: 0.0}\n")
        out = os.path.join(tmp, "walk.mcap")
        sim_time = 1.2 + 148 * 0.8 + 1.2 + 1.0          # start, steps, stop, settle
        hubowalk = [sys.executable, "-m", "hubowalk.cli", "simulate", plan, "-o", out]
        bare = [sys.executable, "-c", BARE, repr(sim_time)]
        timed(bare)                                     # warm the file cache
        runs_h, runs_b = [], []
        for _ in range(3):
            runs_h.append(timed(hubowalk))
            runs_b.append(timed(bare))
        th, tb = min(runs_h), min(runs_b)
        size = os.path.getsize(out) / 1e6
    print(f"machine: {platform.machine()} python {platform.python_version()}, "
          f"{os.cpu_count()} cores")
    print(f"simulated time: {sim_time:.1f} s (1 ms physics, 10 ms control)")
    print(f"hubowalk simulate, whole process: {th:6.2f} s  (log {size:.1f} MB)")
    print(f"bare mj_step, whole process:      {tb:6.2f} s")
    print(f"ratio: {th / tb:.2f}x (aim <= 1.3x); hubowalk runs {sim_time / th:.0f}x real time")


if __name__ == "__main__":
    main()
