"""Writing logs: `hubowalk plan` of a two-minute walk at 1 kHz against bare MuJoCo physics of
the same walk, and the bulk protobuf encoder against foxglove-sdk's typed messages.

Runs, side by side in this run (CPU time of each process, user + system, best of 3, the
three kinds interleaved):
1. ``hubowalk plan`` of a 2-minute walk (148 steps of 0.8 s) at ``--rate 1000``, the whole
   process: start-up, generator, kinematics, ZMP (batched multibody dynamics), writing the
   MCAP (/tf at the default 100 Hz);
2. a process that loads the same scene and calls ``mujoco.mj_step`` for the same simulated
   time at 1 ms (the bare physics of the walk, as in bench_simulate.py);
3. with ``PLACO_PYTHON=V/bin/python`` (an environment with placo), placo's walk pattern
   generator and its kinematics solver for the same steps and samples, the whole process
   (placo_cpu.py);
and prints the ratios (the aims: at most 0.5x the physics, at most 1x placo). Then, in this
process, where `plan`'s time goes (library to numpy arrays, then the file; the ZMP split into
the trajectory and inverse kinematics at t +- h and the dynamics, the batched numpy dynamics
against Pinocchio called per sample on the same configurations, interleaved, least of 3),
the file's messages written again by foxglove-sdk's writer at several compressions and by the
`mcap` package's writer, and 120,000 ``foxglove.PoseInFrame`` rows encoded by
:mod:`hubowalk.protowire` against foxglove-sdk's message objects.

Each child may write its bytecode cache (``PYTHONDONTWRITEBYTECODE`` is dropped for them), so
the least of 3 measures an installed package, not a compilation of its sources.

Run: [PLACO_PYTHON=V/bin/python] python benchmarks/bench_logs.py
"""

from __future__ import annotations

import math
import os
import platform
import resource
import subprocess
import sys
import tempfile
import time

sys.path.insert(0, os.path.dirname(__file__))
from bench_simulate import BARE

PLAN = ("name: two minutes\nstart_duration: 1.2\nstop_duration: 1.2\n"
        "defaults: {period: 0.8}\nsteps:\n  - {stride: 0.07, repeat: 147}\n  - {stride: 0.0}\n")


#: the children may cache their bytecode (as an installed package has it): with
#: PYTHONDONTWRITEBYTECODE set, every run would compile hubowalk's sources again (~0.2 s)
CHILD_ENV = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}


#: what `hubowalk plan` does before its first sample: the interpreter, its imports, the model
STARTUP = ("import hubowalk.cli, hubowalk.gait, hubowalk.joints, hubowalk.zmp, hubowalk.planlog, "
           "hubowalk.robotviz, hubowalk.mcaplog, foxglove\n"
           "from hubowalk.model import RobotModel\nRobotModel.load()\n")


def cpu(cmd: list[str]) -> float:
    """CPU seconds (user + system) of a child process."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                   env=CHILD_ENV)
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    return (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)


def writers(path: str) -> None:
    """CPU time of writing the messages of the file ``path`` again (in its order, bytes as
    they are) with foxglove-sdk (zstd at its default level 3 and at level 1, lz4, none) and
    with the `mcap` package's writer (zstd), least of 2; the size of each file."""
    import foxglove
    from foxglove.mcap import MCAPCompression, MCAPWriteOptions
    from mcap.reader import make_reader
    from mcap.writer import CompressionType, Writer

    with open(path, "rb") as fh:
        rows = [(c.topic, m.log_time, m.data)
                for _, c, m in make_reader(fh).iter_messages(log_time_order=False)]
    topics = sorted({r[0] for r in rows})
    index = {t: i for i, t in enumerate(topics)}
    chans = [index[r[0]] for r in rows]
    target = path + ".again"

    def fox(**options) -> None:
        ctx = foxglove.Context()
        w = foxglove.open_mcap(target, allow_overwrite=True, context=ctx,
                               writer_options=MCAPWriteOptions(compression_threads=0, **options))
        schema = foxglove.Schema(name="x", encoding="jsonschema", data=b"{}")
        keep = [foxglove.Channel(t, schema=schema, message_encoding="json", context=ctx)
                for t in topics]
        logs = [ch.base.log for ch in keep]
        for c, (_, t, d) in zip(chans, rows):
            logs[c](d, t)
        w.close()

    def mcap_package() -> None:
        with open(target, "wb") as fh:
            w = Writer(fh, compression=CompressionType.ZSTD)
            w.start()
            sid = w.register_schema("x", "jsonschema", b"{}")
            ids = [w.register_channel(t, "json", sid) for t in topics]
            for c, (_, t, d) in zip(chans, rows):
                w.add_message(ids[c], t, d, t)
            w.finish()

    cases = {"foxglove-sdk zstd level 3 (default)": lambda: fox(),
             "foxglove-sdk zstd level 1 (plan's)": lambda: fox(compression_level=1),
             "foxglove-sdk lz4": lambda: fox(compression=MCAPCompression.Lz4),
             "foxglove-sdk uncompressed": lambda: fox(compression=None),
             "mcap package zstd": mcap_package}
    best: dict[str, float] = {}
    size: dict[str, int] = {}
    for _ in range(2):
        for name, run in cases.items():
            c0 = time.process_time()
            run()
            best[name] = min(best.get(name, math.inf), time.process_time() - c0)
            size[name] = os.path.getsize(target)
    os.unlink(target)
    print(f"  the writer, {len(rows)} messages of {sum(len(r[2]) for r in rows) / 1e6:.0f} MB "
          "(least of 2): " + "; ".join(f"{k} {v:.2f} s, {size[k] / 1e6:.1f} MB"
                                        for k, v in best.items()))


