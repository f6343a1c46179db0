"""What a sweep costs, measured side by side in one run of this script:

1. one forward-walk run as a sweep runs it (``log: none``: ``Simulator.run(log="none")``),
   against bare ``mujoco.mj_step`` on the same model (the same scene and terrain) for the same
   simulated time, holding the start pose with the servos; and ``log="full"`` for comparison
   (the issue's aims: at most 1.2x with ``log: none``; ``simulate`` with its log: 2.0x);
2. starting a worker process and loading the model in it (spawn, imports, the MJCF, the
   first scene), as a share of one forward-walk run (aim: at most 5 %);
3. the throughput of a real sweep of forward walks on 2 local worker processes against 1
   worker process (aim: at least 1.8x on 2 cores);
4. where the CPU time of a ``log: none`` run goes, stage by stage (thread CPU time of each
   stage's calls, timed by wrappers: what they cost is printed too).

Run: python benchmarks/bench_sweep.py [--runs N] [--repeat R] [--stages]
     (N forward walks per sweep, default 8; R repeats, default 3; --stages: item 4 only)
"""

from __future__ import annotations

import argparse
import multiprocessing
import os
import platform
import sys
import tempfile
import time
from concurrent.futures import ProcessPoolExecutor

import mujoco

from hubowalk.model import RobotModel
from hubowalk.plan import load_plan
from hubowalk.simulate import SimOptions, Simulator
from hubowalk.sweep import START_METHOD, Sweep, Task, execute, init_worker, run_sweep

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
FORWARD = os.path.join(ROOT, "plans", "forward_walk.yaml")
SEED, ROUGHNESS = 3, 0.005


def _ready() -> float:
    return time.perf_counter()


def worker_start(method: str) -> float:
    """Wall time from asking for a fresh worker process to its first answer (model loaded),
    started as a sweep starts them (``method``: fork on Linux, from this process that has the
    model loaded) or spawned (imports and model load in the new process)."""
    t0 = time.perf_counter()
    with ProcessPoolExecutor(1, initializer=init_worker,
                             mp_context=multiprocessing.get_context(method)) as pool:
        pool.submit(_ready).result()
        t1 = time.perf_counter()
    return t1 - t0


def run_cost(plan, model, log: str) -> tuple[float, float, float, int]:
    """(wall s, CPU s, simulated s, control ticks) of one forward walk on the seeded course."""
    sim = Simulator(plan, model, SimOptions(seed=SEED, roughness=ROUGHNESS))
    t0, c0 = time.perf_counter(), time.process_time()
    res = sim.run(log=log)
    return time.perf_counter() - t0, time.process_time() - c0, res.sim_time, res.log.n


def bare_cost(plan, model, sim_time: float) -> tuple[float, float]:
    """(wall s, CPU s) of bare mj_step on the run's own scene (terrain included) for
    ``sim_time``."""
    sim = Simulator(plan, model, SimOptions(seed=SEED, roughness=ROUGHNESS))
    sim._initial_state()
    m, d = sim.mj, sim.data
    n = int(round(sim_time / m.opt.timestep))
    t0, c0 = time.perf_counter(), time.process_time()
    mujoco.mj_step(m, d, n)
    return time.perf_counter() - t0, time.process_time() - c0


#: (label, module, class or None, function): every stage the default loop runs, and what
#: the "of which" lines (label indented) time inside one (a function another module imported
#: by name is timed where each caller looks it up: one line per owner, the same label)
STAGES = (("sensing", "hubowalk.sensing", "Sensors", "read"),
          ("scheduler", "hubowalk.landing", "LandingScheduler", "update"),
          ("  of which the generator's sample", "hubowalk.gait", "WalkGenerator", "sample"),
          ("scheduler clock", "hubowalk.landing", "LandingScheduler", "advance"),
          ("support", "hubowalk.support", "SupportControl", "update"),
          ("step placement", "hubowalk.control", "StepPlacementControl", "update"),
          ("DCM feedback", "hubowalk.control", "DcmPelvisControl", "update"),
          ("  of which the DCM measured (support, DCM)", "hubowalk.control", None,
           "_measure_dcm"),
          ("  of which the DCM measured (support, DCM)", "hubowalk.support", None,
           "_measure_dcm"),
          ("ZMP", "hubowalk.control", "ZmpPelvisControl", "update"),
          ("leg IK (both legs)", "hubowalk.simulate", None, "leg_ik_tick_yaw"),
          ("load feed-forward (compliance)", "hubowalk.compliance", "ComplianceFeedForward",
           "update"),
          ("  of which its mj_jac calls", "mujoco", None, "mj_jac"),
          ("damping", "hubowalk.control", "DampingControl", "update"),
          ("landing orientation", "hubowalk.control", "LandingOrientationControl", "update"),
          ("torso attitude", "hubowalk.control", "TorsoAttitudeControl", "update"),
          ("recording", "hubowalk.recording", "Recorder", "record"),
          ("falls", "hubowalk.falls", "FallDetector", "check"),
          ("measured margins (at the end)", "hubowalk.recording", "MarginMeter", "update"))


