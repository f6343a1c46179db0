"""placo's walk pattern generator with its whole-body solver, for the samples of a walk: the
CPU time bench_logs.py sets `hubowalk plan` against.

Run with an interpreter that has placo (it pins its own Pinocchio: give it its own
environment, ``python -m venv V && V/bin/pip install placo``):
``V/bin/python benchmarks/placo_cpu.py ROBOT.urdf STEPS STRIDE PERIOD RATE`` prints the CPU
seconds of the whole process. ROBOT.urdf is hubowalk's URDF of the model with a ``trunk``
frame on the pelvis (bench_logs.py writes it). The walk: STEPS footsteps of STRIDE m planned by
placo's repetitive footstep planner, its centre of mass planned by the walk pattern generator
(LIPM), then every 1/RATE s its walk tasks (feet, centre of mass, trunk) solved by its
kinematics solver for the joints: what `hubowalk plan` does for the same samples (generator,
then joints).
"""

from __future__ import annotations

import sys
import time

import numpy as np
import placo


def main() -> None:
    urdf, steps, stride, period, rate = (sys.argv[1], int(sys.argv[2]), float(sys.argv[3]),
                                         float(sys.argv[4]), float(sys.argv[5]))
    c0 = time.process_time()
    robot = placo.HumanoidRobot(urdf)
    p = placo.HumanoidParameters()
    dsp = 0.05
    p.single_support_duration = period * (1 - dsp)
    p.double_support_ratio = dsp / (1 - dsp)
    p.startend_double_support_ratio = 1.5
    p.planned_timesteps = 48
    p.walk_com_height = 0.643
    p.walk_foot_height = 0.03
    p.walk_trunk_pitch = 0.0
    p.walk_foot_rise_ratio = 0.2
    p.feet_spacing = 0.177
    p.foot_length = 0.234
    p.foot_width = 0.14
    p.walk_max_dx_forward = 0.3
    T = np.eye(4)
    T[2, 3] = 0.64
    robot.set_T_world_fbase(T)
    robot.update_kinematics()
    solver = placo.KinematicsSolver(robot)
    solver.mask_fbase(False)
    solver.dt = 1.0 / rate
    tasks = placo.WalkTasks()
    tasks.initialize_tasks(solver, robot)
    T_left, T_right = np.eye(4), np.eye(4)
    T_left[1, 3], T_right[1, 3] = 0.0885, -0.0885
    planner = placo.FootstepsPlannerRepetitive(p)
    planner.configure(stride, 0.0, 0.0, steps)
    footsteps = planner.plan(placo.HumanoidRobot_Side.left, T_left, T_right)
    supports = placo.FootstepsPlanner.make_supports(footsteps, 0.0, True, p.has_double_support(),
                                                    True)
    walk = placo.WalkPatternGenerator(robot, p)
    traj = walk.plan(supports, robot.com_world(), 0.0)
    n = 0
    q = []
    for t in np.arange(traj.t_start, traj.t_end, 1.0 / rate):
        tasks.update_tasks_from_trajectory(traj, t)
        solver.solve(True)
        robot.update_kinematics()
        q.append(robot.state.q.copy())
        n += 1
    c1 = time.process_time()
    print(f"{c1 - c0:.3f} {n} {traj.t_end - traj.t_start:.3f}")


if __name__ == "__main__":
    main()
