"""`hubowalk sweep`: real, small sweeps (a five-step walk, a few seeds and roughness levels; a
four-step one on Ray), the same rows serially, on two worker processes and on a local Ray;
resumed after an interruption to the same rows; bad sweep files refused; error rows that do
not stop it; the summary's rates and Wilson intervals computed here from the formula."""

from __future__ import annotations

import csv
import fcntl
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest
from mcap.reader import make_reader

from hubowalk.gait import generate
from hubowalk.joints import gait_config
from hubowalk.model import RobotModel
from hubowalk.plan import load_plan
from hubowalk.simulate import SimOptions, Simulator

#: the columns docs/interfaces.md fixes
INTERFACE_COLUMNS = ("plan", "seed", "roughness", "disabled", "fell", "fall_time", "distance",
                     "end_error", "max_tilt", "holds", "zmp_margin_p05", "sim_time", "wall_s",
                     "error")
SUMMARY_COLUMNS = ("runs", "falls", "success", "success_low", "success_high")

#: four 150 mm strides between two steps in place: at 20 mm seed 1 falls with the damping
#: and without, seed 0 stands (with five strides the same; with three none falls since
#: landings take millimetres of terrain as the ground, ``ground_found``)
WALK = """name: five steps
defaults: {period: 0.6}
steps:
  - {stride: 0.0}
  - {stride: 0.15, repeat: 4}
  - {stride: 0.0}
"""
#: one plan, 2 seeds, 2 levels (at 20 mm some seeds fall), 2 controller sets: 8 runs
SWEEP = """name: test sweep
plans: [walk.yaml]
seeds: 2
roughness: [0.01, 0.02]
disable: [[], [damping]]
options: {settle: 0.3}
log: none
"""
KEYS = ("plan", "seed", "roughness", "disabled", "settle")


def write(path: Path, text: str) -> Path:
    path.write_text(text)
    return path


@pytest.fixture(scope="module")
def course(tmp_path_factory):
    d = tmp_path_factory.mktemp("sweep")
    write(d / "walk.yaml", WALK)
    return write(d / "sweep.yaml", SWEEP)


def read_rows(directory) -> list[dict[str, str]]:
    with open(os.path.join(directory, "results.csv"), newline="") as fh:
        return list(csv.DictReader(fh))


def comparable(rows) -> list[tuple]:
    """Rows sorted by their run, without the wall time."""
    return sorted(tuple((k, v) for k, v in r.items() if k != "wall_s") for r in rows)


def sweep_here(*args) -> SimpleNamespace:
    """``hubowalk ARGS`` in this process, for a module's fixture (``here`` is per test)."""
    from click.testing import CliRunner

    from hubowalk.cli import main

    res = CliRunner().invoke(main, [os.fspath(a) for a in args], catch_exceptions=False)
    return SimpleNamespace(returncode=res.exit_code, stdout=res.stdout, stderr=res.stderr)


#: the tests that compare with the serial sweep run on one xdist worker, which runs it once
SERIAL = pytest.mark.xdist_group("serial sweep")


@pytest.fixture(scope="module")
def serial(course, tmp_path_factory):
    """The sweep run serially in this process: the rows the other ways must give."""
    out = tmp_path_factory.mktemp("serial") / "out"
    res = sweep_here("sweep", course, "-o", out, "--workers", "1")
    assert res.returncode == 0, res.stderr
    return out, read_rows(out), res


