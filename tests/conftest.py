"""Shared helpers for the tests: the repository's paths and a command-line runner."""

from __future__ import annotations

import gc
import os

# offscreen OpenGL for the rendering tests, chosen before anything imports MuJoCo
os.environ.setdefault("MUJOCO_GL", "egl")
from pathlib import Path

import pytest
from click.testing import CliRunner
from hypothesis import settings

# The cyclic garbage collector less often than Python's default (700, 10, 10): the tests make
# and drop many small containers (decoded messages, dicts of rows, matplotlib artists) while
# fixtures keep others alive, and each collection of the oldest generation walks them all.
# Measured on tests/test_cli.py + tests/test_balanced.py (one process): 2.2-2.5 CPU-s of 15
# in the collector, 0.4-0.5 s with these thresholds (benchmarks/README.md, suite_time.py).
# Only when garbage is freed changes, never what a test computes; the forked sweep workers
# inherit it.
gc.set_threshold(10_000, 20, 20)

# the same examples on every run, so that CI judges the code, not the draw; explore more with
# HUBOWALK_EXAMPLES=... (the gait properties) or a different profile
settings.register_profile("hubowalk", derandomize=True, deadline=None)
settings.load_profile("hubowalk")

ROOT = Path(__file__).resolve().parent.parent
PLANS = ROOT / "plans"
SHIPPED_PLANS = sorted(PLANS.glob("*.yaml"))


@pytest.fixture
def run():
    """Run ``hubowalk ARGS...`` in-process; returns the click Result (exit_code, stdout,
    stderr)."""
    from hubowalk.cli import main

    runner = CliRunner()

    def _run(*args: str):
        return runner.invoke(main, [os.fspath(a) for a in args], catch_exceptions=False)

    return _run


@pytest.fixture
def here(run):
    """``hubowalk ARGS`` in this process, as a process's result: ``returncode``, ``stdout``,
    ``stderr`` (for tests written against :func:`subprocess.run`'s result)."""
    from types import SimpleNamespace

    def _here(*args):
        res = run(*args)
        return SimpleNamespace(returncode=res.exit_code, stdout=res.stdout, stderr=res.stderr)

    return _here


@pytest.fixture(scope="session")
def planned(tmp_path_factory):
    """``planned("forward_walk.yaml")``: `hubowalk plan plans/NAME -o FILE` run once per
    session (per xdist worker) for the tests that only read its file or its output; returns
    the click Result and the file (do not change the file)."""
    from hubowalk.cli import main

    made: dict[str, tuple] = {}

    def _planned(name: str):
        if name not in made:
            out = tmp_path_factory.mktemp("planned") / (Path(name).stem + ".mcap")
            res = CliRunner().invoke(main, ["plan", os.fspath(PLANS / name), "-o",
                                            os.fspath(out)], catch_exceptions=False)
            assert res.exit_code == 0, res.output
            made[name] = res, out
        return made[name]

    return _planned


@pytest.fixture(scope="session")
def fig5_mcap(planned) -> Path:
    """`hubowalk plan plans/fig5_crossing.yaml`, planned once for the tests that only read it
    (do not change the file)."""
    return planned("fig5_crossing.yaml")[1]


@pytest.fixture(scope="session")
def turning_mcap(planned) -> Path:
    """`hubowalk plan plans/turning.yaml` (100 Hz), planned once for the tests that only read
    it (do not change the file)."""
    return planned("turning.yaml")[1]


def pytest_configure(config):
    # the mark below, known also when xdist is not loaded (-p no:xdist)
    config.addinivalue_line("markers", "xdist_group(name): run on one pytest-xdist worker")


#: groups that wait more than they compute (Rays starting), handed out first so that the
#: other worker fills the wait
EARLY_GROUPS = ("ray",)


def _group(item) -> str | None:
    """The xdist group of ``item``, named as pytest-xdist names it."""
    names = sorted(str(m.args[0]) for m in item.iter_markers("xdist_group") if m.args)
    return "_".join(names) or None


def pytest_collection_modifyitems(config, items):
    """Under pytest-xdist (``--dist loadgroup``), the tests of a module that share one of its
    module-scoped fixtures (a run simulated once, files planned once) run on one worker, so
    that the fixture is made once rather than once per worker; a test with an xdist_group of
    its own keeps it. Without xdist the mark does nothing.

    The order (xdist hands out the work in it, ``--no-loadscope-reorder``): the early groups,
    then the other groups, most tests first, then the single tests, each in the order of
    their files."""
    _group_by_module_fixtures(items)
    size: dict[str | None, int] = {}
    for item in items:
        size[_group(item)] = size.get(_group(item), 0) + 1

    def rank(item):
        g = _group(item)
        return (0, 0, "") if g in EARLY_GROUPS else (1, -size[g], g) if g else (2, 0, "")

    items.sort(key=rank)                     # stable: the order of the files within a rank


def _group_by_module_fixtures(items) -> None:
    for item in items:
        if item.get_closest_marker("xdist_group") is not None:
            continue
        module = item.module.__name__ if getattr(item, "module", None) else None
        info = getattr(item, "_fixtureinfo", None)
        if module is None or info is None:
            continue
        for name in item.fixturenames:
            defs = info.name2fixturedefs.get(name)
            if defs and defs[-1].scope == "module" and \
                    getattr(defs[-1].func, "__module__", None) == module:
                item.add_marker(pytest.mark.xdist_group(f"{module} fixtures"))
                break