def stages(plan, model, repeat: int) -> tuple[dict[str, float], float, float, float, int]:
    """CPU time (thread clock) of each of :data:`STAGES` in one ``log: none`` forward walk,
    least of ``repeat`` runs, in us a control tick; and the physics (``mj_step``), the whole
    run, a wrapper's own cost (us a call) and the ticks. The wrappers are removed after."""
    import importlib

    tn = time.thread_time_ns
    acc: dict[str, int] = {}
    undo = []

    def wrap(label: str, owner, name: str) -> None:
        f = getattr(owner, name)

        def timed(*a, **k):
            t = tn()
            try:
                return f(*a, **k)
            finally:
                acc[label] += tn() - t

        setattr(owner, name, timed)
        undo.append((owner, name, f))

    for label, mod, cls, name in STAGES:
        m = importlib.import_module(mod)
        wrap(label, getattr(m, cls) if cls else m, name)

    class Physics:                  # mujoco, with mj_step timed
        t = 0

        def __getattr__(self, k):
            return getattr(mujoco, k)

        def mj_step(self, m, d, n=1):
            t = tn()
            mujoco.mj_step(m, d, n)
            Physics.t += tn() - t

    runs = []
    try:
        for i in range(repeat + 1):             # the first one warms up
            sim = Simulator(plan, model, SimOptions(seed=SEED, roughness=ROUGHNESS))
            sim.mujoco = Physics()
            acc.update({label: 0 for label, *_ in STAGES})
            Physics.t = 0
            t0 = tn()
            res = sim.run(log="none")
            total = tn() - t0
            ticks = res.log.n
            now = {k: v / ticks / 1e3 for k, v in acc.items()}
            now["physics"], now["run"] = Physics.t / ticks / 1e3, total / ticks / 1e3
            if i:
                runs.append(now)
        holder = type("Holder", (), {"f": staticmethod(lambda: None)})
        wrap("empty", holder, "f")
        acc["empty"] = 0
        for _ in range(10_000):
            holder.f()
        empty = acc.pop("empty") / 10_000 / 1e3
    finally:
        for owner, name, f in reversed(undo):
            setattr(owner, name, f)
    best = min(runs, key=lambda x: x["run"])
    return best, best.pop("physics"), best.pop("run"), empty, ticks


def _cpu() -> float:
    """CPU seconds of this process and of its children that ended (the sweep's workers)."""
    t = os.times()
    return t.user + t.system + t.children_user + t.children_system


def sweep_wall(n: int, workers: int, tmp: str) -> tuple[float, float]:
    """(wall s, CPU s of this process and its workers) of a sweep of ``n`` forward walks."""
    sweep = Sweep(plans=(("forward_walk", FORWARD),), seeds=tuple(range(n)),
                  roughness=(ROUGHNESS,))
    out = os.path.join(tmp, f"w{workers}")
    t0, c0 = time.perf_counter(), _cpu()
    run_sweep(sweep, out, workers=workers)
    return time.perf_counter() - t0, _cpu() - c0


def _burn(n: int) -> int:
    s = 0
    for i in range(n):
        s += i * i
    return s


def machine_parallelism(n: int = 3_000_000, jobs: int = 4) -> float:
    """What the machine gives two processes right now: the speed-up of pure Python work
    (no hubowalk) on 2 forked processes against 1 (2.0 on 2 idle cores). The control for the
    sweep's own speed-up, on a machine that others share."""
    t0 = time.perf_counter()
    for _ in range(jobs):
        _burn(n)
    one = time.perf_counter() - t0
    with multiprocessing.get_context("fork" if START_METHOD == "fork" else "spawn").Pool(2) \
            as pool:
        t0 = time.perf_counter()
        pool.map(_burn, [n] * jobs)
        two = time.perf_counter() - t0
    return one / two


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--runs", type=int, default=8)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--stages", action="store_true", help="item 4 only")
    args = ap.parse_args()
    print(f"machine: {platform.processor() or platform.machine()}, {os.cpu_count()} cores, "
          f"Python {platform.python_version()}, MuJoCo {mujoco.__version__}, "
          f"{platform.platform()}")
    model = RobotModel.load()
    plan = load_plan(FORWARD)
    if not args.stages:
        items_1_to_3(args, model, plan)
    per, physics, run, empty, ticks = stages(plan, model, args.repeat)
    print(f"4. where a log: none forward walk's CPU goes (thread CPU time, the run with the "
          f"least total of {args.repeat}), us a control tick ({ticks} ticks):")
    print(f"   the whole run {run:.1f}: physics (mj_step) {physics:.1f}, the rest "
          f"{run - physics:.1f} (1.2x allows {0.2 * physics:.1f})")
    for label, v in per.items():
        print(f"   {label:44s} {v:6.1f}")
    inner = sum(v for k, v in per.items() if not k.startswith(" "))
    print(f"   {'the rest (the loop, the start pose)':44s} {run - physics - inner:6.1f}"
          f"   (each timed call costs about {empty:.2f} us more, included above)")
    sys.stdout.flush()


