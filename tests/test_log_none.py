"""``Simulator.run(log="none")`` is the same run as ``log="full"``, only less of it kept: on
seeded courses (early touch-downs, a trip), over a pit (a landing hold) and in falls,
the summary, the events and every array both logs have are identical, bit for bit."""

import math

import numpy as np
import pytest

from hubowalk.model import RobotModel
from hubowalk.plan import Plan, Step
from hubowalk.recording import FULL, SUMMARY
from hubowalk.simulate import SimOptions, Simulator
from hubowalk.terrain import Bump

MODEL = RobotModel.load()
WALK = Plan(steps=(Step(stride=0.1),) * 6 + (Step(),))
CASES = {
    "seeded": dict(seed=5, roughness=0.01, settle=0.3),
    "rough": dict(seed=2, roughness=0.03, settle=0.3),
    # a 15 mm pit under a landing of the right foot: a landing hold
    "pit": dict(bumps=(Bump(x=0.3, y=-0.1, length=0.3, width=0.18, height=-0.015),),
                settle=0.3),
    "no_controllers": dict(seed=1, roughness=0.02, settle=0.3,
                           disable=frozenset({"damping", "torso_attitude"})),
}


@pytest.mark.parametrize("case", CASES)
def test_log_none_is_the_same_run_as_log_full(case):
    runs = {level: Simulator(WALK, MODEL, SimOptions(**CASES[case])).run(log=level)
            for level in ("none", "full")}
    none, full = runs["none"], runs["full"]
    assert set(none.log.arrays) == set(SUMMARY) and set(full.log.arrays) == set(FULL)
    a, b = none.summary(), full.summary()
    del a["realtime"], b["realtime"]                  # wall time
    assert a.keys() == b.keys()
    if case == "pit":
        # the pit's landing holds while the foot reaches 8 mm and more down (with the load
        # feed-forward each flat landing is a short hold too, of 3-6 mm)
        assert max(none.hold_times) >= 0.08
    for k in a:      # identical floats (NaN where both are NaN)
        assert a[k] == b[k] or (math.isnan(a[k]) and math.isnan(b[k])), (k, a[k], b[k])
    assert [(e.t, e.kind, e.step, e.detail) for e in none.events] == \
        [(e.t, e.kind, e.step, e.detail) for e in full.events]
    assert (none.fell, none.steps_done, none.hold_times) == \
        (full.fell, full.steps_done, full.hold_times)
    assert none.log.n == full.log.n > 0
    for k in SUMMARY:
        x, y = none.log[k], full.log[k]
        if k == "pelvis":            # log none keeps no attitude: NaN there
            assert np.isnan(x[:, 3:]).all()
            x, y = x[:, :3], y[:, :3]
        assert x.tobytes() == y.tobytes(), k


def test_a_log_that_outgrows_its_arrays_keeps_every_row_and_its_joined_views():
    from hubowalk.recording import SimLog

    log = SimLog()
    log.allocate(2, {"t": 1, "pelvis": 6, "qpos": 3}, joined=("t", "pelvis"))
    for i in range(37):                          # doubles from 2 rows to 16, 32, 64
        r = log.row()
        log.block[r] = (i, *(10 * i + k for k in range(6)))       # t, then pelvis
        log.arrays["qpos"][r] = (-i, -2 * i, -3 * i)
    assert log.n == 37 and log.cap >= 37
    i = np.arange(37)
    assert (log["t"][:, 0] == i).all()
    assert (log["pelvis"] == 10 * i[:, None] + np.arange(6)).all()
    assert (log["qpos"] == -i[:, None] * np.arange(1, 4)).all()
    # the joined arrays are still views of the block: a write through one shows in the other
    log.arrays["pelvis"][5, 2] = 0.5
    assert log.block[5, 3] == 0.5
