"""A log written as the run goes: a killed process leaves a partial file that readers read and
`hubowalk recover` completes; a second run on one output is refused."""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap

import numpy as np
import pytest
from mcap.reader import make_reader
from mcap.stream_reader import StreamReader
from readers import read_raw

PLAN = "steps:\n  - {stride: 0.05, repeat: 3}\n  - {}\n"


@pytest.fixture(scope="module")
def result(tmp_path_factory):
    from hubowalk.model import RobotModel
    from hubowalk.plan import load_plan
    from hubowalk.simulate import Simulator

    d = tmp_path_factory.mktemp("stream")
    plan = d / "p.yaml"
    plan.write_text(PLAN)
    return Simulator(load_plan(str(plan)), RobotModel.load()).run()


def _by_topic(path):
    return {topic: [(t, m) for _, t, m in msgs] for topic, msgs in read_raw(path).items()}


@pytest.fixture(scope="module")
def whole(result, tmp_path_factory):
    """The run written at its end, as the readers read it (topic -> [(time, message)])."""
    from hubowalk.mcaplog import LogWriter
    from hubowalk.simlog import write_simulation

    path = tmp_path_factory.mktemp("whole") / "whole.mcap"
    with LogWriter(path) as log:
        write_simulation(log, result)
    return _by_topic(path)


def test_a_streamed_log_holds_the_same_messages_as_one_written_at_the_end(result, whole,
                                                                         tmp_path):
    from hubowalk.simlog import SimStream

    streamed = tmp_path / "streamed.mcap"
    stream = SimStream(streamed)
    t = result.t
    edges = list(np.searchsorted(t, np.arange(1.0, t[-1], 1.0))) + [len(t)]
    start = 0
    for end in edges:
        stream.append(result, start, int(end))
        start = int(end)
    stream.close(result)
    a, b = whole, _by_topic(streamed)
    assert set(a) == set(b)
    for topic in a:
        assert sorted(a[topic], key=lambda x: (x[0], str(x[1]))) == \
            sorted(b[topic], key=lambda x: (x[0], str(x[1]))), topic
    # chunks of at most about a second, in time order
    with open(streamed, "rb") as fh:
        chunks = make_reader(fh).get_summary().chunk_indexes
    spans = [(c.message_start_time, c.message_end_time) for c in chunks]
    assert all(e - s <= 1.05e9 for s, e in spans[1:])
    assert all(b0 >= a1 for (_, a1), (b0, _) in zip(spans, spans[1:]))


#: the run of PLAN (the ``result`` fixture, pickled: simulated once) streamed, then kill -9
KILLED = textwrap.dedent("""
    import os, pickle, signal, sys
    import numpy as np
    from hubowalk.simlog import SimStream
    with open(sys.argv[1], "rb") as fh:
        res = pickle.load(fh)
    stream = SimStream(sys.argv[2])
    t = res.t
    start = 0
    for end in np.searchsorted(t, [1.0, 2.0, 3.0]):
        stream.append(res, start, int(end))
        start = int(end)
    # half of the next second is given to the writer, not yet flushed: then kill -9
    from hubowalk.simlog import write_rows_range
    write_rows_range(stream.log, res, stream._row, int(np.searchsorted(t, 3.5)))
    print(stream._row, flush=True)
    os.kill(os.getpid(), signal.SIGKILL)
""")


