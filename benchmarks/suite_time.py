"""The test suite's wall and CPU time at a git revision against the work tree, interleaved.

    python benchmarks/suite_time.py REV [--repeats N] [PYTEST ARGS...]

Each run is ``python -m pytest -q -p no:cacheprovider [PYTEST ARGS]`` with the revision's own
sources (``git archive`` into a temporary directory, ``PYTHONPATH``), in this Python
environment; the two alternate, ``--repeats`` times (default 2), and the least of each is
printed with the load average. The CPU is that of the whole process tree: this process is
made a child subreaper (Linux ``prctl(PR_SET_CHILD_SUBREAPER)``), so the processes that
outlive their parents (Ray's daemons, ``ray start``'s) are reaped here and their CPU counted
in ``RUSAGE_CHILDREN`` with the rest; ``/usr/bin/time`` misses them.
"""

from __future__ import annotations

import argparse
import ctypes
import os
import resource
import subprocess
import sys
import tempfile
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
PR_SET_CHILD_SUBREAPER = 36


def tree_run(cwd: str, args: list[str]) -> tuple[float, float, int]:
    """(wall s, CPU s of the whole tree, exit status) of ``python -m pytest ARGS`` in ``cwd``."""
    env = dict(os.environ, PYTHONPATH=os.path.join(cwd, "src"))
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    proc = subprocess.Popen([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider",
                             *args], cwd=cwd, env=env, stdout=subprocess.DEVNULL)
    rc = proc.wait()
    wall = time.perf_counter() - t0
    end = time.monotonic() + 30                  # the orphans (Ray's daemons) as they end
    while time.monotonic() < end:
        try:
            pid, _ = os.waitpid(-1, os.WNOHANG)
        except ChildProcessError:
            break
        if pid == 0:
            time.sleep(0.2)
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return wall, cpu, rc


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("rev")
    ap.add_argument("--repeats", type=int, default=2)
    opts, pytest_args = ap.parse_known_args()
    libc = ctypes.CDLL(None, use_errno=True)
    if libc.prctl(PR_SET_CHILD_SUBREAPER, 1, 0, 0, 0) != 0:
        print("cannot become a child subreaper (Linux only)", file=sys.stderr)
        return 2
    with tempfile.TemporaryDirectory(prefix="suite_time_") as base:
        archive = subprocess.run(["git", "-C", ROOT, "archive", opts.rev], check=True,
                                 capture_output=True).stdout
        subprocess.run(["tar", "-x", "-C", base], input=archive, check=True)
        best: dict[str, tuple[float, float]] = {}
        for rep in range(opts.repeats):
            for name, cwd in ((opts.rev, base), ("work tree", ROOT)):
                wall, cpu, rc = tree_run(cwd, pytest_args)
                load = os.getloadavg()[0]
                print(f"{name:>12} run {rep + 1}: wall {wall:6.1f} s  CPU {cpu:6.1f} s  "
                      f"exit {rc}  load {load:.1f}", flush=True)
                w, c = best.get(name, (wall, cpu))
                best[name] = min(w, wall), min(c, cpu)
    (w0, c0), (w1, c1) = best[opts.rev], best["work tree"]
    print(f"least: {opts.rev} wall {w0:.1f} s CPU {c0:.1f} s; work tree wall {w1:.1f} s "
          f"CPU {c1:.1f} s; work tree / {opts.rev}: wall {w1 / w0:.2f}, CPU {c1 / c0:.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