def main() -> None:
    import numpy as np

    print(f"machine: {platform.machine()} python {platform.python_version()} "
          f"numpy {np.__version__}, {os.cpu_count()} cores")
    with tempfile.TemporaryDirectory() as tmp:
        plan = os.path.join(tmp, "two_minutes.yaml")
        with open(plan, "w") as fh:
            fh.write(PLAN)
        out = os.path.join(tmp, "walk.mcap")
        duration = 1.2 + 148 * 0.8 + 1.2
        placo_python = os.environ.get("PLACO_PYTHON")
        placo_cmd = None
        if placo_python:
            from hubowalk.model import RobotModel
            from hubowalk.robotviz import urdf

            robot = os.path.join(tmp, "khr3_placo.urdf")
            trunk = ('  <link name="trunk"/>\n  <joint name="trunk_fixed" type="fixed"><parent '
                     'link="pelvis"/><child link="trunk"/><origin xyz="0 0 0"/></joint>\n')
            with open(robot, "w") as fh:
                fh.write(urdf(RobotModel.load()).replace("</robot>", trunk + "</robot>"))
            script = os.path.join(os.path.dirname(__file__), "placo_cpu.py")
            placo_cmd = [placo_python, script, robot, "148", "0.07", "0.8", "1000"]
        # interleaved: the machine's load moves all of them alike
        runs: dict[str, list[float]] = {"plan": [], "bare": [], "startup": [], "placo": []}
        for _ in range(3):
            runs["plan"].append(cpu([sys.executable, "-m", "hubowalk.cli", "plan", plan, "-o",
                                     out, "--rate", "1000"]))
            runs["bare"].append(cpu([sys.executable, "-c", BARE, str(duration)]))
            runs["startup"].append(cpu([sys.executable, "-c", STARTUP]))
            if placo_cmd:
                runs["placo"].append(cpu(placo_cmd))
        hw, bare, startup = min(runs["plan"]), min(runs["bare"]), min(runs["startup"])
        size = os.path.getsize(out)
        print(f"walk: {duration:.1f} s, {int(duration * 1000) + 1} samples at 1 kHz")
        print(f"hubowalk plan --rate 1000, whole process: {hw:6.2f} s CPU "
              f"(file {size / 1e6:.1f} MB)")
        print(f"bare mj_step, whole process:              {bare:6.2f} s CPU")
        print(f"ratio: {hw / bare:.2f}x (aim <= 0.5x)")
        print(f"  of which start-up (interpreter, the modules plan imports, the model): "
              f"{startup:.2f} s = {startup / bare:.2f}x the physics")
        print("  each run: plan " + " ".join(f"{x:.2f}" for x in runs["plan"]) + ", bare "
              + " ".join(f"{x:.2f}" for x in runs["bare"]) + " s")
        if placo_cmd:
            pl = min(runs["placo"])
            print(f"placo walk pattern generator + solver, 148 steps at 1 kHz, whole process: "
                  f"{pl:6.2f} s CPU")
            print(f"ratio hubowalk plan / placo: {hw / pl:.2f}x (aim <= 1x)")
        else:
            print("placo: not measured (set PLACO_PYTHON to an interpreter that has placo)")

        # where the time goes, in this process
        from hubowalk.gait import generate
        from hubowalk.joints import gait_config, plan_joints
        from hubowalk.mcaplog import FAST_COMPRESSION, LogWriter, list_topics
        from hubowalk.model import RobotModel
        from hubowalk.plan import load_plan
        from hubowalk.planlog import write_plan
        from hubowalk.zmp import plan_zmp, support_margins

        p = load_plan(plan)
        model = RobotModel.load()
        c0 = time.process_time()
        traj = generate(p, rate=1000, config=gait_config(p, model))
        c1 = time.process_time()
        joints = plan_joints(model, traj)
        c2 = time.process_time()
        zmp = plan_zmp(model, traj, joints)
        c2b = time.process_time()
        margin, _ = support_margins(model, traj, zmp)
        c3 = time.process_time()
        with LogWriter(out, compression_level=FAST_COMPRESSION) as log:
            write_plan(log, model, traj, joints, zmp, margin, 100.0)
        c4 = time.process_time()
        print(f"  generator {c1 - c0:.2f} s, kinematics {c2 - c1:.2f} s, ZMP {c2b - c2:.2f} s, "
              f"support margins {c3 - c2b:.2f} s, encoding and writing in time order (a "
              f"window of samples at a time) {c4 - c3:.2f} s ({log.count} messages)")
        counts = {}
        for topic, (_, k) in list_topics(out).items():
            counts[topic] = k
        print("  messages per topic: " + ", ".join(f"{k} {v}" for k, v in counts.items()))

        # the writer: the same messages (pre-encoded bytes, in log-time order) through
        # foxglove-sdk's writer at several compressions, and through the `mcap` package's
        writers(out)

        # the ZMP: its inputs, and the batched dynamics against Pinocchio on the same inputs
        from hubowalk.joints import solve_joints
        from hubowalk.zmp import (
            DIFF_STEP,
            PinocchioModel,
            batched_dynamics,
            piece_index,
            zmp_from_configurations,
        )

        h = DIFF_STEP
        pm = PinocchioModel(model)
        dyn = batched_dynamics(model)
        q0 = joints.qpos()
        inputs, batched, pinocchio = [], [], []
        for _ in range(3):
            c0 = time.process_time()
            k = piece_index(traj.pieces, traj.t)
            pos_m, _ = traj.pieces.evaluate_on(k, traj.t - h)
            pos_p, _ = traj.pieces.evaluate_on(k, traj.t + h)
            c1 = time.process_time()
            qm = solve_joints(model, traj.t - h, pos_m).qpos()
            qp = solve_joints(model, traj.t + h, pos_p).qpos()
            c2 = time.process_time()
            za = dyn.zmp(qm, q0, qp, h)
            c3 = time.process_time()
            zb = zmp_from_configurations(pm, pm.q(qm), pm.q(q0), pm.q(qp), h)
            c4 = time.process_time()
            inputs.append((c1 - c0, c2 - c1))
            batched.append(c3 - c2)
            pinocchio.append(c4 - c3)
        ev, ik = min(i[0] for i in inputs), min(i[1] for i in inputs)
        print(f"  ZMP of {len(q0)} samples in one go: trajectory at t +- h {ev:.2f} s, inverse "
              f"kinematics at t +- h {ik:.2f} s; dynamics: batched numpy {min(batched):.2f} s, "
              f"Pinocchio per sample {min(pinocchio):.2f} s "
              f"({min(pinocchio) / min(batched):.1f}x), largest difference "
              f"{np.abs(za - zb).max():.1e} m")

        # the encoder
        from foxglove.messages import Pose, PoseInFrame, Quaternion, Timestamp, Vector3

        from hubowalk.protowire import RowEncoder, pose_in_frame

        n = 120_000
        t = np.arange(n, dtype=np.int64) * 1_000_000
        v = np.random.default_rng(0).uniform(-1, 1, (n, 7))
        c0 = time.process_time()
        RowEncoder(pose_in_frame("world")).encode(t, v)
        c1 = time.process_time()
        for ti, x in zip(t.tolist(), v.tolist()):
            PoseInFrame(timestamp=Timestamp(sec=ti // 10**9, nsec=ti % 10**9), frame_id="world",
                        pose=Pose(position=Vector3(x=x[0], y=x[1], z=x[2]),
                                  orientation=Quaternion(x=x[3], y=x[4], z=x[5], w=x[6]))
                        ).encode()
        c2 = time.process_time()
        print(f"PoseInFrame x {n}: bulk {1e6 * (c1 - c0) / n:.2f} us/row, foxglove-sdk "
              f"messages {1e6 * (c2 - c1) / n:.2f} us/row ({(c2 - c1) / (c1 - c0):.0f}x)")


if __name__ == "__main__":
    main()
