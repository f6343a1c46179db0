"""A sweep's ``enable:`` key: opt-in controller sets switched on, one run each, validated like
``disable:``. Each row must be the simulation the Simulator gives with those controllers on
(run here directly, as the second opinion), the set must show in an ``enabled`` column after
``disabled``, and ``disable:`` must still switch an enabled controller off (a bad ``enable:``
is refused naming the file, line and key: tests/test_sweep.py, with the other bad keys)."""

from __future__ import annotations

import csv
import math
from pathlib import Path

from hubowalk.controllers import OPT_IN
from hubowalk.model import RobotModel
from hubowalk.plan import load_plan
from hubowalk.simulate import SimOptions, Simulator

#: a short walk with a side step: the load feed-forward changes where the pelvis ends
WALK = """name: four steps
defaults: {period: 0.6}
steps:
  - {stride: 0.0}
  - {stride: 0.15, side: 0.04, repeat: 2}
  - {stride: 0.0}
"""



def write(path: Path, text: str) -> Path:
    path.write_text(text)
    return path


def rows_and_header(directory: Path) -> tuple[list[str], list[dict[str, str]]]:
    with open(directory / "results.csv", newline="") as fh:
        header = next(csv.reader(fh))
    with open(directory / "results.csv", newline="") as fh:
        return header, list(csv.DictReader(fh))


def direct(plan_path: Path, **options) -> dict[str, float]:
    """The Simulator's own summary of the run, with ``options``."""
    res = Simulator(load_plan(plan_path), RobotModel.load(),
                    SimOptions(settle=0.3, **options)).run(log="none")
    return res.summary()


def test_enable_switches_an_opt_in_controller_on_and_disable_still_wins(tmp_path, here):
    # the walk below on its 10 mm course 2 is one it changes, by 4 mm of the walk's distance
    # (on a flat floor it moves the feet by less than 0.1 mm: the DCM error stays in its dead
    # band; course 0, used before the landings took millimetres of terrain as the ground,
    # no longer is: 0 of its distance, course 1 0.2 mm)
    name = "step_placement"
    assert name in OPT_IN
    walk = write(tmp_path / "walk.yaml", WALK)
    sweep = write(tmp_path / "sweep.yaml",
                  f"plans: [walk.yaml]\nseeds: [2]\nroughness: [0.01]\n"
                  f"disable: [[], [{name}]]\nenable: [[], [{name}]]\noptions: {{settle: 0.3}}\n")
    res = here("sweep", sweep, "-o", tmp_path / "out", "--workers", "1")
    assert res.returncode == 0, res.stderr
    header, rows = rows_and_header(tmp_path / "out")
    assert header[header.index("disabled") + 1] == "enabled"
    by = {(r["disabled"], r["enabled"]): r for r in rows}
    assert set(by) == {(off, on) for off in ("none", name) for on in ("none", name)}
    assert all(r["error"] == "" for r in rows)
    on = direct(walk, enable=frozenset({name}), seed=2, roughness=0.01)
    off = direct(walk, seed=2, roughness=0.01)
    # the two simulations differ where the pelvis goes: the controller does something here
    assert abs(on["distance"] - off["distance"]) > 1e-4
    for (dis, ena), r in by.items():
        want = on if (ena == name and dis == "none") else off
        assert math.isclose(float(r["distance"]), want["distance"], rel_tol=0, abs_tol=1e-9), \
            (dis, ena)
    # the summary groups by the enabled set too: four groups of one run
    with open(tmp_path / "out" / "summary.csv", newline="") as fh:
        groups = list(csv.DictReader(fh))
    assert sorted((g["disabled"], g["enabled"], g["runs"]) for g in groups) == \
        sorted((dis, ena, "1") for dis, ena in by)


def test_the_sweep_plot_keeps_the_enabled_sets_apart(tmp_path):
    """A summary with an ``enabled`` column: its runs with and without the opt-in controller
    are two series (summed separately), and ``enabled`` is not taken for an option axis."""
    from hubowalk.sweepplot import read_summary, roughness_series

    cols = "plan,roughness,disabled,enabled,runs,falls,success,success_low,success_high," \
           "errors,fall_causes\n"
    rows = ["walk,0.01,none,none,10,3,0.7,0.4,0.9,0,",
            "walk,0.01,none,compliance,10,1,0.9,0.6,1,0,",
            "walk,0.02,none,compliance,10,5,0.5,0.2,0.8,0,"]
    (tmp_path / "summary.csv").write_text(cols + "\n".join(rows) + "\n")
    table = read_summary(str(tmp_path))
    assert "enabled" not in table.axes
    series = roughness_series(table)
    assert series == {("walk", "none"): [(0.01, 10, 3)],
                      ("walk", "none, on: compliance"): [(0.01, 10, 1), (0.02, 10, 5)]}


def test_a_sweep_without_enable_has_no_enabled_column(tmp_path, here):
    write(tmp_path / "walk.yaml", WALK)
    sweep = write(tmp_path / "sweep.yaml",
                  "plans: [walk.yaml]\nseeds: 1\noptions: {settle: 0.3}\n")
    res = here("sweep", sweep, "-o", tmp_path / "out", "--workers", "1")
    assert res.returncode == 0, res.stderr
    header, _ = rows_and_header(tmp_path / "out")
    assert "enabled" not in header