@SERIAL
def test_serial_sweep_has_every_run_once_with_the_interface_columns(serial):
    out, rows, res = serial
    with open(out / "results.csv", newline="") as fh:
        header = next(csv.reader(fh))
    assert all(c in header for c in INTERFACE_COLUMNS)
    assert "fall_cause" in header and "settle" in header
    keys = {tuple(r[k] for k in KEYS) for r in rows}
    want = {("walk", str(s), repr(r), off, "0.3") for s in range(2) for r in (0.01, 0.02)
            for off in ("none", "damping")}
    assert keys == want and len(rows) == 8
    assert all(r["error"] == "" for r in rows)
    falls = [r for r in rows if r["fell"] == "1"]
    # at 20 mm some seeds fall and some do not: a sweep that can tell them apart
    assert 0 < len(falls) < len(rows)
    for r in falls:
        assert 0.0 < float(r["fall_time"]) <= float(r["sim_time"]) + 1e-9
        assert r["fall_cause"]
    for r in rows:
        if r["fell"] == "0":
            assert r["fall_time"] == "" and r["fall_cause"] == ""
    # the summary table is shown
    assert "success" in res.stdout and "walk" in res.stdout


@SERIAL
def test_a_row_is_what_the_simulator_gives_for_its_seed_and_options(course, serial):
    """The row of one run against a Simulator built here with the same options, and the end
    error against the generator's planned end."""
    _, rows, _ = serial
    row = next(r for r in rows if r["seed"] == "1" and r["roughness"] == "0.02"
               and r["disabled"] == "damping")
    plan = load_plan(course.parent / "walk.yaml")
    model = RobotModel.load()
    res = Simulator(plan, model, SimOptions(seed=1, roughness=0.02, settle=0.3,
                                            disable=frozenset({"damping"}))).run()
    s = res.summary()
    assert row["fell"] == ("1" if res.fell else "0")
    assert float(row["distance"]) == s["distance"]
    assert float(row["sim_time"]) == s["sim_time"]
    assert float(row["max_tilt"]) == s["max_tilt"]
    assert int(row["holds"]) == sum(e.kind == "landing_hold_end" for e in res.events)
    end = generate(plan, config=gait_config(plan, model)).pelvis[-1, :2]
    assert float(row["end_error"]) == pytest.approx(np.hypot(*(res.log["pelvis"][-1, :2]
                                                                - end)), abs=1e-12)


def wilson_by_hand(k: int, n: int, z: float = 1.959963984540054) -> tuple[float, float]:
    """Wilson (1927) score interval: (p + z^2/2n -+ z sqrt(p(1-p)/n + z^2/4n^2)) / (1 + z^2/n)."""
    p = k / n
    centre = p + z * z / (2 * n)
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n))
    return (centre - half) / (1 + z * z / n), (centre + half) / (1 + z * z / n)


@SERIAL
def test_summary_rates_and_wilson_intervals_computed_independently(serial):
    out, rows, _ = serial
    with open(out / "summary.csv", newline="") as fh:
        summary = list(csv.DictReader(fh))
    assert all(c in summary[0] for c in SUMMARY_COLUMNS)
    assert len(summary) == 4         # 2 levels x 2 controller sets
    for g in summary:
        mine = [r for r in rows if (r["plan"], r["roughness"], r["disabled"], r["settle"])
                == (g["plan"], g["roughness"], g["disabled"], g["settle"])]
        n = len(mine)
        falls = sum(r["fell"] == "1" for r in mine)
        assert int(g["runs"]) == n == 2 and int(g["falls"]) == falls
        assert float(g["success"]) == pytest.approx((n - falls) / n, abs=1e-12)
        lo, hi = wilson_by_hand(n - falls, n)
        assert float(g["success_low"]) == pytest.approx(lo, abs=1e-9)
        assert float(g["success_high"]) == pytest.approx(hi, abs=1e-9)
    # a textbook value: 0 of 10 gives [0, 0.2775] (Agresti and Coull 1998)
    assert wilson_by_hand(0, 10)[1] == pytest.approx(0.2775, abs=1e-4)


@SERIAL
def test_two_worker_processes_give_the_rows_of_the_serial_sweep(course, serial, tmp_path, here):
    """The two workers are processes forked from this one (a process of its own for the
    command is tested by the Ctrl-C and kill -9 tests below)."""
    _, rows, _ = serial
    res = here("sweep", course, "-o", tmp_path / "out", "--workers", "2")
    assert res.returncode == 0, res.stderr
    assert "2 worker processes" in res.stderr
    assert comparable(read_rows(tmp_path / "out")) == comparable(rows)


