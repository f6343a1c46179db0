"""The family of random plans the balanced pelvis mode is judged on (issue 12's targets).

Periods 0.6-1.2 s, double support 0-30 % of the period, strides -0.1 to 0.3 m, 30 % of the
steps with side steps (to 50 mm; 60 mm when every step is drawn), 30 % with turns (to
10 deg; 15 when every step is drawn). Two kinds of plan:

- *constant parameters*: :data:`CONSTANT_STEPS` steps of one draw and a closing step of the
  same period and double support (steady walking of every kind);
- *every step drawn*: :data:`DRAWN_STEPS` steps drawn anew (reversals, speed changes) and a
  default closing step;
- *side walks* (:func:`random_side_walk`, like ``plans/side_step.yaml``): one foot steps
  out, the other closes up, :data:`SIDE_WALK_STEPS` times, at one period (0.6-1.2 s),
  double support (0-30 %, at least 1 %: the horizon that walks them needs one) and width
  (20-80 mm), either foot first, a third of them also walking along (strides -50 to 100
  mm) and a third turning (to 5 deg a step).

Plan ``seed`` of a kind is drawn from its own generator, ``numpy.random.default_rng((seed,
kind))``, so that a plan is named by its seed alone, whatever else is drawn. The one
definition that ``tests/test_balanced.py`` (a few seeds, Pinocchio's ZMP as the oracle) and
``benchmarks/bench_balanced.py`` (many seeds, counted) both import.
"""

from __future__ import annotations

import math

import numpy as np

from .plan import PelvisMode, Plan, Side, Step

#: steps of one draw in a plan of constant parameters (then a closing step)
CONSTANT_STEPS = 5
#: steps drawn anew in a plan whose every step is drawn (then a closing step)
DRAWN_STEPS = 8
#: steps out and back in a side walk (then a closing step in place)
SIDE_WALK_STEPS = 4


def random_step(rng: np.random.Generator, side_max: float, turn_max_deg: float) -> Step:
    """One step of the family: period, double support, stride; a side step (to
    ``side_max`` m) and a turn (to ``turn_max_deg`` either way) each with probability 0.3."""
    return Step(period=rng.uniform(0.6, 1.2), dsp_ratio=rng.uniform(0.0, 0.3),
                stride=rng.uniform(-0.1, 0.3),
                side=rng.uniform(0.0, side_max) if rng.random() < 0.3 else 0.0,
                turn=math.radians(rng.uniform(-turn_max_deg, turn_max_deg))
                if rng.random() < 0.3 else 0.0)


def random_plan(seed: int, per_step: bool, pelvis: PelvisMode = "balanced") -> Plan:
    """Plan ``seed`` of the family: every step drawn (``per_step``) or constant parameters."""
    rng = np.random.default_rng((seed, int(per_step)))
    if per_step:
        steps = tuple(random_step(rng, 0.06, 15.0) for _ in range(DRAWN_STEPS)) + (Step(),)
    else:
        st = random_step(rng, 0.05, 10.0)
        steps = (st,) * CONSTANT_STEPS + (Step(period=st.period, dsp_ratio=st.dsp_ratio),)
    kind = "every step drawn" if per_step else "constant parameters"
    return Plan(steps=steps, pelvis=pelvis, name=f"random plan {seed} ({kind})")


def random_side_walk(seed: int, pelvis: PelvisMode = "balanced") -> Plan:
    """Side walk ``seed`` (:mod:`hubowalk.random_plans`: its own generator, kind 2)."""
    rng = np.random.default_rng((seed, 2))
    period, dsp = rng.uniform(0.6, 1.2), rng.uniform(0.01, 0.3)
    side = rng.uniform(0.02, 0.08)
    stride = rng.uniform(-0.05, 0.1) if rng.random() < 1.0 / 3.0 else 0.0
    turn = math.radians(rng.uniform(-5.0, 5.0)) if rng.random() < 1.0 / 3.0 else 0.0
    first: Side = "left" if rng.random() < 0.5 else "right"
    out = Step(period=period, dsp_ratio=dsp, stride=stride, side=side, turn=turn)
    back = Step(period=period, dsp_ratio=dsp, stride=stride, side=0.0, turn=turn)
    steps = (out, back) * SIDE_WALK_STEPS + (Step(period=period, dsp_ratio=dsp),)
    return Plan(steps=steps, pelvis=pelvis, first_swing=first,
                name=f"random side walk {seed}")


__all__ = ["CONSTANT_STEPS", "DRAWN_STEPS", "SIDE_WALK_STEPS", "random_step", "random_plan",
           "random_side_walk"]
