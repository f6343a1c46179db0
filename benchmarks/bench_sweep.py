"""What a sweep costs, measured side by side in one run of this script:

1. one forward-walk run as a sweep runs it (``log: none``: ``Simulator.run(log="none")``),
   against bare ``mujoco.mj_step`` on the same model (the same scene and terrain) for the same
   simulated time, holding the start pose with the servos; and ``log="full"`` for comparison
   (the issue's aims: at most 1.2x with ``log: none``; ``simulate`` with its log: 2.0x);
2. starting a worker process and loading the model in it (spawn, imports, the MJCF, the
   first scene), as a share of one forward-walk run (aim: at most 5 %);
3. the throughput of a real sweep of forward walks on 2 local worker processes against 1
   worker process (aim: at least 1.8x on 2 cores).

Run: python benchmarks/bench_sweep.py [--runs N]   (N forward walks per sweep, default 8)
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


def run_cost(plan, model, log: str) -> tuple[float, float]:
    """(wall s, simulated s) of one forward walk on the seeded course."""
    sim = Simulator(plan, model, SimOptions(seed=SEED, roughness=ROUGHNESS))
    t0 = time.perf_counter()
    res = sim.run(log=log)
    return time.perf_counter() - t0, res.sim_time


def bare_cost(plan, model, sim_time: float) -> float:
    """Bare mj_step on the run's own scene (terrain included) for ``sim_time``."""
    sim = Simulator(plan, model, SimOptions(seed=SEED, roughness=ROUGHNESS))
    sim._initial_state()
    m, d = sim.mj, sim.data
    n = int(round(sim_time / m.opt.timestep))
    t0 = time.perf_counter()
    mujoco.mj_step(m, d, n)
    return time.perf_counter() - t0


def sweep_wall(n: int, workers: int, tmp: str) -> float:
    sweep = Sweep(plans=(("forward_walk", FORWARD),), seeds=tuple(range(n)),
                  roughness=(ROUGHNESS,))
    out = os.path.join(tmp, f"w{workers}")
    t0 = time.perf_counter()
    run_sweep(sweep, out, workers=workers)
    return time.perf_counter() - t0


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--runs", type=int, default=8)
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    print(f"machine: {platform.processor() or platform.machine()}, {os.cpu_count()} cores, "
          f"Python {platform.python_version()}, MuJoCo {mujoco.__version__}, "
          f"{platform.platform()}")
    model = RobotModel.load()
    plan = load_plan(FORWARD)
    run_cost(plan, model, "none")                      # warm up
    none, full, bare = [], [], []
    for _ in range(args.repeat):         # interleaved, so that a busy moment hits all three
        none.append(run_cost(plan, model, "none"))
        full.append(run_cost(plan, model, "full"))
        bare.append(bare_cost(plan, model, none[0][1]))
    sim_time = none[0][1]
    # the least of the repeats: the machine is shared, and load only ever adds time
    t_none = min(w for w, _ in none)
    t_full = min(w for w, _ in full)
    t_bare = min(bare)
    print(f"1. one forward walk ({sim_time:.2f} s simulated, seed {SEED}, roughness "
          f"{ROUGHNESS} m), least of {args.repeat}:")
    print(f"   run(log='none') {t_none:.3f} s, run(log='full') {t_full:.3f} s, "
          f"bare mj_step {t_bare:.3f} s")
    print(f"   log none / bare = {t_none / t_bare:.2f}x (aim <= 1.2x); "
          f"log full / bare = {t_full / t_bare:.2f}x")
    # the task path of a sweep worker (plan checked once, then cached), for the record
    task = Task(run=Sweep(plans=(("forward_walk", FORWARD),), seeds=(SEED,),
                          roughness=(ROUGHNESS,)).runs()[0],
                plan_text=open(FORWARD, encoding="utf-8").read())
    execute(task)
    tasks = []
    for _ in range(args.repeat):
        t0 = time.perf_counter()
        execute(task)
        tasks.append(time.perf_counter() - t0)
    t_task = min(tasks)
    print(f"   a sweep worker's whole task (scene built, run, row): {t_task:.3f} s = "
          f"{t_task / t_bare:.2f}x bare")
    for method in dict.fromkeys((START_METHOD, "spawn")):
        t_start = min(worker_start(method) for _ in range(args.repeat))
        used = " (what a sweep does here)" if method == START_METHOD else ""
        print(f"2. worker start + model load, {method}{used}: {t_start:.3f} s (least of "
              f"{args.repeat}) = {100 * t_start / t_task:.1f} % of one forward-walk run "
              "(aim <= 5 %)")
    w1, w2 = [], []
    for i in range(max(1, args.repeat // 2)):
        with tempfile.TemporaryDirectory() as tmp:
            w1.append(sweep_wall(args.runs, 1, tmp))
            w2.append(sweep_wall(args.runs, 2, tmp))
    print(f"3. a sweep of {args.runs} forward walks (least of {len(w1)}): 1 worker (in process) "
          f"{min(w1):.2f} s, 2 worker processes {min(w2):.2f} s: throughput "
          f"{min(w1) / min(w2):.2f}x (aim >= 1.8x)")
    print(f"   load average during the run: {', '.join(f'{x:.2f}' for x in os.getloadavg())}")
    sys.stdout.flush()


if __name__ == "__main__":
    main()