#: the Ray sweeps: a four-step walk on 3 seeds x 2 levels (at 25 mm two of the three fall):
#: six runs, more than a Ray is handed at once (two per CPU), so that its queue refills
SHORT_WALK = """name: four steps
defaults: {period: 0.6}
steps:
  - {stride: 0.0}
  - {stride: 0.15, repeat: 2}
  - {stride: 0.0}
"""
RAY_SWEEP = """name: ray sweep
plans: [short.yaml]
seeds: 3
roughness: [0.01, 0.025]
options: {settle: 0.3}
log: none
"""
#: the two Ray tests on one xdist worker, handed out first (tests/conftest.py): the cluster
#: of the second starts first, and comes up (mostly waiting) while this process computes the
#: serial rows and runs the first test's Ray; the serial rows computed once for both
RAY = pytest.mark.xdist_group("ray")


class RayHead:
    """`ray start --head --block` as a user starts a cluster outside the sweep: a process of
    its own (the Ray's processes its children, stopped with it), two CPUs, a free port, its
    files in a temp dir of its own (short: Ray's socket paths are in it)."""

    def __init__(self, cpus: int = 2) -> None:
        import tempfile

        self.temp = tempfile.mkdtemp(prefix="ray", dir="/tmp")
        ray_cli = os.path.join(os.path.dirname(sys.executable), "ray")
        with open(os.path.join(self.temp, "head.log"), "w") as log:
            self.proc = subprocess.Popen(
                [ray_cli, "start", "--head", "--block", "--port", "0", "--num-cpus",
                 str(cpus), "--include-dashboard", "false", "--include-log-monitor", "false",
                 "--disable-usage-stats", "--temp-dir", self.temp],
                stdout=log, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL)

    def address(self, timeout: float = 120.0) -> str:
        """The GCS address the head writes into its temp dir once it is up."""
        path, end = os.path.join(self.temp, "ray_current_cluster"), time.monotonic() + timeout
        while time.monotonic() < end and self.proc.poll() is None:
            if os.path.exists(path):
                with open(path) as fh:
                    if address := fh.read().strip():
                        return address
            time.sleep(0.05)
        with open(os.path.join(self.temp, "head.log")) as fh:
            pytest.fail(f"`ray start --head` did not come up:\n{fh.read()[-2000:]}")

    def stop(self) -> None:
        """Ask it to stop (its processes end while the tests go on)."""
        if self.proc.poll() is None:
            self.proc.terminate()

    def close(self) -> None:
        import shutil

        self.stop()
        try:
            self.proc.wait(60)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait(10)
        shutil.rmtree(self.temp, ignore_errors=True)


@pytest.fixture(scope="module")
def ray_head():
    """A Ray cluster started outside the sweep, starting before the serial rows (name this
    fixture before ``ray_course``)."""
    pytest.importorskip("ray")
    head = RayHead()
    yield head
    head.close()


@pytest.fixture(scope="module")
def ray_course(tmp_path_factory):
    """The Ray sweep and its rows run serially in this process."""
    d = tmp_path_factory.mktemp("ray")
    write(d / "short.yaml", SHORT_WALK)
    sweep = write(d / "sweep.yaml", RAY_SWEEP)
    res = sweep_here("sweep", sweep, "-o", d / "serial", "--workers", "1")
    assert res.returncode == 0, res.stderr
    rows = read_rows(d / "serial")
    assert len(rows) == 6 and 0 < sum(r["fell"] == "1" for r in rows) < 6
    return sweep, rows


