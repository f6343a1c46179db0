"""Shared helpers for the tests: the repository's paths and a command-line runner."""

from __future__ import annotations

import os

# offscreen OpenGL for the rendering tests, chosen before anything imports MuJoCo
os.environ.setdefault("MUJOCO_GL", "egl")
from pathlib import Path

import pytest
from click.testing import CliRunner
from hypothesis import settings

# the same examples on every run, so that CI judges the code, not the draw; explore more with
# HUBOWALK_EXAMPLES=... (the gait properties) or a different profile
settings.register_profile("hubowalk", derandomize=True, deadline=None)
settings.load_profile("hubowalk")

from hubowalk.cli import main

ROOT = Path(__file__).resolve().parent.parent
PLANS = ROOT / "plans"
SHIPPED_PLANS = sorted(PLANS.glob("*.yaml"))


@pytest.fixture
def run():
    """Run ``hubowalk ARGS...`` in-process; returns the click Result (exit_code, stdout,
    stderr)."""
    runner = CliRunner()

    def _run(*args: str):
        return runner.invoke(main, [os.fspath(a) for a in args], catch_exceptions=False)

    return _run
