"""SimResult.summary() from a log made by hand: every field against its definition."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hubowalk.plan import Plan, Step
from hubowalk.recording import SimLog
from hubowalk.simulate import SimOptions, SimResult


def result(n: int = 101, fell: bool = False, hold_times=(0.12, 0.3)) -> SimResult:
    t = np.linspace(0.0, 10.0, n)
    log = SimLog()
    log.allocate(n, {"t": 1, "pelvis": 6, "tilt": 1, "zmp": 3, "support": 1})
    for _ in range(n):
        log.row()
    A = log.arrays
    A["t"][:, 0] = t
    A["pelvis"][:, 0] = 0.3 * t            # 3 m forward and 4 m left in 10 s: 5 m
    A["pelvis"][:, 1] = 0.4 * t
    A["tilt"][:, 0] = np.sin(t) * 0.1
    A["support"][:, 0] = np.where(np.arange(n) % 2 == 0, 1, 0)   # single support every other
    margin = np.linspace(-0.01, 0.09, n)
    if n > 8:
        margin[0] = np.nan                 # no foot loaded there: not a margin
    A["zmp"][:, 2] = margin
    return SimResult(plan=Plan(steps=(Step(),)), model=None, options=SimOptions(), terrain=(),
                     log=log, events=[], fell=fell, interrupted=False, steps_done=4,
                     wall_time=2.0, nominal_height=0.64, joint_names=(), actuator_names=(),
                     hold_times=tuple(hold_times))


def test_summary_fields_follow_their_definitions():
    res = result()
    s = res.summary()
    assert s["distance"] == pytest.approx(5.0)
    assert s["sim_time"] == pytest.approx(10.0)
    assert s["speed"] == pytest.approx(0.5)
    assert s["realtime"] == pytest.approx(5.0)
    assert s["steps"] == 4.0
    assert s["landing_holds"] == 2.0 and s["hold_time"] == pytest.approx(0.42)
    assert s["max_tilt"] == pytest.approx(np.max(np.sin(res.t) * 0.1))
    rows = list(range(2, 101, 2))                        # single support, with a margin
    single = np.linspace(-0.01, 0.09, 101)[rows]
    assert s["zmp_margin"] == pytest.approx(single.min())
    assert s["zmp_margin_p05"] == pytest.approx(np.percentile(single, 5))
    assert s["fell"] == 0.0 and result(fell=True).summary()["fell"] == 1.0


def test_summary_of_an_empty_run_has_no_margin():
    res = result(n=0, hold_times=())
    s = res.summary()
    assert s["distance"] == 0.0 and s["sim_time"] == 0.0 and s["speed"] == 0.0
    assert math.isnan(s["zmp_margin"]) and s["landing_holds"] == 0.0