@RAY
def test_a_local_ray_gives_the_rows_of_the_serial_sweep(ray_head, ray_course, tmp_path, here):
    """`--ray auto` starts a Ray of its own, of one CPU here (the cluster of the next test has
    two: runs on two Ray workers at once), even with that cluster running on this machine
    (it is starting meanwhile), run in this process (the Ray's own processes run the tasks),
    and shuts it down at the end."""
    ray = pytest.importorskip("ray")
    sweep, rows = ray_course
    assert not ray.is_initialized()
    res = here("sweep", sweep, "-o", tmp_path / "out", "--ray", "auto", "--workers", "1")
    assert res.returncode == 0, res.stderr
    assert "Ray (auto)" in res.stderr
    assert not ray.is_initialized()              # the Ray it started is shut down
    assert comparable(read_rows(tmp_path / "out")) == comparable(rows)


@RAY
def test_a_sweep_joins_a_running_ray_cluster_by_its_address(ray_head, ray_course, tmp_path,
                                                           here):
    """A cluster started outside the sweep (`ray start --head`, processes of its own, two
    CPUs: runs on two Ray workers at once), joined by `--ray ADDRESS` from this process, which
    leaves it (the cluster runs on) at the end."""
    ray = pytest.importorskip("ray")
    sweep, rows = ray_course
    address = ray_head.address()
    try:
        res = here("sweep", sweep, "-o", tmp_path / "out", "--ray", address)
        assert res.returncode == 0, res.stderr
        assert not ray.is_initialized()          # this process has left the cluster
        assert ray_head.proc.poll() is None      # which runs on
    finally:
        ray_head.stop()
    assert f"Ray ({address})" in res.stderr
    assert comparable(read_rows(tmp_path / "out")) == comparable(rows)


@SERIAL
def test_a_killed_sweep_resumed_gives_the_same_rows(course, serial, tmp_path, here):
    """A sweep killed mid-line (its last row cut short) then run again: only the missing runs
    run, and the rows are those of an uninterrupted sweep."""
    _, rows, _ = serial
    out = tmp_path / "out"
    out.mkdir()
    path = out / "results.csv"
    lines = (serial[0] / "results.csv").read_text().splitlines(keepends=True)
    path.write_text("".join(lines[:4]) + lines[4][:25])      # 3 whole rows, one cut
    res = here("sweep", course, "-o", out, "--workers", "1")
    assert res.returncode == 0, res.stderr
    assert "skipping 3 of 8 runs" in res.stderr and "5 runs to do" in res.stderr
    got = read_rows(out)
    assert len(got) == 8
    assert comparable(got) == comparable(rows)
    res = here("sweep", course, "-o", out)
    assert res.returncode == 0 and "skipping 8 of 8" in res.stderr
    assert len(read_rows(out)) == 8
    # another sweep (other option columns) into the same directory is refused, not mixed in
    other = write(course.parent / "other.yaml", SWEEP.replace("{settle: 0.3}",
                                                              "{settle: 0.3, fall_tilt: 35}"))
    res = here("sweep", other, "-o", out)
    assert res.returncode == 2 and "other columns" in res.stderr
    assert len(read_rows(out)) == 8


@SERIAL
def test_ctrl_c_stops_the_workers_keeps_what_finished_and_a_rerun_completes(course, serial,
                                                                           tmp_path, here):
    _, rows, _ = serial
    out = tmp_path / "out"
    # the sweep starts with Ctrl-C as a terminal gives it, however pytest was started (a
    # shell's background job has SIGINT ignored, and a child would inherit that)
    old = signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        proc = subprocess.Popen([sys.executable, "-m", "hubowalk.cli", "sweep", str(course),
                                 "-o", str(out), "--workers", "2"], stdout=subprocess.PIPE,
                                stderr=subprocess.PIPE, text=True)
    finally:
        signal.signal(signal.SIGINT, old)
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline:
        if (out / "results.csv").exists() and len(read_rows(out)) >= 1:
            break
        time.sleep(0.02)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    kept = read_rows(out)
    assert proc.returncode == 130, err
    assert "interrupted" in err and f"{len(kept)} runs finished and kept" in err
    assert 1 <= len(kept) < 8
    # nothing of the killed sweep is left running in the directory: the lock is free
    fd = os.open(out / ".sweep.lock", os.O_RDWR)
    fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    os.close(fd)
    res = here("sweep", course, "-o", out, "--workers", "2")
    assert res.returncode == 0, res.stderr
    assert comparable(read_rows(out)) == comparable(rows)


