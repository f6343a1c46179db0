"""Step plans: strict parsing, defaults in one place, errors that name file, line and key."""

import math

import numpy as np
import pytest
from conftest import SHIPPED_PLANS

from hubowalk.errors import PlanError
from hubowalk.plan import STEP_KEYS, Plan, Step, load_plan, parse_plan


def error_of(text):
    with pytest.raises(PlanError) as info:
        parse_plan(text, "p.yaml")
    return info.value


def test_a_full_plan_parses_with_degrees_turned_into_radians():
    plan = parse_plan("""
name: demo
rate: 200
first_swing: left
defaults: {period: 0.9, sway: 0.04}
steps:
  - {stride: 0.0}
  - {stride: 0.07, turn: 15, repeat: 3}
""")
    assert plan.name == "demo" and plan.rate == 200 and plan.first_swing == "left"
    assert len(plan.steps) == 4
    assert all(s.period == 0.9 and s.sway == 0.04 for s in plan.steps)
    assert plan.steps[1].turn == pytest.approx(math.radians(15))
    assert plan.steps[1] == plan.steps[3]


def test_default_sway_is_the_inverted_pendulums_but_at_least_5_cm():
    # the steady sway of a LIPM (CoM 0.75 m, ZMP alternating at +-0.0885 m every T)
    w = math.sqrt(9.81 / 0.75)
    for T in (0.5, 0.8, 1.2, 1.5):
        lipm = 0.0885 * (1 - 1 / math.cosh(w * T / 2))
        assert Step(period=T).sway == pytest.approx(max(0.05, lipm), abs=1e-12)
    assert Step(period=1.5).sway == pytest.approx(0.0768, abs=1e-4)


def test_derived_defaults_follow_the_period_and_sway():
    s = Step(period=0.75, sway=0.047)
    assert s.alpha == pytest.approx(1 / 0.75) and s.beta == pytest.approx(1 / 0.75)
    # alpha_1 = k (2 d - Sy) / (2 h), k = w^2 h^2, h half the swing (lipm_sway_velocity)
    h = 0.5 * 0.75 * 0.95
    assert s.sway_velocity == pytest.approx(9.81 / 0.75 * h * (2 * 0.0885 - 0.047) / 2)
    # a long double support glides at alpha_1: no more than one sway, no less than 4 Sy/T'
    long = Step(period=1.6, dsp_ratio=0.5, sway=0.06)
    assert long.sway_velocity == pytest.approx(4 * 0.06 / (1.6 * 1.5))
    assert Step(period=0.75, alpha=2.0).alpha == 2.0


def test_default_sway_velocity_keeps_the_pendulums_zmp_on_the_support_ankle():
    # independent truth: the generated pelvis sway, differentiated numerically, through the
    # LIPM's ZMP p = y - y'' z_c / g; at lift-off and at mid-swing it averages to the ankle
    from hubowalk.gait import GaitConfig, generate
    plan = Plan(steps=(Step(period=0.8),) * 6, start_duration=1.2)
    traj = generate(plan, rate=1000.0, config=GaitConfig())
    t, y = traj.t, traj.pelvis[:, 1]
    acc = np.gradient(np.gradient(y, t), t)
    zmp = y - acc * 0.75 / 9.81
    for rec in traj.steps[1:4]:
        sup_y = rec.support[1]
        i1 = np.searchsorted(t, rec.t1 + 0.005)
        im = np.searchsorted(t, 0.5 * (rec.t1 + rec.t2))
        side = math.copysign(1.0, sup_y)
        mean = 0.5 * (zmp[i1] + zmp[im]) * side
        assert mean == pytest.approx(0.0885, abs=0.004)
        # and neither end comes near the sole's edges (70 mm either side of the ankle)
        assert abs(zmp[i1] * side - 0.0885) < 0.045 and abs(zmp[im] * side - 0.0885) < 0.045


def test_every_step_key_has_its_documented_default():
    s = Step()
    for key, spec in STEP_KEYS.items():
        if spec.default is not None:
            assert getattr(s, key) == spec.default, key


def test_a_typo_names_the_line_and_suggests_the_key():
    e = error_of("steps:\n  - {stride: 0.1}\n  - {strid: 0.1}\n")
    assert e.line == 3 and e.where == "steps[1].strid"
    assert "did you mean 'stride'" in str(e)
    assert str(e).startswith("p.yaml:3: steps[1].strid:")


def test_unknown_top_level_key_is_refused():
    e = error_of("step:\n  - {}\n")
    assert e.line == 1 and "did you mean 'steps'" in str(e)


@pytest.mark.parametrize("entry, key", [
    ("{period: 0.1}", "period"), ("{dsp_ratio: 1.0}", "dsp_ratio"),
    ("{stride: 2.0}", "stride"), ("{turn: 90}", "turn"), ("{sway: -0.01}", "sway"),
    ("{lift: 1.0}", "lift"), ("{alpha: -1}", "alpha"), ("{period: fast}", "period"),
    ("{period: .nan}", "period"), ("{repeat: 0}", "repeat"), ("{repeat: 1.5}", "repeat"),
    ("{stride: true}", "stride"),
])
def test_values_out_of_range_are_refused_with_their_line(entry, key):
    e = error_of(f"name: x\nsteps:\n  - {{}}\n  - {entry}\n")
    assert e.line == 4 and e.where == f"steps[1].{key}"


