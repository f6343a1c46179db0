"""A simulation stopped from outside: Ctrl-C and SIGTERM end it with a valid file of what was
simulated; kill -9 leaves a partial file, streamed as the run went, that the mcap reader reads
and `hubowalk recover` completes. Each test waits for the run to reach the state it needs (a
line on stderr, chunks on disk), never for a fixed time."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time

import pytest
from mcap.stream_reader import StreamReader
from readers import read_raw

LONG = "steps:\n  - {repeat: 100}\n"     # 80 s of marking time: never done in a test


def _start(tmp_path):
    plan = tmp_path / "long.yaml"
    plan.write_text(LONG)
    out = tmp_path / "long.mcap"
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    proc = subprocess.Popen([sys.executable, "-m", "hubowalk.cli", "simulate", str(plan), "-o",
                             str(out)], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            env=env)
    return proc, out


def _wait_for_line(proc, needle: bytes) -> bytes:
    """Read stderr until a line holds ``needle`` (the loop is running)."""
    seen = b""
    while True:
        line = proc.stderr.readline()
        if not line:
            raise AssertionError(f"the run ended before {needle!r}: {seen.decode()}")
        seen += line
        if needle in line:
            return seen


def _on_disk(path) -> tuple[int, float]:
    """(messages, last /sim/pelvis time in s) that the mcap package's stream reader reads,
    CRCs checked, before the file ends."""
    n, last, pelvis = 0, -1.0, None
    with open(path, "rb") as fh:
        try:
            for rec in StreamReader(fh, skip_magic=False, validate_crcs=True).records:
                kind = type(rec).__name__
                if kind == "Channel" and rec.topic == "/sim/pelvis":
                    pelvis = rec.id
                elif kind == "Message":
                    n += 1
                    if rec.channel_id == pelvis:
                        last = rec.log_time / 1e9
        except Exception:   # a partial file ends mid-record: what came before is what counts
            pass
    return n, last


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM], ids=["ctrl-c", "sigterm"])
def test_a_signal_ends_the_run_with_a_valid_file_of_what_was_simulated(tmp_path, sig):
    proc, out = _start(tmp_path)
    _wait_for_line(proc, b"simulating")
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err.decode()
    assert b"Traceback" not in err and b"interrupted" in err
    topics = {t: [m for _, _, m in v] for t, v in read_raw(out, ["/sim/events",
                                                                 "/sim/pelvis"]).items()}
    assert [m["kind"] for m in topics["/sim/events"]][-2:] == ["interrupted", "end"]
    assert 0 < len(topics["/sim/pelvis"]) < 100 * 80      # fewer than the walk has
    assert not os.path.exists(str(out) + ".partial")


def test_kill_9_leaves_a_streamed_partial_that_recover_completes(tmp_path, run):
    proc, out = _start(tmp_path)
    _wait_for_line(proc, b"simulating")
    partial = tmp_path / "long.mcap.partial"
    # wait (bounded) for three seconds of the run to be on disk, chunk by chunk
    deadline = time.monotonic() + 120
    last = -1.0
    while time.monotonic() < deadline and last < 3.0:
        _, last = _on_disk(partial)
        time.sleep(0.05)
    proc.kill()
    proc.communicate(timeout=60)
    assert proc.returncode == -signal.SIGKILL
    assert not out.exists() and partial.exists()
    before, last = _on_disk(partial)
    assert last >= 3.0
    res = run("recover", partial, "-o", out)
    assert res.exit_code == 0, res.output
    got = read_raw(out)
    assert got["/sim/pelvis"][-1][1] / 1e9 >= last       # every row that was on disk
    assert sum(len(v) for v in got.values()) >= before
    assert not partial.exists()