def _children(pid: int) -> list[int]:
    with open(f"/proc/{pid}/task/{pid}/children") as fh:
        return [int(x) for x in fh.read().split()]


@SERIAL
@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="/proc: Linux")
def test_kill_9_loses_only_the_runs_in_flight_and_leaves_no_worker(course, serial, tmp_path,
                                                                   here):
    _, rows, _ = serial
    out = tmp_path / "out"
    proc = subprocess.Popen([sys.executable, "-m", "hubowalk.cli", "sweep", str(course), "-o",
                             str(out), "--workers", "2"], stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL)
    deadline = time.monotonic() + 60
    workers: list[int] = []
    while time.monotonic() < deadline:
        workers = workers or _children(proc.pid)
        if (out / "results.csv").exists() and len(read_rows(out)) >= 1:
            break
        time.sleep(0.02)
    assert workers
    proc.kill()
    proc.wait(timeout=30)
    kept = read_rows(out)
    assert 1 <= len(kept) < 8
    deadline = time.monotonic() + 10          # the workers die with it
    while time.monotonic() < deadline and any(os.path.exists(f"/proc/{w}") and
                                              "zombie" not in open(f"/proc/{w}/status").read()
                                              for w in workers):
        time.sleep(0.05)
    alive = [w for w in workers if os.path.exists(f"/proc/{w}")
             and "zombie" not in open(f"/proc/{w}/status").read()]
    assert not alive
    res = here("sweep", course, "-o", out, "--workers", "2")
    assert res.returncode == 0, res.stderr
    assert f"skipping {len(kept)} of 8" in res.stderr
    assert comparable(read_rows(out)) == comparable(rows)


def test_a_second_sweep_into_a_locked_directory_is_refused(course, tmp_path, here):
    out = tmp_path / "out"
    out.mkdir()
    fd = os.open(out / ".sweep.lock", os.O_RDWR | os.O_CREAT)
    fcntl.flock(fd, fcntl.LOCK_EX)
    try:
        res = here("sweep", course, "-o", out)     # flock: another open file, refused too
    finally:
        os.close(fd)
    assert res.returncode == 2
    assert "another sweep is writing into this directory" in res.stderr
    assert "Traceback" not in res.stderr
    assert not (out / "results.csv").exists()