def test_kill_9_loses_at_most_the_last_second_and_recover_completes_it(result, tmp_path, run):
    import pickle

    plan = tmp_path / "p.yaml"
    plan.write_text(PLAN)
    pickled = tmp_path / "result.pickle"
    pickled.write_bytes(pickle.dumps(result))
    out = tmp_path / "run.mcap"
    proc = subprocess.run([sys.executable, "-c", KILLED, str(pickled), str(out)],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == -9, proc.stderr
    rows = int(proc.stdout.split()[0])
    partial = tmp_path / "run.mcap.partial"
    assert partial.exists() and not out.exists()
    # the mcap package reads the partial file up to its end (no footer: a stream)
    with open(partial, "rb") as fh:
        n = 0
        try:
            for rec in StreamReader(fh, skip_magic=False, validate_crcs=True).records:
                n += type(rec).__name__ == "Message"
        except Exception:
            pass
    assert n > 0
    # a new run on that output is refused while the partial is there (nothing overwritten)
    res = run("plan", plan, "-o", out)
    assert res.exit_code == 2 and "recover" in res.stderr and "Traceback" not in res.stderr
    res = run("recover", partial, "-o", out)
    assert res.exit_code == 0, res.output
    assert not partial.exists()          # the output's own partial, now complete
    got = _by_topic(out)
    pelvis = got["/sim/pelvis"]
    # every row written before the last append is there: 3 s of simulation
    assert len(pelvis) >= rows and pelvis[-1][0] >= 2.99e9
    assert got["/robot_description"] and got["/sim/events"]
    with open(out, "rb") as fh:
        reader = make_reader(fh, validate_crcs=True)
        summary = reader.get_summary()
        assert summary.statistics.message_count == sum(len(v) for v in got.values())
        meta = {m.name: dict(m.metadata) for m in reader.iter_metadata()}
    assert meta["hubowalk.recovered"]["from"] == "run.mcap.partial"
    assert meta["hubowalk"]["kind"] == "simulation"


def test_recover_refuses_what_is_not_a_partial_log(run, tmp_path):
    junk = tmp_path / "junk.partial"
    junk.write_bytes(b"not mcap")
    res = run("recover", junk, "-o", tmp_path / "o.mcap")
    assert res.exit_code == 2 and "Traceback" not in res.stderr
    res = run("recover", tmp_path / "none.partial", "-o", tmp_path / "o.mcap")
    assert res.exit_code == 2


def test_a_second_run_on_the_same_output_is_refused_while_the_first_writes(tmp_path):
    from hubowalk.mcaplog import LogWriter, OutputBusyError

    out = tmp_path / "o.mcap"
    first = LogWriter(out)
    with pytest.raises(OutputBusyError, match="another run"):
        LogWriter(out)
    first.close(keep=True)
    assert out.exists() and not os.path.exists(str(out) + ".partial")
    with LogWriter(out):                 # free again once the first is done
        pass


def test_a_stream_fed_the_run_as_it_grows_writes_the_whole_run(result, whole, tmp_path):
    """What the simulator loop hands the stream every second: the log so far (a SimLog of the
    rows recorded), the events so far, the generator's step records so far."""
    import dataclasses

    from hubowalk.recording import SimLog
    from hubowalk.simlog import SimStream

    t = result.t
    stream = SimStream(tmp_path / "live.mcap")
    start = 0
    for end in list(np.searchsorted(t, np.arange(1.0, t[-1], 1.0))) + [len(t)]:
        end = int(end)
        so_far = dataclasses.replace(
            result, log=SimLog(n=end, cap=result.log.cap, arrays=result.log.arrays),
            events=[e for e in result.events if e.t <= t[end - 1]],
            records=tuple(r for r in result.records if r.t1 <= result.log["sched"][end - 1, 0]))
        stream.append(so_far, start, end)
        start = end
    stream.close(result)
    a, b = whole, _by_topic(tmp_path / "live.mcap")
    assert set(a) == set(b)
    for topic in a:
        assert sorted(a[topic], key=lambda x: (x[0], str(x[1]))) == \
            sorted(b[topic], key=lambda x: (x[0], str(x[1]))), topic


def test_a_killed_writers_partial_is_taken_over_unless_it_is_a_stream(tmp_path):
    from hubowalk.mcaplog import LogWriter, OutputBusyError, write_poses

    out = tmp_path / "o.mcap"
    # a plan (or a sweep's run log) killed while writing: the next run does it again
    dead = LogWriter(out)
    write_poses(dead.__enter__(), "/p", np.array([0.0]), np.zeros((1, 3)), np.zeros(1))
    dead.flush()
    dead.abandon()
    assert os.path.exists(str(out) + ".partial")
    with LogWriter(out) as log:
        write_poses(log, "/p", np.array([0.0, 0.1]), np.ones((2, 3)), np.zeros(2))
    assert not os.path.exists(str(out) + ".partial")
    assert len(read_raw(out)["/p"]) == 2
    # a stream refuses any leftover partial, as a stream's leftover is refused to all
    dead = LogWriter(out)
    dead.abandon()
    with pytest.raises(OutputBusyError, match="recover"):
        LogWriter(out, stale="refuse")