def items_1_to_3(args, model, plan) -> None:
    """Items 1 to 3 of the module doc, printed."""
    run_cost(plan, model, "none")                      # warm up
    none, full, bare = [], [], []
    for _ in range(args.repeat):         # interleaved, so that a busy moment hits all three
        none.append(run_cost(plan, model, "none"))
        full.append(run_cost(plan, model, "full"))
        bare.append(bare_cost(plan, model, none[0][2]))
    sim_time = none[0][2]
    # the least of the repeats: the machine is shared, and load only ever adds time; CPU
    # time too, which a busy machine inflates less than wall time
    w_none, c_none = min(x[0] for x in none), min(x[1] for x in none)
    w_full, c_full = min(x[0] for x in full), min(x[1] for x in full)
    w_bare, c_bare = min(x[0] for x in bare), min(x[1] for x in bare)
    print(f"1. one forward walk ({sim_time:.2f} s simulated, seed {SEED}, roughness "
          f"{ROUGHNESS} m), least of {args.repeat}, wall (CPU):")
    print(f"   run(log='none') {w_none:.3f} s ({c_none:.3f}), run(log='full') {w_full:.3f} s "
          f"({c_full:.3f}), bare mj_step {w_bare:.3f} s ({c_bare:.3f})")
    print(f"   log none / bare = {w_none / w_bare:.2f}x wall, {c_none / c_bare:.2f}x CPU "
          f"(aim <= 1.2x); log full / bare = {w_full / w_bare:.2f}x wall, "
          f"{c_full / c_bare:.2f}x CPU")
    ticks = none[0][3]
    per_tick = {k: (c - c_bare) / ticks * 1e6 for k, c in (("none", c_none), ("full", c_full))}
    print(f"   CPU beyond the physics per control tick ({ticks} ticks): log none "
          f"{per_tick['none']:.1f} us, log full {per_tick['full']:.1f} us; 1.2x allows "
          f"{0.2 * c_bare / ticks * 1e6:.1f} us")
    # the task path of a sweep worker (plan checked once, then cached), for the record
    task = Task(run=Sweep(plans=(("forward_walk", FORWARD),), seeds=(SEED,),
                          roughness=(ROUGHNESS,)).runs()[0],
                plan_text=open(FORWARD, encoding="utf-8").read())
    execute(task)
    tasks = []
    for _ in range(args.repeat):
        t0, c0 = time.perf_counter(), time.process_time()
        execute(task)
        tasks.append((time.perf_counter() - t0, time.process_time() - c0))
    w_task, c_task = min(x[0] for x in tasks), min(x[1] for x in tasks)
    print(f"   a sweep worker's whole task (scene built, run, row): {w_task:.3f} s "
          f"({c_task:.3f} CPU) = {c_task / c_bare:.2f}x bare CPU")
    for method in dict.fromkeys((START_METHOD, "spawn")):
        t_start = min(worker_start(method) for _ in range(args.repeat))
        used = " (what a sweep does here)" if method == START_METHOD else ""
        print(f"2. worker start + model load, {method}{used}: {t_start:.3f} s wall (least of "
              f"{args.repeat}) = {100 * t_start / w_task:.1f} % of one forward-walk task "
              "(aim <= 5 %)")
    s1, s2, control = [], [], []
    for _ in range(max(1, args.repeat // 2)):
        with tempfile.TemporaryDirectory() as tmp:
            control.append(machine_parallelism())
            s1.append(sweep_wall(args.runs, 1, tmp))
            s2.append(sweep_wall(args.runs, 2, tmp))
            control.append(machine_parallelism())
    (w1, c1), (w2, c2) = min(s1), min(s2)
    print(f"3. a sweep of {args.runs} forward walks (least of {len(s1)}): 1 worker (in "
          f"process) {w1:.2f} s wall, {c1:.2f} s CPU; 2 worker processes {w2:.2f} s wall, "
          f"{c2:.2f} s CPU")
    print(f"   throughput 2 workers / 1: {w1 / w2:.2f}x measured (aim >= 1.8x); CPU per run "
          f"1 worker / 2 workers: {c1 / c2:.2f} (1.0: no cost of its own to running in "
          f"parallel, so 2 free cores give 2x)")
    print(f"   control, pure Python on 2 processes / 1, before and after each pair: "
          f"{', '.join(f'{x:.2f}x' for x in control)} (2.0x: two free cores)")
    print(f"   load average during the run: {', '.join(f'{x:.2f}' for x in os.getloadavg())}")


if __name__ == "__main__":
    main()