@pytest.mark.parametrize("text, where", [
    ("plans: [walk.yaml]\nseed: 3\n", ":2: seed: unknown key (did you mean 'seeds'?)"),
    ("plans: [walk.yaml]\nseeds: 3\noptions:\n  damping_gains.gain_rol: [1, 2]\n",
     ":4: options.damping_gains.gain_rol: unknown key (did you mean "
     "'damping_gains.gain_roll'?)"),
    ("plans: [walk.yaml]\nseeds: 3\noptions:\n  zmp_gains: {gian: 1}\n",
     ":4: options.zmp_gains.gian: unknown key (did you mean 'gain'?)"),
    ("plans: [walk.yaml]\nseeds: 3\ndisable: [[dampin]]\n",
     ":3: disable[0][0]: 'dampin': unknown controller (did you mean 'damping'?)"),
    ("plans: [walk.yaml]\nseeds: 3\nroughness: [0.01, 0.5]\n",
     ":3: roughness[1]: 0.5 is out of range [0, 0.2] m"),
    ("plans:\n  - walk.yaml\n  - nowhere.yaml\nseeds: 3\n",
     ":3: plans[1]: nowhere.yaml: no such plan file"),
    ("plans: [walk.yaml]\nseeds: 0\n", ":2: seeds: must be a whole number from 1"),
    ("plans: [walk.yaml]\nseeds: 3\nlog: some\n", ":3: log: must be 'none' or 'full'"),
    ("plans: [walk.yaml]\nseeds: 3\noptions: {settle: [0.3, fast]}\n",
     ":3: options.settle[1]: must be a number"),
    ("seeds: 3\n", ":1: plans: the sweep has no plans: key"),
    ("plans: [walk.yaml\n", "invalid YAML"),
    # the opt-in controllers' key
    ("plans: [walk.yaml]\nseeds: 3\nenable: [[damping]]\n",
     ":3: enable[0][0]: 'damping' is not an opt-in controller (opt-in: "),
    ("plans: [walk.yaml]\nseeds: 3\nenable: [[step_placemen]]\n",
     ":3: enable[0][0]: 'step_placemen': unknown controller (did you mean 'step_placement'?)"),
    ("plans: [walk.yaml]\nseeds: 3\nenable: [[], []]\n",
     ":3: enable[1]: this set of controllers is given twice"),
    ("plans: [walk.yaml]\nseeds: 3\nenable: []\n", ":3: enable: must not be an empty list"),
    ("plans: [walk.yaml]\nseeds: 3\noptions: {enable: 1}\n",
     ":3: options.enable: is set by the sweep's enable:, not an option"),
    ("plans: [walk.yaml]\nseeds: 3\nenabled: [[]]\n",
     ":3: enabled: unknown key (did you mean 'enable'?)"),
])
def test_a_bad_sweep_file_is_refused_naming_file_line_and_key(here, tmp_path, text, where):
    write(tmp_path / "walk.yaml", WALK)
    bad = write(tmp_path / "bad.yaml", text)
    res = here("sweep", bad, "-o", tmp_path / "out")
    assert res.returncode == 2, res.stderr
    assert f"{bad}" in res.stderr and where in res.stderr, res.stderr
    assert "Traceback" not in res.stderr
    assert not (tmp_path / "out").exists()          # nothing run


def test_runs_that_cannot_run_are_error_rows_and_the_sweep_goes_on(tmp_path, here):
    write(tmp_path / "walk.yaml", WALK)
    write(tmp_path / "broken.yaml", "steps:\n  - {stride: 9.0}\n")
    sweep = write(tmp_path / "sweep.yaml", "plans: [broken.yaml, walk.yaml]\nseeds: 1\n"
                                           "roughness: 0.01\noptions: {settle: [0.3, 100]}\n")
    res = here("sweep", sweep, "-o", tmp_path / "out", "--workers", "1")
    assert res.returncode == 1, res.stderr
    assert "3 of 4 runs had an error" in res.stderr and "Traceback" not in res.stderr
    rows = {(r["plan"], r["settle"]): r for r in read_rows(tmp_path / "out")}
    assert len(rows) == 4
    assert "stride" in rows["broken", "0.3"]["error"] and "out of range" in \
        rows["broken", "0.3"]["error"]
    assert "settle" in rows["walk", "100.0"]["error"]
    ok = rows["walk", "0.3"]
    assert ok["error"] == "" and ok["fell"] in ("0", "1") and float(ok["sim_time"]) > 1.0
    # run again: the error rows run again (and fail again), the good one is skipped
    res = here("sweep", sweep, "-o", tmp_path / "out", "--workers", "1")
    assert res.returncode == 1
    assert "skipping 1 of 4" in res.stderr and "running 3 runs again" in res.stderr
    assert len(read_rows(tmp_path / "out")) == 4