def test_a_swing_too_short_is_refused():
    e = error_of("steps:\n  - {period: 0.3, dsp_ratio: 0.8}\n")
    assert "swing lasts" in str(e) and e.line == 2


def test_invalid_yaml_names_its_line():
    e = error_of("steps:\n  - {stride: 0.1\n  - {}\n")
    assert e.line is not None and "invalid YAML" in str(e)


@pytest.mark.parametrize("text", ["", "steps: []\n", "steps: 3\n", "- 1\n", "name: x\n",
                                  "steps:\n  - 0.1\n", "first_swing: up\nsteps:\n  - {}\n",
                                  "steps:\n  - {}\ndefaults: {repeat: 2}\n",
                                  "steps:\n  - {stride: 0.1, stride: 0.2}\n",
                                  "terrain:\n  - {x: 1}\nsteps:\n  - {}\n",
                                  "rate: 0\nsteps:\n  - {}\n"])
def test_malformed_plans_are_refused(text):
    error_of(text)


def test_terrain_bumps_parse_with_defaults():
    plan = parse_plan("terrain:\n  - {x: 1.0, height: -0.02}\nsteps:\n  - {}\n")
    (b,) = plan.terrain
    assert (b.x, b.y, b.length, b.width, b.height) == (1.0, 0.0, 0.3, 0.6, -0.02)


def test_missing_file_is_a_plan_error(tmp_path):
    with pytest.raises(PlanError, match="no such file"):
        load_plan(tmp_path / "nope.yaml")


@pytest.mark.parametrize("path", SHIPPED_PLANS, ids=lambda p: p.name)
def test_shipped_plans_load(path):
    assert isinstance(load_plan(path), Plan)


def test_marking_time_changes_period_at_the_papers_times():
    plan = load_plan([p for p in SHIPPED_PLANS if p.name == "marking_time.yaml"][0])
    t, changes = plan.start_duration, []
    for prev, step in zip(plan.steps, plan.steps[1:]):
        t += prev.period
        if step.period != prev.period:
            changes.append(round(t, 6))
    assert changes[:3] == [4.875, 10.825, 16.525]
    assert plan.steps[0].sway == pytest.approx(1.4 * 0.047)


def test_a_sway_far_from_the_periods_is_warned_about():
    from hubowalk.plan import sway_warnings

    plan = Plan(steps=(Step(),) + (Step(period=1.2, sway=0.03),) * 3 + (Step(),))
    (line,) = sway_warnings(plan)
    assert line.startswith("steps 1-3: sway 30 mm") and "1.20 s" in line
    assert sway_warnings(Plan(steps=(Step(),) * 4)) == []


# ---------------------------------------------------------------------- hostile values

@pytest.mark.parametrize("text, line, key, words", [
    ("steps:\n  - {stride: " + "9" * 400 + "}\n", 2, "steps[0].stride", "too large"),
    ("rate: " + "9" * 5000 + "\nsteps:\n  - {stride: 0.1}\n", 1, "rate", "invalid value"),
    ("steps:\n  - {dsp_ratio: 5.0e-324}\n", 2, "steps[0].dsp_ratio", "too small"),
    ("start_duration: 5e-324\nsteps:\n  - {stride: 0.1}\n", 1, "start_duration", "out of range"),
    ("# a\x00b\nsteps:\n  - {stride: 0.1}\n", 1, None, "U+0000"),
    ("steps:\n  - {stride: 0.1}\n# \x07\n", 3, None, "U+0007"),
    ("steps: " + "[" * 1000 + "]" * 1000 + "\n", 1, None, "nested too deeply"),
    # refused as it is scanned, at the line of the first bracket too many (PyYAML's scanner
    # would take minutes over 30000 of them)
    ("steps:\n  - {stride: 0.1}\nx: " + "{a: " * 30000 + "\n", 3, None, "nested too deeply"),
    # as deep as a YAML file may nest here: read, then refused for what it says
    ("x: " + "[" * 100 + "]" * 100 + "\nsteps:\n  - {stride: 0.1}\n", 1, "x", "unknown key"),
    ("terrain:\n  - {x: " + "9" * 400 + ", height: 0.1}\nsteps:\n  - {stride: 0.1}\n", 2,
     "terrain[0].x", "too large"),
    ("steps:\n  - {stride: '0.1'}\n", 2, "steps[0].stride", "must be a number"),
])
def test_hostile_values_get_file_line_and_key(text, line, key, words):
    with pytest.raises(PlanError) as info:
        parse_plan(text, "hostile.yaml")
    err = info.value
    assert err.path == "hostile.yaml" and err.line == line and err.where == key, str(err)
    assert words in str(err)


def test_yaml_1_2_floats_are_numbers():
    """PyYAML speaks YAML 1.1, where 1e-1 (no dot) is text; a plan means the number."""
    plan = parse_plan("rate: 1e2\nsteps:\n  - {stride: 1e-1, period: 8E-1, side: +5e-2}\n")
    s = plan.steps[0]
    assert (plan.rate, s.stride, s.period, s.side) == (100.0, 0.1, 0.8, 0.05)
