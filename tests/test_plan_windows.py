"""A plan file written a window of samples at a time (planlog.write_plan) holds the messages
the whole-walk writers give, in the same order, in log-time order; read back with the `mcap`
package's reader (not the writer's library)."""

import os

import numpy as np
import pytest
from mcap.reader import make_reader

import hubowalk.planlog as planlog
from hubowalk.gait import generate
from hubowalk.joints import gait_config, plan_joints
from hubowalk.mcaplog import LogWriter
from hubowalk.model import RobotModel
from hubowalk.plan import load_plan
from hubowalk.robotviz import sample_rate, write_robot, write_tf
from hubowalk.zmp import plan_zmp, support_margins

HERE = os.path.dirname(os.path.abspath(__file__))
MODEL = RobotModel.load()


def file_messages(path):
    """(topic, log time ns, bytes) of every message in the file's own order."""
    with open(path, "rb") as fh:
        reader = make_reader(fh, validate_crcs=True)
        return [(c.topic, m.log_time, bytes(m.data))
                for _, c, m in reader.iter_messages(log_time_order=False)]


@pytest.fixture(scope="module")
def walk():
    plan = load_plan(os.path.join(HERE, "..", "plans", "forward_walk.yaml"))
    traj = generate(plan, rate=100, config=gait_config(plan, MODEL))
    joints = plan_joints(MODEL, traj)
    zmp = plan_zmp(MODEL, traj, joints)
    margin, _ = support_margins(MODEL, traj, zmp)
    return traj, joints, zmp, margin


@pytest.mark.parametrize("boundary_at_a_step", [False, True])
def test_windows_give_the_whole_walks_messages_in_order(walk, tmp_path, monkeypatch,
                                                          boundary_at_a_step):
    traj, joints, zmp, margin = walk
    tf_rate = 30.0
    window = 97                   # not a multiple of /tf's step: its samples straddle windows
    if boundary_at_a_step:        # a window starts exactly at a step's lift-off sample
        window = int(np.flatnonzero(np.isclose(traj.t, traj.steps[2].t1))[0])
    assert len(traj.t) > 5 * window
    monkeypatch.setattr(planlog, "WINDOW", window)

    whole = tmp_path / "whole.mcap"
    with LogWriter(whole) as log:
        write_robot(log, MODEL)
        planlog.write_trajectory(log, traj)
        planlog.write_joints(log, "/plan/joints", traj.t, joints.names, joints.q)
        planlog.write_zmp(log, "/plan/zmp", traj.t, zmp, margin)
        write_tf(log, MODEL, traj.t, joints.qpos(), rate=tf_rate)
    windows = tmp_path / "windows.mcap"
    with LogWriter(windows) as log:
        planlog.write_plan(log, MODEL, traj, joints, zmp, margin, tf_rate)

    a, b = file_messages(whole), file_messages(windows)
    assert len(b) == len(a)
    assert b == a
    times = [m[1] for m in b]
    assert all(x <= y for x, y in zip(times, times[1:]))
    counts = {}
    for topic, _, _ in b:
        counts[topic] = counts.get(topic, 0) + 1
    n = len(traj.t)
    assert counts == {"/robot_description": 1, "/scene": 1, "/plan/pelvis": n,
                      "/plan/ankle/left": n, "/plan/ankle/right": n,
                      "/plan/steps": len(traj.steps), "/plan/joints": n, "/plan/zmp": n,
                      "/tf": len(sample_rate(traj.t, tf_rate))}