@SERIAL
def test_log_full_keeps_each_runs_mcap_named_by_its_row_and_log_none_writes_none(tmp_path,
                                                                                 serial, here):
    write(tmp_path / "walk.yaml", WALK)
    sweep = write(tmp_path / "sweep.yaml", "plans: [walk.yaml]\nseeds: [1, 2]\nroughness: "
                                           "0.02\noptions: {settle: 0.3}\nlog: full\n")
    res = here("sweep", sweep, "-o", tmp_path / "out", "--workers", "2")
    assert res.returncode == 0, res.stderr
    rows = read_rows(tmp_path / "out")
    assert len(rows) == 2
    for r in rows:
        path = tmp_path / "out" / r["log"]
        assert path.parent.name == "runs" and path.is_file()
        with open(path, "rb") as fh:          # read back with the mcap library's reader
            reader = make_reader(fh)
            kinds = [m.data for _, _, m in reader.iter_messages(topics=["/sim/events"])]
        fell_in_file = any(b'"fall"' in k for k in kinds)
        assert fell_in_file == (r["fell"] == "1")
    assert not (serial[0] / "runs").exists()


@pytest.mark.xdist_group("figures")              # matplotlib imported once: tests/test_figures.py
def test_plot_of_a_sweep_directory_draws_rates_and_a_gain_grid(tmp_path, here):
    from hubowalk.sweepplot import gain_grid, read_summary

    write(tmp_path / "walk.yaml", WALK)
    sweep = write(tmp_path / "sweep.yaml", "plans: [walk.yaml]\nseeds: 2\nroughness: 0.02\n"
                                           "options:\n  settle: 0.3\n  damping_gains:\n"
                                           "    gain_roll: [0.5, 1.0]\n")
    res = here("sweep", sweep, "-o", tmp_path / "out", "--workers", "1")
    assert res.returncode == 0, res.stderr
    res = here("plot", tmp_path / "out", "-o", tmp_path / "fig.png")
    assert res.returncode == 0, res.stderr
    assert (tmp_path / "fig.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert "heat map over damping_gains.gain_roll" in res.stdout
    # the heat map's cells are the results' success rates per gain
    rows = read_rows(tmp_path / "out")
    xs, _, rate, runs = gain_grid(read_summary(str(tmp_path / "out")))
    for j, g in enumerate(xs):
        mine = [r for r in rows if float(r["damping_gains.gain_roll"]) == g]
        assert runs[0, j] == len(mine) == 2
        assert rate[0, j] == sum(r["fell"] == "0" for r in mine) / len(mine)
    res = here("plot", tmp_path, "-o", tmp_path / "fig2.png")
    assert res.returncode == 2 and "no summary.csv" in res.stderr


def test_options_dotted_and_nested_make_the_simulators_options(tmp_path):
    """A grid over dotted and nested gain names, in SI but for angles (degrees in the file):
    the product of the axes, each run's SimOptions the defaults but for its grid values."""
    from hubowalk.controllers import DampingGains, ZmpGains
    from hubowalk.sweep import load_sweep

    write(tmp_path / "walk.yaml", WALK)
    sweep = load_sweep(write(tmp_path / "s.yaml", """plans: [walk.yaml]
seeds: [4, 9]
roughness: [0, 0.01]
options:
  fall_tilt: 35
  damping_gains.gain_roll: [0.5, 1.5]
  zmp_gains: {gain: [0.4, 0.8, 1.2]}
"""))
    runs = sweep.runs()
    assert len(runs) == len(sweep) == 2 * 2 * 2 * 3
    assert {r.seed for r in runs} == {4, 9}
    flat = next(r for r in runs if r.roughness == 0.0)
    assert flat.sim_options().seed is None          # no roughness: flat ground
    r = next(r for r in runs if r.roughness == 0.01 and dict(r.options)["zmp_gains.gain"]
             == 1.2 and dict(r.options)["damping_gains.gain_roll"] == 0.5)
    o = r.sim_options()
    assert o.fall_tilt == pytest.approx(math.radians(35.0))
    assert o.seed == r.seed and o.roughness == 0.01
    assert o.damping_gains == DampingGains(gain_roll=0.5)
    assert o.zmp_gains == ZmpGains(gain=1.2)
    assert o.landing_gains == SimOptions().landing_gains
